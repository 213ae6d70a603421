//! How to build a glint material: the method, the metal and every parameter
//! (`GlintsMaterialDesc`), and their checks.

use super::super::arguments::{albedo, member};
use super::super::error::{guard, num, Failure, GlintsError};
use super::super::handle::{read_versioned_desc, write_desc_sized};
use crate::bsdf::{ComplexIor, GlintConductor, Metal, UvTransform};
use crate::limits::{
    uv_transform_rows, MAX_REFERENCE_SAMPLES, MAX_SUBDIV, MAX_TOLERANCE, MIN_KAPPA, MIN_SIGMA_R,
    MIN_TOLERANCE,
};
use crate::ndf::method::{Method, MethodOptions};
use crate::ndf::{NormalMap, PndfConfig};
use glam::{DVec2, DVec3};
use std::sync::Arc;

/// How a material evaluates its P-NDF. Values are stable across versions: 3 and 4 were never
/// assigned and stay free (passing them is an error), since values are never renumbered.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsMethod {
    /// Exact integration over the triangles of the interpolated normal field (Owen's T),
    /// with quadtree pruning at `kappa_p`, `kappa_r`: the accurate method. Allocation-free.
    Exact = 0,
    /// Monte Carlo over `reference_samples` footprint samples from `seed`: the unbiased
    /// ground truth, slow, for validation only (allocates per query).
    Reference = 1,
    /// The exact method's structure with Yan et al. 2014's piecewise-quadratic `erf`
    /// (about 1e-2 relative error): the published baseline. Allocation-free.
    Yan14 = 2,
    /// One anisotropic Gaussian lobe from the footprint's normal moments (O(1) per query via
    /// a moment pyramid; no glints, right only when the footprint covers many features).
    Smooth = 5,
    /// Per query, `smooth` where its proven error bound is under `tolerance` (relative to
    /// the footprint's peak `D`), else `exact` within `tolerance`: the default.
    /// Allocation-free.
    Auto = 6,
    /// `exact` with least-squares linear patches where a node's footprint share ×
    /// (residual/σr)² is at most `lod_threshold` (0 = exact). Allocation-free.
    Lod = 7,
    /// Yan et al. 2016's position-normal Gaussian elements, 4×4 per texel (a peer's
    /// method; footprints beyond 3σ = 128 texels fall back to `smooth`).
    Yan16 = 8,
    /// Wu et al. 2025's position-normal manifold without intrinsic roughness (a peer's
    /// method; ignores `sigma_r`, drops the delta of flat regions).
    Wu25 = 9,
    /// Position × normal Gaussian lobes of the prefiltered pyramid at the level matching the
    /// footprint, within `tolerance` (footprints whose minor standard deviation is under 16
    /// texels: `exact` within `tolerance`). Accurate where the lobes are narrow against
    /// `sigma_r`. The pyramid is built on first touch, per region, and kept (up to 512 MiB
    /// for the process): queries allocate and lock while they build it. `auto` answers from
    /// it with `prefilter` on.
    Prefiltered = 10,
}

impl GlintsMethod {
    /// The method a C value names (values are stable; an unknown value is an error).
    fn from_c(value: u32) -> Result<Method, Failure> {
        Ok(match value {
            v if v == GlintsMethod::Exact as u32 => Method::Exact,
            v if v == GlintsMethod::Reference as u32 => Method::Reference,
            v if v == GlintsMethod::Smooth as u32 => Method::Smooth,
            v if v == GlintsMethod::Yan14 as u32 => Method::Yan14,
            v if v == GlintsMethod::Auto as u32 => Method::Auto,
            v if v == GlintsMethod::Lod as u32 => Method::Lod,
            v if v == GlintsMethod::Yan16 as u32 => Method::Yan16,
            v if v == GlintsMethod::Wu25 as u32 => Method::Wu25,
            v if v == GlintsMethod::Prefiltered as u32 => Method::Prefiltered,
            v => {
                return Err(Failure::invalid(format!(
                    "method = {v} is not a GlintsMethod (0 exact, 1 reference, 2 yan14, \
                     5 smooth, 6 auto, 7 lod, 8 yan16, 9 wu25, 10 prefiltered)"
                )))
            }
        })
    }
}

/// How `glints_scene_render` takes a camera pixel's half vector across its footprint on a
/// glint material (the scene file's `half_vector`). Values are stable across versions.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsHalfVector {
    /// The half vector turns across the footprint as the pixel's rays move (its gradient
    /// from the camera's ray differentials, per light): the default.
    Turning = 0,
    /// One half vector for the whole footprint (Yan et al. 2014's model).
    Constant = 1,
}

