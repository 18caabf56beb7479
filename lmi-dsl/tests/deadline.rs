//! `Model::set_deadline`: the evaluation of the constraints, the lowering passes and the
//! SDP solve stop at the deadline with an `ErrorKind::TimeLimit` error that names the
//! stage (within 1.1 × the limit + 50 ms of wall time), and a deadline far away changes no
//! bit of the answer.
//!
//! Before the deadline existed, the model of `a_deadline_stops_the_evaluation_of_a_large_model`
//! took its full 0.5–1 s whatever the caller's time limit (the 24-state designs of
//! `synthesis` spent 3–4 s in it with a 1 s limit).

use std::time::{Duration, Instant};

use faer::Mat;
use lmi_dsl::prelude::*;

/// `minimise tr X` subject to `[X, B_k; B_kᵀ, I] ⪰ 0` (that is `X ⪰ B_k B_kᵀ`) for
/// `k = 1..=count`, `X` symmetric `n×n` and `B_k` `n×m`, and, when `w` is given,
/// `X ⪰ w·I` with `w` a parameter. Every constraint stores `n(n+1)/2` coefficients (a tile
/// or two each): evaluating and lowering them is most of the work.
fn add_constraints(
    m: &mut Model,
    x: Var,
    n: usize,
    cols: usize,
    count: usize,
) -> Result<(), LmiError> {
    for k in 0..count {
        let b = Mat::from_fn(n, cols, |i, j| {
            (((i * 7 + j * 3 + k * 11) % 17) as f64 - 8.0) / (8.0 * (n + cols) as f64)
        });
        m.add(format!("B[{}]", k + 1), lmi! { [ x, &b ; b.t(), I ] >= 0 })?;
    }
    m.minimize(tr(x))
}

fn model(n: usize, cols: usize, count: usize) -> (Model, Var) {
    let mut m = Model::new();
    let x = m.sym("X", n);
    add_constraints(&mut m, x, n, cols, count).expect("the model is well formed");
    (m, x)
}

/// The tests of this file take turns: each measures wall time against a bound of 50 ms
/// beyond the limit, and the test harness runs tests on parallel threads, so on the 2-core
/// CI machine one test's full evaluation (0.8–1.5 s) would run beside another's timed one
/// (as it did for two timing tests of `sdp-core` and `synthesis` on a loaded host,
/// 2026-12-21).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Takes this file's turn (see [`SERIAL`]); a test that panicked while holding it does not
/// stop the others.
fn turn() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// The smallest of `start`, `2 start`, `4 start`, … (at most `64 start`) constraints whose
/// work, timed by `work`, takes longer than `seconds`, and that time. A test of a deadline
/// needs work that outlasts its bound, and a fixed size did not on every host: 120
/// constraints lowered in 0.070 s on a quiet one (2026-12-21), under the 0.072 s bound of a
/// 20 ms limit, and failed the test that then could not tell a stop from a finish.
fn enough(start: usize, seconds: f64, mut work: impl FnMut(usize) -> f64) -> (usize, f64) {
    let mut count = start;
    loop {
        let t = work(count);
        if t > seconds || count >= 64 * start {
            return (count, t);
        }
        count *= 2;
    }
}

/// The bound of every test: 1.1 × the limit + 50 ms.
fn bound(limit: Duration) -> f64 {
    1.1 * limit.as_secs_f64() + 0.05
}

#[test]
fn a_deadline_stops_the_evaluation_of_a_large_model() {
    let _turn = turn();
    // (With the coefficients stored as tiles, 12 constraints of 30 + 90 rows took 6 ms
    // instead of 0.5–1 s: 200 constraints with 3,240 unknowns each take 0.8–1.5 s now.)
    let (n, cols) = (80, 10);
    let limit = Duration::from_millis(50);
    // Without a deadline: the whole evaluation and lowering, of as many constraints as it
    // takes to outlast four times the bound on this machine (see `enough`).
    let (count, full) = enough(200, 4.0 * bound(limit), |count| {
        let t0 = Instant::now();
        let (mut m, _) = model(n, cols, count);
        let p = m.problem().unwrap();
        let full = t0.elapsed().as_secs_f64();
        assert_eq!(p.num_vars(), n * (n + 1) / 2);
        full
    });
    // With one 50 ms away.
    let t0 = Instant::now();
    let mut m = Model::new();
    m.set_deadline(Some(t0 + limit));
    let x = m.sym("X", n);
    let res = add_constraints(&mut m, x, n, cols, count).and_then(|()| m.problem().map(drop));
    let elapsed = t0.elapsed().as_secs_f64();
    let err = res.expect_err(&format!("no error: the model took {elapsed} s"));
    eprintln!("{count} constraints: without a deadline {full:.3} s; with a {limit:?} deadline {elapsed:.3} s: {err}");
    assert!(
        full >= 4.0 * bound(limit),
        "the model must outlast the bound: {full} s"
    );
    assert_eq!(err.kind(), ErrorKind::TimeLimit, "{err}");
    assert!(
        err.to_string().contains("the time limit passed while"),
        "{err}"
    );
    // The constraint it stopped in is named.
    assert!(
        err.constraint().is_some_and(|c| c.starts_with("B[")),
        "{err}"
    );
    assert!(elapsed <= bound(limit), "{elapsed} s for a {limit:?} limit");
    // The constraints evaluated before the deadline are kept; the one it stopped in is not.
    let added = m.constraint_names().len();
    assert!(added < count, "{added} constraints were added");
    assert!(!m.constraint_names().contains(&err.constraint().unwrap()));
}

