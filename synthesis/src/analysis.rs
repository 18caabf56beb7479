//! Closed-loop analysis (spec §2, §3, §8): eigenvalues of the observer-based closed loop at
//! any parameter value, robust-stability verdicts over the vertices and over a grid of the
//! parameter box, and guaranteed-cost evaluations by Lyapunov equations.
//!
//! # The observer-based closed loop
//! Controller `Ê x̂' = Â x̂ + B̂u u + Ê L (ŷ − y)`, `ŷ = C x̂`, `y = C x`, `u = K x̂`; with
//! `e = x − x̂` and `x̄ = [e; x]` the loop with the plant `(E, A, Bu, Bw)` is
//! `Ē x̄' = (Ã + Ē L̃ C̃) x̄ + B̃w w`:
//!
//! ```text
//! Ē  = [Ê, E − Ê; 0, E]
//! Ã  = [Â + (B̂u − Bu) K,  A − Â + (Bu − B̂u) K;  −Bu K,  A + Bu K]
//! B̃w = [Bw; Bw],   L̃ = [L; 0],   C̃ = [C, 0],   Ē L̃ C̃ = [Ê L C, 0; 0, 0]
//! ```
//!
//! so the state matrix is `Ē⁻¹Ã + L̃C̃`. Theorem 2's dual-system matrix is `G = (Ē⁻¹Ã)ᵀ`
//! ([`ClosedLoop::observer_free_matrix`]).
//!
//! Note (spec §8): the vertex LMIs are not affine in the parameters (E and A both vary), so
//! stability at the vertices is not a proof for interior points; [`robust_stability`] therefore
//! also checks a grid and reports both verdicts.

use faer::{c64, Mat, MatRef};
use thiserror::Error;

use crate::error::{NonFiniteError, ShapeError};
use crate::la;
use crate::lyapunov::{self, LyapunovError};
use crate::model::{Descriptor, ModelError, ParameterValues, Polytope};

/// Errors of the analysis functions.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AnalysisError {
    /// An argument has the wrong shape.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// An argument contains NaN or ±∞.
    #[error(transparent)]
    NonFinite(#[from] NonFiniteError),
    /// Model errors (singular E, builder failures, grid requests).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// `Ē` (or `E`) is singular.
    #[error("{matrix} ({n}×{n}) is singular (σ_min/σ_max = {rcond:.3e})")]
    Singular {
        /// Name of the matrix.
        matrix: String,
        /// Order.
        n: usize,
        /// Reciprocal condition number.
        rcond: f64,
    },
    /// An eigenvalue computation did not converge.
    #[error("eigenvalue computation of {0} did not converge")]
    Eigenvalues(String),
    /// The closed loop is unstable, so the cost is infinite.
    #[error(
        "the closed loop is not Hurwitz (spectral abscissa {abscissa:.6e}); the cost is infinite"
    )]
    Unstable {
        /// Largest real part of the closed-loop eigenvalues.
        abscissa: f64,
    },
    /// The Lyapunov equation failed.
    #[error(transparent)]
    Lyapunov(#[from] LyapunovError),
}

/// An observer-based output-feedback controller `(K, L, Ê, Â, B̂u, C)` (Algorithm 1, step 4),
/// gains in the paper's convention (`u = K x̂`, correction `Ê L (ŷ − y)`).
#[derive(Debug, Clone, PartialEq)]
pub struct ObserverController {
    k: Mat<f64>,
    l: Mat<f64>,
    e_hat: Mat<f64>,
    a_hat: Mat<f64>,
    bu_hat: Mat<f64>,
    c: Mat<f64>,
}

impl ObserverController {
    /// Validates and builds the controller: `Ê, Â` n×n, `B̂u` n×m, `C` q×n, `K` m×n, `L` n×q.
    /// The nominal `B̂w` of `nominal` is not used.
    ///
    /// # Errors
    /// Shape / non-finite errors naming the matrix.
    pub fn new(
        k: MatRef<'_, f64>,
        l: MatRef<'_, f64>,
        nominal: &Descriptor,
        c: MatRef<'_, f64>,
    ) -> Result<Self, AnalysisError> {
        let (n, m, _) = nominal.dims();
        let q = c.nrows();
        la::expect_shape("C", c, q, n, "q×n with n = nominal states")?;
        la::expect_shape("K", k, m, n, "m×n (inputs × states of the nominal model)")?;
        la::expect_shape("L", l, n, q, "n×q (states × outputs)")?;
        for (name, x) in [("K", k), ("L", l), ("C", c)] {
            la::expect_finite(name, x)?;
        }
        Ok(Self {
            k: k.to_owned(),
            l: l.to_owned(),
            e_hat: nominal.e().to_owned(),
            a_hat: nominal.a().to_owned(),
            bu_hat: nominal.bu().to_owned(),
            c: c.to_owned(),
        })
    }

