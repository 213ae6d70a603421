//! Normal maps written in known encodings (PNG 8/16-bit, EXR half/float, TIFF via the OIIO
//! shim) and read back through `load_normal_map`, compared with the exact decode of the
//! stored values. Tolerance 2e-6 in (s, t): far below one 16-bit step (≈ 3e-5), so an
//! off-by-one code or a wrong encoding fails.

mod io_support;

use std::path::Path;

use exr::prelude::f16;
use glints::io::{
    load_height_map_as_normals, load_normal_map, read_image, write_image, Encoding, ImageView,
    IoError, NormalMapOptions, PixelFormat,
};
use glints::ndf::{Addressing, Texel};
use io_support::*;

const TOL: f64 = 2e-6;

fn unorm_codes(normals: &[[f64; 3]], max: f64) -> Vec<f64> {
    normals
        .iter()
        .flat_map(|n| n.map(|c| ((c + 1.0) / 2.0 * max).round()))
        .collect()
}

/// Expected decode of unorm codes `k / max`, `n = 2c − 1`, with ny negated when `flip_y`.
fn expected_unorm(codes: &[f64], max: f64, flip_y: bool) -> Vec<Option<[f64; 2]>> {
    codes
        .chunks(3)
        .map(|k| {
            let n = [0, 1, 2].map(|c| 2.0 * k[c] / max - 1.0);
            expected_st([n[0], if flip_y { -n[1] } else { n[1] }, n[2]])
        })
        .collect()
}

/// Writes `w × h` interleaved RGB `pixels` through the shim, stored as `format`.
fn write_rgb(path: &Path, w: usize, h: usize, pixels: &[f32], format: PixelFormat) {
    let view = ImageView {
        width: w,
        height: h,
        channels: 3,
        pixels,
        format,
    };
    write_image(path, view).unwrap();
}

fn load(path: &Path, encoding: Encoding, flip_y: bool) -> glints::ndf::NormalMap {
    let options = NormalMapOptions {
        encoding,
        flip_y,
        addressing: Addressing::Wrap,
        precision: Default::default(),
    };
    load_normal_map(path, &options).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn png_8bit_round_trips_to_the_quantised_decode() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("n8.png");
    let (w, h, normals) = test_normals();
    let codes = unorm_codes(&normals, 255.0);
    let bytes: Vec<u8> = codes.iter().map(|&k| k as u8).collect();
    png8(&path, w as u32, h as u32, png::ColorType::Rgb, &bytes);

    let image = read_image(&path).unwrap();
    assert_eq!((image.width, image.height, image.channels), (w, h, 3));
    assert_eq!(image.format, PixelFormat::Uint8);
    let map = load(&path, Encoding::Auto, false);
    assert_eq!((map.width(), map.height()), (w, h));
    assert_eq!(map.invalid_count(), 0);
    assert_texels(&map, &expected_unorm(&codes, 255.0, false), TOL);
    // The quantised decode differs from the unquantised normals by about one 8-bit step, so
    // the comparison above really is against the quantised values.
    let Texel::Valid(s) = map.texel_at(0, 0) else {
        panic!()
    };
    let exact = expected_st(normals[0]).unwrap();
    assert!((f64::from(s[0]) - exact[0]).abs() > 10.0 * TOL);

    // flip-y negates t exactly; the signed override reads the codes as c, not 2c − 1.
    let flipped = load(&path, Encoding::Auto, true);
    assert_texels(&flipped, &expected_unorm(&codes, 255.0, true), TOL);
    let signed = load(&path, Encoding::Signed, false);
    let expected_signed: Vec<_> = codes
        .chunks(3)
        .map(|k| expected_st([k[0] / 255.0, k[1] / 255.0, k[2] / 255.0]))
        .collect();
    assert_texels(&signed, &expected_signed, TOL);
}

#[test]
fn png_16bit_round_trips_to_the_quantised_decode() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("n16.png");
    let (w, h, normals) = test_normals();
    let codes = unorm_codes(&normals, 65535.0);
    let words: Vec<u16> = codes.iter().map(|&k| k as u16).collect();
    png16(&path, w as u32, h as u32, png::ColorType::Rgb, &words);

    assert_eq!(read_image(&path).unwrap().format, PixelFormat::Uint16);
    let map = load(&path, Encoding::Auto, false);
    assert_eq!(map.invalid_count(), 0);
    assert_texels(&map, &expected_unorm(&codes, 65535.0, false), TOL);
    let flipped = load(&path, Encoding::Unorm, true);
    assert_texels(&flipped, &expected_unorm(&codes, 65535.0, true), TOL);
}

