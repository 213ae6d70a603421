//! Preview tone mapping: what the PNG shows of a linear image (the EXR stays linear).

use std::str::FromStr;

/// A curve from linear radiance (after the exposure scale) to display `[0, 1]`, applied to
/// each channel before the sRGB transfer function.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Tonemap {
    /// `min(max(x, 0), 1)`: the PNG as written without tone mapping.
    #[default]
    Clamp,
    /// The ACES filmic curve fitted by Narkowicz (2015, "ACES Filmic Tone Mapping Curve"):
    /// `x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)`, clamped to `[0, 1]`; no input scale.
    Aces,
    /// Reinhard et al. (2002), simple form: `x / (1 + x)`.
    Reinhard,
}

impl Tonemap {
    /// The display value of one linear channel value `x` (negative and NaN give 0, +∞ 1).
    pub fn apply(self, x: f32) -> f32 {
        let x = x.max(0.0); // NaN → 0
        match self {
            Tonemap::Clamp => x.min(1.0),
            Tonemap::Aces if x.is_finite() => {
                ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
            }
            Tonemap::Reinhard if x.is_finite() => x / (1.0 + x),
            _ => 1.0,
        }
    }
}

impl FromStr for Tonemap {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "clamp" => Ok(Tonemap::Clamp),
            "aces" => Ok(Tonemap::Aces),
            "reinhard" => Ok(Tonemap::Reinhard),
            _ => Err(format!("'{s}' is not a tone map (clamp, aces, reinhard)")),
        }
    }
}

/// Largest `|EV|` of an exposure.
pub const MAX_EXPOSURE_EV: f64 = 64.0;

/// `rgb` scaled by `2^exposure_ev` and mapped by `tonemap`, for the PNG. With 0 EV and
/// [`Tonemap::Clamp`] the PNG encoder sees the same values as without (bit-identical PNG).
pub fn preview(rgb: &[f32], exposure_ev: f64, tonemap: Tonemap) -> Vec<f32> {
    let scale = exposure_ev.exp2() as f32;
    rgb.iter().map(|&v| tonemap.apply(v * scale)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_at_known_points() {
        assert_eq!(Tonemap::Clamp.apply(0.25), 0.25);
        assert_eq!(Tonemap::Clamp.apply(3.0), 1.0);
        assert_eq!(Tonemap::Reinhard.apply(1.0), 0.5);
        assert_eq!(Tonemap::Reinhard.apply(f32::INFINITY), 1.0);
        // ACES fit at 1: 2.54 / 3.16.
        assert!((Tonemap::Aces.apply(1.0) - 2.54 / 3.16).abs() < 1e-6);
        assert_eq!(Tonemap::Aces.apply(1e6), 1.0);
        for t in [Tonemap::Clamp, Tonemap::Aces, Tonemap::Reinhard] {
            assert_eq!(t.apply(f32::NAN), 0.0);
            assert_eq!(t.apply(-1.0), 0.0);
        }
        assert_eq!(preview(&[0.5, 2.0], 1.0, Tonemap::Clamp), vec![1.0, 1.0]);
        assert_eq!(preview(&[0.5], -1.0, Tonemap::Clamp), vec![0.25]);
    }
}
