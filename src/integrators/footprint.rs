//! The pixel footprint of a hit in texel space, from ray differentials (docs/design.md §8.2).
//!
//! The auxiliary rays are intersected with the tangent plane at the hit; their offsets from
//! the main ray's intersection, over the rays' film step, give ∂p/∂x and ∂p/∂y (world units
//! per pixel). The hit triangle's UVs give ∂p/∂u and ∂p/∂v; a least
//! squares solve (as pbrt does) turns the two into ∂(u,v)/∂(x,y). The material's UV-to-texel
//! Jacobian (map size, tiling or UV transform) gives `Juv` in texels per pixel, and the
//! footprint covariance is
//! `Σ = σf² · Juv Juvᵀ`, `σf` the pixel filter's standard deviation in pixels.

use crate::bsdf::FilmProjection;
use crate::ndf::Footprint;
use crate::scene::camera::{RayDifferential, DIFFERENTIAL_STEP};
use glam::{DMat2, DVec2, DVec3};

/// ∂p/∂u and ∂p/∂v of a triangle with vertex positions `p` and UVs `uv`, or `None` when
/// the UVs are degenerate (zero or non-finite UV area).
pub fn triangle_uv_tangents(p: [DVec3; 3], uv: [DVec2; 3]) -> Option<(DVec3, DVec3)> {
    let (duv02, duv12) = (uv[0] - uv[2], uv[1] - uv[2]);
    let (dp02, dp12) = (p[0] - p[2], p[1] - p[2]);
    let det = duv02.x * duv12.y - duv02.y * duv12.x;
    let scale = duv02.length_squared().max(duv12.length_squared());
    if !det.is_finite() || det.abs() <= 1e-12 * scale {
        return None;
    }
    let inv = 1.0 / det;
    let dpdu = (duv12.y * dp02 - duv02.y * dp12) * inv;
    let dpdv = (duv02.x * dp12 - duv12.x * dp02) * inv;
    (dpdu.is_finite() && dpdv.is_finite()).then_some((dpdu, dpdv))
}

/// Position and UV derivatives per pixel at a hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceDifferentials {
    /// ∂p/∂x, ∂p/∂y: world units per pixel (zero when an auxiliary ray misses the plane).
    pub dpdx: DVec3,
    pub dpdy: DVec3,
    /// ∂(u, v)/∂x and ∂(u, v)/∂y: UV units per pixel (zero for degenerate UVs).
    pub duv_dx: DVec2,
    pub duv_dy: DVec2,
}

/// Intersects `ray` and its auxiliary rays with the plane through `p` with normal `n` and
/// solves for the UV derivatives given the surface's `(∂p/∂u, ∂p/∂v)` (`None`: degenerate
/// UVs, UV derivatives zero). The auxiliary rays are [`DIFFERENTIAL_STEP`] pixels away.
pub fn surface_differentials(
    p: DVec3,
    n: DVec3,
    ray: &RayDifferential,
    tangents: Option<(DVec3, DVec3)>,
) -> SurfaceDifferentials {
    let on_plane = |o: DVec3, d: DVec3| -> Option<DVec3> {
        let q = o + d * (n.dot(p - o) / n.dot(d));
        q.is_finite().then_some(q)
    };
    // From the main ray's own plane point (not the f32 hit), so the small step's offsets
    // keep their precision.
    let base = on_plane(ray.origin, ray.dir);
    let offset = |o: DVec3, d: DVec3| -> DVec3 {
        match (base, on_plane(o, d)) {
            (Some(q0), Some(q)) => (q - q0) / DIFFERENTIAL_STEP,
            _ => DVec3::ZERO,
        }
    };
    let dpdx = offset(ray.dx_origin, ray.dx_dir);
    let dpdy = offset(ray.dy_origin, ray.dy_dir);
    let (duv_dx, duv_dy) = match tangents {
        Some((dpdu, dpdv)) => {
            let ata = DMat2::from_cols(
                DVec2::new(dpdu.dot(dpdu), dpdu.dot(dpdv)),
                DVec2::new(dpdu.dot(dpdv), dpdv.dot(dpdv)),
            );
            let det = ata.determinant();
            if det.abs() > 1e-20 * (ata.x_axis.x * ata.y_axis.y) && det.is_finite() {
                let inv = ata.inverse();
                let solve = |dp: DVec3| inv * DVec2::new(dpdu.dot(dp), dpdv.dot(dp));
                (solve(dpdx), solve(dpdy))
            } else {
                (DVec2::ZERO, DVec2::ZERO)
            }
        }
        None => (DVec2::ZERO, DVec2::ZERO),
    };
    let finite = |v: DVec2| if v.is_finite() { v } else { DVec2::ZERO };
    SurfaceDifferentials {
        dpdx,
        dpdy,
        duv_dx: finite(duv_dx),
        duv_dy: finite(duv_dy),
    }
}

/// `Juv` in texels per pixel: columns are the texel-space motion per pixel step in `x` and
/// in `y`, given `uv_to_texel`, the texels per unit of `(u, v)` (for a tiling,
/// `diag(W·tu, −H·tv)`: texel `y` counts down from `v = 1`).
pub fn texel_jacobian(diff: &SurfaceDifferentials, uv_to_texel: DMat2) -> DMat2 {
    uv_to_texel * DMat2::from_cols(diff.duv_dx, diff.duv_dy)
}

