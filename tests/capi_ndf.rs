//! The C API's normal-map and P-NDF query surface, called from Rust: buffer decoding equals
//! the Rust API's, every bad argument is an error code with a message (never a panic), and
//! footprints, half vectors and batches reach the evaluator as documented; BRDF queries equal
//! the Rust `GlintConductor`.

use glam::{DMat2, DVec2};
use glints::capi::*;
use glints::ndf::{Addressing, Footprint, NormalMap, PndfEvaluator, PndfQuery, Texel};
use std::ffi::{c_char, c_void, CStr};
use std::ptr::{null, null_mut};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

mod capi_support;
use capi_support::last_message;

/// Creates a map from a float buffer through the C API.
fn map_from(
    data: &[f32],
    w: u32,
    h: u32,
    channels: u32,
    stride: usize,
    desc: Option<GlintsNormalMapDesc>,
) -> Result<*mut GlintsNormalMap, (GlintsError, String)> {
    let mut out = null_mut();
    let desc_ptr = desc.as_ref().map_or(null(), |d| d as *const _);
    // SAFETY: `data` covers the extent for the given sizes (callers size it so).
    let code = unsafe {
        glints_normal_map_new_from_buffer(data.as_ptr(), w, h, channels, stride, desc_ptr, &mut out)
    };
    if code == GlintsError::GLINTS_OK {
        assert!(!out.is_null());
        Ok(out)
    } else {
        assert!(out.is_null(), "out_map written on failure");
        Err((code, last_message()))
    }
}

/// The texels behind a handle, through the Rust side (a test of the handle itself).
fn info(map: *const GlintsNormalMap) -> GlintsNormalMapInfo {
    let mut info = GlintsNormalMapInfo::default();
    // SAFETY: `map` is a live handle.
    assert_eq!(
        unsafe { glints_normal_map_get_info(map, &mut info) },
        GlintsError::GLINTS_OK
    );
    info
}

/// Texel values equal the Rust API's decoding of the same normals.
#[test]
fn buffer_maps_decode_like_the_rust_api() {
    let (w, h) = (5usize, 3usize);
    let normals: Vec<[f32; 3]> = (0..w * h)
        .map(|k| {
            let (i, j) = ((k % w) as f32, (k / w) as f32);
            [0.1 * i - 0.2, 0.15 * j - 0.1, 0.9]
        })
        .collect();
    let reference = NormalMap::from_normals(w, h, &normals, Addressing::Wrap).unwrap();

    // Signed, 3 channels, padded rows (stride 5·3·4 + 8 bytes).
    let stride_f = w * 3 + 2;
    let mut padded = vec![f32::NAN; stride_f * h];
    for j in 0..h {
        for i in 0..w {
            padded[j * stride_f + i * 3..j * stride_f + i * 3 + 3]
                .copy_from_slice(&normals[j * w + i]);
        }
    }
    let signed = GlintsNormalMapDesc {
        encoding: GlintsEncoding::Signed as u32,
        ..Default::default()
    };
    let m = map_from(&padded, w as u32, h as u32, 3, stride_f * 4, Some(signed)).unwrap();
    let inf = info(m);
    assert_eq!((inf.width, inf.height, inf.invalid_texels), (5, 3, 0));

    // Unorm, 4 channels, flip-y: same normals encoded as c = (n + 1)/2 with y negated.
    let unorm_data: Vec<f32> = normals
        .iter()
        .flat_map(|n| {
            [
                (n[0] + 1.0) / 2.0,
                (-n[1] + 1.0) / 2.0,
                (n[2] + 1.0) / 2.0,
                7.0,
            ]
        })
        .collect();
    let unorm = GlintsNormalMapDesc {
        encoding: GlintsEncoding::Unorm as u32,
        flip_y: 1,
        addressing: GlintsAddressing::Clamp as u32,
        ..Default::default()
    };
    let m2 = map_from(&unorm_data, w as u32, h as u32, 4, 0, Some(unorm)).unwrap();
    assert_eq!(info(m2).addressing, GlintsAddressing::Clamp as u32);

    // 2 channels: nz reconstructed.
    let two: Vec<f32> = normals
        .iter()
        .flat_map(|n| {
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            [n[0] / l, n[1] / l]
        })
        .collect();
    let m3 = map_from(&two, w as u32, h as u32, 2, 0, None).unwrap();

    for (handle, tol) in [(m, 1e-7), (m2, 1e-6), (m3, 1e-6)] {
        let texels = texels_of(handle);
        for (a, b) in texels.iter().zip(reference.texels()) {
            match (a, b) {
                (Texel::Valid(a), Texel::Valid(b)) => {
                    assert!(
                        (a[0] - b[0]).abs() < tol && (a[1] - b[1]).abs() < tol,
                        "{a:?} vs {b:?}"
                    )
                }
                _ => panic!("validity differs: {a:?} vs {b:?}"),
            }
        }
        // SAFETY: releasing the reference this test owns.
        unsafe { glints_normal_map_release(handle) };
    }
}

/// The texels behind a handle, read through the Rust side of the handle.
fn texels_of(map: *mut GlintsNormalMap) -> Vec<Texel> {
    // SAFETY: `map` is a live handle owned by the caller.
    unsafe { &*map }.normal_map().texels().collect::<Vec<_>>()
}

#[test]
fn invalid_normals_become_invalid_texels() {
    let data = [
        0.0f32,
        0.0,
        1.0,
        f32::NAN,
        0.0,
        1.0,
        0.0,
        0.0,
        -1.0,
        0.0,
        0.0,
        0.0,
    ];
    let m = map_from(&data, 2, 2, 3, 0, None).unwrap();
    assert_eq!(info(m).invalid_texels, 3);
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_normal_map_release(m) };
}

#[test]
fn bad_buffer_arguments_are_error_codes_with_messages() {
    use GlintsError::*;
    let data = vec![0.0f32; 64];
    let bad_enum = GlintsNormalMapDesc {
        encoding: 9,
        ..Default::default()
    };
    let bad_addr = GlintsNormalMapDesc {
        addressing: 5,
        ..Default::default()
    };
    let cases: Vec<(Result<_, _>, GlintsError, &str)> = vec![
        (
            map_from(&data, 0, 4, 3, 0, None),
            GLINTS_ERROR_INVALID_ARGUMENT,
            "empty",
        ),
        (
            map_from(&data, 2, 2, 5, 0, None),
            GLINTS_ERROR_INVALID_ARGUMENT,
            "channels = 5",
        ),
        (
            map_from(&data, 2, 2, 3, 20, None),
            GLINTS_ERROR_INVALID_ARGUMENT,
            "row_stride_bytes = 20",
        ),
        (
            map_from(&data, 2, 2, 3, 26, None),
            GLINTS_ERROR_INVALID_ARGUMENT,
            "aligned",
        ),
        (
            map_from(&data, 2, 2, 3, 0, Some(bad_enum)),
            GLINTS_ERROR_INVALID_ARGUMENT,
            "encoding = 9",
        ),
        (
            map_from(&data, 2, 2, 3, 0, Some(bad_addr)),
            GLINTS_ERROR_INVALID_ARGUMENT,
            "addressing = 5",
        ),
        (
            map_from(&data, u32::MAX, u32::MAX, 4, 0, None),
            GLINTS_ERROR_INVALID_ARGUMENT,
            "too large",
        ),
    ];
    for (result, code, needle) in cases {
        let (got, msg) = result.expect_err("must fail");
        assert_eq!(got, code, "{msg}");
        assert!(
            msg.starts_with("glints_normal_map_new_from_buffer: "),
            "{msg}"
        );
        assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
    }
    let mut out = null_mut();
    // SAFETY: null arguments are what is under test.
    unsafe {
        assert_eq!(
            glints_normal_map_new_from_buffer(null(), 2, 2, 3, 0, null(), &mut out),
            GLINTS_ERROR_NULL_ARGUMENT
        );
        assert!(last_message().contains("`data` is null"));
        assert_eq!(
            glints_normal_map_new_from_buffer(data.as_ptr(), 2, 2, 3, 0, null(), null_mut()),
            GLINTS_ERROR_NULL_ARGUMENT
        );
        assert_eq!(glints_last_error(), GLINTS_ERROR_NULL_ARGUMENT);
        assert_eq!(
            glints_normal_map_get_info(null(), &mut GlintsNormalMapInfo::default()),
            GLINTS_ERROR_NULL_ARGUMENT
        );
        glints_normal_map_release(null_mut());
        glints_normal_map_retain(null_mut());
        // A misaligned data pointer (2 bytes into a float buffer) is refused, not read.
        let mis = data.as_ptr().cast::<u8>().add(2).cast::<f32>();
        assert_eq!(
            glints_normal_map_new_from_buffer(mis, 2, 2, 3, 0, null(), &mut out),
            GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert!(last_message().contains("aligned"));
    }
}

/// A trivially checkable evaluator (test only): its value is a fixed linear function of
/// every query input, so the conversions from the C structs can be checked exactly.
struct Probe;

impl Probe {
    fn value(q: &PndfQuery) -> f64 {
        let c = q.footprint.center();
        let s = q.footprint.cov();
        1000.0
            + s.x_axis.x
            + 2.0 * s.y_axis.x
            + 3.0 * s.y_axis.y
            + 5.0 * c.x
            + 7.0 * c.y
            + 11.0 * q.s.x
            + 13.0 * q.s.y
            + 17.0 * q.sigma_r
    }
}

impl PndfEvaluator for Probe {
    fn memory_bytes(&self) -> usize {
        0
    }
    fn name(&self) -> &'static str {
        "probe"
    }
    fn eval(&self, q: &PndfQuery) -> f64 {
        Probe::value(q)
    }
}

