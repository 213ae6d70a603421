//! The prefiltered pyramid: the interpolant's triangles merged, per node of a pyramid over the
//! mesh cells, into Gaussian lobes in position × normal, so a footprint of many texels sums a
//! bounded number of lobes at the level matching its size instead of its triangles.
//!
//! **Lobes.** Each valid triangle (docs/design.md §2.3) is an affine map from a triangle in texel
//! space to normals, so its joint `(x, n)` distribution (uniform over the triangle) has the
//! closed-form moments `E[z] = Σzᵢ/3`, `E[zzᵀ] = (Σ zᵢzᵢᵀ + S Sᵀ)/12` with `S = Σzᵢ`. A
//! triangle's *class* is the smallest `j ≥ 0` with its normal box at most `w·2^j` wide, and
//! its *bin* the cell of its mean normal on the grid of spacing `w·2^j`. A node's lobe is the
//! union of the node's triangles of one (class, bin): its mass (texels²), the mean and
//! covariance of `(x, n)` (4-D, position–normal cross terms included) and the box of its
//! normals (its support, at most `3·w·2^j` wide). Children's lobes of equal key merge exactly
//! into the parent's (raw moments add), so every level is the same distribution, grouped
//! more coarsely in position.
//!
//! **Flat cells.** A cell whose vertex normals all lie in a box at most `w/8` wide is one
//! element: the unit square with the normal field linearised from its corners (error in the
//! normal moments below `(w/8)²`, a thousandth of `σr²` at the default bin width).
//!
//! **Layout.** Levels hold nodes of `2^l × 2^l` cells, `l` from [`FIRST_LEVEL`] to
//! [`LAST_LEVEL`]. Up to 32 cells, nodes are grouped in super-tiles of [`SUPER`] cells (a
//! node never straddles two), each built from its triangles; a coarser node is built from
//! its four children, their lobes of equal key merged (raw moments add, from the children's
//! stored lobes), so a query of any size reads about as many nodes and a build covers little
//! more than the nodes it is asked for. The cells are a wrap map's `W × H` from cell 0
//! (periodic) or a clamp map's `(W + 1)²` from cell −1 (the map and its half-texel border;
//! clamp's stretched outer ring is not covered, so footprints reaching it are answered by
//! the triangle methods). In a node the lobes are sorted by key and cut into groups of
//! [`GROUP`] with the union of their supports, so a query prunes by normal inside a node.
//!
//! **Split triangles.** A triangle whose normals span more than `2w` is integrated as `m²`
//! sub-triangles, `m = ⌈width / 2w⌉`, so every element is at most `2w` wide; a cell whose
//! vertex normals span at most `2w` is one element (the sum of its triangles' moments). The
//! sub-triangles of one split share the parent's central covariance over `m²` and differ
//! only in their means, which lie on a lattice: a pass makes only those whose mean lies in
//! its blocks (per lattice row, the span crossing the blocks' box), so a split costs what
//! the queried normals hold of it. Triangles wider than [`MAX_SPLIT`] splits (`256w`: at the
//! default bin width, normals more than 256 σr apart on one triangle) are *wide*: split into
//! 4 × 4 only, whose lobes are wider than `2w`.
//!
//! **Normal blocks.** Narrow elements (at most `2w` wide) are kept by the *block* of their
//! mean normal, a square of [`BLOCK_BINS`] class-0 bins; their supports lie within `2w` of
//! the block. Wide elements are kept per super-tile, whatever their normals. A query whose
//! normal box is `[s_lo, s_hi]` thus reads the super-tile's wide lobes and the blocks
//! within `2w` of its box: a few of the many a rough map's normals cover. Lobes do not
//! depend on which blocks were built together, and a query sums the blocks in a fixed
//! order, so answers do not depend on the order queries come in.
//!
//! **Lazy and bounded.** A super-tile's wide lobes are built on its first touch, from the
//! cells whose box in the position–normal index ([`NormalIndex`], `exact`'s) is wider than
//! `256w`; the blocks a query lacks are built then in one pass over the cells the index finds
//! for them (so a build follows the normals queries ask for, not the super-tile's area).
//! Each pass computes its cells' vertices and triangles once at nodes of 4 cells and merges
//! them up to the super-tile; coarse nodes are built per normal block on first touch, after
//! their children (the same blocks). A pass costs about 3–10 µs per cell it visits on one
//! core where the triangles are narrow against `w`, and up to ten times that where they span hundreds of
//! bins (the elements are then that many more). What every pyramid keeps is bounded by
//! [`set_prefilter_memory_budget`] (default [`DEFAULT_PREFILTER_BUDGET`]); beyond it a query
//! that needs something not built is answered by the triangle methods.

use crate::ndf::map::budget::MemoryBudget;
use crate::ndf::map::index::{CellGrid, NormalIndex, ReachBox, TexelBoxTest};
use crate::ndf::mesh::CellVertices;
use crate::ndf::normal_map::Addressing;
use glam::DVec2;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::{Arc, Mutex, RwLock};

/// Bytes of super-tiles every pyramid in the process may keep
/// ([`set_prefilter_memory_budget`]) and keeps.
static BUDGET: MemoryBudget = MemoryBudget::new(DEFAULT_PREFILTER_BUDGET);

/// The default budget of [`set_prefilter_memory_budget`]: 512 MiB.
pub const DEFAULT_PREFILTER_BUDGET: usize = 512 << 20;

/// Bounds the bytes of prefiltered super-tiles the whole process keeps (every map, every
/// material). Once they are spent, no further super-tile is built and footprints that
/// would read one are answered by the triangle methods (the same answers within the
/// tolerance, at their cost). Kept super-tiles stay.
pub fn set_prefilter_memory_budget(bytes: usize) {
    BUDGET.set_limit(bytes);
}

/// Bytes of prefiltered super-tiles kept by every live pyramid in the process.
pub fn prefilter_memory_kept() -> usize {
    BUDGET.kept()
}

/// Cells per super-tile side: the largest node built from triangles, and the unit a build
/// pass covers.
pub const SUPER: usize = 32;
/// The level of a super-tile's node: `2^5 = 32` cells per side.
const SUPER_LEVEL: u32 = 5;
/// The finest level built: nodes of `2^2 = 4` cells per side.
const BUILD_LEVEL: u32 = 2;
/// The finest level kept: nodes of `2^4 = 16` cells per side (finer ones hold nearly a lobe
/// per triangle and would cost more memory than the triangles save time).
pub const FIRST_LEVEL: u32 = 4;
/// The coarsest level: nodes of `2^14 = 16384` cells. Levels above [`SUPER_LEVEL`] merge
/// their four children's lobes.
pub const LAST_LEVEL: u32 = 14;
/// Lobes per pruning group inside a node.
pub const GROUP: usize = 8;
/// Class-0 bins per side of a normal block: a super-tile's lobes are built per block of
/// normals, on the first query whose normals reach it.
pub const BLOCK_BINS: usize = 8;
/// A triangle whose normals span more than this many class-0 bins is split.
const SPLIT_WIDTH: f64 = 2.0;
/// Most sub-triangles per side of a split triangle whose elements are narrow (so triangles
/// up to `2·MAX_SPLIT` bins wide are split narrow).
const MAX_SPLIT: usize = 128;
/// Most sub-triangles per side of a triangle too wide to split narrow (its lobes are kept per
/// super-tile).
const WIDE_SPLIT: usize = 4;

/// One lobe: a Gaussian in position × normal with the moments of the triangles it merges.
/// Positions in texels (copy 0 of a wrap map), normals in disk units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lobe {
    /// Area of its triangles, texels².
    pub mass: f32,
    /// Mean position.
    pub pos: [f32; 2],
    /// Position covariance `[xx, xy, yy]`.
    pub pos_cov: [f32; 3],
    /// Mean normal.
    pub normal: [f32; 2],
    /// Normal covariance `[ss, st, tt]`.
    pub normal_cov: [f32; 3],
    /// Cross covariance `cov(n, x)`: `[s·x, s·y, t·x, t·y]`.
    pub cross: [f32; 4],
    /// Box of its normals `[s_lo, t_lo, s_hi, t_hi]`.
    pub support: [f32; 4],
}

