//! A small reader for Stanford PLY triangle meshes (ASCII, binary little- and big-endian).
//!
//! Read: the `vertex` element's `x y z` (required), `nx ny nz` and `u v` (or `s t`,
//! `texture_u texture_v`, `texture_s texture_t`) when present, and the `face` element's
//! `vertex_indices` (or `vertex_index`) list, polygons fan-triangulated. Other elements and
//! properties are skipped. UVs are kept as in the file (`v` not flipped), like OBJ's. A
//! vertex value that is not finite as a float (NaN, infinite, beyond `f32`) is refused.
//!
//! The usual crate, `ply-rs` 0.1.3, is no longer maintained upstream, hence this reader.
//! Work is bounded by the file size: every element count is checked against the bytes left
//! before anything is allocated. A file is read through a buffer, never whole: binary
//! elements without lists a record at a time, binary lists whole.

use super::format::mesh_file_size;
use crate::trace::TriangleMesh;
use glam::{Vec2, Vec3};
use std::io::{BufRead, Read};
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

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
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

/// The body: the bytes after the header, read through a buffer (never whole), scalars in
/// the file's format.
struct Body<R> {
    input: R,
    /// Bytes of the file not yet read.
    left: u64,
    format: Format,
    /// Bytes of a value or record that straddles the buffer's end.
    scratch: Vec<u8>,
    /// ASCII: text read ahead, parsed up to `at`; `ended` once the input has no more.
    text: Vec<u8>,
    at: usize,
    ended: bool,
}

/// What a read past the file's end reports.
const ENDS_INSIDE: &str = "the file ends inside an element";

/// `b` (at least `t.size()` bytes) as a value of type `t` in byte order `format`.
#[inline]
fn decode(t: Scalar, b: &[u8], format: Format) -> f64 {
    let n = t.size();
    let mut a = [0u8; 8];
    a[..n].copy_from_slice(&b[..n]);
    if format == Format::Big {
        a[..n].reverse();
    }
    match t {
        Scalar::I8 => a[0] as i8 as f64,
        Scalar::U8 => a[0] as f64,
        Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
        Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
        Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
        Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
        Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
        Scalar::F64 => f64::from_le_bytes(a),
    }
}

impl<R: BufRead> Body<R> {
    /// The buffered bytes (refilled when empty).
    fn buffer(&mut self) -> Result<&[u8], String> {
        self.input.fill_buf().map_err(|e| e.to_string())
    }

    fn consume(&mut self, n: usize) {
        self.input.consume(n);
        self.left = self.left.saturating_sub(n as u64);
    }

