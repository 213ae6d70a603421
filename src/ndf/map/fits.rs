//! Least-squares affine fits of the interpolant over the nodes of the min–max hierarchy
//! (docs/design.md §5.4), for the level of detail of `lod` and `wu25`: per node from 2×2
//! cells up the fit `n̂(x) = b + Jx (x − x₀) + Jy (y − y₀)` of its vertex values about its
//! centre `x₀`, the mean squared residual and a bound on the largest residual. A node's
//! vertices form a product grid symmetric about its centre, so the normal equations are
//! diagonal and a parent's fit follows from its children's moments; at the 2×2-cell level the
//! bound is the exact maximum over the vertices (both fields are linear on the
//! sub-triangles), and a parent's is `max_child (r_child + max_corners |n̂_child − n̂|)`. Nodes
//! holding an invalid vertex or clamp's stretched outer ring get no fit.

use crate::ndf::hierarchy::{Hierarchy, LEAF};
use crate::ndf::mesh::{CellVertices, MeshView};
use crate::ndf::normal_map::{Addressing, NormalMap};
use glam::{DMat2, DVec2};
use rayon::prelude::*;
use std::fmt;
use std::sync::Arc;

/// The threshold was not finite and `≥ 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct InvalidThreshold(pub f64);

impl fmt::Display for InvalidThreshold {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "lod threshold must be finite and >= 0, got {:?}", self.0)
    }
}

impl std::error::Error for InvalidThreshold {}

/// The affine fit of one node: value `b` at the centre, derivatives `jx`, `jy` (disk units
/// per texel), mean squared residual and the residual bound (`+∞`: never replace).
#[derive(Clone, Copy, Debug)]
pub(crate) struct NodeFit {
    b: [f32; 2],
    jx: [f32; 2],
    jy: [f32; 2],
    /// Mean squared residual over the node's vertices.
    pub(crate) rms2: f32,
    /// Bound on the largest residual `|n − n̂|` (`+∞`: never replace).
    pub(crate) rmax: f32,
}

impl NodeFit {
    const NONE: NodeFit = NodeFit {
        b: [0.0; 2],
        jx: [0.0; 2],
        jy: [0.0; 2],
        rms2: 0.0,
        rmax: f32::INFINITY,
    };

    /// The fit as `(b, J, ρ̄²)`: `n̂(x₀ + d) = b + J d` about the node's centre `x₀` (J's
    /// columns `∂n̂/∂x`, `∂n̂/∂y`, disk units per texel) and the mean squared residual over
    /// the node's vertices; `None` for a node that holds ⊥ or clamp's ring.
    pub(crate) fn affine(&self) -> Option<(DVec2, DMat2, f64)> {
        if !self.rmax.is_finite() {
            return None;
        }
        let f = from_node_fit(self);
        Some((f.b, DMat2::from_cols(f.jx, f.jy), self.rms2 as f64))
    }
}

/// An affine field in f64 about a centre.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Affine {
    /// Value at the centre.
    pub(crate) b: DVec2,
    /// `∂n̂/∂x`, `∂n̂/∂y` (disk units per texel).
    pub(crate) jx: DVec2,
    pub(crate) jy: DVec2,
}

impl Affine {
    #[inline]
    pub(crate) fn at(&self, d: DVec2) -> DVec2 {
        self.b + self.jx * d.x + self.jy * d.y
    }
}

/// Moments of a node's vertex values about the node's centre (`Σx = Σy = Σxy = 0` by
/// symmetry, so only these are needed).
#[derive(Clone, Copy, Debug, Default)]
struct Moments {
    count: f64,
    sxx: f64,
    syy: f64,
    sn: DVec2,
    snx: DVec2,
    sny: DVec2,
    snn: f64,
}

impl Moments {
    fn add(&mut self, d: DVec2, n: DVec2) {
        self.count += 1.0;
        self.sxx += d.x * d.x;
        self.syy += d.y * d.y;
        self.sn += n;
        self.snx += n * d.x;
        self.sny += n * d.y;
        self.snn += n.length_squared();
    }

