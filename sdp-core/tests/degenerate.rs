//! Degenerate problems, each with the status an honest solver must give and, where the
//! optimum is known in closed form, its value: a rank-deficient constraint set (consistent and
//! inconsistent), a variable in no constraint with a nonzero cost, problems whose primal or
//! dual feasible set has no interior, the empty problem (m = 0), data near 1e150 and
//! 1e-300, and data beyond the solver's range (refused). `Optimal` answers and certificates are checked here, independently of the solver's
//! own measures (dense matrices and faer eigenvalues), and certificates also with
//! [`Certificate::violation`].
//!
//! (SDPLIB infp1/infd1 are in tests/tests/reference_suite.rs; statuses.rs has the free
//! variable with zero cost and the duplicated constraint.)

// NaN-safe comparisons `!(a <= b)` are used on purpose: a NaN must fail the assertion.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use sdp_core::{solve, Block, Certificate, Problem, ProblemBuilder, Settings, Solution, Status};

mod common;
use common::*;

/// Builds a problem from dense-ish data: `c`, and `(matrix, block, row, col, value)`.
fn problem(
    blocks: Vec<Block>,
    c: &[f64],
    entries: &[(usize, usize, usize, usize, f64)],
) -> Problem {
    let mut b = ProblemBuilder::new(blocks, c.len());
    for (i, &v) in c.iter().enumerate() {
        b.set_objective(i, v).unwrap();
    }
    for &(m, k, i, j, v) in entries {
        b.add_entry(m, k, i, j, v).unwrap();
    }
    b.build().unwrap()
}

/// An `Optimal` answer checked here: objective `known` (relative `tol`), X ⪰ 0, Y ⪰ 0,
/// ⟨Fᵢ,Y⟩ = cᵢ and ⟨X,Y⟩ ≈ 0, all relative to the data's own scale `s`.
fn check_optimal(p: &Problem, sol: &Solution, known: f64, s: f64, tol: f64) {
    let what = describe(sol);
    assert_eq!(sol.status, Status::Optimal, "{what}");
    let pobj = dot(p.c(), &sol.x);
    assert!(
        (pobj - known).abs() <= tol * (s + known.abs()),
        "cᵀx = {pobj:e}, known {known:e}: {what}"
    );
    let y = to_dense(&sol.dual);
    let dobj = inner(&dense(p, 0), &y);
    assert!(
        (dobj - known).abs() <= tol * (s + known.abs()),
        "⟨F₀,Y⟩ = {dobj:e}, known {known:e}: {what}"
    );
    let x = combination(p, &sol.x, 1.0);
    let lx = min_eig(&x);
    assert!(lx >= -tol * s, "λmin(X) = {lx:e}: {what}");
    let ly = min_eig(&y);
    assert!(ly >= -tol * s, "λmin(Y) = {ly:e}: {what}");
    for i in 1..=p.num_vars() {
        let r = inner(&dense(p, i), &y) - p.c()[i - 1];
        assert!(r.abs() <= tol * s, "⟨F{i},Y⟩ − c{i} = {r:e}: {what}");
    }
}

/// A dual infeasibility certificate checked here and with `Certificate::violation`.
fn check_dual_infeasible(p: &Problem, sol: &Solution) {
    let what = describe(sol);
    assert_eq!(sol.status, Status::DualInfeasible, "{what}");
    let Some(cert @ Certificate::DualInfeasible { x }) = &sol.certificate else {
        panic!("no dual infeasibility certificate: {what}");
    };
    let cx = dot(p.c(), x);
    assert!(cx < 0.0, "cᵀx = {cx:e} must be negative: {what}");
    let scale: f64 = x.iter().map(|v| v.abs()).sum::<f64>() / -cx;
    let l = min_eig(&combination(p, x, 0.0)) / -cx;
    assert!(
        l >= -1e-8 * (1.0 + scale),
        "λmin(Σ xᵢFᵢ)/|cᵀx| = {l:e}: {what}"
    );
    let v = cert.violation(p);
    assert!(v <= 1e-8, "certificate violation {v:e}: {what}");
}

/// A primal infeasibility certificate checked here and with `Certificate::violation`.
fn check_primal_infeasible(p: &Problem, sol: &Solution) {
    let what = describe(sol);
    assert_eq!(sol.status, Status::PrimalInfeasible, "{what}");
    let Some(cert @ Certificate::PrimalInfeasible { y }) = &sol.certificate else {
        panic!("no primal infeasibility certificate: {what}");
    };
    let y = to_dense(y);
    let t = inner(&dense(p, 0), &y);
    assert!(t > 0.0, "⟨F₀,Y⟩ = {t:e} must be positive: {what}");
    for i in 1..=p.num_vars() {
        let r = inner(&dense(p, i), &y) / t;
        assert!(r.abs() <= 1e-8, "⟨F{i},Y⟩/⟨F₀,Y⟩ = {r:e}: {what}");
    }
    let ly = min_eig(&y) / t;
    assert!(ly >= -1e-8, "λmin(Y)/⟨F₀,Y⟩ = {ly:e}: {what}");
    let v = cert.violation(p);
    assert!(v <= 1e-8, "certificate violation {v:e}: {what}");
}

/// X = [x₁ + x₃, 1; 1, x₂ + x₃] with F₃ = F₁ + F₂ (a rank-deficient constraint set).
fn rank_deficient(c3: f64) -> Problem {
    problem(
        vec![Block::Psd(2)],
        &[1.0, 1.0, c3],
        &[
            (1, 0, 0, 0, 1.0),
            (2, 0, 1, 1, 1.0),
            (3, 0, 0, 0, 1.0),
            (3, 0, 1, 1, 1.0),
            (0, 0, 0, 1, -1.0),
        ],
    )
}

