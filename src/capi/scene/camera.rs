//! The scene's pinhole camera.

use super::super::arguments::{point, unit_vector, vec3};
use super::super::error::{guard, nums, Failure, GlintsError};
use super::super::handle::borrow;
use super::glints_scene::GlintsScene;
use crate::limits::MIN_UP_SINE;
use crate::scene::CameraSpec;

/// Sets the pinhole camera: at `position`, looking at `look_at` (both within
/// ±`GLINTS_MAX_COORD`), `up` roughly up (any
/// nonzero length, at least 1e-6 radians from the viewing direction), vertical field of view `fov_y_deg` degrees in
/// (0, 180). The image's aspect ratio comes from the render settings. Replaces any earlier
/// camera.
///
/// `scene`: borrowed. `position`, `look_at`, `up`: borrowed, 3 doubles each.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_set_camera(
    scene: *mut GlintsScene,
    position: *const f64,
    look_at: *const f64,
    up: *const f64,
    fov_y_deg: f64,
) -> GlintsError {
    guard("glints_scene_set_camera", || {
        // SAFETY: `scene` null or live; the arrays null or 3 readable doubles (contract).
        let (scene, position, look_at, up) = unsafe {
            (
                borrow(scene, "scene")?,
                point(position, "position")?,
                point(look_at, "look_at")?,
                vec3(up, "up")?,
            )
        };
        // Directions of any finite nonzero length; `up` must stay clear of the viewing
        // direction after rounding (relative test on the unit vectors: |forward × up| ≥ 1e-6,
        // about 0.2 arc seconds).
        let forward = unit_vector(look_at - position).ok_or_else(|| {
            Failure::invalid("`position` and `look_at` must differ (by a finite amount)")
        })?;
        let up = unit_vector(up).ok_or_else(|| {
            Failure::invalid(format!("`up` = {} must be nonzero", nums(&up.to_array())))
        })?;
        if forward.cross(up).length() < MIN_UP_SINE {
            return Err(Failure::invalid(format!(
                "`up` = {} is parallel to the viewing direction {}",
                nums(&up.to_array()),
                nums(&forward.to_array())
            )));
        }
        let spec = CameraSpec {
            position,
            look_at,
            up,
            fov_deg: fov_y_deg,
            aperture_radius: 0.0,
            focus_distance: 1.0,
        };
        // Checked now so the error names the call that caused it.
        spec.camera(1, 1).map_err(Failure::invalid)?;
        scene.contents().camera = Some(spec);
        Ok(())
    })
}
