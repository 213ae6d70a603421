//! `glints render`: loads a scene, applies the command-line overrides, renders (the whole
//! film, a crop or a tile; one frame or a sequence) and writes the EXR and PNG.

use super::farm::{check_crop, output_path, parse_crop, parse_frames, tile_band, FrameRange};
use clap::Args;
use glints::import::{load_any, LoadOptions};
use glints::integrators::estimator::describe_lights;
use glints::io::tonemap::{preview, MAX_EXPOSURE_EV};
use glints::io::{
    check_writable, same_file, stage_exr_rgb_window, stage_png_srgb, ExrWindow, Tonemap,
};
use glints::ndf::Method;
use glints::render::{render_window, Film, Mode, PixelWindow, RenderSettings, RenderSummary};
use glints::scene::animation::Animation;
use glints::scene::{demo, Integrator, RenderScene, SceneDesc, StageKind};
use glints::trace::Device;
use std::path::PathBuf;

/// `glints render [SCENE] ...`
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// Scene file: TOML (docs/scene-format.md) or Mitsuba XML for a `.xml` name
    /// (docs/mitsuba-import.md); the built-in demo when omitted.
    pub scene: Option<PathBuf>,
    /// Which built-in demo renders when no scene is given: `studio` (three softboxes the
    /// metals reflect and a small key light for the glints, direct lighting, 1 sample per
    /// pixel), `lamps` (three small lights) or `sky` (a procedural sky and the sun, path
    /// traced, 16 samples per pixel).
    #[arg(long, default_value = "studio")]
    pub demo: String,
    /// `-D name=value`: a `$name` parameter of a Mitsuba XML scene (repeatable; overrides
    /// its `<default>`).
    #[arg(short = 'D', value_name = "NAME=VALUE")]
    pub defines: Vec<String>,
    /// Mitsuba XML: parameters that change how the image is computed or stored but not
    /// what it converges to are errors instead of warnings.
    #[arg(long, conflicts_with = "lenient")]
    pub strict: bool,
    /// Mitsuba XML: such parameters are warnings (the default; kept as an alias).
    #[arg(long)]
    pub lenient: bool,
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
    /// Hold each pixel's half vector constant over its footprint (Yan et al. 2014's model)
    /// instead of letting it turn as the pixel's rays move, for every glint material.
    #[arg(long)]
    pub constant_half_vector: bool,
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
    /// Memory the normal index (exact's and auto's pruning) may keep, MB, for all maps
    /// together (default: no bound). Beyond it, index tiles are rebuilt per query: the same
    /// image, slower.
    #[arg(long, value_name = "MB")]
    pub index_memory: Option<f64>,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
    /// Before rendering, print a few plain lines on stderr: the setup stages (each map made,
    /// each glint material's evaluators, the Embree scene) and how each light is estimated
    /// (light sampling with D, MIS or BSDF sampling without D, per light and glint
    /// material; docs/sampling.md).
    #[arg(short, long)]
    pub verbose: bool,
    /// Render the scene twice, glint materials replaced by their smooth baseline on the
    /// right half (not with `--crop` or `--tiles`).
    #[arg(long)]
    pub compare_smooth: bool,
    /// PNG exposure in stops: values scaled by 2^EV before `--tonemap` (the EXR stays
    /// linear), at most ±64.
    #[arg(
        long,
        value_name = "EV",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub exposure: f64,
    /// PNG tone curve: `clamp` (to [0, 1]), `aces` (Narkowicz 2015 fit) or `reinhard`
    /// (x/(1+x)); the EXR stays linear.
    #[arg(long, default_value = "clamp")]
    pub tonemap: Tonemap,
    /// Render only the pixels X0..X1 of rows Y0..Y1 (half-open): the EXR's data window is
    /// the crop inside the full film's display window; the PNG shows the crop.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_crop, conflicts_with = "tiles")]
    pub crop: Option<PixelWindow>,
    /// Split the film into N horizontal bands of rows and render the one `--tile-index`
    /// names (an EXR with that band as its data window).
    #[arg(long, value_name = "N", requires = "tile_index")]
    pub tiles: Option<usize>,
    /// Which band of `--tiles`, 0 (top) to N − 1.
    #[arg(long, value_name = "I", requires = "tiles")]
    pub tile_index: Option<usize>,
    /// Frames A..B (B excluded), A..=B or K of the scene's `[animation]`, each written to the
    /// output names with the frame number: `-o shot.exr` gives `shot.0000.exr`, … (or `%04d`
    /// in the name is replaced).
    #[arg(long, value_name = "A..B", value_parser = parse_frames)]
    pub frames: Option<FrameRange>,
}

impl Default for RenderArgs {
    /// The command line `glints render` with no arguments.
    fn default() -> Self {
        RenderArgs {
            scene: None,
            output: PathBuf::from("render.exr"),
            png: None,
            width: None,
            height: None,
            spp: None,
            method: None,
            tolerance: None,
            constant_half_vector: false,
            lod_threshold: None,
            integrator: None,
            max_depth: None,
            threads: 0,
            index_memory: None,
            quiet: false,
            verbose: false,
            compare_smooth: false,
            demo: "studio".into(),
            defines: Vec::new(),
            strict: false,
            lenient: false,
            exposure: 0.0,
            tonemap: Tonemap::Clamp,
            crop: None,
            tiles: None,
            tile_index: None,
            frames: None,
        }
    }
}

