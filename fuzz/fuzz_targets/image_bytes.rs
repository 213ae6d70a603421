//! Image file bytes through OpenImageIO into glints' loaders: the header probe
//! (`image_size`), `read_image`, `load_normal_map` (every encoding, flip) and
//! `load_height_map_as_normals`. The first byte picks the file extension OpenImageIO sees.
//! Every call must return (no crash, bounded memory: headers claiming huge images are
//! refused before pixels are allocated), the probe must agree with the read, and a loaded
//! map must have the file's size.
//!
//! Run: `cargo +nightly fuzz run image_bytes corpus/image_bytes -- -timeout=10
//! -rss_limit_mb=2048 -max_len=65536` (seeds: `fuzz/seeds/image_bytes/`).

#![no_main]

use glints::io::{
    image_size, load_height_map_as_normals, load_normal_map, read_image, Encoding, NormalMapOptions,
};
use glints::ndf::Addressing;
use libfuzzer_sys::fuzz_target;

const EXTENSIONS: [&str; 8] = ["png", "exr", "ppm", "pfm", "tif", "hdr", "tga", "bmp"];

fuzz_target!(|data: &[u8]| {
    let Some((&pick, bytes)) = data.split_first() else {
        return;
    };
    let ext = EXTENSIONS[pick as usize % EXTENSIONS.len()];
    let path = std::env::temp_dir().join(format!("glints-fuzz-{}.{ext}", std::process::id()));
    std::fs::write(&path, bytes).unwrap();
    let probed = image_size(&path);
    match read_image(&path) {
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
            };
            if let Ok(map) = load_normal_map(&path, &options) {
                assert_eq!((map.width(), map.height()), (image.width, image.height));
            }
            let scale = [0.0, 1.0, -3.5, 1e30][pick as usize / 24 % 4];
            if let Ok(map) = load_height_map_as_normals(&path, scale, Addressing::Clamp) {
                assert_eq!((map.width(), map.height()), (image.width, image.height));
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
    let _ = std::fs::remove_file(&path);
});
