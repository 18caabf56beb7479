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
    if let Ok(path) = std::env::var("DSL_DUMP") {
        let p = m.problem().map_err(|e| e.to_string())?;
        std::fs::write(path, sdp_core::sdpa::write_string(&p)).map_err(|e| e.to_string())?;
    }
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
    // A fixed seed keeps CI reproducible; the cases are still random draws.
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: proptest::test_runner::RngSeed::Fixed(0x05ee_d1a7), failure_persistence: None, ..ProptestConfig::default() })]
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
        // Badly conditioned Riccati solutions (tr P in the thousands) are beyond every solver
        // at 1e-8 (see `hard_instance_is_reported_honestly`); compare the rest.
        prop_assume!(trp_ric < 1e2);
        let (trp, k) = lqr_by_lmi(&a, &b, r).map_err(TestCaseError::fail)?;
        prop_assert!((trp - trp_ric).abs() <= 1e-6 * (1.0 + trp_ric),
            "tr P: LMI {trp}, Riccati {trp_ric}");
        prop_assert!(rel_diff(&k, &ric.k) <= 1e-4, "K: LMI {k:?}, Riccati {:?}", ric.k);
    }
}

/// A badly conditioned instance (tr P ≈ 2731.6) found by the property test: CSDP 6.2 ends with
/// "Failure: return code 5" on its SDPA export and SDPA 7.3 with `pdINF` (a false
/// infeasibility claim). Ours must not claim `optimal` unless the answer is right, and must
/// not claim infeasibility.
#[test]
fn hard_instance_is_reported_honestly() {
    let seed = [
        -0.9647172314529682,
        0.7735992989328785,
        0.5131009104580543,
        0.0,
        0.0,
        0.7730765843913115,
        -0.6271980567816609,
        -0.7666109206707199,
        0.0,
        0.0,
        -0.9840776518781253,
        -0.18465218452717688,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.7067567983726126,
        0.0,
        -0.2214746342296934,
        0.0,
        0.23963582736768982,
    ];
    let (n, nu, r) = (3, 1, 3.42963849314073);
    let a = Mat::<f64>::from_fn(n, n, |i, j| seed[i * 5 + j] * 1.5);
    let b = Mat::<f64>::from_fn(n, nu, |i, j| {
        seed[25 + i * 2 + j] + if i == j { 1.0 } else { 0.0 }
    });
    let q = Mat::<f64>::identity(n, n);
    let rm = Mat::<f64>::from_fn(nu, nu, |i, j| if i == j { r } else { 0.0 });
    let ric = synthesis::lqr::lqr(a.as_ref(), b.as_ref(), q.as_ref(), rm.as_ref()).unwrap();
    let trp_ric: f64 = (0..n).map(|i| ric.x[(i, i)]).sum();
    assert!(
        trp_ric > 2000.0,
        "the instance is the hard one: tr P = {trp_ric}"
    );
    match lqr_by_lmi(&a, &b, r) {
        Ok((trp, k)) => {
            assert!(
                (trp - trp_ric).abs() <= 1e-6 * (1.0 + trp_ric),
                "{trp} {trp_ric}"
            );
            assert!(rel_diff(&k, &ric.k) <= 1e-4);
        }
        Err(e) => assert!(
            e.contains("numerical_error")
                || e.contains("max_iterations")
                || e.contains("reduced_accuracy"),
            "{e}"
        ),
    }
}
