//! The `smooth` method: one anisotropic Gaussian lobe from the footprint's normal moments
//! (LEAN-style), evaluated in O(1) from a pre-filtered pyramid of first and second moments.
//!
//! `D(s) ≈ w · N(s; μ, C + σr² I)` where, over the footprint, `w` is the valid (non-⊥)
//! fraction, `μ` the mean of the texels' `(s, t)` and `C` their covariance. It ignores the
//! shape of the distribution beyond its second moments (no glints), so it is right only when
//! the footprint holds so many features that the P-NDF is near-Gaussian; it is the cheapest
//! method and the fallback of `auto`.
//!
//! Filtering: level `l` of the pyramid averages `2^l × 2^l` texels (box, wrap or clamp per the
//! map's addressing). A query picks the fractional level whose box has the variance of the
//! footprint's minor axis (`4^l / 12 = σ_minor²`), samples it trilinearly, and spreads up to
//! [`MAX_TAPS`] Gaussian-weighted taps along the major axis for the remaining variance.
//! Levels 0 and 1 are computed from the texels when read (one and four texels a moment
//! texel), so the stored pyramid starts at level 2: 1/16 of a full pyramid's memory, the same
//! values.

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::footprint::PrincipalAxes;
use crate::ndf::normal_map::{Addressing, NormalMap, Texel, BLOCK};
use glam::{DMat2, DVec2};
use std::sync::Arc;

/// Most taps along a footprint's major axis.
pub const MAX_TAPS: usize = 9;

/// Validity-weighted moments of a box of texels: `[w, w s, w t, w s², w s t, w t²]`, each
/// averaged over the box (so `w` is the valid fraction).
type Moments = [f64; 6];

/// The first pyramid level that is stored; the ones below are computed from the texels.
const FIRST_STORED: usize = 2;
const _: () = assert!(BLOCK % (1 << FIRST_STORED) == 0);

/// The `smooth` evaluator over one normal map.
#[derive(Clone, Debug)]
pub struct SmoothEvaluator {
    map: Arc<NormalMap>,
    /// The stored levels, shared by every evaluator over the same map.
    pyramid: Arc<Pyramid>,
    addressing: Addressing,
}

/// The stored part of the moment pyramid.
#[derive(Debug)]
struct Pyramid {
    /// Width and height of every level, 0 (the texels) to the 1 × 1 top.
    sizes: Vec<(usize, usize)>,
    /// The moment texels of levels [`FIRST_STORED`] and up, row-major.
    stored: Vec<Vec<[f32; 6]>>,
}

/// The moments of one texel.
#[inline]
fn texel_moments(t: Texel) -> [f32; 6] {
    match t {
        Texel::Valid([s, t]) => [1.0, s, t, s * s, s * t, t * t],
        Texel::Invalid => [0.0; 6],
    }
}

/// The box average of four moment texels, in the pyramid's fixed order.
#[inline]
fn average(m: [[f32; 6]; 4]) -> [f32; 6] {
    let mut acc = [0.0f32; 6];
    for q in m {
        for k in 0..6 {
            acc[k] += 0.25 * q[k];
        }
    }
    acc
}

/// The box average of the four moment texels `child(di, dj)`, `di, dj ∈ {0, 1}`, in the
/// pyramid's fixed order.
#[inline]
fn box_average(child: impl Fn(usize, usize) -> [f32; 6]) -> [f32; 6] {
    average([(0, 0), (1, 0), (0, 1), (1, 1)].map(|(di, dj)| child(di, dj)))
}

/// `(i, j)` wrapped or clamped into a `w × h` level.
#[inline]
fn address(i: i64, j: i64, (w, h): (usize, usize), addressing: Addressing) -> (usize, usize) {
    let (w, h) = (w as i64, h as i64);
    let (i, j) = match addressing {
        Addressing::Wrap => (i.rem_euclid(w), j.rem_euclid(h)),
        Addressing::Clamp => (i.clamp(0, w - 1), j.clamp(0, h - 1)),
    };
    (i as usize, j as usize)
}

