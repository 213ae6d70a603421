//! Flatland: the 1-D P-NDF (docs/design.md §3.4), `D(s) = ∫ N(x; c, σp²) N(n(x) − s; 0, σr²) dx` with
//! `n(x)` piecewise linear through nodes `(x_i, n_i)` and constant beyond the end nodes.
//!
//! On a linear piece `n = n_i + g (x − x_i)` the integrand is one Gaussian in `x`: its total
//! is `N(n(c) − s; 0, σr² + g²σp²)` (with `n` extended linearly) and its mean and variance
//! `μ = c − σp² g (n(c) − s)/m`, `v = σp²σr²/m` (`m = σr² + g²σp²`), so each piece costs one
//! pair of `erfc`.

use super::gauss::std_normal_interval;
use std::f64::consts::TAU;

/// A 1-D piecewise-linear normal field (slope-like values `n`, arbitrary units).
#[derive(Clone, Debug, PartialEq)]
pub struct Flatland {
    xs: Vec<f64>,
    ns: Vec<f64>,
}

/// Why a flatland field could not be built.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FlatlandError {
    /// Fewer than one node, or node and value counts differ.
    BadLength,
    /// Node positions must be finite and strictly increasing, values finite.
    NotIncreasingOrNotFinite,
}

impl std::fmt::Display for FlatlandError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FlatlandError::BadLength => write!(f, "flatland needs ≥ 1 node and one value per node"),
            FlatlandError::NotIncreasingOrNotFinite => write!(
                f,
                "flatland nodes must be finite and strictly increasing, values finite"
            ),
        }
    }
}

impl std::error::Error for FlatlandError {}

/// `N(d; 0, v)` for a 1-D Gaussian of variance `v`.
#[inline]
fn gauss_1d(d: f64, v: f64) -> f64 {
    (-0.5 * d * d / v).exp() / (TAU * v).sqrt()
}

impl Flatland {
    /// A field through nodes `xs` (strictly increasing) with values `ns`.
    pub fn new(xs: Vec<f64>, ns: Vec<f64>) -> Result<Self, FlatlandError> {
        if xs.is_empty() || xs.len() != ns.len() {
            return Err(FlatlandError::BadLength);
        }
        let ok = xs.iter().chain(&ns).all(|v| v.is_finite()) && xs.windows(2).all(|w| w[0] < w[1]);
        if !ok {
            return Err(FlatlandError::NotIncreasingOrNotFinite);
        }
        Ok(Flatland { xs, ns })
    }

    /// Nodes at `x = i + 0.5` with values `ns[i]` (texel centres of a 1-D map).
    pub fn from_texels(ns: &[f64]) -> Result<Self, FlatlandError> {
        Self::new((0..ns.len()).map(|i| i as f64 + 0.5).collect(), ns.to_vec())
    }

    /// `n(x)`.
    pub fn normal_at(&self, x: f64) -> f64 {
        let (xs, ns) = (&self.xs, &self.ns);
        let last = xs.len() - 1;
        if x <= xs[0] {
            return ns[0];
        }
        if x >= xs[last] {
            return ns[last];
        }
        let i = xs.partition_point(|&v| v <= x) - 1;
        let t = (x - xs[i]) / (xs[i + 1] - xs[i]);
        ns[i] + t * (ns[i + 1] - ns[i])
    }

    /// `∫_{x0}^{x1} N(x; c, σp²) N(n(x) − s; 0, σr²) dx` for one linear piece
    /// `n(x) = n(c) + g (x − c)`; `q` holds `(c, σp, σr, s)`.
    fn piece(x0: f64, x1: f64, n_at_c: f64, g: f64, q: (f64, f64, f64, f64)) -> f64 {
        let (c, sp, sr, s) = q;
        let (vp, vr) = (sp * sp, sr * sr);
        let m = vr + g * g * vp;
        let e = n_at_c - s;
        let total = gauss_1d(e, m);
        if total == 0.0 {
            return 0.0;
        }
        let mu = c - vp * g * e / m;
        let sd = (vp * vr / m).sqrt();
        total * std_normal_interval((x0 - mu) / sd, (x1 - mu) / sd)
    }

