//! # sdp-core
//!
//! A primal-dual interior-point solver for semidefinite programs in SDPA form:
//!
//! ```text
//! (P)  minimise cᵀx   subject to  X = Σᵢ xᵢ Fᵢ − F₀ ⪰ 0
//! (D)  maximise ⟨F₀,Y⟩ subject to ⟨Fᵢ,Y⟩ = cᵢ (i = 1..m),  Y ⪰ 0
//! ```
//!
//! with block-diagonal data (dense symmetric and diagonal blocks). The method is
//! infeasible-start path following with the HKM direction and Mehrotra's
//! predictor-corrector, a Schur complement assembled by constraint class, exact step lengths,
//! and automatic equilibration whose effect is undone before anything is reported.
//!
//! ```
//! use sdp_core::{solve, Block, ProblemBuilder, Settings, Status};
//! // minimise x subject to [x 1; 1 x] ⪰ 0: the optimum is x = 1.
//! let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 1);
//! b.set_objective(0, 1.0)?;
//! b.add_entry(1, 0, 0, 0, 1.0)?;
//! b.add_entry(1, 0, 1, 1, 1.0)?;
//! b.add_entry(0, 0, 0, 1, -1.0)?;
//! let sol = solve(&b.build()?, &Settings::default())?;
//! assert_eq!(sol.status, Status::Optimal);
//! assert!((sol.x[0] - 1.0).abs() < 1e-7);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// `!(v > 0.0)` is used on purpose throughout: it is true for NaN, which must be rejected too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod error;
mod ipm;
pub mod linalg;
pub mod problem;
mod refine;
pub mod scaling;
mod schur;
pub mod sdpa;
pub mod settings;
pub mod solution;
mod stdform;
mod work;

pub use error::{ProblemError, SettingsError, SolveError};
pub use problem::{Block, Entry, Problem, ProblemBuilder};
pub use settings::{Settings, SettingsBuilder, Verbosity};
pub use solution::{
    BlockMatrix, BlockValue, Certificate, Info, PhaseTimes, Solution, Status, WarmStart,
};

/// Solves `problem` with `settings`. See the [crate documentation](crate).
pub fn solve(problem: &Problem, settings: &Settings) -> Result<Solution, SolveError> {
    Ok(run(problem, settings, None))
}

/// Solves `problem` starting from `start`, an iterate kept by an earlier solve of a problem
/// with the same structure and nearby data (a parameter sweep); see [`WarmStart`] and
/// [`Settings::keep_warm_start`].
///
/// The answer is held to the same tolerances as [`solve`]'s. If `start` is not an interior
/// point of this problem (after its own equilibration), the solve starts cold; if the warm
/// run ends with anything but `optimal` or an infeasibility status (with its certificate),
/// the problem is solved again from the cold start and that answer returned. Whether the
/// answer came from the warm run is [`Info::warm_started`]. Deterministic: the same problem,
/// start and settings give the same result.
///
/// Errors if `start` has the wrong number of variables, wrong block sizes, a non-finite
/// entry or a dense block that is not symmetric (beyond 1e-9 of its largest entry; smaller
/// asymmetries are averaged away).
///
/// ```
/// use sdp_core::{solve, solve_from, Block, ProblemBuilder, Settings, Status};
/// // minimise x subject to [x r; r x] ⪰ 0: the optimum is x = |r|.
/// let problem = |r: f64| -> Result<_, Box<dyn std::error::Error>> {
///     let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 1);
///     b.set_objective(0, 1.0)?;
///     b.add_entry(1, 0, 0, 0, 1.0)?;
///     b.add_entry(1, 0, 1, 1, 1.0)?;
///     b.add_entry(0, 0, 0, 1, -r)?;
///     Ok(b.build()?)
/// };
/// let settings = Settings::builder().keep_warm_start(true).build()?;
/// let first = solve(&problem(1.0)?, &settings)?;
/// let start = first.warm_start.expect("an iterate with a small gap");
/// let next = solve_from(&problem(1.01)?, &settings, &start)?;
/// assert_eq!(next.status, Status::Optimal);
/// assert!((next.x[0] - 1.01).abs() < 1e-7);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn solve_from(
    problem: &Problem,
    settings: &Settings,
    start: &WarmStart,
) -> Result<Solution, SolveError> {
    check_warm_start(problem, start)?;
    let warm = run(problem, settings, Some(start));
    if !warm.info.warm_started
        || matches!(
            warm.status,
            Status::Optimal | Status::PrimalInfeasible | Status::DualInfeasible | Status::TimeLimit
        )
    {
        return Ok(warm);
    }
    let mut cold = run(problem, settings, None);
    cold.info.iterations += warm.info.iterations;
    cold.info.extended_iterations += warm.info.extended_iterations;
    cold.info.solve_seconds += warm.info.solve_seconds;
    Ok(cold)
}

