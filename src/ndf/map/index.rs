//! The position–normal index: which mesh cells can hold a triangle whose normals come near a
//! point `s`, inside a footprint, without walking the footprint's cells.
//!
//! **Layout.** The cells (docs/design.md §2.3, §4.2; wrap: `W × H` from cell 0, clamp: `(W + 3) × (H + 3)`
//! from cell −2, the outer ring stretched) are grouped in tiles of [`TILE`]` × `[`TILE`]. A
//! tile stores the normal box of its cells' valid vertices and, for every cell with a valid
//! vertex, that cell's own box, quantised to 8 bits per bound relative to the tile's box
//! (rounded outwards). The cells are sorted by the Morton code of their box centre, so
//! cells with similar normals are neighbours, and an implicit binary tree over runs of
//! [`LEAF`] of them holds the union of their boxes: a query walks the tiles that meet the
//! footprint and, in each, descends only where a box meets `[s_lo, s_hi]` (with a target that
//! turns across the footprint, that box as it stands over the tile: [`ReachBox`]). The cost of a
//! query thus follows the cells whose normals can reach `s` (plus one box test per tile in
//! the footprint), not the footprint's area: a rough map, whose tiles each cover much of
//! the disk, prunes inside every tile, where a position-first quadtree prunes nothing above
//! single cells.
//!
//! **Conservative.** Every cell whose valid vertices' normal box meets the query box and
//! whose texel box meets the footprint test is reported (quantisation only ever adds cells);
//! the caller applies its exact per-triangle tests, so answers do not depend on the index.
//!
//! **Lazy.** A tile is built on first touch by a query whose box can reach it (its cells'
//! Catmull–Rom vertices, a sort and the tree: about 20 µs for 256 cells) and kept;
//! [`NormalIndex::build_all`] builds every tile in parallel. Whether a query can reach a
//! tile not built yet is decided by a bound of its vertices that its texels give (a small
//! fraction of the build, kept per tile): on the 4096² flakes plane, about half the tiles
//! the footprints cover are never built. About 6.5 bytes per cell once built (27.3 MB for
//! a 2048² map), and 20 bytes per tile before.
//!
//! **Budget.** The tiles every index in the process keeps are bounded by
//! [`set_index_memory_budget`] (default: unbounded). A tile built while the budget is spent
//! is used for the query that built it and dropped, so queries there stay correct and pay
//! the build again (about 20 µs per tile touched); kept tiles are never evicted.

use crate::ndf::map::budget::MemoryBudget;
use crate::ndf::mesh::{BlockVertices, CellVertices, MeshView};
use crate::ndf::normal_map::{Addressing, NormalMap};
use glam::{DMat2, DVec2};
use rayon::prelude::*;
use std::sync::{Arc, OnceLock};

/// Bytes of index tiles the process may keep ([`set_index_memory_budget`]) and keeps.
static BUDGET: MemoryBudget = MemoryBudget::new(usize::MAX);

/// Bounds the bytes of normal-index tiles the whole process keeps (every map, every
/// material); `usize::MAX` (the default) for no bound. Tiles kept already stay; beyond the
/// budget, tiles are built per query and dropped (same answers, slower).
pub fn set_index_memory_budget(bytes: usize) {
    BUDGET.set_limit(bytes);
}

/// The budget [`set_index_memory_budget`] set, bytes.
pub fn index_memory_budget() -> usize {
    BUDGET.limit()
}

/// Bytes of normal-index tiles kept by every live index in the process.
pub fn index_memory_kept() -> usize {
    BUDGET.kept()
}

/// A tile a query reads: kept by the index, or built for this query alone.
enum TileRef<'a> {
    Kept(&'a Tile),
    Transient(Tile),
}

impl std::ops::Deref for TileRef<'_> {
    type Target = Tile;
    fn deref(&self) -> &Tile {
        match self {
            TileRef::Kept(t) => t,
            TileRef::Transient(t) => t,
        }
    }
}

/// The normal box a query can reach from a box of positions: `[lo, hi]` shifted by the
/// range of `G (x − origin)` over the positions `x` (texels) — where the target turns across
/// the footprint by `G` (disk units per texel), a normal at `x` is compared with the target
/// there. `G = 0` is the same box everywhere (a constant target).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachBox {
    /// Lower corner at `origin` (disk units).
    pub lo: DVec2,
    /// Upper corner at `origin` (disk units).
    pub hi: DVec2,
    /// `G`, disk units per texel.
    pub g: DMat2,
    /// Where the box is `[lo, hi]` (texels).
    pub origin: DVec2,
}

