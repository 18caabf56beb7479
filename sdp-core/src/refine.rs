//! The extended-precision end game: HKM predictor-corrector iterations in double-double
//! arithmetic (faer's `fx128` formulas, about 32 significant digits, [`double`]), started from the
//! iterate where double precision stalled.
//!
//! Why it is needed: near the optimum the rounding error of a double-precision HKM step
//! grows like `ε‖Δy‖/μ`, so on problems whose optimal `y` is large or whose optimum lacks
//! strict complementarity (SDPLIB's hinf family, qap6) a step breaks `𝒜(X) = b` by about
//! `1e-8` once `μ ≈ 1e-8`, and the duality gap is then dominated by `yᵀR_p`. The same
//! iterations in double-double keep `𝒜(X) = b` to about `1e-25`, and the rounded answer
//! satisfies it to the last bit of `f64`. (SDPA-DD and SDPA-GMP do this for the whole solve;
//! here only the last iterations pay for it.)
//!
//! The corrector keeps the fraction σ of the primal residual and both sides take one step
//! length, so the iterates follow the infeasible central path (see [`iterate`]); on small
//! problems a double-double end game that stalls is run again in triple-double (see [`run`]).
//!
//! Everything is measured, as in the main loop, on the iterate rounded to `f64` in the
//! user's units, so `optimal` means exactly what it means there.

use crate::solution::BlockValue;
use crate::stdform::StdForm;
use faer::Mat;

mod double;
#[cfg(test)]
mod multi;
mod triple;

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// The double-double scalar (faer's `fx128`, operation for operation, inlined).
type D = double::Double;

/// The triple-double scalar (three doubles, about 48 significant digits) of the rerun on
/// small problems ([`run`]), with fixed formulas ([`triple::Triple`]). The rerun was written
/// in quad-double with exact sums (`multi::Multi<4>`, now the tests' reference): the same
/// expansions with three components gave the same answers at 0.6 of the cost, and these
/// formulas the same iterates to the last few at a tenth of it (measured 2026-12-16 on
/// hinf5, hinf7 and hinf8 at 1e-7 and 1e-8, the file and 40 renumberings each: every status
/// the same but one; hinf5 at 1e-7 `optimal` for the file and 200 renumberings, 201 of 201,
/// with both, in 0.008 s median and 0.028 s at most with these formulas; an iteration on hinf8 6.6 ms in quad-double, 3.9 ms with
/// three exact components, 0.6 ms here, a double-double one 0.3 ms; hinf5, hinf7 and hinf8
/// at 1e-8 solved in 0.04–0.05 s instead of 0.16–0.36 s). The one status that changed is
/// hinf8's at 1e-8 for the file itself, whose gap ends at 1.03e-8 instead of 0.99e-8 (99–100
/// of its 101 orderings, the file and 100 renumberings, still `optimal`): it sits on the line either way. What limits those
/// problems is the `f64` rounding of the answer and the method, not the digits past the
/// 48th.
type Q = triple::Triple;

/// The arithmetic the end game runs in: double-double ([`D`], with the hand-vectorised
/// [`kernel`]s) or, for small problems where double-double is not enough, triple-double
/// ([`Q`]). The slice operations are the inner loops; their defaults are plain loops.
pub(crate) trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Send
    + Sync
{
    /// Zero.
    const ZERO: Self;
    /// One.
    const ONE: Self;
    /// The value of a double.
    fn from_f64(v: f64) -> Self;
    /// The value rounded to a double (the leading component).
    fn hi(self) -> f64;
    /// The square root.
    fn sqrt(self) -> Self;
    /// `y + a·x`.
    #[inline(always)]
    fn madd(y: Self, a: Self, x: Self) -> Self {
        y + a * x
    }
    /// `y + v·x` for a double `v`.
    #[inline(always)]
    fn madd_f64(y: Self, v: f64, x: Self) -> Self {
        y + Self::from_f64(v) * x
    }
    /// `y ← y + a x`.
    #[inline(always)]
    fn axpy(y: &mut [Self], a: Self, x: &[Self]) {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi = Self::madd(*yi, a, *xi);
        }
    }
    /// `s + Σ aᵢ bᵢ`, in index order.
    ///
    /// A loop, not `zip().fold()`: the fold was compiled as a function of its own outside
    /// [`with_fma`], where each `mul_add` is a call of the library's `fma` (hinf7, whose
    /// triple-double rerun uses this default: 1.17 M of its 33.4 M instructions in that
    /// fold and 57,000 `fma` calls; measured 2026-12-21, AMD EPYC Zen 3, 2-core KVM).
    #[inline(always)]
    fn dot(s: Self, a: &[Self], b: &[Self]) -> Self {
        let n = a.len().min(b.len());
        let (a, b) = (&a[..n], &b[..n]);
        let mut acc = s;
        for i in 0..n {
            acc = Self::madd(acc, a[i], b[i]);
        }
        acc
    }
    /// `C ← A B` of [`dd::product_into`] (order `n`, column-major, every entry of `c`
    /// written) by this type's own kernel: `true` if it ran, `false` where the type has none
    /// and [`dd::matmul_into`] from zero runs. It must give that loop's bits.
    #[inline(always)]
    fn product(_c: &mut [Self], _a: &[Self], _b: &[Self], _n: usize) -> bool {
        false
    }
    /// `G ← X[:, R] T + (X B) W[R, :]` of [`schur_column`] (every entry of `g` written) by
    /// this type's own kernel: `true` if it ran, `false` where the type has none and
    /// [`schur_g_axpys`] runs. It must give that loop's bits.
    #[inline(always)]
    fn schur_g(_g: &mut [Self], _terms: GTerms<'_, Self>) -> bool {
        false
    }
    /// The sequential Cholesky factor of [`dd::cholesky_into`] by this type's own kernel
    /// (`buf` the lower triangle of `A` in column-major order `n`, zeros above; written
    /// over with the factor, `recip` with its reciprocal pivots; `hi` and `lo` scratch):
    /// `Some(positive definite)`, or `None` where the type has none and the generic loop
    /// runs. It must give the generic loop's factor to the last bit.
    #[inline(always)]
    fn factor_lower(
        _buf: &mut [Self],
        _recip: &mut Vec<Self>,
        _hi: &mut Vec<f64>,
        _lo: &mut Vec<f64>,
        _n: usize,
    ) -> Option<bool> {
        None
    }
    /// `⟨Aᵢ, G⟩ = Σ v (G_ab + G_ba)` (the diagonal once) over `Aᵢ`'s upper-triangle
    /// nonzeros `(a, b, v)`, `G` column-major of order `n`; with `SYMMETRISED`, `g` holds
    /// `G_ab + G_ba` above the diagonal ([`symmetrize_upper`]) and each nonzero reads that
    /// one entry.
    #[inline(always)]
    fn gather<const SYMMETRISED: bool>(
        upper: &[(usize, usize, f64)],
        g: &[Self],
        n: usize,
    ) -> Self {
        let mut acc = Self::ZERO;
        for &(a, b, v) in upper {
            acc = Self::madd_f64(acc, v, g[b * n + a]);
            if !SYMMETRISED && a != b {
                acc = Self::madd_f64(acc, v, g[a * n + b]);
            }
        }
        acc
    }
}

/// Smallest block order whose Schur columns may gather from `G + Gᵀ` ([`schur_column`]).
/// That rounds differently from the two products per nonzero (in the 32nd digit), and the
/// small blocks' problems (SDPLIB's hinf family, orders 5–7) change their trajectories with
/// any rounding: over the files and 40 renumberings each, hinf7 `optimal` 6 → 4 of 41 and
/// hinf8 36 → 38 of 41 with it from order 1, the mean iterations the same. From order 16
/// their answers stay those of the two products to the bit. `lmi solve` instructions:
/// control5 (orders 50 and 25, about 112 nonzeros per constraint) 3.14e9 → 2.81e9, control3
/// 4.48e8 → 4.11e8; qap6 in a renumbering (order 37, about 10 nonzeros per constraint, the
/// same 39 iterations) 1.924e9 → 1.899e9. Over the files and 24 renumberings each, control5
/// 358 → 309 ms a solve, all `optimal`, the same iterations; control3, control4 and qap6
/// (12–24 renumberings) the same statuses and mean iterations. Measured 2026-12-21 (AMD EPYC
/// Zen 5, 2-core KVM).
const SYMMETRIC_GATHER_MIN_ORDER: usize = 16;

/// The operands of `G = X[:, R] T + (X B) W[R, :]` in [`schur_column`]: `X` and `W` of
/// order `n` (column-major), the rows `R`, the rows of `T = (Aⱼ W)[R, :]` (`t`, `|R| × n`,
/// row `k` at `k n`) and `X B` (`xbm`, `|R|` columns of length `n`, empty where the term
/// vanishes).
#[derive(Clone, Copy)]
pub(crate) struct GTerms<'a, T> {
    x: &'a [T],
    w: &'a [T],
    rows: &'a [usize],
    t: &'a [T],
    xbm: &'a [T],
    n: usize,
}

/// `G ← X[:, R] T + (X B) W[R, :]` ([`GTerms`]; every entry of `g`, order `n`,
/// column-major, written): `G[:, c] = Σ_k T[k, c] X[:, R[k]]`, then `+ Σ_k W[R[k], c] (X
/// B)[:, k]` when `X B` is not empty, each column from zero by `axpy`s in the order of `k`.
#[inline(always)]
fn schur_g_axpys<T: Real>(g: &mut [T], terms: GTerms<'_, T>) {
    let GTerms {
        x,
        w,
        rows,
        t,
        xbm,
        n,
    } = terms;
    g.fill(T::ZERO);
    for (c, gc) in g.chunks_mut(n).enumerate() {
        for (k, &r) in rows.iter().enumerate() {
            T::axpy(gc, t[k * n + c], &x[r * n..(r + 1) * n]);
        }
        if !xbm.is_empty() {
            let wc = &w[c * n..(c + 1) * n];
            for (k, &r) in rows.iter().enumerate() {
                T::axpy(gc, wc[r], &xbm[k * n..(k + 1) * n]);
            }
        }
    }
}

/// `G[a, b] ← G[a, b] + G[b, a]` for `a < b` (column-major, order `n`): the upper triangle
/// then holds what [`Real::gather`] reads when symmetrised, one product per nonzero instead
/// of two.
#[inline(always)]
fn symmetrize_upper<T: Real>(g: &mut [T], n: usize) {
    for b in 0..n {
        for a in 0..b {
            let lower = g[a * n + b];
            g[b * n + a] += lower;
        }
    }
}

impl Real for D {
    const ZERO: Self = D::ZERO;
    const ONE: Self = D::ONE;
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        D::from_f64(v)
    }
    #[inline(always)]
    fn hi(self) -> f64 {
        self.0
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        D::sqrt(self)
    }
    #[inline(always)]
    fn axpy(y: &mut [Self], a: Self, x: &[Self]) {
        kernel::axpy(y, a, x)
    }
    #[inline(always)]
    fn dot(s: Self, a: &[Self], b: &[Self]) -> Self {
        kernel::dot(s, a, b)
    }
    /// Four rows by four columns at a time in registers ([`kernel::product_blocked`]).
    #[inline(always)]
    fn product(c: &mut [Self], a: &[Self], b: &[Self], n: usize) -> bool {
        kernel::product_blocked(c, a, b, n)
    }
    /// Four rows by four columns of `G` at a time in registers
    /// ([`kernel::schur_g_blocked`]).
    #[inline(always)]
    fn schur_g(g: &mut [Self], terms: GTerms<'_, Self>) -> bool {
        kernel::schur_g_blocked(g, terms)
    }
    /// The blocked kernel from order [`dd::BLOCKED_MIN_ORDER`] on
    /// ([`kernel::cholesky_blocked`]).
    #[inline(always)]
    fn factor_lower(
        buf: &mut [Self],
        recip: &mut Vec<Self>,
        hi: &mut Vec<f64>,
        lo: &mut Vec<f64>,
        n: usize,
    ) -> Option<bool> {
        if n < dd::BLOCKED_MIN_ORDER {
            return None;
        }
        kernel::cholesky_blocked(buf, recip, hi, lo, n)
    }
    #[inline(always)]
    fn gather<const SYMMETRISED: bool>(
        upper: &[(usize, usize, f64)],
        g: &[Self],
        n: usize,
    ) -> Self {
        kernel::gather::<SYMMETRISED>(upper, g, n)
    }
}

impl Real for triple::Triple {
    const ZERO: Self = triple::Triple::ZERO;
    const ONE: Self = triple::Triple::ONE;
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        triple::Triple::from_f64(v)
    }
    #[inline(always)]
    fn hi(self) -> f64 {
        triple::Triple::hi(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        triple::Triple::sqrt(self)
    }
    #[inline(always)]
    fn madd(y: Self, a: Self, x: Self) -> Self {
        y.madd(a, x)
    }
    #[inline(always)]
    fn madd_f64(y: Self, v: f64, x: Self) -> Self {
        y.madd_f64(v, x)
    }
    /// Four lanes where the CPU has AVX2 and FMA ([`triple::axpy4`], the same operations on
    /// every element as the loop of [`Real::axpy`]).
    #[inline(always)]
    fn axpy(y: &mut [Self], a: Self, x: &[Self]) {
        #[cfg(target_arch = "x86_64")]
        if kernel::has_avx2() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            unsafe { triple::axpy4(y, a, x) };
            return;
        }
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi = yi.madd(a, *xi);
        }
    }
}

/// One block in extended precision.
#[derive(Clone)]
enum DBlock<T> {
    Dense(dd::Sq<T>),
    Diag(Vec<T>),
}

impl<T> DBlock<T> {
    /// The entries (column-major for a dense block): what elementwise operations run over.
    #[inline(always)]
    fn elems(&self) -> &[T] {
        match self {
            DBlock::Dense(g) => &g.a,
            DBlock::Diag(v) => v,
        }
    }

    #[inline(always)]
    fn elems_mut(&mut self) -> &mut [T] {
        match self {
            DBlock::Dense(g) => &mut g.a,
            DBlock::Diag(v) => v,
        }
    }
}

/// A block matrix in extended precision.
type DBlocks<T> = Vec<DBlock<T>>;

/// Blocks of doubles in extended precision.
#[inline(always)]
fn to_dd<T: Real>(a: &[BlockValue]) -> DBlocks<T> {
    a.iter()
        .map(|b| match b {
            BlockValue::Dense(g) => {
                DBlock::Dense(dd::Sq::from_fn(g.nrows(), |i, j| T::from_f64(g[(i, j)])))
            }
            BlockValue::Diag(v) => DBlock::Diag(v.iter().map(|&x| T::from_f64(x)).collect()),
        })
        .collect()
}

#[inline(always)]
fn to_f64<T: Real>(a: &[DBlock<T>]) -> Vec<BlockValue> {
    a.iter()
        .map(|b| match b {
            DBlock::Dense(g) => {
                BlockValue::Dense(Mat::from_fn(g.nrows(), g.ncols(), |i, j| g[(i, j)].hi()))
            }
            DBlock::Diag(v) => BlockValue::Diag(v.iter().map(|x| x.hi()).collect()),
        })
        .collect()
}

/// `out ←` [`to_f64`]`(a)`, its allocations kept when it has the structure of `a`.
#[inline(always)]
fn to_f64_into<T: Real>(a: &[DBlock<T>], out: &mut Vec<BlockValue>) {
    let same = out.len() == a.len()
        && out.iter().zip(a).all(|(o, b)| match (o, b) {
            (BlockValue::Dense(m), DBlock::Dense(g)) => {
                m.nrows() == g.nrows() && m.ncols() == g.ncols()
            }
            (BlockValue::Diag(v), DBlock::Diag(d)) => v.len() == d.len(),
            _ => false,
        });
    if !same {
        *out = to_f64(a);
        return;
    }
    for (o, b) in out.iter_mut().zip(a) {
        match (o, b) {
            (BlockValue::Dense(m), DBlock::Dense(g)) => {
                for j in 0..g.ncols() {
                    for (v, d) in m.col_as_slice_mut(j).iter_mut().zip(g.col_as_slice(j)) {
                        *v = d.hi();
                    }
                }
            }
            (BlockValue::Diag(v), DBlock::Diag(d)) => {
                for (v, d) in v.iter_mut().zip(d) {
                    *v = d.hi();
                }
            }
            _ => unreachable!("same structure"),
        }
    }
}

/// `dst ← src` for rounded iterates, `dst`'s allocations kept when it has `src`'s
/// structure ([`crate::work::copy_blocks`]).
fn copy_rounded(src: &Rounded, dst: &mut Rounded) {
    let copy = |s: &[BlockValue], d: &mut Vec<BlockValue>| {
        let same = d.len() == s.len()
            && d.iter().zip(s).all(|(p, q)| match (p, q) {
                (BlockValue::Dense(p), BlockValue::Dense(q)) => {
                    p.nrows() == q.nrows() && p.ncols() == q.ncols()
                }
                (BlockValue::Diag(p), BlockValue::Diag(q)) => p.len() == q.len(),
                _ => false,
            });
        if same {
            crate::work::copy_blocks(d, s);
        } else {
            *d = s.to_vec();
        }
    };
    copy(&src.0, &mut dst.0);
    dst.1.clear();
    dst.1.extend_from_slice(&src.1);
    copy(&src.2, &mut dst.2);
}

#[inline(always)]
fn zeros<T: Real>(sf: &StdForm) -> DBlocks<T> {
    sf.blocks
        .iter()
        .map(|bd| {
            let n = bd.block.dim();
            if bd.block.is_diag() {
                DBlock::Diag(vec![T::ZERO; n])
            } else {
                DBlock::Dense(dd::Sq::zeros(n))
            }
        })
        .collect()
}

/// `out ← 𝒜(H)`, `𝒜(H)ᵢ = ⟨Aᵢ, H⟩` (symmetric part of `H`).
#[inline(always)]
fn op_a_into<T: Real>(sf: &StdForm, h: &[DBlock<T>], out: &mut Vec<T>) {
    // Loops, not iterator adaptors: those are not always inlined into `with_fma`.
    out.clear();
    for i in 0..sf.m {
        out.push({
            let mut s = T::ZERO;
            for &(blk, idx) in &sf.var_blocks[i] {
                let cb = &sf.blocks[blk].cons[idx];
                match &h[blk] {
                    DBlock::Dense(g) => {
                        for &(a, b, v) in &cb.upper {
                            let t = if a == b {
                                g[(a, a)]
                            } else {
                                g[(a, b)] + g[(b, a)]
                            };
                            s += T::from_f64(v) * t;
                        }
                    }
                    DBlock::Diag(g) => {
                        for &(a, _, v) in &cb.upper {
                            s += T::from_f64(v) * g[a];
                        }
                    }
                }
            }
            s
        });
    }
}

#[inline(always)]
fn add_sparse<T: Real>(target: &mut DBlock<T>, upper: &[(usize, usize, f64)], alpha: T) {
    match target {
        DBlock::Dense(g) => {
            for &(a, b, v) in upper {
                let t = alpha * T::from_f64(v);
                g[(a, b)] += t;
                if a != b {
                    g[(b, a)] += t;
                }
            }
        }
        DBlock::Diag(g) => {
            for &(a, _, v) in upper {
                g[a] += alpha * T::from_f64(v);
            }
        }
    }
}

/// `out` given the block structure of `a` (the same kinds and orders), its allocations kept
/// when it has it already: the `_into` functions below write every entry, so what `out`
/// held is never read. Buffers an iteration writes into this way ([`Work`]) are allocated
/// once per phase instead of once per iteration.
#[inline(always)]
fn shape_like<T: Real>(out: &mut DBlocks<T>, a: &[DBlock<T>]) {
    let same = out.len() == a.len()
        && out.iter().zip(a).all(|(o, b)| match (o, b) {
            (DBlock::Dense(p), DBlock::Dense(q)) => p.nrows() == q.nrows(),
            (DBlock::Diag(p), DBlock::Diag(q)) => p.len() == q.len(),
            _ => false,
        });
    if !same {
        *out = a.to_vec();
    }
}