impl GlintsHalfVector {
    /// Whether the C value `value` turns the half vector (an unknown value is an error).
    fn turns(value: u32) -> Result<bool, Failure> {
        match value {
            v if v == GlintsHalfVector::Turning as u32 => Ok(true),
            v if v == GlintsHalfVector::Constant as u32 => Ok(false),
            v => Err(Failure::invalid(format!(
                "half_vector = {v} is not a GlintsHalfVector (0 turning, 1 constant)"
            ))),
        }
    }
}

/// A conductor's complex index of refraction: a preset metal or explicit values. Values are
/// stable across versions.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsMetal {
    /// Aluminium (RGB `η + iκ` at 650, 550, 450 nm, as every preset).
    Aluminium = 0,
    /// Silver.
    Silver = 1,
    /// Gold.
    Gold = 2,
    /// Copper.
    Copper = 3,
    /// Chromium.
    Chromium = 4,
    /// Iron.
    Iron = 5,
    /// The `eta` and `k` of the `GlintsFresnel` (finite, `eta` > 0, `k` ≥ 0).
    Custom = 100,
}

/// The Fresnel term of a conductor: unpolarised reflectance of `eta + i·k` per RGB channel,
/// relative to air.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlintsFresnel {
    /// A `GlintsMetal` value.
    pub metal: u32,
    /// `GLINTS_METAL_CUSTOM`: real part `η` per channel (R, G, B).
    pub eta: [f64; 3],
    /// `GLINTS_METAL_CUSTOM`: extinction `κ` per channel (R, G, B).
    pub k: [f64; 3],
}

impl Default for GlintsFresnel {
    fn default() -> Self {
        GlintsFresnel {
            metal: GlintsMetal::Aluminium as u32,
            eta: [0.0; 3],
            k: [0.0; 3],
        }
    }
}

impl GlintsFresnel {
    /// The index of refraction this names. Messages name the field, not the argument.
    pub(crate) fn ior(&self) -> Result<ComplexIor, Failure> {
        let metal = match self.metal {
            0 => Metal::Aluminium,
            1 => Metal::Silver,
            2 => Metal::Gold,
            3 => Metal::Copper,
            4 => Metal::Chromium,
            5 => Metal::Iron,
            100 => {
                let ok = |v: &[f64; 3], min_ok: fn(f64) -> bool| {
                    v.iter().all(|x| x.is_finite() && min_ok(*x))
                };
                if !ok(&self.eta, |x| x > 0.0) || !ok(&self.k, |x| x >= 0.0) {
                    return Err(Failure::invalid(format!(
                        "eta = {:?}, k = {:?}: need finite eta > 0 and k ≥ 0",
                        self.eta, self.k
                    )));
                }
                return Ok(ComplexIor {
                    eta: DVec3::from_array(self.eta),
                    k: DVec3::from_array(self.k),
                });
            }
            v => {
                return Err(Failure::invalid(format!(
                    "metal = {v} is not a GlintsMetal (0 aluminium, 1 silver, 2 gold, \
                     3 copper, 4 chromium, 5 iron, 100 custom)"
                )))
            }
        };
        Ok(metal.ior())
    }
}

