//! The C API's scene surface, called from Rust: a scene built from buffers renders exactly as
//! the same `SceneDesc` through the Rust renderer, progress is reported and can cancel, and
//! every bad argument is an error code naming what was wrong.

use glam::{DVec2, DVec3};
use glints::bsdf::{
    Distribution, GlintConductor, Material, Metal, Microfacet, SmoothConductor, UvTransform,
};
use glints::capi::*;
use glints::ndf::method::{Method, MethodOptions};
use glints::ndf::procedural::{generate_normals, SurfaceKind};
use glints::ndf::{Addressing, NormalMap};
use glints::render::{render, Mode, RenderSettings};
use glints::scene::light::Light;
use glints::scene::{meshes as mesh, CameraSpec, FilmSpec, Object, SceneDesc};
use glints::trace::{Device, TriangleMesh};
use std::ffi::c_void;
use std::ptr::{null, null_mut};
use std::sync::{Arc, Mutex};

mod capi_support;
use capi_support::{add_mesh, last_message, ok};

fn placed(mut m: TriangleMesh, t: [f64; 3], s: f64) -> TriangleMesh {
    let matrix = mesh::transform_matrix(DVec3::from_array(t), DVec3::ZERO, DVec3::splat(s));
    mesh::transform_mesh(&mut m, matrix);
    m
}

/// A small scene with every kind of material and light, as a C scene and as a `SceneDesc`.
fn both_scenes(w: usize, h: usize, spp: u32) -> (*mut GlintsScene, SceneDesc) {
    let (mw, mh) = (32usize, 32usize);
    let normals = generate_normals(SurfaceKind::Scratches, mw, mh, 4);
    let map = Arc::new(NormalMap::from_normals(mw, mh, &normals, Addressing::Wrap).unwrap());
    let mut desc = GlintsMaterialDesc {
        method: GlintsMethod::Smooth as u32,
        sigma_r: 0.03,
        base_albedo: [0.02, 0.03, 0.04],
        tiling: [2.0, 2.0],
        ..Default::default()
    };
    desc.fresnel.metal = GlintsMetal::Copper as u32;
    let smooth_desc = GlintsSmoothConductorDesc {
        fresnel: GlintsFresnel {
            metal: GlintsMetal::Custom as u32,
            eta: [1.5, 1.2, 0.9],
            k: [3.0, 3.1, 3.2],
        },
        distribution: GlintsDistribution::Ggx as u32,
        alpha: 0.2,
        base_albedo: [0.0; 3],
        ..Default::default()
    };
    let materials = vec![
        Material::Diffuse(DVec3::new(0.5, 0.4, 0.3)),
        Material::Glint({
            let mut g = GlintConductor::new(
                Metal::Copper.ior(),
                map.clone(),
                0.03,
                Method::Smooth,
                &MethodOptions::default(),
            )
            .unwrap();
            g.uv_transform = UvTransform::tiling(DVec2::splat(2.0));
            g.base = DVec3::new(0.02, 0.03, 0.04);
            g
        }),
        Material::Smooth(SmoothConductor {
            ior: glints::bsdf::ComplexIor {
                eta: DVec3::new(1.5, 1.2, 0.9),
                k: DVec3::new(3.0, 3.1, 3.2),
            },
            microfacet: Microfacet {
                distribution: Distribution::Ggx,
                alpha: 0.2,
            },
            base: DVec3::ZERO,
        }),
    ];
    let meshes = [
        (placed(mesh::plane(), [0.0, 0.0, 0.0], 3.0), 0u32),
        (placed(mesh::plane(), [0.0, 0.01, 0.5], 1.0), 1),
        (placed(mesh::sphere(16), [0.8, 0.5, -0.5], 0.5), 2),
    ];
    let lights = vec![
        Light::Point {
            position: DVec3::new(-1.0, 3.0, 2.0),
            intensity: DVec3::new(10.0, 9.0, 8.0),
        },
        Light::Directional {
            direction: DVec3::new(0.3, 1.0, 0.2).normalize(),
            irradiance: DVec3::splat(0.7),
            angular_radius: 0.02,
        },
        Light::Sphere {
            center: DVec3::new(1.5, 2.0, 1.5),
            radius: 0.1,
            intensity: DVec3::new(3.0, 4.0, 5.0),
        },
    ];
    let camera = CameraSpec {
        position: DVec3::new(0.0, 2.0, 3.5),
        look_at: DVec3::new(0.0, 0.3, 0.0),
        up: DVec3::Y,
        fov_deg: 45.0,
        aperture_radius: 0.0,
        focus_distance: 1.0,
    };

    let mut scene = null_mut();
    // SAFETY: valid pointers throughout; the map and material references are dropped here.
    unsafe {
        ok(glints_scene_new(&mut scene));
        let mut c_map = null_mut();
        ok(glints_normal_map_new_from_buffer(
            normals.as_flattened().as_ptr(),
            mw as u32,
            mh as u32,
            3,
            0,
            null(),
            &mut c_map,
        ));
        let mut mat = null_mut();
        ok(glints_material_new(c_map, &desc, &mut mat));
        glints_normal_map_release(c_map);
        let mut ids = [u32::MAX; 3];
        ok(glints_scene_add_diffuse_material(
            scene,
            [0.5, 0.4, 0.3].as_ptr(),
            &mut ids[0],
        ));
        ok(glints_scene_add_glint_material(scene, mat, &mut ids[1]));
        glints_material_release(mat);
        ok(glints_scene_add_smooth_conductor(
            scene,
            &smooth_desc,
            &mut ids[2],
        ));
        assert_eq!(ids, [0, 1, 2]);
        for (m, id) in &meshes {
            ok(add_mesh(scene, m, *id));
        }
        ok(glints_scene_add_point_light(
            scene,
            [-1.0, 3.0, 2.0].as_ptr(),
            [10.0, 9.0, 8.0].as_ptr(),
        ));
        // Not normalised: glints normalises the direction.
        ok(glints_scene_add_directional_light(
            scene,
            [0.6, 2.0, 0.4].as_ptr(),
            [0.7; 3].as_ptr(),
            0.02,
        ));
        ok(glints_scene_add_sphere_light(
            scene,
            [1.5, 2.0, 1.5].as_ptr(),
            0.1,
            [3.0, 4.0, 5.0].as_ptr(),
        ));
        ok(glints_scene_set_camera(
            scene,
            [0.0, 2.0, 3.5].as_ptr(),
            [0.0, 0.3, 0.0].as_ptr(),
            [0.0, 1.0, 0.0].as_ptr(),
            45.0,
        ));
    }
    let desc = SceneDesc {
        integrator: glints::scene::Integrator::Direct,
        camera,
        film: FilmSpec {
            width: w,
            height: h,
            filter_sigma: 0.5,
            spp,
            background: DVec3::new(0.05, 0.06, 0.07),
        },
        objects: meshes
            .into_iter()
            .enumerate()
            .map(|(k, (mesh, material))| Object {
                name: format!("mesh {k}"),
                mesh,
                material: material as usize,
            })
            .collect(),
        materials,
        lights,
        setup: Default::default(),
    };
    (scene, desc)
}

