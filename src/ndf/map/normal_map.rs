//! A tangent-space normal map in texel space (docs/design.md §2.1, §5.1).
//!
//! Texel `(i, j)` is column `i`, row `j`, rows counted from the top of the image as stored;
//! its value sits at the texel centre `(i + 0.5, j + 0.5)`. A texel holds either a valid
//! normal, stored as its projection `s = (nx, ny) / |n|` on the unit disk, or ⊥ (invalid).
//!
//! **Storage** ([`Precision`]), per block of [`BLOCK`]` × `[`BLOCK`] texels. By default a
//! map is *lossless* ([`Precision::Exact`]): every texel reads back the `f32` pair it was
//! given, bit for bit, so `exact` answers as over the `f32` values at every `σr`, 0
//! included. A block whose texels take at most [`PALETTE`] distinct values (⊥ one of them)
//! keeps those once and a 4-bit index per texel (no index for a constant block); any other
//! block keeps its pairs, 8 bytes per texel. A *compact* map ([`Precision::Compact`]) takes
//! 4 bytes per texel: per block the range of each component is kept (`lo`, and
//! `step = (hi − lo)/65534`), and each texel stores both components as 16-bit codes in it
//! (`s = lo + code · step`; one reserved pair is ⊥). A decoded component is within
//! `step/2 + 1e-7` of the value given: 0 in a flat block, `1.2e-5` where a block's normals
//! span 1.6 of the disk; what that does to `D` is measured in `docs/PERFORMANCE.md` and
//! tested in `tests/ndf_compact_map.rs`.
//!
//! **Derived structures.** Structures that methods derive from a map (the position–normal
//! index, pyramids) are built once per map and shared by every evaluator over the same
//! `Arc<NormalMap>` ([`NormalMap::derived`]): ten materials on one map hold one index.

use std::any::{Any, TypeId};
use std::fmt;
use std::sync::{Arc, Mutex, Weak};

/// How positions outside `[0, W) × [0, H)` are mapped back onto the map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Addressing {
    /// The map repeats (the default).
    #[default]
    Wrap,
    /// Coordinates are clamped to the edge texels.
    Clamp,
}

/// One texel: its normal projected onto the unit disk, or ⊥.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Texel {
    /// A valid normal, `(s, t) = (nx, ny) / |n|` with `s² + t² < 1`.
    Valid([f32; 2]),
    /// An invalid normal (non-finite, `|n| < 1e-6`, or `nz ≤ 0`).
    Invalid,
}

/// Why a normal map could not be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NormalMapError {
    /// Width or height is zero.
    Empty { width: usize, height: usize },
    /// The number of texels given does not match `width × height`.
    SizeMismatch { expected: usize, got: usize },
}

impl fmt::Display for NormalMapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NormalMapError::Empty { width, height } => {
                write!(f, "normal map has zero size ({width}×{height})")
            }
            NormalMapError::SizeMismatch { expected, got } => {
                write!(f, "normal map needs {expected} texels, got {got}")
            }
        }
    }
}

impl std::error::Error for NormalMapError {}

/// Decodes one tangent-space normal as docs/design.md §2.2 states: normalised, ⊥ when any component
/// is not finite, `|n| < 1e-6`, or `nz ≤ 0`.
pub fn decode_normal(n: [f32; 3]) -> Texel {
    let [x, y, z] = n.map(f64::from);
    if !(x.is_finite() && y.is_finite() && z.is_finite()) {
        return Texel::Invalid;
    }
    let len = (x * x + y * y + z * z).sqrt();
    if len < 1e-6 || z <= 0.0 {
        return Texel::Invalid;
    }
    let (s, t) = (x / len, y / len);
    // Keep the projection strictly inside the disk even after rounding to f32.
    let r2 = s * s + t * t;
    let max_r = 1.0 - 1e-6;
    let scale = if r2 > max_r * max_r {
        max_r / r2.sqrt()
    } else {
        1.0
    };
    Texel::Valid([(s * scale) as f32, (t * scale) as f32])
}

/// Texels per side of a map's storage block.
pub const BLOCK: usize = 16;

/// How a map stores its texels (the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Precision {
    /// Lossless (the default): every texel's `f32` pair as given, bit for bit. A block whose
    /// texels take at most [`PALETTE`] distinct values stores them once with 4-bit indices
    /// (one value: no indices); any other block stores its pairs (8 bytes per texel).
    #[default]
    Exact,
    /// 4 bytes per texel: per block an affine 16-bit code per component, each decoded
    /// component within `step/2 + 1e-7` of the value given (`step` = the block's range of
    /// that component / 65534).
    Compact,
}

