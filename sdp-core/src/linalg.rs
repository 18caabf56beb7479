//! Small dense helpers on top of faer (no hand-written kernels that faer has).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::linalg::evd::tridiag;
use faer::{Mat, MatRef, Par};

/// Whether the symmetric `a` (lower triangle read) is numerically positive definite: its
/// Cholesky factorisation succeeds.
///
/// Sequential, unlike faer's high-level `Mat::llt`, which takes faer's global parallelism
/// and so starts rayon's global pool (two threads, about 1 ms, measured on the Theorem 1
/// file: a quarter of the process's time outside the iterations).
pub fn is_positive_definite(a: MatRef<'_, f64>) -> bool {
    let n = a.nrows();
    if n != a.ncols() {
        return false;
    }
    let mut l = Mat::<f64>::zeros(n, n);
    l.copy_from_triangular_lower(a);
    let mut buf = MemBuffer::new(llt::factor::cholesky_in_place_scratch::<f64>(
        n,
        Par::Seq,
        Default::default(),
    ));
    llt::factor::cholesky_in_place(
        l.as_mut(),
        Default::default(),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .is_ok()
}

/// The smallest eigenvalue of a symmetric matrix (`+∞` if empty, NaN on failure), read from
/// its lower triangle.
///
/// faer reduces the matrix to tridiagonal form (Householder, `tridiag_in_place`); the
/// smallest eigenvalue of the tridiagonal matrix is then found by Sturm-sequence bisection
/// to full precision. Only one eigenvalue is needed for a step length, and this costs about
/// half of a full eigenvalue decomposition.
pub fn min_eigenvalue(a: MatRef<'_, f64>) -> f64 {
    min_eigenvalue_below(a, f64::INFINITY).unwrap_or(f64::INFINITY)
}

/// As [`min_eigenvalue`], but `None` when the smallest eigenvalue is not below `threshold`
/// (NaN on non-finite input).
pub(crate) fn min_eigenvalue_below(a: MatRef<'_, f64>, threshold: f64) -> Option<f64> {
    let n = a.nrows();
    if n == 0 {
        return None;
    }
    if n == 1 {
        let v = a[(0, 0)];
        return (v.is_nan() || v < threshold).then_some(v);
    }
    if !a.norm_max().is_finite() {
        return Some(f64::NAN);
    }
    let mut t = Mat::<f64>::zeros(n, n);
    t.copy_from_triangular_lower(a);
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n, n);
    let mut householder = Mat::<f64>::zeros(bs, n - 1);
    let mut buf = MemBuffer::new(tridiag::tridiag_in_place_scratch::<f64>(
        n,
        Par::Seq,
        Default::default(),
    ));
    tridiag::tridiag_in_place(
        t.as_mut(),
        householder.as_mut(),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    );
    let d: Vec<f64> = (0..n).map(|i| t[(i, i)]).collect();
    let e: Vec<f64> = (0..n - 1).map(|i| t[(i + 1, i)]).collect();
    tridiagonal_min_eigenvalue_below(&d, &e, threshold)
}

/// The smallest eigenvalue of the symmetric tridiagonal matrix with diagonal `d` and
/// off-diagonal `e`, by bisection on the Sturm count inside the Gershgorin interval; `None`
/// when it is not below `threshold` (found with one Sturm count, so a block that cannot
/// limit a step costs `O(n)` instead of a bisection).
pub(crate) fn tridiagonal_min_eigenvalue_below(
    d: &[f64],
    e: &[f64],
    threshold: f64,
) -> Option<f64> {
    let n = d.len();
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for i in 0..n {
        let r = if i > 0 { e[i - 1].abs() } else { 0.0 } + if i < n - 1 { e[i].abs() } else { 0.0 };
        lo = lo.min(d[i] - r);
        hi = hi.max(d[i] + r);
    }
    if lo >= threshold {
        return None;
    }
    let scale = lo.abs().max(hi.abs()).max(f64::MIN_POSITIVE);
    // Number of eigenvalues below x (LDLᵀ pivots of T − xI that are negative).
    let count_below = |x: f64| -> usize {
        let mut count = 0;
        let mut q = d[0] - x;
        if q < 0.0 {
            count += 1;
        }
        for i in 1..n {
            let qq = if q == 0.0 { f64::EPSILON * scale } else { q };
            q = d[i] - x - e[i - 1] * e[i - 1] / qq;
            if q < 0.0 {
                count += 1;
            }
        }
        count
    };
    if threshold < hi {
        if count_below(threshold) == 0 {
            return None;
        }
        hi = threshold;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi || hi - lo <= 2.0 * f64::EPSILON * scale {
            break;
        }
        if count_below(mid) >= 1 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_eigenvalue_matches_full_decomposition() {
        for n in [2usize, 3, 4, 5, 9, 30, 64] {
            let b = Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 13) % 11) as f64 - 5.0);
            let a = &b + b.transpose();
            let full = a.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()[0];
            let ours = min_eigenvalue(a.as_ref());
            assert!(
                (ours - full).abs() <= 1e-12 * (1.0 + full.abs()),
                "n = {n}: {ours} vs {full}"
            );
        }
        assert_eq!(
            min_eigenvalue(Mat::<f64>::zeros(0, 0).as_ref()),
            f64::INFINITY
        );
        let diag = Mat::<f64>::from_fn(6, 6, |i, j| if i == j { i as f64 - 2.5 } else { 0.0 });
        assert!((min_eigenvalue(diag.as_ref()) + 2.5).abs() < 1e-14);
    }

    #[test]
    fn positive_definite_is_the_sign_of_the_smallest_eigenvalue() {
        for (shift, expect) in [(-0.5, false), (0.5, true), (0.0, false)] {
            // [[1, 1], [1, 1]] has eigenvalues 0 and 2.
            let a = faer::mat![[1.0 + shift, 1.0], [1.0, 1.0 + shift]];
            assert_eq!(is_positive_definite(a.as_ref()), expect, "shift {shift}");
        }
        assert!(is_positive_definite(Mat::<f64>::zeros(0, 0).as_ref()));
        assert!(!is_positive_definite(Mat::<f64>::zeros(2, 3).as_ref()));
        assert!(!is_positive_definite(faer::mat![[f64::NAN]].as_ref()));
    }
}
