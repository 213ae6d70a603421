//! Scene files: a valid file loads; malformed files and missing assets give errors naming
//! the line and field.

use glints::bsdf::Material;
use glints::scene::file::{load, parse};
use std::path::Path;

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
fn valid_scene_loads() {
    let s = parse(GOOD, Path::new(".")).unwrap();
    assert_eq!((s.film.width, s.film.height, s.film.spp), (64, 48, 1));
    assert_eq!(s.objects.len(), 2);
    let plate = &s.materials[s.objects[0].material];
    let Material::Glint(g) = plate else {
        panic!("plate is not a glint material")
    };
    assert_eq!(g.map.width(), 32);
    assert_eq!(g.texels_per_uv().to_array(), [64.0, 32.0]);
    assert!(g.shadowing.is_some());
    // Scale 2 applied to the plane.
    let xmax = s.objects[0]
        .mesh
        .positions
        .iter()
        .map(|p| p.x)
        .fold(0.0f32, f32::max);
    assert_eq!(xmax, 2.0);
}

fn err(text: &str) -> String {
    parse(text, Path::new("/nonexistent"))
        .err()
        .expect("should fail")
}

#[test]
fn errors_name_line_and_field() {
    let e = err(&GOOD.replace("material = \"floor\"", "material = \"flor\""));
    assert!(
        e.starts_with("27:") && e.contains("unknown material 'flor'") && e.contains("floor, plate"),
        "{e}"
    );
    let e = err(&GOOD.replace("width = 64", "width = \"wide\""));
    assert!(e.starts_with("7:") && e.contains("invalid type"), "{e}");
    let e = err(&GOOD.replace("tiling = [2, 1]", "tilling = [2, 1]"));
    assert!(e.contains("tilling"), "{e}");
    let e = err(&GOOD.replace("metal = \"silver\"", "metal = \"unobtainium\""));
    assert!(
        e.starts_with("10:") && e.contains("material 'plate'") && e.contains("unknown metal"),
        "{e}"
    );
    let e = err(&GOOD.replace(
        "procedural = { kind = \"scratches\", size = 32, seed = 2 }",
        "normal_map = \"missing.exr\"",
    ));
    assert!(e.contains("missing.exr"), "{e}");
    let e = err(&GOOD.replace("mesh = \"cube\"", "mesh = \"missing.obj\""));
    assert!(e.starts_with("26:") && e.contains("missing.obj"), "{e}");
    let e = err(&GOOD.replace("radius = 0.1", "radius = -1"));
    assert!(e.contains("lights[0]") && e.contains("radius"), "{e}");
}

#[test]
fn load_prefixes_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, "[camera]\nposition = [0, 1]\nlook_at = [0, 0, 0]\n").unwrap();
    let e = load(&path).err().unwrap();
    assert!(e.starts_with(&format!("{}:2:", path.display())), "{e}");
    let e = load(&dir.path().join("none.toml")).err().unwrap();
    assert!(e.contains("cannot read scene"), "{e}");
}

#[test]
fn glint_method_keys_parse_as_documented() {
    use glints::ndf::Method;
    let with = |extra: &str| GOOD.replace("tiling = [2, 1]", &format!("tiling = [2, 1]\n{extra}"));
    let method_of = |text: &str| {
        let desc = parse(text, Path::new(".")).unwrap();
        desc.materials
            .iter()
            .find_map(|m| match m {
                Material::Glint(g) => Some((g.method, g.options)),
                _ => None,
            })
            .unwrap()
    };
    // The default is auto at 1 %.
    let (m, o) = method_of(GOOD);
    assert_eq!((m, o.tolerance), (Method::Auto, 0.01));
    for (key, want) in [
        ("method = \"smooth\"", Method::Smooth),
        ("method = \"exact\"", Method::Exact),
        ("method = \"lod\"\nlod_threshold = 0.02", Method::Lod),
        ("method = \"auto\"\ntolerance = 0.05", Method::Auto),
    ] {
        let (m, o) = method_of(&with(key));
        assert_eq!(m, want, "{key}");
        if key.contains("lod_threshold") {
            assert_eq!(o.lod_threshold, 0.02);
        }
        if key.contains("tolerance") {
            assert_eq!(o.tolerance, 0.05);
        }
    }
    let err = parse(&with("method = \"exakt\""), Path::new("."))
        .err()
        .expect("unknown method rejected");
    assert!(err.contains("exakt") && err.contains("lod"), "{err}");
    let err = parse(&with("lod_threshold = -1"), Path::new("."))
        .err()
        .expect("negative threshold rejected");
    assert!(err.contains("lod threshold"), "{err}");
    let err = parse(&with("method = \"auto\"\ntolerance = 2"), Path::new("."))
        .err()
        .expect("tolerance out of range rejected");
    assert!(err.contains("tolerance"), "{err}");
}

#[test]
fn normal_map_key_loads_a_file_relative_to_the_scene() {
    let dir = tempfile::tempdir().unwrap();
    // A 4×4 signed float map tilted along +x: every texel (0.1, 0, 0.995).
    let px: Vec<f32> = (0..16).flat_map(|_| [0.1f32, 0.0, 0.995]).collect();
    std::fs::create_dir_all(dir.path().join("maps")).unwrap();
    glints::io::write_exr_rgb(&dir.path().join("maps/tilt.exr"), 4, 4, &px).unwrap();
    let text = GOOD.replace(
        "procedural = { kind = \"scratches\", size = 32, seed = 2 }",
        "normal_map = \"maps/tilt.exr\"\nmethod = \"smooth\"",
    );
    let desc = parse(&text, dir.path()).unwrap();
    let g = desc
        .materials
        .iter()
        .find_map(|m| match m {
            Material::Glint(g) => Some(g),
            _ => None,
        })
        .unwrap();
    assert_eq!((g.map.width(), g.map.height()), (4, 4));
    match g.map.texel(1, 2) {
        glints::ndf::Texel::Valid([s, t]) => {
            assert!((s as f64 - 0.1 / (0.01f64 + 0.995 * 0.995).sqrt()).abs() < 1e-3);
            assert!(t.abs() < 1e-6);
        }
        other => panic!("{other:?}"),
    }
    let err = parse(
        &GOOD.replace(
            "procedural = { kind = \"scratches\", size = 32, seed = 2 }",
            "normal_map = \"maps/missing.exr\"",
        ),
        dir.path(),
    )
    .err()
    .expect("missing map rejected");
    assert!(err.contains("missing.exr"), "{err}");
}
