//! `glints render`: loads a scene, applies the command-line overrides, renders and writes
//! the EXR and PNG.

use crate::io::{check_writable, same_file, stage_exr_rgb, stage_png_srgb};
use crate::ndf::Method;
use crate::render::{render, Film, Mode, RenderSettings, RenderSummary};
use crate::scene::{demo, file, Integrator, SceneDesc};
use crate::trace::Device;
use clap::Args;
use std::path::PathBuf;

/// `glints render [SCENE] ...`
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// Scene file (TOML, see docs/scene-format.md); the built-in demo when omitted.
    pub scene: Option<PathBuf>,
    /// Linear EXR output.
    #[arg(short, long, default_value = "render.exr")]
    pub output: PathBuf,
    /// sRGB PNG output (default: the EXR's path with a `.png` extension).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Film width in pixels (overrides the scene).
    #[arg(long)]
    pub width: Option<usize>,
    /// Film height in pixels (overrides the scene).
    #[arg(long)]
    pub height: Option<usize>,
    /// Samples per pixel (overrides the scene); with `--method reference`, sub-pixel rays
    /// per pixel (default 256).
    #[arg(long)]
    pub spp: Option<u32>,
    /// P-NDF method for every glint material, overriding the scene: `auto` (default),
    /// `exact`, `lod`, `smooth`, ... (an unknown name lists them all). `reference` is the brute-force
    /// reference render: `--spp` jittered sub-pixel rays per pixel, each shading with the
    /// roughness Gaussian at the one interpolated normal it hits.
    #[arg(long)]
    pub method: Option<Method>,
    /// Error tolerance of `--method auto`, relative to the footprint's peak P-NDF value
    /// (default 0.01).
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Threshold θ of `--method lod` (default 0.001; 0 is exact): a node of the normal map
    /// is integrated as one linear patch when its footprint share × (residual/σr)² ≤ θ.
    #[arg(long)]
    pub lod_threshold: Option<f64>,
    /// Integrator, overriding the scene: `direct` (lights at the first hit, MIS for lights
    /// with area) or `path` (path tracing, see `--max-depth`).
    #[arg(long)]
    pub integrator: Option<String>,
    /// Longest path of `--integrator path`, in segments (1: emitters only, 2: direct
    /// lighting; default 8, at most 1024). Implies `--integrator path` when the scene
    /// asks for `direct`.
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Worker threads, at most 256 (default 0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
    /// Render the scene twice, glint materials replaced by their smooth baseline on the
    /// right half.
    #[arg(long)]
    pub compare_smooth: bool,
}

/// Largest `--threads`.
pub const MAX_THREADS: usize = 256;

/// Sub-pixel rays per pixel of the brute-force reference render when `--spp` is not given.
pub const REFERENCE_SPP: u32 = 256;

/// Loads (or builds) the scene, applies the overrides, renders and writes the images.
pub fn run_render(args: &RenderArgs) -> Result<RenderSummary, String> {
    let png = args
        .png
        .clone()
        .unwrap_or_else(|| args.output.with_extension("png"));
    if same_file(&png, &args.output) {
        return Err(format!(
            "the EXR and PNG outputs '{}' and '{}' are the same file; give -o a .exr name or \
             --png another path",
            args.output.display(),
            png.display()
        ));
    }
    if args.threads > MAX_THREADS {
        return Err(format!(
            "--threads must be at most {MAX_THREADS}, got {}",
            args.threads
        ));
    }
    // Before any work: both outputs must be writable, so a bad --png cannot fail after
    // the render (and after the EXR was replaced).
    for p in [&args.output, &png] {
        check_writable(p).map_err(|e| e.to_string())?;
    }
    let start = std::time::Instant::now();
    let mut desc: SceneDesc = match &args.scene {
        // Glint materials are built once, with the overriding method if one is given.
        Some(path) => file::load_with_method(path, args.method)?,
        None => demo::demo_scene(800, 600)?,
    };
    if let Some(t) = args.tolerance {
        desc.set_tolerance(t)?;
    }
    if let Some(t) = args.lod_threshold {
        desc.set_lod_threshold(t)?;
    }
    if let Some(m) = args.method {
        desc.set_method(m)?;
    }
    if args.integrator.is_some() || args.max_depth.is_some() {
        let name = args.integrator.as_deref().unwrap_or("path");
        let depth = args.max_depth.or(match desc.integrator {
            Integrator::Path { max_depth } if name == "path" => Some(max_depth),
            _ => None,
        });
        desc.integrator =
            Integrator::from_name(name, depth).map_err(|e| format!("--integrator: {e}"))?;
    }
    let reference = desc.is_reference_render()?;
    let width = args.width.unwrap_or(desc.film.width);
    let height = args.height.unwrap_or(desc.film.height);
    let spp = args.spp.unwrap_or(if reference {
        REFERENCE_SPP
    } else {
        desc.film.spp
    });
    crate::scene::check_film(width, height, spp)?;
    let settings = RenderSettings {
        width,
        height,
        spp: args.spp.unwrap_or(desc.film.spp),
        filter_sigma: desc.film.filter_sigma,
        mode: if reference {
            Mode::Reference {
                rays_per_pixel: spp,
            }
        } else {
            Mode::Pndf
        },
        integrator: desc.integrator,
        threads: args.threads,
        progress: !args.quiet,
        tile_size: 16,
    };
    let camera = desc.camera.camera(width, height)?;
    let device = Device::shared().map_err(|e| format!("Embree: {e}"))?;
    let setup = start.elapsed().as_secs_f64();
    let (mut film, mut summary) = render(&desc.build(&device)?, &camera, &settings)?;
    let capped = desc.capped_queries();
    if args.compare_smooth {
        let smooth = desc.with_smooth_baseline();
        let (right, s2) = render(&smooth.build(&device)?, &camera, &settings)?;
        film = Film::side_by_side(&film, &right);
        summary.seconds += s2.seconds;
        summary.camera_rays += s2.camera_rays;
        summary.shadow_rays += s2.shadow_rays;
        summary.bounce_rays += s2.bounce_rays;
        summary.pndf_queries += s2.pndf_queries;
    }
    let rgb = film.interleaved();
    // Both encoded before either replaces its target.
    let exr =
        stage_exr_rgb(&args.output, film.width, film.height, &rgb).map_err(|e| e.to_string())?;
    let png = stage_png_srgb(&png, film.width, film.height, &rgb).map_err(|e| e.to_string())?;
    exr.commit().map_err(|e| e.to_string())?;
    png.commit().map_err(|e| e.to_string())?;
    if !args.quiet {
        let memory =
            peak_memory_mb().map_or(String::new(), |mb| format!("; peak memory {mb:.0} MB"));
        eprintln!("scene setup (maps, evaluators) {setup:.2} s; render {summary}{memory}");
    }
    if capped > 0 {
        // Reported even with --quiet: these pixels were not computed at the asked accuracy.
        eprintln!(
            "glints: warning: {capped} P-NDF queries exceeded a work cap and were answered \
             coarser (auto: footprints wider than {} texels use smooth; exact, yan14, lod: \
             footprints longer than {} map periods along a direction that is not a map axis \
             are narrowed)",
            crate::ndf::auto::MAX_FOOTPRINT_SIGMA,
            crate::ndf::exact::MAX_PERIODS
        );
    }
    Ok(summary)
}

/// The process's peak resident memory in MB (`VmHWM` of `/proc/self/status`; `None` where
/// that is not available).
fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
