//! Mitsuba 2 and 3 XML scenes (`<scene version="2.x|3.x">`), the subset and mapping listed
//! in `docs/mitsuba-import.md`: this module holds the entry points, the importer, a plugin's
//! parameters (`Props`) and the scene and integrator elements; `xml` reads elements,
//! values, `$name`s, references and transforms; one module per plugin kind builds the rest
//! (`sensor`: sensor, film, filter, sampler; `shape`; `emitter`; `bsdf`).
//!
//! The file is parsed with `roxmltree` (no DTDs, so no entity expansion), `$name`
//! parameters are substituted from `<default>` elements and `-D name=value`, and every
//! plugin's parameters are read through [`Props`], which remembers which were used. Each
//! parameter of a supported plugin is used, warned about (it changes how the image is
//! computed or stored, not what it converges to: a warning, an error with `strict`) or
//! refused (it would change the expected image: an error naming the element, its line and
//! why); one left unread is not a Mitsuba parameter, an error too. Work is bounded as for
//! TOML scenes (the scene file's size, its XML node count, mesh file bytes, triangles and
//! normal-map texels).
//!
//! UVs: Mitsuba's textures put `v = 0` on the image's top row, ours put `v = 1` there
//! (texel row `(1 − v)·H`), so built-in shapes' and PLY UVs get `v → 1 − v`; an OBJ's `vt`
//! is already flipped by Mitsuba's default `flip_tex_coords = true`, matching ours.

mod bsdf;
mod emitter;
mod sensor;
mod shape;
mod xml;

use super::loaded::{LoadOptions, Loaded};
use crate::bsdf::Material;
use crate::integrators::path::ROULETTE_FROM_VERTEX;
use crate::lights::{Light, MeshEmitter};
use crate::limits::{MAX_DEPTH, MAX_SCENE_BYTES, MAX_XML_NODES};
use crate::ndf::NormalMap;
use crate::scene::file::read_regular_file;
use crate::scene::{Integrator, Object, SceneDesc, SetupTimes, StageKind};
use glam::{DMat4, DVec3};
use roxmltree::{Document, Node, NodeId};
use std::cell::Cell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Longitude segments of a `sphere` (latitude: half as many): 256 gives 65 024 triangles.
pub const SPHERE_SEGMENTS: u32 = 256;
/// Segments of a `disk`.
pub const DISK_SEGMENTS: u32 = 256;
/// The roughness `α` a smooth `conductor` (a delta lobe in Mitsuba) gets here: the
/// renderer has no delta BSDF.
pub const MIRROR_ALPHA: f64 = 1e-3;

/// Linear sRGB of the equal-energy spectrum (CIE illuminant E at `Y = 1`): what Mitsuba 3's
/// RGB variants make of a uniform `<spectrum>` given to an emitter.
pub const EQUAL_ENERGY_SRGB: DVec3 = DVec3::new(1.20479, 0.948291, 0.908916);

/// Reads a Mitsuba XML scene file; errors start with `path:LINE:`.
pub fn load(path: &Path, options: &LoadOptions) -> Result<Loaded, String> {
    let start = std::time::Instant::now();
    let text = read_regular_file(path, MAX_SCENE_BYTES, "scene")?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut loaded = parse(&text, base, options).map_err(|e| format!("{}:{e}", path.display()))?;
    loaded.scene.setup.close(SCENE_STAGE, start);
    Ok(loaded)
}

/// The setup stage of reading, parsing and checking the XML (what the other stages leave).
const SCENE_STAGE: &str = "scene file (XML)";

/// Parses Mitsuba XML; relative file names resolve against `base`. Errors start with the
/// line (`"12: <bsdf type=\"dielectric\">: ..."`). The scene's setup stages add up to the
/// parse.
pub fn parse(text: &str, base: &Path, options: &LoadOptions) -> Result<Loaded, String> {
    let start = std::time::Instant::now();
    let mut loaded = parse_document(text, base, options)?;
    loaded.scene.setup.close(SCENE_STAGE, start);
    Ok(loaded)
}

