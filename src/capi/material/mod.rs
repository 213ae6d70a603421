//! Glint materials: a normal map, an intrinsic roughness and a P-NDF method, queried per
//! shading point by host integrators — described ([`descriptor`]), created
//! ([`glints_material`]), given footprints ([`footprint`]), evaluated ([`evaluation`]) and
//! sampled ([`sampling`]).

mod descriptor;
mod evaluation;
mod footprint;
mod glints_material;
mod sampling;

pub use descriptor::*;
pub use evaluation::*;
pub use footprint::*;
pub use glints_material::*;
pub use sampling::*;
