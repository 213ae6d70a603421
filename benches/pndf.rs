//! P-NDF query throughput (plain timing, one thread): `cargo bench --bench pndf`.
//!
//! Five parts (`PNDF_BENCH_PARTS`, comma-separated, default all):
//! - `index`: the position–normal index of a scratched map at 512², 2048² and 4096²: build
//!   time (all tiles, rayon) and memory.
//! - `dense`: a 2048² scratched map, σr = 0.005, `exact` at footprints σ = 1, 4, 16 texels.
//! - `sparse`: a 2048² rough map (a Gaussian random surface of 1024 cosines, slope std 0.4
//!   per axis), σr = 0.001, `exact` and `auto` at σ = 4, 16, 64 texels.
//! - `auto`: `lod` (default θ), `auto` (1 %), `prefiltered` (1 %, what its queries reach of
//!   the pyramid built first, timed and measured apart, no memory budget) and `auto` with
//!   `prefilter = true` (the same pyramid) against `exact` on the scratched map at σ = 1, 4, 16, 64, 256
//!   (exact's footprint cut-off lowered where its κ = 5 region would exceed the work cap,
//!   so the reference is never narrowed; below κp = 3.5, σ = 1024 on 2048², no errors are given):
//!   footprints with 8 half vectors each, error per
//!   footprint `max |ΔD| / max D` over its 8 points (mean and max over footprints, and the
//!   share of queries within 1 % and 2 %).
//! - `overlaps`: what binning the interpolant's normals exactly would cost: per triangle
//!   (k = 4) of the 2048² scratched and bumpy maps, the bins of width σr/2 and σr its normal
//!   image covers (by area and by bounding box) at σr = 0.005 and 0.02, and the whole map's
//!   triangle × bin overlaps (a sample of 256² cells, scaled).
//!
//! Half vectors are half drawn from the footprint's own normals (the interpolant at a point
//! drawn from it) and half uniform on the disk of radius 0.95 (mostly outside its normal
//! range). Queries per CPU-second (the query thread's own run time, Linux) is the column to
//! compare on a loaded machine. Environment: `PNDF_BENCH_SIZE` (map side of `dense`,
//! `sparse` and `auto`, default 2048), `PNDF_BENCH_QUERIES` (queries per σ of `dense` and
//! `sparse` at σ ≤ 4, default 20000; a tenth at 16, a hundredth at 64),
//! `PNDF_BENCH_FOOTPRINTS` (footprints of `auto` at σ = 1 and 4, default 250; a tenth at 16,
//! a hundredth beyond, at least 3), `PNDF_BENCH_AUTO_KIND` and
//! `PNDF_BENCH_AUTO_SIGMA_R` (the map and σr of `auto`, default scratches and 0.005),
//! `PNDF_BENCH_AUTO_SIGMAS` (the footprints of `auto`, texels, default `1,4,16,64,256`),
//! `PNDF_BENCH_DUMP` (a file to write every `dense`
//! answer to, one `σ index D` line per query with `D` in full precision, to compare builds).

use glam::DVec2;
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::{
    method, ExactEvaluator, Footprint, Method, MethodOptions, NormalMap, PndfConfig, PndfEvaluator,
    PndfQuery, PrefilteredEvaluator,
};
use std::sync::Arc;
use std::time::Instant;

