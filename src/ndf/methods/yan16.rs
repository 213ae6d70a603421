//! Yan et al. 2016's position-normal Gaussian elements (`yan16`), built from our field.
//!
//! The map is covered by `rate × rate` elements per texel on the grid `uᵢ = (a + ½) h`,
//! `h = 1/rate` texels. Element `i` is a Gaussian in position, `G_h(u − uᵢ)` with
//! `σh = h / √(8 ln 2)` (full width at half maximum equal to the spacing, as the paper sets
//! it), weight `h²` (so `Σᵢ h² G_h(u − uᵢ) ≈ 1`), and a normal linear in position,
//! `nᵢ(u) = n₀ + J (u − uᵢ)`, with `n₀` and `J = ∂n/∂u` the value and derivatives of our
//! Catmull–Rom bicubic (the field whose samples `exact`'s mesh interpolates, mesh.rs) at
//! `uᵢ`. Then
//!
//! `D(s) = Σᵢ h² ∫ G_p(u) G_h(u − uᵢ) G_r(nᵢ(u) − s) du`,
//!
//! a product of Gaussians in `u`, in closed form per element: with `v = u − uᵢ`,
//! `d = c − uᵢ`, `e = s − n₀`, `P = Σ⁻¹`, `A = P + I/σh² + JᵀJ/σr²`, `b = P d + Jᵀe/σr²`,
//! `q = dᵀP d + |e|²/σr²`, an element adds
//! `h² · 2π/√det A · exp(−½ (q − bᵀA⁻¹b)) / ((2π)³ √det Σ · σh² σr²)`.
//!
//! Elements whose 4×4 texel stencil holds a ⊥ texel carry no mass.
//!
//! **Pruning.** Instead of the paper's 32×32 normal-space grid with a k-d tree of 4-D boxes
//! per cell, elements are grouped in tiles of `TILE × TILE`, each with the normal box of its
//! elements' `n₀ ± |J|·4σh` (f32, rounded outwards). A query visits the tiles whose texel box
//! meets the footprint box `c ± 3·√diag Σ` (the paper's ±3σ) and whose normal box meets
//! `s ± 4σr`. One flat level suffices because the box is capped (below), so a query touches
//! at most `(2·3·128·rate/TILE)²` tiles, and the tiles need 1/TILE² of the element storage,
//! where the paper's grid + trees store every element once per touched cell.
//!
//! **Cap.** As in the paper, `3σ` of the footprint is capped at [`MAX_THREE_SIGMA`] texels
//! along each axis; a larger footprint is answered by `smooth` (one Gaussian lobe) and
//! counted in `capped_queries`.
//!
//! **Known deviations** (tests/ndf_peers.rs measures them): the ±3σ box drops up to 1.1 % of
//! the footprint mass; the partition of unity `Σ h² G_h` ripples by about ±6 % within a
//! texel, which footprints of σ ≥ 1 texel average out; clamp maps have elements on the map
//! only (footprint mass beyond the edge is dropped, where `exact` stretches the edge ring).

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::mesh::{catmull_rom_weights, clamp_to_disk};
use crate::ndf::normal_map::{Addressing, NormalMap, Texel};
use crate::ndf::smooth::SmoothEvaluator;
use glam::{DMat2, DVec2};
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Elements per texel side by default.
pub const DEFAULT_RATE: u32 = 4;
/// Largest elements-per-texel-side rate accepted.
pub const MAX_RATE: u32 = 16;
/// Largest element storage accepted (bytes): 2 GiB, a 2048² map at rate 4 needs 1.6 GB.
pub const MAX_ELEMENT_BYTES: usize = 2 << 30;
/// Largest footprint `3σ` per axis (texels) evaluated with elements, as in the paper.
pub const MAX_THREE_SIGMA: f64 = 128.0;
/// Elements per tile side.
pub const TILE: usize = 8;
/// Footprint cut-off (standard deviations), the paper's.
const KAPPA_P: f64 = 3.0;
/// Normal-space widening of a tile's box in `σh` and `σr`.
const KAPPA_N: f64 = 4.0;

