//! A plausibility check of an OpenEXR file's header, before OpenImageIO (OpenEXR 3.1) opens
//! it. It walks the header the way OpenEXR reads it and refuses what would make OpenEXR or
//! OpenImageIO misbehave (each rule from a fuzz/image_bytes input):
//!
//! - OpenImageIO 2.4 aborts the process (an assertion in its EXR reader) on a channel whose
//!   pixel type is not 0, 1 or 2, in any part.
//! - OpenEXR reads a known attribute type by its own length, not by the size the file
//!   declares (a channel list runs to its empty name), so an attribute whose declared size
//!   disagrees with its contents shifts every later attribute: such headers are refused, which
//!   keeps this walk and OpenEXR's in step.
//! - OpenEXR allocates an attribute's declared size, a preview's pixels, and a chunk offset
//!   table and line buffers sized from the data window, before reading them: a few hundred
//!   corrupt bytes claiming a tall image cost it up to a gigabyte of zeroed memory and
//!   seconds. Attributes must fit in the file, and a single-part image's offset table and
//!   (for compressions of bounded expansion) its pixels too.

use std::io::Read;
use std::path::Path;

/// Refuses `bytes`, a whole file in memory, if it is an EXR whose header is corrupt in one of
/// the ways listed in the module doc. Non-EXR bytes pass.
pub(crate) fn check_bytes(bytes: &[u8]) -> Result<(), String> {
    match check(bytes, bytes.len() as u64)? {
        Verdict::Passed => Ok(()),
        Verdict::NeedMore => unreachable!("the whole file was given"),
    }
}

/// [`check_bytes`] for a regular file of `file_len` bytes: reads its first 64 KiB, and more
/// (×16 at a time) while the header goes on, up to [`MAX_HEADER_BYTES`].
pub(crate) fn check_file(path: &Path, file_len: u64) -> Result<(), String> {
    let mut want = 1u64 << 16;
    loop {
        let mut head = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(want).read_to_end(&mut head))
            .map_err(|e| e.to_string())?;
        match check(&head, file_len)? {
            Verdict::Passed => return Ok(()),
            Verdict::NeedMore if want < MAX_HEADER_BYTES => {
                want = (want * 16).min(MAX_HEADER_BYTES)
            }
            Verdict::NeedMore => {
                return Err(format!(
                    "its EXR header goes on past {} MiB, more than glints reads: the file is \
                     corrupt",
                    MAX_HEADER_BYTES >> 20
                ))
            }
        }
    }
}

/// Longest EXR header read (preview images included); real headers are kilobytes.
pub(crate) const MAX_HEADER_BYTES: u64 = 64 << 20;

/// What [`check`] decided about a header it did not refuse.
#[derive(Debug, PartialEq)]
enum Verdict {
    /// Not an EXR, or an EXR whose header passed.
    Passed,
    /// The header goes on past `head` (shorter than the file): call again with more bytes.
    NeedMore,
}

/// Why the walk stopped early.
enum Stop {
    Refused(String),
    /// Ran past the bytes given.
    NeedMore,
}

impl From<String> for Stop {
    fn from(message: String) -> Self {
        Stop::Refused(message)
    }
}

/// Checks `head`, the first bytes of a file of `file_len` bytes.
fn check(head: &[u8], file_len: u64) -> Result<Verdict, String> {
    let whole = head.len() as u64 >= file_len;
    match walk(head, file_len) {
        Ok(None) => Ok(Verdict::Passed),
        Ok(Some(h)) => size_check(&h, file_len).map(|()| Verdict::Passed),
        Err(Stop::Refused(message)) => Err(message),
        Err(Stop::NeedMore) if whole => Err(
            "its EXR header runs past the end of the file: the file is truncated or corrupt".into(),
        ),
        Err(Stop::NeedMore) => Ok(Verdict::NeedMore),
    }
}

