//! Mitsuba XML import (docs/mitsuba-import.md) and PLY meshes: every documented element on
//! a small scene, every class of warned and refused parameter, `--strict`, the committed
//! comparison scenes against their closed form and Mitsuba 3's recorded means and block
//! means (scripts/mitsuba_agreement.py), and the errors.

/// `glints render`'s entry point, compiled in from the binary: the CLI is not part of the
/// library.
#[allow(dead_code)]
#[path = "../src/bin/glints/cli"]
mod cli {
    pub mod farm;
    pub mod render;
}

use glam::{DMat2, DVec2, DVec3, Vec3};
use glints::bsdf::{
    Bitangent, Coating, ComplexIor, Distribution, Material, Metal, SmoothConductor, UvTransform,
};
use glints::import::mitsuba::{parse, EQUAL_ENERGY_SRGB, MIRROR_ALPHA};
use glints::import::{load_any, LoadOptions};
use glints::lights::{Environment, Light};
use glints::limits::MAX_SCENE_MESH_BYTES as MAX_SCENE_OBJ_BYTES;
use glints::render::renderer::{render, Mode, RenderSettings};
use glints::scene::{Integrator, SceneDesc};
use glints::trace::Device;
use std::path::Path;

fn opts(defines: &[&str], strict: bool) -> LoadOptions {
    LoadOptions {
        method: None,
        defines: defines.iter().map(|s| s.to_string()).collect(),
        strict,
    }
}

/// A scene around `body` with a camera and a point light.
fn scene(body: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
<sensor type="perspective"><float name="fov" value="40"/>
<transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
<film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
</sensor>
<emitter type="point"><point name="position" x="0" y="0" z="3"/><rgb name="intensity" value="1"/></emitter>
{body}
</scene>"#
    )
}

fn load(text: &str, base: &Path) -> SceneDesc {
    parse(text, base, &opts(&[], false)).unwrap().scene
}

fn load_err(text: &str) -> String {
    match parse(text, Path::new("."), &opts(&[], false)) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
    (a - b).abs().max_element() <= tol
}

fn render_desc(desc: &SceneDesc) -> (usize, usize, Vec<[f32; 3]>) {
    let device = Device::shared().unwrap();
    let (w, h) = (desc.film.width, desc.film.height);
    let settings = RenderSettings {
        width: w,
        height: h,
        spp: desc.film.spp,
        filter_sigma: desc.film.filter_sigma,
        mode: Mode::Pndf,
        integrator: desc.integrator,
        threads: 0,
        progress: false,
        tile_size: 8,
    };
    let camera = desc.camera.camera(w, h).unwrap();
    let (film, _) = render(&desc.build(&device).unwrap(), &camera, &settings).unwrap();
    let px = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| film.pixel(x, y))
        .collect();
    (w, h, px)
}

fn mean(px: &[[f32; 3]]) -> DVec3 {
    px.iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .sum::<DVec3>()
        / px.len() as f64
}

/// The committed scenes import and render; the diffuse plane under a constant environment
/// is `ρ·L` (L a uniform spectrum: E's sRGB) in every 8×8 block, and the two conductor
/// scenes' means are within 3 % of Mitsuba 3's (docs/PERFORMANCE.md, 512 spp).
#[test]
fn committed_scenes_render() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mitsuba");
    let get = |name: &str, defines: &[&str]| {
        load_any(&dir.join(name), &opts(defines, false))
            .unwrap()
            .scene
    };
    let diffuse = get("diffuse-constant.xml", &["spp=32"]);
    assert_eq!(diffuse.integrator, Integrator::Direct);
    let (w, h, px) = render_desc(&diffuse);
    let expected = DVec3::new(0.2, 0.4, 0.6) * 1.5 * EQUAL_ENERGY_SRGB;
    for by in 0..h / 8 {
        for bx in 0..w / 8 {
            let block: Vec<[f32; 3]> = (0..64)
                .map(|k| px[(by * 8 + k / 8) * w + bx * 8 + k % 8])
                .collect();
            let m = mean(&block);
            assert!(
                ((m - expected) / expected).abs().max_element() < 0.03,
                "block ({bx}, {by}): {m} vs {expected}"
            );
        }
    }
    // Mitsuba 3.9.1's image means at 128×96 (scripts/mitsuba_agreement.py).
    for (name, mitsuba_mean) in [
        ("rough-conductor-point.xml", 0.066_34),
        ("smooth-conductor-constant.xml", 0.635_4),
    ] {
        let desc = get(name, &["spp=16"]);
        let (_, _, px) = render_desc(&desc);
        let m = mean(&px);
        let grey = (m.x + m.y + m.z) / 3.0;
        assert!(
            (grey / mitsuba_mean - 1.0).abs() < 0.03,
            "{name}: mean {grey} vs Mitsuba {mitsuba_mean}"
        );
    }
}

/// `fov` with each `fov_axis` becomes our vertical field of view; `lookat` places the
/// camera; film, sampler and gaussian rfilter set size, spp and σf.
#[test]
fn sensor_film_sampler() {
    let sensor = |axis: &str, w: u32, h: u32| {
        format!(
            r#"<scene version="3.0.0">
<sensor type="perspective"><float name="fov" value="60"/><string name="fov_axis" value="{axis}"/>
<transform name="to_world"><lookat origin="1, 2, 3" target="1, 2, 0" up="0, 1, 0"/></transform>
<sampler type="independent"><integer name="sample_count" value="7"/></sampler>
<film type="hdrfilm"><integer name="width" value="{w}"/><integer name="height" value="{h}"/>
<rfilter type="gaussian"><float name="stddev" value="0.25"/></rfilter></film></sensor>
<emitter type="constant"><rgb name="radiance" value="1"/></emitter>
<shape type="rectangle"/></scene>"#
        )
    };
    let t = (30f64).to_radians().tan();
    let fov = |tan_half: f64| 2.0 * tan_half.atan().to_degrees();
    for (axis, w, h, expected) in [
        ("x", 200, 100, fov(t / 2.0)),
        ("y", 200, 100, 60.0),
        ("diagonal", 400, 300, fov(t * 3.0 / 5.0)),
        ("smaller", 200, 100, 60.0),
        ("smaller", 100, 200, fov(t * 2.0)),
        ("larger", 200, 100, fov(t / 2.0)),
        ("larger", 100, 200, 60.0),
    ] {
        let d = load(&sensor(axis, w, h), Path::new("."));
        assert!(
            (d.camera.fov_deg - expected).abs() < 1e-9,
            "{axis}: {}",
            d.camera.fov_deg
        );
        assert_eq!(
            (d.film.width, d.film.height, d.film.spp),
            (w as usize, h as usize, 7)
        );
        assert_eq!(d.film.filter_sigma, 0.25);
        assert!(close(d.camera.position, DVec3::new(1.0, 2.0, 3.0), 1e-12));
        assert!(close(d.camera.look_at, DVec3::new(1.0, 2.0, 2.0), 1e-12));
        assert!(close(d.camera.up.normalize(), DVec3::Y, 1e-12));
    }
    // A mirroring camera transform is refused.
    let e = load_err(&sensor("x", 8, 8).replace(
        "up=\"0, 1, 0\"/></transform>",
        "up=\"0, 1, 0\"/><scale x=\"-1\"/></transform>",
    ));
    assert!(e.contains("mirrors") && e.starts_with("2: <sensor"), "{e}");
    // A crop window is refused; one covering the whole film is no crop.
    let crop = |w: u32| {
        sensor("x", 8, 8).replace(
            "</film>",
            &format!("<integer name=\"crop_width\" value=\"{w}\"/></film>"),
        )
    };
    let e = load_err(&crop(4));
    assert!(e.contains("crop windows are not supported"), "{e}");
    assert_eq!(load(&crop(8), Path::new(".")).film.width, 8);
}

