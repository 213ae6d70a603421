//! The TOML scene file (documented in `docs/scene-format.md`).
//!
//! Parsing is two-stage: serde reads the file into the `*Spec` structs below (syntax and
//! type errors come with toml's line and column), then [`load`] checks references and
//! loads assets, naming the file, line and field of anything wrong. Paths are relative to
//! the scene file.

use super::animation::{Animation, Key};
use super::meshes;
use super::{reference_render, CameraSpec, FilmSpec, Integrator, Object, SceneDesc, SetupTimes};
use crate::bsdf::{
    ComplexIor, Distribution, GlintConductor, Material, Metal, Microfacet, SmoothConductor,
    UvTransform,
};
use crate::io::{image_size, load_normal_map, Encoding, NormalMapOptions};
use crate::lights::{Environment, EnvironmentMap, Light, MeshEmitter, Rectangle, Sky};
use crate::limits::{
    check_film, check_uv_transform, radiance, reflectance, rgb_in, within_coord_bound,
    MAX_ANGULAR_RADIUS_DEG, MAX_COORD, MAX_ENV_ROTATION_DEG, MAX_ENV_SCALE, MAX_FILTER_SIGMA,
    MAX_IOR, MAX_KEYS, MAX_PROCEDURAL_SIZE, MAX_RADIANCE, MAX_ROUGHNESS, MAX_SCENE_BYTES,
    MAX_SCENE_MESH_BYTES, MAX_SCENE_TEXELS, MAX_SCENE_TRIANGLES, MAX_SEGMENTS, MAX_SUBDIV,
    MAX_TILING, MAX_TOLERANCE, MIN_ROUGHNESS, MIN_TOLERANCE, SUN_RADIUS_DEG,
};
use crate::ndf::procedural::{self, SurfaceKind};
use crate::ndf::{Addressing, Method, MethodOptions, NormalMap, PndfConfig};
use crate::text::{num, nums};
use crate::trace::TriangleMesh;
use glam::{DMat2, DMat3, DVec2, DVec3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    camera: CameraFile,
    #[serde(default)]
    film: FilmFile,
    #[serde(default)]
    materials: BTreeMap<String, Spanned<MaterialFile>>,
    #[serde(default)]
    objects: Vec<Spanned<ObjectFile>>,
    #[serde(default)]
    lights: Vec<Spanned<LightFile>>,
    #[serde(default)]
    integrator: IntegratorFile,
    animation: Option<Spanned<AnimationFile>>,
}

/// `[animation]`: see [`crate::scene::animation`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AnimationFile {
    frames: u32,
    #[serde(default)]
    keys: Vec<Spanned<KeyFile>>,
}

/// `[[animation.keys]]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyFile {
    frame: u32,
    camera_position: Option<[f64; 3]>,
    camera_look_at: Option<[f64; 3]>,
    light: Option<usize>,
    light_position: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct IntegratorFile {
    #[serde(rename = "type", default = "default_integrator")]
    kind: String,
    max_depth: Option<u32>,
}

impl Default for IntegratorFile {
    fn default() -> Self {
        IntegratorFile {
            kind: default_integrator(),
            max_depth: None,
        }
    }
}

