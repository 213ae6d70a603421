//! Environment, rectangle and mesh lights end to end: scene-file keys as
//! `docs/scene-format.md` shows them, renders against closed forms, and the two area-light
//! forms against each other.

mod render_support;

use glam::DVec3;
use glints::render::Film;
use glints::scene::file::parse;
use glints::scene::light::Light;
use glints::trace::Device;
use render_support::{mean_and_se, render_desc};
use std::path::Path;

const LOOK_DOWN: &str = r#"
[camera]
position = [0, 2, 0]
look_at = [0, 0, 0]
up = [0, 0, -1]
fov = 40

[film]
width = 16
height = 12
spp = 64
filter_sigma = 0.5

[materials.floor]
type = "diffuse"
albedo = 0.5

[[objects]]
mesh = "plane"
material = "floor"
scale = 5
"#;

#[test]
fn constant_environment_lights_a_diffuse_plane_to_albedo_times_radiance() {
    let text = format!("{LOOK_DOWN}\n[[lights]]\ntype = \"constant\"\nradiance = 2.0\n");
    let desc = parse(&text, Path::new(".")).unwrap();
    let film = render_desc(&desc);
    // Lo = ρ/π · ∫ L cos θ dω = ρ L over the open upper hemisphere.
    let expected = 0.5 * 2.0;
    for c in 0..3 {
        let (mean, se) = mean_and_se(&film, c);
        assert!(se < 0.02 * expected, "se {se}");
        assert!(
            (mean - expected).abs() < 4.0 * se,
            "{mean} ± {se} vs {expected}"
        );
    }
    // Every pixel within 5σ of ρL, and none exactly equal to it (it is sampled).
    for (p, v) in film.rgb.iter().zip(&film.mean_variance) {
        let se = (v[1] as f64).sqrt();
        assert!(
            se > 0.0 && ((p[1] as f64) - expected).abs() < 5.0 * se,
            "{p:?} ± {se}"
        );
    }
}

/// An 8 × 4 lat-long map, pixel (column i, row j) = (i + 1, j + 1, 0.5), written as EXR.
fn write_map(dir: &Path) {
    let px: Vec<f32> = (0..32)
        .flat_map(|k| [(k % 8) as f32 + 1.0, (k / 8) as f32 + 1.0, 0.5])
        .collect();
    glints::io::write_exr_rgb(&dir.join("sky.exr"), 8, 4, &px).unwrap();
}

const LOOK_UP: &str = r#"
[camera]
position = [0, 0, 0]
look_at = [0.3, 1, 0.2]
up = [0, 0, -1]
fov = 120

[film]
width = 12
height = 8

[materials.floor]
type = "diffuse"
albedo = 0.5

[[objects]]
mesh = "cube"
material = "floor"
translate = [0, -5, 0]
scale = 0.1
"#;

#[test]
fn envmap_keys_load_and_camera_misses_see_le() {
    let dir = tempfile::tempdir().unwrap();
    write_map(dir.path());
    let text = format!(
        "{LOOK_UP}\n[[lights]]\ntype = \"envmap\"\nfile = \"sky.exr\"\nscale = 2.0\n\
         rotation = 90.0\n"
    );
    let desc = parse(&text, dir.path()).unwrap();
    let env = &desc.lights[0];
    assert!(matches!(env, Light::Environment(_)) && !env.is_delta());
    // rotation = 90° about +y turns the map's centre column (+z) to face world +x; row 1
    // holds directions 45°–90° from +y. scale doubles the stored values.
    let d = DVec3::new(1.0, 0.4, 0.0).normalize();
    assert_eq!(env.le(d), DVec3::new(5.0, 2.0, 0.5) * 2.0);
    // Without the rotation, +x is a quarter across (column 2).
    let unrotated = parse(
        &text.replace("rotation = 90.0", "rotation = 0.0"),
        dir.path(),
    )
    .unwrap();
    assert_eq!(unrotated.lights[0].le(d), DVec3::new(3.0, 2.0, 0.5) * 2.0);
    let full = parse(
        &text.replace("rotation = 90.0", "rotation = [0.0, 90.0, 0.0]"),
        dir.path(),
    )
    .unwrap();
    assert_eq!(full.lights[0].le(d), env.le(d));

    // Every pixel of a one-sample render is the environment along its camera ray.
    let film = render_desc(&desc);
    let camera = desc.camera.camera(12, 8).unwrap();
    let mut distinct = std::collections::BTreeSet::new();
    for y in 0..8 {
        for x in 0..12 {
            let ray = camera.generate_ray(x as f64 + 0.5, y as f64 + 0.5, [0.0, 0.0]);
            let le = env.le(ray.dir.normalize()).as_vec3().to_array();
            assert_eq!(film.rgb[y * 12 + x], le, "pixel ({x}, {y})");
            distinct.insert(le.map(f32::to_bits));
        }
    }
    assert!(distinct.len() >= 4, "the view spans several map pixels");
}

