//! The peers' methods: `yan16` against `exact` (itself checked against the Monte
//! Carlo reference in ndf_exact.rs), `wu25`'s manifold density against the binned histogram
//! of `n(x)`, `x ~ G_p`, and the failure cases measured.
//!
//! Error metrics per footprint: `max |ΔD| / max D` over its points (the bench's), and the mean
//! of `|ΔD| / D` over the brighter half of the points.

use glam::DVec2;
use glints::ndf::method::{self, Method, MethodOptions};
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::{
    Addressing, ExactEvaluator, Footprint, NormalMap, PndfConfig, PndfEvaluator, PndfQuery, Texel,
    Wu25Evaluator, Yan16Evaluator,
};
use rayon::prelude::*;
use std::sync::Arc;

fn map(kind: SurfaceKind, size: usize, seed: u64) -> Arc<NormalMap> {
    Arc::new(generate(kind, size, size, seed))
}

/// 16 half vectors on the footprint's own normals (jittered by σr) and a 3×3 grid around
/// their mean.
fn points(exact: &ExactEvaluator, fp: &Footprint, sigma_r: f64, seed: u64) -> Vec<DVec2> {
    let mut rng = Pcg32::new(seed, 3);
    let sd = fp.box_half_extent(1.0);
    let mut out = Vec::new();
    let mut mean = DVec2::ZERO;
    for _ in 0..16 {
        let (z1, z2) = rng.normal_pair();
        let n = exact
            .mesh()
            .normal_at(fp.center() + DVec2::new(z1, z2) * sd)
            .unwrap_or(DVec2::ZERO);
        let (j1, j2) = rng.normal_pair();
        out.push(n + DVec2::new(j1, j2) * sigma_r);
        mean += n / 16.0;
    }
    for j in -1..=1 {
        for i in -1..=1 {
            out.push(mean + DVec2::new(i as f64, j as f64) * 3.0 * sigma_r);
        }
    }
    out
}

fn eval_all(ev: &dyn PndfEvaluator, fp: &Footprint, sigma_r: f64, pts: &[DVec2]) -> Vec<f64> {
    pts.par_iter()
        .map(|&s| {
            ev.eval(&PndfQuery {
                footprint: *fp,
                sigma_r,
                s,
            })
        })
        .collect()
}

/// `(max |a − b| / max b, mean over the brighter half of b of |a − b| / b)`.
fn errors(a: &[f64], b: &[f64]) -> (f64, f64) {
    let peak = b.iter().cloned().fold(0.0, f64::max);
    let dev = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let mut sorted: Vec<f64> = b.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let bright: Vec<f64> = a
        .iter()
        .zip(b)
        .filter(|(_, y)| **y >= median && **y > 0.0)
        .map(|(x, y)| (x - y).abs() / y)
        .collect();
    (
        dev / peak.max(1e-300),
        bright.iter().sum::<f64>() / bright.len().max(1) as f64,
    )
}

const KINDS: [SurfaceKind; 3] = [
    SurfaceKind::Bumps,
    SurfaceKind::Scratches,
    SurfaceKind::Flakes,
];

