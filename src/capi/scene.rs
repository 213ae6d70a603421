//! Scenes for simple hosts: triangle meshes from caller buffers, materials, lights and a
//! pinhole camera, rendered with glints' direct-lighting or path-tracing integrator into a
//! caller buffer.

use super::error::{guard, guard_value, num, nums, Failure, GlintsError};
use super::handle::{self, borrow, check_out, slice, slice_mut, write_out};
use super::material::{albedo, member, unit_vector, GlintsFresnel, GlintsMaterial};
use crate::bsdf::{Distribution, Material, Microfacet, SmoothConductor};
use crate::lights::Environment;
use crate::limits::{
    within_coord_bound, MAX_ANGULAR_RADIUS_DEG, MAX_COORD, MAX_DEPTH, MAX_FILM_SIDE,
    MAX_FILTER_SIGMA, MAX_MESH_ELEMENTS, MAX_RADIANCE, MAX_ROUGHNESS, MAX_SPP, MAX_THREADS,
    MIN_ROUGHNESS, MIN_UP_SINE,
};
use crate::render::{render_with_progress, Mode, RenderError, RenderSettings};
use crate::scene::light::Light;
use crate::scene::{CameraSpec, FilmSpec, Integrator, Object, SceneDesc};
use crate::trace::{Device, TriangleMesh};
use glam::{DVec3, Vec2, Vec3};
use std::ffi::c_void;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::{Arc, Mutex, MutexGuard};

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

/// How to render a scene. Fill with `glints_render_settings_default`, then change fields.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlintsRenderSettings {
    /// `sizeof(GlintsRenderSettings)`, set by `glints_render_settings_default`; a smaller size is
    /// refused, a larger one (newer header) accepted only if its extra bytes are zero (see
    /// the conventions).
    pub struct_size: u32,
    /// Image width in pixels, 1..=`GLINTS_MAX_IMAGE_SIDE` (32768).
    pub width: u32,
    /// Image height in pixels, 1..=`GLINTS_MAX_IMAGE_SIDE` (32768).
    pub height: u32,
    /// Samples per pixel, 1..=`GLINTS_MAX_SPP` (65536). With 1, each pixel's P-NDF footprint carries the whole
    /// pixel filter; with more, jittered samples and footprints share it.
    pub spp: u32,
    /// Worker threads, ≤ `GLINTS_MAX_THREADS` (256); 0 means one per core.
    pub threads: u32,
    /// Standard deviation of the Gaussian pixel filter, pixels (finite, in (0, 1000]).
    pub filter_sigma: f64,
    /// Radiance of rays that hit nothing (RGB, finite, in [0, `GLINTS_MAX_RADIANCE`]).
    pub background: [f64; 3],
    /// A `GlintsIntegrator` value; 0 (direct lighting) by default.
    pub integrator: u32,
    /// Path tracing: the most segments of a path, 1..=`GLINTS_MAX_DEPTH` (1 = emitters and
    /// the environment only, 2 = direct lighting); default 8. Ignored by direct lighting.
    pub max_depth: u32,
}

/// How `glints_scene_render` gathers light. Values are stable across versions.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsIntegrator {
    /// Direct lighting: camera → surface → light, with shadow rays (MIS for lights with
    /// area and the environment).
    Direct = 0,
    /// Path tracing up to `max_depth` segments: next-event estimation and BRDF sampling
    /// combined by MIS (power heuristic), Russian roulette.
    Path = 1,
}

impl Default for GlintsRenderSettings {
    fn default() -> Self {
        GlintsRenderSettings {
            struct_size: std::mem::size_of::<GlintsRenderSettings>() as u32,
            width: 640,
            height: 480,
            spp: 1,
            threads: 0,
            filter_sigma: 0.5,
            background: [0.0; 3],
            integrator: GlintsIntegrator::Direct as u32,
            max_depth: crate::scene::integrator_choice::DEFAULT_MAX_DEPTH,
        }
    }
}