    /// State-feedback gain `K` (m×n).
    pub fn k(&self) -> MatRef<'_, f64> {
        self.k.as_ref()
    }
    /// Observer gain `L` (n×q).
    pub fn l(&self) -> MatRef<'_, f64> {
        self.l.as_ref()
    }
    /// Output matrix `C` (q×n).
    pub fn c(&self) -> MatRef<'_, f64> {
        self.c.as_ref()
    }
    /// Nominal `Ê`.
    pub fn e_hat(&self) -> MatRef<'_, f64> {
        self.e_hat.as_ref()
    }
    /// Nominal `Â`.
    pub fn a_hat(&self) -> MatRef<'_, f64> {
        self.a_hat.as_ref()
    }
    /// Nominal `B̂u`.
    pub fn bu_hat(&self) -> MatRef<'_, f64> {
        self.bu_hat.as_ref()
    }
}

/// The closed loop `Ē x̄' = (Ã + Ē L̃ C̃) x̄ + B̃w w` at one plant model.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    /// `Ē = [Ê, E − Ê; 0, E]` (2n×2n).
    pub e_bar: Mat<f64>,
    /// `Ã` (2n×2n), without the observer term.
    pub a_tilde: Mat<f64>,
    /// `Ē L̃ C̃ = [Ê L C, 0; 0, 0]` (2n×2n).
    pub observer_term: Mat<f64>,
    /// `B̃w = [Bw; Bw]` (2n×p).
    pub bw_tilde: Mat<f64>,
}

impl ClosedLoop {
    /// `Ē⁻¹Ã` (observer term excluded); Theorem 2 uses `G_i = (Ē_i⁻¹Ã_i)ᵀ`.
    ///
    /// # Errors
    /// [`AnalysisError::Singular`] when `Ē` is singular.
    pub fn observer_free_matrix(&self) -> Result<Mat<f64>, AnalysisError> {
        solve_named("Ē", self.e_bar.as_ref(), self.a_tilde.as_ref())
    }

    /// The closed-loop state matrix `Ē⁻¹(Ã + Ē L̃ C̃) = Ē⁻¹Ã + L̃C̃`.
    ///
    /// # Errors
    /// [`AnalysisError::Singular`] when `Ē` is singular.
    pub fn state_matrix(&self) -> Result<Mat<f64>, AnalysisError> {
        let m = &self.a_tilde + &self.observer_term;
        solve_named("Ē", self.e_bar.as_ref(), m.as_ref())
    }

    /// `Ē⁻¹B̃w`.
    ///
    /// # Errors
    /// [`AnalysisError::Singular`].
    pub fn noise_matrix(&self) -> Result<Mat<f64>, AnalysisError> {
        solve_named("Ē", self.e_bar.as_ref(), self.bw_tilde.as_ref())
    }

    /// Eigenvalues of [`ClosedLoop::state_matrix`].
    ///
    /// # Errors
    /// Singular `Ē`, eigen-solver failure.
    pub fn eigenvalues(&self) -> Result<Vec<c64>, AnalysisError> {
        let m = self.state_matrix()?;
        la::eigenvalues(m.as_ref()).ok_or_else(|| AnalysisError::Eigenvalues("Ē⁻¹(Ã + ĒL̃C̃)".into()))
    }
}

fn solve_named(
    name: &str,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
) -> Result<Mat<f64>, AnalysisError> {
    la::solve_checked(a, b).ok_or_else(|| AnalysisError::Singular {
        matrix: name.into(),
        n: a.nrows(),
        rcond: la::rcond(a),
    })
}

