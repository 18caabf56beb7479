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

mod clock;
pub mod error;
mod ipm;
pub mod linalg;
pub mod memory;
mod merge;
pub mod problem;
pub mod recession;
mod refine;
pub mod scaling;
mod schur;
pub mod sdpa;
pub mod settings;
pub mod solution;
mod stdform;
#[cfg(test)]
mod testing;
mod work;

pub use error::{ProblemError, SettingsError, SolveError};
pub use problem::{Block, Entry, Problem, ProblemBuilder};
pub use settings::{Settings, SettingsBuilder, Verbosity};
pub use solution::{
    BlockMatrix, BlockValue, Certificate, Info, PhaseTimes, Solution, Status, WarmStart,
};

/// Solves `problem` with `settings`. See the [crate documentation](crate).
///
/// Errors with [`SolveError::Settings`] when a setting is invalid ([`Settings::validate`];
/// the fields are public), with [`SolveError::TooLarge`], before anything is allocated,
/// when the solve's working memory is estimated above [`Settings::memory_limit`] (see
/// [`memory`]), and with [`SolveError::TimeLimit`] when [`Settings::time_limit`] passes in
/// the set-up, before a starting point exists; every other outcome is a [`Status`] of the
/// returned [`Solution`].
pub fn solve(problem: &Problem, settings: &Settings) -> Result<Solution, SolveError> {
    run(problem, settings, None, None)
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
    solve_from_with(problem, settings, start, None)
}

/// [`solve_from`], with the set-up kept by `cache` if there is one.
fn solve_from_with(
    problem: &Problem,
    settings: &Settings,
    start: &WarmStart,
    mut cache: Option<&mut SetupCache>,
) -> Result<Solution, SolveError> {
    check_warm_start(problem, start)?;
    let warm = run(problem, settings, Some(start), cache.as_deref_mut())?;
    if !warm.info.warm_started
        || matches!(
            warm.status,
            Status::Optimal | Status::PrimalInfeasible | Status::DualInfeasible | Status::TimeLimit
        )
    {
        return Ok(warm);
    }
    let mut cold = run(problem, settings, None, cache)?;
    cold.info.iterations += warm.info.iterations;
    cold.info.extended_iterations += warm.info.extended_iterations;
    cold.info.solve_seconds += warm.info.solve_seconds;
    Ok(cold)
}

/// Solves `problem`, its scalar blocks merged into one diagonal block first when it has
/// several (see [`merge`]; the answer is in the user's block structure), after the check of
/// its working memory ([`memory`]).
fn run(
    problem: &Problem,
    settings: &Settings,
    start: Option<&WarmStart>,
    cache: Option<&mut SetupCache>,
) -> Result<Solution, SolveError> {
    settings.validate()?;
    check_range(problem)?;
    memory::check(problem, settings)?;
    Ok(match merge::ScalarMerge::of(problem) {
        Some(merge) => {
            let start = start.map(|s| merge.start(s));
            merge.restore(run_on_pool(
                merge.problem(),
                settings,
                start.as_ref(),
                cache,
            )?)
        }
        None => run_on_pool(problem, settings, start, cache)?,
    })
}

/// The largest magnitude of a number of the data (`c` and the entries of `F₀ … F_m`) that
/// [`solve`] accepts: the squares and products of two such numbers stay finite (they
/// overflow from 1.3e154). Measured 2026-12-20 on SDPLIB's truss1 with every `Fᵢ` (or `c`)
/// scaled by a power of ten: `optimal` with the unscaled answer from 1e-300 to 1e150, not
/// beyond (1e200: `max_iterations` or `numerical_error`).
pub const MAX_MAGNITUDE: f64 = 1e150;

/// [`SolveError::OutOfRange`] for the first number of the data beyond [`MAX_MAGNITUDE`].
fn check_range(problem: &Problem) -> Result<(), SolveError> {
    let out = |place: String, value: f64| SolveError::OutOfRange {
        place,
        value,
        limit: MAX_MAGNITUDE,
    };
    if let Some((i, v)) = problem
        .c()
        .iter()
        .enumerate()
        .find(|(_, v)| v.abs() > MAX_MAGNITUDE)
    {
        return Err(out(format!("c{}", i + 1), *v));
    }
    for matrix in 0..=problem.num_vars() {
        if let Some(e) = problem
            .entries(matrix)
            .iter()
            .find(|e| e.value.abs() > MAX_MAGNITUDE)
        {
            return Err(out(
                format!(
                    "F{matrix} block {} entry ({}, {})",
                    e.block + 1,
                    e.row + 1,
                    e.col + 1
                ),
                e.value,
            ));
        }
    }
    Ok(())
}

/// The workers of a pool for `threads` requested ([`Settings::threads`], > 1): at most the
/// machine's cores. More workers than cores only add overhead (and starting them is not
/// free: 5,000 requested took 18.5 s for a 4 ms problem before the cap); the answers do not
/// depend on the count (the parallel kernels do the same operations per entry).
fn worker_count(threads: usize) -> usize {
    threads.min(cores())
}

