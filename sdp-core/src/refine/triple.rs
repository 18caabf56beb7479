//! Triple-double arithmetic with fixed formulas: a value is the unevaluated sum of three
//! doubles, about 159 significant bits.
//!
//! `super::multi::Multi` forms the exact sum of every partial product and rounds it
//! (correct by construction, error relative to the result); here each operation sums its
//! terms by order of magnitude with error-free transformations (`two_sum`, `two_prod`) and
//! drops what lies below the third component, as the QD library does for its quad-double
//! "sloppy" operations. The error of `y + a·x` is then of order `ε³ (|y| + |a| |x|)`
//! (ε = 2⁻⁵³), relative to the terms rather than to the result — the error model of any
//! fixed-precision arithmetic, and what the end game's analysis assumes (its direction
//! errors are `ε_T ‖X‖ ‖Z⁻¹‖ ‖Δy‖`). About ten times fewer operations than the exact sums
//! (measured against them in the tests below).

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A triple-double `hi + mid + lo`, `hi` the value rounded to a double (within an ulp).
/// `repr(transparent)`: `k` values are `3k` contiguous doubles ([`axpy4`] reads them so).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub(crate) struct Triple(pub [f64; 3]);

/// `a + b` exactly, as `(s, e)` with `s = fl(a + b)`.
#[inline(always)]
pub(super) fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `a · b` exactly, as `(p, e)` with `p = fl(a · b)` (a fused multiply-add).
#[inline(always)]
pub(super) fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// The terms of orders 1, ε and ε² (`s0`, the ε terms, the ε² sum) as a normalised
/// triple: the ε terms are summed with their errors carried to the ε² sum, then two
/// renormalising sweeps from the bottom, so that the leading component is the value
/// rounded to a double even after cancellation among the leading terms.
#[inline(always)]
fn finish(s0: f64, r0: f64, eps: [f64; 3], mut eps2: f64) -> Triple {
    let (mut s1, q) = two_sum(r0, eps[0]);
    eps2 += q;
    let (t, q) = two_sum(s1, eps[1]);
    s1 = t;
    eps2 += q;
    let (t, q) = two_sum(s1, eps[2]);
    s1 = t;
    eps2 += q;
    renormalise(s0, s1, eps2)
}

/// Two sweeps of `two_sum` from the smallest component up.
#[inline(always)]
fn renormalise(a: f64, b: f64, c: f64) -> Triple {
    let (b, c) = two_sum(b, c);
    let (a, b) = two_sum(a, b);
    let (b, c) = two_sum(b, c);
    let (a, b) = two_sum(a, b);
    Triple([a, b, c])
}

impl Triple {
    /// Zero.
    pub const ZERO: Self = Triple([0.0; 3]);

    /// One.
    pub const ONE: Self = Triple([1.0, 0.0, 0.0]);

    /// The value of one double.
    #[inline(always)]
    pub fn from_f64(v: f64) -> Self {
        Triple([v, 0.0, 0.0])
    }

    /// The leading component.
    #[inline(always)]
    pub fn hi(self) -> f64 {
        self.0[0]
    }

    /// `self + a · b`.
    #[inline(always)]
    pub fn madd(self, a: Self, b: Self) -> Self {
        let ([y0, y1, y2], [a0, a1, a2], [b0, b1, b2]) = (self.0, a.0, b.0);
        let (p00, e00) = two_prod(a0, b0);
        let (p01, e01) = two_prod(a0, b1);
        let (p10, e10) = two_prod(a1, b0);
        let t2 = a0.mul_add(b2, a1.mul_add(b1, a2 * b0));
        let (s0, r0) = two_sum(y0, p00);
        let (s1, q) = two_sum(y1, e00);
        finish(s0, r0, [s1, p01, p10], q + y2 + e01 + e10 + t2)
    }

    /// `self + v · b` for a double `v`.
    #[inline(always)]
    pub fn madd_f64(self, v: f64, b: Self) -> Self {
        let ([y0, y1, y2], [b0, b1, b2]) = (self.0, b.0);
        let (p0, e0) = two_prod(v, b0);
        let (p1, e1) = two_prod(v, b1);
        let (s0, r0) = two_sum(y0, p0);
        finish(s0, r0, [y1, e0, p1], y2 + e1 + v * b2)
    }

    /// `1 / self` by Newton's method from the double reciprocal (53, 106, 212 bits).
    #[inline(always)]
    fn recip(self) -> Self {
        let mut r = Self::from_f64(1.0 / self.0[0]);
        for _ in 0..2 {
            // r ← r + r (1 − self · r)
            let res = Self::ONE.madd(-self, r);
            r = r.madd(r, res);
        }
        r
    }