/// One level of one super-tile: nodes row-major.
#[derive(Debug, Default)]
struct Level {
    /// Nodes per row.
    width: usize,
    /// Lobes of node `i`: `lobes[lobe_start[i]..lobe_start[i + 1]]`.
    lobe_start: Vec<u32>,
    /// Groups of node `i`: `groups[group_start[i]..group_start[i + 1]]`, group `g` of a node
    /// holding its lobes `GROUP·g ..`.
    group_start: Vec<u32>,
    /// Union of a group's supports.
    groups: Vec<[f32; 4]>,
    /// Union of a node's supports.
    node_box: Vec<[f32; 4]>,
    lobes: Vec<Lobe>,
}

/// All kept levels of one piece of a super-tile or coarse node: its wide lobes, or one
/// normal block's.
#[derive(Debug)]
struct Piece {
    /// A super-tile's levels `FIRST_LEVEL..=SUPER_LEVEL`; a coarse node's own level alone.
    levels: Vec<Level>,
    /// The keys of the lobes of its last level (one node), in their order: what a parent
    /// merges by.
    top_keys: Vec<u64>,
}

/// A super-tile's (or a coarse node's) state: its wide lobes and the normal blocks built so
/// far.
#[derive(Debug, Default)]
struct SuperState {
    /// The lobes of its triangles too wide to split narrow (built on first touch).
    wide: Option<Piece>,
    /// The narrow lobes of each normal block built that holds any.
    pieces: Vec<Piece>,
    /// Normal block → index into `pieces` of its lobes ([`EMPTY_BLOCK`] for none).
    block_piece: BlockMap,
}

impl SuperState {
    fn bytes(&self) -> usize {
        self.wide.as_ref().map_or(0, Piece::bytes)
            + self.pieces.iter().map(Piece::bytes).sum::<usize>()
            + self.block_piece.capacity() * BLOCK_ENTRY_BYTES
    }
}

/// One super-tile or coarse node: its state, and a lock serialising its builds (a coarse
/// node's build takes its children's, never the other way round).
#[derive(Debug, Default)]
struct SuperSlot {
    state: RwLock<SuperState>,
    build: Mutex<()>,
}

/// A super-tile's map from normal block ([`block_key`]) to piece index.
type BlockMap = HashMap<u64, u32, BuildHasherDefault<BlockHasher>>;

/// A normal block's key in a [`BlockMap`]: its two indices packed.
fn block_key(b: [i32; 2]) -> u64 {
    (u64::from(b[0] as u32) << 32) | u64::from(b[1] as u32)
}

/// Hashes block keys with one multiply and a fold (queries look blocks up per node they
/// read; the keys are small integers, not chosen by anyone).
#[derive(Clone, Copy, Debug, Default)]
struct BlockHasher(u64);

impl Hasher for BlockHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u64(&mut self, v: u64) {
        let h = (self.0 ^ v).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 32);
    }
}

/// The piece index of a block without lobes.
const EMPTY_BLOCK: u32 = u32::MAX;

/// Bytes of one entry of a super-tile's block map.
const BLOCK_ENTRY_BYTES: usize = 16;

impl Piece {
    fn bytes(&self) -> usize {
        self.top_keys.capacity() * 8
            + self
                .levels
                .iter()
                .map(|l| {
                    l.lobes.capacity() * std::mem::size_of::<Lobe>()
                        + (l.groups.capacity() + l.node_box.capacity()) * 16
                        + (l.lobe_start.capacity() + l.group_start.capacity()) * 4
                })
                .sum::<usize>()
    }
}

impl Drop for PrefilteredPyramid {
    /// Returns its super-tiles' bytes to the budget.
    fn drop(&mut self) {
        BUDGET.release(self.memory_bytes());
    }
}

/// One node's lobes as a query reads them.
#[derive(Clone, Copy, Debug)]
pub struct NodeLobes<'a> {
    /// Union of the lobes' supports.
    pub bounds: [f32; 4],
    /// Union of each group's supports (group `g`: `lobes[GROUP·g ..]`).
    pub groups: &'a [[f32; 4]],
    /// The lobes.
    pub lobes: &'a [Lobe],
}

/// The prefiltered pyramid of one mesh at one bin width (see the module docs).
#[derive(Debug)]
pub struct PrefilteredPyramid {
    /// The map's position–normal index (the passes find their cells with it).
    index: Arc<NormalIndex>,
    /// Bin width `w` of class 0, disk units.
    bin: f64,
    /// First cell per axis.
    origin: [i64; 2],
    /// Cells per axis.
    cells: [usize; 2],
    /// Super-tiles per row.
    supers_x: usize,
    supers: Vec<SuperSlot>,
    /// Per level above [`SUPER_LEVEL`] (from the lowest), its nodes row-major.
    coarse: Vec<Vec<SuperSlot>>,
}

/// Raw moments of a set of elements, relative to the super-tile origin.
#[derive(Clone, Copy, Debug)]
struct Moments {
    key: u64,
    mass: f64,
    /// `Σ m·E[z]`, `z = (x, y, s, t)`.
    first: [f64; 4],
    /// `Σ m·E[zᵢ zⱼ]`, upper triangle row-major (00 01 02 03 11 12 13 22 23 33).
    second: [f64; 10],
    support: [f32; 4],
}

/// Index of `(i, j)`, `i ≤ j`, in [`Moments::second`].
const fn upper(i: usize, j: usize) -> usize {
    const START: [usize; 4] = [0, 4, 7, 9];
    START[i] + j - i
}

impl Moments {
    fn merge(&mut self, o: &Moments) {
        self.mass += o.mass;
        for (a, b) in self.first.iter_mut().zip(o.first) {
            *a += b;
        }
        for (a, b) in self.second.iter_mut().zip(o.second) {
            *a += b;
        }
        self.support = [
            self.support[0].min(o.support[0]),
            self.support[1].min(o.support[1]),
            self.support[2].max(o.support[2]),
            self.support[3].max(o.support[3]),
        ];
    }

    /// The raw moments of `lobe` (of key `key`), positions relative to `origin` (texels).
    fn of_lobe(lobe: &Lobe, key: u64, origin: DVec2) -> Moments {
        let m = f64::from(lobe.mass);
        let mean = [
            f64::from(lobe.pos[0]) - origin.x,
            f64::from(lobe.pos[1]) - origin.y,
            f64::from(lobe.normal[0]),
            f64::from(lobe.normal[1]),
        ];
        let (p, n, x) = (lobe.pos_cov, lobe.normal_cov, lobe.cross);
        // Covariances in `upper` order: xx xy xs xt yy ys yt ss st tt.
        let cov = [p[0], p[1], x[0], x[2], p[2], x[1], x[3], n[0], n[1], n[2]];
        let mut second = [0.0; 10];
        for i in 0..4 {
            for j in i..4 {
                second[upper(i, j)] = m * (f64::from(cov[upper(i, j)]) + mean[i] * mean[j]);
            }
        }
        Moments {
            key,
            mass: m,
            first: mean.map(|v| m * v),
            second,
            support: lobe.support,
        }
    }

    /// The lobe, positions moved by `offset` (the super-tile origin in texels).
    fn lobe(&self, offset: DVec2) -> Lobe {
        let m = self.mass;
        let mean = self.first.map(|v| v / m);
        let cov = |i: usize, j: usize| (self.second[upper(i, j)] / m - mean[i] * mean[j]) as f32;
        Lobe {
            mass: m as f32,
            pos: [(mean[0] + offset.x) as f32, (mean[1] + offset.y) as f32],
            pos_cov: [cov(0, 0).max(0.0), cov(0, 1), cov(1, 1).max(0.0)],
            normal: [mean[2] as f32, mean[3] as f32],
            normal_cov: [cov(2, 2).max(0.0), cov(2, 3), cov(3, 3).max(0.0)],
            cross: [cov(0, 2), cov(1, 2), cov(0, 3), cov(1, 3)],
            support: self.support,
        }
    }
}

