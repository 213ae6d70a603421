//! Evaluating a material through a footprint: the P-NDF `D` (one, a batch, many points),
//! the BRDF `f` (one, a batch) and the directional albedo.

use super::super::arguments::{answer_batch, unit, within};
use super::super::error::{guard, Failure, GlintsError};
use super::super::handle::{borrow, check_out, slice, slice_mut, write_out};
use super::footprint::{batch_gradients, FootprintArgs, GlintsFootprint, Gradient};
use super::glints_material::GlintsMaterial;
use crate::bsdf::{LightSpread, NdfLookup};
use crate::ndf::{Footprint, PndfQuery};
use glam::{DVec2, DVec3};

/// One P-NDF query for the batch call: a footprint and a tangent-space half vector.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct GlintsPndfQuery {
    /// The pixel footprint.
    pub footprint: GlintsFootprint,
    /// The half vector `(x, y, z)` in the tangent frame (x along +u, y along +v, z the
    /// geometric normal); any nonzero length, glints normalises it.
    pub half_vector: [f64; 3],
}

/// One BRDF query for the batch call: a footprint and the two tangent-space directions.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct GlintsBrdfQuery {
    /// The pixel footprint.
    pub footprint: GlintsFootprint,
    /// Towards the light, tangent frame (any nonzero length; glints normalises it).
    pub wi: [f64; 3],
    /// Towards the viewer, tangent frame (any nonzero length; glints normalises it).
    pub wo: [f64; 3],
}

// The point arrays of `glints_material_eval_pndf_points` are read as `DVec2` (two f64).
const _: () = assert!(
    std::mem::size_of::<DVec2>() == 16 && std::mem::align_of::<DVec2>() == 8,
    "DVec2 must be laid out as two doubles"
);

impl GlintsMaterial {
    /// `D` for a validated footprint and half vector (`None`: lower hemisphere, `D = 0`).
    #[inline]
    fn pndf(&self, footprint: Footprint, s: Option<DVec2>) -> f64 {
        match s {
            Some(s) => self.conductor().evaluator.eval(&PndfQuery {
                footprint,
                sigma_r: self.conductor().sigma_r,
                s,
            }),
            None => 0.0,
        }
    }

    /// The BRDF `f(wo, wi)` (RGB, per steradian) for a validated footprint and unit
    /// tangent-space directions; 0 unless both are above the surface.
    #[inline]
    fn brdf(&self, footprint: Footprint, wi: DVec3, wo: DVec3) -> DVec3 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return DVec3::ZERO;
        }
        let mut queries = 0;
        self.conductor().eval(
            wo,
            wi,
            &NdfLookup::Pndf(footprint),
            LightSpread::default(),
            &mut queries,
        )
    }
}

/// The disk point `(hx, hy)/|h|` of a tangent-space half vector; `None` when `hz ≤ 0`.
fn disk_point(h: &[f64; 3]) -> Result<Option<DVec2>, Failure> {
    let h = unit(h)?;
    Ok((h.z > 0.0).then(|| DVec2::new(h.x, h.y)))
}

/// The P-NDF `D(h)` of `material` seen through `footprint`, for the tangent-space half
/// vector `half_vector` (normalised by glints). `D` is per unit area of the projected disk,
/// which equals the microfacet NDF value `D(m)` in the solid-angle convention
/// (`∫ D(m) cos θm dω = 1` for a map without invalid texels). A half vector with `z ≤ 0`
/// gives 0. Allocation-free; may run concurrently with any other query on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `half_vector`: borrowed, 3 doubles, 8-byte
/// aligned.
/// `out_value`: borrowed, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_pndf(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    half_vector: *const f64,
    out_value: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_pndf", || {
        // SAFETY: the pointers as the contract above states.
        unsafe {
            eval_pndf(
                material,
                footprint,
                Gradient::Constant,
                half_vector,
                out_value,
            )
        }
    })
}

