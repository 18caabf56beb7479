//! The interior-point method's arithmetic on block matrices, in place: every buffer is
//! allocated once per solve (in [`Workspace`]) and reused by every iteration, and every dense
//! kernel runs through faer with an explicit [`Par`] (never faer's global setting, which
//! would wake the rayon pool for 5×5 blocks).

use crate::solution::BlockValue;
use crate::stdform::StdForm;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use faer::linalg::evd::tridiag;
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Block orders from which the dense kernels of one block use both cores (when the solve
/// runs in parallel at all): below this, waking the pool costs more than it saves.
const PAR_BLOCK_ORDER: usize = 96;

/// The parallelism of a dense kernel on a block of order `n`.
pub(crate) fn block_par(n: usize, parallel: bool) -> Par {
    if parallel && n >= PAR_BLOCK_ORDER {
        Par::rayon(0)
    } else {
        Par::Seq
    }
}

/// Zeros with the block structure of `a`.
pub(crate) fn zeros_like(a: &[BlockValue]) -> Vec<BlockValue> {
    a.iter()
        .map(|b| match b {
            BlockValue::Dense(g) => BlockValue::Dense(Mat::zeros(g.nrows(), g.ncols())),
            BlockValue::Diag(d) => BlockValue::Diag(vec![0.0; d.len()]),
        })
        .collect()
}

/// `dst = src` (same structure).
pub(crate) fn copy_blocks(dst: &mut [BlockValue], src: &[BlockValue]) {
    for (d, s) in dst.iter_mut().zip(src) {
        match (d, s) {
            (BlockValue::Dense(p), BlockValue::Dense(q)) => copy_mat(p, q),
            (BlockValue::Diag(p), BlockValue::Diag(q)) => p.copy_from_slice(q),
            _ => unreachable!("same structure"),
        }
    }
}

/// `dst = s·w − b − c` (`c` optional), entry by entry in that order: the operations of a
/// scaling and then [`axpy_in_place`] with `−1` for `b` and for `c`, in one pass.
pub(crate) fn scale_sub_into(
    dst: &mut [BlockValue],
    s: f64,
    w: &[BlockValue],
    b: &[BlockValue],
    c: Option<&[BlockValue]>,
) {
    crate::linalg::vectorized(
        #[inline(always)]
        || {
            for (k, (d, v)) in dst.iter_mut().zip(w).enumerate() {
                match (d, v, &b[k], c.map(|c| &c[k])) {
                    (BlockValue::Dense(p), BlockValue::Dense(q), BlockValue::Dense(r), t) => {
                        let t = t.map(|t| match t {
                            BlockValue::Dense(t) => t,
                            BlockValue::Diag(_) => unreachable!("same structure"),
                        });
                        for j in 0..p.ncols() {
                            scale_sub_slices(
                                p.col_as_slice_mut(j),
                                s,
                                q.col_as_slice(j),
                                r.col_as_slice(j),
                                t.map(|t| t.col_as_slice(j)),
                            );
                        }
                    }
                    (BlockValue::Diag(p), BlockValue::Diag(q), BlockValue::Diag(r), t) => {
                        let t = t.map(|t| match t {
                            BlockValue::Diag(t) => &t[..],
                            BlockValue::Dense(_) => unreachable!("same structure"),
                        });
                        scale_sub_slices(p, s, q, r, t);
                    }
                    _ => unreachable!("same structure"),
                }
            }
        },
    )
}

/// [`scale_sub_into`] on one column (or diagonal): `x = s·y − z − u`, in that order.
#[inline(always)]
fn scale_sub_slices(x: &mut [f64], s: f64, y: &[f64], z: &[f64], u: Option<&[f64]>) {
    match u {
        None => {
            for ((x, &y), &z) in x.iter_mut().zip(y).zip(z) {
                *x = s * y;
                *x -= z;
            }
        }
        Some(u) => {
            for (((x, &y), &z), &u) in x.iter_mut().zip(y).zip(z).zip(u) {
                *x = s * y;
                *x -= z;
                *x -= u;
            }
        }
    }
}

/// `dst = a − b`, entry by entry: the operations of [`axpy_into`] with `−1` (`1·a` is `a`
/// itself), in one pass.
pub(crate) fn sub_into(dst: &mut [BlockValue], a: &[BlockValue], b: &[BlockValue]) {
    scale_sub_into(dst, 1.0, a, b, None);
}

/// `a += alpha·b`.
pub(crate) fn axpy_in_place(a: &mut [BlockValue], alpha: f64, b: &[BlockValue]) {
    crate::linalg::vectorized(
        #[inline(always)]
        || {
            for (u, v) in a.iter_mut().zip(b) {
                match (u, v) {
                    (BlockValue::Dense(p), BlockValue::Dense(q)) => {
                        zip_cols(p, q, |x, y| *x += alpha * y)
                    }
                    (BlockValue::Diag(p), BlockValue::Diag(q)) => {
                        p.iter_mut().zip(q).for_each(|(x, y)| *x += alpha * y)
                    }
                    _ => unreachable!("same structure"),
                }
            }
        },
    )
}

/// `out = a + alpha·b`.
pub(crate) fn axpy_into(out: &mut [BlockValue], a: &[BlockValue], alpha: f64, b: &[BlockValue]) {
    copy_blocks(out, a);
    axpy_in_place(out, alpha, b);
}

#[inline(always)]
fn zip_cols(p: &mut Mat<f64>, q: &Mat<f64>, f: impl Fn(&mut f64, f64)) {
    for j in 0..p.ncols() {
        p.col_as_slice_mut(j)
            .iter_mut()
            .zip(q.col_as_slice(j))
            .for_each(|(a, &b)| f(a, b));
    }
}

/// `dst = src` (same shape), column by column: faer's `copy_from` is generic over strides
/// and costs several times the copy itself on the small blocks.
pub(crate) fn copy_mat(dst: &mut Mat<f64>, src: &Mat<f64>) {
    for j in 0..dst.ncols() {
        dst.col_as_slice_mut(j).copy_from_slice(src.col_as_slice(j));
    }
}

/// `dst = srcᵀ` (square, same order): faer's strided copy from order 16 on, where its
/// blocking pays for its set-up.
fn copy_transposed(dst: &mut Mat<f64>, src: &Mat<f64>) {
    let n = dst.nrows();
    if n >= 16 {
        dst.copy_from(src.transpose());
        return;
    }
    for j in 0..n {
        let d = dst.col_as_slice_mut(j);
        for (i, v) in d.iter_mut().enumerate() {
            *v = src.col_as_slice(i)[j];
        }
    }
}

/// Whether every entry is finite.
pub(crate) fn all_finite(a: &Mat<f64>) -> bool {
    // `&` rather than `&&` within a column, so that the loop vectorises.
    (0..a.ncols()).all(|j| {
        a.col_as_slice(j)
            .iter()
            .fold(true, |ok, v| ok & v.is_finite())
    })
}

/// Replaces every dense block by its symmetric part `(G + Gᵀ)/2`.
pub(crate) fn sym_in_place(a: &mut [BlockValue]) {
    for b in a {
        if let BlockValue::Dense(g) = b {
            symmetrize_in_place(g.as_mut());
        }
    }
}

/// Zeros the strictly upper triangle (a Cholesky factor computed in place leaves the
/// input there).
fn zero_upper(mut g: MatMut<'_, f64>) {
    for j in 1..g.ncols() {
        for i in 0..j.min(g.nrows()) {
            g[(i, j)] = 0.0;
        }
    }
}

fn symmetrize_in_place(mut g: MatMut<'_, f64>) {
    for j in 0..g.ncols() {
        for i in j + 1..g.nrows() {
            let v = 0.5 * (g[(i, j)] + g[(j, i)]);
            g[(i, j)] = v;
            g[(j, i)] = v;
        }
    }
}

/// `out = P Q R` (dense: `P (Q R)` with `tmp` holding `Q R`; diagonal: elementwise).
pub(crate) fn triple_into(
    out: &mut BlockValue,
    p: &BlockValue,
    q: &BlockValue,
    r: &BlockValue,
    tmp: &mut Mat<f64>,
    parallel: bool,
) {
    match (out, p, q, r) {
        (
            BlockValue::Dense(o),
            BlockValue::Dense(p),
            BlockValue::Dense(q),
            BlockValue::Dense(r),
        ) => {
            let par = block_par(o.nrows(), parallel);
            matmul(
                tmp.as_mut(),
                Accum::Replace,
                q.as_ref(),
                r.as_ref(),
                1.0,
                par,
            );
            matmul(
                o.as_mut(),
                Accum::Replace,
                p.as_ref(),
                tmp.as_ref(),
                1.0,
                par,
            );
        }
        (BlockValue::Diag(o), BlockValue::Diag(p), BlockValue::Diag(q), BlockValue::Diag(r)) => {
            for (k, v) in o.iter_mut().enumerate() {
                *v = p[k] * q[k] * r[k];
            }
        }
        _ => unreachable!("same structure"),
    }
}

/// `out = (P S) R` for a dense block whose `S` is zero outside `pattern` (`𝒜*(y)` of the
/// block's constraints): `P S` by the pattern's columns, `(P S)[:, k] = Σ_a S[a, k] P[:, a]`
/// (`nnz · n` multiply-adds), then one dense product, where [`triple_into`]'s `P (S R)`
/// takes two.
fn times_pattern_into(
    out: &mut Mat<f64>,
    p: &Mat<f64>,
    s: &Mat<f64>,
    pattern: &crate::stdform::Pattern,
    r: &Mat<f64>,
    tmp: &mut Mat<f64>,
    parallel: bool,
) {
    let n = p.nrows();
    assert!(
        pattern.start.len() == n + 1 && pattern.rows.iter().all(|&a| a < n),
        "times_pattern_into: a pattern of another order"
    );
    crate::linalg::vectorized(
        #[inline(always)]
        || {
            for k in 0..n {
                let col = tmp.col_as_slice_mut(k);
                col.fill(0.0);
                let sk = s.col_as_slice(k);
                for &a in &pattern.rows[pattern.start[k]..pattern.start[k + 1]] {
                    let v = sk[a];
                    if v != 0.0 {
                        crate::linalg::axpy(col, v, p.col_as_slice(a));
                    }
                }
            }
        },
    );
    matmul(
        out.as_mut(),
        Accum::Replace,
        tmp.as_ref(),
        r.as_ref(),
        1.0,
        block_par(n, parallel),
    );
}

/// Whether the dense block `s` is zero outside `pattern` (a pass over its entries, against
/// the `n³` a product takes).
fn within_pattern(s: &Mat<f64>, pattern: &crate::stdform::Pattern) -> bool {
    let n = s.nrows();
    if pattern.start.len() != n + 1 {
        return false;
    }
    (0..n).all(|k| {
        let mut rows = pattern.rows[pattern.start[k]..pattern.start[k + 1]]
            .iter()
            .peekable();
        s.col_as_slice(k).iter().enumerate().all(|(a, &v)| {
            if rows.peek() == Some(&&a) {
                rows.next();
                true
            } else {
                v == 0.0
            }
        })
    })
}

/// Which sparse pattern of a dense block a product may use ([`triple_pattern_blocks`]).
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum PatternOf {
    /// `S = 𝒜*(y)` of the standard form's constraints: within `pattern` by construction.
    Constraints,
    /// `S = R_d` or a direction `ΔZ`: within `pattern_c` (the constraints' positions, `C`'s
    /// and the diagonal) once `Z` starts diagonal, checked at each use ([`within_pattern`]:
    /// an iterate that did not, a warm start's, takes the dense product).
    WithC,
}

/// `out[k] = P[k] S[k] R[k]` for every block: by [`times_pattern_into`] where the block
/// keeps the pattern `which` names (and, for [`PatternOf::WithC`], `S` lies within it),
/// else [`triple_into`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn triple_pattern_blocks(
    out: &mut [BlockValue],
    sf: &StdForm,
    p: &[BlockValue],
    s: &[BlockValue],
    r: &[BlockValue],
    which: PatternOf,
    tmp: &mut OrderScratch,
    parallel: bool,
) {
    for (k, (((o, p), s), r)) in out.iter_mut().zip(p).zip(s).zip(r).enumerate() {
        let pattern = match which {
            PatternOf::Constraints => &sf.blocks[k].pattern,
            PatternOf::WithC => &sf.blocks[k].pattern_c,
        };
        match (pattern, &mut *o, p, s, r) {
            (
                Some(pat),
                BlockValue::Dense(o),
                BlockValue::Dense(p),
                BlockValue::Dense(s),
                BlockValue::Dense(r),
            ) if which == PatternOf::Constraints || within_pattern(s, pat) => {
                times_pattern_into(o, p, s, pat, r, tmp.for_block(k), parallel)
            }
            _ => triple_into(o, p, s, r, tmp.for_block(k), parallel),
        }
    }
}

