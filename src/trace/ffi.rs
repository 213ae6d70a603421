//! The only unsafe part of `trace`: the bindgen bindings and owning handles around Embree's
//! device and scene objects, plus the version shim (Embree 3 `RTCIntersectContext` against
//! Embree 4 `RTCIntersectArguments`/`RTCOccludedArguments`).
//!
//! Invariants kept here:
//! - Every handle holds exactly one Embree reference and releases it in `Drop`. A scene
//!   handle owns an `Arc<DeviceHandle>`, so the device (and the error sink its callback
//!   writes to) outlives every scene made from it; the scene is released before that `Arc`.
//! - Geometry memory is Embree's own: vertex and index buffers come from
//!   `rtcSetNewGeometryBuffer`, which over-allocates vertex buffers so that 16-byte SSE loads
//!   of the last vertex stay in bounds. Nothing Rust owns is ever shared with Embree, so no
//!   Rust buffer lifetime is involved. Geometries are released right after attaching: the
//!   scene keeps its own reference.
//! - Queries (`rtcIntersect1`, `rtcOccluded1`) are only reachable through
//!   [`CommittedScene`], made by consuming a [`SceneHandle`] in `commit`; Embree documents
//!   that queries on a committed, unmodified scene are thread-safe, which is why
//!   `CommittedScene` is `Sync`.
//! - Indices passed to Embree have been validated (in range, finite positions) by the caller;
//!   Embree itself does not check them.

use std::ffi::{c_char, c_void, CStr};
use std::ptr::{self, NonNull};
use std::sync::{Arc, Mutex};
use std::thread::ThreadId;

use glam::Vec3;

use super::TraceError;

#[allow(
    non_camel_case_types,
    non_snake_case,
    non_upper_case_globals,
    dead_code,
    clippy::all
)]
mod raw {
    include!(concat!(env!("OUT_DIR"), "/embree_bindings.rs"));
}

/// `RTC_INVALID_GEOMETRY_ID` (a C macro, skipped by bindgen).
pub(super) const INVALID_GEOMETRY_ID: u32 = u32::MAX;

/// Device properties used by [`super::Device`].
pub(super) mod property {
    use super::raw;
    pub const VERSION_MAJOR: u32 = raw::RTC_DEVICE_PROPERTY_VERSION_MAJOR;
    pub const VERSION_MINOR: u32 = raw::RTC_DEVICE_PROPERTY_VERSION_MINOR;
    pub const VERSION_PATCH: u32 = raw::RTC_DEVICE_PROPERTY_VERSION_PATCH;
    pub const NATIVE_RAY4: u32 = raw::RTC_DEVICE_PROPERTY_NATIVE_RAY4_SUPPORTED;
    pub const NATIVE_RAY8: u32 = raw::RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED;
    pub const NATIVE_RAY16: u32 = raw::RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED;
    pub const TASKING_SYSTEM: u32 = raw::RTC_DEVICE_PROPERTY_TASKING_SYSTEM;
    pub const BACKFACE_CULLING: u32 = raw::RTC_DEVICE_PROPERTY_BACKFACE_CULLING_ENABLED;
    pub const RAY_MASK: u32 = raw::RTC_DEVICE_PROPERTY_RAY_MASK_SUPPORTED;
}

/// Name of an Embree error code, as in `rtcore_device.h`.
fn error_name(code: raw::RTCError) -> &'static str {
    match code {
        raw::RTC_ERROR_NONE => "RTC_ERROR_NONE",
        raw::RTC_ERROR_INVALID_ARGUMENT => "RTC_ERROR_INVALID_ARGUMENT",
        raw::RTC_ERROR_INVALID_OPERATION => "RTC_ERROR_INVALID_OPERATION",
        raw::RTC_ERROR_OUT_OF_MEMORY => "RTC_ERROR_OUT_OF_MEMORY",
        raw::RTC_ERROR_UNSUPPORTED_CPU => "RTC_ERROR_UNSUPPORTED_CPU",
        raw::RTC_ERROR_CANCELLED => "RTC_ERROR_CANCELLED",
        _ => "RTC_ERROR_UNKNOWN",
    }
}

