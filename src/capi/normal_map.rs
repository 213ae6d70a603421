//! Normal maps from a caller's float buffer, from the procedural surfaces scene files
//! generate, and (with the io module) from image files.

use super::error::{guard, guard_value, num, Failure, GlintsError};
use super::handle::{self, borrow, check_out, slice, write_out};
use crate::io::{self, IoError, NormalMapOptions};
use crate::limits::check_procedural_size;
use crate::ndf::procedural::{self, SurfaceKind};
use crate::ndf::{decode_normal, Addressing, NormalMap, Precision, Texel};
use std::ffi::{c_char, c_void, CStr, OsStr};
use std::os::unix::ffi::OsStrExt;
use std::path::Path;
use std::sync::Arc;

/// How stored channel values become normal components.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsEncoding {
    /// Integer image formats are unsigned-normalised (`n = 2c − 1`), float formats and
    /// caller float buffers hold signed components as they are.
    Auto = 0,
    /// Values in `[0, 1]` map to `n = 2c − 1`.
    Unorm = 1,
    /// Values are the signed normal components.
    Signed = 2,
}

/// How positions outside the map are mapped back onto it.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsAddressing {
    /// The map repeats (the default).
    Wrap = 0,
    /// Positions are clamped to the edge texels.
    Clamp = 1,
}

/// A procedural surface `glints_normal_map_new_procedural` generates (the scene file's
/// `procedural` `kind`). Values are stable across versions.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlintsSurfaceKind {
    /// Isotropic smooth bumps: a sum of random cosine waves.
    Bumps = 0,
    /// Brushed metal: many fine grooves along the y axis.
    Brushed = 1,
    /// Scratched metal: a flat base with random thin grooves in all directions.
    Scratches = 2,
    /// Metallic flakes: Voronoi cells, each a flat mirror with its own random tilt.
    Flakes = 3,
    /// A Gaussian random surface with wide slopes (sandblasted metal).
    Rough = 4,
    /// Hammered metal: smooth, shallow dents.
    Hammered = 5,
}

impl GlintsSurfaceKind {
    /// The surface a C value names (values are stable; an unknown value is an error).
    fn from_c(value: u32) -> Result<SurfaceKind, Failure> {
        Ok(match value {
            0 => SurfaceKind::Bumps,
            1 => SurfaceKind::Brushed,
            2 => SurfaceKind::Scratches,
            3 => SurfaceKind::Flakes,
            4 => SurfaceKind::Rough,
            5 => SurfaceKind::Hammered,
            v => {
                return Err(Failure::invalid(format!(
                    "kind = {v} is not a GlintsSurfaceKind (0 bumps, 1 brushed, 2 scratches, \
                     3 flakes, 4 rough, 5 hammered)"
                )))
            }
        })
    }
}

/// How to decode a normal map. Fill with `glints_normal_map_desc_default`, then change
/// fields.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct GlintsNormalMapDesc {
    /// `sizeof(GlintsNormalMapDesc)`, set by `glints_normal_map_desc_default`; a smaller size is
    /// refused, a larger one (newer header) accepted only if its extra bytes are zero (see
    /// the conventions).
    pub struct_size: u32,
    /// A `GlintsEncoding` value.
    pub encoding: u32,
    /// Nonzero: negate `ny` after decoding (for maps made for the DirectX convention).
    pub flip_y: u32,
    /// A `GlintsAddressing` value.
    pub addressing: u32,
}

impl Default for GlintsNormalMapDesc {
    fn default() -> Self {
        GlintsNormalMapDesc {
            struct_size: std::mem::size_of::<GlintsNormalMapDesc>() as u32,
            encoding: GlintsEncoding::Auto as u32,
            flip_y: 0,
            addressing: GlintsAddressing::Wrap as u32,
        }
    }
}

/// Facts about a normal map.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct GlintsNormalMapInfo {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Number of invalid (⊥) texels: non-finite, `|n| < 1e-6`, or `nz ≤ 0`.
    pub invalid_texels: u64,
    /// The `GlintsAddressing` value in use.
    pub addressing: u32,
}

/// A decoded tangent-space normal map (immutable, shareable between threads).
pub struct GlintsNormalMap {
    pub(crate) map: Arc<NormalMap>,
}

