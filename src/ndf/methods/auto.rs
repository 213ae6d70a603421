//! The `auto` method: per query, the cheapest method whose error bound is under a tolerance
//! ("model no more than the scene needs", DESIGN.md §5).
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
//! combination of its 4×4 texel stencil whose positive weights sum to at most 1.28, so it
//! lies within `[lo − 0.28 w, hi + 0.28 w]` (`w = hi − lo`) of the stencil's texel range; the
//! clamp into the disk is non-expansive. The texel ranges come from a min–max pyramid
//! ([`NormalBounds`]).

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::exact::{uniform_exponent, Periodisation};
use crate::ndf::footprint::{Footprint, PrincipalAxes};
use crate::ndf::normal_map::{Addressing, NormalMap, Texel};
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

/// Catmull–Rom overshoot: a vertex value exceeds its stencil's range by at most this fraction
/// of the range on each side (positive weights of the 4×4 tensor stencil sum to ≤ 1.28).
const CATMULL_ROM_OVERSHOOT: f64 = 0.28;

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

/// Min–max bounds of a box of texels: `[lo_s, lo_t, hi_s, hi_t]` over its valid texels (empty:
/// `lo > hi`) and whether any texel is invalid.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bounds {
    lo: [f32; 2],
    hi: [f32; 2],
    any_invalid: bool,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        lo: [f32::INFINITY; 2],
        hi: [f32::NEG_INFINITY; 2],
        any_invalid: false,
    };

    fn merge(self, o: Bounds) -> Bounds {
        Bounds {
            lo: [self.lo[0].min(o.lo[0]), self.lo[1].min(o.lo[1])],
            hi: [self.hi[0].max(o.hi[0]), self.hi[1].max(o.hi[1])],
            any_invalid: self.any_invalid || o.any_invalid,
        }
    }
}

/// The finest stored level of [`NormalBounds`]: nodes of `2^4 = 16` texels per side.
const FIRST_BOUNDS_LEVEL: usize = 4;

/// Ranges at most this many texels per side are bounded by reading their texels.
const SCAN_SPAN: i64 = 16;

/// A min–max pyramid of texel normals: level `l` node `(i, j)` bounds texels
/// `[i·2^l, (i+1)·2^l) × [j·2^l, (j+1)·2^l)` clipped to the map (no wrap inside a node).
/// Levels from [`FIRST_BOUNDS_LEVEL`] up are stored (about 0.1 byte per texel); a range of at
/// most [`SCAN_SPAN`] texels per side reads its texels instead.
#[derive(Clone, Debug)]
pub struct NormalBounds {
    map: Arc<NormalMap>,
    /// `(width, height, nodes)` of levels [`FIRST_BOUNDS_LEVEL`] and up.
    levels: Vec<(usize, usize, Vec<Bounds>)>,
    addressing: Addressing,
}

impl Bounds {
    fn of(t: Texel) -> Bounds {
        match t {
            Texel::Valid([s, t]) => Bounds {
                lo: [s, t],
                hi: [s, t],
                any_invalid: false,
            },
            Texel::Invalid => Bounds {
                any_invalid: true,
                ..Bounds::EMPTY
            },
        }
    }
}

