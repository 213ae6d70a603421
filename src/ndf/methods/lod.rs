//! The level-of-detail P-NDF (`lod`): the exact evaluator's traversal, but a quadtree node or
//! a cell whose normal field is close to linear is integrated as one linear patch (two
//! triangles) instead of its `32·cells` sub-triangles.
//!
//! **Fits.** Every node of the pruning [`Hierarchy`] from 2×2 cells up (and, on the fly,
//! every cell) carries the least-squares affine fit `n̂` of the interpolant's vertex values
//! over its cells, the mean squared residual `ρ̄²` and an upper bound `r` on the largest
//! residual `|n − n̂|` ([`crate::ndf::map::fits`]). Nodes holding an invalid vertex or clamp's
//! stretched outer ring are never replaced.
//!
//! **Patch integral.** A replaced node contributes `∫_node G_p(x) G_{σ'}(n̂(x) − s) dx` over its
//! two triangles, computed exactly as in `exact` with the roughness widened by the residual,
//! `σ'² = σr² + ρ̄²/2` per axis, so the patch keeps the node's mass and the second moment of
//! its normals.
//!
//! A patch is pruned by its own normal box (corners ± `κr σ'`) as triangles are.
//!
//! **Criterion.** Let `w` bound the footprint mass over the node's box
//! (`area · exp(−d²/(2λmax)) / (2π √det Σ)`, `d` the box's distance from the footprint
//! centre, `λmax` the footprint's largest variance; at most 1). The node is replaced when its
//! estimate `w · (r/σr)² ≤ θ`. The allowed residual thus grows as the node's share of the
//! footprint shrinks (Wu et al. 2025 use `residual < θ·σu·σv`). `θ = 0` is `exact`. The
//! realised error for each `θ` is measured in `docs/PERFORMANCE.md`; it grows with the
//! footprint, since more patches add their errors.

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::exact::ExactEvaluator;
use crate::ndf::footprint::{Footprint, PrincipalAxes};
use crate::ndf::hierarchy::{Hierarchy, NodeAction, NodeRef};
use crate::ndf::kernel::periodisation::{
    Periodisation, EXACT_UNIFORM_EXPONENT, UNIFORM_PROXY_RADIUS,
};
use crate::ndf::kernel::region::FootprintRegion;
use crate::ndf::kernel::target::{periodisation_of, TargetModel};
use crate::ndf::kernel::traversal::{boxes_meet, normal_box, triangle_meets_box, Copies};
use crate::ndf::kernel::triangle::{triangle_integral, Gaussian2};
use crate::ndf::kernel::{OwensT, PndfConfig};
use crate::ndf::map::fits::{
    build_fits, cell_fit, fits_memory_bytes, from_node_fit, Affine, InvalidThreshold, NodeFit,
};
use crate::ndf::mesh::{CellVertices, SubdivisionError};
use crate::ndf::normal_map::{Addressing, NormalMap};
use glam::{DMat2, DVec2};
use std::f64::consts::TAU;
use std::fmt;
use std::sync::Arc;

/// The default threshold `θ` of `lod` (see the module docs; measured in
/// `docs/PERFORMANCE.md`).
pub const DEFAULT_LOD_THRESHOLD: f64 = 0.001;

/// Upper bound of the footprint mass over texel boxes.
#[derive(Clone, Copy, Debug)]
struct MassBound {
    center: DVec2,
    pdf_max: f64,
    inv_var_major: f64,
}

impl MassBound {
    fn new(footprint: &Footprint) -> Self {
        let cov = footprint.cov();
        let axes = PrincipalAxes::of(cov);
        MassBound {
            center: footprint.center(),
            pdf_max: 1.0 / (TAU * (axes.var_major * axes.var_minor).sqrt()),
            inv_var_major: 1.0 / axes.var_major,
        }
    }

    #[inline]
    fn of(&self, lo: DVec2, hi: DVec2) -> f64 {
        let c = self.center;
        let d = (lo - c).max(c - hi).max(DVec2::ZERO);
        let area = (hi.x - lo.x) * (hi.y - lo.y);
        (area * self.pdf_max * (-0.5 * d.length_squared() * self.inv_var_major).exp()).min(1.0)
    }
}

/// How a query weights texel space: the footprint Gaussian, or (a footprint far wider than
/// the map, wrap addressing) the uniform density `1/(W·H)` through a local proxy Gaussian per
/// patch, as in `exact`.
#[derive(Clone, Copy, Debug)]
enum Weighting {
    Footprint {
        g: Gaussian2,
        center: DVec2,
        bound: MassBound,
    },
    Uniform {
        texels: f64,
        /// The local Gaussian of radius `UNIFORM_PROXY_RADIUS` that stands in for the uniform
        /// weight on one sub-triangle (built once per query).
        proxy: Gaussian2,
    },
}

