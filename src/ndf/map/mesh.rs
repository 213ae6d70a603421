//! The piecewise-linear normal field `n(x)` of docs/design.md §2.3, computed on demand from texels.
//!
//! Cells: cell `(ci, cj)` (any integers; lookups go through the map's addressing) spans
//! `[ci + 0.5, ci + 1.5] × [cj + 0.5, cj + 1.5]` texels, between four texel centres. It holds
//! `k × k` sub-cells with vertices at `(ci + 0.5 + a/k, cj + 0.5 + b/k)`, `a, b ∈ 0..=k`, each
//! split along the diagonal from `(x1, y0)` to `(x0, y1)` into
//! `{(x0,y0), (x1,y0), (x0,y1)}` and `{(x1,y0), (x1,y1), (x0,y1)}`. Vertex values are the
//! uniform Catmull–Rom bicubic of `s` and `t` over texel centres, clamped into the disk of
//! radius `1 − 1e-6`. Validity: with `k = 1` a vertex is its own texel; with `k > 1` every
//! vertex of a cell is ⊥ when any of the cell's 4×4 stencil texels is ⊥.

use crate::ndf::normal_map::{NormalMap, Texel};
use glam::DVec2;
use std::ops::Deref;

/// Largest supported subdivision `k`.
pub const MAX_SUBDIV: usize = 8;
/// Vertices per cell at most, `(MAX_SUBDIV + 1)²`.
pub const MAX_CELL_VERTICES: usize = (MAX_SUBDIV + 1) * (MAX_SUBDIV + 1);
/// Largest disk radius of a vertex value.
pub const MAX_DISK_RADIUS: f64 = 1.0 - 1e-6;

/// How far a vertex value can lie outside the range of its cell's stencil texels, as a
/// fraction of that range, per axis: the tensor weights `w_a[l] w_b[m]` sum to 1 and their
/// negative ones to at least `1 − (P² + N²)`, with `P = 1 + u(1 − u)/2 ≤ 1.125` and
/// `N = u(1 − u)/2 ≤ 0.125` the sums of the positive and of the negative one-dimensional
/// weights' magnitudes at `u = ½`: `1.125² + 0.125² − 1 = 0.28125`.
pub const CATMULL_ROM_OVERSHOOT: f64 = 0.28125;

/// Uniform Catmull–Rom weights for the points at −1, 0, 1, 2 evaluated at `u ∈ [0, 1]`.
#[inline]
pub fn catmull_rom_weights(u: f64) -> [f64; 4] {
    let (u2, u3) = (u * u, u * u * u);
    [
        0.5 * (-u3 + 2.0 * u2 - u),
        0.5 * (3.0 * u3 - 5.0 * u2 + 2.0),
        0.5 * (-3.0 * u3 + 4.0 * u2 + u),
        0.5 * (u3 - u2),
    ]
}

/// Clamps a disk point into radius [`MAX_DISK_RADIUS`].
#[inline]
pub fn clamp_to_disk(v: DVec2) -> DVec2 {
    if outside_disk(v) {
        v * (MAX_DISK_RADIUS / v.length_squared().sqrt())
    } else {
        v
    }
}

/// Whether [`clamp_to_disk`] moves `v` (false for NaN).
#[inline]
fn outside_disk(v: DVec2) -> bool {
    v.length_squared() > MAX_DISK_RADIUS * MAX_DISK_RADIUS
}

/// [`clamp_to_disk`] on every point of `row`, for rows of vertex values computed unclamped:
/// the test per point is a comparison the compiler vectorises, the clamp itself (a square
/// root and a division, which it would otherwise compute for every point and discard)
/// runs only in the rare row that needs it. The same values as clamping each point as it
/// is computed.
#[inline]
fn clamp_row_to_disk(row: &mut [DVec2]) {
    if row.iter().fold(false, |any, &v| any | outside_disk(v)) {
        for v in row {
            *v = clamp_to_disk(*v);
        }
    }
}

/// Widens the normal box `b = [min s, min t, max s, max t]` to hold `v`. A NaN component
/// leaves its bounds as they are, as `f64::min`/`f64::max` would with a non-NaN bound, in
/// one comparison per bound instead of their NaN-aware sequence.
#[inline]
fn widen_box(b: &mut [f64; 4], v: DVec2) {
    b[0] = if v.x < b[0] { v.x } else { b[0] };
    b[1] = if v.y < b[1] { v.y } else { b[1] };
    b[2] = if v.x > b[2] { v.x } else { b[2] };
    b[3] = if v.y > b[3] { v.y } else { b[3] };
}

