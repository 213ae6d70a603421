//! Wavefront OBJ files: one merged mesh, or one mesh per `usemtl` name.
//!
//! The file is read once, line by line through a buffer (never whole), as tobj 4 reads it
//! with `single_index` and `triangulate` (points and lines ignored): `v` (`x y z`, an
//! optional `w` dividing them, or an RGB colour, ignored), `vt` (`u v`, more ignored), `vn`,
//! `f` and `l` (`v`, `v/vt`, `v//vn` or `v/vt/vn`, 1-based or negative, relative to the
//! vertices read so far; polygons fan-triangulated, faces of one or two vertices dropped),
//! `o` and `g` (a new model once the current one has faces), `usemtl` (a new model when the
//! name changes after faces); other lines are ignored. Every number must be finite as an
//! `f32` (NaN, `inf` and `1e39` are refused, unlike tobj); an error names the file and line. Each model's face vertices become
//! vertices in order of first use, one per distinct `v/vt/vn` triple, resolved when the
//! model ends (so a face may name a vertex defined later in its model), as tobj does.

use super::format::mesh_file_size;
use crate::trace::TriangleMesh;
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::io::BufRead;
use std::path::Path;

/// Loads every model of a Wavefront OBJ file into one triangle mesh (triangulated, one
/// index per vertex), whatever their `usemtl` materials. UVs and normals are kept when every
/// model with triangles has them. Only regular files of at most
/// [`crate::limits::MAX_SCENE_MESH_BYTES`] are read.
pub fn load_obj(path: &Path) -> Result<TriangleMesh, String> {
    let (models, _) = obj_models(path)?;
    merge_models(path, models.into_iter())
}

/// The faces of an OBJ file that share one `usemtl` name.
#[derive(Clone, Debug)]
pub struct ObjPart {
    /// The `usemtl` name in force for these faces (`None`: before any `usemtl`).
    pub usemtl: Option<String>,
    pub mesh: TriangleMesh,
}

/// [`load_obj`] split by material: one part per distinct `usemtl` name (and one for faces
/// before any `usemtl`), in order of first use. The names are the OBJ's own; `mtllib` files
/// are not read (a scene maps the names to its materials). UVs and normals are kept per part
/// when every model of the part with triangles has them.
pub fn load_obj_parts(path: &Path) -> Result<Vec<ObjPart>, String> {
    let (models, names) = obj_models(path)?;
    let mut order: Vec<Option<usize>> = Vec::new();
    for m in &models {
        if !m.indices.is_empty() && !order.contains(&m.material) {
            order.push(m.material);
        }
    }
    if order.is_empty() {
        return Err(format!("OBJ '{}' has no triangles", path.display()));
    }
    let mut models: Vec<Option<Model>> = models.into_iter().map(Some).collect();
    order
        .into_iter()
        .map(|material| {
            let mine = models
                .iter_mut()
                .filter(|m| m.as_ref().is_some_and(|m| m.material == material))
                .filter_map(Option::take);
            let mesh = merge_models(path, mine)?;
            Ok(ObjPart {
                usemtl: material.map(|k| names[k].clone()),
                mesh,
            })
        })
        .collect()
}

/// One model: the faces between two model boundaries, with their vertices.
struct Model {
    /// Index of the `usemtl` name in force (into the names [`obj_models`] returns).
    material: Option<usize>,
    positions: Vec<Vec3>,
    uvs: Vec<Vec2>,
    normals: Vec<Vec3>,
    indices: Vec<[u32; 3]>,
}

/// A face vertex's `v/vt/vn` indices, 0-based; [`MISSING`] for an absent `vt` or `vn`.
type Corner = [u32; 3];

/// An absent index (`v//vn`'s `vt`), as tobj reads an index that resolves to −1.
const MISSING: u32 = u32::MAX;
/// An index that resolves below −1 or beyond `u32`: out of bounds for any file.
const OUT_OF_RANGE: u32 = u32::MAX - 1;

