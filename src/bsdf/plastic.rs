//! A Lambert base under a dielectric coating, computed as Mitsuba 3's `plastic` (smooth
//! coating) and `roughplastic` (rough coating) compute it.
//!
//! `f(wo, wi) = F(wi·h) D(h) G1(wi) G1(wo) / (4 cosθi cosθo)  +  R' t(cosθi) t(cosθo) / (π η²)`
//!
//! - the specular lobe of the coating: the dielectric Fresnel of `η = int_ior / ext_ior`,
//!   an analytic microfacet `D` and Smith's separable masking–shadowing (Mitsuba's `G`);
//! - the diffuse base `R` seen through the coating: `t(μ)` is the fraction of light
//!   arriving at cosine `μ` that crosses the coating (in and out), `1/η²` the radiance
//!   compression inside it, and `R' = R / (1 − F_int)` (`R / (1 − R·F_int)` with
//!   `nonlinear`) sums the light the coating reflects back down, `F_int` its cosine-weighted
//!   internal reflectance.
//!
//! Smooth coating: `t(μ) = 1 − F(μ)` and `F_int = F_dr(1/η)`
//! ([`fresnel_diffuse_reflectance`]). Rough coating: `t(μ)` tabulated at
//! [`TRANSMITTANCE_POINTS`] cosines `k/63` (the first `1e-6`) and interpolated linearly,
//! each the visible-normal average of `G1(wt, m) (1 − F(wo·m))` over the refracted `wt`;
//! `F_int` the mean over the same cosines of `2μ` times the visible-normal average of
//! `G1(wr, m) F(wo·m, 1/η)` over the reflected `wr` — Gauss–Legendre in the sampler's two
//! uniforms, 32 × 32 points for `η > 1`, 128 × 128 for `η < 1`, as Mitsuba's
//! `eval_transmittance` and `eval_reflectance` do. These tables ([`CoatingTables`]) depend on
//! `η` and the interface only: they are computed once per distinct `(η, distribution, α)`
//! in the process ([`CoatingTables::shared`]), their 64 cosines in parallel.
//!
//! Directions are in the local shading frame (`z` the normal), `wo` to the viewer, `wi` to
//! the light; values per steradian, RGB.

use super::fresnel::{fresnel_dielectric, fresnel_diffuse_reflectance};
use super::microfacet::{
    brdf_denominator, half_vector, Distribution, LightSpread, Microfacet, VisibleNormals,
};
use super::table_cache::TableCache;
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::{Arc, LazyLock};

/// Cosines at which a rough coating's transmittance is tabulated (Mitsuba's
/// `MI_ROUGH_TRANSMITTANCE_RES`).
pub const TRANSMITTANCE_POINTS: usize = 64;

/// How light crosses the coating.
#[derive(Clone, Debug, PartialEq)]
pub enum Coating {
    /// A smooth interface: `t(μ) = 1 − F(μ)`.
    Smooth,
    /// A rough interface: its tables, shared by every plastic of the same index and
    /// interface.
    Rough { tables: Arc<CoatingTables> },
}

/// A rough coating's tables (see the module documentation), which depend on its relative
/// index `η` and its interface's distribution and `α` only.
#[derive(Clone, Debug, PartialEq)]
pub struct CoatingTables {
    /// `t(μ)` at the cosines `k / (TRANSMITTANCE_POINTS − 1)` (the first `1e-6`).
    pub transmittance: [f64; TRANSMITTANCE_POINTS],
    /// `F_int`, the coating's cosine-weighted reflectance of light from inside.
    pub internal_reflectance: f64,
}

/// The exact parameters a rough coating's tables are computed from: `η`, the distribution
/// and `α` (floats by their bit patterns).
type CoatingKey = (u64, Distribution, u64);

/// Every rough coating's tables the process has computed.
static COATING_TABLES: LazyLock<TableCache<CoatingKey, CoatingTables>> =
    LazyLock::new(TableCache::default);

/// How many rough coatings' tables the process has computed (each distinct parameter set
/// once, see [`CoatingTables::shared`]).
pub fn coating_table_builds() -> usize {
    COATING_TABLES.builds()
}