/// As `glints_material_eval_pndf`, with the half vector turning across the footprint:
/// `D = ∫ G_p(x) G_r(n(x) − s₀ − H (x − c)) dx`, `s₀` the disk point of `half_vector` (the
/// half vector at the footprint's centre `c`) and `H` = `half_vector_gradient`, 4 doubles
/// `[∂s/∂x, ∂t/∂x, ∂s/∂y, ∂t/∂y]`: how the half vector's disk coordinates `(s, t)` change
/// per texel (`GLINTS_SPACE_TEXELS`) or per unit of `(u, v)` (`GLINTS_SPACE_UV`) across the
/// footprint; `glints_half_vector_gradient` computes it from a pixel's ray differentials.
/// Every entry must be finite. A zero gradient gives `glints_material_eval_pndf`'s value
/// bit for bit. The `yan16` and `wu25` methods ignore the gradient (as published).
/// Allocation-free; may run concurrently with any other query on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `half_vector_gradient`: borrowed, 4 doubles.
/// `half_vector`: borrowed, 3 doubles. `out_value`: borrowed, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_pndf_turning(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    half_vector_gradient: *const f64,
    half_vector: *const f64,
    out_value: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_pndf_turning", || {
        let gradient = Gradient::Turning(half_vector_gradient);
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_pndf(material, footprint, gradient, half_vector, out_value) }
    })
}

/// The body of `glints_material_eval_pndf` and its `_turning` form.
///
/// # Safety
/// Each pointer is null or valid for the call: `material`, `footprint`, `out_value` for one
/// value, `gradient` for 4 doubles, `half_vector` for 3.
unsafe fn eval_pndf(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    gradient: Gradient<*const f64>,
    half_vector: *const f64,
    out_value: *mut f64,
) -> Result<(), Failure> {
    check_out(out_value, "out_value")?;
    // SAFETY: each pointer is null or valid for the call (the caller's contract).
    let (m, fp, h) = unsafe {
        (
            borrow(material, "material")?,
            FootprintArgs::borrow(footprint, gradient)?,
            borrow(half_vector.cast::<[f64; 3]>(), "half_vector")?,
        )
    };
    let fp = m.query_footprint(fp)?;
    let s = disk_point(h).map_err(within("half_vector"))?;
    let d = m.pndf(fp, s);
    // SAFETY: checked non-null above.
    unsafe { write_out(out_value, d) };
    Ok(())
}

/// `out_values[i]` = `D` for `queries[i]`, `i < count`, as `glints_material_eval_pndf`.
/// Every query is validated before any is evaluated; on failure the message names the first
/// bad index and `out_values` is untouched. Allocation-free; runs on the calling thread and
/// may run concurrently with other queries on the same material.
///
/// `material`: borrowed. `queries`: borrowed, `count` elements (may be null when `count` is
/// 0). `out_values`: borrowed, `count` doubles, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_pndf_batch(
    material: *const GlintsMaterial,
    queries: *const GlintsPndfQuery,
    count: usize,
    out_values: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_pndf_batch", || {
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_pndf_batch(material, queries, Gradient::Constant, count, out_values) }
    })
}

/// `out_values[i]` = `glints_material_eval_pndf_turning` for `queries[i]` with the gradient
/// `half_vector_gradients[4i..4i+4]`, `i < count`: the half vector turns across each query's
/// footprint (a zero gradient: `glints_material_eval_pndf_batch`'s value bit for bit). Every
/// query is validated before any is evaluated; on failure the message names the first bad
/// index and `out_values` is untouched. Allocation-free; runs on the calling thread and may
/// run concurrently with other queries on the same material.
///
/// `material`: borrowed. `queries`: borrowed, `count` elements. `half_vector_gradients`:
/// borrowed, `4·count` doubles (both may be null when `count` is 0). `out_values`: borrowed,
/// `count` doubles, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_pndf_batch_turning(
    material: *const GlintsMaterial,
    queries: *const GlintsPndfQuery,
    half_vector_gradients: *const f64,
    count: usize,
    out_values: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_pndf_batch_turning", || {
        let gradients = Gradient::Turning(half_vector_gradients);
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_pndf_batch(material, queries, gradients, count, out_values) }
    })
}

