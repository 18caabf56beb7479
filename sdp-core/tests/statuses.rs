//! Small hand-built problems, one per solve status (and per input error), each checked
//! independently of the solver's own measures: certificates are verified by recomputing
//! `⟨Fᵢ,Y⟩`, `⟨F₀,Y⟩`, `cᵀx` and eigenvalues here.

// NaN-safe comparisons `!(a <= b)` are used on purpose: a NaN must fail the assertion.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use sdp_core::sdpa::{read_str, write_string};
use sdp_core::{
    solve, Block, BlockMatrix, BlockValue, Certificate, Problem, ProblemBuilder, ProblemError,
    Settings, SettingsError, SetupCache, Solution, SolveError, Status,
};

mod common;
use common::*;

/// minimise x subject to [x 1; 1 x] ⪰ 0: optimum x = 1.
fn two_by_two() -> Problem {
    let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 1);
    b.set_objective(0, 1.0).unwrap();
    b.add_entry(1, 0, 0, 0, 1.0).unwrap();
    b.add_entry(1, 0, 1, 1, 1.0).unwrap();
    b.add_entry(0, 0, 0, 1, -1.0).unwrap();
    b.build().unwrap()
}

/// The Lovász theta SDP of the n-cycle in SDPA form:
/// minimise x₀ subject to x₀ I + Σ_{edges ij} x_ij E_ij − J ⪰ 0, whose value is
/// θ(C₅) = √5 for n = 5 (the dual is max ⟨J,Y⟩, tr Y = 1, Y_ij = 0 on edges).
/// `extra_free` adds a variable with zero cost that appears in no matrix; `duplicate`
/// repeats the trace constraint (F and c) as one more variable.
fn theta_cycle(n: usize, extra_free: bool, duplicate: bool) -> Problem {
    let m = 1 + n + usize::from(extra_free) + usize::from(duplicate);
    let mut b = ProblemBuilder::new(vec![Block::Psd(n)], m);
    b.set_objective(0, 1.0).unwrap();
    for i in 0..n {
        b.add_entry(1, 0, i, i, 1.0).unwrap();
        for j in i..n {
            b.add_entry(0, 0, i, j, 1.0).unwrap();
        }
    }
    for k in 0..n {
        b.add_entry(2 + k, 0, k, (k + 1) % n, 1.0).unwrap();
    }
    let mut next = 2 + n;
    if extra_free {
        next += 1; // variable `next - 1` is never mentioned
    }
    if duplicate {
        b.set_objective(next - 1, 1.0).unwrap();
        for i in 0..n {
            b.add_entry(next, 0, i, i, 1.0).unwrap();
        }
    }
    b.build().unwrap()
}

/// Independent optimality check of an `Optimal` answer against a known value.
fn assert_optimal(p: &Problem, sol: &Solution, known: f64) {
    let what = describe(sol);
    assert_eq!(sol.status, Status::Optimal, "{what}");
    assert!(sol.certificate.is_none(), "{what}");
    let pobj = dot(p.c(), &sol.x);
    let tol = 1e-7 * (1.0 + known.abs());
    assert!(
        (pobj - known).abs() <= tol,
        "cᵀx = {pobj:e}, known {known:e}: {what}"
    );
    let y = to_dense(&sol.dual);
    let dobj = inner(&dense(p, 0), &y);
    assert!(
        (dobj - known).abs() <= tol,
        "⟨F₀,Y⟩ = {dobj:e}, known {known:e}: {what}"
    );
    let x = combination(p, &sol.x, 1.0);
    let lx = min_eig(&x);
    assert!(lx >= -1e-7, "λmin(X) = {lx:e}: {what}");
    let ly = min_eig(&y);
    assert!(ly >= -1e-7, "λmin(Y) = {ly:e}: {what}");
    for i in 1..=p.num_vars() {
        let r = inner(&dense(p, i), &y) - p.c()[i - 1];
        assert!(r.abs() <= 1e-7, "⟨F{i},Y⟩ − c{i} = {r:e}: {what}");
    }
    let xy = inner(&x, &y);
    assert!(
        xy.abs() <= 1e-7 * (1.0 + known.abs()),
        "⟨X,Y⟩ = {xy:e}: {what}"
    );
}

