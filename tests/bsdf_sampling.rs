//! BRDF sampling (`Material::sample`, `pdf`, `albedo`, and the glint conductor's
//! lobe-by-lobe `sample_lobe`): chi-square goodness of fit of every sampler against its
//! `pdf`, weights equal to `f·cos/pdf`, the pdf's integral against the counted lost
//! samples, negative controls, and the directional albedo against Monte Carlo, quadrature
//! and a white furnace.

use glam::{DVec2, DVec3};
use glints::bsdf::{
    ComplexIor, Distribution, GlintConductor, HostUniforms, LightSpread, Lobe, Material, Metal,
    Microfacet, NdfLookup, Plastic, SmoothConductor,
};
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::{Addressing, Footprint, Method, MethodOptions, NormalMap, Texel};
use std::f64::consts::PI;
use std::sync::Arc;

/// Chi-square tests in this file (the Šidák correction's `m`).
const CHI2_TESTS: usize = 26;
/// Family-wise significance level.
const ALPHA: f64 = 1e-3;
/// Gauss–Legendre points per bin axis.
const GL: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

fn sidak_threshold() -> f64 {
    1.0 - (1.0 - ALPHA).powf(1.0 / CHI2_TESTS as f64)
}

fn dir(theta_deg: f64, phi_deg: f64) -> DVec3 {
    let (st, ct) = theta_deg.to_radians().sin_cos();
    let (sp, cp) = phi_deg.to_radians().sin_cos();
    DVec3::new(st * cp, st * sp, ct)
}

/// `ln Γ(x)`, Lanczos (g = 7, 9 terms), x > 0.
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The upper regularised incomplete gamma `Q(a, x)` (series / continued fraction).
fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let front = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * front
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        front * h
    }
}

/// The outcome of one goodness-of-fit run.
#[derive(Debug)]
struct Fit {
    p_value: f64,
    /// Fraction of lost samples.
    lost: f64,
    /// `∫ pdf dω` over the sphere by quadrature.
    pdf_integral: f64,
    /// Samples taken.
    n: usize,
}

/// Histograms `n` samples of `sample` in `rings × rings` bins of a polar frame around
/// `axis` (ring edges `θ = π (i/rings)²`, fine near the axis; as many sectors), integrates `pdf` over every
/// bin with 4×4 Gauss–Legendre points in `(θ, φ)` (8×8 times that where the horizon
/// crosses the bin), adds a bin for lost samples (expected
/// `n(1 − ∫pdf)`), pools bins with expected counts below 5, and returns Pearson's
/// chi-square p-value. A sample in a bin whose expected count is 0 gives p = 0.
fn chi2_fit(
    axis: DVec3,
    rings: usize,
    n: usize,
    mut sample: impl FnMut() -> Option<DVec3>,
    mut pdf: impl FnMut(DVec3) -> f64,
) -> Fit {
    let axis = axis.normalize();
    let t = if axis.x.abs() < 0.9 {
        DVec3::X
    } else {
        DVec3::Y
    };
    let b1 = axis.cross(t).normalize();
    let b2 = axis.cross(b1);
    let (sectors, bins_total) = (rings, rings * rings);
    let edge = |i: usize| PI * (i as f64 / rings as f64).powi(2);
    let mut observed = vec![0.0f64; bins_total + 1];
    for _ in 0..n {
        match sample() {
            Some(w) => {
                let ct = w.dot(axis).clamp(-1.0, 1.0);
                let theta = ct.acos();
                let phi = w.dot(b2).atan2(w.dot(b1)).rem_euclid(2.0 * PI);
                let ring = (((theta / PI).sqrt() * rings as f64) as usize).min(rings - 1);
                let sector = ((phi / (2.0 * PI) * sectors as f64) as usize).min(sectors - 1);
                observed[ring * sectors + sector] += 1.0;
            }
            None => observed[bins_total] += 1.0,
        }
    }
    let mut expected = vec![0.0f64; bins_total + 1];
    let mut integral = 0.0;
    for ring in 0..rings {
        let (t0, t1) = (edge(ring), edge(ring + 1));
        for sector in 0..sectors {
            let (p0, p1) = (
                2.0 * PI * sector as f64 / sectors as f64,
                2.0 * PI * (sector + 1) as f64 / sectors as f64,
            );
            let at = |theta: f64, phi: f64| {
                let (st, ct) = theta.sin_cos();
                axis * ct + (b1 * phi.cos() + b2 * phi.sin()) * st
            };
            // A bin the horizon crosses (where pdf jumps to 0) is split 8×8.
            let (mut above, mut below) = (false, false);
            for a in 0..=4 {
                for b in 0..=4 {
                    let z = at(
                        t0 + (t1 - t0) * a as f64 / 4.0,
                        p0 + (p1 - p0) * b as f64 / 4.0,
                    )
                    .z;
                    above |= z > 0.0;
                    below |= z <= 0.0;
                }
            }
            let split = if above && below { 8 } else { 1 };
            let (dt, dp) = ((t1 - t0) / split as f64, (p1 - p0) / split as f64);
            let mut mass = 0.0;
            for a in 0..split {
                for b in 0..split {
                    let (ta, pb) = (t0 + a as f64 * dt, p0 + b as f64 * dp);
                    let mut sum = 0.0;
                    for (xa, wa) in GL {
                        let theta = ta + 0.5 * dt * (1.0 + xa);
                        for (xb, wb) in GL {
                            let phi = pb + 0.5 * dp * (1.0 + xb);
                            sum += wa * wb * pdf(at(theta, phi)) * theta.sin();
                        }
                    }
                    mass += sum * 0.25 * dt * dp;
                }
            }
            integral += mass;
            expected[ring * sectors + sector] = mass * n as f64;
        }
    }
    expected[bins_total] = (n as f64 * (1.0 - integral)).max(0.0);
    let (mut chi2, mut bins) = (0.0, 0usize);
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    let mut impossible = false;
    for (o, e) in observed.iter().zip(&expected) {
        if *e <= 0.0 {
            impossible |= *o > 0.0;
        } else if *e < 5.0 {
            pool_o += o;
            pool_e += e;
        } else {
            chi2 += (o - e).powi(2) / e;
            bins += 1;
        }
    }
    if pool_e > 0.0 {
        chi2 += (pool_o - pool_e).powi(2) / pool_e;
        bins += 1;
    }
    let p_value = if impossible || bins < 2 {
        0.0
    } else {
        gamma_q(0.5 * (bins - 1) as f64, 0.5 * chi2)
    };
    Fit {
        p_value,
        lost: observed[bins_total] / n as f64,
        pdf_integral: integral,
        n,
    }
}

