//! `glints ndf`: an image of one P-NDF, `D(s)` over a window of the projected disk.

use clap::Args;
use glam::DVec2;
use glints::io::{load_normal_map, output, Encoding, NormalMapOptions};
use glints::ndf::method::{self, Method, MethodOptions};
use glints::ndf::{
    Addressing, Footprint, PndfConfig, PndfQuery, Precision, ReferenceEvaluator, ReferenceWindow,
};
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// `glints ndf MAP --center X,Y --sigma SX,SY[,DEG] --roughness R ... -o OUT.exr`
#[derive(Args, Debug, Clone)]
pub struct NdfArgs {
    /// Normal map (any image OpenImageIO reads).
    pub map: PathBuf,
    /// Footprint centre in texels: `X,Y` (x along columns, y down the rows).
    #[arg(long, value_name = "X,Y", value_parser = parse_list::<2, 2>)]
    pub center: Numbers,
    /// Footprint standard deviations in texels and rotation in degrees: `SX,SY[,DEG]`; the
    /// covariance is `R diag(SX², SY²) Rᵀ`.
    #[arg(long, value_name = "SX,SY[,DEG]", value_parser = parse_list::<2, 3>)]
    pub sigma: Numbers,
    /// Intrinsic roughness σr in disk units.
    #[arg(long)]
    pub roughness: f64,
    /// Interpolant subdivision k.
    #[arg(long, default_value_t = 4)]
    pub subdiv: u32,
    /// P-NDF method.
    #[arg(long, default_value = "exact")]
    pub method: Method,
    /// Footprint samples of the reference method (one sample set fills the whole window).
    #[arg(long, default_value_t = 10_000_000)]
    pub samples: usize,
    /// Error tolerance of `--method auto`, relative to the footprint's peak D.
    #[arg(long, default_value_t = glints::ndf::auto::DEFAULT_TOLERANCE)]
    pub tolerance: f64,
    /// Seed of the reference method.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Elements per texel side of `--method yan16`.
    #[arg(long, default_value_t = glints::ndf::yan16::DEFAULT_RATE)]
    pub yan16_rate: u32,
    /// Cluster threshold θ of `--method wu25` (0: no level of detail).
    #[arg(long, default_value_t = glints::ndf::wu25::DEFAULT_LOD_THRESHOLD)]
    pub wu25_lod_threshold: f64,
    /// Window `S0,T0,HALF`: the square `[S0−HALF, S0+HALF] × [T0−HALF, T0+HALF]`.
    #[arg(long, value_name = "S0,T0,HALF", default_value = "0,0,1", value_parser = parse_list::<3, 3>)]
    pub window: Numbers,
    /// Grid resolution N (N×N points at the cell centres).
    #[arg(long, default_value_t = 256)]
    pub res: usize,
    /// Normal encoding: auto, unorm or signed.
    #[arg(long, default_value = "auto")]
    pub encoding: String,
    /// The map uses the DirectX convention (green down).
    #[arg(long)]
    pub flip_y: bool,
    /// Clamp addressing instead of wrap.
    #[arg(long)]
    pub clamp: bool,
    /// How the map stores its texels: exact (lossless, the default) or compact (4 bytes per
    /// texel, within half a per-block quantisation step).
    #[arg(long, default_value = "exact")]
    pub precision: String,
    /// Output: single-channel (`Y`) float32 EXR.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write a log-scaled false-colour PNG.
    #[arg(long)]
    pub png: Option<PathBuf>,
}

/// A comma-separated list of finite numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Numbers(pub Vec<f64>);

fn parse_list<const MIN: usize, const MAX: usize>(s: &str) -> Result<Numbers, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|_| format!("'{p}' is not a number"))
                .and_then(|x| {
                    if x.is_finite() {
                        Ok(x)
                    } else {
                        Err(format!("'{p}' is not finite"))
                    }
                })
        })
        .collect::<Result<_, _>>()?;
    if v.len() < MIN || v.len() > MAX {
        let want = if MIN == MAX {
            format!("{MIN}")
        } else {
            format!("{MIN} to {MAX}")
        };
        return Err(format!(
            "expected {want} comma-separated numbers, got {}",
            v.len()
        ));
    }
    Ok(Numbers(v))
}

/// What `glints ndf` computed.
#[derive(Clone, Debug)]
pub struct NdfImage {
    /// `D` at the grid points, row-major, row 0 at the largest `t`, column 0 at the smallest `s`.
    pub values: Vec<f32>,
    /// Grid resolution.
    pub res: usize,
    /// `∫ D ds dt` over the window (midpoint rule).
    pub integral: f64,
    /// Seconds spent evaluating (precomputation excluded).
    pub seconds: f64,
    /// Seconds spent building the method's evaluator (after loading the map).
    pub setup_seconds: f64,
}

/// Largest `--center` coordinate, texels: beyond it f64 texel positions lose their fraction.
pub const MAX_CENTER: f64 = 1e8;
/// Largest `--samples` of the reference method.
pub const MAX_SAMPLES: usize = 1_000_000_000;

