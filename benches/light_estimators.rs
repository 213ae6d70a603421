//! Time to 1 % noise, P-NDF against brute force, and the cost of a glint material against a
//! smooth conductor, for the estimator chosen per light (`docs/sampling.md`). Information,
//! not a test: `cargo bench --bench light_estimators` (several minutes on two cores).
//! Table and reading: `docs/PERFORMANCE.md`, "Light estimators".
//!
//! Scenes: the sky demo (`glints render --demo sky` at 400×300: the sky as an environment
//! map, the sun as a 0.27° directional light, path traced with three segments) seen through
//! a 32×32-pixel window on the scratched plate; the same under a constant environment
//! alone (the sky's mean radiance, no sun); and the environment-lit glint plane of
//! `tests/render_integrators.rs` (32×32 pixels, direct lighting). The cost per camera
//! sample compares glint and smooth conductors: the sky demo (against its smooth
//! baseline) and `scenes/env-sphere.toml` against `scenes/env-sphere-smooth.toml` (a rough
//! map's sphere under a sky with a sun, path traced with six segments).
//!
//! Noise: each render gives every pixel's variance of the mean; times the samples per
//! pixel, that is the variance `v_i` of one sample. With `μ_i` brute force's pixel means
//! (the truth both estimate), the window's relative variance of one sample is
//! `r = Σ v_i / Σ μ_i²`, the samples a pixel needs for 1 % relative noise `r / 10⁻⁴`, and its
//! time for 1 % those samples × the measured time per sample (the render's wall time over
//! its samples, one thread). Times are the process's CPU time (`CLOCK_PROCESS_CPUTIME_ID`),
//! so another load on the machine does not enter them.

use glam::DVec3;
use glints::lights::{Environment, Light};
use glints::ndf::Method;
use glints::render::{render_window, Film, Mode, PixelWindow, RenderSettings};
use glints::scene::demo::demo_sky_scene;
use glints::scene::file::parse;
use glints::scene::SceneDesc;
use glints::trace::Device;
use std::path::Path;
use std::sync::Arc;

/// The process's CPU time, seconds.
fn cpu_seconds() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid out-pointer for the clock's value.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// One render of `window`: per pixel (mean, variance of one sample) of the green channel,
/// and the CPU time per sample (seconds).
fn render(desc: &SceneDesc, window: PixelWindow, mode: Mode, spp: u32) -> (Vec<(f64, f64)>, f64) {
    let device = Device::new().unwrap();
    let scene = desc.build(&device).unwrap();
    let (w, h) = (desc.film.width, desc.film.height);
    let camera = desc.camera.camera(w, h).unwrap();
    let settings = RenderSettings {
        width: w,
        height: h,
        spp,
        filter_sigma: desc.film.filter_sigma,
        mode,
        integrator: desc.integrator,
        threads: 1,
        progress: false,
        tile_size: 16,
    };
    let start = cpu_seconds();
    let (film, _): (Film, _) =
        render_window(&scene, &camera, &settings, window, &|_| true).unwrap();
    let seconds = cpu_seconds() - start;
    let n = match mode {
        Mode::Pndf => spp,
        Mode::Reference { rays_per_pixel } => rays_per_pixel,
    } as f64;
    let px = film
        .rgb
        .iter()
        .zip(&film.mean_variance)
        .map(|(m, v)| (m[1] as f64, v[1] as f64 * n))
        .collect::<Vec<_>>();
    let samples = n * px.len() as f64;
    (px, seconds / samples)
}

/// Relative variance of one sample over the window, against the truth `truth`.
fn relative_variance(px: &[(f64, f64)], truth: &[(f64, f64)]) -> f64 {
    let v: f64 = px.iter().map(|p| p.1).sum();
    let m2: f64 = truth.iter().map(|p| p.0 * p.0).sum();
    v / m2
}