impl ReachBox {
    /// The box `[lo, hi]` at every position.
    pub fn constant(lo: DVec2, hi: DVec2) -> Self {
        ReachBox {
            lo,
            hi,
            g: DMat2::ZERO,
            origin: DVec2::ZERO,
        }
    }

    /// The union of the boxes at every position in `[p_lo, p_hi]` (texels; infinite corners
    /// allowed: the box then extends without bound wherever `G` is not 0).
    #[inline]
    pub fn over(&self, p_lo: DVec2, p_hi: DVec2) -> (DVec2, DVec2) {
        if self.g == DMat2::ZERO {
            return (self.lo, self.hi);
        }
        let (a, b) = (p_lo - self.origin, p_hi - self.origin);
        let (mut lo, mut hi) = (self.lo, self.hi);
        for k in 0..2 {
            for j in 0..2 {
                let e = self.g.col(j)[k];
                // A zero entry leaves the box alone even along an unbounded axis (no 0 · ∞).
                if e != 0.0 {
                    let (u, v) = (e * a[j], e * b[j]);
                    lo[k] += u.min(v);
                    hi[k] += u.max(v);
                }
            }
        }
        (lo, hi)
    }
}

/// Cells per tile side.
pub const TILE: usize = 16;

/// Cells per leaf of a tile's tree.
pub const LEAF: usize = 4;

/// A test of a texel-space box `[lo, hi]` against the (truncated) footprint.
pub trait TexelBoxTest {
    /// Whether the box may hold footprint mass.
    fn meets(&self, lo: DVec2, hi: DVec2) -> bool;

    /// A box holding every point the test can accept (infinite for no bound).
    fn bounding_box(&self) -> (DVec2, DVec2) {
        (DVec2::splat(f64::NEG_INFINITY), DVec2::splat(f64::INFINITY))
    }
}

/// A quantised normal box `[s_lo, t_lo, s_hi, t_hi]` in a tile's 8-bit coordinates.
type QBox = [u8; 4];

/// A box that meets nothing.
const QEMPTY: QBox = [255, 255, 0, 0];

/// One tile's index.
#[derive(Debug)]
struct Tile {
    /// Normal box `[s_lo, t_lo, s_hi, t_hi]` of every valid vertex of the tile's cells, the
    /// reference of the quantisation; `lo > hi` when the tile has no valid vertex.
    bounds: [f32; 4],
    /// Local index `row · TILE + column` of each cell with a valid vertex, in tree order.
    cells: Box<[u8]>,
    /// Quantised normal box of each of `cells`.
    boxes: Box<[QBox]>,
    /// The inner nodes of an implicit complete binary tree in heap order (root 0, children
    /// `2i + 1`, `2i + 2`) whose leaves, padded to a power of two, are runs of [`LEAF`]
    /// consecutive `cells`; each holds the union of its cells' boxes. A leaf keeps no box of
    /// its own (its cells' boxes are tested directly: a quarter less memory per cell than
    /// a box per leaf); a tile of at most [`LEAF`] cells has no inner node.
    nodes: Box<[QBox]>,
}

impl Tile {
    fn empty() -> Tile {
        Tile {
            bounds: [
                f32::INFINITY,
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::NEG_INFINITY,
            ],
            cells: Box::default(),
            boxes: Box::default(),
            nodes: Box::default(),
        }
    }

    fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Tile>() + self.cells.len() + 4 * (self.boxes.len() + self.nodes.len())
    }

    /// The quantisation scale per axis: 255 units across the tile's box.
    #[inline]
    fn scale(&self) -> [f64; 2] {
        let span = |a: usize| (self.bounds[a + 2] as f64 - self.bounds[a] as f64).max(1e-300);
        [255.0 / span(0), 255.0 / span(1)]
    }

    /// The query box in quantised coordinates (every cell box that meets `[lo, hi]` meets
    /// it, see [`NormalIndex`]'s notes), or `None` when it misses the tile's box.
    #[inline]
    fn quantise_query(&self, lo: DVec2, hi: DVec2) -> Option<QBox> {
        let b = self.bounds.map(f64::from);
        if !(lo.x <= b[2] && hi.x >= b[0] && lo.y <= b[3] && hi.y >= b[1]) {
            return None;
        }
        let k = self.scale();
        let q = |v: f64, a: usize, up: bool| quantise((v - b[a]) * k[a], up);
        Some([
            q(lo.x, 0, true),
            q(lo.y, 1, true),
            q(hi.x, 0, false),
            q(hi.y, 1, false),
        ])
    }

    /// Calls `f(local)` for every cell whose box meets the quantised query `q`.
    #[inline]
    fn visit(&self, q: QBox, mut f: impl FnMut(usize)) {
        let meets = |b: &QBox| b[0] <= q[2] && b[2] >= q[0] && b[1] <= q[3] && b[3] >= q[1];
        let n = self.cells.len();
        if n == 0 {
            return;
        }
        let first_leaf = self.nodes.len();
        let mut stack = [0u16; 32];
        let mut len = 1;
        while len > 0 {
            len -= 1;
            let node = stack[len] as usize;
            if node >= first_leaf {
                // Padding leaves past the last cell have an empty range.
                let start = (node - first_leaf) * LEAF;
                for c in start..(start + LEAF).min(n) {
                    if meets(&self.boxes[c]) {
                        f(self.cells[c] as usize);
                    }
                }
            } else if meets(&self.nodes[node]) {
                stack[len] = (2 * node + 2) as u16;
                stack[len + 1] = (2 * node + 1) as u16;
                len += 2;
            }
        }
    }
}

/// The mesh's cells as the pruning structures address them (docs/design.md §2.3, §4.2): a wrap map's
/// `W × H` from cell 0; a clamp map's `(W + 3) × (H + 3)` from cell −2, its outer ring
/// stretched to ±∞.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CellGrid {
    /// Index of the first cell per axis.
    pub origin: [i64; 2],
    /// Cells per axis.
    pub cells: [usize; 2],
    pub addressing: Addressing,
}

impl CellGrid {
    pub fn of(map: &NormalMap) -> Self {
        let (w, h) = (map.width(), map.height());
        let addressing = map.addressing();
        let (origin, cells) = match addressing {
            Addressing::Wrap => ([0, 0], [w, h]),
            // Cells −1..=W−1 cover the map; −2 and W are the constant outer ring.
            Addressing::Clamp => ([-2, -2], [w + 3, h + 3]),
        };
        CellGrid {
            origin,
            cells,
            addressing,
        }
    }

    /// Texel-space extent `[lo, hi]` along `axis` of the relative cells `i0..i1`; clamp's
    /// outer ring reaches ±∞.
    #[inline]
    pub fn axis_extent(&self, axis: usize, i0: usize, i1: usize) -> (f64, f64) {
        let o = self.origin[axis];
        let mut lo = (o + i0 as i64) as f64 + 0.5;
        let mut hi = (o + i1 as i64) as f64 + 0.5;
        if self.addressing == Addressing::Clamp {
            if i0 == 0 {
                lo = f64::NEG_INFINITY;
            }
            if i1 >= self.cells[axis] {
                hi = f64::INFINITY;
            }
        }
        (lo, hi)
    }

    /// The relative cells along `axis` whose extents (shifted by `shift`) may meet
    /// `[lo, hi]`: at least one cell, the nearest, so clamp's stretched ring is never missed.
    pub fn cell_span(&self, axis: usize, lo: f64, hi: f64, shift: f64) -> (usize, usize) {
        let n = self.cells[axis] as i64;
        let o = self.origin[axis];
        let at = |x: f64| {
            let c = (x - shift - 0.5).floor();
            if c.is_nan() {
                0
            } else {
                (c.clamp(-1e15, 1e15) as i64 - o).clamp(0, n - 1)
            }
        };
        let (a, b) = (at(lo), at(hi));
        (a as usize, b as usize + 1)
    }
}

impl Drop for NormalIndex {
    /// Returns its kept tiles' bytes to the budget.
    fn drop(&mut self) {
        let kept: usize = self
            .store
            .iter()
            .filter_map(|t| t.get())
            .map(Tile::memory_bytes)
            .sum();
        BUDGET.release(kept);
    }
}

/// The position–normal index of one mesh (see the module docs).
#[derive(Debug)]
pub struct NormalIndex {
    mesh: MeshView<Arc<NormalMap>>,
    grid: CellGrid,
    /// Tiles per axis.
    tiles: [usize; 2],
    store: Vec<OnceLock<Tile>>,
    /// Per tile, [`NormalIndex::vertex_bound`] once a query has needed it.
    vertex_bounds: Vec<OnceLock<[f32; 4]>>,
}

