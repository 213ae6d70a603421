//! Min–max quadtree over mesh cells (docs/design.md §5.4; the dropped mass: §4.1): bounds only, no vertex values.
//!
//! Leaves are tiles of `LEAF × LEAF` cells; every node stores the min/max of `s` and `t` over
//! the valid vertices of its cells (f32, rounded outwards by 1e-6), empty when all are ⊥.
//! Levels form a pyramid up to one root; a node's texel box follows from its level and index.
//!
//! **Dropped mass.** A query keeps every triangle whose texel box meets the footprint box
//! `c ± κp·√diag Σ` and the slab box `|uᵢ·(x − c)| ≤ κp·σᵢ` along Σ's eigenvectors, and
//! whose normal box meets `s ± κr·σr`. Everything dropped lies outside one of those boxes, so
//! with `Q(κ) = ½ erfc(κ/√2)`:
//! - the footprint mass outside one box is at most `4 Q(κp) = 2·(1 − erf(κp/√2))`, so
//!   outside the axis box or the slab box at most `8 Q(κp)`;
//! - pointwise, `0 ≤ D − D_pruned ≤ [8 Q(κp) + exp(−κr²/2)] / (2π σr²)`;
//! - integrated over `s`, `0 ≤ ∫ (D − D_pruned) ds ≤ 8 Q(κp) + 4 Q(κr)`
//!   (3.4e-6 for κ = 5, 0.016 for κ = 3, 1.5e-11 for κ = 7).
//!
//! Clamp addressing's constant outer ring is stretched to `c ± 40·√diag Σ`, so beyond the
//! map edge nothing is dropped.

use crate::ndf::mesh::{CellVertices, MeshView};
use crate::ndf::normal_map::NormalMap;
use glam::DVec2;
use rayon::prelude::*;
use std::ops::Deref;

/// Cells per leaf side.
pub const LEAF: usize = 1;

/// Normal-space bounds `[s_min, t_min, s_max, t_max]`.
type Bounds = [f32; 4];
const EMPTY: Bounds = [
    f32::INFINITY,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::NEG_INFINITY,
];

#[derive(Clone, Debug)]
struct Level {
    width: usize,
    height: usize,
    bounds: Vec<Bounds>,
}

use crate::ndf::map::index::CellGrid;
pub use crate::ndf::map::index::TexelBoxTest;

/// The min–max quadtree of one mesh.
#[derive(Clone, Debug)]
pub struct Hierarchy {
    grid: CellGrid,
    levels: Vec<Level>,
}

impl Hierarchy {
    /// Builds the tree for `mesh` (parallel over leaf rows).
    pub fn build<M: Deref<Target = NormalMap> + Sync>(mesh: &MeshView<M>) -> Self {
        let map = mesh.map();
        let grid = CellGrid::of(map);
        let (cell_origin, cells) = (grid.origin, grid.cells);
        let k = mesh.subdiv();
        let nv = (k + 1) * (k + 1);
        let lw = cells[0].div_ceil(LEAF);
        let lh = cells[1].div_ceil(LEAF);
        let mut leaves = vec![EMPTY; lw * lh];
        leaves.par_chunks_mut(lw).enumerate().for_each(|(ly, row)| {
            let mut cv = CellVertices::default();
            for (lx, out) in row.iter_mut().enumerate() {
                let mut b = [
                    f64::INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NEG_INFINITY,
                ];
                for dy in 0..LEAF {
                    for dx in 0..LEAF {
                        let (i, j) = (lx * LEAF + dx, ly * LEAF + dy);
                        if i >= cells[0] || j >= cells[1] {
                            continue;
                        }
                        let ci = cell_origin[0] + i as i64;
                        let cj = cell_origin[1] + j as i64;
                        if !mesh.cell_vertices(ci, cj, &mut cv) {
                            continue;
                        }
                        let c = cv.normal_box(nv);
                        b = [
                            b[0].min(c[0]),
                            b[1].min(c[1]),
                            b[2].max(c[2]),
                            b[3].max(c[3]),
                        ];
                    }
                }
                if b[0] <= b[2] {
                    *out = [
                        (b[0] - 1e-6) as f32,
                        (b[1] - 1e-6) as f32,
                        (b[2] + 1e-6) as f32,
                        (b[3] + 1e-6) as f32,
                    ];
                }
            }
        });
        let mut levels = vec![Level {
            width: lw,
            height: lh,
            bounds: leaves,
        }];
        while {
            let l = levels.last().unwrap();
            l.width > 1 || l.height > 1
        } {
            let prev = levels.last().unwrap();
            let (pw, ph) = (prev.width.div_ceil(2), prev.height.div_ceil(2));
            let mut bounds = vec![EMPTY; pw * ph];
            for y in 0..ph {
                for x in 0..pw {
                    let mut b = EMPTY;
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let (cx, cy) = (2 * x + dx, 2 * y + dy);
                        if cx < prev.width && cy < prev.height {
                            let c = prev.bounds[cy * prev.width + cx];
                            b = [
                                b[0].min(c[0]),
                                b[1].min(c[1]),
                                b[2].max(c[2]),
                                b[3].max(c[3]),
                            ];
                        }
                    }
                    bounds[y * pw + x] = b;
                }
            }
            levels.push(Level {
                width: pw,
                height: ph,
                bounds,
            });
        }
        Hierarchy { grid, levels }
    }

    /// Heap bytes held by the tree.
    pub fn memory_bytes(&self) -> usize {
        self.levels
            .iter()
            .map(|l| l.bounds.len() * std::mem::size_of::<Bounds>())
            .sum::<usize>()
            + self.levels.len() * std::mem::size_of::<Level>()
    }

    /// First cell index and cell count per axis.
    pub fn cell_range(&self) -> ([i64; 2], [usize; 2]) {
        (self.grid.origin, self.grid.cells)
    }

    /// Calls `visit(ci, cj)` for every cell (absolute index, before any periodic shift) whose
    /// node chain passes both tests: the texel box shifted by `shift` meets `footprint`, and
    /// the normal box meets `[s_lo, s_hi]`. Allocation-free.
    pub fn visit(
        &self,
        shift: DVec2,
        footprint: &impl TexelBoxTest,
        s_lo: DVec2,
        s_hi: DVec2,
        visit: impl FnMut(i64, i64),
    ) {
        self.visit_nodes(shift, footprint, s_lo, s_hi, |_| NodeAction::Descend, visit);
    }
}