    /// `self` (about its own centre) moved to a centre `delta` away: `d' = d + delta`.
    fn shifted(&self, delta: DVec2) -> Moments {
        Moments {
            count: self.count,
            sxx: self.sxx + self.count * delta.x * delta.x,
            syy: self.syy + self.count * delta.y * delta.y,
            sn: self.sn,
            snx: self.snx + self.sn * delta.x,
            sny: self.sny + self.sn * delta.y,
            snn: self.snn,
        }
    }

    fn merge(&mut self, o: &Moments) {
        self.count += o.count;
        self.sxx += o.sxx;
        self.syy += o.syy;
        self.sn += o.sn;
        self.snx += o.snx;
        self.sny += o.sny;
        self.snn += o.snn;
    }

    /// The least-squares fit and its mean squared residual.
    fn fit(&self) -> (Affine, f64) {
        let b = self.sn / self.count;
        let jx = if self.sxx > 0.0 {
            self.snx / self.sxx
        } else {
            DVec2::ZERO
        };
        let jy = if self.syy > 0.0 {
            self.sny / self.syy
        } else {
            DVec2::ZERO
        };
        let explained = self.count * b.length_squared() + jx.dot(self.snx) + jy.dot(self.sny);
        let rms2 = ((self.snn - explained) / self.count).max(0.0);
        (Affine { b, jx, jy }, rms2)
    }
}

/// The vertices of one loaded cell relative to its centre, visited as `(d, n)`.
pub(crate) fn cell_vertices_about_centre(
    cv: &CellVertices,
    k: usize,
    mut f: impl FnMut(DVec2, DVec2),
) {
    let stride = k + 1;
    for b in 0..stride {
        for a in 0..stride {
            let d = DVec2::new(a as f64 / k as f64 - 0.5, b as f64 / k as f64 - 0.5);
            f(d, cv.n[b * stride + a]);
        }
    }
}

/// The fit of one fully valid loaded cell about its centre, its mean squared residual and
/// its largest residual.
pub(crate) fn cell_fit(cv: &CellVertices, k: usize) -> (Affine, f64, f64) {
    let mut m = Moments::default();
    cell_vertices_about_centre(cv, k, |d, n| m.add(d, n));
    let (fit, rms2) = m.fit();
    let mut rmax = 0.0f64;
    cell_vertices_about_centre(cv, k, |d, n| rmax = rmax.max((n - fit.at(d)).length()));
    (fit, rms2, rmax)
}

/// Bytes of the fits of every level.
pub(crate) fn fits_memory_bytes(fits: &[Vec<NodeFit>]) -> usize {
    fits.iter()
        .map(|l| l.len() * std::mem::size_of::<NodeFit>())
        .sum()
}

/// Texel-space centre of the relative cell range `[i0, i1) × [j0, j1)`.
pub(crate) fn range_centre(origin: [i64; 2], i: [usize; 2], j: [usize; 2]) -> DVec2 {
    DVec2::new(
        origin[0] as f64 + 0.5 * (i[0] + i[1]) as f64 + 0.5,
        origin[1] as f64 + 0.5 * (j[0] + j[1]) as f64 + 0.5,
    )
}

