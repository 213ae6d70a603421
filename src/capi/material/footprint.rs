//! Pixel footprints as C callers give them (`GlintsFootprint`, in texels or uv), and their
//! conversion to the texel-space footprint a material queries.

use super::super::error::Failure;
use super::glints_material::GlintsMaterial;
use crate::ndf::Footprint;
use glam::{DMat2, DVec2};

/// The coordinate space of a `GlintsFootprint`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsSpace {
    /// Texel units: `x ∈ [0, W)` along columns, `y ∈ [0, H)` along rows counted from the
    /// top row as stored; covariance in texels².
    Texels = 0,
    /// Texture coordinates: `u ∈ [0, 1)` left to right, `v ∈ [0, 1)` bottom to top (v = 0 is
    /// the bottom row of the image), so `x = u·W`, `y = (1 − v)·H`; covariance in uv².
    Uv = 1,
}

/// A pixel footprint on the normal map: a normalised 2-D Gaussian with centre `center` and
/// symmetric positive-definite covariance `[[cov[0], cov[1]], [cov[1], cov[2]]]`
/// (`xx`, `xy`, `yy`), in the space `space` says.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct GlintsFootprint {
    /// Centre `(x, y)` or `(u, v)`.
    pub center: [f64; 2],
    /// Covariance entries `xx`, `xy`, `yy` (texels² or uv²).
    pub cov: [f64; 3],
    /// A `GlintsSpace` value.
    pub space: u32,
}

impl GlintsMaterial {
    /// The footprint in texel space.
    /// Failure messages name the field, not the argument; callers prefix it with [`within`].
    pub(super) fn footprint(&self, fp: &GlintsFootprint) -> Result<Footprint, Failure> {
        let [xx, xy, yy] = fp.cov;
        let (center, cov) = match fp.space {
            0 => (DVec2::from(fp.center), [xx, xy, yy]),
            1 => {
                let j = self.conductor().uv_to_texel();
                let uv_cov = DMat2::from_cols(DVec2::new(xx, xy), DVec2::new(xy, yy));
                let c = j * uv_cov * j.transpose();
                (
                    self.conductor().texel_position(DVec2::from(fp.center)),
                    [c.x_axis.x, 0.5 * (c.x_axis.y + c.y_axis.x), c.y_axis.y],
                )
            }
            v => {
                return Err(Failure::invalid(format!(
                    "space = {v} is not a GlintsSpace (0 texels, 1 uv)"
                )))
            }
        };
        let cov = DMat2::from_cols(DVec2::new(cov[0], cov[1]), DVec2::new(cov[1], cov[2]));
        Footprint::new(center, cov).map_err(|e| {
            Failure::invalid(format!(
                "{e} (center = {:?}, cov = {:?})",
                fp.center, fp.cov
            ))
        })
    }
}