fn default_integrator() -> String {
    "direct".into()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    position: [f64; 3],
    look_at: [f64; 3],
    #[serde(default = "default_up")]
    up: [f64; 3],
    #[serde(default = "default_fov")]
    fov: f64,
    #[serde(default)]
    aperture: f64,
    #[serde(default = "default_one")]
    focus_distance: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct FilmFile {
    width: usize,
    height: usize,
    filter_sigma: f64,
    spp: u32,
    background: Option<[f64; 3]>,
}

impl Default for FilmFile {
    fn default() -> Self {
        FilmFile {
            width: 800,
            height: 600,
            filter_sigma: 0.5,
            spp: 1,
            background: None,
        }
    }
}

/// A number or an `[x, y, z]` triple.
#[derive(Deserialize, Clone, Copy)]
#[serde(untagged)]
enum Vec3OrScalar {
    Scalar(f64),
    Vec([f64; 3]),
}

impl Vec3OrScalar {
    fn vec(self) -> DVec3 {
        match self {
            Vec3OrScalar::Scalar(s) => DVec3::splat(s),
            Vec3OrScalar::Vec(v) => DVec3::from_array(v),
        }
    }
}

/// A number or a `[u, v]` pair.
#[derive(Deserialize, Clone, Copy)]
#[serde(untagged)]
enum Vec2OrScalar {
    Scalar(f64),
    Vec([f64; 2]),
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
enum MaterialFile {
    Glint {
        #[serde(flatten)]
        metal: MetalFile,
        normal_map: Option<String>,
        procedural: Option<ProceduralFile>,
        #[serde(default = "default_encoding")]
        encoding: String,
        #[serde(default)]
        flip_y: bool,
        #[serde(default = "default_tiling")]
        tiling: Vec2OrScalar,
        /// Rows `[a, b, c]`, `[d, e, f]` of the affine map of `(u, 1 − v)`, before `tiling`.
        uv_transform: Option<Box<[[f64; 3]; 2]>>,
        #[serde(default = "default_sigma_r")]
        sigma_r: f64,
        #[serde(default = "default_method")]
        method: String,
        tolerance: Option<f64>,
        lod_threshold: Option<f64>,
        wu25_lod_threshold: Option<f64>,
        #[serde(default)]
        prefilter: bool,
        #[serde(default = "default_subdivision")]
        subdivision: u32,
        #[serde(default = "default_true")]
        shadowing: bool,
        #[serde(default)]
        base: [f64; 3],
    },
    Smooth {
        #[serde(flatten)]
        metal: MetalFile,
        roughness: f64,
        #[serde(default = "default_distribution")]
        distribution: String,
        #[serde(default)]
        base: [f64; 3],
    },
    Diffuse {
        albedo: Vec3OrScalar,
    },
}

/// `metal = "gold"` or `eta = [..], k = [..]`.
#[derive(Deserialize)]
struct MetalFile {
    metal: Option<String>,
    eta: Option<[f64; 3]>,
    k: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProceduralFile {
    kind: String,
    #[serde(default = "default_map_size")]
    size: usize,
    #[serde(default)]
    seed: u64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectFile {
    mesh: Spanned<String>,
    /// Optional only for an emitter (which is black diffuse without one) and for an OBJ
    /// whose every `usemtl` name `materials` maps.
    material: Option<Spanned<String>>,
    /// An OBJ's `usemtl` names → material keys (faces of other names take `material`).
    materials: Option<Spanned<BTreeMap<String, Spanned<String>>>>,
    emission: Option<Vec3OrScalar>,
    #[serde(default)]
    translate: [f64; 3],
    #[serde(default)]
    rotate: [f64; 3],
    #[serde(default = "default_scale")]
    scale: Vec3OrScalar,
    #[serde(default = "default_segments")]
    segments: u32,
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
enum LightFile {
    Point {
        position: [f64; 3],
        intensity: Vec3OrScalar,
    },
    Directional {
        direction: [f64; 3],
        irradiance: Vec3OrScalar,
        #[serde(default)]
        angular_radius: f64,
    },
    Sphere {
        center: [f64; 3],
        radius: f64,
        intensity: Vec3OrScalar,
    },
    Constant {
        radiance: Vec3OrScalar,
    },
    Envmap {
        file: String,
        #[serde(default = "default_one")]
        scale: f64,
        #[serde(default = "default_rotation")]
        rotation: Vec3OrScalar,
    },
    Sky {
        #[serde(default = "default_zenith")]
        zenith: Vec3OrScalar,
        #[serde(default = "default_horizon")]
        horizon: Vec3OrScalar,
        #[serde(default = "default_ground")]
        ground: Vec3OrScalar,
        #[serde(default = "default_sun_direction")]
        sun_direction: [f64; 3],
        #[serde(default = "default_sun_radius")]
        sun_radius: f64,
        #[serde(default = "default_sun_radiance")]
        sun_radiance: Vec3OrScalar,
    },
    Rectangle {
        center: [f64; 3],
        edge_u: [f64; 3],
        edge_v: [f64; 3],
        radiance: Vec3OrScalar,
        #[serde(default)]
        two_sided: bool,
    },
}

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f64 {
    40.0
}
fn default_one() -> f64 {
    1.0
}
fn default_encoding() -> String {
    "auto".into()
}
fn default_tiling() -> Vec2OrScalar {
    Vec2OrScalar::Scalar(1.0)
}
fn default_sigma_r() -> f64 {
    0.01
}
fn default_method() -> String {
    GlintConductor::DEFAULT_METHOD.to_string()
}
fn default_subdivision() -> u32 {
    4
}
fn default_true() -> bool {
    true
}
fn default_distribution() -> String {
    "beckmann".into()
}
fn default_map_size() -> usize {
    512
}
fn default_scale() -> Vec3OrScalar {
    Vec3OrScalar::Scalar(1.0)
}
fn default_segments() -> u32 {
    96
}
fn default_rotation() -> Vec3OrScalar {
    Vec3OrScalar::Scalar(0.0)
}
fn default_zenith() -> Vec3OrScalar {
    Vec3OrScalar::Vec([0.15, 0.3, 0.8])
}
fn default_horizon() -> Vec3OrScalar {
    Vec3OrScalar::Vec([0.8, 0.85, 0.9])
}
fn default_ground() -> Vec3OrScalar {
    Vec3OrScalar::Vec([0.2, 0.18, 0.15])
}
fn default_sun_direction() -> [f64; 3] {
    [0.5, 0.6, 0.3]
}
fn default_sun_radius() -> f64 {
    1.0
}
fn default_sun_radiance() -> Vec3OrScalar {
    Vec3OrScalar::Scalar(0.0)
}

/// Reads a file of at most `max` bytes as UTF-8, refusing anything but a regular file (a
/// FIFO or device would block or never end). `what` names it in errors.
pub(crate) fn read_regular_file(path: &Path, max: u64, what: &str) -> Result<String, String> {
    use std::io::Read;
    let fail = |m: String| format!("cannot read {what} '{}': {m}", path.display());
    let meta = std::fs::metadata(path).map_err(|e| fail(e.to_string()))?;
    if !meta.is_file() {
        return Err(fail("it is not a regular file".into()));
    }
    if meta.len() > max {
        return Err(fail(format!(
            "it is {} bytes, more than the {max} allowed",
            meta.len()
        )));
    }
    let mut text = String::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(max + 1).read_to_string(&mut text))
        .map_err(|e| fail(e.to_string()))?;
    if text.len() as u64 > max {
        return Err(fail(format!("it grew past the {max} bytes allowed")));
    }
    Ok(text)
}

/// What a toml error says about `text`: its message or, where toml gives none (as for a
/// stray carriage return or a missing value), the column and what stands there.
fn toml_message(e: &toml::de::Error, text: &str) -> String {
    let msg = e.message().trim();
    if !msg.is_empty() {
        return msg.to_string();
    }
    let Some(at) = e.span().map(|s| s.start.min(text.len())) else {
        return "invalid TOML syntax".to_string();
    };
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let column = text[line_start..at].chars().count() + 1;
    let found = match text[at..].chars().next() {
        None => "the file ends where a value or key is expected".to_string(),
        Some('\r') => "a carriage return (\\r) not followed by a newline".to_string(),
        Some(c) => format!("unexpected {c:?}"),
    };
    format!("invalid TOML syntax at column {column}: {found}")
}

/// The 1-based line of byte offset `pos` in `text`.
fn line_of(text: &str, pos: usize) -> usize {
    text[..pos.min(text.len())].matches('\n').count() + 1
}

/// Reads and checks a scene file; every error names the file and, where it can, the line.
pub fn load(path: &Path) -> Result<SceneDesc, String> {
    load_with_method(path, None)
}

/// [`load`], with every glint material built with `method` instead of its own when given
/// (so each evaluator is built once, for the method that renders).
pub fn load_with_method(path: &Path, method: Option<Method>) -> Result<SceneDesc, String> {
    load_animated(path, method).map(|(desc, _)| desc)
}

/// [`load_with_method`], with the file's `[animation]` when it has one.
pub fn load_animated(
    path: &Path,
    method: Option<Method>,
) -> Result<(SceneDesc, Option<Animation>), String> {
    let text = read_regular_file(path, MAX_SCENE_BYTES, "scene")?;
    let base = path.parent().unwrap_or(Path::new("."));
    parse_scene(&text, base, method, Depth::Build).map_err(|e| format!("{}:{e}", path.display()))
}

/// Parses scene text; relative asset paths are resolved against `base`. Errors start with
/// the line number (`"12: ..."`) when one is known.
pub fn parse(text: &str, base: &Path) -> Result<SceneDesc, String> {
    parse_with_method(text, base, None)
}

/// [`parse`], with every glint material's method replaced by `method` when given.
pub fn parse_with_method(
    text: &str,
    base: &Path,
    method: Option<Method>,
) -> Result<SceneDesc, String> {
    parse_scene(text, base, method, Depth::Build).map(|(desc, _)| desc)
}

/// Checks scene text as [`parse`] does — syntax, every key's range, references between
/// sections, the scene's totals (film, triangles, texels, OBJ bytes), that referenced files
/// are regular files and their image headers — without generating procedural maps, decoding
/// image pixels or reading OBJ files: bounded, small work for any input. Built-in meshes are
/// checked after their transform as when built, except that a sphere is checked through a
/// coarse sphere with the same extent along the axes, so one grazing the ±1e7 coordinate
/// bound between its vertices may pass here and fail to build. An OBJ file's content (its
/// UVs, its vertices after the transform) is only checked by [`parse`].
pub fn validate(text: &str, base: &Path) -> Result<(), String> {
    parse_scene(text, base, None, Depth::Validate).map(|_| ())
}

/// How far [`parse_scene`] goes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Depth {
    /// Everything: maps generated or loaded, meshes built.
    Build,
    /// Checks only: glint materials over a 1×1 stand-in map, OBJ files not read, spheres
    /// coarse (see [`validate`]).
    Validate,
}

/// Segments of the stand-in sphere [`Depth::Validate`] transforms: a multiple of 4, so its
/// vertices include the six axis points of the unit sphere, as every built sphere's do.
const VALIDATE_SPHERE_SEGMENTS: u32 = 8;

fn parse_scene(
    text: &str,
    base: &Path,
    method: Option<Method>,
    depth: Depth,
) -> Result<(SceneDesc, Option<Animation>), String> {
    let spec: FileSpec = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start));
        let msg = toml_message(&e, text);
        match line {
            Some(l) => format!("{l}: {msg}"),
            None => format!(" {msg}"),
        }
    })?;
    let at =
        |span: std::ops::Range<usize>, msg: String| format!("{}: {msg}", line_of(text, span.start));

    let c = &spec.camera;
    let camera = CameraSpec {
        position: DVec3::from_array(c.position),
        look_at: DVec3::from_array(c.look_at),
        up: DVec3::from_array(c.up),
        fov_deg: c.fov,
        aperture_radius: c.aperture,
        focus_distance: c.focus_distance,
    };
    let f = &spec.film;
    if !(f.filter_sigma > 0.0 && f.filter_sigma <= MAX_FILTER_SIGMA) {
        return Err(format!(
            " [film]: filter_sigma must be in (0, 1e3] pixels, got {}",
            num(f.filter_sigma)
        ));
    }
    check_film(f.width, f.height, f.spp).map_err(|e| format!(" [film]: {e}"))?;
    let film = FilmSpec {
        width: f.width,
        height: f.height,
        filter_sigma: f.filter_sigma,
        spp: f.spp,
        background: radiance(f.background.unwrap_or_default(), "[film] background")
            .map_err(|e| format!(" {e}"))?,
    };
    camera
        .camera(film.width, film.height)
        .map_err(|e| format!(" [camera] {}", e.strip_prefix("camera: ").unwrap_or(&e)))?;
    let integrator = Integrator::from_name(&spec.integrator.kind, spec.integrator.max_depth)
        .map_err(|e| format!(" [integrator]: {e}"))?;

    // Every map is counted before any is generated or loaded: procedural ones by their size,
    // files by their image header; a source several materials share (as the map cache keys
    // it: kind, size and seed; file, encoding and flip) counts once.
    let mut texels = 0usize;
    let mut generated = std::collections::HashSet::new();
    let mut loaded = std::collections::HashSet::new();
    for (name, m) in &spec.materials {
        let map_texels = match m.get_ref() {
            MaterialFile::Glint {
                procedural: Some(p),
                normal_map: None,
                ..
            } if generated.insert((&p.kind, p.size, p.seed)) => p.size.saturating_mul(p.size),
            MaterialFile::Glint {
                normal_map: Some(file),
                procedural: None,
                encoding,
                flip_y,
                ..
            } if loaded.insert((base.join(file), encoding, *flip_y)) => {
                let (w, h, _) = image_size(&base.join(file))
                    .map_err(|e| at(m.span(), format!("material '{name}': normal_map: {e}")))?;
                w.saturating_mul(h)
            }
            _ => 0,
        };
        texels = texels.saturating_add(map_texels);
        if texels > MAX_SCENE_TEXELS {
            return Err(at(
                m.span(),
                format!(
                    "material '{name}': the normal maps exceed {MAX_SCENE_TEXELS} texels together"
                ),
            ));
        }
    }
    let mut names = Vec::new();
    let mut materials = Vec::new();
    let mut maps = MapCache::default();
    let mut setup = SetupTimes::default();
    for (name, m) in &spec.materials {
        let start = std::time::Instant::now();
        let made = maps.times.0.len();
        let material = build_material(m.get_ref(), base, method, depth, &mut maps)
            .map_err(|e| at(m.span(), format!("material '{name}': {e}")))?;
        // The map this material made (if any) first, then the rest of its time.
        let mut own = start.elapsed().as_secs_f64();
        for (what, s) in &maps.times.0[made..] {
            own -= s;
            setup.push(what.clone(), *s);
        }
        if let Material::Glint(g) = &material {
            setup.push(format!("material '{name}' ({})", g.method), own.max(0.0));
        }
        names.push(name.clone());
        materials.push(material);
    }
    let glint_methods: Vec<(String, Method)> = names
        .iter()
        .zip(&materials)
        .filter_map(|(n, m)| match m {
            Material::Glint(g) => Some((format!("'{n}'"), g.method)),
            _ => None,
        })
        .collect();
    reference_render(&glint_methods).map_err(|e| format!(" {e}"))?;

    // OBJ files are sized, and built-in meshes counted, before any is read or built; OBJ
    // triangles are counted as they load.
    let mut obj_bytes = 0u64;
    for (i, o) in spec.objects.iter().enumerate() {
        let file = o.get_ref().mesh.get_ref();
        if matches!(file.as_str(), "plane" | "sphere" | "cube") {
            continue;
        }
        let bytes =
            meshes::mesh_file_size(&base.join(file)).map_err(|e| at(o.get_ref().mesh.span(), e))?;
        obj_bytes = obj_bytes.saturating_add(bytes);
        if obj_bytes > MAX_SCENE_MESH_BYTES {
            return Err(at(
                o.span(),
                format!(
                    "objects[{i}] ({file}): the mesh files (OBJ, PLY) exceed {MAX_SCENE_MESH_BYTES} \
                     bytes together"
                ),
            ));
        }
    }
    let mut triangles = 0usize;
    for (i, o) in spec.objects.iter().enumerate() {
        let o_ref = o.get_ref();
        if o_ref.segments > MAX_SEGMENTS {
            return Err(at(
                o.span(),
                format!(
                    "objects[{i}] ({}): segments must be at most {MAX_SEGMENTS}, got {}",
                    o_ref.mesh.get_ref(),
                    o_ref.segments
                ),
            ));
        }
        if o_ref.mesh.get_ref() == "sphere" {
            triangles += meshes::sphere_triangles(o_ref.segments);
            if triangles > MAX_SCENE_TRIANGLES {
                return Err(at(
                    o.span(),
                    format!(
                        "objects[{i}] (sphere): the objects exceed {MAX_SCENE_TRIANGLES} \
                         triangles together"
                    ),
                ));
            }
        }
    }
    let mut objects = Vec::new();
    let mut emitters = Vec::new();
    let mut black_material = None;
    for (i, o) in spec.objects.iter().enumerate() {
        let (span, o) = (o.span(), o.get_ref());
        let name = format!("objects[{i}] ({})", o.mesh.get_ref());
        let lookup = |mat: &Spanned<String>| {
            names
                .iter()
                .position(|n| n == mat.get_ref())
                .ok_or_else(|| {
                    at(
                        mat.span(),
                        format!(
                            "{name}: unknown material '{}' (defined: {})",
                            mat.get_ref(),
                            if names.is_empty() {
                                "none".to_string()
                            } else {
                                names.join(", ")
                            }
                        ),
                    )
                })
        };
        // usemtl name → material index.
        let mut by_usemtl: Vec<(&str, usize)> = Vec::new();
        if let Some(map) = &o.materials {
            let file = o.mesh.get_ref();
            if matches!(file.as_str(), "plane" | "sphere" | "cube")
                || meshes::is_ply(Path::new(file))
            {
                return Err(at(
                    map.span(),
                    format!(
                        "{name}: materials maps the usemtl names of an OBJ file; {file} has none"
                    ),
                ));
            }
            if o.emission.is_some() {
                return Err(at(
                    map.span(),
                    format!("{name}: an emitting object takes one material; not with materials"),
                ));
            }
            for (usemtl, mat) in map.get_ref() {
                by_usemtl.push((usemtl, lookup(mat)?));
            }
        }
        let material = match &o.material {
            Some(mat) => Some(lookup(mat)?),
            None if o.emission.is_some() => Some(*black_material.get_or_insert_with(|| {
                materials.push(Material::Diffuse(DVec3::ZERO));
                materials.len() - 1
            })),
            None if o.materials.is_some() => None,
            None => {
                return Err(at(
                    span.clone(),
                    format!("{name}: needs a material (only an emitter may omit it)"),
                ))
            }
        };
        let emission = o
            .emission
            .map(|e| radiance(e.vec().to_array(), "emission"))
            .transpose()
            .map_err(|e| at(span.clone(), format!("{name}: {e}")))?;
        // Checked above: without `materials` an object has a material.
        let one = |m: TriangleMesh| vec![(name.clone(), m, material.expect("a material"))];
        let parts: Vec<(String, TriangleMesh, usize)> = match (o.mesh.get_ref().as_str(), depth) {
            ("plane", _) => one(meshes::plane()),
            ("sphere", Depth::Build) => one(meshes::sphere(o.segments)),
            ("sphere", Depth::Validate) => one(meshes::sphere(VALIDATE_SPHERE_SEGMENTS)),
            ("cube", _) => one(meshes::cube()),
            (file, Depth::Build) => match &o.materials {
                Some(map) => {
                    let loaded = meshes::load_obj_parts(&base.join(file))
                        .map_err(|e| at(o.mesh.span(), e))?;
                    obj_parts(&name, loaded, &by_usemtl, material).map_err(|e| at(map.span(), e))?
                }
                None => {
                    one(meshes::load_mesh_file(&base.join(file))
                        .map_err(|e| at(o.mesh.span(), e))?)
                }
            },
            // Sized above; its content is only known by reading it.
            (_, Depth::Validate) => continue,
        };
        if o.mesh.get_ref() != "sphere" {
            let n: usize = parts.iter().map(|p| p.1.indices.len()).sum();
            triangles = triangles.saturating_add(n);
        }
        if triangles > MAX_SCENE_TRIANGLES {
            return Err(at(
                span,
                format!("{name}: the objects exceed {MAX_SCENE_TRIANGLES} triangles together"),
            ));
        }
        let scale = o.scale.vec();
        if scale.abs().min_element() == 0.0 || !scale.is_finite() {
            return Err(at(
                span,
                format!("{name}: scale must be finite and non-zero"),
            ));
        }
        let translate = DVec3::from_array(o.translate);
        if !within_coord_bound(translate) {
            return Err(at(
                span,
                format!(
                    "{name}: translate must be finite and within ±{:e}",
                    MAX_COORD
                ),
            ));
        }
        if !DVec3::from_array(o.rotate).is_finite() {
            return Err(at(span, format!("{name}: rotate must be finite")));
        }
        let t = meshes::transform_matrix(
            DVec3::from_array(o.translate),
            DVec3::from_array(o.rotate),
            scale,
        );
        for (name, mut m, material) in parts {
            if matches!(materials[material], Material::Glint(_)) && m.uvs.is_none() {
                return Err(at(
                    span.clone(),
                    format!("{name}: a glint material needs UVs, and the mesh has none"),
                ));
            }
            meshes::transform_mesh(&mut m, t);
            if let Some(p) = m
                .positions
                .iter()
                .find(|p| !within_coord_bound(p.as_dvec3()))
            {
                return Err(at(
                    span,
                    format!(
                        "{name}: vertex {p} (after scale, rotate, translate) is not finite or \
                         outside ±{:e} scene units",
                        MAX_COORD
                    ),
                ));
            }
            if let Some(radiance) = emission {
                let triangles = m
                    .indices
                    .iter()
                    .map(|t| t.map(|v| m.positions[v as usize].as_dvec3()))
                    .collect();
                let emitter = MeshEmitter::new(objects.len(), triangles, radiance)
                    .map_err(|e| at(span.clone(), format!("{name}: emission: {e}")))?;
                emitters.push(Light::Mesh(Arc::new(emitter)));
            }
            objects.push(Object {
                name,
                mesh: m,
                material,
            });
        }
    }
    if spec.objects.is_empty() {
        return Err(" the scene has no [[objects]]".into());
    }

    let mut lights = Vec::new();
    let mut environment = None;
    for (i, l) in spec.lights.iter().enumerate() {
        let light = build_light(l.get_ref(), base)
            .map_err(|e| at(l.span(), format!("lights[{i}]: {e}")))?;
        if let Light::Environment(_) = light {
            if let Some(first) = environment.replace(i) {
                return Err(at(
                    l.span(),
                    format!(
                        "lights[{i}]: a scene has at most one environment light \
                         (lights[{first}] is one)"
                    ),
                ));
            }
            if f.background.is_some() {
                return Err(at(
                    l.span(),
                    format!(
                        "lights[{i}]: [film] background and an environment light both say \
                         what rays that miss see; give one of them"
                    ),
                ));
            }
        }
        lights.push(light);
    }
    lights.extend(emitters);
    if lights.is_empty() {
        return Err(" the scene has no [[lights]] and no emitting object".into());
    }
    let animation = match &spec.animation {
        Some(a) => Some(parse_animation(a, &lights[..spec.lights.len()], &at)?),
        None => None,
    };
    let desc = SceneDesc {
        camera,
        film,
        integrator,
        objects,
        materials,
        lights,
        setup,
    };
    Ok((desc, animation))
}

