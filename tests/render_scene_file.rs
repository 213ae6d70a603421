//! Scene files: a valid file loads; malformed files and missing assets give errors naming
//! the line and field.

use glam::{DMat2, DVec2};
use glints::bsdf::Material;
use glints::ndf::NormalMap;
use glints::scene::file::{load, parse};
use glints::scene::{SceneDesc, StageKind};
use std::path::Path;
use std::sync::Arc;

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
    assert_eq!(
        g.uv_to_texel(),
        DMat2::from_diagonal(DVec2::new(64.0, -32.0))
    );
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

/// The error of `GOOD` with `from` replaced by `to` (which must change it).
fn err_edit(from: &str, to: &str) -> String {
    let text = GOOD.replace(from, to);
    assert_ne!(text, GOOD, "{from}");
    err(&text)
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
    assert_eq!((m, o.tolerance, o.prefilter), (Method::Auto, 0.01, false));
    for (key, want) in [
        ("method = \"smooth\"", Method::Smooth),
        ("method = \"exact\"", Method::Exact),
        ("method = \"lod\"\nlod_threshold = 0.02", Method::Lod),
        ("method = \"auto\"\ntolerance = 0.05", Method::Auto),
        ("method = \"auto\"\nprefilter = true", Method::Auto),
        (
            "method = \"prefiltered\"\ntolerance = 0.05",
            Method::Prefiltered,
        ),
    ] {
        let (m, o) = method_of(&with(key));
        assert_eq!(m, want, "{key}");
        if key.contains("lod_threshold") {
            assert_eq!(o.lod_threshold, 0.02);
        }
        if key.contains("tolerance") {
            assert_eq!(o.tolerance, 0.05);
        }
        assert_eq!(o.prefilter, key.contains("prefilter = true"), "{key}");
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

#[test]
fn syntax_errors_say_what_is_wrong() {
    // Both gave "<line>: " and nothing else.
    for text in ["\r[camera]\n", "[camera]\nposition ="] {
        let e = err(text);
        let what = e.split_once(": ").map_or("", |(_, w)| w.trim());
        assert!(what.len() > 8, "no explanation in {e:?}");
    }
    let e = err("\r[camera]\n");
    assert!(e.starts_with("1: ") && e.contains("carriage return"), "{e}");
    let e = err("[camera]\nposition =");
    assert!(e.starts_with("2: ") && e.contains("column 11"), "{e}");
}

#[test]
fn positions_beyond_the_f32_bound_are_refused() {
    let camera = "position = [0, 1, 3]";
    for (from, to, key) in [
        (camera, "position = [0, 1.4, 1e20]", "position"),
        (camera, "position = [0, 1, 2e7]", "position"),
        ("look_at = [0, 0, 0]", "look_at = [0, 0, -1e300]", "look_at"),
        // Equal once rounded to f32.
        (
            "look_at = [0, 0, 0]",
            "look_at = [0, 1, 3.0000000001]",
            "differ",
        ),
        (
            "look_at = [0, 0, 0]",
            "look_at = [0, 0, 0]\nup = [0, 1, 3.00000001]",
            "parallel",
        ),
        (
            "translate = [0, -2, 0]",
            "translate = [0, -2, 1e8]",
            "translate",
        ),
        ("scale = 2", "scale = 1e30", "vertex"),
        ("center = [0, 3, 0]", "center = [0, 3e9, 0]", "center"),
        ("radius = 0.1", "radius = 1e300", "radius"),
    ] {
        let e = err_edit(from, to);
        assert!(e.contains(key), "{to}: {e}");
    }
    let e = err(&GOOD.replace("position = [0, 1, 3]", "position = [0, 1.4, 1e20]"));
    assert!(e.contains("1e7"), "the bound is named: {e}");
    // The table is named once, as the other tables' messages do ("[camera" once printed).
    assert!(e.contains("[camera] position ["), "{e}");
}

#[test]
fn radiometric_inputs_are_bounded_and_named() {
    for (from, to, key) in [
        ("albedo = 0.5", "albedo = 1e39", "albedo"),
        ("albedo = 0.5", "albedo = 1.5", "albedo"),
        ("albedo = 0.5", "albedo = -0.1", "albedo"),
        ("intensity = 5", "intensity = 1e300", "intensity"),
        ("intensity = 5", "intensity = nan", "intensity"),
        (
            "height = 48",
            "height = 48\nbackground = [0, -1, 0]",
            "background",
        ),
        (
            "height = 48",
            "height = 48\nbackground = [0, inf, 0]",
            "background",
        ),
        (
            "height = 48",
            "height = 48\nbackground = [0, 2e12, 0]",
            "background",
        ),
        ("height = 48", "height = 48\nfilter_sigma = 1e300", "1e300"),
        ("tiling = [2, 1]", "tiling = [1, 3.4e38]", "3.4e38"),
        ("radius = 0.1", "radius = 1e300", "1e300"),
        ("center = [0, 3, 0]", "center = [0, 3e300, 0]", "3e300"),
        (
            "tiling = [2, 1]",
            "tiling = [2, 1]\nbase = [0, 2, 0]",
            "base",
        ),
    ] {
        let e = err_edit(from, to);
        // `Display` of 1e300 has 301 digits: messages show such values in exponent form.
        let longest_digits = e
            .split(|c: char| !c.is_ascii_digit())
            .map(str::len)
            .max()
            .unwrap_or(0);
        assert!(e.contains(key) && longest_digits < 20, "{to}: {e}");
    }
    let s = parse(
        &GOOD.replace("height = 48", "height = 48\nbackground = [0.1, 0.2, 1e12]"),
        Path::new("."),
    )
    .unwrap();
    assert_eq!(s.film.background.to_array(), [0.1, 0.2, 1e12]);
}

#[test]
fn counts_and_tiling_are_capped() {
    let sphere = GOOD.replace("mesh = \"cube\"", "mesh = \"sphere\"\nsegments = 20000");
    let e = err(&sphere);
    assert!(e.contains("segments") && e.contains("4096"), "{e}");
    let e = err(&sphere.replace("20000", "4294967295"));
    assert!(e.contains("segments"), "{e}");
    let ok = parse(&sphere.replace("20000", "64"), Path::new(".")).unwrap();
    assert_eq!(ok.objects.len(), 2);
    for (film, key) in [
        ("width = 64\nheight = 48\nspp = 4294967295", "spp"),
        ("width = 64\nheight = 48\nspp = 65537", "spp"),
        ("width = 32769\nheight = 48", "32768"),
        ("width = 32768\nheight = 32768", "pixels"),
        (
            "width = 64\nheight = 48\nfilter_sigma = inf",
            "filter_sigma",
        ),
    ] {
        let e = err(&GOOD.replace("width = 64\nheight = 48", film));
        assert!(e.contains("[film]") && e.contains(key), "{film}: {e}");
    }
    for t in ["[1, 3.4e38]", "[1, nan]", "1e5"] {
        let e = err(&GOOD.replace("tiling = [2, 1]", &format!("tiling = {t}")));
        assert!(e.contains("tiling"), "{t}: {e}");
    }
}

#[test]
fn non_regular_and_huge_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // A device: a scene and a mesh.
    let e = load(Path::new("/dev/zero")).err().unwrap();
    assert!(e.contains("not a regular file"), "{e}");
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        GOOD.replace("mesh = \"cube\"", "mesh = \"/dev/zero\""),
    )
    .unwrap();
    let e = load(&scene).err().unwrap();
    assert!(
        e.contains("/dev/zero") && e.contains("not a regular file"),
        "{e}"
    );
    // A FIFO (nobody writes to it: opening it would block forever).
    let fifo = dir.path().join("fifo");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let e = load(&fifo).err().unwrap();
    assert!(e.contains("not a regular file"), "{e}");
    std::fs::write(&scene, GOOD.replace("mesh = \"cube\"", "mesh = \"fifo\"")).unwrap();
    let e = load(&scene).err().unwrap();
    assert!(
        e.contains("fifo") && e.contains("not a regular file"),
        "{e}"
    );
    // Larger than the cap: refused before reading.
    let big = dir.path().join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(glints::limits::MAX_SCENE_BYTES + 1).unwrap();
    let e = load(&big).err().unwrap();
    assert!(e.contains("more than"), "{e}");
}

