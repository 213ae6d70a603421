//! Mesh-file reading throughput against file size (information only, not a test): a grid of
//! 1000 × 500 quads (501 501 vertices with UVs and normals, 1 000 000 triangles) written to a
//! temporary directory as OBJ (`f v/vt/vn`), binary little-endian PLY and ASCII PLY, each
//! read by `glints::scene::meshes::load_mesh_file` and, for scale, by the least a buffered
//! reader of the format does: the file's bytes read whole (`fs::read`), and a buffered pass
//! that splits the text into words and parses every number (binary PLY: decodes every
//! value) without building a mesh; the OBJ also by tobj 4 (`single_index`, `triangulate`),
//! the reader glints used before its own. MB/s of file size, medians of 5 runs (files in
//! the page cache). `cargo bench --bench mesh_load [-- NAME]` (only the files whose name contains
//! NAME, e.g. `binary`).

use glints::scene::meshes::load_mesh_file;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::Path;
use std::time::Instant;

const NX: usize = 1000;
const NZ: usize = 500;

/// The grid's vertices (position, normal, uv) and triangles.
fn grid() -> (Vec<[f32; 8]>, Vec<[u32; 3]>) {
    let mut v = Vec::new();
    for j in 0..=NZ {
        for i in 0..=NX {
            let (x, z) = (
                -1.0 + 2.0 * i as f32 / NX as f32,
                -1.0 + 2.0 * j as f32 / NZ as f32,
            );
            let y = 0.05 * (7.0 * x).sin() * (5.0 * z).cos();
            v.push([x, y, z, 0.0, 1.0, 0.0, (x + 1.0) / 2.0, (z + 1.0) / 2.0]);
        }
    }
    let at = |i: usize, j: usize| (j * (NX + 1) + i) as u32;
    let mut t = Vec::new();
    for j in 0..NZ {
        for i in 0..NX {
            t.push([at(i, j), at(i + 1, j + 1), at(i + 1, j)]);
            t.push([at(i, j), at(i, j + 1), at(i + 1, j + 1)]);
        }
    }
    (v, t)
}

fn write_files(dir: &Path) {
    let (v, t) = grid();
    let mut obj = BufWriter::new(std::fs::File::create(dir.join("grid.obj")).unwrap());
    for p in &v {
        writeln!(obj, "v {:.6} {:.6} {:.6}", p[0], p[1], p[2]).unwrap();
    }
    for p in &v {
        writeln!(obj, "vt {:.6} {:.6}", p[6], p[7]).unwrap();
    }
    for p in &v {
        writeln!(obj, "vn {:.6} {:.6} {:.6}", p[3], p[4], p[5]).unwrap();
    }
    for [a, b, c] in &t {
        let (a, b, c) = (a + 1, b + 1, c + 1);
        writeln!(obj, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}").unwrap();
    }
    obj.flush().unwrap();
    let header = |format: &str| {
        format!(
            "ply\nformat {format} 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
             property float z\nproperty float nx\nproperty float ny\nproperty float nz\n\
             property float u\nproperty float v\nelement face {}\n\
             property list uchar int vertex_indices\nend_header\n",
            v.len(),
            t.len()
        )
    };
    let mut bin = BufWriter::new(std::fs::File::create(dir.join("grid-binary.ply")).unwrap());
    bin.write_all(header("binary_little_endian").as_bytes())
        .unwrap();
    for p in &v {
        for x in p {
            bin.write_all(&x.to_le_bytes()).unwrap();
        }
    }
    for tri in &t {
        bin.write_all(&[3]).unwrap();
        for i in tri {
            bin.write_all(&(*i as i32).to_le_bytes()).unwrap();
        }
    }
    bin.flush().unwrap();
    let mut ascii = BufWriter::new(std::fs::File::create(dir.join("grid-ascii.ply")).unwrap());
    ascii.write_all(header("ascii").as_bytes()).unwrap();
    for p in &v {
        let words: Vec<String> = p.iter().map(|x| format!("{x:.6}")).collect();
        writeln!(ascii, "{}", words.join(" ")).unwrap();
    }
    for [a, b, c] in &t {
        writeln!(ascii, "3 {a} {b} {c}").unwrap();
    }
    ascii.flush().unwrap();
}

