//! Robust H∞ state feedback over a polytope of descriptor models by the bounded-real lemma (the
//! article's reference \[26\] baseline, spec §7).
//!
//! Plant at vertex `i`: `E_i ẋ = A_i x + Bu_i u + Bw_i w`, performance output
//! `z = Cz x + Dz u` (`Cz`, `Dz` the same at every vertex; for a quadratic weighting
//! `zᵀz = xᵀQx + uᵀRu` use [`performance_output`]: `z = [Q_Fᵀ x; R_Fᵀ u]`).
//!
//! # Derivation
//! With `u = K x` the closed loop is `ẋ = Λ x + Ω w`, `z = C_K x`, where
//! `Λ = E⁻¹(A + Bu K)`, `Ω = E⁻¹Bw` and `C_K = Cz + Dz K` (no feedthrough from `w` to `z`).
//! The bounded-real lemma in its dual (controllability) form says `Λ` is Hurwitz and
//! `‖C_K (sI − Λ)⁻¹ Ω‖∞ < γ` iff some `P = Pᵀ ≻ 0` satisfies
//!
//! ```text
//! [ Λ P + P Λᵀ   Ω     P C_Kᵀ ]
//! [ Ωᵀ           −γI   0      ]  ≺ 0.
//! [ C_K P        0     −γI    ]
//! ```
//!
//! The congruence by `diag(E, I, I)` (the trick of Theorem 1) removes every `E⁻¹`:
//! `E(ΛP + PΛᵀ)Eᵀ = sm{A P Eᵀ + Bu K P Eᵀ}`, `E Ω = Bw` and
//! `E P C_Kᵀ = E P Czᵀ + E P Kᵀ Dzᵀ`; with `Y = K P` the condition becomes linear in
//! `(P, Y, γ)`. Equivalently, `P̃ = E P Eᵀ` is the Lyapunov matrix of the system written in the
//! coordinates `x̃ = E x` (`x̃' = (A + Bu K)E⁻¹ x̃ + Bw w`, `z = C_K E⁻¹ x̃`). The design is
//!
//! ```text
//! minimize γ subject to P ≻ 0 and, for every vertex i:
//!   [ sm{A_i P E_iᵀ + Bu_i Y E_iᵀ}   Bw_i   E_i P Czᵀ + E_i Yᵀ Dzᵀ ]
//!   [ *                              −γI    0                      ]  ≺ 0
//!   [ *                              *      −γI                    ]
//! gain: K = Y P⁻¹ (u = K x).
//! ```
//!
//! For `E = I` it is the standard state-feedback bounded-real LMI
//! `[AP + PAᵀ + BuY + YᵀBuᵀ, Bw, (CzP + DzY)ᵀ; *, −γI, 0; *, *, −γI] ≺ 0`. The common `P` is
//! a quadratic-stability certificate at the vertices only: `E_i` and `A_i` both depend on the
//! uncertain parameters, so the LMI is not affine in them and interior points must be checked
//! separately (spec §8, [`crate::analysis::robust_stability`]).
//!
//! The minimum is not always attained: when high gain keeps lowering the norm (the
//! cheap-control limit), the solver drives `P` towards singularity and `K = Y P⁻¹` grows
//! without bound while `γ` converges. The MIP is such a case (`γ ≈ 1.04` with `‖K‖ ≈ 6·10¹¹`
//! for `Q = I₃`, `R = 1`; the article's \[26\] reports `γ = 1.0143` with `‖K‖ ≈ 8·10⁸`, which
//! saturated the motor). No gain bound is added here, so the design stays the plain baseline.
//!
//! As in [`crate::theorem1`], the strict LMIs are solved as non-strict ones (margin
//! [`LmiOptions::strict_margin`], default 0): the optimal `γ` is an infimum; strictness is to be
//! checked on the closed-loop eigenvalues.

use std::time::{Duration, Instant};

use faer::{Mat, MatRef};
use lmi_dsl::prelude::*;

use crate::model::{Descriptor, ModelError};
use crate::theorem1::{check_vertices, right_divide, weight_factor, DesignError, LmiOptions};

/// The result of [`hinf_state_feedback`].
#[derive(Debug, Clone)]
pub struct HinfSolution {
    /// `K = Y P⁻¹` (m×n), `u = K x`.
    pub k: Mat<f64>,
    /// `P` (n×n).
    pub p: Mat<f64>,
    /// `Y = K P` (m×n).
    pub y: Mat<f64>,
    /// The least `γ` found: a bound on `‖(Cz + Dz K)(sI − E_i⁻¹(A_i + Bu_i K))⁻¹ E_i⁻¹Bw_i‖∞` at
    /// every vertex `i`.
    pub gamma: f64,
    /// The SDP solver status.
    pub status: sdp_core::Status,
    /// Wall time of the SDP solve (lowering included).
    pub solve_time: Duration,
    /// The full LMI solution with its per-constraint residual report.
    pub lmi: LmiSolution,
}