/// The machine's cores as the standard library counts them (affinity mask and cgroup
/// quota), found once per process: the count reads `/proc/self/cgroup` and two cgroup
/// files, which took a tenth of a warm 0.3 ms solve of truss4 when it was asked on every
/// solve.
fn cores() -> usize {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `threads = n > 1` runs on a pool of n workers (at most the machine's cores,
/// [`worker_count`]); 0 uses rayon's global pool (all cores); 1 is sequential.
fn run_on_pool(
    problem: &Problem,
    settings: &Settings,
    start: Option<&WarmStart>,
    cache: Option<&mut SetupCache>,
) -> Result<Solution, SolveError> {
    if settings.threads > 1 {
        let workers = worker_count(settings.threads);
        if workers > 1 && workers != rayon::current_num_threads() {
            if let Ok(pool) = rayon::ThreadPoolBuilder::new().num_threads(workers).build() {
                return pool.install(|| ipm::run(problem, settings, start, cache));
            }
        }
    }
    ipm::run(problem, settings, start, cache)
}

/// The set-up of a solve that depends only on the problem's structure, kept between solves
/// of problems that share it (a parameter sweep, re-solves with new data).
///
/// Each solve derives from the problem, before its first iteration, a standard form (the
/// equilibrated data with every constraint's nonzeros listed by row and mirrored, a cover
/// of them, the assembly order and the Schur formula of every constraint and block) and
/// the Gram matrix of the constraints (the independence test). Most of that work depends
/// only on which entries are nonzero. A `SetupCache` keeps it: when the next problem has the
/// same blocks, the same number of variables and its nonzeros of every `Fᵢ` (`i ≥ 1`) at
/// the same positions (checked entry by entry, in time linear in the nonzeros), the new
/// values are written into the kept structure, which is then exactly what a fresh set-up
/// builds; otherwise (a different pattern: an entry that became zero, a new nonzero, other
/// sizes) everything is built again and kept. `F₀` and `c` may change freely. What depends
/// on the values (the equilibration, the independence test itself) is computed for every
/// solve, and so is the choice of the Schur formulas; the answers are bit for bit those of
/// [`solve`] and [`solve_from`].
///
/// Measured with callgrind on `theorem1_resolve 200 1` (200 warm-started Theorem 1
/// re-solves through `lmi_dsl::Model`, the example of the `synthesis` crate; 9 blocks of
/// order 4 to 9; 2026-12-17, AMD EPYC 2-core KVM): 4,888.6 M instructions before, 4,763.5 M
/// with the cache (−2.6 %). The standard form's construction (96.8 M over the 200 solves)
/// and drop (18.6 M) and the Gram matrix (31.0 M) became the refill (14.1 M, of which
/// 9.3 M re-classifying), the pattern check (2.0 M) and the planned Gram matrix (5.4 M);
/// with them went a third of the instructions in malloc and free.
///
/// ```
/// use sdp_core::{solve, Block, ProblemBuilder, Settings, SetupCache};
/// // minimise x subject to [x r; r x] ⪰ 0, for several r: the optimum is x = |r|.
/// let problem = |r: f64| -> Result<_, Box<dyn std::error::Error>> {
///     let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 1);
///     b.set_objective(0, 1.0)?;
///     b.add_entry(1, 0, 0, 0, 1.0)?;
///     b.add_entry(1, 0, 1, 1, 1.0)?;
///     b.add_entry(0, 0, 0, 1, -r)?;
///     Ok(b.build()?)
/// };
/// let settings = Settings::default();
/// let mut cache = SetupCache::new();
/// for r in [1.0, 2.0, 3.0] {
///     let sol = cache.solve(&problem(r)?, &settings)?;
///     assert_eq!(sol.x, solve(&problem(r)?, &settings)?.x); // the same answer
/// }
/// assert_eq!((cache.builds(), cache.reuses()), (1, 2));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Default)]
pub struct SetupCache {
    kept: Option<ipm::Setup>,
    builds: usize,
    reuses: usize,
}

impl SetupCache {
    /// An empty cache (the first solve builds the set-up).
    pub fn new() -> Self {
        SetupCache::default()
    }

    /// [`solve`], re-using the kept set-up when `problem` has its structure.
    pub fn solve(
        &mut self,
        problem: &Problem,
        settings: &Settings,
    ) -> Result<Solution, SolveError> {
        run(problem, settings, None, Some(self))
    }

    /// [`solve_from`], re-using the kept set-up when `problem` has its structure (for both
    /// the warm run and a cold re-run).
    pub fn solve_from(
        &mut self,
        problem: &Problem,
        settings: &Settings,
        start: &WarmStart,
    ) -> Result<Solution, SolveError> {
        solve_from_with(problem, settings, start, Some(self))
    }

    /// How many times the set-up was built (the first solve and every change of structure).
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// How many solves re-used the kept set-up.
    pub fn reuses(&self) -> usize {
        self.reuses
    }

    /// Drops the kept set-up (the counters stay).
    pub fn clear(&mut self) {
        self.kept = None;
    }
}

impl std::fmt::Debug for SetupCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SetupCache")
            .field("kept", &self.kept.is_some())
            .field("builds", &self.builds)
            .field("reuses", &self.reuses)
            .finish()
    }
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

#[cfg(test)]
mod tests {
    #[test]
    fn workers_are_capped_at_the_cores() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(super::worker_count(5000), cores);
        assert_eq!(super::worker_count(usize::MAX), cores);
        assert_eq!(super::worker_count(1), 1);
    }
}
