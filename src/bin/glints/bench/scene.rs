//! Scene-level measurements: rendered images against a reference render.
//!
//! **`glints bench --scene FILE`** ([`run_scene_bench`]): a scene file rendered at several
//! film sizes with several P-NDF methods, each against the `exact` render at the same size.
//! The film size overrides the file's `[film]` width and height and keeps the camera's
//! vertical field of view, so smaller films see the same view through fewer, larger pixels
//! (wider P-NDF footprints): cost follows pixels. Per size and method: setup seconds (the
//! scene file loaded with the method: maps, evaluators; and the Embree build; once per
//! method, shared by its sizes), render-call wall seconds, P-NDF queries and queries per
//! second of render time, and [`MaskedError`] over the pixels whose primary hit
//! ([`primary_materials`]) is a glint material; the setup by stage kind per method
//! ([`scene_setup_table`]). A `.xml` file is read as Mitsuba XML.
//!
//! **`glints chart --scene`** ([`measure`] and the equal-error helpers): the demo scene
//! rendered by the brute-force reference at increasing rays per pixel and by the P-NDF
//! methods, each compared with a converged brute-force render (computed once, cached as
//! EXR). The image is a `width × height` window at the centre of the 800×600 demo at its
//! pixel scale (the camera's field of view narrowed by `height / 600`), so footprints are
//! the demo's (σ ≈ 0.5–1.5 texels). Error: relative RMSE over all pixels and channels,
//! `√(mean (x − ref)²) / mean(ref)`. Time: wall time of the render call (tracing and
//! shading, all threads), and separately with scene setup (procedural maps, the method's
//! evaluators, Embree build).

use glints::bsdf::Material;
use glints::import::{load_any, LoadOptions};
use glints::io::{read_image, write_exr_rgb, write_png_srgb};
use glints::ndf::Method;
use glints::render::film::Film;
use glints::render::renderer::{primary_materials, render, Mode, RenderSettings, RenderSummary};
use glints::scene::setup::bytes_text;
use glints::scene::{demo, RenderScene, SceneDesc, SetupTimes, StageKind};
use glints::trace::Device;
use std::fmt::{self, Write as _};
use std::path::Path;
use std::str::FromStr;
use std::time::Instant;

/// Film height of the full demo whose pixel scale the window keeps.
const DEMO_HEIGHT: f64 = 600.0;

/// One measured render.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneRow {
    /// `reference` (brute force) or a P-NDF method name.
    pub method: String,
    /// Rays per pixel (brute force) or samples per pixel (P-NDF).
    pub spp: u32,
    /// Scene setup seconds (maps, evaluators, Embree).
    pub setup_seconds: f64,
    /// Render-call wall seconds.
    pub render_seconds: f64,
    /// Relative RMSE against the converged reference.
    pub rel_rmse: f64,
    /// Mean of the image over mean of the reference (all pixels and channels).
    pub mean_ratio: f64,
}

/// `√(mean (x − ref)²) / mean(ref)` over every pixel and channel; `None` for mismatched
/// sizes, an empty image or a reference whose mean is not positive.
pub fn relative_rmse(image: &[[f32; 3]], reference: &[[f32; 3]]) -> Option<f64> {
    relative_rmse_of_truth(image, reference, None)
}

/// [`relative_rmse`] with the reference's own noise taken out: with `variance` the variance
/// of each reference pixel mean (per channel), `E[(x − ref)²] = (x − truth)² + var(ref)`, so
/// `√max(0, mean (x − ref)² − mean var(ref)) / mean(ref)` estimates the error against the
/// truth the reference converges to (0 when the difference is within the reference's
/// noise). Without `variance`, [`relative_rmse`]. `None` as there, or for a `variance` of
/// another length.
pub fn relative_rmse_of_truth(
    image: &[[f32; 3]],
    reference: &[[f32; 3]],
    variance: Option<&[[f32; 3]]>,
) -> Option<f64> {
    if image.len() != reference.len()
        || image.is_empty()
        || variance.is_some_and(|v| v.len() != reference.len())
    {
        return None;
    }
    let (mut se, mut sum) = (0.0f64, 0.0f64);
    for (a, b) in image.iter().zip(reference) {
        for c in 0..3 {
            let d = a[c] as f64 - b[c] as f64;
            se += d * d;
            sum += b[c] as f64;
        }
    }
    let noise: f64 = variance.map_or(0.0, |v| v.iter().flatten().map(|&x| x as f64).sum());
    let n = 3.0 * image.len() as f64;
    let mean = sum / n;
    (mean > 0.0).then(|| ((se - noise) / n).max(0.0).sqrt() / mean)
}