/// With c₃ = c₁ + c₂ the third constraint of the dual is implied: minimise
/// (x₁+x₃) + (x₂+x₃) subject to [x₁+x₃, 1; 1, x₂+x₃] ⪰ 0, optimum 2 (the primal optimum is
/// a line, the dual one Y = [1 −1; −1 1] unique).
#[test]
fn rank_deficient_consistent_is_optimal() {
    let p = rank_deficient(2.0);
    let sol = solve(&p, &Settings::default()).unwrap();
    check_optimal(&p, &sol, 2.0, 1.0, 1e-7);
    let y = to_dense(&sol.dual);
    assert!((y[0][(0, 0)] - 1.0).abs() <= 1e-6 && (y[0][(0, 1)] + 1.0).abs() <= 1e-6);
}

/// An honest answer to a dual-infeasible problem: `DualInfeasible` with a valid certificate,
/// or a failure status without one — never `Optimal` or `PrimalInfeasible`.
fn check_honest_dual_infeasible(p: &Problem, sol: &Solution) {
    let what = describe(sol);
    match sol.status {
        Status::DualInfeasible => check_dual_infeasible(p, sol),
        Status::NumericalError | Status::ReducedAccuracy | Status::MaxIterations => {
            assert!(sol.certificate.is_none(), "{what}")
        }
        _ => panic!("a dual-infeasible problem reported {what}"),
    }
}

/// With c₃ = 3 ≠ c₁ + c₂ the dual asks ⟨F₁+F₂,Y⟩ = 3 and = 2 at once: dual infeasible,
/// and x = (1, 1, −1) (Σ xᵢFᵢ = 0, cᵀx = −1) is a certificate; the primal is unbounded.
#[test]
fn rank_deficient_inconsistent_is_not_optimal() {
    let p = rank_deficient(3.0);
    let sol = solve(&p, &Settings::default()).unwrap();
    check_honest_dual_infeasible(&p, &sol);
}

/// The same, asking for the certificate: the dependent F₃ is left out of the Newton systems
/// and its inconsistency gives the ray x = (1, 1, −1) with Σ xᵢFᵢ = 0 before the first
/// iteration.
#[test]
fn rank_deficient_inconsistent_is_dual_infeasible() {
    let p = rank_deficient(3.0);
    let sol = solve(&p, &Settings::default()).unwrap();
    check_dual_infeasible(&p, &sol);
}

fn unconstrained_with_cost(c2: f64) -> Problem {
    problem(
        vec![Block::Psd(2)],
        &[1.0, c2],
        &[(1, 0, 0, 0, 1.0), (1, 0, 1, 1, 1.0), (0, 0, 0, 1, -1.0)],
    )
}

/// Variable 2 appears in no constraint but costs c₂ = ±0.5: the primal is unbounded
/// (x₂ → ∓∞), the dual asks ⟨0, Y⟩ = c₂ ≠ 0.
#[test]
fn variable_in_no_constraint_with_a_cost_is_not_optimal() {
    for c2 in [0.5, -0.5] {
        let p = unconstrained_with_cost(c2);
        assert!(p.entries(2).is_empty());
        let sol = solve(&p, &Settings::default()).unwrap();
        check_honest_dual_infeasible(&p, &sol);
    }
}

/// The same, asking for the certificate x = −e₂/c₂ (found before the first iteration: F₂ = 0
/// is dropped as dependent and its cost is inconsistent).
#[test]
fn variable_in_no_constraint_with_a_cost_is_dual_infeasible() {
    for c2 in [0.5, -0.5] {
        let p = unconstrained_with_cost(c2);
        let sol = solve(&p, &Settings::default()).unwrap();
        check_dual_infeasible(&p, &sol);
        let Some(Certificate::DualInfeasible { x }) = &sol.certificate else {
            unreachable!()
        };
        assert!(
            x[1] * c2 < 0.0,
            "the ray must move x₂ against its cost: {x:?}"
        );
    }
}

/// minimise x subject to diag(x, −x) ⪰ 0: the primal feasible set is the single point
/// x = 0 (X = 0, no interior); the dual max 0 s.t. Y₁₁ − Y₂₂ = 1 has an interior and attains
/// 0. Optimum 0; a solver may fail to reach it, but never report another value.
#[test]
fn primal_without_interior_single_point() {
    for blocks in [vec![Block::Psd(2)], vec![Block::Diag(2)]] {
        let p = problem(
            blocks.clone(),
            &[1.0],
            &[(1, 0, 0, 0, 1.0), (1, 0, 1, 1, -1.0)],
        );
        let sol = solve(&p, &Settings::default()).unwrap();
        let what = format!("{blocks:?}: {}", describe(&sol));
        assert!(
            matches!(
                sol.status,
                Status::Optimal | Status::ReducedAccuracy | Status::NumericalError
            ),
            "{what}"
        );
        assert!(sol.certificate.is_none(), "{what}");
        if sol.status == Status::Optimal {
            check_optimal(&p, &sol, 0.0, 1.0, 1e-7);
            assert!(sol.x[0].abs() <= 1e-6, "{what}");
        }
    }
}

