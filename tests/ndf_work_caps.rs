//! Every P-NDF query's work is bounded: footprints spanning many periods of a wrap map are
//! replaced by an equivalent one where that is exact, or narrowed and counted (the
//! `{1e300, 0, 1}` footprint that never returned), and `auto` answers footprints beyond its
//! cap with `smooth`.

use glam::{DMat2, DVec2};
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::{
    method, ExactEvaluator, Footprint, Method, MethodOptions, PndfConfig, PndfEvaluator, PndfQuery,
    ReferenceEvaluator,
};
use std::sync::Arc;

fn query(cov: DMat2, s: DVec2) -> PndfQuery {
    PndfQuery {
        footprint: Footprint::new(DVec2::new(5.3, 9.1), cov).unwrap(),
        sigma_r: 0.05,
        s,
    }
}

#[test]
fn footprints_uniform_along_a_lattice_axis_are_replaced_exactly() {
    // σx = 1e4 texels on a 16-texel period: 6250 periods, uniform along x, narrow in y.
    let map = Arc::new(generate(SurfaceKind::Bumps, 16, 16, 4));
    let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
    let reference = ReferenceEvaluator::new(map, 4, 400_000, 3).unwrap();
    let cov = DMat2::from_diagonal(DVec2::new(1e8, 1.0));
    let (mut peak, mut worst) = (0.0f64, 0.0f64);
    for s in [
        DVec2::new(0.0, 0.0),
        DVec2::new(0.05, -0.03),
        DVec2::new(-0.08, 0.1),
    ] {
        let q = query(cov, s);
        let (a, b) = (exact.eval(&q), reference.eval(&q));
        peak = peak.max(b);
        worst = worst.max((a - b).abs());
    }
    assert!(peak > 1.0, "the queries see mass: {peak}");
    assert!(
        worst <= 0.03 * peak,
        "exact vs Monte Carlo: {worst} of {peak}"
    );
    assert_eq!(
        exact.capped_queries(),
        0,
        "an exact replacement is not a cap"
    );
}

#[test]
fn huge_footprints_return_finite_answers_and_caps_are_counted() {
    let map = Arc::new(generate(SurfaceKind::Scratches, 32, 32, 4));
    let options = MethodOptions::default();
    let rotated = |angle: f64| {
        let r = DMat2::from_angle(angle);
        r * DMat2::from_diagonal(DVec2::new(1e12, 1.0)) * r.transpose()
    };
    for m in [Method::Exact, Method::Yan14, Method::Lod, Method::Auto] {
        let ev = method::build(m, map.clone(), &options).unwrap();
        // Axis-aligned and astronomically wide: uniform along its axis, not counted.
        let v = ev.eval(&query(
            DMat2::from_diagonal(DVec2::new(1e300, 1.0)),
            DVec2::ZERO,
        ));
        assert!(v.is_finite() && v >= 0.0, "{m}: {v}");
        // Long along a direction far from every short lattice direction: its periodisation
        // is uniform to e⁻⁴⁰ (answered over one period, not counted).
        let before = ev.capped_queries();
        let v = ev.eval(&query(rotated(0.3), DVec2::ZERO));
        assert!(v.is_finite() && v >= 0.0, "{m}: {v}");
        assert_eq!(ev.capped_queries(), before, "{m} at 0.3 rad");
        // Long along the lattice diagonal: the coefficient at k = (1, −1)/32 stays ≈ 1, so
        // neither uniform nor uniform along an axis: narrowed and counted by all.
        let before = ev.capped_queries();
        let v = ev.eval(&query(rotated(std::f64::consts::FRAC_PI_4), DVec2::ZERO));
        assert!(v.is_finite() && v >= 0.0, "{m}: {v}");
        assert_eq!(ev.capped_queries(), before + 1, "{m} along the diagonal");
    }
    // Below the cap nothing is counted.
    let ev = method::build(Method::Exact, map, &options).unwrap();
    ev.eval(&query(
        DMat2::from_diagonal(DVec2::new(4.0, 1.0)),
        DVec2::ZERO,
    ));
    assert_eq!(ev.capped_queries(), 0);
}

