//! EXR images read without OpenImageIO, so that a scene whose images are all EXRs never
//! loads its libraries (about 0.4 s per process). The `exr` crate decodes the common case —
//! one part of flat scan lines or tiles (one resolution level) stored in increasing or
//! unspecified order (blocks that come ahead of their turn wait in memory), channels
//! `R G B`, `R G B A` or
//! `Y` of one float type at full resolution, lossless compression (none, RLE, ZIP, ZIPS,
//! PIZ), the data window the display window at `(0, 0)` — into the same floats, channel
//! order, alpha channel and pixel type OpenImageIO gives (tested against it bit for bit).
//! Any other EXR is left to OpenImageIO ([`NativeExr::open`] gives `None`).

use super::oiio::{ImageInfo, PixelFormat};
use super::IoError;
use exr::block::reader::{ChunksReader, Reader};
use exr::compression::Compression;
use exr::math::Vec2;
use exr::meta::attribute::{LevelMode, LineOrder, SampleType};
use exr::meta::BlockDescription;
use exr::prelude::f16;
use std::io::{BufReader, Cursor, Read, Seek};
use std::panic::AssertUnwindSafe;
use std::path::Path;

/// The bytes an EXR starts with.
const MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];

/// Where [`NativeExr`] reads from.
pub(crate) enum ExrBytes<'a> {
    File(BufReader<std::fs::File>),
    Memory(Cursor<&'a [u8]>),
}

impl Read for ExrBytes<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self {
            ExrBytes::File(f) => f.read(buf),
            ExrBytes::Memory(m) => m.read(buf),
        }
    }
}

impl Seek for ExrBytes<'_> {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        match self {
            ExrBytes::File(f) => f.seek(pos),
            ExrBytes::Memory(m) => m.seek(pos),
        }
    }
}

/// An open EXR of the kind this module decodes, its header read.
pub(crate) struct NativeExr<'a> {
    reader: Reader<ExrBytes<'a>>,
    info: ImageInfo,
    /// Per channel of the file (sorted by name, as EXR stores them), its place among the
    /// image's channels (`R G B A` or `Y` order).
    place: Vec<usize>,
    /// Width and height of a block: a scan-line block (the image's width) or a tile.
    block_size: (usize, usize),
}

/// What receives the decoded rows: `(info, first_row, values)`.
type RowSink<'r> = dyn FnMut(&ImageInfo, usize, &[f32]) -> Result<(), IoError> + 'r;

/// The rows of one band of blocks (a scan-line block, or a row of tiles) while its blocks
/// arrive.
struct BandOfBlocks {
    /// The band's values, row-major, all channels.
    values: Vec<f32>,
    /// Which of the band's blocks (left to right) have arrived.
    arrived: Vec<bool>,
    missing: usize,
}

impl<'a> NativeExr<'a> {
    /// Whether `head` (a file's first bytes) starts like an EXR.
    pub(crate) fn is_exr(head: &[u8]) -> bool {
        head.starts_with(&MAGIC)
    }

    /// Opens `bytes` if it is an EXR this module decodes (`None`: leave it to OpenImageIO,
    /// which also gives the errors of a header the `exr` crate cannot parse).
    pub(crate) fn open(bytes: ExrBytes<'a>) -> Option<Self> {
        // The decoder is the `exr` crate's: a panic on a corrupt header is one more header
        // it cannot parse.
        let read = std::panic::catch_unwind(AssertUnwindSafe(|| exr::block::read(bytes, false)));
        let reader = read.ok()?.ok()?;
        let headers = &reader.meta_data().headers;
        let [header] = headers.as_slice() else {
            return None;
        };
        let lossless = matches!(
            header.compression,
            Compression::Uncompressed
                | Compression::RLE
                | Compression::ZIP1
                | Compression::ZIP16
                | Compression::PIZ
        );
        let display = header.shared_attributes.display_window;
        let block_size = match header.blocks {
            BlockDescription::ScanLines => Vec2(
                header.layer_size.x(),
                header.compression.scan_lines_per_block(),
            ),
            BlockDescription::Tiles(tiles) if tiles.level_mode == LevelMode::Singular => {
                tiles.tile_size
            }
            BlockDescription::Tiles(_) => return None,
        };
        let flat = !header.deep
            && block_size.x() > 0
            && block_size.y() > 0
            && header.line_order != LineOrder::Decreasing
            && lossless
            && display.position.x() == 0
            && display.position.y() == 0
            && header.own_attributes.layer_position == display.position
            && header.layer_size == display.size;
        if !flat {
            return None;
        }
        let channels = &header.channels.list;
        let names: Vec<String> = channels.iter().map(|c| c.name.to_string()).collect();
        let (place, alpha): (Vec<usize>, _) =
            match names.iter().map(String::as_str).collect::<Vec<_>>()[..] {
                ["B", "G", "R"] => (vec![2, 1, 0], None),
                ["A", "B", "G", "R"] => (vec![3, 2, 1, 0], Some(3)),
                ["Y"] => (vec![0], None),
                _ => return None,
            };
        let sample_type = channels[0].sample_type;
        let uniform = channels
            .iter()
            .all(|c| c.sample_type == sample_type && c.sampling.x() == 1 && c.sampling.y() == 1);
        let format = match sample_type {
            SampleType::F16 => PixelFormat::Half,
            SampleType::F32 => PixelFormat::Float,
            SampleType::U32 => return None,
        };
        let (width, height) = (header.layer_size.x(), header.layer_size.y());
        if !uniform || width == 0 || height == 0 {
            return None;
        }
        let info = ImageInfo {
            width,
            height,
            channels: place.len(),
            alpha_channel: alpha,
            format,
        };
        Some(NativeExr {
            reader,
            info,
            place,
            // A tile larger than the image holds it whole.
            block_size: (block_size.x().min(width), block_size.y().min(height)),
        })
    }

