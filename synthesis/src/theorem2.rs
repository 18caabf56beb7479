//! Theorem 2 of the article (spec §5): the robust observer gain `L`, stage 2 of Algorithm 1.
//!
//! Given the state-feedback gain `K` of stage 1, the output matrix `C (q×n)`, the weights
//! `W = W_F W_Fᵀ (2n×2n)` and `V = V_F V_Fᵀ (q×q)`, with the augmented closed loop of §2
//!
//! ```text
//! Ē_i = [Ê, E_i − Ê; 0, E_i]
//! Ã_i = [Â + (B̂u − Bu_i) K,  A_i − Â + (Bu_i − B̂u) K;  −Bu_i K,  A_i + Bu_i K]
//! G_i = (Ē_i⁻¹ Ã_i)ᵀ,   J = [I_n, 0_n],   C̃ = [C, 0]
//! ```
//!
//! the unknowns `P = diag(P1, P2) ≻ 0` (a block-diagonal variable), `Y (q×n)`, `Γ ⪰ 0 (p×p)`
//! solve
//!
//! ```text
//! minimize tr(Γ) subject to, for every vertex i:
//!   [ Γ      Bw_iᵀ       ]
//!   [ Bw_i   E_i P1 E_iᵀ ]  ⪰ 0
//!
//!   [ sm{G_i P + C̃ᵀ Y J}   P W_F   Jᵀ Yᵀ V_F ]
//!   [ W_Fᵀ P               −I       0        ]  ≺ 0
//!   [ V_Fᵀ Y J              0      −I        ]
//! gain: L = P1⁻¹ Yᵀ   (observer  Ê x̂' = Â x̂ + B̂u u + Ê L (C x̂ − y))
//! ```
//!
//! This is Theorem 1 for the dual system `x̄' = G_i x̄ + C̃ᵀ ū` with `E → I`, `Q → W`,
//! `R → V` and Theorem 1's `Y` restricted to `Y J`. Implemented exactly as written in §5 (not
//! tuned to reproduce the article's Table 4). `E_i P1 E_iᵀ` is written as
//! `(E_i J) P (E_i J)ᵀ`.

use std::time::{Duration, Instant};

use faer::{Mat, MatRef};
use lmi_dsl::prelude::*;

use crate::la;
use crate::model::Descriptor;
use crate::theorem1::{check_vertices, expect_square, weight_factor, DesignError, LmiOptions};

/// The result of Theorem 2.
#[derive(Debug, Clone)]
pub struct Theorem2Solution {
    /// `L = P1⁻¹ Yᵀ` (n×q).
    pub l: Mat<f64>,
    /// `P1` (n×n).
    pub p1: Mat<f64>,
    /// `P2` (n×n).
    pub p2: Mat<f64>,
    /// `Y` (q×n).
    pub y: Mat<f64>,
    /// `Γ` (p×p).
    pub gamma: Mat<f64>,
    /// `tr Γ`.
    pub trace_gamma: f64,
    /// The SDP solver status.
    pub status: sdp_core::Status,
    /// Wall time of the SDP solve.
    pub solve_time: Duration,
    /// The full LMI solution with its residual report.
    pub lmi: LmiSolution,
}

/// `Ē_i = [Ê, E_i − Ê; 0, E_i]` (2n×2n) for the plant `vertex` and the nominal model.
pub fn augmented_e(vertex: &Descriptor, nominal: &Descriptor) -> Mat<f64> {
    let (e, eh) = (vertex.e(), nominal.e());
    let n = e.nrows();
    let de = e - eh;
    la::block2(eh, de.as_ref(), Mat::<f64>::zeros(n, n).as_ref(), e)
}

/// `Ã_i = [Â + (B̂u − Bu_i) K, A_i − Â + (Bu_i − B̂u) K; −Bu_i K, A_i + Bu_i K]` (2n×2n).
pub fn augmented_a(vertex: &Descriptor, nominal: &Descriptor, k: MatRef<'_, f64>) -> Mat<f64> {
    let (a, bu, ah, buh) = (vertex.a(), vertex.bu(), nominal.a(), nominal.bu());
    let dbk = (buh - bu) * k; // (B̂u − Bu_i) K
    let a11 = ah + &dbk;
    let a12 = a - ah - &dbk;
    let a21 = -(bu * k);
    let a22 = a + bu * k;
    la::block2(a11.as_ref(), a12.as_ref(), a21.as_ref(), a22.as_ref())
}

/// `G_i = (Ē_i⁻¹ Ã_i)ᵀ`.
///
/// # Errors
/// [`DesignError::Singular`] when `Ē_i` is singular.
pub fn dual_matrix(
    vertex: &Descriptor,
    nominal: &Descriptor,
    k: MatRef<'_, f64>,
) -> Result<Mat<f64>, DesignError> {
    let eb = augmented_e(vertex, nominal);
    let at = augmented_a(vertex, nominal, k);
    let x = la::solve_checked(eb.as_ref(), at.as_ref()).ok_or_else(|| DesignError::Singular {
        matrix: "Ē_i".into(),
        what: "G_i = (Ē_i⁻¹ Ã_i)ᵀ".into(),
    })?;
    Ok(x.transpose().to_owned())
}

