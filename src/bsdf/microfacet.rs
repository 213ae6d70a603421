//! Analytic microfacet distributions (Beckmann, GGX), Smith shadowing, and the terms every
//! microfacet BRDF shares: the half vector, the denominator `4 (n·i)(n·o)` and the widening a
//! light's extent adds to the lobe ([`LightSpread`]).
//!
//! Directions are in the local shading frame: `z` is the macro-surface normal. `D(m)` is
//! normalised in the solid-angle convention, `∫ D(m) cos θm dω = 1`.

use crate::ndf::gauss::{erf, erf_inv};
use glam::DVec3;
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// The shape of an analytic normal distribution.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Distribution {
    /// Gaussian slopes: `D = exp(−tan²θ/α²) / (π α² cos⁴θ)`.
    Beckmann,
    /// Trowbridge–Reitz: `D = α² / (π cos⁴θ (α² + tan²θ)²)`.
    Ggx,
}

impl Distribution {
    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Distribution::Beckmann => "beckmann",
            Distribution::Ggx => "ggx",
        }
    }
}

impl fmt::Display for Distribution {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Distribution {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "beckmann" => Ok(Distribution::Beckmann),
            "ggx" => Ok(Distribution::Ggx),
            _ => Err(format!("unknown distribution '{s}' (beckmann, ggx)")),
        }
    }
}

/// An isotropic analytic microfacet distribution of roughness `alpha` (RMS slope for
/// Beckmann).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Microfacet {
    pub distribution: Distribution,
    /// Roughness `α > 0`.
    pub alpha: f64,
}

impl Microfacet {
    /// `D(m)` for a unit microfacet normal `m`; 0 below the surface.
    pub fn d(&self, m: DVec3) -> f64 {
        let cos2 = m.z * m.z;
        if m.z <= 0.0 || cos2 == 0.0 {
            return 0.0;
        }
        let tan2 = (1.0 - cos2).max(0.0) / cos2;
        let a2 = self.alpha * self.alpha;
        match self.distribution {
            Distribution::Beckmann => (-tan2 / a2).exp() / (PI * a2 * cos2 * cos2),
            Distribution::Ggx => a2 / (PI * cos2 * cos2 * (a2 + tan2).powi(2)),
        }
    }

    /// Smith's `Λ(w)` for a unit direction `w` above the surface.
    pub fn lambda(&self, w: DVec3) -> f64 {
        let cos2 = w.z * w.z;
        let sin2 = (1.0 - cos2).max(0.0);
        if sin2 == 0.0 {
            return 0.0;
        }
        let tan = (sin2 / cos2).sqrt();
        match self.distribution {
            Distribution::Beckmann => {
                let a = 1.0 / (self.alpha * tan);
                if a > 6.0 {
                    return 0.0;
                }
                0.5 * (erf(a) - 1.0) + (-a * a).exp() / (2.0 * a * PI.sqrt())
            }
            Distribution::Ggx => {
                let at = self.alpha * tan;
                0.5 * ((1.0 + at * at).sqrt() - 1.0)
            }
        }
    }

    /// Smith masking `G1(w, m) = χ⁺(w·m / w·n) / (1 + Λ(w))`.
    pub fn g1(&self, w: DVec3, m: DVec3) -> f64 {
        if w.z <= 0.0 || w.dot(m) <= 0.0 {
            return 0.0;
        }
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated Smith masking–shadowing `G(i, o, m) = 1 / (1 + Λ(i) + Λ(o))`.
    pub fn g(&self, wi: DVec3, wo: DVec3, m: DVec3) -> f64 {
        if wi.z <= 0.0 || wo.z <= 0.0 || wi.dot(m) <= 0.0 || wo.dot(m) <= 0.0 {
            return 0.0;
        }
        1.0 / (1.0 + self.lambda(wi) + self.lambda(wo))
    }
}

/// Most safeguarded Newton steps of the Beckmann visible-slope inversion (it converges in
/// about 5; the cap bounds the work).
const MAX_NEWTON_STEPS: usize = 64;

impl Microfacet {
    /// A microfacet normal distributed as the visible normals seen from `wo`,
    /// `D_wo(m) = G1(wo, m) max(0, wo·m) D(m) / wo.z` per solid angle, from two uniforms in
    /// `[0, 1)`. GGX: Heitz 2018, "Sampling the GGX Distribution of Visible Normals".
    /// Beckmann: the stretched slope `x̃` along the projected view is drawn by inverting its
    /// CDF `(1 + erf x̃ + tanθ e^{−x̃²}/√π) / (1 + erf(cotθ) + tanθ e^{−cot²θ}/√π)` with
    /// safeguarded Newton steps (Jakob 2014's formulation, at most 64 steps, `|Δx̃| < 1e-12`),
    /// the orthogonal slope `ỹ = erf⁻¹(2u₂ − 1)`. `wo.z > 0` required.
    pub fn sample_visible(&self, wo: DVec3, u1: f64, u2: f64) -> DVec3 {
        let view = VisibleNormals::new(self, wo);
        view.normal(view.along(u1), view.across(u2))
    }

