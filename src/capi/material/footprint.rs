//! Pixel footprints as C callers give them (`GlintsFootprint`, in texels or uv, and for the
//! `_turning` calls the half vector's gradient across it), and their conversion to the
//! texel-space footprint a material queries.

use super::super::arguments::within;
use super::super::error::{nums, Failure};
use super::super::handle::{borrow, slice};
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
                let j = self.uv_to_texel();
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

/// The half vector's gradient a query takes: none for the calls without `_turning` (the
/// constant half vector), or the caller's 4 doubles `[∂s/∂x, ∂t/∂x, ∂s/∂y, ∂t/∂y]` (disk
/// units per unit of the footprint's space).
#[derive(Clone, Copy)]
pub(super) enum Gradient<T> {
    Constant,
    Turning(T),
}

/// A query's footprint arguments as the caller passed them: the footprint and its gradient.
#[derive(Clone, Copy)]
pub(super) struct FootprintArgs<'a> {
    footprint: &'a GlintsFootprint,
    gradient: Gradient<&'a [f64; 4]>,
}

/// The C name of a single call's gradient argument.
const GRADIENT: &str = "half_vector_gradient";

impl<'a> FootprintArgs<'a> {
    /// Borrows `footprint` and, for a `_turning` call, the gradient at `gradient`; only null
    /// and alignment are checked here (named `footprint`, `half_vector_gradient`), the values
    /// by [`GlintsMaterial::query_footprint`].
    ///
    /// # Safety
    /// Each pointer is null or readable for the call: `footprint` one struct, `gradient` 4
    /// doubles.
    pub(super) unsafe fn borrow(
        footprint: *const GlintsFootprint,
        gradient: Gradient<*const f64>,
    ) -> Result<Self, Failure> {
        // SAFETY: the caller's contract.
        let footprint = unsafe { borrow(footprint, "footprint") }?;
        let gradient = match gradient {
            Gradient::Constant => Gradient::Constant,
            // SAFETY: the caller's contract.
            Gradient::Turning(g) => Gradient::Turning(unsafe { borrow(g.cast(), GRADIENT) }?),
        };
        Ok(FootprintArgs {
            footprint,
            gradient,
        })
    }

    /// The arguments of query `i` of a batch: its `footprint` and, for a `_turning` batch,
    /// `gradients[i]`.
    pub(super) fn of_batch(
        footprint: &'a GlintsFootprint,
        gradients: Gradient<&'a [[f64; 4]]>,
        i: usize,
    ) -> Self {
        FootprintArgs {
            footprint,
            gradient: match gradients {
                Gradient::Constant => Gradient::Constant,
                Gradient::Turning(g) => Gradient::Turning(&g[i]),
            },
        }
    }
}

/// A `_turning` batch's `count` gradients at `gradients` (named `half_vector_gradients`; null
/// only when `count` is 0), or none for a constant batch.
///
/// # Safety
/// A non-null `gradients` is readable for `4·count` doubles for the call.
pub(super) unsafe fn batch_gradients<'a>(
    gradients: Gradient<*const f64>,
    count: usize,
) -> Result<Gradient<&'a [[f64; 4]]>, Failure> {
    Ok(match gradients {
        Gradient::Constant => Gradient::Constant,
        // SAFETY: the caller's contract; `[f64; 4]` is 4 doubles.
        Gradient::Turning(g) => {
            Gradient::Turning(unsafe { slice(g.cast(), count, "half_vector_gradients") }?)
        }
    })
}

impl GlintsMaterial {
    /// Texels per unit of `(u, v)`: what a `GLINTS_SPACE_UV` footprint's covariance and
    /// gradient are converted with.
    fn uv_to_texel(&self) -> DMat2 {
        self.conductor().uv_to_texel()
    }

    /// The texel-space footprint of a single query's arguments, its gradient converted as
    /// the covariance is (`H_texel = H_uv · J⁻¹` for `J` = [`Self::uv_to_texel`]). Messages
    /// name the argument (`footprint: …`, `half_vector_gradient: …`).
    pub(super) fn query_footprint(&self, args: FootprintArgs) -> Result<Footprint, Failure> {
        self.footprint_named(args, within("footprint"), within(GRADIENT))
    }

    /// [`Self::query_footprint`] for query `i` of a batch: messages name
    /// `queries[i].footprint` and `half_vector_gradients[i]` (formatted only on failure).
    pub(super) fn batch_footprint(
        &self,
        args: FootprintArgs,
        i: usize,
    ) -> Result<Footprint, Failure> {
        self.footprint_named(
            args,
            |e| within(&format!("queries[{i}].footprint"))(e),
            |e| within(&format!("half_vector_gradients[{i}]"))(e),
        )
    }

    fn footprint_named(
        &self,
        args: FootprintArgs,
        footprint_name: impl FnOnce(Failure) -> Failure,
        gradient_name: impl FnOnce(Failure) -> Failure,
    ) -> Result<Footprint, Failure> {
        let footprint = self.footprint(args.footprint).map_err(footprint_name)?;
        match args.gradient {
            Gradient::Constant => Ok(footprint),
            Gradient::Turning(g) => self
                .turned(args.footprint.space, footprint, g)
                .map_err(gradient_name),
        }
    }

    /// `footprint` (already in texels) with the gradient `g` given in `space`; a zero
    /// gradient leaves it as it is, bit for bit.
    fn turned(&self, space: u32, footprint: Footprint, g: &[f64; 4]) -> Result<Footprint, Failure> {
        if !g.iter().all(|x| x.is_finite()) {
            return Err(Failure::invalid(format!("{} is not finite", nums(g))));
        }
        let h = DMat2::from_cols_array(g);
        if h == DMat2::ZERO {
            return Ok(footprint);
        }
        let h = if space == GlintsSpace::Uv as u32 {
            h * self.uv_to_texel().inverse()
        } else {
            h
        };
        footprint.with_half_vector_gradient(h).map_err(|_| {
            Failure::invalid(format!(
                "{} overflows in texels (disk units per texel: {})",
                nums(g),
                nums(&h.to_cols_array())
            ))
        })
    }
}
