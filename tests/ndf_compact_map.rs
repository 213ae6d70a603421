//! Map storage (docs/design.md §5.1). Lossless maps, the default, keep every texel's `f32`
//! pair bit for bit, so `exact` over them answers as over the `f32` values: within 1e-6 of
//! the footprint's peak (measured: identical) on the P-NDF bench's four maps at σr = 0,
//! 1e-3 and 1e-2, and a 0.001-texel footprint on a constant map matches the closed form.
//! Compact maps (4 bytes per texel) keep texels within half their block's quantisation step
//! and answer within their stated bound: 1e-3 of the peak on 2048² scratches at σr = 0.005,
//! 3e-3 on the 2048² rough surface at σr = 0.001 (its blocks span most of the disk, so its
//! step, ≈ 2e-5, is 2 % of σr; measured 1e-3–2.3e-3); at σr = 0 they move `D` visibly.

use glam::{DMat2, DVec2};
use glints::ndf::procedural::{generate, generate_normals, generate_with_precision, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::{
    decode_normal, Addressing, ExactEvaluator, Footprint, NormalMap, PndfConfig, PndfEvaluator,
    PndfQuery, Precision, Texel,
};
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::sync::Arc;

/// The P-NDF bench's maps (`glints bench`, `src/bin/glints/bench/workload.rs`).
const BENCH_KINDS: [SurfaceKind; 4] = [
    SurfaceKind::Scratches,
    SurfaceKind::Brushed,
    SurfaceKind::Bumps,
    SurfaceKind::Flakes,
];

/// The decoded `f32` texels of a generated map, as the generator gives them.
fn f32_texels(kind: SurfaceKind, w: usize, h: usize) -> Vec<Texel> {
    generate_normals(kind, w, h, 1)
        .iter()
        .map(|&n| decode_normal(n))
        .collect()
}

fn bits(t: Texel) -> Option<(u32, u32)> {
    match t {
        Texel::Valid([s, t]) => Some((s.to_bits(), t.to_bits())),
        Texel::Invalid => None,
    }
}

#[test]
fn lossless_maps_keep_every_f32_pair_bit_for_bit() {
    // A size that is not a multiple of the 16-texel block, so edge blocks are partial.
    let (w, h) = (53, 37);
    for kind in SurfaceKind::ALL {
        let want = f32_texels(kind, w, h);
        let generated = generate(kind, w, h, 1);
        let built = NormalMap::from_texels(w, h, want.clone(), Addressing::Wrap).unwrap();
        for map in [&generated, &built] {
            assert_eq!(map.precision(), Precision::Exact);
            assert!(
                map.texels().map(bits).eq(want.iter().map(|&t| bits(t))),
                "{kind}: a texel changed"
            );
            assert_eq!(map.quantisation_step(0, 0), [0.0; 2]);
        }
    }
    // Blocks of at most 16 values keep a palette: flakes (piecewise constant) take well under
    // 8 bytes per texel, a smooth surface its pairs; a constant map almost nothing.
    let per_texel = |kind| generate(kind, 160, 160, 1).memory_bytes() as f64 / (160.0 * 160.0);
    let (flakes, bumps) = (
        per_texel(SurfaceKind::Flakes),
        per_texel(SurfaceKind::Bumps),
    );
    eprintln!("bytes per texel: flakes {flakes:.2}, bumps {bumps:.2}");
    assert!(
        flakes < 2.0 && (8.0..8.2).contains(&bumps),
        "{flakes} {bumps}"
    );
    let mut texels = vec![Texel::Valid([0.3, -0.2]); 40 * 20];
    texels[5] = Texel::Invalid;
    let m = NormalMap::from_texels(40, 20, texels.clone(), Addressing::Clamp).unwrap();
    assert!(m.texels().eq(texels.into_iter()));
    assert_eq!(m.invalid_count(), 1);
    assert!(m.memory_bytes() < 40 * 20);
}

/// `block_texels`, the whole-map passes' block decoder, reads what `texel_at` reads, in every
/// kind of block (raw, palette, constant, with ⊥) of both precisions, partial edge blocks
/// included.
#[test]
fn block_texels_read_what_texel_at_reads() {
    let (w, h) = (53, 37);
    let mut texels = f32_texels(SurfaceKind::Bumps, w, h);
    for (k, t) in texels.iter_mut().enumerate() {
        let (i, j) = (k % w, k / w);
        if (16..32).contains(&i) && j < 16 {
            // A palette block: four values and ⊥.
            *t = [
                Texel::Valid([0.1, 0.2]),
                Texel::Invalid,
                Texel::Valid([-0.3, 0.0]),
            ][k % 3];
        } else if i < 16 && (16..32).contains(&j) {
            *t = Texel::Valid([0.25, -0.5]);
        }
    }
    texels[7] = Texel::Invalid;
    for precision in [Precision::Exact, Precision::Compact] {
        let map = NormalMap::from_texels_with(w, h, &texels, Addressing::Wrap, precision).unwrap();
        let (bw, bh) = map.blocks();
        assert_eq!((bw, bh), (4, 3));
        let mut out = [Texel::Invalid; 256];
        for bj in 0..bh {
            for bi in 0..bw {
                let (cw, ch) = map.block_texels(bi, bj, &mut out);
                assert_eq!((cw, ch), ((w - 16 * bi).min(16), (h - 16 * bj).min(16)));
                for r in 0..ch {
                    for c in 0..cw {
                        let want = map.texel_at(16 * bi + c, 16 * bj + r);
                        assert_eq!(
                            bits(out[16 * r + c]),
                            bits(want),
                            "{precision} {bi} {bj} {c} {r}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn compact_texels_are_within_half_a_step_and_four_bytes_each() {
    for kind in SurfaceKind::ALL {
        let exact = generate(kind, 160, 160, 1);
        let compact = generate_with_precision(kind, 160, 160, 1, Precision::Compact);
        let converted = exact.with_precision(Precision::Compact);
        assert_eq!(compact.precision(), Precision::Compact);
        assert!(compact.texels().eq(converted.texels()), "{kind}: two ways");
        let texels = 160 * 160;
        assert!(compact.memory_bytes() as f64 <= 4.07 * texels as f64);
        let (mut worst, mut any) = (0.0f64, false);
        for j in 0..160 {
            for i in 0..160 {
                match (compact.texel_at(i, j), exact.texel_at(i, j)) {
                    (Texel::Valid(a), Texel::Valid(b)) => {
                        let step = compact.quantisation_step(i, j);
                        for c in 0..2 {
                            let d = f64::from((a[c] - b[c]).abs());
                            assert!(d <= 0.5 * f64::from(step[c]) + 1e-7, "{kind} ({i}, {j})");
                            worst = worst.max(d);
                            any |= d > 0.0;
                        }
                        let r2 = f64::from(a[0]).powi(2) + f64::from(a[1]).powi(2);
                        assert!(r2 < 1.0, "{kind}: decoded outside the disk");
                    }
                    (Texel::Invalid, Texel::Invalid) => {}
                    (a, b) => panic!("{kind} ({i}, {j}): {a:?} vs {b:?}"),
                }
            }
        }
        eprintln!("{kind}: worst texel error {worst:e}");
        assert!(
            any,
            "{kind}: quantisation changed nothing (the check has no teeth)"
        );
    }
}

/// `max |D_a − D_b| / max D_b` over `points` half vectors per footprint, the worst footprint.
fn worst_error(
    a: &ExactEvaluator,
    b: &ExactEvaluator,
    cases: &[(Footprint, Vec<DVec2>)],
    sr: f64,
) -> f64 {
    cases
        .par_iter()
        .map(|(fp, points)| {
            let q = |s: DVec2| PndfQuery {
                footprint: *fp,
                sigma_r: sr,
                s,
            };
            let want: Vec<f64> = points.iter().map(|&s| b.eval(&q(s))).collect();
            let peak = want.iter().cloned().fold(0.0, f64::max).max(1e-300);
            points
                .iter()
                .zip(&want)
                .map(|(&s, w)| (a.eval(&q(s)) - w).abs() / peak)
                .fold(0.0, f64::max)
        })
        .reduce(|| 0.0, f64::max)
}

/// `n` footprints of standard deviation `sigma` at random centres on a `size`² map, each
/// with 8 half vectors: 4 of the map's own normals under the footprint, 4 uniform.
fn cases(
    ev: &ExactEvaluator,
    size: f64,
    sigma: f64,
    n: usize,
    rng: &mut Pcg32,
) -> Vec<(Footprint, Vec<DVec2>)> {
    (0..n)
        .map(|_| {
            let c = DVec2::new(rng.next_f64(), rng.next_f64()) * size;
            let fp = Footprint::isotropic(c, sigma).unwrap();
            let points = (0..8)
                .map(|i| {
                    if i < 4 {
                        let (z1, z2) = rng.normal_pair();
                        ev.mesh()
                            .normal_at(c + DVec2::new(z1, z2) * sigma)
                            .unwrap_or(DVec2::ZERO)
                    } else {
                        DVec2::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5) * 1.8
                    }
                })
                .collect();
            (fp, points)
        })
        .collect()
}

#[test]
fn exact_answers_as_over_the_f32_map_at_every_roughness() {
    let size = 192;
    for kind in BENCH_KINDS {
        // The map as `glints bench` makes it, the f32 texels as given, and a compact copy.
        let default = Arc::new(generate(kind, size, size, 1));
        let f32_map = Arc::new(
            NormalMap::from_texels(size, size, f32_texels(kind, size, size), Addressing::Wrap)
                .unwrap(),
        );
        let compact = Arc::new(default.with_precision(Precision::Compact));
        let config = PndfConfig::default();
        let [a, b, c] =
            [default, f32_map, compact].map(|m| ExactEvaluator::new(m, config).unwrap());
        let mut rng = Pcg32::new(5, 7);
        let sets: Vec<_> = [1.0, 4.0, 16.0]
            .iter()
            .map(|&sigma| cases(&b, size as f64, sigma, 4, &mut rng))
            .collect();
        for sr in [0.0, 1e-3, 1e-2] {
            let (mut exact, mut approx) = (0.0f64, 0.0f64);
            for set in &sets {
                exact = exact.max(worst_error(&a, &b, set, sr));
                approx = approx.max(worst_error(&c, &b, set, sr));
            }
            eprintln!("{kind} σr = {sr}: exact {exact:e}, compact {approx:e} of the peak");
            assert!(exact <= 1e-6, "{kind} σr = {sr}: exact off by {exact:e}");
            if sr == 0.0 {
                // The manifold density: any quantisation of the normals moves it.
                assert!(approx > 1e-6, "{kind}: compact at σr = 0 has no teeth");
            }
        }
    }
}

#[test]
fn a_thousandth_of_a_texel_on_a_constant_map_is_the_closed_form() {
    let n = [0.1f32, -0.05f32];
    let map = Arc::new(
        NormalMap::from_texels(8, 8, vec![Texel::Valid(n); 64], Addressing::Wrap).unwrap(),
    );
    let ev = ExactEvaluator::new(map, PndfConfig::default()).unwrap();
    let fp = Footprint::new(
        DVec2::new(3.3, 4.7),
        DMat2::from_diagonal(DVec2::splat(1e-6)),
    )
    .unwrap();
    let n = DVec2::new(f64::from(n[0]), f64::from(n[1]));
    for sr in [1e-3, 1e-2] {
        // Relative L1 over a 41² grid spanning ±4σr.
        let (mut diff, mut sum) = (0.0, 0.0);
        for j in -20..=20 {
            for i in -20..=20 {
                let s = n + DVec2::new(i as f64, j as f64) * (0.2 * sr);
                let want = (-0.5 * (s - n).length_squared() / (sr * sr)).exp() / (TAU * sr * sr);
                let got = ev.eval(&PndfQuery {
                    footprint: fp,
                    sigma_r: sr,
                    s,
                });
                diff += (got - want).abs();
                sum += want;
            }
        }
        let l1 = diff / sum;
        eprintln!("σr = {sr}: relative L1 {l1:e} against the closed form");
        assert!(l1 < 3e-6, "σr = {sr}: relative L1 {l1:e}");
    }
}

#[test]
fn compact_maps_answer_within_their_stated_bound() {
    for (kind, sr, sigmas, bound) in [
        (SurfaceKind::Scratches, 0.005, &[1.0, 4.0][..], 1e-3),
        (SurfaceKind::Rough, 0.001, &[1.0, 4.0, 16.0][..], 3e-3),
    ] {
        let full = Arc::new(generate(kind, 2048, 2048, 1));
        let compact = Arc::new(full.with_precision(Precision::Compact));
        let (a, b) = (
            ExactEvaluator::new(compact, PndfConfig::default()).unwrap(),
            ExactEvaluator::new(full, PndfConfig::default()).unwrap(),
        );
        let mut rng = Pcg32::new(11, 3);
        let mut worst = 0.0f64;
        for &sigma in sigmas {
            let max = worst_error(&a, &b, &cases(&b, 2048.0, sigma, 12, &mut rng), sr);
            eprintln!("{kind} σ = {sigma}, σr = {sr}: worst |ΔD| / peak {max:e}");
            worst = worst.max(max);
        }
        assert!(
            worst <= bound,
            "{kind}: compact map off by {worst:e} of the peak"
        );
        assert!(
            worst > 0.0,
            "{kind}: identical answers (the check has no teeth)"
        );
    }
}
