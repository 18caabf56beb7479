//! Time limits are honoured within 10 %: problems that need far longer than the limit stop
//! with `time_limit`, and the wall time of the whole `solve` call (set-up included) is at
//! most `1.1 × limit + SLACK`.
//!
//! `SLACK` = 50 ms is for process noise, not for the solver: on the shared 2-core CI machine
//! a thread can wait a scheduler time slice or two (tens of ms under load) before it runs
//! again, and `solve` also frees the iterates after the check. The limit is checked once per
//! interior-point iteration (ipm.rs), stopping before an iteration as long as the last one
//! (the first: estimated from its flops, or as long as allocating the buffers if longer)
//! would end past it (see `a_limit_shorter_than_one_iteration_is_honoured`), and once in the set-up,
//! before the iterations' buffers are allocated (see `time_limit_is_honoured_when_the_set_up_is_long`).
//! The SDPLIB problems here take a few ms to ~30 ms an iteration (measured, see the
//! robustness report), and the measured overshoot is printed. `TIME_LIMIT_RUNS=20` repeats
//! each solve for a measurement.

mod common;

use common::sdplib;
use sdp_core::{solve, Problem, Settings, Status};
use std::time::Instant;

const SLACK: f64 = 0.05;

/// The tests of this file take turns: each measures wall time, and the test harness runs
/// tests on parallel threads. On the 2-core CI machine `a_limit_shorter_than_one_iteration_is_honoured`
/// (seconds of two-thread solves) beside `time_limit_is_honoured_when_the_set_up_is_long`
/// doubled the latter's set-up (0.76–0.94 s for a 0.6 s limit, against 0.36–0.54 s alone).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Takes this file's turn (see [`SERIAL`]); a test that panicked while holding it does not
/// stop the others.
fn turn() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn runs() -> usize {
    std::env::var("TIME_LIMIT_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
}

/// Solves `p` with `limit` (and `threads`) `runs()` times; returns the worst overshoot
/// `elapsed − limit` in seconds.
fn check(name: &str, p: &Problem, limit: f64, threads: usize, late: &mut Vec<String>) -> f64 {
    let s = Settings::builder()
        .time_limit(limit)
        .threads(threads)
        .build()
        .unwrap();
    let mut worst = f64::NEG_INFINITY;
    for _ in 0..runs() {
        // A run over the bound is repeated up to twice: a machine overloaded by other jobs
        // (load average 7–8 on 2 cores was seen while measuring) can starve the thread for
        // hundreds of ms, while a systematic overshoot (one iteration longer than the margin)
        // shows in every attempt.
        let mut best = f64::INFINITY;
        for _attempt in 0..3 {
            let t0 = Instant::now();
            let sol = match solve(p, &s) {
                Ok(sol) => sol,
                // On a host slow enough that the set-up alone outlasts the limit, the
                // solve ends there with no answer (`a_limit_in_the_set_up_gives_no_answer_in_time`):
                // the limit is honoured if that is in time (seen 2026-12-21 with 60,000
                // blocks and 0.6 s: "forming the starting point" after 0.494 s while the
                // host ran everything about three times slower than usual).
                Err(sdp_core::SolveError::TimeLimit { stage, seconds }) => {
                    let elapsed = t0.elapsed().as_secs_f64();
                    eprintln!(
                        "{name}: limit {limit} s, threads {threads}: no answer, stopped while {stage} after {seconds:.4} s, elapsed {elapsed:.4} s"
                    );
                    // (Before the limit too: the set-up also stops when returning the
                    // starting point would end more than 10 % past it.)
                    assert!(seconds > 0.0 && seconds <= elapsed, "{seconds} {elapsed}");
                    worst = worst.max(elapsed - limit);
                    best = best.min(elapsed);
                    if elapsed <= 1.1 * limit + SLACK {
                        break;
                    }
                    continue;
                }
                Err(e) => panic!("{name}: {e}"),
            };
            let elapsed = t0.elapsed().as_secs_f64();
            eprintln!(
                "{name}: limit {limit} s, threads {threads}: {} after {} iterations, elapsed {elapsed:.4} s (solve {:.4} s, overshoot {:+.1} ms)",
                sol.status,
                sol.info.iterations,
                sol.info.solve_seconds,
                1e3 * (elapsed - limit)
            );
            if sol.status != Status::TimeLimit && elapsed <= 1.1 * limit + SLACK && limit > 0.05 {
                // A faster machine solved it first (its last iteration may end just past
                // the limit, within the bound): halve the limit (the margin an iteration
                // needs shrinks with the machine's speed too) and try again.
                return check(name, p, limit / 2.0, threads, late).max(worst);
            }
            assert_eq!(sol.status, Status::TimeLimit, "{name}: {elapsed} s");
            assert!(sol.certificate.is_none());
            assert!(sol.x.iter().all(|v| v.is_finite()));
            worst = worst.max(elapsed - limit);
            best = best.min(elapsed);
            if elapsed <= 1.1 * limit + SLACK {
                break;
            }
        }
        if best > 1.1 * limit + SLACK {
            late.push(format!(
                "{name}, threads {threads}: limit {limit} s, elapsed ≥ {best:.3} s in 3 attempts > 1.1 × limit + {SLACK} s"
            ));
        }
    }
    worst
}

/// The limit of a problem: `TIME_LIMIT` (seconds) overrides the default for a measurement.
fn limit(default: f64) -> f64 {
    std::env::var("TIME_LIMIT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// arch0 (m = 174, n = 335) needs 21 iterations, ~0.27 s, ~13 ms each with one thread;
/// control5 (m = 351, n = 75) 22–23 iterations, ~0.5 s (release, this machine, 2026-12-15).
/// The default limits were set when both took twice as long; a solve that ends before its
/// limit (within the bound) halves the limit and tries again (see `check`), so the limits
/// that are checked cut the solves.
#[test]
fn time_limit_is_honoured_within_ten_percent() {
    let _turn = turn();
    let mut worst = f64::NEG_INFINITY;
    let mut late = Vec::new();
    for (name, default, threads) in [
        ("arch0.dat-s", 0.4, &[1][..]),
        ("control5.dat-s", 0.6, &[1, 2][..]),
    ] {
        let p = sdplib(name);
        for &threads in threads {
            worst = worst.max(check(name, &p, limit(default), threads, &mut late));
        }
    }
    eprintln!("worst overshoot: {:+.1} ms", 1e3 * worst);
    assert!(late.is_empty(), "{late:#?}");
}

/// `k` dense blocks of order 2, each with `x₁ I + 0.25 x₁ (E₁₂ + E₂₁) ⪰ diag(f, 0)`: a
/// problem whose set-up and iterations are dominated by per-block work (60,000 blocks: about
/// 0.15 s to the starting point, 0.2–0.3 s for the iterations' buffers, 0.1–0.2 s an
/// iteration; 13 iterations, 2.5 s, to `optimal`).
fn many_small_blocks(k: usize) -> Problem {
    let mut b = sdp_core::ProblemBuilder::new(vec![sdp_core::Block::Psd(2); k], 1);
    b.set_objective(0, 1.0).unwrap();
    for blk in 0..k {
        b.add_entry(1, blk, 0, 0, 1.0).unwrap();
        b.add_entry(1, blk, 1, 1, 1.0).unwrap();
        b.add_entry(1, blk, 0, 1, 0.25).unwrap();
        b.add_entry(0, blk, 0, 0, (blk % 97) as f64 / 97.0).unwrap();
    }
    b.build().unwrap()
}

/// The limit holds where the set-up is long too: with 60,000 small blocks, building the
/// iterations' buffers takes longer than an iteration of most problems, and before
/// 2026-12-20 the limit was first checked after them (200,000 blocks: 1.85 s for a 0.5 s
/// limit). The set-up now stops with the starting point when the buffers and the answer
/// would end past the limit, and the first iteration is estimated by the buffers' time. A
/// limit below the time to the starting point and back (the standard form, the independence
/// test, the answer in the user's units: about 0.2 s here) ends at that time.
#[test]
fn time_limit_is_honoured_when_the_set_up_is_long() {
    let _turn = turn();
    let p = many_small_blocks(60_000);
    let mut late = Vec::new();
    let mut worst = f64::NEG_INFINITY;
    for default in [0.6, 1.2] {
        worst = worst.max(check(
            "60,000 blocks of order 2",
            &p,
            limit(default),
            1,
            &mut late,
        ));
    }
    eprintln!("worst overshoot: {:+.1} ms", 1e3 * worst);
    assert!(late.is_empty(), "{late:#?}");
}

/// A limit that passes in the set-up, before the starting point exists, ends the solve at
/// once with `SolveError::TimeLimit`, which names the stage (no answer), within
/// `1.1 × limit + SLACK`. With 200,000 blocks of order 2 the set-up is long (the standard
/// form, the independence test, the starting point and its answer in the user's units:
/// 0.5–1.0 s on the 2-core KVM machine); before 2026-12-21 none of it was interrupted, and
/// limits of 0.03–0.2 s ended after all of it (0.5 s and more). A limit long enough for the
/// set-up still gives the starting point or an iterate as the answer (the other tests here).
#[test]
fn a_limit_in_the_set_up_gives_no_answer_in_time() {
    let _turn = turn();
    let p = many_small_blocks(200_000);
    let mut late = Vec::new();
    let mut stages = std::collections::BTreeSet::new();
    for limit in [0.03, 0.1, 0.2] {
        let s = Settings::builder()
            .time_limit(limit)
            .threads(1)
            .build()
            .unwrap();
        let mut best = f64::INFINITY;
        for _attempt in 0..3 {
            let t0 = Instant::now();
            let out = solve(&p, &s);
            let elapsed = t0.elapsed().as_secs_f64();
            match out {
                Err(sdp_core::SolveError::TimeLimit { stage, seconds }) => {
                    eprintln!(
                        "limit {limit} s: no answer, stopped while {stage} after {seconds:.3} s; returned after {elapsed:.3} s"
                    );
                    assert!(
                        seconds >= limit && seconds <= elapsed,
                        "{seconds} {elapsed}"
                    );
                    stages.insert(stage);
                }
                // A machine fast enough to reach the starting point within the limit
                // returns it (not here: 0.5–1.0 s to the starting point; never in 30 ms).
                Ok(sol) if limit > 0.05 => {
                    assert_eq!(sol.status, Status::TimeLimit, "limit {limit} s");
                    eprintln!(
                        "limit {limit} s: the starting point ({} iterations) after {elapsed:.3} s",
                        sol.info.iterations
                    );
                }
                Ok(sol) => panic!(
                    "limit {limit} s: an answer ({}, {} iterations) after {elapsed:.3} s",
                    sol.status, sol.info.iterations
                ),
                Err(e) => panic!("limit {limit} s: {e}"),
            }
            best = best.min(elapsed);
            if best <= 1.1 * limit + SLACK {
                break;
            }
        }
        if best > 1.1 * limit + SLACK {
            late.push(format!(
                "limit {limit} s: returned after ≥ {best:.3} s in 3 attempts"
            ));
        }
    }
    assert!(late.is_empty(), "{late:#?}");
    // The stages are named from the set-up's own list.
    let known = [
        "equilibrating the data",
        "building the standard form",
        "testing the constraints' independence",
        "forming the starting point",
    ];
    assert!(stages.iter().all(|s| known.contains(s)), "{stages:?}");
}

/// The set-up kept by a `SetupCache` (lmi-dsl's models solve through one) is interrupted
/// too, and the cache keeps nothing from it: the next solve builds the set-up again and
/// gives the answer of a plain `solve`, to the bit.
#[test]
fn a_cached_set_up_stopped_by_the_limit_keeps_nothing() {
    let _turn = turn();
    let p = many_small_blocks(5_000);
    let mut cache = sdp_core::SetupCache::new();
    let tiny = Settings::builder().time_limit(1e-9).build().unwrap();
    match cache.solve(&p, &tiny) {
        Err(sdp_core::SolveError::TimeLimit { stage, .. }) => {
            assert_eq!(stage, "equilibrating the data")
        }
        other => panic!("{:?}", other.map(|s| s.status)),
    }
    assert_eq!(cache.builds(), 0);
    // The scaling off: the clock is then first read while the standard form is built.
    let unscaled = Settings {
        scaling: false,
        ..tiny
    };
    match cache.solve(&p, &unscaled) {
        Err(sdp_core::SolveError::TimeLimit { stage, .. }) => {
            assert_eq!(stage, "building the standard form")
        }
        other => panic!("{:?}", other.map(|s| s.status)),
    }
    assert_eq!(cache.builds(), 0);
    let free = solve(&p, &Settings::default()).unwrap();
    let cached = cache.solve(&p, &Settings::default()).unwrap();
    assert_eq!(cache.builds(), 1);
    assert_eq!(free.status, Status::Optimal);
    assert_eq!(cached.status, free.status);
    assert_eq!(cached.x, free.x);
    assert_eq!(cached.info.iterations, free.info.iterations);
}

/// A limit too large for the clock (1e300 s, +∞) is no limit: hinf5 ends as without one (its
/// end game's deadline panicked in `Duration::from_secs_f64` before 2026-12-19).
#[test]
fn limits_beyond_the_clock_are_no_limit() {
    let _turn = turn();
    let p = sdplib("hinf5.dat-s");
    let free = solve(&p, &Settings::default()).unwrap();
    for t in [1e300, f64::INFINITY, f64::MAX] {
        let s = Settings::builder().time_limit(t).build().unwrap();
        let sol = solve(&p, &s).unwrap();
        assert_eq!(sol.status, free.status, "limit {t:e}");
        assert_eq!(sol.x, free.x, "limit {t:e}");
    }
}

/// A strictly feasible problem with `m` constraints on one dense block of order `n` (each
/// `Fᵢ` with about 40 pseudo-random entries, `Y = I` and `x = 0.1·1` feasible) and a diagonal
/// block of order 50: with `m` = 1,500 and `n` = 300 an iteration takes about a second on the
/// 2-core CI machine.
fn long_iterations(m: usize, n: usize) -> Problem {
    let mut b =
        sdp_core::ProblemBuilder::new(vec![sdp_core::Block::Psd(n), sdp_core::Block::Diag(50)], m);
    let mut state: u64 = 0x2545_F491_4F6C_DD1D;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    // F₀ = Σ 0.1 Fᵢ − I, c_i = ⟨Fᵢ, I⟩: X = I at x = 0.1·1 and Y = I are interior.
    let mut f0 = std::collections::HashMap::new();
    for i in 1..=m {
        let mut trace = 0.0;
        for _ in 0..40 {
            let (r, c) = ((next() % n as u64) as usize, (next() % n as u64) as usize);
            let v = (next() % 2001) as f64 / 1000.0 - 1.0;
            b.add_entry(i, 0, r.min(c), r.max(c), v).unwrap();
            if r == c {
                trace += v;
            }
            *f0.entry((r.min(c), r.max(c))).or_insert(0.0) += 0.1 * v;
        }
        let d = (next() % 50) as usize;
        b.add_entry(i, 1, d, d, 1.0).unwrap();
        *f0.entry((n + d, n + d)).or_insert(0.0) += 0.1;
        b.set_objective(i - 1, trace + 1.0).unwrap();
    }
    for k in 0..n + 50 {
        *f0.entry((k, k)).or_insert(0.0) -= 1.0;
    }
    let mut entries: Vec<_> = f0.into_iter().collect();
    entries.sort_by_key(|a| a.0);
    for ((r, c), v) in entries {
        if v != 0.0 {
            if r < n {
                b.add_entry(0, 0, r, c, v).unwrap();
            } else {
                b.add_entry(0, 1, r - n, c - n, v).unwrap();
            }
        }
    }
    b.build().unwrap()
}

/// A limit shorter than one iteration: before 2026-12-21 the first iteration's estimate was
/// what allocating the buffers took (0.05 s where the iteration took 1.2 s), and a 0.1 s
/// limit ended after 1.28 s (a helper's probe: 181 of 1,284 limited runs over `1.1 × limit
/// + 5 ms`, the worst from this). The first iteration is now estimated from its flops
/// (`FIRST_ITERATION_SECONDS_PER_FLOP`), so the solve stops with its starting point.
#[test]
fn a_limit_shorter_than_one_iteration_is_honoured() {
    let _turn = turn();
    let p = long_iterations(1500, 300);
    // What an iteration takes here (the second, on two threads), for the record and to
    // know that the limits below are shorter.
    let upto = |k: usize| {
        let s = Settings::builder().max_iterations(k).build().unwrap();
        solve(&p, &s).unwrap().info.solve_seconds
    };
    let iteration = upto(2) - upto(1);
    eprintln!("one iteration: {iteration:.3} s");
    let mut late = Vec::new();
    let mut worst = f64::NEG_INFINITY;
    for limit in [0.3, 0.6] {
        for threads in [1, 2] {
            worst = worst.max(check("m = 1,500, n = 300", &p, limit, threads, &mut late));
        }
    }
    eprintln!("worst overshoot: {:+.1} ms", 1e3 * worst);
    assert!(late.is_empty(), "{late:#?}");
}
