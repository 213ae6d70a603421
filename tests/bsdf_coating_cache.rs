//! The rough coating's tables are computed once per distinct parameter set and shared: the
//! cached tables are a fresh computation's bit for bit, whatever the threads; two plastics
//! of equal index and interface build once and hold one table; another parameter set builds
//! its own, different one. One test: the process-wide build count is this binary's alone.

use glam::DVec3;
use glints::bsdf::plastic::coating_table_builds;
use glints::bsdf::{Coating, CoatingTables, Distribution, Microfacet, Plastic};
use std::sync::Arc;

fn tables(p: &Plastic) -> &Arc<CoatingTables> {
    match p.coating() {
        Coating::Rough { tables } => tables,
        Coating::Smooth => panic!("not a rough coating"),
    }
}

fn bits(t: &CoatingTables) -> Vec<u64> {
    t.transmittance
        .iter()
        .chain([&t.internal_reflectance])
        .map(|v| v.to_bits())
        .collect()
}

#[test]
fn coating_tables_are_built_once_per_parameter_set_and_shared() {
    let ggx = Microfacet {
        distribution: Distribution::Ggx,
        alpha: 0.137,
    };
    let eta = 1.52 / 1.000277;
    let before = coating_table_builds();
    let red = Plastic::rough(eta, ggx, DVec3::new(0.8, 0.1, 0.1), false).unwrap();
    let blue = Plastic::rough(eta, ggx, DVec3::new(0.1, 0.1, 0.8), true).unwrap();
    assert_eq!(
        coating_table_builds(),
        before + 1,
        "equal parameters build once"
    );
    assert!(Arc::ptr_eq(tables(&red), tables(&blue)));
    assert_eq!(CoatingTables::shared(eta, &ggx), *tables(&red));
    assert_eq!(coating_table_builds(), before + 1);

    // The cached tables are a fresh computation's, on any number of threads.
    let fresh = CoatingTables::compute(eta, &ggx);
    assert_eq!(bits(&fresh), bits(tables(&red)));
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| CoatingTables::compute(eta, &ggx));
    assert_eq!(bits(&one_thread), bits(&fresh));
    assert_eq!(red.internal_reflectance(), fresh.internal_reflectance);
    assert_eq!(
        coating_table_builds(),
        before + 1,
        "compute does not touch the cache"
    );

    // Another parameter set (the distribution, α or η) builds its own, different tables.
    let beckmann = Microfacet {
        distribution: Distribution::Beckmann,
        ..ggx
    };
    let rougher = Microfacet { alpha: 0.3, ..ggx };
    for (k, (eta, mf)) in [(eta, beckmann), (eta, rougher), (1.6, ggx)]
        .into_iter()
        .enumerate()
    {
        let other = Plastic::rough(eta, mf, DVec3::splat(0.5), false).unwrap();
        assert_eq!(coating_table_builds(), before + 2 + k);
        assert!(!Arc::ptr_eq(tables(&other), tables(&red)));
        assert_ne!(bits(tables(&other)), bits(&fresh), "{mf:?}, η {eta}");
        assert_eq!(
            bits(tables(&other)),
            bits(&CoatingTables::compute(eta, &mf))
        );
    }
}
