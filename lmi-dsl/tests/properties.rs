//! Property tests against independent references computed with faer:
//! the Lyapunov LMI against a Kronecker solve of the Lyapunov equation, the bounded-real
//! lemma against a Hamiltonian bisection for the H∞ norm, and the SDPA round trip.

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};
use lmi_dsl::prelude::*;
use proptest::prelude::*;

/// A random stable matrix: −(SSᵀ + 0.3I) + (K − Kᵀ) has a negative definite symmetric part.
fn stable(n: usize, s: &[f64], k: &[f64]) -> Mat<f64> {
    let s = Mat::from_fn(n, n, |i, j| s[i * n + j]);
    let k = Mat::from_fn(n, n, |i, j| k[i * n + j]);
    let sst = &s * s.transpose();
    Mat::from_fn(n, n, |i, j| {
        -sst[(i, j)] - if i == j { 0.3 } else { 0.0 } + k[(i, j)] - k[(j, i)]
    })
}

/// Solves AᵀP + PA + Q = 0 through (I ⊗ Aᵀ + Aᵀ ⊗ I) vec P = −vec Q.
fn lyapunov_kron(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Mat<f64> {
    let n = a.nrows();
    let mut l = Mat::<f64>::zeros(n * n, n * n);
    for j in 0..n {
        for i in 0..n {
            for k in 0..n {
                l[(i + n * j, k + n * j)] += a[(k, i)]; // (AᵀP)_ij = Σ_k A_ki P_kj
                l[(i + n * j, i + n * k)] += a[(k, j)]; // (PA)_ij = Σ_k P_ik A_kj
            }
        }
    }
    let rhs = Mat::from_fn(n * n, 1, |r, _| -q[(r % n, r / n)]);
    let v = l.partial_piv_lu().solve(&rhs);
    Mat::from_fn(n, n, |i, j| v[(i + n * j, 0)])
}

/// ‖C(sI − A)⁻¹B‖∞ for stable A by bisection on γ: the norm is below γ exactly when
/// H(γ) = [A, BBᵀ/γ; −CᵀC/γ, −Aᵀ] has no eigenvalue on the imaginary axis.
fn hinf_hamiltonian(a: &Mat<f64>, b: &Mat<f64>, c: &Mat<f64>) -> f64 {
    let n = a.nrows();
    let bbt = b * b.transpose();
    let ctc = c.transpose() * c;
    let below = |g: f64| {
        let h = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => a[(i, j)],
            (true, false) => bbt[(i, j - n)] / g,
            (false, true) => -ctc[(i - n, j)] / g,
            (false, false) => -a[(j - n, i - n)],
        });
        let ev = h.eigenvalues().expect("eigenvalues");
        let scale = 1.0 + h.norm_max();
        ev.iter().all(|z| z.re.abs() > 1e-9 * scale)
    };
    let mut hi = 1.0;
    while !below(hi) {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    while hi - lo > 1e-10 * hi {
        let mid = 0.5 * (lo + hi);
        if below(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

fn brl_model(a: &Mat<f64>, b: &Mat<f64>, c: &Mat<f64>) -> (Model, Var) {
    let mut m = Model::new();
    let p = m.sym("P", a.nrows());
    let gamma = m.scalar("gamma");
    m.add("P >= 0", lmi! { p >= 0 }).unwrap();
    m.add(
        "bounded real",
        lmi! { [ a.t() * p + p * a, p * b, c.t() ; *, -gamma * I, 0 ; *, *, -gamma * I ] <= 0 },
    )
    .unwrap();
    m.minimize(gamma).unwrap();
    (m, gamma)
}

fn data(n: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    (
        proptest::collection::vec(-1.0..1.0f64, n * n),
        proptest::collection::vec(-1.0..1.0f64, n * n),
    )
}

proptest! {
    // A fixed seed keeps CI reproducible; the cases are still random draws.
    #![proptest_config(ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(0x05ee_d1a7), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn lyapunov_lmi_equals_lyapunov_equation(n in 2usize..5, (s, k) in data(4), qd in proptest::collection::vec(0.2..2.0f64, 4)) {
        let a = stable(n, &s, &k);
        let q = Mat::from_fn(n, n, |i, j| if i == j { qd[i] } else { 0.0 });
        let mut m = Model::new();
        let p = m.sym("P", n);
        m.add("P >= 0", lmi! { p >= 0 }).unwrap();
        m.add("Lyapunov", lmi! { a.t() * p + p * &a + &q <= 0 }).unwrap();
        m.minimize(tr(p)).unwrap();
        let sol = m.solve().unwrap();
        prop_assert_eq!(sol.status, sdp_core::Status::Optimal);
        let reference = lyapunov_kron(a.as_ref(), q.as_ref());
        let err = (sol.value(p).unwrap() - &reference).norm_max() / reference.norm_max();
        prop_assert!(err < 1e-5, "relative error {err:e}\n{sol}");
        prop_assert!(sol.residuals.iter().all(|r| r.satisfied), "{sol}");
    }

    #[test]
    fn bounded_real_gamma_equals_hinf_norm(
        n in 2usize..4, (s, k) in data(3),
        bv in proptest::collection::vec(-1.0..1.0f64, 3),
        cv in proptest::collection::vec(-1.0..1.0f64, 3),
    ) {
        let a = stable(n, &s, &k);
        let b = Mat::from_fn(n, 1, |i, _| bv[i] + if i == 0 { 1.5 } else { 0.0 });
        let c = Mat::from_fn(1, n, |_, j| cv[j] + if j == n - 1 { 1.5 } else { 0.0 });
        let reference = hinf_hamiltonian(&a, &b, &c);
        let (mut m, gamma) = brl_model(&a, &b, &c);
        let sol = m.solve().unwrap();
        prop_assert!(matches!(sol.status, sdp_core::Status::Optimal | sdp_core::Status::ReducedAccuracy), "{sol}");
        let g = sol.scalar(gamma).unwrap();
        prop_assert!((g - reference).abs() < 1e-4 * reference, "γ = {g}, ‖G‖∞ = {reference}");
    }

    #[test]
    fn sdpa_export_and_reread_give_the_same_optimum(n in 2usize..4, (s, k) in data(3)) {
        let a = stable(n, &s, &k);
        let b = Mat::from_fn(n, 1, |i, _| 1.0 + i as f64);
        let c = Mat::from_fn(1, n, |_, j| 1.0 - 0.5 * j as f64);
        let (mut m, gamma) = brl_model(&a, &b, &c);
        let problem = m.problem().unwrap();
        let text = sdp_core::sdpa::write_string(&problem);
        let reread = sdp_core::sdpa::read_str(&text).unwrap();
        prop_assert_eq!(reread.blocks(), problem.blocks());
        prop_assert_eq!(reread.num_vars(), problem.num_vars());
        // The writer prints shortest round-trip decimals: the re-read problem is identical.
        prop_assert_eq!(&reread, &problem);
        let settings = sdp_core::Settings::default();
        let direct = m.solve().unwrap();
        let from_file = sdp_core::solve(&reread, &settings).unwrap();
        let ok = |s: sdp_core::Status| matches!(s, sdp_core::Status::Optimal | sdp_core::Status::ReducedAccuracy);
        prop_assert!(ok(direct.status) && ok(from_file.status), "{} / {}", direct.status, from_file.status);
        prop_assert_eq!(direct.status, from_file.status);
        let g = direct.scalar(gamma).unwrap();
        prop_assert!((from_file.primal_objective - g).abs() < 1e-6 * (1.0 + g.abs()),
            "direct {g} vs re-read {}", from_file.primal_objective);
    }
}