/// `out[k] = X[k] ΔZ[k] W[k]` for `ΔZ = R_d − A` (`A = 𝒜*(Δy)` of `sf`'s constraints),
/// given `xrdw = X R_d W`: where the block keeps a sparse pattern, `X R_d W − (X A) W`
/// ([`times_pattern_into`]), else `X (ΔZ W)` ([`triple_into`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn x_dz_w_blocks(
    out: &mut [BlockValue],
    sf: &StdForm,
    x: &[BlockValue],
    dz: &[BlockValue],
    a: &[BlockValue],
    xrdw: &[BlockValue],
    w: &[BlockValue],
    tmp: &mut OrderScratch,
    parallel: bool,
) {
    for (k, o) in out.iter_mut().enumerate() {
        match (
            &sf.blocks[k].pattern,
            &mut *o,
            &x[k],
            &a[k],
            &xrdw[k],
            &w[k],
        ) {
            (
                Some(pat),
                BlockValue::Dense(o),
                BlockValue::Dense(x),
                BlockValue::Dense(a),
                BlockValue::Dense(xr),
                BlockValue::Dense(w),
            ) => {
                times_pattern_into(o, x, a, pat, w, tmp.for_block(k), parallel);
                crate::linalg::vectorized(
                    #[inline(always)]
                    || {
                        for j in 0..o.ncols() {
                            for (v, r) in o.col_as_slice_mut(j).iter_mut().zip(xr.col_as_slice(j)) {
                                *v = r - *v;
                            }
                        }
                    },
                );
            }
            _ => triple_into(o, &x[k], &dz[k], &w[k], tmp.for_block(k), parallel),
        }
    }
}

