//! Rendering a scene description and the image statistics the `render_*` tests compare.
#![allow(dead_code)]

use glints::render::{render, Film, Mode, RenderSettings};
use glints::scene::SceneDesc;
use glints::trace::Device;

/// `desc` rendered at its film size with `mode` and `spp` samples per pixel, its own
/// integrator, 8-pixel tiles.
pub fn render_desc_with(desc: &SceneDesc, mode: Mode, spp: u32) -> Film {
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
        threads: 0,
        progress: false,
        tile_size: 8,
    };
    render(&scene, &camera, &settings).unwrap().0
}

/// `desc` rendered as its file says: P-NDF, the film's samples per pixel.
pub fn render_desc(desc: &SceneDesc) -> Film {
    render_desc_with(desc, Mode::Pndf, desc.film.spp)
}

/// Image mean of channel `c` and its standard error (from the per-pixel variances).
pub fn mean_and_se(film: &Film, c: usize) -> (f64, f64) {
    let n = film.rgb.len() as f64;
    let mean = film.rgb.iter().map(|p| p[c] as f64).sum::<f64>() / n;
    let var: f64 = film.mean_variance.iter().map(|v| v[c] as f64).sum();
    (mean, var.sqrt() / n)
}