impl NormalIndex {
    /// The index of `mesh`; tiles are built on first touch.
    pub fn new(mesh: MeshView<Arc<NormalMap>>) -> Self {
        let grid = CellGrid::of(mesh.map());
        let tiles = [grid.cells[0].div_ceil(TILE), grid.cells[1].div_ceil(TILE)];
        NormalIndex {
            mesh,
            grid,
            tiles,
            store: (0..tiles[0] * tiles[1]).map(|_| OnceLock::new()).collect(),
            vertex_bounds: (0..tiles[0] * tiles[1]).map(|_| OnceLock::new()).collect(),
        }
    }

    /// Builds every tile not built yet (parallel), keeping those the budget allows.
    pub fn build_all(&self) {
        (0..self.store.len()).into_par_iter().for_each(|t| {
            self.tile(t % self.tiles[0], t / self.tiles[0]);
        });
    }

    /// Whether tile `(tx, ty)` may hold a cell whose normal box meets `[s_lo, s_hi]`: true
    /// once it is kept (its own box then decides); before, false only where the box misses
    /// the bound of its vertices its texels give ([`Self::vertex_bound`]), which holds the
    /// tile's own box: so a query that cannot reach a tile does not build it, and visits
    /// the same cells.
    #[inline]
    fn may_meet(&self, tx: usize, ty: usize, s_lo: DVec2, s_hi: DVec2) -> bool {
        let t = ty * self.tiles[0] + tx;
        if self.store[t].get().is_some() {
            return true;
        }
        let b = self.vertex_bound(tx, ty).map(f64::from);
        s_lo.x <= b[2] && s_hi.x >= b[0] && s_lo.y <= b[3] && s_hi.y >= b[1]
    }

    /// A box `[s_lo, t_lo, s_hi, t_hi]` holding tile `(tx, ty)`'s quantisation reference
    /// [`Tile::bounds`] without building the tile: [`MeshView::block_vertex_bound`] of its
    /// cells, widened by 2e-6 (the reference's own 1e-6, and more), rounded to `f32`
    /// (monotone, so it still holds the reference's `f32` corners); computed on first use
    /// and kept.
    fn vertex_bound(&self, tx: usize, ty: usize) -> [f32; 4] {
        *self.vertex_bounds[ty * self.tiles[0] + tx].get_or_init(|| {
            let (i0, j0) = (tx * TILE, ty * TILE);
            let nx = TILE.min(self.grid.cells[0] - i0);
            let ny = TILE.min(self.grid.cells[1] - j0);
            let b = self.mesh.block_vertex_bound(
                self.grid.origin[0] + i0 as i64,
                self.grid.origin[1] + j0 as i64,
                nx,
                ny,
            );
            [
                (b[0] - 2e-6) as f32,
                (b[1] - 2e-6) as f32,
                (b[2] + 2e-6) as f32,
                (b[3] + 2e-6) as f32,
            ]
        })
    }

