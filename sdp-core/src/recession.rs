//! Evidence that the optimum is approached only along a ray: no strictly feasible `Y`.
//!
//! When the dual `⟨Fᵢ, Y⟩ = cᵢ, Y ⪰ 0` has no positive definite solution, there is a
//! direction `d` with `S(d) = Σ dᵢ Fᵢ ⪰ 0`, `S(d) ≠ 0` and `cᵀd = 0` (a facial-reduction
//! certificate: every feasible `Y` has `⟨S(d), Y⟩ = cᵀd = 0`, so `Y` is singular). Then
//! `x + t d` keeps `X = Σ xᵢFᵢ − F₀ ⪰ 0` and the objective for every `t ≥ 0`, and an
//! interior-point method's iterates run off along such a `d`: `‖x‖` grows as the gap
//! closes, typically like its inverse, while `cᵀx` converges. The optimum is then often
//! not attained at all, only approached as `‖x‖ → ∞`: SDPLIB's hinf1–8 (H∞ synthesis LMIs
//! whose Lyapunov variable blows up at the optimal γ), qap5–6 and gpp100 are of this kind.
//! The answer is still correct to the tolerances, but its `x` is a point far out on the
//! ray, not a "solution" in the engineer's sense: a controller or Lyapunov matrix read
//! from it has huge, arbitrary entries.
//!
//! The solver compares the final `x` with the `x` of an earlier iterate (one whose worst
//! measure was at least [`GAP_FALL`] times the final one's) and reports a [`Recession`]
//! when `x` grew at least [`MIN_GROWTH`] times along a direction that passes both tests
//! above to [`SLOPE_TOLERANCE`] and [`EIGENVALUE_TOLERANCE`], measured on the user's data.
//! The tests are cheap to repeat: [`Recession::direction`] is in the user's `x`.
//!
//! ```
//! use sdp_core::{solve, Block, ProblemBuilder, Settings, Status};
//! // minimise x₁ subject to [x₁ 1; 1 x₂] ⪰ 0: x₁x₂ ≥ 1, so the infimum 0 is approached
//! // only as x₂ → ∞, along d = (0, 1).
//! let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 2);
//! b.set_objective(0, 1.0)?;
//! b.add_entry(1, 0, 0, 0, 1.0)?;
//! b.add_entry(2, 0, 1, 1, 1.0)?;
//! b.add_entry(0, 0, 0, 1, -1.0)?;
//! let sol = solve(&b.build()?, &Settings::default())?;
//! assert_eq!(sol.status, Status::Optimal);
//! let ray = sol.info.recession.expect("the iterates ran off along a ray");
//! assert!(ray.direction[0].abs() < 1e-3 && ray.direction[1] > 0.999);
//! assert!(ray.growth > 10.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use serde::{Deserialize, Serialize};

use crate::problem::{Block, Problem};

/// An estimated ray of `x` along which the solve's iterates ran off ([`crate::Info::recession`]).
///
/// Evidence, checked on the user's data, that the dual has no strictly feasible `Y`: with
/// `d` = [`direction`](Recession::direction), `S(d) = Σ dᵢ Fᵢ` is positive semidefinite up
/// to [`min_eigenvalue`](Recession::min_eigenvalue) (relative to `‖S(d)‖_F`) and `cᵀd` is 0
/// up to [`objective_slope`](Recession::objective_slope) (relative to `‖c‖₂`). It is an
/// estimate from two iterates, not a certificate: its accuracy is about the inverse of
/// [`growth`](Recession::growth).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recession {
    /// The unit direction `d` (length m, `‖d‖₂ = 1`) from the earlier iterate's `x` to the
    /// answer's.
    pub direction: Vec<f64>,
    /// `‖x‖₂` of the answer over `‖x‖₂` of the earlier iterate.
    pub growth: f64,
    /// How far the worst DIMACS measure fell between the two iterates (a ratio ≥
    /// [`GAP_FALL`]).
    pub gap_fall: f64,
    /// `‖x‖₂` of the answer.
    pub norm_x: f64,
    /// `λmin(S(d)) / ‖S(d)‖_F` over the blocks (≤ 0 up to rounding; 0 for an exact ray).
    pub min_eigenvalue: f64,
    /// `cᵀd / ‖c‖₂` (0 when `c = 0`).
    pub objective_slope: f64,
}

/// The earlier iterate's worst measure is at least this many times the answer's.
pub const GAP_FALL: f64 = 1e3;