/// Per thread, the first error Embree reported through the device's error callback since
/// that thread's last check. Embree calls the callback on the thread whose call failed, so a
/// device shared by concurrent builds hands each thread its own errors. Only touched on
/// errors and by the build-time checks, never on the query path.
#[derive(Default)]
struct ErrorSink {
    first: Mutex<Vec<(ThreadId, &'static str, String)>>,
}

/// Embree's error callback. `user` is the `ErrorSink` owned by the `DeviceHandle` (boxed, so
/// its address is stable, and alive as long as the device: see the module invariants).
unsafe extern "C" fn record_error(user: *mut c_void, code: raw::RTCError, message: *const c_char) {
    // SAFETY: `user` is the pointer registered in `DeviceHandle::new`, valid while the device
    // lives; Embree only calls this while it does.
    let sink = unsafe { &*(user as *const ErrorSink) };
    let text = if message.is_null() {
        String::new()
    } else {
        // SAFETY: Embree passes a NUL-terminated string valid for the call.
        unsafe { CStr::from_ptr(message) }
            .to_string_lossy()
            .into_owned()
    };
    // Never panic across the FFI boundary: a poisoned lock still holds usable data.
    let mut pending = sink.first.lock().unwrap_or_else(|e| e.into_inner());
    let me = std::thread::current().id();
    if !pending.iter().any(|(thread, _, _)| *thread == me) {
        pending.push((me, error_name(code), text));
    }
}

/// One reference to an `RTCDevice` and the sink its error callback writes to.
pub(super) struct DeviceHandle {
    ptr: NonNull<raw::RTCDeviceTy>,
    sink: Box<ErrorSink>,
}

// SAFETY: Embree's device API is thread-safe; the sink is behind a Mutex.
unsafe impl Send for DeviceHandle {}
// SAFETY: as above.
unsafe impl Sync for DeviceHandle {}

impl DeviceHandle {
    /// Creates a device with Embree's default configuration (all hardware threads).
    pub fn new() -> Result<DeviceHandle, TraceError> {
        // SAFETY: a null config string is allowed and means defaults.
        let ptr = unsafe { raw::rtcNewDevice(ptr::null()) };
        let Some(ptr) = NonNull::new(ptr) else {
            // SAFETY: querying the error of a null device returns the thread's last
            // device-creation error.
            let code = unsafe { raw::rtcGetDeviceError(ptr::null_mut()) };
            return Err(TraceError::DeviceCreation(error_name(code).to_string()));
        };
        let sink = Box::<ErrorSink>::default();
        // SAFETY: `ptr` is a live device; the sink pointer stays valid until `Drop`, which
        // releases the device after all scenes holding this handle are gone.
        unsafe {
            raw::rtcSetDeviceErrorFunction(
                ptr.as_ptr(),
                Some(record_error),
                &*sink as *const ErrorSink as *mut c_void,
            );
        }
        Ok(DeviceHandle { ptr, sink })
    }

    /// `rtcGetDeviceProperty`.
    pub fn property(&self, prop: u32) -> isize {
        // SAFETY: live device; unknown properties report an error, not UB.
        unsafe { raw::rtcGetDeviceProperty(self.ptr.as_ptr(), prop) }
    }

    /// Turns an error recorded on this thread since its last check into `Err`, naming
    /// `during`.
    pub fn check(&self, during: &'static str) -> Result<(), TraceError> {
        let mut pending = self.sink.first.lock().unwrap_or_else(|e| e.into_inner());
        let me = std::thread::current().id();
        match pending.iter().position(|(thread, _, _)| *thread == me) {
            None => Ok(()),
            Some(i) => {
                let (_, code, message) = pending.swap_remove(i);
                Err(TraceError::Embree {
                    during,
                    code,
                    message,
                })
            }
        }
    }
}

impl Drop for DeviceHandle {
    fn drop(&mut self) {
        // SAFETY: this handle owns one reference.
        unsafe { raw::rtcReleaseDevice(self.ptr.as_ptr()) }
    }
}

/// A scene being filled (not yet committed; not shared between threads).
pub(super) struct SceneHandle {
    ptr: NonNull<raw::RTCSceneTy>,
    device: Arc<DeviceHandle>,
}

// SAFETY: an uncommitted scene may be moved to another thread; `&mut self` methods keep
// modifications exclusive.
unsafe impl Send for SceneHandle {}

/// Releases a geometry reference on every exit path of `attach_triangles`.
struct GeometryRef(NonNull<raw::RTCGeometryTy>);

impl Drop for GeometryRef {
    fn drop(&mut self) {
        // SAFETY: owns one reference.
        unsafe { raw::rtcReleaseGeometry(self.0.as_ptr()) }
    }
}

impl SceneHandle {
    /// A new scene with `RTC_SCENE_FLAG_ROBUST` (watertight: no leaks through shared edges)
    /// and high build quality.
    pub fn new(device: Arc<DeviceHandle>) -> Result<SceneHandle, TraceError> {
        // SAFETY: live device.
        let ptr = unsafe { raw::rtcNewScene(device.ptr.as_ptr()) };
        let Some(ptr) = NonNull::new(ptr) else {
            device.check("rtcNewScene")?;
            return Err(TraceError::Embree {
                during: "rtcNewScene",
                code: "RTC_ERROR_UNKNOWN",
                message: "returned null".into(),
            });
        };
        let scene = SceneHandle { ptr, device };
        // SAFETY: live, uncommitted scene.
        unsafe {
            raw::rtcSetSceneFlags(scene.ptr.as_ptr(), raw::RTC_SCENE_FLAG_ROBUST);
            raw::rtcSetSceneBuildQuality(scene.ptr.as_ptr(), raw::RTC_BUILD_QUALITY_HIGH);
        }
        scene.device.check("rtcSetSceneFlags")?;
        Ok(scene)
    }

