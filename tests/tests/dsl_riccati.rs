//! The LQR LMI written in lmi-dsl against the Riccati solution of synthesis (two independent
//! routes to the same optimum): with X = P⁻¹ and Y = K X, minimise tr(Z) subject to
//! `[sm(AX + BY), X Q½, Yᵀ R½; *, −I, 0; *, *, −I] ⪯ 0` and `[Z, I; I, X] ⪰ 0`; the optimum is
//! `tr(P)` with `P` the stabilising Riccati solution, and `K = Y X⁻¹ = −R⁻¹BᵀP`.

use faer::linalg::solvers::DenseSolveCore;
use faer::Mat;
use lmi_dsl::prelude::*;
use proptest::prelude::*;

/// Solves the LQR LMI; returns (tr P, K) or a description of the failure.
fn lqr_by_lmi(a: &Mat<f64>, b: &Mat<f64>, r: f64) -> Result<(f64, Mat<f64>), String> {
    let n = a.nrows();
    let nu = b.ncols();
    let q_half = Mat::<f64>::identity(n, n);
    let r_half = Mat::<f64>::from_fn(nu, nu, |i, j| if i == j { r.sqrt() } else { 0.0 });
    let (q_half, r_half) = (&q_half, &r_half);
    let mut m = Model::new();
    m.set_strict_margin(0.0).map_err(|e| e.to_string())?;
    m.set_settings(
        sdp_core::Settings::builder()
            .tolerance(1e-10)
            .build()
            .map_err(|e| e.to_string())?,
    );
    let x = m.sym("X", n);
    let y = m.full("Y", nu, n);
    let z = m.sym("Z", n);
    m.add(
        "Riccati",
        lmi! { [ sm(a * x + b * y), x * q_half, y.t() * r_half ; *, -I, 0 ; *, *, -I ] < 0 },
    )
    .map_err(|e| e.to_string())?;
    m.add("Z >= X^-1", lmi! { [ z, I ; I, x ] >= 0 })
        .map_err(|e| e.to_string())?;
    m.minimize(tr(z)).map_err(|e| e.to_string())?;
    let sol = m.solve().map_err(|e| e.to_string())?;
    if !matches!(
        sol.status,
        sdp_core::Status::Optimal | sdp_core::Status::ReducedAccuracy
    ) {
        return Err(format!("status {}", sol.status));
    }
    let xv = sol.value(x).map_err(|e| e.to_string())?.clone();
    let k = sol.value(y).map_err(|e| e.to_string())? * xv.partial_piv_lu().inverse();
    Ok((sol.objective.ok_or("no objective")?, k))
}

fn rel_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    (a - b).norm_l2() / b.norm_l2().max(1e-300)
}

#[test]
fn double_integrator_closed_form() {
    // P = [√3 1; 1 √3], K = −[1 √3].
    let a = faer::mat![[0.0, 1.0], [0.0, 0.0]];
    let b = faer::mat![[0.0], [1.0]];
    let (trp, k) = lqr_by_lmi(&a, &b, 1.0).unwrap();
    assert!((trp - 2.0 * 3f64.sqrt()).abs() < 1e-6, "tr P = {trp}");
    let k_ref = faer::mat![[-1.0, -(3f64.sqrt())]];
    assert!(rel_diff(&k, &k_ref) < 1e-5, "K = {k:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Random controllable systems (n = 2..5, one or two inputs, R = r I).
    #[test]
    fn lqr_lmi_equals_riccati(
        n in 2usize..=5,
        nu in 1usize..=2,
        seed in proptest::collection::vec(-1.0f64..1.0, 60),
        r in 0.2f64..5.0,
    ) {
        let a = Mat::<f64>::from_fn(n, n, |i, j| seed[i * 5 + j] * 1.5);
        let b = Mat::<f64>::from_fn(n, nu, |i, j| seed[25 + i * 2 + j] + if i == j { 1.0 } else { 0.0 });
        let q = Mat::<f64>::identity(n, n);
        let rm = Mat::<f64>::from_fn(nu, nu, |i, j| if i == j { r } else { 0.0 });
        let Ok(ric) = synthesis::lqr::lqr(a.as_ref(), b.as_ref(), q.as_ref(), rm.as_ref()) else {
            // Not stabilisable (rare with these data): nothing to compare.
            return Ok(());
        };
        let trp_ric: f64 = (0..n).map(|i| ric.x[(i, i)]).sum();
        // Badly conditioned Riccati solutions make the comparison meaningless at 1e-5.
        prop_assume!(trp_ric < 1e4);
        let (trp, k) = lqr_by_lmi(&a, &b, r).map_err(TestCaseError::fail)?;
        prop_assert!((trp - trp_ric).abs() <= 1e-6 * (1.0 + trp_ric),
            "tr P: LMI {trp}, Riccati {trp_ric}");
        prop_assert!(rel_diff(&k, &ric.k) <= 1e-4, "K: LMI {k:?}, Riccati {:?}", ric.k);
    }
}