    /// `D(s)` for footprint centre `c`, footprint and roughness standard deviations
    /// `sigma_p`, `sigma_r` (> 0). Exact up to rounding; always finite and ≥ 0 for valid
    /// inputs, 0 for invalid ones.
    pub fn eval(&self, c: f64, sigma_p: f64, sigma_r: f64, s: f64) -> f64 {
        let positive = |v: f64| v > 0.0 && v.is_finite();
        if !(c.is_finite() && s.is_finite() && positive(sigma_p) && positive(sigma_r)) {
            return 0.0;
        }
        let (xs, ns) = (&self.xs, &self.ns);
        let last = xs.len() - 1;
        let inf = f64::INFINITY;
        let q = (c, sigma_p, sigma_r, s);
        // Constant ends.
        let mut d =
            Self::piece(-inf, xs[0], ns[0], 0.0, q) + Self::piece(xs[last], inf, ns[last], 0.0, q);
        for i in 0..last {
            let g = (ns[i + 1] - ns[i]) / (xs[i + 1] - xs[i]);
            let n_at_c = ns[i] + g * (c - xs[i]);
            d += Self::piece(xs[i], xs[i + 1], n_at_c, g, q);
        }
        d.max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::rng::Pcg32;

    #[test]
    fn linear_field_is_gaussian_in_s() {
        let (a, b) = (0.03, -0.1);
        let xs: Vec<f64> = (0..=400).map(|i| -200.0 + i as f64).collect();
        let ns: Vec<f64> = xs.iter().map(|x| a * x + b).collect();
        let f = Flatland::new(xs, ns).unwrap();
        for (c, sp, sr) in [(3.0, 4.0, 0.01), (-10.0, 0.2, 0.05), (0.0, 12.0, 1e-5)] {
            let v = a * a * sp * sp + sr * sr;
            for k in -4..=4 {
                let s = a * c + b + k as f64 * 0.7 * v.sqrt();
                let expect = gauss_1d(s - (a * c + b), v);
                let got = f.eval(c, sp, sr, s);
                assert!(
                    (got / expect - 1.0).abs() < 1e-10,
                    "c={c} sp={sp} sr={sr} s={s}: {got} vs {expect}"
                );
            }
        }
        // Constant field: D = G_r.
        let f = Flatland::from_texels(&[0.2; 5]).unwrap();
        let got = f.eval(2.0, 100.0, 0.1, 0.25);
        assert!((got / gauss_1d(0.05, 0.01) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn matches_monte_carlo_and_normalises() {
        let mut rng = Pcg32::new(5, 1);
        let ns: Vec<f64> = (0..32).map(|_| rng.next_f64() - 0.5).collect();
        let f = Flatland::from_texels(&ns).unwrap();
        let (c, sp, sr) = (14.3, 2.5, 0.04);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| c + sp * rng.normal_pair().0).collect();
        for k in 0..12 {
            let s = -0.55 + 0.1 * k as f64;
            let g: Vec<f64> = xs
                .iter()
                .map(|&x| gauss_1d(f.normal_at(x) - s, sr * sr))
                .collect();
            let mean = g.iter().sum::<f64>() / n as f64;
            let var = g.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            let se = (var / n as f64).sqrt();
            let d = f.eval(c, sp, sr, s);
            assert!(
                (d - mean).abs() <= 5.0 * se + 1e-12,
                "s={s}: {d} vs {mean} ± {se}"
            );
        }
        // ∫ D ds = 1 (grid spacing below σr makes the rectangle rule spectrally accurate).
        let h = sr / 2.0;
        let total: f64 = (-2000..2000)
            .map(|i| f.eval(c, sp, sr, i as f64 * h) * h)
            .sum();
        assert!((total - 1.0).abs() < 1e-10, "{total}");
        assert!(Flatland::new(vec![1.0, 1.0], vec![0.0, 0.0]).is_err());
        assert!(Flatland::new(vec![], vec![]).is_err());
        assert_eq!(f.eval(c, 0.0, sr, 0.0), 0.0);
    }
}