/// A handle to a material over a flat `w × h` map answering with `evaluator` (bare
/// aluminium, no shadowing, tiling 1).
fn material_with(
    evaluator: Arc<dyn PndfEvaluator>,
    w: usize,
    h: usize,
    sigma_r: f64,
) -> *mut GlintsMaterial {
    let map = Arc::new(NormalMap::from_fn(w, h, Addressing::Wrap, |_, _| [0.0, 0.0, 1.0]).unwrap());
    GlintsMaterial::new(glints::bsdf::GlintConductor {
        ior: glints::bsdf::Metal::Aluminium.ior(),
        // The probe evaluator stands in for a method; `method` is only a label here.
        method: glints::ndf::Method::Exact,
        options: glints::ndf::MethodOptions::default(),
        evaluator,
        interpolant: Arc::new(glints::ndf::MeshView::new(map.clone(), 4).unwrap()),
        map,
        uv_transform: glints::bsdf::UvTransform::IDENTITY,
        bitangent: glints::bsdf::Bitangent::AlongV,
        half_vector_turns: true,
        sigma_r,
        shadowing: None,
        base: glam::DVec3::ZERO,
    })
    .unwrap()
    .into_handle()
}

fn probe_material(w: usize, h: usize, sigma_r: f64) -> *mut GlintsMaterial {
    material_with(Arc::new(Probe), w, h, sigma_r)
}

fn expected(center: DVec2, cov: DMat2, s: DVec2, sigma_r: f64) -> f64 {
    Probe::value(&PndfQuery {
        footprint: Footprint::new(center, cov).unwrap(),
        sigma_r,
        s,
    })
}

#[test]
fn queries_reach_the_evaluator_as_documented() {
    let (w, h, sr) = (64usize, 32usize, 0.05);
    let m = probe_material(w, h, sr);
    let h_vec = [0.3, -0.4, 2.0];
    let len = (0.09f64 + 0.16 + 4.0).sqrt();
    let s = DVec2::new(0.3 / len, -0.4 / len);

    let texel_fp = GlintsFootprint {
        center: [10.5, 20.25],
        cov: [4.0, 1.0, 2.0],
        space: GlintsSpace::Texels as u32,
    };
    let mut d = 0.0;
    // SAFETY: live handle and valid pointers.
    unsafe {
        assert_eq!(
            glints_material_eval_pndf(m, &texel_fp, h_vec.as_ptr(), &mut d),
            GlintsError::GLINTS_OK
        );
    }
    let cov = DMat2::from_cols(DVec2::new(4.0, 1.0), DVec2::new(1.0, 2.0));
    assert!(
        (d - expected(DVec2::new(10.5, 20.25), cov, s, sr)).abs() < 1e-9,
        "{d}"
    );

    // UV: x = u·W, y = (1 − v)·H; Σ_texel = S Σ_uv S with S = diag(W, −H).
    let uv_fp = GlintsFootprint {
        center: [0.25, 0.75],
        cov: [1e-3, 2e-4, 5e-4],
        space: GlintsSpace::Uv as u32,
    };
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            glints_material_eval_pndf(m, &uv_fp, h_vec.as_ptr(), &mut d),
            GlintsError::GLINTS_OK
        );
    }
    let (wf, hf) = (w as f64, h as f64);
    let cov_t = DMat2::from_cols(
        DVec2::new(1e-3 * wf * wf, -2e-4 * wf * hf),
        DVec2::new(-2e-4 * wf * hf, 5e-4 * hf * hf),
    );
    let want = expected(DVec2::new(0.25 * wf, 0.25 * hf), cov_t, s, sr);
    assert!((d - want).abs() < 1e-9, "{d} vs {want}");

    // Lower hemisphere: 0.
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            glints_material_eval_pndf(m, &texel_fp, [0.1, 0.0, -1.0].as_ptr(), &mut d),
            GlintsError::GLINTS_OK
        );
    }
    assert_eq!(d, 0.0);

    // Batch equals single queries.
    let queries: Vec<GlintsPndfQuery> = (0..50)
        .map(|k| GlintsPndfQuery {
            footprint: GlintsFootprint {
                center: [k as f64, 0.5 * k as f64],
                cov: [1.0 + k as f64, 0.1, 2.0],
                space: (k % 2) as u32,
            },
            half_vector: [0.01 * k as f64, -0.2, 1.0],
        })
        .collect();
    let mut batch = vec![0.0; queries.len()];
    // SAFETY: as above; lengths match.
    unsafe {
        assert_eq!(
            glints_material_eval_pndf_batch(m, queries.as_ptr(), queries.len(), batch.as_mut_ptr()),
            GlintsError::GLINTS_OK
        );
        for (q, b) in queries.iter().zip(&batch) {
            let mut one = 0.0;
            assert_eq!(
                glints_material_eval_pndf(m, &q.footprint, q.half_vector.as_ptr(), &mut one),
                GlintsError::GLINTS_OK
            );
            assert_eq!(one, *b);
        }
    }

    // Points: (s, t) used as given.
    let pts = [0.1, 0.2, -0.5, 0.0, 1.5, -2.0];
    let mut out = [0.0; 3];
    // SAFETY: as above; 2·3 doubles in, 3 out.
    unsafe {
        assert_eq!(
            glints_material_eval_pndf_points(m, &texel_fp, pts.as_ptr(), 3, out.as_mut_ptr()),
            GlintsError::GLINTS_OK
        );
    }
    for k in 0..3 {
        let want = expected(
            DVec2::new(10.5, 20.25),
            cov,
            DVec2::new(pts[2 * k], pts[2 * k + 1]),
            sr,
        );
        assert!((out[k] - want).abs() < 1e-9);
    }
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_material_release(m) };
}

