//! Safe wrapper over the OpenImageIO shim (`src/io/oiio_shim.cpp`).
//!
//! Invariants the unsafe calls below rely on (and the shim's contract):
//! - every shim entry is `noexcept` and catches all C++ exceptions, returning a code and a
//!   NUL-terminated message in a buffer this module owns (`ERR_CAP` bytes);
//! - paths are passed as NUL-terminated UTF-8 (`CString`); a path that is not valid UTF-8
//!   or contains NUL is rejected before any call;
//! - the shim is a shared object embedded in the crate and loaded once, on first use
//!   ([`shim`]); its entry points are resolved by name into typed pointers that stay valid
//!   for the process (it is never unloaded);
//! - a handle from `glints_oiio_open` or `glints_oiio_open_memory` is closed exactly once,
//!   by [`Input`]'s `Drop`; one from memory borrows the bytes until then, which `Input`'s
//!   lifetime ties to the slice;
//! - `glints_oiio_read_rows` writes exactly `len` floats into a buffer of `len` floats, and
//!   the shim checks `len` equals the rows' `rows·w·c` for the size it reported.

use std::ffi::{c_char, CStr, CString};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use super::atomic::TempTarget;
use super::exr_input::{ExrBytes, NativeExr};
use super::IoError;
use std::io::{Read, Seek};

/// Opaque shim handle for an image opened for reading.
#[repr(C)]
struct RawInput {
    _private: [u8; 0],
}

// The shim's entry points' types (`oiio_shim.cpp`).
type VersionFn = unsafe extern "C" fn(buf: *mut c_char, cap: usize) -> i32;
type OpenFn = unsafe extern "C" fn(
    path: *const c_char,
    out: *mut *mut RawInput,
    width: *mut i64,
    height: *mut i64,
    channels: *mut i32,
    alpha_channel: *mut i32,
    format: *mut i32,
    err: *mut c_char,
    err_cap: usize,
) -> i32;
type OpenMemoryFn = unsafe extern "C" fn(
    data: *const u8,
    len: usize,
    format_name: *const c_char,
    out: *mut *mut RawInput,
    width: *mut i64,
    height: *mut i64,
    channels: *mut i32,
    alpha_channel: *mut i32,
    format: *mut i32,
    err: *mut c_char,
    err_cap: usize,
) -> i32;
type ReadRowsFn = unsafe extern "C" fn(
    handle: *mut RawInput,
    row_begin: i64,
    row_end: i64,
    dst: *mut f32,
    len: usize,
    err: *mut c_char,
    err_cap: usize,
) -> i32;
type TileHeightFn = unsafe extern "C" fn(handle: *mut RawInput) -> i32;
type FormatNameFn =
    unsafe extern "C" fn(handle: *mut RawInput, buf: *mut c_char, cap: usize) -> i32;
type CloseFn = unsafe extern "C" fn(handle: *mut RawInput);
type WriteFn = unsafe extern "C" fn(
    path: *const c_char,
    format_name: *const c_char,
    width: i64,
    height: i64,
    channels: i32,
    pixels: *const f32,
    len: usize,
    format: i32,
    err: *mut c_char,
    err_cap: usize,
) -> i32;

/// The shim's entry points, resolved from the shared object embedded at build time
/// (`build.rs`), which links OpenImageIO. It is loaded on the first image read or written,
/// never unloaded, and every pointer below stays valid for the process.
struct Shim {
    version: VersionFn,
    open: OpenFn,
    open_memory: OpenMemoryFn,
    read_rows: ReadRowsFn,
    tile_height: TileHeightFn,
    format_name: FormatNameFn,
    close: CloseFn,
    write: WriteFn,
}

/// The shim object's bytes: the crate carries it so that no file has to be installed.
static SHIM_OBJECT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/libglints_oiio_shim.so"));

/// The shim once loaded (or why it could not be).
static SHIM: OnceLock<Result<Shim, String>> = OnceLock::new();

