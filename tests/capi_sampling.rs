//! The C API's BRDF sampling calls (`glints_material_sample_brdf[_batch]`,
//! `glints_material_sample_brdf_without_pdf[_batch]`, `glints_material_pdf_brdf[_batch]`,
//! `glints_material_albedo`) against the Rust sampler
//! they wrap, the albedo against the mean sample weight, every bad argument named;
//! `glints_material_eval_brdf_pdf_batch[_turning]` against the eval and pdf calls it
//! combines (bit for bit, one P-NDF query instead of two); and `glints_scene_render`'s
//! integrator choice under `glints_scene_add_constant_environment`.

use glam::{DMat2, DVec2, DVec3};
use glints::bsdf::{HostUniforms, Lobe, Material, NdfLookup, BRDF_SAMPLE_DIMENSIONS};
use glints::capi::*;
use glints::ndf::rng::Pcg32;
use glints::ndf::Footprint;
use std::ptr::{null, null_mut};

mod capi_support;
use capi_support::{bumps_material, last_message, ok};

type Uniforms = [f64; BRDF_SAMPLE_DIMENSIONS];

/// A host's sampler: the uniforms of sample `i`.
type Sampler = Box<dyn FnMut(usize) -> Uniforms>;

/// A C glint material over 24×20 bumps (auto method, σr = 0.05, aluminium, shadowing) with
/// a Lambert base of albedo `base`, and the Rust material it holds.
fn material(base: f64) -> (*mut GlintsMaterial, Material) {
    bumps_material(&GlintsMaterialDesc {
        sigma_r: 0.05,
        base_albedo: [base; 3],
        ..Default::default()
    })
}

const FOOTPRINT: GlintsFootprint = GlintsFootprint {
    center: [7.3, 9.1],
    cov: [2.0, 0.3, 1.5],
    space: GlintsSpace::Texels as u32,
};

fn lookup() -> NdfLookup {
    NdfLookup::Pndf(
        Footprint::new(
            DVec2::new(7.3, 9.1),
            DMat2::from_cols(DVec2::new(2.0, 0.3), DVec2::new(0.3, 1.5)),
        )
        .unwrap(),
    )
}

/// The viewer direction at `theta` degrees from the normal, azimuth 20°.
fn wo_at(theta: f64) -> [f64; 3] {
    let (t, p) = (theta.to_radians(), 20f64.to_radians());
    [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]
}

fn uniforms(rng: &mut Pcg32) -> Uniforms {
    std::array::from_fn(|_| rng.next_f64())
}

fn sample(m: *const GlintsMaterial, wo: [f64; 3], u: &Uniforms) -> GlintsBrdfSample {
    let mut s = GlintsBrdfSample::default();
    // SAFETY: live handle, valid pointers of the documented lengths.
    ok(unsafe { glints_material_sample_brdf(m, &FOOTPRINT, wo.as_ptr(), u.as_ptr(), &mut s) });
    s
}

fn pdf(m: *const GlintsMaterial, wi: [f64; 3], wo: [f64; 3]) -> f64 {
    let mut p = f64::NAN;
    // SAFETY: as above.
    ok(unsafe { glints_material_pdf_brdf(m, &FOOTPRINT, wi.as_ptr(), wo.as_ptr(), &mut p) });
    p
}

fn albedo(m: *const GlintsMaterial, wo: [f64; 3]) -> [f64; 3] {
    let mut a = [f64::NAN; 3];
    // SAFETY: as above.
    ok(unsafe { glints_material_albedo(m, &FOOTPRINT, wo.as_ptr(), a.as_mut_ptr()) });
    a
}

#[test]
fn samples_are_the_rust_samplers_for_the_hosts_uniforms() {
    let (m, rust) = material(0.2);
    let lookup = lookup();
    let mut rng = Pcg32::new(3, 1);
    let (mut lobes, mut lost) = ([0usize; 2], 0usize);
    let mut batch = Vec::new();
    for theta in [30.0, 80.0] {
        let wo = wo_at(theta);
        for _ in 0..400 {
            let u = uniforms(&mut rng);
            let s = sample(m, wo, &u);
            let mut q = 0;
            // glints normalises wo as the C API does: divided by its largest component.
            let wo_unit = DVec3::from_array(wo) / DVec3::from_array(wo).abs().max_element();
            let want = rust.sample(
                wo_unit.normalize(),
                Some(&lookup),
                &mut HostUniforms::new(u),
                &mut q,
            );
            match want {
                Some(w) => {
                    assert_eq!(s.valid, 1);
                    // The same direction; pdf and weight re-evaluated at its renormalised
                    // copy (as glints_material_pdf_brdf sees it): equal to rounding.
                    assert_eq!(s.wi, w.wi.to_array());
                    assert!(
                        (s.pdf - w.pdf).abs() <= 1e-12 * w.pdf,
                        "{} vs {}",
                        s.pdf,
                        w.pdf
                    );
                    for (a, b) in s.weight.iter().zip(w.weight.to_array()) {
                        assert!(
                            (a - b).abs() <= 1e-12 * b.abs(),
                            "{:?} vs {:?}",
                            s.weight,
                            w.weight
                        );
                    }
                    let lobe = match w.lobe {
                        Lobe::Specular => GlintsLobe::Specular,
                        Lobe::Diffuse => GlintsLobe::Diffuse,
                    };
                    assert_eq!(s.lobe, lobe as u32);
                    lobes[s.lobe as usize] += 1;
                    // pdf_brdf is the density the sample reports (MIS-consistent), bit for
                    // bit, and the weight is eval_brdf · cos θi / pdf, to rounding (1e-9
                    // relative).
                    let p = pdf(m, s.wi, wo);
                    assert_eq!(p, s.pdf);
                    let mut f = [0.0; 3];
                    // SAFETY: live handle, valid pointers.
                    ok(unsafe {
                        glints_material_eval_brdf(
                            m,
                            &FOOTPRINT,
                            s.wi.as_ptr(),
                            wo.as_ptr(),
                            f.as_mut_ptr(),
                        )
                    });
                    for c in 0..3 {
                        let want = f[c] * s.wi[2] / s.pdf;
                        assert!((s.weight[c] - want).abs() <= 1e-9 * want, "{s:?} {f:?}");
                    }
                }
                None => {
                    assert_eq!(s, GlintsBrdfSample::default(), "a lost sample is all zero");
                    lost += 1;
                }
            }
            batch.push((
                GlintsBrdfSampleQuery {
                    footprint: FOOTPRINT,
                    wo,
                    u,
                },
                s,
            ));
        }
    }
    assert!(lobes[0] > 100 && lobes[1] > 50, "lobes {lobes:?}");
    assert!(lost > 0, "no lost sample at 80°");
    // Batches equal the single calls.
    let queries: Vec<_> = batch.iter().map(|b| b.0).collect();
    let mut out = vec![
        GlintsBrdfSample {
            valid: 7,
            ..Default::default()
        };
        queries.len()
    ];
    // SAFETY: `queries` and `out` hold `len` elements.
    ok(unsafe {
        glints_material_sample_brdf_batch(m, queries.as_ptr(), queries.len(), out.as_mut_ptr())
    });
    assert!(out.iter().zip(&batch).all(|(o, b)| *o == b.1));
    let pdf_queries: Vec<GlintsBrdfQuery> = batch
        .iter()
        .filter(|b| b.1.valid == 1)
        .map(|b| GlintsBrdfQuery {
            footprint: FOOTPRINT,
            wi: b.1.wi,
            wo: b.0.wo,
        })
        .collect();
    let mut pdfs = vec![f64::NAN; pdf_queries.len()];
    // SAFETY: as above.
    ok(unsafe {
        glints_material_pdf_brdf_batch(
            m,
            pdf_queries.as_ptr(),
            pdf_queries.len(),
            pdfs.as_mut_ptr(),
        )
    });
    for (q, p) in pdf_queries.iter().zip(&pdfs) {
        assert_eq!(*p, pdf(m, q.wi, q.wo));
    }
    // The same u gives the same sample; other u another (the comparison is not vacuous).
    let u = [0.9, 0.3, 0.6, 0.2, 0.7];
    assert_eq!(sample(m, wo_at(30.0), &u), sample(m, wo_at(30.0), &u));
    assert_ne!(
        sample(m, wo_at(30.0), &u).wi,
        sample(m, wo_at(30.0), &[0.9, 0.6, 0.3, 0.2, 0.7]).wi
    );
    // Below the horizon: lost, density 0.
    assert_eq!(sample(m, [0.3, 0.0, -0.5], &u), GlintsBrdfSample::default());
    assert_eq!(pdf(m, [0.3, 0.0, -0.5], wo_at(30.0)), 0.0);
    assert_eq!(albedo(m, [0.3, 0.0, -0.5]), [0.0; 3]);
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_material_release(m) };
}

