//! The exact P-NDF (DESIGN.md §3): per triangle the Gaussian product in closed form, times
//! the bivariate normal mass of the whitened triangle (Owen's T), with min–max pruning.

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::footprint::{Footprint, PrincipalAxes};
use crate::ndf::gauss::{bvn_triangle_probability, bvn_triangle_probability_fast, std_normal_sf};
use crate::ndf::map::index::{NormalIndex, TexelBoxTest};
use crate::ndf::mesh::{CellVertices, MeshView, SubdivisionError};
use crate::ndf::normal_map::{Addressing, NormalMap};
use glam::{DMat2, DVec2};
use std::f64::consts::TAU;
use std::marker::PhantomData;
use std::ops::RangeInclusive;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Mesh and pruning parameters shared by the triangle-based evaluators.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PndfConfig {
    /// Subdivision `k` (sub-cells per cell side), `1..=8`; default 4.
    pub subdiv: u32,
    /// Footprint cut-off in standard deviations; default 5.
    pub kappa_p: f64,
    /// Roughness cut-off in `σr`; default 5.
    pub kappa_r: f64,
}

impl Default for PndfConfig {
    fn default() -> Self {
        PndfConfig {
            subdiv: 4,
            kappa_p: 5.0,
            kappa_r: 5.0,
        }
    }
}

/// The footprint's truncation region: the axis box `c ± κ√diag Σ` and the slabs
/// `|uᵢ·(x − c)| ≤ κσᵢ` along Σ's eigenvectors.
#[derive(Clone, Copy, Debug)]
pub struct FootprintRegion {
    center: DVec2,
    half: DVec2,
    axes: [DVec2; 2],
    axis_half: [f64; 2],
    kappa: f64,
}

/// Most evaluation points that share one traversal in [`TriangleEvaluator::eval_many_with`].
pub const GROUP_MAX: usize = 8;

/// Cut-off of clamp's stretched outer ring, in footprint standard deviations.
const RING_KAPPA: f64 = 40.0;

impl FootprintRegion {
    /// The region of `footprint` at cut-off `kappa`.
    pub fn new(footprint: &Footprint, kappa: f64) -> Self {
        let axes = footprint.principal_axes();
        FootprintRegion {
            center: footprint.center(),
            half: footprint.box_half_extent(kappa),
            axes: [axes.major, axes.major.perp()],
            axis_half: [kappa * axes.var_major.sqrt(), kappa * axes.var_minor.sqrt()],
            kappa,
        }
    }

    /// The axis-aligned region `centre ± half` (infinite halves: no bound along that axis).
    pub fn open(centre: DVec2, half: DVec2) -> Self {
        FootprintRegion {
            center: centre,
            half,
            axes: [DVec2::X, DVec2::Y],
            axis_half: [half.x, half.y],
            kappa: f64::INFINITY,
        }
    }

    /// Whether the box `[lo, hi]` lies inside the region (inside the axis box and every
    /// slab), so that every box within it meets the region.
    #[inline]
    pub fn contains(&self, lo: DVec2, hi: DVec2) -> bool {
        let (blo, bhi) = (self.center - self.half, self.center + self.half);
        if !(lo.cmpge(blo).all() && hi.cmple(bhi).all()) {
            return false;
        }
        let mid = 0.5 * (lo + hi) - self.center;
        let ext = 0.5 * (hi - lo);
        self.axes
            .iter()
            .zip(self.axis_half)
            .all(|(u, half)| mid.dot(*u).abs() + ext.x * u.x.abs() + ext.y * u.y.abs() <= half)
    }

    /// The box `c ± 40·√diag Σ` that clamp's stretched outer ring covers (no mass beyond).
    pub fn ring_box(&self) -> (DVec2, DVec2) {
        let r = self.half * (RING_KAPPA / self.kappa);
        (self.center - r, self.center + r)
    }

    /// Lower and upper corners of the axis box.
    pub fn bounding_box(&self) -> (DVec2, DVec2) {
        (self.center - self.half, self.center + self.half)
    }
}

impl TexelBoxTest for FootprintRegion {
    #[inline]
    fn meets(&self, lo: DVec2, hi: DVec2) -> bool {
        let (blo, bhi) = (self.center - self.half, self.center + self.half);
        if lo.x > bhi.x || hi.x < blo.x || lo.y > bhi.y || hi.y < blo.y {
            return false;
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return true;
        }
        // Separating-axis test along the ellipse axes.
        let mid = 0.5 * (lo + hi) - self.center;
        let ext = 0.5 * (hi - lo);
        for (u, half) in self.axes.iter().zip(self.axis_half) {
            let r = ext.x * u.x.abs() + ext.y * u.y.abs();
            if (mid.dot(*u)).abs() > half + r {
                return false;
            }
        }
        true
    }

    fn bounding_box(&self) -> (DVec2, DVec2) {
        (self.center - self.half, self.center + self.half)
    }
}

/// Per-query constants of the footprint Gaussian.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Gaussian2 {
    cov: DMat2,
    inv: DMat2,
    /// `adj Σ = det Σ · Σ⁻¹`.
    adj: DMat2,
    det: f64,
}

impl Gaussian2 {
    pub(crate) fn new(cov: DMat2) -> Self {
        let det = cov.determinant();
        let adj = DMat2::from_cols(
            DVec2::new(cov.y_axis.y, -cov.x_axis.y),
            DVec2::new(-cov.y_axis.x, cov.x_axis.x),
        );
        Gaussian2 {
            cov,
            inv: adj * (1.0 / det),
            adj,
            det,
        }
    }
}

/// `∫_T N(y; 0, Σ) N(n(y) − s; 0, σr² I) dy` over the triangle with vertices `y` (relative
/// to the footprint centre) and vertex values `n`; `sr2 = σr²`.
#[inline]
pub(crate) fn triangle_integral<K: TriangleMass>(
    y: [DVec2; 3],
    n: [DVec2; 3],
    s: DVec2,
    g: &Gaussian2,
    sr2: f64,
) -> f64 {
    match TrianglePrep::new(y, n, g, sr2) {
        Some(t) => t.integral::<K>(s, g),
        None => 0.0,
    }
}

