//! The query's target across the footprint (docs/design.md §2.6): the half vector turns
//! across a pixel, so the P-NDF a pixel sees is
//! `D = ∫ G_p(x) G_r(n(x) − h₀ − H (x − c)) dx` with `H` the half vector's gradient
//! ([`crate::ndf::Footprint::half_vector_gradient`]). On a triangle `n(x) − H (x − c)` is
//! still affine, so the closed-form integral carries over with the vertex values
//! `n − H y` (`y = x − c`); `H = 0` is the constant half vector of Yan et al. 2014.
//!
//! Where a wrap map's footprint is integrated over one period ([`Periodisation`]), the part
//! of `H (x − c)` that the periodisation averages out is a Gaussian in normal space: over a
//! uniform footprint `N(0, H Σ Hᵀ)`, along a uniform axis `a` the conditional spread
//! `v_a (H eₐ)(H eₐ)ᵀ` (the rest, `(H e_o + β H eₐ) y_o` with `β = Σ_ao/Σ_oo`, stays with the
//! position across it). It widens the roughness to `R = σr² I + that`, which a linear map of
//! normal space `T` (`T R Tᵀ = σr² I`) turns back into the isotropic roughness the kernel
//! integrates, at the price of the factor `|det T|`.

use crate::ndf::footprint::{Footprint, PrincipalAxes};
use crate::ndf::kernel::periodisation::Periodisation;
use crate::ndf::map::index::ReachBox;
use glam::{DMat2, DVec2};

/// How `footprint`'s periodisation on a `w × h` wrap map simplifies at exponent `l` and
/// roughness `sr`: [`Periodisation::of`] the covariance it is judged by — its own `Σ` for a
/// constant target, else the positions that a target turning by `H` leaves within reach of
/// one half vector, `(Σ⁻¹ + HᵀH/σr²)⁻¹` (the integrand's Gaussian in `x`, below `Σ`). Where
/// that spans the period, the sum over copies is the integral the periodised modes take.
pub(crate) fn periodisation_of(
    footprint: &Footprint,
    sr: f64,
    w: usize,
    h: usize,
    l: f64,
) -> Periodisation {
    if !Periodisation::may_simplify(footprint.cov(), w, h, l) {
        return Periodisation::None;
    }
    Periodisation::of(periodisation_cov(footprint, sr), w, h, l)
}

/// The covariance of [`periodisation_of`].
fn periodisation_cov(footprint: &Footprint, sr: f64) -> DMat2 {
    let (cov, h) = (footprint.cov(), footprint.half_vector_gradient());
    if h == DMat2::ZERO || !(sr > 0.0 && sr.is_finite()) || !h.is_finite() {
        return cov;
    }
    let precision = cov.inverse() + h.transpose() * h * (1.0 / (sr * sr));
    let out = precision.inverse();
    if out.is_finite() {
        out
    } else {
        cov
    }
}

/// How one query's target enters the triangle integrals: vertex values `n` at positions `y`
/// (relative to the footprint centre, or to the triangle's centroid along a uniform axis)
/// become `T (n − G y)`, an evaluation point `s` becomes `T s`, the roughness stays `σr`, and
/// every integral is multiplied by [`TargetModel::scale`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct TargetModel {
    /// `G`: the gradient left on the positions (disk units per texel).
    g: DMat2,
    /// `T`: the normal-space map that makes the widened roughness isotropic.
    t: DMat2,
    /// `|det T|`.
    scale: f64,
    /// Per axis, how far (disk units) an original-space normal may lie from `s` and still
    /// come within `κr σr` of it after the map: `κr σr · Σⱼ |T⁻¹ₖⱼ| + Σⱼ |Gₖⱼ| halfⱼ`.
    reach: DVec2,
    /// The same at the footprint's centre, `κr σr · Σⱼ |T⁻¹ₖⱼ|` (the positions' term
    /// follows where a normal is: [`TargetModel::reach_box`]).
    reach_at_centre: DVec2,
    /// `H = 0`: nothing changes (bit for bit the constant target).
    constant: bool,
}

impl TargetModel {
    /// The model of a footprint with covariance `cov` and half-vector gradient `h`, integrated
    /// as `periodic` says over a region of axis half-extents `half` (texels; infinite along a
    /// uniform axis), at roughness `σr` and cut-off `κr`.
    pub(crate) fn new(
        h: DMat2,
        cov: DMat2,
        periodic: Periodisation,
        half: DVec2,
        sr: f64,
        kappa_r: f64,
    ) -> Self {
        let box_half = kappa_r * sr;
        if h == DMat2::ZERO || !h.is_finite() {
            return TargetModel {
                g: DMat2::ZERO,
                t: DMat2::IDENTITY,
                scale: 1.0,
                reach: DVec2::splat(box_half),
                reach_at_centre: DVec2::splat(box_half),
                constant: true,
            };
        }
        let (g, spread) = match periodic {
            Periodisation::None => (h, DMat2::ZERO),
            Periodisation::Uniform => (DMat2::ZERO, h * cov * h.transpose()),
            Periodisation::Along(a) => {
                let o = 1 - a;
                let (ha, ho) = (h.col(a), h.col(o));
                let (saa, sao, soo) = (cov.col(a)[a], cov.col(a)[o], cov.col(o)[o]);
                let beta = sao / soo;
                let v = (saa - sao * beta).max(0.0);
                let mut g = DMat2::ZERO;
                *g.col_mut(o) = ho + ha * beta;
                (g, outer(ha, ha) * v)
            }
        };
        // Without roughness there is nothing to widen: the averaged part is dropped (the
        // map needs `σr > 0`).
        let (t, t_inv) = if sr * sr > 0.0 {
            isotropic_map(spread, sr * sr)
        } else {
            (DMat2::IDENTITY, DMat2::IDENTITY)
        };
        let row = |m: DMat2, k: usize, w: DVec2| {
            let mut r = 0.0;
            for j in 0..2 {
                let e = m.col(j)[k].abs();
                if e > 0.0 {
                    r += e * w[j];
                }
            }
            r
        };
        let reach_at_centre = DVec2::new(
            row(t_inv, 0, DVec2::splat(box_half)),
            row(t_inv, 1, DVec2::splat(box_half)),
        );
        let reach = reach_at_centre + DVec2::new(row(g, 0, half), row(g, 1, half));
        TargetModel {
            g,
            t,
            scale: t.determinant().abs(),
            reach,
            reach_at_centre,
            constant: false,
        }
    }