/// The reading state: the attributes read so far and the current model's faces.
struct Reader {
    positions: Vec<Vec3>,
    uvs: Vec<Vec2>,
    normals: Vec<Vec3>,
    /// The current model's triangles, three corners each.
    corners: Vec<Corner>,
    /// Whether the current model has faces (of any size: tobj counts points and lines).
    has_faces: bool,
    material: Option<usize>,
    names: Vec<String>,
    name_ids: HashMap<String, usize>,
    models: Vec<Model>,
    /// A face's corners while its line is read.
    face: Vec<Corner>,
    /// Per position, the current model's first vertex of it ([`NO_VERTEX`] when none; reset
    /// after each model, position by position).
    first: Vec<u32>,
    /// Per attribute (`v`, `vt`, `vn`): the largest index the current model's faces name
    /// and the line that names it first, checked when the model ends (a face may name a
    /// vertex defined after it).
    named: [Option<(u32, usize)>; 3],
}

/// What a face vertex's three indices name, for errors.
const ATTRIBUTES: [&str; 3] = ["vertex", "texture coordinate", "normal"];

/// No vertex (in [`Reader::first`] and the vertex chains of [`Reader::end_model`]).
const NO_VERTEX: u32 = u32::MAX;

/// The models of an OBJ file and its `usemtl` names in order of first use.
fn obj_models(path: &Path) -> Result<(Vec<Model>, Vec<String>), String> {
    mesh_file_size(path)?;
    let cannot = |e: &dyn std::fmt::Display| format!("cannot load OBJ '{}': {e}", path.display());
    let file = std::fs::File::open(path).map_err(|e| cannot(&e))?;
    let mut input = std::io::BufReader::with_capacity(1 << 18, file);
    let mut r = Reader {
        positions: Vec::new(),
        uvs: Vec::new(),
        normals: Vec::new(),
        corners: Vec::new(),
        has_faces: false,
        material: None,
        names: Vec::new(),
        name_ids: HashMap::new(),
        models: Vec::new(),
        face: Vec::new(),
        first: Vec::new(),
        named: [None; 3],
    };
    let mut bytes = Vec::new();
    let mut number = 0usize;
    loop {
        bytes.clear();
        if input
            .read_until(b'\n', &mut bytes)
            .map_err(|e| cannot(&e))?
            == 0
        {
            break;
        }
        number += 1;
        // As `BufRead::lines`: without the '\n' or "\r\n" that ends it.
        if bytes.last() == Some(&b'\n') {
            bytes.pop();
            if bytes.last() == Some(&b'\r') {
                bytes.pop();
            }
        }
        let line = std::str::from_utf8(&bytes)
            .map_err(|_| cannot(&format_args!("line {number} is not UTF-8 text")))?;
        let read = if line.is_ascii() {
            r.line(number, line, AsciiWords { line, at: 0 })
        } else {
            r.line(number, line, line.split_whitespace())
        };
        read.map_err(|e| cannot(&format_args!("line {number}: {e}")))?;
    }
    r.end_model().map_err(|e| cannot(&e))?;
    Ok((r.models, r.names))
}

/// The words of an ASCII line, split where `str::split_whitespace` splits it (its ASCII
/// whitespace: tab, line feed, vertical tab, form feed, carriage return, space), byte by
/// byte.
struct AsciiWords<'a> {
    line: &'a str,
    at: usize,
}

impl<'a> Iterator for AsciiWords<'a> {
    type Item = &'a str;

    #[inline]
    fn next(&mut self) -> Option<&'a str> {
        let bytes = self.line.as_bytes();
        let space = |b: u8| matches!(b, b'\t' | b'\n' | 0x0B | 0x0C | b'\r' | b' ');
        while self.at < bytes.len() && space(bytes[self.at]) {
            self.at += 1;
        }
        let start = self.at;
        while self.at < bytes.len() && !space(bytes[self.at]) {
            self.at += 1;
        }
        (self.at > start).then(|| &self.line[start..self.at])
    }
}

