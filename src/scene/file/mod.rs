//! The TOML scene file (documented in `docs/scene-format.md`), one module per section.
//!
//! Parsing is two-stage: serde reads the file into the `*File` structs of each section's
//! module (syntax and type errors come with toml's line and column), then each section's
//! parser checks references and loads assets, naming the file, line and field of anything
//! wrong. Paths are relative to the scene file.

mod animation;
mod camera;
mod film;
mod light;
mod material;
mod object;
mod source;
mod values;

use super::animation::Animation;
use super::{Integrator, SceneDesc};
use crate::limits::MAX_SCENE_BYTES;
use crate::ndf::Method;
use serde::Deserialize;
pub(crate) use source::read_regular_file;
use source::{line_of, toml_message, Depth, Source};
use std::collections::BTreeMap;
use std::path::Path;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    camera: camera::CameraFile,
    #[serde(default)]
    film: film::FilmFile,
    #[serde(default)]
    materials: BTreeMap<String, Spanned<material::MaterialFile>>,
    #[serde(default)]
    objects: Vec<Spanned<object::ObjectFile>>,
    #[serde(default)]
    lights: Vec<Spanned<light::LightFile>>,
    #[serde(default)]
    integrator: IntegratorFile,
    animation: Option<Spanned<animation::AnimationFile>>,
}

/// `[integrator]`.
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
    let start = std::time::Instant::now();
    let text = read_regular_file(path, MAX_SCENE_BYTES, "scene")?;
    let base = path.parent().unwrap_or(Path::new("."));
    let (mut desc, animation) = parse_scene(&text, base, method, Depth::Build)
        .map_err(|e| format!("{}:{e}", path.display()))?;
    desc.setup.close(SCENE_STAGE, start);
    Ok((desc, animation))
}

/// The setup stage of reading, parsing and checking the TOML (what the other stages leave).
const SCENE_STAGE: &str = "scene file (TOML)";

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

/// Parses scene text section by section, in the order their checks report errors; the
/// scene's setup stages add up to the parse.
fn parse_scene(
    text: &str,
    base: &Path,
    method: Option<Method>,
    depth: Depth,
) -> Result<(SceneDesc, Option<Animation>), String> {
    let start = std::time::Instant::now();
    let spec: FileSpec = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start));
        let msg = toml_message(&e, text);
        match line {
            Some(l) => format!("{l}: {msg}"),
            None => format!(" {msg}"),
        }
    })?;
    let src = Source { text, base, depth };
    let film = film::film_spec(&spec.film)?;
    let camera = camera::camera_spec(&spec.camera, &film)?;
    let integrator = Integrator::from_name(&spec.integrator.kind, spec.integrator.max_depth)
        .map_err(|e| format!(" [integrator]: {e}"))?;
    let mut materials = material::build_materials(&spec.materials, &src, method)?;
    let mut setup = std::mem::take(&mut materials.setup);
    let (objects, emitters) =
        object::build_objects(&spec.objects, &mut materials, &src, &mut setup)?;
    let background = spec.film.background.is_some();
    let lights = light::build_lights(&spec.lights, background, emitters, &src, &mut setup)?;
    let animation = match &spec.animation {
        Some(a) => Some(animation::parse_animation(
            a,
            &lights[..spec.lights.len()],
            &src,
        )?),
        None => None,
    };
    setup.close(SCENE_STAGE, start);
    let desc = SceneDesc {
        camera,
        film,
        integrator,
        objects,
        materials: materials.list,
        lights,
        setup,
    };
    Ok((desc, animation))
}