#[test]
fn optimal_two_by_two() {
    let p = two_by_two();
    let sol = solve(&p, &Settings::default()).unwrap();
    assert_optimal(&p, &sol, 1.0);
    assert!((sol.x[0] - 1.0).abs() <= 1e-7, "{}", describe(&sol));
}

#[test]
fn optimal_theta_of_five_cycle() {
    let p = theta_cycle(5, false, false);
    let sol = solve(&p, &Settings::default()).unwrap();
    assert_optimal(&p, &sol, 5f64.sqrt());
}

/// F₁ = diag(1, −1), F₀ = diag(1, 1): x ≥ 1 and −x ≥ 1 at once. Y = I/2 is a certificate.
#[test]
fn primal_infeasible_with_certificate() {
    for blocks in [vec![Block::Psd(2)], vec![Block::Diag(2)]] {
        let mut b = ProblemBuilder::new(blocks.clone(), 1);
        b.set_objective(0, 1.0).unwrap();
        b.add_entry(1, 0, 0, 0, 1.0).unwrap();
        b.add_entry(1, 0, 1, 1, -1.0).unwrap();
        b.add_entry(0, 0, 0, 0, 1.0).unwrap();
        b.add_entry(0, 0, 1, 1, 1.0).unwrap();
        let p = b.build().unwrap();
        let sol = solve(&p, &Settings::default()).unwrap();
        assert_primal_certificate(&p, &sol, &format!("{blocks:?}"));
    }
}

/// The status is `primal_infeasible` and its certificate `Y ⪰ 0`, `⟨Fᵢ,Y⟩ = 0`,
/// `⟨F₀,Y⟩ > 0` holds, recomputed here (for one-variable problems).
fn assert_primal_certificate(p: &Problem, sol: &Solution, what: &str) {
    let what = format!("{what}: {}", describe(sol));
    assert_eq!(sol.status, Status::PrimalInfeasible, "{what}");
    let Some(Certificate::PrimalInfeasible { y }) = &sol.certificate else {
        panic!("no primal infeasibility certificate: {what}");
    };
    let y = to_dense(y);
    let t = inner(&dense(p, 0), &y);
    assert!(t > 0.0, "⟨F₀,Y⟩ = {t:e} must be positive: {what}");
    let f1y = inner(&dense(p, 1), &y) / t;
    assert!(f1y.abs() <= 1e-8, "⟨F₁,Y⟩/⟨F₀,Y⟩ = {f1y:e}: {what}");
    let ly = min_eig(&y) / t;
    assert!(ly >= -1e-8, "λmin(Y)/⟨F₀,Y⟩ = {ly:e}: {what}");
    let v = sol.certificate.as_ref().unwrap().violation(p);
    assert!(v <= 1e-8, "certificate violation {v:e}: {what}");
}

/// The status is `dual_infeasible` and its certificate `Σ xᵢFᵢ ⪰ 0`, `cᵀx < 0` holds,
/// recomputed here.
fn assert_dual_certificate(p: &Problem, sol: &Solution) {
    let what = describe(sol);
    assert_eq!(sol.status, Status::DualInfeasible, "{what}");
    let Some(Certificate::DualInfeasible { x }) = &sol.certificate else {
        panic!("no dual infeasibility certificate: {what}");
    };
    let cx = dot(p.c(), x);
    assert!(cx < 0.0, "cᵀx = {cx:e} must be negative: {what}");
    let l = min_eig(&combination(p, x, 0.0)) / -cx;
    assert!(l >= -1e-8, "λmin(Σ xᵢFᵢ)/|cᵀx| = {l:e}: {what}");
    let v = sol.certificate.as_ref().unwrap().violation(p);
    assert!(v <= 1e-8, "certificate violation {v:e}: {what}");
}