/// Merges elements of equal key (open addressing over the keys; reused across nodes).
#[derive(Default)]
struct Accumulator {
    /// Index into `items` per slot, `u32::MAX` when empty; a power of two long.
    slots: Vec<u32>,
    items: Vec<Moments>,
}

impl Accumulator {
    fn add(&mut self, m: &Moments) {
        if 2 * (self.items.len() + 1) > self.slots.len() {
            self.grow();
        }
        let mask = self.slots.len() - 1;
        let mut i = (m.key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as usize & mask;
        loop {
            match self.slots[i] {
                u32::MAX => {
                    self.slots[i] = self.items.len() as u32;
                    self.items.push(*m);
                    return;
                }
                j if self.items[j as usize].key == m.key => {
                    self.items[j as usize].merge(m);
                    return;
                }
                _ => i = (i + 1) & mask,
            }
        }
    }

    fn grow(&mut self) {
        let n = (self.slots.len() * 2).max(64);
        self.slots.clear();
        self.slots.resize(n, u32::MAX);
        let mask = n - 1;
        for (j, m) in self.items.iter().enumerate() {
            let mut i = (m.key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as usize & mask;
            while self.slots[i] != u32::MAX {
                i = (i + 1) & mask;
            }
            self.slots[i] = j as u32;
        }
    }

    /// The merged elements sorted by key; the accumulator is left empty.
    fn take(&mut self) -> Vec<Moments> {
        self.slots.fill(u32::MAX);
        let mut out = std::mem::take(&mut self.items);
        out.sort_unstable_by_key(|m| m.key);
        self.items = Vec::with_capacity(out.len());
        out
    }
}

impl PrefilteredPyramid {
    /// The (empty, lazily built) pyramid of `index`'s mesh with class-0 bin width `bin`
    /// (disk units, in `[2⁻²⁴, 1]`).
    pub fn new(index: Arc<NormalIndex>, bin: f64) -> Self {
        let grid = CellGrid::of(index.mesh().map());
        let (origin, cells) = match grid.addressing {
            Addressing::Wrap => (grid.origin, grid.cells),
            Addressing::Clamp => (
                [grid.origin[0] + 1, grid.origin[1] + 1],
                [grid.cells[0] - 2, grid.cells[1] - 2],
            ),
        };
        let supers_x = cells[0].div_ceil(SUPER);
        let supers_y = cells[1].div_ceil(SUPER);
        let slots = |n: usize| (0..n).map(|_| SuperSlot::default()).collect();
        PrefilteredPyramid {
            index,
            bin: bin.clamp(2f64.powi(-24), 1.0),
            origin,
            cells,
            supers_x,
            supers: slots(supers_x * supers_y),
            coarse: (SUPER_LEVEL + 1..=LAST_LEVEL)
                .map(|level| {
                    let h = 1usize << level;
                    slots(cells[0].div_ceil(h) * cells[1].div_ceil(h))
                })
                .collect(),
        }
    }

    /// Texel-space box `[lo, hi]` the covered cells span (copy 0).
    pub fn extent(&self) -> (DVec2, DVec2) {
        let lo = DVec2::new(self.origin[0] as f64, self.origin[1] as f64) + 0.5;
        (
            lo,
            lo + DVec2::new(self.cells[0] as f64, self.cells[1] as f64),
        )
    }

    /// Nodes per axis at `level`.
    pub fn nodes(&self, level: u32) -> [usize; 2] {
        let h = 1usize << level;
        [self.cells[0].div_ceil(h), self.cells[1].div_ceil(h)]
    }

    /// Texel box `[lo, hi]` of node `(i, j)` at `level` (copy 0).
    pub fn node_box(&self, level: u32, i: usize, j: usize) -> (DVec2, DVec2) {
        let h = 1usize << level;
        let (lo, hi) = self.extent();
        let a = lo + DVec2::new((i * h) as f64, (j * h) as f64);
        (a, (a + DVec2::splat(h as f64)).min(hi))
    }

    /// Bytes of the super-tiles' and coarse nodes' lobes built so far.
    pub fn memory_bytes(&self) -> usize {
        self.supers
            .iter()
            .chain(self.coarse.iter().flatten())
            .map(|s| s.state.read().unwrap_or_else(|e| e.into_inner()).bytes())
            .sum()
    }

    /// Side of a normal block, disk units.
    fn block_side(&self) -> f64 {
        self.bin * BLOCK_BINS as f64
    }

    /// Calls `visit` with the lobes of node `(i, j)` at `level` (`FIRST_LEVEL..=LAST_LEVEL`,
    /// indices within [`Self::nodes`]) that may have a support meeting the normal box
    /// `[s_lo, s_hi]`: its wide lobes and those of every normal block within the split width
    /// of the box, building what is missing on first touch (a super-tile's wide lobes and
    /// blocks in one pass; a coarse node's from its children's). `None` when something is
    /// missing and the process's budget ([`set_prefilter_memory_budget`]) is spent.
    pub fn node_lobes(
        &self,
        level: u32,
        i: usize,
        j: usize,
        s_lo: DVec2,
        s_hi: DVec2,
        mut visit: impl FnMut(NodeLobes<'_>),
    ) -> Option<()> {
        let blocks = self.blocks_for(s_lo, s_hi);
        let (slot, index) = self.slot(level, i, j);
        // A super-tile holds its levels from the first kept one; a coarse node its own.
        let (l, per) = if level <= SUPER_LEVEL {
            ((level - FIRST_LEVEL) as usize, SUPER >> level)
        } else {
            (0, 1)
        };
        let mut visit_node = |st: &Piece| {
            let lv = &st.levels[l];
            let k = (j % per) * lv.width + i % per;
            let (a, b) = (lv.lobe_start[k] as usize, lv.lobe_start[k + 1] as usize);
            if a < b {
                let (ga, gb) = (lv.group_start[k] as usize, lv.group_start[k + 1] as usize);
                visit(NodeLobes {
                    bounds: lv.node_box[k],
                    groups: &lv.groups[ga..gb],
                    lobes: &lv.lobes[a..b],
                });
            }
        };
        for attempt in 0..2 {
            {
                let state = slot.state.read().unwrap_or_else(|e| e.into_inner());
                if state.has(&blocks) {
                    if let Some(wide) = &state.wide {
                        visit_node(wide);
                    }
                    for piece in state.pieces_in(&blocks) {
                        visit_node(piece);
                    }
                    return Some(());
                }
            }
            if attempt == 1 || !BUDGET.has_room() {
                return None;
            }
            self.build(level, i, j, index, slot, &blocks)?;
        }
        None
    }

    /// Builds what node `(i, j)` of `level` (in `slot`, super-tile `index` at or below
    /// [`SUPER_LEVEL`]) lacks for `blocks`.
    fn build(
        &self,
        level: u32,
        i: usize,
        j: usize,
        index: usize,
        slot: &SuperSlot,
        blocks: &BlockRange,
    ) -> Option<()> {
        if level <= SUPER_LEVEL {
            self.build_missing(index, slot, blocks);
            Some(())
        } else {
            self.build_coarse(level, i, j, slot, blocks)
        }
    }

    /// The slot holding node `(i, j)` of `level`: its super-tile's, or its own above
    /// [`SUPER_LEVEL`]; and the super-tile's index.
    fn slot(&self, level: u32, i: usize, j: usize) -> (&SuperSlot, usize) {
        if level <= SUPER_LEVEL {
            let per = SUPER >> level;
            let index = (j / per) * self.supers_x + i / per;
            (&self.supers[index], index)
        } else {
            let [nx, _] = self.nodes(level);
            let index = j * nx + i;
            (
                &self.coarse[(level - SUPER_LEVEL - 1) as usize][index],
                index,
            )
        }
    }

    /// The slot of node `(i, j)` of `level` with its wide lobes and every block of `blocks`
    /// built (building them now if missing); `None` when something is missing and the
    /// budget is spent. Kept parts are never dropped, so they stay built.
    fn ensure(&self, level: u32, i: usize, j: usize, blocks: &BlockRange) -> Option<&SuperSlot> {
        let (slot, index) = self.slot(level, i, j);
        for attempt in 0..2 {
            if slot
                .state
                .read()
                .unwrap_or_else(|e| e.into_inner())
                .has(blocks)
            {
                return Some(slot);
            }
            if attempt == 1 || !BUDGET.has_room() {
                return None;
            }
            self.build(level, i, j, index, slot, blocks)?;
        }
        None
    }

    /// Builds what coarse node `(i, j)` of `level` lacks for `blocks`, by merging the lobes
    /// of equal key of its (up to four) children at `level − 1`, themselves built first.
    /// `None` when a child cannot be built within the budget.
    fn build_coarse(
        &self,
        level: u32,
        i: usize,
        j: usize,
        slot: &SuperSlot,
        blocks: &BlockRange,
    ) -> Option<()> {
        let _build = slot.build.lock().unwrap_or_else(|e| e.into_inner());
        let (has_wide, missing) = slot
            .state
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .missing(blocks);
        if has_wide && missing.is_empty() {
            return Some(());
        }
        let child = level - 1;
        let [cx, cy] = self.nodes(child);
        let mut children = Vec::with_capacity(4);
        for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (ci, cj) = (2 * i + di, 2 * j + dj);
            if ci < cx && cj < cy {
                children.push(self.ensure(child, ci, cj, blocks)?);
            }
        }
        let states: Vec<_> = children
            .iter()
            .map(|c| c.state.read().unwrap_or_else(|e| e.into_inner()))
            .collect();
        let origin = self.node_box(level, i, j).0;
        let mut acc = Accumulator::default();
        // The merged piece of what `pick` selects in each child.
        let mut merge = |pick: &dyn Fn(&SuperState) -> Option<&Piece>| {
            for piece in states.iter().filter_map(|st| pick(st)) {
                let top = piece.levels.last().expect("a piece has a level");
                for (lobe, &key) in top.lobes.iter().zip(&piece.top_keys) {
                    acc.add(&Moments::of_lobe(lobe, key, origin));
                }
            }
            let merged = acc.take();
            let mut level = LevelBuilder::new(1);
            for m in &merged {
                level.push(m, origin);
            }
            level.close_node();
            Piece {
                levels: vec![level.finish()],
                top_keys: merged.iter().map(|m| m.key).collect(),
            }
        };
        let wide = (!has_wide).then(|| merge(&|st| st.wide.as_ref()));
        let pieces: Vec<([i32; 2], Piece)> = missing
            .into_iter()
            .map(|b| {
                let piece = merge(&|st| match st.block_piece.get(&block_key(b)) {
                    Some(&p) if p != EMPTY_BLOCK => Some(&st.pieces[p as usize]),
                    _ => None,
                });
                (b, piece)
            })
            .collect();
        drop(states);
        let mut state = slot.state.write().unwrap_or_else(|e| e.into_inner());
        let before = state.bytes();
        if let Some(wide) = wide {
            state.wide = Some(wide);
        }
        state.insert_blocks(pieces);
        BUDGET.take(state.bytes() - before);
        Some(())
    }

    /// The normal blocks whose lobes may meet the box `[s_lo, s_hi]`: a narrow lobe's mean
    /// lies in its block and its support within the split width of its mean.
    fn blocks_for(&self, s_lo: DVec2, s_hi: DVec2) -> BlockRange {
        let side = self.block_side();
        let margin = SPLIT_WIDTH * self.bin * (1.0 + 1e-6);
        // Normals lie in the unit disk: blocks beyond it are empty.
        let top = (1.0 / side).floor();
        let index = |v: f64| (v / side).floor().clamp(-top - 1.0, top) as i32;
        let lo = [index(s_lo.x - margin), index(s_lo.y - margin)];
        let hi = [index(s_hi.x + margin), index(s_hi.y + margin)];
        BlockRange { lo, hi }
    }

    /// Builds what super-tile `index` lacks for `blocks`: its first-touch state, then every
    /// missing block of the range in one pass over its cells.
    fn build_missing(&self, index: usize, slot: &SuperSlot, blocks: &BlockRange) {
        let _build = slot.build.lock().unwrap_or_else(|e| e.into_inner());
        let (has_header, missing) = slot
            .state
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .missing(blocks);
        if !has_header {
            let wide = self.build_wide(index);
            let mut state = slot.state.write().unwrap_or_else(|e| e.into_inner());
            let before = state.bytes();
            state.wide = Some(wide);
            BUDGET.take(state.bytes() - before);
        }
        if missing.is_empty() {
            return;
        }
        let set = BlockSet::new(&missing, self.block_side());
        let (c0, span) = self.super_cells(index);
        let mut cells = Vec::new();
        let rect = CellRect::of(c0, span);
        let (lo, hi) = (
            DVec2::new(set.bounds[0], set.bounds[1]),
            DVec2::new(set.bounds[2], set.bounds[3]),
        );
        self.index
            .visit(DVec2::ZERO, &rect, &ReachBox::constant(lo, hi), |ci, cj| {
                cells.push([ci, cj])
            });
        let pieces = self.build_pass(index, Route::Blocks(&set), cells);
        let mut state = slot.state.write().unwrap_or_else(|e| e.into_inner());
        let before = state.bytes();
        state.insert_blocks(missing.into_iter().zip(pieces));
        BUDGET.take(state.bytes() - before);
    }

    /// The first cell and the cell span of super-tile `index`.
    fn super_cells(&self, index: usize) -> ([i64; 2], [usize; 2]) {
        let (sx, sy) = (index % self.supers_x, index / self.supers_x);
        let c0 = [
            self.origin[0] + (sx * SUPER) as i64,
            self.origin[1] + (sy * SUPER) as i64,
        ];
        let span = [
            (self.cells[0] - sx * SUPER).min(SUPER),
            (self.cells[1] - sy * SUPER).min(SUPER),
        ];
        (c0, span)
    }

    /// The wide lobes of super-tile `index`: the elements of its triangles too wide to
    /// split narrow, from the cells whose box (as the index holds it) is that wide.
    fn build_wide(&self, index: usize) -> Piece {
        let (c0, span) = self.super_cells(index);
        let splittable = MAX_SPLIT as f64 * SPLIT_WIDTH * self.bin;
        let mut cells = Vec::new();
        self.index.visit_boxes(c0, span, |ci, cj, b| {
            if (b[2] - b[0]).max(b[3] - b[1]) > splittable {
                cells.push([ci, cj]);
            }
        });
        let mut pieces = self.build_pass(index, Route::Wide, cells);
        pieces.pop().expect("the wide route builds one piece")
    }

    /// Class of an element whose normal box is `width` wide, and its bin width.
    fn class(&self, width: f64) -> (u32, f64) {
        let mut class = 0u32;
        let mut w = self.bin;
        while width > w && class < 30 {
            w *= 2.0;
            class += 1;
        }
        (class, w)
    }

    /// Key of an element of `class` (bin width `w`) with mean normal `mean`.
    fn key_in(class: u32, w: f64, mean: DVec2) -> u64 {
        let b = |v: f64| (floor_i64(v / w) + (1 << 25)).clamp(0, (1 << 26) - 1) as u64;
        (u64::from(class) << 52) | (b(mean.y) << 26) | b(mean.x)
    }

    /// Key of an element with normal box width `width` and mean normal `mean`.
    fn key(&self, width: f64, mean: DVec2) -> u64 {
        let (class, w) = self.class(width);
        Self::key_in(class, w, mean)
    }

    /// One pass over `cells` (absolute indices, in super-tile `index`): the lobes `route`
    /// keeps, merged up its levels; one piece for the wide route, one per block (in the
    /// set's order) for a block route.
    fn build_pass(&self, index: usize, route: Route<'_>, mut cells: Vec<[i64; 2]>) -> Vec<Piece> {
        let (c0, span) = self.super_cells(index);
        // Texel position of the super-tile's first cell corner: moments are relative to it.
        let offset = DVec2::new(c0[0] as f64 + 0.5, c0[1] as f64 + 0.5);
        let h0 = 1usize << BUILD_LEVEL;
        let (nw, nh) = (span[0].div_ceil(h0), span[1].div_ceil(h0));
        let mut cv = CellVertices::default();
        let node_of = |c: &[i64; 2]| {
            let (i, j) = ((c[0] - c0[0]) as usize, (c[1] - c0[1]) as usize);
            (j / h0) * nw + i / h0
        };
        cells.sort_unstable_by_key(|c| (node_of(c), c[1], c[0]));
        let mut nodes: Vec<Vec<Moments>> = Vec::with_capacity(nw * nh);
        let mut acc = Accumulator::default();
        let mut next = cells.iter().peekable();
        for node in 0..nw * nh {
            while let Some(c) = next.next_if(|c| node_of(c) == node) {
                let cell = Cell {
                    index: *c,
                    corner: DVec2::new((c[0] - c0[0]) as f64, (c[1] - c0[1]) as f64),
                };
                self.cell_moments(&cell, &route, &mut cv, &mut acc);
            }
            nodes.push(acc.take());
        }
        // One piece for the wide route, one per block for a block route.
        let keys: Vec<Option<[i32; 2]>> = match &route {
            Route::Wide => vec![None],
            Route::Blocks(set) => set.blocks.iter().map(|&b| Some(b)).collect(),
        };
        let mut pieces: Vec<Piece> = keys
            .iter()
            .map(|_| Piece {
                levels: Vec::new(),
                top_keys: Vec::new(),
            })
            .collect();
        let (mut w, mut h) = (nw, nh);
        for level in BUILD_LEVEL + 1..=SUPER_LEVEL {
            let (pw, ph) = (w.div_ceil(2), h.div_ceil(2));
            let mut parents = Vec::with_capacity(pw * ph);
            for pj in 0..ph {
                for pi in 0..pw {
                    for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let (x, y) = (2 * pi + di, 2 * pj + dj);
                        if x < w && y < h {
                            for m in &nodes[y * w + x] {
                                acc.add(m);
                            }
                        }
                    }
                    parents.push(acc.take());
                }
            }
            nodes = parents;
            (w, h) = (pw, ph);
            if level >= FIRST_LEVEL {
                let mut out: Vec<LevelBuilder> =
                    keys.iter().map(|_| LevelBuilder::new(w)).collect();
                for list in &nodes {
                    for m in list {
                        let p = match &route {
                            Route::Wide => 0,
                            Route::Blocks(set) => set.position(block_of_key(m.key)),
                        };
                        out[p].push(m, offset);
                        if level == SUPER_LEVEL {
                            pieces[p].top_keys.push(m.key);
                        }
                    }
                    out.iter_mut().for_each(LevelBuilder::close_node);
                }
                for (piece, b) in pieces.iter_mut().zip(out) {
                    piece.levels.push(b.finish());
                }
            }
        }
        pieces
    }

    /// Adds the elements of `cell` that `route` keeps to `acc`: one for a flat or narrow
    /// cell, else its triangles (split where wide).
    fn cell_moments(
        &self,
        cell: &Cell,
        route: &Route<'_>,
        cv: &mut CellVertices,
        acc: &mut Accumulator,
    ) {
        let mesh = self.index.mesh();
        if !mesh.cell_vertices(cell.index[0], cell.index[1], cv) {
            return;
        }
        let corner = cell.corner;
        let k = mesh.subdiv();
        let stride = k + 1;
        let count = stride * stride;
        let all_valid = cv.valid[..count].iter().all(|&v| v);
        let b = cv.normal_box(count);
        if b[0] > b[2] {
            return;
        }
        let width = (b[2] - b[0]).max(b[3] - b[1]);
        // The widest triangle split into narrow sub-triangles.
        let splittable = MAX_SPLIT as f64 * SPLIT_WIDTH * self.bin;
        let kept = match route {
            Route::Wide => width > splittable,
            Route::Blocks(set) => set.meets(b),
        };
        if !kept {
            return;
        }
        if all_valid && width <= self.bin / 8.0 {
            route.add(acc, &self.flat_cell(cv, k, corner, b));
            return;
        }
        let hk = 1.0 / k as f64;
        let area = 0.5 * hk * hk;
        // A narrow cell (every triangle narrow enough not to split) is one element: the sum
        // of its triangles' moments, keyed by its mean normal.
        let narrow = all_valid && width <= SPLIT_WIDTH * self.bin;
        let mut sum: Option<Moments> = None;
        for bj in 0..k {
            for ai in 0..k {
                let i00 = bj * stride + ai;
                let (i10, i01, i11) = (i00 + 1, i00 + stride, i00 + stride + 1);
                let p = |a: usize, b: usize| corner + DVec2::new(a as f64 * hk, b as f64 * hk);
                let (p00, p10, p01, p11) =
                    (p(ai, bj), p(ai + 1, bj), p(ai, bj + 1), p(ai + 1, bj + 1));
                for (tri, pos) in [
                    ([i00, i10, i01], [p00, p10, p01]),
                    ([i10, i11, i01], [p10, p11, p01]),
                ] {
                    if !(cv.valid[tri[0]] && cv.valid[tri[1]] && cv.valid[tri[2]]) {
                        continue;
                    }
                    let n = tri.map(|t| cv.n[t]);
                    if !narrow && !route.keeps_triangle(n, splittable) {
                        continue;
                    }
                    if narrow {
                        let t = self.triangle(pos, n, area);
                        match sum.as_mut() {
                            Some(m) => m.merge(&t),
                            None => sum = Some(t),
                        }
                    } else {
                        self.split_triangle(pos, n, area, route, acc);
                    }
                }
            }
        }
        if let Some(mut m) = sum {
            let mean = DVec2::new(m.first[2], m.first[3]) / m.mass;
            m.key = self.key(width, mean);
            route.add(acc, &m);
        }
    }

    /// Adds a triangle as `m²` sub-triangles (`m` from its normal width relative to the
    /// split width, at most [`MAX_SPLIT`] for a block pass and [`WIDE_SPLIT`] for the wide
    /// lobes), so each is narrow enough for its Gaussian; a block pass adds only those whose
    /// mean lies in its blocks. The sub-triangles of a uniform split are translates and point
    /// reflections of one another: they share the parent's central covariance over `m²`, their
    /// normal box's shape and their class, and differ only in their means.
    fn split_triangle(
        &self,
        y: [DVec2; 3],
        n: [DVec2; 3],
        area: f64,
        route: &Route<'_>,
        acc: &mut Accumulator,
    ) {
        let lo = n[0].min(n[1]).min(n[2]);
        let hi = n[0].max(n[1]).max(n[2]);
        let width = (hi - lo).max_element();
        let cap = match route {
            Route::Wide => WIDE_SPLIT,
            Route::Blocks(_) => MAX_SPLIT,
        };
        let m = ((width / (SPLIT_WIDTH * self.bin)).ceil() as usize).clamp(1, cap);
        let mut t = self.triangle(y, n, area);
        if m == 1 {
            t.key = self.key(width, (n[0] + n[1] + n[2]) * (1.0 / 3.0));
            route.add(acc, &t);
            return;
        }
        let inv = 1.0 / m as f64;
        let sub = area * inv * inv;
        // Central covariance of one sub-triangle: the parent's, E[zzᵀ] − E[z]E[z]ᵀ, over m².
        let mean = t.first.map(|v| v / area);
        let mut cov = [0.0; 10];
        for i in 0..4 {
            for j in i..4 {
                let u = upper(i, j);
                cov[u] = (t.second[u] / area - mean[i] * mean[j]) * inv * inv;
            }
        }
        let (class, w) = self.class(width * inv);
        let z0 = [y[0].x, y[0].y, n[0].x, n[0].y];
        // One lattice step along each edge from vertex 0, in position × normal.
        let step = |k: usize| {
            [
                y[k].x - y[0].x,
                y[k].y - y[0].y,
                n[k].x - n[0].x,
                n[k].y - n[0].y,
            ]
            .map(|v| v * inv)
        };
        let (d1, d2) = (step(1), step(2));
        let (e1, e2) = (DVec2::new(d1[2], d1[3]), DVec2::new(d2[2], d2[3]));
        // Normal boxes relative to the lattice vertex (a, b): an up sub-triangle has its
        // vertices at (a, b), (a + 1, b), (a, b + 1), a down one at (a + 1, b), (a + 1, b + 1),
        // (a, b + 1).
        let up = (DVec2::ZERO.min(e1).min(e2), DVec2::ZERO.max(e1).max(e2));
        let down = (e1.min(e1 + e2).min(e2), e1.max(e1 + e2).max(e2));
        let push = |acc: &mut Accumulator, mean: [f64; 4], boxed: (DVec2, DVec2)| {
            let nm = DVec2::new(mean[2], mean[3]);
            if !route.holds(nm) {
                return;
            }
            let mut second = [0.0; 10];
            for i in 0..4 {
                for j in i..4 {
                    let u = upper(i, j);
                    second[u] = sub * (mean[i] * mean[j] + cov[u]);
                }
            }
            let (blo, bhi) = (nm + boxed.0, nm + boxed.1);
            acc.add(&Moments {
                key: Self::key_in(class, w, nm),
                mass: sub,
                first: mean.map(|v| v * sub),
                second,
                support: [blo.x as f32, blo.y as f32, bhi.x as f32, bhi.y as f32],
            });
        };
        // The sub-triangle means of row b: the lattice vertex (a, b) plus a third (up) or two
        // thirds (down) of (1, 1).
        let third = 1.0 / 3.0;
        let at = |a: usize, b: usize, d: f64| {
            let (fa, fb) = (a as f64 + d, b as f64 + d);
            std::array::from_fn::<f64, 4, _>(|c| z0[c] + d1[c] * fa + d2[c] * fb)
        };
        let vertex_offset = |mean: &[f64; 4], a: usize, b: usize| {
            let v = at(a, b, 0.0);
            DVec2::new(v[2] - mean[2], v[3] - mean[3])
        };
        let emit = |acc: &mut Accumulator, a: usize, b: usize, is_up: bool| {
            let mean = at(a, b, if is_up { third } else { 2.0 * third });
            let nb = vertex_offset(&mean, a, b);
            let shape = if is_up { up } else { down };
            push(acc, mean, (nb + shape.0, nb + shape.1));
        };
        match route {
            Route::Wide => {
                for b in 0..m {
                    for a in 0..m - b {
                        emit(acc, a, b, true);
                        if a + b + 1 < m {
                            emit(acc, a, b, false);
                        }
                    }
                }
            }
            Route::Blocks(set) => {
                // Only the sub-triangles whose mean can lie in the set's box: per row, the
                // interval of a where the row's line of means crosses it (widened a little;
                // `push` tests each mean exactly).
                let (lo, hi) = (
                    DVec2::new(set.bounds[0], set.bounds[1]),
                    DVec2::new(set.bounds[2], set.bounds[3]),
                );
                let n0 = DVec2::new(z0[2], z0[3]);
                let (b0, b1) = lattice_rows(n0, e1, e2, lo, hi, m);
                for b in b0..=b1 {
                    for (is_up, d, count) in [(true, third, m - b), (false, 2.0 * third, m - b - 1)]
                    {
                        if count == 0 {
                            continue;
                        }
                        let p = n0 + e1 * d + e2 * (b as f64 + d);
                        let Some((a0, a1)) = lattice_span(p, e1, lo, hi, count) else {
                            continue;
                        };
                        for a in a0..=a1 {
                            emit(acc, a, b, is_up);
                        }
                    }
                }
            }
        }
    }

    /// The moments of one triangle (positions `y`, normals `n`, area `area`), its key unset.
    fn triangle(&self, y: [DVec2; 3], n: [DVec2; 3], area: f64) -> Moments {
        let z = [
            [y[0].x, y[0].y, n[0].x, n[0].y],
            [y[1].x, y[1].y, n[1].x, n[1].y],
            [y[2].x, y[2].y, n[2].x, n[2].y],
        ];
        let mut s = [0.0; 4];
        for c in 0..4 {
            s[c] = z[0][c] + z[1][c] + z[2][c];
        }
        let mut second = [0.0; 10];
        let f = area / 12.0;
        let mut idx = 0;
        for i in 0..4 {
            for j in i..4 {
                let sum = z[0][i] * z[0][j] + z[1][i] * z[1][j] + z[2][i] * z[2][j];
                second[idx] = f * (sum + s[i] * s[j]);
                idx += 1;
            }
        }
        let lo = n[0].min(n[1]).min(n[2]);
        let hi = n[0].max(n[1]).max(n[2]);
        let a3 = area / 3.0;
        Moments {
            key: 0,
            mass: area,
            first: [s[0] * a3, s[1] * a3, s[2] * a3, s[3] * a3],
            second,
            support: [lo.x as f32, lo.y as f32, hi.x as f32, hi.y as f32],
        }
    }

    /// A flat cell as one element: the unit square at `corner` with the normal field
    /// linearised from its corner vertices (mean from every vertex, trapezoid weights).
    fn flat_cell(&self, cv: &CellVertices, k: usize, corner: DVec2, b: [f64; 4]) -> Moments {
        let stride = k + 1;
        let mut mean = DVec2::ZERO;
        let mut total = 0.0;
        for bj in 0..=k {
            for ai in 0..=k {
                let w = if ai == 0 || ai == k { 0.5 } else { 1.0 }
                    * if bj == 0 || bj == k { 0.5 } else { 1.0 };
                mean += cv.n[bj * stride + ai] * w;
                total += w;
            }
        }
        let mean = mean / total;
        let (n00, n10, n01, n11) = (cv.n[0], cv.n[k], cv.n[k * stride], cv.n[k * stride + k]);
        // n ≈ mean + gx (x − x̄) + gy (y − ȳ) over the unit square.
        let gx = 0.5 * ((n10 + n11) - (n00 + n01));
        let gy = 0.5 * ((n01 + n11) - (n00 + n10));
        let c = corner + DVec2::splat(0.5);
        let z = [c.x, c.y, mean.x, mean.y];
        // Central covariance: positions 1/12 I; cov(n, x) = gx/12, cov(n, y) = gy/12;
        // cov(n) = (gx gxᵀ + gy gyᵀ)/12.
        let mut cov = [[0.0; 4]; 4];
        cov[0][0] = 1.0 / 12.0;
        cov[1][1] = 1.0 / 12.0;
        for (a, g) in [(2, [gx.x, gy.x]), (3, [gx.y, gy.y])] {
            cov[0][a] = g[0] / 12.0;
            cov[1][a] = g[1] / 12.0;
        }
        cov[2][2] = (gx.x * gx.x + gy.x * gy.x) / 12.0;
        cov[2][3] = (gx.x * gx.y + gy.x * gy.y) / 12.0;
        cov[3][3] = (gx.y * gx.y + gy.y * gy.y) / 12.0;
        let mut second = [0.0; 10];
        for i in 0..4 {
            for j in i..4 {
                second[upper(i, j)] = cov[i][j] + z[i] * z[j];
            }
        }
        Moments {
            key: self.key((b[2] - b[0]).max(b[3] - b[1]), mean),
            mass: 1.0,
            first: z,
            second,
            support: [b[0] as f32, b[1] as f32, b[2] as f32, b[3] as f32],
        }
    }
}

/// Builds one level of one piece node by node (lobes in key order, cut into groups).
struct LevelBuilder {
    level: Level,
    node: [f32; 4],
    group: [f32; 4],
    in_group: usize,
}

impl LevelBuilder {
    fn new(width: usize) -> Self {
        let mut level = Level {
            width,
            ..Level::default()
        };
        level.lobe_start.push(0);
        level.group_start.push(0);
        LevelBuilder {
            level,
            node: EMPTY,
            group: EMPTY,
            in_group: 0,
        }
    }

