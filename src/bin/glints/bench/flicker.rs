//! Temporal stability (`glints flicker`): the frames of an animated scene rendered by P-NDF
//! methods at 1 sample per pixel and by brute force, each compared frame by frame with a
//! converged brute-force sequence.
//!
//! Per sequence `I` (one method) against the converged sequence `C`, on the pixel value
//! `v = (r + g + b)/3` of the window's `P` pixels over frames `t = 0..T`:
//!
//! - the error `E_t(p) = I_t(p) − C_t(p)` and the scale `μ = mean_{t,p} C_t(p)`;
//! - **flicker per pixel** `F(p) = √(mean_{t=1..T−1} (E_t(p) − E_{t−1}(p))²) / μ`, the
//!   frame-to-frame change of the error (a sequence off by the same amount in every frame
//!   does not flicker), summarised over pixels by its mean, median and 95th percentile;
//! - **flicker per frame** `f_t = √(mean_p (E_t − E_{t−1})²) / μ` (`t ≥ 1`) and **relative
//!   RMSE per frame** `e_t = √(mean_p E_t²) / μ`; over the sequence, `√(mean_t f_t²)` and
//!   `√(mean_t e_t²)`.
//!
//! Brute force is `Mode::Reference`; the renderer seeds each pixel's generator from its
//! position alone, so every frame (and the converged sequence, for its first rays) uses the
//! same sub-pixel rays: the brute-force error at `N` rays against a converged sequence of
//! `M` rays is then `c²(1/N − 1/M)` in expectation, which gives the noise constant `c` and
//! the converged sequence's own noise `c/√M` (see [`super::scene::noise_constant`]).

use super::scene::noise_constant;
use glints::ndf::Method;
use glints::render::renderer::{render_window, Mode, RenderSettings, RenderSummary};
use glints::render::{Film, PixelWindow};
use glints::scene::animation::Animation;
use glints::scene::{file, SceneDesc};
use glints::trace::Device;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The label of the brute-force sequence.
pub const BRUTE_LABEL: &str = "brute force";

/// Rays per pixel of the brute-force probe render that sets the equal-time ray count.
pub const PROBE_SPP: u32 = 64;

/// What `glints flicker` measures.
#[derive(Clone, Debug)]
pub struct FlickerConfig {
    /// A TOML scene file with an `[animation]`.
    pub scene: PathBuf,
    /// The first `frames` frames of the animation (`None`: all of them).
    pub frames: Option<u32>,
    /// Film size overriding the file's `[film]` (the camera's field of view kept).
    pub size: Option<(usize, usize)>,
    /// The pixels measured (`None`: the whole film).
    pub crop: Option<PixelWindow>,
    /// P-NDF methods, each at 1 sample per pixel.
    pub methods: Vec<Method>,
    /// Brute-force rays per pixel; `None`: equal time with the first method (its mean
    /// render time per frame against a [`PROBE_SPP`]-ray probe of the first, middle and last
    /// frames; the sequence is rendered again at a corrected count, up to
    /// [`EQUAL_TIME_PASSES`] times, while its mean time is more than
    /// [`EQUAL_TIME_TOLERANCE`] off).
    pub brute_spp: Option<u32>,
    /// Rays per pixel of the converged brute-force sequence (at least 4 × the brute spp).
    pub converged_spp: u32,
    /// Worker threads (0: one per core).
    pub threads: usize,
}

/// One sequence's error and flicker against the converged sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct FlickerStats {
    /// `e_t` per frame.
    pub rel_rmse: Vec<f64>,
    /// `f_t` per frame from frame 1 (`rel_rmse.len() − 1` values).
    pub flicker: Vec<f64>,
    /// `√(mean_t e_t²)`.
    pub rel_rmse_all: f64,
    /// `√(mean_t f_t²)` (equal to the root mean square of `F(p)` over pixels).
    pub flicker_all: f64,
    /// Mean, median and 95th percentile of `F(p)` over pixels.
    pub pixel_mean: f64,
    pub pixel_median: f64,
    pub pixel_p95: f64,
}

