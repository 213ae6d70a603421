//! The `auto` method: per query, the cheapest method whose error bound is under a tolerance
//! ("model no more than the scene needs", docs/design.md §6.10).
//!
//! **Error metric.** For a footprint and roughness, the error of a method is
//! `max_s |D_method(s) − D(s)| / max_s D(s)`: the worst absolute deviation over all half
//! vectors, relative to the footprint's peak `D`. The default tolerance is 1 %.
//!
//! **Levels.** Per query, the cheaper of two: `smooth` (O(1)) when it is provably within
//! the tolerance (below); else the accurate method the registry builds it with, `exact`
//! within the tolerance ([`crate::ndf::exact::TriangleEvaluator::within_tolerance`]:
//! cut-offs from the tolerance, triangles with a narrow normal range as moment-matched
//! Gaussian lobes, footprints uniform over a wrap map's period integrated over one period),
//! or with `prefilter = true` ([`crate::ndf::MethodOptions::prefilter`]) the prefiltered
//! pyramid over that `exact`
//! ([`crate::ndf::prefiltered::PrefilteredEvaluator::for_auto`]: footprints of at least 16
//! texels, where lobes wider than 4σr carry at most 10× the tolerance of `D(s)`).
//! The realised error is validated in `tests/ndf_lod.rs`: within the tolerance on ≥ 95 %
//! of a workload's queries over the four procedural maps, and a 100× looser budget fails
//! the same check. Footprints wider than [`MAX_FOOTPRINT_SIGMA`] texels (and not
//! periodised-uniform) fall back to `smooth`, counted in [`AutoEvaluator::capped_queries`].
//!
//! **Smooth's criterion.** Let `B` be the axis box of every normal the query can see: the
//! interpolated field over the footprint's `κ = 3.5` axis box (outside it the footprint holds
//! at most `4 Q(3.5) = 9.4e-4` of its mass, which can move `D` by that much of its peak) and
//! every texel the smooth pyramid reads, and let `R` be
//! the diagonal of `B`. The true `D(s) = E_p[G_r(n − s)]` and smooth's `N(s; μ, C + σr² I)`
//! are both `G_r` convolved with a distribution of normals; the true one lies within `R/2` of
//! `B`'s centre `m`, smooth's has `|μ − m| ≤ R/2` and `tr C ≤ R²/4`. With
//! `sup |∇G_r| = 0.607 · G_r(0)/σr` each differs from `G_r(m − s)` by at most
//! `0.607 · G_r(0) · E|n − m| / σr`, so
//!
//! `|D_smooth − D| ≤ 0.607 · (R/2 + R/2 + R/2) / σr · G_r(0) ≤ 0.91 (R/σr) · max D · (1 + O(R/σr))`.
//!
//! Hence `smooth` is chosen iff `B` holds no invalid texel and
//! `R ≤ 0.9 · (tol − 9.4e-4) · σr / 0.91` (the factor 0.9 covers the `O(R/σr)` terms).
//! This is a first-order bound on purpose: smooth's moments come from box-filtered texels,
//! not from the footprint-weighted interpolant, so its mean is off by `O(R)` and the
//! second-order argument (error `∝ (tr C/σr²)^{3/2}` for exactly matched moments) does not
//! apply to it. In practice `auto` therefore picks `smooth` where the map is locally flat
//! (flake interiors, constant maps, flat bases between scratches) or `σr` dwarfs the local
//! normal spread.
//!
//! Bounds of the interpolated field: a vertex of the Catmull–Rom interpolant is an affine
//! combination of its 4×4 texel stencil whose positive weights sum to at most 1.28125, so it
//! lies within `[lo − 0.28125 w, hi + 0.28125 w]` (`w = hi − lo`) of the stencil's texel
//! range ([`CATMULL_ROM_OVERSHOOT`]); the clamp into the disk is non-expansive. The texel
//! ranges come from a min–max pyramid ([`NormalBounds`]).

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::exact::ExactEvaluator;
use crate::ndf::footprint::{Footprint, PrincipalAxes};
use crate::ndf::kernel::periodisation::{uniform_exponent, Periodisation};
use crate::ndf::kernel::target::periodisation_of;
use crate::ndf::kernel::PndfConfig;
use crate::ndf::map::bounds::NormalBounds;
use crate::ndf::mesh::{SubdivisionError, CATMULL_ROM_OVERSHOOT};
use crate::ndf::normal_map::{Addressing, NormalMap};
use crate::ndf::prefiltered::PrefilteredEvaluator;
use crate::ndf::smooth::SmoothEvaluator;
use glam::{DMat2, DVec2};
use std::fmt;
use std::sync::Arc;