impl Precision {
    /// The scene file's name of each precision.
    pub const NAMES: [(&'static str, Precision); 2] =
        [("exact", Precision::Exact), ("compact", Precision::Compact)];
}

impl fmt::Display for Precision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = Self::NAMES
            .iter()
            .find(|(_, p)| p == self)
            .map_or("", |e| e.0);
        f.write_str(name)
    }
}

impl std::str::FromStr for Precision {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == s)
            .map(|e| e.1)
            .ok_or_else(|| format!("unknown precision '{s}' (exact, compact)"))
    }
}

/// The most distinct values (⊥ counting as one) a lossless block stores as a palette.
pub const PALETTE: usize = 16;

/// The largest 16-bit code of a valid component; `INVALID_CODE` marks ⊥.
const MAX_CODE: u32 = 65534;
const INVALID_CODE: u32 = u32::MAX;

/// How one block of a lossless map holds its texels.
#[derive(Clone, Copy, Debug)]
enum ExactKind {
    /// Its texels' pairs, row-major within the block.
    Raw,
    /// One value for every texel.
    Constant,
    /// A palette of at most [`PALETTE`] values and a 4-bit index per texel (row-major
    /// within the block, two per byte, the first in the low nibble) from this offset.
    Palette(usize),
}

/// One block of a lossless map: where its values start, and how they are laid out.
#[derive(Clone, Copy, Debug)]
struct ExactBlock {
    values: usize,
    kind: ExactKind,
}

/// The texels of a compact map, or of a band of one.
#[derive(Clone, Default)]
struct CompactTexels {
    /// Per block `[lo_s, lo_t, step_s, step_t]`.
    blocks: Vec<[f32; 4]>,
    /// Per texel, row-major: the `s` code in the low 16 bits, `t` in the high 16;
    /// `INVALID_CODE` for ⊥.
    codes: Vec<u32>,
}

/// The texels of a lossless map, or of a band of one.
#[derive(Clone, Default)]
struct ExactTexels {
    /// Per block, row-major over blocks.
    blocks: Vec<ExactBlock>,
    /// The blocks' pairs and palettes; ⊥ as NaN.
    values: Vec<[f32; 2]>,
    /// The palette blocks' 4-bit indices.
    indices: Vec<u8>,
}

/// How the texels are held.
#[derive(Clone)]
enum Storage {
    Compact(CompactTexels),
    Exact(ExactTexels),
}

impl Storage {
    fn empty(precision: Precision) -> Self {
        match precision {
            Precision::Exact => Storage::Exact(ExactTexels::default()),
            Precision::Compact => Storage::Compact(CompactTexels::default()),
        }
    }

    fn same_kind(&self, other: &Storage) -> bool {
        matches!(
            (self, other),
            (Storage::Compact(_), Storage::Compact(_)) | (Storage::Exact(_), Storage::Exact(_))
        )
    }

    /// Empty storage with room for a `width × height` map's blocks and, at most, all its
    /// texels, so that appending bands never moves what is stored (address space only: the
    /// pages are touched as bands are appended). Where the room cannot be had, bands are
    /// appended all the same, moving the storage as it grows.
    fn reserved(precision: Precision, width: usize, height: usize) -> Self {
        let mut storage = Storage::empty(precision);
        let (texels, blocks) = (
            width.saturating_mul(height),
            width.div_ceil(BLOCK).saturating_mul(height.div_ceil(BLOCK)),
        );
        match &mut storage {
            Storage::Compact(c) => {
                let _ = c.blocks.try_reserve_exact(blocks);
                let _ = c.codes.try_reserve_exact(texels);
            }
            Storage::Exact(e) => {
                let _ = e.blocks.try_reserve_exact(blocks);
                let _ = e.values.try_reserve(texels);
                let _ = e.indices.try_reserve(texels.div_ceil(2));
            }
        }
        storage
    }

    /// Releases the room [`Self::reserved`] kept and no band used.
    fn shrink(&mut self) {
        if let Storage::Exact(e) = self {
            e.values.shrink_to_fit();
            e.indices.shrink_to_fit();
        }
    }

