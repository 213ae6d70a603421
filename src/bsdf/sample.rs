//! Sampling every material's BRDF: a direction `wi` with its weight `f·cosθi/pdf`, the
//! density `pdf(wi)` for multiple importance sampling, and the directional albedo
//! (`docs/sampling.md` states the densities).
//!
//! Directions are unit vectors in the local shading frame (`z` = shading normal), `wo` to
//! the viewer, `wi` to the light; densities are per steradian of `wi`. Sampling uses the
//! material's own roughness (`LightSpread::default()`, i.e. `σr` for the glint conductor).
//!
//! Specular lobes:
//! - glint conductor: the half vector `h` is drawn from the footprint's P-NDF exactly —
//!   `x ~ G_p`, `s = n(x) + σr·z` (`z` standard normal, disk units), `h = (s, √(1−|s|²))` —
//!   so its density is `D(h) cosθh` per solid angle of `h` and
//!   `pdf(wi) = D(h) cosθh / (4 |wo·h|)` (with `dωi = 4 |wo·h| dωh`). The lookup
//!   [`NdfLookup::PointNormal`] draws `s` around the single normal the same way.
//! - smooth conductor and plastic coating: visible normals
//!   ([`crate::bsdf::Microfacet::sample_visible`]), so `pdf(wi) = G1(wo) D(h) / (4 wo.z)`.
//!
//! Lambert (and the plastic's base): cosine-weighted, `pdf = cosθi/π`. A material with both
//! lobes picks the specular one with probability [`Material::specular_probability`]; `pdf`
//! is the mixture's density and the weight is the whole `f` (every lobe) times `cosθi` over
//! it.

use super::fresnel::{fresnel_dielectric, ComplexIor};
use super::material::{GlintConductor, Material, NdfLookup};
use super::microfacet::{brdf_denominator, half_vector, LightSpread, Microfacet};
use super::turning::PixelMotion;
use crate::ndf::rng::Pcg32;
use crate::ndf::Footprint;
use glam::{DMat2, DVec2, DVec3};
use std::f64::consts::{PI, TAU};

/// The lobe a sample came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lobe {
    /// The microfacet (P-NDF or analytic) conductor lobe.
    Specular,
    /// The Lambert lobe (the conductors' `base`, or [`Material::Diffuse`]).
    Diffuse,
}

/// One sampled direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// The sampled direction to the light, unit, `wi.z > 0`.
    pub wi: DVec3,
    /// `f(wo, wi)·cosθi / pdf`, RGB (all lobes of `f`).
    pub weight: DVec3,
    /// The solid-angle density with which `wi` was drawn (`> 0`), equal to
    /// [`Material::pdf`] for `wi`.
    pub pdf: f64,
    /// Which lobe produced `wi`.
    pub lobe: Lobe,
}

/// One direction drawn from one lobe of a glint conductor and weighted for that lobe alone
/// ([`GlintConductor::sample_lobe`]); drawing it makes no P-NDF query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LobeSample {
    /// The sampled direction to the light, unit, `wi.z > 0`.
    pub wi: DVec3,
    /// `f_lobe(wo, wi)·cosθi / (P(lobe)·pdf_lobe(wi))`, RGB: the chosen lobe's part of `f`
    /// over the lobe's selection probability and its own density. Its expectation is the
    /// albedo `∫ f cosθi dωi`, as [`BsdfSample::weight`]'s is.
    pub weight: DVec3,
    /// Which lobe produced `wi`.
    pub lobe: Lobe,
}

