//! `GlintsMaterialDesc` version 2 through the exported C functions: a version-1 desc (its
//! `struct_size`, whatever lies past it) builds exactly the material it built before; the
//! sizes taken and refused, read and written; the new fields reach the material as the scene
//! file's keys do (`prefilter` and `GLINTS_METHOD_PREFILTERED` answering as the Rust
//! registry, `uv_transform` mapping footprints and positions as a scene file's, `half_vector`
//! choosing how `glints_scene_render` turns the half vector); `glints_normal_map_new_procedural`
//! makes a scene file's procedural map; bad values give the scene file's messages.

use glam::{DMat2, DVec2, DVec3};
use glints::bsdf::{GlintConductor, Material, UvTransform};
use glints::capi::*;
use glints::ndf::method::{self, Method, MethodOptions};
use glints::ndf::procedural::{self, SurfaceKind};
use glints::ndf::{Footprint, NormalMap, PndfConfig, PndfQuery};
use glints::scene::meshes as mesh;
use std::mem::{offset_of, size_of};
use std::path::Path;
use std::ptr::null_mut;
use std::sync::Arc;

mod capi_support;
use capi_support::{add_mesh, last_message, ok};

const V1: usize = GLINTS_MATERIAL_DESC_SIZE_V1 as usize;
const V2: usize = size_of::<GlintsMaterialDesc>();

/// `code` is `GLINTS_ERROR_INVALID_ARGUMENT` and the message is `message`, or contains it.
#[track_caller]
fn refused(code: GlintsError, message: &str) {
    let got = last_message();
    assert_eq!(code, GlintsError::GLINTS_ERROR_INVALID_ARGUMENT, "{got}");
    assert!(got.contains(message), "{got:?} lacks {message:?}");
}

/// `d` with every byte past the version-1 fields set to `0xAB`.
fn garbage_after_v1(mut d: GlintsMaterialDesc) -> GlintsMaterialDesc {
    // SAFETY: the bytes past `V1` lie inside `d`; every field there is plain data.
    unsafe {
        std::ptr::write_bytes(
            (&mut d as *mut GlintsMaterialDesc).cast::<u8>().add(V1),
            0xAB,
            V2 - V1,
        )
    };
    d
}

/// A procedural map through the C API.
fn procedural_map(kind: GlintsSurfaceKind, size: u32, seed: u64) -> *mut GlintsNormalMap {
    let mut map = null_mut();
    // SAFETY: valid out-pointer.
    ok(unsafe { glints_normal_map_new_procedural(kind as u32, size, seed, &mut map) });
    map
}

/// The C material `desc` builds over `map` (the map's reference stays the caller's).
fn material(map: *mut GlintsNormalMap, desc: &GlintsMaterialDesc) -> *mut GlintsMaterial {
    let mut mat = null_mut();
    // SAFETY: live map, a desc readable for its struct_size, valid out-pointer.
    ok(unsafe { glints_material_new(map, desc, &mut mat) });
    mat
}

/// The failure `desc` gives over `map` (the material pointer stays null).
fn new_fails(map: *mut GlintsNormalMap, desc: &GlintsMaterialDesc) -> GlintsError {
    let mut mat = null_mut();
    // SAFETY: as in `material`.
    let code = unsafe { glints_material_new(map, desc, &mut mat) };
    assert!(mat.is_null(), "out_material written on failure");
    code
}

/// The conductor behind a C material handle.
fn conductor<'a>(mat: *mut GlintsMaterial) -> &'a GlintConductor {
    // SAFETY: a live handle points to its GlintsMaterial.
    unsafe { &*mat }.conductor()
}

/// The map behind a C map handle.
fn rust_map(map: *mut GlintsNormalMap) -> Arc<NormalMap> {
    // SAFETY: a live handle points to its GlintsNormalMap.
    unsafe { &*map }.normal_map().clone()
}

/// `D` of `mat` at the disk point `s` over `fp`, through the C API.
fn pndf(mat: *mut GlintsMaterial, fp: &GlintsFootprint, s: DVec2) -> f64 {
    let h = [s.x, s.y, (1.0 - s.length_squared()).sqrt()];
    let mut d = f64::NAN;
    // SAFETY: live material, valid pointers.
    ok(unsafe { glints_material_eval_pndf(mat, fp, h.as_ptr(), &mut d) });
    d
}

