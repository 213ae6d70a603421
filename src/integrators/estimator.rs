//! Which estimator reaches each light from a glint material's P-NDF lobe.
//!
//! A pixel's glints are sharp only against a light that is small in angle. Against a wide
//! light, the direction the P-NDF sampler draws already is the brute-force estimator, and
//! evaluating `D` for MIS costs more than the variance it removes. So the P-NDF lobe of a
//! glint material (its specular lobe seen through a pixel footprint) reaches each light, and
//! each part of an environment map (its peaks, the rest), by one of three estimators
//! ([`LightEstimator`]):
//!
//! - light sampling with `D` evaluated; BSDF-sampled rays that reach the light count 0;
//! - MIS of both (power heuristic); the BSDF sample's density needs one P-NDF query, made
//!   only when its ray reaches such a light;
//! - BSDF sampling without `D` (the sample's weight `F G |wo·h| / (wo.z cos θh)` needs
//!   none), counted with weight 1; next-event estimation skips the light.
//!
//! The choice compares the light's angular radius `θ` seen from the shading point
//! ([`angular_radius`]) with the lobe's widths ([`ReflectedLobe`]): light sampling for
//! `θ ≤ 2σr` (the light fits inside one glint, so `D` hardly varies over it), BSDF sampling
//! for `θ ≥ 2α` (the light is as wide as the whole lobe), MIS between. Delta lights (point,
//! directional, sphere) are light sampled, the only way to reach them, with `σr` widened by
//! their angular size. A constant environment and the rest of an environment map are BSDF
//! sampled; the map's peaks are a light of their own.
//!
//! Every other lobe (the glint material's Lambert base, smooth conductors, plastics,
//! Lambert, and the brute-force reference's closed-form `D`) is cheap to evaluate, so it
//! combines light and BSDF sampling by MIS for every light with area. For each pair of a
//! lobe and a light the weights of the strategies used sum to one, so the estimate is
//! unbiased whatever the choice; the choice only moves cost and noise.

use crate::bsdf::ReflectedLobe;
use crate::lights::{Environment, Light};
use crate::scene::RenderScene;
use glam::DVec3;
use std::f64::consts::PI;

/// How a glint material's P-NDF lobe reaches one light (or one part of an environment).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightEstimator {
    /// Next-event estimation with `D` evaluated; BSDF-sampled rays reaching the light count 0.
    LightSampling,
    /// Both strategies, weighted by the power heuristic.
    Mis,
    /// BSDF sampling without `D`, weight 1; no next-event estimation.
    BsdfSampling,
}

impl LightEstimator {
    /// The estimator for a light of angular radius `radius` (radians) seen by `lobe`: light
    /// sampling up to `lobe.glint`, BSDF sampling from `lobe.lobe` on, MIS between.
    pub fn for_radius(radius: f64, lobe: &ReflectedLobe) -> LightEstimator {
        if radius <= lobe.glint {
            LightEstimator::LightSampling
        } else if radius >= lobe.lobe {
            LightEstimator::BsdfSampling
        } else {
            LightEstimator::Mis
        }
    }

    /// What `--verbose` calls it.
    pub fn describe(self) -> &'static str {
        match self {
            LightEstimator::LightSampling => "light sampling with D",
            LightEstimator::Mis => "MIS",
            LightEstimator::BsdfSampling => "BSDF sampling without D",
        }
    }
}

/// The angular radius (radians) of a cone from `p` that holds `light`: the bounding sphere
/// of a rectangle or an emitting mesh seen from `p` (`π` from inside it), `π` for an
/// environment (its rest; its peaks have their own,
/// [`crate::lights::environment::EnvironmentPeaks::angular_radius`]), a directional light's
/// angular radius, a sphere light's `asin(r/d)`, 0 for a point light.
pub fn angular_radius(light: &Light, p: DVec3) -> f64 {
    match light {
        Light::Point { .. } => 0.0,
        Light::Directional { angular_radius, .. } => *angular_radius,
        Light::Sphere { center, radius, .. } => sphere_radius(p, *center, *radius),
        Light::Environment(_) => PI,
        Light::Rectangle(r) => sphere_radius(p, r.center, r.bounding_radius()),
        Light::Mesh(m) => {
            let (center, radius) = m.bounding_sphere();
            sphere_radius(p, center, radius)
        }
    }
}

/// The angular radius of a sphere of `radius` around `center` seen from `p` (`π` inside).
fn sphere_radius(p: DVec3, center: DVec3, radius: f64) -> f64 {
    let d = p.distance(center);
    if d > radius {
        (radius / d).asin()
    } else {
        PI
    }
}

