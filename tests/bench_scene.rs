//! `glints bench --scene`: a tiny top-down scene (a scratched glint plate, a diffuse cube
//! beside it, black background) at 48×36 and 24×18 with `smooth` and `exact`, through the
//! library and through the built binary; the glint-pixel mask; bad arguments; and the
//! committed `scenes/seed-plate.toml`.

/// The binary's benchmark modules, compiled in: they are not part of the library.
#[allow(dead_code)]
#[path = "../src/bin/glints/bench/mod.rs"]
mod bench;

use bench::scene::{run_scene_bench, FilmSize};
use glints::bsdf::Material;
use glints::ndf::Method;
use glints::render::renderer::{primary_materials, render, Mode, RenderSettings};
use glints::scene::file;
use glints::trace::Device;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Straight down at a 1×1 glint plate (128² scratches) from height 4, fov 40°: at 48×36 the
/// plate's half-width 0.5 is 0.5 / (4 tan 20°) · 18 = 6.18 pixels either side of the centre,
/// so exactly the 12×12 pixel centres x ∈ 18..30, y ∈ 12..24 hit it (6×6 at 24×18). The
/// diffuse cube (x ∈ [1.0, 1.4]) is in view to the right; the rest is background.
const SCENE: &str = r#"
[camera]
position = [0.0, 4.0, 0.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 40
[film]
width = 320
height = 240
[materials.plate]
type = "glint"
metal = "aluminium"
procedural = { kind = "scratches", size = 128, seed = 7 }
sigma_r = 0.01
[materials.box]
type = "diffuse"
albedo = 0.5
[[objects]]
mesh = "plane"
material = "plate"
scale = 0.5
[[objects]]
mesh = "cube"
material = "box"
scale = 0.2
translate = [1.2, 0.2, 0.0]
[[lights]]
type = "point"
position = [0.3, 3.0, 0.2]
intensity = 10
"#;

fn scene_file(dir: &Path) -> PathBuf {
    let path = dir.join("tiny.toml");
    std::fs::write(&path, SCENE).unwrap();
    path
}

fn size(width: usize, height: usize) -> FilmSize {
    FilmSize { width, height }
}

#[test]
fn mask_is_exactly_the_glint_plate() {
    let dir = tempfile::tempdir().unwrap();
    let desc = file::load(&scene_file(dir.path())).unwrap();
    let device = Device::new().unwrap();
    let scene = desc.build(&device).unwrap();
    let camera = desc.camera.camera(48, 36).unwrap();
    let hits = primary_materials(&scene, &camera, 48, 36);
    assert_eq!(hits.len(), 48 * 36);
    let (mut glint, mut diffuse, mut background) = (0, 0, 0);
    for (k, hit) in hits.iter().enumerate() {
        let (x, y) = (k % 48, k / 48);
        let is_glint = hit.is_some_and(|i| matches!(scene.materials[i], Material::Glint(_)));
        let on_plate = (18..30).contains(&x) && (12..24).contains(&y);
        assert_eq!(is_glint, on_plate, "pixel ({x}, {y}): {hit:?}");
        match hit.map(|i| &scene.materials[i]) {
            Some(Material::Glint(_)) => glint += 1,
            Some(Material::Diffuse(_)) => diffuse += 1,
            None => background += 1,
            Some(_) => panic!("no other material in the scene"),
        }
    }
    assert_eq!(glint, 144);
    assert!(
        diffuse > 0 && background > diffuse,
        "{diffuse} {background}"
    );
}

#[test]
fn exact_is_the_reference_and_smooth_is_not() {
    let dir = tempfile::tempdir().unwrap();
    let path = scene_file(dir.path());
    let sizes = [size(48, 36), size(24, 18)];
    // Duplicates are dropped.
    let methods = [Method::Smooth, Method::Exact, Method::Smooth];
    let rows = run_scene_bench(&path, &sizes, &methods).unwrap();
    let got: Vec<(FilmSize, Method)> = rows.iter().map(|r| (r.size, r.method)).collect();
    assert_eq!(
        got,
        [
            (sizes[0], Method::Smooth),
            (sizes[0], Method::Exact),
            (sizes[1], Method::Smooth),
            (sizes[1], Method::Exact),
        ]
    );
    for r in &rows {
        let px = r.size.width * r.size.height;
        assert_eq!(r.render.pixels, px as u64);
        // The plate only: 12×12 at 48×36, 6×6 at 24×18, out of 1728 and 432 pixels.
        let want = if r.size == sizes[0] { 144 } else { 36 };
        assert_eq!(r.glint_pixels, want, "{r:?}");
        assert!(r.render.pndf_queries > 0, "{r:?}");
        assert!(r.setup_seconds > 0.0 && r.render.seconds > 0.0, "{r:?}");
        let e = r.error;
        if r.method == Method::Exact {
            assert_eq!(
                (e.rel_l1, e.rel_rmse, e.mean_ratio),
                (0.0, 0.0, 1.0),
                "{r:?}"
            );
        } else {
            assert!(e.rel_l1 > 1e-3 && e.rel_l1.is_finite(), "{r:?}");
            assert!(e.rel_rmse > 1e-3 && e.rel_rmse.is_finite(), "{r:?}");
            assert!(e.mean_ratio > 0.0 && e.mean_ratio.is_finite(), "{r:?}");
        }
    }
    // Exact's setup (shared by both sizes) is the same number in both of its rows.
    assert_eq!(rows[1].setup_seconds, rows[3].setup_seconds);
}

#[test]
fn bench_refuses_reference_and_scenes_without_glints() {
    let dir = tempfile::tempdir().unwrap();
    let path = scene_file(dir.path());
    let err = run_scene_bench(&path, &[size(8, 6)], &[Method::Reference]).unwrap_err();
    assert!(err.contains("'reference'"), "{err}");
    let plain = dir.path().join("plain.toml");
    std::fs::write(
        &plain,
        SCENE.replace("material = \"plate\"", "material = \"box\""),
    )
    .unwrap();
    let err = run_scene_bench(&plain, &[size(8, 6)], &[Method::Smooth]).unwrap_err();
    assert!(err.contains("no object with a glint material"), "{err}");
}

fn glints() -> Command {
    Command::new(env!("CARGO_BIN_EXE_glints"))
}

#[test]
fn cli_prints_the_table_and_writes_the_csv() {
    let dir = tempfile::tempdir().unwrap();
    let path = scene_file(dir.path());
    let csv = dir.path().join("scene.csv");
    let out = glints()
        .args(["bench", "--scene"])
        .arg(&path)
        .args([
            "--sizes",
            "48x36,24x18",
            "--methods",
            "smooth,exact",
            "--csv",
        ])
        .arg(&csv)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for row in [
        "| 48x36 | smooth |",
        "| 48x36 | exact |",
        "| 24x18 | smooth |",
    ] {
        assert!(stdout.contains(row), "{row} missing in\n{stdout}");
    }
    // The setup by stage, one row per method, the stages adding up to the total; the
    // scene's meshes are built in, so no mesh file and no rate.
    assert!(
        stdout.contains(
            "| method | scene file s | OpenImageIO s | meshes s | maps s | materials s | \
             environment s | lights s | Embree s | total s | mesh files | mesh MB/s |"
        ),
        "{stdout}"
    );
    for method in ["smooth", "exact"] {
        let row = stdout
            .lines()
            .find(|l| l.starts_with(&format!("| {method} | ")) && l.ends_with("| 0 (0 B) | – |"))
            .unwrap_or_else(|| panic!("no setup row of {method} in\n{stdout}"));
        let cells: Vec<f64> = row
            .split('|')
            .filter_map(|c| c.trim().parse().ok())
            .collect();
        assert_eq!(cells.len(), 8 + 1, "{row}");
        let (stages, total) = (cells[..8].iter().sum::<f64>(), cells[8]);
        assert!((stages - total).abs() <= 0.005, "{row}");
        assert!(total > 0.0, "{row}");
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "width,height,method,setup_seconds,render_seconds,pndf_queries,queries_per_second,\
         glint_pixels,rel_l1,rel_rmse,mean_ratio"
    );
    assert_eq!(lines.len(), 1 + 2 * 2, "{text}");
    for (line, (w, h, m)) in lines[1..].iter().zip([
        ("48", "36", "smooth"),
        ("48", "36", "exact"),
        ("24", "18", "smooth"),
        ("24", "18", "exact"),
    ]) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!((f.len(), f[0], f[1], f[2]), (11, w, h, m), "{line}");
        let num = |i: usize| f[i].parse::<f64>().unwrap();
        if m == "exact" {
            assert_eq!((num(8), num(9), num(10)), (0.0, 0.0, 1.0), "{line}");
        } else {
            assert!(num(8) > 0.0 && num(8).is_finite(), "{line}");
        }
    }
    // Nothing but the CSV and the scene is left in the directory (no temporary file).
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn cli_names_bad_methods_and_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let path = scene_file(dir.path());
    for (flag, value, want) in [
        (
            "--methods",
            "smooth,nonsense",
            "unknown P-NDF method 'nonsense'",
        ),
        ("--methods", "reference", "'reference'"),
        ("--sizes", "48by36", "film size '48by36'"),
        ("--sizes", "0x36", "film size '0x36'"),
    ] {
        let out = glints()
            .args(["bench", "--scene"])
            .arg(&path)
            .args([flag, value])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flag} {value} succeeded");
        assert!(stderr.contains(want), "{flag} {value}: {stderr}");
    }
    // --sizes and --methods belong to --scene.
    let out = glints()
        .args(["bench", "--methods", "exact"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--scene"));
}

#[test]
fn seed_plate_scene_parses_and_renders() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/seed-plate.toml");
    // Smooth keeps this fast (the 2048² map is generated either way; exact at this tiny
    // film size would query footprints of hundreds of texels).
    let desc = file::load_with_method(&path, Some(Method::Smooth)).unwrap();
    assert_eq!((desc.film.width, desc.film.height), (800, 600));
    let Material::Glint(g) = &desc.materials[0] else {
        panic!("the plate is a glint material");
    };
    assert_eq!((g.map.width(), g.method), (2048, Method::Smooth));
    let device = Device::new().unwrap();
    let scene = desc.build(&device).unwrap();
    let camera = desc.camera.camera(40, 30).unwrap();
    let settings = RenderSettings {
        width: 40,
        height: 30,
        spp: 1,
        filter_sigma: desc.film.filter_sigma,
        mode: Mode::Pndf,
        integrator: glints::scene::Integrator::Direct,
        threads: 0,
        progress: false,
        tile_size: 16,
    };
    let (film, summary) = render(&scene, &camera, &settings).unwrap();
    assert!(summary.pndf_queries > 100, "{summary}");
    let sum: f64 = film.rgb.iter().flatten().map(|&v| v as f64).sum();
    assert!(sum > 0.0 && sum.is_finite(), "{sum}");
    let plate = primary_materials(&scene, &camera, 40, 30)
        .iter()
        .filter(|m| m.is_some())
        .count();
    assert!(plate > 100 && plate < 40 * 30, "{plate}");
}