fn c_settings(w: u32, h: u32, spp: u32) -> GlintsRenderSettings {
    let mut s = GlintsRenderSettings::default();
    // SAFETY: valid out-pointer.
    ok(unsafe { glints_render_settings_default(&mut s) });
    GlintsRenderSettings {
        width: w,
        height: h,
        spp,
        threads: 2,
        background: [0.05, 0.06, 0.07],
        ..s
    }
}

#[test]
fn a_c_scene_renders_exactly_like_the_rust_api() {
    let (w, h, spp) = (40usize, 30usize, 2u32);
    let (scene, desc) = both_scenes(w, h, spp);
    let mut rgb = vec![f32::NAN; w * h * 3];
    let settings = c_settings(w as u32, h as u32, spp);
    // SAFETY: live scene; `rgb` holds width·height·3 floats.
    ok(unsafe { glints_scene_render(scene, &settings, rgb.as_mut_ptr(), None, null_mut()) });
    // The render leaves the scene as it was (its meshes are lent to the build, not lost).
    let mut again = vec![f32::NAN; w * h * 3];
    // SAFETY: as above.
    ok(unsafe { glints_scene_render(scene, &settings, again.as_mut_ptr(), None, null_mut()) });
    assert!(rgb == again, "a second render differs");
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_scene_release(scene) };

    let device = Device::new().unwrap();
    let built = desc.build(&device).unwrap();
    let camera = desc.camera.camera(w, h).unwrap();
    let (film, summary) = render(
        &built,
        &camera,
        &RenderSettings {
            width: w,
            height: h,
            spp,
            filter_sigma: 0.5,
            mode: Mode::Pndf,
            integrator: glints::scene::Integrator::Direct,
            threads: 1,
            progress: false,
            tile_size: 8,
        },
    )
    .unwrap();
    assert!(summary.pndf_queries > 100, "the glint material is visible");
    let want = film.interleaved();
    assert_eq!(rgb.len(), want.len());
    let differ = rgb.iter().zip(&want).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "C and Rust images differ in {differ} values");
    // Not trivially equal: lit, with background and several materials.
    let distinct: std::collections::BTreeSet<u32> = rgb.iter().map(|v| v.to_bits()).collect();
    assert!(distinct.len() > 500, "{} distinct values", distinct.len());
}