/// An OBJ's parts ([`meshes::load_obj_parts`]) with their materials: a part's `usemtl` name
/// mapped by `by_usemtl` (an object's `materials`), else the object's `material`. Errors
/// name a `usemtl` name that neither gives a material, and a mapped name the file does not
/// use (a typo would otherwise go unnoticed).
fn obj_parts(
    name: &str,
    parts: Vec<meshes::ObjPart>,
    by_usemtl: &[(&str, usize)],
    material: Option<usize>,
) -> Result<Vec<(String, TriangleMesh, usize)>, String> {
    let used: Vec<&str> = parts.iter().filter_map(|p| p.usemtl.as_deref()).collect();
    if let Some((unused, _)) = by_usemtl.iter().find(|(u, _)| !used.contains(u)) {
        return Err(format!(
            "{name}: materials maps usemtl '{unused}', which the OBJ file does not use (it \
             uses: {})",
            if used.is_empty() {
                "no usemtl".to_string()
            } else {
                used.join(", ")
            }
        ));
    }
    parts
        .into_iter()
        .map(|p| {
            let mapped = p
                .usemtl
                .as_deref()
                .and_then(|u| by_usemtl.iter().find(|(n, _)| *n == u))
                .map(|&(_, m)| m);
            let label = match &p.usemtl {
                Some(u) => format!("{name} usemtl '{u}'"),
                None => format!("{name} faces before any usemtl"),
            };
            match mapped.or(material) {
                Some(m) => Ok((label, p.mesh, m)),
                None => Err(format!(
                    "{label}: materials does not map it and the object has no material for \
                     the faces it leaves out"
                )),
            }
        })
        .collect()
}