    /// What the header says.
    pub(crate) fn info(&self) -> ImageInfo {
        self.info
    }

    /// Decodes the pixels, calling `rows(info, first_row, values)` for consecutive bands of
    /// about `band_values` values (whole scan-line blocks), as
    /// [`super::oiio::read_image_rows`] does.
    /// A panic inside the decoder (a corrupt file it does not check) is an error naming the
    /// file, like any other.
    pub(crate) fn read_rows(
        self,
        path: &Path,
        band_values: usize,
        mut rows: impl FnMut(&ImageInfo, usize, &[f32]) -> Result<(), IoError>,
    ) -> Result<ImageInfo, IoError> {
        std::panic::catch_unwind(AssertUnwindSafe(|| {
            self.decode(path, band_values, &mut rows)
        }))
        .unwrap_or_else(|_| {
            Err(IoError::NotReadable {
                path: path.to_path_buf(),
                message: "cannot read its pixels: the EXR decoder failed on them (the file \
                              is corrupt)"
                    .into(),
            })
        })
    }

    /// [`Self::read_rows`] without the panic guard.
    fn decode(
        self,
        path: &Path,
        band_values: usize,
        rows: &mut RowSink<'_>,
    ) -> Result<ImageInfo, IoError> {
        let info = self.info;
        let not_readable = |message: String| IoError::NotReadable {
            path: path.to_path_buf(),
            message: format!("cannot read its pixels: {message}"),
        };
        let header = self.reader.headers()[0].clone();
        let chunks = self
            .reader
            .all_chunks(false)
            .map_err(|e| not_readable(e.to_string()))?;
        let mut blocks = chunks.sequential_decompressor(false);
        let (width, channels) = (info.width, info.channels);
        let row_values = width * channels;
        let (block_w, block_h) = self.block_size;
        let columns = width.div_ceil(block_w);
        let (mut band, mut band_row, mut next_row) = (Vec::new(), 0, 0);
        // Bands of blocks not yet complete, or complete ahead of the next row (a file of
        // unspecified line order may store its blocks in any order), by first row.
        let mut ahead: std::collections::BTreeMap<usize, BandOfBlocks> = Default::default();
        let (mut halves, mut floats) = (vec![f16::ZERO; block_w], vec![0.0f32; block_w]);
        while let Some(block) = blocks.decompress_next_block() {
            let block = block.map_err(|e| not_readable(e.to_string()))?;
            let (position, size) = (block.index.pixel_position, block.index.pixel_size);
            let (x0, y0) = (position.x(), position.y());
            let column = x0 / block_w;
            let fits = x0 % block_w == 0
                && y0 % block_h == 0
                && y0 >= next_row
                && y0 < info.height
                && column < columns
                && size.x() == block_w.min(width - x0)
                && size.y() == block_h.min(info.height - y0);
            let out_of_place = || {
                not_readable(format!(
                    "a block of {}×{} pixels at ({x0}, {y0}) that is out of place: the file \
                     is corrupt",
                    size.x(),
                    size.y()
                ))
            };
            if !fits {
                return Err(out_of_place());
            }
            let band_of = ahead.entry(y0).or_insert_with(|| BandOfBlocks {
                values: vec![0.0; size.y() * row_values],
                arrived: vec![false; columns],
                missing: columns,
            });
            if band_of.arrived[column] {
                return Err(out_of_place());
            }
            band_of.arrived[column] = true;
            band_of.missing -= 1;
            for line in block.lines(&header.channels) {
                let index = line.location;
                let (c, y) = (self.place[index.channel], index.position.y() - y0);
                let n = index.sample_count;
                let samples = match info.format {
                    PixelFormat::Half => {
                        line.read_samples_into_slice(&mut halves[..n])
                            .map_err(|e| not_readable(e.to_string()))?;
                        for (f, h) in floats.iter_mut().zip(&halves[..n]) {
                            *f = h.to_f32();
                        }
                        &floats[..n]
                    }
                    _ => {
                        line.read_samples_into_slice(&mut floats[..n])
                            .map_err(|e| not_readable(e.to_string()))?;
                        &floats[..n]
                    }
                };
                let out = &mut band_of.values[y * row_values + x0 * channels..];
                for (x, &v) in samples.iter().enumerate() {
                    out[x * channels + c] = v;
                }
            }
            while let Some(done) = ahead
                .first_entry()
                .filter(|e| *e.key() == next_row && e.get().missing == 0)
            {
                let values = done.remove().values;
                next_row += values.len() / row_values;
                band.extend_from_slice(&values);
                if band.len() >= band_values || next_row == info.height {
                    rows(&info, band_row, &band)?;
                    band.clear();
                    band_row = next_row;
                }
            }
        }
        if next_row != info.height {
            return Err(not_readable(format!(
                "{next_row} of its {} rows are in the file: it is truncated",
                info.height
            )));
        }
        Ok(info)
    }
}