/// Work cap: a footprint whose major standard deviation exceeds this many texels (and which
/// the accurate method does not already answer as periodised-uniform) is answered by
/// `smooth` and counted ([`AutoEvaluator::capped_queries`]); the peers clamp footprints at
/// 128 texels silently instead.
pub const MAX_FOOTPRINT_SIGMA: f64 = 1024.0;

/// The default tolerance (1 % of the footprint's peak `D`).
pub const DEFAULT_TOLERANCE: f64 = 0.01;

/// Footprint cut-off (standard deviations per axis) of the region whose normals are bounded.
const REGION_KAPPA: f64 = 3.5;

/// Footprint mass outside the axis box `c ± κ√diag Σ` at `κ = 3.5`: at most `4 Q(3.5)`.
const REGION_TAIL: f64 = 9.4e-4;

/// Catmull–Rom stencil: a point whose nearest texel centre below is `i` depends on texels
/// `i − 1 ..= i + 2`.
const STENCIL_REACH: i64 = 2;

/// Which method `auto` answers a query with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AutoChoice {
    /// The moment-matched Gaussian (`smooth`).
    Smooth,
    /// The accurate method `auto` was built with (the registry's: `exact` within the
    /// tolerance).
    Accurate,
    /// `smooth` because the footprint is beyond the work cap ([`MAX_FOOTPRINT_SIGMA`]).
    Capped,
}

/// The tolerance was not in `(0.001, 1)` (below 0.1 % the footprint tail alone exceeds it).
#[derive(Clone, Debug, PartialEq)]
pub struct InvalidTolerance(pub f64);

impl fmt::Display for InvalidTolerance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "auto tolerance must be in (0.001, 1), got {:?}", self.0)
    }
}

impl std::error::Error for InvalidTolerance {}

/// How much a half vector turning across the footprint tightens smooth's criterion: the
/// truth's peak falls to `G_r(0) / √det(I + HΣHᵀ/σr²)` while the first-order error terms stay
/// `∝ G_r(0)`, and smooth's covariance of `n − H x` carries the cross term `cov(n, x) Hᵀ` of
/// size up to `(R/2)·|H|·σmax` (see the module docs); 1 for a constant half vector.
fn turning_factor(footprint: &Footprint, sr: f64) -> f64 {
    let h = footprint.half_vector_gradient();
    if h == DMat2::ZERO {
        return 1.0;
    }
    let cov = footprint.cov();
    let spread = h * cov * h.transpose() * (1.0 / (sr * sr));
    let peak = (spread + DMat2::IDENTITY).determinant().max(1.0).sqrt();
    let norm = (h.x_axis.length_squared() + h.y_axis.length_squared()).sqrt();
    let cross = 1.0 + norm * PrincipalAxes::of(cov).var_major.sqrt() / sr;
    let f = peak * cross;
    if f.is_finite() {
        f
    } else {
        f64::INFINITY
    }
}

/// The accurate method of `auto` as the registry builds it: `exact` within the tolerance, or
/// with the prefilter the prefiltered pyramid over that `exact`.
#[derive(Debug)]
pub enum AutoAccurate {
    /// `exact` within the tolerance ([`ExactEvaluator::within_tolerance`]).
    Exact(ExactEvaluator),
    /// The pyramid where its check allows ([`PrefilteredEvaluator::for_auto`]).
    Prefiltered(PrefilteredEvaluator),
}

impl PndfEvaluator for AutoAccurate {
    fn name(&self) -> &'static str {
        match self {
            AutoAccurate::Exact(e) => e.name(),
            AutoAccurate::Prefiltered(p) => p.name(),
        }
    }

    fn memory_bytes(&self) -> usize {
        match self {
            AutoAccurate::Exact(e) => e.memory_bytes(),
            AutoAccurate::Prefiltered(p) => p.memory_bytes(),
        }
    }

    fn capped_queries(&self) -> u64 {
        match self {
            AutoAccurate::Exact(e) => e.capped_queries(),
            AutoAccurate::Prefiltered(p) => p.capped_queries(),
        }
    }

    fn eval(&self, query: &PndfQuery) -> f64 {
        match self {
            AutoAccurate::Exact(e) => e.eval(query),
            AutoAccurate::Prefiltered(p) => p.eval(query),
        }
    }

    fn eval_many(&self, footprint: &Footprint, sigma_r: f64, points: &[DVec2], out: &mut [f64]) {
        match self {
            AutoAccurate::Exact(e) => e.eval_many(footprint, sigma_r, points, out),
            AutoAccurate::Prefiltered(p) => p.eval_many(footprint, sigma_r, points, out),
        }
    }
}

