//! Assembly of the HKM Schur complement `Mᵢⱼ = Σ_blocks tr(Aᵢ X Aⱼ Z⁻¹)` by constraint class
//! (see [`crate::stdform::Formula`]): F2 and F3 column by column, in parallel over columns;
//! F1 batched per block as one matrix product; small blocks with many constraints whole,
//! `Âᵀ K Â` (sequentially: they are small); diagonal blocks as `AᵀDA`.

use crate::linalg;
use crate::solution::BlockValue;
use crate::stdform::{BlockData, ConstraintBlock, Formula, StdForm, Svec};
use faer::linalg::matmul::matmul;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatRef, Par};
use rayon::prelude::*;

/// `M` (both triangles, `m×m`, written over `mat`) for the current `X` and `W = Z⁻¹`.
///
/// Each pair `(i, j)` of a block is computed once, in column `j` of `mat` when `j` is the
/// later of the two in the block's constraint order (`stdform::order_for_assembly`; by
/// variable in diagonal blocks), and lands at `mat[(i, j)]`; the two triangles are then
/// added (`M = L + Lᵀ` off the diagonal).
pub(crate) fn assemble(
    sf: &StdForm,
    x: &[BlockValue],
    w: &[BlockValue],
    parallel: bool,
    mat: &mut Mat<f64>,
    scratch: &mut Scratch,
) {
    let m = sf.m;
    let column = |j: usize, col: &mut [f64], tt: &mut F2Scratch| column_into(sf, x, w, j, col, tt);
    // The `Tᵀ` of F2 columns (`n×r` at most).
    let (tt_rows, tt_cols) = sf
        .blocks
        .iter()
        .flat_map(|bd| {
            let n = bd.block.dim();
            bd.cons
                .iter()
                .filter(|c| c.formula == Formula::RowSparse && !bd.block.is_diag())
                .map(move |c| (n, c.rows.len()))
        })
        .fold((0, 0), |(a, b), (n, r)| (a.max(n), b.max(r)));
    if parallel {
        mat.as_mut()
            .par_col_chunks_mut(1)
            .enumerate()
            .for_each_init(
                || F2Scratch::new(tt_rows, tt_cols),
                |tt, (j, mut c)| {
                    let col = c
                        .rb_mut()
                        .col_mut(0)
                        .try_as_col_major_mut()
                        .expect("contiguous");
                    linalg::vectorized(
                        #[inline(always)]
                        || column(j, col.as_slice_mut(), tt),
                    );
                },
            );
    } else {
        let tt = match &mut scratch.tt {
            Some(t) if (t.tt.nrows(), t.tt.ncols()) == (tt_rows, tt_cols) => t,
            slot => slot.insert(F2Scratch::new(tt_rows, tt_cols)),
        };
        linalg::vectorized(
            #[inline(always)]
            || {
                for j in 0..m {
                    column(j, mat.col_as_slice_mut(j), tt);
                }
            },
        );
    }
    if scratch.f1.len() != sf.blocks.len() {
        scratch.f1 = (0..sf.blocks.len()).map(|_| None).collect();
        scratch.kron = (0..sf.blocks.len()).map(|_| None).collect();
    }
    for (blk, bd) in sf.blocks.iter().enumerate() {
        if let (Some(sv), BlockValue::Dense(xb), BlockValue::Dense(wb)) =
            (&bd.svec, &x[blk], &w[blk])
        {
            if sv.kron {
                let shape = (sv.positions.len(), bd.cons.len());
                let buf = match &mut scratch.kron[blk] {
                    Some(b) if b.shape == shape => b,
                    slot => slot.insert(KronScratch::new(shape)),
                };
                add_kron(bd, sv, xb, wb, mat, buf);
                continue;
            }
            let n = xb.nrows();
            let shape = (sv.positions.len(), sv.f1.len(), bd.cons.len(), n);
            let buf = match &mut scratch.f1[blk] {
                Some(b) if b.shape == shape => b,
                slot => slot.insert(F1Scratch::new(shape)),
            };
            add_f1_batched(bd, sv, xb.as_ref(), wb.as_ref(), parallel, mat, buf);
        }
    }
    linalg::add_transpose_off_diagonal(mat.as_mut());
}