/// The loaded shim (loading OpenImageIO and its libraries on the first call), or why it
/// could not be loaded.
fn shim() -> Result<&'static Shim, String> {
    SHIM.get_or_init(load_shim)
        .as_ref()
        .map_err(|e| format!("cannot load the OpenImageIO image loader: {e}"))
}

/// Loads OpenImageIO and its libraries now if they are not yet (the first image read or
/// written would); or why they cannot be loaded.
pub fn load_oiio() -> Result<(), String> {
    shim().map(|_| ())
}

/// Whether reading the image file at `path` goes through OpenImageIO: every format but the
/// EXRs the `exr` crate decodes (`io::exr_input`). A file that cannot be read at all needs it
/// neither (its read fails first).
pub fn image_needs_oiio(path: &Path) -> bool {
    matches!(
        open_native_exr(ImageSource::File(path), MAX_IMAGE_VALUES),
        Ok(None)
    )
}

/// Whether OpenImageIO is loaded (or failed to load) in this process.
pub fn oiio_loaded() -> bool {
    SHIM.get().is_some()
}

/// `dlopen`s the embedded shim from an anonymous memory file (or, where `memfd_create` is
/// unavailable, a temporary file removed once loaded) and resolves its entry points.
fn load_shim() -> Result<Shim, String> {
    use std::io::Write;
    use std::os::fd::{FromRawFd, OwnedFd};
    // SAFETY: the name is NUL-terminated; the returned descriptor, if any, is owned here.
    let fd = unsafe { libc::memfd_create(c"glints-oiio-shim".as_ptr(), libc::MFD_CLOEXEC) };
    let handle = if fd >= 0 {
        // SAFETY: `fd` is a fresh descriptor nothing else owns.
        let file = std::fs::File::from(unsafe { OwnedFd::from_raw_fd(fd) });
        (&file)
            .write_all(SHIM_OBJECT)
            .map_err(|e| format!("writing the shim to memory: {e}"))?;
        dlopen(Path::new(&format!("/proc/self/fd/{fd}")))
    } else {
        use std::os::unix::fs::OpenOptionsExt;
        let path = std::env::temp_dir().join(format!("glints-oiio-shim-{}.so", std::process::id()));
        // A new file only this user can write (never an existing one or a symlink planted
        // at the name), so nothing else can change the code between writing and loading.
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o700)
            .open(&path)
            .map_err(|e| format!("creating {}: {e}", path.display()))?;
        let written = file.write_all(SHIM_OBJECT);
        let handle = match written {
            Ok(()) => dlopen(&path),
            Err(e) => Err(format!("writing {}: {e}", path.display())),
        };
        let _ = std::fs::remove_file(&path);
        handle
    }?;
    let symbol = |name: &CStr| {
        // SAFETY: `handle` is a live library handle (never closed); `name` is NUL-terminated.
        let p = unsafe { libc::dlsym(handle, name.as_ptr()) };
        if p.is_null() {
            Err(format!("the shim lacks {}", name.to_string_lossy()))
        } else {
            Ok(p)
        }
    };
    // SAFETY: each symbol is the shim's `extern "C"` function of exactly the signature of
    // the field it is stored in (`oiio_shim.cpp`); a data pointer from `dlsym` converts to a
    // function pointer on every platform with `dlopen`.
    unsafe {
        Ok(Shim {
            version: std::mem::transmute::<*mut libc::c_void, VersionFn>(symbol(
                c"glints_oiio_version",
            )?),
            open: std::mem::transmute::<*mut libc::c_void, OpenFn>(symbol(c"glints_oiio_open")?),
            open_memory: std::mem::transmute::<*mut libc::c_void, OpenMemoryFn>(symbol(
                c"glints_oiio_open_memory",
            )?),
            read_rows: std::mem::transmute::<*mut libc::c_void, ReadRowsFn>(symbol(
                c"glints_oiio_read_rows",
            )?),
            tile_height: std::mem::transmute::<*mut libc::c_void, TileHeightFn>(symbol(
                c"glints_oiio_tile_height",
            )?),
            format_name: std::mem::transmute::<*mut libc::c_void, FormatNameFn>(symbol(
                c"glints_oiio_format_name",
            )?),
            close: std::mem::transmute::<*mut libc::c_void, CloseFn>(symbol(c"glints_oiio_close")?),
            write: std::mem::transmute::<*mut libc::c_void, WriteFn>(symbol(c"glints_oiio_write")?),
        })
    }
}

