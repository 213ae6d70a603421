//! The walk over the interpolant's triangles that a query reaches (docs/design.md §4.4): the
//! periodic copies of a wrap map the footprint region meets, the cells the position–normal
//! index finds for a normal box, and per cell the (sub-)triangles that pass the region and
//! normal-box tests. Every triangle method visits triangles through [`TriangleWalk`].

use crate::ndf::kernel::region::FootprintRegion;
use crate::ndf::map::index::{NormalIndex, ReachBox, TexelBoxTest};
use crate::ndf::mesh::{CellVertices, MeshView};
use crate::ndf::normal_map::{Addressing, NormalMap};
use glam::DVec2;
use std::ops::RangeInclusive;
use std::sync::Arc;

/// Lower and upper corners of the normal box of some vertex values. A NaN component is
/// passed over, as `f64::min`/`f64::max` pass it over (a component NaN at every vertex
/// gives an empty box where they give NaN: neither meets any box), with one comparison per
/// bound instead of their NaN-aware sequence.
#[inline]
pub(crate) fn normal_box(n: &[DVec2]) -> (DVec2, DVec2) {
    let mut lo = DVec2::INFINITY;
    let mut hi = DVec2::NEG_INFINITY;
    for v in n {
        lo.x = if v.x < lo.x { v.x } else { lo.x };
        lo.y = if v.y < lo.y { v.y } else { lo.y };
        hi.x = if v.x > hi.x { v.x } else { hi.x };
        hi.y = if v.y > hi.y { v.y } else { hi.y };
    }
    (lo, hi)
}

/// Whether the normal box `[lo, hi]` meets `[s_lo, s_hi]`.
#[inline]
pub(crate) fn boxes_meet(lo: DVec2, hi: DVec2, s_lo: DVec2, s_hi: DVec2) -> bool {
    lo.x <= s_hi.x && hi.x >= s_lo.x && lo.y <= s_hi.y && hi.y >= s_lo.y
}

/// Whether the triangle with normals `n` (the image of a flat-interpolated triangle in normal
/// space) meets the box `[s_lo, s_hi]`, given that its normal box does: the separating-axis
/// test on the triangle's three edge normals. A boundary triangle between two facets spans a
/// wide, thin sliver whose box meets far more query boxes than the sliver does.
#[inline]
pub(crate) fn triangle_meets_box(n: &[DVec2; 3], s_lo: DVec2, s_hi: DVec2) -> bool {
    let c = 0.5 * (s_lo + s_hi);
    let half = 0.5 * (s_hi - s_lo);
    for k in 0..3 {
        let (a, b, other) = (n[k], n[(k + 1) % 3], n[(k + 2) % 3]);
        let e = b - a;
        let m = DVec2::new(-e.y, e.x);
        let side = m.dot(other - a);
        if side == 0.0 {
            // Degenerate (collinear) triangle: the box test is all there is on this axis.
            continue;
        }
        let reach = half.x * m.x.abs() + half.y * m.y.abs();
        let centre = m.dot(c - a);
        // The box lies wholly on the side away from the triangle.
        if (side > 0.0 && centre + reach < 0.0) || (side < 0.0 && centre - reach > 0.0) {
            return false;
        }
    }
    true
}

/// The periodic copies of a map that a region meets: shifts `(qx·W, qy·H)` texels, rows of
/// copies (`qy`) outer, `qx` inner. A clamp map has the one copy at 0.
#[derive(Clone, Debug)]
pub(crate) struct Copies {
    x: RangeInclusive<i64>,
    y: RangeInclusive<i64>,
    period: (usize, usize),
}

impl Copies {
    /// The copy at 0 alone.
    pub(crate) fn origin() -> Self {
        Copies {
            x: 0..=0,
            y: 0..=0,
            period: (1, 1),
        }
    }

    /// These copies with only the one at 0 along `axis` (0: x, 1: y), for a footprint uniform
    /// along that axis (one period integrated).
    pub(crate) fn at_origin_along(mut self, axis: usize) -> Self {
        if axis == 0 {
            self.x = 0..=0;
        } else {
            self.y = 0..=0;
        }
        self
    }

    /// The shifts in texels, `qy` outer and `qx` inner.
    pub(crate) fn shifts(&self) -> impl Iterator<Item = DVec2> + '_ {
        let (w, h) = (self.period.0 as f64, self.period.1 as f64);
        self.y.clone().flat_map(move |qy| {
            self.x
                .clone()
                .map(move |qx| DVec2::new(qx as f64 * w, qy as f64 * h))
        })
    }
}