/// How to build a glint material. Fill with `glints_material_desc_default`, then change
/// fields.
///
/// Version 2 appended `prefilter`, `half_vector` and `uv_transform`; version 1 (the fields
/// up to `wu25_lod_threshold`, `GLINTS_MATERIAL_DESC_SIZE_V1` bytes) is still taken.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct GlintsMaterialDesc {
    /// `sizeof(GlintsMaterialDesc)` as the caller's header declares it, set by
    /// `glints_material_desc_default`. `GLINTS_MATERIAL_DESC_SIZE_V1` (a version-1 header's)
    /// is read with the later fields at their defaults; other smaller sizes are refused, a
    /// larger one (newer header) accepted only if its extra bytes are zero (see the
    /// conventions).
    pub struct_size: u32,
    /// A `GlintsMethod` value.
    pub method: u32,
    /// Intrinsic roughness `σr` in disk units, in [0, 1) (0: the normal field's own density): the
    /// standard deviation of the Gaussian every microfacet normal is blurred by.
    pub sigma_r: f64,
    /// Exact and reference: sub-cells per texel side of the interpolated mesh, in [1, 8].
    pub subdivision: u32,
    /// Exact: footprint cut-off in standard deviations (finite, ≥ `GLINTS_MIN_KAPPA` = 1;
    /// above `GLINTS_MAX_KAPPA` = 40 it acts as 40, the same answer in double precision).
    pub kappa_p: f64,
    /// Exact: roughness cut-off in multiples of `sigma_r` (finite, ≥ `GLINTS_MIN_KAPPA`;
    /// above `GLINTS_MAX_KAPPA` it acts as `GLINTS_MAX_KAPPA`).
    pub kappa_r: f64,
    /// Reference: footprint samples per query, in [1, `GLINTS_MAX_REFERENCE_SAMPLES`] (1e8);
    /// ignored by the other methods.
    pub reference_samples: u64,
    /// Reference: random seed (the same seed gives the same values).
    pub seed: u64,
    /// BRDF: the conductor's Fresnel term.
    pub fresnel: GlintsFresnel,
    /// BRDF: nonzero for Smith shadowing–masking (Beckmann at the map's RMS slope widened by
    /// `sigma_r`), 0 for `G = 1`.
    pub shadowing: u32,
    /// BRDF: albedo of a Lambert base added to the specular lobe (RGB, finite, in
    /// [0, `GLINTS_MAX_RADIANCE`]; 0 for a bare metal).
    pub base_albedo: [f64; 3],
    /// Map repeats per unit of texture coordinate along `u` and `v` (finite, > 0): a UV
    /// footprint and scene rendering place the texel at `x = u·W·tiling[0]`,
    /// `y = (1 − v)·H·tiling[1]`.
    pub tiling: [f64; 2],
    /// Auto: error tolerance relative to the footprint's peak `D`, in (0.001, 1); default
    /// 0.01.
    pub tolerance: f64,
    /// Lod: threshold `θ` (finite, ≥ 0; 0 is exact); default 0.001.
    pub lod_threshold: f64,
    /// Wu25: cluster threshold `θ` (finite, ≥ 0; 0 is the exact manifold): a 2^k-cell block
    /// whose least-squares linear fit has RMS residual `< θ·σu·σv` (footprint standard
    /// deviations in texels) replaces its triangles; default 0.004.
    pub wu25_lod_threshold: f64,
    /// Auto (version 2): nonzero to also answer footprints of at least 16 texels (minor
    /// standard deviation) from the prefiltered pyramid where its check allows, as
    /// `GLINTS_METHOD_PREFILTERED` builds it (queries then allocate and lock while they build
    /// it); default 0. Ignored by the other methods.
    pub prefilter: u32,
    /// Version 2: a `GlintsHalfVector` value, how `glints_scene_render` takes a camera
    /// pixel's half vector on this material; default `GLINTS_HALF_VECTOR_TURNING`. The query
    /// calls do not read it: the constant calls hold the half vector constant, the
    /// `_turning` calls turn it by the gradient they are given.
    pub half_vector: u32,
    /// Version 2: rows `[a, b, c]`, `[d, e, f]` of the affine map of `(u, 1 − v)` applied
    /// before `tiling`: a UV footprint and scene rendering place the texel at
    /// `(W·s, H·t)`, `(s, t) = tiling ⊙ (A·(u, 1 − v) + (c, f))`, `A = [[a, b], [d, e]]`, and
    /// map the footprint with `A`. Every entry finite and within ±1e4, `A` invertible
    /// (`|det A| > 1e-9·max|aᵢⱼ|²`); default the identity `[[1, 0, 0], [0, 1, 0]]`.
    pub uv_transform: [[f64; 3]; 2],
}

/// `struct_size` of a version-1 `GlintsMaterialDesc` (the fields up to
/// `wu25_lod_threshold`), which `glints_material_new` still takes, the version-2 fields at
/// their defaults.
pub const GLINTS_MATERIAL_DESC_SIZE_V1: u32 = 184;
const _: () = assert!(
    std::mem::offset_of!(GlintsMaterialDesc, prefilter) == GLINTS_MATERIAL_DESC_SIZE_V1 as usize
);

/// The earlier versions' sizes of `GlintsMaterialDesc` the library takes.
const EARLIER_SIZES: [u32; 1] = [GLINTS_MATERIAL_DESC_SIZE_V1];

