//! Wu et al. 2025's position-normal manifold (`wu25`): the P-NDF without intrinsic roughness.
//!
//! Over the triangles `T` of our piecewise-linear field (mesh.rs, the mesh `exact`
//! integrates), the normal map is affine, `n(u) = n_T + J_T (u − u_T)`, so the distribution of
//! `n(x)`, `x ~ G_p`, has the density
//!
//! `D₀(m) = Σ_{T : m ∈ n(T)} G_p(u_T(m)) / |det J_T|`,
//!
//! with `u_T(m)` the point of `T` whose normal is `m` (point-in-triangle in normal space).
//! Triangles with `det J_T = 0` (flat or folded to a segment) carry their mass on a set of
//! measure zero in normal space: `D₀` has a delta there and this method drops it. On a flat
//! or constant map the true P-NDF at `σr → 0` is a delta and `wu25` answers 0 everywhere
//! (tests/ndf_peers.rs measures the dropped mass).
//!
//! Culling uses the min–max normal pyramid of `exact` ([`crate::ndf::Hierarchy`]) with the
//! point box `[m, m]`, and the footprint truncation at `κp` (default 5).
//!
//! **Roughness option** (`MethodOptions::wu25_roughness`): `D₀ ∗ G_r` by the 5×5
//! Gauss–Hermite product rule, `Σⱼ wⱼ D₀(s + σr qⱼ)`. (The exact `σr`-convolution of the
//! same manifold is what `exact` computes; the option exists to compare at equal `σr`.)
//! Without it the query's `σr` is ignored.
//!
//! **Cap.** As the paper clamps σ to 128 texels, a footprint whose `3σ` exceeds
//! [`MAX_THREE_SIGMA`] texels along an axis is answered by `smooth` and counted in
//! `capped_queries`.
//!
//! **Cluster level of detail** (`MethodOptions::wu25_lod_threshold` = `θ`, default
//! [`DEFAULT_LOD_THRESHOLD`], the paper's demo value). Wu et al. fit each 2^k × 2^k block
//! (k = 1…4: 2²…16² cells) of the min–max pyramid by least squares with one linear patch and
//! evaluate the patch instead of the block's triangles when its residual is below
//! `thresh·σu·σv`. Here: the block's fit `n̂(x₀ + d) = b + J d` over its mesh vertices (the
//! fits `lod` stores, [`crate::ndf::lod`]) and its RMS residual `ρ̄ = √(mean |n − n̂|²)`
//! (disk units); the traversal takes a block, coarse before fine, when `ρ̄ < θ·σu·σv` with
//! `σu = √Σxx`, `σv = √Σyy` the footprint's standard deviations along the texel axes,
//! clamped to [1, 128] texels as in the paper's code. A taken block adds
//! `∫_block G_p(u) N(n̂(u) − m; 0, ρ̄²/2·I) du`: the fit with its residual spread as a
//! Gaussian (our choice, as `lod` widens `σr`: the plain linear density `G_p/|det J|` of the
//! fit piles the block's mass into the fit's parallelogram: with the `G_r` option at
//! σ = 32 texels it measured `max |ΔD| / max D` of 18–34 against the no-LOD manifold). The allowed residual grows with the footprint's area, so the
//! work stays roughly bounded; the error this costs is measured in tests/ndf_peers.rs
//! (TV of binned `D₀` 0.07 on bumps, 0.21 on scratches at σ = 24 with 15–20× less work). Only
//! nodes whose min–max box holds `m` are offered, so a cluster's Gaussian tail beyond
//! the block's normal range is dropped. `θ = 0` takes no
//! block: the exact manifold, bit for bit. Blocks holding ⊥ or clamp's ring are never taken.

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::exact::ExactEvaluator;
use crate::ndf::hierarchy::{Hierarchy, NodeAction, NodeRef};
use crate::ndf::kernel::region::FootprintRegion;
use crate::ndf::kernel::triangle::{manifold_density, triangle_integral, Gaussian2};
use crate::ndf::kernel::{OwensT, PndfConfig};
use crate::ndf::map::fits::{build_fits, fits_memory_bytes, InvalidThreshold, NodeFit};
use crate::ndf::map::index::ReachBox;
use crate::ndf::mesh::{CellVertices, SubdivisionError};
use crate::ndf::normal_map::NormalMap;
use crate::ndf::smooth::SmoothEvaluator;
use glam::{DMat2, DVec2};
use std::cell::Cell;
use std::f64::consts::TAU;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Largest footprint `3σ` per axis (texels) evaluated on the manifold.
pub const MAX_THREE_SIGMA: f64 = 384.0;

