//! Theorem 1, Theorem 2 and Algorithm 1: reduction to LQR in the one-vertex case, the observer's
//! stability on the MIP, and the MIP tables against the article (spec §4–§8).

use faer::linalg::solvers::DenseSolveCore;
use faer::{mat, Mat};
use synthesis::algorithm1::{algorithm1, spectral_abscissa, state_feedback_closed_loop};
use synthesis::model::Descriptor;
use synthesis::report::mip_report;
use synthesis::riccati::CareProblem;
use synthesis::theorem1::{theorem1, LmiOptions, Theorem1, Theorem1Solution};
use synthesis::{mip, theorem2};

fn rel_err(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    (a - b).norm_l2() / b.norm_l2()
}

fn trace(m: &Mat<f64>) -> f64 {
    (0..m.nrows()).map(|i| m[(i, i)]).sum()
}

/// A 3-state, 1-input, 2-disturbance test plant (unstable, controllable).
fn plant(e: Mat<f64>) -> Descriptor {
    let a = mat![[0.0, 1.0, 0.0], [2.0, -0.5, 1.0], [-1.0, 0.3, -1.0]];
    let bu = mat![[0.0], [1.0], [0.5]];
    let bw = mat![[0.2, 0.0], [0.0, 1.0], [0.1, 0.3]];
    Descriptor::new(e, a, bu, bw).unwrap()
}

/// Theorem 1 at one vertex versus the LQR of `(E⁻¹A, E⁻¹Bu)`: `K = −R⁻¹B̄ᵀX`, and the optimal
/// `Ψ = P⁻¹` of Lemma 1 is the Riccati solution `X`, so `P = X⁻¹` and
/// `tr Γ = tr(ΩᵀXΩ)` with `Ω = E⁻¹Bw` (for `E = I`: `tr(BwᵀXBw)`).
fn check_lqr(e: Mat<f64>) {
    let d = plant(e);
    let ss = d.to_state_space().unwrap();
    let q = mat![[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 3.0]];
    let r = mat![[0.7]];
    let care = CareProblem::new(ss.a.as_ref(), ss.bu.as_ref(), q.as_ref(), r.as_ref())
        .solve()
        .unwrap();
    let k_lqr = -&care.g;
    let cost = trace(&(ss.bw.transpose() * &care.x * &ss.bw));

    // Tighter than the default 1e-8: K = Y P⁻¹ enters the cost only to second order, so it is
    // about the square root of the gap less accurate than tr Γ.
    let options = LmiOptions {
        settings: Some(
            sdp_core::Settings::builder()
                .tolerance(1e-10)
                .build()
                .unwrap(),
        ),
        ..LmiOptions::default()
    };
    let s = theorem1(std::slice::from_ref(&d), q.as_ref(), r.as_ref(), &options).unwrap();
    let ek = rel_err(&s.k, &k_lqr);
    let eg = (s.trace_gamma - cost).abs() / cost;
    let x_inv = care.x.partial_piv_lu().inverse();
    let ep = rel_err(&s.p, &x_inv);
    println!(
        "K = {:?}\nK_lqr = {:?}\nrel err K {ek:.2e}, tr Γ {eg:.2e}, P {ep:.2e}, status {}, {:?}",
        s.k, k_lqr, s.status, s.solve_time
    );
    assert!(ek < 1e-5, "K: relative error {ek:.3e}");
    assert!(
        eg < 1e-5,
        "tr Γ = {} vs tr(ΩᵀXΩ) = {cost}: {eg:.3e}",
        s.trace_gamma
    );
    assert!(ep < 1e-4, "P vs X⁻¹: relative error {ep:.3e}");
}

#[test]
fn theorem1_one_vertex_identity_e_is_lqr() {
    check_lqr(Mat::identity(3, 3));
}

#[test]
fn theorem1_one_vertex_nonsingular_e_is_lqr_of_state_space() {
    check_lqr(mat![[1.0, 0.0, 0.0], [0.0, 2.5, 0.3], [0.0, 0.1, 0.05]]);
}