/// `[animation]` checked against the scene's `[[lights]]`; errors carry the key's line.
fn parse_animation(
    a: &Spanned<AnimationFile>,
    lights: &[Light],
    at: &dyn Fn(std::ops::Range<usize>, String) -> String,
) -> Result<Animation, String> {
    let mut keys = Vec::with_capacity(a.get_ref().keys.len().min(MAX_KEYS));
    for (i, k) in a.get_ref().keys.iter().enumerate() {
        let key = k.get_ref();
        let light = match (key.light, key.light_position) {
            (Some(l), Some(p)) => Some((l, DVec3::from_array(p))),
            (None, None) => None,
            _ => {
                return Err(at(
                    k.span(),
                    format!("animation.keys[{i}]: light and light_position go together"),
                ))
            }
        };
        keys.push(Key {
            frame: key.frame,
            camera_position: key.camera_position.map(DVec3::from_array),
            camera_look_at: key.camera_look_at.map(DVec3::from_array),
            light,
        });
        if keys.len() > MAX_KEYS {
            break;
        }
    }
    Animation::new(a.get_ref().frames, keys, lights).map_err(|e| {
        // Point at the key the message names, else at the table.
        let span = e
            .strip_prefix("keys[")
            .and_then(|r| r.split(']').next()?.parse::<usize>().ok())
            .and_then(|i| a.get_ref().keys.get(i))
            .map_or(a.span(), |k| k.span());
        at(span, format!("animation: {e}"))
    })
}

