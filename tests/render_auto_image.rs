//! Image-level check of `auto`'s error estimate: on the seed plate with a 256² map
//! (scratched aluminium, σr = 0.005, point light), `auto` at 1 % renders within 1 %
//! of `exact` in relative L1 over the plate, and the same `auto` with settings far looser
//! than the tolerance allows (a deliberately optimistic estimate) does not — so the check
//! has teeth.

use glints::bsdf::Material;
use glints::ndf::{AutoEvaluator, ExactEvaluator, Method, PndfConfig};
use glints::render::renderer::{render, Mode, RenderSettings};
use glints::scene::file::parse_with_method;
use glints::scene::SceneDesc;
use glints::trace::Device;
use std::path::Path;
use std::sync::Arc;

/// `scenes/seed-plate.toml` with its 2048² map at 256² (same scratches, seed, σr, light).
fn plate() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/seed-plate.toml");
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.contains("size = 2048"),
        "the seed plate's map size moved"
    );
    text.replace("size = 2048", "size = 256")
}

/// The plate rendered at 80×60 (footprints of ≈ 1–4 texels).
fn render_plate(desc: &SceneDesc, device: &Device) -> Vec<f64> {
    render_plate_at(desc, device, 80, 60)
}

/// The plate rendered at `w × h`.
fn render_plate_at(desc: &SceneDesc, device: &Device, w: usize, h: usize) -> Vec<f64> {
    let scene = desc.build(device).unwrap();
    let camera = desc.camera.camera(w, h).unwrap();
    let settings = RenderSettings {
        width: w,
        height: h,
        spp: 1,
        filter_sigma: 0.5,
        mode: Mode::Pndf,
        integrator: glints::scene::Integrator::Direct,
        threads: 0,
        progress: false,
        tile_size: 16,
    };
    let (film, _) = render(&scene, &camera, &settings).unwrap();
    film.rgb
        .iter()
        .flat_map(|p| p.iter().map(|&v| v as f64))
        .collect()
}

/// `Σ |a − b| / Σ |b|` (the background is black, so this is over the plate's pixels).
fn rel_l1(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum();
    d / b.iter().map(|y| y.abs()).sum::<f64>()
}

#[test]
fn auto_image_is_within_its_tolerance_and_a_loose_budget_is_not() {
    let device = Device::new().unwrap();
    let base = Path::new(".");
    let exact = render_plate(
        &parse_with_method(&plate(), base, Some(Method::Exact)).unwrap(),
        &device,
    );
    assert!(exact.iter().any(|&v| v > 0.0), "the plate is lit");
    let auto_desc = parse_with_method(&plate(), base, Some(Method::Auto)).unwrap();
    let auto = render_plate(&auto_desc, &device);
    let err = rel_l1(&auto, &exact);
    eprintln!("auto: relative L1 {err:e}");
    assert!(err <= 0.01, "auto at 1 %: relative L1 {err}");
    // The same auto with settings far looser than the tolerance allows (cut-offs at 1.5,
    // every triangle up to 20σr wide a lobe), claimed to meet it.
    let mut loose_desc = auto_desc;
    for m in &mut loose_desc.materials {
        if let Material::Glint(g) = m {
            let config = PndfConfig {
                kappa_p: 1.5,
                kappa_r: 1.5,
                ..PndfConfig::default()
            };
            let accurate = ExactEvaluator::new(g.map.clone(), config)
                .unwrap()
                .with_lobe_ratio(20.0);
            g.evaluator = Arc::new(AutoEvaluator::new(g.map.clone(), accurate, 0.01).unwrap());
        }
    }
    let loose = render_plate(&loose_desc, &device);
    let err = rel_l1(&loose, &exact);
    eprintln!("loose: relative L1 {err:e}");
    assert!(
        err > 0.01,
        "the loose budget passes too ({err}): the check has no teeth"
    );
}

/// The `prefilter` key: the plate with a 512² bumpy map at σr = 0.05 rendered at 16×12, so
/// its footprints span tens of texels. With `prefilter = true`, `auto` answers them from the
/// prefiltered pyramid (it builds super-tiles; without the key it builds none) and the image
/// is within 1 % of `exact`'s in relative L1.
#[test]
fn prefilter_key_renders_from_the_pyramid_within_the_tolerance() {
    use glints::ndf::prefilter::prefilter_memory_kept;
    let device = Device::new().unwrap();
    let base = Path::new(".");
    let text = plate()
        .replace(
            "kind = \"scratches\", size = 256",
            "kind = \"bumps\", size = 512",
        )
        .replace("sigma_r = 0.005", "sigma_r = 0.05");
    assert!(text.contains("bumps") && text.contains("0.05"), "{text}");
    let on = text.replace("sigma_r = 0.05", "sigma_r = 0.05\nprefilter = true");
    let (w, h) = (16, 12);
    let exact_desc = parse_with_method(&text, base, Some(Method::Exact)).unwrap();
    let exact = render_plate_at(&exact_desc, &device, w, h);
    assert!(exact.iter().any(|&v| v > 0.0), "the plate is lit");
    let before = prefilter_memory_kept();
    let off = parse_with_method(&text, base, None).unwrap();
    render_plate_at(&off, &device, w, h);
    assert_eq!(
        prefilter_memory_kept(),
        before,
        "auto without the key built a pyramid"
    );
    let on = parse_with_method(&on, base, None).unwrap();
    let got = render_plate_at(&on, &device, w, h);
    assert!(
        prefilter_memory_kept() > before,
        "auto with the key built no pyramid"
    );
    let err = rel_l1(&got, &exact);
    eprintln!("auto, prefilter = true: relative L1 {err:e}");
    assert!(err <= 0.01, "auto with the prefilter: relative L1 {err}");
}
