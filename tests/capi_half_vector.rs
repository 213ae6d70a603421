//! The C API's turning half vector: the `_turning` queries (P-NDF single, points, batch;
//! BRDF single, batch; BRDF and pdf batch; BRDF sample with and without pdf; pdf) against the calls without a
//! gradient (bit for bit at a zero gradient) and against the Rust evaluator and conductor
//! with `Footprint::with_half_vector_gradient` (texel and uv footprints);
//! `glints_half_vector_gradient` against `PixelMotion::half_vector_gradient` and against
//! finite differences of the half vectors of neighbouring rays, filled the way the header
//! tells a host to; the old structs' layouts; and every bad argument named.

use glam::{DMat2, DVec2, DVec3};
use glints::bsdf::{HostUniforms, LightSpread, Material, NdfLookup, PixelMotion};
use glints::capi::*;
use glints::ndf::rng::Pcg32;
use glints::ndf::{Footprint, PndfQuery};
use std::mem::{offset_of, size_of};
use std::ptr::{null, null_mut};

mod capi_support;
use capi_support::{bumps_material, last_message, ok};

/// `code` is `want` and the message names `needle`.
#[track_caller]
fn fails(code: GlintsError, want: GlintsError, needle: &str) {
    let message = last_message();
    assert_eq!(code, want, "{message}");
    assert!(
        message.contains(needle),
        "{message:?} does not name {needle:?}"
    );
}

const NULL: GlintsError = GlintsError::GLINTS_ERROR_NULL_ARGUMENT;
const BAD: GlintsError = GlintsError::GLINTS_ERROR_INVALID_ARGUMENT;

/// Map size and tiling of the test material (the support's 24×20 bumps, repeated 2 × 3
/// times per uv).
const W: f64 = 24.0;
const H: f64 = 20.0;
const TILING: [f64; 2] = [2.0, 3.0];

/// A C glint material over 24×20 bumps with `method` (σr = 0.05, gold, shadowing, a 0.1
/// Lambert base, tiling 2 × 3) and the Rust material it holds.
fn material(method: GlintsMethod) -> (*mut GlintsMaterial, Material) {
    bumps_material(&GlintsMaterialDesc {
        method: method as u32,
        sigma_r: 0.05,
        fresnel: GlintsFresnel {
            metal: GlintsMetal::Gold as u32,
            ..Default::default()
        },
        base_albedo: [0.1; 3],
        tiling: TILING,
        ..Default::default()
    })
}

fn release(m: *mut GlintsMaterial) {
    // SAFETY: releasing the reference the test owns.
    unsafe { glints_material_release(m) };
}

/// Texels per unit of (u, v) for the test material: `x = u·W·2`, `y = (1 − v)·H·3`.
fn uv_to_texel() -> DMat2 {
    DMat2::from_diagonal(DVec2::new(W * TILING[0], -H * TILING[1]))
}

/// The texel footprint of the tests and the same Gaussian in uv.
fn footprints() -> (GlintsFootprint, GlintsFootprint, Footprint) {
    let (c, cov) = (
        DVec2::new(7.3, 11.9),
        DMat2::from_cols(DVec2::new(2.0, 0.4), DVec2::new(0.4, 1.0)),
    );
    let texel = GlintsFootprint {
        center: c.to_array(),
        cov: [2.0, 0.4, 1.0],
        space: GlintsSpace::Texels as u32,
    };
    let (sx, sy) = (W * TILING[0], H * TILING[1]);
    let uv = GlintsFootprint {
        center: [c.x / sx, 1.0 - c.y / sy],
        cov: [2.0 / (sx * sx), -0.4 / (sx * sy), 1.0 / (sy * sy)],
        space: GlintsSpace::Uv as u32,
    };
    (texel, uv, Footprint::new(c, cov).unwrap())
}

/// A gradient that turns the half vector noticeably over the footprint (disk units per
/// texel), and the same per uv unit.
fn gradients() -> ([f64; 4], [f64; 4]) {
    let h = DMat2::from_cols(DVec2::new(0.021, -0.008), DVec2::new(0.006, 0.017));
    (h.to_cols_array(), (h * uv_to_texel()).to_cols_array())
}

/// `v` normalised as the C API normalises a direction: divided by its largest component
/// first.
fn unit(v: [f64; 3]) -> DVec3 {
    let v = DVec3::from_array(v);
    (v / v.abs().max_element()).normalize()
}

/// Every method but the reference (the validation method, slow).
const METHODS: [GlintsMethod; 7] = [
    GlintsMethod::Exact,
    GlintsMethod::Auto,
    GlintsMethod::Smooth,
    GlintsMethod::Lod,
    GlintsMethod::Yan14,
    GlintsMethod::Yan16,
    GlintsMethod::Wu25,
];

/// Doubles equal bit for bit (so -0.0 ≠ 0.0 and NaN = NaN).
#[track_caller]
fn same_bits(a: &[f64], b: &[f64], what: &str) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(a), bits(b), "{what}: {a:?} vs {b:?}");
}

#[track_caller]
fn close(a: f64, b: f64, rel: f64, what: &str) {
    assert!(
        (a - b).abs() <= rel * b.abs().max(1e-300),
        "{what}: {a:e} vs {b:e}"
    );
}

fn sample_fields(s: &GlintsBrdfSample) -> Vec<f64> {
    [
        s.wi.as_slice(),
        &s.weight,
        &[s.pdf, s.lobe as f64, s.valid as f64],
    ]
    .concat()
}

/// Directions (wi, wo) of the BRDF queries: near the specular peak, off it, grazing, and a
/// light below the surface.
const DIRECTIONS: [([f64; 3], [f64; 3]); 4] = [
    ([0.1, 0.05, 1.0], [-0.1, -0.02, 1.0]),
    ([0.5, -0.3, 0.8], [-0.45, 0.35, 0.9]),
    ([0.9, 0.0, 0.2], [-0.7, 0.1, 0.6]),
    ([0.3, 0.2, -0.5], [0.0, 0.0, 1.0]),
];