/// Default cluster threshold `θ` (the paper's demo scenes; its scratch scene uses 4e-4).
pub const DEFAULT_LOD_THRESHOLD: f64 = 0.004;

/// Coarsest pyramid level a cluster may come from (blocks of `2^4 = 16` cells per side).
pub const MAX_CLUSTER_LEVEL: usize = 4;

/// Nodes and weights of the 5-point Gauss–Hermite rule for a standard normal.
const HERMITE_5: [(f64, f64); 5] = [
    (-2.856_970_013_872_805_8, 0.011_257_411_327_720_69),
    (-1.355_626_179_974_266, 0.222_075_922_005_612_6),
    (0.0, 0.533_333_333_333_333_3),
    (1.355_626_179_974_266, 0.222_075_922_005_612_6),
    (2.856_970_013_872_805_8, 0.011_257_411_327_720_69),
];

/// The `wu25` evaluator.
pub struct Wu25Evaluator {
    exact: ExactEvaluator,
    /// The min–max pyramid the traversal and the clusters follow.
    tree: Hierarchy,
    roughness: bool,
    /// Cluster threshold `θ` (0: no level of detail).
    lod_threshold: f64,
    /// Least-squares fits of pyramid levels `1..=MAX_CLUSTER_LEVEL` (empty when `θ = 0`).
    fits: Vec<Vec<NodeFit>>,
    fallback: SmoothEvaluator,
    capped: AtomicU64,
}

/// What one manifold evaluation visited.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Wu25Work {
    /// Triangles tested (point in the normal-space triangle).
    pub triangles: u64,
    /// Clusters evaluated as one linear patch.
    pub clusters: u64,
}

impl Wu25Evaluator {
    /// Builds the mesh view and its min–max pyramid; `roughness` selects `D₀ ∗ G_r`.
    pub fn new(
        map: Arc<NormalMap>,
        config: PndfConfig,
        roughness: bool,
    ) -> Result<Self, SubdivisionError> {
        let exact = ExactEvaluator::new(map.clone(), config)?;
        Ok(Wu25Evaluator {
            tree: Hierarchy::build(exact.mesh()),
            exact,
            roughness,
            lod_threshold: 0.0,
            fits: Vec::new(),
            fallback: SmoothEvaluator::new(map),
            capped: AtomicU64::new(0),
        })
    }

    /// This evaluator with the cluster level of detail at threshold `θ` (module docs); `θ > 0`
    /// builds the block fits (28 B per block of 2×2 cells and up).
    pub fn with_lod(mut self, threshold: f64) -> Result<Self, InvalidThreshold> {
        if !(threshold.is_finite() && threshold >= 0.0) {
            return Err(InvalidThreshold(threshold));
        }
        self.lod_threshold = threshold;
        self.fits = if threshold > 0.0 {
            let mut fits = build_fits(self.exact.mesh(), &self.tree);
            fits.truncate(MAX_CLUSTER_LEVEL + 1);
            fits
        } else {
            Vec::new()
        };
        Ok(self)
    }

    /// The cluster threshold `θ` (0: none).
    pub fn lod_threshold(&self) -> f64 {
        self.lod_threshold
    }

    /// The manifold density `D₀(m)` (no roughness) for `footprint`, per unit disk area.
    pub fn density(&self, footprint: &crate::ndf::Footprint, m: DVec2) -> f64 {
        self.density_work(footprint, m).0
    }