#[test]
fn albedo_is_the_mean_sample_weight_for_random_and_qmc_uniforms() {
    let (m, rust) = material(0.1);
    let (bare, _) = material(0.0);
    let wo = wo_at(40.0);
    let a = albedo(m, wo);
    let wo_unit = DVec3::from_array(wo) / DVec3::from_array(wo).abs().max_element();
    let want = rust.albedo(wo_unit.normalize(), Some(&lookup()));
    assert_eq!(a, want.to_array());
    // The base adds its albedo (the specular part needs no D, so it is the same rule).
    let a_bare = albedo(bare, wo);
    for c in 0..3 {
        assert!((a[c] - a_bare[c] - 0.1).abs() < 1e-12, "{a:?} {a_bare:?}");
        assert!((0.5..1.1).contains(&a[c]), "{a:?}");
    }
    // Mean weight over n samples (lost ones count 0): a host's pseudo-random uniforms and
    // its QMC points (a Kronecker sequence, plastic-number-like irrational steps) both
    // agree with the albedo within 4 standard errors + 2e-3. Negative control: the bare
    // material's albedo (0.1 lower) is rejected by the same bound.
    let n = 3000;
    let mut rng = Pcg32::new(9, 4);
    let steps = [0.7548776662, 0.5698402910, 0.4342718317, 0.3357, 0.2615];
    let sources: [(&str, Sampler); 2] = [
        ("pcg32", Box::new(move |_| uniforms(&mut rng))),
        (
            "kronecker",
            Box::new(move |i| std::array::from_fn(|d| ((i as f64 + 0.5) * steps[d]).fract())),
        ),
    ];
    for (name, mut source) in sources {
        let (mut sum, mut sum2) = (DVec3::ZERO, DVec3::ZERO);
        for i in 0..n {
            let s = sample(m, wo, &source(i));
            let w = DVec3::from_array(s.weight);
            sum += w;
            sum2 += w * w;
        }
        let mean = sum / n as f64;
        let var = ((sum2 / n as f64 - mean * mean) / n as f64).max(DVec3::ZERO);
        let se = DVec3::new(var.x.sqrt(), var.y.sqrt(), var.z.sqrt());
        for c in 0..3 {
            let bound = 4.0 * se[c] + 2e-3;
            assert!(
                (mean[c] - a[c]).abs() < bound,
                "{name}: mean {mean} vs albedo {a:?} (±{bound})"
            );
            assert!(
                (mean[c] - a_bare[c]).abs() > bound,
                "{name}: the control passed"
            );
        }
    }
    // SAFETY: releasing the references this test owns.
    unsafe {
        glints_material_release(m);
        glints_material_release(bare);
    }
}

#[test]
fn bad_sampling_arguments_are_named_and_outputs_untouched() {
    let (m, _) = material(0.1);
    let wo = wo_at(30.0);
    let good: Uniforms = [0.5; 5];
    let fail = |code: GlintsError, want: GlintsError, needle: &str| {
        assert_eq!(code, want, "{}", last_message());
        let msg = last_message();
        assert!(msg.contains(needle), "{needle:?} not in {msg:?}");
    };
    let invalid = GlintsError::GLINTS_ERROR_INVALID_ARGUMENT;
    let null_arg = GlintsError::GLINTS_ERROR_NULL_ARGUMENT;
    let mut s = GlintsBrdfSample {
        valid: 7,
        ..Default::default()
    };
    // SAFETY (every call below): null or valid pointers of the documented lengths.
    unsafe {
        for (i, bad) in [(2, 1.0), (0, -1e-300), (4, f64::NAN), (1, f64::INFINITY)] {
            let mut u = good;
            u[i] = bad;
            fail(
                glints_material_sample_brdf(m, &FOOTPRINT, wo.as_ptr(), u.as_ptr(), &mut s),
                invalid,
                &format!("u[{i}]"),
            );
        }
        fail(
            glints_material_sample_brdf(null(), &FOOTPRINT, wo.as_ptr(), good.as_ptr(), &mut s),
            null_arg,
            "material",
        );
        fail(
            glints_material_sample_brdf(m, null(), wo.as_ptr(), good.as_ptr(), &mut s),
            null_arg,
            "footprint",
        );
        fail(
            glints_material_sample_brdf(m, &FOOTPRINT, null(), good.as_ptr(), &mut s),
            null_arg,
            "wo",
        );
        fail(
            glints_material_sample_brdf(m, &FOOTPRINT, wo.as_ptr(), null(), &mut s),
            null_arg,
            "`u`",
        );
        fail(
            glints_material_sample_brdf(m, &FOOTPRINT, wo.as_ptr(), good.as_ptr(), null_mut()),
            null_arg,
            "out_sample",
        );
        fail(
            glints_material_sample_brdf(m, &FOOTPRINT, [0.0; 3].as_ptr(), good.as_ptr(), &mut s),
            invalid,
            "wo",
        );
        let bad_fp = GlintsFootprint {
            cov: [1.0, 2.0, 1.0],
            ..FOOTPRINT
        };
        fail(
            glints_material_sample_brdf(m, &bad_fp, wo.as_ptr(), good.as_ptr(), &mut s),
            invalid,
            "footprint",
        );
        assert_eq!(s.valid, 7, "out_sample written on failure");

        let mut p = -1.0;
        fail(
            glints_material_pdf_brdf(
                m,
                &FOOTPRINT,
                [f64::NAN, 0.0, 1.0].as_ptr(),
                wo.as_ptr(),
                &mut p,
            ),
            invalid,
            "wi",
        );
        fail(
            glints_material_pdf_brdf(m, &FOOTPRINT, wo.as_ptr(), wo.as_ptr(), null_mut()),
            null_arg,
            "out_pdf",
        );
        assert_eq!(p, -1.0);
        let mut a = [-1.0; 3];
        fail(
            glints_material_albedo(m, &FOOTPRINT, wo.as_ptr(), null_mut()),
            null_arg,
            "out_rgb",
        );
        fail(
            glints_material_albedo(
                m,
                &FOOTPRINT,
                [0.0, 0.0, f64::INFINITY].as_ptr(),
                a.as_mut_ptr(),
            ),
            invalid,
            "wo",
        );
        assert_eq!(a, [-1.0; 3]);

        // Batches: every query validated first, the first bad index named.
        let q = GlintsBrdfSampleQuery {
            footprint: FOOTPRINT,
            wo,
            u: good,
        };
        let mut queries = [q; 3];
        queries[1].u[3] = 2.0;
        queries[2].wo = [0.0; 3];
        let mut out = [s; 3];
        fail(
            glints_material_sample_brdf_batch(m, queries.as_ptr(), 3, out.as_mut_ptr()),
            invalid,
            "queries[1].u[3]",
        );
        assert!(
            out.iter().all(|o| o.valid == 7),
            "out_samples written on failure"
        );
        fail(
            glints_material_sample_brdf_batch(m, null(), 1, out.as_mut_ptr()),
            null_arg,
            "queries",
        );
        ok(glints_material_sample_brdf_batch(m, null(), 0, null_mut()));
        fail(
            glints_material_sample_brdf_batch(m, queries.as_ptr(), usize::MAX, out.as_mut_ptr()),
            invalid,
            "queries",
        );
        // The batch without pdf checks as the batch with it.
        fail(
            glints_material_sample_brdf_without_pdf_batch(m, queries.as_ptr(), 3, out.as_mut_ptr()),
            invalid,
            "queries[1].u[3]",
        );
        assert!(out.iter().all(|o| o.valid == 7), "written on failure");
        fail(
            glints_material_sample_brdf_without_pdf_batch(
                null(),
                queries.as_ptr(),
                1,
                out.as_mut_ptr(),
            ),
            null_arg,
            "material",
        );
        fail(
            glints_material_sample_brdf_without_pdf_batch(m, queries.as_ptr(), 1, null_mut()),
            null_arg,
            "out_samples",
        );
        ok(glints_material_sample_brdf_without_pdf_batch(
            m,
            null(),
            0,
            null_mut(),
        ));
        fail(
            glints_material_sample_brdf_without_pdf_batch(
                m,
                queries.as_ptr(),
                usize::MAX,
                out.as_mut_ptr(),
            ),
            invalid,
            "queries",
        );
        let pq = GlintsBrdfQuery {
            footprint: FOOTPRINT,
            wi: wo,
            wo,
        };
        let mut pqs = [pq; 3];
        pqs[2].wi = [0.0; 3];
        let mut pdfs = [-1.0; 3];
        fail(
            glints_material_pdf_brdf_batch(m, pqs.as_ptr(), 3, pdfs.as_mut_ptr()),
            invalid,
            "queries[2].wi",
        );
        assert_eq!(pdfs, [-1.0; 3]);
        fail(
            glints_material_pdf_brdf_batch(m, pqs.as_ptr(), 2, null_mut()),
            null_arg,
            "out_pdfs",
        );
        ok(glints_material_pdf_brdf_batch(m, null(), 0, null_mut()));
        glints_material_release(m);
    }
}