#[cfg(test)]
mod tests {
    use super::super::oiio::{
        open_native_exr, read_image_rows_oiio, ImageSource, MAX_IMAGE_VALUES,
    };
    use super::*;
    use exr::image::{AnyChannel, AnyChannels, Blocks, Encoding, FlatSamples, Image, Layer};
    use exr::meta::header::LayerAttributes;
    use exr::prelude::WritableImage;

    const W: usize = 37;
    const H: usize = 71;

    /// A `W × H` EXR of channels `names` of `sample_type`, as bytes: varied values with
    /// negatives, zeros, an infinity and a NaN.
    fn exr_bytes(names: &[&str], sample_type: SampleType, encoding: Encoding) -> Vec<u8> {
        let value = |c: usize, k: usize| match (c + 3 * k) % 97 {
            5 => f32::INFINITY,
            11 => f32::NAN,
            13 => 0.0,
            m => (m as f32 - 40.0) * 0.037 + c as f32 * 0.25,
        };
        let channels = names
            .iter()
            .enumerate()
            .map(|(c, &name)| {
                let values = (0..W * H).map(|k| value(c, k));
                let samples = match sample_type {
                    SampleType::F16 => FlatSamples::F16(values.map(f16::from_f32).collect()),
                    _ => FlatSamples::F32(values.collect()),
                };
                AnyChannel::new(name, samples)
            })
            .collect();
        let layer = Layer::new(
            (W, H),
            LayerAttributes::default(),
            encoding,
            AnyChannels::sort(channels),
        );
        let mut bytes = std::io::Cursor::new(Vec::new());
        Image::from_layer(layer)
            .write()
            .to_buffered(&mut bytes)
            .unwrap();
        bytes.into_inner()
    }

    fn scan_lines(compression: Compression) -> Encoding {
        Encoding {
            compression,
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        }
    }

    /// Every value and the header, through `read`.
    fn read_all(
        source: ImageSource<'_>,
        read: impl FnOnce(
            ImageSource<'_>,
            &mut dyn FnMut(&ImageInfo, usize, &[f32]) -> Result<(), IoError>,
        ) -> Result<ImageInfo, IoError>,
    ) -> (ImageInfo, Vec<u32>) {
        let mut values = Vec::new();
        let info = read(source, &mut |_, _, rows| {
            // NaNs compare as one value: their payloads are not part of what is promised.
            values.extend(
                rows.iter()
                    .map(|v| if v.is_nan() { u32::MAX } else { v.to_bits() }),
            );
            Ok(())
        })
        .unwrap();
        (info, values)
    }

