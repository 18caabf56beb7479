//! Small dense helpers on top of faer (no hand-written kernels that faer has).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::linalg::evd::tridiag;
use faer::reborrow::ReborrowMut;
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

/// The smallest eigenvalue of a symmetric matrix (`+∞` if empty, NaN on failure or when
/// `a` is not square), read from its lower triangle.
///
/// faer reduces the matrix to tridiagonal form (Householder, `tridiag_in_place`); the
/// smallest eigenvalue of the tridiagonal matrix is then found by Sturm-sequence bisection
/// to full precision. Only one eigenvalue is needed for a step length, and this costs about
/// half of a full eigenvalue decomposition.
pub fn min_eigenvalue(a: MatRef<'_, f64>) -> f64 {
    if a.nrows() != a.ncols() {
        return f64::NAN;
    }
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
    if !lower_is_finite(a) {
        return Some(f64::NAN);
    }
    if n == 2 {
        let v = min_eigenvalue_2x2(a[(0, 0)], a[(1, 0)], a[(1, 1)]);
        return (v < threshold).then_some(v);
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

/// Whether every entry of `a`'s lower triangle is finite. Not `norm_max().is_finite()`:
/// faer's maximum (like `f64::max` and the processor's `max` instruction) drops a NaN
/// unless it comes last, and a block `[NaN 1; 1 NaN]` passed as positive semidefinite
/// before 2026-12-21. Eight lanes of `v · 0` summed (NaN for a NaN or an infinity, else 0),
/// which vectorises, per contiguous column.
pub(crate) fn lower_is_finite(a: MatRef<'_, f64>) -> bool {
    vectorized(
        #[inline(always)]
        || {
            let n = a.nrows().min(a.ncols());
            let mut lanes = [0.0f64; 8];
            for j in 0..n {
                let col = a.col(j);
                match col.try_as_col_major() {
                    Some(c) => {
                        let c = &c.as_slice()[j..];
                        let mut chunks = c.chunks_exact(8);
                        for ch in &mut chunks {
                            for (l, v) in lanes.iter_mut().zip(ch) {
                                *l += v * 0.0;
                            }
                        }
                        for v in chunks.remainder() {
                            lanes[0] += v * 0.0;
                        }
                    }
                    None => {
                        for i in j..a.nrows() {
                            lanes[0] += a[(i, j)] * 0.0;
                        }
                    }
                }
            }
            lanes.iter().sum::<f64>() == 0.0
        },
    )
}

/// The smallest eigenvalue of the symmetric `[a b; b c]` (finite entries), in closed form
/// and without cancellation: with `s = a + c` and `r = hypot((a − c)/2, b)`, `λmin = s/2 − r`
/// when `s ≤ 0`, else `det / λmax` with `λmax = s/2 + r` and the determinant `ac − b²` taken
/// with its rounding error (one fused multiply-add recovers the error of `b²`), so a nearly
/// singular block gets its tiny eigenvalue to a few units in its own last place, not in
/// `‖A‖`'s. A solve with many blocks of order 2 (200,000 in the time-limit tests) called the
/// Householder reduction and its two allocations for each.
pub(crate) fn min_eigenvalue_2x2(a: f64, b: f64, c: f64) -> f64 {
    let s = a + c;
    let r = (0.5 * (a - c)).hypot(b);
    if !(s > 0.0) {
        return 0.5 * s - r;
    }
    let bb = b * b;
    let det = a.mul_add(c, -bb) + (-b).mul_add(b, bb);
    det / (0.5 * s + r)
}

/// The smallest eigenvalue of the symmetric tridiagonal matrix with diagonal `d` and
/// off-diagonal `e`, by bisection on the Sturm count inside the Gershgorin interval; `None`
/// when it is not below `threshold` (found with one Sturm count, so a block that cannot
/// limit a step costs `O(n)` instead of a bisection).
///
/// The bisection runs three levels per pass over the matrix ([`any_below`] at the seven
/// points of the next three levels' tree, one lane each): a Sturm count is a chain of
/// dependent divisions, so seven independent chains cost about what one does, and the pass
/// then takes the same three decisions, with the same points and the same stopping tests,
/// as three single bisection steps (the result is bit for bit that of plain bisection, which
/// `tests::multisection_is_bisection` checks). On Theorem 1 the bisection was 10 % of a
/// solve (blocks of order 4 to 9, about 50 steps each).
pub(crate) fn tridiagonal_min_eigenvalue_below(
    d: &[f64],
    e: &[f64],
    threshold: f64,
) -> Option<f64> {
    bisect(d, e, threshold, 0.0).map(|(lo, hi)| 0.5 * (lo + hi))
}

/// A lower bound `λ ≤ λmin` of the tridiagonal `(d, e)` within the fraction
/// [`STEP_EIGENVALUE_TOLERANCE`] of `|λ|` (or at the rounding level), if `λmin` is below
/// `threshold`: what a step to the boundary of the cone needs. The step `−1/λ` it gives is
/// never longer than the boundary's and shorter by that fraction at most, far inside the
/// fraction of the way the iterations keep from the boundary (and every step must still pass
/// its Cholesky factorisation). Bisection stops about 35 halvings earlier than for the
/// eigenvalue itself ([`tridiagonal_min_eigenvalue_below`]): on truss4 the bisection was
/// 15 % of a warm solve.
pub(crate) fn tridiagonal_step_eigenvalue_below(
    d: &[f64],
    e: &[f64],
    threshold: f64,
) -> Option<f64> {
    bisect(d, e, threshold, STEP_EIGENVALUE_TOLERANCE).map(|(lo, _)| lo)
}

/// The relative accuracy of the eigenvalues behind the step lengths
/// ([`tridiagonal_step_eigenvalue_below`]).
pub(crate) const STEP_EIGENVALUE_TOLERANCE: f64 = 1e-5;

/// Bisection for `λmin` of the tridiagonal `(d, e)` below `threshold`: the final interval
/// `[lo, hi]`, of width at most `2ε·scale` or `rel·|lo|` (see
/// [`tridiagonal_min_eigenvalue_below`] for the passes).
fn bisect(d: &[f64], e: &[f64], threshold: f64, rel: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi, scale) = gershgorin(d, e);
    if lo >= threshold {
        return None;
    }
    if threshold < hi {
        if !any_below(d, e, scale, [threshold])[0] {
            return None;
        }
        hi = threshold;
    }
    let tol = 2.0 * f64::EPSILON * scale;
    // Whether bisection would stop before evaluating `mid` on `[lo, hi]`.
    let stops = |mid: f64, lo: f64, hi: f64| {
        mid <= lo || mid >= hi || hi - lo <= tol || hi - lo <= rel * lo.abs()
    };
    let mut steps = 0;
    'passes: while steps < BISECTION_STEPS {
        let m1 = 0.5 * (lo + hi);
        if stops(m1, lo, hi) {
            break;
        }
        let (a, b) = (0.5 * (lo + m1), 0.5 * (m1 + hi));
        let points = [
            m1,
            a,
            b,
            0.5 * (lo + a),
            0.5 * (a + m1),
            0.5 * (m1 + b),
            0.5 * (b + hi),
            // (an eighth lane, unused, so that the lanes pair up in vector registers)
            m1,
        ];
        let below = any_below_8(d, e, scale, points);
        // The tree: point k's children are 2k + 1 and 2k + 2.
        let mut k = 0;
        for level in 0..3 {
            if level > 0 && stops(points[k], lo, hi) {
                break 'passes;
            }
            if below[k] {
                hi = points[k];
                k = 2 * k + 1;
            } else {
                lo = points[k];
                k = 2 * k + 2;
            }
            steps += 1;
            if steps == BISECTION_STEPS {
                break 'passes;
            }
        }
    }
    Some((lo, hi))
}