    /// The square root, by Newton's method on `1/√a` from the double value.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        if self.0[0] <= 0.0 {
            return Self::from_f64(if self.0[0] == 0.0 { 0.0 } else { f64::NAN });
        }
        let half = Self::from_f64(0.5);
        let mut x = Self::from_f64(1.0 / self.0[0].sqrt());
        for _ in 0..2 {
            let res = Self::ONE - self * x * x;
            x = x.madd(x * half, res);
        }
        let s = self * x;
        // s + (a − s²) x / 2
        let res = self.madd(-s, s);
        s.madd(res * x, half)
    }
}

/// `y ← y + a x` ([`Triple::madd`] on every element), four elements at a time with AVX2 and
/// FMA, the rest one at a time. Each lane performs the operations of [`Triple::madd`] in
/// the same order (the same `two_prod`, `two_sum` and renormalisation, nothing fused or
/// reassociated that the scalar code does not), so every element is the same to the last
/// bit (tested below). Three loads of `[a₀ b₀ c₀ a₁]`, `[b₁ c₁ a₂ b₂]`, `[c₂ a₃ b₃ c₃]`
/// transpose into the components by seven blends and shuffles, and back.
///
/// Why: the `axpy`s of the triple-double rerun (Schur columns, block products, the
/// triangular solves of the step length, on columns of order 5 and 6) cost hinf8 4.17 M of
/// its 35.8 M instructions, 3.65 M with this (the one or two elements past the last four of
/// a column stay scalar); the whole solve 35.78 M → 35.68 M, hinf7 34.01 M → 33.87 M
/// (callgrind, 2026-12-21, AMD EPYC Zen 3, 2-core KVM). The broadcasts of `a` are written
/// out: `a.0.map(..)` left a call of `core::array::try_map` per `axpy`, and the solve took
/// more instructions than the scalar loop's.
///
/// # Safety
///
/// The CPU must have AVX2 and FMA. `#[inline(always)]` without target features, so that it
/// compiles inside the end game (`super::with_fma`); call it from code compiled with AVX2
/// and FMA (elsewhere each intrinsic is a call; the results are the same).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) unsafe fn axpy4(y: &mut [Triple], a: Triple, x: &[Triple]) {
    use std::arch::x86_64::*;
    /// `two_sum` in four lanes.
    #[inline(always)]
    unsafe fn sum(a: __m256d, b: __m256d) -> (__m256d, __m256d) {
        let s = _mm256_add_pd(a, b);
        let bb = _mm256_sub_pd(s, a);
        (
            s,
            _mm256_add_pd(_mm256_sub_pd(a, _mm256_sub_pd(s, bb)), _mm256_sub_pd(b, bb)),
        )
    }
    /// `two_prod` in four lanes (`fma(a, b, −p)` is `a b − p` rounded once).
    #[inline(always)]
    unsafe fn prod(a: __m256d, b: __m256d) -> (__m256d, __m256d) {
        let p = _mm256_mul_pd(a, b);
        (p, _mm256_fmsub_pd(a, b, p))
    }
    /// Four values at `p` as their three components.
    #[inline(always)]
    unsafe fn load(p: *const f64) -> [__m256d; 3] {
        // SAFETY: the caller's 12 doubles at `p`.
        let (r0, r1, r2) = unsafe {
            (
                _mm256_loadu_pd(p),
                _mm256_loadu_pd(p.add(4)),
                _mm256_loadu_pd(p.add(8)),
            )
        };
        let u = _mm256_blend_pd(r0, r2, 0b1100); // a0 b0 b3 c3
        let v = _mm256_permute2f128_pd(r0, r2, 0x21); // c0 a1 c2 a3
        let hi = _mm256_blend_pd(u, r1, 0b1100); // a0 b0 a2 b2
        let lo = _mm256_blend_pd(r1, u, 0b1100); // b1 c1 b3 c3
        [
            _mm256_shuffle_pd(hi, v, 0b1010),
            _mm256_shuffle_pd(hi, lo, 0b0101),
            _mm256_shuffle_pd(v, lo, 0b1010),
        ]
    }
    /// The inverse of `load`.
    #[inline(always)]
    unsafe fn store(p: *mut f64, [a, b, c]: [__m256d; 3]) {
        let hi = _mm256_unpacklo_pd(a, b); // a0 b0 a2 b2
        let lo = _mm256_unpackhi_pd(b, c); // b1 c1 b3 c3
        let v = _mm256_shuffle_pd(c, a, 0b1010); // c0 a1 c2 a3
                                                 // SAFETY: the caller's 12 doubles at `p`.
        unsafe {
            _mm256_storeu_pd(p, _mm256_permute2f128_pd(hi, v, 0x20));
            _mm256_storeu_pd(p.add(4), _mm256_blend_pd(lo, hi, 0b1100));
            _mm256_storeu_pd(p.add(8), _mm256_permute2f128_pd(v, lo, 0x31));
        }
    }
    let n = y.len().min(x.len());
    let full = n / 4 * 4;
    let (a0, a1, a2) = (
        _mm256_set1_pd(a.0[0]),
        _mm256_set1_pd(a.0[1]),
        _mm256_set1_pd(a.0[2]),
    );
    let yp = y.as_mut_ptr() as *mut f64;
    let xp = x.as_ptr() as *const f64;
    for o in (0..3 * full).step_by(12) {
        // SAFETY: `Triple` is `repr(transparent)` over `[f64; 3]`, so `k` elements are `3k`
        // contiguous doubles; `o + 12 ≤ 3·full ≤ 3n` of either slice.
        let ([y0, y1, y2], [b0, b1, b2]) = unsafe { (load(yp.add(o)), load(xp.add(o))) };
        // `Triple::madd`, lane by lane.
        let (p00, e00) = prod(a0, b0);
        let (p01, e01) = prod(a0, b1);
        let (p10, e10) = prod(a1, b0);
        let t2 = _mm256_fmadd_pd(a0, b2, _mm256_fmadd_pd(a1, b1, _mm256_mul_pd(a2, b0)));
        let (s0, r0) = sum(y0, p00);
        let (s1, q) = sum(y1, e00);
        let eps2 = _mm256_add_pd(
            _mm256_add_pd(_mm256_add_pd(_mm256_add_pd(q, y2), e01), e10),
            t2,
        );
        // `finish(s0, r0, [s1, p01, p10], eps2)`.
        let (f1, q) = sum(r0, s1);
        let eps2 = _mm256_add_pd(eps2, q);
        let (f1, q) = sum(f1, p01);
        let eps2 = _mm256_add_pd(eps2, q);
        let (f1, q) = sum(f1, p10);
        let eps2 = _mm256_add_pd(eps2, q);
        // `renormalise(s0, f1, eps2)`.
        let (b, c) = sum(f1, eps2);
        let (a, b) = sum(s0, b);
        let (b, c) = sum(b, c);
        let (a, b) = sum(a, b);
        // SAFETY: as for the loads.
        unsafe { store(yp.add(o), [a, b, c]) };
    }
    for (yi, xi) in y[full..n].iter_mut().zip(&x[full..n]) {
        *yi = yi.madd(a, *xi);
    }
}