impl CoatingTables {
    /// Computes the tables of a coating of index `eta` (positive, not 1) with the rough
    /// interface `microfacet`, without the cache: the cosines in parallel, each by the same
    /// arithmetic whatever the thread, and `F_int` summed in the cosines' order, so the
    /// tables do not depend on the threads.
    pub fn compute(eta: f64, microfacet: &Microfacet) -> CoatingTables {
        let per_cosine: Vec<(f64, f64)> = (0..TRANSMITTANCE_POINTS)
            .into_par_iter()
            .map(|k| {
                let mu = table_cosine(k);
                let wo = DVec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
                (
                    coating_average(microfacet, wo, eta, Interaction::Transmit),
                    coating_average(microfacet, wo, 1.0 / eta, Interaction::Reflect),
                )
            })
            .collect();
        let mut transmittance = [0.0; TRANSMITTANCE_POINTS];
        let mut internal = 0.0;
        for (k, (t, r)) in per_cosine.into_iter().enumerate() {
            transmittance[k] = t;
            internal += r * table_cosine(k);
        }
        CoatingTables {
            transmittance,
            internal_reflectance: 2.0 * internal / TRANSMITTANCE_POINTS as f64,
        }
    }

    /// The tables of `(eta, microfacet)`, computed by [`Self::compute`] on the first request
    /// for these exact parameters in the process and shared from then on.
    pub fn shared(eta: f64, microfacet: &Microfacet) -> Arc<CoatingTables> {
        COATING_TABLES.get_or_build(&coating_key(eta, microfacet), || {
            CoatingTables::compute(eta, microfacet)
        })
    }

    /// Whether the process already holds the tables of `(eta, microfacet)` (so
    /// [`Self::shared`] will not compute them).
    pub fn cached(eta: f64, microfacet: &Microfacet) -> bool {
        COATING_TABLES.contains(&coating_key(eta, microfacet))
    }
}

/// The cache key of a coating's tables.
fn coating_key(eta: f64, microfacet: &Microfacet) -> CoatingKey {
    (
        eta.to_bits(),
        microfacet.distribution,
        microfacet.alpha.to_bits(),
    )
}

/// A diffuse base under a dielectric coating (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Plastic {
    /// Relative index of refraction `η = int_ior / ext_ior`, positive, not 1.
    pub eta: f64,
    /// The coating's specular lobe (a smooth coating's mirror reflection is stood in for by
    /// a narrow lobe: the renderer has no delta BSDF).
    pub microfacet: Microfacet,
    /// The base's albedo `R` (RGB in `[0, 1]`).
    pub diffuse_reflectance: DVec3,
    /// `R' = R / (1 − R·F_int)` (colours shift with internal scattering) instead of
    /// `R / (1 − F_int)`.
    pub nonlinear: bool,
    coating: Coating,
    /// `F_int`: the coating's cosine-weighted reflectance of light from inside.
    internal_reflectance: f64,
    /// `∫ t(μ) 2μ dμ`: the share of uniform diffuse light from outside that crosses in.
    hemispherical_transmittance: f64,
}

impl Plastic {
    /// Mitsuba's `plastic`: a smooth coating of index `eta`, its mirror reflection drawn
    /// with the narrow lobe `specular`. Errors name a bad `eta`.
    pub fn smooth(
        eta: f64,
        specular: Microfacet,
        diffuse_reflectance: DVec3,
        nonlinear: bool,
    ) -> Result<Plastic, String> {
        check_eta(eta)?;
        let coating = Coating::Smooth;
        Ok(Plastic {
            eta,
            microfacet: specular,
            diffuse_reflectance,
            nonlinear,
            internal_reflectance: fresnel_diffuse_reflectance(1.0 / eta),
            hemispherical_transmittance: hemispherical(&coating, eta),
            coating,
        })
    }

    /// Mitsuba's `roughplastic`: a coating of index `eta` with the rough interface
    /// `microfacet` (tables as in the module documentation, shared with every plastic of
    /// the same `eta` and interface: [`CoatingTables::shared`]). Errors name a bad `eta`.
    pub fn rough(
        eta: f64,
        microfacet: Microfacet,
        diffuse_reflectance: DVec3,
        nonlinear: bool,
    ) -> Result<Plastic, String> {
        check_eta(eta)?;
        let tables = CoatingTables::shared(eta, &microfacet);
        let internal_reflectance = tables.internal_reflectance;
        let coating = Coating::Rough { tables };
        Ok(Plastic {
            eta,
            microfacet,
            diffuse_reflectance,
            nonlinear,
            internal_reflectance,
            hemispherical_transmittance: hemispherical(&coating, eta),
            coating,
        })
    }

    /// How light crosses the coating.
    pub fn coating(&self) -> &Coating {
        &self.coating
    }

    /// `F_int`, the coating's cosine-weighted reflectance of light from inside.
    pub fn internal_reflectance(&self) -> f64 {
        self.internal_reflectance
    }