/// `out ← 0` in the block structure of `sf` ([`zeros`], its allocations kept when it has
/// that structure already).
#[inline(always)]
fn zeros_into<T: Real>(sf: &StdForm, out: &mut DBlocks<T>) {
    let same = out.len() == sf.blocks.len()
        && out.iter().zip(&sf.blocks).all(|(o, bd)| {
            let n = bd.block.dim();
            match o {
                DBlock::Dense(g) => !bd.block.is_diag() && g.nrows() == n,
                DBlock::Diag(v) => bd.block.is_diag() && v.len() == n,
            }
        });
    if !same {
        *out = zeros(sf);
        return;
    }
    for o in out.iter_mut() {
        o.elems_mut().fill(T::ZERO);
    }
}

/// `out ← 𝒜*(y) = Σ yᵢ Aᵢ`.
#[inline(always)]
fn op_at_into<T: Real>(sf: &StdForm, y: &[T], out: &mut DBlocks<T>) {
    zeros_into(sf, out);
    for (blk, bd) in sf.blocks.iter().enumerate() {
        for cb in &bd.cons {
            let yi = y[cb.var];
            if yi.hi() != 0.0 {
                add_sparse(&mut out[blk], &cb.upper, yi);
            }
        }
    }
}

/// `out ← a + α b` (`a` copied, then `α b` added entry by entry).
#[inline(always)]
fn axpy_into<T: Real>(a: &[DBlock<T>], alpha: T, b: &[DBlock<T>], out: &mut DBlocks<T>) {
    shape_like(out, a);
    for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
        let o = o.elems_mut();
        o.copy_from_slice(x.elems());
        for (p, q) in o.iter_mut().zip(y.elems()) {
            *p += alpha * *q;
        }
    }
}

/// `a ← a + α b` (what [`axpy_into`] forms, in place).
#[inline(always)]
fn axpy_in_place<T: Real>(a: &mut [DBlock<T>], alpha: T, b: &[DBlock<T>]) {
    for (o, y) in a.iter_mut().zip(b) {
        for (p, q) in o.elems_mut().iter_mut().zip(y.elems()) {
            *p += alpha * *q;
        }
    }
}

/// `out ← (a + α b) + β c`, as two [`axpy_into`]s would form it, in one pass.
#[inline(always)]
fn axpy2_into<T: Real>(
    a: &[DBlock<T>],
    alpha: T,
    b: &[DBlock<T>],
    beta: T,
    c: &[DBlock<T>],
    out: &mut DBlocks<T>,
) {
    shape_like(out, a);
    for (((o, x), y), v) in out.iter_mut().zip(a).zip(b).zip(c) {
        let o = o.elems_mut();
        o.copy_from_slice(x.elems());
        for ((p, q), r) in o.iter_mut().zip(y.elems()).zip(v.elems()) {
            *p = (*p + alpha * *q) + beta * *r;
        }
    }
}

/// `Σ aᵢⱼ bᵢⱼ` over all blocks, in entry order.
#[inline(always)]
fn inner<T: Real>(a: &[DBlock<T>], b: &[DBlock<T>]) -> T {
    let mut s = T::ZERO;
    for (x, y) in a.iter().zip(b) {
        for (p, q) in x.elems().iter().zip(y.elems()) {
            s += *p * *q;
        }
    }
    s
}

/// `⟨X + α ΔX, Z + β ΔZ⟩` without forming either sum (the same operations as
/// [`axpy_into`] then [`inner`]).
#[inline(always)]
fn inner_of_steps<T: Real>(
    x: &[DBlock<T>],
    alpha: T,
    dx: &[DBlock<T>],
    z: &[DBlock<T>],
    beta: T,
    dz: &[DBlock<T>],
) -> T {
    let mut s = T::ZERO;
    for (((x, dx), z), dz) in x.iter().zip(dx).zip(z).zip(dz) {
        for (((p, dp), q), dq) in x
            .elems()
            .iter()
            .zip(dx.elems())
            .zip(z.elems())
            .zip(dz.elems())
        {
            s += (*p + alpha * *dp) * (*q + beta * *dq);
        }
    }
    s
}

/// `out ←` [`triple_into`] block by block; `tmp` holds `Q R` of a dense block.
#[inline(always)]
fn triples_into<T: Real>(
    p: &[DBlock<T>],
    q: &[DBlock<T>],
    r: &[DBlock<T>],
    tmp: &mut Vec<T>,
    out: &mut DBlocks<T>,
) {
    shape_like(out, p);
    for (((a, b), c), o) in p.iter().zip(q).zip(r).zip(out.iter_mut()) {
        triple_into(a, b, c, tmp, o);
    }
}

/// `out ← P Q R` (dense) or elementwise (diagonal); `out` has the structure of `P`.
#[inline(always)]
fn triple_into<T: Real>(
    p: &DBlock<T>,
    q: &DBlock<T>,
    r: &DBlock<T>,
    tmp: &mut Vec<T>,
    out: &mut DBlock<T>,
) {
    match (p, q, r, out) {
        (DBlock::Dense(p), DBlock::Dense(q), DBlock::Dense(r), DBlock::Dense(out)) => {
            let n = p.nrows();
            tmp.resize(n * n, T::ZERO);
            dd::product_into(tmp, &q.a, &r.a, n);
            dd::product_into(&mut out.a, &p.a, tmp, n);
        }
        (DBlock::Diag(p), DBlock::Diag(q), DBlock::Diag(r), DBlock::Diag(out)) => {
            for (o, ((a, b), c)) in out.iter_mut().zip(p.iter().zip(q).zip(r)) {
                *o = *a * *b * *c;
            }
        }
        _ => unreachable!("same structure"),
    }
}

/// `½ (G + Gᵀ)` in place (the entry `(i, j)` and `(j, i)` are the same sum: the
/// double-double addition is commutative bit for bit).
#[inline(always)]
fn sym_in_place<T: Real>(a: &mut [DBlock<T>]) {
    let half = T::from_f64(0.5);
    for b in a {
        if let DBlock::Dense(g) = b {
            let n = g.nrows();
            for j in 0..n {
                for i in j..n {
                    let v = half * (g.a[j * n + i] + g.a[i * n + j]);
                    g.a[j * n + i] = v;
                    g.a[i * n + j] = v;
                }
            }
        }
    }
}

/// Cholesky factors (dense blocks, `None` for diagonal ones) of a block matrix into `out`,
/// whose factors' buffers are reused; `false` if it is not positive definite (`out` then
/// holds partial factors).
#[inline(always)]
fn cholesky_into<T: Real>(a: &[DBlock<T>], out: &mut Vec<Option<dd::Llt<T>>>) -> bool {
    out.truncate(a.len());
    out.resize_with(a.len(), || None);
    for (b, f) in a.iter().zip(out.iter_mut()) {
        match b {
            DBlock::Dense(g) => {
                if !dd::cholesky_into(g, false, f.get_or_insert_with(dd::Llt::empty)) {
                    return false;
                }
            }
            DBlock::Diag(v) => {
                for x in v {
                    if !(x.hi() > 0.0 && x.hi().is_finite()) {
                        return false;
                    }
                }
                *f = None;
            }
        }
    }
    true
}

/// `out ← A⁻¹` from the factors of [`cholesky_into`] (symmetrised).
#[inline(always)]
fn inverse_into<T: Real>(a: &[DBlock<T>], l: &[Option<dd::Llt<T>>], out: &mut DBlocks<T>) {
    shape_like(out, a);
    for ((b, l), o) in a.iter().zip(l).zip(out.iter_mut()) {
        match (b, l, o) {
            (DBlock::Dense(_), Some(l), DBlock::Dense(inv)) => {
                dd::spd_inverse_into(l, inv);
                let n = inv.nrows();
                let half = T::from_f64(0.5);
                for j in 0..n {
                    for i in j..n {
                        let v = half * (inv.a[j * n + i] + inv.a[i * n + j]);
                        inv.a[j * n + i] = v;
                        inv.a[i * n + j] = v;
                    }
                }
            }
            (DBlock::Diag(v), _, DBlock::Diag(d)) => {
                for (d, x) in d.iter_mut().zip(v) {
                    *d = T::ONE / *x;
                }
            }
            _ => unreachable!("dense block has a factor"),
        }
    }
}

/// Scratch of [`max_step`] for one dense block of order `n`, kept across iterations: the
/// double-double `L⁻¹ ΔA L⁻ᵀ` (and the factor of the definiteness test), the `f64`
/// matrices and faer's workspace of the tridiagonal reduction ([`crate::linalg`]'s, with
/// the same faer calls on the same matrices, so the same step).
struct StepScratch<T> {
    w: dd::Sq<T>,
    wt: dd::Sq<T>,
    /// The reciprocal pivots of the definiteness test.
    recip: Vec<T>,
    s: Mat<f64>,
    l: Mat<f64>,
    householder: Mat<f64>,
    buf: faer::dyn_stack::MemBuffer,
    /// The diagonal and subdiagonal of the tridiagonal matrix.
    d: Vec<f64>,
    e: Vec<f64>,
}

impl<T: Real> StepScratch<T> {
    fn new(n: usize) -> Self {
        use faer::linalg::evd::tridiag;
        let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n, n);
        let req = tridiag::tridiag_in_place_scratch::<f64>(n, faer::Par::Seq, Default::default());
        StepScratch {
            w: dd::Sq::zeros(n),
            wt: dd::Sq::zeros(n),
            recip: Vec::with_capacity(n),
            s: Mat::zeros(n, n),
            l: Mat::zeros(n, n),
            householder: Mat::zeros(bs, n.saturating_sub(1)),
            buf: faer::dyn_stack::MemBuffer::new(req),
            d: Vec::with_capacity(n),
            e: Vec::with_capacity(n),
        }
    }

    /// The smallest eigenvalue of `self.s` if below `threshold`, as a lower bound within
    /// the fraction [`crate::linalg::STEP_EIGENVALUE_TOLERANCE`] of itself (what a step
    /// length needs; [`crate::linalg::tridiagonal_step_eigenvalue_below`]); blocks of order 1
    /// and non-finite ones exactly, by [`crate::linalg::min_eigenvalue_below`].
    fn min_eigenvalue_below(&mut self, threshold: f64) -> Option<f64> {
        let n = self.s.nrows();
        if n < 2 || !crate::linalg::lower_is_finite(self.s.as_ref()) {
            return crate::linalg::min_eigenvalue_below(self.s.as_ref(), threshold);
        }
        let t = &mut self.l;
        t.fill(0.0);
        t.copy_from_triangular_lower(self.s.as_ref());
        self.householder.fill(0.0);
        faer::linalg::evd::tridiag::tridiag_in_place(
            t.as_mut(),
            self.householder.as_mut(),
            faer::Par::Seq,
            faer::dyn_stack::MemStack::new(&mut self.buf),
            Default::default(),
        );
        self.d.clear();
        self.d.extend((0..n).map(|i| t[(i, i)]));
        self.e.clear();
        self.e.extend((0..n - 1).map(|i| t[(i + 1, i)]));
        crate::linalg::tridiagonal_step_eigenvalue_below(&self.d, &self.e, threshold)
    }
}

/// One [`StepScratch`] per dense block (`None` for diagonal ones).
type StepScratches<T> = Vec<Option<StepScratch<T>>>;

fn step_scratches<T: Real>(a: &[DBlock<T>]) -> StepScratches<T> {
    a.iter()
        .map(|b| match b {
            DBlock::Dense(g) => Some(StepScratch::new(g.nrows())),
            DBlock::Diag(_) => None,
        })
        .collect()
}

/// `min(cap, largest α with A + α ΔA ⪰ 0)`: `λmin(L⁻¹ ΔA L⁻ᵀ)` formed in double-double,
/// its eigenvalue taken in `f64` (the step needs a few digits, the matrix all of them), and
/// only for blocks that can lower the step below `cap` and the other blocks' (as in the
/// `f64` phase's `max_step`; on hinf1 three blocks in four were dismissed that way).
///
/// The dismissal is a double-double `L D Lᵀ` factorisation of `A + α ΔA` itself (`n³/6`
/// multiply-adds, no square root, [`dd::shifted_is_positive_definite`]), before
/// `L⁻¹ ΔA L⁻ᵀ` is formed (`n³`, two triangular solves); it was an `f64` factorisation of
/// `I + α L⁻¹ ΔA L⁻ᵀ` after it. Measured 2026-12-21 (AMD EPYC Zen 5, 2-core KVM), `lmi
/// solve` instructions (callgrind): hinf1 −5.4 %, hinf4 −1.8 %, hinf6 −3.4 %, hinf8
/// −4.4 %, qap6 −0.6 %; all 28 answers identical to the bit (`scripts/compare_answers.py`).
#[inline(always)]
fn max_step<T: Real>(
    a: &[DBlock<T>],
    l: &[Option<dd::Llt<T>>],
    da: &[DBlock<T>],
    cap: f64,
    scratch: &mut StepScratches<T>,
) -> f64 {
    let mut alpha = cap;
    for (((blk, l), dblk), sc) in a.iter().zip(l).zip(da).zip(scratch.iter_mut()) {
        match (blk, dblk) {
            (DBlock::Dense(_), DBlock::Dense(dm)) => {
                let l = l.as_ref().expect("dense block has a factor");
                let sc = sc.as_mut().expect("dense block has a scratch");
                let n = dm.nrows();
                // Only λ < −1/α can lower α: a block with A + α ΔA ≻ 0 (one L D Lᵀ
                // factorisation, in this precision) is dismissed before `S` is formed.
                if alpha.is_finite() {
                    let DBlock::Dense(am) = blk else {
                        unreachable!()
                    };
                    if dd::shifted_is_positive_definite(
                        am,
                        T::from_f64(alpha),
                        dm,
                        &mut sc.w,
                        &mut sc.recip,
                    ) {
                        continue;
                    }
                }
                sc.w.a.copy_from_slice(&dm.a);
                dd::solve_lower_in_place(l, &mut sc.w);
                for j in 0..n {
                    for i in 0..n {
                        sc.wt.a[j * n + i] = sc.w.a[i * n + j];
                    }
                }
                dd::solve_lower_in_place(l, &mut sc.wt);
                let wt = &sc.wt;
                for j in 0..n {
                    for i in 0..n {
                        sc.s[(i, j)] = 0.5 * (wt[(i, j)].hi() + wt[(j, i)].hi());
                    }
                }
                // A block with λmin above −1/α (one Sturm count) is dismissed too.
                let threshold = if alpha.is_finite() { -1.0 / alpha } else { 0.0 };
                match sc.min_eigenvalue_below(threshold) {
                    None => {}
                    Some(lam) if lam.is_nan() => return 0.0,
                    Some(lam) if lam < 0.0 => alpha = alpha.min(-1.0 / lam),
                    Some(_) => {}
                }
            }
            (DBlock::Diag(x), DBlock::Diag(dx)) => {
                for (x, dx) in x.iter().zip(dx) {
                    if dx.hi() < 0.0 {
                        alpha = alpha.min((-*x / *dx).hi());
                    }
                }
            }
            _ => unreachable!("same structure"),
        }
    }
    alpha
}

/// [`schur_into`] into a new matrix (for the tests).
#[cfg(test)]
fn schur<T: Real>(
    sf: &StdForm,
    x: &[DBlock<T>],
    w: &[DBlock<T>],
    deadline: Option<std::time::Instant>,
    parallel: bool,
) -> Option<dd::Sq<T>> {
    let mut mat = dd::Sq::zeros(sf.m);
    schur_into(sf, x, w, deadline, parallel, &mut mat)?;
    Some(mat)
}

/// The HKM Schur complement `Mᵢⱼ = Σ_blocks ⟨Aᵢ, X Aⱼ W⟩` in double-double, written over
/// `mat` (of order `m`), column by column: `G = X[:, rows] (Aⱼ W)[rows, :]` on the nonzero
/// rows of `Aⱼ`, then `⟨Aᵢ, G⟩` for `i ≥ j` into the entries `i ≥ j` of `mat`'s column `j`,
/// then mirrored to the upper triangle. With `parallel`, the columns are shared among
/// rayon's threads ([`schur_columns_par`]); each column is computed by the same operations
/// in the same order either way, so the matrix is the same to the last bit. `None` once
/// `deadline` has passed (checked before each column).
///
/// `mat` is kept from one iteration to the next, so that its pages are not returned to the
/// system and faulted in again: on qap6, m = 229, forming the matrix from a column per
/// allocation and freeing both took a fifth of the end game's time (perf samples 6.9 % and
/// 3.8 % against 52 % for the end game, measured 2026-12-21). Inlined, so that the
/// sequential path is compiled inside [`with_fma`] (a call of its own would compile the
/// double-double and triple-double products of `schur_column` without FMA, each `mul_add`
/// a call of the library's `fma`).
#[inline(always)]
fn schur_into<T: Real>(
    sf: &StdForm,
    x: &[DBlock<T>],
    w: &[DBlock<T>],
    deadline: Option<std::time::Instant>,
    parallel: bool,
    mat: &mut dd::Sq<T>,
) -> Option<()> {
    let m = sf.m;
    debug_assert_eq!(mat.nrows(), m);
    if parallel {
        schur_columns_par(sf, x, w, deadline, mat)?;
    } else {
        let scratch = &mut ColumnScratch::default();
        for j in 0..m {
            if deadline.is_some_and(|t| std::time::Instant::now() > t) {
                return None;
            }
            schur_column(sf, x, w, j, mat.col_as_slice_mut(j), scratch);
        }
    }
    mat.mirror_lower();
    Some(())
}

/// Smallest [`iteration_cost`] for which the end game's Schur complement is computed on
/// rayon's threads ([`schur_columns_par`]): from there on a Schur complement takes
/// milliseconds (control3, 3.0e6: 6 ms sequential), against about a millisecond once to
/// start rayon's pool and microseconds per iteration to wake it; the hinf problems (1e4,
/// 20–40 µs) stay sequential.
const PAR_MIN_COST: f64 = 1e6;

/// The columns of [`schur_into`] on rayon's threads, each column one task (rayon balances them:
/// the later columns have fewer entries `i ≥ j` to gather). Each task runs with
/// flush-to-zero ([`FlushDenormals`]: the mode is per thread, and the workers' is restored
/// when their share is done) and in code compiled with AVX2 and FMA
/// ([`schur_column_fma`]): a closure run by rayon's workers is not compiled inside
/// [`with_fma`], so without it every `mul_add` would be a call to the `fma` library
/// function. Those two are why the same loop once ran forty times slower than sequential.
/// Measured 2026-12-17 (AMD EPYC, 2-core KVM), side by side, best of 7, ms per
/// double-double iteration, Schur complement and whole iteration, sequential → threads
/// (with [`dd::cholesky_into`] on threads and [`kernel`]'s `gather_add`): control5 (m = 351)
/// 58.6 → 29.4 and 73.4 → 42.5, control3 (m = 136)
/// 5.9 → 3.2 and 8.1 → 5.5, qap6 (m = 229) 4.1 → 1.9 and 8.6 → 5.8. When the other core is
/// busy the threads gain nothing but lose little (control5 61.3 against 61.8 ms).
fn schur_columns_par<T: Real>(
    sf: &StdForm,
    x: &[DBlock<T>],
    w: &[DBlock<T>],
    deadline: Option<std::time::Instant>,
    mat: &mut dd::Sq<T>,
) -> Option<()> {
    use rayon::prelude::*;
    let fma = kernel::has_avx2();
    let m = sf.m;
    mat.a
        .par_chunks_mut(m.max(1))
        .enumerate()
        .try_for_each_init(
            || (FlushDenormals::new(), ColumnScratch::default()),
            |(_, scratch), (j, col)| {
                if deadline.is_some_and(|t| std::time::Instant::now() > t) {
                    return None;
                }
                #[cfg(target_arch = "x86_64")]
                if fma {
                    // SAFETY: the CPU has AVX2 and FMA (checked above).
                    unsafe { schur_column_fma(sf, x, w, j, col, scratch) };
                    return Some(());
                }
                let _ = fma;
                schur_column(sf, x, w, j, col, scratch);
                Some(())
            },
        )
}