/// Called by `glints_scene_render` after each finished image tile with `user` and the
/// fraction of the image done (increasing, 1 after the last tile). Calls come from the
/// render's worker threads, one at a time. Return `true` to continue, `false` to cancel the
/// render (it then returns `GLINTS_ERROR_CANCELLED`), as Embree's and OpenImageDenoise's
/// progress callbacks. The callback must not call glints
/// functions on the scene being rendered, but may render other scenes. It must return
/// normally: a C++ exception or `longjmp` out of it is undefined behaviour (an exception
/// aborts the process).
pub type GlintsProgressCallback =
    Option<unsafe extern "C" fn(user: *mut c_void, fraction: f64) -> bool>;

/// What a scene holds until it is rendered.
#[derive(Default)]
struct SceneContents {
    objects: Vec<Object>,
    materials: Vec<Material>,
    lights: Vec<Light>,
    camera: Option<CameraSpec>,
}

/// A scene under construction (meshes, materials, lights, camera). Calls on one scene are
/// serialised by a lock (they are not per-hit work); a render uses the scene as it was when
/// the render started.
pub struct GlintsScene {
    device: Device,
    contents: Mutex<SceneContents>,
}

impl GlintsScene {
    fn contents(&self) -> MutexGuard<'_, SceneContents> {
        self.contents.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Bytes a render allocates per pixel (film and tile results).
const RENDER_BYTES_PER_PIXEL: usize = 48;

/// `v` (named `name`) if every entry is finite, ≥ 0 and ≤ [`GLINTS_MAX_RADIANCE`].
pub(crate) fn radiance(v: [f64; 3], name: &str) -> Result<DVec3, Failure> {
    if v.iter()
        .all(|x| x.is_finite() && (0.0..=MAX_RADIANCE).contains(x))
    {
        Ok(DVec3::from_array(v))
    } else {
        Err(Failure::invalid(format!(
            "{name} = {} must be finite, ≥ 0 and ≤ {MAX_RADIANCE:e}",
            nums(&v)
        )))
    }
}

/// The 3 doubles at `v` (named `argument`), all finite.
///
/// # Safety
/// `v` is null or readable for 3 doubles.
unsafe fn vec3(v: *const f64, argument: &str) -> Result<DVec3, Failure> {
    // SAFETY: the caller's contract.
    let a = *unsafe { borrow(v.cast::<[f64; 3]>(), argument) }?;
    if a.iter().all(|x| x.is_finite()) {
        Ok(DVec3::from_array(a))
    } else {
        Err(Failure::invalid(format!(
            "`{argument}` = {a:?} is not finite"
        )))
    }
}

/// The 3 doubles at `v` (named `argument`), a position: finite and within
/// ±[`GLINTS_MAX_COORD`].
///
/// # Safety
/// As for [`vec3`].
unsafe fn point(v: *const f64, argument: &str) -> Result<DVec3, Failure> {
    // SAFETY: the caller's contract.
    let p = unsafe { vec3(v, argument) }?;
    if within_coord_bound(p) {
        Ok(p)
    } else {
        Err(Failure::invalid(format!(
            "`{argument}` = {} is outside ±{MAX_COORD:e}",
            nums(&p.to_array())
        )))
    }
}

/// The 3 doubles at `v`, finite, ≥ 0 and ≤ [`GLINTS_MAX_RADIANCE`] (a light's power).
///
/// # Safety
/// As for [`vec3`].
unsafe fn power(v: *const f64, argument: &str) -> Result<DVec3, Failure> {
    // SAFETY: the caller's contract.
    let p = *unsafe { borrow(v.cast::<[f64; 3]>(), argument) }?;
    radiance(p, &format!("`{argument}`"))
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

/// Adds `light` to the scene.
fn add_light(scene: &GlintsScene, light: Light) -> Result<(), Failure> {
    scene.contents().lights.push(light);
    Ok(())
}

/// Adds an isotropic point light at `position` (world space, within ±`GLINTS_MAX_COORD`) of radiant intensity
/// `intensity` (W/sr, RGB, in [0, `GLINTS_MAX_RADIANCE`]).
///
/// `scene`: borrowed. `position`, `intensity`: borrowed, 3 doubles each.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_point_light(
    scene: *mut GlintsScene,
    position: *const f64,
    intensity: *const f64,
) -> GlintsError {
    guard("glints_scene_add_point_light", || {
        // SAFETY: `scene` null or live; the arrays null or 3 readable doubles (contract).
        let (scene, position, intensity) = unsafe {
            (
                borrow(scene, "scene")?,
                point(position, "position")?,
                power(intensity, "intensity")?,
            )
        };
        add_light(
            scene,
            Light::Point {
                position,
                intensity,
            },
        )
    })
}

/// Adds a constant environment: radiance `radiance` (W/(m²·sr), RGB, in
/// [0, `GLINTS_MAX_RADIANCE`]) arriving from every direction, sampled uniformly over the
/// sphere and weighted against BRDF sampling by MIS. Rays that escape see it instead of
/// `settings.background`. A scene holds at most one environment: a second is
/// `GLINTS_ERROR_INVALID_ARGUMENT`.
///
/// `scene`: borrowed. `radiance`: borrowed, 3 doubles.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_constant_environment(
    scene: *mut GlintsScene,
    radiance: *const f64,
) -> GlintsError {
    guard("glints_scene_add_constant_environment", || {
        // SAFETY: `scene` null or live; `radiance` null or 3 readable doubles (contract).
        let (scene, radiance) = unsafe { (borrow(scene, "scene")?, power(radiance, "radiance")?) };
        let mut contents = scene.contents();
        if let Some(k) = contents
            .lights
            .iter()
            .position(|l| matches!(l, Light::Environment(_)))
        {
            return Err(Failure::invalid(format!(
                "the scene already has an environment light (light {k}); a scene holds at \
                 most one"
            )));
        }
        contents
            .lights
            .push(Light::Environment(Arc::new(Environment::Constant {
                radiance,
            })));
        Ok(())
    })
}

