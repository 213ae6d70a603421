//! The pixel footprint in texel space (docs/design.md §2.4): the Gaussian
//! `G_p(x) = N(x; c, Σ)` of the positions a pixel sees, and how the half vector turns across
//! it.

use glam::{DMat2, DVec2};
use std::fmt;

/// A pixel's footprint: the normalised 2-D Gaussian over texel space it sees, centre `c`
/// (texels) and symmetric positive-definite covariance `Σ` (texels²), and the half vector's
/// gradient `H` across it, so that the P-NDF's target at `x` is `h₀ + H (x − c)`
/// ([`Footprint::half_vector_gradient`]; zero unless set: the constant half vector).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    center: DVec2,
    cov: DMat2,
    half_vector_gradient: DMat2,
}

/// Principal axes of a symmetric positive semi-definite 2×2 matrix (a covariance).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrincipalAxes {
    /// Unit direction of the major axis.
    pub major: DVec2,
    /// Variance along the major axis (the larger eigenvalue).
    pub var_major: f64,
    /// Variance along the minor axis, `≥ 0`; taken from the determinant so it keeps its
    /// precision for extreme anisotropy.
    pub var_minor: f64,
}

impl PrincipalAxes {
    /// The axes of `cov` (only its symmetric part `a = xx`, `b = xy`, `d = yy` is read).
    pub fn of(cov: DMat2) -> Self {
        let (a, b, d) = (cov.x_axis.x, cov.x_axis.y, cov.y_axis.y);
        let mean = 0.5 * (a + d);
        let disc = (0.25 * (a - d) * (a - d) + b * b).sqrt();
        let (l1, l2) = (mean + disc, (mean - disc).max(0.0));
        let major = if b.abs() > 1e-300 * (a.abs() + d.abs()) {
            DVec2::new(l1 - d, b).normalize()
        } else if a >= d {
            DVec2::X
        } else {
            DVec2::Y
        };
        let var_minor = if l1 > 0.0 {
            ((a * d - b * b) / l1).max(l2)
        } else {
            l2
        };
        PrincipalAxes {
            major,
            var_major: l1,
            var_minor,
        }
    }
}

/// Why a footprint is not usable.
#[derive(Debug, Clone, PartialEq)]
pub enum FootprintError {
    /// The centre has a non-finite component.
    NonFiniteCenter,
    /// The covariance is not finite, not symmetric, or not positive definite with a finite
    /// determinant.
    NotPositiveDefinite,
    /// The half vector's gradient has a non-finite entry.
    NonFiniteGradient,
}

impl fmt::Display for FootprintError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FootprintError::NonFiniteCenter => write!(f, "footprint centre is not finite"),
            FootprintError::NotPositiveDefinite => write!(
                f,
                "footprint covariance must be finite, symmetric and positive definite with a \
                 finite determinant"
            ),
            FootprintError::NonFiniteGradient => {
                write!(f, "footprint half-vector gradient is not finite")
            }
        }
    }
}

impl std::error::Error for FootprintError {}

impl Footprint {
    /// A footprint with centre `center` (texels) and covariance `cov` (texels²).
    pub fn new(center: DVec2, cov: DMat2) -> Result<Self, FootprintError> {
        if !center.is_finite() {
            return Err(FootprintError::NonFiniteCenter);
        }
        let (a, b, c, d) = (cov.x_axis.x, cov.y_axis.x, cov.x_axis.y, cov.y_axis.y);
        let finite = [a, b, c, d].iter().all(|v| v.is_finite());
        let sym = (b - c).abs() <= 1e-12 * (a.abs() + d.abs()).max(f64::MIN_POSITIVE);
        // The determinant must be a positive, finite f64 (an overflowing one is NaN, which
        // every comparison would let through, and its region would never end).
        let det = a * d - b * c;
        if !finite || !sym || a <= 0.0 || d <= 0.0 || !(det > 0.0 && det.is_finite()) {
            return Err(FootprintError::NotPositiveDefinite);
        }
        let off = 0.5 * (b + c);
        Ok(Footprint {
            center,
            cov: DMat2::from_cols(DVec2::new(a, off), DVec2::new(off, d)),
            half_vector_gradient: DMat2::ZERO,
        })
    }

    /// This footprint with the half vector's gradient `h`: `∂h/∂x`, `∂h/∂y` as its columns,
    /// `h` the half vector's tangent-space `(x, y)` (disk units) and `x`, `y` texels.
    pub fn with_half_vector_gradient(self, h: DMat2) -> Result<Self, FootprintError> {
        if !h.is_finite() {
            return Err(FootprintError::NonFiniteGradient);
        }
        Ok(Footprint {
            half_vector_gradient: h,
            ..self
        })
    }

    /// This footprint with covariance `cov` instead (same centre and gradient).
    pub fn with_cov(&self, cov: DMat2) -> Result<Self, FootprintError> {
        Ok(Footprint {
            half_vector_gradient: self.half_vector_gradient,
            ..Footprint::new(self.center, cov)?
        })
    }

    /// An isotropic footprint of standard deviation `sigma` texels.
    pub fn isotropic(center: DVec2, sigma: f64) -> Result<Self, FootprintError> {
        Self::new(center, DMat2::from_diagonal(DVec2::splat(sigma * sigma)))
    }

    /// `R diag(sx², sy²) Rᵀ` with `R` the rotation by `angle_deg` degrees in (x, y) texel
    /// coordinates; `sx`, `sy` in texels.
    pub fn rotated(
        center: DVec2,
        sx: f64,
        sy: f64,
        angle_deg: f64,
    ) -> Result<Self, FootprintError> {
        let (sin, cos) = angle_deg.to_radians().sin_cos();
        let r = DMat2::from_cols(DVec2::new(cos, sin), DVec2::new(-sin, cos));
        let d = DMat2::from_diagonal(DVec2::new(sx * sx, sy * sy));
        Self::new(center, r * d * r.transpose())
    }

    /// Centre in texels.
    pub fn center(&self) -> DVec2 {
        self.center
    }

    /// Covariance in texels² (symmetric).
    pub fn cov(&self) -> DMat2 {
        self.cov
    }

    /// The half vector's gradient `H` across the footprint (disk units per texel; columns
    /// `∂h/∂x`, `∂h/∂y`; zero: the half vector is constant over the footprint).
    pub fn half_vector_gradient(&self) -> DMat2 {
        self.half_vector_gradient
    }

    /// The covariance's principal axes.
    pub fn principal_axes(&self) -> PrincipalAxes {
        PrincipalAxes::of(self.cov)
    }

    /// Half-widths of the axis-aligned box `c ± κ·√diag Σ` (texels).
    pub fn box_half_extent(&self, kappa: f64) -> DVec2 {
        DVec2::new(self.cov.x_axis.x.sqrt(), self.cov.y_axis.y.sqrt()) * kappa
    }
}
