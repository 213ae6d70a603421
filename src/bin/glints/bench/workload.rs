//! The P-NDF workload of `glints bench` and `glints chart`: queries per second, error
//! against a converged reference and memory per method over a fixed, seeded workload; the
//! stability table (`--stability`): the failure cases of docs/design.md §7.
//!
//! **Workload.** For each map (`scratches`, `brushed`, `bumps`, `flakes`, each at every size
//! asked for, seed 1) `footprints` footprints: centre uniform on the map, major standard
//! deviation log-uniform in `[σ_min, σ_max]` texels, minor = major × U(0.25, 1), random
//! angle, `σr` log-uniform in `[0.001, 0.02]`; all from `Pcg32(seed)`. Each footprint is
//! queried at 64 half vectors: 32 normals of the interpolant at footprint samples, jittered
//! by `σr` (so thin P-NDFs are hit), and an 8×4 grid over the smooth lobe
//! (`μ ± 3√(C + σr²)` from the smooth moments).
//!
//! **Error.** Per footprint `max_s |D − D_ref| / max_s D_ref` over its points (the metric of
//! [`glints::ndf::auto`]); the table gives its mean and maximum over footprints. `D_ref` is
//! the Monte Carlo reference with `reference_samples` samples shared by the points (default
//! 1e7), cached under
//! `target/glints-cache/` keyed by every workload parameter.
//!
//! **Time.** Every method's queries run on one thread (a one-thread rayon pool).

use glam::DVec2;
use glints::ndf::auto::{AutoChoice, AutoEvaluator};
use glints::ndf::lod::{LodEvaluator, DEFAULT_LOD_THRESHOLD};
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::smooth::SmoothEvaluator;
use glints::ndf::wu25::DEFAULT_LOD_THRESHOLD as WU25_LOD_THRESHOLD;
use glints::ndf::yan16::{Yan16Evaluator, DEFAULT_RATE};
use glints::ndf::{method, Method, MethodOptions};
use glints::ndf::{
    ExactEvaluator, Footprint, NormalMap, PndfConfig, PndfEvaluator, PndfQuery, ReferenceEvaluator,
    Yan14Evaluator,
};
use glints::ndf::{PrefilteredEvaluator, Wu25Evaluator};
use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// Half vectors per footprint.
const POINTS: usize = 64;

/// The benchmark's fixed workload.
#[derive(Clone, Debug, PartialEq)]
pub struct Workload {
    /// Map sizes (square, texels per side).
    pub sizes: Vec<usize>,
    /// Footprints per map.
    pub footprints: usize,
    /// Smallest and largest footprint standard deviation (texels).
    pub sigma_range: (f64, f64),
    /// Smallest and largest `σr`.
    pub sigma_r_range: (f64, f64),
    /// Samples of the converged reference per footprint; 0 takes `exact` (κ = 5) as the
    /// reference instead (not cached).
    pub reference_samples: usize,
    /// Seed of the footprints.
    pub seed: u64,
    /// Half vectors per footprint (half on its own normals, half on a grid of 8 per row).
    pub points: usize,
    /// Smallest ratio of a footprint's minor to major standard deviation (drawn uniformly
    /// up to 1).
    pub min_aspect: f64,
}

impl Workload {
    /// The full workload: 512² and 2048², footprints 0.5–64 texels, 1e7 reference samples.
    pub fn full() -> Self {
        Workload {
            sizes: vec![512, 2048],
            footprints: 12,
            sigma_range: (0.5, 64.0),
            sigma_r_range: (0.001, 0.02),
            reference_samples: 10_000_000,
            seed: 2014,
            points: POINTS,
            min_aspect: 0.25,
        }
    }

    /// A quick workload: 128², footprints 0.5–8 texels, 1e7 reference samples.
    pub fn quick() -> Self {
        Workload {
            sizes: vec![128],
            footprints: 6,
            sigma_range: (0.5, 8.0),
            ..Workload::full()
        }
    }

    /// The peers' workload: 512² and 2048², 6 footprints 0.5–64 texels, errors
    /// against `exact`.
    pub fn peers() -> Self {
        Workload {
            footprints: 6,
            reference_samples: 0,
            ..Workload::full()
        }
    }

    /// Large footprints: 256², 3 footprints per map of 16–64 texels (minor at least 0.8 of
    /// the major), σr 0.005–0.05, 16 half vectors, errors against `exact` (where the
    /// prefiltered pyramid serves them).
    pub fn large() -> Self {
        Workload {
            sizes: vec![256],
            footprints: 3,
            sigma_range: (16.0, 64.0),
            min_aspect: 0.8,
            sigma_r_range: (0.005, 0.05),
            reference_samples: 0,
            points: 16,
            ..Workload::full()
        }
    }