/// Column `j` of the lower triangle of `M` (see [`assemble`]) from the F2 and F3 blocks and
/// the diagonal blocks (F1 and whole blocks are added apart).
#[inline(always)]
fn column_into(
    sf: &StdForm,
    x: &[BlockValue],
    w: &[BlockValue],
    j: usize,
    col: &mut [f64],
    tt: &mut F2Scratch,
) {
    col.fill(0.0);
    for &(blk, idx) in &sf.var_blocks[j] {
        let bd = &sf.blocks[blk];
        match (&x[blk], &w[blk]) {
            (BlockValue::Dense(xb), BlockValue::Dense(wb)) => psd_column(bd, idx, xb, wb, tt, col),
            (BlockValue::Diag(xb), BlockValue::Diag(wb)) => diag_column(bd, idx, xb, wb, col),
            _ => unreachable!("block kinds agree"),
        }
    }
}

/// The F1 contributions of one block, batched as one product `Âᵀ [s_j …]` (see
/// [`crate::stdform::Svec`]).
fn add_f1_batched(
    bd: &BlockData,
    sv: &Svec,
    x: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    parallel: bool,
    mat: &mut Mat<f64>,
    scratch: &mut F1Scratch,
) {
    let n = x.nrows();
    let F1Scratch {
        smat,
        prod,
        g: gbuf,
        ..
    } = scratch;
    let s_column = |k: usize, mut col: faer::ColMut<'_, f64>, buf: &mut GBuffers| {
        let g = dense_g(&bd.cons[sv.f1[k]], x, w, buf);
        for (p, &(a, b)) in sv.positions.iter().enumerate() {
            col[p] = if a == b {
                g[(a, a)]
            } else {
                g[(a, b)] + g[(b, a)]
            };
        }
    };
    if parallel {
        smat.as_mut()
            .par_col_chunks_mut(1)
            .enumerate()
            .for_each_init(
                || GBuffers::new(n),
                |buf, (k, c)| s_column(k, c.col_mut(0), buf),
            );
    } else {
        for k in 0..sv.f1.len() {
            s_column(k, smat.as_mut().col_mut(k), gbuf);
        }
    }
    if let Some(sp) = &sv.ahat_sparse {
        // `Âᵢᵀ s_j` as a gather per earlier constraint `i ≤ j`.
        for (k, &jidx) in sv.f1.iter().enumerate() {
            let j = bd.cons[jidx].var;
            let s = smat.col_as_slice(k);
            for (iidx, ci) in bd.cons[..=jidx].iter().enumerate() {
                let v: f64 = sp.items[sp.start[iidx]..sp.start[iidx + 1]]
                    .iter()
                    .map(|&(p, a)| a * s[p])
                    .sum();
                mat[(ci.var, j)] += v;
            }
        }
        return;
    }
    let par = if parallel { Par::rayon(0) } else { Par::Seq };
    // Column k only needs the rows `..=f1[k]` (the earlier constraints), so the product is
    // taken in chunks of F1 columns against the prefix of Â they need: about half the
    // multiply-adds of the full `Âᵀ [s_j …]` (control5: 157 → ~80 million per iteration).
    let nf1 = sv.f1.len();
    let mut c0 = 0;
    while c0 < nf1 {
        let c1 = (c0 + F1_CHUNK).min(nf1);
        let rows = sv.f1[c1 - 1] + 1;
        matmul(
            prod.as_mut().submatrix_mut(0, c0, rows, c1 - c0),
            Accum::Replace,
            sv.ahat.as_ref().subcols(0, rows).transpose(),
            smat.as_ref().subcols(c0, c1 - c0),
            1.0,
            par,
        );
        c0 = c1;
    }
    for (k, &jidx) in sv.f1.iter().enumerate() {
        let j = bd.cons[jidx].var;
        for (iidx, ci) in bd.cons[..=jidx].iter().enumerate() {
            mat[(ci.var, j)] += prod[(iidx, k)];
        }
    }
}

/// F1 columns per product in [`add_f1_batched`].
const F1_CHUNK: usize = 48;