/// `dlopen(path, RTLD_NOW | RTLD_LOCAL)`, or the loader's message.
fn dlopen(path: &Path) -> Result<*mut libc::c_void, String> {
    let cpath = c_path(path)?;
    // SAFETY: `cpath` is NUL-terminated; the handle is kept for the process.
    let handle = unsafe { libc::dlopen(cpath.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
    if handle.is_null() {
        // SAFETY: `dlerror` returns NULL or a NUL-terminated message valid until the next
        // `dl*` call on this thread.
        let e = unsafe { libc::dlerror() };
        return Err(if e.is_null() {
            "dlopen failed".into()
        } else {
            unsafe { CStr::from_ptr(e) }.to_string_lossy().into_owned()
        });
    }
    Ok(handle)
}

/// Shim return codes (see `oiio_shim.cpp`); any other non-zero code (1: cannot open,
/// 4: write failed, 5: bad argument, 6: exception caught) is reported by its message.
const OK: i32 = 0;
const ERR_UNSUPPORTED: i32 = 2;
const ERR_READ: i32 = 3;
/// Size of the error-message buffer handed to the shim.
const ERR_CAP: usize = 1024;

/// The pixel type an image file stores (reading always converts to `f32`: unsigned integers
/// to `[0, 1]`, signed integers to `[-1, 1]`, floats as they are).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelFormat {
    Uint8,
    Uint16,
    Uint32,
    Int8,
    Int16,
    Int32,
    Half,
    Float,
    Double,
    /// Anything else OIIO reports (it still converts the pixels to float).
    Other,
}

impl PixelFormat {
    fn from_code(code: i32) -> Self {
        match code {
            1 => PixelFormat::Uint8,
            2 => PixelFormat::Uint16,
            3 => PixelFormat::Uint32,
            4 => PixelFormat::Int8,
            5 => PixelFormat::Int16,
            6 => PixelFormat::Int32,
            7 => PixelFormat::Half,
            8 => PixelFormat::Float,
            9 => PixelFormat::Double,
            _ => PixelFormat::Other,
        }
    }

    /// The shim's code for this format, or `None` for [`PixelFormat::Other`].
    fn code(self) -> Option<i32> {
        Some(match self {
            PixelFormat::Uint8 => 1,
            PixelFormat::Uint16 => 2,
            PixelFormat::Uint32 => 3,
            PixelFormat::Int8 => 4,
            PixelFormat::Int16 => 5,
            PixelFormat::Int32 => 6,
            PixelFormat::Half => 7,
            PixelFormat::Float => 8,
            PixelFormat::Double => 9,
            PixelFormat::Other => return None,
        })
    }

    /// Whether the format is an unsigned integer type (read back as `[0, 1]`).
    pub fn is_unsigned_integer(self) -> bool {
        matches!(
            self,
            PixelFormat::Uint8 | PixelFormat::Uint16 | PixelFormat::Uint32
        )
    }

    /// Whether the format is a floating-point type (values read back as stored).
    pub fn is_float(self) -> bool {
        matches!(
            self,
            PixelFormat::Half | PixelFormat::Float | PixelFormat::Double
        )
    }
}

/// A decoded image: `width × height` pixels of `channels` interleaved `f32` channels,
/// row-major from the top row as stored. Invariant: `pixels.len() == width·height·channels`,
/// all three non-zero.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    /// Index of the alpha channel, if the file marks one.
    pub alpha_channel: Option<usize>,
    pub pixels: Vec<f32>,
    /// The pixel type stored in the file.
    pub format: PixelFormat,
}

