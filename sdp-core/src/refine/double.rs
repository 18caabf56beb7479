//! Double-double arithmetic with the formulas of faer's [`faer::fx128`] (the `qd` crate's
//! `Quad`), operation for operation, so that every result is the same to the last bit.
//!
//! Why not `fx128` itself: its addition (`add_estimate`), product and quotient are
//! out-of-line functions in another crate, and its `fma` is a library call per use (generic
//! code compiled without the FMA target feature). Here every operation is
//! `#[inline(always)]`, so inside the end game's FMA-enabled code ([`super::with_fma`]) a
//! product is three `vfmadd`s and no call: measured 2026-12-17 (AMD EPYC, 2 cores) on
//! hinf1, those calls were a fifth of a double-double iteration.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A double-double `hi + lo` (`|lo| ≤ ulp(hi)/2` after every operation).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub(crate) struct Double(pub f64, pub f64);

/// `large + small` exactly, assuming `|large| ≥ |small|` (or `large` zero).
#[inline(always)]
fn quick_two_sum(large: f64, small: f64) -> Double {
    let s = large + small;
    let e = small - (s - large);
    Double(s, e)
}

/// `a + b` exactly, the larger magnitude first (as `qd`: a comparison, not Knuth's sum).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> Double {
    let (a, b) = if a.abs() > b.abs() { (a, b) } else { (b, a) };
    quick_two_sum(a, b)
}

/// `a · b` exactly (a fused multiply-add for the error).
#[inline(always)]
fn two_prod(a: f64, b: f64) -> Double {
    let p = a * b;
    Double(p, a.mul_add(b, -p))
}

impl Double {
    /// Zero.
    pub const ZERO: Self = Double(0.0, 0.0);

    /// One.
    pub const ONE: Self = Double(1.0, 0.0);

    /// The value of a double.
    #[inline(always)]
    pub const fn from_f64(v: f64) -> Self {
        Double(v, 0.0)
    }

    /// `qd`'s `add_accurate` (both components summed exactly), used by the quotient and
    /// the square root.
    #[inline(always)]
    fn add_accurate(self, b: Self) -> Self {
        let Double(s0, e1) = two_sum(self.0, b.0);
        let Double(s1, e2) = two_sum(self.1, b.1);
        let e1 = e1 + s1;
        let Double(s0, e1) = quick_two_sum(s0, e1);
        let e1 = e1 + e2;
        quick_two_sum(s0, e1)
    }

    /// The square root (`qd`'s `Quad::sqrt`: two Newton steps from the double one).
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        if self.0 == 0.0 {
            return Self::ZERO;
        }
        let mut iterate;
        {
            let inv_sqrt = 1.0 / self.0.sqrt();
            let left = self.0 * inv_sqrt;
            let right = self.add_accurate(-two_prod(left, left)).0 * (inv_sqrt / 2.0);
            iterate = two_sum(left, right);
        }
        {
            iterate = Self::ONE / iterate;
            let left = self.0 * iterate.0;
            let right = self.add_accurate(-two_prod(left, left)).0 * (iterate.0 / 2.0);
            iterate = two_sum(left, right);
        }
        iterate
    }
}

impl Add for Double {
    type Output = Self;
    /// `qd`'s `add_estimate`.
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        let Double(s0, e1) = two_sum(self.0, b.0);
        let s1 = self.1 + b.1;
        let e1 = e1 + s1;
        quick_two_sum(s0, e1)
    }
}

impl Neg for Double {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Double(-self.0, -self.1)
    }
}

impl Sub for Double {
    type Output = Self;
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        self + (-b)
    }
}

impl Mul for Double {
    type Output = Self;
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        let Double(p0, e1) = two_prod(self.0, b.0);
        let e1 = self.0.mul_add(b.1, e1);
        let e1 = self.1.mul_add(b.0, e1);
        quick_two_sum(p0, e1)
    }
}

impl Div for Double {
    type Output = Self;
    /// `qd`'s quotient: two correction steps.
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        let mut quotient = Double(self.0 / b.0, 0.0);
        let mut r = self.add_accurate(-(b * quotient));
        quotient.1 = r.0 / b.0;
        r = r.add_accurate(-(b * Double(quotient.1, 0.0)));
        let update = r.0 / b.0;
        quotient = quick_two_sum(quotient.0, quotient.1);
        quotient.add_accurate(Double(update, 0.0))
    }
}

impl AddAssign for Double {
    #[inline(always)]
    fn add_assign(&mut self, b: Self) {
        *self = *self + b;
    }
}

impl SubAssign for Double {
    #[inline(always)]
    fn sub_assign(&mut self, b: Self) {
        *self = *self - b;
    }
}

impl MulAssign for Double {
    #[inline(always)]
    fn mul_assign(&mut self, b: Self) {
        *self = *self * b;
    }
}

#[cfg(test)]
mod tests {
    use super::Double;
    use faer::fx128;

    fn of(q: fx128) -> Double {
        Double(q.0, q.1)
    }

    fn bits(d: Double) -> (u64, u64) {
        (d.0.to_bits(), d.1.to_bits())
    }

    /// Every operation gives `fx128`'s result bit for bit, cancellation, zeros and signs
    /// included.
    #[test]
    fn operations_match_faer_fx128_bit_for_bit() {
        let mut vals = Vec::new();
        for k in 0..400u64 {
            let (a, t) = super::super::multi::tests::draws(k);
            let q = fx128::from_f64(a) + fx128::from_f64(a * t[0] * 1e-16);
            vals.push(q);
            if k % 5 == 0 {
                vals.push(-q);
            }
        }
        vals.extend([
            fx128::ZERO,
            fx128::ONE,
            -fx128::ONE,
            fx128::from_f64(-0.0),
            fx128::from_f64(3.0),
        ]);
        for (i, &a) in vals.iter().enumerate() {
            let b = vals[(i * 7 + 3) % vals.len()];
            let c = if i % 4 == 0 { -a } else { b };
            let (da, dc) = (of(a), of(c));
            assert_eq!(bits(da + dc), bits(of(a + c)), "add {i}");
            assert_eq!(bits(da - dc), bits(of(a - c)), "sub {i}");
            assert_eq!(bits(da * dc), bits(of(a * c)), "mul {i}");
            if c.0 != 0.0 {
                assert_eq!(bits(da / dc), bits(of(a / c)), "div {i}");
            }
            if a.0 >= 0.0 {
                assert_eq!(bits(da.sqrt()), bits(of(a.sqrt())), "sqrt {i}");
            }
        }
    }
}
