//! The level-of-detail P-NDF (`lod`): the exact evaluator's traversal, but a quadtree node or
//! a cell whose normal field is close to linear is integrated as one linear patch (two
//! triangles) instead of its `32·cells` sub-triangles.
//!
//! **Fits.** Every node of the pruning [`Hierarchy`] from 2×2 cells up (and, on the fly,
//! every cell) carries
//! the least-squares affine fit `n̂(x) = b + Jx (x − x₀) + Jy (y − y₀)` of the interpolant's
//! vertex values over its cells (`x₀` the node's centre, texels), the mean squared residual
//! `ρ̄²` and an upper bound `r` on the largest residual `|n − n̂|`. The vertices of a node form
//! a product grid symmetric about its centre, so the normal equations are diagonal and the
//! fits of a parent follow from its children's moments. At the 2×2-cell level `r` is the exact
//! maximum over the vertices, which is the maximum over the node (both fields are linear on
//! the sub-triangles); a parent's `r` is `max_child (r_child + max_corners |n̂_child − n̂|)`.
//! Nodes holding an invalid vertex or clamp's stretched outer ring are never replaced.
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
//! footprint, since more patches add their errors. `auto` ([`crate::ndf::auto`]) uses this
//! evaluator under a per-query budget on the root-sum-square of the estimates
//! ([`LodEvaluator::within_tolerance`]).

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::exact::{
    periodised_is_uniform, triangle_integral, ExactEvaluator, FootprintRegion, Gaussian2, OwensT,
    PndfConfig, UNIFORM_PROXY_RADIUS,
};
use crate::ndf::footprint::{Footprint, PrincipalAxes};
use crate::ndf::hierarchy::{Hierarchy, NodeAction, NodeRef, LEAF};
use crate::ndf::mesh::{CellVertices, MeshView, SubdivisionError};
use crate::ndf::normal_map::{Addressing, NormalMap};
use glam::{DMat2, DVec2};
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::fmt;
use std::sync::Arc;

/// The default threshold `θ` of `lod` (see the module docs; measured in
/// `docs/PERFORMANCE.md`).
pub const DEFAULT_LOD_THRESHOLD: f64 = 0.001;

/// Realised error (`max_s |ΔD| / max_s D`) per unit of the root-sum-square estimate
/// `√Σ (w·(r/σr)²)²` over a query's patches: an upper envelope of what the bench workloads
/// show (0.3–2.2 on 512² and 2048² scratches, σ = 1–64 texels, `docs/PERFORMANCE.md`). The
/// patches' errors fall at different normals and partly cancel, so they add up like
/// independent errors (the plain sum over-predicts by 10–100× at σ ≥ 16).
pub const ESTIMATE_TO_ERROR: f64 = 3.0;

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
    rms2: f32,
    rmax: f32,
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
struct Affine {
    b: DVec2,
    jx: DVec2,
    jy: DVec2,
}

