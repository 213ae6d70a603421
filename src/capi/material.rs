//! Glint materials: a normal map, an intrinsic roughness and a P-NDF method, queried per
//! shading point by host integrators.

use super::error::{guard, guard_value, num, nums, Failure, GlintsError};
use super::handle::{self, borrow, check_out, slice, slice_mut, write_out};
use super::normal_map::GlintsNormalMap;
use crate::bsdf::{
    ComplexIor, GlintConductor, HostUniforms, LightSpread, Lobe, LobeSample, Material, Metal,
    NdfLookup, UvTransform, BRDF_SAMPLE_DIMENSIONS,
};
use crate::limits::{
    MAX_REFERENCE_SAMPLES, MAX_SUBDIV, MAX_TOLERANCE, MIN_KAPPA, MIN_ROUGHNESS, MIN_TOLERANCE,
};
use crate::ndf::method::{Method, MethodOptions};
use crate::ndf::{Footprint, NormalMap, PndfConfig, PndfQuery};
use glam::{DMat2, DVec2, DVec3};
use std::sync::Arc;

/// The coordinate space of a `GlintsFootprint`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsSpace {
    /// Texel units: `x ∈ [0, W)` along columns, `y ∈ [0, H)` along rows counted from the
    /// top row as stored; covariance in texels².
    Texels = 0,
    /// Texture coordinates: `u ∈ [0, 1)` left to right, `v ∈ [0, 1)` bottom to top (v = 0 is
    /// the bottom row of the image), so `x = u·W`, `y = (1 − v)·H`; covariance in uv².
    Uv = 1,
}

/// How a material evaluates its P-NDF. Values are stable across versions.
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
    /// Per query, `smooth` where its error bound is under `tolerance` (relative to the
    /// footprint's peak `D`), else `lod` with its summed error estimate capped at
    /// `tolerance` (`exact` where no patch fits): the default. Allocation-free.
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
            v => {
                return Err(Failure::invalid(format!(
                    "method = {v} is not a GlintsMethod (0 exact, 1 reference, 2 yan14, \
                     5 smooth, 6 auto, 7 lod, 8 yan16, 9 wu25)"
                )))
            }
        })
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

/// The RGB triple `v` if every entry is finite, ≥ 0 and ≤ `GLINTS_MAX_RADIANCE` (so
/// products with light values stay representable). Messages name the field.
pub(crate) fn albedo(v: [f64; 3], name: &str) -> Result<DVec3, Failure> {
    super::scene::radiance(v, name)
}

/// How to build a glint material. Fill with `glints_material_desc_default`, then change
/// fields.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct GlintsMaterialDesc {
    /// `sizeof(GlintsMaterialDesc)`, set by `glints_material_desc_default`; a smaller size is
    /// refused, a larger one (newer header) accepted only if its extra bytes are zero (see
    /// the conventions).
    pub struct_size: u32,
    /// A `GlintsMethod` value.
    pub method: u32,
    /// Intrinsic roughness `σr` in disk units, in [`GLINTS_MIN_ROUGHNESS` = 1e-4, 1): the
    /// standard deviation of the Gaussian every microfacet normal is blurred by.
    pub sigma_r: f64,
    /// Exact and reference: sub-cells per texel side of the interpolated mesh, 1..=8.
    pub subdivision: u32,
    /// Exact: footprint cut-off in standard deviations (finite, ≥ `GLINTS_MIN_KAPPA` = 1;
    /// above `GLINTS_MAX_KAPPA` = 40 it acts as 40, the same answer in double precision).
    pub kappa_p: f64,
    /// Exact: roughness cut-off in multiples of `sigma_r` (finite, ≥ `GLINTS_MIN_KAPPA`;
    /// above `GLINTS_MAX_KAPPA` it acts as `GLINTS_MAX_KAPPA`).
    pub kappa_r: f64,
    /// Reference: footprint samples per query, 1..=`GLINTS_MAX_REFERENCE_SAMPLES` (1e8);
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
        }
    }
}

/// Cut-offs `kappa_p`, `kappa_r` above this act as it (the Gaussian tail beyond 38.6
/// standard deviations is below the smallest normal double).
pub const GLINTS_MAX_KAPPA: f64 = 40.0;
const _: () = assert!(GLINTS_MAX_KAPPA == crate::ndf::exact::MAX_KAPPA);