#[test]
fn theorem1_weight_sweep_matches_fresh_model() {
    let d = plant(Mat::identity(3, 3));
    let q = Mat::<f64>::identity(3, 3);
    let o = LmiOptions::default();
    let mut t = Theorem1::new(
        std::slice::from_ref(&d),
        q.as_ref(),
        mat![[1.0]].as_ref(),
        &o,
    )
    .unwrap();
    t.solve().unwrap();
    t.set_r(mat![[4.0]].as_ref()).unwrap();
    let swept = t.solve().unwrap();
    let fresh = theorem1(
        std::slice::from_ref(&d),
        q.as_ref(),
        mat![[4.0]].as_ref(),
        &o,
    )
    .unwrap();
    assert!(rel_err(&swept.k, &fresh.k) < 1e-6);
    assert!(t.set_r(mat![[-1.0]].as_ref()).is_err());
    assert!(t.set_r(Mat::<f64>::identity(2, 2).as_ref()).is_err());
}

#[test]
fn theorem1_rejects_bad_input() {
    let d = plant(Mat::identity(3, 3));
    let o = LmiOptions::default();
    assert!(theorem1(
        &[],
        Mat::<f64>::identity(3, 3).as_ref(),
        mat![[1.0]].as_ref(),
        &o
    )
    .is_err());
    assert!(theorem1(
        std::slice::from_ref(&d),
        Mat::<f64>::identity(2, 2).as_ref(),
        mat![[1.0]].as_ref(),
        &o
    )
    .is_err());
}

#[test]
fn theorem2_observer_stabilises_every_mip_vertex() {
    let red = mip::polytope_reduced().unwrap();
    let nominal = red.nominal();
    let w_f = mip::noise_weight_factor(nominal).unwrap();
    let res = algorithm1(
        &red,
        Mat::<f64>::identity(3, 3).as_ref(),
        mat![[1.0]].as_ref(),
        mip::output_matrix().as_ref(),
        w_f.as_ref(),
        mip::measurement_noise().as_ref(),
        &LmiOptions::default(),
    )
    .unwrap();
    assert_eq!((res.controller.l.nrows(), res.controller.l.ncols()), (3, 2));
    for v in red.vertices() {
        let a = spectral_abscissa(res.controller.closed_loop(v).unwrap().as_ref()).unwrap();
        assert!(
            a < 0.0,
            "augmented closed loop unstable at a vertex: max Re λ = {a}"
        );
        // The dual matrices G_i are the transposes of the observer-free loop Ē⁻¹Ã.
        let g = theorem2::dual_matrix(v, nominal, res.controller.k.as_ref()).unwrap();
        assert_eq!((g.nrows(), g.ncols()), (6, 6));
    }
    // State-feedback part alone is stable at every vertex too.
    for v in red.vertices() {
        let a = spectral_abscissa(
            state_feedback_closed_loop(v, res.controller.k.as_ref())
                .unwrap()
                .as_ref(),
        )
        .unwrap();
        assert!(a < 0.0);
    }
}

#[test]
fn mip_tables_against_article() {
    let rep = mip_report(&LmiOptions::default()).unwrap();
    println!("{}", rep.to_text());
    for row in &rep.table5 {
        assert!(
            row.max_abs_deviation_percent() < 5.0,
            "Table 5 R = {}: {:.2} %",
            row.r,
            row.max_abs_deviation_percent()
        );
    }
    for row in rep.table2.iter().chain(&rep.table3) {
        assert!(
            row.max_abs_deviation_percent() < 15.0,
            "Tables 2/3 R = {}: {:.2} %",
            row.r,
            row.max_abs_deviation_percent()
        );
        // With B as in §7 and u = K x the stabilising gains are all positive (spec §8).
        for j in 0..row.gain.ncols() {
            assert!(row.gain[(0, j)] > 0.0);
        }
    }
    // Table 4's first column within ~15 % (§8); the second column is known not to match.
    for row in &rep.table4 {
        let dev = row.deviation_percent();
        for i in 0..3 {
            assert!(
                dev[(i, 0)].abs() < 20.0,
                "Table 4 R = {} L[{i},0]: {:.2} %",
                row.r,
                dev[(i, 0)]
            );
        }
    }
    assert!(rep.lqe.max_abs_deviation_percent() < 10.0);
    for row in rep
        .table2
        .iter()
        .chain(&rep.table3)
        .chain(&rep.table4)
        .chain(&rep.table5)
        .chain(std::iter::once(&rep.lqe))
    {
        assert!(row.robustness.stable(), "unstable design, R = {}", row.r);
        assert_eq!(row.robustness.grid.points, 25);
    }
    // Lemma 1: the actual cost at every vertex is bounded by tr Γ (computed from a Lyapunov
    // equation, independently of the LMI solution).
    for row in rep.table2.iter().chain(&rep.table3) {
        let c = row.costs.expect("Theorem 1 rows carry the cost check");
        let bound = row.cost_bound.unwrap();
        assert!(
            c.vertices > 0.5 * bound && c.vertices <= bound * (1.0 + 1e-6),
            "R = {}: J = {} at the vertices, tr Γ = {bound}",
            row.r,
            c.vertices
        );
    }
    let js = rep.to_json();
    assert_eq!(js["table2"].as_array().unwrap().len(), 3);
    assert_eq!(js["table3"][0]["K"].as_array().unwrap().len(), 3);
    assert_eq!(js["table4"][2]["L"].as_array().unwrap().len(), 3);
    assert_eq!(js["table2"][0]["R"], 1);
    assert_eq!(js["lqe"]["L"][0].as_array().unwrap().len(), 2);
}