/// The body of `glints_material_eval_pndf_batch` and its `_turning` form.
///
/// # Safety
/// Each pointer is null or valid for the call and its length: `queries` and `out_values`
/// `count` elements, `gradients` `4·count` doubles.
unsafe fn eval_pndf_batch(
    material: *const GlintsMaterial,
    queries: *const GlintsPndfQuery,
    gradients: Gradient<*const f64>,
    count: usize,
    out_values: *mut f64,
) -> Result<(), Failure> {
    // SAFETY: each pointer is null or valid for the call and its length (contract).
    let (m, queries, gradients, out) = unsafe {
        (
            borrow(material, "material")?,
            slice(queries, count, "queries")?,
            batch_gradients(gradients, count)?,
            slice_mut(out_values, count, "out_values")?,
        )
    };
    let checked = |i: usize, q: &GlintsPndfQuery| -> Result<_, Failure> {
        Ok((
            m.batch_footprint(FootprintArgs::of_batch(&q.footprint, gradients, i), i)?,
            disk_point(&q.half_vector)
                .map_err(|e| within(&format!("queries[{i}].half_vector"))(e))?,
        ))
    };
    answer_batch(queries, out, checked, |(fp, s), o| *o = m.pndf(fp, s))
}

/// `out_values[i]` = `D` at the disk points `(points[2i], points[2i+1])` for one footprint:
/// the P-NDF as a function on the projected disk, `(s, t)` = the half vector's tangent-space
/// `(x, y)`. Points outside the unit disk are allowed (their value is the roughness tail).
/// Cheaper than the batch call when many points share a footprint. Allocation-free; may run
/// concurrently with other queries on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `points`: borrowed, `2·count` doubles,
/// 8-byte aligned (may be null when `count` is 0). `out_values`: borrowed, `count` doubles,
/// written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_pndf_points(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    points: *const f64,
    count: usize,
    out_values: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_pndf_points", || {
        let gradient = Gradient::Constant;
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_pndf_points(material, footprint, gradient, points, count, out_values) }
    })
}

/// As `glints_material_eval_pndf_points`, with the half vector turning across the
/// footprint by `half_vector_gradient` (4 doubles, as `glints_material_eval_pndf_turning`
/// takes them): each point `(s, t)` is the half vector's disk point at the footprint's
/// centre. A zero gradient gives `glints_material_eval_pndf_points`' values bit for bit.
/// Allocation-free; may run concurrently with other queries on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `half_vector_gradient`: borrowed, 4 doubles.
/// `points`: borrowed, `2·count` doubles, 8-byte aligned (may be null when `count` is 0).
/// `out_values`: borrowed, `count` doubles, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_pndf_points_turning(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    half_vector_gradient: *const f64,
    points: *const f64,
    count: usize,
    out_values: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_pndf_points_turning", || {
        let gradient = Gradient::Turning(half_vector_gradient);
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_pndf_points(material, footprint, gradient, points, count, out_values) }
    })
}

/// The body of `glints_material_eval_pndf_points` and its `_turning` form.
///
/// # Safety
/// Each pointer is null or valid for the call and its length: `material`, `footprint` one
/// value, `gradient` 4 doubles, `points` `2·count` doubles, `out_values` `count` doubles.
unsafe fn eval_pndf_points(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    gradient: Gradient<*const f64>,
    points: *const f64,
    count: usize,
    out_values: *mut f64,
) -> Result<(), Failure> {
    // SAFETY: each pointer is null or valid for the call and its length (contract); a
    // DVec2 is two f64 (asserted at compile time), so `2·count` doubles are `count` DVec2s.
    let (m, fp, points, out) = unsafe {
        (
            borrow(material, "material")?,
            FootprintArgs::borrow(footprint, gradient)?,
            slice(points.cast::<DVec2>(), count, "points")?,
            slice_mut(out_values, count, "out_values")?,
        )
    };
    let fp = m.query_footprint(fp)?;
    if let Some(i) = points.iter().position(|p| !p.is_finite()) {
        return Err(Failure::invalid(format!(
            "points[{}], points[{}] = {:?} is not finite",
            2 * i,
            2 * i + 1,
            points[i]
        )));
    }
    let c = m.conductor();
    c.evaluator.eval_many(&fp, c.sigma_r, points, out);
    Ok(())
}