    /// The density of [`Microfacet::sample_visible`] per solid angle of `m`:
    /// `G1(wo, m) max(0, wo·m) D(m) / wo.z`.
    pub fn pdf_visible(&self, wo: DVec3, m: DVec3) -> f64 {
        if wo.z <= 0.0 {
            return 0.0;
        }
        self.g1(wo, m) * wo.dot(m).max(0.0) * self.d(m) / wo.z
    }
}

/// [`Microfacet::sample_visible`] for one view `wo`, split into what depends on the view
/// only ([`Self::new`]), on `u₁` only ([`Self::along`]), on `u₂` only ([`Self::across`]) and
/// their combination ([`Self::normal`]): a quadrature over a grid of uniforms computes each
/// part once per row or column of the grid, with the same arithmetic as one sample at a time
/// (the same normals, bit for bit).
pub(crate) struct VisibleNormals {
    alpha: f64,
    view: ViewFrame,
}

/// What [`VisibleNormals`] keeps of the view.
enum ViewFrame {
    /// The stretched view `v` and the frame `t1`, `t2` around it.
    Ggx { v: DVec3, t1: DVec3, t2: DVec3 },
    /// `tanθ` of the stretched view and its azimuth's cosine and sine.
    Beckmann { tan_t: f64, cos_p: f64, sin_p: f64 },
}

impl VisibleNormals {
    /// The sampler of `mf`'s visible normals seen from `wo` (`wo.z > 0`).
    #[inline]
    pub(crate) fn new(mf: &Microfacet, wo: DVec3) -> VisibleNormals {
        let a = mf.alpha;
        let v = DVec3::new(a * wo.x, a * wo.y, wo.z).normalize();
        let view = match mf.distribution {
            Distribution::Ggx => {
                let len2 = v.x * v.x + v.y * v.y;
                let t1 = if len2 > 0.0 {
                    DVec3::new(-v.y, v.x, 0.0) / len2.sqrt()
                } else {
                    DVec3::X
                };
                ViewFrame::Ggx {
                    v,
                    t1,
                    t2: v.cross(t1),
                }
            }
            Distribution::Beckmann => {
                let sin_t = (v.x * v.x + v.y * v.y).sqrt();
                let (cos_p, sin_p) = if sin_t > 0.0 {
                    (v.x / sin_t, v.y / sin_t)
                } else {
                    (1.0, 0.0)
                };
                ViewFrame::Beckmann {
                    tan_t: sin_t / v.z,
                    cos_p,
                    sin_p,
                }
            }
        };
        VisibleNormals { alpha: a, view }
    }

    /// The part of a sample drawn from `u1`: GGX the disk radius `√u₁`, Beckmann the slope
    /// `x̃` along the view.
    #[inline]
    pub(crate) fn along(&self, u1: f64) -> f64 {
        match self.view {
            ViewFrame::Ggx { .. } => u1.sqrt(),
            ViewFrame::Beckmann { tan_t, .. } => beckmann_visible_slope(tan_t, u1),
        }
    }

    /// The part drawn from `u2`: GGX the sine and cosine of the disk angle `2πu₂`, Beckmann
    /// the slope `ỹ` across the view (and 0).
    #[inline]
    pub(crate) fn across(&self, u2: f64) -> [f64; 2] {
        match self.view {
            ViewFrame::Ggx { .. } => {
                let (sin, cos) = (std::f64::consts::TAU * u2).sin_cos();
                [sin, cos]
            }
            ViewFrame::Beckmann { .. } => [erf_inv(2.0 * u2 - 1.0), 0.0],
        }
    }