/// The fits of every node of `tree`, level by level (level 0, single cells, left empty).
pub(crate) fn build_fits(mesh: &MeshView<Arc<NormalMap>>, tree: &Hierarchy) -> Vec<Vec<NodeFit>> {
    let k = mesh.subdiv();
    let (origin, cells) = tree.cell_range();
    let clamp = mesh.map().addressing() == Addressing::Clamp;
    // Level-0 nodes are single cells, whose fits are computed on the fly (storing them
    // would cost 32 bytes per texel): the pyramid of fits starts at the 2×2-cell level.
    let base = usize::from(LEAF == 1 && tree.level_count() > 1);
    let (lw, lh) = tree.level_size(base);
    // Base nodes: moments (None where a vertex is ⊥ or the node holds clamp's ring) and fits,
    // collected straight into two vectors (no third copy of the pairs at the peak).
    let (mut moments, base_fits): (Vec<Option<Moments>>, Vec<NodeFit>) = (0..lh)
        .into_par_iter()
        .flat_map_iter(|y| {
            let mut cv = CellVertices::default();
            let mut verts: Vec<(DVec2, DVec2)> = Vec::with_capacity(4 * LEAF * LEAF * 81);
            (0..lw)
                .map(move |x| {
                    let (i, j) = tree.node_cells(base, x, y);
                    let ring =
                        clamp && (i[0] == 0 || j[0] == 0 || i[1] == cells[0] || j[1] == cells[1]);
                    if ring {
                        return (None, NodeFit::NONE);
                    }
                    let centre = range_centre(origin, i, j);
                    verts.clear();
                    let mut m = Moments::default();
                    for rj in j[0]..j[1] {
                        for ri in i[0]..i[1] {
                            let (ci, cj) = (origin[0] + ri as i64, origin[1] + rj as i64);
                            mesh.cell_vertices(ci, cj, &mut cv);
                            let nv = (k + 1) * (k + 1);
                            if !cv.valid[..nv].iter().all(|&v| v) {
                                return (None, NodeFit::NONE);
                            }
                            let cell_centre = DVec2::new(ci as f64 + 1.0, cj as f64 + 1.0);
                            cell_vertices_about_centre(&cv, k, |d, n| {
                                let d = d + cell_centre - centre;
                                m.add(d, n);
                                verts.push((d, n));
                            });
                        }
                    }
                    let (fit, rms2) = m.fit();
                    let rmax = verts
                        .iter()
                        .map(|(d, n)| (*n - fit.at(*d)).length())
                        .fold(0.0f64, f64::max);
                    (Some(m), to_node_fit(&fit, rms2, rmax))
                })
                .collect::<Vec<_>>()
        })
        .unzip();
    let mut fits = vec![Vec::new(); base];
    fits.push(base_fits);
    for level in base + 1..tree.level_count() {
        let (pw, ph) = tree.level_size(level);
        let (cw, ch) = tree.level_size(level - 1);
        let prev_fits = &fits[level - 1];
        let mut next_m = Vec::with_capacity(pw * ph);
        let mut next_f = Vec::with_capacity(pw * ph);
        for y in 0..ph {
            for x in 0..pw {
                let (i, j) = tree.node_cells(level, x, y);
                let centre = range_centre(origin, i, j);
                let mut m = Some(Moments::default());
                let mut children = [(0usize, DVec2::ZERO); 4];
                let mut nc = 0;
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (cx, cy) = (2 * x + dx, 2 * y + dy);
                    if cx >= cw || cy >= ch {
                        continue;
                    }
                    let idx = cy * cw + cx;
                    let (ci, cj) = tree.node_cells(level - 1, cx, cy);
                    let delta = range_centre(origin, ci, cj) - centre;
                    m = match (m, &moments[idx]) {
                        (Some(mut acc), Some(c)) => {
                            acc.merge(&c.shifted(delta));
                            Some(acc)
                        }
                        _ => None,
                    };
                    children[nc] = (idx, delta);
                    nc += 1;
                }
                let Some(m) = m else {
                    next_m.push(None);
                    next_f.push(NodeFit::NONE);
                    continue;
                };
                let (fit, rms2) = m.fit();
                // r ≤ max over children of r_child + max over the child's corners of
                // |n̂_child − n̂| (both affine, so the difference peaks at a corner).
                let mut rmax = 0.0f64;
                for &(idx, delta) in &children[..nc] {
                    let cf = &prev_fits[idx];
                    let child = from_node_fit(cf);
                    let (ci, cj) = tree.node_cells(level - 1, idx % cw, idx / cw);
                    let half =
                        DVec2::new(0.5 * (ci[1] - ci[0]) as f64, 0.5 * (cj[1] - cj[0]) as f64);
                    let mut gap = 0.0f64;
                    for corner in [
                        DVec2::new(-half.x, -half.y),
                        DVec2::new(half.x, -half.y),
                        DVec2::new(-half.x, half.y),
                        DVec2::new(half.x, half.y),
                    ] {
                        gap = gap.max((child.at(corner) - fit.at(corner + delta)).length());
                    }
                    rmax = rmax.max(cf.rmax as f64 + gap);
                }
                next_m.push(Some(m));
                next_f.push(to_node_fit(&fit, rms2, rmax));
            }
        }
        moments = next_m;
        fits.push(next_f);
    }
    fits
}