#[test]
fn scene_totals_and_the_lens_are_bounded() {
    // The count used before building is the built sphere's.
    for seg in [0, 3, 7, 96, 4096] {
        let built = glints::scene::meshes::sphere(seg).indices.len();
        assert_eq!(glints::scene::meshes::sphere_triangles(seg), built, "{seg}");
    }
    // 5 spheres of 4096 segments: each within its cap, together over 2^26 triangles;
    // refused before any is built.
    let sphere = "[[objects]]\nmesh = \"sphere\"\nmaterial = \"floor\"\nsegments = 4096\n";
    let e = err(&format!("{GOOD}{}", sphere.repeat(5)));
    assert!(
        e.contains("triangles together") && e.contains("objects[6]"),
        "{e}"
    );
    // Five 8192² procedural maps (five seeds): over 2^28 texels together.
    let maps: String = (0..5)
        .map(|i| {
            format!(
                "[materials.m{i}]\ntype = \"glint\"\nmetal = \"gold\"\n\
                 procedural = {{ kind = \"bumps\", size = 8192, seed = {i} }}\n"
            )
        })
        .collect();
    let e = err(&format!("{GOOD}{maps}"));
    assert!(e.contains("texels together"), "{e}");
    // One source shared by five materials is one map, counted once (and then generated:
    // validate only, so nothing is built).
    let shared: String = (0..5)
        .map(|i| {
            format!(
                "[materials.m{i}]\ntype = \"glint\"\nmetal = \"gold\"\n\
                 procedural = {{ kind = \"bumps\", size = 8192 }}\n"
            )
        })
        .collect();
    glints::scene::file::validate(&format!("{GOOD}{shared}"), Path::new("."))
        .expect("one shared 8192² source is within the cap");
    // An aperture of 1e20 aborted in Embree.
    let e = err(&GOOD.replace(
        "look_at = [0, 0, 0]",
        "look_at = [0, 0, 0]\naperture = 1e20",
    ));
    assert!(e.contains("aperture"), "{e}");
    let e = err(&GOOD.replace(
        "look_at = [0, 0, 0]",
        "look_at = [0, 0, 0]\naperture = 0.1\nfocus_distance = 1e300",
    ));
    assert!(e.contains("focus distance"), "{e}");
}