fn env<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let parts: String = env(
        "PNDF_BENCH_PARTS",
        "index,dense,sparse,auto,overlaps".to_string(),
    );
    let size: usize = env("PNDF_BENCH_SIZE", 2048);
    let queries: usize = env("PNDF_BENCH_QUERIES", 20000);
    let has = |p: &str| parts.split(',').any(|q| q == p);
    if has("index") {
        index_table();
    }
    if has("overlaps") {
        overlaps_table();
    }
    if has("dense") || has("auto") {
        let map = timed_map(SurfaceKind::Scratches, size);
        let exact = built(&map);
        if has("dense") {
            println!("\nexact, {size}² scratches, σr = 0.005");
            let mut dump = std::env::var("PNDF_BENCH_DUMP").ok().map(|p| {
                std::io::BufWriter::new(std::fs::File::create(p).expect("PNDF_BENCH_DUMP"))
            });
            throughput_table(
                &[("exact", &exact)],
                &exact,
                size,
                0.005,
                &[1.0, 4.0, 16.0],
                queries,
                dump.as_mut(),
            );
        }
        if has("auto") {
            let kind: SurfaceKind = env("PNDF_BENCH_AUTO_KIND", SurfaceKind::Scratches);
            let sr: f64 = env("PNDF_BENCH_AUTO_SIGMA_R", 0.005);
            println!("\nlod, auto and prefiltered, {size}² {kind}, σr = {sr}");
            if kind == SurfaceKind::Scratches {
                lod_and_auto(&map, &exact, size, sr);
            } else {
                let map = timed_map(kind, size);
                lod_and_auto(&map, &built(&map), size, sr);
            }
        }
    }
    if has("sparse") {
        let map = timed_map(SurfaceKind::Rough, size);
        let exact = built(&map);
        let auto = method::build(Method::Auto, map.clone(), &MethodOptions::default()).unwrap();
        warm(auto.as_ref(), size);
        println!("\nexact and auto, {size}² rough (slope std 0.4), σr = 0.001");
        throughput_table(
            &[("exact", &exact), ("auto", auto.as_ref())],
            &exact,
            size,
            0.001,
            &[4.0, 16.0, 64.0],
            queries,
            None,
        );
    }
}

fn timed_map(kind: SurfaceKind, size: usize) -> Arc<NormalMap> {
    let t = Instant::now();
    let map = Arc::new(generate(kind, size, size, 1));
    println!(
        "{kind} map {size}² generated in {:.2} s",
        t.elapsed().as_secs_f64()
    );
    map
}

/// `exact` over `map` with every tile of its index built (so the timed queries do not
/// build tiles on first touch; the `index` part times that).
fn built(map: &Arc<NormalMap>) -> ExactEvaluator {
    let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
    exact.index().build_all();
    exact
}

/// One query per 32 × 32 texels, so an evaluator's lazily built structures are built
/// before it is timed.
fn warm(ev: &dyn PndfEvaluator, size: usize) {
    use rayon::prelude::*;
    (0..(size / 32) * (size / 32))
        .into_par_iter()
        .for_each(|k| {
            let c = DVec2::new((k % (size / 32)) as f64, (k / (size / 32)) as f64) * 32.0;
            ev.eval(&PndfQuery {
                footprint: Footprint::isotropic(c + DVec2::splat(16.0), 2.0).unwrap(),
                sigma_r: 0.01,
                s: DVec2::ZERO,
            });
        });
}

/// Build time and memory of the index of every tile.
fn index_table() {
    println!(
        "| map | cells | index build s (rayon, {} threads) | index MB | bytes/cell |",
        rayon::current_num_threads()
    );
    println!("|---|---|---|---|---|");
    for size in [512, 2048, 4096] {
        let map = Arc::new(generate(SurfaceKind::Scratches, size, size, 1));
        let exact = ExactEvaluator::new(map, PndfConfig::default()).unwrap();
        let t = Instant::now();
        exact.index().build_all();
        let secs = t.elapsed().as_secs_f64();
        let bytes = exact.index().memory_bytes();
        println!(
            "| {size}² scratches | {} | {secs:.2} | {:.1} | {:.1} |",
            size * size,
            bytes as f64 / 1e6,
            bytes as f64 / (size * size) as f64
        );
    }
}

