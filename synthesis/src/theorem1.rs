//! Theorem 1 of the article (spec §4): robust guaranteed-cost state feedback for polytopic
//! descriptor models, stage 1 of Algorithm 1.
//!
//! Unknowns `P = Pᵀ ≻ 0 (n×n)`, `Y (m×n)`, `Γ = Γᵀ ⪰ 0 (p×p)`:
//!
//! ```text
//! minimize tr(Γ) subject to, for every vertex i = 1..N:
//!   [ Γ      Bw_iᵀ      ]
//!   [ Bw_i   E_i P E_iᵀ ]  ⪰ 0
//!
//!   [ sm{A_i P E_iᵀ + Bu_i Y E_iᵀ}   E_i P Q_F   E_i Yᵀ R_F ]
//!   [ Q_Fᵀ P E_iᵀ                    −I           0         ]  ≺ 0
//!   [ R_Fᵀ Y E_iᵀ                     0          −I         ]
//! gain: K = Y P⁻¹ (u = K x);  tr(Γ) bounds the cost of Lemma 1.
//! ```
//!
//! `Q = Q_F Q_Fᵀ`, `R = R_F R_Fᵀ` (here `Q_F`, `R_F` are lower Cholesky factors, or a symmetric
//! square root when `Q` is only semidefinite). The LMIs are written with [`lmi_dsl`] in the
//! units of the data (no hand rescaling: `sdp-core` equilibrates the SDP itself). `R_F` is a
//! [`lmi_dsl::Param`], so a weight sweep ([`Theorem1::set_r`]) re-solves without lowering the
//! model again.

use std::time::{Duration, Instant};

use faer::{Mat, MatRef, Side};
use lmi_dsl::prelude::*;
use thiserror::Error;

use crate::la;
use crate::model::{Descriptor, ModelError};