/// `uv_transform` as docs/scene-format.md shows it (its example material in place of
/// `GOOD`'s plate): rows `[a, b, c]`, `[d, e, f]` map `(u, 1 − v)` to map coordinates,
/// before `tiling`; the texel position follows, and a singular or out-of-range matrix is an
/// error naming the key.
#[test]
fn uv_transform_key_places_the_map() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scene-format.md"))
            .unwrap();
    let example = doc
        .split("### Placing the map: `uv_transform`")
        .nth(1)
        .and_then(|s| s.split("```toml\n").nth(1))
        .and_then(|s| s.split("```").next())
        .unwrap();
    let plate = GOOD
        .split("[materials.plate]")
        .nth(1)
        .and_then(|s| s.split("[materials.floor]").next())
        .unwrap();
    let scene = GOOD.replace(
        &format!("[materials.plate]{plate}"),
        &format!("{example}\n"),
    );
    assert!(scene.contains("uv_transform = [[0, -1, 0.25], [1, 0, 0.5]]"));
    let s = parse(&scene, Path::new(".")).unwrap();
    let Material::Glint(g) = &s.materials[s.objects[0].material] else {
        panic!("plate is not a glint material")
    };
    // (u, v) = (0.1, 0.7): p = (u, 1 − v) = (0.1, 0.3); A p + b = (−0.3 + 0.25, 0.1 + 0.5)
    // = (−0.05, 0.6); tiling (2, 1): (−0.1, 0.6); times the 32 × 32 map.
    let texel = g.texel_position(DVec2::new(0.1, 0.7));
    assert!((texel - DVec2::new(-3.2, 19.2)).length() < 1e-12, "{texel}");
    // Its Jacobian: texels per unit (u, v), with the v flip.
    let expected = DMat2::from_cols(DVec2::new(0.0, 32.0), DVec2::new(64.0, 0.0));
    assert!(
        g.uv_to_texel().abs_diff_eq(expected, 1e-12),
        "{}",
        g.uv_to_texel()
    );
    for (bad, says) in [
        ("[[1, 2, 0], [2, 4, 0]]", "singular"),
        ("[[1, 0, 0], [0, 1, 1e5]]", "outside"),
    ] {
        let e = err_edit("tiling = [2, 1]", &format!("uv_transform = {bad}"));
        assert!(e.contains("uv_transform") && e.contains(says), "{bad}: {e}");
    }
}

