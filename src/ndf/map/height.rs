//! Normals from a height map by finite differences (pure math).
//!
//! Units: the surface is `z(x, y) = scale · h(i, j)`, with `x, y` in texels (one texel = one
//! unit of length) and `h` the stored height value, so `scale` is "surface height, in texel
//! widths, per unit of stored height". A slope of 1 (45°) is a height change of one texel
//! width per texel.
//!
//! Frame: the normal map convention of the loaders (OpenGL): tangent-space `x` points along
//! increasing column `i`, tangent-space `y` points *up the image*, i.e. towards row 0
//! (decreasing `j`). So for a surface `z(x, y)` with `y` up,
//! `n = normalize(−∂z/∂x, −∂z/∂y, 1)`, and in texel indices `n ∝ (−scale·∂h/∂i,
//! +scale·∂h/∂j, 1)`. (A DirectX-convention map is this with `ny` negated.)
//!
//! Scheme: central differences, `∂h/∂i ≈ (h(i+1, j) − h(i−1, j)) / 2`, neighbours fetched
//! with the addressing mode. With `Clamp`, an edge texel's neighbour is itself and the
//! difference is divided by the true index distance (1 instead of 2), i.e. a one-sided
//! difference; on a 1-texel-wide axis the derivative is 0. A plane is reproduced exactly
//! (up to rounding) everywhere with `Clamp` and in the interior with `Wrap`; a smooth
//! periodic height with `Wrap` gets its slope with error `O(Δ²)` (for `cos(ωi)`, the slope
//! is scaled by `sin(ω)/ω = 1 − ω²/6 + …`).
//!
//! A texel is ⊥ when its own height or any height its differences use is not finite.

use crate::ndf::normal_map::{decode_normal, Addressing, NormalMap, NormalMapError, Texel};

/// Converts a `width × height` height map (row-major from the top row) to a normal map; see
/// the module documentation for units, frame and scheme.
pub fn normals_from_height(
    height: &[f32],
    width: usize,
    rows: usize,
    scale: f64,
    addressing: Addressing,
) -> Result<NormalMap, NormalMapError> {
    if width == 0 || rows == 0 {
        return Err(NormalMapError::Empty {
            width,
            height: rows,
        });
    }
    let expected = width.saturating_mul(rows);
    if height.len() != expected {
        return Err(NormalMapError::SizeMismatch {
            expected,
            got: height.len(),
        });
    }
    let at = |i: usize, j: usize| f64::from(height[j * width + i]);
    let mut texels = Vec::with_capacity(expected);
    for j in 0..rows {
        let (jm, jp, dj) = neighbours(j, rows, addressing);
        for i in 0..width {
            let (im, ip, di) = neighbours(i, width, addressing);
            let stencil = [at(i, j), at(im, j), at(ip, j), at(i, jm), at(i, jp)];
            if stencil.iter().any(|h| !h.is_finite()) {
                texels.push(Texel::Invalid);
                continue;
            }
            let dh_di = if di > 0.0 {
                (stencil[2] - stencil[1]) / di
            } else {
                0.0
            };
            let dh_dj = if dj > 0.0 {
                (stencil[4] - stencil[3]) / dj
            } else {
                0.0
            };
            let n = [-scale * dh_di, scale * dh_dj, 1.0];
            texels.push(decode_normal(n.map(|c| c as f32)));
        }
    }
    NormalMap::from_texels(width, rows, texels, addressing)
}