/// Adds a distant light: light arrives from `direction` (pointing *towards* the light, any
/// nonzero length), irradiance `irradiance` (W/m², RGB, in [0, `GLINTS_MAX_RADIANCE`]) on a surface facing it, and
/// angular radius `angular_radius` (radians, 0 ≤ r < π/2; 0 for an ideal direction, the
/// sun is about 0.0047) which widens the P-NDF lookup.
///
/// `scene`: borrowed. `direction`, `irradiance`: borrowed, 3 doubles each.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_directional_light(
    scene: *mut GlintsScene,
    direction: *const f64,
    irradiance: *const f64,
    angular_radius: f64,
) -> GlintsError {
    guard("glints_scene_add_directional_light", || {
        // SAFETY: as for glints_scene_add_point_light.
        let (scene, direction, irradiance) = unsafe {
            (
                borrow(scene, "scene")?,
                vec3(direction, "direction")?,
                power(irradiance, "irradiance")?,
            )
        };
        let direction = unit_vector(direction).ok_or_else(|| {
            Failure::invalid(format!(
                "`direction` = {} must be nonzero",
                nums(&direction.to_array())
            ))
        })?;
        if !(0.0..MAX_ANGULAR_RADIUS_DEG.to_radians()).contains(&angular_radius) {
            return Err(Failure::invalid(format!(
                "angular_radius = {} must be in [0, π/2)",
                num(angular_radius)
            )));
        }
        add_light(
            scene,
            Light::Directional {
                direction,
                irradiance,
                angular_radius,
            },
        )
    })
}

