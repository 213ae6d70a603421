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

use glam::DVec2;
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::{ExactEvaluator, Footprint, PndfConfig, PndfEvaluator, PndfQuery};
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
    println!(
        "hierarchy: build {:.2} s (rayon, {} threads), {:.1} MB",
        t.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
        ev.hierarchy().memory_bytes() as f64 / 1e6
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
                let s = if i % 2 == 0 {
                    // A normal the footprint sees.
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
                };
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
}

/// This thread's CPU time (Linux `/proc/thread-self/schedstat`), which the other loads of a
/// shared machine disturb less than wall time; `None` elsewhere.
fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}