/// The glint conductor `desc` asks for over `map`, after checking its parameters (the
/// method's precomputation included). Messages name the field.
fn conductor_for(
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
    if !(MIN_ROUGHNESS..1.0).contains(&desc.sigma_r) {
        return Err(Failure::invalid(format!(
            "desc->sigma_r = {} must be in [{MIN_ROUGHNESS:e}, 1)",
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
    let mut conductor = GlintConductor::new(ior, map.clone(), sigma_r, method, &options)
        .map_err(|e| Failure::invalid(format!("desc: {e}")))?;
    conductor.uv_transform = UvTransform::tiling(tiling);
    conductor.base = base;
    if desc.shadowing == 0 {
        conductor.shadowing = None;
    }
    Ok(conductor)
}

/// A pixel footprint on the normal map: a normalised 2-D Gaussian with centre `center` and
/// symmetric positive-definite covariance `[[cov[0], cov[1]], [cov[1], cov[2]]]`
/// (`xx`, `xy`, `yy`), in the space `space` says.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct GlintsFootprint {
    /// Centre `(x, y)` or `(u, v)`.
    pub center: [f64; 2],
    /// Covariance entries `xx`, `xy`, `yy` (texels² or uv²).
    pub cov: [f64; 3],
    /// A `GlintsSpace` value.
    pub space: u32,
}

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

/// A glint material (immutable, shareable between threads): a conductor whose NDF is the
/// P-NDF of a normal map.
pub struct GlintsMaterial {
    /// Always [`Material::Glint`] (the constructor's invariant): the sampler and albedo are
    /// [`Material`] methods.
    material: Material,
}

// The point arrays of `glints_material_eval_pndf_points` are read as `DVec2` (two f64).
const _: () = assert!(
    std::mem::size_of::<DVec2>() == 16 && std::mem::align_of::<DVec2>() == 8,
    "DVec2 must be laid out as two doubles"
);

impl GlintsMaterial {
    /// A material answering P-NDF and BRDF queries with `conductor` (its evaluator, map
    /// size, UV transform, roughness, Fresnel, shadowing and base).
    ///
    /// This is how a Rust host hands its own [`crate::ndf::PndfEvaluator`] to C code: put it
    /// in a [`GlintConductor`] and box the result with [`GlintsMaterial::into_handle`].
    pub fn new(conductor: GlintConductor) -> Result<Self, String> {
        let c = &conductor;
        if !(c.sigma_r.is_finite() && c.sigma_r > 0.0) {
            return Err(format!("sigma_r = {:?} must be finite and > 0", c.sigma_r));
        }
        let t = c.uv_transform;
        if !(t.linear.is_finite() && t.offset.is_finite() && t.linear.determinant() != 0.0) {
            return Err(format!(
                "uv_transform = {t:?} must be finite and invertible"
            ));
        }
        Ok(GlintsMaterial {
            material: Material::Glint(conductor),
        })
    }

    /// A new C handle (reference count 1) owning this material; free it with
    /// `glints_material_release`.
    pub fn into_handle(self) -> *mut GlintsMaterial {
        handle::new_handle(self)
    }

    /// The conductor the material shades with.
    pub fn conductor(&self) -> &GlintConductor {
        match &self.material {
            Material::Glint(g) => g,
            _ => unreachable!("a GlintsMaterial holds a glint conductor"),
        }
    }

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

    /// The footprint in texel space.
    /// Failure messages name the field, not the argument; callers prefix it with [`within`].
    fn footprint(&self, fp: &GlintsFootprint) -> Result<Footprint, Failure> {
        let [xx, xy, yy] = fp.cov;
        let (center, cov) = match fp.space {
            0 => (DVec2::from(fp.center), [xx, xy, yy]),
            1 => {
                let j = self.conductor().uv_to_texel();
                let uv_cov = DMat2::from_cols(DVec2::new(xx, xy), DVec2::new(xy, yy));
                let c = j * uv_cov * j.transpose();
                (
                    self.conductor().texel_position(DVec2::from(fp.center)),
                    [c.x_axis.x, 0.5 * (c.x_axis.y + c.y_axis.x), c.y_axis.y],
                )
            }
            v => {
                return Err(Failure::invalid(format!(
                    "space = {v} is not a GlintsSpace (0 texels, 1 uv)"
                )))
            }
        };
        let cov = DMat2::from_cols(DVec2::new(cov[0], cov[1]), DVec2::new(cov[1], cov[2]));
        Footprint::new(center, cov).map_err(|e| {
            Failure::invalid(format!(
                "{e} (center = {:?}, cov = {:?})",
                fp.center, fp.cov
            ))
        })
    }
}

/// Prefixes a failure's message with the argument it is about.
pub(crate) fn within(argument: &str) -> impl Fn(Failure) -> Failure + '_ {
    move |f| Failure::new(f.code, format!("{argument}: {}", f.message))
}

/// Prefixes a failure's message (about a field) with the struct it is in, e.g. `desc->`.
pub(crate) fn member(prefix: &str) -> impl Fn(Failure) -> Failure + '_ {
    move |f| Failure::new(f.code, format!("{prefix}{}", f.message))
}

/// The disk point `(hx, hy)/|h|` of a tangent-space half vector; `None` when `hz ≤ 0`.
fn disk_point(h: &[f64; 3]) -> Result<Option<DVec2>, Failure> {
    let h = unit(h)?;
    Ok((h.z > 0.0).then(|| DVec2::new(h.x, h.y)))
}

/// The direction `v` normalised; it must be finite and nonzero.
fn unit(v: &[f64; 3]) -> Result<DVec3, Failure> {
    unit_vector(DVec3::from_array(*v))
        .ok_or_else(|| Failure::invalid(format!("{} must be finite and nonzero", nums(v))))
}

/// `d` scaled to length 1, for any finite nonzero length (even 1e-300 or 1e300, whose
/// squared length under- or overflows): divided by its largest component first.
pub(crate) fn unit_vector(d: DVec3) -> Option<DVec3> {
    let m = d.abs().max_element();
    if !(d.is_finite() && m > 0.0) {
        return None;
    }
    Some((d / m).normalize())
}

/// Fills `out_desc` with the defaults: method exact, `sigma_r` = 0.01, subdivision 4,
/// `kappa_p` = `kappa_r` = 5, 65536 reference samples, seed 0; BRDF: aluminium, shadowing
/// on, no base, tiling 1 × 1.
///
/// `out_desc`: borrowed, written.
#[no_mangle]
pub unsafe extern "C" fn glints_material_desc_default(
    out_desc: *mut GlintsMaterialDesc,
) -> GlintsError {
    guard("glints_material_desc_default", || {
        check_out(out_desc, "out_desc")?;
        // SAFETY: checked non-null; the caller passes a writable struct.
        unsafe { write_out(out_desc, GlintsMaterialDesc::default()) };
        Ok(())
    })
}

/// Creates a glint material over `map` as `desc` says. Building may take a while for large
/// maps (the method's acceleration structure); queries are then fast.
///
/// `map`: borrowed; the material keeps its own reference to the map's texels, so the caller
/// may release `map` at once. `desc`: borrowed; null means the defaults
/// (`glints_material_desc_default`). `out_material`: borrowed, written with a new handle
/// (reference count 1) that the caller owns and frees with `glints_material_release`;
/// untouched on failure.
#[no_mangle]
pub unsafe extern "C" fn glints_material_new(
    map: *const GlintsNormalMap,
    desc: *const GlintsMaterialDesc,
    out_material: *mut *mut GlintsMaterial,
) -> GlintsError {
    guard("glints_material_new", || {
        check_out(out_material, "out_material")?;
        // SAFETY: `map` is null or a live handle; `desc` is null or readable (contract).
        let map = unsafe { borrow(map, "map") }?.normal_map().clone();
        let desc = if desc.is_null() {
            GlintsMaterialDesc::default()
        } else {
            // SAFETY: as above.
            unsafe { handle::read_desc(desc, "desc", "glints_material_desc_default") }?
        };
        let material = GlintsMaterial::new(conductor_for(&map, &desc)?)
            .map_err(|e| Failure::invalid(format!("desc->{e}")))?;
        // SAFETY: checked non-null above.
        unsafe { write_out(out_material, material.into_handle()) };
        Ok(())
    })
}

/// Adds a reference to `material` (null is ignored). Thread-safe.
///
/// `material`: borrowed; the caller owns one more reference afterwards.
#[no_mangle]
pub unsafe extern "C" fn glints_material_retain(material: *mut GlintsMaterial) {
    // SAFETY: `material` is null or a live handle (handle module invariant).
    guard_value("glints_material_retain", (), || unsafe {
        handle::retain(material)
    })
}

/// Drops a reference to `material`, freeing it with the last one (null is ignored).
/// Thread-safe, but no query may be using `material` through this reference at the same
/// time.
///
/// `material`: taken (this reference).
#[no_mangle]
pub unsafe extern "C" fn glints_material_release(material: *mut GlintsMaterial) {
    // SAFETY: `material` is null or a live handle, and this reference is the caller's.
    guard_value("glints_material_release", (), || unsafe {
        handle::release(material)
    })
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
        check_out(out_value, "out_value")?;
        // SAFETY: each pointer is null or valid for the call (contract above).
        let (m, fp, h) = unsafe {
            (
                borrow(material, "material")?,
                borrow(footprint, "footprint")?,
                borrow(half_vector.cast::<[f64; 3]>(), "half_vector")?,
            )
        };
        let fp = m.footprint(fp).map_err(within("footprint"))?;
        let s = disk_point(h).map_err(within("half_vector"))?;
        let d = m.pndf(fp, s);
        // SAFETY: checked non-null above.
        unsafe { write_out(out_value, d) };
        Ok(())
    })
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
        // SAFETY: each pointer is null or valid for the call and its length (contract).
        let (m, queries, out) = unsafe {
            (
                borrow(material, "material")?,
                slice(queries, count, "queries")?,
                slice_mut(out_values, count, "out_values")?,
            )
        };
        for (i, q) in queries.iter().enumerate() {
            m.footprint(&q.footprint)
                .map_err(|e| within(&format!("queries[{i}].footprint"))(e))?;
            disk_point(&q.half_vector)
                .map_err(|e| within(&format!("queries[{i}].half_vector"))(e))?;
        }
        for (q, o) in queries.iter().zip(out.iter_mut()) {
            *o = m.pndf(m.footprint(&q.footprint)?, disk_point(&q.half_vector)?);
        }
        Ok(())
    })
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
        // SAFETY: each pointer is null or valid for the call and its length (contract); a
        // DVec2 is two f64 (asserted at compile time), so `2·count` doubles are `count`
        // DVec2s.
        let (m, fp, points, out) = unsafe {
            (
                borrow(material, "material")?,
                borrow(footprint, "footprint")?,
                slice(points.cast::<DVec2>(), count, "points")?,
                slice_mut(out_values, count, "out_values")?,
            )
        };
        let fp = m.footprint(fp).map_err(within("footprint"))?;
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
    })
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
        // SAFETY: each pointer is null or valid for the call (contract above).
        let (m, fp, wi, wo, out) = unsafe {
            (
                borrow(material, "material")?,
                borrow(footprint, "footprint")?,
                borrow(wi.cast::<[f64; 3]>(), "wi")?,
                borrow(wo.cast::<[f64; 3]>(), "wo")?,
                slice_mut(out_rgb, 3, "out_rgb")?,
            )
        };
        let fp = m.footprint(fp).map_err(within("footprint"))?;
        let wi = unit(wi).map_err(within("wi"))?;
        let wo = unit(wo).map_err(within("wo"))?;
        out.copy_from_slice(&m.brdf(fp, wi, wo).to_array());
        Ok(())
    })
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
        let len = count
            .checked_mul(3)
            .ok_or_else(|| Failure::invalid(format!("count = {count} is too large")))?;
        // SAFETY: each pointer is null or valid for the call and its length (contract).
        let (m, queries, out) = unsafe {
            (
                borrow(material, "material")?,
                slice(queries, count, "queries")?,
                slice_mut(out_rgb, len, "out_rgb")?,
            )
        };
        let checked = |i: usize, q: &GlintsBrdfQuery| -> Result<_, Failure> {
            let at = |field: &str| format!("queries[{i}].{field}");
            Ok((
                m.footprint(&q.footprint)
                    .map_err(|e| within(&at("footprint"))(e))?,
                unit(&q.wi).map_err(|e| within(&at("wi"))(e))?,
                unit(&q.wo).map_err(|e| within(&at("wo"))(e))?,
            ))
        };
        for (i, q) in queries.iter().enumerate() {
            checked(i, q)?;
        }
        for (i, (q, o)) in queries.iter().zip(out.chunks_exact_mut(3)).enumerate() {
            let (fp, wi, wo) = checked(i, q)?;
            o.copy_from_slice(&m.brdf(fp, wi, wo).to_array());
        }
        Ok(())
    })
}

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
                let mut queries = 0;
                let (f, pdf) = self
                    .material
                    .eval_and_pdf(wo, wi, Some(&lookup), &mut queries);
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
        // SAFETY: the pointers as the contract above states.
        unsafe {
            sample_one(
                material,
                footprint,
                wo,
                u,
                out_sample,
                GlintsMaterial::sample,
            )
        }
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
        // SAFETY: the pointers as the contract above states.
        unsafe {
            sample_one(
                material,
                footprint,
                wo,
                u,
                out_sample,
                GlintsMaterial::sample_without_pdf,
            )
        }
    })
}