/// The mean sampled direction (a separate stream), for the histogram's axis.
fn mean_direction(material: &Material, wo: DVec3, lookup: Option<&NdfLookup>) -> DVec3 {
    let mut rng = Pcg32::new(99, 7);
    let (mut sum, mut q) = (DVec3::ZERO, 0);
    for _ in 0..2000 {
        if let Some(s) = material.sample(wo, lookup, &mut rng, &mut q) {
            sum += s.wi;
        }
    }
    if sum.length() > 0.0 {
        sum.normalize()
    } else {
        DVec3::Z
    }
}

/// Runs the goodness-of-fit test of `material.sample` against `material.pdf` with `n`
/// samples in `rings²` bins, and on the first `checks` samples checks `weight = f·cos/pdf` (1e-9 relative) and
/// `sample.pdf = pdf(wi)`; then the pdf's integral against the lost fraction (4 binomial
/// standard errors + 2e-3 quadrature) and the albedo against the mean weight (4 standard
/// errors + 2e-3). Returns the fit.
fn check_material(
    name: &str,
    material: &Material,
    wo: DVec3,
    lookup: Option<&NdfLookup>,
    size: TestSize,
) -> Fit {
    let TestSize { n, rings, checks } = size;
    let axis = mean_direction(material, wo, lookup);
    let mut rng = Pcg32::new(2024, 1);
    let (mut q, mut q_check, mut q_pdf) = (0u64, 0u64, 0u64);
    let mut checked = 0;
    let (mut sum_w, mut sum_w2) = (DVec3::ZERO, DVec3::ZERO);
    let fit = chi2_fit(
        axis,
        rings,
        n,
        || {
            let s = material.sample(wo, lookup, &mut rng, &mut q)?;
            assert!(s.wi.z > 0.0 && s.pdf > 0.0 && (s.wi.length() - 1.0).abs() < 1e-12);
            sum_w += s.weight;
            sum_w2 += s.weight * s.weight;
            if checked < checks {
                checked += 1;
                let f = material.eval(wo, s.wi, lookup, LightSpread::default(), &mut q_check);
                let pdf = material.pdf(wo, s.wi, lookup, &mut q_check);
                assert!(
                    (s.pdf - pdf).abs() <= 1e-12 * pdf,
                    "{name}: sample pdf {} vs pdf() {pdf}",
                    s.pdf
                );
                let expect = f * s.wi.z / pdf;
                let err = (s.weight - expect).abs().max_element();
                assert!(
                    err <= 1e-9 * expect.max_element().max(1e-300),
                    "{name}: weight {} vs f·cos/pdf {expect}",
                    s.weight
                );
            }
            Some(s.wi)
        },
        |wi| material.pdf(wo, wi, lookup, &mut q_pdf),
    );
    let threshold = sidak_threshold();
    println!("{name}: {fit:?} (threshold {threshold:.2e})");
    assert!(
        fit.p_value > threshold,
        "{name}: chi-square rejects the sampler, {fit:?}"
    );
    let kept = 1.0 - fit.lost;
    let se = (kept * (1.0 - kept) / n as f64).sqrt();
    assert!(
        (fit.pdf_integral - kept).abs() < 4.0 * se + 2e-3,
        "{name}: ∫pdf = {} but {kept} of the samples were kept",
        fit.pdf_integral
    );
    let mean = sum_w / n as f64;
    let var = sum_w2 / n as f64 - mean * mean;
    let albedo = material.albedo(wo, lookup);
    for c in 0..3 {
        let tol = 4.0 * (var[c].max(0.0) / n as f64).sqrt() + 2e-3;
        assert!(
            (albedo[c] - mean[c]).abs() < tol,
            "{name}: albedo {albedo} vs mean weight {mean} (channel {c}, tol {tol})"
        );
    }
    fit
}

