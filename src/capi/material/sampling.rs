//! Sampling a material's BRDF through a footprint from the host's uniforms (one, a batch,
//! with or without the density), the density of a direction (one, a batch), and a batch
//! of BRDF values with their densities from one P-NDF query each.

use super::super::arguments::{answer_batch, member, unit, unit_vector, within};
use super::super::error::{guard, num, Failure, GlintsError};
use super::super::handle::{borrow, check_disjoint, check_out, slice, slice_mut, write_out};
use super::evaluation::{directions, GlintsBrdfQuery};
use super::footprint::{batch_gradients, FootprintArgs, GlintsFootprint, Gradient};
use super::glints_material::GlintsMaterial;
use crate::bsdf::{HostUniforms, Lobe, LobeSample, NdfLookup, BRDF_SAMPLE_DIMENSIONS};
use crate::ndf::Footprint;
use glam::DVec3;

/// Uniform random numbers `glints_material_sample_brdf` takes per sample: `u[0]` chooses the
/// lobe (specular or the Lambert base); `u[1]`, `u[2]` place the footprint position and
/// `u[3]`, `u[4]` the roughness offset (each pair mapped to two normals by Box–Muller), or
/// `u[1]`, `u[2]` give the cosine-weighted direction of the base.
pub const GLINTS_BRDF_SAMPLE_DIMENSIONS: usize = 5;
const _: () = assert!(GLINTS_BRDF_SAMPLE_DIMENSIONS == BRDF_SAMPLE_DIMENSIONS);

/// The lobe a BRDF sample came from. Values are stable across versions.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsLobe {
    /// The P-NDF conductor lobe.
    Specular = 0,
    /// The Lambert base (`desc.base_albedo`).
    Diffuse = 1,
}

/// One sampled direction from `glints_material_sample_brdf` (or
/// `glints_material_sample_brdf_without_pdf`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GlintsBrdfSample {
    /// Towards the light, unit, tangent frame, `wi[2] > 0` (zero when lost).
    pub wi: [f64; 3],
    /// `f(wo, wi)·cos θi / pdf`, RGB (every lobe of `f`; zero when lost): multiply the
    /// radiance arriving along `wi` by it. (Without pdf: the chosen lobe's share of `f`
    /// over the lobe's probability and density.)
    pub weight: [f64; 3],
    /// The solid-angle density (per steradian of `wi`) the direction was drawn with, > 0;
    /// equal to `glints_material_pdf_brdf` for `wi` (for MIS). Zero when lost, and from
    /// `glints_material_sample_brdf_without_pdf` (not computed).
    pub pdf: f64,
    /// A `GlintsLobe` value (0 when lost).
    pub lobe: u32,
    /// 1 for a sample, 0 for a lost one (contributes nothing; the other fields are zero).
    pub valid: u32,
}

/// One query for `glints_material_sample_brdf_batch`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct GlintsBrdfSampleQuery {
    /// The pixel footprint.
    pub footprint: GlintsFootprint,
    /// Towards the viewer, tangent frame (any nonzero length; glints normalises it).
    pub wo: [f64; 3],
    /// The sample's uniforms in [0, 1), as `glints_material_sample_brdf`'s `u`.
    pub u: [f64; GLINTS_BRDF_SAMPLE_DIMENSIONS],
}

/// The host's uniforms `u`, each finite and in `[0, 1)`. Messages name the entry.
fn uniforms(u: &[f64; BRDF_SAMPLE_DIMENSIONS]) -> Result<[f64; BRDF_SAMPLE_DIMENSIONS], Failure> {
    match u.iter().position(|x| !(0.0..1.0).contains(x)) {
        Some(i) => Err(Failure::invalid(format!(
            "[{i}] = {} must be in [0, 1)",
            num(u[i])
        ))),
        None => Ok(*u),
    }
}