/// Mean over every pixel and channel.
pub fn mean(image: &[[f32; 3]]) -> f64 {
    image.iter().flatten().map(|&v| v as f64).sum::<f64>() / (3 * image.len()).max(1) as f64
}

/// The rays per pixel at which brute force reaches `target` error, from its measured
/// `(spp, error)` points (increasing spp): log–log interpolation between the two points
/// that bracket `target`; beyond the last point, `error ∝ spp^-1/2` from it. The flag is
/// `true` when extrapolated. `None` with no points or a target above the first error.
pub fn spp_at_error(points: &[(f64, f64)], target: f64) -> Option<(f64, bool)> {
    let first = points.first()?;
    if target > first.1 || target <= 0.0 {
        return None;
    }
    for w in points.windows(2) {
        let ((n0, e0), (n1, e1)) = (w[0], w[1]);
        if target <= e0 && target >= e1 {
            let t = (target / e0).ln() / (e1 / e0).ln();
            return Some(((n0.ln() + t * (n1 / n0).ln()).exp(), false));
        }
    }
    let &(n, e) = points.last()?;
    Some((n * (e / target).powi(2), true))
}

/// Brute-force render time at `spp` rays per pixel from measured `(spp, seconds)` points:
/// log–log interpolation inside, proportional to spp beyond the last point.
pub fn time_at_spp(points: &[(f64, f64)], spp: f64) -> Option<f64> {
    let &(nl, tl) = points.last()?;
    if spp >= nl {
        return Some(tl * spp / nl);
    }
    for w in points.windows(2) {
        let ((n0, t0), (n1, t1)) = (w[0], w[1]);
        if spp >= n0 && spp <= n1 {
            let f = (spp / n0).ln() / (n1 / n0).ln();
            return Some((t0.ln() + f * (t1 / t0).ln()).exp());
        }
    }
    Some(points[0].1 * spp / points[0].0)
}

/// The demo window at `width × height`, glint materials rebuilt with `method` (the
/// brute-force reference for [`Method::Reference`]).
pub fn demo_window(width: usize, height: usize, method: Method) -> Result<SceneDesc, String> {
    let mut desc = demo::demo_scene(width, height)?;
    let half = (desc.camera.fov_deg.to_radians() / 2.0).tan() * height as f64 / DEMO_HEIGHT;
    desc.camera.fov_deg = 2.0 * half.atan().to_degrees();
    desc.set_method(method)?;
    Ok(desc)
}

/// Renders the demo window with `method` at `spp` (rays per pixel for the reference),
/// returning the film, setup seconds and render seconds.
pub fn render_window(
    width: usize,
    height: usize,
    method: Method,
    spp: u32,
    device: &Device,
) -> Result<(Film, f64, f64), String> {
    let start = Instant::now();
    let desc = demo_window(width, height, method)?;
    let scene = desc.build(device)?;
    let camera = desc.camera.camera(width, height)?;
    let setup = start.elapsed().as_secs_f64();
    let settings = bench_settings(&desc, width, height, method == Method::Reference, spp);
    let (film, summary) = render(&scene, &camera, &settings)?;
    Ok((film, setup, summary.seconds))
}

/// The settings the scene benchmarks render `desc` with at `width × height`: brute force
/// at `spp` rays per pixel when `reference`, else the P-NDF at `spp` samples per pixel;
/// the scene's pixel filter and integrator, every core, the progress bar, 16-pixel tiles.
pub fn bench_settings(
    desc: &SceneDesc,
    width: usize,
    height: usize,
    reference: bool,
    spp: u32,
) -> RenderSettings {
    RenderSettings {
        width,
        height,
        spp: if reference { 1 } else { spp },
        filter_sigma: desc.film.filter_sigma,
        mode: if reference {
            Mode::Reference {
                rays_per_pixel: spp,
            }
        } else {
            Mode::Pndf
        },
        integrator: desc.integrator,
        threads: 0,
        progress: true,
        tile_size: 16,
    }
}

/// The smallest error [`relative_rmse_of_truth`] resolves against a reference with these
/// per-pixel variances (per channel): twice the standard error of its estimate
/// `mean (x − ref)² − mean var(ref)` when `x` is the truth, `√(Σ 2 var²) / n` for Gaussian
/// noise, as a relative RMSE, `√(2 · that) / mean(ref)`. Below it an error is not told
/// apart from the reference's noise. `None` as for [`relative_rmse_of_truth`].
pub fn resolved_relative_rmse(reference: &[[f32; 3]], variance: &[[f32; 3]]) -> Option<f64> {
    if reference.is_empty() || variance.len() != reference.len() {
        return None;
    }
    let n = 3.0 * reference.len() as f64;
    let se = variance
        .iter()
        .flatten()
        .map(|&v| 2.0 * (v as f64).powi(2))
        .sum::<f64>()
        .sqrt()
        / n;
    let m = mean(reference);
    (m > 0.0).then(|| (2.0 * se).sqrt() / m)
}

