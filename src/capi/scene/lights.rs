//! Lights added to a scene: point, constant environment, directional and sphere lights.

use super::super::arguments::{point, power, unit_vector, vec3};
use super::super::error::{guard, num, nums, Failure, GlintsError};
use super::super::handle::borrow;
use super::glints_scene::GlintsScene;
use crate::lights::Environment;
use crate::limits::MAX_ANGULAR_RADIUS_DEG;
use crate::scene::light::Light;
use std::sync::Arc;

/// Adds `light` to the scene.
fn add_light(scene: &GlintsScene, light: Light) -> Result<(), Failure> {
    scene.contents().lights.push(light);
    Ok(())
}

/// Adds an isotropic point light at `position` (world space, within ±`GLINTS_MAX_COORD`) of radiant intensity
/// `intensity` (W/sr, RGB, in [0, `GLINTS_MAX_RADIANCE`]).
///
/// `scene`: borrowed. `position`, `intensity`: borrowed, 3 doubles each.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_point_light(
    scene: *mut GlintsScene,
    position: *const f64,
    intensity: *const f64,
) -> GlintsError {
    guard("glints_scene_add_point_light", || {
        // SAFETY: `scene` null or live; the arrays null or 3 readable doubles (contract).
        let (scene, position, intensity) = unsafe {
            (
                borrow(scene, "scene")?,
                point(position, "position")?,
                power(intensity, "intensity")?,
            )
        };
        add_light(
            scene,
            Light::Point {
                position,
                intensity,
            },
        )
    })
}

/// Adds a constant environment: radiance `radiance` (W/(m²·sr), RGB, in
/// [0, `GLINTS_MAX_RADIANCE`]) arriving from every direction, sampled uniformly over the
/// sphere and weighted against BRDF sampling by MIS. Rays that escape see it instead of
/// `settings.background`. A scene holds at most one environment: a second is
/// `GLINTS_ERROR_INVALID_ARGUMENT`.
///
/// `scene`: borrowed. `radiance`: borrowed, 3 doubles.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_constant_environment(
    scene: *mut GlintsScene,
    radiance: *const f64,
) -> GlintsError {
    guard("glints_scene_add_constant_environment", || {
        // SAFETY: `scene` null or live; `radiance` null or 3 readable doubles (contract).
        let (scene, radiance) = unsafe { (borrow(scene, "scene")?, power(radiance, "radiance")?) };
        let mut contents = scene.contents();
        if let Some(k) = contents
            .lights
            .iter()
            .position(|l| matches!(l, Light::Environment(_)))
        {
            return Err(Failure::invalid(format!(
                "the scene already has an environment light (light {k}); a scene holds at \
                 most one"
            )));
        }
        contents
            .lights
            .push(Light::Environment(Arc::new(Environment::Constant {
                radiance,
            })));
        Ok(())
    })
}

/// Adds a distant light: light arrives from `direction` (pointing *towards* the light, any
/// nonzero length), irradiance `irradiance` (W/m², RGB, in [0, `GLINTS_MAX_RADIANCE`]) on a surface facing it, and
/// angular radius `angular_radius` (radians, 0 ≤ r < π/2; 0 for an ideal direction, the
/// sun is about 0.0047) which widens the P-NDF lookup.
///
/// `scene`: borrowed. `direction`, `irradiance`: borrowed, 3 doubles each.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_directional_light(
    scene: *mut GlintsScene,
    direction: *const f64,
    irradiance: *const f64,
    angular_radius: f64,
) -> GlintsError {
    guard("glints_scene_add_directional_light", || {
        // SAFETY: as for glints_scene_add_point_light.
        let (scene, direction, irradiance) = unsafe {
            (
                borrow(scene, "scene")?,
                vec3(direction, "direction")?,
                power(irradiance, "irradiance")?,
            )
        };
        let direction = unit_vector(direction).ok_or_else(|| {
            Failure::invalid(format!(
                "`direction` = {} must be nonzero",
                nums(&direction.to_array())
            ))
        })?;
        if !(0.0..MAX_ANGULAR_RADIUS_DEG.to_radians()).contains(&angular_radius) {
            return Err(Failure::invalid(format!(
                "angular_radius = {} must be in [0, π/2)",
                num(angular_radius)
            )));
        }
        add_light(
            scene,
            Light::Directional {
                direction,
                irradiance,
                angular_radius,
            },
        )
    })
}

/// Adds a small spherical light of radius `radius` (> 0) at `center` (within ±`GLINTS_MAX_COORD`), radiant intensity
/// `intensity` (W/sr, RGB, in [0, `GLINTS_MAX_RADIANCE`], as a point light at its centre); its angular size widens
/// the P-NDF lookup.
///
/// `scene`: borrowed. `center`, `intensity`: borrowed, 3 doubles each.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_sphere_light(
    scene: *mut GlintsScene,
    center: *const f64,
    radius: f64,
    intensity: *const f64,
) -> GlintsError {
    guard("glints_scene_add_sphere_light", || {
        // SAFETY: as for glints_scene_add_point_light.
        let (scene, center, intensity) = unsafe {
            (
                borrow(scene, "scene")?,
                point(center, "center")?,
                power(intensity, "intensity")?,
            )
        };
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Failure::invalid(format!(
                "radius = {} must be finite and > 0",
                num(radius)
            )));
        }
        add_light(
            scene,
            Light::Sphere {
                center,
                radius,
                intensity,
            },
        )
    })
}
