//! The P-NDF: pure math, no I/O, no FFI (DESIGN.md §2–§5).
//!
//! `D(s) = ∫ G_p(x) G_r(n(x) − s) dx`, the distribution of normals one pixel footprint sees
//! on a normal-mapped surface, convolved with intrinsic roughness.

pub mod auto;
pub mod evaluator;
pub mod exact;
pub mod flatland;
pub mod footprint;
pub mod gauss;
pub mod height;
pub mod hierarchy;
pub mod lod;
pub mod mesh;
pub mod method;
pub mod normal_map;
pub mod procedural;
pub mod reference;
pub mod rng;
pub mod smooth;
pub mod wu25;
pub mod yan14;
pub mod yan16;

pub use auto::AutoEvaluator;
pub use evaluator::{PndfEvaluator, PndfQuery};
pub use exact::{ExactEvaluator, OwensT, PndfConfig, TriangleEvaluator, TriangleMass};
pub use flatland::Flatland;
pub use footprint::{Footprint, FootprintError, PrincipalAxes};
pub use hierarchy::Hierarchy;
pub use lod::{LodEvaluator, DEFAULT_LOD_THRESHOLD};
pub use mesh::MeshView;
pub use method::{Method, MethodOptions};
pub use normal_map::{decode_normal, Addressing, NormalMap, NormalMapError, Texel};
pub use reference::{ReferenceEvaluator, ReferenceWindow};
pub use wu25::Wu25Evaluator;
pub use yan14::Yan14Evaluator;
pub use yan16::{Yan16Error, Yan16Evaluator};