/// The triangle walk over one map's interpolant, through its position–normal index (cheap to
/// clone: the index is shared).
#[derive(Clone, Debug)]
pub struct TriangleWalk {
    index: Arc<NormalIndex>,
}

impl TriangleWalk {
    /// The walk over `index`'s mesh.
    pub fn new(index: Arc<NormalIndex>) -> Self {
        TriangleWalk { index }
    }

    /// The position–normal index.
    pub fn index(&self) -> &Arc<NormalIndex> {
        &self.index
    }

    /// The mesh view.
    pub fn mesh(&self) -> &MeshView<Arc<NormalMap>> {
        self.index.mesh()
    }

    /// The periodic copies of the map whose cells may meet `region` (the copy at 0 alone on a
    /// clamp map).
    pub(crate) fn copies(&self, region: &FootprintRegion) -> Copies {
        let map = self.mesh().map();
        if map.addressing() == Addressing::Clamp {
            return Copies::origin();
        }
        let (w, h) = (map.width() as f64, map.height() as f64);
        let (lo, hi) = region.bounding_box();
        // Cells of copy p span [0.5 + pW, W + 0.5 + pW].
        Copies {
            x: ((lo.x - 0.5 - w) / w).ceil() as i64..=((hi.x - 0.5) / w).floor() as i64,
            y: ((lo.y - 0.5 - h) / h).ceil() as i64..=((hi.y - 0.5) / h).floor() as i64,
            period: (map.width(), map.height()),
        }
    }

    /// Texel-space x (or y) extent of cell `ci` along `axis`, stretching clamp's outer ring
    /// to cover `[box_lo, box_hi]`.
    #[inline]
    pub(crate) fn cell_extent(&self, axis: usize, ci: i64, box_lo: f64, box_hi: f64) -> (f64, f64) {
        let (origin, cells) = self.index.cell_range();
        let (mut lo, mut hi) = (ci as f64 + 0.5, ci as f64 + 1.5);
        if self.mesh().map().addressing() == Addressing::Clamp {
            if ci == origin[axis] {
                lo = box_lo.min(lo) - 1.0;
            }
            if ci == origin[axis] + cells[axis] as i64 - 1 {
                hi = box_hi.max(hi) + 1.0;
            }
        }
        (lo, hi)
    }

