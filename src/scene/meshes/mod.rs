//! Meshes for scenes: the built-in plane, sphere and cube, OBJ and PLY files, and affine
//! transforms.

mod builtin;
mod format;
mod obj;
mod ply;
mod transform;

pub use builtin::{cube, plane, sphere, sphere_triangles};
pub use format::{is_ply, mesh_file_size};
pub use obj::{load_obj, load_obj_parts, ObjPart};
pub use ply::{load_ply, parse_ply, MAX_FACE_VERTICES};
pub use transform::{transform_matrix, transform_mesh};

use crate::trace::TriangleMesh;
use std::path::Path;

/// Loads a mesh file: PLY ([`load_ply`]) for a `.ply` extension, else OBJ
/// ([`load_obj`]).
pub fn load_mesh_file(path: &Path) -> Result<TriangleMesh, String> {
    if is_ply(path) {
        load_ply(path)
    } else {
        load_obj(path)
    }
}
