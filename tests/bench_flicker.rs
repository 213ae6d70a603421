//! `glints flicker` (temporal stability): the metric on constructed sequences
//! (equal to the converged one, known per-frame offsets, known per-pixel spreads), the
//! command on a tiny animated glint scene through the built binary (table, CSV and chart
//! written without temporaries left, brute force at few rays flickering more than exact),
//! its bad arguments, and the committed `scenes/seed-plate-moving.toml`.

/// The binary's benchmark modules, compiled in: they are not part of the library.
#[allow(dead_code)]
#[path = "../src/bin/glints/bench/mod.rs"]
mod bench;

use bench::flicker::flicker_stats;
use glints::scene::file;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Straight down at a 1.6×1.6 glint plate (32² scratches, σr = 0.05) from height 3, the point
/// light sliding over it in 4 frames; at 32×24 the plate fills the middle of the film.
const SCENE: &str = r#"
[camera]
position = [0.0, 3.0, 0.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 30
[film]
width = 32
height = 24
[materials.plate]
type = "glint"
metal = "aluminium"
procedural = { kind = "scratches", size = 32, seed = 7 }
sigma_r = 0.05
[[objects]]
mesh = "plane"
material = "plate"
scale = 0.8
[[lights]]
type = "point"
position = [-0.2, 3.0, 0.1]
intensity = 10
"#;

const ANIMATION: &str = r#"
[animation]
frames = 4
[[animation.keys]]
frame = 0
light = 0
light_position = [-0.2, 3.0, 0.1]
[[animation.keys]]
frame = 3
light = 0
light_position = [0.2, 3.0, 0.1]
"#;

fn write_scene(dir: &Path, animated: bool) -> PathBuf {
    let path = dir.join(if animated {
        "moving.toml"
    } else {
        "still.toml"
    });
    let text = if animated {
        format!("{SCENE}{ANIMATION}")
    } else {
        SCENE.to_string()
    };
    std::fs::write(&path, text).unwrap();
    path
}

fn glints(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_glints"))
        .args(args)
        .output()
        .unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn a_sequence_equal_to_the_converged_one_neither_errs_nor_flickers() {
    let conv: Vec<Vec<f64>> = (0..5)
        .map(|t| (0..7).map(|p| 1.0 + (t * 7 + p) as f64 * 0.1).collect())
        .collect();
    let s = flicker_stats(&conv, &conv).unwrap();
    assert_eq!(s.rel_rmse, vec![0.0; 5]);
    assert_eq!(s.flicker, vec![0.0; 4]);
    assert_eq!(
        (s.rel_rmse_all, s.flicker_all, s.pixel_mean, s.pixel_p95),
        (0.0, 0.0, 0.0, 0.0)
    );
}

#[test]
fn known_per_frame_offsets_give_the_known_error_and_flicker() {
    // The converged sequence has mean μ = 2 (frames alternating 1 and 3 at every pixel);
    // the sequence is off by a_t at every pixel: e_t = |a_t|/μ, f_t = |a_t − a_{t−1}|/μ,
    // and every pixel's F = √(mean (Δa)²)/μ.
    let a = [0.2, 0.2, -0.2, 0.6];
    let conv: Vec<Vec<f64>> = (0..4)
        .map(|t| vec![if t % 2 == 0 { 1.0 } else { 3.0 }; 6])
        .collect();
    let seq: Vec<Vec<f64>> = conv
        .iter()
        .zip(a)
        .map(|(c, o)| c.iter().map(|v| v + o).collect())
        .collect();
    let s = flicker_stats(&seq, &conv).unwrap();
    for (got, want) in s.rel_rmse.iter().zip([0.1, 0.1, 0.1, 0.3]) {
        assert!(close(*got, want), "{:?}", s.rel_rmse);
    }
    for (got, want) in s.flicker.iter().zip([0.0, 0.2, 0.4]) {
        assert!(close(*got, want), "{:?}", s.flicker);
    }
    // Δa = 0, −0.4, 0.8: mean (Δa)² = 0.8/3.
    let f = (0.8f64 / 3.0).sqrt() / 2.0;
    assert!(close(s.flicker_all, f) && close(s.pixel_mean, f), "{s:?}");
    assert!(close(s.pixel_median, f) && close(s.pixel_p95, f), "{s:?}");
    assert!(close(s.rel_rmse_all, (0.12f64 / 4.0).sqrt()), "{s:?}");
}

#[test]
fn per_pixel_flicker_quantiles_are_order_statistics() {
    // Pixel k alternates ±k·d around a converged value 1 (μ = 1): ΔE = 2kd every frame,
    // F(p_k) = 2kd; over k = 0..5 the mean is 4d, the median (k = 2) 4d, the 95th
    // percentile (rank round(0.95·4) = 4) 8d.
    let d = 0.01;
    let conv = vec![vec![1.0; 5]; 3];
    let seq: Vec<Vec<f64>> = (0..3)
        .map(|t| {
            (0..5)
                .map(|k| 1.0 + k as f64 * d * if t % 2 == 0 { 1.0 } else { -1.0 })
                .collect()
        })
        .collect();
    let s = flicker_stats(&seq, &conv).unwrap();
    assert!(close(s.pixel_mean, 4.0 * d), "{s:?}");
    assert!(close(s.pixel_median, 4.0 * d), "{s:?}");
    assert!(close(s.pixel_p95, 8.0 * d), "{s:?}");
    // √(mean_k (2kd)²) = 2d √6.
    assert!(close(s.flicker_all, 2.0 * d * 6f64.sqrt()), "{s:?}");
}

#[test]
fn the_metric_refuses_undefined_cases() {
    let one = vec![vec![1.0; 3]];
    assert!(flicker_stats(&one, &one).unwrap_err().contains("2 frames"));
    let conv = vec![vec![1.0; 3]; 2];
    let short = vec![vec![1.0; 3], vec![1.0; 2]];
    assert!(flicker_stats(&short, &conv)
        .unwrap_err()
        .contains("same number of pixels"));
    let black = vec![vec![0.0; 3]; 2];
    assert!(flicker_stats(&conv, &black)
        .unwrap_err()
        .contains("must be positive"));
}

#[test]
fn the_command_writes_its_table_csv_and_chart_and_brute_force_flickers_more() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path(), true);
    let csv = dir.path().join("flicker.csv");
    let chart = dir.path().join("flicker.png");
    let out = glints(&[
        "flicker",
        scene.to_str().unwrap(),
        "--methods",
        "exact",
        "--brute-spp",
        "4",
        "--converged-spp",
        "1024",
        "--csv",
        csv.to_str().unwrap(),
        "--chart",
        chart.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("4 frames, pixels 0,0..32,24 of 32×24"),
        "{stdout}"
    );
    assert!(stdout.contains("| exact | 1 |") && stdout.contains("| brute force | 4 |"));
    // Header, then 2 sequences × 4 frames; no flicker at frame 0.
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "sequence,spp,frame,render_seconds,rel_rmse,flicker"
    );
    assert_eq!(lines.len(), 9, "{text}");
    let field = |line: &str, k: usize| line.split(',').nth(k).unwrap().to_string();
    let mut flicker = std::collections::HashMap::<String, f64>::new();
    for line in &lines[1..] {
        let frame: u32 = field(line, 2).parse().unwrap();
        let e: f64 = field(line, 4).parse().unwrap();
        assert!(e.is_finite() && e >= 0.0, "{line}");
        if frame == 0 {
            assert_eq!(field(line, 5), "", "{line}");
        } else {
            let f: f64 = field(line, 5).parse().unwrap();
            *flicker.entry(field(line, 0)).or_default() += f * f;
        }
    }
    // Brute force at 4 rays/px is noise-dominated (its relative RMSE at 1 ray is ~1.8 on
    // this plate), exact at 1 spp is a deterministic function of the light: measured 0.34
    // against 0.075 (root mean square over the 3 frame pairs; the converged sequence's own
    // noise is ~0.06); the margin asked is a factor 2.
    let (exact, brute) = (flicker["exact"], flicker["brute force"]);
    // Sums of squares: 4× is the factor 2 in root mean square.
    assert!(brute > 4.0 * exact, "exact {exact}, brute force {brute}");
    let png = std::fs::read(&chart).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names.len(), 3, "temporaries left: {names:?}");
}