impl GlintsNormalMap {
    /// Wraps a map for C callers; box it with [`GlintsNormalMap::into_handle`].
    pub fn new(map: Arc<NormalMap>) -> Self {
        GlintsNormalMap { map }
    }

    /// A new C handle (reference count 1); free it with `glints_normal_map_release`.
    pub fn into_handle(self) -> *mut GlintsNormalMap {
        handle::new_handle(self)
    }

    /// The decoded map.
    pub fn normal_map(&self) -> &Arc<NormalMap> {
        &self.map
    }
}

/// The decoding options of a [`GlintsNormalMapDesc`], validated.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Decoding {
    pub encoding: GlintsEncoding,
    pub flip_y: bool,
    pub addressing: Addressing,
}

impl Decoding {
    pub(crate) fn from_desc(desc: &GlintsNormalMapDesc) -> Result<Self, Failure> {
        let encoding = match desc.encoding {
            0 => GlintsEncoding::Auto,
            1 => GlintsEncoding::Unorm,
            2 => GlintsEncoding::Signed,
            v => {
                return Err(Failure::invalid(format!(
                    "desc->encoding = {v} is not a GlintsEncoding (0, 1, 2)"
                )))
            }
        };
        Ok(Decoding {
            encoding,
            flip_y: desc.flip_y != 0,
            addressing: addressing_from_u32(desc.addressing, "desc->addressing")?,
        })
    }
}

pub(crate) fn addressing_from_u32(v: u32, what: &str) -> Result<Addressing, Failure> {
    match v {
        0 => Ok(Addressing::Wrap),
        1 => Ok(Addressing::Clamp),
        v => Err(Failure::invalid(format!(
            "{what} = {v} is not a GlintsAddressing (0 wrap, 1 clamp)"
        ))),
    }
}

/// Decodes one texel of `channels` float values (2: `nz` is reconstructed as
/// `√(1 − nx² − ny²)`; 3; 4: the fourth is ignored).
fn decode_float_texel(values: &[f32], decoding: &Decoding) -> Texel {
    let unorm = decoding.encoding == GlintsEncoding::Unorm;
    let comp = |c: f32| if unorm { 2.0 * c - 1.0 } else { c };
    let x = comp(values[0]);
    let mut y = comp(values[1]);
    let z = if values.len() >= 3 {
        comp(values[2])
    } else {
        (1.0 - x * x - y * y).max(0.0).sqrt()
    };
    if decoding.flip_y {
        y = -y;
    }
    decode_normal([x, y, z])
}

/// Builds a map from `height` rows of `width × channels` floats, rows `row_stride` bytes
/// apart, row 0 at `data` (the top row).
///
/// # Safety
/// `data` is valid for reads of `(height − 1) · row_stride + width · channels · 4` bytes.
unsafe fn map_from_buffer(
    data: *const f32,
    width: u32,
    height: u32,
    channels: u32,
    row_stride: usize,
    decoding: &Decoding,
) -> Result<NormalMap, Failure> {
    if width == 0 || height == 0 {
        return Err(Failure::invalid(format!(
            "`width` = {width}, `height` = {height}: the map is empty (both must be ≥ 1)"
        )));
    }
    if !(2..=4).contains(&channels) {
        return Err(Failure::invalid(format!(
            "channels = {channels}; expected 2 (x, y), 3 (x, y, z) or 4 (x, y, z, ignored)"
        )));
    }
    let (w, h, c) = (width as usize, height as usize, channels as usize);
    let row_bytes = w * c * std::mem::size_of::<f32>();
    let stride = if row_stride == 0 {
        row_bytes
    } else {
        row_stride
    };
    if stride < row_bytes {
        return Err(Failure::invalid(format!(
            "row_stride_bytes = {row_stride} is less than one row ({width} texels × {channels} \
             channels × 4 bytes = {row_bytes})"
        )));
    }
    if stride % std::mem::align_of::<f32>() != 0 || !data.is_aligned() {
        return Err(Failure::invalid(
            "`data` and row_stride_bytes must be aligned to 4 bytes (float)",
        ));
    }
    let count = w
        .checked_mul(h)
        .filter(|n| n.checked_mul(std::mem::size_of::<Texel>()).is_some())
        .ok_or_else(|| Failure::invalid(format!("map size {width}×{height} is too large")))?;
    (h - 1)
        .checked_mul(stride)
        .and_then(|b| b.checked_add(row_bytes))
        .filter(|&b| b <= isize::MAX as usize)
        .ok_or_else(|| Failure::invalid("buffer extent overflows the address space"))?;
    let mut texels: Vec<Texel> = Vec::new();
    texels
        .try_reserve_exact(count)
        .map_err(|_| Failure::out_of_memory(&format!("a {width}×{height} normal map")))?;
    let base = data.cast::<u8>();
    for j in 0..h {
        // SAFETY: row `j` starts `j · stride` bytes past `data`, holds `w · c` aligned floats,
        // and lies inside the extent the caller guarantees (checked not to overflow above).
        let row = unsafe { std::slice::from_raw_parts(base.add(j * stride).cast::<f32>(), w * c) };
        texels.extend(row.chunks_exact(c).map(|v| decode_float_texel(v, decoding)));
    }
    NormalMap::from_texels(w, h, texels, decoding.addressing)
        .map_err(|e| Failure::invalid(e.to_string()))
}

