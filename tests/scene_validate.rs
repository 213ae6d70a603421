//! `scene::file::validate`, the bounded check of scene text, against `parse`: the same
//! verdict and message on bad keys, acceptance of the shipped scenes, and no decoding of
//! image pixels or reading of OBJ files. Also the scene totals refused before any asset is
//! loaded: normal-map texels from the image headers, OBJ bytes from the file sizes.

use glints::limits::{MAX_SCENE_MESH_BYTES as MAX_SCENE_OBJ_BYTES, MAX_SCENE_TEXELS};
use glints::scene::file::{parse, validate};
use std::path::Path;

mod io_support;
use io_support::{png_header_only, png_header_padded};

const GOOD: &str = r#"
[camera]
position = [0, 1, 3]
look_at = [0, 0, 0]

[film]
width = 64
height = 48

[materials.plate]
type = "glint"
metal = "silver"
procedural = { kind = "scratches", size = 32, seed = 2 }
tiling = [2, 1]

[materials.floor]
type = "diffuse"
albedo = 0.5

[[objects]]
mesh = "plane"
material = "plate"
scale = 2

[[objects]]
mesh = "cube"
material = "floor"
translate = [0, -2, 0]

[[lights]]
type = "sphere"
center = [0, 3, 0]
radius = 0.1
intensity = 5
"#;

#[test]
fn good_and_shipped_scenes_validate() {
    validate(GOOD, Path::new(".")).unwrap();
    parse(GOOD, Path::new(".")).unwrap();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            validate(&text, &dir).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 2, "found {n} scenes");
}

#[test]
fn bad_keys_fail_validation_with_the_parse_message() {
    let cases = [
        ("width = 64", "width = 0"),
        ("albedo = 0.5", "albedo = 2"),
        ("scale = 2", "scale = 0"),
        ("radius = 0.1", "radius = -1"),
        ("tiling = [2, 1]", "tiling = [2, 1]\nsigma_r = -1e-9"),
        ("material = \"plate\"", "material = \"nothere\""),
        ("size = 32", "size = 9000"),
        ("kind = \"scratches\"", "kind = \"nope\""),
        ("translate = [0, -2, 0]", "translate = [0, -2e8, 0]"),
        ("mesh = \"cube\"", "mesh = \"sphere\"\nsegments = 5000"),
        ("mesh = \"cube\"", "mesh = \"missing.obj\""),
        (
            "metal = \"silver\"",
            "metal = \"silver\"\nnormal_map = \"none.png\"",
        ),
        ("[camera]", "[camera]\nfov = 180"),
        ("position = [0, 1, 3]", "position = [0, 1, 3]\nbogus = 1"),
    ];
    for (from, to) in cases {
        assert!(GOOD.contains(from), "{from}");
        let text = GOOD.replacen(from, to, 1);
        let checked = validate(&text, Path::new(".")).unwrap_err();
        let parsed = parse(&text, Path::new(".")).err().unwrap();
        assert_eq!(checked, parsed, "{to}");
    }
}

#[test]
fn validation_does_not_build_or_read_assets() {
    let dir = tempfile::tempdir().unwrap();
    // A map the parse would generate at 8192² and a 4096-segment sphere (33 M triangles):
    // accepted without building either (the parse would take seconds and gigabytes).
    let big = GOOD.replacen("size = 32", "size = 8192", 1).replacen(
        "mesh = \"cube\"",
        "mesh = \"sphere\"\nsegments = 4096",
        1,
    );
    validate(&big, dir.path()).unwrap();
    // An OBJ file that is not an OBJ, and a PNG whose header is fine but whose pixels are
    // missing: the parse reads them and fails, validation only sizes them.
    std::fs::write(dir.path().join("junk.obj"), "this is not an obj\n").unwrap();
    std::fs::write(dir.path().join("cut.png"), png_header_only(4, 4, 2)).unwrap();
    let text = GOOD
        .replacen("mesh = \"cube\"", "mesh = \"junk.obj\"", 1)
        .replacen(
            "procedural = { kind = \"scratches\", size = 32, seed = 2 }",
            "normal_map = \"cut.png\"",
            1,
        );
    validate(&text, dir.path()).unwrap();
    let e = parse(&text, dir.path()).err().unwrap();
    assert!(e.contains("cut.png"), "{e}");
    let text = GOOD.replacen("mesh = \"cube\"", "mesh = \"junk.obj\"", 1);
    let e = parse(&text, dir.path()).err().unwrap();
    assert!(e.contains("junk.obj"), "{e}");
}

#[test]
fn map_texels_are_totalled_from_headers_before_loading() {
    // 9000² RGB is within one image's value cap; four of them exceed the scene's texel cap.
    // (Padded to 10 kB: a PNG of fewer bytes than deflate needs for its claimed size is
    // refused as corrupt on its header already.)
    let dir = tempfile::tempdir().unwrap();
    let big = png_header_padded(9000, 9000, 2, 10_000);
    // Four files: one file shared by several materials is one map, counted once.
    for i in 0..4 {
        std::fs::write(dir.path().join(format!("big{i}.png")), &big).unwrap();
    }
    let with_maps = |n: usize| {
        let mut text = GOOD.to_string();
        for i in 0..n {
            text.push_str(&format!(
                "\n[materials.m{i}]\ntype = \"glint\"\nmetal = \"gold\"\nnormal_map = \"big{i}.png\"\n"
            ));
        }
        text
    };
    const { assert!(3 * 9000 * 9000 <= MAX_SCENE_TEXELS && 4 * 9000 * 9000 > MAX_SCENE_TEXELS) };
    // Refused before any map is read: the pixels are missing, so a load would fail
    // differently (and would first allocate a gigabyte).
    let e = parse(&with_maps(4), dir.path()).err().unwrap();
    assert!(
        e.contains("material 'm3'") && e.contains(&format!("exceed {MAX_SCENE_TEXELS} texels")),
        "{e}"
    );
    assert_eq!(validate(&with_maps(4), dir.path()).unwrap_err(), e);
    // Negative control: three fit.
    validate(&with_maps(3), dir.path()).unwrap();
}

#[test]
fn obj_bytes_are_totalled_from_file_sizes_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let half = MAX_SCENE_OBJ_BYTES / 2 + 1;
    for name in ["a.obj", "b.obj"] {
        // Sparse: the size is there, the disk blocks are not.
        let f = std::fs::File::create(dir.path().join(name)).unwrap();
        f.set_len(half).unwrap();
    }
    let text = format!(
        "{GOOD}\n[[objects]]\nmesh = \"a.obj\"\nmaterial = \"floor\"\n\
         \n[[objects]]\nmesh = \"b.obj\"\nmaterial = \"floor\"\n"
    );
    let e = parse(&text, dir.path()).err().unwrap();
    assert!(
        e.contains("objects[3] (b.obj)")
            && e.contains(&format!("exceed {MAX_SCENE_OBJ_BYTES} bytes together")),
        "{e}"
    );
    assert_eq!(validate(&text, dir.path()).unwrap_err(), e);
    // Negative control: one of them alone is within the total (and validation does not
    // read its half gigabyte of zeros).
    let one = format!("{GOOD}\n[[objects]]\nmesh = \"a.obj\"\nmaterial = \"floor\"\n");
    validate(&one, dir.path()).unwrap();
}
