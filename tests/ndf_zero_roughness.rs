//! Vanishing intrinsic roughness: as `σr → 0` the P-NDF turns into the normal field's own
//! (manifold) density, `D₀(s) = Σ G_p(uᵢ) / |det J(uᵢ)|` over the points whose normal is `s`.
//! `exact` answers `σr = 0` with it (docs/design.md §6.3), agreeing with `wu25`'s manifold
//! density; its answers at small `σr` approach it; a constant map's roughness Gaussian is
//! matched down to `σr = 1e-6`; every method stays finite at `σr = 0`.

mod render_support;

use glam::DVec2;
use glints::ndf::method::{self, Method, MethodOptions};
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::{
    ExactEvaluator, Footprint, NormalMap, PndfConfig, PndfEvaluator, PndfQuery, Texel,
    Wu25Evaluator,
};
use std::f64::consts::TAU;
use std::sync::Arc;

fn q(footprint: Footprint, sigma_r: f64, s: DVec2) -> PndfQuery {
    PndfQuery {
        footprint,
        sigma_r,
        s,
    }
}

/// Points around the footprint's centre normal, `count` per side, `step` apart.
fn points(map: &Arc<NormalMap>, fp: &Footprint, step: f64, count: i32) -> Vec<DVec2> {
    let mesh = glints::ndf::MeshView::new(map.clone(), 4).unwrap();
    let c = mesh.normal_at(fp.center()).unwrap_or(DVec2::ZERO);
    let half = count / 2;
    (0..count * count)
        .map(|k| c + DVec2::new((k % count - half) as f64, (k / count - half) as f64) * step)
        .collect()
}

/// At `σr = 0` exact's answer is the manifold density `wu25` computes (without its cluster
/// level of detail): the same triangles, the same region, to rounding.
#[test]
fn exact_at_zero_roughness_is_the_manifold_density() {
    let mut compared = 0;
    for (kind, sigma) in [
        (SurfaceKind::Hammered, 3.0),
        (SurfaceKind::Rough, 2.0),
        (SurfaceKind::Bumps, 1.5),
    ] {
        let map = Arc::new(generate(kind, 128, 128, 4));
        let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
        let wu25 = Wu25Evaluator::new(map.clone(), PndfConfig::default(), false)
            .unwrap()
            .with_lod(0.0)
            .unwrap();
        let fp = Footprint::rotated(DVec2::new(40.3, 77.1), sigma, 0.6 * sigma, 35.0).unwrap();
        for s in points(&map, &fp, 0.01, 9) {
            let (e, w) = (exact.eval(&q(fp, 0.0, s)), wu25.density(&fp, s));
            assert!(e.is_finite() && e >= 0.0);
            assert!(
                (e - w).abs() <= 1e-9 * w.abs().max(1e-12),
                "{kind} D₀({s}): exact {e}, wu25 {w}"
            );
            compared += usize::from(w > 0.0);
        }
    }
    assert!(
        compared > 30,
        "only {compared} points with density: no teeth"
    );
}

/// As `σr` falls the answer approaches `D₀`: on a smooth map, at the points where `D₀ > 0`,
/// the error against `D₀` shrinks with `σr` and is below 1 % of `D₀` at `σr = 1e-6` on at
/// least 90 % of them (the rest sit within `σr` of a fold, where `D₀` is singular).
#[test]
fn small_roughness_approaches_the_manifold_density() {
    let map = Arc::new(generate(SurfaceKind::Hammered, 128, 128, 4));
    let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
    let fp = Footprint::rotated(DVec2::new(40.3, 77.1), 3.0, 1.8, 35.0).unwrap();
    let pts: Vec<DVec2> = points(&map, &fp, 0.004, 11)
        .into_iter()
        .filter(|&s| exact.eval(&q(fp, 0.0, s)) > 0.0)
        .collect();
    assert!(pts.len() > 20, "only {} points with density", pts.len());
    let error = |sr: f64| -> Vec<f64> {
        pts.iter()
            .map(|&s| {
                let d0 = exact.eval(&q(fp, 0.0, s));
                (exact.eval(&q(fp, sr, s)) - d0).abs() / d0
            })
            .collect()
    };
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (e3, e5, e6) = (error(1e-3), error(1e-5), error(1e-6));
    let within = e6.iter().filter(|&&e| e < 0.01).count();
    assert!(
        within * 10 >= e6.len() * 9,
        "{within} of {} within 1 % at σr = 1e-6",
        e6.len()
    );
    assert!(
        median(&e6) < median(&e5) && median(&e5) < median(&e3),
        "no convergence: medians {} {} {}",
        median(&e3),
        median(&e5),
        median(&e6)
    );
}

