//! Reading Mitsuba's XML: `<default>`s and `-D` parameters, `$name` substitution, ids and
//! `<ref>`s, a plugin's parameters into [`Props`], and `<transform>`s.

use super::{Entry, Importer, Props, Value};
use crate::limits::MAX_SUBSTITUTED_BYTES;
use glam::{DMat3, DMat4, DVec3};
use roxmltree::Node;
use std::cell::Cell;

impl<'a, 'i> Importer<'a, 'i, '_> {
    pub(super) fn collect_parameters(&mut self, root: Node<'a, 'i>) -> Result<(), String> {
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

    pub(super) fn collect_ids(&mut self, root: Node<'a, 'i>) -> Result<(), String> {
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
    pub(super) fn attr(&self, node: Node, name: &str) -> Result<Option<String>, String> {
        node.attribute(name)
            .map(|v| self.substitute(node, v))
            .transpose()
    }

    pub(super) fn required(&self, node: Node, name: &str) -> Result<String, String> {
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
    pub(super) fn resolve(&self, node: Node<'a, 'i>) -> Result<Node<'a, 'i>, String> {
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
    pub(super) fn props(&mut self, node: Node<'a, 'i>) -> Result<Props<'a, 'i>, String> {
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
    pub(super) fn finish(&mut self, props: &Props) -> Result<(), String> {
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
