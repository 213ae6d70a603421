//! `glints render SCENE.toml` on the example scene under `scenes/`, and on a scene with an
//! OBJ mesh written here: both load, render tiny through the CLI entry point, and give a
//! lit image with glints (P-NDF queries made, non-black pixels) and both output files.

use glints::render::cli::{run_render, RenderArgs};
use std::path::{Path, PathBuf};

fn args(scene: PathBuf, output: PathBuf) -> RenderArgs {
    RenderArgs {
        scene: Some(scene),
        output,
        png: None,
        width: Some(48),
        height: Some(36),
        spp: None,
        method: None,
        tolerance: None,
        lod_threshold: None,
        threads: 0,
        quiet: true,
        compare_smooth: false,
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