/// `tr Γ` of a warm-started and a cold solve agree to 1e-6 relative.
fn assert_same_trace(r: f64, w: &Theorem1Solution, c: &Theorem1Solution) {
    let dt = (w.trace_gamma - c.trace_gamma).abs() / c.trace_gamma;
    assert!(
        dt < 1e-6,
        "R = {r}: tr Γ {} warm, {} cold",
        w.trace_gamma,
        c.trace_gamma
    );
}

/// Two Theorem 1 models of the MIP robot (full model, `Q = I`, `R = r`), the first
/// re-solving from its kept warm starts, the second cold.
fn warm_and_cold(r: f64) -> (Theorem1, Theorem1) {
    let poly = mip::polytope_full().unwrap();
    let n = poly.nominal().n();
    let q = Mat::<f64>::identity(n, n);
    let o = LmiOptions::default();
    let new = || Theorem1::new(poly.vertices(), q.as_ref(), mat![[r]].as_ref(), &o).unwrap();
    let (mut warm, cold) = (new(), new());
    warm.model_mut().set_warm_start(true);
    (warm, cold)
}

/// Warm-started re-solves of Theorem 1 on the MIP robot (4 vertices) over a sweep of `R`
/// agree with cold solves of the same `R`: every status `optimal`, `tr Γ` to 1e-6 relative
/// and `K = Y P⁻¹` to 3e-5 (two optimal solves at tolerance 1e-8 by different routes agree
/// to ~5e-6 on `K`, which amplifies the solver's tolerance), with fewer than half the
/// iterations.
#[test]
fn theorem1_warm_started_sweep_matches_cold_solves() {
    let (mut warm, mut cold) = warm_and_cold(0.5);
    let (mut warm_iterations, mut cold_iterations, mut warm_used) = (0, 0, 0);
    let steps = 40;
    for k in 0..steps {
        let r = 0.5 * 4f64.powf(k as f64 / (steps - 1) as f64);
        warm.set_r(mat![[r]].as_ref()).unwrap();
        cold.set_r(mat![[r]].as_ref()).unwrap();
        let (w, c) = (warm.solve().unwrap(), cold.solve().unwrap());
        assert_eq!(w.status, sdp_core::Status::Optimal, "R = {r}: warm");
        assert_eq!(c.status, sdp_core::Status::Optimal, "R = {r}: cold");
        assert_same_trace(r, &w, &c);
        assert!(
            rel_err(&w.k, &c.k) < 3e-5,
            "R = {r}: K differs by {:e}",
            rel_err(&w.k, &c.k)
        );
        warm_iterations += w.lmi.sdp.info.iterations;
        cold_iterations += c.lmi.sdp.info.iterations;
        warm_used += usize::from(w.lmi.sdp.info.warm_started);
    }
    assert!(
        warm_used >= steps - 2,
        "warm start taken {warm_used} of {steps} times"
    );
    assert!(
        2 * warm_iterations < cold_iterations,
        "{warm_iterations} iterations warm, {cold_iterations} cold"
    );
    assert_eq!(warm.model_mut().lowerings(), 1);
}

