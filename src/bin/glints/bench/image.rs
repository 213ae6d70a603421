//! Image-space accuracy of the pixel's half vector: `glints bench --image SCENE`.
//!
//! A scene file rendered at its own film size by the per-ray brute force (`--method
//! reference` at `reference_spp` rays per pixel, each ray with its own hit, view and light
//! direction: the truth the P-NDF approximates), cached under the cache directory by the
//! file's contents, size and rays; then by `exact` and `auto` at one sample per pixel with
//! the half vector turning across each pixel's footprint (the default) and held constant
//! over it (Yan et al. 2014's model), and by `auto` (turning) at 4, 16 and 64 samples per
//! pixel ([`RUNS`]).
//!
//! Per render, against the reference, over every pixel and channel: the relative RMSE at
//! full resolution and of the 8×8-pixel block means ([`BLOCK`]), each with the reference's
//! own noise taken out ([`relative_rmse_of_truth`]: the film keeps each pixel mean's
//! variance, and a block mean's variance is the sum of its pixels' over the pixel count
//! squared) and shown as below the smallest error the reference resolves when they are
//! ([`resolved_relative_rmse`]); the image mean over the reference's, with its standard
//! error from the image's own noise; and the render call's seconds.

use super::scene::{
    bench_settings, cached_film, mean, relative_rmse_of_truth, resolved_relative_rmse,
};
use glints::ndf::Method;
use glints::render::film::Film;
use glints::render::renderer::{render, RenderSummary};
use glints::scene::{file, SceneDesc};
use glints::trace::Device;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Side of the square pixel blocks whose means the block error compares.
pub const BLOCK: usize = 8;

/// Rays per pixel of the converged reference when `--reference-spp` is not given.
pub const DEFAULT_REFERENCE_SPP: u32 = 16384;

/// The renders measured, in table order: method, whether the half vector turns, samples
/// per pixel.
pub const RUNS: [(Method, bool, u32); 7] = [
    (Method::Exact, true, 1),
    (Method::Exact, false, 1),
    (Method::Auto, true, 1),
    (Method::Auto, false, 1),
    (Method::Auto, true, 4),
    (Method::Auto, true, 16),
    (Method::Auto, true, 64),
];

/// One render against the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageRow {
    pub method: Method,
    /// The half vector turns across the footprint (`false`: held constant).
    pub turning: bool,
    /// Samples per pixel.
    pub spp: u32,
    /// The render call: wall seconds, rays, P-NDF queries.
    pub render: RenderSummary,
    /// Relative RMSE at full resolution, the reference's noise taken out.
    pub rel_rmse: f64,
    /// Relative RMSE of the [`BLOCK`]² block means, the reference's noise taken out.
    pub rel_rmse_blocks: f64,
    /// Image mean over the reference's mean (all pixels and channels).
    pub mean_ratio: f64,
    /// The standard error of that ratio from the image's own noise ([`mean_error`]; 0 at
    /// one sample per pixel, which is deterministic).
    pub mean_ratio_error: f64,
}

impl ImageRow {
    /// `turning` or `constant`, as the scene file's `half_vector` key says it.
    pub fn half_vector(&self) -> &'static str {
        if self.turning {
            "turning"
        } else {
            "constant"
        }
    }
}

/// What `glints bench --image` measured on one scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageBench {
    pub scene: PathBuf,
    pub width: usize,
    pub height: usize,
    /// Rays per pixel of the reference.
    pub reference_spp: u32,
    /// Seconds the reference took to render (0: read from the cache).
    pub reference_seconds: f64,
    /// The reference's own noise, `√mean var(ref) / mean(ref)`, at full resolution …
    pub reference_noise: f64,
    /// … and of its block means.
    pub reference_noise_blocks: f64,
    /// The smallest relative RMSE the reference resolves ([`resolved_relative_rmse`]) at
    /// full resolution …
    pub resolution: f64,
    /// … and of the block means.
    pub resolution_blocks: f64,
    /// Standard error of the reference's image mean relative to it (channels taken as
    /// fully correlated, an upper bound).
    pub reference_mean_error: f64,
    /// One per [`RUNS`] entry, in its order.
    pub rows: Vec<ImageRow>,
}