/// The BRDF `f(wo, wi)` of `material` seen through `footprint`, RGB per steradian, **not**
/// multiplied by `cos θi`: `F(wi·h) G(wi, wo) D(h) / (4 cos θi cos θo) + base/π`, with
/// `h` the half vector, `D` the P-NDF (as `glints_material_eval_pndf`), `F` the desc's
/// Fresnel term, `G` its shadowing (or 1) and `base` its Lambert albedo. `wi` (towards the
/// light) and `wo` (towards the viewer) are in the tangent frame (x along +u, y along +v,
/// z the shading normal), any nonzero length (glints normalises them); if either has
/// `z ≤ 0` the value is 0. Allocation-free for the exact and smooth methods; may run
/// concurrently with any other query on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `wi`, `wo`: borrowed, 3 doubles each,
/// 8-byte aligned. `out_rgb`: borrowed, 3 doubles, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_brdf(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    wi: *const f64,
    wo: *const f64,
    out_rgb: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_brdf", || {
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_brdf(material, footprint, Gradient::Constant, wi, wo, out_rgb) }
    })
}

/// As `glints_material_eval_brdf`, with `D` the P-NDF of a half vector turning across the
/// footprint by `half_vector_gradient` (4 doubles, as `glints_material_eval_pndf_turning`
/// takes them): the gradient of this `wi` and `wo` and of the light `wi` points at, from
/// `glints_half_vector_gradient`. A zero gradient gives `glints_material_eval_brdf`'s value
/// bit for bit. Allocation-free for the exact and smooth methods; may run concurrently with
/// any other query on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `half_vector_gradient`: borrowed, 4 doubles.
/// `wi`, `wo`: borrowed, 3 doubles each. `out_rgb`: borrowed, 3 doubles, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_brdf_turning(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    half_vector_gradient: *const f64,
    wi: *const f64,
    wo: *const f64,
    out_rgb: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_brdf_turning", || {
        let gradient = Gradient::Turning(half_vector_gradient);
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_brdf(material, footprint, gradient, wi, wo, out_rgb) }
    })
}

/// The body of `glints_material_eval_brdf` and its `_turning` form.
///
/// # Safety
/// Each pointer is null or valid for the call: `material`, `footprint` one value,
/// `gradient` 4 doubles, `wi`, `wo` and `out_rgb` 3 doubles.
unsafe fn eval_brdf(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    gradient: Gradient<*const f64>,
    wi: *const f64,
    wo: *const f64,
    out_rgb: *mut f64,
) -> Result<(), Failure> {
    // SAFETY: each pointer is null or valid for the call (contract above).
    let (m, fp, wi, wo, out) = unsafe {
        (
            borrow(material, "material")?,
            FootprintArgs::borrow(footprint, gradient)?,
            borrow(wi.cast::<[f64; 3]>(), "wi")?,
            borrow(wo.cast::<[f64; 3]>(), "wo")?,
            slice_mut(out_rgb, 3, "out_rgb")?,
        )
    };
    let fp = m.query_footprint(fp)?;
    let wi = unit(wi).map_err(within("wi"))?;
    let wo = unit(wo).map_err(within("wo"))?;
    out.copy_from_slice(&m.brdf(fp, wi, wo).to_array());
    Ok(())
}

/// `out_rgb[3i..3i+3]` = `f` for `queries[i]`, `i < count`, as `glints_material_eval_brdf`.
/// Every query is validated before any is evaluated; on failure the message names the first
/// bad index and `out_rgb` is untouched. Allocation-free for the exact and smooth methods;
/// runs on the calling thread and may run concurrently with other queries on the same
/// material.
///
/// `material`: borrowed. `queries`: borrowed, `count` elements (may be null when `count` is
/// 0). `out_rgb`: borrowed, `3·count` doubles, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_brdf_batch(
    material: *const GlintsMaterial,
    queries: *const GlintsBrdfQuery,
    count: usize,
    out_rgb: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_brdf_batch", || {
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_brdf_batch(material, queries, Gradient::Constant, count, out_rgb) }
    })
}

