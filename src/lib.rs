//! glints: glints on normal-mapped specular surfaces.
//!
//! - [`capi`]: the C ABI (`include/glints.h`).
//! - [`ndf`]: the P-NDF of Yan et al. 2014 and its evaluators (pure math).
//! - [`trace`]: Embree ray tracing behind a safe wrapper.
//! - [`io`]: image loading through OpenImageIO, EXR/PNG output.
//! - [`bsdf`]: Fresnel, microfacet terms, glint/smooth/diffuse materials.
//! - [`lights`]: point, directional, sphere, environment, rectangle and mesh lights and
//!   their sampling.
//! - [`scene`]: camera, meshes, scene files, the built-in demo.
//! - [`limits`]: every value limit the scene file, the Mitsuba import and the C API check.
//! - [`import`]: Mitsuba 2/3 XML scenes, and loading either scene format by extension.
//! - [`render`]: the renderer (pixels, tiles, film around an integrator).
//! - [`bench`](mod@bench): P-NDF and scene-level speed against accuracy, measured for
//!   `glints bench` and `glints chart`.
//! - [`cli`]: the `glints` subcommands (`render`, `stitch`, `gen-normalmap`, `ndf`, `bench`,
//!   `chart`).

pub mod bench;
pub mod bsdf;
pub mod capi;
pub mod cli;
pub mod import;
pub mod integrators;
pub mod io;
pub mod lights;
pub mod limits;
pub mod ndf;
pub mod render;
pub mod scene;
mod text;
pub mod trace;

/// The crate version, as in Cargo.toml.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