/// Forms `Ē, Ã, Ē L̃ C̃, B̃w` for the controller acting on the plant `(E, A, Bu, Bw)`.
///
/// # Errors
/// [`AnalysisError::Shape`] when the plant's `(n, m)` differ from the controller's.
pub fn closed_loop(
    ctrl: &ObserverController,
    plant: &Descriptor,
) -> Result<ClosedLoop, AnalysisError> {
    let n = ctrl.a_hat.nrows();
    let m = ctrl.bu_hat.ncols();
    la::expect_shape("E", plant.e(), n, n, "n×n like the controller's Ê")?;
    la::expect_shape("Bu", plant.bu(), n, m, "n×m like the controller's B̂u")?;
    let (e, a, bu, bw) = (plant.e(), plant.a(), plant.bu(), plant.bw());
    let k = ctrl.k.as_ref();
    let zero = Mat::<f64>::zeros(n, n);
    let e_minus = e - &ctrl.e_hat;
    let e_bar = la::block2(ctrl.e_hat.as_ref(), e_minus.as_ref(), zero.as_ref(), e);
    let dbu = &ctrl.bu_hat - bu; // B̂u − Bu
    let a11 = &ctrl.a_hat + &dbu * k;
    let a12 = a - &ctrl.a_hat - &dbu * k;
    let a21 = -(bu * k);
    let a22 = a + bu * k;
    let a_tilde = la::block2(a11.as_ref(), a12.as_ref(), a21.as_ref(), a22.as_ref());
    let elc = &ctrl.e_hat * &ctrl.l * &ctrl.c;
    let observer_term = la::block2(elc.as_ref(), zero.as_ref(), zero.as_ref(), zero.as_ref());
    let bw_tilde = la::vstack(bw, bw);
    Ok(ClosedLoop {
        e_bar,
        a_tilde,
        observer_term,
        bw_tilde,
    })
}

/// Spectrum summary of one closed loop.
#[derive(Debug, Clone)]
pub struct Spectrum {
    /// Eigenvalues.
    pub eigenvalues: Vec<c64>,
    /// Spectral abscissa `max Re λ`.
    pub max_real_part: f64,
}

impl Spectrum {
    fn from_eigs(eigenvalues: Vec<c64>) -> Self {
        let max_real_part = la::max_real_part(&eigenvalues);
        Self {
            eigenvalues,
            max_real_part,
        }
    }
    /// `max Re λ < 0`.
    pub fn is_stable(&self) -> bool {
        self.max_real_part < 0.0
    }
}

/// Eigenvalues of the observer-based closed loop at one plant model.
///
/// # Errors
/// As [`closed_loop`] and [`ClosedLoop::eigenvalues`].
pub fn observer_loop_spectrum(
    ctrl: &ObserverController,
    plant: &Descriptor,
) -> Result<Spectrum, AnalysisError> {
    Ok(Spectrum::from_eigs(
        closed_loop(ctrl, plant)?.eigenvalues()?,
    ))
}

/// Eigenvalues of the state-feedback loop `E⁻¹(A + Bu K)` (paper convention `u = K x`).
///
/// # Errors
/// Shapes (`K` m×n), singular `E`, eigen-solver failure.
pub fn state_feedback_spectrum(
    plant: &Descriptor,
    k: MatRef<'_, f64>,
) -> Result<Spectrum, AnalysisError> {
    let lam = state_feedback_matrix(plant, k)?;
    let eigs = la::eigenvalues(lam.as_ref())
        .ok_or_else(|| AnalysisError::Eigenvalues("E⁻¹(A + Bu K)".into()))?;
    Ok(Spectrum::from_eigs(eigs))
}

/// `Λ = E⁻¹(A + Bu K)`.
fn state_feedback_matrix(
    plant: &Descriptor,
    k: MatRef<'_, f64>,
) -> Result<Mat<f64>, AnalysisError> {
    let (n, m, _) = plant.dims();
    la::expect_shape("K", k, m, n, "m×n (inputs × states)")?;
    la::expect_finite("K", k)?;
    let acl = plant.a() + plant.bu() * k;
    solve_named("E", plant.e(), acl.as_ref())
}