/// Prints the table rows comparing the P-NDF render (`spp`) with brute force (`rays`) of
/// `desc` in `window`; returns brute force's time for 1 % over the P-NDF's.
fn compare(name: &str, desc: &SceneDesc, window: PixelWindow, spp: u32, rays: u32) -> f64 {
    let mut reference = desc.clone();
    reference.set_method(Method::Reference).unwrap();
    let (pndf, t_pndf) = render(desc, window, Mode::Pndf, spp);
    let (brute, t_brute) = render(
        &reference,
        window,
        Mode::Reference {
            rays_per_pixel: rays,
        },
        1,
    );
    let mean = |px: &[(f64, f64)]| px.iter().map(|p| p.0).sum::<f64>() / px.len() as f64;
    let mut out = [0.0; 2];
    for (k, (label, px, t, n)) in [
        ("P-NDF", &pndf, t_pndf, spp),
        ("brute force", &brute, t_brute, rays),
    ]
    .into_iter()
    .enumerate()
    {
        let r = relative_variance(px, &brute);
        let samples = r / 1e-4;
        out[k] = samples * t;
        println!(
            "| {name} | {label} | {n} | {:.4} | {:.3} | {:.0} | {:.2} | {:.3} |",
            mean(px),
            r.sqrt(),
            samples,
            t * 1e6,
            out[k]
        );
    }
    let ratio = out[1] / out[0];
    println!("| {name} | brute force / P-NDF time for 1 % | | | | | | **{ratio:.2}** |");
    ratio
}

/// The CPU time per camera sample (µs) of `desc` rendered in `window` with `spp`.
fn cost(desc: &SceneDesc, window: PixelWindow, spp: u32) -> f64 {
    render(desc, window, Mode::Pndf, spp).1 * 1e6
}

fn main() {
    let sky = demo_sky_scene(400, 300).unwrap();
    let plate = PixelWindow {
        x0: 352,
        y0: 208,
        x1: 384,
        y1: 240,
    };
    let mut constant = sky.clone();
    constant.lights = vec![Light::Environment(Arc::new(Environment::Constant {
        radiance: DVec3::new(0.5, 0.55, 0.6),
    }))];
    let glint_sky = parse(
        &include_str!("../tests/render_support/glint_sky.toml")
            .replace("width = 8", "width = 32")
            .replace("height = 8", "height = 32"),
        Path::new("."),
    )
    .unwrap();
    println!("| scene | renderer | samples per pixel | window mean | relative σ of one sample | samples for 1 % | µs per sample | s per pixel for 1 % |");
    println!("|---|---|---|---|---|---|---|---|");
    compare("sky demo, plate window (sky + sun)", &sky, plate, 64, 4096);
    compare(
        "plate window, constant environment",
        &constant,
        plate,
        64,
        1024,
    );
    compare(
        "environment-lit glint plane (tests)",
        &glint_sky,
        PixelWindow::full(32, 32),
        64,
        256,
    );
    println!();
    println!("| scene | glint µs per camera sample | smooth µs per camera sample | ratio |");
    println!("|---|---|---|---|");
    let frame = PixelWindow::full(400, 300);
    let scene = |name: &str| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(name);
        parse(
            &std::fs::read_to_string(&path).unwrap(),
            path.parent().unwrap(),
        )
        .unwrap()
    };
    let (sphere, sphere_smooth) = (scene("env-sphere.toml"), scene("env-sphere-smooth.toml"));
    for (name, desc, smooth, window, spp) in [
        (
            "sky demo, plate window",
            &sky,
            sky.with_smooth_baseline(),
            plate,
            16,
        ),
        (
            "sky demo, whole frame (400×300)",
            &sky,
            sky.with_smooth_baseline(),
            frame,
            1,
        ),
        (
            "env-sphere.toml vs env-sphere-smooth.toml (100×100)",
            &sphere,
            sphere_smooth,
            PixelWindow::full(100, 100),
            4,
        ),
    ] {
        let glint = cost(desc, window, spp);
        let smooth = cost(&smooth, window, spp);
        println!(
            "| {name} | {glint:.2} | {smooth:.2} | **{:.2}** |",
            glint / smooth
        );
    }
}
