//! The prefiltered method against closed forms and `exact`.

use glam::DVec2;
use glints::ndf::normal_map::Addressing;
use glints::ndf::prefilter::set_prefilter_memory_budget;
use glints::ndf::prefiltered::{validated_wide_share, Plan, WIDE_RATIO};
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::AutoEvaluator;
use glints::ndf::{
    ExactEvaluator, Footprint, NormalMap, PndfConfig, PndfEvaluator, PndfQuery,
    PrefilteredEvaluator,
};
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

/// The prefilter budget is process-wide: tests that build pyramids take this lock.
static BUDGET: Mutex<()> = Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    BUDGET.lock().unwrap_or_else(|e| e.into_inner())
}

/// Worst `|D_pf − D_exact|` over the points, relative to the largest exact `D` among them,
/// per footprint; `s` drawn from the footprint's own normals.
fn errors(
    pf: &PrefilteredEvaluator,
    exact: &ExactEvaluator,
    sigma: f64,
    sr: f64,
    centres: &[DVec2],
) -> Vec<f64> {
    centres
        .iter()
        .map(|&c| {
            let fp = Footprint::isotropic(c, sigma).unwrap();
            let qs: Vec<PndfQuery> = (0..6)
                .map(|k| {
                    let at = c + DVec2::new(0.35 * k as f64, -0.25 * k as f64) * sigma;
                    PndfQuery {
                        footprint: fp,
                        sigma_r: sr,
                        s: exact.mesh().normal_at(at).unwrap(),
                    }
                })
                .collect();
            let want: Vec<f64> = qs.iter().map(|q| exact.eval(q)).collect();
            let peak = want.iter().cloned().fold(0.0, f64::max);
            qs.iter()
                .zip(&want)
                .map(|(q, w)| (pf.eval(q) - w).abs() / peak)
                .fold(0.0, f64::max)
        })
        .collect()
}

const CENTRES: [DVec2; 4] = [
    DVec2::new(100.0, 130.0),
    DVec2::new(30.5, 200.25),
    DVec2::new(180.0, 40.0),
    DVec2::new(250.0, 250.0),
];

/// Where the lobes are narrow against `σr` (a smooth bumpy map at `σr = 0.05`, and at
/// `σr = 0.005` with its triangles split into up to 128 × 128) the answers are within 0.1 %
/// and 0.3 % of exact's; at `σr = 0.0005` triangles wider than 256 bins become lobes several
/// `σr` wide, the error passes 1 %, and they carry most of `D`: `auto`'s check
/// ([`validated_wide_share`]) hands such queries to the triangle method.
#[test]
fn narrow_lobes_match_exact_and_wide_ones_fail_or_are_refused() {
    let _g = lock();
    set_prefilter_memory_budget(usize::MAX);
    let map = Arc::new(generate(SurfaceKind::Bumps, 256, 256, 1));
    let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
    let pf = PrefilteredEvaluator::new(map, PndfConfig::default(), 0.01).unwrap();
    let good = errors(&pf, &exact, 20.0, 0.05, &CENTRES);
    assert!(good.iter().all(|&e| e < 1e-3), "{good:?}");
    let split = errors(&pf, &exact, 20.0, 0.005, &CENTRES);
    assert!(split.iter().all(|&e| e < 3e-3), "{split:?}");
    let bad = errors(&pf, &exact, 20.0, 0.0005, &CENTRES);
    assert!(bad.iter().any(|&e| e > 0.01), "{bad:?}");
    let c = CENTRES[0];
    let q = PndfQuery {
        footprint: Footprint::isotropic(c, 20.0).unwrap(),
        sigma_r: 0.0005,
        s: exact.mesh().normal_at(c).unwrap(),
    };
    let plan = pf.plan(&q).unwrap();
    let all = pf.eval_plan(&q, plan, f64::INFINITY).unwrap();
    assert!(all.d > 0.0 && all.wide == 0.0, "{all:?}");
    let v = pf.eval_plan(&q, plan, WIDE_RATIO * 0.0005).unwrap();
    assert_eq!(v.d, all.d);
    assert!(v.wide > 0.5 * v.d, "{v:?}");
    assert_eq!(pf.fallback_queries(), 0);
    let checked = pf.clone().with_max_wide_share(validated_wide_share(0.01));
    assert_eq!(checked.eval(&q), exact.within_tolerance(0.01).eval(&q));
    assert_eq!(checked.fallback_queries(), 1);
}

