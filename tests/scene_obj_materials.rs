//! OBJ files with several materials (`usemtl`): an object's `materials` table as
//! `docs/scene-format.md` shows it. A two-tone plate renders each half with its own material,
//! pixel for pixel equal to single-material renders of the same OBJ; faces a name does not
//! map take the object's `material`; errors name the missing or unused `usemtl` name.

mod render_support;

use glints::scene::file::{parse, validate};
use glints::scene::meshes::load_obj_parts;
use render_support::render_desc;
use std::path::Path;

/// The plane `[−1, 1]²` (y = 0, normal +y) in two halves: x < 0 under `usemtl steel`, x > 0
/// under `usemtl paint`, with UVs and normals; `mtllib` names a file that does not exist (it
/// is not read).
const TWO_TONE: &str = "mtllib missing.mtl
v -1 0 1
v 0 0 1
v 0 0 -1
v -1 0 -1
v 1 0 1
v 1 0 -1
vt 0 0
vt 0.5 0
vt 0.5 1
vt 0 1
vt 1 0
vt 1 1
vn 0 1 0
o plate
usemtl steel
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
usemtl paint
f 2/2/1 5/5/1 6/6/1
f 2/2/1 6/6/1 3/3/1
";

/// Straight down at the plate (fov 25°: the film sees x within ±0.89), a point light above
/// its centre; 24×12 pixels, so the left 12 columns see the steel half and the right 12 the
/// paint half (the seam is at x = 12).
const SCENE: &str = r#"
[camera]
position = [0.0, 2.0, 0.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 25
[film]
width = 24
height = 12
[materials.red]
type = "diffuse"
albedo = [0.8, 0.1, 0.1]
[materials.blue]
type = "diffuse"
albedo = [0.1, 0.2, 0.7]
[materials.plate]
type = "glint"
metal = "aluminium"
procedural = { kind = "scratches", size = 32, seed = 3 }
sigma_r = 0.05
[[lights]]
type = "point"
position = [0.0, 1.5, 0.0]
intensity = 4
"#;

fn scene(objects: &str) -> String {
    format!("{SCENE}\n[[objects]]\nmesh = \"two-tone.obj\"\n{objects}\n")
}

fn dir_with_obj() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("two-tone.obj"), TWO_TONE).unwrap();
    dir
}

/// Columns `0..12` (left) or `12..24` (right) of every row, leaving out the two columns
/// beside the seam.
fn half(film: &glints::render::Film, left: bool) -> Vec<[f32; 3]> {
    let xs = if left { 0..11 } else { 13..24 };
    (0..film.height)
        .flat_map(|y| xs.clone().map(move |x| (x, y)))
        .map(|(x, y)| film.pixel(x, y))
        .collect()
}

fn assert_same(a: &[[f32; 3]], b: &[[f32; 3]], what: &str) {
    for (p, q) in a.iter().zip(b) {
        for c in 0..3 {
            assert!(
                (p[c] - q[c]).abs() <= 1e-5 * q[c].abs().max(1e-3),
                "{what}: {p:?} against {q:?}"
            );
        }
    }
}

#[test]
fn the_obj_splits_into_one_mesh_per_usemtl_name() {
    let dir = dir_with_obj();
    let parts = load_obj_parts(&dir.path().join("two-tone.obj")).unwrap();
    let names: Vec<_> = parts.iter().map(|p| p.usemtl.as_deref()).collect();
    assert_eq!(names, [Some("steel"), Some("paint")]);
    for p in &parts {
        assert_eq!(p.mesh.indices.len(), 2);
        assert!(p.mesh.uvs.is_some() && p.mesh.normals.is_some());
    }
    // The steel half is x ≤ 0, the paint half x ≥ 0.
    assert!(parts[0].mesh.positions.iter().all(|v| v.x <= 0.0));
    assert!(parts[1].mesh.positions.iter().all(|v| v.x >= 0.0));
}

