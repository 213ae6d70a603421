//! The `prefiltered` method: a footprint of many texels sums the Gaussian lobes of the
//! prefiltered pyramid ([`crate::ndf::map::prefilter`]) at the level matching its size, not
//! the interpolant's triangles.
//!
//! **One lobe.** A lobe is a Gaussian `N((x, n); μ, Σ)` of mass `m` in position × normal.
//! Its share of `D(s) = ∫ G_p(x) G_r(n(x) − s) dx` is the closed form
//! `m · N(c; μx, Σxx + Σp) · N(s; μn + K(c − μx), Σnn − K Σxn + σr² I)` with
//! `K = Σnx (Σxx + Σp)⁻¹`: the footprint weights the lobe where it lies, and the normals the
//! footprint sees of it are conditioned on that (the cross term keeps a scratch's normals
//! tied to where it runs).
//!
//! **Level.** Nodes are squares of `h = 2^l` cells with `h ≤ ρ·σmin` (`ρ`, the *level ratio*,
//! [`LEVEL_RATIO`]; `σmin` the footprint's minor standard deviation), so the footprint varies
//! little over a node and a query reads about `(2κ/ρ)²` nodes whatever its size. Footprints
//! with `ρ·σmin` under 16 cells are below the pyramid's finest kept level; they, a wrap map's
//! footprint uniform along one axis, clamp footprints reaching the stretched outer ring, and
//! footprints needing more than [`MAX_NODES`] nodes go to the triangle method (`exact`
//! within the same tolerance). A footprint uniform over a wrap map's period reads the
//! coarsest level once, each lobe weighted `m / (W·H)`.
//!
//! **Bins.** The pyramid's class-0 bin width is `w ≤ β·σr` (`β`, the *bin ratio*,
//! [`BIN_RATIO`];
//! `w` a power of two, so materials with similar roughness share one pyramid).
//!
//! **Error.** Three sources, relative to the footprint's peak `D` (`tests/ndf_prefiltered.rs`):
//! - *binning*: a lobe replaces its normals by a Gaussian with the same moments. Like the
//!   triangle lobes of `exact` within a tolerance, the error falls fast with the lobe's
//!   support relative to `σr`. Triangles up to 256 bins wide are split into elements at
//!   most two bins wide, so on a smooth bumpy map at σ = 20 texels the error is under 0.1 %
//!   of the peak at `σr = 0.05` and 0.3 % at 0.005, and on the bench's 2048² scratched map
//!   0.2 % at 0.005; triangles wider than that keep wider lobes (bumps at `σr = 0.0005`:
//!   2–5 %). [`PrefilteredEvaluator::eval_plan`] reports the share of `D(s)` carried by
//!   lobes wider than [`WIDE_RATIO`]` σr`; `auto` takes the pyramid's answer only where that
//!   share is at most [`validated_wide_share`] (0.1 at 1 %). That check is an estimate
//!   validated like `auto`'s others (`tests/ndf_prefiltered.rs`: on the four procedural maps
//!   at σ = 16 and 32 texels and σr = 0.0005–0.05, all queries within 1 % while the pyramid
//!   answers 76 % of them; the pyramid answering every query: 87 % at σr = 0.0005);
//! - *within-node variation of `G_p`*: a lobe's positions are replaced by a Gaussian with
//!   their moments, exact to second order in `h/σmin`;
//! - *truncation*: nodes beyond the footprint's `κ` region and lobes whose support is beyond
//!   `κ σr` of `s` are skipped (`κ` from the tolerance, as `exact` within it).

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::exact::ExactEvaluator;
use crate::ndf::footprint::Footprint;
use crate::ndf::kernel::periodisation::{uniform_exponent, Periodisation};
use crate::ndf::kernel::region::{tolerance_cutoff, FootprintRegion};
use crate::ndf::kernel::target::periodisation_of;
use crate::ndf::map::index::{NormalIndex, TexelBoxTest};
use crate::ndf::map::prefilter::{
    Lobe, NodeLobes, PrefilteredPyramid, FIRST_LEVEL, GROUP, LAST_LEVEL,
};
use crate::ndf::mesh::SubdivisionError;
use crate::ndf::normal_map::{Addressing, NormalMap};
use glam::{DMat2, DVec2};
use std::f64::consts::TAU;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};