#[test]
fn exr_half_and_float_round_trip_as_signed_values() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h, normals) = test_normals();
    let flat: Vec<f64> = normals.iter().flatten().copied().collect();

    // Half: the expected decode is of the f16-rounded values.
    let halves: Vec<f16> = flat.iter().map(|&v| f16::from_f64(v)).collect();
    let half_path = dir.path().join("half.exr");
    let hp = |c: usize| Samples::F16(halves.iter().skip(c).step_by(3).copied().collect());
    exr(
        &half_path,
        w,
        h,
        vec![("R", hp(0)), ("G", hp(1)), ("B", hp(2))],
    );
    assert_eq!(read_image(&half_path).unwrap().format, PixelFormat::Half);
    let expected_half: Vec<_> = halves
        .chunks(3)
        .map(|v| expected_st([v[0].to_f64(), v[1].to_f64(), v[2].to_f64()]))
        .collect();
    let map = load(&half_path, Encoding::Auto, false);
    assert_texels(&map, &expected_half, TOL);

    // Float, and the same with flip-y. `AnyChannels::sort` stores B, G, R: OIIO must hand
    // them back in R, G, B order.
    let floats: Vec<f32> = flat.iter().map(|&v| v as f32).collect();
    let float_path = dir.path().join("float.exr");
    let [r, g, b] = planes(&floats);
    exr(
        &float_path,
        w,
        h,
        vec![
            ("R", Samples::F32(r)),
            ("G", Samples::F32(g)),
            ("B", Samples::F32(b)),
        ],
    );
    let image = read_image(&float_path).unwrap();
    assert_eq!(image.format, PixelFormat::Float);
    assert_eq!(
        image.pixels, floats,
        "EXR pixels must come back exactly, in RGB order"
    );
    let expected = |flip: bool| -> Vec<_> {
        floats
            .chunks(3)
            .map(|v| {
                let y = f64::from(v[1]);
                expected_st([f64::from(v[0]), if flip { -y } else { y }, f64::from(v[2])])
            })
            .collect()
    };
    assert_texels(
        &load(&float_path, Encoding::Auto, false),
        &expected(false),
        TOL,
    );
    assert_texels(
        &load(&float_path, Encoding::Auto, true),
        &expected(true),
        TOL,
    );
}

#[test]
fn float_exr_with_unorm_override_decodes_2c_minus_1() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unorm.exr");
    let (w, h, normals) = test_normals();
    let c: Vec<f32> = normals
        .iter()
        .flatten()
        .map(|&v| ((v + 1.0) / 2.0) as f32)
        .collect();
    let [r, g, b] = planes(&c);
    exr(
        &path,
        w,
        h,
        vec![
            ("R", Samples::F32(r)),
            ("G", Samples::F32(g)),
            ("B", Samples::F32(b)),
        ],
    );
    let expected: Vec<_> = c
        .chunks(3)
        .map(|v| expected_st([0, 1, 2].map(|k| 2.0 * f64::from(v[k]) - 1.0)))
        .collect();
    assert_texels(&load(&path, Encoding::Unorm, false), &expected, TOL);
    // As stored (signed), the same file is a different, all-positive map.
    let signed = load(&path, Encoding::Auto, false);
    assert!(!signed
        .texels()
        .eq(load(&path, Encoding::Unorm, false).texels()));
}

#[test]
fn tiff_written_by_the_shim_round_trips_in_every_pixel_type() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h, normals) = test_normals();
    for (format, max) in [(PixelFormat::Uint8, 255.0), (PixelFormat::Uint16, 65535.0)] {
        let path = dir.path().join(format!("{format:?}.tif"));
        let codes = unorm_codes(&normals, max);
        let pixels: Vec<f32> = codes.iter().map(|&k| (k / max) as f32).collect();
        write_rgb(&path, w, h, &pixels, format);
        assert_eq!(read_image(&path).unwrap().format, format);
        let map = load(&path, Encoding::Auto, false);
        assert_texels(&map, &expected_unorm(&codes, max, false), TOL);
    }
    let path = dir.path().join("float.tif");
    let pixels: Vec<f32> = normals.iter().flatten().map(|&v| v as f32).collect();
    let view = ImageView {
        width: w,
        height: h,
        channels: 3,
        pixels: &pixels,
        format: PixelFormat::Float,
    };
    write_image(&path, view).unwrap();
    let image = read_image(&path).unwrap();
    assert_eq!(image.format, PixelFormat::Float);
    assert_eq!(image.pixels, pixels);
    let expected: Vec<_> = pixels
        .chunks(3)
        .map(|v| {
            expected_st(
                v.iter()
                    .map(|&x| f64::from(x))
                    .collect::<Vec<_>>()
                    .try_into()
                    .unwrap(),
            )
        })
        .collect();
    assert_texels(&load(&path, Encoding::Auto, false), &expected, TOL);
}

