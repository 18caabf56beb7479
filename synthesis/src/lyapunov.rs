//! Continuous-time Lyapunov and Sylvester equations.
//!
//! * [`solve_sylvester`]: `A X + X B = C` (A n×n, B m×m, C n×m),
//! * [`solve_lyapunov`]: `Aᵀ X + X A + Q = 0` (the observability / cost form of Lemma 1,
//!   `Λᵀ Ψ + Ψ Λ + Θ = 0`),
//! * [`solve_lyapunov_transposed`]: `A X + X Aᵀ + Q = 0` (controllability / covariance form).
//!
//! Method: for `n·m ≤` [`KRONECKER_MAX`] the vectorised system
//! `(I ⊗ A + Bᵀ ⊗ I) vec X = vec C` is solved with faer's partial-pivoting LU (backward stable,
//! any spectra with `λᵢ(A) + μⱼ(B) ≠ 0`). Larger problems with Hurwitz `A` and `B` use the
//! matrix-sign-function Newton iteration on `[A −C; 0 −B]` with determinant scaling (each step
//! a pair of faer LU inverses). Larger problems with other spectra return
//! [`LyapunovError::TooLarge`].

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};
use thiserror::Error;

use crate::error::{NonFiniteError, ShapeError};
use crate::la;

/// Largest `n·m` (number of unknowns) solved by the Kronecker method.
pub const KRONECKER_MAX: usize = 1600;

/// Failure of a Lyapunov / Sylvester solve.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LyapunovError {
    /// An argument has the wrong shape.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// An argument contains NaN or ±∞.
    #[error(transparent)]
    NonFinite(#[from] NonFiniteError),
    /// `λᵢ(A) + μⱼ(B) = 0` for some eigenvalue pair (for the Lyapunov forms: `λᵢ + λⱼ = 0`,
    /// e.g. an eigenvalue on the imaginary axis), so the solution is not unique.
    #[error(
        "the Sylvester/Lyapunov operator is singular: eigenvalues λ = {lambda_re:+.3e}{lambda_im:+.3e}i and μ = {mu_re:+.3e}{mu_im:+.3e}i give |λ + μ| = {min_sum:.3e} (tolerance {tolerance:.3e})"
    )]
    SingularOperator {
        /// Real part of the eigenvalue of the left coefficient.
        lambda_re: f64,
        /// Imaginary part of the eigenvalue of the left coefficient.
        lambda_im: f64,
        /// Real part of the eigenvalue of the right coefficient.
        mu_re: f64,
        /// Imaginary part of the eigenvalue of the right coefficient.
        mu_im: f64,
        /// `min |λᵢ + μⱼ|`.
        min_sum: f64,
        /// Tolerance used.
        tolerance: f64,
    },
    /// The eigenvalue computation of a coefficient failed to converge.
    #[error("eigenvalue computation of {matrix} did not converge")]
    Eigenvalues {
        /// Name of the matrix.
        matrix: String,
    },
    /// The computed solution has a large residual (the problem is too ill-conditioned).
    #[error("Lyapunov/Sylvester solve is inaccurate: relative residual {relative_residual:.3e}")]
    Inaccurate {
        /// ‖A X + X B − C‖_F / (‖A‖_F‖X‖_F + ‖X‖_F‖B‖_F + ‖C‖_F).
        relative_residual: f64,
    },
    /// Too many unknowns for the Kronecker method and the coefficients are not both Hurwitz.
    #[error("Sylvester problem with {n}×{m} unknowns exceeds the Kronecker limit {limit} and the coefficients are not both Hurwitz")]
    TooLarge {
        /// Rows of X.
        n: usize,
        /// Columns of X.
        m: usize,
        /// [`KRONECKER_MAX`].
        limit: usize,
    },
}

/// Relative residual ‖A X + X B − C‖_F / (‖A‖_F‖X‖_F + ‖X‖_F‖B‖_F + ‖C‖_F) of a Sylvester
/// solution (0 when every term vanishes).
pub fn sylvester_residual(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
) -> f64 {
    let r = a * x + x * b - c;
    let den = la::fro(a) * la::fro(x) + la::fro(x) * la::fro(b) + la::fro(c);
    if den == 0.0 {
        0.0
    } else {
        la::fro(r.as_ref()) / den
    }
}