/// The converged reference: read from `cache_dir` if there, else rendered with
/// `reference_spp` rays per pixel and written there (see [`cached_film`]).
/// Returns the pixels and the seconds it took to render (0 when read from the cache).
pub fn converged_reference(
    width: usize,
    height: usize,
    reference_spp: u32,
    cache_dir: &Path,
    device: &Device,
) -> Result<(Vec<[f32; 3]>, f64), String> {
    let path = cache_dir.join(format!(
        "scene-ref-demo-{width}x{height}-spp{reference_spp}.exr"
    ));
    let (film, secs) = cached_film(&path, width, height, false, || {
        eprintln!("rendering the converged reference ({reference_spp} rays/pixel) …");
        let (film, _, secs) =
            render_window(width, height, Method::Reference, reference_spp, device)?;
        Ok((film, secs))
    })?;
    Ok((film.rgb, secs))
}

/// The `width × height` film cached at `path` (an EXR of the pixel means, a PNG of them to
/// look at, and `NAME-variance.exr` of the variances of the means), read from there when
/// present (with its variances only if `variance` asks: otherwise they read as 0), else
/// made by `render` (which returns the film and its render seconds) and written there.
/// Returns the film and the seconds `render` took (0 when read from the cache).
pub fn cached_film(
    path: &Path,
    width: usize,
    height: usize,
    variance: bool,
    render: impl FnOnce() -> Result<(Film, f64), String>,
) -> Result<(Film, f64), String> {
    let variance_path = path.with_file_name(format!(
        "{}-variance.exr",
        path.file_stem().and_then(|s| s.to_str()).unwrap_or("film")
    ));
    let read = |p: &Path| {
        let img = read_image(p).ok()?;
        (img.width == width && img.height == height && img.channels >= 3).then(|| {
            img.pixels
                .chunks_exact(img.channels)
                .map(|p| [p[0], p[1], p[2]])
                .collect::<Vec<_>>()
        })
    };
    if let Some(rgb) = read(path) {
        let mean_variance = if variance {
            read(&variance_path)
        } else {
            Some(vec![[0.0; 3]; rgb.len()])
        };
        if let Some(mean_variance) = mean_variance {
            let film = Film {
                width,
                height,
                rgb,
                mean_variance,
            };
            return Ok((film, 0.0));
        }
    }
    let (film, secs) = render()?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let rgb = film.interleaved();
    let var: Vec<f32> = film.mean_variance.iter().flatten().copied().collect();
    write_exr_rgb(&variance_path, width, height, &var).map_err(|e| e.to_string())?;
    write_exr_rgb(path, width, height, &rgb).map_err(|e| e.to_string())?;
    write_png_srgb(&path.with_extension("png"), width, height, &rgb).map_err(|e| e.to_string())?;
    Ok((film, secs))
}

/// Runs every measurement: brute force at `brute_spp`, then each `(method, spp)` P-NDF
/// render, all against the converged reference.
pub fn measure(
    width: usize,
    height: usize,
    reference_spp: u32,
    brute_spp: &[u32],
    pndf: &[(Method, u32)],
    cache_dir: &Path,
) -> Result<Vec<SceneRow>, String> {
    let device = Device::shared().map_err(|e| format!("Embree: {e}"))?;
    let (reference, ref_secs) =
        converged_reference(width, height, reference_spp, cache_dir, &device)?;
    if ref_secs > 0.0 {
        eprintln!("converged reference rendered in {ref_secs:.1} s");
    }
    let runs = brute_spp
        .iter()
        .map(|&n| (Method::Reference, n))
        .chain(pndf.iter().copied());
    let mut rows = Vec::new();
    for (method, spp) in runs {
        let (film, setup, secs) = render_window(width, height, method, spp, &device)?;
        let rel_rmse = relative_rmse(&film.rgb, &reference)
            .ok_or_else(|| "scene chart: the reference image is black".to_string())?;
        let row = SceneRow {
            method: method.name().to_string(),
            spp,
            setup_seconds: setup,
            render_seconds: secs,
            rel_rmse,
            mean_ratio: mean(&film.rgb) / mean(&reference),
        };
        eprintln!("{row:?}");
        rows.push(row);
    }
    Ok(rows)
}