/// Level ratio `ρ`: nodes at most the footprint's minor deviation across.
pub const LEVEL_RATIO: f64 = 1.0;
/// Bin ratio `β`: class-0 bins at most `σr` wide.
pub const BIN_RATIO: f64 = 1.0;
/// Most nodes one query reads (else the triangle method answers it).
pub const MAX_NODES: f64 = 16384.0;
/// Lobes whose normal support is wider than this many `σr` are *wide*: their moment-matched
/// Gaussian is where the pyramid's binning error comes from (see
/// [`PrefilteredEvaluator::with_max_wide_share`]).
pub const WIDE_RATIO: f64 = 4.0;

/// The share of `D(s)` that wide lobes may carry for `auto` to take the pyramid's answer at
/// `tolerance`: `10·tolerance` (0.1 at 1 %), at most 0.5. Validated with `auto`'s realised
/// error in `tests/ndf_prefiltered.rs`.
pub fn validated_wide_share(tolerance: f64) -> f64 {
    (10.0 * tolerance).clamp(0.0, 0.5)
}

/// Bin exponents `e` (bin width `2^−e`) the pyramids cover.
const BIN_EXPONENTS: usize = 25;

/// The pyramids of one mesh, one per bin width, each built on first use (shared by every
/// evaluator over the map through [`NormalMap::derived`]).
#[derive(Debug)]
pub struct PyramidSet {
    /// The position–normal index the pyramids' passes find their cells with (`exact`'s).
    index: Arc<NormalIndex>,
    pyramids: [OnceLock<PrefilteredPyramid>; BIN_EXPONENTS],
}

impl PyramidSet {
    fn new(index: Arc<NormalIndex>) -> Self {
        PyramidSet {
            index,
            pyramids: std::array::from_fn(|_| OnceLock::new()),
        }
    }

    /// The pyramid of bin width `2^−e`.
    pub fn get(&self, e: usize) -> &PrefilteredPyramid {
        self.pyramids[e]
            .get_or_init(|| PrefilteredPyramid::new(self.index.clone(), 2f64.powi(-(e as i32))))
    }

    /// Bytes of every pyramid's built parts.
    pub fn memory_bytes(&self) -> usize {
        self.pyramids
            .iter()
            .filter_map(|p| p.get())
            .map(PrefilteredPyramid::memory_bytes)
            .sum()
    }
}

/// How one query is answered from the pyramid.
#[derive(Clone, Copy, Debug)]
pub enum Plan {
    /// Nodes of `level` over the footprint's region.
    Nodes {
        /// Pyramid level (`FIRST_LEVEL..=LAST_LEVEL`).
        level: u32,
        /// Bin exponent.
        bin: usize,
        /// The footprint's truncation region.
        region: FootprintRegion,
    },
    /// The whole period at the coarsest level, uniformly weighted.
    Uniform {
        /// Bin exponent.
        bin: usize,
    },
}

/// The `prefiltered` evaluator (see the module docs).
#[derive(Debug, Clone)]
pub struct PrefilteredEvaluator {
    set: Arc<PyramidSet>,
    fallback: ExactEvaluator,
    /// Footprint and roughness cut-off.
    kappa: f64,
    uniform_exponent: f64,
    /// Largest share of `D(s)` that lobes wider than [`WIDE_RATIO`]` σr` may carry for the
    /// pyramid's answer to be taken (else the triangle method answers); infinite: always.
    max_wide_share: f64,
    /// Bin ratio `β` (class-0 bins at most `β·σr` wide; [`BIN_RATIO`] unless changed).
    bin_ratio: f64,
    /// Queries the triangle method answered (no plan, or too wide a share), shared by clones.
    fallbacks: Arc<AtomicU64>,
}