/// A whole block's contributions `Mᵢⱼ = Σ_pq Âᵢ[p] K_pq Âⱼ[q]` (see
/// [`Svec::kron`](crate::stdform::Svec)): `K_pq = tr(S_p X S_q W)` over the block's positions
/// `p = (a, b)`, `q = (c, d)` (`S_p = E_ab + E_ba`, or `E_aa`), which is `Σ X[b′, c′] W[d′, a′]`
/// over the orientations `(a′, b′)` of `p` and `(c′, d′)` of `q`. With `X` and `W` symmetric
/// the four orientation pairs of two off-diagonal positions read columns `a`, `b` of both:
/// `g_pq = x_b[c] w_a[d] + x_b[d] w_a[c] + x_a[c] w_b[d] + x_a[d] w_b[c]`; on the diagonal the
/// same four terms count each orientation twice, so `K_pq = f_p g_pq f_q` with `f = ½` there
/// and 1 off it, and the halves are folded into the coefficients (`Svec::entries`). Then
/// `K Âⱼ` (one column of `K` per nonzero of `Aⱼ`) and its inner products with the `Âᵢ`.
fn add_kron(
    bd: &BlockData,
    sv: &Svec,
    x: &Mat<f64>,
    w: &Mat<f64>,
    mat: &mut Mat<f64>,
    buf: &mut KronScratch,
) {
    let KronScratch { k, ka, .. } = buf;
    let pos = &sv.positions;
    let np = pos.len();
    for (p, &(a, b)) in pos.iter().enumerate() {
        let (xa, xb, wa, wb) = (
            x.col_as_slice(a),
            x.col_as_slice(b),
            w.col_as_slice(a),
            w.col_as_slice(b),
        );
        let kp = &mut k[p * np..(p + 1) * np];
        for (q, &(c, d)) in pos.iter().enumerate().skip(p) {
            kp[q] = xb[c] * wa[d] + xb[d] * wa[c] + xa[c] * wb[d] + xa[d] * wb[c];
        }
    }
    // Column p holds g_qp for q ≥ p; the rest by symmetry.
    for p in 0..np {
        for q in p + 1..np {
            k[q * np + p] = k[p * np + q];
        }
    }
    // Pair (i, j) of the block's order lands at (var_i, var_j), i ≤ j, as in the columns.
    for (jj, cj) in bd.cons.iter().enumerate() {
        ka.fill(0.0);
        for &(q, v) in &sv.entries[jj] {
            for (t, g) in ka.iter_mut().zip(&k[q * np..(q + 1) * np]) {
                *t += v * g;
            }
        }
        for (ci, ents) in bd.cons[..=jj].iter().zip(&sv.entries) {
            let s: f64 = ents.iter().map(|&(p, v)| v * ka[p]).sum();
            mat[(ci.var, cj.var)] += s;
        }
    }
}

/// The buffers of [`add_kron`] for one block: `K` (column-major) and one column `K Âⱼ`.
pub(crate) struct KronScratch {
    /// (positions, constraints).
    shape: (usize, usize),
    k: Vec<f64>,
    ka: Vec<f64>,
}

impl KronScratch {
    fn new(shape: (usize, usize)) -> Self {
        let npos = shape.0;
        KronScratch {
            shape,
            k: vec![0.0; npos * npos],
            ka: vec![0.0; npos],
        }
    }
}

/// Buffers of the assembly, kept from one iteration to the next (the iterations allocate
/// nothing): per block with F1 columns, [`F1Scratch`].
#[derive(Default)]
pub(crate) struct Scratch {
    f1: Vec<Option<F1Scratch>>,
    /// Per block assembled whole ([`add_kron`]).
    kron: Vec<Option<KronScratch>>,
    /// The buffers of an F2 column (sequential assembly).
    tt: Option<F2Scratch>,
}