#[test]
fn two_channel_maps_reconstruct_z() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("xy.exr");
    let xs = vec![0.0f32, 0.3, -0.6, 0.5, 0.7];
    let ys = vec![0.0f32, -0.4, 0.2, 0.5, 0.8]; // the last has x² + y² > 1: z = 0, ⊥
    exr(
        &path,
        5,
        1,
        vec![
            ("R", Samples::F32(xs.clone())),
            ("G", Samples::F32(ys.clone())),
        ],
    );
    let map = load(&path, Encoding::Auto, false);
    let expected: Vec<_> = xs
        .iter()
        .zip(&ys)
        .map(|(&x, &y)| {
            let (x, y) = (f64::from(x), f64::from(y));
            expected_st([x, y, (1.0 - x * x - y * y).max(0.0).sqrt()])
        })
        .collect();
    assert_eq!(expected[4], None);
    // z is computed in f32 (1e-6), and the compact map quantises (half its block's step).
    let step = map.quantisation_step(0, 0);
    let tol = 1e-6 + 0.5 * f64::from(step[0].max(step[1])) + 1e-7;
    for (k, (got, want)) in map.texels().zip(&expected).enumerate().take(4) {
        let (Texel::Valid(s), Some(e)) = (got, want) else {
            panic!("texel {k}: {got:?} vs {want:?}")
        };
        assert!((f64::from(s[0]) - e[0]).abs() < tol && (f64::from(s[1]) - e[1]).abs() < tol);
    }
    assert_eq!(map.texel_at(4, 0), Texel::Invalid);
}

#[test]
fn rgba_png_keeps_straight_colour() {
    // OIIO premultiplies PNG colour by alpha unless asked not to; a normal map must not be.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rgba.png");
    let rgba: Vec<u8> = vec![200, 100, 220, 0, 60, 150, 240, 128, 128, 128, 255, 255];
    png8(&path, 3, 1, png::ColorType::Rgba, &rgba);
    let image = read_image(&path).unwrap();
    assert_eq!((image.channels, image.alpha_channel), (4, Some(3)));
    let map = load(&path, Encoding::Auto, false);
    let codes: Vec<f64> = rgba
        .chunks(4)
        .flat_map(|p| p[..3].iter().map(|&k| f64::from(k)).collect::<Vec<_>>())
        .collect();
    assert_texels(&map, &expected_unorm(&codes, 255.0, false), TOL);
}

#[test]
fn invalid_normals_are_counted_not_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.exr");
    let px: [[f32; 3]; 8] = [
        [0.1, 0.2, 0.9],
        [f32::NAN, 0.0, 1.0],
        [0.3, 0.1, 0.0],  // z = 0
        [0.3, 0.1, -0.5], // z < 0
        [0.0, 0.0, 0.0],  // zero vector
        [f32::INFINITY, 0.0, 1.0],
        [0.0, -0.2, 0.5],
        [1e-8, 0.0, 1e-8], // |n| < 1e-6
    ];
    let flat: Vec<f32> = px.iter().flatten().copied().collect();
    let [r, g, b] = planes(&flat);
    exr(
        &path,
        4,
        2,
        vec![
            ("R", Samples::F32(r)),
            ("G", Samples::F32(g)),
            ("B", Samples::F32(b)),
        ],
    );
    let map = load(&path, Encoding::Auto, false);
    assert_eq!(map.invalid_count(), 6);
    let expected: Vec<_> = px.iter().map(|v| expected_st(v.map(f64::from))).collect();
    assert_texels(&map, &expected, TOL);

    // 8-bit: blue 127 decodes to z = −1/255 (⊥), blue 128 to z = +1/255 (valid).
    let png_path = dir.path().join("z.png");
    png8(
        &png_path,
        2,
        1,
        png::ColorType::Rgb,
        &[128, 128, 127, 128, 128, 128],
    );
    let map = load(&png_path, Encoding::Auto, false);
    assert_eq!(map.texel_at(0, 0), Texel::Invalid);
    assert!(matches!(map.texel_at(1, 0), Texel::Valid(_)));
    assert_eq!(map.invalid_count(), 1);
}