/// The part of [`triangle_integral`] that does not depend on the evaluation point `s`:
/// the normal field's gradient `J`, `M = σr² I + J Σ Jᵀ` and the whitening of
/// `A = Σ⁻¹ + JᵀJ/σr²`. Computed once per triangle and footprint, it serves every `s`
/// ([`TrianglePrep::integral`] gives bit-for-bit the value [`triangle_integral`] gives).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TrianglePrep {
    y: [DVec2; 3],
    n0: DVec2,
    /// `J y₀`.
    jy0: DVec2,
    /// `adj J`, `Jᵀ`, `adj M`.
    adj_j: DMat2,
    jt: DMat2,
    adj_m: DMat2,
    sr2: f64,
    det_m: f64,
    /// `2π √det M`.
    norm: f64,
    /// Cholesky factor of `A`: `l11, l21, l22`.
    l: [f64; 3],
}

impl TrianglePrep {
    /// `None` for a degenerate or non-finite triangle (whose integral is 0).
    #[inline]
    pub(crate) fn new(y: [DVec2; 3], n: [DVec2; 3], g: &Gaussian2, sr2: f64) -> Option<Self> {
        let e1 = y[1] - y[0];
        let e2 = y[2] - y[0];
        let det_e = e1.perp_dot(e2);
        if det_e == 0.0 || !det_e.is_finite() {
            return None;
        }
        // J = [n1−n0, n2−n0] · [e1, e2]⁻¹.
        let dn = DMat2::from_cols(n[1] - n[0], n[2] - n[0]);
        let e_inv =
            DMat2::from_cols(DVec2::new(e2.y, -e1.y), DVec2::new(-e2.x, e1.x)) * (1.0 / det_e);
        let j = dn * e_inv;
        // M = σr² I + J Σ Jᵀ; det M = σr⁴ + σr² tr(JΣJᵀ) + det(J)² det Σ (no cancellation).
        let jsjt = j * g.cov * j.transpose();
        let det_j = j.determinant();
        let det_m = sr2 * sr2 + sr2 * (jsjt.x_axis.x + jsjt.y_axis.y) + det_j * det_j * g.det;
        let adj_j = DMat2::from_cols(
            DVec2::new(j.y_axis.y, -j.x_axis.y),
            DVec2::new(-j.y_axis.x, j.x_axis.x),
        );
        let adj_m = DMat2::from_cols(
            DVec2::new(jsjt.y_axis.y + sr2, -jsjt.x_axis.y),
            DVec2::new(-jsjt.y_axis.x, jsjt.x_axis.x + sr2),
        );
        // A = Σ⁻¹ + JᵀJ/σr² = L Lᵀ.
        let a11 = g.inv.x_axis.x + j.x_axis.length_squared() / sr2;
        let a21 = g.inv.x_axis.y + j.x_axis.dot(j.y_axis) / sr2;
        let det_a = det_m / (g.det * sr2 * sr2);
        let l11 = a11.sqrt();
        let l21 = a21 / l11;
        let l22 = (det_a / a11).sqrt();
        Some(TrianglePrep {
            y,
            n0: n[0],
            jy0: j * y[0],
            adj_j,
            jt: j.transpose(),
            adj_m,
            sr2,
            det_m,
            norm: TAU * det_m.sqrt(),
            l: [l11, l21, l22],
        })
    }

    /// The triangle's integral at the evaluation point `s` (`g`: the footprint Gaussian the
    /// triangle was prepared with).
    #[inline]
    pub(crate) fn integral<K: TriangleMass>(&self, s: DVec2, g: &Gaussian2) -> f64 {
        let sr2 = self.sr2;
        let det_m = self.det_m;
        // e = n(c) − s with n extended affinely.
        let e = self.n0 - s - self.jy0;
        // eᵀ adj(M) e = σr²|e|² + wᵀ adj(Σ) w with w = adj(J) e.
        let w = self.adj_j * e;
        let q0 = (sr2 * e.length_squared() + w.dot(g.adj * w)).max(0.0) / det_m;
        let whole = (-0.5 * q0).exp() / self.norm;
        // Also catches NaN.
        if whole.is_nan() || whole <= 0.0 {
            return 0.0;
        }
        // μ = −Σ Jᵀ M⁻¹ e; z = Lᵀ (y − μ).
        let mu = -(g.cov * (self.jt * (self.adj_m * e))) / det_m;
        let [l11, l21, l22] = self.l;
        let whiten = |p: DVec2| {
            let d = p - mu;
            DVec2::new(l11 * d.x + l21 * d.y, l22 * d.y)
        };
        let y = &self.y;
        let p = K::mass(whiten(y[0]), whiten(y[1]), whiten(y[2]));
        let v = whole * p;
        if v.is_finite() {
            v
        } else {
            0.0
        }
    }
}

/// One triangle's integral as a Gaussian lobe: `|T| · N(ȳ; 0, Σ) · N(s; n̄, C + σr² I)` with
/// `ȳ` its centroid (relative to the footprint centre), `n̄` and `C` the mean and covariance
/// of its normals over it (see [`TriangleEvaluator::within_tolerance`]).
#[derive(Clone, Copy, Debug)]
struct TriangleLobe {
    mean: DVec2,
    /// `(C + σr² I)⁻¹`.
    inv: DMat2,
    /// `|T| · N(ȳ; 0, Σ) / (2π √det(C + σr² I))`.
    weight: f64,
}

impl TriangleLobe {
    #[inline]
    fn new(y: [DVec2; 3], n: [DVec2; 3], g: &Gaussian2, sr2: f64) -> Self {
        let area = 0.5 * (y[1] - y[0]).perp_dot(y[2] - y[0]).abs();
        let centroid = (y[0] + y[1] + y[2]) / 3.0;
        let mean = (n[0] + n[1] + n[2]) / 3.0;
        // Covariance of a uniform triangle: (1/12) Σ (vᵢ − n̄)(vᵢ − n̄)ᵀ.
        let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
        for v in n {
            let d = v - mean;
            cxx += d.x * d.x;
            cxy += d.x * d.y;
            cyy += d.y * d.y;
        }
        let (a, b, d) = (cxx / 12.0 + sr2, cxy / 12.0, cyy / 12.0 + sr2);
        let det = a * d - b * b;
        let inv = DMat2::from_cols(DVec2::new(d, -b), DVec2::new(-b, a)) * (1.0 / det);
        let footprint = (-0.5 * centroid.dot(g.inv * centroid)).exp() / (TAU * g.det.sqrt());
        TriangleLobe {
            mean,
            inv,
            weight: area * footprint / (TAU * det.sqrt()),
        }
    }