    /// Tile `(tx, ty)`: the kept one, else built now and kept if the budget allows.
    fn tile(&self, tx: usize, ty: usize) -> TileRef<'_> {
        let slot = &self.store[ty * self.tiles[0] + tx];
        if let Some(t) = slot.get() {
            return TileRef::Kept(t);
        }
        let tile = self.build_tile(tx, ty);
        let bytes = tile.memory_bytes();
        if !BUDGET.reserve(bytes) {
            return TileRef::Transient(tile);
        }
        match slot.set(tile) {
            Ok(()) => {}
            // Another query kept it first: give the bytes back.
            Err(_) => {
                BUDGET.release(bytes);
            }
        }
        TileRef::Kept(slot.get().expect("the slot was just set"))
    }

    /// The mesh the index covers.
    pub fn mesh(&self) -> &MeshView<Arc<NormalMap>> {
        &self.mesh
    }

    /// First cell index and cell count per axis.
    pub fn cell_range(&self) -> ([i64; 2], [usize; 2]) {
        (self.grid.origin, self.grid.cells)
    }

    /// Heap bytes of the tiles kept so far.
    pub fn memory_bytes(&self) -> usize {
        self.store.len() * std::mem::size_of::<OnceLock<Tile>>()
            + self.vertex_bounds.len() * std::mem::size_of::<OnceLock<[f32; 4]>>()
            + self
                .store
                .iter()
                .filter_map(|t| t.get())
                .map(Tile::memory_bytes)
                .sum::<usize>()
    }

    /// Calls `visit(ci, cj)` (absolute cell indices, before the periodic `shift`) for every
    /// cell that holds a valid vertex, whose texel box, shifted by `shift`, meets `footprint`
    /// and whose normal box meets what `reach` gives over its tile (shifted positions).
    /// Allocation-free once the tiles it touches are built.
    pub fn visit(
        &self,
        shift: DVec2,
        footprint: &impl TexelBoxTest,
        reach: &ReachBox,
        mut visit: impl FnMut(i64, i64),
    ) {
        if !(reach.lo.is_finite() && reach.hi.is_finite()) {
            return;
        }
        let (blo, bhi) = footprint.bounding_box();
        let (i0, i1) = self.grid.cell_span(0, blo.x, bhi.x, shift.x);
        let (j0, j1) = self.grid.cell_span(1, blo.y, bhi.y, shift.y);
        for ty in j0 / TILE..=(j1 - 1) / TILE {
            for tx in i0 / TILE..=(i1 - 1) / TILE {
                let (ci0, cj0) = (tx * TILE, ty * TILE);
                let (ci1, cj1) = (
                    (ci0 + TILE).min(self.grid.cells[0]),
                    (cj0 + TILE).min(self.grid.cells[1]),
                );
                let (x0, x1) = self.grid.axis_extent(0, ci0, ci1);
                let (y0, y1) = self.grid.axis_extent(1, cj0, cj1);
                if !footprint.meets(DVec2::new(x0, y0) + shift, DVec2::new(x1, y1) + shift) {
                    continue;
                }
                let (s_lo, s_hi) =
                    reach.over(DVec2::new(x0, y0) + shift, DVec2::new(x1, y1) + shift);
                if !self.may_meet(tx, ty, s_lo, s_hi) {
                    continue;
                }
                let tile = self.tile(tx, ty);
                let Some(q) = tile.quantise_query(s_lo, s_hi) else {
                    continue;
                };
                tile.visit(q, |local| {
                    let (i, j) = (ci0 + local % TILE, cj0 + local / TILE);
                    let (x0, x1) = self.grid.axis_extent(0, i, i + 1);
                    let (y0, y1) = self.grid.axis_extent(1, j, j + 1);
                    if footprint.meets(DVec2::new(x0, y0) + shift, DVec2::new(x1, y1) + shift) {
                        visit(
                            self.grid.origin[0] + i as i64,
                            self.grid.origin[1] + j as i64,
                        );
                    }
                });
            }
        }
    }

    /// Calls `visit(ci, cj, box)` for every cell with a valid vertex among the `span` cells
    /// per axis from absolute cell `first`, with its normal box `[s_lo, t_lo, s_hi, t_hi]`
    /// as the index holds it (quantised outwards, so it contains the exact box).
    pub fn visit_boxes(
        &self,
        first: [i64; 2],
        span: [usize; 2],
        mut visit: impl FnMut(i64, i64, [f64; 4]),
    ) {
        let o = self.grid.origin;
        let r0 = [0, 1].map(|a| (first[a] - o[a]).max(0) as usize);
        let r1 =
            [0, 1].map(|a| ((first[a] - o[a]).max(0) as usize + span[a]).min(self.grid.cells[a]));
        if r0[0] >= r1[0] || r0[1] >= r1[1] {
            return;
        }
        for ty in r0[1] / TILE..=(r1[1] - 1) / TILE {
            for tx in r0[0] / TILE..=(r1[0] - 1) / TILE {
                let tile = self.tile(tx, ty);
                let b = tile.bounds.map(f64::from);
                let k = tile.scale();
                for (&local, q) in tile.cells.iter().zip(tile.boxes.iter()) {
                    let local = local as usize;
                    let (i, j) = (tx * TILE + local % TILE, ty * TILE + local / TILE);
                    if i < r0[0] || i >= r1[0] || j < r0[1] || j >= r1[1] {
                        continue;
                    }
                    let cell_box = [
                        b[0] + q[0] as f64 / k[0],
                        b[1] + q[1] as f64 / k[1],
                        b[0] + q[2] as f64 / k[0],
                        b[1] + q[3] as f64 / k[1],
                    ];
                    visit(o[0] + i as i64, o[1] + j as i64, cell_box);
                }
            }
        }
    }

    /// Calls `visit(ci, cj)` for every cell whose texel box, shifted by `shift`, meets
    /// `footprint`, whatever its normals (⊥ cells too): the scan the index replaces.
    pub fn visit_all(
        &self,
        shift: DVec2,
        footprint: &impl TexelBoxTest,
        mut visit: impl FnMut(i64, i64),
    ) {
        let (blo, bhi) = footprint.bounding_box();
        let (i0, i1) = self.grid.cell_span(0, blo.x, bhi.x, shift.x);
        let (j0, j1) = self.grid.cell_span(1, blo.y, bhi.y, shift.y);
        for j in j0..j1 {
            let (y0, y1) = self.grid.axis_extent(1, j, j + 1);
            for i in i0..i1 {
                let (x0, x1) = self.grid.axis_extent(0, i, i + 1);
                if footprint.meets(DVec2::new(x0, y0) + shift, DVec2::new(x1, y1) + shift) {
                    visit(
                        self.grid.origin[0] + i as i64,
                        self.grid.origin[1] + j as i64,
                    );
                }
            }
        }
    }

    /// Builds tile `(tx, ty)`: its cells' normal boxes, their Morton order and the tree.
    fn build_tile(&self, tx: usize, ty: usize) -> Tile {
        let k = self.mesh.subdiv();
        let mut found: Vec<(u8, [f64; 4])> = Vec::with_capacity(TILE * TILE);
        let mut bounds = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        let (i0, j0) = (tx * TILE, ty * TILE);
        let nx = TILE.min(self.grid.cells[0] - i0);
        let ny = TILE.min(self.grid.cells[1] - j0);
        let (ci0, cj0) = (
            self.grid.origin[0] + i0 as i64,
            self.grid.origin[1] + j0 as i64,
        );
        let mut add = |li: usize, lj: usize, b: [f64; 4]| {
            bounds = [
                bounds[0].min(b[0]),
                bounds[1].min(b[1]),
                bounds[2].max(b[2]),
                bounds[3].max(b[3]),
            ];
            found.push(((lj * TILE + li) as u8, b));
        };
        if k >= 2 {
            // One vertex grid for the tile: shared edges computed once.
            let mut block = BlockVertices::default();
            self.mesh.block_vertices(ci0, cj0, nx, ny, &mut block);
            for lj in 0..ny {
                for li in 0..nx {
                    if let Some(b) = block.cell_box(li, lj) {
                        add(li, lj, b);
                    }
                }
            }
        } else {
            let mut cv = CellVertices::default();
            for lj in 0..ny {
                for li in 0..nx {
                    if self
                        .mesh
                        .cell_vertices(ci0 + li as i64, cj0 + lj as i64, &mut cv)
                    {
                        add(li, lj, cv.normal_box(4));
                    }
                }
            }
        }
        if found.is_empty() {
            return Tile::empty();
        }
        // f32 bounds widened by 1e-6 (more than an f32 ulp on the disk): the quantisation's
        // reference, shared by build and query, holds every vertex.
        let mut tile = Tile {
            bounds: [
                (bounds[0] - 1e-6) as f32,
                (bounds[1] - 1e-6) as f32,
                (bounds[2] + 1e-6) as f32,
                (bounds[3] + 1e-6) as f32,
            ],
            ..Tile::empty()
        };
        let rb = tile.bounds.map(f64::from);
        let k = tile.scale();
        let q = |v: f64, a: usize, up: bool| quantise((v - rb[a]) * k[a], up);
        // Tree order: the Morton code of the box centre, ties in local order (`found` is in
        // local order). One packed key per cell, `morton · 2⁴⁰ + local · 2³² + box`, sorts
        // in that order with an unstable sort and carries the cell along.
        let mut cells: Vec<u64> = found
            .iter()
            .map(|&(local, b)| {
                let qb = [
                    q(b[0], 0, false),
                    q(b[1], 1, false),
                    q(b[2], 0, true),
                    q(b[3], 1, true),
                ];
                let centre = [
                    ((qb[0] as u16 + qb[2] as u16) / 2) as u8,
                    ((qb[1] as u16 + qb[3] as u16) / 2) as u8,
                ];
                (u64::from(morton(centre[0], centre[1])) << 40)
                    | (u64::from(local) << 32)
                    | u64::from(u32::from_le_bytes(qb))
            })
            .collect();
        cells.sort_unstable();
        let local_of = |key: u64| (key >> 32) as u8;
        let box_of = |key: u64| (key as u32).to_le_bytes();
        let leaves = cells.len().div_ceil(LEAF).next_power_of_two();
        let mut nodes = vec![QEMPTY; 2 * leaves - 1];
        for (leaf, run) in cells.chunks(LEAF).enumerate() {
            nodes[leaves - 1 + leaf] = run.iter().fold(QEMPTY, |acc, &c| union(acc, box_of(c)));
        }
        for node in (0..leaves - 1).rev() {
            nodes[node] = union(nodes[2 * node + 1], nodes[2 * node + 2]);
        }
        nodes.truncate(leaves - 1);
        tile.cells = cells.iter().map(|&c| local_of(c)).collect();
        tile.boxes = cells.iter().map(|&c| box_of(c)).collect();
        tile.nodes = nodes.into_boxed_slice();
        tile
    }
}

