//! One-sample images with the half vector turning across each pixel's footprint, against
//! the per-ray reference (every sub-pixel ray with its own hit, view and light direction):
//! a glinty plane (≈ 3 texels per pixel) and a magnified one (≈ 0.5 texel per pixel) of
//! smooth hammered metal under a point light. The constant half vector (Yan et al. 2014's
//! model, `half_vector = "constant"`) is the negative control.

mod render_support;

use glints::io::read_exr_rgb_window;
use glints::render::{Film, Mode};
use glints::scene::file::parse;
use glints::scene::SceneDesc;
use render_support::render_desc_with;
use std::path::Path;

/// A `width × height` view of a hammered plate (a `size`² map) around a point light's
/// reflection; `tiling` sets the texels per pixel, `half_vector` is the material's key line.
fn plate_text(size: usize, tiling: f64, sigma_r: f64, half_vector: &str, width: usize) -> String {
    format!(
        r#"
[camera]
position = [0.0, 2.6, 2.0]
look_at = [0.17, 0.0, 0.19]
fov = 5
[film]
width = {width}
height = {height}
[materials.plate]
type = "glint"
metal = "aluminium"
procedural = {{ kind = "hammered", size = {size}, seed = 3 }}
sigma_r = {sigma_r}
tiling = {tiling}
{half_vector}
[[objects]]
mesh = "plane"
material = "plate"
[[lights]]
type = "point"
position = [0.3, 2.0, -1.2]
intensity = 20
"#,
        height = width * 3 / 4
    )
}

/// The 32×24 plate of a 1024² map with `half_vector = "{half_vector}"`.
fn plate(tiling: f64, sigma_r: f64, half_vector: &str) -> SceneDesc {
    let line = format!("half_vector = \"{half_vector}\"");
    parse(
        &plate_text(1024, tiling, sigma_r, &line, 32),
        Path::new("."),
    )
    .unwrap()
}

/// The relative RMS error of `image` against the reference `truth` over the luminance of
/// every pixel, the reference's own noise (its per-pixel variance of the mean) taken out:
/// `√max(0, mean((a − r)²) − mean(var r)) / mean(r)`; and the relative error of the mean.
fn error(image: &Film, truth: &Film) -> (f64, f64) {
    let lum = |p: [f32; 3]| (p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0;
    let n = truth.rgb.len() as f64;
    let (mut sq, mut var, mut mean_a, mut mean_r) = (0.0, 0.0, 0.0, 0.0);
    for ((a, r), v) in image.rgb.iter().zip(&truth.rgb).zip(&truth.mean_variance) {
        let (a, r) = (lum(*a), lum(*r));
        sq += (a - r) * (a - r);
        // The variance of a channel mean of three: the three channels' variances over 9
        // bound it (they are correlated, so take the sum over 3).
        var += (v[0] as f64 + v[1] as f64 + v[2] as f64) / 3.0;
        mean_a += a;
        mean_r += r;
    }
    let rel = ((sq - var) / n).max(0.0).sqrt() / (mean_r / n);
    (rel, mean_a / mean_r - 1.0)
}

/// On both plates the turning half vector's one-sample image is within a small error of the
/// per-ray truth and its mean within 1 %, while the constant half vector is several times
/// further off and brighter on the glinty plate; the half vector's turning is what the
/// image-space tables in docs/PERFORMANCE.md measure at full size.
#[test]
fn one_sample_images_follow_the_per_ray_reference_when_the_half_vector_turns() {
    for (name, tiling, sigma_r, bound) in [
        ("glinty", 0.5, 0.005, 0.08),
        ("magnified", 0.08, 0.004, 0.05),
    ] {
        let truth = render_desc_with(
            &plate(tiling, sigma_r, "turning"),
            Mode::Reference {
                rays_per_pixel: 16384,
            },
            1,
        );
        let turning = render_desc_with(&plate(tiling, sigma_r, "turning"), Mode::Pndf, 1);
        let constant = render_desc_with(&plate(tiling, sigma_r, "constant"), Mode::Pndf, 1);
        let (e_turn, m_turn) = error(&turning, &truth);
        let (e_const, m_const) = error(&constant, &truth);
        eprintln!(
            "{name}: turning {:.2} % (mean {:+.2} %), constant {:.2} % (mean {:+.2} %)",
            100.0 * e_turn,
            100.0 * m_turn,
            100.0 * e_const,
            100.0 * m_const
        );
        assert!(
            e_turn <= bound,
            "{name}: turning half vector {e_turn} > {bound}"
        );
        assert!(m_turn.abs() <= 0.01, "{name}: mean off by {m_turn}");
        assert!(
            e_const >= 3.0 * e_turn.max(0.02),
            "{name}: the constant half vector ({e_const}) must fail where the turning one \
             ({e_turn}) passes"
        );
    }
}

/// The CLI turns the half vector by default, as `half_vector = "turning"` does, and
/// `--constant-half-vector` renders what `half_vector = "constant"` does.
#[test]
fn the_cli_turns_the_half_vector_by_default_and_holds_it_constant_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let scene = |half_vector: &str| {
        let path = dir.path().join(format!("{}.toml", half_vector.len()));
        std::fs::write(&path, plate_text(256, 0.25, 0.005, half_vector, 16)).unwrap();
        path
    };
    let render = |scene: &Path, out: &str, flag: Option<&str>| {
        let out = dir.path().join(out);
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_glints"));
        cmd.arg("render")
            .arg(scene)
            .arg("-o")
            .arg(&out)
            .arg("--quiet");
        if let Some(f) = flag {
            cmd.arg(f);
        }
        assert!(cmd.status().unwrap().success());
        read_exr_rgb_window(&out).unwrap().rgb
    };
    let default = render(&scene(""), "default.exr", None);
    let turning = render(&scene("half_vector = \"turning\""), "turning.exr", None);
    let constant_key = render(&scene("half_vector = \"constant\""), "key.exr", None);
    let constant_flag = render(&scene(""), "flag.exr", Some("--constant-half-vector"));
    assert_eq!(default, turning);
    assert_eq!(constant_key, constant_flag);
    assert_ne!(
        default, constant_flag,
        "the half vector's turning changes nothing here"
    );
}