    #[inline]
    fn at(&self, s: DVec2) -> f64 {
        let d = s - self.mean;
        let v = self.weight * (-0.5 * d.dot(self.inv * d)).exp();
        if v.is_finite() {
            v
        } else {
            0.0
        }
    }
}

/// Lower and upper corners of the normal box of some vertex values.
#[inline]
pub(crate) fn normal_box(n: &[DVec2]) -> (DVec2, DVec2) {
    let mut lo = n[0];
    let mut hi = n[0];
    for v in &n[1..] {
        lo = lo.min(*v);
        hi = hi.max(*v);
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

/// How a footprint's periodisation over a wrap map simplifies (Poisson summation: the
/// periodised density's Fourier coefficients are `exp(−2π² kᵀΣk)` at the dual-lattice
/// vectors `k = (i/W, j/H)`; it is uniform to about `e^(−L)` relative when every non-zero
/// one is below that).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Periodisation {
    /// Uniform over the period: `2π² min_{k≠0} kᵀΣk ≥ L` (the shortest dual-lattice vector
    /// in the metric Σ, by Lagrange–Gauss reduction; a footprint stretched along a direction
    /// that is not a short lattice direction is uniform long before its minor axis spans a
    /// period).
    Uniform,
    /// Uniform along axis 0 (x) or 1 (y) for every position across it: the conditional
    /// variance along that axis is at least `L · period² / 2π²`.
    Along(usize),
    /// Neither.
    None,
}

/// `min kᵀΣk` over the non-zero vectors `k = (i/W, j/H)` of the dual lattice of a `w × h`
/// period (Lagrange–Gauss reduction of the basis `(1/W, 0)`, `(0, 1/H)` in the metric `Σ`);
/// 0 for a non-finite or degenerate metric.
pub(crate) fn shortest_dual_vector(cov: DMat2, w: usize, h: usize) -> f64 {
    let q = |k: DVec2| k.dot(cov * k);
    let (mut b1, mut b2) = (
        DVec2::new(1.0 / w as f64, 0.0),
        DVec2::new(0.0, 1.0 / h as f64),
    );
    for _ in 0..200 {
        if q(b1) > q(b2) {
            std::mem::swap(&mut b1, &mut b2);
        }
        let (q1, b) = (q(b1), b1.dot(cov * b2));
        if !(q1 > 0.0 && q1.is_finite() && b.is_finite()) {
            return 0.0;
        }
        let mu = (b / q1).round();
        if mu == 0.0 {
            return q1;
        }
        b2 -= b1 * mu;
    }
    q(b1).min(q(b2))
}

/// The exponent `L` of the exact methods: the periodised footprint is taken as uniform where
/// it is so to `e⁻⁴⁰` relative (below `f64` resolution).
pub(crate) const EXACT_UNIFORM_EXPONENT: f64 = 40.0;

/// The footprint and roughness cut-off within an error tolerance `t` (relative to the
/// peak): `κ` with `Q(κ) = t/40` (bisection), clamped to `[2.5, 5]`.
pub(crate) fn tolerance_cutoff(t: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 10.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if std_normal_sf(mid) > t / 40.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi.clamp(2.5, 5.0)
}

/// The exponent `L` within an error tolerance `t` (relative to the peak): `ln(40/t)`, so the
/// periodised footprint deviates from uniform by about `t/10`.
pub(crate) fn uniform_exponent(tolerance: f64) -> f64 {
    (40.0 / tolerance.clamp(1e-9, 0.5))
        .ln()
        .min(EXACT_UNIFORM_EXPONENT)
}

impl Periodisation {
    /// The simplification of covariance `cov` on a `w × h` wrap map at exponent `l`.
    pub fn of(cov: DMat2, w: usize, h: usize, l: f64) -> Self {
        if !cov.is_finite() {
            return Periodisation::None;
        }
        let k = l / (2.0 * std::f64::consts::PI.powi(2));
        if shortest_dual_vector(cov, w, h) >= k {
            return Periodisation::Uniform;
        }
        let det = cov.determinant();
        let (a, d) = (cov.x_axis.x, cov.y_axis.y);
        let (wf, hf) = (w as f64, h as f64);
        // Conditional variances var(x | y) = det/d and var(y | x) = det/a.
        let along_x = det / d >= k * wf * wf;
        let along_y = det / a >= k * hf * hf;
        match (along_x, along_y) {
            (true, false) => Periodisation::Along(0),
            (false, true) => Periodisation::Along(1),
            // Both (a footprint wide along both axes but not uniform): the general path.
            _ => Periodisation::None,
        }
    }
}

/// Whether `2π² kᵀΣk ≥ 40` for every non-zero dual-lattice vector of a `w × h` period, so
/// the periodised footprint is uniform to `e⁻⁴⁰` relative (Poisson summation).
pub(crate) fn periodised_is_uniform(cov: DMat2, w: usize, h: usize) -> bool {
    let l_min = PrincipalAxes::of(cov).var_minor;
    let p = w.max(h) as f64;
    2.0 * std::f64::consts::PI.powi(2) * l_min / (p * p) >= 40.0
}

/// Radius (texels) of the local Gaussian that stands in for a uniform weight on one triangle
/// in the periodised-uniform mode; the weight varies by < 2.5e-7 across a texel.
pub(crate) const UNIFORM_PROXY_RADIUS: f64 = 1024.0;

/// The standard bivariate normal mass of a (whitened) triangle: the one step in which the
/// triangle-based methods differ (`exact`: Owen's T; `yan14`: the published approximation).
pub trait TriangleMass: Send + Sync + 'static {
    /// The method's name as used on the command line.
    const NAME: &'static str;
    /// `P[Z ∈ triangle(p0, p1, p2)]` for `Z ~ N(0, I)`, in `[0, 1]`.
    fn mass(p0: DVec2, p1: DVec2, p2: DVec2) -> f64;
}

/// Exact triangle mass through Owen's T ([`bvn_triangle_probability_fast`]: the scalar
/// [`bvn_triangle_probability`]'s decomposition with a vectorised exponential).
#[derive(Clone, Copy, Debug, Default)]
pub struct OwensT;

