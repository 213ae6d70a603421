//! Yan et al. 2014's approximate triangle integral: `erf` replaced by a continuous piecewise
//! quadratic (6 pieces on `[−3, 3]`, `±1` beyond), and the standard bivariate normal mass of
//! a triangle computed as a 1-D integral of `φ(x)·[Φ(upper(x)) − Φ(lower(x))]` along one axis,
//! each piece a quadratic times a Gaussian, integrated in closed form.
//!
//! **The fit.** On `[0, 3]` three quadratics, one per unit interval, odd-extended to
//! `[−3, 0]`; continuous at the knots, `erf(0) = 0` and `erf(3) = 1` (so the clamp to `±1`
//! beyond `|u| = 3` is continuous too); the five remaining coefficients minimise the L2 error
//! on `[0, 3]` (constrained least squares on 30 000 points). Max error
//! [`ERF_APPROX_MAX_ERROR`] = 8.2e-3 (at the knot `u = 1`); in `Φ` terms half of that.
//!
//! **The mass.** For `Z ~ N(0, I)` and a triangle, rotate about the origin (which keeps `Z`
//! standard) so the longest edge is horizontal at height `y0` with ends `xa < xb`; the apex
//! `(xc, yc)` then projects inside `[xa, xb]`. The mass is
//! `±∫_{xa}^{xb} φ(x) [Φ̃(ℓ(x)) − Φ̃(y0)] dx` with `ℓ` the two apex edges (linear in `x`),
//! sign `+` if the apex is above. Along each apex edge `Φ̃(α + βx)` is a quadratic in `x`
//! between the points where `α + βx` crosses a knot, and `∫ xᵏ φ(x) dx` (`k ≤ 2`) is closed
//! form in `Φ` and `φ`, which use the exact `erf` (libm): only the inner `Φ` is approximate,
//! so the mass error is at most `2 · max|Φ̃ − Φ| · (Φ(xb) − Φ(xa)) ≤ 8.2e-3` (measured on random
//! triangles with vertices in `[−2.5, 2.5]²`: mean 1.5e-3, worst 4.5e-3, see the tests).

use crate::ndf::exact::TriangleEvaluator;
use crate::ndf::gauss::std_normal_cdf;
use crate::ndf::kernel::TriangleMass;
use glam::DVec2;
use std::f64::consts::{FRAC_1_SQRT_2, SQRT_2};

/// Triangle mass with Yan 2014's approximate `erf` ([`yan14_triangle_probability`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct Yan14Mass;

impl TriangleMass for Yan14Mass {
    const NAME: &'static str = "yan14";
    #[inline]
    fn mass(p0: DVec2, p1: DVec2, p2: DVec2) -> f64 {
        yan14_triangle_probability(p0, p1, p2)
    }
}

/// The `yan14` evaluator: the exact method's triangles, whitening and pruning, with Yan
/// 2014's approximate triangle mass.
pub type Yan14Evaluator = TriangleEvaluator<Yan14Mass>;

/// Coefficients `[a, b, c]` of `erf(u) ≈ a + b(u − k) + c(u − k)²` on `[k, k + 1]`,
/// `k = 0, 1, 2` (see the module docs for the fit).
const ERF_PIECES: [[f64; 3]; 3] = [
    [0.0, 1.221_033_857_194_443_7, -0.370_139_689_024_618],
    [
        0.850_894_168_169_825_7,
        0.317_423_496_208_290_5,
        -0.175_484_552_210_526_2,
    ],
    [
        0.992_833_112_167_59,
        0.021_446_714_275_806_35,
        -0.014_279_826_443_396_31,
    ],
];

/// `max |erf_approx(u) − erf(u)|` over all `u` (attained at `u = ±1`).
pub const ERF_APPROX_MAX_ERROR: f64 = 8.2e-3;

/// Yan 2014's piecewise-quadratic `erf`: continuous, odd, `±1` beyond `|u| = 3`.
#[inline]
pub fn erf_approx(u: f64) -> f64 {
    let a = u.abs();
    if u.is_nan() {
        return f64::NAN;
    }
    if a >= 3.0 {
        return u.signum();
    }
    let k = a as usize; // 0, 1, 2
    let [c0, c1, c2] = ERF_PIECES[k];
    let v = a - k as f64;
    (c0 + v * (c1 + v * c2)).copysign(u)
}