/// `auto` with the prefilter at the footprints the pyramid serves (σ = 16 and 32 texels,
/// anisotropic, on the four procedural maps at 256², σr = 0.0005, 0.005, 0.02 and 0.05): its
/// realised error (`|ΔD| / max_s D` per footprint, against `exact` at κ = 4, whose own
/// truncation is below 1e-4 of the peak) is within the tolerance on ≥ 95 % of queries while
/// the pyramid answers most of them, and the pyramid answering every query (no wide-share
/// check: a loose estimate) fails the same check where wide lobes are (σr = 0.0005, whose
/// triangles are mostly wider than the 256 bins the pyramid splits them into).
#[test]
fn auto_with_the_prefilter_is_within_tolerance_and_an_unchecked_pyramid_is_not() {
    let _g = lock();
    set_prefilter_memory_budget(usize::MAX);
    let tol = 0.01;
    let config = PndfConfig {
        kappa_p: 4.0,
        kappa_r: 4.0,
        ..PndfConfig::default()
    };
    // Per map: exact (the reference), the unchecked pyramid and auto with the prefilter.
    let evaluators: Vec<_> = SurfaceKind::ALL
        .iter()
        .map(|&kind| {
            let map = Arc::new(generate(kind, 256, 256, 3));
            let exact = ExactEvaluator::new(map.clone(), config).unwrap();
            let fallback = exact.within_tolerance(tol);
            let pf = PrefilteredEvaluator::with_fallback(map.clone(), fallback.clone(), tol);
            let accurate = PrefilteredEvaluator::for_auto(map.clone(), fallback, tol);
            let auto = AutoEvaluator::new(map, accurate, tol).unwrap();
            (exact, pf, auto)
        })
        .collect();
    let mut cases = Vec::new();
    for (m, (exact, _, _)) in evaluators.iter().enumerate() {
        let mut rng = Pcg32::new(m as u64 + 21, 5);
        for sigma in [16.0, 32.0] {
            for sigma_r in [0.0005, 0.005, 0.02, 0.05] {
                let c = DVec2::new(rng.next_f64(), rng.next_f64()) * 256.0;
                let ratio = 1.0 + 0.5 * rng.next_f64();
                let angle = rng.next_f64() * std::f64::consts::PI;
                let r = glam::DMat2::from_angle(angle);
                let d = glam::DMat2::from_diagonal(DVec2::new(ratio * ratio, 1.0));
                let fp = Footprint::new(c, r * d * r.transpose() * (sigma * sigma)).unwrap();
                let points: Vec<DVec2> = (0..12)
                    .map(|_| {
                        let (z1, z2) = rng.normal_pair();
                        let (j1, j2) = rng.normal_pair();
                        let n = exact.mesh().normal_at(c + DVec2::new(z1, z2) * sigma);
                        n.unwrap() + DVec2::new(j1, j2) * sigma_r
                    })
                    .collect();
                cases.push((m, fp, sigma_r, points));
            }
        }
    }
    let results: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = cases
        .par_iter()
        .map(|(m, fp, sr, points)| {
            let eval = |e: &dyn PndfEvaluator| {
                let mut out = vec![0.0; points.len()];
                e.eval_many(fp, *sr, points, &mut out);
                out
            };
            let (exact, pf, auto) = &evaluators[*m];
            (eval(exact), eval(auto), eval(pf))
        })
        .collect();
    let (mut good, mut loose, mut all, mut wide_cases) = (0usize, 0usize, 0usize, 0usize);
    for ((want, a, p), (_, _, sr, _)) in results.iter().zip(&cases) {
        let peak = want.iter().cloned().fold(0.0, f64::max).max(1e-300);
        for ((w, a), p) in want.iter().zip(a).zip(p) {
            good += ((a - w).abs() <= tol * peak) as usize;
            if *sr < 0.001 {
                loose += ((p - w).abs() <= tol * peak) as usize;
                wide_cases += 1;
            }
            all += 1;
        }
    }
    let fallbacks: u64 = evaluators
        .iter()
        .map(|(_, _, a)| a.accurate().fallback_queries())
        .sum();
    let from_pyramid = all as u64 - fallbacks;
    let (good, loose) = (good as f64 / all as f64, loose as f64 / wide_cases as f64);
    let share = from_pyramid as f64 / all as f64;
    eprintln!(
        "within tolerance: auto {good}, unchecked pyramid at σr = 0.0005 {loose}; pyramid answered {share}"
    );
    assert!(good >= 0.95, "auto: only {good} of queries within {tol}");
    assert!(
        share >= 0.5,
        "the pyramid answered only {share} of auto's queries"
    );
    assert!(
        loose < 0.95,
        "the unchecked pyramid passes too ({loose}): the check has no teeth"
    );
}