/// `out[k] = P[k] Q[k] R[k]` for every block.
pub(crate) fn triple_blocks(
    out: &mut [BlockValue],
    p: &[BlockValue],
    q: &[BlockValue],
    r: &[BlockValue],
    tmp: &mut OrderScratch,
    parallel: bool,
) {
    for (k, (((o, p), q), r)) in out.iter_mut().zip(p).zip(q).zip(r).enumerate() {
        triple_into(o, p, q, r, tmp.for_block(k), parallel);
    }
}

/// The dense-block orders of a block structure, for scratch kept once per order by kernels
/// that visit one block at a time: per block, the index of its order among `orders` (the
/// distinct orders in order of first appearance; 0 stands for every diagonal block).
fn order_slots(like: &[BlockValue]) -> (Vec<usize>, Vec<usize>) {
    let mut slot = Vec::with_capacity(like.len());
    let mut orders = Vec::new();
    let mut slot_of: std::collections::HashMap<usize, usize> = Default::default();
    for b in like {
        let n = match b {
            BlockValue::Dense(g) => g.nrows(),
            BlockValue::Diag(_) => 0,
        };
        slot.push(*slot_of.entry(n).or_insert_with(|| {
            orders.push(n);
            orders.len() - 1
        }));
    }
    (slot, orders)
}

/// One `n×n` scratch matrix per order `n` of the dense blocks of a block structure (empty
/// for diagonal blocks): [`triple_blocks`] visits one block at a time, so blocks of one
/// order share it (20,000 blocks of order 2 keep one, not 20,000).
pub(crate) struct OrderScratch {
    /// Per block, the index of its order's matrix in `mats`.
    slot: Vec<usize>,
    mats: Vec<Mat<f64>>,
}

impl OrderScratch {
    /// The scratch for blocks shaped like `like`.
    pub(crate) fn new(like: &[BlockValue]) -> Self {
        let (slot, orders) = order_slots(like);
        let mats = orders.iter().map(|&n| Mat::zeros(n, n)).collect();
        OrderScratch { slot, mats }
    }

    /// The matrix for block `k`.
    fn for_block(&mut self, k: usize) -> &mut Mat<f64> {
        &mut self.mats[self.slot[k]]
    }
}

/// Whether `blocks` has the standard form's blocks, each of its order: what lets
/// [`op_at_into`] and [`op_a_into`] index the entries of the constraints unchecked.
fn has_orders_of(blocks: &[BlockValue], sf: &StdForm) -> bool {
    blocks.len() == sf.blocks.len()
        && blocks.iter().zip(&sf.blocks).all(|(g, bd)| match g {
            BlockValue::Dense(g) => g.nrows() == bd.block.dim() && g.ncols() == bd.block.dim(),
            BlockValue::Diag(d) => d.len() == bd.block.dim(),
        })
}

/// `out = 𝒜*(y) = Σ yᵢ Aᵢ`.
pub(crate) fn op_at_into(sf: &StdForm, y: &[f64], out: &mut [BlockValue]) {
    crate::linalg::vectorized(
        #[inline(always)]
        || {
            // As in `op_a_into`: the blocks' orders checked once, so that the entries are
            // written without a bounds check each (infp1: 3.95 M of its solve's 27 M
            // instructions went to this function with faer's checked indexing).
            assert!(
                has_orders_of(out, sf),
                "op_at_into: blocks of the wrong order"
            );
            for (blk, bd) in sf.blocks.iter().enumerate() {
                let target = &mut out[blk];
                match target {
                    BlockValue::Dense(g) => g.fill(0.0),
                    BlockValue::Diag(d) => d.iter_mut().for_each(|v| *v = 0.0),
                }
                for cb in &bd.cons {
                    let yi = y[cb.var];
                    if yi == 0.0 {
                        continue;
                    }
                    match target {
                        BlockValue::Dense(g) => {
                            let mut g = g.as_mut();
                            for &(a, b, v) in &cb.upper {
                                // SAFETY: a, b < the block's order = g's (asserted above).
                                unsafe {
                                    *g.rb_mut().get_mut_unchecked(a, b) += yi * v;
                                    if a != b {
                                        *g.rb_mut().get_mut_unchecked(b, a) += yi * v;
                                    }
                                }
                            }
                        }
                        BlockValue::Diag(d) => {
                            for &(a, _, v) in &cb.upper {
                                d[a] += yi * v;
                            }
                        }
                    }
                }
            }
        },
    )
}

/// `out = 𝒜(H)`, `out[i] = ⟨Aᵢ, H⟩` (for a dense `H`, its symmetric part).
pub(crate) fn op_a_into(sf: &StdForm, h: &[BlockValue], out: &mut [f64]) {
    crate::linalg::vectorized(
        #[inline(always)]
        || {
            // Every entry (a, b) of a constraint's block lies inside the block (checked when the
            // problem was built); the blocks of `h` must have the standard form's orders, checked
            // here once so that the sums can read the entries without a bounds check each.
            assert!(has_orders_of(h, sf), "op_a_into: blocks of the wrong order");
            for (i, o) in out.iter_mut().enumerate().take(sf.m) {
                *o = sf.var_blocks[i]
                    .iter()
                    .map(|&(blk, idx)| {
                        let cb = &sf.blocks[blk].cons[idx];
                        match &h[blk] {
                            BlockValue::Dense(g) => {
                                let g = g.as_ref();
                                // SAFETY: a, b < the block's order = g's (asserted above).
                                let at = |a: usize, b: usize| unsafe { *g.get_unchecked(a, b) };
                                cb.upper
                                    .iter()
                                    .map(|&(a, b, v)| {
                                        if a == b {
                                            v * at(a, a)
                                        } else {
                                            v * (at(a, b) + at(b, a))
                                        }
                                    })
                                    .sum::<f64>()
                            }
                            BlockValue::Diag(d) => {
                                cb.upper.iter().map(|&(a, _, v)| v * d[a]).sum::<f64>()
                            }
                        }
                    })
                    .sum();
            }
        },
    )
}

/// Scratch of one solve: the largest faer stack any block kernel needs, and two dense
/// buffers and a Householder buffer for the step lengths per block order (the step lengths
/// visit one block at a time, so blocks of one order share them: 20,000 blocks of order 2
/// keep one set, not 20,000).
pub(crate) struct Workspace {
    buf: MemBuffer,
    /// Per block, the index of its order's buffers in `sq` and `householder`.
    slot: Vec<usize>,
    /// Per order of dense block: two `n×n` buffers (empty for diagonal blocks).
    sq: Vec<(Mat<f64>, Mat<f64>)>,
    /// Per order: the Householder factor buffer of the tridiagonal reduction.
    householder: Vec<Mat<f64>>,
    /// Diagonal and off-diagonal of the tridiagonal matrix.
    d: Vec<f64>,
    e: Vec<f64>,
}