/// One plain line per light of `scene` saying how it is estimated (what `glints render
/// --verbose` prints): for the P-NDF lobes of the scene's glint materials (indices into its
/// materials) and for the other lobes.
pub fn describe_lights(scene: &RenderScene) -> Vec<String> {
    let lobes: Vec<(usize, ReflectedLobe)> = scene
        .reflected_lobes
        .iter()
        .enumerate()
        .filter_map(|(i, l)| l.map(|l| (i, l)))
        .collect();
    let widths = || -> String {
        let list: Vec<String> = lobes
            .iter()
            .map(|(i, l)| {
                format!(
                    "material {i}: 2σr = {:.2}°, 2α = {:.2}°",
                    l.glint.to_degrees(),
                    l.lobe.to_degrees()
                )
            })
            .collect();
        list.join("; ")
    };
    const CHEAP: &str = "other lobes: MIS";
    scene
        .lights
        .iter()
        .enumerate()
        .map(|(k, light)| {
            let what = match light {
                Light::Point { .. } => "point light: light sampling with D (a delta light)".into(),
                Light::Directional { angular_radius, .. } => format!(
                    "directional light, angular radius {:.3}°: light sampling with D at σr \
                     widened by its angular size (a delta light)",
                    angular_radius.to_degrees()
                ),
                Light::Sphere { radius, .. } => format!(
                    "sphere light, radius {radius}: light sampling with D at σr widened by its \
                     angular size from each point (a delta light)"
                ),
                Light::Environment(env) => match &**env {
                    Environment::Constant { .. } => {
                        format!("constant environment: P-NDF lobes: BSDF sampling without D; {CHEAP}")
                    }
                    Environment::Map(m) => {
                        let (w, h) = m.size();
                        let peaks = match m.peaks() {
                            None => "no peaks".to_string(),
                            Some(p) => {
                                let radius = p.angular_radius();
                                let choices: Vec<String> = lobes
                                    .iter()
                                    .map(|(i, l)| {
                                        format!(
                                            "material {i}: {}",
                                            LightEstimator::for_radius(radius, l).describe()
                                        )
                                    })
                                    .collect();
                                format!(
                                    "peaks of {} pixels above luminance {:.4} ({:.1} % of the \
                                     power, angular radius {:.2}°), P-NDF lobes: {}",
                                    p.len(),
                                    p.threshold(),
                                    100.0 * p.power_fraction(),
                                    radius.to_degrees(),
                                    if choices.is_empty() {
                                        "none in the scene".into()
                                    } else {
                                        choices.join(", ")
                                    }
                                )
                            }
                        };
                        format!(
                            "environment map {w}×{h}: {peaks}; the rest: P-NDF lobes: BSDF \
                             sampling without D; {CHEAP} (whole map)"
                        )
                    }
                },
                Light::Rectangle(_) | Light::Mesh(_) => {
                    let kind = if matches!(light, Light::Rectangle(_)) {
                        "rectangle"
                    } else {
                        "emitting mesh"
                    };
                    format!(
                        "{kind}: P-NDF lobes by its angular radius θ from the shading point: \
                         light sampling with D for θ ≤ 2σr, MIS below 2α, BSDF sampling \
                         without D beyond ({}); {CHEAP}",
                        if lobes.is_empty() {
                            "no glint material".into()
                        } else {
                            widths()
                        }
                    )
                }
            };
            format!("light {k}: {what}")
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimator_follows_the_radius_and_the_lobe() {
        let lobe = ReflectedLobe {
            glint: 0.01,
            lobe: 0.2,
        };
        let at = |r: f64| LightEstimator::for_radius(r, &lobe);
        assert_eq!(at(0.0), LightEstimator::LightSampling);
        assert_eq!(at(0.01), LightEstimator::LightSampling);
        assert_eq!(at(0.011), LightEstimator::Mis);
        assert_eq!(at(0.199), LightEstimator::Mis);
        assert_eq!(at(0.2), LightEstimator::BsdfSampling);
        assert_eq!(at(PI), LightEstimator::BsdfSampling);
        // A sphere of radius 1 at distance 2 subtends 30°; from inside, everything.
        let r = sphere_radius(DVec3::ZERO, DVec3::new(0.0, 2.0, 0.0), 1.0);
        assert!((r - PI / 6.0).abs() < 1e-12);
        assert_eq!(sphere_radius(DVec3::ZERO, DVec3::X, 2.0), PI);
    }
}
