//! Classical baselines: LQR, Kalman–Bucy filter (LQE), LQG, pole placement.
//!
//! # Sign conventions
//! * State feedback: the paper writes `u = K x`. The Riccati gain is `G = R⁻¹BᵀX` with
//!   `u = −G x`, so [`LqrDesign::k`] `= −G` and [`LqrDesign::g`] `= G`.
//! * Observer: the paper writes `x̂' = A x̂ + B u + L (C x̂ − y)` (descriptor form
//!   `Ê x̂' = Â x̂ + B̂u u + Ê L (ŷ − y)`), so the paper's `L` is the negative of the Kalman gain
//!   `L_kf = P Cᵀ V⁻¹` of `x̂' = A x̂ + B u + L_kf (y − C x̂)`: [`KalmanDesign::l`] `= −L_kf`,
//!   [`KalmanDesign::l_kalman`] `= L_kf` (MATLAB's `lqe` gain).
//! * Pole placement returns gains in the paper's convention: `eig(A + B K)` and `eig(A + L C)`.

use faer::{c64, Mat, MatRef};
use thiserror::Error;

use crate::error::{NonFiniteError, ShapeError};
use crate::la;
use crate::lyapunov::{self, LyapunovError};
use crate::model::{Descriptor, ModelError};
use crate::riccati::{CareProblem, RiccatiError};

