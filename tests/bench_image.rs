//! `glints bench --image`: the central 32×24 pixels of `scenes/half-vector-glinty.toml`
//! against a per-ray reference of 4096 rays per pixel, through the library and through the
//! built binary (the reference then read from the cache); the half-vector chart drawn from
//! constructed bars; bad arguments.

/// The binary's benchmark modules, compiled in: they are not part of the library.
#[allow(dead_code)]
#[path = "../src/bin/glints/bench/mod.rs"]
mod bench;

use bench::chart::{half_vector_chart, HalfVectorBars};
use bench::image::{image_table, run_image_bench, CSV_HEADER, RUNS};
use glints::ndf::Method;
use std::path::{Path, PathBuf};
use std::process::Command;

const REFERENCE_SPP: u32 = 4096;

/// `scenes/half-vector-glinty.toml` (hammered aluminium, ≈ 3 texels per pixel, σr =
/// 0.005, a point light's reflection in view) cut to its central 32×24 pixels: the film
/// 32×24 and the field of view narrowed by 24/120, so the pixels are the same; written to
/// `dir`, with a comment line added (not part of the reference's cache key).
fn scene_file(dir: &Path) -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/half-vector-glinty.toml");
    let full = std::fs::read_to_string(path).unwrap();
    let fov = 2.0 * (5f64.to_radians().tan() * 24.0 / 120.0).atan().to_degrees();
    let text = full
        .replace("width = 160", "width = 32")
        .replace("height = 120", "height = 24")
        .replace("fov = 10\n", &format!("fov = {fov}\n"));
    assert!(
        text.contains("width = 32\n") && text.contains("height = 24\n") && text != full,
        "{text}"
    );
    let path = dir.join("plate.toml");
    std::fs::write(&path, format!("# the central 32×24 pixels\n{text}")).unwrap();
    path
}

fn glints() -> Command {
    Command::new(env!("CARGO_BIN_EXE_glints"))
}

/// The cells of a Markdown table's row.
fn cells(line: &str) -> Vec<&str> {
    line.trim()
        .trim_matches('|')
        .split('|')
        .map(str::trim)
        .collect()
}

#[test]
fn turning_half_vector_beats_the_constant_one_against_the_per_ray_reference() {
    let dir = tempfile::tempdir().unwrap();
    let path = scene_file(dir.path());
    let cache = dir.path().join("cache");
    let bench = run_image_bench(&path, REFERENCE_SPP, &cache).unwrap();
    assert!(bench.reference_seconds > 0.0, "rendered, not cached");
    assert_eq!((bench.width, bench.height), (32, 24));
    let runs: Vec<(Method, bool, u32)> = bench
        .rows
        .iter()
        .map(|r| (r.method, r.turning, r.spp))
        .collect();
    assert_eq!(runs, RUNS);
    let table = image_table(&bench);
    eprintln!("{table}");
    let lines: Vec<&str> = table.lines().filter(|l| l.starts_with('|')).collect();
    assert_eq!(
        cells(lines[0]),
        [
            "method",
            "half vector",
            "spp",
            "render s",
            "rel. RMSE",
            "rel. RMSE, 8×8 blocks",
            "mean / ref mean"
        ]
    );
    assert_eq!(lines.len(), 2 + RUNS.len());
    for (line, r) in lines[2..].iter().zip(&bench.rows) {
        let c = cells(line);
        assert_eq!(c.len(), 7, "{line}");
        assert_eq!(
            c[..3],
            [r.method.name(), r.half_vector(), &r.spp.to_string()]
        );
        assert!(c[4].ends_with('%') && c[5].ends_with('%'), "{line}");
    }
    assert!(table.contains("the reference's own noise"), "{table}");
    // At one sample per pixel, per method: the constant half vector's error is resolved and
    // over three times the turning one's, or than what the reference resolves if that is
    // more, per pixel and over the blocks (measured: 39 % and 6.5 % against the turning
    // half vector's, below the 6.4 % and 1.2 % the reference resolves).
    for method in [Method::Exact, Method::Auto] {
        let row = |turning: bool| {
            bench
                .rows
                .iter()
                .find(|r| r.method == method && r.spp == 1 && r.turning == turning)
                .unwrap()
        };
        let (turning, constant) = (row(true), row(false));
        for (what, t, c, limit) in [
            (
                "per pixel",
                turning.rel_rmse,
                constant.rel_rmse,
                bench.resolution,
            ),
            (
                "blocks",
                turning.rel_rmse_blocks,
                constant.rel_rmse_blocks,
                bench.resolution_blocks,
            ),
        ] {
            assert!(
                c > 3.0 * t.max(limit),
                "{method} {what}: constant {c} against turning {t} (resolved: {limit})"
            );
        }
        assert!((turning.mean_ratio - 1.0).abs() < 0.02, "{turning:?}");
    }
    for r in &bench.rows {
        assert!(r.rel_rmse.is_finite() && r.rel_rmse >= 0.0, "{r:?}");
        assert!(r.render.pndf_queries > 0, "{r:?}");
    }

    // The binary: the same table from the cached reference, and the CSV.
    let csv = dir.path().join("image.csv");
    let out = glints()
        .args(["bench", "--image"])
        .arg(&path)
        .args(["--reference-spp", &REFERENCE_SPP.to_string(), "--cache"])
        .arg(&cache)
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stdout}{stderr}");
    assert!(stdout.contains("(cached)"), "{stdout}");
    assert!(stdout.contains(lines[0]), "{stdout}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with(CSV_HEADER), "{text}");
    assert_eq!(text.lines().count(), 1 + RUNS.len());
    // The one-sample rows are deterministic: the same errors as the library's run.
    assert!(
        text.lines()
            .nth(1)
            .unwrap()
            .contains(&format!("{:e}", bench.rows[0].rel_rmse)),
        "{text}"
    );
}

#[test]
fn bad_image_bench_arguments_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = scene_file(dir.path());
    let cache = dir.path().join("cache");
    let err = run_image_bench(&path, 0, &cache).unwrap_err();
    assert!(err.contains("spp"), "{err}");
    let err = run_image_bench(&dir.path().join("none.toml"), 64, &cache).unwrap_err();
    assert!(err.contains("none.toml"), "{err}");
    // --reference-spp belongs to --image; --image not with --scene.
    for args in [
        vec!["bench", "--reference-spp", "64"],
        vec!["bench", "--image", "a.toml", "--scene", "b.toml"],
    ] {
        let out = glints().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?}");
    }
}

#[test]
fn half_vector_chart_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("half-vector.png");
    let bars = [
        HalfVectorBars {
            label: "glinty".into(),
            constant: [18.0, 0.5],
            turning: [0.23, 0.02],
            resolution: [0.04, 0.005],
        },
        // Below what the reference resolves: drawn as a marker, not a bar.
        HalfVectorBars {
            label: "slopes".into(),
            constant: [0.2, 0.0],
            turning: [0.0, 0.0],
            resolution: [0.1, 0.01],
        },
    ];
    half_vector_chart(&png, "title", "relative RMSE", &bars).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG"), "a PNG");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "no temporary left: {left:?}");
    assert!(half_vector_chart(&png, "title", "y", &[]).is_err());
}