    /// Appends the blocks of a band encoded on its own.
    fn append(&mut self, band: Storage) {
        match (self, band) {
            (Storage::Compact(a), Storage::Compact(b)) => {
                a.blocks.extend_from_slice(&b.blocks);
                a.codes.extend_from_slice(&b.codes);
            }
            (Storage::Exact(a), Storage::Exact(b)) => {
                let (v0, i0) = (a.values.len(), a.indices.len());
                a.blocks.extend(b.blocks.iter().map(|blk| ExactBlock {
                    values: blk.values + v0,
                    kind: match blk.kind {
                        ExactKind::Palette(i) => ExactKind::Palette(i + i0),
                        k => k,
                    },
                }));
                a.values.extend_from_slice(&b.values);
                a.indices.extend_from_slice(&b.indices);
            }
            _ => unreachable!("bands of one map share its precision"),
        }
    }
}

/// The structures derived from one map, each held weakly (it lives while an evaluator holds
/// it), keyed by type and a key of its own (e.g. the subdivision).
#[derive(Default)]
struct Derived {
    entries: Mutex<Vec<DerivedEntry>>,
    /// [`NormalMap::mean_squared_slope`], once computed.
    mean_squared_slope: std::sync::OnceLock<f64>,
}

/// One derived structure: its type, its key and a weak reference to it.
type DerivedEntry = (TypeId, u64, Weak<dyn Any + Send + Sync>);

/// A W×H map of decoded texels with an addressing mode.
pub struct NormalMap {
    width: usize,
    height: usize,
    blocks_w: usize,
    storage: Storage,
    addressing: Addressing,
    invalid: usize,
    derived: Derived,
}

impl Clone for NormalMap {
    /// The same texels; no derived structures (a clone is a new map).
    fn clone(&self) -> Self {
        NormalMap {
            width: self.width,
            height: self.height,
            blocks_w: self.blocks_w,
            storage: self.storage.clone(),
            addressing: self.addressing,
            invalid: self.invalid,
            derived: Derived::default(),
        }
    }
}

impl fmt::Debug for NormalMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("NormalMap")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("precision", &self.precision())
            .field("addressing", &self.addressing)
            .field("invalid", &self.invalid)
            .finish()
    }
}

/// The codes of one block's texels (row-major within the block, `count` of them) and its
/// `[lo_s, lo_t, step_s, step_t]`.
fn quantise_block(texels: &[Texel], codes: &mut [u32]) -> [f32; 4] {
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for t in texels {
        if let Texel::Valid(v) = t {
            for c in 0..2 {
                lo[c] = lo[c].min(v[c]);
                hi[c] = hi[c].max(v[c]);
            }
        }
    }
    if lo[0] > hi[0] {
        codes.fill(INVALID_CODE);
        return [0.0; 4];
    }
    let step = [0, 1].map(|c| (hi[c] - lo[c]) / MAX_CODE as f32);
    let block = [lo[0], lo[1], step[0], step[1]];
    let max_r2 = (MAX_DISK_RADIUS * MAX_DISK_RADIUS) as f32;
    for (t, code) in texels.iter().zip(codes.iter_mut()) {
        let Texel::Valid(v) = t else {
            *code = INVALID_CODE;
            continue;
        };
        let mut q = [0, 1].map(|c| {
            if step[c] > 0.0 {
                ((v[c] - lo[c]) / step[c])
                    .round()
                    .clamp(0.0, MAX_CODE as f32) as u32
            } else {
                0
            }
        });
        // Keep the decoded value strictly inside the disk: step the larger component's code
        // towards zero (a code per step; at most a few steps, the error is ≤ step/2).
        for _ in 0..64 {
            let d = decode(&block, q);
            if d[0] * d[0] + d[1] * d[1] < max_r2 {
                break;
            }
            let c = usize::from(d[1].abs() > d[0].abs());
            let toward_zero_is_down = d[c] > 0.0;
            q[c] = if toward_zero_is_down {
                q[c].saturating_sub(1)
            } else {
                (q[c] + 1).min(MAX_CODE)
            };
        }
        *code = q[0] | (q[1] << 16);
    }
    block
}

/// The stored pair of a texel: its components, or NaN for ⊥.
#[inline]
fn pair_of(t: Texel) -> [f32; 2] {
    match t {
        Texel::Valid(v) => v,
        Texel::Invalid => [f32::NAN; 2],
    }
}