    /// Appends a lobe to the current node.
    fn push(&mut self, m: &Moments, offset: DVec2) {
        if self.in_group == GROUP {
            self.level.groups.push(self.group);
            self.group = EMPTY;
            self.in_group = 0;
        }
        self.level.lobes.push(m.lobe(offset));
        self.group = union(self.group, m.support);
        self.node = union(self.node, m.support);
        self.in_group += 1;
    }

    /// Ends the current node.
    fn close_node(&mut self) {
        if self.in_group > 0 {
            self.level.groups.push(self.group);
        }
        self.level.node_box.push(self.node);
        self.level.lobe_start.push(self.level.lobes.len() as u32);
        self.level.group_start.push(self.level.groups.len() as u32);
        (self.node, self.group, self.in_group) = (EMPTY, EMPTY, 0);
    }

    fn finish(mut self) -> Level {
        let l = &mut self.level;
        l.lobes.shrink_to_fit();
        l.groups.shrink_to_fit();
        l.node_box.shrink_to_fit();
        l.lobe_start.shrink_to_fit();
        l.group_start.shrink_to_fit();
        self.level
    }
}

/// The normal block of a narrow lobe's key (its class's bins nest in blocks).
fn block_of_key(key: u64) -> [i32; 2] {
    let class = (key >> 52) as u32;
    let bin = |shift: u32| ((key >> shift) & ((1 << 26) - 1)) as i64 - (1 << 25);
    let block = |b: i64| (b << class).div_euclid(BLOCK_BINS as i64) as i32;
    [block(bin(0)), block(bin(26))]
}

/// The empty normal box.
const EMPTY: [f32; 4] = [
    f32::INFINITY,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::NEG_INFINITY,
];

/// The union of two normal boxes `[s_lo, t_lo, s_hi, t_hi]`.
fn union(a: [f32; 4], b: [f32; 4]) -> [f32; 4] {
    [
        a[0].min(b[0]),
        a[1].min(b[1]),
        a[2].max(b[2]),
        a[3].max(b[3]),
    ]
}

/// A cell a build pass visits.
struct Cell {
    /// Cell index.
    index: [i64; 2],
    /// Its corner relative to the super-tile's origin, texels.
    corner: DVec2,
}

/// What a build pass keeps.
enum Route<'a> {
    /// The elements of triangles too wide to split narrow (the wide lobes).
    Wide,
    /// A block pass: the narrow elements whose mean lies in one of the set's blocks.
    Blocks(&'a BlockSet),
}

impl Route<'_> {
    /// Whether the pass splits a (non-narrow-cell) triangle with normals `n` (`splittable`:
    /// the widest triangle whose sub-triangles are narrow).
    fn keeps_triangle(&self, n: [DVec2; 3], splittable: f64) -> bool {
        let lo = n[0].min(n[1]).min(n[2]);
        let hi = n[0].max(n[1]).max(n[2]);
        let wide = (hi - lo).max_element() > splittable;
        match self {
            Route::Wide => wide,
            Route::Blocks(set) => !wide && set.meets([lo.x, lo.y, hi.x, hi.y]),
        }
    }