/// `<default>` and `$name`, overridden by `-D`; undefined names and bad `-D` are errors.
#[test]
fn defaults_and_defines() {
    let text = scene(
        r#"<default name="r" value="0.25"/>
<shape type="rectangle"><bsdf type="diffuse"><rgb name="reflectance" value="$r, $r, 0.5"/></bsdf></shape>"#,
    );
    let albedo = |d: &SceneDesc| match d.materials[0] {
        Material::Diffuse(a) => a,
        _ => panic!("not diffuse"),
    };
    let d = parse(&text, Path::new("."), &opts(&[], false))
        .unwrap()
        .scene;
    assert_eq!(albedo(&d), DVec3::new(0.25, 0.25, 0.5));
    let d = parse(&text, Path::new("."), &opts(&["r=0.75"], false))
        .unwrap()
        .scene;
    assert_eq!(albedo(&d), DVec3::new(0.75, 0.75, 0.5));
    let e = load_err(&scene(
        r#"<shape type="rectangle"><bsdf type="diffuse">
<rgb name="reflectance" value="$nope"/></bsdf></shape>"#,
    ));
    assert!(
        e.starts_with("8: <rgb name=\"reflectance\">") && e.contains("'$nope' is not defined"),
        "{e}"
    );
    let e = parse(&text, Path::new("."), &opts(&["r"], false))
        .err()
        .unwrap();
    assert!(e.contains("expected name=value"), "{e}");
}

/// translate, rotate, scale, matrix compose in order (each applied after the previous).
#[test]
fn transforms() {
    let d = load(
        &scene(
            r#"<shape type="rectangle"><transform name="to_world">
<scale x="2" y="1" z="1"/><rotate z="1" angle="90"/><translate x="10" y="0" z="0"/>
<matrix value="1 0 0 0  0 1 0 5  0 0 1 0  0 0 0 1"/></transform></shape>"#,
        ),
        Path::new("."),
    );
    // Corner (1, 1, 0) → scale (2, 1) → rotate 90° about z (−1, 2) → +10 x → +5 y.
    let p = d.objects[0].mesh.positions[2];
    assert!((p - Vec3::new(9.0, 7.0, 0.0)).length() < 1e-5, "{p}");
}

/// Each shape's geometry: rectangle, disk, cube, sphere (center, radius), obj and ply
/// files (UVs flipped as Mitsuba reads them), flip_normals, face_normals, area emitters.
#[test]
fn shapes() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("tri.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0.25\nvt 1 0.25\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("tri.ply"),
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nproperty float u\nproperty float v\nelement face 1\n\
         property list uchar int vertex_indices\nend_header\n0 0 0 0 0.25\n1 0 0 1 0.25\n0 1 0 0 1\n3 0 1 2\n",
    )
    .unwrap();
    let d = load(
        &scene(
            r#"<shape type="rectangle"/>
<shape type="disk"><boolean name="flip_normals" value="true"/></shape>
<shape type="cube"/>
<shape type="sphere"><point name="center" x="1" y="2" z="3"/><float name="radius" value="0.5"/></shape>
<shape type="obj"><string name="filename" value="tri.obj"/><boolean name="face_normals" value="true"/></shape>
<shape type="ply"><string name="filename" value="tri.ply"/></shape>
<shape type="rectangle"><emitter type="area"><rgb name="radiance" value="2, 3, 4"/></emitter></shape>"#,
        ),
        dir.path(),
    );
    let area = |i: usize| -> f64 {
        let m = &d.objects[i].mesh;
        m.indices
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| m.positions[v as usize].as_dvec3());
                (b - a).cross(c - a).length() / 2.0
            })
            .sum()
    };
    let normal0 = |i: usize| {
        let m = &d.objects[i].mesh;
        let [a, b, c] = m.indices[0].map(|v| m.positions[v as usize].as_dvec3());
        (b - a).cross(c - a).normalize()
    };
    assert!((area(0) - 4.0).abs() < 1e-6);
    assert!(close(normal0(0), DVec3::Z, 1e-6));
    // Rectangle UVs: Mitsuba's v = 0 at y = −1 is our v = 1 (the image's top row).
    let m0 = &d.objects[0].mesh;
    assert_eq!(m0.uvs.as_ref().unwrap()[0].y, 1.0);
    assert!((area(1) - std::f64::consts::PI).abs() < 1e-3);
    assert!(close(normal0(1), DVec3::NEG_Z, 1e-6), "flip_normals");
    assert!((area(2) - 24.0).abs() < 1e-5);
    let s = &d.objects[3].mesh;
    for p in &s.positions {
        assert!((p.as_dvec3() - DVec3::new(1.0, 2.0, 3.0)).length() - 0.5 < 1e-5);
    }
    let (obj, ply) = (&d.objects[4].mesh, &d.objects[5].mesh);
    assert!(
        obj.normals.is_none(),
        "face_normals drops the vertex normals"
    );
    // OBJ: vt as in the file (Mitsuba's flip_tex_coords); PLY: v flipped.
    assert_eq!(obj.uvs.as_ref().unwrap()[0].y, 0.25);
    assert_eq!(ply.uvs.as_ref().unwrap()[0].y, 0.75);
    assert_eq!(obj.positions, ply.positions);
    // The area emitter: a mesh light on object 6; default BSDF diffuse 0.5.
    let mesh_light = d.lights.iter().find_map(|l| match l {
        Light::Mesh(m) => Some(m.clone()),
        _ => None,
    });
    let m = mesh_light.expect("a mesh light");
    assert_eq!((m.object, m.radiance), (6, DVec3::new(2.0, 3.0, 4.0)));
    assert!(
        matches!(d.materials[d.objects[6].material], Material::Diffuse(a) if a == DVec3::splat(0.5))
    );
}

/// BSDF mapping: diffuse, conductor (α = MIRROR_ALPHA), roughconductor (material presets,
/// eta/k, alpha, distribution), plastic (smooth coating, mirror lobe α = MIRROR_ALPHA) and
/// roughplastic (rough coating), twosided, a shared `<ref>`.
#[test]
fn bsdfs() {
    let d = load(
        &scene(
            r#"<bsdf type="twosided" id="gold"><bsdf type="roughconductor">
<string name="material" value="Au"/><float name="alpha" value="0.2"/><string name="distribution" value="ggx"/></bsdf></bsdf>
<shape type="rectangle"><ref id="gold"/></shape>
<shape type="rectangle"><ref name="bsdf" id="gold"/></shape>
<shape type="rectangle"><bsdf type="conductor"><rgb name="eta" value="1, 2, 3"/><rgb name="k" value="4, 5, 6"/></bsdf></shape>
<shape type="rectangle"><bsdf type="roughplastic"><float name="int_ior" value="1.5"/><float name="alpha" value="0.3"/>
<rgb name="diffuse_reflectance" value="0.1, 0.2, 0.3"/></bsdf></shape>
<shape type="rectangle"><bsdf type="plastic"><string name="int_ior" value="bk7"/></bsdf></shape>
<shape type="rectangle"><bsdf type="roughconductor"/></shape>"#,
        ),
        Path::new("."),
    );
    let smooth = |i: usize| match &d.materials[d.objects[i].material] {
        Material::Smooth(s) => s.clone(),
        _ => panic!("object {i} is not a smooth conductor"),
    };
    assert_eq!(
        d.objects[0].material, d.objects[1].material,
        "one material per <ref>"
    );
    let g = smooth(0);
    assert_eq!(g.ior, Metal::Gold.ior());
    assert_eq!(
        (g.microfacet.distribution, g.microfacet.alpha),
        (Distribution::Ggx, 0.2)
    );
    let c = smooth(2);
    assert_eq!(
        (c.ior.eta, c.ior.k),
        (DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 6.0))
    );
    assert_eq!(c.microfacet.alpha, MIRROR_ALPHA);
    let plastic = |i: usize| match &d.materials[d.objects[i].material] {
        Material::Plastic(p) => p.clone(),
        _ => panic!("object {i} is not a plastic"),
    };
    let p = plastic(3);
    assert!((p.eta - 1.5 / 1.000277).abs() < 1e-12);
    assert_eq!(
        (p.microfacet.alpha, p.diffuse_reflectance, p.nonlinear),
        (0.3, DVec3::new(0.1, 0.2, 0.3), false)
    );
    assert!(matches!(p.coating(), Coating::Rough { .. }));
    let p = plastic(4);
    assert!((p.eta - 1.5046 / 1.000277).abs() < 1e-12);
    assert_eq!(p.microfacet.alpha, MIRROR_ALPHA);
    assert!(matches!(p.coating(), Coating::Smooth));
    // Mitsuba's defaults: material "none" (F = 1), Beckmann α = 0.1.
    let n = smooth(5);
    assert_eq!(
        (n.ior.eta, n.ior.k, n.microfacet.alpha),
        (DVec3::ZERO, DVec3::ONE, 0.1)
    );
    assert!((n.ior.fresnel(0.3) - DVec3::ONE).abs().max_element() < 1e-9);
    let e = load_err(&scene(
        r#"<shape type="rectangle"><bsdf type="roughconductor"><string name="material" value="W"/></bsdf></shape>"#,
    ));
    assert!(e.contains("material 'W' has no preset"), "{e}");
}

