//! Results are bit-identical for the same input and the same thread count, on problems large
//! enough for the parallel double phase (`Info::parallel`; statuses.rs covers `threads(1)` on
//! small ones).

mod common;

use common::sdplib;
use sdp_core::{solve, BlockMatrix, BlockValue, Settings, Solution};

fn bits(m: &BlockMatrix) -> Vec<u64> {
    m.blocks
        .iter()
        .flat_map(|b| match b {
            BlockValue::Dense(a) => {
                let n = a.nrows();
                (0..n)
                    .flat_map(|j| (0..n).map(move |i| a[(i, j)].to_bits()))
                    .collect::<Vec<_>>()
            }
            BlockValue::Diag(d) => d.iter().map(|v| v.to_bits()).collect(),
        })
        .collect()
}

fn assert_bit_identical(name: &str, a: &Solution, b: &Solution) {
    assert_eq!(a.status, b.status, "{name}");
    assert_eq!(a.info.iterations, b.info.iterations, "{name}");
    let xa: Vec<u64> = a.x.iter().map(|v| v.to_bits()).collect();
    let xb: Vec<u64> = b.x.iter().map(|v| v.to_bits()).collect();
    assert_eq!(xa, xb, "{name}: x differs");
    assert_eq!(bits(&a.dual), bits(&b.dual), "{name}: Y differs");
    assert_eq!(
        bits(&a.primal_slack),
        bits(&b.primal_slack),
        "{name}: X differs"
    );
    assert_eq!(a.primal_objective.to_bits(), b.primal_objective.to_bits());
    assert_eq!(a.dual_objective.to_bits(), b.dual_objective.to_bits());
    let da: Vec<u64> = a.info.dimacs.iter().map(|v| v.to_bits()).collect();
    let db: Vec<u64> = b.info.dimacs.iter().map(|v| v.to_bits()).collect();
    assert_eq!(da, db, "{name}: DIMACS measures differ");
    assert_eq!(a.info.schur_fallbacks, b.info.schur_fallbacks, "{name}");
}

/// control5 (its Schur complement ≈ 5.3e7 flops an iteration, so the double phase runs on the
/// threads; theta2 and arch0, used before, now run on one thread), three solves with two
/// threads.
#[test]
fn two_thread_solves_are_bit_identical() {
    let s = Settings::builder().threads(2).build().unwrap();
    let name = "control5.dat-s";
    let p = sdplib(name);
    let a = solve(&p, &s).unwrap();
    if std::thread::available_parallelism().map_or(1, |n| n.get()) > 1 {
        assert!(
            a.info.parallel,
            "{name}: the double phase must run on the threads"
        );
    }
    for _ in 0..2 {
        let b = solve(&p, &s).unwrap();
        assert_bit_identical(name, &a, &b);
    }
}

/// The double-double end game on two threads (its Schur columns shared among them) gives the
/// answer of one thread to the last bit: control3 (its end game's iteration cost ≈ 3e6
/// multiply-adds, above the threads' 1e6) and qap6 (≈ 6e6), which end in 3 and 21
/// double-double iterations, and whose double phases run on one thread either way
/// (`Info::parallel`; control5, used before, now runs its double phase on the threads, whose
/// sums round differently).
#[test]
fn end_game_on_two_threads_is_the_sequential_one() {
    let one = Settings::builder().threads(1).build().unwrap();
    let two = Settings::builder().threads(2).build().unwrap();
    for name in ["control3.dat-s", "qap6.dat-s"] {
        let p = sdplib(name);
        let a = solve(&p, &one).unwrap();
        assert!(
            a.info.extended_iterations > 0,
            "{name}: the end game must run for this test to mean anything"
        );
        let b = solve(&p, &two).unwrap();
        assert!(
            !b.info.parallel,
            "{name}: the double phase must be sequential for the end games to be compared"
        );
        assert_bit_identical(name, &a, &b);
    }
}

/// More threads than cores run on as many workers as there are cores, with the same answer
/// (5,000 requested started 5,000 threads before: 18.5 s for control1's 4 ms).
#[test]
fn more_threads_than_cores_give_the_same_answer() {
    let p = sdplib("control1.dat-s");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let many = Settings::builder().threads(5000).build().unwrap();
    let these = Settings::builder().threads(cores).build().unwrap();
    let a = solve(&p, &many).unwrap();
    let b = solve(&p, &these).unwrap();
    assert_bit_identical("control1", &a, &b);
}

/// A solve that ends in the double-double end game without reaching the tolerances
/// (hinf5: `reduced_accuracy`) stops by its stall rule and budgets from operation counts,
/// not the clock, so even the iteration count repeats (with the former wall-clock budget it
/// was 57 instead of 59 once under the load of parallel tests); and so does a warm-started
/// solve.
#[test]
fn end_game_and_warm_start_solves_repeat_exactly() {
    let s = Settings::builder()
        .threads(1)
        .keep_warm_start(true)
        .build()
        .unwrap();
    let p = sdplib("hinf5.dat-s");
    let a = solve(&p, &s).unwrap();
    assert_eq!(a.status, sdp_core::Status::ReducedAccuracy);
    assert!(
        a.info.iterations < s.max_iterations,
        "stopped by the iteration limit, not by the stall rule"
    );
    // hinf5's double phase stalls near 1e-6 and the end game takes over (README).
    assert!(
        a.info.extended_iterations > 0 && a.info.extended_iterations < a.info.iterations,
        "{} of {} iterations in double-double",
        a.info.extended_iterations,
        a.info.iterations
    );
    // truss1 is solved in double precision.
    let t = solve(&sdplib("truss1.dat-s"), &s).unwrap();
    assert_eq!(t.status, sdp_core::Status::Optimal);
    assert_eq!(t.info.extended_iterations, 0);
    for _ in 0..3 {
        assert_bit_identical("hinf5", &a, &solve(&p, &s).unwrap());
    }
    let start = a.warm_start.clone().expect("kept");
    let q = sdplib("hinf1.dat-s");
    // hinf1 has another structure (m = 13 as well, blocks 4 4 6 against 5 5 6 —
    // hinf4 has hinf5's): the start is refused with an error.
    assert!(sdp_core::solve_from(&q, &s, &start).is_err());
    let w = sdp_core::solve_from(&p, &s, &start).unwrap();
    for _ in 0..2 {
        assert_bit_identical(
            "hinf5 warm",
            &w,
            &sdp_core::solve_from(&p, &s, &start).unwrap(),
        );
    }
}
