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

use crate::clock::Clock;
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
        let mut sc = Scaling::identity(problem);
        let m = problem.num_vars();
        let mut row_max: Vec<Vec<f64>> = sc.d.iter().map(|d| vec![0.0; d.len()]).collect();
        for _ in 0..RUIZ_PASSES {
            for r in &mut row_max {
                r.iter_mut().for_each(|v| *v = 0.0);
            }
            for i in 1..=m {
                let si = sc.s[i - 1];
                for e in problem.entries(i) {
                    if clock.passed_entry() {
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
        for d in &mut sc.d {
            d.iter_mut().for_each(|v| *v = pow2(*v));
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

/// The power of two nearest to `v > 0` (in the logarithmic sense).
fn pow2(v: f64) -> f64 {
    if !(v > 0.0) || !v.is_finite() {
        return 1.0;
    }
    2f64.powi(v.log2().round() as i32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Block, ProblemBuilder};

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