/// A 16×16 render of a diffuse square of albedo 0.5 (filling the view) under a constant
/// environment of radiance 1, with `settings` changed by `change`: the image, or the error.
fn furnace(change: impl Fn(&mut GlintsRenderSettings)) -> Result<Vec<f32>, (GlintsError, String)> {
    let mut scene = null_mut();
    let (w, h) = (16u32, 16u32);
    let mut rgb = vec![f32::NAN; (w * h * 3) as usize];
    // SAFETY: valid pointers of the documented lengths; the scene is released at the end.
    unsafe {
        ok(glints_scene_new(&mut scene));
        let mut id = 0;
        ok(glints_scene_add_diffuse_material(
            scene,
            [0.5; 3].as_ptr(),
            &mut id,
        ));
        let positions: [f32; 12] = [
            -50.0, 0.0, 50.0, 50.0, 0.0, 50.0, 50.0, 0.0, -50.0, -50.0, 0.0, -50.0,
        ];
        let indices: [u32; 6] = [0, 1, 2, 0, 2, 3];
        ok(glints_scene_add_mesh(
            scene,
            positions.as_ptr(),
            4,
            null(),
            null(),
            indices.as_ptr(),
            2,
            id,
        ));
        ok(glints_scene_add_constant_environment(
            scene,
            [1.0; 3].as_ptr(),
        ));
        let second = glints_scene_add_constant_environment(scene, [1.0; 3].as_ptr());
        assert_eq!(second, GlintsError::GLINTS_ERROR_INVALID_ARGUMENT);
        assert!(
            last_message().contains("already has an environment"),
            "{}",
            last_message()
        );
        ok(glints_scene_set_camera(
            scene,
            [0.0, 1.0, 0.0].as_ptr(),
            [0.0, 0.0, -0.5].as_ptr(),
            [0.0, 1.0, 0.0].as_ptr(),
            40.0,
        ));
        let mut s = GlintsRenderSettings::default();
        ok(glints_render_settings_default(&mut s));
        assert_eq!(
            (s.integrator, s.max_depth),
            (GlintsIntegrator::Direct as u32, 8)
        );
        s.width = w;
        s.height = h;
        s.spp = 16;
        s.threads = 2;
        change(&mut s);
        let code = glints_scene_render(scene, &s, rgb.as_mut_ptr(), None, null_mut());
        let result = if code == GlintsError::GLINTS_OK {
            Ok(rgb)
        } else {
            Err((code, last_message()))
        };
        glints_scene_release(scene);
        result
    }
}

#[test]
fn render_settings_choose_the_integrator() {
    // A diffuse plane under a uniform environment reflects albedo × L = 0.5 (it cannot see
    // itself): direct and path tracing both give it, within 0.02 (about 4 standard errors of
    // the 4096-sample image mean). With max_depth 1 (emitters only) the plane is black: the
    // negative control.
    let mean = |v: &[f32]| v.iter().map(|x| *x as f64).sum::<f64>() / v.len() as f64;
    for (integrator, depth) in [
        (GlintsIntegrator::Direct, 0),
        (GlintsIntegrator::Path, 2),
        (GlintsIntegrator::Path, 5),
    ] {
        let image = furnace(|s| {
            s.integrator = integrator as u32;
            s.max_depth = depth;
        })
        .unwrap();
        let m = mean(&image);
        assert!(
            (m - 0.5).abs() < 0.02,
            "{integrator:?} max_depth {depth}: mean {m}"
        );
    }
    let black = furnace(|s| {
        s.integrator = GlintsIntegrator::Path as u32;
        s.max_depth = 1;
    })
    .unwrap();
    assert_eq!(mean(&black), 0.0);
    for (integrator, depth, needle) in [
        (2, 5, "settings->integrator = 2"),
        (GlintsIntegrator::Path as u32, 0, "settings->max_depth = 0"),
        (
            GlintsIntegrator::Path as u32,
            GLINTS_MAX_DEPTH + 1,
            "settings->max_depth = 1025",
        ),
    ] {
        let (code, msg) = furnace(|s| {
            s.integrator = integrator;
            s.max_depth = depth;
        })
        .unwrap_err();
        assert_eq!(code, GlintsError::GLINTS_ERROR_INVALID_ARGUMENT);
        assert!(msg.contains(needle), "{needle:?} not in {msg:?}");
    }
}

/// The fuzz inputs' map: one texel (3.25, −3.5, 6.125), encoding 2, flipped, clamped.
fn fuzz_map() -> *mut GlintsNormalMap {
    let texel = [3.25f32, -3.5, 6.125];
    let map_desc = GlintsNormalMapDesc {
        struct_size: std::mem::size_of::<GlintsNormalMapDesc>() as u32,
        encoding: 2,
        flip_y: 1,
        addressing: 1,
    };
    let mut map = null_mut();
    // SAFETY: a 1×1 map of 3 floats, row stride 16 bytes (the buffer holds one row).
    ok(unsafe {
        glints_normal_map_new_from_buffer(texel.as_ptr(), 1, 1, 3, 16, &map_desc, &mut map)
    });
    map
}

