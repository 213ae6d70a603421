//! The OBJ reader against tobj 4 (`single_index`, `triangulate`, points and lines ignored),
//! which it replaced: on the committed meshes and on files with every construct the reader
//! documents (negative indices, quads and polygons, `v//vn` and `v/vt`, vertex weights and
//! colours, groups, `usemtl` switching back and forth, CRLF line ends, tabs, comments, line
//! and point faces, a face naming a vertex defined after it), the merged mesh and the parts
//! by `usemtl` name are tobj's, vertex for vertex; malformed files are refused.

use glam::{Vec2, Vec3};
use glints::scene::meshes::{load_obj, load_obj_parts};
use glints::trace::TriangleMesh;
use std::path::Path;

/// tobj's models of `text`, each with its `usemtl` name (the names handed to tobj as one
/// material library, as the reader it replaced did).
fn tobj_models(text: &str) -> Vec<(Option<String>, tobj::Mesh)> {
    let mut names: Vec<String> = Vec::new();
    for line in text.lines() {
        if line.split_whitespace().next() == Some("usemtl") {
            let name = line.trim().split_once(' ').unwrap_or_default().1.trim();
            if !name.is_empty() && !names.iter().any(|n| n == name) {
                names.push(name.to_string());
            }
        }
    }
    let library: Vec<tobj::Material> = names
        .iter()
        .map(|n| tobj::Material {
            name: n.clone(),
            ..Default::default()
        })
        .collect();
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let full = format!("mtllib names\n{text}");
    let (models, _) = tobj::load_obj_buf(&mut full.as_bytes(), &options, |p| {
        Ok(if p == Path::new("names") {
            let ids = names.iter().enumerate().map(|(i, n)| (n.clone(), i));
            (library.clone(), ids.collect())
        } else {
            (Vec::new(), Default::default())
        })
    })
    .unwrap();
    models
        .into_iter()
        .map(|m| (m.mesh.material_id.map(|i| names[i].clone()), m.mesh))
        .collect()
}

/// tobj's meshes merged (models without triangles skipped), UVs and normals kept when every
/// merged model has them.
fn merged<'a>(models: impl Iterator<Item = &'a tobj::Mesh> + Clone) -> TriangleMesh {
    let models = models.filter(|m| !m.indices.is_empty());
    let all_uv = models.clone().all(|m| !m.texcoords.is_empty());
    let all_n = models.clone().all(|m| !m.normals.is_empty());
    let mut mesh = TriangleMesh {
        positions: Vec::new(),
        indices: Vec::new(),
        uvs: all_uv.then(Vec::new),
        normals: all_n.then(Vec::new),
    };
    for m in models {
        let base = mesh.positions.len() as u32;
        let v3 = |c: &[f32]| Vec3::new(c[0], c[1], c[2]);
        mesh.positions.extend(m.positions.chunks_exact(3).map(v3));
        if let Some(uvs) = mesh.uvs.as_mut() {
            uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], t[1])));
        }
        if let Some(ns) = mesh.normals.as_mut() {
            ns.extend(m.normals.chunks_exact(3).map(v3));
        }
        let tri = |t: &[u32]| [base + t[0], base + t[1], base + t[2]];
        mesh.indices.extend(m.indices.chunks_exact(3).map(tri));
    }
    mesh
}

fn same(a: &TriangleMesh, b: &TriangleMesh, what: &str) {
    assert_eq!(a.positions, b.positions, "{what}: positions");
    assert_eq!(a.indices, b.indices, "{what}: indices");
    assert_eq!(a.uvs, b.uvs, "{what}: uvs");
    assert_eq!(a.normals, b.normals, "{what}: normals");
}

/// Reads `text` both ways, merged and by part, and compares.
fn check(dir: &Path, name: &str, text: &str) {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let models = tobj_models(text);
    same(
        &load_obj(&path).unwrap(),
        &merged(models.iter().map(|(_, m)| m)),
        name,
    );
    let parts = load_obj_parts(&path).unwrap();
    let mut names: Vec<&Option<String>> = Vec::new();
    for (n, m) in &models {
        if !m.indices.is_empty() && !names.contains(&n) {
            names.push(n);
        }
    }
    assert_eq!(parts.len(), names.len(), "{name}: parts");
    for (part, n) in parts.iter().zip(names) {
        assert_eq!(&part.usemtl, n, "{name}");
        let of_part = models.iter().filter(|(m, _)| m == n).map(|(_, m)| m);
        same(&part.mesh, &merged(of_part), &format!("{name}, part {n:?}"));
    }
}

const CONSTRUCTS: &str = "# every construct the reader documents
mtllib none.mtl
v 0 0 0
v 1 0 0
v 1 1 0 2
v 0 1 0
v\t0.5\t2\t0
vt 0 0
vt 1 0 0
vt 1 1
vt 0 1
vn 0 0 1
vn 0 0.5 0.5
o first
usemtl red
f 1/1/1 2/2/1 3/3/1
f -5/-4/-2 -3/-2/-2 -2/-1/-2 4/4/1
l 1 2
f 2
usemtl blue
f 1//1 3//1 5//2
g second
f 1/1 2/2 3/3 4/4 5/1
usemtl red
f 3/3/1 2/2/1 1/1/1\r
f 1/1/1 6/2/2 2/3/1
v 3 3 3
vn 1 0 0
g
usemtl blue
f 1/1/2 2/2/2 3/3/2
o trailing
";