/// Samples, histogram rings (and sectors) and per-sample weight checks of one test. The
/// exact P-NDF costs milliseconds per query for footprints of a few texels, and `sample`,
/// `pdf` and the bin integrals each query it, so those tests are smaller.
#[derive(Clone, Copy)]
struct TestSize {
    n: usize,
    rings: usize,
    checks: usize,
}

/// For closed-form pdfs and cheap P-NDF queries.
const LARGE: TestSize = TestSize {
    n: 100_000,
    rings: 32,
    checks: 2000,
};
/// For P-NDF queries of tens of microseconds (footprints below a texel).
const MEDIUM: TestSize = TestSize {
    n: 30_000,
    rings: 24,
    checks: 500,
};
/// For footprints of a few texels (milliseconds per query).
const SMALL: TestSize = TestSize {
    n: 6000,
    rings: 14,
    checks: 100,
};

/// A gold glint conductor over `map`, exact method, subdivision `subdiv`.
fn glint_k(map: NormalMap, sigma_r: f64, subdiv: u32) -> GlintConductor {
    let mut options = MethodOptions::default();
    options.config.subdiv = subdiv;
    GlintConductor::new(
        Metal::Gold.ior(),
        Arc::new(map),
        sigma_r,
        Method::Exact,
        &options,
    )
    .unwrap()
}

/// [`glint_k`] at the default subdivision.
fn glint(map: NormalMap, sigma_r: f64) -> GlintConductor {
    glint_k(map, sigma_r, MethodOptions::default().config.subdiv)
}

fn flat_map(n: [f32; 2]) -> NormalMap {
    NormalMap::from_texels(8, 8, vec![Texel::Valid(n); 64], Addressing::Wrap).unwrap()
}

/// Exact P-NDF sampling matches its pdf on a flat map (D = G_r in closed form) and on
/// procedural maps with a tiny, a wide and an anisotropic rotated footprint, for σr = 0.01,
/// 0.05, 0.2 and views down to 82° from the normal.
#[test]
fn glint_pndf_sampler_fits_its_pdf() {
    let flat = glint_k(flat_map([0.1, -0.05]), 0.05, 1);
    let fp = Footprint::isotropic(DVec2::new(3.0, 4.0), 0.5).unwrap();
    check_material(
        "flat σr=0.05 θo=30°",
        &Material::Glint(flat.clone()),
        dir(30.0, 20.0),
        Some(&NdfLookup::Pndf(fp)),
        MEDIUM,
    );
    // On the flat map D is the roughness Gaussian: the pdf is its closed form.
    let mut q = 0;
    let wo = dir(30.0, 20.0);
    for wi in [dir(25.0, 200.0), dir(35.0, 190.0), dir(28.0, 205.0)] {
        let h = (wo + wi).normalize();
        let d =
            glints::bsdf::roughness_gaussian(DVec2::new(h.x, h.y) - DVec2::new(0.1, -0.05), 0.05);
        let pdf = Material::Glint(flat.clone()).pdf(wo, wi, Some(&NdfLookup::Pndf(fp)), &mut q);
        let expect = d * h.z / (4.0 * wo.dot(h));
        assert!((pdf - expect).abs() < 1e-6 * expect, "{pdf} vs {expect}");
    }

    let bumps = glint(generate(SurfaceKind::Bumps, 32, 32, 1), 0.01);
    let tiny = Footprint::isotropic(DVec2::new(10.3, 7.8), 0.4).unwrap();
    check_material(
        "bumps σ=0.4 σr=0.01 θo=20°",
        &Material::Glint(bumps),
        dir(20.0, 100.0),
        Some(&NdfLookup::Pndf(tiny)),
        MEDIUM,
    );

    let bumps = glint_k(generate(SurfaceKind::Bumps, 32, 32, 2), 0.05, 1);
    let wide = Footprint::isotropic(DVec2::new(5.0, 20.0), 4.0).unwrap();
    let fit = check_material(
        "bumps σ=4 σr=0.05 θo=82°",
        &Material::Glint(bumps),
        dir(82.0, 0.0),
        Some(&NdfLookup::Pndf(wide)),
        SMALL,
    );
    assert!(
        fit.lost > 0.05,
        "grazing view loses samples below the horizon: {fit:?}"
    );

    let mut scratches = glint_k(generate(SurfaceKind::Scratches, 32, 32, 3), 0.2, 1);
    scratches.base = DVec3::new(0.3, 0.2, 0.1);
    let aniso = Footprint::rotated(DVec2::new(30.0, 2.0), 6.0, 1.0, 30.0).unwrap();
    let material = Material::Glint(scratches);
    let fit = check_material(
        "scratches 6×1@30° σr=0.2 θo=60° + base",
        &material,
        dir(60.0, 250.0),
        Some(&NdfLookup::Pndf(aniso)),
        SMALL,
    );
    assert!(fit.n > 0);
}

