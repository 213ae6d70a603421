//! P-NDF query throughput (plain timing, one thread): `cargo bench --bench pndf`.
//!
//! A 2048² scratched map, footprints σ = 1, 4, 16 texels, σr = 0.005, half vectors half
//! drawn from the footprint's own normals (inside its normal range) and half uniform on the
//! disk (mostly outside it). Also the hierarchy's build time and memory. Queries per
//! CPU-second (the query thread's own run time, Linux) is the column to compare on a loaded
//! machine. Environment:
//! `PNDF_BENCH_SIZE` (map side, default 2048), `PNDF_BENCH_QUERIES` (queries at σ = 1 and 4,
//! default 20000; a tenth at σ = 16), `PNDF_BENCH_DUMP` (a file to write every answer to,
//! one `σ index D` line per query with `D` in full precision, to compare two builds).
//!
//! Then `lod` (default θ) and `auto` (1 %) against `exact` at σ = 1, 4, 16, 64: footprints
//! with 8 half vectors each (4 on the footprint's own normals, 4 uniform on the disk), error
//! per footprint `max |ΔD| / max D` over its 8 points (mean and max over footprints).
//! `PNDF_BENCH_FOOTPRINTS` sets the footprints at σ = 1 and 4 (default 250; a tenth at 16,
//! a hundredth at 64, at least 3).

use glam::DVec2;
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::{
    method, ExactEvaluator, Footprint, Method, MethodOptions, PndfConfig, PndfEvaluator, PndfQuery,
};
use std::sync::Arc;
use std::time::Instant;

