//! `lod` and `auto` (`smooth` where its bound allows, else `exact` within the tolerance)
//! against `exact`, itself tested against the Monte Carlo reference in ndf_exact.rs. Error
//! metric of `ndf::auto`: `|ΔD| / max_s D` per footprint.

use glam::DVec2;
use glints::ndf::auto::DEFAULT_TOLERANCE;
use glints::ndf::lod::LodStats;
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::{
    Addressing, AutoEvaluator, ExactEvaluator, Footprint, LodEvaluator, NormalMap, PndfConfig,
    PndfEvaluator, PndfQuery, DEFAULT_LOD_THRESHOLD,
};
use rayon::prelude::*;
use std::sync::Arc;

/// A footprint with standard deviations `a`, `b` along axes rotated by `angle`.
fn rotated(c: DVec2, a: f64, b: f64, angle: f64) -> Result<Footprint, glints::ndf::FootprintError> {
    let r = glam::DMat2::from_angle(angle);
    let cov = r * glam::DMat2::from_diagonal(DVec2::new(a * a, b * b)) * r.transpose();
    Footprint::new(c, cov)
}

/// One footprint of the workload and its evaluation points.
struct Case {
    footprint: Footprint,
    sigma_r: f64,
    points: Vec<DVec2>,
}

/// Footprints of σ 0.5, 2 and 6 texels (anisotropic, rotated) and σr 0.005 and 0.02, with 16
/// half vectors on the footprint's own normals and a 3×3 grid around them.
fn workload(map: &Arc<NormalMap>, exact: &ExactEvaluator, seed: u64) -> Vec<Case> {
    let mut rng = Pcg32::new(seed, 11);
    let size = map.width() as f64;
    let mut out = Vec::new();
    for sigma in [0.5, 2.0, 6.0] {
        for sigma_r in [0.005, 0.02] {
            for _ in 0..2 {
                let c = DVec2::new(rng.next_f64(), rng.next_f64()) * size;
                let ratio = 0.25 + 0.75 * rng.next_f64();
                let angle = rng.next_f64() * std::f64::consts::PI;
                let footprint = rotated(c, sigma, sigma * ratio, angle).unwrap();
                let mut points = Vec::new();
                let mut mean = DVec2::ZERO;
                for _ in 0..16 {
                    let (z1, z2) = rng.normal_pair();
                    let n = exact
                        .mesh()
                        .normal_at(c + DVec2::new(z1, z2 * ratio) * sigma)
                        .unwrap_or(DVec2::ZERO);
                    let (j1, j2) = rng.normal_pair();
                    points.push(n + DVec2::new(j1, j2) * sigma_r);
                    mean += n / 16.0;
                }
                for j in -1..=1 {
                    for i in -1..=1 {
                        points.push(mean + DVec2::new(i as f64, j as f64) * 3.0 * sigma_r);
                    }
                }
                out.push(Case {
                    footprint,
                    sigma_r,
                    points,
                });
            }
        }
    }
    out
}

/// Per query `|a − b| / max b` over the case's points.
fn errors(a: &dyn PndfEvaluator, b: &[f64], case: &Case) -> Vec<f64> {
    let peak = b.iter().cloned().fold(0.0, f64::max).max(1e-300);
    case.points
        .iter()
        .zip(b)
        .map(|(&s, &want)| {
            let got = a.eval(&PndfQuery {
                footprint: case.footprint,
                sigma_r: case.sigma_r,
                s,
            });
            assert!(got.is_finite() && got >= 0.0, "{} gave {got}", a.name());
            (got - want).abs() / peak
        })
        .collect()
}

fn exact_values(exact: &ExactEvaluator, cases: &[Case]) -> Vec<Vec<f64>> {
    cases
        .par_iter()
        .map(|c| {
            c.points
                .iter()
                .map(|&s| {
                    exact.eval(&PndfQuery {
                        footprint: c.footprint,
                        sigma_r: c.sigma_r,
                        s,
                    })
                })
                .collect()
        })
        .collect()
}

/// A map's kind, its `lod` evaluator (θ = 0), workload and exact values.
type MapCase = (SurfaceKind, LodEvaluator, Vec<Case>, Vec<Vec<f64>>);

/// The four procedural maps at 128², their exact evaluators, workloads and exact values.
fn maps() -> Vec<MapCase> {
    SurfaceKind::ALL
        .iter()
        .map(|&kind| {
            let map = Arc::new(generate(kind, 128, 128, 3));
            let lod = LodEvaluator::new(map.clone(), PndfConfig::default(), 0.0).unwrap();
            let cases = workload(&map, lod.exact(), kind as u64 + 1);
            let values = exact_values(lod.exact(), &cases);
            (kind, lod, cases, values)
        })
        .collect()
}