/// `user` is a `Mutex<(Vec<f64>, usize)>`: fractions seen, and the call that cancels.
unsafe extern "C" fn record(user: *mut c_void, fraction: f64) -> bool {
    // SAFETY: the tests pass a pointer to this mutex, alive for the render.
    let state = unsafe { &*(user as *const Mutex<(Vec<f64>, usize)>) };
    let mut s = state.lock().unwrap();
    s.0.push(fraction);
    s.0.len() < s.1 // true continues
}

#[test]
fn progress_is_reported_in_order_and_can_cancel() {
    // 1200 pixels in at least 64 tiles: 4-pixel tiles, 10 × 8 of them.
    let (w, h) = (40u32, 30u32);
    let (scene, _) = both_scenes(w as usize, h as usize, 1);
    let settings = c_settings(w, h, 1);
    let mut rgb = vec![-1.0f32; (w * h * 3) as usize];
    let state = Mutex::new((Vec::<f64>::new(), usize::MAX));
    let user = &state as *const _ as *mut c_void;
    // SAFETY: live scene, valid buffers; `state` outlives the renders.
    unsafe {
        ok(glints_scene_render(
            scene,
            &settings,
            rgb.as_mut_ptr(),
            Some(record),
            user,
        ));
        let seen = state.lock().unwrap().0.clone();
        assert_eq!(seen.len(), 80, "{seen:?}");
        assert!(seen.windows(2).all(|p| p[0] < p[1]), "{seen:?}");
        assert_eq!(*seen.last().unwrap(), 1.0);
        assert!(rgb.iter().all(|v| *v >= 0.0 && v.is_finite()));

        *state.lock().unwrap() = (Vec::new(), 1);
        rgb.fill(-1.0);
        assert_eq!(
            glints_scene_render(scene, &settings, rgb.as_mut_ptr(), Some(record), user),
            GlintsError::GLINTS_ERROR_CANCELLED
        );
        assert!(last_message().contains("glints_scene_render: cancelled by the progress callback"));
        assert!(
            rgb.iter().all(|v| *v == -1.0),
            "rgb_out written when cancelled"
        );
        glints_scene_release(scene);
    }
}

