//! Benchmarks behind `glints bench` and `glints chart`.
//!
//! - [`workload`]: P-NDF queries/s, error against a converged Monte Carlo reference and
//!   memory per method over a fixed, seeded workload; the stability table.
//! - [`scene`]: scene-level measurements: rendered images against a converged reference.
//! - [`chart`]: the speed–accuracy charts (PNG), drawn from what the other two measure.
//!
//! Imports go one way: `chart` uses `workload` and `scene`; those two use neither.

pub mod chart;
pub mod scene;
pub mod workload;

pub use chart::{run_chart, ChartArgs};

use std::path::PathBuf;
use workload::{build_cases, run, stability, stability_table, table, write_csv, Sweep, Workload};

/// `glints bench` options.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// Small maps (128²), footprints up to 8 texels, fewer footprints.
    #[arg(long)]
    pub quick: bool,
    /// Also write the table as CSV here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Run the stability table (DESIGN.md §4 failure cases) instead.
    #[arg(long)]
    pub stability: bool,
    /// Cache directory of the converged reference.
    #[arg(long, default_value = "target/glints-cache")]
    pub cache: PathBuf,
}

/// Runs `glints bench`.
pub fn run_bench(args: &BenchArgs) -> Result<(), String> {
    if args.stability {
        let rows = stability()?;
        print!("{}", stability_table(&rows));
        return Ok(());
    }
    let w = if args.quick {
        Workload::quick()
    } else {
        Workload::full()
    };
    let maps = build_cases(&w, &args.cache)?;
    let rows = run(&maps, Sweep::Defaults)?;
    print!("{}", table(&rows));
    if let Some(p) = &args.csv {
        write_csv(&rows, p)?;
    }
    Ok(())
}