/// The buffers of [`schur_column`] (`T`, `X B` and `G` of a dense block), kept from one
/// column to the next: on hinf1 the three allocations per block and column were most of the
/// end game's calls to the allocator.
struct ColumnScratch<T> {
    t: Vec<T>,
    xbm: Vec<T>,
    g: Vec<T>,
}

impl<T> Default for ColumnScratch<T> {
    fn default() -> Self {
        ColumnScratch {
            t: Vec::new(),
            xbm: Vec::new(),
            g: Vec::new(),
        }
    }
}

/// `v` as `len` zeros (its allocation kept).
#[inline(always)]
fn zeroed<T: Real>(v: &mut Vec<T>, len: usize) {
    v.clear();
    v.resize(len, T::ZERO);
}

/// [`schur_column`] compiled with AVX2 and FMA, for rayon's workers (see
/// [`schur_columns_par`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn schur_column_fma<T: Real>(
    sf: &StdForm,
    x: &[DBlock<T>],
    w: &[DBlock<T>],
    j: usize,
    col: &mut [T],
    scratch: &mut ColumnScratch<T>,
) {
    schur_column(sf, x, w, j, col, scratch)
}

/// Column `j` of [`schur_into`] written over `col` (of length `m`): its entries `i ≥ j`, zeros
/// above.
#[inline(always)]
fn schur_column<T: Real>(
    sf: &StdForm,
    x: &[DBlock<T>],
    w: &[DBlock<T>],
    j: usize,
    col: &mut [T],
    scratch: &mut ColumnScratch<T>,
) {
    col.fill(T::ZERO);
    for &(blk, idx) in &sf.var_blocks[j] {
        let bd = &sf.blocks[blk];
        let cj = &bd.cons[idx];
        match (&x[blk], &w[blk]) {
            (DBlock::Dense(xb), DBlock::Dense(wb)) => {
                let n = xb.nrows();
                // With a cover R (stdform::Cover): G = X[:, R] (Aⱼ W)[R, :] + (X B) W[R, :];
                // else R = the nonzero rows and the second term vanishes.
                let (rows, row_start, part, rest): (&[usize], &[usize], &[_], &[_]) =
                    match &cj.cover {
                        Some(cv) => (&cv.rows, &cv.row_start, &cv.part, &cv.rest),
                        None => (&cj.rows, &cj.row_start, &cj.full, &[]),
                    };
                // Row k of T = (Aⱼ W)[R, :] is Σ v W[:, c] over row R[k]'s nonzeros.
                let ColumnScratch { t, xbm, g } = scratch;
                zeroed(t, rows.len() * n);
                for (k, tk) in t.chunks_mut(n).enumerate() {
                    for &(_, c, v) in &part[row_start[k]..row_start[k + 1]] {
                        T::axpy(tk, T::from_f64(v), wb.col_as_slice(c));
                    }
                }
                // Column k of X B is Σ v X[:, a] over B's entries (a, k, v).
                zeroed(xbm, if rest.is_empty() { 0 } else { rows.len() * n });
                for &(a, k, v) in rest {
                    T::axpy(
                        &mut xbm[k * n..(k + 1) * n],
                        T::from_f64(v),
                        xb.col_as_slice(a),
                    );
                }
                // G[:, c] = Σ_k T[k, c] X[:, R[k]] + Σ_k W[R[k], c] (X B)[:, k], every entry
                // written (no zeros needed first: 22 kB a column at qap6's order 37).
                g.resize(n * n, T::ZERO);
                let terms = GTerms {
                    x: &xb.a,
                    w: &wb.a,
                    rows,
                    t,
                    xbm,
                    n,
                };
                if !T::schur_g(g, terms) {
                    schur_g_axpys(g, terms);
                }
                // `⟨Aᵢ, G⟩` for the later constraints: from `G` as it is (two products per
                // off-diagonal nonzero), or, in blocks of order ≥ SYMMETRIC_GATHER_MIN_ORDER
                // where they have more nonzeros than `G` has entries above its diagonal, from
                // `G + Gᵀ` formed once (one product each).
                let later = || bd.cons.iter().filter(|ci| ci.var >= j);
                let dense = n >= SYMMETRIC_GATHER_MIN_ORDER
                    && later().map(|ci| ci.upper.len()).sum::<usize>() > n * (n - 1) / 2;
                if dense {
                    symmetrize_upper(g, n);
                    for ci in later() {
                        col[ci.var] += T::gather::<true>(&ci.upper, g, n);
                    }
                } else {
                    for ci in later() {
                        col[ci.var] += T::gather::<false>(&ci.upper, g, n);
                    }
                }
            }
            (DBlock::Diag(xb), DBlock::Diag(wb)) => {
                for &(a, _, v) in &cj.upper {
                    let xw = xb[a] * wb[a] * T::from_f64(v);
                    for &(i, u) in bd.diag_at[a].iter().filter(|e| e.0 >= j) {
                        col[i] += xw * T::from_f64(u);
                    }
                }
            }
            _ => unreachable!("same structure"),
        }
    }
}

/// Rough cost of one double-double iteration in double-double multiply-adds (Schur
/// complement, its Cholesky, the block products), to decide whether the end game pays.
pub(crate) fn iteration_cost(sf: &StdForm) -> f64 {
    let m = sf.m as f64;
    let mut c = m * m * m / 3.0;
    for bd in &sf.blocks {
        let n = bd.block.dim() as f64;
        if bd.block.is_diag() {
            c += bd
                .diag_at
                .iter()
                .map(|l| (l.len() * l.len()) as f64)
                .sum::<f64>();
        } else {
            let nnz: f64 = bd.cons.iter().map(|cb| cb.upper.len() as f64).sum();
            for cb in &bd.cons {
                c += n * n * cb.dense_rank() as f64 + n * cb.full.len() as f64 + 0.5 * nnz;
            }
            c += 12.0 * n * n * n;
        }
    }
    c
}

/// What the main loop says of a rounded iterate.
pub(crate) enum Verdict {
    /// Good enough: return it.
    Accept,
    /// Out of time: return the best iterate seen.
    Stop,
    /// No longer improving: return the best iterate seen (the end game may go on in higher
    /// precision, judged afresh).
    Stall,
    /// Go on; the iterate's worst DIMACS measure.
    Continue(f64),
}

/// An iterate rounded to `f64`: `(X, y, Z)`.
type Rounded = (Vec<BlockValue>, Vec<f64>, Vec<BlockValue>);

/// An iterate in extended precision: `(X, y, Z)`.
type Iterate<T> = (DBlocks<T>, Vec<T>, DBlocks<T>);

/// What the end game needs from the main loop.
pub(crate) struct EndGame<'a> {
    /// The standard form the iterates live in (all constraints, for the residuals).
    pub sf: &'a StdForm,
    /// The independent constraints the Newton systems are solved on, and their indices.
    pub red: &'a StdForm,
    pub keep: &'a [usize],
    /// `C` as blocks.
    pub c: &'a [BlockValue],
    /// Total cone dimension (for `μ`).
    pub n: f64,
    /// When to abandon an iteration (checked once per Schur column).
    pub deadline: Option<std::time::Instant>,
    /// Whether the end game may use rayon's threads (`threads` ≠ 1 in the settings); it
    /// does where the Schur complement is large enough ([`PAR_MIN_COST`]).
    pub parallel: bool,
}

/// Largest [`iteration_cost`] (in double-double multiply-adds) for which a double-double
/// end game that stalls goes on in triple-double ([`Q`]). A triple-double iteration costs
/// about twenty double-double ones here (hinf8: 3.9 ms against 0.2 ms), so this keeps those
/// iterations at a few milliseconds (hinf5: 9.6e3).
const TRIPLE_MAX_COST: f64 = 3e4;

/// The triple-double rerun of [`run`] is made only when the double-double phase's best
/// measure is within this many times the tolerance. Measured 2026-12-20 (AMD EPYC Zen 5) on
/// hinf1–8, qap6, control1–4, truss1 and truss4, each file and its renumberings (261 solves)
/// at the tolerances 1e-8 and 1e-7: every rerun that reached the tolerance started from a
/// double-double best of at most 2.49 times it (hinf7 at 1e-8: 1.79e-8, 2.34e-8, 2.49e-8;
/// hinf8 up to 1.53e-8; hinf5 at 1e-7: 1.05e-7), and none of the 41 from 5.4–10.5 times it
/// did (hinf5 at 1e-8: best 5.4e-8–1.05e-7 before the rerun, 5.5e-8–9.8e-8 after, all
/// `reduced_accuracy`). Skipping those saves hinf5 its 14 triple-double iterations.
pub(crate) const RERUN_WITHIN: f64 = 4.0;

/// Double-double iterations from `(x, y, z)`, with a callback judging each iterate's `f64`
/// rounding ([`Verdict`]); on small problems ([`TRIPLE_MAX_COST`]) a double-double phase that
/// stalls or fails is run again in triple-double ([`Q`]) from the same start, the callback told so by
/// its last argument (`true` on the first iterate of that phase), and the better of the two
/// phases' best iterates is returned.
///
/// Why more than double-double: where the SDPA x diverges (hinf5: |y| → 1e6–1e7 here), the Schur
/// complement's eigenvalue along the direction y diverges in falls like `X_v / t` (the
/// primal mass and the dual growth along it) while the largest grows like `‖X‖ ‖Z⁻¹‖`, and
/// near μ ≈ 2e-7 its condition passes 1/ε_dd ≈ 1e32: the double-double Cholesky then
/// needs the regularisation of [`iterate`] (hinf5, renumbering 11: at every second step
/// from μ = 1.9e-7 on), which damps exactly that direction, and
/// the primal residual along it stops falling (hinf5: yᵀR_p constant to four digits over
/// the last ten iterations while μ fell to 1e-15). The error of a double-double direction's
/// primal part, `𝒜(ΔX) − (b − 𝒜(X))`, is likewise about `ε_dd ‖X‖ ‖Z⁻¹‖ ‖Δy‖` (1.8e-18
/// ‖Δy‖ at the end game's start, 2–3e-17 ‖Δy‖ at μ ≈ 2e-7). Quad-double alone does not
/// help: with the full-residual corrector its steps collapse at the same μ ≈ 2e-7 (hinf5 at
/// 1e-7: 4 of 11 orderings `optimal`); with the corrector of [`iterate`] (η = σ, one step
/// length) it is what lets the iterates go on: hinf5 at 1e-7, the file and 80 renumberings
/// of its variables, 80 of 81 `optimal` with the quad-double phase, 19 of 31 without
/// (measured 2026-12-16 at 810f1be). The rerun is now in triple-double, which gives the
/// same answers at less cost (see [`Q`]).
///
/// The rerun is made only when the double-double phase's best measure is within
/// `rerun_below` (the caller's [`RERUN_WITHIN`] times its tolerance): it retraces that
/// phase's iterates to a few digits and gains a factor of 1.0–2.5 on the best measure, never
/// more (see [`RERUN_WITHIN`]).
///
/// Runs at most `max_iter` iterations in all and returns the accepted iterate, or else the
/// rounded iterate with the smallest measure seen (the starting point if none is better),
/// and how many iterations ran.
pub(crate) fn run(
    eg: &EndGame<'_>,
    x0: &[BlockValue],
    y0: &[f64],
    z0: &[BlockValue],
    max_iter: usize,
    rerun_below: f64,
    mut judge: impl FnMut(&[BlockValue], &[f64], &[BlockValue], bool) -> Verdict,
) -> (Vec<BlockValue>, Vec<f64>, Vec<BlockValue>, usize) {
    let _ftz = FlushDenormals::new();
    let small = iteration_cost(eg.red) <= TRIPLE_MAX_COST;
    let dd = phase::<D>(eg, x0, y0, z0, max_iter, small, &mut |x, y, z| {
        judge(x, y, z, false)
    });
    let rerun = small
        && dd.iterations < max_iter
        && matches!(dd.end, End::Stall | End::Failed)
        && dd.worst <= rerun_below;
    if !rerun {
        let (xr, yr, zr) = dd.rounded;
        return (xr, yr, zr, dd.iterations);
    }
    if std::env::var_os("SDP_CORE_DEBUG").is_some() {
        eprintln!("sdp-core: triple-double end game from the double-double one's start");
    }
    // Not from the double-double phase's best iterate: that one lies where the
    // double-double Schur complement had lost the direction y diverges in (measured on
    // hinf5 at 1e-7, the file and ten renumberings: 11 of 11 `optimal` from the start, 9 of
    // 11 from the best iterate). From the end game's start, the triple-double iterates
    // retraced the double-double ones to three or four digits until the latter first needed
    // a regularised Schur factor (step 22 on hinf8, 23 on hinf5, 11 on hinf7), so the rerun
    // starts RESTART_BACKOFF iterates before that step (the start itself if there are fewer).
    let (sx, sy, sz) = match &dd.restart {
        Some((x, y, z)) => (&x[..], &y[..], &z[..]),
        None => (x0, y0, z0),
    };
    let mut first = true;
    let td = phase::<Q>(
        eg,
        sx,
        sy,
        sz,
        max_iter - dd.iterations,
        false,
        &mut |x, y, z| {
            let v = judge(x, y, z, first);
            first = false;
            v
        },
    );
    let iterations = dd.iterations + td.iterations;
    // Whichever phase's best is better; an accepted iterate is returned as is.
    let better = matches!(td.end, End::Accepted) || td.worst <= dd.worst;
    let (xr, yr, zr) = if better { td.rounded } else { dd.rounded };
    (xr, yr, zr, iterations)
}

/// How a [`phase`] ended.
enum End {
    /// The callback accepted an iterate.
    Accepted,
    /// The callback said stop (time).
    Stopped,
    /// The callback said the iterates no longer improve.
    Stall,
    /// A factorisation failed or the step vanished.
    Failed,
    /// The iteration limit.
    Limit,
}

/// What a [`phase`] returns.
struct Phase {
    /// The accepted iterate, or the best rounded one.
    rounded: Rounded,
    /// The measure of `rounded` (0 if it was accepted).
    worst: f64,
    /// Iterations run.
    iterations: usize,
    /// Why it stopped.
    end: End,
    /// With `keep_restart`: the rounded iterate [`RESTART_BACKOFF`] steps before the first
    /// whose Schur factor needed regularisation, where a rerun in more precision can start.
    restart: Option<Rounded>,
}

/// The callback judging a rounded iterate `(X, y, Z)`.
type Judge<'a> = dyn FnMut(&[BlockValue], &[f64], &[BlockValue]) -> Verdict + 'a;

/// Iterations in the arithmetic `T` from `(x0, y0, z0)`, judged by `judge` (see [`run`]),
/// compiled with FMA and AVX2 where the CPU has them ([`with_fma`]).
fn phase<T: Real>(
    eg: &EndGame<'_>,
    x0: &[BlockValue],
    y0: &[f64],
    z0: &[BlockValue],
    max_iter: usize,
    keep_restart: bool,
    judge: &mut Judge<'_>,
) -> Phase {
    #[cfg(target_arch = "x86_64")]
    if kernel::has_avx2() {
        // SAFETY: the CPU has AVX2 and FMA (checked just above).
        return unsafe { with_fma::<T>(eg, x0, y0, z0, max_iter, keep_restart, judge) };
    }
    phase_body::<T>(eg, x0, y0, z0, max_iter, keep_restart, judge)
}

/// [`phase_body`] compiled with AVX2 and FMA: the end game's helpers are `#[inline(always)]`
/// so that all of it, the double-double and triple-double operations ([`double::Double`],
/// [`triple::Triple`]) included, is compiled here, where `mul_add` is one `vfmadd` instead
/// of a library call (code compiled without the target feature calls `fma`). Same
/// operations, same results: `fma` is exactly rounded either way, and nothing is
/// reassociated. Measured 2026-12-17 (AMD EPYC, 2 cores), side by side with `fx128` and
/// no target feature: hinf1..8 solved in 68.0 ms instead of 74.2 (hinf5, hinf7, hinf8 with
/// their triple-double reruns 10 % faster), identical answers on all 28 files.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn with_fma<T: Real>(
    eg: &EndGame<'_>,
    x0: &[BlockValue],
    y0: &[f64],
    z0: &[BlockValue],
    max_iter: usize,
    keep_restart: bool,
    judge: &mut Judge<'_>,
) -> Phase {
    phase_body::<T>(eg, x0, y0, z0, max_iter, keep_restart, judge)
}

/// The body of [`phase`].
#[inline(always)]
fn phase_body<T: Real>(
    eg: &EndGame<'_>,
    x0: &[BlockValue],
    y0: &[f64],
    z0: &[BlockValue],
    max_iter: usize,
    keep_restart: bool,
    judge: &mut Judge<'_>,
) -> Phase {
    let (sf, red) = (eg.sf, eg.red);
    let (mut x, mut y, mut z): Iterate<T> = (
        to_dd(x0),
        y0.iter().map(|&v| T::from_f64(v)).collect(),
        to_dd(z0),
    );
    let c = to_dd(eg.c);
    let b: Vec<T> = red.b.iter().map(|&v| T::from_f64(v)).collect();
    let nn = T::from_f64(eg.n);
    let mut best: Option<(f64, Rounded)> = None;
    let mut iterations = 0;
    let mut history: std::collections::VecDeque<Rounded> = std::collections::VecDeque::new();
    let mut restart: Option<Rounded> = None;
    let mut work = Work::new(&x, &z);
    // The rounded iterate, written over each iteration (its buffers swapped with `best`'s
    // when it is the best so far), and the buffers of its rounding.
    let mut cur: Rounded = (Vec::new(), Vec::new(), Vec::new());
    let (mut dy, mut aty, mut zs) = (Vec::new(), Vec::new(), Vec::new());
    let end = loop {
        // Round y first, then Z against the rounded y (Z + 𝒜*(y − ŷ) in extended
        // precision): with |y| large, rounding both independently would add ε|y|‖A‖ to R_d.
        let (xr, yr, zr) = &mut cur;
        yr.clear();
        yr.extend(y.iter().map(|v| v.hi()));
        dy.clear();
        for (a, b) in y.iter().zip(yr.iter()) {
            dy.push(*a - T::from_f64(*b));
        }
        to_f64_into(&x, xr);
        op_at_into(sf, &dy, &mut aty);
        axpy_into(&z, T::ONE, &aty, &mut zs);
        to_f64_into(&zs, zr);
        let worst = match judge(xr, yr, zr) {
            Verdict::Accept => {
                return Phase {
                    rounded: cur,
                    worst: 0.0,
                    iterations,
                    end: End::Accepted,
                    restart,
                }
            }
            // (A stop at the first iterate, with a time limit that has just run out, still
            // returns it: it panicked at `best.expect` before, found by a probe of the time
            // limits, hinf3 with a 0.78 ms limit.)
            Verdict::Stop => {
                best.get_or_insert((f64::INFINITY, cur));
                break End::Stopped;
            }
            Verdict::Stall => {
                best.get_or_insert((f64::INFINITY, cur));
                break End::Stall;
            }
            Verdict::Continue(worst) => worst,
        };
        if keep_restart && restart.is_none() {
            // The oldest entry's buffers take the copy once the history is full.
            let mut slot = if history.len() > RESTART_BACKOFF {
                history.pop_front().expect("not empty")
            } else {
                (Vec::new(), Vec::new(), Vec::new())
            };
            copy_rounded(&cur, &mut slot);
            history.push_back(slot);
        }
        match &mut best {
            Some((bw, br)) if worst < *bw => {
                *bw = worst;
                std::mem::swap(br, &mut cur);
            }
            Some(_) => {}
            None => best = Some((worst, std::mem::take(&mut cur))),
        }
        if iterations >= max_iter {
            break End::Limit;
        }
        iterations += 1;
        if iterate(eg, &c, &b, nn, &mut x, &mut y, &mut z, &mut work).is_none() {
            break End::Failed;
        }
        if keep_restart && work.regularised && restart.is_none() {
            restart = history.pop_front();
        }
    };
    let (worst, rounded) = best.expect("judged at least once");
    Phase {
        rounded,
        worst,
        iterations,
        end,
        restart,
    }
}