/// The pixel values `(r + g + b)/3` of a film.
pub fn values(film: &Film) -> Vec<f64> {
    film.rgb
        .iter()
        .map(|p| (p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0)
        .collect()
}

/// [`FlickerStats`] of `seq` against `converged` (frames of pixel values, see the module
/// docs). Errors name what is wrong: fewer than 2 frames, frames of different sizes, an
/// empty frame or a converged sequence whose mean is not positive.
pub fn flicker_stats(seq: &[Vec<f64>], converged: &[Vec<f64>]) -> Result<FlickerStats, String> {
    if seq.len() != converged.len() || seq.len() < 2 {
        return Err(format!(
            "flicker: needs at least 2 frames in both sequences, got {} and {}",
            seq.len(),
            converged.len()
        ));
    }
    let p = converged[0].len();
    if p == 0 || seq.iter().chain(converged).any(|f| f.len() != p) {
        return Err(format!(
            "flicker: every frame must have the same number of pixels (≥ 1) as the first \
             converged frame ({p})"
        ));
    }
    let frames = seq.len() as f64;
    let mu = converged.iter().flatten().sum::<f64>() / (frames * p as f64);
    if mu.is_nan() || mu <= 0.0 {
        return Err(format!(
            "flicker: the converged sequence's mean is {mu}; it must be positive (is the \
             window black?)"
        ));
    }
    let error: Vec<Vec<f64>> = seq
        .iter()
        .zip(converged)
        .map(|(i, c)| i.iter().zip(c).map(|(a, b)| a - b).collect())
        .collect();
    let rms = |s: f64, n: f64| (s / n).sqrt() / mu;
    let rel_rmse: Vec<f64> = error
        .iter()
        .map(|e| rms(e.iter().map(|d| d * d).sum(), p as f64))
        .collect();
    let mut per_pixel = vec![0.0f64; p];
    let flicker: Vec<f64> = error
        .windows(2)
        .map(|w| {
            let mut s = 0.0;
            for (k, (a, b)) in w[1].iter().zip(&w[0]).enumerate() {
                let d = (a - b) * (a - b);
                per_pixel[k] += d;
                s += d;
            }
            rms(s, p as f64)
        })
        .collect();
    let mut pixel: Vec<f64> = per_pixel.iter().map(|&s| rms(s, frames - 1.0)).collect();
    pixel.sort_by(f64::total_cmp);
    let quantile = |q: f64| pixel[((q * (p - 1) as f64).round() as usize).min(p - 1)];
    let mean_sq = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64;
    Ok(FlickerStats {
        rel_rmse_all: mean_sq(&rel_rmse).sqrt(),
        flicker_all: mean_sq(&flicker).sqrt(),
        pixel_mean: pixel.iter().sum::<f64>() / p as f64,
        pixel_median: quantile(0.5),
        pixel_p95: quantile(0.95),
        rel_rmse,
        flicker,
    })
}

/// One measured sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct FlickerRow {
    /// A P-NDF method name, or [`BRUTE_LABEL`].
    pub label: String,
    /// Samples per pixel (P-NDF) or rays per pixel (brute force).
    pub spp: u32,
    /// Render seconds per frame.
    pub seconds: Vec<f64>,
    pub stats: FlickerStats,
}

/// Everything `glints flicker` measured.
#[derive(Clone, Debug, PartialEq)]
pub struct FlickerReport {
    pub frames: u32,
    pub window: PixelWindow,
    pub film: (usize, usize),
    pub converged_spp: u32,
    /// Converged render seconds per frame.
    pub converged_seconds: Vec<f64>,
    pub rows: Vec<FlickerRow>,
    /// Brute-force noise constant `c` (relative RMSE `c/√N` at `N` rays per pixel) from the
    /// brute-force row's error, and so the converged sequence's own noise `c/√M`; `None`
    /// when the brute spp is above `M/4`.
    pub noise_constant: Option<f64>,
}