/// The buffers of an F2 column ([`psd_column`]): `Tᵀ` (`n×r` at most) and, for the inner
/// products, `X[R, :]` and `T` with each column's `r` entries contiguous.
///
/// Before, each product `X[a, R_kk] Tᵀ[b, kk]` was read through `MatRef` indexing (a bounds
/// test and a stride per entry) and `G_ab`, `G_ba` were summed one after the other: arch0
/// (162 F2 columns of 4–6 rows, 13–21 nonzeros per constraint) took 729 M instructions in
/// its 21 assemblies, now 493 M (the whole `lmi solve` 1,646 M → 1,410 M), with the same
/// products summed in the same order: all 28 answers identical (2026-12-21).
pub(crate) struct F2Scratch {
    tt: Mat<f64>,
    xr: Vec<f64>,
    t: Vec<f64>,
}

impl F2Scratch {
    fn new(n: usize, r: usize) -> Self {
        F2Scratch {
            tt: Mat::zeros(n, r),
            xr: vec![0.0; n * r],
            t: vec![0.0; n * r],
        }
    }
}

/// The buffers of [`add_f1_batched`] for one block: `[s_j …]`, the product `Âᵀ [s_j …]`
/// and those of [`dense_g`].
pub(crate) struct F1Scratch {
    /// (positions, F1 columns, constraints, block order).
    shape: (usize, usize, usize, usize),
    smat: Mat<f64>,
    prod: Mat<f64>,
    g: GBuffers,
}

impl F1Scratch {
    fn new(shape: (usize, usize, usize, usize)) -> Self {
        let (npos, nf1, ncons, n) = shape;
        F1Scratch {
            shape,
            smat: Mat::zeros(npos, nf1),
            prod: Mat::zeros(ncons, nf1),
            g: GBuffers::new(n),
        }
    }
}

/// Scratch of [`dense_g`] for blocks of order `n`.
struct GBuffers {
    xr: Mat<f64>,
    tt: Mat<f64>,
    g: Mat<f64>,
}

impl GBuffers {
    fn new(n: usize) -> Self {
        GBuffers {
            xr: Mat::zeros(n, n),
            tt: Mat::zeros(n, n),
            g: Mat::zeros(n, n),
        }
    }
}

/// `G = X Aⱼ Z⁻¹ = X[:, R] (Aⱼ Z⁻¹)[R, :]` formed densely (in `buf.g`), `R` the nonzero
/// rows; with a [`Cover`](crate::stdform::Cover) `R` of `Aⱼ`,
/// `G = [X[:, R] | X B] [(Aⱼ W)[R, :]ᵀ | W[:, R]]ᵀ`, one product of inner dimension `2|R|`.
fn dense_g<'b>(
    cj: &ConstraintBlock,
    x: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    buf: &'b mut GBuffers,
) -> &'b Mat<f64> {
    if let Some(cv) = &cj.cover {
        let r = cv.rows.len();
        let mut left = buf.xr.as_mut().subcols_mut(0, 2 * r);
        let mut right = buf.tt.as_mut().subcols_mut(0, 2 * r);
        // Only the accumulated halves need zeros: X[:, R] and W[:, R] are copied in.
        left.rb_mut().subcols_mut(r, r).fill(0.0);
        right.rb_mut().subcols_mut(0, r).fill(0.0);
        for (kk, &k) in cv.rows.iter().enumerate() {
            left.rb_mut().col_mut(kk).copy_from(x.col(k));
            right.rb_mut().col_mut(r + kk).copy_from(w.col(k));
        }
        linalg::vectorized(
            #[inline(always)]
            || {
                // (Aⱼ W)[R, :]ᵀ from the cover's part of Aⱼ.
                add_rows_times(&cv.part, &cv.row_start, w, right.rb_mut());
                // (X B)[:, k] = Σ v X[:, a] over B's entries (a, k, v).
                for &(a, kk, v) in &cv.rest {
                    linalg::axpy(col_slice_mut(left.rb_mut(), r + kk), v, col_slice(x, a));
                }
            },
        );
        matmul(
            buf.g.as_mut(),
            Accum::Replace,
            left.rb(),
            right.rb().transpose(),
            1.0,
            Par::Seq,
        );
        return &buf.g;
    }
    let r = cj.rows.len();
    let mut tt = buf.tt.as_mut().subcols_mut(0, r);
    rows_times_into(cj, w, tt.rb_mut());
    let mut xr = buf.xr.as_mut().subcols_mut(0, r);
    for (kk, &k) in cj.rows.iter().enumerate() {
        xr.rb_mut().col_mut(kk).copy_from(x.col(k));
    }
    matmul(
        buf.g.as_mut(),
        Accum::Replace,
        xr.rb(),
        tt.rb().transpose(),
        1.0,
        Par::Seq,
    );
    &buf.g
}

