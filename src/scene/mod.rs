//! Scene description: camera, lights, meshes, the scene file and the built-in demo.
//!
//! A [`SceneDesc`] is plain data (meshes in world space, materials, lights, camera and film
//! settings); [`SceneDesc::build`] hands the meshes to Embree and gives the
//! [`RenderScene`] the integrator traces.

pub mod camera;
pub mod demo;
pub mod file;
pub mod light;
pub mod mesh;

use crate::bsdf::Material;
use crate::ndf::Method;
use crate::trace::{Device, Scene as TraceScene, TriangleMesh};
use camera::Camera;
use glam::DVec3;
use light::Light;

/// Largest coordinate magnitude, in scene units, of any position the tracer sees (camera,
/// look_at, lights, mesh vertices after their transform): Embree traces in f32, and beyond
/// this rays lose the precision to hit anything (and at 1e20 Embree aborts).
pub const MAX_COORD: f64 = 1e7;

/// Whether every coordinate of `v` is finite and within ±[`MAX_COORD`].
pub fn within_coord_bound(v: DVec3) -> bool {
    v.is_finite() && v.abs().max_element() <= MAX_COORD
}

/// Where the camera is and what it sees; the film size gives the aspect ratio.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSpec {
    pub position: DVec3,
    pub look_at: DVec3,
    pub up: DVec3,
    /// Vertical field of view, degrees.
    pub fov_deg: f64,
    /// Thin-lens aperture radius (world units; 0 = pinhole) and focus distance.
    pub aperture_radius: f64,
    pub focus_distance: f64,
}

impl CameraSpec {
    /// The camera for a `width × height` film.
    pub fn camera(&self, width: usize, height: usize) -> Result<Camera, String> {
        let cam = Camera::new(
            self.position,
            self.look_at,
            self.up,
            self.fov_deg,
            width,
            height,
        )?;
        if self.aperture_radius > 0.0 {
            cam.with_thin_lens(self.aperture_radius, self.focus_distance)
        } else {
            Ok(cam)
        }
    }
}

/// Largest film side, pixels.
pub const MAX_FILM_SIDE: usize = 1 << 15;
/// Largest film area, pixels (2^25, e.g. 8192×4096): the film and its outputs take about
/// 100 bytes a pixel.
pub const MAX_FILM_PIXELS: usize = 1 << 25;
/// Largest samples (or reference rays) per pixel.
pub const MAX_SPP: u32 = 1 << 16;

/// Checks a film size and sample count against [`MAX_FILM_SIDE`], [`MAX_FILM_PIXELS`] and
/// [`MAX_SPP`].
pub fn check_film(width: usize, height: usize, spp: u32) -> Result<(), String> {
    if width == 0 || height == 0 || width > MAX_FILM_SIDE || height > MAX_FILM_SIDE {
        return Err(format!(
            "film size {width}×{height} must be in 1..={MAX_FILM_SIDE} per side"
        ));
    }
    if width * height > MAX_FILM_PIXELS {
        return Err(format!(
            "film size {width}×{height} exceeds {MAX_FILM_PIXELS} pixels"
        ));
    }
    if spp == 0 || spp > MAX_SPP {
        return Err(format!("spp must be in 1..={MAX_SPP}, got {spp}"));
    }
    Ok(())
}

/// Film settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilmSpec {
    pub width: usize,
    pub height: usize,
    /// Gaussian pixel filter standard deviation `σf`, pixels (0.5 by default).
    pub filter_sigma: f64,
    /// Samples per pixel.
    pub spp: u32,
    /// Radiance of rays that hit nothing (RGB).
    pub background: DVec3,
}

/// One mesh with its material (an index into [`SceneDesc::materials`]).
#[derive(Clone, Debug)]
pub struct Object {
    pub name: String,
    pub mesh: TriangleMesh,
    pub material: usize,
}

/// A complete scene as plain data.
#[derive(Clone)]
pub struct SceneDesc {
    pub camera: CameraSpec,
    pub film: FilmSpec,
    pub objects: Vec<Object>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
}

