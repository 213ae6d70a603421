//! `[film]`: the image's size, pixel filter, samples and background.

use crate::limits::{check_film, radiance, MAX_FILTER_SIGMA};
use crate::scene::FilmSpec;
use crate::text::num;
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct FilmFile {
    width: usize,
    height: usize,
    filter_sigma: f64,
    spp: u32,
    pub background: Option<[f64; 3]>,
}

impl Default for FilmFile {
    fn default() -> Self {
        FilmFile {
            width: 800,
            height: 600,
            filter_sigma: 0.5,
            spp: 1,
            background: None,
        }
    }
}

/// The film `f` describes, checked.
pub(super) fn film_spec(f: &FilmFile) -> Result<FilmSpec, String> {
    if !(f.filter_sigma > 0.0 && f.filter_sigma <= MAX_FILTER_SIGMA) {
        return Err(format!(
            " [film]: filter_sigma must be in (0, 1e3] pixels, got {}",
            num(f.filter_sigma)
        ));
    }
    check_film(f.width, f.height, f.spp).map_err(|e| format!(" [film]: {e}"))?;
    Ok(FilmSpec {
        width: f.width,
        height: f.height,
        filter_sigma: f.filter_sigma,
        spp: f.spp,
        background: radiance(f.background.unwrap_or_default(), "[film] background")
            .map_err(|e| format!(" {e}"))?,
    })
}
