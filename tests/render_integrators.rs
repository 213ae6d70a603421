//! The integrators against closed forms and against each other: a white furnace, a glowing
//! box whose radiance after `n` segments is a geometric series, MIS against its single
//! strategies, and the P-NDF render of an environment-lit glint plane against brute force.

mod render_support;

use glam::DVec3;
use glints::cli::render::{run_render, RenderArgs};
use glints::integrators::path;
use glints::integrators::{Counters, LookupKind, Strategy};
use glints::ndf::rng::Pcg32;
use glints::ndf::Method;
use glints::render::{Film, Mode};
use glints::scene::file::parse;
use glints::scene::{Integrator, SceneDesc};
use glints::trace::Device;
use render_support::{mean_and_se, render_desc_with};
use std::path::Path;

const LOOK_DOWN: &str = r#"
[camera]
position = [0, 2, 0]
look_at = [0, 0, 0]
up = [0, 0, -1]
fov = 30

[film]
width = 12
height = 12
filter_sigma = 0.5

[[objects]]
mesh = "plane"
material = "metal"
scale = 5

[[lights]]
type = "constant"
radiance = 1.0
"#;

/// A perfect mirror metal: Fresnel = 1 within 1e-6 (`k = 1000`).
const MIRROR: &str = "eta = [1.0, 1.0, 1.0]\nk = [1000.0, 1000.0, 1000.0]";

/// White furnace: under a uniform environment of radiance 1, a conductor with Fresnel 1
/// reflects its albedo. Smooth Beckmann α = 0.1 seen within 15° of the normal loses under
/// 0.5 % to Smith shadowing; the glint conductor (no shadowing, a bumpy map whose normals
/// are all valid) loses only the P-NDF mass whose reflection falls below the horizon,
/// which is under 1 % here. Real aluminium (F ≈ 0.91) is the negative control.
#[test]
fn white_furnace_gives_one() {
    let smooth =
        format!("{LOOK_DOWN}\n[materials.metal]\ntype = \"smooth\"\n{MIRROR}\nroughness = 0.1\n");
    let glint = format!(
        "{LOOK_DOWN}\n[materials.metal]\ntype = \"glint\"\n{MIRROR}\nshadowing = false\n\
         sigma_r = 0.05\nmethod = \"exact\"\ntiling = 4\nprocedural = {{ kind = \"bumps\", size = 64 }}\n"
    );
    let aluminium =
        format!("{LOOK_DOWN}\n[materials.metal]\ntype = \"smooth\"\nmetal = \"aluminium\"\nroughness = 0.1\n");
    for (name, text, lo, hi) in [
        ("smooth", &smooth, 0.99, 1.0),
        ("glint", &glint, 0.99, 1.0),
        ("aluminium", &aluminium, 0.0, 0.95),
    ] {
        let desc = parse(text, Path::new(".")).unwrap();
        let film = render_desc_with(&desc, Mode::Pndf, 64);
        let (mean, se) = mean_and_se(&film, 1);
        eprintln!("{name}: {mean} ± {se}");
        assert!(se < 0.002, "{name}: se {se}");
        assert!(
            mean > lo - 3.0 * se && mean < hi + 3.0 * se,
            "{name}: {mean} ± {se} outside [{lo}, {hi}]"
        );
    }
}

/// An OBJ box `[-1, 1]³` whose 12 triangles all wind towards the inside.
fn write_inward_box(path: &Path) {
    let mut obj = String::new();
    for i in 0..8 {
        let c = |b: usize| if i >> b & 1 == 1 { 1.0 } else { -1.0 };
        obj += &format!("v {} {} {}\n", c(0), c(1), c(2));
    }
    let v = |i: usize| {
        DVec3::new(
            if i & 1 == 1 { 1.0 } else { -1.0 },
            if i & 2 == 2 { 1.0 } else { -1.0 },
            if i & 4 == 4 { 1.0 } else { -1.0 },
        )
    };
    for axis in 0..3 {
        for side in [0, 1] {
            // The face's corners in cyclic order.
            let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |ua: usize, ub: usize| (side << axis) | (ua << a) | (ub << b);
            let mut q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)];
            let n = (v(q[1]) - v(q[0])).cross(v(q[2]) - v(q[0]));
            let inward = -v(corner(0, 0)).dot(DVec3::AXES[axis]) * DVec3::AXES[axis];
            if n.dot(inward) < 0.0 {
                q.reverse();
            }
            obj += &format!("f {} {} {}\n", q[0] + 1, q[1] + 1, q[2] + 1);
            obj += &format!("f {} {} {}\n", q[0] + 1, q[2] + 1, q[3] + 1);
        }
    }
    std::fs::write(path, obj).unwrap();
}

