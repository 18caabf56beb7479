//! The random Theorem 1 family of the scaling study against independent references: for one
//! vertex, Theorem 1's bound `tr Γ` is the LQR H₂ cost `Bwᵀ X Bw` of the CARE solution `X`
//! (`AᵀX + XA − X Bu R⁻¹ Buᵀ X + Q = 0`); for several vertices the gain must stabilise every
//! vertex (closed-loop eigenvalues computed by faer, not by the LMI solver).

use benchmarks::{measure_theorem1, theorem1_instance, Theorem1Family, Theorem1Instance};
use faer::Mat;
use synthesis::model::Descriptor;
use synthesis::riccati::care;
use synthesis::theorem1::{theorem1, LmiOptions, Theorem1Solution};

/// Theorem 1 on `vertices` with the instance's `Q` and `R` and the default options.
fn solve(vertices: &[Descriptor], inst: &Theorem1Instance) -> Theorem1Solution {
    theorem1(
        vertices,
        inst.q.as_ref(),
        inst.r.as_ref(),
        &LmiOptions::default(),
    )
    .unwrap()
}

/// The one-vertex instance with `n` states, Theorem 1 solved on it, and the LQR cost
/// `Bwᵀ X Bw` of its CARE solution (the independent reference for `tr Γ`).
fn one_vertex(n: usize) -> (Theorem1Solution, f64) {
    let inst = theorem1_instance(n, 1).unwrap();
    let v = &inst.vertices[0];
    let x = care(v.a(), v.bu(), inst.q.as_ref(), inst.r.as_ref())
        .unwrap()
        .x;
    let bw = v.bw();
    let reference = (bw.transpose() * &x * bw)[(0, 0)];
    let sol = solve(&inst.vertices, &inst);
    (sol, reference)
}

#[test]
fn one_vertex_bound_equals_the_lqr_cost() {
    for n in [2, 4, 6] {
        let (sol, reference) = one_vertex(n);
        assert_eq!(sol.status, sdp_core::Status::Optimal, "n = {n}");
        let rel = (sol.trace_gamma - reference).abs() / reference;
        assert!(
            rel < 1e-5,
            "n = {n}: tr Γ = {} but Bwᵀ X Bw = {reference} (rel. error {rel:.2e})",
            sol.trace_gamma
        );
    }
}

/// A large instance (n = 32 states, 8 inputs: m = 785 scalar variables): double precision
/// alone stalls at about 5e-7 there, so this is `optimal` only through the double-double
/// end game (`Settings::extended_budget`; with the 1e8 of 2026-12-16 and before it ended
/// `reduced_accuracy`), and the bound is still the LQR cost of the CARE solution.
#[test]
fn large_one_vertex_instance_is_optimal_at_the_lqr_cost() {
    let (sol, reference) = one_vertex(32);
    let info = &sol.lmi.sdp.info;
    assert_eq!(
        sol.status,
        sdp_core::Status::Optimal,
        "{} iterations ({} in double-double), DIMACS {:?}",
        info.iterations,
        info.extended_iterations,
        info.dimacs
    );
    assert!(
        info.extended_iterations > 0,
        "double precision alone stalls here"
    );
    let rel = (sol.trace_gamma - reference).abs() / reference;
    assert!(
        rel < 1e-6,
        "tr Γ = {} but Bwᵀ X Bw = {reference} (rel. error {rel:.2e})",
        sol.trace_gamma
    );
}

#[test]
fn gain_stabilises_every_vertex() {
    for (n, vertices) in [(4, 8), (6, 4)] {
        let inst = theorem1_instance(n, vertices).unwrap();
        let sol = solve(&inst.vertices, &inst);
        assert_eq!(
            sol.status,
            sdp_core::Status::Optimal,
            "n = {n}, N = {vertices}"
        );
        for (i, v) in inst.vertices.iter().enumerate() {
            let acl: Mat<f64> = v.a() + v.bu() * &sol.k; // E = I, u = K x
            let eigs = acl.eigenvalues().unwrap();
            let max_re = eigs.iter().map(|z| z.re).fold(f64::MIN, f64::max);
            assert!(
                max_re < 0.0,
                "n = {n}, N = {vertices}: vertex {i} closed loop has Re λ = {max_re}"
            );
        }
        // The vertices differ (a real polytope), and the robust bound is at least the
        // nominal-free one-vertex bound of its first vertex.
        let one = solve(&inst.vertices[..1], &inst);
        assert!(sol.trace_gamma >= one.trace_gamma * (1.0 - 1e-6));
    }
}

#[test]
fn measurement_reports_sizes_of_the_lowered_sdp() {
    // n = 4, m_u = 1, p = 1, N = 2: unknowns P (10) + Y (4) + Γ (1) = 15; blocks P (4) and,
    // per vertex, the cost bound (1 + 4) and the guaranteed-cost LMI (4 + 4 + 1).
    let inst = Theorem1Family::default().instance(4, 2).unwrap();
    let m = measure_theorem1(&inst, 1, None).unwrap();
    assert_eq!(m.size.vars, 15);
    assert_eq!(m.size.total_order, 4 + 2 * (5 + 9));
    assert_eq!(m.size.max_block, 9);
    assert_eq!(m.repeats, 1);
    assert!(m.sdp_seconds > 0.0 && m.wall_seconds >= m.sdp_seconds);
}
