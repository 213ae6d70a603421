//! The reference estimator (docs/design.md §2.7): `D̂(s) = (1/N) Σ G_r(n(x_i) − s)`, `x_i ~ G_p`,
//! ⊥ samples contributing 0; with the footprint's half-vector gradient `H` each sample's
//! target is `s + H (x_i − c)`. Unbiased, seedable, slow: the ground truth for the tests.

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::footprint::Footprint;
use crate::ndf::mesh::{MeshView, SubdivisionError};
use crate::ndf::normal_map::NormalMap;
use crate::ndf::rng::Pcg32;
use glam::DVec2;
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::sync::Arc;

/// Samples per independently seeded chunk (the unit of parallel work).
const CHUNK: usize = 1 << 16;

/// A Monte Carlo estimate with its standard error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The sample mean.
    pub value: f64,
    /// Its standard error `√(var/N)`.
    pub std_error: f64,
}

/// A regular grid of disk points `origin + (i, j)·step`, `i < nx`, `j < ny` (row-major
/// output, row `j`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceWindow {
    /// The point of index `(0, 0)`.
    pub origin: DVec2,
    /// Grid spacing (disk units).
    pub step: f64,
    /// Points along `s`.
    pub nx: usize,
    /// Points along `t`.
    pub ny: usize,
}

impl ReferenceWindow {
    /// The disk point of index `(i, j)`.
    pub fn point(&self, i: usize, j: usize) -> DVec2 {
        self.origin + DVec2::new(i as f64, j as f64) * self.step
    }

    /// All points, row-major.
    pub fn points(&self) -> Vec<DVec2> {
        (0..self.ny)
            .flat_map(|j| (0..self.nx).map(move |i| self.point(i, j)))
            .collect()
    }
}

/// `D̂` over a window with per-point standard errors.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowEstimate {
    /// `D̂` at each window point, row-major.
    pub values: Vec<f64>,
    /// Standard error of each value.
    pub std_errors: Vec<f64>,
    /// Fraction of samples that landed on ⊥ (a Monte Carlo estimate of `mass(⊥)`).
    pub invalid_fraction: f64,
    /// Samples drawn.
    pub samples: usize,
}

/// The Monte Carlo reference evaluator (`reference`).
#[derive(Clone, Debug)]
pub struct ReferenceEvaluator {
    mesh: MeshView<Arc<NormalMap>>,
    samples: usize,
    seed: u64,
}

/// The roughness kernel is splatted within `±SPLAT_KAPPA·σr`; beyond it `G_r < e⁻¹⁸` of its
/// peak (a relative bias below 1.6e-8).
const SPLAT_KAPPA: f64 = 6.0;

impl ReferenceEvaluator {
    /// `samples` footprint samples per query, from `seed`; subdivision `subdiv`.
    pub fn new(
        map: Arc<NormalMap>,
        subdiv: u32,
        samples: usize,
        seed: u64,
    ) -> Result<Self, SubdivisionError> {
        Ok(ReferenceEvaluator {
            mesh: MeshView::new(map, subdiv)?,
            samples: samples.max(1),
            seed,
        })
    }

    /// The mesh view.
    pub fn mesh(&self) -> &MeshView<Arc<NormalMap>> {
        &self.mesh
    }

