//! Procedural, seamlessly tiling normal maps: the surface kinds the project tests and
//! renders (bumps, brushed, scratches, flakes, rough, hammered). Deterministic for a given seed, and
//! the same on any number of threads (rows are generated in parallel, each texel by the same
//! arithmetic).

use crate::ndf::normal_map::{
    decode_normal, Addressing, EncodedRows, MapBuilder, NormalMap, Precision, Texel,
};
use crate::ndf::rng::Pcg32;
use rayon::prelude::*;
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
    /// A Gaussian random surface with wide slopes (sandblasted or hammered metal): 1024
    /// cosines with integer wave numbers, wavelengths log-uniform in 16–256 texels, slope
    /// standard deviation 0.4 per axis. Its normals spread over much of the disk, so a small
    /// `σr` sees sparse glints.
    Rough,
    /// Hammered metal: smooth, shallow dents — 256 cosines, wavelengths log-uniform in
    /// 32–256 texels, slope standard deviation 0.06 per axis. Its normals change little from
    /// one texel to the next, so a pixel sees a nearly linear field: the regime where the
    /// half vector's turning across the pixel matters most.
    Hammered,
}

impl SurfaceKind {
    /// The kinds the tests and benchmarks sweep, in a fixed order (every kind but
    /// [`SurfaceKind::Hammered`], which the image-space comparisons use).
    pub const ALL: [SurfaceKind; 5] = [
        SurfaceKind::Bumps,
        SurfaceKind::Brushed,
        SurfaceKind::Scratches,
        SurfaceKind::Flakes,
        SurfaceKind::Rough,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            SurfaceKind::Bumps => "bumps",
            SurfaceKind::Brushed => "brushed",
            SurfaceKind::Scratches => "scratches",
            SurfaceKind::Flakes => "flakes",
            SurfaceKind::Rough => "rough",
            SurfaceKind::Hammered => "hammered",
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
            .chain([SurfaceKind::Hammered])
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown surface kind '{s}' (bumps, brushed, scratches, flakes, rough, \
                     hammered)"
                )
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
    let generator = Generator::new(kind, width, height, seed);
    let mut normals = Vec::with_capacity(width * height);
    generator.for_each_band(
        BAND_ROWS,
        |_, slopes| slopes.iter().map(|&g| slope_normal(g)).collect::<Vec<_>>(),
        |_, band| normals.extend(band),
    );
    normals
}

/// A generated map as a lossless [`NormalMap`] with wrap addressing
/// ([`generate_with_precision`] at [`Precision::Exact`]).
pub fn generate(kind: SurfaceKind, width: usize, height: usize, seed: u64) -> NormalMap {
    generate_with_precision(kind, width, height, seed, Precision::Exact)
}

/// A generated map stored at `precision`, with wrap addressing, streamed band by band into
/// the storage (no full-map buffer of slopes or normals); bands are decoded and encoded on
/// the threads that compute them.
pub fn generate_with_precision(
    kind: SurfaceKind,
    width: usize,
    height: usize,
    seed: u64,
    precision: Precision,
) -> NormalMap {
    let (width, height) = (width.max(1), height.max(1));
    let generator = Generator::new(kind, width, height, seed);
    let mut builder = MapBuilder::new(width, height, precision);
    generator.for_each_band(
        BAND_ROWS,
        |_, slopes| {
            // Neighbours often share a slope (a flake's texels): its texel is reused when the
            // bits are the same (so −0 and 0 stay apart).
            let mut previous: Option<([u64; 2], Texel)> = None;
            let texels: Vec<Texel> = slopes
                .iter()
                .map(|&g| match previous {
                    Some((p, t)) if p == g.map(f64::to_bits) => t,
                    _ => {
                        let t = decode_normal(slope_normal(g));
                        previous = Some((g.map(f64::to_bits), t));
                        t
                    }
                })
                .collect();
            EncodedRows::encode(width, &texels, precision)
        },
        |_, rows| builder.push_encoded(rows),
    );
    builder.finish(Addressing::Wrap)
}

/// Rows per band the generators produce at a time: a multiple of the map's storage block,
/// and few enough that a band's slopes stay in a core's cache at 4096 texels a row (the
/// scratches write them out of order).
const BAND_ROWS: usize = 16;

/// The unit normal `(−gx, −gy, 1) / |·|` of a height field with slope `(gx, gy)`.
#[inline]
fn slope_normal([gx, gy]: [f64; 2]) -> [f32; 3] {
    let len = (gx * gx + gy * gy + 1.0).sqrt();
    [(-gx / len) as f32, (-gy / len) as f32, (1.0 / len) as f32]
}