/// Largest `--threads`.
pub const MAX_THREADS: usize = 256;

/// Sub-pixel rays per pixel of the brute-force reference render when `--spp` is not given.
pub const REFERENCE_SPP: u32 = 256;

/// Loads (or builds) the scene, applies the overrides, renders and writes the images (one
/// pair per frame of `--frames`); the summary adds up every render.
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
    if args.exposure.is_nan() || args.exposure.abs() > MAX_EXPOSURE_EV {
        return Err(format!(
            "--exposure must be a number of stops in -{MAX_EXPOSURE_EV}..={MAX_EXPOSURE_EV}, \
             got {}",
            args.exposure
        ));
    }
    let split = args.crop.is_some() || args.tiles.is_some() || args.tile_index.is_some();
    if args.crop.is_some() && (args.tiles.is_some() || args.tile_index.is_some()) {
        return Err("--crop and --tiles cannot be combined".into());
    }
    if args.tiles.is_some() != args.tile_index.is_some() {
        return Err("--tiles N and --tile-index I go together".into());
    }
    if split && args.compare_smooth {
        return Err("--compare-smooth renders the whole film; not with --crop or --tiles".into());
    }
    // Before any work: both outputs must be writable, so a bad --png cannot fail after
    // the render (and after the EXR was replaced).
    let first = args.frames.map(|f| f.start);
    for p in [&args.output, &png] {
        check_writable(&output_path(p, first)).map_err(|e| e.to_string())?;
    }
    if let Some(mb) = args.index_memory {
        if !(mb.is_finite() && mb >= 0.0) {
            return Err(format!(
                "--index-memory must be a finite number of MB ≥ 0, got {mb}"
            ));
        }
        glints::ndf::map::index::set_index_memory_budget((mb * 1e6).min(usize::MAX as f64) as usize);
    }
    let start = std::time::Instant::now();
    let PreparedScene {
        desc,
        animation,
        width,
        height,
        spp,
        reference,
    } = prepare_scene(args)?;
    let frames = frame_list(args.frames, animation.as_ref())?;
    let window = match (args.crop, args.tiles, args.tile_index) {
        (Some(crop), _, _) => {
            check_crop(crop, width, height)?;
            crop
        }
        (None, Some(n), Some(i)) => tile_band(n, i, width, height)?,
        _ => PixelWindow::full(width, height),
    };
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
    let mut setup = desc.setup.clone();
    let device = setup
        .time(StageKind::Embree, "Embree device", Device::shared)
        .map_err(|e| format!("Embree: {e}"))?;
    // The command line's overrides (a --method rebuilds the glint materials' evaluators)
    // and checks are a stage of their own: the stages add up to the whole setup.
    let rest = start.elapsed().as_secs_f64() - setup.total();
    setup.push(StageKind::Scene, "overrides and checks", rest.max(0.0));
    let mut total = RenderSummary::default();
    for (i, frame) in frames.into_iter().enumerate() {
        let mut at_frame = desc.clone();
        if let (Some(a), Some(k)) = (&animation, frame) {
            a.apply(k, &mut at_frame)?;
        }
        let render = |scene: &RenderScene| {
            let camera = at_frame.camera.camera(width, height)?;
            render_window(scene, &camera, &settings, window, &|_| true).map_err(|e| e.to_string())
        };
        let mut frame_setup = setup.clone();
        let scene = frame_setup.time(StageKind::Embree, "Embree scene", || {
            at_frame.build(&device)
        })?;
        if args.verbose && i == 0 {
            for stage in &frame_setup.0 {
                eprintln!("glints: setup: {} {:.2} s", stage.what, stage.seconds);
            }
            for line in describe_lights(&scene) {
                eprintln!("glints: {line}");
            }
        }
        let (mut film, mut summary) = render(&scene)?;
        drop(scene);
        if args.compare_smooth {
            let (right, s2) = render(&at_frame.with_smooth_baseline().build(&device)?)?;
            film = Film::side_by_side(&film, &right);
            add(&mut summary, &s2);
        }
        // A scene's animation without --frames renders frame 0 to the names as given.
        let number = frame.filter(|_| args.frames.is_some());
        let outputs = (output_path(&args.output, number), output_path(&png, number));
        write_images(&film, window, (width, height), &outputs, args)?;
        if !args.quiet {
            let memory =
                peak_memory_mb().map_or(String::new(), |mb| format!("; peak memory {mb:.0} MB"));
            let which = frame.map_or(String::new(), |k| format!("frame {k}: "));
            eprintln!(
                "{which}scene setup {:.2} s ({frame_setup}); render {summary}{memory}",
                frame_setup.total(),
            );
        }
        add(&mut total, &summary);
    }
    let capped = desc.capped_queries();
    if capped > 0 {
        // Reported even with --quiet: these pixels were not computed at the asked accuracy.
        eprintln!(
            "glints: warning: {capped} P-NDF queries exceeded a work cap and were answered \
             coarser (auto: footprints wider than {} texels use smooth; exact, yan14, lod, \
             wu25: footprints spanning more than {} periods or {} texels of a wrap map, and \
             not uniform over its period, are narrowed)",
            glints::ndf::auto::MAX_FOOTPRINT_SIGMA,
            glints::ndf::MAX_PERIODS,
            glints::ndf::MAX_REGION_TEXELS
        );
    }
    Ok(total)
}

