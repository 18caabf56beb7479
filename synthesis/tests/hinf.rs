//! Robust H∞ state feedback (the article's \[26\] baseline): at one vertex the LMI optimum `γ`
//! equals the closed-loop H∞ norm of the designed `K`, computed independently by Hamiltonian
//! bisection; on the MIP's 3-state polytope, `γ`, `K` and robust stability are reported.

use faer::{mat, Mat, MatRef};
use synthesis::analysis::{robust_stability, Loop};
use synthesis::hinf::{hinf_state_feedback, performance_output};
use synthesis::mip;
use synthesis::model::Descriptor;
use synthesis::theorem1::{DesignError, LmiOptions};

/// `max Re λ(m)`.
fn abscissa(m: MatRef<'_, f64>) -> f64 {
    m.eigenvalues()
        .unwrap()
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// True when `H(γ) = [A, B Bᵀ/γ²; −CᵀC, −Aᵀ]` has an eigenvalue on the imaginary axis, i.e.
/// (for Hurwitz `A` and no feedthrough) when `‖C(sI − A)⁻¹B‖∞ ≥ γ`.
fn hamiltonian_has_imaginary_eigenvalue(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    gamma: f64,
) -> bool {
    let n = a.nrows();
    let bb = b * b.transpose() * (1.0 / (gamma * gamma));
    let cc = c.transpose() * c;
    let h = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)],
        (true, false) => bb[(i, j - n)],
        (false, true) => -cc[(i - n, j)],
        (false, false) => -a[(j - n, i - n)],
    });
    let scale = h.norm_max().max(1.0);
    h.eigenvalues()
        .unwrap()
        .iter()
        .any(|z| z.re.abs() <= 1e-9 * scale)
}