#[test]
fn lod_at_threshold_zero_is_exact() {
    let mut invalid = generate(SurfaceKind::Bumps, 24, 20, 5)
        .texels()
        .map(|t| match t {
            glints::ndf::Texel::Valid([s, t]) => {
                let z = (1.0 - s * s - t * t).max(0.0).sqrt();
                [s, t, z]
            }
            glints::ndf::Texel::Invalid => [0.0, 0.0, 1.0],
        })
        .collect::<Vec<_>>();
    invalid[7 * 24 + 5] = [f32::NAN, 0.0, 1.0];
    for addressing in [Addressing::Wrap, Addressing::Clamp] {
        let map = Arc::new(NormalMap::from_normals(24, 20, &invalid, addressing).unwrap());
        let lod = LodEvaluator::new(map.clone(), PndfConfig::default(), 0.0).unwrap();
        let mut rng = Pcg32::new(9, 1);
        // Small, wide (wrap copies) and huge (periodised-uniform) footprints.
        for sigma in [0.3, 3.0, 40.0, 5000.0] {
            for _ in 0..4 {
                let c = DVec2::new(rng.next_f64() * 30.0 - 3.0, rng.next_f64() * 26.0 - 3.0);
                let fp = rotated(c, sigma, 0.5 * sigma, rng.next_f64()).unwrap();
                let s = lod.exact().mesh().normal_at(c).unwrap_or(DVec2::ZERO);
                let q = PndfQuery {
                    footprint: fp,
                    sigma_r: 0.03,
                    s,
                };
                let (a, b) = (lod.eval(&q), lod.exact().eval(&q));
                // A footprint uniform along one axis of the period (σ = 40 on this map) is
                // integrated by exact over one period untruncated, by lod over the copies in
                // its κp region: they differ within the truncation bound 8 Q(5) = 2.3e-6.
                let rel = if sigma == 40.0 && addressing == Addressing::Wrap {
                    2.3e-6
                } else {
                    1e-12
                };
                assert!(
                    (a - b).abs() <= rel * b.abs().max(1e-300),
                    "{addressing:?} σ={sigma}: lod {a} exact {b}"
                );
            }
        }
    }
}

#[test]
fn linear_field_patches_are_exact() {
    // A linear normal field (Catmull–Rom reproduces it), clamp addressing: every interior
    // node's residual is 0, so lod at any threshold agrees with exact and uses patches.
    let (w, h) = (64, 64);
    let normals: Vec<[f32; 3]> = (0..w * h)
        .map(|k| {
            let (i, j) = ((k % w) as f64, (k / w) as f64);
            let (s, t) = (0.004 * (i - 32.0), -0.003 * (j - 32.0) + 0.001 * (i - 32.0));
            [s as f32, t as f32, (1.0 - s * s - t * t).sqrt() as f32]
        })
        .collect();
    let map = Arc::new(NormalMap::from_normals(w, h, &normals, Addressing::Clamp).unwrap());
    let lod = LodEvaluator::new(map, PndfConfig::default(), 1e9).unwrap();
    for sigma in [0.7, 3.0, 8.0] {
        let c = DVec2::new(31.3, 29.8);
        let fp = rotated(c, sigma, 0.6 * sigma, 0.4).unwrap();
        let n0 = lod.exact().mesh().normal_at(c).unwrap();
        for ds in [
            DVec2::ZERO,
            DVec2::new(0.004, -0.002),
            DVec2::new(-0.01, 0.006),
        ] {
            let q = PndfQuery {
                footprint: fp,
                sigma_r: 0.01,
                s: n0 + ds,
            };
            let (v, stats): (f64, LodStats) = lod.eval_stats(&q, 1e9);
            let want = lod.exact().eval(&q);
            assert!(stats.nodes + stats.cells > 0, "no patch used at σ={sigma}");
            assert!(
                (v - want).abs() <= 1e-4 * want,
                "σ={sigma} Δs={ds}: lod {v} exact {want} ({stats:?})"
            );
        }
    }
}

