//! Affine transforms of meshes (scale, rotate, translate), normals included.

use crate::trace::TriangleMesh;
use glam::{DMat3, DMat4, DVec3};

/// `T · Rz · Ry · Rx · S`: scale, then rotate about x, y, z (degrees), then translate.
pub fn transform_matrix(translate: DVec3, rotate_deg: DVec3, scale: DVec3) -> DMat4 {
    DMat4::from_translation(translate)
        * DMat4::from_rotation_z(rotate_deg.z.to_radians())
        * DMat4::from_rotation_y(rotate_deg.y.to_radians())
        * DMat4::from_rotation_x(rotate_deg.x.to_radians())
        * DMat4::from_scale(scale)
}

/// Applies `m` to positions and its inverse transpose to normals (renormalised).
pub fn transform_mesh(mesh: &mut TriangleMesh, m: DMat4) {
    for p in &mut mesh.positions {
        *p = m.transform_point3(p.as_dvec3()).as_vec3();
    }
    let nm = DMat3::from_mat4(m).inverse().transpose();
    if let Some(ns) = mesh.normals.as_mut() {
        for n in ns {
            *n = (nm * n.as_dvec3()).normalize_or_zero().as_vec3();
        }
    }
}
