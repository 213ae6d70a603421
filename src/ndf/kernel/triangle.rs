//! One triangle's share of the P-NDF in closed form (docs/design.md §3.1–§3.3): on a triangle the
//! interpolant is affine, `n(y) = J y + b`, so the footprint Gaussian times the roughness
//! Gaussian is one Gaussian in `y`, and its integral over the triangle is a constant times
//! the standard bivariate normal mass of the whitened triangle ([`TriangleMass`]: Owen's T
//! for `exact`). A triangle whose normals span little against `σr` can instead be taken as
//! one moment-matched Gaussian lobe ([`TriangleLobe`]).

use crate::ndf::gauss::bvn_triangle_probability_fast;
use glam::{DMat2, DVec2};
use std::f64::consts::TAU;

/// Per-query constants of the footprint Gaussian.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Gaussian2 {
    /// `Σ`.
    pub(crate) cov: DMat2,
    /// `Σ⁻¹`.
    pub(crate) inv: DMat2,
    /// `adj Σ = det Σ · Σ⁻¹`.
    pub(crate) adj: DMat2,
    /// `det Σ`.
    pub(crate) det: f64,
}

impl Gaussian2 {
    pub(crate) fn new(cov: DMat2) -> Self {
        let det = cov.determinant();
        let adj = DMat2::from_cols(
            DVec2::new(cov.y_axis.y, -cov.x_axis.y),
            DVec2::new(-cov.y_axis.x, cov.x_axis.x),
        );
        Gaussian2 {
            cov,
            inv: adj * (1.0 / det),
            adj,
            det,
        }
    }
}

/// `∫_T N(y; 0, Σ) N(n(y) − s; 0, σr² I) dy` over the triangle with vertices `y` (relative
/// to the footprint centre) and vertex values `n`; `sr2 = σr²`.
#[inline]
pub(crate) fn triangle_integral<K: TriangleMass>(
    y: [DVec2; 3],
    n: [DVec2; 3],
    s: DVec2,
    g: &Gaussian2,
    sr2: f64,
) -> f64 {
    match TrianglePrep::new(y, n, g, sr2) {
        Some(t) => t.integral::<K>(s, g),
        None => 0.0,
    }
}

/// The part of [`triangle_integral`] that does not depend on the evaluation point `s`:
/// the normal field's gradient `J`, `M = σr² I + J Σ Jᵀ` and the whitening of
/// `A = Σ⁻¹ + JᵀJ/σr²`. Computed once per triangle and footprint, it serves every `s`
/// ([`TrianglePrep::integral`] gives bit-for-bit the value [`triangle_integral`] gives).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TrianglePrep {
    y: [DVec2; 3],
    n0: DVec2,
    /// `J y₀`.
    jy0: DVec2,
    /// `adj J`, `Jᵀ`, `adj M`.
    adj_j: DMat2,
    jt: DMat2,
    adj_m: DMat2,
    sr2: f64,
    det_m: f64,
    /// `2π √det M`.
    norm: f64,
    /// Cholesky factor of `A`: `l11, l21, l22`.
    l: [f64; 3],
}

impl TrianglePrep {
    /// `None` for a degenerate or non-finite triangle (whose integral is 0).
    #[inline]
    pub(crate) fn new(y: [DVec2; 3], n: [DVec2; 3], g: &Gaussian2, sr2: f64) -> Option<Self> {
        let e1 = y[1] - y[0];
        let e2 = y[2] - y[0];
        let det_e = e1.perp_dot(e2);
        if det_e == 0.0 || !det_e.is_finite() {
            return None;
        }
        // J = [n1−n0, n2−n0] · [e1, e2]⁻¹.
        let dn = DMat2::from_cols(n[1] - n[0], n[2] - n[0]);
        let e_inv =
            DMat2::from_cols(DVec2::new(e2.y, -e1.y), DVec2::new(-e2.x, e1.x)) * (1.0 / det_e);
        let j = dn * e_inv;
        // M = σr² I + J Σ Jᵀ; det M = σr⁴ + σr² tr(JΣJᵀ) + det(J)² det Σ (no cancellation).
        let jsjt = j * g.cov * j.transpose();
        let det_j = j.determinant();
        let det_m = sr2 * sr2 + sr2 * (jsjt.x_axis.x + jsjt.y_axis.y) + det_j * det_j * g.det;
        let adj_j = DMat2::from_cols(
            DVec2::new(j.y_axis.y, -j.x_axis.y),
            DVec2::new(-j.y_axis.x, j.x_axis.x),
        );
        let adj_m = DMat2::from_cols(
            DVec2::new(jsjt.y_axis.y + sr2, -jsjt.x_axis.y),
            DVec2::new(-jsjt.y_axis.x, jsjt.x_axis.x + sr2),
        );
        // A = Σ⁻¹ + JᵀJ/σr² = L Lᵀ.
        let a11 = g.inv.x_axis.x + j.x_axis.length_squared() / sr2;
        let a21 = g.inv.x_axis.y + j.x_axis.dot(j.y_axis) / sr2;
        let det_a = det_m / (g.det * sr2 * sr2);
        let l11 = a11.sqrt();
        let l21 = a21 / l11;
        let l22 = (det_a / a11).sqrt();
        Some(TrianglePrep {
            y,
            n0: n[0],
            jy0: j * y[0],
            adj_j,
            jt: j.transpose(),
            adj_m,
            sr2,
            det_m,
            norm: TAU * det_m.sqrt(),
            l: [l11, l21, l22],
        })
    }

