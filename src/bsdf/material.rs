//! The materials the renderer shades with: the glint conductor (a P-NDF around a
//! microfacet BRDF), a smooth analytic microfacet conductor (the baseline), a coated
//! diffuse base ([`Plastic`]), and Lambert.
//!
//! Directions are unit vectors in the local shading frame: `z` is the shading normal, `x`
//! the map's `+s` direction (along ∂p/∂u), `y` its `+t` direction (along ∂p/∂v). `wo`
//! points to the viewer, `wi` to the light. BRDF values are per steradian, RGB.

use super::fresnel::ComplexIor;
use super::microfacet::{brdf_denominator, half_vector, Distribution, LightSpread, Microfacet};
use super::plastic::Plastic;
use super::turning::PixelMotion;
use crate::ndf::method::{self, Method, MethodOptions};
use crate::ndf::{Footprint, MeshView, NormalMap, PndfEvaluator, PndfQuery};
use glam::{DMat2, DVec2, DVec3};
use std::f64::consts::PI;
use std::sync::Arc;

/// A conductor whose NDF is the P-NDF of a normal map seen through the pixel footprint:
/// `f = F(i·h) G(i, o) D(h) / (4 (n·i)(n·o))` plus an optional Lambert base.
///
/// Build it with [`GlintConductor::new`] (which builds the evaluator through the method
/// registry [`crate::ndf::method`]), then set `uv_transform`, `base` or `shadowing` as needed;
/// [`GlintConductor::set_method`] swaps the method.
#[derive(Clone)]
pub struct GlintConductor {
    pub ior: ComplexIor,
    /// The P-NDF method `evaluator` was built with.
    pub method: Method,
    /// The options `evaluator` and `interpolant` were built with.
    pub options: MethodOptions,
    /// The P-NDF evaluator over `map`.
    pub evaluator: Arc<dyn PndfEvaluator>,
    /// The continuous normal field `n(x)` over `map` (subdivision `options.config.subdiv`),
    /// for the brute-force reference render.
    pub interpolant: Arc<MeshView<Arc<NormalMap>>>,
    /// The normal map (also used for the shadowing statistics).
    pub map: Arc<NormalMap>,
    /// Where a UV point falls on the map: texel position = `(W, H) ⊙ T(u, 1 − v)`
    /// ([`UvTransform`]; a tiling `(tu, tv)` is the scale `diag(tu, tv)`).
    pub uv_transform: UvTransform,
    /// Which way the map's `+t` runs on the surface.
    pub bitangent: Bitangent,
    /// Intrinsic roughness `σr`, disk units.
    pub sigma_r: f64,
    /// Smith shadowing from the map's global slope statistics, or `None` for `G = 1`.
    pub shadowing: Option<Microfacet>,
    /// Lambert albedo added to the specular lobe (RGB, 0 for a bare metal).
    pub base: DVec3,
    /// Whether a camera pixel's half vector turns across its footprint (the default), or is
    /// held constant over it as in Yan et al. 2014 (`half_vector = "constant"`).
    pub half_vector_turns: bool,
}

/// Which way a glint material's map `+t` (the normals' `y`) runs on the surface; `+s` runs
/// along ∂p/∂u.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Bitangent {
    /// Towards ∂p/∂v: `y = ±n × x` on the side of ∂p/∂v (OpenGL-convention maps, the TOML
    /// format).
    #[default]
    AlongV,
    /// `y = n × x` wherever ∂p/∂v points (Mitsuba's shading frame, so a mirrored UV layout
    /// reads the map as Mitsuba does).
    NormalCrossTangent,
}

/// An affine map of texture coordinates, `T(p) = A p + b`, applied to `p = (u, 1 − v)` (the
/// coordinates measured from the image's top-left corner, as Mitsuba's textures measure
/// them) before the texel mapping: the map's texel position is `(W, H) ⊙ T(p)`. A tiling
/// `(tu, tv)` is `A = diag(tu, tv)`, `b = 0`; Mitsuba's `to_uv` is `A` and `b` as given.
/// The pixel footprint is mapped by `A` too: a rotation rotates it, a flip mirrors it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// The linear part `A` (map repeats per unit of `p`).
    pub linear: DMat2,
    /// The offset `b`, in map repeats.
    pub offset: DVec2,
}

