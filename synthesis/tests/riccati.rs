//! CARE solver tests: closed forms, published examples, random systems, failure diagnostics.

use faer::{mat, Mat};
use proptest::prelude::*;
use synthesis::riccati::{care, care_residual, CareProblem, RiccatiError};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn max_abs_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let mut m = 0.0f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            m = m.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    m
}

#[test]
fn scalar_closed_form() {
    for &(a, b, q, r) in &[
        (1.0, 1.0, 1.0, 1.0),
        (-2.0, 0.5, 3.0, 0.7),
        (3.0, -2.0, 0.0, 4.0),
        (0.0, 1.0, 2.0, 1.0),
        (-1.0, 3.0, 0.0, 1.0),
    ] {
        let sol = care(
            mat![[a]].as_ref(),
            mat![[b]].as_ref(),
            mat![[q]].as_ref(),
            mat![[r]].as_ref(),
        )
        .unwrap();
        let x: f64 = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        assert!(
            close(sol.x[(0, 0)], x, 1e-12 * x.abs().max(1.0)),
            "a={a} b={b} q={q} r={r}: {} vs {x}",
            sol.x[(0, 0)]
        );
        assert!(close(
            sol.g[(0, 0)],
            b * x / r,
            1e-12 * (b * x / r).abs().max(1.0)
        ));
        assert!(sol.closed_loop_eigenvalues[0].re < 0.0);
    }
}

#[test]
fn double_integrator_closed_form() {
    let a = mat![[0.0, 1.0], [0.0, 0.0]];
    let b = mat![[0.0], [1.0]];
    let q = Mat::<f64>::identity(2, 2);
    let r = mat![[1.0]];
    let sol = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
    let s3 = 3f64.sqrt();
    let x = mat![[s3, 1.0], [1.0, s3]];
    assert!(max_abs_diff(&sol.x, &x) <= 1e-12, "{:?}", sol.x);
    assert!(close(sol.g[(0, 0)], 1.0, 1e-12));
    assert!(close(sol.g[(0, 1)], s3, 1e-12));
    assert!(sol.relative_residual <= 1e-14);
}

#[test]
fn matlab_care_example() {
    let a = mat![[-3.0, 2.0], [1.0, 1.0]];
    let b = mat![[0.0], [1.0]];
    let c = mat![[1.0, -1.0]];
    let q = c.transpose() * &c;
    let r = mat![[3.0]];
    let sol = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
    let x = mat![[0.58951744, 1.82157472], [1.82157472, 8.81883981]];
    assert!(max_abs_diff(&sol.x, &x) <= 5e-9, "{:?}", sol.x);
    // Printed digits.
    assert!(close(sol.x[(0, 0)], 0.5895, 5e-5));
    assert!(close(sol.x[(0, 1)], 1.8216, 5e-5));
    assert!(close(sol.x[(1, 1)], 8.8188, 5e-5));
    assert!(close(sol.g[(0, 0)], 0.60719157, 5e-9));
    assert!(close(sol.g[(0, 1)], 2.93961327, 5e-9));
    let mut eig: Vec<f64> = sol.closed_loop_eigenvalues.iter().map(|z| z.re).collect();
    eig.sort_by(f64::total_cmp);
    assert!(
        close(eig[0], -3.5026, 5e-5) && close(eig[1], -1.4370, 5e-5),
        "{eig:?}"
    );
    assert!(sol
        .closed_loop_eigenvalues
        .iter()
        .all(|z| z.im.abs() < 1e-12));
}

#[test]
fn altair_care_example() {
    let a = mat![[-15.0, 1.0], [0.5, 5.0]];
    let b = mat![[0.0], [5.0]];
    let qv = mat![[5.0, -0.5]];
    let q = qv.transpose() * &qv;
    let r = mat![[1.5]];
    let sol = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
    let x = mat![[0.82853505, -0.06765711], [-0.06765711, 0.61125736]];
    assert!(max_abs_diff(&sol.x, &x) <= 5e-9, "{:?}", sol.x);
    assert!(close(sol.g[(0, 0)], -0.22552, 5e-6));
    assert!(close(sol.g[(0, 1)], 2.03752, 5e-6));
    let mut eig: Vec<f64> = sol.closed_loop_eigenvalues.iter().map(|z| z.re).collect();
    eig.sort_by(f64::total_cmp);
    assert!(
        close(eig[0], -15.16316, 5e-6) && close(eig[1], -5.02446, 5e-6),
        "{eig:?}"
    );
}