/// The rows as a Markdown table.
pub fn scene_table(rows: &[SceneRow]) -> String {
    let mut s = String::from(
        "| method | spp | render s | setup s | render + setup s | rel. RMSE | mean / ref mean |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {:.3} | {:.2} | {:.2} | {:.3} | {:.3} |\n",
            if r.method == "reference" {
                "brute force"
            } else {
                &r.method
            },
            r.spp,
            r.render_seconds,
            r.setup_seconds,
            r.render_seconds + r.setup_seconds,
            r.rel_rmse,
            r.mean_ratio
        );
    }
    s
}

/// The brute-force noise constant `c` of `RMSE(N) = c / √N` (true error at `N` rays per
/// pixel), from measured `(N, error)` points against a reference of `m` rays per pixel
/// that shares each image's first `N` rays per pixel (the renderer seeds each pixel the same
/// way), so the expected measured error² is `c² (1/N − 1/m)`: the geometric mean of the
/// per-point estimates over points with `N ≤ m/4`. `None` without such points.
pub fn noise_constant(points: &[(f64, f64)], m: f64) -> Option<f64> {
    let logs: Vec<f64> = points
        .iter()
        .filter(|p| p.0 <= m / 4.0 && p.1 > 0.0)
        .map(|&(n, e)| (e * e / (1.0 / n - 1.0 / m)).sqrt().ln())
        .collect();
    (!logs.is_empty()).then(|| (logs.iter().sum::<f64>() / logs.len() as f64).exp())
}

/// A P-NDF render against brute force at equal error.
#[derive(Clone, Debug, PartialEq)]
pub struct EqualError {
    pub row: SceneRow,
    /// Brute-force rays per pixel at the measured error, by [`spp_at_error`] on the
    /// measured points, and whether that was extrapolated.
    pub interpolated: Option<(f64, bool)>,
    /// Brute-force rays per pixel whose true error `c/√N` equals the measured error
    /// (`c²/e²`; the measured error includes the reference's own noise, so this is a
    /// lower bound).
    pub noise_model: f64,
    /// The render's estimated true error `√(e² − c²/m)` (the reference's noise removed),
    /// `None` when not resolved (e² ≤ c²/m).
    pub bias: Option<f64>,
}

/// Equal-error comparisons of every P-NDF row with the brute-force rows, and the noise
/// constant `c` (see [`noise_constant`]); `None` without brute-force rows.
pub fn equal_error(rows: &[SceneRow], reference_spp: u32) -> Option<(f64, Vec<EqualError>)> {
    let m = reference_spp as f64;
    let err: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.method == "reference")
        .map(|r| (r.spp as f64, r.rel_rmse))
        .collect();
    let c = noise_constant(&err, m)?;
    let out = rows
        .iter()
        .filter(|r| r.method != "reference")
        .map(|r| {
            let e2 = r.rel_rmse * r.rel_rmse;
            let b2 = e2 - c * c / m;
            EqualError {
                row: r.clone(),
                interpolated: spp_at_error(&err, r.rel_rmse),
                noise_model: c * c / e2,
                bias: (b2 > 0.0).then(|| b2.sqrt()),
            }
        })
        .collect();
    Some((c, out))
}

/// The equal-error comparisons as a Markdown table; times of brute force at `N` rays per
/// pixel from `brute_times` (`(N, render seconds)`, see [`time_at_spp`]); speed-ups are
/// render-time ratios except the last column, which adds the scene setup (`brute_setup`
/// seconds for brute force).
pub fn equal_error_table(
    eq: &[EqualError],
    c: f64,
    brute_times: &[(f64, f64)],
    brute_setup: f64,
) -> String {
    let mut s = String::from(
        "| method | spp | rel. RMSE e | est. true error b | brute N (interp. e) | speed-up | \
         brute N = c²/e² | speed-up (lower bound) | brute N = c²/b² | brute s | speed-up | \
         same, incl. setup |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let at = |n: f64| time_at_spp(brute_times, n).unwrap_or(f64::NAN);
    for q in eq {
        let r = &q.row;
        let interp = match q.interpolated {
            Some((n, ex)) => format!(
                "{n:.0}{} | {:.0}×",
                if ex { " (extrap.)" } else { "" },
                at(n) / r.render_seconds
            ),
            None => "above 4 rays/px | -".to_string(),
        };
        let central = match q.bias {
            Some(b) => {
                let n = c * c / (b * b);
                let t = at(n);
                format!(
                    "{b:.2} | {interp} | {:.0} | {:.0}× | {n:.0} | {t:.1} | {:.0}× | {:.0}×",
                    q.noise_model,
                    at(q.noise_model) / r.render_seconds,
                    t / r.render_seconds,
                    (t + brute_setup) / (r.render_seconds + r.setup_seconds)
                )
            }
            None => format!(
                "not resolved | {interp} | {:.0} | {:.0}× | - | - | - | -",
                q.noise_model,
                at(q.noise_model) / r.render_seconds
            ),
        };
        s += &format!(
            "| {} | {} | {:.3} | {central} |\n",
            r.method, r.spp, r.rel_rmse
        );
    }
    s
}

/// Film sizes of `glints bench --scene` when `--sizes` is not given.
pub const DEFAULT_SIZES: &str = "800x600,400x300,200x150";

/// A film size, written `WIDTHxHEIGHT` (e.g. `800x600`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FilmSize {
    pub width: usize,
    pub height: usize,
}