impl SmoothEvaluator {
    /// The smooth evaluator over `map`, with the map's shared moment pyramid (built from
    /// level 2 up on first use: memory ≈ 24 × 1.33 / 16 bytes per texel; rows in parallel).
    pub fn new(map: Arc<NormalMap>) -> Self {
        let addressing = map.addressing();
        let pyramid = map.derived(0, || Pyramid::build(&map));
        SmoothEvaluator {
            map,
            pyramid,
            addressing,
        }
    }

    /// The moment texel `(i, j)` (wrapped or clamped) of `level`.
    #[inline]
    fn fetch(&self, level: usize, i: i64, j: i64) -> [f32; 6] {
        self.pyramid.fetch(&self.map, level, i, j)
    }
}

impl Pyramid {
    fn build(map: &NormalMap) -> Self {
        use rayon::prelude::*;
        let mut sizes = vec![(map.width(), map.height())];
        while let Some(&(w, h)) = sizes.last().filter(|(w, h)| *w > 1 || *h > 1) {
            sizes.push((w.div_ceil(2), h.div_ceil(2)));
        }
        let mut p = Pyramid {
            sizes,
            stored: Vec::new(),
        };
        if p.sizes.len() > FIRST_STORED {
            let first = p.first_stored(map);
            p.stored.push(first);
        }
        for level in FIRST_STORED + 1..p.sizes.len() {
            let (w, h) = p.sizes[level];
            let mut texels = vec![[0.0f32; 6]; w * h];
            // Below, `p` only reads levels already built.
            texels.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
                for (i, out) in row.iter_mut().enumerate() {
                    *out = box_average(|di, dj| {
                        p.fetch(map, level - 1, (2 * i + di) as i64, (2 * j + dj) as i64)
                    });
                }
            });
            p.stored.push(texels);
        }
        p
    }

    /// Level [`FIRST_STORED`], computed from the map's texels a storage block at a time: the
    /// same values as [`Self::fetch`] gives from level 1 (the same sums in the same order),
    /// which still computes the moment texels that cross the map's edge.
    fn first_stored(&self, map: &NormalMap) -> Vec<[f32; 6]> {
        use rayon::prelude::*;
        const PER_BLOCK: usize = BLOCK >> FIRST_STORED;
        let (w, h) = self.sizes[FIRST_STORED];
        let mut level = vec![[0.0f32; 6]; w * h];
        level
            .par_chunks_mut(w * PER_BLOCK)
            .enumerate()
            .for_each(|(bj, rows)| {
                let mut texels = [Texel::Invalid; BLOCK * BLOCK];
                for bi in 0..map.blocks().0 {
                    let (bw, bh) = map.block_texels(bi, bj, &mut texels);
                    let moments = |x: usize, y: usize| texel_moments(texels[y * BLOCK + x]);
                    for (r, row) in rows.chunks_mut(w).enumerate() {
                        for c in 0..PER_BLOCK {
                            let (i, j) = (bi * PER_BLOCK + c, bj * PER_BLOCK + r);
                            if i >= w {
                                break;
                            }
                            let (x, y) = (4 * c, 4 * r);
                            row[i] = if x + 3 < bw && y + 3 < bh {
                                box_average(|di, dj| {
                                    let (x, y) = (x + 2 * di, y + 2 * dj);
                                    box_average(|ei, ej| moments(x + ei, y + ej))
                                })
                            } else {
                                box_average(|di, dj| {
                                    self.fetch(map, 1, (2 * i + di) as i64, (2 * j + dj) as i64)
                                })
                            };
                        }
                    }
                }
            });
        level
    }

    /// The moment texel `(i, j)` (wrapped or clamped) of `level` of `map`'s pyramid.
    #[inline]
    fn fetch(&self, map: &NormalMap, level: usize, i: i64, j: i64) -> [f32; 6] {
        let (i, j) = address(i, j, self.sizes[level], map.addressing());
        match level {
            0 => texel_moments(map.texel_at(i, j)),
            1 => box_average(|di, dj| self.fetch(map, 0, (2 * i + di) as i64, (2 * j + dj) as i64)),
            _ => self.stored[level - FIRST_STORED][j * self.sizes[level].0 + i],
        }
    }
}