/// `GlintConductor::sample_lobe` (no P-NDF query) draws the direction `Material::sample`
/// draws from the same uniforms, and weighs the chosen lobe alone: the specular lobe
/// `f_spec cos θi / (p · pdf_spec)` (`f_spec` and `pdf_spec` from one exact `D`), the base
/// `base / (1 − p)`, to 1e-9. Its mean weight is the albedo (4 standard errors + 2e-3), at
/// a view near the normal and a grazing one; negative control: the weights without the
/// lobe probability `1/P(lobe)` miss it.
#[test]
fn glint_lobe_sampler_draws_the_same_directions_and_weighs_each_lobe_alone() {
    let mut g = glint_k(generate(SurfaceKind::Scratches, 32, 32, 3), 0.05, 1);
    g.base = DVec3::new(0.3, 0.2, 0.1);
    let material = Material::Glint(g.clone());
    let lookup =
        NdfLookup::Pndf(Footprint::rotated(DVec2::new(30.0, 2.0), 3.0, 1.0, 30.0).unwrap());
    let mut rng = Pcg32::new(31, 4);
    for wo in [dir(20.0, 40.0), dir(75.0, 250.0)] {
        let p = g.specular_probability(wo);
        assert!(p > 0.5 && p < 0.95, "{p}");
        let (mut lobes, mut q) = ([0usize; 2], 0u64);
        for _ in 0..300 {
            let u: [f64; 5] = std::array::from_fn(|_| rng.next_f64());
            let a = g.sample_lobe(wo, &lookup, None, &mut HostUniforms::new(u));
            let b = material.sample(wo, Some(&lookup), &mut HostUniforms::new(u), &mut q);
            let Some(a) = a else {
                assert!(b.is_none());
                continue;
            };
            if let Some(b) = b {
                assert_eq!((a.wi, a.lobe), (b.wi, b.lobe));
            }
            let expect = match a.lobe {
                Lobe::Specular => {
                    let light = glints::bsdf::LightSpread::default();
                    let (f, pdf) = g
                        .specular_eval_and_pdf(wo, a.wi, &lookup, light, &mut q)
                        .unwrap();
                    if pdf == 0.0 {
                        continue; // beyond the evaluator's truncation: Material::sample loses it
                    }
                    f * a.wi.z / (p * pdf)
                }
                Lobe::Diffuse => g.base / PI * a.wi.z / ((1.0 - p) * a.wi.z / PI),
            };
            lobes[a.lobe as usize] += 1;
            let err = (a.weight - expect).abs().max_element();
            assert!(err <= 1e-9 * expect.max_element(), "{a:?} vs {expect}");
        }
        assert!(lobes[0] > 100 && lobes[1] > 10, "{lobes:?}");
        // The mean weight is the albedo; without 1/P(lobe) it is not.
        let n = 200_000;
        let (mut sum, mut sum2, mut unscaled) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
        for _ in 0..n {
            if let Some(s) = g.sample_lobe(wo, &lookup, None, &mut rng) {
                sum += s.weight;
                sum2 += s.weight * s.weight;
                unscaled += s.weight * if s.lobe == Lobe::Specular { p } else { 1.0 - p };
            }
        }
        let mean = sum / n as f64;
        let se = ((sum2 / n as f64 - mean * mean) / n as f64)
            .max(DVec3::ZERO)
            .powf(0.5);
        let albedo = material.albedo(wo, Some(&lookup));
        println!(
            "θo {:.0}°: mean weight {mean} ± {se}, albedo {albedo}",
            wo.z.acos().to_degrees()
        );
        for c in 0..3 {
            assert!(
                (mean[c] - albedo[c]).abs() < 4.0 * se[c] + 2e-3,
                "channel {c}"
            );
            let off = (unscaled[c] / n as f64 - albedo[c]).abs();
            assert!(off > 10.0 * se[c] + 2e-3, "control, channel {c}: {off}");
        }
    }
}

