//! Solve-dependent checks of the re-solve path, the feasibility problem, GEVP and the report.

use faer::{mat, Mat};
use lmi_dsl::prelude::*;
use sdp_core::Status;
use std::time::Instant;

fn lyapunov_model(a: &Mat<f64>, w0: Mat<f64>) -> (Model, Var, Param) {
    let mut m = Model::new();
    let p = m.sym("P", a.nrows());
    let w = m.param("W", w0);
    m.add("P >= 0", lmi! { p >= 0 }).unwrap();
    m.add("Lyapunov", lmi! { a.t() * p + p * a + w <= 0 })
        .unwrap();
    m.minimize(tr(p)).unwrap();
    (m, p, w)
}

#[test]
fn weight_sweep_matches_fresh_models_without_relowering() {
    let a = mat![[-1.0, 0.5], [-0.2, -2.0]];
    let (mut m, p, w) = lyapunov_model(&a, Mat::identity(2, 2));
    for k in 1..=5 {
        let wk = Mat::from_fn(2, 2, |i, j| if i == j { k as f64 } else { 0.1 * k as f64 });
        m.set_param(w, wk.clone()).unwrap();
        let swept = m.solve().unwrap();
        let (mut fresh, pf, _) = lyapunov_model(&a, wk);
        let direct = fresh.solve().unwrap();
        assert_eq!(swept.status, Status::Optimal);
        let d = (swept.value(p).unwrap() - direct.value(pf).unwrap()).norm_max();
        assert!(d < 1e-7, "sweep {k}: difference {d:e}");
    }
    assert_eq!(m.lowerings(), 1);
}

#[test]
fn many_resolves_of_a_small_lmi() {
    let a = mat![[-1.0, 0.5], [-0.2, -2.0]];
    let (mut m, _, w) = lyapunov_model(&a, Mat::identity(2, 2));
    m.solve().unwrap();
    let n = 1000;
    let t0 = Instant::now();
    for k in 0..n {
        let s = 1.0 + (k % 10) as f64 * 0.1;
        m.set_param(w, Mat::from_fn(2, 2, |i, j| if i == j { s } else { 0.0 }))
            .unwrap();
        assert_eq!(m.solve().unwrap().status, Status::Optimal);
    }
    let dt = t0.elapsed();
    println!("{n} re-solves in {dt:?} ({:?} each)", dt / n as u32);
    // The lmi-dsl share of it: updating the parameter and the lowered SDP.
    let t0 = Instant::now();
    for k in 0..n {
        let s = 1.0 + (k % 10) as f64 * 0.1;
        m.set_param(w, Mat::from_fn(2, 2, |i, j| if i == j { s } else { 0.0 }))
            .unwrap();
        m.problem().unwrap();
    }
    println!("{n} updates of the lowered SDP in {:?}", t0.elapsed());
    assert_eq!(m.lowerings(), 1);
}

#[test]
fn feasibility_margin_and_report() {
    let a = mat![[0.0, 1.0], [-2.0, -3.0]];
    let mut m = Model::new();
    let p = m.sym("P", 2);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add("Lyapunov", lmi! { a.t() * p + p * &a < 0 }).unwrap();
    let sol = m.solve().unwrap();
    assert!(sol.is_feasible(), "{sol}");
    assert!(sol.feasibility_margin.unwrap() > 0.0);
    assert!(sol.margin("Lyapunov").unwrap() > 0.0);
    let report = sol.report();
    assert_eq!(report.lines().count(), 2 + 2, "{report}");
    assert!(
        report.contains("Lyapunov") && report.contains("≺ 0") && report.contains("ok"),
        "{report}"
    );

    // An unstable A: no P, the margin is ≤ 0 and the report says so.
    let a = mat![[0.5, 1.0], [0.0, -1.0]];
    let mut m = Model::new();
    let p = m.sym("P", 2);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add("Lyapunov", lmi! { a.t() * p + p * &a < 0 }).unwrap();
    let sol = m.solve().unwrap();
    assert!(!sol.is_feasible(), "{sol}");
    assert!(sol.feasibility_margin.unwrap() <= 1e-6, "{sol}");
}