impl Image {
    /// The image as an [`ImageView`] (for [`write_image`]).
    pub fn view(&self) -> ImageView<'_> {
        ImageView {
            width: self.width,
            height: self.height,
            channels: self.channels,
            pixels: &self.pixels,
            format: self.format,
        }
    }
}

/// Borrowed pixels to write: like [`Image`], with `format` the pixel type to store (OIIO
/// converts from `f32`, rounding and clamping for integer types).
#[derive(Clone, Copy, Debug)]
pub struct ImageView<'a> {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    pub pixels: &'a [f32],
    pub format: PixelFormat,
}

/// An open shim handle; closes it on drop (exactly once). `'a` is the lifetime of the bytes
/// an in-memory handle reads.
struct Input<'a>(*mut RawInput, &'static Shim, PhantomData<&'a [u8]>);

impl Drop for Input<'_> {
    fn drop(&mut self) {
        // SAFETY: `self.0` came from a successful `glints_oiio_open(_memory)` and is closed
        // only here.
        unsafe { (self.1.close)(self.0) }
    }
}

/// Where an image's encoded bytes come from.
#[derive(Clone, Copy, Debug)]
pub enum ImageSource<'a> {
    /// A regular file (directories, FIFOs and devices are refused).
    File(&'a Path),
    /// An image file's bytes in memory, in the file format `format` names (an extension or
    /// OpenImageIO format name: `"png"`, `"exr"`, `"tiff"`). Read through OpenImageIO's
    /// memory reader; formats whose reader cannot read from memory are refused.
    Memory { bytes: &'a [u8], format: &'a str },
}

impl ImageSource<'_> {
    /// What errors call the source: the path, or `<in-memory png, 1234 bytes>`.
    pub fn label(&self) -> PathBuf {
        match self {
            ImageSource::File(p) => p.to_path_buf(),
            ImageSource::Memory { bytes, format } => {
                PathBuf::from(format!("<in-memory {format}, {} bytes>", bytes.len()))
            }
        }
    }
}

fn message(buf: &[u8]) -> String {
    CStr::from_bytes_until_nul(buf)
        .map(|s| s.to_string_lossy().trim().to_string())
        .unwrap_or_else(|_| String::from_utf8_lossy(buf).trim().to_string())
}

fn c_path(path: &Path) -> Result<CString, String> {
    let s = path
        .to_str()
        .ok_or_else(|| "the path is not valid UTF-8".to_string())?;
    CString::new(s).map_err(|_| "the path contains a NUL byte".to_string())
}

/// Largest expansion of deflate data (1032:1), with a margin.
const PNG_MAX_EXPANSION: u64 = 1100;

/// Values per chunk of rows [`read_image_from`] reads (4 MiB of `f32`).
const READ_CHUNK_VALUES: usize = 1 << 20;

/// Largest image [`read_image`] reads, in values (width × height × channels): 2^28, i.e.
/// 1 GiB of `f32`, e.g. 8192×8192 RGBA.
pub const MAX_IMAGE_VALUES: usize = 1 << 28;

/// Reads subimage 0, miplevel 0 of any image OpenImageIO can read, all channels converted to
/// `f32`. Only regular files of at most [`MAX_IMAGE_VALUES`] values are read (checked on the
/// header, before pixels). Straight (unassociated) alpha is kept as stored: colour is never
/// premultiplied.
pub fn read_image(path: &Path) -> Result<Image, IoError> {
    read_image_from(ImageSource::File(path), MAX_IMAGE_VALUES)
}

/// [`read_image`] with a smaller cap: images of more than `max_values` values
/// (`min(max_values, MAX_IMAGE_VALUES)`) are refused on the header.
pub fn read_image_limited(path: &Path, max_values: usize) -> Result<Image, IoError> {
    read_image_from(ImageSource::File(path), max_values)
}

