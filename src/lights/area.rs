//! Lights with area: rectangles and emitting triangle meshes, both sampled uniformly by
//! area. A point `q` drawn with area density `p_A = 1 / A` is, seen from `p`, a direction
//! of solid-angle density `p_ω = p_A · d² / |cos θl|` (`d = |q − p|`, `θl` the angle between
//! the light's normal and the direction back to `p`).
//!
//! One-sided emitters radiate on the side their normal `n` faces; for a rectangle
//! `n = edge_u × edge_v` normalised, for a mesh triangle `(a, b, c)` the winding normal
//! `(b − a) × (c − a)` (counter-clockwise seen from the emitting side, the OBJ convention).

use super::distribution::Distribution1D;
use glam::DVec3;

/// Smallest `|cos θl|` a sample or a pdf query accepts: grazing points carry no light and
/// would make `d² / |cos θl|` blow up.
const MIN_COS: f64 = 1e-9;

/// A parallelogram light `center ± edge_u/2 ± edge_v/2` of uniform radiance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rectangle {
    pub center: DVec3,
    /// Full edge vectors (world units); their cross product is the emitting side.
    pub edge_u: DVec3,
    pub edge_v: DVec3,
    /// Emitted radiance, W/(m²·sr), RGB.
    pub radiance: DVec3,
    /// Emit on both sides.
    pub two_sided: bool,
}

impl Rectangle {
    /// Unit normal of the emitting side (`edge_u × edge_v`).
    pub fn normal(&self) -> DVec3 {
        self.edge_u.cross(self.edge_v).normalize_or_zero()
    }

    /// Area, world units².
    pub fn area(&self) -> f64 {
        self.edge_u.cross(self.edge_v).length()
    }

    /// The four corners, counter-clockwise about [`Self::normal`].
    pub fn corners(&self) -> [DVec3; 4] {
        let (hu, hv) = (self.edge_u * 0.5, self.edge_v * 0.5);
        [
            self.center - hu - hv,
            self.center + hu - hv,
            self.center + hu + hv,
            self.center - hu + hv,
        ]
    }

    /// The radius of the smallest sphere around [`Self::center`] that holds the rectangle
    /// (half its longer diagonal).
    pub fn bounding_radius(&self) -> f64 {
        0.5 * (self.edge_u + self.edge_v)
            .length()
            .max((self.edge_u - self.edge_v).length())
    }

    /// The point of `u ∈ [0, 1)²` on the rectangle.
    pub fn point(&self, u: [f64; 2]) -> DVec3 {
        self.center + self.edge_u * (u[0] - 0.5) + self.edge_v * (u[1] - 0.5)
    }
}

/// An emitting triangle mesh (world space), sampled by triangle area.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshEmitter {
    /// Index of the scene object whose triangles these are (its Embree geometry is the
    /// emitter's geometry).
    pub object: usize,
    /// Emitted radiance, W/(m²·sr), RGB, on the side of each triangle's winding normal.
    pub radiance: DVec3,
    triangles: Vec<[DVec3; 3]>,
    by_area: Distribution1D,
    area: f64,
    /// A sphere holding every triangle: the centre of their bounding box, and the largest
    /// distance from it to a vertex.
    bounds: (DVec3, f64),
}