const BOX: &str = r#"
[camera]
position = [0.1, -0.2, 0.3]
look_at = [0.5, 0.3, -1]
fov = 90

[film]
width = 8
height = 8
spp = 128

[materials.wall]
type = "diffuse"
albedo = 0.5

[[objects]]
mesh = "box.obj"
material = "wall"
emission = 1.0
"#;

/// Inside a closed box whose walls emit `E = 1` and reflect diffusely with `ρ = 0.5`,
/// every path of `n` segments carries `E Σ_{i<n} ρ^i`: 1, 1.5, 1.75, …, 2 in the limit.
/// So each `max_depth` has a closed form; Russian roulette (from the third vertex) keeps
/// it unbiased. A wrong depth count misses by ≥ 1/16.
#[test]
fn glowing_box_sums_the_geometric_series_of_its_depth() {
    let dir = tempfile::tempdir().unwrap();
    write_inward_box(&dir.path().join("box.obj"));
    for (integrator, depth) in [
        ("type = \"path\"\nmax_depth = 1", 1),
        ("type = \"direct\"", 2),
        ("type = \"path\"\nmax_depth = 2", 2),
        ("type = \"path\"\nmax_depth = 3", 3),
        ("type = \"path\"\nmax_depth = 6", 6),
    ] {
        let text = format!("{BOX}\n[integrator]\n{integrator}\n");
        let desc = parse(&text, dir.path()).unwrap();
        let film = render_desc_with(&desc, Mode::Pndf, desc.film.spp);
        let expected = (1.0 - 0.5f64.powi(depth)) / 0.5;
        let (mean, se) = mean_and_se(&film, 0);
        eprintln!("{integrator:?}: {mean} ± {se}, expected {expected}");
        assert!(se < 0.01, "se {se}");
        assert!(
            (mean - expected).abs() < 4.0 * se + 1e-6,
            "{integrator:?}: {mean} ± {se} vs {expected}"
        );
    }
}

/// `--integrator` and `--max-depth` on the command line, as documented, override the
/// scene; bad values are refused with the flag named.
#[test]
fn cli_integrator_flags() {
    let dir = tempfile::tempdir().unwrap();
    write_inward_box(&dir.path().join("box.obj"));
    let scene = dir.path().join("box.toml");
    std::fs::write(&scene, BOX).unwrap();
    let args = |integrator: Option<&str>, max_depth: Option<u32>| RenderArgs {
        scene: Some(scene.clone()),
        output: dir.path().join("out.exr"),
        width: Some(4),
        height: Some(4),
        spp: Some(256),
        method: None,
        tolerance: None,
        lod_threshold: None,
        integrator: integrator.map(str::to_string),
        max_depth,
        quiet: true,
        ..RenderArgs::default()
    };
    let mean = || {
        let img = glints::io::read_image(&dir.path().join("out.exr")).unwrap();
        img.pixels.iter().map(|&v| v as f64).sum::<f64>() / img.pixels.len() as f64
    };
    run_render(&args(None, None)).unwrap();
    assert!((mean() - 1.5).abs() < 0.05, "direct {}", mean());
    run_render(&args(Some("path"), Some(3))).unwrap();
    assert!((mean() - 1.75).abs() < 0.05, "path 3 {}", mean());
    // --max-depth alone means the path integrator.
    let summary = run_render(&args(None, Some(1))).unwrap();
    assert_eq!(summary.bounce_rays, 0);
    assert!((mean() - 1.0).abs() < 1e-6, "path 1 {}", mean());
    let err = run_render(&args(Some("bidir"), None)).unwrap_err();
    assert!(
        err.contains("--integrator") && err.contains("bidir"),
        "{err}"
    );
    let err = run_render(&args(Some("path"), Some(0))).unwrap_err();
    assert!(err.contains("max_depth"), "{err}");
    let err = run_render(&args(Some("direct"), Some(3))).unwrap_err();
    assert!(err.contains("path integrator only"), "{err}");
    // The scene-file key is checked the same way.
    let text = format!("{BOX}\n[integrator]\ntype = \"path\"\nmax_depth = 5000\n");
    let err = parse(&text, dir.path()).err().unwrap();
    assert!(
        err.contains("[integrator]") && err.contains("5000"),
        "{err}"
    );
}

/// An environment-lit glint plane (a sky with a bright blob) seen obliquely.
const GLINT_SKY: &str = include_str!("render_support/glint_sky.toml");