/// [`read_image_limited`] from a file or from bytes in memory.
pub fn read_image_from(source: ImageSource<'_>, max_values: usize) -> Result<Image, IoError> {
    let path = source.label();
    let mut pixels: Vec<f32> = Vec::new();
    // The buffer grows chunk by chunk: a header that claims more than the file holds fails
    // on the first missing chunk instead of taking memory for the whole claim.
    let info = read_image_rows(source, max_values, |info, _, rows| {
        pixels
            .try_reserve_exact(rows.len())
            .map_err(|_| IoError::Unsupported {
                path: path.to_path_buf(),
                message: format!(
                    "{}×{}×{} floats do not fit in memory",
                    info.width, info.height, info.channels
                ),
            })?;
        pixels.extend_from_slice(rows);
        Ok(())
    })?;
    Ok(Image {
        width: info.width,
        height: info.height,
        channels: info.channels,
        alpha_channel: info.alpha_channel,
        pixels,
        format: info.format,
    })
}

/// What [`read_image_rows`] reads: an [`Image`] without its pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageInfo {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    /// Index of the alpha channel, if the file marks one.
    pub alpha_channel: Option<usize>,
    /// The pixel type stored in the file.
    pub format: PixelFormat,
}

/// [`read_image_from`] without holding the image: calls `rows(info, first_row, values)` for
/// consecutive bands of rows from the top (`values` row-major, all channels as `f32`, about
/// 4 MiB at a time; whole tiles for tiled files), with the same checks. An error from
/// `rows` stops the read and is returned.
pub fn read_image_rows(
    source: ImageSource<'_>,
    max_values: usize,
    rows: impl FnMut(&ImageInfo, usize, &[f32]) -> Result<(), IoError>,
) -> Result<ImageInfo, IoError> {
    let max_values = max_values.min(MAX_IMAGE_VALUES);
    match open_native_exr(source, max_values)? {
        Some(exr) => exr.read_rows(&source.label(), READ_CHUNK_VALUES, rows),
        None => read_image_rows_oiio(source, max_values, rows),
    }
}

/// [`read_image_rows`] through OpenImageIO, whatever the format (`max_values` at most
/// [`MAX_IMAGE_VALUES`]).
pub(super) fn read_image_rows_oiio(
    source: ImageSource<'_>,
    max_values: usize,
    mut rows: impl FnMut(&ImageInfo, usize, &[f32]) -> Result<(), IoError>,
) -> Result<ImageInfo, IoError> {
    let path = &source.label();
    let not_readable = |message: String| IoError::NotReadable {
        path: path.to_path_buf(),
        message,
    };
    let header = open_image(source, max_values)?;
    let Header {
        input,
        width,
        height,
        channels,
        alpha,
        format,
    } = header;
    let info = ImageInfo {
        width,
        height,
        channels,
        alpha_channel: usize::try_from(alpha).ok().filter(|&a| a < channels),
        format: PixelFormat::from_code(format),
    };
    let row_values = width * channels;
    // SAFETY: `input.0` is open.
    let tile = unsafe { (input.1.tile_height)(input.0) }.max(1) as usize;
    let chunk_rows = (READ_CHUNK_VALUES / row_values).max(1).div_ceil(tile) * tile;
    let mut err = [0u8; ERR_CAP];
    let mut chunk: Vec<f32> = Vec::new();
    let mut row = 0;
    while row < height {
        let end = (row + chunk_rows).min(height);
        let len = (end - row) * row_values;
        if chunk.len() < len {
            chunk
                .try_reserve_exact(len - chunk.len())
                .map_err(|_| IoError::Unsupported {
                    path: path.to_path_buf(),
                    message: format!(
                        "{} rows of {width}×{channels} floats do not fit in memory",
                        end - row
                    ),
                })?;
        }
        chunk.resize(len, 0.0);
        // SAFETY: `input.0` is open; `chunk` holds exactly `len` floats; `err` holds
        // `ERR_CAP` bytes.
        let code = unsafe {
            (input.1.read_rows)(
                input.0,
                row as i64,
                end as i64,
                chunk.as_mut_ptr(),
                len,
                err.as_mut_ptr().cast(),
                ERR_CAP,
            )
        };
        if code != OK {
            let msg = message(&err);
            return Err(not_readable(if code == ERR_READ {
                format!("cannot read its pixels: {msg}")
            } else {
                msg
            }));
        }
        rows(&info, row, &chunk[..len])?;
        row = end;
    }
    drop(input);
    Ok(info)
}