/// Bisection steps at most (each halves the interval: 53 reach the rounding level).
const BISECTION_STEPS: usize = 200;

/// The Gershgorin interval `[lo, hi]` of the tridiagonal `(d, e)` and the scale of the
/// bisection's stopping test.
fn gershgorin(d: &[f64], e: &[f64]) -> (f64, f64, f64) {
    let n = d.len();
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for i in 0..n {
        let r = if i > 0 { e[i - 1].abs() } else { 0.0 } + if i < n - 1 { e[i].abs() } else { 0.0 };
        lo = lo.min(d[i] - r);
        hi = hi.max(d[i] + r);
    }
    let scale = lo.abs().max(hi.abs()).max(f64::MIN_POSITIVE);
    (lo, hi, scale)
}

/// [`any_below`] in eight lanes, in 256-bit registers where the CPU has AVX (checked at run
/// time): the pass is bound by the divisions' throughput, two lanes at a time with SSE2.
fn any_below_8(d: &[f64], e: &[f64], scale: f64, xs: [f64; 8]) -> [bool; 8] {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above).
        return unsafe { any_below_8_avx(d, e, scale, xs) };
    }
    any_below(d, e, scale, xs)
}

/// [`any_below`] compiled with AVX (the same operations, IEEE-exact in any width).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn any_below_8_avx(d: &[f64], e: &[f64], scale: f64, xs: [f64; 8]) -> [bool; 8] {
    any_below(d, e, scale, xs)
}