/// Footprints wider than a super-tile (32 texels) read coarse nodes, merged from their
/// children's lobes: on a bumpy map at `σr = 0.05`, σ = 70 and 140 texels (levels 6 and 7)
/// are within 0.1 % of exact's peak (exact at κ = 4, whose truncation is about 1e-4 of the
/// peak), as the super-tile's own levels are at σ = 20.
#[test]
fn coarse_nodes_match_exact() {
    let _g = lock();
    set_prefilter_memory_budget(usize::MAX);
    let map = Arc::new(generate(SurfaceKind::Bumps, 512, 512, 1));
    let config = PndfConfig {
        kappa_p: 4.0,
        ..PndfConfig::default()
    };
    let exact = ExactEvaluator::new(map.clone(), config).unwrap();
    let pf = PrefilteredEvaluator::new(map, PndfConfig::default(), 0.01).unwrap();
    for (sigma, level, c) in [
        (70.0, 6, DVec2::new(100.0, 130.0)),
        (140.0, 7, DVec2::new(330.5, 400.25)),
    ] {
        let footprint = Footprint::isotropic(c, sigma).unwrap();
        let qs: Vec<PndfQuery> = (0..3)
            .map(|k| PndfQuery {
                footprint,
                sigma_r: 0.05,
                s: exact
                    .mesh()
                    .normal_at(c + DVec2::new(0.35 * k as f64, -0.25 * k as f64) * sigma)
                    .unwrap(),
            })
            .collect();
        match pf.plan(&qs[0]) {
            Some(Plan::Nodes { level: l, .. }) => assert_eq!(l, level, "σ {sigma}"),
            other => panic!("σ {sigma}: {other:?}"),
        }
        let want: Vec<f64> = qs.par_iter().map(|q| exact.eval(q)).collect();
        let peak = want.iter().cloned().fold(0.0, f64::max);
        for (q, w) in qs.iter().zip(&want) {
            let got = pf.eval(q);
            assert!((got - w).abs() <= 1e-3 * peak, "σ {sigma}: {got} vs {w}");
        }
    }
    assert_eq!(pf.fallback_queries(), 0);
}