impl Weighting {
    #[inline]
    fn mass_bound(&self, lo: DVec2, hi: DVec2) -> f64 {
        match self {
            Weighting::Footprint { bound, .. } => bound.of(lo, hi),
            Weighting::Uniform { texels, .. } => (hi.x - lo.x) * (hi.y - lo.y) / texels,
        }
    }

    /// `∫ weight · G_{σ'}(n̂ − s)` over the box `[lo, hi]` with the affine field `fit` about
    /// the box centre, the target as `target` models it (`s` already mapped).
    fn patch(
        &self,
        target: &TargetModel,
        fit: &Affine,
        lo: DVec2,
        hi: DVec2,
        s: DVec2,
        sr2: f64,
    ) -> f64 {
        let mid = 0.5 * (lo + hi);
        let corners = [lo, DVec2::new(hi.x, lo.y), DVec2::new(lo.x, hi.y), hi];
        let n = corners.map(|p| fit.at(p - mid));
        let tris = [[0usize, 1, 2], [1, 3, 2]];
        let scale = target.scale();
        match self {
            Weighting::Footprint { g, center, .. } => {
                let sum: f64 = tris
                    .iter()
                    .map(|t| {
                        let y = t.map(|i| corners[i] - *center);
                        triangle_integral::<OwensT>(
                            y,
                            target.normals(y, t.map(|i| n[i])),
                            s,
                            g,
                            sr2,
                        )
                    })
                    .sum();
                sum * scale
            }
            Weighting::Uniform { texels, .. } => {
                let r = UNIFORM_PROXY_RADIUS * (hi - lo).max_element().max(1.0);
                let g = Gaussian2::new(DMat2::from_diagonal(DVec2::splat(r * r)));
                let sum: f64 = tris
                    .iter()
                    .map(|t| {
                        let y = t.map(|i| corners[i] - mid);
                        triangle_integral::<OwensT>(
                            y,
                            target.normals(y, t.map(|i| n[i])),
                            s,
                            &g,
                            sr2,
                        )
                    })
                    .sum();
                sum * TAU * r * r / texels * scale
            }
        }
    }

    /// One exact sub-triangle (`s` already mapped by `target`), pruned as `exact` prunes:
    /// its mapped normals must meet `s_box` (the mapped point's `κr σr` box).
    #[inline]
    fn triangle(
        &self,
        target: &TargetModel,
        s_box: (DVec2, DVec2),
        y: [DVec2; 3],
        n: [DVec2; 3],
        s: DVec2,
        sr2: f64,
    ) -> f64 {
        let reaches = |n: &[DVec2; 3]| {
            let (lo, hi) = normal_box(n);
            target.is_constant()
                || (boxes_meet(lo, hi, s_box.0, s_box.1) && triangle_meets_box(n, s_box.0, s_box.1))
        };
        match self {
            Weighting::Footprint { g, center, .. } => {
                let y = y.map(|p| p - *center);
                let n = target.normals(y, n);
                if !reaches(&n) {
                    return 0.0;
                }
                triangle_integral::<OwensT>(y, n, s, g, sr2) * target.scale()
            }
            Weighting::Uniform { texels, proxy } => {
                let r2 = UNIFORM_PROXY_RADIUS * UNIFORM_PROXY_RADIUS;
                let centroid = (y[0] + y[1] + y[2]) / 3.0;
                let y = y.map(|p| p - centroid);
                let n = target.normals(y, n);
                if !reaches(&n) {
                    return 0.0;
                }
                triangle_integral::<OwensT>(y, n, s, proxy, sr2) * TAU * r2 / texels
                    * target.scale()
            }
        }
    }
}

/// A patch's integral, or 0 when `s` is beyond `κr·σ'` of every normal of the patch (its
/// corners bound it: the field is affine), as `exact` prunes triangles (`s` and the normals
/// as `target` maps them; `centre` the footprint's, which the target's positions are from).
#[allow(clippy::too_many_arguments)]
fn patch_pruned(
    weighting: &Weighting,
    target: &TargetModel,
    centre: DVec2,
    fit: &Affine,
    lo: DVec2,
    hi: DVec2,
    s: DVec2,
    sr2: f64,
    kr: f64,
) -> f64 {
    let h = 0.5 * (hi - lo);
    let mid = 0.5 * (lo + hi);
    let (mut nlo, mut nhi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for c in [
        DVec2::new(-h.x, -h.y),
        DVec2::new(h.x, -h.y),
        DVec2::new(-h.x, h.y),
        h,
    ] {
        let n = target.normal(c + mid - centre, fit.at(c));
        nlo = nlo.min(n);
        nhi = nhi.max(n);
    }
    let reach = kr * sr2.sqrt();
    if s.x < nlo.x - reach || s.x > nhi.x + reach || s.y < nlo.y - reach || s.y > nhi.y + reach {
        return 0.0;
    }
    weighting.patch(target, fit, lo, hi, s, sr2)
}

/// What one `lod` query did (for benchmarks and the tests of the criterion).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LodStats {
    /// Quadtree nodes replaced by a patch.
    pub nodes: u64,
    /// Cells replaced by a patch.
    pub cells: u64,
    /// Cells integrated exactly (sub-triangles).
    pub exact_cells: u64,
    /// Sum over replaced nodes and cells of `w · (r/σr)²`.
    pub estimate: f64,
}