/// Per-pixel mean and variance of the mean over `spp` jittered camera rays, each shaded by
/// the two-segment path with `strategy`.
fn render_strategy(desc: &SceneDesc, strategy: Strategy, spp: u32) -> Vec<(f64, f64)> {
    let device = Device::new().unwrap();
    let scene = desc.build(&device).unwrap();
    let (w, h) = (desc.film.width, desc.film.height);
    let camera = desc.camera.camera(w, h).unwrap();
    let sigma = desc.film.filter_sigma / std::f64::consts::SQRT_2;
    let mut counters = Counters::default();
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let mut rng = Pcg32::new((y * w + x) as u64, 7 + strategy as u64);
            let (mut s, mut s2) = (0.0, 0.0);
            for _ in 0..spp {
                let (jx, jy) = rng.normal_pair();
                let ray = camera.generate_ray(
                    x as f64 + 0.5 + jx * sigma,
                    y as f64 + 0.5 + jy * sigma,
                    [0.5, 0.5],
                );
                let kind = LookupKind::Footprint {
                    ray: &ray,
                    filter_sigma: sigma,
                };
                let l = path::radiance(&scene, &ray, kind, 2, strategy, &mut rng, &mut counters);
                s += l.y;
                s2 += l.y * l.y;
            }
            let n = spp as f64;
            let mean = s / n;
            out.push((mean, (s2 / n - mean * mean).max(0.0) / (n - 1.0)));
        }
    }
    out
}

/// Sums over 4×4-pixel blocks of an 8×8 image: (mean, variance of the mean) per block.
fn blocks(px: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut b = vec![(0.0, 0.0); 4];
    for (k, (m, v)) in px.iter().enumerate() {
        let (x, y) = (k % 8, k / 8);
        let i = (y / 4) * 2 + x / 4;
        b[i].0 += m / 16.0;
        b[i].1 += v / 256.0;
    }
    b
}

/// The largest |z| between two images' 4×4 block means.
fn max_z(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    blocks(a)
        .iter()
        .zip(blocks(b))
        .map(|(x, y)| (x.0 - y.0).abs() / (x.1 + y.1).sqrt().max(1e-12))
        .fold(0.0, f64::max)
}

/// Light sampling alone, BSDF sampling alone and their MIS combination estimate the same
/// image (block means within 4.5 standard errors); MIS has the least noise of the three.
/// Negative control: the same comparison against a render with the sky turned away by
/// 90° fails it.
#[test]
fn mis_and_its_single_strategies_agree() {
    let desc = parse(GLINT_SKY, Path::new(".")).unwrap();
    let mis = render_strategy(&desc, Strategy::Mis, 256);
    let lights = render_strategy(&desc, Strategy::LightsOnly, 256);
    let bsdf = render_strategy(&desc, Strategy::BsdfOnly, 256);
    let noise = |img: &[(f64, f64)]| img.iter().map(|p| p.1).sum::<f64>();
    eprintln!(
        "noise: mis {:.3e} lights {:.3e} bsdf {:.3e}",
        noise(&mis),
        noise(&lights),
        noise(&bsdf)
    );
    let (z_l, z_b) = (max_z(&mis, &lights), max_z(&mis, &bsdf));
    eprintln!("max |z|: mis-lights {z_l:.2}, mis-bsdf {z_b:.2}");
    assert!(z_l < 4.5 && z_b < 4.5, "{z_l} {z_b}");
    assert!(noise(&mis) < noise(&lights).min(noise(&bsdf)) * 1.05);
    let turned = GLINT_SKY.replace(
        "sun_direction = [0, 0.5, -1]",
        "sun_direction = [1, 0.5, 0]",
    );
    let other = render_strategy(&parse(&turned, Path::new(".")).unwrap(), Strategy::Mis, 256);
    assert!(
        max_z(&mis, &other) > 10.0,
        "control {}",
        max_z(&mis, &other)
    );
}

/// [`GLINT_SKY`] on a plane 10× wider with the same texels per world unit, so that its far
/// edge is out of view.
fn glint_sky_wide() -> String {
    GLINT_SKY
        .replace("scale = 2\n", "scale = 20\n")
        .replace("tiling = 0.25\n", "tiling = 2.5\n")
}

