//! The margin of strict LMIs is relative to each constraint's own scale: `F ≺ 0` is lowered
//! as `D F D ⪯ −εI` with `D` the diagonal equilibration of the constraint's coefficients, so
//! a congruence `F → S F S` (`S` positive diagonal) of the written constraint changes
//! nothing, while an absolute margin `F ⪯ −εI` would.

use faer::{mat, Mat};
use lmi_dsl::prelude::*;
use sdp_core::Status;

/// Stable (eigenvalues −1, −2, −0.5) but not symmetric-negative-definite (`A + Aᵀ` is indefinite), so `AᵀP + PA ≺ 0` is active at
/// the least-trace `P ⪰ I` and the margin moves the optimum.
fn a() -> Mat<f64> {
    mat![[-1.0, 4.0, 0.0], [0.0, -2.0, 3.0], [0.0, 0.0, -0.5]]
}

fn diag(d: &[f64]) -> Mat<f64> {
    Mat::from_fn(d.len(), d.len(), |i, j| if i == j { d[i] } else { 0.0 })
}

/// `min tr P` s.t. `P ⪰ I`, `S (AᵀP + PA) S ≺ 0` (relative margin `eps`, `None`: default).
fn lyapunov(s: &Mat<f64>, eps: Option<f64>) -> (LmiSolution, Mat<f64>) {
    let a = a();
    let mut m = Model::new();
    if let Some(e) = eps {
        m.set_strict_margin(e).unwrap();
    }
    m.set_settings(tight());
    let p = m.sym("P", 3);
    m.add("P ⪰ I", lmi! { p >= I }).unwrap();
    let sat = s * a.transpose();
    m.add("Lyapunov", lmi! { sm(&sat * p * s) < 0 }).unwrap();
    m.minimize(tr(p)).unwrap();
    let sol = m.solve().unwrap();
    assert_eq!(
        sol.status,
        Status::Optimal,
        "{sol} {:?}",
        sol.sdp.info.dimacs
    );
    let pv = sol.value(p).unwrap().clone();
    (sol, pv)
}

/// Tight solver tolerances: the optimal `P` of the default (1e-8 gap) is only accurate to
/// about 1e-6 relative, which is the precision the invariance is checked at.
fn tight() -> sdp_core::Settings {
    sdp_core::Settings::builder()
        .tolerance(1e-10)
        .build()
        .unwrap()
}

fn rel_diff(x: &Mat<f64>, y: &Mat<f64>) -> f64 {
    (x - y).norm_max() / x.norm_max().max(y.norm_max())
}

const CONGRUENCES: [[f64; 3]; 4] = [
    [1e-6, 1.0, 1e6],
    [1e6, 1.0, 1e-6],
    [1.0, 1e-6, 1e3],
    [3e-4, 7e-4, 1.3e-3], // a scalar-like change of units with non-power-of-two factors
];

#[test]
fn congruence_of_the_strict_lmi_leaves_the_solution_unchanged() {
    let id = diag(&[1.0, 1.0, 1.0]);
    for eps in [None, Some(1e-3)] {
        let (sol0, p0) = lyapunov(&id, eps);
        let (_, p_nonstrict) = lyapunov(&id, Some(0.0));
        // The margin is active: it moves the optimum (visibly so for ε = 1e-3).
        if eps == Some(1e-3) {
            assert!(rel_diff(&p0, &p_nonstrict) > 1e-4, "{sol0}");
        }
        let scaled0 = sol0.scaled_margin("Lyapunov").unwrap();
        let want = eps.unwrap_or(lmi_dsl::DEFAULT_STRICT_MARGIN);
        assert!((scaled0 - want).abs() <= 1e-3 * want, "{sol0}");
        for d in CONGRUENCES {
            let (sol, p) = lyapunov(&diag(&d), eps);
            let r = rel_diff(&p0, &p);
            assert!(
                r <= 1e-6,
                "S = diag{d:?}, ε = {eps:?}: P differs by {r:e} (relative)\n{sol0}\n{sol}"
            );
            // The scaled margin is the same; the absolute one is not.
            let scaled = sol.scaled_margin("Lyapunov").unwrap();
            assert!((scaled - scaled0).abs() <= 1e-3 * want, "{sol0}\n{sol}");
        }
    }
}

