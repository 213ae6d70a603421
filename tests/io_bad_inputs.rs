//! Bad image inputs give a clear error naming the file and what was wrong, never a panic.

mod io_support;

use std::path::Path;

use glints::io::{
    load_height_map_as_normals, load_normal_map, read_image, write_image, ImageView, IoError,
    NormalMapOptions, PixelFormat,
};
use glints::ndf::Addressing;
use io_support::*;

fn load_err(path: &Path) -> IoError {
    load_normal_map(path, &NormalMapOptions::default()).expect_err("must fail")
}

#[test]
fn missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nope.png");
    let err = load_err(&path);
    assert!(matches!(err, IoError::NotReadable { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("nope.png is not a readable image: no such file"),
        "{msg}"
    );
    let err = load_height_map_as_normals(&path, 1.0, Addressing::Wrap).unwrap_err();
    assert!(err.to_string().contains("no such file"), "{err}");
    let err = read_image(dir.path()).unwrap_err();
    assert!(err.to_string().contains("is a directory"), "{err}");
}

#[test]
fn truncated_png() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.png");
    // Noise-like codes so the compressed data is long enough to cut in the middle.
    let codes: Vec<u8> = (0..64 * 64 * 3)
        .map(|k: u32| (k.wrapping_mul(2_654_435_761) >> 24) as u8)
        .collect();
    png8(&path, 64, 64, png::ColorType::Rgb, &codes);
    let bytes = std::fs::read(&path).unwrap();
    assert!(bytes.len() > 4000);
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let err = load_err(&path);
    assert!(matches!(err, IoError::NotReadable { .. }), "{err:?}");
    assert!(
        err.to_string()
            .contains("cut.png is not a readable image: cannot read its pixels"),
        "{err}"
    );
}

#[test]
fn text_file_renamed_exr() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.exr");
    std::fs::write(&path, "these are not pixels\n").unwrap();
    let err = load_err(&path);
    assert!(matches!(err, IoError::NotReadable { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!("{} is not a readable image: ", path.display())),
        "{msg}"
    );
    // OIIO's own message follows the colon.
    assert!(
        msg.len() > format!("{} is not a readable image: ", path.display()).len(),
        "{msg}"
    );
}

#[test]
fn zero_size_png() {
    // The png crate refuses to encode a 0×N image, so write the chunks by hand: a well-formed
    // file (valid CRCs) whose IHDR says width 0.
    assert_eq!(crc32(b"IEND"), 0xAE42_6082); // the well-known IEND CRC
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.png");
    let bytes = png_header_only(0, 1, 2); // width 0
    std::fs::write(&path, &bytes).unwrap();
    let err = load_err(&path);
    assert!(
        matches!(
            err,
            IoError::NotReadable { .. } | IoError::Unsupported { .. }
        ),
        "{err:?}"
    );
    assert!(
        err.to_string().starts_with(&path.display().to_string()),
        "{err}"
    );

    // Writing a zero-size image is refused before anything touches the disk.
    let out = dir.path().join("zero.tif");
    let view = ImageView {
        width: 0,
        height: 4,
        channels: 3,
        pixels: &[],
        format: PixelFormat::Uint8,
    };
    let err = write_image(&out, view).unwrap_err();
    assert!(matches!(err, IoError::InvalidImage { .. }), "{err:?}");
    assert!(
        err.to_string()
            .contains("zero-size image (0×4, 3 channels)"),
        "{err}"
    );
    assert_eq!(dir_names(dir.path()), vec!["empty.png".to_string()]);
}

#[test]
fn write_image_rejects_mismatched_buffers_and_unknown_formats() {
    let dir = tempfile::tempdir().unwrap();
    let pixels = vec![0.5f32; 11];
    let view = ImageView {
        width: 2,
        height: 2,
        channels: 3,
        pixels: &pixels,
        format: PixelFormat::Float,
    };
    let err = write_image(&dir.path().join("a.tif"), view).unwrap_err();
    assert!(err.to_string().contains("needs 12 values, got 11"), "{err}");

    // An extension OIIO has no writer for: the shim reports it; no file, no temp file.
    let pixels = vec![0.5f32; 12];
    let view = ImageView {
        pixels: &pixels,
        ..view
    };
    let err = write_image(&dir.path().join("a.notaformat"), view).unwrap_err();
    assert!(matches!(err, IoError::Write { .. }), "{err:?}");
    assert!(err.to_string().contains("a.notaformat"), "{err}");
    assert!(
        dir_names(dir.path()).is_empty(),
        "{:?}",
        dir_names(dir.path())
    );
}

