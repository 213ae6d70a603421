//! The one interface every P-NDF method answers (docs/design.md §6.1).

use super::footprint::Footprint;
use glam::DVec2;

/// One P-NDF query: footprint, intrinsic roughness and the disk point to evaluate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PndfQuery {
    /// The pixel footprint in texel space.
    pub footprint: Footprint,
    /// Intrinsic roughness `σr` in disk units (> 0).
    pub sigma_r: f64,
    /// The evaluation point `s = (s, t)` on the projected disk (the half vector's
    /// tangent-space `x`, `y`). Points outside the disk are allowed and give small values.
    pub s: DVec2,
}

/// A P-NDF method: `(c, Σ, σr, s) → D(s)`, per unit area of the disk.
///
/// Implementations may be shared between threads. A query's answer depends only on the
/// query, never on which queries came before: structures a method builds lazily (index
/// tiles, pyramid blocks) are built the same whoever asks first.
pub trait PndfEvaluator: Send + Sync {
    /// Short method name as used on the command line (`exact`, `reference`, ...).
    fn name(&self) -> &'static str;

    /// `D(s)` for one query. Always finite and non-negative.
    fn eval(&self, query: &PndfQuery) -> f64;

    /// Bytes of the structures this evaluator reads besides the map itself (indices,
    /// pyramids, fits, elements), those it shares with other evaluators over the same map
    /// included; of a lazily built structure, the part built so far.
    fn memory_bytes(&self) -> usize;

    /// Queries this evaluator (and its clones) answered by a coarser method because they
    /// were beyond its work cap, since it was built; 0 for methods without a cap.
    fn capped_queries(&self) -> u64 {
        0
    }

    /// `D` at many points for one footprint and roughness; `out[i] = D(points[i])`.
    ///
    /// The default calls [`PndfEvaluator::eval`] per point; methods that can share work
    /// across points (binning) override it.
    fn eval_many(&self, footprint: &Footprint, sigma_r: f64, points: &[DVec2], out: &mut [f64]) {
        for (p, o) in points.iter().zip(out.iter_mut()) {
            *o = self.eval(&PndfQuery {
                footprint: *footprint,
                sigma_r,
                s: *p,
            });
        }
    }
}
