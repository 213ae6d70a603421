//! A pinhole camera (optionally a thin lens) generating primary rays with ray differentials.
//!
//! Pixel coordinates are continuous: `x ∈ [0, W)` left to right, `y ∈ [0, H)` top to
//! bottom; pixel `(i, j)` covers `[i, i+1) × [j, j+1)`, its centre at `(i + 0.5, j + 0.5)`.

use crate::limits::{within_coord_bound, MAX_COORD, MAX_FOV_DEG, MIN_UP_SINE};
use crate::trace::Ray;
use glam::DVec3;

/// A camera looking from `position` at `look_at`, with `up` roughly up, vertical field of
/// view `fov_y_deg` (degrees) and aspect ratio `aspect = W / H`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    position: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_half_fov: f64,
    aspect: f64,
    width: f64,
    height: f64,
    /// Thin lens: aperture radius (world units, 0 = pinhole) and focus distance.
    lens_radius: f64,
    focus_distance: f64,
}

/// A ray with its two auxiliary rays through the film positions `x + ε` and `y + ε`, `ε` =
/// [`DIFFERENTIAL_STEP`] pixels (pbrt's ray differentials, at a small step so that their
/// differences, divided by `ε`, are derivatives per pixel). Directions are unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayDifferential {
    pub origin: DVec3,
    pub dir: DVec3,
    pub dx_origin: DVec3,
    pub dx_dir: DVec3,
    pub dy_origin: DVec3,
    pub dy_dir: DVec3,
    /// The camera's unit view direction. Through one lens point, the directions `d` of the
    /// rays through film points, scaled to `d / (d·forward)`, are affine in the film
    /// position (pinhole and thin lens), so the auxiliary rays give the ray through any
    /// film offset exactly.
    pub forward: DVec3,
}

/// The film offset of a [`RayDifferential`]'s auxiliary rays, pixels. A whole-pixel step
/// measures the derivative half a pixel away: towards the near side of a plane seen at a
/// grazing angle, which made footprints up to 15 % too narrow (in σ) there.
pub const DIFFERENTIAL_STEP: f64 = 1.0 / 256.0;

impl RayDifferential {
    /// The ray Embree traces (the differentials dropped).
    pub fn traced(&self) -> Ray {
        Ray {
            origin: self.origin.as_vec3(),
            dir: self.dir.as_vec3(),
            tnear: 0.0,
            tfar: f32::INFINITY,
        }
    }
}

impl Camera {
    /// A pinhole camera for a `width × height` pixel film. Errors name the bad parameter.
    pub fn new(
        position: DVec3,
        look_at: DVec3,
        up: DVec3,
        fov_y_deg: f64,
        width: usize,
        height: usize,
    ) -> Result<Camera, String> {
        for (v, what) in [(position, "position"), (look_at, "look_at")] {
            if !within_coord_bound(v) {
                return Err(format!(
                    "camera: {what} {v} must be finite with every coordinate within ±{:e} \
                     scene units (rays are traced in f32)",
                    MAX_COORD
                ));
            }
        }
        // Distinct and not parallel to `up` as the f32 tracer sees them, not only in f64.
        let forward = (look_at.as_vec3() - position.as_vec3())
            .as_dvec3()
            .normalize_or_zero();
        if forward == DVec3::ZERO {
            return Err("camera: position and look_at must differ (in f32)".into());
        }
        let right = forward.cross(up.normalize_or_zero());
        if !right.is_finite() || right.length() < MIN_UP_SINE {
            return Err(
                "camera: up must not be parallel to the viewing direction (and must be finite)"
                    .into(),
            );
        }
        let right = right.normalize();
        if !(fov_y_deg > 0.0 && fov_y_deg < MAX_FOV_DEG) {
            return Err(format!(
                "camera: fov must be in (0, 180) degrees, got {fov_y_deg:?}"
            ));
        }
        if width == 0 || height == 0 {
            return Err(format!("camera: film size {width}×{height} is empty"));
        }
        Ok(Camera {
            position,
            forward,
            right,
            up: right.cross(forward),
            tan_half_fov: (0.5 * fov_y_deg).to_radians().tan(),
            aspect: width as f64 / height as f64,
            width: width as f64,
            height: height as f64,
            lens_radius: 0.0,
            focus_distance: 1.0,
        })
    }

    /// The same camera with a thin lens of aperture radius `radius` focused at `distance`.
    pub fn with_thin_lens(mut self, radius: f64, distance: f64) -> Result<Camera, String> {
        let max = MAX_COORD;
        if !((0.0..=max).contains(&radius) && distance > 0.0 && distance <= max) {
            return Err(format!(
                "camera: aperture radius must be in [0, {max:e}] and focus distance in \
                 (0, {max:e}] (got {radius:?}, {distance:?})"
            ));
        }
        self.lens_radius = radius;
        self.focus_distance = distance;
        Ok(self)
    }