/// The texel a lossless block stores as `v` (the inverse of [`pair_of`]).
#[inline]
fn texel_of(v: [f32; 2]) -> Texel {
    if v[0].is_nan() {
        Texel::Invalid
    } else {
        Texel::Valid(v)
    }
}

/// One block's lossless code (its texels row-major within it): its kind (a palette's
/// indices at offset 0), values and indices.
fn pack_block(texels: &[Texel]) -> (ExactKind, Vec<[f32; 2]>, Vec<u8>) {
    // A value's bits as one key: equal keys are equal bit patterns (NaN included).
    let key = |v: [f32; 2]| u64::from(v[0].to_bits()) | (u64::from(v[1].to_bits()) << 32);
    let mut keys = [0u64; PALETTE];
    let mut palette: Vec<[f32; 2]> = Vec::with_capacity(PALETTE);
    let mut indices = vec![0u8; texels.len().div_ceil(2)];
    // The previous texel's index: neighbours along a row often share their value.
    let mut last = usize::MAX;
    for (k, &t) in texels.iter().enumerate() {
        let v = pair_of(t);
        let kv = key(v);
        let index = if last != usize::MAX && keys[last] == kv {
            last
        } else {
            match keys[..palette.len()].iter().position(|&p| p == kv) {
                Some(index) => index,
                None if palette.len() < PALETTE => {
                    keys[palette.len()] = kv;
                    palette.push(v);
                    palette.len() - 1
                }
                None => {
                    return (
                        ExactKind::Raw,
                        texels.iter().map(|&t| pair_of(t)).collect(),
                        Vec::new(),
                    )
                }
            }
        };
        last = index;
        indices[k / 2] |= (index as u8) << (4 * (k & 1));
    }
    if palette.len() == 1 {
        (ExactKind::Constant, palette, Vec::new())
    } else {
        (ExactKind::Palette(0), palette, indices)
    }
}

/// The largest disk radius of a stored component pair (as `decode_normal` keeps it).
const MAX_DISK_RADIUS: f64 = 1.0 - 1e-6;

#[inline]
fn decode(block: &[f32; 4], q: [u32; 2]) -> [f32; 2] {
    [
        block[0] + q[0] as f32 * block[2],
        block[1] + q[1] as f32 * block[3],
    ]
}

impl NormalMap {
    /// Builds a lossless map ([`Precision::Exact`]) from already decoded texels, row-major
    /// from the top row.
    pub fn from_texels(
        width: usize,
        height: usize,
        texels: Vec<Texel>,
        addressing: Addressing,
    ) -> Result<Self, NormalMapError> {
        Self::from_texels_with(width, height, &texels, addressing, Precision::Exact)
    }

    /// Builds a map of `precision` from decoded texels, row-major from the top row (blocks
    /// encoded in parallel).
    pub fn from_texels_with(
        width: usize,
        height: usize,
        texels: &[Texel],
        addressing: Addressing,
        precision: Precision,
    ) -> Result<Self, NormalMapError> {
        check_size(width, height, texels.len())?;
        let mut builder = MapBuilder::new(width, height, precision);
        for rows in texels.chunks(BLOCK * width) {
            builder.push_rows(rows);
        }
        Ok(builder.finish(addressing))
    }

    /// Builds a lossless map from raw 3-D normals (decoded with [`decode_normal`]),
    /// row-major from the top row.
    pub fn from_normals(
        width: usize,
        height: usize,
        normals: &[[f32; 3]],
        addressing: Addressing,
    ) -> Result<Self, NormalMapError> {
        check_size(width, height, normals.len())?;
        let mut builder = MapBuilder::new(width, height, Precision::Exact);
        for rows in normals.chunks(BLOCK * width) {
            let texels: Vec<Texel> = rows.iter().map(|&n| decode_normal(n)).collect();
            builder.push_rows(&texels);
        }
        Ok(builder.finish(addressing))
    }

    /// Builds a lossless map from a function of the texel index `(i, j)` returning a 3-D
    /// normal.
    pub fn from_fn(
        width: usize,
        height: usize,
        addressing: Addressing,
        mut f: impl FnMut(usize, usize) -> [f32; 3],
    ) -> Result<Self, NormalMapError> {
        check_size(width, height, width * height)?;
        let mut builder = MapBuilder::new(width, height, Precision::Exact);
        let mut rows = Vec::with_capacity(BLOCK * width);
        for j0 in (0..height).step_by(BLOCK) {
            rows.clear();
            for j in j0..(j0 + BLOCK).min(height) {
                for i in 0..width {
                    rows.push(decode_normal(f(i, j)));
                }
            }
            builder.push_rows(&rows);
        }
        Ok(builder.finish(addressing))
    }