/// The `lod` evaluator: `exact` with linear patches where the criterion allows.
#[derive(Clone, Debug)]
pub struct LodEvaluator {
    exact: ExactEvaluator,
    /// The min–max quadtree whose nodes carry the fits.
    tree: Arc<Hierarchy>,
    fits: Arc<Vec<Vec<NodeFit>>>,
    threshold: f64,
}

impl LodEvaluator {
    /// Builds the exact evaluator and the fits of every node (parallel over leaf rows).
    pub fn new(map: Arc<NormalMap>, config: PndfConfig, threshold: f64) -> Result<Self, LodError> {
        if !(threshold.is_finite() && threshold >= 0.0) {
            return Err(LodError::Threshold(InvalidThreshold(threshold)));
        }
        let exact = ExactEvaluator::new(map, config).map_err(LodError::Subdivision)?;
        let tree = Arc::new(Hierarchy::build(exact.mesh()));
        let fits = Arc::new(build_fits(exact.mesh(), &tree));
        Ok(LodEvaluator {
            exact,
            tree,
            fits,
            threshold,
        })
    }

    /// The same precomputation with another threshold.
    pub fn with_threshold(&self, threshold: f64) -> Result<Self, InvalidThreshold> {
        if !(threshold.is_finite() && threshold >= 0.0) {
            return Err(InvalidThreshold(threshold));
        }
        Ok(LodEvaluator {
            threshold,
            ..self.clone()
        })
    }

    /// The threshold `θ`.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// The exact evaluator underneath.
    pub fn exact(&self) -> &ExactEvaluator {
        &self.exact
    }