impl UvTransform {
    /// No change: texel position `(u·W, (1 − v)·H)`.
    pub const IDENTITY: UvTransform = UvTransform {
        linear: DMat2::IDENTITY,
        offset: DVec2::ZERO,
    };

    /// `tiling.x` repeats of the map along `u` and `tiling.y` along `v`.
    pub fn tiling(tiling: DVec2) -> UvTransform {
        UvTransform {
            linear: DMat2::from_diagonal(tiling),
            offset: DVec2::ZERO,
        }
    }

    /// `T(p) = A p + b`.
    pub fn apply(&self, p: DVec2) -> DVec2 {
        self.linear * p + self.offset
    }

    /// `next ∘ self`: this transform, then `next`.
    pub fn then(&self, next: &UvTransform) -> UvTransform {
        UvTransform {
            linear: next.linear * self.linear,
            offset: next.apply(self.offset),
        }
    }
}

/// A conductor with an analytic microfacet NDF (the smooth baseline the glints are compared
/// with), plus an optional Lambert base.
#[derive(Clone, Debug)]
pub struct SmoothConductor {
    pub ior: ComplexIor,
    pub microfacet: Microfacet,
    pub base: DVec3,
}

/// The materials of a scene.
#[derive(Clone)]
pub enum Material {
    Glint(GlintConductor),
    Smooth(SmoothConductor),
    /// A Lambert base under a dielectric coating (Mitsuba's `plastic`, `roughplastic`).
    Plastic(Plastic),
    /// Lambert, albedo RGB.
    Diffuse(DVec3),
}

/// The narrowest lookup roughness a material shades with: a lobe narrower than this is finer
/// than a double resolves a direction (a sample's half vector, renormalised from its
/// direction, would fall outside it), so it shades as `σr = 0`, the normal field's own
/// density, which differs from it by `O(σ²)`.
pub const RESOLVED_ROUGHNESS: f64 = 1e-10;

/// How the glint material's `D(h)` is found at one shading point.
#[derive(Clone, Copy, Debug)]
pub enum NdfLookup {
    /// The P-NDF over this pixel footprint (texel space), with the half-vector gradient the
    /// footprint carries.
    Pndf(Footprint),
    /// The P-NDF over a camera pixel's footprint whose half vector turns across it as the
    /// pixel's rays move ([`PixelMotion`]): each lookup takes the gradient of its own
    /// directions and light distance.
    PixelPndf(Footprint, PixelMotion),
    /// The brute-force reference: the roughness Gaussian around the single interpolated map
    /// normal `s` the ray hit (`None` for ⊥, which reflects nothing).
    PointNormal(Option<DVec2>),
}

impl NdfLookup {
    /// The footprint a P-NDF lookup is evaluated with for the unit directions `wo`, `wi` and a
    /// light at `light_distance` (its own for [`NdfLookup::Pndf`], with the half vector's
    /// gradient for [`NdfLookup::PixelPndf`]); `None` for a point normal.
    pub fn footprint_for(&self, wo: DVec3, wi: DVec3, light_distance: f64) -> Option<Footprint> {
        match self {
            NdfLookup::Pndf(fp) => Some(*fp),
            NdfLookup::PixelPndf(fp, motion) => {
                let h = motion.half_vector_gradient(wo, wi, light_distance);
                Some(fp.with_half_vector_gradient(h).unwrap_or(*fp))
            }
            NdfLookup::PointNormal(_) => None,
        }
    }

    /// The footprint of a P-NDF lookup as it is at the pixel's centre (no gradient applied);
    /// `None` for a point normal.
    pub fn footprint(&self) -> Option<&Footprint> {
        match self {
            NdfLookup::Pndf(fp) | NdfLookup::PixelPndf(fp, _) => Some(fp),
            NdfLookup::PointNormal(_) => None,
        }
    }
}

/// The angular widths (radians of reflected direction) of a glint material's lobe, which
/// decide how its P-NDF lobe meets each light (see `integrators::estimator`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReflectedLobe {
    /// `2σr`: the width of one glint, the reflection of a single map normal blurred by the
    /// intrinsic roughness (the reflected direction turns twice as fast as the normal).
    pub glint: f64,
    /// `2α`, `α` the map's [`equivalent_alpha`]: the width of the whole lobe, all the map's
    /// normals together.
    pub lobe: f64,
}