impl PrefilteredEvaluator {
    /// `prefiltered` over `map` within `tolerance` (relative to the footprint's peak), its
    /// fallback `exact` within the same tolerance (built with `config`).
    pub fn new(
        map: Arc<NormalMap>,
        config: crate::ndf::PndfConfig,
        tolerance: f64,
    ) -> Result<Self, SubdivisionError> {
        let fallback = ExactEvaluator::new(map.clone(), config)?.within_tolerance(tolerance);
        Ok(Self::with_fallback(map, fallback, tolerance))
    }

    /// `prefiltered` over `map` with an existing triangle evaluator (its mesh's subdivision).
    pub fn with_fallback(map: Arc<NormalMap>, fallback: ExactEvaluator, tolerance: f64) -> Self {
        let index = fallback.index().clone();
        let key = 0x100 | index.mesh().subdiv() as u64;
        let set = map.derived(key, || PyramidSet::new(index));
        let t = tolerance.clamp(1e-9, 0.5);
        PrefilteredEvaluator {
            set,
            fallback,
            kappa: tolerance_cutoff(t),
            uniform_exponent: uniform_exponent(t),
            max_wide_share: f64::INFINITY,
            bin_ratio: BIN_RATIO,
            fallbacks: Arc::default(),
        }
    }

    /// This evaluator answering from the pyramid only where lobes wider than
    /// [`WIDE_RATIO`]` σr` carry at most `share` of `D(s)`, the triangle method elsewhere
    /// (`auto`'s use: [`validated_wide_share`]; infinite or NaN: always the pyramid).
    pub fn with_max_wide_share(self, share: f64) -> Self {
        PrefilteredEvaluator {
            max_wide_share: if share.is_nan() {
                f64::INFINITY
            } else {
                share.max(0.0)
            },
            ..self
        }
    }

    /// This evaluator with bin ratio `ratio` (class-0 bins at most `ratio·σr` wide, in
    /// `[1/64, 64]`; default [`BIN_RATIO`]): the knob of its speed–accuracy curve.
    pub fn with_bin_ratio(self, ratio: f64) -> Self {
        PrefilteredEvaluator {
            bin_ratio: if ratio.is_nan() {
                BIN_RATIO
            } else {
                ratio.clamp(1.0 / 64.0, 64.0)
            },
            ..self
        }
    }

    /// The accurate method `auto` is built with: the pyramid over `fallback` (`exact` within
    /// `tolerance`), its answers taken where wide lobes carry at most
    /// [`validated_wide_share`] of `D(s)`.
    pub fn for_auto(map: Arc<NormalMap>, fallback: ExactEvaluator, tolerance: f64) -> Self {
        Self::with_fallback(map, fallback, tolerance)
            .with_max_wide_share(validated_wide_share(tolerance))
    }

    /// `D(s)` from the pyramid, or `None` where the triangle method answers.
    fn pyramid_answer(&self, query: &PndfQuery) -> Option<f64> {
        self.planned_answer(query, self.plan(query)?)
    }

    /// [`Self::pyramid_answer`] by the plan of `query`'s footprint and roughness.
    fn planned_answer(&self, query: &PndfQuery, plan: Plan) -> Option<f64> {
        let v = self.eval_plan(query, plan, WIDE_RATIO * query.sigma_r)?;
        (v.wide <= self.max_wide_share * v.d || self.max_wide_share == f64::INFINITY).then_some(v.d)
    }

    /// Points the pyramid does not answer, answered (and counted) by the triangle method.
    fn refused(&self, footprint: &Footprint, sigma_r: f64, points: &[DVec2], out: &mut [f64]) {
        self.fallbacks
            .fetch_add(points.len() as u64, Ordering::Relaxed);
        self.fallback.eval_many(footprint, sigma_r, points, out);
    }

