//! Embree ray tracing (Embree 3 or 4, chosen at build time) behind a safe wrapper.
//!
//! - [`Device`]: one Embree device per process is typical; cheap to clone.
//! - [`SceneBuilder`] → [`Scene`]: triangle meshes ([`TriangleMesh`]), committed with
//!   `RTC_SCENE_FLAG_ROBUST` (watertight: rays do not slip through shared edges).
//! - [`Scene::intersect`] / [`Scene::occluded`]: single-ray queries, thread-safe,
//!   allocation- and lock-free. Hits carry Embree's barycentrics and geometric normal plus
//!   UVs, shading normal and position interpolated in Rust from the mesh attributes.
//!
//! Conventions: Embree's barycentrics `(u, v)` weight vertices 1 and 2 of a triangle,
//! `p = (1 − u − v)·p0 + u·p1 + v·p2`. Geometry ids are the order in which meshes were added
//! (0, 1, 2, …); primitive ids index [`TriangleMesh::indices`].
//!
//! All unsafe code is in the private `ffi` module.

mod device;
mod error;
mod ffi;
mod scene;
mod triangle_mesh;

pub use device::{flush_denormals_enabled, set_flush_denormals, Device};
pub use error::TraceError;
pub use scene::{Hit, Ray, Scene, SceneBuilder};
pub use triangle_mesh::TriangleMesh;

/// The Embree major version this build links (3 or 4).
pub const EMBREE_MAJOR: u32 = if cfg!(embree_major = "4") { 4 } else { 3 };
