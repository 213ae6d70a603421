//! The material handle, `GlintsMaterial`: created from a descriptor over a normal map,
//! retained and released.

use super::super::error::{guard, guard_value, Failure, GlintsError};
use super::super::handle::{self, borrow, check_out, write_out};
use super::super::normal_map::GlintsNormalMap;
use super::descriptor::{conductor_for, GlintsMaterialDesc};
use crate::bsdf::{GlintConductor, Material};

/// A glint material (immutable, shareable between threads): a conductor whose NDF is the
/// P-NDF of a normal map.
pub struct GlintsMaterial {
    /// Always [`Material::Glint`] (the constructor's invariant): the sampler and albedo are
    /// [`Material`] methods.
    pub(super) material: Material,
}

impl GlintsMaterial {
    /// A material answering P-NDF and BRDF queries with `conductor` (its evaluator, map
    /// size, UV transform, roughness, Fresnel, shadowing and base).
    ///
    /// This is how a Rust host hands its own [`crate::ndf::PndfEvaluator`] to C code: put it
    /// in a [`GlintConductor`] and box the result with [`GlintsMaterial::into_handle`].
    pub fn new(conductor: GlintConductor) -> Result<Self, String> {
        let c = &conductor;
        if !(c.sigma_r.is_finite() && c.sigma_r >= 0.0) {
            return Err(format!("sigma_r = {:?} must be finite and ≥ 0", c.sigma_r));
        }
        let t = c.uv_transform;
        if !(t.linear.is_finite() && t.offset.is_finite() && t.linear.determinant() != 0.0) {
            return Err(format!(
                "uv_transform = {t:?} must be finite and invertible"
            ));
        }
        Ok(GlintsMaterial {
            material: Material::Glint(conductor),
        })
    }

    /// A new C handle (reference count 1) owning this material; free it with
    /// `glints_material_release`.
    pub fn into_handle(self) -> *mut GlintsMaterial {
        handle::new_handle(self)
    }

    /// The conductor the material shades with.
    pub fn conductor(&self) -> &GlintConductor {
        match &self.material {
            Material::Glint(g) => g,
            _ => unreachable!("a GlintsMaterial holds a glint conductor"),
        }
    }
}

/// Creates a glint material over `map` as `desc` says. Building may take a while for large
/// maps (the method's acceleration structure); queries are then fast.
///
/// `map`: borrowed; the material keeps its own reference to the map's texels, so the caller
/// may release `map` at once. `desc`: borrowed; null means the defaults
/// (`glints_material_desc_default`). `out_material`: borrowed, written with a new handle
/// (reference count 1) that the caller owns and frees with `glints_material_release`;
/// untouched on failure.
#[no_mangle]
pub unsafe extern "C" fn glints_material_new(
    map: *const GlintsNormalMap,
    desc: *const GlintsMaterialDesc,
    out_material: *mut *mut GlintsMaterial,
) -> GlintsError {
    guard("glints_material_new", || {
        check_out(out_material, "out_material")?;
        // SAFETY: `map` is null or a live handle; `desc` is null or readable (contract).
        let map = unsafe { borrow(map, "map") }?.normal_map().clone();
        let desc = if desc.is_null() {
            GlintsMaterialDesc::default()
        } else {
            // SAFETY: as above.
            unsafe { GlintsMaterialDesc::read(desc) }?
        };
        let material = GlintsMaterial::new(conductor_for(&map, &desc)?)
            .map_err(|e| Failure::invalid(format!("desc->{e}")))?;
        // SAFETY: checked non-null above.
        unsafe { write_out(out_material, material.into_handle()) };
        Ok(())
    })
}

/// Adds a reference to `material` (null is ignored). Thread-safe.
///
/// `material`: borrowed; the caller owns one more reference afterwards.
#[no_mangle]
pub unsafe extern "C" fn glints_material_retain(material: *mut GlintsMaterial) {
    // SAFETY: `material` is null or a live handle (handle module invariant).
    guard_value("glints_material_retain", (), || unsafe {
        handle::retain(material)
    })
}

/// Drops a reference to `material`, freeing it with the last one (null is ignored).
/// Thread-safe, but no query may be using `material` through this reference at the same
/// time.
///
/// `material`: taken (this reference).
#[no_mangle]
pub unsafe extern "C" fn glints_material_release(material: *mut GlintsMaterial) {
    // SAFETY: `material` is null or a live handle, and this reference is the caller's.
    guard_value("glints_material_release", (), || unsafe {
        handle::release(material)
    })
}
