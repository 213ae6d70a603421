//! Reading an RGB EXR together with where its data window sits in its display window, for
//! assembling crops and tiles (`glints stitch`).

use super::output::ExrWindow;
use super::IoError;
use exr::prelude::{read_first_flat_layer_from_file, MetaData};
use std::path::Path;

/// Most values (pixels × 3) of one EXR [`read_exr_rgb_window`] reads, checked on the header
/// before any pixel is decoded.
pub const MAX_WINDOW_VALUES: usize = super::oiio::MAX_IMAGE_VALUES;

/// The pixels of an EXR's data window and where they sit.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowedRgb {
    pub window: ExrWindow,
    /// Data window size, pixels.
    pub width: usize,
    pub height: usize,
    /// Interleaved linear RGB, `3 · width · height` values, row-major from the top row.
    pub rgb: Vec<f32>,
}

/// Reads the `R`, `G`, `B` channels of a single-layer EXR and its windows. The display
/// window must start at `(0, 0)` and hold the data window.
pub fn read_exr_rgb_window(path: &Path) -> Result<WindowedRgb, IoError> {
    let unsupported = |message: String| IoError::Unsupported {
        path: path.to_path_buf(),
        message,
    };
    let meta = MetaData::read_from_file(path, false).map_err(|e| IoError::NotReadable {
        path: path.to_path_buf(),
        message: format!("EXR header: {e}"),
    })?;
    if meta.headers.len() != 1 {
        return Err(unsupported(format!(
            "{} layers; only single-layer EXRs are read",
            meta.headers.len()
        )));
    }
    let header = &meta.headers[0];
    if header.deep {
        return Err(unsupported("deep data".into()));
    }
    let display = header.shared_attributes.display_window;
    let origin = header.own_attributes.layer_position;
    let (w, h) = (header.layer_size.x(), header.layer_size.y());
    if display.position.x() != 0 || display.position.y() != 0 {
        return Err(unsupported(format!(
            "display window starts at ({}, {}), not (0, 0)",
            display.position.x(),
            display.position.y()
        )));
    }
    let (dw, dh) = (display.size.x(), display.size.y());
    let inside = origin.x() >= 0
        && origin.y() >= 0
        && origin.x() as usize + w <= dw
        && origin.y() as usize + h <= dh;
    if !inside {
        return Err(unsupported(format!(
            "data window {w}×{h} at ({}, {}) is not inside the {dw}×{dh} display window",
            origin.x(),
            origin.y()
        )));
    }
    if w.saturating_mul(h).saturating_mul(3) > MAX_WINDOW_VALUES {
        return Err(unsupported(format!(
            "data window {w}×{h} exceeds {MAX_WINDOW_VALUES} values"
        )));
    }
    let image = read_first_flat_layer_from_file(path).map_err(|e| IoError::NotReadable {
        path: path.to_path_buf(),
        message: format!("EXR: {e}"),
    })?;
    let channels = &image.layer_data.channel_data.list;
    let plane = |name: &str| {
        channels
            .iter()
            .find(|c| c.name.to_string() == name)
            .map(|c| c.sample_data.values_as_f32().collect::<Vec<f32>>())
            .ok_or_else(|| unsupported(format!("no {name} channel")))
    };
    let (r, g, b) = (plane("R")?, plane("G")?, plane("B")?);
    if r.len() != w * h {
        return Err(unsupported(format!(
            "{} samples per channel for a {w}×{h} data window",
            r.len()
        )));
    }
    let rgb = r
        .iter()
        .zip(&g)
        .zip(&b)
        .flat_map(|((&r, &g), &b)| [r, g, b])
        .collect();
    Ok(WindowedRgb {
        window: ExrWindow {
            display_width: dw,
            display_height: dh,
            x0: origin.x() as usize,
            y0: origin.y() as usize,
        },
        width: w,
        height: h,
        rgb,
    })
}