impl GlintsMaterialDesc {
    /// Reads the caller's desc at `desc` (named `desc`) by its `struct_size`: this
    /// version's, an earlier version's (the later fields at their defaults) or a newer
    /// header's (its extra bytes zero).
    ///
    /// # Safety
    /// `desc` is null or readable for its `struct_size` bytes.
    pub(super) unsafe fn read(desc: *const GlintsMaterialDesc) -> Result<Self, Failure> {
        // SAFETY: the caller's contract; the desc is plain data.
        unsafe { read_versioned_desc(desc, "desc", "glints_material_desc_default", &EARLIER_SIZES) }
    }
}

impl Default for GlintsMaterialDesc {
    fn default() -> Self {
        let config = PndfConfig::default();
        GlintsMaterialDesc {
            struct_size: std::mem::size_of::<GlintsMaterialDesc>() as u32,
            method: GlintsMethod::Auto as u32,
            sigma_r: 0.01,
            subdivision: config.subdiv,
            kappa_p: config.kappa_p,
            kappa_r: config.kappa_r,
            reference_samples: 1 << 16,
            seed: 0,
            fresnel: GlintsFresnel::default(),
            shadowing: 1,
            base_albedo: [0.0; 3],
            tiling: [1.0, 1.0],
            tolerance: crate::ndf::auto::DEFAULT_TOLERANCE,
            lod_threshold: crate::ndf::DEFAULT_LOD_THRESHOLD,
            wu25_lod_threshold: crate::ndf::wu25::DEFAULT_LOD_THRESHOLD,
            prefilter: 0,
            half_vector: GlintsHalfVector::Turning as u32,
            uv_transform: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        }
    }
}

/// Cut-offs `kappa_p`, `kappa_r` above this act as it (the Gaussian tail beyond 38.6
/// standard deviations is below the smallest normal double).
pub const GLINTS_MAX_KAPPA: f64 = 40.0;
const _: () = assert!(GLINTS_MAX_KAPPA == crate::ndf::MAX_KAPPA);

/// The glint conductor `desc` asks for over `map`, after checking its parameters (the
/// method's precomputation included). Messages name the field.
pub(super) fn conductor_for(
    map: &Arc<NormalMap>,
    desc: &GlintsMaterialDesc,
) -> Result<GlintConductor, Failure> {
    let cutoff = |v: f64, name: &str| {
        if v.is_finite() && v >= MIN_KAPPA {
            Ok(v)
        } else {
            Err(Failure::invalid(format!(
                "desc->{name} = {} must be finite and ≥ 1 (standard deviations)",
                num(v)
            )))
        }
    };
    let positive = |v: f64, name: &str| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(Failure::invalid(format!(
                "desc->{name} = {} must be finite and > 0",
                num(v)
            )))
        }
    };
    if !(MIN_SIGMA_R..1.0).contains(&desc.sigma_r) {
        return Err(Failure::invalid(format!(
            "desc->sigma_r = {} must be in [{MIN_SIGMA_R}, 1)",
            num(desc.sigma_r)
        )));
    }
    let sigma_r = desc.sigma_r;
    let method = GlintsMethod::from_c(desc.method).map_err(member("desc->"))?;
    // Read by the reference method only; the others ignore it (any value).
    let reference_samples = if method == Method::Reference {
        if !(1..=MAX_REFERENCE_SAMPLES).contains(&desc.reference_samples) {
            return Err(Failure::invalid(format!(
                "desc->reference_samples = {} must be in 1..={MAX_REFERENCE_SAMPLES} \
                 for the reference method",
                desc.reference_samples
            )));
        }
        desc.reference_samples as usize
    } else {
        MethodOptions::default().reference_samples
    };
    let options = MethodOptions {
        config: PndfConfig {
            subdiv: desc.subdivision,
            kappa_p: cutoff(desc.kappa_p, "kappa_p")?,
            kappa_r: cutoff(desc.kappa_r, "kappa_r")?,
        },
        reference_samples,
        seed: desc.seed,
        tolerance: desc.tolerance,
        lod_threshold: desc.lod_threshold,
        wu25_lod_threshold: desc.wu25_lod_threshold,
        prefilter: desc.prefilter != 0,
        ..MethodOptions::default()
    };
    if !(desc.tolerance > MIN_TOLERANCE && desc.tolerance < MAX_TOLERANCE) {
        return Err(Failure::invalid(format!(
            "desc->tolerance = {} must be in (0.001, 1)",
            num(desc.tolerance)
        )));
    }
    if !(desc.lod_threshold.is_finite() && desc.lod_threshold >= 0.0) {
        return Err(Failure::invalid(format!(
            "desc->lod_threshold = {} must be finite and ≥ 0",
            num(desc.lod_threshold)
        )));
    }
    if !(desc.wu25_lod_threshold.is_finite() && desc.wu25_lod_threshold >= 0.0) {
        return Err(Failure::invalid(format!(
            "desc->wu25_lod_threshold = {} must be finite and ≥ 0",
            num(desc.wu25_lod_threshold)
        )));
    }
    let ior = desc.fresnel.ior().map_err(member("desc->fresnel."))?;
    let base = albedo(desc.base_albedo, "desc->base_albedo")?;
    let tiling = DVec2::new(
        positive(desc.tiling[0], "tiling[0]")?,
        positive(desc.tiling[1], "tiling[1]")?,
    );
    let max = MAX_SUBDIV as u32;
    if !(1..=max).contains(&desc.subdivision) {
        return Err(Failure::invalid(format!(
            "desc->subdivision = {} is outside 1..={max}",
            desc.subdivision
        )));
    }
    let transform = uv_transform_rows(&desc.uv_transform)
        .map_err(|e| Failure::invalid(format!("desc->uv_transform: {e}")))?;
    let half_vector_turns = GlintsHalfVector::turns(desc.half_vector).map_err(member("desc->"))?;
    let mut conductor = GlintConductor::new(ior, map.clone(), sigma_r, method, &options)
        .map_err(|e| Failure::invalid(format!("desc: {e}")))?;
    conductor.uv_transform = transform.then(&UvTransform::tiling(tiling));
    conductor.half_vector_turns = half_vector_turns;
    conductor.base = base;
    if desc.shadowing == 0 {
        conductor.shadowing = None;
    }
    Ok(conductor)
}