/// Stored (f32) form of a fit; the residual bound is rounded up to cover the rounding of the
/// coefficients over the node.
fn to_node_fit(fit: &Affine, rms2: f64, rmax: f64) -> NodeFit {
    let f = |v: DVec2| [v.x as f32, v.y as f32];
    NodeFit {
        b: f(fit.b),
        jx: f(fit.jx),
        jy: f(fit.jy),
        rms2: rms2 as f32,
        rmax: (rmax * (1.0 + 1e-5) + 1e-6) as f32,
    }
}

/// The fit in f64.
pub(crate) fn from_node_fit(f: &NodeFit) -> Affine {
    Affine {
        b: DVec2::new(f.b[0] as f64, f.b[1] as f64),
        jx: DVec2::new(f.jx[0] as f64, f.jx[1] as f64),
        jy: DVec2::new(f.jy[0] as f64, f.jy[1] as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::procedural::{generate, SurfaceKind};

    /// Every stored fit's residual bound holds at every vertex of its node, and its mean
    /// squared residual is the vertices' (the moments merged up the pyramid are right).
    #[test]
    fn residual_bounds_hold_at_every_vertex() {
        for kind in [SurfaceKind::Bumps, SurfaceKind::Scratches] {
            let map = Arc::new(generate(kind, 40, 24, 3));
            let mesh = MeshView::new(map, 4).unwrap();
            let tree = Hierarchy::build(&mesh);
            let fits = build_fits(&mesh, &tree);
            let (origin, _) = tree.cell_range();
            let k = mesh.subdiv();
            let mut cv = CellVertices::default();
            let mut checked = 0;
            for (level, level_fits) in fits.iter().enumerate().skip(1) {
                let (w, _) = tree.level_size(level);
                for (index, f) in level_fits.iter().enumerate() {
                    assert!(
                        f.rmax.is_finite(),
                        "wrap map without ⊥: every node patchable"
                    );
                    let (i, j) = tree.node_cells(level, index % w, index / w);
                    let centre = range_centre(origin, i, j);
                    let fit = from_node_fit(f);
                    let (mut worst, mut sum2, mut count) = (0.0f64, 0.0, 0.0);
                    for cj in j[0]..j[1] {
                        for ci in i[0]..i[1] {
                            let (ci, cj) = (origin[0] + ci as i64, origin[1] + cj as i64);
                            assert!(mesh.cell_vertices(ci, cj, &mut cv));
                            let c = DVec2::new(ci as f64 + 1.0, cj as f64 + 1.0);
                            cell_vertices_about_centre(&cv, k, |d, n| {
                                let r = (n - fit.at(d + c - centre)).length();
                                worst = worst.max(r);
                                sum2 += r * r;
                                count += 1.0;
                            });
                        }
                    }
                    assert!(
                        worst <= f.rmax as f64 * (1.0 + 1e-6) + 1e-7,
                        "{kind} level {level} node {index}: residual {worst} > bound {}",
                        f.rmax
                    );
                    let rms2 = sum2 / count;
                    assert!(
                        (rms2 - f.rms2 as f64).abs() <= 1e-4 * rms2 + 1e-9,
                        "{kind} level {level} node {index}: rms² {rms2} vs {}",
                        f.rms2
                    );
                    checked += 1;
                }
            }
            assert!(checked > 300, "{checked}");
        }
    }
}