/// The BRDF of `mat`, through the C API.
fn brdf(mat: *mut GlintsMaterial, fp: &GlintsFootprint, wi: [f64; 3], wo: [f64; 3]) -> [f64; 3] {
    let mut f = [f64::NAN; 3];
    // SAFETY: live material, valid pointers.
    ok(unsafe { glints_material_eval_brdf(mat, fp, wi.as_ptr(), wo.as_ptr(), f.as_mut_ptr()) });
    f
}

/// A query's half vector on the disk, the same as the C call's.
fn query(footprint: Footprint, sigma_r: f64, s: DVec2) -> PndfQuery {
    PndfQuery {
        footprint,
        sigma_r,
        s,
    }
}

/// Footprints in texels and in uv, and half vectors, that the comparisons query.
fn footprints() -> [GlintsFootprint; 3] {
    [
        GlintsFootprint {
            center: [7.3, 11.9],
            cov: [2.0, 0.4, 1.0],
            space: GlintsSpace::Texels as u32,
        },
        GlintsFootprint {
            center: [0.31, 0.62],
            cov: [4e-3, 1e-3, 2e-3],
            space: GlintsSpace::Uv as u32,
        },
        GlintsFootprint {
            center: [0.9, 0.05],
            cov: [1e-3, -4e-4, 3e-3],
            space: GlintsSpace::Uv as u32,
        },
    ]
}

const DISK_POINTS: [[f64; 2]; 4] = [[0.0, 0.0], [0.05, -0.02], [-0.1, 0.08], [0.2, 0.1]];

/// Every answer of the two materials, bit for bit: `D` and the BRDF over texel and uv
/// footprints.
fn same_answers(a: *mut GlintsMaterial, b: *mut GlintsMaterial) {
    let mut seen = 0.0;
    for fp in footprints() {
        for s in DISK_POINTS.map(DVec2::from_array) {
            let (da, db) = (pndf(a, &fp, s), pndf(b, &fp, s));
            assert_eq!(da.to_bits(), db.to_bits(), "{fp:?} {s}: {da} vs {db}");
            seen += da;
        }
        let (wi, wo) = ([0.3, -0.1, 1.0], [-0.25, 0.15, 1.0]);
        assert_eq!(brdf(a, &fp, wi, wo), brdf(b, &fp, wi, wo), "{fp:?}");
    }
    assert!(seen > 1.0, "the queries see the map's normals: {seen}");
}

/// The function `glints_material_desc_default` fills a version-1 desc and writes nothing
/// past it; `glints_material_desc_init` writes the sizes it is given.
#[test]
fn the_default_functions_write_the_size_they_are_given() {
    let want = GlintsMaterialDesc::default();
    assert_eq!(want.struct_size as usize, V2);
    assert_eq!(offset_of!(GlintsMaterialDesc, prefilter), V1);
    assert_eq!(
        V2,
        V1 + 56,
        "version 2 appends 2 u32 and 6 doubles, no padding"
    );
    let v1_fields = |d: &GlintsMaterialDesc| {
        format!(
            "{:?}",
            GlintsMaterialDesc {
                struct_size: 0,
                prefilter: 0,
                half_vector: 0,
                uv_transform: [[0.0; 3]; 2],
                ..*d
            }
        )
    };
    let poisoned = garbage_after_v1(GlintsMaterialDesc {
        struct_size: 7,
        method: 77,
        sigma_r: f64::NAN,
        ..want
    });
    let mut d = poisoned;
    // SAFETY: a whole (larger than version 1) struct.
    ok(unsafe { glints_material_desc_default(&mut d) });
    assert_eq!(d.struct_size, GLINTS_MATERIAL_DESC_SIZE_V1);
    assert_eq!(v1_fields(&d), v1_fields(&want));
    assert_eq!(
        (d.prefilter, d.half_vector, d.uv_transform[1][2].to_bits()),
        (0xABAB_ABAB, 0xABAB_ABAB, 0xABAB_ABAB_ABAB_ABAB),
        "nothing written past a version-1 desc"
    );

    let mut d = poisoned;
    // SAFETY: as above.
    ok(unsafe { glints_material_desc_init(&mut d, GLINTS_MATERIAL_DESC_SIZE_V1) });
    assert_eq!(d.struct_size, GLINTS_MATERIAL_DESC_SIZE_V1);
    assert_eq!(v1_fields(&d), v1_fields(&want));
    assert_eq!(d.prefilter, 0xABAB_ABAB);

    let mut d = poisoned;
    // SAFETY: as above.
    ok(unsafe { glints_material_desc_init(&mut d, V2 as u32) });
    assert_eq!(format!("{d:?}"), format!("{want:?}"));
    assert_eq!(
        (d.prefilter, d.half_vector, d.uv_transform),
        (
            0,
            GlintsHalfVector::Turning as u32,
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        )
    );

    // A newer header's larger struct: this library's fields, zeros after them, its size.
    #[repr(C)]
    struct Newer {
        known: GlintsMaterialDesc,
        tail: [u64; 4],
    }
    let mut newer = Newer {
        known: poisoned,
        tail: [u64::MAX; 4],
    };
    let size = size_of::<Newer>() as u32;
    // SAFETY: a struct of `size` bytes.
    ok(unsafe { glints_material_desc_init(&mut newer.known, size) });
    assert_eq!(newer.known.struct_size, size);
    assert_eq!(newer.tail, [0; 4]);
    let map = procedural_map(GlintsSurfaceKind::Bumps, 16, 1);
    let mat = material(map, &newer.known);

    // Other sizes and null are refused, the struct untouched.
    for size in [
        0,
        4,
        GLINTS_MATERIAL_DESC_SIZE_V1 - 8,
        GLINTS_MATERIAL_DESC_SIZE_V1 + 8,
        V2 as u32 - 4,
        4097,
        u32::MAX,
    ] {
        let mut d = poisoned;
        // SAFETY: refused before anything is written.
        let code = unsafe { glints_material_desc_init(&mut d, size) };
        refused(
            code,
            &format!(
                "glints_material_desc_init: struct_size = {size} is not a size of this struct \
                 (sizes taken: 184 (an earlier version) or {V2}, or a newer header's, at most 4096)"
            ),
        );
        assert_eq!(format!("{d:?}"), format!("{poisoned:?}"));
    }
    // SAFETY: deliberately null.
    unsafe {
        assert_eq!(
            glints_material_desc_init(null_mut(), V2 as u32),
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT
        );
        assert_eq!(
            glints_material_desc_default(null_mut()),
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT
        );
        glints_material_release(mat);
        glints_normal_map_release(map);
    }
}