/// Where a pixel's film offsets land around a hit, for drawing footprint positions as
/// brute force's sub-pixel rays land instead of from the footprint's Gaussian: exact on the
/// hit's tangent plane, whose first-order image of the offsets the footprint is. An offset
/// `σ z` (pixels, `z` standard normal, `σ` the footprint's share of the pixel filter) lands
/// at texel `c + texels · z / (1 + perspective · z)` and is seen along the direction
/// `view[0] + view[1] z.x + view[2] z.y` (local frame, towards the surface, unnormalised);
/// an offset with `1 + perspective · z ≤ 0` misses the plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilmProjection {
    /// Texels per unit of `z`: the footprint's `Juv · σ` (`Juv` texels per pixel).
    pub texels: DMat2,
    /// `σ k`, `k` the relative change per pixel of the distance along the ray to the plane.
    pub perspective: DVec2,
    /// The ray through the offset: its direction at `z = 0`, and its change per unit of
    /// `z.x` and of `z.y`.
    pub view: [DVec3; 3],
    /// Where the offset lands on the plane, to first order: the point's motion (world units,
    /// local frame) per unit of `z.x` and of `z.y`.
    pub points: [DVec3; 2],
}

impl FilmProjection {
    /// How the pixel's rays move at `z = 0`, for the half vector's gradient
    /// ([`PixelMotion`]): texels and points as above, the unit view direction's change from
    /// `view`.
    pub fn motion(&self) -> PixelMotion {
        let v = self.view[0];
        let len = v.length();
        let u = v / len;
        // wo = −v/|v|: dwo = −(I − u uᵀ) dv / |v|.
        let turn = |dv: DVec3| -(dv - u * u.dot(dv)) / len;
        PixelMotion {
            texels: self.texels,
            points: self.points,
            views: [turn(self.view[1]), turn(self.view[2])],
        }
    }
}

/// The specular lobe's probability is clamped into `[MIN_LOBE_PROBABILITY,
/// 1 − MIN_LOBE_PROBABILITY]` when a material has both lobes.
pub const MIN_LOBE_PROBABILITY: f64 = 0.05;

/// The most uniforms one [`Material::sample`] draws: the lobe choice, then two for the
/// diffuse direction or the smooth conductor's visible normal, or four for the glint
/// conductor (two Box–Muller pairs: footprint position, roughness offset).
pub const BRDF_SAMPLE_DIMENSIONS: usize = 5;

/// Where [`Material::sample`] takes its uniform random numbers from, in `[0, 1)`, one at a
/// time in a fixed order: `u[0]` chooses the lobe; the diffuse lobe and the smooth
/// conductor use `u[1], u[2]`; the glint conductor maps `u[1], u[2]` (footprint position)
/// and `u[3], u[4]` (roughness offset) to normals by Box–Muller. At most
/// [`BRDF_SAMPLE_DIMENSIONS`] per sample.
pub trait UniformSource {
    /// The next uniform in `[0, 1)`.
    fn next_uniform(&mut self) -> f64;
}

impl UniformSource for Pcg32 {
    #[inline]
    fn next_uniform(&mut self) -> f64 {
        self.next_f64()
    }
}

/// A host's uniforms for one sample (a C caller's own sampler, QMC or not), handed out in
/// order; every entry must be in `[0, 1)`.
#[derive(Clone, Copy, Debug)]
pub struct HostUniforms {
    values: [f64; BRDF_SAMPLE_DIMENSIONS],
    used: usize,
}

impl HostUniforms {
    /// The source handing out `values[0]`, `values[1]`, … (the caller checks the range).
    pub fn new(values: [f64; BRDF_SAMPLE_DIMENSIONS]) -> Self {
        HostUniforms { values, used: 0 }
    }
}

impl UniformSource for HostUniforms {
    /// `values[i]` for the `i`-th call; the sampler never asks for more than
    /// [`BRDF_SAMPLE_DIMENSIONS`] (the index wraps rather than panicking if it did).
    #[inline]
    fn next_uniform(&mut self) -> f64 {
        let v = self.values[self.used % BRDF_SAMPLE_DIMENSIONS];
        self.used += 1;
        v
    }
}

/// A pair of standard normal variates from the next two uniforms of `u` (Box–Muller; for
/// a [`Pcg32`] the same numbers as [`Pcg32::normal_pair`]).
fn normal_pair(u: &mut impl UniformSource) -> (f64, f64) {
    let u1 = u.next_uniform();
    box_muller(u1, u.next_uniform())
}