/// For each shift `x` of `xs`, whether the tridiagonal `(d, e)` has an eigenvalue below it:
/// whether a pivot of the `LDLᵀ` factorisation of `T − xI` is negative (Sturm), a zero
/// pivot replaced by `ε · scale`. The shifts run in lanes through one pass over the matrix.
#[inline(always)]
fn any_below<const L: usize>(d: &[f64], e: &[f64], scale: f64, xs: [f64; L]) -> [bool; L] {
    let mut q = [0.0f64; L];
    // Negative pivots per lane, as integers: a compare and a subtract per lane, which
    // vectorise (a `bool` or-reduction did not).
    let mut negative = [0u64; L];
    for l in 0..L {
        q[l] = d[0] - xs[l];
        negative[l] = (q[l] < 0.0) as u64;
    }
    for i in 1..d.len() {
        let e2 = e[i - 1] * e[i - 1];
        for l in 0..L {
            let qq = if q[l] == 0.0 {
                f64::EPSILON * scale
            } else {
                q[l]
            };
            q[l] = d[i] - xs[l] - e2 / qq;
            negative[l] += (q[l] < 0.0) as u64;
        }
    }
    negative.map(|c| c > 0)
}

/// Runs `f` in code compiled for the widest vector unit the CPU has: AVX-512F, AVX2, or the
/// build's baseline (SSE2 on x86-64).
///
/// The crate is compiled for the baseline, so its own loops (the `αx + y` column updates of
/// the Schur assembly, say) run two lanes wide even where faer's kernels, which choose
/// their instructions at run time, run eight. A loop inlined into `f` is compiled here
/// with the wider instructions. Nothing is reassociated and no multiply-add is fused
/// (neither feature set includes FMA), so the results are the baseline's to the bit.
/// Measured 2026-12-21 (AMD EPYC Zen 5, 2-core KVM) with the whole crate built for
/// x86-64-v3: infp1, infd1, gpp100 and control2 −20 to −25 % process time, control5 −28 %,
/// all 26 SDPLIB answers identical to the bit; the Schur assembly's column updates were
/// most of that gain.
#[inline(always)]
pub(crate) fn vectorized<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            return unsafe { vectorized_avx512(f) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { vectorized_avx2(f) };
        }
    }
    f()
}

