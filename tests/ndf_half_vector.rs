//! The P-NDF with the half vector turning across the footprint,
//! `D = ∫ G_p(x) G_r(n(x) − h₀ − H (x − c)) dx` (docs/design.md §2.6): every method that
//! models it against a closed form on a constant map (including footprints a wrap map's
//! periodisation answers over one period), `exact` against the Monte Carlo reference with the
//! same gradient, the methods built on the triangle kernel against `exact`, and the constant
//! half vector as a negative control.

use glam::{DMat2, DVec2};
use glints::ndf::method::{self, Method, MethodOptions};
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::{
    ExactEvaluator, Footprint, NormalMap, PndfConfig, PndfEvaluator, PndfQuery, ReferenceEvaluator,
};
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::sync::Arc;

fn q(footprint: Footprint, sigma_r: f64, s: DVec2) -> PndfQuery {
    PndfQuery {
        footprint,
        sigma_r,
        s,
    }
}

/// `N(d; 0, C)`.
fn gaussian(d: DVec2, c: DMat2) -> f64 {
    (-0.5 * d.dot(c.inverse() * d)).exp() / (TAU * c.determinant().sqrt())
}

/// A gradient of size `g` (disk units per texel) with unequal, rotated columns.
fn gradient(g: f64) -> DMat2 {
    DMat2::from_cols(DVec2::new(0.9 * g, 0.3 * g), DVec2::new(-0.2 * g, 0.7 * g))
}

/// On a constant map the target's spread is a Gaussian convolution:
/// `D(s) = N(n₀ − s; 0, σr² I + H Σ Hᵀ)`, for local footprints and for those a wrap map's
/// periodisation answers over one period (uniform, and uniform along one axis).
#[test]
fn a_constant_map_gives_the_roughness_widened_by_the_turning() {
    let n0 = [0.1, -0.05, 0.99];
    let map = Arc::new(NormalMap::from_fn(8, 8, Default::default(), |_, _| n0).unwrap());
    let glints::ndf::Texel::Valid([s0, t0]) = map.texel(0, 0) else {
        panic!("a valid texel")
    };
    let m = DVec2::new(s0 as f64, t0 as f64);
    let sr = 0.01;
    // (footprint, gradient size, whether a period's uniformity answers it).
    let cases = [
        // A local footprint, turning by about σr across it.
        (
            Footprint::rotated(DVec2::new(3.2, 1.7), 3.0, 1.5, 30.0).unwrap(),
            0.004,
            false,
        ),
        // Uniform over the 8² period.
        (
            Footprint::rotated(DVec2::new(1.0, 2.0), 60.0, 50.0, 10.0).unwrap(),
            2e-4,
            true,
        ),
        // Uniform along x only.
        (
            Footprint::rotated(DVec2::new(1.0, 2.0), 400.0, 1.0, 0.0).unwrap(),
            3e-5,
            true,
        ),
    ];
    let methods = [
        Method::Exact,
        Method::Yan14,
        Method::Lod,
        Method::Smooth,
        Method::Auto,
        Method::Prefiltered,
    ];
    for (fp, g, periodised) in cases {
        let h = gradient(g);
        let fp = fp.with_half_vector_gradient(h).unwrap();
        let widened = DMat2::from_diagonal(DVec2::splat(sr * sr)) + h * fp.cov() * h.transpose();
        let peak = gaussian(DVec2::ZERO, widened);
        for m_ in methods {
            // yan14's approximate mass is 8 % off on the periodised modes' proxy triangles
            // with a constant half vector too (1722 against 1592 here): not its gradient.
            if m_ == Method::Yan14 && periodised {
                continue;
            }
            let ev = method::build(m_, map.clone(), &MethodOptions::default()).unwrap();
            // yan14's approximate erf is good to about 1e-2; prefiltered and auto answer
            // within their 1 % tolerance.
            let tol = match m_ {
                Method::Yan14 => 2e-2,
                Method::Auto | Method::Prefiltered => 1e-2,
                _ => 1e-6,
            };
            for ds in [
                DVec2::ZERO,
                DVec2::new(0.012, 0.0),
                DVec2::new(-0.004, 0.015),
            ] {
                let s = m + ds;
                let want = gaussian(m - s, widened);
                let got = ev.eval(&q(fp, sr, s));
                assert!(
                    (got - want).abs() <= tol * peak,
                    "{m_} σ {:?} H {g}: D({ds}) = {got}, closed form {want} (peak {peak})",
                    fp.cov()
                );
            }
        }
    }
}