/// Evaluates the P-NDF image `args` describes.
pub fn compute(args: &NdfArgs) -> Result<NdfImage, String> {
    let encoding = match args.encoding.as_str() {
        "auto" => Encoding::Auto,
        "unorm" => Encoding::Unorm,
        "signed" => Encoding::Signed,
        e => return Err(format!("--encoding: '{e}' is not auto, unorm or signed")),
    };
    let precision: Precision = args
        .precision
        .parse()
        .map_err(|e| format!("--precision: {e}"))?;
    let min = glints::limits::MIN_SIGMA_R;
    if !(min..1.0).contains(&args.roughness) {
        return Err(format!(
            "--roughness must be in [{min}, 1), got {:?}",
            args.roughness
        ));
    }
    if args.res == 0 || args.res > 8192 {
        return Err(format!("--res must be 1..=8192, got {}", args.res));
    }
    let [s0, t0, half] = [args.window.0[0], args.window.0[1], args.window.0[2]];
    if half <= 0.0 {
        return Err(format!("--window: HALF must be positive, got {half:?}"));
    }
    let deg = args.sigma.0.get(2).copied().unwrap_or(0.0);
    let center = DVec2::new(args.center.0[0], args.center.0[1]);
    if center.abs().max_element() > MAX_CENTER || s0.abs().max(t0.abs()) + half > 1e6 {
        return Err(format!(
            "--center must be within ±{MAX_CENTER:e} texels and --window within ±1e6, got \
             {center} and {s0},{t0},{half}"
        ));
    }
    if args.method == Method::Reference && (args.samples == 0 || args.samples > MAX_SAMPLES) {
        return Err(format!(
            "--samples must be in 1..={MAX_SAMPLES}, got {}",
            args.samples
        ));
    }
    let footprint = Footprint::rotated(center, args.sigma.0[0], args.sigma.0[1], deg)
        .map_err(|e| format!("--sigma: {e} (standard deviations must be positive)"))?;
    let options = NormalMapOptions {
        encoding,
        flip_y: args.flip_y,
        addressing: if args.clamp {
            Addressing::Clamp
        } else {
            Addressing::Wrap
        },
        precision,
    };
    let map = Arc::new(load_normal_map(&args.map, &options).map_err(|e| e.to_string())?);
    let n = args.res;
    let step = 2.0 * half / n as f64;
    // Grid point (i, j) with j counted up in t; the image flips rows.
    let window = ReferenceWindow {
        origin: DVec2::new(s0 - half + 0.5 * step, t0 - half + 0.5 * step),
        step,
        nx: n,
        ny: n,
    };
    let config = PndfConfig {
        subdiv: args.subdiv,
        ..PndfConfig::default()
    };
    let setup = Instant::now();
    let setup_seconds;
    let (up, seconds) = if args.method == Method::Reference {
        let reference = ReferenceEvaluator::new(map, args.subdiv, args.samples, args.seed)
            .map_err(|e| e.to_string())?;
        let start = Instant::now();
        setup_seconds = setup.elapsed().as_secs_f64();
        let est =
            reference.eval_window(&footprint, args.roughness, &window, args.samples, args.seed);
        (est.values, start.elapsed().as_secs_f64())
    } else {
        let options = MethodOptions {
            config,
            tolerance: args.tolerance,
            yan16_rate: args.yan16_rate,
            wu25_lod_threshold: args.wu25_lod_threshold,
            ..MethodOptions::default()
        };
        let ev = method::build(args.method, map, &options)?;
        setup_seconds = setup.elapsed().as_secs_f64();
        let points = window.points();
        let start = Instant::now();
        let values: Vec<f64> = points
            .par_iter()
            .map(|&s| {
                ev.eval(&PndfQuery {
                    footprint,
                    sigma_r: args.roughness,
                    s,
                })
            })
            .collect();
        (values, start.elapsed().as_secs_f64())
    };
    let integral = up.iter().sum::<f64>() * step * step;
    let values = (0..n)
        .rev()
        .flat_map(|j| up[j * n..(j + 1) * n].iter().map(|&v| v as f32))
        .collect();
    Ok(NdfImage {
        values,
        res: n,
        integral,
        seconds,
        setup_seconds,
    })
}

/// Runs `glints ndf`: computes, writes the EXR (and PNG), prints the integral and the time.
pub fn run(args: &NdfArgs) -> Result<(), String> {
    // Outputs are checked before the work and replaced together after it.
    if let Some(png) = &args.png {
        if glints::io::same_file(png, &args.output) {
            return Err(format!(
                "-o '{}' and --png '{}' are the same file",
                args.output.display(),
                png.display()
            ));
        }
    }
    for p in std::iter::once(&args.output).chain(&args.png) {
        glints::io::check_writable(p).map_err(|e| e.to_string())?;
    }
    let img = compute(args)?;
    let exr = output::stage_exr_luminance(&args.output, img.res, img.res, &img.values)
        .map_err(|e| e.to_string())?;
    let png = match &args.png {
        Some(png) => {
            let range = output::FalseColorRange::auto_log(&img.values, 4.0);
            Some(
                output::stage_png_false_color(png, img.res, img.res, &img.values, range)
                    .map_err(|e| e.to_string())?,
            )
        }
        None => None,
    };
    exr.commit().map_err(|e| e.to_string())?;
    if let Some(png) = png {
        png.commit().map_err(|e| e.to_string())?;
    }
    let queries = img.res * img.res;
    println!(
        "{}: {}×{} P-NDF ({}), ∫D over the window = {:.6}, built in {:.2} s, evaluated in {:.3} s ({:.0} points/s)",
        args.output.display(),
        img.res,
        img.res,
        args.method,
        img.integral,
        img.setup_seconds,
        img.seconds,
        queries as f64 / img.seconds.max(1e-9)
    );
    Ok(())
}