/// ⊥ texels and clamp addressing: samples landing on ⊥ are lost, in the proportion the
/// pdf's missing mass says, and a footprint beyond the map's edge sees the clamped edge.
#[test]
fn glint_sampler_loses_invalid_texels_and_clamps() {
    let base = generate(SurfaceKind::Flakes, 16, 16, 4);
    let mut texels: Vec<Texel> = base.texels().collect::<Vec<_>>();
    for j in 4..8 {
        for i in 4..9 {
            texels[j * 16 + i] = Texel::Invalid;
        }
    }
    let map = NormalMap::from_texels(16, 16, texels, Addressing::Clamp).unwrap();
    let g = glint_k(map.clone(), 0.05, 1);
    let fp = Footprint::isotropic(DVec2::new(6.0, 6.0), 2.5).unwrap();
    let fit = check_material(
        "flakes with ⊥, clamp, σ=2.5",
        &Material::Glint(g.clone()),
        dir(45.0, 30.0),
        Some(&NdfLookup::Pndf(fp)),
        SMALL,
    );
    assert!(fit.lost > 0.2, "the ⊥ block eats a good share: {fit:?}");
    // Far past the left edge, clamp repeats column 0: the same lobe as at the edge.
    let edge = Footprint::isotropic(DVec2::new(-40.0, 12.3), 0.3).unwrap();
    check_material(
        "flakes clamp, beyond the edge",
        &Material::Glint(glint(map, 0.05)),
        dir(40.0, 0.0),
        Some(&NdfLookup::Pndf(edge)),
        MEDIUM,
    );
}

/// The brute-force reference lookup samples the roughness Gaussian around its normal; ⊥
/// reflects nothing.
#[test]
fn glint_point_normal_sampler_fits_its_pdf() {
    let g = glint(generate(SurfaceKind::Bumps, 16, 16, 5), 0.2);
    let material = Material::Glint(g);
    for (name, wo) in [
        ("point σr=0.2 θo=85°", dir(85.0, 60.0)),
        ("point σr=0.2 θo=10°", dir(10.0, 60.0)),
    ] {
        check_material(
            name,
            &material,
            wo,
            Some(&NdfLookup::PointNormal(Some(DVec2::new(0.15, -0.1)))),
            LARGE,
        );
    }
    let mut rng = Pcg32::new(1, 1);
    let mut q = 0;
    let none = NdfLookup::PointNormal(None);
    assert!(material
        .sample(dir(20.0, 0.0), Some(&none), &mut rng, &mut q)
        .is_none());
    assert_eq!(
        material.pdf(dir(20.0, 0.0), dir(20.0, 180.0), Some(&none), &mut q),
        0.0
    );
    assert_eq!(material.albedo(dir(20.0, 0.0), Some(&none)), DVec3::ZERO);
    assert_eq!(q, 0, "the point lookup makes no P-NDF query");
}

/// Visible-normal sampling of Beckmann and GGX matches `G1 D / (4 wo.z)` from normal
/// incidence to 85°, for a sharp and a rough lobe; with a base the mixture fits too.
#[test]
fn smooth_sampler_fits_its_pdf() {
    for distribution in [Distribution::Beckmann, Distribution::Ggx] {
        for alpha in [0.05, 0.5] {
            for theta in [0.0, 60.0, 85.0] {
                let material = Material::Smooth(SmoothConductor {
                    ior: Metal::Copper.ior(),
                    microfacet: Microfacet {
                        distribution,
                        alpha,
                    },
                    base: DVec3::ZERO,
                });
                check_material(
                    &format!("{distribution} α={alpha} θo={theta}"),
                    &material,
                    dir(theta, 35.0),
                    None,
                    LARGE,
                );
            }
        }
    }
    let material = Material::Smooth(SmoothConductor {
        ior: Metal::Aluminium.ior(),
        microfacet: Microfacet {
            distribution: Distribution::Ggx,
            alpha: 0.2,
        },
        base: DVec3::new(0.5, 0.4, 0.3),
    });
    check_material("ggx α=0.2 + base", &material, dir(50.0, 0.0), None, LARGE);
}

