//! The cost of every C API material query, per call, on one thread: P-NDF queries made
//! (counted by an evaluator wrapped around the material's own) and the time per call.
//! The material is `c_examples/path_tracer.c`'s (its 64² map, the auto method, σr = 0.02,
//! aluminium with a 0.1 Lambert base), the footprint about a texel wide, `wo` 40° from the
//! normal, and the directions those a BRDF sample draws (where `D` is large, as under an
//! environment). Information, not a test: `cargo bench --bench capi_calls` (about a
//! minute). Table: `docs/c-api.md`.

use glints::capi::*;
use glints::ndf::rng::Pcg32;
use glints::ndf::{PndfEvaluator, PndfQuery};
use std::ptr::{null, null_mut};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Inputs per timed pass, and batch length of the `_batch` and `_points` calls.
const INPUTS: usize = 2000;
const BATCH: usize = 8;

/// Counts the queries that reach `inner`.
struct Counting {
    inner: Arc<dyn PndfEvaluator>,
    queries: AtomicU64,
}

impl PndfEvaluator for Counting {
    fn name(&self) -> &'static str {
        "counting"
    }
    fn memory_bytes(&self) -> usize {
        self.inner.memory_bytes()
    }
    fn eval(&self, q: &PndfQuery) -> f64 {
        self.queries.fetch_add(1, Ordering::Relaxed);
        self.inner.eval(q)
    }
    fn eval_many(
        &self,
        footprint: &glints::ndf::Footprint,
        sigma_r: f64,
        points: &[glam::DVec2],
        out: &mut [f64],
    ) {
        self.queries
            .fetch_add(points.len() as u64, Ordering::Relaxed);
        self.inner.eval_many(footprint, sigma_r, points, out)
    }
}

fn check(code: GlintsError) {
    assert_eq!(code, GlintsError::GLINTS_OK);
}

/// The path tracer example's material, its evaluator wrapped to count queries.
fn material() -> (*mut GlintsMaterial, Arc<Counting>) {
    let normals: Vec<f32> = (0..64 * 64)
        .flat_map(|k| {
            let (i, j) = (k % 64, k / 64);
            let a = ((i * 37 + j * 11) % 64) as f64 / 63.0 - 0.5;
            let b = ((i * 13 + j * 29) % 64) as f64 / 63.0 - 0.5;
            [(0.4 * a) as f32, (0.4 * b) as f32, 1.0]
        })
        .collect();
    let mut map = null_mut();
    let desc = GlintsMaterialDesc {
        sigma_r: 0.02,
        base_albedo: [0.1; 3],
        ..Default::default()
    };
    let mut mat = null_mut();
    // SAFETY: 64·64 packed RGB normals; valid descriptors and out-pointers.
    unsafe {
        check(glints_normal_map_new_from_buffer(
            normals.as_ptr(),
            64,
            64,
            3,
            0,
            null(),
            &mut map,
        ));
        check(glints_material_new(map, &desc, &mut mat));
        glints_normal_map_release(map);
    }
    // SAFETY: a live handle points to its material.
    let mut conductor = unsafe { &*mat }.conductor().clone();
    let counting = Arc::new(Counting {
        inner: conductor.evaluator.clone(),
        queries: AtomicU64::new(0),
    });
    conductor.evaluator = counting.clone();
    // SAFETY: releasing our reference to the uncounted material.
    unsafe { glints_material_release(mat) };
    let counted = GlintsMaterial::new(conductor).unwrap().into_handle();
    (counted, counting)
}

/// Runs `call(i)` for every input `i` until at least 0.3 s have passed; the time and the
/// P-NDF queries per call.
fn time(counting: &Counting, mut call: impl FnMut(usize)) -> (f64, f64) {
    let before = counting.queries.load(Ordering::Relaxed);
    let start = Instant::now();
    let mut calls = 0usize;
    while calls == 0 || start.elapsed().as_secs_f64() < 0.3 {
        for i in 0..INPUTS {
            call(i);
        }
        calls += INPUTS;
    }
    let seconds = start.elapsed().as_secs_f64();
    let queries = counting.queries.load(Ordering::Relaxed) - before;
    (seconds / calls as f64, queries as f64 / calls as f64)
}

