//! Piecewise-constant distributions on `[0, 1)` and `[0, 1)²` (the sampling scheme of
//! pbrt's `PiecewiseConstant1D/2D`): a 1-D one inverts the CDF of `n` equal-width cells, a
//! 2-D one picks a row from the marginal of the row integrals, then a column from that
//! row's conditional.

/// A piecewise-constant density on `[0, 1)` proportional to `n` non-negative cell values.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution1D {
    func: Vec<f64>,
    /// `cdf[i]` = probability of cells `< i`; `n + 1` entries from 0 to 1.
    cdf: Vec<f64>,
    /// `∫ f = Σ func / n`.
    integral: f64,
}

impl Distribution1D {
    /// The distribution of `func` (values finite and ≥ 0, at least one). An all-zero `func`
    /// is kept (its [`Self::integral`] is 0) and samples uniformly, so that a 2-D
    /// distribution can hold zero rows it never selects.
    pub fn new(func: Vec<f64>) -> Result<Self, String> {
        if func.is_empty() {
            return Err("a distribution needs at least one cell".into());
        }
        if let Some((i, v)) = func
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
        {
            return Err(format!(
                "cell {i} has weight {v}; weights must be finite and ≥ 0"
            ));
        }
        let n = func.len();
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0);
        let mut sum = 0.0;
        for v in &func {
            sum += v;
            cdf.push(sum);
        }
        if !sum.is_finite() {
            return Err("the weights overflow".into());
        }
        if sum > 0.0 {
            cdf.iter_mut().for_each(|c| *c /= sum);
        } else {
            cdf.iter_mut()
                .enumerate()
                .for_each(|(i, c)| *c = i as f64 / n as f64);
        }
        cdf[n] = 1.0;
        Ok(Distribution1D {
            func,
            cdf,
            integral: sum / n as f64,
        })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.func.len()
    }

    /// Whether there are no cells (never: [`Self::new`] refuses that).
    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// `∫₀¹ f(x) dx` of the piecewise-constant function.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Inverts the CDF at `u ∈ [0, 1)`: `(x, pdf(x), cell, offset)` with `x ∈ [0, 1)`,
    /// `cell` its cell index and `offset ∈ [0, 1)` the position of `u` inside the cell's
    /// CDF step (a fresh uniform variate, for sampling within the cell).
    pub fn sample(&self, u: f64) -> (f64, f64, usize, f64) {
        let n = self.func.len();
        let u = u.clamp(0.0, 1.0);
        // The last cell whose CDF start is ≤ u and whose step is non-empty.
        let mut i = self
            .cdf
            .partition_point(|&c| c <= u)
            .saturating_sub(1)
            .min(n - 1);
        while i > 0 && self.cdf[i + 1] <= self.cdf[i] {
            i -= 1;
        }
        let step = self.cdf[i + 1] - self.cdf[i];
        let offset = if step > 0.0 {
            ((u - self.cdf[i]) / step).clamp(0.0, 1.0 - f64::EPSILON)
        } else {
            0.0
        };
        let x = ((i as f64 + offset) / n as f64).min(1.0 - f64::EPSILON);
        (x, self.pdf_cell(i), i, offset)
    }

    /// Density of cell `i` (`f_i / ∫ f`, uniform 1 for an all-zero function).
    pub fn pdf_cell(&self, i: usize) -> f64 {
        if self.integral > 0.0 {
            self.func[i] / self.integral
        } else {
            1.0
        }
    }

    /// Density at `x ∈ [0, 1)` (clamped into the range).
    pub fn pdf(&self, x: f64) -> f64 {
        self.pdf_cell(self.cell(x))
    }

    /// Probability of cell `i`.
    pub fn cell_probability(&self, i: usize) -> f64 {
        self.cdf[i + 1] - self.cdf[i]
    }

    fn cell(&self, x: f64) -> usize {
        let n = self.func.len();
        ((x * n as f64) as isize).clamp(0, n as isize - 1) as usize
    }
}