/// A spectrum at one parameter point.
#[derive(Debug, Clone)]
pub struct PointSpectrum {
    /// Parameter values.
    pub values: ParameterValues,
    /// Closed-loop spectrum there.
    pub spectrum: Spectrum,
}

/// Robust-stability verdict over the vertices and over a grid of the parameter box.
#[derive(Debug, Clone)]
pub struct RobustStabilityReport {
    /// One entry per vertex.
    pub vertices: Vec<PointSpectrum>,
    /// One entry per grid point (includes the vertices).
    pub grid: Vec<PointSpectrum>,
    /// Every vertex closed loop is Hurwitz.
    pub stable_at_vertices: bool,
    /// Every grid closed loop is Hurwitz.
    pub stable_on_grid: bool,
    /// Largest spectral abscissa over the vertices.
    pub worst_vertex_abscissa: f64,
    /// Largest spectral abscissa over the grid.
    pub worst_grid_abscissa: f64,
    /// Grid points per coordinate used.
    pub points_per_coordinate: usize,
    /// Whether the grid varied every uncertain parameter independently (`true`) or the groups
    /// together (`false`).
    pub independent_grid: bool,
}

/// Which loop [`robust_stability`] analyses.
#[derive(Debug, Clone, Copy)]
pub enum Loop<'a> {
    /// State feedback `u = K x`.
    StateFeedback(MatRef<'a, f64>),
    /// The observer-based controller.
    Observer(&'a ObserverController),
}

fn spectrum_of(lp: Loop<'_>, plant: &Descriptor) -> Result<Spectrum, AnalysisError> {
    match lp {
        Loop::StateFeedback(k) => state_feedback_spectrum(plant, k),
        Loop::Observer(c) => observer_loop_spectrum(c, plant),
    }
}

/// Robust stability of a loop over the polytope's vertices and a grid with
/// `points_per_coordinate` points per group (`independent = false`, see
/// [`crate::model::ParameterSpace::grid`]) or per uncertain parameter (`independent = true`,
/// [`crate::model::ParameterSpace::grid_independent`]).
///
/// # Errors
/// Grid/builder errors, shape mismatches, singular matrices.
pub fn robust_stability(
    lp: Loop<'_>,
    polytope: &Polytope,
    points_per_coordinate: usize,
    independent: bool,
) -> Result<RobustStabilityReport, AnalysisError> {
    let vertices = polytope
        .vertices()
        .iter()
        .zip(polytope.vertex_values())
        .map(|(d, v)| {
            Ok(PointSpectrum {
                values: v.clone(),
                spectrum: spectrum_of(lp, d)?,
            })
        })
        .collect::<Result<Vec<_>, AnalysisError>>()?;
    let pts = if independent {
        polytope.grid_independent(points_per_coordinate)?
    } else {
        polytope.grid(points_per_coordinate)?
    };
    let grid = pts
        .into_iter()
        .map(|(v, d)| {
            Ok(PointSpectrum {
                values: v,
                spectrum: spectrum_of(lp, &d)?,
            })
        })
        .collect::<Result<Vec<_>, AnalysisError>>()?;
    let worst = |s: &[PointSpectrum]| {
        s.iter()
            .map(|p| p.spectrum.max_real_part)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let worst_vertex_abscissa = worst(&vertices);
    let worst_grid_abscissa = worst(&grid);
    Ok(RobustStabilityReport {
        stable_at_vertices: vertices.iter().all(|p| p.spectrum.is_stable()),
        stable_on_grid: grid.iter().all(|p| p.spectrum.is_stable()),
        vertices,
        grid,
        worst_vertex_abscissa,
        worst_grid_abscissa,
        points_per_coordinate,
        independent_grid: independent,
    })
}

/// Lemma 1's cost `J = tr(Ωᵀ Ψ Ω W)` of `ẋ = Λ x + Ω w` with `Ψ` solving
/// `Λᵀ Ψ + Ψ Λ + Θ = 0` (`W = I` when `None`; with `W ≠ I` this is the exact
/// `lim E[xᵀ Θ x]`, bounded in the article by `‖W‖ tr(ΩᵀΨΩ)`).
///
/// # Errors
/// Shapes, [`AnalysisError::Unstable`] if `Λ` is not Hurwitz, Lyapunov failures.
pub fn lyapunov_cost(
    lambda: MatRef<'_, f64>,
    omega: MatRef<'_, f64>,
    theta: MatRef<'_, f64>,
    w: Option<MatRef<'_, f64>>,
) -> Result<f64, AnalysisError> {
    let n = la::expect_square("Λ", lambda)?;
    let p = omega.ncols();
    la::expect_shape("Ω", omega, n, p, "n×p with n from Λ")?;
    la::expect_shape("Θ", theta, n, n, "n×n with n from Λ")?;
    if let Some(w) = w {
        la::expect_shape("W", w, p, p, "p×p with p = columns of Ω")?;
        la::expect_finite("W", w)?;
    }
    la::expect_finite("Λ", lambda)?;
    la::expect_finite("Ω", omega)?;
    la::expect_finite("Θ", theta)?;
    let eigs = la::eigenvalues(lambda).ok_or_else(|| AnalysisError::Eigenvalues("Λ".into()))?;
    let abscissa = la::max_real_part(&eigs);
    if abscissa.is_nan() || abscissa >= 0.0 {
        return Err(AnalysisError::Unstable { abscissa });
    }
    let psi = lyapunov::solve_lyapunov(lambda, theta)?;
    let m = omega.transpose() * &psi * omega;
    let m = match w {
        Some(w) => m * w,
        None => m,
    };
    Ok((0..p).map(|i| m[(i, i)]).sum())
}

/// State-feedback cost at one plant: `Λ = E⁻¹(A + Bu K)`, `Ω = E⁻¹Bw`, `Θ = Q + Kᵀ R K`,
/// `J = tr(Ωᵀ Ψ Ω W)` ([`lyapunov_cost`]).
///
/// # Errors
/// Shapes (`K` m×n, `Q` n×n, `R` m×m), singular `E`, unstable loop.
pub fn state_feedback_cost(
    plant: &Descriptor,
    k: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    w: Option<MatRef<'_, f64>>,
) -> Result<f64, AnalysisError> {
    let (n, m, _) = plant.dims();
    la::expect_shape("Q", q, n, n, "n×n (states)")?;
    la::expect_shape("R", r, m, m, "m×m (inputs)")?;
    let lam = state_feedback_matrix(plant, k)?;
    let omega = solve_named("E", plant.e(), plant.bw())?;
    let theta = q + k.transpose() * r * k;
    lyapunov_cost(lam.as_ref(), omega.as_ref(), theta.as_ref(), w)
}

/// Observer-based closed-loop cost at one plant: `lim E[xᵀQx + uᵀRu]` with `u = K x̂ =
/// K (x − e)`, i.e. Lemma 1 on `x̄ = [e; x]` with `Λ = Ē⁻¹(Ã + ĒL̃C̃)`, `Ω = Ē⁻¹B̃w` and
/// `Θ = [KᵀRK, −KᵀRK; −KᵀRK, Q + KᵀRK]`. (Measurement noise is not included.)
///
/// # Errors
/// Shapes, singular `Ē`, unstable loop.
pub fn observer_loop_cost(
    ctrl: &ObserverController,
    plant: &Descriptor,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    w: Option<MatRef<'_, f64>>,
) -> Result<f64, AnalysisError> {
    let (n, m, _) = plant.dims();
    la::expect_shape("Q", q, n, n, "n×n (states)")?;
    la::expect_shape("R", r, m, m, "m×m (inputs)")?;
    let cl = closed_loop(ctrl, plant)?;
    let lam = cl.state_matrix()?;
    let omega = cl.noise_matrix()?;
    let krk = ctrl.k.transpose() * r * &ctrl.k;
    let neg = -&krk;
    let q22 = q + &krk;
    let theta = la::block2(krk.as_ref(), neg.as_ref(), neg.as_ref(), q22.as_ref());
    lyapunov_cost(lam.as_ref(), omega.as_ref(), theta.as_ref(), w)
}

/// State-feedback cost at every vertex of the polytope (same order as its vertices).
///
/// # Errors
/// As [`state_feedback_cost`].
pub fn vertex_costs(
    polytope: &Polytope,
    k: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<Vec<f64>, AnalysisError> {
    polytope
        .vertices()
        .iter()
        .map(|d| state_feedback_cost(d, k, q, r, None))
        .collect()
}