/// How many iterates before the first regularised step the triple-double rerun starts
/// ([`Phase::restart`]). Measured 2026-12-17 (AMD EPYC) with the file and 200 renumberings
/// at 1e-7, 100 at 1e-8, against the rerun from the end game's start (hinf5 `optimal` at
/// 1e-7 201 of 201 times, hinf8 at 1e-8 99 of 101): two iterates back, hinf5 185 of 201 and
/// hinf8 53 of 101; six, 200 of 201 and 89 of 101; ten, 201 of 201 (401 of 401 with 400
/// renumberings) and 99 of 101, with hinf5 at 1e-8 12.6 ms instead of 15.9 ms on average and
/// hinf8 7.6 instead of 10.2 ms (hinf7, whose first regularised step is its 11th, and
/// hinf1–4 and hinf6, which need no rerun, unchanged).
const RESTART_BACKOFF: usize = 10;

/// Buffers an [`iterate`] reuses from one iteration to the next (measured 2026-12-17 on
/// hinf1: allocation was a tenth of a double-double iteration). Every block matrix and
/// vector of an iteration is one of these, written over by the `_into` functions with the
/// same operations as when each was a new allocation, so the iterates are the same to the
/// last bit. Measured 2026-12-21 (AMD EPYC Zen 3, 2-core KVM), `lmi solve` instructions
/// (callgrind), against the end game that allocated each of them anew (`axpy`, `op_at`,
/// `triples`, `inverse`, `cholesky` and the Newton directions returning new blocks, a new
/// iterate per step): hinf1's end game 9.30 M → 8.81 M (its allocator, `memcpy` and
/// `memset` 1.13 M → 0.72 M over the whole solve), the solves hinf1 16.96 M → 16.52 M,
/// hinf4 19.19 M → 19.00 M, hinf7 33.78 M → 32.44 M, hinf8 35.62 M → 34.19 M (hinf7 and
/// hinf8 with [`Real::dot`]'s loop), qap6 1,503 M → 1,506 M (the `fill`s of its block of
/// order 37 are `memset` calls by `rep stosb`, which callgrind counts an instruction a
/// byte, where the new blocks were zeroed by inline stores); all 28 answers identical.
struct Work<T> {
    /// [`max_step`]'s scratch for `X` and for `Z`.
    sx: StepScratches<T>,
    sz: StepScratches<T>,
    /// The inner product of [`triple_into`].
    tmp: Vec<T>,
    /// Whether an iteration's Schur factor has needed the regularisation of [`iterate`].
    regularised: bool,
    /// The Schur complement ([`schur_into`]), kept for the next iteration.
    schur: dd::Sq<T>,
    /// Its Cholesky factor.
    llt: dd::Llt<T>,
    /// The factors of `X` and `Z` ([`cholesky_into`]).
    lx: Vec<Option<dd::Llt<T>>>,
    lz: Vec<Option<dd::Llt<T>>>,
    /// `W = Z⁻¹`, `𝒜*(y)`, `R_d`, `X R_d W`, `b − 𝒜(X)` and the second-order term.
    w: DBlocks<T>,
    aty: DBlocks<T>,
    rd: DBlocks<T>,
    xrdw: DBlocks<T>,
    rp: Vec<T>,
    corr: DBlocks<T>,
    /// The predictor's and the corrector's directions.
    pred: Direction<T>,
    dir: Direction<T>,
    /// The scratch of [`Newton::direction`].
    scratch: DirectionScratch<T>,
}

impl<T: Real> Work<T> {
    /// The buffers for iterates shaped like `(x, z)` (the block matrices are shaped on
    /// first use).
    fn new(x: &[DBlock<T>], z: &[DBlock<T>]) -> Self {
        Work {
            sx: step_scratches(x),
            sz: step_scratches(z),
            tmp: Vec::new(),
            regularised: false,
            schur: dd::Sq::zeros(0),
            llt: dd::Llt::empty(),
            lx: Vec::new(),
            lz: Vec::new(),
            w: Vec::new(),
            aty: Vec::new(),
            rd: Vec::new(),
            xrdw: Vec::new(),
            rp: Vec::new(),
            corr: Vec::new(),
            pred: Direction::default(),
            dir: Direction::default(),
            scratch: DirectionScratch::default(),
        }
    }
}

/// A Newton direction `(ΔX, Δy, ΔZ)` ([`Newton::direction`]).
struct Direction<T> {
    dx: DBlocks<T>,
    dy: Vec<T>,
    dz: DBlocks<T>,
}

impl<T> Default for Direction<T> {
    fn default() -> Self {
        Direction {
            dx: Vec::new(),
            dy: Vec::new(),
            dz: Vec::new(),
        }
    }
}

/// The intermediate results of [`Newton::direction`]: `H`, `𝒜(H)`, the Schur right-hand
/// side, `𝒜*(Δy)`, `X ΔZ W` and the residual of the refinement ([`Newton::solve_into`]).
struct DirectionScratch<T> {
    h: DBlocks<T>,
    ah: Vec<T>,
    rhs: Vec<T>,
    atdy: DBlocks<T>,
    xdzw: DBlocks<T>,
    r: Vec<T>,
}

impl<T> Default for DirectionScratch<T> {
    fn default() -> Self {
        DirectionScratch {
            h: Vec::new(),
            ah: Vec::new(),
            rhs: Vec::new(),
            atdy: Vec::new(),
            xdzw: Vec::new(),
            r: Vec::new(),
        }
    }
}

/// One predictor-corrector step, taken in place on `(x, y, z)`; `None` (the iterate left
/// as it was) if a factorisation fails or the step vanishes.
///
/// Everything in double-double, the Schur complement too: assembled and factored in `f64`
/// it is no preconditioner at all once `cond(M) ε ≥ 1`, which is where the end game runs
/// (measured: refinement with an `f64` factor stalls on every hinf problem).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn iterate<T: Real>(
    eg: &EndGame<'_>,
    c: &[DBlock<T>],
    b: &[T],
    nn: T,
    xm: &mut [DBlock<T>],
    y: &mut [T],
    zm: &mut [DBlock<T>],
    work: &mut Work<T>,
) -> Option<()> {
    let (sf, red, keep) = (eg.sf, eg.red, eg.keep);
    let (x, z) = (&*xm, &*zm);
    let mu = inner(x, z) / nn;
    op_at_into(sf, y, &mut work.aty);
    axpy2_into(c, -T::ONE, z, -T::ONE, &work.aty, &mut work.rd);
    let (okx, okz) = (
        cholesky_into(x, &mut work.lx),
        cholesky_into(z, &mut work.lz),
    );
    if !(okx && okz) {
        debug("X or Z not positive definite");
        return None;
    }
    inverse_into(z, &work.lz, &mut work.w);
    let t_iter = std::time::Instant::now();
    // (The cost first: asking rayon for its thread count starts its global pool.)
    let parallel =
        eg.parallel && iteration_cost(red) >= PAR_MIN_COST && rayon::current_num_threads() > 1;
    if work.schur.nrows() != red.m {
        work.schur = dd::Sq::zeros(red.m);
    }
    if schur_into(red, x, &work.w, eg.deadline, parallel, &mut work.schur).is_none() {
        debug("out of time");
        return None;
    }
    let mmat = &work.schur;
    let t_schur = t_iter.elapsed();
    // Cholesky; when even double-double loses definiteness (the hinf problems' Schur
    // complements reach cond(M) > 1e32), a growing multiple of the diagonal is added and
    // refinement against the unregularised `M` removes its effect.
    let dmax = (0..mmat.nrows())
        .map(|i| mmat[(i, i)].hi().abs())
        .fold(0.0, f64::max);
    let mut factored = dd::cholesky_into(mmat, parallel, &mut work.llt);
    let mut regularised = false;
    for k in [1e-30, 1e-26, 1e-22, 1e-18, 1e-14] {
        if factored {
            break;
        }
        work.regularised = true;
        regularised = true;
        let mut reg = mmat.clone();
        for i in 0..reg.nrows() {
            reg[(i, i)] += T::from_f64(k * dmax.max(1e-300));
        }
        factored = dd::cholesky_into(&reg, parallel, &mut work.llt);
    }
    if !factored {
        debug("Schur complement not positive definite");
        return None;
    }
    let t_chol = t_iter.elapsed();
    triples_into(x, &work.rd, &work.w, &mut work.tmp, &mut work.xrdw);
    // b − 𝒜(X) on the independent constraints: a direction with `eta` > 0 keeps that
    // fraction of it (see the corrector below).
    let rp = &mut work.rp;
    op_a_into(red, x, rp);
    rp.truncate(b.len());
    for (r, b) in rp.iter_mut().zip(b) {
        *r = *b - *r;
    }
    let newton = Newton {
        red,
        b,
        rp: &work.rp,
        x,
        w: &work.w,
        rd: &work.rd,
        xrdw: &work.xrdw,
        llt: &work.llt,
        mmat,
        regularised,
    };
    let (tmp, scratch) = (&mut work.tmp, &mut work.scratch);
    newton.direction(T::ZERO, T::ZERO, None, tmp, scratch, &mut work.pred);
    let (dxa, dza) = (&work.pred.dx, &work.pred.dz);
    let ap = max_step(x, &work.lx, dxa, 1.0, &mut work.sx);
    let ad = max_step(z, &work.lz, dza, 1.0, &mut work.sz);
    let mu_aff = inner_of_steps(x, T::from_f64(ap), dxa, z, T::from_f64(ad), dza) / nn;
    let expon = 1.0f64.max(3.0 * ap.min(ad).powi(2));
    let sigma = (mu_aff / mu).hi().max(0.0).powf(expon).min(1.0);
    // The second-order term, weighted by CORRECTOR_WEIGHT.
    let corr = &mut work.corr;
    triples_into(dxa, dza, &work.w, tmp, corr);
    let weight = T::from_f64(CORRECTOR_WEIGHT);
    for b in corr.iter_mut() {
        for v in b.elems_mut() {
            *v *= weight;
        }
    }
    // The corrector removes only the fraction 1 − σ of the primal residual, the same
    // fraction as it asks of μ, so that the iterates follow the infeasible central path
    // (Kojima, Megiddo and Mizuno 1993; Potra and Sheng 1998: residuals falling at μ's
    // rate) instead of making `𝒜(X) = b` first. Where the SDPA dual has no interior point
    // near the optimum and the SDPA x diverges (SDPLIB's hinf5: |x| → 1e7), removing all of
    // it each step made the primal residual fall about 3,000× faster than μ over the end
    // game; the iterates then hug a feasible set without interior, |y| grows like μ^−1.9
    // and the steps collapse at μ ≈ 2e-7 (α = 0.04) in double-double and quad-double
    // alike. Keeping the fraction σ, |y| grows more slowly and the steps stay long
    // (α ≈ 0.7–1) below that μ. Measured 2026-12-16 (on main at 810f1be) on hinf5 at
    // tolerance 1e-7, the file and 30 renumberings of its variables: `optimal` 6 of 31
    // times without it, 23 with it in double-double alone, 28 with the quad-double phase of
    // [`run`]. The dual residual
    // is removed in full: it is at rounding level in the end game (hinf5: ‖R_d‖/μ = 1e-8 at
    // its start), and keeping σ of it as well measured 27 of 31. The predictor still aims at
    // full feasibility (it only sets σ and the second-order term).
    newton.direction(
        T::from_f64(sigma) * mu,
        T::from_f64(sigma),
        Some(corr),
        tmp,
        scratch,
        &mut work.dir,
    );
    let Direction { dx, dy, dz } = &work.dir;
    let gamma = 0.9 + 0.09 * ap.min(ad);
    let ap = (gamma * max_step(x, &work.lx, dx, 1.0 / gamma, &mut work.sx)).min(1.0);
    let ad = (gamma * max_step(z, &work.lz, dz, 1.0 / gamma, &mut work.sz)).min(1.0);
    // One step length for both sides, as on the infeasible central path: with η = σ both
    // the primal residual and μ then shrink by about 1 − α(1 − σ), so ‖R_p‖/μ stays where
    // the end game started; with separate lengths it drifts with α_p/α_d. Measured on hinf5
    // at 1e-7 (the file and 80 renumberings, at 810f1be): `optimal` 80 of 81 times, against
    // 72 of 81 with separate lengths. With the conjugate-gradient refinement of the double
    // phase (9a1f4b7), all of this end game: 201 of 201 (the file and 200 renumberings),
    // against 30 of 201 without it; every other SDPLIB problem keeps its status, and hinf8
    // becomes `optimal` at 1e-8 (the file and 30 renumberings).
    let ap = ap.min(ad);
    let ad = ap;
    if std::env::var_os("SDP_CORE_DEBUG").is_some() {
        eprintln!(
            "sdp-core: double-double step: σ = {sigma:.3e}, α_p = {ap:.3}, α_d = {ad:.3}, μ = {:.3e}; {:.2} ms Schur, {:.2} ms to the Schur factor, {:.2} ms in all",
            mu.hi(), 1e3 * t_schur.as_secs_f64(), 1e3 * t_chol.as_secs_f64(), 1e3 * t_iter.elapsed().as_secs_f64()
        );
    }
    if !(ap.is_finite() && ad.is_finite()) || ap.max(ad) < 1e-12 {
        debug("step vanished");
        return None;
    }
    axpy_in_place(xm, T::from_f64(ap), dx);
    axpy_in_place(zm, T::from_f64(ad), dz);
    for (&i, v) in keep.iter().zip(dy) {
        y[i] += T::from_f64(ad) * *v;
    }
    Some(())
}

/// The weight of the end game's second-order term `ΔXa ΔZa W` in the corrector (Mehrotra's
/// is 1). Near the optimum of the hinf problems the steps alternate between long (α ≈ 0.85)
/// and short, dual-limited ones (α ≈ 0.34) that raise μ (hinf1: 22 double-double
/// iterations, μ halving every two); a heavier second-order term keeps the iterates nearer
/// the central path. Measured 2026-12-20 (AMD EPYC Zen 5, 2-core KVM) on hinf1–8, qap6 and
/// control3, each the file and 12 renumberings of its constraints (`optimal` of 13, mean
/// double-double iterations), weight 1 → 1.5: hinf1 13 → 13, 23.7 → 20.1; hinf2 13, 24.5 →
/// 21.8; hinf3 13, 26.0 → 22.3; hinf4 13, 15.0 → 12.2; hinf5 0 → 0 (`reduced_accuracy`),
/// 45.2 → 41.7; hinf6 13, 25.6 → 23.0; hinf7 0 → 1, 32.8 → 31.6; hinf8 11 → 13, 35.5 →
/// 30.2; qap6 13, 25.0 → 23.5; control3 13, 3.0 → 3.0. Weights 1.4, 1.6 and 2 measured
/// too: 1.4 and 1.6 alike, 2 fewer iterations on hinf1–6 but hinf8 10 of 13; 0 (no
/// second-order term) stalls on every hinf problem. In the double phase a heavier term
/// gained nothing overall (1.2 and 1.5 on the 28 files: 670 and 667 iterations against
/// 672, with control5's end game 2 → 3–4 iterations), so it stays 1 there.
const CORRECTOR_WEIGHT: f64 = 1.5;

/// What the two Newton directions of an [`iterate`] share (functions rather than closures,
/// so that they are inlined into the FMA-enabled end game, see [`with_fma`]).
struct Newton<'a, T> {
    red: &'a StdForm,
    b: &'a [T],
    rp: &'a [T],
    x: &'a [DBlock<T>],
    w: &'a [DBlock<T>],
    rd: &'a [DBlock<T>],
    xrdw: &'a [DBlock<T>],
    llt: &'a dd::Llt<T>,
    mmat: &'a dd::Sq<T>,
    /// Whether `llt` is the factor of a regularised `M` (then refined against `M`).
    regularised: bool,
}

impl<T: Real> Newton<'_, T> {
    /// `v ← M⁻¹ rhs` by the factor, refined against `M` itself where the factor is a
    /// regularised `M`'s (`r` the residual's buffer).
    ///
    /// Only then: refinement in the factor's own precision does not lower the residual of a
    /// backward-stable Cholesky solve, whose `‖rhs − M v‖` is already at the rounding level
    /// of computing it. Measured 2026-12-22 (AMD EPYC Zen 3, 2-core KVM): over qap6's and
    /// hinf2's end games the residual after a refinement step was 0.3–2 times the one
    /// before (qap6: 6.5e-22, 3.1e-22, 4.4e-22 of `‖rhs‖`, then the loop's "halved" test
    /// stopped it), 2.3 residuals and 1.3 solves more per direction. Without it, over each
    /// file and 40 renumberings of its constraints (`optimal` of 41, mean iterations with
    /// those in the end game): at 1e-8 hinf1 41 → 41, 39.8 → 39.8; hinf3 41 → 41, 39.2 →
    /// 39.3; hinf5 0 → 0, 42.5 → 42.7; hinf7 5 → 3, 46.5 → 47.1; hinf8 35 → 35, 44.5 →
    /// 44.7; at 1e-7 hinf5 38 → 39, hinf7 41 → 41, hinf8 41 → 41; over 12 renumberings
    /// hinf2, hinf4, hinf6, qap5, qap6, control3 and control4 with the same statuses and mean
    /// iterations (qap6 37.4 → 37.5). Mean solve time over those orderings: hinf1 2.27 →
    /// 2.15 ms, hinf3 2.85 → 2.71 ms, qap6 152 → 146 ms.
    #[inline(always)]
    fn solve_into(&self, rhs: &[T], v: &mut Vec<T>, r: &mut Vec<T>) {
        let (llt, mmat) = (self.llt, self.mmat);
        v.clear();
        v.extend_from_slice(rhs);
        dd::llt_solve_in_place(llt, v);
        if !self.regularised {
            return;
        }
        // Refinement on the Schur system, which undoes the regularisation.
        let norm = rhs.iter().map(|v| v.hi().abs()).fold(0.0, f64::max);
        let mut last = f64::INFINITY;
        for _ in 0..4 {
            // r = rhs − M v, by columns of the symmetric M.
            r.clear();
            for (i, ri) in rhs.iter().enumerate() {
                r.push(*ri - T::dot(T::ZERO, mmat.col_as_slice(i), v));
            }
            let rn = r.iter().map(|v| v.hi().abs()).fold(0.0, f64::max);
            if !(rn > 1e-30 * norm && rn < 0.5 * last) {
                break;
            }
            last = rn;
            dd::llt_solve_in_place(llt, r);
            for (a, b) in v.iter_mut().zip(r.iter()) {
                *a += *b;
            }
        }
    }

    /// `out ←` the direction `(ΔX, Δy, ΔZ)` for the target `σμ`, keeping the fraction `eta`
    /// of the primal residual, with the second-order term `corr` if any.
    #[inline(always)]
    fn direction(
        &self,
        sigma_mu: T,
        eta: T,
        corr: Option<&DBlocks<T>>,
        tmp: &mut Vec<T>,
        scratch: &mut DirectionScratch<T>,
        out: &mut Direction<T>,
    ) {
        let (red, b, rp, x, w, rd, xrdw) = (
            self.red, self.b, self.rp, self.x, self.w, self.rd, self.xrdw,
        );
        // H = σμ W − X R_d W − corr and the base σμ W − X − corr of ΔX, in one pass (the
        // operations of `axpy(scale(W, σμ), −1, ·)` and `axpy(·, −1, corr)`).
        let m1 = -T::ONE;
        let DirectionScratch {
            h,
            ah,
            rhs,
            atdy,
            xdzw,
            r,
        } = scratch;
        // `base` is ΔX's buffer.
        let Direction { dx, dy, dz } = out;
        shape_like(h, w);
        shape_like(dx, w);
        for (blk, (hb, bb)) in h.iter_mut().zip(dx.iter_mut()).enumerate() {
            let (we, xr, xe) = (w[blk].elems(), xrdw[blk].elems(), x[blk].elems());
            let cr = corr.map(|c| c[blk].elems());
            for (k, (hv, bv)) in hb.elems_mut().iter_mut().zip(bb.elems_mut()).enumerate() {
                let sw = sigma_mu * we[k];
                *hv = sw + m1 * xr[k];
                *bv = sw + m1 * xe[k];
                if let Some(cr) = cr {
                    *hv += m1 * cr[k];
                    *bv += m1 * cr[k];
                }
            }
        }
        op_a_into(red, h, ah);
        // 𝒜(ΔX) = (1 − η)(b − 𝒜(X)).
        rhs.clear();
        for ((b, a), r) in b.iter().zip(ah.iter()).zip(rp) {
            rhs.push(*b - eta * *r - *a);
        }
        self.solve_into(rhs, dy, r);
        op_at_into(red, dy, atdy);
        axpy_into(rd, m1, atdy, dz);
        triples_into(x, dz, w, tmp, xdzw);
        // ΔX = sym(base − X ΔZ W), in place.
        for (d, t) in dx.iter_mut().zip(xdzw.iter()) {
            for (p, q) in d.elems_mut().iter_mut().zip(t.elems()) {
                *p += m1 * *q;
            }
        }
        sym_in_place(dx);
    }
}

