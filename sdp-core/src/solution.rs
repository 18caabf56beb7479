//! What a solve returns: status, point, objectives, DIMACS errors and certificates.

use crate::problem::{Block, Problem};
use faer::Mat;
use serde::{Deserialize, Serialize};

/// Outcome of a solve. Never [`Status::Optimal`] unless every tolerance holds in the
/// user's units.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Relative gap, primal and dual infeasibility all within the tolerances, measured on
    /// the data as given (not the internally scaled copy).
    Optimal,
    /// No `x` makes `Σ xᵢFᵢ − F₀ ⪰ 0`. [`Solution::certificate`] holds `Y ⪰ 0` with
    /// `⟨Fᵢ,Y⟩ = 0` for all i and `⟨F₀,Y⟩ = 1`.
    PrimalInfeasible,
    /// The dual has no feasible `Y` (the primal is unbounded if feasible).
    /// [`Solution::certificate`] holds `x` with `Σ xᵢFᵢ ⪰ 0` and `cᵀx = −1`.
    DualInfeasible,
    /// The iterates stalled with every measure below `tol_reduced` (1e-6 by default) but
    /// not all below the tolerances; like CSDP's partial success.
    ReducedAccuracy,
    /// The iteration limit was reached first.
    MaxIterations,
    /// The time limit was reached first, or would have been by the next iteration (one
    /// expected to end more than 5 % past it is not started). The best iterate is returned;
    /// its DIMACS errors say how accurate it is (it may meet `tol_reduced`).
    TimeLimit,
    /// The method broke down (Schur complement not factorable, no progress possible)
    /// before any of the above could be claimed.
    NumericalError,
}

impl Status {
    /// The snake-case name used in JSON and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Status::Optimal => "optimal",
            Status::PrimalInfeasible => "primal_infeasible",
            Status::DualInfeasible => "dual_infeasible",
            Status::ReducedAccuracy => "reduced_accuracy",
            Status::MaxIterations => "max_iterations",
            Status::TimeLimit => "time_limit",
            Status::NumericalError => "numerical_error",
        }
    }

    /// Process exit code for `lmi solve`: 0 for optimal, a distinct non-zero code otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            Status::Optimal => 0,
            Status::PrimalInfeasible => 10,
            Status::DualInfeasible => 11,
            Status::ReducedAccuracy => 12,
            Status::MaxIterations => 13,
            Status::TimeLimit => 14,
            Status::NumericalError => 15,
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The value of one block of a block-diagonal matrix.
#[derive(Clone, Debug, PartialEq)]
pub enum BlockValue {
    /// A dense symmetric block.
    Dense(Mat<f64>),
    /// The diagonal of a diagonal (LP) block.
    Diag(Vec<f64>),
}

impl BlockValue {
    /// Entry `(i, j)` of the block (0 off the diagonal of a diagonal block); NaN outside
    /// the block.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        match self {
            BlockValue::Dense(m) if i < m.nrows() && j < m.ncols() => m[(i, j)],
            BlockValue::Dense(_) => f64::NAN,
            BlockValue::Diag(d) => match d.get(i) {
                Some(v) if i == j => *v,
                Some(_) if j < d.len() => 0.0,
                _ => f64::NAN,
            },
        }
    }

    /// The smallest eigenvalue of the block (`+∞` for an empty block, NaN if the
    /// eigen-solver fails).
    pub fn min_eigenvalue(&self) -> f64 {
        match self {
            BlockValue::Dense(m) => crate::linalg::min_eigenvalue(m.as_ref()),
            BlockValue::Diag(d) => d.iter().copied().fold(f64::INFINITY, f64::min),
        }
    }
}

/// A block-diagonal symmetric matrix with the problem's block structure.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockMatrix {
    /// One value per block, in the order of [`Problem::blocks`].
    pub blocks: Vec<BlockValue>,
}