/// Points of the deterministic Halton rule [`Material::albedo`] integrates with.
pub const ALBEDO_POINTS: usize = 4096;

impl Material {
    /// The probability that [`Material::sample`] draws from the specular lobe: 0 for Lambert
    /// (and a glint conductor without a lookup, which reflects its base only), 1 for a
    /// conductor without base, else `F̄ / (F̄ + b̄)` clamped into `[0.05, 0.95]`, with `F̄` the
    /// RGB mean of the Fresnel reflectance at `cosθo` and `b̄` that of the base albedo. A
    /// plastic weighs its lobes as Mitsuba does ([`crate::bsdf::Plastic::specular_weight`]),
    /// clamped likewise.
    pub fn specular_probability(&self, wo: DVec3, lookup: Option<&NdfLookup>) -> f64 {
        match (self, lookup) {
            (Material::Glint(g), Some(_)) => g.specular_probability(wo),
            (Material::Smooth(s), _) => conductor_lobe_probability(s.ior, s.base, wo),
            (Material::Plastic(p), _) => p
                .specular_weight(wo.z.clamp(0.0, 1.0))
                .clamp(MIN_LOBE_PROBABILITY, 1.0 - MIN_LOBE_PROBABILITY),
            _ => 0.0,
        }
    }

    /// Draws `wi` for `wo`; `None` when the sample is lost: `wo.z ≤ 0`, a footprint
    /// position on a ⊥ texel, a half vector outside the disk (`|s| ≥ 1`) or facing away
    /// from `wo`, `wi` below the horizon, or a glint conductor whose evaluator answers
    /// `D = 0` where the sampler landed (its truncation, `κ = 5`). A lost sample contributes
    /// 0; the returned directions' density integrates to 1 − the lost probability.
    ///
    /// `lookup` is used by the glint conductor only. `queries` counts P-NDF evaluations:
    /// one per returned glint sample (for its `pdf`; the weight of a base-free glint
    /// conductor, `F(wi·h) G |wo·h| / (wo.z cosθh)`, does not depend on `D`, so it is
    /// unbiased for the exact P-NDF whatever the method). Allocation-free, bounded work.
    ///
    /// `rng` is any [`UniformSource`]: a [`Pcg32`], or [`HostUniforms`] from a host's own
    /// sampler (the C API's `glints_material_sample_brdf`).
    pub fn sample(
        &self,
        wo: DVec3,
        lookup: Option<&NdfLookup>,
        rng: &mut impl UniformSource,
        queries: &mut u64,
    ) -> Option<BsdfSample> {
        if wo.z.is_nan() || wo.z <= 0.0 {
            return None;
        }
        let p_spec = self.specular_probability(wo, lookup);
        let (wi, lobe) = if rng.next_uniform() < p_spec {
            let m = match (self, lookup) {
                (Material::Glint(g), Some(lookup)) => g.draw_half_vector(wo, lookup, rng)?,
                (Material::Smooth(s), _) => {
                    let u1 = rng.next_uniform();
                    s.microfacet.sample_visible(wo, u1, rng.next_uniform())
                }
                (Material::Plastic(p), _) => {
                    let u1 = rng.next_uniform();
                    p.microfacet.sample_visible(wo, u1, rng.next_uniform())
                }
                _ => return None,
            };
            (reflect(wo, m)?, Lobe::Specular)
        } else {
            (draw_cosine(rng), Lobe::Diffuse)
        };
        let (f, pdf) = self.eval_and_pdf_with(wo, wi, lookup, p_spec, queries);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some(BsdfSample {
            wi,
            weight: f * (wi.z / pdf),
            pdf,
            lobe,
        })
    }

    /// The solid-angle density with which [`Material::sample`] returns `wi` (0 if never,
    /// e.g. `wi.z ≤ 0`). For a glint conductor it uses `D` from the material's evaluator
    /// (one P-NDF query, counted in `queries`): the true sampling density for `exact` (to
    /// its truncation), the method's approximation of it for the approximate methods.
    pub fn pdf(&self, wo: DVec3, wi: DVec3, lookup: Option<&NdfLookup>, queries: &mut u64) -> f64 {
        let p_spec = self.specular_probability(wo, lookup);
        self.eval_and_pdf_with(wo, wi, lookup, p_spec, queries).1
    }

