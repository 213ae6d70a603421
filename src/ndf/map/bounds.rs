//! Min–max bounds of a map's texel normals over any box of texels (docs/design.md §5.5): a
//! pyramid whose finest stored level has nodes of 16 texels per side, read by `auto` to bound
//! the normals a footprint can see.

use crate::ndf::normal_map::{Addressing, NormalMap, Texel, BLOCK};
use std::sync::Arc;

/// Min–max bounds of a box of texels: `[lo_s, lo_t, hi_s, hi_t]` over its valid texels (empty:
/// `lo > hi`) and whether any texel is invalid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Bounds {
    /// Lower corner `(s, t)` over the valid texels.
    pub(crate) lo: [f32; 2],
    /// Upper corner.
    pub(crate) hi: [f32; 2],
    /// Whether any texel is invalid (⊥).
    pub(crate) any_invalid: bool,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        lo: [f32::INFINITY; 2],
        hi: [f32::NEG_INFINITY; 2],
        any_invalid: false,
    };

    fn merge(self, o: Bounds) -> Bounds {
        Bounds {
            lo: [self.lo[0].min(o.lo[0]), self.lo[1].min(o.lo[1])],
            hi: [self.hi[0].max(o.hi[0]), self.hi[1].max(o.hi[1])],
            any_invalid: self.any_invalid || o.any_invalid,
        }
    }
}

/// The finest stored level of [`NormalBounds`]: nodes of `2^4 = 16` texels per side.
const FIRST_BOUNDS_LEVEL: usize = 4;
const _: () = assert!(1 << FIRST_BOUNDS_LEVEL == BLOCK);

/// Ranges at most this many texels per side are bounded by reading their texels.
const SCAN_SPAN: i64 = 16;

/// A min–max pyramid of texel normals: level `l` node `(i, j)` bounds texels
/// `[i·2^l, (i+1)·2^l) × [j·2^l, (j+1)·2^l)` clipped to the map (no wrap inside a node).
/// Levels from [`FIRST_BOUNDS_LEVEL`] up are stored (about 0.1 byte per texel); a range of at
/// most [`SCAN_SPAN`] texels per side reads its texels instead.
#[derive(Clone, Debug)]
pub struct NormalBounds {
    map: Arc<NormalMap>,
    /// `(width, height, nodes)` of levels [`FIRST_BOUNDS_LEVEL`] and up.
    levels: Vec<(usize, usize, Vec<Bounds>)>,
    addressing: Addressing,
}

impl Bounds {
    fn of(t: Texel) -> Bounds {
        match t {
            Texel::Valid([s, t]) => Bounds {
                lo: [s, t],
                hi: [s, t],
                any_invalid: false,
            },
            Texel::Invalid => Bounds {
                any_invalid: true,
                ..Bounds::EMPTY
            },
        }
    }
}