    /// The pyramids (their memory apart from the index's: [`PyramidSet::memory_bytes`]).
    pub fn pyramids(&self) -> &PyramidSet {
        &self.set
    }

    /// Queries answered by the triangle method since this evaluator was built.
    pub fn fallback_queries(&self) -> u64 {
        self.fallbacks.load(Ordering::Relaxed)
    }

    /// The plan for `query`, or `None` where the triangle method answers it.
    pub fn plan(&self, query: &PndfQuery) -> Option<Plan> {
        let sr = query.sigma_r;
        if !(sr > 0.0 && sr.is_finite() && query.s.is_finite()) {
            return None;
        }
        let bin = (1.0 / (self.bin_ratio * sr)).log2().ceil();
        if !(0.0..BIN_EXPONENTS as f64).contains(&bin) {
            return None;
        }
        let bin = bin as usize;
        let map = self.set.index.mesh().map();
        let fp = query.footprint;
        if map.addressing() == Addressing::Wrap {
            let (w, h) = (map.width(), map.height());
            match periodisation_of(&fp, sr, w, h, self.uniform_exponent) {
                Periodisation::Uniform => return Some(Plan::Uniform { bin }),
                Periodisation::Along(_) => return None,
                Periodisation::None => {}
            }
        }
        let sigma_min = fp.principal_axes().var_minor.sqrt();
        let level = (LEVEL_RATIO * sigma_min).log2().floor();
        if level.is_nan() || level < FIRST_LEVEL as f64 {
            return None;
        }
        let level = (level as u32).min(LAST_LEVEL);
        let region = FootprintRegion::new(&fp, self.kappa);
        let (lo, hi) = region.bounding_box();
        let h = (1u64 << level) as f64;
        let nodes = ((hi.x - lo.x) / h + 2.0) * ((hi.y - lo.y) / h + 2.0);
        if nodes.is_nan() || nodes > MAX_NODES {
            return None;
        }
        if map.addressing() == Addressing::Clamp {
            let (elo, ehi) = self.set.get(bin).extent();
            if lo.x < elo.x || lo.y < elo.y || hi.x > ehi.x || hi.y > ehi.y {
                return None;
            }
        }
        Some(Plan::Nodes { level, bin, region })
    }