    /// `t(μ)`: the fraction of light arriving at cosine `μ ∈ [0, 1]` that crosses the
    /// coating.
    pub fn transmittance(&self, mu: f64) -> f64 {
        transmittance(&self.coating, self.eta, mu)
    }

    /// `R'`, the base albedo with the coating's internal reflections summed.
    pub fn effective_reflectance(&self) -> DVec3 {
        let r = self.diffuse_reflectance;
        let f = self.internal_reflectance;
        if self.nonlinear {
            r / (DVec3::ONE - r * f)
        } else {
            r / (1.0 - f)
        }
    }

    /// The diffuse part of `f` for cosines `cos_o`, `cos_i` (both > 0).
    pub fn diffuse(&self, cos_o: f64, cos_i: f64) -> DVec3 {
        self.effective_reflectance()
            * (self.transmittance(cos_o) * self.transmittance(cos_i) / (PI * self.eta * self.eta))
    }

    /// `f(wo, wi)` for directions above the surface (0 otherwise); the light's spread
    /// widens the specular lobe to `√(α² + 2σlight²)`, as for the smooth conductor.
    pub fn eval(&self, wo: DVec3, wi: DVec3, light: LightSpread) -> DVec3 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return DVec3::ZERO;
        }
        let mf = Microfacet {
            alpha: (self.microfacet.alpha.powi(2) + 2.0 * light.sigma * light.sigma).sqrt(),
            ..self.microfacet
        };
        self.diffuse(wo.z, wi.z) + DVec3::splat(self.specular_with(&mf, wo, wi))
    }

    /// The specular lobe's value (grey) with lobe `mf`.
    fn specular_with(&self, mf: &Microfacet, wo: DVec3, wi: DVec3) -> f64 {
        let Some(h) = half_vector(wo, wi) else {
            return 0.0;
        };
        let g = mf.g1(wi, h) * mf.g1(wo, h);
        fresnel_dielectric(wi.dot(h), self.eta) * mf.d(h) * g / brdf_denominator(wi, wo)
    }

    /// The directional albedo of the diffuse part for a viewer at cosine `cos_o`:
    /// `R' t(cosθo) ∫ t(μ) 2μ dμ / η²`.
    pub fn diffuse_albedo(&self, cos_o: f64) -> DVec3 {
        self.effective_reflectance()
            * (self.transmittance(cos_o) * self.hemispherical_transmittance / (self.eta * self.eta))
    }

    /// The probability of drawing the specular lobe for a viewer at cosine `cos_o`, as
    /// Mitsuba weighs it: `(1 − t) w / ((1 − t) w + t (1 − w))` with `w = 1 / (1 + R̄)`
    /// (`R̄` the RGB mean of `R`).
    pub fn specular_weight(&self, cos_o: f64) -> f64 {
        let w = 1.0 / (1.0 + self.diffuse_reflectance.element_sum() / 3.0);
        let t = self.transmittance(cos_o);
        let specular = (1.0 - t) * w;
        let total = specular + t * (1.0 - w);
        if total > 0.0 {
            specular / total
        } else {
            1.0
        }
    }
}

/// `η` must be positive, finite and not 1 (an index-matched coating is no interface).
fn check_eta(eta: f64) -> Result<(), String> {
    if eta.is_finite() && eta > 0.0 && eta != 1.0 {
        Ok(())
    } else {
        Err(format!(
            "the coating's relative index of refraction must be positive and not 1, got {eta}"
        ))
    }
}

/// The `k`-th tabulated cosine, `k / (TRANSMITTANCE_POINTS − 1)`, at least `1e-6`.
fn table_cosine(k: usize) -> f64 {
    (k as f64 / (TRANSMITTANCE_POINTS - 1) as f64).max(1e-6)
}

/// `t(μ)` of `coating` with index `eta`; the table is interpolated linearly (Mitsuba's
/// `lerp_gather`).
fn transmittance(coating: &Coating, eta: f64, mu: f64) -> f64 {
    let mu = mu.clamp(0.0, 1.0);
    match coating {
        Coating::Smooth => 1.0 - fresnel_dielectric(mu, eta),
        Coating::Rough { tables } => {
            let t = &tables.transmittance;
            let x = mu * (TRANSMITTANCE_POINTS - 1) as f64;
            let k = (x as usize).min(TRANSMITTANCE_POINTS - 2);
            let w = x - k as f64;
            (1.0 - w) * t[k] + w * t[k + 1]
        }
    }
}