/// [`vectorized`] with AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
fn vectorized_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// [`vectorized`] with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn vectorized_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// `A ← L + Lᵀ` off the diagonal of the square `a`: each pair `(i, j)`, `i < j`, becomes
/// `a[(i, j)] + a[(j, i)]` on both sides (the diagonal is left as it is).
///
/// Swept in square tiles of [`SYMMETRIC_SUM_TILE`], each lower tile copied to the stack by
/// its contiguous column pieces and back, so that nothing is read along a row: a plain sweep
/// reads each `a[(j, i)]` from another column, a page apart from the last once `m` passes
/// 512. Each sum has the same two operands as in that sweep, so the results are the same
/// to the bit. Measured 2026-12-21 (AMD EPYC Zen 5, 2-core KVM, perf): the plain sweep was
/// 7 % of theta2's solve (m = 498) and 6.3 % of qap5's (m = 136); tiles indexed entry by
/// entry, qap5 3.3 %; these, 2.6 %.
pub(crate) fn add_transpose_off_diagonal(mut a: faer::MatMut<'_, f64>) {
    const T: usize = SYMMETRIC_SUM_TILE;
    let m = a.nrows();
    debug_assert_eq!(m, a.ncols());
    // Column `j`'s rows `r` as a slice (the columns are contiguous: `Mat` storage).
    fn rows(a: faer::MatMut<'_, f64>, j: usize, r: std::ops::Range<usize>) -> &mut [f64] {
        &mut a
            .col_mut(j)
            .try_as_col_major_mut()
            .expect("contiguous columns")
            .as_slice_mut()[r]
    }
    // A tile of the lower triangle, transposed: entry `(j, i)` at `low[(i − ib) T + j − jb]`.
    let mut low = [0.0f64; T * T];
    let mut jb = 0;
    while jb < m {
        let je = (jb + T).min(m);
        let w = je - jb;
        let mut ib = 0;
        while ib <= jb {
            let ie = (ib + T).min(m);
            for i in ib..ie {
                low[(i - ib) * T..(i - ib) * T + w].copy_from_slice(rows(a.rb_mut(), i, jb..je));
            }
            for j in jb..je {
                // Above the diagonal only: `i < j`.
                let up = rows(a.rb_mut(), j, ib..ie.min(j));
                for (k, u) in up.iter_mut().enumerate() {
                    let l = &mut low[k * T + (j - jb)];
                    let v = *u + *l;
                    *u = v;
                    *l = v;
                }
            }
            for i in ib..ie {
                let piece = &low[(i - ib) * T..(i - ib) * T + w];
                let dst = rows(a.rb_mut(), i, jb..je);
                if i < jb {
                    dst.copy_from_slice(piece);
                } else {
                    // The diagonal tile: only its strict lower part `(j, i)`, `j > i`.
                    let from = i - jb + 1;
                    dst[from..].copy_from_slice(&piece[from..]);
                }
            }
            ib = ie;
        }
        jb = je;
    }
}

/// The tile of [`add_transpose_off_diagonal`]: 32 columns of 4 kB and more are 32 pages,
/// well within the first-level TLB, and the stack copy of a tile is 8 kB.
const SYMMETRIC_SUM_TILE: usize = 32;