/// One element: `n₀` and `J = [∂n/∂x, ∂n/∂y]` (columns), disk units per texel. ⊥ elements
/// have a NaN `n₀`.
#[derive(Clone, Copy, Debug)]
struct Element {
    n0: [f32; 2],
    jac: [f32; 4],
}

/// Why the elements could not be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Yan16Error {
    /// The rate is outside `1..=MAX_RATE`.
    Rate(u32),
    /// The element storage would exceed [`MAX_ELEMENT_BYTES`].
    TooLarge {
        width: usize,
        height: usize,
        rate: u32,
        bytes: u128,
    },
}

impl fmt::Display for Yan16Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Yan16Error::Rate(r) => write!(f, "yan16 rate {r} is outside 1..={MAX_RATE}"),
            Yan16Error::TooLarge {
                width,
                height,
                rate,
                bytes,
            } => write!(
                f,
                "yan16 elements of a {width}×{height} map at rate {rate} need {bytes} bytes, \
                 more than the {MAX_ELEMENT_BYTES}-byte cap (lower the rate)"
            ),
        }
    }
}

impl std::error::Error for Yan16Error {}

/// The `yan16` evaluator.
pub struct Yan16Evaluator {
    width: usize,
    height: usize,
    addressing: Addressing,
    rate: usize,
    /// Elements per axis (`width·rate`, `height·rate`).
    n: [usize; 2],
    elements: Vec<Element>,
    /// Tiles per axis.
    tiles: [usize; 2],
    /// Per tile `[s_min, t_min, s_max, t_max]` of `n₀ ± |J|·4σh`; empty for all-⊥ tiles.
    tile_bounds: Vec<[f32; 4]>,
    sigma_h: f64,
    fallback: SmoothEvaluator,
    capped: AtomicU64,
    build_seconds: f64,
}

/// The Catmull–Rom weights' derivatives at `u`.
fn catmull_rom_derivatives(u: f64) -> [f64; 4] {
    let u2 = u * u;
    [
        0.5 * (-3.0 * u2 + 4.0 * u - 1.0),
        0.5 * (9.0 * u2 - 10.0 * u),
        0.5 * (-9.0 * u2 + 8.0 * u + 1.0),
        0.5 * (3.0 * u2 - 2.0 * u),
    ]
}

/// Value and derivatives of the bicubic at texel-space `x`, or `None` when a stencil texel
/// is ⊥.
fn bicubic(map: &NormalMap, x: DVec2) -> Option<(DVec2, DVec2, DVec2)> {
    let (ci, cj) = ((x.x - 0.5).floor(), (x.y - 0.5).floor());
    let (fx, fy) = (x.x - 0.5 - ci, x.y - 0.5 - cj);
    let (wx, wy) = (catmull_rom_weights(fx), catmull_rom_weights(fy));
    let (dx, dy) = (catmull_rom_derivatives(fx), catmull_rom_derivatives(fy));
    let (ci, cj) = (ci as i64, cj as i64);
    let (mut n, mut nx, mut ny) = (DVec2::ZERO, DVec2::ZERO, DVec2::ZERO);
    for m in 0..4 {
        let (mut r, mut rd) = (DVec2::ZERO, DVec2::ZERO);
        for l in 0..4 {
            let v = match map.texel(ci - 1 + l as i64, cj - 1 + m as i64) {
                Texel::Valid([s, t]) => DVec2::new(s as f64, t as f64),
                Texel::Invalid => return None,
            };
            r += v * wx[l];
            rd += v * dx[l];
        }
        n += r * wy[m];
        nx += rd * wy[m];
        ny += r * dy[m];
    }
    Some((clamp_to_disk(n), nx, ny))
}

