//! Output: EXR (linear float32) and PNG (sRGB, false colour) written atomically, read back
//! with OIIO and the `png` crate and compared with the values written.

mod io_support;

use std::path::Path;

use glints::io::output::linear_to_srgb;
use glints::io::{
    read_image, write_exr_luminance, write_exr_rgb, write_image, write_png_false_color,
    write_png_srgb, FalseColorRange, ImageView, IoError, PixelFormat,
};
use io_support::dir_names;

/// Decodes an 8-bit PNG with the `png` crate: (width, height, channels, bytes).
fn decode_png(path: &Path) -> (u32, u32, usize, Vec<u8>, bool) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    let srgb = reader.info().srgb.is_some();
    (
        info.width,
        info.height,
        info.color_type.samples(),
        buf,
        srgb,
    )
}

#[test]
fn exr_rgb_and_luminance_round_trip_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (7, 3);
    let rgb: Vec<f32> = (0..w * h * 3).map(|k| (k as f32 - 10.0) * 0.37).collect();
    let path = dir.path().join("out.exr");
    write_exr_rgb(&path, w, h, &rgb).unwrap();
    let image = read_image(&path).unwrap();
    assert_eq!((image.width, image.height, image.channels), (w, h, 3));
    assert_eq!(image.format, PixelFormat::Float);
    assert_eq!(image.pixels, rgb);

    // One channel named Y (checked with the exr crate, which reports names).
    let y: Vec<f32> = (0..w * h).map(|k| 1e-3 * (k * k) as f32).collect();
    let ypath = dir.path().join("ndf.exr");
    write_exr_luminance(&ypath, w, h, &y).unwrap();
    let read = exr::prelude::read_first_flat_layer_from_file(&ypath).unwrap();
    let channels = &read.layer_data.channel_data.list;
    assert_eq!(channels.len(), 1);
    assert_eq!(channels[0].name.to_string(), "Y");
    assert_eq!(
        channels[0].sample_data,
        exr::prelude::FlatSamples::F32(y.clone())
    );
    assert_eq!(read_image(&ypath).unwrap().pixels, y);
    assert_eq!(dir_names(dir.path()), vec!["ndf.exr", "out.exr"]);
}

#[test]
fn png_srgb_uses_the_transfer_function_clamps_and_zeroes_nan() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.png");
    let rgb = [0.0, 0.18, 1.0, 0.5, 0.002, 7.0, f32::NAN, -1.0, 0.22];
    write_png_srgb(&path, 3, 1, &rgb).unwrap();
    let (w, h, channels, bytes, srgb) = decode_png(&path);
    assert_eq!((w, h, channels), (3, 1, 3));
    assert!(srgb, "the PNG must carry an sRGB chunk");
    // Hand-computed sRGB codes: 0.18 → 0.4614 → 118; 0.5 → 0.7354 → 188;
    // 0.002 → 12.92·0.002 = 0.02584 → 7 (linear segment); 0.22 → 0.5064 → 129.
    assert_eq!(bytes, vec![0, 118, 255, 188, 7, 255, 0, 0, 129]);
    for (&v, &b) in rgb.iter().zip(&bytes) {
        assert_eq!(b, (linear_to_srgb(v) * 255.0).round() as u8);
    }
}

#[test]
fn false_color_png_maps_ends_and_middle_of_a_log_range() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fc.png");
    let values = [0.0, 1e-2, 1.0, 100.0, f32::NAN, 1e9];
    let range = FalseColorRange::Log {
        min: 1e-2,
        max: 100.0,
    };
    write_png_false_color(&path, 3, 2, &values, range).unwrap();
    let (w, h, channels, bytes, _) = decode_png(&path);
    assert_eq!((w, h, channels), (3, 2, 3));
    let px: Vec<&[u8]> = bytes.chunks(3).collect();
    let (low, mid, high) = ([0u8, 0, 4], [186u8, 54, 85], [252u8, 255, 164]);
    assert_eq!(px, vec![&low[..], &low, &mid, &high, &low, &high]);
}

#[test]
fn writes_into_a_missing_directory_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no").join("such");
    let rgb = vec![0.5f32; 12];
    type Writer<'a> = Box<dyn Fn(&Path) -> Result<(), IoError> + 'a>;
    let cases: Vec<(&str, Writer)> = vec![
        ("a.exr", Box::new(|p| write_exr_rgb(p, 2, 2, &rgb))),
        (
            "b.exr",
            Box::new(|p| write_exr_luminance(p, 2, 2, &rgb[..4])),
        ),
        ("c.png", Box::new(|p| write_png_srgb(p, 2, 2, &rgb))),
        (
            "d.png",
            Box::new(|p| {
                write_png_false_color(
                    p,
                    2,
                    2,
                    &rgb[..4],
                    FalseColorRange::Linear { min: 0.0, max: 1.0 },
                )
            }),
        ),
        (
            "e.tif",
            Box::new(|p| {
                let view = ImageView {
                    width: 2,
                    height: 2,
                    channels: 3,
                    pixels: &rgb,
                    format: PixelFormat::Uint16,
                };
                write_image(p, view)
            }),
        ),
    ];
    for (name, write) in &cases {
        let target = missing.join(name);
        let err = write(&target).unwrap_err();
        assert!(matches!(err, IoError::Write { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(
            msg.contains(&format!("cannot write {}", target.display())),
            "{msg}"
        );
        assert!(
            msg.contains(&format!("directory {} does not exist", missing.display())),
            "{msg}"
        );
    }
    assert!(!missing.exists());
    assert!(dir_names(dir.path()).is_empty());
}

#[test]
fn successful_writes_leave_no_temp_file_and_replace_the_target() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("img.png");
    std::fs::write(&path, "old contents").unwrap();
    write_png_srgb(&path, 1, 1, &[1.0, 0.0, 0.0]).unwrap();
    let (_, _, _, bytes, _) = decode_png(&path);
    assert_eq!(bytes, vec![255, 0, 0]);
    let tif = dir.path().join("img.tif");
    let view = ImageView {
        width: 1,
        height: 1,
        channels: 1,
        pixels: &[0.25],
        format: PixelFormat::Float,
    };
    write_image(&tif, view).unwrap();
    assert_eq!(read_image(&tif).unwrap().pixels, vec![0.25]);
    assert_eq!(dir_names(dir.path()), vec!["img.png", "img.tif"]);
}

#[test]
fn failed_writes_leave_the_old_target_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("keep.png");
    std::fs::write(&path, "old contents").unwrap();
    // Wrong pixel count: rejected before any file is made.
    let err = write_png_srgb(&path, 2, 2, &[0.0; 5]).unwrap_err();
    assert!(err.to_string().contains("needs 12 values, got 5"), "{err}");
    let err = write_exr_rgb(&path, 0, 2, &[]).unwrap_err();
    assert!(err.to_string().contains("zero-size image (0×2)"), "{err}");
    // The target is a directory: refused before a temporary is made (only regular files
    // are replaced).
    let sub = dir.path().join("sub.exr");
    std::fs::create_dir(&sub).unwrap();
    std::fs::write(sub.join("inside"), "x").unwrap();
    let err = write_exr_luminance(&sub, 1, 1, &[1.0]).unwrap_err();
    assert!(err.to_string().contains("not a regular file"), "{err}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "old contents");
    assert_eq!(dir_names(dir.path()), vec!["keep.png", "sub.exr"]);
}