    /// The same texels stored at `precision` (a new map, with no derived structures; from a
    /// compact map, its decoded values), re-encoded a band at a time.
    pub fn with_precision(&self, precision: Precision) -> NormalMap {
        let mut builder = MapBuilder::new(self.width, self.height, precision);
        let mut rows = Vec::with_capacity(BLOCK * self.width);
        for j0 in (0..self.height).step_by(BLOCK) {
            rows.clear();
            for j in j0..(j0 + BLOCK).min(self.height) {
                rows.extend((0..self.width).map(|i| self.texel_at(i, j)));
            }
            builder.push_rows(&rows);
        }
        builder.finish(self.addressing)
    }

    /// How the texels are stored.
    pub fn precision(&self) -> Precision {
        match self.storage {
            Storage::Compact(_) => Precision::Compact,
            Storage::Exact(_) => Precision::Exact,
        }
    }

    /// Heap bytes of the texels.
    pub fn memory_bytes(&self) -> usize {
        match &self.storage {
            Storage::Compact(c) => c.blocks.len() * 16 + c.codes.len() * 4,
            Storage::Exact(e) => {
                e.blocks.len() * std::mem::size_of::<ExactBlock>()
                    + e.values.len() * 8
                    + e.indices.len()
            }
        }
    }

    /// The mean over valid texels of `tan²θ = |n_xy|² / n_z²` (0 with no valid texel):
    /// the squared RMS slope the smooth baselines and lobe widths use. Computed once per map
    /// (every texel, in parallel) and kept.
    pub fn mean_squared_slope(&self) -> f64 {
        *self.derived.mean_squared_slope.get_or_init(|| {
            use rayon::prelude::*;
            // Per band of a block's rows in parallel (decoded a block at a time), summed
            // row-major within a band and in band order (the same bits on any thread count).
            let bands: Vec<(f64, usize)> = (0..self.height.div_ceil(BLOCK))
                .into_par_iter()
                .map(|bj| {
                    let mut rows = vec![Texel::Invalid; BLOCK * self.width];
                    let mut block = [Texel::Invalid; BLOCK * BLOCK];
                    let mut h = 0;
                    for bi in 0..self.blocks_w {
                        let (bw, bh) = self.block_texels(bi, bj, &mut block);
                        for r in 0..bh {
                            rows[r * self.width + bi * BLOCK..][..bw]
                                .copy_from_slice(&block[r * BLOCK..][..bw]);
                        }
                        h = bh;
                    }
                    let (mut sum, mut n) = (0.0f64, 0usize);
                    for t in &rows[..h * self.width] {
                        if let Texel::Valid([s, t]) = *t {
                            let r2 = (s as f64).powi(2) + (t as f64).powi(2);
                            sum += r2 / (1.0 - r2).max(1e-12);
                            n += 1;
                        }
                    }
                    (sum, n)
                })
                .collect();
            let (sum, n) = bands.iter().fold((0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
            if n > 0 {
                sum / n as f64
            } else {
                0.0
            }
        })
    }

    /// How many derived structures are alive (held by some evaluator).
    pub fn derived_count(&self) -> usize {
        let list = self
            .derived
            .entries
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        list.iter().filter(|e| e.2.strong_count() > 0).count()
    }

    /// The structure of type `T` and key `key` derived from this map: the one already built
    /// if an evaluator still holds it, else `build()` (run without the registry's lock held,
    /// so it may derive other structures). Keeps a weak reference only: the structure lives
    /// as long as its users.
    pub fn derived<T: Any + Send + Sync>(
        self: &Arc<Self>,
        key: u64,
        build: impl FnOnce() -> T,
    ) -> Arc<T> {
        let find = |list: &mut Vec<(TypeId, u64, Weak<dyn Any + Send + Sync>)>| {
            list.retain(|e| e.2.strong_count() > 0);
            list.iter()
                .filter(|e| e.0 == TypeId::of::<T>() && e.1 == key)
                .find_map(|e| e.2.upgrade())
                .and_then(|a| a.downcast::<T>().ok())
        };
        let lock = || {
            self.derived
                .entries
                .lock()
                .unwrap_or_else(|e| e.into_inner())
        };
        if let Some(found) = find(&mut lock()) {
            return found;
        }
        let built = Arc::new(build());
        let mut list = lock();
        if let Some(found) = find(&mut list) {
            return found;
        }
        let weak: Weak<dyn Any + Send + Sync> =
            Arc::downgrade(&built) as Weak<dyn Any + Send + Sync>;
        list.push((TypeId::of::<T>(), key, weak));
        built
    }

    /// Width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The addressing mode.
    pub fn addressing(&self) -> Addressing {
        self.addressing
    }

    /// Returns the same map with another addressing mode.
    pub fn with_addressing(mut self, addressing: Addressing) -> Self {
        self.addressing = addressing;
        self
    }

    /// Number of ⊥ texels.
    pub fn invalid_count(&self) -> usize {
        self.invalid
    }

    /// All texels, row-major from the top row (decoded).
    pub fn texels(&self) -> impl ExactSizeIterator<Item = Texel> + '_ {
        (0..self.width * self.height).map(|k| self.texel_at(k % self.width, k / self.width))
    }

    /// The texel at integer index `(i, j)`, which may lie outside the map: it is wrapped or
    /// clamped by the addressing mode.
    #[inline]
    pub fn texel(&self, i: i64, j: i64) -> Texel {
        self.texel_at(self.column(i), self.row(j))
    }

    /// The in-map column of integer index `i` under the addressing mode.
    #[inline]
    pub fn column(&self, i: i64) -> usize {
        Self::address(i, self.width, self.addressing)
    }

    /// The in-map row of integer index `j` under the addressing mode.
    #[inline]
    pub fn row(&self, j: i64) -> usize {
        Self::address(j, self.height, self.addressing)
    }

    /// The texel at in-map column `i` and row `j` (from [`Self::column`], [`Self::row`]).
    #[inline]
    pub fn texel_at(&self, i: usize, j: usize) -> Texel {
        let (bi, bj) = (i / BLOCK, j / BLOCK);
        let v = match &self.storage {
            Storage::Compact(c) => {
                let code = c.codes[j * self.width + i];
                if code == INVALID_CODE {
                    return Texel::Invalid;
                }
                let block = &c.blocks[bj * self.blocks_w + bi];
                decode(block, [code & 0xFFFF, code >> 16])
            }
            Storage::Exact(e) => {
                let block = e.blocks[bj * self.blocks_w + bi];
                let w = (self.width - bi * BLOCK).min(BLOCK);
                let k = (j - bj * BLOCK) * w + (i - bi * BLOCK);
                match block.kind {
                    ExactKind::Raw => e.values[block.values + k],
                    ExactKind::Constant => e.values[block.values],
                    ExactKind::Palette(at) => {
                        let index = (e.indices[at + k / 2] >> (4 * (k & 1))) & 0xF;
                        e.values[block.values + usize::from(index)]
                    }
                }
            }
        };
        texel_of(v)
    }

    /// Storage blocks per row and per column (`⌈size / BLOCK⌉`).
    pub fn blocks(&self) -> (usize, usize) {
        (self.blocks_w, self.height.div_ceil(BLOCK))
    }

    /// The texels of storage block `(bi, bj)` (texels `[bi·BLOCK, (bi+1)·BLOCK) × [bj·BLOCK,
    /// (bj+1)·BLOCK)` clipped to the map), row-major into `out` with a row stride of
    /// [`BLOCK`]: returns the block's width and height. The same texels as
    /// [`Self::texel_at`], decoded a block at a time (for passes over the whole map).
    pub fn block_texels(
        &self,
        bi: usize,
        bj: usize,
        out: &mut [Texel; BLOCK * BLOCK],
    ) -> (usize, usize) {
        let (x0, y0) = (bi * BLOCK, bj * BLOCK);
        assert!(x0 < self.width && y0 < self.height, "block out of the map");
        let (w, h) = ((self.width - x0).min(BLOCK), (self.height - y0).min(BLOCK));
        let index = bj * self.blocks_w + bi;
        match &self.storage {
            Storage::Compact(c) => {
                let block = &c.blocks[index];
                for r in 0..h {
                    let codes = &c.codes[(y0 + r) * self.width + x0..][..w];
                    for (o, &code) in out[r * BLOCK..][..w].iter_mut().zip(codes) {
                        *o = if code == INVALID_CODE {
                            Texel::Invalid
                        } else {
                            Texel::Valid(decode(block, [code & 0xFFFF, code >> 16]))
                        };
                    }
                }
            }
            Storage::Exact(e) => {
                let block = e.blocks[index];
                for r in 0..h {
                    let row = &mut out[r * BLOCK..][..w];
                    match block.kind {
                        ExactKind::Raw => {
                            let values = &e.values[block.values + r * w..][..w];
                            for (o, &v) in row.iter_mut().zip(values) {
                                *o = texel_of(v);
                            }
                        }
                        ExactKind::Constant => row.fill(texel_of(e.values[block.values])),
                        ExactKind::Palette(at) => {
                            for (c, o) in row.iter_mut().enumerate() {
                                let k = r * w + c;
                                let i = (e.indices[at + k / 2] >> (4 * (k & 1))) & 0xF;
                                *o = texel_of(e.values[block.values + usize::from(i)]);
                            }
                        }
                    }
                }
            }
        }
        (w, h)
    }

    /// The quantisation step `[step_s, step_t]` of the compact block holding texel
    /// `(i, j)` (in-map indices); zero for a lossless map. A decoded component is within
    /// half of it (plus `f32` rounding) of the value given.
    pub fn quantisation_step(&self, i: usize, j: usize) -> [f32; 2] {
        match &self.storage {
            Storage::Compact(c) => {
                let b = &c.blocks[(j / BLOCK) * self.blocks_w + i / BLOCK];
                [b[2], b[3]]
            }
            Storage::Exact(_) => [0.0; 2],
        }
    }

    #[inline]
    fn address(i: i64, n: usize, addressing: Addressing) -> usize {
        let n = n as i64;
        (match addressing {
            // Most lookups are inside the map: skip the division there.
            Addressing::Wrap if (0..n).contains(&i) => i,
            Addressing::Wrap => i.rem_euclid(n),
            Addressing::Clamp => i.clamp(0, n - 1),
        }) as usize
    }
}

fn check_size(width: usize, height: usize, got: usize) -> Result<(), NormalMapError> {
    if width == 0 || height == 0 {
        return Err(NormalMapError::Empty { width, height });
    }
    let expected = width
        .checked_mul(height)
        .ok_or(NormalMapError::SizeMismatch {
            expected: usize::MAX,
            got,
        })?;
    if got != expected {
        return Err(NormalMapError::SizeMismatch { expected, got });
    }
    Ok(())
}

/// The texels of block `b` of a band of `rows ≤ BLOCK` rows (`band` row-major, `width`
/// wide), row-major within the block, into `out`; returns how many.
fn gather_block(
    band: &[Texel],
    width: usize,
    rows: usize,
    b: usize,
    out: &mut [Texel; BLOCK * BLOCK],
) -> usize {
    let (i0, i1) = (b * BLOCK, ((b + 1) * BLOCK).min(width));
    for (dst, r) in out.chunks_mut(i1 - i0).zip(0..rows) {
        dst.copy_from_slice(&band[r * width + i0..r * width + i1]);
    }
    rows * (i1 - i0)
}

/// Copies block `b`'s codes (row-major within the block) into a band's row-major codes.
fn scatter_block(band: &mut [u32], width: usize, rows: usize, b: usize, codes: &[u32]) {
    let (i0, i1) = (b * BLOCK, ((b + 1) * BLOCK).min(width));
    for r in 0..rows {
        band[r * width + i0..r * width + i1]
            .copy_from_slice(&codes[r * (i1 - i0)..(r + 1) * (i1 - i0)]);
    }
}

/// Encodes one band of `rows ≤ BLOCK` whole rows (blocks in parallel).
fn encode_band(band: &[Texel], width: usize, precision: Precision) -> Storage {
    use rayon::prelude::*;
    let rows = band.len() / width;
    let blocks = 0..width.div_ceil(BLOCK);
    match precision {
        Precision::Compact => {
            let per_block: Vec<([f32; 4], Vec<u32>)> = blocks
                .into_par_iter()
                .map(|b| {
                    let mut texels = [Texel::Invalid; BLOCK * BLOCK];
                    let n = gather_block(band, width, rows, b, &mut texels);
                    let mut codes = vec![0u32; n];
                    (quantise_block(&texels[..n], &mut codes), codes)
                })
                .collect();
            let mut out = CompactTexels {
                blocks: Vec::with_capacity(per_block.len()),
                codes: vec![0u32; band.len()],
            };
            for (b, (block, codes)) in per_block.into_iter().enumerate() {
                out.blocks.push(block);
                scatter_block(&mut out.codes, width, rows, b, &codes);
            }
            Storage::Compact(out)
        }
        Precision::Exact => {
            let per_block: Vec<(ExactKind, Vec<[f32; 2]>, Vec<u8>)> = blocks
                .into_par_iter()
                .map(|b| {
                    let mut texels = [Texel::Invalid; BLOCK * BLOCK];
                    let n = gather_block(band, width, rows, b, &mut texels);
                    pack_block(&texels[..n])
                })
                .collect();
            let mut out = ExactTexels::default();
            for (kind, values, indices) in per_block {
                out.blocks.push(ExactBlock {
                    values: out.values.len(),
                    kind: match kind {
                        ExactKind::Palette(_) => ExactKind::Palette(out.indices.len()),
                        k => k,
                    },
                });
                out.values.extend_from_slice(&values);
                out.indices.extend_from_slice(&indices);
            }
            Storage::Exact(out)
        }
    }
}

/// Rows of texels encoded on the calling thread, so that bands can be encoded in parallel
/// and appended in order ([`MapBuilder::push_encoded`]).
pub struct EncodedRows {
    width: usize,
    storage: Storage,
    invalid: usize,
}

impl EncodedRows {
    /// Encodes whole rows (`texels.len()` a multiple of `width`, `width ≥ 1`) at
    /// `precision`, a band of [`BLOCK`] rows at a time.
    pub fn encode(width: usize, texels: &[Texel], precision: Precision) -> Self {
        let invalid = texels
            .iter()
            .filter(|t| matches!(t, Texel::Invalid))
            .count();
        let mut storage = Storage::empty(precision);
        for band in texels.chunks(BLOCK * width) {
            storage.append(encode_band(band, width, precision));
        }
        EncodedRows {
            width,
            storage,
            invalid,
        }
    }
}

/// Builds a map from rows of decoded texels, a band of [`BLOCK`] rows at a time (a loader
/// never holds more than one band of decoded texels).
pub struct MapBuilder {
    width: usize,
    height: usize,
    precision: Precision,
    storage: Storage,
    invalid: usize,
    /// Rows received but not yet encoded (less than a band).
    pending: Vec<Texel>,
}

impl MapBuilder {
    /// A builder for a `width × height` map (both ≥ 1) stored at `precision`.
    pub fn new(width: usize, height: usize, precision: Precision) -> Self {
        MapBuilder {
            width,
            height,
            precision,
            storage: Storage::reserved(precision, width, height),
            invalid: 0,
            pending: Vec::with_capacity(BLOCK * width),
        }
    }

