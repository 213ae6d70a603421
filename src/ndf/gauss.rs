//! Gaussian special functions: `erf`/`erfc`, the standard normal CDF, Owen's T function and
//! the standard bivariate normal mass of a triangle (docs/design.md §3.2).

use glam::DVec2;
use std::f64::consts::{FRAC_1_SQRT_2, TAU};

/// The error function (libm, about 1 ulp).
#[inline]
pub fn erf(x: f64) -> f64 {
    libm::erf(x)
}

/// The complementary error function `1 − erf(x)`, accurate in the tail (libm, about 1 ulp).
#[inline]
pub fn erfc(x: f64) -> f64 {
    libm::erfc(x)
}

/// Standard normal CDF `Φ(x)`.
#[inline]
pub fn std_normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x * FRAC_1_SQRT_2)
}

/// Standard normal upper tail `1 − Φ(x)`, accurate for large `x`.
#[inline]
pub fn std_normal_sf(x: f64) -> f64 {
    0.5 * erfc(x * FRAC_1_SQRT_2)
}

/// `Φ(b) − Φ(a)` for `a ≤ b`, computed on the side of the tails that avoids cancellation.
#[inline]
pub fn std_normal_interval(a: f64, b: f64) -> f64 {
    if a >= 0.0 {
        (std_normal_sf(a) - std_normal_sf(b)).max(0.0)
    } else if b <= 0.0 {
        (std_normal_cdf(b) - std_normal_cdf(a)).max(0.0)
    } else {
        (1.0 - std_normal_sf(b) - std_normal_cdf(a)).max(0.0)
    }
}

// Gauss–Legendre rules on [0, 1] with 5, 7, 10 and 12 nodes. On Owen's integrand the error is
// set by the pole of `1/(1+x²)` at `x = i`, so the rule follows `a`: with the node counts
// chosen in `owens_t_small_a` the error is below 1e-16 absolute for every `h` (12 nodes: 6e-16
// at `a = 1`; checked in the tests against a 4000-node composite rule).
const GL5_X: [f64; 5] = [
    0.046910077030668004,
    0.23076534494715845,
    0.5,
    0.7692346550528415,
    0.953089922969332,
];
const GL5_W: [f64; 5] = [
    0.11846344252809454,
    0.23931433524968324,
    0.28444444444444444,
    0.23931433524968324,
    0.11846344252809454,
];
const GL7_X: [f64; 7] = [
    0.025446043828620736,
    0.12923440720030277,
    0.2970774243113014,
    0.5,
    0.7029225756886985,
    0.8707655927996972,
    0.9745539561713793,
];
const GL7_W: [f64; 7] = [
    0.06474248308443485,
    0.13985269574463832,
    0.19091502525255946,
    0.2089795918367347,
    0.19091502525255946,
    0.13985269574463832,
    0.06474248308443485,
];
const GL10_X: [f64; 10] = [
    0.01304673574141414,
    0.06746831665550775,
    0.1602952158504878,
    0.2833023029353764,
    0.4255628305091844,
    0.5744371694908156,
    0.7166976970646236,
    0.8397047841495122,
    0.9325316833444922,
    0.9869532642585859,
];
const GL10_W: [f64; 10] = [
    0.03333567215434407,
    0.0747256745752903,
    0.10954318125799102,
    0.13463335965499817,
    0.14776211235737644,
    0.14776211235737644,
    0.13463335965499817,
    0.10954318125799102,
    0.0747256745752903,
    0.03333567215434407,
];
const GL12_X: [f64; 12] = [
    0.009219682876640378,
    0.0479413718147626,
    0.11504866290284765,
    0.20634102285669126,
    0.31608425050090994,
    0.43738329574426554,
    0.5626167042557345,
    0.6839157494990901,
    0.7936589771433087,
    0.8849513370971523,
    0.9520586281852375,
    0.9907803171233596,
];
const GL12_W: [f64; 12] = [
    0.023587668193255917,
    0.05346966299765928,
    0.08003916427167317,
    0.10158371336153292,
    0.11674626826917739,
    0.12457352290670144,
    0.12457352290670144,
    0.11674626826917739,
    0.10158371336153292,
    0.08003916427167317,
    0.05346966299765928,
    0.023587668193255917,
];

/// `Σ wᵢ exp(hh (1 + xᵢ²)) / (1 + xᵢ²)` at the nodes `xᵢ = a·Xᵢ` of one rule.
#[inline(always)]
fn gauss_legendre_sum<const N: usize>(hh: f64, a: f64, xs: &[f64; N], ws: &[f64; N]) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let x = a * xs[i];
        let q = 1.0 + x * x;
        sum += ws[i] * (hh * q).exp() / q;
    }
    sum
}

/// Beyond this `h`, `T(h, a) ≤ exp(−h²/2)/2π < 6e-18` for every `a` and is returned as 0.
const OWENS_T_NEGLIGIBLE_H: f64 = 8.7;

/// `T(h, a)` for `h ≥ 0`, `0 ≤ a ≤ 1` by Gauss–Legendre on
/// `(1/2π) ∫₀ᵃ exp(−h²(1+x²)/2) / (1+x²) dx`, with 5 to 12 nodes by `a`.
#[inline]
fn owens_t_small_a(h: f64, a: f64) -> f64 {
    if h > OWENS_T_NEGLIGIBLE_H {
        return 0.0;
    }
    let hh = -0.5 * h * h;
    let sum = if a <= 0.1 {
        gauss_legendre_sum(hh, a, &GL5_X, &GL5_W)
    } else if a <= 0.3 {
        gauss_legendre_sum(hh, a, &GL7_X, &GL7_W)
    } else if a <= 0.5 {
        gauss_legendre_sum(hh, a, &GL10_X, &GL10_W)
    } else {
        gauss_legendre_sum(hh, a, &GL12_X, &GL12_W)
    };
    sum * a / TAU
}

