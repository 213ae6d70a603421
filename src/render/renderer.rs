//! The renderer: camera rays per pixel, their radiance from an [`Integrator`], tiles in
//! parallel with rayon.
//!
//! Pixel filter: a Gaussian of standard deviation `σf` (pixels). With one sample per pixel
//! the ray goes through the pixel centre and the P-NDF footprint carries the whole filter
//! (`Σ = σf² Juv Juvᵀ`). With `n > 1` samples the filter is split evenly between jitter and
//! footprint: sample positions are drawn from a Gaussian of std `σf/√2` and each footprint
//! uses `σf/√2`, so their convolution is the same `σf` filter (to first order in the UV
//! mapping). The brute-force reference draws its sub-pixel rays from the full `σf` Gaussian
//! and shades each with `G_r` around the one interpolated normal it hits.

use super::film::{Film, PixelWindow};
use crate::integrators::{self, Counters, Integrator, LookupKind};
use crate::ndf::rng::Pcg32;
use crate::scene::camera::Camera;
use crate::scene::RenderScene;
use crate::trace;
use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// How glint materials find their NDF.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The P-NDF over each sample's footprint (the method the materials were built with).
    Pndf,
    /// Brute force: `rays_per_pixel` sub-pixel rays, each shading with `G_r` at the single
    /// interpolated normal it hits.
    Reference { rays_per_pixel: u32 },
}

/// What to render and how.
#[derive(Clone, Copy, Debug)]
pub struct RenderSettings {
    pub width: usize,
    pub height: usize,
    /// Samples per pixel in [`Mode::Pndf`].
    pub spp: u32,
    /// Gaussian pixel filter standard deviation `σf`, pixels.
    pub filter_sigma: f64,
    pub mode: Mode,
    /// How light is gathered along each camera ray.
    pub integrator: Integrator,
    /// Worker threads, at most [`MAX_RENDER_THREADS`] (0: one per core). Renders with the
    /// same count share one pool that outlives them.
    pub threads: usize,
    /// Show a progress bar (only drawn when stderr is a terminal).
    pub progress: bool,
    /// Largest square tile size, pixels; smaller where the pixel window would otherwise have
    /// fewer than 64 tiles (so costly pixels spread over every thread).
    pub tile_size: usize,
}

/// Work counts and timing of one render.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderSummary {
    pub seconds: f64,
    pub pixels: u64,
    pub camera_rays: u64,
    pub shadow_rays: u64,
    /// Rays along BSDF samples (MIS and path bounces).
    pub bounce_rays: u64,
    pub pndf_queries: u64,
}

impl RenderSummary {
    /// Camera, shadow and bounce rays per second.
    pub fn rays_per_second(&self) -> f64 {
        (self.camera_rays + self.shadow_rays + self.bounce_rays) as f64 / self.seconds.max(1e-9)
    }

    /// P-NDF queries per second (of the whole render's wall time).
    pub fn queries_per_second(&self) -> f64 {
        self.pndf_queries as f64 / self.seconds.max(1e-9)
    }

    fn add(&mut self, o: &Counters) {
        self.camera_rays += o.camera_rays;
        self.shadow_rays += o.shadow_rays;
        self.bounce_rays += o.bounce_rays;
        self.pndf_queries += o.pndf_queries;
    }
}

impl fmt::Display for RenderSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} px in {:.2} s: {} camera + {} shadow + {} bounce rays ({:.2} Mrays/s), {} P-NDF queries ({:.2} M/s)",
            self.pixels,
            self.seconds,
            self.camera_rays,
            self.shadow_rays,
            self.bounce_rays,
            self.rays_per_second() * 1e-6,
            self.pndf_queries,
            self.queries_per_second() * 1e-6
        )
    }
}

/// A tile's origin, its pixels' (mean, variance of the mean) row by row, and its counters.
type TileResult = (usize, usize, Vec<([f32; 3], [f32; 3])>, Counters);

/// Why [`render_with_progress`] produced no image.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RenderError {
    /// Bad settings or a thread pool that cannot start; the message says which.
    #[error("{0}")]
    Invalid(String),
    /// The progress callback asked to stop.
    #[error("render: cancelled by the progress callback")]
    Cancelled,
}

/// Most worker threads a render accepts ([`RenderSettings::threads`]): the limit
/// [`crate::limits::MAX_THREADS`] as a count.
pub const MAX_RENDER_THREADS: usize = crate::limits::MAX_THREADS as usize;

/// How many worker pools (one per distinct thread count) are kept for later renders.
const CACHED_POOLS: usize = 4;

/// Fewest tiles a render cuts its window into where the window allows (see
/// [`RenderSettings::tile_size`]): sixteen per thread on a 4-core machine.
const MIN_TILES: usize = 64;