/// A chain of warm starts over the weights where the data move most from one solve to the
/// next (R from 3.5 to 10, 150 steps) stays away from the boundary of the cone: before a
/// centring step that the cone cut short was retaken for a higher target, the kept starts'
/// μ fell from solve to solve and each solve crawled (6.4 iterations per warm solve here and
/// 29 at most at 273450c; 5.5 and 23 with one retry; 4.9 and 12 with three). Every answer
/// must be `optimal` and agree with a cold solve at every tenth weight.
#[test]
fn theorem1_warm_chain_does_not_creep_to_the_boundary() {
    let (mut warm, mut cold) = warm_and_cold(3.5);
    let steps = 150;
    let (mut iterations, mut longest) = (0, 0);
    for k in 0..steps {
        let r = 3.5 * (10.0f64 / 3.5).powf(k as f64 / (steps - 1) as f64);
        warm.set_r(mat![[r]].as_ref()).unwrap();
        let w = warm.solve().unwrap();
        assert_eq!(w.status, sdp_core::Status::Optimal, "R = {r}: warm");
        if k > 0 {
            iterations += w.lmi.sdp.info.iterations;
            longest = longest.max(w.lmi.sdp.info.iterations);
        }
        if k % 10 == 5 {
            cold.set_r(mat![[r]].as_ref()).unwrap();
            assert_same_trace(r, &w, &cold.solve().unwrap());
        }
    }
    let mean = iterations as f64 / (steps - 1) as f64;
    assert!(
        mean < 5.5 && longest <= 16,
        "{mean:.2} iterations per warm solve, {longest} at most"
    );
}

/// Theorem 1 for the MIP robot in SI units has a dual `Y` whose blocks have norms of 1e12 to
/// 1e14 (`E` holds 1 and 3.5e-7). At R = 10^(−1 + 2·94/999) ≈ 0.154237, solved cold on one
/// thread, the end game's first iterate within the tolerances had λmin(Y) = −8e-3 once rounded
/// to `f64`: DIMACS error 2 of 9.0e-4, so the answer was `reduced_accuracy` (one solve in 1,000
/// of the `theorem1_resolve` example). The end game now accepts an iterate only when its
/// rounded matrices pass the cone test, and goes one iteration further here. Checked outside
/// the solver: every block of the returned `Y` and primal slack is semidefinite to within its
/// rounding (faer's eigenvalues: λmin ≥ −1e-14 λmax; with ‖Y‖ = 1e14 that is all `f64` can
/// tell, and the solver's Cholesky test and faer's parallel `llt` already disagree on one
/// 9 × 9 block), and `tr Γ` agrees with a warm-started solve of the same weight.
#[test]
fn theorem1_cold_solve_in_si_units_returns_semidefinite_matrices() {
    let r = 10f64.powf(-1.0 + 2.0 * 94.0 / 999.0);
    let poly = mip::polytope_full().unwrap();
    let n = poly.nominal().n();
    let q = Mat::<f64>::identity(n, n);
    let o = LmiOptions {
        settings: Some(sdp_core::Settings::builder().threads(1).build().unwrap()),
        ..LmiOptions::default()
    };
    let new = |r: f64| Theorem1::new(poly.vertices(), q.as_ref(), mat![[r]].as_ref(), &o).unwrap();
    let c = new(r).solve().unwrap();
    assert_eq!(
        c.status,
        sdp_core::Status::Optimal,
        "{:?}",
        c.lmi.sdp.info.dimacs
    );
    for (name, m) in [("Y", &c.lmi.sdp.dual), ("slack", &c.lmi.sdp.primal_slack)] {
        for (k, b) in m.blocks.iter().enumerate() {
            if let sdp_core::BlockValue::Dense(g) = b {
                let ev = g.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
                let (lo, hi) = (ev[0], ev[ev.len() - 1]);
                assert!(
                    lo >= -1e-14 * hi.abs(),
                    "{name} block {k}: λ in [{lo:e}, {hi:e}]"
                );
            }
        }
    }
    let mut warm = new(0.15);
    warm.model_mut().set_warm_start(true);
    warm.solve().unwrap();
    warm.set_r(mat![[r]].as_ref()).unwrap();
    let w = warm.solve().unwrap();
    assert_eq!(w.status, sdp_core::Status::Optimal);
    assert_same_trace(r, &w, &c);
}
