//! Solver settings, built with validation.

use crate::error::SettingsError;
use serde::{Deserialize, Serialize};

/// How much the solver prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Verbosity {
    /// Nothing.
    Quiet,
    /// One line per iteration and a summary (to stderr).
    Iterations,
}

/// Settings of the interior-point method. Defaults follow CSDP and SDPT3.
///
/// ```
/// use sdp_core::Settings;
/// let s = Settings::builder().tol_gap(1e-9).max_iterations(80).build().unwrap();
/// assert_eq!(s.max_iterations, 80);
/// assert!(Settings::builder().tol_gap(-1.0).build().is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Relative duality gap `|cᵀx − ⟨F₀,Y⟩| / (1 + |cᵀx| + |⟨F₀,Y⟩|)` for `optimal` (default 1e-8).
    pub tol_gap: f64,
    /// Relative primal infeasibility for `optimal` (default 1e-8).
    pub tol_primal: f64,
    /// Relative dual infeasibility for `optimal` (default 1e-8).
    pub tol_dual: f64,
    /// Below this (but above the tolerances) a stalled solve reports `reduced_accuracy`
    /// (default 1e-6).
    pub tol_reduced: f64,
    /// Tolerance on a normalised infeasibility certificate (default 1e-8): an infeasibility
    /// status is returned only with a certificate whose
    /// [`Certificate::violation`](crate::Certificate::violation) is at most this.
    pub tol_infeasible: f64,
    /// Iteration limit, double-double end game included (default 100).
    pub max_iterations: usize,
    /// Wall-clock limit in seconds (default: none). Once the starting point exists, a solve
    /// that reaches it ends with [`Status::TimeLimit`](crate::Status::TimeLimit) and the last
    /// iterate; if it passes in the set-up before that (the equilibration, the standard
    /// form, the independence test, the starting point: long only with very many blocks or
    /// entries), the solve ends with [`SolveError::TimeLimit`](crate::SolveError::TimeLimit)
    /// and no answer.
    pub time_limit: Option<f64>,
    /// Worker threads; 1 is sequential, 0 means all cores (default 0). More than the
    /// machine's cores run on as many workers as it has cores.
    pub threads: usize,
    /// Whether the data are equilibrated before solving (default true). Results are always
    /// reported in the user's units.
    pub scaling: bool,
    /// What is printed.
    pub verbosity: Verbosity,
    /// When double precision stalls above the tolerances, continue the iterations in
    /// double-double arithmetic (`faer::fx128`, about 32 digits) if one such iteration is
    /// estimated below [`Settings::extended_budget`] multiply-adds (default true).
    pub extended_precision: bool,
    /// Largest estimated cost of one double-double iteration, in multiply-adds, for which the
    /// extended-precision end game runs (default 1e10: Schur complements up to order about
    /// 3,000, whose double-double copies take about 0.5 GB). The end game's length is
    /// bounded by [`Settings::extended_time_factor`]; this only keeps its memory and a single
    /// iteration's time in check. It was 1e8 until 2026-12-17, which left the scaling
    /// family's Theorem 1 instances with n ≥ 32 states `reduced_accuracy` (n = 40 with four
    /// vertices `max_iterations`); with 1e10 they end `optimal` after 3–6 double-double
    /// iterations of 0.2–2 s each (estimated 2e8–1e9 multiply-adds; measured on a 2-core
    /// AMD EPYC: 0.9–1.9 ns per estimated multiply-add).
    pub extended_budget: f64,
    /// The end game (keeping its best iterate) may take this many times the double-precision
    /// phase's estimated time (default 10), so that it never turns a millisecond solve into
    /// seconds. Both times are estimated from operation counts, not read from the clock, so a
    /// solve repeats exactly on a loaded machine: an end game whose 100 iterations are
    /// estimated under 0.25 s is not limited by it, others get at least 40 iterations. It
    /// also stops after 4 iterations without a 10 % gain, and at the time limit. On problems
    /// whose end-game iteration is estimated below 3e4 multiply-adds (SDPLIB's hinf family),
    /// a double-double end game that stalls is run again in triple-double from the same
    /// start, within the same iteration limits: about 4 ms an iteration there, so such a
    /// solve can take a few tenths of a second (hinf5 and hinf7 at 1e-8: 0.2–0.3 s on a
    /// loaded 2-core machine, against 0.01 s for the double-double end game alone).
    pub extended_time_factor: f64,
    /// Keep an interior iterate of the solve in [`Solution::warm_start`] (default false), to
    /// start the next solve of a problem with the same structure and nearby data from it
    /// with [`crate::solve_from`]: a sweep over a parameter. It costs one copy of `X`, `Y`
    /// and `x`.
    ///
    /// [`Solution::warm_start`]: crate::Solution::warm_start
    pub keep_warm_start: bool,
    /// The most working memory, in bytes, a solve may be estimated to take
    /// ([`crate::memory::estimate`]); a larger problem is refused with
    /// [`crate::SolveError::TooLarge`] before anything is allocated. `None` (the default)
    /// means the memory available to the process ([`crate::memory::available_memory`]: the
    /// physical memory, or `ulimit -v` when smaller; no limit where neither can be read).
    pub memory_limit: Option<u64>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            tol_gap: 1e-8,
            tol_primal: 1e-8,
            tol_dual: 1e-8,
            tol_reduced: 1e-6,
            tol_infeasible: 1e-8,
            max_iterations: 100,
            time_limit: None,
            threads: 0,
            scaling: true,
            verbosity: Verbosity::Quiet,
            extended_precision: true,
            extended_budget: 1e10,
            extended_time_factor: 10.0,
            keep_warm_start: false,
            memory_limit: None,
        }
    }
}