/// yan16 against exact on three maps, σ = 1, 4, 16 texels, σr = 0.02, 0.05: the worst
/// footprint's `max |ΔD| / max D` under 0.12, the mean bright-half relative error under 0.06
/// (the elements' bicubic-linearisation and the ±3σ box; the partition of unity's ripple
/// averages out at σ ≥ 1). Negative control: elements of another map are far off.
#[test]
fn yan16_matches_exact_on_procedural_maps() {
    let mut worst = (0.0f64, 0.0f64);
    let mut control = f64::INFINITY;
    for (k, kind) in KINDS.into_iter().enumerate() {
        let m = map(kind, 64, 5);
        let exact = ExactEvaluator::new(m.clone(), PndfConfig::default()).unwrap();
        let yan = Yan16Evaluator::new(m.clone(), 4).unwrap();
        let other = Yan16Evaluator::new(map(kind, 64, 6), 4).unwrap();
        for (i, sigma) in [1.0, 4.0, 16.0].into_iter().enumerate() {
            for sigma_r in [0.02, 0.05] {
                let c = DVec2::new(13.3 + 9.1 * i as f64, 40.7 - 5.3 * k as f64);
                let fp = Footprint::rotated(c, sigma, 0.6 * sigma, 30.0).unwrap();
                let pts = points(&exact, &fp, sigma_r, 7 + i as u64);
                let want = eval_all(&exact, &fp, sigma_r, &pts);
                let got = eval_all(&yan, &fp, sigma_r, &pts);
                let (peak_err, bright_err) = errors(&got, &want);
                eprintln!("yan16 {kind} σ={sigma} σr={sigma_r}: {peak_err:.4} {bright_err:.4}");
                worst = (worst.0.max(peak_err), worst.1.max(bright_err));
                if sigma == 1.0 {
                    let wrong = eval_all(&other, &fp, sigma_r, &pts);
                    control = control.min(errors(&wrong, &want).0);
                }
            }
        }
        assert_eq!(yan.capped_queries(), 0);
    }
    eprintln!("yan16 worst {worst:?}, control {control:.3}");
    assert!(worst.0 < 0.12 && worst.1 < 0.06, "{worst:?}");
    assert!(control > 0.3, "negative control {control}");
}

/// A constant map: yan16 is the footprint-truncated closed form, to the ±3σ box's dropped
/// mass; the element storage is checked before allocating; ⊥ texels carry no mass.
#[test]
fn yan16_constant_map_sizes_and_invalid_texels() {
    let flat =
        Arc::new(NormalMap::from_fn(8, 8, Addressing::Wrap, |_, _| [0.1, 0.0, 1.0]).unwrap());
    let yan = Yan16Evaluator::new(flat.clone(), 4).unwrap();
    assert!((yan.sigma_h() - 0.25 / (8.0f64 * 2f64.ln()).sqrt()).abs() < 1e-15);
    let s0 = glints::ndf::decode_normal([0.1, 0.0, 1.0]);
    let Texel::Valid([sx, _]) = s0 else { panic!() };
    let sr = 0.03;
    let fp = Footprint::isotropic(DVec2::new(3.0, 4.0), 2.0).unwrap();
    for ds in [0.0, 0.02, 0.05] {
        let got = yan.eval(&PndfQuery {
            footprint: fp,
            sigma_r: sr,
            s: DVec2::new(sx as f64 + ds, 0.0),
        });
        let want = (-0.5 * ds * ds / (sr * sr)).exp() / (std::f64::consts::TAU * sr * sr);
        // 1 − erf(3/√2)² = 0.0054 of the footprint is outside the box.
        assert!(
            got <= want * (1.0 + 1e-9) && got > want * (1.0 - 0.0054),
            "{got} vs {want}"
        );
    }
    assert!(yan.memory_bytes() > 8 * 8 * 16 * 24);
    // Storage cap: 600² texels at rate 16 is 2.2 GB of elements.
    let big =
        Arc::new(NormalMap::from_fn(600, 600, Addressing::Wrap, |_, _| [0.0, 0.0, 1.0]).unwrap());
    let err = Yan16Evaluator::new(big, 16).err().unwrap().to_string();
    assert!(
        err.contains("600×600") && err.contains("rate 16") && err.contains("cap"),
        "{err}"
    );
    let err = Yan16Evaluator::new(flat.clone(), 0)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("rate 0"), "{err}");
    // All ⊥: no mass. One ⊥ texel: yan16 and exact drop the same cells (the 4×4 stencil
    // rule), so they agree as on a valid map.
    let none =
        Arc::new(NormalMap::from_texels(8, 8, vec![Texel::Invalid; 64], Addressing::Wrap).unwrap());
    let q = PndfQuery {
        footprint: fp,
        sigma_r: sr,
        s: DVec2::ZERO,
    };
    assert_eq!(Yan16Evaluator::new(none, 4).unwrap().eval(&q), 0.0);
    let mut texels = flat.texels().collect::<Vec<_>>();
    texels[4 * 8 + 3] = Texel::Invalid;
    let holed = Arc::new(NormalMap::from_texels(8, 8, texels, Addressing::Wrap).unwrap());
    let q = PndfQuery {
        s: DVec2::new(sx as f64, 0.0),
        ..q
    };
    let (y, e) = (
        Yan16Evaluator::new(holed.clone(), 4).unwrap().eval(&q),
        ExactEvaluator::new(holed, PndfConfig::default())
            .unwrap()
            .eval(&q),
    );
    let full = yan.eval(&q);
    assert!(y < 0.6 * full, "the hole removes mass: {y} vs {full}");
    assert!((y / e - 1.0).abs() < 0.02, "{y} vs exact {e}");
}