    /// Copies a validated triangle mesh into Embree-owned buffers and attaches it as
    /// `geom_id`. The caller guarantees every index is `< positions.len()`, all positions are
    /// finite and both slices are non-empty.
    pub fn attach_triangles(
        &mut self,
        geom_id: u32,
        positions: &[Vec3],
        indices: &[[u32; 3]],
    ) -> Result<(), TraceError> {
        let device = &self.device;
        // SAFETY: live device; TRIANGLE is a valid geometry type.
        let geom =
            unsafe { raw::rtcNewGeometry(device.ptr.as_ptr(), raw::RTC_GEOMETRY_TYPE_TRIANGLE) };
        let geom = NonNull::new(geom).map(GeometryRef);
        device.check("rtcNewGeometry")?;
        let geom = geom.ok_or_else(|| null_error("rtcNewGeometry"))?;
        // SAFETY: live geometry; Embree allocates `count * 12` bytes (+ padding for vertex
        // buffers), 16-byte aligned, and returns a pointer valid while the geometry lives.
        let vertices = unsafe {
            raw::rtcSetNewGeometryBuffer(
                geom.0.as_ptr(),
                raw::RTC_BUFFER_TYPE_VERTEX,
                0,
                raw::RTC_FORMAT_FLOAT3,
                12,
                positions.len(),
            )
        } as *mut [f32; 3];
        device.check("rtcSetNewGeometryBuffer (vertices)")?;
        if vertices.is_null() {
            return Err(null_error("rtcSetNewGeometryBuffer (vertices)"));
        }
        // SAFETY: as above, for `indices.len()` UINT3 triples.
        let triangles = unsafe {
            raw::rtcSetNewGeometryBuffer(
                geom.0.as_ptr(),
                raw::RTC_BUFFER_TYPE_INDEX,
                0,
                raw::RTC_FORMAT_UINT3,
                12,
                indices.len(),
            )
        } as *mut [u32; 3];
        device.check("rtcSetNewGeometryBuffer (indices)")?;
        if triangles.is_null() {
            return Err(null_error("rtcSetNewGeometryBuffer (indices)"));
        }
        // SAFETY: the buffers hold exactly `positions.len()` / `indices.len()` elements of
        // these layouts, are suitably aligned and do not overlap Rust memory.
        unsafe {
            for (i, p) in positions.iter().enumerate() {
                vertices.add(i).write([p.x, p.y, p.z]);
            }
            ptr::copy_nonoverlapping(indices.as_ptr(), triangles, indices.len());
            raw::rtcCommitGeometry(geom.0.as_ptr());
            raw::rtcAttachGeometryByID(self.ptr.as_ptr(), geom.0.as_ptr(), geom_id);
        }
        device.check("attaching a triangle mesh")
    }