/// What a kind's map is made of, drawn from the seed once; any band of rows is then
/// computed from it alone, each texel by the same arithmetic whatever the band.
struct Generator {
    width: usize,
    height: usize,
    waves: Vec<Wave>,
    scratches: Vec<Scratch>,
    flakes: Option<Flakes>,
    /// The row transform of the waves, for a power-of-two width.
    fft: Option<Fft>,
}

impl Generator {
    fn new(kind: SurfaceKind, width: usize, height: usize, seed: u64) -> Self {
        let mut rng = Pcg32::new(seed, kind as u64 + 1);
        let (w, h) = (width.max(1) as f64, height.max(1) as f64);
        let mut g = Generator {
            width,
            height,
            waves: Vec::new(),
            scratches: Vec::new(),
            flakes: None,
            fft: None,
        };
        match kind {
            SurfaceKind::Bumps => {
                // Height = Σ a cos(2π(kx x/W + ky y/H) + φ); slope = gradient. Features ~8
                // texels.
                g.waves = cosine_waves(&mut rng, 48, w, h, 8.0, 0.0, 0.35);
            }
            SurfaceKind::Brushed => {
                // Grooves along y: waves with wave vectors nearly along x, short wavelengths.
                g.waves = cosine_waves(&mut rng, 96, w, h, 3.0, 0.97, 0.25);
            }
            SurfaceKind::Scratches => {
                g.waves = cosine_waves(&mut rng, 24, w, h, 6.0, 0.0, 0.02);
                let count = ((w * h) / 2500.0).clamp(8.0, 4000.0) as usize;
                g.scratches = (0..count)
                    .map(|_| Scratch::new(width, height, &mut rng))
                    .collect();
            }
            SurfaceKind::Flakes => g.flakes = Some(Flakes::new(width, height, &mut rng)),
            SurfaceKind::Rough => {
                g.waves = log_uniform_waves(&mut rng, 1024, w, h, (16.0, 256.0), 0.4);
            }
            SurfaceKind::Hammered => {
                g.waves = log_uniform_waves(&mut rng, 256, w, h, (32.0, 256.0), 0.06);
            }
        }
        if !g.waves.is_empty() && width.is_power_of_two() {
            g.fft = Some(Fft::new(width));
        }
        g
    }

    /// For consecutive bands of up to `rows` rows from the top: `make(first_row, slopes)`
    /// on the band's slopes `(∂h/∂x, ∂h/∂y)` (row-major), a few bands at a time in
    /// parallel, and `consume(first_row, made)` in band order, one group of bands while the
    /// next is made.
    fn for_each_band<T: Send>(
        &self,
        rows: usize,
        make: impl Fn(usize, &[[f64; 2]]) -> T + Sync,
        mut consume: impl FnMut(usize, T) + Send,
    ) {
        let rows = rows.max(1);
        let starts: Vec<usize> = (0..self.height).step_by(rows).collect();
        let in_flight = 4 * rayon::current_num_threads().max(1);
        let mut made: Vec<(usize, T)> = Vec::new();
        for group in starts.chunks(in_flight) {
            let previous = std::mem::take(&mut made);
            let consume = &mut consume;
            made = rayon::join(
                move || {
                    previous
                        .into_iter()
                        .for_each(|(j0, band)| consume(j0, band))
                },
                || {
                    group
                        .par_iter()
                        .map_init(Vec::new, |slopes, &j0| {
                            self.band(j0, (j0 + rows).min(self.height), slopes);
                            (j0, make(j0, slopes))
                        })
                        .collect()
                },
            )
            .1;
        }
        made.into_iter().for_each(|(j0, band)| consume(j0, band));
    }

    /// The slopes of rows `j0..j1` into `slopes` (its old contents dropped, its memory kept).
    fn band(&self, j0: usize, j1: usize, slopes: &mut Vec<[f64; 2]>) {
        slopes.clear();
        slopes.resize((j1 - j0) * self.width, [0.0; 2]);
        add_waves(slopes, self.width, j0, &self.waves, self.fft.as_ref());
        for scratch in &self.scratches {
            scratch.add(slopes, self.width, self.height, j0, j1);
        }
        if let Some(flakes) = &self.flakes {
            flakes.fill(slopes, self.width, j0);
        }
    }
}

