//! The `glints` subcommands, one module each; `main.rs` parses and dispatches.
//! Modules here use the library; nothing in the library uses them.

pub mod bench;
pub mod chart;
pub mod farm;
pub mod flicker;
pub mod gen_normalmap;
pub mod ndf;
pub mod render;
pub mod slurm;
pub mod stitch;