/// The indices before and after `k` on an axis of length `n`, and their index distance.
fn neighbours(k: usize, n: usize, addressing: Addressing) -> (usize, usize, f64) {
    match addressing {
        Addressing::Wrap => ((k + n - 1) % n, (k + 1) % n, 2.0),
        Addressing::Clamp => {
            let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (lo, hi, (hi - lo) as f64)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(map: &NormalMap, i: usize, j: usize) -> [f64; 2] {
        match map.texel_at(i, j) {
            Texel::Valid(s) => s.map(f64::from),
            Texel::Invalid => panic!("texel ({i}, {j}) is ⊥"),
        }
    }

    /// The disk projection of `normalize(gx, gy, 1)`.
    fn projected(gx: f64, gy: f64) -> [f64; 2] {
        let len = (gx * gx + gy * gy + 1.0).sqrt();
        [gx / len, gy / len]
    }

    #[test]
    fn plane_tilt_is_exact_everywhere_with_clamp() {
        let (w, h, scale) = (7, 5, 0.75);
        let (a, b) = (0.3, -0.2); // ∂h/∂i, ∂h/∂j
        let heights: Vec<f32> = (0..h)
            .flat_map(|j| (0..w).map(move |i| (a * i as f64 + b * j as f64) as f32))
            .collect();
        let map = normals_from_height(&heights, w, h, scale, Addressing::Clamp).unwrap();
        let want = projected(-scale * a, scale * b);
        for j in 0..h {
            for i in 0..w {
                let got = st(&map, i, j);
                assert!(
                    (got[0] - want[0]).abs() < 2e-6 && (got[1] - want[1]).abs() < 2e-6,
                    "({i},{j}): {got:?} vs {want:?}"
                );
            }
        }
    }

    #[test]
    fn plane_tilt_is_exact_in_the_interior_with_wrap() {
        let (w, h, scale) = (6, 6, 2.0);
        let heights: Vec<f32> = (0..h)
            .flat_map(|j| (0..w).map(move |i| (0.1 * i as f64 + 0.05 * j as f64) as f32))
            .collect();
        let map = normals_from_height(&heights, w, h, scale, Addressing::Wrap).unwrap();
        let want = projected(-scale * 0.1, scale * 0.05);
        for j in 1..h - 1 {
            for i in 1..w - 1 {
                let got = st(&map, i, j);
                assert!((got[0] - want[0]).abs() < 2e-6, "{got:?} vs {want:?}");
                assert!((got[1] - want[1]).abs() < 2e-6, "{got:?} vs {want:?}");
            }
        }
        // At the wrapped seam the difference sees the jump back: not the plane's slope.
        assert!((st(&map, 0, 2)[0] - want[0]).abs() > 0.1);
    }

    /// Largest slope error of `h = A cos(2π i / P)` along `i` (wrap), against the analytic
    /// slope `−A ω sin(ω i)`.
    fn cosine_slope_error(period: usize) -> f64 {
        let (w, h, amp, scale) = (period * 2, 3, 1.5, 1.0);
        let omega = 2.0 * std::f64::consts::PI / period as f64;
        let heights: Vec<f32> = (0..h)
            .flat_map(|_| (0..w).map(move |i| (amp * (omega * i as f64).cos()) as f32))
            .collect();
        let map = normals_from_height(&heights, w, h, scale, Addressing::Wrap).unwrap();
        (0..w)
            .map(|i| {
                let [s, t] = st(&map, i, 1);
                assert!(t.abs() < 1e-6);
                // Recover the slope from s = gx / sqrt(gx² + 1), gx = −scale·∂h/∂i.
                let gx = s / (1.0 - s * s).sqrt();
                let exact = -scale * (-amp * omega * (omega * i as f64).sin());
                (gx - exact).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn cosine_slope_converges_at_second_order() {
        let (e32, e64) = (cosine_slope_error(32), cosine_slope_error(64));
        // Leading error: A ω (1 − sin ω / ω) ≈ A ω³ / 6.
        let omega = 2.0 * std::f64::consts::PI / 64.0;
        let predicted = 1.5 * omega.powi(3) / 6.0;
        assert!(
            (e64 - predicted).abs() < 0.05 * predicted,
            "{e64} vs {predicted}"
        );
        // Halving the step relative to the period cuts the slope error by ≈ 4 (the slope
        // itself halves too, so the absolute error drops by ≈ 8 = 2³).
        let ratio = e32 / e64;
        assert!((ratio - 8.0).abs() < 0.4, "ratio {ratio}");
    }

    #[test]
    fn non_finite_heights_give_invalid_texels_and_their_neighbours() {
        let (w, h) = (5, 4);
        let mut heights = vec![0.0f32; w * h];
        heights[2 * w + 2] = f32::NAN;
        let map = normals_from_height(&heights, w, h, 1.0, Addressing::Wrap).unwrap();
        // The NaN texel and its four stencil neighbours.
        assert_eq!(map.invalid_count(), 5);
        for (i, j) in [(2, 2), (1, 2), (3, 2), (2, 1), (2, 3)] {
            assert_eq!(map.texel(i, j), Texel::Invalid);
        }
        assert_eq!(map.texel(0, 0), Texel::Valid([0.0, 0.0]));
    }

    #[test]
    fn one_texel_map_is_flat_and_bad_sizes_are_errors() {
        let map = normals_from_height(&[3.0], 1, 1, 10.0, Addressing::Clamp).unwrap();
        assert_eq!(map.texel(0, 0), Texel::Valid([0.0, 0.0]));
        let map = normals_from_height(&[3.0], 1, 1, 10.0, Addressing::Wrap).unwrap();
        assert_eq!(map.texel(0, 0), Texel::Valid([0.0, 0.0]));
        assert_eq!(
            normals_from_height(&[], 0, 3, 1.0, Addressing::Wrap).unwrap_err(),
            NormalMapError::Empty {
                width: 0,
                height: 3
            }
        );
        assert_eq!(
            normals_from_height(&[0.0; 5], 2, 3, 1.0, Addressing::Wrap).unwrap_err(),
            NormalMapError::SizeMismatch {
                expected: 6,
                got: 5
            }
        );
    }
}
