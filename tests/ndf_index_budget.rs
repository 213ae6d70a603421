//! The normal index's memory budget (process-wide, so this file holds one test): under any
//! budget the answers are those of an unbounded index, and the tiles kept never exceed it.

use glam::{DMat2, DVec2};
use glints::ndf::map::index::{index_memory_budget, index_memory_kept, set_index_memory_budget};
use glints::ndf::procedural::{generate, SurfaceKind};
use glints::ndf::{ExactEvaluator, Footprint, PndfConfig, PndfEvaluator, PndfQuery};
use std::sync::Arc;

fn answers(map: &Arc<glints::ndf::NormalMap>) -> Vec<f64> {
    let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
    let mut out = Vec::new();
    for k in 0..40 {
        let c = DVec2::new(7.3 + 11.1 * k as f64, 3.9 + 5.7 * k as f64);
        let fp = Footprint::new(c, DMat2::from_diagonal(DVec2::new(9.0, 4.0))).unwrap();
        for s in [DVec2::ZERO, DVec2::new(0.05, -0.03), DVec2::new(-0.1, 0.08)] {
            out.push(exact.eval(&PndfQuery {
                footprint: fp,
                s,
                sigma_r: 0.01,
            }));
        }
    }
    out
}

#[test]
fn index_budget_bounds_kept_tiles_and_keeps_answers() {
    let map = Arc::new(generate(SurfaceKind::Bumps, 256, 256, 4));
    assert_eq!(index_memory_budget(), usize::MAX);
    let free = answers(&map);
    assert!(free.iter().any(|&d| d > 1.0), "the queries see glints");
    assert_eq!(
        index_memory_kept(),
        0,
        "the evaluator's index was dropped with it"
    );
    for budget in [0usize, 3000, 20_000] {
        set_index_memory_budget(budget);
        let bounded = answers(&map);
        assert_eq!(bounded, free, "budget {budget}");
        assert_eq!(index_memory_kept(), 0);
        // While an index lives, what it keeps stays within the budget.
        let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
        let fp = Footprint::new(
            DVec2::splat(128.0),
            DMat2::from_diagonal(DVec2::splat(400.0)),
        )
        .unwrap();
        exact.eval(&PndfQuery {
            footprint: fp,
            s: DVec2::ZERO,
            sigma_r: 0.01,
        });
        let kept = index_memory_kept();
        assert!(kept <= budget, "kept {kept} > budget {budget}");
        if budget == 20_000 {
            assert!(kept > 0, "a budget of {budget} bytes keeps some tiles");
        }
    }
    set_index_memory_budget(usize::MAX);
    // The C call as docs/c-api.md shows it: a budget in bytes, the bytes kept returned;
    // UINT64_MAX lifts the bound.
    let exact = ExactEvaluator::new(map.clone(), PndfConfig::default()).unwrap();
    exact.eval(&PndfQuery {
        footprint: Footprint::new(DVec2::splat(60.0), DMat2::IDENTITY).unwrap(),
        s: DVec2::ZERO,
        sigma_r: 0.01,
    });
    let kept = glints::capi::glints_set_index_memory_budget(256 << 20);
    assert_eq!(kept as usize, index_memory_kept());
    assert!(kept > 0);
    assert_eq!(index_memory_budget(), 256 << 20);
    glints::capi::glints_set_index_memory_budget(u64::MAX);
    assert_eq!(index_memory_budget(), usize::MAX);
}
