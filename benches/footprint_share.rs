//! Where the P-NDF render and brute force part on a grazing, environment-lit glint plane:
//! the scene of `tests/render_integrators.rs` (bumps, silver, σr = 0.08, the sky without
//! its sun, 8×8 pixels), rendered with the pixel filter (σf = 0.5 px) carried by sub-pixel
//! jitter, by the footprint, or split evenly (the renderer's choice), against brute force.
//! Prints, per setup, each 4×4 block's ratio to brute force with its z score, and each
//! pixel row's ratio. Accuracy, not speed: `cargo bench --bench footprint_share` (about two
//! minutes on two cores). Table and reading: `docs/PERFORMANCE.md`.

use glints::integrators::path;
use glints::integrators::{Counters, LookupKind, Strategy};
use glints::ndf::rng::Pcg32;
use glints::scene::file::parse;
use glints::scene::SceneDesc;
use glints::trace::Device;
use std::path::Path;

/// The test's scene with camera `position`, vertical `fov`, plane `scale` and map `tiling`,
/// and the sky's sun off.
fn scene(position: &str, fov: f64, scale: f64, tiling: f64) -> String {
    let text = include_str!("../tests/render_support/glint_sky.toml");
    let mut out = text.to_string();
    for (from, to) in [
        (
            "position = [0, 1.2, 2]\n",
            format!("position = {position}\n"),
        ),
        ("fov = 30\n", format!("fov = {fov}\n")),
        ("scale = 2\n", format!("scale = {scale}\n")),
        ("tiling = 0.25\n", format!("tiling = {tiling}\n")),
        ("sun_radiance = 4\n", "sun_radiance = 0\n".to_string()),
    ] {
        assert!(out.contains(from), "glint_sky.toml lost its line {from:?}");
        out = out.replace(from, &to);
    }
    out
}

/// Per pixel (row-major) mean and variance of the mean of `spp` MIS samples: sub-pixel
/// jitter of std `jitter` pixels, and `footprint` the footprint's filter std (pixels), or
/// `None` for brute force (`G_r` around the one normal each ray hits).
fn render(desc: &SceneDesc, spp: u32, jitter: f64, footprint: Option<f64>) -> Vec<(f64, f64)> {
    let device = Device::new().unwrap();
    let scene = desc.build(&device).unwrap();
    let (w, h) = (desc.film.width, desc.film.height);
    let camera = desc.camera.camera(w, h).unwrap();
    let mut counters = Counters::default();
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let mut rng = Pcg32::new((y * w + x) as u64, footprint.is_some() as u64);
            let (mut s, mut s2) = (0.0, 0.0);
            for _ in 0..spp {
                let (jx, jy) = rng.normal_pair();
                let (px, py) = (x as f64 + 0.5 + jx * jitter, y as f64 + 0.5 + jy * jitter);
                let ray = camera.generate_ray(px, py, [0.5, 0.5]);
                let kind = match footprint {
                    Some(filter_sigma) => LookupKind::Footprint {
                        ray: &ray,
                        filter_sigma,
                    },
                    None => LookupKind::PointNormal,
                };
                let l = path::radiance(
                    &scene,
                    &ray,
                    kind,
                    2,
                    Strategy::Mis,
                    &mut rng,
                    &mut counters,
                );
                s += l.y;
                s2 += l.y * l.y;
            }
            let n = spp as f64;
            let mean = s / n;
            out.push((mean, (s2 / n - mean * mean).max(0.0) / (n - 1.0)));
        }
    }
    out
}

/// Sums of pixels into groups (`group(x, y)`, `groups` of them, `size` pixels each):
/// mean and variance of the mean per group.
fn groups(
    px: &[(f64, f64)],
    groups: usize,
    size: f64,
    group: impl Fn(usize, usize) -> usize,
) -> Vec<(f64, f64)> {
    let mut g = vec![(0.0, 0.0); groups];
    for (k, (m, v)) in px.iter().enumerate() {
        let i = group(k % 8, k / 8);
        g[i].0 += m / size;
        g[i].1 += v / (size * size);
    }
    g
}

fn main() {
    let sf = 0.5;
    let half = sf / std::f64::consts::SQRT_2;
    let spp = 2048;
    println!("| setup | filter carried by | block ratios to brute force (z) | row ratios, top to bottom |");
    println!("|---|---|---|---|");
    for (setup, text) in [
        (
            "4-unit plane, far edge in the top row",
            scene("[0, 1.2, 2]", 30.0, 2.0, 0.25),
        ),
        (
            "40-unit plane (same texel density)",
            scene("[0, 1.2, 2]", 30.0, 20.0, 2.5),
        ),
        (
            "40-unit plane, camera 10× farther, fov 3°",
            scene("[0, 12, 20]", 3.0, 20.0, 2.5),
        ),
    ] {
        let desc = parse(&text, Path::new(".")).unwrap();
        let brute = render(&desc, 4 * spp, sf, None);
        let blocks = |p: &[(f64, f64)]| groups(p, 4, 16.0, |x, y| (y / 4) * 2 + x / 4);
        let rows = |p: &[(f64, f64)]| groups(p, 8, 8.0, |_, y| y);
        for (carrier, jitter, footprint) in [
            ("jitter", sf, 1e-3),
            ("both (renderer)", half, half),
            ("footprint", 1e-3, sf),
        ] {
            let pndf = render(&desc, spp, jitter, Some(footprint));
            let b: Vec<String> = blocks(&pndf)
                .iter()
                .zip(blocks(&brute))
                .map(|(a, r)| {
                    format!(
                        "{:.3} ({:+.1})",
                        a.0 / r.0,
                        (a.0 - r.0) / (a.1 + r.1).sqrt()
                    )
                })
                .collect();
            let r: Vec<String> = rows(&pndf)
                .iter()
                .zip(rows(&brute))
                .map(|(a, r)| format!("{:.3}", a.0 / r.0))
                .collect();
            println!(
                "| {setup} | {carrier} | {} | {} |",
                b.join(" "),
                r.join(" ")
            );
        }
    }
}