    /// Whether the target is constant over the footprint (`H = 0`).
    #[inline]
    pub(crate) fn is_constant(&self) -> bool {
        self.constant
    }

    /// The factor every integral is multiplied by (`|det T|`; 1 for a constant target).
    #[inline]
    pub(crate) fn scale(&self) -> f64 {
        self.scale
    }

    /// Per axis, the half-width of the original-space normal box around an evaluation point
    /// that holds every normal the query can reach (`κr σr` for a constant target).
    #[inline]
    pub(crate) fn reach(&self) -> DVec2 {
        self.reach
    }

    /// The original-space normals that can reach the evaluation points whose boxes span
    /// `[s_lo, s_hi]`, per position: at a normal's position `x` the box
    /// `[s_lo, s_hi] ± reach` at the centre `c`, shifted by `G (x − c)` (a box of positions
    /// far from the centre reaches normals the centre's box does not, and none of those the
    /// centre's needs elsewhere).
    pub(crate) fn reach_box(&self, s_lo: DVec2, s_hi: DVec2, c: DVec2) -> ReachBox {
        let r = self.reach_at_centre;
        ReachBox {
            lo: s_lo - r,
            hi: s_hi + r,
            g: self.g,
            origin: c,
        }
    }

    /// The vertex values `T (n − G y)` the integral sees.
    #[inline]
    pub(crate) fn normals(&self, y: [DVec2; 3], n: [DVec2; 3]) -> [DVec2; 3] {
        if self.constant {
            return n;
        }
        // Written out: an array `map` here ran as a closure call per vertex.
        [
            self.t * (n[0] - self.g * y[0]),
            self.t * (n[1] - self.g * y[1]),
            self.t * (n[2] - self.g * y[2]),
        ]
    }

    /// One vertex value `T (n − G y)`.
    #[inline]
    pub(crate) fn normal(&self, y: DVec2, n: DVec2) -> DVec2 {
        if self.constant {
            return n;
        }
        self.t * (n - self.g * y)
    }

    /// The evaluation point `T s` the integral sees.
    #[inline]
    pub(crate) fn point(&self, s: DVec2) -> DVec2 {
        if self.constant {
            s
        } else {
            self.t * s
        }
    }
}

/// `a bᵀ`.
fn outer(a: DVec2, b: DVec2) -> DMat2 {
    DMat2::from_cols(a * b.x, a * b.y)
}

/// `T` and `T⁻¹` with `T (σ² I + S) Tᵀ = σ² I` for a symmetric positive semi-definite `S`:
/// `T = σ (σ² I + S)^(−1/2)` through the eigenvectors of `S`.
fn isotropic_map(s: DMat2, sr2: f64) -> (DMat2, DMat2) {
    if !s.is_finite() || s.x_axis.x + s.y_axis.y <= 0.0 {
        return (DMat2::IDENTITY, DMat2::IDENTITY);
    }
    let axes = PrincipalAxes::of(s);
    let (u, v) = (axes.major, axes.major.perp());
    let f1 = (sr2 / (sr2 + axes.var_major)).sqrt();
    let f2 = (sr2 / (sr2 + axes.var_minor)).sqrt();
    let t = outer(u, u) * f1 + outer(v, v) * f2;
    let t_inv = outer(u, u) * (1.0 / f1) + outer(v, v) * (1.0 / f2);
    (t, t_inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_map_makes_the_widened_roughness_isotropic() {
        let sr2 = 0.01f64.powi(2);
        for s in [
            DMat2::from_cols(DVec2::new(3e-4, 5e-5), DVec2::new(5e-5, 2e-5)),
            DMat2::from_diagonal(DVec2::new(0.0, 5e-3)),
            DMat2::ZERO,
        ] {
            let (t, t_inv) = isotropic_map(s, sr2);
            let r = DMat2::from_diagonal(DVec2::splat(sr2)) + s;
            let back = t * r * t.transpose();
            for (got, want) in [
                (back.x_axis.x, sr2),
                (back.y_axis.y, sr2),
                (back.x_axis.y, 0.0),
            ] {
                assert!((got - want).abs() < 1e-12 * sr2 + 1e-18, "{s:?}: {back:?}");
            }
            let id = t * t_inv - DMat2::IDENTITY;
            let worst = id.x_axis.abs().max(id.y_axis.abs()).max_element();
            assert!(worst < 1e-12, "{id:?}");
        }
    }
}