/// Parses `out.len()` finite floats from `words` into `out`, the values of a `what` (`a
/// vertex needs three numbers`, `normal: 'x' is not a finite number` otherwise).
fn floats<'a>(
    words: &mut impl Iterator<Item = &'a str>,
    out: &mut [f32],
    what: &str,
) -> Result<(), String> {
    const COUNTS: [&str; 4] = ["", "one number", "two numbers", "three numbers"];
    let needs = COUNTS[out.len().min(3)];
    for v in out.iter_mut() {
        let word = words
            .next()
            .ok_or_else(|| format!("a {what} needs {needs}"))?;
        *v = match word.parse::<f32>() {
            Ok(x) if x.is_finite() => x,
            _ => return Err(format!("{what}: '{word}' is not a finite number")),
        };
    }
    Ok(())
}

impl Reader {
    /// Reads line `number` (without its line end), split into `w`, its words.
    fn line<'a>(
        &mut self,
        number: usize,
        line: &str,
        mut w: impl Iterator<Item = &'a str>,
    ) -> Result<(), String> {
        match w.next() {
            None | Some("#") => {}
            Some("v") => {
                let mut p = [0.0f32; 3];
                floats(&mut w, &mut p, "vertex")?;
                match (w.next(), w.next(), w.next(), w.next()) {
                    (None, ..) => {}
                    (Some(weight), None, ..) => {
                        let weight = match weight.parse::<f32>() {
                            Ok(x) if x.is_finite() => x,
                            _ => {
                                return Err(format!(
                                    "vertex weight '{weight}' is not a finite number"
                                ))
                            }
                        };
                        if weight == 0.0 {
                            return Err("a vertex weight of 0".into());
                        }
                        // tobj divides the three coordinates in this order.
                        for c in p.iter_mut().rev() {
                            *c /= weight;
                        }
                    }
                    // A vertex colour: read past (unused), three numbers only.
                    (Some(_), Some(_), Some(_), None) => {}
                    _ => return Err("a vertex has a weight or a colour, not both".into()),
                }
                self.positions.push(Vec3::from_array(p));
            }
            Some("vt") => {
                let mut t = [0.0f32; 2];
                floats(&mut w, &mut t, "texture coordinate")?;
                self.uvs.push(Vec2::from_array(t));
            }
            Some("vn") => {
                let mut n = [0.0f32; 3];
                floats(&mut w, &mut n, "normal")?;
                self.normals.push(Vec3::from_array(n));
            }
            Some("f") | Some("l") => {
                self.face.clear();
                let counts = [self.positions.len(), self.uvs.len(), self.normals.len()];
                for word in w {
                    let corner = corner(word, counts)
                        .ok_or_else(|| format!("'{word}' is not a face vertex"))?;
                    self.face.push(corner);
                }
                if self.face.is_empty() {
                    return Err("a face without vertices".into());
                }
                self.has_faces = true;
                // Points and lines are dropped unread (as tobj drops them): only a polygon's
                // indices are checked.
                if self.face.len() >= 3 {
                    for corner in &self.face {
                        for (k, &i) in corner.iter().enumerate() {
                            if i == OUT_OF_RANGE {
                                return Err(self.missing(ATTRIBUTES[k], i, counts[k]));
                            }
                            if i != MISSING && !self.named[k].is_some_and(|(most, _)| i <= most) {
                                self.named[k] = Some((i, number));
                            }
                        }
                    }
                }
                // Fan-triangulated.
                for k in 1..self.face.len().saturating_sub(1) {
                    let (a, b, c) = (self.face[0], self.face[k], self.face[k + 1]);
                    self.corners.extend([a, b, c]);
                }
            }
            Some("o") | Some("g") => {
                if self.has_faces {
                    self.end_model()?;
                }
            }
            Some("usemtl") => {
                // tobj's reading of the name: everything after the line's first space.
                let name = line.split_once(' ').unwrap_or_default().1.trim();
                if name.is_empty() {
                    return Err("usemtl without a name".into());
                }
                let next = self.names.len();
                let id = *self.name_ids.entry(name.to_string()).or_insert(next);
                if id == next {
                    self.names.push(name.to_string());
                }
                if self.material != Some(id) && self.has_faces {
                    self.end_model()?;
                }
                self.material = Some(id);
            }
            Some(_) => {}
        }
        Ok(())
    }

    /// Ends the current model: its face vertices resolved into vertices, one per distinct
    /// corner in order of first use. The distinct corners are found per position: each
    /// position's first vertex, and a chain through the later vertices of that position
    /// (UV and normal seams), so the lookup is an array access, not a hash.
    fn end_model(&mut self) -> Result<(), String> {
        const NONE: u32 = NO_VERTEX;
        // Every index named is checked against the attributes read by now (a `vt` or `vn`
        // only when the file has some: tobj ignores them otherwise).
        let counts = [self.positions.len(), self.uvs.len(), self.normals.len()];
        for k in 0..3 {
            match self.named[k] {
                Some((i, line)) if i as usize >= counts[k] && (k == 0 || counts[k] > 0) => {
                    return Err(format!(
                        "line {line}: {}",
                        self.missing(ATTRIBUTES[k], i, counts[k])
                    ));
                }
                _ => {}
            }
        }
        self.named = [None; 3];
        let corners = std::mem::take(&mut self.corners);
        let mut model = Model {
            material: self.material,
            positions: Vec::new(),
            uvs: Vec::new(),
            normals: Vec::new(),
            indices: Vec::with_capacity(corners.len() / 3),
        };
        // Per position: its first vertex; per vertex: its corner and the next vertex of
        // the same position.
        let mut first = std::mem::take(&mut self.first);
        if !corners.is_empty() {
            first.resize(self.positions.len().max(first.len()), NONE);
        }
        let mut vertices: Vec<(Corner, u32)> = Vec::new();
        let mut triangle = [0u32; 3];
        for (k, &c) in corners.iter().enumerate() {
            let slot = first
                .get_mut(c[0] as usize)
                .ok_or_else(|| self.missing("vertex", c[0], self.positions.len()))?;
            let mut i = *slot;
            let mut last = None;
            while i != NONE && vertices[i as usize].0 != c {
                last = Some(i);
                i = vertices[i as usize].1;
            }
            if i == NONE {
                i = u32::try_from(vertices.len()).map_err(|_| "too many vertices")?;
                match last {
                    Some(l) => vertices[l as usize].1 = i,
                    None => *slot = i,
                }
                vertices.push((c, NONE));
                self.push_vertex(&mut model, c)?;
            }
            triangle[k % 3] = i;
            if k % 3 == 2 {
                model.indices.push(triangle);
            }
        }
        for (c, _) in &vertices {
            first[c[0] as usize] = NONE;
        }
        self.first = first;
        self.models.push(model);
        self.has_faces = false;
        self.corners = corners;
        self.corners.clear();
        Ok(())
    }

    /// "a face names vertex 7 of 5" for 0-based index `i` of `count` `what`s (an index
    /// beyond any file, [`OUT_OF_RANGE`]: "a face names a vertex outside the 5").
    fn missing(&self, what: &str, i: u32, count: usize) -> String {
        if i == OUT_OF_RANGE {
            format!("a face names a {what} outside the {count}")
        } else {
            format!("a face names {what} {} of {count}", i as i64 + 1)
        }
    }

    /// Appends corner `c`'s position, and its UV and normal when the file has them and `c`
    /// names them, to `model`.
    fn push_vertex(&self, model: &mut Model, [v, vt, vn]: Corner) -> Result<(), String> {
        let p = self.positions.get(v as usize);
        model
            .positions
            .push(*p.ok_or_else(|| self.missing("vertex", v, self.positions.len()))?);
        if !self.uvs.is_empty() && vt != MISSING {
            let t = self.uvs.get(vt as usize);
            let what = "texture coordinate";
            model
                .uvs
                .push(*t.ok_or_else(|| self.missing(what, vt, self.uvs.len()))?);
        }
        if !self.normals.is_empty() && vn != MISSING {
            let n = self.normals.get(vn as usize);
            model
                .normals
                .push(*n.ok_or_else(|| self.missing("normal", vn, self.normals.len()))?);
        }
        Ok(())
    }
}