/// Fills `out_desc` with the defaults: auto encoding, no flip, wrap addressing.
///
/// `out_desc`: borrowed, written.
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_desc_default(
    out_desc: *mut GlintsNormalMapDesc,
) -> GlintsError {
    guard("glints_normal_map_desc_default", || {
        check_out(out_desc, "out_desc")?;
        // SAFETY: checked non-null; the caller passes a writable struct.
        unsafe { write_out(out_desc, GlintsNormalMapDesc::default()) };
        Ok(())
    })
}

/// Creates a normal map from a caller's float buffer.
///
/// The buffer holds `height` rows (row 0 is the top row of the image, texel row `j = 0`),
/// each `width` texels of `channels` floats (2: x, y with `nz = √(1 − x² − y²)`; 3: x, y, z;
/// 4: x, y, z and one ignored value). Consecutive rows start `row_stride_bytes` apart (0:
/// tightly packed, `width · channels · 4`); `data` and the stride must be 4-byte aligned.
/// Normals are decoded as `desc` says and normalised; invalid ones (non-finite, `|n| <
/// 1e-6`, `nz ≤ 0`) become ⊥ texels that carry no mass.
///
/// `data`: borrowed, copied; the caller may free it when this returns.
/// `desc`: borrowed; null means the defaults (`glints_normal_map_desc_default`).
/// `out_map`: borrowed, written with a new handle (reference count 1) that the caller owns
/// and frees with `glints_normal_map_release`; untouched on failure.
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_new_from_buffer(
    data: *const f32,
    width: u32,
    height: u32,
    channels: u32,
    row_stride_bytes: usize,
    desc: *const GlintsNormalMapDesc,
    out_map: *mut *mut GlintsNormalMap,
) -> GlintsError {
    guard("glints_normal_map_new_from_buffer", || {
        check_out(out_map, "out_map")?;
        if data.is_null() {
            return Err(Failure::null("data"));
        }
        let desc = if desc.is_null() {
            GlintsNormalMapDesc::default()
        } else {
            // SAFETY: non-null `desc` points to a readable struct (contract).
            unsafe { handle::read_desc(desc, "desc", "glints_normal_map_desc_default") }?
        };
        let decoding = Decoding::from_desc(&desc)?;
        // SAFETY: the caller guarantees the extent of `data` (documented above).
        let map =
            unsafe { map_from_buffer(data, width, height, channels, row_stride_bytes, &decoding) }?;
        // SAFETY: checked non-null above.
        unsafe { publish(map, out_map) };
        Ok(())
    })
}

/// Creates a `size × size` normal map of the procedural surface `kind` (a
/// `GlintsSurfaceKind` value) from `seed`, the map a scene file's
/// `procedural = { kind, size, seed }` makes: the same texels for the same arguments, on any
/// number of threads; wrap addressing (it tiles seamlessly). `size` in [1, 8192].
///
/// `out_map`: borrowed, written with a new handle (reference count 1) that the caller owns
/// and frees with `glints_normal_map_release`; untouched on failure.
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_new_procedural(
    kind: u32,
    size: u32,
    seed: u64,
    out_map: *mut *mut GlintsNormalMap,
) -> GlintsError {
    guard("glints_normal_map_new_procedural", || {
        check_out(out_map, "out_map")?;
        let kind = GlintsSurfaceKind::from_c(kind)?;
        let size = size as usize;
        check_procedural_size(size).map_err(|e| Failure::invalid(format!("size: {e}")))?;
        let map = procedural::generate(kind, size, size, seed);
        // SAFETY: checked non-null above.
        unsafe { publish(map, out_map) };
        Ok(())
    })
}