    /// [`Self::density`] and what it visited.
    pub fn density_work(&self, footprint: &crate::ndf::Footprint, m: DVec2) -> (f64, Wu25Work) {
        if !m.is_finite() {
            return (0.0, Wu25Work::default());
        }
        let kappa = self.exact.config().kappa_p;
        let footprint = self.exact.bounded_footprint(footprint, kappa);
        let region = FootprintRegion::new(&footprint, kappa);
        let cov = footprint.cov();
        let p = cov.inverse();
        let norm = 1.0 / (TAU * cov.determinant().sqrt());
        let c = footprint.center();
        // ρ̄ < θ·σu·σv takes a cluster, σ clamped to [1, 128] texels per axis as in the paper.
        let clamp_sigma = |v: f64| v.sqrt().clamp(1.0, 128.0);
        let limit = self.lod_threshold * clamp_sigma(cov.x_axis.x) * clamp_sigma(cov.y_axis.y);
        let mut cv = CellVertices::default();
        let g = Gaussian2::new(cov);
        let sum = Cell::new(0.0);
        // Cluster contributions, already normalised.
        let clustered = Cell::new(0.0);
        let work = Cell::new(Wu25Work::default());
        // False for θ = 0 and for a non-finite footprint.
        let clusters_on = limit > 0.0;
        let cluster = |node: NodeRef| {
            if node.level == 0 || !clusters_on {
                return NodeAction::Descend;
            }
            let fit = self
                .fits
                .get(node.level)
                .and_then(|l| l.get(node.index))
                .and_then(NodeFit::affine);
            let Some(fit) = fit else {
                return NodeAction::Descend;
            };
            if fit.2.is_nan() || fit.2.sqrt() >= limit {
                return NodeAction::Descend;
            }
            clustered
                .set(clustered.get() + cluster_density(node.lo, node.hi, fit, m, c, &g, p, norm));
            let mut wk = work.get();
            wk.clusters += 1;
            work.set(wk);
            NodeAction::Taken
        };
        let walk = self.exact.walk();
        for shift in walk.copies(&region).shifts() {
            self.tree
                .visit_nodes(shift, &region, m, m, &cluster, |ci, cj| {
                    walk.for_each_triangle(
                        &mut cv,
                        ci,
                        cj,
                        shift,
                        Some(&region),
                        Some(&ReachBox::constant(m, m)),
                        true,
                        |y, n| {
                            sum.set(sum.get() + manifold_density(y, n, m, c, p));
                            let mut wk = work.get();
                            wk.triangles += 1;
                            work.set(wk);
                        },
                    );
                });
        }
        let d = sum.get() * norm + clustered.get();
        (if d.is_finite() { d } else { 0.0 }, work.get())
    }
}

/// A cluster's contribution to `D₀(m)`, normalised like the footprint: the fitted patch
/// `n̂` over the box `[lo, hi]` with its residual spread as an isotropic Gaussian of variance
/// `ρ̄²/2` per axis, `∫_box G_p(u) N(n̂(u) − m; 0, ρ̄²/2·I) du` (two triangles, Owen's T as in
/// `exact`), so the patch keeps the block's mass and the second moment of its normals
/// instead of piling it into the fit's parallelogram. A fit without residual (`ρ̄² < 1e-12`)
/// is the plain linear density, and adds nothing when flat.
#[allow(clippy::too_many_arguments)]
fn cluster_density(
    lo: DVec2,
    hi: DVec2,
    fit: (DVec2, DMat2, f64),
    m: DVec2,
    c: DVec2,
    g: &Gaussian2,
    p: DMat2,
    norm: f64,
) -> f64 {
    let (b, j, rms2) = fit;
    let mid = 0.5 * (lo + hi);
    if rms2 >= 1e-12 {
        let corners = [lo, DVec2::new(hi.x, lo.y), DVec2::new(lo.x, hi.y), hi];
        let n = corners.map(|x| b + j * (x - mid));
        return [[0usize, 1, 2], [1, 3, 2]]
            .iter()
            .map(|t| {
                triangle_integral::<OwensT>(
                    t.map(|i| corners[i] - c),
                    t.map(|i| n[i]),
                    m,
                    g,
                    0.5 * rms2,
                )
            })
            .sum();
    }
    let det = j.determinant();
    if det.abs() < 1e-18 || !det.is_finite() {
        return 0.0;
    }
    let d = j.inverse() * (m - b);
    let half = 0.5 * (hi - lo);
    if d.x.abs() > half.x || d.y.abs() > half.y {
        return 0.0;
    }
    let u = mid + d - c;
    norm * (-0.5 * u.dot(p * u)).exp() / det.abs()
}

impl PndfEvaluator for Wu25Evaluator {
    fn name(&self) -> &'static str {
        "wu25"
    }

    /// The pyramid, the cluster fits, the fallback's moments and the exact walk's index.
    fn memory_bytes(&self) -> usize {
        self.tree.memory_bytes()
            + fits_memory_bytes(&self.fits)
            + self.fallback.memory_bytes()
            + self.exact.memory_bytes()
    }

    fn capped_queries(&self) -> u64 {
        self.capped.load(Ordering::Relaxed)
    }

    fn eval(&self, query: &PndfQuery) -> f64 {
        let half = query.footprint.box_half_extent(3.0);
        if half.max_element() > MAX_THREE_SIGMA || !half.is_finite() {
            self.capped.fetch_add(1, Ordering::Relaxed);
            return self.fallback.eval(query);
        }
        if !self.roughness {
            return self.density(&query.footprint, query.s);
        }
        let sr = query.sigma_r;
        if !(sr > 0.0 && sr.is_finite()) {
            return 0.0;
        }
        let mut sum = 0.0;
        for (qy, wy) in HERMITE_5 {
            for (qx, wx) in HERMITE_5 {
                let m = query.s + DVec2::new(qx, qy) * sr;
                sum += wx * wy * self.density(&query.footprint, m);
            }
        }
        sum
    }
}