/// `Φ̃(t) = (1 + erf_approx(t/√2))/2`, the approximate standard normal CDF.
#[inline]
pub fn std_normal_cdf_approx(t: f64) -> f64 {
    0.5 * (1.0 + erf_approx(t * FRAC_1_SQRT_2))
}

/// Knots of `Φ̃` in `t` (where `t/√2` is an integer in `[−3, 3]`), ascending.
const CDF_KNOTS: [f64; 7] = [
    -3.0 * SQRT_2,
    -2.0 * SQRT_2,
    -SQRT_2,
    0.0,
    SQRT_2,
    2.0 * SQRT_2,
    3.0 * SQRT_2,
];

/// `Φ̃(t) = q0 + q1 t + q2 t²` on the knot interval containing `t` (as given by `mid`, a point
/// strictly inside it).
#[inline]
fn cdf_piece(mid: f64) -> [f64; 3] {
    let u = mid * FRAC_1_SQRT_2;
    let a = u.abs();
    if a >= 3.0 {
        return [if u > 0.0 { 1.0 } else { 0.0 }, 0.0, 0.0];
    }
    let k = (a as usize).min(2);
    let [c0, c1, c2] = ERF_PIECES[k];
    // erf(u) = s·(c0 + c1(|u| − k) + c2(|u| − k)²), s = sign u, |u| = s u.
    // Expand in u: s c0 − s c1 k + s c2 k² + (c1 − 2 c2 k) u + s c2 u².
    let s = if u < 0.0 { -1.0 } else { 1.0 };
    let kf = k as f64;
    let e0 = s * (c0 - c1 * kf + c2 * kf * kf);
    let e1 = c1 - 2.0 * c2 * kf;
    let e2 = s * c2;
    // Φ̃(t) = ½ + ½ erf(t/√2).
    [0.5 + 0.5 * e0, 0.5 * e1 * FRAC_1_SQRT_2, 0.25 * e2]
}

/// Standard normal density `φ(x)`.
#[inline]
fn std_normal_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() * 0.398_942_280_401_432_7
}

/// `∫_{x0}^{x1} φ(x) Φ̃(α + βx) dx` for `x0 ≤ x1`.
fn edge_integral(x0: f64, x1: f64, alpha: f64, beta: f64) -> f64 {
    if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        return 0.0;
    }
    // Split [x0, x1] where α + βx crosses a knot.
    let mut cuts = [0.0; 9];
    let mut n = 0;
    cuts[n] = x0;
    n += 1;
    if beta != 0.0 {
        let mut inner = [0.0; 7];
        let mut m = 0;
        for t in CDF_KNOTS {
            let x = (t - alpha) / beta;
            if x > x0 && x < x1 {
                inner[m] = x;
                m += 1;
            }
        }
        let inner = &mut inner[..m];
        if beta < 0.0 {
            inner.reverse();
        }
        cuts[n..n + m].copy_from_slice(inner);
        n += m;
    }
    cuts[n] = x1;
    n += 1;
    // Moments at the cut points: Φ(x), φ(x).
    let mut total = 0.0;
    let mut prev_cdf = std_normal_cdf(x0);
    let mut prev_pdf = std_normal_pdf(x0);
    for w in 1..n {
        let (a, b) = (cuts[w - 1], cuts[w]);
        let (cdf_b, pdf_b) = (std_normal_cdf(b), std_normal_pdf(b));
        let [q0, q1, q2] = cdf_piece(alpha + beta * 0.5 * (a + b));
        // Φ̃(α + βx) = r0 + r1 x + r2 x².
        let r0 = q0 + alpha * (q1 + q2 * alpha);
        let r1 = beta * (q1 + 2.0 * q2 * alpha);
        let r2 = q2 * beta * beta;
        // ∫φ = Φ, ∫xφ = −φ, ∫x²φ = Φ − xφ.
        let m0 = cdf_b - prev_cdf;
        let m1 = prev_pdf - pdf_b;
        let m2 = m0 - (b * pdf_b - a * prev_pdf);
        total += r0 * m0 + r1 * m1 + r2 * m2;
        prev_cdf = cdf_b;
        prev_pdf = pdf_b;
    }
    total
}