/// Creates a compact copy of `map`: the same size, addressing and ⊥ texels, each valid
/// texel stored in 4 bytes (per 16 × 16 block an affine 16-bit code of each component,
/// decoded within half the block's step, (max − min)/65534, plus 1e-7) instead of the
/// lossless storage every map is made with (its `f32` components, 8 bytes per texel where
/// a block has more than 16 distinct values). The scene file's `precision = "compact"`.
/// `exact` is then exact over the decoded values, no longer over the map's: measured
/// within 2e-3 of the footprint's peak `D` on the benchmark maps at `sigma_r` ≥ 1e-3
/// (docs/PERFORMANCE.md); at `sigma_r` = 0 any quantisation moves `D`. `map` is unchanged;
/// a host that wants only the compact map releases it.
///
/// `map`: borrowed. `out_map`: borrowed, written with a new handle (reference count 1)
/// that the caller owns and frees with `glints_normal_map_release`; untouched on failure.
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_new_compact(
    map: *const GlintsNormalMap,
    out_map: *mut *mut GlintsNormalMap,
) -> GlintsError {
    guard("glints_normal_map_new_compact", || {
        check_out(out_map, "out_map")?;
        // SAFETY: `map` is null or a live handle (handle module invariant).
        let m = &unsafe { borrow(map, "map") }?.map;
        let compact = m.with_precision(Precision::Compact);
        // SAFETY: checked non-null above.
        unsafe { publish(compact, out_map) };
        Ok(())
    })
}

/// Writes the map's size, invalid-texel count and addressing to `out_info`.
///
/// `map`: borrowed. `out_info`: borrowed, written.
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_get_info(
    map: *const GlintsNormalMap,
    out_info: *mut GlintsNormalMapInfo,
) -> GlintsError {
    guard("glints_normal_map_get_info", || {
        check_out(out_info, "out_info")?;
        // SAFETY: `map` is null or a live handle (handle module invariant).
        let m = &unsafe { borrow(map, "map") }?.map;
        let info = GlintsNormalMapInfo {
            width: m.width() as u32,
            height: m.height() as u32,
            invalid_texels: m.invalid_count() as u64,
            addressing: match m.addressing() {
                Addressing::Wrap => GlintsAddressing::Wrap as u32,
                Addressing::Clamp => GlintsAddressing::Clamp as u32,
            },
        };
        // SAFETY: checked non-null above.
        unsafe { write_out(out_info, info) };
        Ok(())
    })
}

/// A C path string as a `Path` (bytes as given: UTF-8 or any other encoding the OS takes).
///
/// # Safety
/// `path` is null or a NUL-terminated string readable for the call.
unsafe fn c_path<'a>(path: *const c_char) -> Result<&'a Path, Failure> {
    if path.is_null() {
        return Err(Failure::null("path"));
    }
    // SAFETY: non-null and NUL-terminated (contract).
    let bytes = unsafe { CStr::from_ptr(path) }.to_bytes();
    if bytes.is_empty() {
        return Err(Failure::invalid("`path` is empty"));
    }
    Ok(Path::new(OsStr::from_bytes(bytes)))
}

fn io_failure(e: IoError) -> Failure {
    let code = match e {
        IoError::InvalidOption { .. } => GlintsError::GLINTS_ERROR_INVALID_ARGUMENT,
        _ => GlintsError::GLINTS_ERROR_IO,
    };
    Failure::new(code, e.to_string())
}

/// Wraps a loaded map in a new handle written to `out_map`.
///
/// # Safety
/// `out_map` was checked non-null and is writable.
unsafe fn publish(map: NormalMap, out_map: *mut *mut GlintsNormalMap) {
    let handle = GlintsNormalMap::new(Arc::new(map)).into_handle();
    // SAFETY: caller's contract.
    unsafe { write_out(out_map, handle) };
}