/// A sample's `pdf` is what `glints_material_pdf_brdf` returns for its direction, bit for
/// bit, and never 0. Found by fuzz/capi_sequence: a `lod` sample through a footprint of
/// covariance (1e300, 5.375, 9.1e-257) on a 1×1 map read pdf 7.5e-153 when drawn and 0 when
/// re-evaluated at the renormalised direction. Such a sample is now lost (`valid = 0`).
#[test]
fn a_samples_pdf_is_the_pdf_of_its_direction() {
    let map = fuzz_map();
    let mut desc = GlintsMaterialDesc::default();
    // SAFETY: valid out-pointer.
    ok(unsafe { glints_material_desc_default(&mut desc) });
    desc.method = GlintsMethod::Lod as u32;
    desc.sigma_r = 0.125;
    desc.subdivision = 5;
    desc.fresnel.metal = 2;
    let mut m = null_mut();
    // SAFETY: live map, valid pointers.
    ok(unsafe { glints_material_new(map, &desc, &mut m) });
    let fp = GlintsFootprint {
        center: [-2.25, 0.0625],
        cov: [1e300, 5.375, 9.115840154707571e-257],
        space: 0,
    };
    let wo = [0.0, 7.9375, 1.375];
    let mut rng = Pcg32::new(3, 4);
    let mut inputs: Vec<Uniforms> = vec![[0.34375, 0.99609375, 0.99609375, 0.99609375, 0.99609375]];
    inputs.extend((0..2000).map(|_| uniforms(&mut rng)));
    let mut valid = 0;
    for u in &inputs {
        let mut s = GlintsBrdfSample::default();
        // SAFETY: live handle, valid pointers of the documented lengths.
        ok(unsafe { glints_material_sample_brdf(m, &fp, wo.as_ptr(), u.as_ptr(), &mut s) });
        if s.valid == 1 {
            let mut p = f64::NAN;
            // SAFETY: as above.
            ok(unsafe { glints_material_pdf_brdf(m, &fp, s.wi.as_ptr(), wo.as_ptr(), &mut p) });
            assert!(p > 0.0 && p == s.pdf, "{u:?}: {s:?} re-evaluated {p}");
            assert!(s.weight.iter().all(|w| w.is_finite() && *w >= 0.0), "{s:?}");
            valid += 1;
        }
    }
    assert!(valid > 100, "{valid} valid samples");
    // SAFETY: the references created above.
    unsafe {
        glints_material_release(m);
        glints_normal_map_release(map);
    }
}

/// `glints_material_pdf_brdf` and `glints_material_eval_brdf` are finite and ≥ 0 for
/// directions that graze the horizon from opposite sides, where `wo + wi` nearly cancels
/// and `wo·h` rounds to 0 or below. Found by fuzz/capi_sequence: a `lod` material on a 1×1
/// clamp map, footprint covariance (1e-300, 0, 7.94), `wi` ≈ (2.1e-178, 1.5e-200, 1e-300)
/// and `wo` ≈ (−4.3e300, 3.3e-240, 2.375) read pdf NaN (`D cos θh / (4 wo·h)` was 0/0).
#[test]
fn opposite_grazing_directions_have_finite_pdfs() {
    let map = fuzz_map();
    let fp = GlintsFootprint {
        center: [-2.25, 0.0625],
        cov: [1e-300, 0.0, 7.9375],
        space: 0,
    };
    // Pairs (wi, wo) that nearly cancel: the fuzz input's, then a sweep of tiny heights and
    // tangential offsets on both sides of antipodal.
    let mut pairs = vec![(
        [2.0613e-178, 1.5104e-200, 1e-300],
        [-4.2931e300, 3.3493e-240, 2.375],
    )];
    let tiny = [
        0.0, 1e-300, 1e-200, 1e-123, 1e-60, 1e-17, 1e-16, 3e-16, 1e-12, 1e-9,
    ];
    for &a in &tiny {
        for &b in &tiny {
            for &t in &[0.0, 1e-300, 1e-100, 1e-23, 1e-16, 1e-8] {
                for phi in [0.0f64, 0.7, 1.9, 3.0] {
                    let (c, s) = (phi.cos(), phi.sin());
                    let wi = [c, s, a];
                    let wo = [-c - t * s, -s + t * c, b];
                    pairs.push((wi, wo));
                    pairs.push((wo, wi));
                }
            }
        }
    }
    let mut checked = 0;
    for method in [
        GlintsMethod::Exact,
        GlintsMethod::Lod,
        GlintsMethod::Yan14,
        GlintsMethod::Smooth,
        GlintsMethod::Auto,
        GlintsMethod::Yan16,
        GlintsMethod::Wu25,
    ] {
        for shadowing in [0, 1] {
            let mut desc = GlintsMaterialDesc::default();
            // SAFETY: valid out-pointer.
            ok(unsafe { glints_material_desc_default(&mut desc) });
            desc.method = method as u32;
            desc.sigma_r = 0.125;
            desc.subdivision = 5;
            desc.kappa_p = 5.0;
            desc.kappa_r = 5.0;
            desc.fresnel.metal = 2;
            desc.shadowing = shadowing;
            let mut m = null_mut();
            // SAFETY: live map, valid pointers.
            ok(unsafe { glints_material_new(map, &desc, &mut m) });
            for (wi, wo) in &pairs {
                let mut p = f64::NAN;
                let mut f = [f64::NAN; 3];
                // SAFETY: live handle, valid pointers of the documented lengths.
                ok(unsafe { glints_material_pdf_brdf(m, &fp, wi.as_ptr(), wo.as_ptr(), &mut p) });
                // SAFETY: as above.
                ok(unsafe {
                    glints_material_eval_brdf(m, &fp, wi.as_ptr(), wo.as_ptr(), f.as_mut_ptr())
                });
                assert!(
                    p.is_finite() && p >= 0.0,
                    "{method:?} shadowing {shadowing}: pdf {p} at wi {wi:?} wo {wo:?}"
                );
                assert!(
                    f.iter().all(|v| v.is_finite() && *v >= 0.0),
                    "{method:?} shadowing {shadowing}: f {f:?} at wi {wi:?} wo {wo:?}"
                );
                checked += 1;
            }
            // SAFETY: the reference created above.
            unsafe { glints_material_release(m) };
        }
    }
    assert!(checked > 10_000, "{checked}");
    // SAFETY: the reference created above.
    unsafe { glints_normal_map_release(map) };
}

/// A P-NDF evaluator that counts its queries, around another.
struct Counting {
    inner: std::sync::Arc<dyn glints::ndf::PndfEvaluator>,
    queries: std::sync::atomic::AtomicU64,
}

impl glints::ndf::PndfEvaluator for Counting {
    fn name(&self) -> &'static str {
        "counting"
    }
    fn memory_bytes(&self) -> usize {
        self.inner.memory_bytes()
    }
    fn eval(&self, q: &glints::ndf::PndfQuery) -> f64 {
        self.queries
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.inner.eval(q)
    }
}