impl NormalBounds {
    /// Builds the pyramid of `map` (rows of the finest stored level in parallel).
    pub fn new(map: Arc<NormalMap>) -> Self {
        use rayon::prelude::*;
        let (w, h) = (map.width(), map.height());
        let node = 1usize << FIRST_BOUNDS_LEVEL;
        let (nw, nh) = (w.div_ceil(node), h.div_ceil(node));
        let mut base = vec![Bounds::EMPTY; nw * nh];
        base.par_chunks_mut(nw).enumerate().for_each(|(nj, row)| {
            for (ni, out) in row.iter_mut().enumerate() {
                let mut b = Bounds::EMPTY;
                for j in nj * node..((nj + 1) * node).min(h) {
                    for i in ni * node..((ni + 1) * node).min(w) {
                        b = b.merge(Bounds::of(map.texel_at(i, j)));
                    }
                }
                *out = b;
            }
        });
        let mut levels = vec![(nw, nh, base)];
        while let Some((w, h, prev)) = levels.last().filter(|(w, h, _)| *w > 1 || *h > 1) {
            let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
            let mut next = Vec::with_capacity(nw * nh);
            for j in 0..nh {
                for i in 0..nw {
                    let mut b = Bounds::EMPTY;
                    for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let (x, y) = (2 * i + di, 2 * j + dj);
                        if x < *w && y < *h {
                            b = b.merge(prev[y * w + x]);
                        }
                    }
                    next.push(b);
                }
            }
            levels.push((nw, nh, next));
        }
        let addressing = map.addressing();
        NormalBounds {
            map,
            levels,
            addressing,
        }
    }

    /// Bytes held by the pyramid.
    pub fn memory_bytes(&self) -> usize {
        self.levels
            .iter()
            .map(|(_, _, v)| v.len() * std::mem::size_of::<Bounds>())
            .sum()
    }

    /// Bounds of the texels `[x0, x1] × [y0, y1]` (inclusive, any integers; wrapped or clamped
    /// per the map's addressing). Conservative: may include a few texels more.
    fn range(&self, x: (i64, i64), y: (i64, i64)) -> Bounds {
        let (w, h) = (self.map.width(), self.map.height());
        if x.1 - x.0 < SCAN_SPAN && y.1 - y.0 < SCAN_SPAN && x.1 >= x.0 && y.1 >= y.0 {
            let mut b = Bounds::EMPTY;
            for j in y.0..=y.1 {
                for i in x.0..=x.1 {
                    b = b.merge(Bounds::of(self.map.texel(i, j)));
                }
            }
            return b;
        }
        let span = (x.1 - x.0 + 1).max(y.1 - y.0 + 1).max(1) as u64;
        // Nodes of at least a quarter of the span: at most 5 per axis (6 if wrapped).
        let level = (span.next_power_of_two().trailing_zeros() as usize)
            .saturating_sub(2)
            .clamp(
                FIRST_BOUNDS_LEVEL,
                FIRST_BOUNDS_LEVEL + self.levels.len() - 1,
            );
        let xs = self.node_runs(x, w, level);
        let ys = self.node_runs(y, h, level);
        let (lw, _, nodes) = &self.levels[level - FIRST_BOUNDS_LEVEL];
        let mut b = Bounds::EMPTY;
        for &(j0, j1) in ys.iter().flatten() {
            for jn in j0..=j1 {
                for &(i0, i1) in xs.iter().flatten() {
                    for i in i0..=i1 {
                        b = b.merge(nodes[jn * lw + i]);
                    }
                }
            }
        }
        b
    }

    /// The node index runs at `level` covering texel indices `[a, b]` along an axis of `n`
    /// texels: at most two runs (a wrapped range splits at the map edge).
    fn node_runs(&self, (a, b): (i64, i64), n: usize, level: usize) -> [Option<(usize, usize)>; 2] {
        let n = n as i64;
        let node = |t: i64| (t >> level) as usize;
        if b - a + 1 >= n {
            return [Some((0, node(n - 1))), None];
        }
        match self.addressing {
            Addressing::Clamp => {
                let (a, b) = (a.clamp(0, n - 1), b.clamp(0, n - 1));
                [Some((node(a), node(b))), None]
            }
            Addressing::Wrap => {
                let (wa, wb) = (a.rem_euclid(n), b.rem_euclid(n));
                if wa <= wb {
                    [Some((node(wa), node(wb))), None]
                } else {
                    [Some((node(wa), node(n - 1))), Some((0, node(wb)))]
                }
            }
        }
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

    /// Bytes of `auto`'s own precomputation (smooth pyramid and normal bounds; the accurate
    /// evaluator's are on top).
    pub fn memory_bytes(&self) -> usize {
        self.smooth.memory_bytes() + self.bounds.memory_bytes()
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
        if diagonal <= self.max_spread * sr {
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
            Periodisation::of(cov, self.size.0, self.size.1, self.uniform_exponent)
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
            // overflow; found by fuzz/pndf_query): every texel, which is conservative.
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
    }

    #[test]
    fn normal_bounds_cover_brute_force_ranges() {
        for (w, h, addressing) in [
            (37, 20, Addressing::Wrap),
            (32, 32, Addressing::Clamp),
            (1, 1, Addressing::Wrap),
        ] {
            let map = generate(SurfaceKind::Bumps, w, h, 3).with_addressing(addressing);
            let nb = NormalBounds::new(Arc::new(map.clone()));
            for (x, y) in [
                ((-3, 5), (2, 9)),
                ((30, 44), (-7, -1)),
                ((0, 0), (0, 0)),
                ((-100, 100), (4, 4)),
            ] {
                let b = nb.range(x, y);
                let mut want = Bounds::EMPTY;
                for j in y.0..=y.1 {
                    for i in x.0..=x.1 {
                        if let Texel::Valid([s, t]) = map.texel(i, j) {
                            want = want.merge(Bounds {
                                lo: [s, t],
                                hi: [s, t],
                                any_invalid: false,
                            });
                        }
                    }
                }
                assert!(
                    b.lo[0] <= want.lo[0] && b.lo[1] <= want.lo[1],
                    "{w}x{h} {x:?} {y:?}"
                );
                assert!(
                    b.hi[0] >= want.hi[0] && b.hi[1] >= want.hi[1],
                    "{w}x{h} {x:?} {y:?}"
                );
                // Not the whole map unless the range is: the pyramid is local.
                if x.1 - x.0 < 8 && y.1 - y.0 < 8 && w > 16 {
                    let all = nb.range((0, w as i64 - 1), (0, h as i64 - 1));
                    assert!(b.hi[0] - b.lo[0] < all.hi[0] - all.lo[0]);
                }
            }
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
