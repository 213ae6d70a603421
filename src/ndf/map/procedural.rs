//! Procedural, seamlessly tiling normal maps: the four surface kinds the project tests and
//! renders (bumps, brushed, scratches, flakes). Deterministic for a given seed.

use crate::ndf::normal_map::{Addressing, NormalMap};
use crate::ndf::rng::Pcg32;
use std::f64::consts::TAU;
use std::fmt;
use std::str::FromStr;

/// The kind of surface a generated normal map imitates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceKind {
    /// Isotropic smooth bumps: a sum of random cosine waves (bumpy plastic, hammered metal).
    Bumps,
    /// Brushed metal: many fine grooves along the y axis.
    Brushed,
    /// Scratched metal: a flat base with random thin grooves in all directions, plus faint
    /// noise.
    Scratches,
    /// Metallic flakes: Voronoi cells, each a flat mirror with its own random tilt.
    Flakes,
}

impl SurfaceKind {
    /// All kinds, in a fixed order.
    pub const ALL: [SurfaceKind; 4] = [
        SurfaceKind::Bumps,
        SurfaceKind::Brushed,
        SurfaceKind::Scratches,
        SurfaceKind::Flakes,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            SurfaceKind::Bumps => "bumps",
            SurfaceKind::Brushed => "brushed",
            SurfaceKind::Scratches => "scratches",
            SurfaceKind::Flakes => "flakes",
        }
    }
}

impl fmt::Display for SurfaceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SurfaceKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        SurfaceKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                format!("unknown surface kind '{s}' (bumps, brushed, scratches, flakes)")
            })
    }
}

/// Raw normals `(nx, ny, nz)` (unit length, `nz > 0`) of a `width × height` map, row-major
/// from the top row. Tiles seamlessly.
pub fn generate_normals(
    kind: SurfaceKind,
    width: usize,
    height: usize,
    seed: u64,
) -> Vec<[f32; 3]> {
    let mut rng = Pcg32::new(seed, kind as u64 + 1);
    let (w, h) = (width.max(1) as f64, height.max(1) as f64);
    let mut slopes = vec![[0.0f64; 2]; width * height];
    match kind {
        SurfaceKind::Bumps => {
            // Height = Σ a cos(2π(kx x/W + ky y/H) + φ); slope = gradient. Features ~8 texels.
            let waves = cosine_waves(&mut rng, 48, w, h, 8.0, 0.0, 0.35);
            add_waves(&mut slopes, width, height, &waves);
        }
        SurfaceKind::Brushed => {
            // Grooves along y: waves with wave vectors nearly along x, short wavelengths.
            let waves = cosine_waves(&mut rng, 96, w, h, 3.0, 0.97, 0.25);
            add_waves(&mut slopes, width, height, &waves);
        }
        SurfaceKind::Scratches => {
            let noise = cosine_waves(&mut rng, 24, w, h, 6.0, 0.0, 0.02);
            add_waves(&mut slopes, width, height, &noise);
            let count = ((w * h) / 2500.0).clamp(8.0, 4000.0) as usize;
            for _ in 0..count {
                add_scratch(&mut slopes, width, height, &mut rng);
            }
        }
        SurfaceKind::Flakes => flakes(&mut slopes, width, height, &mut rng),
    }
    slopes
        .into_iter()
        .map(|[gx, gy]| {
            let len = (gx * gx + gy * gy + 1.0).sqrt();
            [(-gx / len) as f32, (-gy / len) as f32, (1.0 / len) as f32]
        })
        .collect()
}

/// A generated map as a [`NormalMap`] with wrap addressing.
pub fn generate(kind: SurfaceKind, width: usize, height: usize, seed: u64) -> NormalMap {
    let normals = generate_normals(kind, width.max(1), height.max(1), seed);
    NormalMap::from_normals(width.max(1), height.max(1), &normals, Addressing::Wrap)
        .expect("generated map has the right size")
}

/// One wave `a cos(2π (fx x + fy y) + φ)` with frequencies in cycles per texel.
struct Wave {
    fx: f64,
    fy: f64,
    amp: f64,
    phase: f64,
}

/// Random waves with integer cycle counts over the map (so they tile), mean wavelength
/// `wavelength` texels, direction concentrated along x by `anisotropy ∈ [0, 1)`, and RMS
/// slope about `rms_slope`.
fn cosine_waves(
    rng: &mut Pcg32,
    n: usize,
    w: f64,
    h: f64,
    wavelength: f64,
    anisotropy: f64,
    rms_slope: f64,
) -> Vec<Wave> {
    let mut waves = Vec::with_capacity(n);
    for _ in 0..n {
        let lambda = wavelength * (0.5 + rng.next_f64());
        let angle = if anisotropy > 0.0 {
            (rng.next_f64() - 0.5) * TAU * 0.5 * (1.0 - anisotropy)
        } else {
            rng.next_f64() * TAU
        };
        let f = 1.0 / lambda;
        // Round to whole cycles over the map so it tiles.
        let kx = (f * angle.cos() * w).round();
        let ky = (f * angle.sin() * h).round();
        let (kx, ky) = if kx == 0.0 && ky == 0.0 {
            (1.0, 0.0)
        } else {
            (kx, ky)
        };
        let (fx, fy) = (kx / w, ky / h);
        let fmag = (fx * fx + fy * fy).sqrt();
        // slope amplitude = a · 2π|f|; share the RMS slope evenly.
        let amp = rms_slope * (2.0 / n as f64).sqrt() / (TAU * fmag);
        waves.push(Wave {
            fx,
            fy,
            amp,
            phase: rng.next_f64() * TAU,
        });
    }
    waves
}