/// A buffered pass over a text mesh file: every word split off and every number parsed
/// (`a/b/c` face words by their integers), the sum returned so nothing is optimised away.
fn parse_text(path: &Path) -> f64 {
    let mut sum = 0.0f64;
    let mut line = Vec::new();
    let mut input = BufReader::with_capacity(1 << 18, std::fs::File::open(path).unwrap());
    while {
        line.clear();
        input.read_until(b'\n', &mut line).unwrap() > 0
    } {
        let text = std::str::from_utf8(&line).unwrap();
        for word in text.split_ascii_whitespace() {
            if word.contains('/') {
                for part in word.split('/') {
                    sum += part.parse::<i64>().unwrap_or(0) as f64;
                }
            } else if let Ok(x) = word.parse::<f32>() {
                sum += x as f64;
            }
        }
    }
    sum
}

/// A buffered pass over a binary PLY body: every 4-byte value decoded (the face counts as
/// single bytes).
fn parse_binary(path: &Path) -> f64 {
    let mut input = BufReader::with_capacity(1 << 18, std::fs::File::open(path).unwrap());
    let mut header = Vec::new();
    while !header.ends_with(b"end_header\n") {
        input.read_until(b'\n', &mut header).unwrap();
    }
    let (vertices, triangles) = ((NX + 1) * (NZ + 1), 2 * NX * NZ);
    let mut sum = 0.0f64;
    let mut record = [0u8; 32];
    for _ in 0..vertices {
        input.read_exact(&mut record).unwrap();
        for x in record.chunks_exact(4) {
            sum += f32::from_le_bytes(x.try_into().unwrap()) as f64;
        }
    }
    let mut face = [0u8; 13];
    for _ in 0..triangles {
        input.read_exact(&mut face).unwrap();
        sum += face[0] as f64;
        for i in face[1..].chunks_exact(4) {
            sum += i32::from_le_bytes(i.try_into().unwrap()) as f64;
        }
    }
    sum
}

/// The median seconds of 5 runs of `f`.
fn median(mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..5)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[2]
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    write_files(dir.path());
    println!(
        "| file | MB | fs::read MB/s | buffered words + numbers MB/s | load_mesh_file MB/s | \
         load_mesh_file s | tobj MB/s |\n|---|---|---|---|---|---|---|"
    );
    let only = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let names = ["grid.obj", "grid-binary.ply", "grid-ascii.ply"];
    for name in names
        .iter()
        .filter(|n| only.as_ref().map_or(true, |o| n.contains(o.as_str())))
    {
        let path = dir.path().join(name);
        let mb = std::fs::metadata(&path).unwrap().len() as f64 / 1e6;
        let read = median(|| {
            std::hint::black_box(std::fs::read(&path).unwrap());
        });
        let floor = median(|| {
            std::hint::black_box(if name.contains("binary") {
                parse_binary(&path)
            } else {
                parse_text(&path)
            });
        });
        let load = median(|| {
            let mesh = load_mesh_file(&path).unwrap();
            assert_eq!(mesh.indices.len(), 2 * NX * NZ);
            std::hint::black_box(mesh);
        });
        let tobj = if name.ends_with(".obj") {
            let options = tobj::LoadOptions {
                single_index: true,
                triangulate: true,
                ignore_points: true,
                ignore_lines: true,
            };
            let seconds = median(|| {
                std::hint::black_box(tobj::load_obj(&path, &options).unwrap().0);
            });
            format!("{:.0}", mb / seconds)
        } else {
            "–".into()
        };
        println!(
            "| {name} | {mb:.1} | {:.0} | {:.0} | {:.0} | {load:.3} | {tobj} |",
            mb / read,
            mb / floor,
            mb / load
        );
    }
}