    /// Appends whole rows (`texels.len()` a multiple of the width).
    pub fn push_rows(&mut self, texels: &[Texel]) {
        let band = BLOCK * self.width;
        let mut rest = texels;
        while !rest.is_empty() {
            let take = (band - self.pending.len()).min(rest.len());
            self.pending.extend_from_slice(&rest[..take]);
            rest = &rest[take..];
            if self.pending.len() == band {
                self.flush();
            }
        }
    }

    /// Appends rows already encoded by [`EncodedRows::encode`] at this builder's precision:
    /// whole bands of [`BLOCK`] rows, except the map's last band; no rows may be pending
    /// from [`Self::push_rows`].
    pub fn push_encoded(&mut self, rows: EncodedRows) {
        assert!(
            self.pending.is_empty()
                && rows.width == self.width
                && Storage::empty(self.precision).same_kind(&rows.storage),
            "encoded rows follow whole bands of the same width and precision"
        );
        self.invalid += rows.invalid;
        self.storage.append(rows.storage);
    }

    /// Encodes the pending band.
    fn flush(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let rows = EncodedRows::encode(self.width, &self.pending, self.precision);
        self.invalid += rows.invalid;
        self.storage.append(rows.storage);
        self.pending.clear();
    }

    /// The map (every row must have been pushed).
    pub fn finish(mut self, addressing: Addressing) -> NormalMap {
        self.flush();
        self.storage.shrink();
        NormalMap {
            width: self.width,
            height: self.height,
            blocks_w: self.width.div_ceil(BLOCK),
            storage: self.storage,
            addressing,
            invalid: self.invalid,
            derived: Derived::default(),
        }
    }
}