    fn key(&self, kind: SurfaceKind, size: usize) -> String {
        format!(
            "{kind}-{size}-f{}-s{}-{}-r{}-{}-n{}-seed{}-p{}{}v3",
            self.footprints,
            self.sigma_range.0,
            self.sigma_range.1,
            self.sigma_r_range.0,
            self.sigma_r_range.1,
            self.reference_samples,
            self.seed,
            self.points,
            if self.min_aspect == 0.25 {
                String::new()
            } else {
                format!("-a{}", self.min_aspect)
            }
        )
    }
}

/// One footprint of the workload with its half-vector window and reference values.
#[derive(Clone, Debug)]
pub struct Case {
    /// The footprint.
    pub footprint: Footprint,
    /// Intrinsic roughness.
    pub sigma_r: f64,
    /// Half vectors (row-major window).
    pub points: Vec<DVec2>,
    /// Converged reference `D` at `points`.
    pub reference: Vec<f64>,
}

/// One map of the workload.
pub struct MapCases {
    /// Surface kind.
    pub kind: SurfaceKind,
    /// Side in texels.
    pub size: usize,
    /// The map.
    pub map: Arc<NormalMap>,
    /// Its footprints.
    pub cases: Vec<Case>,
}

fn log_uniform(rng: &mut Pcg32, (lo, hi): (f64, f64)) -> f64 {
    (lo.ln() + (hi.ln() - lo.ln()) * rng.next_f64()).exp()
}

/// Builds the workload's maps, footprints and windows, and the converged reference (read from
/// or written to `cache_dir`).
pub fn build_cases(w: &Workload, cache_dir: &Path) -> Result<Vec<MapCases>, String> {
    let mut out = Vec::new();
    // Half vectors per footprint.
    let n_points = w.points.max(2);
    for &size in &w.sizes {
        for kind in [
            SurfaceKind::Scratches,
            SurfaceKind::Brushed,
            SurfaceKind::Bumps,
            SurfaceKind::Flakes,
        ] {
            let map = Arc::new(generate(kind, size, size, 1));
            let smooth = SmoothEvaluator::new(map.clone());
            let mesh = glints::ndf::MeshView::new(map.clone(), 4).map_err(|e| e.to_string())?;
            let mut rng = Pcg32::new(w.seed, kind as u64 * 1000 + size as u64);
            let mut cases = Vec::new();
            for _ in 0..w.footprints {
                let c = DVec2::new(rng.next_f64(), rng.next_f64()) * size as f64;
                let sx = log_uniform(&mut rng, w.sigma_range);
                let sy = sx * (w.min_aspect + (1.0 - w.min_aspect) * rng.next_f64());
                let angle = 180.0 * rng.next_f64();
                let footprint = Footprint::rotated(c, sx, sy, angle).map_err(|e| e.to_string())?;
                let sigma_r = log_uniform(&mut rng, w.sigma_r_range);
                // Half the points on the normals the footprint sees (jittered by σr), so thin
                // (line- or spike-like) P-NDFs are hit; half on an 8×4 grid over the smooth lobe.
                let (_, mu, cm) = smooth.moments(footprint.center(), footprint.cov());
                let half = 3.0 * (cm.x_axis.x.max(cm.y_axis.y) + sigma_r * sigma_r).sqrt();
                let cov = footprint.cov();
                let l11 = cov.x_axis.x.sqrt();
                let l21 = cov.x_axis.y / l11;
                let l22 = (cov.y_axis.y - l21 * l21).max(0.0).sqrt();
                let mut points = Vec::with_capacity(n_points);
                for _ in 0..1000 * n_points {
                    if points.len() == n_points / 2 {
                        break;
                    }
                    let (z1, z2) = rng.normal_pair();
                    let x = footprint.center() + DVec2::new(l11 * z1, l21 * z1 + l22 * z2);
                    let (j1, j2) = rng.normal_pair();
                    if let Some(n) = mesh.normal_at(x) {
                        points.push(n + DVec2::new(j1, j2) * sigma_r);
                    }
                }
                let rows = (n_points - points.len()).div_ceil(8);
                for k in 0..n_points - points.len() {
                    let j = if rows > 1 {
                        (k / 8) as f64 / (rows - 1) as f64
                    } else {
                        0.5
                    };
                    let (i, j) = ((k % 8) as f64 / 7.0, j);
                    points.push(mu + DVec2::new(2.0 * i - 1.0, 2.0 * j - 1.0) * half);
                }
                cases.push(Case {
                    footprint,
                    sigma_r,
                    points,
                    reference: Vec::new(),
                });
            }
            if w.reference_samples == 0 {
                let exact = ExactEvaluator::new(map.clone(), PndfConfig::default())
                    .map_err(|e| e.to_string())?;
                for case in &mut cases {
                    case.reference = vec![0.0; case.points.len()];
                    exact.eval_many(
                        &case.footprint,
                        case.sigma_r,
                        &case.points,
                        &mut case.reference,
                    );
                }
                out.push(MapCases {
                    kind,
                    size,
                    map,
                    cases,
                });
                continue;
            }
            let path = cache_dir.join(format!("ref-{}.txt", w.key(kind, size)));
            let cached = std::fs::read_to_string(&path).ok().and_then(|text| {
                let v: Vec<f64> = text.lines().filter_map(|l| l.parse().ok()).collect();
                (v.len() == cases.len() * n_points).then_some(v)
            });
            let values = match cached {
                Some(v) => v,
                None => {
                    eprintln!(
                        "reference for {kind} {size}²: {} footprints × {:.0e} samples",
                        cases.len(),
                        w.reference_samples as f64
                    );
                    let reference = ReferenceEvaluator::new(map.clone(), 4, w.reference_samples, 7)
                        .map_err(|e| e.to_string())?;
                    let per_case: Vec<Vec<f64>> = {
                        use rayon::prelude::*;
                        cases
                            .par_iter()
                            .map(|case| {
                                let mut out = vec![0.0; case.points.len()];
                                reference.eval_many(
                                    &case.footprint,
                                    case.sigma_r,
                                    &case.points,
                                    &mut out,
                                );
                                out
                            })
                            .collect()
                    };
                    let v: Vec<f64> = per_case.concat();
                    write_atomically(
                        &path,
                        &v.iter().fold(String::new(), |mut s, x| {
                            let _ = writeln!(s, "{x:e}");
                            s
                        }),
                    )?;
                    v
                }
            };
            for (case, chunk) in cases.iter_mut().zip(values.chunks(n_points)) {
                case.reference = chunk.to_vec();
            }
            out.push(MapCases {
                kind,
                size,
                map,
                cases,
            });
        }
    }
    Ok(out)
}