/// Footprints beyond the paper's cap (3σ > 128 texels) are answered by smooth and counted;
/// the deviation from exact there is measured (a bumps map at σ = 50 texels).
#[test]
fn yan16_huge_footprint_falls_back_and_is_counted() {
    let m = map(SurfaceKind::Bumps, 64, 2);
    let yan = Yan16Evaluator::new(m.clone(), 4).unwrap();
    let exact = ExactEvaluator::new(m.clone(), PndfConfig::default()).unwrap();
    let smooth = method::build(Method::Smooth, m, &MethodOptions::default()).unwrap();
    let fp = Footprint::isotropic(DVec2::new(10.0, 20.0), 50.0).unwrap();
    let pts = points(&exact, &fp, 0.05, 1);
    let got = eval_all(&yan, &fp, 0.05, &pts);
    assert_eq!(yan.capped_queries(), pts.len() as u64);
    assert_eq!(got, eval_all(smooth.as_ref(), &fp, 0.05, &pts));
    let (peak_err, _) = errors(&got, &eval_all(&exact, &fp, 0.05, &pts));
    eprintln!("yan16 σ=50 fallback error {peak_err:.4}");
    assert!(peak_err < 0.2, "{peak_err}");
}

/// The binned histogram of `n(x)`, `x ~ G_p` (10⁶ samples) over an 8×8 grid of bins, and
/// `∫_bin D₀` (16×16 midpoint sub-points per bin) of wu25: total-variation distance and the
/// integral's total mass.
fn wu25_histogram_distance(
    m: &Arc<NormalMap>,
    wu: &Wu25Evaluator,
    fp: &Footprint,
    density_fp: &Footprint,
) -> (f64, f64) {
    let exact = ExactEvaluator::new(m.clone(), PndfConfig::default()).unwrap();
    let sd = fp.box_half_extent(1.0);
    let samples: Vec<DVec2> = (0..16u64)
        .into_par_iter()
        .flat_map_iter(|stream| {
            let mut rng = Pcg32::new(42, stream);
            let mesh = exact.mesh().clone();
            let c = fp.center();
            (0..62_500).filter_map(move |_| {
                let (z1, z2) = rng.normal_pair();
                mesh.normal_at(c + DVec2::new(z1, z2) * sd)
            })
        })
        .collect();
    let n = samples.len() as f64;
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for s in &samples {
        lo = lo.min(*s);
        hi = hi.max(*s);
    }
    let bins = 8;
    let step = (hi - lo) / bins as f64 * (1.0 + 1e-9);
    let mut hist = vec![0.0; bins * bins];
    for s in &samples {
        let b = ((*s - lo) / step).floor();
        hist[b.y as usize * bins + b.x as usize] += 1.0 / n;
    }
    let sub = 16;
    let integrals: Vec<f64> = (0..bins * bins)
        .into_par_iter()
        .map(|b| {
            let corner = lo + DVec2::new((b % bins) as f64, (b / bins) as f64) * step;
            let mut sum = 0.0;
            for j in 0..sub {
                for i in 0..sub {
                    let s = corner + (DVec2::new(i as f64, j as f64) + 0.5) / sub as f64 * step;
                    sum += wu.density(density_fp, s);
                }
            }
            sum * step.x * step.y / (sub * sub) as f64
        })
        .collect();
    let tv = 0.5
        * hist
            .iter()
            .zip(&integrals)
            .map(|(h, q)| (h - q).abs())
            .sum::<f64>();
    (tv, integrals.iter().sum())
}