/// Contributions of column `j = bd.cons[idx].var` in a dense block.
#[inline(always)]
fn psd_column(
    bd: &BlockData,
    idx: usize,
    xm: &Mat<f64>,
    wm: &Mat<f64>,
    tt_buf: &mut F2Scratch,
    col: &mut [f64],
) {
    let w = wm.as_ref();
    let cj = &bd.cons[idx];
    let earlier = &bd.cons[..=idx];
    match cj.formula {
        Formula::Sparse => {
            // Σ_{(a,b,v) ∈ Aᵢ} Σ_{(c,d,u) ∈ Aⱼ} v u X[b, c] W[a, d] (W symmetric), with the
            // columns X[:, c] and W[:, d] of Aⱼ's nonzeros taken as slices once for the
            // column and the earlier Aᵢ read from the block's flat list (callgrind,
            // 2026-12-18: theta2, m = 498 with two nonzeros per constraint, spent 157
            // instructions a pair (i, j) on `MatRef` indexing and on walking the
            // constraints' own vectors; its assembly now 176 M instructions instead of
            // 254 M, the `lmi solve` process −10 %, theta1 and qap5 −5 %, every SDPLIB and
            // paper result bit-identical). Up to [`SPARSE_SHORT`] nonzeros in an array, with
            // the inner sum unrolled for up to four.
            let term =
                |&(c, d, u): &(usize, usize, f64)| (xm.col_as_slice(c), wm.col_as_slice(d), u);
            if cj.full.len() <= SPARSE_SHORT {
                let mut terms: [(&[f64], &[f64], f64); SPARSE_SHORT] =
                    [(&[], &[], 0.0); SPARSE_SHORT];
                for (t, e) in terms.iter_mut().zip(&cj.full) {
                    *t = term(e);
                }
                match cj.full.len() {
                    1 => sparse_pairs::<1>(&terms[..1], bd, idx, col),
                    2 => sparse_pairs::<2>(&terms[..2], bd, idx, col),
                    3 => sparse_pairs::<3>(&terms[..3], bd, idx, col),
                    4 => sparse_pairs::<4>(&terms[..4], bd, idx, col),
                    k => sparse_pairs::<0>(&terms[..k], bd, idx, col),
                }
            } else {
                let terms: Vec<_> = cj.full.iter().map(term).collect();
                sparse_pairs::<0>(&terms, bd, idx, col);
            }
        }
        // F1 columns are added in one batch by `add_f1_batched`, whole blocks by
        // `add_kron`.
        Formula::Dense | Formula::Kronecker => {}
        Formula::RowSparse => {
            // (X T)_ab = Σ_kk X[a, R_kk] T[kk, b], only where Aᵢ has a nonzero.
            let (n, r) = (w.nrows(), cj.rows.len());
            let F2Scratch { tt: tt_mat, xr, t } = tt_buf;
            let mut tt = tt_mat.as_mut().submatrix_mut(0, 0, n, r);
            rows_times_into(cj, w, tt.rb_mut());
            // The factors of each inner product as contiguous runs of `r`: `xr[a]` holds
            // X[R, a] (= X[a, R], X exactly symmetric) and `t[b]` holds T[:, b] (column b
            // of `Tᵀ`'s rows), so the sums below read slices instead of indexing `X` and
            // `Tᵀ` entry by entry (the same products in the same order: the same bits).
            let (xr, t) = (&mut xr[..n * r], &mut t[..n * r]);
            // (`max(1)`: a column without rows has empty runs, and `chunks_exact_mut(0)`
            // would panic.)
            for (a, xa) in xr.chunks_exact_mut(r.max(1)).enumerate() {
                let xc = xm.col_as_slice(a);
                for (v, &k) in xa.iter_mut().zip(&cj.rows) {
                    *v = xc[k];
                }
            }
            for (kk, tk) in (0..r).map(|kk| col_slice(tt.rb(), kk)).enumerate() {
                for (b, &v) in tk.iter().enumerate() {
                    t[b * r + kk] = v;
                }
            }
            let (xr, t): (&[f64], &[f64]) = (xr, t);
            fn run(v: &[f64], a: usize, r: usize) -> &[f64] {
                &v[a * r..(a + 1) * r]
            }
            for ci in earlier {
                let mut s = 0.0;
                for &(a, b, v) in &ci.upper {
                    let (xa, tb) = (run(xr, a, r), run(t, b, r));
                    let tb = &tb[..xa.len()];
                    let mut gab = 0.0;
                    if a != b {
                        // G_ab and G_ba as two chains of additions in one loop (each in
                        // its own order; the two interleave instead of waiting on each
                        // other's latency).
                        let (xb, ta) = (run(xr, b, r), run(t, a, r));
                        let (xb, ta) = (&xb[..xa.len()], &ta[..xa.len()]);
                        let mut gba = 0.0;
                        for kk in 0..xa.len() {
                            gab += xa[kk] * tb[kk];
                            gba += xb[kk] * ta[kk];
                        }
                        gab += gba;
                    } else {
                        for kk in 0..xa.len() {
                            gab += xa[kk] * tb[kk];
                        }
                    }
                    s += v * gab;
                }
                col[ci.var] += s;
            }
        }
    }
}