/// A version-1 desc — `struct_size` = `GLINTS_MATERIAL_DESC_SIZE_V1`, whatever lies past
/// it — builds today's material: the conductor version 1 built (tiling as the whole UV
/// transform, the turning half vector, no prefilter) and the answers of a version-2 desc
/// whose new fields are at their defaults, bit for bit. Sizes between the versions are
/// refused.
#[test]
fn a_version_1_desc_builds_exactly_todays_material() {
    let map = procedural_map(GlintsSurfaceKind::Bumps, 24, 5);
    let mut v1 = GlintsMaterialDesc::default();
    // SAFETY: a whole struct.
    ok(unsafe { glints_material_desc_default(&mut v1) });
    v1.method = GlintsMethod::Exact as u32;
    v1.sigma_r = 0.03;
    v1.subdivision = 3;
    v1.kappa_p = 4.0;
    v1.fresnel.metal = GlintsMetal::Gold as u32;
    v1.shadowing = 0;
    v1.base_albedo = [0.1, 0.2, 0.05];
    v1.tiling = [2.0, 3.0];
    v1.tolerance = 0.02;
    let v1 = garbage_after_v1(v1);
    assert_eq!(v1.struct_size, GLINTS_MATERIAL_DESC_SIZE_V1);
    let old = material(map, &v1);

    // What version 1 built from these fields.
    let g = conductor(old);
    let options = MethodOptions {
        config: PndfConfig {
            subdiv: 3,
            kappa_p: 4.0,
            ..PndfConfig::default()
        },
        seed: 0,
        tolerance: 0.02,
        ..MethodOptions::default()
    };
    assert_eq!((g.method, g.options), (Method::Exact, options));
    assert_eq!(g.uv_transform, UvTransform::tiling(DVec2::new(2.0, 3.0)));
    assert!(g.half_vector_turns && !g.options.prefilter);
    assert_eq!(
        (g.sigma_r, g.base, g.shadowing),
        (0.03, DVec3::new(0.1, 0.2, 0.05), None)
    );
    assert_eq!(g.ior, glints::bsdf::Metal::Gold.ior());

    // A version-2 desc with the same fields and the new ones at their defaults: the same.
    let v2 = GlintsMaterialDesc {
        struct_size: V2 as u32,
        prefilter: 0,
        half_vector: GlintsHalfVector::Turning as u32,
        uv_transform: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        ..v1
    };
    let new = material(map, &v2);
    let h = conductor(new);
    assert_eq!(
        (h.method, h.options, h.uv_transform),
        (g.method, g.options, g.uv_transform)
    );
    same_answers(old, new);

    // Sizes that are neither version are refused naming the sizes taken.
    for size in [V1 as u32 - 8, V1 as u32 + 8, V2 as u32 - 8] {
        let d = GlintsMaterialDesc {
            struct_size: size,
            ..v2
        };
        refused(
            new_fails(map, &d),
            &format!(
                "desc->struct_size = {size}, but this library's struct is {V2} bytes: a smaller \
                 struct is refused unless it is an earlier version's (sizes taken: 184 (an \
                 earlier version) or {V2})"
            ),
        );
    }
    // SAFETY: releasing the references this test owns.
    unsafe {
        glints_material_release(old);
        glints_material_release(new);
        glints_normal_map_release(map);
    }
}

