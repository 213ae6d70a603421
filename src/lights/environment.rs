//! Environment lights: radiance arriving from infinitely far away, as a function of the
//! direction `d` a ray travels (from the scene out to the environment).
//!
//! Lat-long (equirectangular) convention, Mitsuba 3's `envmap`: in the environment's own
//! frame a direction `d` has `u = atan2(d.x, −d.z) / 2π` (wrapped into `[0, 1)`) and
//! `v = acos(d.y) / π`. Pixel column `⌊u·W⌋`, row `⌊v·H⌋` counted from the image top, so
//! the top row is `+y` (up), the left edge `u = 0` looks along `−z`, `u = ¼` along `+x`, the
//! centre column along `+z`. World directions are turned into the environment frame by the
//! inverse of its `rotation`. Lookups are nearest-pixel, so radiance is piecewise constant
//! and the importance-sampling density (∝ pixel luminance · sin θ of the row centre, in
//! `(u, v)`) is exactly the one [`Environment::pdf`] reports:
//! `pdf(ω) = p(u, v) / (2π² sin θ)`.

use super::distribution::{Distribution1D, Distribution2D};
use glam::{DMat3, DVec3};
use std::f64::consts::PI;

/// Largest environment map, pixels (2^24, e.g. 4096 × 4096 or 5792 × 2896): the RGB pixels
/// (12 bytes) and sampling tables (≈ 16 bytes) stay under 0.5 GiB.
pub const MAX_ENV_PIXELS: usize = 1 << 24;
/// Side of the table a procedural sky is tabulated on (`2N × N` pixels).
pub const SKY_ROWS: usize = 512;

/// Relative luminance weights (Rec. 709) the map's importance sampling uses.
const LUMINANCE: DVec3 = DVec3::new(0.2126, 0.7152, 0.0722);

/// A pixel belongs to a map's peaks only if its luminance exceeds this multiple of the map's
/// mean luminance over the sphere.
pub const PEAK_CONTRAST: f64 = 16.0;
/// The peaks' total solid angle is at most that of a cap of this angular radius (degrees):
/// only the brightest pixels covering it can be peaks.
pub const PEAK_MAX_RADIUS_DEG: f64 = 5.0;

/// Linear RGB radiance from every direction.
#[derive(Clone, Debug, PartialEq)]
pub enum Environment {
    /// The same radiance (W/(m²·sr), RGB) everywhere; sampled uniformly over the sphere.
    Constant { radiance: DVec3 },
    /// A lat-long image.
    Map(EnvironmentMap),
}

/// A lat-long radiance image with its sampling distribution.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentMap {
    width: usize,
    height: usize,
    /// Radiance per pixel (already multiplied by the scale), row-major from the top.
    pixels: Vec<DVec3>,
    /// Environment frame → world.
    to_world: DMat3,
    distribution: Distribution2D,
    /// The bright, small part of the map, split off as a light of its own (`None`: no pixel
    /// qualifies).
    peaks: Option<Box<EnvironmentPeaks>>,
}

/// An environment map's peaks: its pixels brighter than a threshold luminance `t`
/// ([`PEAK_CONTRAST`] × the map's mean luminance, raised if needed until the brighter
/// pixels cover at most a cap of [`PEAK_MAX_RADIUS_DEG`]). A peak pixel of luminance
/// `Y > t` keeps `t/Y` of its radiance in the map's rest and gives `1 − t/Y` to the peaks,
/// so rest + peaks is the map, pixel by pixel, and the rest is nowhere brighter than `t`.
/// The peaks are importance sampled on their own: a pixel ∝ its peak luminance · sin θ of
/// its row centre, then uniformly in `(u, v)` inside it, which is
/// `pdf(ω) = P_i W H / (2π² sin θ)` for pixel `i` of probability `P_i`.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentPeaks {
    /// The threshold luminance `t`.
    threshold: f64,
    /// Row-major indices of the peak pixels, ascending.
    pixels: Vec<usize>,
    /// The share `1 − t/Y` of each peak pixel's radiance that belongs to the peaks.
    share: Vec<f64>,
    /// Over `pixels`: peak luminance · sin θ of the row centre.
    distribution: Distribution1D,
    /// Total solid angle of the peak pixels, steradians.
    solid_angle: f64,
    /// The peaks' share of the map's power (luminance · solid angle).
    power_fraction: f64,
}

