//! `N`-component floating-point expansions ("triple-double" for `N = 3`, "quad-double" for
//! `N = 4`): a value is the unevaluated sum of `N` doubles, about `53·N` significant bits.
//!
//! Every operation forms the exact sum of its terms (error-free `two_sum` / `two_prod`) as
//! a nonoverlapping expansion (Shewchuk's grow-expansion with zero elimination) and rounds
//! that to `N` components by repeated approximation and exact subtraction. This is slower
//! than the QD library's hand-scheduled formulas but correct by construction, which is what
//! the end game on small problems needs: its cost is negligible there.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// An `N`-component expansion, largest component first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Multi<const N: usize>(pub [f64; N]);

/// `a + b` exactly, as `(s, e)` with `s = fl(a + b)`.
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `a · b` exactly, as `(p, e)` with `p = fl(a · b)` (needs a fused multiply-add).
#[inline(always)]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// Most terms one operation adds up (a multiply-add of two 4-expansions onto a third, and
/// the subtractions of the rounding): the expansion never has more components than terms.
const CAP: usize = 48;

/// A nonoverlapping expansion in increasing magnitude, with no zero components.
struct Expansion {
    e: [f64; CAP],
    len: usize,
}

impl Expansion {
    /// The empty expansion (value 0).
    #[inline(always)]
    fn new() -> Self {
        Expansion {
            e: [0.0; CAP],
            len: 0,
        }
    }

    /// Adds `b` exactly (grow-expansion with zero elimination; the result has at most one
    /// component more).
    #[inline(always)]
    fn grow(&mut self, b: f64) {
        let mut q = b;
        let mut k = 0;
        for i in 0..self.len {
            let (s, h) = two_sum(q, self.e[i]);
            q = s;
            if h != 0.0 {
                self.e[k] = h;
                k += 1;
            }
        }
        if q != 0.0 && k < CAP {
            self.e[k] = q;
            k += 1;
        }
        self.len = k;
    }

    /// The components summed from the smallest: within a few units in the last place.
    #[inline(always)]
    fn approx(&self) -> f64 {
        self.e[..self.len].iter().fold(0.0, |s, &v| s + v)
    }

    /// Rounded to `N` components: each the approximate value of what the previous ones
    /// leave (subtracted exactly), then one renormalising sweep.
    #[inline(always)]
    fn round<const N: usize>(mut self) -> Multi<N> {
        let mut out = [0.0; N];
        for o in out.iter_mut() {
            if self.len == 0 {
                break;
            }
            let s = self.approx();
            if !s.is_finite() {
                let mut r = [0.0; N];
                r[0] = s;
                return Multi(r);
            }
            *o = s;
            self.grow(-s);
        }
        for k in (1..N).rev() {
            let (s, e) = two_sum(out[k - 1], out[k]);
            out[k - 1] = s;
            out[k] = e;
        }
        Multi(out)
    }

    /// Adds the exact product `a · b` of two expansions, keeping the products of total
    /// order below `N − 1` exactly and those of order `N − 1` rounded (order `≥ N` dropped:
    /// below the last component).
    #[inline(always)]
    fn add_product<const N: usize>(&mut self, a: &Multi<N>, b: &Multi<N>) {
        for i in 0..N {
            for j in 0..N - i {
                if i + j + 1 < N {
                    let (p, e) = two_prod(a.0[i], b.0[j]);
                    self.grow(p);
                    self.grow(e);
                } else {
                    self.grow(a.0[i] * b.0[j]);
                }
            }
        }
    }
}

impl<const N: usize> Multi<N> {
    /// Zero.
    pub const ZERO: Self = Multi([0.0; N]);

    /// One.
    pub const ONE: Self = {
        let mut a = [0.0; N];
        a[0] = 1.0;
        Multi(a)
    };

    /// The expansion of one double.
    #[inline(always)]
    pub fn from_f64(v: f64) -> Self {
        let mut a = [0.0; N];
        a[0] = v;
        Multi(a)
    }

    /// The leading component (the value rounded to `f64`, to within an ulp).
    #[inline(always)]
    pub fn hi(self) -> f64 {
        self.0[0]
    }

    /// `self + a · b` with a single rounding.
    #[inline(always)]
    pub fn madd(self, a: Self, b: Self) -> Self {
        let mut e = Expansion::new();
        for &v in self.0.iter().rev() {
            e.grow(v);
        }
        e.add_product(&a, &b);
        e.round()
    }

    /// `self + v · b` for a double `v`, with a single rounding.
    #[inline(always)]
    pub fn madd_f64(self, v: f64, b: Self) -> Self {
        let mut e = Expansion::new();
        for &c in self.0.iter().rev() {
            e.grow(c);
        }
        for (k, &c) in b.0.iter().enumerate() {
            if k + 1 < N {
                let (p, q) = two_prod(v, c);
                e.grow(p);
                e.grow(q);
            } else {
                e.grow(v * c);
            }
        }
        e.round()
    }