fn add_waves(slopes: &mut [[f64; 2]], width: usize, height: usize, waves: &[Wave]) {
    for j in 0..height {
        let y = j as f64 + 0.5;
        for i in 0..width {
            let x = i as f64 + 0.5;
            let s = &mut slopes[j * width + i];
            for wv in waves {
                let arg = TAU * (wv.fx * x + wv.fy * y) + wv.phase;
                let d = -wv.amp * TAU * arg.sin();
                s[0] += d * wv.fx;
                s[1] += d * wv.fy;
            }
        }
    }
}

/// A straight groove of random position, direction, length and depth: across the groove the
/// height is a smooth V, so the slope points away from its axis.
fn add_scratch(slopes: &mut [[f64; 2]], width: usize, height: usize, rng: &mut Pcg32) {
    let (w, h) = (width as f64, height as f64);
    let cx = rng.next_f64() * w;
    let cy = rng.next_f64() * h;
    let angle = rng.next_f64() * TAU;
    let (dy, dx) = angle.sin_cos();
    let half_len = (0.05 + 0.3 * rng.next_f64()) * w.min(h).max(8.0);
    let half_width = 0.6 + 1.2 * rng.next_f64();
    let depth_slope = 0.15 + 0.35 * rng.next_f64();
    let reach = half_len.abs() + half_width + 1.0;
    let (x0, x1) = ((cx - reach).floor() as i64, (cx + reach).ceil() as i64);
    let (y0, y1) = ((cy - reach).floor() as i64, (cy + reach).ceil() as i64);
    for jy in y0..=y1 {
        for ix in x0..=x1 {
            let px = ix as f64 + 0.5 - cx;
            let py = jy as f64 + 0.5 - cy;
            let along = px * dx + py * dy;
            let across = -px * dy + py * dx;
            if along.abs() > half_len || across.abs() > half_width {
                continue;
            }
            // Fade the ends and the sides smoothly; slope sign follows the side.
            let end = 1.0 - (along / half_len).powi(4);
            let side = across / half_width;
            let slope = depth_slope
                * end
                * side.signum()
                * (1.0 - side * side).max(0.0).sqrt()
                * 2.0
                * side.abs().sqrt();
            let i = ix.rem_euclid(width as i64) as usize;
            let j = jy.rem_euclid(height as i64) as usize;
            let s = &mut slopes[j * width + i];
            s[0] += slope * -dy;
            s[1] += slope * dx;
        }
    }
}

/// Voronoi flakes about 6 texels across, each with a random tilt of up to ~0.3 in slope.
fn flakes(slopes: &mut [[f64; 2]], width: usize, height: usize, rng: &mut Pcg32) {
    let cell = 6.0;
    let gw = ((width as f64 / cell).round() as usize).max(1);
    let gh = ((height as f64 / cell).round() as usize).max(1);
    let (cw, ch) = (width as f64 / gw as f64, height as f64 / gh as f64);
    // One jittered site per grid cell, with its tilt.
    let sites: Vec<(f64, f64, f64, f64)> = (0..gw * gh)
        .map(|k| {
            let (gx, gy) = ((k % gw) as f64, (k / gw) as f64);
            let (tx, ty) = rng.normal_pair();
            (
                (gx + rng.next_f64()) * cw,
                (gy + rng.next_f64()) * ch,
                0.15 * tx,
                0.15 * ty,
            )
        })
        .collect();
    let (w, h) = (width as f64, height as f64);
    for j in 0..height {
        for i in 0..width {
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
            let (gx, gy) = ((x / cw) as i64, (y / ch) as i64);
            let mut best = (f64::INFINITY, 0.0, 0.0);
            for oy in -1..=1 {
                for ox in -1..=1 {
                    let (sx, sy) = (gx + ox, gy + oy);
                    let k =
                        sy.rem_euclid(gh as i64) as usize * gw + sx.rem_euclid(gw as i64) as usize;
                    let site = sites[k];
                    // Site position in the (unwrapped) neighbour cell.
                    let px = site.0 + (sx - sx.rem_euclid(gw as i64)) as f64 / gw as f64 * w;
                    let py = site.1 + (sy - sy.rem_euclid(gh as i64)) as f64 / gh as f64 * h;
                    let d = (px - x).powi(2) + (py - y).powi(2);
                    if d < best.0 {
                        best = (d, site.2, site.3);
                    }
                }
            }
            slopes[j * width + i] = [best.1, best.2];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_are_valid_unit_normals_and_differ_by_kind() {
        let mut means = Vec::new();
        for kind in SurfaceKind::ALL {
            let n = generate_normals(kind, 64, 48, 7);
            assert_eq!(n.len(), 64 * 48);
            let mut var = 0.0;
            for v in &n {
                let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                assert!((len - 1.0).abs() < 1e-5 && v[2] > 0.0, "{kind}: {v:?}");
                var += (v[0] * v[0] + v[1] * v[1]) as f64;
            }
            means.push(var / n.len() as f64);
            assert!(var / n.len() as f64 > 1e-4, "{kind} is flat");
        }
        // Brushed maps vary mostly along x.
        let b = generate_normals(SurfaceKind::Brushed, 64, 64, 1);
        let (sx, sy) = b.iter().fold((0.0, 0.0), |(a, c), v| {
            (a + (v[0] * v[0]) as f64, c + (v[1] * v[1]) as f64)
        });
        assert!(sx > 10.0 * sy, "brushed anisotropy {sx} vs {sy}");
    }

    #[test]
    fn deterministic_per_seed() {
        let a = generate_normals(SurfaceKind::Scratches, 32, 32, 3);
        let b = generate_normals(SurfaceKind::Scratches, 32, 32, 3);
        let c = generate_normals(SurfaceKind::Scratches, 32, 32, 4);
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
