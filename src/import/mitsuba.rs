//! Mitsuba 2 and 3 XML scenes (`<scene version="2.x|3.x">`), the subset and mapping listed
//! in `docs/mitsuba-import.md`.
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

use super::{LoadOptions, Loaded};
use crate::bsdf::{
    Bitangent, ComplexIor, Distribution, GlintConductor, Material, Metal, Microfacet, Plastic,
    SmoothConductor, UvTransform,
};
use crate::integrators::path::ROULETTE_FROM_VERTEX;
use crate::io::{image_size, load_normal_map, Encoding, NormalMapOptions};
use crate::lights::{Environment, EnvironmentMap, Light, MeshEmitter};
use crate::limits::{
    check_film, check_uv_transform, radiance, reflectance, rgb_in, within_coord_bound, MAX_COORD,
    MAX_DEPTH, MAX_ENV_SCALE, MAX_FILTER_SIGMA, MAX_FOV_DEG, MAX_IOR, MAX_PLUGIN_DEPTH,
    MAX_RADIANCE, MAX_ROUGHNESS, MAX_SCENE_BYTES, MAX_SCENE_MESH_BYTES, MAX_SCENE_TEXELS,
    MAX_SCENE_TRIANGLES, MAX_SUBSTITUTED_BYTES, MAX_XML_NODES, MIN_ROUGHNESS,
};
use crate::ndf::{Addressing, MethodOptions, NormalMap};
use crate::scene::file::read_regular_file;
use crate::scene::{meshes, CameraSpec, FilmSpec, Integrator, Object, SceneDesc, SetupTimes};
use crate::trace::TriangleMesh;
use glam::{DMat2, DMat3, DMat4, DVec2, DVec3, Vec2, Vec3};
use roxmltree::{Document, Node, NodeId};
use std::cell::Cell;
use std::collections::HashMap;
use std::f64::consts::PI;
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

/// Mitsuba's `far_clip` when not given, also its thin lens's focus distance.
const DEFAULT_FAR_CLIP: f64 = 1e4;

/// Mitsuba 3's `hdrfilm` size and `independent` sample count when not given.
const DEFAULT_FILM: (usize, usize) = (768, 576);
/// Mitsuba's default reconstruction filter: a Gaussian of standard deviation 0.5 px.
const DEFAULT_FILTER_SIGMA: f64 = 0.5;
const DEFAULT_SPP: u32 = 4;

/// Reads a Mitsuba XML scene file; errors start with `path:LINE:`.
pub fn load(path: &Path, options: &LoadOptions) -> Result<Loaded, String> {
    let text = read_regular_file(path, MAX_SCENE_BYTES, "scene")?;
    let base = path.parent().unwrap_or(Path::new("."));
    parse(&text, base, options).map_err(|e| format!("{}:{e}", path.display()))
}

/// Parses Mitsuba XML; relative file names resolve against `base`. Errors start with the
/// line (`"12: <bsdf type=\"dielectric\">: ..."`).
pub fn parse(text: &str, base: &Path, options: &LoadOptions) -> Result<Loaded, String> {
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
    triangles: usize,
    texels: usize,
    /// Material index per BSDF element already built (shared through `<ref>`).
    material_of: HashMap<NodeId, usize>,
    materials: Vec<Material>,
    /// Normal maps loaded, by file: BSDFs on one file share one map (and what methods derive
    /// from it).
    maps: HashMap<PathBuf, Arc<NormalMap>>,
    /// Seconds per map loaded and per glint material's evaluators.
    setup: SetupTimes,
}

/// What a built shape gives the scene.
struct Shape {
    mesh: TriangleMesh,
    material: usize,
    emission: Option<DVec3>,
}

