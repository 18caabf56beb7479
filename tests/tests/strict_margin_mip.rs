//! The scale-invariant strict margin of `lmi-dsl` on the paper's Theorem 1 for the 4-state
//! MIP robot in SI units (Table 1 data, four vertices, `Q = I₄`, `R = 1`).
//!
//! `E` holds 1 and 3.5e-7, so the top-left block `sm{A P Eᵀ + Bu Y Eᵀ}` of the 9×9 strict LMI
//! has entries near 1e-13 at the optimum: any absolute margin `F ⪯ −εI` with `ε = 1e-6` makes
//! the problem infeasible. With the margin relative to the constraint's own scale
//! (`F ⪯ −εD⁻²`, `D` the diagonal equilibration of the coefficients), the default `ε = 1e-6`
//! must solve to optimality with the margin-0 optimum `tr Γ = 22.43132` (Table 2, R = 1; the
//! SDPA file `thm1_n4_R1.dat-s` gives 22.4313168).

use faer::Mat;
use lmi_dsl::prelude::*;
use sdp_core::Status;
use synthesis::mip;

/// Theorem 1 written as in `synthesis/src/theorem1.rs` (`Q_F = I`, `R_F = 1`); `margin`:
/// `None` keeps the DSL default.
fn theorem1_mip(margin: Option<f64>) -> (LmiSolution, f64) {
    let poly = mip::polytope_full().unwrap();
    let vertices = poly.vertices();
    let n = poly.nominal().n();
    let q_f = Mat::<f64>::identity(n, n);
    let r_f = Mat::<f64>::identity(1, 1);
    let mut model = Model::new();
    if let Some(eps) = margin {
        model.set_strict_margin(eps).unwrap();
    }
    let pv = model.sym("P", n);
    let y = model.full("Y", 1, n);
    let gamma = model.sym("Γ", 1);
    let (q_f, r_f) = (&q_f, &r_f);
    model.add("P ≻ 0", lmi! { pv >= 0 }).unwrap();
    model
        .add_for_each("cost bound", vertices, |v| {
            let (e, bw) = (v.e().to_owned(), v.bw().to_owned());
            lmi! { [ gamma, bw.t() ; &bw, &e * pv * e.t() ] >= 0 }
        })
        .unwrap();
    model
        .add_for_each("guaranteed cost", vertices, |v| {
            let (e, a, bu) = (v.e().to_owned(), v.a().to_owned(), v.bu().to_owned());
            lmi! {
                [ sm(&a * pv * e.t() + &bu * y * e.t()), &e * pv * q_f, &e * y.t() * r_f ;
                  *,                                       -I,             0 ;
                  *,                                       *,              -I ] < 0
            }
        })
        .unwrap();
    model.minimize(tr(gamma)).unwrap();
    let sol = model.solve().unwrap();
    let g = sol.value(gamma).unwrap()[(0, 0)];
    (sol, g)
}

#[test]
fn theorem1_mip_solves_with_the_default_relative_margin() {
    const TABLE2_R1: f64 = 22.43132;
    let (sol0, g0) = theorem1_mip(Some(0.0));
    let (sol, g) = theorem1_mip(None);
    eprintln!("margin 0:\n{sol0}\ndefault margin:\n{sol}");
    eprintln!("tr Γ: margin 0 {g0:.10}, default margin {g:.10}");
    assert_eq!(sol0.status, Status::Optimal, "{sol0}");
    assert_eq!(sol.status, Status::Optimal, "{sol}");
    assert!(
        (g0 - TABLE2_R1).abs() <= 1e-4 * TABLE2_R1,
        "margin 0: tr Γ = {g0}, Table 2 gives {TABLE2_R1}"
    );
    assert!(
        (g - g0).abs() <= 1e-4 * g0,
        "default margin: tr Γ = {g}, margin 0 gives {g0}"
    );
    // The strict constraints hold with the relative margin ε = 1e-6 (to solver accuracy),
    // although their absolute minimum eigenvalue is at rounding level (rows 3–4 of the
    // 9×9 LMI are ~1e-9, their margin ε·d_r⁻² ~ 1e-17).
    for r in sol.residuals.iter().filter(|r| r.sense.is_strict()) {
        assert!(r.satisfied, "{sol}");
        let s = r.scaled_margin.unwrap();
        assert!(
            s >= 0.9 * lmi_dsl::DEFAULT_STRICT_MARGIN,
            "{}: {s:e}\n{sol}",
            r.name
        );
    }
}