#[test]
fn smooth_takes_astronomical_footprints() {
    // Found by fuzz/pndf_query: the tap count of a 1e150-texel footprint overflowed usize.
    let map = Arc::new(generate(SurfaceKind::Flakes, 8, 8, 1));
    let ev = method::build(Method::Smooth, map, &MethodOptions::default()).unwrap();
    for cov in [
        DMat2::from_diagonal(DVec2::new(1e300, 1e-3)),
        DMat2::from_diagonal(DVec2::new(1e-3, 1e300)),
    ] {
        let v = ev.eval(&query(cov, DVec2::new(0.01, 0.0)));
        assert!(v.is_finite() && v >= 0.0, "{v}");
    }
    // Also found by the fuzzer: a centre far outside the map overflowed the texel indices.
    for addressing in [
        glints::ndf::Addressing::Wrap,
        glints::ndf::Addressing::Clamp,
    ] {
        let normals = glints::ndf::procedural::generate_normals(SurfaceKind::Flakes, 8, 8, 1);
        let map =
            Arc::new(glints::ndf::NormalMap::from_normals(8, 8, &normals, addressing).unwrap());
        let ev = method::build(Method::Smooth, map.clone(), &MethodOptions::default()).unwrap();
        let auto = method::build(Method::Auto, map, &MethodOptions::default()).unwrap();
        let q = PndfQuery {
            footprint: Footprint::new(
                DVec2::new(1e200, -1e200),
                DMat2::from_diagonal(DVec2::new(2.0, 1.0)),
            )
            .unwrap(),
            sigma_r: 0.05,
            s: DVec2::ZERO,
        };
        let v = ev.eval(&q);
        assert!(v.is_finite() && v >= 0.0, "{addressing:?}: {v}");
        // auto's choice reads the same far texels.
        let v = auto.eval(&q);
        assert!(v.is_finite() && v >= 0.0, "auto {addressing:?}: {v}");
        // And the interpolant (which the reference and the renderer read) there.
        let mesh = glints::ndf::MeshView::new(
            Arc::new(glints::ndf::NormalMap::from_normals(8, 8, &normals, addressing).unwrap()),
            4,
        )
        .unwrap();
        assert!(
            mesh.normal_at(DVec2::new(1e200, -3e19)).is_some(),
            "{addressing:?}"
        );
    }
}

#[test]
fn every_method_answers_finite_at_denormal_roughness() {
    // Found by fuzz/pndf_query: the reference gave NaN at σr = 1.4e-309 (inf · 0).
    let map = Arc::new(generate(SurfaceKind::Bumps, 4, 4, 1));
    for m in Method::ALL {
        let ev = method::build(m, map.clone(), &MethodOptions::default()).unwrap();
        for sigma_r in [1.39e-309, 1e-200, 1e-160] {
            let q = PndfQuery {
                sigma_r,
                ..query(DMat2::IDENTITY, DVec2::ZERO)
            };
            let v = ev.eval(&q);
            assert!(v.is_finite() && v >= 0.0, "{m} at σr = {sigma_r}: {v}");
        }
        // A NaN half vector (the reference gave NaN) answers 0.
        let v = ev.eval(&query(DMat2::IDENTITY, DVec2::new(f64::NAN, 0.0)));
        assert_eq!(v, 0.0, "{m}");
    }
}

#[test]
fn footprints_whose_determinant_overflows_are_refused() {
    // Found by fuzz/pndf_query as a hang: det = 1e82·6e228 − (3e247)² is inf − inf = NaN,
    // which the positivity test let through.
    let cov = DMat2::from_cols(
        DVec2::new(1.47e82, -2.85e247),
        DVec2::new(-2.85e247, 5.9e228),
    );
    assert!(Footprint::new(DVec2::ZERO, cov).is_err());
    // Positive definite but with an unrepresentable determinant.
    assert!(Footprint::new(DVec2::ZERO, DMat2::from_diagonal(DVec2::new(1e200, 1e200))).is_err());
    // Still accepted: wide, thin and 1e300-anisotropic ones with a finite determinant.
    assert!(Footprint::new(DVec2::ZERO, DMat2::from_diagonal(DVec2::new(1e300, 1.0))).is_ok());
}

/// `(x span, y span)` in periods and region area in texels of `fp`'s truncation at `kappa`.
fn extent(fp: &Footprint, kappa: f64, w: f64, h: f64) -> (f64, f64, f64) {
    let c = fp.cov();
    (
        2.0 * kappa * c.x_axis.x.sqrt() / w,
        2.0 * kappa * c.y_axis.y.sqrt() / h,
        4.0 * kappa * kappa * c.determinant().sqrt(),
    )
}