impl EnvironmentPeaks {
    /// Finds the peaks of a `width × height` map of `pixels` (radiance, row-major); `None`
    /// when no pixel qualifies.
    fn find(width: usize, height: usize, pixels: &[DVec3]) -> Option<EnvironmentPeaks> {
        let luminance = |k: usize| pixels[k].dot(LUMINANCE);
        let omega: Vec<f64> = (0..height)
            .map(|r| pixel_solid_angle(r, width, height))
            .collect();
        let power: f64 = (0..pixels.len())
            .map(|k| luminance(k) * omega[k / width])
            .sum();
        let contrast = PEAK_CONTRAST * power / (4.0 * PI);
        // Candidates, brightest first; the threshold rises until they cover at most the cap.
        let mut candidates: Vec<usize> = (0..pixels.len())
            .filter(|&k| luminance(k) > contrast)
            .collect();
        candidates.sort_unstable_by(|&a, &b| luminance(b).total_cmp(&luminance(a)));
        let max_solid_angle = 2.0 * PI * (1.0 - PEAK_MAX_RADIUS_DEG.to_radians().cos());
        let mut threshold = contrast;
        let mut covered = 0.0;
        for &k in &candidates {
            covered += omega[k / width];
            if covered > max_solid_angle {
                threshold = luminance(k);
                break;
            }
        }
        let mut peak: Vec<usize> = candidates
            .into_iter()
            .filter(|&k| luminance(k) > threshold)
            .collect();
        if peak.is_empty() || power <= 0.0 {
            return None;
        }
        peak.sort_unstable();
        let share: Vec<f64> = peak
            .iter()
            .map(|&k| 1.0 - threshold / luminance(k))
            .collect();
        let weights: Vec<f64> = peak
            .iter()
            .zip(&share)
            .map(|(&k, s)| luminance(k) * s * row_sin_theta(k / width, height))
            .collect();
        let peak_power: f64 = peak
            .iter()
            .zip(&share)
            .map(|(&k, s)| luminance(k) * s * omega[k / width])
            .sum();
        Some(EnvironmentPeaks {
            threshold,
            solid_angle: peak.iter().map(|&k| omega[k / width]).sum(),
            distribution: Distribution1D::new(weights).ok()?,
            pixels: peak,
            share,
            power_fraction: peak_power / power,
        })
    }

    /// Number of peak pixels.
    pub fn len(&self) -> usize {
        self.pixels.len()
    }

    /// Whether there are no peak pixels (never: a map without peaks has none of these).
    pub fn is_empty(&self) -> bool {
        self.pixels.is_empty()
    }

    /// The threshold luminance `t` above which pixels are split.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// The angular radius (radians) of the cap whose solid angle is the peak pixels' total.
    pub fn angular_radius(&self) -> f64 {
        (1.0 - self.solid_angle / (2.0 * PI))
            .clamp(-1.0, 1.0)
            .acos()
    }

    /// The peaks' share of the map's power (luminance · solid angle).
    pub fn power_fraction(&self) -> f64 {
        self.power_fraction
    }

    /// The peaks' share of row-major pixel `k`'s radiance (0 for other pixels).
    fn share_of(&self, k: usize) -> f64 {
        self.pixels.binary_search(&k).map_or(0.0, |i| self.share[i])
    }
}

/// The solid angle (sr) of a pixel in row `row` of a `width × height` lat-long map:
/// `(2π / W)(cos θ_top − cos θ_bottom)`.
fn pixel_solid_angle(row: usize, width: usize, height: usize) -> f64 {
    let cos = |r: usize| (PI * r as f64 / height as f64).cos();
    2.0 * PI / width as f64 * (cos(row) - cos(row + 1))
}