/// Owen's T function `T(h, a) = (1/2π) ∫₀ᵃ exp(−h²(1+x²)/2) / (1+x²) dx`.
///
/// Absolute error about 1e-15 for all finite `h` and all `a` (including ±∞). For `|a| > 1`
/// it uses `T(h, a) = ½[Φ(h)Q(ah) + Φ(ah)Q(h)] − T(ah, 1/a)` (`h, a ≥ 0`, `Q = 1 − Φ`).
pub fn owens_t(h: f64, a: f64) -> f64 {
    if h.is_nan() || a.is_nan() {
        return f64::NAN;
    }
    let h = h.abs();
    let sign = if a < 0.0 { -1.0 } else { 1.0 };
    let a = a.abs();
    if a == 0.0 {
        return 0.0;
    }
    let t = if a <= 1.0 {
        owens_t_small_a(h, a)
    } else if a.is_infinite() {
        0.5 * std_normal_sf(h)
    } else {
        owens_t_reflected(a * h, 1.0 / a, std_normal_sf(h))
    };
    sign * t
}

/// `Q(t) = 1 − Φ(t)` for `t ≥ 0`, taken as 0 beyond [`OWENS_T_NEGLIGIBLE_H`] (where it is
/// below 2e-18, as `T(t, ·)` is), which spares the `erfc` of an edge's far ends.
#[inline]
fn far_tail(t: f64) -> f64 {
    if t > OWENS_T_NEGLIGIBLE_H {
        0.0
    } else {
        std_normal_sf(t)
    }
}

/// `T(h, a)` for `h ≥ 0`, `a > 1` by `T(h, a) = ½[Φ(h)Q(t) + Φ(t)Q(h)] − T(t, 1/a)` with
/// `t = ah`, given `t`, `1/a` and `q_h = Q(h)`; `½[Φ(h)Q(t) + Φ(t)Q(h)] = ½(Q(h) + Q(t)) −
/// Q(h)Q(t)`.
#[inline]
fn owens_t_reflected(t: f64, inv_a: f64, q_h: f64) -> f64 {
    let q_t = far_tail(t);
    0.5 * (q_h + q_t) - q_h * q_t - owens_t_small_a(t, inv_a)
}

/// `T(h, aq/h) − T(h, ap/h)` for `h > 0`: the standard normal mass beyond a line at distance
/// `h` inside the wedge from the origin to the line's points at `ap ≤ aq` along it. `Q(h)` is
/// computed once, only when an end lies beyond `h` along the line.
#[inline]
fn owens_t_difference(h: f64, ap: f64, aq: f64) -> f64 {
    let q_h = if ap.abs() > h || aq.abs() > h {
        std_normal_sf(h)
    } else {
        0.0
    };
    let t_along = |t: f64| {
        let at = t.abs();
        let v = if at <= h {
            owens_t_small_a(h, at / h)
        } else {
            owens_t_reflected(at, h / at, q_h)
        };
        if t < 0.0 {
            -v
        } else {
            v
        }
    };
    t_along(aq) - t_along(ap)
}

/// Beyond this distance from the origin an edge's far-side mass `F ≤ exp(−h²/2)/2 < 1e-16` is
/// dropped.
const EDGE_NEGLIGIBLE_DISTANCE: f64 = 8.6;

/// Standard bivariate normal mass `P[Z ∈ triangle(p0, p1, p2)]`, `Z ~ N(0, I)`.
///
/// Edge decomposition (docs/design.md §3.2): with the triangle oriented counter-clockwise,
/// `P = [0 ∈ T] − Σ_edges sign(O,P,Q) · F(P,Q)`, where `F(P,Q) = T(h, a_Q/h) − T(h, a_P/h)` is
/// the mass of the wedge `(O,P,Q)` beyond the edge line (at distance `h`); the angular parts
/// `Δφ/2π` of the brief's formula sum to the winding number `[0 ∈ T]` exactly, which avoids
/// their cancellation for far triangles. Degenerate or non-finite triangles give 0; the result
/// is clamped to `[0, 1]`.
pub fn bvn_triangle_probability(p0: DVec2, p1: DVec2, p2: DVec2) -> f64 {
    let area2 = (p1 - p0).perp_dot(p2 - p0);
    if !area2.is_finite() || area2 == 0.0 {
        return 0.0;
    }
    let (a, b, c) = if area2 > 0.0 {
        (p0, p1, p2)
    } else {
        (p0, p2, p1)
    };
    // A vertex exactly at the origin makes the winding number ill-defined; moving the
    // triangle by 1e-13 changes its mass by at most 1.2e-13 (boundary flux bound).
    let (a, b, c) = if a == DVec2::ZERO || b == DVec2::ZERO || c == DVec2::ZERO {
        let d = DVec2::new(1.0e-13, 0.618e-13);
        (a + d, b + d, c + d)
    } else {
        (a, b, c)
    };
    let mut inside = true;
    let mut far = 0.0;
    for (p, q) in [(a, b), (b, c), (c, a)] {
        let (cross, f) = edge_far_mass(p, q);
        inside &= cross >= 0.0;
        far += if cross >= 0.0 { f } else { -f };
    }
    let p = if inside { 1.0 - far } else { -far };
    p.clamp(0.0, 1.0)
}

/// For the edge `p → q`: `(p × q, F)` with `F ≥ 0` the standard normal mass of the wedge
/// `(O, p, q)` beyond the edge's line.
#[inline]
fn edge_far_mass(p: DVec2, q: DVec2) -> (f64, f64) {
    let d = q - p;
    let len = d.length();
    let cross = p.perp_dot(q);
    let h = cross.abs() / len;
    let dir = d / len;
    let (ap, aq) = (p.dot(dir), q.dot(dir));
    // Distance from the origin to the segment.
    let dist = if ap > 0.0 {
        p.length()
    } else if aq < 0.0 {
        q.length()
    } else {
        h
    };
    if dist.is_nan() || dist > EDGE_NEGLIGIBLE_DISTANCE {
        return (cross, 0.0);
    }
    if h == 0.0 {
        // The line passes through the origin: F is ½ if the origin lies inside the segment
        // (the limit h → 0 of T(h, +∞) − T(h, −∞)), else 0.
        let f = if ap < 0.0 && aq > 0.0 { 0.5 } else { 0.0 };
        return (cross, f);
    }
    let f = owens_t_difference(h, ap, aq);
    (cross, f.max(0.0))
}