#[test]
fn uncontrollable_unstable_mode_fails() {
    // Mode 1 (eigenvalue +1) is not reachable from u.
    let a = mat![[1.0, 0.0], [0.0, -1.0]];
    let b = mat![[0.0], [1.0]];
    let q = Mat::<f64>::identity(2, 2);
    let r = mat![[1.0]];
    let err = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap_err();
    assert!(
        matches!(err, RiccatiError::NoStabilisingSolution { .. }),
        "{err}"
    );
}

#[test]
fn imaginary_axis_fails() {
    let a = mat![[0.0, 1.0], [-1.0, 0.0]];
    let b = mat![[0.0], [0.0]];
    let q = Mat::<f64>::zeros(2, 2);
    let r = mat![[1.0]];
    let err = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap_err();
    assert!(
        matches!(err, RiccatiError::ImaginaryAxisEigenvalues { .. }),
        "{err}"
    );
}

#[test]
fn indefinite_r_fails() {
    let a = mat![[0.0, 1.0], [0.0, 0.0]];
    let b = mat![[0.0, 1.0], [1.0, 0.0]];
    let q = Mat::<f64>::identity(2, 2);
    let r = mat![[1.0, 0.0], [0.0, -1.0]];
    let err = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap_err();
    match err {
        RiccatiError::RNotPositiveDefinite { m, min_eigenvalue } => {
            assert_eq!(m, 2);
            assert!(close(min_eigenvalue, -1.0, 1e-12));
        }
        e => panic!("{e}"),
    }
}

#[test]
fn dimension_mismatch_names_matrix() {
    let a = Mat::<f64>::identity(3, 3);
    let b = Mat::<f64>::zeros(2, 1);
    let q = Mat::<f64>::identity(3, 3);
    let r = mat![[1.0]];
    let err = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, RiccatiError::Shape(_)));
    assert!(msg.contains('B') && msg.contains("2×1"), "{msg}");
    let b = Mat::<f64>::zeros(3, 1);
    let r = Mat::<f64>::identity(2, 2);
    let msg = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref())
        .unwrap_err()
        .to_string();
    assert!(msg.contains('R') && msg.contains("2×2"), "{msg}");
    let a = Mat::<f64>::zeros(3, 2);
    assert!(matches!(
        care(a.as_ref(), b.as_ref(), q.as_ref(), mat![[1.0]].as_ref()),
        Err(RiccatiError::Shape(_))
    ));
}

#[test]
fn nan_input_fails() {
    let a = mat![[f64::NAN, 1.0], [0.0, 0.0]];
    let b = mat![[0.0], [1.0]];
    let q = Mat::<f64>::identity(2, 2);
    let r = mat![[1.0]];
    let err = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap_err();
    assert!(matches!(err, RiccatiError::NonFinite(_)), "{err}");
    assert!(err.to_string().contains("A"));
}

#[test]
fn asymmetric_q_fails() {
    let a = mat![[0.0, 1.0], [0.0, 0.0]];
    let b = mat![[0.0], [1.0]];
    let q = mat![[1.0, 0.5], [0.0, 1.0]];
    let r = mat![[1.0]];
    let err = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap_err();
    assert!(matches!(err, RiccatiError::NotSymmetric { .. }), "{err}");
}

#[test]
fn singular_e_fails() {
    let a = mat![[0.0, 1.0], [0.0, 0.0]];
    let b = mat![[0.0], [1.0]];
    let q = Mat::<f64>::identity(2, 2);
    let r = mat![[1.0]];
    let e = mat![[1.0, 0.0], [0.0, 0.0]];
    let err = CareProblem::new(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref())
        .descriptor(e.as_ref())
        .solve()
        .unwrap_err();
    assert!(matches!(err, RiccatiError::SingularE { .. }), "{err}");
}

#[test]
fn descriptor_matches_reduced_problem() {
    let a = mat![[-3.0, 2.0, 0.5], [1.0, 1.0, 0.0], [0.0, 0.3, -0.2]];
    let b = mat![[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]];
    let e = mat![[2.0, 0.1, 0.0], [0.0, 1.0e-3, 0.0], [0.3, 0.0, 5.0]];
    let q = Mat::<f64>::identity(3, 3);
    let r = mat![[2.0, 0.1], [0.1, 1.0]];
    let p = CareProblem::new(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).descriptor(e.as_ref());
    let sol = p.solve().unwrap();
    assert!(sol.relative_residual <= 1e-12, "{}", sol.relative_residual);
    let lu = e.partial_piv_lu();
    use faer::linalg::solvers::Solve;
    let abar = lu.solve(&a);
    let bbar = lu.solve(&b);
    let red = care(abar.as_ref(), bbar.as_ref(), q.as_ref(), r.as_ref()).unwrap();
    // Y = Eᵀ X E.
    let y = e.transpose() * &sol.x * &e;
    let scale = red.x.norm_max();
    assert!(max_abs_diff(&y, &red.x) <= 1e-10 * scale);
    assert!(max_abs_diff(&sol.g, &red.g) <= 1e-10 * red.g.norm_max());
}