/// The F3 contributions `col[varᵢ] += Σ_{(a,b,v) ∈ Aᵢ} Σ_t v u_t X_t[b] W_t[a]` of the
/// constraints `i ≤ idx` of the block (their nonzeros `bd.flat`), for the terms
/// `(X[:, c], W[:, d], u)` of `Aⱼ`; `N` is their number when it is fixed (so that the inner
/// sum is unrolled), 0 otherwise.
///
/// Each constraint's run of nonzeros is split off the rest of `bd.flat` (not indexed by its
/// start and end), and the columns are cut to the block's order so that one test per
/// nonzero covers its reads: theta2's assemblies (m = 498, two nonzeros per constraint)
/// 209 M → 168 M instructions, 92 a pair → 52, the same operations in the same order
/// (all 28 answers identical); `lmi solve` process time, alternated 15 times, theta2 0.945,
/// theta1 0.956, qap5 0.965 (2026-12-21, AMD EPYC Zen 3, 2-core KVM).
#[inline(always)]
fn sparse_pairs<const N: usize>(
    terms: &[(&[f64], &[f64], f64)],
    bd: &BlockData,
    idx: usize,
    col: &mut [f64],
) {
    let terms: &[(&[f64], &[f64], f64)] = if N > 0 { &terms[..N] } else { terms };
    let n = bd.block.dim();
    // The block's columns cut to its order, so that one test of an entry's indices
    // against `n` covers every term's reads.
    let mut cut: [(&[f64], &[f64], f64); SPARSE_SHORT] = [(&[], &[], 0.0); SPARSE_SHORT];
    let short = terms.len() <= SPARSE_SHORT;
    if short {
        for (c, &(xc, wd, u)) in cut.iter_mut().zip(terms) {
            *c = (&xc[..n], &wd[..n], u);
        }
    }
    let terms: &[(&[f64], &[f64], f64)] = if short { &cut[..terms.len()] } else { terms };
    // Constraint k's nonzeros, one run after the other: each run is split off the rest.
    let mut rest = &bd.flat[..bd.flat_start[idx + 1]];
    for (bounds, &vi) in bd.flat_start[..=idx + 1]
        .windows(2)
        .zip(&bd.flat_var[..=idx])
    {
        let (run, tail) = rest.split_at(bounds[1] - bounds[0]);
        rest = tail;
        let mut s = 0.0;
        for &(a, b, v) in run {
            // The terms and their order of the general F3 loop (X and W are exactly
            // symmetric), so the sum is the same to the last bit. (The indices are the
            // block's by construction; the test lets the reads go unchecked.)
            assert!(
                a < n && b < n,
                "entry ({a}, {b}) outside a block of order {n}"
            );
            for &(xc, wd, u) in terms {
                s += v * u * xc[b] * wd[a];
            }
        }
        col[vi] += s;
    }
}