impl GlintsMaterial {
    /// One BRDF sample for a validated footprint, unit `wo` and checked uniforms. The
    /// direction is drawn without `D`; its `pdf` and `f` are evaluated together (one P-NDF
    /// query) exactly as `glints_material_pdf_brdf` and `glints_material_eval_brdf` see the
    /// returned direction (renormalised), and the weight is `f·cos θi / pdf` of those; a
    /// sample whose pdf is not positive is lost. (A lobe cut off at its truncation, or a
    /// pdf near underflow, can change between a direction and its renormalised copy: found
    /// by fuzz/capi_sequence with `lod` at a footprint covariance of 1e300.)
    fn sample(
        &self,
        footprint: Footprint,
        wo: DVec3,
        u: [f64; BRDF_SAMPLE_DIMENSIONS],
    ) -> GlintsBrdfSample {
        let lookup = NdfLookup::Pndf(footprint);
        let sample = self
            .conductor()
            .sample_lobe(wo, &lookup, None, &mut HostUniforms::new(u))
            .and_then(|s| {
                let wi = unit_vector(s.wi)?;
                let (f, pdf) = self.brdf_and_pdf(footprint, wi, wo);
                let weight = f * (wi.z / pdf);
                (pdf > 0.0 && pdf.is_finite() && weight.is_finite())
                    .then_some(LobeSample { weight, ..s })
                    .map(|s| (s, pdf))
            });
        match sample {
            Some((s, pdf)) => brdf_sample(&s, pdf),
            None => GlintsBrdfSample::default(),
        }
    }

    /// One BRDF sample without its pdf (no P-NDF query): the lobe-by-lobe sample of
    /// [`crate::bsdf::GlintConductor::sample_lobe`], `pdf` 0.
    fn sample_without_pdf(
        &self,
        footprint: Footprint,
        wo: DVec3,
        u: [f64; BRDF_SAMPLE_DIMENSIONS],
    ) -> GlintsBrdfSample {
        self.conductor()
            .sample_lobe(
                wo,
                &NdfLookup::Pndf(footprint),
                None,
                &mut HostUniforms::new(u),
            )
            .map_or_else(GlintsBrdfSample::default, |s| brdf_sample(&s, 0.0))
    }

    /// The sampling density of `wi` for a validated footprint and unit directions.
    fn sample_pdf(&self, footprint: Footprint, wi: DVec3, wo: DVec3) -> f64 {
        let mut queries = 0;
        self.material
            .pdf(wo, wi, Some(&NdfLookup::Pndf(footprint)), &mut queries)
    }

    /// The BRDF `f(wo, wi)` (RGB, per steradian) and the sampling density of `wi` (per
    /// steradian) for a validated footprint and unit directions, from one `D`: each equal bit
    /// for bit to [`GlintsMaterial::brdf`] and [`GlintsMaterial::sample_pdf`], which take the
    /// same `D` (the material's default light spread, no light point) and the same formulas;
    /// `(0, 0)` unless both directions are above the surface.
    fn brdf_and_pdf(&self, footprint: Footprint, wi: DVec3, wo: DVec3) -> (DVec3, f64) {
        let mut queries = 0;
        self.material
            .eval_and_pdf(wo, wi, Some(&NdfLookup::Pndf(footprint)), &mut queries)
    }
}

/// The C record of a valid sample with density `pdf` (0: not computed).
fn brdf_sample(s: &LobeSample, pdf: f64) -> GlintsBrdfSample {
    GlintsBrdfSample {
        wi: s.wi.to_array(),
        weight: s.weight.to_array(),
        pdf,
        lobe: match s.lobe {
            Lobe::Specular => GlintsLobe::Specular as u32,
            Lobe::Diffuse => GlintsLobe::Diffuse as u32,
        },
        valid: 1,
    }
}