/// minimise −x subject to x ≥ 0: unbounded. Any x > 0 is a certificate.
#[test]
fn dual_infeasible_with_certificate() {
    let mut b = ProblemBuilder::new(vec![Block::Diag(1)], 1);
    b.set_objective(0, -1.0).unwrap();
    b.add_entry(1, 0, 0, 0, 1.0).unwrap();
    let p = b.build().unwrap();
    let sol = solve(&p, &Settings::default()).unwrap();
    assert_dual_certificate(&p, &sol);
}

/// The same, in a PSD block with two variables: minimise −x₁ subject to
/// [x₁ x₂; x₂ 1] ⪰ 0, i.e. x₁E₁₁ + x₂(E₁₂+E₂₁) − F₀ with F₀ = −E₂₂ (x₁ ≥ x₂²).
#[test]
fn dual_infeasible_psd_block() {
    let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 2);
    b.set_objective(0, -1.0).unwrap();
    b.add_entry(1, 0, 0, 0, 1.0).unwrap();
    b.add_entry(2, 0, 0, 1, 1.0).unwrap();
    b.add_entry(0, 0, 1, 1, -1.0).unwrap();
    let p = b.build().unwrap();
    let sol = solve(&p, &Settings::default()).unwrap();
    let what = describe(&sol);
    assert_eq!(sol.status, Status::DualInfeasible, "{what}");
    let Some(Certificate::DualInfeasible { x }) = &sol.certificate else {
        panic!("no dual infeasibility certificate: {what}");
    };
    let cx = dot(p.c(), x);
    assert!(cx < 0.0, "cᵀx = {cx:e} must be negative: {what}");
    let l = min_eig(&combination(&p, x, 0.0)) / -cx;
    assert!(l >= -1e-8, "λmin(Σ xᵢFᵢ)/|cᵀx| = {l:e}: {what}");
}

#[test]
fn max_iterations() {
    let p = theta_cycle(5, false, false);
    let s = Settings::builder().max_iterations(2).build().unwrap();
    let sol = solve(&p, &s).unwrap();
    let what = describe(&sol);
    assert_eq!(sol.status, Status::MaxIterations, "{what}");
    assert!(sol.info.iterations <= 2, "{what}");
    assert!(sol.certificate.is_none(), "{what}");
    assert!(sol.x.iter().all(|v| v.is_finite()), "{what}");
    // The reported objective is the one of the reported point.
    let pobj = dot(p.c(), &sol.x);
    assert!(
        (pobj - sol.primal_objective).abs() <= 1e-12 * (1.0 + pobj.abs()),
        "{what}"
    );
}

/// A limit that has passed before the set-up's first step: no answer, the error naming the
/// stage (the starting point did not exist yet). A limit that passes once the starting point
/// exists ends with `Status::TimeLimit` and the last iterate (`time_limit.rs`).
#[test]
fn time_limit() {
    let p = theta_cycle(5, false, false);
    let s = Settings::builder().time_limit(1e-9).build().unwrap();
    match solve(&p, &s) {
        Err(e @ sdp_core::SolveError::TimeLimit { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("the time limit passed while equilibrating the data")
                    && msg.contains("no answer"),
                "{msg}"
            );
        }
        Ok(sol) => panic!("an answer: {}", describe(&sol)),
        Err(e) => panic!("{e}"),
    }
}