/// Standard bivariate normal mass `P[Z ∈ triangle(p0, p1, p2)]`, the fast path of
/// [`bvn_triangle_probability`]: the same edge decomposition, cut-offs and clamps, but the
/// Owen's T terms (at most six) and normal tails `Q` (at most nine) the triangle needs are
/// collected first and evaluated four lanes at a time with AVX2 + FMA when the CPU has them
/// (checked at run time; otherwise the scalar function answers): `T` by the 12-node
/// Gauss–Legendre rule, `Q` by a Chebyshev series of `ln erfc`. Agrees with
/// [`bvn_triangle_probability`] to ≤ 1e-15 absolute (tested).
#[inline]
pub fn bvn_triangle_probability_fast(p0: DVec2, p1: DVec2, p2: DVec2) -> f64 {
    bvn_triangle_probability_with(p0, p1, p2, simd_available())
}

/// Whether [`bvn_triangle_probability_fast`] uses the AVX2 + FMA kernel on this CPU.
#[inline]
pub fn simd_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`bvn_triangle_probability_fast`] with the kernel chosen by the caller: `simd` (only
/// honoured when [`simd_available`]) or the scalar [`bvn_triangle_probability`].
#[inline]
pub fn bvn_triangle_probability_with(p0: DVec2, p1: DVec2, p2: DVec2, simd: bool) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if simd && simd_available() {
            // SAFETY: AVX2 and FMA are available (checked just above), the only requirement
            // of `triangle_mass_avx2`.
            return unsafe { simd::triangle_mass_avx2(p0, p1, p2) };
        }
    }
    let _ = simd;
    bvn_triangle_probability(p0, p1, p2)
}

/// Chebyshev coefficients of `f(u) = ln(erfc(z)/t) + z²` with `t = 2/(2 + z)` mapped
/// linearly from `[2/8.25, 1]` to `u ∈ [−1, 1]` (`z ∈ [0, 6.25]`), so
/// `erfc(z) = t·exp(f(u) − z²)`; truncation error below 7e-18 (fitted with mpmath at 40
/// digits, degree 22, Chebyshev interpolation).
const ERFC_CHEBYSHEV: [f64; 23] = [
    -0.503_398_492_863_269_7,
    0.504_981_137_252_070_7,
    0.003_253_251_506_408_299,
    -0.004_943_833_262_336_057,
    3.767_426_214_404_939_6e-6,
    0.000_112_810_420_837_573_31,
    -6.205_968_326_832_486e-6,
    -2.906_280_993_214_352e-6,
    4.355_971_970_885_508_5e-7,
    5.592_485_501_479_921e-8,
    -2.066_492_374_925_439e-8,
    3.201_690_041_632_215_7e-10,
    6.973_426_037_230_345e-10,
    -9.752_604_929_182_158e-11,
    -1.250_129_624_659_401_8e-11,
    5.160_078_175_380_966e-12,
    -2.626_014_071_831_79e-13,
    -1.447_271_631_839_701_5e-13,
    2.979_297_266_005_388_4e-14,
    5.910_543_535_859_441e-16,
    -1.070_474_450_739_521_8e-15,
    1.379_635_682_959_983_3e-16,
    1.208_484_521_776_550_5e-17,
];

/// Largest `z` of [`ERFC_CHEBYSHEV`]'s domain.
const ERFC_CHEBYSHEV_Z: f64 = 6.25;

#[cfg(target_arch = "x86_64")]
mod simd {
    //! AVX2 + FMA kernels. Every function here is `#[target_feature(enable = "avx2,fma")]`
    //! and must only be called after `is_x86_feature_detected!` confirmed both features.
    use super::{
        EDGE_NEGLIGIBLE_DISTANCE, ERFC_CHEBYSHEV, ERFC_CHEBYSHEV_Z, GL10_W, GL10_X, GL12_W, GL12_X,
        GL5_W, GL5_X, GL7_W, GL7_X, OWENS_T_NEGLIGIBLE_H,
    };
    use glam::DVec2;
    use std::arch::x86_64::*;
    use std::f64::consts::{FRAC_1_SQRT_2, TAU};

