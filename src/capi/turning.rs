//! How the half vector turns across a pixel, for C hosts: `GlintsPixelMotion` (how a pixel's
//! rays move, from the host's ray differentials) and `glints_half_vector_gradient`, which
//! turns it into the gradient the `_turning` queries take, by the renderer's own
//! [`PixelMotion::half_vector_gradient`].

use super::arguments::{member, unit, within};
use super::error::{guard, num, nums, Failure, GlintsError};
use super::handle::{borrow, check_out, read_desc, slice_mut, write_out};
use crate::bsdf::PixelMotion;
use glam::{DMat2, DVec2, DVec3};

/// How a pixel's rays move from one pixel to the next, in x and in y (per pixel step): what
/// `glints_half_vector_gradient` needs. Fill with `glints_pixel_motion_default` (all zero:
/// no motion, a zero gradient), then set every field from the host's ray differentials:
/// with pbrt's names, `footprint_dx = (dudx, dvdx)` (for a `GLINTS_SPACE_UV` footprint;
/// times the texels per uv for `GLINTS_SPACE_TEXELS`), `point_dx` = `dpdx` and `view_dx` =
/// the change of the unit direction towards the viewer between the main ray and the
/// auxiliary ray through the next pixel in x, `−normalize(rxDirection) − wo`; likewise
/// for y. Vectors are in the tangent frame of the queries (x along +u, y along +v, z the
/// shading normal): `(v·T, v·B, v·N)` for a world vector `v`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlintsPixelMotion {
    /// `sizeof(GlintsPixelMotion)`, set by `glints_pixel_motion_default`; a smaller size is
    /// refused, a larger one (newer header) accepted only if its extra bytes are zero (see
    /// the conventions).
    pub struct_size: u32,
    /// The footprint centre's change per pixel step in x: `(∂u/∂x, ∂v/∂x)` in uv per pixel,
    /// or `(∂x/∂x, ∂y/∂x)` in texels per pixel, the space of the footprint the gradient is
    /// passed with (the gradient comes out per unit of this space).
    pub footprint_dx: [f64; 2],
    /// The same per pixel step in y.
    pub footprint_dy: [f64; 2],
    /// The shading point's motion per pixel step in x, world units, tangent frame (`dpdx`).
    pub point_dx: [f64; 3],
    /// The same per pixel step in y (`dpdy`).
    pub point_dy: [f64; 3],
    /// The change of the unit direction towards the viewer per pixel step in x, tangent
    /// frame (perpendicular to `wo` to first order).
    pub view_dx: [f64; 3],
    /// The same per pixel step in y.
    pub view_dy: [f64; 3],
}

impl Default for GlintsPixelMotion {
    fn default() -> Self {
        GlintsPixelMotion {
            struct_size: std::mem::size_of::<GlintsPixelMotion>() as u32,
            footprint_dx: [0.0; 2],
            footprint_dy: [0.0; 2],
            point_dx: [0.0; 3],
            point_dy: [0.0; 3],
            view_dx: [0.0; 3],
            view_dy: [0.0; 3],
        }
    }
}

/// The entries of `v` (a field of the motion) if all are finite. Messages name the field.
fn finite<const N: usize>(v: [f64; N], field: &str) -> Result<[f64; N], Failure> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(Failure::invalid(format!(
            "{field} = {} is not finite",
            nums(&v)
        )))
    }
}

impl GlintsPixelMotion {
    /// The renderer's [`PixelMotion`] of these fields, each checked finite (messages name
    /// the field). The footprint-space Jacobian is used as the motion's `texels` in
    /// whatever space it is given: `H = ∂s/∂z · (∂x/∂z)⁻¹` comes out per unit of that space
    /// (for uv, `H_uv = H_texel · J`, which the footprint's conversion inverts).
    fn motion(&self) -> Result<PixelMotion, Failure> {
        let v2 = |v: [f64; 2], field| finite(v, field).map(DVec2::from_array);
        let v3 = |v: [f64; 3], field| finite(v, field).map(DVec3::from_array);
        Ok(PixelMotion {
            texels: DMat2::from_cols(
                v2(self.footprint_dx, "footprint_dx")?,
                v2(self.footprint_dy, "footprint_dy")?,
            ),
            points: [
                v3(self.point_dx, "point_dx")?,
                v3(self.point_dy, "point_dy")?,
            ],
            views: [v3(self.view_dx, "view_dx")?, v3(self.view_dy, "view_dy")?],
        })
    }
}

/// Fills `out_motion` with the defaults: `struct_size` set, every other field zero (no
/// motion: its gradient is zero, the constant half vector).
///
/// `out_motion`: borrowed, written.
#[no_mangle]
pub unsafe extern "C" fn glints_pixel_motion_default(
    out_motion: *mut GlintsPixelMotion,
) -> GlintsError {
    guard("glints_pixel_motion_default", || {
        check_out(out_motion, "out_motion")?;
        // SAFETY: checked non-null; the caller passes a writable struct.
        unsafe { write_out(out_motion, GlintsPixelMotion::default()) };
        Ok(())
    })
}

/// The half vector's gradient across a pixel's footprint, for the `_turning` queries: how
/// the disk coordinates `(s, t)` of the half vector of `wo` and `wi` change across the
/// footprint as the pixel's rays move (`motion`): the view direction turns, and so does the
/// direction to a light at `light_distance` as the shading point moves. Writes
/// `[∂s/∂x, ∂t/∂x, ∂s/∂y, ∂t/∂y]` to `out_gradient`, per unit of the space
/// `motion->footprint_dx` is given in (texels, or uv): pass it with a footprint in that
/// space. The same computation as glints' own renderer makes per light. Zero where it is
/// undefined: `wo + wi` vanishing, or a singular `footprint_dx`, `footprint_dy` (e.g. the
/// defaults). Allocation-free; any thread.
///
/// `wo`, `wi`: towards the viewer and towards the light, tangent frame, any nonzero length
/// (glints normalises them). `light_distance`: from the shading point to the light, world
/// units (as `motion->point_dx`), > 0; `INFINITY` for a directional light, an environment,
/// or a direction with no light point (a BRDF sample's).
///
/// `motion`: borrowed. `wo`, `wi`: borrowed, 3 doubles each. `out_gradient`: borrowed, 4
/// doubles, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_half_vector_gradient(
    motion: *const GlintsPixelMotion,
    wo: *const f64,
    wi: *const f64,
    light_distance: f64,
    out_gradient: *mut f64,
) -> GlintsError {
    guard("glints_half_vector_gradient", || {
        // SAFETY: each pointer is null or valid for the call (contract above).
        let (motion, wo, wi, out) = unsafe {
            (
                read_desc(motion, "motion", "glints_pixel_motion_default")?,
                borrow(wo.cast::<[f64; 3]>(), "wo")?,
                borrow(wi.cast::<[f64; 3]>(), "wi")?,
                slice_mut(out_gradient, 4, "out_gradient")?,
            )
        };
        let motion = motion.motion().map_err(member("motion->"))?;
        let wo = unit(wo).map_err(within("wo"))?;
        let wi = unit(wi).map_err(within("wi"))?;
        if light_distance.is_nan() || light_distance <= 0.0 {
            return Err(Failure::invalid(format!(
                "light_distance = {} must be > 0 (INFINITY for a light with no point)",
                num(light_distance)
            )));
        }
        let h = motion.half_vector_gradient(wo, wi, light_distance);
        out.copy_from_slice(&h.to_cols_array());
        Ok(())
    })
}
