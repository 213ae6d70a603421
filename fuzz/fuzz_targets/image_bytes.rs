//! Image file bytes through OpenImageIO into glints' loaders, from memory (OIIO's memory
//! reader): the header probe (`image_size_of`), `read_image_from`, `load_normal_map_from`
//! (every encoding, flip) and `load_height_map_from`. The first byte picks the format name
//! OpenImageIO is told. One input in 64 also goes through a temporary file, which must
//! read whatever memory reads, at the same size. Every call must return (no crash, bounded memory:
//! headers claiming huge images are refused before pixels are allocated), the probe must
//! agree with the read, and a loaded map must have the image's size.
//!
//! Run: `ASAN_OPTIONS=allocator_may_return_null=1 cargo +nightly fuzz run image_bytes
//! corpus/image_bytes -- -timeout=10
//! -rss_limit_mb=2048 -max_len=65536 -detect_leaks=0` (seeds: `fuzz/seeds/image_bytes/`;
//! why leaks are off: docs/fuzzing.md).

#![no_main]

use glints::io::{
    image_size, image_size_of, load_height_map_from, load_normal_map_from, read_image,
    read_image_from, Encoding, ImageSource, NormalMapOptions, MAX_IMAGE_VALUES,
};
use glints::ndf::{Addressing, Precision};
use libfuzzer_sys::fuzz_target;

const EXTENSIONS: [&str; 8] = ["png", "exr", "ppm", "pfm", "tif", "hdr", "tga", "bmp"];

fuzz_target!(|data: &[u8]| {
    let Some((&pick, bytes)) = data.split_first() else {
        return;
    };
    let ext = EXTENSIONS[pick as usize % EXTENSIONS.len()];
    let memory = ImageSource::Memory { bytes, format: ext };
    let probed = image_size_of(memory);
    let read = read_image_from(memory, MAX_IMAGE_VALUES);
    if pick % 64 == 0 {
        // The same bytes as a file: what memory reads, the file reads at the same size (a
        // file may read where memory does not: OpenImageIO sniffs a file's content when the
        // reader its extension names fails, while memory uses only the format named). Pixels
        // are not compared: for some corrupt EXRs OpenImageIO 2.4 reports success with
        // undefined values (docs/fuzzing.md).
        let path = std::env::temp_dir().join(format!("glints-fuzz-{}.{ext}", std::process::id()));
        std::fs::write(&path, bytes).unwrap();
        let size = |image: &glints::io::Image| (image.width, image.height, image.channels);
        if let Ok(probe) = &probed {
            assert_eq!(image_size(&path).ok().as_ref(), Some(probe));
        }
        if let Ok(image) = &read {
            assert_eq!(read_image(&path).ok().as_ref().map(size), Some(size(image)));
        }
        let _ = std::fs::remove_file(&path);
    }
    match read {
        Ok(image) => {
            assert_eq!(
                probed.as_ref().ok(),
                Some(&(image.width, image.height, image.channels))
            );
            assert_eq!(
                image.pixels.len(),
                image.width * image.height * image.channels
            );
            let encoding =
                [Encoding::Auto, Encoding::Unorm, Encoding::Signed][pick as usize / 8 % 3];
            let options = NormalMapOptions {
                encoding,
                flip_y: pick & 0x80 != 0,
                addressing: Addressing::Wrap,
                precision: [Precision::Exact, Precision::Compact][pick as usize / 96 % 2],
            };
            if let Ok(map) = load_normal_map_from(memory, &options) {
                assert_eq!((map.width(), map.height()), (image.width, image.height));
            }
            let scale = [0.0, 1.0, -3.5, 1e30][pick as usize / 24 % 4];
            if let Ok(map) = load_height_map_from(memory, scale, Addressing::Clamp) {
                assert_eq!((map.width(), map.height()), (image.width, image.height));
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
