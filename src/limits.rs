//! Every value limit the front ends check — the TOML scene file, the Mitsuba import and the
//! C API — in one place, with the checks they share.
//!
//! Each limit says its unit and why it is there. The C header's `GLINTS_MAX_*` and
//! `GLINTS_MIN_*` macros are these constants under their C names (cbindgen reads this file
//! for the header; `cbindgen.toml` maps the names and leaves out the limits C does not
//! expose), so their documentation is written for C readers too: no Rust links on them.
//!
//! Bounds are inclusive unless a doc says otherwise. Limits of one file format's reader
//! (a PLY face's vertices, an image's values, an EXR header's bytes) stay with that reader.

use crate::bsdf::UvTransform;
use crate::text::{num, nums};
use glam::{DMat2, DVec2, DVec3};

// ---- Positions and colours ----

/// Largest coordinate magnitude, in scene units, of any position the tracer sees (camera,
/// look-at point, lights, mesh vertices after their transform): rays are traced in single
/// precision, and beyond this they lose the precision to hit anything.
pub const MAX_COORD: f64 = 1e7;

/// Largest light intensity, irradiance, radiance or background component, per RGB channel
/// (and largest albedo component the C API takes; scene files keep albedos in [0, 1]): far
/// below where products of them overflow the single-precision image.
pub const MAX_RADIANCE: f64 = 1e12;

/// Largest component of a complex index of refraction (`eta`, `k`) a scene file or a Mitsuba
/// BSDF gives, and largest ratio `int_ior / ext_ior` of a Mitsuba plastic.
pub const MAX_IOR: f64 = 1e3;

/// Whether every coordinate of `v` is finite and within ±[`MAX_COORD`].
pub fn within_coord_bound(v: DVec3) -> bool {
    v.is_finite() && v.abs().max_element() <= MAX_COORD
}

/// An RGB triple with every channel finite and in `[0, max]`; errors name `what`.
pub(crate) fn rgb_in(v: [f64; 3], max: f64, what: &str) -> Result<DVec3, String> {
    let v = DVec3::from_array(v);
    if v.is_finite() && v.min_element() >= 0.0 && v.max_element() <= max {
        Ok(v)
    } else {
        Err(format!(
            "{what} must be finite and in [0, {max:e}], got {}",
            nums(&v.to_array())
        ))
    }
}

/// A reflectance (albedo, base): every channel in `[0, 1]`.
pub(crate) fn reflectance(v: [f64; 3], what: &str) -> Result<DVec3, String> {
    rgb_in(v, 1.0, what)
}

/// A radiometric quantity (intensity, irradiance, background): in `[0, MAX_RADIANCE]`.
pub(crate) fn radiance(v: [f64; 3], what: &str) -> Result<DVec3, String> {
    rgb_in(v, MAX_RADIANCE, what)
}

// ---- Camera and film ----

/// Largest film side, pixels.
pub const MAX_FILM_SIDE: usize = 32768;

/// Largest film area, pixels (2^25, e.g. 8192 × 4096): the film and its outputs take about
/// 100 bytes a pixel.
pub const MAX_FILM_PIXELS: usize = 1 << 25;

/// Most samples (or reference rays) per pixel.
pub const MAX_SPP: u32 = 65536;

/// Widest Gaussian pixel filter, standard deviation in pixels (wider is no longer a pixel
/// filter); also the widest tent filter radius a Mitsuba scene may give.
pub const MAX_FILTER_SIGMA: f64 = 1e3;

/// Widest vertical field of view, degrees (exclusive): a pinhole sees less than a half space.
pub const MAX_FOV_DEG: f64 = 180.0;

/// Smallest sine of the angle between the camera's `up` and its viewing direction: closer
/// to parallel, the camera frame is not defined to double precision.
pub const MIN_UP_SINE: f64 = 1e-6;