/// A scene file whose one glint material is `keys` (over a procedural map), parsed.
fn scene_file(keys: &str) -> Result<glints::scene::SceneDesc, String> {
    let text = format!(
        "[camera]\nposition = [0.0, 2.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\n\n\
         [materials.plate]\ntype = \"glint\"\n{keys}\n\n\
         [[objects]]\nmesh = \"plane\"\nmaterial = \"plate\"\n\n\
         [[lights]]\ntype = \"point\"\nposition = [0.0, 2.0, 0.0]\nintensity = 1.0\n"
    );
    glints::scene::file::parse(&text, Path::new("."))
}

/// The glint conductor of a parsed scene file's first material.
fn scene_conductor(scene: &glints::scene::SceneDesc) -> &GlintConductor {
    match &scene.materials[0] {
        Material::Glint(g) => g,
        _ => panic!("the scene's material is a glint material"),
    }
}

/// Every glint key a scene file can set, and the C desc that says the same: the same
/// conductor (method, options, UV transform, half vector, roughness, base, shadowing,
/// metal), and `glints_normal_map_new_procedural` the same map.
#[test]
fn a_desc_builds_what_the_scene_files_keys_build() {
    let scene = scene_file(
        "metal = \"gold\"\nprocedural = { kind = \"scratches\", size = 48, seed = 3 }\n\
         tiling = [2, 1.5]\nuv_transform = [[0, -1, 0.25], [1, 0.5, 0.5]]\nsigma_r = 0.02\n\
         method = \"lod\"\ntolerance = 0.02\nlod_threshold = 0.002\nwu25_lod_threshold = 0.003\n\
         prefilter = true\nhalf_vector = \"constant\"\nsubdivision = 3\nshadowing = false\n\
         base = [0.1, 0.2, 0.3]",
    )
    .unwrap();
    let want = scene_conductor(&scene);
    let map = procedural_map(GlintsSurfaceKind::Scratches, 48, 3);
    let texels = |m: &NormalMap| m.texels().collect::<Vec<_>>();
    assert_eq!(
        texels(&rust_map(map)),
        texels(&want.map),
        "the same procedural map"
    );
    assert_eq!(rust_map(map).addressing(), want.map.addressing());
    let mut desc = GlintsMaterialDesc::default();
    // SAFETY: a whole struct.
    ok(unsafe { glints_material_desc_init(&mut desc, V2 as u32) });
    desc.fresnel.metal = GlintsMetal::Gold as u32;
    desc.tiling = [2.0, 1.5];
    desc.uv_transform = [[0.0, -1.0, 0.25], [1.0, 0.5, 0.5]];
    desc.sigma_r = 0.02;
    desc.method = GlintsMethod::Lod as u32;
    desc.tolerance = 0.02;
    desc.lod_threshold = 0.002;
    desc.wu25_lod_threshold = 0.003;
    desc.prefilter = 1;
    desc.half_vector = GlintsHalfVector::Constant as u32;
    desc.subdivision = 3;
    desc.shadowing = 0;
    desc.base_albedo = [0.1, 0.2, 0.3];
    // The reference method's seed has no scene key (its scene default is the registry's).
    desc.seed = MethodOptions::default().seed;
    let mat = material(map, &desc);
    let got = conductor(mat);
    assert_eq!((got.method, got.options), (want.method, want.options));
    assert_eq!(got.uv_transform, want.uv_transform);
    assert_eq!(got.half_vector_turns, want.half_vector_turns);
    assert!(!got.half_vector_turns && got.options.prefilter);
    assert_eq!(
        (got.sigma_r, got.base, got.shadowing),
        (want.sigma_r, want.base, want.shadowing)
    );
    assert_eq!((got.ior, got.bitangent), (want.ior, want.bitangent));
    // SAFETY: releasing the references this test owns.
    unsafe {
        glints_material_release(mat);
        glints_normal_map_release(map);
    }
}