impl EnvironmentMap {
    /// A map of `width × height` RGB radiance pixels (row-major from the top row), each
    /// multiplied by `scale`, turned by `to_world` (a rotation). Every pixel must be finite
    /// and ≥ 0, and some pixel non-zero.
    pub fn new(
        width: usize,
        height: usize,
        pixels: Vec<DVec3>,
        scale: f64,
        to_world: DMat3,
    ) -> Result<Self, String> {
        if width == 0 || height == 0 || width.saturating_mul(height) > MAX_ENV_PIXELS {
            return Err(format!(
                "an environment map of {width}×{height} pixels must have 1..={MAX_ENV_PIXELS} \
                 pixels"
            ));
        }
        if pixels.len() != width * height {
            return Err(format!(
                "{} pixels given for a {width}×{height} map",
                pixels.len()
            ));
        }
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(format!("scale must be finite and ≥ 0, got {scale:?}"));
        }
        if let Some(k) = pixels
            .iter()
            .position(|p| !(p.is_finite() && p.min_element() >= 0.0))
        {
            return Err(format!(
                "pixel ({}, {}) is {}; radiance must be finite and ≥ 0",
                k % width,
                k / width,
                pixels[k]
            ));
        }
        let pixels: Vec<DVec3> = pixels.into_iter().map(|p| p * scale).collect();
        let weights: Vec<f64> = pixels
            .iter()
            .enumerate()
            .map(|(k, p)| p.dot(LUMINANCE) * row_sin_theta(k / width, height))
            .collect();
        let distribution = Distribution2D::new(&weights, width, height)
            .map_err(|e| format!("environment map: {e}"))?;
        let peaks = EnvironmentPeaks::find(width, height, &pixels).map(Box::new);
        Ok(EnvironmentMap {
            width,
            height,
            pixels,
            to_world,
            distribution,
            peaks,
        })
    }

    /// The same map without its peak split: every pixel belongs to the rest (for comparing
    /// renders with and without it).
    pub fn without_peaks(mut self) -> Self {
        self.peaks = None;
        self
    }

    /// The map's peaks, `None` when no pixel is bright and small enough.
    pub fn peaks(&self) -> Option<&EnvironmentPeaks> {
        self.peaks.as_deref()
    }

    /// A procedural sky tabulated on `2·SKY_ROWS × SKY_ROWS` pixels (see [`Sky`]).
    pub fn sky(sky: &Sky) -> Result<Self, String> {
        let (w, h) = (2 * SKY_ROWS, SKY_ROWS);
        let pixels = (0..w * h)
            .map(|k| {
                let u = ((k % w) as f64 + 0.5) / w as f64;
                let v = ((k / w) as f64 + 0.5) / h as f64;
                sky.radiance(direction_of(u, v))
            })
            .collect();
        Self::new(w, h, pixels, 1.0, DMat3::IDENTITY)
    }

    /// The largest channel of any pixel (radiance after the scale).
    pub fn max_radiance(&self) -> f64 {
        self.pixels
            .iter()
            .map(|p| p.max_element())
            .fold(0.0, f64::max)
    }

    /// Size in pixels `(width, height)`.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    fn pixel(&self, local: DVec3) -> DVec3 {
        self.pixels[self.pixel_index(local)]
    }

    /// The row-major index of the pixel a unit direction (environment frame) looks up.
    fn pixel_index(&self, local: DVec3) -> usize {
        let [u, v] = uv_of(local);
        let col = ((u * self.width as f64) as usize).min(self.width - 1);
        let row = ((v * self.height as f64) as usize).min(self.height - 1);
        row * self.width + col
    }

    /// The radiance seen along unit world direction `d`, split into `(rest, peaks)`; their
    /// sum is [`Environment::le`] (the peaks part is zero off the peak pixels and for a
    /// map without peaks).
    pub fn le_split(&self, d: DVec3) -> (DVec3, DVec3) {
        let k = self.pixel_index(self.to_world.transpose() * d);
        let le = self.pixels[k];
        match &self.peaks {
            Some(peaks) => {
                let peak = le * peaks.share_of(k);
                (le - peak, peak)
            }
            None => (le, DVec3::ZERO),
        }
    }

    /// A direction `wi` (unit, world) towards the peaks drawn from `u ∈ [0, 1)²`, the peaks'
    /// radiance there and its solid-angle density; `None` for a map without peaks and at
    /// the poles.
    pub fn sample_peaks(&self, u: [f64; 2]) -> Option<(DVec3, DVec3, f64)> {
        let peaks = self.peaks.as_deref()?;
        let (_, _, i, offset) = peaks.distribution.sample(u[0]);
        let k = peaks.pixels[i];
        let (col, row) = (k % self.width, k / self.width);
        let x = (col as f64 + offset) / self.width as f64;
        let y = ((row as f64 + u[1]) / self.height as f64).min(1.0 - f64::EPSILON);
        let sin_theta = (PI * y).sin();
        let p = peaks.distribution.cell_probability(i);
        if p <= 0.0 || sin_theta <= 0.0 {
            return None;
        }
        let pdf = p * (self.width * self.height) as f64 / (2.0 * PI * PI * sin_theta);
        let wi = self.to_world * direction_of(x, y);
        Some((wi, self.pixels[k] * peaks.share[i], pdf))
    }

    /// Solid-angle density with which [`Self::sample_peaks`] yields unit direction `wi`.
    pub fn pdf_peaks(&self, wi: DVec3) -> f64 {
        let Some(peaks) = &self.peaks else {
            return 0.0;
        };
        let local = self.to_world.transpose() * wi;
        let sin_theta = (1.0 - local.y * local.y).max(0.0).sqrt();
        let Ok(i) = peaks.pixels.binary_search(&self.pixel_index(local)) else {
            return 0.0;
        };
        if sin_theta <= 0.0 {
            return 0.0;
        }
        peaks.distribution.cell_probability(i) * (self.width * self.height) as f64
            / (2.0 * PI * PI * sin_theta)
    }
}