/// Builds and solves Theorem 2 for the vertex set, the nominal model `(Ê, Â, B̂u)`, the gain
/// `K (m×n)`, the output matrix `C (q×n)`, the factor `W_F (2n×r)` of `W` and `V (q×q)`
/// (`V_F` is its Cholesky factor; only `V_F V_Fᵀ = V` enters the LMI).
///
/// # Errors
/// Inconsistent sizes, `V` not positive semidefinite, a singular `Ē_i` or `P1`, a model error,
/// or [`DesignError::NotSolved`].
pub fn theorem2(
    vertices: &[Descriptor],
    nominal: &Descriptor,
    k: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    w_f: MatRef<'_, f64>,
    v: MatRef<'_, f64>,
    options: &LmiOptions,
) -> Result<Theorem2Solution, DesignError> {
    let (n, m, p) = check_vertices(vertices)?;
    if nominal.dims() != (n, m, p) {
        return Err(DesignError::Shape {
            matrix: "nominal model (n, m)".into(),
            expected: format!("n = {n}, m = {m} like the vertices"),
            rows: nominal.n(),
            cols: nominal.inputs(),
        });
    }
    let shape = |name: &str, x: MatRef<'_, f64>, r: usize, cc: Option<usize>, exp: String| {
        if x.nrows() != r || cc.is_some_and(|cc| x.ncols() != cc) {
            Err(DesignError::Shape {
                matrix: name.into(),
                expected: exp,
                rows: x.nrows(),
                cols: x.ncols(),
            })
        } else {
            Ok(())
        }
    };
    shape("K", k, m, Some(n), format!("{m}×{n} (m×n)"))?;
    let q = c.nrows();
    shape("C", c, q, Some(n), format!("q×{n}"))?;
    shape("W_F", w_f, 2 * n, None, format!("{}×r (2n rows)", 2 * n))?;
    expect_square("V", v, q)?;
    let v_f = weight_factor("V", v)?;

    let gs = vertices
        .iter()
        .map(|vx| dual_matrix(vx, nominal, k))
        .collect::<Result<Vec<_>, _>>()?;
    // J = [I_n, 0_n], C̃ᵀ = [Cᵀ; 0].
    let j = Mat::from_fn(n, 2 * n, |r, cc| if r == cc { 1.0 } else { 0.0 });
    let ct = la::vstack(c.transpose(), Mat::<f64>::zeros(n, q).as_ref());
    let w_f = w_f.to_owned();

    let mut model = Model::new();
    if let Some(eps) = options.strict_margin {
        model.set_strict_margin(eps)?;
    }
    if let Some(s) = &options.settings {
        model.set_settings(s.clone());
    }
    model.set_deadline(options.deadline);
    let lmi_err = |e| DesignError::from_lmi("Theorem 2", e);
    let pv = model.block_diag("P", &[n, n]);
    let y = model.full("Y", q, n);
    let gamma = model.sym("Γ", p);
    model.add("P ≻ 0", lmi! { pv >= 0 }).map_err(lmi_err)?;
    model
        .add_for_each("cost bound", vertices, |vx| {
            let ej = vx.e() * &j; // E_i J, so E_i P1 E_iᵀ = (E_i J) P (E_i J)ᵀ
            let bw = vx.bw().to_owned();
            lmi! { [ gamma, bw.t() ; &bw, &ej * pv * ej.t() ] >= 0 }
        })
        .map_err(lmi_err)?;
    let (jr, ctr, wfr, vfr) = (&j, &ct, &w_f, &v_f);
    model
        .add_for_each("guaranteed cost", &gs, |g| {
            lmi! {
                [ sm(g * pv + ctr * y * jr), pv * wfr, jr.t() * y.t() * vfr ;
                  *,                         -I,       0 ;
                  *,                         *,        -I ] < 0
            }
        })
        .map_err(lmi_err)?;
    model.minimize(tr(gamma)).map_err(lmi_err)?;

    let t0 = Instant::now();
    if options.deadline.is_some() {
        if let Some(s) = options.settings_now("Theorem 2")? {
            model.set_settings(s);
        }
    }
    let sol = model.solve().map_err(lmi_err)?;
    let solve_time = t0.elapsed();
    if !matches!(
        sol.status,
        sdp_core::Status::Optimal | sdp_core::Status::ReducedAccuracy
    ) {
        let diagnosis = crate::theorem1::no_interior_diagnosis(&model, sol.status);
        return Err(DesignError::NotSolved {
            problem: "Theorem 2".into(),
            status: sol.status.to_string(),
            stage: None,
            diagnosis,
        });
    }
    let pm = sol.value(pv)?;
    let p1 = pm.as_ref().submatrix(0, 0, n, n).to_owned();
    let p2 = pm.as_ref().submatrix(n, n, n, n).to_owned();
    let yv = sol.value(y)?.clone();
    let gm = sol.value(gamma)?.clone();
    // L = P1⁻¹ Yᵀ = (Y P1⁻¹)ᵀ.
    let l = crate::theorem1::right_divide(&yv, &p1, "P1", "L = P1⁻¹ Yᵀ")?
        .transpose()
        .to_owned();
    let trace_gamma = (0..gm.nrows()).map(|i| gm[(i, i)]).sum();
    Ok(Theorem2Solution {
        l,
        p1,
        p2,
        y: yv,
        gamma: gm,
        trace_gamma,
        status: sol.status,
        solve_time,
        lmi: sol,
    })
}