/// wu25's `D₀` is the exact density of `n(x)` where no triangle is flat: on bumps at σ = 1
/// and 4 the total-variation distance to the histogram is under 0.04 (measured 0.024 at
/// σ = 1: sampling noise ≈ 0.004 plus the bins' midpoint rule, which undersamples the tall
/// images of near-fold triangles), and its mass is within 5 % of 1 (measured 0.970). Negative control: the density
/// of a footprint 20 texels away is far (> 0.3).
#[test]
fn wu25_density_matches_binned_histogram() {
    let m = map(SurfaceKind::Bumps, 64, 3);
    let wu = Wu25Evaluator::new(m.clone(), PndfConfig::default(), false).unwrap();
    for sigma in [1.0, 4.0] {
        let fp = Footprint::isotropic(DVec2::new(30.2, 17.9), sigma).unwrap();
        let (tv, mass) = wu25_histogram_distance(&m, &wu, &fp, &fp);
        eprintln!("wu25 σ={sigma}: TV {tv:.4}, mass {mass:.4}");
        assert!(
            tv < 0.04 && (mass - 1.0).abs() < 0.05,
            "σ={sigma}: {tv} {mass}"
        );
    }
    let fp = Footprint::isotropic(DVec2::new(30.2, 17.9), 4.0).unwrap();
    let away = Footprint::isotropic(DVec2::new(50.2, 37.9), 4.0).unwrap();
    let (tv, _) = wu25_histogram_distance(&m, &wu, &fp, &away);
    eprintln!("wu25 control TV {tv:.4}");
    assert!(tv > 0.3, "negative control {tv}");
}

/// With the roughness option wu25 is `D₀ ∗ G_r` by 5×5 Gauss–Hermite; against exact (the
/// same convolution in closed form) on bumps at σr = 0.02, 0.05, footprints σ = 1, 4, 16.
/// 25 point values of a `D₀` that is piecewise constant on triangle images of about σr's
/// size are a poor quadrature: measured worst `max |ΔD| / max D` per σ (both σr) is 3.6 at
/// σ = 1, 0.8 at σ = 4, 0.22 at σ = 16; asserted: under 5, 1.2 and 0.35, and the error falls
/// with the footprint (more triangles smooth `D₀`).
#[test]
fn wu25_with_roughness_against_exact_is_measured() {
    let mut worst = [0.0f64; 3];
    {
        let kind = SurfaceKind::Bumps;
        let m = map(kind, 64, 4);
        let exact = ExactEvaluator::new(m.clone(), PndfConfig::default()).unwrap();
        let options = MethodOptions {
            wu25_roughness: true,
            ..MethodOptions::default()
        };
        let wu = method::build(Method::Wu25, m, &options).unwrap();
        for (i, sigma) in [1.0, 4.0, 16.0].into_iter().enumerate() {
            for sigma_r in [0.02, 0.05] {
                let fp =
                    Footprint::rotated(DVec2::new(20.5, 33.1), sigma, 0.7 * sigma, 70.0).unwrap();
                let pts = points(&exact, &fp, sigma_r, 2);
                let want = eval_all(&exact, &fp, sigma_r, &pts);
                let (peak_err, bright) = errors(&eval_all(wu.as_ref(), &fp, sigma_r, &pts), &want);
                eprintln!("wu25r {kind} σ={sigma} σr={sigma_r}: {peak_err:.4} {bright:.4}");
                worst[i] = worst[i].max(peak_err);
            }
        }
    }
    assert!(
        worst[0] < 5.0 && worst[1] < 1.2 && worst[2] < 0.35,
        "{worst:?}"
    );
    assert!(worst[2] < worst[1] && worst[1] < worst[0], "{worst:?}");
}