impl Workspace {
    /// Buffers for blocks shaped like `like` and Schur complements of order `m`.
    pub(crate) fn new(like: &[BlockValue], m: usize, parallel: bool) -> Self {
        let mut req = StackReq::EMPTY;
        let mut nmax = 0;
        let (slot, orders) = order_slots(like);
        let mut sq = Vec::with_capacity(orders.len());
        let mut householder = Vec::with_capacity(orders.len());
        for &n in &orders {
            match n {
                1.. => {
                    let par = block_par(n, parallel);
                    nmax = nmax.max(n);
                    req = req.or(llt::factor::cholesky_in_place_scratch::<f64>(
                        n,
                        par,
                        Default::default(),
                    ));
                    req = req.or(llt::inverse::inverse_scratch::<f64>(n, par));
                    if n >= 2 {
                        req = req.or(tridiag::tridiag_in_place_scratch::<f64>(
                            n,
                            Par::Seq,
                            Default::default(),
                        ));
                        let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(
                            n, n,
                        );
                        householder.push(Mat::zeros(bs, n - 1));
                    } else {
                        householder.push(Mat::zeros(0, 0));
                    }
                    sq.push((Mat::zeros(n, n), Mat::zeros(n, n)));
                }
                // The diagonal blocks' slot.
                0 => {
                    sq.push((Mat::zeros(0, 0), Mat::zeros(0, 0)));
                    householder.push(Mat::zeros(0, 0));
                }
            }
        }
        let mpar = if parallel { Par::rayon(0) } else { Par::Seq };
        req = req.or(llt::factor::cholesky_in_place_scratch::<f64>(
            m,
            mpar,
            Default::default(),
        ));
        Workspace {
            buf: MemBuffer::new(req),
            slot,
            sq,
            householder,
            d: Vec::with_capacity(nmax),
            e: Vec::with_capacity(nmax),
        }
    }
}

/// Cholesky factors (lower triangle; the upper one is garbage) of a block matrix, and, for
/// `Z`, the inverse `W = Z⁻¹`.
pub(crate) struct Factor {
    /// Per dense block the factor `L` (lower triangle), empty for diagonal blocks.
    pub l: Vec<Mat<f64>>,
}

impl Factor {
    /// Buffers for blocks shaped like `like`.
    pub(crate) fn new(like: &[BlockValue]) -> Self {
        Factor {
            l: like
                .iter()
                .map(|b| match b {
                    BlockValue::Dense(g) => Mat::zeros(g.nrows(), g.ncols()),
                    BlockValue::Diag(_) => Mat::zeros(0, 0),
                })
                .collect(),
        }
    }

    /// Factors `a` in place of the previous factor; fills `inv` with `a⁻¹` (symmetric) when
    /// given. `false` if `a` is not numerically positive definite.
    pub(crate) fn factor(
        &mut self,
        a: &[BlockValue],
        inv: Option<&mut [BlockValue]>,
        ws: &mut Workspace,
        parallel: bool,
    ) -> bool {
        for (k, b) in a.iter().enumerate() {
            match b {
                BlockValue::Dense(g) => {
                    let n = g.nrows();
                    let par = block_par(n, parallel);
                    let l = &mut self.l[k];
                    copy_mat(l, g);
                    let stack = MemStack::new(&mut ws.buf);
                    if llt::factor::cholesky_in_place(
                        l.as_mut(),
                        Default::default(),
                        par,
                        stack,
                        Default::default(),
                    )
                    .is_err()
                    {
                        return false;
                    }
                    if (0..n).any(|i| !(l[(i, i)] > 0.0) || !l[(i, i)].is_finite()) {
                        return false;
                    }
                    zero_upper(l.as_mut());
                }
                BlockValue::Diag(d) => {
                    if d.iter().any(|v| !(*v > 0.0) || !v.is_finite()) {
                        return false;
                    }
                }
            }
        }
        if let Some(inv) = inv {
            self.invert(a, inv, ws, parallel);
        }
        true
    }

    /// `a⁻¹` (symmetric) into `inv` from the factor this holds, which must be `a`'s (the
    /// last successful [`Factor::factor`] of `a`).
    pub(crate) fn invert(
        &self,
        a: &[BlockValue],
        inv: &mut [BlockValue],
        ws: &mut Workspace,
        parallel: bool,
    ) {
        for (k, b) in a.iter().enumerate() {
            match (b, &mut inv[k]) {
                (BlockValue::Dense(g), BlockValue::Dense(out)) => {
                    let n = g.nrows();
                    let stack = MemStack::new(&mut ws.buf);
                    llt::inverse::inverse(
                        out.as_mut(),
                        self.l[k].as_ref(),
                        block_par(n, parallel),
                        stack,
                    );
                    for j in 0..n {
                        for i in j + 1..n {
                            out[(j, i)] = out[(i, j)];
                        }
                    }
                }
                (BlockValue::Diag(d), BlockValue::Diag(out)) => {
                    out.iter_mut().zip(d).for_each(|(o, v)| *o = 1.0 / v);
                }
                _ => unreachable!("same structure"),
            }
        }
    }
}

/// What a step length from [`max_step`] is for, which sets how exactly the `λmin` of a
/// large block is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum StepUse {
    /// A step that is taken: dense blocks from order [`LANCZOS_MIN_ORDER`] on by Lanczos
    /// settled to [`LANCZOS_TOLERANCE`], smaller ones formed and reduced exactly.
    Taken,
    /// The predictor's, which is never taken: it only sets σ and the fraction γ of the
    /// corrector's step (Mehrotra's heuristic), for which two digits are plenty. Dense blocks
    /// from order [`PREDICTOR_LANCZOS_MIN_ORDER`] on take `λmin` by Lanczos settled to
    /// [`PREDICTOR_LANCZOS_TOLERANCE`] instead of the formed `L⁻¹ ΔA L⁻ᵀ` and its
    /// tridiagonal reduction (`10n³/3`). A Ritz value is never below `λmin`, so the step is
    /// at least the boundary's (see `predictor_step_is_the_boundary_to_two_digits`).
    Predictor,
}

/// See [`StepUse::Predictor`]. Measured 2026-12-20 (AMD EPYC Zen 5, 2-core KVM), callgrind
/// instructions of `lmi solve` against the exact predictor step: theta1 0.85, gpp100
/// 0.86, mcp100 0.88, arch0 0.945, qap5 0.95, theta2 0.965, infd1 0.96, infp1 0.98; every
/// SDPLIB file and the paper's two with the same status, the double-precision iteration
/// counts the same but qap6's (36 → 37). Over each file and 12 renumberings of its
/// constraints, all `optimal` as before, with double-double iterations per solve: gpp100
/// 2.6 → 2.2, qap6 23.5 → 22.2, control2 0 → 0.2, control3 3.0 → 3.0; over 25 orderings
/// control4 1.3 → 1.4 and control5 2.5 → 3.8 (its double phase loses `𝒜(X) = b` one
/// iteration sooner in some orderings). Order 12 or 24 made no difference; a tolerance of
/// 3e-2, 3e-3 or 1e-3 sent gpp100 (in its file's ordering) to the end game (1.21e9
/// instructions instead of 2.98e8 at 3e-2). Over the orderings, 1e-3 kept control5 at 2.6
/// but sent gpp100 to the end game in more of them; mean in-process times over 11 problems'
/// orderings against the exact step, geometric mean, 0.95 with 1e-2 and 0.97 with 1e-3.
const PREDICTOR_LANCZOS_MIN_ORDER: usize = 16;

