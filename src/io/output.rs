//! Image output: linear float EXR, 8-bit sRGB PNG and false-colour PNG.
//!
//! Pixels are row-major from the top row; RGB is interleaved `[r, g, b, r, g, b, …]`.
//! Every writer is atomic (see [`super`]): a failed write leaves neither a partial target
//! nor a temporary file.

use std::io::BufWriter;
use std::path::Path;

use exr::prelude::{
    AnyChannel, AnyChannels, Encoding as ExrEncoding, FlatSamples, Image as ExrImage,
    IntegerBounds, Layer, LayerAttributes, SmallVec, WritableImage,
};

use super::atomic::TempTarget;
use super::IoError;

fn check_size(path: &Path, w: usize, h: usize, channels: usize, len: usize) -> Result<(), IoError> {
    let invalid = |message: String| IoError::InvalidImage {
        path: path.to_path_buf(),
        message,
    };
    if w == 0 || h == 0 {
        return Err(invalid(format!("zero-size image ({w}×{h})")));
    }
    let expected = w
        .checked_mul(h)
        .and_then(|n| n.checked_mul(channels))
        .ok_or_else(|| invalid(format!("{w}×{h}×{channels} overflows")))?;
    if len != expected {
        return Err(invalid(format!(
            "{w}×{h} with {channels} channel(s) needs {expected} values, got {len}"
        )));
    }
    Ok(())
}

/// A finished image in its temporary file beside the target, not yet in place: commit it,
/// or drop it to remove it. Staging several outputs and committing them together keeps a
/// late failure from leaving some outputs new and others old.
pub struct StagedFile(TempTarget);

impl StagedFile {
    /// Renames the temporary over the target.
    pub fn commit(self) -> Result<(), IoError> {
        self.0.commit()
    }
}

/// Writes a temporary file: `write` fills it, then it is flushed and synced.
fn stage(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<std::fs::File>) -> Result<(), String>,
) -> Result<StagedFile, IoError> {
    let mut target = TempTarget::new(path)?;
    let fail = |message: String| IoError::Write {
        path: path.to_path_buf(),
        message,
    };
    let mut out = BufWriter::new(target.create()?);
    write(&mut out).map_err(fail)?;
    let file = out
        .into_inner()
        .map_err(|e| fail(format!("cannot flush: {}", e.error())))?;
    file.sync_all()
        .map_err(|e| fail(format!("cannot sync: {e}")))?;
    drop(file);
    Ok(StagedFile(target))
}

/// Where an EXR's pixels (its data window) sit in the whole image (its display window),
/// both with the display window's top-left corner at `(0, 0)`: pixels `x0..x0 + w` of rows
/// `y0..y0 + h` of a `display_width × display_height` image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExrWindow {
    pub display_width: usize,
    pub display_height: usize,
    pub x0: usize,
    pub y0: usize,
}

