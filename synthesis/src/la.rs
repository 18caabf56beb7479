//! Small crate-internal helpers on top of faer: validation, checked solves, eigenvalues.
//!
//! No numerical kernel is written here; everything delegates to faer.

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{c64, Mat, MatRef, Side};

use crate::error::{NonFiniteError, ShapeError};

/// Checks that `m` is `rows×cols`.
pub(crate) fn expect_shape(
    name: &str,
    m: MatRef<'_, f64>,
    rows: usize,
    cols: usize,
    what: &str,
) -> Result<(), ShapeError> {
    if m.nrows() == rows && m.ncols() == cols {
        Ok(())
    } else {
        Err(ShapeError {
            matrix: name.to_string(),
            expected: format!("{rows}×{cols} ({what})"),
            rows: m.nrows(),
            cols: m.ncols(),
        })
    }
}

/// Checks that `m` is square and returns its order.
pub(crate) fn expect_square(name: &str, m: MatRef<'_, f64>) -> Result<usize, ShapeError> {
    if m.nrows() == m.ncols() {
        Ok(m.nrows())
    } else {
        Err(ShapeError {
            matrix: name.to_string(),
            expected: "square".to_string(),
            rows: m.nrows(),
            cols: m.ncols(),
        })
    }
}

/// Checks that every entry of `m` is finite.
pub(crate) fn expect_finite(name: &str, m: MatRef<'_, f64>) -> Result<(), NonFiniteError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let v = m[(i, j)];
            if !v.is_finite() {
                return Err(NonFiniteError {
                    matrix: name.to_string(),
                    row: i,
                    col: j,
                    value: v,
                    rows: m.nrows(),
                    cols: m.ncols(),
                });
            }
        }
    }
    Ok(())
}

/// True when every entry is finite.
pub(crate) fn all_finite(m: MatRef<'_, f64>) -> bool {
    expect_finite("", m).is_ok()
}

/// Frobenius norm.
pub(crate) fn fro(m: MatRef<'_, f64>) -> f64 {
    m.norm_l2()
}

/// Relative asymmetry ‖M − Mᵀ‖_F / max(‖M‖_F, tiny).
pub(crate) fn asymmetry(m: MatRef<'_, f64>) -> f64 {
    let d = m - m.transpose();
    let nm = fro(m);
    if nm == 0.0 {
        0.0
    } else {
        fro(d.as_ref()) / nm
    }
}

/// (M + Mᵀ)/2.
pub(crate) fn sym(m: MatRef<'_, f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]))
}

/// Eigenvalues of a general real square matrix (complex, unordered).
/// `None` when faer's QR iteration does not converge or the input is not finite.
pub(crate) fn eigenvalues(m: MatRef<'_, f64>) -> Option<Vec<c64>> {
    if m.nrows() == 0 {
        return Some(Vec::new());
    }
    if !all_finite(m) {
        return None;
    }
    m.eigenvalues().ok()
}

/// Largest real part of a list of eigenvalues (−∞ for an empty list).
pub(crate) fn max_real_part(eigs: &[c64]) -> f64 {
    eigs.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max)
}

/// Singular values in nonincreasing order (`None` on failure).
pub(crate) fn singular_values(m: MatRef<'_, f64>) -> Option<Vec<f64>> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Some(Vec::new());
    }
    if !all_finite(m) {
        return None;
    }
    m.singular_values().ok()
}

/// Reciprocal 2-norm condition number σ_min/σ_max of a square matrix (0 when singular or on
/// failure, 1 for the empty matrix).
pub(crate) fn rcond(m: MatRef<'_, f64>) -> f64 {
    match singular_values(m) {
        Some(s) if s.is_empty() => 1.0,
        Some(s) => {
            let (mx, mn) = (s[0], s[s.len() - 1]);
            if mx == 0.0 || !mx.is_finite() {
                0.0
            } else {
                mn / mx
            }
        }
        None => 0.0,
    }
}

/// Threshold below which [`rcond`] is treated as singular.
pub(crate) fn singular_threshold(n: usize) -> f64 {
    (n.max(1) as f64) * 16.0 * f64::EPSILON
}

/// Solves `A X = B` for square `A` with a partial-pivoting LU. Returns `None` when `A` is
/// numerically singular (reciprocal condition below [`singular_threshold`]) or the result is not
/// finite.
pub(crate) fn solve_checked(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    if n == 0 {
        return Some(Mat::zeros(0, b.ncols()));
    }
    if rcond(a) <= singular_threshold(n) {
        return None;
    }
    let x = a.partial_piv_lu().solve(b);
    all_finite(x.as_ref()).then_some(x)
}

/// Inverse and log|det| from one LU factorisation (`None` if singular / non-finite).
pub(crate) fn inverse_logdet(a: MatRef<'_, f64>) -> Option<(Mat<f64>, f64)> {
    let lu = a.partial_piv_lu();
    let u = lu.U();
    let mut logdet = 0.0;
    for i in 0..u.nrows() {
        let d = u[(i, i)].abs();
        if d == 0.0 || !d.is_finite() {
            return None;
        }
        logdet += d.ln();
    }
    let inv = lu.inverse();
    all_finite(inv.as_ref()).then_some((inv, logdet))
}

/// Solves `R X = B` with `R` symmetric positive definite (Cholesky). `None` if `R` is not
/// positive definite.
pub(crate) fn solve_spd(r: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Option<Mat<f64>> {
    if r.nrows() == 0 {
        return Some(Mat::zeros(0, b.ncols()));
    }
    let llt = r.llt(Side::Lower).ok()?;
    let x = llt.solve(b);
    all_finite(x.as_ref()).then_some(x)
}

/// Smallest eigenvalue of a symmetric matrix (`NaN` on failure).
pub(crate) fn min_sym_eigenvalue(m: MatRef<'_, f64>) -> f64 {
    if m.nrows() == 0 {
        return f64::INFINITY;
    }
    let s = sym(m);
    match s.self_adjoint_eigenvalues(Side::Lower) {
        Ok(v) => v.first().copied().unwrap_or(f64::NAN),
        Err(_) => f64::NAN,
    }
}

/// Block matrix `[a b; c d]`.
pub(crate) fn block2(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    d: MatRef<'_, f64>,
) -> Mat<f64> {
    let (r1, c1) = (a.nrows(), a.ncols());
    let mut m = Mat::zeros(r1 + c.nrows(), c1 + b.ncols());
    m.as_mut().submatrix_mut(0, 0, r1, c1).copy_from(a);
    m.as_mut().submatrix_mut(0, c1, r1, b.ncols()).copy_from(b);
    m.as_mut().submatrix_mut(r1, 0, c.nrows(), c1).copy_from(c);
    m.as_mut()
        .submatrix_mut(r1, c1, d.nrows(), d.ncols())
        .copy_from(d);
    m
}

/// Vertical stack `[a; b]`.
pub(crate) fn vstack(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut m = Mat::zeros(a.nrows() + b.nrows(), a.ncols());
    m.as_mut()
        .submatrix_mut(0, 0, a.nrows(), a.ncols())
        .copy_from(a);
    m.as_mut()
        .submatrix_mut(a.nrows(), 0, b.nrows(), b.ncols())
        .copy_from(b);
    m
}