/// The worker pool for renders on `threads` threads (0: one per core): made once and reused,
/// so a render leaves no threads exiting behind it. The [`CACHED_POOLS`] most recently used
/// counts are kept; an older pool is dropped (its threads exit once no render uses it).
fn worker_pool(threads: usize) -> Result<Arc<rayon::ThreadPool>, RenderError> {
    static POOLS: Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());
    let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(i) = pools.iter().position(|(n, _)| *n == threads) {
        let entry = pools.remove(i);
        let pool = Arc::clone(&entry.1);
        pools.push(entry);
        return Ok(pool);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("glints-render-{i}"))
        .start_handler(|_| trace::set_flush_denormals())
        .build()
        .map_err(|e| RenderError::Invalid(format!("render: cannot start worker threads: {e}")))?;
    let pool = Arc::new(pool);
    if pools.len() == CACHED_POOLS {
        pools.remove(0);
    }
    pools.push((threads, Arc::clone(&pool)));
    Ok(pool)
}

/// Renders `scene` through `camera`. Errors only for bad settings or a thread pool that
/// cannot start.
pub fn render(
    scene: &RenderScene,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<(Film, RenderSummary), String> {
    render_with_progress(scene, camera, settings, &|_| true).map_err(|e| e.to_string())
}

/// [`render`], calling `progress(fraction)` after each finished tile with the fraction of
/// tiles done (increasing, 1 after the last). Calls come from the worker threads, one at a
/// time. Returning `false` cancels: tiles not yet started are skipped and the result is
/// [`RenderError::Cancelled`].
pub fn render_with_progress(
    scene: &RenderScene,
    camera: &Camera,
    settings: &RenderSettings,
    progress: &(dyn Fn(f64) -> bool + Sync),
) -> Result<(Film, RenderSummary), RenderError> {
    let window = PixelWindow::full(settings.width, settings.height);
    render_window(scene, camera, settings, window, progress)
}

/// [`render_with_progress`] of the film pixels in `window` only: a `window.width() ×
/// window.height()` film whose every pixel is bit-identical to the same pixel of the whole
/// render (a pixel's samples depend only on its position in the whole film).
pub fn render_window(
    scene: &RenderScene,
    camera: &Camera,
    settings: &RenderSettings,
    window: PixelWindow,
    progress: &(dyn Fn(f64) -> bool + Sync),
) -> Result<(Film, RenderSummary), RenderError> {
    let (w, h) = (settings.width, settings.height);
    if w == 0
        || h == 0
        || settings.spp == 0
        || settings.filter_sigma.is_nan()
        || settings.filter_sigma <= 0.0
    {
        return Err(RenderError::Invalid(
            "render: width, height and spp must be ≥ 1 and the filter σ > 0".into(),
        ));
    }
    if settings.threads > MAX_RENDER_THREADS {
        return Err(RenderError::Invalid(format!(
            "render: threads = {} must be at most {MAX_RENDER_THREADS} (0 for one per core)",
            settings.threads
        )));
    }
    if let Mode::Reference { rays_per_pixel: 0 } = settings.mode {
        return Err(RenderError::Invalid(
            "render: the reference needs at least one ray per pixel".into(),
        ));
    }
    if !window.fits(w, h) {
        return Err(RenderError::Invalid(format!(
            "render: pixel window {}..{} × {}..{} is empty or outside the {w}×{h} film",
            window.x0, window.x1, window.y0, window.y1
        )));
    }
    let pool = worker_pool(settings.threads)?;
    // At least MIN_TILES tiles where the window allows it, whatever the core count (pixels
    // are seeded by position, so the tiling does not change the image): a 16×16 window of
    // costly pixels is otherwise one tile on one thread.
    let per_tile = (window.width() * window.height()) as f64 / MIN_TILES as f64;
    let tile = settings
        .tile_size
        .max(1)
        .min((per_tile.sqrt() as usize).max(1));
    let (x0, y0, x1, y1) = (window.x0, window.y0, window.x1, window.y1);
    let tiles: Vec<(usize, usize)> = (y0..y1)
        .step_by(tile)
        .flat_map(|ty| (x0..x1).step_by(tile).map(move |tx| (tx, ty)))
        .collect();
    let bar = if settings.progress && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let bar = ProgressBar::new(tiles.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {percent:>3}% tiles {pos}/{len} ETA {eta}")
                .expect("valid progress template"),
        );
        bar
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let cancelled = AtomicBool::new(false);
    // Tiles done, and the last count reported. The report lock makes the progress calls one
    // at a time and their fractions increasing, but it is only ever *tried*: a thread that
    // finds it taken leaves its tile to the holder, which re-checks the count after each
    // call. So no thread waits on it while a callback runs — a callback may do anything, even
    // a nested render whose waiting lets this same thread run (and finish) another tile.
    let done = AtomicUsize::new(0);
    let reported = Mutex::new(0usize);
    let finished_tile = || {
        done.fetch_add(1, Ordering::SeqCst);
        while let Ok(mut last) = reported.try_lock() {
            let now = done.load(Ordering::SeqCst);
            if now > *last {
                *last = now;
                if !progress(now as f64 / tiles.len() as f64) {
                    cancelled.store(true, Ordering::Relaxed);
                }
                continue;
            }
            drop(last);
            // A tile finished while the lock was held was left to this thread; look again
            // now the lock is free.
            if done.load(Ordering::SeqCst) == now {
                break;
            }
        }
    };
    let results: Vec<TileResult> = pool.install(|| {
        tiles
            .par_iter()
            .filter(|_| !cancelled.load(Ordering::Relaxed))
            .map(|&(tx, ty)| {
                let mut counters = Counters::default();
                let mut pixels = Vec::with_capacity(tile * tile);
                for y in ty..(ty + tile).min(y1) {
                    for x in tx..(tx + tile).min(x1) {
                        pixels.push(render_pixel(scene, camera, settings, x, y, &mut counters));
                    }
                }
                bar.inc(1);
                finished_tile();
                (tx, ty, pixels, counters)
            })
            .collect()
    });
    bar.finish_and_clear();
    if cancelled.load(Ordering::Relaxed) {
        return Err(RenderError::Cancelled);
    }
    let fw = window.width();
    let mut film = Film::new(fw, window.height());
    let mut summary = RenderSummary {
        pixels: (fw * window.height()) as u64,
        ..Default::default()
    };
    for (tx, ty, pixels, counters) in results {
        summary.add(&counters);
        let tw = (tx + tile).min(x1) - tx;
        for (k, (mean, var)) in pixels.into_iter().enumerate() {
            let i = (ty - y0 + k / tw) * fw + tx - x0 + k % tw;
            film.rgb[i] = mean;
            film.mean_variance[i] = var;
        }
    }
    summary.seconds = start.elapsed().as_secs_f64();
    Ok((film, summary))
}

/// Mean and variance of the mean of one pixel's samples.
fn render_pixel(
    scene: &RenderScene,
    camera: &Camera,
    settings: &RenderSettings,
    x: usize,
    y: usize,
    counters: &mut Counters,
) -> ([f32; 3], [f32; 3]) {
    let mut rng = Pcg32::new((y * settings.width + x) as u64, 0x5eed);
    let (n, jitter, footprint_sigma, reference) = match settings.mode {
        Mode::Pndf if settings.spp == 1 => (1, 0.0, settings.filter_sigma, false),
        Mode::Pndf => {
            let s = settings.filter_sigma / std::f64::consts::SQRT_2;
            (settings.spp, s, s, false)
        }
        Mode::Reference { rays_per_pixel } => (rays_per_pixel, settings.filter_sigma, 0.0, true),
    };
    let (mut sum, mut sum2) = (DVec3::ZERO, DVec3::ZERO);
    for _ in 0..n {
        let (jx, jy) = if jitter > 0.0 {
            rng.normal_pair()
        } else {
            (0.0, 0.0)
        };
        let lens = [rng.next_f64(), rng.next_f64()];
        let ray = camera.generate_ray(
            x as f64 + 0.5 + jx * jitter,
            y as f64 + 0.5 + jy * jitter,
            lens,
        );
        let kind = if reference {
            LookupKind::PointNormal
        } else {
            LookupKind::Footprint {
                ray: &ray,
                filter_sigma: footprint_sigma,
            }
        };
        let l = integrators::radiance(settings.integrator, scene, &ray, kind, &mut rng, counters);
        sum += l;
        sum2 += l * l;
    }
    let mean = sum / n as f64;
    let var = if n > 1 {
        ((sum2 / n as f64 - mean * mean) * (n as f64 / (n as f64 - 1.0))).max(DVec3::ZERO)
            / n as f64
    } else {
        DVec3::ZERO
    };
    (mean.as_vec3().to_array(), var.as_vec3().to_array())
}

/// The material (index into `scene.materials`) of each pixel's primary hit, `None` where
/// the ray misses every object; `width × height`, row-major from the top row. The ray is the
/// one a one-sample render shades: through the pixel centre (and the lens centre of a thin
/// lens). Pixels are traced in parallel on rayon's global pool.
pub fn primary_materials(
    scene: &RenderScene,
    camera: &Camera,
    width: usize,
    height: usize,
) -> Vec<Option<usize>> {
    (0..width * height)
        .into_par_iter()
        .with_min_len(width.max(1))
        .map(|k| {
            let (x, y) = ((k % width) as f64 + 0.5, (k / width) as f64 + 0.5);
            let ray = camera.generate_ray(x, y, [0.0, 0.0]);
            let hit = scene.trace.intersect(&ray.traced())?;
            scene.geometry_material.get(hit.geom_id as usize).copied()
        })
        .collect()
}