impl MeshEmitter {
    /// The emitter of `triangles` (vertex triples, world space). Refused when their total
    /// area is zero or not finite.
    pub fn new(object: usize, triangles: Vec<[DVec3; 3]>, radiance: DVec3) -> Result<Self, String> {
        let areas: Vec<f64> = triangles
            .iter()
            .map(|[a, b, c]| 0.5 * (*b - *a).cross(*c - *a).length())
            .collect();
        let area: f64 = areas.iter().sum();
        if !(area.is_finite() && area > 0.0) {
            return Err(format!(
                "an emitting mesh needs a finite, non-zero area, got {area:?}"
            ));
        }
        let by_area = Distribution1D::new(areas)?;
        let vertices = || triangles.iter().flatten();
        let (lo, hi) = vertices().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        });
        let center = 0.5 * (lo + hi);
        let radius = vertices().map(|v| v.distance(center)).fold(0.0, f64::max);
        Ok(MeshEmitter {
            object,
            radiance,
            by_area,
            area,
            bounds: (center, radius),
            triangles,
        })
    }

    /// A sphere `(centre, radius)` that holds every triangle.
    pub fn bounding_sphere(&self) -> (DVec3, f64) {
        self.bounds
    }

    /// Total area, world units².
    pub fn area(&self) -> f64 {
        self.area
    }

    /// A point drawn uniformly by area from `u ∈ [0, 1)²` and the unit winding normal there.
    pub fn point(&self, u: [f64; 2]) -> (DVec3, DVec3) {
        let (_, _, i, offset) = self.by_area.sample(u[0]);
        let [a, b, c] = self.triangles[i];
        // Uniform on the triangle: b0 = 1 − √s, b1 = t·√s.
        let s = offset.sqrt();
        let (b0, b1) = (1.0 - s, u[1] * s);
        let q = a * b0 + b * b1 + c * (1.0 - b0 - b1);
        (q, (b - a).cross(c - a).normalize_or_zero())
    }
}