/// The 2-D isotropic Gaussian `G_r(d) = exp(−|d|²/(2σ²)) / (2πσ²)` (docs/design.md §2.5).
pub fn roughness_gaussian(d: DVec2, sigma: f64) -> f64 {
    let s2 = sigma * sigma;
    (-d.length_squared() / (2.0 * s2)).exp() / (2.0 * PI * s2)
}

/// A Beckmann roughness with the map's RMS slope, widened by the intrinsic roughness:
/// `α² = mean_valid(tan²θ) + 2σr²` (each of the two slope axes gets variance σr² from
/// `G_r`). 0-texel maps and all-⊥ maps give `α = √2 σr`.
pub fn equivalent_alpha(map: &NormalMap, sigma_r: f64) -> f64 {
    (map.mean_squared_slope() + 2.0 * sigma_r * sigma_r)
        .sqrt()
        .max(1e-4)
}

impl GlintConductor {
    /// The method glint materials use when none is given.
    pub const DEFAULT_METHOD: Method = Method::Auto;

    /// A glint conductor over `map` with intrinsic roughness `sigma_r` (disk units), its
    /// evaluator built by `method` with `options`; no UV transform, `+t` along ∂p/∂v, Smith
    /// shadowing from the map
    /// ([`GlintConductor::map_shadowing`]), no Lambert base. Errors name what was wrong
    /// (an unsupported subdivision, a bad `sigma_r`).
    pub fn new(
        ior: ComplexIor,
        map: Arc<NormalMap>,
        sigma_r: f64,
        method: Method,
        options: &MethodOptions,
    ) -> Result<Self, String> {
        if !(0.0..1.0).contains(&sigma_r) {
            return Err(format!("sigma_r must be in [0, 1), got {sigma_r:?}"));
        }
        let interpolant =
            Arc::new(MeshView::new(map.clone(), options.config.subdiv).map_err(|e| e.to_string())?);
        Ok(GlintConductor {
            ior,
            method,
            options: *options,
            evaluator: method::build(method, map.clone(), options)?,
            interpolant,
            shadowing: Some(Self::map_shadowing(&map, sigma_r)),
            map,
            uv_transform: UvTransform::IDENTITY,
            bitangent: Bitangent::AlongV,
            half_vector_turns: true,
            sigma_r,
            base: DVec3::ZERO,
        })
    }

    /// Rebuilds the evaluator with `method` (same options); a no-op if it already is.
    pub fn set_method(&mut self, method: Method) -> Result<(), String> {
        if method != self.method {
            self.evaluator = method::build(method, self.map.clone(), &self.options)?;
            self.method = method;
        }
        Ok(())
    }

    /// Sets `auto`'s error tolerance (relative to the footprint's peak `D`), rebuilding the
    /// evaluator when the method is `auto`.
    pub fn set_tolerance(&mut self, tolerance: f64) -> Result<(), String> {
        self.options.tolerance = tolerance;
        if self.method == Method::Auto {
            self.evaluator = method::build(self.method, self.map.clone(), &self.options)?;
        }
        Ok(())
    }

    /// Sets `lod`'s threshold `θ`, rebuilding the evaluator when the method is `lod`.
    pub fn set_lod_threshold(&mut self, threshold: f64) -> Result<(), String> {
        self.options.lod_threshold = threshold;
        if self.method == Method::Lod {
            self.evaluator = method::build(self.method, self.map.clone(), &self.options)?;
        }
        Ok(())
    }

    /// Beckmann shadowing at [`equivalent_alpha`] of `map` and `sigma_r`.
    pub fn map_shadowing(map: &NormalMap, sigma_r: f64) -> Microfacet {
        Microfacet {
            distribution: Distribution::Beckmann,
            alpha: equivalent_alpha(map, sigma_r),
        }
    }

    /// The widths of the reflected lobe: `2σr` for one glint, `2α` for the whole map
    /// (visits every texel once).
    pub fn reflected_lobe(&self) -> ReflectedLobe {
        ReflectedLobe {
            glint: 2.0 * self.sigma_r,
            lobe: 2.0 * equivalent_alpha(&self.map, self.sigma_r),
        }
    }