/// Draws a direction `wi` for the viewer direction `wo` from `material`'s BRDF seen through
/// `footprint`: the half vector exactly from the footprint's P-NDF (a position in the
/// footprint's Gaussian, its interpolated map normal, a Gaussian roughness offset `σr`),
/// mirrored about it; with a Lambert base, the base is chosen by `u[0]` with probability
/// `1 − p`, `p = clamp(F̄/(F̄ + b̄), 0.05, 0.95)` (`docs/sampling.md`). The random numbers
/// come from the host: `u` holds `GLINTS_BRDF_SAMPLE_DIMENSIONS` uniforms in [0, 1) from
/// its own sampler (QMC or pseudo-random), used in the documented order, so the same `u`
/// gives the same sample.
///
/// A **lost** sample (the direction would leave below the horizon, the half vector fell
/// outside the disk or faces away from `wo`, the footprint position landed on an invalid
/// texel, or `wo[2] ≤ 0`) is not an error: the call returns `GLINTS_OK` with
/// `out_sample->valid = 0` and every other field zero, and the path ends there (its
/// contribution is 0; the valid directions' density integrates to 1 − the lost probability,
/// so the estimate stays unbiased). Otherwise `valid = 1`, `weight = f·cos θi / pdf` and
/// `pdf` equals `glints_material_pdf_brdf(wi, wo)`. Makes one P-NDF query (`D` at the
/// returned direction, for `pdf` and the weight's `f`; drawing the direction needs none);
/// allocation-free except for the reference method; may run concurrently with any other
/// query on the same material. A host that does not weight BRDF samples against light
/// samples needs no pdf: `glints_material_sample_brdf_without_pdf` makes no P-NDF query.
///
/// `material`: borrowed. `footprint`: borrowed. `wo`: borrowed, 3 doubles (any nonzero
/// length). `u`: borrowed, `GLINTS_BRDF_SAMPLE_DIMENSIONS` doubles in [0, 1).
/// `out_sample`: borrowed, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_sample_brdf(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    wo: *const f64,
    u: *const f64,
    out_sample: *mut GlintsBrdfSample,
) -> GlintsError {
    guard("glints_material_sample_brdf", || {
        let gradient = Gradient::Constant;
        // SAFETY: the pointers as the contract above states.
        unsafe { sample_one(material, footprint, gradient, wo, u, out_sample, SAMPLE) }
    })
}

/// As `glints_material_sample_brdf`, with the half vector turning across the footprint by
/// `half_vector_gradient` (4 doubles, as `glints_material_eval_pndf_turning` takes them):
/// the specular lobe's half vector is drawn from that P-NDF exactly, the target at the
/// footprint position `x` being `n(x) − H (x − c)`, so `out_sample->pdf` equals
/// `glints_material_pdf_brdf_turning` with the same gradient, and the weight is
/// `f·cos θi / pdf` with `f` from `glints_material_eval_brdf_turning` with it. The direction
/// is not known before the draw, so the gradient is the host's choice for the sample: the
/// gradient of the mirror direction `(−wo[0], −wo[1], wo[2])` with no light point
/// (`light_distance` = +infinity) is a good one; pass the same gradient to
/// `glints_material_pdf_brdf_turning` when weighting light samples against this strategy.
/// A zero gradient gives `glints_material_sample_brdf`'s sample bit for bit. Lost samples,
/// cost and concurrency as for `glints_material_sample_brdf`.
///
/// `material`: borrowed. `footprint`: borrowed. `half_vector_gradient`: borrowed, 4 doubles.
/// `wo`: borrowed, 3 doubles. `u`: borrowed, `GLINTS_BRDF_SAMPLE_DIMENSIONS` doubles in
/// [0, 1). `out_sample`: borrowed, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_sample_brdf_turning(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    half_vector_gradient: *const f64,
    wo: *const f64,
    u: *const f64,
    out_sample: *mut GlintsBrdfSample,
) -> GlintsError {
    guard("glints_material_sample_brdf_turning", || {
        let gradient = Gradient::Turning(half_vector_gradient);
        // SAFETY: the pointers as the contract above states.
        unsafe { sample_one(material, footprint, gradient, wo, u, out_sample, SAMPLE) }
    })
}

/// Draws a direction as `glints_material_sample_brdf` does from the same `u` (the same
/// `wi` and lobe), without its density: no P-NDF query at all, for hosts that do not
/// combine BRDF samples with light samples by multiple importance sampling. The weight is
/// the chosen lobe's alone: `F(wi·h) G |wo·h| / (wo[2] cos θh) / p` for the specular lobe
/// (`D` cancels, so it is unbiased for the exact P-NDF whatever the method) and
/// `base_albedo / (1 − p)` for the base, `p` the specular lobe's probability; its mean over
/// `u` is the albedo, as the mixture weight's is. `out_sample->pdf` is 0 (not computed).
/// Lost samples as for `glints_material_sample_brdf` (except that the P-NDF's truncation
/// never loses one: `D` is not evaluated). Allocation-free; may run concurrently with any
/// other query on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `wo`: borrowed, 3 doubles (any nonzero
/// length). `u`: borrowed, `GLINTS_BRDF_SAMPLE_DIMENSIONS` doubles in [0, 1).
/// `out_sample`: borrowed, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_sample_brdf_without_pdf(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    wo: *const f64,
    u: *const f64,
    out_sample: *mut GlintsBrdfSample,
) -> GlintsError {
    guard("glints_material_sample_brdf_without_pdf", || {
        let gradient = Gradient::Constant;
        // SAFETY: the pointers as the contract above states.
        unsafe { sample_one(material, footprint, gradient, wo, u, out_sample, NO_PDF) }
    })
}