/// See [`PREDICTOR_LANCZOS_MIN_ORDER`].
const PREDICTOR_LANCZOS_TOLERANCE: f64 = 1e-2;

/// `min(cap, largest α with A + α ΔA ⪰ 0)` given the Cholesky factor of `A`.
///
/// Per dense block this is `−1/λmin(L⁻¹ ΔA L⁻ᵀ)`. A block
/// with `A + αΔA ≻ 0` for the best `α` so far (one Cholesky factorisation) cannot lower it
/// and is dismissed before its `L⁻¹ ΔA L⁻ᵀ` is formed; so is, with one Sturm count, a block
/// whose `λmin` is above `−1/α`.
pub(crate) fn max_step(
    a: &[BlockValue],
    fac: &Factor,
    da: &[BlockValue],
    cap: f64,
    ws: &mut Workspace,
    step: StepUse,
) -> f64 {
    let (lanczos_min_order, lanczos_tolerance) = match step {
        StepUse::Taken => (LANCZOS_MIN_ORDER, LANCZOS_TOLERANCE),
        StepUse::Predictor => (PREDICTOR_LANCZOS_MIN_ORDER, PREDICTOR_LANCZOS_TOLERANCE),
    };
    let mut alpha = cap;
    for (k, (blk, d)) in a.iter().zip(da).enumerate() {
        match (blk, d) {
            (BlockValue::Dense(am), BlockValue::Dense(dm)) => {
                let l = fac.l[k].as_ref();
                let n = l.nrows();
                if n == 0 {
                    continue;
                }
                let (w, wt) = &mut ws.sq[ws.slot[k]];
                // A block with A + αΔA ≻ 0 cannot lower α: one Cholesky factorisation of
                // the trial point, before any triangular solve (three blocks in four pass
                // it on Theorem 1). Its backward error, of order n·ε·‖A + αΔA‖, is what the
                // step's own check (`step_inside`) accepts as well; the step taken is
                // `γ α` with γ < 1, which keeps the fraction 1 − γ of `A` itself. A
                // direction with a NaN or an infinity goes on to the eigenvalue (NaN: no step).
                let direction_finite = all_finite(dm);
                if alpha.is_finite() && direction_finite {
                    crate::linalg::vectorized(
                        #[inline(always)]
                        || {
                            for j in 0..n {
                                let (wc, ac, dc) = (
                                    w.col_as_slice_mut(j),
                                    am.col_as_slice(j),
                                    dm.col_as_slice(j),
                                );
                                for i in j..n {
                                    wc[i] = ac[i] + alpha * dc[i];
                                }
                            }
                        },
                    );
                    if llt::factor::cholesky_in_place(
                        w.as_mut(),
                        Default::default(),
                        Par::Seq,
                        MemStack::new(&mut ws.buf),
                        Default::default(),
                    )
                    .is_ok()
                    {
                        continue;
                    }
                }
                // Only λ < −1/α matters.
                let threshold = if alpha.is_finite() { -1.0 / alpha } else { 0.0 };
                if n >= lanczos_min_order && direction_finite {
                    if let Some(lam) = lanczos_min_eigenvalue(
                        l,
                        dm.as_ref(),
                        w,
                        wt,
                        &mut ws.d,
                        &mut ws.e,
                        lanczos_tolerance,
                    ) {
                        if lam < threshold {
                            alpha = alpha.min(-1.0 / lam);
                        }
                        continue;
                    }
                }
                // W = L⁻¹ ΔA L⁻ᵀ
                copy_mat(w, dm);
                solve_lower_triangular_in_place(l, w.as_mut(), Par::Seq);
                copy_transposed(wt, w);
                solve_lower_triangular_in_place(l, wt.as_mut(), Par::Seq);
                symmetrize_in_place(wt.as_mut());
                let finite = all_finite(wt);
                let lam = min_eigenvalue_below(
                    wt.as_mut(),
                    finite,
                    &mut ws.householder[ws.slot[k]],
                    &mut ws.d,
                    &mut ws.e,
                    &mut ws.buf,
                    threshold,
                );
                match lam {
                    None => {}
                    Some(l) if l.is_nan() => return 0.0,
                    Some(l) if l < 0.0 => alpha = alpha.min(-1.0 / l),
                    Some(_) => {}
                }
            }
            (BlockValue::Diag(av), BlockValue::Diag(dv)) => {
                for (x, dx) in av.iter().zip(dv) {
                    if *dx < 0.0 {
                        alpha = alpha.min(-x / dx);
                    }
                }
            }
            _ => unreachable!("same structure"),
        }
    }
    alpha
}

/// Dense blocks of at least this order take a limiting block's eigenvalue by Lanczos
/// ([`lanczos_min_eigenvalue`]) rather than by forming `L⁻¹ ΔA L⁻ᵀ` (two triangular solves
/// with `n` right-hand sides, `2n³`) and reducing it to tridiagonal form (`4n³/3`).
const LANCZOS_MIN_ORDER: usize = 64;

/// How far [`lanczos_min_eigenvalue`]'s Ritz value must have settled for a step that is
/// taken.
const LANCZOS_TOLERANCE: f64 = 1e-10;

/// At most this many Lanczos steps; a block whose Ritz value has not settled by then
/// falls back on the dense computation.
const LANCZOS_MAX_STEPS: usize = 60;