/// Refuses a single-part image whose offset table, or whose pixels under a compression of
/// bounded expansion, cannot fit in the file.
fn size_check(h: &Header, file_len: u64) -> Result<(), String> {
    let (w, hgt) = (h.width as u64, h.height as u64);
    let chunks = match h.tile {
        Some((tw, th)) => w.div_ceil(tw.max(1) as u64) * hgt.div_ceil(th.max(1) as u64),
        None => hgt.div_ceil(lines_per_chunk(h.compression)),
    };
    // Compressions with a bounded expansion (none 1:1, RLE, ZIP/ZIPS/PXR24 deflate 1032:1,
    // B44/B44A ~11:1) must hold their pixels, at least 2 bytes (one half) per pixel, in the
    // file; PIZ and DWA are left to OpenEXR.
    if matches!(h.compression, 0..=3 | 5..=7) {
        let least_raw = (w * hgt).saturating_mul(2);
        if least_raw > MAX_EXPANSION * file_len + 65536 {
            return Err(format!(
                "its header claims {w}×{hgt} pixels, more than its {file_len} bytes can hold \
                 in its compression: the file is truncated or corrupt"
            ));
        }
    }
    let needed = h.header_len as u64 + chunks.saturating_mul(8);
    if needed > file_len {
        return Err(format!(
            "its header claims {w}×{hgt} pixels in {chunks} chunks, whose offset table alone \
             needs {needed} bytes, more than its {file_len}: the file is truncated or corrupt"
        ));
    }
    Ok(())
}

/// Largest expansion of the bounded OpenEXR compressions (deflate's 1032:1), with a margin.
const MAX_EXPANSION: u64 = 2000;

/// Scanlines per chunk of each OpenEXR compression (the largest, 256, for unknown codes).
fn lines_per_chunk(compression: u8) -> u64 {
    match compression {
        0..=2 => 1,      // none, RLE, ZIPS
        3 | 5 => 16,     // ZIP, PXR24
        4 | 6..=8 => 32, // PIZ, B44, B44A, DWAA
        _ => 256,        // DWAB, unknown
    }
}

/// What the size check needs from a single-part image's header.
struct Header {
    width: i64,
    height: i64,
    compression: u8,
    tile: Option<(u32, u32)>,
    /// Bytes from the start of the file to the end of the header (where the offsets start).
    header_len: usize,
}

/// Longest attribute, type or channel name OpenEXR reads (`Imf::Name::MAX_LENGTH`).
const MAX_NAME: usize = 255;

/// Walks every header of the EXR file starting with `b` (every part of a multi-part file).
/// `Ok(None)`: not an EXR, or one whose sizes are left to OpenEXR (multi-part, deep, no
/// usable data window or tile size); `Ok(Some)`: a single-part image for [`size_check`].
fn walk(b: &[u8], file_len: u64) -> Result<Option<Header>, Stop> {
    if b.len() < 8 || b[..4] != [0x76, 0x2f, 0x31, 0x01] {
        return Ok(None);
    }
    let flags = u32::from_le_bytes([b[4], b[5], b[6], b[7]]);
    let (tiled, deep, multipart) = (flags & 0x200 != 0, flags & 0x800 != 0, flags & 0x1000 != 0);
    let mut at = 8;
    let mut first = None;
    loop {
        let fields = attributes(b, &mut at, file_len)?;
        if !multipart {
            first = Some(fields);
            break;
        }
        // A multi-part file's headers end with an empty one.
        if fields.count == 0 {
            break;
        }
    }
    // Sizes only in single-part images (a deep or multi-part file's offsets follow other
    // rules).
    let Some(fields) = first.filter(|_| !deep) else {
        return Ok(None);
    };
    let Some((width, height)) = fields.window else {
        return Err(
            "its header has no dataWindow, which every OpenEXR image needs: the file \
                    is corrupt"
                .to_string()
                .into(),
        );
    };
    if width <= 0 || height <= 0 || (tiled && fields.tile.is_none()) {
        return Ok(None);
    }
    Ok(Some(Header {
        width,
        height,
        compression: fields.compression,
        tile: if tiled { fields.tile } else { None },
        header_len: at,
    }))
}

/// What one header holds that the checks use.
struct Fields {
    count: usize,
    window: Option<(i64, i64)>,
    compression: u8,
    tile: Option<(u32, u32)>,
}

/// Walks the attributes of one header from `*at` to just past its closing NUL.
fn attributes(b: &[u8], at: &mut usize, file_len: u64) -> Result<Fields, Stop> {
    let mut f = Fields {
        count: 0,
        window: None,
        compression: 0,
        tile: None,
    };
    loop {
        let name = name(b, at, "an attribute name")?;
        if name.is_empty() {
            return Ok(f);
        }
        let kind = self::name(b, at, "an attribute type name")?;
        let size = i32::from_le_bytes(take(b, at, 4)?.try_into().unwrap()) as i64;
        let shown = String::from_utf8_lossy(name);
        if size < 0 || *at as u64 + size as u64 > file_len {
            return Err(format!(
                "its header attribute '{shown}' claims {size} bytes, more than the file holds: \
                 the file is truncated or corrupt"
            )
            .into());
        }
        let value = take(b, at, size as usize)?;
        f.count += 1;
        let reads = value_len(kind, value)?;
        if let Some(reads) = reads.filter(|&r| r != value.len() as u64) {
            return Err(format!(
                "its header attribute '{shown}' of type '{}' declares {size} bytes, but OpenEXR \
                 reads {reads} for its contents: the file is corrupt",
                String::from_utf8_lossy(kind)
            )
            .into());
        }
        let int = |i: usize| i32::from_le_bytes(value[4 * i..4 * i + 4].try_into().unwrap());
        match (name, kind) {
            (b"dataWindow", b"box2i") => {
                let (x0, y0, x1, y1) = (int(0), int(1), int(2), int(3));
                f.window = Some((x1 as i64 - x0 as i64 + 1, y1 as i64 - y0 as i64 + 1));
            }
            (b"compression", b"compression") => f.compression = value[0],
            (b"tiles", b"tiledesc") => f.tile = Some((int(0) as u32, int(1) as u32)),
            _ => {}
        }
    }
}