impl FromStr for FilmSize {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("film size '{s}': expected WIDTHxHEIGHT, e.g. 800x600");
        let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
        let (width, height): (usize, usize) = (
            w.trim().parse().map_err(|_| bad())?,
            h.trim().parse().map_err(|_| bad())?,
        );
        glints::limits::check_film(width, height, 1)
            .map_err(|e| format!("film size '{s}' refused: {e}"))?;
        Ok(FilmSize { width, height })
    }
}

impl fmt::Display for FilmSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

/// Parses a comma-separated list of film sizes (`800x600,400x300`).
pub fn parse_sizes(list: &str) -> Result<Vec<FilmSize>, String> {
    list.split(',').map(str::parse).collect()
}

/// The methods `glints bench --scene` runs when `--methods` is not given: every P-NDF
/// method of the registry ([`Method::ALL`]) except the brute-force `reference`.
pub fn default_methods() -> Vec<Method> {
    Method::ALL
        .into_iter()
        .filter(|&m| m != Method::Reference)
        .collect()
}

/// An image's error against a reference over the pixels of a mask, every channel counted:
/// with `d = x − ref`, `rel_l1 = Σ|d| / Σ|ref|`, `rel_rmse = √(mean d²) / mean |ref|` and
/// `mean_ratio = mean x / mean ref`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaskedError {
    /// Relative L1 error.
    pub rel_l1: f64,
    /// Relative RMSE.
    pub rel_rmse: f64,
    /// Mean of the image over mean of the reference.
    pub mean_ratio: f64,
}

/// [`MaskedError`] of `image` against `reference` over the pixels where `mask` is true.
/// Errors for mismatched lengths, an empty mask or a reference that is black there (the
/// relative errors are then undefined).
pub fn masked_error(
    image: &[[f32; 3]],
    reference: &[[f32; 3]],
    mask: &[bool],
) -> Result<MaskedError, String> {
    if image.len() != reference.len() || mask.len() != reference.len() {
        return Err(format!(
            "image error: {} image pixels, {} reference pixels, {} mask entries",
            image.len(),
            reference.len(),
            mask.len()
        ));
    }
    let (mut l1, mut l2, mut sum, mut sum_abs, mut sum_ref, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0, 0);
    for ((a, b), _) in image.iter().zip(reference).zip(mask).filter(|(_, &m)| m) {
        for c in 0..3 {
            let (x, r) = (a[c] as f64, b[c] as f64);
            let d = x - r;
            l1 += d.abs();
            l2 += d * d;
            sum += x;
            sum_abs += r.abs();
            sum_ref += r;
        }
        n += 3;
    }
    if n == 0 {
        return Err("image error: no pixel is in the mask".into());
    }
    if sum_abs == 0.0 || sum_ref == 0.0 {
        return Err("image error: the reference is black over the masked pixels".into());
    }
    let n = n as f64;
    Ok(MaskedError {
        rel_l1: l1 / sum_abs,
        rel_rmse: (l2 / n).sqrt() / (sum_abs / n),
        mean_ratio: sum / sum_ref,
    })
}

/// One size × method measurement of `glints bench --scene`.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneBenchRow {
    pub size: FilmSize,
    pub method: Method,
    /// Seconds to load the scene file with `method` (maps, evaluators) and build Embree's
    /// scene; the same for every size of a method: `setup`'s total.
    pub setup_seconds: f64,
    /// That setup's stages (the load's, then `Embree scene`).
    pub setup: SetupTimes,
    /// The render call: wall seconds, rays and P-NDF queries.
    pub render: RenderSummary,
    /// Pixels whose primary hit is a glint material (the error's mask).
    pub glint_pixels: usize,
    /// Error against the `exact` render at the same size over those pixels.
    pub error: MaskedError,
}

/// The `--scene` name of the built-in demo (the scene `glints render` renders without a file).
pub const DEMO_SCENE: &str = "demo";

