//! Which format a mesh file is read as (by its extension) and the size check every mesh
//! file passes before it is read.

use crate::limits::MAX_SCENE_MESH_BYTES;
use std::path::Path;

/// `"PLY"` for a `.ply` path, else `"OBJ"`: the format [`super::load_mesh_file`] reads it as.
fn mesh_format(path: &Path) -> &'static str {
    if is_ply(path) {
        "PLY"
    } else {
        "OBJ"
    }
}

/// Whether `path` ends in `.ply` (any case).
pub fn is_ply(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ply"))
}

/// The size in bytes of the mesh file at `path`, which must be a regular file of at most
/// [`MAX_SCENE_MESH_BYTES`] (what [`super::load_mesh_file`] checks before reading).
pub fn mesh_file_size(path: &Path) -> Result<u64, String> {
    let what = mesh_format(path);
    let meta = std::fs::metadata(path)
        .map_err(|e| format!("cannot load {what} '{}': {e}", path.display()))?;
    if !meta.is_file() {
        return Err(format!(
            "cannot load {what} '{}': it is not a regular file",
            path.display()
        ));
    }
    if meta.len() > MAX_SCENE_MESH_BYTES {
        return Err(format!(
            "cannot load {what} '{}': it is {} bytes, more than the {MAX_SCENE_MESH_BYTES} allowed",
            path.display(),
            meta.len()
        ));
    }
    Ok(meta.len())
}