/// A normalmap with a bitmap around a roughconductor is a glint material: σr = α/√2, the
/// map read raw (2·rgb − 1), the UV transform from the bitmap's to_uv then `tiles`.
#[test]
fn normalmap_is_a_glint_material() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (8, 4);
    let rgb: Vec<f32> = (0..w * h).flat_map(|_| [0.5, 0.6, 0.95]).collect();
    glints::io::write_exr_rgb(&dir.path().join("n.exr"), w, h, &rgb).unwrap();
    let d = load(
        &scene(
            r#"<texture type="bitmap" id="nm"><string name="filename" value="n.exr"/>
<boolean name="raw" value="true"/><transform name="to_uv"><scale x="3" y="2"/></transform></texture>
<shape type="rectangle"><bsdf type="normalmap"><ref name="normalmap" id="nm"/><float name="tiles" value="2"/>
<bsdf type="twosided"><bsdf type="roughconductor"><float name="alpha" value="0.02"/><string name="material" value="Ag"/></bsdf></bsdf>
</bsdf></shape>"#,
        ),
        dir.path(),
    );
    let Material::Glint(g) = &d.materials[0] else {
        panic!("not a glint material")
    };
    assert!((g.sigma_r - 0.02 / 2f64.sqrt()).abs() < 1e-15);
    assert_eq!(g.uv_transform, UvTransform::tiling(DVec2::new(6.0, 4.0)));
    assert_eq!((g.map.width(), g.map.height()), (8, 4));
    assert_eq!(g.ior, Metal::Silver.ior());
    // 2·0.6 − 1 = 0.2 along Mitsuba's t = n × ∂p/∂u.
    let glints::ndf::Texel::Valid([s, t]) = g.map.texel_at(0, 0) else {
        panic!("invalid texel")
    };
    let n = DVec3::new(0.0, 0.2, 0.9).normalize();
    assert!(
        (s as f64).abs() < 1e-6 && (t as f64 - n.y).abs() < 1e-4,
        "{s} {t}"
    );
    assert_eq!(g.bitangent, Bitangent::NormalCrossTangent);
    // A camera pixel's half vector turns across its footprint, as in every front end.
    assert!(g.half_vector_turns);
    // Without raw = true: a warning (read raw all the same), an error with --strict.
    let text = scene(
        r#"<shape type="rectangle"><bsdf type="normalmap"><texture type="bitmap" name="normalmap">
<string name="filename" value="n.exr"/></texture><bsdf type="conductor"/></bsdf></shape>"#,
    );
    let l = parse(&text, dir.path(), &opts(&[], false)).unwrap();
    assert!(
        l.warnings[0].contains("raw = false is ignored"),
        "{:?}",
        l.warnings
    );
    assert!(matches!(l.scene.materials[0], Material::Glint(_)));
    let e = parse(&text, dir.path(), &opts(&[], true)).err().unwrap();
    assert!(e.contains("raw") && e.contains("--strict"), "{e}");
}

/// point (position, intensity), directional (direction = where light travels), constant
/// (a uniform spectrum is E's sRGB), envmap (filename, scale, to_world).
#[test]
fn emitters() {
    let dir = tempfile::tempdir().unwrap();
    let rgb: Vec<f32> = (0..8 * 4).flat_map(|_| [1.0, 2.0, 3.0]).collect();
    glints::io::write_exr_rgb(&dir.path().join("env.exr"), 8, 4, &rgb).unwrap();
    let body = |env: &str| {
        format!(
            r#"<shape type="rectangle"/>
<emitter type="directional"><vector name="direction" x="0" y="0" z="-2"/><rgb name="irradiance" value="3"/></emitter>
{env}"#
        )
    };
    let d = load(
        &scene(&body(
            r#"<emitter type="constant"><spectrum name="radiance" value="2"/></emitter>"#,
        )),
        dir.path(),
    );
    assert_eq!(
        d.lights[0],
        Light::Point {
            position: DVec3::new(0.0, 0.0, 3.0),
            intensity: DVec3::ONE
        }
    );
    assert_eq!(
        d.lights[1],
        Light::Directional {
            direction: DVec3::Z,
            irradiance: DVec3::splat(3.0),
            angular_radius: 0.0
        }
    );
    let Light::Environment(env) = &d.lights[2] else {
        panic!()
    };
    assert!(close(env.le(DVec3::X), 2.0 * EQUAL_ENERGY_SRGB, 1e-12));
    assert!(matches!(**env, Environment::Constant { .. }));
    let d = load(
        &scene(&body(
            r#"<emitter type="envmap"><string name="filename" value="env.exr"/><float name="scale" value="0.5"/>
<transform name="to_world"><rotate y="1" angle="90"/></transform></emitter>"#,
        )),
        dir.path(),
    );
    let Light::Environment(env) = &d.lights[2] else {
        panic!()
    };
    assert!(close(env.le(DVec3::Y), DVec3::new(0.5, 1.0, 1.5), 1e-6));
    let e = load_err(&scene(&body(
        r#"<emitter type="envmap"><string name="filename" value="env.exr"/>
<transform name="to_world"><scale value="2"/></transform></emitter>"#,
    )));
    assert!(e.contains("to_world must be a rotation"), "{e}");
}