impl SmoothEvaluator {
    /// Trilinear lookup of the moments at level-0 texel position `x` and fractional level.
    fn lookup(&self, x: DVec2, level: f64) -> Moments {
        let top = (self.pyramid.sizes.len() - 1) as f64;
        let level = level.clamp(0.0, top);
        let l0 = level.floor() as usize;
        let l1 = (l0 + 1).min(self.pyramid.sizes.len() - 1);
        let f = level - l0 as f64;
        let a = self.bilinear(l0, x);
        if f == 0.0 || l1 == l0 {
            return a;
        }
        let b = self.bilinear(l1, x);
        std::array::from_fn(|k| a[k] * (1.0 - f) + b[k] * f)
    }

    fn bilinear(&self, level: usize, x: DVec2) -> Moments {
        let (lw, lh) = self.pyramid.sizes[level];
        let scale = (1u64 << level) as f64;
        let mut p = x / scale - DVec2::splat(0.5);
        if p.abs().max_element() > 1e9 || p.is_nan() {
            // Far outside the map (huge footprints): bring the point back first, so the
            // integer texel indices below cannot overflow.
            let size = DVec2::new(lw as f64, lh as f64);
            p = match self.addressing {
                Addressing::Wrap => p.rem_euclid(size),
                Addressing::Clamp => p.clamp(DVec2::splat(-1.0), size),
            };
            if !p.is_finite() {
                p = DVec2::ZERO;
            }
        }
        let (i, j) = (p.x.floor(), p.y.floor());
        let (fx, fy) = (p.x - i, p.y - j);
        let (i, j) = (i as i64, j as i64);
        let mut out = [0.0; 6];
        for (di, dj, wgt) in [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ] {
            let m = self.fetch(level, i + di, j + dj);
            for k in 0..6 {
                out[k] += wgt * m[k] as f64;
            }
        }
        out
    }

    /// The footprint's validity-weighted normal moments `(w, μ, C)`.
    pub fn moments(&self, center: DVec2, cov: DMat2) -> (f64, DVec2, DMat2) {
        let (w, mu, c, _) = self.moments_and_cross(center, cov, false);
        (w, mu, c)
    }

    /// [`Self::moments`] and, with `cross`, the covariance `X = cov(n, x)` of the normals with
    /// the positions as far as the taps along the major axis resolve it (columns: x, y; zero
    /// for a footprint one tap covers).
    fn moments_and_cross(
        &self,
        center: DVec2,
        cov: DMat2,
        cross: bool,
    ) -> (f64, DVec2, DMat2, DMat2) {
        let axes = PrincipalAxes::of(cov);
        let (major_dir, var_major, var_minor) = (axes.major, axes.var_major, axes.var_minor);
        // Box of 2^l texels has variance 4^l / 12 per axis.
        let level = (0.5 * (12.0 * var_minor).max(1.0).log2()).max(0.0);
        let box_var = 4f64.powf(level) / 12.0;
        let rest = (var_major - box_var).max(0.0);
        let sigma_rest = rest.sqrt();
        let step = (4f64.powf(level) / 12.0).sqrt().max(0.5);
        // In f64 first: a huge footprint's tap count would overflow the usize arithmetic.
        let half_taps = (2.0 * sigma_rest / step).ceil().min(MAX_TAPS as f64);
        let taps = (half_taps as usize * 2 + 1).clamp(1, MAX_TAPS);
        let mut acc = [0.0; 6];
        let mut wsum = 0.0;
        // Σ weight · (normal sum at the tap) · (tap offset along the major axis).
        let mut moment_u = DVec2::ZERO;
        for k in 0..taps {
            let u = if taps == 1 {
                0.0
            } else {
                -2.0 + 4.0 * k as f64 / (taps - 1) as f64
            };
            let wgt = (-0.5 * u * u).exp();
            let m = self.lookup(center + major_dir * (u * sigma_rest), level);
            for i in 0..6 {
                acc[i] += wgt * m[i];
            }
            wsum += wgt;
            if cross {
                moment_u += DVec2::new(m[1], m[2]) * (wgt * u * sigma_rest);
            }
        }
        let m: Moments = acc.map(|v| v / wsum);
        let w = m[0];
        if w <= 1e-12 {
            return (0.0, DVec2::ZERO, DMat2::ZERO, DMat2::ZERO);
        }
        let mu = DVec2::new(m[1], m[2]) / w;
        let sxx = (m[3] / w - mu.x * mu.x).max(0.0);
        let syy = (m[5] / w - mu.y * mu.y).max(0.0);
        let sxy = (m[4] / w - mu.x * mu.y).clamp(-(sxx * syy).sqrt(), (sxx * syy).sqrt());
        // cov(n, u) along the major axis: the taps' offsets have mean zero by symmetry.
        let nu = moment_u / (wsum * w);
        (
            w,
            mu,
            DMat2::from_cols(DVec2::new(sxx, sxy), DVec2::new(sxy, syy)),
            DMat2::from_cols(nu * major_dir.x, nu * major_dir.y),
        )
    }
}