/// As `glints_material_sample_brdf_without_pdf`, with the half vector turning across the
/// footprint by `half_vector_gradient` (4 doubles, as `glints_material_eval_pndf_turning`
/// takes them): the same `wi` and lobe as `glints_material_sample_brdf_turning` draws from
/// the same `u` and gradient, no P-NDF query, `pdf` 0. A zero gradient gives
/// `glints_material_sample_brdf_without_pdf`'s sample bit for bit. Allocation-free; may run
/// concurrently with any other query on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `half_vector_gradient`: borrowed, 4 doubles.
/// `wo`: borrowed, 3 doubles. `u`: borrowed, `GLINTS_BRDF_SAMPLE_DIMENSIONS` doubles in
/// [0, 1). `out_sample`: borrowed, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_sample_brdf_without_pdf_turning(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    half_vector_gradient: *const f64,
    wo: *const f64,
    u: *const f64,
    out_sample: *mut GlintsBrdfSample,
) -> GlintsError {
    guard("glints_material_sample_brdf_without_pdf_turning", || {
        let gradient = Gradient::Turning(half_vector_gradient);
        // SAFETY: the pointers as the contract above states.
        unsafe { sample_one(material, footprint, gradient, wo, u, out_sample, NO_PDF) }
    })
}

/// How a single-sample call draws: with the pdf (one P-NDF query) or without.
type Draw =
    fn(&GlintsMaterial, Footprint, DVec3, [f64; BRDF_SAMPLE_DIMENSIONS]) -> GlintsBrdfSample;
const SAMPLE: Draw = GlintsMaterial::sample;
const NO_PDF: Draw = GlintsMaterial::sample_without_pdf;

/// The checks and conversions every single-sample call shares, then `draw` and the write.
///
/// # Safety
/// Each pointer is null or valid for the call: `material`, `footprint` and `out_sample` for
/// one value, `gradient` for 4 doubles, `wo` for 3, `u` for `GLINTS_BRDF_SAMPLE_DIMENSIONS`.
unsafe fn sample_one(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    gradient: Gradient<*const f64>,
    wo: *const f64,
    u: *const f64,
    out_sample: *mut GlintsBrdfSample,
    draw: Draw,
) -> Result<(), Failure> {
    check_out(out_sample, "out_sample")?;
    // SAFETY: each pointer is null or valid for the call (the caller's contract).
    let (m, fp, wo, u) = unsafe {
        (
            borrow(material, "material")?,
            FootprintArgs::borrow(footprint, gradient)?,
            borrow(wo.cast::<[f64; 3]>(), "wo")?,
            borrow(u.cast::<[f64; BRDF_SAMPLE_DIMENSIONS]>(), "u")?,
        )
    };
    let fp = m.query_footprint(fp)?;
    let wo = unit(wo).map_err(within("wo"))?;
    let u = uniforms(u).map_err(member("u"))?;
    let sample = draw(m, fp, wo, u);
    // SAFETY: checked non-null above.
    unsafe { write_out(out_sample, sample) };
    Ok(())
}

/// `out_samples[i]` = `glints_material_sample_brdf` for `queries[i]`, `i < count`. Every
/// query is validated before any is sampled; on failure the message names the first bad
/// index and `out_samples` is untouched. Lost samples have `valid = 0`. Allocation-free
/// except for the reference method; runs on the calling thread and may run concurrently
/// with other queries on the same material.
///
/// `material`: borrowed. `queries`: borrowed, `count` elements (may be null when `count` is
/// 0). `out_samples`: borrowed, `count` elements, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_sample_brdf_batch(
    material: *const GlintsMaterial,
    queries: *const GlintsBrdfSampleQuery,
    count: usize,
    out_samples: *mut GlintsBrdfSample,
) -> GlintsError {
    guard("glints_material_sample_brdf_batch", || {
        // SAFETY: the pointers as the contract above states.
        unsafe { sample_batch(material, queries, count, out_samples, SAMPLE) }
    })
}

