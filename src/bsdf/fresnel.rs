//! Fresnel reflectance: conductors with a complex index of refraction per RGB channel, and
//! dielectric interfaces (the coating of the plastic materials).

use glam::DVec3;
use std::fmt;
use std::str::FromStr;

/// A complex index of refraction `η + iκ` per RGB channel, relative to the outside medium
/// (air, `η = 1`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComplexIor {
    /// Real part `η` per channel (R, G, B).
    pub eta: DVec3,
    /// Extinction coefficient `κ` per channel (R, G, B).
    pub k: DVec3,
}

/// Common metals with RGB `(η, κ)` sampled at 650 nm (R), 550 nm (G) and 450 nm (B).
///
/// Aluminium, copper, gold, iron and silver: the table "RGB IOR values for common metals"
/// by C. Hindefjord (<https://chris.hindefjord.se/resources/rgb-ior-metals/>), taken from
/// refractiveindex.info. Chromium: refractiveindex.info (Johnson & Christy 1974 data set),
/// rounded to two decimals at the same wavelengths.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metal {
    Aluminium,
    Silver,
    Gold,
    Copper,
    Chromium,
    Iron,
}

impl Metal {
    /// All presets, in a fixed order.
    pub const ALL: [Metal; 6] = [
        Metal::Aluminium,
        Metal::Silver,
        Metal::Gold,
        Metal::Copper,
        Metal::Chromium,
        Metal::Iron,
    ];

    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Metal::Aluminium => "aluminium",
            Metal::Silver => "silver",
            Metal::Gold => "gold",
            Metal::Copper => "copper",
            Metal::Chromium => "chromium",
            Metal::Iron => "iron",
        }
    }

    /// The metal's RGB complex index of refraction.
    pub fn ior(self) -> ComplexIor {
        let (eta, k) = match self {
            Metal::Aluminium => ([1.34560, 0.96521, 0.61722], [7.47460, 6.39950, 5.30310]),
            Metal::Silver => ([0.15943, 0.14512, 0.13547], [3.92910, 3.19000, 2.38080]),
            Metal::Gold => ([0.18299, 0.42108, 1.37340], [3.42420, 2.34590, 1.77040]),
            Metal::Copper => ([0.27105, 0.67693, 1.31640], [3.60920, 2.62480, 2.29210]),
            Metal::Chromium => ([3.18, 3.09, 2.55], [3.31, 3.32, 3.20]),
            Metal::Iron => ([2.91140, 2.94970, 2.58450], [3.08930, 2.93180, 2.76700]),
        };
        ComplexIor {
            eta: DVec3::from_array(eta),
            k: DVec3::from_array(k),
        }
    }
}

impl fmt::Display for Metal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Metal {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let s = if s == "aluminum" { "aluminium" } else { s };
        Metal::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                format!("unknown metal '{s}' (aluminium, silver, gold, copper, chromium, iron)")
            })
    }
}

impl ComplexIor {
    /// A perfect mirror-like conductor: `F = 1` at every angle (`η = 0`, `κ → ∞` in the
    /// limit; represented exactly by [`ComplexIor::fresnel`] special-casing `κ = ∞`).
    pub const PERFECT: ComplexIor = ComplexIor {
        eta: DVec3::ZERO,
        k: DVec3::INFINITY,
    };

    /// Unpolarised Fresnel reflectance per channel for the cosine `cos_i` between the
    /// incident direction and the (micro)surface normal.
    pub fn fresnel(&self, cos_i: f64) -> DVec3 {
        DVec3::new(
            fresnel_conductor(cos_i, self.eta.x, self.k.x),
            fresnel_conductor(cos_i, self.eta.y, self.k.y),
            fresnel_conductor(cos_i, self.eta.z, self.k.z),
        )
    }
}

/// Unpolarised reflectance of a conductor `η + iκ` (exact, as in pbrt-v3's `FrConductor`),
/// for `cos_i` the cosine of the incidence angle. Returns 1 where `η` or `κ` exceeds 1e50
/// (the reflectance is then 1 to far below `f64` precision, and `κ⁴` would overflow: found
/// by fuzz/capi_sequence, `κ = 7e280` gave NaN).
pub fn fresnel_conductor(cos_i: f64, eta: f64, k: f64) -> f64 {
    if eta.max(k) > 1e50 {
        return 1.0;
    }
    let c2 = cos_i.clamp(0.0, 1.0).powi(2);
    let s2 = 1.0 - c2;
    let t0 = eta * eta - k * k - s2;
    let a2b2 = (t0 * t0 + 4.0 * eta * eta * k * k).sqrt();
    let t1 = a2b2 + c2;
    let a = (0.5 * (a2b2 + t0)).max(0.0).sqrt();
    let t2 = 2.0 * c2.sqrt() * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = c2 * a2b2 + s2 * s2;
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    (0.5 * (rp + rs)).clamp(0.0, 1.0)
}