    /// Whether an element with mean normal `mean` of a kept triangle is kept.
    fn holds(&self, mean: DVec2) -> bool {
        match self {
            Route::Wide => true,
            Route::Blocks(set) => set.holds(mean),
        }
    }

    /// Adds `m` to `acc` when the pass keeps it.
    fn add(&self, acc: &mut Accumulator, m: &Moments) {
        if self.holds(DVec2::new(m.first[2], m.first[3]) / m.mass) {
            acc.add(m);
        }
    }
}

/// The normal blocks (squares of [`BLOCK_BINS`] class-0 bins, `[b·side, (b + 1)·side)`) a
/// query may read, an inclusive range.
#[derive(Clone, Copy, Debug)]
struct BlockRange {
    lo: [i32; 2],
    hi: [i32; 2],
}

impl BlockRange {
    fn iter(&self) -> impl Iterator<Item = [i32; 2]> + '_ {
        (self.lo[1]..=self.hi[1]).flat_map(move |y| (self.lo[0]..=self.hi[0]).map(move |x| [x, y]))
    }
}

impl SuperState {
    /// Whether its wide lobes are built, and the blocks of `range` not built yet.
    fn missing(&self, range: &BlockRange) -> (bool, Vec<[i32; 2]>) {
        let missing = range
            .iter()
            .filter(|&b| !self.block_piece.contains_key(&block_key(b)))
            .collect();
        (self.wide.is_some(), missing)
    }