/// A scene file (TOML, or Mitsuba XML for a `.xml` name; for [`DEMO_SCENE`], the built-in
/// demo) loaded with `method` and built, with the seconds that took; the Embree build is
/// the last of the description's setup stages.
pub fn setup(
    path: &Path,
    method: Method,
    device: &Device,
) -> Result<(SceneDesc, RenderScene, f64), String> {
    let mut desc = if path == Path::new(DEMO_SCENE) && !path.exists() {
        let mut d = demo::demo_scene(800, 600)?;
        let start = Instant::now();
        d.set_method(method)?;
        d.setup.push(
            StageKind::Material,
            format!("demo materials' evaluators ({method})"),
            start.elapsed().as_secs_f64(),
        );
        d
    } else {
        let options = LoadOptions {
            method: Some(method),
            ..LoadOptions::default()
        };
        load_any(path, &options)?.scene
    };
    let start = Instant::now();
    let scene = desc.build(device)?;
    desc.setup.push(
        StageKind::Embree,
        "Embree scene",
        start.elapsed().as_secs_f64(),
    );
    let seconds = desc.setup.total();
    Ok((desc, scene, seconds))
}

/// Renders `desc`'s built `scene` at `size` (the file's spp and filter, the camera's field
/// of view kept).
fn render_at(
    desc: &SceneDesc,
    scene: &RenderScene,
    size: FilmSize,
) -> Result<(Film, RenderSummary), String> {
    let camera = desc.camera.camera(size.width, size.height)?;
    let settings = bench_settings(desc, size.width, size.height, false, desc.film.spp);
    render(scene, &camera, &settings)
}

/// `glints bench --scene`: renders the scene file at `path` at every size in `sizes` with
/// every method in `methods` (duplicates dropped; `reference` is refused: it is the
/// brute-force render, see `glints chart --scene`), and with `exact` as the reference
/// (rendered once per size, reused for an `exact` row). Rows are ordered by size, then
/// method. Progress goes to stderr.
pub fn run_scene_bench(
    path: &Path,
    sizes: &[FilmSize],
    methods: &[Method],
) -> Result<Vec<SceneBenchRow>, String> {
    if sizes.is_empty() || methods.is_empty() {
        return Err("bench --scene: needs at least one size and one method".into());
    }
    if methods.contains(&Method::Reference) {
        return Err(
            "bench --scene: method 'reference' is the brute-force render, not a P-NDF method \
             (it is measured by glints chart --scene); leave it out of --methods"
                .into(),
        );
    }
    let mut unique: Vec<Method> = Vec::new();
    for &m in methods {
        if !unique.contains(&m) {
            unique.push(m);
        }
    }
    let device = Device::shared().map_err(|e| format!("Embree: {e}"))?;
    let (desc, scene, exact_setup) = setup(path, Method::Exact, &device)?;
    let exact_stages = desc.setup.clone();
    if !desc
        .objects
        .iter()
        .any(|o| matches!(desc.materials[o.material], Material::Glint(_)))
    {
        return Err(format!(
            "bench --scene: {} has no object with a glint material, so there is nothing to \
             measure",
            path.display()
        ));
    }
    eprintln!("setup exact: {exact_setup:.2} s ({})", desc.setup);
    // Per size: the exact render (the reference), its summary, and the glint-pixel mask.
    let mut references = Vec::new();
    for &size in sizes {
        let (film, summary) = render_at(&desc, &scene, size)?;
        let camera = desc.camera.camera(size.width, size.height)?;
        let mask: Vec<bool> = primary_materials(&scene, &camera, size.width, size.height)
            .into_iter()
            .map(|m| m.is_some_and(|i| matches!(scene.materials[i], Material::Glint(_))))
            .collect();
        // Checks now, before the other methods run, that the error is defined at this size.
        let glint = mask.iter().filter(|&&m| m).count();
        if glint == 0 {
            return Err(format!(
                "bench --scene at {size}: no pixel's primary hit is a glint material"
            ));
        }
        masked_error(&film.rgb, &film.rgb, &mask).map_err(|e| {
            format!("bench --scene at {size}, the exact render over its {glint} glint pixels: {e}")
        })?;
        eprintln!("exact {size}: {summary}");
        references.push((film, summary, mask));
    }
    drop(scene);
    // rows[size][method]
    let mut rows: Vec<Vec<SceneBenchRow>> = vec![Vec::new(); sizes.len()];
    for &method in &unique {
        let run = if method == Method::Exact {
            None
        } else {
            let (desc, scene, secs) = setup(path, method, &device)?;
            eprintln!("setup {method}: {secs:.2} s ({})", desc.setup);
            Some((desc, scene, secs))
        };
        for (k, &size) in sizes.iter().enumerate() {
            let (reference, reference_summary, mask) = &references[k];
            let rendered: (Film, RenderSummary);
            let (image, summary, setup_seconds, stages) = match &run {
                None => (
                    &reference.rgb,
                    *reference_summary,
                    exact_setup,
                    &exact_stages,
                ),
                Some((desc, scene, secs)) => {
                    rendered = render_at(desc, scene, size)?;
                    eprintln!("{method} {size}: {}", rendered.1);
                    (&rendered.0.rgb, rendered.1, *secs, &desc.setup)
                }
            };
            let error = masked_error(image, &reference.rgb, mask)
                .map_err(|e| format!("bench --scene {method} at {size}: {e}"))?;
            rows[k].push(SceneBenchRow {
                size,
                method,
                setup_seconds,
                setup: stages.clone(),
                render: summary,
                glint_pixels: mask.iter().filter(|&&m| m).count(),
                error,
            });
        }
    }
    Ok(rows.concat())
}