/// `Cz = [Q_Fᵀ; 0]` ((n+m)×n) and `Dz = [0; R_Fᵀ]` ((n+m)×m) with `Q = Q_F Q_Fᵀ` (n×n) and
/// `R = R_F R_Fᵀ` (m×m), so that `z = Cz x + Dz u` has `zᵀz = xᵀQx + uᵀRu` (the MIP's
/// `z = [Q^½ x; R^½ u]`).
///
/// # Errors
/// [`DesignError::Shape`] when `Q` or `R` is not square, [`DesignError::Weight`] when it is not
/// symmetric positive semidefinite.
pub fn performance_output(
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<(Mat<f64>, Mat<f64>), DesignError> {
    let q_f = weight_factor("Q", q)?;
    let r_f = weight_factor("R", r)?;
    let (n, m) = (q_f.nrows(), r_f.nrows());
    let cz = Mat::from_fn(n + m, n, |i, j| if i < n { q_f[(j, i)] } else { 0.0 });
    let dz = Mat::from_fn(n + m, m, |i, j| if i < n { 0.0 } else { r_f[(j, i - n)] });
    Ok((cz, dz))
}

fn expect_shape(
    name: &str,
    x: MatRef<'_, f64>,
    rows: Option<usize>,
    cols: usize,
    expected: String,
) -> Result<(), DesignError> {
    if rows.is_some_and(|r| x.nrows() != r) || x.ncols() != cols {
        return Err(DesignError::Shape {
            matrix: name.into(),
            expected,
            rows: x.nrows(),
            cols: x.ncols(),
        });
    }
    Ok(())
}

/// Robust H∞ state feedback: minimises `γ` subject to `P ≻ 0` and the bounded-real LMI of the
/// module documentation at every vertex `(E_i, A_i, Bu_i, Bw_i)`, with the performance output
/// `z = Cz x + Dz u` (`Cz` q×n, `Dz` q×m), and returns `K = Y P⁻¹`.
///
/// # Errors
/// Empty or inconsistent vertex set, `Cz`/`Dz` of the wrong size or not finite
/// ([`DesignError::Model`]), an LMI model
/// error, [`DesignError::NotSolved`] when the SDP status is neither optimal nor reduced accuracy,
/// [`DesignError::Singular`] when `P` is singular.
pub fn hinf_state_feedback(
    vertices: &[Descriptor],
    cz: MatRef<'_, f64>,
    dz: MatRef<'_, f64>,
    options: &LmiOptions,
) -> Result<HinfSolution, DesignError> {
    let (n, m, _) = check_vertices(vertices)?;
    expect_shape("Cz", cz, None, n, format!("q×{n} (q×n)"))?;
    let q = cz.nrows();
    expect_shape(
        "Dz",
        dz,
        Some(q),
        m,
        format!("{q}×{m} (q×m, q rows like Cz)"),
    )?;
    for (name, x) in [("Cz", cz), ("Dz", dz)] {
        crate::la::expect_finite(name, x).map_err(ModelError::from)?;
    }
    let (czt, dzt) = (cz.transpose().to_owned(), dz.transpose().to_owned());

    let t0 = Instant::now();
    let mut model = Model::new();
    if let Some(eps) = options.strict_margin {
        model.set_strict_margin(eps)?;
    }
    if let Some(s) = &options.settings {
        model.set_settings(s.clone());
    }
    model.set_deadline(options.deadline);
    let lmi_err = |e| DesignError::from_lmi("H∞ state feedback", e);
    let pv = model.sym("P", n);
    let y = model.full("Y", m, n);
    let gamma = model.scalar("γ");
    model.add("P ≻ 0", lmi! { pv > 0 }).map_err(lmi_err)?;
    let (czt, dzt) = (&czt, &dzt);
    model
        .add_for_each("bounded real", vertices, |v| {
            let (e, a) = (v.e().to_owned(), v.a().to_owned());
            let (bu, bw) = (v.bu().to_owned(), v.bw().to_owned());
            lmi! {
                [ sm(&a * pv * e.t() + &bu * y * e.t()), &bw,        &e * pv * czt + &e * y.t() * dzt ;
                  *,                                     -gamma * I, 0 ;
                  *,                                     *,          -gamma * I ] < 0
            }
        })
        .map_err(lmi_err)?;
    model.minimize(gamma).map_err(lmi_err)?;
    if options.deadline.is_some() {
        if let Some(s) = options.settings_now("H∞ state feedback")? {
            model.set_settings(s);
        }
    }
    let sol = model.solve().map_err(lmi_err)?;
    let solve_time = t0.elapsed();
    if !matches!(
        sol.status,
        sdp_core::Status::Optimal | sdp_core::Status::ReducedAccuracy
    ) {
        return Err(DesignError::NotSolved {
            problem: "H∞ state feedback".into(),
            status: sol.status.to_string(),
            stage: None,
            diagnosis: crate::theorem1::no_interior_diagnosis(&model, sol.status),
        });
    }
    let p = sol.value(pv)?.clone();
    let yv = sol.value(y)?.clone();
    let k = right_divide(&yv, &p, "P", "K = Y P⁻¹")?;
    Ok(HinfSolution {
        k,
        p,
        y: yv,
        gamma: sol.scalar(gamma)?,
        status: sol.status,
        solve_time,
        lmi: sol,
    })
}