/// The constant half vector misses that widening: the same check fails without `H`.
#[test]
fn the_constant_half_vector_fails_the_closed_form() {
    let map =
        Arc::new(NormalMap::from_fn(8, 8, Default::default(), |_, _| [0.0, 0.0, 1.0]).unwrap());
    let fp = Footprint::rotated(DVec2::new(3.2, 1.7), 3.0, 1.5, 30.0).unwrap();
    let (sr, h) = (0.01, gradient(0.004));
    let widened = DMat2::from_diagonal(DVec2::splat(sr * sr)) + h * fp.cov() * h.transpose();
    let ev = ExactEvaluator::new(map, PndfConfig::default()).unwrap();
    let constant = ev.eval(&q(fp, sr, DVec2::ZERO));
    let want = gaussian(DVec2::ZERO, widened);
    assert!(
        (constant - want).abs() > 0.2 * want,
        "{constant} vs {want}: the turning must matter here for the test to have teeth"
    );
}

/// `exact` with the gradient against the Monte Carlo reference with the same gradient, on
/// three maps, rotated footprints and gradients that turn the target by 0.5–2 σr across the
/// footprint: within the reference's noise (4 standard errors) plus 1e-4 of the peak; the
/// constant half vector is far outside it.
#[test]
fn exact_matches_the_reference_with_a_turning_half_vector() {
    let cases = [
        (SurfaceKind::Bumps, 2.0, 1.0, 0.02, 0.004),
        (SurfaceKind::Scratches, 4.0, 2.5, 0.01, 0.002),
        (SurfaceKind::Flakes, 3.0, 3.0, 0.01, 0.003),
    ];
    let mut constant_worst = 0.0f64;
    for (kind, sx, sy, sr, g) in cases {
        let map = Arc::new(generate(kind, 64, 64, 5));
        let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
        let reference = ReferenceEvaluator::new(map.clone(), 4, 4_000_000, 11).unwrap();
        let fp = Footprint::rotated(DVec2::new(20.3, 41.8), sx, sy, 25.0)
            .unwrap()
            .with_half_vector_gradient(gradient(g))
            .unwrap();
        let flat = Footprint::new(fp.center(), fp.cov()).unwrap();
        // Points around the footprint's own normals: where D is large.
        let mean = exact.mesh().normal_at(fp.center()).unwrap_or(DVec2::ZERO);
        let points: Vec<DVec2> = (0..25)
            .map(|k| mean + DVec2::new((k % 5) as f64 - 2.0, (k / 5) as f64 - 2.0) * (1.5 * sr))
            .collect();
        let rows: Vec<(f64, f64, f64, f64)> = points
            .par_iter()
            .map(|&s| {
                let est = reference.estimate(&q(fp, sr, s));
                (
                    exact.eval(&q(fp, sr, s)),
                    est.value,
                    est.std_error,
                    exact.eval(&q(flat, sr, s)),
                )
            })
            .collect();
        let peak = rows.iter().map(|r| r.1).fold(0.0, f64::max);
        assert!(peak > 0.0, "{kind}: nothing to compare");
        for (s, (e, r, se, _)) in points.iter().zip(&rows) {
            assert!(
                (e - r).abs() <= 4.0 * se + 1e-4 * peak,
                "{kind}: D({s}) exact {e}, reference {r} ± {se}"
            );
        }
        let worst = rows.iter().map(|r| (r.3 - r.1).abs()).fold(0.0, f64::max) / peak;
        constant_worst = constant_worst.max(worst);
    }
    assert!(
        constant_worst > 0.05,
        "the constant half vector stays within {constant_worst} of the peak: no teeth"
    );
}

