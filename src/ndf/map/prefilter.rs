//! The prefiltered pyramid: the interpolant's triangles merged, per node of a pyramid over the
//! mesh cells, into Gaussian lobes in position × normal, so a footprint of many texels sums a
//! bounded number of lobes at the level matching its size instead of its triangles.
//!
//! **Lobes.** Each valid triangle (DESIGN.md §2) is an affine map from a triangle in texel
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
//! [`LAST_LEVEL`], grouped in super-tiles of [`SUPER`] cells (a node never straddles two).
//! The cells are a wrap map's `W × H` from cell 0 (periodic) or a clamp map's `(W + 1)²`
//! from cell −1 (the map and its half-texel border; clamp's stretched outer ring is not
//! covered, so footprints reaching it are answered by the triangle methods). In a node the
//! lobes are sorted by key and cut into groups of [`GROUP`] with the union of their supports,
//! so a query prunes by normal inside a node.
//!
//! **Split triangles.** A triangle whose normals span more than `2w` is integrated as `m²`
//! sub-triangles (`m ≤ 4`), so fewer lobes merge normals far wider than `σr`; a cell whose
//! vertex normals span at most `2w` is one element (the sum of its triangles' moments).
//!
//! **Lazy and bounded.** A super-tile (all its levels) is built on first touch: its cells'
//! vertices and triangles once (levels from 4 cells up, the finest two dropped after use),
//! then each level from the one below; about 6–15 µs per cell on one core (more where more triangles split). The super-tiles
//! every pyramid keeps are bounded by [`set_prefilter_memory_budget`] (default
//! [`DEFAULT_PREFILTER_BUDGET`]); beyond it a query that would read a new super-tile is
//! answered by the triangle methods.

use crate::ndf::map::budget::MemoryBudget;
use crate::ndf::map::index::CellGrid;
use crate::ndf::mesh::{CellVertices, MeshView};
use crate::ndf::normal_map::{Addressing, NormalMap};
use glam::DVec2;
use std::sync::{Arc, OnceLock};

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

/// Cells per super-tile side (the largest node).
pub const SUPER: usize = 128;
/// The finest level built: nodes of `2^2 = 4` cells per side.
const BUILD_LEVEL: u32 = 2;
/// The finest level kept: nodes of `2^4 = 16` cells per side (finer ones hold nearly a lobe
/// per triangle and would cost more memory than the triangles save time).
pub const FIRST_LEVEL: u32 = 4;
/// The coarsest level: nodes of `2^7 = 128` cells (one super-tile).
pub const LAST_LEVEL: u32 = 7;
/// Lobes per pruning group inside a node.
pub const GROUP: usize = 8;
/// A triangle whose normals span more than this many class-0 bins is split.
const SPLIT_WIDTH: f64 = 2.0;
/// Most sub-triangles per side of a split triangle.
const MAX_SPLIT: usize = 4;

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

/// All kept levels of one super-tile.
#[derive(Debug)]
struct SuperTile {
    levels: Vec<Level>,
}