#[test]
fn cli_benches_the_built_in_demo() {
    let dir = tempfile::tempdir().unwrap();
    let out = glints()
        .current_dir(dir.path())
        .args([
            "bench",
            "--scene",
            "demo",
            "--sizes",
            "16x12",
            "--methods",
            "smooth,exact",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("| 16x12 |"))
        .collect();
    assert_eq!(rows.len(), 2, "{stdout}");
    assert!(rows
        .iter()
        .any(|r| r.contains("| exact |") && r.contains("| 0.000e0 |")));
    let smooth = rows.iter().find(|r| r.contains("| smooth |")).unwrap();
    assert!(!smooth.contains("| 0.000e0 | 0.000e0 |"), "{smooth}");
}

#[test]
fn charts_never_replace_a_non_regular_file_or_leave_a_temporary() {
    use crate::bench::chart::{log_log_chart, Curve, LogAxis, Unit};
    let axis = LogAxis {
        desc: "x",
        unit: Unit::Count,
    };
    let dir = tempfile::tempdir().unwrap();
    let curves = [Curve {
        label: "a".into(),
        points: vec![(1.0, 1.0), (10.0, 0.1)],
    }];
    let fifo = dir.path().join("c.png");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let e = log_log_chart(&fifo, "t", axis, axis, &curves, &[]).unwrap_err();
    assert!(e.contains("not a regular file"), "{e}");
    let e = log_log_chart(&dir.path().join("no/c.png"), "t", axis, axis, &curves, &[]).unwrap_err();
    assert!(e.contains("does not exist"), "{e}");
    let good = dir.path().join("good.png");
    log_log_chart(&good, "t", axis, axis, &curves, &[]).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["c.png", "good.png"]);
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
}

#[test]
fn bench_film_sizes_share_the_render_caps() {
    assert_eq!("64x48".parse::<FilmSize>().unwrap(), size(64, 48));
    let e = "32768x32768".parse::<FilmSize>().unwrap_err();
    assert!(e.contains("pixels"), "{e}");
    let e = "40000x10".parse::<FilmSize>().unwrap_err();
    assert!(e.contains("32768"), "{e}");
}