/// The film size, window and frame count a configuration asks for, checked against the
/// scene and its animation.
fn frame_setup(
    config: &FlickerConfig,
    desc: &SceneDesc,
    animation: &Option<Animation>,
) -> Result<(u32, (usize, usize), PixelWindow), String> {
    let Some(animation) = animation else {
        return Err(format!(
            "flicker: {} has no [animation] table; the light (or camera) must move",
            config.scene.display()
        ));
    };
    let frames = config.frames.unwrap_or(animation.frames);
    if frames < 2 || frames > animation.frames {
        return Err(format!(
            "flicker: --frames must be in 2..={} (the scene's animation has {} frames), got \
             {frames}",
            animation.frames, animation.frames
        ));
    }
    let (w, h) = config.size.unwrap_or((desc.film.width, desc.film.height));
    glints::limits::check_film(w, h, 1)?;
    let window = config.crop.unwrap_or(PixelWindow::full(w, h));
    if !window.fits(w, h) {
        return Err(format!(
            "flicker: --crop {},{},{},{} must satisfy X0 < X1 ≤ {w} and Y0 < Y1 ≤ {h} (the \
             film is {w}×{h})",
            window.x0, window.y0, window.x1, window.y1
        ));
    }
    Ok((frames, (w, h), window))
}

/// A sequence renderer: the scene loaded with one method, its frames rendered on demand.
struct Sequence {
    desc: SceneDesc,
    animation: Animation,
    film: (usize, usize),
    window: PixelWindow,
    threads: usize,
}

impl Sequence {
    /// Frame `frame`'s window, with `mode` at `spp`: its pixel values and render summary.
    fn render(
        &self,
        frame: u32,
        mode: Mode,
        spp: u32,
        device: &Device,
    ) -> Result<(Vec<f64>, RenderSummary), String> {
        let mut desc = self.desc.clone();
        self.animation.apply(frame, &mut desc)?;
        let scene = desc.build(device)?;
        let camera = desc.camera.camera(self.film.0, self.film.1)?;
        let settings = RenderSettings {
            width: self.film.0,
            height: self.film.1,
            spp,
            filter_sigma: desc.film.filter_sigma,
            mode,
            integrator: desc.integrator,
            threads: self.threads,
            progress: false,
            tile_size: 16,
        };
        let (film, summary) = render_window(&scene, &camera, &settings, self.window, &|_| true)
            .map_err(|e| e.to_string())?;
        Ok((values(&film), summary))
    }
}