impl BlockMatrix {
    /// The zero matrix with this block structure.
    ///
    /// # Panics
    /// When the blocks cannot be allocated (as `vec!` does); a solve's structure is checked
    /// against the memory limit before it allocates (`crate::memory`).
    pub fn zeros(structure: &[Block]) -> Self {
        BlockMatrix {
            blocks: structure
                .iter()
                .map(|b| match *b {
                    Block::Psd(n) => BlockValue::Dense(Mat::zeros(n, n)),
                    Block::Diag(n) => BlockValue::Diag(vec![0.0; n]),
                })
                .collect(),
        }
    }

    /// `⟨F_matrix, self⟩ = tr(F_matrix · self)` for the problem's sparse `F_matrix`; NaN
    /// when `matrix > m` or `self` does not have the problem's block structure.
    pub fn inner_with(&self, problem: &Problem, matrix: usize) -> f64 {
        if matrix > problem.num_vars() {
            return f64::NAN;
        }
        problem
            .entries(matrix)
            .iter()
            .map(|e| {
                let v = self
                    .blocks
                    .get(e.block)
                    .map_or(f64::NAN, |b| b.get(e.row, e.col));
                if e.row == e.col {
                    e.value * v
                } else {
                    2.0 * e.value * v
                }
            })
            .sum()
    }

    /// Whether the blocks have these kinds and sizes.
    pub fn has_structure(&self, structure: &[Block]) -> bool {
        self.blocks.len() == structure.len()
            && self
                .blocks
                .iter()
                .zip(structure)
                .all(|(v, b)| match (v, b) {
                    (BlockValue::Dense(m), Block::Psd(n)) => m.nrows() == *n && m.ncols() == *n,
                    (BlockValue::Diag(d), Block::Diag(n)) => d.len() == *n,
                    _ => false,
                })
    }

    /// The smallest eigenvalue over all blocks.
    pub fn min_eigenvalue(&self) -> f64 {
        self.blocks
            .iter()
            .map(BlockValue::min_eigenvalue)
            .fold(f64::INFINITY, f64::min)
    }

    /// Frobenius norm.
    pub fn norm_fro(&self) -> f64 {
        self.blocks
            .iter()
            .map(|b| match b {
                BlockValue::Dense(m) => m.squared_norm_l2(),
                BlockValue::Diag(d) => d.iter().map(|v| v * v).sum(),
            })
            .sum::<f64>()
            .sqrt()
    }
}

/// `Σᵢ xᵢ Fᵢ − F₀` as a block matrix (the primal slack `X` of SDPA form), each entry summed
/// as if in twice the working precision (each product split exactly by an FMA, the sum
/// carried with its rounding errors) and then rounded: the slack a [`Solution`] returns, to
/// the last bit. `x` should have length m; missing entries count as 0 and extra ones are
/// ignored.
pub fn primal_slack(problem: &Problem, x: &[f64]) -> BlockMatrix {
    exact_slack(problem, x).0
}

/// A sum of products `Σ aᵢ bᵢ` carried as if in twice the working precision (Ogita, Rump and
/// Oishi's `Dot2`: each product split exactly by an FMA, the sum carried with its rounding
/// errors), for the objective and the slack of an answer.
#[derive(Clone, Copy, Default)]
pub(crate) struct Dot2 {
    sum: f64,
    err: f64,
}

impl Dot2 {
    /// Adds `a · b`.
    #[inline]
    pub(crate) fn add_product(&mut self, a: f64, b: f64) {
        let p = a * b;
        let e = a.mul_add(b, -p);
        let t = self.sum + p;
        let z = t - self.sum;
        self.err += (self.sum - (t - z)) + (p - z) + e;
        self.sum = t;
    }

    /// The sum rounded to `f64`, and what the rounding left out.
    pub(crate) fn rounded(self) -> (f64, f64) {
        let v = self.sum + self.err;
        let z = v - self.sum;
        (v, (self.sum - (v - z)) + (self.err - z))
    }
}

/// `Σ aᵢ bᵢ` as accurately as if computed in twice the working precision and then rounded
/// ([`Dot2`]).
pub(crate) fn compensated_dot(a: &[f64], b: &[f64]) -> f64 {
    let mut d = Dot2::default();
    for (x, y) in a.iter().zip(b) {
        d.add_product(*x, *y);
    }
    d.rounded().0
}