    /// Records each block's piece (a block without lobes as [`EMPTY_BLOCK`]).
    fn insert_blocks(&mut self, pieces: impl IntoIterator<Item = ([i32; 2], Piece)>) {
        for (b, piece) in pieces {
            let p = if piece.levels.iter().all(|l| l.lobes.is_empty()) {
                EMPTY_BLOCK
            } else {
                self.pieces.push(piece);
                self.pieces.len() as u32 - 1
            };
            self.block_piece.insert(block_key(b), p);
        }
    }

    /// Whether the wide lobes and every block of `range` are built.
    fn has(&self, range: &BlockRange) -> bool {
        self.wide.is_some()
            && range
                .iter()
                .all(|b| self.block_piece.contains_key(&block_key(b)))
    }

    /// The pieces of the blocks of `range` that hold lobes, in the range's order (so a sum
    /// over them does not depend on the order they were built in).
    fn pieces_in<'a>(&'a self, range: &'a BlockRange) -> impl Iterator<Item = &'a Piece> + 'a {
        range
            .iter()
            .filter_map(|b| match self.block_piece.get(&block_key(b)) {
                Some(&p) if p != EMPTY_BLOCK => Some(&self.pieces[p as usize]),
                _ => None,
            })
    }
}

/// A set of normal blocks one pass builds.
struct BlockSet {
    side: f64,
    /// The blocks, in the order their pieces are returned.
    blocks: Vec<[i32; 2]>,
    /// The blocks' bounding range.
    range: BlockRange,
    /// Whether each block of the range is in the set (row-major).
    wanted: Vec<bool>,
    /// Each wanted block's position in `blocks` (row-major over the range).
    order: Vec<u32>,
    /// The range's normal box `[s_lo, t_lo, s_hi, t_hi]`.
    bounds: [f64; 4],
}