    /// Visits every kept triangle: `f(y, n)` with texel positions `y` (plus `shift`) and
    /// vertex values `n`. `valid` selects valid (true) or ⊥ (false) triangles; ⊥ triangles
    /// get zero values. With `s_box`, a valid triangle is kept where its normals meet the
    /// box `s_box` gives over the cell.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn for_each_triangle(
        &self,
        cv: &mut CellVertices,
        ci: i64,
        cj: i64,
        shift: DVec2,
        region: Option<&FootprintRegion>,
        s_box: Option<&ReachBox>,
        valid: bool,
        f: impl FnMut([DVec2; 3], [DVec2; 3]),
    ) {
        let any = self.mesh().cell_vertices(ci, cj, cv);
        if valid && !any {
            return;
        }
        self.for_each_loaded_triangle(cv, ci, cj, shift, region, s_box, valid, f);
    }

    /// [`Self::for_each_triangle`] over a cell whose vertices `cv` are already loaded.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn for_each_loaded_triangle(
        &self,
        cv: &CellVertices,
        ci: i64,
        cj: i64,
        shift: DVec2,
        region: Option<&FootprintRegion>,
        s_box: Option<&ReachBox>,
        valid: bool,
        mut f: impl FnMut([DVec2; 3], [DVec2; 3]),
    ) {
        let k = self.mesh().subdiv();
        let stride = k + 1;
        let (blo, bhi) = match region {
            Some(r) => r.ring_box(),
            None => (DVec2::splat(f64::NEG_INFINITY), DVec2::splat(f64::INFINITY)),
        };
        let (x0, x1) = self.cell_extent(0, ci, blo.x - shift.x, bhi.x - shift.x);
        let (y0, y1) = self.cell_extent(1, cj, blo.y - shift.y, bhi.y - shift.y);
        let (hx, hy) = ((x1 - x0) / k as f64, (y1 - y0) / k as f64);
        let s_box = s_box.map(|r| r.over(DVec2::new(x0, y0) + shift, DVec2::new(x1, y1) + shift));
        // A cell inside the region has every sub-cell inside: no test per sub-cell.
        let region =
            region.filter(|r| !r.contains(DVec2::new(x0, y0) + shift, DVec2::new(x1, y1) + shift));
        for b in 0..k {
            let ya = y0 + b as f64 * hy + shift.y;
            let yb = if b + 1 == k { y1 + shift.y } else { ya + hy };
            for a in 0..k {
                let i00 = b * stride + a;
                let (i10, i01, i11) = (i00 + 1, i00 + stride, i00 + stride + 1);
                let xa = x0 + a as f64 * hx + shift.x;
                let xb = if a + 1 == k { x1 + shift.x } else { xa + hx };
                if let Some(r) = region {
                    if !r.meets(DVec2::new(xa, ya), DVec2::new(xb, yb)) {
                        continue;
                    }
                }
                let (p00, p10, p01, p11) = (
                    DVec2::new(xa, ya),
                    DVec2::new(xb, ya),
                    DVec2::new(xa, yb),
                    DVec2::new(xb, yb),
                );
                // The two triangles one after the other (not a loop over an array of them:
                // building that array on the stack and reading it back stalled on
                // store-to-load forwarding).
                let mut triangle = |tri: [usize; 3], pos: [DVec2; 3]| {
                    let ok = cv.valid[tri[0]] && cv.valid[tri[1]] && cv.valid[tri[2]];
                    if ok != valid {
                        return;
                    }
                    if !valid {
                        f(pos, [DVec2::ZERO; 3]);
                        return;
                    }
                    let n = [cv.n[tri[0]], cv.n[tri[1]], cv.n[tri[2]]];
                    if let Some((slo, shi)) = s_box {
                        let (lo, hi) = normal_box(&n);
                        if !boxes_meet(lo, hi, slo, shi) || !triangle_meets_box(&n, slo, shi) {
                            return;
                        }
                    }
                    f(pos, n);
                };
                triangle([i00, i10, i01], [p00, p10, p01]);
                triangle([i10, i11, i01], [p10, p11, p01]);
            }
        }
    }

    /// Calls `f(ci, cj)` for the cells that may hold triangles meeting `region` and the
    /// normal boxes of `reach`: through the index, or (`indexed` false) every cell of the
    /// region.
    pub(crate) fn cells(
        &self,
        indexed: bool,
        shift: DVec2,
        region: &FootprintRegion,
        reach: &ReachBox,
        f: impl FnMut(i64, i64),
    ) {
        if indexed {
            self.index.visit(shift, region, reach, f);
        } else {
            self.index.visit_all(shift, region, f);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The separating-axis test says a triangle meets a box exactly when some point of the
    /// triangle (a dense barycentric grid, plus the box's corners tested for inclusion in
    /// the triangle) lies in it, for random slivers and boxes whose bounding boxes meet.
    #[test]
    fn triangle_box_test_agrees_with_point_sampling() {
        let mut rng = crate::ndf::rng::Pcg32::new(9, 9);
        let (mut met, mut separated) = (0, 0);
        for _ in 0..4000 {
            let mut p = || DVec2::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5);
            let n = [p(), p(), p() * 0.1];
            let c = p();
            let half = DVec2::new(0.02 + 0.1 * rng.next_f64(), 0.02 + 0.1 * rng.next_f64());
            let (lo, hi) = (c - half, c + half);
            let (tlo, thi) = normal_box(&n);
            if !boxes_meet(tlo, thi, lo, hi) {
                continue;
            }
            let inside_box = |q: DVec2| q.x >= lo.x && q.x <= hi.x && q.y >= lo.y && q.y <= hi.y;
            let steps = 200;
            let mut sampled = false;
            'grid: for i in 0..=steps {
                for j in 0..=steps - i {
                    let (a, b) = (i as f64 / steps as f64, j as f64 / steps as f64);
                    if inside_box(n[0] + (n[1] - n[0]) * a + (n[2] - n[0]) * b) {
                        sampled = true;
                        break 'grid;
                    }
                }
            }
            let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
            let in_triangle = |q: DVec2| {
                let d = [
                    cross(n[0], n[1], q),
                    cross(n[1], n[2], q),
                    cross(n[2], n[0], q),
                ];
                d.iter().all(|&v| v >= 0.0) || d.iter().all(|&v| v <= 0.0)
            };
            let corners = [lo, hi, DVec2::new(lo.x, hi.y), DVec2::new(hi.x, lo.y)];
            let truth = sampled || corners.iter().any(|&q| in_triangle(q));
            let sat = triangle_meets_box(&n, lo, hi);
            if truth {
                assert!(sat, "missed an intersection: {n:?} {lo} {hi}");
                met += 1;
            } else if !sat {
                separated += 1;
            }
        }
        // Both outcomes occur (the test can fail either way).
        assert!(met > 200 && separated > 200, "{met} {separated}");
    }
}