/// `out_rgb[3i..3i+3]` = `glints_material_eval_brdf_turning` for `queries[i]` with the
/// gradient `half_vector_gradients[4i..4i+4]`, `i < count` (a zero gradient:
/// `glints_material_eval_brdf_batch`'s value bit for bit). Every query is validated before
/// any is evaluated; on failure the message names the first bad index and `out_rgb` is
/// untouched. Allocation-free for the exact and smooth methods; runs on the calling thread
/// and may run concurrently with other queries on the same material.
///
/// `material`: borrowed. `queries`: borrowed, `count` elements. `half_vector_gradients`:
/// borrowed, `4·count` doubles (both may be null when `count` is 0). `out_rgb`: borrowed,
/// `3·count` doubles, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_eval_brdf_batch_turning(
    material: *const GlintsMaterial,
    queries: *const GlintsBrdfQuery,
    half_vector_gradients: *const f64,
    count: usize,
    out_rgb: *mut f64,
) -> GlintsError {
    guard("glints_material_eval_brdf_batch_turning", || {
        let gradients = Gradient::Turning(half_vector_gradients);
        // SAFETY: the pointers as the contract above states.
        unsafe { eval_brdf_batch(material, queries, gradients, count, out_rgb) }
    })
}

/// The body of `glints_material_eval_brdf_batch` and its `_turning` form.
///
/// # Safety
/// Each pointer is null or valid for the call and its length: `queries` `count` elements,
/// `gradients` `4·count` doubles, `out_rgb` `3·count` doubles.
unsafe fn eval_brdf_batch(
    material: *const GlintsMaterial,
    queries: *const GlintsBrdfQuery,
    gradients: Gradient<*const f64>,
    count: usize,
    out_rgb: *mut f64,
) -> Result<(), Failure> {
    let len = count
        .checked_mul(3)
        .ok_or_else(|| Failure::invalid(format!("count = {count} is too large")))?;
    // SAFETY: each pointer is null or valid for the call and its length (contract).
    let (m, queries, gradients, out) = unsafe {
        (
            borrow(material, "material")?,
            slice(queries, count, "queries")?,
            batch_gradients(gradients, count)?,
            slice_mut(out_rgb, len, "out_rgb")?,
        )
    };
    let checked = |i: usize, q: &GlintsBrdfQuery| -> Result<_, Failure> {
        let fp = FootprintArgs::of_batch(&q.footprint, gradients, i);
        Ok((m.batch_footprint(fp, i)?, directions(i, q)?))
    };
    answer_batch(
        queries,
        out.chunks_exact_mut(3),
        checked,
        |(fp, (wi, wo)), o| o.copy_from_slice(&m.brdf(fp, wi, wo).to_array()),
    )
}

/// Query `i`'s unit `wi` and `wo`; messages name `queries[i].wi` or `.wo`.
pub(super) fn directions(i: usize, q: &GlintsBrdfQuery) -> Result<(DVec3, DVec3), Failure> {
    let at = |field: &str| format!("queries[{i}].{field}");
    Ok((
        unit(&q.wi).map_err(|e| within(&at("wi"))(e))?,
        unit(&q.wo).map_err(|e| within(&at("wo"))(e))?,
    ))
}

/// The directional albedo `∫ f(wo, wi) cos θi dωi` of `material` seen through `footprint`
/// (RGB, in [0, 1] up to the base): the reflected fraction of uniform incident light, for
/// Russian roulette and energy checks. The base albedo plus the specular lobe's mean sample
/// weight over a fixed 4096-point Halton rule (deterministic; within about 2e-3 of the true
/// integral; no P-NDF query, 4096 map-normal lookups). 0 for `wo[2] ≤ 0`. Allocation-free;
/// may run concurrently with any other query on the same material.
///
/// `material`: borrowed. `footprint`: borrowed. `wo`: borrowed, 3 doubles (any nonzero
/// length). `out_rgb`: borrowed, 3 doubles, written on success.
#[no_mangle]
pub unsafe extern "C" fn glints_material_albedo(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    wo: *const f64,
    out_rgb: *mut f64,
) -> GlintsError {
    guard("glints_material_albedo", || {
        // SAFETY: each pointer is null or valid for the call (contract above).
        let (m, fp, wo, out) = unsafe {
            (
                borrow(material, "material")?,
                borrow(footprint, "footprint")?,
                borrow(wo.cast::<[f64; 3]>(), "wo")?,
                slice_mut(out_rgb, 3, "out_rgb")?,
            )
        };
        let fp = m.footprint(fp).map_err(within("footprint"))?;
        let wo = unit(wo).map_err(within("wo"))?;
        let albedo = m.material.albedo(wo, Some(&NdfLookup::Pndf(fp)));
        out.copy_from_slice(&albedo.to_array());
        Ok(())
    })
}
