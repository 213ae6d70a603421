//! `glints flicker`: temporal stability of an animated scene; the measurement is
//! [`crate::bench::flicker`]'s.

use super::farm::parse_crop;
use crate::bench::chart::{lin_log_chart, Curve};
use crate::bench::flicker::{flicker_table, run_flicker, write_report_csv, FlickerConfig};
use crate::bench::scene::FilmSize;
use glints::ndf::Method;
use glints::render::PixelWindow;
use std::path::PathBuf;

/// `glints flicker SCENE ...`
#[derive(clap::Args, Debug, Clone)]
pub struct FlickerArgs {
    /// A TOML scene file with an `[animation]` (the light or the camera moving).
    pub scene: PathBuf,
    /// Measure the first N frames of the animation (default: all; at least 2).
    #[arg(long, value_name = "N")]
    pub frames: Option<u32>,
    /// Film size WIDTHxHEIGHT overriding the file's `[film]` (the field of view kept).
    #[arg(long, value_name = "WxH")]
    pub size: Option<FilmSize>,
    /// Measure only the pixels X0..X1 of rows Y0..Y1 (half-open) of the film.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_crop)]
    pub crop: Option<PixelWindow>,
    /// P-NDF methods, comma-separated, each at 1 sample per pixel; the first sets the
    /// brute-force time budget.
    #[arg(
        long,
        value_name = "M,...",
        value_delimiter = ',',
        default_value = "exact"
    )]
    pub methods: Vec<Method>,
    /// Brute-force rays per pixel (default: equal render time with the first method: its
    /// mean time per frame against a 64-ray probe of the first, middle and last frames; the
    /// brute-force sequence is rendered again at a corrected count while its mean time is
    /// more than 10 % off, at most 3 passes).
    #[arg(long, value_name = "N")]
    pub brute_spp: Option<u32>,
    /// Rays per pixel of the converged brute-force sequence, at least 4× the brute force's.
    #[arg(long, value_name = "M", default_value_t = 4096)]
    pub converged_spp: u32,
    /// Write the per-frame error and flicker as CSV here (atomically).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the chart of flicker per frame here (PNG, atomically).
    #[arg(long)]
    pub chart: Option<PathBuf>,
    /// Worker threads (default 0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// Runs `glints flicker`: prints the table, writes the CSV and the chart when asked.
pub fn run_flicker_command(args: &FlickerArgs) -> Result<(), String> {
    // Before any work: the outputs must be writable.
    for p in [&args.csv, &args.chart].into_iter().flatten() {
        glints::io::check_writable(p).map_err(|e| e.to_string())?;
    }
    let config = FlickerConfig {
        scene: args.scene.clone(),
        frames: args.frames,
        size: args.size.map(|s| (s.width, s.height)),
        crop: args.crop,
        methods: args.methods.clone(),
        brute_spp: args.brute_spp,
        converged_spp: args.converged_spp,
        threads: args.threads,
    };
    let report = run_flicker(&config)?;
    let w = report.window;
    println!(
        "{}: {} frames, pixels {},{}..{},{} of {}×{}, against brute force at {} rays/px",
        args.scene.display(),
        report.frames,
        w.x0,
        w.y0,
        w.x1,
        w.y1,
        report.film.0,
        report.film.1,
        report.converged_spp
    );
    print!("{}", flicker_table(&report));
    if let Some(p) = &args.csv {
        write_report_csv(p, &report)?;
    }
    if let Some(p) = &args.chart {
        let curves: Vec<Curve> = report
            .rows
            .iter()
            .map(|r| Curve {
                label: format!("{} ({} spp)", r.label, r.spp),
                points: (1..)
                    .zip(&r.stats.flicker)
                    .map(|(t, &f)| (f64::from(t), f))
                    .collect(),
            })
            .collect();
        lin_log_chart(
            p,
            &format!(
                "Flicker per frame against brute force at {} rays/px ({}×{} px)",
                report.converged_spp,
                w.width(),
                w.height()
            ),
            "frame t",
            "√mean_p (E_t − E_{t−1})² / mean C",
            &curves,
        )?;
    }
    Ok(())
}