/// The plastic coating: visible normals of its lobe or the cosine-weighted base, with
/// Mitsuba's lobe weights, fit the mixture pdf (Beckmann α = 0.3 near the normal and at
/// 75°, GGX α = 0.1 nonlinear); weights are `f·cos/pdf` and the albedo (the base's through
/// the coating's tables, the lobe's by Halton points) is their mean.
#[test]
fn plastic_sampler_fits_its_pdf() {
    let beckmann = Plastic::rough(
        1.5,
        Microfacet {
            distribution: Distribution::Beckmann,
            alpha: 0.3,
        },
        DVec3::new(0.6, 0.4, 0.2),
        false,
    )
    .unwrap();
    let ggx = Plastic::rough(
        1.6,
        Microfacet {
            distribution: Distribution::Ggx,
            alpha: 0.1,
        },
        DVec3::new(0.8, 0.4, 0.1),
        true,
    )
    .unwrap();
    for (name, plastic, theta) in [
        ("plastic beckmann θo=20", &beckmann, 20.0),
        ("plastic beckmann θo=75", &beckmann, 75.0),
        ("plastic ggx nonlinear θo=50", &ggx, 50.0),
    ] {
        let material = Material::Plastic(plastic.clone());
        check_material(name, &material, dir(theta, 15.0), None, LARGE);
    }
}

/// Lambert: cosine sampling fits, every weight is the albedo exactly, `albedo` is exact.
#[test]
fn diffuse_sampler_is_cosine_weighted_and_exact() {
    let albedo = DVec3::new(0.8, 0.5, 0.2);
    let material = Material::Diffuse(albedo);
    let wo = dir(70.0, 10.0);
    check_material("lambert", &material, wo, None, LARGE);
    let mut rng = Pcg32::new(3, 3);
    let mut q = 0;
    for _ in 0..1000 {
        let s = material.sample(wo, None, &mut rng, &mut q).unwrap();
        assert_eq!(s.lobe, Lobe::Diffuse);
        assert!((s.weight - albedo).abs().max_element() < 1e-12);
        assert!((s.pdf - s.wi.z / PI).abs() < 1e-15);
    }
    assert_eq!(material.albedo(wo, None), albedo);
    assert!(material
        .sample(dir(95.0, 0.0), None, &mut rng, &mut q)
        .is_none());
    assert_eq!(material.pdf(wo, dir(100.0, 0.0), None, &mut q), 0.0);
}

/// Negative controls: the chi-square test rejects a pdf missing the `cosθh` factor (the
/// often-quoted `D/(4|wo·h|)`) and a sampler drawing with a 30 % wider roughness.
#[test]
fn chi_square_rejects_wrong_pdf_and_wrong_sampler() {
    let g = glint(generate(SurfaceKind::Bumps, 32, 32, 6), 0.05);
    let material = Material::Glint(g.clone());
    let fp = Footprint::isotropic(DVec2::new(12.0, 9.0), 0.4).unwrap();
    let lookup = NdfLookup::Pndf(fp);
    let wo = dir(50.0, 0.0);
    let axis = mean_direction(&material, wo, Some(&lookup));
    let mut rng = Pcg32::new(5, 5);
    let mut q = 0u64;
    let mut q2 = 0u64;
    let wrong_pdf = chi2_fit(
        axis,
        24,
        20_000,
        || {
            material
                .sample(wo, Some(&lookup), &mut rng, &mut q)
                .map(|s| s.wi)
        },
        |wi| {
            let h = (wo + wi).normalize();
            material.pdf(wo, wi, Some(&lookup), &mut q2) / h.z.max(1e-300)
        },
    );
    assert!(wrong_pdf.p_value < 1e-12, "{wrong_pdf:?}");
    let mut wider = g.clone();
    wider.sigma_r = 0.065;
    let wider = Material::Glint(wider);
    let wrong_sampler = chi2_fit(
        axis,
        24,
        20_000,
        || {
            wider
                .sample(wo, Some(&lookup), &mut rng, &mut q)
                .map(|s| s.wi)
        },
        |wi| material.pdf(wo, wi, Some(&lookup), &mut q2),
    );
    assert!(wrong_sampler.p_value < 1e-12, "{wrong_sampler:?}");
    // The same harness accepts the right pair (the positive control of these two).
    let right = chi2_fit(
        axis,
        24,
        20_000,
        || {
            material
                .sample(wo, Some(&lookup), &mut rng, &mut q)
                .map(|s| s.wi)
        },
        |wi| material.pdf(wo, wi, Some(&lookup), &mut q2),
    );
    assert!(right.p_value > sidak_threshold(), "{right:?}");
}

