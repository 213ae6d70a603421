//! `glints chart`: speed–accuracy charts (PNG); the measurements are [`crate::bench`]'s.

use crate::bench::chart::{run_image_chart, run_pndf_charts, run_scene_chart};
use std::path::PathBuf;

/// `glints chart` options.
#[derive(clap::Args, Debug, Clone)]
pub struct ChartArgs {
    /// The quick workload (see `glints bench --quick`).
    #[arg(long)]
    pub quick: bool,
    /// Output directory of the PNGs.
    #[arg(long, default_value = "docs/images")]
    pub out: PathBuf,
    /// Cache directory of the converged reference.
    #[arg(long, default_value = "target/glints-cache")]
    pub cache: PathBuf,
    /// Also write the curve rows as CSV here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Scene level instead: a window of the demo scene rendered by brute force and by the
    /// P-NDF methods, against a converged brute-force render (`speed-accuracy-scene.png`).
    #[arg(long)]
    pub scene: bool,
    /// `--scene` window width, pixels (at the 800×600 demo's pixel scale).
    #[arg(long, default_value_t = 160)]
    pub width: usize,
    /// `--scene` window height, pixels.
    #[arg(long, default_value_t = 120)]
    pub height: usize,
    /// `--scene` and `--image` rays per pixel of the converged reference (cached).
    #[arg(long, default_value_t = 16384)]
    pub reference_spp: u32,
    /// Image space instead: `glints bench --image` on each of these scene files
    /// (comma-separated or the flag repeated; tables printed, `--csv` their rows), and
    /// `half-vector.png`: per scene, the one-sample `auto` image's relative RMSE against
    /// the per-ray reference with the half vector constant and turning, per pixel and of
    /// 8×8-pixel block means.
    #[arg(
        long,
        value_name = "SCENE,...",
        value_delimiter = ',',
        conflicts_with_all = ["quick", "scene"]
    )]
    pub image: Vec<PathBuf>,
}

/// Runs `glints chart`: `speed-accuracy.png` and `time-vs-footprint.png` in `args.out`;
/// with `--scene`, `speed-accuracy-scene.png` ([`run_scene_chart`]) instead; with
/// `--image`, `half-vector.png` ([`run_image_chart`]).
pub fn run_chart(args: &ChartArgs) -> Result<(), String> {
    if !args.image.is_empty() {
        return run_image_chart(
            &args.image,
            args.reference_spp,
            &args.out,
            &args.cache,
            args.csv.as_deref(),
        );
    }
    if args.scene {
        return run_scene_chart(
            args.width,
            args.height,
            args.reference_spp,
            &args.out,
            &args.cache,
        );
    }
    run_pndf_charts(args.quick, &args.out, &args.cache, args.csv.as_deref())
}