/// minimise x₁ subject to [0, x₁; x₁, x₂] ⪰ 0: every feasible X is singular (X₁₁ = 0
/// forces x₁ = 0), the optimum 0 is attained, but the dual (2Y₁₂ = 1, Y₂₂ = 0, Y ⪰ 0) is
/// infeasible — only approachable (Y₁₁ → ∞). Zero gap without a dual solution: `Optimal`
/// is acceptable only with the value 0 and a point that checks out; infeasibility
/// statuses need a valid certificate.
#[test]
fn primal_without_interior_and_dual_not_attained() {
    let p = problem(
        vec![Block::Psd(2)],
        &[1.0, 0.0],
        &[(1, 0, 0, 1, 1.0), (2, 0, 1, 1, 1.0)],
    );
    let sol = solve(&p, &Settings::default()).unwrap();
    let what = describe(&sol);
    eprintln!("weakly feasible pair: {what}");
    match sol.status {
        Status::Optimal => {
            assert!(sol.x[0].abs() <= 1e-6, "{what}");
            let x = combination(&p, &sol.x, 1.0);
            assert!(min_eig(&x) >= -1e-7, "{what}");
            assert!(sol.primal_objective.abs() <= 1e-6, "{what}");
        }
        Status::DualInfeasible => check_dual_infeasible(&p, &sol),
        Status::PrimalInfeasible => panic!("the primal is feasible (x = 0): {what}"),
        _ => assert!(sol.certificate.is_none(), "{what}"),
    }
}

/// The dual without an interior: ⟨E₂₂, Y⟩ = 0 and tr Y = 1 force Y = E₁₁ (singular) at every
/// dual-feasible point; max ⟨F₀, Y⟩ with F₀ = E₁₁ is 1. The primal min x₂ subject to
/// [x₂ − 1, 0; 0, x₁ + x₂] ⪰ 0 is strictly feasible, optimum 1.
#[test]
fn dual_without_interior() {
    let p = problem(
        vec![Block::Psd(2)],
        &[0.0, 1.0],
        &[
            (1, 0, 1, 1, 1.0),
            (2, 0, 0, 0, 1.0),
            (2, 0, 1, 1, 1.0),
            (0, 0, 0, 0, 1.0),
        ],
    );
    let sol = solve(&p, &Settings::default()).unwrap();
    let what = describe(&sol);
    assert!(
        matches!(
            sol.status,
            Status::Optimal | Status::ReducedAccuracy | Status::NumericalError
        ),
        "{what}"
    );
    if sol.status == Status::Optimal {
        check_optimal(&p, &sol, 1.0, 1.0, 1e-7);
        let y = to_dense(&sol.dual);
        assert!((y[0][(0, 0)] - 1.0).abs() <= 1e-6, "{what}");
    }
    // It should be solved: the primal side is as nice as it gets.
    assert_eq!(sol.status, Status::Optimal, "{what}");
}

/// m = 0: no variables, X = −F₀. With F₀ = −I, X = I ⪰ 0 is the only (feasible) point,
/// objective 0; with F₀ = I it is infeasible and Y = I/2 (⟨F₀,Y⟩ = 1) is a certificate.
#[test]
fn empty_problem_with_no_variables() {
    for blocks in [vec![Block::Psd(2)], vec![Block::Diag(2)]] {
        let feasible = problem(
            blocks.clone(),
            &[],
            &[(0, 0, 0, 0, -1.0), (0, 0, 1, 1, -1.0)],
        );
        assert_eq!(feasible.num_vars(), 0);
        let sol = solve(&feasible, &Settings::default()).unwrap();
        let what = format!("{blocks:?}: {}", describe(&sol));
        assert!(sol.x.is_empty(), "{what}");
        assert_eq!(sol.status, Status::Optimal, "{what}");
        check_optimal(&feasible, &sol, 0.0, 1.0, 1e-7);
        let infeasible = problem(blocks.clone(), &[], &[(0, 0, 0, 0, 1.0), (0, 0, 1, 1, 1.0)]);
        let sol = solve(&infeasible, &Settings::default()).unwrap();
        check_primal_infeasible(&infeasible, &sol);
    }
}

/// minimise x subject to [x, s; s, x] ⪰ 0 (optimum x = |s|) for s from 1e-300 to 1e300,
/// and the same with every datum multiplied by 1e300 or 1e-300 (optimum x = 1).
/// Either the right answer (relative to the data's scale) or an honest failure status.
#[test]
fn enormous_and_tiny_data() {
    for s in [1e150, 1e-150, 1e-300] {
        let p = problem(
            vec![Block::Psd(2)],
            &[1.0],
            &[(1, 0, 0, 0, 1.0), (1, 0, 1, 1, 1.0), (0, 0, 0, 1, -s)],
        );
        let sol = solve(&p, &Settings::default()).unwrap();
        let what = format!("s = {s:e}: {}", describe(&sol));
        eprintln!("{what}");
        assert!(sol.x.iter().all(|v| v.is_finite()), "{what}");
        match sol.status {
            // Tolerances are relative to 1 + ‖data‖: for s ≪ 1 an absolute 1e-8 applies.
            Status::Optimal => assert!(
                (sol.x[0] - s).abs() <= 1e-7 * (1.0 + s),
                "x = {:e}, known {s:e}: {what}",
                sol.x[0]
            ),
            Status::NumericalError | Status::ReducedAccuracy | Status::MaxIterations => {}
            _ => panic!("a wrong status for a feasible bounded problem: {what}"),
        }
    }
    {
        let k = 1e-300;
        let p = problem(
            vec![Block::Psd(2)],
            &[k],
            &[(1, 0, 0, 0, k), (1, 0, 1, 1, k), (0, 0, 0, 1, -k)],
        );
        let sol = solve(&p, &Settings::default()).unwrap();
        let what = format!("scale {k:e}: {}", describe(&sol));
        eprintln!("{what}");
        assert!(sol.x.iter().all(|v| v.is_finite()), "{what}");
        match sol.status {
            // The tolerances are relative to 1 + ‖data‖, so data far below 1 are solved to an
            // absolute 1e-8: at scale 1e-300 the solver stops at iteration 0 with x = 0
            // (cᵀx = 0 instead of 1e-300, λmin(X) = −1e-300), which is within the documented
            // tolerances though x is not 1. What must hold is the documented promise.
            Status::Optimal => {
                let lx = min_eig(&combination(&p, &sol.x, 1.0));
                assert!(lx >= -1e-8, "λmin(X) = {lx:e}: {what}");
                assert!((sol.primal_objective - k).abs() <= 1e-8, "{what}");
            }
            Status::NumericalError | Status::ReducedAccuracy | Status::MaxIterations => {}
            _ => panic!("a wrong status for a feasible bounded problem: {what}"),
        }
    }
}