/// One wave `a cos(2π (fx x + fy y) + φ)` with frequencies in cycles per texel.
struct Wave {
    fx: f64,
    fy: f64,
    amp: f64,
    phase: f64,
}

/// A wave of `(cx, cy)` cycles over a `w × h` map rounded to whole cycles, so it tiles
/// (`(1, 0)` when both round to 0): its frequencies in cycles per texel and their magnitude.
fn whole_cycles(cx: f64, cy: f64, w: f64, h: f64) -> (f64, f64, f64) {
    let (kx, ky) = (cx.round(), cy.round());
    let (kx, ky) = if kx == 0.0 && ky == 0.0 {
        (1.0, 0.0)
    } else {
        (kx, ky)
    };
    let (fx, fy) = (kx / w, ky / h);
    (fx, fy, (fx * fx + fy * fy).sqrt())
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
        let (fx, fy, fmag) = whole_cycles(f * angle.cos() * w, f * angle.sin() * h, w, h);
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

/// Adds the slopes of `waves` to the rows from `j0` of a row-major map `width` texels wide
/// (`slopes` holds those rows): by rows of inverse
/// FFTs when the width is a power of two ([`add_waves_spectral`]), else wave by wave.
/// `fft` is the generator's transform of the width, when it is a power of two.
fn add_waves(slopes: &mut [[f64; 2]], width: usize, j0: usize, waves: &[Wave], fft: Option<&Fft>) {
    if waves.is_empty() {
        return;
    }
    match fft {
        Some(fft) => add_waves_spectral(slopes, width, j0, waves, fft),
        None => add_waves_direct(slopes, width, j0, waves),
    }
}

/// Adds the slopes of `waves` to the rows from `j0`, summed wave by wave at every texel.
fn add_waves_direct(slopes: &mut [[f64; 2]], width: usize, j0: usize, waves: &[Wave]) {
    slopes.chunks_mut(width).enumerate().for_each(|(j, row)| {
        let y = (j0 + j) as f64 + 0.5;
        for (i, s) in row.iter_mut().enumerate() {
            let x = i as f64 + 0.5;
            for wv in waves {
                let arg = TAU * (wv.fx * x + wv.fy * y) + wv.phase;
                let d = -wv.amp * TAU * arg.sin();
                s[0] += d * wv.fx;
                s[1] += d * wv.fy;
            }
        }
    });
}

/// Random waves with integer cycle counts over the map, isotropic directions, wavelengths
/// log-uniform in `lambda` (texels) and a total RMS slope of `rms_slope` per axis (each wave
/// carries an equal share of the slope variance).
fn log_uniform_waves(
    rng: &mut Pcg32,
    n: usize,
    w: f64,
    h: f64,
    lambda: (f64, f64),
    rms_slope: f64,
) -> Vec<Wave> {
    (0..n)
        .map(|_| {
            let l = lambda.0 * (lambda.1 / lambda.0).powf(rng.next_f64());
            let angle = rng.next_f64() * TAU;
            let (fx, fy, fmag) = whole_cycles(angle.cos() * w / l, angle.sin() * h / l, w, h);
            // A wave of slope amplitude a·2π|f| has slope variance (a·2π|f|)²/2, half of it
            // per axis on average: n waves share 2·rms_slope² each way.
            let amp = rms_slope * (4.0 / n as f64).sqrt() / (TAU * fmag);
            Wave {
                fx,
                fy,
                amp,
                phase: rng.next_f64() * TAU,
            }
        })
        .collect()
}

/// [`add_waves_direct`] for a power-of-two width: per row, the slopes `(∂h/∂x, ∂h/∂y)` as
/// the real and imaginary parts of one inverse FFT along x of the waves' spectrum at that
/// row, `O(W log W + waves)` per row instead of `O(W · waves)`. Agrees with the direct sum to
/// rounding.
fn add_waves_spectral(slopes: &mut [[f64; 2]], width: usize, j0: usize, waves: &[Wave], fft: &Fft) {
    let w = width as f64;
    let mut spectrum = vec![(0.0f64, 0.0f64); width];
    slopes.chunks_mut(width).enumerate().for_each(|(j, row)| {
        let y = (j0 + j) as f64 + 0.5;
        // slope_x + i·slope_y at column i is Σ_k S[k] e^{2πi k i / W}.
        spectrum.fill((0.0, 0.0));
        for wv in waves {
            // θ(i) = 2π kx i / W + α with α the phase at column 0's centre.
            let kx = (wv.fx * w).round() as i64;
            let alpha = TAU * (wv.fx * 0.5 + wv.fy * y) + wv.phase;
            // b·sin θ = −(i b/2) e^{iα} e^{iθ'} + (i b/2) e^{−iα} e^{−iθ'} for both
            // slope components at once: b = −a·2π·(fx + i fy).
            let (bx, by) = (-wv.amp * TAU * wv.fx, -wv.amp * TAU * wv.fy);
            let (sa, ca) = alpha.sin_cos();
            // −(i/2) e^{iα} = (sin α, −cos α)/2; multiply by (bx + i by).
            let (pr, pi) = (0.5 * sa, -0.5 * ca);
            let plus = (pr * bx - pi * by, pr * by + pi * bx);
            // (i/2) e^{−iα} = (sin α, cos α)/2.
            let (mr, mi) = (0.5 * sa, 0.5 * ca);
            let minus = (mr * bx - mi * by, mr * by + mi * bx);
            let kp = kx.rem_euclid(width as i64) as usize;
            let km = (-kx).rem_euclid(width as i64) as usize;
            spectrum[kp].0 += plus.0;
            spectrum[kp].1 += plus.1;
            spectrum[km].0 += minus.0;
            spectrum[km].1 += minus.1;
        }
        fft.inverse_unscaled(&mut spectrum);
        for (s, v) in row.iter_mut().zip(&spectrum) {
            s[0] += v.0;
            s[1] += v.1;
        }
    });
}

/// An iterative radix-2 FFT of one power-of-two length.
struct Fft {
    /// Where each position's value moves before the butterflies (bit reversal), as the
    /// pairs `(i, r)` with `i < r` to swap.
    swaps: Vec<(u32, u32)>,
    /// The butterflies' twiddles, stage by stage: for the stage joining halves of `m`
    /// values (`m = 1, 2, 4, …, n/2`), `e^{2πi k/(2m)}` for `k < m`, as `e^{2πi (k·n/2m)/n}`.
    twiddles: Vec<(f64, f64)>,
}

impl Fft {
    fn new(n: usize) -> Self {
        let bits = n.trailing_zeros();
        let swaps = if n > 1 {
            (0..n)
                .map(|i| (i, i.reverse_bits() >> (usize::BITS - bits)))
                .filter(|&(i, r)| r > i)
                .map(|(i, r)| (i as u32, r as u32))
                .collect()
        } else {
            Vec::new()
        };
        let root = |k: usize| {
            let (s, c) = (TAU * k as f64 / n as f64).sin_cos();
            (c, s)
        };
        let mut twiddles = Vec::with_capacity(n);
        let mut m = 1;
        while m < n {
            let step = n / (2 * m);
            twiddles.extend((0..m).map(|k| root(k * step)));
            m *= 2;
        }
        Fft { swaps, twiddles }
    }

    /// `x[i] ← Σ_k x[k] e^{+2πi k i/n}` (no 1/n; `x.len() = n`).
    fn inverse_unscaled(&self, x: &mut [(f64, f64)]) {
        for &(i, r) in &self.swaps {
            x.swap(i as usize, r as usize);
        }
        let mut m = 1;
        let mut twiddles = &self.twiddles[..];
        while m < x.len() {
            let (stage, rest) = twiddles.split_at(m);
            twiddles = rest;
            for pair in x.chunks_exact_mut(2 * m) {
                let (a, b) = pair.split_at_mut(m);
                for ((a, b), &(wr, wi)) in a.iter_mut().zip(b.iter_mut()).zip(stage) {
                    let ((ar, ai), (br, bi)) = (*a, *b);
                    let (tr, ti) = (br * wr - bi * wi, br * wi + bi * wr);
                    *a = (ar + tr, ai + ti);
                    *b = (ar - tr, ai - ti);
                }
            }
            m *= 2;
        }
    }
}

/// A straight groove of random position, direction, length and depth: across the groove the
/// height is a smooth V, so the slope points away from its axis.
struct Scratch {
    cx: f64,
    cy: f64,
    dx: f64,
    dy: f64,
    half_len: f64,
    half_width: f64,
    depth_slope: f64,
}

impl Scratch {
    fn new(width: usize, height: usize, rng: &mut Pcg32) -> Self {
        let (w, h) = (width as f64, height as f64);
        let cx = rng.next_f64() * w;
        let cy = rng.next_f64() * h;
        let angle = rng.next_f64() * TAU;
        let (dy, dx) = angle.sin_cos();
        let half_len = (0.05 + 0.3 * rng.next_f64()) * w.min(h).max(8.0);
        let half_width = 0.6 + 1.2 * rng.next_f64();
        let depth_slope = 0.15 + 0.35 * rng.next_f64();
        Scratch {
            cx,
            cy,
            dx,
            dy,
            half_len,
            half_width,
            depth_slope,
        }
    }

    /// Adds the groove's slopes to rows `j0..j1` of a `width × height` wrapping map
    /// (`slopes` holds those rows).
    fn add(&self, slopes: &mut [[f64; 2]], width: usize, height: usize, j0: usize, j1: usize) {
        let Scratch {
            cx,
            cy,
            dx,
            dy,
            half_len,
            half_width,
            depth_slope,
        } = *self;
        let reach = half_len.abs() + half_width + 1.0;
        let (x0, x1) = ((cx - reach).floor() as i64, (cx + reach).ceil() as i64);
        let (y0, y1) = ((cy - reach).floor() as i64, (cy + reach).ceil() as i64);
        let h = height as i64;
        // The unwrapped rows `jy ∈ [y0, y1]` that land in the band, copy by copy of the period.
        for k in y0.div_euclid(h)..=y1.div_euclid(h) {
            let (lo, hi) = ((k * h + j0 as i64).max(y0), (k * h + j1 as i64 - 1).min(y1));
            for jy in lo..=hi {
                let py = jy as f64 + 0.5 - cy;
                // The columns where both conditions below can hold (the texels of a thin
                // rotated rectangle), widened by one texel each side; the exact test follows
                // per texel.
                let Some((a, b)) = slab_interval(dx, py * dy, half_len)
                    .and_then(|u| slab_interval(-dy, py * dx, half_width).map(|v| (u, v)))
                    .and_then(|(u, v)| {
                        let (a, b) = (u.0.max(v.0), u.1.min(v.1));
                        (a <= b).then_some((a, b))
                    })
                else {
                    continue;
                };
                let first = ((a + cx - 0.5).floor() as i64 - 1).max(x0);
                let last = ((b + cx - 0.5).ceil() as i64 + 1).min(x1);
                let row = &mut slopes[(jy.rem_euclid(h) as usize - j0) * width..][..width];
                // The in-map column of `ix`, stepped along with it (no division per texel).
                let mut column = first.rem_euclid(width as i64) as usize;
                for ix in first..=last {
                    let col = column;
                    column = if column + 1 == width { 0 } else { column + 1 };
                    let px = ix as f64 + 0.5 - cx;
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
                    let s = &mut row[col];
                    s[0] += slope * -dy;
                    s[1] += slope * dx;
                }
            }
        }
    }
}

/// The values of `p` with `|p·d + offset| ≤ half` (the whole line when `d = 0` and the
/// condition holds, `None` when it never does).
fn slab_interval(d: f64, offset: f64, half: f64) -> Option<(f64, f64)> {
    if d.abs() < 1e-12 {
        return (offset.abs() <= half).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let (a, b) = ((-half - offset) / d, (half - offset) / d);
    Some((a.min(b), a.max(b)))
}

/// Voronoi flakes about 6 texels across, each with a random tilt of up to ~0.3 in slope:
/// one jittered site per grid cell, with its tilt.
struct Flakes {
    /// Grid cells across and down, and their size in texels.
    gw: usize,
    gh: usize,
    cw: f64,
    ch: f64,
    w: f64,
    h: f64,
    /// Per grid cell: the site's position (texels) and its slope.
    sites: Vec<(f64, f64, f64, f64)>,
}

impl Flakes {
    fn new(width: usize, height: usize, rng: &mut Pcg32) -> Self {
        let cell = 6.0;
        let gw = ((width as f64 / cell).round() as usize).max(1);
        let gh = ((height as f64 / cell).round() as usize).max(1);
        let (cw, ch) = (width as f64 / gw as f64, height as f64 / gh as f64);
        let sites = (0..gw * gh)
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
        Flakes {
            gw,
            gh,
            cw,
            ch,
            w: width as f64,
            h: height as f64,
            sites,
        }
    }

    /// Sets rows from `j0` (`slopes` holds them) to their nearest site's slope.
    fn fill(&self, slopes: &mut [[f64; 2]], width: usize, j0: usize) {
        let Flakes {
            gw,
            gh,
            cw,
            ch,
            w,
            h,
            ..
        } = *self;
        // `v mod n` for `v ∈ [−n, 2n)` (grid indices one cell beyond either edge).
        let wrap = |v: i64, n: usize| {
            let n = n as i64;
            if v < 0 {
                v + n
            } else if v >= n {
                v - n
            } else {
                v
            }
        };
        for (j, row) in slopes.chunks_mut(width).enumerate() {
            let y = (j0 + j) as f64 + 0.5;
            let gy = (y / ch) as i64;
            // Per neighbour row: its first site index and its sites' unwrapped y offset.
            let rows = [-1i64, 0, 1].map(|oy| {
                let sy = gy + oy;
                let syw = wrap(sy, gh);
                (syw as usize * gw, (sy - syw) as f64 / gh as f64 * h)
            });
            // The 3×3 candidate sites are the same for every texel of a grid column: gathered
            // once per column as their unwrapped x, their squared distance in y from this
            // row (the same arithmetic as the whole distance, summed in the same order) and
            // their slopes.
            let mut column = i64::MIN;
            let mut xs = [0.0f64; 9];
            let mut dy2 = [0.0f64; 9];
            let mut tilt = [[0.0f64; 2]; 9];
            for (i, out) in row.iter_mut().enumerate() {
                let x = i as f64 + 0.5;
                let gx = (x / cw) as i64;
                if gx != column {
                    column = gx;
                    let mut k = 0;
                    for &(first, dy) in &rows {
                        for ox in -1..=1 {
                            let sx = gx + ox;
                            let sxw = wrap(sx, gw);
                            let site = self.sites[first + sxw as usize];
                            xs[k] = site.0 + (sx - sxw) as f64 / gw as f64 * w;
                            dy2[k] = (site.1 + dy - y).powi(2);
                            tilt[k] = [site.2, site.3];
                            k += 1;
                        }
                    }
                }
                // The first nearest candidate (kept as an index, so the choice needs no
                // branch).
                let (mut nearest, mut best) = (0, f64::INFINITY);
                for k in 0..9 {
                    let d = (xs[k] - x).powi(2) + dy2[k];
                    if d < best {
                        (nearest, best) = (k, d);
                    }
                }
                *out = tilt[nearest];
            }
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
    fn spectral_waves_match_the_direct_sum() {
        let mut rng = Pcg32::new(5, 9);
        for (w, h) in [(64usize, 32usize), (1, 8), (16, 48)] {
            let waves = log_uniform_waves(&mut rng, 40, w as f64, h as f64, (4.0, 32.0), 0.4);
            let (mut direct, mut spectral) = (vec![[0.0; 2]; w * h], vec![[0.0; 2]; w * h]);
            add_waves_direct(&mut direct, w, 0, &waves);
            add_waves_spectral(&mut spectral, w, 0, &waves, &Fft::new(w));
            for (a, b) in direct.iter().zip(&spectral) {
                assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn rough_surface_has_its_slope_spread() {
        let n = generate_normals(SurfaceKind::Rough, 256, 256, 3);
        let (mut sx, mut sy) = (0.0, 0.0);
        for v in &n {
            sx += (v[0] as f64 / v[2] as f64).powi(2);
            sy += (v[1] as f64 / v[2] as f64).powi(2);
        }
        let (sx, sy) = ((sx / n.len() as f64).sqrt(), (sy / n.len() as f64).sqrt());
        assert!(
            (sx - 0.4).abs() < 0.08 && (sy - 0.4).abs() < 0.08,
            "{sx} {sy}"
        );
    }

    /// Any band height gives the same texels: the map is the same however it is streamed, and
    /// `generate` is `generate_normals` quantised.
    #[test]
    fn bands_of_any_height_give_the_same_map() {
        for kind in SurfaceKind::ALL {
            let (w, h) = (48, 40);
            let whole = generate_normals(kind, w, h, 11);
            for rows in [1, 7, 16, 100] {
                let g = Generator::new(kind, w, h, 11);
                let mut streamed = Vec::new();
                g.for_each_band(
                    rows,
                    |_, slopes| slopes.iter().map(|&s| slope_normal(s)).collect::<Vec<_>>(),
                    |j0, band| {
                        assert_eq!(j0 * w, streamed.len());
                        streamed.extend(band);
                    },
                );
                assert_eq!(streamed, whole, "{kind}, bands of {rows}");
            }
            let map = generate(kind, w, h, 11);
            let direct = NormalMap::from_normals(w, h, &whole, Addressing::Wrap).unwrap();
            assert!(map.texels().eq(direct.texels()), "{kind}");
        }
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