#[test]
fn bad_scene_arguments_are_named() {
    let mut scene = null_mut();
    let mut id = 0u32;
    let v = [0.0, 1.0, 0.0];
    let expect = |code: GlintsError, want: GlintsError, needle: &str| {
        assert_eq!(code, want, "{needle}: {}", last_message());
        let msg = last_message();
        assert!(msg.contains(needle), "{msg} (wanted {needle:?})");
    };
    let invalid = GlintsError::GLINTS_ERROR_INVALID_ARGUMENT;
    let null_arg = GlintsError::GLINTS_ERROR_NULL_ARGUMENT;
    let tri = TriangleMesh {
        positions: vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y],
        indices: vec![[0, 1, 2]],
        uvs: None,
        normals: None,
    };
    // SAFETY: live handles; deliberately bad or null arguments.
    unsafe {
        ok(glints_scene_new(&mut scene));
        expect(
            glints_scene_new(null_mut()),
            null_arg,
            "glints_scene_new: `out_scene` is null",
        );
        let mut rgb = [0.0f32; 12];
        let settings = c_settings(2, 2, 1);
        expect(
            glints_scene_render(scene, &settings, rgb.as_mut_ptr(), None, null_mut()),
            invalid,
            "the scene has no camera",
        );
        expect(
            add_mesh(scene, &tri, 0),
            invalid,
            "material = 0 is not a material of the scene (it has 0)",
        );
        ok(glints_scene_add_diffuse_material(
            scene,
            [0.5; 3].as_ptr(),
            &mut id,
        ));
        expect(
            glints_scene_add_diffuse_material(scene, [0.5, f64::NAN, 0.5].as_ptr(), &mut id),
            invalid,
            "albedo_rgb = [0.5, NaN, 0.5] must be finite, ≥ 0 and ≤ 1e12",
        );
        let bad_tri = TriangleMesh {
            indices: vec![[0, 1, 7]],
            ..tri.clone()
        };
        expect(
            add_mesh(scene, &bad_tri, 0),
            invalid,
            "index 7 out of range for 3 vertices",
        );
        let empty = TriangleMesh {
            indices: vec![],
            ..tri.clone()
        };
        expect(
            add_mesh(scene, &empty, 0),
            invalid,
            "`vertex_count` = 3, `triangle_count` = 0: the mesh is empty",
        );
        expect(
            glints_scene_add_mesh(scene, null(), 3, null(), null(), [0, 1, 2].as_ptr(), 1, 0),
            null_arg,
            "`positions` is null",
        );
        let mut map = null_mut();
        ok(glints_normal_map_new_from_buffer(
            [0.0f32, 0.0, 1.0].as_ptr(),
            1,
            1,
            3,
            0,
            null(),
            &mut map,
        ));
        let mut mat = null_mut();
        ok(glints_material_new(map, null(), &mut mat));
        glints_normal_map_release(map);
        ok(glints_scene_add_glint_material(scene, mat, &mut id));
        glints_material_release(mat);
        assert_eq!(id, 1);
        expect(
            add_mesh(scene, &tri, 1),
            invalid,
            "`uvs` is null but material 1 is a glint material",
        );
        ok(add_mesh(scene, &tri, 0));

        let smooth = GlintsSmoothConductorDesc {
            distribution: 2,
            alpha: 0.1,
            ..Default::default()
        };
        expect(
            glints_scene_add_smooth_conductor(scene, &smooth, &mut id),
            invalid,
            "desc->distribution = 2 is not a GlintsDistribution",
        );
        let smooth = GlintsSmoothConductorDesc {
            alpha: 0.0,
            ..Default::default()
        };
        expect(
            glints_scene_add_smooth_conductor(scene, &smooth, &mut id),
            invalid,
            "desc->alpha = 0.0 must be in [1e-4, 10]",
        );

        expect(
            glints_scene_add_point_light(scene, [0.0, f64::INFINITY, 0.0].as_ptr(), v.as_ptr()),
            invalid,
            "`position` = [0.0, inf, 0.0] is not finite",
        );
        expect(
            glints_scene_add_point_light(scene, v.as_ptr(), [1.0, -1.0, 1.0].as_ptr()),
            invalid,
            "`intensity` = [1.0, -1.0, 1.0] must be finite, ≥ 0 and ≤ 1e12",
        );
        expect(
            glints_scene_add_directional_light(scene, [0.0; 3].as_ptr(), v.as_ptr(), 0.0),
            invalid,
            "`direction` = [0.0, 0.0, 0.0] must be nonzero",
        );
        expect(
            glints_scene_add_directional_light(scene, v.as_ptr(), v.as_ptr(), 2.0),
            invalid,
            "angular_radius = 2.0 must be in [0, π/2)",
        );
        expect(
            glints_scene_add_sphere_light(scene, v.as_ptr(), 0.0, v.as_ptr()),
            invalid,
            "radius = 0.0 must be finite and > 0",
        );
        expect(
            glints_scene_add_sphere_light(scene, v.as_ptr(), 1.0, null()),
            null_arg,
            "`intensity` is null",
        );
        let eye = [0.0, 0.0, 3.0];
        expect(
            glints_scene_set_camera(
                scene,
                eye.as_ptr(),
                [0.0; 3].as_ptr(),
                [0.0, 0.0, 1.0].as_ptr(),
                40.0,
            ),
            invalid,
            "is parallel to the viewing direction",
        );
        expect(
            glints_scene_set_camera(scene, eye.as_ptr(), [0.0; 3].as_ptr(), v.as_ptr(), 180.0),
            invalid,
            "fov must be in (0, 180) degrees, got 180",
        );
        ok(glints_scene_set_camera(
            scene,
            eye.as_ptr(),
            [0.0; 3].as_ptr(),
            v.as_ptr(),
            40.0,
        ));
        for (bad, needle) in [
            (
                GlintsRenderSettings {
                    width: 0,
                    ..settings
                },
                "settings->width = 0 must be in 1..=32768",
            ),
            (
                GlintsRenderSettings {
                    filter_sigma: -1.0,
                    ..settings
                },
                "settings->filter_sigma = -1.0",
            ),
            (
                GlintsRenderSettings {
                    background: [0.0, -1.0, 0.0],
                    ..settings
                },
                "settings->background",
            ),
        ] {
            expect(
                glints_scene_render(scene, &bad, rgb.as_mut_ptr(), None, null_mut()),
                invalid,
                needle,
            );
        }
        expect(
            glints_scene_render(scene, &settings, null_mut(), None, null_mut()),
            null_arg,
            "glints_scene_render: `rgb_out` is null",
        );
        expect(
            glints_scene_render(null_mut(), &settings, rgb.as_mut_ptr(), None, null_mut()),
            null_arg,
            "`scene` is null",
        );
        // The scene still renders after all those refusals (one diffuse triangle, no light).
        rgb.fill(-1.0);
        ok(glints_scene_render(
            scene,
            &settings,
            rgb.as_mut_ptr(),
            None,
            null_mut(),
        ));
        assert!(rgb
            .iter()
            .all(|v| *v == 0.0 || *v == 0.05 || *v == 0.06 || *v == 0.07));
        glints_scene_retain(scene);
        glints_scene_release(scene);
        glints_scene_release(scene);
    }
}