    /// The map's size in texels, `(W, H)`.
    fn texel_size(&self) -> DVec2 {
        DVec2::new(self.map.width() as f64, self.map.height() as f64)
    }

    /// The texel-space position of a UV point (rows counted from the image top):
    /// `(W, H) ⊙ T(u, 1 − v)`.
    pub fn texel_position(&self, uv: DVec2) -> DVec2 {
        self.texel_size() * self.uv_transform.apply(DVec2::new(uv.x, 1.0 - uv.y))
    }

    /// The Jacobian of [`Self::texel_position`]: texels per unit of `(u, v)`,
    /// `diag(W, H) · A · diag(1, −1)`. A footprint of covariance `C` in UV units has
    /// covariance `J C Jᵀ` in texels.
    pub fn uv_to_texel(&self) -> DMat2 {
        DMat2::from_diagonal(self.texel_size())
            * self.uv_transform.linear
            * DMat2::from_diagonal(DVec2::new(1.0, -1.0))
    }

    /// The smooth baseline with the same metal and base: Beckmann at the map's equivalent
    /// roughness.
    pub fn smooth_equivalent(&self) -> SmoothConductor {
        SmoothConductor {
            ior: self.ior,
            microfacet: Self::map_shadowing(&self.map, self.sigma_r),
            base: self.base,
        }
    }

    /// `f(wo, wi)`; `queries` counts P-NDF evaluations.
    pub fn eval(
        &self,
        wo: DVec3,
        wi: DVec3,
        lookup: &NdfLookup,
        light: LightSpread,
        queries: &mut u64,
    ) -> DVec3 {
        let Some(h) = half_vector(wo, wi) else {
            return DVec3::ZERO;
        };
        let d = self.ndf(wo, wi, h, lookup, light, queries);
        self.brdf_with_d(wo, wi, h, d)
    }

    /// `D(h)` (solid-angle convention, per unit disk area) for the directions `wo`, `wi` and
    /// their half vector `h` through `lookup`, the roughness widened by `light`'s spread and,
    /// for a pixel's lookup, the half vector turning with `light`'s distance; `queries` counts
    /// P-NDF evaluations.
    pub(super) fn ndf(
        &self,
        wo: DVec3,
        wi: DVec3,
        h: DVec3,
        lookup: &NdfLookup,
        light: LightSpread,
        queries: &mut u64,
    ) -> f64 {
        let s = DVec2::new(h.x, h.y);
        let sigma = self.lookup_sigma(light);
        match lookup.footprint_for(wo, wi, light.distance) {
            Some(footprint) => {
                *queries += 1;
                self.evaluator.eval(&PndfQuery {
                    footprint,
                    sigma_r: sigma,
                    s,
                })
            }
            None => match lookup {
                NdfLookup::PointNormal(Some(n)) => roughness_gaussian(s - *n, sigma),
                _ => 0.0,
            },
        }
    }