impl TriangleMass for OwensT {
    const NAME: &'static str = "exact";
    #[inline]
    fn mass(p0: DVec2, p1: DVec2, p2: DVec2) -> f64 {
        bvn_triangle_probability_fast(p0, p1, p2)
    }
}

/// A P-NDF evaluator that integrates the footprint × roughness Gaussian over the
/// interpolant's triangles in closed form, with min–max pruning (DESIGN.md §3); `K` computes
/// each triangle's Gaussian mass.
#[derive(Debug)]
pub struct TriangleEvaluator<K: TriangleMass> {
    /// The mesh and its position–normal index (shared by clones and by every evaluator
    /// built with [`TriangleEvaluator::with_index`]).
    index: Arc<NormalIndex>,
    config: PndfConfig,
    /// Triangles whose normal box is at most this many `σr` wide are integrated as
    /// moment-matched Gaussian lobes (see [`TriangleEvaluator::within_tolerance`]); 0: none.
    lobe_ratio: f64,
    /// Exponent `L` of the periodisation test ([`Periodisation::of`]).
    uniform_exponent: f64,
    /// Queries narrowed by the work cap ([`MAX_PERIODS`]), shared by clones.
    capped: Arc<AtomicU64>,
    kernel: PhantomData<fn() -> K>,
}

/// Work cap of the triangle methods on wrap maps, along each axis: the most map periods a
/// footprint's truncation box may span. Beyond it (or beyond [`MAX_REGION_TEXELS`]) a
/// footprint is first replaced by an equivalent one where that is exact (see
/// [`TriangleEvaluator::bounded_footprint`]), else narrowed to fit and the query is counted
/// ([`PndfEvaluator::capped_queries`]): a coarser answer, reported, never a hang.
pub const MAX_PERIODS: f64 = 16.0;

/// Work cap of the triangle methods on wrap maps, in area: the most texels (counting every
/// periodic copy) a footprint's truncation region `4κ²√det Σ` may cover, or the map's own
/// texel count where that is larger (a query may always see the whole map once, as on a
/// clamp map). 2²² texels: one 2048² map.
pub const MAX_REGION_TEXELS: f64 = 4_194_304.0;

/// Largest accepted footprint and roughness cut-off `κ` (standard deviations): beyond ~38.6
/// the Gaussian's tail `e^(−κ²/2)` is below the smallest normal `f64`, so a larger `κ` only
/// adds work. Larger cut-offs act as this one.
pub const MAX_KAPPA: f64 = 40.0;

impl PndfConfig {
    /// The configuration with each cut-off above [`MAX_KAPPA`] lowered to it (the same
    /// answer in `f64`, bounded work); what the evaluators store.
    pub fn with_bounded_cutoffs(self) -> Self {
        PndfConfig {
            kappa_p: self.kappa_p.min(MAX_KAPPA),
            kappa_r: self.kappa_r.min(MAX_KAPPA),
            ..self
        }
    }
}

impl<K: TriangleMass> Clone for TriangleEvaluator<K> {
    fn clone(&self) -> Self {
        TriangleEvaluator {
            index: self.index.clone(),
            config: self.config,
            lobe_ratio: self.lobe_ratio,
            uniform_exponent: self.uniform_exponent,
            capped: self.capped.clone(),
            kernel: PhantomData,
        }
    }
}

/// The exact P-NDF evaluator (`exact`).
pub type ExactEvaluator = TriangleEvaluator<OwensT>;

impl<K: TriangleMass> TriangleEvaluator<K> {
    /// The evaluator over `map`, with the map's shared position–normal index for this
    /// subdivision ([`NormalMap::derived`]; built empty on first use, its tiles on first
    /// touch).
    pub fn new(map: Arc<NormalMap>, config: PndfConfig) -> Result<Self, SubdivisionError> {
        let mesh = MeshView::new(map.clone(), config.subdiv)?;
        let index = map.derived(u64::from(config.subdiv), || NormalIndex::new(mesh));
        Ok(Self::with_index(index, config))
    }

    /// The evaluator over an existing index (the mesh's subdivision is the index's; the
    /// cut-offs are `config`'s).
    pub fn with_index(index: Arc<NormalIndex>, config: PndfConfig) -> Self {
        TriangleEvaluator {
            config: PndfConfig {
                subdiv: index.mesh().subdiv() as u32,
                ..config.with_bounded_cutoffs()
            },
            index,
            lobe_ratio: 0.0,
            uniform_exponent: EXACT_UNIFORM_EXPONENT,
            capped: Arc::default(),
            kernel: PhantomData,
        }
    }

    /// This evaluator answering within an error `tolerance` relative to the footprint's
    /// peak `D` (how `auto` uses it), where the exact method answers within about 1e-6:
    ///
    /// - **cut-offs** `κp = κr = κ(t)` with `Q(κ) = t/40` (3.48 at 1 %; clamped to
    ///   `[2.5, 5]`): the footprint mass outside the region and the roughness tail are then
    ///   about a tenth of the tolerance;
    /// - **periodisation**: on a wrap map the footprint is taken as uniform over the period
    ///   (or along one axis) where it is so to `t/40` relative, not `e⁻⁴⁰`
    ///   ([`Periodisation`]): one period is integrated instead of every copy;
    /// - **lobes**: a triangle whose normal box is at most `τ(t) = 2·(t/1 %)^⅓` `σr` wide
    ///   (clamped to `[0.5, 3]`) is integrated as one Gaussian: its area times the footprint
    ///   at its centroid times `N(s; n̄, C + σr² I)`, with `n̄` and `C` the mean and covariance
    ///   of its normals (uniform over the triangle): one exponential instead of an Owen's T
    ///   mass. The moment-matched lobe's error falls fast with the triangle's normal width
    ///   relative to `σr` (at `τ = 2`: at most 0.2 % of the peak on the four procedural maps
    ///   at σ = 2–16 texels, `docs/PERFORMANCE.md`).
    ///
    /// The realised error is validated with `auto`'s (`tests/ndf_lod.rs`).
    pub fn within_tolerance(&self, tolerance: f64) -> Self {
        let t = tolerance.clamp(1e-9, 0.5);
        let kappa = tolerance_cutoff(t);
        TriangleEvaluator {
            config: PndfConfig {
                kappa_p: kappa,
                kappa_r: kappa,
                ..self.config
            },
            lobe_ratio: (2.0 * (t / 0.01).cbrt()).clamp(0.5, 3.0),
            uniform_exponent: uniform_exponent(t),
            ..self.clone()
        }
    }

