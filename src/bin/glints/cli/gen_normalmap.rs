//! `glints gen-normalmap`: a procedural normal map written as an EXR.

use clap::Args;
use glints::io::write_exr_rgb;
use glints::ndf::procedural::{generate_normals, SurfaceKind};
use std::path::PathBuf;

/// `glints gen-normalmap --kind K --size N -o map.exr`
#[derive(Args, Debug, Clone)]
pub struct GenNormalMapArgs {
    /// scratches, brushed, bumps, flakes, rough or hammered.
    #[arg(long)]
    pub kind: String,
    /// Width and height in texels.
    #[arg(long, default_value_t = 512)]
    pub size: usize,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output EXR (float, signed normals).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Writes a procedural normal map as a float EXR holding signed `(nx, ny, nz)`.
pub fn run_gen_normalmap(args: &GenNormalMapArgs) -> Result<(), String> {
    let kind: SurfaceKind = args.kind.parse()?;
    // 8192² RGB stays within what the image reader accepts (MAX_IMAGE_VALUES).
    if args.size == 0 || args.size > 8192 {
        return Err(format!("--size must be in 1..=8192, got {}", args.size));
    }
    let normals = generate_normals(kind, args.size, args.size, args.seed);
    let rgb: Vec<f32> = normals.iter().flatten().copied().collect();
    write_exr_rgb(&args.output, args.size, args.size, &rgb).map_err(|e| e.to_string())
}
