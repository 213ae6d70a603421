//! The footprint's truncation region: where a query's footprint Gaussian is integrated
//! (its mass outside is dropped, a bounded error: docs/design.md §4.1), and the cut-offs `κ`
//! that size it.

use crate::ndf::footprint::Footprint;
use crate::ndf::gauss::std_normal_sf;
use crate::ndf::map::index::TexelBoxTest;
use glam::DVec2;

/// Largest accepted footprint and roughness cut-off `κ` (standard deviations): beyond ~38.6
/// the Gaussian's tail `e^(−κ²/2)` is below the smallest normal `f64`, so a larger `κ` only
/// adds work. Larger cut-offs act as this one.
pub const MAX_KAPPA: f64 = 40.0;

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
