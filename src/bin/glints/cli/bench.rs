//! `glints bench`: P-NDF queries/s, error and memory per method, the stability and peers'
//! tables, scene-level render time and error, or image-space error against the per-ray
//! reference; the measurements are [`crate::bench`]'s.

use crate::bench::image::{image_csv, image_table, run_image_bench, DEFAULT_REFERENCE_SPP};
use crate::bench::scene::{
    default_methods, parse_sizes, run_scene_bench, scene_bench_csv, scene_bench_table,
    scene_setup_table, FilmSize, DEFAULT_SIZES,
};
use crate::bench::workload::{
    build_cases, run, stability, stability_table, table, write_csv, Sweep, Workload,
};
use glints::ndf::Method;
use std::path::PathBuf;

/// `glints bench` options.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// Small maps (128²), footprints up to 8 texels, fewer footprints.
    #[arg(long)]
    pub quick: bool,
    /// Also write the table as CSV here (atomically); not with `--stability`, whose table
    /// has no CSV form.
    #[arg(long, conflicts_with = "stability")]
    pub csv: Option<PathBuf>,
    /// The peers' table instead: `smooth`, `exact`, `yan16` (rates 1, 2, 4) and
    /// `wu25` (σr = 0 at cluster thresholds θ = 0 and the default 0.004, and with roughness) at 512² and 2048², errors against `exact`.
    #[arg(long, conflicts_with_all = ["quick", "stability"])]
    pub peers: bool,
    /// Run the stability table (the hard inputs of docs/design.md §7) instead.
    #[arg(long)]
    pub stability: bool,
    /// Scene level instead: render this scene file (`demo`: the built-in demo) at each of
    /// `--sizes` with each of `--methods`; time, P-NDF queries/s and the error against the
    /// `exact` render at the same size over the pixels whose primary hit is a glint material.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["quick", "stability"])]
    pub scene: Option<PathBuf>,
    /// `--scene` film sizes, WIDTHxHEIGHT, comma-separated (default 800x600,400x300,200x150);
    /// they override the file's `[film]` size and keep the camera's field of view.
    #[arg(
        long,
        value_name = "WxH,...",
        value_delimiter = ',',
        requires = "scene"
    )]
    pub sizes: Vec<FilmSize>,
    /// `--scene` P-NDF methods, comma-separated (default: every method but `reference`);
    /// `exact` is always rendered as the reference.
    #[arg(long, value_name = "M,...", value_delimiter = ',', requires = "scene")]
    pub methods: Vec<Method>,
    /// Image space instead: render this scene file (at its own film size) by the per-ray
    /// brute force at `--reference-spp` rays per pixel (cached in `--cache`), then by
    /// `exact` and `auto` at 1 spp with the half vector turning across each pixel's
    /// footprint and held constant, and by `auto` at 4, 16 and 64 spp; print each one's
    /// render time, relative RMSE at full resolution and of 8×8-pixel block means (the
    /// reference's own noise taken out) and image mean over the reference's.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["quick", "stability", "peers", "scene"])]
    pub image: Option<PathBuf>,
    /// `--image` rays per pixel of the converged reference (default 16384, at most 65536).
    #[arg(long, value_name = "N", requires = "image")]
    pub reference_spp: Option<u32>,
    /// Cache directory of the converged reference.
    #[arg(long, default_value = "target/glints-cache")]
    pub cache: PathBuf,
}

/// Runs `glints bench`.
pub fn run_bench(args: &BenchArgs) -> Result<(), String> {
    if let Some(path) = &args.image {
        let spp = args.reference_spp.unwrap_or(DEFAULT_REFERENCE_SPP);
        let bench = run_image_bench(path, spp, &args.cache)?;
        print!("{}", image_table(&bench));
        if let Some(p) = &args.csv {
            glints::io::write_text(p, &image_csv(&[bench])).map_err(|e| e.to_string())?;
        }
        return Ok(());
    }
    if let Some(path) = &args.scene {
        let sizes = if args.sizes.is_empty() {
            parse_sizes(DEFAULT_SIZES)?
        } else {
            args.sizes.clone()
        };
        let methods = if args.methods.is_empty() {
            default_methods()
        } else {
            args.methods.clone()
        };
        let rows = run_scene_bench(path, &sizes, &methods)?;
        println!(
            "{}: error against exact at the same size, over the pixels whose primary hit is a \
             glint material",
            path.display()
        );
        print!("{}", scene_bench_table(&rows));
        println!();
        print!("{}", scene_setup_table(&rows));
        if let Some(p) = &args.csv {
            glints::io::write_text(p, &scene_bench_csv(&rows)).map_err(|e| e.to_string())?;
        }
        return Ok(());
    }
    if args.stability {
        let rows = stability()?;
        print!("{}", stability_table(&rows));
        return Ok(());
    }
    if args.peers {
        // One size at a time, each table printed as soon as it is measured.
        let w = Workload::peers();
        let mut all = Vec::new();
        for &size in &w.sizes {
            let one = Workload {
                sizes: vec![size],
                ..w.clone()
            };
            let rows = run(&build_cases(&one, &args.cache)?, Sweep::Peers)?;
            print!("{}", table(&rows));
            all.extend(rows);
        }
        if let Some(p) = &args.csv {
            write_csv(&all, p)?;
        }
        return Ok(());
    }
    let (w, sweep) = if args.quick {
        (Workload::quick(), Sweep::Defaults)
    } else {
        (Workload::full(), Sweep::Defaults)
    };
    let maps = build_cases(&w, &args.cache)?;
    let rows = run(&maps, sweep)?;
    print!("{}", table(&rows));
    if let Some(p) = &args.csv {
        write_csv(&rows, p)?;
    }
    Ok(())
}