    /// `rtcCommitScene`: builds the BVH and freezes the scene.
    pub fn commit(self) -> Result<CommittedScene, TraceError> {
        // SAFETY: live, exclusively owned scene.
        unsafe { raw::rtcCommitScene(self.ptr.as_ptr()) };
        self.device.check("rtcCommitScene")?;
        Ok(CommittedScene(self))
    }
}

impl Drop for SceneHandle {
    fn drop(&mut self) {
        // SAFETY: owns one reference; `self.device` is dropped after this, so the device
        // outlives the scene.
        unsafe { raw::rtcReleaseScene(self.ptr.as_ptr()) }
    }
}

fn null_error(during: &'static str) -> TraceError {
    TraceError::Embree {
        during,
        code: "RTC_ERROR_UNKNOWN",
        message: "returned null".into(),
    }
}

/// What Embree reports for the closest hit (before attribute interpolation).
#[derive(Clone, Copy, Debug)]
pub(super) struct RawHit {
    pub t: f32,
    pub geom_id: u32,
    pub prim_id: u32,
    pub u: f32,
    pub v: f32,
    /// Unnormalised geometric normal, Embree's orientation.
    pub ng: Vec3,
}

/// A committed scene: immutable, queried concurrently.
pub(super) struct CommittedScene(SceneHandle);

// SAFETY: only queries are reachable; Embree allows concurrent queries on committed scenes.
unsafe impl Sync for CommittedScene {}

fn embree_ray(origin: Vec3, dir: Vec3, tnear: f32, tfar: f32) -> raw::RTCRay {
    raw::RTCRay {
        org_x: origin.x,
        org_y: origin.y,
        org_z: origin.z,
        tnear,
        dir_x: dir.x,
        dir_y: dir.y,
        dir_z: dir.z,
        time: 0.0,
        tfar,
        mask: u32::MAX,
        id: 0,
        flags: 0,
    }
}

impl CommittedScene {
    /// Closest hit along the ray within `[tnear, tfar]`. Allocation- and lock-free.
    #[inline]
    pub fn intersect1(&self, origin: Vec3, dir: Vec3, tnear: f32, tfar: f32) -> Option<RawHit> {
        let mut hit = raw::RTCHit {
            geomID: INVALID_GEOMETRY_ID,
            primID: INVALID_GEOMETRY_ID,
            ..Default::default()
        };
        shim::clear_instance_ids(&mut hit);
        let mut rayhit = raw::RTCRayHit {
            ray: embree_ray(origin, dir, tnear, tfar),
            hit,
        };
        // SAFETY: committed scene; `rayhit` is a properly initialised, 16-byte aligned
        // RTCRayHit; the context/arguments are initialised as the inline C helpers do.
        unsafe { shim::intersect1(self.0.ptr.as_ptr(), &mut rayhit) };
        let hit = rayhit.hit;
        (hit.geomID != INVALID_GEOMETRY_ID).then(|| RawHit {
            t: rayhit.ray.tfar,
            geom_id: hit.geomID,
            prim_id: hit.primID,
            u: hit.u,
            v: hit.v,
            ng: Vec3::new(hit.Ng_x, hit.Ng_y, hit.Ng_z),
        })
    }

    /// Whether anything lies along the ray within `[tnear, tfar]`. Allocation- and lock-free.
    #[inline]
    pub fn occluded1(&self, origin: Vec3, dir: Vec3, tnear: f32, tfar: f32) -> bool {
        let mut ray = embree_ray(origin, dir, tnear, tfar);
        // SAFETY: as in `intersect1`.
        unsafe { shim::occluded1(self.0.ptr.as_ptr(), &mut ray) };
        // Embree sets tfar to -inf on occlusion.
        ray.tfar == f32::NEG_INFINITY
    }
}

/// Embree 3: queries take an `RTCIntersectContext` (`rtcInitIntersectContext` is inline C).
#[cfg(not(embree_major = "4"))]
mod shim {
    use super::{raw, INVALID_GEOMETRY_ID};

    /// Marks the hit as not inside any instance, as Embree requires before a query.
    #[inline]
    pub fn clear_instance_ids(hit: &mut raw::RTCHit) {
        hit.instID.fill(INVALID_GEOMETRY_ID);
    }

    fn context() -> raw::RTCIntersectContext {
        let mut context = raw::RTCIntersectContext {
            flags: raw::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT,
            ..Default::default()
        };
        context.instID.fill(INVALID_GEOMETRY_ID);
        context
    }

    /// # Safety
    /// `scene` must be a live, committed scene.
    #[inline]
    pub unsafe fn intersect1(scene: raw::RTCScene, rayhit: &mut raw::RTCRayHit) {
        let mut context = context();
        unsafe { raw::rtcIntersect1(scene, &mut context, rayhit) }
    }

