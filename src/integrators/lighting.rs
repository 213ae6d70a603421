//! Light arriving at a shading point: next-event estimation from every light, and the BSDF
//! sample that reaches lights with area, combined by multiple importance sampling with the
//! power heuristic (Veach 1997).
//!
//! Every light is sampled at most once per shading point. Delta lights (point, directional,
//! sphere) cannot be hit by a ray, so their estimate is used alone: the glint material
//! shades up to 8 of them with one P-NDF traversal, in light order. A light with area has
//! two strategies — its own sample (density `p_k`) and the BSDF sample (density `p_b`) —
//! weighted `p²/(p_k² + p_b²)` each.
//!
//! With [`Strategy::PerLight`] (the default) a glint material seen through its P-NDF
//! footprint is estimated lobe by lobe: the BSDF sample picks a lobe without evaluating `D`
//! ([`crate::bsdf::GlintConductor::sample_lobe`]); the P-NDF lobe meets each light by the
//! estimator [`super::estimator`] chooses, the Lambert base by MIS with densities
//! `p_k` and `(1 − p) cos θi / π`. Other materials are estimated as a whole by MIS.

use super::estimator::{angular_radius, LightEstimator};
use super::surface::{emitter_at, SurfacePoint};
use super::{Counters, Strategy};
use crate::bsdf::{GlintConductor, LightSpread, Lobe, Material, NdfLookup};
use crate::lights::{Environment, Light, LightSample};
use crate::ndf::rng::Pcg32;
use crate::scene::RenderScene;
use crate::trace::{Hit, Ray};
use glam::DVec3;
use std::f64::consts::PI;

/// The power heuristic weight of a strategy with density `a` against one with `b`.
#[inline]
pub fn power_heuristic(a: f64, b: f64) -> f64 {
    if a.is_infinite() {
        return 1.0;
    }
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}

/// A glint material's two lobes at a shading point, estimated apart.
struct GlintLobes<'a> {
    conductor: &'a GlintConductor,
    lookup: &'a NdfLookup,
    /// The probability `p` that the BSDF sample comes from the P-NDF lobe.
    p_spec: f64,
    /// The P-NDF lobe's widths, which choose its estimator per light.
    lobe: crate::bsdf::ReflectedLobe,
}

impl GlintLobes<'_> {
    /// The lobes of `sp` when `strategy` estimates them apart: a glint material with a P-NDF
    /// lookup under [`Strategy::PerLight`].
    fn at<'a>(sp: &'a SurfacePoint, strategy: Strategy) -> Option<GlintLobes<'a>> {
        match (strategy, sp.material, &sp.lookup, sp.pndf_lobe) {
            (Strategy::PerLight, Material::Glint(g), Some(lookup), Some(lobe)) => {
                Some(GlintLobes {
                    conductor: g,
                    lookup,
                    p_spec: g.specular_probability(sp.wo),
                    lobe,
                })
            }
            _ => None,
        }
    }

    /// Whether the material has a Lambert base (a lobe of its own).
    fn has_base(&self) -> bool {
        self.p_spec < 1.0
    }

    /// The BSDF sample's density for the base lobe at local `wi`: `(1 − p) cos θi / π`.
    fn base_pdf(&self, wi: DVec3) -> f64 {
        (1.0 - self.p_spec) * wi.z.max(0.0) / PI
    }

    /// The BSDF sample's density for the P-NDF lobe at local `wi`, `p · pdf_spec`, towards a
    /// light point at `light_distance`, as the light sample's weight takes it: one P-NDF
    /// query, counted in `queries`.
    fn specular_pdf(&self, wo: DVec3, wi: DVec3, light_distance: f64, queries: &mut u64) -> f64 {
        let light = LightSpread {
            distance: light_distance,
            ..LightSpread::default()
        };
        self.conductor
            .specular_eval_and_pdf(wo, wi, self.lookup, light, queries)
            .map_or(0.0, |(_, pdf)| self.p_spec * pdf)
    }
}

