//! The built-in demos: a brushed chromium sphere, a flaky gold sphere and a small bumpy copper
//! cube on a scratched aluminium plate, in a studio (three softboxes and a small key light,
//! the default), under two small sphere lights and a point light (`lamps`) or under a sky
//! with the sun (`sky`).
//! Procedural 512² maps keep the evaluator builds short; the tilings put about 1–2.5 texels
//! under a pixel at 800×600, so the footprints stay small (σ ≈ 0.5–1.5 texels).

use super::meshes;
use super::{CameraSpec, FilmSpec, Integrator, Object, SceneDesc, SetupTimes, StageKind};
use crate::bsdf::{GlintConductor, Material, Metal, UvTransform};
use crate::lights::{Environment, EnvironmentMap, Light, Sky};
use crate::ndf::procedural::{generate, SurfaceKind};
use crate::ndf::MethodOptions;
use glam::{DVec2, DVec3};
use std::sync::Arc;

/// Map size of the demo's procedural maps (texels per side).
pub const DEMO_MAP_SIZE: usize = 512;

/// A glint conductor over a procedural map: `tiling` map repeats per UV unit (sets the
/// texels per pixel, and so the feature size on screen), `sigma_r` intrinsic roughness,
/// `base` a faint Lambert albedo so the shapes read between highlights.
fn glint(
    metal: Metal,
    kind: SurfaceKind,
    seed: u64,
    tiling: DVec2,
    sigma_r: f64,
    base: f64,
) -> Result<Material, String> {
    let map = Arc::new(generate(kind, DEMO_MAP_SIZE, DEMO_MAP_SIZE, seed));
    let mut g = GlintConductor::new(
        metal.ior(),
        map,
        sigma_r,
        GlintConductor::DEFAULT_METHOD,
        &MethodOptions::default(),
    )?;
    g.uv_transform = UvTransform::tiling(tiling);
    g.base = base * metal.ior().fresnel(1.0);
    Ok(Material::Glint(g))
}

/// The `lamps` demo at `width × height` pixels: two small sphere lights and a point light
/// (the metals reflect the dark background between their highlights).
pub fn demo_scene(width: usize, height: usize) -> Result<SceneDesc, String> {
    let mut desc = demo_objects(width, height)?;
    desc.lights = vec![
        // Key light, upper left, in front.
        Light::Sphere {
            center: DVec3::new(-3.0, 4.0, 3.0),
            radius: 0.05,
            intensity: DVec3::new(30.0, 28.0, 25.0),
        },
        // Back light: its reflection in the plate lies between the camera and the spheres.
        Light::Sphere {
            center: DVec3::new(0.8, 2.2, -4.0),
            radius: 0.05,
            intensity: DVec3::new(40.0, 44.0, 50.0),
        },
        // Cool rim light, right.
        Light::Point {
            position: DVec3::new(4.0, 2.0, -1.0),
            intensity: DVec3::new(12.0, 14.0, 18.0),
        },
    ];
    Ok(desc)
}

/// The default demo (`studio`): the demo's objects lit by three large sphere lights
/// (softboxes of angular radius 11–16°, which the metals reflect as broad highlights: a
/// sphere light widens the P-NDF lookup by its angular size, so each costs one query per
/// pixel and no noise) and a small key light whose glints sparkle on the plate and the
/// flakes; a grey backdrop, direct lighting, 1 sample per pixel.
pub fn demo_studio_scene(width: usize, height: usize) -> Result<SceneDesc, String> {
    let mut desc = demo_objects(width, height)?;
    desc.lights = vec![
        // Key light, small, behind the objects: its glints on the plate lie between the
        // camera and the spheres.
        Light::Sphere {
            center: DVec3::new(0.8, 2.2, -4.0),
            radius: 0.03,
            intensity: DVec3::new(40.0, 44.0, 50.0),
        },
        // Softbox, upper left, in front.
        Light::Sphere {
            center: DVec3::new(-4.0, 5.0, 4.0),
            radius: 1.5,
            intensity: DVec3::new(60.0, 58.0, 55.0),
        },
        // Softbox, right.
        Light::Sphere {
            center: DVec3::new(5.0, 3.0, 1.0),
            radius: 1.2,
            intensity: DVec3::new(25.0, 28.0, 32.0),
        },
        // Softbox overhead, in front: the spheres' tops reflect it; its mirror image in
        // the plate lies below the frame, so it leaves the plate's glints alone.
        Light::Sphere {
            center: DVec3::new(1.0, 6.0, 5.0),
            radius: 1.5,
            intensity: DVec3::new(45.0, 45.0, 45.0),
        },
    ];
    desc.film.background = DVec3::new(0.08, 0.085, 0.095);
    Ok(desc)
}