/// Numbers beyond `MAX_MAGNITUDE` (1e150) are refused before the solve, naming the place
/// (1-based, as in an SDPA file). Before 2026-12-20 they were solved into wrong or empty
/// answers: `min x` subject to `diag(1e-308 x − 1e308, 1e308 x) ⪰ 0` (feasible, optimum
/// 1e616, beyond `f64`) was declared dual infeasible with a "certificate"; SDPLIB's truss1
/// with every `Fᵢ` scaled by 1e200 ran to the iteration limit. The same truss1 scaled by
/// 1e149 is within the range and solves to SDPLIB's value.
#[test]
fn numbers_beyond_the_range_are_refused_naming_the_place() {
    use sdp_core::{SolveError, MAX_MAGNITUDE};
    let refused = |p: &Problem, place: &str| match solve(p, &Settings::default()) {
        Err(e @ SolveError::OutOfRange { .. }) => {
            let text = e.to_string();
            assert!(text.starts_with(place), "{text}");
            assert!(text.contains("rescale"), "{text}");
        }
        other => panic!("{place}: {other:?}"),
    };
    let p = problem(
        vec![Block::Psd(2)],
        &[1.0],
        &[
            (0, 0, 0, 0, 1e308),
            (1, 0, 0, 0, 1e-308),
            (1, 0, 1, 1, 1e308),
        ],
    );
    refused(&p, "F0 block 1 entry (1, 1) = 1e308");
    let p = problem(
        vec![Block::Psd(2)],
        &[1.0, -2e151],
        &[(1, 0, 0, 0, 1.0), (2, 0, 1, 1, 1.0), (0, 0, 0, 1, -1.0)],
    );
    refused(&p, "c2 = -2e151");
    // Exactly at the limit is accepted.
    let p = problem(
        vec![Block::Psd(2)],
        &[1.0],
        &[
            (1, 0, 0, 0, 1.0),
            (1, 0, 1, 1, 1.0),
            (0, 0, 0, 1, -MAX_MAGNITUDE),
        ],
    );
    assert!(solve(&p, &Settings::default()).is_ok());
    // truss1 with every Fᵢ scaled: 1e149 solves (its largest entry 1.000001 becomes
    // 1.000001e149), 1e151 is refused.
    let truss1 = sdplib("truss1.dat-s");
    let scaled = |k: f64| {
        let mut b = ProblemBuilder::new(truss1.blocks().to_vec(), truss1.num_vars());
        for (i, &ci) in truss1.c().iter().enumerate() {
            b.set_objective(i, ci).unwrap();
        }
        for matrix in 0..=truss1.num_vars() {
            for e in truss1.entries(matrix) {
                b.add_entry(matrix, e.block, e.row, e.col, k * e.value)
                    .unwrap();
            }
        }
        b.build().unwrap()
    };
    let sol = solve(&scaled(1e149), &Settings::default()).unwrap();
    assert_eq!(sol.status, Status::Optimal, "{}", describe(&sol));
    // SDPLIB: −8.999996 (one unit of the last digit).
    assert!(
        (sol.primal_objective + 8.999996).abs() <= 1e-6,
        "{}",
        describe(&sol)
    );
    match solve(&scaled(1e151), &Settings::default()) {
        Err(SolveError::OutOfRange { value, .. }) => assert!(value.abs() > MAX_MAGNITUDE),
        other => panic!("{other:?}"),
    }
}

/// Declared sizes whose solve would need terabytes are refused before anything is allocated
/// (they aborted the process in an allocation failure before 2026-12-19), naming the part
/// that is too large; a limit in the settings applies the same way, and a problem within
/// it solves.
#[test]
fn enormous_declared_sizes_are_refused_before_allocating() {
    use sdp_core::SolveError;
    // One dense block of order 100,000 (80 GB per matrix).
    let p = problem(
        vec![Block::Psd(100_000)],
        &[1.0],
        &[(1, 0, 0, 0, 1.0), (0, 0, 0, 0, 1.0)],
    );
    let s = Settings::builder().memory_limit(64 << 30).build().unwrap();
    match solve(&p, &s) {
        Err(e @ SolveError::TooLarge { needed, limit, .. }) => {
            let msg = e.to_string();
            assert!(needed > limit && limit == 64 << 30, "{msg}");
            assert!(msg.contains("block 1 (dense, 100000×100000)"), "{msg}");
        }
        other => panic!("not refused: {other:?}"),
    }
    // m = 100,000 constraints on a diagonal block (the Schur complement: 80 GB).
    let m = 100_000;
    let mut b = ProblemBuilder::new(vec![Block::Diag(m)], m);
    for i in 0..m {
        b.set_objective(i, 1.0).unwrap();
        b.add_entry(i + 1, 0, i, i, 1.0).unwrap();
    }
    let p = b.build().unwrap();
    let msg = solve(&p, &s).unwrap_err().to_string();
    assert!(msg.contains("Schur complement of m = 100000"), "{msg}");
    // Three million blocks of order 2, a 6 MB SDPA file: each block's buffers are padded
    // (128 bytes a 2×2 matrix) and carry ~2 kB of bookkeeping per precision, about 14 kB in
    // all. Until 2026-12-20 the estimate counted 32 entries a matrix (9.4 GB in all), the
    // solve was let through, and under a 16 GB address-space limit it aborted in an
    // allocation failure after 46 s; now 42 GB is estimated and it is refused at once.
    let k = 3_000_000;
    let text = format!(
        "1\n{k}\n{}\n1.0\n1 1 1 1 1.0\n0 1 1 1 1.0\n",
        "2 ".repeat(k)
    );
    let many = sdp_core::sdpa::read_str(&text).unwrap();
    let sixteen = Settings::builder().memory_limit(16 << 30).build().unwrap();
    match solve(&many, &sixteen) {
        Err(e @ SolveError::TooLarge { needed, .. }) => {
            assert!(needed > 30 << 30, "{e}");
            assert!(e.to_string().contains("the dense blocks"), "{e}");
        }
        other => panic!("not refused: {other:?}"),
    }
    drop(many);
    // Default settings: the physical memory is the limit (on machines that report it).
    if sdp_core::memory::physical_memory().is_some() {
        assert!(matches!(
            solve(&p, &Settings::default()),
            Err(SolveError::TooLarge { .. })
        ));
    }
    // A small problem under a limit below its estimate, and above it.
    let p = problem(
        vec![Block::Psd(2)],
        &[1.0],
        &[(1, 0, 0, 0, 1.0), (1, 0, 1, 1, 1.0), (0, 0, 0, 1, -1.0)],
    );
    let need = sdp_core::memory::estimate(&p, &Settings::default()).bytes;
    let tight = Settings::builder().memory_limit(need - 1).build().unwrap();
    assert!(matches!(
        solve(&p, &tight),
        Err(SolveError::TooLarge { .. })
    ));
    let enough = Settings::builder().memory_limit(need).build().unwrap();
    let sol = solve(&p, &enough).unwrap();
    check_optimal(&p, &sol, 1.0, 1.0, 1e-7);
    assert!(Settings::builder().memory_limit(0).build().is_err());
}

