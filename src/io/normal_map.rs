//! Normal maps and height maps from image files (docs/design.md §2.1, §2.2).
//!
//! Texel `(i, j)` is pixel column `i`, row `j` counted from the top of the file as stored.
//! The tangent frame is the OpenGL convention: `+x` along increasing columns, `+y` up the
//! image; `flip_y` reads DirectX-convention maps (green pointing down).

use std::path::Path;

use super::oiio::{read_image_from, read_image_rows, ImageSource, MAX_IMAGE_VALUES};
use super::IoError;
use crate::ndf::height::normals_from_height;
use crate::ndf::normal_map::{decode_normal, MapBuilder};
use crate::ndf::{Addressing, NormalMap, NormalMapError, Precision};

/// How stored channel values become normal components.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Encoding {
    /// By the stored pixel type: unsigned integer formats are [`Encoding::Unorm`], float
    /// (and signed integer, which OIIO reads as `[-1, 1]`) formats [`Encoding::Signed`].
    #[default]
    Auto,
    /// Unsigned-normalised: `n = 2c − 1` for `c ∈ [0, 1]`.
    Unorm,
    /// Signed values as stored: `n = c`.
    Signed,
}

/// Options for [`load_normal_map`]; the default is `Auto`, no flip, wrap addressing,
/// lossless storage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NormalMapOptions {
    pub encoding: Encoding,
    /// Negate `ny` after decoding (for DirectX-convention maps).
    pub flip_y: bool,
    pub addressing: Addressing,
    /// How the map stores its texels.
    pub precision: Precision,
}

fn map_error(path: &Path, e: NormalMapError) -> IoError {
    IoError::Unsupported {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Colour channels of an image (all but alpha) and their indices, at most three.
fn colour_channels(channels: usize, alpha_channel: Option<usize>) -> Vec<usize> {
    (0..channels)
        .filter(|&c| Some(c) != alpha_channel)
        .take(3)
        .collect()
}

/// Loads a tangent-space normal map. With 3 or more colour channels the first three are
/// `(nx, ny, nz)` (alpha and extra channels are ignored); with 2, they are `(nx, ny)` and
/// `nz = sqrt(max(0, 1 − nx² − ny²))` (so `nx² + ny² ≥ 1` gives `nz = 0`, i.e. ⊥); one channel
/// is an error that points at [`load_height_map_as_normals`]. Decoding follows
/// `options.encoding`, then `flip_y`; the normal is then normalised, and invalid normals
/// (non-finite, near zero, `nz ≤ 0`) become ⊥ texels counted by
/// [`NormalMap::invalid_count`] — they are not an error.
pub fn load_normal_map(path: &Path, options: &NormalMapOptions) -> Result<NormalMap, IoError> {
    load_normal_map_from(ImageSource::File(path), options)
}

/// [`load_normal_map`] from a file or from an image file's bytes in memory.
pub fn load_normal_map_from(
    source: ImageSource<'_>,
    options: &NormalMapOptions,
) -> Result<NormalMap, IoError> {
    let path = &source.label();
    // Rows stream from the file into the map's storage: no full-image float copy.
    let mut builder: Option<MapBuilder> = None;
    let mut texels = Vec::new();
    let info = read_image_rows(source, MAX_IMAGE_VALUES, |info, _, rows| {
        let colour = colour_channels(info.channels, info.alpha_channel);
        if colour.len() < 2 {
            return Err(IoError::TooFewChannels {
                path: path.to_path_buf(),
                channels: colour.len(),
                alpha: info.alpha_channel.is_some(),
            });
        }
        let unorm = match options.encoding {
            Encoding::Auto => info.format.is_unsigned_integer(),
            Encoding::Unorm => true,
            Encoding::Signed => false,
        };
        let decode = |c: f32| if unorm { 2.0 * c - 1.0 } else { c };
        let y_sign = if options.flip_y { -1.0 } else { 1.0 };
        texels.clear();
        texels.extend(rows.chunks_exact(info.channels).map(|px| {
            let x = decode(px[colour[0]]);
            let y = y_sign * decode(px[colour[1]]);
            let z = match colour.get(2) {
                Some(&c) => decode(px[c]),
                None => (1.0 - x * x - y * y).max(0.0).sqrt(),
            };
            decode_normal([x, y, z])
        }));
        builder
            .get_or_insert_with(|| MapBuilder::new(info.width, info.height, options.precision))
            .push_rows(&texels);
        Ok(())
    })?;
    match builder {
        Some(b) => Ok(b.finish(options.addressing)),
        // No rows: an empty image, refused as the map constructors refuse it.
        None => NormalMap::from_normals(info.width, info.height, &[], options.addressing)
            .map_err(|e| map_error(path, e)),
    }
}

/// Loads a height map and converts it with [`normals_from_height`] (central differences;
/// `scale` is surface height in texel widths per unit of stored height, stored heights being
/// OIIO's float values: `[0, 1]` for unsigned integer files). The first colour channel is the
/// height; non-finite heights give ⊥ texels.
pub fn load_height_map_as_normals(
    path: &Path,
    scale: f64,
    addressing: Addressing,
) -> Result<NormalMap, IoError> {
    load_height_map_from(ImageSource::File(path), scale, addressing)
}

/// [`load_height_map_as_normals`] from a file or from an image file's bytes in memory.
pub fn load_height_map_from(
    source: ImageSource<'_>,
    scale: f64,
    addressing: Addressing,
) -> Result<NormalMap, IoError> {
    let path = &source.label();
    if !scale.is_finite() {
        return Err(IoError::InvalidOption {
            path: path.to_path_buf(),
            message: format!("height scale {scale} is not finite"),
        });
    }
    let image = read_image_from(source, MAX_IMAGE_VALUES)?;
    let channel = colour_channels(image.channels, image.alpha_channel)
        .first()
        .copied()
        .unwrap_or(0);
    let heights: Vec<f32> = image
        .pixels
        .chunks_exact(image.channels)
        .map(|px| px[channel])
        .collect();
    normals_from_height(&heights, image.width, image.height, scale, addressing)
        .map_err(|e| map_error(path, e))
}