#[test]
fn gevp_decay_rate_is_minus_the_spectral_abscissa() {
    let a = mat![[-0.5, 2.0], [-2.0, -0.5]]; // eigenvalues −0.5 ± 2i
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let lam = m.param_scalar("lambda", 0.0);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add("decay", lmi! { a.t() * p + p * &a < lam * (2.0 * p) })
        .unwrap();
    let g = m.gevp(lam, -5.0, 5.0, 1e-6).unwrap();
    assert!((g.lambda - -0.5).abs() < 1e-4, "λ = {}", g.lambda);
    assert_eq!(m.lowerings(), 1);
}

#[test]
fn equalities_hold_at_the_solution() {
    let a = mat![[-1.0, 0.5], [0.0, -2.0]];
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let x = m.scalar("x");
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add("Lyapunov", lmi! { a.t() * p + p * &a + I <= 0 })
        .unwrap();
    m.add(
        "P11 = x",
        lmi! { mat![[1.0, 0.0]] * p * mat![[1.0], [0.0]] == x },
    )
    .unwrap();
    m.add("x = 3", lmi! { x == 3.0 }).unwrap();
    m.minimize(tr(p)).unwrap();
    let sol = m.solve().unwrap();
    assert_eq!(sol.status, Status::Optimal, "{sol}");
    assert!((sol.value(p).unwrap()[(0, 0)] - 3.0).abs() < 1e-7);
    assert!((sol.scalar(x).unwrap() - 3.0).abs() < 1e-12);
    assert!(sol.residuals.iter().all(|r| r.satisfied), "{sol}");
}

#[test]
fn maximise_and_structured_values() {
    // maximise a + b subject to [a b; b a] ⪯ I: the optimum is 1 (a = 1 − b, a ≥ |b|...).
    let mut m = Model::new();
    let x = m.structured("X", &[["a", "b"], ["b", "a"]]);
    m.add("X <= I", lmi! { x <= I }).unwrap();
    m.add("X >= 0", lmi! { x >= 0 }).unwrap();
    m.maximize(mat![[1.0, 0.0]] * x * mat![[1.0], [1.0]])
        .unwrap();
    let sol = m.solve().unwrap();
    assert_eq!(sol.status, Status::Optimal, "{sol}");
    assert!((sol.objective.unwrap() - 1.0).abs() < 1e-6, "{sol}");
    let v = sol.value(x).unwrap();
    assert!((v[(0, 0)] - v[(1, 1)]).abs() < 1e-12 && (v[(0, 1)] - v[(1, 0)]).abs() < 1e-12);
}

