//! Image input through OpenImageIO and image output (EXR, PNG).
//!
//! - [`oiio`]: the safe wrapper over the OpenImageIO shim (`oiio_shim.cpp`): read any image
//!   OIIO reads as float pixels, write images (TIFF and friends). The common EXRs are read
//!   by the `exr` crate instead (`exr_input`), with the same results, so that a scene of EXR
//!   images never loads OpenImageIO.
//! - [`environment_map`]: lat-long environment images as linear RGB.
//! - [`normal_map`]: normal and height maps from image files, decoded as docs/design.md §2.2 states.
//! - [`output`]: linear EXR (whole, or a data window inside a display window), sRGB PNG and
//!   false-colour PNG output.
//! - [`exr_window`]: an RGB EXR read with its data and display windows.
//! - [`tonemap`]: exposure and tone curves of the PNG previews.
//!
//! Every writer here is atomic: it writes `<name>.tmp-<pid>` in the target's directory and
//! renames it over the target, removing the temporary file on error.

mod atomic;
pub mod environment_map;
mod error;
mod exr_header;
mod exr_input;
pub mod exr_window;
pub mod normal_map;
pub mod oiio;
pub mod output;
pub mod tonemap;

pub use atomic::{check_writable, remove_temporaries_on_signal, same_file, write_text};
pub use environment_map::load_environment_map;
pub use error::IoError;
pub use exr_window::{read_exr_rgb_window, WindowedRgb};
pub use normal_map::{
    load_height_map_as_normals, load_height_map_from, load_normal_map, load_normal_map_from,
    Encoding, NormalMapOptions,
};
pub use oiio::{
    image_needs_oiio, image_size, image_size_of, load_oiio, oiio_loaded, oiio_version, read_image,
    read_image_from, read_image_limited, write_image, Image, ImageSource, ImageView, PixelFormat,
    MAX_IMAGE_VALUES,
};
pub use output::{
    stage_exr_luminance, stage_exr_rgb, stage_exr_rgb_window, stage_png_false_color,
    stage_png_srgb, write_exr_luminance, write_exr_rgb, write_png_false_color, write_png_srgb,
    ExrWindow, FalseColorRange, StagedFile,
};
pub use tonemap::Tonemap;