/// The checks and conversions both single-sample calls share, then `draw` and the write.
///
/// # Safety
/// Each pointer is null or valid for the call: `material`, `footprint` and `out_sample` for
/// one value, `wo` for 3 doubles, `u` for `GLINTS_BRDF_SAMPLE_DIMENSIONS` doubles.
unsafe fn sample_one(
    material: *const GlintsMaterial,
    footprint: *const GlintsFootprint,
    wo: *const f64,
    u: *const f64,
    out_sample: *mut GlintsBrdfSample,
    draw: impl FnOnce(
        &GlintsMaterial,
        Footprint,
        DVec3,
        [f64; BRDF_SAMPLE_DIMENSIONS],
    ) -> GlintsBrdfSample,
) -> Result<(), Failure> {
    check_out(out_sample, "out_sample")?;
    // SAFETY: each pointer is null or valid for the call (the caller's contract).
    let (m, fp, wo, u) = unsafe {
        (
            borrow(material, "material")?,
            borrow(footprint, "footprint")?,
            borrow(wo.cast::<[f64; 3]>(), "wo")?,
            borrow(u.cast::<[f64; BRDF_SAMPLE_DIMENSIONS]>(), "u")?,
        )
    };
    let fp = m.footprint(fp).map_err(within("footprint"))?;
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
            Ok((
                m.footprint(&q.footprint)
                    .map_err(|e| within(&at("footprint"))(e))?,
                unit(&q.wo).map_err(|e| within(&at("wo"))(e))?,
                uniforms(&q.u).map_err(|e| member(&at("u"))(e))?,
            ))
        };
        for (i, q) in queries.iter().enumerate() {
            checked(i, q)?;
        }
        for (i, (q, o)) in queries.iter().zip(out.iter_mut()).enumerate() {
            let (fp, wo, u) = checked(i, q)?;
            *o = m.sample(fp, wo, u);
        }
        Ok(())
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
        check_out(out_pdf, "out_pdf")?;
        // SAFETY: each pointer is null or valid for the call (contract above).
        let (m, fp, wi, wo) = unsafe {
            (
                borrow(material, "material")?,
                borrow(footprint, "footprint")?,
                borrow(wi.cast::<[f64; 3]>(), "wi")?,
                borrow(wo.cast::<[f64; 3]>(), "wo")?,
            )
        };
        let fp = m.footprint(fp).map_err(within("footprint"))?;
        let wi = unit(wi).map_err(within("wi"))?;
        let wo = unit(wo).map_err(within("wo"))?;
        let pdf = m.sample_pdf(fp, wi, wo);
        // SAFETY: checked non-null above.
        unsafe { write_out(out_pdf, pdf) };
        Ok(())
    })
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
            let at = |field: &str| format!("queries[{i}].{field}");
            Ok((
                m.footprint(&q.footprint)
                    .map_err(|e| within(&at("footprint"))(e))?,
                unit(&q.wi).map_err(|e| within(&at("wi"))(e))?,
                unit(&q.wo).map_err(|e| within(&at("wo"))(e))?,
            ))
        };
        for (i, q) in queries.iter().enumerate() {
            checked(i, q)?;
        }
        for (i, (q, o)) in queries.iter().zip(out.iter_mut()).enumerate() {
            let (fp, wi, wo) = checked(i, q)?;
            *o = m.sample_pdf(fp, wi, wo);
        }
        Ok(())
    })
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
