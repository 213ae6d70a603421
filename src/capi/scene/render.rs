//! Rendering a scene into a caller buffer: the settings, the integrator choice, the
//! progress callback and the render itself.

use super::super::arguments::radiance;
use super::super::error::{guard, num, Failure, GlintsError};
use super::super::handle::{self, borrow, check_out, slice_mut, write_out};
use super::glints_scene::GlintsScene;
use crate::limits::{MAX_DEPTH, MAX_FILM_SIDE, MAX_FILTER_SIGMA, MAX_SPP, MAX_THREADS};
use crate::render::{render_with_progress, Mode, RenderError, RenderSettings};
use crate::scene::{FilmSpec, Integrator, SceneDesc};
use std::ffi::c_void;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};

/// How to render a scene. Fill with `glints_render_settings_default`, then change fields.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlintsRenderSettings {
    /// `sizeof(GlintsRenderSettings)`, set by `glints_render_settings_default`; a smaller size is
    /// refused, a larger one (newer header) accepted only if its extra bytes are zero (see
    /// the conventions).
    pub struct_size: u32,
    /// Image width in pixels, in [1, `GLINTS_MAX_IMAGE_SIDE`] (32768).
    pub width: u32,
    /// Image height in pixels, in [1, `GLINTS_MAX_IMAGE_SIDE`] (32768).
    pub height: u32,
    /// Samples per pixel, in [1, `GLINTS_MAX_SPP`] (65536). With 1, each pixel's P-NDF footprint carries the whole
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
    /// Path tracing: the most segments of a path, in [1, `GLINTS_MAX_DEPTH`] (1 = emitters and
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

/// Bytes a render allocates per pixel (film and tile results).
const RENDER_BYTES_PER_PIXEL: usize = 48;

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
/// UVs), the half vector turning across it per light unless the material's desc asked for
/// `GLINTS_HALF_VECTOR_CONSTANT`. The scene needs a camera. Runs on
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