/// `(width, height, channels)` of the image [`read_image`] would read from `path`, from its
/// header only (no pixels decoded), with the same checks: a regular file OpenImageIO can
/// open, of at most [`MAX_IMAGE_VALUES`] values.
pub fn image_size(path: &Path) -> Result<(usize, usize, usize), IoError> {
    image_size_of(ImageSource::File(path))
}

/// [`image_size`] of a file or of bytes in memory.
pub fn image_size_of(source: ImageSource<'_>) -> Result<(usize, usize, usize), IoError> {
    if let Some(exr) = open_native_exr(source, MAX_IMAGE_VALUES)? {
        let info = exr.info();
        return Ok((info.width, info.height, info.channels));
    }
    let h = open_image(source, MAX_IMAGE_VALUES)?;
    Ok((h.width, h.height, h.channels))
}

/// The length of `path` if it is a regular file: a FIFO or device would block or stream
/// forever inside a reader.
fn regular_file_len(path: &Path) -> Result<u64, String> {
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err("no such file".into()),
        Err(e) => Err(e.to_string()),
        Ok(m) if m.is_dir() => Err("it is a directory".into()),
        Ok(m) if !m.is_file() => Err("it is not a regular file".into()),
        Ok(m) => Ok(m.len()),
    }
}

/// The error for an image of `width × height × channels` values over `max_values`.
fn too_many_values(
    path: &Path,
    (width, height, channels): (usize, usize, usize),
    max_values: usize,
) -> IoError {
    IoError::Unsupported {
        path: path.to_path_buf(),
        message: if max_values == MAX_IMAGE_VALUES {
            format!(
                "{width}×{height}×{channels} values exceed the limit of {MAX_IMAGE_VALUES} \
                 (2^28, e.g. 8192×8192 RGBA)"
            )
        } else {
            format!("{width}×{height}×{channels} values exceed the limit of {max_values}")
        },
    }
}

/// `source` opened for the `exr` crate ([`NativeExr`]) if it is an EXR that reader decodes,
/// after the checks OpenImageIO's path makes (a regular file, a sane header, at most
/// `max_values` values); `None` for any other image (the in-memory format must be `exr`).
pub(super) fn open_native_exr(
    source: ImageSource<'_>,
    max_values: usize,
) -> Result<Option<NativeExr<'_>>, IoError> {
    let path = &source.label();
    let not_readable = |message: String| IoError::NotReadable {
        path: path.to_path_buf(),
        message,
    };
    let bytes = match source {
        ImageSource::File(file) => {
            let len = regular_file_len(file).map_err(not_readable)?;
            let mut head = [0u8; 4];
            let mut f = std::fs::File::open(file).map_err(|e| not_readable(e.to_string()))?;
            if f.read_exact(&mut head).is_err() || !NativeExr::is_exr(&head) {
                return Ok(None);
            }
            super::exr_header::check_file(file, len).map_err(not_readable)?;
            f.rewind().map_err(|e| not_readable(e.to_string()))?;
            ExrBytes::File(std::io::BufReader::with_capacity(1 << 16, f))
        }
        ImageSource::Memory { bytes, format } => {
            let format = format.strip_prefix('.').unwrap_or(format);
            if !format.eq_ignore_ascii_case("exr") || !NativeExr::is_exr(bytes) {
                return Ok(None);
            }
            super::exr_header::check_bytes(bytes).map_err(not_readable)?;
            ExrBytes::Memory(std::io::Cursor::new(bytes))
        }
    };
    let Some(exr) = NativeExr::open(bytes) else {
        return Ok(None);
    };
    let info = exr.info();
    let size = (info.width, info.height, info.channels);
    if info
        .width
        .checked_mul(info.height)
        .and_then(|n| n.checked_mul(info.channels))
        .map_or(true, |n| n > max_values)
    {
        return Err(too_many_values(path, size, max_values));
    }
    Ok(Some(exr))
}

