//! A small reader for Stanford PLY triangle meshes (ASCII, binary little- and big-endian).
//!
//! Read: the `vertex` element's `x y z` (required), `nx ny nz` and `u v` (or `s t`,
//! `texture_u texture_v`, `texture_s texture_t`) when present, and the `face` element's
//! `vertex_indices` (or `vertex_index`) list, polygons fan-triangulated. Other elements and
//! properties are skipped. UVs are kept as in the file (`v` not flipped), like OBJ's.
//!
//! The usual crate, `ply-rs` 0.1.3, is no longer maintained upstream, hence this reader.
//! Work is bounded by the file size: every element count is checked against the bytes left
//! before anything is allocated.

use super::format::mesh_file_size;
use crate::trace::TriangleMesh;
use glam::{Vec2, Vec3};
use std::path::Path;

/// Largest polygon (vertices per face) read.
pub const MAX_FACE_VERTICES: usize = 1 << 10;

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    Little,
    Big,
}

#[derive(Clone, Copy)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

enum Property {
    Scalar(Scalar, String),
    /// Count type, item type, name.
    List(Scalar, Scalar, String),
}

struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// A cursor over the body, reading scalars in the file's format.
struct Body<'a> {
    data: &'a [u8],
    pos: usize,
    format: Format,
}

impl Body<'_> {
    fn read(&mut self, t: Scalar) -> Result<f64, String> {
        if self.format == Format::Ascii {
            while self.pos < self.data.len() && self.data[self.pos].is_ascii_whitespace() {
                self.pos += 1;
            }
            let start = self.pos;
            while self.pos < self.data.len() && !self.data[self.pos].is_ascii_whitespace() {
                self.pos += 1;
            }
            if start == self.pos {
                return Err("the file ends inside an element".into());
            }
            let word = std::str::from_utf8(&self.data[start..self.pos]).unwrap_or("?");
            return word
                .parse::<f64>()
                .map_err(|_| format!("'{word}' is not a number"));
        }
        let n = t.size();
        let bytes = self
            .data
            .get(self.pos..self.pos + n)
            .ok_or("the file ends inside an element")?;
        self.pos += n;
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(bytes);
        if self.format == Format::Big {
            b[..n].reverse();
        }
        Ok(match t {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(b),
        })
    }

    /// The fewest bytes one instance of `e` takes (lists empty; ASCII: one digit and a
    /// separator per value).
    fn min_element_bytes(&self, e: &Element) -> usize {
        e.properties
            .iter()
            .map(|p| match (p, self.format) {
                (_, Format::Ascii) => 2,
                (Property::Scalar(t, _), _) => t.size(),
                (Property::List(c, _, _), _) => c.size(),
            })
            .sum::<usize>()
            .max(1)
    }
}

/// Parses the header; returns the format, the elements and the body's byte offset.
fn header(data: &[u8]) -> Result<(Format, Vec<Element>, usize), String> {
    let end = data
        .windows(10)
        .position(|w| w == b"end_header")
        .filter(|&p| p < 1 << 20)
        .ok_or("no 'end_header' in the first MiB")?;
    let text = std::str::from_utf8(&data[..end]).map_err(|_| "the header is not text")?;
    let mut lines = text.lines();
    if lines.next().map(str::trim) != Some("ply") {
        return Err("not a PLY file (it does not start with 'ply')".into());
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    for line in lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Little,
                    "binary_big_endian" => Format::Big,
                    _ => return Err(format!("unknown format '{f}'")),
                })
            }
            ["element", name, count] => elements.push(Element {
                name: name.to_string(),
                count: count
                    .parse()
                    .map_err(|_| format!("bad element count '{count}'"))?,
                properties: Vec::new(),
            }),
            ["property", "list", c, t, name] => {
                let (Some(c), Some(t)) = (Scalar::parse(c), Scalar::parse(t)) else {
                    return Err(format!("bad list property types in '{line}'"));
                };
                elements
                    .last_mut()
                    .ok_or("a property before any element")?
                    .properties
                    .push(Property::List(c, t, name.to_string()));
            }
            ["property", t, name] => {
                let t = Scalar::parse(t).ok_or_else(|| format!("unknown type '{t}'"))?;
                elements
                    .last_mut()
                    .ok_or("a property before any element")?
                    .properties
                    .push(Property::Scalar(t, name.to_string()));
            }
            _ => return Err(format!("unexpected header line '{line}'")),
        }
    }
    let format = format.ok_or("no 'format' line")?;
    // The body starts after the newline ending "end_header".
    let mut body = end + 10;
    while body < data.len() && data[body] != b'\n' {
        body += 1;
    }
    Ok((format, elements, body + 1))
}