/// Why the end game stopped, printed when `SDP_CORE_DEBUG` is set.
fn debug(what: &str) {
    if std::env::var_os("SDP_CORE_DEBUG").is_some() {
        eprintln!("sdp-core: double-double end game stops: {what}");
    }
}

/// Flush-to-zero and denormals-are-zero for this thread while the end game runs (restored
/// on drop): double-double low parts reach the subnormal range and every `fma` on them
/// takes a microcode assist (measured 1.6× on control5's Schur complement).
struct FlushDenormals {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

impl FlushDenormals {
    #[allow(deprecated)]
    fn new() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: reading and setting MXCSR only changes how this thread rounds
            // subnormal results; the previous value is restored in `drop`.
            let saved = unsafe { core::arch::x86_64::_mm_getcsr() };
            unsafe { core::arch::x86_64::_mm_setcsr(saved | 0x8040) };
            FlushDenormals { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        FlushDenormals {}
    }
}

impl Drop for FlushDenormals {
    #[allow(deprecated)]
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: restores the value read in `new`.
        unsafe {
            core::arch::x86_64::_mm_setcsr(self.saved)
        };
    }
}

/// The inner loops of the end game (`y ← y + a x`, dot products, the Schur gathers), written
/// out so that the error-free product `fma(a, x, −a·x)` is an inline `vfmadd` where the CPU
/// has FMA, four lanes at a time with AVX2 (both checked at run time), instead of a call per
/// operation. `axpy` runs eight lanes at a time where the CPU has AVX-512F (stable intrinsics
/// since Rust 1.89, hence the workspace's `rust-version`): elementwise, so the same result
/// to the last bit. Measured 2026-12-20 (AMD EPYC Zen 5, 2-core KVM), best of 5 side by
/// side, `scripts/compare_answers.py`: qap6 88.5 → 73.7 ms, control5 242.9 → 208.4 ms,
/// control3 and control4 0.99 of the time, hinf1 and hinf5 unchanged (blocks of order 5 and
/// 6), and all 28 answers identical. The dot product stays in four lanes: eight would sum in
/// another order.
mod kernel {
    use super::D;

    /// The double-double `hi + lo` (already normalised).
    #[inline(always)]
    fn qd_pair(hi: f64, lo: f64) -> D {
        let mut v = D::from_f64(hi);
        v.1 = lo;
        v
    }

    /// `y + (p + e)` for a product `p` and its error terms `e`: an error-free sum of the high
    /// parts, the low parts, then one renormalisation.
    #[inline(always)]
    fn add_product(y: D, p: f64, e: f64) -> D {
        let s = y.0 + p;
        let bb = s - y.0;
        let t = (y.0 - (s - bb)) + (p - bb);
        let t = t + y.1 + e;
        let h = s + t;
        qd_pair(h, t - (h - s))
    }

    /// `y + a·x` in double-double: the error-free product of the high parts by `fma` and the
    /// cross terms, added by [`add_product`].
    #[inline(always)]
    fn madd(y: D, a: D, x: D) -> D {
        let p = a.0 * x.0;
        let e = a.0.mul_add(x.0, -p);
        add_product(y, p, a.0.mul_add(x.1, a.1.mul_add(x.0, e)))
    }

    /// `y + v·x` for an `f64` coefficient `v`.
    #[inline(always)]
    fn madd_f64(y: D, v: f64, x: D) -> D {
        let p = v * x.0;
        let e = v.mul_add(x.0, -p);
        add_product(y, p, v.mul_add(x.1, e))
    }