/// The vertex values of one cell, row-major: vertex `(a, b)` at index `b·(k+1) + a`.
#[derive(Clone, Debug)]
pub struct CellVertices {
    /// Vertex values (disk units); meaningless where `valid` is false.
    pub n: [DVec2; MAX_CELL_VERTICES],
    /// Whether each vertex is valid.
    pub valid: [bool; MAX_CELL_VERTICES],
}

impl CellVertices {
    /// The box `[min s, min t, max s, max t]` of the valid ones among the first `count`
    /// vertices' normals; empty (`min > max`) when none is valid.
    pub fn normal_box(&self, count: usize) -> [f64; 4] {
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for (&n, _) in self.n[..count]
            .iter()
            .zip(&self.valid[..count])
            .filter(|(_, &valid)| valid)
        {
            widen_box(&mut b, n);
        }
        b
    }
}

/// The vertices of a block of cells on one grid, shared between neighbouring cells
/// ([`MeshView::block_vertices`]); reusable between blocks.
#[derive(Clone, Debug, Default)]
pub struct BlockVertices {
    k: usize,
    /// Cells across and down.
    cells: [usize; 2],
    /// Vertex values, row-major over `(nx·k + 1) × (ny·k + 1)`.
    n: Vec<DVec2>,
    /// Per cell, row-major: whether its vertices are valid (all or none, `k ≥ 2`).
    valid: Vec<bool>,
}

impl BlockVertices {
    /// The normal box `[min s, min t, max s, max t]` of local cell `(li, lj)`'s vertices, or
    /// `None` when the cell is ⊥: the box [`CellVertices::normal_box`] gives for it.
    pub fn cell_box(&self, li: usize, lj: usize) -> Option<[f64; 4]> {
        let [nx, _] = self.cells;
        if !self.valid[lj * nx + li] {
            return None;
        }
        let (k, vw) = (self.k, nx * self.k + 1);
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for r in lj * k..=lj * k + k {
            for &n in &self.n[r * vw + li * k..=r * vw + li * k + k] {
                widen_box(&mut b, n);
            }
        }
        Some(b)
    }
}

impl Default for CellVertices {
    fn default() -> Self {
        CellVertices {
            n: [DVec2::ZERO; MAX_CELL_VERTICES],
            valid: [false; MAX_CELL_VERTICES],
        }
    }
}

/// Error for an unsupported subdivision.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SubdivisionError(pub u32);

impl std::fmt::Display for SubdivisionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "subdivision k = {} is outside 1..={MAX_SUBDIV}", self.0)
    }
}

impl std::error::Error for SubdivisionError {}

/// A view of a normal map as the triangle mesh of docs/design.md §2.3, with vertex values computed
/// on demand (no stored mesh). `M` is `&NormalMap`, `Arc<NormalMap>` or anything that derefs
/// to a map.
#[derive(Clone, Debug)]
pub struct MeshView<M: Deref<Target = NormalMap>> {
    map: M,
    k: usize,
    /// Catmull–Rom weights at the `k + 1` vertex fractions `a / k`.
    weights: [[f64; 4]; MAX_SUBDIV + 1],
}

impl<M: Deref<Target = NormalMap>> MeshView<M> {
    /// A mesh with subdivision `k ∈ 1..=MAX_SUBDIV`.
    pub fn new(map: M, k: u32) -> Result<Self, SubdivisionError> {
        if k == 0 || k as usize > MAX_SUBDIV {
            return Err(SubdivisionError(k));
        }
        let k = k as usize;
        let mut weights = [[0.0; 4]; MAX_SUBDIV + 1];
        for (a, w) in weights.iter_mut().enumerate().take(k + 1) {
            *w = catmull_rom_weights(a as f64 / k as f64);
        }
        Ok(MeshView { map, k, weights })
    }

    /// The underlying map.
    pub fn map(&self) -> &NormalMap {
        &self.map
    }

    /// Subdivision `k`.
    pub fn subdiv(&self) -> usize {
        self.k
    }