impl Settings {
    /// A builder starting from the defaults.
    pub fn builder() -> SettingsBuilder {
        SettingsBuilder(Settings::default())
    }

    /// Checks every setting: tolerances in (0, 1), `max_iterations` ≥ 1, the end game's
    /// budget and time factor ≥ 0 (not NaN), a memory limit ≥ 1 byte, a time limit > 0 (not
    /// NaN). [`SettingsBuilder::build`] calls it, and so does every solve, since the fields
    /// are public (and settings can be deserialised): a solve with invalid settings is
    /// refused with [`crate::SolveError::Settings`] instead of running on a NaN tolerance.
    ///
    /// ```
    /// use sdp_core::{Settings, SettingsError};
    /// let mut s = Settings::default();
    /// assert!(s.validate().is_ok());
    /// s.tol_gap = f64::NAN;
    /// assert!(matches!(s.validate(), Err(SettingsError::Tolerance { name: "tol_gap", .. })));
    /// ```
    pub fn validate(&self) -> Result<(), SettingsError> {
        let s = self;
        for (name, value) in [
            ("tol_gap", s.tol_gap),
            ("tol_primal", s.tol_primal),
            ("tol_dual", s.tol_dual),
            ("tol_reduced", s.tol_reduced),
            ("tol_infeasible", s.tol_infeasible),
        ] {
            if !(value > 0.0 && value < 1.0) {
                return Err(SettingsError::Tolerance { name, value });
            }
        }
        if s.max_iterations == 0 {
            return Err(SettingsError::NotPositive {
                name: "max_iterations",
                value: 0.0,
            });
        }
        if !(s.extended_time_factor >= 0.0) {
            return Err(SettingsError::NotPositive {
                name: "extended_time_factor",
                value: s.extended_time_factor,
            });
        }
        if !(s.extended_budget >= 0.0) {
            return Err(SettingsError::NotPositive {
                name: "extended_budget",
                value: s.extended_budget,
            });
        }
        if s.memory_limit == Some(0) {
            return Err(SettingsError::NotPositive {
                name: "memory_limit",
                value: 0.0,
            });
        }
        if let Some(t) = s.time_limit {
            if !(t > 0.0) {
                return Err(SettingsError::NotPositive {
                    name: "time_limit",
                    value: t,
                });
            }
        }
        Ok(())
    }
}

/// Builds [`Settings`]; [`SettingsBuilder::build`] checks every value.
#[derive(Clone, Debug)]
pub struct SettingsBuilder(Settings);

impl SettingsBuilder {
    /// Sets all three optimality tolerances (gap, primal, dual) at once.
    pub fn tolerance(mut self, tol: f64) -> Self {
        self.0.tol_gap = tol;
        self.0.tol_primal = tol;
        self.0.tol_dual = tol;
        self
    }
    /// Relative duality gap tolerance.
    pub fn tol_gap(mut self, tol: f64) -> Self {
        self.0.tol_gap = tol;
        self
    }
    /// Relative primal infeasibility tolerance.
    pub fn tol_primal(mut self, tol: f64) -> Self {
        self.0.tol_primal = tol;
        self
    }
    /// Relative dual infeasibility tolerance.
    pub fn tol_dual(mut self, tol: f64) -> Self {
        self.0.tol_dual = tol;
        self
    }
    /// Tolerance for `reduced_accuracy`.
    pub fn tol_reduced(mut self, tol: f64) -> Self {
        self.0.tol_reduced = tol;
        self
    }
    /// Iteration limit.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.0.max_iterations = n;
        self
    }
    /// Wall-clock limit in seconds.
    pub fn time_limit(mut self, seconds: f64) -> Self {
        self.0.time_limit = Some(seconds);
        self
    }
    /// Worker threads (0 = all cores).
    pub fn threads(mut self, n: usize) -> Self {
        self.0.threads = n;
        self
    }
    /// Turns automatic scaling on or off.
    pub fn scaling(mut self, on: bool) -> Self {
        self.0.scaling = on;
        self
    }
    /// Output level.
    pub fn verbosity(mut self, v: Verbosity) -> Self {
        self.0.verbosity = v;
        self
    }
    /// Turns the double-double end game on or off.
    pub fn extended_precision(mut self, on: bool) -> Self {
        self.0.extended_precision = on;
        self
    }
    /// Cost limit of one double-double iteration (multiply-adds).
    pub fn extended_budget(mut self, flops: f64) -> Self {
        self.0.extended_budget = flops;
        self
    }
    /// Budget of the double-double end game, as a multiple of the double phase's estimated
    /// time ([`Settings::extended_time_factor`]).
    pub fn extended_time_factor(mut self, factor: f64) -> Self {
        self.0.extended_time_factor = factor;
        self
    }
    /// Whether the solution keeps an iterate to warm-start the next solve from
    /// ([`Settings::keep_warm_start`]).
    pub fn keep_warm_start(mut self, on: bool) -> Self {
        self.0.keep_warm_start = on;
        self
    }
    /// The most working memory a solve may be estimated to take, in bytes
    /// ([`Settings::memory_limit`]).
    pub fn memory_limit(mut self, bytes: u64) -> Self {
        self.0.memory_limit = Some(bytes);
        self
    }
    /// Validates and returns the settings ([`Settings::validate`]).
    pub fn build(self) -> Result<Settings, SettingsError> {
        self.0.validate()?;
        Ok(self.0)
    }
}