/// `glints flicker`: renders every frame of the window by each method at 1 spp, then by
/// brute force (at equal time unless given) and by converged brute force, and measures each
/// against the converged sequence.
/// Progress goes to stderr.
pub fn run_flicker(config: &FlickerConfig) -> Result<FlickerReport, String> {
    if config.methods.is_empty() {
        return Err("flicker: needs at least one P-NDF method".into());
    }
    if config.methods.contains(&Method::Reference) {
        return Err(
            "flicker: method 'reference' is the brute-force sequence, always measured; leave \
             it out of --methods"
                .into(),
        );
    }
    if let Some(n) = config.brute_spp {
        if n == 0 || u64::from(n) * 4 > u64::from(config.converged_spp) {
            return Err(format!(
                "flicker: --brute-spp must be in 1..={} (a quarter of --converged-spp {}), got \
                 {n}",
                config.converged_spp / 4,
                config.converged_spp
            ));
        }
    }
    let device = Device::shared().map_err(|e| format!("Embree: {e}"))?;
    let load = |method: Method| -> Result<Sequence, String> {
        let (desc, animation) = file::load_animated(&config.scene, Some(method))?;
        let (_, film, window) = frame_setup(config, &desc, &animation)?;
        let animation = animation.expect("checked by frame_setup");
        Ok(Sequence {
            desc,
            animation,
            film,
            window,
            threads: config.threads,
        })
    };
    let brute = load(Method::Reference)?;
    let (frames, film, window) = frame_setup(config, &brute.desc, &Some(brute.animation.clone()))?;
    let pndf: Vec<(Method, Sequence)> = config
        .methods
        .iter()
        .map(|&m| load(m).map(|s| (m, s)))
        .collect::<Result<_, _>>()?;
    // The P-NDF sequences first: their time sets the brute force's ray count.
    let mut images: Vec<Vec<Vec<f64>>> = vec![Vec::new(); pndf.len() + 1];
    let mut seconds: Vec<Vec<f64>> = vec![Vec::new(); pndf.len() + 1];
    for (k, (method, seq)) in pndf.iter().enumerate() {
        for t in 0..frames {
            let (img, s) = seq.render(t, Mode::Pndf, 1, &device)?;
            eprintln!("{method} frame {t}: {:.3} s", s.seconds);
            images[k].push(img);
            seconds[k].push(s.seconds);
        }
    }
    let target = mean(&seconds[0]);
    let mut brute_spp = match config.brute_spp {
        Some(n) => n,
        None => {
            // Brute force's cost hardly depends on the frame; a probe of the first, middle
            // and last frames.
            let mut probe = 0.0;
            for t in [0, frames / 2, frames - 1] {
                probe += brute.render(t, reference(PROBE_SPP), 1, &device)?.1.seconds / 3.0;
            }
            let n = equal_time_spp(f64::from(PROBE_SPP), probe, target);
            eprintln!(
                "{}: {target:.3} s per frame; brute force {PROBE_SPP} rays/px: {probe:.3} s per \
                 frame; equal time: {n} rays/px",
                pndf[0].0
            );
            n
        }
    };
    // The brute-force sequence, rendered again at a corrected ray count (up to
    // EQUAL_TIME_PASSES times) while its mean time is off the first method's by more than
    // EQUAL_TIME_TOLERANCE: the machine's load can change between the probe and the run.
    for pass in 1.. {
        check_converged_spp(brute_spp, config.converged_spp)?;
        let mut imgs = Vec::with_capacity(frames as usize);
        let mut secs = Vec::with_capacity(frames as usize);
        for t in 0..frames {
            let (img, b) = brute.render(t, reference(brute_spp), 1, &device)?;
            eprintln!(
                "brute force {brute_spp} rays/px frame {t}: {:.3} s",
                b.seconds
            );
            imgs.push(img);
            secs.push(b.seconds);
        }
        let took = mean(&secs);
        let ratio = took / target.max(1e-9);
        images[pndf.len()] = imgs;
        seconds[pndf.len()] = secs;
        if config.brute_spp.is_some()
            || (ratio - 1.0).abs() <= EQUAL_TIME_TOLERANCE
            || pass == EQUAL_TIME_PASSES
        {
            break;
        }
        let n = equal_time_spp(f64::from(brute_spp), took, target);
        eprintln!(
            "brute force took {ratio:.2}× {}'s time at {brute_spp} rays/px; again at {n}",
            pndf[0].0
        );
        if n == brute_spp {
            break;
        }
        brute_spp = n;
    }
    let mut converged = Vec::new();
    let mut converged_seconds = Vec::new();
    for t in 0..frames {
        let (img, c) = brute.render(t, reference(config.converged_spp), 1, &device)?;
        converged.push(img);
        converged_seconds.push(c.seconds);
        eprintln!("frame {t}: converged {:.2} s", c.seconds);
    }
    let labels = pndf
        .iter()
        .map(|(m, _)| (m.name().to_string(), 1))
        .chain([(BRUTE_LABEL.to_string(), brute_spp)]);
    let mut rows = Vec::new();
    for ((label, spp), (img, secs)) in labels.zip(images.iter().zip(seconds)) {
        rows.push(FlickerRow {
            label,
            spp,
            seconds: secs,
            stats: flicker_stats(img, &converged)?,
        });
    }
    let brute_error = rows[pndf.len()].stats.rel_rmse_all;
    let noise = noise_constant(
        &[(f64::from(brute_spp), brute_error)],
        f64::from(config.converged_spp),
    );
    Ok(FlickerReport {
        frames,
        window,
        film,
        converged_spp: config.converged_spp,
        converged_seconds,
        rows,
        noise_constant: noise,
    })
}

/// How far (relative) brute force's mean time per frame may be from the first method's
/// before its sequence is rendered again at a corrected ray count.
pub const EQUAL_TIME_TOLERANCE: f64 = 0.1;

/// The most brute-force passes an equal-time run renders.
pub const EQUAL_TIME_PASSES: u32 = 3;

/// The ray count whose time is `target` seconds, given `spp` rays took `seconds` (cost
/// linear in rays), in 1..=u32::MAX.
fn equal_time_spp(spp: f64, seconds: f64, target: f64) -> u32 {
    (spp * target / seconds.max(1e-9))
        .round()
        .clamp(1.0, f64::from(u32::MAX)) as u32
}

