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
//!
//! The `glints` command line and its benchmarks are not part of the library: they live with
//! the binary, in `src/bin/glints/` (`cli/` one module per subcommand, `bench/` the
//! measurements behind `glints bench`, `glints chart` and `glints flicker`).

pub mod bsdf;
pub mod capi;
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