/// `λmin(L⁻¹ ΔA L⁻ᵀ)` by Lanczos with full reorthogonalisation, the operator applied as
/// `v ↦ L⁻¹ (ΔA (L⁻ᵀ v))` (two triangular solves and a product, `3n²` a step), from a fixed
/// pseudo-random start (so the result repeats). The smallest Ritz value is returned once it
/// has changed by less than `tol` of itself twice running ([`LANCZOS_TOLERANCE`] for the
/// steps taken, [`PREDICTOR_LANCZOS_TOLERANCE`] for the predictor's), or when the Krylov
/// space is invariant; `None` after [`LANCZOS_MAX_STEPS`] (or `n`) steps. A Ritz value is
/// never below `λmin`, so the step it gives is longer than the boundary's by that relative
/// error at most — for a step taken, far inside the fraction `1 − γ ≥ 0.01` the steps keep
/// from the boundary, and every new point must still pass its Cholesky factorisation
/// (`step_inside`). `q` (Lanczos vectors) and `tmp` (two work columns) are `n × n`
/// scratch; `d`, `e` hold the tridiagonal matrix.
fn lanczos_min_eigenvalue(
    l: MatRef<'_, f64>,
    da: MatRef<'_, f64>,
    q: &mut Mat<f64>,
    tmp: &mut Mat<f64>,
    d: &mut Vec<f64>,
    e: &mut Vec<f64>,
    tol: f64,
) -> Option<f64> {
    let n = l.nrows();
    let steps = LANCZOS_MAX_STEPS.min(n);
    {
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        let c = q.col_as_slice_mut(0);
        for v in c.iter_mut() {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            *v = (s >> 11) as f64 / (1u64 << 53) as f64 + 0.5;
        }
        let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
        c.iter_mut().for_each(|v| *v /= norm);
    }
    d.clear();
    e.clear();
    let mut previous = f64::NAN;
    let mut settled = 0;
    for j in 0..steps {
        let (mut t, mut u) = tmp.as_mut().split_at_col_mut(1);
        let mut t = t.rb_mut().col_mut(0);
        let mut u = u.rb_mut().col_mut(0);
        // u = L⁻¹ ΔA L⁻ᵀ q_j
        t.copy_from(q.col(j));
        solve_upper_triangular_in_place(l.transpose(), t.rb_mut().as_mat_mut(), Par::Seq);
        matmul(
            u.rb_mut().as_mat_mut(),
            Accum::Replace,
            da,
            t.rb().as_mat(),
            1.0,
            Par::Seq,
        );
        solve_lower_triangular_in_place(l, u.rb_mut().as_mat_mut(), Par::Seq);
        let u = u.try_as_col_major_mut().expect("contiguous").as_slice_mut();
        let qj = q.col_as_slice(j);
        let a: f64 = qj.iter().zip(u.iter()).map(|(x, y)| x * y).sum();
        if !a.is_finite() {
            return None;
        }
        d.push(a);
        // Full reorthogonalisation, twice ("twice is enough").
        for _ in 0..2 {
            for i in 0..=j {
                let qi = q.col_as_slice(i);
                let c: f64 = qi.iter().zip(u.iter()).map(|(x, y)| x * y).sum();
                u.iter_mut().zip(qi).for_each(|(y, x)| *y -= c * x);
            }
        }
        let b = u.iter().map(|v| v * v).sum::<f64>().sqrt();
        let theta = crate::linalg::tridiagonal_min_eigenvalue_below(d, e, f64::INFINITY)?;
        let scale = d.iter().chain(e.iter()).fold(0.0f64, |m, v| m.max(v.abs()));
        if (theta - previous).abs() <= tol * theta.abs() {
            settled += 1;
        } else {
            settled = 0;
        }
        if settled >= 2 || b <= 1e-13 * scale {
            return Some(theta);
        }
        previous = theta;
        if j + 1 == steps {
            break;
        }
        e.push(b);
        let next = q.col_as_slice_mut(j + 1);
        next.iter_mut().zip(u.iter()).for_each(|(x, y)| *x = y / b);
    }
    None
}

/// The smallest eigenvalue of the symmetric `a` (lower triangle read, `a` destroyed) if it
/// is below `threshold`, else `None`, as a lower bound within the fraction
/// [`crate::linalg::STEP_EIGENVALUE_TOLERANCE`] of itself (what a step length needs); NaN on
/// non-finite input (`finite`: whether every entry of `a` is finite, known to the caller).
/// Tridiagonal reduction by faer, then Sturm bisection
/// ([`crate::linalg::tridiagonal_step_eigenvalue_below`]).
fn min_eigenvalue_below(
    mut a: MatMut<'_, f64>,
    finite: bool,
    householder: &mut Mat<f64>,
    d: &mut Vec<f64>,
    e: &mut Vec<f64>,
    buf: &mut MemBuffer,
    threshold: f64,
) -> Option<f64> {
    let n = a.nrows();
    if !finite {
        return Some(f64::NAN);
    }
    d.clear();
    e.clear();
    if n == 1 {
        let v = a[(0, 0)];
        return (v < threshold).then_some(v);
    }
    {
        tridiag::tridiag_in_place(
            a.rb_mut(),
            householder.as_mut(),
            Par::Seq,
            MemStack::new(buf),
            Default::default(),
        );
        d.extend((0..n).map(|i| a[(i, i)]));
        e.extend((0..n - 1).map(|i| a[(i + 1, i)]));
    }
    crate::linalg::tridiagonal_step_eigenvalue_below(d, e, threshold)
}

/// The Schur complement (kept for iterative refinement) and its factorisation, in buffers
/// reused by every iteration.
pub(crate) struct SchurFactor {
    /// The assembled matrix `M` (both triangles).
    pub m: Mat<f64>,
    /// The Cholesky factor of `M` (or of `M` plus a small multiple of the diagonal).
    l: Mat<f64>,
    /// The Bunch–Kaufman fallback when no Cholesky factorisation succeeded.
    lblt: Option<faer::linalg::solvers::Lblt<f64>>,
    par: Par,
    buf: MemBuffer,
    /// Scratch of the assembly (kept across iterations).
    pub scratch: crate::schur::Scratch,
}

impl SchurFactor {
    /// Buffers for an `m×m` Schur complement.
    pub(crate) fn new(m: usize, parallel: bool) -> Self {
        let par = if parallel { Par::rayon(0) } else { Par::Seq };
        SchurFactor {
            m: Mat::zeros(m, m),
            l: Mat::zeros(m, m),
            lblt: None,
            par,
            scratch: crate::schur::Scratch::default(),
            buf: MemBuffer::new(llt::factor::cholesky_in_place_scratch::<f64>(
                m,
                par,
                Default::default(),
            )),
        }
    }

    fn try_llt(&mut self, shift: f64) -> bool {
        copy_mat(&mut self.l, &self.m);
        if shift != 0.0 {
            for i in 0..self.l.nrows() {
                self.l[(i, i)] += shift;
            }
        }
        let ok = llt::factor::cholesky_in_place(
            self.l.as_mut(),
            Default::default(),
            self.par,
            MemStack::new(&mut self.buf),
            Default::default(),
        )
        .is_ok();
        if ok {
            zero_upper(self.l.as_mut());
        }
        ok
    }

    /// Factors [`SchurFactor::m`]: Cholesky; on failure add a growing multiple of the
    /// diagonal, then Bunch–Kaufman. `false` if `M` is not finite.
    pub(crate) fn factor(&mut self, fallbacks: &mut usize) -> bool {
        self.lblt = None;
        if self.try_llt(0.0) {
            return true;
        }
        *fallbacks += 1;
        let dmax = (0..self.m.nrows())
            .map(|i| self.m[(i, i)].abs())
            .fold(0.0, f64::max);
        for k in [1e-14, 1e-12, 1e-10] {
            if self.try_llt(k * dmax.max(1e-300)) {
                return true;
            }
        }
        if all_finite(&self.m) {
            self.lblt = Some(self.m.lblt(faer::Side::Lower));
            return true;
        }
        false
    }

    fn solve1(&self, v: &mut Mat<f64>) {
        match &self.lblt {
            None => {
                solve_lower_triangular_in_place(self.l.as_ref(), v.as_mut(), self.par);
                faer::linalg::triangular_solve::solve_upper_triangular_in_place(
                    self.l.transpose(),
                    v.as_mut(),
                    self.par,
                );
            }
            Some(lb) => {
                use faer::linalg::solvers::Solve;
                lb.solve_in_place(v.as_mut());
            }
        }
    }