#[test]
fn huge_header_is_refused_before_reading_pixels() {
    // A 73-byte PNG whose IHDR claims 30000×30000 RGB: it cost 10.4 GB before its error.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.png");
    let bytes = png_header_only(30_000, 30_000, 2);
    std::fs::write(&path, &bytes).unwrap();
    let err = read_image(&path).unwrap_err();
    assert!(matches!(err, IoError::Unsupported { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("30000×30000×3") && msg.contains("exceed the limit"),
        "{msg}"
    );
    assert!(load_err(&path).to_string().contains("exceed the limit"));
}

#[test]
fn devices_and_fifos_are_refused_without_blocking() {
    let err = load_err(Path::new("/dev/zero"));
    assert!(
        err.to_string()
            .contains("/dev/zero is not a readable image: it is not a regular file"),
        "{err}"
    );
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("map.exr");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    // Nobody writes to the FIFO: opening it would block this test forever.
    let err = read_image(&fifo).unwrap_err();
    assert!(err.to_string().contains("not a regular file"), "{err}");
    let err = load_height_map_as_normals(&fifo, 1.0, Addressing::Wrap).unwrap_err();
    assert!(err.to_string().contains("not a regular file"), "{err}");
}

#[test]
fn png_headers_claiming_more_than_the_file_can_hold_are_refused() {
    // 8000×8000 RGBA is under the value cap, but 73 bytes of deflate data expand to at most
    // ~75 KB, not the 256 MB OpenImageIO would allocate to decode it whole.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("claims.png");
    let bytes = png_header_only(8_000, 8_000, 6);
    std::fs::write(&path, &bytes).unwrap();
    let msg = read_image(&path).unwrap_err().to_string();
    assert!(
        msg.contains("8000×8000") && msg.contains("truncated or corrupt"),
        "{msg}"
    );
    // From memory too.
    let memory = glints::io::ImageSource::Memory {
        bytes: &bytes,
        format: "png",
    };
    let msg = glints::io::read_image_from(memory, glints::io::MAX_IMAGE_VALUES)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("truncated or corrupt"), "{msg}");
    // A real, maximally compressible PNG of the same kind of size still loads: 2048² of one
    // colour is ~12 KB of deflate for 16 MB of pixels.
    let flat = dir.path().join("flat.png");
    let pixels = vec![0.5f32; 2048 * 2048 * 3];
    glints::io::write_image(
        &flat,
        glints::io::ImageView {
            width: 2048,
            height: 2048,
            channels: 3,
            pixels: &pixels,
            format: glints::io::PixelFormat::Uint8,
        },
    )
    .unwrap();
    let size = std::fs::metadata(&flat).unwrap().len();
    let image = read_image(&flat).unwrap_or_else(|e| panic!("{size} bytes: {e}"));
    assert_eq!((image.width, image.height), (2048, 2048));
    eprintln!("flat 2048² PNG: {size} bytes");
}

/// The error reading `tests/io_support/NAME`, a fuzz/image_bytes input (its first byte the
/// fuzzer's format pick), from memory as an EXR.
fn fuzzed_exr_error(name: &str) -> String {
    let bytes = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/io_support")
            .join(name),
    )
    .unwrap();
    let memory = glints::io::ImageSource::Memory {
        bytes: &bytes[1..],
        format: "exr",
    };
    glints::io::read_image_from(memory, glints::io::MAX_IMAGE_VALUES)
        .unwrap_err()
        .to_string()
}

#[test]
fn exr_whose_chunk_claims_gigabytes_is_an_error() {
    // Found by fuzz/image_bytes: OpenEXR sized a buffer from this corrupt file's chunk
    // table and asked for 32 GB inside OpenImageIO (the first byte was the fuzzer's format
    // pick).
    let err = fuzzed_exr_error("exr_huge_chunk.bin");
    // Refused on its header now (its ZIP pixels cannot fit in 440 bytes); before that check,
    // OpenImageIO's failed allocation gave "out of memory inside OpenImageIO (… corrupt?)".
    assert!(err.contains("truncated or corrupt"), "{err}");
}

#[test]
fn exr_channel_of_unknown_pixel_type_is_an_error_not_an_abort() {
    // Found by fuzz/image_bytes: OpenImageIO 2.4 asserted (aborting the process) on this
    // file, a channel of pixel type 3 in its EXR reader; the header check refuses it first
    // (here for a channel list that does not end where its size says; the pixel type itself
    // is refused in the `io::exr_header` unit tests).
    let err = fuzzed_exr_error("exr_bad_pixel_type.bin");
    assert!(
        err.contains("channel list does not end within its declared bytes: the file is corrupt"),
        "{err}"
    );
}