#[test]
fn materials_on_one_map_source_share_one_map() {
    // Two glint materials on the same procedural source and a third on another seed: the
    // first two hold one map (and so one index, pyramid and bounds), the third its own.
    let text = GOOD.replace(
        "[materials.floor]",
        r#"[materials.plate2]
type = "glint"
metal = "gold"
sigma_r = 0.02
procedural = { kind = "scratches", size = 32, seed = 2 }

[materials.plate3]
type = "glint"
metal = "gold"
procedural = { kind = "scratches", size = 32, seed = 3 }

[materials.floor]"#,
    );
    let desc = parse(&text, Path::new(".")).unwrap();
    let maps = glint_maps(&desc);
    assert_eq!(maps.len(), 3);
    // BTreeMap order: plate, plate2, plate3.
    assert!(std::sync::Arc::ptr_eq(&maps[0], &maps[1]));
    assert!(!std::sync::Arc::ptr_eq(&maps[0], &maps[2]));
    // The setup stages: each map made once (two sources), then each glint material's
    // evaluators, in the order they were built.
    let stages: Vec<&str> = desc
        .setup
        .0
        .iter()
        .filter(|s| matches!(s.kind, StageKind::Map | StageKind::Material))
        .map(|s| s.what.as_str())
        .collect();
    assert_eq!(
        stages,
        [
            "map scratches 32² (generated)",
            "material 'plate' (auto)",
            "material 'plate2' (auto)",
            "map scratches 32² (generated)",
            "material 'plate3' (auto)",
        ]
    );
    assert!(desc
        .setup
        .0
        .iter()
        .all(|s| s.seconds.is_finite() && s.seconds >= 0.0));
}

/// The normal maps of `desc`'s glint materials, in the materials' order.
fn glint_maps(desc: &SceneDesc) -> Vec<Arc<NormalMap>> {
    desc.materials
        .iter()
        .filter_map(|m| match m {
            Material::Glint(g) => Some(g.map.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn precision_key_chooses_how_the_map_is_stored() {
    // `precision = "compact"` stores the map in 4 bytes per texel, a separate map from the
    // same source's lossless one (the default, also `precision = "exact"`); other values are
    // refused with the names taken.
    let text = GOOD.replace(
        "[materials.floor]",
        r#"[materials.plate2]
type = "glint"
metal = "gold"
procedural = { kind = "scratches", size = 32, seed = 2 }
precision = "compact"

[materials.plate3]
type = "glint"
metal = "gold"
procedural = { kind = "scratches", size = 32, seed = 2 }
precision = "exact"

[materials.floor]"#,
    );
    let desc = parse(&text, Path::new(".")).unwrap();
    let maps = glint_maps(&desc);
    use glints::ndf::Precision;
    let precisions: Vec<_> = maps.iter().map(|m| m.precision()).collect();
    assert_eq!(
        precisions,
        [Precision::Exact, Precision::Compact, Precision::Exact]
    );
    assert!(std::sync::Arc::ptr_eq(&maps[0], &maps[2]));
    assert!(maps[1].memory_bytes() < maps[0].memory_bytes() * 3 / 5);
    let e = err_edit(
        "procedural = { kind = \"scratches\", size = 32, seed = 2 }",
        "procedural = { kind = \"scratches\", size = 32, seed = 2 }\nprecision = \"half\"",
    );
    assert!(
        e.contains("unknown precision 'half' (exact, compact)"),
        "{e}"
    );
}