fn parse_document(text: &str, base: &Path, options: &LoadOptions) -> Result<Loaded, String> {
    let parse_options = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: MAX_XML_NODES,
        ..Default::default()
    };
    let doc = Document::parse_with_options(text, parse_options).map_err(|e| {
        let p = e.pos();
        format!("{}: invalid XML at column {}: {e}", p.row, p.col)
    })?;
    let root = doc.root_element();
    let mut ctx = Importer {
        doc: &doc,
        params: HashMap::new(),
        ids: HashMap::new(),
        options,
        base,
        warnings: Vec::new(),
        filter_warning: None,
        triangles: 0,
        texels: 0,
        material_of: HashMap::new(),
        materials: Vec::new(),
        maps: HashMap::new(),
        setup: SetupTimes::default(),
    };
    if root.tag_name().name() != "scene" {
        return Err(ctx.error(root, "the root element must be <scene>"));
    }
    let version = root
        .attribute("version")
        .ok_or_else(|| ctx.error(root, "needs a version attribute (2.x or 3.x)"))?;
    let major = version.split('.').next().unwrap_or("");
    if major != "2" && major != "3" {
        return Err(ctx.error(
            root,
            &format!(
                "version {version} is not supported (2.x and 3.x are; Mitsuba 0.x scenes \
                 use other parameter names)"
            ),
        ));
    }
    ctx.collect_parameters(root)?;
    ctx.collect_ids(root)?;
    ctx.scene(root)
}

/// A parameter's value.
#[derive(Clone)]
enum Value<'a, 'i> {
    Float(f64),
    Int(i64),
    Bool(bool),
    Str(String),
    /// `<rgb>`.
    Color(DVec3),
    /// A uniform `<spectrum value="v">`: grey `v` as a reflectance, `v` times
    /// [`EQUAL_ENERGY_SRGB`] as an emitter's power (as Mitsuba 3's RGB modes do).
    Uniform(f64),
    /// `<point>` or `<vector>`.
    Vector(DVec3),
    Transform(DMat4),
    /// A nested or referenced plugin (texture, bsdf, ...).
    Object(Node<'a, 'i>),
}

struct Entry<'a, 'i> {
    name: String,
    value: Value<'a, 'i>,
    node: Node<'a, 'i>,
    used: Cell<bool>,
}

/// A plugin's parameters and unnamed nested plugins, each marked when read.
struct Props<'a, 'i> {
    node: Node<'a, 'i>,
    entries: Vec<Entry<'a, 'i>>,
    /// Unnamed nested plugins (`<bsdf>`, `<emitter>`, `<film>`, ...) and `<ref>`s to them.
    children: Vec<(Node<'a, 'i>, Cell<bool>)>,
}

struct Importer<'a, 'i, 'o> {
    doc: &'a Document<'i>,
    /// `$name` values: `<default>`s, overridden by `-D`.
    params: HashMap<String, String>,
    ids: HashMap<String, Node<'a, 'i>>,
    options: &'o LoadOptions,
    base: &'o Path,
    warnings: Vec<String>,
    /// The warning that the film's `rfilter` is approximated by a Gaussian, given once the
    /// integrator is known (`glints_path` replaces the filter by its footprint).
    filter_warning: Option<String>,
    triangles: usize,
    texels: usize,
    /// Material index per BSDF element already built (shared through `<ref>`).
    material_of: HashMap<NodeId, usize>,
    materials: Vec<Material>,
    /// Normal maps loaded, by file: BSDFs on one file share one map (and what methods derive
    /// from it).
    maps: HashMap<PathBuf, Arc<NormalMap>>,
    /// Seconds per mesh, map, material with tables or evaluators, environment map and
    /// emitting shape.
    setup: SetupTimes,
}