    /// `D(s)` by `plan` (from [`Self::plan`]) and the part of it carried by lobes whose
    /// normal support is wider than `wide_width` (disk units); `None` when a part of the
    /// pyramid it needs is not built and the prefilter budget is spent.
    pub fn eval_plan(&self, query: &PndfQuery, plan: Plan, wide_width: f64) -> Option<PlanValue> {
        let sr2 = query.sigma_r * query.sigma_r;
        let s = query.s;
        let fp = &query.footprint;
        let hv = fp.half_vector_gradient();
        // A turning half vector: lobes of `n − H (x − c)`, reached from normals up to
        // `|H|·half` further away (half: the region's, none over a uniform period).
        let turning = hv != DMat2::ZERO;
        let widen = match plan {
            Plan::Nodes { region, .. } if turning => {
                let (lo, hi) = region.bounding_box();
                let half = 0.5 * (hi - lo);
                DVec2::new(
                    hv.x_axis.x.abs() * half.x + hv.y_axis.x.abs() * half.y,
                    hv.x_axis.y.abs() * half.x + hv.y_axis.y.abs() * half.y,
                )
            }
            _ => DVec2::ZERO,
        };
        let reach = DVec2::splat(self.kappa * query.sigma_r) + widen;
        let (s_lo, s_hi) = (s - reach, s + reach);
        let meets = |b: &[f32; 4]| {
            (b[0] as f64) <= s_hi.x
                && (b[2] as f64) >= s_lo.x
                && (b[1] as f64) <= s_hi.y
                && (b[3] as f64) >= s_lo.y
        };
        let wide = |b: &[f32; 4]| ((b[2] - b[0]).max(b[3] - b[1]) as f64) > wide_width;
        let map = self.set.index.mesh().map();
        let (w, h) = (map.width(), map.height());
        let mut sum = PlanValue::default();
        match plan {
            Plan::Uniform { bin } => {
                let p = self.set.get(bin);
                let [nx, ny] = p.nodes(LAST_LEVEL);
                let scale = 1.0 / (w * h) as f64;
                // Over a uniform period the turning adds `N(0, H Σ Hᵀ)` to the roughness.
                let spread = turning.then(|| hv * fp.cov() * hv.transpose());
                for j in 0..ny {
                    for i in 0..nx {
                        p.node_lobes(LAST_LEVEL, i, j, s_lo, s_hi, |node| {
                            let v =
                                node_sum(&node, &meets, &wide, |l| uniform_lobe(l, s, sr2, spread));
                            sum.d += scale * v.d;
                            sum.wide += scale * v.wide;
                        })?;
                    }
                }
            }
            Plan::Nodes { level, bin, region } => {
                let p = self.set.get(bin);
                let (rlo, rhi) = region.bounding_box();
                let (elo, _) = p.extent();
                let [nx, ny] = p.nodes(level);
                let hn = (1u64 << level) as f64;
                let cov = fp.cov();
                let c = fp.center();
                // The wrap map's periodic copies the region meets (one on a clamp map).
                for shift in self.fallback.walk().copies(&region).shifts() {
                    let span = |axis: usize, n: usize| {
                        let a = ((rlo[axis] - shift[axis] - elo[axis]) / hn).floor();
                        let b = ((rhi[axis] - shift[axis] - elo[axis]) / hn).floor();
                        let a = a.clamp(0.0, n as f64 - 1.0) as usize;
                        let b = b.clamp(0.0, n as f64 - 1.0) as usize;
                        a..=b
                    };
                    let local = c - shift;
                    for j in span(1, ny) {
                        for i in span(0, nx) {
                            let (blo, bhi) = p.node_box(level, i, j);
                            if !region.meets(blo + shift, bhi + shift) {
                                continue;
                            }
                            p.node_lobes(level, i, j, s_lo, s_hi, |node| {
                                let v = node_sum(&node, &meets, &wide, |l| {
                                    let m = LobeMoments::of(l);
                                    let m = if turning { m.turned(hv, local) } else { m };
                                    footprint_lobe(&m, local, cov, s, sr2)
                                });
                                sum.d += v.d;
                                sum.wide += v.wide;
                            })?;
                        }
                    }
                }
            }
        }
        let clean = |v: f64| if v.is_finite() { v.max(0.0) } else { 0.0 };
        Some(PlanValue {
            d: clean(sum.d),
            wide: clean(sum.wide),
        })
    }
}

/// What [`PrefilteredEvaluator::eval_plan`] returns.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanValue {
    /// `D(s)`.
    pub d: f64,
    /// The part of `d` carried by lobes wider than the width asked about.
    pub wide: f64,
}

/// `Σ value(lobe)` over a node's lobes whose support `meets` the query box (pruned by the
/// node's and groups' unions), and the part of it from lobes that are `wide`.
#[inline]
fn node_sum(
    node: &NodeLobes<'_>,
    meets: &impl Fn(&[f32; 4]) -> bool,
    wide: &impl Fn(&[f32; 4]) -> bool,
    value: impl Fn(&Lobe) -> f64,
) -> PlanValue {
    let mut sum = PlanValue::default();
    if !meets(&node.bounds) {
        return sum;
    }
    for (g, gb) in node.groups.iter().enumerate() {
        if !meets(gb) {
            continue;
        }
        for lobe in node.lobes[g * GROUP..].iter().take(GROUP) {
            if meets(&lobe.support) {
                let v = value(lobe);
                sum.d += v;
                if wide(&lobe.support) {
                    sum.wide += v;
                }
            }
        }
    }
    sum
}