/// A simple analytic sky: `horizon` blending to `zenith` with `√(height)` above the
/// horizon, a uniform `ground` below it, and an optional sun disk of angular radius
/// `sun_radius` (radians) and radiance `sun_radiance` around `sun_direction` (unit, towards
/// the sun) added on top. All radiances are linear RGB, W/(m²·sr).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sky {
    pub zenith: DVec3,
    pub horizon: DVec3,
    pub ground: DVec3,
    pub sun_direction: DVec3,
    pub sun_radius: f64,
    pub sun_radiance: DVec3,
}

impl Sky {
    /// Radiance arriving from direction `d` (unit, world frame, `+y` up).
    pub fn radiance(&self, d: DVec3) -> DVec3 {
        let mut l = if d.y >= 0.0 {
            self.horizon.lerp(self.zenith, d.y.sqrt())
        } else {
            self.ground
        };
        if d.dot(self.sun_direction) >= self.sun_radius.cos() {
            l += self.sun_radiance;
        }
        l
    }
}

/// `sin θ` at the centre of row `row` of `height` rows.
fn row_sin_theta(row: usize, height: usize) -> f64 {
    (PI * (row as f64 + 0.5) / height as f64).sin()
}

/// The lat-long coordinates `[u, v] ∈ [0, 1)²` of a unit direction in the environment
/// frame.
pub fn uv_of(d: DVec3) -> [f64; 2] {
    let mut u = d.x.atan2(-d.z) / (2.0 * PI);
    if u < 0.0 {
        u += 1.0;
    }
    let v = d.y.clamp(-1.0, 1.0).acos() / PI;
    [u.min(1.0 - f64::EPSILON), v.min(1.0 - f64::EPSILON)]
}

/// The unit direction (environment frame) of lat-long coordinates `(u, v)`.
pub fn direction_of(u: f64, v: f64) -> DVec3 {
    let (sin_phi, cos_phi) = (2.0 * PI * u).sin_cos();
    let (sin_theta, cos_theta) = (PI * v).sin_cos();
    DVec3::new(sin_phi * sin_theta, cos_theta, -cos_phi * sin_theta)
}

impl Environment {
    /// Radiance arriving along `-d`, i.e. seen by a ray travelling along unit `d`.
    pub fn le(&self, d: DVec3) -> DVec3 {
        match self {
            Environment::Constant { radiance } => *radiance,
            Environment::Map(m) => m.pixel(m.to_world.transpose() * d),
        }
    }