/// Where film offsets around `ray` land on the plane through its hit `p` with unit normal
/// `n` ([`FilmProjection`]), for a footprint carrying `sigma_f` pixels of the filter with
/// texels per pixel `juv` and world units per pixel `dp` (the auxiliary rays' secants, as
/// [`surface_differentials`] gives them); `to_local` turns world directions into the shading
/// frame.
/// Through one lens point the scaled directions `g = d / (d·forward)` are affine in the film
/// position, so the auxiliary rays give `g` and its change per pixel exactly, and the ray
/// through the offset `(a, b)` meets the plane at `p + (a ∂p/∂x + b ∂p/∂y) / (1 + a kx + b ky)`
/// with `k = (n·∂g/∂x, n·∂g/∂y) / n·g` (`juv` being the auxiliary rays' secant, it is
/// scaled back to the derivative at the ray). `None` when the ray runs along the plane.
pub fn film_projection(
    n: DVec3,
    ray: &RayDifferential,
    juv: DMat2,
    dp: [DVec3; 2],
    sigma_f: f64,
    to_local: impl Fn(DVec3) -> DVec3,
) -> Option<FilmProjection> {
    let scaled = |d: DVec3| d / d.dot(ray.forward);
    let g = scaled(ray.dir);
    let gx = (scaled(ray.dx_dir) - g) / DIFFERENTIAL_STEP;
    let gy = (scaled(ray.dy_dir) - g) / DIFFERENTIAL_STEP;
    let depth = n.dot(g);
    let k = DVec2::new(n.dot(gx), n.dot(gy)) / depth;
    // `juv` is the secant over the auxiliary rays' step ε, `∂/∂x / (1 + ε kx)`: undo that.
    let secant = DMat2::from_diagonal(DVec2::ONE + k * DIFFERENTIAL_STEP);
    let film = FilmProjection {
        texels: juv * secant * sigma_f,
        perspective: k * sigma_f,
        view: [to_local(g), to_local(gx * sigma_f), to_local(gy * sigma_f)],
        points: [
            to_local(dp[0] * (secant.x_axis.x * sigma_f)),
            to_local(dp[1] * (secant.y_axis.y * sigma_f)),
        ],
    };
    (depth != 0.0 && k.is_finite() && film.texels.is_finite()).then_some(film)
}

/// Smallest footprint variance kept along any axis (texels²): keeps `Σ` positive definite
/// when the differentials are degenerate (a point footprint, the limit of a far-below-texel
/// pixel).
pub const MIN_FOOTPRINT_VARIANCE: f64 = 1e-8;

/// The footprint `N(c, σf² Juv Juvᵀ)` (plus [`MIN_FOOTPRINT_VARIANCE`]·I) centred at texel
/// position `center`.
pub fn texel_footprint(center: DVec2, juv: DMat2, sigma_f: f64) -> Footprint {
    let cov = juv * juv.transpose() * (sigma_f * sigma_f);
    let cov = cov + DMat2::from_diagonal(DVec2::splat(MIN_FOOTPRINT_VARIANCE));
    let sym = 0.5 * (cov.x_axis.y + cov.y_axis.x);
    let cov = DMat2::from_cols(DVec2::new(cov.x_axis.x, sym), DVec2::new(sym, cov.y_axis.y));
    Footprint::new(center, cov).unwrap_or_else(|_| {
        // Non-finite centre or covariance (overflowing differentials): fall back to a
        // point footprint at a finite centre.
        let c = if center.is_finite() {
            center
        } else {
            DVec2::ZERO
        };
        Footprint::isotropic(c, MIN_FOOTPRINT_VARIANCE.sqrt()).expect("finite point footprint")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangents_of_a_sheared_triangle() {
        let p = [
            DVec3::ZERO,
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(1.0, 3.0, 0.0),
        ];
        let uv = [DVec2::ZERO, DVec2::new(1.0, 0.0), DVec2::new(0.0, 1.0)];
        let (dpdu, dpdv) = triangle_uv_tangents(p, uv).unwrap();
        assert!((dpdu - DVec3::new(2.0, 0.0, 0.0)).length() < 1e-12);
        assert!((dpdv - DVec3::new(1.0, 3.0, 0.0)).length() < 1e-12);
        let flat = [DVec2::ZERO, DVec2::new(1.0, 1.0), DVec2::new(2.0, 2.0)];
        assert!(triangle_uv_tangents(p, flat).is_none());
    }

    #[test]
    fn degenerate_inputs_give_a_valid_point_footprint() {
        let ray = RayDifferential {
            origin: DVec3::new(0.0, 0.0, 1.0),
            dir: DVec3::NEG_Z,
            dx_origin: DVec3::new(0.0, 0.0, 1.0),
            dx_dir: DVec3::X, // parallel to the plane: misses it
            dy_origin: DVec3::new(0.0, 0.0, 1.0),
            dy_dir: DVec3::new(0.0, 0.01, -1.0).normalize(),
            forward: DVec3::NEG_Z,
        };
        let d = surface_differentials(DVec3::ZERO, DVec3::Z, &ray, None);
        assert_eq!(d.duv_dx, DVec2::ZERO);
        let f = texel_footprint(
            DVec2::new(3.0, 4.0),
            texel_jacobian(&d, DMat2::from_diagonal(DVec2::new(512.0, -512.0))),
            0.5,
        );
        assert!(f.cov().determinant() > 0.0);
        let f = texel_footprint(
            DVec2::NAN,
            DMat2::from_diagonal(DVec2::splat(f64::INFINITY)),
            0.5,
        );
        assert!(f.center().is_finite() && f.cov().determinant() > 0.0);
    }
}