    /// The directional albedo `∫ f(wo, wi) cosθi dωi` (RGB). Lambert and the conductors'
    /// base: closed form (the base albedo); the plastic's base:
    /// [`crate::bsdf::Plastic::diffuse_albedo`]. Specular lobes: the mean of the sampler's
    /// specular weight (which needs no `D`, so no P-NDF query) over the first
    /// [`ALBEDO_POINTS`] points of a Halton sequence — bases 2, 3 for the visible normal of
    /// a smooth conductor; 2, 3 for the footprint position and 5, 7 for the roughness offset
    /// of a glint conductor (mapped to normals by Box–Muller). Deterministic; it measures
    /// within 2e-3 of Monte Carlo and of brute-force quadrature in `tests/bsdf_sampling.rs`.
    /// 0 for `wo.z ≤ 0`.
    pub fn albedo(&self, wo: DVec3, lookup: Option<&NdfLookup>) -> DVec3 {
        if wo.z.is_nan() || wo.z <= 0.0 {
            return DVec3::ZERO;
        }
        match (self, lookup) {
            (Material::Diffuse(albedo), _) => *albedo,
            (Material::Glint(g), None) => g.base,
            (Material::Glint(g), Some(lookup)) => {
                let mut sum = DVec3::ZERO;
                for i in 0..ALBEDO_POINTS {
                    let (z1, z2) = box_muller(radical_inverse(2, i), radical_inverse(3, i));
                    let (z3, z4) = box_muller(radical_inverse(5, i), radical_inverse(7, i));
                    if let Some(h) = g.sample_half_vector(wo, lookup, [z1, z2, z3, z4]) {
                        if let Some(wi) = reflect(wo, h) {
                            sum += g.specular_weight(wo, wi, h).unwrap_or(DVec3::ZERO);
                        }
                    }
                }
                g.base + sum / ALBEDO_POINTS as f64
            }
            (Material::Smooth(s), _) => {
                let mf = s.microfacet;
                let g1 = 1.0 / (1.0 + mf.lambda(wo));
                let mut sum = DVec3::ZERO;
                for i in 0..ALBEDO_POINTS {
                    let m = mf.sample_visible(wo, radical_inverse(2, i), radical_inverse(3, i));
                    if let Some(wi) = reflect(wo, m) {
                        // G2/G1 ∈ [0, 1]; at views whose Λ overflows, G1 = 0 and 0/0.
                        let w = mf.g(wi, wo, m) / g1;
                        if w.is_finite() {
                            sum += s.ior.fresnel(wi.dot(m)) * w.min(1.0);
                        }
                    }
                }
                s.base + sum / ALBEDO_POINTS as f64
            }
            (Material::Plastic(p), _) => {
                let mf = p.microfacet;
                let mut sum = 0.0;
                for i in 0..ALBEDO_POINTS {
                    let m = mf.sample_visible(wo, radical_inverse(2, i), radical_inverse(3, i));
                    if let Some(wi) = reflect(wo, m) {
                        // f·cosθi/pdf of the separable Smith term: F G1(wi).
                        sum += fresnel_dielectric(wi.dot(m), p.eta) * mf.g1(wi, m);
                    }
                }
                p.diffuse_albedo(wo.z) + DVec3::splat(sum / ALBEDO_POINTS as f64)
            }
        }
    }

    /// `f(wo, wi)` and [`Material::pdf`] of `wi` together, with one P-NDF query for a
    /// glint conductor (what next-event estimation with MIS needs); `(0, 0)` below the
    /// horizon.
    pub fn eval_and_pdf(
        &self,
        wo: DVec3,
        wi: DVec3,
        lookup: Option<&NdfLookup>,
        queries: &mut u64,
    ) -> (DVec3, f64) {
        let p_spec = self.specular_probability(wo, lookup);
        self.eval_and_pdf_with(wo, wi, lookup, p_spec, queries)
    }