/// Fills `out_desc`, a version-1 desc (`GLINTS_MATERIAL_DESC_SIZE_V1` bytes, `struct_size`
/// set to that), with the defaults: method auto, `sigma_r` = 0.01, subdivision 4, `kappa_p`
/// = `kappa_r` = 5, 65536 reference samples, seed 0; BRDF: aluminium, shadowing on, no base,
/// tiling 1 × 1. This header defines a macro of the same name that calls
/// `glints_material_desc_init(out_desc, sizeof(GlintsMaterialDesc))` instead, so C code
/// compiled against it fills the whole struct; the function itself serves programs built
/// against a version-1 header, whose struct it never writes past.
///
/// `out_desc`: borrowed, written (`GLINTS_MATERIAL_DESC_SIZE_V1` bytes).
#[no_mangle]
pub unsafe extern "C" fn glints_material_desc_default(
    out_desc: *mut GlintsMaterialDesc,
) -> GlintsError {
    guard("glints_material_desc_default", || {
        let size = GLINTS_MATERIAL_DESC_SIZE_V1;
        // SAFETY: a non-null `out_desc` is a writable version-1 struct (at least that large).
        unsafe {
            write_desc_sized(
                out_desc,
                GlintsMaterialDesc::default(),
                size,
                "out_desc",
                &EARLIER_SIZES,
            )
        }
    })
}

/// Fills `out_desc`, a desc of `struct_size` bytes (pass `sizeof(GlintsMaterialDesc)`),
/// with the defaults of `glints_material_desc_default` and, from version 2, no prefilter,
/// the turning half vector and the identity UV transform; writes `struct_size` to its
/// first field and nothing past `struct_size` bytes. Sizes taken: this library's
/// `sizeof(GlintsMaterialDesc)`, `GLINTS_MATERIAL_DESC_SIZE_V1` (the version-1 fields
/// only), or a newer header's larger size up to 4096 (the fields this library does not know
/// are written as zero); others are `GLINTS_ERROR_INVALID_ARGUMENT` naming `struct_size`.
///
/// `out_desc`: borrowed, written (`struct_size` bytes).
#[no_mangle]
pub unsafe extern "C" fn glints_material_desc_init(
    out_desc: *mut GlintsMaterialDesc,
    struct_size: u32,
) -> GlintsError {
    guard("glints_material_desc_init", || {
        let desc = GlintsMaterialDesc::default();
        // SAFETY: a non-null `out_desc` is writable for `struct_size` bytes (contract).
        unsafe { write_desc_sized(out_desc, desc, struct_size, "out_desc", &EARLIER_SIZES) }
    })
}