    /// `out[k] = f(wo, wis[k])` for several lights at one shading point (`spreads[k]` the
    /// lights' spreads), each equal to [`GlintConductor::eval`] bit for bit; `queries`
    /// counts P-NDF evaluations. With a P-NDF lookup the lights whose effective roughness
    /// `√(σr² + σlight²)` is equal are evaluated together through
    /// [`PndfEvaluator::eval_many`] (one traversal of the footprint for their half vectors).
    /// Lights with `wi.z ≤ 0` (or `wo.z ≤ 0`) get 0, like [`Material::eval`].
    pub fn eval_lights(
        &self,
        wo: DVec3,
        wis: &[DVec3],
        spreads: &[LightSpread],
        lookup: &NdfLookup,
        queries: &mut u64,
        out: &mut [DVec3],
    ) {
        // A pixel's lookup turns differently for every light: one query each.
        let NdfLookup::Pndf(footprint) = lookup else {
            for ((wi, spread), o) in wis.iter().zip(spreads).zip(out.iter_mut()) {
                *o = if wo.z <= 0.0 || wi.z <= 0.0 {
                    DVec3::ZERO
                } else {
                    self.eval(wo, *wi, lookup, *spread, queries)
                };
            }
            return;
        };
        const CHUNK: usize = 8;
        let n = wis.len().min(spreads.len()).min(out.len());
        for start in (0..n).step_by(CHUNK) {
            let len = (n - start).min(CHUNK);
            let mut hs = [None; CHUNK];
            let mut sigma = [0.0; CHUNK];
            let mut d = [0.0; CHUNK];
            for k in 0..len {
                let wi = wis[start + k];
                if wo.z > 0.0 && wi.z > 0.0 {
                    hs[k] = half_vector(wo, wi);
                }
                sigma[k] = self.lookup_sigma(spreads[start + k]);
            }
            // Group the lights by effective roughness; one eval_many per group.
            let mut done = [false; CHUNK];
            for k in 0..len {
                if done[k] || hs[k].is_none() {
                    continue;
                }
                let (mut points, mut idx, mut m) = ([DVec2::ZERO; CHUNK], [0; CHUNK], 0);
                for j in k..len {
                    if let (false, Some(h)) = (done[j], hs[j]) {
                        if sigma[j] == sigma[k] {
                            points[m] = DVec2::new(h.x, h.y);
                            idx[m] = j;
                            m += 1;
                            done[j] = true;
                        }
                    }
                }
                let mut vals = [0.0; CHUNK];
                *queries += m as u64;
                self.evaluator
                    .eval_many(footprint, sigma[k], &points[..m], &mut vals[..m]);
                for i in 0..m {
                    d[idx[i]] = vals[i];
                }
            }
            for k in 0..len {
                out[start + k] = match hs[k] {
                    Some(h) => self.brdf_with_d(wo, wis[start + k], h, d[k]),
                    None => DVec3::ZERO,
                };
            }
        }
    }

    /// The NDF lookup's roughness for one light: `√(σr² + σlight²)`, or 0 below
    /// [`RESOLVED_ROUGHNESS`].
    #[inline]
    pub(super) fn lookup_sigma(&self, light: LightSpread) -> f64 {
        let sigma = (self.sigma_r * self.sigma_r + light.sigma * light.sigma).sqrt();
        if sigma < RESOLVED_ROUGHNESS {
            0.0
        } else {
            sigma
        }
    }

    /// `F G D / (4 (n·i)(n·o))` plus the Lambert base, given the half vector and `D(h)`.
    #[inline]
    pub(super) fn brdf_with_d(&self, wo: DVec3, wi: DVec3, h: DVec3, d: f64) -> DVec3 {
        self.specular_with_d(wo, wi, h, d) + self.base / PI
    }

    /// The specular lobe alone, `F G D / (4 (n·i)(n·o))`, given the half vector and `D(h)`.
    #[inline]
    pub(super) fn specular_with_d(&self, wo: DVec3, wi: DVec3, h: DVec3, d: f64) -> DVec3 {
        let g = self.shadowing.map_or(1.0, |m| m.g(wi, wo, h));
        self.ior.fresnel(wi.dot(h)) * (g * d / brdf_denominator(wi, wo))
    }
}

impl SmoothConductor {
    /// `f(wo, wi)`; the light's spread widens `α` to `√(α² + 2σlight²)`.
    pub fn eval(&self, wo: DVec3, wi: DVec3, light: LightSpread) -> DVec3 {
        let diffuse = self.base / PI;
        let Some(h) = half_vector(wo, wi) else {
            return DVec3::ZERO;
        };
        let mf = Microfacet {
            alpha: (self.microfacet.alpha.powi(2) + 2.0 * light.sigma * light.sigma).sqrt(),
            ..self.microfacet
        };
        let f =
            self.ior.fresnel(wi.dot(h)) * (mf.g(wi, wo, h) * mf.d(h) / brdf_denominator(wi, wo));
        f + diffuse
    }
}