/// Reads a PLY file's bytes (see the module docs).
pub fn parse_ply(data: &[u8]) -> Result<TriangleMesh, String> {
    let (format, elements, start) = header(data)?;
    let mut body = Body {
        data,
        pos: start.min(data.len()),
        format,
    };
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut indices = Vec::new();
    let mut has_normals = false;
    let mut has_uvs = false;
    let mut vertex_count = None;
    for e in &elements {
        let left = data.len() - body.pos;
        if e.count > left / body.min_element_bytes(e) {
            return Err(format!(
                "element '{}' claims {} items, more than the {left} bytes left can hold",
                e.name, e.count
            ));
        }
        let index_of = |names: &[&str]| {
            e.properties
                .iter()
                .position(|p| matches!(p, Property::Scalar(_, n) if names.contains(&n.as_str())))
        };
        match e.name.as_str() {
            "vertex" => {
                let (Some(x), Some(y), Some(z)) =
                    (index_of(&["x"]), index_of(&["y"]), index_of(&["z"]))
                else {
                    return Err("the vertex element needs x, y and z".into());
                };
                let n = [index_of(&["nx"]), index_of(&["ny"]), index_of(&["nz"])];
                let u = index_of(&["u", "s", "texture_u", "texture_s"]);
                let v = index_of(&["v", "t", "texture_v", "texture_t"]);
                has_normals = n.iter().all(Option::is_some);
                has_uvs = u.is_some() && v.is_some();
                positions.reserve(e.count);
                let mut values = vec![0.0; e.properties.len()];
                for _ in 0..e.count {
                    read_element(&mut body, e, |k, value| values[k] = value)?;
                    positions.push(Vec3::new(
                        values[x] as f32,
                        values[y] as f32,
                        values[z] as f32,
                    ));
                    if let [Some(a), Some(b), Some(c)] = n {
                        normals.push(Vec3::new(
                            values[a] as f32,
                            values[b] as f32,
                            values[c] as f32,
                        ));
                    }
                    if let (Some(a), Some(b)) = (u, v) {
                        uvs.push(Vec2::new(values[a] as f32, values[b] as f32));
                    }
                }
                vertex_count = Some(e.count);
            }
            "face" => {
                let nv = vertex_count.ok_or("the face element comes before the vertices")?;
                let list = e
                    .properties
                    .iter()
                    .position(|p| {
                        matches!(p, Property::List(_, _, n) if n == "vertex_indices" || n == "vertex_index")
                    })
                    .ok_or("the face element has no vertex_indices list")?;
                let mut face = Vec::new();
                for f in 0..e.count {
                    face.clear();
                    let mut bad = None;
                    read_list_element(&mut body, e, list, |i| {
                        if i < 0.0 || i >= nv as f64 || i.fract() != 0.0 {
                            bad = Some(i);
                        }
                        face.push(i as u32);
                    })?;
                    if let Some(i) = bad {
                        return Err(format!("face {f} names vertex {i} of {nv}"));
                    }
                    for k in 1..face.len().saturating_sub(1) {
                        indices.push([face[0], face[k], face[k + 1]]);
                    }
                }
            }
            _ => {
                for _ in 0..e.count {
                    read_element(&mut body, e, |_, _| {})?;
                }
            }
        }
    }
    if indices.is_empty() {
        return Err("it has no triangles".into());
    }
    Ok(TriangleMesh {
        positions,
        indices,
        uvs: has_uvs.then_some(uvs),
        normals: has_normals.then_some(normals),
    })
}

/// Reads one instance of `e`, handing each scalar property's value (by index) to `scalar`;
/// lists are skipped.
fn read_element(
    body: &mut Body,
    e: &Element,
    mut scalar: impl FnMut(usize, f64),
) -> Result<(), String> {
    for (k, p) in e.properties.iter().enumerate() {
        match p {
            Property::Scalar(t, _) => scalar(k, body.read(*t)?),
            Property::List(c, t, _) => {
                let n = list_length(body, *c)?;
                for _ in 0..n {
                    body.read(*t)?;
                }
            }
        }
    }
    Ok(())
}

/// Reads one instance of `e`, handing the items of list property `list` to `item`.
fn read_list_element(
    body: &mut Body,
    e: &Element,
    list: usize,
    mut item: impl FnMut(f64),
) -> Result<(), String> {
    for (k, p) in e.properties.iter().enumerate() {
        match p {
            Property::Scalar(t, _) => {
                body.read(*t)?;
            }
            Property::List(c, t, _) => {
                let n = list_length(body, *c)?;
                for _ in 0..n {
                    let v = body.read(*t)?;
                    if k == list {
                        item(v);
                    }
                }
            }
        }
    }
    Ok(())
}

fn list_length(body: &mut Body, count_type: Scalar) -> Result<usize, String> {
    let n = body.read(count_type)?;
    if !(0.0..=MAX_FACE_VERTICES as f64).contains(&n) || n.fract() != 0.0 {
        return Err(format!(
            "a list of {n} items (at most {MAX_FACE_VERTICES} are read)"
        ));
    }
    Ok(n as usize)
}

/// Loads a PLY file (a regular file of at most [`crate::limits::MAX_SCENE_MESH_BYTES`]).
pub fn load_ply(path: &Path) -> Result<TriangleMesh, String> {
    mesh_file_size(path)?;
    let data =
        std::fs::read(path).map_err(|e| format!("cannot load PLY '{}': {e}", path.display()))?;
    parse_ply(&data).map_err(|e| format!("cannot load PLY '{}': {e}", path.display()))
}