fn main() {
    let (m, counting) = material();
    let fp = GlintsFootprint {
        center: [31.3, 20.7],
        cov: [0.5, 0.1, 0.6],
        space: GlintsSpace::Texels as u32,
    };
    let wo = {
        let (s, c) = 40f64.to_radians().sin_cos();
        [s, 0.0, c]
    };
    // Inputs: the host's uniforms, and the valid directions they draw with their half
    // vectors.
    let mut rng = Pcg32::new(1, 2);
    let mut us = Vec::new();
    let (mut wis, mut hs) = (Vec::new(), Vec::new());
    while wis.len() < INPUTS {
        let u: [f64; GLINTS_BRDF_SAMPLE_DIMENSIONS] = std::array::from_fn(|_| rng.next_f64());
        let mut s = GlintsBrdfSample::default();
        // SAFETY: live handle, valid pointers.
        check(unsafe { glints_material_sample_brdf(m, &fp, wo.as_ptr(), u.as_ptr(), &mut s) });
        us.push(u);
        if s.valid == 1 && s.lobe == GlintsLobe::Specular as u32 {
            wis.push(s.wi);
            let h: Vec<f64> = (0..3).map(|c| s.wi[c] + wo[c]).collect();
            hs.push([h[0], h[1], h[2]]);
        }
    }
    let sample_queries: Vec<GlintsBrdfSampleQuery> = us
        .iter()
        .map(|u| GlintsBrdfSampleQuery {
            footprint: fp,
            wo,
            u: *u,
        })
        .collect();
    let brdf_queries: Vec<GlintsBrdfQuery> = wis
        .iter()
        .map(|wi| GlintsBrdfQuery {
            footprint: fp,
            wi: *wi,
            wo,
        })
        .collect();
    let pndf_queries: Vec<GlintsPndfQuery> = hs
        .iter()
        .map(|h| GlintsPndfQuery {
            footprint: fp,
            half_vector: *h,
        })
        .collect();
    let points: Vec<[f64; 2]> = hs
        .iter()
        .map(|h| {
            let l = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
            [h[0] / l, h[1] / l]
        })
        .collect();
    let (mut d, mut out) = (0.0, [0.0f64; 4 * BATCH]);
    let mut samples = [GlintsBrdfSample::default(); BATCH];
    let chunk = |i: usize| (i / BATCH * BATCH).min(INPUTS - BATCH);
    // SAFETY (every call below): a live handle and pointers valid for the lengths given.
    let rows: Vec<(&str, (f64, f64))> = vec![
        (
            "glints_material_eval_pndf",
            time(&counting, |i| unsafe {
                check(glints_material_eval_pndf(m, &fp, hs[i].as_ptr(), &mut d));
            }),
        ),
        (
            "glints_material_eval_pndf_batch (8)",
            time(&counting, |i| unsafe {
                let c = chunk(i);
                check(glints_material_eval_pndf_batch(
                    m,
                    pndf_queries[c..].as_ptr(),
                    BATCH,
                    out.as_mut_ptr(),
                ));
            }),
        ),
        (
            "glints_material_eval_pndf_points (8)",
            time(&counting, |i| unsafe {
                let c = chunk(i);
                check(glints_material_eval_pndf_points(
                    m,
                    &fp,
                    points[c..].as_ptr().cast(),
                    BATCH,
                    out.as_mut_ptr(),
                ));
            }),
        ),
        (
            "glints_material_eval_brdf",
            time(&counting, |i| unsafe {
                check(glints_material_eval_brdf(
                    m,
                    &fp,
                    wis[i].as_ptr(),
                    wo.as_ptr(),
                    out.as_mut_ptr(),
                ));
            }),
        ),
        (
            "glints_material_eval_brdf_batch (8)",
            time(&counting, |i| unsafe {
                let c = chunk(i);
                check(glints_material_eval_brdf_batch(
                    m,
                    brdf_queries[c..].as_ptr(),
                    BATCH,
                    out.as_mut_ptr(),
                ));
            }),
        ),
        (
            "glints_material_sample_brdf",
            time(&counting, |i| unsafe {
                check(glints_material_sample_brdf(
                    m,
                    &fp,
                    wo.as_ptr(),
                    us[i].as_ptr(),
                    &mut samples[0],
                ));
            }),
        ),
        (
            "glints_material_sample_brdf_batch (8)",
            time(&counting, |i| unsafe {
                let c = chunk(i);
                check(glints_material_sample_brdf_batch(
                    m,
                    sample_queries[c..].as_ptr(),
                    BATCH,
                    samples.as_mut_ptr(),
                ));
            }),
        ),
        (
            "glints_material_sample_brdf_without_pdf",
            time(&counting, |i| unsafe {
                check(glints_material_sample_brdf_without_pdf(
                    m,
                    &fp,
                    wo.as_ptr(),
                    us[i].as_ptr(),
                    &mut samples[0],
                ));
            }),
        ),
        (
            "glints_material_pdf_brdf",
            time(&counting, |i| unsafe {
                check(glints_material_pdf_brdf(
                    m,
                    &fp,
                    wis[i].as_ptr(),
                    wo.as_ptr(),
                    &mut d,
                ));
            }),
        ),
        (
            "glints_material_pdf_brdf_batch (8)",
            time(&counting, |i| unsafe {
                let c = chunk(i);
                check(glints_material_pdf_brdf_batch(
                    m,
                    brdf_queries[c..].as_ptr(),
                    BATCH,
                    out.as_mut_ptr(),
                ));
            }),
        ),
        (
            "glints_material_eval_brdf_pdf_batch (8)",
            time(&counting, |i| unsafe {
                let c = chunk(i);
                let (rgb, pdfs) = out.split_at_mut(3 * BATCH);
                check(glints_material_eval_brdf_pdf_batch(
                    m,
                    brdf_queries[c..].as_ptr(),
                    BATCH,
                    rgb.as_mut_ptr(),
                    pdfs.as_mut_ptr(),
                ));
            }),
        ),
        (
            "glints_material_albedo",
            time(&counting, |_| unsafe {
                check(glints_material_albedo(
                    m,
                    &fp,
                    wo.as_ptr(),
                    out.as_mut_ptr(),
                ));
            }),
        ),
    ];
    println!("| call | P-NDF queries per call | µs per call |");
    println!("|---|---|---|");
    for (name, (seconds, queries)) in rows {
        println!("| `{name}` | {queries:.2} | {:.2} |", seconds * 1e6);
    }
    // SAFETY: releasing the reference this program owns.
    unsafe { glints_material_release(m) };
}