/// A face vertex `v`, `v/vt`, `v//vn` or `v/vt/vn` (each 1-based, or negative: relative to
/// `counts`, the positions, UVs and normals read so far), 0-based; `None` if malformed.
fn corner(word: &str, counts: [usize; 3]) -> Option<Corner> {
    let mut c = [MISSING; 3];
    for (k, part) in word.as_bytes().split(|&b| b == b'/').enumerate() {
        if part.is_empty() {
            // `v//vn`: no texture coordinate.
            continue;
        }
        let x = integer(part)?;
        let i = if x < 0 {
            counts[k.min(2)] as i64 + x
        } else {
            x - 1
        };
        *c.get_mut(k)? = match i {
            -1 => MISSING,
            i if i < -1 || i >= OUT_OF_RANGE as i64 => OUT_OF_RANGE,
            i => i as u32,
        };
    }
    Some(c)
}

/// A decimal integer with an optional sign, as `i64::from_str` reads it; `None` if
/// malformed or out of range.
fn integer(digits: &[u8]) -> Option<i64> {
    let (negative, digits) = match digits {
        [b'-', rest @ ..] => (true, rest),
        [b'+', rest @ ..] => (false, rest),
        _ => (false, digits),
    };
    if digits.is_empty() {
        return None;
    }
    let mut x: i64 = 0;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        let d = (d - b'0') as i64;
        x = x.checked_mul(10)?;
        x = if negative {
            x.checked_sub(d)?
        } else {
            x.checked_add(d)?
        };
    }
    Some(x)
}