/// `glints_material_sample_brdf_without_pdf` draws the direction and lobe
/// `glints_material_sample_brdf` draws from the same uniforms, with the Rust lobe sampler's
/// weight and `pdf` 0, and makes no P-NDF query (an evaluator that counts them sees none;
/// `glints_material_sample_brdf` makes exactly one per drawn direction). Its mean weight is the
/// albedo (4 standard errors + 2e-3) — what a host without MIS needs; negative control: the
/// base-free material's albedo is rejected by the same bound.
#[test]
fn sampling_without_pdf_draws_the_same_directions_without_a_query() {
    use std::sync::atomic::Ordering;
    let (m, rust) = material(0.1);
    let Material::Glint(mut conductor) = rust.clone() else {
        panic!("a glint material")
    };
    let counting = std::sync::Arc::new(Counting {
        inner: conductor.evaluator.clone(),
        queries: 0.into(),
    });
    conductor.evaluator = counting.clone();
    let counted = GlintsMaterial::new(conductor.clone())
        .unwrap()
        .into_handle();
    let without = |m: *const GlintsMaterial, wo: [f64; 3], u: &Uniforms| {
        let mut s = GlintsBrdfSample {
            valid: 7,
            ..Default::default()
        };
        // SAFETY: live handle, valid pointers of the documented lengths.
        ok(unsafe {
            glints_material_sample_brdf_without_pdf(m, &FOOTPRINT, wo.as_ptr(), u.as_ptr(), &mut s)
        });
        s
    };
    let mut rng = Pcg32::new(12, 5);
    let (mut drawn, mut lobes) = (0u64, [0usize; 2]);
    let mut singles = Vec::new();
    for theta in [30.0, 80.0] {
        let wo = wo_at(theta);
        let wo_unit = DVec3::from_array(wo) / DVec3::from_array(wo).abs().max_element();
        for _ in 0..300 {
            let u = uniforms(&mut rng);
            let before = counting.queries.load(Ordering::Relaxed);
            let a = without(counted, wo, &u);
            assert_eq!(
                counting.queries.load(Ordering::Relaxed),
                before,
                "a P-NDF query"
            );
            let query = GlintsBrdfSampleQuery {
                footprint: FOOTPRINT,
                wo,
                u,
            };
            singles.push((query, a));
            let b = sample(counted, wo, &u);
            let want = conductor.sample_lobe(
                wo_unit.normalize(),
                &lookup(),
                None,
                &mut HostUniforms::new(u),
            );
            match want {
                Some(w) => {
                    assert_eq!(a.valid, 1);
                    assert_eq!(
                        (a.wi, a.weight, a.pdf),
                        (w.wi.to_array(), w.weight.to_array(), 0.0)
                    );
                    lobes[a.lobe as usize] += 1;
                    drawn += 1;
                    if b.valid == 1 {
                        assert_eq!((a.wi, a.lobe), (b.wi, b.lobe));
                    }
                }
                None => assert_eq!(a, GlintsBrdfSample::default()),
            }
        }
    }
    assert!(lobes[0] > 100 && lobes[1] > 20, "{lobes:?}");
    let queries = counting.queries.load(Ordering::Relaxed);
    assert_eq!(queries, drawn, "one query per drawn direction");
    // The batch is the single calls, bit for bit, and makes no query either; the batch with
    // pdf draws the same directions and lobes.
    let batch: Vec<GlintsBrdfSampleQuery> = singles.iter().map(|q| q.0).collect();
    let blank = GlintsBrdfSample {
        valid: 7,
        ..Default::default()
    };
    let (mut out, mut with_pdf) = (vec![blank; batch.len()], vec![blank; batch.len()]);
    // SAFETY: `batch` and both outputs hold `len` elements.
    ok(unsafe {
        glints_material_sample_brdf_without_pdf_batch(
            counted,
            batch.as_ptr(),
            batch.len(),
            out.as_mut_ptr(),
        )
    });
    assert_eq!(
        counting.queries.load(Ordering::Relaxed),
        queries,
        "a P-NDF query"
    );
    ok(unsafe {
        glints_material_sample_brdf_batch(m, batch.as_ptr(), batch.len(), with_pdf.as_mut_ptr())
    });
    for ((single, got), b) in singles.iter().map(|q| q.1).zip(&out).zip(&with_pdf) {
        assert_eq!(single, *got, "the batch differs from the single call");
        if b.valid == 1 {
            assert_eq!((got.wi, got.lobe), (b.wi, b.lobe));
        }
    }
    // The mean weight is the albedo.
    let (bare, _) = material(0.0);
    let wo = wo_at(40.0);
    let (a, a_bare) = (albedo(m, wo), albedo(bare, wo));
    let n = 20_000;
    let (mut sum, mut sum2) = (DVec3::ZERO, DVec3::ZERO);
    for _ in 0..n {
        let w = DVec3::from_array(without(m, wo, &uniforms(&mut rng)).weight);
        sum += w;
        sum2 += w * w;
    }
    let mean = sum / n as f64;
    let var = ((sum2 / n as f64 - mean * mean) / n as f64).max(DVec3::ZERO);
    for c in 0..3 {
        let bound = 4.0 * var[c].sqrt() + 2e-3;
        assert!(
            (mean[c] - a[c]).abs() < bound,
            "mean {mean} vs albedo {a:?} (±{bound})"
        );
        assert!((mean[c] - a_bare[c]).abs() > bound, "the control passed");
    }
    // SAFETY: releasing the references this test owns.
    unsafe {
        glints_material_release(m);
        glints_material_release(bare);
        glints_material_release(counted);
    }
}

/// Doubles equal bit for bit (so -0.0 ≠ 0.0 and NaN = NaN).
#[track_caller]
fn same_bits(a: &[f64], b: &[f64], what: &str) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(a), bits(b), "{what}: {a:?} vs {b:?}");
}

/// A `size`² procedural map of `kind` (seed 3).
fn procedural(kind: GlintsSurfaceKind, size: u32) -> *mut GlintsNormalMap {
    let mut map = null_mut();
    // SAFETY: a valid out-pointer.
    ok(unsafe { glints_normal_map_new_procedural(kind as u32, size, 3, &mut map) });
    map
}

/// `f` and the pdf of `queries` from `glints_material_eval_brdf_pdf_batch` (with
/// `gradients`: its `_turning` form).
fn brdf_pdf_batch(
    m: *const GlintsMaterial,
    queries: &[GlintsBrdfQuery],
    gradients: Option<&[f64]>,
) -> (Vec<f64>, Vec<f64>) {
    let n = queries.len();
    let (mut f, mut p) = (vec![f64::NAN; 3 * n], vec![f64::NAN; n]);
    let (q, out_f, out_p) = (queries.as_ptr(), f.as_mut_ptr(), p.as_mut_ptr());
    // SAFETY: live handle; `queries`, the gradients and the outputs hold `n` elements each.
    ok(unsafe {
        match gradients {
            None => glints_material_eval_brdf_pdf_batch(m, q, n, out_f, out_p),
            Some(g) => {
                assert_eq!(g.len(), 4 * n);
                glints_material_eval_brdf_pdf_batch_turning(m, q, g.as_ptr(), n, out_f, out_p)
            }
        }
    });
    (f, p)
}

/// `f` of `queries` from `glints_material_eval_brdf_batch` and their pdfs from
/// `glints_material_pdf_brdf_batch`: the two calls the combined one replaces.
fn brdf_and_pdf_batches(
    m: *const GlintsMaterial,
    queries: &[GlintsBrdfQuery],
) -> (Vec<f64>, Vec<f64>) {
    let n = queries.len();
    let (mut f, mut p) = (vec![f64::NAN; 3 * n], vec![f64::NAN; n]);
    // SAFETY: live handle; `queries` and the outputs hold `n` elements each.
    unsafe {
        ok(glints_material_eval_brdf_batch(
            m,
            queries.as_ptr(),
            n,
            f.as_mut_ptr(),
        ));
        ok(glints_material_pdf_brdf_batch(
            m,
            queries.as_ptr(),
            n,
            p.as_mut_ptr(),
        ));
    }
    (f, p)
}

/// `v` reflected about the unit `h`.
fn reflect(v: DVec3, h: DVec3) -> DVec3 {
    2.0 * v.dot(h) * h - v
}

