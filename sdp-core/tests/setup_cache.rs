//! [`SetupCache`]: re-solves of problems with the same structure re-use the kept set-up and
//! give, bit for bit, the answers of fresh solves; a change of the nonzero pattern rebuilds
//! it (and still gives the fresh answers).

use sdp_core::sdpa::read_file;
use sdp_core::{solve, solve_from, Problem, ProblemBuilder, Settings, SetupCache, Solution};
use std::path::Path;

fn shared(path: &str) -> Problem {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared")
        .join(path);
    read_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[path = "support/edit.rs"]
mod support_edit;

/// `p` with every entry of `F_matrix` passed through `f` (`None` drops it) and `extra`
/// entries `(matrix, block, row, col, value)` added.
fn edit(
    p: &Problem,
    f: impl Fn(usize, usize, usize, usize, f64) -> Option<f64>,
    extra: &[(usize, usize, usize, usize, f64)],
) -> Problem {
    support_edit::edit(p, 1.0, f, extra)
}

/// The same answer to the last bit: `x`, status, iterations, the DIMACS errors and both
/// matrices.
fn assert_same(a: &Solution, b: &Solution, what: &str) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.x), bits(&b.x), "{what}: x");
    assert_eq!(a.status, b.status, "{what}: status");
    assert_eq!(a.info.iterations, b.info.iterations, "{what}: iterations");
    assert_eq!(bits(&a.info.dimacs), bits(&b.info.dimacs), "{what}: DIMACS");
    assert_eq!(
        format!("{:?}{:?}", a.primal_slack, a.dual),
        format!("{:?}{:?}", b.primal_slack, b.dual),
        "{what}: X, Y"
    );
}

#[test]
fn same_pattern_reuses_the_set_up_and_matches_fresh_solves() {
    let settings = Settings::default();
    for file in ["sdplib/control1.dat-s", "paper-lmis/thm1_n4_R1.dat-s"] {
        let p = shared(file);
        let mut cache = SetupCache::new();
        assert_same(
            &cache.solve(&p, &settings).unwrap(),
            &solve(&p, &settings).unwrap(),
            file,
        );
        // New values at the same positions: every entry of F₂ and of F₀ scaled.
        for (k, s) in [1.01, 0.9, 1.2].into_iter().enumerate() {
            let q = edit(
                &p,
                |m, _, _, _, v| Some(if m == 0 || m == 2 { s * v } else { v }),
                &[],
            );
            let cached = cache.solve(&q, &settings).unwrap();
            assert_eq!((cache.builds(), cache.reuses()), (1, k + 1), "{file}");
            assert_same(&cached, &solve(&q, &settings).unwrap(), file);
        }
    }
}

#[test]
fn changed_pattern_rebuilds_and_matches_fresh_solves() {
    let settings = Settings::default();
    let p = shared("sdplib/control1.dat-s");
    let mut cache = SetupCache::new();
    cache.solve(&p, &settings).unwrap();
    // An entry of F₁ becomes zero.
    let first = p.entries(1)[0];
    let gone = edit(
        &p,
        |m, b, r, c, v| (m != 1 || (b, r, c) != (first.block, first.row, first.col)).then_some(v),
        &[],
    );
    let cached = cache.solve(&gone, &settings).unwrap();
    assert_eq!((cache.builds(), cache.reuses()), (2, 0));
    assert_same(&cached, &solve(&gone, &settings).unwrap(), "entry gone");
    // It comes back (a new nonzero for the kept set-up), with another value.
    let back = edit(
        &p,
        |m, b, r, c, v| {
            let at = (m, b, r, c) == (1, first.block, first.row, first.col);
            Some(if at { 2.0 * v } else { v })
        },
        &[],
    );
    let cached = cache.solve(&back, &settings).unwrap();
    assert_eq!((cache.builds(), cache.reuses()), (3, 0));
    assert_same(&cached, &solve(&back, &settings).unwrap(), "entry back");
    // Then the same pattern again: re-used.
    let cached = cache.solve(&p, &settings).unwrap();
    assert_eq!((cache.builds(), cache.reuses()), (3, 1));
    assert_same(&cached, &solve(&p, &settings).unwrap(), "original");
}

#[test]
fn warm_started_resolves_match_uncached_ones() {
    let settings = Settings::builder().keep_warm_start(true).build().unwrap();
    let p = shared("paper-lmis/thm1_n4_R1.dat-s");
    let mut cache = SetupCache::new();
    let mut start = cache.solve(&p, &settings).unwrap().warm_start.unwrap();
    for s in [1.001, 1.002, 1.004] {
        let q = edit(
            &p,
            |m, _, _, _, v| Some(if m == 3 { s * v } else { v }),
            &[],
        );
        let cached = cache.solve_from(&q, &settings, &start).unwrap();
        let plain = solve_from(&q, &settings, &start).unwrap();
        assert_same(&cached, &plain, "warm");
        assert_eq!(cached.info.warm_started, plain.info.warm_started);
        start = cached.warm_start.unwrap();
    }
    assert!(cache.reuses() >= 3, "{cache:?}");
    assert_eq!(cache.builds(), 1);
}