/// `uv_transform` maps a uv footprint's centre and covariance as the scene file's key does:
/// the same texel position and Jacobian, and the same `D` as the scene file's conductor
/// gives over the footprint it maps.
#[test]
fn uv_transform_maps_footprints_as_the_scene_file_does() {
    let scene = scene_file(
        "metal = \"silver\"\nprocedural = { kind = \"bumps\", size = 32, seed = 2 }\n\
         uv_transform = [[0, -1, 0.25], [1, 0, 0.5]]\ntiling = [2, 1]\nsigma_r = 0.05\n\
         method = \"exact\"",
    )
    .unwrap();
    let want = scene_conductor(&scene);
    let map = procedural_map(GlintsSurfaceKind::Bumps, 32, 2);
    let desc = GlintsMaterialDesc {
        method: GlintsMethod::Exact as u32,
        sigma_r: 0.05,
        tiling: [2.0, 1.0],
        uv_transform: [[0.0, -1.0, 0.25], [1.0, 0.0, 0.5]],
        fresnel: GlintsFresnel {
            metal: GlintsMetal::Silver as u32,
            ..Default::default()
        },
        ..Default::default()
    };
    let mat = material(map, &desc);
    let got = conductor(mat);
    assert_eq!(got.uv_to_texel(), want.uv_to_texel());
    // A quarter turn: u runs down the map's columns, v along its rows.
    assert_eq!(
        want.uv_to_texel(),
        DMat2::from_cols(DVec2::new(0.0, 32.0), DVec2::new(64.0, 0.0))
    );
    let plain = material(
        map,
        &GlintsMaterialDesc {
            uv_transform: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            ..desc
        },
    );
    let mut differs = 0;
    for fp in footprints()
        .into_iter()
        .filter(|f| f.space == GlintsSpace::Uv as u32)
    {
        let uv = DVec2::from_array(fp.center);
        assert_eq!(got.texel_position(uv), want.texel_position(uv));
        let j = want.uv_to_texel();
        let [xx, xy, yy] = fp.cov;
        let c = j * DMat2::from_cols(DVec2::new(xx, xy), DVec2::new(xy, yy)) * j.transpose();
        let sym = 0.5 * (c.x_axis.y + c.y_axis.x);
        let mapped = Footprint::new(
            want.texel_position(uv),
            DMat2::from_cols(DVec2::new(c.x_axis.x, sym), DVec2::new(sym, c.y_axis.y)),
        )
        .unwrap();
        for s in DISK_POINTS.map(DVec2::from_array) {
            let d = pndf(mat, &fp, s);
            let w = want.evaluator.eval(&query(mapped, 0.05, s));
            assert!(
                (d - w).abs() <= 1e-12 * w.abs().max(1e-300),
                "{fp:?} {s}: {d} vs {w}"
            );
            differs += usize::from(d != pndf(plain, &fp, s));
        }
    }
    assert!(
        differs > 4,
        "the transform moves and turns the footprints ({differs})"
    );
    // SAFETY: releasing the references this test owns.
    unsafe {
        glints_material_release(mat);
        glints_material_release(plain);
        glints_normal_map_release(map);
    }
}