/// Relative residual of `Aᵀ X + X A + Q = 0`:
/// ‖AᵀX + XA + Q‖_F / (2‖A‖_F‖X‖_F + ‖Q‖_F).
pub fn lyapunov_residual(a: MatRef<'_, f64>, q: MatRef<'_, f64>, x: MatRef<'_, f64>) -> f64 {
    let r = a.transpose() * x + x * a + q;
    let den = 2.0 * la::fro(a) * la::fro(x) + la::fro(q);
    if den == 0.0 {
        0.0
    } else {
        la::fro(r.as_ref()) / den
    }
}

/// Solves the Sylvester equation `A X + X B = C` (A n×n, B m×m, C n×m).
///
/// # Errors
/// Shape / non-finite input, [`LyapunovError::SingularOperator`] when `λᵢ(A) + μⱼ(B) ≈ 0`
/// (relative tolerance `1e3·ε·(‖A‖_F + ‖B‖_F)`), [`LyapunovError::Inaccurate`] when the
/// relative residual of the computed solution exceeds `1e-8`.
pub fn solve_sylvester(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<Mat<f64>, LyapunovError> {
    let n = la::expect_square("A", a)?;
    let m = la::expect_square("B", b)?;
    la::expect_shape("C", c, n, m, "n×m with n from A and m from B")?;
    la::expect_finite("A", a)?;
    la::expect_finite("B", b)?;
    la::expect_finite("C", c)?;
    if n == 0 || m == 0 {
        return Ok(Mat::zeros(n, m));
    }
    let la_eigs =
        la::eigenvalues(a).ok_or_else(|| LyapunovError::Eigenvalues { matrix: "A".into() })?;
    let mu_eigs =
        la::eigenvalues(b).ok_or_else(|| LyapunovError::Eigenvalues { matrix: "B".into() })?;
    let scale = la::fro(a) + la::fro(b);
    let tol = 1e3 * f64::EPSILON * scale.max(f64::MIN_POSITIVE);
    let mut best = (f64::INFINITY, 0usize, 0usize);
    for (i, l) in la_eigs.iter().enumerate() {
        for (j, u) in mu_eigs.iter().enumerate() {
            let s = (l + u).norm();
            if s < best.0 {
                best = (s, i, j);
            }
        }
    }
    if best.0 <= tol {
        let (l, u) = (la_eigs[best.1], mu_eigs[best.2]);
        return Err(LyapunovError::SingularOperator {
            lambda_re: l.re,
            lambda_im: l.im,
            mu_re: u.re,
            mu_im: u.im,
            min_sum: best.0,
            tolerance: tol,
        });
    }
    let x = if n * m <= KRONECKER_MAX {
        kronecker(a, b, c)
    } else if la::max_real_part(&la_eigs) < 0.0 && la::max_real_part(&mu_eigs) < 0.0 {
        sign_sylvester(a, b, c)
    } else {
        return Err(LyapunovError::TooLarge {
            n,
            m,
            limit: KRONECKER_MAX,
        });
    };
    let Some(x) = x else {
        return Err(LyapunovError::Inaccurate {
            relative_residual: f64::INFINITY,
        });
    };
    let rel = sylvester_residual(a, b, c, x.as_ref());
    if rel.is_nan() || rel > 1e-8 {
        return Err(LyapunovError::Inaccurate {
            relative_residual: rel,
        });
    }
    Ok(x)
}

/// Solves `Aᵀ X + X A + Q = 0` (A, Q n×n). For symmetric `Q` the returned `X` is symmetrised.
/// If `A` is Hurwitz and `Q ⪰ 0`, then `X ⪰ 0` is the observability-type Gramian
/// `∫₀^∞ e^{Aᵀt} Q e^{At} dt` (Lemma 1's `Ψ` with `Λ = A`, `Θ = Q`).
///
/// # Errors
/// As [`solve_sylvester`]; `SingularOperator` when `λᵢ(A) + λⱼ(A) ≈ 0`.
pub fn solve_lyapunov(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<Mat<f64>, LyapunovError> {
    let n = la::expect_square("A", a)?;
    la::expect_shape("Q", q, n, n, "n×n with n from A")?;
    la::expect_finite("Q", q)?;
    let neg_q = -q;
    let x = solve_sylvester(a.transpose(), a, neg_q.as_ref()).map_err(rename_q)?;
    Ok(if la::asymmetry(q) == 0.0 {
        la::sym(x.as_ref())
    } else {
        x
    })
}

/// Solves `A X + X Aᵀ + Q = 0` (A, Q n×n), the controllability / state-covariance form.
///
/// # Errors
/// As [`solve_lyapunov`].
pub fn solve_lyapunov_transposed(
    a: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
) -> Result<Mat<f64>, LyapunovError> {
    let n = la::expect_square("A", a)?;
    la::expect_shape("Q", q, n, n, "n×n with n from A")?;
    solve_lyapunov(a.transpose(), q)
}

fn rename_q(e: LyapunovError) -> LyapunovError {
    match e {
        LyapunovError::Shape(mut s) if s.matrix == "C" => {
            s.matrix = "Q".into();
            LyapunovError::Shape(s)
        }
        LyapunovError::Eigenvalues { .. } => LyapunovError::Eigenvalues { matrix: "A".into() },
        other => other,
    }
}

/// Kronecker solve: `(I_m ⊗ A + Bᵀ ⊗ I_n) vec X = vec C` (column-major vec).
fn kronecker(a: MatRef<'_, f64>, b: MatRef<'_, f64>, c: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let (n, m) = (a.nrows(), b.nrows());
    let nm = n * m;
    let mut k = Mat::<f64>::zeros(nm, nm);
    for j in 0..m {
        for i in 0..n {
            let row = i + j * n;
            // (I ⊗ A): column k + j n gets A[i,k]
            for kk in 0..n {
                k[(row, kk + j * n)] += a[(i, kk)];
            }
            // (Bᵀ ⊗ I): column i + l n gets B[l,j]
            for l in 0..m {
                k[(row, i + l * n)] += b[(l, j)];
            }
        }
    }
    let rhs = Mat::from_fn(nm, 1, |r, _| c[(r % n, r / n)]);
    // LU solve plus two steps of iterative refinement (the factorisation is reused).
    let lu = k.partial_piv_lu();
    let mut v = lu.solve(&rhs);
    for _ in 0..2 {
        let r = &rhs - &k * &v;
        v += lu.solve(&r);
    }
    if !la::all_finite(v.as_ref()) {
        return None;
    }
    Some(Mat::from_fn(n, m, |i, j| v[(i + j * n, 0)]))
}

/// Sign-function Newton iteration for Hurwitz `A`, `B`:
/// `sign([A −C; 0 −B]) = [−I 2X; 0 I]`.
fn sign_sylvester(a: MatRef<'_, f64>, b: MatRef<'_, f64>, c: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let (n, m) = (a.nrows(), b.nrows());
    let mut ak = a.to_owned();
    let mut bk = b.to_owned();
    let mut ck = -c;
    let mut scaling = true;
    for _ in 0..100 {
        let (ai, ld_a) = la::inverse_logdet(ak.as_ref())?;
        let (bi, ld_b) = la::inverse_logdet(bk.as_ref())?;
        let s = if scaling {
            (-(ld_a + ld_b) / (n + m) as f64).exp()
        } else {
            1.0
        };
        let a_new = (&ak * s + &ai * (1.0 / s)) * 0.5;
        let b_new = (&bk * s + &bi * (1.0 / s)) * 0.5;
        let c_new = (&ck * s + &ai * &ck * &bi * (1.0 / s)) * 0.5;
        let change = la::fro((&a_new - &ak).as_ref()) + la::fro((&b_new - &bk).as_ref());
        let size = la::fro(a_new.as_ref()) + la::fro(b_new.as_ref());
        ak = a_new;
        bk = b_new;
        ck = c_new;
        if !la::all_finite(ck.as_ref()) {
            return None;
        }
        if change <= 1e-2 * size {
            scaling = false;
        }
        if change <= 1e-13 * size {
            break;
        }
    }
    Some(&ck * 0.5)
}