/// An opened image and what its header says.
struct Header<'a> {
    input: Input<'a>,
    width: usize,
    height: usize,
    channels: usize,
    alpha: i32,
    format: i32,
}

/// Opens `source` and reads its header; refuses non-regular files and images of more than
/// `max_values` values.
fn open_image(source: ImageSource<'_>, max_values: usize) -> Result<Header<'_>, IoError> {
    let path = &source.label();
    let not_readable = |message: String| IoError::NotReadable {
        path: path.to_path_buf(),
        message,
    };
    let mut err = [0u8; ERR_CAP];
    let mut raw: *mut RawInput = std::ptr::null_mut();
    let (mut width, mut height, mut channels, mut alpha, mut format) = (0i64, 0i64, 0i32, 0, 0);
    let source_bytes: u64;
    let shim: &'static Shim;
    let code = match source {
        ImageSource::File(file) => {
            source_bytes = regular_file_len(file).map_err(not_readable)?;
            super::exr_header::check_file(file, source_bytes).map_err(not_readable)?;
            let cpath = c_path(file).map_err(not_readable)?;
            shim = self::shim().map_err(not_readable)?;
            // SAFETY: all pointers point to live locals; `err` holds `ERR_CAP` bytes.
            unsafe {
                (shim.open)(
                    cpath.as_ptr(),
                    &mut raw,
                    &mut width,
                    &mut height,
                    &mut channels,
                    &mut alpha,
                    &mut format,
                    err.as_mut_ptr().cast(),
                    ERR_CAP,
                )
            }
        }
        ImageSource::Memory {
            bytes,
            format: name,
        } => {
            source_bytes = bytes.len() as u64;
            super::exr_header::check_bytes(bytes).map_err(not_readable)?;
            let cname = CString::new(name)
                .map_err(|_| not_readable("the format name contains a NUL byte".into()))?;
            shim = self::shim().map_err(not_readable)?;
            // SAFETY: `bytes` stays borrowed (and unchanged) for the returned handle's
            // lifetime ('a of `Input`); the other pointers point to live locals.
            unsafe {
                (shim.open_memory)(
                    bytes.as_ptr(),
                    bytes.len(),
                    cname.as_ptr(),
                    &mut raw,
                    &mut width,
                    &mut height,
                    &mut channels,
                    &mut alpha,
                    &mut format,
                    err.as_mut_ptr().cast(),
                    ERR_CAP,
                )
            }
        }
    };
    if code != OK {
        let msg = message(&err);
        return Err(match code {
            ERR_UNSUPPORTED => IoError::Unsupported {
                path: path.to_path_buf(),
                message: msg,
            },
            _ => not_readable(msg),
        });
    }
    let input = Input(raw, shim, PhantomData);
    // The shim validated these as positive and w·h·c as not overflowing (in bytes).
    let (width, height, channels) = (width as usize, height as usize, channels as usize);
    let len = width * height * channels;
    // Checked on the header, before any pixel memory is taken.
    if len > max_values {
        return Err(too_many_values(path, (width, height, channels), max_values));
    }
    // A PNG's pixels are deflate-compressed, which expands at most 1032×, and take at least
    // one bit per pixel plus a filter byte per row: a header claiming more than its file can
    // hold is refused before OpenImageIO (which decodes a PNG whole) takes memory for it.
    let mut name = [0u8; 64];
    // SAFETY: `input.0` is open; `name` holds 64 bytes.
    if unsafe { (input.1.format_name)(input.0, name.as_mut_ptr().cast(), name.len()) } == OK
        && message(&name) == "png"
    {
        let least_raw = height as u64 * (1 + (width as u64).div_ceil(8));
        if least_raw > PNG_MAX_EXPANSION * source_bytes + 65536 {
            return Err(not_readable(format!(
                "its header claims {width}×{height} pixels, more than its {source_bytes} bytes \
                 can hold (deflate expands at most 1032×): the file is truncated or corrupt"
            )));
        }
    }
    Ok(Header {
        input,
        width,
        height,
        channels,
        alpha,
        format,
    })
}

/// Writes an image through OpenImageIO, the file format chosen by the extension of `path`
/// (e.g. `.tif`, `.png`, `.exr`), the pixel type by `image.format`. Atomic: writes
/// `<name>.tmp-<pid>` beside `path` and renames it; on error nothing is left behind.
pub fn write_image(path: &Path, image: ImageView<'_>) -> Result<(), IoError> {
    let invalid = |message: String| IoError::InvalidImage {
        path: path.to_path_buf(),
        message,
    };
    let (w, h, c) = (image.width, image.height, image.channels);
    if w == 0 || h == 0 || c == 0 {
        return Err(invalid(format!("zero-size image ({w}×{h}, {c} channels)")));
    }
    let expected = w
        .checked_mul(h)
        .and_then(|n| n.checked_mul(c))
        .ok_or_else(|| invalid(format!("{w}×{h}×{c} overflows")))?;
    if image.pixels.len() != expected {
        return Err(invalid(format!(
            "{w}×{h}×{c} needs {expected} values, got {}",
            image.pixels.len()
        )));
    }
    let format = image
        .format
        .code()
        .ok_or_else(|| invalid("pixel format `Other` cannot be written".into()))?;
    let too_big = || invalid(format!("{w}×{h}×{c} is too large"));
    let (wi, hi) = (
        i64::try_from(w).map_err(|_| too_big())?,
        i64::try_from(h).map_err(|_| too_big())?,
    );
    let ci = i32::try_from(c).map_err(|_| too_big())?;
    let format_name = c_path(path.file_name().map(Path::new).unwrap_or(path)).map_err(invalid)?;

    let shim = shim().map_err(|message| IoError::Write {
        path: path.to_path_buf(),
        message,
    })?;
    let mut target = TempTarget::new(path)?;
    target.track();
    let ctemp = c_path(target.temp_path()).map_err(invalid)?;
    let mut err = [0u8; ERR_CAP];
    // SAFETY: strings are NUL-terminated and live; `pixels` holds `expected` floats; `err`
    // holds `ERR_CAP` bytes.
    let code = unsafe {
        (shim.write)(
            ctemp.as_ptr(),
            format_name.as_ptr(),
            wi,
            hi,
            ci,
            image.pixels.as_ptr(),
            expected,
            format,
            err.as_mut_ptr().cast(),
            ERR_CAP,
        )
    };
    if code != OK {
        // Dropping `target` removes any partial temporary file.
        return Err(IoError::Write {
            path: path.to_path_buf(),
            message: message(&err),
        });
    }
    target.commit()
}

/// The OpenImageIO version loaded at run time, e.g. `"2.4.7"` (loading it), or why it
/// cannot be loaded.
pub fn oiio_version() -> Result<String, String> {
    let shim = shim()?;
    let mut buf = [0u8; 64];
    // SAFETY: `buf` holds 64 bytes; the shim writes a NUL-terminated string into it.
    unsafe { (shim.version)(buf.as_mut_ptr().cast(), buf.len()) };
    Ok(message(&buf))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_is_dotted_numbers() {
        let v = oiio_version().unwrap();
        let parts: Vec<_> = v.split('.').collect();
        assert_eq!(parts.len(), 3, "{v}");
        assert!(parts.iter().all(|p| p.parse::<u32>().is_ok()), "{v}");
        assert!(parts[0].parse::<u32>().unwrap() >= 2, "{v}");
    }

    #[test]
    fn pixel_format_codes_round_trip() {
        for code in 1..=9 {
            assert_eq!(PixelFormat::from_code(code).code(), Some(code));
        }
        assert_eq!(PixelFormat::from_code(0), PixelFormat::Other);
    }
}