fn err(text: &str, base: &Path) -> String {
    parse(text, base)
        .err()
        .expect("the scene should be refused")
}

#[test]
fn environment_inputs_are_checked_and_named() {
    let dir = tempfile::tempdir().unwrap();
    write_map(dir.path());
    let env = "[[lights]]\ntype = \"envmap\"\nfile = \"sky.exr\"\n";
    let e = err(
        &format!("{LOOK_UP}\n{}", env.replace("sky.exr", "none.exr")),
        dir.path(),
    );
    assert!(e.contains("none.exr") && e.contains("lights[0]"), "{e}");
    // The line of the [[lights]] table is named.
    let line = LOOK_UP.lines().count() + 2;
    assert!(e.starts_with(&format!("{line}:")), "{e}");
    let e = err(&format!("{LOOK_UP}\n{env}scale = -1\n"), dir.path());
    assert!(e.contains("scale"), "{e}");
    let e = err(
        &format!("{LOOK_UP}\n{env}rotation = [0, 1e9, 0]\n"),
        dir.path(),
    );
    assert!(e.contains("rotation"), "{e}");
    let e = err(&format!("{LOOK_UP}\n{env}\n{env}"), dir.path());
    assert!(e.contains("at most one environment"), "{e}");
    let with_background = LOOK_UP.replace("height = 8", "height = 8\nbackground = [0.1, 0.1, 0.1]");
    let e = err(&format!("{with_background}\n{env}"), dir.path());
    assert!(e.contains("background"), "{e}");
    std::fs::create_dir(dir.path().join("adir.exr")).unwrap();
    let e = err(
        &format!("{LOOK_UP}\n{}", env.replace("sky.exr", "adir.exr")),
        dir.path(),
    );
    assert!(e.contains("directory"), "{e}");
    // An all-black map has nothing to sample.
    glints::io::write_exr_rgb(&dir.path().join("black.exr"), 2, 2, &[0.0; 12]).unwrap();
    let e = err(
        &format!("{LOOK_UP}\n{}", env.replace("sky.exr", "black.exr")),
        dir.path(),
    );
    assert!(e.contains("zero"), "{e}");
    let e = err(
        &format!("{LOOK_UP}\n[[lights]]\ntype = \"constant\"\nradiance = -1\n"),
        dir.path(),
    );
    assert!(e.contains("radiance"), "{e}");
}

#[test]
fn sky_keys_parse_as_documented() {
    let sky = r#"
[[lights]]
type = "sky"
zenith = [0.15, 0.3, 0.8]
horizon = [0.8, 0.85, 0.9]
ground = [0.2, 0.18, 0.15]
sun_direction = [0.5, 0.6, 0.3]
sun_radius = 1.0
sun_radiance = 500.0
"#;
    let desc = parse(&format!("{LOOK_UP}{sky}"), Path::new(".")).unwrap();
    let l = &desc.lights[0];
    let close = |a: DVec3, b: DVec3, tol: f64| (a - b).abs().max_element() < tol;
    // Nearest table pixel: the top row is 0.18° from the zenith.
    assert!(
        close(l.le(DVec3::Y), DVec3::new(0.15, 0.3, 0.8), 2e-3),
        "{}",
        l.le(DVec3::Y)
    );
    assert!(close(l.le(-DVec3::Y), DVec3::new(0.2, 0.18, 0.15), 1e-12));
    let sun = DVec3::new(0.5, 0.6, 0.3).normalize();
    assert!(l.le(sun).x > 500.0);
    assert!(l.le(DVec3::new(-0.5, 0.6, -0.3).normalize()).x < 1.0);
    // Defaults: no sun.
    let plain = parse(
        &format!("{LOOK_UP}\n[[lights]]\ntype = \"sky\"\n"),
        Path::new("."),
    )
    .unwrap();
    assert!(plain.lights[0].le(sun).x < 1.0);
    let e = err(
        &format!(
            "{LOOK_UP}{}",
            sky.replace("sun_radius = 1.0", "sun_radius = 0.1")
        ),
        Path::new("."),
    );
    assert!(e.contains("sun_radius"), "{e}");
    let e = err(
        &format!("{LOOK_UP}{}", sky.replace("[0.5, 0.6, 0.3]", "[0, 0, 0]")),
        Path::new("."),
    );
    assert!(e.contains("sun_direction"), "{e}");
    let e = err(
        &format!(
            "{LOOK_UP}{}",
            sky.replace("zenith = [0.15", "zenith = [-0.15")
        ),
        Path::new("."),
    );
    assert!(e.contains("zenith"), "{e}");
}