#[test]
fn obj_files_read_as_tobj_read_them() {
    let dir = tempfile::tempdir().unwrap();
    check(dir.path(), "constructs.obj", CONSTRUCTS);
    // Without UVs or normals, and a quad strip with CRLF line ends.
    let mut strip = String::new();
    for i in 0..40 {
        strip += &format!("v {i} 0 0\r\nv {i} 1 0\r\n");
    }
    for i in 0..39 {
        let a = 2 * i + 1;
        strip += &format!("f {a} {} {} {}\r\n", a + 2, a + 3, a + 1);
    }
    check(dir.path(), "strip.obj", &strip);
    // Every vertex with a colour (tobj refuses faces on vertices without one).
    let colours = "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n";
    check(dir.path(), "colours.obj", colours);
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mitsuba/envmap-objs");
    for name in ["torus.obj", "pebble.obj", "cylinder.obj", "ground.obj"] {
        let text = std::fs::read_to_string(committed.join(name)).unwrap();
        check(dir.path(), name, &text);
    }
}

#[test]
fn malformed_obj_files_are_refused_with_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.obj");
    for (text, says) in [
        ("v 0 0\nf 1 1 1\n", "line 1: a vertex needs three numbers"),
        ("v 0 0 0 0\nf 1 1 1\n", "line 1: a vertex weight of 0"),
        ("v 0 0 0 1 1\n", "a weight or a colour"),
        (
            "v 0 0 0\nvt 0\n",
            "line 2: a texture coordinate needs two numbers",
        ),
        ("v 0 0 0\nf 1 2 1/1/1/1\n", "'1/1/1/1' is not a face vertex"),
        ("v 0 0 0\nf 1 2 x\n", "'x' is not a face vertex"),
        (
            "v 0 0 0\nf 1 2 1\nf 1 3 1\n",
            "line 3: a face names vertex 3 of 1",
        ),
        (
            "v 0 0 0\nvt 0 0\nf 1/1 1/2 1/1\n",
            "line 3: a face names texture coordinate 2 of 1",
        ),
        (
            "v 0 x 0\nf 1 1 1\n",
            "line 1: vertex: 'x' is not a finite number",
        ),
        (
            "v 0 0 0\nvn 0 0 nan\n",
            "line 2: normal: 'nan' is not a finite number",
        ),
        (
            "v 0 0 0\nvt 0 inf\n",
            "line 2: texture coordinate: 'inf' is not a finite",
        ),
        (
            "\n\nv 1e39 0 0\n",
            "line 3: vertex: '1e39' is not a finite number",
        ),
        (
            "v 0 0 0 w\n",
            "line 1: vertex weight 'w' is not a finite number",
        ),
        ("v 0 0 0\nvn 0 1\n", "line 2: a normal needs three numbers"),
        (
            "v 0 0 0\nvt 0 0\nf 1/1 1/1 1/-3\n",
            "line 3: a face names a texture coordinate outside the 1",
        ),
        (
            "v 0 0 0\nf 1 1 -4\n",
            "line 2: a face names a vertex outside the 1",
        ),
        ("v 0 0 0\nf\n", "a face without vertices"),
        ("v 0 0 0\nusemtl\n", "usemtl without a name"),
        ("v 0 0 0\nl 1 1\n", "has no triangles"),
    ] {
        std::fs::write(&path, text.as_bytes()).unwrap();
        let e = load_obj(&path).unwrap_err();
        assert!(e.contains(says) && e.contains("bad.obj"), "{text:?}: {e}");
    }
    // Bytes that are not UTF-8.
    std::fs::write(&path, b"v 0 0 0\nf 1 1 1\n# \xff\n").unwrap();
    assert!(load_obj(&path).unwrap_err().contains("line 3 is not UTF-8"));
    // Some face vertices with UVs, others without: refused (tobj misaligned them).
    std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3\n").unwrap();
    let e = load_obj(&path).unwrap_err();
    assert!(
        e.contains("some face vertices have texture coordinates"),
        "{e}"
    );
}

/// Negative indices name the vertices read so far from the end; an n-gon is a fan from its
/// first vertex; a file without `vn` (or `vt`) has none, and a face that names a later
/// vertex of its model reads it.
#[test]
fn negative_indices_n_gons_and_missing_normals_read_as_documented() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pentagon.obj");
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 1.5 0\nvt 0 0\nvt 1 0\nvt 1 1\n\
                f -5/-3 -4/-2 -3/-1 -2/-1 -1/-1\nf 1/1 2/2 6/3\nv 2 2 2\n";
    std::fs::write(&path, text).unwrap();
    let mesh = load_obj(&path).unwrap();
    assert_eq!(
        mesh.indices,
        [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 1, 5]],
        "a fan of three, then a triangle whose last vertex comes after it"
    );
    assert_eq!(mesh.positions[3], Vec3::new(0.0, 1.0, 0.0));
    assert_eq!(mesh.positions[5], Vec3::new(2.0, 2.0, 2.0));
    let uvs = mesh.uvs.as_ref().expect("every corner has a vt");
    assert_eq!(uvs[4], Vec2::new(1.0, 1.0));
    assert_eq!(mesh.normals, None, "no vn lines: no normals");
}