impl Yan16Evaluator {
    /// Builds `rate × rate` elements per texel of `map` (parallel over element rows), after
    /// checking their storage against [`MAX_ELEMENT_BYTES`].
    pub fn new(map: Arc<NormalMap>, rate: u32) -> Result<Self, Yan16Error> {
        if rate == 0 || rate > MAX_RATE {
            return Err(Yan16Error::Rate(rate));
        }
        let (width, height) = (map.width(), map.height());
        let bytes = width as u128
            * height as u128
            * (rate as u128).pow(2)
            * std::mem::size_of::<Element>() as u128;
        if bytes > MAX_ELEMENT_BYTES as u128 {
            return Err(Yan16Error::TooLarge {
                width,
                height,
                rate,
                bytes,
            });
        }
        let start = std::time::Instant::now();
        let r = rate as usize;
        let n = [width * r, height * r];
        let h = 1.0 / rate as f64;
        let sigma_h = h / (8.0 * std::f64::consts::LN_2).sqrt();
        let mut elements = vec![
            Element {
                n0: [f32::NAN; 2],
                jac: [0.0; 4],
            };
            n[0] * n[1]
        ];
        elements
            .par_chunks_mut(n[0])
            .enumerate()
            .for_each(|(b, row)| {
                for (a, e) in row.iter_mut().enumerate() {
                    let u = DVec2::new((a as f64 + 0.5) * h, (b as f64 + 0.5) * h);
                    if let Some((v, dx, dy)) = bicubic(&map, u) {
                        *e = Element {
                            n0: [v.x as f32, v.y as f32],
                            jac: [dx.x as f32, dx.y as f32, dy.x as f32, dy.y as f32],
                        };
                    }
                }
            });
        let tiles = [n[0].div_ceil(TILE), n[1].div_ceil(TILE)];
        let tile_bounds: Vec<[f32; 4]> = (0..tiles[0] * tiles[1])
            .into_par_iter()
            .map(|t| {
                let (tx, ty) = (t % tiles[0], t / tiles[0]);
                let mut bd = [
                    f32::INFINITY,
                    f32::INFINITY,
                    f32::NEG_INFINITY,
                    f32::NEG_INFINITY,
                ];
                for b in ty * TILE..((ty + 1) * TILE).min(n[1]) {
                    for a in tx * TILE..((tx + 1) * TILE).min(n[0]) {
                        let e = &elements[b * n[0] + a];
                        if e.n0[0].is_nan() {
                            continue;
                        }
                        let j = e.jac.map(f64::from);
                        let spread = KAPPA_N * sigma_h * (j[0].hypot(j[2]) + j[1].hypot(j[3]));
                        let (s, t) = (e.n0[0] as f64, e.n0[1] as f64);
                        bd[0] = bd[0].min((s - spread - 1e-6) as f32);
                        bd[1] = bd[1].min((t - spread - 1e-6) as f32);
                        bd[2] = bd[2].max((s + spread + 1e-6) as f32);
                        bd[3] = bd[3].max((t + spread + 1e-6) as f32);
                    }
                }
                bd
            })
            .collect();
        let fallback = SmoothEvaluator::new(map.clone());
        Ok(Yan16Evaluator {
            width,
            height,
            addressing: map.addressing(),
            rate: r,
            n,
            elements,
            tiles,
            tile_bounds,
            sigma_h,
            fallback,
            capped: AtomicU64::new(0),
            build_seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// Wall-clock seconds the construction took.
    pub fn build_seconds(&self) -> f64 {
        self.build_seconds
    }

    /// Elements per texel side.
    pub fn rate(&self) -> usize {
        self.rate
    }

    /// The elements' position standard deviation `σh` (texels).
    pub fn sigma_h(&self) -> f64 {
        self.sigma_h
    }

    /// Sum over the elements of tile `(tx, ty)` (wrapped indices), shifted by `shift` texels.
    #[allow(clippy::too_many_arguments)]
    fn tile_sum(
        &self,
        tx: usize,
        ty: usize,
        shift: DVec2,
        c: DVec2,
        p: DMat2,
        s: DVec2,
        sr: f64,
    ) -> f64 {
        let h = 1.0 / self.rate as f64;
        let inv_h2 = 1.0 / (self.sigma_h * self.sigma_h);
        let inv_r2 = 1.0 / (sr * sr);
        let mut sum = 0.0;
        for b in ty * TILE..((ty + 1) * TILE).min(self.n[1]) {
            for a in tx * TILE..((tx + 1) * TILE).min(self.n[0]) {
                let el = &self.elements[b * self.n[0] + a];
                if el.n0[0].is_nan() {
                    continue;
                }
                let ui = DVec2::new((a as f64 + 0.5) * h, (b as f64 + 0.5) * h) + shift;
                let d = c - ui;
                let e = s - DVec2::new(el.n0[0] as f64, el.n0[1] as f64);
                let j = el.jac.map(f64::from);
                let jm = DMat2::from_cols(DVec2::new(j[0], j[1]), DVec2::new(j[2], j[3]));
                let jt = jm.transpose();
                let a_mat = p + DMat2::from_diagonal(DVec2::splat(inv_h2)) + jt * jm * inv_r2;
                let bv = p * d + jt * e * inv_r2;
                let q = d.dot(p * d) + e.length_squared() * inv_r2;
                let det = a_mat.determinant();
                let expo = q - bv.dot(a_mat.inverse() * bv);
                sum += (-0.5 * expo.max(0.0)).exp() / det.sqrt();
            }
        }
        sum
    }
}

impl PndfEvaluator for Yan16Evaluator {
    fn name(&self) -> &'static str {
        "yan16"
    }

    /// Heap bytes of the elements, the tile boxes and the fallback's pyramid.
    fn memory_bytes(&self) -> usize {
        self.elements.len() * std::mem::size_of::<Element>()
            + self.tile_bounds.len() * std::mem::size_of::<[f32; 4]>()
            + self.fallback.memory_bytes()
    }

    fn capped_queries(&self) -> u64 {
        self.capped.load(Ordering::Relaxed)
    }

    fn eval(&self, query: &PndfQuery) -> f64 {
        let (fp, sr, s) = (&query.footprint, query.sigma_r, query.s);
        if !(sr > 0.0 && sr.is_finite() && s.is_finite()) {
            return 0.0;
        }
        let half = fp.box_half_extent(KAPPA_P);
        if half.max_element() > MAX_THREE_SIGMA || !half.is_finite() {
            self.capped.fetch_add(1, Ordering::Relaxed);
            return self.fallback.eval(query);
        }
        let c = fp.center();
        let cov = fp.cov();
        let p = cov.inverse();
        let (lo, hi) = (c - half, c + half);
        let (slo, shi) = (s - KAPPA_N * sr, s + KAPPA_N * sr);
        let tile_texels = TILE as f64 / self.rate as f64;
        let size = DVec2::new(self.width as f64, self.height as f64);
        let wrap = self.addressing == Addressing::Wrap;
        let mut sum = 0.0;
        // Periods the box meets (one for clamp), then the tiles of each period it meets.
        let periods = |axis: usize| -> (i64, i64) {
            if wrap {
                (
                    (lo[axis] / size[axis]).floor() as i64,
                    (hi[axis] / size[axis]).floor() as i64,
                )
            } else {
                (0, 0)
            }
        };
        let tile_range = |axis: usize, period: i64| -> (usize, usize) {
            let off = period as f64 * size[axis];
            let last = self.tiles[axis] as f64 - 1.0;
            let t0 = ((lo[axis] - off) / tile_texels).floor().clamp(0.0, last);
            let t1 = ((hi[axis] - off) / tile_texels).floor().clamp(-1.0, last);
            (t0 as usize, (t1 + 1.0) as usize)
        };
        let ((p0x, p1x), (p0y, p1y)) = (periods(0), periods(1));
        for py in p0y..=p1y {
            let (ty0, ty1) = tile_range(1, py);
            for px in p0x..=p1x {
                let (tx0, tx1) = tile_range(0, px);
                let shift = DVec2::new(px as f64, py as f64) * size;
                for ty in ty0..ty1 {
                    for tx in tx0..tx1 {
                        let bd = self.tile_bounds[ty * self.tiles[0] + tx];
                        if bd[0] as f64 > shi.x
                            || (bd[2] as f64) < slo.x
                            || bd[1] as f64 > shi.y
                            || (bd[3] as f64) < slo.y
                        {
                            continue;
                        }
                        sum += self.tile_sum(tx, ty, shift, c, p, s, sr);
                    }
                }
            }
        }
        let h2 = 1.0 / (self.rate * self.rate) as f64;
        let norm =
            h2 * TAU / (TAU.powi(3) * cov.determinant().sqrt() * self.sigma_h.powi(2) * sr * sr);
        let d = sum * norm;
        if d.is_finite() {
            d
        } else {
            0.0
        }
    }
}