impl<'a, 'i> Importer<'a, 'i, '_> {
    fn line(&self, node: Node) -> u32 {
        self.doc.text_pos_at(node.range().start).row
    }

    /// `'ID'` for an element with an id (or inside a BSDF with one: a `twosided`
    /// wrapper's), else `<tag type="..."> line N` (for setup stages).
    fn label(&self, node: Node) -> String {
        let id = node
            .ancestors()
            .take_while(|n| n == &node || n.tag_name().name() == "bsdf")
            .find_map(|n| n.attribute("id"));
        match id {
            Some(id) => format!("'{id}'"),
            None => format!(
                "<{} type=\"{}\"> line {}",
                node.tag_name().name(),
                node.attribute("type").unwrap_or(""),
                self.line(node)
            ),
        }
    }

    /// `"LINE: <tag type=\"..\" name=\"..\">: msg"`.
    fn error(&self, node: Node, msg: &str) -> String {
        let mut label = node.tag_name().name().to_string();
        for a in ["type", "name", "id"] {
            if let Some(v) = node.attribute(a) {
                label.push_str(&format!(" {a}=\"{v}\""));
            }
        }
        format!("{}: <{label}>: {msg}", self.line(node))
    }

    /// A parameter or element that changes how the image is computed or stored, not what it
    /// converges to: a warning, or with `strict` an error.
    fn warn(&mut self, node: Node, msg: &str) -> Result<(), String> {
        let m = self.error(node, msg);
        self.warn_with(m)
    }

    /// [`Self::warn`] with its message already located (`line: <element>: …`).
    fn warn_with(&mut self, m: String) -> Result<(), String> {
        if self.options.strict {
            Err(format!("{m} (refused by --strict; a warning without it)"))
        } else {
            self.warnings.push(m);
            Ok(())
        }
    }

    /// [`Self::warn`] for each of the parameters `names` that `props` has: `name` is
    /// ignored, `why`.
    fn warn_ignored(&mut self, props: &Props, names: &[&str], why: &str) -> Result<(), String> {
        for name in names {
            if let Some(e) = props.take(name) {
                self.warn(e.node, &format!("{name} is ignored: {why}"))?;
            }
        }
        Ok(())
    }

    /// Reads a boolean parameter that glints honours only at `supported`: absent or equal is
    /// fine; the other value is [`Self::warn`]ed with `why`.
    fn warn_unless(
        &mut self,
        props: &Props,
        name: &str,
        supported: bool,
        why: &str,
    ) -> Result<(), String> {
        if let Some(v) = props.bool(self, name)? {
            if v != supported {
                let node = props.node_of(name);
                self.warn(node, &format!("{name} = {v} is ignored: {why}"))?;
            }
        }
        Ok(())
    }

    fn scene(&mut self, root: Node<'a, 'i>) -> Result<Loaded, String> {
        self.size_meshes(root)?;
        let props = self.props(root)?;
        let mut sensor = None;
        let mut integrator = None;
        let mut objects = Vec::new();
        let mut lights = Vec::new();
        let mut emitters = Vec::new();
        for (c, used) in &props.children {
            let node = *c;
            let kind = node.attribute("type").unwrap_or("");
            match node.tag_name().name() {
                "sensor" => {
                    if sensor.is_some() {
                        return Err(self.error(node, "only one sensor is supported"));
                    }
                    sensor = Some(self.sensor(node)?);
                }
                "integrator" => integrator = Some(self.integrator(node)?),
                "shape" => {
                    let shape = self.shape(node)?;
                    if let Some(le) = shape.emission {
                        let start = std::time::Instant::now();
                        let triangles = shape
                            .mesh
                            .indices
                            .iter()
                            .map(|t| t.map(|v| shape.mesh.positions[v as usize].as_dvec3()))
                            .collect();
                        let emitter = MeshEmitter::new(objects.len(), triangles, le)
                            .map_err(|e| self.error(node, &format!("area emitter: {e}")))?;
                        emitters.push(Light::Mesh(Arc::new(emitter)));
                        self.setup.push(
                            StageKind::Lights,
                            format!("area emitter of {}", self.label(node)),
                            start.elapsed().as_secs_f64(),
                        );
                    }
                    objects.push(Object {
                        name: format!("<shape type=\"{kind}\"> line {}", self.line(node)),
                        mesh: shape.mesh,
                        material: shape.material,
                    });
                }
                "emitter" => {
                    let light = self.emitter(node)?;
                    if let Light::Environment(_) = light {
                        if lights.iter().any(|l| matches!(l, Light::Environment(_))) {
                            return Err(self.error(node, "a scene has at most one environment"));
                        }
                    }
                    lights.push(light);
                }
                // Definitions, built where a <ref> names them.
                "bsdf" | "texture" if node.attribute("id").is_some() => {}
                "include" => {
                    return Err(self.error(node, "<include> is not supported; inline the file"))
                }
                _ => {
                    used.set(false);
                    continue;
                }
            }
            used.set(true);
        }
        self.finish(&props)?;
        let (camera, mut film) =
            sensor.ok_or_else(|| self.error(root, "the scene has no <sensor>"))?;
        // glints_path gives every camera sample its pixel's whole Gaussian footprint (the
        // film's filter, a box there, only averages equal footprints): that is the filter.
        let filter_warning = self.filter_warning.take();
        if let Some((_, Some(footprint_sigma))) = integrator {
            film.filter_sigma = footprint_sigma;
        } else if let Some(m) = filter_warning {
            self.warn_with(m)?;
        }
        let integrator = integrator.map(|(i, _)| i);
        if objects.is_empty() {
            return Err(self.error(root, "the scene has no <shape>"));
        }
        lights.extend(emitters);
        if lights.is_empty() {
            return Err(self.error(root, "the scene has no <emitter>"));
        }
        // Mitsuba's default integrator is the path tracer without a depth limit.
        let integrator = integrator.unwrap_or(Integrator::Path {
            max_depth: MAX_DEPTH,
        });
        Ok(Loaded {
            animation: None,
            scene: SceneDesc {
                camera,
                film,
                integrator,
                objects,
                materials: std::mem::take(&mut self.materials),
                lights,
                setup: std::mem::take(&mut self.setup),
            },
            warnings: std::mem::take(&mut self.warnings),
        })
    }

    /// The integrator, and for `glints_path` its `footprint_sigma` (pixels).
    fn integrator(&mut self, node: Node<'a, 'i>) -> Result<(Integrator, Option<f64>), String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        let mut footprint_sigma = None;
        let integrator = match kind.as_str() {
            "direct" => {
                for n in ["emitter_samples", "bsdf_samples", "shading_samples"] {
                    let Some(e) = props.take(n) else { continue };
                    let zero = matches!(e.value, Value::Int(0));
                    let why = if zero {
                        "glints samples every strategy once and weighs them by MIS; at 0 \
                         Mitsuba drops that strategy (with bsdf_samples = 0 its smooth \
                         conductors and plastics reflect no emitter, with emitter_samples = 0 \
                         point and directional lights vanish), glints keeps it"
                    } else {
                        "glints samples every strategy once and weighs them by MIS; the \
                         converged image is the same"
                    };
                    self.warn(e.node, &format!("{n} is ignored: {why}"))?;
                }
                Integrator::Direct
            }
            // Without participating media (refused) the volumetric path tracers are `path`, and
            // so is the glints Mitsuba plugin's `glints_path` (`path` with camera footprints).
            "path" | "volpath" | "volpathmis" | "glints_path" => {
                let depth = props.int(self, "max_depth")?.unwrap_or(-1);
                if kind == "glints_path" {
                    let sigma = props.float(self, "footprint_sigma")?.unwrap_or(0.5);
                    if !(sigma > 0.0 && sigma <= 1000.0) {
                        return Err(self.error(
                            node,
                            &format!("footprint_sigma must be in (0, 1000] pixels, got {sigma}"),
                        ));
                    }
                    footprint_sigma = Some(sigma);
                }
                self.warn_ignored(
                    &props,
                    &["rr_depth"],
                    &format!(
                        "glints plays Russian roulette from vertex {ROULETTE_FROM_VERTEX} on; \
                         it is unbiased either way"
                    ),
                )?;
                let max_depth = match depth {
                    -1 => MAX_DEPTH,
                    d if (1..=MAX_DEPTH as i64).contains(&d) => d as u32,
                    d => {
                        return Err(self.error(
                            node,
                            &format!("max_depth must be -1 or in 1..={MAX_DEPTH}, got {d}"),
                        ))
                    }
                };
                Integrator::Path { max_depth }
            }
            other => {
                return Err(self.error(
                    node,
                    &format!(
                        "integrator '{other}' is not supported (direct, path; volpath, \
                         volpathmis and glints_path as path)"
                    ),
                ))
            }
        };
        self.warn_unless(
            &props,
            "hide_emitters",
            false,
            "emitters the camera sees directly (and the environment behind the scene) stay \
             visible; the rest of the image is the same",
        )?;
        self.warn_ignored(
            &props,
            &["samples_per_pass", "timeout", "block_size"],
            "glints renders every sample of the sampler in one pass, in its own tiles",
        )?;
        self.finish(&props)?;
        Ok((integrator, footprint_sigma))
    }
}