#[test]
fn bounded_footprints_stay_within_the_period_and_texel_caps() {
    use glints::ndf::rng::Pcg32;
    use glints::ndf::{MAX_PERIODS, MAX_REGION_TEXELS};
    let mut rng = Pcg32::new(7, 1);
    for (w, h) in [(8usize, 8usize), (64, 32), (512, 512)] {
        let map = Arc::new(generate(SurfaceKind::Bumps, w, h, 2));
        let exact = ExactEvaluator::new(map, PndfConfig::default()).unwrap();
        let (wf, hf) = (w as f64, h as f64);
        let area_cap = MAX_REGION_TEXELS.max(wf * hf);
        let (mut capped, mut kept) = (0, 0);
        for _ in 0..4000 {
            // Log-uniform principal deviations from 0.01 to 1e6 texels, any angle.
            let s1 = 10f64.powf(-2.0 + 8.0 * rng.next_f64());
            let s2 = 10f64.powf(-2.0 + 8.0 * rng.next_f64());
            let r = DMat2::from_angle(std::f64::consts::PI * rng.next_f64());
            let cov = r * DMat2::from_diagonal(DVec2::new(s1 * s1, s2 * s2)) * r.transpose();
            let Ok(fp) = Footprint::new(DVec2::new(3.0, -2.0), cov) else {
                continue;
            };
            let kappa = [1.0, 5.0, 40.0][rng.next_u32() as usize % 3];
            let before = exact.capped_queries();
            let out = exact.bounded_footprint(&fp, kappa);
            let (sx, sy, area) = extent(&out, kappa, wf, hf);
            let uniform = glints::ndf::PrincipalAxes::of(out.cov()).var_minor
                >= 40.0 / (2.0 * std::f64::consts::PI.powi(2)) * wf.max(hf).powi(2);
            assert!(
                uniform
                    || (sx <= MAX_PERIODS * (1.0 + 1e-9)
                        && sy <= MAX_PERIODS * (1.0 + 1e-9)
                        && area <= area_cap * (1.0 + 1e-9)),
                "{w}×{h} κ {kappa}: σ {s1:e}, {s2:e} → spans {sx}, {sy}, area {area:e}"
            );
            assert_eq!(out.center(), fp.center());
            if exact.capped_queries() > before {
                capped += 1;
            } else {
                kept += 1;
                let (sx, sy, area) = extent(&fp, kappa, wf, hf);
                if sx <= MAX_PERIODS && sy <= MAX_PERIODS && area <= area_cap {
                    assert_eq!(out.cov(), fp.cov(), "within the caps: unchanged");
                }
            }
        }
        assert!(
            capped > 100 && kept > 100,
            "{w}×{h}: {capped} capped, {kept} kept"
        );
    }
}

#[test]
fn the_texel_cap_binds_before_the_period_cap_on_large_maps() {
    // σ = 300 texels on a 256² wrap map at κ = 5: 11.7 periods per axis (under 16) but a
    // 2.8e6-texel … 9e6-texel region (over 2²²), and not uniform over the period (σ < 1.42 P).
    let map = Arc::new(generate(SurfaceKind::Bumps, 256, 256, 3));
    for m in [Method::Exact, Method::Yan14, Method::Lod, Method::Wu25] {
        let ev = method::build(m, map.clone(), &MethodOptions::default()).unwrap();
        let q = query(
            DMat2::from_diagonal(DVec2::splat(9e4)),
            DVec2::new(0.9, 0.0),
        );
        let v = ev.eval(&q);
        assert!(v.is_finite() && v >= 0.0, "{m}: {v}");
        assert_eq!(ev.capped_queries(), 1, "{m}");
        // Under both caps: σ = 100 texels.
        let q = query(
            DMat2::from_diagonal(DVec2::splat(1e4)),
            DVec2::new(0.9, 0.0),
        );
        ev.eval(&q);
        assert_eq!(ev.capped_queries(), 1, "{m}");
    }
}

#[test]
fn cutoffs_beyond_forty_sigma_act_as_forty() {
    // Found by fuzz/capi_sequence as a hang: κp = 1e300 made an 8×8 map's truncation box
    // 1e299 periods wide, which narrowing the major axis alone could not bound.
    let map = Arc::new(generate(SurfaceKind::Flakes, 8, 8, 5));
    let huge = PndfConfig {
        subdiv: 5,
        kappa_p: 1e300,
        kappa_r: 1e300,
    };
    let forty = PndfConfig {
        kappa_p: 40.0,
        kappa_r: 40.0,
        ..huge
    };
    for m in [Method::Exact, Method::Yan14, Method::Lod, Method::Wu25] {
        let options = |config| MethodOptions {
            config,
            ..MethodOptions::default()
        };
        let a = method::build(m, map.clone(), &options(huge)).unwrap();
        let b = method::build(m, map.clone(), &options(forty)).unwrap();
        for (sigma_r, s) in [
            (1.37e-230, DVec2::new(1e-25, 0.0)),
            (0.05, DVec2::new(0.02, -0.01)),
            (0.3, DVec2::ZERO),
        ] {
            let q = PndfQuery {
                footprint: Footprint::new(
                    DVec2::new(0.1875, -3.0625),
                    DMat2::from_diagonal(DVec2::splat(0.1875)),
                )
                .unwrap(),
                sigma_r,
                s,
            };
            let (va, vb) = (a.eval(&q), b.eval(&q));
            assert!(va.is_finite() && va >= 0.0, "{m}: {va}");
            assert_eq!(va.to_bits(), vb.to_bits(), "{m} at σr {sigma_r}");
        }
    }
    let exact = ExactEvaluator::new(map, huge).unwrap();
    assert_eq!(exact.config().kappa_p, 40.0);
    assert_eq!(exact.config().kappa_r, 40.0);
}