/// The scene-bench rows as a Markdown table.
pub fn scene_bench_table(rows: &[SceneBenchRow]) -> String {
    let mut s = String::from(
        "| size | method | setup s | render s | P-NDF queries | queries/s | glint px | rel. L1 | \
         rel. RMSE | mean / exact mean |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.3} | {} | {:.0} | {} | {:.3e} | {:.3e} | {:.4} |",
            r.size,
            r.method,
            r.setup_seconds,
            r.render.seconds,
            r.render.pndf_queries,
            r.render.queries_per_second(),
            r.glint_pixels,
            r.error.rel_l1,
            r.error.rel_rmse,
            r.error.mean_ratio
        );
    }
    s
}

/// The setup of each method's rows (once per method, in the rows' order) as a Markdown
/// table: seconds per stage kind ([`StageKind::ALL`]'s columns), the total, and the mesh
/// files' bytes and their reading rate (MB/s of file size over the mesh stages that read a
/// file; `–` without mesh files).
pub fn scene_setup_table(rows: &[SceneBenchRow]) -> String {
    let mut s = String::from("| method |");
    for kind in StageKind::ALL {
        let _ = write!(s, " {} s |", kind.name());
    }
    s += " total s | mesh files | mesh MB/s |\n|---|";
    s += &"---|".repeat(StageKind::ALL.len() + 3);
    s += "\n";
    let mut seen = Vec::new();
    for r in rows {
        if seen.contains(&r.method) {
            continue;
        }
        seen.push(r.method);
        let _ = write!(s, "| {} |", r.method);
        for kind in StageKind::ALL {
            let _ = write!(s, " {:.3} |", r.setup.of(kind));
        }
        let (files, bytes, seconds) = r.setup.mesh_files();
        let rate = if files > 0 && seconds > 0.0 {
            format!("{:.0}", bytes as f64 / 1e6 / seconds)
        } else {
            "–".into()
        };
        let _ = writeln!(
            s,
            " {:.3} | {files} ({}) | {rate} |",
            r.setup.total(),
            bytes_text(bytes)
        );
    }
    s
}