/// A footprint uniform over a wrap map's period reads the whole period once.
#[test]
fn periodised_uniform_footprint_matches_exact() {
    let _g = lock();
    set_prefilter_memory_budget(usize::MAX);
    let map = Arc::new(generate(SurfaceKind::Bumps, 64, 64, 2));
    let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
    let pf = PrefilteredEvaluator::new(map, PndfConfig::default(), 0.01).unwrap();
    let fp = Footprint::rotated(DVec2::new(3.0, 7.0), 900.0, 300.0, 20.0).unwrap();
    let qs: Vec<PndfQuery> = (0..8)
        .map(|k| PndfQuery {
            footprint: fp,
            sigma_r: 0.05,
            s: exact
                .mesh()
                .normal_at(DVec2::new(5.0 + 7.3 * k as f64, 11.0 * k as f64))
                .unwrap(),
        })
        .collect();
    assert!(matches!(pf.plan(&qs[0]), Some(Plan::Uniform { .. })));
    let want: Vec<f64> = qs.iter().map(|q| exact.eval(q)).collect();
    let peak = want.iter().cloned().fold(0.0, f64::max);
    for (q, w) in qs.iter().zip(&want) {
        let got = pf.eval(q);
        assert!((got - w).abs() <= 1e-3 * peak, "{got} vs {w}");
    }
}

/// Footprints the pyramid cannot serve go to `exact` within the tolerance, counted: too
/// small, reaching a clamp map's stretched ring, or with the budget spent (then nothing is
/// built).
#[test]
fn unserved_footprints_fall_back_to_exact_within_the_tolerance() {
    let _g = lock();
    let map =
        Arc::new(generate(SurfaceKind::Bumps, 256, 256, 1).with_addressing(Addressing::Clamp));
    let config = PndfConfig::default();
    let fallback = ExactEvaluator::new(map.clone(), config)
        .unwrap()
        .within_tolerance(0.01);
    let q = |c: DVec2, sigma: f64| PndfQuery {
        footprint: Footprint::isotropic(c, sigma).unwrap(),
        sigma_r: 0.05,
        s: DVec2::new(0.05, -0.02),
    };
    set_prefilter_memory_budget(0);
    let pf = PrefilteredEvaluator::new(map, config, 0.01).unwrap();
    for query in [
        q(DVec2::new(128.0, 128.0), 4.0),
        q(DVec2::new(10.0, 128.0), 20.0),
        q(DVec2::new(128.0, 128.0), 20.0),
    ] {
        assert_eq!(pf.eval(&query), fallback.eval(&query));
    }
    assert!(pf.plan(&q(DVec2::new(128.0, 128.0), 4.0)).is_none());
    assert!(pf.plan(&q(DVec2::new(10.0, 128.0), 20.0)).is_none());
    assert!(pf.plan(&q(DVec2::new(128.0, 128.0), 20.0)).is_some());
    assert_eq!(pf.fallback_queries(), 3);
    assert_eq!(pf.pyramids().memory_bytes(), 0);
    set_prefilter_memory_budget(usize::MAX);
    let inside = q(DVec2::new(128.0, 128.0), 20.0);
    let got = pf.eval(&inside);
    assert_eq!(pf.fallback_queries(), 3);
    assert!(pf.pyramids().memory_bytes() > 0);
    let want = fallback.eval(&inside);
    assert!((got - want).abs() <= 0.01 * want, "{got} vs {want}");
}