impl<'a, 'i> Importer<'a, 'i, '_> {
    fn line(&self, node: Node) -> u32 {
        self.doc.text_pos_at(node.range().start).row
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

    fn collect_parameters(&mut self, root: Node<'a, 'i>) -> Result<(), String> {
        for d in root.children().filter(|n| n.has_tag_name("default")) {
            let (Some(name), Some(value)) = (d.attribute("name"), d.attribute("value")) else {
                return Err(self.error(d, "needs name and value attributes"));
            };
            self.params.insert(name.to_string(), value.to_string());
        }
        for d in &self.options.defines {
            let (name, value) = d
                .split_once('=')
                .ok_or_else(|| format!(" -D {d}: expected name=value"))?;
            if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_') {
                return Err(format!(" -D {d}: '{name}' is not a parameter name"));
            }
            self.params.insert(name.to_string(), value.to_string());
        }
        Ok(())
    }

    fn collect_ids(&mut self, root: Node<'a, 'i>) -> Result<(), String> {
        for n in root.descendants().filter(|n| n.is_element()) {
            if n.has_tag_name("ref") {
                continue;
            }
            if let Some(id) = n.attribute("id") {
                let id = self.substitute(n, id)?;
                if let Some(first) = self.ids.insert(id.clone(), n) {
                    return Err(self.error(
                        n,
                        &format!("id '{id}' is already used on line {}", self.line(first)),
                    ));
                }
            }
        }
        Ok(())
    }

    /// `text` with every `$name` replaced by its parameter.
    fn substitute(&self, node: Node, text: &str) -> Result<String, String> {
        if !text.contains('$') {
            return Ok(text.to_string());
        }
        let mut out = String::new();
        let mut rest = text;
        while let Some(at) = rest.find('$') {
            out.push_str(&rest[..at]);
            let tail = &rest[at + 1..];
            let len = tail
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(tail.len());
            let name = &tail[..len];
            let value = self.params.get(name).ok_or_else(|| {
                self.error(
                    node,
                    &format!("'${name}' is not defined (add a <default> or -D {name}=...)"),
                )
            })?;
            out.push_str(value);
            if out.len() > MAX_SUBSTITUTED_BYTES {
                return Err(self.error(
                    node,
                    &format!("a value grows past {MAX_SUBSTITUTED_BYTES} bytes"),
                ));
            }
            rest = &tail[len..];
        }
        out.push_str(rest);
        Ok(out)
    }

    /// Attribute `name` of `node`, substituted.
    fn attr(&self, node: Node, name: &str) -> Result<Option<String>, String> {
        node.attribute(name)
            .map(|v| self.substitute(node, v))
            .transpose()
    }

    fn required(&self, node: Node, name: &str) -> Result<String, String> {
        self.attr(node, name)?
            .ok_or_else(|| self.error(node, &format!("needs a {name} attribute")))
    }

    fn number(&self, node: Node, text: &str) -> Result<f64, String> {
        text.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.error(node, &format!("'{text}' is not a finite number")))
    }

    /// Numbers separated by commas and/or whitespace.
    fn numbers(&self, node: Node, text: &str) -> Result<Vec<f64>, String> {
        text.split(|c: char| c == ',' || c.is_whitespace())
            .filter(|w| !w.is_empty())
            .map(|w| self.number(node, w))
            .collect()
    }

    /// A triple given as `value="x, y, z"` or `x=".." y=".." z=".."` (missing ones
    /// `default`).
    fn triple(&self, node: Node, default: f64) -> Result<DVec3, String> {
        if let Some(v) = self.attr(node, "value")? {
            return match self.numbers(node, &v)?.as_slice() {
                [s] => Ok(DVec3::splat(*s)),
                [x, y, z] => Ok(DVec3::new(*x, *y, *z)),
                _ => Err(self.error(node, "value must be one or three numbers")),
            };
        }
        let mut out = [default; 3];
        for (k, a) in ["x", "y", "z"].iter().enumerate() {
            if let Some(v) = self.attr(node, a)? {
                out[k] = self.number(node, &v)?;
            }
        }
        Ok(DVec3::from_array(out))
    }

    /// The plugin `node` points at: itself, or for a `<ref>` the element with its id.
    fn resolve(&self, node: Node<'a, 'i>) -> Result<Node<'a, 'i>, String> {
        if !node.has_tag_name("ref") {
            return Ok(node);
        }
        let id = self.required(node, "id")?;
        self.ids
            .get(&id)
            .copied()
            .ok_or_else(|| self.error(node, &format!("no element has id '{id}'")))
    }

    /// Reads `node`'s children into [`Props`].
    fn props(&mut self, node: Node<'a, 'i>) -> Result<Props<'a, 'i>, String> {
        let mut props = Props {
            node,
            entries: Vec::new(),
            children: Vec::new(),
        };
        for c in node.children().filter(|n| n.is_element()) {
            let tag = c.tag_name().name();
            let name = self.attr(c, "name")?;
            let value = match tag {
                "float" => Value::Float(self.number(c, &self.required(c, "value")?)?),
                "integer" => {
                    let v = self.required(c, "value")?;
                    Value::Int(
                        v.trim()
                            .parse()
                            .map_err(|_| self.error(c, &format!("'{v}' is not an integer")))?,
                    )
                }
                "boolean" => match self.required(c, "value")?.as_str() {
                    "true" => Value::Bool(true),
                    "false" => Value::Bool(false),
                    v => return Err(self.error(c, &format!("'{v}' is not true or false"))),
                },
                "string" => Value::Str(self.required(c, "value")?),
                "rgb" => Value::Color(self.triple(c, 0.0)?),
                "spectrum" => {
                    if c.attribute("filename").is_some() {
                        return Err(self.error(c, "spectra from files are not supported"));
                    }
                    let v = self.required(c, "value")?;
                    if v.contains(':') {
                        return Err(self.error(
                            c,
                            "wavelength:value spectra are not supported (renders are RGB); \
                             give one value or use <rgb>",
                        ));
                    }
                    Value::Uniform(self.number(c, &v)?)
                }
                "point" | "vector" => Value::Vector(self.triple(c, 0.0)?),
                "transform" => Value::Transform(self.transform(c)?),
                "default" if node.has_tag_name("scene") => continue,
                // Nested plugins other than textures are children whether named or not
                // (`<bsdf name="bsdf">`, `<ref name="bsdf" id=".."/>`).
                _ if name.is_none() || is_plugin(self.resolve(c)?) => {
                    props.children.push((c, Cell::new(false)));
                    continue;
                }
                _ => Value::Object(c),
            };
            let Some(name) = name else {
                return Err(self.error(c, "needs a name attribute"));
            };
            if props.entries.iter().any(|e| e.name == name) {
                return Err(self.error(c, &format!("parameter '{name}' is given twice")));
            }
            props.entries.push(Entry {
                name,
                value,
                node: c,
                used: Cell::new(false),
            });
        }
        Ok(props)
    }

    /// Checks that every parameter and child of `props` was read: one left over is not a
    /// parameter of the plugin (Mitsuba 3 refuses it too) or a plugin the subset does not
    /// take there.
    fn finish(&mut self, props: &Props) -> Result<(), String> {
        let plugin = match props.node.attribute("type") {
            Some(t) => format!("<{} type=\"{t}\">", props.node.tag_name().name()),
            None => format!("<{}>", props.node.tag_name().name()),
        };
        if let Some(e) = props.entries.iter().find(|e| !e.used.get()) {
            return Err(self.error(
                e.node,
                &format!(
                    "'{}' is not a parameter of {plugin} (Mitsuba 3 would refuse it too; \
                     docs/mitsuba-import.md lists them)",
                    e.name
                ),
            ));
        }
        if let Some((c, _)) = props.children.iter().find(|(_, used)| !used.get()) {
            return Err(self.error(*c, &format!("is not supported inside {plugin}")));
        }
        Ok(())
    }

    fn transform(&self, node: Node) -> Result<DMat4, String> {
        let mut m = DMat4::IDENTITY;
        for c in node.children().filter(|n| n.is_element()) {
            let op = match c.tag_name().name() {
                "translate" => DMat4::from_translation(self.triple(c, 0.0)?),
                "scale" => DMat4::from_scale(self.triple(c, 1.0)?),
                "rotate" => {
                    let axis = self.triple(c, 0.0)?.normalize_or_zero();
                    let angle = self.number(c, &self.required(c, "angle")?)?;
                    if axis == DVec3::ZERO {
                        return Err(self.error(c, "needs a non-zero axis (x, y, z)"));
                    }
                    DMat4::from_axis_angle(axis, angle.to_radians())
                }
                "matrix" => {
                    let v = self.numbers(c, &self.required(c, "value")?)?;
                    match v.len() {
                        16 => DMat4::from_cols_array(&v.try_into().unwrap()).transpose(),
                        9 => DMat4::from_mat3(
                            DMat3::from_cols_array(&v.try_into().unwrap()).transpose(),
                        ),
                        n => return Err(self.error(c, &format!("needs 16 or 9 numbers, got {n}"))),
                    }
                }
                "lookat" => {
                    let vector = |a: &str, required: bool| -> Result<Option<DVec3>, String> {
                        match self.attr(c, a)? {
                            Some(v) => match self.numbers(c, &v)?.as_slice() {
                                [x, y, z] => Ok(Some(DVec3::new(*x, *y, *z))),
                                _ => Err(self.error(c, &format!("{a} needs three numbers"))),
                            },
                            None if required => {
                                Err(self.error(c, &format!("needs a {a} attribute")))
                            }
                            None => Ok(None),
                        }
                    };
                    let origin = vector("origin", true)?.unwrap();
                    let target = vector("target", true)?.unwrap();
                    let up = vector("up", false)?.unwrap_or(DVec3::Y);
                    let dir = (target - origin).normalize_or_zero();
                    let left = up.cross(dir).normalize_or_zero();
                    if dir == DVec3::ZERO || left == DVec3::ZERO {
                        return Err(self.error(
                            c,
                            "origin and target must differ and up must not be parallel to \
                             the view direction",
                        ));
                    }
                    let new_up = dir.cross(left);
                    DMat4::from_cols(
                        left.extend(0.0),
                        new_up.extend(0.0),
                        dir.extend(0.0),
                        origin.extend(1.0),
                    )
                }
                other => {
                    return Err(self.error(c, &format!("<{other}> is not a transform operation")))
                }
            };
            m = op * m;
        }
        if !m.is_finite() {
            return Err(self.error(node, "the transform is not finite"));
        }
        Ok(m)
    }

    /// Sizes every OBJ and PLY file the scene's shapes name before any is read: each a
    /// regular file, all of them together at most [`MAX_SCENE_MESH_BYTES`].
    fn size_meshes(&self, root: Node<'a, 'i>) -> Result<(), String> {
        let mut total = 0u64;
        for node in root.children().filter(|n| n.has_tag_name("shape")) {
            if !matches!(self.attr(node, "type")?.as_deref(), Some("obj" | "ply")) {
                continue;
            }
            let filename = node
                .children()
                .find(|c| c.has_tag_name("string") && c.attribute("name") == Some("filename"));
            // A shape without a file name is reported when it is built.
            let Some(file) = filename
                .map(|f| self.attr(f, "value"))
                .transpose()?
                .flatten()
            else {
                continue;
            };
            let bytes =
                meshes::mesh_file_size(&self.base.join(&file)).map_err(|e| self.error(node, &e))?;
            total = total.saturating_add(bytes);
            if total > MAX_SCENE_MESH_BYTES {
                return Err(self.error(
                    node,
                    &format!("the mesh files exceed {MAX_SCENE_MESH_BYTES} bytes together"),
                ));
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
                        let triangles = shape
                            .mesh
                            .indices
                            .iter()
                            .map(|t| t.map(|v| shape.mesh.positions[v as usize].as_dvec3()))
                            .collect();
                        let emitter = MeshEmitter::new(objects.len(), triangles, le)
                            .map_err(|e| self.error(node, &format!("area emitter: {e}")))?;
                        emitters.push(Light::Mesh(Arc::new(emitter)));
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
        let (camera, film) = sensor.ok_or_else(|| self.error(root, "the scene has no <sensor>"))?;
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

    fn integrator(&mut self, node: Node<'a, 'i>) -> Result<Integrator, String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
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
            // Without participating media (refused) the volumetric path tracers are `path`.
            "path" | "volpath" | "volpathmis" => {
                let depth = props.int(self, "max_depth")?.unwrap_or(-1);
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
                        "integrator '{other}' is not supported (direct, path; volpath and \
                         volpathmis as path)"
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
        Ok(integrator)
    }

    fn sensor(&mut self, node: Node<'a, 'i>) -> Result<(CameraSpec, FilmSpec), String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        if kind != "perspective" && kind != "thinlens" {
            return Err(self.error(
                node,
                &format!("sensor '{kind}' is not supported (perspective, thinlens)"),
            ));
        }
        let (fov, fov_axis) = match (props.float(self, "fov")?, props.take("focal_length")) {
            (Some(_), Some(_)) => {
                return Err(self.error(node, "give either fov or focal_length, not both"))
            }
            (Some(fov), None) => (fov, props.string(self, "fov_axis")?.unwrap_or("x".into())),
            // Mitsuba's default lens is 50 mm; a focal length sets the diagonal field of
            // view of a 36 × 24 mm film, whatever fov_axis says.
            (None, focal_length) => {
                let mm = match focal_length.map(|e| (&e.value, e.node)) {
                    None => 50.0,
                    Some((Value::Str(f), n)) => f
                        .trim()
                        .strip_suffix("mm")
                        .and_then(|v| v.trim().parse::<f64>().ok())
                        .filter(|v| v.is_finite() && *v > 0.0)
                        .ok_or_else(|| {
                            self.error(n, &format!("focal_length '{f}' is not of the form <x>mm"))
                        })?,
                    Some((Value::Float(v), _)) if *v > 0.0 => *v,
                    Some((_, n)) => {
                        return Err(self.error(n, "focal_length must be a string like \"50mm\""))
                    }
                };
                let diagonal = (36f64.hypot(24.0) / (2.0 * mm)).atan().to_degrees() * 2.0;
                (diagonal, "diagonal".to_string())
            }
        };
        let to_world = props.transform("to_world").unwrap_or(DMat4::IDENTITY);
        let far_clip = props.float(self, "far_clip")?;
        let (aperture_radius, focus_distance) = if kind == "thinlens" {
            (
                props.float(self, "aperture_radius")?.unwrap_or(0.0),
                // Mitsuba's thin lens focuses at far_clip (1e4) unless told otherwise.
                props
                    .float(self, "focus_distance")?
                    .unwrap_or(far_clip.unwrap_or(DEFAULT_FAR_CLIP)),
            )
        } else {
            // No effect on a pinhole, in Mitsuba either.
            props.float(self, "focus_distance")?;
            (0.0, 1.0)
        };
        for n in ["near_clip", "far_clip"] {
            if let Some(e) = props.take(n) {
                self.warn(
                    e.node,
                    &format!(
                        "{n} is ignored: rays are not clipped (only geometry nearer than \
                         near_clip or farther than far_clip would show differently)"
                    ),
                )?;
            }
        }
        // No effect without moving geometry, in Mitsuba either.
        props.float(self, "shutter_open")?;
        props.float(self, "shutter_close")?;
        // A lens shift (perspective only; Mitsuba's thin lens has none).
        let shifts: &[&str] = if kind == "perspective" {
            &["principal_point_offset_x", "principal_point_offset_y"]
        } else {
            &[]
        };
        for &n in shifts {
            if let Some(v) = props.float(self, n)? {
                if v != 0.0 {
                    let e = props.node_of(n);
                    return Err(self.error(
                        e,
                        &format!("{n} is not supported: it shifts the image (only 0 is)"),
                    ));
                }
            }
        }
        if let Some(e) = props.take("srf") {
            return Err(self.error(
                e.node,
                "sensor response functions (srf) are not supported: they change the colours",
            ));
        }
        let mut width_height = DEFAULT_FILM;
        let mut filter_sigma = DEFAULT_FILTER_SIGMA;
        let mut spp = DEFAULT_SPP;
        for (c, used) in &props.children {
            let c = self.resolve(*c)?;
            match c.tag_name().name() {
                "film" => (width_height, filter_sigma) = self.film(c)?,
                "sampler" => spp = self.sampler(c)?,
                _ => continue,
            }
            used.set(true);
        }
        self.finish(&props)?;
        let (width, height) = width_height;
        let aspect = width as f64 / height as f64;
        if !(fov > 0.0 && fov < MAX_FOV_DEG) {
            return Err(self.error(node, &format!("fov must be in (0, 180) degrees, got {fov}")));
        }
        let tan_half = (fov.to_radians() / 2.0).tan();
        let vertical = match fov_axis.as_str() {
            "x" => tan_half / aspect,
            "y" => tan_half,
            "diagonal" => tan_half / (aspect * aspect + 1.0).sqrt(),
            "smaller" if aspect < 1.0 => tan_half / aspect,
            "larger" if aspect > 1.0 => tan_half / aspect,
            "smaller" | "larger" => tan_half,
            other => {
                return Err(self.error(
                    node,
                    &format!("fov_axis '{other}' is not one of x, y, diagonal, smaller, larger"),
                ))
            }
        };
        let position = to_world.transform_point3(DVec3::ZERO);
        let dir = to_world.transform_vector3(DVec3::Z).normalize_or_zero();
        let up = to_world.transform_vector3(DVec3::Y);
        let left = to_world.transform_vector3(DVec3::X);
        if up.cross(dir).dot(left) <= 0.0 {
            return Err(self.error(
                node,
                "to_world mirrors or flattens the camera frame; only rotations, translations \
                 and uniform scales are supported",
            ));
        }
        let camera = CameraSpec {
            position,
            look_at: position + dir,
            up,
            fov_deg: 2.0 * vertical.atan().to_degrees(),
            aperture_radius,
            focus_distance,
        };
        check_film(width, height, spp).map_err(|e| self.error(node, &e))?;
        camera
            .camera(width, height)
            .map_err(|e| self.error(node, &e))?;
        let film = FilmSpec {
            width,
            height,
            filter_sigma,
            spp,
            background: DVec3::ZERO,
        };
        Ok((camera, film))
    }

    fn film(&mut self, node: Node<'a, 'i>) -> Result<((usize, usize), f64), String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        if kind != "hdrfilm" {
            return Err(self.error(node, &format!("film '{kind}' is not supported (hdrfilm)")));
        }
        let side = |v: Option<i64>, default: usize| -> Result<usize, String> {
            match v {
                None => Ok(default),
                Some(v) if v > 0 => Ok(v as usize),
                Some(v) => Err(self.error(node, &format!("film sides must be positive, got {v}"))),
            }
        };
        let width = side(props.int(self, "width")?, DEFAULT_FILM.0)?;
        let height = side(props.int(self, "height")?, DEFAULT_FILM.1)?;
        // A crop window covering the whole film is no crop.
        for (n, whole) in [
            ("crop_offset_x", 0),
            ("crop_offset_y", 0),
            ("crop_width", width as i64),
            ("crop_height", height as i64),
        ] {
            if let Some(v) = props.int(self, n)? {
                if v != whole {
                    let e = props.node_of(n);
                    return Err(self.error(
                        e,
                        "crop windows are not supported: they change the image's extent \
                         (render the whole film, or use --crop X0,Y0,X1,Y1)",
                    ));
                }
            }
        }
        self.warn_ignored(
            &props,
            &[
                "pixel_format",
                "component_format",
                "file_format",
                "banner",
                "compensate",
            ],
            "the output is a linear RGB EXR (-o) and an sRGB PNG (--png)",
        )?;
        self.warn_unless(
            &props,
            "sample_border",
            true,
            "glints filters every pixel over the whole Gaussian, as Mitsuba's sample_border = \
             true does (border pixels differ slightly)",
        )?;
        let mut sigma = DEFAULT_FILTER_SIGMA;
        for (c, used) in &props.children {
            let c = self.resolve(*c)?;
            if c.has_tag_name("rfilter") {
                sigma = self.rfilter(c)?;
                used.set(true);
            }
        }
        self.finish(&props)?;
        Ok(((width, height), sigma))
    }

    /// The standard deviation (pixels) of our Gaussian pixel filter for a Mitsuba `rfilter`:
    /// `gaussian`'s own; for `box`, `tent` and `mitchell` the Gaussian of the same variance
    /// (a warning: the image differs only in how sharp its edges are); `catmullrom` and
    /// `lanczos` have no such Gaussian (their variance is 0) and are refused.
    fn rfilter(&mut self, node: Node<'a, 'i>) -> Result<f64, String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        let sigma = match kind.as_str() {
            "gaussian" => props.float(self, "stddev")?.unwrap_or(DEFAULT_FILTER_SIGMA),
            "box" => filter_variance(|_| 1.0, 0.5).sqrt(),
            "tent" => {
                let radius = props.float(self, "radius")?.unwrap_or(1.0);
                if !(radius > 0.0 && radius <= MAX_FILTER_SIGMA) {
                    return Err(
                        self.error(node, &format!("radius must be in (0, 1e3], got {radius}"))
                    );
                }
                filter_variance(|x| 1.0 - x / radius, radius).sqrt()
            }
            "mitchell" => {
                let b = props.float(self, "B")?.unwrap_or(1.0 / 3.0);
                let c = props.float(self, "C")?.unwrap_or(1.0 / 3.0);
                let variance = filter_variance(|x| mitchell_netravali(x, b, c), 2.0);
                if !(variance.is_finite() && variance > 1e-4) {
                    return Err(self.error(
                        node,
                        &format!("Mitchell–Netravali B = {b}, C = {c} has no Gaussian stand-in (variance {variance})"),
                    ));
                }
                variance.sqrt()
            }
            "catmullrom" | "lanczos" => {
                return Err(self.error(
                    node,
                    &format!(
                        "rfilter '{kind}' is not supported: it sharpens (variance 0), which no \
                         Gaussian pixel filter reproduces (gaussian, box, tent, mitchell are)"
                    ),
                ))
            }
            other => {
                return Err(self.error(
                    node,
                    &format!("rfilter '{other}' is not supported (gaussian, box, tent, mitchell)"),
                ))
            }
        };
        if !(sigma > 0.0 && sigma <= MAX_FILTER_SIGMA) {
            return Err(self.error(node, &format!("stddev must be in (0, 1e3], got {sigma}")));
        }
        if kind != "gaussian" {
            self.warn(
                node,
                &format!(
                    "rfilter '{kind}' is approximated by a Gaussian of the same variance, σ = \
                     {sigma:.4} px (edges differ slightly)"
                ),
            )?;
        }
        self.finish(&props)?;
        Ok(sigma)
    }

    fn sampler(&mut self, node: Node<'a, 'i>) -> Result<u32, String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        match kind.as_str() {
            "independent" => {}
            "stratified" | "multijitter" | "orthogonal" | "ldsampler" => self.warn(
                node,
                &format!(
                    "sampler '{kind}' is replaced by independent samples of the same count \
                     (only the noise differs; Mitsuba may round the count)"
                ),
            )?,
            other => {
                return Err(self.error(
                    node,
                    &format!(
                        "sampler '{other}' is not supported (independent, stratified, \
                         multijitter, orthogonal, ldsampler)"
                    ),
                ))
            }
        }
        let spp = props
            .int(self, "sample_count")?
            .unwrap_or(DEFAULT_SPP as i64);
        self.warn_ignored(
            &props,
            &["seed", "jitter", "strength"],
            "they change the noise, not the converged image",
        )?;
        self.finish(&props)?;
        u32::try_from(spp)
            .map_err(|_| self.error(node, &format!("sample_count {spp} out of range")))
    }

    fn shape(&mut self, node: Node<'a, 'i>) -> Result<Shape, String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        let to_world = props.transform("to_world").unwrap_or(DMat4::IDENTITY);
        let flip_normals = props.bool(self, "flip_normals")?.unwrap_or(false);
        let mut flip_v = true;
        let mut m = match kind.as_str() {
            "obj" | "ply" => {
                let file = props
                    .string(self, "filename")?
                    .ok_or_else(|| self.error(node, "needs <string name=\"filename\">"))?;
                let path = self.base.join(&file);
                if meshes::is_ply(&path) != (kind == "ply") {
                    return Err(self.error(node, &format!("'{file}' is not a .{kind} file")));
                }
                // Mitsuba flips v when flip_tex_coords is set: by default for an OBJ, not
                // for a PLY. Its flipped v is ours as stored.
                flip_v = !props
                    .bool(self, "flip_tex_coords")?
                    .unwrap_or(kind == "obj");
                let mut m = meshes::load_mesh_file(&path).map_err(|e| self.error(node, &e))?;
                if props.bool(self, "face_normals")?.unwrap_or(false) {
                    m.normals = None;
                }
                m
            }
            "rectangle" => {
                // Flat: face normals are the vertex normals, in Mitsuba too.
                props.bool(self, "face_normals")?;
                rectangle()
            }
            "disk" => disk(DISK_SEGMENTS),
            "cube" => {
                props.bool(self, "face_normals")?;
                flip_v = false;
                meshes::cube()
            }
            "sphere" => {
                let center = props.vector("center").unwrap_or(DVec3::ZERO);
                let radius = props.float(self, "radius")?.unwrap_or(1.0);
                if !(radius > 0.0 && radius <= MAX_COORD) {
                    return Err(
                        self.error(node, &format!("radius must be in (0, 1e7], got {radius}"))
                    );
                }
                let mut m = meshes::sphere(SPHERE_SEGMENTS);
                // Our sphere's pole is +y, Mitsuba's +z (u = φ/2π about z, v = θ/π): a
                // quarter turn about x maps one on the other, UVs included.
                let local = DMat4::from_translation(center)
                    * DMat4::from_scale(DVec3::splat(radius))
                    * DMat4::from_rotation_x(PI / 2.0);
                meshes::transform_mesh(&mut m, local);
                flip_v = false;
                m
            }
            other => {
                return Err(self.error(
                    node,
                    &format!(
                        "shape '{other}' is not supported (obj, ply, rectangle, disk, cube, \
                         sphere)"
                    ),
                ))
            }
        };
        if flip_v {
            if let Some(uvs) = m.uvs.as_mut() {
                for uv in uvs {
                    uv.y = 1.0 - uv.y;
                }
            }
        }
        self.triangles = self.triangles.saturating_add(m.indices.len());
        if self.triangles > MAX_SCENE_TRIANGLES {
            return Err(self.error(
                node,
                &format!("the shapes exceed {MAX_SCENE_TRIANGLES} triangles together"),
            ));
        }
        meshes::transform_mesh(&mut m, to_world);
        if to_world.determinant() < 0.0 {
            // A mirroring transform turns the winding; Mitsuba's normals follow the matrix.
            reverse_winding(&mut m);
        }
        if flip_normals {
            reverse_winding(&mut m);
            if let Some(ns) = m.normals.as_mut() {
                ns.iter_mut().for_each(|n| *n = -*n);
            }
        }
        if let Some(p) = m
            .positions
            .iter()
            .find(|p| !within_coord_bound(p.as_dvec3()))
        {
            return Err(self.error(
                node,
                &format!("vertex {p} (after to_world) is not finite or outside ±{MAX_COORD:e}"),
            ));
        }
        self.warn_ignored(
            &props,
            &["silhouette_sampling_weight"],
            "it steers differentiable rendering only",
        )?;
        let mut material = None;
        let mut emission = None;
        for (c, used) in &props.children {
            let c = self.resolve(*c)?;
            match c.tag_name().name() {
                "bsdf" => material = Some(self.material(c, 0)?),
                "emitter" => emission = Some(self.area_emitter(c)?),
                "medium" => return Err(self.error(c, "participating media are not supported")),
                _ => continue,
            }
            used.set(true);
        }
        self.finish(&props)?;
        // Mitsuba's default BSDF: diffuse, reflectance 0.5.
        let material = match material {
            Some(m) => m,
            None => {
                self.materials.push(Material::Diffuse(DVec3::splat(0.5)));
                self.materials.len() - 1
            }
        };
        if matches!(self.materials[material], Material::Glint(_)) && m.uvs.is_none() {
            return Err(self.error(
                node,
                "a normal-mapped (glint) BSDF needs UVs, the mesh has none",
            ));
        }
        Ok(Shape {
            mesh: m,
            material,
            emission,
        })
    }

    fn area_emitter(&mut self, node: Node<'a, 'i>) -> Result<DVec3, String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        if kind != "area" {
            return Err(self.error(node, "an emitter inside a shape must be type=\"area\""));
        }
        let le = props
            .emission(self, "radiance")?
            .ok_or_else(|| self.error(node, "needs radiance"))?;
        // The shape places an area emitter; its own to_world has no effect, in Mitsuba too.
        props.transform("to_world");
        self.warn_sampling_weight(&props)?;
        self.finish(&props)?;
        radiance(le.to_array(), "radiance").map_err(|e| self.error(node, &e))
    }

    fn emitter(&mut self, node: Node<'a, 'i>) -> Result<Light, String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        let rgb = |s: &mut Self, name: &str| -> Result<DVec3, String> {
            let v = props
                .emission(s, name)?
                .ok_or_else(|| s.error(node, &format!("needs {name}")))?;
            radiance(v.to_array(), name).map_err(|e| s.error(node, &e))
        };
        let light = match kind.as_str() {
            "point" => {
                let to_world = props.transform("to_world").unwrap_or(DMat4::IDENTITY);
                let position = props.vector("position").unwrap_or(DVec3::ZERO);
                let position = to_world.transform_point3(position);
                if !within_coord_bound(position) {
                    return Err(self.error(
                        node,
                        &format!("position {position} is outside ±{MAX_COORD:e}"),
                    ));
                }
                Light::Point {
                    position,
                    intensity: rgb(self, "intensity")?,
                }
            }
            "directional" => {
                let to_world = props.transform("to_world").unwrap_or(DMat4::IDENTITY);
                let d = props.vector("direction").unwrap_or(DVec3::Z);
                let d = to_world.transform_vector3(d).normalize_or_zero();
                if d == DVec3::ZERO {
                    return Err(self.error(node, "direction must be non-zero"));
                }
                Light::Directional {
                    direction: -d,
                    irradiance: rgb(self, "irradiance")?,
                    angular_radius: 0.0,
                }
            }
            "constant" => {
                // Rotating a constant environment changes nothing, in Mitsuba too.
                props.transform("to_world");
                Light::Environment(Arc::new(Environment::Constant {
                    radiance: rgb(self, "radiance")?,
                }))
            }
            "envmap" => {
                let file = props
                    .string(self, "filename")?
                    .ok_or_else(|| self.error(node, "needs <string name=\"filename\">"))?;
                let scale = props.float(self, "scale")?.unwrap_or(1.0);
                if !(0.0..=MAX_ENV_SCALE).contains(&scale) {
                    return Err(
                        self.error(node, &format!("scale must be in [0, {MAX_ENV_SCALE:e}]"))
                    );
                }
                self.warn_ignored(
                    &props,
                    &["mis_compensation"],
                    "it changes how the map is sampled, not what it converges to",
                )?;
                let m = props.transform("to_world").unwrap_or(DMat4::IDENTITY);
                let r = DMat3::from_mat4(m);
                if (r.transpose() * r - DMat3::IDENTITY)
                    .to_cols_array()
                    .iter()
                    .any(|v| v.abs() > 1e-6)
                    || r.determinant() < 0.0
                {
                    return Err(self.error(node, "to_world must be a rotation"));
                }
                let (w, h, pixels) = crate::io::load_environment_map(&self.base.join(&file))
                    .map_err(|e| self.error(node, &e.to_string()))?;
                let pixels = pixels.into_iter().map(|p| p.as_dvec3()).collect();
                let map = EnvironmentMap::new(w, h, pixels, scale, r)
                    .map_err(|e| self.error(node, &e))?;
                if map.max_radiance() > MAX_RADIANCE {
                    return Err(self.error(
                        node,
                        &format!("radiance times scale exceeds {MAX_RADIANCE:e}"),
                    ));
                }
                Light::Environment(Arc::new(Environment::Map(map)))
            }
            other => {
                return Err(self.error(
                    node,
                    &format!(
                        "emitter '{other}' is not supported (point, directional, constant, \
                         envmap; area inside a shape)"
                    ),
                ))
            }
        };
        self.warn_sampling_weight(&props)?;
        self.finish(&props)?;
        Ok(light)
    }

    /// An emitter's `sampling_weight`: a warning (it steers which light is sampled).
    fn warn_sampling_weight(&mut self, props: &Props) -> Result<(), String> {
        self.warn_ignored(
            props,
            &["sampling_weight"],
            "glints samples every light at each shading point; the converged image is the same",
        )
    }

    /// The material index of BSDF `node` (built once per element).
    fn material(&mut self, node: Node<'a, 'i>, depth: usize) -> Result<usize, String> {
        if let Some(&k) = self.material_of.get(&node.id()) {
            return Ok(k);
        }
        let m = self.bsdf(node, depth)?;
        self.materials.push(m);
        let k = self.materials.len() - 1;
        self.material_of.insert(node.id(), k);
        Ok(k)
    }

    /// The single nested BSDF of a wrapper (`twosided`, `normalmap`).
    fn inner_bsdf(&self, props: &Props<'a, 'i>) -> Result<Node<'a, 'i>, String> {
        let mut found = None;
        for (c, used) in &props.children {
            let c2 = self.resolve(*c)?;
            if c2.has_tag_name("bsdf") {
                if found.is_some() {
                    return Err(self.error(*c, "one nested BSDF is supported"));
                }
                used.set(true);
                found = Some(c2);
            }
        }
        found.ok_or_else(|| self.error(props.node, "needs a nested <bsdf>"))
    }

    fn bsdf(&mut self, node: Node<'a, 'i>, depth: usize) -> Result<Material, String> {
        if depth > MAX_PLUGIN_DEPTH {
            return Err(self.error(node, &format!("BSDFs nest deeper than {MAX_PLUGIN_DEPTH}")));
        }
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        let material = match kind.as_str() {
            "twosided" => {
                // Only transmissive BSDFs (not in the subset) see allow_transmission.
                props.bool(self, "allow_transmission")?;
                let inner = self.inner_bsdf(&props)?;
                self.bsdf(inner, depth + 1)?
            }
            "diffuse" => {
                let rho = props
                    .color(self, "reflectance")?
                    .unwrap_or(DVec3::splat(0.5));
                Material::Diffuse(
                    reflectance(rho.to_array(), "reflectance").map_err(|e| self.error(node, &e))?,
                )
            }
            "conductor" | "roughconductor" => {
                let (ior, microfacet) = self.conductor(node, &props, &kind)?;
                Material::Smooth(SmoothConductor {
                    ior,
                    microfacet,
                    base: DVec3::ZERO,
                })
            }
            "plastic" | "roughplastic" => self.plastic(node, &props, &kind)?,
            "normalmap" => self.normal_mapped(node, &props, depth)?,
            other => {
                return Err(self.error(
                    node,
                    &format!(
                        "BSDF '{other}' is not supported (diffuse, conductor, roughconductor, \
                         plastic, roughplastic, twosided, normalmap)"
                    ),
                ))
            }
        };
        self.finish(&props)?;
        Ok(material)
    }

    /// `conductor`/`roughconductor`: the complex IOR and the microfacet lobe.
    fn conductor(
        &mut self,
        node: Node,
        props: &Props,
        kind: &str,
    ) -> Result<(ComplexIor, Microfacet), String> {
        let preset = props.string(self, "material")?;
        let eta = props.color(self, "eta")?;
        let k = props.color(self, "k")?;
        let ior = match (preset, eta, k) {
            (None, None, None) => metal_preset("none").unwrap(),
            (Some(p), None, None) => metal_preset(&p).ok_or_else(|| {
                self.error(
                    node,
                    &format!(
                        "material '{p}' has no preset here (Ag, Al, Au, Cr, Cu, none); give \
                         eta and k"
                    ),
                )
            })?,
            (None, Some(eta), Some(k)) => ComplexIor {
                eta: rgb_in(eta.to_array(), MAX_IOR, "eta").map_err(|e| self.error(node, &e))?,
                k: rgb_in(k.to_array(), MAX_IOR, "k").map_err(|e| self.error(node, &e))?,
            },
            _ => return Err(self.error(node, "give either material or both eta and k")),
        };
        if let Some(s) = props.color(self, "specular_reflectance")? {
            if s != DVec3::ONE {
                return Err(self.error(node, "specular_reflectance other than 1 is not supported"));
            }
        }
        let microfacet = if kind == "roughconductor" {
            self.roughness(node, props)?
        } else {
            Microfacet {
                distribution: Distribution::Beckmann,
                alpha: MIRROR_ALPHA,
            }
        };
        Ok((ior, microfacet))
    }

    /// A rough BSDF's `distribution` and `alpha` (or equal `alpha_u`, `alpha_v`).
    fn roughness(&mut self, node: Node, props: &Props) -> Result<Microfacet, String> {
        let distribution = match props.string(self, "distribution")?.as_deref() {
            None | Some("beckmann") => Distribution::Beckmann,
            Some("ggx") => Distribution::Ggx,
            Some(d) => return Err(self.error(node, &format!("distribution '{d}' (beckmann, ggx)"))),
        };
        let alpha = match (
            props.float(self, "alpha")?,
            props.float(self, "alpha_u")?,
            props.float(self, "alpha_v")?,
        ) {
            (Some(a), None, None) => a,
            (None, None, None) => 0.1,
            (None, Some(u), Some(v)) if u == v => u,
            _ => {
                return Err(self.error(
                    node,
                    "anisotropic roughness is not supported (give alpha, or equal alpha_u and \
                     alpha_v)",
                ))
            }
        };
        if !(MIN_ROUGHNESS..=MAX_ROUGHNESS).contains(&alpha) {
            return Err(self.error(
                node,
                &format!("alpha must be in [{MIN_ROUGHNESS:e}, {MAX_ROUGHNESS}], got {alpha}"),
            ));
        }
        self.warn_unless(
            props,
            "sample_visible",
            true,
            "visible normals are always sampled (only the noise differs)",
        )?;
        Ok(Microfacet {
            distribution,
            alpha,
        })
    }

    /// `plastic`/`roughplastic`: a Lambert base under a smooth or rough dielectric coating,
    /// as Mitsuba computes it ([`Plastic`]); plastic's mirror lobe is α = [`MIRROR_ALPHA`].
    fn plastic(&mut self, node: Node, props: &Props, kind: &str) -> Result<Material, String> {
        let ior = |s: &mut Self, name: &str, default: f64| -> Result<f64, String> {
            match props.entry(name) {
                None => Ok(default),
                Some(e) => {
                    e.used.set(true);
                    match &e.value {
                        Value::Float(v) => Ok(*v),
                        Value::Str(s2) => dielectric_ior(s2).ok_or_else(|| {
                            s.error(
                                e.node,
                                &format!("IOR '{s2}' has no preset here; give a number"),
                            )
                        }),
                        _ => Err(s.error(e.node, "an IOR is a float or a material name")),
                    }
                }
            }
        };
        let int_ior = ior(self, "int_ior", 1.49)?;
        let ext_ior = ior(self, "ext_ior", 1.000277)?;
        let eta = int_ior / ext_ior;
        if !(eta > 0.0 && eta <= MAX_IOR && eta != 1.0) {
            return Err(self.error(
                node,
                &format!("int_ior / ext_ior must be in (0, {MAX_IOR}] and not 1"),
            ));
        }
        let rho = props
            .color(self, "diffuse_reflectance")?
            .unwrap_or(DVec3::splat(0.5));
        let rho =
            reflectance(rho.to_array(), "diffuse_reflectance").map_err(|e| self.error(node, &e))?;
        if let Some(s) = props.color(self, "specular_reflectance")? {
            if s != DVec3::ONE {
                return Err(self.error(node, "specular_reflectance other than 1 is not supported"));
            }
        }
        let nonlinear = props.bool(self, "nonlinear")?.unwrap_or(false);
        let plastic = if kind == "roughplastic" {
            let microfacet = self.roughness(node, props)?;
            Plastic::rough(eta, microfacet, rho, nonlinear)
        } else {
            let mirror = Microfacet {
                distribution: Distribution::Beckmann,
                alpha: MIRROR_ALPHA,
            };
            Plastic::smooth(eta, mirror, rho, nonlinear)
        };
        Ok(Material::Plastic(
            plastic.map_err(|e| self.error(node, &e))?,
        ))
    }

    /// `normalmap` around a (rough) conductor: a glint conductor over the bitmap, with
    /// `σr = α/√2` (docs/mitsuba-import.md).
    fn normal_mapped(
        &mut self,
        node: Node<'a, 'i>,
        props: &Props<'a, 'i>,
        depth: usize,
    ) -> Result<Material, String> {
        let inner = self.inner_bsdf(props)?;
        let inner = self.unwrap_twosided(inner, depth + 1)?;
        let inner_props = self.props(inner)?;
        let inner_kind = self.required(inner, "type")?;
        if inner_kind != "conductor" && inner_kind != "roughconductor" {
            return Err(self.error(
                inner,
                "a normalmap is supported around a conductor or roughconductor only",
            ));
        }
        let (ior, microfacet) = self.conductor(inner, &inner_props, &inner_kind)?;
        self.finish(&inner_props)?;
        let texture = props.object("normalmap").ok_or_else(|| {
            self.error(node, "needs <texture type=\"bitmap\" name=\"normalmap\">")
        })?;
        let texture = self.resolve(texture)?;
        let tex = self.props(texture)?;
        if self.required(texture, "type")? != "bitmap" {
            return Err(self.error(texture, "the normal map must be a bitmap texture"));
        }
        let file = tex
            .string(self, "filename")?
            .ok_or_else(|| self.error(texture, "needs <string name=\"filename\">"))?;
        if !tex.bool(self, "raw")?.unwrap_or(false) {
            self.warn(
                texture,
                "raw = false is ignored: the map is read raw, n = 2·rgb − 1 (Mitsuba would \
                 sRGB-decode an 8-bit map first, which bends its normals; give \
                 <boolean name=\"raw\" value=\"true\"/>)",
            )?;
        }
        if let Some(w) = tex.string(self, "wrap_mode")? {
            if w != "repeat" {
                return Err(self.error(
                    texture,
                    &format!("wrap_mode '{w}' is not supported (repeat)"),
                ));
            }
        }
        self.warn_ignored(
            &tex,
            &["filter_type", "format", "accel"],
            "the P-NDF filters the map itself, in double precision",
        )?;
        // The bitmap's to_uv (Mitsuba keeps its 2-D part: the x, y rows and translation),
        // then a glint plugin's `tiles`.
        let mut uv_transform = UvTransform::IDENTITY;
        if let Some(m) = tex.transform("to_uv") {
            uv_transform = UvTransform {
                linear: DMat2::from_cols(
                    m.x_axis.truncate().truncate(),
                    m.y_axis.truncate().truncate(),
                ),
                offset: m.w_axis.truncate().truncate(),
            };
        }
        if let Some(t) = props.float(self, "tiles")? {
            uv_transform = uv_transform.then(&UvTransform::tiling(DVec2::splat(t)));
        }
        check_uv_transform(&uv_transform)
            .map_err(|e| self.error(texture, &format!("to_uv (with tiles): {e}")))?;
        self.warn_unless(
            props,
            "use_shadowing_function",
            false,
            "glints has no shadow-terminator term (its P-NDF is shadowed by the map's slope \
             statistics instead); on gentle maps it moves Mitsuba's mean by under 0.1 %",
        )?;
        self.warn_unless(
            props,
            "flip_invalid_normals",
            false,
            "glints does not flip normals facing away from the viewer; on gentle maps it \
             moves Mitsuba's mean by under 0.1 %",
        )?;
        self.finish(&tex)?;
        let path = self.base.join(&file);
        let (w, h, _) = image_size(&path).map_err(|e| self.error(texture, &e.to_string()))?;
        if !self.maps.contains_key(&path) {
            // A file shared by several BSDFs is loaded (and counted) once.
            self.texels = self.texels.saturating_add(w.saturating_mul(h));
        }
        if self.texels > MAX_SCENE_TEXELS {
            return Err(self.error(
                texture,
                &format!("the normal maps exceed {MAX_SCENE_TEXELS} texels together"),
            ));
        }
        // Mitsuba decodes n = 2·rgb − 1 whatever the pixel type, in its shading frame
        // (∂p/∂u, n × ∂p/∂u, n): the material's Bitangent::NormalCrossTangent.
        let options = NormalMapOptions {
            encoding: Encoding::Unorm,
            flip_y: false,
            addressing: Addressing::Wrap,
        };
        let map = match self.maps.get(&path) {
            Some(map) => map.clone(),
            None => {
                let start = std::time::Instant::now();
                let map = Arc::new(
                    load_normal_map(&path, &options)
                        .map_err(|e| self.error(texture, &e.to_string()))?,
                );
                self.setup.push(
                    format!("map {} (loaded)", path.display()),
                    start.elapsed().as_secs_f64(),
                );
                self.maps.insert(path.clone(), map.clone());
                map
            }
        };
        let sigma_r = (microfacet.alpha / 2f64.sqrt()).max(MIN_ROUGHNESS);
        let method = self
            .options
            .method
            .unwrap_or(GlintConductor::DEFAULT_METHOD);
        let start = std::time::Instant::now();
        let mut g = GlintConductor::new(ior, map, sigma_r, method, &MethodOptions::default())
            .map_err(|e| self.error(node, &e))?;
        self.setup.push(
            format!("material {} ({method})", path.display()),
            start.elapsed().as_secs_f64(),
        );
        g.uv_transform = uv_transform;
        g.bitangent = Bitangent::NormalCrossTangent;
        Ok(Material::Glint(g))
    }

    /// A `twosided` wrapper's BSDF, or `node` itself.
    fn unwrap_twosided(
        &mut self,
        node: Node<'a, 'i>,
        depth: usize,
    ) -> Result<Node<'a, 'i>, String> {
        if depth > MAX_PLUGIN_DEPTH {
            return Err(self.error(node, &format!("BSDFs nest deeper than {MAX_PLUGIN_DEPTH}")));
        }
        if node.attribute("type") != Some("twosided") {
            return Ok(node);
        }
        let props = self.props(node)?;
        props.bool(self, "allow_transmission")?;
        let inner = self.inner_bsdf(&props)?;
        self.finish(&props)?;
        self.unwrap_twosided(inner, depth + 1)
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

/// The variance `∫ x² f / ∫ f` (pixels²) of a symmetric 1-D filter profile `f` on
/// `[−radius, radius]` (given for `x ≥ 0`), by Simpson's rule on 2000 intervals.
fn filter_variance(f: impl Fn(f64) -> f64, radius: f64) -> f64 {
    const N: usize = 2000;
    let h = radius / N as f64;
    let (mut mass, mut second) = (0.0, 0.0);
    for i in 0..=N {
        let weight = match i {
            0 | N => 1.0,
            _ if i % 2 == 1 => 4.0,
            _ => 2.0,
        };
        let x = i as f64 * h;
        mass += weight * f(x);
        second += weight * x * x * f(x);
    }
    second / mass
}

/// Mitchell and Netravali's cubic filter of parameters `b`, `c` at `x ≥ 0` (radius 2), as
/// Mitsuba evaluates it.
fn mitchell_netravali(x: f64, b: f64, c: f64) -> f64 {
    let (x2, x3) = (x * x, x * x * x);
    if x < 1.0 {
        ((12.0 - 9.0 * b - 6.0 * c) * x3 + (-18.0 + 12.0 * b + 6.0 * c) * x2 + (6.0 - 2.0 * b))
            / 6.0
    } else if x < 2.0 {
        ((-b - 6.0 * c) * x3
            + (6.0 * b + 30.0 * c) * x2
            + (-12.0 * b - 48.0 * c) * x
            + (8.0 * b + 24.0 * c))
            / 6.0
    } else {
        0.0
    }
}

/// A plugin element that nests as a child (a BSDF, an emitter, ...), not as a named
/// parameter the way textures do.
fn is_plugin(node: Node) -> bool {
    matches!(
        node.tag_name().name(),
        "bsdf"
            | "emitter"
            | "film"
            | "sampler"
            | "rfilter"
            | "sensor"
            | "shape"
            | "integrator"
            | "medium"
    )
}

/// Mitsuba's conductor `material` names we have IORs for; `none` is Mitsuba's default, a
/// perfect mirror (`η = 0, k = 1`: `F = 1` at every angle).
fn metal_preset(name: &str) -> Option<ComplexIor> {
    Some(match name {
        "Ag" => Metal::Silver.ior(),
        "Al" => Metal::Aluminium.ior(),
        "Au" => Metal::Gold.ior(),
        "Cr" => Metal::Chromium.ior(),
        "Cu" => Metal::Copper.ior(),
        "none" => ComplexIor {
            eta: DVec3::ZERO,
            k: DVec3::ONE,
        },
        _ => return None,
    })
}

/// A few of Mitsuba's named dielectric IORs.
fn dielectric_ior(name: &str) -> Option<f64> {
    Some(match name {
        "vacuum" => 1.0,
        "air" => 1.000277,
        "water" => 1.333,
        "bk7" => 1.5046,
        "polypropylene" => 1.49,
        "acrylic glass" => 1.49,
        _ => return None,
    })
}

/// Mitsuba's `rectangle`: `[−1, 1]²` in `xy`, normal `+z`, `(u, v) = ((x + 1)/2, (y + 1)/2)`
/// (Mitsuba's `v`; flipped by the caller).
fn rectangle() -> TriangleMesh {
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    TriangleMesh {
        positions: corners.iter().map(|&(x, y)| Vec3::new(x, y, 0.0)).collect(),
        indices: vec![[0, 1, 2], [0, 2, 3]],
        uvs: Some(
            corners
                .iter()
                .map(|&(x, y)| Vec2::new((x + 1.0) / 2.0, (y + 1.0) / 2.0))
                .collect(),
        ),
        normals: Some(vec![Vec3::Z; 4]),
    }
}

/// Mitsuba's `disk`: the unit disk in `xy`, normal `+z`, as `segments` triangles around the
/// centre; `(u, v) = (r, φ/2π)` (Mitsuba's `v`), the centre repeated per triangle.
fn disk(segments: u32) -> TriangleMesh {
    let mut mesh = TriangleMesh {
        positions: Vec::new(),
        indices: Vec::new(),
        uvs: Some(Vec::new()),
        normals: Some(Vec::new()),
    };
    let uvs = mesh.uvs.as_mut().unwrap();
    for i in 0..segments {
        let (f0, f1) = (i as f64 / segments as f64, (i + 1) as f64 / segments as f64);
        let base = mesh.positions.len() as u32;
        mesh.positions.push(Vec3::ZERO);
        uvs.push(Vec2::new(0.0, ((f0 + f1) / 2.0) as f32));
        for f in [f0, f1] {
            let (s, c) = (2.0 * PI * f).sin_cos();
            mesh.positions.push(DVec3::new(c, s, 0.0).as_vec3());
            uvs.push(Vec2::new(1.0, f as f32));
        }
        mesh.indices.push([base, base + 1, base + 2]);
    }
    mesh.normals = Some(vec![Vec3::Z; mesh.positions.len()]);
    mesh
}

/// Reverses every triangle's winding (its geometric normal).
fn reverse_winding(m: &mut TriangleMesh) {
    for t in &mut m.indices {
        t.swap(1, 2);
    }
}
