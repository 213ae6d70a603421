//! Benchmarks behind `glints bench`, `glints chart` and `glints flicker`.
//!
//! - [`workload`]: P-NDF queries/s, error against a converged Monte Carlo reference and
//!   memory per method over a fixed, seeded workload; the stability table.
//! - [`scene`]: scene-level measurements: a scene file at several film sizes and methods
//!   against `exact` (`glints bench --scene`); the demo window against a converged
//!   brute-force render (`glints chart --scene`).
//! - [`flicker`]: temporal stability of an animated scene: P-NDF methods and brute force,
//!   frame by frame against a converged brute-force sequence (`glints flicker`).
//! - [`chart`]: the speed–accuracy charts (PNG), drawn from what the other two measure.
//!
//! Imports go one way: `chart` uses `workload` and `scene`, `flicker` uses `scene`; `scene`
//! and `workload` use none of the others.

pub mod chart;
pub mod flicker;
pub mod scene;
pub mod workload;
