//! `glints stitch OUT.exr IN.exr…`: crops and tiles (EXRs whose data window is part of their
//! display window) assembled into the whole image.

use clap::Args;
use glints::io::{check_writable, read_exr_rgb_window, stage_exr_rgb, ExrWindow};
use glints::limits::{MAX_FILM_PIXELS, MAX_FILM_SIDE};
use std::path::PathBuf;

/// Most input files of one stitch.
pub const MAX_STITCH_INPUTS: usize = 1 << 16;

/// `glints stitch OUT.exr IN1.exr IN2.exr …`
#[derive(Args, Debug, Clone)]
pub struct StitchArgs {
    /// Output EXR: the whole display window.
    pub output: PathBuf,
    /// The parts (`glints render --crop` or `--tiles` outputs): one display window, data
    /// windows covering it exactly once.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
}

/// Reads every part, checks that they share one display window and cover each of its pixels
/// exactly once, and writes the whole image (bit for bit the parts' pixels).
pub fn run_stitch(args: &StitchArgs) -> Result<(), String> {
    if args.inputs.len() > MAX_STITCH_INPUTS {
        return Err(format!(
            "stitch: at most {MAX_STITCH_INPUTS} inputs, got {}",
            args.inputs.len()
        ));
    }
    check_writable(&args.output).map_err(|e| e.to_string())?;
    let mut display: Option<(ExrWindow, usize)> = None;
    let mut rgb = Vec::new();
    // Per pixel: 1 + the index of the input that filled it, 0 while empty.
    let mut owner: Vec<u32> = Vec::new();
    for (i, path) in args.inputs.iter().enumerate() {
        let part = read_exr_rgb_window(path).map_err(|e| format!("stitch: {e}"))?;
        let win = part.window;
        let (w, h) = (win.display_width, win.display_height);
        match display {
            None => {
                if w > MAX_FILM_SIDE || h > MAX_FILM_SIDE || w * h > MAX_FILM_PIXELS {
                    return Err(format!(
                        "stitch: {}: display window {w}×{h} exceeds the film limits \
                         ({MAX_FILM_SIDE} per side, {MAX_FILM_PIXELS} pixels)",
                        path.display()
                    ));
                }
                rgb = vec![0.0f32; 3 * w * h];
                owner = vec![0; w * h];
                display = Some((win, i));
            }
            Some((first, j)) if (first.display_width, first.display_height) != (w, h) => {
                return Err(format!(
                    "stitch: {} has a {w}×{h} display window, {} a {}×{} one: parts of \
                     different images",
                    path.display(),
                    args.inputs[j].display(),
                    first.display_width,
                    first.display_height
                ));
            }
            Some(_) => {}
        }
        for y in 0..part.height {
            for x in 0..part.width {
                let k = (win.y0 + y) * w + win.x0 + x;
                if owner[k] != 0 {
                    return Err(format!(
                        "stitch: {} and {} overlap (both hold pixel ({}, {}))",
                        args.inputs[owner[k] as usize - 1].display(),
                        path.display(),
                        win.x0 + x,
                        win.y0 + y
                    ));
                }
                owner[k] = i as u32 + 1;
                let src = 3 * (y * part.width + x);
                rgb[3 * k..3 * k + 3].copy_from_slice(&part.rgb[src..src + 3]);
            }
        }
    }
    let Some((win, _)) = display else {
        return Err("stitch: no inputs".into());
    };
    let w = win.display_width;
    if let Some(k) = owner.iter().position(|&o| o == 0) {
        let missing = owner.iter().filter(|&&o| o == 0).count();
        return Err(format!(
            "stitch: {missing} pixel(s) of the {w}×{} image are in no input, the first \
             ({}, {}); a crop or tile is missing",
            win.display_height,
            k % w,
            k / w
        ));
    }
    stage_exr_rgb(&args.output, w, win.display_height, &rgb)
        .and_then(|f| f.commit())
        .map_err(|e| e.to_string())
}
