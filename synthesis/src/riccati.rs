//! Continuous-time algebraic Riccati equation (CARE), general form with cross term and
//! descriptor matrix (the form of MATLAB's `care` / `icare`):
//!
//! ```text
//! Aᵀ X E + Eᵀ X A − (Eᵀ X B + S) R⁻¹ (Bᵀ X E + Sᵀ) + Q = 0,
//! G = R⁻¹ (Bᵀ X E + Sᵀ),   closed loop  E ẋ = (A − B G) x.
//! ```
//!
//! `A, E, Q` are n×n, `B, S` n×m, `R` m×m with `Q = Qᵀ`, `R = Rᵀ ≻ 0`, `E` nonsingular.
//! The stabilising solution (all generalised eigenvalues of `(A − B G, E)` in the open left
//! half-plane) is returned.
//!
//! # Method
//! 1. `E` is removed: with `Ā = E⁻¹A`, `B̄ = E⁻¹B`, `Y = Eᵀ X E` the equation becomes
//!    `Āᵀ Y + Y Ā − (Y B̄ + S) R⁻¹ (B̄ᵀ Y + Sᵀ) + Q = 0`, and `X = E⁻ᵀ Y E⁻¹`.
//! 2. The cross term is removed: `Ã = Ā − B̄ R⁻¹ Sᵀ`, `Q̃ = Q − S R⁻¹ Sᵀ`.
//! 3. The Hamiltonian `H = [Ã, −B̄R⁻¹B̄ᵀ; −Q̃, −Ãᵀ]` is checked for eigenvalues on the
//!    imaginary axis (faer's general eigenvalue solver).
//! 4. `sign(H)` by the Newton iteration `Z ← (cZ + (cZ)⁻¹)/2` with determinant scaling
//!    `c = |det Z|^{−1/2n}` (faer LU); the stable invariant subspace `[I; Y]` is the null space of
//!    `sign(H) + I`, so `Y` solves the overdetermined system `[W₁₂; W₂₂ + I] Y = −[W₁₁ + I; W₂₁]`
//!    (faer QR least squares).
//! 5. Newton–Kleinman defect correction: `(Ã − B̄R⁻¹B̄ᵀY)ᵀ Δ + Δ (…) + Res(Y) = 0`,
//!    `Y ← Y + Δ`, until the relative residual stops improving or reaches the tolerance.

use faer::linalg::solvers::SolveLstsq;
use faer::{c64, Mat, MatRef};
use thiserror::Error;

use crate::error::{NonFiniteError, ShapeError};
use crate::la;
use crate::lyapunov;

