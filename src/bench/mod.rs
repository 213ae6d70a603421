//! Benchmarks behind `glints bench` and `glints chart`.
//!
//! - [`workload`]: P-NDF queries/s, error against a converged Monte Carlo reference and
//!   memory per method over a fixed, seeded workload; the stability table.
//! - [`scene`]: scene-level measurements: a scene file at several film sizes and methods
//!   against `exact` (`glints bench --scene`); the demo window against a converged
//!   brute-force render (`glints chart --scene`).
//! - [`chart`]: the speed–accuracy charts (PNG), drawn from what the other two measure.
//!
//! Imports go one way: `chart` uses `workload` and `scene`; those two use neither.

pub mod chart;
pub mod scene;
pub mod workload;