/// Errors of the baseline designs.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LqrError {
    /// An argument has the wrong shape.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// An argument contains NaN or ±∞.
    #[error(transparent)]
    NonFinite(#[from] NonFiniteError),
    /// The underlying Riccati equation failed.
    #[error("Riccati equation of the {design}: {source}")]
    Riccati {
        /// `"regulator"` or `"estimator"`.
        design: &'static str,
        /// The Riccati error.
        source: RiccatiError,
    },
    /// A model operation failed (e.g. singular E).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The pole list is invalid.
    #[error("invalid poles: {0}")]
    Poles(String),
    /// `(A, B)` is (numerically) uncontrollable, so the poles cannot be assigned.
    #[error("(A, B) is not controllable: controllability matrix reciprocal condition {rcond:.3e}")]
    Uncontrollable {
        /// σ_min/σ_max of the controllability matrix (Ackermann) or of the Sylvester solution X.
        rcond: f64,
    },
    /// The Sylvester equation of the placement method failed.
    #[error("pole placement Sylvester equation: {0}")]
    Sylvester(#[from] LyapunovError),
    /// An eigenvalue computation failed.
    #[error("eigenvalue computation of {0} did not converge")]
    Eigenvalues(String),
}

/// An LQR design for `ẋ = A x + B u` (or `E ẋ = A x + B u`), cost `∫ xᵀQx + uᵀRu`.
#[derive(Debug, Clone)]
pub struct LqrDesign {
    /// Paper convention `u = K x`: `K = −G` (m×n).
    pub k: Mat<f64>,
    /// Riccati gain `G = R⁻¹BᵀXE` (m×n), `u = −G x`.
    pub g: Mat<f64>,
    /// Stabilising Riccati solution `X`.
    pub x: Mat<f64>,
    /// Eigenvalues of `E⁻¹(A + B K)`.
    pub closed_loop_eigenvalues: Vec<c64>,
    /// Relative residual of the Riccati equation.
    pub relative_residual: f64,
}

/// LQR for `ẋ = A x + B u`: minimises `∫ xᵀQx + uᵀRu` with `u = K x`.
///
/// # Errors
/// [`LqrError::Riccati`] (shapes, `R ⊁ 0`, not stabilisable, …).
pub fn lqr(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<LqrDesign, LqrError> {
    lqr_problem(CareProblem::new(a, b, q, r))
}

/// LQR for the descriptor model `E ẋ = A x + Bu u` (E nonsingular): equivalent to [`lqr`] on
/// `(E⁻¹A, E⁻¹Bu)`.
///
/// # Errors
/// As [`lqr`].
pub fn lqr_descriptor(
    sys: &Descriptor,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<LqrDesign, LqrError> {
    lqr_problem(CareProblem::new(sys.a(), sys.bu(), q, r).descriptor(sys.e()))
}

/// LQR for a general [`CareProblem`] (cross term, descriptor).
///
/// # Errors
/// As [`lqr`].
pub fn lqr_problem(p: CareProblem<'_>) -> Result<LqrDesign, LqrError> {
    let sol = p.solve().map_err(|source| LqrError::Riccati {
        design: "regulator",
        source,
    })?;
    Ok(LqrDesign {
        k: -&sol.g,
        g: sol.g,
        x: sol.x,
        closed_loop_eigenvalues: sol.closed_loop_eigenvalues,
        relative_residual: sol.relative_residual,
    })
}

/// A Kalman–Bucy filter for `ẋ = A x + B u + G w`, `y = C x + v`, `E{wwᵀ} = W δ`,
/// `E{vvᵀ} = V δ`.
#[derive(Debug, Clone)]
pub struct KalmanDesign {
    /// Paper convention (observer term `L (C x̂ − y)`): `L = −P Cᵀ V⁻¹` (n×q).
    pub l: Mat<f64>,
    /// Kalman gain `L_kf = P Cᵀ V⁻¹` (observer term `L_kf (y − C x̂)`; MATLAB `lqe`).
    pub l_kalman: Mat<f64>,
    /// Steady-state error covariance `P` solving `A P + P Aᵀ − P Cᵀ V⁻¹ C P + G W Gᵀ = 0`.
    pub p: Mat<f64>,
    /// Eigenvalues of `A − L_kf C = A + L C`.
    pub observer_eigenvalues: Vec<c64>,
    /// Relative residual of the (dual) Riccati equation.
    pub relative_residual: f64,
}

/// Kalman–Bucy filter (MATLAB `lqe(A, G, C, W, V)`): the dual CARE with `(Aᵀ, Cᵀ, G W Gᵀ, V)`.
///
/// # Errors
/// Shapes (`G` n×p, `W` p×p, `C` q×n, `V` q×q), non-finite input, [`LqrError::Riccati`] (e.g.
/// `(A, C)` not detectable, `V ⊁ 0`).
pub fn lqe(
    a: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    v: MatRef<'_, f64>,
) -> Result<KalmanDesign, LqrError> {
    let n = la::expect_square("A", a)?;
    if g.nrows() != n {
        return Err(ShapeError {
            matrix: "G".into(),
            expected: format!("{n}×p (n = {n} rows like A)"),
            rows: g.nrows(),
            cols: g.ncols(),
        }
        .into());
    }
    let p = g.ncols();
    la::expect_shape("W", w, p, p, "p×p with p = columns of G")?;
    if c.ncols() != n {
        return Err(ShapeError {
            matrix: "C".into(),
            expected: format!("q×{n} (n = {n} columns like A)"),
            rows: c.nrows(),
            cols: c.ncols(),
        }
        .into());
    }
    let q = c.nrows();
    la::expect_shape("V", v, q, q, "q×q with q = rows of C")?;
    for (name, m) in [("A", a), ("G", g), ("C", c), ("W", w), ("V", v)] {
        la::expect_finite(name, m)?;
    }
    let qn = la::sym((g * w * g.transpose()).as_ref());
    let at = a.transpose().to_owned();
    let ct = c.transpose().to_owned();
    let sol = CareProblem::new(at.as_ref(), ct.as_ref(), qn.as_ref(), v)
        .solve()
        .map_err(|source| LqrError::Riccati {
            design: "estimator",
            source: rename_dual(source),
        })?;
    let l_kalman = sol.g.transpose().to_owned();
    Ok(KalmanDesign {
        l: -&l_kalman,
        l_kalman,
        p: sol.x,
        observer_eigenvalues: sol.closed_loop_eigenvalues,
        relative_residual: sol.relative_residual,
    })
}

fn rename_dual(e: RiccatiError) -> RiccatiError {
    match e {
        RiccatiError::RNotPositiveDefinite { m, min_eigenvalue } => {
            RiccatiError::RNotPositiveDefinite { m, min_eigenvalue }
        }
        RiccatiError::NotSymmetric {
            matrix,
            n,
            asymmetry,
        } => RiccatiError::NotSymmetric {
            matrix: match matrix.as_str() {
                "R" => "V".into(),
                "Q" => "G W Gᵀ".into(),
                _ => matrix,
            },
            n,
            asymmetry,
        },
        other => other,
    }
}

/// Realisation of an observer-based controller `x̂' = A_c x̂ + B_c y`, `u = C_c x̂`.
#[derive(Debug, Clone)]
pub struct ControllerRealisation {
    /// `A_c = A + B K + L C` (paper conventions for K and L).
    pub a_c: Mat<f64>,
    /// `B_c = −L`.
    pub b_c: Mat<f64>,
    /// `C_c = K`.
    pub c_c: Mat<f64>,
}

/// An LQG design: LQR gain, Kalman filter and the resulting controller.
#[derive(Debug, Clone)]
pub struct LqgDesign {
    /// The regulator.
    pub regulator: LqrDesign,
    /// The estimator.
    pub estimator: KalmanDesign,
    /// The controller realisation.
    pub controller: ControllerRealisation,
    /// Eigenvalues of the closed loop `[A, B K; −L C, A + B K + L C]` (the union of the
    /// regulator and estimator eigenvalues, by the separation principle).
    pub closed_loop_eigenvalues: Vec<c64>,
}

/// Forms the observer-based controller realisation from K and L (paper conventions).
///
/// # Errors
/// Shape errors (`B` n×m, `C` q×n, `K` m×n, `L` n×q).
pub fn observer_controller(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    k: MatRef<'_, f64>,
    l: MatRef<'_, f64>,
) -> Result<ControllerRealisation, LqrError> {
    let n = la::expect_square("A", a)?;
    let m = b.ncols();
    la::expect_shape("B", b, n, m, "n×m with n from A")?;
    let q = c.nrows();
    la::expect_shape("C", c, q, n, "q×n with n from A")?;
    la::expect_shape("K", k, m, n, "m×n")?;
    la::expect_shape("L", l, n, q, "n×q")?;
    Ok(ControllerRealisation {
        a_c: a + b * k + l * c,
        b_c: -l,
        c_c: k.to_owned(),
    })
}

/// LQG: [`lqr`] with `(A, B, Q, R)` and [`lqe`] with `(A, G, C, W, V)`.
///
/// # Errors
/// As [`lqr`] and [`lqe`].
#[allow(clippy::too_many_arguments)]
pub fn lqg(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    v: MatRef<'_, f64>,
) -> Result<LqgDesign, LqrError> {
    let regulator = lqr(a, b, q, r)?;
    let estimator = lqe(a, g, c, w, v)?;
    let controller = observer_controller(a, b, c, regulator.k.as_ref(), estimator.l.as_ref())?;
    let bk = b * &regulator.k;
    let neg_lc = -(&estimator.l * c);
    let top_right = bk.clone();
    let cl = la::block2(
        a,
        top_right.as_ref(),
        neg_lc.as_ref(),
        controller.a_c.as_ref(),
    );
    let closed_loop_eigenvalues = la::eigenvalues(cl.as_ref())
        .ok_or_else(|| LqrError::Eigenvalues("the LQG closed loop".into()))?;
    Ok(LqgDesign {
        regulator,
        estimator,
        controller,
        closed_loop_eigenvalues,
    })
}

/// Checks a pole list: finite, closed under complex conjugation; returns the real monic
/// polynomial coefficients `[c_0, …, c_{n−1}]` of `∏(s − p_i) = sⁿ + c_{n−1}sⁿ⁻¹ + … + c_0`.
fn poles_polynomial(poles: &[c64], n: usize) -> Result<Vec<f64>, LqrError> {
    if poles.len() != n {
        return Err(LqrError::Poles(format!(
            "{} poles given for a system with {n} states",
            poles.len()
        )));
    }
    check_conjugate_closed(poles)?;
    // Complex coefficients, highest first: start with [1].
    let mut coeffs = vec![c64::new(1.0, 0.0)];
    for p in poles {
        let mut next = vec![c64::new(0.0, 0.0); coeffs.len() + 1];
        for (i, c) in coeffs.iter().enumerate() {
            next[i] += c;
            next[i + 1] -= c * p;
        }
        coeffs = next;
    }
    // coeffs[0] = 1 (sⁿ), coeffs[k] multiplies s^{n−k}; return c_j for s^j, j < n.
    Ok((0..n).map(|j| coeffs[n - j].re).collect())
}

fn check_conjugate_closed(poles: &[c64]) -> Result<(), LqrError> {
    let scale = poles.iter().map(|p| p.norm()).fold(1.0, f64::max);
    let tol = 1e-10 * scale;
    let mut used = vec![false; poles.len()];
    for (i, p) in poles.iter().enumerate() {
        if !(p.re.is_finite() && p.im.is_finite()) {
            return Err(LqrError::Poles(format!("pole {i} is not finite: {p}")));
        }
        if used[i] {
            continue;
        }
        if p.im.abs() <= tol {
            used[i] = true;
            continue;
        }
        let partner =
            (0..poles.len()).find(|&j| j != i && !used[j] && (poles[j] - p.conj()).norm() <= tol);
        match partner {
            Some(j) => {
                used[i] = true;
                used[j] = true;
            }
            None => {
                return Err(LqrError::Poles(format!(
                    "pole {i} = {p} has no complex-conjugate partner"
                )))
            }
        }
    }
    Ok(())
}

/// Ackermann's formula for a single input (`B` n×1): returns `K` (1×n, paper convention) with
/// `eig(A + B K) = poles`. Numerically suitable for small n only; see [`place`] otherwise.
///
/// # Errors
/// Shapes (`B` must be n×1), invalid poles, [`LqrError::Uncontrollable`].
pub fn place_ackermann(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    poles: &[c64],
) -> Result<Mat<f64>, LqrError> {
    let n = la::expect_square("A", a)?;
    la::expect_shape("B", b, n, 1, "n×1: Ackermann's formula is single-input")?;
    la::expect_finite("A", a)?;
    la::expect_finite("B", b)?;
    let coeffs = poles_polynomial(poles, n)?;
    if n == 0 {
        return Ok(Mat::zeros(1, 0));
    }
    // Controllability matrix 𝒞 = [B, AB, …, Aⁿ⁻¹B].
    let mut ctrb = Mat::<f64>::zeros(n, n);
    let mut col = b.to_owned();
    for j in 0..n {
        ctrb.as_mut().submatrix_mut(0, j, n, 1).copy_from(&col);
        col = a * &col;
    }
    let rc = la::rcond(ctrb.as_ref());
    if rc <= 1e-13 {
        return Err(LqrError::Uncontrollable { rcond: rc });
    }
    // φ(A) = Aⁿ + c_{n−1}Aⁿ⁻¹ + … + c_0 I (Horner).
    let mut phi = Mat::<f64>::identity(n, n);
    for j in (0..n).rev() {
        phi = a * &phi + Mat::<f64>::identity(n, n) * coeffs[j];
    }
    // K_ack = eₙᵀ 𝒞⁻¹ φ(A): solve 𝒞ᵀ z = eₙ, K_ack = zᵀ φ(A).
    let mut en = Mat::<f64>::zeros(n, 1);
    en[(n - 1, 0)] = 1.0;
    let z = la::solve_checked(ctrb.transpose(), en.as_ref())
        .ok_or(LqrError::Uncontrollable { rcond: rc })?;
    let k_ack = z.transpose() * &phi;
    Ok(-k_ack)
}

/// Real block-diagonal matrix Λ with the given (conjugate-closed) spectrum: 1×1 blocks for real
/// poles, `[σ ω; −ω σ]` for pairs `σ ± iω`.
fn real_pole_matrix(poles: &[c64]) -> Result<Mat<f64>, LqrError> {
    check_conjugate_closed(poles)?;
    let n = poles.len();
    let scale = poles.iter().map(|p| p.norm()).fold(1.0, f64::max);
    let tol = 1e-10 * scale;
    let mut lam = Mat::<f64>::zeros(n, n);
    let mut used = vec![false; n];
    let mut pos = 0;
    for i in 0..n {
        if used[i] {
            continue;
        }
        let p = poles[i];
        used[i] = true;
        if p.im.abs() <= tol {
            lam[(pos, pos)] = p.re;
            pos += 1;
        } else {
            if let Some(j) = (0..n).find(|&j| !used[j] && (poles[j] - p.conj()).norm() <= tol) {
                used[j] = true;
            }
            let (s, w) = (p.re, p.im.abs());
            lam[(pos, pos)] = s;
            lam[(pos, pos + 1)] = w;
            lam[(pos + 1, pos)] = -w;
            lam[(pos + 1, pos + 1)] = s;
            pos += 2;
        }
    }
    Ok(lam)
}

/// Multi-input pole placement by the Sylvester-equation method: for a pseudo-random `G̃`
/// (m×n), solve `A X − X Λ = −B G̃` (Λ real with spectrum `poles`), then `K = G̃ X⁻¹`
/// (paper convention, `eig(A + B K) = poles`). Eight deterministic `G̃` derived from `seed`
/// are tried and the one with the best-conditioned `X` is kept (a cheap robustness heuristic:
/// `cond(X)` bounds the eigenvalue sensitivity of `A + B K`). The poles must differ from the
/// eigenvalues of `A`.
///
/// # Errors
/// Shapes, invalid poles, [`LqrError::Sylvester`] (a pole equals an open-loop eigenvalue),
/// [`LqrError::Uncontrollable`] when every `X` is singular.
pub fn place(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    poles: &[c64],
    seed: u64,
) -> Result<Mat<f64>, LqrError> {
    let n = la::expect_square("A", a)?;
    if b.nrows() != n {
        return Err(ShapeError {
            matrix: "B".into(),
            expected: format!("{n}×m (n = {n} rows like A)"),
            rows: b.nrows(),
            cols: b.ncols(),
        }
        .into());
    }
    la::expect_finite("A", a)?;
    la::expect_finite("B", b)?;
    if poles.len() != n {
        return Err(LqrError::Poles(format!(
            "{} poles given for a system with {n} states",
            poles.len()
        )));
    }
    let m = b.ncols();
    if n == 0 {
        return Ok(Mat::zeros(m, 0));
    }
    let lam = real_pole_matrix(poles)?;
    let neg_lam = -&lam;
    let mut state = seed ^ 0x9E37_79B9_7F4A_7C15;
    let mut best: Option<(f64, Mat<f64>)> = None;
    let mut best_rc = 0.0;
    for _ in 0..8 {
        let gt = Mat::from_fn(m, n, |_, _| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
        });
        let rhs = -(b * &gt);
        let x = lyapunov::solve_sylvester(a, neg_lam.as_ref(), rhs.as_ref())?;
        let rc = la::rcond(x.as_ref());
        best_rc = f64::max(best_rc, rc);
        if rc <= 1e-12 {
            continue;
        }
        // K = G̃ X⁻¹  ⇔  Xᵀ Kᵀ = G̃ᵀ.
        let Some(kt) = la::solve_checked(x.transpose(), gt.transpose()) else {
            continue;
        };
        if best.as_ref().is_none_or(|(r, _)| rc > *r) {
            best = Some((rc, kt.transpose().to_owned()));
        }
    }
    best.map(|(_, k)| k)
        .ok_or(LqrError::Uncontrollable { rcond: best_rc })
}

/// Observer pole placement by duality: `L` (n×q, paper convention) with
/// `eig(A + L C) = poles`, computed as `Lᵀ` = [`place`]`(Aᵀ, Cᵀ)`.
///
/// # Errors
/// As [`place`] (with `(A, C)` observability in place of controllability).
pub fn place_observer(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    poles: &[c64],
    seed: u64,
) -> Result<Mat<f64>, LqrError> {
    let n = la::expect_square("A", a)?;
    if c.ncols() != n {
        return Err(ShapeError {
            matrix: "C".into(),
            expected: format!("q×{n} (n = {n} columns like A)"),
            rows: c.nrows(),
            cols: c.ncols(),
        }
        .into());
    }
    let lt = place(a.transpose(), c.transpose(), poles, seed)?;
    Ok(lt.transpose().to_owned())
}