/// `prefilter` lets `auto` answer a footprint of ≥ 16 texels from the prefiltered pyramid,
/// as the registry's `auto` with the prefilter does, and not as `auto` without it;
/// `GLINTS_METHOD_PREFILTERED` answers as the registry's `prefiltered`.
#[test]
fn prefilter_and_the_prefiltered_method_answer_as_the_registry() {
    let (size, sigma_r) = (128u32, 0.005);
    let map = procedural_map(GlintsSurfaceKind::Scratches, size, 1);
    let base = GlintsMaterialDesc {
        sigma_r,
        ..Default::default()
    };
    let auto = material(map, &base);
    let prefiltered_auto = material(
        map,
        &GlintsMaterialDesc {
            prefilter: 1,
            ..base
        },
    );
    let prefiltered = material(
        map,
        &GlintsMaterialDesc {
            method: GlintsMethod::Prefiltered as u32,
            ..base
        },
    );
    assert!(conductor(prefiltered_auto).options.prefilter && !conductor(auto).options.prefilter);
    assert_eq!(conductor(prefiltered).method, Method::Prefiltered);
    let options = MethodOptions {
        prefilter: true,
        seed: 0,
        ..MethodOptions::default()
    };
    let rust_auto = method::build(Method::Auto, rust_map(map), &options).unwrap();
    let rust_prefiltered = method::build(Method::Prefiltered, rust_map(map), &options).unwrap();
    let (mut pyramid, mut seen) = (0, 0.0);
    for (center, sigma) in [([40.0, 70.0], 20.0), ([100.5, 12.25], 32.0)] {
        let fp = GlintsFootprint {
            center,
            cov: [sigma * sigma, 0.3 * sigma * sigma, 1.5 * sigma * sigma],
            space: GlintsSpace::Texels as u32,
        };
        let footprint = Footprint::new(
            DVec2::from_array(center),
            DMat2::from_cols(
                DVec2::new(fp.cov[0], fp.cov[1]),
                DVec2::new(fp.cov[1], fp.cov[2]),
            ),
        )
        .unwrap();
        for s in [
            [0.0, 0.0],
            [0.004, 0.0],
            [0.02, -0.01],
            [-0.05, 0.03],
            [0.1, 0.1],
        ] {
            let s = DVec2::from_array(s);
            let q = query(footprint, sigma_r, s);
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
            let d = pndf(prefiltered_auto, &fp, s);
            assert!(
                close(d, rust_auto.eval(&q)),
                "{center:?} {s}: {d} vs {}",
                rust_auto.eval(&q)
            );
            let p = pndf(prefiltered, &fp, s);
            assert!(close(p, rust_prefiltered.eval(&q)), "{center:?} {s}");
            pyramid += usize::from(d != pndf(auto, &fp, s));
            seen += d;
        }
    }
    assert!(seen > 0.1, "the queries see the scratches' normals: {seen}");
    assert!(
        pyramid > 0,
        "the prefiltered pyramid answers some large footprint"
    );
    // SAFETY: releasing the references this test owns.
    unsafe {
        for m in [auto, prefiltered_auto, prefiltered] {
            glints_material_release(m);
        }
        glints_normal_map_release(map);
    }
}

/// Renders, through `glints_scene_render`, a hammered plate under a near point light with
/// the glint material `mat`, seen close up.
fn render_plate(mat: *mut GlintsMaterial) -> Vec<f32> {
    let (w, h) = (32u32, 24u32);
    let mut scene = null_mut();
    let mut rgb = vec![f32::NAN; (w * h * 3) as usize];
    // SAFETY: live handles and valid pointers throughout.
    unsafe {
        ok(glints_scene_new(&mut scene));
        let mut id = u32::MAX;
        ok(glints_scene_add_glint_material(scene, mat, &mut id));
        ok(add_mesh(scene, &mesh::plane(), id));
        ok(glints_scene_add_point_light(
            scene,
            [0.2, 0.4, 0.3].as_ptr(),
            [2.0; 3].as_ptr(),
        ));
        // Looking at the light's mirror point on the plate, up along +y.
        let (eye, at, up) = ([0.0, 0.6, 0.8], [0.12, 0.0, 0.5], [0.0, 1.0, 0.0]);
        ok(glints_scene_set_camera(
            scene,
            eye.as_ptr(),
            at.as_ptr(),
            up.as_ptr(),
            30.0,
        ));
        let mut settings = GlintsRenderSettings::default();
        ok(glints_render_settings_default(&mut settings));
        settings.width = w;
        settings.height = h;
        settings.threads = 2;
        let rendered = glints_scene_render(scene, &settings, rgb.as_mut_ptr(), None, null_mut());
        glints_scene_release(scene);
        ok(rendered);
    }
    rgb
}

/// `half_vector` decides how `glints_scene_render` takes a pixel's half vector on the
/// material: `GlintsHalfVector::Constant` renders as the conductor with the scene file's
/// `half_vector = "constant"`, and differently from the default, turning one.
#[test]
fn half_vector_chooses_how_scene_renders_turn_it() {
    let map = procedural_map(GlintsSurfaceKind::Hammered, 64, 1);
    let desc = GlintsMaterialDesc {
        sigma_r: 0.02,
        tiling: [4.0, 4.0],
        ..Default::default()
    };
    let turning = material(map, &desc);
    let constant = material(
        map,
        &GlintsMaterialDesc {
            half_vector: GlintsHalfVector::Constant as u32,
            ..desc
        },
    );
    assert!(conductor(turning).half_vector_turns && !conductor(constant).half_vector_turns);
    let mut held = conductor(turning).clone();
    held.half_vector_turns = false;
    let held = GlintsMaterial::new(held).unwrap().into_handle();
    let image = render_plate(constant);
    assert!(image.iter().all(|v| v.is_finite()));
    assert!(
        image == render_plate(held),
        "constant renders as the constant conductor"
    );
    let turned = render_plate(turning);
    let lit = image.iter().filter(|v| **v > 0.0).count();
    assert!(lit > 90, "the highlight covers pixels ({lit} values)");
    let differ = image.iter().zip(&turned).filter(|(a, b)| a != b).count();
    assert!(
        differ > 30,
        "the turning half vector changes the image ({differ} values)"
    );
    // Queries do not read it: the constant calls are constant, the turning calls turn.
    let fp = footprints()[0];
    let g = [0.01, 0.002, -0.003, 0.02];
    let s = [0.05, -0.02, 1.0];
    let (mut a, mut b) = (f64::NAN, f64::NAN);
    // SAFETY: live materials, valid pointers.
    unsafe {
        ok(glints_material_eval_pndf_turning(
            turning,
            &fp,
            g.as_ptr(),
            s.as_ptr(),
            &mut a,
        ));
        ok(glints_material_eval_pndf_turning(
            constant,
            &fp,
            g.as_ptr(),
            s.as_ptr(),
            &mut b,
        ));
    }
    assert_eq!(a.to_bits(), b.to_bits());
    // SAFETY: releasing the references this test owns.
    unsafe {
        for m in [turning, constant, held] {
            glints_material_release(m);
        }
        glints_normal_map_release(map);
    }
}