impl BlockSet {
    fn new(blocks: &[[i32; 2]], side: f64) -> Self {
        let lo = [0, 1].map(|a| blocks.iter().map(|b| b[a]).min().unwrap_or(0));
        let hi = [0, 1].map(|a| blocks.iter().map(|b| b[a]).max().unwrap_or(-1));
        let w = (hi[0] - lo[0] + 1).max(0) as usize;
        let h = (hi[1] - lo[1] + 1).max(0) as usize;
        let mut wanted = vec![false; w * h];
        let mut order = vec![0; w * h];
        for (n, b) in blocks.iter().enumerate() {
            let at = (b[1] - lo[1]) as usize * w + (b[0] - lo[0]) as usize;
            wanted[at] = true;
            order[at] = n as u32;
        }
        BlockSet {
            side,
            blocks: blocks.to_vec(),
            order,
            range: BlockRange { lo, hi },
            wanted,
            bounds: [
                lo[0] as f64 * side,
                lo[1] as f64 * side,
                (hi[0] + 1) as f64 * side,
                (hi[1] + 1) as f64 * side,
            ],
        }
    }

    /// Whether the closed box `b` meets the range: an element whose normals lie in `b` can
    /// have its mean in one of the set's blocks only then.
    fn meets(&self, b: [f64; 4]) -> bool {
        b[0] <= self.bounds[2]
            && b[2] >= self.bounds[0]
            && b[1] <= self.bounds[3]
            && b[3] >= self.bounds[1]
    }