/// Half vectors of the P-NDF queries (any length), and the disk points of a window.
const HALF_VECTORS: [[f64; 3]; 3] = [[0.0, 0.0, 1.0], [0.1, -0.05, 0.9], [-0.3, 0.2, 2.0]];

fn window() -> Vec<f64> {
    (0..49)
        .flat_map(|k| [-0.3 + 0.1 * (k % 7) as f64, -0.3 + 0.1 * (k / 7) as f64])
        .collect()
}

/// Every call with and without `_turning`, through one footprint, and its answers.
struct Answers {
    pndf: Vec<f64>,
    points: Vec<f64>,
    pndf_batch: Vec<f64>,
    brdf: Vec<f64>,
    brdf_batch: Vec<f64>,
    /// `f` (3 doubles a query) then the pdfs of the combined BRDF and pdf batch.
    brdf_pdf_batch: Vec<f64>,
    samples: Vec<f64>,
    samples_without_pdf: Vec<f64>,
    pdfs: Vec<f64>,
}

/// The answers of every query through `fp`: with `gradient` `None` from the calls without a
/// gradient, else from the `_turning` calls with it.
fn answers(m: *const GlintsMaterial, fp: &GlintsFootprint, gradient: Option<[f64; 4]>) -> Answers {
    let g = gradient.as_ref().map(|g| g.as_ptr());
    // The batches' gradients: the same for every query.
    let n = HALF_VECTORS.len().max(DIRECTIONS.len());
    let gs: Vec<f64> = (0..n).flat_map(|_| gradient.unwrap_or_default()).collect();
    let mut a = Answers {
        pndf: vec![],
        points: vec![f64::NAN; window().len() / 2],
        pndf_batch: vec![f64::NAN; HALF_VECTORS.len()],
        brdf: vec![],
        brdf_batch: vec![f64::NAN; 3 * DIRECTIONS.len()],
        brdf_pdf_batch: vec![f64::NAN; 4 * DIRECTIONS.len()],
        samples: vec![],
        samples_without_pdf: vec![],
        pdfs: vec![],
    };
    // SAFETY (every call below): a live handle and pointers of the documented lengths.
    unsafe {
        for h in HALF_VECTORS {
            let mut d = f64::NAN;
            ok(match g {
                None => glints_material_eval_pndf(m, fp, h.as_ptr(), &mut d),
                Some(g) => glints_material_eval_pndf_turning(m, fp, g, h.as_ptr(), &mut d),
            });
            a.pndf.push(d);
        }
        let pts = window();
        let n = pts.len() / 2;
        let out = a.points.as_mut_ptr();
        ok(match g {
            None => glints_material_eval_pndf_points(m, fp, pts.as_ptr(), n, out),
            Some(g) => glints_material_eval_pndf_points_turning(m, fp, g, pts.as_ptr(), n, out),
        });
        for (wi, wo) in DIRECTIONS {
            let mut f = [f64::NAN; 3];
            let (wi, wo, out) = (wi.as_ptr(), wo.as_ptr(), f.as_mut_ptr());
            ok(match g {
                None => glints_material_eval_brdf(m, fp, wi, wo, out),
                Some(g) => glints_material_eval_brdf_turning(m, fp, g, wi, wo, out),
            });
            a.brdf.extend(f);
        }
        // The batches, of the same queries.
        let pndf_queries = HALF_VECTORS.map(|half_vector| GlintsPndfQuery {
            footprint: *fp,
            half_vector,
        });
        let brdf_queries = DIRECTIONS.map(|(wi, wo)| GlintsBrdfQuery {
            footprint: *fp,
            wi,
            wo,
        });
        let (pq, bq) = (pndf_queries.as_ptr(), brdf_queries.as_ptr());
        let (np, nb) = (pndf_queries.len(), brdf_queries.len());
        let (dp, fb) = (a.pndf_batch.as_mut_ptr(), a.brdf_batch.as_mut_ptr());
        ok(match g {
            None => glints_material_eval_pndf_batch(m, pq, np, dp),
            Some(_) => glints_material_eval_pndf_batch_turning(m, pq, gs.as_ptr(), np, dp),
        });
        ok(match g {
            None => glints_material_eval_brdf_batch(m, bq, nb, fb),
            Some(_) => glints_material_eval_brdf_batch_turning(m, bq, gs.as_ptr(), nb, fb),
        });
        let (fc, pc) = a.brdf_pdf_batch.split_at_mut(3 * nb);
        let (fc, pc) = (fc.as_mut_ptr(), pc.as_mut_ptr());
        ok(match g {
            None => glints_material_eval_brdf_pdf_batch(m, bq, nb, fc, pc),
            Some(_) => glints_material_eval_brdf_pdf_batch_turning(m, bq, gs.as_ptr(), nb, fc, pc),
        });
        let mut rng = Pcg32::new(11, 3);
        for k in 0..64 {
            let wo = [0.3, -0.2, [1.0, 0.3][k % 2]];
            let u: [f64; GLINTS_BRDF_SAMPLE_DIMENSIONS] = std::array::from_fn(|_| rng.next_f64());
            let (mut s, mut t) = (GlintsBrdfSample::default(), GlintsBrdfSample::default());
            ok(match g {
                None => glints_material_sample_brdf(m, fp, wo.as_ptr(), u.as_ptr(), &mut s),
                Some(g) => {
                    glints_material_sample_brdf_turning(m, fp, g, wo.as_ptr(), u.as_ptr(), &mut s)
                }
            });
            ok(match g {
                None => {
                    glints_material_sample_brdf_without_pdf(m, fp, wo.as_ptr(), u.as_ptr(), &mut t)
                }
                Some(g) => glints_material_sample_brdf_without_pdf_turning(
                    m,
                    fp,
                    g,
                    wo.as_ptr(),
                    u.as_ptr(),
                    &mut t,
                ),
            });
            a.samples.extend(sample_fields(&s));
            a.samples_without_pdf.extend(sample_fields(&t));
            // The density of a fixed direction and, for a valid sample, of its own.
            for wi in [[0.2, 0.1, 1.0], s.wi] {
                if wi == [0.0; 3] {
                    continue;
                }
                let mut p = f64::NAN;
                ok(match g {
                    None => glints_material_pdf_brdf(m, fp, wi.as_ptr(), wo.as_ptr(), &mut p),
                    Some(g) => {
                        glints_material_pdf_brdf_turning(m, fp, g, wi.as_ptr(), wo.as_ptr(), &mut p)
                    }
                });
                a.pdfs.push(p);
            }
        }
    }
    a
}