/// A variable with zero cost that appears in no constraint: any value is optimal for it.
/// The solver must either solve the rest (optimal with the right value) or say it could
/// not, but never claim `Optimal` with a wrong value.
#[test]
fn variable_in_no_constraint() {
    let p = theta_cycle(5, true, false);
    assert!(p.entries(5 + 2).is_empty() && p.c()[5 + 1] == 0.0);
    let sol = solve(&p, &Settings::default()).unwrap();
    eprintln!("variable in no constraint: {}", describe(&sol));
    assert!(sol.x.iter().all(|v| v.is_finite()), "{}", describe(&sol));
    if sol.status == Status::Optimal {
        assert_optimal(&p, &sol, 5f64.sqrt());
    }
    // It is as well posed as the problem without it: the solver should solve it.
    assert_eq!(sol.status, Status::Optimal, "{}", describe(&sol));
}

/// F₂ = F₁ with c₂ = c₁ (a duplicated constraint, so the Schur complement is singular):
/// optimal with the same objective as without the duplicate.
#[test]
fn duplicated_constraint() {
    let base = theta_cycle(5, false, false);
    let dup = theta_cycle(5, false, true);
    assert_eq!(dup.entries(dup.num_vars()), base.entries(1));
    assert_eq!(dup.c()[dup.num_vars() - 1], base.c()[0]);
    let s0 = solve(&base, &Settings::default()).unwrap();
    let s1 = solve(&dup, &Settings::default()).unwrap();
    assert_optimal(&base, &s0, 5f64.sqrt());
    assert_optimal(&dup, &s1, 5f64.sqrt());
    assert!(
        (s0.primal_objective - s1.primal_objective).abs() <= 1e-7,
        "{} vs {}",
        describe(&s0),
        describe(&s1)
    );
    // The small problem too: min x₁ + x₂ s.t. (x₁ + x₂) I + [0 1; 1 0] ⪰ 0 → 1.
    let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 2);
    for v in 0..2 {
        b.set_objective(v, 1.0).unwrap();
        b.add_entry(v + 1, 0, 0, 0, 1.0).unwrap();
        b.add_entry(v + 1, 0, 1, 1, 1.0).unwrap();
    }
    b.add_entry(0, 0, 0, 1, -1.0).unwrap();
    let p = b.build().unwrap();
    let sol = solve(&p, &Settings::default()).unwrap();
    assert_optimal(&p, &sol, 1.0);
}

#[test]
fn nan_input_is_rejected_naming_the_place() {
    let mut b = ProblemBuilder::new(vec![Block::Psd(3), Block::Diag(2)], 2);
    let e = b.add_entry(2, 0, 2, 1, f64::NAN).unwrap_err();
    assert_eq!(
        e,
        ProblemError::NonFiniteEntry {
            matrix: 2,
            block: 1,
            row: 3,
            col: 2
        }
    );
    let msg = e.to_string();
    assert!(
        msg.contains("F2") && msg.contains("block 1") && msg.contains("(3, 2)"),
        "{msg}"
    );
    let e = b.add_entry(0, 1, 1, 1, f64::INFINITY).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("F0") && msg.contains("block 2") && msg.contains("(2, 2)"),
        "{msg}"
    );
    let e = b.set_objective(1, f64::NAN).unwrap_err();
    assert_eq!(e, ProblemError::NonFiniteObjective { var: 2 });
    assert!(e.to_string().contains("c2"), "{e}");
    // A rejected entry leaves the builder usable and the problem without it.
    b.add_entry(1, 0, 0, 0, 1.0).unwrap();
    let p = b.build().unwrap();
    assert_eq!(p.nnz(), 1);
    let e = p.with_objective(vec![1.0, f64::NAN]).unwrap_err();
    assert!(e.to_string().contains("c2"), "{e}");
    // The SDPA reader rejects NaN with the line number.
    let e = read_str("1\n1\n2\n1.0\n1 1 1 1 NaN\n").unwrap_err();
    assert!(e.to_string().contains("line 5"), "{e}");
}