/// `out_samples[i]` = `glints_material_sample_brdf_without_pdf` for `queries[i]`, `i <
/// count`: the directions and lobes `glints_material_sample_brdf_batch` draws from the same
/// queries, with the lobe's weight alone and `pdf` 0, and no P-NDF query at all (a drawn
/// direction lies where `D` is large, which makes `D` there the costliest query of all).
/// Validation, lost samples and concurrency as for `glints_material_sample_brdf_batch`;
/// allocation-free.
///
/// `material`: borrowed. `queries`: borrowed, `count` elements (may be null when `count` is
/// 0). `out_samples`: borrowed, `count` elements, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_sample_brdf_without_pdf_batch(
    material: *const GlintsMaterial,
    queries: *const GlintsBrdfSampleQuery,
    count: usize,
    out_samples: *mut GlintsBrdfSample,
) -> GlintsError {
    guard("glints_material_sample_brdf_without_pdf_batch", || {
        // SAFETY: the pointers as the contract above states.
        unsafe { sample_batch(material, queries, count, out_samples, NO_PDF) }
    })
}

/// The body of the two sample batches: every query checked, then `draw` on each.
///
/// # Safety
/// Each pointer is null or valid for the call and its length: `queries` and `out_samples`
/// `count` elements.
unsafe fn sample_batch(
    material: *const GlintsMaterial,
    queries: *const GlintsBrdfSampleQuery,
    count: usize,
    out_samples: *mut GlintsBrdfSample,
    draw: Draw,
) -> Result<(), Failure> {
    // SAFETY: each pointer is null or valid for the call and its length (contract).
    let (m, queries, out) = unsafe {
        (
            borrow(material, "material")?,
            slice(queries, count, "queries")?,
            slice_mut(out_samples, count, "out_samples")?,
        )
    };
    let checked = |i: usize, q: &GlintsBrdfSampleQuery| -> Result<_, Failure> {
        let at = |field: &str| format!("queries[{i}].{field}");
        let fp = FootprintArgs::of_batch(&q.footprint, Gradient::Constant, i);
        Ok((
            m.batch_footprint(fp, i)?,
            unit(&q.wo).map_err(|e| within(&at("wo"))(e))?,
            uniforms(&q.u).map_err(|e| member(&at("u"))(e))?,
        ))
    };
    answer_batch(queries, out, checked, |(fp, wo, u), o| {
        *o = draw(m, fp, wo, u)
    })
}

/// The solid-angle density (per steradian of `wi`) with which `glints_material_sample_brdf`
/// draws `wi` for `wo` through `footprint`: `p·D(h) cos θh / (4 |wo·h|) + (1 − p) cos θi/π`
/// (`p` = 1 without a base), with `D` from the material's method (one P-NDF query; the
/// exact sampling density for the exact method, that method's approximation otherwise).
/// 0 if either direction has `z ≤ 0`. What a host needs to weight its light samples
/// against BRDF sampling with multiple importance sampling. Allocation-free except for the
/// reference method; may run concurrently with any other query on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `wi`, `wo`: borrowed, 3 doubles each (any
/// nonzero length). `out_pdf`: borrowed, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_pdf_brdf(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    wi: *const f64,
    wo: *const f64,
    out_pdf: *mut f64,
) -> GlintsError {
    guard("glints_material_pdf_brdf", || {
        // SAFETY: the pointers as the contract above states.
        unsafe { pdf_brdf(material, footprint, Gradient::Constant, wi, wo, out_pdf) }
    })
}