    /// `exp(x)` for four lanes with `x ∈ [−700, 700]` (inputs are clamped to it): Cody–Waite
    /// reduction `x = n ln 2 + r`, `|r| ≤ ln2/2`, degree-13 Taylor polynomial (truncation
    /// < 1e-17 relative) by Estrin's scheme with FMA, times `2ⁿ` built in the exponent bits. Error
    /// ≤ 2 ulp (tested against `f64::exp`).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn exp4(x: __m256d) -> __m256d {
        const LOG2E: f64 = std::f64::consts::LOG2_E;
        // ln 2 split so that n·LN2_HI is exact for |n| < 2²¹.
        const LN2_HI: f64 = 6.931_471_803_691_238e-1;
        const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
        let x = _mm256_min_pd(
            _mm256_max_pd(x, _mm256_set1_pd(-700.0)),
            _mm256_set1_pd(700.0),
        );
        let n = _mm256_round_pd::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(
            _mm256_mul_pd(x, _mm256_set1_pd(LOG2E)),
        );
        let r = _mm256_fnmadd_pd(n, _mm256_set1_pd(LN2_HI), x);
        let r = _mm256_fnmadd_pd(n, _mm256_set1_pd(LN2_LO), r);
        // Σ_{k ≤ 13} r^k/k! by Estrin's scheme (a dependency chain of 4 FMAs, not 13).
        const C: [f64; 14] = [
            1.0,
            1.0,
            0.5,
            0.166_666_666_666_666_66,
            4.166_666_666_666_666_4e-2,
            8.333_333_333_333_333e-3,
            1.388_888_888_888_889e-3,
            1.984_126_984_126_984e-4,
            2.480_158_730_158_73e-5,
            2.755_731_922_398_589e-6,
            2.755_731_922_398_589e-7,
            2.505_210_838_544_172e-8,
            2.087_675_698_786_81e-9,
            1.605_904_383_682_161_3e-10,
        ];
        let c = |k: usize| _mm256_set1_pd(C[k]);
        let r2 = _mm256_mul_pd(r, r);
        let r4 = _mm256_mul_pd(r2, r2);
        let r8 = _mm256_mul_pd(r4, r4);
        let pair = |k: usize| _mm256_fmadd_pd(c(k + 1), r, c(k));
        let b0 = _mm256_fmadd_pd(pair(2), r2, pair(0));
        let b1 = _mm256_fmadd_pd(pair(6), r2, pair(4));
        let b2 = _mm256_fmadd_pd(pair(10), r2, pair(8));
        let b3 = pair(12);
        let d0 = _mm256_fmadd_pd(b1, r4, b0);
        let d1 = _mm256_fmadd_pd(b3, r4, b2);
        let p = _mm256_fmadd_pd(d1, r8, d0);
        // 2ⁿ: n ∈ [−1010, 1010], so n + 1023 is a normal biased exponent.
        let ni = _mm256_cvtepi32_epi64(_mm256_cvtpd_epi32(n));
        let bits = _mm256_slli_epi64::<52>(_mm256_add_epi64(ni, _mm256_set1_epi64x(1023)));
        _mm256_mul_pd(p, _mm256_castsi256_pd(bits))
    }

    /// `Q(x) = 1 − Φ(x)` for `4N` lanes with `x ∈ [0, 8.8]`: `½ erfc(z)`, `z = x/√2`, as
    /// `t·exp(f(u) − z²)` with `f` the Chebyshev series [`ERFC_CHEBYSHEV`] (Clenshaw, the `N`
    /// vectors interleaved). Relative error about 1e-15 (the rounding of `z²` in the
    /// exponent), absolute ≤ 1e-17.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn normal_tail<const N: usize>(x: [__m256d; N]) -> [__m256d; N] {
        let two = _mm256_set1_pd(2.0);
        let t_lo = 2.0 / (2.0 + ERFC_CHEBYSHEV_Z);
        let z = x.map(|x| _mm256_mul_pd(x, _mm256_set1_pd(FRAC_1_SQRT_2)));
        let t = z.map(|z| _mm256_div_pd(two, _mm256_add_pd(two, z)));
        // u = (2t − (1 + t_lo)) / (1 − t_lo).
        let u = t.map(|t| {
            _mm256_mul_pd(
                _mm256_sub_pd(_mm256_add_pd(t, t), _mm256_set1_pd(1.0 + t_lo)),
                _mm256_set1_pd(1.0 / (1.0 - t_lo)),
            )
        });
        let u2 = u.map(|u| _mm256_add_pd(u, u));
        let (mut b1, mut b2) = ([_mm256_setzero_pd(); N], [_mm256_setzero_pd(); N]);
        for c in ERFC_CHEBYSHEV[1..].iter().rev() {
            for k in 0..N {
                let b0 = _mm256_add_pd(_mm256_fmsub_pd(u2[k], b1[k], b2[k]), _mm256_set1_pd(*c));
                b2[k] = b1[k];
                b1[k] = b0;
            }
        }
        std::array::from_fn(|k| {
            let f = _mm256_sub_pd(
                _mm256_fmadd_pd(u[k], b1[k], _mm256_set1_pd(ERFC_CHEBYSHEV[0])),
                b2[k],
            );
            let e = exp4(_mm256_fnmadd_pd(z[k], z[k], f));
            _mm256_mul_pd(_mm256_mul_pd(t[k], e), _mm256_set1_pd(0.5))
        })
    }

    /// Owen's `T(h, a)` for `4N` lanes with `0 ≤ h`, `0 ≤ a ≤ a_max ≤ 1`: the Gauss–Legendre
    /// rule [`owens_t_small_a`](super::owens_t_small_a) picks for `a_max` (5 to 12 nodes) on
    /// `(1/2π) ∫₀ᵃ exp(−h²(1+x²)/2)/(1+x²) dx`, the `N` vectors interleaved.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn owens_t<const N: usize>(
        h: [__m256d; N],
        a: [__m256d; N],
        a_max: f64,
    ) -> [__m256d; N] {
        if a_max <= 0.1 {
            owens_t_rule(h, a, &GL5_X, &GL5_W)
        } else if a_max <= 0.3 {
            owens_t_rule(h, a, &GL7_X, &GL7_W)
        } else if a_max <= 0.5 {
            owens_t_rule(h, a, &GL10_X, &GL10_W)
        } else {
            owens_t_rule(h, a, &GL12_X, &GL12_W)
        }
    }

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn owens_t_rule<const N: usize, const M: usize>(
        h: [__m256d; N],
        a: [__m256d; N],
        xs: &[f64; M],
        ws: &[f64; M],
    ) -> [__m256d; N] {
        let one = _mm256_set1_pd(1.0);
        let hh = h.map(|h| _mm256_mul_pd(_mm256_mul_pd(h, h), _mm256_set1_pd(-0.5)));
        let mut acc = [_mm256_setzero_pd(); N];
        for (x, w) in xs.iter().zip(ws.iter()) {
            for k in 0..N {
                let xa = _mm256_mul_pd(a[k], _mm256_set1_pd(*x));
                let q = _mm256_fmadd_pd(xa, xa, one);
                let e = exp4(_mm256_mul_pd(hh[k], q));
                acc[k] = _mm256_fmadd_pd(_mm256_set1_pd(*w), _mm256_div_pd(e, q), acc[k]);
            }
        }
        std::array::from_fn(|k| {
            _mm256_mul_pd(acc[k], _mm256_mul_pd(a[k], _mm256_set1_pd(1.0 / TAU)))
        })
    }

    /// Loads `x[..4N]` as `N` vectors.
    #[inline(always)]
    unsafe fn load<const N: usize>(x: &[f64]) -> [__m256d; N] {
        std::array::from_fn(|k| _mm256_loadu_pd(x.as_ptr().add(4 * k)))
    }

    /// Stores `N` vectors into `out[..4N]`.
    #[inline(always)]
    unsafe fn store<const N: usize>(v: [__m256d; N], out: &mut [f64]) {
        for (k, v) in v.into_iter().enumerate() {
            _mm256_storeu_pd(out.as_mut_ptr().add(4 * k), v);
        }
    }

    /// [`super::bvn_triangle_probability`] with its Owen's T terms and normal tails
    /// evaluated four lanes at a time (see [`super::bvn_triangle_probability_fast`]).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn triangle_mass_avx2(p0: DVec2, p1: DVec2, p2: DVec2) -> f64 {
        let area2 = (p1 - p0).perp_dot(p2 - p0);
        if !area2.is_finite() || area2 == 0.0 {
            return 0.0;
        }
        let (a, b, c) = if area2 > 0.0 {
            (p0, p1, p2)
        } else {
            (p0, p2, p1)
        };
        // As in the scalar path: a vertex at the origin is nudged by 1e-13.
        let (a, b, c) = if a == DVec2::ZERO || b == DVec2::ZERO || c == DVec2::ZERO {
            let d = DVec2::new(1.0e-13, 0.618e-13);
            (a + d, b + d, c + d)
        } else {
            (a, b, c)
        };
        // Tails Q to evaluate (per edge Q(h), per reflected end Q(t)) and Owen's T terms
        // (h, a, coefficient, edge).
        let mut q_x = [0.0f64; 12];
        let mut nq = 0;
        let mut t_h = [0.0f64; 8];
        let mut t_a = [0.0f64; 8];
        let mut t_c = [0.0f64; 8];
        let mut t_edge = [0usize; 8];
        let mut nt = 0;
        // Per edge: orientation sign, the far mass so far (constants), the Q slots of
        // (Q(h), Q(t_aq), Q(t_ap)) and the ends' coefficients.
        let mut sign = [0.0f64; 3];
        let mut far = [0.0f64; 3];
        let mut general = [false; 3];
        let mut q_slot = [[usize::MAX; 3]; 3];
        let mut end_m = [[0.0f64; 2]; 3];
        let mut end_reflected = [[false; 2]; 3];
        let mut inside = true;
        for (e, (p, q)) in [(a, b), (b, c), (c, a)].into_iter().enumerate() {
            let d = q - p;
            let len = d.length();
            let cross = p.perp_dot(q);
            inside &= cross >= 0.0;
            sign[e] = if cross >= 0.0 { 1.0 } else { -1.0 };
            let h = cross.abs() / len;
            let dir = d / len;
            let (ap, aq) = (p.dot(dir), q.dot(dir));
            let dist = if ap > 0.0 {
                p.length()
            } else if aq < 0.0 {
                q.length()
            } else {
                h
            };
            if dist.is_nan() || dist > EDGE_NEGLIGIBLE_DISTANCE {
                continue;
            }
            if h == 0.0 {
                far[e] = if ap < 0.0 && aq > 0.0 { 0.5 } else { 0.0 };
                continue;
            }
            general[e] = true;
            let reflected = ap.abs() > h || aq.abs() > h;
            if reflected {
                q_slot[e][0] = nq;
                q_x[nq] = h;
                nq += 1;
            }
            for (j, (t, m)) in [(aq, 1.0), (ap, -1.0)].into_iter().enumerate() {
                let at = t.abs();
                let m = if t < 0.0 { -m } else { m };
                end_m[e][j] = m;
                end_reflected[e][j] = at > h;
                if at <= h {
                    // T(h, at/h); h ≤ dist ≤ 8.6, never negligible here.
                    t_h[nt] = h;
                    t_a[nt] = at / h;
                    t_c[nt] = m;
                    t_edge[nt] = e;
                    nt += 1;
                } else if at <= OWENS_T_NEGLIGIBLE_H {
                    q_slot[e][1 + j] = nq;
                    q_x[nq] = at;
                    nq += 1;
                    t_h[nt] = at;
                    t_a[nt] = h / at;
                    t_c[nt] = -m;
                    t_edge[nt] = e;
                    nt += 1;
                }
            }
        }
        // Unused lanes hold x = 0 (Q = ½) and a = 0 (T = 0); their values are not read.
        let mut q_v = [0.0f64; 12];
        match nq.div_ceil(4) {
            0 => {}
            1 => store(normal_tail::<1>(load(&q_x)), &mut q_v),
            2 => store(normal_tail::<2>(load(&q_x)), &mut q_v),
            _ => store(normal_tail::<3>(load(&q_x)), &mut q_v),
        }
        for e in 0..3 {
            if !general[e] || q_slot[e][0] == usize::MAX {
                continue;
            }
            let q_h = q_v[q_slot[e][0]];
            for j in 0..2 {
                // A reflected end: ½(Q(h) + Q(t)) − Q(h)Q(t) (Q(t) = 0 beyond the cut-off);
                // an end within h has no constant.
                if end_reflected[e][j] {
                    let slot = q_slot[e][1 + j];
                    let q_t = if slot == usize::MAX { 0.0 } else { q_v[slot] };
                    far[e] += end_m[e][j] * (0.5 * (q_h + q_t) - q_h * q_t);
                }
            }
        }
        let mut t_v = [0.0f64; 8];
        let a_max = t_a[..nt].iter().cloned().fold(0.0, f64::max);
        match nt.div_ceil(4) {
            0 => {}
            1 => store(owens_t::<1>(load(&t_h), load(&t_a), a_max), &mut t_v),
            _ => store(owens_t::<2>(load(&t_h), load(&t_a), a_max), &mut t_v),
        }
        for k in 0..nt {
            far[t_edge[k]] += t_c[k] * t_v[k];
        }
        let mut total = 0.0;
        for e in 0..3 {
            let f = if general[e] { far[e].max(0.0) } else { far[e] };
            total += sign[e] * f;
        }
        let p = if inside { 1.0 - total } else { -total };
        p.clamp(0.0, 1.0)
    }
}