/// The most nonzeros (both triangles) of a sparse-formula column `Aⱼ` whose terms
/// [`psd_column`] keeps in an array (more go in a vector).
const SPARSE_SHORT: usize = 8;

/// `Tᵀ` (`n×r`, written over `tt`) with `T = (Aⱼ W)[R, :]` for the nonzero rows `R` of `Aⱼ`.
fn rows_times_into(cj: &ConstraintBlock, w: MatRef<'_, f64>, mut tt: faer::MatMut<'_, f64>) {
    tt.fill(0.0);
    linalg::vectorized(
        #[inline(always)]
        || add_rows_times(&cj.full, &cj.row_start, w, tt.rb_mut()),
    );
}

/// Column `kk` of `out` += `Σ v W[:, c]` over the entries `(_, c, v)` of row `kk` of a row
/// list (`entries[row_start[kk]..row_start[kk + 1]]`): `out` gains `(A W)[R, :]ᵀ` for the
/// rows `R` of `A` the list holds (`W` symmetric). Inlined into [`linalg::vectorized`]'s
/// callers.
#[inline(always)]
fn add_rows_times(
    entries: &[(usize, usize, f64)],
    row_start: &[usize],
    w: MatRef<'_, f64>,
    mut out: faer::MatMut<'_, f64>,
) {
    for (kk, range) in row_start.windows(2).enumerate() {
        let col = col_slice_mut(out.rb_mut(), kk);
        for &(_, c, v) in &entries[range[0]..range[1]] {
            linalg::axpy(col, v, col_slice(w, c));
        }
    }
}

/// Column `j` of a matrix whose columns are contiguous (faer's `Mat` and its column
/// ranges), as a slice.
#[inline(always)]
fn col_slice<'a>(a: MatRef<'a, f64>, j: usize) -> &'a [f64] {
    a.col(j)
        .try_as_col_major()
        .expect("contiguous columns")
        .as_slice()
}

/// [`col_slice`], mutable.
#[inline(always)]
fn col_slice_mut<'a>(a: faer::MatMut<'a, f64>, j: usize) -> &'a mut [f64] {
    a.col_mut(j)
        .try_as_col_major_mut()
        .expect("contiguous columns")
        .as_slice_mut()
}