    /// The unit microfacet normal of the parts [`Self::along`] and [`Self::across`] drew.
    #[inline]
    pub(crate) fn normal(&self, along: f64, across: [f64; 2]) -> DVec3 {
        let a = self.alpha;
        match self.view {
            ViewFrame::Ggx { v, t1, t2 } => {
                let (r, [sin, cos]) = (along, across);
                let p1 = r * cos;
                let s = 0.5 * (1.0 + v.z);
                let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * sin;
                let n = t1 * p1 + t2 * p2 + v * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
                DVec3::new(a * n.x, a * n.y, n.z.max(0.0)).normalize()
            }
            ViewFrame::Beckmann { cos_p, sin_p, .. } => {
                let (x, y) = (along, across[0]);
                // Slopes p with m ∝ (−p, 1): rotate to the view's azimuth, unstretch.
                let (px, py) = (a * (cos_p * x - sin_p * y), a * (sin_p * x + cos_p * y));
                DVec3::new(-px, -py, 1.0).normalize()
            }
        }
    }
}

/// The `α = 1` Beckmann slope along the projected view direction, visible from a view of
/// `tanθ = tan_t`: the `x̃ ≤ cotθ` with CDF `u` (see [`Microfacet::sample_visible`]).
fn beckmann_visible_slope(tan_t: f64, u: f64) -> f64 {
    const INV_SQRT_PI: f64 = 0.5 * std::f64::consts::FRAC_2_SQRT_PI;
    if tan_t < 1e-8 {
        return erf_inv(2.0 * u - 1.0);
    }
    let cot = 1.0 / tan_t;
    let unnormalised = |x: f64| 1.0 + erf(x) + tan_t * INV_SQRT_PI * (-x * x).exp();
    let (mut lo, mut hi) = (-6.0, cot.min(6.0));
    let target = u * unnormalised(cot);
    let mut x = 0.5 * (lo + hi);
    for _ in 0..MAX_NEWTON_STEPS {
        let value = unnormalised(x) - target;
        if value > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        let slope = 2.0 * INV_SQRT_PI * (1.0 - x * tan_t) * (-x * x).exp();
        let mut next = x - value / slope;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - x).abs() < 1e-12 {
            return next;
        }
        x = next;
    }
    x
}

/// What one light sample adds to the NDF lookup: the width its extent adds (disk units, see
/// `lights::point`) and how far its point is, which sets how fast its direction turns as the
/// shading point moves across a pixel ([`crate::bsdf::PixelMotion`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSpread {
    /// `σlight`, disk units; 0 for a point or an ideal directional light.
    pub sigma: f64,
    /// Distance to the light's point (world units); infinite for a directional light and
    /// for a direction with no light point (its direction turns only with the view).
    pub distance: f64,
}

impl Default for LightSpread {
    /// No extent, no light point.
    fn default() -> Self {
        LightSpread {
            sigma: 0.0,
            distance: f64::INFINITY,
        }
    }
}

/// The microfacet BRDF's `4 (n·i)(n·o)`, at least `4e-12`: for grazing directions whose
/// cosines' product underflows, `G D / 0` was NaN or infinite (found by fuzz/capi_sequence);
/// the clamp keeps `f` finite and changes nothing above cosines of ~1e-6.
#[inline]
pub(crate) fn brdf_denominator(wi: DVec3, wo: DVec3) -> f64 {
    (4.0 * wi.z * wo.z).max(4e-12)
}

/// The unit half vector of two directions above the surface, `None` if degenerate.
pub(super) fn half_vector(wo: DVec3, wi: DVec3) -> Option<DVec3> {
    let h = (wo + wi).normalize_or_zero();
    (h.z > 0.0).then_some(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `∫ g(θ, φ) dω` over the upper hemisphere by the midpoint rule, with θ = (π/2)·u²
    /// to resolve narrow lobes near the pole.
    fn hemisphere(n_theta: usize, n_phi: usize, g: impl Fn(DVec3) -> f64) -> f64 {
        let mut sum = 0.0;
        for i in 0..n_theta {
            let u = (i as f64 + 0.5) / n_theta as f64;
            let theta = 0.5 * PI * u * u;
            let dtheta = PI * u / n_theta as f64;
            let (st, ct) = theta.sin_cos();
            for j in 0..n_phi {
                let phi = 2.0 * PI * (j as f64 + 0.5) / n_phi as f64;
                let w = DVec3::new(st * phi.cos(), st * phi.sin(), ct);
                sum += g(w) * st * dtheta * (2.0 * PI / n_phi as f64);
            }
        }
        sum
    }

    #[test]
    fn distributions_are_normalised_and_smith_projects_area() {
        for distribution in [Distribution::Beckmann, Distribution::Ggx] {
            for alpha in [0.05, 0.2, 0.6] {
                let mf = Microfacet {
                    distribution,
                    alpha,
                };
                let norm = hemisphere(3000, 64, |m| mf.d(m) * m.z);
                assert!(
                    (norm - 1.0).abs() < 2e-3,
                    "{distribution} α={alpha}: ∫D cos = {norm}"
                );
                // Smith's visible-normal identity: ∫ G1(o,m) max(0, o·m) D(m) dm = cos θo.
                for theta_o in [0.3f64, 1.0, 1.3] {
                    let wo = DVec3::new(theta_o.sin(), 0.0, theta_o.cos());
                    let proj =
                        hemisphere(3000, 128, |m| mf.g1(wo, m) * wo.dot(m).max(0.0) * mf.d(m));
                    assert!(
                        (proj / wo.z - 1.0).abs() < 3e-3,
                        "{distribution} α={alpha} θo={theta_o}: {proj} vs {}",
                        wo.z
                    );
                }
            }
        }
    }
}