impl<'a, 'i> Props<'a, 'i> {
    fn entry(&self, name: &str) -> Option<&Entry<'a, 'i>> {
        self.entries.iter().find(|e| e.name == name)
    }

    /// The element of parameter `name`, or the plugin's own if it has none (for errors).
    fn node_of(&self, name: &str) -> Node<'a, 'i> {
        self.entry(name).map_or(self.node, |e| e.node)
    }

    /// The entry `name`, marked as read (for parameters refused or ignored by the caller).
    fn take(&self, name: &str) -> Option<&Entry<'a, 'i>> {
        let e = self.entry(name)?;
        e.used.set(true);
        Some(e)
    }

    fn float(&self, ctx: &Importer, name: &str) -> Result<Option<f64>, String> {
        match self.take(name).map(|e| (&e.value, e.node)) {
            None => Ok(None),
            Some((Value::Float(v), _)) => Ok(Some(*v)),
            Some((Value::Int(v), _)) => Ok(Some(*v as f64)),
            Some((_, n)) => Err(ctx.error(n, &format!("'{name}' must be a float"))),
        }
    }

    fn int(&self, ctx: &Importer, name: &str) -> Result<Option<i64>, String> {
        match self.take(name).map(|e| (&e.value, e.node)) {
            None => Ok(None),
            Some((Value::Int(v), _)) => Ok(Some(*v)),
            Some((_, n)) => Err(ctx.error(n, &format!("'{name}' must be an integer"))),
        }
    }

