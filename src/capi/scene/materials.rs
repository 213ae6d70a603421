//! Materials added to a scene: glint, Lambert and smooth (analytic microfacet) conductors.

use super::super::arguments::{albedo, member};
use super::super::error::{guard, num, Failure, GlintsError};
use super::super::handle::{self, borrow, check_out, write_out};
use super::super::material::{GlintsFresnel, GlintsMaterial};
use super::glints_scene::GlintsScene;
use crate::bsdf::{Distribution, Material, Microfacet, SmoothConductor};
use crate::limits::{MAX_ROUGHNESS, MIN_ROUGHNESS};

/// An analytic microfacet distribution. Values are stable across versions.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsDistribution {
    /// Gaussian slopes, `α` the RMS slope.
    Beckmann = 0,
    /// Trowbridge–Reitz (GGX).
    Ggx = 1,
}

/// A conductor with an analytic microfacet NDF (no glints: the smooth baseline), plus an
/// optional Lambert base. Fill with `glints_smooth_conductor_desc_default` (aluminium,
/// Beckmann, `alpha` = 0.1, no base), then change fields.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct GlintsSmoothConductorDesc {
    /// `sizeof(GlintsSmoothConductorDesc)`, set by `glints_smooth_conductor_desc_default`;
    /// a smaller size is refused, a larger one (newer header) accepted only if its extra bytes
    /// are zero (see the conventions).
    pub struct_size: u32,
    /// The Fresnel term.
    pub fresnel: GlintsFresnel,
    /// A `GlintsDistribution` value.
    pub distribution: u32,
    /// Roughness `α`, in [`GLINTS_MIN_ROUGHNESS` = 1e-4, `GLINTS_MAX_ALPHA` = 10].
    pub alpha: f64,
    /// Albedo of the Lambert base (RGB, finite, in [0, `GLINTS_MAX_RADIANCE`]).
    pub base_albedo: [f64; 3],
}

impl Default for GlintsSmoothConductorDesc {
    fn default() -> Self {
        GlintsSmoothConductorDesc {
            struct_size: std::mem::size_of::<GlintsSmoothConductorDesc>() as u32,
            fresnel: GlintsFresnel::default(),
            distribution: GlintsDistribution::Beckmann as u32,
            alpha: 0.1,
            base_albedo: [0.0; 3],
        }
    }
}

/// Fills `out_desc` with the defaults: aluminium, Beckmann, `alpha` = 0.1, no base, and
/// `struct_size`.
///
/// `out_desc`: borrowed, written.
#[no_mangle]
pub unsafe extern "C" fn glints_smooth_conductor_desc_default(
    out_desc: *mut GlintsSmoothConductorDesc,
) -> GlintsError {
    guard("glints_smooth_conductor_desc_default", || {
        check_out(out_desc, "out_desc")?;
        // SAFETY: checked non-null; the caller passes a writable struct.
        unsafe { write_out(out_desc, GlintsSmoothConductorDesc::default()) };
        Ok(())
    })
}

/// Appends `material` to the scene's list and writes its index (0, 1, ... in the order
/// materials are added, whatever their kind) to `out_index`.
fn add_material(
    scene: &GlintsScene,
    material: Material,
    out_index: *mut u32,
) -> Result<(), Failure> {
    let mut contents = scene.contents();
    let index = u32::try_from(contents.materials.len())
        .map_err(|_| Failure::invalid("the scene has too many materials"))?;
    contents.materials.push(material);
    // SAFETY: every caller checked `out_index` for null; it is writable (contract).
    unsafe { write_out(out_index, index) };
    Ok(())
}

/// Adds the glint material `material` to `scene` and writes its material index to
/// `out_index`. Meshes using it need texture coordinates.
///
/// `scene`: borrowed. `material`: borrowed; the scene keeps what it needs (the caller may
/// release `material` at once). `out_index`: borrowed, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_glint_material(
    scene: *mut GlintsScene,
    material: *const GlintsMaterial,
    out_index: *mut u32,
) -> GlintsError {
    guard("glints_scene_add_glint_material", || {
        check_out(out_index, "out_index")?;
        // SAFETY: each handle is null or live (contract).
        let (scene, material) = unsafe { (borrow(scene, "scene")?, borrow(material, "material")?) };
        let glint = Material::Glint(material.conductor().clone());
        add_material(scene, glint, out_index)
    })
}

/// Adds a Lambert material of albedo `albedo_rgb` (RGB, finite, in [0, `GLINTS_MAX_RADIANCE`]) to `scene` and writes
/// its material index to `out_index`.
///
/// `scene`: borrowed. `albedo_rgb`: borrowed, 3 doubles. `out_index`: borrowed, written on
/// success.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_diffuse_material(
    scene: *mut GlintsScene,
    albedo_rgb: *const f64,
    out_index: *mut u32,
) -> GlintsError {
    guard("glints_scene_add_diffuse_material", || {
        check_out(out_index, "out_index")?;
        // SAFETY: `scene` is null or live; `albedo_rgb` null or 3 readable doubles (contract).
        let (scene, rgb) = unsafe {
            (
                borrow(scene, "scene")?,
                *borrow(albedo_rgb.cast::<[f64; 3]>(), "albedo_rgb")?,
            )
        };
        let rgb = albedo(rgb, "albedo_rgb")?;
        add_material(scene, Material::Diffuse(rgb), out_index)
    })
}

/// Adds a smooth (analytic microfacet) conductor to `scene` and writes its material index
/// to `out_index`.
///
/// `scene`: borrowed. `desc`: borrowed. `out_index`: borrowed, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_smooth_conductor(
    scene: *mut GlintsScene,
    desc: *const GlintsSmoothConductorDesc,
    out_index: *mut u32,
) -> GlintsError {
    guard("glints_scene_add_smooth_conductor", || {
        check_out(out_index, "out_index")?;
        // SAFETY: `scene` is null or live; `desc` null or readable (contract).
        let (scene, desc) = unsafe {
            (
                borrow(scene, "scene")?,
                handle::read_desc(desc, "desc", "glints_smooth_conductor_desc_default")?,
            )
        };
        let distribution = match desc.distribution {
            0 => Distribution::Beckmann,
            1 => Distribution::Ggx,
            v => {
                return Err(Failure::invalid(format!(
                    "desc->distribution = {v} is not a GlintsDistribution (0 beckmann, 1 ggx)"
                )))
            }
        };
        if !(MIN_ROUGHNESS..=MAX_ROUGHNESS).contains(&desc.alpha) {
            return Err(Failure::invalid(format!(
                "desc->alpha = {} must be in [{MIN_ROUGHNESS:e}, {MAX_ROUGHNESS}]",
                num(desc.alpha)
            )));
        }
        let material = Material::Smooth(SmoothConductor {
            ior: desc.fresnel.ior().map_err(member("desc->fresnel."))?,
            microfacet: Microfacet {
                distribution,
                alpha: desc.alpha,
            },
            base: albedo(desc.base_albedo, "desc->base_albedo")?,
        });
        add_material(scene, material, out_index)
    })
}