    /// `1 / self` by Newton's method from the double reciprocal (each step doubles the
    /// digits: 53, 106, 212).
    fn recip(self) -> Self {
        let mut r = Self::from_f64(1.0 / self.0[0]);
        for _ in 0..N.div_ceil(2) + 1 {
            // r ← r + r (1 − self · r)
            let res = Self::ONE.madd(-self, r);
            r = r.madd(r, res);
        }
        r
    }

    /// The square root, by Newton's method on `1/√a` from the double value.
    pub fn sqrt(self) -> Self {
        if self.0[0] <= 0.0 {
            return Self::from_f64(if self.0[0] == 0.0 { 0.0 } else { f64::NAN });
        }
        // x ← x + x (1 − a x²) / 2 converges to 1/√a; √a = a x, corrected once.
        let half = Self::from_f64(0.5);
        let mut x = Self::from_f64(1.0 / self.0[0].sqrt());
        for _ in 0..N.div_ceil(2) + 1 {
            let ax2 = self * x * x;
            let res = Self::ONE - ax2;
            x = x.madd(x * half, res);
        }
        let s = self * x;
        // s + (a − s²) x / 2
        let res = self.madd(-s, s);
        s.madd(res * x, half)
    }
}

impl<const N: usize> Add for Multi<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        let mut e = Expansion::new();
        for &v in self.0.iter().rev() {
            e.grow(v);
        }
        for &v in b.0.iter().rev() {
            e.grow(v);
        }
        e.round()
    }
}

impl<const N: usize> Neg for Multi<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Multi(self.0.map(|v| -v))
    }
}

impl<const N: usize> Sub for Multi<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        self + (-b)
    }
}

impl<const N: usize> Mul for Multi<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        let mut e = Expansion::new();
        e.add_product(&self, &b);
        e.round()
    }
}

impl<const N: usize> Div for Multi<N> {
    type Output = Self;
    /// `a / b = a · (1/b)`, corrected once: `q + (a − b q) / b`.
    fn div(self, b: Self) -> Self {
        let r = b.recip();
        let q = self * r;
        let res = self.madd(-b, q);
        q.madd(res, r)
    }
}

impl<const N: usize> AddAssign for Multi<N> {
    #[inline(always)]
    fn add_assign(&mut self, b: Self) {
        *self = *self + b;
    }
}

impl<const N: usize> SubAssign for Multi<N> {
    #[inline(always)]
    fn sub_assign(&mut self, b: Self) {
        *self = *self - b;
    }
}

impl<const N: usize> MulAssign for Multi<N> {
    #[inline(always)]
    fn mul_assign(&mut self, b: Self) {
        *self = *self * b;
    }
}

#[cfg(test)]
mod tests {
    use super::Multi;

    type Q = Multi<4>;

    /// A reproducible value with a full quad-double tail.
    fn sample(k: u64) -> Q {
        let mut s = k.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let a = next() * 10f64.powi((k % 7) as i32 - 3);
        Q::from_f64(a)
            + Q::from_f64(a * next() * 1e-16)
            + Q::from_f64(a * next() * 1e-33)
            + Q::from_f64(a * next() * 1e-49)
    }

    /// `|a − b|` relative to `|b|`, in doubles (the difference is exact enough).
    fn rel(a: Q, b: Q) -> f64 {
        rel_to(a, b, b.hi().abs())
    }

    /// `|a − b| / scale`.
    fn rel_to(a: Q, b: Q, scale: f64) -> f64 {
        let d = a - b;
        (d.0.iter().sum::<f64>()).abs() / scale
    }

    #[test]
    fn field_identities_hold_to_quad_double_precision() {
        for k in 0..200 {
            let (a, b, c) = (sample(k), sample(k + 1000), sample(k + 2000));
            let ab = a.hi().abs() + b.hi().abs();
            assert!(rel_to((a + b) - b, a, ab) < 1e-62, "add {k}");
            assert!(rel((a * b) / b, a) < 1e-60, "div {k}");
            let abc = a.hi().abs() * (b.hi().abs() + c.hi().abs());
            assert!(
                rel_to(a * (b + c), a * b + a * c, abc) < 1e-62,
                "distributive {k}"
            );
            let s = (a * a).sqrt();
            let abs = if a.hi() < 0.0 { -a } else { a };
            assert!(rel(s, abs) < 1e-60, "sqrt {k}");
            let scale = a.hi().abs() + (b.hi() * c.hi()).abs();
            assert!(rel_to(a.madd(b, c), a + b * c, scale) < 1e-62, "madd {k}");
        }
    }

    #[test]
    fn one_third_has_212_bits() {
        let third = Q::ONE / Q::from_f64(3.0);
        let back = third * Q::from_f64(3.0) - Q::ONE;
        assert!(back.0.iter().sum::<f64>().abs() < 1e-63);
        assert_eq!(Q::from_f64(2.0).sqrt().hi(), 2f64.sqrt());
    }
}