/// Unpolarised reflectance of a dielectric interface of relative index `eta` (inside over
/// outside) for `cos_i` the cosine between the incident direction and the interface normal:
/// `cos_i ≥ 0` arrives from outside, `cos_i < 0` from inside (the index is then `1/eta`).
/// Total internal reflection gives 1, `eta = 1` gives 0. Mitsuba 3's `fresnel()`.
pub fn fresnel_dielectric(cos_i: f64, eta: f64) -> f64 {
    if eta == 1.0 {
        return 0.0;
    }
    let (eta_it, eta_ti) = if cos_i >= 0.0 {
        (eta, 1.0 / eta)
    } else {
        (1.0 / eta, eta)
    };
    let cos_i = cos_i.abs().min(1.0);
    if cos_i == 0.0 {
        return 1.0;
    }
    let cos_t2 = 1.0 - eta_ti * eta_ti * (1.0 - cos_i * cos_i);
    if cos_t2 <= 0.0 {
        return 1.0;
    }
    let cos_t = cos_t2.sqrt();
    let a_s = (cos_i - eta_it * cos_t) / (cos_i + eta_it * cos_t);
    let a_p = (eta_it * cos_i - cos_t) / (eta_it * cos_i + cos_t);
    0.5 * (a_s * a_s + a_p * a_p)
}

/// The cosine-weighted mean of [`fresnel_dielectric`] over the hemisphere,
/// `F_dr(η) = ∫ F(μ, η) 2μ dμ` ("diffuse Fresnel reflectance"), by the fits Mitsuba 3 uses:
/// Egan and Hilgeman 1973 for `η < 1`, d'Eon and Irving 2011 for `η ≥ 1`.
pub fn fresnel_diffuse_reflectance(eta: f64) -> f64 {
    let inv = 1.0 / eta;
    if eta < 1.0 {
        -1.4399 * eta * eta + 0.7099 * eta + 0.6681 + 0.0636 * inv
    } else {
        [0.919317, -3.4793, 6.75335, -7.80989, 4.98554, -1.36881]
            .iter()
            .rev()
            .fold(0.0, |acc, c| acc * inv + c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_indices_reflect_everything_without_overflow() {
        for (eta, k) in [
            (0.375, 6.8e280),
            (1e300, 0.0),
            (1e51, 1e51),
            (0.2, f64::INFINITY),
        ] {
            for cos_i in [0.0, 0.3, 1.0] {
                assert_eq!(fresnel_conductor(cos_i, eta, k), 1.0, "{eta} {k} {cos_i}");
            }
        }
        // Continuous at the cut: just below it the formula already gives 1.
        for cos_i in [0.0, 0.3, 1.0] {
            let r = fresnel_conductor(cos_i, 1.0, 1e49);
            assert!((r - 1.0).abs() < 1e-15, "{r}");
        }
    }

    #[test]
    fn normal_incidence_matches_closed_form() {
        // At normal incidence R = ((η−1)² + κ²) / ((η+1)² + κ²).
        for m in Metal::ALL {
            let ior = m.ior();
            let f = ior.fresnel(1.0);
            for c in 0..3 {
                let (e, k) = (ior.eta[c], ior.k[c]);
                let r0 = ((e - 1.0).powi(2) + k * k) / ((e + 1.0).powi(2) + k * k);
                assert!(
                    (f[c] - r0).abs() < 1e-12,
                    "{m} channel {c}: {} vs {r0}",
                    f[c]
                );
            }
        }
    }

    #[test]
    fn grazing_is_one_and_gold_is_yellow() {
        for m in Metal::ALL {
            let f = m.ior().fresnel(0.0);
            assert!((f - DVec3::ONE).abs().max_element() < 1e-9, "{m}: {f}");
        }
        let g = Metal::Gold.ior().fresnel(1.0);
        assert!(g.x > g.y && g.y > g.z, "gold {g}");
        let s = Metal::Silver.ior().fresnel(1.0);
        assert!(s.min_element() > 0.9, "silver {s}");
        assert_eq!(ComplexIor::PERFECT.fresnel(0.3), DVec3::ONE);
    }

    #[test]
    fn dielectric_fresnel_closed_forms() {
        // Normal incidence: ((η − 1)/(η + 1))², from either side.
        let r0 = (0.5f64 / 2.5).powi(2);
        assert!((fresnel_dielectric(1.0, 1.5) - r0).abs() < 1e-15);
        assert!((fresnel_dielectric(-1.0, 1.5) - r0).abs() < 1e-15);
        // Brewster's angle: the p-polarised part vanishes, F = R_s / 2.
        let brewster = 1.5f64.atan();
        let (ci, ct) = (brewster.cos(), brewster.sin());
        let rs = ((ci - 1.5 * ct) / (ci + 1.5 * ct)).powi(2);
        assert!((fresnel_dielectric(ci, 1.5) - 0.5 * rs).abs() < 1e-15);
        // Total internal reflection beyond the critical angle, grazing is 1, index match 0.
        assert_eq!(fresnel_dielectric(-(0.8f64).cos(), 1.5), 1.0); // 45.8° > 41.8°
        assert_eq!(fresnel_dielectric(0.0, 1.5), 1.0);
        assert_eq!(fresnel_dielectric(0.4, 1.0), 0.0);
        // The fits agree with ∫ F 2μ dμ (4000 midpoints) within 0.2 % (Egan and Hilgeman
        // state 0.1 % in 1–1.5, d'Eon and Irving 0.1 % in 1–2).
        for eta in [1.2, 1.5, 2.0, 1.0 / 1.5] {
            let n = 4000;
            let mean: f64 = (0..n)
                .map(|i| {
                    let mu = (i as f64 + 0.5) / n as f64;
                    fresnel_dielectric(mu, eta) * 2.0 * mu / n as f64
                })
                .sum();
            let fit = fresnel_diffuse_reflectance(eta);
            assert!(
                (fit / mean - 1.0).abs() < 2e-3,
                "η {eta}: fit {fit}, ∫ {mean}"
            );
        }
    }
}
