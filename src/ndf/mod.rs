//! The P-NDF: pure math, no I/O, no FFI (docs/design.md §2–§7).
//!
//! `D(s) = ∫ G_p(x) G_r(n(x) − s) dx`, the distribution of normals one pixel footprint sees
//! on a normal-mapped surface, convolved with intrinsic roughness.
//!
//! - [`map`]: the normal map and everything derived from it (the interpolant, the pruning
//!   structures, procedural maps);
//! - [`methods`]: the evaluators, one file each, behind [`PndfEvaluator`];
//! - here: the query types, the method registry, the footprint and the Gaussian special
//!   functions every method shares.

pub mod evaluator;
pub mod flatland;
pub mod footprint;
pub mod gauss;
pub mod kernel;
pub mod map;
pub mod method;
pub mod methods;
pub mod rng;

pub use map::prefilter;
pub use map::{height, hierarchy, mesh, normal_map, procedural};
pub use methods::{auto, exact, lod, prefiltered, reference, smooth, wu25, yan14, yan16};

pub use auto::AutoEvaluator;
pub use evaluator::{PndfEvaluator, PndfQuery};
pub use exact::{ExactEvaluator, TriangleEvaluator};
pub use flatland::Flatland;
pub use footprint::{Footprint, FootprintError, PrincipalAxes};
pub use hierarchy::Hierarchy;
pub use kernel::{OwensT, PndfConfig, TriangleMass, MAX_KAPPA, MAX_PERIODS, MAX_REGION_TEXELS};
pub use lod::{LodEvaluator, DEFAULT_LOD_THRESHOLD};
pub use mesh::MeshView;
pub use method::{Method, MethodOptions};
pub use normal_map::{decode_normal, Addressing, NormalMap, NormalMapError, Precision, Texel};
pub use prefiltered::PrefilteredEvaluator;
pub use reference::{ReferenceEvaluator, ReferenceWindow};
pub use wu25::Wu25Evaluator;
pub use yan14::Yan14Evaluator;
pub use yan16::{Yan16Error, Yan16Evaluator};