/// What an answer's dual `Y` and slack `X` give on the user's data, each inner product
/// summed as if in twice the working precision ([`Dot2`]) and then rounded:
/// `(‖(⟨Fᵢ,Y⟩ − cᵢ)ᵢ‖₂, ⟨F₀,Y⟩, ⟨X,Y⟩)`, the numerators of DIMACS errors 1 and 6 and the
/// dual objective of error 5, for the matrices returned rather than for the iterate they
/// were mapped from (see `ipm::finish`). NaN where `Y` or `X` lacks the problem's
/// structure.
pub(crate) fn answer_products(
    problem: &Problem,
    dual: &BlockMatrix,
    slack: &BlockMatrix,
) -> (f64, f64, f64) {
    if !(dual.has_structure(problem.blocks()) && slack.has_structure(problem.blocks())) {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let inner_f = |matrix: usize, minus: f64| {
        let mut d = Dot2::default();
        for e in problem.entries(matrix) {
            let w = if e.row == e.col { 1.0 } else { 2.0 };
            d.add_product(w * e.value, dual.blocks[e.block].get(e.row, e.col));
        }
        d.add_product(-1.0, minus);
        d.rounded().0
    };
    let residual = (1..=problem.num_vars())
        .map(|i| inner_f(i, problem.c()[i - 1]).powi(2))
        .sum::<f64>()
        .sqrt();
    let dual_objective = inner_f(0, 0.0);
    let mut xy = Dot2::default();
    for (a, b) in slack.blocks.iter().zip(&dual.blocks) {
        match (a, b) {
            (BlockValue::Dense(a), BlockValue::Dense(b)) => {
                for j in 0..a.ncols() {
                    for i in 0..a.nrows() {
                        xy.add_product(a[(i, j)], b[(i, j)]);
                    }
                }
            }
            (BlockValue::Diag(a), BlockValue::Diag(b)) => {
                for (u, v) in a.iter().zip(b) {
                    xy.add_product(*u, *v);
                }
            }
            _ => return (f64::NAN, f64::NAN, f64::NAN),
        }
    }
    (residual, dual_objective, xy.rounded().0)
}

/// `Σ xᵢ Fᵢ + f₀ F₀` (entries added in the order of the data).
pub(crate) fn combination(problem: &Problem, x: &[f64], f0: f64) -> BlockMatrix {
    let mut out = BlockMatrix::zeros(problem.blocks());
    let mut add = |matrix: usize, scale: f64| {
        for e in problem.entries(matrix) {
            let v = scale * e.value;
            match &mut out.blocks[e.block] {
                BlockValue::Dense(m) => {
                    m[(e.row, e.col)] += v;
                    if e.row != e.col {
                        m[(e.col, e.row)] += v;
                    }
                }
                BlockValue::Diag(d) => d[e.row] += v,
            }
        }
    };
    if f0 != 0.0 {
        add(0, f0);
    }
    for (i, &xi) in x.iter().take(problem.num_vars()).enumerate() {
        if xi != 0.0 {
            add(i + 1, xi);
        }
    }
    out
}

/// `X = Σ xᵢ Fᵢ − F₀` with every entry summed as if in twice the working precision (each
/// product split exactly by an FMA, each sum carried with its rounding error) and then
/// rounded, and `‖Σ xᵢ Fᵢ − F₀ − X‖_F` of that rounding (the third DIMACS measure's
/// numerator for the `X` returned): the slack an answer's `x` makes, to the last bit.
///
/// Why: the iterate's own slack can differ from the one its rounded `x` makes by far more
/// than the tolerance when `x` is huge, and plain sums cannot see it. On a problem whose `x`
/// reached 7e24 (along a ray; `F₀` entries up to 3.5e14) the iterations' residual was
/// 1.3e-18 of `1 + ‖F₀‖max` and the iterate's slack positive definite, while the exact
/// `Σ xᵢFᵢ − F₀` of the returned `x` has an eigenvalue of −5.7e8, 1.6e-6 of
/// `1 + ‖F₀‖max` (a probe with problems of known answer, 2026-12-20): the answer was called
/// `optimal`.
pub(crate) fn exact_slack(problem: &Problem, x: &[f64]) -> (BlockMatrix, f64) {
    // Per block, the lower triangle (or the diagonal) as compensated sums.
    let mut acc: Vec<(usize, Vec<Dot2>)> = problem
        .blocks()
        .iter()
        .map(|b| match *b {
            Block::Psd(n) => (n, vec![Dot2::default(); n * n]),
            Block::Diag(n) => (0, vec![Dot2::default(); n]),
        })
        .collect();
    let mut add_matrix = |matrix: usize, scale: f64| {
        for e in problem.entries(matrix) {
            let (n, sums) = &mut acc[e.block];
            let (r, c) = (e.row.max(e.col), e.row.min(e.col));
            let k = if *n == 0 { r } else { c * *n + r };
            sums[k].add_product(scale, e.value);
        }
    };
    add_matrix(0, -1.0);
    for (i, &xi) in x.iter().take(problem.num_vars()).enumerate() {
        if xi != 0.0 {
            add_matrix(i + 1, xi);
        }
    }
    let mut residual2 = 0.0f64;
    let blocks = acc
        .iter()
        .zip(problem.blocks())
        .map(|((n, sums), b)| match *b {
            Block::Psd(_) => {
                let n = *n;
                let mut m = Mat::<f64>::zeros(n, n);
                for c in 0..n {
                    for r in c..n {
                        let (v, rest) = sums[c * n + r].rounded();
                        m[(r, c)] = v;
                        m[(c, r)] = v;
                        residual2 += if r == c {
                            rest * rest
                        } else {
                            2.0 * rest * rest
                        };
                    }
                }
                BlockValue::Dense(m)
            }
            Block::Diag(_) => BlockValue::Diag(
                sums.iter()
                    .map(|d| {
                        let (v, rest) = d.rounded();
                        residual2 += rest * rest;
                        v
                    })
                    .collect(),
            ),
        })
        .collect();
    (BlockMatrix { blocks }, residual2.sqrt())
}

/// A certificate of infeasibility, in SDPA's convention; check it with
/// [`Certificate::violation`].
#[derive(Clone, Debug, PartialEq)]
pub enum Certificate {
    /// `Y ⪰ 0` with `⟨Fᵢ,Y⟩ = 0` (i ≥ 1) and `⟨F₀,Y⟩ = 1`: the primal is infeasible.
    PrimalInfeasible {
        /// The dual ray.
        y: BlockMatrix,
    },
    /// `x` with `Σ xᵢFᵢ ⪰ 0` and `cᵀx = −1`: the dual is infeasible.
    DualInfeasible {
        /// The primal ray.
        x: Vec<f64>,
    },
}

impl Certificate {
    /// How far the certificate is from exact, relative to the data (`+∞` when it does not
    /// have the problem's sizes): for a primal
    /// certificate `max(maxᵢ |⟨Fᵢ,Y⟩| / ‖Fᵢ‖, max(0, −λmin(Y)) + r)` after normalising
    /// `⟨F₀,Y⟩ = 1`, with `r` the rounding of the computed eigenvalue
    /// ([`EIGENVALUE_ROUNDING`]); for a dual one `max(0, −λmin(Σ xᵢFᵢ)) / Σ|xᵢ|‖Fᵢ‖` after normalising
    /// `cᵀx = −1`.
    ///
    /// Infinite when the normalising value `⟨F₀,Y⟩` (or `−cᵀx`) is not positive, or not
    /// positive beyond the rounding of its own sum: it must exceed [`SIGN_DETERMINED`] `· k · ε`
    /// times the sum of the magnitudes of its `k` terms. A certificate rests on the sign of
    /// that value, and a sum whose terms cancel to within their rounding has no sign the
    /// arithmetic can vouch for. Found by a probe of random problems with known answers: a
    /// feasible one with `F₀` entries up to 6.8e10, whose "certificate" had `⟨F₀,Y⟩ = 1.09` against
    /// terms summing to 3.2e16 in magnitude (a ratio of 3e-17), was declared primal
    /// infeasible; SDPLIB's infp1 has a ratio of 0.61.
    pub fn violation(&self, problem: &Problem) -> f64 {
        match self {
            Certificate::PrimalInfeasible { y } if !y.has_structure(problem.blocks()) => {
                f64::INFINITY
            }
            Certificate::DualInfeasible { x } if x.len() != problem.num_vars() => f64::INFINITY,
            Certificate::PrimalInfeasible { y } => {
                let terms = problem.entries(0);
                let (t, magnitude) = terms.iter().fold((0.0, 0.0), |(t, mag), e| {
                    let w = if e.row == e.col { 1.0 } else { 2.0 };
                    let p = w * e.value * y.blocks[e.block].get(e.row, e.col);
                    (t + p, mag + p.abs())
                });
                if !sign_determined(t, magnitude, terms.len()) {
                    return f64::INFINITY;
                }
                // The cone term with the rounding of its own eigenvalue: a `Y` far larger
                // than `⟨F₀,Y⟩` has a computed λmin that `f64` cannot tell from 0 to the
                // tolerance (the honesty fuzz, 2026-12-21: `Y` entries of 1e12 against
                // `⟨F₀,Y⟩ = 1`, λmin −2.4e-5 by one computation and ≈ 0 by another, both
                // within the 3e-4 rounding leaves there), and such a certificate is not one
                // the caller can check. SDPLIB's infp1: ‖Y‖_F / ⟨F₀,Y⟩ = 0.19, a term of 5e-15.
                let order: usize = problem.blocks().iter().map(|b| b.dim()).sum();
                let rounding =
                    EIGENVALUE_ROUNDING * (order as f64 + 2.0) * f64::EPSILON * y.norm_fro();
                let mut worst = ((-y.min_eigenvalue()).max(0.0) + rounding) / t;
                for i in 1..=problem.num_vars() {
                    let norm = entry_norm(problem, i).max(f64::MIN_POSITIVE);
                    worst = worst.max((y.inner_with(problem, i) / t).abs() / norm);
                }
                worst
            }
            Certificate::DualInfeasible { x } => {
                let (t, magnitude) = x
                    .iter()
                    .zip(problem.c())
                    .fold((0.0, 0.0), |(t, mag), (a, b)| {
                        (t - a * b, mag + (a * b).abs())
                    });
                if !sign_determined(t, magnitude, x.len()) {
                    return f64::INFINITY;
                }
                // Σ xᵢ Fᵢ itself, not X + F₀: with a large F₀ the difference would lose
                // Σ xᵢ Fᵢ to cancellation (entries of 1e308 made a wrong ray pass).
                let s = combination(problem, x, 0.0);
                let scale: f64 = x
                    .iter()
                    .enumerate()
                    .map(|(i, xi)| xi.abs() * entry_norm(problem, i + 1))
                    .sum::<f64>()
                    .max(f64::MIN_POSITIVE);
                (-s.min_eigenvalue() / scale).max(0.0)
            }
        }
    }
}

/// The rounding [`Certificate::violation`] allows a computed smallest eigenvalue of `Y`:
/// `EIGENVALUE_ROUNDING · (n + 2) · ε · ‖Y‖_F` for total order `n`, added to the cone term.
pub const EIGENVALUE_ROUNDING: f64 = 4.0;

/// See [`Certificate::violation`]: a certificate's normalising value must exceed this many
/// times `k · ε` times the magnitude of its `k` terms (the rounding of a sum of `k` terms is
/// at most about `k · ε` of that magnitude).
pub const SIGN_DETERMINED: f64 = 100.0;

/// Whether the sum `value` of `terms` terms whose magnitudes sum to `magnitude` is positive
/// beyond its rounding ([`SIGN_DETERMINED`]).
fn sign_determined(value: f64, magnitude: f64, terms: usize) -> bool {
    value > 0.0 && value > SIGN_DETERMINED * terms as f64 * f64::EPSILON * magnitude
}

/// Frobenius norm of the sparse `F_matrix`.
pub(crate) fn entry_norm(problem: &Problem, matrix: usize) -> f64 {
    problem
        .entries(matrix)
        .iter()
        .map(|e| {
            if e.row == e.col {
                e.value * e.value
            } else {
                2.0 * e.value * e.value
            }
        })
        .sum::<f64>()
        .sqrt()
}

/// Diagnostics of a solve, with public fields (after Clarabel's `DefaultInfo`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Info {
    /// Interior-point iterations taken.
    pub iterations: usize,
    /// Wall-clock seconds spent in the solve (set-up, scaling and iterations).
    pub solve_seconds: f64,
    /// The six DIMACS error measures, in the user's units. With the SDPA pair mapped to the
    /// standard form `min ⟨C,Y⟩, 𝒜(Y) = b` (`C = −F₀`, `b = c`, dual slack `X`):
    /// 1. `‖𝒜(Y) − c‖₂ / (1 + ‖c‖∞)`, 2. `max(0, −λmin(Y)) / (1 + ‖c‖∞)`,
    /// 3. `‖Σxᵢ Fᵢ − F₀ − X‖_F / (1 + ‖F₀‖max)`, 4. `max(0, −λmin(X)) / (1 + ‖F₀‖max)`,
    /// 5. `(cᵀx − ⟨F₀,Y⟩) / (1 + |cᵀx| + |⟨F₀,Y⟩|)` (signed), 6. `⟨X,Y⟩ / (1 + |cᵀx| +
    /// |⟨F₀,Y⟩|)`.
    ///
    /// Each is measured on the `x`, `X` and `Y` the solution returns, on the data as given,
    /// with the inner products summed as if in twice the working precision. `optimal` means
    /// errors 1, 3, |5| and |6| within their tolerances and 2 and 4 within 1e-8.
    pub dimacs: [f64; 6],
    /// Relative duality gap: the larger of DIMACS errors 5 and 6 in magnitude,
    /// `max(|cᵀx − ⟨F₀,Y⟩|, |⟨X,Y⟩|) / (1 + |cᵀx| + |⟨F₀,Y⟩|)`, of the answer returned.
    pub rel_gap: f64,
    /// Relative primal infeasibility (SDPA dual side), DIMACS error 1:
    /// `‖𝒜(Y) − c‖₂ / (1 + ‖c‖∞)` of the `Y` returned.
    pub rel_primal_infeasibility: f64,
    /// Relative dual infeasibility (SDPA primal side), DIMACS error 3:
    /// `‖Σxᵢ Fᵢ − F₀ − X‖_F / (1 + ‖F₀‖max)` of the `x` and `X` returned (the rounding of `X`).
    pub rel_dual_infeasibility: f64,
    /// Final barrier parameter `⟨X,Y⟩ / n`.
    pub mu: f64,
    /// Times the Schur complement needed regularisation or an LDLᵀ fallback.
    pub schur_fallbacks: usize,
    /// Where the time went, by phase of the iterations.
    #[serde(default)]
    pub phases: PhaseTimes,
    /// Whether the solve started from a warm start ([`crate::solve_from`]) and the answer
    /// is from that run. False for a cold start, including the cold re-solve that
    /// [`crate::solve_from`] falls back on (then `iterations` and `solve_seconds` count
    /// both runs).
    #[serde(default)]
    pub warm_started: bool,
    /// How many of `iterations` ran in the double-double end game (see
    /// [`crate::Settings::extended_precision`]); 0 when double precision reached the
    /// tolerances or the end game did not start.
    #[serde(default)]
    pub extended_iterations: usize,
    /// Whether the double-precision iterations ran on rayon's threads: with
    /// [`crate::Settings::threads`] ≠ 1 on a machine of more than one core, when an
    /// iteration's Schur complement is estimated at 5e7 flops or more (its assembly and its
    /// Cholesky) or its Schur work (constraints × order² per block) passes 1e7. Below that,
    /// waking the threads costs more than they save. The double-double end
    /// game decides for itself (from 1e6 multiply-adds an iteration). Results are
    /// bit-identical for the same input and thread count either way.
    #[serde(default)]
    pub parallel: bool,
    /// For an `optimal` or `reduced_accuracy` answer: evidence that the iterates ran off
    /// along a ray of `x` (`‖x‖` growing as the gap closed, along a `d` with
    /// `Σ dᵢ Fᵢ ⪰ 0` and `cᵀd = 0`), so that the dual has no strictly feasible `Y` and the
    /// optimum is approached only as `‖x‖ → ∞` (see [`crate::recession`]); `None` when the
    /// iterates showed no such trend.
    #[serde(default)]
    pub recession: Option<crate::recession::Recession>,
}

