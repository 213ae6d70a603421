//! Footprints over a wrap map's periods (docs/design.md §4.3, §4.5): a footprint repeats with the
//! map, and where its periodised density is uniform over a period, or along one axis, one
//! period is integrated instead of every copy ([`Periodisation`], the one uniformity test);
//! and the work caps that keep every query's region bounded ([`bounded_footprint`]).

use crate::ndf::footprint::{Footprint, PrincipalAxes};
use crate::ndf::kernel::region::MAX_KAPPA;
use glam::{DMat2, DVec2};

/// How a footprint's periodisation over a wrap map simplifies (Poisson summation: the
/// periodised density's Fourier coefficients are `exp(−2π² kᵀΣk)` at the dual-lattice
/// vectors `k = (i/W, j/H)`; it is uniform to about `e^(−L)` relative when every non-zero
/// one is below that).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Periodisation {
    /// Uniform over the period: `2π² min_{k≠0} kᵀΣk ≥ L` (the shortest dual-lattice vector
    /// in the metric Σ, by Lagrange–Gauss reduction; a footprint stretched along a direction
    /// that is not a short lattice direction is uniform long before its minor axis spans a
    /// period).
    Uniform,
    /// Uniform along axis 0 (x) or 1 (y) for every position across it: the conditional
    /// variance along that axis is at least `L · period² / 2π²`.
    Along(usize),
    /// Neither.
    None,
}

impl Periodisation {
    /// Whether `cov` may simplify at all: uniform needs `Σxx/W² ≥ L/2π²` (the dual vector
    /// `(1/W, 0)`), uniform along x needs `var(x | y) ≤ Σxx` to reach `L W²/2π²`, and likewise
    /// along y; so both variances below their bounds mean [`Periodisation::None`]. A covariance
    /// below `cov` (in the positive semi-definite order) may not simplify either.
    pub fn may_simplify(cov: DMat2, w: usize, h: usize, l: f64) -> bool {
        let k = l / (2.0 * std::f64::consts::PI.powi(2));
        let (wf, hf) = (w as f64, h as f64);
        !(cov.x_axis.x < k * wf * wf && cov.y_axis.y < k * hf * hf)
    }
}

/// `min kᵀΣk` over the non-zero vectors `k = (i/W, j/H)` of the dual lattice of a `w × h`
/// period (Lagrange–Gauss reduction of the basis `(1/W, 0)`, `(0, 1/H)` in the metric `Σ`);
/// 0 for a non-finite or degenerate metric.
pub(crate) fn shortest_dual_vector(cov: DMat2, w: usize, h: usize) -> f64 {
    let q = |k: DVec2| k.dot(cov * k);
    let (mut b1, mut b2) = (
        DVec2::new(1.0 / w as f64, 0.0),
        DVec2::new(0.0, 1.0 / h as f64),
    );
    for _ in 0..200 {
        if q(b1) > q(b2) {
            std::mem::swap(&mut b1, &mut b2);
        }
        let (q1, b) = (q(b1), b1.dot(cov * b2));
        if !(q1 > 0.0 && q1.is_finite() && b.is_finite()) {
            return 0.0;
        }
        let mu = (b / q1).round();
        if mu == 0.0 {
            return q1;
        }
        b2 -= b1 * mu;
    }
    q(b1).min(q(b2))
}

/// The exponent `L` of the exact methods: the periodised footprint is taken as uniform where
/// it is so to `e⁻⁴⁰` relative (below `f64` resolution).
pub(crate) const EXACT_UNIFORM_EXPONENT: f64 = 40.0;

/// The exponent `L` within an error tolerance `t` (relative to the peak): `ln(40/t)`, so the
/// periodised footprint deviates from uniform by about `t/10`.
pub(crate) fn uniform_exponent(tolerance: f64) -> f64 {
    (40.0 / tolerance.clamp(1e-9, 0.5))
        .ln()
        .min(EXACT_UNIFORM_EXPONENT)
}

impl Periodisation {
    /// The simplification of covariance `cov` on a `w × h` wrap map at exponent `l`.
    pub fn of(cov: DMat2, w: usize, h: usize, l: f64) -> Self {
        if !cov.is_finite() || !Self::may_simplify(cov, w, h, l) {
            return Periodisation::None;
        }
        let k = l / (2.0 * std::f64::consts::PI.powi(2));
        if shortest_dual_vector(cov, w, h) >= k {
            return Periodisation::Uniform;
        }
        let det = cov.determinant();
        let (a, d) = (cov.x_axis.x, cov.y_axis.y);
        let (wf, hf) = (w as f64, h as f64);
        // Conditional variances var(x | y) = det/d and var(y | x) = det/a.
        let along_x = det / d >= k * wf * wf;
        let along_y = det / a >= k * hf * hf;
        match (along_x, along_y) {
            (true, false) => Periodisation::Along(0),
            (false, true) => Periodisation::Along(1),
            // Both (a footprint wide along both axes but not uniform): the general path.
            _ => Periodisation::None,
        }
    }
}