impl Affine {
    #[inline]
    fn at(&self, d: DVec2) -> DVec2 {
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
fn cell_vertices_about_centre(cv: &CellVertices, k: usize, mut f: impl FnMut(DVec2, DVec2)) {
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
fn cell_fit(cv: &CellVertices, k: usize) -> (Affine, f64, f64) {
    let stride = k + 1;
    let kf = k as f64;
    let each = |f: &mut dyn FnMut(DVec2, DVec2)| {
        for b in 0..stride {
            for a in 0..stride {
                let d = DVec2::new(a as f64 / kf - 0.5, b as f64 / kf - 0.5);
                f(d, cv.n[b * stride + a]);
            }
        }
    };
    let mut m = Moments::default();
    each(&mut |d, n| m.add(d, n));
    let (fit, rms2) = m.fit();
    let mut rmax = 0.0f64;
    each(&mut |d, n| rmax = rmax.max((n - fit.at(d)).length()));
    (fit, rms2, rmax)
}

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
    /// the box centre.
    fn patch(&self, fit: &Affine, lo: DVec2, hi: DVec2, s: DVec2, sr2: f64) -> f64 {
        let mid = 0.5 * (lo + hi);
        let corners = [lo, DVec2::new(hi.x, lo.y), DVec2::new(lo.x, hi.y), hi];
        let n = corners.map(|p| fit.at(p - mid));
        let tris = [[0usize, 1, 2], [1, 3, 2]];
        match self {
            Weighting::Footprint { g, center, .. } => tris
                .iter()
                .map(|t| {
                    triangle_integral::<OwensT>(
                        t.map(|i| corners[i] - *center),
                        t.map(|i| n[i]),
                        s,
                        g,
                        sr2,
                    )
                })
                .sum(),
            Weighting::Uniform { texels, .. } => {
                let r = UNIFORM_PROXY_RADIUS * (hi - lo).max_element().max(1.0);
                let g = Gaussian2::new(DMat2::from_diagonal(DVec2::splat(r * r)));
                let sum: f64 = tris
                    .iter()
                    .map(|t| {
                        triangle_integral::<OwensT>(
                            t.map(|i| corners[i] - mid),
                            t.map(|i| n[i]),
                            s,
                            &g,
                            sr2,
                        )
                    })
                    .sum();
                sum * TAU * r * r / texels
            }
        }
    }

    /// One exact sub-triangle.
    #[inline]
    fn triangle(&self, y: [DVec2; 3], n: [DVec2; 3], s: DVec2, sr2: f64) -> f64 {
        match self {
            Weighting::Footprint { g, center, .. } => {
                triangle_integral::<OwensT>(y.map(|p| p - *center), n, s, g, sr2)
            }
            Weighting::Uniform { texels, proxy } => {
                let r2 = UNIFORM_PROXY_RADIUS * UNIFORM_PROXY_RADIUS;
                let centroid = (y[0] + y[1] + y[2]) / 3.0;
                triangle_integral::<OwensT>(y.map(|p| p - centroid), n, s, proxy, sr2) * TAU * r2
                    / texels
            }
        }
    }
}

/// A patch's integral, or 0 when `s` is beyond `κr·σ'` of every normal of the patch (its
/// corners bound it: the field is affine), as `exact` prunes triangles.
fn patch_pruned(
    weighting: &Weighting,
    fit: &Affine,
    lo: DVec2,
    hi: DVec2,
    s: DVec2,
    sr2: f64,
    kr: f64,
) -> f64 {
    let h = 0.5 * (hi - lo);
    let (mut nlo, mut nhi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for c in [
        DVec2::new(-h.x, -h.y),
        DVec2::new(h.x, -h.y),
        DVec2::new(-h.x, h.y),
        h,
    ] {
        let n = fit.at(c);
        nlo = nlo.min(n);
        nhi = nhi.max(n);
    }
    let reach = kr * sr2.sqrt();
    if s.x < nlo.x - reach || s.x > nhi.x + reach || s.y < nlo.y - reach || s.y > nhi.y + reach {
        return 0.0;
    }
    weighting.patch(fit, lo, hi, s, sr2)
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
    /// Sum over replaced nodes and cells of `(w · (r/σr)²)²` (its root is the estimate
    /// `auto` budgets).
    pub estimate_sq: f64,
}

/// The `lod` evaluator: `exact` with linear patches where the criterion allows.
#[derive(Clone, Debug)]
pub struct LodEvaluator {
    exact: ExactEvaluator,
    /// The min–max quadtree whose nodes carry the fits.
    tree: Arc<Hierarchy>,
    fits: Arc<Vec<Vec<NodeFit>>>,
    threshold: f64,
    budget: f64,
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
            budget: f64::INFINITY,
        })
    }

