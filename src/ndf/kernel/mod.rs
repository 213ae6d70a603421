//! The P-NDF kernel every triangle method shares (docs/design.md §2.6, §3, §4): the
//! closed-form integral of one triangle ([`triangle`]), the footprint's truncation region
//! ([`region`]), footprints over a wrap map's periods and the work caps ([`periodisation`]),
//! the walk over the interpolant's triangles that a query reaches ([`traversal`]), and how
//! the half vector turning across the footprint enters all of them ([`target`]).
//!
//! The methods in [`crate::ndf::methods`] assemble these; each holds only its own logic.

pub mod periodisation;
pub mod region;
pub mod target;
pub mod traversal;
pub mod triangle;

pub use periodisation::{Periodisation, MAX_PERIODS, MAX_REGION_TEXELS};
pub use region::{FootprintRegion, MAX_KAPPA};
pub use traversal::TriangleWalk;
pub use triangle::{OwensT, TriangleMass};

/// Mesh and pruning parameters shared by the triangle-based evaluators.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PndfConfig {
    /// Subdivision `k` (sub-cells per cell side), 1 to 8; default 4.
    pub subdiv: u32,
    /// Footprint cut-off in standard deviations; default 5.
    pub kappa_p: f64,
    /// Roughness cut-off in `σr`; default 5.
    pub kappa_r: f64,
}

impl Default for PndfConfig {
    fn default() -> Self {
        PndfConfig {
            subdiv: 4,
            kappa_p: 5.0,
            kappa_r: 5.0,
        }
    }
}

impl PndfConfig {
    /// The configuration with each cut-off above [`MAX_KAPPA`] lowered to it (the same
    /// answer in `f64`, bounded work); what the evaluators store.
    pub fn with_bounded_cutoffs(self) -> Self {
        PndfConfig {
            kappa_p: self.kappa_p.min(MAX_KAPPA),
            kappa_r: self.kappa_r.min(MAX_KAPPA),
            ..self
        }
    }
}