/// Writes `text` to `path` through a temporary file and a rename, creating the directory.
fn write_atomically(path: &Path, text: &str) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    glints::io::write_text(path, text).map_err(|e| e.to_string())
}

/// One row of the benchmark table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Map kind and size, e.g. `scratches 512`.
    pub map: String,
    /// Method name.
    pub method: String,
    /// Method parameter (κ, sample count, tolerance), or `-`.
    pub param: String,
    /// Queries timed.
    pub queries: usize,
    /// Seconds per query (one thread).
    pub secs_per_query: f64,
    /// Mean over footprints of the relative error.
    pub err_mean: f64,
    /// Maximum over footprints of the relative error.
    pub err_max: f64,
    /// Bytes of precomputation.
    pub memory: usize,
    /// Fraction of queries answered by `smooth` (auto only, else NaN).
    pub smooth_fraction: f64,
    /// Wall-clock seconds of the precomputation (all threads), NaN where not timed.
    pub setup_secs: f64,
    /// Queries answered by the method's coarser fallback (beyond its work cap).
    pub capped: u64,
}

/// Times `eval` over every case and computes its error against the reference.
fn measure(
    map: &MapCases,
    method: &str,
    param: String,
    memory: usize,
    eval: &(dyn Fn(&PndfQuery) -> f64 + Sync),
) -> Row {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("one-thread pool");
    let mut errs = Vec::new();
    let mut queries = 0;
    let start = Instant::now();
    pool.install(|| {
        for case in &map.cases {
            let mut dev: f64 = 0.0;
            let mut peak: f64 = 0.0;
            for (s, r) in case.points.iter().zip(&case.reference) {
                let d = eval(&PndfQuery {
                    footprint: case.footprint,
                    sigma_r: case.sigma_r,
                    s: *s,
                });
                dev = dev.max((d - r).abs());
                peak = peak.max(*r);
                queries += 1;
            }
            if peak > 0.0 {
                errs.push(dev / peak);
            }
        }
    });
    let secs = start.elapsed().as_secs_f64();
    Row {
        map: format!("{} {}", map.kind, map.size),
        method: method.to_string(),
        param,
        queries,
        secs_per_query: secs / queries.max(1) as f64,
        err_mean: errs.iter().sum::<f64>() / errs.len().max(1) as f64,
        err_max: errs.iter().cloned().fold(0.0, f64::max),
        memory,
        smooth_fraction: f64::NAN,
        setup_secs: f64::NAN,
        capped: 0,
    }
}