    /// The triangle's integral at the evaluation point `s` (`g`: the footprint Gaussian the
    /// triangle was prepared with).
    #[inline]
    pub(crate) fn integral<K: TriangleMass>(&self, s: DVec2, g: &Gaussian2) -> f64 {
        let sr2 = self.sr2;
        let det_m = self.det_m;
        // e = n(c) − s with n extended affinely.
        let e = self.n0 - s - self.jy0;
        // eᵀ adj(M) e = σr²|e|² + wᵀ adj(Σ) w with w = adj(J) e.
        let w = self.adj_j * e;
        let q0 = (sr2 * e.length_squared() + w.dot(g.adj * w)).max(0.0) / det_m;
        let whole = (-0.5 * q0).exp() / self.norm;
        // Also catches NaN.
        if whole.is_nan() || whole <= 0.0 {
            return 0.0;
        }
        // μ = −Σ Jᵀ M⁻¹ e; z = Lᵀ (y − μ).
        let mu = -(g.cov * (self.jt * (self.adj_m * e))) / det_m;
        let [l11, l21, l22] = self.l;
        let whiten = |p: DVec2| {
            let d = p - mu;
            DVec2::new(l11 * d.x + l21 * d.y, l22 * d.y)
        };
        let y = &self.y;
        let p = K::mass(whiten(y[0]), whiten(y[1]), whiten(y[2]));
        let v = whole * p;
        if v.is_finite() {
            v
        } else {
            0.0
        }
    }
}

/// One triangle's integral as a Gaussian lobe: `|T| · N(ȳ; 0, Σ) · N(s; n̄, C + σr² I)` with
/// `ȳ` its centroid (relative to the footprint centre), `n̄` and `C` the mean and covariance
/// of its normals over it (see
/// [`crate::ndf::exact::TriangleEvaluator::within_tolerance`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TriangleLobe {
    mean: DVec2,
    /// `(C + σr² I)⁻¹`.
    inv: DMat2,
    /// `|T| · N(ȳ; 0, Σ) / (2π √det(C + σr² I))`.
    weight: f64,
}

impl TriangleLobe {
    #[inline]
    pub(crate) fn new(y: [DVec2; 3], n: [DVec2; 3], g: &Gaussian2, sr2: f64) -> Self {
        let area = 0.5 * (y[1] - y[0]).perp_dot(y[2] - y[0]).abs();
        let centroid = (y[0] + y[1] + y[2]) / 3.0;
        let mean = (n[0] + n[1] + n[2]) / 3.0;
        // Covariance of a uniform triangle: (1/12) Σ (vᵢ − n̄)(vᵢ − n̄)ᵀ.
        let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
        for v in n {
            let d = v - mean;
            cxx += d.x * d.x;
            cxy += d.x * d.y;
            cyy += d.y * d.y;
        }
        let (a, b, d) = (cxx / 12.0 + sr2, cxy / 12.0, cyy / 12.0 + sr2);
        let det = a * d - b * b;
        let inv = DMat2::from_cols(DVec2::new(d, -b), DVec2::new(-b, a)) * (1.0 / det);
        let footprint = (-0.5 * centroid.dot(g.inv * centroid)).exp() / (TAU * g.det.sqrt());
        TriangleLobe {
            mean,
            inv,
            weight: area * footprint / (TAU * det.sqrt()),
        }
    }

    #[inline]
    pub(crate) fn at(&self, s: DVec2) -> f64 {
        let d = s - self.mean;
        let v = self.weight * (-0.5 * d.dot(self.inv * d)).exp();
        if v.is_finite() {
            v
        } else {
            0.0
        }
    }
}

/// The standard bivariate normal mass of a (whitened) triangle: the one step in which the
/// triangle-based methods differ (`exact`: Owen's T; `yan14`: the published approximation).
pub trait TriangleMass: Send + Sync + 'static {
    /// The method's name as used on the command line.
    const NAME: &'static str;
    /// `P[Z ∈ triangle(p0, p1, p2)]` for `Z ~ N(0, I)`, in `[0, 1]`.
    fn mass(p0: DVec2, p1: DVec2, p2: DVec2) -> f64;
}

/// Exact triangle mass through Owen's T ([`bvn_triangle_probability_fast`]: the scalar
/// [`crate::ndf::gauss::bvn_triangle_probability`]'s decomposition with a vectorised exponential).
#[derive(Clone, Copy, Debug, Default)]
pub struct OwensT;

impl TriangleMass for OwensT {
    const NAME: &'static str = "exact";
    #[inline]
    fn mass(p0: DVec2, p1: DVec2, p2: DVec2) -> f64 {
        bvn_triangle_probability_fast(p0, p1, p2)
    }
}

/// The triangle's share of the manifold density, the P-NDF's limit as `σr → 0`:
/// `exp(−½ (u − c)ᵀ P (u − c)) / |det J_T|` at the point `u` of triangle `(y, n)` whose normal
/// is `m` (`P` the footprint's precision; times the footprint's normalisation it is the
/// density), or 0 when `m` is outside the triangle's normal image or the triangle is flat (a
/// flat triangle's normals are an atom, with no density away from it).
pub(crate) fn manifold_density(y: [DVec2; 3], n: [DVec2; 3], m: DVec2, c: DVec2, p: DMat2) -> f64 {
    let mn = DMat2::from_cols(n[1] - n[0], n[2] - n[0]);
    let det_n = mn.determinant();
    if det_n.abs() < 1e-18 {
        return 0.0;
    }
    let l = mn.inverse() * (m - n[0]);
    if l.x < 0.0 || l.y < 0.0 || l.x + l.y > 1.0 {
        return 0.0;
    }
    let my = DMat2::from_cols(y[1] - y[0], y[2] - y[0]);
    let u = y[0] + my * l - c;
    // |det J_T| = |det M_n| / |det M_y|.
    (-0.5 * u.dot(p * u)).exp() * my.determinant().abs() / det_n.abs()
}