impl Add for Triple {
    type Output = Self;
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        let ([a0, a1, a2], [b0, b1, b2]) = (self.0, b.0);
        let (s0, r0) = two_sum(a0, b0);
        let (s1, q) = two_sum(a1, b1);
        finish(s0, r0, [s1, 0.0, 0.0], q + a2 + b2)
    }
}

impl Neg for Triple {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Triple(self.0.map(|v| -v))
    }
}

impl Sub for Triple {
    type Output = Self;
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        self + (-b)
    }
}

impl Mul for Triple {
    type Output = Self;
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        Self::ZERO.madd(self, b)
    }
}

impl Div for Triple {
    type Output = Self;
    /// `a / b = a · (1/b)`, corrected once: `q + (a − b q) / b`.
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        let r = b.recip();
        let q = self * r;
        let res = self.madd(-b, q);
        q.madd(res, r)
    }
}

impl AddAssign for Triple {
    #[inline(always)]
    fn add_assign(&mut self, b: Self) {
        *self = *self + b;
    }
}

impl SubAssign for Triple {
    #[inline(always)]
    fn sub_assign(&mut self, b: Self) {
        *self = *self - b;
    }
}

impl MulAssign for Triple {
    #[inline(always)]
    fn mul_assign(&mut self, b: Self) {
        *self = *self * b;
    }
}

#[cfg(test)]
mod tests {
    use super::super::multi::Multi;
    use super::Triple;

    /// The exact reference (quad-double with exact sums).
    type Q = Multi<4>;

    fn exact(t: Triple) -> Q {
        Q::from_f64(t.0[0]) + Q::from_f64(t.0[1]) + Q::from_f64(t.0[2])
    }