#[test]
fn bad_queries_are_error_codes_and_leave_outputs_untouched() {
    use GlintsError::*;
    let m = probe_material(16, 16, 0.1);
    let good = GlintsFootprint {
        center: [1.0, 1.0],
        cov: [1.0, 0.0, 1.0],
        space: 0,
    };
    let h = [0.0, 0.0, 1.0];
    let bad_fps = [
        (
            GlintsFootprint {
                center: [f64::NAN, 0.0],
                ..good
            },
            "not finite",
        ),
        (
            GlintsFootprint {
                cov: [1.0, 2.0, 1.0],
                ..good
            },
            "positive definite",
        ),
        (
            GlintsFootprint {
                cov: [-1.0, 0.0, 1.0],
                ..good
            },
            "positive definite",
        ),
        (
            GlintsFootprint {
                cov: [f64::INFINITY, 0.0, 1.0],
                ..good
            },
            "positive definite",
        ),
        (GlintsFootprint { space: 2, ..good }, "space = 2"),
    ];
    let mut d = -1.0;
    // SAFETY: pointers valid or deliberately null.
    unsafe {
        for (fp, needle) in bad_fps {
            assert_eq!(
                glints_material_eval_pndf(m, &fp, h.as_ptr(), &mut d),
                GLINTS_ERROR_INVALID_ARGUMENT
            );
            let msg = last_message();
            assert!(
                msg.starts_with("glints_material_eval_pndf: footprint: "),
                "{msg}"
            );
            assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
        }
        for hv in [
            [0.0, 0.0, 0.0],
            [f64::NAN, 0.0, 1.0],
            [f64::INFINITY, 0.0, 1.0],
        ] {
            assert_eq!(
                glints_material_eval_pndf(m, &good, hv.as_ptr(), &mut d),
                GLINTS_ERROR_INVALID_ARGUMENT
            );
            assert!(last_message().contains("half_vector"));
        }
        assert_eq!(d, -1.0, "output written on failure");
        assert_eq!(
            glints_material_eval_pndf(null(), &good, h.as_ptr(), &mut d),
            GLINTS_ERROR_NULL_ARGUMENT
        );
        assert!(last_message().contains("`material` is null"));
        assert_eq!(
            glints_material_eval_pndf(m, null(), h.as_ptr(), &mut d),
            GLINTS_ERROR_NULL_ARGUMENT
        );
        assert_eq!(
            glints_material_eval_pndf(m, &good, null(), &mut d),
            GLINTS_ERROR_NULL_ARGUMENT
        );
        assert_eq!(
            glints_material_eval_pndf(m, &good, h.as_ptr(), null_mut()),
            GLINTS_ERROR_NULL_ARGUMENT
        );

        // Batch: the first bad index is named, nothing is written.
        let mut qs = vec![
            GlintsPndfQuery {
                footprint: good,
                half_vector: h
            };
            10
        ];
        qs[7].half_vector = [0.0, f64::NAN, 1.0];
        qs[9].footprint.space = 3;
        let mut out = vec![-1.0; 10];
        assert_eq!(
            glints_material_eval_pndf_batch(m, qs.as_ptr(), 10, out.as_mut_ptr()),
            GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert!(
            last_message().contains("queries[7].half_vector"),
            "{}",
            last_message()
        );
        assert!(out.iter().all(|&v| v == -1.0));
        assert_eq!(
            glints_material_eval_pndf_batch(m, null(), 10, out.as_mut_ptr()),
            GLINTS_ERROR_NULL_ARGUMENT
        );
        assert_eq!(
            glints_material_eval_pndf_batch(m, qs.as_ptr(), 10, null_mut()),
            GLINTS_ERROR_NULL_ARGUMENT
        );
        assert_eq!(
            glints_material_eval_pndf_batch(m, null(), 0, null_mut()),
            GLINTS_OK
        );
        // Counts whose byte size overflows are refused before any read (hardening).
        for count in [
            usize::MAX,
            usize::MAX / 8 + 1,
            (isize::MAX as usize) / 16 + 1,
        ] {
            assert_eq!(
                glints_material_eval_pndf_batch(m, qs.as_ptr(), count, out.as_mut_ptr()),
                GLINTS_ERROR_INVALID_ARGUMENT,
                "count {count}"
            );
            assert!(last_message().contains("overflow"), "{}", last_message());
            assert_eq!(
                glints_material_eval_pndf_points(
                    m,
                    &good,
                    [0.0; 2].as_ptr(),
                    count,
                    out.as_mut_ptr()
                ),
                GLINTS_ERROR_INVALID_ARGUMENT,
                "count {count}"
            );
        }
        assert!(out.iter().all(|&v| v == -1.0));

        let pts = [0.0, f64::INFINITY];
        assert_eq!(
            glints_material_eval_pndf_points(m, &good, pts.as_ptr(), 1, out.as_mut_ptr()),
            GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert!(last_message().contains("points[0], points[1]"));
        assert_eq!(out[0], -1.0);
        glints_material_release(m);
    }
}

/// A panicking evaluator: the panic becomes GLINTS_ERROR_INTERNAL, not an unwind into C.
struct Panics;
impl PndfEvaluator for Panics {
    fn memory_bytes(&self) -> usize {
        0
    }
    fn name(&self) -> &'static str {
        "panics"
    }
    fn eval(&self, _: &PndfQuery) -> f64 {
        panic!("deliberate test panic")
    }
}

static CALLS: AtomicUsize = AtomicUsize::new(0);

/// Counts callback calls about this test's panic. Other tests fail on purpose in parallel
/// and reach the same global callback, so it filters rather than asserts (a panic here
/// could not unwind into glints anyway).
unsafe extern "C" fn count_errors(user: *mut c_void, code: GlintsError, message: *const c_char) {
    // SAFETY: glints passes a NUL-terminated message.
    let msg = unsafe { CStr::from_ptr(message) }.to_string_lossy();
    if user as usize == 0xC0FFEE
        && code == GlintsError::GLINTS_ERROR_INTERNAL
        && msg.contains("deliberate test panic")
    {
        CALLS.fetch_add(1, Ordering::SeqCst);
    }
}

#[test]
fn panics_are_caught_reported_and_sent_to_the_callback() {
    let m = material_with(Arc::new(Panics), 4, 4, 0.1);
    let fp = GlintsFootprint {
        center: [1.0, 1.0],
        cov: [1.0, 0.0, 1.0],
        space: 0,
    };
    let mut d = 0.0;
    glints_set_error_callback(Some(count_errors), 0xC0FFEE as *mut c_void);
    // SAFETY: valid pointers.
    let code = unsafe { glints_material_eval_pndf(m, &fp, [0.0, 0.0, 1.0].as_ptr(), &mut d) };
    glints_set_error_callback(None, null_mut());
    assert_eq!(code, GlintsError::GLINTS_ERROR_INTERNAL);
    let msg = last_message();
    assert!(
        msg.contains("internal error (panic): deliberate test panic (at "),
        "{msg}"
    );
    assert!(
        msg.contains("capi_ndf.rs:"),
        "the message says where: {msg}"
    );
    assert_eq!(CALLS.load(Ordering::SeqCst), 1);
    // The last error is per thread: another thread sees none.
    let other = std::thread::spawn(|| (glints_last_error(), last_message()))
        .join()
        .unwrap();
    assert_eq!(other, (GlintsError::GLINTS_OK, String::new()));
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_material_release(m) };
}