/// Runs `f` on its own thread and fails the test if it takes longer than `seconds` (a
/// deadlock), instead of hanging the suite.
fn within_seconds<T: Send + 'static>(seconds: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || tx.send(f()).unwrap());
    rx.recv_timeout(std::time::Duration::from_secs(seconds))
        .expect("deadlock: the call did not return")
}

static CALLBACK_CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Removes itself: re-enters glints from inside the error callback.
unsafe extern "C" fn remove_myself(_: *mut c_void, _: GlintsError, _: *const std::ffi::c_char) {
    CALLBACK_CALLS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    glints_set_error_callback(None, null_mut());
}

/// Hardening: the error callback may call `glints_set_error_callback` (it used to deadlock
/// on the callback's lock). Only this test of this file sets a callback.
#[test]
fn the_error_callback_may_remove_itself() {
    use std::sync::atomic::Ordering::SeqCst;
    within_seconds(60, || {
        glints_set_error_callback(Some(remove_myself), null_mut());
        // SAFETY: deliberately null out-pointer.
        let code = unsafe { glints_scene_new(null_mut()) };
        assert_eq!(code, GlintsError::GLINTS_ERROR_NULL_ARGUMENT);
        let calls = CALLBACK_CALLS.load(SeqCst);
        assert!(calls >= 1);
        // Removed: the next failure does not call it.
        // SAFETY: as above.
        unsafe { glints_scene_new(null_mut()) };
        assert_eq!(CALLBACK_CALLS.load(SeqCst), calls);
    });
}

struct Nested {
    inner: usize,
    renders: Mutex<Vec<GlintsError>>,
    fractions: Mutex<Vec<f64>>,
}

/// Renders another scene from inside the progress callback (the docs allow it).
unsafe extern "C" fn render_inner(user: *mut c_void, fraction: f64) -> bool {
    // SAFETY: the test passes a `Nested` that outlives the render.
    let n = unsafe { &*(user as *const Nested) };
    n.fractions.lock().unwrap().push(fraction);
    let settings = c_settings(16, 16, 1);
    let mut rgb = vec![-1.0f32; 16 * 16 * 3];
    // SAFETY: a live scene handle and a buffer of 16·16·3 floats.
    let code = unsafe {
        glints_scene_render(
            n.inner as *mut GlintsScene,
            &settings,
            rgb.as_mut_ptr(),
            None,
            null_mut(),
        )
    };
    assert!(rgb.iter().all(|v| v.is_finite() && *v >= 0.0));
    n.renders.lock().unwrap().push(code);
    true
}

/// Hardening: a render from a progress callback used to deadlock (the tile lock was held
/// while the nested render's wait let the worker run another outer tile).
#[test]
fn a_progress_callback_may_render_another_scene() {
    let (outer, _) = both_scenes(128, 96, 1);
    let (inner, _) = both_scenes(16, 16, 1);
    let (outer, inner) = (outer as usize, inner as usize);
    let (code, renders, fractions) = within_seconds(300, move || {
        let nested = Nested {
            inner,
            renders: Mutex::new(Vec::new()),
            fractions: Mutex::new(Vec::new()),
        };
        let settings = c_settings(128, 96, 1); // 8 × 6 tiles, 2 threads
        let mut rgb = vec![-1.0f32; 128 * 96 * 3];
        // SAFETY: live scene, a buffer of the right size, `nested` outlives the render.
        let code = unsafe {
            glints_scene_render(
                outer as *mut GlintsScene,
                &settings,
                rgb.as_mut_ptr(),
                Some(render_inner),
                &nested as *const Nested as *mut c_void,
            )
        };
        assert!(rgb.iter().all(|v| v.is_finite() && *v >= 0.0));
        (
            code,
            nested.renders.into_inner().unwrap(),
            nested.fractions.into_inner().unwrap(),
        )
    });
    ok(code);
    assert!(!renders.is_empty() && renders.iter().all(|c| *c == GlintsError::GLINTS_OK));
    assert!(fractions.windows(2).all(|p| p[0] < p[1]), "{fractions:?}");
    assert_eq!(fractions.last(), Some(&1.0));
    // SAFETY: releasing the references this test owns.
    unsafe {
        glints_scene_release(outer as *mut GlintsScene);
        glints_scene_release(inner as *mut GlintsScene);
    }
}

