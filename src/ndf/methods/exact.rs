//! The exact P-NDF (`exact`, docs/design.md §3, §6.3): every triangle of the interpolant the
//! footprint region and the roughness box reach, integrated in closed form (the Gaussian
//! product times the bivariate normal mass of the whitened triangle, Owen's T), found through
//! the position–normal index. The pieces are the kernel's ([`crate::ndf::kernel`]); this file
//! is how `exact` puts them together, and how it answers within a tolerance for `auto`.

use crate::ndf::evaluator::{PndfEvaluator, PndfQuery};
use crate::ndf::footprint::{Footprint, PrincipalAxes};
use crate::ndf::gauss::bvn_triangle_probability;
use crate::ndf::kernel::periodisation::{
    bounded_footprint, uniform_exponent, Periodisation, EXACT_UNIFORM_EXPONENT, MAX_PERIODS,
    MAX_REGION_TEXELS, UNIFORM_PROXY_RADIUS,
};
use crate::ndf::kernel::region::{tolerance_cutoff, FootprintRegion, MAX_KAPPA};
use crate::ndf::kernel::target::{periodisation_of, TargetModel};
use crate::ndf::kernel::traversal::{
    boxes_meet, normal_box, triangle_meets_box, Copies, TriangleWalk,
};
use crate::ndf::kernel::triangle::{
    manifold_density, Gaussian2, OwensT, TriangleLobe, TriangleMass, TrianglePrep,
};
use crate::ndf::kernel::PndfConfig;
use crate::ndf::map::index::NormalIndex;
use crate::ndf::mesh::{CellVertices, MeshView, SubdivisionError};
use crate::ndf::normal_map::{Addressing, NormalMap};
use glam::{DMat2, DVec2};
use std::f64::consts::TAU;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Most evaluation points that share one traversal in [`TriangleEvaluator::eval_many_with`].
pub const GROUP_MAX: usize = 8;