    /// This evaluator with lobe ratio `ratio` (see [`Self::within_tolerance`]; 0 = none, the
    /// exact method): a knob for benchmarks and the tests' deliberately loose settings.
    pub fn with_lobe_ratio(&self, ratio: f64) -> Self {
        TriangleEvaluator {
            lobe_ratio: if ratio.is_nan() { 0.0 } else { ratio.max(0.0) },
            ..self.clone()
        }
    }

    /// The lobe ratio `τ` (0 for the exact method).
    pub fn lobe_ratio(&self) -> f64 {
        self.lobe_ratio
    }

    /// The footprint a query is evaluated with: `footprint` itself unless, on a wrap map, its
    /// truncation box (at `kappa`) spans more than [`MAX_PERIODS`] periods along an axis or
    /// its truncation region covers more than [`MAX_REGION_TEXELS`] (or the map's texel
    /// count, if larger). Then, along each axis whose conditional variance (x given y, or y
    /// given x) is at least `2.03·P²` — where the periodised footprint is uniform along that
    /// axis to `e⁻⁴⁰` by Poisson summation — the footprint is replaced by one with the same
    /// other marginal and variance `2.13·P²` along it: the same periodised density, so the
    /// same answer. If it is still over a cap, its major axis is narrowed (down to the minor
    /// one at most), then both, until it fits, and the query is counted in
    /// `capped_queries`. Non-finite covariances come back unchanged (the evaluators answer 0
    /// for them).
    pub fn bounded_footprint(&self, footprint: &Footprint, kappa: f64) -> Footprint {
        let kappa = kappa.min(MAX_KAPPA);
        let map = self.index.mesh().map();
        let cov = footprint.cov();
        if map.addressing() != Addressing::Wrap || !cov.is_finite() || !kappa.is_finite() {
            return *footprint;
        }
        if periodised_is_uniform(cov, map.width(), map.height()) {
            return *footprint;
        }
        let (w, h) = (map.width() as f64, map.height() as f64);
        // Largest principal variance that keeps the box within MAX_PERIODS along both axes,
        // and largest product of the principal variances that keeps the region's area
        // 4κ²√(λ₁λ₂) within the texel cap.
        let limit = |period: f64| (MAX_PERIODS * period / (2.0 * kappa)).powi(2);
        let period_limit = limit(w.min(h));
        let area_limit = (MAX_REGION_TEXELS.max(w * h) / (4.0 * kappa * kappa)).powi(2);
        let within = |c: DMat2| {
            c.x_axis.x <= limit(w) && c.y_axis.y <= limit(h) && c.determinant() <= area_limit
        };
        if within(cov) {
            return *footprint;
        }
        let (a, d) = (cov.x_axis.x, cov.y_axis.y);
        let det = cov.determinant();
        let uniform = 40.0 / (2.0 * std::f64::consts::PI.powi(2));
        let p = w.max(h);
        let (ux, uy) = (
            a > limit(w) && det / d >= uniform * w * w,
            d > limit(h) && det / a >= uniform * h * h,
        );
        let replaced = match (ux, uy) {
            (true, true) => DMat2::from_diagonal(DVec2::splat(2.13 * p * p)),
            (true, false) => DMat2::from_diagonal(DVec2::new(2.13 * w * w, d)),
            (false, true) => DMat2::from_diagonal(DVec2::new(a, 2.13 * h * h)),
            (false, false) => cov,
        };
        let out = if within(replaced) {
            replaced
        } else {
            self.capped.fetch_add(1, Ordering::Relaxed);
            let axes = PrincipalAxes::of(replaced);
            let mut minor = axes.var_minor.min(period_limit);
            let mut major = axes.var_major.min(period_limit).max(minor);
            if major * minor > area_limit {
                major = (area_limit / minor).max(minor);
                if major * minor > area_limit {
                    (major, minor) = (area_limit.sqrt(), area_limit.sqrt());
                }
            }
            let (u, v) = (axes.major, axes.major.perp());
            let m = |x: DVec2, y: DVec2| DMat2::from_cols(x * y.x, x * y.y);
            m(u, u) * major + m(v, v) * minor
        };
        Footprint::new(footprint.center(), out).unwrap_or(*footprint)
    }

    /// How `footprint`'s periodisation over the map simplifies at this evaluator's exponent
    /// (always [`Periodisation::None`] on a clamp map).
    pub fn periodisation(&self, footprint: &Footprint) -> Periodisation {
        let map = self.mesh().map();
        if map.addressing() != Addressing::Wrap {
            return Periodisation::None;
        }
        Periodisation::of(
            footprint.cov(),
            map.width(),
            map.height(),
            self.uniform_exponent,
        )
    }

    /// The footprint a query is integrated with: `footprint` itself where its periodisation is
    /// uniform, or uniform along one axis with the region across it within the caps (one
    /// period is integrated, see [`Periodisation`]); else [`Self::bounded_footprint`].
    fn effective_footprint(&self, footprint: &Footprint, kappa: f64) -> Footprint {
        let map = self.mesh().map();
        let (w, h) = (map.width() as f64, map.height() as f64);
        let cov = footprint.cov();
        let fits_across = |var: f64, across: f64, period: f64| {
            let half = kappa.min(MAX_KAPPA) * var.sqrt();
            half <= MAX_PERIODS * across && 2.0 * half * period <= MAX_REGION_TEXELS.max(w * h)
        };
        match self.periodisation(footprint) {
            Periodisation::Uniform => *footprint,
            Periodisation::Along(0) if fits_across(cov.y_axis.y, h, w) => *footprint,
            Periodisation::Along(1) if fits_across(cov.x_axis.x, w, h) => *footprint,
            _ => self.bounded_footprint(footprint, kappa),
        }
    }

    /// The configuration.
    pub fn config(&self) -> PndfConfig {
        self.config
    }

    /// The position–normal index.
    pub fn index(&self) -> &Arc<NormalIndex> {
        &self.index
    }

