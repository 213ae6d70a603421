//! Inner-kernel timings (plain timing mains, one thread): `cargo bench --bench kernels`.
//!
//! Owen's T, one triangle mass (exact via Owen's T, yan14 via the piecewise-quadratic erf),
//! and one full P-NDF query per method on a 256² scratched map (σ = 2 texels, σr = 0.005).

use glam::DVec2;
use glints::ndf::gauss::{
    bvn_triangle_probability, bvn_triangle_probability_fast, bvn_triangle_probability_with, owens_t,
};
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::smooth::SmoothEvaluator;
use glints::ndf::yan14::yan14_triangle_probability;
use glints::ndf::{
    AutoEvaluator, ExactEvaluator, Footprint, PndfConfig, PndfEvaluator, PndfQuery, Yan14Evaluator,
};
use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

fn time(name: &str, n: usize, mut f: impl FnMut(usize) -> f64) {
    let t = Instant::now();
    let mut sum = 0.0;
    for i in 0..n {
        sum += f(i);
    }
    let ns = t.elapsed().as_secs_f64() * 1e9 / n as f64;
    black_box(sum);
    println!("| {name} | {n} | {ns:.1} |");
}

fn main() {
    let mut rng = Pcg32::new(1, 2);
    let args: Vec<(f64, f64)> = (0..4096)
        .map(|_| (4.0 * rng.next_f64(), 3.0 * rng.next_f64()))
        .collect();
    let tris: Vec<[DVec2; 3]> = (0..4096)
        .map(|_| {
            let mut v = || DVec2::new(4.0 * rng.next_f64() - 2.0, 4.0 * rng.next_f64() - 2.0);
            [v(), v(), v()]
        })
        .collect();
    println!("| kernel | calls | ns/call |\n|---|---|---|");
    time("owens_t(h, a)", 2_000_000, |i| {
        let (h, a) = args[i % 4096];
        owens_t(black_box(h), black_box(a))
    });
    time("triangle mass, exact (Owen's T)", 1_000_000, |i| {
        let t = tris[i % 4096];
        bvn_triangle_probability(t[0], t[1], t[2])
    });
    time(
        "triangle mass, exact fast (AVX2 exp if detected)",
        1_000_000,
        |i| {
            let t = tris[i % 4096];
            bvn_triangle_probability_fast(t[0], t[1], t[2])
        },
    );
    time("triangle mass, exact fast, scalar exp", 1_000_000, |i| {
        let t = tris[i % 4096];
        bvn_triangle_probability_with(t[0], t[1], t[2], false)
    });
    time("triangle mass, yan14", 1_000_000, |i| {
        let t = tris[i % 4096];
        yan14_triangle_probability(t[0], t[1], t[2])
    });
    let map = Arc::new(generate(SurfaceKind::Scratches, 256, 256, 1));
    let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
    let yan = Yan14Evaluator::new(map.clone(), PndfConfig::default()).unwrap();
    let smooth = SmoothEvaluator::new(map.clone());
    let auto = AutoEvaluator::new(map.clone(), exact.clone(), 0.01).unwrap();
    let queries: Vec<PndfQuery> = (0..512)
        .map(|_| {
            let c = DVec2::new(rng.next_f64(), rng.next_f64()) * 256.0;
            let footprint = Footprint::isotropic(c, 2.0).unwrap();
            let s = exact.mesh().normal_at(c).unwrap_or(DVec2::ZERO);
            PndfQuery {
                footprint,
                sigma_r: 0.005,
                s,
            }
        })
        .collect();
    let methods: [(&str, &dyn PndfEvaluator, usize); 4] = [
        ("query, exact", &exact, 200),
        ("query, yan14", &yan, 200),
        ("query, smooth", &smooth, 1_000_000),
        ("query, auto", &auto, 200),
    ];
    for (name, e, n) in methods {
        time(name, n, |i| e.eval(&queries[i % queries.len()]));
    }
}
