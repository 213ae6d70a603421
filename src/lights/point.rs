//! Delta lights: point, directional and small spheres.
//!
//! A small sphere is shaded like a point light at its centre (valid while its radius is
//! small against the distance), but its angular extent widens the NDF lookup: seen from the
//! shading point it is a disk of angular radius `θ = asin(r / d)`. A uniform disk of
//! angular radius `θ` has a per-axis angular standard deviation of `θ / 2`, and the half
//! vector turns half as fast as the light direction, so the lookup's roughness becomes
//! `σ² = σr² + σlight²` with `σlight = θ / 4` (disk units ≈ radians near the pole). A
//! directional light may have an angular radius (the sun: 0.27°) with the same mapping.

use super::{Light, LightSample};
use crate::bsdf::LightSpread;
use glam::DVec3;

/// What a delta light (point, directional, sphere) delivers at `p`: `value` is the
/// irradiance on a surface facing it and `pdf` is 0. `None` when `p` is inside a sphere
/// light or at a point light, and for lights that are not delta lights.
pub(super) fn sample_delta(light: &Light, p: DVec3) -> Option<LightSample> {
    match *light {
        Light::Point {
            position,
            intensity,
        } => {
            let d = position - p;
            let dist2 = d.length_squared();
            (dist2 > 0.0).then(|| LightSample {
                wi: d / dist2.sqrt(),
                distance: dist2.sqrt(),
                value: intensity / dist2,
                pdf: 0.0,
                spread: LightSpread {
                    distance: dist2.sqrt(),
                    ..LightSpread::default()
                },
            })
        }
        Light::Directional {
            direction,
            irradiance,
            angular_radius,
        } => Some(LightSample {
            wi: direction,
            distance: f64::INFINITY,
            value: irradiance,
            pdf: 0.0,
            spread: LightSpread {
                sigma: angular_radius / 4.0,
                distance: f64::INFINITY,
            },
        }),
        Light::Sphere {
            center,
            radius,
            intensity,
        } => {
            let d = center - p;
            let dist = d.length();
            (dist > radius).then(|| LightSample {
                wi: d / dist,
                distance: dist - radius,
                value: intensity / (dist * dist),
                pdf: 0.0,
                spread: LightSpread {
                    sigma: (radius / dist).asin() / 4.0,
                    distance: dist,
                },
            })
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_square_and_spread() {
        let l = Light::Point {
            position: DVec3::new(0.0, 2.0, 0.0),
            intensity: DVec3::splat(8.0),
        };
        let s = l.sample(DVec3::ZERO, [0.5; 2]).unwrap();
        assert_eq!(s.value, DVec3::splat(2.0));
        assert_eq!(s.wi, DVec3::Y);
        assert_eq!(s.spread.sigma, 0.0);
        let sph = Light::Sphere {
            center: DVec3::new(0.0, 0.0, 10.0),
            radius: 0.5,
            intensity: DVec3::ONE,
        };
        let s = sph.sample(DVec3::ZERO, [0.5; 2]).unwrap();
        assert!((s.spread.sigma - (0.05f64).asin() / 4.0).abs() < 1e-15);
        assert!((s.distance - 9.5).abs() < 1e-12);
        assert!(sph.sample(DVec3::new(0.0, 0.0, 10.2), [0.5; 2]).is_none());
    }
}