    /// Draws the normals `n(x_i)` (`None` for ⊥) of chunk `chunk` of footprint samples.
    fn chunk_normals(
        &self,
        footprint: &Footprint,
        seed: u64,
        chunk: usize,
        count: usize,
        out: &mut Vec<Option<DVec2>>,
    ) {
        let cov = footprint.cov();
        let l11 = cov.x_axis.x.sqrt();
        let l21 = cov.x_axis.y / l11;
        let l22 = (cov.y_axis.y - l21 * l21).max(0.0).sqrt();
        let c = footprint.center();
        // Distinct seeds per chunk: PCG streams that share a state and differ only in the
        // increment are correlated.
        let chunk_seed = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (chunk as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let mut rng = Pcg32::new(chunk_seed, chunk as u64);
        out.clear();
        let h = footprint.half_vector_gradient();
        for _ in 0..count {
            let (z1, z2) = rng.normal_pair();
            let d = DVec2::new(l11 * z1, l21 * z1 + l22 * z2);
            let n = self.mesh.normal_at(c + d);
            // `G_r(n − s − H d)`: the sample's normal taken relative to its own target.
            out.push(if h == glam::DMat2::ZERO {
                n
            } else {
                n.map(|n| n - h * d)
            });
        }
    }

    /// `D̂(s)` with its standard error for one query (parallel over chunks).
    pub fn estimate(&self, query: &PndfQuery) -> Estimate {
        // A non-finite half vector sees no normal (0, not NaN).
        if !query.s.is_finite() {
            return Estimate {
                value: 0.0,
                std_error: 0.0,
            };
        }
        let window = ReferenceWindow {
            origin: query.s,
            step: 1.0,
            nx: 1,
            ny: 1,
        };
        let w = self.eval_window(
            &query.footprint,
            query.sigma_r,
            &window,
            self.samples,
            self.seed,
        );
        Estimate {
            value: w.values[0],
            std_error: w.std_errors[0],
        }
    }

    /// `D̂` at every point of `window` from one set of `samples` footprint samples: each
    /// sample splats `G_r` onto the window points within `±6σr` of its normal. Parallel over
    /// chunks of 65536 samples, each seeded from `(seed, chunk)`, so the result does not
    /// depend on the thread count.
    pub fn eval_window(
        &self,
        footprint: &Footprint,
        sigma_r: f64,
        window: &ReferenceWindow,
        samples: usize,
        seed: u64,
    ) -> WindowEstimate {
        let npts = window.nx * window.ny;
        // Below 1e-150 `G_r`'s peak 1/(2πσr²) is not representable: no finite estimate.
        if !(sigma_r > 1e-150 && sigma_r.is_finite()) || npts == 0 || samples == 0 {
            return WindowEstimate {
                values: vec![0.0; npts],
                std_errors: vec![0.0; npts],
                invalid_fraction: 0.0,
                samples: 0,
            };
        }
        let chunks = samples.div_ceil(CHUNK);
        let norm = 1.0 / (TAU * sigma_r * sigma_r);
        let inv2 = -0.5 / (sigma_r * sigma_r);
        let reach = SPLAT_KAPPA * sigma_r;
        let (sum, sum2, invalid) = (0..chunks)
            .into_par_iter()
            .map(|chunk| {
                let count = CHUNK.min(samples - chunk * CHUNK);
                let mut normals = Vec::with_capacity(count);
                self.chunk_normals(footprint, seed, chunk, count, &mut normals);
                let mut sum = vec![0.0; npts];
                let mut sum2 = vec![0.0; npts];
                let mut invalid = 0usize;
                let mut wx = Vec::new();
                let mut wy = Vec::new();
                for n in &normals {
                    let Some(n) = n else {
                        invalid += 1;
                        continue;
                    };
                    let rel = (*n - window.origin) / window.step;
                    let r = reach / window.step;
                    let i0 = ((rel.x - r).ceil().max(0.0)) as usize;
                    let i1 = ((rel.x + r).floor().min(window.nx as f64 - 1.0)).max(-1.0);
                    let j0 = ((rel.y - r).ceil().max(0.0)) as usize;
                    let j1 = ((rel.y + r).floor().min(window.ny as f64 - 1.0)).max(-1.0);
                    if i1 < i0 as f64 || j1 < j0 as f64 {
                        continue;
                    }
                    let (i1, j1) = (i1 as usize, j1 as usize);
                    wx.clear();
                    wy.clear();
                    for i in i0..=i1 {
                        let d = window.point(i, 0).x - n.x;
                        wx.push((inv2 * d * d).exp());
                    }
                    for j in j0..=j1 {
                        let d = window.point(0, j).y - n.y;
                        wy.push((inv2 * d * d).exp() * norm);
                    }
                    for (dj, &gy) in wy.iter().enumerate() {
                        let row = (j0 + dj) * window.nx + i0;
                        for (di, &gx) in wx.iter().enumerate() {
                            let g = gx * gy;
                            sum[row + di] += g;
                            sum2[row + di] += g * g;
                        }
                    }
                }
                (sum, sum2, invalid)
            })
            .reduce(
                || (vec![0.0; npts], vec![0.0; npts], 0usize),
                |mut a, b| {
                    for i in 0..npts {
                        a.0[i] += b.0[i];
                        a.1[i] += b.1[i];
                    }
                    (a.0, a.1, a.2 + b.2)
                },
            );
        let nf = samples as f64;
        let values: Vec<f64> = sum.iter().map(|v| v / nf).collect();
        let std_errors = sum
            .iter()
            .zip(&sum2)
            .map(|(s, s2)| {
                let mean = s / nf;
                let var = ((s2 / nf - mean * mean) * nf / (nf - 1.0).max(1.0)).max(0.0);
                (var / nf).sqrt()
            })
            .collect();
        WindowEstimate {
            values,
            std_errors,
            invalid_fraction: invalid as f64 / nf,
            samples,
        }
    }
}

impl PndfEvaluator for ReferenceEvaluator {
    fn name(&self) -> &'static str {
        "reference"
    }