#[test]
fn error_names_and_version() {
    // SAFETY: static strings.
    unsafe {
        assert_eq!(
            CStr::from_ptr(glints_error_name(0)).to_str().unwrap(),
            "GLINTS_OK"
        );
        assert_eq!(
            CStr::from_ptr(glints_error_name(3)).to_str().unwrap(),
            "GLINTS_ERROR_IO"
        );
        assert_eq!(
            CStr::from_ptr(glints_error_name(99)).to_str().unwrap(),
            "unknown"
        );
        assert_eq!(
            CStr::from_ptr(glints_version()).to_str().unwrap(),
            env!("CARGO_PKG_VERSION")
        );
    }
}

/// An evaluator that counts its drops, to watch a material's lifetime.
struct DropCounter(Arc<AtomicUsize>);
impl PndfEvaluator for DropCounter {
    fn memory_bytes(&self) -> usize {
        0
    }
    fn name(&self) -> &'static str {
        "drop-counter"
    }
    fn eval(&self, _: &PndfQuery) -> f64 {
        1.0
    }
}
impl Drop for DropCounter {
    fn drop(&mut self) {
        self.0.fetch_add(1, Ordering::SeqCst);
    }
}

#[test]
fn retain_release_keep_the_object_alive() {
    let drops = Arc::new(AtomicUsize::new(0));
    let m = material_with(Arc::new(DropCounter(drops.clone())), 4, 4, 0.1);
    let fp = GlintsFootprint {
        center: [1.0, 1.0],
        cov: [1.0, 0.0, 1.0],
        space: 0,
    };
    let mut d = 0.0;
    // SAFETY: live handle; each release matches a reference this test owns.
    unsafe {
        glints_material_retain(m);
        glints_material_release(m);
        assert_eq!(drops.load(Ordering::SeqCst), 0);
        assert_eq!(
            glints_material_eval_pndf(m, &fp, [0.0, 0.0, 1.0].as_ptr(), &mut d),
            GlintsError::GLINTS_OK
        );
        assert_eq!(d, 1.0);
        glints_material_retain(m);
        glints_material_release(m);
        glints_material_release(m);
    }
    assert_eq!(drops.load(Ordering::SeqCst), 1);
}

fn c_string(p: &std::path::Path) -> std::ffi::CString {
    use std::os::unix::ffi::OsStrExt;
    std::ffi::CString::new(p.as_os_str().as_bytes()).unwrap()
}