/// The converged sequence needs at least 4× brute force's rays.
fn check_converged_spp(brute_spp: u32, converged_spp: u32) -> Result<(), String> {
    if u64::from(brute_spp) * 4 > u64::from(converged_spp) {
        return Err(format!(
            "flicker: equal time needs {brute_spp} brute-force rays/px; --converged-spp \
             {converged_spp} must be at least 4× that"
        ));
    }
    Ok(())
}

fn reference(rays_per_pixel: u32) -> Mode {
    Mode::Reference { rays_per_pixel }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// The report as Markdown: one row per sequence, then the converged sequence's cost and
/// noise.
pub fn flicker_table(report: &FlickerReport) -> String {
    let mut s = String::from(
        "| sequence | spp | s / frame | time / first row's | rel. RMSE | rel. RMSE, converged \
         noise removed | flicker (frames) | F(p) mean | F(p) median | F(p) p95 |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    let base = mean(&report.rows[0].seconds);
    let m = f64::from(report.converged_spp);
    for r in &report.rows {
        let t = mean(&r.seconds);
        let q = &r.stats;
        let e2 = q.rel_rmse_all * q.rel_rmse_all;
        // Brute force shares its rays with the converged sequence (e² = c²(1/N − 1/M));
        // a P-NDF render's error is independent of the converged noise (e² = b² + c²/M).
        let removed = match report.noise_constant {
            Some(_) if r.label == BRUTE_LABEL => (e2 / (1.0 - f64::from(r.spp) / m)).sqrt(),
            Some(c) if e2 > c * c / m => (e2 - c * c / m).sqrt(),
            _ => f64::NAN,
        };
        let _ = writeln!(
            s,
            "| {} | {} | {t:.3} | {:.2} | {:.4} | {removed:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
            r.label,
            r.spp,
            t / base,
            q.rel_rmse_all,
            q.flicker_all,
            q.pixel_mean,
            q.pixel_median,
            q.pixel_p95
        );
    }
    let _ = write!(
        s,
        "\nconverged: brute force, {} rays/px, {:.2} s / frame; ",
        report.converged_spp,
        mean(&report.converged_seconds)
    );
    match report.noise_constant {
        Some(c) => {
            let _ = writeln!(
                s,
                "noise constant c = {c:.2} (rel. RMSE c/√N), its own noise c/√{} = {:.4}",
                report.converged_spp,
                c / f64::from(report.converged_spp).sqrt()
            );
        }
        None => s.push_str("noise constant not resolved\n"),
    }
    s
}

/// The report as CSV: one line per sequence and frame (`flicker` empty at frame 0).
pub fn flicker_csv(report: &FlickerReport) -> String {
    let mut s = String::from("sequence,spp,frame,render_seconds,rel_rmse,flicker\n");
    for r in &report.rows {
        for (t, (&sec, &e)) in r.seconds.iter().zip(&r.stats.rel_rmse).enumerate() {
            let f = t
                .checked_sub(1)
                .map_or(String::new(), |k| format!("{:e}", r.stats.flicker[k]));
            let _ = writeln!(s, "{},{},{t},{sec:e},{e:e},{f}", r.label, r.spp);
        }
    }
    s
}

/// Writes [`flicker_csv`] to `path` atomically (a temporary name, then a rename).
pub fn write_report_csv(path: &Path, report: &FlickerReport) -> Result<(), String> {
    glints::io::write_text(path, &flicker_csv(report)).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The corrected count scales rays by the time ratio, rounds, and stays in 1..=u32::MAX.
    #[test]
    fn equal_time_spp_scales_by_the_time_ratio() {
        assert_eq!(equal_time_spp(64.0, 0.5, 1.0), 128);
        assert_eq!(equal_time_spp(1181.0, 0.538, 0.788), 1730);
        assert_eq!(equal_time_spp(64.0, 1e9, 1e-3), 1);
        assert_eq!(equal_time_spp(64.0, 0.0, 1.0), u32::MAX);
        assert!(check_converged_spp(1024, 4096).is_ok());
        assert!(check_converged_spp(1025, 4096)
            .unwrap_err()
            .contains("at least 4×"));
    }
}