fn build_ior(m: &MetalFile) -> Result<ComplexIor, String> {
    match (&m.metal, m.eta, m.k) {
        (Some(name), None, None) => Ok(name.parse::<Metal>()?.ior()),
        (None, Some(eta), Some(k)) => Ok(ComplexIor {
            eta: rgb_in(eta, MAX_IOR, "eta")?,
            k: rgb_in(k, MAX_IOR, "k")?,
        }),
        (None, None, None) => Err("needs metal = \"<preset>\" or eta = [..] and k = [..]".into()),
        _ => Err("give either metal = \"<preset>\" or both eta and k, not a mix".into()),
    }
}

/// The normal maps a scene's materials have loaded or generated, by source: materials on
/// the same source share one map (and so what their methods derive from it).
#[derive(Default)]
struct MapCache {
    maps: Vec<(MapSource, Arc<NormalMap>)>,
    /// Per map made: what it is and the seconds it took.
    times: SetupTimes,
}

/// Where a material's normal map comes from.
#[derive(Clone, Debug, PartialEq)]
enum MapSource {
    File(std::path::PathBuf, Encoding, bool),
    Procedural(SurfaceKind, usize, u64),
}

impl MapCache {
    fn get(
        &mut self,
        source: MapSource,
        make: impl FnOnce() -> Result<NormalMap, String>,
    ) -> Result<Arc<NormalMap>, String> {
        if let Some((_, m)) = self.maps.iter().find(|(s, _)| *s == source) {
            return Ok(m.clone());
        }
        let start = std::time::Instant::now();
        let map = Arc::new(make()?);
        let what = match &source {
            MapSource::File(path, ..) => format!("map {} (loaded)", path.display()),
            MapSource::Procedural(kind, size, _) => {
                format!("map {kind} {size}² (generated)")
            }
        };
        self.times.push(what, start.elapsed().as_secs_f64());
        self.maps.push((source, map.clone()));
        Ok(map)
    }
}