/// Checks a film size and sample count against [`MAX_FILM_SIDE`], [`MAX_FILM_PIXELS`] and
/// [`MAX_SPP`].
pub fn check_film(width: usize, height: usize, spp: u32) -> Result<(), String> {
    if width == 0 || height == 0 || width > MAX_FILM_SIDE || height > MAX_FILM_SIDE {
        return Err(format!(
            "film size {width}×{height} must be in 1..={MAX_FILM_SIDE} per side"
        ));
    }
    if width * height > MAX_FILM_PIXELS {
        return Err(format!(
            "film size {width}×{height} exceeds {MAX_FILM_PIXELS} pixels"
        ));
    }
    if spp == 0 || spp > MAX_SPP {
        return Err(format!("spp must be in 1..={MAX_SPP}, got {spp}"));
    }
    Ok(())
}

// ---- Rendering ----

/// Most path segments a path-traced camera ray may have (1 = emitters only, 2 = direct
/// lighting): bounds the work per camera ray.
pub const MAX_DEPTH: u32 = 1024;

/// Most worker threads one render takes (0 asks for one per core).
pub const MAX_THREADS: u32 = 256;

// ---- Materials ----

/// Smallest smooth-conductor roughness `alpha` (and the smallest `sigma_r` a Mitsuba
/// roughness maps to): sharper analytic lobes are narrower than a double resolves a
/// direction, so sampling and evaluation disagree, and they overflow under bright lights.
pub const MIN_ROUGHNESS: f64 = 1e-4;

/// Smallest glint `sigma_r`: 0, where the P-NDF is the normal field's own (manifold)
/// density, finite wherever the field is not folded (docs/design.md §6.3).
pub const MIN_SIGMA_R: f64 = 0.0;

/// Largest smooth-conductor roughness `alpha`.
pub const MAX_ROUGHNESS: f64 = 10.0;

/// Largest `tiling` and largest UV-transform entry, in map repeats per unit of texture
/// coordinate: keeps texel coordinates exact for maps up to 8192 texels wide.
pub const MAX_TILING: f64 = 1e4;

/// The `auto` method's error tolerance, relative to the footprint's peak P-NDF value, lies
/// strictly between this and [`MAX_TOLERANCE`]: below 0.1 % the footprint's truncated tail
/// alone exceeds it.
pub const MIN_TOLERANCE: f64 = 0.001;

/// Upper bound of the `auto` tolerance (exclusive): an error as large as the peak itself
/// says nothing.
pub const MAX_TOLERANCE: f64 = 1.0;

/// Smallest footprint and roughness cut-off (`kappa_p`, `kappa_r`), in standard deviations:
/// within one the cut-off drops most of the Gaussian, and far below it the lobe is narrower
/// than a double resolves a direction, so a sample's pdf re-evaluated at its own direction
/// can read 0.
pub const MIN_KAPPA: f64 = 1.0;

/// Most footprint samples per query the reference method takes.
pub const MAX_REFERENCE_SAMPLES: u64 = 100_000_000;

/// Largest side of a generated (procedural) normal map, texels.
pub const MAX_PROCEDURAL_SIZE: usize = 8192;

/// Checks a generated map's side (`procedural` `size`, the C API's
/// `glints_normal_map_new_procedural`) against [`MAX_PROCEDURAL_SIZE`].
pub fn check_procedural_size(size: usize) -> Result<(), String> {
    if size == 0 || size > MAX_PROCEDURAL_SIZE {
        return Err(format!(
            "procedural size must be in 1..={MAX_PROCEDURAL_SIZE}, got {size}"
        ));
    }
    Ok(())
}

/// Sub-cells per texel side of the interpolated normal mesh (`subdivision`), at most this:
/// the exact method's per-cell buffers are sized for it.
pub use crate::ndf::mesh::MAX_SUBDIV;

/// The UV transform of the rows `[a, b, c]`, `[d, e, f]` that a scene file's `uv_transform`
/// and the C desc's give: `A = [[a, b], [d, e]]` acting on `(u, 1 − v)`, offset `(c, f)`;
/// checked by [`check_uv_transform`].
pub fn uv_transform_rows(rows: &[[f64; 3]; 2]) -> Result<UvTransform, String> {
    let [[a, b, c], [d, e, f]] = *rows;
    let transform = UvTransform {
        linear: DMat2::from_cols(DVec2::new(a, d), DVec2::new(b, e)),
        offset: DVec2::new(c, f),
    };
    check_uv_transform(&transform)?;
    Ok(transform)
}