#[test]
fn a_deadline_stops_the_lowering_passes() {
    let _turn = turn();
    let (n, cols) = (60, 20);
    let limit = Duration::from_millis(20);
    // The whole lowering of a model with as many constraints as it takes to outlast the bound
    // by half again on this machine (see `enough`; 120 took 0.070 s once, under the bound
    // of 0.072 s, on a quiet host).
    let (count, full) = enough(120, 1.5 * bound(limit), |count| {
        let (mut m, _) = model(n, cols, count);
        let t1 = Instant::now();
        m.problem().unwrap();
        t1.elapsed().as_secs_f64()
    });
    let (mut m, _) = model(n, cols, count);
    // The constraints are evaluated; the lowering (usage, emission, compaction) is left.
    let t0 = Instant::now();
    m.set_deadline(Some(t0 + limit));
    let res = m.problem().map(drop);
    let elapsed = t0.elapsed().as_secs_f64();
    let err = res.expect_err(&format!("no error: the lowering took {elapsed} s"));
    // The stopped model lowers whole once the deadline is lifted.
    m.set_deadline(None);
    m.problem().unwrap();
    eprintln!("{count} constraints: lowering {full:.3} s; with a {limit:?} deadline {elapsed:.3} s: {err}");
    assert!(
        full > bound(limit),
        "the lowering must outlast the bound: {full} s"
    );
    assert_eq!(err.kind(), ErrorKind::TimeLimit, "{err}");
    assert!(err.to_string().contains("lowering"), "{err}");
    assert!(elapsed <= bound(limit), "{elapsed} s for a {limit:?} limit");
    assert_eq!(m.lowerings(), 1, "the stopped lowering is not counted");
}

#[test]
fn a_deadline_that_passed_stops_each_entry_point() {
    let _turn = turn();
    let (mut m, x) = model(4, 3, 2);
    let w = m.param_scalar("w", 0.1);
    m.add("X >= wI", lmi! { x >= w * I }).unwrap();
    m.set_deadline(Some(Instant::now()));
    std::thread::sleep(Duration::from_millis(2));
    for err in [
        m.add("X >= 0", lmi! { x >= 0 }).unwrap_err(),
        m.minimize(tr(x)).unwrap_err(),
        m.problem().unwrap_err(),
        m.solve().unwrap_err(),
        m.set_param_scalar(w, 0.2).unwrap_err(),
    ] {
        assert_eq!(err.kind(), ErrorKind::TimeLimit, "{err}");
        assert!(err.to_string().contains("the time limit passed"), "{err}");
    }
    // Nothing changed: lifted, the deadline leaves a model that solves.
    assert_eq!(m.param_value(w).unwrap()[(0, 0)], 0.1);
    m.set_deadline(None);
    assert!(m.solve().unwrap().is_feasible());
    // Lowered already, the model still has no time for a solve.
    m.set_deadline(Some(Instant::now()));
    std::thread::sleep(Duration::from_millis(2));
    let err = m.solve().unwrap_err();
    assert!(err.to_string().contains("no time was left"), "{err}");
}

fn bits(m: &Mat<f64>) -> Vec<u64> {
    (0..m.ncols())
        .flat_map(|j| (0..m.nrows()).map(move |i| m[(i, j)].to_bits()))
        .collect()
}

/// A deadline an hour away gives the answer of none to the last bit: the solve, a re-solve
/// after a parameter change, and the feasibility problem.
#[test]
fn a_distant_deadline_changes_no_bit_of_the_answer() {
    let _turn = turn();
    let run = |deadline: Option<Instant>| {
        let (n, cols, count) = (10, 20, 4);
        let mut m = Model::new();
        m.set_deadline(deadline);
        let x = m.sym("X", n);
        let w = m.param_scalar("w", 0.01);
        m.add("X >= wI", lmi! { x >= w * I }).unwrap();
        add_constraints(&mut m, x, n, cols, count).unwrap();
        let first = m.solve().unwrap();
        m.set_param_scalar(w, 0.5).unwrap();
        let second = m.solve().unwrap();
        let feasible = m.solve_feasibility().unwrap();
        [first, second, feasible].map(|s| {
            (
                s.status,
                s.objective.map(f64::to_bits),
                s.sdp.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                bits(s.value(x).unwrap()),
            )
        })
    };
    let free = run(None);
    let bounded = run(Some(Instant::now() + Duration::from_secs(3600)));
    assert_eq!(free[0].0, sdp_core::Status::Optimal);
    assert_eq!(free[1].0, sdp_core::Status::Optimal);
    assert_eq!(free, bounded);
}