/// A scene as `glints render` renders it: loaded (or the demo built), the command line's
/// overrides applied and the film checked.
pub struct PreparedScene {
    pub desc: SceneDesc,
    pub animation: Option<Animation>,
    pub width: usize,
    pub height: usize,
    /// Samples per pixel, or sub-pixel rays per pixel of a reference render.
    pub spp: u32,
    /// Whether this is the brute-force reference render (`--method reference`).
    pub reference: bool,
}

/// Loads the scene `args` names (or builds the demo) and applies and checks its overrides:
/// every error `glints render` can give before it renders.
pub fn prepare_scene(args: &RenderArgs) -> Result<PreparedScene, String> {
    let (mut desc, animation): (SceneDesc, Option<Animation>) = match &args.scene {
        // Glint materials are built once, with the overriding method if one is given.
        Some(path) => {
            let options = LoadOptions {
                method: args.method,
                defines: args.defines.clone(),
                strict: args.strict,
            };
            let loaded = load_any(path, &options)?;
            for w in &loaded.warnings {
                eprintln!("glints: warning: {w}");
            }
            (loaded.scene, loaded.animation)
        }
        None => match args.demo.as_str() {
            "studio" => (demo::demo_studio_scene(800, 600)?, None),
            "lamps" => (demo::demo_scene(800, 600)?, None),
            "sky" => (demo::demo_sky_scene(800, 600)?, None),
            other => {
                return Err(format!(
                    "--demo: unknown demo \"{other}\" (expected \"studio\", \"lamps\" or \"sky\")"
                ))
            }
        },
    };
    if let Some(t) = args.tolerance {
        desc.set_tolerance(t)?;
    }
    if args.constant_half_vector {
        desc.set_half_vector_turns(false);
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
    glints::limits::check_film(width, height, spp)?;
    Ok(PreparedScene {
        desc,
        animation,
        width,
        height,
        spp,
        reference,
    })
}

/// The frames `--frames` renders of a scene with `animation`: `None` for a still scene,
/// frame 0 of an animated one without `--frames`.
pub fn frame_list(
    frames: Option<FrameRange>,
    animation: Option<&Animation>,
) -> Result<Vec<Option<u32>>, String> {
    Ok(match (frames, animation) {
        (None, None) => vec![None],
        // A scene with an animation and no --frames: its frame 0.
        (None, Some(_)) => vec![Some(0)],
        (Some(f), Some(a)) if f.end <= a.frames => (f.start..f.end).map(Some).collect(),
        (Some(f), Some(a)) => {
            return Err(format!(
                "--frames {}..{} goes past the scene's {} frames (0..{})",
                f.start, f.end, a.frames, a.frames
            ))
        }
        (Some(_), None) => {
            return Err("--frames needs a scene file with an [animation] table".into())
        }
    })
}

/// `b`'s counts and time added to `a`'s.
fn add(a: &mut RenderSummary, b: &RenderSummary) {
    a.seconds += b.seconds;
    a.pixels += b.pixels;
    a.camera_rays += b.camera_rays;
    a.shadow_rays += b.shadow_rays;
    a.bounce_rays += b.bounce_rays;
    a.pndf_queries += b.pndf_queries;
}

/// Writes the EXR (linear; a data window inside the `display` film when `window` is not all
/// of it) and the PNG preview (exposure and tone curve applied) of `film`, both encoded
/// before either replaces its target.
fn write_images(
    film: &Film,
    window: PixelWindow,
    display: (usize, usize),
    (exr, png): &(PathBuf, PathBuf),
    args: &RenderArgs,
) -> Result<(), String> {
    let rgb = film.interleaved();
    let exr_window = (window != PixelWindow::full(display.0, display.1)).then_some(ExrWindow {
        display_width: display.0,
        display_height: display.1,
        x0: window.x0,
        y0: window.y0,
    });
    let exr = stage_exr_rgb_window(exr, film.width, film.height, exr_window, &rgb)
        .map_err(|e| e.to_string())?;
    let shown = preview(&rgb, args.exposure, args.tonemap);
    let png = stage_png_srgb(png, film.width, film.height, &shown).map_err(|e| e.to_string())?;
    exr.commit().map_err(|e| e.to_string())?;
    png.commit().map_err(|e| e.to_string())
}

/// The process's peak resident memory in MB (`VmHWM` of `/proc/self/status`; `None` where
/// that is not available).
pub fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
