use glam::DVec2;
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::{Footprint, LodEvaluator, PndfConfig, PndfEvaluator, PndfQuery};
use std::sync::Arc;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let size: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(512);
    let kind: SurfaceKind = args
        .get(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(SurfaceKind::Scratches);
    let sigmas: Vec<f64> = args
        .get(3)
        .map(|s| s.split(',').map(|v| v.parse().unwrap()).collect())
        .unwrap_or(vec![1.0, 4.0, 16.0]);
    let thetas: Vec<f64> = args
        .get(4)
        .map(|s| s.split(',').map(|v| v.parse().unwrap()).collect())
        .unwrap_or(vec![0.0, 0.003, 0.01, 0.03, 0.1, 0.3]);
    let nfp: usize = args.get(5).map(|s| s.parse().unwrap()).unwrap_or(6);
    let sr: f64 = args.get(6).map(|s| s.parse().unwrap()).unwrap_or(0.005);
    let map = Arc::new(generate(kind, size, size, 1));
    let t = Instant::now();
    let lod = LodEvaluator::new(map, PndfConfig::default(), 0.0).unwrap();
    println!(
        "build {:.2}s fits {:.1} MB",
        t.elapsed().as_secs_f64(),
        lod.memory_bytes() as f64 / 1e6
    );
    for sigma in sigmas {
        let mut rng = Pcg32::new(42, sigma as u64);
        let mut fps = Vec::new();
        for _ in 0..nfp {
            let c = DVec2::new(rng.next_f64(), rng.next_f64()) * size as f64;
            let fp = Footprint::isotropic(c, sigma).unwrap();
            let mut pts = Vec::new();
            for i in 0..24 {
                let s = if i % 3 != 2 {
                    let (z1, z2) = rng.normal_pair();
                    lod.exact()
                        .mesh()
                        .normal_at(c + DVec2::new(z1, z2) * sigma)
                        .unwrap_or(DVec2::ZERO)
                } else {
                    let (r, a) = (
                        rng.next_f64().sqrt() * 0.3,
                        rng.next_f64() * std::f64::consts::TAU,
                    );
                    DVec2::new(r * a.cos(), r * a.sin())
                };
                pts.push(s);
            }
            fps.push((fp, pts));
        }
        let mut exact_vals = Vec::new();
        let t = Instant::now();
        for (fp, pts) in &fps {
            exact_vals.push(
                pts.iter()
                    .map(|s| {
                        lod.exact().eval(&PndfQuery {
                            footprint: *fp,
                            sigma_r: sr,
                            s: *s,
                        })
                    })
                    .collect::<Vec<_>>(),
            );
        }
        let te = t.elapsed().as_secs_f64() / (fps.len() * 24) as f64;
        println!(
            "σ={sigma}: exact {:.1} µs/q ({:.0} q/s)",
            te * 1e6,
            1.0 / te
        );
        for &theta in &thetas {
            let t = Instant::now();
            let mut errs = Vec::new();
            let mut st_nodes = 0;
            let mut st_cells = 0;
            let mut st_exact = 0;
            let mut est_sum = 0.0;
            let mut vals_all = Vec::new();
            for (fp, pts) in &fps {
                let vals: Vec<_> = pts
                    .iter()
                    .map(|s| {
                        let (v, st) = lod.eval_stats(
                            &PndfQuery {
                                footprint: *fp,
                                sigma_r: sr,
                                s: *s,
                            },
                            theta,
                            f64::INFINITY,
                        );
                        st_nodes += st.nodes;
                        st_cells += st.cells;
                        st_exact += st.exact_cells;
                        est_sum += st.estimate;
                        v
                    })
                    .collect();
                vals_all.push(vals);
            }
            let tl = t.elapsed().as_secs_f64() / (fps.len() * 24) as f64;
            for (vals, ex) in vals_all.iter().zip(&exact_vals) {
                let peak = ex.iter().cloned().fold(0.0, f64::max);
                let e = vals
                    .iter()
                    .zip(ex)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
                    / peak;
                errs.push(e);
            }
            let mean = errs.iter().sum::<f64>() / errs.len() as f64;
            let max = errs.iter().cloned().fold(0.0, f64::max);
            let nq = (fps.len() * 24) as f64;
            println!("  θ={theta}: {:.1} µs/q ({:.0} q/s, {:.1}× exact) err mean {:.2e} max {:.2e} | nodes {:.1} cells {:.1} exact cells {:.1} est {:.2e}", tl * 1e6, 1.0 / tl, te / tl, mean, max, st_nodes as f64 / nq, st_cells as f64 / nq, st_exact as f64 / nq, est_sum / nq);
        }
    }
}