    fn bool(&self, ctx: &Importer, name: &str) -> Result<Option<bool>, String> {
        match self.take(name).map(|e| (&e.value, e.node)) {
            None => Ok(None),
            Some((Value::Bool(v), _)) => Ok(Some(*v)),
            Some((_, n)) => Err(ctx.error(n, &format!("'{name}' must be a boolean"))),
        }
    }

    fn string(&self, ctx: &Importer, name: &str) -> Result<Option<String>, String> {
        match self.take(name).map(|e| (&e.value, e.node)) {
            None => Ok(None),
            Some((Value::Str(v), _)) => Ok(Some(v.clone())),
            Some((_, n)) => Err(ctx.error(n, &format!("'{name}' must be a string"))),
        }
    }

    /// An `<rgb>`, uniform `<spectrum>` or `<float>` (grey).
    fn color(&self, ctx: &Importer, name: &str) -> Result<Option<DVec3>, String> {
        match self.take(name).map(|e| (&e.value, e.node)) {
            None => Ok(None),
            Some((Value::Color(v), _)) => Ok(Some(*v)),
            Some((Value::Float(v) | Value::Uniform(v), _)) => Ok(Some(DVec3::splat(*v))),
            Some((Value::Object(o), n)) => Err(ctx.error(
                n,
                &format!(
                    "'{name}' as a <{}> is not supported; give an <rgb>",
                    o.tag_name().name()
                ),
            )),
            Some((_, n)) => Err(ctx.error(n, &format!("'{name}' must be a colour"))),
        }
    }

    /// An emitter's power: as [`Self::color`], except that a uniform `<spectrum>` is
    /// the equal-energy spectrum's RGB ([`EQUAL_ENERGY_SRGB`]).
    fn emission(&self, ctx: &Importer, name: &str) -> Result<Option<DVec3>, String> {
        if let Some(Value::Uniform(v)) = self.entry(name).map(|e| &e.value) {
            let v = *v;
            self.take(name);
            return Ok(Some(v * EQUAL_ENERGY_SRGB));
        }
        self.color(ctx, name)
    }

    fn vector(&self, name: &str) -> Option<DVec3> {
        match self.take(name).map(|e| &e.value) {
            Some(Value::Vector(v)) => Some(*v),
            _ => None,
        }
    }

    fn transform(&self, name: &str) -> Option<DMat4> {
        match self.take(name).map(|e| &e.value) {
            Some(Value::Transform(m)) => Some(*m),
            _ => None,
        }
    }

    fn object(&self, name: &str) -> Option<Node<'a, 'i>> {
        match self.take(name).map(|e| &e.value) {
            Some(Value::Object(o)) => Some(*o),
            _ => None,
        }
    }
}