/// A lobe's share of `D(s)` under a footprint uniform over the period (times `W·H`), the
/// roughness widened by `spread` where the half vector turns.
#[inline]
fn uniform_lobe(lobe: &Lobe, s: DVec2, sr2: f64, spread: Option<DMat2>) -> f64 {
    let [a, b, d] = lobe.normal_cov.map(f64::from);
    let (a, d) = (a + sr2, d + sr2);
    let (a, b, d) = match spread {
        Some(m) => (a + m.x_axis.x, b + m.x_axis.y, d + m.y_axis.y),
        None => (a, b, d),
    };
    let det = a * d - b * b;
    let e = s - DVec2::new(lobe.normal[0] as f64, lobe.normal[1] as f64);
    let q = (d * e.x * e.x - 2.0 * b * e.x * e.y + a * e.y * e.y) / det;
    lobe.mass as f64 * (-0.5 * q).exp() / (TAU * det.sqrt())
}

/// A lobe's moments in `f64`: position–normal Gaussian of [`Lobe`].
#[derive(Clone, Copy, Debug)]
struct LobeMoments {
    mass: f64,
    pos: DVec2,
    /// `[xx, xy, yy]`.
    pos_cov: [f64; 3],
    normal: DVec2,
    /// `[ss, st, tt]`.
    normal_cov: [f64; 3],
    /// `cov(n, x)`: `[s·x, s·y, t·x, t·y]`.
    cross: [f64; 4],
}

impl LobeMoments {
    #[inline]
    fn of(l: &Lobe) -> Self {
        LobeMoments {
            mass: l.mass as f64,
            pos: DVec2::new(l.pos[0] as f64, l.pos[1] as f64),
            pos_cov: l.pos_cov.map(f64::from),
            normal: DVec2::new(l.normal[0] as f64, l.normal[1] as f64),
            normal_cov: l.normal_cov.map(f64::from),
            cross: l.cross.map(f64::from),
        }
    }

    /// The moments of `(x, n − H (x − c))`, the lobe a turning half vector sees: mean
    /// `n̄ − H (x̄ − c)`, cross `X − H P`, normal covariance `N − X Hᵀ − H Xᵀ + H P Hᵀ`.
    #[inline]
    fn turned(self, h: DMat2, c: DVec2) -> Self {
        let [pxx, pxy, pyy] = self.pos_cov;
        let p = DMat2::from_cols(DVec2::new(pxx, pxy), DVec2::new(pxy, pyy));
        let [sx, sy, tx, ty] = self.cross;
        // Columns x, y; rows s, t.
        let x = DMat2::from_cols(DVec2::new(sx, tx), DVec2::new(sy, ty));
        let [nss, nst, ntt] = self.normal_cov;
        let n = DMat2::from_cols(DVec2::new(nss, nst), DVec2::new(nst, ntt));
        let hp = h * p;
        let x2 = x - hp;
        let n2 = n - x * h.transpose() - h * x.transpose() + hp * h.transpose();
        LobeMoments {
            normal: self.normal - h * (self.pos - c),
            cross: [x2.x_axis.x, x2.y_axis.x, x2.x_axis.y, x2.y_axis.y],
            normal_cov: [
                n2.x_axis.x.max(0.0),
                0.5 * (n2.x_axis.y + n2.y_axis.x),
                n2.y_axis.y.max(0.0),
            ],
            ..self
        }
    }
}