/// The means of the `block × block` pixel blocks of `film` (row-major; partial blocks at
/// the right and bottom edges average the pixels they have) and the variances of those
/// means (the sum of the pixels' variances over the pixel count squared: pixels are
/// independent).
pub fn block_means(film: &Film, block: usize) -> Film {
    let block = block.max(1);
    let (bw, bh) = (film.width.div_ceil(block), film.height.div_ceil(block));
    let mut out = Film::new(bw, bh);
    let mut count = vec![0usize; bw * bh];
    for y in 0..film.height {
        for x in 0..film.width {
            let (k, b) = (y * film.width + x, (y / block) * bw + x / block);
            for c in 0..3 {
                out.rgb[b][c] += film.rgb[k][c];
                out.mean_variance[b][c] += film.mean_variance[k][c];
            }
            count[b] += 1;
        }
    }
    for ((m, v), &n) in out.rgb.iter_mut().zip(&mut out.mean_variance).zip(&count) {
        let n = n.max(1) as f32;
        *m = m.map(|s| s / n);
        *v = v.map(|s| s / (n * n));
    }
    out
}

/// The standard error of `film`'s image mean relative to it, from its pixels' variances:
/// per channel `√Σ var / Σ mean`, averaged over the channels (as if fully correlated, an
/// upper bound for their mean).
pub fn mean_error(film: &Film) -> f64 {
    (0..3)
        .map(|c| {
            let var: f64 = film.mean_variance.iter().map(|v| v[c] as f64).sum();
            let sum: f64 = film.rgb.iter().map(|p| p[c] as f64).sum();
            var.sqrt() / sum.max(f64::MIN_POSITIVE)
        })
        .sum::<f64>()
        / 3.0
}

/// [`resolved_relative_rmse`] of `film` as a reference.
fn resolution(film: &Film) -> f64 {
    resolved_relative_rmse(&film.rgb, &film.mean_variance).unwrap_or(f64::NAN)
}

/// An error as the table shows it: [`percent`], or `< limit` below the smallest error the
/// reference resolves.
pub fn resolved(value: f64, limit: f64) -> String {
    if value < limit {
        format!("< {}", percent(limit))
    } else {
        percent(value)
    }
}

/// `√mean var / mean` of `film`: its own noise relative to its mean.
fn noise(film: &Film) -> f64 {
    let var: f64 = film.mean_variance.iter().flatten().map(|&v| v as f64).sum();
    (var / (3 * film.rgb.len()).max(1) as f64).sqrt() / mean(&film.rgb)
}

/// The cache file of `scene`'s reference: named by the file's stem, a hash of its text
/// (blank lines and lines that are only a comment left out, so editing those keeps the
/// cache; a normal map file the scene names is not hashed), the film size and the rays per
/// pixel.
fn reference_path(
    cache_dir: &Path,
    scene: &Path,
    text: &str,
    desc: &SceneDesc,
    spp: u32,
) -> PathBuf {
    let kept = text.lines().filter(|l| {
        let l = l.trim();
        !l.is_empty() && !l.starts_with('#')
    });
    // FNV-1a, 64 bits: stable across builds, unlike std's hasher.
    let hash = kept
        .flat_map(|l| l.bytes().chain([b'\n']))
        .fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        });
    let stem = scene
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scene");
    cache_dir.join(format!(
        "image-ref-{stem}-{hash:016x}-{}x{}-spp{spp}.exr",
        desc.film.width, desc.film.height
    ))
}

/// Renders `desc` (glint materials built with their method) with the half vector turning
/// or constant, `spp` samples per pixel (rays per pixel for the brute-force reference).
fn render_desc(
    desc: &SceneDesc,
    turning: bool,
    reference: bool,
    spp: u32,
    device: &Device,
) -> Result<(Film, RenderSummary), String> {
    let mut desc = desc.clone();
    desc.set_half_vector_turns(turning);
    let scene = desc.build(device)?;
    let (w, h) = (desc.film.width, desc.film.height);
    let camera = desc.camera.camera(w, h)?;
    render(
        &scene,
        &camera,
        &bench_settings(&desc, w, h, reference, spp),
    )
}

