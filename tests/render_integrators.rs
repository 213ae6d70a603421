//! The integrators against closed forms and against each other: a white furnace, a glowing
//! box whose radiance after `n` segments is a geometric series, MIS against its single
//! strategies, and the P-NDF render of an environment-lit glint plane against brute force.

mod render_support;

/// `glints render`'s entry point, compiled in from the binary: the CLI is not part of the
/// library.
#[allow(dead_code)]
#[path = "../src/bin/glints/cli"]
mod cli {
    pub mod farm;
    pub mod render;
}

use cli::render::{run_render, RenderArgs};
use glam::DVec3;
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
use std::sync::Arc;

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
/// the two-segment path with `strategy`, and the render's work counts.
fn render_strategy(desc: &SceneDesc, strategy: Strategy, spp: u32) -> (Vec<(f64, f64)>, Counters) {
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
    (out, counters)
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

/// The z score between two images' means.
fn image_z(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    let n = a.len() as f64;
    let mean = |img: &[(f64, f64)]| img.iter().map(|p| p.0).sum::<f64>() / n;
    let var = |img: &[(f64, f64)]| img.iter().map(|p| p.1).sum::<f64>() / (n * n);
    (mean(a) - mean(b)) / (var(a) + var(b)).sqrt()
}

/// The largest |z| between two images' 4×4 block means.
fn max_z(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    blocks(a)
        .iter()
        .zip(blocks(b))
        .map(|(x, y)| (x.0 - y.0).abs() / (x.1 + y.1).sqrt().max(1e-12))
        .fold(0.0, f64::max)
}

/// Light sampling alone, BSDF sampling alone, their MIS combination and the per-light
/// choice (here: the sky, which has no peaks, by BSDF sampling without `D`) estimate the
/// same image (block means within 4.5 standard errors); MIS has the least noise of the
/// first three, and the per-light render makes no P-NDF query. Negative control: the same
/// comparison against a render with the sky turned away by 90° fails it.
#[test]
fn mis_and_its_single_strategies_agree() {
    let desc = parse(GLINT_SKY, Path::new(".")).unwrap();
    let (mis, _) = render_strategy(&desc, Strategy::Mis, 256);
    let (lights, _) = render_strategy(&desc, Strategy::LightsOnly, 256);
    let (bsdf, _) = render_strategy(&desc, Strategy::BsdfOnly, 256);
    let (per_light, counts) = render_strategy(&desc, Strategy::PerLight, 256);
    let noise = |img: &[(f64, f64)]| img.iter().map(|p| p.1).sum::<f64>();
    eprintln!(
        "noise: mis {:.3e} lights {:.3e} bsdf {:.3e} per light {:.3e}",
        noise(&mis),
        noise(&lights),
        noise(&bsdf),
        noise(&per_light)
    );
    let (z_l, z_b, z_p) = (
        max_z(&mis, &lights),
        max_z(&mis, &bsdf),
        max_z(&mis, &per_light),
    );
    eprintln!("max |z|: mis-lights {z_l:.2}, mis-bsdf {z_b:.2}, mis-per-light {z_p:.2}");
    assert!(z_l < 4.5 && z_b < 4.5 && z_p < 4.5, "{z_l} {z_b} {z_p}");
    assert!(noise(&mis) < noise(&lights).min(noise(&bsdf)) * 1.05);
    assert_eq!(counts.pndf_queries, 0);
    assert_eq!(counts.shadow_rays, 0, "no light is sampled");
    let turned = GLINT_SKY.replace(
        "sun_direction = [0, 0.5, -1]",
        "sun_direction = [1, 0.5, 0]",
    );
    let (other, _) = render_strategy(&parse(&turned, Path::new(".")).unwrap(), Strategy::Mis, 256);
    assert!(
        max_z(&mis, &other) > 10.0,
        "control {}",
        max_z(&mis, &other)
    );
    assert!(max_z(&per_light, &other) > 10.0);
}

/// The unit direction in which the camera of [`GLINT_SKY`] sees the plane's centre mirrored:
/// where its glints look.
fn mirror_direction() -> DVec3 {
    DVec3::new(0.0, 1.2, -2.0).normalize()
}

/// [`GLINT_SKY`]'s plane with a Lambert base of 0.1 under the silver (so that both lobes
/// count), lit by `lights` (TOML `[[lights]]` tables) instead of its sky.
fn glint_plane_under(lights: &str) -> SceneDesc {
    let (plane, _) = GLINT_SKY.split_once("[[lights]]").unwrap();
    let plane = plane.replace("procedural =", "base = [0.1, 0.1, 0.1]\nprocedural =");
    parse(&format!("{plane}{lights}"), Path::new(".")).unwrap()
}

/// A square light of `side` and `radiance` 10 units from the plane's centre along
/// [`mirror_direction`], facing it.
fn square_light(side: f64, radiance: f64) -> String {
    let d = mirror_direction();
    let (c, v) = (d * 10.0, (-d).cross(DVec3::X) * side);
    format!(
        "[[lights]]\ntype = \"rectangle\"\ncenter = [{}, {}, {}]\nedge_u = [{side}, 0, 0]\n\
         edge_v = [{}, {}, {}]\nradiance = {radiance}\n",
        c.x, c.y, c.z, v.x, v.y, v.z
    )
}

/// Each of the three estimators of a glint material's P-NDF lobe (light sampling with `D`
/// for a square light 4° in radius, MIS for one of 11°, BSDF sampling without `D` for one of
/// 58°; `2σr` = 9.2° here) renders the image MIS renders for every lobe (block means within
/// 4.5 standard errors, 512 samples per pixel; image means within 4), with the P-NDF
/// queries each implies: none for BSDF sampling, at most one per camera sample for light
/// sampling, fewer than MIS for MIS (whose BSDF side queries only when its ray reaches the
/// light). The choice holds over the whole visible plane. Negative control: the MIS light
/// 10 % brighter fails.
#[test]
fn each_light_estimator_agrees_with_mis() {
    use glints::bsdf::Material;
    use glints::integrators::estimator::{angular_radius, LightEstimator};
    const SPP: u32 = 512;
    for (side, radiance, expect) in [
        (1.0, 100.0, LightEstimator::LightSampling),
        (2.7, 14.0, LightEstimator::Mis),
        (12.0, 0.7, LightEstimator::BsdfSampling),
    ] {
        let desc = glint_plane_under(&square_light(side, radiance));
        let Material::Glint(g) = &desc.materials[0] else {
            panic!("a glint plane")
        };
        let lobe = g.reflected_lobe();
        for i in 0..25 {
            let p = DVec3::new(
                -1.0 + 0.5 * (i % 5) as f64,
                0.0,
                -1.0 + 0.5 * (i / 5) as f64,
            );
            let est = LightEstimator::for_radius(angular_radius(&desc.lights[0], p), &lobe);
            assert_eq!(est, expect, "side {side} at {p}: lobe {lobe:?}");
        }
        let (per_light, counts) = render_strategy(&desc, Strategy::PerLight, SPP);
        let (mis, mis_counts) = render_strategy(&desc, Strategy::Mis, SPP);
        let (z, zi) = (max_z(&per_light, &mis), image_z(&per_light, &mis));
        eprintln!(
            "{expect:?}: max block |z| {z:.2}, image z {zi:.2}; P-NDF queries {} (MIS {}), \
             camera rays {}",
            counts.pndf_queries, mis_counts.pndf_queries, counts.camera_rays
        );
        assert!(
            z < 4.5 && zi.abs() < 4.0,
            "{expect:?}: max |z| {z}, image z {zi}"
        );
        assert!(blocks(&mis).iter().all(|b| b.0 > 0.01), "the light shows");
        match expect {
            LightEstimator::BsdfSampling => assert_eq!(counts.pndf_queries, 0),
            LightEstimator::LightSampling => {
                assert!(counts.pndf_queries <= counts.camera_rays)
            }
            LightEstimator::Mis => assert!(counts.pndf_queries < mis_counts.pndf_queries),
        }
        if expect == LightEstimator::Mis {
            let brighter = glint_plane_under(&square_light(side, radiance * 1.1));
            let (control, _) = render_strategy(&brighter, Strategy::Mis, SPP);
            let (z, zi) = (max_z(&per_light, &control), image_z(&per_light, &control));
            assert!(
                z >= 4.5 || zi.abs() >= 4.0,
                "control: max |z| {z}, image z {zi}"
            );
        }
    }
}

/// [`GLINT_SKY`]'s wide plane ([`glint_sky_wide`]) under a sky whose sun (3° in radius,
/// radiance `sun`) lies in the mirror direction.
fn glint_plane_under_a_sun(sun: f64) -> SceneDesc {
    let d = mirror_direction();
    let text = glint_sky_wide()
        .replace(
            "sun_direction = [0, 0.5, -1]",
            &format!("sun_direction = [{}, {}, {}]", d.x, d.y, d.z),
        )
        .replace("sun_radius = 12", "sun_radius = 3")
        .replace("sun_radiance = 4", &format!("sun_radiance = {sun}"));
    parse(&text, Path::new(".")).unwrap()
}

/// An environment map's peaks (here a 3° sun, 89 % of each sun pixel, light sampled with
/// `D` since 3° < 2σr) split off as a light of their own: the render with the split equals
/// the one without it (the whole map, sun included, by BSDF sampling without `D`), the
/// render by MIS for every lobe with the whole map's distribution, and brute force
/// (block means within 4.5 standard errors, image means within 4). The split render makes
/// one P-NDF query per camera sample at most, the unsplit one none. Negative control: a
/// sun 20 % brighter fails the same check.
#[test]
fn environment_peaks_split_render_equals_the_unsplit_one() {
    use glints::bsdf::Material;
    use glints::integrators::estimator::LightEstimator;
    use glints::lights::{Environment, Light};
    let desc = glint_plane_under_a_sun(60.0);
    let (Light::Environment(env), Material::Glint(g)) = (&desc.lights[0], &desc.materials[0])
    else {
        panic!("an environment-lit glint plane")
    };
    let Environment::Map(map) = &**env else {
        panic!("a tabulated sky")
    };
    let peaks = map.peaks().expect("the sun is a peak");
    let radius = peaks.angular_radius();
    assert!(
        (radius.to_degrees() - 3.0).abs() < 0.1,
        "{}",
        radius.to_degrees()
    );
    assert_eq!(
        LightEstimator::for_radius(radius, &g.reflected_lobe()),
        LightEstimator::LightSampling
    );
    let mut unsplit = desc.clone();
    unsplit.lights[0] = Light::Environment(Arc::new(Environment::Map(map.clone().without_peaks())));
    let (split, counts) = render_strategy(&desc, Strategy::PerLight, 512);
    let (whole, whole_counts) = render_strategy(&unsplit, Strategy::PerLight, 8192);
    let (mis, _) = render_strategy(&desc, Strategy::Mis, 512);
    let mut reference = desc.clone();
    reference.set_method(Method::Reference).unwrap();
    let brute = render_desc_with(
        &reference,
        Mode::Reference {
            rays_per_pixel: 8192,
        },
        1,
    );
    let brute: Vec<(f64, f64)> = brute
        .rgb
        .iter()
        .zip(&brute.mean_variance)
        .map(|(m, v)| (m[1] as f64, v[1] as f64))
        .collect();
    assert!(counts.pndf_queries <= counts.camera_rays);
    assert_eq!(whole_counts.pndf_queries, 0);
    let check = |name: &str, other: &[(f64, f64)]| -> bool {
        let (z, zi) = (max_z(&split, other), image_z(&split, other));
        eprintln!("split vs {name}: max block |z| {z:.2}, image z {zi:.2}");
        z < 4.5 && zi.abs() < 4.0
    };
    eprintln!("blocks: split {:?}", blocks(&split));
    assert!(check("unsplit", &whole));
    assert!(check("MIS", &mis));
    assert!(check("brute force", &brute));
    let (brighter, _) = render_strategy(&glint_plane_under_a_sun(72.0), Strategy::PerLight, 512);
    assert!(!check("control (sun 20 % brighter)", &brighter));
}

/// [`GLINT_SKY`] on a plane 10× wider with the same texels per world unit, so that its far
/// edge is out of view.
fn glint_sky_wide() -> String {
    GLINT_SKY
        .replace("scale = 2\n", "scale = 20\n")
        .replace("tiling = 0.25\n", "tiling = 2.5\n")
}

/// The P-NDF render of the environment-lit glint plane (exact, 4096 samples per pixel) and
/// the brute-force reference (16384 sub-pixel rays, each shading `G_r` around the one
/// normal it hits) agree within 2 % and 4 standard errors per 4×4 block, with the
/// comparison resolving 1 % (standard errors); measured 0.7 % at 1.4 standard errors. The
/// sky is reached by BSDF sampling, whose footprint positions are drawn where the film
/// offsets land (`FilmProjection`): with positions drawn from the footprint's Gaussian
/// instead, the far, grazing rows read up to 2.4 % off (6 standard errors at 16384 samples
/// per pixel, `docs/PERFORMANCE.md`). The plane is wide enough that its far edge stays out
/// of view: a Gaussian footprint cannot follow a pixel that the edge cuts (on
/// [`GLINT_SKY`]'s 4-unit plane the top row read 7 % brighter). Negative control: a 10 %
/// brighter P-NDF render fails the check.
#[test]
fn environment_lit_pndf_render_matches_brute_force() {
    let desc = parse(&glint_sky_wide(), Path::new(".")).unwrap();
    let pndf = render_desc_with(&desc, Mode::Pndf, 4096);
    let mut reference = desc.clone();
    reference.set_method(Method::Reference).unwrap();
    let brute = render_desc_with(
        &reference,
        Mode::Reference {
            rays_per_pixel: 16384,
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
    assert!(se < 0.01, "relative se {se}");
    assert!(worst < 0.02, "worst |ratio − 1| {worst}");
    assert!(max_z(&a, &b) < 4.0, "max block |z| {}", max_z(&a, &b));
    let (brighter, _) = ratios(&px(&pndf, 1.1), &b);
    assert!(brighter > 0.06, "control {brighter}");
    // The path integrator at two segments is the direct integrator.
    let mut two = desc.clone();
    two.integrator = Integrator::Path { max_depth: 2 };
    let again = render_desc_with(&two, Mode::Pndf, 4096);
    assert_eq!(again.rgb, pndf.rgb);
}

/// `--demo sky` is the environment-lit demo: the sky as an environment light, the sun as a
/// directional light of 0.27°, path traced with three segments at 16 samples per pixel;
/// `--demo studio` is the default (softboxes and a small key light, direct lighting),
/// `--demo lamps` keeps the three small lights, and an unknown name is refused naming the
/// flag; `--verbose` prints the estimators `docs/sampling.md` shows for the sky demo.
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
    // `--verbose` prints what docs/sampling.md shows for it: the sun by light sampling, the
    // sky (no peaks) by BSDF sampling.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_glints"))
        .args([
            "render",
            "--demo",
            "sky",
            "--verbose",
            "--quiet",
            "--width",
            "4",
        ])
        .args(["--height", "3", "--spp", "1", "-o"])
        .arg(dir.path().join("sky.exr"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/sampling.md"))
            .unwrap();
    let (_, after) = doc.split_once("`glints render --verbose` prints").unwrap();
    let shown: Vec<&str> = after
        .lines()
        .skip_while(|l| !l.starts_with("```"))
        .skip(1)
        .take_while(|l| !l.starts_with("```"))
        .collect();
    // (At 4×3 pixels a footprint exceeds auto's work cap, which is warned about too.)
    let printed = String::from_utf8(out.stderr).unwrap();
    fn pick<'a>(lines: impl IntoIterator<Item = &'a str>, prefix: &str) -> Vec<&'a str> {
        lines
            .into_iter()
            .filter(|l| l.starts_with(prefix))
            .collect()
    }
    assert_eq!(
        pick(printed.lines(), "glints: light"),
        pick(shown.iter().copied(), "glints: light")
    );
    // The setup stages, their seconds (the last two words) aside.
    let stages = |lines: Vec<&str>| -> Vec<String> {
        lines
            .iter()
            .map(|l| l.rsplitn(3, ' ').nth(2).unwrap_or(l).to_string())
            .collect()
    };
    let printed_setup = stages(pick(printed.lines(), "glints: setup: "));
    assert!(!printed_setup.is_empty());
    assert_eq!(
        printed_setup,
        stages(pick(shown.iter().copied(), "glints: setup: "))
    );
}

/// `glints render --verbose` prints one line per light saying how it is estimated, as
/// `docs/sampling.md` shows: a point light and a directional one by light sampling with
/// `D`, a rectangle by its angular radius against the glint material's widths, an
/// environment map's peaks (a 3° sun) by light sampling with `D` and its rest by BSDF
/// sampling without `D`. Without the flag none of it is printed.
#[test]
fn verbose_states_each_lights_estimator() {
    let dir = tempfile::tempdir().unwrap();
    let (plane, _) = GLINT_SKY.split_once("[[lights]]").unwrap();
    let d = mirror_direction();
    let scene = format!(
        "{plane}[[lights]]\ntype = \"point\"\nposition = [0, 3, 0]\nintensity = 1\n\n\
         [[lights]]\ntype = \"directional\"\ndirection = [0, 1, 1]\nirradiance = 1\n\
         angular_radius = 0.27\n\n{}\n\
         [[lights]]\ntype = \"sky\"\nsun_direction = [{}, {}, {}]\nsun_radius = 3\n\
         sun_radiance = 60\n",
        square_light(1.0, 100.0),
        d.x,
        d.y,
        d.z
    );
    let path = dir.path().join("lights.toml");
    std::fs::write(&path, scene).unwrap();
    let run = |verbose: bool| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_glints"));
        cmd.arg("render")
            .arg(&path)
            .arg("-o")
            .arg(dir.path().join("out.exr"));
        cmd.args(["--width", "4", "--height", "4", "--spp", "1", "--quiet"]);
        if verbose {
            cmd.arg("--verbose");
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{out:?}");
        String::from_utf8(out.stderr).unwrap()
    };
    let text = run(true);
    eprintln!("{text}");
    // The setup stages come first: the scene file, each map made, each glint material, the
    // environment's sampling structures, Embree last.
    let setup: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("glints: setup: "))
        .collect();
    assert!(
        setup.len() >= 5
            && setup[0].starts_with("glints: setup: scene file (TOML) ")
            && setup.iter().any(|l| l.starts_with("glints: setup: map "))
            && setup
                .iter()
                .any(|l| l.starts_with("glints: setup: sky: tabulated, sampling distribution"))
            && setup
                .iter()
                .any(|l| l.starts_with("glints: setup: material "))
            && setup
                .last()
                .unwrap()
                .starts_with("glints: setup: Embree scene "),
        "{setup:?}"
    );
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with("glints: setup: "))
        .collect();
    let expect = [
        "glints: light 0: point light: light sampling with D (a delta light)",
        "glints: light 1: directional light, angular radius 0.270°: light sampling with D at σr \
         widened by its angular size (a delta light)",
        "glints: light 2: rectangle: P-NDF lobes by its angular radius θ from the shading \
         point: light sampling with D for θ ≤ 2σr, MIS below 2α, BSDF sampling without D \
         beyond (material 0: 2σr = 9.17°, 2α = ",
        "glints: light 3: environment map 1024×512: peaks of ",
    ];
    for (line, want) in lines.iter().zip(expect) {
        assert!(
            line.starts_with(want),
            "{line:?} does not start with {want:?}"
        );
    }
    assert_eq!(lines.len(), 4, "{text}");
    assert!(
        lines[3].contains("angular radius 3.0")
            && lines[3].contains(
                "P-NDF lobes: material 0: light sampling with D; the rest: \
                                  P-NDF lobes: BSDF sampling without D; other lobes: MIS"
            ),
        "{}",
        lines[3]
    );
    assert_eq!(run(false), "");
}