fn main() {
    let size = std::env::var("PNDF_BENCH_SIZE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2048);
    // Queries per σ for σ = 1 and 4 (a tenth of it for σ = 16).
    let queries_per_sigma: usize = std::env::var("PNDF_BENCH_QUERIES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20000);
    let t = Instant::now();
    let map = Arc::new(generate(SurfaceKind::Scratches, size, size, 1));
    println!(
        "map {size}² generated in {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let t = Instant::now();
    let ev = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
    ev.index().build_all();
    println!(
        "position–normal index: build {:.2} s (rayon, {} threads), {:.1} MB",
        t.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
        ev.index().memory_bytes() as f64 / 1e6
    );
    let sr = 0.005;
    let mut dump = std::env::var("PNDF_BENCH_DUMP")
        .ok()
        .map(|p| std::io::BufWriter::new(std::fs::File::create(p).expect("PNDF_BENCH_DUMP")));
    println!("| σ (texels) | queries | queries/s (1 core) | µs/query | queries/CPU-s | mean D |");
    println!("|---|---|---|---|---|---|");
    for sigma in [1.0, 4.0, 16.0] {
        let mut rng = Pcg32::new(42, sigma as u64);
        let n = if sigma > 8.0 {
            (queries_per_sigma / 10).max(1)
        } else {
            queries_per_sigma
        };
        let queries: Vec<PndfQuery> = (0..n)
            .map(|i| {
                let c = DVec2::new(rng.next_f64(), rng.next_f64()) * size as f64;
                let footprint = Footprint::isotropic(c, sigma).unwrap();
                let s = half_vector(&mut rng, &ev, c, sigma, i % 2 == 0);
                PndfQuery {
                    footprint,
                    sigma_r: sr,
                    s,
                }
            })
            .collect();
        let mut answers = vec![0.0; queries.len()];
        let t = Instant::now();
        let cpu0 = thread_cpu_seconds();
        for (q, a) in queries.iter().zip(answers.iter_mut()) {
            *a = ev.eval(q);
        }
        let secs = t.elapsed().as_secs_f64();
        let cpu = thread_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
        let sum: f64 = answers.iter().sum();
        if let Some(f) = dump.as_mut() {
            use std::io::Write;
            for (i, a) in answers.iter().enumerate() {
                writeln!(f, "{sigma} {i} {a:e}").expect("PNDF_BENCH_DUMP write");
            }
        }
        println!(
            "| {sigma} | {n} | {:.0} | {:.1} | {} | {:.3e} |",
            n as f64 / secs,
            secs * 1e6 / n as f64,
            cpu.map_or("-".to_string(), |c| format!("{:.0}", n as f64 / c)),
            sum / n as f64
        );
    }
    lod_and_auto(&map, &ev, size);
}

/// This thread's CPU time (Linux `/proc/thread-self/schedstat`), which the other loads of a
/// shared machine disturb less than wall time; `None` elsewhere.
fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// A half vector for a footprint at `c` of width `sigma`: a normal the footprint sees (the
/// interpolant at a point drawn from it) when `own`, else uniform on the disk of radius 0.95.
fn half_vector(rng: &mut Pcg32, ev: &ExactEvaluator, c: DVec2, sigma: f64, own: bool) -> DVec2 {
    if own {
        let (z1, z2) = rng.normal_pair();
        ev.mesh()
            .normal_at(c + DVec2::new(z1, z2) * sigma)
            .unwrap_or(DVec2::ZERO)
    } else {
        let (r, a) = (
            rng.next_f64().sqrt() * 0.95,
            rng.next_f64() * std::f64::consts::TAU,
        );
        DVec2::new(r * a.cos(), r * a.sin())
    }
}

/// `lod` and `auto` against `exact` on groups of 8 half vectors per footprint.
fn lod_and_auto(map: &Arc<glints::ndf::NormalMap>, exact: &ExactEvaluator, size: usize) {
    let footprints: usize = std::env::var("PNDF_BENCH_FOOTPRINTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(250);
    let options = MethodOptions::default();
    let t = Instant::now();
    let lod = method::build(Method::Lod, map.clone(), &options).unwrap();
    println!("\nlod: build {:.2} s", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let auto = method::build(Method::Auto, map.clone(), &options).unwrap();
    println!("auto: build {:.2} s", t.elapsed().as_secs_f64());
    let sr = 0.005;
    println!("| σ (texels) | method | queries | queries/s (1 core) | µs/query | queries/CPU-s | err mean | err max | queries within 1 % |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (sigma, div) in [(1.0, 1), (4.0, 1), (16.0, 10), (64.0, 100)] {
        let mut rng = Pcg32::new(7, sigma as u64);
        let n = (footprints / div).max(3);
        let groups: Vec<Vec<PndfQuery>> = (0..n)
            .map(|_| {
                let c = DVec2::new(rng.next_f64(), rng.next_f64()) * size as f64;
                let footprint = Footprint::isotropic(c, sigma).unwrap();
                (0..8)
                    .map(|i| {
                        let s = half_vector(&mut rng, exact, c, sigma, i < 4);
                        PndfQuery {
                            footprint,
                            sigma_r: sr,
                            s,
                        }
                    })
                    .collect()
            })
            .collect();
        let mut reference = Vec::new();
        let methods: [(&str, &dyn PndfEvaluator); 3] = [
            ("exact", exact),
            ("lod", lod.as_ref()),
            ("auto", auto.as_ref()),
        ];
        for (name, ev) in methods {
            let t = Instant::now();
            let cpu0 = thread_cpu_seconds();
            let answers: Vec<Vec<f64>> = groups
                .iter()
                .map(|g| g.iter().map(|q| ev.eval(q)).collect())
                .collect();
            let secs = t.elapsed().as_secs_f64();
            let cpu = thread_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
            if name == "exact" {
                reference = answers.clone();
            }
            // Per query |ΔD| / max D of its footprint.
            let per_query: Vec<Vec<f64>> = answers
                .iter()
                .zip(&reference)
                .map(|(a, r)| {
                    let peak = r.iter().cloned().fold(0.0, f64::max).max(1e-300);
                    a.iter().zip(r).map(|(x, y)| (x - y).abs() / peak).collect()
                })
                .collect();
            let errs: Vec<f64> = per_query
                .iter()
                .map(|e| e.iter().cloned().fold(0.0, f64::max))
                .collect();
            let within = per_query.iter().flatten().filter(|&&e| e <= 0.01).count();
            let q = (n * 8) as f64;
            println!(
                "| {sigma} | {name} | {} | {:.0} | {:.1} | {} | {:.2e} | {:.2e} | {:.1} % |",
                n * 8,
                q / secs,
                secs * 1e6 / q,
                cpu.map_or("-".to_string(), |c| format!("{:.0}", q / c)),
                errs.iter().sum::<f64>() / errs.len() as f64,
                errs.iter().cloned().fold(0.0, f64::max),
                100.0 * within as f64 / q
            );
        }
    }
}