/// `threads = n > 1` runs on a pool of exactly n workers; 0 uses rayon's global pool (all
/// cores); 1 is sequential.
fn run(problem: &Problem, settings: &Settings, start: Option<&WarmStart>) -> Solution {
    if settings.threads > 1 && settings.threads != rayon::current_num_threads() {
        if let Ok(pool) = rayon::ThreadPoolBuilder::new()
            .num_threads(settings.threads)
            .build()
        {
            return pool.install(|| ipm::run(problem, settings, start));
        }
    }
    ipm::run(problem, settings, start)
}

/// The entry `(i, j)`, `i > j`, of a square matrix farthest from symmetry, if that is more
/// than 1e-9 of its largest entry (smaller asymmetries, rounding errors of the caller's
/// arithmetic, are averaged away by the solver).
fn asymmetric_entry(g: faer::MatRef<'_, f64>) -> Option<(usize, usize)> {
    let n = g.nrows();
    let scale = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .fold(0.0f64, |a, (i, j)| a.max(g[(i, j)].abs()));
    let mut worst = (0.0f64, 0, 0);
    for j in 0..n {
        for i in j + 1..n {
            let d = (g[(i, j)] - g[(j, i)]).abs();
            if d > worst.0 {
                worst = (d, i, j);
            }
        }
    }
    (worst.0 > 1e-9 * scale).then_some((worst.1, worst.2))
}

/// Checks that a warm start has the problem's shape, finite entries and symmetric blocks.
fn check_warm_start(problem: &Problem, start: &WarmStart) -> Result<(), SolveError> {
    let err = |what: String| Err(SolveError::WarmStart { what });
    if start.x.len() != problem.num_vars() {
        return err(format!(
            "x has {} entries, the problem {} variables",
            start.x.len(),
            problem.num_vars()
        ));
    }
    if let Some(i) = start.x.iter().position(|v| !v.is_finite()) {
        return err(format!("x[{i}] = {} is not finite", start.x[i]));
    }
    for (name, m) in [("X", &start.primal_slack), ("Y", &start.dual)] {
        if m.blocks.len() != problem.blocks().len() {
            return err(format!(
                "{name} has {} blocks, the problem {}",
                m.blocks.len(),
                problem.blocks().len()
            ));
        }
        for (k, (value, block)) in m.blocks.iter().zip(problem.blocks()).enumerate() {
            let (fits, found, finite) = match (value, block) {
                (BlockValue::Dense(g), Block::Psd(n)) => (
                    g.nrows() == *n && g.ncols() == *n,
                    format!("a {}×{} dense block", g.nrows(), g.ncols()),
                    g.as_ref().is_all_finite(),
                ),
                (BlockValue::Diag(d), Block::Diag(n)) => (
                    d.len() == *n,
                    format!("a diagonal block of {}", d.len()),
                    d.iter().all(|v| v.is_finite()),
                ),
                (BlockValue::Dense(g), _) => (
                    false,
                    format!("a {}×{} dense block", g.nrows(), g.ncols()),
                    true,
                ),
                (BlockValue::Diag(d), _) => {
                    (false, format!("a diagonal block of {}", d.len()), true)
                }
            };
            if !fits {
                return err(format!(
                    "{name} block {}: the problem's is {}, the warm start's {found}",
                    k + 1,
                    match block {
                        Block::Psd(n) => format!("{n}×{n} dense"),
                        Block::Diag(n) => format!("diagonal of {n}"),
                    }
                ));
            }
            if !finite {
                return err(format!("{name} block {}: a non-finite entry", k + 1));
            }
            if let BlockValue::Dense(g) = value {
                if let Some((i, j)) = asymmetric_entry(g.as_ref()) {
                    return err(format!(
                        "{name} block {} ({}×{}): entry ({}, {}) = {:e} but ({}, {}) = {:e}, not \
                         symmetric (beyond 1e-9 of the block's largest entry)",
                        k + 1,
                        g.nrows(),
                        g.ncols(),
                        i + 1,
                        j + 1,
                        g[(i, j)],
                        j + 1,
                        i + 1,
                        g[(j, i)]
                    ));
                }
            }
        }
    }
    Ok(())
}