/// A P-NDF evaluator that integrates the footprint × roughness Gaussian over the
/// interpolant's triangles in closed form, with min–max pruning (docs/design.md §3, §4.4); `K` computes
/// each triangle's Gaussian mass.
#[derive(Debug)]
pub struct TriangleEvaluator<K: TriangleMass> {
    /// The walk over the mesh through its position–normal index (shared by clones and by
    /// every evaluator built with [`TriangleEvaluator::with_index`]).
    walk: TriangleWalk,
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

impl<K: TriangleMass> Clone for TriangleEvaluator<K> {
    fn clone(&self) -> Self {
        TriangleEvaluator {
            walk: self.walk.clone(),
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
            walk: TriangleWalk::new(index),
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

    pub fn bounded_footprint(&self, footprint: &Footprint, kappa: f64) -> Footprint {
        let map = self.mesh().map();
        if map.addressing() != Addressing::Wrap {
            return *footprint;
        }
        let (out, narrowed) = bounded_footprint(footprint, kappa, (map.width(), map.height()));
        if narrowed {
            self.capped.fetch_add(1, Ordering::Relaxed);
        }
        out
    }

    /// How `footprint`'s periodisation over the map simplifies at this evaluator's exponent
    /// and roughness `sigma_r` (always [`Periodisation::None`] on a clamp map; see
    /// [`periodisation_of`]: the footprint's own covariance for a constant half vector).
    pub fn periodisation(&self, footprint: &Footprint, sigma_r: f64) -> Periodisation {
        let map = self.mesh().map();
        if map.addressing() != Addressing::Wrap {
            return Periodisation::None;
        }
        let (w, h) = (map.width(), map.height());
        periodisation_of(footprint, sigma_r, w, h, self.uniform_exponent)
    }

    /// The footprint a query is integrated with: `footprint` itself where its periodisation is
    /// uniform, or uniform along one axis with the region across it within the caps (one
    /// period is integrated, see [`Periodisation`]); else [`Self::bounded_footprint`].
    fn effective_footprint(&self, footprint: &Footprint, kappa: f64, sigma_r: f64) -> Footprint {
        let map = self.mesh().map();
        let (w, h) = (map.width() as f64, map.height() as f64);
        let cov = footprint.cov();
        let fits_across = |var: f64, across: f64, period: f64| {
            let half = kappa.min(MAX_KAPPA) * var.sqrt();
            half <= MAX_PERIODS * across && 2.0 * half * period <= MAX_REGION_TEXELS.max(w * h)
        };
        match self.periodisation(footprint, sigma_r) {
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
        self.walk.index()
    }

    /// The mesh view.
    pub fn mesh(&self) -> &MeshView<Arc<NormalMap>> {
        self.walk.mesh()
    }

    /// The triangle walk (shared with the methods built on this one).
    pub fn walk(&self) -> &TriangleWalk {
        &self.walk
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
            &self.effective_footprint(&query.footprint, kappa_p, query.sigma_r),
            query.sigma_r,
            (kappa_p, kappa_r),
            indexed,
            &[query.s],
            &mut out,
        );
        out[0]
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
        let footprint = &self.effective_footprint(footprint, kappa_p, sigma_r);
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
    /// order [`TriangleEvaluator::eval_with`] gives it alone). The footprint's half-vector
    /// gradient enters through the [`TargetModel`].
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
        if !(sr >= 0.0 && sr.is_finite()) {
            return;
        }
        let sr2 = sr * sr;
        let map = self.mesh().map();
        let (w, h) = (map.width(), map.height());
        let cov = footprint.cov();
        let c = footprint.center();
        let periodic = self.periodisation(footprint, sr);
        // The region a query walks: the open plane (uniform), the band across a uniform axis,
        // or the footprint's truncation region.
        let region = match periodic {
            Periodisation::Uniform => {
                FootprintRegion::open(DVec2::ZERO, DVec2::splat(f64::INFINITY))
            }
            Periodisation::Along(axis) => {
                let other = 1 - axis;
                let mut half = DVec2::splat(f64::INFINITY);
                half[other] = kappa_p * cov.col(other)[other].sqrt();
                let mut centre = c;
                centre[axis] = 0.0;
                FootprintRegion::open(centre, half)
            }
            Periodisation::None => FootprintRegion::new(footprint, kappa_p),
        };
        let (rlo, rhi) = region.bounding_box();
        let target = TargetModel::new(
            footprint.half_vector_gradient(),
            cov,
            periodic,
            0.5 * (rhi - rlo),
            sr,
            kappa_r,
        );
        // Per point: the box its triangles' (mapped) normals must meet; the span of the
        // points, whose reach per position is what the index and the cells prune with.
        let mut boxes = [(DVec2::ZERO, DVec2::ZERO); GROUP_MAX];
        let mut mapped = [DVec2::ZERO; GROUP_MAX];
        let mut live = [false; GROUP_MAX];
        let mut span = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for (i, s) in points.iter().enumerate() {
            if !s.is_finite() {
                continue;
            }
            let ms = target.point(*s);
            mapped[i] = ms;
            boxes[i] = (
                ms - DVec2::splat(kappa_r * sr),
                ms + DVec2::splat(kappa_r * sr),
            );
            live[i] = true;
            span = (span.0.min(*s), span.1.max(*s));
        }
        if !live.iter().any(|&l| l) {
            return;
        }
        let reach = target.reach_box(span.0, span.1, c);
        if !(reach.lo.is_finite() && reach.hi.is_finite()) {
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
        let lobe_size = 0.5 * PrincipalAxes::of(cov).var_minor.sqrt();
        // Adds one triangle's integral to every point whose box its normal box meets; `y`
        // are the positions the target model expects, `p` those the footprint Gaussian `g`
        // weights (the centroid-relative ones in the periodised modes).
        let add = |out: &mut [f64], y: [DVec2; 3], p: [DVec2; 3], n: [DVec2; 3], g: &Gaussian2| {
            let n = target.normals(y, n);
            let (lo, hi) = normal_box(&n);
            // Whether the triangle's normals come within point `i`'s box.
            let reaches = |i: usize| {
                live[i]
                    && boxes_meet(lo, hi, boxes[i].0, boxes[i].1)
                    && triangle_meets_box(&n, boxes[i].0, boxes[i].1)
            };
            if sr2 == 0.0 {
                // No roughness (or one whose square underflows): the normal field's own
                // (manifold) density.
                let norm = 1.0 / (TAU * g.det.sqrt());
                for i in (0..m).filter(|&i| reaches(i)) {
                    out[i] += manifold_density(p, n, mapped[i], DVec2::ZERO, g.inv) * norm;
                }
                return;
            }
            let size = (p[0].max(p[1]).max(p[2]) - p[0].min(p[1]).min(p[2])).max_element();
            if (hi - lo).max_element() <= lobe_width && size <= lobe_size {
                let lobe = TriangleLobe::new(p, n, g, sr2);
                for i in (0..m).filter(|&i| reaches(i)) {
                    out[i] += lobe.at(mapped[i]);
                }
                return;
            }
            let mut prep: Option<Option<TrianglePrep>> = None;
            for i in (0..m).filter(|&i| reaches(i)) {
                let t = prep.get_or_insert_with(|| TrianglePrep::new(p, n, g, sr2));
                if let Some(t) = t {
                    out[i] += t.integral::<K>(mapped[i], g);
                }
            }
        };
        let mut cv = CellVertices::default();
        let walk = &self.walk;
        // Adds every triangle the cells of `region` reach in each periodic copy, weighted by
        // `g` relative to the footprint's centre (along `uniform`, if given, to the triangle's
        // own centroid: the footprint is uniform that way).
        let mut visit = |out: &mut [f64], copies: Copies, g: &Gaussian2, uniform: Option<usize>| {
            let clipped = (periodic != Periodisation::Uniform).then_some(&region);
            for shift in copies.shifts() {
                walk.cells(indexed, shift, &region, &reach, |ci, cj| {
                    walk.for_each_triangle(
                        &mut cv,
                        ci,
                        cj,
                        shift,
                        clipped,
                        Some(&reach),
                        true,
                        |y, n| {
                            let mut o = c;
                            match uniform {
                                // Uniform over the period: positions relative to the centroid.
                                Some(2) => o = (y[0] + y[1] + y[2]) / 3.0,
                                Some(a) => o[a] = (y[0][a] + y[1][a] + y[2][a]) / 3.0,
                                _ => {}
                            }
                            let p = [y[0] - o, y[1] - o, y[2] - o];
                            let y = if target.is_constant() {
                                p
                            } else {
                                [y[0] - c, y[1] - c, y[2] - c]
                            };
                            add(out, y, p, n, g);
                        },
                    );
                });
            }
        };
        let scale = target.scale();
        match periodic {
            Periodisation::Uniform => {
                let r2 = UNIFORM_PROXY_RADIUS * UNIFORM_PROXY_RADIUS;
                let g = Gaussian2::new(DMat2::from_diagonal(DVec2::splat(r2)));
                visit(out, Copies::origin(), &g, Some(2));
                for o in out.iter_mut() {
                    *o = (*o * TAU * r2 / (w * h) as f64 * scale).max(0.0);
                }
            }
            Periodisation::Along(axis) => {
                // The footprint is uniform along `axis` over its period for every position
                // across it: the weight is the other marginal over one period, 1/period along
                // `axis` (a local proxy Gaussian of radius R per triangle, × √(2π)R/period).
                let other = 1 - axis;
                let r = UNIFORM_PROXY_RADIUS;
                let mut diag = DVec2::splat(r * r);
                diag[other] = cov.col(other)[other];
                let g = Gaussian2::new(DMat2::from_diagonal(diag));
                let copies = walk.copies(&region).at_origin_along(axis);
                visit(out, copies, &g, Some(axis));
                let period = [w as f64, h as f64];
                let norm = (TAU).sqrt() * r / period[axis];
                for o in out.iter_mut() {
                    *o = (*o * norm * scale).max(0.0);
                }
            }
            Periodisation::None => {
                let copies = walk.copies(&region);
                visit(out, copies, &Gaussian2::new(cov), None);
                for o in out.iter_mut() {
                    *o = (*o * scale).max(0.0);
                }
            }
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
        let (w, h) = (map.width(), map.height());
        let mut cv = CellVertices::default();
        let mut total = 0.0;
        let uniform = map.addressing() == Addressing::Wrap
            && Periodisation::of(footprint.cov(), w, h, EXACT_UNIFORM_EXPONENT)
                == Periodisation::Uniform;
        let footprint = &self.bounded_footprint(footprint, self.config.kappa_p);
        let cov = footprint.cov();
        let (g, c, region) = if uniform {
            (Gaussian2::new(DMat2::IDENTITY), DVec2::ZERO, None)
        } else {
            (
                Gaussian2::new(cov),
                footprint.center(),
                Some(FootprintRegion::new(footprint, self.config.kappa_p)),
            )
        };
        let copies = match &region {
            Some(r) => self.walk.copies(r),
            None => Copies::origin(),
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
        for shift in copies.shifts() {
            self.index()
                .visit_all(shift, region.as_ref().unwrap_or(&open), |ci, cj| {
                    self.walk.for_each_triangle(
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
        total
    }
}

impl<K: TriangleMass> PndfEvaluator for TriangleEvaluator<K> {
    fn name(&self) -> &'static str {
        K::NAME
    }

    /// The position–normal index's kept tiles.
    fn memory_bytes(&self) -> usize {
        self.index().memory_bytes()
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