/// The failure cases, measured: (1) a constant map's P-NDF at σr → 0 is a delta and wu25
/// answers 0 (exact at σr = 0.02 gives the Gaussian's peak); (2) flakes are flat inside, a
/// delta per flake that wu25 drops: its `∫ D₀` misses that share of the footprint, and
/// with roughness it is far from exact.
#[test]
fn wu25_failure_cases_are_measured() {
    let flat =
        Arc::new(NormalMap::from_fn(16, 16, Addressing::Wrap, |_, _| [0.0, 0.0, 1.0]).unwrap());
    let wu = Wu25Evaluator::new(flat.clone(), PndfConfig::default(), false).unwrap();
    let fp = Footprint::isotropic(DVec2::new(5.0, 5.0), 2.0).unwrap();
    let q = PndfQuery {
        footprint: fp,
        sigma_r: 0.02,
        s: DVec2::ZERO,
    };
    let exact = ExactEvaluator::new(flat, PndfConfig::default())
        .unwrap()
        .eval(&q);
    assert!(exact > 390.0, "{exact}");
    assert_eq!(wu.eval(&q), 0.0);

    let m = map(SurfaceKind::Flakes, 64, 3);
    let wu = Wu25Evaluator::new(m.clone(), PndfConfig::default(), false).unwrap();
    let fp = Footprint::isotropic(DVec2::new(30.2, 17.9), 4.0).unwrap();
    let (tv, mass) = wu25_histogram_distance(&m, &wu, &fp, &fp);
    eprintln!("wu25 flakes: TV {tv:.4}, mass {mass:.4}");
    assert!(mass < 0.9, "the flat share is missing: {mass}");
    // The missing mass shows in the distance: TV ≥ (1 − mass)/2.
    assert!(tv > 0.5 * (1.0 - mass) - 0.02, "{tv} {mass}");
}

