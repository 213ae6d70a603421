//! Triangle meshes: validation and attribute interpolation (pure Rust).

use glam::{Vec2, Vec3};

use super::TraceError;

/// An indexed triangle mesh with optional per-vertex UVs and shading normals.
///
/// `indices[k]` are the three vertex indices of primitive `k`; `uvs` and `normals`, when
/// present, have one entry per position.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions (world space).
    pub positions: Vec<Vec3>,
    /// Triangles as vertex-index triples.
    pub indices: Vec<[u32; 3]>,
    /// Per-vertex texture coordinates.
    pub uvs: Option<Vec<Vec2>>,
    /// Per-vertex shading normals (need not be unit length; zero is allowed).
    pub normals: Option<Vec<Vec3>>,
}

impl TriangleMesh {
    /// A copy, or an error instead of an abort when memory runs out.
    pub fn try_clone(&self) -> Result<TriangleMesh, String> {
        fn copy<T: Copy>(v: &[T]) -> Result<Vec<T>, String> {
            let mut out = Vec::new();
            out.try_reserve_exact(v.len()).map_err(|_| {
                format!("out of memory copying a mesh array of {} elements", v.len())
            })?;
            out.extend_from_slice(v);
            Ok(out)
        }
        Ok(TriangleMesh {
            positions: copy(&self.positions)?,
            indices: copy(&self.indices)?,
            uvs: self.uvs.as_deref().map(copy).transpose()?,
            normals: self.normals.as_deref().map(copy).transpose()?,
        })
    }

    /// Checks what Embree relies on and the interpolation needs: at least one triangle,
    /// every index in range, finite positions, and UV/normal arrays (if any) with one
    /// finite entry per position. `mesh` is the geometry id used in the error.
    pub fn validate(&self, mesh: u32) -> Result<(), TraceError> {
        let invalid = |problem: String| TraceError::InvalidMesh { mesh, problem };
        let vertex_count = self.positions.len();
        if self.indices.is_empty() {
            return Err(invalid("no triangles".into()));
        }
        if vertex_count == 0 {
            return Err(invalid("no vertices".into()));
        }
        if u32::try_from(vertex_count).is_err() || u32::try_from(self.indices.len()).is_err() {
            return Err(invalid(format!(
                "{vertex_count} vertices and {} triangles exceed Embree's 32-bit ids",
                self.indices.len()
            )));
        }
        for (k, triangle) in self.indices.iter().enumerate() {
            if let Some(&index) = triangle.iter().find(|&&i| i as usize >= vertex_count) {
                return Err(invalid(format!(
                    "triangle {k}: index {index} out of range for {vertex_count} vertices"
                )));
            }
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(invalid(format!(
                "position {i} is not finite: {}",
                self.positions[i]
            )));
        }
        if let Some(uvs) = &self.uvs {
            if uvs.len() != vertex_count {
                return Err(invalid(format!(
                    "{} uvs for {vertex_count} vertices",
                    uvs.len()
                )));
            }
            if let Some(i) = uvs.iter().position(|uv| !uv.is_finite()) {
                return Err(invalid(format!("uv {i} is not finite: {}", uvs[i])));
            }
        }
        if let Some(normals) = &self.normals {
            if normals.len() != vertex_count {
                return Err(invalid(format!(
                    "{} normals for {vertex_count} vertices",
                    normals.len()
                )));
            }
            if let Some(i) = normals.iter().position(|n| !n.is_finite()) {
                return Err(invalid(format!("normal {i} is not finite: {}", normals[i])));
            }
        }
        Ok(())
    }

    /// The vertex indices of primitive `prim` as `usize`.
    #[inline]
    fn corners(&self, prim: u32) -> [usize; 3] {
        self.indices[prim as usize].map(|i| i as usize)
    }

    /// Position on primitive `prim` at Embree barycentrics `bary = (u, v)`.
    #[inline]
    pub fn position_at(&self, prim: u32, bary: Vec2) -> Vec3 {
        let [a, b, c] = self.corners(prim);
        interpolate(
            bary,
            self.positions[a],
            self.positions[b],
            self.positions[c],
        )
    }

    /// Interpolated UV on primitive `prim`, if the mesh has UVs.
    #[inline]
    pub fn uv_at(&self, prim: u32, bary: Vec2) -> Option<Vec2> {
        let uvs = self.uvs.as_ref()?;
        let [a, b, c] = self.corners(prim);
        let w = 1.0 - bary.x - bary.y;
        Some(w * uvs[a] + bary.x * uvs[b] + bary.y * uvs[c])
    }

    /// Interpolated (unnormalised) shading normal on primitive `prim`, if the mesh has
    /// normals.
    #[inline]
    pub fn normal_at(&self, prim: u32, bary: Vec2) -> Option<Vec3> {
        let normals = self.normals.as_ref()?;
        let [a, b, c] = self.corners(prim);
        Some(interpolate(bary, normals[a], normals[b], normals[c]))
    }
}

/// `(1 − u − v)·p0 + u·p1 + v·p2`.
#[inline]
fn interpolate(bary: Vec2, p0: Vec3, p1: Vec3, p2: Vec3) -> Vec3 {
    let w = 1.0 - bary.x - bary.y;
    w * p0 + bary.x * p1 + bary.y * p2
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `try_clone` copies every array, optional ones included (and leaves absent ones out).
    #[test]
    fn try_clone_copies_every_array() {
        let mut mesh = TriangleMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            indices: vec![[0, 1, 2]],
            uvs: Some(vec![Vec2::ZERO, Vec2::X, Vec2::Y]),
            normals: None,
        };
        assert_eq!(mesh.try_clone().unwrap(), mesh);
        mesh.normals = Some(vec![Vec3::Z; 3]);
        mesh.uvs = None;
        assert_eq!(mesh.try_clone().unwrap(), mesh);
    }
}