    /// Nothing: the reference reads the map's interpolant directly.
    fn memory_bytes(&self) -> usize {
        0
    }

    fn eval(&self, query: &PndfQuery) -> f64 {
        self.estimate(query).value
    }

    fn eval_many(&self, footprint: &Footprint, sigma_r: f64, points: &[DVec2], out: &mut [f64]) {
        // One shared sample set for all points (common random numbers).
        let mut normals = Vec::new();
        let mut acc = vec![0.0; points.len()];
        if !(sigma_r > 1e-150 && sigma_r.is_finite()) {
            out.iter_mut().for_each(|o| *o = 0.0);
            return;
        }
        let norm = 1.0 / (TAU * sigma_r * sigma_r);
        let chunks = self.samples.div_ceil(CHUNK);
        for chunk in 0..chunks {
            let count = CHUNK.min(self.samples - chunk * CHUNK);
            self.chunk_normals(footprint, self.seed, chunk, count, &mut normals);
            for n in normals.iter().flatten() {
                for (a, p) in acc.iter_mut().zip(points) {
                    *a += (-0.5 * (*n - *p).length_squared() / (sigma_r * sigma_r)).exp() * norm;
                }
            }
        }
        for (o, a) in out.iter_mut().zip(acc) {
            *o = if a.is_finite() {
                a / self.samples as f64
            } else {
                0.0
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::normal_map::{Addressing, Texel};

    #[test]
    fn constant_map_reference_is_roughness_kernel_and_window_matches_points() {
        let map = Arc::new(
            NormalMap::from_texels(4, 4, vec![Texel::Valid([0.1, -0.2]); 16], Addressing::Wrap)
                .unwrap(),
        );
        let r = ReferenceEvaluator::new(map, 4, 10_000, 1).unwrap();
        let fp = Footprint::isotropic(DVec2::new(2.0, 2.0), 3.0).unwrap();
        let sr = 0.05;
        let s = DVec2::new(0.13, -0.17);
        let e = r.estimate(&PndfQuery {
            footprint: fp,
            sigma_r: sr,
            s,
        });
        let g = (-0.5 * (s - DVec2::new(0.1, -0.2)).length_squared() / (sr * sr)).exp()
            / (TAU * sr * sr);
        assert!((e.value / g - 1.0).abs() < 1e-6, "{} vs {g}", e.value);
        assert!(e.std_error < 1e-6 * g);
        // eval_many with the same seed equals the window estimate at the same points.
        let win = ReferenceWindow {
            origin: DVec2::new(0.0, -0.3),
            step: 0.05,
            nx: 5,
            ny: 5,
        };
        let w = r.eval_window(&fp, sr, &win, 10_000, 1);
        let mut out = vec![0.0; 25];
        r.eval_many(&fp, sr, &win.points(), &mut out);
        for (a, b) in w.values.iter().zip(&out) {
            // Beyond ±6σr the window drops G_r < e⁻¹⁸ of its peak.
            assert!((a - b).abs() <= 2e-8 / (TAU * sr * sr));
        }
    }
}
