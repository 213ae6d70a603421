//! Triangle meshes added to a scene, copied from caller buffers and checked.

use super::super::error::{guard, nums, Failure, GlintsError};
use super::super::handle::{borrow, slice};
use super::glints_scene::GlintsScene;
use crate::bsdf::Material;
use crate::limits::{within_coord_bound, MAX_COORD, MAX_MESH_ELEMENTS};
use crate::scene::Object;
use crate::trace::TriangleMesh;
use glam::{Vec2, Vec3};

/// Adds a triangle mesh to `scene`, shaded with material `material` (an index written by
/// `glints_scene_add_glint_material`, `_diffuse_material` or `_smooth_conductor`). Vertex `i` is at `positions[3i..3i+3]` (world
/// space, finite, within ±`GLINTS_MAX_COORD`), with texture coordinates `uvs[2i..2i+2]` (needed for glint materials; `v` = 0 is
/// the bottom row of the map) and shading normal `normals[3i..3i+3]` (any length; null for
/// flat shading); triangle `k` is `indices[3k..3k+3]`. Surfaces are two-sided. Every array
/// is copied; indices are checked to be `< vertex_count`. `vertex_count` and
/// `triangle_count` are ≥ 1 and ≤ 4294967295 (32-bit ids); a copy that cannot be allocated
/// fails with `GLINTS_ERROR_OUT_OF_MEMORY`.
///
/// `scene`: borrowed. `positions`: borrowed, copied, `3·vertex_count` floats. `uvs`: null
/// or borrowed, copied, `2·vertex_count` floats. `normals`: null or borrowed, copied,
/// `3·vertex_count` floats. `indices`: borrowed, copied, `3·triangle_count` values.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_mesh(
    scene: *mut GlintsScene,
    positions: *const f32,
    vertex_count: usize,
    uvs: *const f32,
    normals: *const f32,
    indices: *const u32,
    triangle_count: usize,
    material: u32,
) -> GlintsError {
    guard("glints_scene_add_mesh", || {
        if vertex_count == 0 || triangle_count == 0 {
            return Err(Failure::invalid(format!(
                "`vertex_count` = {vertex_count}, `triangle_count` = {triangle_count}: the \
                 mesh is empty (both must be ≥ 1)"
            )));
        }
        // Counts first, before any array is read or copied: ids are 32-bit (Embree's), so a
        // larger count cannot be a mesh, and a valid one never overflows a byte size.
        for (count, name) in [
            (vertex_count, "vertex_count"),
            (triangle_count, "triangle_count"),
        ] {
            if count > MAX_MESH_ELEMENTS {
                return Err(Failure::invalid(format!(
                    "{name} = {count} exceeds {MAX_MESH_ELEMENTS} (32-bit ids)"
                )));
            }
        }
        let times = |n: usize, k: usize, what: &str| {
            n.checked_mul(k)
                .ok_or_else(|| Failure::invalid(format!("{what} = {n} is too large")))
        };
        let (n3, n2, t3) = (
            times(vertex_count, 3, "vertex_count")?,
            times(vertex_count, 2, "vertex_count")?,
            times(triangle_count, 3, "triangle_count")?,
        );
        // SAFETY: `scene` is null or live; each array null or readable for its length
        // (contract); optional arrays are read only when non-null.
        let (scene, positions, indices, uvs, normals) = unsafe {
            (
                borrow(scene, "scene")?,
                slice(positions, n3, "positions")?,
                slice(indices, t3, "indices")?,
                if uvs.is_null() {
                    None
                } else {
                    Some(slice(uvs, n2, "uvs")?)
                },
                if normals.is_null() {
                    None
                } else {
                    Some(slice(normals, n3, "normals")?)
                },
            )
        };
        let mesh = TriangleMesh {
            positions: copy_chunks(positions, Vec3::from_array, "positions")?,
            indices: copy_chunks(indices, |t: [u32; 3]| t, "indices")?,
            uvs: uvs
                .map(|uv| copy_chunks(uv, Vec2::from_array, "uvs"))
                .transpose()?,
            normals: normals
                .map(|n| copy_chunks(n, Vec3::from_array, "normals"))
                .transpose()?,
        };
        let mut contents = scene.contents();
        match contents.materials.get(material as usize) {
            None => {
                return Err(Failure::invalid(format!(
                    "material = {material} is not a material of the scene (it has {})",
                    contents.materials.len()
                )))
            }
            Some(Material::Glint(_)) if mesh.uvs.is_none() => {
                return Err(Failure::invalid(format!(
                    "`uvs` is null but material {material} is a glint material, which needs \
                     texture coordinates"
                )))
            }
            Some(_) => {}
        }
        check_mesh_arrays(&mesh)?;
        let id = contents.objects.len();
        mesh.validate(id as u32)
            .map_err(|e| Failure::invalid(e.to_string()))?;
        contents.objects.push(Object {
            name: format!("mesh {id}"),
            mesh,
            material: material as usize,
        });
        Ok(())
    })
}

/// Checks a mesh's C arrays, naming the argument at fault: indices in range, positions
/// finite and within ±[`GLINTS_MAX_COORD`], UVs and normals finite.
fn check_mesh_arrays(mesh: &TriangleMesh) -> Result<(), Failure> {
    let n = mesh.positions.len();
    for (k, t) in mesh.indices.iter().enumerate() {
        if let Some(i) = t.iter().find(|&&i| i as usize >= n) {
            return Err(Failure::invalid(format!(
                "`indices`: triangle {k}: index {i} out of range for {n} vertices"
            )));
        }
    }
    if let Some((i, p)) = mesh
        .positions
        .iter()
        .enumerate()
        .find(|(_, p)| !within_coord_bound(p.as_dvec3()))
    {
        return Err(Failure::invalid(format!(
            "`positions`: vertex {i} = {} is not finite or outside ±{MAX_COORD:e}",
            nums(&p.as_dvec3().to_array())
        )));
    }
    if let Some(i) = mesh
        .uvs
        .as_ref()
        .and_then(|uvs| uvs.iter().position(|uv| !uv.is_finite()))
    {
        return Err(Failure::invalid(format!("`uvs`: vertex {i} is not finite")));
    }
    if let Some(i) = mesh
        .normals
        .as_ref()
        .and_then(|ns| ns.iter().position(|n| !n.is_finite()))
    {
        return Err(Failure::invalid(format!(
            "`normals`: vertex {i} is not finite"
        )));
    }
    Ok(())
}

/// Copies the C array `v` (a whole number of `N`-element chunks) into a new vector, one
/// `convert`ed element per chunk; an allocation failure is `GLINTS_ERROR_OUT_OF_MEMORY`,
/// never an abort.
fn copy_chunks<T: Copy, U, const N: usize>(
    v: &[T],
    convert: impl Fn([T; N]) -> U,
    argument: &str,
) -> Result<Vec<U>, Failure> {
    let chunks = v.chunks_exact(N);
    debug_assert!(chunks.remainder().is_empty());
    let mut out = Vec::new();
    out.try_reserve_exact(chunks.len()).map_err(|_| {
        Failure::out_of_memory(&format!("a copy of `{argument}` ({} values)", v.len()))
    })?;
    out.extend(chunks.map(|c| convert(std::array::from_fn(|i| c[i]))));
    Ok(out)
}
