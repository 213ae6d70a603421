//! The plastic materials against Mitsuba 3: BRDF values of `plastic` and `roughplastic`
//! measured with Mitsuba 3.9.1 (`scalar_rgb`, `python3 scripts/mitsuba_agreement.py bsdf`)
//! and committed here. Their sampler is checked in `tests/bsdf_sampling.rs`.

use glam::DVec3;
use glints::bsdf::{Distribution, LightSpread, Microfacet, Plastic};

/// A unit direction at polar angle `theta` and azimuth `phi` (degrees).
fn dir(theta: f64, phi: f64) -> DVec3 {
    let (st, ct) = theta.to_radians().sin_cos();
    let (sp, cp) = phi.to_radians().sin_cos();
    DVec3::new(st * cp, st * sp, ct)
}

/// The viewer and light directions (θ, φ in degrees) of the committed values.
const DIRECTIONS: [((f64, f64), (f64, f64)); 5] = [
    ((20.0, 0.0), (20.0, 180.0)),
    ((20.0, 0.0), (60.0, 90.0)),
    ((60.0, 0.0), (60.0, 180.0)),
    ((80.0, 30.0), (10.0, 200.0)),
    ((45.0, 0.0), (85.0, 120.0)),
];

fn mirror() -> Microfacet {
    Microfacet {
        distribution: Distribution::Beckmann,
        alpha: 1e-3,
    }
}

/// The four materials of the committed values: `plastic` (int_ior 1.5, R = (0.2, 0.5,
/// 0.8)) linear and nonlinear; `roughplastic` Beckmann α = 0.3, R = 0.5, default IORs;
/// `roughplastic` GGX α = 0.1, int_ior 1.6, ext_ior 1.2, R = (0.8, 0.4, 0.1), nonlinear.
fn materials() -> [Plastic; 4] {
    let rgb = DVec3::new(0.2, 0.5, 0.8);
    [
        Plastic::smooth(1.5, mirror(), rgb, false).unwrap(),
        Plastic::smooth(1.5, mirror(), rgb, true).unwrap(),
        Plastic::rough(
            1.49 / 1.000277,
            Microfacet {
                distribution: Distribution::Beckmann,
                alpha: 0.3,
            },
            DVec3::splat(0.5),
            false,
        )
        .unwrap(),
        Plastic::rough(
            1.6 / 1.2,
            Microfacet {
                distribution: Distribution::Ggx,
                alpha: 0.1,
            },
            DVec3::new(0.8, 0.4, 0.1),
            true,
        )
        .unwrap(),
    ]
}

/// Mitsuba 3.9.1's `f` (its `eval` over the light's cosine) of the diffuse component, per
/// material and direction pair.
const MITSUBA_DIFFUSE: [[[f64; 3]; 5]; 4] = [
    [
        [6.464135e-02, 1.616034e-01, 2.585654e-01],
        [6.134761e-02, 1.533690e-01, 2.453905e-01],
        [5.822171e-02, 1.455543e-01, 2.328869e-01],
        [4.125339e-02, 1.031335e-01, 1.650135e-01],
        [2.581005e-02, 6.452512e-02, 1.032402e-01],
    ],
    [
        [2.961189e-02, 9.291045e-02, 1.995506e-01],
        [2.810305e-02, 8.817630e-02, 1.893828e-01],
        [2.667108e-02, 8.368336e-02, 1.797330e-01],
        [1.889798e-02, 5.929441e-02, 1.273510e-01],
        [1.182346e-02, 3.709736e-02, 7.967674e-02],
    ],
    [
        [1.387018e-01; 3],
        [1.304721e-01; 3],
        [1.227306e-01; 3],
        [1.115537e-01; 3],
        [1.032680e-01; 3],
    ],
    [
        [2.093589e-01, 8.287594e-02, 1.791965e-02],
        [2.000119e-01, 7.917588e-02, 1.711961e-02],
        [1.910822e-01, 7.564101e-02, 1.635529e-02],
        [1.548047e-01, 6.128037e-02, 1.325020e-02],
        [1.334924e-01, 5.284376e-02, 1.142601e-02],
    ],
];

/// Mitsuba 3.9.1's whole `f` (specular and diffuse) of the two rough materials.
const MITSUBA_ROUGH_ALL: [[[f64; 3]; 5]; 2] = [
    [
        [1.776883e-01; 3],
        [1.319381e-01; 3],
        [4.320305e-01; 3],
        [1.135877e-01; 3],
        [1.032708e-01; 3],
    ],
    [
        [3.947971e-01, 2.683142e-01, 2.033579e-01],
        [2.004107e-01, 7.957473e-02, 1.751846e-02],
        [2.065093e+00, 1.949651e+00, 1.890366e+00],
        [1.558647e-01, 6.234029e-02, 1.431012e-02],
        [1.347932e-01, 5.414458e-02, 1.272683e-02],
    ],
];

fn rel(a: DVec3, b: [f64; 3]) -> f64 {
    let b = DVec3::from_array(b);
    ((a - b).abs() / b).max_element()
}

/// The diffuse part through the coating matches Mitsuba within 0.1 % (measured ≤ 0.07 %;
/// smooth: exact Fresnel and the same fit; rough: the same tables, our own visible-normal
/// sampler inside the quadrature), and the whole rough BRDF within 0.2 % (measured
/// ≤ 0.07 %; Mitsuba's rational Smith approximation against our exact `Λ`). Negative control: the unattenuated Lambert base
/// the importer used before is 1.5 % off near the normal but 54 % at an 80° view.
#[test]
fn plastic_matches_mitsuba() {
    let materials = materials();
    for (m, (plastic, expected)) in materials.iter().zip(MITSUBA_DIFFUSE).enumerate() {
        for (k, ((v, l), want)) in DIRECTIONS.iter().zip(expected).enumerate() {
            let (wo, wi) = (dir(v.0, v.1), dir(l.0, l.1));
            let got = plastic.diffuse(wo.z, wi.z);
            assert!(
                rel(got, want) < 1e-3,
                "material {m}, directions {k}: {got} vs Mitsuba {want:?}"
            );
            if m == 0 && k == 3 {
                let lambert = plastic.diffuse_reflectance / std::f64::consts::PI;
                assert!(rel(lambert, want) > 0.5, "control: {lambert}");
            }
        }
    }
    for (plastic, expected) in materials[2..].iter().zip(MITSUBA_ROUGH_ALL) {
        for (k, ((v, l), want)) in DIRECTIONS.iter().zip(expected).enumerate() {
            let (wo, wi) = (dir(v.0, v.1), dir(l.0, l.1));
            let got = plastic.eval(wo, wi, LightSpread::default());
            assert!(
                rel(got, want) < 2e-3,
                "{:?} directions {k}: {got} vs Mitsuba {want:?}",
                plastic.microfacet
            );
        }
    }
}