/// Builds one material; `method_override` replaces a glint material's own method; maps come
/// from (and go to) `maps`.
fn build_material(
    m: &MaterialFile,
    base: &Path,
    method_override: Option<Method>,
    depth: Depth,
    maps: &mut MapCache,
) -> Result<Material, String> {
    match m {
        MaterialFile::Diffuse { albedo } => Ok(Material::Diffuse(reflectance(
            albedo.vec().to_array(),
            "albedo",
        )?)),
        MaterialFile::Smooth {
            metal,
            roughness,
            distribution,
            base: albedo,
        } => {
            if !(MIN_ROUGHNESS..=MAX_ROUGHNESS).contains(roughness) {
                return Err(format!(
                    "roughness must be in [{MIN_ROUGHNESS:e}, {MAX_ROUGHNESS}], got {}",
                    num(*roughness)
                ));
            }
            Ok(Material::Smooth(SmoothConductor {
                ior: build_ior(metal)?,
                microfacet: Microfacet {
                    distribution: distribution.parse::<Distribution>()?,
                    alpha: *roughness,
                },
                base: reflectance(*albedo, "base")?,
            }))
        }
        MaterialFile::Glint {
            metal,
            normal_map,
            procedural,
            encoding,
            flip_y,
            tiling,
            uv_transform,
            sigma_r,
            method,
            tolerance,
            lod_threshold,
            wu25_lod_threshold,
            prefilter,
            subdivision,
            shadowing,
            base: albedo,
        } => {
            if !(MIN_ROUGHNESS..1.0).contains(sigma_r) {
                return Err(format!(
                    "sigma_r must be in [{MIN_ROUGHNESS:e}, 1), got {}",
                    num(*sigma_r)
                ));
            }
            let map = match (normal_map, procedural) {
                (Some(p), None) => {
                    let encoding = parse_encoding(encoding)?;
                    let path = base.join(p);
                    match depth {
                        Depth::Build => maps
                            .get(MapSource::File(path.clone(), encoding, *flip_y), || {
                                load_map_file(&path, encoding, *flip_y)
                            })?,
                        Depth::Validate => Arc::new(stand_in_map()),
                    }
                }
                (None, Some(p)) => {
                    let kind: SurfaceKind = p.kind.parse()?;
                    if p.size == 0 || p.size > MAX_PROCEDURAL_SIZE {
                        return Err(format!(
                            "procedural size must be in 1..=8192, got {}",
                            p.size
                        ));
                    }
                    match depth {
                        Depth::Build => maps
                            .get(MapSource::Procedural(kind, p.size, p.seed), || {
                                Ok(procedural::generate(kind, p.size, p.size, p.seed))
                            })?,
                        Depth::Validate => Arc::new(stand_in_map()),
                    }
                }
                _ => {
                    return Err(
                        "needs exactly one of normal_map = \"file\" or procedural = {..}".into(),
                    )
                }
            };
            let tiling = match *tiling {
                Vec2OrScalar::Scalar(s) => DVec2::splat(s),
                Vec2OrScalar::Vec(v) => DVec2::from_array(v),
            };
            if !(tiling.is_finite()
                && tiling.min_element() > 0.0
                && tiling.max_element() <= MAX_TILING)
            {
                return Err(format!(
                    "tiling must be in (0, {MAX_TILING:e}], got {}",
                    nums(&tiling.to_array())
                ));
            }
            if *subdivision == 0 || *subdivision as usize > MAX_SUBDIV {
                return Err(format!(
                    "subdivision must be in 1..={MAX_SUBDIV}, got {subdivision}"
                ));
            }
            // The file's own method is checked even when overridden.
            let own: Method = method.parse()?;
            let method = method_override.unwrap_or(own);
            if let Some(t) = tolerance {
                if !(*t > MIN_TOLERANCE && *t < MAX_TOLERANCE) {
                    return Err(format!("tolerance must be in (0.001, 1), got {}", num(*t)));
                }
            }
            if let Some(t) = lod_threshold {
                if !(t.is_finite() && *t >= 0.0) {
                    return Err(format!(
                        "lod threshold must be finite and >= 0, got {}",
                        num(*t)
                    ));
                }
            }
            if let Some(t) = wu25_lod_threshold {
                if !(t.is_finite() && *t >= 0.0) {
                    return Err(format!(
                        "wu25_lod_threshold must be finite and >= 0, got {t}"
                    ));
                }
            }
            let defaults = MethodOptions::default();
            let options = MethodOptions {
                config: PndfConfig {
                    subdiv: *subdivision,
                    ..PndfConfig::default()
                },
                tolerance: tolerance.unwrap_or(defaults.tolerance),
                lod_threshold: lod_threshold.unwrap_or(defaults.lod_threshold),
                wu25_lod_threshold: wu25_lod_threshold.unwrap_or(defaults.wu25_lod_threshold),
                prefilter: *prefilter,
                ..defaults
            };
            let ior = build_ior(metal)?;
            let base = reflectance(*albedo, "base")?;
            let mut transform = UvTransform::IDENTITY;
            if let Some(&[[a, b, c], [d, e, f]]) = uv_transform.as_deref() {
                transform = UvTransform {
                    linear: DMat2::from_cols(DVec2::new(a, d), DVec2::new(b, e)),
                    offset: DVec2::new(c, f),
                };
                check_uv_transform(&transform).map_err(|e| format!("uv_transform: {e}"))?;
            }
            let mut g = GlintConductor::new(ior, map, *sigma_r, method, &options)?;
            g.uv_transform = transform.then(&UvTransform::tiling(tiling));
            g.base = base;
            if !shadowing {
                g.shadowing = None;
            }
            Ok(Material::Glint(g))
        }
    }
}