#[test]
fn each_half_renders_with_its_own_material() {
    let dir = dir_with_obj();
    let render = |objects: &str| render_desc(&parse(&scene(objects), dir.path()).unwrap());
    let two = render("materials = { steel = \"plate\", paint = \"red\" }");
    let plate = render("material = \"plate\"");
    let red = render("material = \"red\"");
    assert_same(
        &half(&two, true),
        &half(&plate, true),
        "steel half against plate",
    );
    assert_same(
        &half(&two, false),
        &half(&red, false),
        "paint half against red",
    );
    // Not trivially equal: the red half is not the plate's, and diffuse red is a closed
    // form here: albedo/π · I cos θ / r² at the pixel's hit, so G/R = 0.1/0.8 exactly.
    let right = half(&two, false);
    assert!(right.iter().all(|p| p[0] > 0.0));
    for p in &right {
        assert!((p[1] / p[0] - 0.125).abs() < 1e-5, "{p:?}");
    }
    assert!(half(&two, false) != half(&plate, false));
    // Faces of an unmapped name take the object's material.
    let fallback = render("materials = { paint = \"red\" }\nmaterial = \"blue\"");
    let blue = render("material = \"blue\"");
    assert_same(
        &half(&fallback, true),
        &half(&blue, true),
        "steel half against blue",
    );
    assert_same(
        &half(&fallback, false),
        &half(&red, false),
        "paint half against red",
    );
}

#[test]
fn bad_mappings_are_named() {
    let dir = dir_with_obj();
    let err = |objects: &str| parse(&scene(objects), dir.path()).err().unwrap();
    let e = err("materials = { paint = \"red\" }");
    assert!(
        e.contains("usemtl 'steel': materials does not map it and the object has no material"),
        "{e}"
    );
    let e = err("materials = { steel = \"red\", paint = \"red\", chrome = \"blue\" }");
    assert!(
        e.contains("materials maps usemtl 'chrome', which the OBJ file does not use")
            && e.contains("uses: steel, paint"),
        "{e}"
    );
    // An undefined material key is found by validation too (which does not read the OBJ).
    let text = scene("materials = { steel = \"gold\", paint = \"red\" }");
    let e = parse(&text, dir.path()).err().unwrap();
    assert!(e.contains("unknown material 'gold'"), "{e}");
    assert_eq!(validate(&text, dir.path()).unwrap_err(), e);
    let e = parse(
        &format!("{SCENE}\n[[objects]]\nmesh = \"plane\"\nmaterials = {{ a = \"red\" }}\n"),
        Path::new("."),
    )
    .err()
    .unwrap();
    assert!(e.contains("plane has none"), "{e}");
    let e = err("materials = { steel = \"red\", paint = \"red\" }\nemission = 1");
    assert!(e.contains("an emitting object takes one material"), "{e}");
    // A glint material on a part without UVs is refused by the part's name.
    let no_uv = TWO_TONE.replace("/1/1", "//1").replace("/2/1", "//1");
    let no_uv = no_uv.replace("/3/1", "//1").replace("/4/1", "//1");
    let no_uv = no_uv.replace("/5/1", "//1").replace("/6/1", "//1");
    std::fs::write(dir.path().join("two-tone.obj"), no_uv).unwrap();
    let e = err("materials = { steel = \"plate\", paint = \"red\" }");
    assert!(
        e.contains("usemtl 'steel': a glint material needs UVs"),
        "{e}"
    );
}

#[test]
fn the_documented_example_parses_and_maps_both_names() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scene-format.md"))
            .unwrap();
    let section = doc
        .split("### OBJ files with several materials (`usemtl`)")
        .nth(1)
        .unwrap();
    let example = section
        .split("```toml\n")
        .nth(1)
        .unwrap()
        .split("```")
        .next()
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("two-tone.obj"), TWO_TONE).unwrap();
    let text = format!("{SCENE}\n{example}");
    let desc = parse(&text, dir.path()).unwrap();
    // steel → plate, paint → red, in the OBJ's order; materials are numbered in key order
    // (blue 0, plate 1, red 2).
    let keys: Vec<usize> = desc.objects.iter().map(|o| o.material).collect();
    assert_eq!(keys, [1, 2]);
    assert!(desc.objects[0].name.contains("usemtl 'steel'"));
    validate(&text, dir.path()).unwrap();
}