/// Reflected radiance towards `sp.wo` from every light's own sample (delta lights
/// unweighted, lights with area MIS-weighted against the BSDF sample or, for a glint
/// material's P-NDF lobe, by the estimator chosen for the light).
pub fn sample_lights(
    scene: &RenderScene,
    sp: &SurfacePoint,
    strategy: Strategy,
    rng: &mut Pcg32,
    counters: &mut Counters,
) -> DVec3 {
    // Delta lights are shaded in batches, so that a glint material evaluates the lights
    // sharing a roughness with one P-NDF traversal; the sum keeps the light order.
    const BATCH: usize = 8;
    let mut wis = [DVec3::ZERO; BATCH];
    let mut spreads = [LightSpread::default(); BATCH];
    let mut irradiance = [DVec3::ZERO; BATCH];
    let mut len = 0;
    let mut delta = DVec3::ZERO;
    let mut area = DVec3::ZERO;
    let glint = GlintLobes::at(sp, strategy);
    let n = scene.lights.len();
    for (i, light) in scene.lights.iter().enumerate() {
        if light.is_delta() {
            if let Some(ls) = light.sample(sp.p, [0.0; 2]) {
                if let Some(wi) = unshadowed(scene, sp, &ls, true, counters) {
                    wis[len] = wi;
                    spreads[len] = ls.spread;
                    irradiance[len] = ls.value;
                    len += 1;
                }
            }
        } else if let Some(g) = &glint {
            area += glint_light(scene, sp, g, light, rng, counters);
        } else {
            let u = [rng.next_f64(), rng.next_f64()];
            if strategy != Strategy::BsdfOnly {
                if let Some(ls) = light.sample(sp.p, u) {
                    if let Some(wi) = unshadowed(scene, sp, &ls, false, counters) {
                        let (f, pdf_b) = sp.material.eval_and_pdf(
                            sp.wo,
                            wi,
                            sp.lookup.as_ref(),
                            &mut counters.pndf_queries,
                        );
                        let w = match strategy {
                            Strategy::Mis | Strategy::PerLight => power_heuristic(ls.pdf, pdf_b),
                            _ => 1.0,
                        };
                        area += f * ls.value * (wi.z * w);
                    }
                }
            }
        }
        if len == BATCH || (i + 1 == n && len > 0) {
            let mut fs = [DVec3::ZERO; BATCH];
            sp.material.eval_lights(
                sp.wo,
                &wis[..len],
                &spreads[..len],
                sp.lookup.as_ref(),
                &mut counters.pndf_queries,
                &mut fs[..len],
            );
            for k in 0..len {
                delta += fs[k] * irradiance[k] * wis[k].z;
            }
            len = 0;
        }
    }
    delta + area
}

/// Next-event estimation of one light with area for a glint material's two lobes: the
/// P-NDF lobe by the estimator chosen for the light (an environment map's peaks sampled on
/// their own; its rest and a constant environment left to the BSDF sample), the base by MIS
/// (an environment map sampled whole).
fn glint_light(
    scene: &RenderScene,
    sp: &SurfacePoint,
    g: &GlintLobes,
    light: &Light,
    rng: &mut Pcg32,
    counters: &mut Counters,
) -> DVec3 {
    let mut out = DVec3::ZERO;
    let specular = match light {
        Light::Environment(env) => {
            if let Environment::Map(m) = &**env {
                if let Some(peaks) = m.peaks() {
                    let est = LightEstimator::for_radius(peaks.angular_radius(), &g.lobe);
                    if est != LightEstimator::BsdfSampling {
                        let u = [rng.next_f64(), rng.next_f64()];
                        if let Some((wi, le, pdf)) = m.sample_peaks(u) {
                            let ls = LightSample {
                                wi,
                                distance: f64::INFINITY,
                                value: le / pdf,
                                pdf,
                                spread: LightSpread::default(),
                            };
                            out +=
                                glint_light_sample(scene, sp, g, &ls, Some(est), false, counters);
                        }
                    }
                }
            }
            None
        }
        _ => Some(LightEstimator::for_radius(
            angular_radius(light, sp.p),
            &g.lobe,
        ))
        .filter(|e| *e != LightEstimator::BsdfSampling),
    };
    if specular.is_some() || g.has_base() {
        let u = [rng.next_f64(), rng.next_f64()];
        if let Some(ls) = light.sample(sp.p, u) {
            out += glint_light_sample(scene, sp, g, &ls, specular, g.has_base(), counters);
        }
    }
    out
}