/// `‖C(sI − A)⁻¹B‖∞` by bisection on `γ` with the Hamiltonian test (`A` Hurwitz), to
/// relative accuracy `1e-9`.
fn hinf_norm(a: MatRef<'_, f64>, b: MatRef<'_, f64>, c: MatRef<'_, f64>) -> f64 {
    assert!(abscissa(a) < 0.0, "the H∞ norm needs a Hurwitz A");
    let mut hi = 1.0;
    for _ in 0..200 {
        if !hamiltonian_has_imaginary_eigenvalue(a, b, c, hi) {
            break;
        }
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        if hi - lo <= 1e-9 * hi {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if hamiltonian_has_imaginary_eigenvalue(a, b, c, mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The closed loop `(Λ, Ω, C_K) = (E⁻¹(A + Bu K), E⁻¹Bw, Cz + Dz K)`.
fn closed_loop(
    d: &Descriptor,
    k: &Mat<f64>,
    cz: &Mat<f64>,
    dz: &Mat<f64>,
) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    let ss = d.to_state_space().unwrap();
    (&ss.a + &ss.bu * k, ss.bw, cz + dz * k)
}

/// A 3-state, 1-input, 2-disturbance test plant (controllable; `E⁻¹A` Hurwitz for the `E`s
/// used here).
fn plant(e: Mat<f64>) -> Descriptor {
    let a = mat![[-3.0, 1.0, 0.0], [2.0, -3.5, 1.0], [-1.0, 0.3, -4.0]];
    let bu = mat![[0.0], [1.0], [0.5]];
    let bw = mat![[0.2, 0.0], [0.0, 1.0], [0.1, 0.3]];
    Descriptor::new(e, a, bu, bw).unwrap()
}

fn check_one_vertex(e: Mat<f64>) {
    let d = plant(e);
    let q = mat![[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 3.0]];
    let r = mat![[0.7]];
    let (cz, dz) = performance_output(q.as_ref(), r.as_ref()).unwrap();
    // zᵀz = xᵀQx + uᵀRu.
    assert!((cz.transpose() * &cz - &q).norm_max() < 1e-12);
    assert!((dz.transpose() * &dz - &r).norm_max() < 1e-12);
    assert!((cz.transpose() * &dz).norm_max() == 0.0);

    let s = hinf_state_feedback(
        std::slice::from_ref(&d),
        cz.as_ref(),
        dz.as_ref(),
        &LmiOptions::default(),
    )
    .unwrap();
    let (lam, omega, ck) = closed_loop(&d, &s.k, &cz, &dz);
    let alpha = abscissa(lam.as_ref());
    let norm = hinf_norm(lam.as_ref(), omega.as_ref(), ck.as_ref());
    let rel = (s.gamma - norm).abs() / norm;
    println!(
        "γ = {:.8}, ‖T_zw‖∞ = {norm:.8} (rel. diff {rel:.2e}), K = {:?}, max Re λ = {alpha:.4}, \
         status {}, {:?}",
        s.gamma, s.k, s.status, s.solve_time
    );
    assert!(alpha < 0.0, "closed loop not Hurwitz: {alpha}");
    assert!(rel < 1e-4, "γ = {} but ‖T_zw‖∞ = {norm}", s.gamma);
}

#[test]
fn one_vertex_identity_e_gamma_is_the_closed_loop_hinf_norm() {
    check_one_vertex(Mat::identity(3, 3));
}

#[test]
fn one_vertex_descriptor_gamma_is_the_closed_loop_hinf_norm() {
    // A non-trivial E (as in the second-order descriptor form, E = [I 0; 0 M]).
    check_one_vertex(mat![[1.0, 0.0, 0.0], [0.0, 2.0, 0.3], [0.0, 0.3, 0.5]]);
}

#[test]
fn mip_reduced_polytope() {
    let poly = mip::polytope_reduced().unwrap();
    let (cz, dz) =
        performance_output(Mat::<f64>::identity(3, 3).as_ref(), mat![[1.0]].as_ref()).unwrap();
    let s = hinf_state_feedback(
        poly.vertices(),
        cz.as_ref(),
        dz.as_ref(),
        &LmiOptions::default(),
    )
    .unwrap();
    println!(
        "MIP (3 states, Q = I₃, R = 1): γ = {:.6}, K = {:?}, status {}, solve {:?}",
        s.gamma, s.k, s.status, s.solve_time
    );
    let grid = robust_stability(Loop::StateFeedback(s.k.as_ref()), &poly, 5, false).unwrap();
    let boxg = robust_stability(Loop::StateFeedback(s.k.as_ref()), &poly, 3, true).unwrap();
    println!(
        "  stable at vertices: {} (max Re λ {:.4}); on the 5×5 group grid: {} ({:.4}); \
         on the 3⁴ box grid: {} ({:.4})",
        grid.stable_at_vertices,
        grid.worst_vertex_abscissa,
        grid.stable_on_grid,
        grid.worst_grid_abscissa,
        boxg.stable_on_grid,
        boxg.worst_grid_abscissa
    );
    assert!(grid.stable_at_vertices && grid.stable_on_grid && boxg.stable_on_grid);
}

#[test]
fn typed_errors() {
    let d = plant(Mat::identity(3, 3));
    let opts = LmiOptions::default();
    let cz = Mat::<f64>::identity(3, 3);
    let e = hinf_state_feedback(&[], cz.as_ref(), Mat::zeros(3, 1).as_ref(), &opts).unwrap_err();
    assert!(matches!(e, DesignError::NoVertices));
    let e = hinf_state_feedback(
        std::slice::from_ref(&d),
        Mat::<f64>::identity(2, 2).as_ref(),
        Mat::zeros(2, 1).as_ref(),
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(e, DesignError::Shape { ref matrix, .. } if matrix == "Cz"),
        "{e}"
    );
    let e = hinf_state_feedback(
        std::slice::from_ref(&d),
        cz.as_ref(),
        Mat::zeros(2, 1).as_ref(),
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(e, DesignError::Shape { ref matrix, .. } if matrix == "Dz"),
        "{e}"
    );
    let mut bad = Mat::<f64>::zeros(3, 1);
    bad[(1, 0)] = f64::NAN;
    let e = hinf_state_feedback(std::slice::from_ref(&d), cz.as_ref(), bad.as_ref(), &opts)
        .unwrap_err();
    assert!(matches!(e, DesignError::Model(_)), "{e}");
    let e = performance_output(mat![[1.0, 0.0], [0.0, -1.0]].as_ref(), mat![[1.0]].as_ref())
        .unwrap_err();
    assert!(matches!(e, DesignError::Weight { .. }), "{e}");
}

/// `LmiOptions::deadline` holds for every solve that takes the options: a deadline that has
/// passed ends the H∞ design and Theorem 1 with `NotSolved` and status `time_limit` before
/// their SDP is solved, and one an hour away gives the answer of no deadline.
#[test]
fn a_passed_deadline_stops_each_design() {
    let d = plant(mat![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let (cz, dz) = performance_output(
        mat![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]].as_ref(),
        mat![[1.0]].as_ref(),
    )
    .unwrap();
    let vertices = std::slice::from_ref(&d);
    let past = LmiOptions {
        deadline: Some(std::time::Instant::now()),
        ..LmiOptions::default()
    };
    std::thread::sleep(std::time::Duration::from_millis(2));
    // Stopped before the LMIs were evaluated, and the message says so.
    let timed_out = |r: Result<(), DesignError>| {
        let e = r.expect_err("the deadline has passed");
        assert!(
            matches!(&e, DesignError::NotSolved { status, stage: Some(_), .. } if status == "time_limit"),
            "{e:?}"
        );
        assert!(e.to_string().contains("before its SDP solve"), "{e}");
    };
    timed_out(hinf_state_feedback(vertices, cz.as_ref(), dz.as_ref(), &past).map(drop));
    let q = Mat::<f64>::identity(3, 3);
    let r = mat![[1.0]];
    timed_out(synthesis::theorem1::theorem1(vertices, q.as_ref(), r.as_ref(), &past).map(drop));
    let later = LmiOptions {
        deadline: Some(std::time::Instant::now() + std::time::Duration::from_secs(3600)),
        ..LmiOptions::default()
    };
    let free =
        hinf_state_feedback(vertices, cz.as_ref(), dz.as_ref(), &LmiOptions::default()).unwrap();
    let bounded = hinf_state_feedback(vertices, cz.as_ref(), dz.as_ref(), &later).unwrap();
    assert_eq!(free.gamma, bounded.gamma);
}