    /// A reproducible triple with a full tail (the cancelling cases are made in the tests).
    fn sample(k: u64) -> Triple {
        let (a, t) = super::super::multi::tests::draws(k);
        Triple::from_f64(a)
            + Triple::from_f64(a * t[0] * 2e-16)
            + Triple::from_f64(a * t[1] * 4e-32)
    }

    /// `|t − r|` over `scale`, computed exactly enough in quad-double.
    fn err(t: Triple, r: Q, scale: f64) -> f64 {
        let d = exact(t) - r;
        d.0.iter().sum::<f64>().abs() / scale
    }

    /// Each operation against the exact sums, relative to the size of its terms, with
    /// the leading component the value rounded to a double; cancellation included.
    #[test]
    fn operations_match_exact_sums_to_triple_double_precision() {
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            let (a, b, mut c) = (sample(k), sample(k + 5000), sample(k + 9000));
            if k % 3 == 0 {
                // c ≈ −a·b: the product cancels the leading terms of c.
                let p = exact(a) * exact(b);
                c = Triple([-p.0[0], -p.0[1] * (1.0 + 1e-9), 0.0]);
            }
            let (qa, qb, qc) = (exact(a), exact(b), exact(c));
            let scale = c.hi().abs() + a.hi().abs() * b.hi().abs();
            let m = c.madd(a, b);
            let e = err(m, qc + qa * qb, scale);
            worst = worst.max(e);
            assert!(e < 1e-46, "madd {k}: {e:e}");
            // The leading component is the result rounded to a double (within an ulp).
            let r = (qc + qa * qb).0.iter().sum::<f64>();
            assert!(
                (m.hi() - r).abs() <= 2.0 * f64::EPSILON * r.abs(),
                "madd {k}: hi"
            );
            let e = err(a + c, qa + qc, a.hi().abs() + c.hi().abs());
            assert!(e < 1e-46, "add {k}: {e:e}");
            let e = err(c.madd_f64(a.hi(), b), qc + Q::from_f64(a.hi()) * qb, scale);
            assert!(e < 1e-46, "madd_f64 {k}: {e:e}");
            let q = a / b;
            assert!(err(q * b, qa, a.hi().abs()) < 1e-45, "div {k}");
            let s = (a * a).sqrt();
            let abs = if a.hi() < 0.0 { -a } else { a };
            assert!(err(s, exact(abs), a.hi().abs()) < 1e-45, "sqrt {k}");
        }
        assert!(worst > 0.0, "the reference sees the rounding");
    }

    /// [`super::axpy4`] gives [`Triple::madd`]'s result on every element bit for bit, on
    /// every length from 0 to 40 (full vectors and every tail), with cancellation against
    /// `a x`, zeros and signs.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn four_lane_axpy_is_the_scalar_one_to_the_last_bit() {
        if !(std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            return;
        }
        let bits =
            |v: &[Triple]| -> Vec<[u64; 3]> { v.iter().map(|t| t.0.map(f64::to_bits)).collect() };
        for n in 0..=40u64 {
            let a = sample(1000 + n);
            let a = if n % 3 == 0 { -a } else { a };
            let x: Vec<Triple> = (0..n).map(|k| sample(7 * k + n)).collect();
            let mut y0: Vec<Triple> = (0..n).map(|k| sample(5000 + 3 * k + n)).collect();
            for (k, (yk, xk)) in y0.iter_mut().zip(&x).enumerate() {
                if k % 5 == 1 {
                    *yk = -(a * *xk);
                } else if k % 7 == 3 {
                    *yk = Triple::ZERO;
                } else if k % 11 == 4 {
                    *yk = Triple::from_f64(-0.0);
                }
            }
            let want: Vec<Triple> = y0.iter().zip(&x).map(|(y, x)| y.madd(a, *x)).collect();
            let mut got = y0.clone();
            // SAFETY: the CPU has AVX2 and FMA (checked above).
            unsafe { super::axpy4(&mut got, a, &x) };
            assert_eq!(bits(&got), bits(&want), "n = {n}");
        }
    }

    #[test]
    fn one_third_has_about_159_bits() {
        let third = Triple::ONE / Triple::from_f64(3.0);
        let back = third * Triple::from_f64(3.0) - Triple::ONE;
        assert!(back.0.iter().sum::<f64>().abs() < 1e-47);
        assert_eq!(Triple::from_f64(2.0).sqrt().hi(), 2f64.sqrt());
    }
}