    #[inline(always)]
    fn axpy_body(y: &mut [D], a: D, x: &[D]) {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi = madd(*yi, a, *xi);
        }
    }

    #[inline(always)]
    fn dot_body(s: D, a: &[D], b: &[D]) -> D {
        let mut acc = s;
        for (ai, bi) in a.iter().zip(b) {
            acc = madd(acc, *ai, *bi);
        }
        acc
    }

    /// Four independent accumulators (entry `k` goes to `k mod 4`), added at the end: one
    /// accumulator made every multiply-add wait for the previous one (a latency chain that
    /// made this loop most of control5's end game).
    #[inline(always)]
    fn gather_body<const SYMMETRISED: bool>(upper: &[(usize, usize, f64)], g: &[D], n: usize) -> D {
        let mut acc = [D::ZERO; 4];
        let mut chunks = upper.chunks_exact(4);
        for c in &mut chunks {
            for (l, &e) in c.iter().enumerate() {
                acc[l] = gather_add::<SYMMETRISED>(acc[l], e, g, n);
            }
        }
        for (l, &e) in chunks.remainder().iter().enumerate() {
            acc[l] = gather_add::<SYMMETRISED>(acc[l], e, g, n);
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }

    /// One entry `(a, b, v)` of [`gather_body`]: a function, not a closure, because a
    /// closure was not inlined into [`gather_fma`] and, compiled without FMA, called the
    /// `fma` library function (measured 2026-12-17 with perf on qap6: `__fma_fma3` called
    /// from `gather_body::{{closure}}`).
    #[inline(always)]
    fn gather_add<const SYMMETRISED: bool>(
        acc: D,
        (a, b, v): (usize, usize, f64),
        g: &[D],
        n: usize,
    ) -> D {
        let acc = madd_f64(acc, v, g[b * n + a]);
        if !SYMMETRISED && a != b {
            madd_f64(acc, v, g[a * n + b])
        } else {
            acc
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "fma")]
    fn axpy_fma(y: &mut [D], a: D, x: &[D]) {
        axpy_body(y, a, x)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "fma")]
    fn dot_fma(s: D, a: &[D], b: &[D]) -> D {
        dot_body(s, a, b)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "fma")]
    fn gather_fma<const SYMMETRISED: bool>(upper: &[(usize, usize, f64)], g: &[D], n: usize) -> D {
        gather_body::<SYMMETRISED>(upper, g, n)
    }

    /// Four lanes of [`madd`] on deinterleaved high and low parts (AVX2).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn madd4(
        yh: std::arch::x86_64::__m256d,
        yl: std::arch::x86_64::__m256d,
        ah: std::arch::x86_64::__m256d,
        al: std::arch::x86_64::__m256d,
        xh: std::arch::x86_64::__m256d,
        xl: std::arch::x86_64::__m256d,
    ) -> (std::arch::x86_64::__m256d, std::arch::x86_64::__m256d) {
        use std::arch::x86_64::*;
        // The operations of `madd`, in the same order (so lanes and scalars agree bit for bit).
        let p = _mm256_mul_pd(ah, xh);
        let e = _mm256_fmsub_pd(ah, xh, p);
        let e = _mm256_fmadd_pd(ah, xl, _mm256_fmadd_pd(al, xh, e));
        let s = _mm256_add_pd(yh, p);
        let bb = _mm256_sub_pd(s, yh);
        let t = _mm256_add_pd(
            _mm256_sub_pd(yh, _mm256_sub_pd(s, bb)),
            _mm256_sub_pd(p, bb),
        );
        let t = _mm256_add_pd(_mm256_add_pd(t, yl), e);
        let h = _mm256_add_pd(s, t);
        (h, _mm256_sub_pd(t, _mm256_sub_pd(h, s)))
    }

    /// [`axpy_body`] four elements at a time: two loads of `[h₀ l₀ h₁ l₁]`, `[h₂ l₂ h₃ l₃]`
    /// deinterleave into high and low lanes (`unpacklo`/`unpackhi`) and back. (The tests'
    /// entry point: the solver inlines [`axpy4`] itself.)
    #[cfg(all(test, target_arch = "x86_64"))]
    #[target_feature(enable = "avx2,fma")]
    fn axpy_avx2(y: &mut [D], a: D, x: &[D]) {
        // SAFETY: the target features of this function are those `axpy4` needs.
        unsafe { axpy4(y, a, x) }
    }

    /// The four-lane double-double `axpy` (the body of the tests' `axpy_avx2`),
    /// `#[inline(always)]` without target features of its own so that it is compiled
    /// inside its caller: in the end game ([`super::with_fma`]) the
    /// dispatch of [`axpy`] and this loop are then inline, where they were two calls. On
    /// hinf1 (columns of order 4–6) the 25,659 calls of a solve cost about 99 instructions
    /// each, 28 of them in the dispatcher (callgrind, 2026-12-21, AMD EPYC Zen 3, 2-core
    /// KVM). (`#[inline]` on the target-feature function instead is a hint LLVM declined.)
    ///
    /// # Safety
    ///
    /// The CPU must have AVX2 and FMA. Call it from code compiled with those features (else
    /// every intrinsic is a call of its own; the results are the same).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn axpy4(y: &mut [D], a: D, x: &[D]) {
        use std::arch::x86_64::*;
        let n = y.len().min(x.len());
        let full = n / 4 * 4;
        // SAFETY: `D` is `#[repr(C)]` (hi, lo) of `f64`, so `k` elements are `2k` contiguous
        // `f64`; every access is below `2·full ≤ 2n` of either slice. The CPU has AVX2 and
        // FMA (the caller's contract).
        unsafe {
            let (ah, al) = (_mm256_set1_pd(a.0), _mm256_set1_pd(a.1));
            let yp = y.as_mut_ptr() as *mut f64;
            let xp = x.as_ptr() as *const f64;
            for o in (0..2 * full).step_by(8) {
                let y0 = _mm256_loadu_pd(yp.add(o));
                let y1 = _mm256_loadu_pd(yp.add(o + 4));
                let x0 = _mm256_loadu_pd(xp.add(o));
                let x1 = _mm256_loadu_pd(xp.add(o + 4));
                let (h, l) = madd4(
                    _mm256_unpacklo_pd(y0, y1),
                    _mm256_unpackhi_pd(y0, y1),
                    ah,
                    al,
                    _mm256_unpacklo_pd(x0, x1),
                    _mm256_unpackhi_pd(x0, x1),
                );
                _mm256_storeu_pd(yp.add(o), _mm256_unpacklo_pd(h, l));
                _mm256_storeu_pd(yp.add(o + 4), _mm256_unpackhi_pd(h, l));
            }
        }
        axpy_body(&mut y[full..n], a, &x[full..n]);
    }

    /// Eight lanes of [`madd`] on deinterleaved high and low parts (AVX-512F), the
    /// operations of [`madd4`] in the same order.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn madd8(
        yh: std::arch::x86_64::__m512d,
        yl: std::arch::x86_64::__m512d,
        ah: std::arch::x86_64::__m512d,
        al: std::arch::x86_64::__m512d,
        xh: std::arch::x86_64::__m512d,
        xl: std::arch::x86_64::__m512d,
    ) -> (std::arch::x86_64::__m512d, std::arch::x86_64::__m512d) {
        use std::arch::x86_64::*;
        let p = _mm512_mul_pd(ah, xh);
        let e = _mm512_fmsub_pd(ah, xh, p);
        let e = _mm512_fmadd_pd(ah, xl, _mm512_fmadd_pd(al, xh, e));
        let s = _mm512_add_pd(yh, p);
        let bb = _mm512_sub_pd(s, yh);
        let t = _mm512_add_pd(
            _mm512_sub_pd(yh, _mm512_sub_pd(s, bb)),
            _mm512_sub_pd(p, bb),
        );
        let t = _mm512_add_pd(_mm512_add_pd(t, yl), e);
        let h = _mm512_add_pd(s, t);
        (h, _mm512_sub_pd(t, _mm512_sub_pd(h, s)))
    }

    /// [`axpy4`] eight elements at a time (AVX-512F), the rest by [`axpy4`]. An
    /// `axpy` is elementwise, so every element gets the same operations as there and the
    /// result is the same to the last bit. `unpacklo`/`unpackhi` work within 128-bit lanes:
    /// the high parts come out in the order 0 4 1 5 2 6 3 7, the same for `y` and `x`, and
    /// the inverse unpacks restore it.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    fn axpy_avx512(y: &mut [D], a: D, x: &[D]) {
        use std::arch::x86_64::*;
        let n = y.len().min(x.len());
        let full = n / 8 * 8;
        // SAFETY: as in `axpy_avx2`: every access is below `2·full ≤ 2n` of either slice.
        unsafe {
            let (ah, al) = (_mm512_set1_pd(a.0), _mm512_set1_pd(a.1));
            let yp = y.as_mut_ptr() as *mut f64;
            let xp = x.as_ptr() as *const f64;
            for o in (0..2 * full).step_by(16) {
                let y0 = _mm512_loadu_pd(yp.add(o));
                let y1 = _mm512_loadu_pd(yp.add(o + 8));
                let x0 = _mm512_loadu_pd(xp.add(o));
                let x1 = _mm512_loadu_pd(xp.add(o + 8));
                let (h, l) = madd8(
                    _mm512_unpacklo_pd(y0, y1),
                    _mm512_unpackhi_pd(y0, y1),
                    ah,
                    al,
                    _mm512_unpacklo_pd(x0, x1),
                    _mm512_unpackhi_pd(x0, x1),
                );
                _mm512_storeu_pd(yp.add(o), _mm512_unpacklo_pd(h, l));
                _mm512_storeu_pd(yp.add(o + 8), _mm512_unpackhi_pd(h, l));
            }
        }
        // SAFETY: this function's target features include AVX2 and FMA.
        unsafe { axpy4(&mut y[full..n], a, &x[full..n]) };
    }

    /// Whether the CPU has AVX-512F (with AVX2 and FMA, [`has_avx2`]).
    #[cfg(test)]
    #[inline(always)]
    fn has_avx512() -> bool {
        level() >= AVX512
    }

    /// [`dot_body`] in four lanes (each lane sums every fourth product), the lanes then
    /// added in order. (The tests' entry point: the solver inlines [`dot4`] itself.)
    #[cfg(all(test, target_arch = "x86_64"))]
    #[target_feature(enable = "avx2,fma")]
    fn dot_avx2(s: D, a: &[D], b: &[D]) -> D {
        // SAFETY: the target features of this function are those `dot4` needs.
        unsafe { dot4(s, a, b) }
    }

    /// The four-lane double-double `dot` (the body of the tests' `dot_avx2`), inlined into
    /// its caller as [`axpy4`] is (hinf1: 3,356 calls a solve at about 180 instructions
    /// each, callgrind, 2026-12-21, AMD EPYC Zen 3, 2-core KVM).
    ///
    /// # Safety
    ///
    /// As for [`axpy4`]: the CPU must have AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn dot4(s: D, a: &[D], b: &[D]) -> D {
        use std::arch::x86_64::*;
        let n = a.len().min(b.len());
        let full = n / 4 * 4;
        let mut lanes = [D::ZERO; 4];
        // SAFETY: as in `axpy4`; `lanes` holds exactly 8 `f64`.
        unsafe {
            let (mut h, mut l) = (_mm256_setzero_pd(), _mm256_setzero_pd());
            let ap = a.as_ptr() as *const f64;
            let bp = b.as_ptr() as *const f64;
            for o in (0..2 * full).step_by(8) {
                let a0 = _mm256_loadu_pd(ap.add(o));
                let a1 = _mm256_loadu_pd(ap.add(o + 4));
                let b0 = _mm256_loadu_pd(bp.add(o));
                let b1 = _mm256_loadu_pd(bp.add(o + 4));
                (h, l) = madd4(
                    h,
                    l,
                    _mm256_unpacklo_pd(a0, a1),
                    _mm256_unpackhi_pd(a0, a1),
                    _mm256_unpacklo_pd(b0, b1),
                    _mm256_unpackhi_pd(b0, b1),
                );
            }
            let lp = lanes.as_mut_ptr() as *mut f64;
            _mm256_storeu_pd(lp, _mm256_unpacklo_pd(h, l));
            _mm256_storeu_pd(lp.add(4), _mm256_unpackhi_pd(h, l));
        }
        let mut acc = s;
        for v in lanes {
            acc += v;
        }
        dot_body(acc, &a[full..n], &b[full..n])
    }

    /// [`level`]: FMA only.
    const FMA: u8 = 2;
    /// [`level`]: AVX2 and FMA.
    const AVX2: u8 = 3;
    /// [`level`]: AVX-512F, AVX2 and FMA.
    const AVX512: u8 = 4;

    /// The [`level`] once detected (0 before).
    static LEVEL: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

    /// What the CPU has of the kernels' target features: 1 none, then [`FMA`], [`AVX2`],
    /// [`AVX512`], each including the previous ones. One load and a comparison where each
    /// `is_x86_feature_detected!` is a load, a test for "not yet detected" and a bit test:
    /// the kernels are inlined into the end game (see [`axpy4`]), which checks at every
    /// call, three features for an `axpy` (hinf1: about 30,000 kernel calls a solve, and
    /// the tests 325,000 of the end game's 9.4 M instructions, callgrind, 2026-12-21, AMD
    /// EPYC Zen 3, 2-core KVM).
    #[inline(always)]
    fn level() -> u8 {
        let v = LEVEL.load(std::sync::atomic::Ordering::Relaxed);
        if v != 0 {
            v
        } else {
            detect_level()
        }
    }

    /// [`level`]'s first call: the detection, stored (every thread stores the same value).
    #[cold]
    #[inline(never)]
    fn detect_level() -> u8 {
        #[cfg(target_arch = "x86_64")]
        let v = {
            use std::arch::is_x86_feature_detected;
            if !is_x86_feature_detected!("fma") {
                1
            } else if !is_x86_feature_detected!("avx2") {
                FMA
            } else if !is_x86_feature_detected!("avx512f") {
                AVX2
            } else {
                AVX512
            }
        };
        #[cfg(not(target_arch = "x86_64"))]
        let v = 1;
        LEVEL.store(v, std::sync::atomic::Ordering::Relaxed);
        v
    }

    /// Whether the CPU has AVX2 and FMA.
    #[inline(always)]
    pub fn has_avx2() -> bool {
        level() >= AVX2
    }

    /// Whether the CPU has FMA (`fma` is otherwise a library call per operation).
    #[inline(always)]
    fn has_fma() -> bool {
        level() >= FMA
    }

    /// `y ← y + a x` in double-double. Inlined, with the four-lane loop ([`axpy4`]), into
    /// the end game; slices of eight elements or more call the eight-lane [`axpy_avx512`]
    /// where the CPU has AVX-512F.
    #[inline(always)]
    pub fn axpy(y: &mut [D], a: D, x: &[D]) {
        #[cfg(target_arch = "x86_64")]
        let level = level();
        #[cfg(target_arch = "x86_64")]
        if level >= AVX2 {
            if y.len() >= 8 && level >= AVX512 {
                // SAFETY: the CPU has AVX-512F, AVX2 and FMA (checked just above).
                unsafe { axpy_avx512(y, a, x) };
                return;
            }
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            unsafe { axpy4(y, a, x) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if level >= FMA {
            // SAFETY: the CPU has FMA (checked just above).
            unsafe { axpy_fma(y, a, x) };
            return;
        }
        axpy_body(y, a, x)
    }

    /// Random double-double numbers for the kernel tests: the `k`-th has a magnitude of
    /// 1e-4 to 1e4 (by `k mod 9`) and a low part of up to 1e-16 of it, normalised.
    #[cfg(test)]
    fn test_draw() -> impl FnMut(usize) -> D {
        let mut next = crate::testing::uniform();
        move |k: usize| {
            let h = next() * 10f64.powi((k % 9) as i32 - 4);
            let l = h * next() * 1e-16;
            let s = h + l;
            qd_pair(s, l - (s - h))
        }
    }

    /// The AVX-512 and AVX2 `axpy` give the scalar loop's result bit for bit, on every
    /// length from 0 to 40 (full vectors and every tail), with cancellation and zeros.
    #[cfg(test)]
    #[test]
    fn vector_axpys_are_the_scalar_one_to_the_last_bit() {
        let mut draw = test_draw();
        let bits = |v: &[D]| -> Vec<(u64, u64)> {
            v.iter().map(|d| (d.0.to_bits(), d.1.to_bits())).collect()
        };
        for n in 0..=40 {
            let x: Vec<D> = (0..n).map(&mut draw).collect();
            let mut y0: Vec<D> = (0..n).map(&mut draw).collect();
            // Some entries that cancel against `a x` exactly, some zeros.
            let a = draw(n);
            for (k, (yk, xk)) in y0.iter_mut().zip(&x).enumerate() {
                if k % 5 == 1 {
                    *yk = -(a * *xk);
                } else if k % 7 == 3 {
                    *yk = D::ZERO;
                }
            }
            let mut want = y0.clone();
            axpy_body(&mut want, a, &x);
            let mut got = y0.clone();
            axpy(&mut got, a, &x);
            assert_eq!(bits(&got), bits(&want), "dispatch, n = {n}");
            #[cfg(target_arch = "x86_64")]
            {
                if has_avx2() {
                    let mut got = y0.clone();
                    // SAFETY: the CPU has AVX2 and FMA (checked just above).
                    unsafe { axpy_avx2(&mut got, a, &x) };
                    assert_eq!(bits(&got), bits(&want), "AVX2, n = {n}");
                }
                if has_avx512() {
                    let mut got = y0.clone();
                    // SAFETY: the CPU has AVX-512F, AVX2 and FMA (checked just above).
                    unsafe { axpy_avx512(&mut got, a, &x) };
                    assert_eq!(bits(&got), bits(&want), "AVX-512, n = {n}");
                }
            }
        }
    }

    /// The dispatched `dot` (inlined here into code without target features) and the AVX2
    /// one give the four-lane order of [`dot4`] bit for bit, written out with scalar
    /// [`madd`]s: lane `k mod 4` sums the products `k`, the lanes are added to `s` in
    /// order, then the tail. Every length from 0 to 40, with cancellation and zeros.
    #[cfg(test)]
    #[test]
    fn vector_dots_are_the_four_lane_order_to_the_last_bit() {
        let mut draw = test_draw();
        let bits = |d: D| (d.0.to_bits(), d.1.to_bits());
        for n in 0..=40 {
            let a: Vec<D> = (0..n).map(&mut draw).collect();
            let mut b: Vec<D> = (0..n).map(&mut draw).collect();
            for (k, bk) in b.iter_mut().enumerate() {
                if k % 7 == 3 {
                    *bk = D::ZERO;
                } else if k % 5 == 1 {
                    *bk = -*bk;
                }
            }
            let s = draw(n + 1);
            let full = n / 4 * 4;
            let mut lanes = [D::ZERO; 4];
            for k in 0..full {
                lanes[k % 4] = madd(lanes[k % 4], a[k], b[k]);
            }
            let mut want = s;
            for v in lanes {
                want += v;
            }
            let want = dot_body(want, &a[full..], &b[full..]);
            #[cfg(target_arch = "x86_64")]
            if has_avx2() {
                assert_eq!(bits(dot(s, &a, &b)), bits(want), "dispatch, n = {n}");
                // SAFETY: the CPU has AVX2 and FMA (checked just above).
                let got = unsafe { dot_avx2(s, &a, &b) };
                assert_eq!(bits(got), bits(want), "AVX2, n = {n}");
            }
            let _ = want;
        }
    }

    /// `s + Σ aᵢ bᵢ` in double-double (pass `−a` for `s − Σ aᵢ bᵢ`); inlined, with
    /// [`dot4`], into the end game.
    #[inline(always)]
    pub fn dot(s: D, a: &[D], b: &[D]) -> D {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { dot4(s, a, b) };
        }
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            // SAFETY: the CPU has FMA (checked just above).
            return unsafe { dot_fma(s, a, b) };
        }
        dot_body(s, a, b)
    }

    /// [`super::Real::gather`] in double-double (four accumulators, [`gather_body`]).
    /// Inlined: where the CPU has AVX2 and FMA the end game runs in code compiled with them
    /// ([`super::with_fma`]), and [`gather_body`] is compiled there (hinf1: 2,412 calls of
    /// `gather_fma` a solve at about 200 instructions each, callgrind, 2026-12-21, AMD EPYC
    /// Zen 3, 2-core KVM); elsewhere by [`gather_fma`] where the CPU has FMA.
    #[inline(always)]
    pub fn gather<const SYMMETRISED: bool>(upper: &[(usize, usize, f64)], g: &[D], n: usize) -> D {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            return gather_body::<SYMMETRISED>(upper, g, n);
        }
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            // SAFETY: the CPU has FMA (checked just above).
            return unsafe { gather_fma::<SYMMETRISED>(upper, g, n) };
        }
        gather_body::<SYMMETRISED>(upper, g, n)
    }

    /// Four double-doubles at `p + 2 o` (`o` a `D` offset) as high and low lanes (in the
    /// order 0, 2, 1, 3: `unpacklo` and `unpackhi` work within 128-bit halves), as [`axpy4`]
    /// splits them; [`store4`] undoes it.
    ///
    /// # Safety
    ///
    /// Four `D` at `o`; AVX2 (inlined into code compiled with it, as [`axpy4`]).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn load4(
        p: *const f64,
        o: usize,
    ) -> (std::arch::x86_64::__m256d, std::arch::x86_64::__m256d) {
        use std::arch::x86_64::*;
        // SAFETY: the caller's contract.
        unsafe {
            let (x, y) = (
                _mm256_loadu_pd(p.add(2 * o)),
                _mm256_loadu_pd(p.add(2 * o + 4)),
            );
            (_mm256_unpacklo_pd(x, y), _mm256_unpackhi_pd(x, y))
        }
    }

    /// The inverse of [`load4`]: high and low lanes stored as four double-doubles.
    ///
    /// # Safety
    ///
    /// As for [`load4`].
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn store4(
        p: *mut f64,
        o: usize,
        (h, l): (std::arch::x86_64::__m256d, std::arch::x86_64::__m256d),
    ) {
        use std::arch::x86_64::*;
        // SAFETY: the caller's contract.
        unsafe {
            _mm256_storeu_pd(p.add(2 * o), _mm256_unpacklo_pd(h, l));
            _mm256_storeu_pd(p.add(2 * o + 4), _mm256_unpackhi_pd(h, l));
        }
    }

    /// `v` in every lane, high and low parts.
    ///
    /// # Safety
    ///
    /// As for [`load4`].
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn splat(v: D) -> (std::arch::x86_64::__m256d, std::arch::x86_64::__m256d) {
        use std::arch::x86_64::*;
        // SAFETY: register operations only (AVX, the caller's contract).
        unsafe { (_mm256_set1_pd(v.0), _mm256_set1_pd(v.1)) }
    }

    /// [`super::Real::schur_g`] for double-doubles with AVX2 (`false` without, or with
    /// AVX-512, as [`cholesky_blocked`]; the caller then runs the `axpy` loop). Each group of
    /// four rows and four columns of `G` is summed in registers over all `k` and stored once,
    /// where the `axpy`s loaded and stored a column of `G` and split the loaded entries into
    /// high and low lanes for every `k`; the columns of `X` (and `X B`) are loaded once for
    /// four columns of `G`. Every entry gets the `axpy`s' operations in their order (`madd`
    /// from zero over `k`, then over `k` again for the `X B` term), so `G` is the same to the
    /// last bit; rows past the last group of four and columns past the last four are summed
    /// one entry at a time with the scalar [`madd`] (`schur_g_is_the_axpy_loop_to_the_last_bit`).
    #[inline(always)]
    pub fn schur_g_blocked(g: &mut [D], terms: super::GTerms<'_, D>) -> bool {
        #[cfg(target_arch = "x86_64")]
        if level() == AVX2 {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            unsafe { schur_g_avx2(g, terms) };
            return true;
        }
        let _ = (g, terms);
        false
    }

    /// Entry `(i, c)` of [`schur_g_blocked`]'s `G`, one `madd` at a time.
    #[inline(always)]
    fn schur_g_entry(terms: super::GTerms<'_, D>, (i, c): (usize, usize)) -> D {
        let super::GTerms {
            x,
            w,
            rows,
            t,
            xbm,
            n,
        } = terms;
        let mut acc = D::ZERO;
        for (k, &r) in rows.iter().enumerate() {
            acc = madd(acc, t[k * n + c], x[r * n + i]);
        }
        if !xbm.is_empty() {
            for (k, &r) in rows.iter().enumerate() {
                acc = madd(acc, w[c * n + r], xbm[k * n + i]);
            }
        }
        acc
    }

    /// The body of [`schur_g_blocked`].
    ///
    /// # Safety
    ///
    /// The CPU must have AVX2 and FMA; inlined into code compiled with them, as [`axpy4`].
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn schur_g_avx2(g: &mut [D], terms: super::GTerms<'_, D>) {
        use std::arch::x86_64::*;
        let super::GTerms {
            x,
            w,
            rows,
            t,
            xbm,
            n,
        } = terms;
        let nk = rows.len();
        assert!(
            g.len() == n * n && x.len() == n * n && w.len() == n * n,
            "blocks of order n"
        );
        assert!(t.len() >= nk * n, "T has |R| rows");
        assert!(xbm.is_empty() || xbm.len() >= nk * n, "X B has |R| columns");
        assert!(rows.iter().all(|&r| r < n), "rows within the block");
        let (r4, c4) = (n / 4 * 4, n / 4 * 4);
        let xp = x.as_ptr() as *const f64;
        let bp = xbm.as_ptr() as *const f64;
        let gp = g.as_mut_ptr() as *mut f64;
        // SAFETY: every offset below is an entry of `x`, `xbm` (when not empty), `t`, `w` or
        // `g` (rows `< r4 ≤ n`, columns `< c4 ≤ n`, `r < n`, `k < |R|`), checked above.
        unsafe {
            for c0 in (0..c4).step_by(4) {
                for i in (0..r4).step_by(4) {
                    let z = _mm256_setzero_pd();
                    let mut acc = [(z, z); 4];
                    for (k, &r) in rows.iter().enumerate() {
                        let (xh, xl) = load4(xp, r * n + i);
                        for (u, a) in acc.iter_mut().enumerate() {
                            let (ah, al) = splat(*t.get_unchecked(k * n + c0 + u));
                            *a = madd4(a.0, a.1, ah, al, xh, xl);
                        }
                    }
                    if !xbm.is_empty() {
                        for (k, &r) in rows.iter().enumerate() {
                            let (xh, xl) = load4(bp, k * n + i);
                            for (u, a) in acc.iter_mut().enumerate() {
                                let (ah, al) = splat(*w.get_unchecked((c0 + u) * n + r));
                                *a = madd4(a.0, a.1, ah, al, xh, xl);
                            }
                        }
                    }
                    for (u, a) in acc.iter().enumerate() {
                        store4(gp, (c0 + u) * n + i, *a);
                    }
                }
            }
        }
        // SAFETY: as above; the columns `c4..n` and rows `r4..n` are the remainders.
        unsafe {
            // Columns past the last four: four rows at a time, one column.
            for c in c4..n {
                for i in (0..r4).step_by(4) {
                    let z = _mm256_setzero_pd();
                    let mut a = (z, z);
                    for (k, &r) in rows.iter().enumerate() {
                        let (xh, xl) = load4(xp, r * n + i);
                        let (ah, al) = splat(*t.get_unchecked(k * n + c));
                        a = madd4(a.0, a.1, ah, al, xh, xl);
                    }
                    if !xbm.is_empty() {
                        for (k, &r) in rows.iter().enumerate() {
                            let (xh, xl) = load4(bp, k * n + i);
                            let (ah, al) = splat(*w.get_unchecked(c * n + r));
                            a = madd4(a.0, a.1, ah, al, xh, xl);
                        }
                    }
                    store4(gp, c * n + i, a);
                }
            }
            // Rows past the last four: four columns at a time in the lanes, the coefficients
            // `T[k, c..c + 4]` (contiguous) and `W[r, c..c + 4]` as the lanes' `a` and the
            // entry of `X` (or `X B`) broadcast as their `x`, as in `madd(acc, a, x)`.
            let tp = t.as_ptr() as *const f64;
            for i in r4..n {
                let mut out = [D::ZERO; 4];
                for c0 in (0..c4).step_by(4) {
                    let z = _mm256_setzero_pd();
                    let mut a = (z, z);
                    for (k, &r) in rows.iter().enumerate() {
                        let (ah, al) = load4(tp, k * n + c0);
                        let (xh, xl) = splat(*x.get_unchecked(r * n + i));
                        a = madd4(a.0, a.1, ah, al, xh, xl);
                    }
                    if !xbm.is_empty() {
                        for (k, &r) in rows.iter().enumerate() {
                            let wv = |u: usize| *w.get_unchecked((c0 + u) * n + r);
                            let (w0, w1, w2, w3) = (wv(0), wv(1), wv(2), wv(3));
                            // In the lane order of `load` (0, 2, 1, 3: `unpacklo` and
                            // `unpackhi` work within 128-bit halves), which the stores undo.
                            let ah = _mm256_set_pd(w3.0, w1.0, w2.0, w0.0);
                            let al = _mm256_set_pd(w3.1, w1.1, w2.1, w0.1);
                            let (xh, xl) = splat(*xbm.get_unchecked(k * n + i));
                            a = madd4(a.0, a.1, ah, al, xh, xl);
                        }
                    }
                    let op = out.as_mut_ptr() as *mut f64;
                    _mm256_storeu_pd(op, _mm256_unpacklo_pd(a.0, a.1));
                    _mm256_storeu_pd(op.add(4), _mm256_unpackhi_pd(a.0, a.1));
                    for (u, v) in out.iter().enumerate() {
                        *g.get_unchecked_mut((c0 + u) * n + i) = *v;
                    }
                }
            }
        }
        // The corner past both, one entry at a time.
        for c in c4..n {
            for i in r4..n {
                g[c * n + i] = schur_g_entry(terms, (i, c));
            }
        }
    }

    /// [`super::Real::product`] for double-doubles with AVX2 (`false` without, or with
    /// AVX-512, as [`cholesky_blocked`]): `C = A B`, each group of four rows and four
    /// columns summed in registers over `l` (`madd(·, B[l, j], A[i, l])` from zero, the terms
    /// with `B[l, j] = 0` skipped, as the `axpy`s of [`super::dd::matmul_into`] do) and
    /// stored once; columns past the last four by four rows at a time, rows past the last
    /// four one entry at a time. The same bits as the `axpy`s
    /// (`product_is_the_axpy_loop_to_the_last_bit`).
    #[inline(always)]
    pub fn product_blocked(c: &mut [D], a: &[D], b: &[D], n: usize) -> bool {
        #[cfg(target_arch = "x86_64")]
        if level() == AVX2 {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            unsafe { product_avx2(c, a, b, n) };
            return true;
        }
        let _ = (c, a, b, n);
        false
    }

    /// The body of [`product_blocked`].
    ///
    /// # Safety
    ///
    /// The CPU must have AVX2 and FMA; inlined into code compiled with them, as [`axpy4`].
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn product_avx2(c: &mut [D], a: &[D], b: &[D], n: usize) {
        use std::arch::x86_64::*;
        assert!(
            c.len() == n * n && a.len() == n * n && b.len() == n * n,
            "order n"
        );
        let r4 = n / 4 * 4;
        let ap = a.as_ptr() as *const f64;
        let cp = c.as_mut_ptr() as *mut f64;
        // SAFETY: rows `< r4 ≤ n` and columns `< n` of the `n × n` arrays (checked above);
        // AVX2 and FMA (the contract).
        unsafe {
            let z = _mm256_setzero_pd();
            let mut j0 = 0;
            while j0 + 4 <= n {
                for i in (0..r4).step_by(4) {
                    let mut acc = [(z, z); 4];
                    for l in 0..n {
                        let (xh, xl) = load4(ap, l * n + i);
                        for (u, acc) in acc.iter_mut().enumerate() {
                            let v = *b.get_unchecked((j0 + u) * n + l);
                            if v.0 != 0.0 {
                                let (vh, vl) = splat(v);
                                *acc = madd4(acc.0, acc.1, vh, vl, xh, xl);
                            }
                        }
                    }
                    for (u, &acc) in acc.iter().enumerate() {
                        store4(cp, (j0 + u) * n + i, acc);
                    }
                }
                j0 += 4;
            }
            for j in j0..n {
                for i in (0..r4).step_by(4) {
                    let mut acc = (z, z);
                    for l in 0..n {
                        let v = *b.get_unchecked(j * n + l);
                        if v.0 != 0.0 {
                            let (xh, xl) = load4(ap, l * n + i);
                            let (vh, vl) = splat(v);
                            acc = madd4(acc.0, acc.1, vh, vl, xh, xl);
                        }
                    }
                    store4(cp, j * n + i, acc);
                }
            }
        }
        for j in 0..n {
            for i in r4..n {
                let mut acc = D::ZERO;
                for l in 0..n {
                    let v = b[j * n + l];
                    if v.0 != 0.0 {
                        acc = madd(acc, v, a[l * n + i]);
                    }
                }
                c[j * n + i] = acc;
            }
        }
    }

    /// Columns [`cholesky_blocked`] updates together from each column before them.
    const COLUMN_BLOCK: usize = 4;

    /// [`super::Real::factor_lower`] for double-doubles: the left-looking Cholesky factor
    /// of [`super::dd::cholesky_into`] (`buf` the lower triangle of `A`, column-major, order
    /// `n`, zeros above the diagonal; the factor written over it; `recip` the reciprocal
    /// pivots), with high and low parts in the separate arrays `hi` and `lo` (scratch kept
    /// by the caller) and [`COLUMN_BLOCK`] columns at a time. The columns `j0..j0 + 4` take
    /// the update of each earlier column `k` in one sweep: its entries are loaded and split
    /// into high and low lanes once for the four columns, where the column-by-column loop
    /// loaded the whole earlier factor again for every column (qap6: 839 kB at m = 229,
    /// beyond this Zen 3's 512 kB L2) and split each of its entries again for every `axpy`.
    /// Entry `(i, j)` still receives `madd(·, −L[j, k], L[i, k])` for `k = 0, 1, …, j − 1` in
    /// that order, with the four-lane [`madd4`] or the scalar [`madd`] (the same bits), and
    /// a column `k` with `L[j, k] = 0` is skipped for column `j` as before: the factor is the
    /// same to the last bit (`blocked_cholesky_is_the_column_one_to_the_last_bit`).
    /// `None` where the CPU lacks AVX2 or has AVX-512 (whose eight-lane [`axpy`] the
    /// column loop then keeps, not measured against this on such a machine).
    #[inline(always)]
    pub fn cholesky_blocked(
        buf: &mut [D],
        recip: &mut Vec<D>,
        hi: &mut Vec<f64>,
        lo: &mut Vec<f64>,
        n: usize,
    ) -> Option<bool> {
        #[cfg(target_arch = "x86_64")]
        if level() == AVX2 {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return Some(unsafe { cholesky_soa(buf, recip, hi, lo, n) });
        }
        let _ = (buf, recip, hi, lo, n);
        None
    }

    /// `Y[r, j] ← madd(Y[r, j], −(a_h + a_l), Y[r, k])` for the rows `r` of `rows` (a
    /// range of whole groups of four) of column `j`, `Y` held as high parts at `hp` and low
    /// parts at `lp` with columns `s` apart ([`cholesky_soa`]).
    ///
    /// # Safety
    ///
    /// The rows lie within the arrays; AVX2 and FMA, as for [`axpy4`].
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn update_column(
        (hp, lp, s): (*mut f64, *mut f64, usize),
        j: usize,
        k: usize,
        (ah, al): (f64, f64),
        rows: std::ops::Range<usize>,
    ) {
        use std::arch::x86_64::*;
        // SAFETY: the caller's contract.
        unsafe {
            let (ah, al) = (_mm256_set1_pd(-ah), _mm256_set1_pd(-al));
            for i in rows.step_by(4) {
                let (x, y) = (k * s + i, j * s + i);
                let (yh, yl) = madd4(
                    _mm256_loadu_pd(hp.add(y)),
                    _mm256_loadu_pd(lp.add(y)),
                    ah,
                    al,
                    _mm256_loadu_pd(hp.add(x)),
                    _mm256_loadu_pd(lp.add(x)),
                );
                _mm256_storeu_pd(hp.add(y), yh);
                _mm256_storeu_pd(lp.add(y), yl);
            }
        }
    }

    /// [`update_column`] on the four columns `j0..j0 + 4` from column `k`, whose entries
    /// are loaded once for the four, with the coefficients `Y[j0 + t, k]`.
    ///
    /// # Safety
    ///
    /// As for [`update_column`].
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn update_four_columns(
        (hp, lp, s): (*mut f64, *mut f64, usize),
        j0: usize,
        k: usize,
        rows: std::ops::Range<usize>,
    ) {
        use std::arch::x86_64::*;
        // SAFETY: the caller's contract.
        unsafe {
            let c = k * s + j0;
            // (Written out: a closure is compiled on its own, without the target features.)
            let coef = [
                (_mm256_set1_pd(-*hp.add(c)), _mm256_set1_pd(-*lp.add(c))),
                (
                    _mm256_set1_pd(-*hp.add(c + 1)),
                    _mm256_set1_pd(-*lp.add(c + 1)),
                ),
                (
                    _mm256_set1_pd(-*hp.add(c + 2)),
                    _mm256_set1_pd(-*lp.add(c + 2)),
                ),
                (
                    _mm256_set1_pd(-*hp.add(c + 3)),
                    _mm256_set1_pd(-*lp.add(c + 3)),
                ),
            ];
            for i in rows.step_by(4) {
                let xh = _mm256_loadu_pd(hp.add(k * s + i));
                let xl = _mm256_loadu_pd(lp.add(k * s + i));
                for (t, &(ah, al)) in coef.iter().enumerate() {
                    let y = (j0 + t) * s + i;
                    let (yh, yl) = madd4(
                        _mm256_loadu_pd(hp.add(y)),
                        _mm256_loadu_pd(lp.add(y)),
                        ah,
                        al,
                        xh,
                        xl,
                    );
                    _mm256_storeu_pd(hp.add(y), yh);
                    _mm256_storeu_pd(lp.add(y), yl);
                }
            }
        }
    }

    /// The body of [`cholesky_blocked`]. The high and low parts are stored with columns `s`
    /// apart, `n` rounded up to a multiple of four, so that every update runs over whole
    /// groups of four rows from the first row of its block of columns: the entries above the
    /// diagonal and the rows past `n` it also writes are never read (a coefficient
    /// `L[j, k]` has `j > k`, an entry of column `j` is read from row `j` on) and the factor
    /// is copied out with zeros above its diagonal.
    ///
    /// # Safety
    ///
    /// The CPU must have AVX2 and FMA; inlined into code compiled with them (the end game,
    /// [`super::with_fma`]), as [`axpy4`] is.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn cholesky_soa(
        buf: &mut [D],
        recip: &mut Vec<D>,
        hi: &mut Vec<f64>,
        lo: &mut Vec<f64>,
        n: usize,
    ) -> bool {
        assert_eq!(buf.len(), n * n, "a square buffer");
        let s = n.div_ceil(4) * 4;
        hi.clear();
        lo.clear();
        hi.resize(s * n, 0.0);
        lo.resize(s * n, 0.0);
        for j in 0..n {
            for i in j..n {
                let v = buf[j * n + i];
                hi[j * s + i] = v.0;
                lo[j * s + i] = v.1;
            }
        }
        let (h, l) = (&mut hi[..], &mut lo[..]);
        let mut j0 = 0;
        while j0 < n {
            let j1 = (j0 + COLUMN_BLOCK).min(n);
            // Rows `j0..s` of the block's columns, in whole groups of four (`j0` is a multiple
            // of four).
            let m = (h.as_mut_ptr(), l.as_mut_ptr(), s);
            for k in 0..j0 {
                let c = k * s;
                let all = j1 - j0 == COLUMN_BLOCK && (j0..j1).all(|j| h[c + j] != 0.0);
                // SAFETY: columns `k < j1` and `j0..j1 ≤ n`, rows `j0..s`, all within the
                // `s × n` arrays; AVX2 and FMA (the contract).
                unsafe {
                    if all {
                        update_four_columns(m, j0, k, j0..s);
                    } else {
                        for j in j0..j1 {
                            if h[c + j] != 0.0 {
                                update_column(m, j, k, (h[c + j], l[c + j]), j0..s);
                            }
                        }
                    }
                }
            }
            // The block's own columns, one after the other.
            for j in j0..j1 {
                for k in j0..j {
                    let c = k * s + j;
                    if h[c] != 0.0 {
                        let a = (h[c], l[c]);
                        // SAFETY: as above.
                        unsafe { update_column(m, j, k, a, j0..s) };
                    }
                }
                let djj = qd_pair(h[j * s + j], l[j * s + j]);
                if !(djj.0 > 0.0 && djj.0.is_finite()) {
                    return false;
                }
                let ljj = djj.sqrt();
                let inv = D::ONE / ljj;
                h[j * s + j] = ljj.0;
                l[j * s + j] = ljj.1;
                for i in j + 1..n {
                    let v = qd_pair(h[j * s + i], l[j * s + i]) * inv;
                    h[j * s + i] = v.0;
                    l[j * s + i] = v.1;
                }
                recip.push(inv);
            }
            j0 = j1;
        }
        for j in 0..n {
            for i in 0..n {
                buf[j * n + i] = if i >= j {
                    qd_pair(h[j * s + i], l[j * s + i])
                } else {
                    D::ZERO
                };
            }
        }
        true
    }
}