/// This thread's CPU time (Linux `/proc/thread-self/schedstat`), which the other loads of a
/// shared machine disturb less than wall time; `None` elsewhere.
/// The `overlaps` part: bins per triangle and triangle × bin overlaps of an exact binning.
fn overlaps_table() {
    use glints::ndf::mesh::CellVertices;
    let n = 2048usize;
    let sample = 256usize;
    let maps =
        [SurfaceKind::Scratches, SurfaceKind::Bumps].map(|kind| (kind, built(&timed_map(kind, n))));
    println!("\nnormal bins per k = 4 triangle, {n}² maps (a {sample}² sample of cells, scaled)");
    println!("| map, σr | bin width | bins per triangle (image area / bounding box) | overlaps, whole map (by area / by box) |");
    println!("|---|---|---|---|");
    for (kind, exact) in &maps {
        let mesh = exact.mesh();
        let mut cv = CellVertices::default();
        for sr in [0.005, 0.02] {
            for (label, w) in [("σr / 2", sr / 2.0), ("σr", sr)] {
                let (mut boxes, mut area, mut triangles) = (0.0f64, 0.0f64, 0.0f64);
                for cj in 0..sample {
                    for ci in 0..sample {
                        // Cells spread over the map (7 is prime to 2048).
                        mesh.cell_vertices((ci * 7) as i64, (cj * 7) as i64, &mut cv);
                        for i00 in (0..4).flat_map(|b| (0..4).map(move |a| b * 5 + a)) {
                            for t in [[i00, i00 + 1, i00 + 5], [i00 + 1, i00 + 6, i00 + 5]] {
                                let p = t.map(|i| cv.n[i] / w);
                                let (lo, hi) = (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
                                let span = hi.floor() - lo.floor() + DVec2::ONE;
                                boxes += span.x * span.y;
                                area += (p[1] - p[0]).perp_dot(p[2] - p[0]).abs() / 2.0;
                                triangles += 1.0;
                            }
                        }
                    }
                }
                let scale = (n * n) as f64 / (sample * sample) as f64;
                println!(
                    "| {kind}, {sr} | {label} | {:.1} / {:.0} | {:.1e} / {:.1e} |",
                    area / triangles,
                    boxes / triangles,
                    area * scale,
                    boxes * scale
                );
            }
        }
    }
}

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

/// Queries per second of each method at each σ (the same queries for every method): `n`
/// queries at σ ≤ 4, a tenth at 16, a hundredth beyond.
fn throughput_table(
    methods: &[(&str, &dyn PndfEvaluator)],
    exact: &ExactEvaluator,
    size: usize,
    sr: f64,
    sigmas: &[f64],
    n: usize,
    mut dump: Option<&mut std::io::BufWriter<std::fs::File>>,
) {
    println!("| σ (texels) | method | queries | queries/s (1 core) | µs/query | queries/CPU-s | mean D |");
    println!("|---|---|---|---|---|---|---|");
    for &sigma in sigmas {
        let mut rng = Pcg32::new(42, sigma as u64);
        let count = match sigma {
            s if s > 32.0 => (n / 100).max(1),
            s if s > 8.0 => (n / 10).max(1),
            _ => n,
        };
        let queries: Vec<PndfQuery> = (0..count)
            .map(|i| {
                let c = DVec2::new(rng.next_f64(), rng.next_f64()) * size as f64;
                let footprint = Footprint::isotropic(c, sigma).unwrap();
                let s = half_vector(&mut rng, exact, c, sigma, i % 2 == 0);
                PndfQuery {
                    footprint,
                    sigma_r: sr,
                    s,
                }
            })
            .collect();
        for (name, ev) in methods {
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
                "| {sigma} | {name} | {count} | {:.0} | {:.1} | {} | {:.3e} |",
                count as f64 / secs,
                secs * 1e6 / count as f64,
                cpu.map_or("-".to_string(), |c| format!("{:.0}", count as f64 / c)),
                sum / count as f64
            );
        }
    }
}