/// Loads a tangent-space normal map from an image file through OpenImageIO (PNG, TIFF,
/// EXR, ...). Texel row 0 is the file's top row; the tangent frame is OpenGL's (`+y` up the
/// image; set `flip_y` for DirectX maps). With 3 or more colour channels the first three are
/// `(nx, ny, nz)`; with 2, `nz = √(1 − nx² − ny²)`. `GLINTS_ENCODING_AUTO` decodes unsigned
/// integer files as unorm and float files as signed. Invalid normals become ⊥ texels (see
/// `GlintsNormalMapInfo.invalid_texels`), not an error. An unreadable or unusable file is
/// `GLINTS_ERROR_IO`.
///
/// `path`: borrowed, NUL-terminated file name (bytes given to the OS as is; UTF-8
/// recommended). `desc`: borrowed; null means the defaults.
/// `out_map`: borrowed, written with a new handle (reference count 1) that the caller owns;
/// untouched on failure.
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_load(
    path: *const c_char,
    desc: *const GlintsNormalMapDesc,
    out_map: *mut *mut GlintsNormalMap,
) -> GlintsError {
    guard("glints_normal_map_load", || {
        check_out(out_map, "out_map")?;
        // SAFETY: `path` is null or a C string; `desc` is null or readable (contract).
        let path = unsafe { c_path(path) }?;
        // SAFETY: as above.
        let options = unsafe { load_options(desc) }?;
        let map = io::load_normal_map(path, &options).map_err(io_failure)?;
        // SAFETY: checked non-null above.
        unsafe { publish(map, out_map) };
        Ok(())
    })
}

/// The loading options `desc` (null: the defaults) asks for.
///
/// # Safety
/// `desc` is null or points to a readable desc of at least its `struct_size`.
unsafe fn load_options(desc: *const GlintsNormalMapDesc) -> Result<NormalMapOptions, Failure> {
    let desc = if desc.is_null() {
        GlintsNormalMapDesc::default()
    } else {
        // SAFETY: as the function's contract.
        unsafe { handle::read_desc(desc, "desc", "glints_normal_map_desc_default") }?
    };
    let d = Decoding::from_desc(&desc)?;
    Ok(NormalMapOptions {
        encoding: match d.encoding {
            GlintsEncoding::Auto => io::Encoding::Auto,
            GlintsEncoding::Unorm => io::Encoding::Unorm,
            GlintsEncoding::Signed => io::Encoding::Signed,
        },
        flip_y: d.flip_y,
        addressing: d.addressing,
        precision: Precision::Exact,
    })
}

/// The in-memory image source `data[0..size]` in `format`, both borrowed from the caller.
///
/// # Safety
/// `data` is null or points to `size` readable bytes; `format` is null or a C string.
unsafe fn memory_source<'a>(
    data: *const c_void,
    size: usize,
    format: *const c_char,
) -> Result<io::ImageSource<'a>, Failure> {
    if data.is_null() {
        return Err(Failure::null("data"));
    }
    if format.is_null() {
        return Err(Failure::null("format"));
    }
    // SAFETY: non-null and `size` bytes readable (contract); `check_extent` inside `slice`
    // refuses sizes beyond `isize::MAX`.
    let bytes = unsafe { slice(data.cast::<u8>(), size, "data") }?;
    // SAFETY: non-null and NUL-terminated (contract).
    let format = unsafe { CStr::from_ptr(format) }
        .to_str()
        .map_err(|_| Failure::invalid("`format` is not UTF-8"))?;
    if format.is_empty() {
        return Err(Failure::invalid(
            "`format` is empty (give an extension or format name, e.g. \"png\")",
        ));
    }
    Ok(io::ImageSource::Memory { bytes, format })
}

