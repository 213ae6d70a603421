//! Light sources and their sampling: delta lights ([`point`]), environments
//! ([`environment`]) and lights with area ([`area`]), with the piecewise-constant
//! distributions they sample from ([`distribution`]).
//!
//! Sampling convention (for light sampling now and MIS later): [`Light::sample`] draws a
//! direction `wi` from a shading point `p` with a uniform `u ∈ [0, 1)²` (ignored by delta
//! lights). For a delta light the sample's `value` is the irradiance on a surface facing the
//! light and `pdf` is 0; for a light with area `value = Li / pdf` with `pdf` the solid-angle
//! density of `wi`. Either way the direct-light estimate is `f · value · cos θi`.
//! [`Light::pdf`] gives the density `sample` would have produced a direction with (for a
//! BSDF ray that hits the light); [`Light::le`] and [`Light::emitted`] give the radiance a
//! ray sees when it reaches an environment or an emitting surface.

pub mod area;
pub mod distribution;
pub mod environment;
pub mod point;

use crate::bsdf::LightSpread;
pub use area::{MeshEmitter, Rectangle};
pub use environment::{Environment, EnvironmentMap, Sky};
use glam::DVec3;
use std::sync::Arc;

/// A light source. Powers are RGB.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// Isotropic point light of radiant intensity `intensity` (W/sr).
    Point { position: DVec3, intensity: DVec3 },
    /// Distant light arriving along `-direction` (`direction` is unit, pointing *towards*
    /// the light), irradiance `irradiance` (W/m²) on a surface facing it, and angular radius
    /// `angular_radius` (radians, 0 for an ideal direction).
    Directional {
        direction: DVec3,
        irradiance: DVec3,
        angular_radius: f64,
    },
    /// A small sphere of radius `radius` and radiant intensity `intensity` (W/sr, as a point
    /// light at its centre).
    Sphere {
        center: DVec3,
        radius: f64,
        intensity: DVec3,
    },
    /// Radiance from infinitely far away (at most one per scene).
    Environment(Arc<Environment>),
    /// A parallelogram emitter; the scene adds its two triangles to the traced geometry.
    Rectangle(Rectangle),
    /// An emitting scene object's triangles.
    Mesh(Arc<MeshEmitter>),
}

/// One sampled direction towards a light, seen from a shading point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the point to the light.
    pub wi: DVec3,
    /// Distance to the sampled point of the light (∞ for directional and environment
    /// lights), for the shadow ray.
    pub distance: f64,
    /// Delta lights: irradiance on a surface facing the light (W/m², RGB: `I / d²` or `E`).
    /// Lights with area: radiance `Li` divided by `pdf` (W/m² per unit `cos θi`).
    pub value: DVec3,
    /// Solid-angle density of `wi` (sr⁻¹); 0 for delta lights.
    pub pdf: f64,
    /// The light's angular spread for the NDF lookup (0 for lights with area: their
    /// extent is integrated by sampling).
    pub spread: LightSpread,
}

impl Light {
    /// Whether the light is a delta light (point, directional, sphere): one direction per
    /// point, sampled without random numbers, never hit by a ray.
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Light::Point { .. } | Light::Directional { .. } | Light::Sphere { .. }
        )
    }

    /// A direction towards the light from `p`, drawn with `u ∈ [0, 1)²` (unused by delta
    /// lights). `None` when the light sends nothing to `p` along the drawn direction: `p`
    /// inside a sphere light or at a point light, behind a one-sided emitter, at an
    /// environment map's pole.
    pub fn sample(&self, p: DVec3, u: [f64; 2]) -> Option<LightSample> {
        let area_sample = |wi: DVec3, distance: f64, le: DVec3, pdf: f64| LightSample {
            wi,
            distance,
            value: le / pdf,
            pdf,
            spread: LightSpread {
                distance,
                ..LightSpread::default()
            },
        };
        match self {
            Light::Point { .. } | Light::Directional { .. } | Light::Sphere { .. } => {
                point::sample_delta(self, p)
            }
            Light::Environment(env) => {
                let (wi, le, pdf) = env.sample(u)?;
                Some(area_sample(wi, f64::INFINITY, le, pdf))
            }
            Light::Rectangle(r) => {
                let (wi, dist, pdf) =
                    area::solid_angle(p, r.point(u), r.normal(), r.area(), r.two_sided)?;
                Some(area_sample(wi, dist, r.radiance, pdf))
            }
            Light::Mesh(m) => {
                let (q, n) = m.point(u);
                let (wi, dist, pdf) = area::solid_angle(p, q, n, m.area(), false)?;
                Some(area_sample(wi, dist, m.radiance, pdf))
            }
        }
    }

    /// Solid-angle density (sr⁻¹) with which [`Self::sample`] from `p` yields unit
    /// direction `wi`. `hit` is the point the ray along `wi` reaches on the light and the
    /// light's unit normal there (the winding normal, see [`Self::emitted`]); lights with
    /// area answer 0 without it, environments ignore it, delta lights always answer 0.
    pub fn pdf(&self, p: DVec3, wi: DVec3, hit: Option<(DVec3, DVec3)>) -> f64 {
        let on_surface = |area: f64, two_sided: bool| {
            hit.and_then(|(q, n)| area::solid_angle(p, q, n, area, two_sided))
                .map_or(0.0, |(_, _, pdf)| pdf)
        };
        match self {
            Light::Point { .. } | Light::Directional { .. } | Light::Sphere { .. } => 0.0,
            Light::Environment(env) => env.pdf(wi),
            Light::Rectangle(r) => on_surface(r.area(), r.two_sided),
            Light::Mesh(m) => on_surface(m.area(), false),
        }
    }

    /// Radiance seen by a ray travelling along unit `d` that escapes to an environment
    /// light; zero for every other light.
    pub fn le(&self, d: DVec3) -> DVec3 {
        match self {
            Light::Environment(env) => env.le(d),
            _ => DVec3::ZERO,
        }
    }

    /// Radiance an emitting surface of this light sends towards unit `w` (pointing from the
    /// surface to the viewer), where the hit triangle's unit winding normal is `n`: the
    /// light's radiance on its emitting side, zero behind a one-sided emitter and for
    /// lights without a surface.
    pub fn emitted(&self, n: DVec3, w: DVec3) -> DVec3 {
        let (radiance, two_sided) = match self {
            Light::Rectangle(r) => (r.radiance, r.two_sided),
            Light::Mesh(m) => (m.radiance, false),
            _ => return DVec3::ZERO,
        };
        if two_sided || n.dot(w) > 0.0 {
            radiance
        } else {
            DVec3::ZERO
        }
    }
}