/// Adds a small spherical light of radius `radius` (> 0) at `center` (within ±`GLINTS_MAX_COORD`), radiant intensity
/// `intensity` (W/sr, RGB, in [0, `GLINTS_MAX_RADIANCE`], as a point light at its centre); its angular size widens
/// the P-NDF lookup.
///
/// `scene`: borrowed. `center`, `intensity`: borrowed, 3 doubles each.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_add_sphere_light(
    scene: *mut GlintsScene,
    center: *const f64,
    radius: f64,
    intensity: *const f64,
) -> GlintsError {
    guard("glints_scene_add_sphere_light", || {
        // SAFETY: as for glints_scene_add_point_light.
        let (scene, center, intensity) = unsafe {
            (
                borrow(scene, "scene")?,
                point(center, "center")?,
                power(intensity, "intensity")?,
            )
        };
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Failure::invalid(format!(
                "radius = {} must be finite and > 0",
                num(radius)
            )));
        }
        add_light(
            scene,
            Light::Sphere {
                center,
                radius,
                intensity,
            },
        )
    })
}

/// Sets the pinhole camera: at `position`, looking at `look_at` (both within
/// ±`GLINTS_MAX_COORD`), `up` roughly up (any
/// nonzero length, at least 1e-6 radians from the viewing direction), vertical field of view `fov_y_deg` degrees in
/// (0, 180). The image's aspect ratio comes from the render settings. Replaces any earlier
/// camera.
///
/// `scene`: borrowed. `position`, `look_at`, `up`: borrowed, 3 doubles each.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_set_camera(
    scene: *mut GlintsScene,
    position: *const f64,
    look_at: *const f64,
    up: *const f64,
    fov_y_deg: f64,
) -> GlintsError {
    guard("glints_scene_set_camera", || {
        // SAFETY: `scene` null or live; the arrays null or 3 readable doubles (contract).
        let (scene, position, look_at, up) = unsafe {
            (
                borrow(scene, "scene")?,
                point(position, "position")?,
                point(look_at, "look_at")?,
                vec3(up, "up")?,
            )
        };
        // Directions of any finite nonzero length; `up` must stay clear of the viewing
        // direction after rounding (relative test on the unit vectors: |forward × up| ≥ 1e-6,
        // about 0.2 arc seconds).
        let forward = unit_vector(look_at - position).ok_or_else(|| {
            Failure::invalid("`position` and `look_at` must differ (by a finite amount)")
        })?;
        let up = unit_vector(up).ok_or_else(|| {
            Failure::invalid(format!("`up` = {} must be nonzero", nums(&up.to_array())))
        })?;
        if forward.cross(up).length() < MIN_UP_SINE {
            return Err(Failure::invalid(format!(
                "`up` = {} is parallel to the viewing direction {}",
                nums(&up.to_array()),
                nums(&forward.to_array())
            )));
        }
        let spec = CameraSpec {
            position,
            look_at,
            up,
            fov_deg: fov_y_deg,
            aperture_radius: 0.0,
            focus_distance: 1.0,
        };
        // Checked now so the error names the call that caused it.
        spec.camera(1, 1).map_err(Failure::invalid)?;
        scene.contents().camera = Some(spec);
        Ok(())
    })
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

/// Fills `out_settings` with the defaults: 640 × 480, 1 sample per pixel, one thread per
/// core, filter σ = 0.5 pixel, black background, direct lighting (`max_depth` 8 for path
/// tracing).
///
/// `out_settings`: borrowed, written.
#[no_mangle]
pub unsafe extern "C" fn glints_render_settings_default(
    out_settings: *mut GlintsRenderSettings,
) -> GlintsError {
    guard("glints_render_settings_default", || {
        check_out(out_settings, "out_settings")?;
        // SAFETY: checked non-null; the caller passes a writable struct.
        unsafe { write_out(out_settings, GlintsRenderSettings::default()) };
        Ok(())
    })
}

/// Renders `scene` into `rgb_out`: linear RGB radiance, `width·height` pixels row by row
/// from the top row, 3 floats each, with the integrator `settings->integrator` names —
/// direct lighting from every light (shadow rays, no indirect light), or path tracing up to
/// `settings->max_depth` segments (where bounces off glint materials shade with their
/// smooth baseline: no footprint after the camera ray). Glint materials evaluate their
/// P-NDF over each camera sample's pixel footprint (from ray differentials and the mesh's
/// UVs). The scene needs a camera. Runs on
/// `settings->threads` worker threads and returns when the image is done, or cancelled by
/// `progress` (then `GLINTS_ERROR_CANCELLED`). `rgb_out` is written only on success, and
/// then every value is finite and ≥ 0 (a scene whose radiance overflows `float` fails with
/// `GLINTS_ERROR_INVALID_ARGUMENT`); buffers that cannot be allocated give
/// `GLINTS_ERROR_OUT_OF_MEMORY`.
/// Rendering one scene from several threads at once is safe (each render takes a snapshot).
///
/// `scene`: borrowed. `settings`: borrowed; null means the defaults
/// (`glints_render_settings_default`). `rgb_out`: borrowed, `3·width·height` floats,
/// written on success. `progress`: may be null (no progress reports). `user`: passed to
/// `progress` untouched.
#[no_mangle]
pub unsafe extern "C" fn glints_scene_render(
    scene: *const GlintsScene,
    settings: *const GlintsRenderSettings,
    rgb_out: *mut f32,
    progress: GlintsProgressCallback,
    user: *mut c_void,
) -> GlintsError {
    guard("glints_scene_render", || {
        // SAFETY: `scene` null or live; `settings` null or readable (contract).
        let scene = unsafe { borrow(scene, "scene") }?;
        let settings = if settings.is_null() {
            GlintsRenderSettings::default()
        } else {
            // SAFETY: as above.
            unsafe { handle::read_desc(settings, "settings", "glints_render_settings_default") }?
        };
        let (w, h) = (settings.width as usize, settings.height as usize);
        for (v, name) in [(w, "width"), (h, "height")] {
            if !(1..=MAX_FILM_SIDE).contains(&v) {
                return Err(Failure::invalid(format!(
                    "settings->{name} = {v} must be in 1..={MAX_FILM_SIDE}"
                )));
            }
        }
        if !(1..=MAX_SPP).contains(&settings.spp) {
            return Err(Failure::invalid(format!(
                "settings->spp = {} must be in 1..={MAX_SPP}",
                settings.spp
            )));
        }
        if settings.threads > MAX_THREADS {
            return Err(Failure::invalid(format!(
                "settings->threads = {} must be ≤ {MAX_THREADS} (0 for one per core)",
                settings.threads
            )));
        }
        if !(settings.filter_sigma.is_finite() && settings.filter_sigma > 0.0) {
            return Err(Failure::invalid(format!(
                "settings->filter_sigma = {} must be finite and > 0",
                num(settings.filter_sigma)
            )));
        }
        if settings.filter_sigma > MAX_FILTER_SIGMA {
            return Err(Failure::invalid(format!(
                "settings->filter_sigma = {} must be ≤ {MAX_FILTER_SIGMA} pixels",
                num(settings.filter_sigma)
            )));
        }
        let background = radiance(settings.background, "settings->background")?;
        let integrator = match settings.integrator {
            v if v == GlintsIntegrator::Direct as u32 => Integrator::Direct,
            v if v == GlintsIntegrator::Path as u32 => {
                if !(1..=MAX_DEPTH).contains(&settings.max_depth) {
                    return Err(Failure::invalid(format!(
                        "settings->max_depth = {} must be in 1..={MAX_DEPTH} for the \
                         path integrator",
                        settings.max_depth
                    )));
                }
                Integrator::Path {
                    max_depth: settings.max_depth,
                }
            }
            v => {
                return Err(Failure::invalid(format!(
                    "settings->integrator = {v} is not a GlintsIntegrator (0 direct, 1 path)"
                )))
            }
        };
        // ≤ 32768² pixels: no overflow.
        let len = w * h * 3;
        // The render's own buffers (the film and the tiles' results, 48 bytes a pixel): refused
        // with OUT_OF_MEMORY now rather than aborting the host later.
        let mut probe: Vec<u8> = Vec::new();
        probe
            .try_reserve_exact(w * h * RENDER_BYTES_PER_PIXEL)
            .map_err(|_| Failure::out_of_memory(&format!("the buffers of a {w} × {h} render")))?;
        drop(probe);
        // SAFETY: the caller passes `3·width·height` writable floats (contract).
        let out = unsafe { slice_mut(rgb_out, len, "rgb_out") }?;

        // Built under the scene's lock from the scene's own meshes (moved out and back, not
        // cloned): the only copy is the one the trace scene keeps, and its size is probed
        // first so a scene too large to copy is OUT_OF_MEMORY rather than an abort.
        let (camera, built) = {
            let mut contents = scene.contents();
            let camera = contents.camera.ok_or_else(|| {
                Failure::invalid("the scene has no camera (call glints_scene_set_camera)")
            })?;
            let camera_for_film = camera.camera(w, h).map_err(Failure::invalid)?;
            let mesh_bytes = contents.objects.iter().fold(0usize, |sum, o| {
                let m = &o.mesh;
                let bytes = m.positions.len() * 12
                    + m.indices.len() * 12
                    + m.uvs.as_ref().map_or(0, |u| u.len() * 8)
                    + m.normals.as_ref().map_or(0, |n| n.len() * 12);
                sum.saturating_add(bytes)
            });
            let mut probe: Vec<u8> = Vec::new();
            probe.try_reserve_exact(mesh_bytes).map_err(|_| {
                Failure::out_of_memory(&format!(
                    "the render's copy of the meshes ({mesh_bytes} bytes)"
                ))
            })?;
            drop(probe);
            let mut desc = SceneDesc {
                camera,
                integrator,
                film: FilmSpec {
                    width: w,
                    height: h,
                    filter_sigma: settings.filter_sigma,
                    spp: settings.spp,
                    background,
                },
                objects: std::mem::take(&mut contents.objects),
                materials: contents.materials.clone(),
                lights: contents.lights.clone(),
                setup: Default::default(),
            };
            let built = catch_unwind(AssertUnwindSafe(|| desc.build(&scene.device)));
            // The meshes go back before anything else can happen, panic or not.
            contents.objects = std::mem::take(&mut desc.objects);
            let built = match built {
                Ok(built) => {
                    built.map_err(|e| Failure::new(GlintsError::GLINTS_ERROR_INTERNAL, e))?
                }
                Err(payload) => resume_unwind(payload),
            };
            (camera_for_film, built)
        };
        let render_settings = RenderSettings {
            width: w,
            height: h,
            spp: settings.spp,
            filter_sigma: settings.filter_sigma,
            mode: Mode::Pndf,
            integrator,
            threads: settings.threads as usize,
            progress: false,
            tile_size: 16,
        };
        let user = user as usize;
        let report = |fraction: f64| match progress {
            // SAFETY: the caller's callback with its own `user`, called one at a time.
            Some(cb) => unsafe { cb(user as *mut c_void, fraction) },
            None => true,
        };
        let (film, _) = render_with_progress(&built, &camera, &render_settings, &report).map_err(
            |e| match e {
                RenderError::Cancelled => Failure::new(
                    GlintsError::GLINTS_ERROR_CANCELLED,
                    "cancelled by the progress callback",
                ),
                RenderError::Invalid(m) => Failure::invalid(m),
            },
        )?;
        if let Some(i) = film
            .rgb
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite() && *v >= 0.0))
        {
            return Err(Failure::invalid(format!(
                "pixel ({}, {}) = {:?} is not a finite radiance ≥ 0: the scene's values \
                 overflow the float image (rgb_out is untouched)",
                i % w,
                i / w,
                film.rgb[i]
            )));
        }
        for (o, p) in out.chunks_exact_mut(3).zip(&film.rgb) {
            o.copy_from_slice(p);
        }
        Ok(())
    })
}