/// Failure of the CARE solver, with diagnostics.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RiccatiError {
    /// An argument has the wrong shape.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// An argument contains NaN or ±∞.
    #[error(transparent)]
    NonFinite(#[from] NonFiniteError),
    /// `Q` or `R` is not symmetric.
    #[error("{matrix} ({n}×{n}) is not symmetric: ‖{matrix} − {matrix}ᵀ‖_F/‖{matrix}‖_F = {asymmetry:.3e}")]
    NotSymmetric {
        /// `"Q"` or `"R"`.
        matrix: String,
        /// Order of the matrix.
        n: usize,
        /// Relative asymmetry.
        asymmetry: f64,
    },
    /// `R` is not positive definite.
    #[error("R ({m}×{m}) is not positive definite: smallest eigenvalue {min_eigenvalue:.6e}")]
    RNotPositiveDefinite {
        /// Order of R.
        m: usize,
        /// Smallest eigenvalue of R.
        min_eigenvalue: f64,
    },
    /// `E` is (numerically) singular.
    #[error("E ({n}×{n}) is singular: reciprocal condition number {rcond:.3e}")]
    SingularE {
        /// Order of E.
        n: usize,
        /// σ_min(E)/σ_max(E).
        rcond: f64,
    },
    /// The Hamiltonian matrix has eigenvalues on (or numerically at) the imaginary axis, so no
    /// stabilising solution exists (typically: an undetectable mode of `(A, Q)` or an
    /// unstabilisable mode of `(A, B)` on the imaginary axis).
    #[error("the {dim}×{dim} Hamiltonian has eigenvalue(s) on the imaginary axis: {eigenvalue_re:+.3e}{eigenvalue_im:+.3e}i (|Re| ≤ {tolerance:.3e}); no stabilising solution")]
    ImaginaryAxisEigenvalues {
        /// Order of the Hamiltonian (2n).
        dim: usize,
        /// Real part of the eigenvalue closest to the axis.
        eigenvalue_re: f64,
        /// Imaginary part of that eigenvalue.
        eigenvalue_im: f64,
        /// Tolerance used (relative to ‖H‖_F).
        tolerance: f64,
    },
    /// No stabilising solution: the stable invariant subspace of the Hamiltonian is not the graph
    /// of a matrix (typically an unstabilisable unstable mode of `(A, B)`), or the computed
    /// solution does not stabilise the closed loop.
    #[error("no stabilising solution: {reason}")]
    NoStabilisingSolution {
        /// What went wrong (rank of the subspace basis, closed-loop spectral abscissa, …).
        reason: String,
    },
    /// The iteration did not reach an accurate solution.
    #[error("CARE solver did not converge: relative residual {relative_residual:.3e} after {sign_iterations} sign iterations and {refinement_steps} refinement steps")]
    NotConverged {
        /// Final relative residual.
        relative_residual: f64,
        /// Sign-function iterations performed.
        sign_iterations: usize,
        /// Newton–Kleinman steps performed.
        refinement_steps: usize,
    },
    /// An eigenvalue computation did not converge.
    #[error("eigenvalue computation of {matrix} did not converge")]
    Eigenvalues {
        /// Name of the matrix.
        matrix: String,
    },
}

/// Tuning knobs of [`CareProblem::solve_with`]. [`Default`] is suitable for almost all uses.
#[derive(Debug, Clone, PartialEq)]
pub struct CareOptions {
    /// Maximum sign-function Newton iterations (default 100).
    pub max_sign_iterations: usize,
    /// Maximum Newton–Kleinman refinement steps (default 10).
    pub max_refinement_steps: usize,
    /// Target relative residual; refinement stops below it (default 1e-14).
    pub residual_tolerance: f64,
    /// Relative residual above which the result is rejected with
    /// [`RiccatiError::NotConverged`] (default 1e-8).
    pub acceptable_residual: f64,
    /// Hamiltonian eigenvalues with `|Re λ| ≤ tol·‖H‖_F` count as on the imaginary axis
    /// (default 1e-10).
    pub imaginary_axis_tolerance: f64,
}

impl Default for CareOptions {
    fn default() -> Self {
        Self {
            max_sign_iterations: 100,
            max_refinement_steps: 10,
            residual_tolerance: 1e-14,
            acceptable_residual: 1e-8,
            imaginary_axis_tolerance: 1e-10,
        }
    }
}

/// Stabilising solution of the CARE.
#[derive(Debug, Clone)]
pub struct CareSolution {
    /// `X = Xᵀ` (n×n).
    pub x: Mat<f64>,
    /// `G = R⁻¹ (Bᵀ X E + Sᵀ)` (m×n); the optimal feedback is `u = −G x`.
    pub g: Mat<f64>,
    /// Eigenvalues of `E⁻¹ (A − B G)` (all with negative real part).
    pub closed_loop_eigenvalues: Vec<c64>,
    /// ‖Res‖_F / (2‖AᵀXE‖_F + ‖(EᵀXB + S)R⁻¹(BᵀXE + Sᵀ)‖_F + ‖Q‖_F) of the original equation.
    pub relative_residual: f64,
    /// Number of sign-function iterations.
    pub sign_iterations: usize,
    /// Number of Newton–Kleinman steps that were accepted.
    pub refinement_steps: usize,
}

