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
//! **Not implemented:** the paper's cluster level of detail (least-squares two-triangle
//! patch per 2^k block, used when its residual is under `thresh·σu·σv`); work is bounded by
//! the cap instead.

use super::evaluator::{PndfEvaluator, PndfQuery};
use super::exact::{ExactEvaluator, FootprintRegion, PndfConfig};
use super::mesh::{CellVertices, SubdivisionError};
use super::normal_map::NormalMap;
use super::smooth::SmoothEvaluator;
use glam::{DMat2, DVec2};
use std::f64::consts::TAU;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Largest footprint `3σ` per axis (texels) evaluated on the manifold.
pub const MAX_THREE_SIGMA: f64 = 384.0;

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
    roughness: bool,
    fallback: SmoothEvaluator,
    capped: AtomicU64,
}

impl Wu25Evaluator {
    /// Builds the mesh view and its min–max pyramid; `roughness` selects `D₀ ∗ G_r`.
    pub fn new(
        map: Arc<NormalMap>,
        config: PndfConfig,
        roughness: bool,
    ) -> Result<Self, SubdivisionError> {
        Ok(Wu25Evaluator {
            exact: ExactEvaluator::new(map.clone(), config)?,
            roughness,
            fallback: SmoothEvaluator::new(map),
            capped: AtomicU64::new(0),
        })
    }

    /// Heap bytes of the pyramid and the fallback's moments.
    pub fn memory_bytes(&self) -> usize {
        self.exact.hierarchy().memory_bytes() + self.fallback.memory_bytes()
    }

    /// The manifold density `D₀(m)` (no roughness) for `footprint`, per unit disk area.
    pub fn density(&self, footprint: &crate::ndf::Footprint, m: DVec2) -> f64 {
        if !m.is_finite() {
            return 0.0;
        }
        let kappa = self.exact.config().kappa_p;
        let footprint = self.exact.bounded_footprint(footprint, kappa);
        let region = FootprintRegion::new(&footprint, kappa);
        let cov = footprint.cov();
        let p = cov.inverse();
        let norm = 1.0 / (TAU * cov.determinant().sqrt());
        let c = footprint.center();
        let (w, h) = (
            self.exact.mesh().map().width() as f64,
            self.exact.mesh().map().height() as f64,
        );
        let mut cv = CellVertices::default();
        let mut sum = 0.0;
        let (px, py) = self.exact.copies(&region);
        for qy in py {
            for qx in px.clone() {
                let shift = DVec2::new(qx as f64 * w, qy as f64 * h);
                self.exact
                    .hierarchy()
                    .visit(shift, &region, m, m, |ci, cj| {
                        self.exact.for_each_triangle(
                            &mut cv,
                            ci,
                            cj,
                            shift,
                            Some(&region),
                            Some((m, m)),
                            true,
                            |y, n| sum += triangle_density(y, n, m, c, p),
                        );
                    });
            }
        }
        let d = sum * norm;
        if d.is_finite() {
            d
        } else {
            0.0
        }
    }
}

/// `exp(−½ (u − c)ᵀ P (u − c)) / |det J_T|` at the point `u` of triangle `(y, n)` whose normal
/// is `m`, or 0 when `m` is outside the triangle's normal image or the triangle is flat.
fn triangle_density(y: [DVec2; 3], n: [DVec2; 3], m: DVec2, c: DVec2, p: DMat2) -> f64 {
    let mn = DMat2::from_cols(n[1] - n[0], n[2] - n[0]);
    let det_n = mn.determinant();
    if det_n.abs() < 1e-18 {
        return 0.0;
    }
    let l = mn.inverse() * (m - n[0]);
    if l.x < 0.0 || l.y < 0.0 || l.x + l.y > 1.0 {
        return 0.0;
    }
    let my = DMat2::from_cols(y[1] - y[0], y[2] - y[0]);
    let u = y[0] + my * l - c;
    // |det J_T| = |det M_n| / |det M_y|.
    (-0.5 * u.dot(p * u)).exp() * my.determinant().abs() / det_n.abs()
}

impl PndfEvaluator for Wu25Evaluator {
    fn name(&self) -> &'static str {
        "wu25"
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
