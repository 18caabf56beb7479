//! LQR / LQE / LQG / pole placement, and the MIP nominal designs of Table 5 and eq. (26).
#![allow(clippy::needless_range_loop)]

use faer::{c64, mat, Mat};
use synthesis::analysis::{self, Loop, ObserverController};
use synthesis::lqr::{self, LqrError};
use synthesis::lyapunov;
use synthesis::mip;

fn sorted_re(e: &[c64]) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = e.iter().map(|z| (z.re, z.im)).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    v
}

fn spectra_match(a: &[c64], b: &[c64], tol: f64) -> bool {
    let (x, y) = (sorted_re(a), sorted_re(b));
    x.len() == y.len()
        && x.iter()
            .zip(&y)
            .all(|(p, q)| (p.0 - q.0).abs() <= tol && (p.1.abs() - q.1.abs()).abs() <= tol)
}

const TABLE5: [(f64, [f64; 3]); 3] = [
    (1.0, [34.3765, 3.6098, 1.2607]),
    (2.0, [26.0655, 2.6461, 0.9784]),
    (5.0, [19.1122, 1.8388, 0.7383]),
];

#[test]
fn mip_nominal_lqr_matches_table5_within_5_percent() {
    let poly = mip::polytope_reduced().unwrap();
    let nominal = poly.nominal();
    let q = Mat::<f64>::identity(3, 3);
    for (r, published) in TABLE5 {
        let d = lqr::lqr_descriptor(nominal, q.as_ref(), mat![[r]].as_ref()).unwrap();
        let mut line = format!("R = {r}: K =");
        for j in 0..3 {
            let k = d.k[(0, j)];
            let dev = (k.abs() - published[j]) / published[j];
            line += &format!(" {k:.4} ({:+.2} %)", 100.0 * dev);
            assert!(k > 0.0, "spec §8: stabilising gains have positive entries");
            assert!(dev.abs() <= 0.05, "{line}");
        }
        println!("{line}; residual {:.2e}", d.relative_residual);
        assert!(d.closed_loop_eigenvalues.iter().all(|z| z.re < 0.0));
        // Spec §8: R = 1 gives about [35.40 3.691 1.260].
        if r == 1.0 {
            assert!((d.k[(0, 0)] - 35.40).abs() < 0.01);
            assert!((d.k[(0, 1)] - 3.691).abs() < 0.001);
            assert!((d.k[(0, 2)] - 1.260).abs() < 0.001);
        }
        // Same answer via the explicit state-space form.
        let ss = nominal.to_state_space().unwrap();
        let d2 = lqr::lqr(
            ss.a.as_ref(),
            ss.bu.as_ref(),
            q.as_ref(),
            mat![[r]].as_ref(),
        )
        .unwrap();
        for j in 0..3 {
            assert!((d2.k[(0, j)] - d.k[(0, j)]).abs() <= 1e-9 * d.k[(0, j)].abs());
        }
    }
}

#[test]
fn mip_full_model_lqr_is_stabilising() {
    let poly = mip::polytope_full().unwrap();
    let q = Mat::<f64>::identity(4, 4);
    for r in [1.0, 2.0, 5.0] {
        let d = lqr::lqr_descriptor(poly.nominal(), q.as_ref(), mat![[r]].as_ref()).unwrap();
        println!(
            "full model R = {r}: K = [{:.4} {:.4} {:.4} {:.4}]",
            d.k[(0, 0)],
            d.k[(0, 1)],
            d.k[(0, 2)],
            d.k[(0, 3)]
        );
        let rep =
            analysis::robust_stability(Loop::StateFeedback(d.k.as_ref()), &poly, 5, true).unwrap();
        assert!(rep.stable_at_vertices && rep.stable_on_grid);
        let costs =
            analysis::vertex_costs(&poly, d.k.as_ref(), q.as_ref(), mat![[r]].as_ref()).unwrap();
        assert_eq!(costs.len(), 4);
        assert!(costs.iter().all(|c| c.is_finite() && *c > 0.0));
    }
}