#[test]
fn cross_term_matches_transformed_problem() {
    let a = mat![[0.0, 1.0, 0.0], [2.0, -1.0, 0.5], [0.0, 0.0, -3.0]];
    let b = mat![[0.0], [1.0], [1.0]];
    let q = mat![[4.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0]];
    let r = mat![[2.0]];
    let s = mat![[0.5], [0.2], [-0.3]];
    let sol = CareProblem::new(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref())
        .cross(s.as_ref())
        .solve()
        .unwrap();
    assert!(sol.relative_residual <= 1e-12);
    let at = &a - &b * (s.transpose() * (1.0 / 2.0));
    let qt = &q - &s * (s.transpose() * (1.0 / 2.0));
    let t = care(at.as_ref(), b.as_ref(), qt.as_ref(), r.as_ref()).unwrap();
    assert!(max_abs_diff(&sol.x, &t.x) <= 1e-11 * t.x.norm_max());
    // G = R⁻¹(BᵀX + Sᵀ) = G_t + R⁻¹Sᵀ
    let g_expected = &t.g + s.transpose() * (1.0 / 2.0);
    assert!(max_abs_diff(&sol.g, &g_expected) <= 1e-11 * g_expected.norm_max());
}

/// Small deterministic generator for matrices from a proptest seed.
fn rand_mat(seed: &mut u64, r: usize, c: usize, scale: f64) -> Mat<f64> {
    Mat::from_fn(r, c, |_, _| {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = ((*seed >> 11) as f64) / ((1u64 << 53) as f64);
        scale * (2.0 * u - 1.0)
    })
}

proptest! {
    // A fixed seed keeps CI reproducible; the cases are still random draws.
    #![proptest_config(ProptestConfig { cases: 512, rng_seed: proptest::test_runner::RngSeed::Fixed(0x05ee_d1a7), failure_persistence: None, .. ProptestConfig::default() })]
    #[test]
    fn random_systems(n in 1usize..=12, m_extra in 0usize..=2, p in 1usize..=4, seed in any::<u64>(), shift in -2.0f64..0.5) {
        // Random single-input systems of high order are nearly uncontrollable (‖X‖ up to 1e10
        // for n = 12), so the number of inputs grows with n: m ≥ ⌈n/4⌉.
        let m = n.div_ceil(4) + m_extra;
        let mut s = seed | 1;
        let mut a = rand_mat(&mut s, n, n, 1.0);
        for i in 0..n { a[(i, i)] += shift; }
        let b = rand_mat(&mut s, n, m, 1.0);
        let c = rand_mat(&mut s, p, n, 1.0);
        let q = c.transpose() * &c + Mat::<f64>::identity(n, n) * 1e-3;
        let rf = rand_mat(&mut s, m, m, 1.0);
        let r = &rf * rf.transpose() + Mat::<f64>::identity(m, m) * 0.1;
        let r = (&r + r.transpose()) * 0.5;
        let prob = CareProblem::new(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref());
        let sol = prob.solve().unwrap();
        // Accuracy is limited by conditioning: random single-input systems of order 12 are
        // often nearly uncontrollable (‖X‖ ≫ ‖Q‖). The 1e-10 bound is asserted when
        // ‖X‖_max ≤ 1e6·(1 + ‖Q‖_max); beyond that a conditioning-aware 1e-7.
        let well_conditioned = sol.x.norm_max() <= 1e6 * (1.0 + q.norm_max());
        let bound = if well_conditioned { 1e-10 } else { 1e-7 };
        prop_assert!(sol.relative_residual <= bound, "residual {} (‖X‖ = {})", sol.relative_residual, sol.x.norm_max());
        prop_assert!((care_residual(&prob, sol.x.as_ref()) - sol.relative_residual).abs() < 1e-14);
        prop_assert!(sol.closed_loop_eigenvalues.iter().all(|z| z.re < 0.0));
        // X ⪰ 0 for Q ≻ 0.
        let min_eig = sol.x.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()[0];
        prop_assert!(min_eig > -1e-10 * sol.x.norm_max(), "min eig {}", min_eig);
    }
}