#[test]
fn negative_tolerance_is_a_settings_error() {
    let e = Settings::builder().tol_gap(-1e-8).build().unwrap_err();
    assert!(
        matches!(
            e,
            SettingsError::Tolerance {
                name: "tol_gap",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("tol_gap"), "{e}");
    for s in [
        Settings::builder().tolerance(-1.0),
        Settings::builder().tol_primal(-1e-9),
        Settings::builder().tol_dual(0.0),
        Settings::builder().tol_reduced(f64::NAN),
        Settings::builder().tol_gap(1.5),
    ] {
        assert!(s.build().is_err());
    }
    let e = Settings::builder().time_limit(-1.0).build().unwrap_err();
    assert!(e.to_string().contains("time_limit"), "{e}");
    // The value as given, compactly (Display printed 1e300 with 301 digits).
    let e = Settings::builder().tolerance(1e300).build().unwrap_err();
    assert!(e.to_string().contains("= 1e300 must lie in (0, 1)"), "{e}");
    assert!(Settings::builder().max_iterations(0).build().is_err());
    assert!(Settings::builder().tol_gap(1e-10).build().is_ok());
}

/// The settings' fields are public and deserialisable, so every solve validates them: a NaN
/// tolerance, a zero iteration limit or a negative time limit set directly is refused with
/// `SolveError::Settings` naming the field (before, a NaN tolerance ran to the iteration limit
/// and reported `reduced_accuracy`).
#[test]
fn invalid_settings_set_directly_are_refused_by_the_solve() {
    let p = two_by_two();
    type Setter = fn(&mut Settings);
    let cases: [(&str, Setter); 5] = [
        ("tol_gap", |s| s.tol_gap = f64::NAN),
        ("tol_primal", |s| s.tol_primal = -1e-8),
        ("max_iterations", |s| s.max_iterations = 0),
        ("time_limit", |s| s.time_limit = Some(-1.0)),
        ("extended_budget", |s| s.extended_budget = f64::NAN),
    ];
    for (name, set) in cases {
        let mut s = Settings::default();
        set(&mut s);
        let e = solve(&p, &s).unwrap_err();
        assert!(matches!(e, SolveError::Settings(_)), "{name}: {e:?}");
        assert!(e.to_string().contains(name), "{name}: {e}");
        let mut cache = SetupCache::new();
        assert!(cache.solve(&p, &s).is_err(), "{name} through the cache");
    }
    let s: Settings = serde_json::from_str(r#"{"tol_dual": -1.0}"#).unwrap();
    let e = solve(&p, &s).unwrap_err();
    assert!(e.to_string().contains("tol_dual"), "{e}");
    assert_eq!(
        solve(&p, &Settings::default()).unwrap().status,
        Status::Optimal
    );
}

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

fn assert_bit_identical(a: &Solution, b: &Solution) {
    assert_eq!(a.status, b.status);
    assert_eq!(a.info.iterations, b.info.iterations);
    let xa: Vec<u64> = a.x.iter().map(|v| v.to_bits()).collect();
    let xb: Vec<u64> = b.x.iter().map(|v| v.to_bits()).collect();
    assert_eq!(xa, xb, "x differs");
    assert_eq!(bits(&a.dual), bits(&b.dual), "Y differs");
    assert_eq!(bits(&a.primal_slack), bits(&b.primal_slack), "X differs");
    assert_eq!(a.primal_objective.to_bits(), b.primal_objective.to_bits());
    assert_eq!(a.dual_objective.to_bits(), b.dual_objective.to_bits());
    let da: Vec<u64> = a.info.dimacs.iter().map(|v| v.to_bits()).collect();
    let db: Vec<u64> = b.info.dimacs.iter().map(|v| v.to_bits()).collect();
    assert_eq!(da, db, "DIMACS measures differ");
}

/// Two solves of the same input with one thread give bit-identical results, and so does a
/// solve of the problem after an SDPA write/read round trip (which is exact).
#[test]
fn sequential_solves_are_bit_identical() {
    let s = Settings::builder().threads(1).build().unwrap();
    for p in [
        two_by_two(),
        theta_cycle(5, false, false),
        theta_cycle(7, false, true),
    ] {
        let a = solve(&p, &s).unwrap();
        let b = solve(&p, &s).unwrap();
        assert_eq!(a.status, Status::Optimal, "{}", describe(&a));
        assert_bit_identical(&a, &b);
        let q = read_str(&write_string(&p)).unwrap();
        assert_eq!(q, p);
        let c = solve(&q, &s).unwrap();
        assert_bit_identical(&a, &c);
    }
}

/// The phase times of `Info` add up to the solve time, and the Schur flop count is at least
/// that of the Cholesky factorisations (`m³/3` per iteration).
#[test]
fn phase_times_add_up() {
    let mut b = sdp_core::ProblemBuilder::new(vec![sdp_core::Block::Psd(2)], 1);
    b.set_objective(0, 1.0).unwrap();
    b.add_entry(1, 0, 0, 0, 1.0).unwrap();
    b.add_entry(1, 0, 1, 1, 1.0).unwrap();
    b.add_entry(0, 0, 0, 1, -1.0).unwrap();
    let sol = sdp_core::solve(&b.build().unwrap(), &sdp_core::Settings::default()).unwrap();
    let p = &sol.info.phases;
    let sum = p.schur_assembly_seconds
        + p.schur_cholesky_seconds
        + p.step_length_seconds
        + p.other_seconds;
    assert!((sum - sol.info.solve_seconds).abs() <= 1e-9 * (1.0 + sol.info.solve_seconds));
    assert!(p.setup_seconds <= p.other_seconds);
    assert!(p.schur_flops >= sol.info.iterations as f64 / 3.0);
    assert!(sol.info.iterations > 0);
}

/// Warm starts into infeasible problems: from the kept iterate of a feasible problem of
/// the same structure, the infeasible one still ends with its status and a certificate
/// checked here. Primal: F₁ = diag(1, s), F₀ = I, feasible for s = 1 (optimum x = 1),
/// infeasible for s = −1. Dual: minimise c·x subject to x ≥ 0, bounded for c = 1, unbounded
/// for c = −1.
#[test]
fn warm_start_into_infeasible_problems() {
    let settings = Settings::builder().keep_warm_start(true).build().unwrap();
    for blocks in [vec![Block::Psd(2)], vec![Block::Diag(2)]] {
        let problem = |s: f64| {
            let mut b = ProblemBuilder::new(blocks.clone(), 1);
            b.set_objective(0, 1.0).unwrap();
            b.add_entry(1, 0, 0, 0, 1.0).unwrap();
            b.add_entry(1, 0, 1, 1, s).unwrap();
            b.add_entry(0, 0, 0, 0, 1.0).unwrap();
            b.add_entry(0, 0, 1, 1, 1.0).unwrap();
            b.build().unwrap()
        };
        let feasible = problem(1.0);
        let first = solve(&feasible, &settings).unwrap();
        assert_optimal(&feasible, &first, 1.0);
        let start = first.warm_start.expect("kept");
        let p = problem(-1.0);
        let sol = sdp_core::solve_from(&p, &settings, &start).unwrap();
        assert_primal_certificate(&p, &sol, &format!("{blocks:?} warm"));
    }
    let problem = |c: f64| {
        let mut b = ProblemBuilder::new(vec![Block::Diag(1)], 1);
        b.set_objective(0, c).unwrap();
        b.add_entry(1, 0, 0, 0, 1.0).unwrap();
        b.build().unwrap()
    };
    let bounded = problem(1.0);
    let first = solve(&bounded, &settings).unwrap();
    assert_optimal(&bounded, &first, 0.0);
    let p = problem(-1.0);
    let sol = sdp_core::solve_from(&p, &settings, &first.warm_start.expect("kept")).unwrap();
    assert_dual_certificate(&p, &sol);
}
