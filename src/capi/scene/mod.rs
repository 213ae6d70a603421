//! Scenes for simple hosts: triangle meshes from caller buffers, materials, lights and a
//! pinhole camera, rendered with glints' direct-lighting or path-tracing integrator into a
//! caller buffer — the handle ([`glints_scene`]), what is added to it ([`materials`],
//! [`geometry`], [`lights`], [`camera`]) and the render ([`render`]).

mod camera;
mod geometry;
mod glints_scene;
mod lights;
mod materials;
mod render;

pub use camera::*;
pub use geometry::*;
pub use glints_scene::*;
pub use lights::*;
pub use materials::*;
pub use render::*;