/// Samples per pixel of [`demo_sky_scene`].
pub const DEMO_SKY_SPP: u32 = 16;

/// The demo's objects outdoors: a procedural sky (blue zenith, pale horizon, brown ground)
/// that the metals reflect, and the sun as a directional light of angular radius 0.27°
/// behind the objects (its glints on the plate lie between the camera and the spheres),
/// path traced with three segments (the spheres reflect the plate and each other) at
/// [`DEMO_SKY_SPP`] samples per pixel. The sun is a delta light rather than part of the
/// sky, so its glints are evaluated, not sampled.
pub fn demo_sky_scene(width: usize, height: usize) -> Result<SceneDesc, String> {
    let mut desc = demo_objects(width, height)?;
    let sky = Sky {
        zenith: DVec3::new(0.10, 0.22, 0.55),
        horizon: DVec3::new(0.65, 0.72, 0.80),
        ground: DVec3::new(0.12, 0.10, 0.08),
        sun_direction: DVec3::Y,
        sun_radius: 0.0,
        sun_radiance: DVec3::ZERO,
    };
    desc.lights = vec![
        Light::Directional {
            direction: DVec3::new(0.25, 0.45, -1.0).normalize(),
            irradiance: DVec3::new(3.0, 2.8, 2.5),
            angular_radius: 0.27f64.to_radians(),
        },
        Light::Environment(Arc::new(Environment::Map(desc.setup.time(
            StageKind::Environment,
            "sky: tabulated, sampling distribution and peaks",
            || EnvironmentMap::sky(&sky),
        )?))),
    ];
    desc.film.spp = DEMO_SKY_SPP;
    desc.integrator = Integrator::Path { max_depth: 3 };
    Ok(desc)
}

/// The demo's camera, film, materials and objects, without lights.
fn demo_objects(width: usize, height: usize) -> Result<SceneDesc, String> {
    let start = std::time::Instant::now();
    let materials = vec![
        glint(
            Metal::Aluminium,
            SurfaceKind::Scratches,
            11,
            DVec2::splat(3.0),
            0.004,
            0.04,
        )?,
        glint(
            Metal::Chromium,
            SurfaceKind::Brushed,
            12,
            DVec2::new(2.0, 1.0),
            0.004,
            0.05,
        )?,
        glint(
            Metal::Gold,
            SurfaceKind::Flakes,
            13,
            DVec2::new(4.0, 2.0),
            0.006,
            0.05,
        )?,
        glint(
            Metal::Copper,
            SurfaceKind::Bumps,
            14,
            DVec2::splat(1.0),
            0.006,
            0.05,
        )?,
    ];
    let place = |mut m: crate::trace::TriangleMesh, t: [f64; 3], r: [f64; 3], s: f64| {
        meshes::transform_mesh(
            &mut m,
            meshes::transform_matrix(DVec3::from_array(t), DVec3::from_array(r), DVec3::splat(s)),
        );
        m
    };
    let objects = vec![
        Object {
            name: "scratched plate".into(),
            mesh: place(meshes::plane(), [0.0, 0.0, 0.0], [0.0, 20.0, 0.0], 3.0),
            material: 0,
        },
        Object {
            name: "brushed sphere".into(),
            mesh: place(
                meshes::sphere(128),
                [-1.0, 0.75, 0.0],
                [0.0, 0.0, 0.0],
                0.75,
            ),
            material: 1,
        },
        Object {
            name: "flake sphere".into(),
            mesh: place(meshes::sphere(128), [0.9, 0.6, 0.3], [0.0, 0.0, 0.0], 0.6),
            material: 2,
        },
        Object {
            name: "bumpy cube".into(),
            mesh: place(meshes::cube(), [-1.2, 0.2, 1.6], [0.0, 35.0, 0.0], 0.2),
            material: 3,
        },
    ];
    Ok(SceneDesc {
        camera: CameraSpec {
            position: DVec3::new(0.0, 1.8, 5.0),
            look_at: DVec3::new(0.0, 0.5, 0.0),
            up: DVec3::Y,
            fov_deg: 38.0,
            aperture_radius: 0.0,
            focus_distance: 1.0,
        },
        film: FilmSpec {
            width,
            height,
            filter_sigma: 0.5,
            spp: 1,
            background: DVec3::new(0.03, 0.035, 0.045),
        },
        integrator: Integrator::Direct,
        objects,
        materials,
        lights: Vec::new(),
        setup: {
            let mut setup = SetupTimes::default();
            setup.push(
                StageKind::Material,
                "demo maps and materials",
                start.elapsed().as_secs_f64(),
            );
            setup
        },
    })
}