/// `lod` and `auto` against `exact` on groups of 8 half vectors per footprint.
fn lod_and_auto(map: &Arc<NormalMap>, exact: &ExactEvaluator, size: usize, sr: f64) {
    let footprints: usize = env("PNDF_BENCH_FOOTPRINTS", 250);
    let options = MethodOptions::default();
    let t = Instant::now();
    let lod = method::build(Method::Lod, map.clone(), &options).unwrap();
    println!("\nlod: build {:.2} s", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let auto = method::build(Method::Auto, map.clone(), &options).unwrap();
    warm(auto.as_ref(), size);
    println!(
        "auto: build {:.2} s (every tile)",
        t.elapsed().as_secs_f64()
    );
    let prefiltered = PrefilteredEvaluator::new(map.clone(), options.config, options.tolerance)
        .expect("default subdivision");
    let with_prefilter = MethodOptions {
        prefilter: true,
        ..options
    };
    // Shares the pyramid `prefiltered` builds (one per map and bin width).
    let auto_prefilter = method::build(Method::Auto, map.clone(), &with_prefilter).unwrap();
    glints::ndf::prefilter::set_prefilter_memory_budget(usize::MAX);
    println!("| σ (texels) | method | queries | queries/s (1 core) | µs/query | queries/CPU-s | err mean | err max | queries within 1 % | within 2 % |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let sigmas: String = env("PNDF_BENCH_AUTO_SIGMAS", "1,4,16,64,256".to_string());
    let sigmas: Vec<f64> = sigmas
        .split(',')
        .map(|v| {
            v.trim()
                .parse()
                .expect("PNDF_BENCH_AUTO_SIGMAS: texels, comma-separated")
        })
        .collect();
    for sigma in sigmas {
        // Fewer footprints the wider they are: all at σ ≤ 4, a tenth at 16, a hundredth beyond.
        let div = if sigma <= 4.0 {
            1
        } else if sigma <= 16.0 {
            10
        } else {
            100
        };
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
        // The reference must see the whole footprint: at σ = 256 on 2048² its κ = 5 region
        // exceeds exact's work cap and would be narrowed, so κp is lowered until it fits.
        let cap = glints::ndf::MAX_REGION_TEXELS.max((size * size) as f64);
        let kappa_p = (cap / (4.0 * sigma * sigma)).sqrt().min(5.0) * 0.999;
        // Below κp = 3.5 the region misses over 0.2 % of the footprint's mass: no reference.
        let sound = kappa_p >= 3.5;
        let fitted;
        let reference_exact = if kappa_p < 5.0 * 0.999 {
            println!("| {sigma} | exact: κp = {kappa_p:.2}, so its region fits the work cap | | | | | | | | |");
            if !sound {
                println!("| {sigma} | no sound reference at κp = {kappa_p:.2}: errors not given | | | | | | | | |");
            }
            let config = PndfConfig {
                kappa_p,
                ..PndfConfig::default()
            };
            fitted = ExactEvaluator::with_index(exact.index().clone(), config);
            &fitted
        } else {
            exact
        };
        let methods: [(&str, &dyn PndfEvaluator); 5] = [
            ("exact", reference_exact),
            ("lod", lod.as_ref()),
            ("auto", auto.as_ref()),
            ("prefiltered", &prefiltered),
            ("auto, prefilter = true", auto_prefilter.as_ref()),
        ];
        for (name, ev) in methods {
            if name == "prefiltered" {
                // Build what these queries reach of the pyramid first (timed apart).
                let t = Instant::now();
                let cpu0 = thread_cpu_seconds();
                let before = prefiltered.pyramids().memory_bytes();
                for q in groups.iter().flatten() {
                    ev.eval(q);
                }
                let cpu = thread_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
                println!(
                    "| {sigma} | prefiltered: pyramid built | {:.2} s ({} CPU-s) | {:.1} MB | | | | | | |",
                    t.elapsed().as_secs_f64(),
                    cpu.map_or("?".to_string(), |c| format!("{c:.2}")),
                    (prefiltered.pyramids().memory_bytes() - before) as f64 / 1e6
                );
            }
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
            let within = |tol: f64| per_query.iter().flatten().filter(|&&e| e <= tol).count();
            let q = (n * 8) as f64;
            let accuracy = if sound {
                format!(
                    "{:.2e} | {:.2e} | {:.1} % | {:.1} %",
                    errs.iter().sum::<f64>() / errs.len() as f64,
                    errs.iter().cloned().fold(0.0, f64::max),
                    100.0 * within(0.01) as f64 / q,
                    100.0 * within(0.02) as f64 / q
                )
            } else {
                "- | - | - | -".to_string()
            };
            println!(
                "| {sigma} | {name} | {} | {:.0} | {:.1} | {} | {accuracy} |",
                n * 8,
                q / secs,
                secs * 1e6 / q,
                cpu.map_or("-".to_string(), |c| format!("{:.0}", q / c)),
            );
        }
    }
}