/// A floor lit by a 1 × 1 downward emitter at height 1, seen from below the emitter.
const FLOOR: &str = r#"
[camera]
position = [0, 0.5, 2]
look_at = [0, 0, -0.3]

[film]
width = 24
height = 18
spp = 64

[materials.floor]
type = "diffuse"
albedo = 0.8

[[objects]]
mesh = "plane"
material = "floor"
scale = 2
"#;

const RECTANGLE: &str = r#"
[[lights]]
type = "rectangle"
center = [0.0, 1.0, 0.0]
edge_u = [1.0, 0.0, 0.0]
edge_v = [0.0, 0.0, 1.0]
radiance = 3.0
two_sided = false
"#;

const EMITTER: &str = r#"
[[objects]]
mesh = "plane"
rotate = [180.0, 0.0, 0.0]
translate = [0.0, 1.0, 0.0]
scale = 0.5
emission = [3.0, 3.0, 3.0]
"#;

#[test]
fn mesh_emitter_and_rectangle_light_give_the_same_image() {
    let rect = render_desc(&parse(&format!("{FLOOR}{RECTANGLE}"), Path::new(".")).unwrap());
    let mesh_desc = parse(&format!("{FLOOR}{EMITTER}"), Path::new(".")).unwrap();
    assert!(matches!(mesh_desc.lights[..], [Light::Mesh(_)]));
    let mesh = render_desc(&mesh_desc);
    let n = rect.rgb.len();
    let (mut z2, mut lit) = (0.0, 0);
    for i in 0..n {
        let (a, b) = (rect.rgb[i][1] as f64, mesh.rgb[i][1] as f64);
        let var = rect.mean_variance[i][1] as f64 + mesh.mean_variance[i][1] as f64;
        if var > 0.0 {
            z2 += (a - b) * (a - b) / var;
            lit += 1;
        } else {
            assert_eq!(a, b, "pixel {i}");
        }
    }
    assert!(lit > n / 2, "{lit} of {n} pixels lit");
    let rms_z = (z2 / lit as f64).sqrt();
    let ((ma, sa), (mb, sb)) = (mean_and_se(&rect, 1), mean_and_se(&mesh, 1));
    eprintln!("rectangle {ma:.5} ± {sa:.5}, mesh {mb:.5} ± {sb:.5}, rms z {rms_z:.3}");
    assert!(rms_z < 1.3, "rms z {rms_z}");
    assert!((ma - mb).abs() < 4.0 * (sa * sa + sb * sb).sqrt());
    // Negative control: an emitter 1.5× as bright is told apart.
    let bright = render_desc(
        &parse(
            &format!("{FLOOR}{}", EMITTER.replace("[3.0, 3.0, 3.0]", "4.5")),
            Path::new("."),
        )
        .unwrap(),
    );
    let (mc, sc) = mean_and_se(&bright, 1);
    assert!(mc - mb > 6.0 * (sb * sb + sc * sc).sqrt(), "{mc} vs {mb}");
}

#[test]
fn camera_rays_see_emitters_on_their_emitting_side() {
    let up = |y: f64| {
        format!(
            "[camera]\nposition = [0, {y}, 0]\nlook_at = [0, 1, 0]\nup = [0, 0, -1]\nfov = 20\n\
             [film]\nwidth = 8\nheight = 8\n\
             [materials.floor]\ntype = \"diffuse\"\nalbedo = 0.5\n\
             [[objects]]\nmesh = \"plane\"\nmaterial = \"floor\"\ntranslate = [0, -3, 0]\n"
        )
    };
    let all = |film: &Film, v: f32| film.rgb.iter().all(|p| *p == [v; 3]);
    // From below: the radiance exactly, for both light forms.
    for light in [RECTANGLE, EMITTER] {
        let film = render_desc(&parse(&format!("{}{light}", up(0.5)), Path::new(".")).unwrap());
        assert!(all(&film, 3.0), "{:?}", film.rgb[0]);
    }
    // From above a one-sided emitter is black; two_sided = true lights it.
    let above = up(1.5).replace("look_at = [0, 1, 0]", "look_at = [0, 0, 0]");
    let one = render_desc(&parse(&format!("{above}{RECTANGLE}"), Path::new(".")).unwrap());
    assert!(all(&one, 0.0));
    let two = render_desc(
        &parse(
            &format!(
                "{above}{}",
                RECTANGLE.replace("two_sided = false", "two_sided = true")
            ),
            Path::new("."),
        )
        .unwrap(),
    );
    assert!(all(&two, 3.0));
    let emitter_above = render_desc(&parse(&format!("{above}{EMITTER}"), Path::new(".")).unwrap());
    assert!(all(&emitter_above, 0.0));
}

