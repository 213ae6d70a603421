//! `[camera]`: where the camera is and what it sees.

use super::values::default_one;
use crate::scene::{CameraSpec, FilmSpec};
use glam::DVec3;
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CameraFile {
    position: [f64; 3],
    look_at: [f64; 3],
    #[serde(default = "default_up")]
    up: [f64; 3],
    #[serde(default = "default_fov")]
    fov: f64,
    #[serde(default)]
    aperture: f64,
    #[serde(default = "default_one")]
    focus_distance: f64,
}

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f64 {
    40.0
}

/// The camera `c` describes, checked for a film of `film`'s size.
pub(super) fn camera_spec(c: &CameraFile, film: &FilmSpec) -> Result<CameraSpec, String> {
    let camera = CameraSpec {
        position: DVec3::from_array(c.position),
        look_at: DVec3::from_array(c.look_at),
        up: DVec3::from_array(c.up),
        fov_deg: c.fov,
        aperture_radius: c.aperture,
        focus_distance: c.focus_distance,
    };
    camera
        .camera(film.width, film.height)
        .map_err(|e| format!(" [camera] {}", e.strip_prefix("camera: ").unwrap_or(&e)))?;
    Ok(camera)
}