/// `y += a x`, element by element (the same roundings in any vector width).
#[inline(always)]
pub(crate) fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (t, &v) in y.iter_mut().zip(x) {
        *t += a * v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wide code of [`vectorized`] rounds as the baseline does: `y + a·x` with one
    /// rounding for the product and one for the sum (no fused multiply-add), on lengths
    /// around the vector widths and values whose fused and unfused results differ.
    #[test]
    fn vectorized_axpy_rounds_as_the_baseline() {
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut fused_differs = 0;
        for n in [1, 2, 3, 7, 8, 9, 15, 16, 17, 31, 64, 100] {
            let x: Vec<f64> = (0..n).map(|_| next()).collect();
            let y0: Vec<f64> = (0..n).map(|_| next()).collect();
            let a = next() * 3.0;
            let mut y = y0.clone();
            vectorized(
                #[inline(always)]
                || axpy(&mut y, a, &x),
            );
            for k in 0..n {
                // Rounded separately, through opaque values so nothing is fused.
                let p = std::hint::black_box(a) * std::hint::black_box(x[k]);
                let want = std::hint::black_box(p) + y0[k];
                assert_eq!(y[k].to_bits(), want.to_bits(), "n = {n}, entry {k}");
                fused_differs += usize::from(a.mul_add(x[k], y0[k]) != want);
            }
        }
        // The data tell a fused result from an unfused one.
        assert!(fused_differs > 10, "{fused_differs}");
    }

    /// The tiled sweep of [`add_transpose_off_diagonal`] gives the plain sweep's sums, to
    /// the bit, on orders around the tile's multiples, with the diagonal untouched.
    #[test]
    fn tiled_transpose_sum_is_the_plain_one() {
        for m in [0usize, 1, 2, 31, 32, 33, 64, 65, 100, 130] {
            let a = Mat::<f64>::from_fn(m, m, |i, j| {
                ((i * 37 + j * 101) % 97) as f64 / 7.0 - (j as f64).sqrt()
            });
            let mut plain = a.clone();
            for j in 0..m {
                for i in 0..j {
                    let v = plain[(i, j)] + plain[(j, i)];
                    plain[(i, j)] = v;
                    plain[(j, i)] = v;
                }
            }
            let mut tiled = a.clone();
            add_transpose_off_diagonal(tiled.as_mut());
            for j in 0..m {
                for i in 0..m {
                    assert_eq!(
                        tiled[(i, j)].to_bits(),
                        plain[(i, j)].to_bits(),
                        "m = {m}, ({i}, {j})"
                    );
                }
                assert_eq!(tiled[(j, j)], a[(j, j)]);
            }
        }
    }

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

    /// The closed form of order 2 against the full decomposition (random blocks, absolute
    /// error within a few ε‖A‖), against the exact eigenvalue of nearly singular blocks
    /// `[1 t; t t²(1 + δ)]` (λmin = t²δ/(1 + t²) to first order, far below ε‖A‖), and on
    /// exact cases.
    #[test]
    fn the_order_two_closed_form_is_accurate() {
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..2000 {
            let scale = 10f64.powf(6.0 * next());
            let (a, b, c) = (scale * next(), scale * next(), scale * next());
            let m = Mat::<f64>::from_fn(2, 2, |i, j| match (i, j) {
                (0, 0) => a,
                (1, 1) => c,
                _ => b,
            });
            let full = m.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()[0];
            let ours = min_eigenvalue(m.as_ref());
            let norm = a.abs().max(b.abs()).max(c.abs());
            assert!(
                (ours - full).abs() <= 8.0 * f64::EPSILON * norm,
                "[{a} {b}; {b} {c}]: {ours} against {full}"
            );
        }
        for t in [1e-3, 0.5, 3.0, 1e3] {
            for delta in [1e-9, -1e-9, 1e-13] {
                let (a, b, c) = (1.0f64, t, t * t * (1.0 + delta));
                // det = t²δ exactly in real arithmetic up to c's rounding; λmin = det/λmax.
                let det = a * c - b * b;
                let exact_det = (c - t * t) - t.mul_add(t, -(t * t));
                let lmax = 0.5 * (a + c) + (0.5 * (a - c)).hypot(b);
                let want = exact_det / lmax;
                let got = min_eigenvalue_2x2(a, b, c);
                assert!(
                    (got - want).abs() <= 1e-6 * want.abs(),
                    "t = {t}, δ = {delta}: {got} against {want} (plain determinant {det})"
                );
            }
        }
        assert_eq!(min_eigenvalue_2x2(1.0, 1.0, 1.0), 0.0);
        assert_eq!(min_eigenvalue_2x2(-3.0, 0.0, 2.0), -3.0);
        assert_eq!(min_eigenvalue_2x2(2.0, 0.0, 5.0), 2.0);
        assert_eq!(min_eigenvalue_2x2(0.0, 0.0, 0.0), 0.0);
        let nan = Mat::<f64>::from_fn(2, 2, |i, j| if i == j { f64::NAN } else { 1.0 });
        assert!(min_eigenvalue(nan.as_ref()).is_nan());
    }

    /// A NaN or an infinity anywhere in the lower triangle is seen, wherever it is (faer's
    /// `norm_max` drops a NaN that is not last), and the upper triangle is not read.
    #[test]
    fn a_non_finite_entry_is_seen_anywhere_in_the_lower_triangle() {
        for n in [1usize, 2, 3, 9, 17] {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for (r, c) in (0..n).flat_map(|c| (c..n).map(move |r| (r, c))) {
                    let mut a = Mat::<f64>::from_fn(n, n, |i, j| if i == j { 2.0 } else { 0.1 });
                    a[(r, c)] = bad;
                    assert!(!lower_is_finite(a.as_ref()), "n = {n}, ({r}, {c}) = {bad}");
                    // (Order 1 is its entry: ±∞ stays ±∞.)
                    let lmin = min_eigenvalue(a.as_ref());
                    assert!(
                        lmin.is_nan() || (n == 1 && lmin == bad),
                        "n = {n}, ({r}, {c})"
                    );
                    if r != c {
                        let mut upper =
                            Mat::<f64>::from_fn(n, n, |i, j| if i == j { 2.0 } else { 0.1 });
                        upper[(c, r)] = bad;
                        assert!(lower_is_finite(upper.as_ref()));
                    }
                }
            }
        }
    }

    /// Plain bisection on the Sturm count, one step per pass (the reference).
    fn bisection(d: &[f64], e: &[f64], threshold: f64) -> Option<f64> {
        let (mut lo, mut hi, scale) = gershgorin(d, e);
        if lo >= threshold {
            return None;
        }
        if threshold < hi {
            if !any_below(d, e, scale, [threshold])[0] {
                return None;
            }
            hi = threshold;
        }
        for _ in 0..BISECTION_STEPS {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi || hi - lo <= 2.0 * f64::EPSILON * scale {
                break;
            }
            if any_below(d, e, scale, [mid])[0] {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }

    #[test]
    fn multisection_is_bisection() {
        let mut next = crate::testing::uniform();
        let mut checked = 0;
        for n in 1..=12usize {
            for trial in 0..200 {
                let mag = 10f64.powi(trial % 13 - 6);
                let d: Vec<f64> = (0..n).map(|_| mag * next()).collect();
                let mut e: Vec<f64> = (0..n.saturating_sub(1)).map(|_| mag * next()).collect();
                if trial % 7 == 0 && n > 2 {
                    e[n / 2 - 1] = 0.0; // a split matrix
                }
                for threshold in [f64::INFINITY, 0.0, mag * next()] {
                    let ours = tridiagonal_min_eigenvalue_below(&d, &e, threshold);
                    let plain = bisection(&d, &e, threshold);
                    assert_eq!(
                        ours.map(f64::to_bits),
                        plain.map(f64::to_bits),
                        "n = {n}, trial {trial}, threshold {threshold}"
                    );
                    checked += ours.is_some() as usize;
                }
            }
        }
        assert!(checked > 2000, "{checked}");
        // Against the full decomposition of the same tridiagonal matrix.
        let (d, e) = ([2.0, -1.0, 3.0, 0.5], [1.0, 0.25, -2.0]);
        let t = Mat::<f64>::from_fn(4, 4, |i, j| match i.abs_diff(j) {
            0 => d[i],
            1 => e[i.min(j)],
            _ => 0.0,
        });
        let full = t.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()[0];
        let ours = tridiagonal_min_eigenvalue_below(&d, &e, f64::INFINITY).unwrap();
        assert!(
            (ours - full).abs() <= 1e-14 * full.abs().max(1.0),
            "{ours} vs {full}"
        );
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