/// As `glints_normal_map_load`, from an image file's `size` bytes at `data`, in the file
/// format `format` names (an extension or OpenImageIO format name: `"png"`, `"exr"`,
/// `"tif"`). Formats whose OpenImageIO reader cannot read from memory are
/// `GLINTS_ERROR_IO`, as are bytes that are not such an image; no file is opened.
///
/// `data`: borrowed (used during the call only). `format`: borrowed, NUL-terminated UTF-8.
/// `desc`: borrowed; null means the defaults. `out_map`: borrowed, written with a new handle
/// (reference count 1) that the caller owns; untouched on failure.
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_load_from_memory(
    data: *const c_void,
    size: usize,
    format: *const c_char,
    desc: *const GlintsNormalMapDesc,
    out_map: *mut *mut GlintsNormalMap,
) -> GlintsError {
    guard("glints_normal_map_load_from_memory", || {
        check_out(out_map, "out_map")?;
        // SAFETY: `data`, `size`, `format` and `desc` as the contract above.
        let source = unsafe { memory_source(data, size, format) }?;
        // SAFETY: as above.
        let options = unsafe { load_options(desc) }?;
        let map = io::load_normal_map_from(source, &options).map_err(io_failure)?;
        // SAFETY: checked non-null above.
        unsafe { publish(map, out_map) };
        Ok(())
    })
}

/// Loads a height map (first colour channel; unsigned integer files read as `[0, 1]`) and
/// converts it to normals by central differences. `scale` is the surface height, in texel
/// widths, of one unit of stored height (finite; 0 gives a flat map). Non-finite heights
/// give ⊥ texels. An unreadable file is `GLINTS_ERROR_IO`.
///
/// `path`: borrowed, NUL-terminated file name (bytes given to the OS as is; UTF-8
/// recommended). `addressing`: a `GlintsAddressing` value,
/// also used for the differences at the edges. `out_map`: borrowed, written with a new
/// handle that the caller owns; untouched on failure.
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_load_height(
    path: *const c_char,
    scale: f64,
    addressing: u32,
    out_map: *mut *mut GlintsNormalMap,
) -> GlintsError {
    guard("glints_normal_map_load_height", || {
        check_out(out_map, "out_map")?;
        // SAFETY: `path` is null or a C string (contract).
        let path = unsafe { c_path(path) }?;
        if !scale.is_finite() {
            return Err(Failure::invalid(format!(
                "scale = {} is not finite",
                num(scale)
            )));
        }
        let addressing = addressing_from_u32(addressing, "addressing")?;
        let map = io::load_height_map_as_normals(path, scale, addressing).map_err(io_failure)?;
        // SAFETY: checked non-null above.
        unsafe { publish(map, out_map) };
        Ok(())
    })
}

/// As `glints_normal_map_load_height`, from an image file's `size` bytes at `data` in the
/// file format `format` names (see `glints_normal_map_load_from_memory`).
///
/// `data`: borrowed (used during the call only). `format`: borrowed, NUL-terminated UTF-8.
/// `addressing`: a `GlintsAddressing` value. `out_map`: borrowed, written with a new handle
/// that the caller owns; untouched on failure.
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_load_height_from_memory(
    data: *const c_void,
    size: usize,
    format: *const c_char,
    scale: f64,
    addressing: u32,
    out_map: *mut *mut GlintsNormalMap,
) -> GlintsError {
    guard("glints_normal_map_load_height_from_memory", || {
        check_out(out_map, "out_map")?;
        // SAFETY: `data`, `size` and `format` as the contract above.
        let source = unsafe { memory_source(data, size, format) }?;
        if !scale.is_finite() {
            return Err(Failure::invalid(format!(
                "scale = {} is not finite",
                num(scale)
            )));
        }
        let addressing = addressing_from_u32(addressing, "addressing")?;
        let map = io::load_height_map_from(source, scale, addressing).map_err(io_failure)?;
        // SAFETY: checked non-null above.
        unsafe { publish(map, out_map) };
        Ok(())
    })
}

/// Adds a reference to `map` (null is ignored). Thread-safe.
///
/// `map`: borrowed; the caller owns one more reference afterwards.
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_retain(map: *mut GlintsNormalMap) {
    // SAFETY: `map` is null or a live handle (handle module invariant).
    guard_value("glints_normal_map_retain", (), || unsafe {
        handle::retain(map)
    })
}

/// Drops a reference to `map`, freeing it with the last one (null is ignored).
/// Thread-safe, but no call may be using `map` through this reference at the same time.
///
/// `map`: taken (this reference).
#[no_mangle]
pub unsafe extern "C" fn glints_normal_map_release(map: *mut GlintsNormalMap) {
    // SAFETY: `map` is null or a live handle, and this reference is the caller's.
    guard_value("glints_normal_map_release", (), || unsafe {
        handle::release(map)
    })
}