/// `glints bench --image`: the reference of the scene file at `path` (read from
/// `cache_dir` or rendered with `reference_spp` rays per pixel and written there), then
/// every [`RUNS`] render against it. Progress goes to stderr.
pub fn run_image_bench(
    path: &Path,
    reference_spp: u32,
    cache_dir: &Path,
) -> Result<ImageBench, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let device = Device::shared().map_err(|e| format!("Embree: {e}"))?;
    let truth = file::load_with_method(path, Some(Method::Reference))?;
    let (width, height) = (truth.film.width, truth.film.height);
    glints::limits::check_film(width, height, reference_spp)
        .map_err(|e| format!("bench --image: reference: {e}"))?;
    let cached = reference_path(cache_dir, path, &text, &truth, reference_spp);
    let (reference, reference_seconds) = cached_film(&cached, width, height, true, || {
        eprintln!(
            "{}: rendering the converged reference ({reference_spp} rays/pixel) …",
            path.display()
        );
        let (film, summary) = render_desc(&truth, true, true, reference_spp, &device)?;
        eprintln!("reference: {summary}");
        Ok((film, summary.seconds))
    })?;
    drop(truth);
    let blocks = block_means(&reference, BLOCK);
    let reference_mean = mean(&reference.rgb);
    if reference_mean <= 0.0 {
        return Err(format!(
            "bench --image: {}'s reference is black, so relative errors are undefined",
            path.display()
        ));
    }
    let mut rows = Vec::new();
    // Each method's scene loaded once (its evaluators built for it).
    let mut loaded: Vec<(Method, SceneDesc)> = Vec::new();
    for (method, turning, spp) in RUNS {
        let k = match loaded.iter().position(|(m, _)| *m == method) {
            Some(k) => k,
            None => {
                loaded.push((method, file::load_with_method(path, Some(method))?));
                loaded.len() - 1
            }
        };
        let desc = &loaded[k].1;
        let (film, summary) = render_desc(desc, turning, false, spp, &device)?;
        let error = |image: &Film, truth: &Film| {
            relative_rmse_of_truth(&image.rgb, &truth.rgb, Some(&truth.mean_variance))
                .ok_or_else(|| "bench --image: image and reference differ in size".to_string())
        };
        let row = ImageRow {
            method,
            turning,
            spp,
            render: summary,
            rel_rmse: error(&film, &reference)?,
            rel_rmse_blocks: error(&block_means(&film, BLOCK), &blocks)?,
            mean_ratio: mean(&film.rgb) / reference_mean,
            mean_ratio_error: mean_error(&film) * mean(&film.rgb) / reference_mean,
        };
        eprintln!("{method} {} {spp} spp: {summary}", row.half_vector());
        rows.push(row);
    }
    Ok(ImageBench {
        scene: path.to_path_buf(),
        width,
        height,
        reference_spp,
        reference_seconds,
        reference_noise: noise(&reference),
        reference_noise_blocks: noise(&blocks),
        resolution: resolution(&reference),
        resolution_blocks: resolution(&blocks),
        reference_mean_error: mean_error(&reference),
        rows,
    })
}

/// A percentage: two decimals below 10 %, else whole.
pub fn percent(x: f64) -> String {
    let p = 100.0 * x;
    if p.abs() < 9.995 {
        format!("{p:.2} %")
    } else {
        format!("{p:.0} %")
    }
}

/// The measurement as Markdown: a line naming the scene and the reference, the table, and
/// the reference's own noise.
pub fn image_table(bench: &ImageBench) -> String {
    let mut s = format!(
        "{} at {}×{}, against the per-ray reference at {} rays/pixel{}; errors with the \
         reference's noise taken out\n\n",
        bench.scene.display(),
        bench.width,
        bench.height,
        bench.reference_spp,
        if bench.reference_seconds > 0.0 {
            format!(" (rendered in {:.1} s)", bench.reference_seconds)
        } else {
            " (cached)".to_string()
        }
    );
    s += &format!(
        "| method | half vector | spp | render s | rel. RMSE | rel. RMSE, {BLOCK}×{BLOCK} blocks | \
         mean / ref mean |\n|---|---|---|---|---|---|---|\n"
    );
    for r in &bench.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.3} | {} | {} | {:.4}{} |",
            r.method,
            r.half_vector(),
            r.spp,
            r.render.seconds,
            resolved(r.rel_rmse, bench.resolution),
            resolved(r.rel_rmse_blocks, bench.resolution_blocks),
            r.mean_ratio,
            if r.mean_ratio_error > 0.0 {
                format!(" ± {:.4}", r.mean_ratio_error)
            } else {
                String::new()
            }
        );
    }
    let _ = writeln!(
        s,
        "\nthe reference's own noise: {} per pixel, {} per {BLOCK}×{BLOCK} block, {} of its \
         mean; smallest error it resolves (2σ): {} per pixel, {} per block",
        percent(bench.reference_noise),
        percent(bench.reference_noise_blocks),
        percent(bench.reference_mean_error),
        percent(bench.resolution),
        percent(bench.resolution_blocks)
    );
    s
}

