//! How the half vector turns across a pixel (docs/design.md §8.2): the view direction and,
//! for a light at a finite distance, the light direction change as a pixel's rays land at
//! different points of the surface, so the half vector's disk coordinates `s = (h.x, h.y)`
//! change across the footprint. To first order `s(x) = s₀ + H (x − c)` with
//! `H = ∂s/∂x` in disk units per texel; the P-NDF takes it as the footprint's
//! [`crate::ndf::Footprint::half_vector_gradient`].

use glam::{DMat2, DVec2, DVec3};

/// How a pixel's rays move across it, per unit of some 2-D film parameter `z` (pixels, or
/// the footprint's standard offsets), all in the shading frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelMotion {
    /// `∂x/∂z`: the texel-space position per unit of `z` (columns: per `z.x`, per `z.y`).
    pub texels: DMat2,
    /// `∂p/∂z`: the shading point's motion (world units) per unit of `z.x` and of `z.y`.
    pub points: [DVec3; 2],
    /// `∂wo/∂z`: the unit direction towards the viewer, its change per unit of `z.x` and
    /// of `z.y`.
    pub views: [DVec3; 2],
}

impl PixelMotion {
    /// `H = ∂s/∂x` (disk units per texel; columns `∂s/∂x`, `∂s/∂y`) for unit directions `wo`
    /// (towards the viewer) and `wi` (towards a light at `light_distance` world units; an
    /// infinite distance: a directional light, or a direction with no light point, turns
    /// only with the view). Zero where it is undefined (`wo + wi` vanishing, a singular
    /// texel map, non-finite input).
    pub fn half_vector_gradient(&self, wo: DVec3, wi: DVec3, light_distance: f64) -> DMat2 {
        let sum = wo + wi;
        let len = sum.length();
        let inv_texels = self.texels.inverse();
        if !(len > 1e-12 && inv_texels.is_finite()) {
            return DMat2::ZERO;
        }
        let h = sum / len;
        // d(unit v) = (I − v vᵀ) dv / |v|; the light direction turns as the point moves:
        // dwi = −(I − wi wiᵀ) dp / d.
        let project = |v: DVec3, d: DVec3| d - v * v.dot(d);
        let light = |dp: DVec3| {
            if light_distance.is_finite() && light_distance > 0.0 {
                -project(wi, dp) / light_distance
            } else {
                DVec3::ZERO
            }
        };
        let ds = |k: usize| {
            let dh = project(h, self.views[k] + light(self.points[k])) / len;
            DVec2::new(dh.x, dh.y)
        };
        let per_z = DMat2::from_cols(ds(0), ds(1));
        let g = per_z * inv_texels;
        if g.is_finite() {
            g
        } else {
            DMat2::ZERO
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pinhole camera above a plane: the analytic gradient against finite differences of
    /// the half vector of rays through neighbouring film points, with a near point light
    /// and with a directional one.
    #[test]
    fn the_gradient_matches_finite_differences_of_neighbouring_rays() {
        // Camera at `eye`, looking at the plane z = 0 (the shading frame: x, y on the plane,
        // texel = world · scale), film point (a, b) → direction forward + a·right + b·up.
        let eye = DVec3::new(-0.3, -1.1, 1.5);
        let target = DVec3::new(0.1, 0.2, 0.0);
        let forward = (target - eye).normalize();
        let right = forward.cross(DVec3::Z).normalize();
        let up = right.cross(forward);
        let pixel = 0.002;
        let scale = 300.0;
        let hit = |a: f64, b: f64| {
            let d = forward + right * (a * pixel) + up * (b * pixel);
            let t = -eye.z / d.z;
            (eye + d * t, -d.normalize())
        };
        let light = DVec3::new(0.6, -0.2, 0.9);
        for distance_kind in [true, false] {
            let wi_at = |p: DVec3| {
                if distance_kind {
                    (light - p).normalize()
                } else {
                    DVec3::new(0.3, 0.1, 1.0).normalize()
                }
            };
            let s_at = |a: f64, b: f64| {
                let (p, wo) = hit(a, b);
                let h = (wo + wi_at(p)).normalize();
                (DVec2::new(p.x, p.y) * scale, DVec2::new(h.x, h.y))
            };
            let e = 1e-3;
            let (p0, wo0) = hit(0.0, 0.0);
            let (pa, woa) = hit(e, 0.0);
            let (pb, wob) = hit(0.0, e);
            let motion = PixelMotion {
                texels: DMat2::from_cols(
                    DVec2::new(pa.x - p0.x, pa.y - p0.y) * (scale / e),
                    DVec2::new(pb.x - p0.x, pb.y - p0.y) * (scale / e),
                ),
                points: [(pa - p0) / e, (pb - p0) / e],
                views: [(woa - wo0) / e, (wob - wo0) / e],
            };
            let distance = if distance_kind {
                (light - p0).length()
            } else {
                f64::INFINITY
            };
            let g = motion.half_vector_gradient(wo0, wi_at(p0), distance);
            // Finite differences in texel space through a 2×2 solve.
            let (x0, s0) = s_at(0.0, 0.0);
            let (xa, sa) = s_at(e, 0.0);
            let (xb, sb) = s_at(0.0, e);
            let dx = DMat2::from_cols(xa - x0, xb - x0);
            let ds = DMat2::from_cols(sa - s0, sb - s0);
            let want = ds * dx.inverse();
            let err = (g - want)
                .x_axis
                .abs()
                .max((g - want).y_axis.abs())
                .max_element();
            let size = want.x_axis.abs().max(want.y_axis.abs()).max_element();
            assert!(size > 0.0 && err <= 1e-3 * size, "{g:?} vs {want:?}");
        }
    }
}