#[test]
fn one_channel_images_are_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let grey = dir.path().join("grey.png");
    png8(&grey, 2, 2, png::ColorType::Grayscale, &[0, 64, 128, 255]);
    let err = load_normal_map(&grey, &NormalMapOptions::default()).unwrap_err();
    assert!(
        matches!(
            err,
            IoError::TooFewChannels {
                channels: 1,
                alpha: false,
                ..
            }
        ),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("grey.png has 1 channel;"), "{msg}");
    assert!(msg.contains("needs 3 (or 2: z reconstructed)"), "{msg}");
    assert!(msg.contains("height-map loader"), "{msg}");

    // Grey plus alpha has two channels, but only one carries data.
    let ga = dir.path().join("ga.png");
    png8(
        &ga,
        2,
        1,
        png::ColorType::GrayscaleAlpha,
        &[10, 255, 20, 255],
    );
    let err = load_normal_map(&ga, &NormalMapOptions::default()).unwrap_err();
    assert!(err.to_string().contains("1 channel plus alpha"), "{err}");
}

#[test]
fn height_maps_become_normals_with_the_stated_units_and_frame() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("height.png");
    let (w, h) = (6usize, 4usize);
    // A plane in 16-bit codes: ∂k/∂i = 300, ∂k/∂j = −200 (row j counted down).
    let codes: Vec<u16> = (0..h)
        .flat_map(|j| (0..w).map(move |i| (20000 + 300 * i - 200 * j) as u16))
        .collect();
    png16(&path, w as u32, h as u32, png::ColorType::Grayscale, &codes);
    let scale = 50.0;
    let map = load_height_map_as_normals(&path, scale, Addressing::Clamp).unwrap();
    let (a, b) = (300.0 / 65535.0, -200.0 / 65535.0);
    // n ∝ (−scale·∂h/∂i, +scale·∂h/∂j, 1): tangent y points up the image (OpenGL).
    let want = expected_st([-scale * a, scale * b, 1.0]).unwrap();
    assert_eq!(map.invalid_count(), 0);
    for t in map.texels() {
        let Texel::Valid(s) = t else { panic!() };
        assert!(
            (f64::from(s[0]) - want[0]).abs() < 1e-5,
            "{s:?} vs {want:?}"
        );
        assert!(
            (f64::from(s[1]) - want[1]).abs() < 1e-5,
            "{s:?} vs {want:?}"
        );
    }
    assert!(
        want[0] < -0.1 && want[1] < -0.1,
        "the test plane must tilt visibly"
    );

    // NaN heights in a float EXR give ⊥ texels (the NaN and its 4 stencil neighbours).
    let exr_path = dir.path().join("height.exr");
    let mut y = vec![0.5f32; 25];
    y[12] = f32::NAN;
    exr(&exr_path, 5, 5, vec![("Y", Samples::F32(y))]);
    let map = load_height_map_as_normals(&exr_path, 1.0, Addressing::Wrap).unwrap();
    assert_eq!(map.invalid_count(), 5);
    let err = load_height_map_as_normals(&exr_path, f64::NAN, Addressing::Wrap).unwrap_err();
    assert!(matches!(err, IoError::InvalidOption { .. }), "{err:?}");
    assert!(
        err.to_string().contains("height scale NaN is not finite"),
        "{err}"
    );
}