/// Which variants of each method to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sweep {
    /// Default parameters only (the table).
    Defaults,
    /// κ 2–5 for exact/yan14, lobe ratios for exact, tolerances for auto, sample counts for
    /// the reference (the chart).
    Curves,
    /// The peers against `smooth` and `exact` only: `yan16` at rates 2 and 4,
    /// `wu25` without and with its roughness quadrature.
    Peers,
    /// Large footprints ([`Workload::large`]): exact at κ 3 and 5, lod, auto without and
    /// with the prefilter at tolerances 1 %…20 %, `prefiltered` at bin ratios 0.5, 1, 2,
    /// `yan16` (rate 4), `wu25` and `smooth`.
    Large,
}

/// Runs every method over the workload.
pub fn run(maps: &[MapCases], sweep: Sweep) -> Result<Vec<Row>, String> {
    let kappas: &[f64] = match sweep {
        Sweep::Defaults | Sweep::Peers => &[5.0],
        Sweep::Curves => &[2.0, 3.0, 4.0, 5.0],
        Sweep::Large => &[3.0, 5.0],
    };
    let tolerances: &[f64] = match sweep {
        Sweep::Defaults => &[0.01],
        Sweep::Curves => &[0.005, 0.01, 0.05, 0.2],
        Sweep::Large => &[0.01, 0.05, 0.2],
        Sweep::Peers => &[],
    };
    let thresholds: &[f64] = match sweep {
        Sweep::Defaults => &[DEFAULT_LOD_THRESHOLD],
        Sweep::Curves => &[1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2],
        Sweep::Large => &[1e-3, 1e-2],
        Sweep::Peers => &[],
    };
    let lobe_ratios: &[f64] = match sweep {
        Sweep::Defaults | Sweep::Peers | Sweep::Large => &[],
        Sweep::Curves => &[1.0, 2.0, 4.0, 8.0],
    };
    let samples: &[usize] = match sweep {
        Sweep::Defaults => &[100_000],
        Sweep::Curves => &[1_000, 10_000, 100_000],
        Sweep::Peers | Sweep::Large => &[],
    };
    let rates: &[u32] = match sweep {
        Sweep::Defaults | Sweep::Large => &[DEFAULT_RATE],
        Sweep::Curves | Sweep::Peers => &[1, 2, 4],
    };
    let bin_ratios: &[f64] = match sweep {
        Sweep::Large => &[0.5, 1.0, 2.0],
        _ => &[],
    };
    let mut rows = Vec::new();
    for m in maps {
        eprintln!("bench {} {}² ...", m.kind, m.size);
        let start = Instant::now();
        let smooth = SmoothEvaluator::new(m.map.clone());
        let setup = start.elapsed().as_secs_f64();
        let mut row = measure(m, "smooth", "-".into(), smooth.memory_bytes(), &|q| {
            smooth.eval(q)
        });
        row.setup_secs = setup;
        rows.push(row);
        for &kappa in kappas {
            let config = PndfConfig {
                kappa_p: kappa,
                kappa_r: kappa,
                ..PndfConfig::default()
            };
            let start = Instant::now();
            let exact = ExactEvaluator::new(m.map.clone(), config).map_err(|e| e.to_string())?;
            exact.index().build_all();
            let setup = start.elapsed().as_secs_f64();
            let mem = exact.memory_bytes();
            let mut row = measure(m, "exact", format!("κ={kappa}"), mem, &|q| exact.eval(q));
            row.setup_secs = setup;
            rows.push(row);
            if sweep == Sweep::Peers || sweep == Sweep::Large {
                continue;
            }
            let yan = Yan14Evaluator::new(m.map.clone(), config).map_err(|e| e.to_string())?;
            rows.push(measure(m, "yan14", format!("κ={kappa}"), mem, &|q| {
                yan.eval(q)
            }));
        }
        peer_rows(m, rates, &mut rows)?;
        if sweep == Sweep::Peers {
            continue;
        }
        let lod = LodEvaluator::new(m.map.clone(), PndfConfig::default(), DEFAULT_LOD_THRESHOLD)
            .map_err(|e| e.to_string())?;
        lod.exact().index().build_all();
        let lod_mem = lod.memory_bytes();
        for &theta in thresholds {
            let ev = lod.with_threshold(theta).map_err(|e| e.to_string())?;
            rows.push(measure(m, "lod", format!("θ={theta}"), lod_mem, &|q| {
                ev.eval(q)
            }));
        }
        // exact with flat triangles as Gaussian lobes (the lobe ratio τ alone, κ = 5).
        let exact =
            ExactEvaluator::new(m.map.clone(), PndfConfig::default()).map_err(|e| e.to_string())?;
        exact.index().build_all();
        let exact_mem = exact.memory_bytes();
        for &ratio in lobe_ratios {
            let ev = exact.with_lobe_ratio(ratio);
            rows.push(measure(
                m,
                "lobes",
                format!("τ={ratio}"),
                exact_mem,
                &|q| ev.eval(q),
            ));
        }
        for &tol in tolerances {
            let auto = AutoEvaluator::standard(m.map.clone(), PndfConfig::default(), tol, false)
                .map_err(|e| e.to_string())?;
            let mem = auto.memory_bytes();
            let mut row = measure(m, "auto", format!("tol={tol}"), mem, &|q| auto.eval(q));
            let picks = m
                .cases
                .iter()
                .filter(|c| {
                    auto.choose(&PndfQuery {
                        footprint: c.footprint,
                        sigma_r: c.sigma_r,
                        s: DVec2::ZERO,
                    }) == AutoChoice::Smooth
                })
                .count();
            row.smooth_fraction = picks as f64 / m.cases.len().max(1) as f64;
            rows.push(row);
            if sweep == Sweep::Large {
                let auto = AutoEvaluator::standard(m.map.clone(), PndfConfig::default(), tol, true)
                    .map_err(|e| e.to_string())?;
                // Built first (the pyramid is shared with `prefiltered` below), so the row times
                // queries.
                warm(m, &auto);
                let mem = auto.memory_bytes();
                rows.push(measure(
                    m,
                    "auto+prefilter",
                    format!("tol={tol}"),
                    mem,
                    &|q| auto.eval(q),
                ));
            }
        }
        for &ratio in bin_ratios {
            let pf = PrefilteredEvaluator::with_fallback(
                m.map.clone(),
                exact.within_tolerance(0.01),
                0.01,
            )
            .with_bin_ratio(ratio);
            warm(m, &pf);
            let mem = pf.memory_bytes();
            rows.push(measure(
                m,
                "prefiltered",
                format!("β={ratio}"),
                mem,
                &|q| pf.eval(q),
            ));
        }
        for &n in samples {
            let reference =
                ReferenceEvaluator::new(m.map.clone(), 4, n, 99).map_err(|e| e.to_string())?;
            rows.push(measure(m, "reference", format!("N={n}"), 0, &|q| {
                reference.eval(q)
            }));
        }
    }
    Ok(rows)
}

