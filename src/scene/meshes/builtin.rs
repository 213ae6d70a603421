//! The built-in meshes scene files name: plane, sphere and cube, with UVs and normals.

use crate::trace::TriangleMesh;
use glam::{DVec3, Vec2, Vec3};
use std::f64::consts::PI;

/// The square `[−1, 1]²` in the `xz` plane, normal `+y`; `u` runs along `+x`, `v` along
/// `−z` (so `∂p/∂u × ∂p/∂v = +y`).
pub fn plane() -> TriangleMesh {
    let positions = vec![
        Vec3::new(-1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, -1.0),
        Vec3::new(-1.0, 0.0, -1.0),
    ];
    let uvs = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 1.0),
    ];
    TriangleMesh {
        positions,
        indices: vec![[0, 1, 2], [0, 2, 3]],
        uvs: Some(uvs),
        normals: Some(vec![Vec3::Y; 4]),
    }
}

/// The number of triangles of [`sphere`]`(segments)`, without building it.
pub fn sphere_triangles(segments: u32) -> usize {
    let n_phi = segments.max(3) as usize;
    let n_theta = (segments / 2).max(2) as usize;
    n_phi * (2 * n_theta - 2)
}

/// The unit sphere with `segments` divisions in longitude and `segments / 2` in latitude
/// (at least 3 and 2). `u = φ / 2π` around the `y` axis, `v` from 0 at the south pole to 1
/// at the north pole; the seam has duplicated vertices.
pub fn sphere(segments: u32) -> TriangleMesh {
    let n_phi = segments.max(3);
    let n_theta = (segments / 2).max(2);
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    for j in 0..=n_theta {
        let v = j as f64 / n_theta as f64;
        let theta = PI * (1.0 - v); // polar angle from +y
        for i in 0..=n_phi {
            let u = i as f64 / n_phi as f64;
            let phi = 2.0 * PI * u;
            let p = DVec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                -theta.sin() * phi.sin(),
            );
            positions.push(p.as_vec3());
            uvs.push(Vec2::new(u as f32, v as f32));
        }
    }
    let row = n_phi + 1;
    let mut indices = Vec::new();
    for j in 0..n_theta {
        for i in 0..n_phi {
            let (a, b) = (j * row + i, j * row + i + 1);
            let (c, d) = (a + row, b + row);
            if j > 0 {
                indices.push([a, b, d]);
            }
            if j + 1 < n_theta {
                indices.push([a, d, c]);
            }
        }
    }
    TriangleMesh {
        normals: Some(positions.clone()),
        positions,
        indices,
        uvs: Some(uvs),
    }
}

/// The cube `[−1, 1]³`, each face with its own UV square `[0, 1]²` and flat normals.
pub fn cube() -> TriangleMesh {
    let mut mesh = TriangleMesh {
        positions: Vec::new(),
        indices: Vec::new(),
        uvs: Some(Vec::new()),
        normals: Some(Vec::new()),
    };
    // (normal, ∂p/∂u): ∂p/∂v = n × ∂p/∂u keeps ∂p/∂u × ∂p/∂v = n.
    let faces = [
        (DVec3::X, DVec3::NEG_Z),
        (DVec3::NEG_X, DVec3::Z),
        (DVec3::Y, DVec3::X),
        (DVec3::NEG_Y, DVec3::X),
        (DVec3::Z, DVec3::X),
        (DVec3::NEG_Z, DVec3::NEG_X),
    ];
    for (n, du) in faces {
        let dv = n.cross(du);
        let base = mesh.positions.len() as u32;
        for (u, v) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            let p = n + du * (2.0 * u - 1.0) + dv * (2.0 * v - 1.0);
            mesh.positions.push(p.as_vec3());
            mesh.uvs
                .as_mut()
                .unwrap()
                .push(Vec2::new(u as f32, v as f32));
            mesh.normals.as_mut().unwrap().push(n.as_vec3());
        }
        mesh.indices.push([base, base + 1, base + 2]);
        mesh.indices.push([base, base + 2, base + 3]);
    }
    mesh
}