/// Files load through the io module: same texels as `glints::io::load_normal_map`.
#[test]
fn files_load_like_the_io_module_and_bad_files_are_io_errors() {
    use glints::io::{load_normal_map, write_exr_rgb, NormalMapOptions};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("normals.exr");
    let (w, h) = (7usize, 5usize);
    let rgb: Vec<f32> = (0..w * h)
        .flat_map(|k| [0.05 * (k % w) as f32 - 0.1, -0.03 * (k / w) as f32, 1.0])
        .collect();
    write_exr_rgb(&path, w, h, &rgb).unwrap();
    let want = load_normal_map(&path, &NormalMapOptions::default()).unwrap();
    let cpath = c_string(&path);
    let mut m = null_mut();
    // SAFETY: valid C string and out-pointer.
    unsafe {
        assert_eq!(
            glints_normal_map_load(cpath.as_ptr(), null(), &mut m),
            GlintsError::GLINTS_OK
        );
    }
    assert_eq!(texels_of(m), want.texels().collect::<Vec<_>>());
    let inf = info(m);
    assert_eq!((inf.width, inf.height), (7, 5));
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_normal_map_release(m) };

    // Height maps: a ramp in x gives a constant tilt.
    let hpath = dir.path().join("height.exr");
    let ramp: Vec<f32> = (0..8 * 4).flat_map(|k| [(k % 8) as f32; 3]).collect();
    write_exr_rgb(&hpath, 8, 4, &ramp).unwrap();
    let chpath = c_string(&hpath);
    let mut hm = null_mut();
    // SAFETY: valid C string and out-pointer.
    unsafe {
        assert_eq!(
            glints_normal_map_load_height(
                chpath.as_ptr(),
                0.5,
                GlintsAddressing::Clamp as u32,
                &mut hm
            ),
            GlintsError::GLINTS_OK
        );
    }
    let want_h = glints::io::load_height_map_as_normals(&hpath, 0.5, Addressing::Clamp).unwrap();
    assert_eq!(texels_of(hm), want_h.texels().collect::<Vec<_>>());
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_normal_map_release(hm) };

    let missing = c_string(&dir.path().join("missing.png"));
    let mut out = null_mut();
    // SAFETY: valid or deliberately null/bad arguments.
    unsafe {
        assert_eq!(
            glints_normal_map_load(missing.as_ptr(), null(), &mut out),
            GlintsError::GLINTS_ERROR_IO
        );
        assert!(last_message().contains("missing.png"), "{}", last_message());
        assert_eq!(
            glints_normal_map_load(null(), null(), &mut out),
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT
        );
        assert_eq!(
            glints_normal_map_load(c"".as_ptr(), null(), &mut out),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert_eq!(
            glints_normal_map_load_height(chpath.as_ptr(), f64::NAN, 0, &mut out),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert_eq!(
            glints_normal_map_load_height(chpath.as_ptr(), 1.0, 7, &mut out),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
    }
    assert!(out.is_null());
}

/// A material built through `glints_material_new` answers like the evaluator it names.
#[test]
fn materials_use_the_method_they_name() {
    use glints::ndf::procedural::{generate_normals, SurfaceKind};
    use glints::ndf::smooth::SmoothEvaluator;
    use glints::ndf::{ExactEvaluator, PndfConfig, ReferenceEvaluator};
    let (w, h) = (24usize, 20usize);
    let normals = generate_normals(SurfaceKind::Bumps, w, h, 5);
    let flat: Vec<f32> = normals.as_flattened().to_vec();
    let m = map_from(&flat, w as u32, h as u32, 3, 0, None).unwrap();
    let map = Arc::new(NormalMap::from_normals(w, h, &normals, Addressing::Wrap).unwrap());
    let fp = GlintsFootprint {
        center: [7.3, 11.9],
        cov: [2.0, 0.4, 1.0],
        space: 0,
    };
    let query = PndfQuery {
        footprint: Footprint::new(
            DVec2::new(7.3, 11.9),
            DMat2::from_cols(DVec2::new(2.0, 0.4), DVec2::new(0.4, 1.0)),
        )
        .unwrap(),
        sigma_r: 0.05,
        s: DVec2::new(0.05, -0.02),
    };
    let hv = {
        let (s, t) = (query.s.x, query.s.y);
        [s, t, (1.0 - s * s - t * t).sqrt()]
    };
    let mut desc = GlintsMaterialDesc::default();
    // SAFETY: valid out-pointer.
    unsafe {
        assert_eq!(
            glints_material_desc_default(&mut desc),
            GlintsError::GLINTS_OK
        )
    };
    assert_eq!(desc.method, GlintsMethod::Auto as u32);
    assert_eq!((desc.tolerance, desc.lod_threshold), (0.01, 0.001));
    assert_eq!(desc.wu25_lod_threshold, 0.004);
    desc.sigma_r = 0.05;
    desc.reference_samples = 20_000;
    desc.seed = 9;
    desc.tolerance = 0.02;
    desc.lod_threshold = 0.05;
    let options = glints::ndf::MethodOptions {
        tolerance: 0.02,
        lod_threshold: 0.05,
        ..Default::default()
    };
    let built =
        |m: glints::ndf::Method| glints::ndf::method::build(m, map.clone(), &options).unwrap();
    let evaluators: [(GlintsMethod, Arc<dyn PndfEvaluator>); 8] = [
        (
            GlintsMethod::Exact,
            Arc::new(ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap()),
        ),
        (
            GlintsMethod::Reference,
            Arc::new(ReferenceEvaluator::new(map.clone(), 4, 20_000, 9).unwrap()),
        ),
        (
            GlintsMethod::Smooth,
            Arc::new(SmoothEvaluator::new(map.clone())),
        ),
        (GlintsMethod::Yan14, (built(glints::ndf::Method::Yan14))),
        (GlintsMethod::Auto, (built(glints::ndf::Method::Auto))),
        (GlintsMethod::Lod, (built(glints::ndf::Method::Lod))),
        (GlintsMethod::Yan16, (built(glints::ndf::Method::Yan16))),
        (GlintsMethod::Wu25, (built(glints::ndf::Method::Wu25))),
    ];
    let mut exact = 0.0;
    for (method, eval) in evaluators {
        let mut mat = null_mut();
        let mut d = 0.0;
        // SAFETY: live handles and valid pointers.
        unsafe {
            let desc = GlintsMaterialDesc {
                method: method as u32,
                ..desc
            };
            assert_eq!(
                glints_material_new(m, &desc, &mut mat),
                GlintsError::GLINTS_OK,
                "{}",
                last_message()
            );
            assert_eq!(
                glints_material_eval_pndf(mat, &fp, hv.as_ptr(), &mut d),
                GlintsError::GLINTS_OK
            );
            glints_material_release(mat);
        }
        let want = eval.eval(&query);
        assert!(
            (d - want).abs() <= 1e-12 * want.abs().max(1e-300),
            "{method:?}: {d} vs {want}"
        );
        if method == GlintsMethod::Exact {
            exact = d;
        }
    }
    assert!(
        exact > 0.1,
        "a query near the mean normal sees mass: {exact}"
    );

    // Bad descriptions are refused with the field named.
    let bad: [(GlintsMaterialDesc, &str); 12] = [
        (GlintsMaterialDesc { method: 3, ..desc }, "method = 3"),
        (
            GlintsMaterialDesc { method: 11, ..desc },
            "9 wu25, 10 prefiltered",
        ),
        (
            GlintsMaterialDesc {
                tolerance: 1.5,
                ..desc
            },
            "tolerance = 1.5",
        ),
        (
            GlintsMaterialDesc {
                lod_threshold: f64::NAN,
                ..desc
            },
            "lod_threshold = NaN",
        ),
        (
            GlintsMaterialDesc {
                wu25_lod_threshold: -1.0,
                ..desc
            },
            "wu25_lod_threshold = -1",
        ),
        (
            GlintsMaterialDesc {
                sigma_r: -0.5,
                ..desc
            },
            "sigma_r = -0.5",
        ),
        (
            GlintsMaterialDesc {
                sigma_r: f64::NAN,
                ..desc
            },
            "sigma_r = NaN",
        ),
        (
            GlintsMaterialDesc {
                subdivision: 0,
                ..desc
            },
            "subdivision",
        ),
        (
            GlintsMaterialDesc {
                subdivision: 9,
                ..desc
            },
            "subdivision",
        ),
        (
            GlintsMaterialDesc {
                kappa_p: -1.0,
                ..desc
            },
            "kappa_p",
        ),
        (
            GlintsMaterialDesc {
                kappa_r: f64::INFINITY,
                ..desc
            },
            "kappa_r",
        ),
        (
            GlintsMaterialDesc {
                method: 1,
                reference_samples: 0,
                ..desc
            },
            "reference_samples = 0",
        ),
    ];
    for (d, needle) in bad {
        let mut mat = null_mut();
        // SAFETY: live handle and valid pointers.
        let code = unsafe { glints_material_new(m, &d, &mut mat) };
        assert_eq!(code, GlintsError::GLINTS_ERROR_INVALID_ARGUMENT, "{needle}");
        assert!(mat.is_null());
        let msg = last_message();
        assert!(
            msg.starts_with("glints_material_new: desc->") && msg.contains(needle),
            "{msg}"
        );
    }
    let mut mat = null_mut();
    // SAFETY: deliberately null arguments.
    unsafe {
        assert_eq!(
            glints_material_new(null(), &desc, &mut mat),
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT
        );
        assert_eq!(
            glints_material_new(m, &desc, null_mut()),
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT
        );
        glints_normal_map_release(m);
    }
}

/// The map and C material of the BRDF tests: 24×20 bumps, exact method, `desc` as given.
fn brdf_material(
    desc: &GlintsMaterialDesc,
) -> (*mut GlintsMaterial, Arc<NormalMap>, Result<(), String>) {
    use glints::ndf::procedural::{generate_normals, SurfaceKind};
    let (w, h) = (24usize, 20usize);
    let normals = generate_normals(SurfaceKind::Bumps, w, h, 5);
    let m = map_from(normals.as_flattened(), w as u32, h as u32, 3, 0, None).unwrap();
    let map = Arc::new(NormalMap::from_normals(w, h, &normals, Addressing::Wrap).unwrap());
    let mut mat = null_mut();
    // SAFETY: live handle, valid pointers; the map reference is this function's to drop.
    let code = unsafe { glints_material_new(m, desc, &mut mat) };
    unsafe { glints_normal_map_release(m) };
    let result = if code == GlintsError::GLINTS_OK {
        Ok(())
    } else {
        Err(last_message())
    };
    (mat, map, result)
}

fn brdf(m: *const GlintsMaterial, fp: &GlintsFootprint, wi: [f64; 3], wo: [f64; 3]) -> [f64; 3] {
    let mut out = [f64::NAN; 3];
    // SAFETY: live handle and valid pointers.
    let code =
        unsafe { glints_material_eval_brdf(m, fp, wi.as_ptr(), wo.as_ptr(), out.as_mut_ptr()) };
    assert_eq!(code, GlintsError::GLINTS_OK, "{}", last_message());
    out
}

#[test]
fn brdf_queries_equal_the_rust_glint_conductor() {
    use glam::DVec3;
    use glints::bsdf::{GlintConductor, LightSpread, Metal, NdfLookup, UvTransform};
    use glints::ndf::method::{Method, MethodOptions};
    let desc = GlintsMaterialDesc {
        method: GlintsMethod::Exact as u32,
        sigma_r: 0.05,
        fresnel: GlintsFresnel {
            metal: GlintsMetal::Gold as u32,
            ..Default::default()
        },
        shadowing: 1,
        base_albedo: [0.1, 0.2, 0.3],
        tiling: [2.0, 3.0],
        ..Default::default()
    };
    let (m, map, ok) = brdf_material(&desc);
    ok.unwrap();
    let options = MethodOptions {
        reference_samples: desc.reference_samples as usize,
        seed: desc.seed,
        ..Default::default()
    };
    let mut rust =
        GlintConductor::new(Metal::Gold.ior(), map, 0.05, Method::Exact, &options).unwrap();
    rust.uv_transform = UvTransform::tiling(DVec2::new(2.0, 3.0));
    rust.base = DVec3::new(0.1, 0.2, 0.3);
    // Texel and UV footprints of the same Gaussian: x = u·W·2, y = (1 − v)·H·3.
    let (sx, sy) = (24.0 * 2.0, 20.0 * 3.0);
    let texel = GlintsFootprint {
        center: [7.3, 11.9],
        cov: [2.0, 0.4, 1.0],
        space: GlintsSpace::Texels as u32,
    };
    let uv = GlintsFootprint {
        center: [7.3 / sx, 1.0 - 11.9 / sy],
        cov: [2.0 / (sx * sx), -0.4 / (sx * sy), 1.0 / (sy * sy)],
        space: GlintsSpace::Uv as u32,
    };
    let fp = Footprint::new(
        DVec2::new(7.3, 11.9),
        DMat2::from_cols(DVec2::new(2.0, 0.4), DVec2::new(0.4, 1.0)),
    )
    .unwrap();
    let mut seen_glint = false;
    let mut batch = Vec::new();
    let mut want_all = Vec::new();
    for (k, (wi, wo)) in [
        ([0.1, 0.05, 1.0], [-0.1, -0.02, 1.0]),
        ([0.5, -0.3, 0.8], [-0.45, 0.35, 0.9]),
        ([0.9, 0.0, 0.2], [-0.7, 0.1, 0.6]),
        ([0.3, 0.2, -0.5], [0.0, 0.0, 1.0]),
    ]
    .into_iter()
    .enumerate()
    {
        let (wi_u, wo_u) = (
            DVec3::from_array(wi).normalize(),
            DVec3::from_array(wo).normalize(),
        );
        let mut q = 0;
        let want = if wi_u.z > 0.0 && wo_u.z > 0.0 {
            rust.eval(
                wo_u,
                wi_u,
                &NdfLookup::Pndf(fp),
                LightSpread::default(),
                &mut q,
            )
        } else {
            DVec3::ZERO
        };
        for (space, footprint) in [("texels", &texel), ("uv", &uv)] {
            let got = DVec3::from_array(brdf(m, footprint, wi, wo));
            let tol = if space == "texels" { 1e-13 } else { 1e-9 };
            assert!(
                (got - want).abs().max_element() <= tol * want.max_element().max(1e-300),
                "query {k} ({space}): C {got} vs Rust {want}"
            );
        }
        seen_glint |= want.x > 1.0 + 0.1 / std::f64::consts::PI;
        batch.push(GlintsBrdfQuery {
            footprint: texel,
            wi,
            wo,
        });
        want_all.extend(want.to_array());
    }
    assert!(seen_glint, "some query sees a specular lobe");
    assert_eq!(
        &want_all[9..],
        [0.0; 3],
        "a light below the surface gives 0"
    );

    let mut out = vec![f64::NAN; 3 * batch.len()];
    // SAFETY: live handle; `out` holds 3 doubles per query.
    let code = unsafe {
        glints_material_eval_brdf_batch(m, batch.as_ptr(), batch.len(), out.as_mut_ptr())
    };
    assert_eq!(code, GlintsError::GLINTS_OK);
    for (k, (a, b)) in out.iter().zip(&want_all).enumerate() {
        assert!(
            (a - b).abs() <= 1e-13 * b.abs().max(1e-300),
            "batch [{k}]: {a} vs {b}"
        );
    }
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_material_release(m) };
}

/// With a custom IOR, no shadowing and no base, `f` is `F(wi·h) D(h) / (4 cos θi cos θo)`
/// with `D` from the P-NDF query and `F` the closed-form conductor Fresnel.
#[test]
fn brdf_is_fresnel_times_pndf_over_the_cosines() {
    use glam::DVec3;
    let desc = GlintsMaterialDesc {
        sigma_r: 0.08,
        fresnel: GlintsFresnel {
            metal: GlintsMetal::Custom as u32,
            eta: [0.2, 1.1, 2.5],
            k: [3.0, 2.0, 0.5],
        },
        shadowing: 0,
        ..Default::default()
    };
    let (m, _, ok) = brdf_material(&desc);
    ok.unwrap();
    let fp = GlintsFootprint {
        center: [3.0, 4.0],
        cov: [1.5, -0.2, 0.8],
        space: 0,
    };
    let (wi, wo) = ([0.3, 0.1, 0.9], [-0.2, 0.05, 0.95]);
    let (i, o) = (
        DVec3::from_array(wi).normalize(),
        DVec3::from_array(wo).normalize(),
    );
    let h = (i + o).normalize();
    let mut d = 0.0;
    // SAFETY: live handle and valid pointers.
    unsafe {
        assert_eq!(
            glints_material_eval_pndf(m, &fp, h.to_array().as_ptr(), &mut d),
            GlintsError::GLINTS_OK
        )
    };
    assert!(d > 0.05, "the query sees the lobe: D = {d}");
    let got = brdf(m, &fp, wi, wo);
    for (c, got) in got.iter().enumerate() {
        let f = glints::bsdf::fresnel_conductor(i.dot(h), desc.fresnel.eta[c], desc.fresnel.k[c]);
        let want = f * d / (4.0 * i.z * o.z);
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "channel {c}: {got} vs {want}"
        );
    }
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_material_release(m) };
}