/// Contributions of column `j` in a diagonal block: `Σ_k Aᵢ[k] Aⱼ[k] x_k / z_k`.
#[inline(always)]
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scaling::Scaling;
    use crate::testing::shared_problem as problem;

    /// A symmetric positive definite block `B Bᵀ + I` from a fixed pseudo-random `B` (or a
    /// positive diagonal), different for each `seed`.
    fn spd(like: &BlockValue, seed: u64) -> BlockValue {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        match like {
            BlockValue::Dense(m) => {
                let n = m.nrows();
                let b = Mat::<f64>::from_fn(n, n, |_, _| next());
                let mut a = Mat::<f64>::identity(n, n);
                matmul(
                    a.as_mut(),
                    Accum::Add,
                    b.as_ref(),
                    b.transpose(),
                    1.0,
                    Par::Seq,
                );
                BlockValue::Dense(a)
            }
            BlockValue::Diag(d) => BlockValue::Diag(d.iter().map(|_| 1.0 + next().abs()).collect()),
        }
    }

    fn to_dense(b: &BlockValue) -> Mat<f64> {
        match b {
            BlockValue::Dense(m) => m.clone(),
            BlockValue::Diag(d) => {
                Mat::from_fn(d.len(), d.len(), |i, j| if i == j { d[i] } else { 0.0 })
            }
        }
    }

    /// `Σ_blocks tr(Aᵢ X Aⱼ W)` with every `Aᵢ` formed densely: a reference that shares
    /// nothing with the assembly's formulas.
    fn dense_reference(sf: &StdForm, x: &[BlockValue], w: &[BlockValue]) -> Mat<f64> {
        let m = sf.m;
        let mut out = Mat::<f64>::zeros(m, m);
        for (blk, bd) in sf.blocks.iter().enumerate() {
            let n = bd.block.dim();
            let (xd, wd) = (to_dense(&x[blk]), to_dense(&w[blk]));
            let dense: Vec<(usize, Mat<f64>)> = bd
                .cons
                .iter()
                .map(|cb| {
                    let mut a = Mat::<f64>::zeros(n, n);
                    for &(r, c, v) in &cb.upper {
                        a[(r, c)] = v;
                        a[(c, r)] = v;
                    }
                    (cb.var, a)
                })
                .collect();
            for (vj, aj) in &dense {
                // G = X Aⱼ W
                let g = &xd * aj * &wd;
                for (vi, ai) in &dense {
                    let mut s = 0.0;
                    for c in 0..n {
                        for r in 0..n {
                            s += ai[(r, c)] * g[(c, r)];
                        }
                    }
                    out[(*vi, *vj)] += s;
                }
            }
        }
        out
    }

    /// The whole-block assembly (`add_kron`) and the per-column formulas, F1 batched with a
    /// dense `Â` (the control problems) and with a sparse one (gpp100, qap5), agree with the
    /// dense reference on problems whose small blocks go either way.
    #[test]
    fn whole_blocks_match_a_dense_reference() {
        let cases = [
            ("paper-lmis", "thm1_n4_R1_scaled"),
            ("sdplib", "control1"),
            ("sdplib", "control2"),
            ("sdplib", "truss3"),
            ("sdplib", "hinf1"),
            ("sdplib", "gpp100"),
            ("sdplib", "qap5"),
        ];
        let mut whole_blocks = 0;
        let mut column_blocks = 0;
        let (mut dense_ahat, mut sparse_ahat) = (0, 0);
        for (dir, name) in cases {
            let p = problem(dir, name);
            let sf = StdForm::new(&p, &Scaling::identity(&p));
            let like: Vec<BlockValue> = sf
                .blocks
                .iter()
                .map(|bd| {
                    let n = bd.block.dim();
                    if bd.block.is_diag() {
                        BlockValue::Diag(vec![0.0; n])
                    } else {
                        BlockValue::Dense(Mat::zeros(n, n))
                    }
                })
                .collect();
            let x: Vec<BlockValue> = like
                .iter()
                .enumerate()
                .map(|(k, b)| spd(b, 2 * k as u64 + 1))
                .collect();
            let w: Vec<BlockValue> = like
                .iter()
                .enumerate()
                .map(|(k, b)| spd(b, 2 * k as u64 + 2))
                .collect();
            for bd in &sf.blocks {
                match &bd.svec {
                    Some(sv) if !sv.kron && sv.ahat_sparse.is_some() => sparse_ahat += 1,
                    Some(sv) if !sv.kron => dense_ahat += 1,
                    _ => {}
                }
                match &bd.svec {
                    Some(sv) if sv.kron => whole_blocks += 1,
                    _ if !bd.block.is_diag() => column_blocks += 1,
                    _ => {}
                }
            }
            let mut mat = Mat::<f64>::zeros(sf.m, sf.m);
            assemble(&sf, &x, &w, false, &mut mat, &mut Scratch::default());
            let reference = dense_reference(&sf, &x, &w);
            let scale = reference.norm_max();
            let err = (&mat - &reference).norm_max();
            assert!(err <= 1e-13 * scale, "{name}: {err:e} of {scale:e}");
            // Threads give the same matrix.
            let mut par = Mat::<f64>::zeros(sf.m, sf.m);
            assemble(&sf, &x, &w, true, &mut par, &mut Scratch::default());
            assert!(
                (&par - &mat).norm_max() <= 1e-13 * scale,
                "{name} on threads"
            );
        }
        // Both kinds were exercised.
        assert!(
            whole_blocks > 0 && column_blocks > 0,
            "{whole_blocks} {column_blocks}"
        );
        assert!(
            dense_ahat > 0 && sparse_ahat > 0,
            "{dense_ahat} {sparse_ahat}"
        );
    }
}