impl SuperTile {
    fn bytes(&self) -> usize {
        self.levels
            .iter()
            .map(|l| {
                l.lobes.capacity() * std::mem::size_of::<Lobe>()
                    + (l.groups.capacity() + l.node_box.capacity()) * 16
                    + (l.lobe_start.capacity() + l.group_start.capacity()) * 4
            })
            .sum()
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
    mesh: MeshView<Arc<NormalMap>>,
    /// Bin width `w` of class 0, disk units.
    bin: f64,
    /// First cell per axis.
    origin: [i64; 2],
    /// Cells per axis.
    cells: [usize; 2],
    /// Super-tiles per row.
    supers_x: usize,
    supers: Vec<OnceLock<SuperTile>>,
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
    /// The (empty, lazily built) pyramid of `mesh` with class-0 bin width `bin` (disk
    /// units, in `[2⁻²⁴, 1]`).
    pub fn new(mesh: MeshView<Arc<NormalMap>>, bin: f64) -> Self {
        let grid = CellGrid::of(mesh.map());
        let (origin, cells) = match grid.addressing {
            Addressing::Wrap => (grid.origin, grid.cells),
            Addressing::Clamp => (
                [grid.origin[0] + 1, grid.origin[1] + 1],
                [grid.cells[0] - 2, grid.cells[1] - 2],
            ),
        };
        let supers_x = cells[0].div_ceil(SUPER);
        let supers_y = cells[1].div_ceil(SUPER);
        PrefilteredPyramid {
            mesh,
            bin: bin.clamp(2f64.powi(-24), 1.0),
            origin,
            cells,
            supers_x,
            supers: (0..supers_x * supers_y).map(|_| OnceLock::new()).collect(),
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

    /// Bytes of the super-tiles built so far.
    pub fn memory_bytes(&self) -> usize {
        self.supers
            .iter()
            .filter_map(|s| s.get())
            .map(SuperTile::bytes)
            .sum()
    }

    /// The lobes of node `(i, j)` at `level` (`FIRST_LEVEL..=LAST_LEVEL`, indices within
    /// [`Self::nodes`]), building its super-tile on first touch; `None` when it is not built
    /// and the process's budget ([`set_prefilter_memory_budget`]) is spent.
    pub fn node(&self, level: u32, i: usize, j: usize) -> Option<NodeLobes<'_>> {
        let per = SUPER >> level;
        let st = self.super_tile((j / per) * self.supers_x + i / per)?;
        let l = &st.levels[(level - FIRST_LEVEL) as usize];
        let n = (j % per) * l.width + i % per;
        let (a, b) = (l.lobe_start[n] as usize, l.lobe_start[n + 1] as usize);
        let (ga, gb) = (l.group_start[n] as usize, l.group_start[n + 1] as usize);
        Some(NodeLobes {
            bounds: l.node_box[n],
            groups: &l.groups[ga..gb],
            lobes: &l.lobes[a..b],
        })
    }

    fn super_tile(&self, index: usize) -> Option<&SuperTile> {
        let slot = &self.supers[index];
        if let Some(st) = slot.get() {
            return Some(st);
        }
        if !BUDGET.has_room() {
            return None;
        }
        Some(slot.get_or_init(|| {
            let st = self.build_super(index);
            BUDGET.take(st.bytes());
            st
        }))
    }

    /// Key of an element with normal box width `width` and mean normal `mean`.
    fn key(&self, width: f64, mean: DVec2) -> u64 {
        let mut class = 0u32;
        let mut w = self.bin;
        while width > w && class < 30 {
            w *= 2.0;
            class += 1;
        }
        let b = |v: f64| ((v / w).floor() as i64 + (1 << 25)).clamp(0, (1 << 26) - 1) as u64;
        (u64::from(class) << 52) | (b(mean.y) << 26) | b(mean.x)
    }

    fn build_super(&self, index: usize) -> SuperTile {
        let (sx, sy) = (index % self.supers_x, index / self.supers_x);
        let c0 = [
            self.origin[0] + (sx * SUPER) as i64,
            self.origin[1] + (sy * SUPER) as i64,
        ];
        let span = [
            (self.cells[0] - sx * SUPER).min(SUPER),
            (self.cells[1] - sy * SUPER).min(SUPER),
        ];
        // Texel position of the super-tile's first cell corner: moments are relative to it.
        let offset = DVec2::new(c0[0] as f64 + 0.5, c0[1] as f64 + 0.5);
        let h0 = 1usize << BUILD_LEVEL;
        let (nw, nh) = (span[0].div_ceil(h0), span[1].div_ceil(h0));
        let mut cv = CellVertices::default();
        let mut nodes: Vec<Vec<Moments>> = Vec::with_capacity(nw * nh);
        let mut acc = Accumulator::default();
        let mut cell = Vec::new();
        for nj in 0..nh {
            for ni in 0..nw {
                for cj in nj * h0..((nj + 1) * h0).min(span[1]) {
                    for ci in ni * h0..((ni + 1) * h0).min(span[0]) {
                        cell.clear();
                        self.cell_moments(
                            c0[0] + ci as i64,
                            c0[1] + cj as i64,
                            DVec2::new(ci as f64, cj as f64),
                            &mut cv,
                            &mut cell,
                        );
                        for m in &cell {
                            acc.add(m);
                        }
                    }
                }
                nodes.push(acc.take());
            }
        }
        let mut levels = Vec::new();
        let (mut w, mut h) = (nw, nh);
        for level in BUILD_LEVEL + 1..=LAST_LEVEL {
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
                levels.push(finish(&nodes, w, offset));
            }
        }
        SuperTile { levels }
    }

    /// Appends the elements of cell `(ci, cj)` whose corner is at `corner` (relative to the
    /// super-tile origin): one for a flat cell, else one per valid triangle.
    fn cell_moments(
        &self,
        ci: i64,
        cj: i64,
        corner: DVec2,
        cv: &mut CellVertices,
        out: &mut Vec<Moments>,
    ) {
        if !self.mesh.cell_vertices(ci, cj, cv) {
            return;
        }
        let k = self.mesh.subdiv();
        let stride = k + 1;
        let count = stride * stride;
        let all_valid = cv.valid[..count].iter().all(|&v| v);
        let b = cv.normal_box(count);
        let width = (b[2] - b[0]).max(b[3] - b[1]);
        if all_valid && width <= self.bin / 8.0 {
            out.push(self.flat_cell(cv, k, corner, b));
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
                    if narrow {
                        let t = self.triangle(pos, n, area);
                        match sum.as_mut() {
                            Some(m) => m.merge(&t),
                            None => sum = Some(t),
                        }
                    } else {
                        self.split_triangle(pos, n, area, out);
                    }
                }
            }
        }
        if let Some(mut m) = sum {
            let mean = DVec2::new(m.first[2], m.first[3]) / m.mass;
            m.key = self.key(width, mean);
            out.push(m);
        }
    }

    /// Appends a triangle as `m²` sub-triangles (`m` from its normal width relative to the
    /// split width, at most [`MAX_SPLIT`]), so each is narrow enough for its Gaussian.
    fn split_triangle(&self, y: [DVec2; 3], n: [DVec2; 3], area: f64, out: &mut Vec<Moments>) {
        let lo = n[0].min(n[1]).min(n[2]);
        let hi = n[0].max(n[1]).max(n[2]);
        let width = (hi - lo).max_element();
        let m = ((width / (SPLIT_WIDTH * self.bin)).ceil() as usize).clamp(1, MAX_SPLIT);
        if m == 1 {
            out.push(self.triangle(y, n, area));
            return;
        }
        let inv = 1.0 / m as f64;
        let sub = area * inv * inv;
        // Barycentric grid: point (a, b) = v0 + a/m (v1 − v0) + b/m (v2 − v0).
        let at = |a: usize, b: usize| {
            let (u, v) = (a as f64 * inv, b as f64 * inv);
            (
                y[0] + (y[1] - y[0]) * u + (y[2] - y[0]) * v,
                n[0] + (n[1] - n[0]) * u + (n[2] - n[0]) * v,
            )
        };
        for b in 0..m {
            for a in 0..m - b {
                let (p0, p1, p2) = (at(a, b), at(a + 1, b), at(a, b + 1));
                out.push(self.triangle([p0.0, p1.0, p2.0], [p0.1, p1.1, p2.1], sub));
                if a + b + 1 < m {
                    let p3 = at(a + 1, b + 1);
                    out.push(self.triangle([p1.0, p3.0, p2.0], [p1.1, p3.1, p2.1], sub));
                }
            }
        }
    }

    /// The moments of one triangle (positions `y`, normals `n`, area `area`).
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
        let mean = DVec2::new(s[2], s[3]) * (1.0 / 3.0);
        let a3 = area / 3.0;
        Moments {
            key: self.key((hi - lo).max_element(), mean),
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

/// One level from its nodes' merged moments (`width` nodes per row).
fn finish(nodes: &[Vec<Moments>], width: usize, offset: DVec2) -> Level {
    let mut level = Level {
        width,
        ..Level::default()
    };
    level.lobe_start.reserve_exact(nodes.len() + 1);
    level.group_start.reserve_exact(nodes.len() + 1);
    let total: usize = nodes.iter().map(Vec::len).sum();
    level.lobes.reserve_exact(total);
    level.lobe_start.push(0);
    level.group_start.push(0);
    let empty = [
        f32::INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NEG_INFINITY,
    ];
    let union = |a: [f32; 4], b: [f32; 4]| {
        [
            a[0].min(b[0]),
            a[1].min(b[1]),
            a[2].max(b[2]),
            a[3].max(b[3]),
        ]
    };
    for list in nodes {
        let mut node = empty;
        for chunk in list.chunks(GROUP) {
            let mut g = empty;
            for m in chunk {
                level.lobes.push(m.lobe(offset));
                g = union(g, m.support);
            }
            level.groups.push(g);
            node = union(node, g);
        }
        level.node_box.push(node);
        level.lobe_start.push(level.lobes.len() as u32);
        level.group_start.push(level.groups.len() as u32);
    }
    level
}