#[test]
fn equal_time_frames_size_and_crop_as_documented() {
    // No --brute-spp: the brute force's rays per pixel are set from exact's mean time per
    // frame and a 64-ray probe (a 4×4 window costs little either way, so the count is far
    // below the converged sequence's quarter, 16384).
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path(), true);
    let out = glints(&[
        "flicker",
        scene.to_str().unwrap(),
        "--frames",
        "2",
        "--size",
        "64x48",
        "--crop",
        "30,22,34,26",
        "--converged-spp",
        "65536",
        "--threads",
        "1",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}{stderr}");
    assert!(
        stdout.contains("2 frames, pixels 30,22..34,26 of 64×48"),
        "{stdout}"
    );
    assert!(stderr.contains("equal time: "), "{stderr}");
    let row = stdout
        .lines()
        .find(|l| l.starts_with("| brute force | "))
        .unwrap();
    let n: u32 = row.split('|').nth(2).unwrap().trim().parse().unwrap();
    assert!((1..=16384).contains(&n), "{row}");
    // The probe's count, or the last corrected one when the load changed (at most
    // EQUAL_TIME_PASSES passes); each pass logs its count per frame.
    let again: Vec<u32> = stderr
        .lines()
        .filter_map(|l| l.rsplit_once("; again at ")?.1.trim().parse().ok())
        .collect();
    assert!(again.len() < 3, "{stderr}");
    match again.last() {
        Some(&last) => assert_eq!(last, n, "{stderr}"),
        None => assert!(
            stderr.contains(&format!("equal time: {n} rays/px")),
            "{stderr}"
        ),
    }
    assert!(
        stderr.contains(&format!("brute force {n} rays/px frame 1: ")),
        "{stderr}"
    );
}

#[test]
fn bad_arguments_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let moving = write_scene(dir.path(), true);
    let still = write_scene(dir.path(), false);
    let m = moving.to_str().unwrap();
    let cases: [(&[&str], &str); 5] = [
        (&[still.to_str().unwrap()], "no [animation]"),
        (&[m, "--frames", "9"], "--frames must be in 2..=4"),
        (
            &[m, "--brute-spp", "300", "--converged-spp", "1024"],
            "--brute-spp",
        ),
        (&[m, "--crop", "0,0,40,10"], "--crop 0,0,40,10"),
        (&[m, "--methods", "reference"], "brute-force sequence"),
    ];
    for (args, want) in cases {
        let out = glints(&[&["flicker"], args].concat());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(want),
            "{args:?}: {err}"
        );
    }
    let csv = dir.path().join("no/such/dir/f.csv");
    let out = glints(&["flicker", m, "--csv", csv.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/dir"));
}

#[test]
fn the_committed_moving_seed_plate_moves_its_light_over_60_frames() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/seed-plate-moving.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    file::validate(&text, path.parent().unwrap()).unwrap();
    let seed = std::fs::read_to_string(path.with_file_name("seed-plate.toml")).unwrap();
    assert!(
        text.contains(seed.trim_end()),
        "not the seed plate plus an animation"
    );
    assert!(text.contains("frames = 60") && text.contains("light_position = [0.3, 2.0, -2.0]"));
}
