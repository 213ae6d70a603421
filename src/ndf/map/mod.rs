//! The normal map and the structures derived from it: the piecewise-linear interpolant
//! ([`mesh`]), the position–normal index, the min–max hierarchy, height-map conversion and procedural maps.

pub mod bounds;
pub mod budget;
pub mod fits;
pub mod height;
pub mod hierarchy;
pub mod index;
pub mod mesh;
pub mod normal_map;
pub mod prefilter;
pub mod procedural;
