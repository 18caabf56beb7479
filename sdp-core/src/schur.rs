//! Assembly of the HKM Schur complement `Mᵢⱼ = Σ_blocks tr(Aᵢ X Aⱼ Z⁻¹)` by constraint class
//! (see [`crate::stdform::Formula`]), column by column, in parallel over columns.

use crate::solution::BlockValue;
use crate::stdform::{BlockData, ConstraintBlock, Formula, StdForm};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use rayon::prelude::*;

/// `M` (lower triangle filled, `m×m`) for the current `X` and `W = Z⁻¹`.
pub(crate) fn assemble(
    sf: &StdForm,
    x: &[BlockValue],
    w: &[BlockValue],
    parallel: bool,
) -> Mat<f64> {
    let m = sf.m;
    let column = |j: usize| -> Vec<f64> {
        let mut col = vec![0.0; j + 1];
        let mut scratch = Vec::new();
        for &(blk, idx) in &sf.var_blocks[j] {
            let bd = &sf.blocks[blk];
            match (&x[blk], &w[blk]) {
                (BlockValue::Dense(xb), BlockValue::Dense(wb)) => {
                    psd_column(bd, idx, xb.as_ref(), wb.as_ref(), &mut col, &mut scratch)
                }
                (BlockValue::Diag(xb), BlockValue::Diag(wb)) => {
                    diag_column(bd, idx, xb, wb, &mut col)
                }
                _ => unreachable!("block kinds agree"),
            }
        }
        col
    };
    let cols: Vec<Vec<f64>> = if parallel {
        (0..m).into_par_iter().map(column).collect()
    } else {
        (0..m).map(column).collect()
    };
    let mut mat = Mat::zeros(m, m);
    for (j, col) in cols.iter().enumerate() {
        for (i, &v) in col.iter().enumerate() {
            mat[(j, i)] = v;
            mat[(i, j)] = v;
        }
    }
    mat
}

/// `⟨Aᵢ, G⟩` for a dense `G` (not necessarily symmetric): `Σ_{upper} v (G_ab + G_ba)`.
#[inline]
fn inner_upper(upper: &[(usize, usize, f64)], g: MatRef<'_, f64>) -> f64 {
    upper
        .iter()
        .map(|&(a, b, v)| {
            if a == b {
                v * g[(a, a)]
            } else {
                v * (g[(a, b)] + g[(b, a)])
            }
        })
        .sum()
}

/// Contributions of column `j = bd.cons[idx].var` in a dense block.
fn psd_column(
    bd: &BlockData,
    idx: usize,
    x: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    col: &mut [f64],
    scratch: &mut Vec<f64>,
) {
    let cj = &bd.cons[idx];
    let n = x.nrows();
    let earlier = &bd.cons[..=idx];
    match cj.formula {
        Formula::Sparse => {
            for ci in earlier {
                let mut s = 0.0;
                for &(a, b, v) in &ci.full {
                    for &(c, d, u) in &cj.full {
                        s += v * u * x[(b, c)] * w[(d, a)];
                    }
                }
                col[ci.var] += s;
            }
        }
        Formula::RowSparse | Formula::Dense => {
            let t = rows_times(cj, w);
            if cj.formula == Formula::Dense {
                // G = X[:, R] T
                let r = cj.rows.len();
                let mut xr = Mat::<f64>::zeros(n, r);
                for (kk, &k) in cj.rows.iter().enumerate() {
                    xr.col_mut(kk).copy_from(x.col(k));
                }
                let mut g = Mat::<f64>::zeros(n, n);
                matmul(
                    g.as_mut(),
                    Accum::Replace,
                    xr.as_ref(),
                    t.as_ref(),
                    1.0,
                    Par::Seq,
                );
                for ci in earlier {
                    col[ci.var] += inner_upper(&ci.upper, g.as_ref());
                }
            } else {
                // (X T)_ab = Σ_kk X[a, R_kk] T[kk, b], only where Aᵢ has a nonzero.
                scratch.clear();
                for ci in earlier {
                    let mut s = 0.0;
                    for &(a, b, v) in &ci.upper {
                        let mut gab = 0.0;
                        for (kk, &k) in cj.rows.iter().enumerate() {
                            gab += x[(a, k)] * t[(kk, b)];
                        }
                        if a != b {
                            let mut gba = 0.0;
                            for (kk, &k) in cj.rows.iter().enumerate() {
                                gba += x[(b, k)] * t[(kk, a)];
                            }
                            gab += gba;
                        }
                        s += v * gab;
                    }
                    col[ci.var] += s;
                }
            }
        }
    }
}

/// `T = (Aⱼ W)[R, :]`, `r×n`, for the nonzero rows `R` of `Aⱼ`.
fn rows_times(cj: &ConstraintBlock, w: MatRef<'_, f64>) -> Mat<f64> {
    let n = w.nrows();
    let r = cj.rows.len();
    let mut t = Mat::<f64>::zeros(r, n);
    for kk in 0..r {
        for &(_, c, v) in &cj.full[cj.row_start[kk]..cj.row_start[kk + 1]] {
            // row kk of T += v · W[c, :]  (W symmetric: use column c)
            let wc = w.col(c);
            for q in 0..n {
                t[(kk, q)] += v * wc[q];
            }
        }
    }
    t
}

/// Contributions of column `j` in a diagonal block: `Σ_k Aᵢ[k] Aⱼ[k] x_k / z_k`.
fn diag_column(bd: &BlockData, idx: usize, x: &[f64], w: &[f64], col: &mut [f64]) {
    let cj = &bd.cons[idx];
    let j = cj.var;
    for &(k, _, u) in &cj.upper {
        let f = u * x[k] * w[k];
        for &(i, v) in &bd.diag_at[k] {
            if i > j {
                break;
            }
            col[i] += v * f;
        }
    }
}
