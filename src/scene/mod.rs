//! Scene description: camera, lights, meshes, the scene file and the built-in demo.
//!
//! A [`SceneDesc`] is plain data (meshes in world space, materials, lights, camera and film
//! settings); [`SceneDesc::build`] hands the meshes to Embree and gives the
//! [`RenderScene`] the integrator traces.

pub mod animation;
pub mod camera;
pub mod demo;
pub mod file;
pub mod integrator_choice;
pub mod meshes;
pub mod setup;
/// The light sources, re-exported from [`crate::lights`] under their former path.
pub use crate::lights as light;

use crate::bsdf::{Material, ReflectedLobe};
use crate::lights::Light;
use crate::ndf::Method;
use crate::trace::{Device, Scene as TraceScene, TriangleMesh};
use camera::Camera;
use glam::DVec3;
pub use integrator_choice::Integrator;
pub use setup::{SetupStage, SetupTimes, StageKind};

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

/// Film settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilmSpec {
    pub width: usize,
    pub height: usize,
    /// Gaussian pixel filter standard deviation `σf`, pixels (0.5 by default).
    pub filter_sigma: f64,
    /// Samples per pixel.
    pub spp: u32,
    /// Radiance of rays that hit nothing (RGB), when the scene has no environment light
    /// (an environment's radiance replaces it).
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
    /// How light is gathered (`[integrator]` in scene files).
    pub integrator: Integrator,
    pub objects: Vec<Object>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    /// How long loading this description took, per stage (the scene file, meshes, maps,
    /// materials' tables and evaluators, lights), adding up to the whole load.
    pub setup: SetupTimes,
}

/// A scene ready to render: Embree geometry plus what the integrator shades with.
pub struct RenderScene {
    pub trace: TraceScene,
    /// Material index per Embree geometry id.
    pub geometry_material: Vec<usize>,
    pub materials: Vec<Material>,
    /// `materials` as seen after a bounce, where rays carry no differentials: glint
    /// materials replaced by their smooth baseline ([`Material::smooth_baseline`]).
    pub secondary_materials: Vec<Material>,
    /// Per material, the widths of a glint material's reflected lobe (`None` for the other
    /// materials), which choose how its P-NDF lobe meets each light.
    pub reflected_lobes: Vec<Option<ReflectedLobe>>,
    /// The scene's lights, in order. Every emitter is also traced geometry (see
    /// [`Self::geometry_light`]).
    pub lights: Vec<Light>,
    /// Light index (into [`Self::lights`]) per Embree geometry id, `None` for geometry that
    /// does not emit.
    pub geometry_light: Vec<Option<usize>>,
    /// Index of the environment light, whose `le` rays that miss everything see.
    pub environment: Option<usize>,
    /// Radiance of rays that miss everything when there is no environment light.
    pub background: DVec3,
}

impl RenderScene {
    /// Radiance seen by a ray travelling along unit `d` that hits nothing: the environment
    /// light's `le(d)` if the scene has one, else the background.
    pub fn escaped(&self, d: DVec3) -> DVec3 {
        match self.environment {
            Some(k) => self.lights[k].le(d),
            None => self.background,
        }
    }

    /// Material `index` as shaded after a bounce (see [`Self::secondary_materials`]).
    pub fn secondary_material(&self, index: usize) -> &Material {
        &self.secondary_materials[index]
    }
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

    /// Whether every glint material's pixel half vector turns across its footprint (`true`,
    /// the default) or is held constant over it (Yan et al. 2014's model).
    pub fn set_half_vector_turns(&mut self, turns: bool) {
        for m in &mut self.materials {
            if let Material::Glint(g) = m {
                g.half_vector_turns = turns;
            }
        }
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

    /// Builds the Embree scene. Rectangle lights add their two triangles (material: black
    /// diffuse, appended to the materials); a mesh light marks its object's geometry as
    /// emitting. Refused: more than one environment light, a mesh light naming an object
    /// that does not exist.
    pub fn build(&self, device: &Device) -> Result<RenderScene, String> {
        let mut builder = device.scene_builder();
        let mut geometry_material = Vec::new();
        let mut object_geometry = Vec::new();
        let mut materials = self.materials.clone();
        let set = |table: &mut Vec<usize>, id: usize, m: usize| {
            if table.len() <= id {
                table.resize(id + 1, 0);
            }
            table[id] = m;
        };
        for obj in &self.objects {
            let mesh = obj
                .mesh
                .try_clone()
                .map_err(|e| format!("object '{}': {e}", obj.name))?;
            let id = builder
                .add_mesh(mesh)
                .map_err(|e| format!("object '{}': {e}", obj.name))?;
            set(&mut geometry_material, id as usize, obj.material);
            object_geometry.push(id as usize);
        }
        let mut geometry_light = vec![None; geometry_material.len()];
        let mark = |table: &mut Vec<Option<usize>>, id: usize, k: usize| {
            if table.len() <= id {
                table.resize(id + 1, None);
            }
            table[id] = Some(k);
        };
        let mut environment = None;
        let mut black = None;
        for (k, light) in self.lights.iter().enumerate() {
            match light {
                Light::Environment(_) => {
                    if let Some(first) = environment {
                        return Err(format!(
                            "lights[{k}]: a scene has at most one environment light \
                             (lights[{first}] is one)"
                        ));
                    }
                    environment = Some(k);
                }
                Light::Rectangle(r) => {
                    let m = *black.get_or_insert_with(|| {
                        materials.push(Material::Diffuse(DVec3::ZERO));
                        materials.len() - 1
                    });
                    let corners = r.corners().map(|c| c.as_vec3());
                    let mesh = TriangleMesh {
                        positions: corners.to_vec(),
                        indices: vec![[0, 1, 2], [0, 2, 3]],
                        uvs: None,
                        normals: Some(vec![r.normal().as_vec3(); 4]),
                    };
                    let id = builder
                        .add_mesh(mesh)
                        .map_err(|e| format!("lights[{k}] (rectangle): {e}"))?
                        as usize;
                    set(&mut geometry_material, id, m);
                    mark(&mut geometry_light, id, k);
                }
                Light::Mesh(m) => {
                    let id = *object_geometry.get(m.object).ok_or_else(|| {
                        format!(
                            "lights[{k}]: the emitting mesh names object {} of {}",
                            m.object,
                            self.objects.len()
                        )
                    })?;
                    mark(&mut geometry_light, id, k);
                }
                _ => {}
            }
        }
        geometry_light.resize(geometry_material.len(), None);
        let trace = builder
            .build()
            .map_err(|e| format!("building the scene: {e}"))?;
        let secondary_materials = materials.iter().map(Material::smooth_baseline).collect();
        let reflected_lobes = materials
            .iter()
            .map(|m| match m {
                Material::Glint(g) => Some(g.reflected_lobe()),
                _ => None,
            })
            .collect();
        Ok(RenderScene {
            trace,
            geometry_material,
            materials,
            secondary_materials,
            reflected_lobes,
            lights: self.lights.clone(),
            geometry_light,
            environment,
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