/// The density with which `glints_material_sample_brdf_turning` draws `wi` for `wo` through
/// `footprint` with the gradient `half_vector_gradient` (4 doubles, as
/// `glints_material_eval_pndf_turning` takes them): `glints_material_pdf_brdf`'s formula
/// with `D` the turning P-NDF (one P-NDF query). Pass the gradient the BRDF samples are
/// drawn with (not the light sample's own) when weighting a light sample against BRDF
/// sampling. A zero gradient gives `glints_material_pdf_brdf`'s value bit for bit.
/// Allocation-free except for the reference method; may run concurrently with any other
/// query on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `half_vector_gradient`: borrowed, 4 doubles.
/// `wi`, `wo`: borrowed, 3 doubles each. `out_pdf`: borrowed, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_pdf_brdf_turning(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    half_vector_gradient: *const f64,
    wi: *const f64,
    wo: *const f64,
    out_pdf: *mut f64,
) -> GlintsError {
    guard("glints_material_pdf_brdf_turning", || {
        let gradient = Gradient::Turning(half_vector_gradient);
        // SAFETY: the pointers as the contract above states.
        unsafe { pdf_brdf(material, footprint, gradient, wi, wo, out_pdf) }
    })
}

/// The body of `glints_material_pdf_brdf` and its `_turning` form.
///
/// # Safety
/// Each pointer is null or valid for the call: `material`, `footprint` and `out_pdf` one
/// value, `gradient` 4 doubles, `wi` and `wo` 3 doubles.
unsafe fn pdf_brdf(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    gradient: Gradient<*const f64>,
    wi: *const f64,
    wo: *const f64,
    out_pdf: *mut f64,
) -> Result<(), Failure> {
    check_out(out_pdf, "out_pdf")?;
    // SAFETY: each pointer is null or valid for the call (contract above).
    let (m, fp, wi, wo) = unsafe {
        (
            borrow(material, "material")?,
            FootprintArgs::borrow(footprint, gradient)?,
            borrow(wi.cast::<[f64; 3]>(), "wi")?,
            borrow(wo.cast::<[f64; 3]>(), "wo")?,
        )
    };
    let fp = m.query_footprint(fp)?;
    let wi = unit(wi).map_err(within("wi"))?;
    let wo = unit(wo).map_err(within("wo"))?;
    let pdf = m.sample_pdf(fp, wi, wo);
    // SAFETY: checked non-null above.
    unsafe { write_out(out_pdf, pdf) };
    Ok(())
}

/// `out_pdfs[i]` = `glints_material_pdf_brdf` for `queries[i]`, `i < count`. Every query is
/// validated before any is evaluated; on failure the message names the first bad index and
/// `out_pdfs` is untouched. Allocation-free except for the reference method; runs on the
/// calling thread and may run concurrently with other queries on the same material.
///
/// `material`: borrowed. `queries`: borrowed, `count` elements (may be null when `count` is
/// 0). `out_pdfs`: borrowed, `count` doubles, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_pdf_brdf_batch(
    material: *const GlintsMaterial,
    queries: *const GlintsBrdfQuery,
    count: usize,
    out_pdfs: *mut f64,
) -> GlintsError {
    guard("glints_material_pdf_brdf_batch", || {
        // SAFETY: each pointer is null or valid for the call and its length (contract).
        let (m, queries, out) = unsafe {
            (
                borrow(material, "material")?,
                slice(queries, count, "queries")?,
                slice_mut(out_pdfs, count, "out_pdfs")?,
            )
        };
        let checked = |i: usize, q: &GlintsBrdfQuery| -> Result<_, Failure> {
            let fp = FootprintArgs::of_batch(&q.footprint, Gradient::Constant, i);
            Ok((m.batch_footprint(fp, i)?, directions(i, q)?))
        };
        answer_batch(queries, out, checked, |(fp, (wi, wo)), o| {
            *o = m.sample_pdf(fp, wi, wo)
        })
    })
}

/// `out_rgb[3i..3i+3]` = `f` as `glints_material_eval_brdf_batch` gives it and
/// `out_pdfs[i]` = the density as `glints_material_pdf_brdf_batch` gives it, for
/// `queries[i]`, `i < count`, bit for bit, from one P-NDF query per query instead of one
/// for each call: what next-event estimation with MIS needs of a light sample (`f` to shade
/// it, the BRDF's density to weight it). Every query is validated before any is evaluated;
/// on failure the message names the first bad index and neither output is touched.
/// Allocation-free for the exact and smooth methods; runs on the calling thread and may run
/// concurrently with other queries on the same material.
///
/// `material`: borrowed. `queries`: borrowed, `count` elements (may be null when `count` is
/// 0). `out_rgb`: borrowed, `3·count` doubles; `out_pdfs`: borrowed, `count` doubles, not
/// overlapping `out_rgb` (`GLINTS_ERROR_INVALID_ARGUMENT` naming both if it does); both
/// written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_brdf_pdf_batch(
    material: *const GlintsMaterial,
    queries: *const GlintsBrdfQuery,
    count: usize,
    out_rgb: *mut f64,
    out_pdfs: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_brdf_pdf_batch", || {
        let gradients = Gradient::Constant;
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_brdf_pdf_batch(material, queries, gradients, count, out_rgb, out_pdfs) }
    })
}