    /// The mesh view.
    pub fn mesh(&self) -> &MeshView<Arc<NormalMap>> {
        self.index.mesh()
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
    /// get zero values.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn for_each_triangle(
        &self,
        cv: &mut CellVertices,
        ci: i64,
        cj: i64,
        shift: DVec2,
        region: Option<&FootprintRegion>,
        s_box: Option<(DVec2, DVec2)>,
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
        s_box: Option<(DVec2, DVec2)>,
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

    /// Periodic copies of the map (shifts in texels) whose cells may meet the region.
    pub(crate) fn copies(
        &self,
        region: &FootprintRegion,
    ) -> (std::ops::RangeInclusive<i64>, std::ops::RangeInclusive<i64>) {
        let map = self.mesh().map();
        if map.addressing() == Addressing::Clamp {
            return (0..=0, 0..=0);
        }
        let (w, h) = (map.width() as f64, map.height() as f64);
        let (lo, hi) = region.bounding_box();
        // Cells of copy p span [0.5 + pW, W + 0.5 + pW].
        let px = ((lo.x - 0.5 - w) / w).ceil() as i64..=((hi.x - 0.5) / w).floor() as i64;
        let py = ((lo.y - 0.5 - h) / h).ceil() as i64..=((hi.y - 0.5) / h).floor() as i64;
        (px, py)
    }

    /// `D(s)` with explicit cut-offs (used by the tests of the pruning bound).
    pub fn eval_with(&self, query: &PndfQuery, kappa_p: f64, kappa_r: f64) -> f64 {
        self.eval_point(query, kappa_p, kappa_r, true)
    }

    /// [`PndfEvaluator::eval`] without the position–normal index: every cell of the
    /// footprint's region is loaded and its triangles tested. The same triangles, so the
    /// same answer to rounding; `O(cells in the footprint)`, the oracle of the index's tests.
    pub fn eval_scan(&self, query: &PndfQuery) -> f64 {
        self.eval_point(query, self.config.kappa_p, self.config.kappa_r, false)
    }

    fn eval_point(&self, query: &PndfQuery, kappa_p: f64, kappa_r: f64, indexed: bool) -> f64 {
        let (kappa_p, kappa_r) = (kappa_p.min(MAX_KAPPA), kappa_r.min(MAX_KAPPA));
        let mut out = [0.0];
        self.eval_group(
            &self.effective_footprint(&query.footprint, kappa_p),
            query.sigma_r,
            (kappa_p, kappa_r),
            indexed,
            &[query.s],
            &mut out,
        );
        out[0]
    }

    /// Calls `f(ci, cj)` for the cells that may hold triangles meeting `region` and the
    /// normal box `union`: through the index, or (`indexed` false) every cell of the region.
    fn cells(
        &self,
        indexed: bool,
        shift: DVec2,
        region: &FootprintRegion,
        union: (DVec2, DVec2),
        f: impl FnMut(i64, i64),
    ) {
        if indexed {
            self.index.visit(shift, region, union.0, union.1, f);
        } else {
            self.index.visit_all(shift, region, f);
        }
    }

    /// [`PndfEvaluator::eval_many`] with explicit cut-offs: `out[i] = D(points[i])`, each
    /// bit for bit equal to [`TriangleEvaluator::eval_with`] at that point. Consecutive
    /// points whose roughness boxes lie close together (at most [`GROUP_MAX`] of them) share
    /// one traversal of the hierarchy with the union of their boxes, and each triangle's
    /// point-independent constants ([`TrianglePrep`]) are computed once for all the points
    /// whose box its normal box meets. Allocation-free.
    pub fn eval_many_with(
        &self,
        footprint: &Footprint,
        sigma_r: f64,
        kappa_p: f64,
        kappa_r: f64,
        points: &[DVec2],
        out: &mut [f64],
    ) {
        let (kappa_p, kappa_r) = (kappa_p.min(MAX_KAPPA), kappa_r.min(MAX_KAPPA));
        let n = points.len().min(out.len());
        let (points, out) = (&points[..n], &mut out[..n]);
        let footprint = &self.effective_footprint(footprint, kappa_p);
        // A point joins the current group while the group's union box stays within two
        // box widths per axis (beyond that, separate traversals prune better).
        let reach = 2.0 * (2.0 * kappa_r * sigma_r);
        let mut start = 0;
        while start < n {
            let mut end = start + 1;
            let (mut lo, mut hi) = (points[start], points[start]);
            while end < n && end - start < GROUP_MAX {
                let p = points[end];
                let (l, h) = (lo.min(p), hi.max(p));
                if !p.is_finite() || (h - l).max_element() > reach {
                    break;
                }
                (lo, hi) = (l, h);
                end += 1;
            }
            self.eval_group(
                footprint,
                sigma_r,
                (kappa_p, kappa_r),
                true,
                &points[start..end],
                &mut out[start..end],
            );
            start = end;
        }
    }

    /// `out[i] = D(points[i])` with one traversal for all the points (at most
    /// [`GROUP_MAX`]; the union of their roughness boxes prunes the hierarchy, each point's
    /// own box selects its triangles, so every point sees the triangles and the summation
    /// order [`TriangleEvaluator::eval_with`] gives it alone).
    fn eval_group(
        &self,
        footprint: &Footprint,
        sr: f64,
        (kappa_p, kappa_r): (f64, f64),
        indexed: bool,
        points: &[DVec2],
        out: &mut [f64],
    ) {
        debug_assert!(points.len() <= GROUP_MAX && points.len() == out.len());
        out.fill(0.0);
        if !(sr > 0.0 && sr.is_finite()) {
            return;
        }
        let sr2 = sr * sr;
        let mut boxes = [(DVec2::ZERO, DVec2::ZERO); GROUP_MAX];
        let mut live = [false; GROUP_MAX];
        let mut union = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for (i, s) in points.iter().enumerate() {
            if !s.is_finite() {
                continue;
            }
            let b = (
                *s - DVec2::splat(kappa_r * sr),
                *s + DVec2::splat(kappa_r * sr),
            );
            boxes[i] = b;
            live[i] = true;
            union = (union.0.min(b.0), union.1.max(b.1));
        }
        if !live.iter().any(|&l| l) {
            return;
        }
        let m = points.len();
        // Lobes only where asked (ratio 0: none, even for flat triangles), and only for
        // triangles at most half the footprint's minor deviation across (the footprint is
        // taken at the centroid; clamp's stretched ring never qualifies).
        let lobe_width = if self.lobe_ratio > 0.0 {
            self.lobe_ratio * sr
        } else {
            -1.0
        };
        let lobe_size = 0.5 * PrincipalAxes::of(footprint.cov()).var_minor.sqrt();
        // Adds one triangle's integral to every point whose box its normal box meets.
        let add = |out: &mut [f64], y: [DVec2; 3], n: [DVec2; 3], g: &Gaussian2| {
            let (lo, hi) = normal_box(&n);
            // Whether the triangle's normals come within point `i`'s box.
            let reaches = |i: usize| {
                live[i]
                    && boxes_meet(lo, hi, boxes[i].0, boxes[i].1)
                    && triangle_meets_box(&n, boxes[i].0, boxes[i].1)
            };
            let size = (y[0].max(y[1]).max(y[2]) - y[0].min(y[1]).min(y[2])).max_element();
            if (hi - lo).max_element() <= lobe_width && size <= lobe_size {
                let lobe = TriangleLobe::new(y, n, g, sr2);
                for i in (0..m).filter(|&i| reaches(i)) {
                    out[i] += lobe.at(points[i]);
                }
                return;
            }
            let mut prep: Option<Option<TrianglePrep>> = None;
            for i in (0..m).filter(|&i| reaches(i)) {
                let t = prep.get_or_insert_with(|| TrianglePrep::new(y, n, g, sr2));
                if let Some(t) = t {
                    out[i] += t.integral::<K>(points[i], g);
                }
            }
        };
        let map = self.mesh().map();
        let (w, h) = (map.width(), map.height());
        let mut cv = CellVertices::default();
        let cov = footprint.cov();
        let periodic = if map.addressing() == Addressing::Wrap {
            Periodisation::of(cov, w, h, self.uniform_exponent)
        } else {
            Periodisation::None
        };
        // Adds every triangle the cells of `region` reach in each periodic copy `(qx, qy)`,
        // placed relative to the footprint's centre (along `uniform`, if given, to the
        // triangle's own centroid: the footprint is uniform that way).
        let c = footprint.center();
        let mut walk = |out: &mut [f64],
                        region: &FootprintRegion,
                        (px, py): (RangeInclusive<i64>, RangeInclusive<i64>),
                        g: &Gaussian2,
                        uniform: Option<usize>| {
            for qy in py {
                for qx in px.clone() {
                    let shift = DVec2::new(qx as f64 * w as f64, qy as f64 * h as f64);
                    self.cells(indexed, shift, region, union, |ci, cj| {
                        self.for_each_triangle(
                            &mut cv,
                            ci,
                            cj,
                            shift,
                            Some(region),
                            Some(union),
                            true,
                            |y, n| {
                                let mut o = c;
                                if let Some(a) = uniform {
                                    o[a] = (y[0][a] + y[1][a] + y[2][a]) / 3.0;
                                }
                                add(out, [y[0] - o, y[1] - o, y[2] - o], n, g);
                            },
                        );
                    });
                }
            }
        };
        match periodic {
            Periodisation::Uniform => {
                let r2 = UNIFORM_PROXY_RADIUS * UNIFORM_PROXY_RADIUS;
                let g = Gaussian2::new(DMat2::from_diagonal(DVec2::splat(r2)));
                let open = FootprintRegion::open(DVec2::ZERO, DVec2::splat(f64::INFINITY));
                self.cells(indexed, DVec2::ZERO, &open, union, |ci, cj| {
                    self.for_each_triangle(
                        &mut cv,
                        ci,
                        cj,
                        DVec2::ZERO,
                        None,
                        Some(union),
                        true,
                        |y, n| {
                            let centroid = (y[0] + y[1] + y[2]) / 3.0;
                            add(
                                out,
                                [y[0] - centroid, y[1] - centroid, y[2] - centroid],
                                n,
                                &g,
                            );
                        },
                    );
                });
                for o in out.iter_mut() {
                    *o = (*o * TAU * r2 / (w * h) as f64).max(0.0);
                }
                return;
            }
            Periodisation::Along(axis) => {
                // The footprint is uniform along `axis` over its period for every position
                // across it: the weight is the other marginal over one period, 1/period along
                // `axis` (a local proxy Gaussian of radius R per triangle, × √(2π)R/period).
                let other = 1 - axis;
                let var = if other == 0 {
                    cov.x_axis.x
                } else {
                    cov.y_axis.y
                };
                let r = UNIFORM_PROXY_RADIUS;
                let mut diag = DVec2::splat(r * r);
                diag[other] = var;
                let g = Gaussian2::new(DMat2::from_diagonal(diag));
                let mut half = DVec2::splat(f64::INFINITY);
                half[other] = kappa_p * var.sqrt();
                let mut centre = c;
                centre[axis] = 0.0;
                let region = FootprintRegion::open(centre, half);
                let (px, py) = self.copies(&region);
                let copies = if axis == 0 { (0..=0, py) } else { (px, 0..=0) };
                walk(out, &region, copies, &g, Some(axis));
                let period = [w as f64, h as f64];
                let scale = (TAU).sqrt() * r / period[axis];
                for o in out.iter_mut() {
                    *o = (*o * scale).max(0.0);
                }
                return;
            }
            Periodisation::None => {}
        }
        let region = FootprintRegion::new(footprint, kappa_p);
        let copies = self.copies(&region);
        walk(out, &region, copies, &Gaussian2::new(cov), None);
        for o in out.iter_mut() {
            *o = o.max(0.0);
        }
    }

    /// Footprint mass over ⊥ triangles (`mass(⊥)`), integrated exactly per triangle; visits
    /// every cell whose box meets the footprint region at `κp` (no normal pruning), so it
    /// costs O(cells in the footprint box) (O(cells of the map) for a periodised-uniform
    /// footprint).
    pub fn mass_invalid(&self, footprint: &Footprint) -> f64 {
        let map = self.mesh().map();
        if map.invalid_count() == 0 {
            return 0.0;
        }
        let footprint = &self.bounded_footprint(footprint, self.config.kappa_p);
        let (w, h) = (map.width(), map.height());
        let mut cv = CellVertices::default();
        let mut total = 0.0;
        let cov = footprint.cov();
        let uniform = map.addressing() == Addressing::Wrap && periodised_is_uniform(cov, w, h);
        let (g, c, region) = if uniform {
            (Gaussian2::new(DMat2::IDENTITY), DVec2::ZERO, None)
        } else {
            (
                Gaussian2::new(cov),
                footprint.center(),
                Some(FootprintRegion::new(footprint, self.config.kappa_p)),
            )
        };
        let (px, py) = match &region {
            Some(r) => self.copies(r),
            None => (0..=0, 0..=0),
        };
        let chol = {
            let (a, b, d) = (g.inv.x_axis.x, g.inv.x_axis.y, g.inv.y_axis.y);
            let l11 = a.sqrt();
            let l21 = b / l11;
            (l11, l21, (d - l21 * l21).max(0.0).sqrt())
        };
        let open = FootprintRegion::new(
            &Footprint::isotropic(DVec2::ZERO, 1.0).expect("unit footprint"),
            f64::INFINITY,
        );
        for qy in py {
            for qx in px.clone() {
                let shift = DVec2::new(qx as f64 * w as f64, qy as f64 * h as f64);
                self.index
                    .visit_all(shift, region.as_ref().unwrap_or(&open), |ci, cj| {
                        self.for_each_triangle(
                            &mut cv,
                            ci,
                            cj,
                            shift,
                            region.as_ref(),
                            None,
                            false,
                            |y, _| {
                                if uniform {
                                    let area = 0.5 * (y[1] - y[0]).perp_dot(y[2] - y[0]).abs();
                                    total += area / (w * h) as f64;
                                } else {
                                    let z = |p: DVec2| {
                                        let d = p - c;
                                        DVec2::new(chol.0 * d.x + chol.1 * d.y, chol.2 * d.y)
                                    };
                                    total += bvn_triangle_probability(z(y[0]), z(y[1]), z(y[2]));
                                }
                            },
                        );
                    });
            }
        }
        total
    }
}

impl<K: TriangleMass> PndfEvaluator for TriangleEvaluator<K> {
    fn name(&self) -> &'static str {
        K::NAME
    }