/// The number of bytes OpenEXR 3.1 reads for a value of type `kind` whose declared bytes are
/// `value`: its fixed length for fixed-size types, the length its contents give for
/// channel lists, string vectors and previews; `None` for types read by their declared size
/// (strings, unknown types). `Err` names a channel of unknown pixel type, or contents that
/// leave the declared bytes.
fn value_len(kind: &[u8], value: &[u8]) -> Result<Option<u64>, String> {
    let fixed = match kind {
        b"compression" | b"envmap" | b"lineOrder" | b"deepImageState" => 1,
        b"int" | b"float" => 4,
        b"double" | b"rational" | b"timecode" | b"v2i" | b"v2f" => 8,
        b"tiledesc" => 9,
        b"v3i" | b"v3f" => 12,
        b"box2i" | b"box2f" | b"v2d" => 16,
        b"v3d" => 24,
        b"keycode" => 28,
        b"chromaticities" => 32,
        b"m33f" => 36,
        b"m44f" => 64,
        b"m33d" => 72,
        b"m44d" => 128,
        b"floatvector" => return Ok(Some(value.len() as u64 / 4 * 4)),
        b"preview" => {
            let Some(wh) = value.get(..8) else {
                return Ok(Some(8));
            };
            let w = u32::from_le_bytes(wh[..4].try_into().unwrap()) as u64;
            let h = u32::from_le_bytes(wh[4..].try_into().unwrap()) as u64;
            return Ok(Some((w * h).saturating_mul(4).saturating_add(8)));
        }
        b"stringvector" => {
            let mut read = 0u64;
            while read < value.len() as u64 {
                let at = read as usize;
                let Some(len) = value.get(at..at + 4) else {
                    return Ok(Some(read + 4));
                };
                let len = i32::from_le_bytes(len.try_into().unwrap());
                if len < 0 {
                    return Err(format!(
                        "its header attribute of type 'stringvector' holds a string of {len} \
                         bytes: the file is corrupt"
                    ));
                }
                read += 4 + len as u64;
            }
            return Ok(Some(read));
        }
        b"chlist" => return channel_list_len(value).map(Some),
        _ => return Ok(None),
    };
    Ok(Some(fixed))
}

/// The bytes OpenEXR reads for the channel list starting at `list[0]`, up to its empty name.
/// Each entry: name, NUL, `i32` pixel type, `u8` pLinear, 3 reserved bytes, `i32` x and y
/// sampling. `Err` for a channel whose pixel type is not 0, 1 or 2, or a list that does not
/// end within the declared bytes.
fn channel_list_len(list: &[u8]) -> Result<u64, String> {
    let mut at = 0;
    loop {
        let overrun =
            || "its channel list does not end within its declared bytes: the file is corrupt";
        let name = name(list, &mut at, "a channel name").map_err(|e| match e {
            Stop::Refused(m) => m,
            Stop::NeedMore => overrun().to_string(),
        })?;
        if name.is_empty() {
            return Ok(at as u64);
        }
        let entry = list.get(at..at + 16).ok_or_else(overrun)?;
        let kind = i32::from_le_bytes(entry[..4].try_into().unwrap());
        if !(0..=2).contains(&kind) {
            return Err(format!(
                "its channel '{}' has pixel type {kind}, not one OpenEXR defines (0 uint, \
                 1 half, 2 float): the file is corrupt",
                String::from_utf8_lossy(name)
            ));
        }
        at += 16;
    }
}