/// The scene-bench rows as CSV, one line per size × method after the header.
pub fn scene_bench_csv(rows: &[SceneBenchRow]) -> String {
    let mut s = String::from(
        "width,height,method,setup_seconds,render_seconds,pndf_queries,queries_per_second,\
         glint_pixels,rel_l1,rel_rmse,mean_ratio\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{:e},{:e},{},{:e},{},{:e},{:e},{:e}",
            r.size.width,
            r.size.height,
            r.method,
            r.setup_seconds,
            r.render.seconds,
            r.render.pndf_queries,
            r.render.queries_per_second(),
            r.glint_pixels,
            r.error.rel_l1,
            r.error.rel_rmse,
            r.error.mean_ratio
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_rmse_of_a_uniform_offset() {
        let reference = vec![[1.0, 2.0, 3.0]; 4];
        let image: Vec<[f32; 3]> = reference.iter().map(|p| p.map(|v| v + 0.5)).collect();
        // RMSE 0.5, mean of the reference 2.
        let e = relative_rmse(&image, &reference).unwrap();
        assert!((e - 0.25).abs() < 1e-12, "{e}");
        assert_eq!(relative_rmse(&image[..2], &reference), None);
        assert_eq!(relative_rmse(&image, &[[0.0; 3]; 4]), None);
    }

    #[test]
    fn equal_error_spp_interpolates_and_extrapolates_at_minus_one_half() {
        // Exact spp^-1/2 law: error 1 at 1 spp.
        let pts: Vec<(f64, f64)> = [1.0, 4.0, 16.0, 64.0]
            .iter()
            .map(|&n: &f64| (n, 1.0 / n.sqrt()))
            .collect();
        let (n, ex) = spp_at_error(&pts, 0.25).unwrap();
        assert!((n - 16.0).abs() < 1e-9 && !ex, "{n}");
        let (n, ex) = spp_at_error(&pts, 1.0 / 3.0).unwrap();
        assert!((n - 9.0).abs() < 1e-9 && !ex, "{n}");
        let (n, ex) = spp_at_error(&pts, 1.0 / 32.0).unwrap();
        assert!((n - 1024.0).abs() < 1e-6 && ex, "{n}");
        assert_eq!(spp_at_error(&pts, 2.0), None);
        let times = [(1.0, 0.1), (64.0, 6.4)];
        assert!((time_at_spp(&times, 1024.0).unwrap() - 102.4).abs() < 1e-9);
        assert!((time_at_spp(&times, 8.0).unwrap() - 0.8).abs() < 1e-9);
    }

    #[test]
    fn noise_constant_inverts_the_nested_error_model() {
        let (c, m) = (120.0f64, 16384.0);
        let pts: Vec<(f64, f64)> = [4.0, 64.0, 4096.0, 16384.0]
            .iter()
            .map(|&n: &f64| (n, c * (1.0 / n - 1.0 / m).sqrt()))
            .collect();
        let got = noise_constant(&pts, m).unwrap();
        assert!((got - c).abs() < 1e-9, "{got}");
        assert_eq!(noise_constant(&pts[3..], m), None);
    }

    #[test]
    fn masked_error_matches_hand_computed_values() {
        // Pixel 0 (masked): ref (1, 2, 3), image (2, 2, 1): d = (1, 0, −2).
        // Pixel 1 (masked): ref (0, 0, 2), image (0, 1, 2): d = (0, 1, 0).
        // Pixel 2 (not masked) is wildly off and must not count.
        let reference = [[1.0, 2.0, 3.0], [0.0, 0.0, 2.0], [1.0, 1.0, 1.0]];
        let image = [[2.0, 2.0, 1.0], [0.0, 1.0, 2.0], [100.0, 0.0, -5.0]];
        let mask = [true, true, false];
        let e = masked_error(&image, &reference, &mask).unwrap();
        // Σ|d| = 4, Σ|ref| = 8; mean d² = 6/6 = 1, mean |ref| = 8/6; means 8/6 and 8/6.
        assert!((e.rel_l1 - 0.5).abs() < 1e-12, "{e:?}");
        assert!((e.rel_rmse - 0.75).abs() < 1e-12, "{e:?}");
        assert!((e.mean_ratio - 1.0).abs() < 1e-12, "{e:?}");
        let half = masked_error(&image, &reference, &[true, false, false]).unwrap();
        // Σ|d| = 3 over Σ|ref| = 6; √(5/3) / 2; mean ratio 5/6.
        assert!((half.rel_l1 - 0.5).abs() < 1e-12, "{half:?}");
        assert!((half.rel_rmse - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-12);
        assert!((half.mean_ratio - 5.0 / 6.0).abs() < 1e-12);
        let same = masked_error(&reference, &reference, &mask).unwrap();
        assert_eq!(
            (same.rel_l1, same.rel_rmse, same.mean_ratio),
            (0.0, 0.0, 1.0)
        );
    }

    #[test]
    fn masked_error_refuses_undefined_cases() {
        let px = [[1.0f32, 1.0, 1.0]; 2];
        let err = masked_error(&px, &px, &[false, false]).unwrap_err();
        assert!(err.contains("no pixel"), "{err}");
        let black = [[0.0f32; 3]; 2];
        let err = masked_error(&px, &black, &[true, true]).unwrap_err();
        assert!(err.contains("black"), "{err}");
        let err = masked_error(&px[..1], &px, &[true, true]).unwrap_err();
        assert!(err.contains("1 image pixels"), "{err}");
    }

    #[test]
    fn film_sizes_parse_and_bad_ones_are_named() {
        assert_eq!(
            parse_sizes(DEFAULT_SIZES).unwrap(),
            [(800, 600), (400, 300), (200, 150)].map(|(width, height)| FilmSize { width, height })
        );
        assert_eq!(
            FilmSize {
                width: 48,
                height: 36
            }
            .to_string(),
            "48x36"
        );
        for bad in ["48by36", "48x", "x36", "0x10", "40000x10", "-4x3"] {
            let err = bad.parse::<FilmSize>().unwrap_err();
            assert!(err.contains(bad), "{bad}: {err}");
        }
        assert!(parse_sizes("48x36,oops").unwrap_err().contains("oops"));
    }

    #[test]
    fn default_methods_are_the_registry_without_reference() {
        let m = default_methods();
        assert!(!m.contains(&Method::Reference));
        assert_eq!(m.len(), Method::ALL.len() - 1);
        assert!(m.contains(&Method::Exact) && m.contains(&Method::Smooth));
    }
}