/// Wall-clock seconds of a solve by phase ([`Info::phases`]); the four add up to
/// [`Info::solve_seconds`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseTimes {
    /// Assembling the Schur complement `Mᵢⱼ = tr(Aᵢ X Aⱼ Z⁻¹)` of the Newton systems.
    pub schur_assembly_seconds: f64,
    /// Factoring it (Cholesky, with its regularised retries and fallback).
    pub schur_cholesky_seconds: f64,
    /// Step lengths: the largest steps keeping `X` and `Z` positive semidefinite
    /// (triangular solves and smallest eigenvalues of `L⁻¹ ΔX L⁻ᵀ`).
    pub step_length_seconds: f64,
    /// Everything else: set-up (scaling, standard form, dependent constraints), residuals
    /// and measures, factoring `X` and `Z` and inverting `Z`, the right-hand sides and
    /// back-substitutions, the primal projection of the end game (which assembles and
    /// factors a second Schur-like matrix) and unscaling.
    pub other_seconds: f64,
    /// The part of `other_seconds` spent before the first iteration: scaling, the standard
    /// form with its classification of every (constraint, block) pair, the search for
    /// linearly dependent constraints and the buffers of the iterations.
    pub setup_seconds: f64,
    /// Estimated floating-point operations (a multiply-add counts two) of the Schur
    /// assemblies and Cholesky factorisations timed above: per iteration the operation
    /// count of the formula chosen for every (constraint, block) pair, plus `m³/3`.
    pub schur_flops: f64,
}

