//! Small dense helpers on top of faer (no hand-written kernels that faer has).

use faer::{MatRef, Side};

/// The smallest eigenvalue of a symmetric matrix (`+∞` if empty, NaN on failure).
pub fn min_eigenvalue(a: MatRef<'_, f64>) -> f64 {
    if a.nrows() == 0 {
        return f64::INFINITY;
    }
    if a.nrows() == 1 {
        return a[(0, 0)];
    }
    match a.self_adjoint_eigenvalues(Side::Lower) {
        Ok(ev) => ev.first().copied().unwrap_or(f64::NAN),
        Err(_) => f64::NAN,
    }
}