/// Hardening: counts are checked (32-bit ids) before any array is read or copied: these
/// used to read far past the 3-vertex buffers or abort on allocation.
#[test]
fn mesh_counts_are_checked_before_copying() {
    let mut scene = null_mut();
    let mut id = 0;
    let pos = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let idx = [0u32, 1, 2];
    // SAFETY: the arrays hold 3 vertices and 1 triangle; the counts lie on purpose and
    // must be refused before anything is read.
    unsafe {
        ok(glints_scene_new(&mut scene));
        ok(glints_scene_add_diffuse_material(
            scene,
            [0.5; 3].as_ptr(),
            &mut id,
        ));
        for (v, t, needle) in [
            (
                1usize << 33,
                1usize,
                "vertex_count = 8589934592 exceeds 4294967295",
            ),
            (usize::MAX / 12 + 1, 1, "vertex_count = "),
            (usize::MAX, 1, "vertex_count = "),
            (3, 1 << 33, "triangle_count = 8589934592 exceeds 4294967295"),
            (3, usize::MAX / 12 + 1, "triangle_count = "),
        ] {
            let code = glints_scene_add_mesh(
                scene,
                pos.as_ptr(),
                v,
                pos.as_ptr(),
                pos.as_ptr(),
                idx.as_ptr(),
                t,
                0,
            );
            assert_eq!(code, GlintsError::GLINTS_ERROR_INVALID_ARGUMENT, "{needle}");
            let msg = last_message();
            assert!(msg.contains(needle) && msg.contains("32-bit ids"), "{msg}");
        }
        ok(glints_scene_add_mesh(
            scene,
            pos.as_ptr(),
            3,
            null(),
            null(),
            idx.as_ptr(),
            1,
            0,
        ));
        glints_scene_release(scene);
    }
}

