//! OpenImageIO is loaded on first use: a render that reads and writes no image through it
//! never maps its libraries (about 0.4 s of start-up), one that reads a PNG normal map
//! does, and one whose images are all common EXRs (read by the `exr` crate) does not.
//! Checked from the dynamic loader's own log (`LD_DEBUG=libs`) of the CLI process.

use std::path::Path;
use std::process::Command;

const SCENE: &str = r#"
[camera]
position = [0.0, 1.5, 2.0]
look_at = [0.0, 0.0, 0.0]
fov = 40
[film]
width = 8
height = 8
[materials.plate]
type = "glint"
metal = "aluminium"
MAP
sigma_r = 0.02
[[objects]]
mesh = "plane"
material = "plate"
[[lights]]
type = "point"
position = [0.0, 2.0, -2.0]
intensity = 30
"#;

/// Renders `scene` (written into `dir`) with the loader's library log on; returns the log.
fn render_logging_libraries(dir: &Path, scene: &str) -> String {
    let path = dir.join("scene.toml");
    std::fs::write(&path, scene).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_glints"))
        .args(["render", path.to_str().unwrap(), "-o"])
        .arg(dir.join("out.exr"))
        .env("LD_DEBUG", "libs")
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "render failed: {log}");
    assert!(dir.join("out.exr").is_file());
    log
}

#[test]
fn openimageio_is_loaded_only_when_an_image_is_read() {
    let dir = tempfile::tempdir().unwrap();
    // The log names every library the loader opens (Embree at least).
    let procedural = render_logging_libraries(
        dir.path(),
        &SCENE.replace("MAP", "procedural = { kind = \"bumps\", size = 32 }"),
    );
    assert!(
        procedural.contains("libembree"),
        "no loader log: {procedural}"
    );
    assert!(
        !procedural.contains("libOpenImageIO"),
        "a procedural render loaded OpenImageIO"
    );
    // A 4×4 map tilted along +x, written as a PNG without OpenImageIO.
    let file = std::fs::File::create(dir.path().join("tilt.png")).unwrap();
    let mut png = png::Encoder::new(std::io::BufWriter::new(file), 4, 4);
    png.set_color(png::ColorType::Rgb);
    let texel = [140u8, 128, 254];
    let mut writer = png.write_header().unwrap();
    writer.write_image_data(&texel.repeat(16)).unwrap();
    writer.finish().unwrap();
    let from_file = render_logging_libraries(
        dir.path(),
        &SCENE.replace("MAP", "normal_map = \"tilt.png\""),
    );
    assert!(
        from_file.contains("libOpenImageIO"),
        "reading a PNG normal map did not load OpenImageIO"
    );
    // The same map as a half-float RGB EXR (ZIP, scan lines), and a sky from an EXR too.
    let tilt = [0.1f32, 0.0, 0.99];
    exr::prelude::write_rgb_file(dir.path().join("tilt.exr"), 4, 4, |_, _| {
        let [r, g, b] = tilt.map(exr::prelude::f16::from_f32);
        (r, g, b)
    })
    .unwrap();
    exr::prelude::write_rgb_file(dir.path().join("sky.exr"), 8, 4, |x, _| {
        (x as f32 * 0.1, 0.5f32, 1.0f32)
    })
    .unwrap();
    let exr_scene = SCENE.replace("MAP", "normal_map = \"tilt.exr\"")
        + "[[lights]]\ntype = \"envmap\"\nfile = \"sky.exr\"\n";
    let from_exr = render_logging_libraries(dir.path(), &exr_scene);
    assert!(from_exr.contains("libembree"), "no loader log: {from_exr}");
    assert!(
        !from_exr.contains("libOpenImageIO"),
        "reading EXR images loaded OpenImageIO"
    );
}