#[test]
fn lod_error_grows_with_threshold_and_stays_within_one_percent_at_the_default() {
    let mut at_default = Vec::new();
    for (kind, lod, cases, values) in maps() {
        let mut means = Vec::new();
        for theta in [DEFAULT_LOD_THRESHOLD, 0.3] {
            let ev = lod.with_threshold(theta).unwrap();
            let per_case: Vec<f64> = cases
                .par_iter()
                .zip(&values)
                .map(|(c, v)| errors(&ev, v, c).into_iter().fold(0.0, f64::max))
                .collect();
            means.push(per_case.iter().sum::<f64>() / per_case.len() as f64);
        }
        eprintln!("{kind}: mean error at θ = {DEFAULT_LOD_THRESHOLD}, 0.3: {means:?}");
        assert!(means[0] <= means[1], "{kind}: {means:?}");
        at_default.push(means[0]);
    }
    let mean = at_default.iter().sum::<f64>() / at_default.len() as f64;
    assert!(mean <= 0.01, "mean error at the default threshold {mean}");
    // The coarse threshold must actually change answers (the test has teeth).
    assert!(at_default.iter().any(|&e| e > 0.0));
}

/// Fraction of the workload's queries whose realised error is within `tol`.
fn fraction_within(ev_for: impl Fn(&LodEvaluator) -> Box<dyn PndfEvaluator>, tol: f64) -> f64 {
    let (mut ok, mut all) = (0usize, 0usize);
    for (_, lod, cases, values) in maps() {
        let ev = ev_for(&lod);
        for (c, v) in cases.iter().zip(&values) {
            for e in errors(ev.as_ref(), v, c) {
                ok += (e <= tol) as usize;
                all += 1;
            }
        }
    }
    ok as f64 / all as f64
}

#[test]
fn auto_realised_error_is_within_tolerance_and_a_loose_estimate_is_not() {
    let tol = DEFAULT_TOLERANCE;
    let auto = |lod: &LodEvaluator| -> Box<dyn PndfEvaluator> {
        let map = Arc::new(lod.exact().mesh().map().clone());
        Box::new(AutoEvaluator::new(map, lod.exact().within_tolerance(tol), tol).unwrap())
    };
    let good = fraction_within(auto, tol);
    // Negative control: settings far looser than the tolerance allows (cut-offs at 2, every
    // triangle up to 8σr wide a lobe), claimed to meet it.
    let loose = |lod: &LodEvaluator| -> Box<dyn PndfEvaluator> {
        let map = Arc::new(lod.exact().mesh().map().clone());
        let config = PndfConfig {
            kappa_p: 2.0,
            kappa_r: 2.0,
            ..PndfConfig::default()
        };
        let accurate = glints::ndf::ExactEvaluator::new(map.clone(), config)
            .unwrap()
            .with_lobe_ratio(8.0);
        Box::new(AutoEvaluator::new(map, accurate, tol).unwrap())
    };
    let bad = fraction_within(loose, tol);
    eprintln!("within tolerance: auto {good}, loose estimate {bad}");
    assert!(good >= 0.95, "auto: only {good} of queries within {tol}");
    assert!(
        bad < 0.95,
        "the loose estimate passes too ({bad}): the check has no teeth"
    );
}

#[test]
fn auto_caps_huge_footprints_with_smooth_and_counts_them() {
    let map = Arc::new(generate(SurfaceKind::Bumps, 64, 64, 2));
    let clamp = Arc::new(
        NormalMap::from_normals(
            64,
            64,
            &glints::ndf::procedural::generate_normals(SurfaceKind::Bumps, 64, 64, 2),
            Addressing::Clamp,
        )
        .unwrap(),
    );
    let smooth = glints::ndf::smooth::SmoothEvaluator::new(clamp.clone());
    let exact = ExactEvaluator::new(clamp.clone(), PndfConfig::default()).unwrap();
    let auto = AutoEvaluator::new(clamp, exact.within_tolerance(0.01), 0.01).unwrap();
    let huge = rotated(DVec2::new(30.0, 20.0), 5000.0, 3.0, 0.3).unwrap();
    let q = PndfQuery {
        footprint: huge,
        sigma_r: 0.01,
        s: DVec2::new(0.01, 0.0),
    };
    assert_eq!(auto.capped_queries(), 0);
    assert_eq!(auto.eval(&q), smooth.eval(&q));
    assert_eq!(PndfEvaluator::capped_queries(&auto), 1);
    // Below the cap nothing is counted.
    let small = PndfQuery {
        footprint: Footprint::isotropic(DVec2::new(30.0, 20.0), 2.0).unwrap(),
        ..q
    };
    auto.eval(&small);
    assert_eq!(auto.capped_queries(), 1);
    // A wrap map's periodised-uniform footprints are answered exactly, not capped.
    let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
    let auto = AutoEvaluator::new(map, exact.within_tolerance(0.01), 0.01).unwrap();
    auto.eval(&PndfQuery {
        footprint: Footprint::isotropic(DVec2::ZERO, 5000.0).unwrap(),
        ..q
    });
    assert_eq!(auto.capped_queries(), 0);
}