    /// `f(wo, wi)` and the mixture density of `wi` with specular probability `p_spec`, from
    /// one `D` lookup; `(0, 0)` unless both directions are above the surface.
    fn eval_and_pdf_with(
        &self,
        wo: DVec3,
        wi: DVec3,
        lookup: Option<&NdfLookup>,
        p_spec: f64,
        queries: &mut u64,
    ) -> (DVec3, f64) {
        if !(wo.z > 0.0 && wi.z > 0.0) {
            return (DVec3::ZERO, 0.0);
        }
        let (f, pdf_spec) = match (self, lookup) {
            (Material::Glint(g), Some(lookup)) => {
                let light = LightSpread::default();
                let Some((f, pdf)) = g.specular_eval_and_pdf(wo, wi, lookup, light, queries) else {
                    return (DVec3::ZERO, 0.0);
                };
                (f + g.base / PI, pdf)
            }
            (Material::Smooth(s), _) => (
                s.eval(wo, wi, LightSpread::default()),
                visible_normal_pdf(&s.microfacet, wo, wi),
            ),
            (Material::Plastic(p), _) => (
                p.eval(wo, wi, LightSpread::default()),
                visible_normal_pdf(&p.microfacet, wo, wi),
            ),
            (Material::Glint(g), None) => (g.base / PI, 0.0),
            (Material::Diffuse(albedo), _) => (*albedo / PI, 0.0),
        };
        (f, p_spec * pdf_spec + (1.0 - p_spec) * wi.z / PI)
    }
}

impl GlintConductor {
    /// The probability that a sample is drawn from the specular lobe through a P-NDF
    /// lookup: 1 without a base, else `F̄ / (F̄ + b̄)` clamped into `[0.05, 0.95]` (see
    /// [`Material::specular_probability`]).
    pub fn specular_probability(&self, wo: DVec3) -> f64 {
        conductor_lobe_probability(self.ior, self.base, wo)
    }

    /// Draws `wi` for `wo` through `lookup` without evaluating `D`: the lobe with
    /// [`Self::specular_probability`] `p` (`u[0]`), then the specular lobe's half vector
    /// exactly as [`Material::sample`] draws it, or the base's cosine-weighted direction,
    /// from the same uniforms in the same order. The weight is that lobe's alone:
    /// `F(wi·h) G |wo·h| / (wo.z cosθh) / p` for the specular lobe (`D` cancels), and
    /// `base / (1 − p)` for the base. Unbiased for the exact P-NDF whatever the method, with
    /// no P-NDF query; `None` where [`Material::sample`] loses the sample for the sampler's
    /// own reasons (`wo.z ≤ 0`, a ⊥ position, `|s| ≥ 1`, `wo·h ≤ 0`, `wi` below the
    /// horizon). The lobe's density, for multiple importance sampling, is
    /// `p · pdf_spec(wi)` ([`Self::specular_eval_and_pdf`], one query) or
    /// `(1 − p) cosθi / π`.
    ///
    /// With `film` (and a P-NDF lookup) the footprint position is where the film offset
    /// lands ([`FilmProjection`]) and the specular lobe reflects the view direction of that
    /// offset, as a brute-force sub-pixel ray does; the sample is lost when the offset
    /// misses the plane. Its `wi` then differs from [`Material::sample`]'s.
    pub fn sample_lobe(
        &self,
        wo: DVec3,
        lookup: &NdfLookup,
        film: Option<&FilmProjection>,
        rng: &mut impl UniformSource,
    ) -> Option<LobeSample> {
        if wo.z.is_nan() || wo.z <= 0.0 {
            return None;
        }
        let p = self.specular_probability(wo);
        if rng.next_uniform() < p {
            let (h, wo) = match (lookup, film) {
                (NdfLookup::Pndf(footprint) | NdfLookup::PixelPndf(footprint, _), Some(film)) => {
                    self.draw_through_film(footprint, film, rng)?
                }
                _ => (self.draw_half_vector(wo, lookup, rng)?, wo),
            };
            let wi = reflect(wo, h)?;
            Some(LobeSample {
                wi,
                weight: self.specular_weight(wo, wi, h)? / p,
                lobe: Lobe::Specular,
            })
        } else {
            Some(LobeSample {
                wi: draw_cosine(rng),
                weight: self.base / (1.0 - p),
                lobe: Lobe::Diffuse,
            })
        }
    }