    fn eval(&self, query: &PndfQuery) -> f64 {
        self.eval_with(query, self.config.kappa_p, self.config.kappa_r)
    }

    fn capped_queries(&self) -> u64 {
        self.capped.load(Ordering::Relaxed)
    }

    /// One traversal per group of nearby points (see [`TriangleEvaluator::eval_many_with`]);
    /// every value equals [`PndfEvaluator::eval`] at its point bit for bit.
    fn eval_many(&self, footprint: &Footprint, sigma_r: f64, points: &[DVec2], out: &mut [f64]) {
        let c = self.config;
        self.eval_many_with(footprint, sigma_r, c.kappa_p, c.kappa_r, points, out);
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

    /// The reduced basis's shortest vector is the brute-force minimum over small lattice
    /// vectors, for footprints of every shape and angle on square and oblong periods.
    #[test]
    fn shortest_dual_vector_is_the_lattice_minimum() {
        let mut rng = crate::ndf::rng::Pcg32::new(4, 4);
        let mut checked = 0;
        for _ in 0..2000 {
            let (w, h) = (
                [8, 64, 37][rng.next_u32() as usize % 3],
                [8, 20][rng.next_u32() as usize % 2],
            );
            let s1 = 10f64.powf(-1.0 + 5.0 * rng.next_f64());
            let s2 = 10f64.powf(-1.0 + 5.0 * rng.next_f64());
            let r = DMat2::from_angle(std::f64::consts::PI * rng.next_f64());
            let cov = r * DMat2::from_diagonal(DVec2::new(s1 * s1, s2 * s2)) * r.transpose();
            let got = shortest_dual_vector(cov, w, h);
            // Every k with kᵀΣk ≤ got has |k|² ≤ got/λmin: enumerate that box.
            let reach = (got / PrincipalAxes::of(cov).var_minor).sqrt() * 1.001;
            let (ri, rj) = ((reach * w as f64) as i64 + 1, (reach * h as f64) as i64 + 1);
            if ri * rj > 1_000_000 {
                continue;
            }
            let mut want = f64::INFINITY;
            for i in -ri..=ri {
                for j in -rj..=rj {
                    if (i, j) != (0, 0) {
                        let k = DVec2::new(i as f64 / w as f64, j as f64 / h as f64);
                        want = want.min(k.dot(cov * k));
                    }
                }
            }
            assert!(
                (got - want).abs() <= 1e-6 * want,
                "{w}×{h} {cov:?}: {got} vs {want}"
            );
            checked += 1;
        }
        assert!(checked > 1500, "{checked}");
    }

    #[test]
    fn periodisation_cases() {
        let l = EXACT_UNIFORM_EXPONENT;
        let diag = |a: f64, d: f64| DMat2::from_diagonal(DVec2::new(a, d));
        let along = |angle: f64, long: f64, short: f64| {
            let r = DMat2::from_angle(angle);
            r * diag(long, short) * r.transpose()
        };
        assert_eq!(
            Periodisation::of(diag(1e6, 1e6), 32, 32, l),
            Periodisation::Uniform
        );
        assert_eq!(
            Periodisation::of(diag(1e6, 1.0), 32, 32, l),
            Periodisation::Along(0)
        );
        assert_eq!(
            Periodisation::of(diag(1.0, 1e6), 32, 32, l),
            Periodisation::Along(1)
        );
        assert_eq!(
            Periodisation::of(diag(4.0, 4.0), 32, 32, l),
            Periodisation::None
        );
        // Long and thin along a generic direction: uniform; along the lattice diagonal: not.
        assert_eq!(
            Periodisation::of(along(0.3, 1e12, 1.0), 32, 32, l),
            Periodisation::Uniform
        );
        assert_eq!(
            Periodisation::of(along(std::f64::consts::FRAC_PI_4, 1e12, 1.0), 32, 32, l),
            Periodisation::None
        );
        // A looser exponent (a tolerance) accepts narrower footprints.
        assert_eq!(
            Periodisation::of(diag(500.0, 500.0), 32, 32, l),
            Periodisation::None
        );
        let loose = uniform_exponent(0.01);
        assert_eq!(
            Periodisation::of(diag(500.0, 500.0), 32, 32, loose),
            Periodisation::Uniform
        );
        assert_eq!(
            Periodisation::of(DMat2::NAN, 32, 32, l),
            Periodisation::None
        );
    }
}
