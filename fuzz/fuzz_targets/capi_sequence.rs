//! Input bytes decoded into a sequence of C API calls through the `extern "C"` functions:
//! normal maps from buffers (any size up to 8×8, channel count, stride, desc) and procedural
//! ones, materials (any method and desc numbers, version-1 and version-2 descs),
//! retain/release, P-NDF and BRDF queries (single, batch, points; any footprint and
//! direction), BRDF sampling, pdfs (alone, and with `f` in one batch, which must equal the
//! two batches bit for bit) and albedos, scenes with
//! materials, meshes, lights (a constant environment too) and camera, and tiny renders
//! (either integrator). Descs sit in front of a zeroed 4096-byte tail, so any `struct_size`
//! the library accepts describes harness memory. The harness keeps its own reference counts, so it never over-releases
//! (undefined behaviour by contract). Every call must return; a failing call must leave
//! its code in `glints_last_error` and a non-empty message, never `GLINTS_ERROR_INTERNAL`;
//! a successful query or render must give finite values ≥ 0.
//!
//! Run: `cargo +nightly fuzz run capi_sequence corpus/capi_sequence -- -timeout=10
//! -max_len=2048` (seeds: `fuzz/seeds/capi_sequence/`).

#![no_main]

use glints::capi::*;
use libfuzzer_sys::fuzz_target;
use std::ffi::CStr;
use std::ptr::{null, null_mut};

/// Reads little-endian values off the input, zero once it runs out.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let (v, rest) = self.0.split_first().map_or((0, &[][..]), |(v, r)| (*v, r));
        self.0 = rest;
        v
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn f64(&mut self) -> f64 {
        let mut b = [0u8; 8];
        for x in &mut b {
            *x = self.u8();
        }
        f64::from_le_bytes(b)
    }
    /// A number that is usually reasonable: a small integer scaled, a special value, or raw
    /// bits, chosen by the first byte.
    fn num(&mut self) -> f64 {
        match self.u8() % 8 {
            0 => self.f64(),
            1 => [
                f64::NAN,
                f64::INFINITY,
                -f64::INFINITY,
                0.0,
                -0.0,
                1e300,
                1e-300,
                f64::MAX,
            ][self.u8() as usize % 8],
            _ => (self.u8() as i8) as f64 / 16.0,
        }
    }
    fn vec3(&mut self) -> [f64; 3] {
        [self.num(), self.num(), self.num()]
    }
    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Checks the error contract after a call that returned `code`.
fn checked(code: GlintsError, call: &str) -> bool {
    if code == GlintsError::GLINTS_OK {
        return true;
    }
    assert_ne!(
        code,
        GlintsError::GLINTS_ERROR_INTERNAL,
        "{call}: internal error"
    );
    assert_eq!(glints_last_error(), code, "{call}");
    // SAFETY: glints returns a NUL-terminated string valid until the next failing call.
    let message = unsafe { CStr::from_ptr(glints_last_error_message()) };
    assert!(
        !message.to_bytes().is_empty(),
        "{call}: {code:?} without a message"
    );
    false
}

/// A desc struct followed by zeroed bytes, so a `struct_size` larger than the struct (a
/// newer header's, which the library accepts up to 4096 when the bytes past its own struct
/// are zero) describes memory the harness owns: the library reads up to `struct_size`
/// bytes, and 4096 past the start of `desc` are always there.
#[repr(C)]
struct WithTail<T> {
    desc: T,
    _tail: [u8; 4096],
}

impl<T> WithTail<T> {
    fn new(desc: T) -> Box<Self> {
        Box::new(WithTail {
            desc,
            _tail: [0; 4096],
        })
    }
}

/// A handle the harness owns `refs` references to.
struct Owned<T> {
    ptr: *mut T,
    refs: u32,
}

fn pick<T>(pool: &[Owned<T>], b: &mut Bytes) -> *mut T {
    let i = b.u8() as usize;
    if pool.is_empty() || i == 255 {
        null_mut()
    } else {
        pool[i % pool.len()].ptr
    }
}

