//! What the `capi_*` tests share: reading the C API's last error and checking codes, the
//! glint material over a small bump map that several of them query, and adding a Rust mesh
//! to a C scene.
#![allow(dead_code)]

use glints::bsdf::Material;
use glints::capi::*;
use glints::trace::TriangleMesh;
use std::ffi::CStr;
use std::ptr::{null, null_mut};

/// The calling thread's last error message.
pub fn last_message() -> String {
    // SAFETY: glints_last_error_message returns a valid NUL-terminated string.
    unsafe { CStr::from_ptr(glints_last_error_message()) }
        .to_str()
        .unwrap()
        .to_owned()
}

/// `code` is `GLINTS_OK` (else the failure's message is shown).
#[track_caller]
pub fn ok(code: GlintsError) {
    assert_eq!(code, GlintsError::GLINTS_OK, "{}", last_message());
}

/// A C glint material as `desc` says over 24×20 procedural bumps (seed 5), and the Rust
/// material it holds.
pub fn bumps_material(desc: &GlintsMaterialDesc) -> (*mut GlintsMaterial, Material) {
    use glints::ndf::procedural::{generate_normals, SurfaceKind};
    let normals = generate_normals(SurfaceKind::Bumps, 24, 20, 5);
    let mut map = null_mut();
    // SAFETY: the buffer holds 24·20 packed RGB normals; valid out-pointers.
    ok(unsafe {
        glints_normal_map_new_from_buffer(
            normals.as_flattened().as_ptr(),
            24,
            20,
            3,
            0,
            null(),
            &mut map,
        )
    });
    let mut mat = null_mut();
    // SAFETY: live map, valid desc and out-pointer; the map reference is ours to drop.
    ok(unsafe { glints_material_new(map, desc, &mut mat) });
    unsafe { glints_normal_map_release(map) };
    // SAFETY: a live handle points to its GlintsMaterial (an Arc's contents).
    let rust = Material::Glint(unsafe { &*mat }.conductor().clone());
    (mat, rust)
}

/// Adds `m` to the C scene (every attribute it has).
pub fn add_mesh(scene: *mut GlintsScene, m: &TriangleMesh, material: u32) -> GlintsError {
    let pos: Vec<f32> = m.positions.iter().flat_map(|p| p.to_array()).collect();
    let uv: Option<Vec<f32>> = m
        .uvs
        .as_ref()
        .map(|u| u.iter().flat_map(|t| t.to_array()).collect());
    let n: Option<Vec<f32>> = m
        .normals
        .as_ref()
        .map(|n| n.iter().flat_map(|v| v.to_array()).collect());
    let idx: Vec<u32> = m.indices.as_flattened().to_vec();
    // SAFETY: every array holds the documented number of elements.
    unsafe {
        glints_scene_add_mesh(
            scene,
            pos.as_ptr(),
            m.positions.len(),
            uv.as_ref().map_or(null(), |v| v.as_ptr()),
            n.as_ref().map_or(null(), |v| v.as_ptr()),
            idx.as_ptr(),
            m.indices.len(),
            material,
        )
    }
}