/// The few dense kernels the end game needs, in double-double.
///
/// Hand-written because faer 0.24.4's `fx128` support stops short of them: its matrix
/// product panics for `fx128` outside faer's own test builds (`matmul_vertical`, "explicit
/// panic"), and so does its Cholesky factorisation from order 130 on, where it turns
/// blocked (both checked here). They are the textbook loops, in column order.
mod dd {
    use super::Real;
    use std::ops::{Index, IndexMut};

    /// A square matrix, column-major in one `Vec` (no faer matrix: its allocation and
    /// column padding cost more than the arithmetic at the orders of the hinf blocks).
    #[derive(Clone)]
    pub struct Sq<T> {
        n: usize,
        pub a: Vec<T>,
    }

    impl<T: Real> Sq<T> {
        /// The zero matrix of order `n`.
        #[inline(always)]
        pub fn zeros(n: usize) -> Self {
            Sq {
                n,
                a: vec![T::ZERO; n * n],
            }
        }

        /// The matrix of entries `f(i, j)`, formed column by column.
        #[inline(always)]
        pub fn from_fn(n: usize, mut f: impl FnMut(usize, usize) -> T) -> Self {
            let mut a = Vec::with_capacity(n * n);
            for j in 0..n {
                for i in 0..n {
                    a.push(f(i, j));
                }
            }
            Sq { n, a }
        }
    }

    impl<T: Copy> Sq<T> {
        /// Copies the strict lower triangle onto the upper one (`A[i, j] = A[j, i]`,
        /// `i < j`), in square tiles so that the entries read along rows stay in the cache.
        pub fn mirror_lower(&mut self) {
            const TILE: usize = 16;
            let n = self.n;
            let a = &mut self.a;
            for jb in (0..n).step_by(TILE) {
                let je = (jb + TILE).min(n);
                for ib in (0..je).step_by(TILE) {
                    for j in jb..je {
                        for i in ib..(ib + TILE).min(j) {
                            a[j * n + i] = a[i * n + j];
                        }
                    }
                }
            }
        }
    }

    impl<T> Sq<T> {
        #[inline(always)]
        pub fn nrows(&self) -> usize {
            self.n
        }

        #[inline(always)]
        pub fn ncols(&self) -> usize {
            self.n
        }

        #[inline(always)]
        pub fn col_as_slice(&self, j: usize) -> &[T] {
            &self.a[j * self.n..(j + 1) * self.n]
        }

        #[inline(always)]
        pub fn col_as_slice_mut(&mut self, j: usize) -> &mut [T] {
            &mut self.a[j * self.n..(j + 1) * self.n]
        }
    }

    impl<T> Index<(usize, usize)> for Sq<T> {
        type Output = T;
        #[inline(always)]
        fn index(&self, (i, j): (usize, usize)) -> &T {
            &self.a[j * self.n + i]
        }
    }

    impl<T> IndexMut<(usize, usize)> for Sq<T> {
        #[inline(always)]
        fn index_mut(&mut self, (i, j): (usize, usize)) -> &mut T {
            &mut self.a[j * self.n + i]
        }
    }

    /// `C ← A B` for column-major `A`, `B`, `C` of order `n` (every entry of `c` written),
    /// by the type's own kernel where it has one ([`Real::product`]), else [`matmul_into`]
    /// from zero.
    #[inline(always)]
    pub fn product_into<T: Real>(c: &mut [T], a: &[T], b: &[T], n: usize) {
        if !T::product(c, a, b, n) {
            c.fill(T::ZERO);
            matmul_into(c, a, b, n);
        }
    }

    /// `C ← C + A B` for column-major `A`, `B`, `C` of order `n`, column by column
    /// (`C[:, j] += B[l, j] A[:, l]`, the terms with `B[l, j] = 0` skipped).
    #[inline(always)]
    pub fn matmul_into<T: Real>(c: &mut [T], a: &[T], b: &[T], n: usize) {
        for j in 0..n {
            let cj = &mut c[j * n..(j + 1) * n];
            for l in 0..n {
                let blj = b[j * n + l];
                if blj.hi() != 0.0 {
                    T::axpy(cj, blj, &a[l * n..(l + 1) * n]);
                }
            }
        }
    }

    /// A lower Cholesky factor `L` and the reciprocals of its diagonal (the solves multiply:
    /// a double-double division costs several multiplications).
    pub struct Llt<T> {
        pub l: Sq<T>,
        inv: Vec<T>,
        /// Scratch of a type's own factorisation ([`Real::factor_lower`]).
        hi: Vec<f64>,
        lo: Vec<f64>,
    }

    impl<T> Llt<T> {
        /// The factor of order 0, a buffer for [`cholesky_into`] to fill.
        pub fn empty() -> Self {
            Llt {
                l: Sq {
                    n: 0,
                    a: Vec::new(),
                },
                inv: Vec::new(),
                hi: Vec::new(),
                lo: Vec::new(),
            }
        }
    }

    /// Columns per panel of [`cholesky_into`] on threads: the updates inside a panel are
    /// sequential, about `1.5 PANEL / n` of the work (a tenth at control5's n = 351), and
    /// each panel costs one wake-up of the pool. Measured 2026-12-17 (AMD EPYC, 2-core KVM,
    /// side by side, best of 7): control5's factor 8.4 → 6.0 ms, qap6's 2.5 → 1.8 ms (since
    /// the eight-lane `axpy`, only from [`PAR_MIN_ORDER`] on).
    const PANEL: usize = 16;

    /// Smallest order for which [`cholesky_into`] shares its panels' updates among the
    /// threads. Since the eight-lane `axpy` (`kernel::axpy_avx512`) the sequential factor
    /// is about three times faster than when the panels were measured, and the pool's
    /// wake-ups per panel no longer pay below this order. Measured 2026-12-20 (AMD EPYC
    /// Zen 5, 2-core KVM), mean ms per end-game factorisation over three solves, threads
    /// against sequential: qap6 (m = 229) 1.00 against 0.66–0.69, control3 (136) 0.35 against
    /// 0.21, control4 (231) 0.99 against 0.81–0.84, gpp100 in a renumbering that needs the
    /// end game (101) 0.50 against 0.11, control5 (351) 2.44 against 2.48–2.59. The factor is
    /// the same to the last bit either way.
    const PAR_MIN_ORDER: usize = 400;

    /// Smallest order factored by a type's own kernel ([`Real::factor_lower`]) when not on
    /// threads.
    pub const BLOCKED_MIN_ORDER: usize = 32;

    /// Lower Cholesky factor of a symmetric matrix (its lower triangle is read) into a new
    /// factor; `None` unless every pivot is positive and finite ([`cholesky_into`]).
    #[cfg(test)]
    pub fn cholesky_in<T: Real>(a: &Sq<T>, parallel: bool) -> Option<Llt<T>> {
        let mut f = Llt::empty();
        cholesky_into(a, parallel, &mut f).then_some(f)
    }

    /// Lower Cholesky factor of a symmetric matrix (its lower triangle is read) written into
    /// `f`, whose buffers are reused (the end game factors matrices of the same orders every
    /// iteration); `false` unless every pivot is positive and finite (`f` then holds a
    /// partial factor). Left-looking, on contiguous columns; with `parallel` on rayon's
    /// threads (where `n ≥` [`PAR_MIN_ORDER`]): left-looking
    /// by panels of [`PANEL`] columns, the update of a panel's columns by all the columns
    /// before it shared among the threads (each column its own task, [`panel_update`]), then
    /// the panel factored sequentially. Every entry `(i, j)` still receives
    /// `−L[j, k] L[i, k]` for `k = 0, 1, …, j − 1` in that order, by the same elementwise
    /// `axpy`, so the factor is the same to the last bit as the sequential one's.
    #[inline(always)]
    pub fn cholesky_into<T: Real>(a: &Sq<T>, parallel: bool, f: &mut Llt<T>) -> bool {
        let n = a.nrows();
        // The buffers as locals (put back at the end, dropped on failure): factoring through
        // `&mut f.l.a` and `&mut f.inv` cost qap6 (m = 229) 0.6 M more instructions on
        // `done[k * n..]` alone.
        let mut buf = std::mem::take(&mut f.l.a);
        let mut recip = std::mem::take(&mut f.inv);
        buf.clear();
        recip.clear();
        for j in 0..n {
            let col = a.col_as_slice(j);
            buf.extend((0..n).map(|i| if i >= j { col[i] } else { T::ZERO }));
        }
        let ok = if parallel && n >= PAR_MIN_ORDER {
            factor_columns(&mut buf, &mut recip, n, PANEL)
        } else if let Some(ok) = T::factor_lower(&mut buf, &mut recip, &mut f.hi, &mut f.lo, n) {
            ok
        } else {
            factor_columns(&mut buf, &mut recip, n, n.max(1))
        };
        if ok {
            // The entries above the diagonal were never written: `buf` is `L`.
            f.l = Sq { n, a: buf };
            f.inv = recip;
        }
        ok
    }

    /// The column loop of [`cholesky_into`] on `buf` (the lower triangle of `A`, zeros
    /// above), by panels of `panel` columns whose updates by the earlier columns are shared
    /// among rayon's threads (`panel < n`) or one panel (`panel = n`, sequential).
    #[inline(always)]
    pub(super) fn factor_columns<T: Real>(
        buf: &mut [T],
        recip: &mut Vec<T>,
        n: usize,
        panel: usize,
    ) -> bool {
        for p0 in (0..n).step_by(panel) {
            let p1 = (p0 + panel).min(n);
            if p0 > 0 {
                let (done, rest) = buf.split_at_mut(p0 * n);
                panel_update_par(done, &mut rest[..(p1 - p0) * n], p0, n);
            }
            for j in p0..p1 {
                let (done, rest) = buf.split_at_mut(j * n);
                let cj = &mut rest[j..n];
                // L[j.., j] = A[j.., j] − Σ_{k<j} L[j, k] L[j.., k] (the terms k < p0
                // already subtracted by `panel_update`).
                for k in p0..j {
                    let ck = &done[k * n..(k + 1) * n];
                    let ljk = ck[j];
                    if ljk.hi() != 0.0 {
                        T::axpy(cj, -ljk, &ck[j..n]);
                    }
                }
                let djj = cj[0];
                if !(djj.hi() > 0.0 && djj.hi().is_finite()) {
                    return false;
                }
                let ljj = djj.sqrt();
                let inv = T::ONE / ljj;
                cj[0] = ljj;
                for v in &mut cj[1..] {
                    *v *= inv;
                }
                recip.push(inv);
            }
        }
        true
    }

    /// `L[j.., j] −= Σ_{k<p0} L[j, k] L[j.., k]` on column `j` (`cj`, all `n` entries),
    /// `done` holding the factor's first `p0` columns (column-major, order `n`).
    #[inline(always)]
    fn panel_update<T: Real>(done: &[T], cj: &mut [T], j: usize, p0: usize, n: usize) {
        let cj = &mut cj[j..n];
        for k in 0..p0 {
            let ck = &done[k * n..(k + 1) * n];
            let ljk = ck[j];
            if ljk.hi() != 0.0 {
                T::axpy(cj, -ljk, &ck[j..n]);
            }
        }
    }

