//! Integrators: the radiance a camera ray carries back (the renderer in [`crate::render`]
//! turns rays into pixels).
//!
//! - [`Integrator::Direct`]: light from every light source at the first hit (next-event
//!   estimation), plus a BSDF sample for lights with area, combined per light as
//!   [`estimator`] chooses.
//! - [`Integrator::Path`]: the same at every vertex of a path of up to `max_depth`
//!   segments, with Russian roulette ([`path`]).
//!
//! [`footprint`] turns ray differentials into the P-NDF footprint of a hit, [`surface`]
//! builds the shading point, [`lighting`] estimates the light arriving there.

pub mod estimator;
pub mod footprint;
pub mod lighting;
pub mod path;
pub mod surface;

use crate::ndf::rng::Pcg32;
use crate::scene::camera::RayDifferential;
pub use crate::scene::integrator_choice::{Integrator, DEFAULT_MAX_DEPTH};
use crate::scene::RenderScene;
use glam::DVec3;
pub use surface::LookupKind;

/// The radiance along camera ray `ray` gathered by `integrator`; `kind` is how glint
/// materials find their NDF at the first hit, `rng` the pixel's random stream.
pub fn radiance(
    integrator: Integrator,
    scene: &RenderScene,
    ray: &RayDifferential,
    kind: LookupKind,
    rng: &mut Pcg32,
    counters: &mut Counters,
) -> DVec3 {
    path::radiance(
        scene,
        ray,
        kind,
        integrator.max_depth(),
        Strategy::PerLight,
        rng,
        counters,
    )
}

/// How lights with area are sampled at a shading point (delta lights are always sampled
/// directly). Renders use [`Strategy::PerLight`]; the others exist to check it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    /// A glint material's P-NDF lobe meets each light by the estimator [`estimator`]
    /// chooses, every other lobe combines each light's sample and the BSDF sample by MIS.
    PerLight,
    /// Each light's sample and the BSDF sample, power-heuristic weighted, for every
    /// material as a whole (the P-NDF lobe's `D` evaluated for every light sample and
    /// every BSDF sample).
    Mis,
    /// Each light's own sample only.
    LightsOnly,
    /// The BSDF sample only.
    BsdfOnly,
}

/// Work counts of one thread's share of a render (summed afterwards, never shared).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub camera_rays: u64,
    pub shadow_rays: u64,
    /// Rays along BSDF samples.
    pub bounce_rays: u64,
    pub pndf_queries: u64,
}