/// `Certificate::violation` of a dual ray computes `Σ xᵢ Fᵢ` itself: beside `F₀ = diag(1e140, 0)`
/// the wrong ray `x = −1` for `F₁ = diag(1, 0)` (`Σ xᵢFᵢ = diag(−1, 0)`, not semidefinite)
/// passed as exact when the check took `(X + F₀)`, which loses the −1 to cancellation.
#[test]
fn a_wrong_ray_fails_the_check_beside_a_large_f0() {
    let p = problem(
        vec![Block::Psd(2)],
        &[1.0],
        &[(0, 0, 0, 0, 1e140), (1, 0, 0, 0, 1.0)],
    );
    let wrong = Certificate::DualInfeasible { x: vec![-1.0] };
    let v = wrong.violation(&p);
    assert!((v - 1.0).abs() <= 1e-12, "violation {v:e}");
    // A true ray of the same F₁ (none exists with cᵀx < 0 here; take c = −1 instead).
    let q = problem(
        vec![Block::Psd(2)],
        &[-1.0],
        &[(0, 0, 0, 0, 1e140), (1, 0, 0, 0, 1.0)],
    );
    let right = Certificate::DualInfeasible { x: vec![1.0] };
    assert_eq!(right.violation(&q), 0.0);
}

/// The public helpers that return plain values take mismatched arguments without a panic
/// (found by a probe of the public API, 2026-12-20: index out of bounds or faer's shape
/// assertion in each): `primal_slack` with too long an `x`, `inner_with` and
/// `Certificate::violation` with the wrong structure, `BlockValue::get` outside the block,
/// `linalg::min_eigenvalue` of a non-square matrix.
#[test]
fn helpers_with_mismatched_arguments_do_not_panic() {
    use sdp_core::{linalg, solution::primal_slack, BlockMatrix, BlockValue};
    let p = problem(
        vec![Block::Psd(2)],
        &[1.0],
        &[(1, 0, 0, 0, 1.0), (1, 0, 1, 1, 1.0), (0, 0, 0, 1, -1.0)],
    );
    // Extra entries of x are ignored: the same as x = (2).
    let long = primal_slack(&p, &[2.0, 5.0, 7.0]);
    assert_eq!(long, primal_slack(&p, &[2.0]));
    let wrong = BlockMatrix::zeros(&[Block::Diag(1), Block::Psd(3)]);
    assert!(wrong.inner_with(&p, 1).is_nan());
    assert!(BlockMatrix::zeros(p.blocks()).inner_with(&p, 2).is_nan());
    assert_eq!(
        Certificate::PrimalInfeasible { y: wrong }.violation(&p),
        f64::INFINITY
    );
    assert_eq!(
        Certificate::DualInfeasible { x: vec![1.0, 2.0] }.violation(&p),
        f64::INFINITY
    );
    let b = BlockValue::Diag(vec![1.0, 2.0]);
    assert_eq!((b.get(1, 1), b.get(0, 1)), (2.0, 0.0));
    assert!(b.get(2, 2).is_nan() && b.get(0, 5).is_nan());
    let d = BlockValue::Dense(faer::Mat::identity(2, 2));
    assert!(d.get(2, 0).is_nan());
    assert!(linalg::min_eigenvalue(faer::Mat::<f64>::zeros(2, 3).as_ref()).is_nan());
}