/// `∫ t(μ) 2μ dμ` by 2-point Gauss–Legendre on each of the table's 63 intervals: exact for
/// the interpolated table, and within 1e-6 of the smooth coating's `1 − F_dr(η)`.
fn hemispherical(coating: &Coating, eta: f64) -> f64 {
    let n = TRANSMITTANCE_POINTS - 1;
    let half = 0.5 / n as f64;
    let offset = half / 3f64.sqrt();
    (0..n)
        .map(|k| {
            let mid = (k as f64 + 0.5) / n as f64;
            [mid - offset, mid + offset]
                .iter()
                .map(|&mu| transmittance(coating, eta, mu) * 2.0 * mu * half)
                .sum::<f64>()
        })
        .sum()
}

/// Which way light leaves a microfacet in [`coating_average`].
#[derive(Clone, Copy, PartialEq, Eq)]
enum Interaction {
    /// Reflected: `G1(wr, m) F(wo·m)`.
    Reflect,
    /// Refracted: `G1(wt, m) (1 − F(wo·m))`.
    Transmit,
}

/// The visible-normal average, seen from `wo`, of the energy a microfacet of index `eta`
/// reflects or transmits and that is not masked on the way out, by Gauss–Legendre in the
/// sampler's uniforms (32² points for `eta > 1`, else 128²). The sampler's parts that depend
/// on one uniform are computed once per node of the rule ([`VisibleNormals`]): the same
/// normals as [`Microfacet::sample_visible`] at each point, bit for bit.
fn coating_average(mf: &Microfacet, wo: DVec3, eta: f64, way: Interaction) -> f64 {
    let rule = rule_for(eta);
    let view = VisibleNormals::new(mf, wo);
    let across: Vec<[f64; 2]> = rule
        .iter()
        .map(|&(x2, _)| view.across(0.5 * x2 + 0.5))
        .collect();
    let mut sum = 0.0;
    for &(x1, w1) in rule {
        let along = view.along(0.5 * x1 + 0.5);
        for (&(_, w2), &u2) in rule.iter().zip(&across) {
            if let Some((energy, masked)) = facet_share(mf, wo, view.normal(along, u2), eta, way) {
                sum += 0.25 * w1 * w2 * energy * masked;
            }
        }
    }
    sum
}

/// The Gauss–Legendre rule [`coating_average`] uses for index `eta`: 32 points for
/// `eta > 1`, else 128 (each computed once in the process).
fn rule_for(eta: f64) -> &'static [(f64, f64)] {
    static RULE_32: LazyLock<Vec<(f64, f64)>> = LazyLock::new(|| gauss_legendre(32));
    static RULE_128: LazyLock<Vec<(f64, f64)>> = LazyLock::new(|| gauss_legendre(128));
    if eta > 1.0 {
        &RULE_32
    } else {
        &RULE_128
    }
}

/// What the microfacet `m` seen from `wo` gives [`coating_average`]: the energy it reflects
/// or transmits and the masking `G1` on the way out, when the light leaves on the side it
/// should (`None` otherwise, and under total internal reflection for a transmission).
fn facet_share(
    mf: &Microfacet,
    wo: DVec3,
    m: DVec3,
    eta: f64,
    way: Interaction,
) -> Option<(f64, f64)> {
    let c = wo.dot(m);
    let f = fresnel_dielectric(c, eta);
    let (out, energy) = match way {
        Interaction::Reflect => (m * (2.0 * c) - wo, f),
        Interaction::Transmit => (refract(wo, m, eta)?, 1.0 - f),
    };
    let escapes = match way {
        Interaction::Reflect => out.z > 0.0,
        Interaction::Transmit => out.z < 0.0,
    };
    escapes.then(|| (energy, masking(mf, out, m)))
}

/// Smith's `G1(v, m)` for `v` on either side of the surface: 0 unless `v` sees the front
/// of `m` from its side (`(v·m)·v.z > 0`), else `1/(1 + Λ(|v.z|))`.
fn masking(mf: &Microfacet, v: DVec3, m: DVec3) -> f64 {
    if v.dot(m) * v.z <= 0.0 {
        return 0.0;
    }
    1.0 / (1.0 + mf.lambda(DVec3::new(v.x, v.y, v.z.abs())))
}

/// `wo` (unit, above `m`) refracted through the microfacet `m` into a medium of relative
/// index `eta`; `None` under total internal reflection.
fn refract(wo: DVec3, m: DVec3, eta: f64) -> Option<DVec3> {
    let c = wo.dot(m);
    let inv = 1.0 / eta;
    let cos_t2 = 1.0 - inv * inv * (1.0 - c * c);
    (cos_t2 > 0.0).then(|| m * (c * inv - cos_t2.sqrt()) - wo * inv)
}