/// The inverse of [`erf`] on `(−1, 1)`, clamped to `[−6, 6]`: Giles' single-precision
/// approximation refined by Newton steps on [`erf`] itself (so `erf(erf_inv(y)) ≈ y`).
pub fn erf_inv(y: f64) -> f64 {
    if y.is_nan() || y <= -1.0 {
        return -6.0;
    }
    if y >= 1.0 {
        return 6.0;
    }
    let w = -((1.0 - y) * (1.0 + y)).ln();
    let mut x = if w < 5.0 {
        let w = w - 2.5;
        let mut p = 2.810_226_36e-08;
        for c in [
            3.432_739_39e-07,
            -3.523_387_7e-06,
            -4.391_506_54e-06,
            0.000_218_580_87,
            -0.001_253_725_03,
            -0.004_177_681_64,
            0.246_640_727,
            1.501_409_41,
        ] {
            p = c + p * w;
        }
        p * y
    } else {
        let w = w.sqrt() - 3.0;
        let mut p = -0.000_200_214_257;
        for c in [
            0.000_100_950_558,
            0.001_349_343_22,
            -0.003_673_428_44,
            0.005_739_507_73,
            -0.007_622_461_3,
            0.009_438_870_47,
            1.001_674_06,
            2.832_976_82,
        ] {
            p = c + p * w;
        }
        p * y
    };
    for _ in 0..3 {
        let d = std::f64::consts::FRAC_2_SQRT_PI * (-x * x).exp();
        if d < 1e-300 {
            break;
        }
        x -= (erf(x) - y) / d;
    }
    x.clamp(-6.0, 6.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::rng::Pcg32;

    #[test]
    fn erf_inv_inverts_erf() {
        for x in [-3.5, -2.0, -0.7, -1e-3, 0.0, 0.4, 1.3, 2.9] {
            let back = erf_inv(erf(x));
            assert!((back - x).abs() < 1e-6 * (1.0 + x.abs()), "{x}: {back}");
        }
        assert_eq!(erf_inv(1.0), 6.0);
        assert_eq!(erf_inv(-1.0), -6.0);
        assert_eq!(erf_inv(f64::NAN), -6.0);
    }

    #[test]
    fn erf_matches_known_values() {
        for (x, e) in [
            (0.0, 0.0),
            (0.5, 0.520_499_877_8),
            (1.0, 0.842_700_792_9),
            (2.0, 0.995_322_265_0),
        ] {
            assert!(
                (erf(x) - e).abs() < 2e-7 && (erf(-x) + e).abs() < 2e-7,
                "erf({x})"
            );
        }
    }

    /// Owen's T by a 4000-node composite Gauss–Legendre rule (200 panels of 20), for checks.
    fn owens_t_quadrature(h: f64, a: f64) -> f64 {
        let panels = 200;
        let mut sum = 0.0;
        for p in 0..panels {
            let lo = a * p as f64 / panels as f64;
            let hi = a * (p + 1) as f64 / panels as f64;
            for i in 0..12 {
                let x = lo + (hi - lo) * GL12_X[i];
                let q = 1.0 + x * x;
                sum += (hi - lo) * GL12_W[i] * (-0.5 * h * h * q).exp() / q;
            }
        }
        sum / TAU
    }

    #[test]
    fn erf_known_values() {
        assert_eq!(erf(0.0), 0.0);
        assert!((erf(1.0) - 0.842_700_792_949_714_9).abs() < 1e-16);
        assert!((erfc(3.0) - 2.209_049_699_858_544e-5).abs() < 1e-20);
        assert!((erfc(10.0) / 2.088_487_583_762_545e-45 - 1.0).abs() < 1e-14);
        assert!((std_normal_cdf(1.959_963_984_540_054) - 0.975).abs() < 1e-15);
        assert!((std_normal_interval(-1.0, 1.0) - erf(FRAC_1_SQRT_2)).abs() < 1e-15);
        assert!(
            (std_normal_interval(9.0, 10.0) / (std_normal_sf(9.0) - std_normal_sf(10.0)) - 1.0)
                .abs()
                < 1e-12
        );
    }

    #[test]
    fn owens_t_matches_quadrature_and_identities() {
        let mut worst: f64 = 0.0;
        for hi in 0..=45 {
            let h = hi as f64 * 0.2;
            for a in [0.05, 0.3, 0.7, 1.0, 1.5, 3.0, 10.0, 100.0, 1e4] {
                let t = owens_t(h, a);
                let r = owens_t_quadrature(h, a.min(1.0))
                    + if a > 1.0 {
                        // Reference for a > 1: quadrature on [1, a] in the variable 1/x.
                        owens_t_quadrature_tail(h, a)
                    } else {
                        0.0
                    };
                worst = worst.max((t - r).abs());
                assert!((owens_t(-h, a) - t).abs() == 0.0);
                assert!((owens_t(h, -a) + t).abs() == 0.0);
            }
            assert_eq!(owens_t(h, 0.0), 0.0);
            let p = std_normal_cdf(h);
            assert!((owens_t(h, 1.0) - 0.5 * p * (1.0 - p)).abs() < 1e-15);
            assert!((owens_t(h, f64::INFINITY) - 0.25 * erfc(h * FRAC_1_SQRT_2)).abs() < 1e-16);
            // T(h, a) → T(h, ∞) − atan(1/a)/2π-ish: within 2e-13 at a = 1e12.
            assert!((owens_t(h, 1e12) - 0.25 * erfc(h * FRAC_1_SQRT_2)).abs() < 2e-13);
        }
        assert!(worst < 1e-15, "worst |T − quadrature| = {worst:e}");
        for a in [0.1, 0.9, 1.0, 2.0, 50.0] {
            assert!((owens_t(0.0, a) - a.atan() / TAU).abs() < 1e-16);
        }
    }

    /// `(1/2π) ∫₁ᵃ exp(−h²(1+x²)/2)/(1+x²) dx` with `x = 1/u`: `∫_{1/a}^1 exp(−h²(1+1/u²)/2)/(1+u²) du`.
    fn owens_t_quadrature_tail(h: f64, a: f64) -> f64 {
        let panels = 400;
        let (lo0, hi0) = (1.0 / a, 1.0);
        let mut sum = 0.0;
        for p in 0..panels {
            let lo = lo0 + (hi0 - lo0) * p as f64 / panels as f64;
            let hi = lo0 + (hi0 - lo0) * (p + 1) as f64 / panels as f64;
            for i in 0..12 {
                let u = lo + (hi - lo) * GL12_X[i];
                sum += (hi - lo) * GL12_W[i] * (-0.5 * h * h * (1.0 + 1.0 / (u * u))).exp()
                    / (1.0 + u * u);
            }
        }
        sum / TAU
    }

    #[test]
    fn triangle_wedge_to_infinity_is_angle_over_two_pi() {
        for theta in [0.1f64, 1.0, 2.0, 3.0] {
            let far = 1e3;
            let p = bvn_triangle_probability(
                DVec2::ZERO,
                DVec2::new(far, 0.0),
                DVec2::new(far * theta.cos(), far * theta.sin()),
            );
            // Chord at distance far·cos(θ/2) ≥ 70: the wedge is complete.
            assert!((p - theta / TAU).abs() < 1e-13, "θ={theta}: {p}");
        }
        // Big triangle around the origin: all mass.
        let p = bvn_triangle_probability(
            DVec2::new(-100.0, -100.0),
            DVec2::new(100.0, -100.0),
            DVec2::new(0.0, 200.0),
        );
        assert!((p - 1.0).abs() < 1e-15);
        // Half plane-ish: a huge triangle with one edge through the origin.
        let p = bvn_triangle_probability(
            DVec2::new(-1e3, 0.0),
            DVec2::new(1e3, 0.0),
            DVec2::new(0.0, 1e3),
        );
        assert!((p - 0.5).abs() < 1e-13, "{p}");
        // Degenerate.
        assert_eq!(
            bvn_triangle_probability(DVec2::ZERO, DVec2::ONE, DVec2::splat(2.0)),
            0.0
        );
        assert_eq!(
            bvn_triangle_probability(DVec2::ZERO, DVec2::ONE, DVec2::new(f64::NAN, 0.0)),
            0.0
        );
    }

    #[test]
    fn triangle_strip_matches_one_dimensional_mass() {
        // The square [a,b]×[-L,L] as two triangles: mass = (Φ(b)−Φ(a))·(Φ(L)−Φ(−L)).
        let (a, b, l) = (0.3, 1.7, 9.0);
        let p = bvn_triangle_probability(DVec2::new(a, -l), DVec2::new(b, -l), DVec2::new(a, l))
            + bvn_triangle_probability(DVec2::new(b, -l), DVec2::new(b, l), DVec2::new(a, l));
        let expect = std_normal_interval(a, b) * std_normal_interval(-l, l);
        assert!((p - expect).abs() < 1e-14, "{p} vs {expect}");
        // A far triangle: square [6,7]×[0,1], mass 3.4e-10, to 1e-17 absolute.
        let p = bvn_triangle_probability(
            DVec2::new(6.0, 0.0),
            DVec2::new(7.0, 0.0),
            DVec2::new(6.0, 1.0),
        ) + bvn_triangle_probability(
            DVec2::new(7.0, 0.0),
            DVec2::new(7.0, 1.0),
            DVec2::new(6.0, 1.0),
        );
        let expect = std_normal_interval(6.0, 7.0) * std_normal_interval(0.0, 1.0);
        assert!((p - expect).abs() < 1e-17, "{p} vs {expect}");
    }

    #[test]
    fn triangle_matches_monte_carlo() {
        let mut rng = Pcg32::new(11, 3);
        let n = 400_000;
        let z: Vec<DVec2> = (0..n)
            .map(|_| {
                let (x, y) = rng.normal_pair();
                DVec2::new(x, y)
            })
            .collect();
        for _ in 0..20 {
            let mut v = || DVec2::new(3.0 * rng.next_f64() - 1.5, 3.0 * rng.next_f64() - 1.5);
            let (a, b, c) = (v(), v(), v());
            let p = bvn_triangle_probability(a, b, c);
            let area = 0.5 * (b - a).perp_dot(c - a);
            let inside = |x: DVec2| {
                let s = area.signum();
                s * (b - a).perp_dot(x - a) >= 0.0
                    && s * (c - b).perp_dot(x - b) >= 0.0
                    && s * (a - c).perp_dot(x - c) >= 0.0
            };
            let mc = z.iter().filter(|&&x| inside(x)).count() as f64 / n as f64;
            let se = (mc * (1.0 - mc) / n as f64).sqrt().max(1e-6);
            assert!(
                (p - mc).abs() < 5.0 * se,
                "{a} {b} {c}: {p} vs MC {mc} ± {se}"
            );
            // Orientation does not matter.
            assert!((bvn_triangle_probability(a, c, b) - p).abs() < 1e-15);
        }
        // Origin exactly on an edge and at a vertex.
        let on_edge = bvn_triangle_probability(
            DVec2::new(-1.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(0.0, 1.0),
        );
        let nudged = bvn_triangle_probability(
            DVec2::new(-1.0, 1e-9),
            DVec2::new(1.0, 1e-9),
            DVec2::new(0.0, 1.0 + 1e-9),
        );
        assert!((on_edge - nudged).abs() < 1e-9);
        let at_vertex =
            bvn_triangle_probability(DVec2::ZERO, DVec2::new(50.0, 0.0), DVec2::new(0.0, 50.0));
        assert!((at_vertex - 0.25).abs() < 1e-12, "{at_vertex}");
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_exp_matches_scalar_exp() {
        if !simd_available() {
            return;
        }
        use std::arch::x86_64::*;
        let mut rng = Pcg32::new(5, 8);
        let mut worst: f64 = 0.0;
        let mut xs: Vec<f64> = (0..40_000)
            .map(|_| -80.0 * rng.next_f64().powi(2))
            .collect();
        xs.extend((0..4000).map(|_| 1400.0 * rng.next_f64() - 700.0));
        xs.extend([
            0.0,
            -0.0,
            1e-300,
            -1e-20,
            0.5 * std::f64::consts::LN_2,
            -700.0,
            700.0,
        ]);
        for c in xs.chunks_exact(4) {
            let mut out = [0.0; 4];
            // SAFETY: AVX2 and FMA are available (checked above).
            unsafe {
                let v = simd::exp4(_mm256_loadu_pd(c.as_ptr()));
                _mm256_storeu_pd(out.as_mut_ptr(), v);
            }
            for (x, e) in c.iter().zip(out) {
                worst = worst.max((e / x.exp() - 1.0).abs());
            }
        }
        assert!(worst <= 4.5e-16, "worst relative error {worst:e}");
    }

    /// The vector normal tail and Owen's T against the scalar ones over their whole domains.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_tail_and_owens_t_match_scalar() {
        if !simd_available() {
            return;
        }
        use std::arch::x86_64::*;
        let mut rng = Pcg32::new(9, 2);
        let (mut worst_q, mut worst_t) = (0.0f64, 0.0f64);
        for i in 0..20_000 {
            let x: [f64; 4] = std::array::from_fn(|k| {
                if i == 0 {
                    [0.0, 1e-12, 8.6, 8.8][k]
                } else {
                    8.8 * rng.next_f64()
                }
            });
            let a: [f64; 4] = std::array::from_fn(|k| {
                if i == 0 {
                    [0.0, 1.0, 0.5, 1e-9][k]
                } else {
                    rng.next_f64()
                }
            });
            let (mut q, mut t) = ([0.0; 4], [0.0; 4]);
            // SAFETY: AVX2 and FMA are available (checked above).
            unsafe {
                let (vx, va) = (_mm256_loadu_pd(x.as_ptr()), _mm256_loadu_pd(a.as_ptr()));
                _mm256_storeu_pd(q.as_mut_ptr(), simd::normal_tail::<1>([vx])[0]);
                _mm256_storeu_pd(t.as_mut_ptr(), simd::owens_t::<1>([vx], [va], 1.0)[0]);
            }
            for k in 0..4 {
                let qs = std_normal_sf(x[k]);
                worst_q = worst_q.max((q[k] - qs).abs() / qs);
                worst_t = worst_t.max((t[k] - owens_t(x[k], a[k])).abs());
            }
        }
        assert!(worst_q <= 1e-14, "Q: worst relative error {worst_q:e}");
        assert!(worst_t <= 1e-16, "T: worst absolute error {worst_t:e}");
    }

    /// The fast triangle mass (both kernels) against the scalar one on random triangles of
    /// every scale, far ones, ones through or at the origin and slivers: ≤ 1e-15 absolute
    /// and 1e-12 relative where the mass exceeds 1e-3.
    #[test]
    fn fast_triangle_mass_matches_scalar() {
        let mut rng = Pcg32::new(21, 4);
        let mut tris = Vec::new();
        for i in 0..60_000 {
            let scale = [0.05, 0.5, 1.5, 4.0, 12.0, 1e3][i % 6];
            let off = if i % 7 == 0 {
                DVec2::new(8.0 * rng.next_f64() - 4.0, 8.0 * rng.next_f64() - 4.0)
            } else {
                DVec2::ZERO
            };
            let mut v =
                || off + DVec2::new(2.0 * rng.next_f64() - 1.0, 2.0 * rng.next_f64() - 1.0) * scale;
            let t = [v(), v(), v()];
            tris.push(t);
            // Slivers, vertex at the origin, edge through the origin.
            tris.push([
                t[0],
                t[1],
                t[0] + (t[1] - t[0]) * 0.5 + (t[2] - t[0]) * 1e-9,
            ]);
            tris.push([DVec2::ZERO, t[1], t[2]]);
            tris.push([-t[1], t[1], t[2]]);
        }
        let (mut worst_abs, mut worst_rel) = (0.0f64, 0.0f64);
        for t in &tris {
            let p = bvn_triangle_probability(t[0], t[1], t[2]);
            for simd in [false, true] {
                let f = bvn_triangle_probability_with(t[0], t[1], t[2], simd);
                let d = (f - p).abs();
                worst_abs = worst_abs.max(d);
                if p > 1e-3 {
                    worst_rel = worst_rel.max(d / p);
                }
                assert!(d <= 1e-15, "{t:?} simd={simd}: {f:e} vs {p:e}");
            }
        }
        assert!(worst_rel <= 1e-12, "worst relative {worst_rel:e}");
        // Owen's T itself through one-edge wedges: the wedge (O, P, Q) beyond the line at
        // distance h between ap and aq is T(h, aq/h) − T(h, ap/h), for extreme h and a.
        for h in [1e-6, 0.01, 0.3, 1.0, 2.5, 5.0, 8.0, 8.5] {
            for (ap, aq) in [
                (-1e4, 1e4),
                (0.0, 1e-5),
                (-3.0, 0.2),
                (0.5 * h, 1e3 * h),
                (2.0, 40.0),
            ] {
                // Triangle (O, P, Q) with P, Q on the line y = −h: its mass is the wedge mass
                // minus the far part, i.e. atan-angle/2π − F; compare both paths.
                let (p, q) = (DVec2::new(ap, -h), DVec2::new(aq, -h));
                let s = bvn_triangle_probability(DVec2::ZERO, p, q);
                let f = bvn_triangle_probability_fast(DVec2::ZERO, p, q);
                assert!(
                    (s - f).abs() <= 1e-15,
                    "h={h} ap={ap} aq={aq}: {f:e} vs {s:e}"
                );
                let wedge = (q.y.atan2(q.x) - p.y.atan2(p.x)).abs() / TAU;
                let far = owens_t(h, aq / h) - owens_t(h, ap / h);
                // The vertex at the origin is nudged by 1e-13 (≤ 1.2e-13 change, see above).
                assert!(
                    (f - (wedge - far)).abs() <= 2e-13,
                    "h={h}: {f:e} vs {:e}",
                    wedge - far
                );
            }
        }
    }
}