    /// The same precomputation with another threshold (and no budget).
    pub fn with_threshold(&self, threshold: f64) -> Result<Self, InvalidThreshold> {
        if !(threshold.is_finite() && threshold >= 0.0) {
            return Err(InvalidThreshold(threshold));
        }
        Ok(LodEvaluator {
            threshold,
            budget: f64::INFINITY,
            ..self.clone()
        })
    }

    /// This evaluator answering within an estimated error `tolerance` (relative to the
    /// footprint's peak `D`): per query the root-sum-square estimate is capped at
    /// `tolerance / ESTIMATE_TO_ERROR` and no single patch takes more than its share of it
    /// (see `patch_cap`; how `auto` uses it).
    pub fn within_tolerance(mut self, tolerance: f64) -> Self {
        self.budget = tolerance / ESTIMATE_TO_ERROR;
        self.threshold = 0.25 * self.budget;
        self
    }

    /// The per-patch threshold for `query`: `θ`, or under a budget `B` the smaller
    /// `B / (4·√N)` with `N = max(1, √det Σ)` (texels², at most the map's) the cells the
    /// footprint spans, so that the `≈ N` patches it may take fit the root-sum-square budget
    /// together instead of the first few exhausting it (measured on the pndf bench: the
    /// fixed cap `B/4` left `auto` at `exact`'s speed for σ ≥ 4 texels).
    fn patch_cap(&self, query: &PndfQuery) -> f64 {
        if !self.budget.is_finite() {
            return self.threshold;
        }
        let map = self.exact.mesh().map();
        let cells = query
            .footprint
            .cov()
            .determinant()
            .sqrt()
            .min((map.width() * map.height()) as f64);
        let n = if cells.is_finite() {
            cells.max(1.0)
        } else {
            1.0
        };
        self.threshold.min(self.budget / (4.0 * n.sqrt()))
    }

    /// The per-query cap on the root-sum-square estimate (`∞` unless
    /// [`Self::within_tolerance`]).
    pub fn budget(&self) -> f64 {
        self.budget
    }

    /// The threshold `θ`.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// The exact evaluator underneath.
    pub fn exact(&self) -> &ExactEvaluator {
        &self.exact
    }

    /// Bytes of the quadtree and its fits (the exact evaluator's index is on top).
    pub fn memory_bytes(&self) -> usize {
        self.tree.memory_bytes()
            + self
                .fits
                .iter()
                .map(|l| l.len() * std::mem::size_of::<NodeFit>())
                .sum::<usize>()
    }