    /// [`panel_update`] compiled with AVX2 and FMA, for rayon's workers (see
    /// [`super::schur_columns_par`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn panel_update_fma<T: Real>(done: &[T], cj: &mut [T], j: usize, p0: usize, n: usize) {
        panel_update(done, cj, j, p0, n)
    }

    /// [`panel_update`] of each of `panel`'s columns, one task each on rayon's threads (with
    /// flush-to-zero and FMA, as in [`super::schur_columns_par`]).
    fn panel_update_par<T: Real>(done: &[T], panel: &mut [T], p0: usize, n: usize) {
        use rayon::prelude::*;
        let fma = super::kernel::has_avx2();
        panel.par_chunks_mut(n).enumerate().for_each_init(
            super::FlushDenormals::new,
            |_, (c, cj)| {
                #[cfg(target_arch = "x86_64")]
                if fma {
                    // SAFETY: the CPU has AVX2 and FMA (checked above).
                    unsafe { panel_update_fma(done, cj, p0 + c, p0, n) };
                    return;
                }
                let _ = fma;
                panel_update(done, cj, p0 + c, p0, n);
            },
        );
    }

    /// Whether `A + α ΔA` is positive definite (its lower triangles read), by a left-looking
    /// `L D Lᵀ` factorisation in `work` that stops at the first pivot not positive and
    /// finite. Without square roots: column `k` is kept unscaled (`D_k L[:, k]`) and its
    /// multipliers `L[j, k]` are formed with `1 / D_k` (one Newton step on the `f64`
    /// reciprocal, about 106 bits), so a pivot costs one division of doubles where a
    /// Cholesky pivot costs a double-double square root and quotient.
    #[inline(always)]
    pub fn shifted_is_positive_definite<T: Real>(
        a: &Sq<T>,
        alpha: T,
        da: &Sq<T>,
        work: &mut Sq<T>,
        recip: &mut Vec<T>,
    ) -> bool {
        let n = a.nrows();
        for j in 0..n {
            let (aj, dj) = (a.col_as_slice(j), da.col_as_slice(j));
            let wj = work.col_as_slice_mut(j);
            for i in j..n {
                wj[i] = T::madd(aj[i], alpha, dj[i]);
            }
        }
        recip.clear();
        let buf = &mut work.a;
        for j in 0..n {
            let (done, rest) = buf.split_at_mut(j * n);
            let cj = &mut rest[j..n];
            for (k, rk) in recip.iter().enumerate() {
                let ck = &done[k * n..(k + 1) * n];
                let ljk = ck[j] * *rk;
                if ljk.hi() != 0.0 {
                    T::axpy(cj, -ljk, &ck[j..n]);
                }
            }
            let djj = cj[0];
            if !(djj.hi() > 0.0 && djj.hi().is_finite()) {
                return false;
            }
            let r = T::from_f64(1.0 / djj.hi());
            recip.push(T::madd(r, r, T::madd(T::ONE, -djj, r)));
        }
        true
    }

    /// The bits of the factor's reciprocal pivots (for the tests).
    #[cfg(test)]
    pub fn recip_bits(f: &Llt<super::D>) -> Vec<(u64, u64)> {
        f.inv
            .iter()
            .map(|d| (d.0.to_bits(), d.1.to_bits()))
            .collect()
    }

    /// `v ← L⁻¹ v` for lower-triangular `L` (column-oriented).
    #[inline(always)]
    fn forward<T: Real>(f: &Llt<T>, v: &mut [T]) {
        let (l, n) = (&f.l, f.l.nrows());
        for k in 0..n {
            let lk = l.col_as_slice(k);
            v[k] *= f.inv[k];
            let vk = v[k];
            if vk.hi() != 0.0 {
                T::axpy(&mut v[k + 1..], -vk, &lk[k + 1..n]);
            }
        }
    }

    /// `B ← L⁻¹ B` for lower-triangular `L`.
    #[inline(always)]
    pub fn solve_lower_in_place<T: Real>(f: &Llt<T>, b: &mut Sq<T>) {
        for c in 0..b.ncols() {
            forward(f, b.col_as_slice_mut(c));
        }
    }

    /// `v ← (L Lᵀ)⁻¹ v`.
    #[inline(always)]
    pub fn llt_solve_in_place<T: Real>(f: &Llt<T>, v: &mut [T]) {
        let n = f.l.nrows();
        forward(f, v);
        for i in (0..n).rev() {
            let li = f.l.col_as_slice(i);
            let s = T::dot(T::ZERO, &li[i + 1..n], &v[i + 1..]);
            v[i] = (v[i] - s) * f.inv[i];
        }
    }

    /// `inv ← (L Lᵀ)⁻¹` from the factor, column by column in place (`inv` of the factor's
    /// order).
    #[inline(always)]
    pub fn spd_inverse_into<T: Real>(l: &Llt<T>, inv: &mut Sq<T>) {
        debug_assert_eq!(inv.nrows(), l.l.nrows());
        inv.a.fill(T::ZERO);
        for c in 0..inv.nrows() {
            let col = inv.col_as_slice_mut(c);
            col[c] = T::ONE;
            llt_solve_in_place(l, col);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scaling::Scaling;
    use std::time::{Duration, Instant};

    /// A standard form with two dense blocks (orders 7 and 5) and a diagonal one (order 3),
    /// `m = 40` constraints with a few pseudo-random nonzeros each, and positive definite
    /// `X` and `W` (`B Bᵀ + I`), as `f64` blocks.
    fn fixture() -> (StdForm, Vec<BlockValue>, Vec<BlockValue>) {
        let m = 40;
        let mut text = format!("{m}\n3\n7 5 -3\n");
        text += &(0..m)
            .map(|i| format!("{}", i % 7))
            .collect::<Vec<_>>()
            .join(" ");
        text += "\n";
        let mut seed = 12345u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as usize
        };
        for k in 1..=m {
            for _ in 0..4 {
                let blk = 1 + next() % 3;
                let n = [7, 5, 3][blk - 1];
                let (i, j) = (1 + next() % n, 1 + next() % n);
                let (i, j) = if blk == 3 {
                    (i, i)
                } else {
                    (i.min(j), i.max(j))
                };
                let v = (next() % 19) as f64 / 4.0 - 2.0;
                text += &format!("{k} {blk} {i} {j} {v}\n");
            }
        }
        let problem = crate::sdpa::read_str(&text).expect("fixture parses");
        let sf = StdForm::new(&problem, &Scaling::identity(&problem));
        let spd = |n: usize, s: usize| {
            let b = Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 5 + s) % 9) as f64 / 3.0 - 1.0);
            &b * b.transpose() + Mat::<f64>::identity(n, n)
        };
        let x = vec![
            BlockValue::Dense(spd(7, 1)),
            BlockValue::Dense(spd(5, 2)),
            BlockValue::Diag(vec![1.5, 0.7, 2.0]),
        ];
        let w = vec![
            BlockValue::Dense(spd(7, 3)),
            BlockValue::Dense(spd(5, 4)),
            BlockValue::Diag(vec![0.4, 1.1, 0.9]),
        ];
        (sf, x, w)
    }

    fn bits(s: &dd::Sq<D>) -> Vec<(u64, u64)> {
        s.a.iter().map(|d| (d.0.to_bits(), d.1.to_bits())).collect()
    }

    /// `⟨Aᵢ, G⟩` from `G + Gᵀ` (one product per nonzero) agrees with the two products per
    /// nonzero to double-double rounding, on a non-symmetric `G` with diagonal and
    /// off-diagonal nonzeros; both agree with an `f64` sum of the definition.
    #[test]
    fn symmetric_gather_is_the_plain_one_to_rounding() {
        let n = 9;
        let mut next = crate::testing::uniform();
        let g: Vec<D> = (0..n * n)
            .map(|_| D::from_f64(next()) * D::from_f64(next()))
            .collect();
        let mut upper = Vec::new();
        for b in 0..n {
            for a in 0..=b {
                if (a * 7 + b * 3) % 4 != 1 {
                    upper.push((a, b, next() * 4.0 - 2.0));
                }
            }
        }
        let plain = <D as Real>::gather::<false>(&upper, &g, n);
        let mut s = g.clone();
        symmetrize_upper(&mut s, n);
        let sym = <D as Real>::gather::<true>(&upper, &s, n);
        // The reference: every product and sum in f64 pairs of the plain formula, exactly
        // what `⟨Aᵢ, G⟩` means.
        let mut want = 0.0f64;
        for &(a, b, v) in &upper {
            want += v * g[b * n + a].hi();
            if a != b {
                want += v * g[a * n + b].hi();
            }
        }
        assert!((plain.hi() - want).abs() <= 1e-13 * want.abs().max(1.0));
        let d = (sym - plain).hi().abs();
        assert!(d <= 1e-29 * plain.hi().abs().max(1.0), "{d:e}");
    }

    /// `dd::shifted_is_positive_definite` decides `A + α ΔA ≻ 0` where the smallest
    /// eigenvalue of `A` is far below `f64`'s resolution of `‖A‖`: `A = Q diag(λ) Qᵀ` with
    /// a Householder reflection `Q` and `λmin = 1e-20`, `ΔA = −I`, so the answer is
    /// `α < 1e-20` (closed form); `f64` rounding of `A` alone moves its eigenvalues by
    /// `1e-16`. Also an indefinite `A` at `α = 0`, a NaN pivot and order 0.
    #[test]
    fn shifted_definiteness_is_decided_in_double_double() {
        let n = 6;
        let v: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 * 0.37).collect();
        let vv: f64 = v.iter().map(|x| x * x).sum();
        let lam = [1e-20, 0.5, 1.0, 2.0, 3.0, 4.0];
        // Q = I − 2 v vᵀ / (vᵀv), in double-double.
        let q = |i: usize, j: usize| {
            let d = if i == j { D::ONE } else { D::ZERO };
            d - D::from_f64(2.0) * D::from_f64(v[i]) * D::from_f64(v[j]) / D::from_f64(vv)
        };
        let a = dd::Sq::from_fn(n, |i, j| {
            (0..n).fold(D::ZERO, |s, k| s + q(i, k) * D::from_f64(lam[k]) * q(j, k))
        });
        let minus_identity = dd::Sq::from_fn(n, |i, j| if i == j { -D::ONE } else { D::ZERO });
        let mut work = dd::Sq::zeros(n);
        let mut recip = Vec::new();
        let mut pd = |alpha: f64, a: &dd::Sq<D>, da: &dd::Sq<D>| {
            dd::shifted_is_positive_definite(a, D::from_f64(alpha), da, &mut work, &mut recip)
        };
        assert!(pd(0.0, &a, &minus_identity));
        assert!(pd(0.9e-20, &a, &minus_identity));
        assert!(!pd(1.1e-20, &a, &minus_identity));
        assert!(!pd(0.6, &a, &minus_identity));
        // Indefinite, and a NaN in the direction.
        let indefinite = dd::Sq::from_fn(n, |i, j| {
            (0..n).fold(D::ZERO, |s, k| {
                s + q(i, k) * D::from_f64(lam[k] - 0.7) * q(j, k)
            })
        });
        assert!(!pd(0.0, &indefinite, &minus_identity));
        let nan = dd::Sq::from_fn(n, |i, j| {
            if i == j {
                D::from_f64(f64::NAN)
            } else {
                D::ZERO
            }
        });
        assert!(!pd(1.0, &a, &nan));
        let empty = dd::Sq::zeros(0);
        let mut w0 = dd::Sq::zeros(0);
        assert!(dd::shifted_is_positive_definite(
            &empty,
            D::ONE,
            &empty,
            &mut w0,
            &mut recip
        ));
    }

    /// The double-double Schur complement is the same to the last bit on rayon's threads
    /// as sequentially, and agrees with the `f64` assembly (other formulas: F1/F2/F3 and
    /// `AᵀDA`) to rounding.
    #[test]
    fn schur_on_threads_is_the_sequential_one() {
        let (sf, x, w) = fixture();
        let (xd, wd) = (to_dd::<D>(&x), to_dd::<D>(&w));
        let seq = schur(&sf, &xd, &wd, None, false).expect("no deadline");
        let par = schur(&sf, &xd, &wd, None, true).expect("no deadline");
        assert_eq!(bits(&seq), bits(&par));
        let mut m64 = Mat::<f64>::zeros(sf.m, sf.m);
        crate::schur::assemble(
            &sf,
            &x,
            &w,
            false,
            &mut m64,
            &mut crate::schur::Scratch::default(),
        );
        let scale = m64.norm_max();
        assert!(scale > 1.0, "a non-trivial fixture: {scale}");
        for j in 0..sf.m {
            for i in 0..sf.m {
                let d = (seq[(i, j)].hi() - m64[(i, j)]).abs();
                assert!(d <= 1e-13 * scale, "({i}, {j}): {d:e} of {scale}");
            }
        }
    }

    /// The double-double Cholesky factor on rayon's threads (by panels, from order
    /// `dd::PAR_MIN_ORDER` on) is the sequential one to the last bit, and `L Lᵀ` gives the
    /// matrix back to double-double rounding.
    #[test]
    fn cholesky_on_threads_is_the_sequential_one() {
        let n = 420;
        // Symmetric, entries in [−½, ½) plus n/2 on the diagonal: diagonally dominant,
        // so positive definite.
        let mut next = crate::testing::uniform();
        let b = dd::Sq::<D>::from_fn(n, |_, _| D::from_f64(next()));
        let a = dd::Sq::<D>::from_fn(n, |i, j| {
            let v = b[(i.max(j), i.min(j))];
            if i == j {
                v + D::from_f64(0.5 * n as f64)
            } else {
                v
            }
        });
        let seq = dd::cholesky_in(&a, false).expect("positive definite");
        let par = dd::cholesky_in(&a, true).expect("positive definite");
        assert_eq!(bits(&seq.l), bits(&par.l));
        let mut worst = 0.0f64;
        for j in (0..n).step_by(37) {
            for i in j..n {
                let mut v = D::ZERO;
                for k in 0..=j {
                    v += seq.l[(i, k)] * seq.l[(j, k)];
                }
                worst = worst.max((v - a[(i, j)]).hi().abs());
            }
        }
        assert!(worst < 1e-28, "‖L Lᵀ − A‖ = {worst:e}");
    }

    /// `C = A B` of the blocked kernel ([`kernel::product_blocked`]) is the `axpy` loop's
    /// ([`dd::matmul_into`] from zero) to the last bit, on every order from 1 to 13 and 37,
    /// with zeros in `B` (skipped) and a `C` that starts with garbage.
    #[test]
    fn product_is_the_axpy_loop_to_the_last_bit() {
        let mut next = crate::testing::uniform();
        let mut draw = move || {
            let h = next() * 10f64.powi((next() * 8.0) as i32);
            let l = h * next() * 1e-16;
            let s = h + l;
            double::Double(s, l - (s - h))
        };
        let bits = |v: &[D]| -> Vec<(u64, u64)> {
            v.iter().map(|d| (d.0.to_bits(), d.1.to_bits())).collect()
        };
        for n in (1..=13).chain([37]) {
            let a: Vec<D> = (0..n * n).map(|_| draw()).collect();
            let b: Vec<D> = (0..n * n)
                .map(|k| if k % 5 == 2 { D::ZERO } else { draw() })
                .collect();
            let mut want = vec![D::ZERO; n * n];
            dd::matmul_into(&mut want, &a, &b, n);
            let mut got = vec![D::ONE; n * n];
            dd::product_into(&mut got, &a, &b, n);
            assert_eq!(bits(&got), bits(&want), "order {n}");
        }
    }

    /// `G = X[:, R] T + (X B) W[R, :]` of the blocked kernel ([`kernel::schur_g_blocked`])
    /// is the `axpy` loop's to the last bit: every order from 1 to 13 (every remainder of the
    /// groups of four rows and columns) and 37, with and without the `X B` term, rows of `R`
    /// in any order and repeated; every entry of `G` is written.
    #[test]
    fn schur_g_is_the_axpy_loop_to_the_last_bit() {
        let mut next = crate::testing::uniform();
        let mut draw = move || {
            let h = next() * 10f64.powi((next() * 8.0) as i32);
            let l = h * next() * 1e-16;
            let s = h + l;
            double::Double(s, l - (s - h))
        };
        let b = |v: &[D]| -> Vec<(u64, u64)> {
            v.iter().map(|d| (d.0.to_bits(), d.1.to_bits())).collect()
        };
        for n in (1..=13).chain([37]) {
            let x: Vec<D> = (0..n * n).map(|_| draw()).collect();
            let w: Vec<D> = (0..n * n).map(|_| draw()).collect();
            let rows: Vec<usize> = (0..n.min(6))
                .map(|k| (k * 7 + 3) % n)
                .chain([0, n - 1])
                .collect();
            let t: Vec<D> = (0..rows.len() * n).map(|_| draw()).collect();
            let xb: Vec<D> = (0..rows.len() * n).map(|_| draw()).collect();
            for xbm in [&[][..], &xb[..]] {
                let mut want = vec![D::ZERO; n * n];
                let terms = GTerms {
                    x: &x,
                    w: &w,
                    rows: &rows,
                    t: &t,
                    xbm,
                    n,
                };
                schur_g_axpys(&mut want, terms);
                // Every entry written: `g` starts with garbage.
                let mut got = vec![D::ONE; n * n];
                // (As `schur_column` calls it: the loop where the CPU has no kernel.)
                if !D::schur_g(&mut got, terms) {
                    schur_g_axpys(&mut got, terms);
                }
                assert_eq!(b(&got), b(&want), "order {n}, X B term {}", !xbm.is_empty());
            }
        }
    }

    /// The blocked double-double Cholesky factor ([`kernel::cholesky_blocked`], used from
    /// order [`dd::BLOCKED_MIN_ORDER`] on) is the column loop's to the last bit: dense
    /// matrices with nonzero low parts of every order from 32 to 41 (every remainder of the
    /// four-column blocks and four-row vectors) and 101, one with structural zeros in its
    /// factor (the columns with `L[j, k] = 0` skipped, one block's four columns taking
    /// different paths), and an indefinite one, refused by both.
    #[test]
    fn blocked_cholesky_is_the_column_one_to_the_last_bit() {
        let mut next = crate::testing::uniform();
        let mut draw = move || {
            let h = next();
            let l = h * next() * 1e-16;
            let s = h + l;
            double::Double(s, l - (s - h))
        };
        // The factor's bits and its reciprocal pivots' bits.
        type Factor = (Vec<(u64, u64)>, Vec<(u64, u64)>);
        let column_loop = |a: &dd::Sq<D>| -> Option<Factor> {
            let n = a.nrows();
            let mut buf: Vec<D> = (0..n * n)
                .map(|k| if k % n >= k / n { a.a[k] } else { D::ZERO })
                .collect();
            let mut recip = Vec::new();
            dd::factor_columns(&mut buf, &mut recip, n, n.max(1)).then(|| {
                let b = |v: &[D]| v.iter().map(|d| (d.0.to_bits(), d.1.to_bits())).collect();
                (b(&buf), b(&recip))
            })
        };
        let blocked = |a: &dd::Sq<D>| -> Option<Factor> {
            let f = dd::cholesky_in(a, false)?;
            Some((bits(&f.l), dd::recip_bits(&f)))
        };
        let mut cases = Vec::new();
        for n in (32..=41).chain([101]) {
            let b = dd::Sq::<D>::from_fn(n, |_, _| draw());
            cases.push(dd::Sq::<D>::from_fn(n, |i, j| {
                let v = b[(i.max(j), i.min(j))];
                if i == j {
                    v + D::from_f64(0.5 * n as f64)
                } else {
                    v
                }
            }));
        }
        // Zeros: entry (i, j) nonzero only when i ≡ j (mod 3) or either index is below 5,
        // so the factor has zeros inside the four-column blocks.
        let n = 46;
        let b = dd::Sq::<D>::from_fn(n, |_, _| draw());
        cases.push(dd::Sq::<D>::from_fn(n, |i, j| {
            let v = b[(i.max(j), i.min(j))];
            if i == j {
                v + D::from_f64(n as f64)
            } else if (i + 3 - j % 3) % 3 == 0 || i.min(j) < 5 {
                v
            } else {
                D::ZERO
            }
        }));
        for a in &cases {
            let want = column_loop(a).expect("positive definite");
            assert_eq!(blocked(a), Some(want), "order {}", a.nrows());
        }
        // Indefinite: a negative diagonal entry at (30, 30) of the order-38 matrix.
        let mut a = cases[6].clone();
        a[(30, 30)] = D::from_f64(-1.0);
        assert!(column_loop(&a).is_none());
        assert!(blocked(&a).is_none());
    }

    /// A judge that stops (or calls a stall) at the first iterate gets that iterate back:
    /// `run` panicked at `best.expect("judged at least once")` when a time limit ran out
    /// between the decision to start the end game and its first iterate (a probe of the
    /// time limits: hinf3 with a 0.78 ms limit, exit code 101).
    #[test]
    fn a_stop_at_the_first_iterate_returns_it() {
        let (sf, x, z) = fixture();
        let c: Vec<BlockValue> = sf
            .blocks
            .iter()
            .map(|bd| match bd.block {
                crate::problem::Block::Psd(n) => BlockValue::Dense(Mat::zeros(n, n)),
                crate::problem::Block::Diag(n) => BlockValue::Diag(vec![0.0; n]),
            })
            .collect();
        let keep: Vec<usize> = (0..sf.m).collect();
        let eg = EndGame {
            sf: &sf,
            red: &sf,
            keep: &keep,
            c: &c,
            n: 15.0,
            deadline: None,
            parallel: false,
        };
        let y = vec![0.5; sf.m];
        for stop in [true, false] {
            let mut calls = 0;
            let (xr, yr, zr, iterations) = run(&eg, &x, &y, &z, 10, 0.0, |_, _, _, _| {
                calls += 1;
                if stop {
                    Verdict::Stop
                } else {
                    Verdict::Stall
                }
            });
            assert_eq!((calls, iterations), (1, 0));
            assert_eq!(yr, y);
            assert_eq!(xr.len(), x.len());
            assert_eq!(zr.len(), z.len());
        }
    }

    /// A deadline that has passed stops the Schur complement (the end game's iteration is
    /// then abandoned, `ipm::run` reports `time_limit`), sequentially and on threads; one in
    /// the future does not.
    #[test]
    fn schur_stops_at_the_deadline() {
        let (sf, x, w) = fixture();
        let (xd, wd) = (to_dd::<D>(&x), to_dd::<D>(&w));
        let past = Instant::now();
        std::thread::sleep(Duration::from_millis(2));
        for parallel in [false, true] {
            assert!(schur(&sf, &xd, &wd, Some(past), parallel).is_none());
            let later = Instant::now() + Duration::from_secs(3600);
            assert!(schur(&sf, &xd, &wd, Some(later), parallel).is_some());
        }
    }
}