    /// A direction `wi` (unit, world) drawn from `u ∈ [0, 1)²`, its radiance and its
    /// solid-angle density; `None` at the poles of a map, where the density is singular.
    pub fn sample(&self, u: [f64; 2]) -> Option<(DVec3, DVec3, f64)> {
        match self {
            Environment::Constant { radiance } => {
                let z = 1.0 - 2.0 * u[1];
                let r = (1.0 - z * z).max(0.0).sqrt();
                let (s, c) = (2.0 * PI * u[0]).sin_cos();
                Some((DVec3::new(r * c, r * s, z), *radiance, 1.0 / (4.0 * PI)))
            }
            Environment::Map(m) => {
                let ([x, y], pdf_uv, (col, row)) = m.distribution.sample(u);
                let sin_theta = (PI * y).sin();
                if pdf_uv <= 0.0 || sin_theta <= 0.0 {
                    return None;
                }
                let wi = m.to_world * direction_of(x, y);
                let le = m.pixels[row * m.width + col];
                Some((wi, le, pdf_uv / (2.0 * PI * PI * sin_theta)))
            }
        }
    }

    /// Solid-angle density with which [`Self::sample`] yields unit direction `wi`.
    pub fn pdf(&self, wi: DVec3) -> f64 {
        match self {
            Environment::Constant { .. } => 1.0 / (4.0 * PI),
            Environment::Map(m) => {
                let local = m.to_world.transpose() * wi;
                let sin_theta = (1.0 - local.y * local.y).max(0.0).sqrt();
                if sin_theta <= 0.0 {
                    return 0.0;
                }
                m.distribution.pdf(uv_of(local)) / (2.0 * PI * PI * sin_theta)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lights::distribution::tests::{chi_square, chi_square_bound};
    use crate::ndf::rng::Pcg32;

    /// A dim 16×8 map with one bright pixel at column 5, row 2.
    /// `∫ pdf dω` over pixel `k` of a `w × h` lat-long map, by a 6×6 midpoint rule in
    /// `(u, v)` (`dω = 2π² sin θ du dv`); `pdf` of map-local directions.
    fn pixel_probability(k: usize, w: usize, h: usize, pdf: impl Fn(DVec3) -> f64) -> f64 {
        let m = 6;
        let (c, r) = (k % w, k / w);
        let mut p = 0.0;
        for i in 0..m {
            for j in 0..m {
                let u = (c as f64 + (i as f64 + 0.5) / m as f64) / w as f64;
                let v = (r as f64 + (j as f64 + 0.5) / m as f64) / h as f64;
                let jac = 2.0 * PI * PI * (PI * v).sin();
                p += pdf(direction_of(u, v)) * jac / (m * m * w * h) as f64;
            }
        }
        p
    }

    fn spot_map(to_world: DMat3) -> EnvironmentMap {
        let (w, h) = (16, 8);
        let mut px = vec![DVec3::splat(0.1); w * h];
        px[2 * w + 5] = DVec3::new(50.0, 40.0, 30.0);
        EnvironmentMap::new(w, h, px, 2.0, to_world).unwrap()
    }

    #[test]
    fn lat_long_convention_is_mitsubas() {
        let (w, h) = (8, 4);
        // Pixel value = its index, so a lookup tells which pixel answered.
        let px = (0..w * h).map(|k| DVec3::splat(k as f64 + 1.0)).collect();
        let env = Environment::Map(EnvironmentMap::new(w, h, px, 1.0, DMat3::IDENTITY).unwrap());
        let index = |d: DVec3| env.le(d.normalize()).x as usize - 1;
        // +y is the top row; −z the left column, +x a quarter across, +z the centre.
        assert_eq!(index(DVec3::new(0.0, 1.0, -0.01)) / w, 0);
        assert_eq!(index(DVec3::new(0.0, -1.0, -0.01)) / w, h - 1);
        let row1 = |col: usize| w + col;
        assert_eq!(index(DVec3::new(0.01, 0.3, -1.0)), row1(0));
        assert_eq!(index(DVec3::new(-0.01, 0.3, -1.0)), row1(w - 1));
        assert_eq!(index(DVec3::new(1.0, 0.3, 0.01)), row1(w / 4));
        assert_eq!(index(DVec3::new(-0.01, 0.3, 1.0)), row1(w / 2));
        assert_eq!(index(DVec3::new(-1.0, 0.3, 0.01)), row1(3 * w / 4 - 1));
        for (u, v) in [(0.1, 0.2), (0.6, 0.9), (0.99, 0.5)] {
            let [u2, v2] = uv_of(direction_of(u, v));
            assert!((u2 - u).abs() < 1e-12 && (v2 - v).abs() < 1e-12);
        }
    }

    #[test]
    fn map_sampling_matches_pdf_by_chi_square() {
        let env = Environment::Map(spot_map(DMat3::IDENTITY));
        let (w, h) = (16, 8);
        let mut rng = Pcg32::new(7, 1);
        let n = 300_000;
        let mut counts = vec![0.0; w * h];
        for _ in 0..n {
            let (wi, le, pdf) = env.sample([rng.next_f64(), rng.next_f64()]).unwrap();
            assert!(
                (pdf - env.pdf(wi)).abs() <= 1e-6 * pdf,
                "{pdf} vs {}",
                env.pdf(wi)
            );
            assert_eq!(le, env.le(wi));
            let [u, v] = uv_of(wi);
            counts[(v * h as f64) as usize * w + (u * w as f64) as usize] += 1.0;
        }
        // Expected counts: ∫ pdf dω over each pixel, from `pdf` alone.
        let expected: Vec<f64> = (0..w * h)
            .map(|k| pixel_probability(k, w, h, |d| env.pdf(d)) * n as f64)
            .collect();
        let total: f64 = expected.iter().sum::<f64>() / n as f64;
        assert!((total - 1.0).abs() < 2e-3, "∫ pdf dω = {total}");
        let (stat, dof) = chi_square(&counts, &expected);
        assert!(stat < chi_square_bound(dof), "χ² {stat} dof {dof}");
        // The bright pixel gets most samples; a uniform-sphere density fails the test.
        assert!(counts[2 * w + 5] > 0.5 * n as f64);
        let uniform: Vec<f64> = (0..w * h)
            .map(|k| {
                let r = k / w;
                let band = ((PI * r as f64 / h as f64).cos()
                    - (PI * (r + 1) as f64 / h as f64).cos())
                    / 2.0;
                band / w as f64 * n as f64
            })
            .collect();
        let (bad, dof) = chi_square(&counts, &uniform);
        assert!(bad > chi_square_bound(dof));
    }

    #[test]
    fn pdf_integrates_to_one_over_the_sphere() {
        // Midpoint rule in (cos θ, φ), a grid not aligned with the pixels.
        let rot = DMat3::from_rotation_y(0.7) * DMat3::from_rotation_x(0.3);
        for env in [
            Environment::Map(spot_map(rot)),
            Environment::Constant {
                radiance: DVec3::ONE,
            },
        ] {
            let (nz, nphi) = (400, 800);
            let mut total = 0.0;
            for i in 0..nz {
                let z = -1.0 + 2.0 * (i as f64 + 0.5) / nz as f64;
                let r = (1.0 - z * z).sqrt();
                for j in 0..nphi {
                    let phi = 2.0 * PI * (j as f64 + 0.5) / nphi as f64;
                    let d = DVec3::new(r * phi.cos(), z, r * phi.sin());
                    total += env.pdf(d) * 4.0 * PI / (nz * nphi) as f64;
                }
            }
            assert!((total - 1.0).abs() < 5e-3, "{total}");
        }
    }

    #[test]
    fn rotation_turns_lookups_and_samples() {
        let rot = DMat3::from_rotation_y(1.1);
        let (a, b) = (
            Environment::Map(spot_map(DMat3::IDENTITY)),
            Environment::Map(spot_map(rot)),
        );
        let mut rng = Pcg32::new(2, 2);
        for _ in 0..100 {
            let u = [rng.next_f64(), rng.next_f64()];
            let (wa, la, pa) = a.sample(u).unwrap();
            let (wb, lb, pb) = b.sample(u).unwrap();
            assert!((rot * wa - wb).length() < 1e-12);
            assert_eq!(la, lb);
            assert!((pa - pb).abs() < 1e-9 * pa);
            assert_eq!(b.le(wb), la);
        }
    }

    #[test]
    fn bad_maps_are_refused() {
        let e = EnvironmentMap::new(2, 1, vec![DVec3::ZERO; 2], 1.0, DMat3::IDENTITY);
        assert!(e.unwrap_err().contains("zero"));
        let e = EnvironmentMap::new(2, 1, vec![DVec3::ONE, -DVec3::X], 1.0, DMat3::IDENTITY);
        assert!(e.unwrap_err().contains("pixel (1, 0)"));
        assert!(EnvironmentMap::new(0, 1, vec![], 1.0, DMat3::IDENTITY).is_err());
        assert!(EnvironmentMap::new(1, 1, vec![DVec3::ONE], f64::NAN, DMat3::IDENTITY).is_err());
    }

    /// A sky tabulated on 1024 × 512 pixels with a sun of `radius` degrees and radiance
    /// `sun` (0: no sun).
    fn sky_map(radius: f64, sun: f64) -> (Sky, EnvironmentMap) {
        let sky = Sky {
            zenith: DVec3::new(0.1, 0.2, 0.6),
            horizon: DVec3::splat(0.8),
            ground: DVec3::splat(0.1),
            sun_direction: DVec3::new(0.3, 0.8, -0.5).normalize(),
            sun_radius: radius.to_radians(),
            sun_radiance: DVec3::splat(sun),
        };
        (sky, EnvironmentMap::sky(&sky).unwrap())
    }

    /// The sun of a sky map is its peaks: every peak pixel is in the sun disk and every sun
    /// pixel is a peak; rest + peaks is the map pixel by pixel, the rest is nowhere brighter
    /// than the threshold, and the power fraction is the sum over the pixels. Controls: a
    /// sky without a sun, a constant map and a sun larger than the cap have no peaks or
    /// only its brightest part.
    #[test]
    fn peaks_are_the_sun_and_the_split_sums_to_the_map() {
        let (sky, map) = sky_map(1.0, 2000.0);
        let peaks = map.peaks().expect("the sun is a peak");
        let (w, h) = map.size();
        let (mut in_sun, mut power, mut peak_power) = (0, 0.0, 0.0);
        for k in 0..w * h {
            let (c, r) = (k % w, k / w);
            let d = direction_of((c as f64 + 0.5) / w as f64, (r as f64 + 0.5) / h as f64);
            let le = map.pixels[k];
            let (rest, peak) = map.le_split(d);
            assert!(((rest + peak) - le).abs().max_element() <= 1e-13 * le.max_element());
            assert!(rest.dot(LUMINANCE) <= peaks.threshold() * (1.0 + 1e-12));
            let sun = d.dot(sky.sun_direction) >= sky.sun_radius.cos();
            in_sun += sun as usize;
            assert_eq!(peak != DVec3::ZERO, sun, "pixel ({c}, {r})");
            let omega = pixel_solid_angle(r, w, h);
            power += le.dot(LUMINANCE) * omega;
            peak_power += peak.dot(LUMINANCE) * omega;
        }
        assert_eq!(peaks.len(), in_sun);
        assert!(in_sun > 10, "{in_sun} sun pixels");
        let fraction = peak_power / power;
        assert!(
            (peaks.power_fraction() - fraction).abs() < 1e-9,
            "{fraction}"
        );
        // The sun (2000 × 9.6e-4 sr) against the sky and ground (≈ 3.5 W/m²).
        assert!(fraction > 0.3, "the sun's power fraction: {fraction}");
        let radius = peaks.angular_radius().to_degrees();
        assert!((0.9..1.1).contains(&radius), "radius {radius}°");
        // Controls.
        assert!(sky_map(1.0, 0.0).1.peaks().is_none());
        let flat = EnvironmentMap::new(64, 32, vec![DVec3::ONE; 2048], 1.0, DMat3::IDENTITY);
        assert!(flat.unwrap().peaks().is_none());
        let (big, map) = sky_map(12.0, 2000.0);
        let peaks = map.peaks().expect("the brightest part of a large sun");
        assert!(peaks.angular_radius() <= PEAK_MAX_RADIUS_DEG.to_radians() * 1.001);
        let sun_pixels = (0..w * h)
            .filter(|k| {
                let (c, r) = (k % w, k / w);
                let d = direction_of((c as f64 + 0.5) / w as f64, (r as f64 + 0.5) / h as f64);
                d.dot(big.sun_direction) >= big.sun_radius.cos()
            })
            .count();
        assert!(peaks.len() < sun_pixels, "{} of {sun_pixels}", peaks.len());
        assert!(map.without_peaks().peaks().is_none());
    }

    /// Sampling the peaks follows `pdf_peaks` (χ² over the peak pixels, counts expected from
    /// a midpoint rule of the pdf), lands only on peak pixels with the peaks' radiance there,
    /// and the pdf integrates to one over the sphere. Negative control: counts ∝ the pixels'
    /// whole luminance (not their peak share) fail the χ² test.
    #[test]
    fn peak_sampling_matches_its_pdf() {
        // Six bright pixels of different brightness on a dim 256 × 128 map, so that their
        // peak shares `1 − t/Y` differ (0.3 to 0.99).
        let rot = DMat3::from_rotation_y(0.4);
        let (w, h) = (256, 128);
        let mut px = vec![DVec3::ONE; w * h];
        for (i, y) in [25.0, 50.0, 100.0, 400.0, 800.0, 1600.0]
            .into_iter()
            .enumerate()
        {
            px[(20 + 15 * i) * w + 40 + 31 * i] = DVec3::splat(y);
        }
        let map = EnvironmentMap::new(w, h, px, 1.0, rot).expect("a valid map");
        let peaks = map.peaks().unwrap();
        assert_eq!(peaks.len(), 6);
        let mut rng = Pcg32::new(8, 3);
        let n = 200_000;
        let mut counts = vec![0.0; peaks.len()];
        for _ in 0..n {
            let (wi, le, pdf) = map.sample_peaks([rng.next_f64(), rng.next_f64()]).unwrap();
            assert!((pdf - map.pdf_peaks(wi)).abs() <= 1e-6 * pdf);
            assert_eq!(le, map.le_split(wi).1);
            let k = map.pixel_index(rot.transpose() * wi);
            counts[peaks.pixels.binary_search(&k).expect("a peak pixel")] += 1.0;
        }
        let expected: Vec<f64> = peaks
            .pixels
            .iter()
            .map(|&k| pixel_probability(k, w, h, |d| map.pdf_peaks(rot * d)) * n as f64)
            .collect();
        let total: f64 = expected.iter().sum::<f64>() / n as f64;
        assert!((total - 1.0).abs() < 2e-3, "∫ pdf dω = {total}");
        let (stat, dof) = chi_square(&counts, &expected);
        assert!(stat < chi_square_bound(dof), "χ² {stat} dof {dof}");
        let whole: Vec<f64> = peaks
            .pixels
            .iter()
            .map(|&k| map.pixels[k].dot(LUMINANCE) * row_sin_theta(k / w, h))
            .collect();
        let sum: f64 = whole.iter().sum();
        let whole: Vec<f64> = whole.iter().map(|x| x / sum * n as f64).collect();
        let (bad, dof) = chi_square(&counts, &whole);
        assert!(bad > chi_square_bound(dof), "control χ² {bad}");
        // Off the peaks the density is zero; a map without peaks samples none.
        assert_eq!(map.pdf_peaks(rot * direction_of(0.5, 0.5)), 0.0);
        assert!(map
            .clone()
            .without_peaks()
            .sample_peaks([0.5, 0.5])
            .is_none());
    }

    #[test]
    fn sky_is_brighter_up_has_a_sun_and_a_ground() {
        let sky = Sky {
            zenith: DVec3::new(0.1, 0.2, 0.6),
            horizon: DVec3::splat(0.8),
            ground: DVec3::splat(0.1),
            sun_direction: DVec3::new(0.0, 1.0, 1.0).normalize(),
            sun_radius: 2f64.to_radians(),
            sun_radiance: DVec3::splat(1e4),
        };
        assert_eq!(sky.radiance(DVec3::Y), sky.zenith);
        assert_eq!(sky.radiance(DVec3::X), sky.horizon);
        assert_eq!(sky.radiance(-DVec3::Y), sky.ground);
        let sun = sky.radiance(sky.sun_direction);
        assert!(sun.x > 1e4);
        let env = Environment::Map(EnvironmentMap::sky(&sky).unwrap());
        assert!(env.le(sky.sun_direction).x > 1e4);
        // Importance sampling finds the sun: it holds ≈ 90 % of the power.
        let mut rng = Pcg32::new(5, 5);
        let hits = (0..2000)
            .filter(|_| {
                let (wi, _, _) = env.sample([rng.next_f64(), rng.next_f64()]).unwrap();
                wi.dot(sky.sun_direction) > 3f64.to_radians().cos()
            })
            .count();
        assert!(hits > 1500, "{hits}");
    }
}