/// Header of [`image_csv`].
pub const CSV_HEADER: &str = "scene,width,height,reference_spp,method,half_vector,spp,\
                              render_seconds,pndf_queries,rel_rmse,rel_rmse_blocks,mean_ratio,\
                              mean_ratio_error,reference_noise,reference_noise_blocks,resolution,\
                              resolution_blocks\n";

/// The rows of every bench as CSV, one line per render after [`CSV_HEADER`].
pub fn image_csv(benches: &[ImageBench]) -> String {
    let mut s = String::from(CSV_HEADER);
    for b in benches {
        for r in &b.rows {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{:e},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                b.scene.display(),
                b.width,
                b.height,
                b.reference_spp,
                r.method,
                r.half_vector(),
                r.spp,
                r.render.seconds,
                r.render.pndf_queries,
                r.rel_rmse,
                r.rel_rmse_blocks,
                r.mean_ratio,
                r.mean_ratio_error,
                b.reference_noise,
                b.reference_noise_blocks,
                b.resolution,
                b.resolution_blocks
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_means_average_pixels_and_divide_variances_by_the_count_squared() {
        // 3×2 pixels in blocks of 2: a full 2×2 block and a partial 1×2 one.
        let mut film = Film::new(3, 2);
        for (k, (m, v)) in film.rgb.iter_mut().zip(&mut film.mean_variance).enumerate() {
            *m = [k as f32; 3];
            *v = [1.0; 3];
        }
        let b = block_means(&film, 2);
        assert_eq!((b.width, b.height), (2, 1));
        // Pixels 0, 1, 3, 4 and 2, 5.
        assert_eq!(b.rgb, vec![[2.0; 3], [3.5; 3]]);
        assert_eq!(b.mean_variance, vec![[0.25; 3], [0.5; 3]]);
    }

    #[test]
    fn the_references_noise_is_taken_out_and_clamped_at_zero() {
        let reference = vec![[2.0f32; 3]; 4];
        let variance = vec![[0.5f32; 3]; 4];
        // A uniform offset of 1: mean d² = 1, less 0.5 of noise, over the mean 2.
        let image: Vec<[f32; 3]> = reference.iter().map(|p| p.map(|v| v + 1.0)).collect();
        let e = relative_rmse_of_truth(&image, &reference, Some(&variance)).unwrap();
        assert!((e - 0.5f64.sqrt() / 2.0).abs() < 1e-12, "{e}");
        // Within the noise: 0, not NaN.
        assert_eq!(
            relative_rmse_of_truth(&reference, &reference, Some(&variance)),
            Some(0.0)
        );
        assert_eq!(
            relative_rmse_of_truth(&image, &reference, Some(&variance[..2])),
            None
        );
    }

    #[test]
    fn percentages_keep_two_digits() {
        assert_eq!(percent(0.2345), "23 %");
        assert_eq!(percent(0.0123), "1.23 %");
        assert_eq!(percent(18.24), "1824 %");
        assert_eq!(resolved(0.0, 0.0034), "< 0.34 %");
        assert_eq!(resolved(0.05, 0.0034), "5.00 %");
    }

    #[test]
    fn the_resolution_is_twice_the_noise_corrections_standard_error() {
        // 100 pixels of mean 1 and variance 0.01 per channel: Σ 2 var² = 300 · 2e-4,
        // over n = 300: se = √0.06 / 300; resolved error √(2 se).
        let reference = vec![[1.0f32; 3]; 100];
        let variance = vec![[0.01f32; 3]; 100];
        let got = resolved_relative_rmse(&reference, &variance).unwrap();
        let want = (2.0 * 0.06f64.sqrt() / 300.0).sqrt();
        assert!((got - want).abs() < 1e-6 * want, "{got} {want}");
        assert_eq!(resolved_relative_rmse(&reference, &variance[..3]), None);
    }
}
