//! Benchmarks behind `glints bench`, `glints chart` and `glints flicker`.
//!
//! - [`workload`]: P-NDF queries/s, error against a converged Monte Carlo reference and
//!   memory per method over a fixed, seeded workload; the stability table.
//! - [`scene`]: scene-level measurements: a scene file at several film sizes and methods
//!   against `exact` (`glints bench --scene`); the demo window against a converged
//!   brute-force render (`glints chart --scene`).
//! - [`image`]: image-space accuracy of the pixel's half vector, turning or constant, and
//!   of the sample count, against the converged per-ray reference (`glints bench --image`).
//! - [`flicker`]: temporal stability of an animated scene: P-NDF methods and brute force,
//!   frame by frame against a converged brute-force sequence (`glints flicker`).
//! - [`chart`]: the speed–accuracy charts and the half-vector chart (PNG), drawn from what
//!   the others measure.
//!
//! Imports go one way: `chart` uses `workload`, `scene` and `image`; `flicker` and `image`
//! use `scene`; `scene` and `workload` use none of the others.

pub mod chart;
pub mod flicker;
pub mod image;
pub mod scene;
pub mod workload;