impl NormalBounds {
    /// Builds the pyramid of `map` (rows of the finest stored level in parallel).
    pub fn new(map: Arc<NormalMap>) -> Self {
        use rayon::prelude::*;
        // A node of the finest stored level is one storage block of the map.
        let (nw, nh) = map.blocks();
        let mut base = vec![Bounds::EMPTY; nw * nh];
        base.par_chunks_mut(nw).enumerate().for_each(|(nj, row)| {
            let mut texels = [Texel::Invalid; BLOCK * BLOCK];
            for (ni, out) in row.iter_mut().enumerate() {
                let (bw, bh) = map.block_texels(ni, nj, &mut texels);
                *out = texels
                    .chunks(BLOCK)
                    .take(bh)
                    .flat_map(|r| &r[..bw])
                    .fold(Bounds::EMPTY, |b, &t| b.merge(Bounds::of(t)));
            }
        });
        let mut levels = vec![(nw, nh, base)];
        while let Some((w, h, prev)) = levels.last().filter(|(w, h, _)| *w > 1 || *h > 1) {
            let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
            let mut next = Vec::with_capacity(nw * nh);
            for j in 0..nh {
                for i in 0..nw {
                    let mut b = Bounds::EMPTY;
                    for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let (x, y) = (2 * i + di, 2 * j + dj);
                        if x < *w && y < *h {
                            b = b.merge(prev[y * w + x]);
                        }
                    }
                    next.push(b);
                }
            }
            levels.push((nw, nh, next));
        }
        let addressing = map.addressing();
        NormalBounds {
            map,
            levels,
            addressing,
        }
    }

    /// Bytes held by the pyramid.
    pub fn memory_bytes(&self) -> usize {
        self.levels
            .iter()
            .map(|(_, _, v)| v.len() * std::mem::size_of::<Bounds>())
            .sum()
    }

    /// Bounds of the texels `[x0, x1] × [y0, y1]` (inclusive, any integers; wrapped or clamped
    /// per the map's addressing). Conservative: may include a few texels more.
    pub(crate) fn range(&self, x: (i64, i64), y: (i64, i64)) -> Bounds {
        let (w, h) = (self.map.width(), self.map.height());
        if x.1 - x.0 < SCAN_SPAN && y.1 - y.0 < SCAN_SPAN && x.1 >= x.0 && y.1 >= y.0 {
            let mut b = Bounds::EMPTY;
            for j in y.0..=y.1 {
                for i in x.0..=x.1 {
                    b = b.merge(Bounds::of(self.map.texel(i, j)));
                }
            }
            return b;
        }
        let span = (x.1 - x.0 + 1).max(y.1 - y.0 + 1).max(1) as u64;
        // Nodes of at least a quarter of the span: at most 5 per axis (6 if wrapped).
        let level = (span.next_power_of_two().trailing_zeros() as usize)
            .saturating_sub(2)
            .clamp(
                FIRST_BOUNDS_LEVEL,
                FIRST_BOUNDS_LEVEL + self.levels.len() - 1,
            );
        let xs = self.node_runs(x, w, level);
        let ys = self.node_runs(y, h, level);
        let (lw, _, nodes) = &self.levels[level - FIRST_BOUNDS_LEVEL];
        let mut b = Bounds::EMPTY;
        for &(j0, j1) in ys.iter().flatten() {
            for jn in j0..=j1 {
                for &(i0, i1) in xs.iter().flatten() {
                    for i in i0..=i1 {
                        b = b.merge(nodes[jn * lw + i]);
                    }
                }
            }
        }
        b
    }

    /// The node index runs at `level` covering texel indices `[a, b]` along an axis of `n`
    /// texels: at most two runs (a wrapped range splits at the map edge).
    fn node_runs(&self, (a, b): (i64, i64), n: usize, level: usize) -> [Option<(usize, usize)>; 2] {
        let n = n as i64;
        let node = |t: i64| (t >> level) as usize;
        if b - a + 1 >= n {
            return [Some((0, node(n - 1))), None];
        }
        match self.addressing {
            Addressing::Clamp => {
                let (a, b) = (a.clamp(0, n - 1), b.clamp(0, n - 1));
                [Some((node(a), node(b))), None]
            }
            Addressing::Wrap => {
                let (wa, wb) = (a.rem_euclid(n), b.rem_euclid(n));
                if wa <= wb {
                    [Some((node(wa), node(wb))), None]
                } else {
                    [Some((node(wa), node(n - 1))), Some((0, node(wb)))]
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::procedural::{generate, SurfaceKind};

    #[test]
    fn normal_bounds_cover_brute_force_ranges() {
        for (w, h, addressing) in [
            (37, 20, Addressing::Wrap),
            (32, 32, Addressing::Clamp),
            (1, 1, Addressing::Wrap),
        ] {
            let map = generate(SurfaceKind::Bumps, w, h, 3).with_addressing(addressing);
            let nb = NormalBounds::new(Arc::new(map.clone()));
            for (x, y) in [
                ((-3, 5), (2, 9)),
                ((30, 44), (-7, -1)),
                ((0, 0), (0, 0)),
                ((-100, 100), (4, 4)),
            ] {
                let b = nb.range(x, y);
                let mut want = Bounds::EMPTY;
                for j in y.0..=y.1 {
                    for i in x.0..=x.1 {
                        if let Texel::Valid([s, t]) = map.texel(i, j) {
                            want = want.merge(Bounds {
                                lo: [s, t],
                                hi: [s, t],
                                any_invalid: false,
                            });
                        }
                    }
                }
                assert!(
                    b.lo[0] <= want.lo[0] && b.lo[1] <= want.lo[1],
                    "{w}x{h} {x:?} {y:?}"
                );
                assert!(
                    b.hi[0] >= want.hi[0] && b.hi[1] >= want.hi[1],
                    "{w}x{h} {x:?} {y:?}"
                );
                // Not the whole map unless the range is: the pyramid is local.
                if x.1 - x.0 < 8 && y.1 - y.0 < 8 && w > 16 {
                    let all = nb.range((0, w as i64 - 1), (0, h as i64 - 1));
                    assert!(b.hi[0] - b.lo[0] < all.hi[0] - all.lo[0]);
                }
            }
        }
    }
}