#[test]
fn bad_brdf_descriptions_and_queries_are_named() {
    let fresnel = |metal, eta, k| GlintsFresnel { metal, eta, k };
    let base = GlintsMaterialDesc::default();
    for (desc, needle) in [
        (
            GlintsMaterialDesc {
                fresnel: fresnel(6, [0.0; 3], [0.0; 3]),
                ..base
            },
            "desc->fresnel.metal = 6 is not a GlintsMetal",
        ),
        (
            GlintsMaterialDesc {
                fresnel: fresnel(100, [1.0, -1.0, 1.0], [1.0; 3]),
                ..base
            },
            "desc->fresnel.eta = [1.0, -1.0, 1.0]",
        ),
        (
            GlintsMaterialDesc {
                fresnel: fresnel(100, [1.0; 3], [f64::NAN, 1.0, 1.0]),
                ..base
            },
            "need finite eta > 0 and k ≥ 0",
        ),
        (
            GlintsMaterialDesc {
                base_albedo: [0.1, -0.1, 0.0],
                ..base
            },
            "desc->base_albedo = [0.1, -0.1, 0.0]",
        ),
        (
            GlintsMaterialDesc {
                tiling: [1.0, 0.0],
                ..base
            },
            "desc->tiling[1] = 0",
        ),
    ] {
        let (m, _, result) = brdf_material(&desc);
        assert!(m.is_null());
        let msg = result.unwrap_err();
        assert!(
            msg.starts_with("glints_material_new: ") && msg.contains(needle),
            "{msg} (wanted {needle:?})"
        );
    }

    let (m, _, ok) = brdf_material(&base);
    ok.unwrap();
    let fp = GlintsFootprint {
        center: [3.0, 4.0],
        cov: [1.0, 0.0, 1.0],
        space: 0,
    };
    let good = [0.0, 0.0, 1.0];
    let mut out = [7.0; 3];
    // SAFETY: live handle; deliberately bad or null arguments.
    unsafe {
        let call = |fp: &GlintsFootprint, wi: &[f64; 3], wo: &[f64; 3], out: &mut [f64; 3]| {
            glints_material_eval_brdf(m, fp, wi.as_ptr(), wo.as_ptr(), out.as_mut_ptr())
        };
        assert_eq!(
            call(&fp, &[0.0; 3], &good, &mut out),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert!(last_message().contains("wi: [0.0, 0.0, 0.0] must be finite and nonzero"));
        assert_eq!(
            call(&fp, &good, &[f64::INFINITY, 0.0, 1.0], &mut out),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert!(last_message().contains("wo: [inf"), "{}", last_message());
        let bad_fp = GlintsFootprint { space: 2, ..fp };
        assert_eq!(
            call(&bad_fp, &good, &good, &mut out),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert!(last_message().contains("footprint: space = 2"));
        assert_eq!(out, [7.0; 3], "outputs untouched on failure");
        assert_eq!(
            glints_material_eval_brdf(m, &fp, good.as_ptr(), good.as_ptr(), null_mut()),
            GlintsError::GLINTS_ERROR_NULL_ARGUMENT
        );
        assert!(last_message().contains("`out_rgb` is null"));

        let queries = [
            GlintsBrdfQuery {
                footprint: fp,
                wi: good,
                wo: good,
            },
            GlintsBrdfQuery {
                footprint: fp,
                wi: good,
                wo: [f64::NAN; 3],
            },
        ];
        let mut outs = [7.0; 6];
        assert_eq!(
            glints_material_eval_brdf_batch(m, queries.as_ptr(), 2, outs.as_mut_ptr()),
            GlintsError::GLINTS_ERROR_INVALID_ARGUMENT
        );
        assert!(
            last_message().contains("queries[1].wo: [NaN"),
            "{}",
            last_message()
        );
        assert_eq!(outs, [7.0; 6], "batch outputs untouched on failure");
        assert_eq!(
            glints_material_eval_brdf_batch(m, null(), 0, null_mut()),
            GlintsError::GLINTS_OK
        );
        glints_material_release(m);
    }
}

/// Hardening: a panic caught by the library must not reach the host's stderr (the default
/// hook prints it). Re-runs the panic test in a child process and reads its stderr.
#[test]
fn caught_panics_print_nothing_to_stderr() {
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "panics_are_caught_reported_and_sent_to_the_callback",
            "a_panic_on_a_render_worker_is_internal",
            "--nocapture",
            "--test-threads=1",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("2 passed"),
        "the child ran both tests: {stdout}"
    );
    assert!(
        !stderr.contains("deliberate test panic") && !stderr.contains("panicked"),
        "the caught panic was printed: {stderr}"
    );
}

/// Hardening: numbers in messages are short, `sigma_r` must be in (0, 1) as documented,
/// `reference_samples` is read (and bounded) only by the reference method.
#[test]
fn material_bounds_are_documented_and_messages_short() {
    let normals = [[0.0f32, 0.0, 1.0]; 16];
    let m = map_from(normals.as_flattened(), 4, 4, 3, 0, None).unwrap();
    let mut desc = GlintsMaterialDesc {
        struct_size: 0,
        method: GlintsMethod::Exact as u32,
        sigma_r: 0.0,
        subdivision: 0,
        kappa_p: 0.0,
        kappa_r: 0.0,
        reference_samples: 0,
        seed: 0,
        fresnel: GlintsFresnel::default(),
        shadowing: 0,
        base_albedo: [0.0; 3],
        tiling: [0.0; 2],
        tolerance: 0.0,
        lod_threshold: 0.0,
        wu25_lod_threshold: 0.0,
        prefilter: 0,
        half_vector: 0,
        uv_transform: [[0.0; 3]; 2],
    };
    // SAFETY: valid out-pointer.
    assert_eq!(
        unsafe { glints_material_desc_default(&mut desc) },
        GlintsError::GLINTS_OK
    );
    let new = |d: &GlintsMaterialDesc| {
        let mut mat = null_mut();
        // SAFETY: live map, valid pointers.
        let code = unsafe { glints_material_new(m, d, &mut mat) };
        if code == GlintsError::GLINTS_OK {
            // SAFETY: the reference just created.
            unsafe { glints_material_release(mat) };
            Ok(())
        } else {
            assert!(mat.is_null());
            Err((code, last_message()))
        }
    };
    // σr in [0, 1): down to 0, the normal field's own density (tests/ndf_zero_roughness.rs
    // checks a sample's density against the density at its direction there).
    for sigma_r in [1e300, 1.0, -1e-300, f64::NAN] {
        let (code, msg) = new(&GlintsMaterialDesc { sigma_r, ..desc }).unwrap_err();
        assert_eq!(code, GlintsError::GLINTS_ERROR_INVALID_ARGUMENT);
        assert!(
            msg.contains("desc->sigma_r = ") && msg.contains("must be in [0, 1)"),
            "{msg}"
        );
        assert!(msg.len() < 120, "{msg}");
    }
    for sigma_r in [0.0, 4.2554e-53, 9.9e-5] {
        let built = new(&GlintsMaterialDesc { sigma_r, ..desc });
        assert!(built.is_ok(), "σr = {sigma_r}: {built:?}");
    }
    let (_, msg) = new(&GlintsMaterialDesc {
        sigma_r: 1e300,
        ..desc
    })
    .unwrap_err();
    assert!(msg.contains("= 1e300 must"), "{msg}");
    // Cut-offs below GLINTS_MIN_KAPPA: fuzz/capi_sequence found a yan14 BRDF sample at
    // kappa_r = 1e-229 whose own pdf, re-evaluated at the renormalised direction, was 0.
    for kappa in [
        0.0,
        1.4365985405121096e-229,
        0.999,
        -1.0,
        f64::NAN,
        f64::INFINITY,
    ] {
        for (d, name) in [
            (
                GlintsMaterialDesc {
                    kappa_p: kappa,
                    ..desc
                },
                "kappa_p",
            ),
            (
                GlintsMaterialDesc {
                    kappa_r: kappa,
                    ..desc
                },
                "kappa_r",
            ),
        ] {
            let (code, msg) = new(&d).unwrap_err();
            assert_eq!(code, GlintsError::GLINTS_ERROR_INVALID_ARGUMENT);
            assert!(
                msg.contains(&format!("desc->{name} = ")) && msg.contains("must be finite and ≥ 1"),
                "{msg}"
            );
        }
    }
    for kappa in [GLINTS_MIN_KAPPA, 3.0, GLINTS_MAX_KAPPA, 1e300] {
        new(&GlintsMaterialDesc {
            method: GlintsMethod::Yan14 as u32,
            kappa_p: kappa,
            kappa_r: kappa,
            ..desc
        })
        .unwrap();
    }
    new(&GlintsMaterialDesc {
        sigma_r: 0.5,
        ..desc
    })
    .unwrap();
    // Non-reference methods ignore reference_samples, whatever its value.
    for method in [
        GlintsMethod::Exact,
        GlintsMethod::Smooth,
        GlintsMethod::Auto,
    ] {
        for reference_samples in [0, u64::MAX] {
            new(&GlintsMaterialDesc {
                method: method as u32,
                reference_samples,
                ..desc
            })
            .unwrap_or_else(|e| panic!("{method:?} {reference_samples}: {e:?}"));
        }
    }
    for reference_samples in [0, u64::MAX, GLINTS_MAX_REFERENCE_SAMPLES + 1] {
        let (code, msg) = new(&GlintsMaterialDesc {
            method: GlintsMethod::Reference as u32,
            reference_samples,
            ..desc
        })
        .unwrap_err();
        assert_eq!(code, GlintsError::GLINTS_ERROR_INVALID_ARGUMENT);
        assert!(
            msg.contains(&format!(
                "desc->reference_samples = {reference_samples} must be in 1..=100000000"
            )),
            "{msg}"
        );
    }
    new(&GlintsMaterialDesc {
        method: GlintsMethod::Reference as u32,
        reference_samples: GLINTS_MAX_REFERENCE_SAMPLES,
        ..desc
    })
    .unwrap();
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_normal_map_release(m) };
}

/// Hardening: "any nonzero length" holds for half vectors and directions of length 1e-200
/// and 1e200 (their squared length under- or overflows): the same values as unit length.
#[test]
fn half_vectors_and_directions_of_extreme_length_are_normalised() {
    let (w, h, sr) = (16usize, 16usize, 0.05);
    let m = probe_material(w, h, sr);
    let fp = GlintsFootprint {
        center: [5.5, 6.25],
        cov: [4.0, 1.0, 2.0],
        space: GlintsSpace::Texels as u32,
    };
    let dir = [0.3, -0.4, 2.0];
    let pndf = |v: [f64; 3]| {
        let mut d = f64::NAN;
        // SAFETY: live handle and valid pointers.
        let code = unsafe { glints_material_eval_pndf(m, &fp, v.as_ptr(), &mut d) };
        assert_eq!(code, GlintsError::GLINTS_OK, "{v:?}: {}", last_message());
        d
    };
    let want = pndf(dir);
    assert!(want > 0.0);
    for scale in [1e-200, 1e200, 1e-300, 1e300] {
        let got = pndf(dir.map(|x| x * scale));
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "scale {scale}: {got} vs {want}"
        );
    }
    let mut d = 7.0;
    // SAFETY: live handle and valid pointers.
    let code = unsafe { glints_material_eval_pndf(m, &fp, [0.0; 3].as_ptr(), &mut d) };
    assert_eq!(code, GlintsError::GLINTS_ERROR_INVALID_ARGUMENT);
    assert_eq!(d, 7.0);
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_material_release(m) };
}