    #[inline]
    fn texel_value(&self, i: i64, j: i64) -> Option<DVec2> {
        match self.map.texel(i, j) {
            Texel::Valid([s, t]) => Some(DVec2::new(s as f64, t as f64)),
            Texel::Invalid => None,
        }
    }

    /// Loads the 4×4 stencil of cell `(ci, cj)` (texels `ci−1..=ci+2`, `cj−1..=cj+2`);
    /// `None` if any is ⊥.
    #[inline]
    fn stencil(&self, ci: i64, cj: i64) -> Option<[[DVec2; 4]; 4]> {
        let map = &self.map;
        // Addresses per column and row once (8 instead of 32 wrap computations).
        let cols = [0, 1, 2, 3].map(|l| map.column(ci - 1 + l));
        let rows = [0, 1, 2, 3].map(|m| map.row(cj - 1 + m));
        let mut st = [[DVec2::ZERO; 4]; 4];
        for (row, &j) in st.iter_mut().zip(&rows) {
            for (v, &i) in row.iter_mut().zip(&cols) {
                *v = match map.texel_at(i, j) {
                    Texel::Valid([s, t]) => DVec2::new(s as f64, t as f64),
                    Texel::Invalid => return None,
                };
            }
        }
        Some(st)
    }

    /// Fills `out` with the `(k+1)²` vertex values and validity of cell `(ci, cj)`; returns
    /// whether any vertex is valid.
    pub fn cell_vertices(&self, ci: i64, cj: i64, out: &mut CellVertices) -> bool {
        let k = self.k;
        let stride = k + 1;
        if k == 1 {
            let mut any = false;
            for b in 0..2 {
                for a in 0..2 {
                    let idx = b * 2 + a;
                    match self.texel_value(ci + a as i64, cj + b as i64) {
                        Some(v) => {
                            out.n[idx] = v;
                            out.valid[idx] = true;
                            any = true;
                        }
                        None => out.valid[idx] = false,
                    }
                }
            }
            return any;
        }
        let Some(st) = self.stencil(ci, cj) else {
            out.valid[..stride * stride].fill(false);
            return false;
        };
        // Rows first: r[m][a] = Σ_l w[a][l] st[m][l].
        let mut rows = [[DVec2::ZERO; MAX_SUBDIV + 1]; 4];
        for (m, r) in rows.iter_mut().enumerate() {
            for (a, ra) in r.iter_mut().enumerate().take(stride) {
                let w = &self.weights[a];
                *ra = st[m][0] * w[0] + st[m][1] * w[1] + st[m][2] * w[2] + st[m][3] * w[3];
            }
        }
        for (b, w) in self.weights.iter().enumerate().take(stride) {
            let columns = rows[0]
                .iter()
                .zip(&rows[1])
                .zip(rows[2].iter().zip(&rows[3]));
            let out_row = &mut out.n[b * stride..(b + 1) * stride];
            for (o, ((r0, r1), (r2, r3))) in out_row.iter_mut().zip(columns) {
                *o = *r0 * w[0] + *r1 * w[1] + *r2 * w[2] + *r3 * w[3];
            }
            clamp_row_to_disk(out_row);
        }
        out.valid[..stride * stride].fill(true);
        true
    }

