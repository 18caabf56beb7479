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
pub use solution::{BlockMatrix, BlockValue, Certificate, Info, PhaseTimes, Solution, Status};

/// Solves `problem` with `settings`. See the [crate documentation](crate).
pub fn solve(problem: &Problem, settings: &Settings) -> Result<Solution, SolveError> {
    // `threads = n > 1` runs on a pool of exactly n workers; 0 uses rayon's global pool
    // (all cores); 1 is sequential.
    if settings.threads > 1 && settings.threads != rayon::current_num_threads() {
        if let Ok(pool) = rayon::ThreadPoolBuilder::new()
            .num_threads(settings.threads)
            .build()
        {
            return Ok(pool.install(|| ipm::run(problem, settings)));
        }
    }
    Ok(ipm::run(problem, settings))
}
