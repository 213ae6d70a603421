//! The scene handle, `GlintsScene`: what it holds until it is rendered, created, retained
//! and released.

use super::super::error::{guard, guard_value, Failure, GlintsError};
use super::super::handle::{self, check_out, write_out};
use crate::bsdf::Material;
use crate::scene::light::Light;
use crate::scene::{CameraSpec, Object};
use crate::trace::Device;
use std::sync::{Mutex, MutexGuard};

/// What a scene holds until it is rendered.
#[derive(Default)]
pub(super) struct SceneContents {
    pub objects: Vec<Object>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    pub camera: Option<CameraSpec>,
}

/// A scene under construction (meshes, materials, lights, camera). Calls on one scene are
/// serialised by a lock (they are not per-hit work); a render uses the scene as it was when
/// the render started.
pub struct GlintsScene {
    pub(super) device: Device,
    contents: Mutex<SceneContents>,
}

impl GlintsScene {
    pub(super) fn contents(&self) -> MutexGuard<'_, SceneContents> {
        self.contents.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Creates an empty scene. Every scene shares the process's one Embree device, created by
/// the first `glints_scene_new` (`GLINTS_ERROR_UNSUPPORTED` if that fails; the next call
/// tries again).
///
/// `out_scene`: borrowed, written with a new handle (reference count 1) that the caller
/// owns and frees with `glints_scene_release`; untouched on failure.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_new(out_scene: *mut *mut GlintsScene) -> GlintsError {
    guard("glints_scene_new", || {
        check_out(out_scene, "out_scene")?;
        let device = Device::shared().map_err(|e| {
            Failure::new(
                GlintsError::GLINTS_ERROR_UNSUPPORTED,
                format!("cannot create the Embree device: {e}"),
            )
        })?;
        let scene = GlintsScene {
            device,
            contents: Mutex::default(),
        };
        // SAFETY: checked non-null above.
        unsafe { write_out(out_scene, handle::new_handle(scene)) };
        Ok(())
    })
}

/// Adds a reference to `scene` (null is ignored). Thread-safe.
///
/// `scene`: borrowed; the caller owns one more reference afterwards.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_retain(scene: *mut GlintsScene) {
    // SAFETY: `scene` is null or a live handle (handle module invariant).
    guard_value("glints_scene_retain", (), || unsafe {
        handle::retain(scene)
    })
}

/// Drops a reference to `scene`, freeing it (meshes, its references to materials) with the
/// last one (null is ignored). Thread-safe, but no call may be using `scene` through this
/// reference at the same time. Releasing more often than retaining is undefined behaviour
/// (as in Embree).
///
/// `scene`: taken (this reference).
#[no_mangle]
pub unsafe extern "C" fn glints_scene_release(scene: *mut GlintsScene) {
    // SAFETY: `scene` is null or a live handle, and this reference is the caller's.
    guard_value("glints_scene_release", (), || unsafe {
        handle::release(scene)
    })
}
