//! `N`-component floating-point expansions ("triple-double" for `N = 3`, "quad-double" for
//! `N = 4`): a value is the unevaluated sum of `N` doubles, about `53·N` significant bits.
//!
//! Every operation forms the exact sum of its terms (error-free `two_sum` / `two_prod`) as
//! a nonoverlapping expansion (Shewchuk's grow-expansion with zero elimination) and rounds
//! that to `N` components by repeated approximation and exact subtraction: slow, but correct
//! by construction. The end game's rerun was written with it (quad-double); it now runs in
//! [`super::triple::Triple`], and this is the tests' exact reference for those formulas.

use super::triple::{two_prod, two_sum};
use std::ops::{Add, Mul, Neg, Sub};

/// An `N`-component expansion, largest component first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Multi<const N: usize>(pub [f64; N]);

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

#[cfg(test)]
pub(super) mod tests {
    use super::Multi;

    type Q = Multi<4>;

    /// Reproducible draws for test values: a magnitude `a` between 1e-3 and 1e3 (by `k`) and
    /// three uniform numbers in (−½, ½) to scale its tail with.
    pub(in crate::refine) fn draws(k: u64) -> (f64, [f64; 3]) {
        let mut s = k.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let a = next() * 10f64.powi((k % 7) as i32 - 3);
        (a, [next(), next(), next()])
    }

    /// A reproducible value with a full quad-double tail.
    fn sample(k: u64) -> Q {
        let (a, t) = draws(k);
        Q::from_f64(a)
            + Q::from_f64(a * t[0] * 1e-16)
            + Q::from_f64(a * t[1] * 1e-33)
            + Q::from_f64(a * t[2] * 1e-49)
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
            let abc = a.hi().abs() * (b.hi().abs() + c.hi().abs());
            assert!(
                rel_to(a * (b + c), a * b + a * c, abc) < 1e-62,
                "distributive {k}"
            );
            // (a + b)·(a − b) = a² − b², exactly enough.
            let sq = (a + b) * (a - b);
            assert!(rel(sq, a * a - b * b) < 1e-60, "product {k}");
            let scale = a.hi().abs() + (b.hi() * c.hi()).abs();
            assert!(rel_to(a.madd(b, c), a + b * c, scale) < 1e-62, "madd {k}");
        }
    }
}