/// Writes a float32 EXR with the given named channels (each `w·h` values), ZIP compressed;
/// its data window is `window`'s (the whole display window when `None`).
fn stage_exr_channels(
    path: &Path,
    w: usize,
    h: usize,
    window: Option<ExrWindow>,
    channels: Vec<(&str, Vec<f32>)>,
) -> Result<StagedFile, IoError> {
    let list: SmallVec<[AnyChannel<FlatSamples>; 4]> = channels
        .into_iter()
        .map(|(name, data)| AnyChannel::new(name, FlatSamples::F32(data)))
        .collect();
    let mut attributes = LayerAttributes::default();
    if let Some(win) = window {
        let origin = |v: usize| {
            i32::try_from(v).map_err(|_| IoError::InvalidImage {
                path: path.to_path_buf(),
                message: format!("data window origin {v} exceeds the EXR coordinate range"),
            })
        };
        attributes.layer_position = (origin(win.x0)?, origin(win.y0)?).into();
    }
    let layer = Layer::new(
        (w, h),
        attributes,
        ExrEncoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    let mut image = ExrImage::from_layer(layer);
    if let Some(win) = window {
        image.attributes.display_window =
            IntegerBounds::new((0, 0), (win.display_width, win.display_height));
    }
    stage(path, |out| {
        image
            .write()
            .to_buffered(out)
            .map_err(|e| format!("EXR encoder: {e}"))
    })
}

/// Writes linear RGB (`3·w·h` values) as a float32 EXR with channels `R`, `G`, `B`.
pub fn write_exr_rgb(path: &Path, w: usize, h: usize, rgb: &[f32]) -> Result<(), IoError> {
    stage_exr_rgb(path, w, h, rgb)?.commit()
}

/// [`write_exr_rgb`] up to the rename: the EXR waits in its temporary file.
pub fn stage_exr_rgb(path: &Path, w: usize, h: usize, rgb: &[f32]) -> Result<StagedFile, IoError> {
    stage_exr_rgb_window(path, w, h, None, rgb)
}

/// [`stage_exr_rgb`] of a `w × h` part of a larger image: the EXR's data window is `w × h`
/// at `(window.x0, window.y0)` inside the display window `window.display_width ×
/// window.display_height` (`None`: the whole image, as [`stage_exr_rgb`]).
pub fn stage_exr_rgb_window(
    path: &Path,
    w: usize,
    h: usize,
    window: Option<ExrWindow>,
    rgb: &[f32],
) -> Result<StagedFile, IoError> {
    check_size(path, w, h, 3, rgb.len())?;
    if let Some(win) = window {
        if win
            .x0
            .checked_add(w)
            .map_or(true, |x1| x1 > win.display_width)
            || win
                .y0
                .checked_add(h)
                .map_or(true, |y1| y1 > win.display_height)
        {
            return Err(IoError::InvalidImage {
                path: path.to_path_buf(),
                message: format!(
                    "data window {w}×{h} at ({}, {}) is not inside the {}×{} display window",
                    win.x0, win.y0, win.display_width, win.display_height
                ),
            });
        }
    }
    let plane = |c: usize| rgb.iter().skip(c).step_by(3).copied().collect::<Vec<f32>>();
    stage_exr_channels(
        path,
        w,
        h,
        window,
        vec![("R", plane(0)), ("G", plane(1)), ("B", plane(2))],
    )
}

/// Writes one scalar per pixel (`w·h` values) as a float32 EXR with a single channel `Y`.
pub fn write_exr_luminance(path: &Path, w: usize, h: usize, y: &[f32]) -> Result<(), IoError> {
    stage_exr_luminance(path, w, h, y)?.commit()
}

/// [`write_exr_luminance`] up to the rename: the EXR waits in its temporary file.
pub fn stage_exr_luminance(
    path: &Path,
    w: usize,
    h: usize,
    y: &[f32],
) -> Result<StagedFile, IoError> {
    check_size(path, w, h, 1, y.len())?;
    stage_exr_channels(path, w, h, None, vec![("Y", y.to_vec())])
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value, clamped to `[0, 1]` first;
/// NaN maps to 0.
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// An 8-bit code of a value in `[0, 1]` (rounded to nearest).
fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn stage_png_rgb8(path: &Path, w: usize, h: usize, bytes: &[u8]) -> Result<StagedFile, IoError> {
    let too_big = || IoError::InvalidImage {
        path: path.to_path_buf(),
        message: format!("{w}×{h} is too large for PNG"),
    };
    let (w32, h32) = (
        u32::try_from(w).map_err(|_| too_big())?,
        u32::try_from(h).map_err(|_| too_big())?,
    );
    stage(path, |out| {
        let mut encoder = png::Encoder::new(out, w32, h32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = encoder
            .write_header()
            .map_err(|e| format!("PNG encoder: {e}"))?;
        writer
            .write_image_data(bytes)
            .map_err(|e| format!("PNG encoder: {e}"))?;
        writer.finish().map_err(|e| format!("PNG encoder: {e}"))
    })
}

/// Writes linear RGB (`3·w·h` values) as an 8-bit sRGB PNG: each value clamped to `[0, 1]`
/// (NaN → 0), encoded with the sRGB transfer function, rounded; tagged with an `sRGB` chunk.
pub fn write_png_srgb(path: &Path, w: usize, h: usize, rgb: &[f32]) -> Result<(), IoError> {
    stage_png_srgb(path, w, h, rgb)?.commit()
}

/// [`write_png_srgb`] up to the rename: the PNG waits in its temporary file.
pub fn stage_png_srgb(path: &Path, w: usize, h: usize, rgb: &[f32]) -> Result<StagedFile, IoError> {
    check_size(path, w, h, 3, rgb.len())?;
    let bytes: Vec<u8> = rgb.iter().map(|&v| to_u8(linear_to_srgb(v))).collect();
    stage_png_rgb8(path, w, h, &bytes)
}

/// How [`write_png_false_color`] maps a scalar to the colour map's `[0, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FalseColorRange {
    /// `(v − min) / (max − min)`.
    Linear { min: f32, max: f32 },
    /// `(log10 v − log10 min) / (log10 max − log10 min)`, for `0 < min < max`; values
    /// `≤ min` (including 0) take the lowest colour.
    Log { min: f32, max: f32 },
}

impl FalseColorRange {
    /// A log range spanning `decades` powers of ten below the largest finite positive
    /// value (`[1e-decades, 1]` if there is none).
    pub fn auto_log(values: &[f32], decades: f32) -> Self {
        let max = values
            .iter()
            .copied()
            .filter(|v| v.is_finite() && *v > 0.0)
            .fold(0.0f32, f32::max);
        let max = if max > 0.0 { max } else { 1.0 };
        FalseColorRange::Log {
            min: max * 10f32.powf(-decades.abs().max(1e-3)),
            max,
        }
    }

    /// The position of `v` in `[0, 1]`; NaN and degenerate ranges give 0.
    fn position(self, v: f32) -> f32 {
        let u = match self {
            FalseColorRange::Linear { min, max } => (v - min) / (max - min),
            FalseColorRange::Log { min, max } => {
                if v > min {
                    (v / min).log10() / (max / min).log10()
                } else {
                    0.0 // also NaN
                }
            }
        };
        if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else if u == f32::INFINITY {
            1.0
        } else {
            0.0
        }
    }
}

/// An inferno-like colour map: 9 stops sampled from matplotlib's `inferno` (sRGB bytes),
/// linearly interpolated in sRGB. Black-purple (0) through red and orange to pale yellow (1).
const INFERNO: [[f32; 3]; 9] = [
    [0.0, 0.0, 4.0],
    [31.0, 12.0, 72.0],
    [85.0, 15.0, 109.0],
    [136.0, 34.0, 106.0],
    [186.0, 54.0, 85.0],
    [227.0, 89.0, 51.0],
    [249.0, 140.0, 10.0],
    [249.0, 201.0, 50.0],
    [252.0, 255.0, 164.0],
];

/// The colour-map value at `u ∈ [0, 1]`, as sRGB bytes.
fn inferno(u: f32) -> [u8; 3] {
    let x = u.clamp(0.0, 1.0) * (INFERNO.len() - 1) as f32;
    let k = (x.floor() as usize).min(INFERNO.len() - 2);
    let f = x - k as f32;
    let (a, b) = (INFERNO[k], INFERNO[k + 1]);
    [0, 1, 2].map(|c| (a[c] + f * (b[c] - a[c])).round().clamp(0.0, 255.0) as u8)
}

/// Writes a scalar image (`w·h` values) as an 8-bit PNG through an inferno-like colour map,
/// positions given by `range`; NaN takes the lowest colour.
pub fn write_png_false_color(
    path: &Path,
    w: usize,
    h: usize,
    values: &[f32],
    range: FalseColorRange,
) -> Result<(), IoError> {
    stage_png_false_color(path, w, h, values, range)?.commit()
}

/// [`write_png_false_color`] up to the rename: the PNG waits in its temporary file.
pub fn stage_png_false_color(
    path: &Path,
    w: usize,
    h: usize,
    values: &[f32],
    range: FalseColorRange,
) -> Result<StagedFile, IoError> {
    check_size(path, w, h, 1, values.len())?;
    let bytes: Vec<u8> = values
        .iter()
        .flat_map(|&v| inferno(range.position(v)))
        .collect();
    stage_png_rgb8(path, w, h, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_transfer_matches_the_standard() {
        assert_eq!(linear_to_srgb(0.0), 0.0);
        assert!((linear_to_srgb(1.0) - 1.0).abs() < 1e-6);
        assert_eq!(to_u8(linear_to_srgb(1.0)), 255);
        assert_eq!(linear_to_srgb(f32::NAN), 0.0);
        assert_eq!(linear_to_srgb(-3.0), 0.0);
        assert_eq!(linear_to_srgb(7.0), linear_to_srgb(1.0));
        assert!((linear_to_srgb(0.001) - 0.012_92).abs() < 1e-7);
        // 18% grey encodes to ≈ 0.4614 (118/255).
        assert!((linear_to_srgb(0.18) - 0.461_356).abs() < 1e-5);
        assert_eq!(to_u8(linear_to_srgb(0.5)), 188);
    }

    #[test]
    fn false_color_positions_and_ends() {
        let lin = FalseColorRange::Linear { min: 1.0, max: 3.0 };
        assert_eq!(lin.position(2.0), 0.5);
        assert_eq!(lin.position(f32::NAN), 0.0);
        assert_eq!(lin.position(10.0), 1.0);
        let log = FalseColorRange::Log {
            min: 0.01,
            max: 100.0,
        };
        assert!((log.position(1.0) - 0.5).abs() < 1e-6);
        assert_eq!(log.position(0.0), 0.0);
        assert_eq!(log.position(f32::INFINITY), 1.0);
        assert_eq!(inferno(0.0), [0, 0, 4]);
        assert_eq!(inferno(1.0), [252, 255, 164]);
        assert_eq!(inferno(0.5), [186, 54, 85]);
        let auto = FalseColorRange::auto_log(&[0.0, f32::NAN, 5.0, 50.0], 3.0);
        let FalseColorRange::Log { min, max } = auto else {
            panic!("{auto:?}")
        };
        assert_eq!(max, 50.0);
        assert!((min - 0.05).abs() < 1e-7, "{min}");
    }
}