/// Hardening: sizes, samples, threads and radiances are bounded (no unbounded threads,
/// tile lists or Inf in the image), with messages naming the field.
#[test]
fn render_settings_and_radiances_are_bounded() {
    let (scene, _) = both_scenes(8, 8, 1);
    let mut rgb = vec![-1.0f32; 8 * 8 * 3];
    let invalid = GlintsError::GLINTS_ERROR_INVALID_ARGUMENT;
    let base = c_settings(8, 8, 1);
    let cases = [
        (
            GlintsRenderSettings {
                threads: u32::MAX,
                ..base
            },
            "settings->threads = 4294967295 must be ≤ 256",
        ),
        (
            GlintsRenderSettings {
                threads: GLINTS_MAX_THREADS + 1,
                ..base
            },
            "settings->threads = 257",
        ),
        (
            GlintsRenderSettings {
                width: 1 << 31,
                height: 1 << 31,
                ..base
            },
            "settings->width = 2147483648 must be in 1..=32768",
        ),
        (
            GlintsRenderSettings {
                height: 32769,
                ..base
            },
            "settings->height = 32769",
        ),
        (
            GlintsRenderSettings {
                spp: u32::MAX,
                ..base
            },
            "settings->spp = 4294967295 must be in 1..=65536",
        ),
        (
            GlintsRenderSettings {
                background: [1e300, 0.0, 0.0],
                ..base
            },
            "settings->background = [1e300, 0.0, 0.0] must be finite, ≥ 0 and ≤ 1e12",
        ),
        (
            GlintsRenderSettings {
                filter_sigma: 1e300,
                ..base
            },
            "settings->filter_sigma = 1e300",
        ),
    ];
    // SAFETY: live scene; `rgb` holds 8·8·3 floats (the calls must fail before writing).
    unsafe {
        for (settings, needle) in cases {
            let code = glints_scene_render(scene, &settings, rgb.as_mut_ptr(), None, null_mut());
            assert_eq!(code, invalid, "{needle}");
            let msg = last_message();
            assert!(msg.contains(needle), "{msg} (wanted {needle:?})");
            assert!(msg.len() < 200, "{msg}");
        }
        assert!(rgb.iter().all(|v| *v == -1.0));
        let p = [0.0, 1.0, 0.0];
        let check = |code: GlintsError, needle: &str| {
            assert_eq!(code, invalid, "{needle}");
            let msg = last_message();
            assert!(msg.contains(needle), "{msg} (wanted {needle:?})");
        };
        check(
            glints_scene_add_point_light(scene, p.as_ptr(), [1e300, 1.0, 1.0].as_ptr()),
            "`intensity` = [1e300, 1.0, 1.0] must be finite, ≥ 0 and ≤ 1e12",
        );
        check(
            glints_scene_add_sphere_light(scene, p.as_ptr(), 0.1, [0.0, 2e12, 0.0].as_ptr()),
            "`intensity` = [0.0, 2000000000000.0, 0.0]",
        );
        check(
            glints_scene_add_directional_light(scene, p.as_ptr(), [1e17; 3].as_ptr(), 0.0),
            "`irradiance` = [1e17, 1e17, 1e17]",
        );
        // The largest accepted values render finite.
        let settings = GlintsRenderSettings {
            background: [GLINTS_MAX_RADIANCE; 3],
            spp: 2,
            ..base
        };
        ok(glints_scene_add_directional_light(
            scene,
            [1e-200, 1e-200, 1e-200].as_ptr(),
            [GLINTS_MAX_RADIANCE; 3].as_ptr(),
            0.0,
        ));
        ok(glints_scene_render(
            scene,
            &settings,
            rgb.as_mut_ptr(),
            None,
            null_mut(),
        ));
        assert!(rgb.iter().all(|v| v.is_finite() && *v >= 0.0));
        assert!(
            rgb.iter().any(|v| *v > 1e11),
            "the bright values reached the image"
        );
        glints_scene_release(scene);
    }
}

/// Hardening: `up` parallel to the view after rounding is refused; `up` of any finite
/// nonzero length is accepted.
#[test]
fn camera_up_is_checked_after_normalisation() {
    let mut scene = null_mut();
    let eye = [0.0, 0.0, 5.0];
    let at = [0.0, 0.0, 0.0];
    // SAFETY: live scene and 3-double arrays.
    unsafe {
        ok(glints_scene_new(&mut scene));
        for up in [[1e-12, 0.0, 1.0], [0.0, 1e-300, -1e300], [0.0, 0.0, 1e-300]] {
            let code = glints_scene_set_camera(scene, eye.as_ptr(), at.as_ptr(), up.as_ptr(), 40.0);
            assert_eq!(code, GlintsError::GLINTS_ERROR_INVALID_ARGUMENT, "{up:?}");
            let msg = last_message();
            assert!(
                msg.contains("is parallel to the viewing direction"),
                "{msg}"
            );
        }
        for up in [[0.0, 1e-200, 0.0], [0.0, 1e200, 0.0], [0.0, 1.0, 0.0]] {
            ok(glints_scene_set_camera(
                scene,
                eye.as_ptr(),
                at.as_ptr(),
                up.as_ptr(),
                40.0,
            ));
        }
        glints_scene_release(scene);
    }
}