/// Errors of the LMI designs (Theorem 1, Theorem 2, Algorithm 1).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// No vertex was given.
    #[error("the vertex set is empty")]
    NoVertices,
    /// A matrix has the wrong size.
    #[error("{matrix} must be {expected}, but it is {rows}×{cols}")]
    Shape {
        /// Name of the matrix in the paper's notation.
        matrix: String,
        /// The expected size.
        expected: String,
        /// Actual rows.
        rows: usize,
        /// Actual columns.
        cols: usize,
    },
    /// A weight is not symmetric positive (semi)definite, so it has no factor.
    #[error("weight {matrix} is not symmetric positive semidefinite (smallest eigenvalue {min_eigenvalue:.3e})")]
    Weight {
        /// `"Q"`, `"R"`, `"W"` or `"V"`.
        matrix: String,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
    },
    /// A matrix that must be inverted is singular (`P`, `P1`, `Ē_i`, `Ê`).
    #[error("{matrix} is singular or not finite; cannot form {what}")]
    Singular {
        /// The matrix.
        matrix: String,
        /// What needed its inverse.
        what: String,
    },
    /// The LMI model could not be built or solved.
    #[error("LMI model: {0}")]
    Lmi(#[source] LmiError),
    /// The SDP solver did not find a solution (status not optimal / reduced accuracy), or
    /// the design's deadline ([`LmiOptions::deadline`]) passed before the solve could end:
    /// status `time_limit` whether the solve reached it or the building and lowering of the
    /// LMIs did (then `stage` says where).
    #[error("{}", not_solved_message(.problem, .status, .stage.as_deref(), .diagnosis.as_deref()))]
    NotSolved {
        /// `"Theorem 1"`, `"Theorem 2"` or `"H∞ state feedback"`.
        problem: String,
        /// The solver status.
        status: String,
        /// Where the design stopped when it did not reach the end of the SDP solve: the
        /// message of lmi-dsl's [`ErrorKind::TimeLimit`] error, which names the stage and
        /// the constraint (e.g. "constraint 'cost bound\[2\]', block (1, 1): the time
        /// limit passed while assembling a block matrix …"); `None` when the solve ran and
        /// ended with `status`.
        stage: Option<String>,
        /// Why the solve failed, when the model can tell: that its strict LMIs have no
        /// strictly feasible point ([`no_interior_diagnosis`]); `None` otherwise.
        diagnosis: Option<String>,
    },
    /// A model error (state-space form, polytope evaluation).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A Riccati solve (LQR/LQE reference designs) failed.
    #[error(transparent)]
    Riccati(#[from] crate::riccati::RiccatiError),
    /// An eigenvalue computation failed.
    #[error("eigenvalue computation of {0} did not converge")]
    Eigenvalues(String),
    /// A closed-loop analysis (Lyapunov cost) failed.
    #[error(transparent)]
    Analysis(#[from] crate::analysis::AnalysisError),
}

/// The message of [`DesignError::NotSolved`].
fn not_solved_message(
    problem: &str,
    status: &str,
    stage: Option<&str>,
    diagnosis: Option<&str>,
) -> String {
    let head = match stage {
        None => format!("the SDP solve of {problem} ended with status {status}"),
        Some(stage) => {
            format!("{problem} ended with status {status} before its SDP solve: {stage}")
        }
    };
    match diagnosis {
        None => head,
        Some(d) => format!("{head}; {d}"),
    }
}

/// The largest relative margin of a failed design's strict LMIs below which
/// [`no_interior_diagnosis`] says they have no strictly feasible point: a hundred times the
/// solver's default tolerance (1e-8), far below any margin a design could use.
pub const NO_INTERIOR_MARGIN: f64 = 1e-6;

/// Why a solve of `model` that ended with `status` (not `optimal` or `reduced_accuracy`)
/// failed, when its LMIs say so (used by Theorems 1 and 2 and the H∞ design): the feasibility
/// problem of the same LMIs (lmi-dsl's [`Model::largest_strict_margin`]: the largest
/// relative margin `t` with `D F D ⪰ tI` for each strict LMI `F ≻ 0`, every scalar unknown
/// within its box) is solved, and a margin of at
/// most [`NO_INTERIOR_MARGIN`] means that the LMIs hold only on the boundary of their
/// feasible set, if at all. Such a problem has no interior: the dual's optimal set is
/// unbounded and interior-point methods stall on it (measured 2026-12-21 on Theorem 2 of a
/// 3-dof plant measured in its velocities: ours `numerical_error`, CSDP "Partial Success",
/// SDPA `pdOPT` with a primal residual stuck at 5.5e-10; the largest margin is 2.3e-9).
/// `None` when the status is `time_limit` (no time is left), when the feasibility problem is
/// not solved, or when the margin is larger (the failure is then the solver's, or the
/// objective's).
pub fn no_interior_diagnosis(model: &Model, status: sdp_core::Status) -> Option<String> {
    if status == sdp_core::Status::TimeLimit {
        return None;
    }
    // (On a copy: `Theorem1` keeps its model for re-solves.)
    let t = model.largest_strict_margin().ok()??;
    (t <= NO_INTERIOR_MARGIN).then(|| {
        format!(
            "its strict LMIs have no strictly feasible point: the largest relative margin \
             they hold with is {t:.1e} (`D F D ⪰ tI`, every unknown within the feasibility \
             box; up to {NO_INTERIOR_MARGIN:e} counts as none), so the theorem gives no \
             design for these data"
        )
    })
}

impl From<LmiError> for DesignError {
    /// [`DesignError::Lmi`], except that a deadline that passed while an LMI model was
    /// built or lowered ([`ErrorKind::TimeLimit`]) is [`DesignError::NotSolved`] with status
    /// `time_limit`, the outcome of a solve that reached it (the designs name their problem
    /// with [`DesignError::from_lmi`]).
    fn from(e: LmiError) -> Self {
        DesignError::from_lmi("the LMI model", e)
    }
}

impl DesignError {
    /// An error of the LMI model of `problem` (`"Theorem 1"`): [`DesignError::NotSolved`]
    /// with status `time_limit` and the stage for a deadline that passed while the model
    /// was built or lowered ([`ErrorKind::TimeLimit`]), so that it ends a design as a solve
    /// that reached the deadline does; [`DesignError::Lmi`] otherwise.
    pub fn from_lmi(problem: &str, e: LmiError) -> Self {
        if e.kind() == ErrorKind::TimeLimit {
            DesignError::NotSolved {
                problem: problem.into(),
                status: sdp_core::Status::TimeLimit.to_string(),
                stage: Some(e.to_string()),
                diagnosis: None,
            }
        } else {
            DesignError::Lmi(e)
        }
    }
}

/// Options of the Theorem 1 and Theorem 2 solves.
#[derive(Debug, Clone)]
pub struct LmiOptions {
    /// Margin `ε` of the strict LMIs (`F ≺ 0` is solved as `F ⪯ −εI`). `None` keeps the
    /// DSL default ([`lmi_dsl::DEFAULT_STRICT_MARGIN`], `1e-6`). The default here is
    /// `Some(0.0)`: an absolute margin `εI` is not invariant under the congruences that make
    /// the problem well scaled (the MIP's `E` holds 3.5e-7, so `sm{A P Eᵀ}` has entries near
    /// 1e-13 at the optimum and `ε = 1e-6` or even `1e-9` makes Theorem 1 infeasible). The
    /// optimum of a strict LMI problem is an infimum anyway; strictness is checked afterwards
    /// on the closed-loop eigenvalues.
    pub strict_margin: Option<f64>,
    /// Settings of the SDP solver (`None`: the defaults of `sdp-core`).
    pub settings: Option<sdp_core::Settings>,
    /// When the whole design must end (`None`: no deadline). It is each LMI model's deadline
    /// ([`Model::set_deadline`]): the evaluation and lowering of the LMIs stop when it passes,
    /// and each SDP solve gets the time left as its limit (or its own `settings` limit if
    /// shorter). A design that reaches it, in a solve or before, ends with
    /// [`DesignError::NotSolved`] and status `time_limit`.
    pub deadline: Option<Instant>,
}

impl Default for LmiOptions {
    fn default() -> Self {
        Self {
            strict_margin: Some(0.0),
            settings: None,
            deadline: None,
        }
    }
}

impl LmiOptions {
    /// The solver settings for a solve that starts now: `settings` with its time limit
    /// shortened to what is left before `deadline`.
    ///
    /// # Errors
    /// [`DesignError::NotSolved`] for `problem`, status `time_limit`, when the deadline has
    /// passed.
    pub fn settings_now(&self, problem: &str) -> Result<Option<sdp_core::Settings>, DesignError> {
        let Some(deadline) = self.deadline else {
            return Ok(self.settings.clone());
        };
        let left = deadline
            .checked_duration_since(Instant::now())
            .map_or(0.0, |d| d.as_secs_f64());
        if left <= 0.0 {
            return Err(DesignError::NotSolved {
                problem: problem.into(),
                status: sdp_core::Status::TimeLimit.to_string(),
                stage: None,
                diagnosis: None,
            });
        }
        let base = self.settings.clone().unwrap_or_default();
        let limit = base.time_limit.map_or(left, |t| t.min(left));
        Ok(Some(sdp_core::Settings {
            time_limit: Some(limit),
            ..base
        }))
    }
}

/// The result of Theorem 1.
#[derive(Debug, Clone)]
pub struct Theorem1Solution {
    /// `K = Y P⁻¹` (m×n), `u = K x`.
    pub k: Mat<f64>,
    /// `P` (n×n).
    pub p: Mat<f64>,
    /// `Y` (m×n).
    pub y: Mat<f64>,
    /// `Γ` (p×p).
    pub gamma: Mat<f64>,
    /// `tr Γ`, the guaranteed-cost bound of Lemma 1.
    pub trace_gamma: f64,
    /// The SDP solver status.
    pub status: sdp_core::Status,
    /// Wall time of the SDP solve (lowering excluded after the first solve).
    pub solve_time: Duration,
    /// The full LMI solution with its per-constraint residual report.
    pub lmi: LmiSolution,
}

/// A lowered Theorem 1 model that can be re-solved for other input weights `R`.
#[derive(Debug, Clone)]
pub struct Theorem1 {
    model: Model,
    /// The design's deadline ([`LmiOptions::deadline`]), applied at each solve.
    options: LmiOptions,
    p: Var,
    y: Var,
    gamma: Var,
    r_f: Param,
    m: usize,
}

/// `X = X_F X_Fᵀ`: the lower Cholesky factor of a symmetric positive definite weight, or a
/// symmetric square root `V diag(√λ) Vᵀ` when it is only semidefinite.
///
/// # Errors
/// [`DesignError::Weight`] when `X` is not symmetric positive semidefinite, [`DesignError::Shape`]
/// when it is not square.
pub fn weight_factor(name: &str, x: MatRef<'_, f64>) -> Result<Mat<f64>, DesignError> {
    let n = x.nrows();
    if x.ncols() != n {
        return Err(DesignError::Shape {
            matrix: name.into(),
            expected: "square".into(),
            rows: n,
            cols: x.ncols(),
        });
    }
    let bad = |min_eigenvalue: f64| DesignError::Weight {
        matrix: name.into(),
        min_eigenvalue,
    };
    if !la::all_finite(x) || la::asymmetry(x) > 1e-12 {
        return Err(bad(f64::NAN));
    }
    if let Ok(llt) = x.llt(Side::Lower) {
        let l = llt.L().to_owned();
        if la::all_finite(l.as_ref()) {
            return Ok(l);
        }
    }
    let s = la::sym(x);
    let evd = s
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| bad(f64::NAN))?;
    let (u, d) = (evd.U(), evd.S());
    let scale = (0..n)
        .map(|i| d[i].abs())
        .fold(0.0f64, f64::max)
        .max(1e-300);
    let mut out = Mat::zeros(n, n);
    for k in 0..n {
        let lam = d[k];
        if lam < -1e-12 * scale {
            return Err(bad(lam));
        }
        let sq = lam.max(0.0).sqrt();
        for j in 0..n {
            for i in 0..n {
                out[(i, j)] += u[(i, k)] * sq * u[(j, k)];
            }
        }
    }
    Ok(out)
}

pub(crate) fn check_vertices(
    vertices: &[Descriptor],
) -> Result<(usize, usize, usize), DesignError> {
    let first = vertices.first().ok_or(DesignError::NoVertices)?;
    let dims = first.dims();
    for (i, v) in vertices.iter().enumerate() {
        if v.dims() != dims {
            return Err(DesignError::Shape {
                matrix: format!("vertex {} (n, m, p)", i + 1),
                expected: format!("{dims:?} like vertex 1"),
                rows: v.n(),
                cols: v.inputs(),
            });
        }
    }
    Ok(dims)
}

pub(crate) fn expect_square(name: &str, x: MatRef<'_, f64>, n: usize) -> Result<(), DesignError> {
    if x.nrows() != n || x.ncols() != n {
        return Err(DesignError::Shape {
            matrix: name.into(),
            expected: format!("{n}×{n}"),
            rows: x.nrows(),
            cols: x.ncols(),
        });
    }
    Ok(())
}

/// `Y P⁻¹` for a symmetric positive definite `P` (solved, not inverted).
pub(crate) fn right_divide(
    y: &Mat<f64>,
    p: &Mat<f64>,
    name: &str,
    what: &str,
) -> Result<Mat<f64>, DesignError> {
    // Y P⁻¹ = (P⁻¹ Yᵀ)ᵀ since P = Pᵀ.
    let yt = y.transpose().to_owned();
    let x = la::solve_spd(la::sym(p.as_ref()).as_ref(), yt.as_ref())
        .or_else(|| la::solve_checked(p.as_ref(), yt.as_ref()))
        .ok_or_else(|| DesignError::Singular {
            matrix: name.into(),
            what: what.into(),
        })?;
    Ok(x.transpose().to_owned())
}

impl Theorem1 {
    /// Builds (and checks) the Theorem 1 LMIs for the vertex set and the weights
    /// `Q = Q_F Q_Fᵀ` (n×n), `R = R_F R_Fᵀ` (m×m).
    ///
    /// # Errors
    /// Empty or inconsistent vertex set, weights of the wrong size or not positive
    /// (semi)definite, or an error of the LMI model.
    pub fn new(
        vertices: &[Descriptor],
        q: MatRef<'_, f64>,
        r: MatRef<'_, f64>,
        options: &LmiOptions,
    ) -> Result<Self, DesignError> {
        let (n, m, p) = check_vertices(vertices)?;
        expect_square("Q", q, n)?;
        expect_square("R", r, m)?;
        let q_f = weight_factor("Q", q)?;
        let r_f_val = weight_factor("R", r)?;

        let mut model = Model::new();
        if let Some(eps) = options.strict_margin {
            model.set_strict_margin(eps)?;
        }
        if let Some(s) = &options.settings {
            model.set_settings(s.clone());
        }
        model.set_deadline(options.deadline);
        let lmi_err = |e| DesignError::from_lmi("Theorem 1", e);
        let pv = model.sym("P", n);
        let y = model.full("Y", m, n);
        let gamma = model.sym("Γ", p);
        let r_f = model.param("R_F", r_f_val);
        let q_f = &q_f;
        model.add("P ≻ 0", lmi! { pv >= 0 }).map_err(lmi_err)?;
        model
            .add_for_each("cost bound", vertices, |v| {
                let (e, bw) = (v.e().to_owned(), v.bw().to_owned());
                lmi! { [ gamma, bw.t() ; &bw, &e * pv * e.t() ] >= 0 }
            })
            .map_err(lmi_err)?;
        model
            .add_for_each("guaranteed cost", vertices, |v| {
                let (e, a, bu) = (v.e().to_owned(), v.a().to_owned(), v.bu().to_owned());
                lmi! {
                    [ sm(&a * pv * e.t() + &bu * y * e.t()), &e * pv * q_f, &e * y.t() * r_f ;
                      *,                                       -I,             0 ;
                      *,                                       *,              -I ] < 0
                }
            })
            .map_err(lmi_err)?;
        model.minimize(tr(gamma)).map_err(lmi_err)?;
        Ok(Self {
            model,
            options: options.clone(),
            p: pv,
            y,
            gamma,
            r_f,
            m,
        })
    }

    /// Changes the input weight `R` (m×m); the next [`Theorem1::solve`] updates the lowered SDP
    /// instead of lowering it again.
    ///
    /// # Errors
    /// Wrong size or not positive (semi)definite, or a model error.
    pub fn set_r(&mut self, r: MatRef<'_, f64>) -> Result<(), DesignError> {
        expect_square("R", r, self.m)?;
        let r_f = weight_factor("R", r)?;
        self.model
            .set_param(self.r_f, r_f)
            .map_err(|e| DesignError::from_lmi("Theorem 1", e))?;
        Ok(())
    }

    /// The underlying LMI model (for export with [`Model::problem`]).
    pub fn model_mut(&mut self) -> &mut Model {
        &mut self.model
    }

    /// Solves: minimises `tr Γ` and returns `K = Y P⁻¹`.
    ///
    /// # Errors
    /// [`DesignError::NotSolved`] if the SDP status is neither optimal nor reduced accuracy,
    /// [`DesignError::Singular`] if `P` is singular, or a model error.
    pub fn solve(&mut self) -> Result<Theorem1Solution, DesignError> {
        if self.options.deadline.is_some() {
            if let Some(s) = self.options.settings_now("Theorem 1")? {
                self.model.set_settings(s);
            }
        }
        let t0 = Instant::now();
        let sol = self
            .model
            .solve()
            .map_err(|e| DesignError::from_lmi("Theorem 1", e))?;
        let solve_time = t0.elapsed();
        if !matches!(
            sol.status,
            sdp_core::Status::Optimal | sdp_core::Status::ReducedAccuracy
        ) {
            return Err(DesignError::NotSolved {
                problem: "Theorem 1".into(),
                status: sol.status.to_string(),
                stage: None,
                diagnosis: no_interior_diagnosis(&self.model, sol.status),
            });
        }
        let p = sol.value(self.p)?.clone();
        let y = sol.value(self.y)?.clone();
        let gamma = sol.value(self.gamma)?.clone();
        let k = right_divide(&y, &p, "P", "K = Y P⁻¹")?;
        let trace_gamma = (0..gamma.nrows()).map(|i| gamma[(i, i)]).sum();
        Ok(Theorem1Solution {
            k,
            p,
            y,
            gamma,
            trace_gamma,
            status: sol.status,
            solve_time,
            lmi: sol,
        })
    }
}

/// Theorem 1 in one call: builds the model for `(vertices, Q, R)` and solves it.
///
/// # Errors
/// See [`Theorem1::new`] and [`Theorem1::solve`].
pub fn theorem1(
    vertices: &[Descriptor],
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    options: &LmiOptions,
) -> Result<Theorem1Solution, DesignError> {
    Theorem1::new(vertices, q, r, options)?.solve()
}