    /// Fills `out` with the shared vertex grid of the `nx × ny` cells from `(ci0, cj0)`
    /// (`k ≥ 2`, `nx, ny ≥ 1`): each vertex computed once, with the same arithmetic as
    /// [`Self::cell_vertices`], where neighbouring cells would each compute their shared
    /// edge's vertices (those are the texel values themselves, the same from either cell).
    pub fn block_vertices(
        &self,
        ci0: i64,
        cj0: i64,
        nx: usize,
        ny: usize,
        out: &mut BlockVertices,
    ) {
        let k = self.k;
        assert!(
            k >= 2 && nx >= 1 && ny >= 1,
            "block_vertices needs k ≥ 2 and cells"
        );
        let map = &self.map;
        let (tw, th) = (nx + 3, ny + 3);
        let (vw, vh) = (nx * k + 1, ny * k + 1);
        out.k = k;
        out.cells = [nx, ny];
        // Texels ci0−1 ..= ci0+nx+1 by cj0−1 ..= cj0+ny+1, ⊥ as zero (its cells are ⊥).
        let mut texels = Vec::with_capacity(tw * th);
        let mut invalid = Vec::new();
        let cols: Vec<usize> = (0..tw).map(|l| map.column(ci0 - 1 + l as i64)).collect();
        for m in 0..th {
            let j = map.row(cj0 - 1 + m as i64);
            for (l, &i) in cols.iter().enumerate() {
                texels.push(match map.texel_at(i, j) {
                    Texel::Valid([s, t]) => DVec2::new(s as f64, t as f64),
                    Texel::Invalid => {
                        invalid.push((l, m));
                        DVec2::ZERO
                    }
                });
            }
        }
        // A cell is ⊥ when any texel of its 4×4 stencil is.
        out.valid.clear();
        out.valid.resize(nx * ny, true);
        for &(l, m) in &invalid {
            for cj in m.saturating_sub(3)..=m.min(ny - 1) {
                for ci in l.saturating_sub(3)..=l.min(nx - 1) {
                    out.valid[cj * nx + ci] = false;
                }
            }
        }
        // Rows first: h[m][c] for vertex column c = li·k + a (the last column a = k).
        let w = &self.weights;
        let mut rows = vec![DVec2::ZERO; th * vw];
        for m in 0..th {
            let st = &texels[m * tw..(m + 1) * tw];
            for (c, h) in rows[m * vw..(m + 1) * vw].iter_mut().enumerate() {
                let li = (c / k).min(nx - 1);
                let wa = &w[c - li * k];
                *h = st[li] * wa[0] + st[li + 1] * wa[1] + st[li + 2] * wa[2] + st[li + 3] * wa[3];
            }
        }
        out.n.clear();
        out.n.reserve(vw * vh);
        for r in 0..vh {
            let lj = (r / k).min(ny - 1);
            let wb = &w[r - lj * k];
            let h = |m: usize| &rows[(lj + m) * vw..(lj + m + 1) * vw];
            let columns = h(0).iter().zip(h(1)).zip(h(2).iter().zip(h(3)));
            let start = out.n.len();
            out.n.extend(
                columns.map(|((r0, r1), (r2, r3))| {
                    *r0 * wb[0] + *r1 * wb[1] + *r2 * wb[2] + *r3 * wb[3]
                }),
            );
            clamp_row_to_disk(&mut out.n[start..]);
        }
    }

    /// A box `[min s, min t, max s, max t]` (disk units) holding every valid vertex value of
    /// the `nx × ny` cells from `(ci0, cj0)`, found from the texels their stencils read
    /// alone (a small fraction of the work of [`Self::block_vertices`]): the valid texels'
    /// range widened by [`CATMULL_ROM_OVERSHOOT`] of itself and by `1e-12` for rounding;
    /// empty (`min > max`) when no texel is valid, and unbounded when the widened range
    /// reaches beyond [`MAX_DISK_RADIUS`], where the clamp into the disk can move vertices
    /// outside it.
    pub fn block_vertex_bound(&self, ci0: i64, cj0: i64, nx: usize, ny: usize) -> [f64; 4] {
        let map = &self.map;
        let mut range = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        let cols: Vec<usize> = (0..nx + 3)
            .map(|l| map.column(ci0 - 1 + l as i64))
            .collect();
        for m in 0..ny + 3 {
            let j = map.row(cj0 - 1 + m as i64);
            for &i in &cols {
                if let Texel::Valid([s, t]) = map.texel_at(i, j) {
                    widen_box(&mut range, DVec2::new(s as f64, t as f64));
                }
            }
        }
        if range[0] > range[2] {
            return range;
        }
        let pad = |a: usize| CATMULL_ROM_OVERSHOOT * (range[a + 2] - range[a]) + 1e-12;
        let (ps, pt) = (pad(0), pad(1));
        let bound = [range[0] - ps, range[1] - pt, range[2] + ps, range[3] + pt];
        let far = DVec2::new(
            bound[0].abs().max(bound[2].abs()),
            bound[1].abs().max(bound[3].abs()),
        );
        if far.length_squared() < MAX_DISK_RADIUS * MAX_DISK_RADIUS && far.is_finite() {
            bound
        } else {
            [
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::INFINITY,
            ]
        }
    }

