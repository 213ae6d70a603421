//! The exact P-NDF (DESIGN.md §3): per triangle the Gaussian product in closed form, times
//! the bivariate normal mass of the whitened triangle (Owen's T), with min–max pruning.

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::footprint::{Footprint, PrincipalAxes};
use crate::ndf::gauss::{bvn_triangle_probability, bvn_triangle_probability_fast};
use crate::ndf::map::index::{NormalIndex, TexelBoxTest};
use crate::ndf::mesh::{CellVertices, MeshView, SubdivisionError};
use crate::ndf::normal_map::{Addressing, NormalMap};
use glam::{DMat2, DVec2};
use std::f64::consts::TAU;
use std::marker::PhantomData;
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
            capped: self.capped.clone(),
            kernel: PhantomData,
        }
    }
}

/// The exact P-NDF evaluator (`exact`).
pub type ExactEvaluator = TriangleEvaluator<OwensT>;

impl<K: TriangleMass> TriangleEvaluator<K> {
    /// The evaluator over `map` with a new index (its tiles are built on first touch).
    pub fn new(map: Arc<NormalMap>, config: PndfConfig) -> Result<Self, SubdivisionError> {
        let mesh = MeshView::new(map, config.subdiv)?;
        Ok(Self::with_index(Arc::new(NormalIndex::new(mesh)), config))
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
            capped: Arc::default(),
            kernel: PhantomData,
        }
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
        if map.addressing() != Addressing::Wrap
            || !cov.is_finite()
            || !kappa.is_finite()
            || periodised_is_uniform(cov, map.width(), map.height())
        {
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
                for (tri, pos) in [
                    ([i00, i10, i01], [p00, p10, p01]),
                    ([i10, i11, i01], [p10, p11, p01]),
                ] {
                    let ok = cv.valid[tri[0]] && cv.valid[tri[1]] && cv.valid[tri[2]];
                    if ok != valid {
                        continue;
                    }
                    if !valid {
                        f(pos, [DVec2::ZERO; 3]);
                        continue;
                    }
                    let n = [cv.n[tri[0]], cv.n[tri[1]], cv.n[tri[2]]];
                    if let Some((slo, shi)) = s_box {
                        let (lo, hi) = normal_box(&n);
                        if !boxes_meet(lo, hi, slo, shi) {
                            continue;
                        }
                    }
                    // Both triangles' boxes are the sub-cell's, tested above.
                    f(pos, n);
                }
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
            &self.bounded_footprint(&query.footprint, kappa_p),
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
        let footprint = &self.bounded_footprint(footprint, kappa_p);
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
        // Adds one triangle's integral to every point whose box its normal box meets.
        let add = |out: &mut [f64], y: [DVec2; 3], n: [DVec2; 3], g: &Gaussian2| {
            let (lo, hi) = normal_box(&n);
            let mut prep: Option<Option<TrianglePrep>> = None;
            for i in 0..m {
                if !live[i] || !boxes_meet(lo, hi, boxes[i].0, boxes[i].1) {
                    continue;
                }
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
        if map.addressing() == Addressing::Wrap && periodised_is_uniform(cov, w, h) {
            let r2 = UNIFORM_PROXY_RADIUS * UNIFORM_PROXY_RADIUS;
            let g = Gaussian2::new(DMat2::from_diagonal(DVec2::splat(r2)));
            let open = FootprintRegion::new(
                &Footprint::isotropic(DVec2::ZERO, 1.0).expect("unit footprint"),
                f64::INFINITY,
            );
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
        let region = FootprintRegion::new(footprint, kappa_p);
        let g = Gaussian2::new(cov);
        let c = footprint.center();
        let (px, py) = self.copies(&region);
        for qy in py {
            for qx in px.clone() {
                let shift = DVec2::new(qx as f64 * w as f64, qy as f64 * h as f64);
                self.cells(indexed, shift, &region, union, |ci, cj| {
                    self.for_each_triangle(
                        &mut cv,
                        ci,
                        cj,
                        shift,
                        Some(&region),
                        Some(union),
                        true,
                        |y, n| add(out, [y[0] - c, y[1] - c, y[2] - c], n, &g),
                    );
                });
            }
        }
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
