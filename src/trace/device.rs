//! The Embree device and per-thread floating-point setup.

use std::sync::{Arc, Mutex};

use super::ffi::{self, property, DeviceHandle};
use super::{SceneBuilder, TraceError};

/// An Embree device. Cloning shares the same device; scenes keep it alive.
#[derive(Clone)]
pub struct Device {
    handle: Arc<DeviceHandle>,
}

impl Device {
    /// Creates a device with Embree's defaults (all hardware threads for BVH builds) and
    /// sets FTZ/DAZ on the calling thread (see [`set_flush_denormals`]). Errors Embree
    /// reports later through its error callback become [`TraceError::Embree`].
    pub fn new() -> Result<Device, TraceError> {
        set_flush_denormals();
        Ok(Device {
            handle: Arc::new(DeviceHandle::new()?),
        })
    }

    /// The process-wide device, created on first use and then shared by every caller (an
    /// Embree device owns a thread pool and per-ISA state, so one per process is what Embree
    /// recommends). A creation error is returned and not kept: the next call tries again.
    /// Sets FTZ/DAZ on the calling thread, as [`Device::new`].
    pub fn shared() -> Result<Device, TraceError> {
        static SHARED: Mutex<Option<Device>> = Mutex::new(None);
        let mut slot = SHARED.lock().unwrap_or_else(|e| e.into_inner());
        match &*slot {
            Some(device) => {
                set_flush_denormals();
                Ok(device.clone())
            }
            None => {
                let device = Device::new()?;
                *slot = Some(device.clone());
                Ok(device)
            }
        }
    }

    /// Whether `self` and `other` are the same Embree device.
    pub fn same_as(&self, other: &Device) -> bool {
        Arc::ptr_eq(&self.handle, &other.handle)
    }

    /// Embree's version, "major.minor.patch" (e.g. "3.13.5").
    pub fn version_string(&self) -> String {
        format!(
            "{}.{}.{}",
            self.handle.property(property::VERSION_MAJOR),
            self.handle.property(property::VERSION_MINOR),
            self.handle.property(property::VERSION_PATCH)
        )
    }

    /// What Embree reports about its build (native packet widths: ray8 implies an AVX
    /// kernel, ray16 AVX-512; tasking system; ray masks; backface culling), followed by the
    /// SIMD extensions this CPU has, which bound the ISA Embree dispatches to. Embree's
    /// public API does not report the selected ISA itself.
    pub fn cpu_features(&self) -> String {
        let yes_no = |prop| {
            if self.handle.property(prop) != 0 {
                "yes"
            } else {
                "no"
            }
        };
        let tasking = match self.handle.property(property::TASKING_SYSTEM) {
            0 => "internal",
            1 => "TBB",
            2 => "PPL",
            _ => "unknown",
        };
        format!(
            "Embree {}: native ray4 {}, ray8 {}, ray16 {}; tasking {}; ray masks {}; \
             backface culling {}; CPU: {}",
            self.version_string(),
            yes_no(property::NATIVE_RAY4),
            yes_no(property::NATIVE_RAY8),
            yes_no(property::NATIVE_RAY16),
            tasking,
            yes_no(property::RAY_MASK),
            yes_no(property::BACKFACE_CULLING),
            cpu_simd_extensions()
        )
    }

    /// An empty scene builder on this device.
    pub fn scene_builder(&self) -> SceneBuilder {
        SceneBuilder::new(Arc::clone(&self.handle))
    }
}

/// SIMD extensions relevant to Embree's ISA dispatch, as detected at run time.
fn cpu_simd_extensions() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        let found: Vec<&str> = [
            ("sse4.2", is_x86_feature_detected!("sse4.2")),
            ("avx", is_x86_feature_detected!("avx")),
            ("avx2", is_x86_feature_detected!("avx2")),
            ("avx512f", is_x86_feature_detected!("avx512f")),
        ]
        .into_iter()
        .filter_map(|(name, present)| present.then_some(name))
        .collect();
        if found.is_empty() {
            "sse2".to_string()
        } else {
            found.join(" ")
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH.to_string()
    }
}

/// Sets flush-to-zero and denormals-are-zero on the calling thread (x86_64 MXCSR; no-op
/// elsewhere), as Embree recommends for performance. Call it on every worker thread that
/// traces, e.g. from rayon's `ThreadPoolBuilder::start_handler`.
pub fn set_flush_denormals() {
    ffi::set_flush_denormals();
}

/// Whether FTZ and DAZ are set on the calling thread (always `true` off x86_64).
pub fn flush_denormals_enabled() -> bool {
    ffi::flush_denormals_enabled()
}