/// `models` merged into one mesh; UVs and normals kept when every model with triangles has
/// them (for every vertex).
fn merge_models(path: &Path, models: impl Iterator<Item = Model>) -> Result<TriangleMesh, String> {
    let models: Vec<Model> = models.filter(|m| !m.indices.is_empty()).collect();
    if models.is_empty() {
        return Err(format!("OBJ '{}' has no triangles", path.display()));
    }
    let complete = |m: &Model, len: usize| {
        if len == 0 || len == m.positions.len() {
            Ok(len > 0)
        } else {
            Err(format!(
                "OBJ '{}': some face vertices have texture coordinates or normals and others \
                 none",
                path.display()
            ))
        }
    };
    let mut all_uv = true;
    let mut all_n = true;
    for m in &models {
        all_uv &= complete(m, m.uvs.len())?;
        all_n &= complete(m, m.normals.len())?;
    }
    let mut models = models.into_iter();
    let first = models.next().expect("a model with triangles");
    let mut mesh = TriangleMesh {
        positions: first.positions,
        indices: first.indices,
        uvs: all_uv.then_some(first.uvs),
        normals: all_n.then_some(first.normals),
    };
    for m in models {
        let base = u32::try_from(mesh.positions.len())
            .map_err(|_| format!("OBJ '{}' has too many vertices", path.display()))?;
        mesh.positions.extend(m.positions);
        if let Some(uvs) = mesh.uvs.as_mut() {
            uvs.extend(m.uvs);
        }
        if let Some(ns) = mesh.normals.as_mut() {
            ns.extend(m.normals);
        }
        mesh.indices
            .extend(m.indices.iter().map(|t| t.map(|i| base + i)));
    }
    Ok(mesh)
}