    /// The specular lobe alone at `wi`: `f_spec = F G D / (4 cosθi cosθo)` (no base) and the
    /// specular sampler's density `pdf_spec = D cosθh / (4 |wo·h|)` (per steradian, not
    /// multiplied by the lobe's probability), from one `D` lookup counted in `queries`.
    /// `None` unless both directions are above the surface.
    ///
    /// `light` is the light sample's (its spread widens the roughness, its distance turns a
    /// pixel's half vector); `LightSpread::default()` for a direction with no light point,
    /// as the BSDF sampler's own density takes it.
    pub fn specular_eval_and_pdf(
        &self,
        wo: DVec3,
        wi: DVec3,
        lookup: &NdfLookup,
        light: LightSpread,
        queries: &mut u64,
    ) -> Option<(DVec3, f64)> {
        if !(wo.z > 0.0 && wi.z > 0.0) {
            return None;
        }
        let h = half_vector(wo, wi)?;
        let d = self.ndf(wo, wi, h, lookup, light, queries);
        Some((
            self.specular_with_d(wo, wi, h, d),
            d * h.z / jacobian_denominator(wo, h),
        ))
    }

    /// `f_spec·cosθi / pdf_spec` of the specular sampler for `wi` mirrored about `h`:
    /// `F(wi·h) G |wo·h| / (wo.z cosθh)`, with `eval`'s clamped denominator so that it stays
    /// finite where `wo.z·wi.z` underflows (or flushes) to 0; `None` if it is not finite.
    fn specular_weight(&self, wo: DVec3, wi: DVec3, h: DVec3) -> Option<DVec3> {
        let shadow = self.shadowing.map_or(1.0, |m| m.g(wi, wo, h));
        let w = shadow * wo.dot(h) * (4.0 * wi.z / brdf_denominator(wi, wo)) / h.z;
        w.is_finite().then(|| self.ior.fresnel(wi.dot(h)) * w)
    }

    /// The half vector and the view direction (local, unit) of a film offset drawn from the
    /// next four uniforms of `rng` as [`Self::draw_half_vector`] draws them, the position
    /// being where the offset lands on the plane ([`FilmProjection`]); `None` when it misses
    /// the plane or is seen from below.
    fn draw_through_film(
        &self,
        footprint: &Footprint,
        film: &FilmProjection,
        rng: &mut impl UniformSource,
    ) -> Option<(DVec3, DVec3)> {
        let (z1, z2) = normal_pair(rng);
        let (z3, z4) = normal_pair(rng);
        let z = DVec2::new(z1, z2);
        let depth = 1.0 + film.perspective.dot(z);
        if depth.is_nan() || depth <= 0.0 {
            return None;
        }
        let x = footprint.center() + film.texels * z / depth;
        let wo = -(film.view[0] + film.view[1] * z1 + film.view[2] * z2).normalize_or_zero();
        if wo.z.is_nan() || wo.z <= 0.0 {
            return None;
        }
        Some((self.roughened(self.interpolant.normal_at(x)?, z3, z4)?, wo))
    }

    /// The half vector the sampler draws for `lookup` from the next four uniforms of `rng`
    /// (two Box–Muller pairs: footprint position, roughness offset); see
    /// [`Self::sample_half_vector`].
    fn draw_half_vector(
        &self,
        wo: DVec3,
        lookup: &NdfLookup,
        rng: &mut impl UniformSource,
    ) -> Option<DVec3> {
        let (z1, z2) = normal_pair(rng);
        let (z3, z4) = normal_pair(rng);
        self.sample_half_vector(wo, lookup, [z1, z2, z3, z4])
    }