impl Answers {
    fn fields(&self) -> [(&'static str, &[f64]); 9] {
        [
            ("eval_pndf", &self.pndf),
            ("eval_pndf_points", &self.points),
            ("eval_pndf_batch", &self.pndf_batch),
            ("eval_brdf", &self.brdf),
            ("eval_brdf_batch", &self.brdf_batch),
            ("eval_brdf_pdf_batch", &self.brdf_pdf_batch),
            ("sample_brdf", &self.samples),
            ("sample_brdf_without_pdf", &self.samples_without_pdf),
            ("pdf_brdf", &self.pdfs),
        ]
    }
}

/// The old structs keep their layouts (the `_turning` calls take the gradient beside them),
/// and the new one has the layout the header declares.
#[test]
fn the_old_structs_keep_their_layouts() {
    assert_eq!(size_of::<GlintsFootprint>(), 48);
    assert_eq!(offset_of!(GlintsFootprint, center), 0);
    assert_eq!(offset_of!(GlintsFootprint, cov), 16);
    assert_eq!(offset_of!(GlintsFootprint, space), 40);
    assert_eq!(size_of::<GlintsPndfQuery>(), 72);
    assert_eq!(offset_of!(GlintsPndfQuery, half_vector), 48);
    assert_eq!(size_of::<GlintsBrdfQuery>(), 96);
    assert_eq!(offset_of!(GlintsBrdfQuery, wi), 48);
    assert_eq!(offset_of!(GlintsBrdfQuery, wo), 72);
    assert_eq!(size_of::<GlintsBrdfSampleQuery>(), 112);
    assert_eq!(offset_of!(GlintsBrdfSampleQuery, wo), 48);
    assert_eq!(offset_of!(GlintsBrdfSampleQuery, u), 72);
    assert_eq!(size_of::<GlintsBrdfSample>(), 64);

    assert_eq!(size_of::<GlintsPixelMotion>(), 136);
    assert_eq!(offset_of!(GlintsPixelMotion, struct_size), 0);
    assert_eq!(offset_of!(GlintsPixelMotion, footprint_dx), 8);
    assert_eq!(offset_of!(GlintsPixelMotion, point_dx), 40);
    assert_eq!(offset_of!(GlintsPixelMotion, view_dy), 112);
    let mut motion = GlintsPixelMotion {
        struct_size: 0,
        footprint_dx: [1.0; 2],
        ..Default::default()
    };
    // SAFETY: a writable struct.
    ok(unsafe { glints_pixel_motion_default(&mut motion) });
    assert_eq!(motion.struct_size, 136);
    assert_eq!(motion, GlintsPixelMotion::default());
    assert_eq!(motion.footprint_dx, [0.0; 2]);
}

/// A zero gradient (either sign of zero) answers exactly what the calls without a gradient
/// answer, for every method kind, in texels and in uv.
#[test]
fn a_zero_gradient_is_the_constant_half_vector_bit_for_bit() {
    for method in METHODS {
        let (m, _) = material(method);
        let (texel, uv, _) = footprints();
        for (space, fp) in [("texels", &texel), ("uv", &uv)] {
            let want = answers(m, fp, None);
            for zero in [[0.0; 4], [-0.0, 0.0, -0.0, -0.0]] {
                let got = answers(m, fp, Some(zero));
                for ((name, a), (_, b)) in got.fields().into_iter().zip(want.fields()) {
                    same_bits(a, b, &format!("{method:?} {space} {name}"));
                }
            }
            assert!(
                want.pndf.iter().any(|d| *d > 0.0),
                "{method:?}: no glint seen"
            );
        }
        release(m);
    }
}

/// With a gradient the calls answer what the Rust evaluator and conductor answer for the
/// footprint `with_half_vector_gradient` (bit for bit in texels; in uv, where the centre,
/// covariance and gradient are converted, to rounding), and not the constant answer.
#[test]
fn turning_queries_are_the_rust_evaluators_with_the_gradient() {
    for method in [
        GlintsMethod::Exact,
        GlintsMethod::Smooth,
        GlintsMethod::Auto,
    ] {
        let (m, rust) = material(method);
        let Material::Glint(conductor) = &rust else {
            unreachable!()
        };
        let (texel, uv, fp) = footprints();
        let (g_texel, g_uv) = gradients();
        let turned = fp
            .with_half_vector_gradient(DMat2::from_cols_array(&g_texel))
            .unwrap();
        let lookup = NdfLookup::Pndf(turned);
        let d = |s: DVec2| {
            conductor.evaluator.eval(&PndfQuery {
                footprint: turned,
                sigma_r: conductor.sigma_r,
                s,
            })
        };
        // The Rust answers, in the order `answers` makes the queries.
        let pndf: Vec<f64> = HALF_VECTORS
            .iter()
            .map(|h| {
                let h = unit(*h);
                d(DVec2::new(h.x, h.y))
            })
            .collect();
        let points: Vec<f64> = window()
            .chunks(2)
            .map(|p| d(DVec2::new(p[0], p[1])))
            .collect();
        let brdf: Vec<f64> = DIRECTIONS
            .iter()
            .flat_map(|&(wi, wo)| {
                let (wi, wo) = (unit(wi), unit(wo));
                let mut q = 0;
                let f = if wi.z > 0.0 && wo.z > 0.0 {
                    conductor.eval(wo, wi, &lookup, LightSpread::default(), &mut q)
                } else {
                    DVec3::ZERO
                };
                f.to_array()
            })
            .collect();
        let constant = answers(m, &texel, None);
        for (space, c_fp, g, rel) in [("texels", &texel, g_texel, 0.0), ("uv", &uv, g_uv, 1e-9)] {
            let got = answers(m, c_fp, Some(g));
            for (name, a, b) in [
                ("eval_pndf", &got.pndf, &pndf),
                ("eval_pndf_batch", &got.pndf_batch, &pndf),
                ("eval_brdf", &got.brdf, &brdf),
                ("eval_brdf_batch", &got.brdf_batch, &brdf),
            ] {
                for (a, b) in a.iter().zip(b) {
                    close(*a, *b, rel, &format!("{method:?} {space} {name}"));
                }
            }
            for (a, b) in got.brdf_pdf_batch[..brdf.len()].iter().zip(&brdf) {
                close(
                    *a,
                    *b,
                    rel,
                    &format!("{method:?} {space} eval_brdf_pdf_batch"),
                );
            }
            // The points call groups points into shared traversals: equal to rounding.
            for (a, b) in got.points.iter().zip(&points) {
                close(
                    *a,
                    *b,
                    rel.max(1e-12),
                    &format!("{method:?} {space} points"),
                );
            }
            assert_ne!(
                got.pndf, constant.pndf,
                "{method:?} {space}: the gradient changed nothing"
            );
            assert_ne!(
                got.brdf, constant.brdf,
                "{method:?} {space}: the gradient changed nothing"
            );
        }

        // Samples: the Rust sampler's for the footprint with the gradient, the pdf call's
        // density (the sampler draws n(x) − H (x − c)), and the same direction without pdf.
        let mut rng = Pcg32::new(5, 9);
        let (mut valid, mut differ) = (0, 0);
        for k in 0..300 {
            let wo = [0.3, -0.2, [1.0, 0.3][k % 2]];
            let u: [f64; GLINTS_BRDF_SAMPLE_DIMENSIONS] = std::array::from_fn(|_| rng.next_f64());
            let mut q = 0;
            let want = rust.sample(unit(wo), Some(&lookup), &mut HostUniforms::new(u), &mut q);
            for (c_fp, g, rel) in [(&texel, g_texel, 1e-12), (&uv, g_uv, 1e-9)] {
                let (mut s, mut t, mut plain) = (
                    GlintsBrdfSample::default(),
                    GlintsBrdfSample::default(),
                    GlintsBrdfSample::default(),
                );
                // SAFETY: a live handle and pointers of the documented lengths.
                unsafe {
                    let (wo, u, g) = (wo.as_ptr(), u.as_ptr(), g.as_ptr());
                    ok(glints_material_sample_brdf_turning(
                        m, c_fp, g, wo, u, &mut s,
                    ));
                    ok(glints_material_sample_brdf_without_pdf_turning(
                        m, c_fp, g, wo, u, &mut t,
                    ));
                    ok(glints_material_sample_brdf(m, c_fp, wo, u, &mut plain));
                }
                match want {
                    Some(w) if s.valid == 1 => {
                        valid += 1;
                        for (a, b) in s.wi.iter().zip(w.wi.to_array()) {
                            assert!((a - b).abs() <= rel, "sampled wi: {:?} vs {}", s.wi, w.wi);
                        }
                        close(s.pdf, w.pdf, rel.max(1e-12), "sample pdf");
                        let mut p = f64::NAN;
                        // SAFETY: as above.
                        ok(unsafe {
                            glints_material_pdf_brdf_turning(
                                m,
                                c_fp,
                                g.as_ptr(),
                                s.wi.as_ptr(),
                                wo.as_ptr(),
                                &mut p,
                            )
                        });
                        assert_eq!(p, s.pdf, "pdf_brdf_turning is the sample's density");
                        assert_eq!((t.valid, t.wi, t.pdf), (1, s.wi, 0.0));
                        differ += usize::from(s.wi != plain.wi);
                    }
                    // A sample on the edge of being lost may go either way in uv.
                    Some(_) => assert!(rel > 0.0, "a texel sample lost that Rust keeps"),
                    None => assert!(s.valid == 0 || rel > 0.0, "a sample Rust loses"),
                }
            }
        }
        assert!(valid > 300, "{method:?}: {valid} valid samples");
        assert!(
            differ > 150,
            "{method:?}: the gradient moved only {differ} samples"
        );
        release(m);
    }
}

/// The motion of a pinhole camera's pixel on the plane z = 0 (the tangent frame: +u along
/// +x, +v along +y, uv = (x, y)/2 + ½) towards a point light, filled as the header tells a
/// host to from its ray differentials (main and auxiliary rays `step` pixels apart), and the
/// half vector's disk point of the ray through film offset (a, b) pixels with its uv.
struct Camera {
    eye: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    light: Option<DVec3>,
}

impl Camera {
    fn new(light: Option<DVec3>) -> Self {
        let eye = DVec3::new(-0.3, -1.1, 1.5);
        let forward = (DVec3::new(0.1, 0.2, 0.0) - eye).normalize();
        let right = forward.cross(DVec3::Z).normalize();
        let up = right.cross(forward);
        Camera {
            eye,
            forward,
            right,
            up,
            light,
        }
    }