impl PndfEvaluator for SmoothEvaluator {
    fn name(&self) -> &'static str {
        "smooth"
    }

    /// Bytes held by the pyramid (shared with every smooth evaluator over the same map).
    fn memory_bytes(&self) -> usize {
        self.pyramid
            .stored
            .iter()
            .map(|l| l.len() * std::mem::size_of::<[f32; 6]>())
            .sum()
    }

    /// With a half-vector gradient `H` the lobe is that of `n − H (x − c)`: covariance
    /// `C − X Hᵀ − H Xᵀ + H Σ Hᵀ` (`X` as the taps resolve it), the same mean.
    fn eval(&self, q: &PndfQuery) -> f64 {
        let h = q.footprint.half_vector_gradient();
        let turning = h != DMat2::ZERO;
        let (w, mu, c, x) =
            self.moments_and_cross(q.footprint.center(), q.footprint.cov(), turning);
        if w == 0.0 {
            return 0.0;
        }
        let c = if turning {
            let spread = h * q.footprint.cov() * h.transpose();
            positive_part(c - x * h.transpose() - h * x.transpose() + spread)
        } else {
            c
        };
        let r2 = q.sigma_r * q.sigma_r;
        let cov = c + DMat2::from_diagonal(DVec2::splat(r2));
        let det = cov.determinant();
        if det.is_nan() || det <= 0.0 {
            return 0.0;
        }
        let d = q.s - mu;
        let inv = cov.inverse();
        let e = d.dot(inv * d);
        let v = w * (-0.5 * e).exp() / (std::f64::consts::TAU * det.sqrt());
        if v.is_finite() {
            v
        } else {
            0.0
        }
    }
}