/// The methods built on the triangle kernel answer the turning query as `exact` does:
/// `yan14` within its erf's error, `lod` at θ = 0 within the cut-off's tail, `auto` within its tolerance of the peak, and `prefiltered` (footprints of 16
/// texels and more) within its tolerance; `smooth` (the moments of `n − H x`) close where the
/// map is locally flat.
#[test]
fn the_kernel_methods_agree_with_exact_on_a_turning_half_vector() {
    let map = Arc::new(generate(SurfaceKind::Bumps, 128, 128, 3));
    let options = MethodOptions::default();
    let exact = method::build(Method::Exact, map.clone(), &options).unwrap();
    let lod0 = method::build(
        Method::Lod,
        map.clone(),
        &MethodOptions {
            lod_threshold: 0.0,
            ..options
        },
    )
    .unwrap();
    let auto = method::build(Method::Auto, map.clone(), &options).unwrap();
    let yan14 = method::build(Method::Yan14, map.clone(), &options).unwrap();
    let prefiltered = method::build(Method::Prefiltered, map.clone(), &options).unwrap();
    let mesh = glints::ndf::MeshView::new(map.clone(), 4).unwrap();
    for (sigma, g) in [(1.5, 0.004), (5.0, 0.0015), (20.0, 0.0004)] {
        let sr = 0.02;
        let fp = Footprint::rotated(DVec2::new(60.2, 71.9), sigma, 0.6 * sigma, 40.0)
            .unwrap()
            .with_half_vector_gradient(gradient(g))
            .unwrap();
        let mean = mesh.normal_at(fp.center()).unwrap();
        let points: Vec<DVec2> = (0..49)
            .map(|k| mean + DVec2::new((k % 7) as f64 - 3.0, (k / 7) as f64 - 3.0) * sr)
            .collect();
        let want: Vec<f64> = points.iter().map(|&s| exact.eval(&q(fp, sr, s))).collect();
        let peak = want.iter().cloned().fold(0.0, f64::max);
        assert!(peak > 0.0);
        for (i, &s) in points.iter().enumerate() {
            let query = q(fp, sr, s);
            let check = |name: &str, got: f64, tol: f64| {
                assert!(
                    (got - want[i]).abs() <= tol * peak,
                    "{name} σ {sigma}: D({s}) = {got}, exact {} (peak {peak})",
                    want[i]
                );
            };
            // θ = 0 takes only exactly flat patches; lod prunes its triangles by the widened
            // original-space box, exact by the mapped one: they differ within the roughness
            // cut-off's tail.
            check("lod θ=0", lod0.eval(&query), 1e-6);
            check("yan14", yan14.eval(&query), 2e-2);
            check("auto", auto.eval(&query), 1e-2);
            if sigma >= 16.0 {
                check("prefiltered", prefiltered.eval(&query), 1e-2);
            }
        }
    }
}

/// `smooth`'s lobe of `n − H (x − c)` on a locally flat region widens as the closed form
/// does, and `eval_many` equals `eval` point by point with a gradient.
#[test]
fn smooth_widens_and_eval_many_matches_eval_with_a_gradient() {
    let map =
        Arc::new(NormalMap::from_fn(16, 16, Default::default(), |_, _| [0.0, 0.0, 1.0]).unwrap());
    let sr = 0.01;
    let h = gradient(0.002);
    let fp = Footprint::isotropic(DVec2::new(5.0, 5.0), 4.0)
        .unwrap()
        .with_half_vector_gradient(h)
        .unwrap();
    let widened = DMat2::from_diagonal(DVec2::splat(sr * sr)) + h * fp.cov() * h.transpose();
    let smooth = method::build(Method::Smooth, map.clone(), &MethodOptions::default()).unwrap();
    let got = smooth.eval(&q(fp, sr, DVec2::ZERO));
    let want = gaussian(DVec2::ZERO, widened);
    assert!((got / want - 1.0).abs() < 1e-6, "{got} vs {want}");
    let bumps = Arc::new(generate(SurfaceKind::Scratches, 64, 64, 2));
    let exact = ExactEvaluator::new(bumps, PndfConfig::default()).unwrap();
    let points: Vec<DVec2> = (0..12)
        .map(|k| DVec2::new(0.004 * k as f64 - 0.02, 0.001 * k as f64))
        .collect();
    let mut many = vec![0.0; points.len()];
    exact.eval_many(&fp, sr, &points, &mut many);
    for (s, m) in points.iter().zip(&many) {
        assert_eq!(*m, exact.eval(&q(fp, sr, *s)), "eval_many at {s}");
    }
}