/// Warm starts in the DSL: a feasibility bisection (`gevp`, whose infeasible steps must not
/// seed the next one) gives the same λ with and without them, and a model whose structure
/// changes between solves (a constraint added: lowered again) is solved from the cold start
/// and still right.
#[test]
fn warm_starts_in_bisection_and_after_relowering() {
    let decay = |warm: bool| {
        let (mut m, lam) = decay_model();
        m.set_warm_start(warm);
        m.gevp(lam, -10.0, 10.0, 1e-6).unwrap().lambda
    };
    let (cold, warm) = (decay(false), decay(true));
    assert!((cold + 1.0).abs() < 1e-4, "λ = {cold} (α = 1 expected)");
    assert!(
        (warm - cold).abs() < 1e-6,
        "warm λ = {warm}, cold λ = {cold}"
    );

    let a = mat![[-1.0, 1.0], [0.0, -2.0]];
    let (mut m, p, w) = lyapunov_model(&a, Mat::identity(2, 2));
    m.set_warm_start(true);
    let first = m.solve().unwrap();
    assert!(!first.sdp.info.warm_started);
    m.set_param(w, Mat::from_fn(2, 2, |i, j| if i == j { 1.1 } else { 0.0 }))
        .unwrap();
    assert!(m.solve().unwrap().sdp.info.warm_started);
    // A new constraint P ⪰ 3I changes the lowering: no warm start, the new optimum.
    m.add("P >= 3I", lmi! { p >= 3.0 * I }).unwrap();
    let sol = m.solve().unwrap();
    assert_eq!(sol.status, Status::Optimal);
    assert!(
        !sol.sdp.info.warm_started,
        "a start from another lowering was used"
    );
    assert_eq!(m.lowerings(), 2);
    let (mut fresh, pf, wf) = lyapunov_model(&a, Mat::identity(2, 2));
    fresh
        .set_param(
            wf,
            Mat::from_fn(2, 2, |i, j| if i == j { 1.1 } else { 0.0 }),
        )
        .unwrap();
    fresh.add("P >= 3I", lmi! { pf >= 3.0 * I }).unwrap();
    let direct = fresh.solve().unwrap();
    let d = (sol.value(p).unwrap() - direct.value(pf).unwrap()).norm_max();
    assert!(d < 1e-6, "difference {d:e}");
}

/// A Theorem-1-shaped model (the parameter in an off-diagonal cell mirrored by `*`).
fn guaranteed_cost_model(r: f64) -> (Model, Param) {
    let a = mat![[0.0, 1.0], [-2.0, -3.0]];
    let e = mat![[1.0, 0.0], [0.0, 3.5e-7]];
    let bu = mat![[0.0], [1.0]];
    let q_f = mat![[1.0, 0.0], [0.5, 2.0]];
    let mut m = Model::new();
    m.set_strict_margin(0.0).unwrap();
    let p = m.sym("P", 2);
    let y = m.full("Y", 1, 2);
    let g = m.sym("G", 1);
    let r_f = m.param("R_F", mat![[r]]);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add(
        "bound",
        lmi! { [ g, mat![[1.0]] ; mat![[1.0]], mat![[1.0, 0.0]] * p * mat![[1.0], [0.0]] ] >= 0 },
    )
    .unwrap();
    m.add(
        "cost",
        lmi! {
            [ sm(&a * p * e.t() + &bu * y * e.t()), &e * p * &q_f, &e * y.t() * r_f ;
              *,                                     -I,            0 ;
              *,                                     *,             -I ] < 0
        },
    )
    .unwrap();
    m.minimize(tr(g)).unwrap();
    (m, r_f)
}