/// A sampled point `q` with unit normal `n` on an emitter of area `area`, seen from `p`:
/// `(wi, distance, pdf_ω)`, or `None` when `q` is at `p`, grazing, or (one-sided) seen
/// from behind.
pub(super) fn solid_angle(
    p: DVec3,
    q: DVec3,
    n: DVec3,
    area: f64,
    two_sided: bool,
) -> Option<(DVec3, f64, f64)> {
    let d = q - p;
    let dist2 = d.length_squared();
    if !dist2.is_finite() || dist2 <= 0.0 {
        return None;
    }
    let dist = dist2.sqrt();
    let wi = d / dist;
    let cos_l = -n.dot(wi);
    let cos_l = if two_sided { cos_l.abs() } else { cos_l };
    (cos_l > MIN_COS).then(|| (wi, dist, dist2 / (area * cos_l)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lights::distribution::tests::{chi_square, chi_square_bound};
    use crate::lights::Light;
    use crate::ndf::rng::Pcg32;
    use std::f64::consts::PI;

    /// A 1×1 square light at height `h` above the origin, facing down (−y), radiance 1.
    fn square(h: f64) -> Rectangle {
        Rectangle {
            center: DVec3::new(0.0, h, 0.0),
            edge_u: DVec3::X,
            edge_v: DVec3::Z,
            radiance: DVec3::ONE,
            two_sided: false,
        }
    }

    /// Irradiance at the origin (normal +y) under a parallel `a × b` rectangle of radiance
    /// 1 with one corner straight above at height `h`: `π · F`, with the classic form
    /// factor `F = 1/2π [X/√(1+X²) atan(Y/√(1+X²)) + Y/√(1+Y²) atan(X/√(1+Y²))]`,
    /// `X = a/h`, `Y = b/h`.
    fn corner_irradiance(a: f64, b: f64, h: f64) -> f64 {
        let (x, y) = (a / h, b / h);
        let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        PI / (2.0 * PI) * (x / sx * (y / sx).atan() + y / sy * (x / sy).atan())
    }

    /// Lambert's polygon formula: irradiance at `p` (normal `n`) from a polygon of unit
    /// radiance, `E = ½ Σ θᵢ n·γᵢ`.
    fn polygon_irradiance(p: DVec3, n: DVec3, corners: &[DVec3]) -> f64 {
        let mut e = 0.0;
        for i in 0..corners.len() {
            let a = (corners[i] - p).normalize();
            let b = (corners[(i + 1) % corners.len()] - p).normalize();
            let gamma = a.cross(b).normalize();
            e += a.dot(b).clamp(-1.0, 1.0).acos() * n.dot(gamma);
        }
        (0.5 * e).abs()
    }

    #[test]
    fn irradiance_under_a_square_matches_the_closed_form() {
        let h = 0.8;
        let light = Light::Rectangle(square(h));
        // Four corner rectangles of ½ × ½ make the on-axis square.
        let exact = 4.0 * corner_irradiance(0.5, 0.5, h);
        let lambert = polygon_irradiance(DVec3::ZERO, DVec3::Y, &square(h).corners());
        assert!((exact - lambert).abs() < 1e-12, "{exact} vs {lambert}");
        let mut rng = Pcg32::new(11, 3);
        let n = 200_000;
        let (mut sum, mut sum2) = (0.0, 0.0);
        for _ in 0..n {
            let s = light
                .sample(DVec3::ZERO, [rng.next_f64(), rng.next_f64()])
                .unwrap();
            let x = s.value.x * s.wi.y;
            sum += x;
            sum2 += x * x;
        }
        let mean = sum / n as f64;
        let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
        assert!((mean - exact).abs() < 4.0 * se, "{mean} ± {se} vs {exact}");
        assert!(se < 2e-3 * exact);
        // Negative control: a light twice as high gives clearly less.
        assert!(4.0 * corner_irradiance(0.5, 0.5, 2.0 * h) < exact - 20.0 * se);
        // From above a one-sided light faces away: nothing.
        assert!(light
            .sample(DVec3::new(0.0, 2.0, 0.0), [0.3, 0.6])
            .is_none());
    }

    #[test]
    fn rectangle_pdf_matches_the_sampling_histogram() {
        let rect = Rectangle {
            center: DVec3::new(0.3, 1.0, -0.2),
            edge_u: DVec3::new(1.0, 0.0, 0.3),
            edge_v: DVec3::new(0.0, 0.4, 1.5),
            radiance: DVec3::ONE,
            two_sided: true,
        };
        let light = Light::Rectangle(rect);
        // Its corners lie on the bounding sphere of the longer diagonal, within it.
        let r = rect.bounding_radius();
        assert!(rect
            .corners()
            .iter()
            .all(|c| c.distance(rect.center) <= r + 1e-12));
        assert!(rect
            .corners()
            .iter()
            .any(|c| (c.distance(rect.center) - r).abs() < 1e-12));
        let p = DVec3::new(0.1, 0.0, 0.0);
        // Bins: a grid over the rectangle's own (s, t) parameters; the probability of a bin
        // from `pdf` is ∫ pdf_ω dω = ∫ pdf_ω |cos θl| / d² dA over the bin (midpoint rule).
        let (bins, m) = (6, 8);
        let n = 120_000;
        let mut counts = vec![0.0; bins * bins];
        let mut rng = Pcg32::new(9, 9);
        let nl = rect.normal();
        for _ in 0..n {
            let s = light.sample(p, [rng.next_f64(), rng.next_f64()]).unwrap();
            let q = p + s.wi * s.distance;
            assert!((s.pdf - light.pdf(p, s.wi, Some((q, nl)))).abs() < 1e-9 * s.pdf);
            // Invert q = c + eu (s − ½) + ev (t − ½) in the light's plane.
            let r = q - rect.center;
            let g = glam::DMat2::from_cols_array(&[
                rect.edge_u.dot(rect.edge_u),
                rect.edge_u.dot(rect.edge_v),
                rect.edge_v.dot(rect.edge_u),
                rect.edge_v.dot(rect.edge_v),
            ]);
            let st = g.inverse() * glam::DVec2::new(rect.edge_u.dot(r), rect.edge_v.dot(r));
            let (i, j) = (
                (((st.x + 0.5) * bins as f64) as usize).min(bins - 1),
                (((st.y + 0.5) * bins as f64) as usize).min(bins - 1),
            );
            counts[j * bins + i] += 1.0;
        }
        let cell_area = rect.area() / (bins * bins * m * m) as f64;
        let expected: Vec<f64> = (0..bins * bins)
            .map(|k| {
                let (i, j) = (k % bins, k / bins);
                let mut prob = 0.0;
                for a in 0..m {
                    for b in 0..m {
                        let u = (i as f64 + (a as f64 + 0.5) / m as f64) / bins as f64;
                        let v = (j as f64 + (b as f64 + 0.5) / m as f64) / bins as f64;
                        let q = rect.point([u, v]);
                        let d = q - p;
                        let wi = d.normalize();
                        let jac = nl.dot(wi).abs() / d.length_squared();
                        prob += light.pdf(p, wi, Some((q, nl))) * jac * cell_area;
                    }
                }
                prob * n as f64
            })
            .collect();
        let total: f64 = expected.iter().sum::<f64>() / n as f64;
        assert!((total - 1.0).abs() < 1e-9, "{total}");
        let (stat, dof) = chi_square(&counts, &expected);
        assert!(stat < chi_square_bound(dof), "χ² {stat} dof {dof}");
        // Negative control: a pdf forgetting the cosine does not fit.
        let wrong: Vec<f64> = (0..bins * bins)
            .map(|k| {
                let (i, j) = (k % bins, k / bins);
                let q = rect.point([
                    (i as f64 + 0.5) / bins as f64,
                    (j as f64 + 0.5) / bins as f64,
                ]);
                let d = q - p;
                d.length_squared().recip()
            })
            .collect();
        let sum: f64 = wrong.iter().sum();
        let wrong: Vec<f64> = wrong.iter().map(|w| w / sum * n as f64).collect();
        let (bad, dof) = chi_square(&counts, &wrong);
        assert!(bad > chi_square_bound(dof), "{bad}");
    }

    #[test]
    fn mesh_sampling_is_uniform_by_area_and_one_sided() {
        // Two triangles of areas 0.5 and 2, both facing −y.
        let tris = vec![
            [
                DVec3::new(0.0, 1.0, 0.0),
                DVec3::new(1.0, 1.0, 0.0),
                DVec3::new(0.0, 1.0, 1.0),
            ],
            [
                DVec3::new(2.0, 1.0, 0.0),
                DVec3::new(4.0, 1.0, 0.0),
                DVec3::new(2.0, 1.0, 2.0),
            ],
        ];
        let mesh = MeshEmitter::new(0, tris.clone(), DVec3::ONE).unwrap();
        assert!((mesh.area() - 2.5).abs() < 1e-12);
        // The bounding sphere: the box centre (2, 1, 1), reaching the farthest vertices.
        let (c, r) = mesh.bounding_sphere();
        assert!((c - DVec3::new(2.0, 1.0, 1.0)).length() < 1e-12);
        assert!(tris.iter().flatten().all(|v| v.distance(c) <= r + 1e-12));
        assert!((r - 5f64.sqrt()).abs() < 1e-12);
        let mut rng = Pcg32::new(4, 4);
        let n = 50_000;
        let mut first = 0.0;
        for _ in 0..n {
            let (q, nl) = mesh.point([rng.next_f64(), rng.next_f64()]);
            assert_eq!(nl, -DVec3::Y);
            if q.x < 1.5 {
                assert!(q.x >= 0.0 && q.z >= 0.0 && q.x + q.z <= 1.0 + 1e-12);
                first += 1.0;
            }
        }
        let (stat, dof) = chi_square(
            &[first, n as f64 - first],
            &[0.2 * n as f64, 0.8 * n as f64],
        );
        assert!(stat < chi_square_bound(dof), "{stat}");
        let light = Light::Mesh(std::sync::Arc::new(mesh));
        let below = DVec3::new(0.3, 0.0, 0.3);
        let s = light.sample(below, [0.1, 0.5]).unwrap();
        let q = below + s.wi * s.distance;
        let expected = s.distance * s.distance / (2.5 * s.wi.y);
        assert!((s.pdf - expected).abs() < 1e-12 * expected);
        assert!((light.pdf(below, s.wi, Some((q, -DVec3::Y))) - s.pdf).abs() < 1e-12 * s.pdf);
        assert!(light
            .sample(DVec3::new(0.3, 2.0, 0.3), [0.1, 0.5])
            .is_none());
        assert_eq!(light.emitted(-DVec3::Y, -DVec3::Y), DVec3::ONE);
        assert_eq!(light.emitted(-DVec3::Y, DVec3::Y), DVec3::ZERO);
        assert!(MeshEmitter::new(0, vec![[DVec3::ZERO; 3]], DVec3::ONE).is_err());
    }
}
