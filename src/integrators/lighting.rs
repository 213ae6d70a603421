//! Light arriving at a shading point: next-event estimation from every light, and the BSDF
//! sample that reaches lights with area, combined by multiple importance sampling with the
//! power heuristic (Veach 1997).
//!
//! Every light is sampled once per shading point. Delta lights (point, directional,
//! sphere) cannot be hit by a ray, so their estimate is used alone, as before sampling
//! existed: the glint material shades up to 8 of them with one P-NDF traversal, in light
//! order. A light with area `k` has two strategies — its own sample (density `p_k`) and
//! the BSDF sample (density `p_b`) — weighted `p²/(p_k² + p_b²)` each.

use super::surface::{emitter_at, SurfacePoint};
use super::{Counters, Strategy};
use crate::bsdf::{BsdfSample, LightSpread};
use crate::ndf::rng::Pcg32;
use crate::scene::RenderScene;
use crate::trace::{Hit, Ray};
use glam::DVec3;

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

/// Reflected radiance towards `sp.wo` from every light's own sample (delta lights
/// unweighted, lights with area MIS-weighted against the BSDF sample).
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
    let origin = sp.origin.as_vec3();
    let n = scene.lights.len();
    for (i, light) in scene.lights.iter().enumerate() {
        let is_delta = light.is_delta();
        let u = if is_delta {
            [0.0; 2]
        } else {
            [rng.next_f64(), rng.next_f64()]
        };
        if !is_delta && strategy == Strategy::BsdfOnly {
            // The BSDF sample alone reaches this light.
        } else if let Some(ls) = light.sample(sp.p, u) {
            let wi = sp.to_local(ls.wi);
            if ls.wi.dot(sp.ng) > 0.0 && wi.z > 0.0 {
                // Shadow ray first: it is far cheaper than a P-NDF query.
                counters.shadow_rays += 1;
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
                    // Aimed from the offset origin at the sampled point, stopping short of
                    // it: the emitter is traced geometry and must not shadow itself.
                    let to_light = sp.p + ls.wi * ls.distance - sp.origin;
                    let len = to_light.length();
                    Ray {
                        origin,
                        dir: (to_light / len).as_vec3(),
                        tnear: 0.0,
                        tfar: (len * (1.0 - 1e-4)) as f32,
                    }
                };
                if !scene.trace.occluded(&shadow) {
                    if is_delta {
                        wis[len] = wi;
                        spreads[len] = ls.spread;
                        irradiance[len] = ls.value;
                        len += 1;
                    } else {
                        let (f, pdf_b) = sp.material.eval_and_pdf(
                            sp.wo,
                            wi,
                            sp.lookup.as_ref(),
                            &mut counters.pndf_queries,
                        );
                        let w = match strategy {
                            Strategy::Mis => power_heuristic(ls.pdf, pdf_b),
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

/// A BSDF-sampled ray leaving a shading point, traced.
pub struct Bounce {
    /// The sample (local `wi`, weight `f cosθi / pdf`, pdf).
    pub sample: BsdfSample,
    /// Its direction, world space (unit).
    pub dir: DVec3,
    /// The surface it hits, `None` when it escapes.
    pub hit: Option<Hit>,
    /// MIS-weighted radiance from a light with area at the end of the ray (an emitter it
    /// hits, or the environment it escapes to), to be multiplied by `sample.weight`.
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
    let sample = sp
        .material
        .sample(sp.wo, sp.lookup.as_ref(), rng, &mut counters.pndf_queries)?;
    let dir = sp.to_world(sample.wi).normalize();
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
    let hit = scene.trace.intersect(&ray);
    let weight = |pdf_light: f64| match strategy {
        Strategy::Mis => power_heuristic(sample.pdf, pdf_light),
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
        sample,
        dir,
        hit,
        light,
    })
}

/// Whether any light can be reached by a BSDF sample (has area, or is the environment).
pub fn has_lights_with_area(scene: &RenderScene) -> bool {
    scene.lights.iter().any(|l| !l.is_delta())
}