/// A CARE instance `Aᵀ X E + Eᵀ X A − (Eᵀ X B + S) R⁻¹ (Bᵀ X E + Sᵀ) + Q = 0`.
///
/// ```
/// use faer::mat;
/// use synthesis::riccati::CareProblem;
/// let a = mat![[0.0, 1.0], [0.0, 0.0]];
/// let b = mat![[0.0], [1.0]];
/// let q = mat![[1.0, 0.0], [0.0, 1.0]];
/// let r = mat![[1.0]];
/// let sol = CareProblem::new(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).solve().unwrap();
/// assert!((sol.x[(0, 0)] - 3f64.sqrt()).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy)]
pub struct CareProblem<'a> {
    a: MatRef<'a, f64>,
    b: MatRef<'a, f64>,
    q: MatRef<'a, f64>,
    r: MatRef<'a, f64>,
    s: Option<MatRef<'a, f64>>,
    e: Option<MatRef<'a, f64>>,
}

impl<'a> CareProblem<'a> {
    /// The standard CARE `AᵀX + XA − XBR⁻¹BᵀX + Q = 0` (`E = I`, `S = 0`).
    pub fn new(
        a: MatRef<'a, f64>,
        b: MatRef<'a, f64>,
        q: MatRef<'a, f64>,
        r: MatRef<'a, f64>,
    ) -> Self {
        Self {
            a,
            b,
            q,
            r,
            s: None,
            e: None,
        }
    }

    /// Adds the cross-weighting term `S` (n×m): cost `∫ xᵀQx + 2xᵀSu + uᵀRu`.
    pub fn cross(mut self, s: MatRef<'a, f64>) -> Self {
        self.s = Some(s);
        self
    }

    /// Adds the descriptor matrix `E` (n×n, nonsingular): plant `E ẋ = A x + B u`.
    pub fn descriptor(mut self, e: MatRef<'a, f64>) -> Self {
        self.e = Some(e);
        self
    }

    /// Solves with [`CareOptions::default`].
    ///
    /// # Errors
    /// See [`RiccatiError`].
    pub fn solve(&self) -> Result<CareSolution, RiccatiError> {
        self.solve_with(&CareOptions::default())
    }

    /// Solves with explicit options.
    ///
    /// # Errors
    /// See [`RiccatiError`].
    pub fn solve_with(&self, opts: &CareOptions) -> Result<CareSolution, RiccatiError> {
        solve_impl(self, opts)
    }
}

