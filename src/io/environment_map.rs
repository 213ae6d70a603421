//! Environment maps from image files: lat-long radiance as linear RGB floats (the
//! convention is [`crate::lights::environment`]'s).

use std::path::Path;

use super::oiio::read_image_limited;
use super::IoError;
use crate::lights::environment::MAX_ENV_PIXELS;
use glam::Vec3;

/// Loads a lat-long environment image as `(width, height, pixels)`, RGB row-major from the
/// top row, values as OIIO reads them (float formats as stored, integer formats in
/// `[0, 1]`; no colour-space conversion). Three or more colour channels give RGB (extra
/// channels and alpha are ignored), one is grey; two are refused. At most
/// [`MAX_ENV_PIXELS`] pixels, checked on the header (as `4 × MAX_ENV_PIXELS` values) and
/// then per pixel.
pub fn load_environment_map(path: &Path) -> Result<(usize, usize, Vec<Vec3>), IoError> {
    let image = read_image_limited(path, 4 * MAX_ENV_PIXELS)?;
    let unsupported = |message: String| IoError::Unsupported {
        path: path.to_path_buf(),
        message,
    };
    if image.width * image.height > MAX_ENV_PIXELS {
        return Err(unsupported(format!(
            "{}×{} pixels exceed the environment-map limit of {MAX_ENV_PIXELS}",
            image.width, image.height
        )));
    }
    let colour: Vec<usize> = (0..image.channels)
        .filter(|&c| Some(c) != image.alpha_channel)
        .take(3)
        .collect();
    let pick: [usize; 3] = match colour.len() {
        3 => [colour[0], colour[1], colour[2]],
        1 => [colour[0]; 3],
        n => {
            return Err(unsupported(format!(
                "an environment map needs 1 (grey) or 3+ (RGB) colour channels, it has {n}"
            )))
        }
    };
    let pixels = image
        .pixels
        .chunks_exact(image.channels)
        .map(|px| Vec3::new(px[pick[0]], px[pick[1]], px[pick[2]]))
        .collect();
    Ok((image.width, image.height, pixels))
}
