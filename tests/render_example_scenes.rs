//! `glints render SCENE.toml` on the example scene under `scenes/`, the half-vector scenes
//! and a scene with an OBJ mesh written here: they load, render tiny through the CLI entry
//! point, and give a lit image with glints (P-NDF queries made, non-black pixels) and both
//! output files.

/// `glints render`'s entry point, compiled in from the binary: the CLI is not part of the
/// library.
#[allow(dead_code)]
#[path = "../src/bin/glints/cli"]
mod cli {
    pub mod farm;
    pub mod render;
}

use cli::render::{run_render, RenderArgs};
use std::path::{Path, PathBuf};

fn args(scene: PathBuf, output: PathBuf) -> RenderArgs {
    RenderArgs {
        scene: Some(scene),
        output,
        width: Some(48),
        height: Some(36),
        spp: None,
        method: None,
        tolerance: None,
        lod_threshold: None,
        integrator: None,
        max_depth: None,
        quiet: true,
        ..RenderArgs::default()
    }
}

/// Mean green value of an EXR written by `glints render`.
fn exr_mean(path: &Path) -> f64 {
    let img = glints::io::read_image(path).unwrap();
    assert_eq!((img.width, img.height, img.channels), (48, 36, 3));
    let px = img.pixels.iter().skip(1).step_by(3);
    px.map(|&v| v as f64).sum::<f64>() / (img.width * img.height) as f64
}

#[test]
fn example_scene_renders() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/example.toml");
    let out = dir.path().join("example.exr");
    let summary = run_render(&args(scene, out.clone())).unwrap();
    assert!(summary.pndf_queries > 500, "{summary}");
    assert!(
        dir.path().join("example.png").is_file(),
        "PNG next to the EXR"
    );
    let mean = exr_mean(&out);
    assert!(mean > 1e-3 && mean.is_finite(), "image mean {mean}");
}

/// The half-vector scenes (`glints bench --image`'s, docs/PERFORMANCE.md "The half vector
/// across a pixel") load and render at 48×36 (their 160×120 view through larger pixels)
/// with glints: one P-NDF query per pixel, and a few pixels far brighter than the mean.
#[test]
fn half_vector_scenes_render_with_glints() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["glinty", "magnified", "slopes"] {
        let scene =
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/half-vector-{name}.toml"));
        let out = dir.path().join(format!("{name}.exr"));
        let summary = run_render(&args(scene, out.clone())).unwrap();
        assert_eq!(summary.pndf_queries, 48 * 36, "{name}: {summary}");
        let mean = exr_mean(&out);
        let brightest = exr_pixels(&out).into_iter().fold(0.0f32, f32::max) as f64;
        assert!(mean > 0.0 && mean.is_finite(), "{name}: image mean {mean}");
        assert!(
            brightest > 20.0 * mean,
            "{name}: brightest {brightest}, mean {mean}"
        );
    }
}

#[test]
fn obj_scene_renders() {
    let dir = tempfile::tempdir().unwrap();
    // A 2×2 quad in the xz plane with UVs and normals, two triangles.
    std::fs::write(
        dir.path().join("quad.obj"),
        "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\n\
         vt 0 1\nvt 1 1\nvt 1 0\nvt 0 0\nvn 0 1 0\n\
         f 1/1/1 3/3/1 2/2/1\nf 1/1/1 4/4/1 3/3/1\n",
    )
    .unwrap();
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/example.toml"))
            .unwrap()
            .replace("mesh = \"plane\"", "mesh = \"quad.obj\"");
    assert!(text.contains("quad.obj"));
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let out = dir.path().join("obj.exr");
    let summary = run_render(&args(scene, out.clone())).unwrap();
    assert!(summary.pndf_queries > 500, "{summary}");
    let mean = exr_mean(&out);
    assert!(mean > 1e-3 && mean.is_finite(), "image mean {mean}");
}

/// All pixels of an EXR written by `glints render`.
fn exr_pixels(path: &Path) -> Vec<f32> {
    glints::io::read_image(path).unwrap().pixels
}

#[test]
fn lod_threshold_flag_reaches_the_materials() {
    use glints::ndf::Method;
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("plate.toml");
    std::fs::write(
        &scene,
        r#"
[camera]
position = [0.0, 2.2, 3.2]
look_at = [0.0, 0.0, 0.0]
fov = 40
[materials.plate]
type = "glint"
metal = "aluminium"
procedural = { kind = "bumps", size = 64, seed = 7 }
sigma_r = 0.02
[[objects]]
mesh = "plane"
material = "plate"
scale = 2
[[lights]]
type = "point"
position = [0.0, 2.0, -2.0]
intensity = 30
"#,
    )
    .unwrap();
    let render = |name: &str, method: Method, lod_threshold: Option<f64>| {
        let out = dir.path().join(format!("{name}.exr"));
        let a = RenderArgs {
            method: Some(method),
            lod_threshold,
            width: Some(24),
            height: Some(18),
            ..args(scene.clone(), out.clone())
        };
        run_render(&a).unwrap();
        exr_pixels(&out)
    };
    let exact = render("exact", Method::Exact, None);
    // θ = 0 is exact, pixel for pixel.
    assert_eq!(render("lod0", Method::Lod, Some(0.0)), exact);
    // A huge θ patches everything it can: a different image, finite and ≥ 0, whose energy
    // (patches keep each node's footprint mass) stays near exact's.
    let coarse = render("lod-coarse", Method::Lod, Some(1e6));
    assert_ne!(coarse, exact);
    assert!(coarse.iter().all(|v| v.is_finite() && *v >= 0.0));
    let sum = |v: &[f32]| v.iter().map(|&x| x as f64).sum::<f64>();
    let ratio = sum(&coarse) / sum(&exact);
    eprintln!("coarse/exact energy {ratio}");
    assert!((ratio - 1.0).abs() < 0.25, "energy ratio {ratio}");
    // An invalid threshold is an error naming it.
    let a = RenderArgs {
        method: Some(Method::Lod),
        lod_threshold: Some(-1.0),
        ..args(scene.clone(), dir.path().join("bad.exr"))
    };
    let err = run_render(&a).unwrap_err();
    assert!(err.contains("lod threshold"), "{err}");
}

/// `--index-memory 0` (no index tile kept) renders the same image as no bound: tiles are
/// rebuilt per query instead.
#[test]
fn index_memory_flag_bounds_the_index_and_keeps_the_image() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/example.toml");
    let render = |name: &str, index_memory: Option<f64>| {
        let out = dir.path().join(format!("{name}.exr"));
        let a = RenderArgs {
            index_memory,
            width: Some(32),
            height: Some(24),
            ..args(scene.clone(), out.clone())
        };
        run_render(&a).unwrap();
        exr_pixels(&out)
    };
    let bounded = render("bounded", Some(0.0));
    glints::ndf::map::index::set_index_memory_budget(usize::MAX);
    let free = render("free", None);
    assert_eq!(bounded, free);
    assert!(free.iter().any(|&v| v > 0.0));
    let bad = RenderArgs {
        index_memory: Some(-1.0),
        ..args(scene.clone(), dir.path().join("bad.exr"))
    };
    let err = run_render(&bad).unwrap_err();
    assert!(err.contains("--index-memory"), "{err}");
}