    /// # Safety
    /// `scene` must be a live, committed scene.
    #[inline]
    pub unsafe fn occluded1(scene: raw::RTCScene, ray: &mut raw::RTCRay) {
        let mut context = context();
        unsafe { raw::rtcOccluded1(scene, &mut context, ray) }
    }
}

/// Embree 4: queries take optional `RTCIntersectArguments` / `RTCOccludedArguments`
/// (`rtcInitIntersectArguments` / `rtcInitOccludedArguments` are inline C).
#[cfg(embree_major = "4")]
mod shim {
    use super::{raw, INVALID_GEOMETRY_ID};

    /// Marks the hit as not inside any instance (Debian's Embree 4 is built with instance
    /// arrays, which add `instPrimID`), as Embree requires before a query.
    #[inline]
    pub fn clear_instance_ids(hit: &mut raw::RTCHit) {
        hit.instID.fill(INVALID_GEOMETRY_ID);
        hit.instPrimID.fill(INVALID_GEOMETRY_ID);
    }

    /// # Safety
    /// `scene` must be a live, committed scene.
    #[inline]
    pub unsafe fn intersect1(scene: raw::RTCScene, rayhit: &mut raw::RTCRayHit) {
        let mut args = raw::RTCIntersectArguments {
            flags: raw::RTC_RAY_QUERY_FLAG_INCOHERENT,
            feature_mask: raw::RTC_FEATURE_FLAG_ALL,
            ..Default::default()
        };
        unsafe { raw::rtcIntersect1(scene, rayhit, &mut args) }
    }

    /// # Safety
    /// `scene` must be a live, committed scene.
    #[inline]
    pub unsafe fn occluded1(scene: raw::RTCScene, ray: &mut raw::RTCRay) {
        let mut args = raw::RTCOccludedArguments {
            flags: raw::RTC_RAY_QUERY_FLAG_INCOHERENT,
            feature_mask: raw::RTC_FEATURE_FLAG_ALL,
            ..Default::default()
        };
        unsafe { raw::rtcOccluded1(scene, ray, &mut args) }
    }
}

/// Sets flush-to-zero and denormals-are-zero in this thread's MXCSR (x86_64; no-op
/// elsewhere), as Embree recommends for every thread that calls it.
///
/// Uses the (deprecated) `_mm_setcsr` intrinsic on purpose: its deprecation is about LLVM
/// assuming the default FP environment, so constant folding at compile time ignores FTZ/DAZ.
/// That only changes denormal results, which is exactly what flushing gives up anyway.
#[allow(deprecated)]
pub(super) fn set_flush_denormals() {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
        const FLUSH_TO_ZERO: u32 = 1 << 15;
        const DENORMALS_ARE_ZERO: u32 = 1 << 6;
        // SAFETY: SSE is baseline on x86_64; only the denormal handling of this thread
        // changes (see above).
        unsafe { _mm_setcsr(_mm_getcsr() | FLUSH_TO_ZERO | DENORMALS_ARE_ZERO) };
    }
}

/// Whether this thread has FTZ and DAZ set (x86_64; `true` elsewhere, where it is a no-op).
#[allow(deprecated)]
pub(super) fn flush_denormals_enabled() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::_mm_getcsr;
        // SAFETY: reading MXCSR has no side effects.
        let csr = unsafe { _mm_getcsr() };
        csr & (1 << 15) != 0 && csr & (1 << 6) != 0
    }
    #[cfg(not(target_arch = "x86_64"))]
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embree_errors_reach_rust_through_the_callback() {
        let device = DeviceHandle::new().unwrap();
        assert_eq!(device.check("nothing"), Ok(()));
        // An unknown property makes Embree report RTC_ERROR_INVALID_ARGUMENT.
        let _ = device.property(9999);
        match device.check("rtcGetDeviceProperty") {
            Err(TraceError::Embree { during, code, .. }) => {
                assert_eq!(
                    (during, code),
                    ("rtcGetDeviceProperty", "RTC_ERROR_INVALID_ARGUMENT")
                );
            }
            other => panic!("expected an Embree error, got {other:?}"),
        }
        // Taking the error clears it.
        assert_eq!(device.check("nothing"), Ok(()));
    }
}