/// What a level-of-detail traversal does with a node that passed both tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeAction {
    /// The caller integrated the node as a whole: skip its children.
    Taken,
    /// Descend into the children (cells, at the leaves).
    Descend,
}

/// One node as [`Hierarchy::visit_nodes`] reports it: level (0 = leaves), index within the
/// level and its texel box (shifted; clamp's outer ring reaches ±∞).
#[derive(Clone, Copy, Debug)]
pub struct NodeRef {
    /// Level, 0 for the leaves.
    pub level: usize,
    /// Index of the node within its level, row-major.
    pub index: usize,
    /// Lower corner of the node's texel box, shifted.
    pub lo: DVec2,
    /// Upper corner of the node's texel box, shifted.
    pub hi: DVec2,
}

impl Hierarchy {
    /// Number of levels (leaves are level 0).
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }

    /// Width and height (nodes) of `level`.
    pub fn level_size(&self, level: usize) -> (usize, usize) {
        let l = &self.levels[level];
        (l.width, l.height)
    }

    /// Relative cell ranges `i0..i1`, `j0..j1` of node `(x, y)` at `level`.
    pub fn node_cells(&self, level: usize, x: usize, y: usize) -> ([usize; 2], [usize; 2]) {
        let span = LEAF << level;
        let (i0, j0) = (x * span, y * span);
        (
            [i0, (i0 + span).min(self.grid.cells[0])],
            [j0, (j0 + span).min(self.grid.cells[1])],
        )
    }

    /// Like [`Hierarchy::visit`], but every node that passes both tests is first offered to
    /// `node`; when it answers [`NodeAction::Taken`] its subtree is skipped. Cells of leaves
    /// that were not taken go to `cell(ci, cj)`. Allocation-free.
    pub fn visit_nodes(
        &self,
        shift: DVec2,
        footprint: &impl TexelBoxTest,
        s_lo: DVec2,
        s_hi: DVec2,
        mut node: impl FnMut(NodeRef) -> NodeAction,
        mut cell: impl FnMut(i64, i64),
    ) {
        let top = self.levels.len() - 1;
        let mut stack = [(0u8, 0u32, 0u32); 128];
        stack[0] = (top as u8, 0, 0);
        let mut len = 1;
        let (slo, shi) = (s_lo.as_vec2(), s_hi.as_vec2());
        while len > 0 {
            len -= 1;
            let (l, x, y) = stack[len];
            let level = &self.levels[l as usize];
            let index = y as usize * level.width + x as usize;
            let b = level.bounds[index];
            if b[0] > shi.x || b[2] < slo.x || b[1] > shi.y || b[3] < slo.y {
                continue;
            }
            let ([i0, i1], [j0, j1]) = self.node_cells(l as usize, x as usize, y as usize);
            let (x0, x1) = self.grid.axis_extent(0, i0, i1);
            let (y0, y1) = self.grid.axis_extent(1, j0, j1);
            let (lo, hi) = (DVec2::new(x0, y0) + shift, DVec2::new(x1, y1) + shift);
            if !footprint.meets(lo, hi) {
                continue;
            }
            let r = NodeRef {
                level: l as usize,
                index,
                lo,
                hi,
            };
            if node(r) == NodeAction::Taken {
                continue;
            }
            if l == 0 {
                for j in j0..j1 {
                    for i in i0..i1 {
                        cell(
                            self.grid.origin[0] + i as i64,
                            self.grid.origin[1] + j as i64,
                        );
                    }
                }
                continue;
            }
            let child = &self.levels[l as usize - 1];
            for (dx, dy) in [(1, 1), (0, 1), (1, 0), (0, 0)] {
                let (cx, cy) = (2 * x + dx, 2 * y + dy);
                if (cx as usize) < child.width && (cy as usize) < child.height {
                    stack[len] = (l - 1, cx, cy);
                    len += 1;
                }
            }
        }
    }
}