/// A scene ready to render: Embree geometry plus what the integrator shades with.
pub struct RenderScene {
    pub trace: TraceScene,
    /// Material index per Embree geometry id.
    pub geometry_material: Vec<usize>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    pub background: DVec3,
}

impl SceneDesc {
    /// Every glint material replaced by its smooth baseline (same metal, Beckmann at the
    /// map's equivalent roughness), for `--compare-smooth`.
    pub fn with_smooth_baseline(&self) -> SceneDesc {
        SceneDesc {
            materials: self
                .materials
                .iter()
                .map(Material::smooth_baseline)
                .collect(),
            ..self.clone()
        }
    }

    /// Rebuilds every glint material's evaluator with `method` (see
    /// [`crate::ndf::method::build`]).
    pub fn set_method(&mut self, method: Method) -> Result<(), String> {
        for m in &mut self.materials {
            if let Material::Glint(g) = m {
                g.set_method(method)?;
            }
        }
        Ok(())
    }

    /// Sets `auto`'s tolerance on every glint material.
    pub fn set_tolerance(&mut self, tolerance: f64) -> Result<(), String> {
        for m in &mut self.materials {
            if let Material::Glint(g) = m {
                g.set_tolerance(tolerance)?;
            }
        }
        Ok(())
    }

    /// P-NDF queries of every glint material answered by a coarser method because of a work
    /// cap (see [`crate::ndf::auto::MAX_FOOTPRINT_SIGMA`]).
    pub fn capped_queries(&self) -> u64 {
        self.materials
            .iter()
            .map(|m| match m {
                Material::Glint(g) => g.evaluator.capped_queries(),
                _ => 0,
            })
            .sum()
    }

    /// Sets `lod`'s threshold on every glint material.
    pub fn set_lod_threshold(&mut self, threshold: f64) -> Result<(), String> {
        for m in &mut self.materials {
            if let Material::Glint(g) = m {
                g.set_lod_threshold(threshold)?;
            }
        }
        Ok(())
    }

    /// Whether this scene renders as the brute-force reference (see [`reference_render`]).
    pub fn is_reference_render(&self) -> Result<bool, String> {
        let methods: Vec<(String, Method)> = self
            .materials
            .iter()
            .enumerate()
            .filter_map(|(i, m)| match m {
                Material::Glint(g) => Some((format!("material {i}"), g.method)),
                _ => None,
            })
            .collect();
        reference_render(&methods)
    }

    /// Builds the Embree scene.
    pub fn build(&self, device: &Device) -> Result<RenderScene, String> {
        let mut builder = device.scene_builder();
        let mut geometry_material = Vec::new();
        for obj in &self.objects {
            let id = builder
                .add_mesh(obj.mesh.clone())
                .map_err(|e| format!("object '{}': {e}", obj.name))?;
            let id = id as usize;
            if geometry_material.len() <= id {
                geometry_material.resize(id + 1, 0);
            }
            geometry_material[id] = obj.material;
        }
        let trace = builder
            .build()
            .map_err(|e| format!("building the scene: {e}"))?;
        Ok(RenderScene {
            trace,
            geometry_material,
            materials: self.materials.clone(),
            lights: self.lights.clone(),
            background: self.film.background,
        })
    }
}

/// Whether glint materials with these `(name, method)` pairs render as the brute-force
/// reference: `true` when they use [`Method::Reference`]. That method is a whole-image mode
/// (many sub-pixel rays, each shading with `G_r` at the one normal it hits; the Monte Carlo
/// P-NDF per query would be far too slow), so mixing it with other methods is an error
/// naming the materials.
pub fn reference_render(glint_methods: &[(String, Method)]) -> Result<bool, String> {
    let reference = glint_methods
        .iter()
        .filter(|(_, m)| *m == Method::Reference)
        .count();
    if reference == 0 {
        return Ok(false);
    }
    if reference < glint_methods.len() {
        let list: Vec<String> = glint_methods
            .iter()
            .map(|(n, m)| format!("{n}: {m}"))
            .collect();
        return Err(format!(
            "method \"reference\" is the whole-image brute-force render and cannot be mixed \
             with other methods ({}); give every glint material method = \"reference\" or \
             pass --method reference",
            list.join(", ")
        ));
    }
    Ok(true)
}