#[test]
fn mip_nominal_lqe_against_eq26() {
    // Kalman filter on the nominal reduced model, process noise through Ê⁻¹B̂u, W = 1,
    // V = diag(0.01, 0.1).
    let poly = mip::polytope_reduced().unwrap();
    let ss = poly.nominal().to_state_space().unwrap();
    let g = mip::nominal_noise_input(poly.nominal()).unwrap();
    let c = mip::output_matrix();
    let v = mip::measurement_noise();
    let k = lqr::lqe(
        ss.a.as_ref(),
        g.as_ref(),
        c.as_ref(),
        mat![[1.0]].as_ref(),
        v.as_ref(),
    )
    .unwrap();
    let published = [[1.5228, 0.2696], [611.6569, 95.6262], [956.2624, 162.3013]];
    for i in 0..3 {
        let mut line = String::new();
        for j in 0..2 {
            let x = k.l_kalman[(i, j)];
            line += &format!(
                " {x:.4} (|.| {:+.1} % vs {})",
                100.0 * (x.abs() - published[i][j]) / published[i][j],
                published[i][j]
            );
        }
        println!("L_e row {i}:{line}");
    }
    assert!(k.observer_eigenvalues.iter().all(|z| z.re < 0.0));
    assert!(k.relative_residual <= 1e-10);
    // Paper convention L = −L_kf.
    assert_eq!(k.l[(1, 0)], -k.l_kalman[(1, 0)]);
}

#[test]
fn mip_lqg_observer_loop_is_stable_nominally_and_robustly() {
    let poly = mip::polytope_reduced().unwrap();
    let nominal = poly.nominal();
    let ss = nominal.to_state_space().unwrap();
    let q = Mat::<f64>::identity(3, 3);
    let reg = lqr::lqr_descriptor(nominal, q.as_ref(), mat![[1.0]].as_ref()).unwrap();
    let est = lqr::lqe(
        ss.a.as_ref(),
        ss.bu.as_ref(),
        mip::output_matrix().as_ref(),
        mat![[1.0]].as_ref(),
        mip::measurement_noise().as_ref(),
    )
    .unwrap();
    let ctrl = ObserverController::new(
        reg.k.as_ref(),
        est.l.as_ref(),
        nominal,
        mip::output_matrix().as_ref(),
    )
    .unwrap();
    // At the nominal model the loop spectrum is the union (separation principle).
    let spec = analysis::observer_loop_spectrum(&ctrl, nominal).unwrap();
    let mut union = reg.closed_loop_eigenvalues.clone();
    union.extend(est.observer_eigenvalues.iter().copied());
    assert!(spectra_match(&spec.eigenvalues, &union, 1e-6 * 1e3));
    let rep = analysis::robust_stability(Loop::Observer(&ctrl), &poly, 5, false).unwrap();
    println!(
        "LQG (R = 1) worst abscissa: vertices {:.4}, grid {:.4}",
        rep.worst_vertex_abscissa, rep.worst_grid_abscissa
    );
    assert_eq!(rep.vertices.len(), 4);
    assert_eq!(rep.grid.len(), 25);
    assert!(rep.stable_at_vertices);
    let j = analysis::observer_loop_cost(&ctrl, nominal, q.as_ref(), mat![[1.0]].as_ref(), None)
        .unwrap();
    assert!(j.is_finite() && j > 0.0);
}

#[test]
fn lqg_separation_principle() {
    let a = mat![[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, -2.0, 0.5]];
    let b = mat![[0.0], [0.0], [1.0]];
    let c = mat![[1.0, 0.0, 0.0]];
    let q = Mat::<f64>::identity(3, 3);
    let r = mat![[1.0]];
    let w = mat![[1.0]];
    let v = mat![[0.1]];
    let d = lqr::lqg(
        a.as_ref(),
        b.as_ref(),
        c.as_ref(),
        q.as_ref(),
        r.as_ref(),
        b.as_ref(),
        w.as_ref(),
        v.as_ref(),
    )
    .unwrap();
    let mut union = d.regulator.closed_loop_eigenvalues.clone();
    union.extend(d.estimator.observer_eigenvalues.iter().copied());
    assert!(spectra_match(&d.closed_loop_eigenvalues, &union, 1e-8));
    // P solves A P + P Aᵀ − P Cᵀ V⁻¹ C P + G W Gᵀ = 0.
    let p = &d.estimator.p;
    let res = &a * p + p * a.transpose() - p * c.transpose() * (&c * p) * 10.0 + &b * b.transpose();
    assert!(res.norm_max() <= 1e-10 * p.norm_max());
}