/// Standard bivariate normal mass `P[Z ∈ triangle(p0, p1, p2)]`, `Z ~ N(0, I)`, with Yan
/// 2014's approximate `erf` (see the module docs; absolute error ≤ 8.2e-3, typically 1e-3).
/// Degenerate or non-finite triangles give 0; the result is clamped to `[0, 1]`.
pub fn yan14_triangle_probability(p0: DVec2, p1: DVec2, p2: DVec2) -> f64 {
    let p = [p0, p1, p2];
    let area2 = (p1 - p0).perp_dot(p2 - p0);
    if !area2.is_finite() || area2 == 0.0 {
        return 0.0;
    }
    // Longest edge (p[i], p[i+1]), apex p[i+2].
    let len2 = |i: usize| (p[(i + 1) % 3] - p[i]).length_squared();
    let i = (0..3)
        .max_by(|&a, &b| len2(a).total_cmp(&len2(b)))
        .unwrap_or(0);
    let (pa, pb, pc) = (p[i], p[(i + 1) % 3], p[(i + 2) % 3]);
    let e = (pb - pa).normalize();
    let rot = |q: DVec2| DVec2::new(q.dot(e), e.perp_dot(q));
    let (a, b, c) = (rot(pa), rot(pb), rot(pc));
    // Edge a→b is horizontal with a.x < b.x; a.y and b.y agree up to rounding.
    let y0 = 0.5 * (a.y + b.y);
    let xc = c.x.clamp(a.x, b.x);
    let height = c.y - y0;
    let line = |x0: f64, y_0: f64, x1: f64, y_1: f64| {
        let beta = (y_1 - y_0) / (x1 - x0);
        (y_0 - beta * x0, beta)
    };
    let mut upper = 0.0;
    if xc > a.x {
        let (alpha, beta) = line(a.x, y0, xc, c.y);
        upper += edge_integral(a.x, xc, alpha, beta);
    }
    if b.x > xc {
        let (alpha, beta) = line(xc, c.y, b.x, y0);
        upper += edge_integral(xc, b.x, alpha, beta);
    }
    let base = std_normal_cdf_approx(y0) * (std_normal_cdf(b.x) - std_normal_cdf(a.x));
    let mass = if height > 0.0 {
        upper - base
    } else {
        base - upper
    };
    if mass.is_finite() {
        mass.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::rng::Pcg32;

    #[test]
    fn erf_approx_error_continuity_and_symmetry() {
        let mut worst: f64 = 0.0;
        for i in 0..=80_000 {
            let u = -4.0 + 8.0 * i as f64 / 80_000.0;
            let e = (erf_approx(u) - libm::erf(u)).abs();
            worst = worst.max(e);
            assert_eq!(erf_approx(-u), -erf_approx(u));
        }
        assert!(worst <= ERF_APPROX_MAX_ERROR, "max error {worst:e}");
        assert!(
            worst > 0.8 * ERF_APPROX_MAX_ERROR,
            "stated error too loose: {worst:e}"
        );
        for k in [1.0, 2.0, 3.0] {
            let jump = (erf_approx(k - 1e-12) - erf_approx(k + 1e-12)).abs();
            assert!(jump < 1e-9, "discontinuous at {k}: {jump:e}");
        }
        assert_eq!(erf_approx(0.0), 0.0);
        assert_eq!(erf_approx(f64::INFINITY), 1.0);
        assert!(erf_approx(f64::NAN).is_nan());
        // The per-piece expansion in t agrees with the direct evaluation.
        for i in 0..1000 {
            let t = -5.0 + 10.0 * (i as f64 + 0.5) / 1000.0;
            let [q0, q1, q2] = cdf_piece(t);
            let direct = std_normal_cdf_approx(t);
            assert!((q0 + q1 * t + q2 * t * t - direct).abs() < 1e-13, "t={t}");
        }
    }

    /// Mass of a triangle by a dense 1-D rule over x of exact `Φ` differences.
    fn mass_by_quadrature(p: [DVec2; 3]) -> f64 {
        let xs = [p[0].x, p[1].x, p[2].x];
        let (lo, hi) = (
            xs.iter().cloned().fold(f64::INFINITY, f64::min),
            xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        );
        let n = 20_000;
        let mut sum = 0.0;
        for k in 0..n {
            let x = lo + (hi - lo) * (k as f64 + 0.5) / n as f64;
            // y-range of the triangle at x.
            let mut ys = [0.0; 3];
            let mut m = 0;
            for i in 0..3 {
                let (a, b) = (p[i], p[(i + 1) % 3]);
                if (a.x - x) * (b.x - x) <= 0.0 && a.x != b.x {
                    ys[m.min(2)] = a.y + (b.y - a.y) * (x - a.x) / (b.x - a.x);
                    m += 1;
                }
            }
            if m >= 2 {
                let (y0, y1) = (ys[0].min(ys[1]), ys[0].max(ys[1]));
                sum += std_normal_pdf(x) * (std_normal_cdf(y1) - std_normal_cdf(y0));
            }
        }
        sum * (hi - lo) / n as f64
    }

    #[test]
    fn triangle_mass_matches_quadrature_and_monte_carlo() {
        let mut rng = Pcg32::new(5, 9);
        let mut worst: f64 = 0.0;
        let mut mean = 0.0;
        let trials = 300;
        for _ in 0..trials {
            let mut v = || DVec2::new(5.0 * rng.next_f64() - 2.5, 5.0 * rng.next_f64() - 2.5);
            let p = [v(), v(), v()];
            let got = yan14_triangle_probability(p[0], p[1], p[2]);
            let want = mass_by_quadrature(p);
            let err = (got - want).abs();
            worst = worst.max(err);
            mean += err / trials as f64;
            // Orientation and vertex order do not matter beyond rounding.
            assert!((yan14_triangle_probability(p[1], p[0], p[2]) - got).abs() < 1e-12);
        }
        assert!(worst < 5e-3, "worst |Δ| = {worst:e}");
        eprintln!("yan14 triangle mass: worst |Δ| = {worst:e}, mean {mean:e}");
        assert!(mean < 2.5e-3, "mean |Δ| = {mean:e}");
        // One Monte Carlo check of the quadrature rule itself.
        let p = [
            DVec2::new(-1.0, -0.5),
            DVec2::new(1.5, 0.2),
            DVec2::new(0.1, 1.4),
        ];
        let n = 400_000;
        let inside = |x: DVec2| {
            let s = (p[1] - p[0]).perp_dot(p[2] - p[0]).signum();
            (0..3).all(|i| s * (p[(i + 1) % 3] - p[i]).perp_dot(x - p[i]) >= 0.0)
        };
        let hits = (0..n)
            .filter(|_| {
                let (a, b) = rng.normal_pair();
                inside(DVec2::new(a, b))
            })
            .count();
        let mc = hits as f64 / n as f64;
        let se = (mc * (1.0 - mc) / n as f64).sqrt();
        assert!((mass_by_quadrature(p) - mc).abs() < 5.0 * se);
        assert!((yan14_triangle_probability(p[0], p[1], p[2]) - mc).abs() < 5e-3);
    }

    #[test]
    fn triangle_mass_limits() {
        // Huge triangle around the origin: all mass.
        let p = yan14_triangle_probability(
            DVec2::new(-100.0, -100.0),
            DVec2::new(100.0, -100.0),
            DVec2::new(0.0, 200.0),
        );
        assert!((p - 1.0).abs() < 1e-12, "{p}");
        // Far away: nothing.
        let p = yan14_triangle_probability(
            DVec2::new(20.0, 20.0),
            DVec2::new(21.0, 20.0),
            DVec2::new(20.0, 21.0),
        );
        assert!(p.abs() < 1e-15, "{p}");
        // Tiny triangle at the origin: area · φ(0)², relative error a few %.
        let h = 1e-3;
        let p = yan14_triangle_probability(DVec2::ZERO, DVec2::new(h, 0.0), DVec2::new(0.0, h));
        let want = 0.5 * h * h / std::f64::consts::TAU;
        assert!((p / want - 1.0).abs() < 0.1, "{p} vs {want}");
        // Degenerate and non-finite.
        assert_eq!(
            yan14_triangle_probability(DVec2::ZERO, DVec2::ONE, DVec2::splat(2.0)),
            0.0
        );
        assert_eq!(
            yan14_triangle_probability(DVec2::ZERO, DVec2::ONE, DVec2::new(f64::NAN, 0.0)),
            0.0
        );
        // Sliver (1e6:1) stays finite and within [0, 1].
        let p = yan14_triangle_probability(
            DVec2::new(-1.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(-1.0 + 1e-7, 1e-6),
        );
        assert!((0.0..=1e-5).contains(&p), "{p}");
    }
}