#[test]
fn updated_problem_is_the_freshly_lowered_one_bit_for_bit() {
    let (mut m, r_f) = guaranteed_cost_model(1.0);
    let nnz_at_1 = m.problem().unwrap().nnz();
    // R_F = 0 removes Y's entries from the cell (a change of the block's sparsity).
    for &r in &[0.3, 0.0, 2.0, -1e-4, 1e5, 0.0, 7.25] {
        m.set_param(r_f, mat![[r]]).unwrap();
        let updated = m.problem().unwrap();
        let (mut fresh, _) = guaranteed_cost_model(r);
        let fresh = fresh.problem().unwrap();
        assert_eq!(updated.blocks(), fresh.blocks());
        assert_eq!(updated.num_vars(), fresh.num_vars());
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(updated.c()), bits(fresh.c()), "R_F = {r}");
        for k in 0..=updated.num_vars() {
            let key = |p: &sdp_core::Problem| {
                p.entries(k)
                    .iter()
                    .map(|e| (e.block, e.row, e.col, e.value.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(key(&updated), key(&fresh), "R_F = {r}, F{k}");
        }
        if r == 0.0 {
            assert!(updated.nnz() < nnz_at_1, "R_F = 0 drops entries");
        }
    }
    assert_eq!(m.lowerings(), 1);
}

/// `minimise tr P s.t. P ⪰ I, AᵀP + PA ⪯ −I` with `A = [−1 b; 0 −2]` a parameter: `b`
/// multiplies `P₁₁` and `P₁₂` in the Lyapunov block, so `b = 0` removes nonzeros from the
/// SDP.
fn coupling_model(b: f64) -> (Model, Param) {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let a = m.param("A", mat![[-1.0, b], [0.0, -2.0]]);
    m.add("P >= I", lmi! { p - I >= 0 }).unwrap();
    m.add("Lyapunov", lmi! { a.t() * p + p * a + I <= 0 })
        .unwrap();
    m.minimize(tr(p)).unwrap();
    (m, a)
}

fn x_bits(sol: &LmiSolution) -> Vec<u64> {
    sol.sdp.x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn resolves_reuse_the_solver_set_up_while_the_pattern_stays() {
    let (mut m, a) = coupling_model(0.5);
    m.solve().unwrap();
    assert_eq!((m.setup_cache().builds(), m.setup_cache().reuses()), (1, 0));
    // A changed value, the same nonzero pattern: the kept set-up, the fresh model's bits.
    m.set_param(a, mat![[-1.0, 0.75], [0.0, -2.0]]).unwrap();
    let resolved = m.solve().unwrap();
    assert_eq!((m.setup_cache().builds(), m.setup_cache().reuses()), (1, 1));
    let fresh = coupling_model(0.75).0.solve().unwrap();
    assert_eq!(resolved.status, Status::Optimal);
    assert_eq!(x_bits(&resolved), x_bits(&fresh));
    assert_eq!(resolved.objective, fresh.objective);
    // b = 0: entries of the SDP vanish, the set-up is rebuilt.
    m.set_param(a, mat![[-1.0, 0.0], [0.0, -2.0]]).unwrap();
    let zero = m.solve().unwrap();
    assert_eq!((m.setup_cache().builds(), m.setup_cache().reuses()), (2, 1));
    assert_eq!(
        x_bits(&zero),
        x_bits(&coupling_model(0.0).0.solve().unwrap())
    );
    // And back: new nonzeros, rebuilt again.
    m.set_param(a, mat![[-1.0, -0.25], [0.0, -2.0]]).unwrap();
    let back = m.solve().unwrap();
    assert_eq!((m.setup_cache().builds(), m.setup_cache().reuses()), (3, 1));
    assert_eq!(
        x_bits(&back),
        x_bits(&coupling_model(-0.25).0.solve().unwrap())
    );
    assert_eq!(m.lowerings(), 1);
}

/// The decay rate of `A = [−1 1; 0 −2]` as a generalised eigenvalue problem in `λ`:
/// `AᵀP + PA ≺ 2λP`, `P ≻ 0`; the optimum is `λ = −α = −1`.
fn decay_model() -> (Model, Param) {
    let a = mat![[-1.0, 1.0], [0.0, -2.0]];
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let lam = m.param_scalar("lambda", 0.0);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add("decay", lmi! { sm(a.t() * p) < lam * (2.0 * p) })
        .unwrap();
    (m, lam)
}

/// `gevp` with a tolerance below the floating-point spacing at the optimum looped forever
/// (the midpoint of adjacent numbers is one of them); it now stops at adjacent ends.
#[test]
fn gevp_with_a_tolerance_below_the_spacing_stops() {
    let (mut m, lam) = decay_model();
    let g = m.gevp(lam, -10.0, 10.0, 1e-17).unwrap();
    assert!((g.lambda + 1.0).abs() < 1e-4, "{}", g.lambda);
    // 2 end solves and one per halving down to adjacent numbers (about 55 from a bracket
    // of 20 at magnitude 1).
    assert!(g.solves <= 70, "{} solves", g.solves);
    assert!(
        g.lambda - g.lower <= 4.0 * f64::EPSILON,
        "[{}, {}]",
        g.lower,
        g.lambda
    );
}