    /// The field `n(x)` at texel-space point `x` (any point of the plane), or `None` for ⊥.
    pub fn normal_at(&self, x: DVec2) -> Option<DVec2> {
        if !x.is_finite() {
            return None;
        }
        // Far outside the map: bring the point back first, so the texel indices below
        // cannot overflow (the field repeats or is constant there).
        let x = if x.abs().max_element() <= 1e9 {
            x
        } else {
            let size = DVec2::new(self.map.width() as f64, self.map.height() as f64);
            match self.map.addressing() {
                crate::ndf::normal_map::Addressing::Wrap => x.rem_euclid(size),
                crate::ndf::normal_map::Addressing::Clamp => {
                    x.clamp(DVec2::splat(-2.0), size + 2.0)
                }
            }
        };
        let k = self.k as f64;
        let (ci, cj) = ((x.x - 0.5).floor(), (x.y - 0.5).floor());
        let (ux, uy) = ((x.x - 0.5 - ci) * k, (x.y - 0.5 - cj) * k);
        let a = (ux.floor() as usize).min(self.k - 1);
        let b = (uy.floor() as usize).min(self.k - 1);
        let (fx, fy) = (
            (ux - a as f64).clamp(0.0, 1.0),
            (uy - b as f64).clamp(0.0, 1.0),
        );
        let (ci, cj) = (ci as i64, cj as i64);
        let (v00, v10, v01, v11);
        if self.k == 1 {
            v00 = self.texel_value(ci, cj);
            v10 = self.texel_value(ci + 1, cj);
            v01 = self.texel_value(ci, cj + 1);
            v11 = self.texel_value(ci + 1, cj + 1);
        } else {
            let st = self.stencil(ci, cj)?;
            let vertex = |a: usize, b: usize| {
                let (wx, wy) = (&self.weights[a], &self.weights[b]);
                let mut v = DVec2::ZERO;
                for m in 0..4 {
                    let r =
                        st[m][0] * wx[0] + st[m][1] * wx[1] + st[m][2] * wx[2] + st[m][3] * wx[3];
                    v += r * wy[m];
                }
                Some(clamp_to_disk(v))
            };
            v00 = vertex(a, b);
            v10 = vertex(a + 1, b);
            v01 = vertex(a, b + 1);
            v11 = vertex(a + 1, b + 1);
        }
        if fx + fy <= 1.0 {
            let (n00, n10, n01) = (v00?, v10?, v01?);
            Some(n00 + (n10 - n00) * fx + (n01 - n00) * fy)
        } else {
            let (n10, n11, n01) = (v10?, v11?, v01?);
            Some(n11 + (n01 - n11) * (1.0 - fx) + (n10 - n11) * (1.0 - fy))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::normal_map::Addressing;
    use crate::ndf::procedural::{generate, SurfaceKind};

    #[test]
    fn k1_vertices_are_texel_centres_and_field_is_continuous() {
        let map = generate(SurfaceKind::Bumps, 16, 12, 3);
        for k in [1u32, 2, 4] {
            let mesh = MeshView::new(&map, k).unwrap();
            for j in 0..12 {
                for i in 0..16 {
                    let c = DVec2::new(i as f64 + 0.5, j as f64 + 0.5);
                    let Texel::Valid([s, t]) = map.texel(i, j) else {
                        panic!()
                    };
                    let n = mesh.normal_at(c).unwrap();
                    assert!(
                        (n - DVec2::new(s as f64, t as f64)).length() < 1e-12,
                        "k={k}"
                    );
                }
            }
            // Continuity across sub-cell and cell boundaries.
            for step in 0..200 {
                let x = DVec2::new(0.37 + step as f64 * 0.0731, 2.0 + step as f64 * 0.041);
                let e = 1e-9;
                let d = mesh.normal_at(x + DVec2::splat(e)).unwrap()
                    - mesh.normal_at(x - DVec2::splat(e)).unwrap();
                assert!(d.length() < 1e-6, "k={k} jump at {x}");
            }
            // Wrap: the field repeats.
            let x = DVec2::new(3.3, 4.7);
            let d =
                mesh.normal_at(x).unwrap() - mesh.normal_at(x + DVec2::new(16.0, -24.0)).unwrap();
            assert!(d.length() < 1e-12);
        }
        assert!(MeshView::new(&map, 0).is_err());
        assert!(MeshView::new(&map, 9).is_err());
    }

    #[test]
    fn cell_vertices_match_point_evaluation_and_split_rule() {
        let map = generate(SurfaceKind::Flakes, 8, 8, 1);
        let mesh = MeshView::new(&map, 4).unwrap();
        let mut cv = CellVertices::default();
        assert!(mesh.cell_vertices(2, 5, &mut cv));
        for b in 0..=4 {
            for a in 0..=4 {
                let x = DVec2::new(2.5 + a as f64 / 4.0, 5.5 + b as f64 / 4.0);
                assert!((mesh.normal_at(x).unwrap() - cv.n[b * 5 + a]).length() < 1e-12);
            }
        }
        // Inside sub-cell (0,0): below the diagonal the value is from {00,10,01}.
        let x = DVec2::new(2.5 + 0.05, 5.5 + 0.1);
        let (fx, fy) = (0.2, 0.4);
        let expect = cv.n[0] + (cv.n[1] - cv.n[0]) * fx + (cv.n[5] - cv.n[0]) * fy;
        assert!((mesh.normal_at(x).unwrap() - expect).length() < 1e-12);
        let x = DVec2::new(2.5 + 0.2, 5.5 + 0.15);
        let (fx, fy) = (0.8, 0.6);
        let expect = cv.n[6] + (cv.n[5] - cv.n[6]) * (1.0 - fx) + (cv.n[1] - cv.n[6]) * (1.0 - fy);
        assert!((mesh.normal_at(x).unwrap() - expect).length() < 1e-12);
    }

    /// The shared grid gives every cell the box its own vertices give, ⊥ cells included,
    /// for blocks crossing the map's edges under both addressings.
    #[test]
    fn block_vertices_give_each_cells_own_box() {
        let mut texels: Vec<Texel> = generate(SurfaceKind::Bumps, 12, 10, 3).texels().collect();
        texels[4 * 12 + 7] = Texel::Invalid;
        texels[9 * 12] = Texel::Invalid;
        for addressing in [Addressing::Wrap, Addressing::Clamp] {
            let map = NormalMap::from_texels(12, 10, texels.clone(), addressing).unwrap();
            for k in [2, 3, 4] {
                let mesh = MeshView::new(&map, k).unwrap();
                let (mut cv, mut block) = (CellVertices::default(), BlockVertices::default());
                let nv = (k as usize + 1).pow(2);
                for (ci0, cj0, nx, ny) in [(-2, -2, 16, 14), (5, 3, 1, 1), (9, 7, 6, 5)] {
                    mesh.block_vertices(ci0, cj0, nx, ny, &mut block);
                    let mut invalid = 0;
                    for lj in 0..ny {
                        for li in 0..nx {
                            let (ci, cj) = (ci0 + li as i64, cj0 + lj as i64);
                            let own = mesh
                                .cell_vertices(ci, cj, &mut cv)
                                .then(|| cv.normal_box(nv));
                            invalid += usize::from(own.is_none());
                            assert_eq!(
                                block.cell_box(li, lj),
                                own,
                                "{addressing:?} k={k} ({ci}, {cj})"
                            );
                        }
                    }
                    if nx == 16 {
                        assert!(invalid > 0, "the ⊥ texels reach the block");
                    }
                }
            }
        }
    }

    /// The texels' bound of a block holds every valid cell's vertex box, for blocks
    /// crossing the map's edges under both addressings and ⊥ texels; it is empty for a
    /// block of ⊥ texels and unbounded where the widened range leaves the disk.
    #[test]
    fn block_vertex_bound_holds_every_vertex() {
        let mut texels: Vec<Texel> = generate(SurfaceKind::Flakes, 24, 20, 5).texels().collect();
        texels[4 * 24 + 7] = Texel::Invalid;
        for addressing in [Addressing::Wrap, Addressing::Clamp] {
            let map = NormalMap::from_texels(24, 20, texels.clone(), addressing).unwrap();
            for k in [1, 2, 4] {
                let mesh = MeshView::new(&map, k).unwrap();
                let mut cv = CellVertices::default();
                let nv = (k as usize + 1).pow(2);
                for (ci0, cj0, nx, ny) in [(-2, -2, 16, 14), (5, 3, 1, 1), (9, 7, 16, 16)] {
                    let b = mesh.block_vertex_bound(ci0, cj0, nx, ny);
                    assert!(b.iter().all(|v| v.is_finite()), "{b:?}");
                    for lj in 0..ny as i64 {
                        for li in 0..nx as i64 {
                            if mesh.cell_vertices(ci0 + li, cj0 + lj, &mut cv) {
                                let c = cv.normal_box(nv);
                                assert!(
                                    c[0] >= b[0] && c[1] >= b[1] && c[2] <= b[2] && c[3] <= b[3],
                                    "{addressing:?} k={k} ({li}, {lj}): {c:?} outside {b:?}"
                                );
                            }
                        }
                    }
                }
            }
        }
        let none =
            NormalMap::from_texels(4, 4, vec![Texel::Invalid; 16], Addressing::Wrap).unwrap();
        let b = MeshView::new(&none, 4)
            .unwrap()
            .block_vertex_bound(0, 0, 4, 4);
        assert!(b[0] > b[2] && b[1] > b[3], "{b:?}");
        let edge = NormalMap::from_texels(
            2,
            2,
            vec![
                Texel::Valid([0.9, 0.0]),
                Texel::Valid([-0.9, 0.0]),
                Texel::Valid([0.0, 0.3]),
                Texel::Valid([0.0, -0.3]),
            ],
            Addressing::Wrap,
        )
        .unwrap();
        let b = MeshView::new(&edge, 4)
            .unwrap()
            .block_vertex_bound(0, 0, 2, 2);
        assert_eq!(
            b,
            [
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::INFINITY
            ]
        );
    }

    #[test]
    fn invalid_texels_propagate_per_rule() {
        let mut texels = vec![Texel::Valid([0.1, 0.0]); 64];
        texels[3 * 8 + 3] = Texel::Invalid;
        let map = NormalMap::from_texels(8, 8, texels, Addressing::Wrap).unwrap();
        // k = 1: only triangles touching texel (3,3)'s centre are ⊥.
        let m1 = MeshView::new(&map, 1).unwrap();
        assert!(m1.normal_at(DVec2::new(3.6, 3.6)).is_none());
        assert!(m1.normal_at(DVec2::new(2.6, 2.6)).is_some()); // {(2,2),(3,2),(2,3)}
        assert!(m1.normal_at(DVec2::new(3.4, 3.4)).is_none()); // {(3,2),(3,3),(2,3)}
        assert!(m1.normal_at(DVec2::new(4.6, 4.6)).is_some());
        // k = 4: every cell whose 4×4 stencil contains (3,3) is ⊥: cells 1..=4 per axis.
        let m4 = MeshView::new(&map, 4).unwrap();
        assert!(m4.normal_at(DVec2::new(1.6, 1.6)).is_none());
        assert!(m4.normal_at(DVec2::new(5.4, 5.4)).is_none());
        assert!(m4.normal_at(DVec2::new(0.9, 3.0)).is_some());
        assert!(m4.normal_at(DVec2::new(5.6, 3.0)).is_some());
        // Clamp addressing of a constant map stays constant anywhere.
        let c = NormalMap::from_texels(3, 2, vec![Texel::Valid([0.2, -0.3]); 6], Addressing::Clamp)
            .unwrap();
        let mc = MeshView::new(&c, 4).unwrap();
        let n = mc.normal_at(DVec2::new(-40.0, 77.0)).unwrap();
        assert!((n - DVec2::new(0.2, -0.3)).length() < 1e-7);
    }

    #[test]
    fn vertex_values_stay_in_disk() {
        let texels: Vec<Texel> = (0..16)
            .map(|i| {
                if i % 2 == 0 {
                    Texel::Valid([0.999_999, 0.0])
                } else {
                    Texel::Valid([-0.999_999, 0.0])
                }
            })
            .collect();
        let map = NormalMap::from_texels(4, 4, texels, Addressing::Wrap).unwrap();
        let mesh = MeshView::new(&map, 4).unwrap();
        let mut cv = CellVertices::default();
        for ci in 0..4 {
            mesh.cell_vertices(ci, 0, &mut cv);
            for v in &cv.n[..25] {
                assert!(v.length() <= MAX_DISK_RADIUS + 1e-15);
            }
        }
    }
}