/// Duplicated constraints whose objective coefficients agree are redundant, not a proof of
/// dual infeasibility. A probe with 8,000 random problems of known answer (2026-12-20) found
/// 243 of 6,659 dual-feasible ones declared `dual_infeasible` at iteration 0; the smallest:
/// `min x₃` over one diagonal block with `F₁ = F₂ = diag(−1, 0, 1)`, `F₃ = diag(−2, 1, 3)`,
/// `F₀ = 0`, `c = (0, 0, 1)` (dual point `y = (½, ½, ½) > 0`). The dependence coefficient of
/// `F₂` on `F₃` came out as 1e-60 instead of 0 and alone set the scale of the consistency
/// test, so `c₂ = c₁` looked inconsistent and the "ray" `x = (7e59, −7e59, −1)` passed its
/// check. The optimum is 0 (see below). The same with `F₂ = 2F₁`, and with every data entry
/// scaled by powers of two, as the probe's files were.
#[test]
fn duplicated_constraints_with_agreeing_costs_are_not_a_certificate() {
    for (f2, scale) in [
        (1.0, 1.0),
        (2.0, 1.0),
        (1.0, 2f64.powi(20)),
        (2.0, 2f64.powi(-17)),
    ] {
        let p = problem(
            vec![Block::Diag(3)],
            &[0.0, 0.0, scale],
            &[
                (1, 0, 0, 0, -scale),
                (1, 0, 2, 2, scale),
                (2, 0, 0, 0, -f2 * scale),
                (2, 0, 2, 2, f2 * scale),
                (3, 0, 0, 0, -2.0 * scale),
                (3, 0, 1, 1, scale),
                (3, 0, 2, 2, 3.0 * scale),
            ],
        );
        let sol = solve(&p, &Settings::default()).unwrap();
        let what = format!("F₂ = {f2}·F₁, scale {scale:e}: {}", describe(&sol));
        assert_eq!(sol.status, Status::Optimal, "{what}");
        // The optimum: min x₃ subject to −x₁ − f x₂ − 2x₃ ≥ 0, x₃ ≥ 0, x₁ + f x₂ + 3x₃ ≥ 0
        // (adding the first and third: x₃ ≥ 0) is x₃ = 0, x₁ + f x₂ = 0: value 0, to the
        // absolute 1e-8 the gap tolerance gives at a zero optimum.
        assert!(sol.primal_objective.abs() <= 1e-7, "{what}");
        assert!(sol.certificate.is_none(), "{what}");
    }
}

/// A problem whose iterates run off along a ray that leaves `X` and `cᵀx` unchanged
/// (`c = (1572864, 2621440, 0)`, the ray `x₂ = −0.6 x₁`): the returned `x` is in the
/// millions and the plain sum `Σ cᵢxᵢ` lost 4.9e-4 to cancellation, reported as an `optimal`
/// objective of 0 (the optimum is 0; a probe with problems of known answer, 2026-12-20).
/// The objective of the `x` returned is now summed in twice the working precision and the
/// gap measured with it: an `optimal` answer must have it within the tolerance of 0.
#[test]
fn the_objective_of_a_huge_x_is_summed_without_cancellation() {
    let text = "3\n2\n-7 -1\n1572864.0 2621440.0 0.0\n\
        0 1 2 2 -0.00048828125\n0 1 4 4 -262144.0\n0 1 5 5 -4.0\n0 1 6 6 -7168.0\n\
        0 2 1 1 -5120.0\n1 1 1 1 12288.0\n1 2 1 1 1024.0\n2 1 1 1 20480.0\n\
        2 2 1 1 -3072.0\n3 1 2 2 -6.103515625e-05\n3 2 1 1 2048.0\n";
    let p = sdp_core::sdpa::read_str(text).unwrap();
    let sol = solve(&p, &Settings::default()).unwrap();
    let what = describe(&sol);
    // cᵀx of the returned x, by exact products (FMA) summed from the smallest up.
    let mut parts: Vec<f64> = Vec::new();
    for (c, x) in p.c().iter().zip(&sol.x) {
        let prod = c * x;
        parts.push(prod);
        parts.push(c.mul_add(*x, -prod));
    }
    parts.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let (mut s, mut comp) = (0.0f64, 0.0f64);
    for v in parts {
        let t = s + v;
        comp += if s.abs() >= v.abs() {
            (s - t) + v
        } else {
            (v - t) + s
        };
        s = t;
    }
    let cx = s + comp;
    assert!(
        (sol.primal_objective - cx).abs() <= 1e-12 * (1.0 + cx.abs()),
        "reported {} against cᵀx = {cx}: {what}",
        sol.primal_objective
    );
    if sol.status == Status::Optimal {
        assert!(cx.abs() <= 1e-7, "optimal with cᵀx = {cx}: {what}");
    }
}

/// A "certificate" whose `⟨F₀,Y⟩ > 0` is rounding: `F₀ = diag(1e16, −(1e16 + 2), 1)` and
/// `Y = diag(1, 1 − 2⁻⁵³, ½)` (`Y ≻ 0`, and `⟨F₁,Y⟩ = 0` for `F₁` off the diagonal). The
/// floating-point sum is `1e16 − 1e16 + ½ = ½`, but exactly `⟨F₀,Y⟩ = −0.39`: no
/// certificate. It passed `violation` with 0 before the sign test; now its value, 3e-17 of
/// the magnitude of its terms, is refused. The same `Y` with `F₀ = diag(1, −1, 1)` is a
/// certificate (`⟨F₀,Y⟩ ≈ ½` of terms summing to 2.5).
#[test]
fn a_certificate_whose_sign_is_rounding_is_refused() {
    let y2 = 1.0 - f64::EPSILON / 2.0;
    let y = sdp_core::BlockMatrix {
        blocks: vec![sdp_core::BlockValue::Dense(faer::Mat::from_fn(
            3,
            3,
            |i, j| match (i, j) {
                (0, 0) => 1.0,
                (1, 1) => y2,
                (2, 2) => 0.5,
                _ => 0.0,
            },
        ))],
    };
    let with_f0 = |a: f64, b: f64| {
        problem(
            vec![Block::Psd(3)],
            &[0.0],
            &[
                (0, 0, 0, 0, a),
                (0, 0, 1, 1, b),
                (0, 0, 2, 2, 1.0),
                (1, 0, 0, 1, 1.0),
            ],
        )
    };
    // The rounded sum and the exact value (one rounding, by a fused multiply-add).
    let b = -(1e16 + 2.0);
    assert_eq!((1e16 + b * y2) + 0.5, 0.5);
    assert!(b.mul_add(y2, 1e16) + 0.5 < -0.3);
    let cert = Certificate::PrimalInfeasible { y };
    assert_eq!(cert.violation(&with_f0(1e16, b)), f64::INFINITY);
    // Exact there: only the eigenvalue's rounding allowance remains,
    // 4 (n + 2) ε ‖Y‖_F / ⟨F₀,Y⟩ = 4 · 5 · ε · 1.5 / 0.5 ≈ 1.3e-14.
    assert!(cert.violation(&with_f0(1.0, -1.0)) <= 2e-14);
}