/// BRDF queries through `footprints` that reach every branch of `f` and the pdf: `wi` near
/// the mirror direction of `wo` about a normal tilted by up to `tilt` (where `D` is large),
/// anywhere above the surface, grazing (`z` down to 1e-9), below the surface (either
/// direction or both), nearly opposite (`wo + wi` almost cancelling), and of extreme
/// lengths (1e-200, 1e200).
fn brdf_queries(
    footprints: &[GlintsFootprint],
    tilt: f64,
    rng: &mut Pcg32,
) -> Vec<GlintsBrdfQuery> {
    let mut queries = Vec::new();
    let mut push = |fp: &GlintsFootprint, wi: DVec3, wo: DVec3| {
        queries.push(GlintsBrdfQuery {
            footprint: *fp,
            wi: wi.to_array(),
            wo: wo.to_array(),
        })
    };
    let hemisphere = |rng: &mut Pcg32, z_min: f64| {
        let z = z_min + (1.0 - z_min) * rng.next_f64();
        let phi = std::f64::consts::TAU * rng.next_f64();
        let r = (1.0 - z * z).max(0.0).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    };
    for fp in footprints {
        for k in 0..32 {
            // Views from the normal to 89.9°; a fifth of them grazing.
            let wo = if k % 5 == 4 {
                DVec3::new(1.0, 0.3, [1e-3, 1e-6, 1e-9][k % 3]).normalize()
            } else {
                hemisphere(rng, 0.0017)
            };
            let h = DVec3::new(
                tilt * (2.0 * rng.next_f64() - 1.0),
                tilt * (2.0 * rng.next_f64() - 1.0),
                1.0,
            )
            .normalize();
            let mirror = reflect(wo, h);
            push(fp, mirror, wo);
            push(fp, hemisphere(rng, 0.0), wo);
            push(fp, DVec3::new(-0.8, 0.6, [1e-4, 1e-9, 0.0][k % 3]), wo);
            push(
                fp,
                DVec3::new(mirror.x, mirror.y, -mirror.z.abs() - 1e-3),
                wo,
            );
            push(fp, mirror, DVec3::new(wo.x, wo.y, -wo.z));
            push(fp, -mirror, -wo);
            let scale = [1e-200, 1e200][k % 2];
            push(fp, mirror * scale, wo / scale);
        }
        // Nearly opposite directions just above the horizon.
        for (a, b, t) in [
            (1e-300, 1e-200, 1e-100),
            (1e-12, 1e-9, 0.0),
            (1e-17, 3e-16, 1e-16),
        ] {
            let (wi, wo) = (
                DVec3::new(0.6, 0.8, a),
                DVec3::new(-0.6 - 0.8 * t, -0.8 + 0.6 * t, b),
            );
            push(fp, wi, wo);
            push(fp, wo, wi);
        }
    }
    queries
}

/// The footprints of the equality tests (standard deviations): a fifth of a texel, about
/// one, two to three (anisotropic), four, and one in uv (`tiling` 1: `size` texels per uv
/// unit).
fn footprints(size: f64) -> Vec<GlintsFootprint> {
    let texels = |center: [f64; 2], cov: [f64; 3]| GlintsFootprint {
        center,
        cov,
        space: GlintsSpace::Texels as u32,
    };
    vec![
        texels([5.5, 9.25], [0.04, 0.01, 0.03]),
        texels([17.0, 3.5], [1.0, 0.2, 0.8]),
        texels([11.3, 20.7], [9.0, -2.5, 4.0]),
        texels([size / 2.0, size / 2.0], [16.0, 0.0, 16.0]),
        GlintsFootprint {
            center: [0.31, 0.62],
            cov: [
                2.0 / (size * size),
                0.5 / (size * size),
                1.5 / (size * size),
            ],
            space: GlintsSpace::Uv as u32,
        },
    ]
}

/// `glints_material_eval_brdf_pdf_batch` answers exactly what `glints_material_eval_brdf_batch`
/// and `glints_material_pdf_brdf_batch` answer for the same queries, bit for bit: over three
/// procedural maps, every method but the reference, roughness from 0 to 0.3, with and
/// without a Lambert base and shadowing, footprints from a fifth of a texel to four (in
/// texels and in uv), and directions near the specular peak, anywhere, grazing,
/// below the surface, nearly opposite and of extreme lengths. Not vacuous: many queries
/// reflect a glint (`pdf` > 0 with `f` above the base's), and below the surface both are 0.
#[test]
fn eval_brdf_pdf_batch_is_the_eval_and_pdf_batches_bit_for_bit() {
    let maps = [
        (GlintsSurfaceKind::Scratches, 64),
        (GlintsSurfaceKind::Flakes, 48),
        (GlintsSurfaceKind::Bumps, 32),
    ];
    // (method, σr, base albedo, shadowing, metal)
    let materials = [
        (GlintsMethod::Auto, 0.05, 0.2, 1, GlintsMetal::Aluminium),
        (GlintsMethod::Exact, 0.005, 0.0, 0, GlintsMetal::Gold),
        (GlintsMethod::Exact, 0.0, 0.1, 1, GlintsMetal::Silver),
        (GlintsMethod::Smooth, 0.02, 0.0, 1, GlintsMetal::Copper),
        (GlintsMethod::Lod, 0.01, 0.1, 1, GlintsMetal::Chromium),
        (GlintsMethod::Auto, 0.3, 0.0, 1, GlintsMetal::Iron),
        (GlintsMethod::Yan14, 0.03, 0.0, 0, GlintsMetal::Silver),
        (GlintsMethod::Yan16, 0.02, 0.05, 1, GlintsMetal::Aluminium),
        (GlintsMethod::Wu25, 0.02, 0.0, 1, GlintsMetal::Gold),
        (GlintsMethod::Prefiltered, 0.02, 0.1, 1, GlintsMetal::Copper),
    ];
    let mut rng = Pcg32::new(21, 8);
    let (mut compared, mut glints, mut below) = (0usize, 0usize, 0usize);
    for (kind, size) in maps {
        let map = procedural(kind, size);
        for (method, sigma_r, base, shadowing, metal) in materials {
            let desc = GlintsMaterialDesc {
                method: method as u32,
                sigma_r,
                base_albedo: [base; 3],
                shadowing,
                fresnel: GlintsFresnel {
                    metal: metal as u32,
                    ..Default::default()
                },
                ..Default::default()
            };
            let mut m = null_mut();
            // SAFETY: live map, valid desc and out-pointer.
            ok(unsafe { glints_material_new(map, &desc, &mut m) });
            let queries = brdf_queries(&footprints(size as f64), 0.3, &mut rng);
            let what = format!("{kind:?} {method:?} σr {sigma_r} base {base}");
            let (f, p) = brdf_pdf_batch(m, &queries, None);
            let (want_f, want_p) = brdf_and_pdf_batches(m, &queries);
            same_bits(&f, &want_f, &format!("{what}: f"));
            same_bits(&p, &want_p, &format!("{what}: pdf"));
            for (i, q) in queries.iter().enumerate() {
                let f = &f[3 * i..3 * i + 3];
                if q.wi[2] <= 0.0 || q.wo[2] <= 0.0 {
                    assert!(p[i] == 0.0 && f == [0.0; 3], "{what}: {q:?} {f:?} {}", p[i]);
                    below += 1;
                } else if p[i] > 0.0 && f[0] > 1.5 * base / std::f64::consts::PI + 1e-3 {
                    glints += 1;
                }
            }
            compared += queries.len();
            // SAFETY: the reference created above.
            unsafe { glints_material_release(m) };
        }
        // SAFETY: the reference created above.
        unsafe { glints_normal_map_release(map) };
    }
    assert!(compared > 20_000, "{compared}");
    assert!(
        glints > 3_000,
        "{glints} of {compared} queries reflect a glint"
    );
    assert!(below > 10_000, "{below}");
}

