//! Automatic equilibration of the data, undone before anything is reported.
//!
//! The problem `Σ xᵢFᵢ − F₀ ⪰ 0` is replaced by the equivalent
//!
//! ```text
//! Σ x̃ᵢ F̃ᵢ − F̃₀ ⪰ 0,   F̃ᵢ = sᵢ D Fᵢ D,   F̃₀ = D F₀ D / β,   c̃ᵢ = sᵢ cᵢ / γ
//! ```
//!
//! with `D` a positive diagonal matrix (a congruence of every block, which preserves
//! semidefiniteness), `s` a positive scale for every variable and `β`, `γ` scalars. The
//! solutions map back as `x = β s ∘ x̃`, `X = β D⁻¹ X̃ D⁻¹`, `Y = γ D Ỹ D`, and both
//! objectives as `γβ` times the scaled ones.
//!
//! `D` and `s` come from a symmetric Ruiz iteration on the operator `x ↦ Σ xᵢFᵢ`: every row
//! of every block and every variable is divided by the square root of its largest entry,
//! until all are within a factor of two of one. This is what makes the paper's Theorem 1 LMI
//! in SI units (entries from 1e-13 to 1) solvable as written.

use crate::clock::{drop_later, Clock};
use crate::problem::Problem;

/// The scaling of one problem (see the [module documentation](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct Scaling {
    /// Diagonal of `D`, per block.
    pub d: Vec<Vec<f64>>,
    /// Variable scales `sᵢ`.
    pub s: Vec<f64>,
    /// Scale of `F₀`.
    pub beta: f64,
    /// Scale of `c`.
    pub gamma: f64,
}

/// Number of Ruiz passes at most.
const RUIZ_PASSES: usize = 25;

impl Scaling {
    /// The identity scaling.
    pub fn identity(problem: &Problem) -> Self {
        Scaling {
            d: problem
                .blocks()
                .iter()
                .map(|b| vec![1.0; b.dim()])
                .collect(),
            s: vec![1.0; problem.num_vars()],
            beta: 1.0,
            gamma: 1.0,
        }
    }

    /// Computes the equilibration of `problem`.
    pub fn equilibrate(problem: &Problem) -> Self {
        match Self::equilibrate_until(problem, &mut Clock::none()) {
            Some(sc) => sc,
            None => unreachable!("a clock without a deadline never passes"),
        }
    }

    /// [`Scaling::equilibrate`], or `None` as soon as `clock` has passed (one step per
    /// entry of the data).
    pub(crate) fn equilibrate_until(problem: &Problem, clock: &mut Clock) -> Option<Self> {
        // The identity and the rows' largest entries, one list of each per block: with many
        // blocks these allocations are themselves long (200,000 blocks of order 2: 7 ms on
        // the 2-core KVM machine, 2026-12-21), so the clock is read while they are made.
        let nblocks = problem.blocks().len();
        let mut d: Vec<Vec<f64>> = Vec::with_capacity(nblocks);
        let mut row_max: Vec<Vec<f64>> = Vec::with_capacity(nblocks);
        for b in problem.blocks() {
            if clock.passed() {
                drop_later((d, row_max), nblocks);
                return None;
            }
            d.push(vec![1.0; b.dim()]);
            row_max.push(vec![0.0; b.dim()]);
        }
        let m = problem.num_vars();
        let mut sc = Scaling {
            d,
            s: vec![1.0; m],
            beta: 1.0,
            gamma: 1.0,
        };
        for _ in 0..RUIZ_PASSES {
            for r in &mut row_max {
                r.iter_mut().for_each(|v| *v = 0.0);
            }
            for i in 1..=m {
                let si = sc.s[i - 1];
                for e in problem.entries(i) {
                    if clock.passed_entry() {
                        drop_later((sc, row_max), nblocks);
                        return None;
                    }
                    let d = &sc.d[e.block];
                    let v = (si * d[e.row] * d[e.col] * e.value).abs();
                    let rm = &mut row_max[e.block];
                    rm[e.row] = rm[e.row].max(v);
                    rm[e.col] = rm[e.col].max(v);
                }
            }
            let mut worst = 1.0f64;
            for (d, rm) in sc.d.iter_mut().zip(&row_max) {
                for (dk, &r) in d.iter_mut().zip(rm) {
                    if r > 0.0 && r.is_finite() {
                        *dk /= r.sqrt();
                        worst = worst.max(r.max(1.0 / r));
                    }
                }
            }
            // Variables are scaled on the data as it stands after this pass's row scaling:
            // recompute each variable's largest entry.
            for i in 1..=m {
                let si = sc.s[i - 1];
                let mut vmax = 0.0f64;
                for e in problem.entries(i) {
                    if clock.passed_entry() {
                        drop_later((sc, row_max), nblocks);
                        return None;
                    }
                    let d = &sc.d[e.block];
                    vmax = vmax.max((si * d[e.row] * d[e.col] * e.value).abs());
                }
                if vmax > 0.0 && vmax.is_finite() {
                    sc.s[i - 1] = si / vmax.sqrt();
                    worst = worst.max(vmax.max(1.0 / vmax));
                }
            }
            if worst < 2.0 {
                break;
            }
        }
        // Round every factor to a power of two so that scaling is exact in floating point.
        for k in 0..nblocks {
            if clock.passed() {
                drop_later((sc, row_max), nblocks);
                return None;
            }
            sc.d[k].iter_mut().for_each(|v| *v = pow2(*v));
        }
        sc.s.iter_mut().for_each(|v| *v = pow2(*v));
        let f0_max = problem
            .entries(0)
            .iter()
            .map(|e| (sc.d[e.block][e.row] * sc.d[e.block][e.col] * e.value).abs())
            .fold(0.0f64, f64::max);
        sc.beta = if f0_max > 0.0 { pow2(f0_max) } else { 1.0 };
        let c_max = problem
            .c()
            .iter()
            .zip(&sc.s)
            .map(|(c, s)| (c * s).abs())
            .fold(0.0f64, f64::max);
        sc.gamma = if c_max > 0.0 { pow2(c_max) } else { 1.0 };
        Some(sc)
    }
}