/// A panic on one of a render's worker threads (not the caller's) is caught, reported as
/// INTERNAL, and (see `caught_panics_print_nothing_to_stderr`) not printed.
#[test]
fn a_panic_on_a_render_worker_is_internal() {
    let mat = material_with(Arc::new(Panics), 4, 4, 0.1);
    let mut scene = null_mut();
    let mut id = 0;
    let pos = [
        -1.0f32, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0, 1.0, 0.0, -1.0, 1.0, 0.0,
    ];
    let uv = [0.0f32, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let idx = [0u32, 1, 2, 0, 2, 3];
    let mut settings = GlintsRenderSettings::default();
    let mut rgb = vec![-1.0f32; 16 * 16 * 3];
    // SAFETY: live handles and arrays of the documented sizes.
    unsafe {
        assert_eq!(glints_scene_new(&mut scene), GlintsError::GLINTS_OK);
        assert_eq!(
            glints_scene_add_glint_material(scene, mat, &mut id),
            GlintsError::GLINTS_OK
        );
        assert_eq!(
            glints_scene_add_mesh(
                scene,
                pos.as_ptr(),
                4,
                uv.as_ptr(),
                null(),
                idx.as_ptr(),
                2,
                id
            ),
            GlintsError::GLINTS_OK,
            "{}",
            last_message()
        );
        let light = [0.0, 0.0, 1.0];
        assert_eq!(
            glints_scene_add_directional_light(scene, light.as_ptr(), [1.0; 3].as_ptr(), 0.0),
            GlintsError::GLINTS_OK
        );
        assert_eq!(
            glints_scene_set_camera(
                scene,
                [0.0, 0.0, 3.0].as_ptr(),
                [0.0; 3].as_ptr(),
                [0.0, 1.0, 0.0].as_ptr(),
                40.0
            ),
            GlintsError::GLINTS_OK
        );
        assert_eq!(
            glints_render_settings_default(&mut settings),
            GlintsError::GLINTS_OK
        );
        settings.width = 16;
        settings.height = 16;
        settings.threads = 2;
        let code = glints_scene_render(scene, &settings, rgb.as_mut_ptr(), None, null_mut());
        assert_eq!(
            code,
            GlintsError::GLINTS_ERROR_INTERNAL,
            "{}",
            last_message()
        );
        assert!(
            last_message().contains("deliberate test panic"),
            "{}",
            last_message()
        );
        assert!(rgb.iter().all(|v| *v == -1.0));
        glints_scene_release(scene);
        glints_material_release(mat);
    }
}

/// Grazing directions whose cosines' product underflows (z = 1e-300 after normalising) gave
/// `GLINTS_OK` with a NaN BRDF (found by fuzz/capi_sequence); now finite and ≥ 0, for the
/// glint and the smooth conductor's shared formula, with and without shadowing.
#[test]
fn grazing_brdf_is_finite() {
    let normals = [[0.0f32, 0.0, 1.0]; 16];
    let m = map_from(normals.as_flattened(), 4, 4, 3, 0, None).unwrap();
    let fp = GlintsFootprint {
        center: [2.0, 2.0],
        cov: [1.0, 0.0, 1.0],
        space: GlintsSpace::Texels as u32,
    };
    for shadowing in [0, 1] {
        let mut desc = GlintsMaterialDesc::default();
        // SAFETY: valid pointers throughout.
        unsafe {
            assert_eq!(
                glints_material_desc_default(&mut desc),
                GlintsError::GLINTS_OK
            );
            desc.shadowing = shadowing;
            let mut mat = null_mut();
            assert_eq!(
                glints_material_new(m, &desc, &mut mat),
                GlintsError::GLINTS_OK
            );
            for (wi, wo) in [
                ([1.0, 0.0, 1e-300], [1.0, 0.0, 1e-300]),
                ([1.0, 0.0, 1e-300], [-1.0, 0.0, 1e-300]),
                ([0.0, 1.0, 1e-200], [0.3, 0.0, 1.0]),
            ] {
                let mut rgb = [-1.0; 3];
                let code =
                    glints_material_eval_brdf(mat, &fp, wi.as_ptr(), wo.as_ptr(), rgb.as_mut_ptr());
                assert_eq!(code, GlintsError::GLINTS_OK, "{}", last_message());
                assert!(
                    rgb.iter().all(|v| v.is_finite() && *v >= 0.0),
                    "{rgb:?} for {wi:?} {wo:?}, shadowing {shadowing}"
                );
            }
            glints_material_release(mat);
        }
    }
    // SAFETY: the map handle from map_from.
    unsafe { glints_normal_map_release(m) };
}

/// Materials made from one map handle share what their methods derive from the map (the
/// position–normal index, the moment pyramid, the normal bounds): ten `auto` materials hold
/// as many derived structures as one, and they outlive no material.
#[test]
fn materials_on_one_map_handle_share_its_derived_structures() {
    let (w, h) = (48u32, 40u32);
    let data: Vec<f32> = glints::ndf::procedural::generate_normals(
        glints::ndf::procedural::SurfaceKind::Bumps,
        w as usize,
        h as usize,
        3,
    )
    .into_iter()
    .flatten()
    .collect();
    let desc = {
        let mut d = GlintsNormalMapDesc::default();
        // SAFETY: a valid out-pointer.
        unsafe { glints_normal_map_desc_default(&mut d) };
        d.encoding = GlintsEncoding::Signed as u32;
        d
    };
    let map = map_from(&data, w, h, 3, 0, Some(desc)).unwrap();
    // SAFETY: `map` is a live handle owned by this test.
    let rust_map = unsafe { &*map }.normal_map().clone();
    assert_eq!(rust_map.derived_count(), 0);
    let fp = GlintsFootprint {
        center: [20.3, 11.8],
        cov: [9.0, 1.0, 4.0],
        space: GlintsSpace::Texels as u32,
    };
    let h3 = [0.05, -0.02, 1.0];
    let mut materials = Vec::new();
    let mut counts = Vec::new();
    for _ in 0..10 {
        let mut d = GlintsMaterialDesc::default();
        let mut m = null_mut();
        // SAFETY: valid pointers; `map` is live.
        unsafe {
            glints_material_desc_default(&mut d);
            assert_eq!(glints_material_new(map, &d, &mut m), GlintsError::GLINTS_OK);
            let mut v = -1.0;
            assert_eq!(
                glints_material_eval_pndf(m, &fp, h3.as_ptr(), &mut v),
                GlintsError::GLINTS_OK
            );
            assert!(v > 0.0);
        }
        materials.push(m);
        counts.push(rust_map.derived_count());
    }
    assert!(
        counts[0] >= 2,
        "auto derives an index and pyramids: {counts:?}"
    );
    assert!(
        counts.iter().all(|&c| c == counts[0]),
        "not shared: {counts:?}"
    );
    for m in materials {
        // SAFETY: releasing the references this test owns.
        unsafe { glints_material_release(m) };
    }
    assert_eq!(
        rust_map.derived_count(),
        0,
        "a structure outlived its materials"
    );
    // A second handle over the same data is another map: its materials derive their own.
    let other = map_from(&data, w, h, 3, 0, Some(desc)).unwrap();
    // SAFETY: both handles are live and owned by this test.
    unsafe {
        assert!(!Arc::ptr_eq((*other).normal_map(), (*map).normal_map()));
        glints_normal_map_release(other);
        glints_normal_map_release(map);
    }
}