/// The `_turning` form answers what `glints_material_eval_brdf_batch_turning` and
/// `glints_material_pdf_brdf_turning` answer with each query's own gradient, bit for bit
/// (zero, negative zero, small, large; texel and uv footprints; exact, auto and smooth), and
/// with every gradient zero what the constant form answers. Not vacuous: the nonzero
/// gradients change some answers.
#[test]
fn eval_brdf_pdf_batch_turning_is_the_turning_calls_bit_for_bit() {
    let map = procedural(GlintsSurfaceKind::Scratches, 64);
    let mut rng = Pcg32::new(5, 17);
    let mut changed = 0usize;
    for (method, base) in [
        (GlintsMethod::Exact, 0.1),
        (GlintsMethod::Auto, 0.0),
        (GlintsMethod::Smooth, 0.2),
    ] {
        let desc = GlintsMaterialDesc {
            method: method as u32,
            sigma_r: 0.01,
            base_albedo: [base; 3],
            ..Default::default()
        };
        let mut m = null_mut();
        // SAFETY: live map, valid desc and out-pointer.
        ok(unsafe { glints_material_new(map, &desc, &mut m) });
        let queries = brdf_queries(&footprints(64.0), 0.2, &mut rng);
        let n = queries.len();
        // Per query: zero, −0, a small and a large gradient (disk units per texel, or per
        // uv unit for the uv footprint: 64 times as large).
        let gradients: Vec<f64> = queries
            .iter()
            .enumerate()
            .flat_map(|(i, q)| {
                let per = if q.footprint.space == GlintsSpace::Uv as u32 {
                    64.0
                } else {
                    1.0
                };
                let scale = [0.0, -0.0, 0.02, 0.5][i % 4] * per;
                let g: [f64; 4] = std::array::from_fn(|_| scale * (2.0 * rng.next_f64() - 1.0));
                if i % 4 == 1 {
                    [-0.0; 4]
                } else {
                    g
                }
            })
            .collect();
        let (f, p) = brdf_pdf_batch(m, &queries, Some(&gradients));
        let mut want_f = vec![f64::NAN; 3 * n];
        let mut want_p = vec![f64::NAN; n];
        // SAFETY: live handle, arrays of the documented lengths.
        unsafe {
            ok(glints_material_eval_brdf_batch_turning(
                m,
                queries.as_ptr(),
                gradients.as_ptr(),
                n,
                want_f.as_mut_ptr(),
            ));
            for (i, q) in queries.iter().enumerate() {
                ok(glints_material_pdf_brdf_turning(
                    m,
                    &q.footprint,
                    gradients[4 * i..].as_ptr(),
                    q.wi.as_ptr(),
                    q.wo.as_ptr(),
                    &mut want_p[i],
                ));
            }
        }
        same_bits(&f, &want_f, &format!("{method:?}: f"));
        same_bits(&p, &want_p, &format!("{method:?}: pdf"));
        // Every gradient zero: the constant form's answers.
        let zeros = vec![0.0; 4 * n];
        let (f0, p0) = brdf_pdf_batch(m, &queries, Some(&zeros));
        let (fc, pc) = brdf_pdf_batch(m, &queries, None);
        same_bits(&f0, &fc, &format!("{method:?}: f at a zero gradient"));
        same_bits(&p0, &pc, &format!("{method:?}: pdf at a zero gradient"));
        changed += (0..n).filter(|&i| p[i] != pc[i]).count();
        // SAFETY: the reference created above.
        unsafe { glints_material_release(m) };
    }
    assert!(changed > 300, "{changed} pdfs changed by the gradients");
    // SAFETY: the reference created above.
    unsafe { glints_normal_map_release(map) };
}

/// The combined call makes one P-NDF query per query above the surface (and none below),
/// where `glints_material_eval_brdf_batch` and `glints_material_pdf_brdf_batch` make one
/// each: an evaluator that counts its queries sees `n`, against `2n` for the two calls.
#[test]
fn eval_brdf_pdf_batch_makes_one_pndf_query_per_query() {
    use std::sync::atomic::Ordering;
    let (m, rust) = material(0.1);
    let Material::Glint(mut conductor) = rust else {
        panic!("a glint material")
    };
    let counting = std::sync::Arc::new(Counting {
        inner: conductor.evaluator.clone(),
        queries: 0.into(),
    });
    conductor.evaluator = counting.clone();
    let counted = GlintsMaterial::new(conductor).unwrap().into_handle();
    let queries = brdf_queries(&[FOOTPRINT], 0.2, &mut Pcg32::new(2, 2));
    // Queries with a half vector above the surface (directions normalised as the C API
    // does: nearly opposite ones whose sum underflows have none).
    let unit = |v: [f64; 3]| {
        let v = DVec3::from_array(v);
        (v / v.abs().max_element()).normalize()
    };
    let above = queries
        .iter()
        .filter(|q| {
            let (wi, wo) = (unit(q.wi), unit(q.wo));
            wi.z > 0.0 && wo.z > 0.0 && (wi + wo).normalize_or_zero().z > 0.0
        })
        .count() as u64;
    assert!(above > 100 && above < queries.len() as u64, "{above}");
    let count = |call: &dyn Fn()| {
        let before = counting.queries.load(Ordering::Relaxed);
        call();
        counting.queries.load(Ordering::Relaxed) - before
    };
    let zeros = vec![0.0; 4 * queries.len()];
    assert_eq!(
        count(&|| drop(brdf_pdf_batch(counted, &queries, None))),
        above
    );
    assert_eq!(
        count(&|| drop(brdf_pdf_batch(counted, &queries, Some(&zeros)))),
        above
    );
    assert_eq!(
        count(&|| drop(brdf_and_pdf_batches(counted, &queries))),
        2 * above
    );
    // The counting material answers as the one it wraps.
    same_bits(
        &brdf_pdf_batch(counted, &queries, None).1,
        &brdf_pdf_batch(m, &queries, None).1,
        "counted pdf",
    );
    // SAFETY: releasing the references this test owns.
    unsafe {
        glints_material_release(m);
        glints_material_release(counted);
    }
}

/// `glints_material_eval_brdf_pdf_batch` as docs/c-api.md shows it: a host's light samples
/// at one shading point in one call, each `f` and pdf what `glints_material_eval_brdf` and
/// `glints_material_pdf_brdf` give that light (bit for bit), for the MIS weight.
#[test]
fn eval_brdf_pdf_batch_as_the_docs_show() {
    let (mat, _) = material(0.1);
    let fp = FOOTPRINT;
    let wo = wo_at(35.0);
    let mut rng = Pcg32::new(4, 4);
    const N: usize = 16;
    let lights: [[f64; 3]; N] = std::array::from_fn(|k| {
        // About the mirror direction, and some below the surface.
        let z = if k % 5 == 0 { -0.2 } else { 1.0 };
        [
            -wo[0] + 0.3 * (rng.next_f64() - 0.5),
            -wo[1] + 0.3 * (rng.next_f64() - 0.5),
            z,
        ]
    });
    // The docs' lines: q[k] = {fp, wi of light k, wo}; f_n, pdf_n.
    let q: [GlintsBrdfQuery; N] = std::array::from_fn(|k| GlintsBrdfQuery {
        footprint: fp,
        wi: lights[k],
        wo,
    });
    let (mut f_n, mut pdf_n) = ([0.0; 3 * N], [0.0; N]);
    // SAFETY: live handle, arrays of N queries, 3·N and N doubles.
    ok(unsafe {
        glints_material_eval_brdf_pdf_batch(
            mat,
            q.as_ptr(),
            N,
            f_n.as_mut_ptr(),
            pdf_n.as_mut_ptr(),
        )
    });
    let mut positive = 0;
    for k in 0..N {
        let mut f = [f64::NAN; 3];
        let mut pdf_brdf = f64::NAN;
        // SAFETY: live handle, valid pointers.
        unsafe {
            ok(glints_material_eval_brdf(
                mat,
                &fp,
                lights[k].as_ptr(),
                wo.as_ptr(),
                f.as_mut_ptr(),
            ));
            ok(glints_material_pdf_brdf(
                mat,
                &fp,
                lights[k].as_ptr(),
                wo.as_ptr(),
                &mut pdf_brdf,
            ));
        }
        same_bits(&f_n[3 * k..3 * k + 3], &f, &format!("light {k}: f"));
        same_bits(&[pdf_n[k]], &[pdf_brdf], &format!("light {k}: pdf"));
        positive += usize::from(pdf_brdf > 0.0);
    }
    assert!(positive >= N / 2, "{positive} lights above the surface");
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_material_release(mat) };
}