    /// The position of `block` (one of the set's) in [`Self::blocks`].
    fn position(&self, block: [i32; 2]) -> usize {
        let r = &self.range;
        let w = (r.hi[0] - r.lo[0] + 1) as usize;
        self.order[(block[1] - r.lo[1]) as usize * w + (block[0] - r.lo[0]) as usize] as usize
    }

    /// Whether a mean normal lies in one of the set's blocks.
    fn holds(&self, mean: DVec2) -> bool {
        let x = floor_i64(mean.x / self.side) as f64;
        let y = floor_i64(mean.y / self.side) as f64;
        let r = &self.range;
        let w = (r.hi[0] - r.lo[0] + 1) as f64;
        let h = (r.hi[1] - r.lo[1] + 1) as f64;
        let (dx, dy) = (x - r.lo[0] as f64, y - r.lo[1] as f64);
        if !(dx >= 0.0 && dx < w && dy >= 0.0 && dy < h) {
            return false;
        }
        self.wanted[dy as usize * w as usize + dx as usize]
    }
}

/// The cells of one super-tile as a texel-box test: a cell meets it when its texel box lies
/// inside (cells outside share only an edge with it).
struct CellRect {
    lo: DVec2,
    hi: DVec2,
}

impl CellRect {
    fn of(first: [i64; 2], span: [usize; 2]) -> Self {
        let lo = DVec2::new(first[0] as f64, first[1] as f64) + 0.5;
        CellRect {
            lo,
            hi: lo + DVec2::new(span[0] as f64, span[1] as f64),
        }
    }
}

impl TexelBoxTest for CellRect {
    fn meets(&self, lo: DVec2, hi: DVec2) -> bool {
        let (a, b) = (lo.max(self.lo), hi.min(self.hi));
        b.x - a.x > 0.5 && b.y - a.y > 0.5
    }

    fn bounding_box(&self) -> (DVec2, DVec2) {
        (self.lo, self.hi)
    }
}

/// The lattice indices `a` in `0..count` whose point `p + e·a` may lie in the box `[lo, hi]`
/// (the exact interval widened by a millionth of a step; `None` when it is empty).
fn lattice_span(p: DVec2, e: DVec2, lo: DVec2, hi: DVec2, count: usize) -> Option<(usize, usize)> {
    let (mut t0, mut t1) = (0.0f64, (count - 1) as f64);
    for c in 0..2 {
        let (pc, ec, l, h) = (p[c], e[c], lo[c], hi[c]);
        if ec.abs() < 1e-300 {
            if pc < l || pc > h {
                return None;
            }
            continue;
        }
        let (a, b) = ((l - pc) / ec, (h - pc) / ec);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    let (a0, a1) = ((t0 - 1e-6).ceil().max(0.0), (t1 + 1e-6).floor());
    (a0 <= a1 && a1 >= 0.0).then(|| (a0 as usize, (a1 as usize).min(count - 1)))
}

/// The rows `b` of an `m`-split triangle whose sub-triangle means (`n0 + e1·(a + d) +
/// e2·(b + d)`, `d` a third or two thirds) may lie in the box `[lo, hi]`: from the box's
/// corners mapped back through `[e1 e2]`, widened a little; every row when that map is
/// near singular.
fn lattice_rows(n0: DVec2, e1: DVec2, e2: DVec2, lo: DVec2, hi: DVec2, m: usize) -> (usize, usize) {
    let all = (0, m - 1);
    let det = e1.x * e2.y - e2.x * e1.y;
    // Near singular (or NaN): every row.
    if det.is_nan() || det.abs() <= 1e-9 * e1.length() * e2.length() {
        return all;
    }
    let v = |q: DVec2| (e1.x * (q.y - n0.y) - e1.y * (q.x - n0.x)) / det;
    let corners = [lo, DVec2::new(hi.x, lo.y), DVec2::new(lo.x, hi.y), hi].map(v);
    let vmin = corners.iter().cloned().fold(f64::INFINITY, f64::min);
    let vmax = corners.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let b0 = (vmin - 2.0 / 3.0 - 1e-6).floor().max(0.0);
    let b1 = (vmax + 1e-6).floor().min((m - 1) as f64);
    if b0.is_nan() || b1.is_nan() || b0 > b1 {
        // No row: an empty range.
        return (1, 0);
    }
    (b0 as usize, b1 as usize)
}

/// `⌊v⌋` as an integer, saturating (NaN: 0), without a call into libm (the build's hottest
/// rounding).
#[inline]
fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    t - i64::from((t as f64) > v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lobe read back into raw moments (as a coarse node merges its children's) gives the
    /// same lobe, and two halves of a set of elements merged that way give the whole set's.
    #[test]
    fn stored_lobes_merge_like_their_moments() {
        // Elements of one key: points of mass 1 at z = (x, y, s, t), relative to `a`.
        let a = DVec2::new(64.5, 96.5);
        let points: Vec<[f64; 4]> = (0..12)
            .map(|k| {
                let k = k as f64;
                [
                    3.0 + 1.7 * k,
                    20.0 - 0.9 * k * k / 4.0,
                    0.1 + 0.013 * k,
                    -0.2 + 0.002 * k * k,
                ]
            })
            .collect();
        let moments = |pts: &[[f64; 4]], origin: DVec2| {
            let mut m = Moments {
                key: 7,
                mass: 0.0,
                first: [0.0; 4],
                second: [0.0; 10],
                support: EMPTY,
            };
            for p in pts {
                let z = [p[0] + a.x - origin.x, p[1] + a.y - origin.y, p[2], p[3]];
                m.mass += 1.0;
                for i in 0..4 {
                    m.first[i] += z[i];
                    for j in i..4 {
                        m.second[upper(i, j)] += z[i] * z[j];
                    }
                }
                m.support = union(
                    m.support,
                    [p[2] as f32, p[3] as f32, p[2] as f32, p[3] as f32],
                );
            }
            m
        };
        let close = |x: &Lobe, y: &Lobe| {
            let fields = |l: &Lobe| {
                let mut v = vec![l.mass, l.pos[0], l.pos[1]];
                v.extend(l.pos_cov.iter().chain(&l.normal).chain(&l.normal_cov));
                v.extend(l.cross.iter().chain(&l.support));
                v
            };
            fields(x)
                .iter()
                .zip(fields(y))
                .all(|(p, q)| (p - q).abs() <= 1e-5 * (1.0 + p.abs()))
        };
        let whole = moments(&points, a).lobe(a);
        let origin = DVec2::new(32.5, 64.5);
        let back = Moments::of_lobe(&whole, 7, origin);
        assert_eq!(back.key, 7);
        assert!(
            close(&back.lobe(origin), &whole),
            "{:?} vs {whole:?}",
            back.lobe(origin)
        );
        let (left, right) = points.split_at(5);
        let mut merged = Moments::of_lobe(&moments(left, a).lobe(a), 7, origin);
        merged.merge(&Moments::of_lobe(&moments(right, a).lobe(a), 7, origin));
        assert!(
            close(&merged.lobe(origin), &whole),
            "{:?} vs {whole:?}",
            merged.lobe(origin)
        );
    }
}