/// Convenience: the standard CARE `AᵀX + XA − XBR⁻¹BᵀX + Q = 0`.
///
/// # Errors
/// See [`RiccatiError`].
pub fn care(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<CareSolution, RiccatiError> {
    CareProblem::new(a, b, q, r).solve()
}

/// Relative residual of `X` for the general CARE (see [`CareSolution::relative_residual`]).
/// Assumes valid shapes and a positive definite `R` (returns `NaN` otherwise).
pub fn care_residual(problem: &CareProblem<'_>, x: MatRef<'_, f64>) -> f64 {
    let n = problem.a.nrows();
    let m = problem.b.ncols();
    let eye = Mat::<f64>::identity(n, n);
    let e = problem.e.unwrap_or(eye.as_ref());
    let zero_s = Mat::<f64>::zeros(n, m);
    let s = problem.s.unwrap_or(zero_s.as_ref());
    let atxe = problem.a.transpose() * x * e;
    let ext = e.transpose() * x * problem.b + s; // EᵀXB + S
    let Some(rinv_t) = la::solve_spd(problem.r, ext.transpose()) else {
        return f64::NAN;
    };
    let quad = &ext * &rinv_t;
    let res = &atxe + atxe.transpose() - &quad + problem.q;
    let den = 2.0 * la::fro(atxe.as_ref()) + la::fro(quad.as_ref()) + la::fro(problem.q);
    if den == 0.0 {
        0.0
    } else {
        la::fro(res.as_ref()) / den
    }
}

fn validate(p: &CareProblem<'_>) -> Result<(usize, usize), RiccatiError> {
    let n = la::expect_square("A", p.a)?;
    if p.b.nrows() != n {
        return Err(ShapeError {
            matrix: "B".into(),
            expected: format!("{n}×m (n = {n} rows from A)"),
            rows: p.b.nrows(),
            cols: p.b.ncols(),
        }
        .into());
    }
    let m = p.b.ncols();
    la::expect_shape("Q", p.q, n, n, "n×n with n from A")?;
    la::expect_shape("R", p.r, m, m, "m×m with m = columns of B")?;
    if let Some(s) = p.s {
        la::expect_shape("S", s, n, m, "n×m like B")?;
    }
    if let Some(e) = p.e {
        la::expect_shape("E", e, n, n, "n×n like A")?;
    }
    la::expect_finite("A", p.a)?;
    la::expect_finite("B", p.b)?;
    la::expect_finite("Q", p.q)?;
    la::expect_finite("R", p.r)?;
    if let Some(s) = p.s {
        la::expect_finite("S", s)?;
    }
    if let Some(e) = p.e {
        la::expect_finite("E", e)?;
    }
    for (name, mat, k) in [("Q", p.q, n), ("R", p.r, m)] {
        let asym = la::asymmetry(mat);
        if asym > 1e-10 {
            return Err(RiccatiError::NotSymmetric {
                matrix: name.into(),
                n: k,
                asymmetry: asym,
            });
        }
    }
    Ok((n, m))
}

fn solve_impl(p: &CareProblem<'_>, opts: &CareOptions) -> Result<CareSolution, RiccatiError> {
    let (n, m) = validate(p)?;
    let r = la::sym(p.r);
    let q = la::sym(p.q);
    if m > 0 && r.as_ref().llt(faer::Side::Lower).is_err() {
        return Err(RiccatiError::RNotPositiveDefinite {
            m,
            min_eigenvalue: la::min_sym_eigenvalue(r.as_ref()),
        });
    }
    if n == 0 {
        return Ok(CareSolution {
            x: Mat::zeros(0, 0),
            g: Mat::zeros(m, 0),
            closed_loop_eigenvalues: Vec::new(),
            relative_residual: 0.0,
            sign_iterations: 0,
            refinement_steps: 0,
        });
    }

    // Step 1: remove E.
    let (abar, bbar) = match p.e {
        Some(e) => {
            let rc = la::rcond(e);
            if rc <= la::singular_threshold(n) {
                return Err(RiccatiError::SingularE { n, rcond: rc });
            }
            let ab = la::solve_checked(e, p.a).ok_or(RiccatiError::SingularE { n, rcond: rc })?;
            let bb = la::solve_checked(e, p.b).ok_or(RiccatiError::SingularE { n, rcond: rc })?;
            (ab, bb)
        }
        None => (p.a.to_owned(), p.b.to_owned()),
    };

    // Step 2: remove S.  Ã = Ā − B̄ R⁻¹ Sᵀ, Q̃ = Q − S R⁻¹ Sᵀ.
    let (at, qt) = match p.s {
        Some(s) => {
            let rinv_st = la::solve_spd(r.as_ref(), s.transpose()).ok_or(
                RiccatiError::RNotPositiveDefinite {
                    m,
                    min_eigenvalue: la::min_sym_eigenvalue(r.as_ref()),
                },
            )?;
            let at = &abar - &bbar * &rinv_st;
            let qt = la::sym((&q - s * &rinv_st).as_ref());
            (at, qt)
        }
        None => (abar.clone(), q.clone()),
    };
    // Gq = B̄ R⁻¹ B̄ᵀ
    let rinv_bt =
        la::solve_spd(r.as_ref(), bbar.transpose()).ok_or(RiccatiError::RNotPositiveDefinite {
            m,
            min_eigenvalue: la::min_sym_eigenvalue(r.as_ref()),
        })?;
    let gq = la::sym((&bbar * &rinv_bt).as_ref());

    // Step 3: Hamiltonian and its spectrum.
    let neg_gq = -&gq;
    let neg_qt = -&qt;
    let neg_att = -at.transpose();
    let h = la::block2(
        at.as_ref(),
        neg_gq.as_ref(),
        neg_qt.as_ref(),
        neg_att.as_ref(),
    );
    let hnorm = la::fro(h.as_ref());
    let heigs = la::eigenvalues(h.as_ref()).ok_or_else(|| RiccatiError::Eigenvalues {
        matrix: "Hamiltonian".into(),
    })?;
    let tol_axis = opts.imaginary_axis_tolerance * hnorm.max(f64::MIN_POSITIVE);
    if let Some(z) = heigs
        .iter()
        .min_by(|a, b| a.re.abs().total_cmp(&b.re.abs()))
    {
        if z.re.abs() <= tol_axis {
            return Err(RiccatiError::ImaginaryAxisEigenvalues {
                dim: 2 * n,
                eigenvalue_re: z.re,
                eigenvalue_im: z.im,
                tolerance: tol_axis,
            });
        }
    }

    // Step 4: matrix sign function.
    let (w, sign_iterations) = matrix_sign(h, opts.max_sign_iterations).ok_or_else(|| {
        RiccatiError::NoStabilisingSolution {
            reason: "the sign-function iteration broke down (singular iterate)".into(),
        }
    })?;
    let w11 = w.as_ref().submatrix(0, 0, n, n);
    let w12 = w.as_ref().submatrix(0, n, n, n);
    let w21 = w.as_ref().submatrix(n, 0, n, n);
    let w22 = w.as_ref().submatrix(n, n, n, n);
    let eye = Mat::<f64>::identity(n, n);
    let lhs = la::vstack(w12, (w22 + &eye).as_ref());
    let rhs = -la::vstack((w11 + &eye).as_ref(), w21);
    let sv = la::singular_values(lhs.as_ref()).ok_or_else(|| RiccatiError::Eigenvalues {
        matrix: "[W12; W22 + I]".into(),
    })?;
    let rank_ratio = if sv[0] > 0.0 { sv[n - 1] / sv[0] } else { 0.0 };
    if rank_ratio <= 1e-12 {
        return Err(RiccatiError::NoStabilisingSolution {
            reason: format!(
                "the stable invariant subspace of the Hamiltonian is not a graph [I; X] (σ_min/σ_max of its lower basis = {rank_ratio:.3e}); (A, B) likely has an unstabilisable unstable mode"
            ),
        });
    }
    let y_ls = lhs.as_ref().qr().solve_lstsq(rhs.as_ref());
    let mut y = la::sym(y_ls.as_ref());
    if !la::all_finite(y.as_ref()) {
        return Err(RiccatiError::NoStabilisingSolution {
            reason: "the subspace solve produced non-finite entries".into(),
        });
    }

    // Step 5: Newton–Kleinman refinement in the reduced coordinates.
    let reduced_residual = |y: &Mat<f64>| -> (Mat<f64>, f64) {
        let aty = at.transpose() * y;
        let ygy = y * &gq * y;
        let res = &aty + aty.transpose() - &ygy + &qt;
        let den = 2.0 * la::fro(aty.as_ref()) + la::fro(ygy.as_ref()) + la::fro(qt.as_ref());
        let rel = if den == 0.0 {
            0.0
        } else {
            la::fro(res.as_ref()) / den
        };
        (la::sym(res.as_ref()), rel)
    };
    let closed_loop = |y: &Mat<f64>| -> Mat<f64> { &at - &gq * y };
    let (mut res, mut rel) = reduced_residual(&y);
    let (mut best_y, mut best_rel) = (y.clone(), rel);
    let mut refinement_steps = 0;
    let mut stalls = 0;
    for _ in 0..opts.max_refinement_steps {
        if best_rel <= opts.residual_tolerance || stalls >= 2 {
            break;
        }
        let acl = closed_loop(&y);
        let Ok(delta) = lyapunov::solve_lyapunov(acl.as_ref(), res.as_ref()) else {
            break;
        };
        y = la::sym((&y + &delta).as_ref());
        (res, rel) = reduced_residual(&y);
        if !la::all_finite(y.as_ref()) {
            break;
        }
        if rel < best_rel {
            best_y = y.clone();
            best_rel = rel;
            refinement_steps += 1;
            stalls = 0;
        } else {
            stalls += 1;
        }
    }
    let y = best_y;
    let rel = best_rel;

    // Closed loop must be stable.
    let acl = closed_loop(&y);
    let cl_eigs = la::eigenvalues(acl.as_ref()).ok_or_else(|| RiccatiError::Eigenvalues {
        matrix: "E⁻¹(A − B G)".into(),
    })?;
    let abscissa = la::max_real_part(&cl_eigs);
    if abscissa.is_nan() || abscissa >= 0.0 {
        return Err(RiccatiError::NoStabilisingSolution {
            reason: format!(
                "the computed solution leaves a closed-loop eigenvalue with real part {abscissa:.3e} ≥ 0"
            ),
        });
    }

    // Back to the original coordinates: X = E⁻ᵀ Y E⁻¹, G = R⁻¹(B̄ᵀY + Sᵀ).
    let x = match p.e {
        Some(e) => {
            let rc = la::rcond(e);
            let t = la::solve_checked(e.transpose(), y.as_ref())
                .ok_or(RiccatiError::SingularE { n, rcond: rc })?; // E⁻ᵀ Y
            let xt = la::solve_checked(e.transpose(), t.transpose())
                .ok_or(RiccatiError::SingularE { n, rcond: rc })?; // E⁻ᵀ (E⁻ᵀY)ᵀ = E⁻ᵀ Y E⁻¹
            la::sym(xt.as_ref())
        }
        None => y.clone(),
    };
    let btys = match p.s {
        Some(s) => bbar.transpose() * &y + s.transpose(),
        None => bbar.transpose() * &y,
    };
    let g = la::solve_spd(r.as_ref(), btys.as_ref()).ok_or(RiccatiError::RNotPositiveDefinite {
        m,
        min_eigenvalue: la::min_sym_eigenvalue(r.as_ref()),
    })?;
    let relative_residual = care_residual(p, x.as_ref());
    let worst = relative_residual.max(rel);
    if worst.is_nan() || worst > opts.acceptable_residual {
        return Err(RiccatiError::NotConverged {
            relative_residual: worst,
            sign_iterations,
            refinement_steps,
        });
    }
    Ok(CareSolution {
        x,
        g,
        closed_loop_eigenvalues: cl_eigs,
        relative_residual,
        sign_iterations,
        refinement_steps,
    })
}

/// Newton iteration for the matrix sign function with determinant scaling.
/// Returns `(sign(H), iterations)` or `None` on a singular / non-finite iterate.
fn matrix_sign(h: Mat<f64>, max_iter: usize) -> Option<(Mat<f64>, usize)> {
    let dim = h.nrows();
    let mut z = h;
    let mut scaling = true;
    let mut prev_change = f64::INFINITY;
    let mut iterations = 0;
    for _ in 0..max_iter {
        iterations += 1;
        let (zi, logdet) = la::inverse_logdet(z.as_ref())?;
        let c = if scaling {
            (-logdet / dim as f64).exp()
        } else {
            1.0
        };
        if !c.is_finite() || c == 0.0 {
            return None;
        }
        let z_new = (&z * c + &zi * (1.0 / c)) * 0.5;
        if !la::all_finite(z_new.as_ref()) {
            return None;
        }
        let change = la::fro((&z_new - &z).as_ref()) / la::fro(z_new.as_ref());
        z = z_new;
        if change <= 1e-2 {
            scaling = false;
        }
        if change <= 1e-14 || (!scaling && change >= prev_change && change < 1e-8) {
            break;
        }
        if !scaling {
            prev_change = change;
        }
    }
    Some((z, iterations))
}