    /// The camera position.
    pub fn position(&self) -> DVec3 {
        self.position
    }

    /// Unit view direction.
    pub fn forward(&self) -> DVec3 {
        self.forward
    }

    /// The pinhole ray direction through film point `(x, y)` (not normalised).
    fn film_direction(&self, x: f64, y: f64) -> DVec3 {
        let sx = (2.0 * x / self.width - 1.0) * self.tan_half_fov * self.aspect;
        let sy = (1.0 - 2.0 * y / self.height) * self.tan_half_fov;
        self.forward + sx * self.right + sy * self.up
    }

    /// The ray through film point `(x, y)`, with lens sample `lens ∈ [0,1)²` (ignored for a
    /// pinhole), and its differentials at `(x + ε, y)` and `(x, y + ε)` through the same
    /// lens point (`ε` = [`DIFFERENTIAL_STEP`]).
    pub fn generate_ray(&self, x: f64, y: f64, lens: [f64; 2]) -> RayDifferential {
        let ray = |fx: f64, fy: f64| -> (DVec3, DVec3) {
            let d = self.film_direction(fx, fy);
            if self.lens_radius == 0.0 {
                return (self.position, d.normalize());
            }
            // Point on the plane of focus (at distance focus_distance along forward).
            let focus = self.position + d * (self.focus_distance / d.dot(self.forward));
            let r = self.lens_radius * lens[0].sqrt();
            let phi = std::f64::consts::TAU * lens[1];
            let o = self.position + r * (phi.cos() * self.right + phi.sin() * self.up);
            (o, (focus - o).normalize())
        };
        let (origin, dir) = ray(x, y);
        let (dx_origin, dx_dir) = ray(x + DIFFERENTIAL_STEP, y);
        let (dy_origin, dy_dir) = ray(x, y + DIFFERENTIAL_STEP);
        RayDifferential {
            origin,
            dir,
            dx_origin,
            dx_dir,
            dy_origin,
            dy_dir,
            forward: self.forward,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_looks_forward_and_corners_span_the_fov() {
        let cam = Camera::new(
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::Y,
            90.0,
            200,
            100,
        )
        .unwrap();
        let c = cam.generate_ray(100.0, 50.0, [0.0; 2]);
        assert!((c.dir - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
        // Top edge at 45° up; right edge at atan(2) (aspect 2, tan 45° = 1).
        let top = cam.generate_ray(100.0, 0.0, [0.0; 2]).dir;
        assert!((top.y / -top.z - 1.0).abs() < 1e-12);
        let right = cam.generate_ray(200.0, 50.0, [0.0; 2]).dir;
        assert!((right.x / -right.z - 2.0).abs() < 1e-12);
        // Differentials: DIFFERENTIAL_STEP pixels right/down.
        let e = DIFFERENTIAL_STEP;
        assert!((c.dx_dir.x / -c.dx_dir.z - e * 2.0 * 2.0 / 200.0).abs() < 1e-12);
        assert!((c.dy_dir.y / -c.dy_dir.z + e * 2.0 / 100.0).abs() < 1e-12);
    }

    #[test]
    fn thin_lens_rays_meet_on_the_focus_plane() {
        let cam = Camera::new(
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::Y,
            60.0,
            64,
            48,
        )
        .unwrap()
        .with_thin_lens(0.1, 3.0)
        .unwrap();
        let a = cam.generate_ray(10.0, 20.0, [0.0, 0.0]);
        let b = cam.generate_ray(10.0, 20.0, [0.9, 0.3]);
        let at = |r: &RayDifferential| r.origin + r.dir * ((-3.0 - r.origin.z) / r.dir.z);
        assert!((at(&a) - at(&b)).length() < 1e-9);
        assert!((a.origin - b.origin).length() > 0.01);
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = Camera::new(DVec3::ZERO, DVec3::ZERO, DVec3::Y, 60.0, 4, 4).unwrap_err();
        assert!(e.contains("look_at"), "{e}");
        let e = Camera::new(DVec3::ZERO, DVec3::Y, DVec3::Y, 60.0, 4, 4).unwrap_err();
        assert!(e.contains("up"), "{e}");
        let e = Camera::new(DVec3::ZERO, DVec3::X, DVec3::Y, 0.0, 4, 4).unwrap_err();
        assert!(e.contains("fov"), "{e}");
    }
}