/// Evaluates every case once, so what `ev` builds lazily is built before it is timed.
fn warm(m: &MapCases, ev: &dyn PndfEvaluator) {
    for c in &m.cases {
        let mut out = vec![0.0; c.points.len()];
        ev.eval_many(&c.footprint, c.sigma_r, &c.points, &mut out);
    }
}

/// Rows of the peers' methods on one map: `yan16` at each rate (a rate whose elements exceed
/// the storage cap is reported on stderr and gives no row), `wu25`
/// (`σr` ignored) without and with its cluster level of detail at the default threshold,
/// and `wu25` with its `G_r` quadrature.
fn peer_rows(m: &MapCases, rates: &[u32], rows: &mut Vec<Row>) -> Result<(), String> {
    for &rate in rates {
        let start = Instant::now();
        match Yan16Evaluator::new(m.map.clone(), rate) {
            Ok(yan) => {
                let setup = start.elapsed().as_secs_f64();
                let mut row = measure(
                    m,
                    "yan16",
                    format!("rate={rate}"),
                    yan.memory_bytes(),
                    &|q| yan.eval(q),
                );
                row.setup_secs = setup;
                row.capped = yan.capped_queries();
                rows.push(row);
            }
            Err(e) => eprintln!("bench {} {}²: {e}", m.kind, m.size),
        }
    }
    for (roughness, lod) in [(false, 0.0), (false, WU25_LOD_THRESHOLD), (true, 0.0)] {
        let start = Instant::now();
        let wu = Wu25Evaluator::new(m.map.clone(), PndfConfig::default(), roughness)
            .map_err(|e| e.to_string())?
            .with_lod(lod)
            .map_err(|e| e.to_string())?;
        let setup = start.elapsed().as_secs_f64();
        let param = match (roughness, lod > 0.0) {
            (true, _) => "G_r 5×5".to_string(),
            (false, false) => "σr=0".to_string(),
            (false, true) => format!("σr=0 θ={lod}"),
        };
        let mut row = measure(m, "wu25", param, wu.memory_bytes(), &|q| wu.eval(q));
        row.setup_secs = setup;
        row.capped = wu.capped_queries();
        rows.push(row);
    }
    Ok(())
}

/// The rows as a Markdown table.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| map | method | param | queries | queries/s | µs/query | err mean | err max | memory MB | setup s | capped | smooth picks |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.0} | {:.1} | {:.2e} | {:.2e} | {:.2} | {} | {} | {} |",
            r.map,
            r.method,
            r.param,
            r.queries,
            1.0 / r.secs_per_query,
            r.secs_per_query * 1e6,
            r.err_mean,
            r.err_max,
            r.memory as f64 / 1e6,
            if r.setup_secs.is_nan() {
                "-".to_string()
            } else {
                format!("{:.2}", r.setup_secs)
            },
            r.capped,
            if r.smooth_fraction.is_nan() {
                "-".to_string()
            } else {
                format!("{:.0}%", 100.0 * r.smooth_fraction)
            }
        );
    }
    s
}