/// As `glints_material_eval_brdf_pdf_batch`, with the half vector turning across query
/// `i`'s footprint by `half_vector_gradients[4i..4i+4]` (as
/// `glints_material_eval_brdf_batch_turning` takes them): `out_rgb[3i..3i+3]` =
/// `glints_material_eval_brdf_batch_turning`'s `f` and `out_pdfs[i]` =
/// `glints_material_pdf_brdf_turning`'s density with that gradient, bit for bit, from one
/// P-NDF query per query (a zero gradient: `glints_material_eval_brdf_pdf_batch`'s values
/// bit for bit). `f` and the pdf share the gradient: where BRDF samples are drawn with
/// another gradient than a light sample's own, its MIS weight needs
/// `glints_material_pdf_brdf_turning` at the sampling gradient instead. Validation, cost and
/// concurrency as for `glints_material_eval_brdf_pdf_batch`.
///
/// `material`: borrowed. `queries`: borrowed, `count` elements. `half_vector_gradients`:
/// borrowed, `4·count` doubles (both may be null when `count` is 0). `out_rgb`: borrowed,
/// `3·count` doubles; `out_pdfs`: borrowed, `count` doubles, not overlapping `out_rgb`; both
/// written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_brdf_pdf_batch_turning(
    material: *const GlintsMaterial,
    queries: *const GlintsBrdfQuery,
    half_vector_gradients: *const f64,
    count: usize,
    out_rgb: *mut f64,
    out_pdfs: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_brdf_pdf_batch_turning", || {
        let gradients = Gradient::Turning(half_vector_gradients);
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_brdf_pdf_batch(material, queries, gradients, count, out_rgb, out_pdfs) }
    })
}

/// The body of `glints_material_eval_brdf_pdf_batch` and its `_turning` form.
///
/// # Safety
/// Each pointer is null or valid for the call and its length: `queries` `count` elements,
/// `gradients` `4·count` doubles, `out_rgb` `3·count` doubles, `out_pdfs` `count` doubles.
unsafe fn eval_brdf_pdf_batch(
    material: *const GlintsMaterial,
    queries: *const GlintsBrdfQuery,
    gradients: Gradient<*const f64>,
    count: usize,
    out_rgb: *mut f64,
    out_pdfs: *mut f64,
) -> Result<(), Failure> {
    let len = count
        .checked_mul(3)
        .ok_or_else(|| Failure::invalid(format!("count = {count} is too large")))?;
    // SAFETY: each pointer is null or valid for the call and its length (contract).
    let (m, queries, gradients) = unsafe {
        (
            borrow(material, "material")?,
            slice(queries, count, "queries")?,
            batch_gradients(gradients, count)?,
        )
    };
    // After `queries`, whose extent bounds `count`: a huge count is named as an overflow.
    check_disjoint((out_rgb, len, "out_rgb"), (out_pdfs, count, "out_pdfs"))?;
    // SAFETY: as above; the two outputs do not overlap (checked).
    let (rgb, pdfs) = unsafe {
        (
            slice_mut(out_rgb, len, "out_rgb")?,
            slice_mut(out_pdfs, count, "out_pdfs")?,
        )
    };
    let checked = |i: usize, q: &GlintsBrdfQuery| -> Result<_, Failure> {
        let fp = FootprintArgs::of_batch(&q.footprint, gradients, i);
        Ok((m.batch_footprint(fp, i)?, directions(i, q)?))
    };
    let outputs = rgb.chunks_exact_mut(3).zip(pdfs.iter_mut());
    answer_batch(queries, outputs, checked, |(fp, (wi, wo)), (rgb, pdf)| {
        let (f, p) = m.brdf_and_pdf(fp, wi, wo);
        rgb.copy_from_slice(&f.to_array());
        *pdf = p;
    })
}