    /// The half vector the sampler draws for `lookup` from four standard normal variates:
    /// `z[0..2]` place the footprint position `x = c + L z` (`Σ = L Lᵀ`, Cholesky), whose
    /// interpolated normal `n(x)` is offset by `σr·z[2..4]`; `None` for a ⊥ position (or
    /// a ⊥ point normal) and for `|s| ≥ 1`. Positions anywhere on the plane are valid:
    /// [`crate::ndf::MeshView::normal_at`] applies the map's wrap or clamp addressing.
    ///
    /// Where the half vector turns across the footprint the drawn target is
    /// `n(x) − H (x − c)` (the P-NDF's density): with the footprint's own gradient `H`, or
    /// for a pixel's lookup the gradient of the drawn direction itself (light point unknown:
    /// it turns with the view), found by two fixed-point steps from `H = 0` — its density is
    /// then the P-NDF's to first order in how `H` changes with the direction.
    fn sample_half_vector(&self, wo: DVec3, lookup: &NdfLookup, z: [f64; 4]) -> Option<DVec3> {
        let (footprint, motion) = match lookup {
            NdfLookup::Pndf(fp) => (fp, None),
            NdfLookup::PixelPndf(fp, motion) => (fp, Some(motion)),
            NdfLookup::PointNormal(n) => return self.roughened((*n)?, z[2], z[3]),
        };
        let x = footprint_point(footprint, z[0], z[1]);
        let normal = self.interpolant.normal_at(x)?;
        let d = x - footprint.center();
        let Some(motion) = motion else {
            let h = footprint.half_vector_gradient();
            let target = if h == DMat2::ZERO {
                normal
            } else {
                normal - h * d
            };
            return self.roughened(target, z[2], z[3]);
        };
        let mut half = self.roughened(normal, z[2], z[3])?;
        for _ in 0..2 {
            let wi = reflect(wo, half)?;
            let h = motion.half_vector_gradient(wo, wi, f64::INFINITY);
            half = self.roughened(normal - h * d, z[2], z[3])?;
        }
        Some(half)
    }

    /// The half vector of map normal `normal` (disk units) offset by `σr·(z3, z4)`; `None`
    /// for `|s| ≥ 1`.
    fn roughened(&self, normal: DVec2, z3: f64, z4: f64) -> Option<DVec3> {
        let s = normal + DVec2::new(z3, z4) * self.lookup_sigma(LightSpread::default());
        let r2 = s.length_squared();
        (r2 < 1.0).then(|| DVec3::new(s.x, s.y, (1.0 - r2).sqrt()))
    }
}

/// A conductor's specular lobe probability: 1 without a base, else `F̄ / (F̄ + b̄)` clamped
/// into `[MIN_LOBE_PROBABILITY, 1 − MIN_LOBE_PROBABILITY]` (`F̄` the RGB mean of the
/// Fresnel reflectance at `cosθo`, `b̄` that of the base albedo).
fn conductor_lobe_probability(ior: ComplexIor, base: DVec3, wo: DVec3) -> f64 {
    let b = base.element_sum() / 3.0;
    if b <= 0.0 {
        return 1.0;
    }
    let f = ior.fresnel(wo.z.clamp(0.0, 1.0)).element_sum() / 3.0;
    (f / (f + b)).clamp(MIN_LOBE_PROBABILITY, 1.0 - MIN_LOBE_PROBABILITY)
}

/// A cosine-weighted direction from the next two uniforms of `rng`.
fn draw_cosine(rng: &mut impl UniformSource) -> DVec3 {
    let u1 = rng.next_uniform();
    cosine_hemisphere(u1, rng.next_uniform())
}

/// The density per solid angle of `wi` reflected about a visible normal of `mf` seen from
/// `wo`: `G1(wo) D(h) / (4 wo.z)`.
fn visible_normal_pdf(mf: &Microfacet, wo: DVec3, wi: DVec3) -> f64 {
    half_vector(wo, wi).map_or(0.0, |h| mf.pdf_visible(wo, h) / jacobian_denominator(wo, h))
}