/// A lobe's share of `D(s)` under the footprint `N(c, Σp)` (see the module docs).
#[inline]
fn footprint_lobe(lobe: &LobeMoments, c: DVec2, cov: DMat2, s: DVec2, sr2: f64) -> f64 {
    let [pxx, pxy, pyy] = lobe.pos_cov;
    let (a, b, d) = (pxx + cov.x_axis.x, pxy + cov.x_axis.y, pyy + cov.y_axis.y);
    let det_a = a * d - b * b;
    let inv = 1.0 / det_a;
    let (ia, ib, id) = (d * inv, -b * inv, a * inv);
    let dx = c - lobe.pos;
    let qx = ia * dx.x * dx.x + 2.0 * ib * dx.x * dx.y + id * dx.y * dx.y;
    // K = Σnx A⁻¹ (rows: normal s, t; columns: x, y).
    let [sx, sy, tx, ty] = lobe.cross;
    let k = [
        [sx * ia + sy * ib, sx * ib + sy * id],
        [tx * ia + ty * ib, tx * ib + ty * id],
    ];
    let mean = DVec2::new(
        lobe.normal.x + k[0][0] * dx.x + k[0][1] * dx.y,
        lobe.normal.y + k[1][0] * dx.x + k[1][1] * dx.y,
    );
    // C' = Σnn − K Σxn + σr² I (Σxn = Σnxᵀ).
    let [nss, nst, ntt] = lobe.normal_cov;
    let css = (nss - (k[0][0] * sx + k[0][1] * sy)).max(0.0) + sr2;
    let cst = nst - (k[0][0] * tx + k[0][1] * ty);
    let ctt = (ntt - (k[1][0] * tx + k[1][1] * ty)).max(0.0) + sr2;
    let det_c = (css * ctt - cst * cst).max(sr2 * sr2);
    let e = s - mean;
    let qn = (ctt * e.x * e.x - 2.0 * cst * e.x * e.y + css * e.y * e.y) / det_c;
    lobe.mass * (-0.5 * (qx + qn)).exp() / (TAU * TAU * (det_a * det_c).sqrt())
}

impl PndfEvaluator for PrefilteredEvaluator {
    fn name(&self) -> &'static str {
        "prefiltered"
    }

    /// The pyramids' built parts and the triangle method's index.
    fn memory_bytes(&self) -> usize {
        self.set.memory_bytes() + self.fallback.memory_bytes()
    }

    fn capped_queries(&self) -> u64 {
        self.fallback.capped_queries()
    }

    fn eval(&self, query: &PndfQuery) -> f64 {
        match self.pyramid_answer(query) {
            Some(d) => d,
            None => {
                self.fallbacks.fetch_add(1, Ordering::Relaxed);
                self.fallback.eval(query)
            }
        }
    }

    /// Footprints without a plan go to the triangle method's `eval_many` whole (its shared
    /// traversal); otherwise each point is answered from the pyramid where it is accepted and
    /// each run of consecutive refused points by the triangle method's `eval_many` (no
    /// allocation).
    fn eval_many(&self, footprint: &Footprint, sigma_r: f64, points: &[DVec2], out: &mut [f64]) {
        let probe = PndfQuery {
            footprint: *footprint,
            sigma_r,
            s: DVec2::ZERO,
        };
        // The plan depends on the footprint and σr alone (and on `s` only being finite).
        let Some(plan) = self.plan(&probe) else {
            return self.refused(footprint, sigma_r, points, out);
        };
        let n = points.len().min(out.len());
        let mut refused_from = None;
        for i in 0..n {
            let query = PndfQuery {
                footprint: *footprint,
                sigma_r,
                s: points[i],
            };
            let answer = query
                .s
                .is_finite()
                .then(|| self.planned_answer(&query, plan))
                .flatten();
            match answer {
                Some(d) => {
                    if let Some(a) = refused_from.take() {
                        self.refused(footprint, sigma_r, &points[a..i], &mut out[a..i]);
                    }
                    out[i] = d;
                }
                None => {
                    refused_from.get_or_insert(i);
                }
            }
        }
        if let Some(a) = refused_from {
            self.refused(footprint, sigma_r, &points[a..n], &mut out[a..n]);
        }
    }
}