/// A linear normal field `n(x) = n0 + g·x` (clamp map, footprint well inside): the P-NDF is
/// the Gaussian `N(s; n0 + g c, g Σ gᵀ + σr² I)`, and every lobe's normals are an affine
/// function of its positions, which the position–normal cross terms carry exactly.
#[test]
fn linear_field_matches_its_closed_form() {
    let _g = lock();
    set_prefilter_memory_budget(usize::MAX);
    let size = 512;
    let g = 4e-4;
    let map = Arc::new(
        NormalMap::from_fn(size, size, Addressing::Clamp, |i, j| {
            let (x, y) = (i as f64 + 0.5 - 256.0, j as f64 + 0.5 - 256.0);
            let (s, t) = (g * x, 0.5 * g * y);
            [s as f32, t as f32, (1.0 - s * s - t * t).sqrt() as f32]
        })
        .unwrap(),
    );
    let pf = PrefilteredEvaluator::new(map.clone(), PndfConfig::default(), 0.01).unwrap();
    let exact = ExactEvaluator::new(map, PndfConfig::default()).unwrap();
    let sr = 0.005;
    for sigma in [20.0, 40.0] {
        let c = DVec2::new(250.0, 270.0);
        let fp = Footprint::isotropic(c, sigma).unwrap();
        for k in 0..5 {
            let mean = DVec2::new(g * (c.x - 256.0), 0.5 * g * (c.y - 256.0));
            let s = mean + DVec2::new(0.004 * k as f64, -0.002 * k as f64);
            let q = PndfQuery {
                footprint: fp,
                sigma_r: sr,
                s,
            };
            let (vx, vy) = (
                g * g * sigma * sigma + sr * sr,
                0.25 * g * g * sigma * sigma + sr * sr,
            );
            let d = s - mean;
            let want = (-0.5 * (d.x * d.x / vx + d.y * d.y / vy)).exp()
                / (std::f64::consts::TAU * (vx * vy).sqrt());
            let peak = 1.0 / (std::f64::consts::TAU * (vx * vy).sqrt());
            let got = pf.eval(&q);
            let ex = exact.eval(&q);
            assert!(pf.plan(&q).is_some());
            assert!(
                (got - want).abs() <= 1e-3 * peak,
                "σ {sigma} k {k}: {got} vs {want}"
            );
            assert!((ex - want).abs() <= 1e-4 * peak, "exact: {ex} vs {want}");
        }
    }
}

/// The pyramid builds only the normal blocks queries reach, and its answers do not depend on
/// the order queries come in (which blocks were built together): the same queries forwards
/// on one map and backwards on an identical one give identical values, and after one query
/// the pyramid holds a fraction of what every normal needs.
#[test]
fn blocks_follow_the_normals_queried_and_answers_do_not_depend_on_query_order() {
    let _g = lock();
    set_prefilter_memory_budget(usize::MAX);
    let config = PndfConfig::default();
    let make = || {
        let map = Arc::new(generate(SurfaceKind::Bumps, 256, 256, 1));
        PrefilteredEvaluator::new(map, config, 0.01).unwrap()
    };
    let sr = 0.02;
    let mut rng = Pcg32::new(11, 3);
    let queries: Vec<PndfQuery> = (0..24)
        .map(|_| PndfQuery {
            footprint: Footprint::isotropic(
                DVec2::new(rng.next_f64(), rng.next_f64()) * 256.0,
                16.0 + 16.0 * rng.next_f64(),
            )
            .unwrap(),
            sigma_r: sr,
            s: DVec2::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5) * 0.8,
        })
        .collect();
    let forwards = make();
    let first = forwards.eval(&queries[0]);
    let after_one = forwards.pyramids().memory_bytes();
    let a: Vec<f64> = std::iter::once(first)
        .chain(queries[1..].iter().map(|q| forwards.eval(q)))
        .collect();
    let backwards = make();
    let mut b: Vec<f64> = queries.iter().rev().map(|q| backwards.eval(q)).collect();
    b.reverse();
    assert_eq!(a, b);
    assert_eq!(forwards.fallback_queries(), 0);
    // The first footprint at half vectors over the whole disk: most blocks.
    let everywhere = make();
    for i in 0..5 {
        for j in 0..5 {
            let s = DVec2::new(i as f64 - 2.0, j as f64 - 2.0) * 0.3;
            let _ = everywhere.eval(&PndfQuery { s, ..queries[0] });
        }
    }
    let full = everywhere.pyramids().memory_bytes();
    let nonzero = a.iter().filter(|&&d| d > 0.0).count();
    eprintln!("one query kept {after_one} bytes, every normal {full}; {nonzero} of 24 values > 0");
    assert!(nonzero >= 12, "{a:?}");
    assert!(
        after_one > 0 && 4 * after_one < full,
        "one query kept {after_one} bytes, every normal {full}"
    );
}