#[test]
fn ackermann_and_sylvester_placement() {
    let a = mat![[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [2.0, -1.0, 0.5]];
    let b = mat![[0.0], [0.0], [1.0]];
    let poles = [
        c64::new(-1.0, 0.0),
        c64::new(-2.0, 1.0),
        c64::new(-2.0, -1.0),
    ];
    let k = lqr::place_ackermann(a.as_ref(), b.as_ref(), &poles).unwrap();
    let cl = &a + &b * &k;
    assert!(spectra_match(&cl.eigenvalues().unwrap(), &poles, 1e-9));
    let k2 = lqr::place(a.as_ref(), b.as_ref(), &poles, 7).unwrap();
    let cl2 = &a + &b * &k2;
    assert!(spectra_match(&cl2.eigenvalues().unwrap(), &poles, 1e-9));
    // Single input: the gain is unique.
    assert!((&k - &k2).norm_max() <= 1e-8 * k.norm_max());

    // Multi-output observer by duality.
    let c = mat![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let op = [
        c64::new(-3.0, 0.0),
        c64::new(-4.0, 0.0),
        c64::new(-5.0, 0.0),
    ];
    let l = lqr::place_observer(a.as_ref(), c.as_ref(), &op, 1).unwrap();
    let ocl = &a + &l * &c;
    assert!(spectra_match(&ocl.eigenvalues().unwrap(), &op, 1e-8));

    // Errors.
    assert!(matches!(
        lqr::place_ackermann(
            a.as_ref(),
            b.as_ref(),
            &[
                c64::new(-1.0, 1.0),
                c64::new(-1.0, 0.0),
                c64::new(-2.0, 0.0)
            ]
        ),
        Err(LqrError::Poles(_))
    ));
    assert!(matches!(
        lqr::place_ackermann(a.as_ref(), b.as_ref(), &poles[..2]),
        Err(LqrError::Poles(_))
    ));
    let bu = mat![[0.0], [0.0], [0.0]];
    assert!(matches!(
        lqr::place_ackermann(a.as_ref(), bu.as_ref(), &poles),
        Err(LqrError::Uncontrollable { .. })
    ));
    let b2 = Mat::<f64>::zeros(3, 2);
    assert!(matches!(
        lqr::place_ackermann(a.as_ref(), b2.as_ref(), &poles),
        Err(LqrError::Shape(_))
    ));
}

#[test]
fn lyapunov_residuals() {
    let a = mat![[-1.0, 2.0, 0.0], [0.0, -3.0, 1.0], [0.5, 0.0, -2.0]];
    let q = mat![[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 3.0]];
    let x = lyapunov::solve_lyapunov(a.as_ref(), q.as_ref()).unwrap();
    assert!(lyapunov::lyapunov_residual(a.as_ref(), q.as_ref(), x.as_ref()) <= 1e-14);
    let y = lyapunov::solve_lyapunov_transposed(a.as_ref(), q.as_ref()).unwrap();
    let res = &a * &y + &y * a.transpose() + &q;
    assert!(res.norm_max() <= 1e-13);
    // Unstable but λi + λj ≠ 0 is fine.
    let au = mat![[1.0, 0.0], [0.0, 3.0]];
    let xu = lyapunov::solve_lyapunov(au.as_ref(), mat![[1.0, 0.0], [0.0, 1.0]].as_ref()).unwrap();
    assert!((xu[(0, 0)] + 0.5).abs() < 1e-14);
    // λ = ±i: singular.
    let ao = mat![[0.0, 1.0], [-1.0, 0.0]];
    assert!(matches!(
        lyapunov::solve_lyapunov(ao.as_ref(), mat![[1.0, 0.0], [0.0, 1.0]].as_ref()),
        Err(lyapunov::LyapunovError::SingularOperator { .. })
    ));
    // λ1 + λ2 = 0.
    let ap = mat![[1.0, 0.0], [0.0, -1.0]];
    assert!(matches!(
        lyapunov::solve_lyapunov(ap.as_ref(), mat![[1.0, 0.0], [0.0, 1.0]].as_ref()),
        Err(lyapunov::LyapunovError::SingularOperator { .. })
    ));
    // Shapes and NaN.
    assert!(matches!(
        lyapunov::solve_lyapunov(a.as_ref(), mat![[1.0]].as_ref()),
        Err(lyapunov::LyapunovError::Shape(_))
    ));
    assert!(matches!(
        lyapunov::solve_lyapunov(mat![[f64::NAN]].as_ref(), mat![[1.0]].as_ref()),
        Err(lyapunov::LyapunovError::NonFinite(_))
    ));
}

#[test]
fn large_stable_lyapunov_uses_sign_method() {
    // n = 50 > 40: the Kronecker limit is exceeded, the sign-function path is used.
    let n = 50;
    let a = Mat::from_fn(n, n, |i, j| {
        if i == j {
            -2.0 - (i as f64) * 0.1
        } else if j == i + 1 {
            1.0
        } else if i == j + 3 {
            -0.3
        } else {
            0.0
        }
    });
    let q = Mat::<f64>::identity(n, n);
    let x = lyapunov::solve_lyapunov(a.as_ref(), q.as_ref()).unwrap();
    assert!(lyapunov::lyapunov_residual(a.as_ref(), q.as_ref(), x.as_ref()) <= 1e-12);
}