/// The P-NDF render of the environment-lit glint plane (exact, 1024 samples per pixel) and
/// the brute-force reference (4096 sub-pixel rays, each shading `G_r` around the one
/// normal it hits) agree within 4.5 % per 4×4 block, with the comparison resolving 2 %
/// (standard errors); measured 2.1 % at 1.5 standard errors. The plane is wide enough that
/// its far edge stays out of view: a Gaussian footprint cannot follow a pixel that the edge
/// cuts (on [`GLINT_SKY`]'s 4-unit plane the top row read 7 % brighter,
/// `docs/PERFORMANCE.md`). Negative control: a 10 % brighter sky fails the check.
#[test]
fn environment_lit_pndf_render_matches_brute_force() {
    let desc = parse(&glint_sky_wide(), Path::new(".")).unwrap();
    let pndf = render_desc_with(&desc, Mode::Pndf, 1024);
    let mut reference = desc.clone();
    reference.set_method(Method::Reference).unwrap();
    let brute = render_desc_with(
        &reference,
        Mode::Reference {
            rays_per_pixel: 4096,
        },
        1,
    );
    let px = |f: &Film, scale: f64| -> Vec<(f64, f64)> {
        f.rgb
            .iter()
            .zip(&f.mean_variance)
            .map(|(m, v)| (m[1] as f64 * scale, v[1] as f64 * scale * scale))
            .collect()
    };
    let ratios = |a: &[(f64, f64)], b: &[(f64, f64)]| -> (f64, f64) {
        let (ba, bb) = (blocks(a), blocks(b));
        let worst = ba
            .iter()
            .zip(&bb)
            .map(|(x, y)| (x.0 / y.0 - 1.0).abs())
            .fold(0.0, f64::max);
        let se = ba
            .iter()
            .zip(&bb)
            .map(|(x, y)| (x.1 + y.1).sqrt() / y.0)
            .fold(0.0, f64::max);
        (worst, se)
    };
    let (a, b) = (px(&pndf, 1.0), px(&brute, 1.0));
    let (worst, se) = ratios(&a, &b);
    eprintln!(
        "pndf vs brute force: blocks {:?} vs {:?}; worst |ratio − 1| {worst:.4}, relative se {se:.4}, max |z| {:.2}",
        blocks(&a),
        blocks(&b),
        max_z(&a, &b)
    );
    assert!(blocks(&a).iter().all(|b| b.0 > 0.01));
    assert!(se < 0.02, "relative se {se}");
    assert!(worst < 0.045, "worst |ratio − 1| {worst}");
    let (brighter, _) = ratios(&px(&pndf, 1.1), &b);
    assert!(brighter > 0.06, "control {brighter}");
    // The path integrator at two segments is the direct integrator.
    let mut two = desc.clone();
    two.integrator = Integrator::Path { max_depth: 2 };
    let again = render_desc_with(&two, Mode::Pndf, 1024);
    assert_eq!(again.rgb, pndf.rgb);
}

/// `--demo sky` is the environment-lit demo: the sky as an environment light, the sun as a
/// directional light of 0.27°, path traced with three segments at 16 samples per pixel;
/// `--demo studio` is the default (softboxes and a small key light, direct lighting),
/// `--demo lamps` keeps the three small lights, and an unknown name is refused naming the
/// flag.
#[test]
fn sky_demo_as_documented() {
    use glints::lights::Light;
    let sky = glints::scene::demo::demo_sky_scene(80, 60).unwrap();
    assert_eq!(sky.integrator, Integrator::Path { max_depth: 3 });
    assert_eq!(sky.film.spp, glints::scene::demo::DEMO_SKY_SPP);
    assert!(
        matches!(sky.lights[..], [Light::Directional { angular_radius, .. }, Light::Environment(_)]
        if (angular_radius - 0.27f64.to_radians()).abs() < 1e-15)
    );
    let lamps = glints::scene::demo::demo_scene(80, 60).unwrap();
    assert_eq!(lamps.integrator, Integrator::Direct);
    assert!(lamps.lights.iter().all(Light::is_delta));
    assert_eq!(lamps.objects.len(), sky.objects.len());
    assert_eq!(lamps.lights.len(), 3);
    let studio = glints::scene::demo::demo_studio_scene(80, 60).unwrap();
    assert_eq!(studio.integrator, Integrator::Direct);
    assert_eq!(studio.film.spp, 1);
    assert_eq!(studio.objects.len(), sky.objects.len());
    // One small key light for the glints, the rest softboxes the metals reflect.
    let radii: Vec<f64> = studio
        .lights
        .iter()
        .map(|l| match l {
            Light::Sphere { radius, .. } => *radius,
            other => panic!("studio light {other:?}"),
        })
        .collect();
    assert_eq!(radii.iter().filter(|&&r| r < 0.1).count(), 1, "{radii:?}");
    assert!(
        radii.iter().filter(|&&r| r >= 1.0).count() >= 2,
        "{radii:?}"
    );
    assert_eq!(RenderArgs::default().demo, "studio");
    let dir = tempfile::tempdir().unwrap();
    let args = RenderArgs {
        output: dir.path().join("out.exr"),
        width: Some(4),
        height: Some(3),
        quiet: true,
        demo: "nope".into(),
        ..RenderArgs::default()
    };
    let err = run_render(&args).unwrap_err();
    assert!(err.contains("--demo") && err.contains("nope"), "{err}");
}