/// The power of two nearest to `v > 0` in the logarithmic sense, `2^round(log₂ v)` (at most
/// 2¹⁰²³); 1 for zero, negative, NaN and infinite `v`.
///
/// Read off the bits for a normal `v = 2ᵉ·f`, `1 ≤ f < 2`: `2ᵉ⁺¹` when `f ≥ √2`, else `2ᵉ`
/// (√2 is irrational, so no `f` is a tie; the `f64` nearest √2 lies above it). The same
/// powers as `2^round(log₂ v)` evaluated in `f64` wherever that logarithm is not within
/// rounding of a half; near `2ᵉ√2` with large `|e|` it is, and the bits give the nearer power
/// exactly (the test `pow2_is_the_nearest_power_in_log` checks both). At a fraction of the
/// cost of `log2` and `powi`: with 200,000 blocks the rounding of the scales took 14 ms of the
/// set-up (2026-12-21).
fn pow2(v: f64) -> f64 {
    if !(v > 0.0) || !v.is_finite() {
        return 1.0;
    }
    if !v.is_normal() {
        return 2f64.powi(v.log2().round() as i32);
    }
    const MANTISSA: u64 = (1 << 52) - 1;
    let bits = v.to_bits();
    let f = f64::from_bits((bits & MANTISSA) | (1023 << 52));
    let e = (bits >> 52) as i32 - 1023 + i32::from(f >= std::f64::consts::SQRT_2);
    if e > 1023 {
        // Beyond the largest power (`v ≥ 2¹⁰²³√2`, where `2^round(log₂ v)` is +∞).
        return 2f64.powi(1023);
    }
    f64::from_bits(((e + 1023) as u64) << 52)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Block, ProblemBuilder};

    /// [`pow2`] from the bits against `2^round(log₂ v)` in `f64` (its definition, and what
    /// it computed before 2026-12-21): on powers of two and their neighbours, on the `f64`
    /// values around `2ᵉ√2` (where the rounding turns), on 200,000 values spread
    /// log-uniformly over the normal range, and on the special values.
    #[test]
    fn pow2_is_the_nearest_power_in_log() {
        let reference = |v: f64| 2f64.powi(v.log2().round() as i32);
        let mut values = Vec::new();
        for e in -1022..=1023 {
            let p = 2f64.powi(e);
            let r = p * std::f64::consts::SQRT_2;
            for x in [p, r] {
                let b = x.to_bits();
                values.extend((b - 3..=b + 3).map(f64::from_bits));
            }
        }
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            values.push(2f64.powf(-1020.0 + 2040.0 * u));
        }
        let (mut checked, mut ties) = (0, 0);
        let top = 2f64.powi(1023) * std::f64::consts::SQRT_2;
        for v in values.into_iter().filter(|v| v.is_normal() && *v < top) {
            let p = pow2(v);
            // A power of two, with v/p in [1/√2, √2): the exact rule (`v/p` is exact, and
            // squaring keeps the side of 2 and of 1/2 for every `f64` near √2 and 1/√2).
            assert_eq!(p.to_bits() & ((1 << 52) - 1), 0, "v = {v:e}");
            let q = v / p;
            assert!((0.5..2.0).contains(&(q * q)), "v = {v:e}, p = {p:e}");
            // `round(log₂ v)` in `f64` agrees where its `log₂` is not within rounding of a
            // half (near 2ᵉ√2 with |e| large the `f64` logarithm is a tie, rounded away
            // from zero: the bits decide better).
            if (v.log2().fract().abs() - 0.5).abs() > 1e-9 {
                assert_eq!(p, reference(v), "v = {v:e}");
                checked += 1;
            } else {
                ties += 1;
            }
        }
        // Only the values built next to 2ᵉ√2 can be ties (7 per exponent).
        assert!(checked > 200_000 && ties <= 7 * 2046, "{checked} {ties}");
        assert_eq!(pow2(f64::MAX), 2f64.powi(1023));
        assert_eq!(pow2(top), 2f64.powi(1023));
        assert_eq!(pow2(5e-324), reference(5e-324));
        for v in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(pow2(v), 1.0);
        }
    }

    #[test]
    fn badly_scaled_rows_are_equalised() {
        // F1 = diag(1, 1e-12): the second row should be scaled up by ~1e6.
        let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 1);
        b.set_objective(0, 1.0).unwrap();
        b.add_entry(1, 0, 0, 0, 1.0).unwrap();
        b.add_entry(1, 0, 1, 1, 1e-12).unwrap();
        b.add_entry(1, 0, 0, 1, 1e-6).unwrap();
        let p = b.build().unwrap();
        let s = Scaling::equilibrate(&p);
        let scaled: Vec<f64> = p
            .entries(1)
            .iter()
            .map(|e| s.s[0] * s.d[0][e.row] * s.d[0][e.col] * e.value)
            .collect();
        for v in scaled {
            assert!((0.25..=4.0).contains(&v.abs()), "{v}");
        }
    }
}