    /// Solves `M v = rhs` with two steps of iterative refinement, into `out`, with the
    /// buffers `bufs` (of order `m`).
    pub(crate) fn solve_into(&self, rhs: &[f64], out: &mut [f64], bufs: &mut SolveBufs) {
        let n = rhs.len();
        let SolveBufs { b, v, r } = bufs;
        b.col_as_slice_mut(0).copy_from_slice(rhs);
        v.col_as_slice_mut(0).copy_from_slice(rhs);
        self.solve1(v);
        let bn = b.norm_l2();
        for _ in 0..2 {
            // r = b − M v (the product first, as the residual of the unfactored matrix).
            matmul(
                r.as_mut(),
                Accum::Replace,
                self.m.as_ref(),
                v.as_ref(),
                1.0,
                self.par,
            );
            for (ri, bi) in r.col_as_slice_mut(0).iter_mut().zip(b.col_as_slice(0)) {
                *ri = bi - *ri;
            }
            let rn = r.norm_l2();
            if !(rn > 1e-15 * bn) {
                break;
            }
            self.solve1(r);
            for (vi, ri) in v.col_as_slice_mut(0).iter_mut().zip(r.col_as_slice(0)) {
                *vi += ri;
            }
        }
        out[..n].copy_from_slice(v.col_as_slice(0));
    }

    /// [`SchurFactor::solve_into`] into a new vector.
    pub(crate) fn solve(&self, rhs: &[f64], bufs: &mut SolveBufs) -> Vec<f64> {
        let mut out = vec![0.0; rhs.len()];
        self.solve_into(rhs, &mut out, bufs);
        out
    }
}

/// The vectors of [`SchurFactor::solve_into`].
pub(crate) struct SolveBufs {
    b: Mat<f64>,
    v: Mat<f64>,
    r: Mat<f64>,
}

impl SolveBufs {
    /// Buffers for Schur complements of order `m`.
    pub(crate) fn new(m: usize) -> Self {
        SolveBufs {
            b: Mat::zeros(m, 1),
            v: Mat::zeros(m, 1),
            r: Mat::zeros(m, 1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lam_min(a: &Mat<f64>) -> f64 {
        a.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()[0]
    }

    /// [`times_pattern_into`]'s `(P S) R` against faer's dense `P S R`, for symmetric `S`
    /// zero outside a pattern (a band, a diagonal, scattered entries, a pattern with empty
    /// columns), and `S` with zeros inside its pattern: within a few roundings of the
    /// products' size.
    #[test]
    fn the_pattern_product_is_the_dense_one() {
        for (n, kind) in [(1usize, 0u8), (7, 0), (9, 1), (16, 2), (33, 2), (40, 3)] {
            let on = |a: usize, b: usize| match kind {
                0 => a.abs_diff(b) <= 1,
                1 => a == b,
                2 => (a * 7 + b * 7 + a * b).is_multiple_of(5),
                _ => a.min(b).is_multiple_of(3) && (a + b) % 4 != 1,
            };
            let mut cols = Vec::new();
            let mut start = vec![0];
            for k in 0..n {
                cols.extend((0..n).filter(|&a| on(a, k)));
                start.push(cols.len());
            }
            let pattern = crate::stdform::Pattern { start, rows: cols };
            let s = Mat::<f64>::from_fn(n, n, |i, j| {
                let v = ((i * 3 + j * 3 + i * j) % 7) as f64 - 3.0;
                if on(i, j) {
                    v
                } else {
                    0.0
                }
            });
            let p = Mat::<f64>::from_fn(n, n, |i, j| ((i * 5 + j * 2) % 11) as f64 / 4.0 - 1.0);
            let r = Mat::<f64>::from_fn(n, n, |i, j| ((i + j * 3) % 7) as f64 / 3.0 - 1.0);
            let r = &r + r.transpose();
            let (mut out, mut tmp) = (Mat::<f64>::zeros(n, n), Mat::<f64>::zeros(n, n));
            assert!(within_pattern(&s, &pattern), "n = {n}, kind {kind}");
            // One entry outside the pattern (where it has room for one) is seen.
            if let Some((i, j)) = (0..n * n).map(|t| (t % n, t / n)).find(|&(i, j)| !on(i, j)) {
                let mut outside = s.clone();
                outside[(i, j)] = 1e-300;
                assert!(!within_pattern(&outside, &pattern), "n = {n}, kind {kind}");
            }
            times_pattern_into(&mut out, &p, &s, &pattern, &r, &mut tmp, false);
            let dense = &p * &s * &r;
            let scale = (p.norm_max() * s.norm_max() * r.norm_max() * (n * n) as f64).max(1.0);
            assert!(
                (&out - &dense).norm_max() <= 1e-14 * scale,
                "n = {n}, kind {kind}: {:e}",
                (&out - &dense).norm_max()
            );
        }
    }

    /// The predictor's step (Lanczos with a loose tolerance from order 16 on) against the
    /// exact boundary, from faer's full decomposition of `A + αΔA`: never shorter than it,
    /// and within 2 % of it; below order 16 it is the taken step's to the last bit.
    #[test]
    fn predictor_step_is_the_boundary_to_two_digits() {
        for n in [6usize, 15, 16, 20, 37, 50, 70, 100] {
            let b = Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 5) % 9) as f64 - 4.0);
            let a = &b * b.transpose() + Mat::<f64>::identity(n, n);
            let d = Mat::<f64>::from_fn(n, n, |i, j| ((i + 2 * j) % 5) as f64 - 3.0);
            let d = &d + d.transpose();
            let blocks = vec![BlockValue::Dense(a.clone())];
            let dirs = vec![BlockValue::Dense(d.clone())];
            let mut ws = Workspace::new(&blocks, 3, false);
            let mut fac = Factor::new(&blocks);
            assert!(fac.factor(&blocks, None, &mut ws, false));
            let exact = max_step(&blocks, &fac, &dirs, f64::INFINITY, &mut ws, StepUse::Taken);
            let rough = max_step(
                &blocks,
                &fac,
                &dirs,
                f64::INFINITY,
                &mut ws,
                StepUse::Predictor,
            );
            let at = |t: f64| lam_min(&(&a + &d * faer::Scale(t)));
            assert!(
                at(0.999 * exact) > 0.0 && at(1.001 * exact) < 0.0,
                "n = {n}"
            );
            if n < PREDICTOR_LANCZOS_MIN_ORDER {
                assert_eq!(rough, exact, "n = {n}");
            } else {
                assert!(
                    rough >= exact * (1.0 - 1e-12) && rough <= 1.02 * exact,
                    "n = {n}: predictor {rough} against {exact}"
                );
            }
        }
    }

