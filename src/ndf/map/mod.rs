//! The normal map and the structures derived from it: the piecewise-linear interpolant
//! ([`mesh`]), the pruning hierarchy, height-map conversion and procedural maps.

pub mod height;
pub mod hierarchy;
pub mod mesh;
pub mod normal_map;
pub mod procedural;