/// The rows as CSV.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "map,method,param,queries,secs_per_query,err_mean,err_max,memory_bytes,smooth_fraction,setup_secs,capped\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{:e},{:e},{:e},{},{},{:e},{}",
            csv_field(&r.map),
            csv_field(&r.method),
            csv_field(&r.param),
            r.queries,
            r.secs_per_query,
            r.err_mean,
            r.err_max,
            r.memory,
            r.smooth_fraction,
            r.setup_secs,
            r.capped
        );
    }
    s
}

/// `field` as one CSV field: quoted (quotes doubled) when it holds a comma, quote or newline.
fn csv_field(field: &str) -> std::borrow::Cow<'_, str> {
    if field.contains([',', '"', '\n']) {
        format!("\"{}\"", field.replace('"', "\"\"")).into()
    } else {
        field.into()
    }
}

/// Writes the CSV to `path` atomically.
pub fn write_csv(rows: &[Row], path: &Path) -> Result<(), String> {
    write_atomically(path, &csv(rows))
}

/// One cell of the stability table.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityRow {
    /// The failure case (docs/design.md §7).
    pub case: &'static str,
    /// Method name.
    pub method: &'static str,
    /// Every value finite and non-negative.
    pub finite: bool,
    /// `∫ D ds` over the lobe window (NaN when the window cannot resolve `σr`).
    pub mass: f64,
    /// `max |D − D_exact| / max D_exact` over the window.
    pub err: f64,
}

/// One failure case: name, map, footprint, `σr`, half vectors, and the window spacing (NaN
/// when the points are not a grid).
type StabilityCase = (
    &'static str,
    Arc<NormalMap>,
    Footprint,
    f64,
    Vec<DVec2>,
    f64,
);

/// The failure cases of docs/design.md §7.
fn stability_cases() -> Vec<StabilityCase> {
    use glints::ndf::Addressing;
    let bumps = Arc::new(generate(SurfaceKind::Bumps, 32, 32, 3));
    let constant = Arc::new(
        NormalMap::from_fn(16, 16, Addressing::Wrap, |_, _| [0.2, 0.1, 0.97]).expect("map"),
    );
    let holed = Arc::new(
        NormalMap::from_fn(32, 32, Addressing::Wrap, |i, j| {
            if (i * 7 + j * 3) % 10 == 0 {
                [f32::NAN, 0.0, 1.0]
            } else {
                [
                    0.1 * ((i as f32) * 0.7).sin(),
                    0.1 * ((j as f32) * 0.5).cos(),
                    1.0,
                ]
            }
        })
        .expect("map"),
    );
    let one =
        Arc::new(NormalMap::from_fn(1, 1, Addressing::Wrap, |_, _| [0.3, 0.0, 0.95]).expect("map"));
    let npot = Arc::new(generate(SurfaceKind::Scratches, 37, 20, 3));
    let fp = |c: (f64, f64), s: f64| Footprint::isotropic(DVec2::new(c.0, c.1), s).expect("fp");
    let lobe = |map: &Arc<NormalMap>, f: &Footprint, sr: f64| {
        let (_, mu, c) = SmoothEvaluator::new(map.clone()).moments(f.center(), f.cov());
        let half = 4.0 * (c.x_axis.x.max(c.y_axis.y) + sr * sr).sqrt();
        let n = 24;
        let step = 2.0 * half / (n - 1) as f64;
        let pts = (0..n * n)
            .map(|k| mu - DVec2::splat(half) + DVec2::new((k % n) as f64, (k / n) as f64) * step)
            .collect::<Vec<_>>();
        (pts, step)
    };
    let mut out = Vec::new();
    let mut push = |name, map: Arc<NormalMap>, f: Footprint, sr: f64| {
        let (pts, step) = lobe(&map, &f, sr);
        out.push((name, map, f, sr, pts, step));
    };
    push("constant map", constant, fp((5.0, 5.0), 2.0), 0.01);
    push("σr = 1e-5", bumps.clone(), fp((9.3, 4.1), 1.0), 1e-5);
    push("Σ = 1e-4 I", bumps.clone(), fp((9.3, 4.1), 0.01), 0.01);
    push(
        "footprint ≫ map (tiled)",
        bumps.clone(),
        fp((3.0, 3.0), 500.0),
        0.01,
    );
    push(
        "1000:1 rotated",
        bumps.clone(),
        Footprint::rotated(DVec2::new(11.0, 7.0), 10.0, 0.01, 37.0).expect("fp"),
        0.01,
    );
    push("invalid texels / NaNs", holed, fp((12.0, 12.0), 1.5), 0.01);
    push("1×1 map", one, fp((0.5, 0.5), 2.0), 0.01);
    push("37×20 map (NPOT)", npot, fp((30.0, 17.0), 1.5), 0.01);
    let f = fp((9.3, 4.1), 1.0);
    let outside: Vec<DVec2> = (0..36)
        .map(|k| DVec2::from_angle(k as f64 * 0.1745) * (1.0 + 0.02 * (k % 5) as f64))
        .collect();
    out.push((
        "half vectors outside the disk",
        bumps.clone(),
        f,
        0.01,
        outside,
        f64::NAN,
    ));
    out
}

