//! Splitting renders for a farm: pixel crops, tile bands and frame ranges on the command
//! line, and the file names of a frame sequence.

use glints::render::PixelWindow;
use std::path::{Path, PathBuf};

/// `--crop X0,Y0,X1,Y1`: columns `X0..X1` of rows `Y0..Y1` (half-open, pixels).
pub fn parse_crop(s: &str) -> Result<PixelWindow, String> {
    let v: Vec<usize> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<usize>()
                .map_err(|_| format!("'{p}' is not a pixel coordinate (a whole number ≥ 0)"))
        })
        .collect::<Result<_, _>>()?;
    let [x0, y0, x1, y1] = v[..] else {
        return Err(format!("expected X0,Y0,X1,Y1, got {} numbers", v.len()));
    };
    Ok(PixelWindow { x0, y0, x1, y1 })
}

/// Checks a `--crop` against a `width × height` film.
pub fn check_crop(crop: PixelWindow, width: usize, height: usize) -> Result<(), String> {
    if crop.fits(width, height) {
        return Ok(());
    }
    Err(format!(
        "--crop {},{},{},{} must satisfy X0 < X1 ≤ {width} and Y0 < Y1 ≤ {height} (the film \
         is {width}×{height}; the rectangle is half-open)",
        crop.x0, crop.y0, crop.x1, crop.y1
    ))
}

/// Tile `index` of `count` horizontal bands of a `width × height` film: rows
/// `⌊index·height/count⌋..⌊(index+1)·height/count⌋`, every column.
pub fn tile_band(
    count: usize,
    index: usize,
    width: usize,
    height: usize,
) -> Result<PixelWindow, String> {
    if count == 0 || count > height {
        return Err(format!(
            "--tiles must be in 1..={height} (one band of rows per tile on a film {height} \
             rows high), got {count}"
        ));
    }
    if index >= count {
        return Err(format!(
            "--tile-index must be in 0..{count} (below --tiles), got {index}"
        ));
    }
    // count ≤ height ≤ MAX_FILM_SIDE: the products cannot overflow.
    Ok(PixelWindow {
        x0: 0,
        y0: index * height / count,
        x1: width,
        y1: (index + 1) * height / count,
    })
}

/// `--frames A..B` (frames `A` to `B − 1`), `A..=B` (`A` to `B`) or `K` (frame `K` alone).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRange {
    pub start: u32,
    pub end: u32,
}

/// Parses [`FrameRange`].
pub fn parse_frames(s: &str) -> Result<FrameRange, String> {
    let number = |p: &str| {
        p.trim()
            .parse::<u32>()
            .map_err(|_| format!("'{p}' is not a frame number"))
    };
    let past = |k: u32| k.checked_add(1).ok_or("frame number too large");
    let (start, end) = match s.split_once("..") {
        Some((a, b)) => match b.strip_prefix('=') {
            Some(b) => (number(a)?, past(number(b)?)?),
            None => (number(a)?, number(b)?),
        },
        None => {
            let k = number(s)?;
            (k, past(k)?)
        }
    };
    if start >= end {
        return Err(format!(
            "A..B needs A < B (B is excluded), got {start}..{end}"
        ));
    }
    Ok(FrameRange { start, end })
}

/// The file of frame `frame` of a sequence named by `path`: `%04d` in the file name replaced
/// by the zero-padded frame number, else the number inserted before the extension
/// (`shot.exr` → `shot.0007.exr`).
pub fn frame_path(path: &Path, frame: u32) -> PathBuf {
    PathBuf::from(frame_pieces(path).join(&format!("{frame:04}")))
}

/// `path`, or frame `frame`'s file of the sequence it names.
pub fn output_path(path: &Path, frame: Option<u32>) -> PathBuf {
    frame.map_or_else(|| path.to_path_buf(), |k| frame_path(path, k))
}

/// The text of [`frame_path`]'s names around the frame number: frame `k`'s path is these
/// pieces joined by `k` zero-padded to four digits (`out/shot.exr` → `["out/shot.", ".exr"]`).
pub fn frame_pieces(path: &Path) -> Vec<String> {
    let name = path
        .file_name()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned());
    let mut pieces: Vec<String> = if name.contains("%04d") {
        name.split("%04d").map(str::to_owned).collect()
    } else {
        match path.extension() {
            Some(ext) => {
                let stem = path
                    .file_stem()
                    .map_or(String::new(), |s| s.to_string_lossy().into_owned());
                vec![format!("{stem}."), format!(".{}", ext.to_string_lossy())]
            }
            None => vec![format!("{name}."), String::new()],
        }
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        pieces[0] = dir.join(&pieces[0]).to_string_lossy().into_owned();
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_cover_the_film_once() {
        let h = 7;
        let mut next = 0;
        for i in 0..3 {
            let b = tile_band(3, i, 5, h).unwrap();
            assert_eq!((b.x0, b.x1, b.y0), (0, 5, next));
            next = b.y1;
        }
        assert_eq!(next, h);
        assert!(tile_band(8, 0, 5, h).unwrap_err().contains("--tiles"));
        assert!(tile_band(3, 3, 5, h).unwrap_err().contains("--tile-index"));
    }

    #[test]
    fn frame_names_and_ranges() {
        assert_eq!(
            frame_path(Path::new("out/shot.exr"), 7),
            Path::new("out/shot.0007.exr")
        );
        assert_eq!(
            frame_path(Path::new("f.%04d.png"), 12),
            Path::new("f.0012.png")
        );
        assert_eq!(frame_path(Path::new("d/%04d"), 3), Path::new("d/0003"));
        assert_eq!(frame_path(Path::new("shot"), 3), Path::new("shot.0003"));
        assert_eq!(frame_pieces(Path::new("/o/a.b.exr")), ["/o/a.b.", ".exr"]);
        assert_eq!(
            parse_frames("3..5").unwrap(),
            FrameRange { start: 3, end: 5 }
        );
        assert_eq!(parse_frames("4").unwrap(), FrameRange { start: 4, end: 5 });
        assert_eq!(
            parse_frames("2..=4").unwrap(),
            FrameRange { start: 2, end: 5 }
        );
        assert!(parse_frames("5..5").is_err());
        assert!(parse_crop("1,2,3").is_err());
        assert_eq!(
            parse_crop("1,2,3,4").unwrap(),
            PixelWindow {
                x0: 1,
                y0: 2,
                x1: 3,
                y1: 4
            }
        );
    }
}
