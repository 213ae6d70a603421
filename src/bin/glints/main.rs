//! The `glints` command line: renders scenes, evaluates P-NDFs, benchmarks methods.
//!
//! - [`cli`]: the subcommands, one module each; this file parses and dispatches.
//! - [`bench`](mod@bench): P-NDF and scene-level speed against accuracy, measured for
//!   `glints bench`, `glints chart` and `glints flicker`.
//!
//! Both live with the binary, not in the library: `libglints` carries neither them nor
//! clap or plotters. The tests that call them directly compile the modules in with
//! `#[path]`.

mod bench;
mod cli;

use clap::{Parser, Subcommand};
use cli::bench::{run_bench, BenchArgs};
use cli::chart::{run_chart, ChartArgs};
use cli::flicker::{run_flicker_command, FlickerArgs};
use cli::gen_normalmap::{run_gen_normalmap, GenNormalMapArgs};
use cli::ndf::NdfArgs;
use cli::render::{run_render, RenderArgs};
use cli::slurm::{run_slurm, SlurmArgs};
use cli::stitch::{run_stitch, StitchArgs};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "glints",
    version,
    about = "Glints on normal-mapped specular surfaces"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Print the versions of glints, Embree and OpenImageIO and the CPU features Embree reports.
    Info,
    /// Render a scene file, or the built-in demo when none is given.
    Render(RenderArgs),
    /// Assemble crops and tiles (EXR data windows) into the whole image.
    Stitch(StitchArgs),
    /// Submit a render to a farm manager as jobs of tiles and frames, stitched when done.
    #[command(subcommand)]
    Farm(FarmCommand),
    /// Write a procedural normal map (EXR).
    GenNormalmap(GenNormalMapArgs),
    /// Evaluate one P-NDF over a window of the disk and write it as an EXR.
    Ndf(NdfArgs),
    /// P-NDF queries/s, error and memory per method; `--stability` for the failure cases;
    /// `--scene FILE` for render time and image error per film size and method; `--image
    /// FILE` for the image error of the turning and the constant half vector against the
    /// per-ray reference.
    Bench(BenchArgs),
    /// Speed–accuracy charts (PNG).
    Chart(ChartArgs),
    /// Temporal stability of an animated scene: error and flicker per frame of P-NDF methods
    /// and brute force against a converged brute-force sequence.
    Flicker(FlickerArgs),
}

/// The farm managers `glints farm` submits to.
#[derive(Subcommand)]
enum FarmCommand {
    /// A Slurm job array of tiles and/or frames (each task one `glints render`) and a job
    /// stitching the tiles once they all succeeded; a re-run submits only missing parts.
    Slurm(SlurmArgs),
}

fn info() -> Result<(), String> {
    let device = glints::trace::Device::shared().map_err(|e| e.to_string())?;
    println!("glints {}", glints::VERSION);
    match glints::io::oiio::oiio_version() {
        Ok(v) => println!("OpenImageIO {v}"),
        Err(e) => println!("OpenImageIO unavailable: {e}"),
    }
    println!(
        "{} (API {})",
        device.cpu_features(),
        glints::trace::EMBREE_MAJOR
    );
    Ok(())
}

fn main() -> ExitCode {
    // Ctrl-C or a kill while an output is being written removes its temporary file.
    glints::io::remove_temporaries_on_signal();
    let result = match Cli::parse().command {
        None | Some(Command::Info) => info(),
        Some(Command::Render(args)) => run_render(&args).map(|_| ()),
        Some(Command::Stitch(args)) => run_stitch(&args),
        Some(Command::Farm(FarmCommand::Slurm(args))) => run_slurm(&args),
        Some(Command::GenNormalmap(args)) => run_gen_normalmap(&args),
        Some(Command::Ndf(args)) => cli::ndf::run(&args),
        Some(Command::Bench(args)) => run_bench(&args),
        Some(Command::Chart(args)) => run_chart(&args),
        Some(Command::Flicker(args)) => run_flicker_command(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("glints: error: {e}");
            ExitCode::FAILURE
        }
    }
}