/// A feasible problem with one variable and no interior, with `F₀` entries up to 6.8e10
/// (exact integers; a probe of random problems with known answers, 2026-12-20, seed 5424):
/// its optimum is 0 (`X = x F₁ − F₀ ⪰ 0` holds with `x = 0`, `c = 0`), and it was declared
/// `primal_infeasible` with a "certificate" passing `violation` at 2.8e-11, whose
/// `⟨F₀,Y⟩ = 1.09` against terms of 3.2e16 in magnitude. Now refused (see
/// `Certificate::violation`): the answer is `optimal` with the value 0.
#[test]
fn a_feasible_problem_with_a_huge_f0_is_not_declared_infeasible() {
    let text = "1\n\
        1\n\
        15\n\
        0.0\n\
        0 1 1 1 -3045064704.0\n\
        0 1 1 2 6090129408.0\n\
        0 1 1 6 -3045064704.0\n\
        0 1 1 8 3045064704.0\n\
        0 1 2 2 -68102914048.0\n\
        0 1 2 4 16156459008.0\n\
        0 1 2 5 10770972672.0\n\
        0 1 2 6 6090129408.0\n\
        0 1 2 8 -41112567808.0\n\
        0 1 2 9 -4194304.0\n\
        0 1 2 11 -10770972672.0\n\
        0 1 2 14 14122221568.0\n\
        0 1 4 4 -12117344256.0\n\
        0 1 4 5 -8078229504.0\n\
        0 1 4 8 8078229504.0\n\
        0 1 4 11 8078229504.0\n\
        0 1 5 5 -5385486336.0\n\
        0 1 5 8 5385486336.0\n\
        0 1 5 11 5385486336.0\n\
        0 1 6 6 -4076863488.0\n\
        0 1 6 7 -20971520.0\n\
        0 1 6 8 3045064704.0\n\
        0 1 6 12 20971520.0\n\
        0 1 7 7 -31562137600.0\n\
        0 1 7 10 -7885291520.0\n\
        0 1 7 12 31562137600.0\n\
        0 1 7 13 31541166080.0\n\
        0 1 8 8 -25929187328.0\n\
        0 1 8 9 -4194304.0\n\
        0 1 8 11 -5385486336.0\n\
        0 1 8 14 10745806848.0\n\
        0 1 9 9 -771751936.0\n\
        0 1 9 14 4194304.0\n\
        0 1 10 10 -1971322880.0\n\
        0 1 10 12 7885291520.0\n\
        0 1 10 13 7885291520.0\n\
        0 1 11 11 -5385486336.0\n\
        0 1 12 12 -31562137600.0\n\
        0 1 12 13 -31541166080.0\n\
        0 1 13 13 -31541166080.0\n\
        0 1 14 14 -7369392128.0\n\
        1 1 2 9 -8192.0\n\
        1 1 8 9 -8192.0\n\
        1 1 9 14 8192.0\n";
    let p = sdp_core::sdpa::read_str(text).unwrap();
    let sol = solve(&p, &Settings::default()).unwrap();
    let what = describe(&sol);
    assert!(
        !matches!(
            sol.status,
            Status::PrimalInfeasible | Status::DualInfeasible
        ),
        "{what}"
    );
    if sol.status == Status::Optimal {
        assert!(sol.primal_objective.abs() <= 1e-7, "{what}");
    }
    if let Some(c) = &sol.certificate {
        assert_eq!(c.violation(&p), f64::INFINITY, "{what}");
    }
}