/// Desc structs carry `struct_size` first, set by their `_default` function and checked: a
/// smaller struct is an error naming the field (nothing past it read), a larger one is
/// accepted only when its extra bytes are zero.
#[test]
fn desc_struct_sizes_are_checked() {
    let mut scene = null_mut();
    let mut id = 0;
    let mut smooth = GlintsSmoothConductorDesc {
        struct_size: 0,
        fresnel: GlintsFresnel::default(),
        distribution: 7,
        alpha: -1.0,
        base_albedo: [0.0; 3],
    };
    let mut settings = GlintsRenderSettings::default();
    let mut rgb = [-1.0f32; 3];
    // SAFETY: live scene and valid pointers.
    unsafe {
        ok(glints_scene_new(&mut scene));
        ok(glints_smooth_conductor_desc_default(&mut smooth));
        assert_eq!(
            smooth.struct_size as usize,
            std::mem::size_of::<GlintsSmoothConductorDesc>()
        );
        assert_eq!(smooth.distribution, GlintsDistribution::Beckmann as u32);
        ok(glints_scene_add_smooth_conductor(scene, &smooth, &mut id));
        ok(glints_render_settings_default(&mut settings));
        assert_eq!(
            settings.struct_size as usize,
            std::mem::size_of::<GlintsRenderSettings>()
        );
        // Smaller sizes (older or foreign headers) are refused without reading past them.
        for size in [0u32, 4, settings.struct_size - 8] {
            let bad = GlintsSmoothConductorDesc {
                struct_size: size,
                ..smooth
            };
            assert_eq!(
                glints_scene_add_smooth_conductor(scene, &bad, &mut id),
                GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
            );
            let msg = last_message();
            assert!(
                msg.contains(&format!("desc->struct_size = {size}, but"))
                    && msg.contains("glints_smooth_conductor_desc_default"),
                "{msg}"
            );
            let bad = GlintsRenderSettings {
                struct_size: size,
                width: 1,
                height: 1,
                ..settings
            };
            assert_eq!(
                glints_scene_render(scene, &bad, rgb.as_mut_ptr(), None, null_mut()),
                GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
            );
            let msg = last_message();
            assert!(
                msg.contains(&format!("settings->struct_size = {size}, but")),
                "{msg}"
            );
        }
        assert_eq!(rgb, [-1.0; 3]);
        // Larger sizes (a newer header): accepted when the bytes past this library's struct
        // are zero, refused naming the first that is not.
        #[repr(C)]
        struct Newer<T> {
            known: T,
            tail: [u8; 8],
        }
        let mut newer = Newer {
            known: GlintsRenderSettings {
                struct_size: settings.struct_size + 8,
                width: 1,
                height: 1,
                ..settings
            },
            tail: [0; 8],
        };
        let mut cam_scene = null_mut();
        ok(glints_scene_new(&mut cam_scene));
        let v = |x: f64, y: f64, z: f64| [x, y, z];
        ok(glints_scene_set_camera(
            cam_scene,
            v(0.0, 0.0, 3.0).as_ptr(),
            v(0.0, 0.0, 0.0).as_ptr(),
            v(0.0, 1.0, 0.0).as_ptr(),
            40.0,
        ));
        ok(glints_scene_render(
            cam_scene,
            &newer.known,
            rgb.as_mut_ptr(),
            None,
            null_mut(),
        ));
        newer.tail[3] = 1;
        assert_eq!(
            glints_scene_render(cam_scene, &newer.known, rgb.as_mut_ptr(), None, null_mut()),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
        let byte = std::mem::size_of::<GlintsRenderSettings>() + 3;
        assert!(
            last_message().contains(&format!("byte {byte} is not zero")),
            "{}",
            last_message()
        );
        glints_scene_release(cam_scene);
        let newer_smooth = Newer {
            known: GlintsSmoothConductorDesc {
                struct_size: smooth.struct_size + 8,
                ..smooth
            },
            tail: [0; 8],
        };
        ok(glints_scene_add_smooth_conductor(
            scene,
            &newer_smooth.known,
            &mut id,
        ));
        let huge = GlintsSmoothConductorDesc {
            struct_size: u32::MAX,
            ..smooth
        };
        assert_eq!(
            glints_scene_add_smooth_conductor(scene, &huge, &mut id),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert!(
            last_message().contains("sizes above 4096"),
            "{}",
            last_message()
        );
        let mut map = null_mut();
        let mut desc = GlintsNormalMapDesc::default();
        ok(glints_normal_map_desc_default(&mut desc));
        desc.struct_size -= 4;
        assert_eq!(
            glints_normal_map_new_from_buffer(
                [0.0f32, 0.0, 1.0].as_ptr(),
                1,
                1,
                3,
                0,
                &desc,
                &mut map
            ),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert!(
            last_message().contains("desc->struct_size = 12, but")
                && last_message().contains("older header"),
            "{}",
            last_message()
        );
        desc.struct_size += 4;
        ok(glints_normal_map_new_from_buffer(
            [0.0f32, 0.0, 1.0].as_ptr(),
            1,
            1,
            3,
            0,
            &desc,
            &mut map,
        ));
        let mut mdesc = GlintsMaterialDesc::default();
        ok(glints_material_desc_default(&mut mdesc));
        mdesc.struct_size = 0;
        let mut mat = null_mut();
        assert_eq!(
            glints_material_new(map, &mdesc, &mut mat),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert!(mat.is_null());
        assert!(
            last_message().contains("desc->struct_size = 0, but"),
            "{}",
            last_message()
        );
        glints_normal_map_release(map);
        glints_scene_release(scene);
    }
}