#[test]
fn exr_channel_list_running_past_its_size_is_an_error_not_an_abort() {
    // Found by fuzz/image_bytes: OpenEXR reads a channel list up to its empty name, past the
    // 54 bytes this one declares, and met a channel of pixel type 65536 there, on which
    // OpenImageIO 2.4 asserted and aborted the process.
    let err = fuzzed_exr_error("exr_chlist_overrun.bin");
    assert!(
        err.contains("channel list does not end within its declared bytes"),
        "{err}"
    );
}

/// A 2×1 uncompressed scanline EXR of float channels B, G, R = `rgb` (both pixels), with a
/// `comments` string of `comment_len` bytes and a last channel list attribute `extra` (name,
/// pixel type) after it.
fn exr_with_long_header(rgb: [f32; 3], comment_len: usize, extra: Option<(&str, i32)>) -> Vec<u8> {
    let mut b = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
    let attr = |b: &mut Vec<u8>, name: &str, kind: &str, value: &[u8]| {
        for s in [name, kind] {
            b.extend_from_slice(s.as_bytes());
            b.push(0);
        }
        b.extend_from_slice(&(value.len() as i32).to_le_bytes());
        b.extend_from_slice(value);
    };
    let chlist = |channels: &[(&str, i32)]| {
        let mut v = Vec::new();
        for (name, kind) in channels {
            v.extend_from_slice(name.as_bytes());
            v.push(0);
            v.extend_from_slice(&kind.to_le_bytes());
            v.extend_from_slice(&[0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0]);
        }
        v.push(0);
        v
    };
    let ints = |v: &[i32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let floats = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    attr(
        &mut b,
        "channels",
        "chlist",
        &chlist(&[("B", 2), ("G", 2), ("R", 2)]),
    );
    attr(&mut b, "compression", "compression", &[0]);
    attr(&mut b, "dataWindow", "box2i", &ints(&[0, 0, 1, 0]));
    attr(&mut b, "displayWindow", "box2i", &ints(&[0, 0, 1, 0]));
    attr(&mut b, "lineOrder", "lineOrder", &[0]);
    attr(&mut b, "pixelAspectRatio", "float", &floats(&[1.0]));
    attr(&mut b, "screenWindowCenter", "v2f", &floats(&[0.0, 0.0]));
    attr(&mut b, "screenWindowWidth", "float", &floats(&[1.0]));
    attr(&mut b, "comments", "string", &vec![b'x'; comment_len]);
    if let Some(channel) = extra {
        attr(&mut b, "moreChannels", "chlist", &chlist(&[channel]));
    }
    b.push(0);
    let offset = b.len() as u64 + 8;
    b.extend_from_slice(&offset.to_le_bytes());
    b.extend_from_slice(&ints(&[0, 24]));
    for c in [rgb[2], rgb[1], rgb[0]] {
        b.extend_from_slice(&floats(&[c, c]));
    }
    b
}

#[test]
fn exr_headers_longer_than_the_first_read_are_checked_to_their_end() {
    // The header check reads a file's first 64 KiB and more while the header goes on: a
    // 300 KB header still loads, and a bad channel after it is still refused (it reached
    // OpenImageIO's abort before).
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("long-header.exr");
    std::fs::write(&good, exr_with_long_header([0.25, 0.5, 1.0], 300_000, None)).unwrap();
    let image = read_image(&good).unwrap();
    assert_eq!((image.width, image.height, image.channels), (2, 1, 3));
    assert_eq!(image.pixels, [0.25, 0.5, 1.0, 0.25, 0.5, 1.0]);
    let bad = dir.path().join("long-header-bad.exr");
    let bytes = exr_with_long_header([0.25, 0.5, 1.0], 300_000, Some(("Z", 7)));
    std::fs::write(&bad, &bytes).unwrap();
    let err = read_image(&bad).unwrap_err().to_string();
    assert!(
        err.contains("long-header-bad.exr") && err.contains("'Z' has pixel type 7"),
        "{err}"
    );
    // From memory too.
    let memory = glints::io::ImageSource::Memory {
        bytes: &bytes,
        format: "exr",
    };
    let err = glints::io::read_image_from(memory, glints::io::MAX_IMAGE_VALUES).unwrap_err();
    assert!(err.to_string().contains("'Z' has pixel type 7"), "{err}");
    // A header longer than 64 MiB is refused.
    let huge = dir.path().join("huge-header.exr");
    std::fs::write(&huge, exr_with_long_header([0.0; 3], 65 << 20, None)).unwrap();
    let err = read_image(&huge).unwrap_err().to_string();
    assert!(err.contains("its EXR header goes on past 64 MiB"), "{err}");
}