/// The part of a scene file's error after `key: ` (its file, line and material stripped).
fn scene_message(keys: &str, key: &str) -> String {
    let e = scene_file(keys)
        .err()
        .unwrap_or_else(|| panic!("{keys} loads"));
    let at = e
        .find(&format!("{key}: "))
        .unwrap_or_else(|| panic!("{e} names {key}"));
    e[at + key.len() + 2..].to_string()
}

/// Bad values of the new fields are refused with the scene file's messages (the checks are
/// the same functions), naming the desc's field; unknown enum values list the known ones.
#[test]
fn bad_values_give_the_scene_files_messages() {
    let map = procedural_map(GlintsSurfaceKind::Bumps, 16, 1);
    let desc = GlintsMaterialDesc::default();
    let procedural = "procedural = { kind = \"bumps\", size = 16 }\nmetal = \"gold\"";
    for (rows, toml) in [
        (
            [[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]],
            "[[nan, 0, 0], [0, 1, 0]]",
        ),
        (
            [[1.0, 0.0, 0.0], [0.0, 1.0, -2e4]],
            "[[1, 0, 0], [0, 1, -2e4]]",
        ),
        (
            [[1.0, 0.0, 0.0], [0.0, f64::INFINITY, 0.0]],
            "[[1, 0, 0], [0, inf, 0]]",
        ),
        (
            [[1.0, 2.0, 0.0], [2.0, 4.0, 0.5]],
            "[[1, 2, 0], [2, 4, 0.5]]",
        ),
        ([[0.0; 3]; 2], "[[0, 0, 0], [0, 0, 0]]"),
    ] {
        let want = scene_message(
            &format!("{procedural}\nuv_transform = {toml}"),
            "uv_transform",
        );
        refused(
            new_fails(
                map,
                &GlintsMaterialDesc {
                    uv_transform: rows,
                    ..desc
                },
            ),
            &format!("glints_material_new: desc->uv_transform: {want}"),
        );
        assert_eq!(
            last_message(),
            format!("glints_material_new: desc->uv_transform: {want}")
        );
    }
    // Checked as a version-2 field only: a version-1 desc never reads it.
    let mut v1 = desc;
    // SAFETY: a whole struct.
    ok(unsafe { glints_material_desc_default(&mut v1) });
    let v1 = GlintsMaterialDesc {
        uv_transform: [[f64::NAN; 3]; 2],
        half_vector: 9,
        ..v1
    };
    // SAFETY: releasing the material just made.
    unsafe { glints_material_release(material(map, &v1)) };

    refused(
        new_fails(map, &GlintsMaterialDesc { half_vector: 2, ..desc }),
        "glints_material_new: desc->half_vector = 2 is not a GlintsHalfVector (0 turning, 1 constant)",
    );
    assert!(scene_message(
        &format!("{procedural}\nhalf_vector = \"sideways\""),
        "plate'"
    )
    .contains("unknown half_vector 'sideways' (turning, constant)"));
    for method in [3, 4, 11, u32::MAX] {
        refused(
            new_fails(map, &GlintsMaterialDesc { method, ..desc }),
            &format!("desc->method = {method} is not a GlintsMethod (0 exact, 1 reference, 2 yan14, 5 smooth, 6 auto, 7 lod, 8 yan16, 9 wu25, 10 prefiltered)"),
        );
    }
    // `prefilter` is a flag, as the scene file's boolean: any nonzero value turns it on.
    let on = material(
        map,
        &GlintsMaterialDesc {
            prefilter: 0xFFFF_FFFF,
            ..desc
        },
    );
    assert!(conductor(on).options.prefilter);
    // The prefiltered method checks its tolerance as every method does.
    refused(
        new_fails(
            map,
            &GlintsMaterialDesc {
                method: GlintsMethod::Prefiltered as u32,
                tolerance: 1e-4,
                ..desc
            },
        ),
        "desc->tolerance = 0.0001 must be in (0.001, 1)",
    );

    // Procedural maps: the scene file's size message, unknown kinds listed.
    let mut out = null_mut();
    for size in [0u32, 8193] {
        let want = scene_message(
            &format!("procedural = {{ kind = \"bumps\", size = {size} }}\nmetal = \"gold\""),
            "plate'",
        );
        // SAFETY: valid out-pointer; refused before anything is made.
        let code = unsafe { glints_normal_map_new_procedural(0, size, 1, &mut out) };
        let msg = format!("procedural size must be in 1..=8192, got {size}");
        assert!(want.contains(&msg), "{want}");
        refused(
            code,
            &format!("glints_normal_map_new_procedural: size: {msg}"),
        );
    }
    // SAFETY: as above.
    let code = unsafe { glints_normal_map_new_procedural(6, 16, 1, &mut out) };
    refused(code, "kind = 6 is not a GlintsSurfaceKind (0 bumps, 1 brushed, 2 scratches, 3 flakes, 4 rough, 5 hammered)");
    assert!(out.is_null());
    // SAFETY: deliberately null; then releasing the references this test owns.
    unsafe {
        assert_eq!(
            glints_normal_map_new_procedural(0, 16, 1, null_mut()),
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT
        );
        glints_material_release(on);
        glints_normal_map_release(map);
    }
}

