//! Every P-NDF query's work is bounded: footprints spanning many periods of a wrap map are
//! replaced by an equivalent one where that is exact, or narrowed and counted (issue 10's
//! `{1e300, 0, 1}` hang), and `auto` answers footprints beyond its cap with `smooth`.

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
    let rotated = {
        let r = DMat2::from_angle(0.3);
        r * DMat2::from_diagonal(DVec2::new(1e12, 1.0)) * r.transpose()
    };
    for m in [Method::Exact, Method::Yan14, Method::Lod, Method::Auto] {
        let ev = method::build(m, map.clone(), &options).unwrap();
        // Axis-aligned and astronomically wide: replaced exactly, not counted (auto caps it).
        let v = ev.eval(&query(
            DMat2::from_diagonal(DVec2::new(1e300, 1.0)),
            DVec2::ZERO,
        ));
        assert!(v.is_finite() && v >= 0.0, "{m}: {v}");
        let before = ev.capped_queries();
        // Long along a direction that is not a lattice axis: narrowed, counted.
        let v = ev.eval(&query(rotated, DVec2::ZERO));
        assert!(v.is_finite() && v >= 0.0, "{m}: {v}");
        assert_eq!(ev.capped_queries(), before + 1, "{m}");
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