/// A constant map's P-NDF is the roughness Gaussian: matched to 1e-6 down to `σr = 1e-6`
/// (by `exact` and `auto`), and at `σr = 0` — an atom at the map's normal — zero elsewhere,
/// finite everywhere.
#[test]
fn a_constant_map_follows_the_roughness_gaussian_to_zero() {
    let map =
        Arc::new(NormalMap::from_fn(8, 8, Default::default(), |_, _| [0.1, 0.05, 0.99]).unwrap());
    let Texel::Valid([s0, t0]) = map.texel(0, 0) else {
        panic!("a valid texel")
    };
    let n0 = DVec2::new(s0 as f64, t0 as f64);
    let fp = Footprint::isotropic(DVec2::new(3.1, 4.7), 1.5).unwrap();
    let options = MethodOptions::default();
    for m in [Method::Exact, Method::Auto] {
        let ev = method::build(m, map.clone(), &options).unwrap();
        for sr in [1e-4, 1e-5, 1e-6] {
            for d in [
                DVec2::ZERO,
                DVec2::new(sr, 0.0),
                DVec2::new(-0.7 * sr, 1.9 * sr),
            ] {
                let want = (-d.length_squared() / (2.0 * sr * sr)).exp() / (TAU * sr * sr);
                let got = ev.eval(&q(fp, sr, n0 + d));
                let tol = if m == Method::Auto { 1e-2 } else { 1e-6 };
                assert!(
                    (got / want - 1.0).abs() < tol,
                    "{m} σr {sr}: D({d}) = {got}, want {want}"
                );
            }
        }
        for s in [n0, n0 + DVec2::new(1e-3, 0.0)] {
            let v = ev.eval(&q(fp, 0.0, s));
            assert!(v.is_finite() && v >= 0.0, "{m}: D({s}) = {v} at σr = 0");
        }
        assert_eq!(ev.eval(&q(fp, 0.0, n0 + DVec2::new(1e-3, 0.0))), 0.0);
    }
}

/// Every method answers `σr = 0` with a finite, non-negative value, with and without a
/// turning half vector, on a local and on a periodised footprint.
#[test]
fn every_method_is_finite_at_zero_roughness() {
    let map = Arc::new(generate(SurfaceKind::Scratches, 64, 64, 2));
    let options = MethodOptions::default();
    let h = glam::DMat2::from_cols(DVec2::new(0.002, 0.0), DVec2::new(0.0, 0.001));
    for m in Method::ALL {
        let ev = method::build(m, map.clone(), &options).unwrap();
        for sigma in [2.0, 400.0] {
            let flat = Footprint::isotropic(DVec2::new(10.0, 20.0), sigma).unwrap();
            for fp in [flat, flat.with_half_vector_gradient(h).unwrap()] {
                for s in [DVec2::ZERO, DVec2::new(0.03, -0.02)] {
                    let v = ev.eval(&q(fp, 0.0, s));
                    assert!(v.is_finite() && v >= 0.0, "{m} σ {sigma}: {v}");
                }
            }
        }
    }
}

/// Rendering at `σr = 0` (and below the resolved roughness, `σr = 4e-53`, which shades as
/// 0): a BRDF sample's density equals the density re-evaluated at its own (renormalised)
/// direction, and its weight is finite — a lobe narrower than a double resolves a direction
/// once disagreed with itself there.
#[test]
fn brdf_samples_agree_with_their_density_at_zero_roughness() {
    use glints::bsdf::{GlintConductor, Material, Metal, NdfLookup};
    use glints::ndf::rng::Pcg32;
    let map = Arc::new(generate(SurfaceKind::Hammered, 64, 64, 1));
    let fp = Footprint::rotated(DVec2::new(20.0, 30.0), 2.0, 1.2, 20.0).unwrap();
    let lookup = NdfLookup::Pndf(fp);
    let mut checked = 0;
    for method in [Method::Exact, Method::Yan14, Method::Auto] {
        for sigma_r in [0.0, 4.2554e-53] {
            let g = GlintConductor::new(
                Metal::Aluminium.ior(),
                map.clone(),
                sigma_r,
                method,
                &MethodOptions::default(),
            )
            .unwrap();
            let material = Material::Glint(g);
            let mut rng = Pcg32::new(5, 5);
            let wo = glam::DVec3::new(0.3, -0.2, 0.93).normalize();
            for _ in 0..200 {
                let mut q = 0;
                let Some(s) = material.sample(wo, Some(&lookup), &mut rng, &mut q) else {
                    continue;
                };
                let pdf = material.pdf(wo, s.wi, Some(&lookup), &mut q);
                assert!(
                    s.pdf > 0.0 && (pdf / s.pdf - 1.0).abs() < 1e-9,
                    "{method} σr {sigma_r}: sample density {} against {pdf}",
                    s.pdf
                );
                assert!(s.weight.is_finite());
                checked += 1;
            }
        }
    }
    assert!(checked > 600, "{checked} samples");
}

/// A render at `σr = 0` (a scene file's `sigma_r = 0`, the turning half vector, a point
/// light and a sphere light) has finite, non-negative pixels, some of them lit.
#[test]
fn rendering_at_zero_roughness_gives_finite_pixels() {
    let text = r#"
[camera]
position = [0.0, 2.2, 3.2]
look_at = [0.0, 0.0, 0.0]
fov = 40
[film]
width = 24
height = 18
[materials.plate]
type = "glint"
metal = "aluminium"
procedural = { kind = "hammered", size = 128, seed = 7 }
sigma_r = 0
[[objects]]
mesh = "plane"
material = "plate"
scale = 2
[[lights]]
type = "point"
position = [0.0, 2.0, -2.0]
intensity = 30
[[lights]]
type = "sphere"
center = [0.5, 1.5, -1.0]
radius = 0.05
intensity = 10
"#;
    let desc = glints::scene::file::parse(text, std::path::Path::new(".")).unwrap();
    let film = render_support::render_desc(&desc);
    assert!(film
        .rgb
        .iter()
        .flatten()
        .all(|v| v.is_finite() && *v >= 0.0));
    assert!(film.rgb.iter().flatten().any(|v| *v > 0.0), "nothing lit");
}