impl Material {
    /// `f(wo, wi)` for both directions above the surface, else 0. `lookup` is used by the
    /// glint material only (pass `None` for the others).
    pub fn eval(
        &self,
        wo: DVec3,
        wi: DVec3,
        lookup: Option<&NdfLookup>,
        light: LightSpread,
        queries: &mut u64,
    ) -> DVec3 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return DVec3::ZERO;
        }
        match (self, lookup) {
            (Material::Glint(g), Some(lookup)) => g.eval(wo, wi, lookup, light, queries),
            (Material::Glint(g), None) => g.base / PI,
            (Material::Smooth(s), _) => s.eval(wo, wi, light),
            (Material::Plastic(p), _) => p.eval(wo, wi, light),
            (Material::Diffuse(albedo), _) => *albedo / PI,
        }
    }

    /// `out[k] = f(wo, wis[k])` for several lights at one shading point, each equal to
    /// [`Material::eval`] with `spreads[k]` bit for bit; the glint material evaluates the
    /// lights that share a roughness together ([`GlintConductor::eval_lights`]).
    pub fn eval_lights(
        &self,
        wo: DVec3,
        wis: &[DVec3],
        spreads: &[LightSpread],
        lookup: Option<&NdfLookup>,
        queries: &mut u64,
        out: &mut [DVec3],
    ) {
        match (self, lookup) {
            (Material::Glint(g), Some(lookup)) => {
                g.eval_lights(wo, wis, spreads, lookup, queries, out)
            }
            _ => {
                for ((wi, spread), o) in wis.iter().zip(spreads).zip(out.iter_mut()) {
                    *o = self.eval(wo, *wi, lookup, *spread, queries);
                }
            }
        }
    }

    /// The same material with a glint conductor replaced by its smooth baseline.
    pub fn smooth_baseline(&self) -> Material {
        match self {
            Material::Glint(g) => Material::Smooth(g.smooth_equivalent()),
            other => other.clone(),
        }
    }
}

#[cfg(test)]
mod light_batch_tests {
    use super::*;
    use crate::bsdf::fresnel::Metal;
    use crate::ndf::procedural::{generate, SurfaceKind};

    /// Shading several lights at once gives each light's `eval` bit for bit (lights with
    /// equal spreads share one `eval_many`; unequal ones, below-horizon ones and the
    /// reference lookup go their own way).
    #[test]
    fn eval_lights_equals_eval_per_light() {
        let map = Arc::new(generate(SurfaceKind::Scratches, 64, 64, 3));
        let mut g = GlintConductor::new(
            Metal::Silver.ior(),
            map,
            0.02,
            Method::Exact,
            &MethodOptions::default(),
        )
        .unwrap();
        g.base = DVec3::splat(0.1);
        let wo = DVec3::new(0.1, -0.05, 1.0).normalize();
        // Eleven lights (more than one batch of 8), clustered around the mirror direction
        // so that their half vectors fall on the footprint's normals.
        let spreads = [0.0, 0.0, 0.01, 0.0, 0.01, 0.0, 0.03, 0.0, 0.0, 0.01, 0.0];
        let wis: Vec<DVec3> = (0..spreads.len())
            .map(|k| {
                let t = k as f64;
                let v = DVec3::new(-0.1 + 0.01 * t.sin(), 0.05 + 0.012 * t.cos(), 1.0);
                if k == 5 {
                    DVec3::new(0.3, 0.1, -1.0).normalize()
                } else {
                    v.normalize()
                }
            })
            .collect();
        let spreads: Vec<LightSpread> = spreads
            .iter()
            .map(|&sigma| LightSpread {
                sigma,
                ..LightSpread::default()
            })
            .collect();
        let fp = Footprint::isotropic(DVec2::new(20.5, 30.25), 3.0).unwrap();
        let mut nonzero = 0;
        for lookup in [
            NdfLookup::Pndf(fp),
            NdfLookup::PointNormal(Some(DVec2::new(0.05, 0.0))),
        ] {
            let material = Material::Glint(g.clone());
            let (mut q1, mut q2) = (0, 0);
            let mut batch = vec![DVec3::ZERO; wis.len()];
            material.eval_lights(wo, &wis, &spreads, Some(&lookup), &mut q1, &mut batch);
            for (k, (wi, spread)) in wis.iter().zip(&spreads).enumerate() {
                let one = material.eval(wo, *wi, Some(&lookup), *spread, &mut q2);
                assert_eq!(batch[k], one, "light {k}");
                nonzero += (one.x > 0.11 / PI) as usize;
            }
            assert_eq!(q1, q2);
        }
        assert!(nonzero >= 4, "{nonzero} lights see a glint");
    }
}
