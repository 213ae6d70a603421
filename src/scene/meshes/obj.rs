//! Wavefront OBJ files: one merged mesh, or one mesh per `usemtl` name.

use super::format::mesh_file_size;
use crate::trace::TriangleMesh;
use glam::{Vec2, Vec3};
use std::path::Path;

/// Loads every model of a Wavefront OBJ file into one triangle mesh (triangulated, one
/// index per vertex), whatever their `usemtl` materials. UVs and normals are kept when every
/// model has them. Only regular files of at most [`crate::limits::MAX_SCENE_MESH_BYTES`] are read.
pub fn load_obj(path: &Path) -> Result<TriangleMesh, String> {
    let models = obj_models(path)?;
    merge_models(path, models.iter().map(|(_, m)| m))
}

/// The faces of an OBJ file that share one `usemtl` name.
#[derive(Clone, Debug)]
pub struct ObjPart {
    /// The `usemtl` name in force for these faces (`None`: before any `usemtl`).
    pub usemtl: Option<String>,
    pub mesh: TriangleMesh,
}

/// [`load_obj`] split by material: one part per distinct `usemtl` name (and one for faces
/// before any `usemtl`), in order of first use. The names are the OBJ's own; `mtllib` files
/// are not read (a scene maps the names to its materials). UVs and normals are kept per part
/// when every model of the part has them.
pub fn load_obj_parts(path: &Path) -> Result<Vec<ObjPart>, String> {
    let models = obj_models(path)?;
    let mut names: Vec<Option<String>> = Vec::new();
    for (name, m) in &models {
        if !m.indices.is_empty() && !names.contains(name) {
            names.push(name.clone());
        }
    }
    names
        .into_iter()
        .map(|name| {
            let mesh = merge_models(
                path,
                models.iter().filter(|(n, _)| *n == name).map(|(_, m)| m),
            )?;
            Ok(ObjPart { usemtl: name, mesh })
        })
        .collect::<Result<Vec<_>, _>>()
        .and_then(|parts| {
            if parts.is_empty() {
                Err(format!("OBJ '{}' has no triangles", path.display()))
            } else {
                Ok(parts)
            }
        })
}

/// The `mtllib` name under which [`obj_models`] hands tobj the file's `usemtl` names.
const USEMTL_LIBRARY: &str = "\u{1}glints-usemtl-names";

/// The models of an OBJ file, each with its `usemtl` name. tobj keeps only the names an
/// `mtllib` file defines, so the names are first collected from the `usemtl` lines and
/// given to tobj as one library of empty materials, read before the file's own lines.
fn obj_models(path: &Path) -> Result<Vec<(Option<String>, tobj::Mesh)>, String> {
    use std::io::{BufRead, BufReader, Read};
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    mesh_file_size(path)?;
    let cannot = |e: &dyn std::fmt::Display| format!("cannot load OBJ '{}': {e}", path.display());
    let open = || std::fs::File::open(path).map_err(|e| cannot(&e));
    let mut names: Vec<String> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for line in BufReader::new(open()?).split(b'\n') {
        let line = line.map_err(|e| cannot(&e))?;
        let line = String::from_utf8_lossy(&line);
        // tobj's own reading of the line: the keyword, then the rest trimmed.
        let mut words = line.split_whitespace();
        if words.next() == Some("usemtl") {
            let name = line.trim().split_once(' ').unwrap_or_default().1.trim();
            if !name.is_empty() && seen.insert(name.to_string()) {
                names.push(name.to_string());
            }
        }
    }
    let library: Vec<tobj::Material> = names
        .iter()
        .map(|n| tobj::Material {
            name: n.clone(),
            ..Default::default()
        })
        .collect();
    let header = format!("mtllib {USEMTL_LIBRARY}\n");
    let mut reader = BufReader::new(header.as_bytes().chain(open()?));
    let (models, _) = tobj::load_obj_buf(&mut reader, &options, |p| {
        Ok(if p == Path::new(USEMTL_LIBRARY) {
            (
                library.clone(),
                names
                    .iter()
                    .enumerate()
                    .map(|(i, n)| (n.clone(), i))
                    .collect(),
            )
        } else {
            (Vec::new(), Default::default())
        })
    })
    .map_err(|e| cannot(&e))?;
    Ok(models
        .into_iter()
        .map(|m| (m.mesh.material_id.map(|i| names[i].clone()), m.mesh))
        .collect())
}

/// `models` merged into one mesh; UVs and normals kept when every model has them.
fn merge_models<'a>(
    path: &Path,
    models: impl Iterator<Item = &'a tobj::Mesh> + Clone,
) -> Result<TriangleMesh, String> {
    let all_uv = models.clone().all(|m| !m.texcoords.is_empty());
    let all_n = models.clone().all(|m| !m.normals.is_empty());
    let mut mesh = TriangleMesh {
        positions: Vec::new(),
        indices: Vec::new(),
        uvs: all_uv.then(Vec::new),
        normals: all_n.then(Vec::new),
    };
    for m in models {
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2])),
        );
        if let Some(uvs) = mesh.uvs.as_mut() {
            uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], t[1])));
        }
        if let Some(ns) = mesh.normals.as_mut() {
            ns.extend(
                m.normals
                    .chunks_exact(3)
                    .map(|n| Vec3::new(n[0], n[1], n[2])),
            );
        }
        mesh.indices.extend(
            m.indices
                .chunks_exact(3)
                .map(|t| [base + t[0], base + t[1], base + t[2]]),
        );
    }
    if mesh.indices.is_empty() {
        return Err(format!("OBJ '{}' has no triangles", path.display()));
    }
    Ok(mesh)
}