    /// `D(s)` at threshold `theta` with the per-query estimate capped at `budget` (patches
    /// are taken in traversal order, coarse before fine, while the root of the running sum
    /// of their `(w · (r/σr)²)²` stays within it), and what the query did.
    pub fn eval_stats(&self, query: &PndfQuery, theta: f64, budget: f64) -> (f64, LodStats) {
        let mut stats = LodStats::default();
        let sr = query.sigma_r;
        if !(sr > 0.0 && sr.is_finite() && query.s.is_finite()) {
            return (0.0, stats);
        }
        let config = self.exact.config();
        let footprint = self
            .exact
            .bounded_footprint(&query.footprint, config.kappa_p);
        let sr2 = sr * sr;
        let s = query.s;
        let s_box = (
            s - DVec2::splat(config.kappa_r * sr),
            s + DVec2::splat(config.kappa_r * sr),
        );
        let mesh = self.exact.mesh();
        let tree = &self.tree;
        let map = mesh.map();
        let k = mesh.subdiv();
        let (w, h) = (map.width(), map.height());
        let cov = footprint.cov();
        let clamp = map.addressing() == Addressing::Clamp;
        let (origin, cells) = tree.cell_range();
        let is_ring = |ci: i64, cj: i64| {
            clamp
                && (ci == origin[0]
                    || cj == origin[1]
                    || ci == origin[0] + cells[0] as i64 - 1
                    || cj == origin[1] + cells[1] as i64 - 1)
        };
        let uniform = !clamp && periodised_is_uniform(cov, w, h);
        let (weighting, region) = if uniform {
            (
                Weighting::Uniform {
                    texels: (w * h) as f64,
                    proxy: Gaussian2::new(DMat2::from_diagonal(DVec2::splat(
                        UNIFORM_PROXY_RADIUS * UNIFORM_PROXY_RADIUS,
                    ))),
                },
                None,
            )
        } else {
            (
                Weighting::Footprint {
                    g: Gaussian2::new(cov),
                    center: footprint.center(),
                    bound: MassBound::new(&footprint),
                },
                Some(FootprintRegion::new(&footprint, config.kappa_p)),
            )
        };
        let open = FootprintRegion::new(
            &Footprint::isotropic(DVec2::ZERO, 1.0).expect("unit footprint"),
            f64::INFINITY,
        );
        let (px, py) = match &region {
            Some(r) => self.exact.copies(r),
            None => (0..=0, 0..=0),
        };
        let inv_sr2 = 1.0 / sr2;
        let budget2 = budget * budget;
        let kr = config.kappa_r;

        let mut cv = CellVertices::default();
        let nv = (k + 1) * (k + 1);
        let mut total = 0.0;
        for qy in py {
            for qx in px.clone() {
                let shift = DVec2::new(qx as f64 * w as f64, qy as f64 * h as f64);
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
                        if est > theta || st.estimate_sq + est * est > budget2 {
                            return NodeAction::Descend;
                        }
                        let fit = from_node_fit(f);
                        let v =
                            weighting.patch(&fit, node.lo, node.hi, s, sr2 + 0.5 * f.rms2 as f64);
                        st.nodes += 1;
                        st.estimate += est;
                        st.estimate_sq += est * est;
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
                            if est <= theta && st.estimate_sq + est * est <= budget2 {
                                let v =
                                    patch_pruned(&weighting, &fit, lo, hi, s, sr2 + 0.5 * rms2, kr);
                                st.cells += 1;
                                st.estimate += est;
                                st.estimate_sq += est * est;
                                st.estimate_sq += est * est;
                                acc.set((t + v, st));
                                return;
                            }
                        }
                        st.exact_cells += 1;
                        self.exact.for_each_loaded_triangle(
                            &cv,
                            ci,
                            cj,
                            shift,
                            region.as_ref(),
                            Some(s_box),
                            true,
                            |y, n| add += weighting.triangle(y, n, s, sr2),
                        );
                        acc.set((t + add, st));
                    },
                );
                let (t, st) = acc.get();
                total += t;
                stats = st;
            }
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

/// Texel-space centre of the relative cell range `[i0, i1) × [j0, j1)`.
fn range_centre(origin: [i64; 2], i: [usize; 2], j: [usize; 2]) -> DVec2 {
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

fn from_node_fit(f: &NodeFit) -> Affine {
    Affine {
        b: DVec2::new(f.b[0] as f64, f.b[1] as f64),
        jx: DVec2::new(f.jx[0] as f64, f.jx[1] as f64),
        jy: DVec2::new(f.jy[0] as f64, f.jy[1] as f64),
    }
}

impl PndfEvaluator for LodEvaluator {
    fn name(&self) -> &'static str {
        "lod"
    }

    fn eval(&self, query: &PndfQuery) -> f64 {
        self.eval_stats(query, self.patch_cap(query), self.budget).0
    }

    fn capped_queries(&self) -> u64 {
        self.exact.capped_queries()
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
            let lod = LodEvaluator::new(map, PndfConfig::default(), 0.0).unwrap();
            let (mesh, tree) = (lod.exact.mesh(), &lod.tree);
            let (origin, _) = tree.cell_range();
            let k = mesh.subdiv();
            let mut cv = CellVertices::default();
            let mut checked = 0;
            for level in 1..tree.level_count() {
                let (w, _) = tree.level_size(level);
                for (index, f) in lod.fits[level].iter().enumerate() {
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