/// Checks a UV transform: every entry of `A` and `b` finite and within ±[`MAX_TILING`] (map
/// repeats), and `A` invertible (`|det A| > 1e-9 · max|aᵢⱼ|²`: a singular map would squash
/// the texture onto a line).
pub fn check_uv_transform(t: &UvTransform) -> Result<(), String> {
    let entries = [t.linear.to_cols_array().as_slice(), &t.offset.to_array()].concat();
    if let Some(v) = entries
        .iter()
        .find(|v| !(v.is_finite() && v.abs() <= MAX_TILING))
    {
        return Err(format!(
            "entry {} is not finite or outside ±{MAX_TILING:e}",
            num(*v)
        ));
    }
    let largest = t
        .linear
        .to_cols_array()
        .iter()
        .fold(0f64, |m, v| m.max(v.abs()));
    if t.linear.determinant().abs() <= 1e-9 * largest * largest {
        return Err("the linear part is singular (it would squash the map onto a line)".into());
    }
    Ok(())
}

// ---- Lights ----

/// Largest angular radius of a directional light, degrees (exclusive; the C API takes
/// radians, below π/2): its disk must fit in the hemisphere it shines from.
pub const MAX_ANGULAR_RADIUS_DEG: f64 = 90.0;

/// Sky `sun_radius` range, degrees: below 0.5° the disk falls between the pixels of the
/// table the sky is sampled from ([`crate::lights::environment::SKY_ROWS`]).
pub const SUN_RADIUS_DEG: std::ops::RangeInclusive<f64> = 0.5..=30.0;

/// Largest environment-map `scale`.
pub const MAX_ENV_SCALE: f64 = 1e6;

/// Largest environment-map rotation about each axis, degrees (either sign): one full turn.
pub const MAX_ENV_ROTATION_DEG: f64 = 360.0;

// ---- Scene totals and files ----

/// Largest scene file read (TOML or Mitsuba XML), bytes (16 MiB).
pub const MAX_SCENE_BYTES: u64 = 16 << 20;

/// Most bytes of mesh files (OBJ, PLY) one scene reads, all of them together and so any one
/// (1 GiB): checked on their sizes before any is read.
pub const MAX_SCENE_MESH_BYTES: u64 = 1 << 30;

/// Most triangles of all objects of a scene together (2^26, about 67 M).
pub const MAX_SCENE_TRIANGLES: usize = 1 << 26;

/// Most normal-map texels of all glint materials of a scene together (2^28).
pub const MAX_SCENE_TEXELS: usize = 1 << 28;

/// Largest sphere `segments` (longitude divisions; 4096 gives about 16.8 M triangles).
pub const MAX_SEGMENTS: u32 = 4096;

/// Most vertices or triangles of one mesh given through the C API: ids are 32-bit.
pub const MAX_MESH_ELEMENTS: usize = u32::MAX as usize;

/// Most frames of one animation.
pub const MAX_FRAMES: u32 = 1_000_000;

/// Most keys of one animation.
pub const MAX_KEYS: usize = 10_000;

// ---- Mitsuba XML ----

/// Most XML nodes (elements, text, comments) a Mitsuba scene may have.
pub const MAX_XML_NODES: u32 = 1 << 20;

/// Deepest nesting of Mitsuba plugins through `<ref>`s (e.g. twosided → normalmap →
/// roughconductor is 3); deeper is refused, which also ends reference cycles.
pub const MAX_PLUGIN_DEPTH: usize = 16;

/// Longest Mitsuba attribute value after `$name` substitution, bytes.
pub const MAX_SUBSTITUTED_BYTES: usize = 1 << 16;

// ---- C ABI ----

/// Largest `struct_size` a C desc struct may declare, bytes: far above any glints desc
/// struct, so a garbage size is refused without reading that far.
pub const MAX_DESC_STRUCT_SIZE: u32 = 4096;
