//! The P-NDF render (the `exact` evaluator) against the brute-force reference render (many
//! sub-pixel rays, each shading with `G_r` at the one interpolated normal it hits), on a
//! small glinty plane: checks footprints from ray differentials, `Σ = σf² Juv Juvᵀ`, the
//! filter and the frames, end to end with the real evaluator.

use glam::{DVec2, DVec3};
use glints::bsdf::{GlintConductor, Material, Metal, UvTransform};
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::{Method, MethodOptions};
use glints::render::{render, Mode, RenderSettings};
use glints::scene::light::Light;
use glints::scene::{meshes as mesh, CameraSpec, FilmSpec, Object, SceneDesc};
use glints::trace::Device;
use std::sync::Arc;

#[test]
fn pndf_render_matches_brute_force_reference() {
    let map = Arc::new(generate(SurfaceKind::Bumps, 64, 64, 5));
    let sigma_r = 0.05;
    let mut glint = GlintConductor::new(
        Metal::Silver.ior(),
        map,
        sigma_r,
        Method::Exact,
        &MethodOptions::default(),
    )
    .unwrap();
    glint.uv_transform = UvTransform::tiling(DVec2::splat(2.0));
    let material = Material::Glint(glint);
    let mut plane = mesh::plane();
    mesh::transform_mesh(
        &mut plane,
        mesh::transform_matrix(DVec3::ZERO, DVec3::new(0.0, 15.0, 0.0), DVec3::splat(1.0)),
    );
    let (w, h) = (32, 24);
    let desc = SceneDesc {
        integrator: glints::scene::Integrator::Direct,
        camera: CameraSpec {
            position: DVec3::new(0.0, 1.2, 1.6),
            look_at: DVec3::ZERO,
            up: DVec3::Y,
            fov_deg: 30.0,
            aperture_radius: 0.0,
            focus_distance: 1.0,
        },
        film: FilmSpec {
            width: w,
            height: h,
            filter_sigma: 0.5,
            spp: 1,
            background: DVec3::ZERO,
        },
        objects: vec![Object {
            name: "plane".into(),
            mesh: plane,
            material: 0,
        }],
        materials: vec![material],
        lights: vec![Light::Point {
            position: DVec3::new(0.1, 1.2, -1.4),
            intensity: DVec3::splat(4.0),
        }],
        setup: Default::default(),
    };
    let device = Device::new().unwrap();
    let scene = desc.build(&device).unwrap();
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
        tile_size: 8,
    };
    let (pndf, summary) = render(&scene, &camera, &settings).unwrap();
    assert!(summary.pndf_queries > (w * h / 2) as u64);
    let rays = 2048;
    let (reference, _) = render(
        &scene,
        &camera,
        &RenderSettings {
            mode: Mode::Reference {
                rays_per_pixel: rays,
            },
            ..settings
        },
    )
    .unwrap();
    // Per pixel (green channel): z = (P-NDF − reference) / σ_ref, with σ_ref the
    // reference's standard error (floored at 2% of the image mean for near-constant pixels).
    let g = |f: &glints::render::Film, i: usize| f.rgb[i][1] as f64;
    let n = w * h;
    let mean = |f: &glints::render::Film| (0..n).map(|i| g(f, i)).sum::<f64>() / n as f64;
    let mean_ref = mean(&reference);
    assert!(mean_ref > 1e-3, "the test scene is black ({mean_ref})");
    let floor = 0.02 * mean_ref;
    let se_mean = (0..n)
        .map(|i| reference.mean_variance[i][1] as f64)
        .sum::<f64>()
        .sqrt()
        / n as f64;
    // (image mean, rms z, pixels beyond 4σ) of a P-NDF render against the reference.
    let compare = |pndf: &glints::render::Film| {
        let mut z2 = 0.0;
        let mut outliers = 0;
        for i in 0..n {
            let se = (reference.mean_variance[i][1] as f64).sqrt().max(floor);
            let z = (g(pndf, i) - g(&reference, i)) / se;
            z2 += z * z;
            if z.abs() > 4.0 {
                outliers += 1;
            }
        }
        (mean(pndf), (z2 / n as f64).sqrt(), outliers)
    };
    let (mean_pndf, rms_z, outliers) = compare(&pndf);
    eprintln!(
        "mean P-NDF {mean_pndf:.5} reference {mean_ref:.5} (± {se_mean:.5}), rms z {rms_z:.2}, {outliers} of {n} pixels beyond 4σ"
    );
    // Tolerances: image means within 4 standard errors + 1%; per-pixel rms z < 1.5 and at
    // most 2% of pixels beyond 4σ. Measured with `exact` (the half vector turning across
    // each footprint, as the reference's rays see it): means 0.5009 vs 0.5011 ± 0.0023,
    // rms z 0.93, 2 of 768 pixels beyond 4σ; with the half vector held constant over the
    // footprint it was rms z 1.78 and 3.5% beyond 4σ.
    assert!(
        (mean_pndf - mean_ref).abs() < 4.0 * se_mean + 0.01 * mean_ref,
        "image means differ: {mean_pndf} vs {mean_ref} ± {se_mean}"
    );
    assert!(rms_z < 1.5, "per-pixel rms z {rms_z}");
    assert!(
        outliers <= n * 2 / 100,
        "{outliers} of {n} pixels beyond 4σ"
    );

    // The comparison is sharp enough to see a footprint twice too wide (σf = 1 px for the
    // P-NDF against 0.5 px for the reference).
    let (wide, _) = render(
        &scene,
        &camera,
        &RenderSettings {
            filter_sigma: 1.0,
            ..settings
        },
    )
    .unwrap();
    let (_, rms_wide, outliers_wide) = compare(&wide);
    eprintln!("footprint twice too wide: rms z {rms_wide:.2}, {outliers_wide} beyond 4σ");
    assert!(
        rms_wide > 2.0 * rms_z && outliers_wide > 3 * outliers,
        "a footprint twice too wide passes: rms z {rms_wide}, {outliers_wide} beyond 4σ"
    );
}