/// Radius (texels) of the local Gaussian that stands in for a uniform weight on one triangle
/// in the periodised-uniform mode; the weight varies by < 2.5e-7 across a texel.
pub(crate) const UNIFORM_PROXY_RADIUS: f64 = 1024.0;

/// Work cap of the triangle methods on wrap maps, along each axis: the most map periods a
/// footprint's truncation box may span. Beyond it (or beyond [`MAX_REGION_TEXELS`]) a
/// footprint is first replaced by an equivalent one where that is exact (see
/// [`bounded_footprint`]), else narrowed to fit and the query is counted
/// ([`crate::ndf::PndfEvaluator::capped_queries`]): a coarser answer, reported, never a hang.
pub const MAX_PERIODS: f64 = 16.0;

/// Work cap of the triangle methods on wrap maps, in area: the most texels (counting every
/// periodic copy) a footprint's truncation region `4κ²√det Σ` may cover, or the map's own
/// texel count where that is larger (a query may always see the whole map once, as on a
/// clamp map). 2²² texels: one 2048² map.
pub const MAX_REGION_TEXELS: f64 = 4_194_304.0;

/// The footprint a query on a wrap map of `period` texels is evaluated with, and whether it
/// was narrowed: `footprint` itself unless its truncation box (at `kappa`) spans more than
/// [`MAX_PERIODS`] periods along an axis or its truncation region covers more than
/// [`MAX_REGION_TEXELS`] (or the map's texel count, if larger). Then, along each axis whose
/// conditional variance (x given y, or y given x) is at least `2.03·P²` — where the
/// periodised footprint is uniform along that axis to `e⁻⁴⁰` by Poisson summation — the
/// footprint is replaced by one with the same other marginal and variance `2.13·P²` along it:
/// the same periodised density, so the same answer. If it is still over a cap, its major axis
/// is narrowed (down to the minor one at most), then both, until it fits, and `true` says so
/// (the caller counts the query). Non-finite covariances come back unchanged (the evaluators
/// answer 0 for them). A footprint uniform over the period ([`Periodisation::Uniform`]) is
/// for the caller to integrate over one period before it asks for this.
pub fn bounded_footprint(
    footprint: &Footprint,
    kappa: f64,
    period: (usize, usize),
) -> (Footprint, bool) {
    let kappa = kappa.min(MAX_KAPPA);
    let cov = footprint.cov();
    if !cov.is_finite() || !kappa.is_finite() {
        return (*footprint, false);
    }
    let (w, h) = (period.0 as f64, period.1 as f64);
    // Largest principal variance that keeps the box within MAX_PERIODS along both axes,
    // and largest product of the principal variances that keeps the region's area
    // 4κ²√(λ₁λ₂) within the texel cap.
    let limit = |period: f64| (MAX_PERIODS * period / (2.0 * kappa)).powi(2);
    let period_limit = limit(w.min(h));
    let area_limit = (MAX_REGION_TEXELS.max(w * h) / (4.0 * kappa * kappa)).powi(2);
    let within = |c: DMat2| {
        c.x_axis.x <= limit(w) && c.y_axis.y <= limit(h) && c.determinant() <= area_limit
    };
    if within(cov) {
        return (*footprint, false);
    }
    let (a, d) = (cov.x_axis.x, cov.y_axis.y);
    let det = cov.determinant();
    let uniform = 40.0 / (2.0 * std::f64::consts::PI.powi(2));
    let p = w.max(h);
    let (ux, uy) = (
        a > limit(w) && det / d >= uniform * w * w,
        d > limit(h) && det / a >= uniform * h * h,
    );
    // The replacement keeps the periodised density, not the half vector's spread across the
    // footprint: with a gradient, a footprint over the caps is narrowed (and counted).
    let (ux, uy) = if footprint.half_vector_gradient() == DMat2::ZERO {
        (ux, uy)
    } else {
        (false, false)
    };
    let replaced = match (ux, uy) {
        (true, true) => DMat2::from_diagonal(DVec2::splat(2.13 * p * p)),
        (true, false) => DMat2::from_diagonal(DVec2::new(2.13 * w * w, d)),
        (false, true) => DMat2::from_diagonal(DVec2::new(a, 2.13 * h * h)),
        (false, false) => cov,
    };
    if within(replaced) {
        return (footprint.with_cov(replaced).unwrap_or(*footprint), false);
    }
    let axes = PrincipalAxes::of(replaced);
    let mut minor = axes.var_minor.min(period_limit);
    let mut major = axes.var_major.min(period_limit).max(minor);
    if major * minor > area_limit {
        major = (area_limit / minor).max(minor);
        if major * minor > area_limit {
            (major, minor) = (area_limit.sqrt(), area_limit.sqrt());
        }
    }
    let (u, v) = (axes.major, axes.major.perp());
    let m = |x: DVec2, y: DVec2| DMat2::from_cols(x * y.x, x * y.y);
    let narrowed = m(u, u) * major + m(v, v) * minor;
    (footprint.with_cov(narrowed).unwrap_or(*footprint), true)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reduced basis's shortest vector is the brute-force minimum over small lattice
    /// vectors, for footprints of every shape and angle on square and oblong periods.
    #[test]
    fn shortest_dual_vector_is_the_lattice_minimum() {
        let mut rng = crate::ndf::rng::Pcg32::new(4, 4);
        let mut checked = 0;
        for _ in 0..2000 {
            let (w, h) = (
                [8, 64, 37][rng.next_u32() as usize % 3],
                [8, 20][rng.next_u32() as usize % 2],
            );
            let s1 = 10f64.powf(-1.0 + 5.0 * rng.next_f64());
            let s2 = 10f64.powf(-1.0 + 5.0 * rng.next_f64());
            let r = DMat2::from_angle(std::f64::consts::PI * rng.next_f64());
            let cov = r * DMat2::from_diagonal(DVec2::new(s1 * s1, s2 * s2)) * r.transpose();
            let got = shortest_dual_vector(cov, w, h);
            // Every k with kᵀΣk ≤ got has |k|² ≤ got/λmin: enumerate that box.
            let reach = (got / PrincipalAxes::of(cov).var_minor).sqrt() * 1.001;
            let (ri, rj) = ((reach * w as f64) as i64 + 1, (reach * h as f64) as i64 + 1);
            if ri * rj > 1_000_000 {
                continue;
            }
            let mut want = f64::INFINITY;
            for i in -ri..=ri {
                for j in -rj..=rj {
                    if (i, j) != (0, 0) {
                        let k = DVec2::new(i as f64 / w as f64, j as f64 / h as f64);
                        want = want.min(k.dot(cov * k));
                    }
                }
            }
            assert!(
                (got - want).abs() <= 1e-6 * want,
                "{w}×{h} {cov:?}: {got} vs {want}"
            );
            checked += 1;
        }
        assert!(checked > 1500, "{checked}");
    }

    #[test]
    fn periodisation_cases() {
        let l = EXACT_UNIFORM_EXPONENT;
        let diag = |a: f64, d: f64| DMat2::from_diagonal(DVec2::new(a, d));
        let along = |angle: f64, long: f64, short: f64| {
            let r = DMat2::from_angle(angle);
            r * diag(long, short) * r.transpose()
        };
        assert_eq!(
            Periodisation::of(diag(1e6, 1e6), 32, 32, l),
            Periodisation::Uniform
        );
        assert_eq!(
            Periodisation::of(diag(1e6, 1.0), 32, 32, l),
            Periodisation::Along(0)
        );
        assert_eq!(
            Periodisation::of(diag(1.0, 1e6), 32, 32, l),
            Periodisation::Along(1)
        );
        assert_eq!(
            Periodisation::of(diag(4.0, 4.0), 32, 32, l),
            Periodisation::None
        );
        // Long and thin along a generic direction: uniform; along the lattice diagonal: not.
        assert_eq!(
            Periodisation::of(along(0.3, 1e12, 1.0), 32, 32, l),
            Periodisation::Uniform
        );
        assert_eq!(
            Periodisation::of(along(std::f64::consts::FRAC_PI_4, 1e12, 1.0), 32, 32, l),
            Periodisation::None
        );
        // A looser exponent (a tolerance) accepts narrower footprints.
        assert_eq!(
            Periodisation::of(diag(500.0, 500.0), 32, 32, l),
            Periodisation::None
        );
        let loose = uniform_exponent(0.01);
        assert_eq!(
            Periodisation::of(diag(500.0, 500.0), 32, 32, loose),
            Periodisation::Uniform
        );
        assert_eq!(
            Periodisation::of(DMat2::NAN, 32, 32, l),
            Periodisation::None
        );
    }
}
