//! A tangent-space normal map in texel space (DESIGN.md §2).
//!
//! Texel `(i, j)` is column `i`, row `j`, rows counted from the top of the image as stored;
//! its value sits at the texel centre `(i + 0.5, j + 0.5)`. A texel holds either a valid
//! normal, stored as its projection `s = (nx, ny) / |n|` on the unit disk, or ⊥ (invalid).

use std::fmt;

/// How positions outside `[0, W) × [0, H)` are mapped back onto the map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Addressing {
    /// The map repeats (the default).
    #[default]
    Wrap,
    /// Coordinates are clamped to the edge texels.
    Clamp,
}

/// One texel: its normal projected onto the unit disk, or ⊥.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Texel {
    /// A valid normal, `(s, t) = (nx, ny) / |n|` with `s² + t² < 1`.
    Valid([f32; 2]),
    /// An invalid normal (non-finite, `|n| < 1e-6`, or `nz ≤ 0`).
    Invalid,
}

/// Why a normal map could not be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NormalMapError {
    /// Width or height is zero.
    Empty { width: usize, height: usize },
    /// The number of texels given does not match `width × height`.
    SizeMismatch { expected: usize, got: usize },
}

impl fmt::Display for NormalMapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NormalMapError::Empty { width, height } => {
                write!(f, "normal map has zero size ({width}×{height})")
            }
            NormalMapError::SizeMismatch { expected, got } => {
                write!(f, "normal map needs {expected} texels, got {got}")
            }
        }
    }
}

impl std::error::Error for NormalMapError {}

/// Decodes one tangent-space normal as DESIGN.md §2 states: normalised, ⊥ when any component
/// is not finite, `|n| < 1e-6`, or `nz ≤ 0`.
pub fn decode_normal(n: [f32; 3]) -> Texel {
    let [x, y, z] = n.map(f64::from);
    if !(x.is_finite() && y.is_finite() && z.is_finite()) {
        return Texel::Invalid;
    }
    let len = (x * x + y * y + z * z).sqrt();
    if len < 1e-6 || z <= 0.0 {
        return Texel::Invalid;
    }
    let (s, t) = (x / len, y / len);
    // Keep the projection strictly inside the disk even after rounding to f32.
    let r2 = s * s + t * t;
    let max_r = 1.0 - 1e-6;
    let scale = if r2 > max_r * max_r {
        max_r / r2.sqrt()
    } else {
        1.0
    };
    Texel::Valid([(s * scale) as f32, (t * scale) as f32])
}

/// A W×H map of decoded texels with an addressing mode.
#[derive(Clone, Debug)]
pub struct NormalMap {
    width: usize,
    height: usize,
    texels: Vec<Texel>,
    addressing: Addressing,
    invalid: usize,
}

impl NormalMap {
    /// Builds a map from already decoded texels, row-major from the top row.
    pub fn from_texels(
        width: usize,
        height: usize,
        texels: Vec<Texel>,
        addressing: Addressing,
    ) -> Result<Self, NormalMapError> {
        if width == 0 || height == 0 {
            return Err(NormalMapError::Empty { width, height });
        }
        if texels.len() != width * height {
            return Err(NormalMapError::SizeMismatch {
                expected: width * height,
                got: texels.len(),
            });
        }
        let invalid = texels
            .iter()
            .filter(|t| matches!(t, Texel::Invalid))
            .count();
        Ok(NormalMap {
            width,
            height,
            texels,
            addressing,
            invalid,
        })
    }

    /// Builds a map from raw 3-D normals (decoded with [`decode_normal`]), row-major from the
    /// top row.
    pub fn from_normals(
        width: usize,
        height: usize,
        normals: &[[f32; 3]],
        addressing: Addressing,
    ) -> Result<Self, NormalMapError> {
        if normals.len() != width * height {
            return Err(NormalMapError::SizeMismatch {
                expected: width * height,
                got: normals.len(),
            });
        }
        let texels = normals.iter().map(|&n| decode_normal(n)).collect();
        Self::from_texels(width, height, texels, addressing)
    }

    /// Builds a map from a function of the texel index `(i, j)` returning a 3-D normal.
    pub fn from_fn(
        width: usize,
        height: usize,
        addressing: Addressing,
        mut f: impl FnMut(usize, usize) -> [f32; 3],
    ) -> Result<Self, NormalMapError> {
        let mut texels = Vec::with_capacity(width * height);
        for j in 0..height {
            for i in 0..width {
                texels.push(decode_normal(f(i, j)));
            }
        }
        Self::from_texels(width, height, texels, addressing)
    }

    /// Width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The addressing mode.
    pub fn addressing(&self) -> Addressing {
        self.addressing
    }

    /// Returns the same map with another addressing mode.
    pub fn with_addressing(mut self, addressing: Addressing) -> Self {
        self.addressing = addressing;
        self
    }

    /// Number of ⊥ texels.
    pub fn invalid_count(&self) -> usize {
        self.invalid
    }

    /// All texels, row-major from the top row.
    pub fn texels(&self) -> &[Texel] {
        &self.texels
    }

    /// The texel at integer index `(i, j)`, which may lie outside the map: it is wrapped or
    /// clamped by the addressing mode.
    #[inline]
    pub fn texel(&self, i: i64, j: i64) -> Texel {
        self.texels[self.row(j) * self.width + self.column(i)]
    }

    /// The in-map column of integer index `i` under the addressing mode.
    #[inline]
    pub fn column(&self, i: i64) -> usize {
        Self::address(i, self.width, self.addressing)
    }

    /// The in-map row of integer index `j` under the addressing mode.
    #[inline]
    pub fn row(&self, j: i64) -> usize {
        Self::address(j, self.height, self.addressing)
    }

    /// The texel at in-map column `i` and row `j` (from [`Self::column`], [`Self::row`]).
    #[inline]
    pub fn texel_at(&self, i: usize, j: usize) -> Texel {
        self.texels[j * self.width + i]
    }

    #[inline]
    fn address(i: i64, n: usize, addressing: Addressing) -> usize {
        let n = n as i64;
        (match addressing {
            // Most lookups are inside the map: skip the division there.
            Addressing::Wrap if (0..n).contains(&i) => i,
            Addressing::Wrap => i.rem_euclid(n),
            Addressing::Clamp => i.clamp(0, n - 1),
        }) as usize
    }
}