/// The `n`-point Gauss–Legendre rule on `[−1, 1]`: nodes and weights (Newton on `Pₙ` from
/// Tricomi's initial guesses, to 1e-15).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut derivative = 1.0;
            for _ in 0..100 {
                let (p, dp) = legendre(n, x);
                derivative = dp;
                let step = p / dp;
                x -= step;
                if step.abs() < 1e-15 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * derivative * derivative))
        })
        .collect()
}

/// `Pₙ(x)` and `Pₙ'(x)` by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let k = k as f64;
        (p0, p1) = (p1, ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k);
    }
    let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, dp)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`coating_average`] one sample at a time, through [`Microfacet::sample_visible`].
    fn coating_average_per_sample(mf: &Microfacet, wo: DVec3, eta: f64, way: Interaction) -> f64 {
        let rule = gauss_legendre(if eta > 1.0 { 32 } else { 128 });
        let mut sum = 0.0;
        for &(x1, w1) in &rule {
            for &(x2, w2) in &rule {
                let m = mf.sample_visible(wo, 0.5 * x1 + 0.5, 0.5 * x2 + 0.5);
                if let Some((energy, masked)) = facet_share(mf, wo, m, eta, way) {
                    sum += 0.25 * w1 * w2 * energy * masked;
                }
            }
        }
        sum
    }

    /// The quadrature with the sampler's parts computed once per node is the one sample at
    /// a time, bit for bit, for both distributions, both ways and both rules.
    #[test]
    fn factored_quadrature_is_the_per_sample_one() {
        for distribution in [Distribution::Beckmann, Distribution::Ggx] {
            let mf = Microfacet {
                distribution,
                alpha: 0.27,
            };
            for mu in [1e-6, 0.3, 0.9, 1.0] {
                let wo = DVec3::new((1.0f64 - mu * mu).sqrt(), 0.0, mu);
                for (eta, way) in [
                    (1.5, Interaction::Transmit),
                    (1.0 / 1.5, Interaction::Reflect),
                ] {
                    let fast = coating_average(&mf, wo, eta, way);
                    let plain = coating_average_per_sample(&mf, wo, eta, way);
                    assert_eq!(fast.to_bits(), plain.to_bits(), "{distribution} μ {mu}");
                }
            }
        }
    }

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in [2, 5, 32, 128] {
            let rule = gauss_legendre(n);
            let total: f64 = rule.iter().map(|&(_, w)| w).sum();
            assert!((total - 2.0).abs() < 1e-12, "{n}: Σw = {total}");
            // ∫ x^(2n−2) dx = 2 / (2n − 1) over [−1, 1].
            let deg = 2 * n as i32 - 2;
            let moment: f64 = rule.iter().map(|&(x, w)| w * x.powi(deg)).sum();
            assert!(
                (moment - 2.0 / (deg as f64 + 1.0)).abs() < 1e-12,
                "{n}: {moment}"
            );
        }
    }

    /// A nearly smooth rough coating tends to the smooth one: its table is `1 − F(μ)`, its
    /// internal reflectance the 64-point mean of `2μ F(μ, 1/η)` (Mitsuba's quadrature, 1.5 %
    /// below the smooth coating's `F_dr(1/η)` = 0.597 at η = 1.5).
    #[test]
    fn a_sharp_rough_coating_is_the_smooth_one() {
        let mf = Microfacet {
            distribution: Distribution::Beckmann,
            alpha: 1e-3,
        };
        let rough = Plastic::rough(1.5, mf, DVec3::splat(0.5), false).unwrap();
        let smooth = Plastic::smooth(1.5, mf, DVec3::splat(0.5), false).unwrap();
        for mu in [0.05, 0.3, 0.6, 0.95] {
            let (r, s) = (rough.transmittance(mu), smooth.transmittance(mu));
            assert!((r - s).abs() < 2e-3, "μ {mu}: rough {r}, smooth {s}");
        }
        let mean: f64 = (0..TRANSMITTANCE_POINTS)
            .map(|k| {
                let mu = table_cosine(k);
                2.0 * mu * fresnel_dielectric(mu, 1.0 / 1.5) / TRANSMITTANCE_POINTS as f64
            })
            .sum();
        let r = rough.internal_reflectance();
        assert!(
            (r - mean).abs() < 2e-3,
            "F_int rough {r}, 64-point mean {mean}"
        );
        let s = smooth.internal_reflectance();
        assert!(
            (s - 0.5968).abs() < 1e-4 && r < s - 0.005,
            "smooth {s}, rough {r}"
        );
        let hemi = 1.0 - fresnel_diffuse_reflectance(1.5);
        assert!((smooth.hemispherical_transmittance - hemi).abs() < 1e-3);
    }
}