/// One light sample `ls` weighted for the glint lobes it serves: the P-NDF lobe with
/// `specular` (light sampling or MIS; `None`: not at all) and the base by MIS if `base`.
fn glint_light_sample(
    scene: &RenderScene,
    sp: &SurfacePoint,
    g: &GlintLobes,
    ls: &LightSample,
    specular: Option<LightEstimator>,
    base: bool,
    counters: &mut Counters,
) -> DVec3 {
    let Some(wi) = unshadowed(scene, sp, ls, false, counters) else {
        return DVec3::ZERO;
    };
    let mut f = DVec3::ZERO;
    if let Some(est) = specular {
        if let Some((f_spec, pdf_spec)) = g.conductor.specular_eval_and_pdf(
            sp.wo,
            wi,
            g.lookup,
            light_point(ls),
            &mut counters.pndf_queries,
        ) {
            let w = match est {
                LightEstimator::Mis => power_heuristic(ls.pdf, g.p_spec * pdf_spec),
                _ => 1.0,
            };
            f += f_spec * w;
        }
    }
    if base {
        f += g.conductor.base / PI * power_heuristic(ls.pdf, g.base_pdf(wi));
    }
    f * ls.value * wi.z
}

/// The light sample's spread as the P-NDF lobe's density takes it: its distance alone (the
/// BSDF sample's density has no light extent; see [`GlintLobes::specular_pdf`]).
fn light_point(ls: &LightSample) -> LightSpread {
    LightSpread {
        distance: ls.spread.distance,
        ..LightSpread::default()
    }
}

/// The local direction of light sample `ls` when it lights `sp` (above both the geometric
/// and the shading surface) and its shadow ray is clear; counts the shadow ray.
fn unshadowed(
    scene: &RenderScene,
    sp: &SurfacePoint,
    ls: &LightSample,
    is_delta: bool,
    counters: &mut Counters,
) -> Option<DVec3> {
    let wi = sp.to_local(ls.wi);
    if !(ls.wi.dot(sp.ng) > 0.0 && wi.z > 0.0) {
        return None;
    }
    // Shadow ray before any P-NDF query: it is far cheaper.
    counters.shadow_rays += 1;
    let origin = sp.origin.as_vec3();
    let shadow = if is_delta || !ls.distance.is_finite() {
        let tfar = if ls.distance.is_finite() {
            (ls.distance * (1.0 - 1e-4)) as f32
        } else {
            f32::INFINITY
        };
        Ray {
            origin,
            dir: ls.wi.as_vec3(),
            tnear: 0.0,
            tfar,
        }
    } else {
        // Aimed from the offset origin at the sampled point, stopping short of it: the
        // emitter is traced geometry and must not shadow itself.
        let to_light = sp.p + ls.wi * ls.distance - sp.origin;
        let len = to_light.length();
        Ray {
            origin,
            dir: (to_light / len).as_vec3(),
            tnear: 0.0,
            tfar: (len * (1.0 - 1e-4)) as f32,
        }
    };
    (!scene.trace.occluded(&shadow)).then_some(wi)
}

/// A BSDF-sampled ray leaving a shading point, traced.
pub struct Bounce {
    /// The sample's weight, `f cosθi / pdf` (for a glint material's lobe-by-lobe sample,
    /// the chosen lobe's `f_lobe cosθi / (P(lobe) pdf_lobe)`).
    pub weight: DVec3,
    /// Its direction, world space (unit).
    pub dir: DVec3,
    /// The surface it hits, `None` when it escapes.
    pub hit: Option<Hit>,
    /// Weighted radiance from a light with area at the end of the ray (an emitter it hits,
    /// or the environment it escapes to), to be multiplied by `weight`.
    pub light: DVec3,
}

/// Draws one BSDF sample at `sp`, traces it, and weighs what light with area it reaches
/// against that light's own sampling. `None` when the sample is lost or leaves below the
/// geometric surface.
pub fn sample_bsdf(
    scene: &RenderScene,
    sp: &SurfacePoint,
    strategy: Strategy,
    rng: &mut Pcg32,
    counters: &mut Counters,
) -> Option<Bounce> {
    if let Some(g) = GlintLobes::at(sp, strategy) {
        return sample_glint_lobe(scene, sp, &g, rng, counters);
    }
    let sample = sp
        .material
        .sample(sp.wo, sp.lookup.as_ref(), rng, &mut counters.pndf_queries)?;
    let (dir, hit) = trace_bounce(scene, sp, sample.wi, counters)?;
    let weight = |pdf_light: f64| match strategy {
        Strategy::Mis | Strategy::PerLight => power_heuristic(sample.pdf, pdf_light),
        Strategy::LightsOnly => 0.0,
        Strategy::BsdfOnly => 1.0,
    };
    let light = match &hit {
        None => match scene.environment {
            Some(k) => {
                let env = &scene.lights[k];
                env.le(dir) * weight(env.pdf(sp.p, dir, None))
            }
            None => DVec3::ZERO,
        },
        Some(h) => match emitter_at(scene, h) {
            Some((k, n)) => {
                let light = &scene.lights[k];
                let q = h.position.as_dvec3();
                light.emitted(n, -dir) * weight(light.pdf(sp.p, dir, Some((q, n))))
            }
            None => DVec3::ZERO,
        },
    };
    Some(Bounce {
        weight: sample.weight,
        dir,
        hit,
        light,
    })
}