/// `∫ g(w) dω` over the upper hemisphere by the midpoint rule in a polar frame around
/// `axis`, polar angle `θ = π u²`, terms below the horizon dropped.
fn hemisphere_integral(axis: DVec3, n: usize, mut g: impl FnMut(DVec3) -> f64) -> f64 {
    let t = if axis.x.abs() < 0.9 {
        DVec3::X
    } else {
        DVec3::Y
    };
    let b1 = axis.cross(t).normalize();
    let b2 = axis.cross(b1);
    let mut sum = 0.0;
    for i in 0..n {
        let u = (i as f64 + 0.5) / n as f64;
        let theta = PI * u * u;
        let dtheta = 2.0 * PI * u / n as f64;
        let (st, ct) = theta.sin_cos();
        for j in 0..2 * n {
            let phi = PI * (j as f64 + 0.5) / n as f64;
            let w = axis * ct + (b1 * phi.cos() + b2 * phi.sin()) * st;
            if w.z > 0.0 {
                sum += g(w) * st * dtheta * (PI / n as f64);
            }
        }
    }
    sum
}

/// The smooth conductor's albedo equals `∫ f cos dω` by brute-force quadrature (2e-3), and a
/// perfect reflector (F = 1) at α = 0.05, where shadowing and horizon loss are below 1 %,
/// has albedo 1 within 1 %.
#[test]
fn smooth_albedo_matches_quadrature_and_white_furnace() {
    for distribution in [Distribution::Beckmann, Distribution::Ggx] {
        for (alpha, theta) in [(0.05, 30.0), (0.3, 60.0), (0.8, 80.0), (0.3, 0.0)] {
            let material = Material::Smooth(SmoothConductor {
                ior: Metal::Silver.ior(),
                microfacet: Microfacet {
                    distribution,
                    alpha,
                },
                base: DVec3::splat(0.1),
            });
            let wo = dir(theta, 40.0);
            let axis = DVec3::new(-wo.x, -wo.y, wo.z);
            let mut q = 0;
            let quad = hemisphere_integral(axis, 1200, |wi| {
                material
                    .eval(wo, wi, None, LightSpread::default(), &mut q)
                    .y
                    * wi.z
            });
            let albedo = material.albedo(wo, None);
            println!(
                "{distribution} α={alpha} θo={theta}: albedo {} quadrature {quad}",
                albedo.y
            );
            assert!(
                (albedo.y - quad).abs() < 2e-3,
                "{distribution} α={alpha} θo={theta}: {albedo} vs {quad}"
            );
        }
        for theta in [0.0, 30.0, 60.0] {
            let perfect = Material::Smooth(SmoothConductor {
                ior: ComplexIor::PERFECT,
                microfacet: Microfacet {
                    distribution,
                    alpha: 0.05,
                },
                base: DVec3::ZERO,
            });
            let a = perfect.albedo(dir(theta, 0.0), None);
            assert!(
                a.min_element() > 0.99 && a.max_element() <= 1.0 + 1e-9,
                "{distribution} θo={theta}: {a}"
            );
        }
    }
}

/// The glint albedo: a perfect reflector without shadowing on a flat map is 1 within 1 %,
/// and equals a brute-force quadrature over the half-vector disk (2e-3).
#[test]
fn glint_albedo_white_furnace_and_quadrature() {
    let mut g = glint(flat_map([0.0, 0.0]), 0.01);
    g.ior = ComplexIor::PERFECT;
    g.shadowing = None;
    let material = Material::Glint(g);
    let fp = Footprint::isotropic(DVec2::new(1.0, 2.0), 1.0).unwrap();
    for theta in [0.0, 30.0, 70.0] {
        for lookup in [
            NdfLookup::Pndf(fp),
            NdfLookup::PointNormal(Some(DVec2::ZERO)),
        ] {
            let a = material.albedo(dir(theta, 0.0), Some(&lookup));
            assert!(
                (a - DVec3::ONE).abs().max_element() < 1e-2,
                "θo={theta}: {a}"
            );
        }
    }
    // A tilted flat map with Smith shadowing and gold, grazing: the sample weight
    // `F G (wo·h) / (wo.z cosθh)` integrated against D = G_r(s − n0) on a fine disk grid.
    let n0 = DVec2::new(0.2, 0.1);
    let g = glint(flat_map([0.2, 0.1]), 0.08);
    let material = Material::Glint(g.clone());
    let wo = dir(75.0, 200.0);
    let (m, half) = (600, 6.0 * 0.08);
    let step = 2.0 * half / m as f64;
    let mut quad = DVec3::ZERO;
    for i in 0..m {
        for j in 0..m {
            let s = n0
                + DVec2::new(
                    -half + (i as f64 + 0.5) * step,
                    -half + (j as f64 + 0.5) * step,
                );
            let r2 = s.length_squared();
            if r2 >= 1.0 {
                continue;
            }
            let h = DVec3::new(s.x, s.y, (1.0 - r2).sqrt());
            let c = wo.dot(h);
            let wi = h * (2.0 * c) - wo;
            if c <= 0.0 || wi.z <= 0.0 {
                continue;
            }
            let shadow = g.shadowing.unwrap().g(wi, wo, h);
            let d = glints::bsdf::roughness_gaussian(s - n0, 0.08);
            quad += g.ior.fresnel(c) * (shadow * c / (wo.z * h.z) * d * step * step);
        }
    }
    let fp = Footprint::isotropic(DVec2::new(1.0, 2.0), 3.0).unwrap();
    let a = material.albedo(wo, Some(&NdfLookup::Pndf(fp)));
    println!("tilted flat glint: albedo {a} quadrature {quad}");
    assert!((a - quad).abs().max_element() < 2e-3, "{a} vs {quad}");
}

