//! Structure-aware P-NDF queries: a tiny map whose texels (NaN, ⊥, out-of-disk values
//! included) come from the input, any footprint the `Footprint` constructor accepts (huge,
//! tiny, 1e300-anisotropic, rotated), any roughness and half vector. Every method must answer
//! finite and ≥ 0, and in bounded time (libFuzzer's `-timeout` catches hangs).
//!
//! Run: `cargo +nightly fuzz run pndf_query -- -timeout=10 -runs=1000000`.

#![no_main]

use glam::{DMat2, DVec2};
use glints::ndf::{method, Addressing, Footprint, Method, MethodOptions, NormalMap, PndfQuery};
use libfuzzer_sys::fuzz_target;
use std::sync::Arc;

/// Reads little-endian values off the input, zero once it runs out.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let (v, rest) = self.0.split_first().map_or((0, &[][..]), |(v, r)| (*v, r));
        self.0 = rest;
        v
    }
    fn f64(&mut self) -> f64 {
        let mut b = [0u8; 8];
        for x in &mut b {
            *x = self.u8();
        }
        f64::from_le_bytes(b)
    }
    fn f32(&mut self) -> f32 {
        let mut b = [0u8; 4];
        for x in &mut b {
            *x = self.u8();
        }
        f32::from_le_bytes(b)
    }
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let w = 1 + (b.u8() % 6) as usize;
    let h = 1 + (b.u8() % 6) as usize;
    let addressing = if b.u8() % 2 == 0 {
        Addressing::Wrap
    } else {
        Addressing::Clamp
    };
    let normals: Vec<[f32; 3]> = (0..w * h).map(|_| [b.f32(), b.f32(), b.f32()]).collect();
    let Ok(map) = NormalMap::from_normals(w, h, &normals, addressing) else {
        return;
    };
    let map = Arc::new(map);
    let center = DVec2::new(b.f64(), b.f64());
    let (xx, xy, yy) = (b.f64(), b.f64(), b.f64());
    let Ok(footprint) = Footprint::new(
        center,
        DMat2::from_cols(DVec2::new(xx, xy), DVec2::new(xy, yy)),
    ) else {
        return;
    };
    let sigma_r = b.f64();
    let s = DVec2::new(b.f64(), b.f64());
    let q = PndfQuery {
        footprint,
        sigma_r,
        s,
    };
    let options = MethodOptions {
        reference_samples: 64,
        ..MethodOptions::default()
    };
    for m in [
        Method::Exact,
        Method::Yan14,
        Method::Smooth,
        Method::Lod,
        Method::Auto,
        Method::Reference,
    ] {
        let ev = method::build(m, map.clone(), &options).expect("default options build");
        let v = ev.eval(&q);
        assert!(
            v.is_finite() && v >= 0.0,
            "{m}: {v} for {q:?} on {w}×{h} {addressing:?}"
        );
    }
});