    /// The step length against eigenvalues of `A + αΔA` from faer's full decomposition,
    /// for a dense block, a diagonal block, with and without a binding cap.
    #[test]
    fn max_step_is_the_boundary_of_the_cone() {
        // 70 and 100 take the Lanczos path (LANCZOS_MIN_ORDER).
        for n in [1usize, 2, 3, 6, 11, 70, 100] {
            let b = Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 5) % 9) as f64 - 4.0);
            let a = &b * b.transpose() + Mat::<f64>::identity(n, n);
            let d = Mat::<f64>::from_fn(n, n, |i, j| ((i + 2 * j) % 5) as f64 - 3.0);
            let d = &d + d.transpose();
            let blocks = vec![
                BlockValue::Dense(a.clone()),
                BlockValue::Diag(vec![2.0, 1.0]),
            ];
            let dirs = vec![
                BlockValue::Dense(d.clone()),
                BlockValue::Diag(vec![1.0, 0.5]),
            ];
            let mut ws = Workspace::new(&blocks, 3, false);
            let mut fac = Factor::new(&blocks);
            assert!(fac.factor(&blocks, None, &mut ws, false));
            let alpha = max_step(&blocks, &fac, &dirs, f64::INFINITY, &mut ws, StepUse::Taken);
            assert!(alpha.is_finite() && alpha > 0.0, "n = {n}: {alpha}");
            let at = |t: f64| lam_min(&(&a + &d * faer::Scale(t)));
            assert!(at(0.999 * alpha) > 0.0, "n = {n}: inside");
            assert!(at(1.001 * alpha) < 0.0, "n = {n}: outside");
            // A cap below the boundary is returned as it is.
            let capped = max_step(&blocks, &fac, &dirs, 0.5 * alpha, &mut ws, StepUse::Taken);
            assert_eq!(capped, 0.5 * alpha);
            // The diagonal block limits when its ratio is smaller.
            let dirs2 = vec![
                BlockValue::Dense(d.clone()),
                BlockValue::Diag(vec![-4.0 / (0.25 * alpha), 0.5]),
            ];
            let a2 = max_step(
                &blocks,
                &fac,
                &dirs2,
                f64::INFINITY,
                &mut ws,
                StepUse::Taken,
            );
            assert!((a2 - 0.125 * alpha).abs() <= 1e-14 * alpha, "n = {n}: {a2}");
        }
    }

    /// Lanczos converges to `λmin(L⁻¹ ΔA L⁻ᵀ)` of the dense computation (faer's full
    /// eigendecomposition of the formed matrix), for orders where it is used and for a
    /// direction with a cluster of negative eigenvalues.
    #[test]
    fn lanczos_matches_the_formed_matrix() {
        for (n, clustered) in [(64usize, false), (100, false), (100, true), (150, false)] {
            let b = Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 5) % 9) as f64 - 4.0);
            let a = &b * b.transpose() + Mat::<f64>::identity(n, n);
            let d = Mat::<f64>::from_fn(n, n, |i, j| {
                let v = ((i + 2 * j) % 5) as f64 - 3.0;
                if clustered && i == j && i < 5 {
                    v - 50.0
                } else {
                    v
                }
            });
            let d = &d + d.transpose();
            let llt = a.llt(faer::Side::Lower).expect("positive definite");
            let l = llt.L().to_owned();
            let (mut q, mut tmp) = (Mat::<f64>::zeros(n, n), Mat::<f64>::zeros(n, n));
            let (mut dd, mut ee) = (Vec::new(), Vec::new());
            let lam = lanczos_min_eigenvalue(
                l.as_ref(),
                d.as_ref(),
                &mut q,
                &mut tmp,
                &mut dd,
                &mut ee,
                LANCZOS_TOLERANCE,
            )
            .expect("converges");
            let mut w = d.clone();
            solve_lower_triangular_in_place(l.as_ref(), w.as_mut(), Par::Seq);
            let mut wt = w.transpose().to_owned();
            solve_lower_triangular_in_place(l.as_ref(), wt.as_mut(), Par::Seq);
            let formed = lam_min(&wt);
            assert!(
                (lam - formed).abs() <= 1e-9 * formed.abs(),
                "n = {n}: Lanczos {lam} against {formed}"
            );
        }
    }

    /// Several dense blocks: the step is the smallest of the blocks' own steps whichever
    /// block limits it (a block dismissed by the Cholesky test at the current `α` cannot
    /// lower it).
    #[test]
    fn max_step_over_blocks_is_the_smallest_block_step() {
        let spd = |n: usize, s: usize| {
            let b = Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 5 + s) % 9) as f64 - 4.0);
            &b * b.transpose() + Mat::<f64>::identity(n, n)
        };
        // Limiting through an off-diagonal pair: diagonal 0.1, eigenvalues 0.1 ± 3.
        let off = |n: usize| {
            Mat::<f64>::from_fn(n, n, |i, j| match (i, j) {
                (0, 1) | (1, 0) => 3.0,
                _ if i == j => 0.1,
                _ => 0.0,
            })
        };
        let neg_diag =
            |n: usize, v: f64| Mat::<f64>::from_fn(n, n, |i, j| if i == j { v } else { 0.0 });
        for (scale_off, scale_diag) in [(1.0, 1.0), (1.0, 100.0), (0.01, 1.0)] {
            let a = vec![
                BlockValue::Dense(spd(4, 1)),
                BlockValue::Dense(spd(6, 2)),
                BlockValue::Dense(spd(5, 3)),
            ];
            let d = vec![
                BlockValue::Dense(neg_diag(4, -0.5 * scale_diag)),
                BlockValue::Dense(off(6) * faer::Scale(scale_off)),
                BlockValue::Dense(neg_diag(5, 0.2)),
            ];
            let mut ws = Workspace::new(&a, 3, false);
            let mut fac = Factor::new(&a);
            assert!(fac.factor(&a, None, &mut ws, false));
            let together = max_step(&a, &fac, &d, 1e6, &mut ws, StepUse::Taken);
            let mut alone = f64::INFINITY;
            for k in 0..3 {
                let (ak, dk) = (vec![a[k].clone()], vec![d[k].clone()]);
                let mut wk = Workspace::new(&ak, 3, false);
                let mut fk = Factor::new(&ak);
                assert!(fk.factor(&ak, None, &mut wk, false));
                alone = alone.min(max_step(&ak, &fk, &dk, 1e6, &mut wk, StepUse::Taken));
            }
            assert!(
                (together - alone).abs() <= 1e-13 * alone,
                "{together} vs {alone}"
            );
            let at = |t: f64| {
                a.iter()
                    .zip(&d)
                    .map(|(p, q)| match (p, q) {
                        (BlockValue::Dense(p), BlockValue::Dense(q)) => {
                            lam_min(&(p + q * faer::Scale(t)))
                        }
                        _ => unreachable!(),
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            assert!(at(0.999 * together) > 0.0 && at(1.001 * together) < 0.0);
        }
    }

    /// The in-place inverse against `Z Z⁻¹ = I`, and a factorisation that must fail.
    #[test]
    fn factor_inverts_and_rejects_indefinite_blocks() {
        let z = Mat::<f64>::from_fn(5, 5, |i, j| {
            if i == j {
                4.0
            } else {
                1.0 / (1 + i + j) as f64
            }
        });
        let blocks = vec![BlockValue::Dense(z.clone()), BlockValue::Diag(vec![4.0])];
        let mut ws = Workspace::new(&blocks, 1, false);
        let mut fac = Factor::new(&blocks);
        let mut inv = zeros_like(&blocks);
        assert!(fac.factor(&blocks, Some(&mut inv), &mut ws, false));
        let BlockValue::Dense(w) = &inv[0] else {
            unreachable!()
        };
        let err = (&z * w - Mat::<f64>::identity(5, 5)).norm_max();
        assert!(err < 1e-14, "{err}");
        assert_eq!(inv[1], BlockValue::Diag(vec![0.25]));
        let bad = vec![BlockValue::Dense(-z), BlockValue::Diag(vec![4.0])];
        assert!(!fac.factor(&bad, None, &mut ws, false));
    }
}