    /// `D(s)` at threshold `theta`, and what the query did.
    pub fn eval_stats(&self, query: &PndfQuery, theta: f64) -> (f64, LodStats) {
        let mut stats = LodStats::default();
        let sr = query.sigma_r;
        if sr * sr == 0.0 {
            // No roughness to widen a patch's residual into: exact's manifold density.
            return (self.exact.eval(query), stats);
        }
        if !(sr > 0.0 && sr.is_finite() && query.s.is_finite()) {
            return (0.0, stats);
        }
        let config = self.exact.config();
        let map = self.exact.mesh().map();
        let clamp = map.addressing() == Addressing::Clamp;
        let (w, h) = (map.width(), map.height());
        let periodic = if clamp {
            Periodisation::None
        } else {
            periodisation_of(&query.footprint, sr, w, h, EXACT_UNIFORM_EXPONENT)
        };
        // Uniform along one axis: lod walks the copies of a footprint replaced by one with the
        // same periodised density, which keeps a constant half vector's answer but not a
        // turning one's spread along that axis; exact integrates one period and keeps it.
        if matches!(periodic, Periodisation::Along(_))
            && query.footprint.half_vector_gradient() != DMat2::ZERO
        {
            return (self.exact.eval(query), stats);
        }
        let uniform = periodic == Periodisation::Uniform;
        let footprint = if uniform {
            query.footprint
        } else {
            self.exact
                .bounded_footprint(&query.footprint, config.kappa_p)
        };
        let sr2 = sr * sr;
        let region = (!uniform).then(|| FootprintRegion::new(&footprint, config.kappa_p));
        let half = region.map_or(DVec2::ZERO, |r| {
            let (lo, hi) = r.bounding_box();
            0.5 * (hi - lo)
        });
        let periodic = if uniform {
            periodic
        } else {
            Periodisation::None
        };
        let target = TargetModel::new(
            footprint.half_vector_gradient(),
            footprint.cov(),
            periodic,
            half,
            sr,
            config.kappa_r,
        );
        let reach = target.reach();
        let s_box = (query.s - reach, query.s + reach);
        // Per cell, the normals that can reach `s` from its positions.
        let cell_box = target.reach_box(query.s, query.s, footprint.center());
        let s = target.point(query.s);
        let mapped_box = (
            s - DVec2::splat(config.kappa_r * sr),
            s + DVec2::splat(config.kappa_r * sr),
        );
        let centre = footprint.center();
        let mesh = self.exact.mesh();
        let tree = &self.tree;
        let k = mesh.subdiv();
        let cov = footprint.cov();
        let (origin, cells) = tree.cell_range();
        let is_ring = |ci: i64, cj: i64| {
            clamp
                && (ci == origin[0]
                    || cj == origin[1]
                    || ci == origin[0] + cells[0] as i64 - 1
                    || cj == origin[1] + cells[1] as i64 - 1)
        };
        let weighting = if uniform {
            Weighting::Uniform {
                texels: (w * h) as f64,
                proxy: Gaussian2::new(DMat2::from_diagonal(DVec2::splat(
                    UNIFORM_PROXY_RADIUS * UNIFORM_PROXY_RADIUS,
                ))),
            }
        } else {
            Weighting::Footprint {
                g: Gaussian2::new(cov),
                center: centre,
                bound: MassBound::new(&footprint),
            }
        };
        let open = FootprintRegion::new(
            &Footprint::isotropic(DVec2::ZERO, 1.0).expect("unit footprint"),
            f64::INFINITY,
        );
        let copies = match &region {
            Some(r) => self.exact.walk().copies(r),
            None => Copies::origin(),
        };
        let inv_sr2 = 1.0 / sr2;
        let kr = config.kappa_r;

        let mut cv = CellVertices::default();
        let nv = (k + 1) * (k + 1);
        let mut total = 0.0;
        for shift in copies.shifts() {
            let test = region.as_ref().unwrap_or(&open);
            // Two closures need `total` and `stats`: accumulate through cells.
            let acc = std::cell::Cell::new((0.0f64, stats));
            tree.visit_nodes(
                shift,
                test,
                s_box.0,
                s_box.1,
                |node: NodeRef| {
                    let Some(f) = self.fits[node.level].get(node.index) else {
                        return NodeAction::Descend;
                    };
                    if !(f.rmax.is_finite()) {
                        return NodeAction::Descend;
                    }
                    let r = f.rmax as f64;
                    let est = weighting.mass_bound(node.lo, node.hi) * r * r * inv_sr2;
                    let (t, mut st) = acc.get();
                    if est > theta {
                        return NodeAction::Descend;
                    }
                    let fit = from_node_fit(f);
                    let widened = sr2 + 0.5 * f.rms2 as f64;
                    let v = weighting.patch(&target, &fit, node.lo, node.hi, s, widened);
                    st.nodes += 1;
                    st.estimate += est;
                    acc.set((t + v, st));
                    NodeAction::Taken
                },
                |ci, cj| {
                    if !mesh.cell_vertices(ci, cj, &mut cv) {
                        return;
                    }
                    let (t, mut st) = acc.get();
                    let mut add = 0.0;
                    let patchable = cv.valid[..nv].iter().all(|&v| v) && !is_ring(ci, cj);
                    if patchable {
                        let lo = DVec2::new(ci as f64 + 0.5, cj as f64 + 0.5) + shift;
                        let hi = lo + DVec2::ONE;
                        let (fit, rms2, rmax) = cell_fit(&cv, k);
                        let est = weighting.mass_bound(lo, hi) * rmax * rmax * inv_sr2;
                        if est <= theta {
                            let v = patch_pruned(
                                &weighting,
                                &target,
                                centre,
                                &fit,
                                lo,
                                hi,
                                s,
                                sr2 + 0.5 * rms2,
                                kr,
                            );
                            st.cells += 1;
                            st.estimate += est;
                            acc.set((t + v, st));
                            return;
                        }
                    }
                    st.exact_cells += 1;
                    self.exact.walk().for_each_loaded_triangle(
                        &cv,
                        ci,
                        cj,
                        shift,
                        region.as_ref(),
                        Some(&cell_box),
                        true,
                        |y, n| add += weighting.triangle(&target, mapped_box, y, n, s, sr2),
                    );
                    acc.set((t + add, st));
                },
            );
            let (t, st) = acc.get();
            total += t;
            stats = st;
        }
        let v = total.max(0.0);
        (if v.is_finite() { v } else { 0.0 }, stats)
    }
}

/// Why `lod` could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum LodError {
    /// The mesh subdivision is unsupported.
    Subdivision(SubdivisionError),
    /// The threshold is invalid.
    Threshold(InvalidThreshold),
}

impl fmt::Display for LodError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LodError::Subdivision(e) => e.fmt(f),
            LodError::Threshold(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for LodError {}

impl PndfEvaluator for LodEvaluator {
    fn name(&self) -> &'static str {
        "lod"
    }

    /// The quadtree, its fits and the exact evaluator's index.
    fn memory_bytes(&self) -> usize {
        self.tree.memory_bytes() + fits_memory_bytes(&self.fits) + self.exact.memory_bytes()
    }

    fn eval(&self, query: &PndfQuery) -> f64 {
        self.eval_stats(query, self.threshold).0
    }

    fn capped_queries(&self) -> u64 {
        self.exact.capped_queries()
    }
}