fn footprint(b: &mut Bytes) -> GlintsFootprint {
    let spread = b.num().abs();
    GlintsFootprint {
        center: [b.num(), b.num()],
        cov: if b.u8() % 2 == 0 {
            [spread, 0.0, spread]
        } else {
            [b.num(), b.num(), b.num()]
        },
        space: b.u32() % 3,
    }
}

fn all_finite_nonneg(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite() && *x >= 0.0)
}

unsafe extern "C" fn cancel_sometimes(user: *mut std::ffi::c_void, fraction: f64) -> bool {
    assert!((0.0..=1.0).contains(&fraction));
    user.is_null() || fraction < 0.5
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let mut maps: Vec<Owned<GlintsNormalMap>> = Vec::new();
    let mut materials: Vec<Owned<GlintsMaterial>> = Vec::new();
    let mut scenes: Vec<Owned<GlintsScene>> = Vec::new();
    let mut steps = 0;
    while !b.is_empty() && steps < 64 {
        steps += 1;
        // SAFETY (all calls below): every pointer is null, a live handle the harness holds a
        // reference to, or a local buffer of the size the call's contract asks for.
        unsafe {
            match b.u8() % 18 {
                0 => {
                    let (w, h) = (b.u8() % 9, b.u8() % 9);
                    let channels = b.u8() as u32 % 6;
                    let stride_extra = b.u8() as usize % 3;
                    let n = (w as usize * h as usize * 4).max(1) + stride_extra * 9;
                    let data: Vec<f32> = (0..n).map(|_| b.num() as f32).collect();
                    let stride = if stride_extra == 0 {
                        0
                    } else {
                        (w as usize * channels as usize + stride_extra - 1) * 4
                    };
                    let mut desc = GlintsNormalMapDesc::default();
                    desc.encoding = b.u32() % 4;
                    desc.flip_y = b.u8() as u32 % 2;
                    desc.addressing = b.u32() % 3;
                    if b.u8() % 8 == 0 {
                        desc.struct_size = b.u32();
                    }
                    // The buffer must hold `h` rows of the stride (the contract): only call
                    // when it does.
                    let row = if stride == 0 {
                        w as usize * channels as usize * 4
                    } else {
                        stride
                    };
                    if row * h as usize <= n * 4 {
                        let mut out = null_mut();
                        let desc = WithTail::new(desc);
                        let desc_ptr = if b.u8() % 4 == 0 {
                            null()
                        } else {
                            &desc.desc as *const _
                        };
                        let code = glints_normal_map_new_from_buffer(
                            data.as_ptr(),
                            w as u32,
                            h as u32,
                            channels,
                            stride,
                            desc_ptr,
                            &mut out,
                        );
                        if checked(code, "glints_normal_map_new_from_buffer") {
                            assert!(!out.is_null());
                            maps.push(Owned { ptr: out, refs: 1 });
                        } else {
                            assert!(out.is_null());
                        }
                    }
                    // Sometimes also a procedural map (small: its size is at most 40).
                    if b.u8() % 4 == 0 {
                        let mut out = null_mut();
                        let (kind, size) = (b.u32() % 7, b.u8() as u32 % 41);
                        let code =
                            glints_normal_map_new_procedural(kind, size, b.u32().into(), &mut out);
                        if checked(code, "glints_normal_map_new_procedural") {
                            maps.push(Owned { ptr: out, refs: 1 });
                        } else {
                            assert!(out.is_null());
                        }
                    }
                }
                1 => {
                    let mut desc = std::mem::zeroed::<GlintsMaterialDesc>();
                    if b.u8() % 2 == 0 {
                        // A version-1 desc: the version-2 fields are never read.
                        checked(glints_material_desc_default(&mut desc), "desc_default");
                    } else {
                        let size = std::mem::size_of::<GlintsMaterialDesc>() as u32;
                        checked(glints_material_desc_init(&mut desc, size), "desc_init");
                        desc.prefilter = b.u8() as u32 % 2;
                        desc.half_vector = [0, 1, b.u32()][b.u8() as usize % 3];
                        if b.u8() % 2 == 0 {
                            desc.uv_transform =
                                [[b.num(), b.num(), b.num()], [b.num(), b.num(), b.num()]];
                        }
                    }
                    desc.method = [0, 1, 2, 5, 6, 7, 10, 3, b.u32()][b.u8() as usize % 9];
                    desc.sigma_r = if b.u8() % 2 == 0 { 0.05 } else { b.num() };
                    desc.subdivision = b.u8() as u32 % 10;
                    if b.u8() % 2 == 0 {
                        desc.kappa_p = b.num();
                        desc.kappa_r = b.num();
                    }
                    desc.reference_samples = 1 + b.u8() as u64 % 64;
                    desc.seed = b.u32() as u64;
                    desc.fresnel.metal = [0, 1, 2, 3, 4, 5, 100, b.u32()][b.u8() as usize % 8];
                    desc.fresnel.eta = b.vec3();
                    desc.fresnel.k = b.vec3();
                    desc.shadowing = b.u8() as u32 % 2;
                    if b.u8() % 2 == 0 {
                        desc.base_albedo = b.vec3();
                        desc.tiling = [b.num(), b.num()];
                        desc.tolerance = b.num();
                        desc.lod_threshold = b.num();
                        desc.wu25_lod_threshold = b.num();
                    }
                    if b.u8() % 8 == 0 {
                        desc.struct_size = b.u32();
                    }
                    let map = pick(&maps, &mut b);
                    let mut out = null_mut();
                    let desc = WithTail::new(desc);
                    let code = glints_material_new(map, &desc.desc, &mut out);
                    if checked(code, "glints_material_new") {
                        materials.push(Owned { ptr: out, refs: 1 });
                    } else {
                        assert!(out.is_null());
                    }
                }
                2 => {
                    // Retain or release a map, a material or a scene (never below zero).
                    let retain = b.u8() % 2 == 0;
                    let which = b.u8();
                    macro_rules! count {
                        ($pool:expr, $retain:ident, $release:ident) => {
                            if !$pool.is_empty() {
                                let i = which as usize % $pool.len();
                                if retain {
                                    $retain($pool[i].ptr);
                                    $pool[i].refs += 1;
                                } else {
                                    $release($pool[i].ptr);
                                    $pool[i].refs -= 1;
                                    if $pool[i].refs == 0 {
                                        $pool.swap_remove(i);
                                    }
                                }
                            }
                        };
                    }
                    match b.u8() % 3 {
                        0 => count!(maps, glints_normal_map_retain, glints_normal_map_release),
                        1 => count!(materials, glints_material_retain, glints_material_release),
                        _ => count!(scenes, glints_scene_retain, glints_scene_release),
                    }
                }
                3 => {
                    let m = pick(&materials, &mut b);
                    let fp = footprint(&mut b);
                    let h = b.vec3();
                    let mut v = -1.0;
                    if checked(
                        glints_material_eval_pndf(m, &fp, h.as_ptr(), &mut v),
                        "eval_pndf",
                    ) {
                        assert!(v.is_finite() && v >= 0.0, "D = {v} for {fp:?} {h:?}");
                    }
                }
                4 => {
                    let m = pick(&materials, &mut b);
                    let fp = footprint(&mut b);
                    let (wi, wo) = (b.vec3(), b.vec3());
                    let mut rgb = [-1.0; 3];
                    let code = glints_material_eval_brdf(
                        m,
                        &fp,
                        wi.as_ptr(),
                        wo.as_ptr(),
                        rgb.as_mut_ptr(),
                    );
                    if checked(code, "eval_brdf") {
                        assert!(all_finite_nonneg(&rgb), "f = {rgb:?}");
                    }
                }
                5 => {
                    let m = pick(&materials, &mut b);
                    let n = b.u8() as usize % 5;
                    let queries: Vec<GlintsPndfQuery> = (0..n)
                        .map(|_| GlintsPndfQuery {
                            footprint: footprint(&mut b),
                            half_vector: b.vec3(),
                        })
                        .collect();
                    let mut out = vec![-1.0; n];
                    let code =
                        glints_material_eval_pndf_batch(m, queries.as_ptr(), n, out.as_mut_ptr());
                    if checked(code, "eval_pndf_batch") {
                        assert!(all_finite_nonneg(&out), "{out:?}");
                    }
                    // A count whose byte size overflows is refused before any read.
                    let code = glints_material_eval_pndf_batch(
                        m,
                        queries.as_ptr(),
                        usize::MAX / 2,
                        out.as_mut_ptr(),
                    );
                    assert!(!checked(code, "eval_pndf_batch overflow"));
                }
                6 => {
                    let m = pick(&materials, &mut b);
                    let fp = footprint(&mut b);
                    let n = b.u8() as usize % 5;
                    let points: Vec<f64> = (0..2 * n).map(|_| b.num()).collect();
                    let mut out = vec![-1.0; n];
                    let code = glints_material_eval_pndf_points(
                        m,
                        &fp,
                        points.as_ptr(),
                        n,
                        out.as_mut_ptr(),
                    );
                    if checked(code, "eval_pndf_points") {
                        assert!(all_finite_nonneg(&out), "{out:?}");
                    }
                }
                7 => {
                    let m = pick(&materials, &mut b);
                    let n = b.u8() as usize % 4;
                    let queries: Vec<GlintsBrdfQuery> = (0..n)
                        .map(|_| GlintsBrdfQuery {
                            footprint: footprint(&mut b),
                            wi: b.vec3(),
                            wo: b.vec3(),
                        })
                        .collect();
                    let mut out = vec![-1.0; 3 * n];
                    let code =
                        glints_material_eval_brdf_batch(m, queries.as_ptr(), n, out.as_mut_ptr());
                    if checked(code, "eval_brdf_batch") {
                        assert!(all_finite_nonneg(&out), "{out:?}");
                    }
                }
                8 => {
                    let map = pick(&maps, &mut b);
                    let mut info = GlintsNormalMapInfo::default();
                    if checked(glints_normal_map_get_info(map, &mut info), "get_info") {
                        assert!(info.width >= 1 && info.height >= 1);
                        assert!(info.invalid_texels <= info.width as u64 * info.height as u64);
                    }
                }
                9 => {
                    if scenes.len() < 3 {
                        let mut out = null_mut();
                        if checked(glints_scene_new(&mut out), "scene_new") {
                            scenes.push(Owned { ptr: out, refs: 1 });
                        }
                    }
                }
                10 => {
                    let s = pick(&scenes, &mut b);
                    let mut index = u32::MAX;
                    match b.u8() % 3 {
                        0 => {
                            let m = pick(&materials, &mut b);
                            checked(
                                glints_scene_add_glint_material(s, m, &mut index),
                                "add_glint",
                            );
                        }
                        1 => {
                            let albedo = b.vec3();
                            checked(
                                glints_scene_add_diffuse_material(s, albedo.as_ptr(), &mut index),
                                "add_diffuse",
                            );
                        }
                        _ => {
                            let mut desc = GlintsSmoothConductorDesc::default();
                            desc.distribution = b.u32() % 3;
                            desc.alpha = b.num();
                            desc.fresnel.metal = b.u32() % 7;
                            desc.base_albedo = b.vec3();
                            if b.u8() % 8 == 0 {
                                desc.struct_size = b.u32();
                            }
                            let desc = WithTail::new(desc);
                            checked(
                                glints_scene_add_smooth_conductor(s, &desc.desc, &mut index),
                                "add_smooth",
                            );
                        }
                    }
                }
                11 => {
                    // A mesh of up to 4 vertices and 3 triangles, indices possibly out of range.
                    let s = pick(&scenes, &mut b);
                    let nv = b.u8() as usize % 5;
                    let nt = b.u8() as usize % 4;
                    let positions: Vec<f32> = (0..3 * nv.max(1)).map(|_| b.num() as f32).collect();
                    let uvs: Vec<f32> = (0..2 * nv.max(1)).map(|_| b.num() as f32).collect();
                    let indices: Vec<u32> = (0..3 * nt.max(1)).map(|_| b.u8() as u32 % 6).collect();
                    let with_uvs = b.u8() % 4 != 0;
                    let material = b.u8() as u32 % 4;
                    let code = glints_scene_add_mesh(
                        s,
                        positions.as_ptr(),
                        nv,
                        if with_uvs { uvs.as_ptr() } else { null() },
                        null(),
                        indices.as_ptr(),
                        nt,
                        material,
                    );
                    checked(code, "add_mesh");
                }
                12 => {
                    let s = pick(&scenes, &mut b);
                    let (p, q) = (b.vec3(), b.vec3());
                    let code = match b.u8() % 4 {
                        0 => glints_scene_add_point_light(s, p.as_ptr(), q.as_ptr()),
                        1 => glints_scene_add_directional_light(s, p.as_ptr(), q.as_ptr(), b.num()),
                        2 => glints_scene_add_constant_environment(s, q.as_ptr()),
                        _ => glints_scene_add_sphere_light(s, p.as_ptr(), b.num(), q.as_ptr()),
                    };
                    checked(code, "add_light");
                }
                13 => {
                    let s = pick(&scenes, &mut b);
                    let (p, at) = (b.vec3(), b.vec3());
                    let up = if b.u8() % 2 == 0 {
                        [0.0, 1.0, 0.0]
                    } else {
                        b.vec3()
                    };
                    checked(
                        glints_scene_set_camera(s, p.as_ptr(), at.as_ptr(), up.as_ptr(), b.num()),
                        "set_camera",
                    );
                }
                14 => {
                    let s = pick(&scenes, &mut b);
                    let mut settings = GlintsRenderSettings::default();
                    settings.width = 1 + b.u8() as u32 % 8;
                    settings.height = 1 + b.u8() as u32 % 8;
                    settings.spp = b.u8() as u32 % 3;
                    settings.threads = [1, 2, 0, 300][b.u8() as usize % 4];
                    settings.filter_sigma = if b.u8() % 2 == 0 { 0.5 } else { b.num() };
                    settings.background = b.vec3();
                    settings.integrator = b.u8() as u32 % 3;
                    settings.max_depth = b.u8() as u32 % 6;
                    if b.u8() % 8 == 0 {
                        settings.struct_size = b.u32();
                    }
                    let settings = WithTail::new(settings);
                    let settings = &settings.desc;
                    let mut rgb = vec![-1.0f32; 3 * 64];
                    let cancel = b.u8() % 2 == 0;
                    let user = if cancel { 1usize as *mut _ } else { null_mut() };
                    let code = glints_scene_render(
                        s,
                        settings,
                        rgb.as_mut_ptr(),
                        Some(cancel_sometimes),
                        user,
                    );
                    if checked(code, "render") {
                        let n = 3 * (settings.width * settings.height) as usize;
                        assert!(rgb[..n].iter().all(|v| v.is_finite() && *v >= 0.0));
                    }
                }
                15 => {
                    // One BRDF sample, its pdf and the albedo.
                    let m = pick(&materials, &mut b);
                    let fp = footprint(&mut b);
                    let wo = b.vec3();
                    let u: [f64; GLINTS_BRDF_SAMPLE_DIMENSIONS] = std::array::from_fn(|_| {
                        if b.u8() % 4 == 0 {
                            b.num()
                        } else {
                            b.u8() as f64 / 256.0
                        }
                    });
                    let mut s = GlintsBrdfSample::default();
                    let code = glints_material_sample_brdf(m, &fp, wo.as_ptr(), u.as_ptr(), &mut s);
                    if checked(code, "sample_brdf") && s.valid == 1 {
                        assert!(all_finite_nonneg(&s.weight) && s.pdf > 0.0 && s.pdf.is_finite());
                        assert!(s.wi[2] > 0.0, "{s:?}");
                        let mut p = -1.0;
                        let code =
                            glints_material_pdf_brdf(m, &fp, s.wi.as_ptr(), wo.as_ptr(), &mut p);
                        assert!(checked(code, "pdf_brdf of a sample") && p > 0.0, "{p}");
                    }
                    let wi = b.vec3();
                    let mut p = -1.0;
                    if checked(
                        glints_material_pdf_brdf(m, &fp, wi.as_ptr(), wo.as_ptr(), &mut p),
                        "pdf_brdf",
                    ) {
                        assert!(p.is_finite() && p >= 0.0, "pdf = {p}");
                    }
                    let mut a = [-1.0; 3];
                    if checked(
                        glints_material_albedo(m, &fp, wo.as_ptr(), a.as_mut_ptr()),
                        "albedo",
                    ) {
                        assert!(all_finite_nonneg(&a), "albedo = {a:?}");
                    }
                }
                16 => {
                    // Sample, pdf and f-with-pdf batches, and an overflowing count.
                    let m = pick(&materials, &mut b);
                    let n = b.u8() as usize % 4;
                    let queries: Vec<GlintsBrdfSampleQuery> = (0..n)
                        .map(|_| GlintsBrdfSampleQuery {
                            footprint: footprint(&mut b),
                            wo: b.vec3(),
                            u: std::array::from_fn(|_| b.u8() as f64 / 256.0),
                        })
                        .collect();
                    let mut out = vec![GlintsBrdfSample::default(); n];
                    let code =
                        glints_material_sample_brdf_batch(m, queries.as_ptr(), n, out.as_mut_ptr());
                    if checked(code, "sample_brdf_batch") {
                        assert!(out.iter().all(|s| s.valid == 0 || s.pdf > 0.0), "{out:?}");
                    }
                    let pdf_queries: Vec<GlintsBrdfQuery> = (0..n)
                        .map(|_| GlintsBrdfQuery {
                            footprint: footprint(&mut b),
                            wi: b.vec3(),
                            wo: b.vec3(),
                        })
                        .collect();
                    let mut pdfs = vec![-1.0; n];
                    let code = glints_material_pdf_brdf_batch(
                        m,
                        pdf_queries.as_ptr(),
                        n,
                        pdfs.as_mut_ptr(),
                    );
                    let pdfs_ok = checked(code, "pdf_brdf_batch");
                    if pdfs_ok {
                        assert!(all_finite_nonneg(&pdfs), "{pdfs:?}");
                    }
                    // f and the pdf together: the eval and pdf batches' answers, bit for bit.
                    let (mut rgb, mut both) = (vec![-1.0; 3 * n], vec![-1.0; n]);
                    let code = glints_material_eval_brdf_pdf_batch(
                        m,
                        pdf_queries.as_ptr(),
                        n,
                        rgb.as_mut_ptr(),
                        both.as_mut_ptr(),
                    );
                    assert_eq!(checked(code, "eval_brdf_pdf_batch"), pdfs_ok);
                    if pdfs_ok {
                        let mut f = vec![-1.0; 3 * n];
                        let code = glints_material_eval_brdf_batch(
                            m,
                            pdf_queries.as_ptr(),
                            n,
                            f.as_mut_ptr(),
                        );
                        assert!(checked(code, "eval_brdf_batch"));
                        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        assert_eq!(bits(&rgb), bits(&f), "f: {rgb:?} vs {f:?}");
                        assert_eq!(bits(&both), bits(&pdfs), "pdf: {both:?} vs {pdfs:?}");
                    }
                    let code = glints_material_sample_brdf_batch(
                        m,
                        queries.as_ptr(),
                        usize::MAX / 2,
                        out.as_mut_ptr(),
                    );
                    assert!(!checked(code, "sample_brdf_batch overflow"));
                }
                _ => {
                    // Null out-pointers and unknown error codes.
                    assert!(!checked(
                        glints_material_desc_default(null_mut()),
                        "desc_default(null)"
                    ));
                    assert!(!checked(glints_scene_new(null_mut()), "scene_new(null)"));
                    let name = CStr::from_ptr(glints_error_name(b.u32()));
                    assert!(!name.to_bytes().is_empty());
                }
            }
        }
    }
    for m in maps {
        for _ in 0..m.refs {
            // SAFETY: the harness owns these references.
            unsafe { glints_normal_map_release(m.ptr) };
        }
    }
    for m in materials {
        for _ in 0..m.refs {
            // SAFETY: as above.
            unsafe { glints_material_release(m.ptr) };
        }
    }
    for s in scenes {
        for _ in 0..s.refs {
            // SAFETY: as above.
            unsafe { glints_scene_release(s.ptr) };
        }
    }
});