/// Every bad argument of the combined call (and its `_turning` form) is named, with the
/// call's name first, and neither output is written: null handle, queries, outputs and
/// gradients; a bad query or gradient (the first bad index named); counts that overflow;
/// misaligned or overlapping outputs. No queries need no arrays; adjacent outputs are fine.
#[test]
fn bad_eval_brdf_pdf_batch_arguments_are_named_and_outputs_untouched() {
    let (m, _) = material(0.1);
    let invalid = GlintsError::GLINTS_ERROR_INVALID_ARGUMENT;
    let null_arg = GlintsError::GLINTS_ERROR_NULL_ARGUMENT;
    let good = GlintsBrdfQuery {
        footprint: FOOTPRINT,
        wi: [0.1, 0.0, 1.0],
        wo: wo_at(30.0),
    };
    let mut queries = [good; 4];
    let gradients = [0.01; 16];
    // Outputs in one buffer: rgb at [0, 12), pdfs at [12, 16), sentinels everywhere.
    let mut buffer: [f64; 17];
    let untouched = |b: &[f64; 17]| b.iter().all(|x| *x == -1.0);
    // SAFETY (every call): pointers null, misaligned, or valid for the lengths given.
    let call = |queries: *const GlintsBrdfQuery,
                g: Option<*const f64>,
                count: usize,
                rgb: *mut f64,
                pdfs: *mut f64| unsafe {
        match g {
            None => glints_material_eval_brdf_pdf_batch(m, queries, count, rgb, pdfs),
            Some(g) => glints_material_eval_brdf_pdf_batch_turning(m, queries, g, count, rgb, pdfs),
        }
    };
    for turning in [None, Some(gradients.as_ptr())] {
        buffer = [-1.0; 17];
        let base = buffer.as_mut_ptr();
        let name = if turning.is_some() {
            "glints_material_eval_brdf_pdf_batch_turning: "
        } else {
            "glints_material_eval_brdf_pdf_batch: "
        };
        let fail = |code: GlintsError, want: GlintsError, needle: &str, buffer: &[f64; 17]| {
            let msg = last_message();
            assert_eq!(code, want, "{msg}");
            assert!(
                msg.starts_with(name),
                "{msg:?} does not start with {name:?}"
            );
            assert!(msg.contains(needle), "{needle:?} not in {msg:?}");
            assert!(
                untouched(buffer),
                "{needle}: an output was written on failure"
            );
        };
        let (rgb, pdfs) = (base, base.wrapping_add(12));
        let q = queries.as_ptr();
        // SAFETY: as above.
        let e = unsafe {
            match turning {
                None => glints_material_eval_brdf_pdf_batch(null(), q, 4, rgb, pdfs),
                Some(g) => glints_material_eval_brdf_pdf_batch_turning(null(), q, g, 4, rgb, pdfs),
            }
        };
        fail(e, null_arg, "`material` is null", &buffer);
        fail(
            call(null(), turning, 4, rgb, pdfs),
            null_arg,
            "`queries` is null",
            &buffer,
        );
        fail(
            call(q, turning, 4, null_mut(), pdfs),
            null_arg,
            "`out_rgb` is null",
            &buffer,
        );
        fail(
            call(q, turning, 4, rgb, null_mut()),
            null_arg,
            "`out_pdfs` is null",
            &buffer,
        );
        if turning.is_some() {
            fail(
                call(q, Some(null()), 4, rgb, pdfs),
                null_arg,
                "`half_vector_gradients` is null",
                &buffer,
            );
        }
        fail(
            call(q, turning, usize::MAX, rgb, pdfs),
            invalid,
            "count = ",
            &buffer,
        );
        fail(
            call(q, turning, usize::MAX / 8, rgb, pdfs),
            invalid,
            "overflow",
            &buffer,
        );
        let misaligned = (base as *mut u8).wrapping_add(1).cast::<f64>();
        // (The misaligned rgb spans bytes [1, 97): the pdfs move past it.)
        let after = base.wrapping_add(13);
        fail(
            call(q, turning, 4, misaligned, after),
            invalid,
            "`out_rgb` is not aligned",
            &buffer,
        );
        fail(
            call(q, turning, 4, rgb, misaligned.wrapping_add(12)),
            invalid,
            "`out_pdfs` is not aligned",
            &buffer,
        );
        // Overlapping outputs: the pdfs inside the rgb, over its end, the same array, and
        // the rgb over the pdfs from below.
        for (r, p) in [(0, 4), (0, 11), (0, 0), (4, 1)] {
            fail(
                call(q, turning, 4, base.wrapping_add(r), base.wrapping_add(p)),
                invalid,
                "`out_rgb` and `out_pdfs` overlap",
                &buffer,
            );
        }
        // Bad queries: the first bad index named, none evaluated.
        queries[2].wo = [0.0; 3];
        queries[3].wi = [f64::NAN, 0.0, 1.0];
        let q = queries.as_ptr();
        fail(
            call(q, turning, 4, rgb, pdfs),
            invalid,
            "queries[2].wo",
            &buffer,
        );
        queries[2] = good;
        fail(
            call(q, turning, 4, rgb, pdfs),
            invalid,
            "queries[3].wi",
            &buffer,
        );
        queries[3] = good;
        queries[1].footprint.cov = [1.0, 2.0, 1.0];
        fail(
            call(q, turning, 4, rgb, pdfs),
            invalid,
            "queries[1].footprint",
            &buffer,
        );
        queries[1].footprint.space = 7;
        fail(
            call(q, turning, 4, rgb, pdfs),
            invalid,
            "queries[1].footprint: space = 7",
            &buffer,
        );
        queries[1] = good;
        if turning.is_some() {
            let mut bad = gradients;
            bad[9] = f64::INFINITY;
            fail(
                call(q, Some(bad.as_ptr()), 4, rgb, pdfs),
                invalid,
                "half_vector_gradients[2]",
                &buffer,
            );
        }
        // No queries: no arrays needed.
        ok(call(
            null(),
            turning.map(|_| null()),
            0,
            null_mut(),
            null_mut(),
        ));
        assert!(untouched(&buffer));
        // Good queries into adjacent outputs (pdfs right after the rgb), every slot written
        // and nothing past them.
        ok(call(q, turning, 4, rgb, pdfs));
        assert!(
            buffer[..16].iter().all(|x| *x >= 0.0) && buffer[16] == -1.0,
            "{buffer:?}"
        );
    }
    // SAFETY: releasing the reference this test owns.
    unsafe { glints_material_release(m) };
}