#[test]
fn an_absolute_margin_would_not_be_invariant() {
    // The old lowering `S F S ⪯ −εI`, written by hand: the 1e-6 row forces F₁₁ ≤ −ε·1e12.
    let a = a();
    let s = diag(&CONGRUENCES[0]);
    let mut m = Model::new();
    let p = m.sym("P", 3);
    m.add("P ⪰ I", lmi! { p >= I }).unwrap();
    let sat = &s * a.transpose();
    m.add(
        "Lyapunov",
        lmi! { sm(&sat * p * &s) + lmi_dsl::DEFAULT_STRICT_MARGIN * I <= 0 },
    )
    .unwrap();
    m.minimize(tr(p)).unwrap();
    let sol = m.solve().unwrap();
    let (_, p0) = lyapunov(&diag(&[1.0, 1.0, 1.0]), None);
    let moved = sol.status != Status::Optimal || rel_diff(&p0, sol.value(p).unwrap()) > 1e-2;
    assert!(moved, "{sol}");
}

#[test]
fn feasibility_margin_is_relative_and_invariant() {
    // Feasibility (no objective): maximise t with D F D ⪯ −tI for every strict constraint.
    let solve = |s: &Mat<f64>| {
        let a = a();
        let mut m = Model::new();
        let p = m.sym("P", 3);
        m.add("P ≻ 0", lmi! { p > 0 }).unwrap();
        let sat = s * a.transpose();
        m.add("Lyapunov", lmi! { sm(&sat * p * s) < 0 }).unwrap();
        let sol = m.solve().unwrap();
        assert!(sol.is_feasible(), "{sol}");
        sol.feasibility_margin.unwrap()
    };
    let t0 = solve(&diag(&[1.0, 1.0, 1.0]));
    // The margin variable t has the coefficients −D⁻², which here span the square of the
    // congruence's range; for S = diag(1e-6, 1, 1e6) (1e24) sdp-core reaches the same t but
    // ends with numerical_error, so the feasibility form is checked on milder congruences.
    for d in [
        [1e-3, 1.0, 1e3],
        [1e3, 1.0, 1e-3],
        [1.0, 1e-6, 1e3],
        [3e-4, 7e-4, 1.3e-3],
    ] {
        let t = solve(&diag(&d));
        assert!(
            (t - t0).abs() <= 1e-6 * t0,
            "S = diag{d:?}: t = {t:e}, unscaled {t0:e}"
        );
    }
}

#[test]
fn the_margin_weights_are_the_diagonal_scale_of_the_constraint() {
    // 1e4·P ≻ 0 with P diagonal 2×2: D⁻² = 1e4 I, so the margin written is 1e4·ε.
    let mut m = Model::new();
    let p = m.diag("P", 2);
    m.add("P > 0", lmi! { 1e4 * p > 0 }.margin(1e-3)).unwrap();
    m.minimize(tr(p)).unwrap();
    let sdp = m.problem().unwrap();
    let f0: Vec<f64> = sdp.entries(0).iter().map(|e| e.value).collect();
    assert_eq!(f0, [10.0, 10.0]);
    let sol = m.solve().unwrap();
    let pv = sol.value(p).unwrap();
    assert!((pv[(0, 0)] - 1e-3).abs() < 1e-9, "{sol}");
    assert!((sol.margin("P > 0").unwrap() - 10.0).abs() < 1e-5, "{sol}");
    assert!(
        (sol.scaled_margin("P > 0").unwrap() - 1e-3).abs() < 1e-9,
        "{sol}"
    );
    assert!(sol.report().contains("scaled"), "{sol}");
}

/// `Model::largest_strict_margin`: positive for the stable `A` above, about zero for a rotation
/// (`AᵀP + PA ≺ 0` has no solution, `P = I` makes it zero: the boundary), and, being solved on
/// a copy, it leaves the model's lowering and its answer as they were.
#[test]
fn the_largest_strict_margin_tells_an_interior_from_none() {
    let lyapunov = |a: Mat<f64>| {
        let mut m = Model::new();
        let p = m.sym("P", a.nrows());
        m.add("P > 0", lmi! { p > 0 }).unwrap();
        m.add("Lyapunov", lmi! { sm(a.t() * p) < 0 }).unwrap();
        m.minimize(tr(p)).unwrap();
        m
    };
    let mut stable = lyapunov(a());
    let before = stable.solve().unwrap();
    let lowerings = stable.lowerings();
    let t = stable.largest_strict_margin().unwrap().expect("solved");
    assert!(t > 1e-3, "stable A: margin {t}");
    assert_eq!(stable.lowerings(), lowerings);
    let after = stable.solve().unwrap();
    assert_eq!(before.sdp.x, after.sdp.x);
    let rotation = lyapunov(mat![[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]);
    let t = rotation.largest_strict_margin().unwrap().expect("solved");
    assert!(t.abs() <= 1e-6, "rotation: margin {t}");
}