/// The NUL-terminated name at `b[*at..]` (at most [`MAX_NAME`] bytes), moving `*at` past its
/// NUL; `what` names it in the error for a longer one.
fn name<'a>(b: &'a [u8], at: &mut usize, what: &str) -> Result<&'a [u8], Stop> {
    let rest = b.get(*at..).unwrap_or(&[]);
    let Some(len) = rest.iter().take(MAX_NAME + 1).position(|&c| c == 0) else {
        return Err(if rest.len() > MAX_NAME {
            Stop::Refused(format!(
                "its EXR header has {what} longer than {MAX_NAME} bytes: the file is corrupt"
            ))
        } else {
            Stop::NeedMore
        });
    };
    let s = &rest[..len];
    *at += len + 1;
    Ok(s)
}

/// The `n` bytes at `b[*at..]`, moving `*at` past them.
fn take<'a>(b: &'a [u8], at: &mut usize, n: usize) -> Result<&'a [u8], Stop> {
    let s = b
        .get(*at..at.checked_add(n).ok_or(Stop::NeedMore)?)
        .ok_or(Stop::NeedMore)?;
    *at += n;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Appends an attribute `name` of type `kind` holding `value`.
    fn attr(b: &mut Vec<u8>, name: &str, kind: &str, value: &[u8]) {
        b.extend_from_slice(name.as_bytes());
        b.push(0);
        b.extend_from_slice(kind.as_bytes());
        b.push(0);
        b.extend_from_slice(&(value.len() as i32).to_le_bytes());
        b.extend_from_slice(value);
    }

    /// A `chlist` value: one float channel per name, then the empty name.
    fn chlist(names: &[&str], kind: i32) -> Vec<u8> {
        let mut v = Vec::new();
        for n in names {
            v.extend_from_slice(n.as_bytes());
            v.push(0);
            v.extend_from_slice(&kind.to_le_bytes());
            v.extend_from_slice(&[0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0]);
        }
        v.push(0);
        v
    }

    const MAGIC: [u8; 8] = [0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];

    /// The attributes of a scanline header with `dataWindow` (0, 0)–(w−1, h−1) and
    /// `compression`, not yet closed.
    fn open_header(w: i32, h: i32, compression: u8) -> Vec<u8> {
        let mut b = MAGIC.to_vec();
        let window: Vec<u8> = [0, 0, w - 1, h - 1]
            .iter()
            .flat_map(|v: &i32| v.to_le_bytes())
            .collect();
        attr(&mut b, "channels", "chlist", &chlist(&["R"], 2));
        attr(&mut b, "compression", "compression", &[compression]);
        attr(&mut b, "dataWindow", "box2i", &window);
        b
    }

    /// [`open_header`], closed.
    fn header(w: i32, h: i32, compression: u8) -> Vec<u8> {
        let mut b = open_header(w, h, compression);
        b.push(0);
        b
    }

    fn refused(b: &[u8], file_len: u64) -> String {
        check(b, file_len).unwrap_err()
    }

    #[test]
    fn offset_tables_and_pixels_must_fit_in_the_file() {
        let h = header(16, 1000, 4); // PIZ: 32 lines per chunk, 32 chunks, 256 bytes
        let len = h.len() as u64;
        assert_eq!(check(&h, len + 256), Ok(Verdict::Passed));
        let e = refused(&h, len + 255);
        assert!(e.contains("32 chunks") && e.contains("truncated"), "{e}");
        // A tall claim in a few hundred bytes.
        assert!(check(&header(1, 1 << 30, 0), 441).is_err());
        // Not an EXR: passes; a multi-part file's sizes are left to OpenEXR.
        assert_eq!(check(b"\x89PNG\r\n\x1a\n", 8), Ok(Verdict::Passed));
        let mut multi = header(1, 1 << 30, 0);
        multi[5] |= 0x10;
        multi.push(0); // the empty header that ends a multi-part file's headers
        assert_eq!(check(&multi, 441), Ok(Verdict::Passed));
        // 7235843 × 4 ZIP pixels (58 MB at least) in 422 bytes; PIZ is not bounded.
        let e = refused(&header(7_235_843, 4, 3), 422);
        assert!(e.contains("more than its 422 bytes can hold"), "{e}");
        assert_eq!(check(&header(7_235_843, 4, 4), 422), Ok(Verdict::Passed));
    }

    #[test]
    fn a_header_cut_short_needs_more_bytes_or_is_truncated() {
        let h = header(16, 16, 0);
        assert_eq!(check(&h[..h.len() - 3], 1 << 20), Ok(Verdict::NeedMore));
        let e = refused(&h[..h.len() - 1], h.len() as u64 - 1);
        assert!(e.contains("runs past the end of the file"), "{e}");
    }

    #[test]
    fn channels_of_unknown_pixel_type_are_refused_in_every_part() {
        let mut typed = MAGIC.to_vec();
        attr(&mut typed, "channels", "chlist", &chlist(&["G", "R"], 3));
        typed.push(0);
        let e = refused(&typed, 441);
        assert!(e.contains("'G' has pixel type 3"), "{e}");
        // In the second part of a multi-part file.
        let mut multi = MAGIC.to_vec();
        multi[5] |= 0x10;
        attr(&mut multi, "channels", "chlist", &chlist(&["R"], 1));
        multi.push(0);
        attr(&mut multi, "channels", "chlist", &chlist(&["Z"], 65536));
        multi.extend_from_slice(&[0, 0]);
        let e = refused(&multi, 441);
        assert!(e.contains("'Z' has pixel type 65536"), "{e}");
    }

    #[test]
    fn declared_sizes_must_match_what_openexr_reads() {
        // The fuzz input's shape: a channel list running past its declared size (OpenEXR
        // reads on to the empty name, into the next attribute's bytes).
        let mut b = MAGIC.to_vec();
        let list = chlist(&["R"], 2);
        attr(&mut b, "channels", "chlist", &list[..list.len() - 3]);
        b.push(0);
        let e = refused(&b, 441);
        assert!(
            e.contains("channel list does not end within its declared bytes"),
            "{e}"
        );
        // A channel list ending before its declared size.
        let mut b = MAGIC.to_vec();
        let mut list = chlist(&["R"], 2);
        list.extend_from_slice(&[0; 4]);
        attr(&mut b, "channels", "chlist", &list);
        b.push(0);
        let e = refused(&b, 441);
        assert!(e.contains("declares 23 bytes, but OpenEXR reads 19"), "{e}");
        // Fixed-size types, string vectors, previews and float vectors.
        for (kind, value, reads) in [
            ("int", vec![0u8; 8], 4),
            ("box2i", vec![0; 12], 16),
            ("stringvector", [9i32.to_le_bytes(), [0; 4]].concat(), 13),
            (
                "preview",
                [1u32.to_le_bytes(), 2u32.to_le_bytes()].concat(),
                16,
            ),
            ("floatvector", vec![0; 6], 4),
        ] {
            let mut b = open_header(1, 1, 0);
            attr(&mut b, "x", kind, &value);
            b.push(0);
            let e = refused(&b, 441);
            assert!(e.contains(&format!("'x' of type '{kind}'")), "{e}");
            assert!(e.contains(&format!("OpenEXR reads {reads} for")), "{e}");
        }
        // The same types at their right sizes, and strings and unknown types of any size.
        let mut b = open_header(1, 1, 0);
        attr(&mut b, "n", "int", &[0; 4]);
        attr(
            &mut b,
            "sv",
            "stringvector",
            &[&2i32.to_le_bytes()[..], b"ab"].concat(),
        );
        attr(
            &mut b,
            "p",
            "preview",
            &[&[1, 0, 0, 0, 1, 0, 0, 0][..], &[9; 4]].concat(),
        );
        attr(&mut b, "fv", "floatvector", &[0; 8]);
        attr(&mut b, "comment", "string", b"any length");
        attr(&mut b, "custom", "myType", &[1, 2, 3]);
        b.push(0);
        assert_eq!(check(&b, 441), Ok(Verdict::Passed));
        let e = refused(
            &[&MAGIC[..], b"s\0stringvector\0\x04\0\0\0\xff\xff\xff\xff\0"].concat(),
            441,
        );
        assert!(e.contains("a string of -1 bytes"), "{e}");
    }

    #[test]
    fn attributes_must_fit_and_names_be_short() {
        // A complete header without a dataWindow.
        let mut bare = MAGIC.to_vec();
        attr(&mut bare, "channels", "chlist", &chlist(&[], 0));
        bare.push(0);
        let e = refused(&bare, 441);
        assert!(e.contains("no dataWindow"), "{e}");
        // An attribute claiming more bytes than the file has (OpenEXR allocated it).
        let mut huge = MAGIC.to_vec();
        huge.extend_from_slice(b"chunkCo\x01x\0int\0");
        huge.extend_from_slice(&i32::MAX.to_le_bytes());
        let e = refused(&huge, 225);
        assert!(
            e.contains("'chunkCo\u{1}x'") && e.contains("2147483647 bytes"),
            "{e}"
        );
        // Names longer than OpenEXR reads.
        let mut long = MAGIC.to_vec();
        long.extend_from_slice(&[b'a'; 300]);
        let e = refused(&long, 441);
        assert!(e.contains("an attribute name longer than 255 bytes"), "{e}");
    }
}