/// A method's name and its evaluator.
type NamedEvaluator = (&'static str, Arc<dyn PndfEvaluator>);

/// Every P-NDF method of the registry but `reference`, with default options, by name.
fn registry_methods(map: &Arc<NormalMap>) -> Result<Vec<NamedEvaluator>, String> {
    Method::ALL
        .into_iter()
        .filter(|&m| m != Method::Reference)
        .map(|m| {
            Ok((
                m.name(),
                method::build(m, map.clone(), &MethodOptions::default())?,
            ))
        })
        .collect()
}

/// Runs every method on every failure case of docs/design.md §7.
pub fn stability() -> Result<Vec<StabilityRow>, String> {
    let mut rows = Vec::new();
    for (case, map, footprint, sigma_r, points, step) in stability_cases() {
        let methods = registry_methods(&map)?;
        let eval = |e: &dyn PndfEvaluator| -> Vec<f64> {
            use rayon::prelude::*;
            points
                .par_iter()
                .map(|&s| {
                    e.eval(&PndfQuery {
                        footprint,
                        sigma_r,
                        s,
                    })
                })
                .collect()
        };
        let exact = &methods.iter().find(|m| m.0 == "exact").expect("exact").1;
        let truth = eval(exact.as_ref());
        let peak = truth.iter().cloned().fold(0.0, f64::max);
        for (method, e) in &methods {
            let method = *method;
            let v = if method == "exact" {
                truth.clone()
            } else {
                eval(e.as_ref())
            };
            let finite = v.iter().all(|x| x.is_finite() && *x >= 0.0);
            let resolved = step.is_finite() && step <= 1.5 * sigma_r;
            let mass = if resolved {
                v.iter().sum::<f64>() * step * step
            } else {
                f64::NAN
            };
            let dev = v
                .iter()
                .zip(&truth)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let err = if peak > 0.0 { dev / peak } else { dev };
            rows.push(StabilityRow {
                case,
                method,
                finite,
                mass,
                err,
            });
        }
    }
    Ok(rows)
}

/// The stability rows as a Markdown table.
pub fn stability_table(rows: &[StabilityRow]) -> String {
    let mut s = String::from(
        "| case | method | finite, ≥ 0 | ∫D ds (window) | err vs exact (of peak) | within 1 % |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.1e} | {} |",
            r.case,
            r.method,
            if r.finite { "yes" } else { "NO" },
            if r.mass.is_nan() {
                "n/a".to_string()
            } else {
                format!("{:.4}", r.mass)
            },
            r.err,
            if r.err <= 0.01 { "yes" } else { "no" }
        );
    }
    s
}

/// The cost-against-footprint sweep of [`footprint_timings`]: isotropic footprints of
/// standard deviation `sigmas` on one `size`² map (`scratches`, seed 1, wrap addressing),
/// `σr = 0.005`, every method of the registry but `reference`, plus `auto+prefilter`.
#[derive(Clone, Debug, PartialEq)]
pub struct FootprintSweep {
    /// Map side, texels.
    pub size: usize,
    /// Footprint standard deviations, texels, ascending; every size queries the same
    /// centres and half-vector offsets.
    pub sigmas: Vec<f64>,
    /// Queries drawn per footprint size (centre uniform on the map, half vector near the
    /// footprint's mean normal); a method runs them in order until `seconds_per_point`.
    pub max_queries: usize,
    /// Each method times at least this many queries per footprint size.
    pub min_queries: usize,
    /// Wall time after which a method stops taking queries at one footprint size.
    pub seconds_per_point: f64,
    /// A method is not timed at larger footprints once one of its points took more than
    /// this per query (the next size, 2× wider, costs up to 4× as much).
    pub stop_above: f64,
}