/// The lobe-by-lobe BSDF sample of a glint material: a lobe drawn without `D`, and the light
/// its ray reaches weighted for that lobe (the P-NDF lobe by the light's estimator, whose
/// MIS weight alone makes a P-NDF query; the base by MIS).
fn sample_glint_lobe(
    scene: &RenderScene,
    sp: &SurfacePoint,
    g: &GlintLobes,
    rng: &mut Pcg32,
    counters: &mut Counters,
) -> Option<Bounce> {
    let sample = g
        .conductor
        .sample_lobe(sp.wo, g.lookup, sp.film.as_ref(), rng)?;
    let (dir, hit) = trace_bounce(scene, sp, sample.wi, counters)?;
    let queries = &mut counters.pndf_queries;
    // The P-NDF lobe's weight for a light part of estimator `est`, density `pdf_light` and
    // distance `d`.
    let mut specular = |est: LightEstimator, pdf_light: f64, d: f64| match est {
        LightEstimator::LightSampling => 0.0,
        LightEstimator::BsdfSampling => 1.0,
        LightEstimator::Mis => {
            power_heuristic(g.specular_pdf(sp.wo, sample.wi, d, queries), pdf_light)
        }
    };
    let base = |pdf_light: f64| power_heuristic(g.base_pdf(sample.wi), pdf_light);
    let light = match &hit {
        None => match scene.environment.map(|k| &scene.lights[k]) {
            Some(Light::Environment(env)) => match (sample.lobe, &**env) {
                (Lobe::Diffuse, env) => env.le(dir) * base(env.pdf(dir)),
                (Lobe::Specular, Environment::Constant { radiance }) => *radiance,
                (Lobe::Specular, Environment::Map(m)) => {
                    let (rest, peak) = m.le_split(dir);
                    match m.peaks() {
                        Some(p) if peak != DVec3::ZERO => {
                            let est = LightEstimator::for_radius(p.angular_radius(), &g.lobe);
                            rest + peak * specular(est, m.pdf_peaks(dir), f64::INFINITY)
                        }
                        _ => rest,
                    }
                }
            },
            _ => DVec3::ZERO,
        },
        Some(h) => match emitter_at(scene, h) {
            Some((k, n)) => {
                let light = &scene.lights[k];
                let q = h.position.as_dvec3();
                let le = light.emitted(n, -dir);
                if le == DVec3::ZERO {
                    DVec3::ZERO
                } else {
                    let pdf_light = light.pdf(sp.p, dir, Some((q, n)));
                    le * match sample.lobe {
                        Lobe::Diffuse => base(pdf_light),
                        Lobe::Specular => specular(
                            LightEstimator::for_radius(angular_radius(light, sp.p), &g.lobe),
                            pdf_light,
                            (q - sp.p).length(),
                        ),
                    }
                }
            }
            None => DVec3::ZERO,
        },
    };
    Some(Bounce {
        weight: sample.weight,
        dir,
        hit,
        light,
    })
}

/// Traces the BSDF-sampled local direction `wi` from `sp`: its world direction and what it
/// hits; `None` below the geometric surface.
fn trace_bounce(
    scene: &RenderScene,
    sp: &SurfacePoint,
    wi: DVec3,
    counters: &mut Counters,
) -> Option<(DVec3, Option<Hit>)> {
    let dir = sp.to_world(wi).normalize();
    if dir.dot(sp.ng) <= 0.0 {
        return None;
    }
    counters.bounce_rays += 1;
    let ray = Ray {
        origin: sp.origin.as_vec3(),
        dir: dir.as_vec3(),
        tnear: 0.0,
        tfar: f32::INFINITY,
    };
    Some((dir, scene.trace.intersect(&ray)))
}

/// Whether any light can be reached by a BSDF sample (has area, or is the environment).
pub fn has_lights_with_area(scene: &RenderScene) -> bool {
    scene.lights.iter().any(|l| !l.is_delta())
}