/// The 1×1 flat map glint materials are checked over by [`validate`].
fn stand_in_map() -> NormalMap {
    NormalMap::from_normals(1, 1, &[[0.0, 0.0, 1.0]], Addressing::Wrap)
        .expect("a 1×1 flat map is valid")
}

/// The `encoding` key's value.
fn parse_encoding(encoding: &str) -> Result<Encoding, String> {
    match encoding {
        "auto" => Ok(Encoding::Auto),
        "unorm" => Ok(Encoding::Unorm),
        "signed" => Ok(Encoding::Signed),
        _ => Err(format!(
            "unknown encoding '{encoding}' (auto, unorm, signed)"
        )),
    }
}

/// Loads a normal-map image file with the scene's `encoding` and `flip_y`.
fn load_map_file(path: &Path, encoding: Encoding, flip_y: bool) -> Result<NormalMap, String> {
    let options = NormalMapOptions {
        encoding,
        flip_y,
        addressing: Addressing::Wrap,
    };
    load_normal_map(path, &options).map_err(|e| format!("normal_map: {e}"))
}

fn build_light(l: &LightFile, base: &Path) -> Result<Light, String> {
    let pos = |v: [f64; 3], what: &str| {
        let v = DVec3::from_array(v);
        if within_coord_bound(v) {
            Ok(v)
        } else {
            Err(format!(
                "{what} must be finite and within ±{:e} scene units, got {}",
                MAX_COORD,
                nums(&v.to_array())
            ))
        }
    };
    Ok(match l {
        LightFile::Point {
            position,
            intensity,
        } => Light::Point {
            position: pos(*position, "position")?,
            intensity: radiance(intensity.vec().to_array(), "intensity")?,
        },
        LightFile::Directional {
            direction,
            irradiance,
            angular_radius,
        } => {
            let d = DVec3::from_array(*direction).normalize_or_zero();
            if d == DVec3::ZERO || !d.is_finite() {
                return Err("direction must be a non-zero vector".into());
            }
            if !(*angular_radius >= 0.0 && *angular_radius < MAX_ANGULAR_RADIUS_DEG) {
                return Err(format!(
                    "angular_radius must be in [0, 90) degrees, got {}",
                    num(*angular_radius)
                ));
            }
            Light::Directional {
                direction: d,
                irradiance: radiance(irradiance.vec().to_array(), "irradiance")?,
                angular_radius: angular_radius.to_radians(),
            }
        }
        LightFile::Sphere {
            center,
            radius,
            intensity,
        } => {
            if !(*radius > 0.0 && *radius <= MAX_COORD) {
                return Err(format!(
                    "radius must be in (0, {:e}], got {}",
                    MAX_COORD,
                    num(*radius)
                ));
            }
            Light::Sphere {
                center: pos(*center, "center")?,
                radius: *radius,
                intensity: radiance(intensity.vec().to_array(), "intensity")?,
            }
        }
        LightFile::Constant { radiance: l } => {
            Light::Environment(Arc::new(Environment::Constant {
                radiance: radiance(l.vec().to_array(), "radiance")?,
            }))
        }
        LightFile::Envmap {
            file,
            scale,
            rotation,
        } => {
            if !(*scale >= 0.0 && *scale <= MAX_ENV_SCALE) {
                return Err(format!(
                    "scale must be in [0, {MAX_ENV_SCALE:e}], got {}",
                    num(*scale)
                ));
            }
            let rotation = match *rotation {
                Vec3OrScalar::Scalar(y) => DVec3::new(0.0, y, 0.0),
                Vec3OrScalar::Vec(v) => DVec3::from_array(v),
            };
            if !(rotation.is_finite() && rotation.abs().max_element() <= MAX_ENV_ROTATION_DEG) {
                return Err(format!(
                    "rotation must be degrees in [-360, 360], got {}",
                    nums(&rotation.to_array())
                ));
            }
            let to_world = DMat3::from_rotation_z(rotation.z.to_radians())
                * DMat3::from_rotation_y(rotation.y.to_radians())
                * DMat3::from_rotation_x(rotation.x.to_radians());
            let (w, h, pixels) = crate::io::load_environment_map(&base.join(file))
                .map_err(|e| format!("file: {e}"))?;
            let pixels = pixels.into_iter().map(|p| p.as_dvec3()).collect();
            let map = EnvironmentMap::new(w, h, pixels, *scale, to_world)
                .map_err(|e| format!("file '{file}': {e}"))?;
            if map.max_radiance() > MAX_RADIANCE {
                return Err(format!(
                    "file '{file}': radiance times scale exceeds {MAX_RADIANCE:e}"
                ));
            }
            Light::Environment(Arc::new(Environment::Map(map)))
        }
        LightFile::Sky {
            zenith,
            horizon,
            ground,
            sun_direction,
            sun_radius,
            sun_radiance,
        } => {
            let d = DVec3::from_array(*sun_direction).normalize_or_zero();
            if d == DVec3::ZERO || !d.is_finite() {
                return Err("sun_direction must be a non-zero vector".into());
            }
            if !SUN_RADIUS_DEG.contains(sun_radius) {
                return Err(format!(
                    "sun_radius must be in [{}, {}] degrees, got {}",
                    num(*sun_radius),
                    SUN_RADIUS_DEG.start(),
                    SUN_RADIUS_DEG.end()
                ));
            }
            let sky = Sky {
                zenith: radiance(zenith.vec().to_array(), "zenith")?,
                horizon: radiance(horizon.vec().to_array(), "horizon")?,
                ground: radiance(ground.vec().to_array(), "ground")?,
                sun_direction: d,
                sun_radius: sun_radius.to_radians(),
                sun_radiance: radiance(sun_radiance.vec().to_array(), "sun_radiance")?,
            };
            Light::Environment(Arc::new(Environment::Map(EnvironmentMap::sky(&sky)?)))
        }
        LightFile::Rectangle {
            center,
            edge_u,
            edge_v,
            radiance: l,
            two_sided,
        } => {
            let (eu, ev) = (pos(*edge_u, "edge_u")?, pos(*edge_v, "edge_v")?);
            let rect = Rectangle {
                center: pos(*center, "center")?,
                edge_u: eu,
                edge_v: ev,
                radiance: radiance(l.vec().to_array(), "radiance")?,
                two_sided: *two_sided,
            };
            // Degenerate: the edges parallel (or one of them zero) to f64 precision.
            if rect.area() <= 1e-12 * eu.length() * ev.length() {
                return Err(format!(
                    "edge_u {eu} and edge_v {ev} must span a non-degenerate rectangle"
                ));
            }
            for c in rect.corners() {
                pos(c.to_array(), "corner (center ± edges / 2)")?;
            }
            Light::Rectangle(rect)
        }
    })
}