#[test]
fn emitter_and_rectangle_inputs_are_checked_and_named() {
    let base = Path::new(".");
    let desc = parse(
        &format!(
            "{FLOOR}{}",
            EMITTER.replace("scale = 0.5", "scale = 0.5\nmaterial = \"floor\"")
        ),
        base,
    )
    .unwrap();
    assert_eq!(
        desc.objects[1].material, 0,
        "an emitter keeps a given material"
    );
    let desc = parse(&format!("{FLOOR}{EMITTER}"), base).unwrap();
    assert!(
        matches!(desc.materials[desc.objects[1].material], glints::bsdf::Material::Diffuse(a) if a == DVec3::ZERO)
    );
    let e = err(
        &format!(
            "{FLOOR}{}",
            EMITTER.replace("[3.0, 3.0, 3.0]", "[3.0, -1.0, 3.0]")
        ),
        base,
    );
    // FLOOR's lines, EMITTER's blank first line, then its [[objects]] header.
    let line = FLOOR.lines().count() + 2;
    assert!(
        e.contains("emission") && e.starts_with(&format!("{line}:")),
        "{e}"
    );
    let e = err(
        &format!(
            "{FLOOR}{}",
            EMITTER.replace("emission = [3.0, 3.0, 3.0]\n", "")
        ),
        base,
    );
    assert!(e.contains("needs a material"), "{e}");
    let e = err(
        &format!(
            "{FLOOR}{}",
            RECTANGLE.replace("[0.0, 0.0, 1.0]", "[2.0, 0.0, 0.0]")
        ),
        base,
    );
    assert!(e.contains("edge_u") && e.contains("degenerate"), "{e}");
    let e = err(
        &format!(
            "{FLOOR}{}",
            RECTANGLE.replace("[1.0, 0.0, 0.0]", "[1e8, 0.0, 0.0]")
        ),
        base,
    );
    assert!(e.contains("edge_u"), "{e}");
    let e = err(
        &format!(
            "{FLOOR}{}",
            RECTANGLE.replace("radiance = 3.0", "radiance = 1e13")
        ),
        base,
    );
    assert!(e.contains("radiance"), "{e}");
    // An emitter alone lights a scene.
    assert!(parse(&format!("{FLOOR}{EMITTER}"), base).is_ok());
}

#[test]
fn build_maps_emitting_geometry_to_lights_and_refuses_bad_light_lists() {
    let device = Device::new().unwrap();
    let rect = parse(&format!("{FLOOR}{RECTANGLE}"), Path::new(".")).unwrap();
    let scene = rect.build(&device).unwrap();
    // The floor, then the rectangle's two triangles (black diffuse, appended).
    assert_eq!(scene.geometry_light, vec![None, Some(0)]);
    assert_eq!(scene.environment, None);
    assert_eq!(scene.materials.len(), rect.materials.len() + 1);
    let mesh = parse(&format!("{FLOOR}{EMITTER}"), Path::new(".")).unwrap();
    assert_eq!(
        mesh.build(&device).unwrap().geometry_light,
        vec![None, Some(0)]
    );

    let mut two = parse(
        &format!("{LOOK_DOWN}\n[[lights]]\ntype = \"constant\"\nradiance = 1\n"),
        Path::new("."),
    )
    .unwrap();
    assert_eq!(two.build(&device).unwrap().environment, Some(0));
    two.lights.push(two.lights[0].clone());
    let e = two.build(&device).err().unwrap();
    assert!(e.contains("at most one environment"), "{e}");

    let mut stray = mesh.clone();
    let Light::Mesh(m) = &stray.lights[0] else {
        panic!("a mesh light")
    };
    let mut m = (**m).clone();
    m.object = 7;
    stray.lights[0] = Light::Mesh(std::sync::Arc::new(m));
    let e = stray.build(&device).err().unwrap();
    assert!(e.contains("object 7"), "{e}");
}