/// Why `auto` could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum AutoError {
    /// The mesh subdivision is unsupported.
    Subdivision(SubdivisionError),
    /// The tolerance is out of range.
    Tolerance(InvalidTolerance),
}

impl fmt::Display for AutoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AutoError::Subdivision(e) => e.fmt(f),
            AutoError::Tolerance(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for AutoError {}

impl AutoEvaluator<AutoAccurate> {
    /// `auto` over `map` as every front end uses it: `smooth` where its bound allows, else
    /// `exact` (mesh and cut-offs from `config`) within `tolerance`, or with `prefilter` the
    /// prefiltered pyramid over that `exact` where its check allows.
    pub fn standard(
        map: Arc<NormalMap>,
        config: PndfConfig,
        tolerance: f64,
        prefilter: bool,
    ) -> Result<Self, AutoError> {
        let exact = ExactEvaluator::new(map.clone(), config)
            .map_err(AutoError::Subdivision)?
            .within_tolerance(tolerance);
        let accurate = if prefilter {
            AutoAccurate::Prefiltered(PrefilteredEvaluator::for_auto(
                map.clone(),
                exact,
                tolerance,
            ))
        } else {
            AutoAccurate::Exact(exact)
        };
        AutoEvaluator::new(map, accurate, tolerance).map_err(AutoError::Tolerance)
    }
}

/// The `auto` evaluator: `smooth` where its error bound allows, else `accurate`.
#[derive(Clone, Debug)]
pub struct AutoEvaluator<E> {
    smooth: SmoothEvaluator,
    accurate: E,
    /// The map's normal bounds, shared by every `auto` over the same map.
    bounds: Arc<NormalBounds>,
    /// Largest normal-box diagonal, in units of `σr`, for which `smooth` is used.
    max_spread: f64,
    power_of_two: bool,
    size: (usize, usize),
    wrap: bool,
    /// The periodisation exponent of the tolerance (see [`uniform_exponent`]).
    uniform_exponent: f64,
    capped: Arc<std::sync::atomic::AtomicU64>,
}

impl<E: PndfEvaluator> AutoEvaluator<E> {
    /// `auto` over `map` with `accurate` (built over the same map) and `tolerance` in `(0.001, 1)`
    /// (relative to the footprint's peak `D`; see the module docs).
    pub fn new(map: Arc<NormalMap>, accurate: E, tolerance: f64) -> Result<Self, InvalidTolerance> {
        if !(tolerance > REGION_TAIL && tolerance < 1.0) {
            return Err(InvalidTolerance(tolerance));
        }
        let power_of_two = map.width().is_power_of_two() && map.height().is_power_of_two();
        Ok(AutoEvaluator {
            bounds: map.derived(0, || NormalBounds::new(map.clone())),
            smooth: SmoothEvaluator::new(map.clone()),
            accurate,
            max_spread: 0.9 * (tolerance - REGION_TAIL) / 0.91,
            power_of_two,
            size: (map.width(), map.height()),
            wrap: map.addressing() == Addressing::Wrap,
            uniform_exponent: uniform_exponent(tolerance),
            capped: Arc::default(),
        })
    }

    /// The accurate evaluator.
    pub fn accurate(&self) -> &E {
        &self.accurate
    }

    /// Queries answered by `smooth` because of the work cap ([`MAX_FOOTPRINT_SIGMA`]) since
    /// this evaluator was built (shared by its clones).
    pub fn capped_queries(&self) -> u64 {
        self.capped.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The method `auto` uses for `query`.
    pub fn choose(&self, query: &PndfQuery) -> AutoChoice {
        let sr = query.sigma_r;
        if !(sr > 0.0 && sr.is_finite()) {
            return AutoChoice::Accurate;
        }
        if self.over_cap(query) {
            return AutoChoice::Capped;
        }
        let (x, y) = self.reach(query.footprint.center(), query.footprint.cov());
        let b = self.bounds.range(x, y);
        if b.any_invalid || b.lo[0] > b.hi[0] {
            return AutoChoice::Accurate;
        }
        let ext = DVec2::new((b.hi[0] - b.lo[0]) as f64, (b.hi[1] - b.lo[1]) as f64);
        let diagonal = ext.length() * (1.0 + 2.0 * CATMULL_ROM_OVERSHOOT);
        if diagonal * turning_factor(&query.footprint, sr) <= self.max_spread * sr {
            AutoChoice::Smooth
        } else {
            AutoChoice::Accurate
        }
    }

    /// Whether the footprint is beyond the work cap: its major variance, or on a wrap map
    /// uniform along one axis (at the tolerance's exponent) the variance across it, is over
    /// [`MAX_FOOTPRINT_SIGMA`]².
    fn over_cap(&self, query: &PndfQuery) -> bool {
        let cov = query.footprint.cov();
        let cap = MAX_FOOTPRINT_SIGMA * MAX_FOOTPRINT_SIGMA;
        let periodic = if self.wrap {
            let (w, h) = self.size;
            periodisation_of(&query.footprint, query.sigma_r, w, h, self.uniform_exponent)
        } else {
            Periodisation::None
        };
        let var = match periodic {
            Periodisation::Uniform => return false,
            Periodisation::Along(0) => cov.y_axis.y,
            Periodisation::Along(_) => cov.x_axis.x,
            Periodisation::None => PrincipalAxes::of(cov).var_major,
        };
        var.is_nan() || var > cap
    }

    /// Inclusive texel index ranges `(x, y)` holding every texel the query's normals (the
    /// interpolant over the `κ = 3.5` box, and the smooth pyramid's lookups) depend on.
    fn reach(&self, c: DVec2, cov: DMat2) -> ((i64, i64), (i64, i64)) {
        let (a, d) = (cov.x_axis.x, cov.y_axis.y);
        // The same axes `SmoothEvaluator::moments` uses.
        let axes = PrincipalAxes::of(cov);
        let (l_max, l_min) = (axes.var_major, axes.var_minor);
        // Smooth (see `SmoothEvaluator::moments`) reads levels ⌊l⌋ and ⌈l⌉, 4^l/12 = λmin,
        // bilinearly (texels within ±1.5 nodes), at taps up to 2√(λmax − 4^l/12) along the
        // major axis.
        let level = (0.5 * (12.0 * l_min).max(1.0).log2()).max(0.0);
        let node = 2f64.powf(level.ceil());
        let rest = (l_max - 4f64.powf(level) / 12.0).max(0.0);
        let smooth_reach = 2.0 * rest.sqrt() + 1.5 * node;
        let half = DVec2::new(
            (REGION_KAPPA * a.sqrt()).max(smooth_reach),
            (REGION_KAPPA * d.sqrt()).max(smooth_reach),
        );
        // Coarser levels of a non-power-of-two pyramid wrap inside a node: any texel may be read.
        let half = if !self.power_of_two && node > 1.0 {
            DVec2::splat(f64::INFINITY)
        } else {
            half
        };
        let range = |c: f64, h: f64| {
            let lo = (c - h - 0.5).floor();
            let hi = (c + h - 0.5).floor();
            // Non-finite, huge or far from the origin (the integer indices below would
            // overflow): every texel, which is conservative.
            if lo.is_nan() || hi.is_nan() || lo.abs().max(hi.abs()) > 1e15 || hi - lo > 1e12 {
                return (0, i64::MAX / 4);
            }
            (lo as i64 - STENCIL_REACH + 1, hi as i64 + STENCIL_REACH)
        };
        (range(c.x, half.x), range(c.y, half.y))
    }
}

impl<E: PndfEvaluator> PndfEvaluator for AutoEvaluator<E> {
    fn name(&self) -> &'static str {
        "auto"
    }

    /// The smooth pyramid, the normal bounds and the accurate method's structures.
    fn memory_bytes(&self) -> usize {
        self.smooth.memory_bytes() + self.bounds.memory_bytes() + self.accurate.memory_bytes()
    }

    fn capped_queries(&self) -> u64 {
        AutoEvaluator::capped_queries(self) + self.accurate.capped_queries()
    }

    fn eval(&self, query: &PndfQuery) -> f64 {
        match self.choose(query) {
            AutoChoice::Smooth => self.smooth.eval(query),
            AutoChoice::Capped => {
                self.capped
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                self.smooth.eval(query)
            }
            AutoChoice::Accurate => self.accurate.eval(query),
        }
    }

    /// The choice depends on the footprint and roughness only, so all the points go to
    /// one method's `eval_many` (equal to `eval` per point).
    fn eval_many(&self, footprint: &Footprint, sigma_r: f64, points: &[DVec2], out: &mut [f64]) {
        let probe = PndfQuery {
            footprint: *footprint,
            sigma_r,
            s: DVec2::ZERO,
        };
        match self.choose(&probe) {
            AutoChoice::Smooth => self.smooth.eval_many(footprint, sigma_r, points, out),
            AutoChoice::Capped => {
                self.capped
                    .fetch_add(points.len() as u64, std::sync::atomic::Ordering::Relaxed);
                self.smooth.eval_many(footprint, sigma_r, points, out)
            }
            AutoChoice::Accurate => self.accurate.eval_many(footprint, sigma_r, points, out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::footprint::Footprint;
    use crate::ndf::procedural::{generate, SurfaceKind};

    /// Stands in for the accurate method: answers a constant so tests see which was used.
    #[derive(Debug)]
    struct Marker;
    impl PndfEvaluator for Marker {
        fn name(&self) -> &'static str {
            "marker"
        }
        fn eval(&self, _: &PndfQuery) -> f64 {
            -1.0
        }
        fn memory_bytes(&self) -> usize {
            0
        }
    }

    #[test]
    fn picks_smooth_only_where_the_map_is_flat() {
        let flat =
            Arc::new(NormalMap::from_fn(16, 16, Addressing::Wrap, |_, _| [0.1, 0.2, 0.9]).unwrap());
        let auto = AutoEvaluator::new(flat.clone(), Marker, DEFAULT_TOLERANCE).unwrap();
        let smooth = SmoothEvaluator::new(flat);
        for sigma in [1e-2, 0.5, 3.0, 1e3] {
            let q = PndfQuery {
                footprint: Footprint::isotropic(DVec2::new(4.2, 9.1), sigma).unwrap(),
                sigma_r: 1e-5,
                s: DVec2::new(0.1, 0.2) / (0.01f64 + 0.04 + 0.81).sqrt(),
            };
            assert_eq!(auto.choose(&q), AutoChoice::Smooth);
            assert_eq!(auto.eval(&q), smooth.eval(&q));
        }
        // One invalid texel anywhere in reach forces the accurate method.
        let holed = Arc::new(
            NormalMap::from_fn(16, 16, Addressing::Wrap, |i, j| {
                if (i, j) == (12, 3) {
                    [f32::NAN, 0.0, 1.0]
                } else {
                    [0.1, 0.2, 0.9]
                }
            })
            .unwrap(),
        );
        let auto = AutoEvaluator::new(holed, Marker, DEFAULT_TOLERANCE).unwrap();
        let q = |c: DVec2, sigma: f64| PndfQuery {
            footprint: Footprint::isotropic(c, sigma).unwrap(),
            sigma_r: 0.01,
            s: DVec2::ZERO,
        };
        assert_eq!(
            auto.choose(&q(DVec2::new(12.5, 3.5), 0.5)),
            AutoChoice::Accurate
        );
        assert_eq!(
            auto.choose(&q(DVec2::new(4.5, 10.5), 0.5)),
            AutoChoice::Smooth
        );
        assert_eq!(
            auto.choose(&q(DVec2::new(4.5, 10.5), 30.0)),
            AutoChoice::Accurate
        );
        // A bumpy map is never flat enough at small roughness; huge roughness makes it so.
        let bumps = Arc::new(generate(SurfaceKind::Bumps, 32, 32, 1));
        let auto = AutoEvaluator::new(bumps, Marker, DEFAULT_TOLERANCE).unwrap();
        let mut q = q(DVec2::new(7.0, 7.0), 1.0);
        assert_eq!(auto.choose(&q), AutoChoice::Accurate);
        q.sigma_r = 1e3;
        assert_eq!(auto.choose(&q), AutoChoice::Smooth);
        q.sigma_r = f64::NAN;
        assert_eq!(auto.choose(&q), AutoChoice::Accurate);
    }

    #[test]
    fn rejects_bad_tolerances() {
        let map = Arc::new(generate(SurfaceKind::Flakes, 8, 8, 1));
        for t in [0.0, 1.0, -0.1, f64::NAN] {
            let e = AutoEvaluator::new(map.clone(), Marker, t).unwrap_err();
            assert!(e.to_string().contains("tolerance"));
        }
    }
}