/// The union of two quantised boxes.
#[inline]
fn union(a: QBox, b: QBox) -> QBox {
    [
        a[0].min(b[0]),
        a[1].min(b[1]),
        a[2].max(b[2]),
        a[3].max(b[3]),
    ]
}

/// `x` rounded down (`up`: up) to an integer and clamped into `0..=255`, NaN to 0: what
/// `x.floor()` (`x.ceil()`) then `.clamp(0.0, 255.0) as u8` give, without the library calls
/// `floor` and `ceil` are on the baseline x86-64 target (the conversion truncates, which is
/// the floor on `[0, 255]`).
#[inline]
fn quantise(x: f64, up: bool) -> u8 {
    let c = x.clamp(0.0, 255.0);
    let down = c as u8;
    if up && f64::from(down) < c {
        down + 1
    } else {
        down
    }
}

/// The 16-bit Morton code of two 8-bit coordinates.
fn morton(x: u8, y: u8) -> u16 {
    let spread = |v: u8| {
        let mut v = v as u16;
        v = (v | (v << 4)) & 0x0F0F;
        v = (v | (v << 2)) & 0x3333;
        (v | (v << 1)) & 0x5555
    };
    spread(x) | (spread(y) << 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::procedural::{generate, SurfaceKind};

    /// A reach box over a box of positions holds the box at every position in it (sampled on
    /// a grid, corners included) and no more than their union; an unbounded axis with a zero
    /// gradient column leaves the box finite.
    #[test]
    fn reach_box_is_the_union_over_its_positions() {
        let g = DMat2::from_cols(DVec2::new(2e-3, -1e-3), DVec2::new(5e-4, 3e-3));
        let r = ReachBox {
            lo: DVec2::new(-0.01, 0.02),
            hi: DVec2::new(0.01, 0.05),
            g,
            origin: DVec2::new(10.0, 20.0),
        };
        let (p_lo, p_hi) = (DVec2::new(4.0, 25.0), DVec2::new(12.0, 29.0));
        let (lo, hi) = r.over(p_lo, p_hi);
        let (mut ulo, mut uhi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for i in 0..=8 {
            for j in 0..=8 {
                let p = p_lo + (p_hi - p_lo) * DVec2::new(i as f64, j as f64) / 8.0;
                let d = g * (p - r.origin);
                let (a, b) = (r.lo + d, r.hi + d);
                assert!(
                    a.cmpge(lo - 1e-15).all() && b.cmple(hi + 1e-15).all(),
                    "{p}"
                );
                (ulo, uhi) = (ulo.min(a), uhi.max(b));
            }
        }
        assert!((lo - ulo).abs().max_element() < 1e-15 && (hi - uhi).abs().max_element() < 1e-15);
        assert_eq!(
            ReachBox::constant(r.lo, r.hi).over(p_lo, p_hi),
            (r.lo, r.hi)
        );
        let along_x = ReachBox {
            g: DMat2::from_cols(DVec2::ZERO, DVec2::new(1e-3, 2e-3)),
            ..r
        };
        let (lo, hi) = along_x.over(
            DVec2::new(f64::NEG_INFINITY, 25.0),
            DVec2::new(f64::INFINITY, 29.0),
        );
        assert!(lo.is_finite() && hi.is_finite(), "{lo} {hi}");
        assert!((lo.y - (r.lo.y + 2e-3 * 5.0)).abs() < 1e-15, "{lo}");
    }

    /// An axis box as a footprint test.
    struct BoxTest(DVec2, DVec2);

    impl TexelBoxTest for BoxTest {
        fn meets(&self, lo: DVec2, hi: DVec2) -> bool {
            lo.x <= self.1.x && hi.x >= self.0.x && lo.y <= self.1.y && hi.y >= self.0.y
        }
        fn bounding_box(&self) -> (DVec2, DVec2) {
            (self.0, self.1)
        }
    }

    /// Every cell whose vertex box meets the query is reported, once; on a rough map most
    /// cells of the footprint are not.
    #[test]
    fn reports_every_cell_that_can_reach_s_and_prunes_the_rest() {
        let base = generate(SurfaceKind::Rough, 96, 80, 2);
        for addressing in [Addressing::Wrap, Addressing::Clamp] {
            let map = Arc::new(base.clone().with_addressing(addressing));
            let mesh = MeshView::new(map.clone(), 4).unwrap();
            let index = NormalIndex::new(mesh.clone());
            let (origin, cells) = index.cell_range();
            let mut cv = CellVertices::default();
            let boxes: Vec<Option<[f64; 4]>> = (0..cells[0] * cells[1])
                .map(|c| {
                    let (ci, cj) = (
                        origin[0] + (c % cells[0]) as i64,
                        origin[1] + (c / cells[0]) as i64,
                    );
                    mesh.cell_vertices(ci, cj, &mut cv).then(|| {
                        let mut b = [9.0f64, 9.0, -9.0, -9.0];
                        for v in cv.n[..25].iter() {
                            b = [b[0].min(v.x), b[1].min(v.y), b[2].max(v.x), b[3].max(v.y)];
                        }
                        b
                    })
                })
                .collect();
            let (mut reported_total, mut in_box_total) = (0, 0);
            for (q, (c, half, s, r)) in [
                (DVec2::new(40.0, 30.0), 9.0, DVec2::new(0.1, -0.2), 0.01),
                (DVec2::new(3.0, 77.0), 30.0, DVec2::new(-0.3, 0.05), 0.002),
                (DVec2::new(-20.0, 50.0), 25.0, DVec2::new(0.0, 0.0), 0.05),
            ]
            .into_iter()
            .enumerate()
            {
                let test = BoxTest(c - DVec2::splat(half), c + DVec2::splat(half));
                let (slo, shi) = (s - DVec2::splat(r), s + DVec2::splat(r));
                let mut seen = vec![0u8; cells[0] * cells[1]];
                index.visit(
                    DVec2::ZERO,
                    &test,
                    &ReachBox::constant(slo, shi),
                    |ci, cj| {
                        let c = (cj - origin[1]) as usize * cells[0] + (ci - origin[0]) as usize;
                        seen[c] += 1;
                    },
                );
                for (c, b) in boxes.iter().enumerate() {
                    let (i, j) = (c % cells[0], c / cells[0]);
                    let (x0, x1) = index.grid.axis_extent(0, i, i + 1);
                    let (y0, y1) = index.grid.axis_extent(1, j, j + 1);
                    let in_box = test.meets(DVec2::new(x0, y0), DVec2::new(x1, y1));
                    let normal = b.is_some_and(|b| {
                        b[0] <= shi.x && b[2] >= slo.x && b[1] <= shi.y && b[3] >= slo.y
                    });
                    assert!(seen[c] <= 1, "query {q}: cell {c} reported twice");
                    if in_box && normal {
                        assert_eq!(seen[c], 1, "{addressing:?} query {q}: cell {c} missed");
                    }
                    if seen[c] == 1 {
                        assert!(in_box && b.is_some(), "query {q}: cell {c} outside");
                    }
                    reported_total += seen[c] as usize;
                    in_box_total += usize::from(in_box);
                }
            }
            assert!(
                reported_total * 4 < in_box_total,
                "{addressing:?}: {reported_total} of {in_box_total} cells reported"
            );
        }
    }

    /// The quantisation without `floor`/`ceil` rounds as they do, at the ends, between
    /// integers, on them and for non-finite values.
    #[test]
    fn quantise_rounds_as_floor_and_ceil() {
        let reference = |x: f64, up: bool| {
            let r = if up { x.ceil() } else { x.floor() };
            r.clamp(0.0, 255.0) as u8
        };
        let mut xs = vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            0.0,
            -1e-300,
            1e-300,
            254.999_999_999,
            255.0,
            255.000_001,
            1e20,
        ];
        xs.extend((-40..=2600).map(|i| i as f64 * 0.1 + 1e-9 * (i % 3) as f64));
        for x in xs {
            for up in [false, true] {
                assert_eq!(quantise(x, up), reference(x, up), "{x} up={up}");
            }
        }
    }

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(0b11, 0), 0b0101);
        assert_eq!(morton(0, 0b11), 0b1010);
        assert_eq!(morton(255, 255), u16::MAX);
    }
}
