//! The P-NDF methods (docs/design.md §6), one file each, all behind
//! [`crate::ndf::PndfEvaluator`].

pub mod auto;
pub mod exact;
pub mod lod;
pub mod prefiltered;
pub mod reference;
pub mod smooth;
pub mod wu25;
pub mod yan14;
pub mod yan16;