    /// The hit point, its uv and the unit direction towards the viewer through film offset
    /// (a, b) pixels (a pixel: 0.002 of the image plane at distance 1).
    fn hit(&self, a: f64, b: f64) -> (DVec3, DVec2, DVec3) {
        let d = self.forward + self.right * (a * 0.002) + self.up * (b * 0.002);
        let p = self.eye + d * (-self.eye.z / d.z);
        (p, DVec2::new(p.x, p.y) * 0.5 + 0.5, -d.normalize())
    }

    fn wi(&self, p: DVec3) -> (DVec3, f64) {
        match self.light {
            Some(l) => ((l - p).normalize(), (l - p).length()),
            None => (DVec3::new(0.3, 0.1, 1.0).normalize(), f64::INFINITY),
        }
    }

    /// The half vector's disk point through film offset (a, b), and the hit's uv.
    fn s(&self, a: f64, b: f64) -> (DVec2, DVec2) {
        let (p, uv, wo) = self.hit(a, b);
        let h = (wo + self.wi(p).0).normalize();
        (DVec2::new(h.x, h.y), uv)
    }

    /// The pixel's motion as a host fills it (uv per pixel), and wo, wi, the light distance.
    fn motion(&self, step: f64) -> (GlintsPixelMotion, [f64; 3], [f64; 3], f64) {
        let (p, uv, wo) = self.hit(0.0, 0.0);
        let (px, uvx, wox) = self.hit(step, 0.0);
        let (py, uvy, woy) = self.hit(0.0, step);
        let per = |v: DVec3| (v / step).to_array();
        let (wi, distance) = self.wi(p);
        let motion = GlintsPixelMotion {
            footprint_dx: ((uvx - uv) / step).to_array(),
            footprint_dy: ((uvy - uv) / step).to_array(),
            point_dx: per(px - p),
            point_dy: per(py - p),
            view_dx: per(wox - wo),
            view_dy: per(woy - wo),
            ..Default::default()
        };
        (motion, wo.to_array(), wi.to_array(), distance)
    }
}

fn helper(motion: &GlintsPixelMotion, wo: [f64; 3], wi: [f64; 3], distance: f64) -> [f64; 4] {
    let mut g = [f64::NAN; 4];
    // SAFETY: valid pointers of the documented lengths.
    ok(unsafe {
        glints_half_vector_gradient(motion, wo.as_ptr(), wi.as_ptr(), distance, g.as_mut_ptr())
    });
    g
}

/// The helper is `PixelMotion::half_vector_gradient` of the same numbers, bit for bit; it
/// matches central differences of neighbouring rays' half vectors in uv; texel motion gives
/// the same gradient per texel (`H_uv = H_texel · J`).
#[test]
fn the_helper_is_the_renderers_gradient_and_matches_neighbouring_rays() {
    for light in [Some(DVec3::new(0.6, -0.2, 0.9)), None] {
        let camera = Camera::new(light);
        let (motion, wo, wi, distance) = camera.motion(1e-3);
        let got = helper(&motion, wo, wi, distance);
        let v2 = DVec2::from_array;
        let v3 = DVec3::from_array;
        let rust = PixelMotion {
            texels: DMat2::from_cols(v2(motion.footprint_dx), v2(motion.footprint_dy)),
            points: [v3(motion.point_dx), v3(motion.point_dy)],
            views: [v3(motion.view_dx), v3(motion.view_dy)],
        }
        .half_vector_gradient(unit(wo), unit(wi), distance);
        same_bits(&got, &rust.to_cols_array(), "helper vs PixelMotion");

        // Central differences over ±e pixels: ds = H duv.
        let e = 1e-3;
        let diff = |a: f64, b: f64| {
            let (s1, uv1) = camera.s(a, b);
            let (s0, uv0) = camera.s(-a, -b);
            (s1 - s0, uv1 - uv0)
        };
        let ((dsa, dxa), (dsb, dxb)) = (diff(e, 0.0), diff(0.0, e));
        let want = DMat2::from_cols(dsa, dsb) * DMat2::from_cols(dxa, dxb).inverse();
        let h = DMat2::from_cols_array(&got);
        let err = (h - want)
            .to_cols_array()
            .iter()
            .fold(0f64, |m, v| m.max(v.abs()));
        let size = want
            .to_cols_array()
            .iter()
            .fold(0f64, |m, v| m.max(v.abs()));
        assert!(
            size > 0.0 && err <= 1e-4 * size,
            "{light:?}: {h:?} vs {want:?}"
        );

        // The same motion in texels: the gradient per texel, J = texels per uv.
        let j = uv_to_texel();
        let texel_motion = GlintsPixelMotion {
            footprint_dx: (j * v2(motion.footprint_dx)).to_array(),
            footprint_dy: (j * v2(motion.footprint_dy)).to_array(),
            ..motion
        };
        let per_texel = DMat2::from_cols_array(&helper(&texel_motion, wo, wi, distance));
        for (a, b) in (per_texel * j).to_cols_array().iter().zip(got) {
            close(*a, b, 1e-12, "per texel · J vs per uv");
        }
    }
    // No motion (the defaults): a zero gradient.
    let g = helper(
        &GlintsPixelMotion::default(),
        [0.0, 0.0, 1.0],
        [0.1, 0.0, 1.0],
        2.0,
    );
    same_bits(&g, &[0.0; 4], "the defaults");
}

/// A host that passes the helper's gradient with its uv footprint gets the BRDF the
/// renderer's own pixel lookup gives (`NdfLookup::PixelPndf` with the light's distance).
#[test]
fn a_host_with_the_helper_sees_the_renderers_pixel_brdf() {
    let (m, rust) = material(GlintsMethod::Exact);
    let Material::Glint(conductor) = &rust else {
        unreachable!()
    };
    let camera = Camera::new(Some(DVec3::new(0.6, -0.2, 0.9)));
    let (motion, wo, wi, distance) = camera.motion(1e-3);
    // The pixel's footprint: N(uv, σf² Juv Juvᵀ), σf = 0.5 pixel, the map placed so the
    // hit sees about a texel per pixel (uv scaled up 40 times).
    let scale = 40.0;
    let (_, uv, _) = camera.hit(0.0, 0.0);
    let juv = DMat2::from_cols(
        DVec2::from_array(motion.footprint_dx),
        DVec2::from_array(motion.footprint_dy),
    ) * scale;
    let cov_uv = juv * juv.transpose() * 0.25;
    let fp = GlintsFootprint {
        center: (uv * scale).to_array(),
        cov: [cov_uv.x_axis.x, cov_uv.x_axis.y, cov_uv.y_axis.y],
        space: GlintsSpace::Uv as u32,
    };
    let motion = GlintsPixelMotion {
        footprint_dx: juv.x_axis.to_array(),
        footprint_dy: juv.y_axis.to_array(),
        ..motion
    };
    let g = helper(&motion, wo, wi, distance);
    let mut f = [f64::NAN; 3];
    // SAFETY: a live handle and pointers of the documented lengths.
    ok(unsafe {
        glints_material_eval_brdf_turning(
            m,
            &fp,
            g.as_ptr(),
            wi.as_ptr(),
            wo.as_ptr(),
            f.as_mut_ptr(),
        )
    });

    let j = conductor.uv_to_texel();
    let texel_fp = Footprint::new(
        conductor.texel_position(DVec2::from_array(fp.center)),
        j * cov_uv * j.transpose(),
    )
    .unwrap();
    let pixel = PixelMotion {
        texels: j * juv,
        points: [
            DVec3::from_array(motion.point_dx),
            DVec3::from_array(motion.point_dy),
        ],
        views: [
            DVec3::from_array(motion.view_dx),
            DVec3::from_array(motion.view_dy),
        ],
    };
    let light = LightSpread {
        sigma: 0.0,
        distance,
    };
    let mut q = 0;
    let (wo, wi) = (unit(wo), unit(wi));
    let want = conductor.eval(
        wo,
        wi,
        &NdfLookup::PixelPndf(texel_fp, pixel),
        light,
        &mut q,
    );
    let constant = conductor.eval(wo, wi, &NdfLookup::Pndf(texel_fp), light, &mut q);
    for c in 0..3 {
        close(f[c], want[c], 1e-9, "C host vs the renderer's pixel lookup");
    }
    assert!(
        (want - constant).abs().max_element() > 1e-3 * want.max_element(),
        "the turning changed nothing: {want} vs {constant}"
    );
    release(m);
}

/// Huge, tiny and mixed-sign gradients answer finite values ≥ 0 (or are refused with a
/// message), for every method; samples are valid or lost, never NaN.
#[test]
fn extreme_gradients_answer_finite_values() {
    for method in METHODS {
        let (m, _) = material(method);
        let (texel, uv, _) = footprints();
        for g in [
            [1e300, -1e300, 1e300, 1e300],
            [1e-300, 0.0, -1e-300, 5e-324],
            [1e150, 0.0, 0.0, -1e150],
            [-3.0, 7.0, 1e6, -2e6],
            [f64::MAX, f64::MAX, f64::MAX, f64::MAX],
        ] {
            for fp in [&texel, &uv] {
                let what = format!("{method:?} {g:?} space {}", fp.space);
                let mut d = f64::NAN;
                let h = [0.1, -0.05, 1.0];
                // SAFETY: a live handle and pointers of the documented lengths.
                let code = unsafe {
                    glints_material_eval_pndf_turning(m, fp, g.as_ptr(), h.as_ptr(), &mut d)
                };
                if code != GlintsError::GLINTS_OK {
                    fails(code, BAD, "half_vector_gradient");
                    continue;
                }
                assert!(d.is_finite() && d >= 0.0, "{what}: D = {d}");
                let a = answers(m, fp, Some(g));
                for (name, v) in a.fields() {
                    // Sampled directions may have negative entries; everything else is ≥ 0.
                    let signed = name.starts_with("sample");
                    assert!(
                        v.iter().all(|x| x.is_finite() && (signed || *x >= 0.0)),
                        "{what} {name}: {v:?}"
                    );
                }
            }
        }
        release(m);
    }
}

/// A uv gradient whose texel form overflows (a material repeating once per 1e200 uv units
/// has 1e200 uv per texel) is refused, naming the gradient.
#[test]
fn a_gradient_that_overflows_in_texels_is_refused() {
    let normals = [[0.0f32, 0.0, 1.0]; 16];
    let mut map = null_mut();
    let desc = GlintsMaterialDesc {
        tiling: [1e-200, 1.0],
        ..Default::default()
    };
    let mut m = null_mut();
    let fp = GlintsFootprint {
        center: [0.5, 0.5],
        // 1e-100 texels² along x.
        cov: [1e300, 0.0, 1e-2],
        space: GlintsSpace::Uv as u32,
    };
    let (h, mut d) = ([0.0, 0.0, 1.0], -1.0);
    // SAFETY: a buffer of 4×4 packed normals, valid descs and out-pointers.
    unsafe {
        let data = normals.as_flattened().as_ptr();
        ok(glints_normal_map_new_from_buffer(
            data,
            4,
            4,
            3,
            0,
            null(),
            &mut map,
        ));
        ok(glints_material_new(map, &desc, &mut m));
        glints_normal_map_release(map);
        ok(glints_material_eval_pndf_turning(
            m,
            &fp,
            [1.0, 0.0, 0.0, 1.0].as_ptr(),
            h.as_ptr(),
            &mut d,
        ));
        assert!(d.is_finite() && d >= 0.0);
        d = -1.0;
        let huge = [1e200, 0.0, 0.0, 1.0];
        let e = glints_material_eval_pndf_turning(m, &fp, huge.as_ptr(), h.as_ptr(), &mut d);
        fails(
            e,
            BAD,
            "half_vector_gradient: [1e200, 0.0, 0.0, 1.0] overflows in texels",
        );
    }
    assert_eq!(d, -1.0);
    release(m);
}

/// One `_turning` call with valid other arguments, as a function of its gradient argument
/// (`count` = 2 for the batches); `true` when its output still holds the sentinel.
type Call<'a> = Box<dyn Fn(*const f64) -> (GlintsError, bool) + 'a>;

#[test]
fn bad_gradients_are_named_and_leave_outputs_untouched() {
    let (m, _) = material(GlintsMethod::Exact);
    let (fp, _, _) = footprints();
    let (h, pts) = ([0.0, 0.0, 1.0], [0.0, 0.1]);
    let (wi, wo) = ([0.1, 0.0, 1.0], [-0.1, 0.0, 1.0]);
    let u = [0.5; GLINTS_BRDF_SAMPLE_DIMENSIONS];
    let pq = [GlintsPndfQuery {
        footprint: fp,
        half_vector: h,
    }; 2];
    let bq = [GlintsBrdfQuery {
        footprint: fp,
        wi,
        wo,
    }; 2];
    let (h, pts, wi, wo, u) = (
        h.as_ptr(),
        pts.as_ptr(),
        wi.as_ptr(),
        wo.as_ptr(),
        u.as_ptr(),
    );
    let untouched = GlintsBrdfSample {
        valid: 7,
        ..Default::default()
    };
    // SAFETY (every call): a live handle and pointers of the documented lengths, the
    // gradient as each case gives it.
    let single: Vec<(&str, Call)> = vec![
        (
            "eval_pndf_turning",
            Box::new(|g| unsafe {
                let mut d = -1.0;
                (
                    glints_material_eval_pndf_turning(m, &fp, g, h, &mut d),
                    d == -1.0,
                )
            }),
        ),
        (
            "eval_pndf_points_turning",
            Box::new(|g| unsafe {
                let mut d = [-1.0];
                let e = glints_material_eval_pndf_points_turning(m, &fp, g, pts, 1, d.as_mut_ptr());
                (e, d == [-1.0])
            }),
        ),
        (
            "eval_brdf_turning",
            Box::new(|g| unsafe {
                let mut f = [-1.0; 3];
                let e = glints_material_eval_brdf_turning(m, &fp, g, wi, wo, f.as_mut_ptr());
                (e, f == [-1.0; 3])
            }),
        ),
        (
            "sample_brdf_turning",
            Box::new(|g| unsafe {
                let mut s = untouched;
                (
                    glints_material_sample_brdf_turning(m, &fp, g, wo, u, &mut s),
                    s == untouched,
                )
            }),
        ),
        (
            "sample_brdf_without_pdf_turning",
            Box::new(|g| unsafe {
                let mut s = untouched;
                let e = glints_material_sample_brdf_without_pdf_turning(m, &fp, g, wo, u, &mut s);
                (e, s == untouched)
            }),
        ),
        (
            "pdf_brdf_turning",
            Box::new(|g| unsafe {
                let mut p = -1.0;
                (
                    glints_material_pdf_brdf_turning(m, &fp, g, wi, wo, &mut p),
                    p == -1.0,
                )
            }),
        ),
    ];
    let batch: Vec<(&str, Call)> = vec![
        (
            "eval_pndf_batch_turning",
            Box::new(|g| unsafe {
                let mut d = [-1.0; 2];
                let e =
                    glints_material_eval_pndf_batch_turning(m, pq.as_ptr(), g, 2, d.as_mut_ptr());
                (e, d == [-1.0; 2])
            }),
        ),
        (
            "eval_brdf_batch_turning",
            Box::new(|g| unsafe {
                let mut f = [-1.0; 6];
                let e =
                    glints_material_eval_brdf_batch_turning(m, bq.as_ptr(), g, 2, f.as_mut_ptr());
                (e, f == [-1.0; 6])
            }),
        ),
        (
            "eval_brdf_pdf_batch_turning",
            Box::new(|g| unsafe {
                let (mut f, mut p) = ([-1.0; 6], [-1.0; 2]);
                let (fo, po) = (f.as_mut_ptr(), p.as_mut_ptr());
                let e = glints_material_eval_brdf_pdf_batch_turning(m, bq.as_ptr(), g, 2, fo, po);
                (e, f == [-1.0; 6] && p == [-1.0; 2])
            }),
        ),
    ];
    let (good, _) = gradients();
    let nan = [0.0, f64::NAN, 0.0, 0.0];
    let good_then_nan = [good, nan].concat();
    let misaligned = (good_then_nan.as_ptr() as *const u8)
        .wrapping_add(1)
        .cast::<f64>();
    for (calls, is_batch, name, bad) in [
        (&single, false, "`half_vector_gradient`", nan.as_ptr()),
        (
            &batch,
            true,
            "`half_vector_gradients`",
            good_then_nan.as_ptr(),
        ),
    ] {
        let bare = name.trim_matches('`');
        let not_finite = if is_batch {
            format!("{bare}[1]: [0.0, NaN, 0.0, 0.0] is not finite")
        } else {
            format!("{bare}: [0.0, NaN, 0.0, 0.0] is not finite")
        };
        for (call, f) in calls.iter() {
            for (g, code, needle) in [
                (null(), NULL, format!("{name} is null")),
                (bad, BAD, not_finite.clone()),
                (misaligned, BAD, format!("{name} is not aligned")),
            ] {
                let (e, untouched) = f(g);
                fails(e, code, &needle);
                assert!(untouched, "{call}: output written on failure");
                let prefix = format!("glints_material_{call}: ");
                assert!(last_message().starts_with(&prefix), "{}", last_message());
            }
            let (e, _) = f(good_then_nan.as_ptr());
            if is_batch {
                fails(e, BAD, "half_vector_gradients[1]");
            } else {
                ok(e);
            }
        }
    }
    // The footprint is checked before its gradient, as the arguments are ordered, and the
    // batches need no gradients for no queries.
    let bad_fp = GlintsFootprint {
        cov: [-1.0, 0.0, 1.0],
        ..fp
    };
    let mut d = -1.0;
    // SAFETY: as above.
    unsafe {
        let e = glints_material_eval_pndf_turning(m, &bad_fp, nan.as_ptr(), h, &mut d);
        fails(e, BAD, "glints_material_eval_pndf_turning: footprint: ");
        ok(glints_material_eval_pndf_batch_turning(
            m,
            null(),
            null(),
            0,
            null_mut(),
        ));
        ok(glints_material_eval_brdf_batch_turning(
            m,
            null(),
            null(),
            0,
            null_mut(),
        ));
        ok(glints_material_eval_brdf_pdf_batch_turning(
            m,
            null(),
            null(),
            0,
            null_mut(),
            null_mut(),
        ));
        let e = glints_material_eval_pndf_batch_turning(
            m,
            pq.as_ptr(),
            good.as_ptr(),
            usize::MAX / 8,
            &mut d,
        );
        fails(e, BAD, "overflow");
    }
    release(m);
}

/// The helper names every bad argument and field and leaves its output untouched; its
/// struct follows the desc-struct rule.
#[test]
fn bad_motions_are_named_and_leave_outputs_untouched() {
    let camera = Camera::new(Some(DVec3::new(0.6, -0.2, 0.9)));
    let (motion, wo, wi, distance) = camera.motion(1e-3);
    let mut out = [-1.0; 4];
    let (wo_p, wi_p, o) = (wo.as_ptr(), wi.as_ptr(), out.as_mut_ptr());
    let zero = [0.0; 3];
    let nan = [f64::NAN, 0.0, 1.0];
    let mut cases = vec![
        (null(), wo_p, wi_p, distance, o, NULL, "`motion` is null"),
        (
            &motion as *const _,
            null(),
            wi_p,
            distance,
            o,
            NULL,
            "`wo` is null",
        ),
        (&motion, wo_p, null(), distance, o, NULL, "`wi` is null"),
        (
            &motion,
            wo_p,
            wi_p,
            distance,
            null_mut(),
            NULL,
            "`out_gradient` is null",
        ),
        (&motion, zero.as_ptr(), wi_p, distance, o, BAD, "wo: "),
        (&motion, wo_p, nan.as_ptr(), distance, o, BAD, "wi: "),
    ];
    for d in [0.0, -1.0, f64::NAN, f64::NEG_INFINITY] {
        cases.push((&motion, wo_p, wi_p, d, o, BAD, "light_distance = "));
    }
    let bad = [
        GlintsPixelMotion {
            footprint_dx: [f64::NAN, 0.0],
            ..motion
        },
        GlintsPixelMotion {
            footprint_dy: [0.0, f64::INFINITY],
            ..motion
        },
        GlintsPixelMotion {
            point_dx: [0.0, 0.0, f64::NAN],
            ..motion
        },
        GlintsPixelMotion {
            point_dy: [f64::NEG_INFINITY, 0.0, 0.0],
            ..motion
        },
        GlintsPixelMotion {
            view_dx: [0.0, f64::NAN, 0.0],
            ..motion
        },
        GlintsPixelMotion {
            view_dy: [f64::INFINITY, 0.0, 0.0],
            ..motion
        },
        GlintsPixelMotion {
            struct_size: 8,
            ..motion
        },
    ];
    let fields = [
        "motion->footprint_dx = ",
        "motion->footprint_dy = ",
        "motion->point_dx = ",
        "motion->point_dy = ",
        "motion->view_dx = ",
        "motion->view_dy = ",
        "motion->struct_size = 8",
    ];
    for (b, field) in bad.iter().zip(fields) {
        cases.push((b, wo_p, wi_p, distance, o, BAD, field));
    }
    for (motion, wo, wi, d, o, code, needle) in cases {
        // SAFETY: pointers null or valid for the documented lengths.
        let e = unsafe { glints_half_vector_gradient(motion, wo, wi, d, o) };
        fails(e, code, needle);
        assert!(last_message().starts_with("glints_half_vector_gradient: "));
    }
    assert!(last_message().contains("glints_pixel_motion_default"));
    assert_eq!(out, [-1.0; 4], "untouched on failure");

    // A newer header's larger struct: accepted with a zero tail, else refused.
    #[repr(C)]
    struct Newer {
        motion: GlintsPixelMotion,
        extra: [u64; 2],
    }
    let mut newer = Newer {
        motion: GlintsPixelMotion {
            struct_size: 152,
            ..motion
        },
        extra: [0; 2],
    };
    let p = (&newer as *const Newer).cast::<GlintsPixelMotion>();
    // SAFETY: `p` is readable for its 152 bytes; valid pointers.
    ok(unsafe { glints_half_vector_gradient(p, wo_p, wi_p, distance, o) });
    same_bits(
        &out,
        &helper(&motion, wo, wi, distance),
        "a newer header's zero tail",
    );
    newer.extra[1] = 1;
    let (p, before) = ((&newer as *const Newer).cast::<GlintsPixelMotion>(), out);
    // SAFETY: as above.
    let e = unsafe { glints_half_vector_gradient(p, wo_p, wi_p, distance, o) };
    fails(e, BAD, "byte 144 is not zero");
    assert_eq!(out, before, "untouched on failure");
    // SAFETY: a null out-pointer is what is tested.
    let e = unsafe { glints_pixel_motion_default(null_mut()) };
    fails(e, NULL, "glints_pixel_motion_default: `out_motion` is null");
}