/// The result of a solve, in the user's units.
#[derive(Clone, Debug)]
pub struct Solution {
    /// How the solve ended.
    pub status: Status,
    /// The primal variables `x` (length m).
    pub x: Vec<f64>,
    /// The primal slack `X = Σ xᵢFᵢ − F₀`.
    pub primal_slack: BlockMatrix,
    /// The dual matrix `Y`.
    pub dual: BlockMatrix,
    /// `cᵀx`.
    pub primal_objective: f64,
    /// `⟨F₀, Y⟩`.
    pub dual_objective: f64,
    /// Diagnostics.
    pub info: Info,
    /// Present exactly when `status` is an infeasibility status.
    pub certificate: Option<Certificate>,
    /// With [`Settings::keep_warm_start`](crate::Settings::keep_warm_start) on, an interior
    /// iterate of this solve to start the next one from ([`crate::solve_from`]); `None`
    /// otherwise, or when no iterate qualified.
    pub warm_start: Option<WarmStart>,
}

/// An interior iterate `(x, X, Y)` of a solve, in the user's units, from which a solve of
/// a problem with the same structure and nearby data can start ([`crate::solve_from`]).
///
/// It is the first iterate whose relative gap fell below a fixed threshold (about 1e-2,
/// well before the end), not the optimum: an optimum lies on the boundary of the cone,
/// where an interior-point method cannot start, while an iterate still near the central
/// path is a good start for a slightly different problem (Gondzio and Grothey 2002; Yıldırım
/// and Wright 2002). `X` and `Y` are positive definite; `X` need not equal `Σ xᵢ Fᵢ − F₀`
/// (the method starts infeasible).
#[derive(Clone, Debug, PartialEq)]
pub struct WarmStart {
    /// The variables `x` (length m).
    pub x: Vec<f64>,
    /// The primal slack `X ≻ 0`.
    pub primal_slack: BlockMatrix,
    /// The dual matrix `Y ≻ 0`.
    pub dual: BlockMatrix,
}