/// The same procedural map for the same arguments, and the scene file's generator's.
#[test]
fn procedural_maps_are_the_scene_files() {
    let a = procedural_map(GlintsSurfaceKind::Flakes, 40, 9);
    let b = procedural_map(GlintsSurfaceKind::Flakes, 40, 9);
    let want = procedural::generate(SurfaceKind::Flakes, 40, 40, 9);
    let texels = |m: &NormalMap| m.texels().collect::<Vec<_>>();
    assert_eq!(texels(&rust_map(a)), texels(&want));
    assert_eq!(texels(&rust_map(b)), texels(&want));
    let mut info = GlintsNormalMapInfo::default();
    // SAFETY: live handle, valid out-pointer; then releasing the references.
    unsafe {
        ok(glints_normal_map_get_info(a, &mut info));
        assert_eq!(
            (info.width, info.height, info.addressing),
            (40, 40, GlintsAddressing::Wrap as u32)
        );
        glints_normal_map_release(a);
        glints_normal_map_release(b);
    }
}

/// `glints_normal_map_new_compact`: the scene file's `precision = "compact"` for any map
/// handle: the same size, addressing and ⊥ texels, each texel within half its block's step of
/// the lossless map's, and the original untouched; null arguments refused.
#[test]
fn compact_copies_are_the_scene_files_compact_maps() {
    let map = procedural_map(GlintsSurfaceKind::Bumps, 40, 9);
    let mut compact = null_mut();
    // SAFETY: a live handle and a valid out-pointer.
    ok(unsafe { glints_normal_map_new_compact(map, &mut compact) });
    let want = procedural::generate_with_precision(
        SurfaceKind::Bumps,
        40,
        40,
        9,
        glints::ndf::Precision::Compact,
    );
    let (exact, got) = (rust_map(map), rust_map(compact));
    assert_eq!(exact.precision(), glints::ndf::Precision::Exact);
    assert_eq!(got.precision(), glints::ndf::Precision::Compact);
    assert!(got.texels().eq(want.texels()));
    assert!(
        got.texels().ne(exact.texels()),
        "quantisation has no teeth here"
    );
    let mut info = GlintsNormalMapInfo::default();
    // SAFETY: live handles, valid out-pointers; then releasing the references.
    unsafe {
        ok(glints_normal_map_get_info(compact, &mut info));
        assert_eq!((info.width, info.height), (40, 40));
        assert_eq!(
            glints_normal_map_new_compact(std::ptr::null(), &mut compact),
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT
        );
        assert_eq!(
            glints_normal_map_new_compact(map, null_mut()),
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT
        );
        glints_normal_map_release(compact);
        glints_normal_map_release(map);
    }
}