/// Every name as the docs show it: the registry name (scene key `method = "yan16"` and CLI
/// `--method yan16` parse through it), the C enum values 8 and 9, and the scene key
/// `wu25_lod_threshold` (kept, and refused when negative).
#[test]
fn peer_names_and_c_values() {
    assert_eq!("yan16".parse::<Method>(), Ok(Method::Yan16));
    assert_eq!("wu25".parse::<Method>(), Ok(Method::Wu25));
    assert_eq!(glints::capi::GlintsMethod::Yan16 as u32, 8);
    assert_eq!(glints::capi::GlintsMethod::Wu25 as u32, 9);
    let header =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/include/glints.h")).unwrap();
    assert!(
        header.contains("GLINTS_METHOD_YAN16 = 8") && header.contains("GLINTS_METHOD_WU25 = 9")
    );

    let dir = tempfile::tempdir().unwrap();
    let map_path = dir.path().join("bumps.exr");
    let normals = glints::ndf::procedural::generate_normals(SurfaceKind::Bumps, 24, 24, 5);
    let rgb: Vec<f32> = normals.iter().flatten().copied().collect();
    glints::io::output::write_exr_rgb(&map_path, 24, 24, &rgb).unwrap();
    for name in ["yan16", "wu25"] {
        // Scene key.
        let text = format!(
            "[camera]\nposition = [0.0, 1.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 35\n\
             [film]\nwidth = 8\nheight = 8\n\
             [materials.plate]\ntype = \"glint\"\nmetal = \"silver\"\nmethod = \"{name}\"\n\
             procedural = {{ kind = \"bumps\", size = 16, seed = 3 }}\nsigma_r = 0.02\n\
             wu25_lod_threshold = 0.01\n\
             [[objects]]\nmesh = \"plane\"\nmaterial = \"plate\"\n\
             [[lights]]\ntype = \"point\"\nposition = [0.0, 2.0, 0.0]\nintensity = 1\n"
        );
        let desc = glints::scene::file::parse(&text, dir.path()).unwrap();
        let glints::bsdf::material::Material::Glint(g) = &desc.materials[0] else {
            panic!("a glint material")
        };
        assert_eq!(g.method.name(), name);
        assert_eq!(g.evaluator.name(), name);
        assert_eq!(g.options.wu25_lod_threshold, 0.01);
        let bad = text.replace("wu25_lod_threshold = 0.01", "wu25_lod_threshold = -1");
        let err = glints::scene::file::parse(&bad, dir.path()).err().unwrap();
        assert!(err.contains("wu25_lod_threshold"), "{err}");
        // CLI flag.
        let out = dir.path().join(format!("{name}.exr"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_glints"))
            .args([
                "ndf",
                map_path.to_str().unwrap(),
                "--center",
                "12,12",
                "--sigma",
                "2,2",
                "--roughness",
                "0.05",
                "--res",
                "16",
                "--method",
                name,
                "--wu25-lod-threshold",
                "0.01",
                "-o",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let img = glints::io::read_image(&out).unwrap();
        let sum: f64 = img.pixels.iter().map(|&v| v as f64).sum();
        assert!(sum > 0.0, "{name}: an image with mass");
    }
}

/// `∫_bin D₀` of `wu` over an 8×8 grid of bins spanning the normals of 4096 footprint
/// samples (16×16 midpoint sub-points per bin), and the work the evaluations did.
fn wu25_binned(
    wu: &Wu25Evaluator,
    exact: &ExactEvaluator,
    fp: &Footprint,
) -> (Vec<f64>, glints::ndf::wu25::Wu25Work) {
    let mut rng = Pcg32::new(9, 1);
    let sd = fp.box_half_extent(1.0);
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for _ in 0..4096 {
        let (z1, z2) = rng.normal_pair();
        if let Some(n) = exact
            .mesh()
            .normal_at(fp.center() + DVec2::new(z1, z2) * sd)
        {
            lo = lo.min(n);
            hi = hi.max(n);
        }
    }
    let (bins, sub) = (8, 8);
    let step = (hi - lo) / bins as f64;
    let per_bin: Vec<(f64, glints::ndf::wu25::Wu25Work)> = (0..bins * bins)
        .into_par_iter()
        .map(|b| {
            let corner = lo + DVec2::new((b % bins) as f64, (b / bins) as f64) * step;
            let mut sum = 0.0;
            let mut work = glints::ndf::wu25::Wu25Work::default();
            for j in 0..sub {
                for i in 0..sub {
                    let s = corner + (DVec2::new(i as f64, j as f64) + 0.5) / sub as f64 * step;
                    let (d, w) = wu.density_work(fp, s);
                    sum += d;
                    work.triangles += w.triangles;
                    work.clusters += w.clusters;
                }
            }
            (sum * step.x * step.y / (sub * sub) as f64, work)
        })
        .collect();
    let mut work = glints::ndf::wu25::Wu25Work::default();
    for (_, w) in &per_bin {
        work.triangles += w.triangles;
        work.clusters += w.clusters;
    }
    (per_bin.into_iter().map(|(v, _)| v).collect(), work)
}

/// Total-variation distance between two binned densities.
fn tv(a: &[f64], b: &[f64]) -> f64 {
    0.5 * a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>()
}

/// The cluster threshold 0 is the exact manifold bit for bit (through the registry, on
/// bumps and scratches, σ = 1, 8, 24 texels); the default threshold changes the answers at
/// σ = 24 (so the comparison sees a threshold that is ignored); invalid thresholds are
/// refused.
#[test]
fn wu25_lod_threshold_zero_is_the_manifold_bit_for_bit() {
    for kind in [SurfaceKind::Bumps, SurfaceKind::Scratches] {
        let m = map(kind, 64, 4);
        let exact = ExactEvaluator::new(m.clone(), PndfConfig::default()).unwrap();
        let plain = Wu25Evaluator::new(m.clone(), PndfConfig::default(), false).unwrap();
        let off = MethodOptions {
            wu25_lod_threshold: 0.0,
            ..MethodOptions::default()
        };
        let zero = method::build(Method::Wu25, m.clone(), &off).unwrap();
        let default = method::build(Method::Wu25, m.clone(), &MethodOptions::default()).unwrap();
        for sigma in [1.0, 8.0, 24.0] {
            let fp = Footprint::rotated(DVec2::new(21.7, 40.2), sigma, 0.8 * sigma, 20.0).unwrap();
            let pts = points(&exact, &fp, 0.01, 5);
            let want = eval_all(&plain, &fp, 0.01, &pts);
            assert_eq!(
                eval_all(zero.as_ref(), &fp, 0.01, &pts),
                want,
                "{kind} σ={sigma}"
            );
            if sigma == 24.0 {
                assert_ne!(eval_all(default.as_ref(), &fp, 0.01, &pts), want, "{kind}");
            }
        }
    }
    let m = map(SurfaceKind::Bumps, 8, 1);
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let wu = Wu25Evaluator::new(m.clone(), PndfConfig::default(), false).unwrap();
        assert!(wu.with_lod(bad).is_err(), "{bad}");
    }
}

/// The cluster LOD at the default θ = 0.004 on 128² bumps and scratches at σ = 24 texels:
/// total-variation distance of `∫_bin D₀` (8×8 bins) to the no-LOD manifold and the work
/// (triangles tested + clusters evaluated; the plain walk tests only triangles whose normal
/// image meets the bin). Measured TV 0.067 (bumps) and 0.213 (scratches) with 4.5× and
/// 1.1× less work (the plain walk already skips most of the scratches' flat triangles);
/// asserted TV < 0.12 and < 0.3, bumps' work ≥ 3× less, scratches' no more. At σ = 1
/// (θσuσv = 0.004) no cluster qualifies (TV 0, work 1.0×). Control: flakes are flat
/// inside, a delta per flake that the manifold drops, while the clusters spanning flake
/// borders have a residual and spread that mass: measured TV 0.272 (15.2× less work),
/// beyond the bumps bound; asserted > 0.2.
#[test]
fn wu25_cluster_lod_error_and_work_at_large_footprints() {
    let measure = |kind: SurfaceKind, sigma: f64| {
        let m = map(kind, 128, 8);
        let exact = ExactEvaluator::new(m.clone(), PndfConfig::default()).unwrap();
        let plain = Wu25Evaluator::new(m.clone(), PndfConfig::default(), false).unwrap();
        let lod = Wu25Evaluator::new(m, PndfConfig::default(), false)
            .unwrap()
            .with_lod(glints::ndf::wu25::DEFAULT_LOD_THRESHOLD)
            .unwrap();
        let fp = Footprint::rotated(DVec2::new(40.3, 71.8), sigma, 0.8 * sigma, 20.0).unwrap();
        let (want, w0) = wu25_binned(&plain, &exact, &fp);
        let (got, w1) = wu25_binned(&lod, &exact, &fp);
        assert_eq!(w0.clusters, 0);
        let factor = (w0.triangles + w0.clusters) as f64 / (w1.triangles + w1.clusters) as f64;
        let d = tv(&got, &want);
        eprintln!(
            "wu25 LOD {kind} σ={sigma}: TV {d:.4}, work {} -> {} triangles + {} clusters ({factor:.1}×)",
            w0.triangles, w1.triangles, w1.clusters
        );
        (d, factor)
    };
    let (bumps, bumps_factor) = measure(SurfaceKind::Bumps, 24.0);
    let (scratches, scratches_factor) = measure(SurfaceKind::Scratches, 24.0);
    assert!(
        bumps < 0.12 && bumps_factor >= 3.0,
        "{bumps} {bumps_factor}"
    );
    assert!(
        scratches < 0.3 && scratches_factor >= 1.0,
        "{scratches} {scratches_factor}"
    );
    let (small, small_factor) = measure(SurfaceKind::Bumps, 1.0);
    assert!(small < 0.01 && small_factor < 1.1, "{small} {small_factor}");
    let (flakes, _) = measure(SurfaceKind::Flakes, 24.0);
    assert!(flakes > 0.2, "control {flakes}");
}