/// `x` must have grown at least this many times between the two iterates. On SDPLIB
/// (measured 2026-12-20, iterates at 1e-5 and at 1e-8): hinf1–8 25–672, qap6 1,690, gpp100
/// 2.06; every problem with an interior 0.995–1.01.
pub const MIN_GROWTH: f64 = 1.5;

/// `|cᵀd| / ‖c‖₂` must be at most this. Measured as above: hinf1–8, qap6 and gpp100
/// 8e-13–1e-9; the problems with an interior 4e-6–1.5e-2.
pub const SLOPE_TOLERANCE: f64 = 1e-7;

/// `λmin(S(d)) / ‖S(d)‖_F` must be at least minus this. Measured as above with the
/// largest eigenvalue for the norm: hinf1–8, qap6 and gpp100 −4.8e-5 (hinf2) to −7e-12; the
/// problems with an interior −0.2 to −1.
pub const EIGENVALUE_TOLERANCE: f64 = 1e-3;

/// The [`Recession`] of an answer `x` whose worst measure is `final_worst`, given earlier
/// iterates' `(worst measure, x)` in the user's units in the order visited; `None` when no
/// earlier iterate is [`GAP_FALL`] times worse or the tests fail.
pub(crate) fn detect(
    problem: &Problem,
    x: &[f64],
    final_worst: f64,
    earlier: &[(f64, Vec<f64>)],
) -> Option<Recession> {
    if !(final_worst.is_finite() && x.iter().all(|v| v.is_finite())) {
        return None;
    }
    // The latest iterate at least GAP_FALL times worse: the nearest to the answer that
    // still shows the trend.
    let (worst_e, xe) = earlier
        .iter()
        .rev()
        .find(|(w, _)| w.is_finite() && *w >= GAP_FALL * final_worst.max(f64::MIN_POSITIVE))?;
    let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
    let (nx, ne) = (norm(x), norm(xe));
    if !(nx >= MIN_GROWTH * ne && nx > 0.0) {
        return None;
    }
    let mut d: Vec<f64> = x.iter().zip(xe).map(|(a, b)| a - b).collect();
    let nd = norm(&d);
    if !(nd > 0.0 && nd.is_finite()) {
        return None;
    }
    d.iter_mut().for_each(|v| *v /= nd);
    let c = problem.c();
    let nc = norm(c);
    let slope = if nc > 0.0 {
        c.iter().zip(&d).map(|(a, b)| a * b).sum::<f64>() / nc
    } else {
        0.0
    };
    if slope.abs() > SLOPE_TOLERANCE {
        return None;
    }
    let min_eigenvalue = relative_min_eigenvalue(problem, &d)?;
    if min_eigenvalue < -EIGENVALUE_TOLERANCE {
        return None;
    }
    Some(Recession {
        direction: d,
        growth: nx / ne,
        gap_fall: worst_e / final_worst.max(f64::MIN_POSITIVE),
        norm_x: nx,
        min_eigenvalue,
        objective_slope: slope,
    })
}

/// A bound on the seconds [`detect`] takes when its eigenvalue test runs: `S(d)` from the
/// nonzeros, and per dense block of order `n` a tridiagonal reduction (`4n³/3` flops),
/// counted at 1e9 flops per second (measured 2026-12-20 on the 2-core EPYC with
/// `linalg::min_eigenvalue`: 3.8e9 at order 100, 2.3e10 at 400, 3.1e10 at 1,000).
pub(crate) fn seconds_bound(problem: &Problem) -> f64 {
    let flops: f64 = problem
        .blocks()
        .iter()
        .map(|b| match b {
            Block::Psd(n) => 4.0 / 3.0 * (*n as f64).powi(3) + (*n as f64).powi(2),
            Block::Diag(n) => *n as f64,
        })
        .sum::<f64>()
        + 2.0 * problem.nnz() as f64;
    flops / 1e9
}

/// `λmin(S(d)) / ‖S(d)‖_F` with `S(d) = Σ dᵢ Fᵢ` over all blocks; `None` if `S(d) = 0`
/// (the direction moves nothing: dependent `Fᵢ`, not a ray of `X`).
fn relative_min_eigenvalue(problem: &Problem, d: &[f64]) -> Option<f64> {
    let s = crate::solution::combination(problem, d, 0.0);
    let frobenius = s.norm_fro();
    if !(frobenius > 0.0 && frobenius.is_finite()) {
        return None;
    }
    let lmin = s.min_eigenvalue();
    lmin.is_finite().then_some(lmin / frobenius)
}
