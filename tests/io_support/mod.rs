//! Fixture writers for the `io_*` tests: images generated in the test, written with the
//! `png` and `exr` crates (independently of OpenImageIO, which reads them back).
#![allow(dead_code)] // each test binary uses a subset

use std::path::Path;

use exr::prelude::{
    f16, AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, SmallVec,
    WritableImage,
};
use glints::ndf::Texel;

/// Writes an 8-bit PNG: `colour` is a png colour type, `codes` interleaved, top row first.
pub fn png8(path: &Path, w: u32, h: u32, colour: png::ColorType, codes: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(colour);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().unwrap();
    writer.write_image_data(codes).unwrap();
    writer.finish().unwrap();
}

/// Writes a 16-bit PNG (codes stored big-endian, as PNG requires).
pub fn png16(path: &Path, w: u32, h: u32, colour: png::ColorType, codes: &[u16]) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(colour);
    enc.set_depth(png::BitDepth::Sixteen);
    let mut writer = enc.write_header().unwrap();
    let bytes: Vec<u8> = codes.iter().flat_map(|c| c.to_be_bytes()).collect();
    writer.write_image_data(&bytes).unwrap();
    writer.finish().unwrap();
}

/// Channel data for [`exr`].
pub enum Samples {
    F32(Vec<f32>),
    F16(Vec<f16>),
}

/// Writes an EXR with the named channels (each `w·h` samples, top row first).
pub fn exr(path: &Path, w: usize, h: usize, channels: Vec<(&str, Samples)>) {
    exr_encoded(path, w, h, channels, Encoding::FAST_LOSSLESS);
}

/// [`exr`] with the given block layout and compression (e.g. tiles).
pub fn exr_encoded(
    path: &Path,
    w: usize,
    h: usize,
    channels: Vec<(&str, Samples)>,
    encoding: Encoding,
) {
    let list: SmallVec<[AnyChannel<FlatSamples>; 4]> = channels
        .into_iter()
        .map(|(name, s)| {
            let samples = match s {
                Samples::F32(v) => FlatSamples::F32(v),
                Samples::F16(v) => FlatSamples::F16(v),
            };
            AnyChannel::new(name, samples)
        })
        .collect();
    let layer = Layer::new(
        (w, h),
        LayerAttributes::default(),
        encoding,
        AnyChannels::sort(list),
    );
    Image::from_layer(layer).write().to_file(path).unwrap();
}

/// Splits interleaved RGB into planes `[R, G, B]`.
pub fn planes(rgb: &[f32]) -> [Vec<f32>; 3] {
    [0, 1, 2].map(|c| rgb.iter().skip(c).step_by(3).copied().collect())
}

/// The exact decode of a raw normal in f64: `(nx, ny) / |n|`, or ⊥ when `nz ≤ 0` (or not
/// finite, or tiny), as docs/design.md §2.2 states.
pub fn expected_st(n: [f64; 3]) -> Option<[f64; 2]> {
    let [x, y, z] = n;
    if !(x.is_finite() && y.is_finite() && z.is_finite()) {
        return None;
    }
    let len = (x * x + y * y + z * z).sqrt();
    if len < 1e-6 || z <= 0.0 {
        return None;
    }
    Some([x / len, y / len])
}

/// Asserts every texel equals the expected decode within `tol`.
/// Checks a map's texels against expected values within `tol` plus the map's own
/// quantisation (half its block's step, see `NormalMap`'s storage) texel by texel.
pub fn assert_texels(map: &glints::ndf::NormalMap, expected: &[Option<[f64; 2]>], tol: f64) {
    let texels: Vec<Texel> = map.texels().collect();
    assert_eq!(texels.len(), expected.len());
    let w = map.width();
    for (k, (got, want)) in texels.iter().zip(expected).enumerate() {
        match (got, want) {
            (Texel::Valid(s), Some(e)) => {
                let step = map.quantisation_step(k % w, k / w);
                let quantum = 0.5 * f64::from(step[0].max(step[1])) + 1e-7;
                let d = (f64::from(s[0]) - e[0])
                    .abs()
                    .max((f64::from(s[1]) - e[1]).abs());
                assert!(
                    d <= tol + quantum,
                    "texel {k}: got {s:?}, want {e:?} (|Δ| = {d:e})"
                );
            }
            (Texel::Invalid, None) => {}
            _ => panic!("texel {k}: got {got:?}, want {want:?}"),
        }
    }
}

/// A 5×3 grid of test normals (non-square, to catch transposes), all with nz > 0, mixed signs.
pub fn test_normals() -> (usize, usize, Vec<[f64; 3]>) {
    let (w, h) = (5, 3);
    let n = (0..h)
        .flat_map(|j| {
            (0..w).map(move |i| {
                let v = [
                    0.35 * i as f64 - 0.7,
                    0.4 * j as f64 - 0.45,
                    0.6 + 0.05 * i as f64,
                ];
                let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                v.map(|c| c / len)
            })
        })
        .collect();
    (w, h, n)
}

/// Lists the names in `dir` (sorted).
pub fn dir_names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The CRC-32 of PNG chunks (ISO 3309), bitwise.
pub fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// One PNG chunk: length, type, data, CRC.
pub fn chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut body = kind.to_vec();
    body.extend_from_slice(data);
    let mut out = (data.len() as u32).to_be_bytes().to_vec();
    out.extend_from_slice(&body);
    out.extend_from_slice(&crc32(&body).to_be_bytes());
    out
}

/// A well-formed PNG (valid CRCs) whose header says `w × h` 8-bit pixels of PNG colour type
/// `colour` (2 RGB, 6 RGBA) and whose image data is an empty deflate stream.
pub fn png_header_only(w: u32, h: u32, colour: u8) -> Vec<u8> {
    png_header_padded(w, h, colour, 0)
}

/// [`png_header_only`] with a `tEXt` chunk of `pad` bytes before the image data (a file
/// large enough that its header's size is plausible, yet without pixels).
pub fn png_header_padded(w: u32, h: u32, colour: u8, pad: usize) -> Vec<u8> {
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, colour, 0, 0, 0]);
    let mut bytes = b"\x89PNG\r\n\x1a\n".to_vec();
    bytes.extend(chunk(b"IHDR", &ihdr));
    if pad > 0 {
        let mut text = b"Comment\0".to_vec();
        text.resize(pad, b'x');
        bytes.extend(chunk(b"tEXt", &text));
    }
    bytes.extend(chunk(
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    ));
    bytes.extend(chunk(b"IEND", &[]));
    bytes
}