    /// The EXRs the `exr` crate reads give what OpenImageIO gives, bit for bit: header,
    /// channel order, alpha and every value, from a file and from memory.
    #[test]
    fn native_exrs_read_as_openimageio_reads_them() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            (&["R", "G", "B"][..], SampleType::F16, Compression::ZIP16),
            (&["R", "G", "B", "A"][..], SampleType::F32, Compression::PIZ),
            (&["Y"][..], SampleType::F32, Compression::RLE),
            (
                &["R", "G", "B"][..],
                SampleType::F32,
                Compression::Uncompressed,
            ),
            (
                &["A", "R", "G", "B"][..],
                SampleType::F16,
                Compression::ZIP1,
            ),
        ];
        let tiles = |line_order| Encoding {
            compression: Compression::ZIP16,
            blocks: Blocks::Tiles(Vec2(16, 8)),
            line_order,
        };
        let encodings = cases
            .map(|(names, sample_type, compression)| (names, sample_type, scan_lines(compression)))
            .into_iter()
            .chain([
                (
                    &["R", "G", "B"][..],
                    SampleType::F16,
                    tiles(LineOrder::Increasing),
                ),
                (
                    &["R", "G", "B", "A"][..],
                    SampleType::F32,
                    tiles(LineOrder::Unspecified),
                ),
            ]);
        for (names, sample_type, encoding) in encodings {
            let compression = (encoding.compression, encoding.blocks);
            let bytes = exr_bytes(names, sample_type, encoding);
            let path = dir.path().join("map.exr");
            std::fs::write(&path, &bytes).unwrap();
            let file = ImageSource::File(&path);
            let memory = ImageSource::Memory {
                bytes: &bytes,
                format: "exr",
            };
            let case = format!("{names:?} {sample_type:?} {compression:?}");
            assert!(
                open_native_exr(file, MAX_IMAGE_VALUES).unwrap().is_some(),
                "{case}: not read natively"
            );
            let want = read_all(file, |s, f| read_image_rows_oiio(s, MAX_IMAGE_VALUES, f));
            for source in [file, memory] {
                let got = read_all(source, |s, f| {
                    open_native_exr(s, MAX_IMAGE_VALUES)
                        .unwrap()
                        .unwrap()
                        .read_rows(&s.label(), 1000, f)
                });
                assert_eq!(got.0, want.0, "{case}: header");
                assert_eq!(got.1.len(), W * H * names.len(), "{case}");
                assert!(got.1 == want.1, "{case}: values differ");
            }
            assert_eq!(
                want.0.alpha_channel,
                names.contains(&"A").then_some(3),
                "{case}"
            );
        }
    }

    /// Tiled, lossy, other channels, a data window off the display window: left to
    /// OpenImageIO, which reads them.
    #[test]
    fn other_exrs_are_left_to_openimageio() {
        let rgb = ["R", "G", "B"];
        let cases = [
            (
                "B44",
                exr_bytes(&rgb, SampleType::F16, scan_lines(Compression::B44)),
            ),
            (
                "PXR24",
                exr_bytes(&rgb, SampleType::F32, scan_lines(Compression::PXR24)),
            ),
            (
                "X, Y, Z",
                exr_bytes(
                    &["X", "Y", "Z"],
                    SampleType::F32,
                    scan_lines(Compression::ZIP16),
                ),
            ),
            (
                "R, G",
                exr_bytes(&["R", "G"], SampleType::F32, scan_lines(Compression::ZIP16)),
            ),
            (
                "decreasing",
                exr_bytes(
                    &rgb,
                    SampleType::F32,
                    Encoding {
                        line_order: LineOrder::Decreasing,
                        ..scan_lines(Compression::ZIP16)
                    },
                ),
            ),
        ];
        for (case, bytes) in cases {
            let memory = ImageSource::Memory {
                bytes: &bytes,
                format: "exr",
            };
            assert!(
                open_native_exr(memory, MAX_IMAGE_VALUES).unwrap().is_none(),
                "{case}: read natively"
            );
            let image = super::super::read_image_from(memory, MAX_IMAGE_VALUES).unwrap();
            assert_eq!((image.width, image.height), (W, H), "{case}");
        }
    }

    /// A cut file is an error naming its pixels, not a short image; a file over the value
    /// limit is refused on its header.
    #[test]
    fn truncated_and_oversized_native_exrs_are_errors() {
        let bytes = exr_bytes(
            &["R", "G", "B"],
            SampleType::F32,
            scan_lines(Compression::Uncompressed),
        );
        let cut = &bytes[..bytes.len() * 3 / 4];
        let memory = ImageSource::Memory {
            bytes: cut,
            format: "exr",
        };
        let err = super::super::read_image_from(memory, MAX_IMAGE_VALUES).unwrap_err();
        assert!(matches!(err, IoError::NotReadable { .. }), "{err:?}");
        let memory = ImageSource::Memory {
            bytes: &bytes,
            format: "exr",
        };
        let err = super::super::read_image_from(memory, W * H * 3 - 1).unwrap_err();
        assert!(
            err.to_string().contains("values exceed the limit of"),
            "{err}"
        );
        assert!(super::super::read_image_from(memory, W * H * 3).is_ok());
    }
}