/// One point of [`footprint_timings`].
#[derive(Clone, Debug, PartialEq)]
pub struct FootprintTiming {
    /// Method name (`auto+prefilter`: `auto` with `prefilter = true`).
    pub method: &'static str,
    /// Footprint standard deviation, texels.
    pub sigma: f64,
    /// Mean seconds per query on one thread.
    pub secs_per_query: f64,
    /// Queries timed.
    pub queries: usize,
}

/// The footprint σ (texels, isotropic) above which `method` answers with `smooth`: the
/// peers' caps on `3σ` (Yan et al. 2016: 128 texels, Wu et al. 2025: 384); `None` for the
/// others.
pub fn smooth_beyond(method: &str) -> Option<f64> {
    match method {
        "yan16" => Some(glints::ndf::yan16::MAX_THREE_SIGMA / 3.0),
        "wu25" => Some(glints::ndf::wu25::MAX_THREE_SIGMA / 3.0),
        _ => None,
    }
}

/// Seconds per query per method against footprint size ([`FootprintSweep`]). The
/// position–normal index is built whole first. At each size a method first runs the
/// queries untimed until `seconds_per_point` (ten times that for `prefiltered` and
/// `auto+prefilter`, which build the parts of the pyramid the queries read), then the
/// same queries timed: what is timed is the query, not what it builds. `yan16` and `wu25`
/// are not timed beyond [`smooth_beyond`].
pub fn footprint_timings(sweep: &FootprintSweep) -> Result<Vec<FootprintTiming>, String> {
    let size = sweep.size;
    let start = Instant::now();
    let map = Arc::new(generate(SurfaceKind::Scratches, size, size, 1));
    let mut methods = registry_methods(&map)?;
    let options = MethodOptions {
        prefilter: true,
        ..MethodOptions::default()
    };
    methods.push((
        "auto+prefilter",
        method::build(Method::Auto, map.clone(), &options)?,
    ));
    ExactEvaluator::new(map.clone(), PndfConfig::default())
        .map_err(|e| e.to_string())?
        .index()
        .build_all();
    eprintln!(
        "footprint sweep: scratches {size}², evaluators and index built in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    let smooth = SmoothEvaluator::new(map.clone());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| e.to_string())?;
    let mut stopped: Vec<&str> = Vec::new();
    let mut out = Vec::new();
    for &sigma in &sweep.sigmas {
        // The same centres and half-vector offsets at every size.
        let mut rng = Pcg32::new(5, 1);
        let qs: Vec<PndfQuery> = (0..sweep.max_queries)
            .map(|_| {
                let c = DVec2::new(rng.next_f64(), rng.next_f64()) * size as f64;
                let footprint = Footprint::isotropic(c, sigma).expect("footprint");
                let (_, mu, _) = smooth.moments(c, footprint.cov());
                let (a, b) = rng.normal_pair();
                PndfQuery {
                    footprint,
                    sigma_r: 0.005,
                    s: mu + DVec2::new(a, b) * 0.05,
                }
            })
            .collect();
        for (name, e) in &methods {
            if stopped.contains(name) || smooth_beyond(name).is_some_and(|cap| sigma > cap) {
                continue;
            }
            let builds = matches!(*name, "prefiltered" | "auto+prefilter");
            let budget = sweep.seconds_per_point * if builds { 10.0 } else { 1.0 };
            let warm = Instant::now();
            let (_, queries) = pool.install(|| timed_queries(e.as_ref(), &qs, budget, sweep));
            let warm = warm.elapsed().as_secs_f64();
            let (secs, _) =
                pool.install(|| timed_queries(e.as_ref(), &qs[..queries], f64::INFINITY, sweep));
            eprintln!(
                "  {name} σ = {sigma}: {secs:.3e} s per query ({queries} queries; untimed pass {warm:.1} s)"
            );
            out.push(FootprintTiming {
                method: name,
                sigma,
                secs_per_query: secs,
                queries,
            });
            if secs > sweep.stop_above {
                stopped.push(name);
            }
        }
    }
    Ok(out)
}

/// `e` on `qs` in order until `budget` seconds have passed (at least `sweep.min_queries`
/// of them): mean seconds per query and the queries run. The clock is read after each of
/// the first 8 queries, then after every 8th.
fn timed_queries(
    e: &dyn PndfEvaluator,
    qs: &[PndfQuery],
    budget: f64,
    sweep: &FootprintSweep,
) -> (f64, usize) {
    let t = Instant::now();
    let mut sum = 0.0;
    let mut n = 0;
    for q in qs {
        sum += e.eval(q);
        n += 1;
        if (n <= 8 || n % 8 == 0) && n >= sweep.min_queries && t.elapsed().as_secs_f64() >= budget {
            break;
        }
    }
    std::hint::black_box(sum);
    (t.elapsed().as_secs_f64() / n as f64, n)
}