/// Runs `f` with the x86 flush-to-zero and denormals-are-zero flags set, as Embree leaves
/// them on threads that build or trace, then restores the caller's flags.
#[cfg(target_arch = "x86_64")]
fn with_flush_to_zero<T>(f: impl FnOnce() -> T) -> T {
    #[allow(deprecated)]
    use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
    // SAFETY: MXCSR bits 15 (FTZ) and 6 (DAZ) only change how denormals round.
    #[allow(deprecated)]
    let saved = unsafe { _mm_getcsr() };
    #[allow(deprecated)]
    unsafe {
        _mm_setcsr(saved | (1 << 15) | (1 << 6))
    };
    let out = f();
    #[allow(deprecated)]
    unsafe {
        _mm_setcsr(saved)
    };
    out
}

/// Found by fuzz/capi_sequence (only after a render had set FTZ/DAZ on the thread): at a view
/// 1e-308 above the horizon the glint albedo's weight `wo·h / (wo.z h.z)` divided by a
/// product that flushed to 0, and `G = 0` times that Inf was NaN. The albedo, sample and pdf
/// stay finite and ≥ 0 at such views, with and without flushing.
#[cfg(target_arch = "x86_64")]
#[test]
fn grazing_views_give_finite_albedo_even_with_denormals_flushed() {
    let glint_material = Material::Glint(glint(generate(SurfaceKind::Bumps, 8, 8, 3), 0.05));
    let pndf = NdfLookup::Pndf(Footprint::isotropic(DVec2::new(3.0, 5.0), 1.5).unwrap());
    let smooth = |distribution| {
        Material::Smooth(SmoothConductor {
            ior: Metal::Silver.ior(),
            microfacet: Microfacet {
                distribution,
                alpha: 0.3,
            },
            base: DVec3::ZERO,
        })
    };
    for (material, lookup, wo) in [
        (glint_material, Some(pndf)),
        (smooth(Distribution::Beckmann), None),
        (smooth(Distribution::Ggx), None),
    ]
    .into_iter()
    .flat_map(|(m, l)| {
        [
            DVec3::new(3.9e-308, 1.0, 3.16e-308),
            DVec3::new(0.0, 1.0, 1e-300),
            DVec3::new(1.0, 0.0, 2.5e-308),
            DVec3::new(0.6, 0.8, 1e-12),
        ]
        .map(|wo| (m.clone(), l, wo))
    }) {
        let lookup = lookup.as_ref();
        let wo = wo.normalize();
        for flushed in [false, true] {
            let run = || {
                let a = material.albedo(wo, lookup);
                let mut rng = Pcg32::new(1, 2);
                let mut queries = 0;
                let mut samples_ok = true;
                for _ in 0..64 {
                    if let Some(s) = material.sample(wo, lookup, &mut rng, &mut queries) {
                        samples_ok &= s.weight.is_finite() && s.weight.min_element() >= 0.0;
                        let p = material.pdf(wo, s.wi, lookup, &mut queries);
                        samples_ok &= p.is_finite() && p >= 0.0;
                    }
                }
                (a, samples_ok)
            };
            let (a, samples_ok) = if flushed {
                with_flush_to_zero(run)
            } else {
                run()
            };
            assert!(
                a.is_finite() && a.min_element() >= 0.0 && a.max_element() <= 1.0 + 1e-9,
                "wo {wo:?}, flushed {flushed}: albedo {a:?}"
            );
            assert!(samples_ok, "wo {wo:?}, flushed {flushed}");
        }
    }
}