#[test]
fn maps_load_from_memory_as_from_their_files() {
    use glints::io::{
        image_size_of, load_height_map_from, load_normal_map_from, read_image_from, ImageSource,
        MAX_IMAGE_VALUES,
    };
    let dir = tempfile::tempdir().unwrap();
    let (w, h, normals) = test_normals();
    let pixels: Vec<f32> = normals
        .iter()
        .flatten()
        .map(|&v| ((v + 1.0) / 2.0) as f32)
        .collect();
    let options = NormalMapOptions {
        flip_y: true,
        ..NormalMapOptions::default()
    };
    // Every format the shim writes that OIIO also reads from memory.
    for (ext, format) in [
        ("png", PixelFormat::Uint16),
        ("exr", PixelFormat::Half),
        ("tif", PixelFormat::Uint8),
        ("ppm", PixelFormat::Uint8),
        ("tga", PixelFormat::Uint8),
        ("bmp", PixelFormat::Uint8),
        ("hdr", PixelFormat::Float),
    ] {
        let path = dir.path().join(format!("map.{ext}"));
        write_rgb(&path, w, h, &pixels, format);
        let bytes = std::fs::read(&path).unwrap();
        let memory = ImageSource::Memory {
            bytes: &bytes,
            format: ext,
        };
        let from_file = load_normal_map(&path, &options).unwrap();
        let from_memory = load_normal_map_from(memory, &options).unwrap_or_else(|e| panic!("{e}"));
        assert!(from_memory.texels().eq(from_file.texels()), "{ext}");
        assert_eq!(image_size_of(memory).unwrap(), (w, h, 3), "{ext}");
        let image = read_image_from(memory, MAX_IMAGE_VALUES).unwrap();
        assert_eq!(image.pixels, read_image(&path).unwrap().pixels, "{ext}");
        let a = load_height_map_from(memory, 3.0, Addressing::Clamp).unwrap();
        let b = load_height_map_as_normals(&path, 3.0, Addressing::Clamp).unwrap();
        assert!(a.texels().eq(b.texels()), "{ext}");
    }

    // Errors name the source and what was wrong; nothing is read from disk.
    let png = std::fs::read(dir.path().join("map.png")).unwrap();
    let error = |bytes: &[u8], format: &str| {
        load_normal_map_from(ImageSource::Memory { bytes, format }, &options)
            .err()
            .unwrap_or_else(|| panic!("{format}: should fail"))
            .to_string()
    };
    let e = error(&png[..png.len() / 2], "png");
    assert!(e.contains("<in-memory png, "), "{e}");
    let e = error(&png, "exr");
    assert!(e.contains("<in-memory exr, "), "the wrong format: {e}");
    let e = error(&[], "png");
    assert!(e.contains("0 bytes"), "{e}");
    // Unknown names are refused before OIIO would probe a file of that name on disk.
    for (format, want) in [
        ("nosuchformat", "no image format named 'nosuchformat'"),
        ("map", "no image format named 'map'"),
        ("sgi", "cannot read from memory"),
        ("null", "cannot read from memory"),
        ("", "no image format named ''"),
    ] {
        let e = error(&png, format);
        assert!(e.contains(want), "{format}: {e}");
    }
}

#[test]
fn images_larger_than_a_read_chunk_and_tiled_images_read_whole() {
    // Rows are read in chunks of 2^20 values (whole tiles for tiled files): a scanline EXR
    // of three chunks and tiled EXRs whose size is no multiple of the tile must read every
    // value in place.
    use exr::prelude::{Blocks, Compression, Encoding as ExrEncoding, LineOrder, Vec2};
    let dir = tempfile::tempdir().unwrap();
    let value = |c: usize, x: usize, y: usize| (c * 1_000_000 + y * 1000 + x) as f32;
    for (w, h, blocks) in [
        (900, 1100, Blocks::ScanLines),
        (100, 70, Blocks::Tiles(Vec2(16, 16))),
        (1030, 1030, Blocks::Tiles(Vec2(64, 32))),
    ] {
        let path = dir.path().join(format!("{w}x{h}.exr"));
        let plane = |c| Samples::F32((0..w * h).map(|i| value(c, i % w, i / w)).collect());
        let encoding = ExrEncoding {
            compression: Compression::ZIP16,
            blocks,
            line_order: LineOrder::Increasing,
        };
        exr_encoded(
            &path,
            w,
            h,
            vec![("R", plane(0)), ("G", plane(1)), ("B", plane(2))],
            encoding,
        );
        let image = read_image(&path).unwrap_or_else(|e| panic!("{w}×{h}: {e}"));
        assert_eq!((image.width, image.height, image.channels), (w, h, 3));
        for (i, px) in image.pixels.chunks(3).enumerate() {
            let (x, y) = (i % w, i / w);
            assert_eq!(
                px,
                [value(0, x, y), value(1, x, y), value(2, x, y)],
                "{w}×{h} ({x}, {y})"
            );
        }
    }
}
