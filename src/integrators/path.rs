//! Unidirectional path tracing with next-event estimation and MIS; `direct` is its
//! two-segment case.
//!
//! Depth counts path segments, as Mitsuba's `max_depth` does: 1 sees emitters only, 2 is
//! direct lighting (camera → surface → light), 3 adds one bounce, and so on. At every
//! shading vertex `v_k` (reached by `k` segments) with `k + 1 ≤ max_depth`, each light is
//! sampled once ([`sample_lights`]) and one BSDF sample is drawn ([`sample_bsdf`]); the
//! BSDF sample's hit on a light with area, or its escape to the environment, is the second
//! MIS strategy, and its hit is the next vertex while `k + 2 ≤ max_depth`. When the next
//! vertex is not needed and no light has area, the BSDF sample is skipped: a scene of delta
//! lights renders exactly as direct lighting did before sampling existed.
//!
//! Vertices after the first have no ray differentials: glint materials there shade with
//! their smooth baseline, as Yan et al. 2016 do (see [`LookupKind::Secondary`]).
//!
//! Russian roulette from the third vertex on: the path survives with probability
//! `min(1, max(β))` (at least 5 %), and `β` is divided by it.

use super::lighting::{has_lights_with_area, sample_bsdf, sample_lights};
use super::surface::{LookupKind, SurfacePoint};
use super::{Counters, Strategy};
use crate::ndf::rng::Pcg32;
use crate::scene::camera::RayDifferential;
use crate::scene::RenderScene;
use glam::DVec3;

/// The vertex index from which Russian roulette may end a path.
pub const ROULETTE_FROM_VERTEX: u32 = 3;

/// The radiance along camera ray `ray`, over paths of at most `max_depth ≥ 1` segments;
/// `kind` is how glint materials find their NDF at the first hit, `strategy` how lights
/// with area are sampled.
pub fn radiance(
    scene: &RenderScene,
    ray: &RayDifferential,
    kind: LookupKind,
    max_depth: u32,
    strategy: Strategy,
    rng: &mut Pcg32,
    counters: &mut Counters,
) -> DVec3 {
    counters.camera_rays += 1;
    let Some(hit) = scene.trace.intersect(&ray.traced()) else {
        return scene.escaped(ray.dir.normalize());
    };
    let Some(mut sp) = SurfacePoint::new(scene, &hit, ray.dir, kind) else {
        return DVec3::ZERO;
    };
    let area_lights = has_lights_with_area(scene) && strategy != Strategy::LightsOnly;
    let mut radiance = sp.emitted;
    let mut beta = DVec3::ONE;
    let mut k = 1;
    while k < max_depth && !sp.black {
        radiance += beta * sample_lights(scene, &sp, strategy, rng, counters);
        let continues = k + 1 < max_depth;
        if !continues && !area_lights {
            break;
        }
        let Some(bounce) = sample_bsdf(scene, &sp, strategy, rng, counters) else {
            break;
        };
        beta *= bounce.weight;
        radiance += beta * bounce.light;
        if !continues {
            break;
        }
        let Some(next) = bounce
            .hit
            .and_then(|h| SurfacePoint::new(scene, &h, bounce.dir, LookupKind::Secondary))
        else {
            break;
        };
        k += 1;
        if k >= ROULETTE_FROM_VERTEX {
            let survive = beta.max_element().clamp(0.05, 1.0);
            if survive < 1.0 {
                if rng.next_f64() >= survive {
                    break;
                }
                beta /= survive;
            }
        }
        sp = next;
    }
    radiance
}