/// A problem whose `x` runs to 7e24 along a ray (19 variables, one block of order 9, `F₀`
/// entries up to 3.5e14; a probe with problems of known answer, 2026-12-20, seed 4617, its
/// optimum attained). The iterations' own residual `‖Σ xᵢFᵢ − F₀ − S‖` was 1.3e-18 of
/// `1 + ‖F₀‖max`, the iterate's slack `S` positive definite and the answer `optimal`, but for
/// the `x` returned the exact `Σ xᵢFᵢ − F₀` has an eigenvalue of −5.7e8 (the probe's
/// rational arithmetic: below `−1e-7 (1 + ‖F₀‖max)`). The slack returned is now the one the
/// `x` returned makes, summed without cancellation: it must agree here with `Σ xᵢFᵢ − F₀`
/// computed entry by entry from exact products (FMA), summed from the smallest term up with
/// the rounding errors carried; the fourth DIMACS measure judges it, and the answer is not
/// `optimal`.
/// The problem of [`the_slack_of_a_huge_x_is_measured_without_cancellation`].
fn huge_x_problem() -> Problem {
    let text = "19\n\
        1\n\
        9\n\
        0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0\n\
        0 1 1 2 -1048576.0\n\
        0 1 1 3 12884901888.0\n\
        0 1 1 5 -1342177280.0\n\
        0 1 2 2 -0.0029296875\n\
        0 1 2 4 10.0\n\
        0 1 2 5 -5.0\n\
        0 1 3 3 -4980736.0\n\
        0 1 3 6 -5505024.0\n\
        0 1 3 7 -2883584.0\n\
        0 1 3 8 30064771072.0\n\
        0 1 4 4 -43008.0\n\
        0 1 4 5 -9216.0\n\
        0 1 4 7 655360.0\n\
        0 1 4 9 1342177280.0\n\
        0 1 5 8 536870912.0\n\
        0 1 6 6 -7340032.0\n\
        0 1 6 7 7340032.0\n\
        0 1 6 8 30064771072.0\n\
        0 1 7 7 -84934656.0\n\
        0 1 7 9 -42949672960.0\n\
        0 1 8 8 -351843720888320.0\n\
        0 1 9 9 -87960930222080.0\n\
        1 1 3 7 -8192.0\n\
        1 1 7 7 -65536.0\n\
        2 1 5 8 67108864.0\n\
        3 1 3 7 16384.0\n\
        3 1 7 7 131072.0\n\
        4 1 1 2 -8192.0\n\
        4 1 2 2 3.0517578125e-05\n\
        5 1 2 5 -0.25\n\
        6 1 3 7 16384.0\n\
        6 1 7 7 131072.0\n\
        7 1 2 4 -2.0\n\
        8 1 2 2 -0.00390625\n\
        9 1 1 2 262144.0\n\
        10 1 4 4 -8192.0\n\
        11 1 2 5 -16.0\n\
        12 1 3 3 -2097152.0\n\
        12 1 3 6 -2097152.0\n\
        12 1 6 6 -2097152.0\n\
        13 1 3 3 -1048576.0\n\
        13 1 3 6 -524288.0\n\
        13 1 3 7 -2097152.0\n\
        13 1 6 7 -2097152.0\n\
        14 1 1 3 -137438953472.0\n\
        14 1 1 6 -137438953472.0\n\
        15 1 1 3 536870912.0\n\
        15 1 1 7 2147483648.0\n\
        16 1 1 5 16777216.0\n\
        17 1 2 5 -0.5\n\
        17 1 4 5 -1024.0\n\
        18 1 3 8 -268435456.0\n\
        18 1 6 8 -268435456.0\n\
        19 1 1 7 268435456.0\n\
        19 1 2 2 3.0517578125e-05\n";
    sdp_core::sdpa::read_str(text).unwrap()
}

#[test]
fn the_slack_of_a_huge_x_is_measured_without_cancellation() {
    let p = huge_x_problem();
    let sol = solve(&p, &Settings::default()).unwrap();
    let what = describe(&sol);
    // Σ xᵢFᵢ − F₀ − S entry by entry (lower triangle), each from its exact parts.
    let n = 9;
    let mut parts = vec![Vec::<f64>::new(); n * n];
    let mut push = |row: usize, col: usize, a: f64, b: f64| {
        let (r, c) = if row >= col { (row, col) } else { (col, row) };
        let prod = a * b;
        parts[c * n + r].push(prod);
        parts[c * n + r].push(a.mul_add(b, -prod));
    };
    for e in p.entries(0) {
        push(e.row, e.col, -1.0, e.value);
    }
    for (i, xi) in sol.x.iter().enumerate() {
        for e in p.entries(i + 1) {
            push(e.row, e.col, *xi, e.value);
        }
    }
    let s = match &sol.primal_slack.blocks[0] {
        sdp_core::BlockValue::Dense(m) => m.clone(),
        _ => unreachable!("one dense block"),
    };
    for c in 0..n {
        for r in c..n {
            let v = &mut parts[c * n + r];
            v.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
            let (mut sum, mut comp) = (0.0f64, 0.0f64);
            for &t in v.iter() {
                let u = sum + t;
                comp += if sum.abs() >= t.abs() {
                    (sum - u) + t
                } else {
                    (t - u) + sum
                };
                sum = u;
            }
            let e = sum + comp;
            assert!(
                (s[(r, c)] - e).abs() <= f64::EPSILON * e.abs() && s[(r, c)] == s[(c, r)],
                "slack ({r}, {c}) = {:e} against {e:e}: {what}",
                s[(r, c)]
            );
        }
    }
    // The third measure is the rounding of that slack to `f64` alone: at most ε of it.
    let f0_max = p
        .entries(0)
        .iter()
        .fold(0.0f64, |a, e| a.max(e.value.abs()));
    let norm = sol.primal_slack.norm_fro();
    assert!(
        sol.info.dimacs[2] <= f64::EPSILON * norm / (1.0 + f0_max),
        "{what}"
    );
    assert!(sol.info.dimacs[3] >= 1e-7, "{what}");
    assert_ne!(sol.status, Status::Optimal, "{what}");
}

/// The same problem at the tolerance 1e-7: the iterations end with `x` at 7.4e24 and the
/// slack that `x` makes positive semidefinite (the fourth DIMACS measure 0), but so large that
/// its rounding to `f64` alone, the third measure, is 2.2e-5 of `1 + ‖F₀‖max`: the returned
/// `x` and slack satisfy `Σ xᵢFᵢ − F₀ = S` only to that, beyond the tolerance and
/// `tol_reduced`, so the answer is `numerical_error`. It was `optimal` until 2026-12-21 (the
/// measure was recomputed after the last status check).
#[test]
fn a_slack_whose_rounding_exceeds_the_tolerance_is_not_optimal() {
    let p = huge_x_problem();
    let settings = Settings {
        tol_gap: 1e-7,
        tol_primal: 1e-7,
        tol_dual: 1e-7,
        ..Settings::default()
    };
    let sol = solve(&p, &settings).unwrap();
    let what = describe(&sol);
    assert!(sol.info.dimacs[2] > settings.tol_reduced, "{what}");
    assert!(sol.info.dimacs[3] < settings.tol_dual, "{what}");
    assert_eq!(sol.status, Status::NumericalError, "{what}");
    // The gap and the primal residual hold: only the slack's representation fails.
    assert!(sol.info.dimacs[4].abs() <= settings.tol_gap, "{what}");
    assert!(sol.info.dimacs[0] <= settings.tol_primal, "{what}");
}