/// A piecewise-constant density on `[0, 1)²` over a `width × height` grid of non-negative
/// values, row-major with row 0 at `v ∈ [0, 1/height)`. Sampling picks the row `v` from the
/// marginal, then `u` from the row's conditional; the joint density is
/// `f(u, v) / ∫∫ f`.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution of `func` (`width · height` values, finite, ≥ 0). Refused when the
    /// grid is empty, the length is wrong or every value is zero (nothing to sample).
    pub fn new(func: &[f64], width: usize, height: usize) -> Result<Self, String> {
        if width == 0 || height == 0 || func.len() != width * height {
            return Err(format!(
                "a {width}×{height} distribution needs {} values, got {}",
                width.saturating_mul(height),
                func.len()
            ));
        }
        let rows = func
            .chunks_exact(width)
            .map(|r| Distribution1D::new(r.to_vec()))
            .collect::<Result<Vec<_>, _>>()?;
        let marginal = Distribution1D::new(rows.iter().map(|r| r.integral()).collect())?;
        if marginal.integral() <= 0.0 {
            return Err("every weight is zero: nothing to sample".into());
        }
        Ok(Distribution2D { rows, marginal })
    }

    /// Grid size `(width, height)`.
    pub fn size(&self) -> (usize, usize) {
        (self.rows[0].len(), self.rows.len())
    }

    /// Maps `u ∈ [0, 1)²` to `((x, y), pdf, (column, row))`.
    pub fn sample(&self, u: [f64; 2]) -> ([f64; 2], f64, (usize, usize)) {
        let (y, pdf_y, row, _) = self.marginal.sample(u[1]);
        let (x, pdf_x, col, _) = self.rows[row].sample(u[0]);
        ([x, y], pdf_x * pdf_y, (col, row))
    }

    /// Joint density at `(x, y) ∈ [0, 1)²`.
    pub fn pdf(&self, p: [f64; 2]) -> f64 {
        let (w, h) = self.size();
        let col = ((p[0] * w as f64) as isize).clamp(0, w as isize - 1) as usize;
        let row = ((p[1] * h as f64) as isize).clamp(0, h as isize - 1) as usize;
        self.pdf_cell(col, row)
    }

    /// Joint density of cell `(column, row)`.
    pub fn pdf_cell(&self, col: usize, row: usize) -> f64 {
        if self.marginal.integral() <= 0.0 {
            return 0.0;
        }
        self.rows[row].func[col] / self.marginal.integral()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::ndf::rng::Pcg32;

    /// The χ² statistic of `observed` counts against `expected` ones, over cells expecting
    /// at least 5 (the rest pooled), and its degrees of freedom.
    pub(crate) fn chi_square(observed: &[f64], expected: &[f64]) -> (f64, usize) {
        let (mut stat, mut cells) = (0.0, 0usize);
        let (mut pooled_o, mut pooled_e) = (0.0, 0.0);
        for (o, e) in observed.iter().zip(expected) {
            if *e >= 5.0 {
                stat += (o - e) * (o - e) / e;
                cells += 1;
            } else {
                pooled_o += o;
                pooled_e += e;
            }
        }
        if pooled_e >= 5.0 {
            stat += (pooled_o - pooled_e).powi(2) / pooled_e;
            cells += 1;
        } else if pooled_o > 20.0 {
            // Many hits where almost none were expected.
            stat = f64::INFINITY;
        }
        (stat, cells.saturating_sub(1).max(1))
    }

    /// The χ² value a statistic with `dof` degrees of freedom exceeds with probability
    /// ≈ 1e-5 (Wilson–Hilferty, z = 4.26).
    pub(crate) fn chi_square_bound(dof: usize) -> f64 {
        let k = dof as f64;
        let z = 4.26;
        k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3)
    }

    #[test]
    fn one_d_samples_follow_the_weights_and_skip_zero_cells() {
        let d = Distribution1D::new(vec![1.0, 0.0, 3.0, 0.0, 4.0]).unwrap();
        assert!((d.integral() - 8.0 / 5.0).abs() < 1e-15);
        let mut counts = [0.0; 5];
        let mut rng = Pcg32::new(1, 2);
        let n = 80_000;
        for _ in 0..n {
            let (x, pdf, i, offset) = d.sample(rng.next_f64());
            assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&offset));
            assert_eq!(pdf, d.pdf(x));
            counts[i] += 1.0;
        }
        assert_eq!((counts[1], counts[3]), (0.0, 0.0));
        let expected: Vec<f64> = (0..5).map(|i| d.cell_probability(i) * n as f64).collect();
        let (stat, dof) = chi_square(&counts, &expected);
        assert!(stat < chi_square_bound(dof), "χ² {stat} dof {dof}");
        // Cell 0 holds u ∈ [0, 1/8); at a zero-width step u lands past the empty cell.
        assert_eq!(d.sample(0.1).2, 0);
        assert_eq!(d.sample(0.125).2, 2);
        assert_eq!(d.sample(0.5).2, 4);
        assert!(Distribution1D::new(vec![]).is_err());
        assert!(Distribution1D::new(vec![1.0, -1.0]).is_err());
        assert!(Distribution1D::new(vec![f64::NAN]).is_err());
    }

    #[test]
    fn two_d_sampling_matches_its_pdf_and_integrates_to_one() {
        let (w, h) = (4, 3);
        let func = [1.0, 2.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 7.0, 1.0, 1.0, 0.5];
        let d = Distribution2D::new(&func, w, h).unwrap();
        // ∫∫ pdf = Σ pdf_cell · (1/w)(1/h) = 1.
        let total: f64 = (0..h)
            .flat_map(|r| (0..w).map(move |c| (c, r)))
            .map(|(c, r)| d.pdf_cell(c, r) / (w * h) as f64)
            .sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        let mut rng = Pcg32::new(3, 4);
        let n = 200_000;
        let mut counts = vec![0.0; w * h];
        for _ in 0..n {
            let (p, pdf, (c, r)) = d.sample([rng.next_f64(), rng.next_f64()]);
            assert_eq!(pdf, d.pdf(p));
            assert!(pdf > 0.0);
            counts[r * w + c] += 1.0;
        }
        let expected: Vec<f64> = (0..w * h)
            .map(|k| d.pdf_cell(k % w, k / w) / (w * h) as f64 * n as f64)
            .collect();
        let (stat, dof) = chi_square(&counts, &expected);
        assert!(stat < chi_square_bound(dof), "χ² {stat} dof {dof}");
        // Negative control: the same samples against a uniform density fail.
        let uniform = vec![n as f64 / (w * h) as f64; w * h];
        let (bad, dof) = chi_square(&counts, &uniform);
        assert!(bad > chi_square_bound(dof), "uniform χ² {bad}");
    }

    #[test]
    fn two_d_refuses_empty_zero_and_mis_sized_grids() {
        assert!(Distribution2D::new(&[], 0, 0).is_err());
        assert!(Distribution2D::new(&[1.0; 5], 2, 3).is_err());
        let e = Distribution2D::new(&[0.0; 6], 2, 3).unwrap_err();
        assert!(e.contains("zero"), "{e}");
        assert!(Distribution2D::new(&[1.0, f64::INFINITY], 2, 1).is_err());
    }
}
