//! The exact P-NDF against the reference estimator, normalisation, pruning bounds and the
//! stability cases of docs/design.md §7.

use glam::{DMat2, DVec2};
use glints::ndf::gauss::std_normal_sf;
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::{
    Addressing, ExactEvaluator, Footprint, NormalMap, PndfConfig, PndfEvaluator, PndfQuery,
    ReferenceEvaluator, ReferenceWindow, Texel,
};
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::sync::Arc;

fn exact(map: &Arc<NormalMap>) -> ExactEvaluator {
    ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap()
}

fn q(footprint: Footprint, sigma_r: f64, s: DVec2) -> PndfQuery {
    PndfQuery {
        footprint,
        sigma_r,
        s,
    }
}

/// Bounding box of the valid texel normals.
fn normal_bbox(map: &NormalMap) -> (DVec2, DVec2) {
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for t in map.texels() {
        if let Texel::Valid([s, t]) = t {
            let v = DVec2::new(s as f64, t as f64);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

/// A window over the normal range ± `margin` with spacing `step`.
fn window(map: &NormalMap, margin: f64, step: f64) -> ReferenceWindow {
    let (lo, hi) = normal_bbox(map);
    let (lo, hi) = (lo - DVec2::splat(margin), hi + DVec2::splat(margin));
    ReferenceWindow {
        origin: lo,
        step,
        nx: ((hi.x - lo.x) / step).ceil() as usize + 1,
        ny: ((hi.y - lo.y) / step).ceil() as usize + 1,
    }
}

fn eval_window(ev: &ExactEvaluator, fp: Footprint, sr: f64, w: &ReferenceWindow) -> Vec<f64> {
    w.points()
        .par_iter()
        .map(|&s| ev.eval(&q(fp, sr, s)))
        .collect()
}

/// `∫ D ds` by the rectangle rule on a grid of spacing ≤ σr (spectrally accurate for a
/// function smoothed by G_r: the error is about exp(−2π²σr²/h²)).
fn integral(ev: &ExactEvaluator, fp: Footprint, sr: f64) -> f64 {
    let w = window(ev.mesh().map(), 8.0 * sr, sr);
    eval_window(ev, fp, sr, &w).iter().sum::<f64>() * w.step * w.step
}

/// Relative L1 distance of `d` (exact values at the window points `idx`) from a reference
/// estimate over `w` with `samples` samples, and the L1 error that the reference's own noise
/// alone would give on average, `√(2/π) Σ se_b` (`se_b` the per-point standard error from the
/// sample variance), both relative to the reference's mass over those points.
fn l1_vs_reference(
    r: &ReferenceEvaluator,
    fp: Footprint,
    sr: f64,
    w: &ReferenceWindow,
    samples: usize,
    idx: &[usize],
    d: &[f64],
) -> (f64, f64) {
    let est = r.eval_window(&fp, sr, w, samples, 101);
    let mass: f64 = idx.iter().map(|&i| est.values[i]).sum();
    let l1: f64 = idx
        .iter()
        .zip(d)
        .map(|(&i, x)| (x - est.values[i]).abs())
        .sum();
    let noise =
        (2.0 / std::f64::consts::PI).sqrt() * idx.iter().map(|&i| est.std_errors[i]).sum::<f64>();
    (l1 / mass, noise / mass)
}

fn footprints() -> Vec<(&'static str, Footprint)> {
    vec![
        (
            "iso 0.3",
            Footprint::isotropic(DVec2::new(20.3, 30.7), 0.3).unwrap(),
        ),
        (
            "iso 3",
            Footprint::isotropic(DVec2::new(10.2, 50.1), 3.0).unwrap(),
        ),
        (
            "iso 30",
            Footprint::isotropic(DVec2::new(32.0, 3.0), 30.0).unwrap(),
        ),
        (
            "aniso 20:1 @ 30°",
            Footprint::rotated(DVec2::new(40.5, 12.25), 20.0, 1.0, 30.0).unwrap(),
        ),
    ]
}

#[test]
fn exact_matches_reference_within_its_noise() {
    let sr = 0.03;
    for kind in SurfaceKind::ALL {
        let map = Arc::new(generate(kind, 64, 64, 21));
        let ev = exact(&map);
        let reference = ReferenceEvaluator::new(map.clone(), 4, 1, 0).unwrap();
        let w = window(&map, 4.0 * sr, 2.0 * sr);
        for (name, fp) in footprints() {
            // Wide footprints cost the exact method O(σ²) per point: compare them on every
            // third window point in each direction.
            let stride = if fp.cov().x_axis.x > 100.0 { 3 } else { 1 };
            let idx: Vec<usize> = (0..w.ny)
                .step_by(stride)
                .flat_map(|j| (0..w.nx).step_by(stride).map(move |i| j * w.nx + i))
                .collect();
            let points = w.points();
            let t = std::time::Instant::now();
            let d: Vec<f64> = idx
                .par_iter()
                .map(|&i| ev.eval(&q(fp, sr, points[i])))
                .collect();
            let te = t.elapsed().as_secs_f64();
            let (l1, noise) = l1_vs_reference(&reference, fp, sr, &w, 10_000_000, &idx, &d);
            eprintln!(
                "{kind} {name}: rel L1 {l1:.3e}, reference noise {noise:.3e}, ratio {:.2} \
                 ({} points, exact {te:.1} s, reference {:.1} s)",
                l1 / noise,
                idx.len(),
                t.elapsed().as_secs_f64() - te
            );
            // A deterministic test (fixed seed); 1.5× the expected noise L1 leaves room for the
            // noise's own spread across correlated window points (measured ratios: 0.5–1.2).
            assert!(
                l1 <= 1.5 * noise,
                "{kind} {name}: relative L1 {l1:.3e} above the reference noise {noise:.3e}"
            );
        }
    }
}

/// A scratched map with ⊥ texels (invalid and NaN normals).
fn holed_map(w: usize, h: usize, addressing: Addressing) -> Arc<NormalMap> {
    let mut normals = glints::ndf::procedural::generate_normals(SurfaceKind::Scratches, w, h, 5);
    for (i, n) in normals.iter_mut().enumerate() {
        let (x, y) = (i % w, i / w);
        if (x / 3 + y / 5) % 7 == 0 && (x + y) % 2 == 0 {
            *n = [f32::NAN, 0.0, 1.0];
        } else if x == 0 && y % 4 == 1 {
            *n = [0.0, 0.0, -1.0];
        }
    }
    Arc::new(NormalMap::from_normals(w, h, &normals, addressing).unwrap())
}

#[test]
fn integral_is_one_minus_invalid_mass() {
    let sr = 0.04;
    let map = holed_map(48, 40, Addressing::Wrap);
    let ev = exact(&map);
    for fp in [
        Footprint::isotropic(DVec2::new(20.0, 20.0), 3.0).unwrap(),
        Footprint::isotropic(DVec2::new(0.7, 39.2), 4.0).unwrap(),
        Footprint::rotated(DVec2::new(47.0, 1.0), 12.0, 2.0, 60.0).unwrap(),
    ] {
        let bad = ev.mass_invalid(&fp);
        assert!(bad > 1e-3, "the test map should have ⊥ mass here ({bad})");
        let total = integral(&ev, fp, sr);
        assert!(
            (total - (1.0 - bad)).abs() < 1e-4,
            "{fp:?}: ∫D = {total}, 1 − mass(⊥) = {}",
            1.0 - bad
        );
        // mass(⊥) agrees with the reference's fraction of ⊥ samples.
        let r = ReferenceEvaluator::new(map.clone(), 4, 1, 0).unwrap();
        let one = ReferenceWindow {
            origin: DVec2::ZERO,
            step: 1.0,
            nx: 1,
            ny: 1,
        };
        let mc = r.eval_window(&fp, sr, &one, 1_000_000, 3).invalid_fraction;
        let se = (bad * (1.0 - bad) / 1e6).sqrt();
        assert!((mc - bad).abs() < 5.0 * se, "mass(⊥) {bad} vs MC {mc}");
    }
}

#[test]
fn pruning_error_is_within_documented_bound() {
    let sr = 0.03;
    let map = Arc::new(generate(SurfaceKind::Scratches, 64, 64, 2));
    let ev = exact(&map);
    let fp = Footprint::rotated(DVec2::new(30.0, 30.0), 4.0, 2.0, 20.0).unwrap();
    let w = window(&map, 6.0 * sr, sr);
    let pts = w.points();
    let full: Vec<f64> = pts
        .par_iter()
        .map(|&s| ev.eval_with(&q(fp, sr, s), 12.0, 12.0))
        .collect();
    for kappa in [3.0, 5.0, 7.0] {
        let pruned: Vec<f64> = pts
            .par_iter()
            .map(|&s| ev.eval_with(&q(fp, sr, s), kappa, kappa))
            .collect();
        let qk = std_normal_sf(kappa);
        let point_bound = (8.0 * qk + (-0.5 * kappa * kappa).exp()) / (TAU * sr * sr);
        let mut dropped = 0.0;
        for (f, p) in full.iter().zip(&pruned) {
            assert!(*p <= f * (1.0 + 1e-12) + 1e-300, "pruning added mass");
            assert!(
                f - p <= point_bound,
                "κ={kappa}: pointwise drop {} > {point_bound}",
                f - p
            );
            dropped += (f - p) * w.step * w.step;
        }
        // 8Q(κp) (axis box and eigen-axis slabs) + 4Q(κr).
        let bound = 12.0 * qk;
        eprintln!("κ={kappa}: dropped mass {dropped:.3e}, bound {bound:.3e}");
        assert!(dropped <= bound, "κ={kappa}: dropped {dropped} > {bound}");
        if kappa == 3.0 {
            assert!(dropped > 0.0, "κ = 3 should drop something on this map");
        }
    }
}

fn gauss_r(d: DVec2, sr: f64) -> f64 {
    (-0.5 * d.length_squared() / (sr * sr)).exp() / (TAU * sr * sr)
}

fn constant_map(w: usize, h: usize, n: [f32; 2], addressing: Addressing) -> Arc<NormalMap> {
    Arc::new(NormalMap::from_texels(w, h, vec![Texel::Valid(n); w * h], addressing).unwrap())
}

#[test]
fn constant_map_d_equals_roughness_kernel() {
    let n = DVec2::new(0.3f32 as f64, -0.2f32 as f64);
    for addressing in [Addressing::Wrap, Addressing::Clamp] {
        let map = constant_map(8, 8, [0.3, -0.2], addressing);
        let ev = exact(&map);
        for fp in [
            Footprint::isotropic(DVec2::new(3.3, 4.1), 2.0).unwrap(),
            Footprint::isotropic(DVec2::new(-20.0, 4.1), 0.5).unwrap(),
            Footprint::rotated(DVec2::new(5.0, 5.0), 30.0, 0.2, 70.0).unwrap(),
        ] {
            for sr in [0.01, 0.1] {
                for ds in [DVec2::ZERO, DVec2::new(0.5, 1.0), DVec2::new(-2.0, 0.3)] {
                    let s = n + ds * sr;
                    let d = ev.eval(&q(fp, sr, s));
                    let g = gauss_r(s - n, sr);
                    assert!(
                        (d / g - 1.0).abs() < 1e-6,
                        "{addressing:?} {fp:?} σr={sr}: {d} vs {g}"
                    );
                }
            }
        }
    }
}

#[test]
fn sigma_r_1e_minus_5_is_finite_non_negative_and_normalised() {
    let map = Arc::new(generate(SurfaceKind::Bumps, 32, 32, 4));
    let ev = exact(&map);
    let fp = Footprint::isotropic(DVec2::new(10.0, 12.0), 2.0).unwrap();
    let sr = 1e-5;
    // ∫ D ds by Monte Carlo over s uniform in the normal box (D is smooth at scale ≫ σr
    // away from folds, integrable at folds).
    let (lo, hi) = normal_bbox(&map);
    let area = (hi.x - lo.x) * (hi.y - lo.y);
    let mut rng = glints::ndf::rng::Pcg32::new(9, 9);
    let pts: Vec<DVec2> = (0..4000)
        .map(|_| lo + (hi - lo) * DVec2::new(rng.next_f64(), rng.next_f64()))
        .collect();
    let vals: Vec<f64> = pts.par_iter().map(|&s| ev.eval(&q(fp, sr, s))).collect();
    assert!(vals.iter().all(|v| v.is_finite() && *v >= 0.0));
    let mean = vals.iter().sum::<f64>() / vals.len() as f64;
    let total = mean * area;
    assert!((total - 1.0).abs() < 0.15, "MC ∫D = {total}");
    // Close to σr = 1e-4 away from folds: the median relative difference is small.
    let mut rel: Vec<f64> = pts
        .iter()
        .zip(&vals)
        .filter(|(_, v)| **v > 0.0)
        .take(300)
        .map(|(s, v)| (ev.eval(&q(fp, 1e-4, *s)) / v - 1.0).abs())
        .collect();
    rel.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert!(
        !rel.is_empty() && rel[rel.len() / 2] < 0.02,
        "median rel diff {}",
        rel[rel.len() / 2]
    );
}

#[test]
fn footprint_far_below_texel() {
    let map = Arc::new(generate(SurfaceKind::Flakes, 32, 32, 8));
    let ev = exact(&map);
    let c = DVec2::new(7.31, 19.77);
    let fp = Footprint::new(c, DMat2::from_diagonal(DVec2::splat(1e-4))).unwrap();
    let sr = 0.02;
    let n = ev.mesh().normal_at(c).unwrap();
    let d = ev.eval(&q(fp, sr, n));
    // D ≈ N(0; 0, σr² I + JΣJᵀ) with JΣJᵀ ≤ ~1e-4·|J|²: within 1% of G_r's peak.
    assert!(
        d.is_finite() && (d * TAU * sr * sr - 1.0).abs() < 1e-2,
        "{d}"
    );
    let total = integral(&ev, fp, sr);
    assert!((total - 1.0).abs() < 1e-4, "∫D = {total}");
}

#[test]
fn footprint_far_above_map_tiled() {
    let map = Arc::new(generate(SurfaceKind::Bumps, 16, 16, 3));
    let ev = exact(&map);
    let sr = 0.05;
    // σ = 20 on a 16-texel period is already uniform to e⁻³⁰ (periodic copies path); σ = 500
    // takes the periodised-uniform path. They must agree.
    let near = Footprint::isotropic(DVec2::new(3.0, 5.0), 20.0).unwrap();
    let far = Footprint::isotropic(DVec2::new(3.0, 5.0), 500.0).unwrap();
    for s in [
        DVec2::new(0.0, 0.0),
        DVec2::new(0.2, -0.1),
        DVec2::new(-0.3, 0.25),
    ] {
        let a = ev.eval(&q(near, sr, s));
        let b = ev.eval(&q(far, sr, s));
        assert!(
            a.is_finite() && b.is_finite() && (a / b - 1.0).abs() < 1e-5,
            "{s}: {a} vs {b}"
        );
    }
    let total = integral(&ev, far, sr);
    assert!((total - 1.0).abs() < 1e-4, "∫D = {total}");
    // Clamp addressing: the constant outer ring is stretched over the whole footprint.
    let clamp =
        Arc::new(generate(SurfaceKind::Bumps, 16, 16, 3).with_addressing(Addressing::Clamp));
    let evc = exact(&clamp);
    let total = integral(
        &evc,
        Footprint::isotropic(DVec2::new(8.0, 8.0), 400.0).unwrap(),
        sr,
    );
    assert!((total - 1.0).abs() < 1e-4, "clamp ∫D = {total}");
}

#[test]
fn anisotropic_1000_to_1_rotated() {
    let map = Arc::new(generate(SurfaceKind::Brushed, 64, 64, 6));
    let ev = exact(&map);
    let sr = 0.03;
    let fp = Footprint::rotated(DVec2::new(30.0, 20.0), 100.0, 0.1, 37.0).unwrap();
    let total = integral(&ev, fp, sr);
    assert!((total - 1.0).abs() < 1e-4, "∫D = {total}");
    // Against the reference at a few points.
    let r = ReferenceEvaluator::new(map.clone(), 4, 1, 0).unwrap();
    let w = window(&map, 3.0 * sr, 3.0 * sr);
    let d = eval_window(&ev, fp, sr, &w);
    let all: Vec<usize> = (0..d.len()).collect();
    let (l1, noise) = l1_vs_reference(&r, fp, sr, &w, 2_000_000, &all, &d);
    assert!(l1 < 1.5 * noise, "L1 {l1} vs noise {noise}");
}

#[test]
fn half_vector_outside_disk() {
    let map = Arc::new(generate(SurfaceKind::Scratches, 32, 32, 1));
    let ev = exact(&map);
    let fp = Footprint::isotropic(DVec2::new(4.0, 4.0), 3.0).unwrap();
    for s in [
        DVec2::new(1.5, 0.3),
        DVec2::new(-3.0, 2.0),
        DVec2::new(1e6, 0.0),
        DVec2::new(0.9, 0.9),
    ] {
        let d = ev.eval(&q(fp, 0.05, s));
        assert!(d.is_finite() && (0.0..1e-6).contains(&d), "{s}: {d}");
    }
    for s in [DVec2::new(f64::NAN, 0.0), DVec2::new(f64::INFINITY, 0.0)] {
        assert_eq!(ev.eval(&q(fp, 0.05, s)), 0.0);
    }
    // σr = 0 is the normal field's own density (finite; the scratches' flat base puts
    // normals at exactly s = 0 now that maps keep their f32 values); invalid σr give 0.
    let d0 = ev.eval(&q(fp, 0.0, DVec2::ZERO));
    assert!(d0.is_finite() && d0 >= 0.0, "{d0}");
    for sr in [-1.0, -1e-300, f64::NAN, f64::INFINITY] {
        assert_eq!(ev.eval(&q(fp, sr, DVec2::ZERO)), 0.0);
    }
    // Near the rim of the disk: a map of normals at radius 0.999.
    let rim = constant_map(4, 4, [0.999, 0.0], Addressing::Wrap);
    let evr = exact(&rim);
    let d = evr.eval(&q(fp, 0.01, DVec2::new(1.005, 0.0)));
    let g = gauss_r(DVec2::new(1.005 - 0.999f32 as f64, 0.0), 0.01);
    assert!((d / g - 1.0).abs() < 1e-6);
}

#[test]
fn invalid_texels_and_nans() {
    for addressing in [Addressing::Wrap, Addressing::Clamp] {
        let map = holed_map(24, 20, addressing);
        let ev = exact(&map);
        let sr = 0.05;
        let fp = Footprint::isotropic(DVec2::new(1.0, 1.0), 2.5).unwrap();
        let bad = ev.mass_invalid(&fp);
        let total = integral(&ev, fp, sr);
        assert!(
            bad > 0.0 && (total - (1.0 - bad)).abs() < 1e-4,
            "{addressing:?}: {total} vs {}",
            1.0 - bad
        );
    }
    // All ⊥: D = 0 everywhere.
    let none =
        Arc::new(NormalMap::from_texels(3, 3, vec![Texel::Invalid; 9], Addressing::Wrap).unwrap());
    let ev = exact(&none);
    let fp = Footprint::isotropic(DVec2::new(1.0, 1.0), 1.0).unwrap();
    assert_eq!(ev.eval(&q(fp, 0.1, DVec2::ZERO)), 0.0);
    assert!((ev.mass_invalid(&fp) - 1.0).abs() < 1e-5);
}

#[test]
fn one_by_one_map() {
    for addressing in [Addressing::Wrap, Addressing::Clamp] {
        let map = constant_map(1, 1, [-0.1, 0.4], addressing);
        for k in [1, 4] {
            let ev = ExactEvaluator::new(
                map.clone(),
                PndfConfig {
                    subdiv: k,
                    ..Default::default()
                },
            )
            .unwrap();
            let n = DVec2::new(-0.1f32 as f64, 0.4f32 as f64);
            for sigma in [0.01, 0.7, 50.0] {
                let fp = Footprint::isotropic(DVec2::new(0.2, 0.9), sigma).unwrap();
                let s = n + DVec2::new(0.01, -0.02);
                let d = ev.eval(&q(fp, 0.03, s));
                let g = gauss_r(s - n, 0.03);
                assert!(
                    (d / g - 1.0).abs() < 1e-6,
                    "{addressing:?} k={k} σ={sigma}: {d} vs {g}"
                );
            }
        }
    }
}

#[test]
fn non_square_npot_map() {
    let sr = 0.04;
    for addressing in [Addressing::Wrap, Addressing::Clamp] {
        let map = Arc::new(generate(SurfaceKind::Bumps, 37, 23, 12).with_addressing(addressing));
        let ev = exact(&map);
        for fp in [
            Footprint::isotropic(DVec2::new(36.0, 1.0), 3.0).unwrap(),
            Footprint::rotated(DVec2::new(18.0, 11.0), 9.0, 1.5, -25.0).unwrap(),
        ] {
            let total = integral(&ev, fp, sr);
            assert!(
                (total - 1.0).abs() < 1e-4,
                "{addressing:?} {fp:?}: ∫D = {total}"
            );
            let r = ReferenceEvaluator::new(map.clone(), 4, 1, 0).unwrap();
            let w = window(&map, 3.0 * sr, 2.0 * sr);
            let d = eval_window(&ev, fp, sr, &w);
            let all: Vec<usize> = (0..d.len()).collect();
            let (l1, noise) = l1_vs_reference(&r, fp, sr, &w, 1_000_000, &all, &d);
            assert!(l1 < 1.5 * noise, "{addressing:?}: L1 {l1} vs noise {noise}");
        }
    }
}

#[test]
fn subdivision_matters_only_for_texel_scale_features() {
    let sr = 0.02;
    let l1_between = |map: Arc<NormalMap>, fp: Footprint| {
        let e1 = ExactEvaluator::new(
            map.clone(),
            PndfConfig {
                subdiv: 1,
                ..Default::default()
            },
        )
        .unwrap();
        let e4 = exact(&map);
        let w = window(&map, 5.0 * sr, sr);
        let a = eval_window(&e1, fp, sr, &w);
        let b = eval_window(&e4, fp, sr, &w);
        let mass: f64 = b.iter().sum();
        a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<f64>() / mass
    };
    // Smooth: one wave of wavelength 64 texels, slope amplitude 0.3.
    let smooth = Arc::new(
        NormalMap::from_fn(64, 64, Addressing::Wrap, |i, _| {
            let g = 0.3 * (TAU * (i as f64 + 0.5) / 64.0).sin();
            [(-g) as f32, 0.0, 1.0]
        })
        .unwrap(),
    );
    let fp = Footprint::isotropic(DVec2::new(20.0, 20.0), 6.0).unwrap();
    let smooth_l1 = l1_between(smooth, fp);
    // Texel-scale: flakes (cells ~6 texels with sharp edges).
    let flakes = Arc::new(generate(SurfaceKind::Flakes, 64, 64, 3));
    let flakes_l1 = l1_between(flakes, fp);
    eprintln!("k=1 vs k=4 relative L1: smooth {smooth_l1:.3e}, flakes {flakes_l1:.3e}");
    assert!(smooth_l1 < 0.02, "smooth map: {smooth_l1}");
    assert!(flakes_l1 > 0.1, "flakes: {flakes_l1}");
}

/// `eval_many` shares one traversal and each triangle's constants between nearby points;
/// every answer must equal `eval` at that point (bit for bit by construction; asserted to
/// 1e-12 relative), on wrap maps with periodic copies, clamp maps, maps with ⊥ texels, the
/// periodised-uniform mode, and with non-finite and far-apart points mixed in.
#[test]
fn eval_many_equals_eval_per_point() {
    use glints::ndf::rng::Pcg32;
    let maps: Vec<(&str, Arc<NormalMap>)> = vec![
        (
            "scratches wrap",
            Arc::new(generate(SurfaceKind::Scratches, 48, 40, 2)),
        ),
        (
            "bumps clamp",
            Arc::new(generate(SurfaceKind::Bumps, 32, 32, 4).with_addressing(Addressing::Clamp)),
        ),
        (
            "flakes wrap",
            Arc::new(generate(SurfaceKind::Flakes, 32, 48, 6)),
        ),
        ("holed wrap", holed_map(40, 36, Addressing::Wrap)),
        ("holed clamp", holed_map(40, 36, Addressing::Clamp)),
    ];
    let mut rng = Pcg32::new(9, 12);
    let (mut compared, mut nonzero, mut worst) = (0usize, 0usize, 0.0f64);
    for (name, map) in &maps {
        let ev = exact(map);
        let (w, h) = (map.width() as f64, map.height() as f64);
        for k in 0..14 {
            // Centres anywhere, also near and beyond the map edges (periodic copies / the
            // clamp ring); σ from sub-texel to periodised-uniform (k = 13 on wrap maps).
            let c = DVec2::new(
                (1.4 * rng.next_f64() - 0.2) * w,
                (1.4 * rng.next_f64() - 0.2) * h,
            );
            let sigma = match k {
                13 => 400.0,
                _ => 0.3 * 40f64.powf(rng.next_f64()),
            };
            let fp = if k % 3 == 0 {
                Footprint::rotated(c, sigma, 0.2 * sigma, 360.0 * rng.next_f64()).unwrap()
            } else {
                Footprint::isotropic(c, sigma).unwrap()
            };
            let sr = [0.003, 0.01, 0.05][k % 3];
            // Clusters of points around normals the footprint sees (so groups form), a few
            // uniform ones, one outside the disk and a NaN.
            let mut points = Vec::new();
            for _ in 0..5 {
                let (z1, z2) = rng.normal_pair();
                let base = ev
                    .mesh()
                    .normal_at(c + DVec2::new(z1, z2) * sigma.min(8.0))
                    .unwrap_or(DVec2::ZERO);
                for _ in 0..1 + rng.next_u32() % 5 {
                    let (a, b) = rng.normal_pair();
                    points.push(base + DVec2::new(a, b) * (3.0 * sr));
                }
                points.push(DVec2::new(
                    2.0 * rng.next_f64() - 1.0,
                    2.0 * rng.next_f64() - 1.0,
                ));
            }
            points.push(DVec2::new(1.3, -0.4));
            points.insert(points.len() / 2, DVec2::new(f64::NAN, 0.1));
            let mut many = vec![-1.0; points.len()];
            ev.eval_many(&fp, sr, &points, &mut many);
            for (s, m) in points.iter().zip(&many) {
                let one = ev.eval(&q(fp, sr, *s));
                let rel = (m - one).abs() / one.abs().max(f64::MIN_POSITIVE);
                worst = worst.max(rel);
                assert!(
                    m.to_bits() == one.to_bits() || rel <= 1e-12,
                    "{name} k={k} σ={sigma} s={s}: eval_many {m:e} vs eval {one:e}"
                );
                compared += 1;
                nonzero += (one > 0.0) as usize;
            }
        }
    }
    assert!(nonzero > compared / 3, "{nonzero} of {compared} non-zero");
    assert_eq!(worst, 0.0, "eval_many is bit-for-bit eval");
    // Bad roughness gives zeros, like eval.
    let ev = exact(&maps[0].1);
    let fp = Footprint::isotropic(DVec2::new(3.0, 4.0), 2.0).unwrap();
    let mut out = [1.0; 2];
    ev.eval_many(&fp, f64::NAN, &[DVec2::ZERO, DVec2::ONE * 0.1], &mut out);
    assert_eq!(out, [0.0, 0.0]);
}

/// The position–normal index changes no answer: `exact` through the index equals the scan of
/// every cell of the footprint's region (the same triangles) to 1e-9 relative or 1e-12 of
/// the footprint's peak, on a dense map (scratches, σr = 0.005), a sparse one (rough,
/// σr = 0.001) and one with ⊥ texels, wrap and clamp, for tiny, wide, wrapped and
/// anisotropic footprints, at half vectors on the footprint's own normals and across the disk.
#[test]
fn index_answers_equal_the_scan_of_every_cell() {
    let maps = [
        (
            "scratches",
            Arc::new(generate(SurfaceKind::Scratches, 192, 160, 4)),
            0.005,
        ),
        (
            "rough",
            Arc::new(generate(SurfaceKind::Rough, 128, 128, 5)),
            0.001,
        ),
        ("holed", holed_map(96, 64, Addressing::Wrap), 0.01),
        ("holed clamp", holed_map(96, 64, Addressing::Clamp), 0.01),
    ];
    let footprints = [
        Footprint::isotropic(DVec2::new(40.3, 17.9), 0.3).unwrap(),
        Footprint::isotropic(DVec2::new(3.2, 60.1), 2.0).unwrap(),
        Footprint::isotropic(DVec2::new(90.0, 100.0), 9.0).unwrap(),
        Footprint::isotropic(DVec2::new(-5.0, 130.0), 14.0).unwrap(),
        Footprint::rotated(DVec2::new(70.5, 12.25), 20.0, 1.0, 30.0).unwrap(),
    ];
    let mut rng = glints::ndf::rng::Pcg32::new(3, 7);
    let mut compared = 0;
    for (name, map, sr) in &maps {
        let ev = exact(map);
        for fp in footprints {
            let points: Vec<DVec2> = (0..8)
                .map(|i| {
                    if i < 4 {
                        let (z1, z2) = rng.normal_pair();
                        let x = fp.center() + DVec2::new(z1, z2) * fp.cov().x_axis.x.sqrt();
                        ev.mesh().normal_at(x).unwrap_or(DVec2::ZERO)
                    } else {
                        DVec2::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5) * 1.6
                    }
                })
                .collect();
            let scan: Vec<f64> = points
                .par_iter()
                .map(|&s| ev.eval_scan(&q(fp, *sr, s)))
                .collect();
            let peak = scan.iter().cloned().fold(0.0, f64::max);
            for (s, b) in points.iter().zip(&scan) {
                let a = ev.eval(&q(fp, *sr, *s));
                assert!(
                    (a - b).abs() <= 1e-9 * b + 1e-12 * peak,
                    "{name} {fp:?} s={s}: index {a:e}, scan {b:e}"
                );
                compared += usize::from(*b > 0.0);
            }
        }
    }
    assert!(compared > 60, "only {compared} non-zero answers compared");
}