    /// Hands `f` the next `n` bytes of the body, consumed.
    #[inline]
    fn bytes<T>(&mut self, n: usize, f: impl FnOnce(&[u8]) -> T) -> Result<T, String> {
        let buf = self.buffer()?;
        if buf.len() >= n {
            let out = f(&buf[..n]);
            self.consume(n);
            return Ok(out);
        }
        self.scratch.resize(n, 0);
        self.input
            .read_exact(&mut self.scratch)
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::UnexpectedEof => ENDS_INSIDE.to_string(),
                _ => e.to_string(),
            })?;
        self.left = self.left.saturating_sub(n as u64);
        Ok(f(&self.scratch))
    }

    /// The next ASCII word, parsed as a number (of an integer type: `integer`).
    fn word(&mut self, integer: bool) -> Result<f64, String> {
        let space = |b: u8| b.is_ascii_whitespace();
        loop {
            let text = &self.text;
            let mut at = self.at;
            while at < text.len() && space(text[at]) {
                at += 1;
            }
            self.at = at;
            if at < text.len() {
                let mut end = at;
                while end < text.len() && !space(text[end]) {
                    end += 1;
                }
                // A word that reaches the end of the text read may go on past it.
                if end < text.len() || self.ended {
                    self.at = end;
                    return number(&text[at..end], integer);
                }
            } else if self.ended {
                return Err(ENDS_INSIDE.into());
            }
            self.read_text()?;
        }
    }

    /// Reads more of an ASCII body into `text`, after what is left of it unread.
    fn read_text(&mut self) -> Result<(), String> {
        const CHUNK: usize = 1 << 18;
        self.text.drain(..self.at);
        self.at = 0;
        let old = self.text.len();
        self.text.resize(old + CHUNK, 0);
        let n = loop {
            match self.input.read(&mut self.text[old..]) {
                Ok(n) => break n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e.to_string()),
            }
        };
        self.text.truncate(old + n);
        self.left = self.left.saturating_sub(n as u64);
        self.ended = n == 0;
        Ok(())
    }

    /// Bytes of the body not yet parsed.
    fn unread(&self) -> u64 {
        self.left + (self.text.len() - self.at) as u64
    }

    /// The next value, of type `t`.
    #[inline]
    fn read(&mut self, t: Scalar) -> Result<f64, String> {
        match self.format {
            Format::Ascii => self.word(t.is_integer()),
            format => self.bytes(t.size(), |b| decode(t, b, format)),
        }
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

/// An ASCII word as a number, as `f64::from_str` reads it. A value of an integer type
/// (`integer`) written as at most 15 digits (exact in an `f64`) is read digit by digit.
fn number(word: &[u8], integer: bool) -> Result<f64, String> {
    if integer && (1..=15).contains(&word.len()) && word.iter().all(u8::is_ascii_digit) {
        let value = word.iter().fold(0u64, |v, d| 10 * v + (d - b'0') as u64);
        return Ok(value as f64);
    }
    let word = std::str::from_utf8(word).unwrap_or("?");
    word.parse::<f64>()
        .map_err(|_| format!("'{word}' is not a number"))
}

/// The most header bytes read: `end_header` must start within the first MiB.
const MAX_HEADER: usize = 1 << 20;

/// Reads the header from `input` (up to its `end_header` line, consumed); returns the
/// format, the elements and the header's length in bytes.
fn header(input: &mut impl BufRead) -> Result<(Format, Vec<Element>, usize), String> {
    let mut head = Vec::new();
    let mut read = 0;
    let end = loop {
        let start = head.len();
        let limit = (MAX_HEADER + 16 - read) as u64;
        let n = input
            .by_ref()
            .take(limit)
            .read_until(b'\n', &mut head)
            .map_err(|e| e.to_string())?;
        read += n;
        let found = head[start..]
            .windows(10)
            .position(|w| w == b"end_header")
            .map(|p| start + p);
        match found {
            Some(p) if p < MAX_HEADER => break p,
            _ if n == 0 || read >= MAX_HEADER + 10 || found.is_some() => {
                return Err("no 'end_header' in the first MiB".into())
            }
            _ => {}
        }
    };
    let (format, elements) = header_fields(&head[..end])?;
    Ok((format, elements, read))
}

/// The format and elements a header's text (before `end_header`) declares.
fn header_fields(head: &[u8]) -> Result<(Format, Vec<Element>), String> {
    let text = std::str::from_utf8(head).map_err(|_| "the header is not text")?;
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
    Ok((format.ok_or("no 'format' line")?, elements))
}

/// Reads a PLY file's bytes (see the module docs).
pub fn parse_ply(data: &[u8]) -> Result<TriangleMesh, String> {
    read_ply(data, data.len() as u64)
}

/// Reads a PLY file of `len` bytes from `input` (see the module docs).
fn read_ply(mut input: impl BufRead, len: u64) -> Result<TriangleMesh, String> {
    let (format, elements, head) = header(&mut input)?;
    let mut body = Body {
        input,
        left: len.saturating_sub(head as u64),
        format,
        scratch: Vec::new(),
        text: Vec::new(),
        at: 0,
        ended: false,
    };
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut indices = Vec::new();
    let mut has_normals = false;
    let mut has_uvs = false;
    let mut vertex_count = None;
    for e in &elements {
        let left = usize::try_from(body.unread()).unwrap_or(usize::MAX);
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
                normals.reserve(if has_normals { e.count } else { 0 });
                uvs.reserve(if has_uvs { e.count } else { 0 });
                let mut values = vec![0.0; e.properties.len()];
                let mut vertex = |values: &[f64]| {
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
                };
                match fixed_record(e, format) {
                    // Binary and no lists: a record of fixed size, read whole.
                    Some((size, offsets)) => {
                        for _ in 0..e.count {
                            body.bytes(size, |record| {
                                for (k, (t, at)) in offsets.iter().enumerate() {
                                    values[k] = decode(*t, &record[*at..], format);
                                }
                            })?;
                            vertex(&values);
                        }
                    }
                    None => {
                        for _ in 0..e.count {
                            read_element(&mut body, e, |k, value| values[k] = value)?;
                            vertex(&values);
                        }
                    }
                }
                let finite = |p: &[Vec3]| p.iter().position(|v| !v.is_finite());
                let bad_uv = uvs.iter().position(|t: &Vec2| !t.is_finite());
                if let Some((i, what)) = finite(&positions)
                    .map(|i| (i, "position"))
                    .or(finite(&normals).map(|i| (i, "normal")))
                    .or(bad_uv.map(|i| (i, "UV")))
                {
                    return Err(format!("vertex {i}'s {what} is not finite (as a float)"));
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
                indices.reserve(e.count);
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

/// For a binary element without lists: its record's size and each property's type and
/// byte offset in it.
fn fixed_record(e: &Element, format: Format) -> Option<(usize, Vec<(Scalar, usize)>)> {
    if format == Format::Ascii {
        return None;
    }
    let mut size = 0;
    let mut offsets = Vec::new();
    for p in &e.properties {
        let Property::Scalar(t, _) = p else {
            return None;
        };
        offsets.push((*t, size));
        size += t.size();
    }
    Some((size, offsets))
}

/// Reads one instance of `e`, handing each scalar property's value (by index) to `scalar`;
/// lists are skipped.
fn read_element<R: BufRead>(
    body: &mut Body<R>,
    e: &Element,
    mut scalar: impl FnMut(usize, f64),
) -> Result<(), String> {
    for (k, p) in e.properties.iter().enumerate() {
        match p {
            Property::Scalar(t, _) => scalar(k, body.read(*t)?),
            Property::List(c, t, _) => {
                let n = list_length(body, *c)?;
                read_list(body, *t, n, |_| {})?;
            }
        }
    }
    Ok(())
}

/// Reads one instance of `e`, handing the items of list property `list` to `item`.
fn read_list_element<R: BufRead>(
    body: &mut Body<R>,
    e: &Element,
    list: usize,
    mut item: impl FnMut(f64),
) -> Result<(), String> {
    for (k, p) in e.properties.iter().enumerate() {
        match p {
            Property::Scalar(t, _) => {
                body.read(*t)?;
            }
            Property::List(c, t, _) if k == list => read_whole_list(body, *c, *t, &mut item)?,
            Property::List(c, t, _) => read_whole_list(body, *c, *t, |_| {})?,
        }
    }
    Ok(())
}

/// Reads a list (its length of type `c`, its items of type `t`), handing each item to
/// `item`: in a binary body whose buffer holds the whole list, straight from the buffer.
fn read_whole_list<R: BufRead>(
    body: &mut Body<R>,
    c: Scalar,
    t: Scalar,
    mut item: impl FnMut(f64),
) -> Result<(), String> {
    let format = body.format;
    if format != Format::Ascii {
        let buf = body.buffer()?;
        if buf.len() >= c.size() {
            let n = checked_length(decode(c, buf, format))?;
            let end = c.size() + n * t.size();
            if buf.len() >= end {
                for v in buf[c.size()..end].chunks_exact(t.size()) {
                    item(decode(t, v, format));
                }
                body.consume(end);
                return Ok(());
            }
        }
    }
    let n = list_length(body, c)?;
    read_list(body, t, n, item)
}

/// Reads `n` items of type `t`, handing each to `item` (binary: all `n` at once).
fn read_list<R: BufRead>(
    body: &mut Body<R>,
    t: Scalar,
    n: usize,
    mut item: impl FnMut(f64),
) -> Result<(), String> {
    match body.format {
        Format::Ascii => {
            for _ in 0..n {
                item(body.word(t.is_integer())?);
            }
            Ok(())
        }
        format => body.bytes(n * t.size(), |b| {
            for v in b.chunks_exact(t.size()) {
                item(decode(t, v, format));
            }
        }),
    }
}

fn list_length<R: BufRead>(body: &mut Body<R>, count_type: Scalar) -> Result<usize, String> {
    checked_length(body.read(count_type)?)
}

/// A list's length `n` as read, checked: a whole number of at most [`MAX_FACE_VERTICES`].
fn checked_length(n: f64) -> Result<usize, String> {
    if !(0.0..=MAX_FACE_VERTICES as f64).contains(&n) || n.fract() != 0.0 {
        return Err(format!(
            "a list of {n} items (at most {MAX_FACE_VERTICES} are read)"
        ));
    }
    Ok(n as usize)
}

/// Loads a PLY file (a regular file of at most [`crate::limits::MAX_SCENE_MESH_BYTES`]),
/// read through a buffer.
pub fn load_ply(path: &Path) -> Result<TriangleMesh, String> {
    let len = mesh_file_size(path)?;
    let cannot = |e: &dyn std::fmt::Display| format!("cannot load PLY '{}': {e}", path.display());
    let file = std::fs::File::open(path).map_err(|e| cannot(&e))?;
    read_ply(std::io::BufReader::with_capacity(1 << 18, file), len).map_err(|e| cannot(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PLY file of a 3 × 2 vertex strip in `format`, with an extra list in the face
    /// element and a trailing element of doubles.
    fn strip(format: &str) -> Vec<u8> {
        let mut b = format!(
            "ply\nformat {format} 1.0\nelement vertex 6\nproperty float x\nproperty double y\n\
             property float z\nproperty uchar u\nproperty short v\nelement face 2\n\
             property list uchar int vertex_indices\nproperty list uchar float extra\n\
             element tail 2\nproperty double w\nend_header\n"
        )
        .into_bytes();
        let vertex = |k: usize| (k as f64 * 0.37, -(k as f64) / 3.0, k as f32 * 1.5);
        let (le, be) = (
            format.ends_with("little_endian"),
            format.ends_with("big_endian"),
        );
        let put = |b: &mut Vec<u8>, le_bytes: &[u8]| {
            let mut v = le_bytes.to_vec();
            if be {
                v.reverse();
            }
            b.extend(v);
        };
        for k in 0..6 {
            let (x, y, z) = vertex(k);
            if le || be {
                put(&mut b, &(x as f32).to_le_bytes());
                put(&mut b, &y.to_le_bytes());
                put(&mut b, &z.to_le_bytes());
                b.push(k as u8);
                put(&mut b, &(-(k as i16)).to_le_bytes());
            } else {
                b.extend(format!("{} {y} {z} {k} -{k}\n", x as f32).bytes());
            }
        }
        for face in [[0i32, 1, 4, 3], [1, 2, 5, 4]] {
            if le || be {
                b.push(4);
                for i in face {
                    put(&mut b, &i.to_le_bytes());
                }
                b.push(2);
                put(&mut b, &1.5f32.to_le_bytes());
                put(&mut b, &2.5f32.to_le_bytes());
            } else {
                b.extend(
                    format!(
                        "4 {} {} {} {}  2 1.5 2.5\n",
                        face[0], face[1], face[2], face[3]
                    )
                    .bytes(),
                );
            }
        }
        for w in [7.25f64, -1.0] {
            if le || be {
                put(&mut b, &w.to_le_bytes());
            } else {
                b.extend(format!("{w}\n").bytes());
            }
        }
        b
    }

    /// Read through buffers of a few bytes (every value, record, list and word straddles a
    /// buffer's end somewhere) a file gives what it gives read from memory; the three
    /// formats give one mesh.
    #[test]
    fn any_buffer_size_reads_the_same_mesh() {
        let reference = parse_ply(&strip("ascii")).unwrap();
        assert_eq!(reference.indices.len(), 4);
        assert_eq!(reference.uvs.as_ref().unwrap()[5], Vec2::new(5.0, -5.0));
        for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
            let data = strip(format);
            for capacity in [1, 2, 3, 5, 7, 64, 1 << 16] {
                let input = std::io::BufReader::with_capacity(capacity, &data[..]);
                let mesh = read_ply(input, data.len() as u64).unwrap();
                assert_eq!(mesh.positions, reference.positions, "{format}, {capacity}");
                assert_eq!(mesh.indices, reference.indices, "{format}, {capacity}");
                assert_eq!(mesh.uvs, reference.uvs, "{format}, {capacity}");
            }
            // Truncated inside the faces (the tail's values then cannot fit: the count
            // check passes the faces and the read runs out inside them).
            let tail = if format == "ascii" { 8 } else { 16 };
            let cut = &data[..data.len() - tail - 9];
            let e = read_ply(std::io::BufReader::with_capacity(4, cut), cut.len() as u64);
            let e = e.unwrap_err();
            assert!(e.contains("ends inside an element"), "{format}: {e}");
        }
    }
}