/// direct and path (max_depth; −1 is our longest path), volpath as path; no integrator is
/// Mitsuba's path.
#[test]
fn integrators() {
    let with = |i: &str| {
        load(
            &scene(&format!("{i}<shape type=\"rectangle\"/>")),
            Path::new("."),
        )
    };
    assert_eq!(
        with(r#"<integrator type="direct"/>"#).integrator,
        Integrator::Direct
    );
    let p = with(r#"<integrator type="path"><integer name="max_depth" value="5"/></integrator>"#);
    assert_eq!(p.integrator, Integrator::Path { max_depth: 5 });
    let p = with(r#"<integrator type="path"><integer name="max_depth" value="-1"/></integrator>"#);
    assert_eq!(p.integrator, Integrator::Path { max_depth: 1024 });
    assert_eq!(with("").integrator, Integrator::Path { max_depth: 1024 });
    let p =
        with(r#"<integrator type="volpath"><integer name="max_depth" value="4"/></integrator>"#);
    assert_eq!(p.integrator, Integrator::Path { max_depth: 4 });
    let e = load_err(&scene(
        r#"<integrator type="ptracer"/><shape type="rectangle"/>"#,
    ));
    assert!(
        e.starts_with("7: <integrator type=\"ptracer\">") && e.contains("not supported"),
        "{e}"
    );
}

/// Errors name the element and line; a parameter Mitsuba does not have is refused.
#[test]
fn errors_name_element_and_line() {
    let e = load_err(&scene(
        r#"<shape type="rectangle"><bsdf type="dielectric"/></shape>"#,
    ));
    assert!(
        e.starts_with("7: <bsdf type=\"dielectric\">: BSDF 'dielectric' is not supported"),
        "{e}"
    );
    let text = scene(
        r#"<shape type="rectangle"><bsdf type="diffuse"><float name="shininess" value="3"/></bsdf></shape>"#,
    );
    let e = load_err(&text);
    assert!(
        e.starts_with("7: <float name=\"shininess\">")
            && e.contains("'shininess' is not a parameter of <bsdf type=\"diffuse\">"),
        "{e}"
    );
    for (bad, says) in [
        (
            r#"<scene version="0.6.0"></scene>"#,
            "version 0.6.0 is not supported",
        ),
        (
            r#"<scene version="3.0.0"><shape type="rectangle"/></scene>"#,
            "no <sensor>",
        ),
        (
            r#"<scene version="3.0.0"><include filename="x.xml"/></scene>"#,
            "<include> is not supported",
        ),
        (r#"<scene version="3.0.0"><shape"#, "invalid XML"),
        (
            r#"<!DOCTYPE x [<!ENTITY a "b">]><scene version="3.0.0"/>"#,
            "invalid XML",
        ),
    ] {
        let e = load_err(bad);
        assert!(e.contains(says), "{bad}: {e}");
    }
    // A BSDF that wraps itself ends at the nesting cap.
    let e = load_err(&scene(
        r#"<bsdf type="twosided" id="loop"><ref id="loop"/></bsdf><shape type="rectangle"><ref id="loop"/></shape>"#,
    ));
    assert!(e.contains("nest deeper"), "{e}");
    let e = load_err(&scene(
        r#"<shape type="rectangle"><ref id="missing"/></shape>"#,
    ));
    assert!(e.contains("no element has id 'missing'"), "{e}");
}

/// `glints render X.xml -D ...` through the CLI entry point; -D on a TOML scene is refused.
#[test]
fn cli_renders_xml_with_defines() {
    let dir = tempfile::tempdir().unwrap();
    let xml = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mitsuba/diffuse-constant.xml");
    let out = dir.path().join("x.exr");
    let args = cli::render::RenderArgs {
        scene: Some(xml),
        output: out.clone(),
        quiet: true,
        defines: vec!["width=16".into(), "height=8".into(), "spp=2".into()],
        ..Default::default()
    };
    cli::render::run_render(&args).unwrap();
    let img = glints::io::read_image(&out).unwrap();
    assert_eq!((img.width, img.height), (16, 8));
    let toml = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/example.toml");
    let e = load_any(&toml, &opts(&["a=1"], false)).err().unwrap();
    assert!(e.contains("-D parameters apply to Mitsuba XML"), "{e}");
}

/// PLY: ASCII, binary little- and big-endian read the same mesh (a quad fan-triangulated,
/// normals and UVs kept, an extra element skipped); bad files are errors; a TOML scene
/// takes `mesh = "file.ply"`.
#[test]
fn ply_meshes() {
    use glints::scene::meshes::parse_ply;
    let verts = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let header = |format: &str| {
        format!(
            "ply\nformat {format} 1.0\ncomment test\nelement vertex 4\nproperty float x\n\
             property float y\nproperty float z\nproperty float nx\nproperty float ny\n\
             property float nz\nproperty float s\nproperty float t\nelement face 1\n\
             property list uchar int vertex_indices\nelement extra 1\nproperty double w\nend_header\n"
        )
    };
    let mut ascii = header("ascii");
    for v in &verts {
        ascii.push_str(&format!(
            "{} {} {} 0 0 1 {} {}\n",
            v[0], v[1], v[2], v[0], v[1]
        ));
    }
    ascii.push_str("4 0 1 2 3\n7.5\n");
    let binary = |big: bool| {
        let mut b = header(if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        })
        .into_bytes();
        let f = |b: &mut Vec<u8>, x: f32| {
            b.extend(if big {
                x.to_be_bytes()
            } else {
                x.to_le_bytes()
            })
        };
        for v in &verts {
            for x in [v[0], v[1], v[2], 0.0, 0.0, 1.0, v[0], v[1]] {
                f(&mut b, x);
            }
        }
        b.push(4);
        for i in 0..4i32 {
            b.extend(if big {
                i.to_be_bytes()
            } else {
                i.to_le_bytes()
            });
        }
        b.extend(if big {
            7.5f64.to_be_bytes()
        } else {
            7.5f64.to_le_bytes()
        });
        b
    };
    let a = parse_ply(ascii.as_bytes()).unwrap();
    assert_eq!(a.indices, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(a.normals.as_ref().unwrap()[2], Vec3::Z);
    assert_eq!(a.uvs.as_ref().unwrap()[2], glam::Vec2::new(1.0, 1.0));
    for big in [false, true] {
        let b = parse_ply(&binary(big)).unwrap();
        assert_eq!(
            (&b.positions, &b.indices, &b.uvs),
            (&a.positions, &a.indices, &a.uvs)
        );
    }
    let bad_index = ascii.replace("4 0 1 2 3", "3 0 1 9");
    assert!(parse_ply(bad_index.as_bytes())
        .unwrap_err()
        .contains("names vertex 9"));
    let huge =
        header("binary_little_endian").replace("element vertex 4", "element vertex 4000000000");
    assert!(parse_ply(huge.as_bytes())
        .unwrap_err()
        .contains("more than the"));
    assert!(parse_ply(b"plx\n").unwrap_err().contains("end_header"));
    // A TOML scene with a PLY mesh.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("quad.ply"), &ascii).unwrap();
    let toml = r#"
[camera]
position = [0.5, 0.5, 3]
look_at = [0.5, 0.5, 0]
[materials.white]
type = "diffuse"
albedo = 0.5
[[objects]]
mesh = "quad.ply"
material = "white"
[[lights]]
type = "point"
position = [0, 0, 2]
intensity = 1
"#;
    let d = glints::scene::file::parse(toml, dir.path()).unwrap();
    assert_eq!(d.objects[0].mesh.indices.len(), 2);
}

/// The rest of the documented subset: thinlens, hdrfilm and sampler defaults, 9-number
/// matrices, obj and ply `flip_tex_coords`, equal
/// `alpha_u`/`alpha_v` (unequal refused), `specular_reflectance`, emitters' `to_world` and
/// `<float>` powers, and the XML bounds.
#[test]
fn remaining_subset_and_bounds() {
    let d = load(
        r#"<scene version="3.0.0"><sensor type="thinlens"><float name="fov" value="30"/>
<float name="aperture_radius" value="0.1"/><float name="focus_distance" value="4"/></sensor>
<emitter type="point"><transform name="to_world"><translate x="1" y="2" z="3"/></transform>
<float name="intensity" value="2"/></emitter>
<emitter type="directional"><transform name="to_world"><matrix value="0 0 1  0 1 0  -1 0 0"/></transform>
<rgb name="irradiance" value="1"/></emitter>
<shape type="rectangle"><bsdf type="roughconductor"><float name="alpha_u" value="0.2"/>
<float name="alpha_v" value="0.2"/><rgb name="specular_reflectance" value="1"/></bsdf></shape></scene>"#,
        Path::new("."),
    );
    assert_eq!((d.film.width, d.film.height, d.film.spp), (768, 576, 4));
    assert_eq!(
        (d.camera.aperture_radius, d.camera.focus_distance),
        (0.1, 4.0)
    );
    assert_eq!(
        d.lights[0],
        Light::Point {
            position: DVec3::new(1.0, 2.0, 3.0),
            intensity: DVec3::splat(2.0)
        }
    );
    // The matrix (row-major) maps Mitsuba's default direction +z to +x, the way light
    // travels: ours points back to the light, −x.
    let Light::Directional { direction, .. } = d.lights[1] else {
        panic!()
    };
    assert!(close(direction, DVec3::NEG_X, 1e-12), "{direction}");
    let Material::Smooth(s) = &d.materials[0] else {
        panic!()
    };
    assert_eq!(s.microfacet.alpha, 0.2);
    for bad in [
        r#"<float name="alpha_u" value="0.2"/><float name="alpha_v" value="0.3"/>"#,
        r#"<rgb name="specular_reflectance" value="0.5"/>"#,
    ] {
        let e = load_err(&scene(&format!(
            r#"<shape type="rectangle"><bsdf type="roughconductor">{bad}</bsdf></shape>"#
        )));
        assert!(e.contains("not supported"), "{e}");
    }
    // flip_tex_coords = false on an OBJ: its v is flipped as for Mitsuba's own UVs; = true
    // on a PLY: used as stored (Mitsuba flips it).
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("t.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0.25\nvt 1 0.25\nvt 0 1\nf 1/1 2/2 3/3\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("t.ply"),
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nproperty float u\nproperty float v\nelement face 1\n\
         property list uchar int vertex_indices\nend_header\n0 0 0 0 0.25\n1 0 0 1 0.25\n0 1 0 0 1\n3 0 1 2\n",
    )
    .unwrap();
    let d = load(
        &scene(
            r#"<shape type="obj"><string name="filename" value="t.obj"/>
<boolean name="flip_tex_coords" value="false"/></shape>
<shape type="ply"><string name="filename" value="t.ply"/>
<boolean name="flip_tex_coords" value="true"/></shape>"#,
        ),
        dir.path(),
    );
    assert_eq!(d.objects[0].mesh.uvs.as_ref().unwrap()[0].y, 0.75);
    assert_eq!(d.objects[1].mesh.uvs.as_ref().unwrap()[0].y, 0.25);
    // --strict on a TOML scene is refused; --lenient (the default) is accepted.
    let toml = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/example.toml");
    let e = load_any(&toml, &opts(&[], true)).err().unwrap();
    assert!(e.contains("--strict applies to Mitsuba XML"), "{e}");
    // Bounds: XML node count, substituted value size.
    let many = format!(
        "<scene version=\"3.0.0\">{}</scene>",
        "<a/>".repeat(glints::limits::MAX_XML_NODES as usize)
    );
    assert!(load_err(&many).contains("invalid XML"));
    let big = scene(&format!(
        r#"<default name="x" value="{}"/><shape type="rectangle"><string name="s" value="$x$x"/></shape>"#,
        "1".repeat(40_000)
    ));
    assert!(load_err(&big).contains("grows past"));
}

/// The mesh files of all shapes are sized before the first is read: two sparse files of
/// half the limit and a byte each (zeros; reading one would take seconds and fail
/// otherwise) give the total's error at the third shape, after a good OBJ. Negative
/// control: with a small bad PLY instead of the second, the total fits and the first file
/// that fails is that PLY, read before the big OBJ after it.
#[test]
fn mesh_bytes_are_totalled_before_any_is_read() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("tri.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    for name in ["a.obj", "b.ply"] {
        let f = std::fs::File::create(dir.path().join(name)).unwrap();
        f.set_len(MAX_SCENE_OBJ_BYTES / 2 + 1).unwrap();
    }
    let shape = |t: &str, f: &str| {
        format!("<shape type=\"{t}\"><string name=\"filename\" value=\"{f}\"/></shape>\n")
    };
    let body = [
        shape("obj", "tri.obj"),
        shape("obj", "a.obj"),
        shape("ply", "b.ply"),
    ]
    .concat();
    let e = match parse(&scene(&body), dir.path(), &opts(&[], false)) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    };
    assert!(
        e.contains(&format!(
            "the mesh files exceed {MAX_SCENE_OBJ_BYTES} bytes together"
        )),
        "{e}"
    );
    // The error names the third shape's line (the scene's shapes start on line 7).
    assert!(e.starts_with("9:") || e.contains("line 9"), "{e}");
    std::fs::write(dir.path().join("bad.ply"), "not a ply\n").unwrap();
    let fits = [
        shape("obj", "tri.obj"),
        shape("ply", "bad.ply"),
        shape("obj", "a.obj"),
    ]
    .concat();
    let e = match parse(&scene(&fits), dir.path(), &opts(&[], false)) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    };
    assert!(!e.contains("together") && e.contains("bad.ply"), "{e}");
}

/// A scene whose parts between markers a case replaces: `<!--TOP-->` (the integrator),
/// `<!--SENSOR-->`, `<!--SAMPLER-->` (the whole sampler), `<!--FILM-->`, `<!--RFILTER-->`,
/// `<!--SHAPE-->`, `<!--BSDF-->` (the whole BSDF) and `<!--EMITTER-->`. As it stands it
/// loads without a warning.
const TEMPLATE: &str = r#"<scene version="3.0.0"><!--TOP-->
<sensor type="perspective"><float name="fov" value="40"/><!--SENSOR-->
<transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
<!--SAMPLER-->
<film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/><!--FILM--><!--RFILTER--></film>
</sensor>
<emitter type="point"><point name="position" x="0" y="0" z="3"/><rgb name="intensity" value="1"/><!--EMITTER--></emitter>
<shape type="rectangle"><!--SHAPE--><!--BSDF--></shape>
</scene>"#;

fn variant(edits: &[(&str, &str)]) -> String {
    edits
        .iter()
        .fold(TEMPLATE.to_string(), |s, (marker, text)| {
            assert!(s.contains(marker), "{marker}");
            s.replace(marker, text)
        })
}

/// A directory with the normal map `n.exr` and the environment `env.exr` the cases use.
fn assets() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let rgb: Vec<f32> = (0..8 * 4).flat_map(|_| [0.5, 0.55, 0.95]).collect();
    glints::io::write_exr_rgb(&dir.path().join("n.exr"), 8, 4, &rgb).unwrap();
    glints::io::write_exr_rgb(&dir.path().join("env.exr"), 8, 4, &rgb).unwrap();
    dir
}

/// A normal-mapped conductor with `bitmap` inside the bitmap and `extra` in the normalmap.
fn normal_mapped(bitmap: &str, extra: &str) -> String {
    format!(
        r#"<bsdf type="normalmap">{extra}<texture type="bitmap" name="normalmap">
<string name="filename" value="n.exr"/>{bitmap}</texture><bsdf type="roughconductor"/></bsdf>"#
    )
}

/// Every class of warned parameter (docs/mitsuba-import.md, "Parameters"): by default the
/// scene loads with exactly that one warning, naming the element, its line and why; with
/// `--strict` it is an error saying so. The template itself loads without a warning.
#[test]
fn every_warned_parameter_class_warns_and_strict_refuses() {
    let dir = assets();
    let plain = parse(&variant(&[]), dir.path(), &opts(&[], false)).unwrap();
    assert!(plain.warnings.is_empty(), "{:?}", plain.warnings);
    let raw = r#"<boolean name="raw" value="true"/>"#;
    let cases: Vec<(&str, (&str, String), &str)> = vec![
        (
            "film output format",
            ("<!--FILM-->", r#"<string name="pixel_format" value="rgb"/>"#.into()),
            "5: <string name=\"pixel_format\">: pixel_format is ignored: the output is a linear RGB EXR",
        ),
        (
            "film banner",
            ("<!--FILM-->", r#"<boolean name="banner" value="false"/>"#.into()),
            "banner is ignored",
        ),
        (
            "film border sampling",
            ("<!--FILM-->", r#"<boolean name="sample_border" value="false"/>"#.into()),
            "sample_border = false is ignored",
        ),
        (
            "reconstruction filter mapped to a Gaussian",
            ("<!--RFILTER-->", r#"<rfilter type="box"/>"#.into()),
            "rfilter 'box' is approximated by a Gaussian of the same variance, σ = 0.2887 px",
        ),
        (
            "sampler type",
            ("<!--SAMPLER-->", r#"<sampler type="stratified"><integer name="sample_count" value="9"/></sampler>"#.into()),
            "sampler 'stratified' is replaced by independent samples",
        ),
        (
            "sampler seed",
            ("<!--SAMPLER-->", r#"<sampler type="independent"><integer name="seed" value="7"/></sampler>"#.into()),
            "seed is ignored",
        ),
        (
            "sample counts per strategy",
            ("<!--TOP-->", r#"<integrator type="direct"><integer name="emitter_samples" value="1"/></integrator>"#.into()),
            "emitter_samples is ignored: glints samples every strategy once",
        ),
        (
            "a strategy turned off",
            ("<!--TOP-->", r#"<integrator type="direct"><integer name="bsdf_samples" value="0"/></integrator>"#.into()),
            "at 0 Mitsuba drops that strategy",
        ),
        (
            "passes and time limits",
            ("<!--TOP-->", r#"<integrator type="path"><integer name="samples_per_pass" value="4"/></integrator>"#.into()),
            "samples_per_pass is ignored",
        ),
        (
            "Russian roulette depth",
            ("<!--TOP-->", r#"<integrator type="path"><integer name="rr_depth" value="2"/></integrator>"#.into()),
            "rr_depth is ignored",
        ),
        (
            "hidden emitters",
            ("<!--TOP-->", r#"<integrator type="path"><boolean name="hide_emitters" value="true"/></integrator>"#.into()),
            "hide_emitters = true is ignored: emitters the camera sees directly",
        ),
        (
            "clipping planes",
            ("<!--SENSOR-->", r#"<float name="near_clip" value="0.1"/>"#.into()),
            "near_clip is ignored: rays are not clipped",
        ),
        (
            "differentiable-rendering weights",
            ("<!--SHAPE-->", r#"<float name="silhouette_sampling_weight" value="2"/>"#.into()),
            "silhouette_sampling_weight is ignored",
        ),
        (
            "light selection weights",
            ("<!--EMITTER-->", r#"<float name="sampling_weight" value="2"/>"#.into()),
            "sampling_weight is ignored",
        ),
        (
            "environment sampling",
            ("<!--TOP-->", r#"<emitter type="envmap"><string name="filename" value="env.exr"/><boolean name="mis_compensation" value="true"/></emitter>"#.into()),
            "mis_compensation is ignored",
        ),
        (
            "microfacet sampling",
            ("<!--BSDF-->", r#"<bsdf type="roughconductor"><boolean name="sample_visible" value="false"/></bsdf>"#.into()),
            "sample_visible = false is ignored",
        ),
        (
            "normal maps read raw",
            ("<!--BSDF-->", normal_mapped("", "")),
            "raw = false is ignored: the map is read raw",
        ),
        (
            "texture storage and filtering",
            ("<!--BSDF-->", normal_mapped(&format!(r#"{raw}<string name="filter_type" value="nearest"/>"#), "")),
            "filter_type is ignored: the P-NDF filters the map itself",
        ),
        (
            "normal-map shading corrections",
            ("<!--BSDF-->", normal_mapped(raw, r#"<boolean name="use_shadowing_function" value="true"/>"#)),
            "use_shadowing_function = true is ignored",
        ),
    ];
    for (class, (marker, text), says) in cases {
        let text = variant(&[(marker, &text)]);
        let loaded =
            parse(&text, dir.path(), &opts(&[], false)).unwrap_or_else(|e| panic!("{class}: {e}"));
        assert_eq!(loaded.warnings.len(), 1, "{class}: {:?}", loaded.warnings);
        assert!(
            loaded.warnings[0].contains(says),
            "{class}: {}",
            loaded.warnings[0]
        );
        assert!(
            loaded.warnings[0]
                .split(':')
                .next()
                .unwrap()
                .parse::<u32>()
                .is_ok(),
            "{class}: no line in {}",
            loaded.warnings[0]
        );
        let e = parse(&text, dir.path(), &opts(&[], true)).err().unwrap();
        assert!(
            e.contains(says) && e.contains("--strict"),
            "{class} (strict): {e}"
        );
    }
}

/// Every class of refused parameter or element: an error naming the element, its line and
/// why, with or without `--strict`.
#[test]
fn every_refused_parameter_class_is_an_error() {
    let dir = assets();
    let cases: Vec<(&str, (&str, String), &str)> = vec![
        (
            "crop windows",
            ("<!--FILM-->", r#"<integer name="crop_offset_x" value="2"/>"#.into()),
            "5: <integer name=\"crop_offset_x\">: crop windows are not supported",
        ),
        (
            "lens shift",
            ("<!--SENSOR-->", r#"<float name="principal_point_offset_x" value="0.1"/>"#.into()),
            "principal_point_offset_x is not supported: it shifts the image",
        ),
        (
            "sensor response",
            ("<!--SENSOR-->", r#"<spectrum name="srf" value="1"/>"#.into()),
            "sensor response functions (srf) are not supported",
        ),
        (
            "sharpening filters",
            ("<!--RFILTER-->", r#"<rfilter type="lanczos"/>"#.into()),
            "rfilter 'lanczos' is not supported: it sharpens",
        ),
        (
            "a parameter Mitsuba does not have",
            ("<!--SHAPE-->", r#"<float name="radius" value="2"/>"#.into()),
            "'radius' is not a parameter of <shape type=\"rectangle\">",
        ),
        (
            "an unsupported plugin",
            ("<!--BSDF-->", r#"<bsdf type="dielectric"/>"#.into()),
            "BSDF 'dielectric' is not supported",
        ),
        (
            "an unsupported emitter",
            ("<!--TOP-->", r#"<emitter type="spot"/>"#.into()),
            "emitter 'spot' is not supported",
        ),
        (
            "an unsupported integrator",
            ("<!--TOP-->", r#"<integrator type="aov"/>"#.into()),
            "integrator 'aov' is not supported",
        ),
        (
            "textured colours",
            ("<!--BSDF-->", r#"<bsdf type="diffuse"><texture type="checkerboard" name="reflectance"/></bsdf>"#.into()),
            "'reflectance' as a <texture> is not supported",
        ),
        (
            "anisotropic roughness",
            ("<!--BSDF-->", r#"<bsdf type="roughplastic"><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/></bsdf>"#.into()),
            "anisotropic roughness is not supported",
        ),
        (
            "tinted specular lobes",
            ("<!--BSDF-->", r#"<bsdf type="plastic"><rgb name="specular_reflectance" value="0.5"/></bsdf>"#.into()),
            "specular_reflectance other than 1 is not supported",
        ),
        (
            "participating media",
            ("<!--SHAPE-->", r#"<medium type="homogeneous" name="interior"/>"#.into()),
            "participating media are not supported",
        ),
        (
            "texture wrapping",
            ("<!--BSDF-->", normal_mapped(r#"<boolean name="raw" value="true"/><string name="wrap_mode" value="clamp"/>"#, "")),
            "wrap_mode 'clamp' is not supported",
        ),
        (
            "measured spectra",
            ("<!--EMITTER-->", r#"<spectrum name="x" value="400:1, 700:2"/>"#.into()),
            "wavelength:value spectra are not supported",
        ),
        (
            "two fields of view",
            ("<!--SENSOR-->", r#"<string name="focal_length" value="35mm"/>"#.into()),
            "give either fov or focal_length",
        ),
        (
            "fov_axis with focal_length",
            (
                r#"<float name="fov" value="40"/>"#,
                r#"<string name="focal_length" value="35mm"/><string name="fov_axis" value="y"/>"#
                    .into(),
            ),
            "'fov_axis' is not a parameter of <sensor type=\"perspective\">",
        ),
        (
            "a path length out of range",
            ("<!--TOP-->", r#"<integrator type="path"><integer name="max_depth" value="0"/></integrator>"#.into()),
            "max_depth must be -1 or in 1..=1024",
        ),
        (
            "a normal map around another BSDF",
            ("<!--BSDF-->", normal_mapped("", "").replace("roughconductor", "diffuse")),
            "a normalmap is supported around a conductor or roughconductor only",
        ),
        (
            "another plugin inside a shape",
            ("<!--SHAPE-->", r#"<sensor type="perspective"/>"#.into()),
            "is not supported inside <shape type=\"rectangle\">",
        ),
        (
            "two-faced BSDFs",
            ("<!--BSDF-->", r#"<bsdf type="twosided"><bsdf type="diffuse"/><bsdf type="conductor"/></bsdf>"#.into()),
            "one nested BSDF is supported",
        ),
    ];
    for (class, (marker, text), says) in cases {
        for strict in [false, true] {
            let e = match parse(&variant(&[(marker, &text)]), dir.path(), &opts(&[], strict)) {
                Ok(_) => panic!("{class}: expected an error"),
                Err(e) => e,
            };
            assert!(e.contains(says), "{class}: {e}");
            let (line, rest) = e.split_once(": <").unwrap();
            assert!(
                line.parse::<u32>().is_ok() && rest.contains(">: "),
                "{class}: {e}"
            );
        }
    }
}

/// Parameters used as Mitsuba uses them or without effect in Mitsuba either load without a
/// warning: a crop covering the whole film, sample_border = true, hide_emitters = false,
/// sample_visible = true, volpath, a zero lens shift, shutter times, a pinhole's
/// focus_distance, a constant environment's to_world, allow_transmission, face_normals on a
/// rectangle; focal_length sets the field of view as Mitsuba does (its x fov measured:
/// 38.1848° for the default 50 mm on 768 × 576, 57.8712° for 35 mm on 200 × 100), and a
/// thin lens focuses at far_clip (1e4) by default.
#[test]
fn used_parameters_load_silently() {
    let dir = assets();
    let quiet = variant(&[
        (
            "<!--TOP-->",
            r#"<integrator type="volpath"><boolean name="hide_emitters" value="false"/></integrator>
<emitter type="constant"><rgb name="radiance" value="0.1"/><transform name="to_world"><rotate y="1" angle="20"/></transform></emitter>"#,
        ),
        (
            "<!--SENSOR-->",
            r#"<float name="principal_point_offset_y" value="0"/><float name="shutter_open" value="0"/>
<float name="shutter_close" value="1"/><float name="focus_distance" value="3"/>"#,
        ),
        (
            "<!--FILM-->",
            r#"<integer name="crop_width" value="16"/><integer name="crop_offset_y" value="0"/>
<boolean name="sample_border" value="true"/>"#,
        ),
        (
            "<!--SHAPE-->",
            r#"<boolean name="face_normals" value="true"/>"#,
        ),
        (
            "<!--BSDF-->",
            r#"<bsdf type="twosided"><boolean name="allow_transmission" value="false"/>
<bsdf type="roughconductor"><boolean name="sample_visible" value="true"/></bsdf></bsdf>"#,
        ),
    ]);
    let l = parse(&quiet, dir.path(), &opts(&[], true)).unwrap();
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    assert_eq!(l.scene.integrator, Integrator::Path { max_depth: 1024 });
    // focal_length: Mitsuba's x fov, our vertical fov through the aspect.
    for (lens, (w, h), x_fov) in [
        ("", (768, 576), 38.184841),
        (
            r#"<string name="focal_length" value="35mm"/>"#,
            (200, 100),
            57.871193,
        ),
    ] {
        let text = TEMPLATE
            .replace(r#"<float name="fov" value="40"/>"#, lens)
            .replace(
                r#"value="16"/><integer name="height" value="12""#,
                &format!(r#"value="{w}"/><integer name="height" value="{h}""#),
            );
        let d = parse(&text, dir.path(), &opts(&[], true)).unwrap().scene;
        let aspect = w as f64 / h as f64;
        let expected = 2.0
            * ((x_fov / 2.0f64).to_radians().tan() / aspect)
                .atan()
                .to_degrees();
        assert!(
            (d.camera.fov_deg - expected).abs() < 1e-4,
            "{lens}: {} vs {expected}",
            d.camera.fov_deg
        );
    }
    let thin = TEMPLATE.replace(
        r#"<sensor type="perspective"><float name="fov" value="40"/>"#,
        r#"<sensor type="thinlens"><float name="fov" value="40"/><float name="aperture_radius" value="0.01"/>"#,
    );
    let d = parse(&thin, dir.path(), &opts(&[], true)).unwrap().scene;
    assert_eq!(d.camera.focus_distance, 1e4);
}

/// `glints render s.xml` prints the warning and renders; `glints render s.xml --strict`
/// refuses the same scene naming the parameter; `--lenient` (the default behaviour) is
/// accepted, and does not combine with `--strict`.
#[test]
fn cli_strict_refuses_what_is_otherwise_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join("s.xml");
    let text = variant(&[(
        "<!--FILM-->",
        r#"<string name="pixel_format" value="rgb"/>"#,
    )]);
    std::fs::write(&xml, text).unwrap();
    let glints = |flags: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_glints"))
            .arg("render")
            .arg(&xml)
            .args(["-q", "-o"])
            .arg(dir.path().join("o.exr"))
            .args(flags)
            .output()
            .unwrap()
    };
    let says = "5: <string name=\"pixel_format\">: pixel_format is ignored";
    for flags in [&[][..], &["--lenient"]] {
        let o = glints(flags);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success() && err.contains(says), "{flags:?}: {err}");
    }
    let o = glints(&["--strict"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains(says) && err.contains("--strict"),
        "{err}"
    );
    assert!(!glints(&["--strict", "--lenient"]).status.success());
}

/// Grey 8×8-block means of `px` (`w` wide), row by row.
fn block_means(w: usize, h: usize, px: &[[f32; 3]]) -> Vec<f64> {
    let mut out = Vec::new();
    for by in 0..h / 8 {
        for bx in 0..w / 8 {
            let block: Vec<[f32; 3]> = (0..64)
                .map(|k| px[(by * 8 + k / 8) * w + bx * 8 + k % 8])
                .collect();
            let m = mean(&block);
            out.push((m.x + m.y + m.z) / 3.0);
        }
    }
    out
}

/// The RMSE of `ours − reference` over the reference's mean.
fn relative_rmse(ours: &[f64], reference: &[f64]) -> f64 {
    let n = reference.len() as f64;
    let mse = ours
        .iter()
        .zip(reference)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / n;
    mse.sqrt() / (reference.iter().sum::<f64>() / n)
}

fn committed(name: &str, defines: &[&str]) -> SceneDesc {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mitsuba");
    load_any(&dir.join(name), &opts(defines, false))
        .unwrap()
        .scene
}

/// A flipped, turned and offset normal map (`normalmap-to-uv.xml`: to_uv = scale (2, −2),
/// rotate 30°, translate (0.3, 2)) against Mitsuba 3.9.1's 8×8-block means at 64×48 (1024
/// spp, `scripts/mitsuba_agreement.py`): the blocks span 0.09–8 and ours are within 15 %
/// RMSE of the mean (measured 9.4 % at 8 spp; the rest is the P-NDF's projected-area
/// weighting of tilted facets, which Mitsuba's normal mapping leaves out, see
/// docs/mitsuba-import.md). Negative control: the same map without the flip is 171 % off.
#[test]
fn normal_map_to_uv_matches_mitsuba() {
    const MITSUBA_BLOCKS: [f64; 48] = [
        0.1035, 0.0955, 0.3219, 0.8794, 0.9582, 3.8927, 2.2678, 1.0440, //
        0.3521, 0.1777, 5.4931, 5.0462, 1.4344, 2.4527, 1.3961, 3.0848, //
        5.1694, 0.1480, 2.1742, 2.3508, 3.1618, 2.9591, 1.8412, 1.3458, //
        8.0310, 1.3638, 0.1720, 0.4765, 0.8161, 0.5593, 0.1861, 3.3334, //
        2.4739, 1.0532, 0.3860, 0.6103, 0.0945, 0.1426, 0.3405, 6.3382, //
        5.4613, 0.4328, 0.4203, 0.9311, 0.1966, 0.3298, 0.2816, 1.2438,
    ];
    let mut desc = committed("normalmap-to-uv.xml", &["spp=8", "width=64", "height=48"]);
    let Material::Glint(g) = &desc.materials[0] else {
        panic!("not a glint material")
    };
    // Mitsuba's to_uv, composed in order: T(0.3, 2) · R(30°) · S(2, −2).
    let (s, c) = 30f64.to_radians().sin_cos();
    let linear = DMat2::from_cols(DVec2::new(c, s), DVec2::new(-s, c))
        * DMat2::from_diagonal(DVec2::new(2.0, -2.0));
    assert!(g.uv_transform.linear.abs_diff_eq(linear, 1e-12));
    assert!(g
        .uv_transform
        .offset
        .abs_diff_eq(DVec2::new(0.3, 2.0), 1e-12));
    let (w, h, px) = render_desc(&desc);
    let rmse = relative_rmse(&block_means(w, h, &px), &MITSUBA_BLOCKS);
    assert!(rmse < 0.15, "block RMSE {rmse}");
    let Material::Glint(g) = &mut desc.materials[0] else {
        unreachable!()
    };
    g.uv_transform.linear *= DMat2::from_diagonal(DVec2::new(1.0, -1.0));
    let (w, h, px) = render_desc(&desc);
    let unflipped = relative_rmse(&block_means(w, h, &px), &MITSUBA_BLOCKS);
    assert!(unflipped > 0.8, "control: block RMSE {unflipped}");
}

/// A normal map reads in Mitsuba's frame `(∂p/∂u, n × ∂p/∂u, n)` whatever the UV layout's
/// handedness: a rectangle and an OBJ quad over the same square, the quad's UVs mirrored in
/// v (as most OBJ exports are once Mitsuba flips them), render the same tilted map alike. A
/// directional light sits in the mirror direction of the map's normal (tilted 12° towards
/// `s + 1.33 t`), so only a map read the right way round reflects it to the camera. Read
/// along ∂p/∂v instead (the TOML convention), the quad is right but the rectangle, whose v
/// the importer flips, is dark: no fixed flip of the map serves both layouts.
#[test]
fn normal_map_frame_ignores_uv_handedness() {
    let dir = tempfile::tempdir().unwrap();
    let (sin, cos) = 12f64.to_radians().sin_cos();
    let n = DVec3::new(0.6 * sin, 0.8 * sin, cos);
    let rgb: Vec<f32> = (0..16)
        .flat_map(|_| (n * 0.5 + 0.5).as_vec3().to_array())
        .collect();
    glints::io::write_exr_rgb(&dir.path().join("tilt.exr"), 4, 4, &rgb).unwrap();
    // The view is +z; the light comes from its mirror image about n (the rectangle's s is
    // +x and Mitsuba's t = n × s is +y).
    let from = n * (2.0 * n.z) - DVec3::Z;
    // Mitsuba's rectangle: corners (±1, ±1), u = (x + 1)/2, v = (y + 1)/2 (Mitsuba's v).
    // The quad's file v is (y + 1)/2 too, which Mitsuba's flip_tex_coords turns into
    // (1 − y)/2: mirrored.
    std::fs::write(
        dir.path().join("quad.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    )
    .unwrap();
    let render_mean = |shape: &str, file: &str, bitangent: Option<Bitangent>| {
        let text = format!(
            r#"<scene version="3.0.0"><integrator type="direct"/>
<sensor type="perspective"><float name="fov" value="20"/>
<transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
<sampler type="independent"><integer name="sample_count" value="4"/></sampler>
<film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="24"/></film></sensor>
<emitter type="directional"><vector name="direction" x="{}" y="{}" z="{}"/><rgb name="irradiance" value="1"/></emitter>
<shape type="{shape}">{file}<bsdf type="normalmap"><texture type="bitmap" name="normalmap">
<string name="filename" value="tilt.exr"/><boolean name="raw" value="true"/></texture>
<bsdf type="roughconductor"><float name="alpha" value="0.1"/></bsdf></bsdf></shape></scene>"#,
            -from.x, -from.y, -from.z
        );
        let mut d = parse(&text, dir.path(), &opts(&[], false)).unwrap().scene;
        if let (Some(b), Material::Glint(g)) = (bitangent, &mut d.materials[0]) {
            g.bitangent = b;
        }
        let m = mean(&render_desc(&d).2);
        (m.x + m.y + m.z) / 3.0
    };
    let file = r#"<string name="filename" value="quad.obj"/>"#;
    let rect = render_mean("rectangle", "", None);
    let quad = render_mean("obj", file, None);
    assert!(rect > 0.1, "the highlight is missing: {rect}");
    assert!(
        (quad / rect - 1.0).abs() < 0.01,
        "rectangle {rect}, OBJ quad {quad}"
    );
    let along_v = |shape: &str, file: &str| render_mean(shape, file, Some(Bitangent::AlongV));
    assert_eq!(along_v("obj", file), quad);
    let dark = along_v("rectangle", "");
    assert!(dark < 0.1 * rect, "control: {dark} vs {rect}");
}

/// `plastic-path.xml` (rough-plastic floor and box, a smooth-plastic sphere, a diffuse one;
/// path traced to depth 6 under a sky and a rectangle light) within 2 % of Mitsuba 3.9.1's
/// mean at 96×72 (2048 spp: 0.31067; measured ratio 1.007 at 16 spp). Negative control:
/// the approximation the importer used before (a dielectric-Fresnel lobe over an
/// unattenuated Lambert base) is more than 5 % brighter (measured 1.173).
#[test]
fn plastic_scene_matches_mitsuba() {
    const MITSUBA_MEAN: f64 = 0.310_674;
    let desc = committed("plastic-path.xml", &["spp=16"]);
    assert!(desc
        .materials
        .iter()
        .any(|m| matches!(m, Material::Plastic(_))));
    let grey = |d: &SceneDesc| {
        let m = mean(&render_desc(d).2);
        (m.x + m.y + m.z) / 3.0
    };
    let ratio = grey(&desc) / MITSUBA_MEAN;
    assert!((ratio - 1.0).abs() < 0.02, "ratio {ratio}");
    let mut approximation = desc.clone();
    for m in &mut approximation.materials {
        if let Material::Plastic(p) = m {
            *m = Material::Smooth(SmoothConductor {
                ior: ComplexIor {
                    eta: DVec3::splat(p.eta),
                    k: DVec3::ZERO,
                },
                microfacet: p.microfacet,
                base: p.diffuse_reflectance,
            });
        }
    }
    let old = grey(&approximation) / MITSUBA_MEAN;
    assert!(old > 1.05, "control: ratio {old}");
}

/// `envmap-objs.xml` (OBJ meshes under a lat-long sky, path traced to depth 5: a
/// normal-mapped rough gold torus, a rough-plastic pebble and ground, a diffuse cylinder)
/// within 3 % of Mitsuba 3.9.1's mean at 80×60 (2048 spp: 0.24270; measured ratio 0.998
/// at 16 spp).
#[test]
fn envmap_objs_scene_matches_mitsuba() {
    const MITSUBA_MEAN: f64 = 0.242_703;
    let desc = committed("envmap-objs.xml", &["spp=16", "width=80", "height=60"]);
    assert_eq!(desc.integrator, Integrator::Path { max_depth: 5 });
    let m = mean(&render_desc(&desc).2);
    let ratio = (m.x + m.y + m.z) / 3.0 / MITSUBA_MEAN;
    assert!((ratio - 1.0).abs() < 0.03, "ratio {ratio}");
}

/// The parts of published Mitsuba scenes that used to stop a render load and render without
/// flags: an `rgb` pixel format and sample counts per strategy (`bsdf_samples` 0 among
/// them), a warning per parameter; a bitmap's `to_uv` flipping v with an offset and a rough
/// plastic, used.
#[test]
fn scenes_as_people_write_them_render_by_default() {
    let dir = assets();
    let text = variant(&[
        (
            "<!--TOP-->",
            r#"<integrator type="direct"><integer name="emitter_samples" value="1"/><integer name="bsdf_samples" value="0"/></integrator>
<shape type="rectangle"><bsdf type="roughplastic"/></shape>"#,
        ),
        (
            "<!--FILM-->",
            r#"<string name="pixel_format" value="rgb"/>"#,
        ),
        (
            "<!--BSDF-->",
            &normal_mapped(
                r#"<boolean name="raw" value="true"/><transform name="to_uv"><scale x="3" y="-3"/><translate y="3"/></transform>"#,
                "",
            ),
        ),
    ]);
    let l = parse(&text, dir.path(), &opts(&[], false)).unwrap();
    assert_eq!(l.warnings.len(), 3, "{:#?}", l.warnings);
    let Material::Glint(g) = &l.scene.materials[l.scene.objects[1].material] else {
        panic!("not a glint material")
    };
    assert_eq!(
        g.uv_transform,
        UvTransform {
            linear: DMat2::from_diagonal(DVec2::new(3.0, -3.0)),
            offset: DVec2::new(0.0, 3.0),
        }
    );
    let (_, _, px) = render_desc(&l.scene);
    assert!(px.iter().all(|p| p.iter().all(|c| c.is_finite())));
}

/// `glints_path` gives every camera sample its pixel's footprint (`footprint_sigma`, 0.5 px
/// by default) in place of the film's filter, so the box filter its scenes use is no
/// approximation to warn about, nor one `--strict` refuses; under `path` the same box is
/// warned about, and refused by `--strict`.
#[test]
fn glints_path_takes_its_footprint_for_the_filter() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mitsuba/glints-plane-point.xml");
    let loaded = load_any(&path, &opts(&[], true)).unwrap();
    assert!(
        loaded.warnings.iter().all(|w| !w.contains("rfilter")),
        "{:?}",
        loaded.warnings
    );
    assert_eq!(loaded.scene.film.filter_sigma, 0.5);
    let loaded = load_any(&path, &opts(&["integrator=path"], false)).unwrap();
    assert!(
        loaded
            .warnings
            .iter()
            .any(|w| w.contains("rfilter 'box' is approximated by a Gaussian")),
        "{:?}",
        loaded.warnings
    );
    assert!((loaded.scene.film.filter_sigma - 12f64.recip().sqrt()).abs() < 1e-6);
    let Err(err) = load_any(&path, &opts(&["integrator=path"], true)) else {
        panic!("--strict took the box filter under path");
    };
    assert!(
        err.contains("rfilter 'box'") && err.contains("--strict"),
        "{err}"
    );
}
