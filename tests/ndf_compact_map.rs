//! Compact maps (4 bytes per texel) against full-precision ones: texels within half their
//! block's quantisation step, and `exact` P-NDF answers close to the full-precision ones on
//! the P-NDF bench's two workloads: within 1e-3 of the footprint's peak on 2048² scratches
//! at σr = 0.005, within 3e-3 on the 2048² rough surface at σr = 0.001 (its blocks span most
//! of the disk, so its step, ≈ 2e-5, is 2 % of σr; measured 1e-3–2.3e-3).

use glam::DVec2;
use glints::ndf::procedural::{generate_normals, SurfaceKind};
use glints::ndf::rng::Pcg32;
use glints::ndf::{
    decode_normal, Addressing, ExactEvaluator, Footprint, NormalMap, PndfConfig, PndfEvaluator,
    PndfQuery, Texel,
};
use rayon::prelude::*;
use std::sync::Arc;

fn pair(kind: SurfaceKind, size: usize) -> (Arc<NormalMap>, Arc<NormalMap>) {
    let normals = generate_normals(kind, size, size, 1);
    let compact = NormalMap::from_normals(size, size, &normals, Addressing::Wrap).unwrap();
    let texels = normals.iter().map(|&n| decode_normal(n)).collect();
    let full = NormalMap::from_texels_full(size, size, texels, Addressing::Wrap).unwrap();
    (Arc::new(compact), Arc::new(full))
}

#[test]
fn compact_texels_are_within_half_a_step_and_four_bytes_each() {
    for kind in SurfaceKind::ALL {
        let (compact, full) = pair(kind, 160);
        assert!(compact.is_compact() && !full.is_compact());
        let texels = 160 * 160;
        assert!(compact.memory_bytes() as f64 <= 4.07 * texels as f64);
        assert_eq!(full.memory_bytes(), 8 * texels);
        let (mut worst, mut any) = (0.0f64, false);
        for j in 0..160 {
            for i in 0..160 {
                match (compact.texel_at(i, j), full.texel_at(i, j)) {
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
    // Constant blocks are exact; ⊥ stays ⊥.
    let mut texels = vec![Texel::Valid([0.3, -0.2]); 40 * 20];
    texels[5] = Texel::Invalid;
    let m = NormalMap::from_texels(40, 20, texels.clone(), Addressing::Clamp).unwrap();
    assert!(m.texels().eq(texels.into_iter()));
    assert_eq!(m.invalid_count(), 1);
}

#[test]
fn compact_maps_answer_within_a_thousandth_of_the_peak() {
    for (kind, sr, sigmas, bound) in [
        (SurfaceKind::Scratches, 0.005, &[1.0, 4.0][..], 1e-3),
        (SurfaceKind::Rough, 0.001, &[1.0, 4.0, 16.0][..], 3e-3),
    ] {
        let (compact, full) = pair(kind, 2048);
        let (a, b) = (
            ExactEvaluator::new(compact, PndfConfig::default()).unwrap(),
            ExactEvaluator::new(full, PndfConfig::default()).unwrap(),
        );
        let mut rng = Pcg32::new(11, 3);
        let mut worst = 0.0f64;
        for &sigma in sigmas {
            let cases: Vec<(Footprint, Vec<DVec2>)> = (0..12)
                .map(|_| {
                    let c = DVec2::new(rng.next_f64(), rng.next_f64()) * 2048.0;
                    let fp = Footprint::isotropic(c, sigma).unwrap();
                    let points = (0..8)
                        .map(|i| {
                            if i < 4 {
                                let (z1, z2) = rng.normal_pair();
                                let x = c + DVec2::new(z1, z2) * sigma;
                                b.mesh().normal_at(x).unwrap_or(DVec2::ZERO)
                            } else {
                                DVec2::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5) * 1.8
                            }
                        })
                        .collect();
                    (fp, points)
                })
                .collect();
            let errors: Vec<f64> = cases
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
                .collect();
            let max = errors.iter().cloned().fold(0.0, f64::max);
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