/// The symmetric matrix `m` with negative eigenvalues (rounding) raised to 0.
fn positive_part(m: DMat2) -> DMat2 {
    let axes = PrincipalAxes::of(DMat2::from_cols(
        DVec2::new(m.x_axis.x, 0.5 * (m.x_axis.y + m.y_axis.x)),
        DVec2::new(0.5 * (m.x_axis.y + m.y_axis.x), m.y_axis.y),
    ));
    let (u, v) = (axes.major, axes.major.perp());
    let outer = |a: DVec2| DMat2::from_cols(a * a.x, a * a.y);
    outer(u) * axes.var_major.max(0.0) + outer(v) * axes.var_minor.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::footprint::Footprint;

    fn gaussian(s: DVec2, mu: DVec2, var: f64) -> f64 {
        (-(s - mu).length_squared() / (2.0 * var)).exp() / (std::f64::consts::TAU * var)
    }

    #[test]
    fn constant_map_gives_the_roughness_gaussian() {
        let map =
            Arc::new(NormalMap::from_fn(7, 5, Addressing::Wrap, |_, _| [0.2, -0.1, 0.9]).unwrap());
        let e = SmoothEvaluator::new(map.clone());
        let Texel::Valid([s0, t0]) = map.texel(0, 0) else {
            panic!()
        };
        let mu = DVec2::new(s0 as f64, t0 as f64);
        for sigma in [0.01, 1.0, 40.0] {
            let fp = Footprint::isotropic(DVec2::new(3.3, 1.2), sigma).unwrap();
            for s in [mu, mu + DVec2::new(0.01, 0.0), mu + DVec2::new(0.0, -0.02)] {
                let got = e.eval(&PndfQuery {
                    footprint: fp,
                    sigma_r: 0.01,
                    s,
                });
                let want = gaussian(s, mu, 1e-4);
                assert!(
                    (got / want - 1.0).abs() < 1e-5,
                    "σ={sigma}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn huge_footprint_sees_the_whole_map_moments() {
        // Two-valued checkerboard: mean 0, variance 0.09 in s, no ⊥.
        let map = Arc::new(
            NormalMap::from_fn(8, 8, Addressing::Wrap, |i, j| {
                let s = if (i + j) % 2 == 0 { 0.3 } else { -0.3 };
                [s, 0.0, (1.0f32 - s * s).sqrt()]
            })
            .unwrap(),
        );
        let e = SmoothEvaluator::new(map);
        let (w, mu, c) = e.moments(
            DVec2::new(4.0, 4.0),
            DMat2::from_diagonal(DVec2::splat(1e4)),
        );
        assert!((w - 1.0).abs() < 1e-6);
        assert!(mu.length() < 1e-6, "{mu}");
        assert!(
            (c.x_axis.x - 0.09).abs() < 1e-5 && c.y_axis.y.abs() < 1e-9,
            "{c}"
        );
    }

    #[test]
    fn invalid_texels_reduce_the_mass() {
        let map = Arc::new(
            NormalMap::from_fn(4, 4, Addressing::Wrap, |i, _| {
                if i == 0 {
                    [f32::NAN, 0.0, 1.0]
                } else {
                    [0.0, 0.0, 1.0]
                }
            })
            .unwrap(),
        );
        let e = SmoothEvaluator::new(map);
        let (w, _, _) = e.moments(
            DVec2::new(2.0, 2.0),
            DMat2::from_diagonal(DVec2::splat(1e3)),
        );
        assert!((w - 0.75).abs() < 1e-6, "{w}");
    }

    /// The block-at-a-time first stored level equals the texel-at-a-time one bit for bit,
    /// on sizes whose edge blocks are partial and cross the 4-texel boxes, under both
    /// addressings.
    #[test]
    fn first_stored_level_equals_the_texel_by_texel_one() {
        for (w, h) in [(53, 37), (64, 48), (6, 3), (18, 33)] {
            for addressing in [Addressing::Wrap, Addressing::Clamp] {
                let map = NormalMap::from_fn(w, h, addressing, |i, j| {
                    if (i * 7 + j * 3) % 11 == 0 {
                        [f32::NAN, 0.0, 1.0]
                    } else {
                        let (x, y) = (i as f32 * 0.37, j as f32 * 0.21);
                        [0.3 * x.sin(), 0.2 * (x + y).cos(), 1.0]
                    }
                })
                .unwrap();
                let p = Pyramid::build(&map);
                let (lw, lh) = p.sizes[FIRST_STORED];
                for j in 0..lh {
                    for i in 0..lw {
                        let want = average([(0, 0), (1, 0), (0, 1), (1, 1)].map(|(di, dj)| {
                            p.fetch(&map, 1, (2 * i + di) as i64, (2 * j + dj) as i64)
                        }));
                        let got = p.stored[0][j * lw + i];
                        assert_eq!(
                            got.map(f32::to_bits),
                            want.map(f32::to_bits),
                            "{w}×{h} {addressing:?} ({i}, {j})"
                        );
                    }
                }
            }
        }
    }
}