/// The reflection Jacobian's `4 (wo·h)` (`dωh/dωi = 1/(4 wo·h)`), at least `4e-12`: for
/// directions grazing the horizon from opposite sides, `wo + wi` nearly cancels and `wo·h`
/// rounds to 0 or below, where `D cos θh / (4 wo·h)` was NaN or infinite (found by
/// fuzz/capi_sequence). Like [`brdf_denominator`], the clamp changes nothing unless
/// `|wo + wi| < 2e-12`.
#[inline]
fn jacobian_denominator(wo: DVec3, h: DVec3) -> f64 {
    (4.0 * wo.dot(h)).max(4e-12)
}

/// The mirror of `wo` about the unit normal `m`, `None` unless `wo·m > 0` and the result is
/// above the surface.
fn reflect(wo: DVec3, m: DVec3) -> Option<DVec3> {
    let c = wo.dot(m);
    let wi = m * (2.0 * c) - wo;
    (c > 0.0 && wi.z > 0.0).then_some(wi)
}

/// The footprint position `c + L (z1, z2)` with `L` the Cholesky factor of `Σ` (texels).
fn footprint_point(footprint: &Footprint, z1: f64, z2: f64) -> DVec2 {
    let cov = footprint.cov();
    let l11 = cov.x_axis.x.sqrt();
    let l21 = cov.x_axis.y / l11;
    let l22 = (cov.y_axis.y - l21 * l21).max(0.0).sqrt();
    footprint.center() + DVec2::new(l11 * z1, l21 * z1 + l22 * z2)
}

/// A cosine-weighted direction on the upper hemisphere from two uniforms in `[0, 1)`
/// (`pdf = cosθ/π`, `z > 0`).
fn cosine_hemisphere(u1: f64, u2: f64) -> DVec3 {
    let r = u1.sqrt();
    let (sin, cos) = (TAU * u2).sin_cos();
    DVec3::new(r * cos, r * sin, (1.0 - u1).sqrt())
}

/// Two standard normal variates from two numbers in `[0, 1)` (Box–Muller).
fn box_muller(u1: f64, u2: f64) -> (f64, f64) {
    let r = (-2.0 * (1.0 - u1).ln()).sqrt();
    let (sin, cos) = (TAU * u2).sin_cos();
    (r * cos, r * sin)
}

/// The radical inverse of `i` in `base`: the `i`-th Halton coordinate, in `[0, 1)`.
fn radical_inverse(base: usize, mut i: usize) -> f64 {
    let inv = 1.0 / base as f64;
    let (mut x, mut scale) = (0.0, inv);
    while i > 0 {
        x += (i % base) as f64 * scale;
        i /= base;
        scale *= inv;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halton_points_are_the_radical_inverses() {
        assert_eq!(radical_inverse(2, 0), 0.0);
        assert_eq!(radical_inverse(2, 1), 0.5);
        assert_eq!(radical_inverse(2, 6), 0.375); // 110₂ → 0.011₂
        assert!((radical_inverse(3, 5) - (2.0 / 3.0 + 1.0 / 9.0)).abs() < 1e-15);
        // 12₃
    }

    #[test]
    fn reflect_mirrors_and_refuses_back_facing_normals() {
        let wo = DVec3::new(0.6, 0.0, 0.8);
        assert!((reflect(wo, DVec3::Z).unwrap() - DVec3::new(-0.6, 0.0, 0.8)).length() < 1e-15);
        assert!(reflect(wo, DVec3::new(-0.8, 0.0, 0.6)).is_none()); // wo·m = 0
                                                                    // Grazing wo, a normal tilted slightly away: wo·m > 0 but wi below the horizon.
        let (sin, cos) = 80f64.to_radians().sin_cos();
        let m = DVec3::new(-0.1, 0.0, 0.99f64.sqrt());
        assert!(reflect(DVec3::new(sin, 0.0, cos), m).is_none());
        assert!(reflect(DVec3::new(sin, 0.0, cos), DVec3::Z).is_some());
    }
}
