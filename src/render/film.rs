//! An RGB f32 film with per-pixel sample statistics.

/// `width × height` RGB pixels, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    pub width: usize,
    pub height: usize,
    /// Pixel means (linear RGB).
    pub rgb: Vec<[f32; 3]>,
    /// Variance of each pixel mean (sample variance / samples; 0 with one sample).
    pub mean_variance: Vec<[f32; 3]>,
}

impl Film {
    /// A black film.
    pub fn new(width: usize, height: usize) -> Film {
        Film {
            width,
            height,
            rgb: vec![[0.0; 3]; width * height],
            mean_variance: vec![[0.0; 3]; width * height],
        }
    }

    /// Pixel `(x, y)`.
    pub fn pixel(&self, x: usize, y: usize) -> [f32; 3] {
        self.rgb[y * self.width + x]
    }

    /// Interleaved RGB values, as the image writers take them.
    pub fn interleaved(&self) -> Vec<f32> {
        self.rgb.iter().flatten().copied().collect()
    }

    /// `left` and `right` side by side (heights must match).
    pub fn side_by_side(left: &Film, right: &Film) -> Film {
        assert_eq!(
            left.height, right.height,
            "side-by-side films need equal heights"
        );
        let width = left.width + right.width;
        let mut out = Film::new(width, left.height);
        for y in 0..left.height {
            let row = y * width;
            out.rgb[row..row + left.width]
                .copy_from_slice(&left.rgb[y * left.width..(y + 1) * left.width]);
            out.rgb[row + left.width..row + width]
                .copy_from_slice(&right.rgb[y * right.width..(y + 1) * right.width]);
            out.mean_variance[row..row + left.width]
                .copy_from_slice(&left.mean_variance[y * left.width..(y + 1) * left.width]);
            out.mean_variance[row + left.width..row + width]
                .copy_from_slice(&right.mean_variance[y * right.width..(y + 1) * right.width]);
        }
        out
    }
}

/// A rectangle of film pixels: columns `x0..x1` of rows `y0..y1` (half-open).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelWindow {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl PixelWindow {
    /// Every pixel of a `width × height` film.
    pub fn full(width: usize, height: usize) -> PixelWindow {
        PixelWindow {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.x1.saturating_sub(self.x0)
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.y1.saturating_sub(self.y0)
    }

    /// Whether the window holds at least one pixel and lies inside a `width × height` film.
    pub fn fits(&self, width: usize, height: usize) -> bool {
        self.x0 < self.x1 && self.y0 < self.y1 && self.x1 <= width && self.y1 <= height
    }
}
