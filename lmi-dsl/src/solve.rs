//! Solving a model, reading the results and the residual report; generalised eigenvalue
//! problems by bisection.

use crate::affine::max_abs;
use crate::error::{sz, ErrorKind, LmiError};
use crate::expr::{Param, Var};
use crate::lower::{strict_weights, Mode};
use crate::model::{Model, Sense};
use faer::Mat;
use sdp_core::{Problem, Status};
use std::fmt;

/// The check of one constraint at the solution (one line of the residual report).
#[derive(Clone, Debug, PartialEq)]
pub struct Residual {
    /// The constraint's name.
    pub name: String,
    /// The relation as written.
    pub sense: Sense,
    /// Size of the constraint matrix.
    pub size: (usize, usize),
    /// The absolute margin: for an inequality, the smallest eigenvalue of `F = lhs − rhs`
    /// (of `rhs − lhs` for `≺`, `⪯`), nonnegative when satisfied; for an equality,
    /// `−max |lhs − rhs|`. It carries the units of the constraint, so for a badly scaled
    /// LMI it can be tiny (or, at solver accuracy, slightly negative) although the
    /// constraint holds with a comfortable relative margin; see `scaled_margin`.
    pub margin: f64,
    /// For an inequality, the scaled margin `λ_min(D F D)`, where `D` is the constraint's
    /// equilibration (see [`DEFAULT_STRICT_MARGIN`](crate::DEFAULT_STRICT_MARGIN)): the
    /// quantity a strict constraint was lowered against (`D F D ⪰ εI`) and the one
    /// compared with `ε`. `None` for equalities.
    pub scaled_margin: Option<f64>,
    /// The relative margin `ε` a strict constraint was lowered with (`None` for non-strict
    /// ones and in feasibility problems, where the common margin is maximised).
    pub strict_margin: Option<f64>,
    /// Whether the constraint holds: `scaled_margin > 0` for strict ones, `margin ≥ −tol`
    /// with `tol = 1e-7·(1 + max|entry|)` otherwise.
    pub satisfied: bool,
}

/// The result of [`Model::solve`]: status, objective, variable values and the check of
/// every constraint. `Display` prints the residual report (one line per constraint, like
/// YALMIP's `check`).
#[derive(Clone, Debug)]
pub struct LmiSolution {
    /// How the SDP solve ended.
    pub status: Status,
    /// The objective value (`None` for a feasibility problem).
    pub objective: Option<f64>,
    /// In a feasibility problem, the maximised relative margin `t` of the strict
    /// constraints (`D F D ⪰ tI`, i.e. `F ⪰ t D⁻²`, each with its own equilibration `D`);
    /// `None` otherwise or when there is no strict constraint.
    pub feasibility_margin: Option<f64>,
    /// One check per constraint, in the order they were added.
    pub residuals: Vec<Residual>,
    /// When the solver's iterates ran off along a ray of the variables
    /// ([`sdp_core::Info::recession`]: the optimum is approached only as they grow without
    /// bound, and the dual of the lowered SDP has no strictly feasible point): each
    /// variable's part of the unit direction, by name, largest (Frobenius norm) first.
    /// A design read from such a solution has large, arbitrary entries along these parts.
    pub ray: Option<Vec<(String, Mat<f64>)>>,
    /// The raw solution of the lowered SDP.
    pub sdp: sdp_core::Solution,
    model: u64,
    names: Vec<String>,
    values: Vec<Mat<f64>>,
    strict_required: f64,
}

impl LmiSolution {
    /// The value of a variable.
    pub fn value(&self, v: Var) -> Result<&Mat<f64>, LmiError> {
        if v.model != self.model {
            return Err(LmiError::new(
                ErrorKind::UnknownVariable,
                format!(
                    "the {} variable is not from the model that was solved",
                    sz(v.rows, v.cols)
                ),
            ));
        }
        // A variable declared after the solve (or in a clone of the model, which keeps its
        // identity) has an index past the solved ones.
        self.values.get(v.index).ok_or_else(|| {
            LmiError::new(
                ErrorKind::UnknownVariable,
                format!(
                    "the {} variable was declared after this solve; solve the model again",
                    sz(v.rows, v.cols)
                ),
            )
        })
    }

    /// The value of a 1×1 variable.
    pub fn scalar(&self, v: Var) -> Result<f64, LmiError> {
        let m = self.value(v)?;
        if (m.nrows(), m.ncols()) != (1, 1) {
            return Err(LmiError::new(
                ErrorKind::Dimension,
                format!("scalar() of a {} variable", sz(m.nrows(), m.ncols())),
            ));
        }
        Ok(m[(0, 0)])
    }

    /// The value of the variable named `name`.
    pub fn value_by_name(&self, name: &str) -> Result<&Mat<f64>, LmiError> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|k| &self.values[k])
            .ok_or_else(|| {
                LmiError::new(
                    ErrorKind::UnknownVariable,
                    format!("no variable is named '{name}'"),
                )
            })
    }

    /// The absolute margin (minimum eigenvalue of `F`) of the named constraint at the
    /// solution ([`Residual::margin`]).
    pub fn margin(&self, constraint: &str) -> Option<f64> {
        self.residuals
            .iter()
            .find(|r| r.name == constraint)
            .map(|r| r.margin)
    }

    /// The scaled margin `λ_min(D F D)` of the named inequality at the solution
    /// ([`Residual::scaled_margin`]): the one compared with the relative margin `ε`.
    pub fn scaled_margin(&self, constraint: &str) -> Option<f64> {
        self.residuals
            .iter()
            .find(|r| r.name == constraint)
            .and_then(|r| r.scaled_margin)
    }

    /// `true` when the solve succeeded and every constraint holds; in a feasibility problem
    /// the maximised (relative) margin must also reach the strict margin `ε`.
    pub fn is_feasible(&self) -> bool {
        matches!(self.status, Status::Optimal | Status::ReducedAccuracy)
            && self.residuals.iter().all(|r| r.satisfied)
            && self
                .feasibility_margin
                .is_none_or(|t| t >= self.strict_required)
    }

    /// The residual report as a string (the same as `Display`).
    pub fn report(&self) -> String {
        self.to_string()
    }
}

impl fmt::Display for LmiSolution {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "status: {}", self.status)?;
        if let Some(o) = self.objective {
            write!(f, ", objective = {o:.8e}")?;
        }
        if let Some(t) = self.feasibility_margin {
            write!(f, ", feasibility margin t = {t:.3e}")?;
        }
        writeln!(f)?;
        if let Some(ray) = &self.ray {
            let parts: Vec<String> = ray
                .iter()
                .filter(|(_, m)| m.norm_l2() >= 1e-6)
                .map(|(n, m)| format!("{n} {:.3}", m.norm_l2()))
                .collect();
            writeln!(
                f,
                "no interior: the optimum is approached only as the variables grow without bound \
                 along a ray (‖x‖ = {:.1e}); the ray's parts (Frobenius norms of a unit \
                 direction): {}",
                self.sdp
                    .info
                    .recession
                    .as_ref()
                    .map_or(f64::NAN, |r| r.norm_x),
                parts.join(", ")
            )?;
        }
        let w = self
            .residuals
            .iter()
            .map(|r| r.name.chars().count())
            .max()
            .unwrap_or(0)
            .max(10);
        writeln!(
            f,
            "{:>3}  {:<w$}  {:<8}  {:>7}  {:>12}  {:>12}  check",
            "#", "constraint", "type", "size", "margin", "scaled"
        )?;
        for (k, r) in self.residuals.iter().enumerate() {
            let ty = match r.sense {
                Sense::Eq => "= 0".to_string(),
                s => format!("{} 0", s.symbol()),
            };
            let ok = if r.satisfied { "ok" } else { "VIOLATED" };
            let note = match (r.strict_margin, r.scaled_margin) {
                (Some(eps), Some(s)) if s < eps * (1.0 - 1e-3) && r.satisfied => {
                    format!(" (below ε = {eps:.0e})")
                }
                _ => String::new(),
            };
            let scaled = match r.scaled_margin {
                Some(s) => format!("{s:>+12.4e}"),
                None => format!("{:>12}", "-"),
            };
            writeln!(
                f,
                "{:>3}  {:<w$}  {:<8}  {:>7}  {:>+12.4e}  {scaled}  {ok}{note}",
                k + 1,
                r.name,
                ty,
                sz(r.size.0, r.size.1),
                r.margin
            )?;
        }
        Ok(())
    }
}

/// The result of [`Model::gevp`].
#[derive(Clone, Debug)]
pub struct GevpSolution {
    /// The smallest `λ` found feasible (within the tolerance of the optimum).
    pub lambda: f64,
    /// The largest `λ` found infeasible (`lambda − lower ≤ tol` unless `lambda` is the
    /// lower end of the search interval).
    pub lower: f64,
    /// The feasibility solution at `lambda`.
    pub solution: LmiSolution,
    /// Number of SDP solves.
    pub solves: usize,
}

impl Model {
    fn mode(&self) -> Mode {
        if self.objective.is_some() {
            Mode::Optimize
        } else {
            Mode::Feasibility
        }
    }

    /// The lowered SDP (SDPA form) of the current model: the objective's problem, or the
    /// feasibility problem when there is no objective. Write it with
    /// `sdp_core::sdpa::write_string`.
    pub fn problem(&mut self) -> Result<Problem, LmiError> {
        let mode = self.mode();
        self.prepare(mode)?;
        Ok(self.lowered.as_ref().expect("prepared").problem.clone())
    }

    /// Solves the model: minimises or maximises the objective, or, without an objective,
    /// maximises the relative margin `t` of the strict constraints (`D F D ⪰ tI` with each
    /// constraint's equilibration `D`, see [`DEFAULT_STRICT_MARGIN`](crate::DEFAULT_STRICT_MARGIN);
    /// non-strict ones stay `⪰ 0`) with every scalar unknown in `[−R, R]` ([`Model::set_feasibility_bound`]),
    /// like LMI Lab's `feasp`.
    ///
    /// After [`Model::set_param`] the lowered SDP is updated, not rebuilt from the
    /// expressions.
    ///
    /// ```
    /// use lmi_dsl::prelude::*;
    /// use faer::mat;
    /// // A weight sweep: minimise tr(P) s.t. AᵀP + PA + wI ⪯ 0 for several w.
    /// let a = mat![[-1.0, 1.0], [0.0, -2.0]];
    /// let mut m = Model::new();
    /// let p = m.sym("P", 2);
    /// let w = m.param_scalar("w", 1.0);
    /// m.add("P >= 0", lmi!{ p >= 0 })?;
    /// m.add("Lyapunov", lmi!{ sm(a.t() * p) + w * I <= 0 })?;
    /// m.minimize(tr(p))?;
    /// let t1 = m.solve()?.objective.unwrap();
    /// m.set_param_scalar(w, 2.0)?;
    /// let t2 = m.solve()?.objective.unwrap();
    /// assert!((t2 - 2.0 * t1).abs() < 1e-6 * t2); // P is linear in w
    /// assert_eq!(m.lowerings(), 1); // the second solve did not lower again
    /// # Ok::<(), lmi_dsl::LmiError>(())
    /// ```
    pub fn solve(&mut self) -> Result<LmiSolution, LmiError> {
        let mode = self.mode();
        self.solve_mode(mode)
    }

    /// Solves the feasibility problem even when the model has an objective.
    pub fn solve_feasibility(&mut self) -> Result<LmiSolution, LmiError> {
        self.solve_mode(Mode::Feasibility)
    }

    /// The largest relative margin `t` with which the strict constraints can hold together
    /// (`D F D ⪰ tI` for each, every scalar unknown within the feasibility box: the problem of
    /// [`Model::solve_feasibility`]), solved on a copy, so that the model keeps its lowered
    /// problem and its warm start. `Ok(None)` when the model has no strict constraint or the
    /// feasibility problem ends neither `optimal` nor `reduced_accuracy`. A margin at the
    /// solver's tolerance or below means that the constraints have no strictly feasible
    /// point: they hold only on the boundary, if at all, and an interior-point solve of the
    /// model itself then stalls (its dual's optimal set is unbounded).
    ///
    /// ```
    /// use lmi_dsl::prelude::*;
    /// use faer::mat;
    /// let mut m = Model::new();
    /// let p = m.sym("P", 2);
    /// m.add("P > 0", lmi!{ p > 0 })?;
    /// // A rotation: AᵀP + PA ≺ 0 has no solution, AᵀP + PA = 0 with P = I is the boundary.
    /// let a = mat![[0.0, 1.0], [-1.0, 0.0]];
    /// m.add("Lyapunov", lmi!{ sm(a.t() * p) < 0 })?;
    /// let t = m.largest_strict_margin()?.expect("solved");
    /// assert!(t.abs() < 1e-6, "{t}");
    /// # Ok::<(), lmi_dsl::LmiError>(())
    /// ```
    pub fn largest_strict_margin(&self) -> Result<Option<f64>, LmiError> {
        let sol = self.clone().solve_feasibility()?;
        Ok(match sol.status {
            Status::Optimal | Status::ReducedAccuracy => sol.feasibility_margin,
            _ => None,
        })
    }

    /// The solver settings for a solve that starts now: the model's, with the time limit
    /// shortened to what is left before the deadline ([`Model::set_deadline`]).
    fn settings_now(&self) -> Result<sdp_core::Settings, LmiError> {
        let mut settings = self.settings.clone();
        self.deadline
            .check(|| "the model was lowered: no time was left for the SDP solve".to_string())?;
        if let Some(left) = self.deadline.seconds_left() {
            // (Positive even when the deadline passed since the check: the solve then stops
            // at once with the status `time_limit`.)
            let left = left.max(1e-9);
            settings.time_limit = Some(settings.time_limit.map_or(left, |t| t.min(left)));
        }
        Ok(settings)
    }

    fn solve_mode(&mut self, mode: Mode) -> Result<LmiSolution, LmiError> {
        self.prepare(mode)?;
        let settings = self.settings_now()?;
        let low = self.lowered.as_ref().expect("prepared");
        let mut sol = if self.warm_start {
            let settings = sdp_core::Settings {
                keep_warm_start: true,
                ..settings
            };
            let start = match &self.warm {
                Some((m, lowering, w)) if *m == mode && *lowering == self.lower_count => Some(w),
                _ => None,
            };
            match start {
                Some(w) => self.setup.solve_from(&low.problem, &settings, w)?,
                None => self.setup.solve(&low.problem, &settings)?,
            }
        } else {
            self.setup.solve(&low.problem, &settings)?
        };
        // An infeasible or failed solve's iterate is no start for the next one.
        self.warm = match (sol.status, sol.warm_start.take()) {
            (Status::Optimal, Some(w)) => Some((mode, self.lower_count, w)),
            _ => None,
        };
        let x = low.scalars(&sol.x);
        let values: Vec<Mat<f64>> = self.vars.iter().map(|v| v.value(&x)).collect();
        // The ray's image on each variable: value(x) − value(x − d) (the map is affine).
        let ray = sol.info.recession.as_ref().map(|r| {
            let back: Vec<f64> = sol.x.iter().zip(&r.direction).map(|(a, d)| a - d).collect();
            let xb = low.scalars(&back);
            let mut parts: Vec<(String, Mat<f64>, f64)> = self
                .vars
                .iter()
                .zip(&values)
                .map(|(v, val)| {
                    let b = v.value(&xb);
                    let part =
                        Mat::from_fn(val.nrows(), val.ncols(), |i, j| val[(i, j)] - b[(i, j)]);
                    let size = part.norm_l2();
                    (v.name.clone(), part, size)
                })
                .collect();
            parts.sort_by(|a, b| b.2.total_cmp(&a.2));
            parts.into_iter().map(|(n, m, _)| (n, m)).collect()
        });
        let residuals = self
            .constraints
            .iter()
            .map(|c| {
                let v = c.evaluated.value.value_at(&x);
                let sense = c.constraint.sense;
                let scale = 1.0 + max_abs(v.as_ref());
                let (margin, scaled_margin) = if sense == Sense::Eq {
                    (-max_abs(v.as_ref()), None)
                } else {
                    let d: Vec<f64> = strict_weights(&c.evaluated.value)
                        .iter()
                        .map(|w| w.sqrt().recip())
                        .collect();
                    let dvd = Mat::from_fn(v.nrows(), v.ncols(), |i, j| d[i] * v[(i, j)] * d[j]);
                    (
                        sdp_core::linalg::min_eigenvalue(v.as_ref()),
                        Some(sdp_core::linalg::min_eigenvalue(dvd.as_ref())),
                    )
                };
                let strict_margin = (sense.is_strict() && mode == Mode::Optimize)
                    .then(|| c.constraint.margin.unwrap_or(self.strict_margin));
                let satisfied = match scaled_margin {
                    Some(s) if sense.is_strict() => s > 0.0,
                    _ => margin >= -1e-7 * scale,
                };
                Residual {
                    name: c.name.clone(),
                    sense,
                    size: (v.nrows(), v.ncols()),
                    margin,
                    scaled_margin,
                    strict_margin,
                    satisfied,
                }
            })
            .collect();
        let objective = match (&self.objective, mode) {
            (Some(o), Mode::Optimize) => Some(o.value.value_at(&x)[(0, 0)]),
            _ => None,
        };
        let feasibility_margin = low.t_var.map(|t| sol.x[t]);
        Ok(LmiSolution {
            status: sol.status,
            objective,
            feasibility_margin,
            residuals,
            ray,
            sdp: sol,
            model: self.id,
            names: self.vars.iter().map(|v| v.name.clone()).collect(),
            values,
            strict_required: self.strict_margin,
        })
    }

    /// Solves the generalised eigenvalue problem `minimise λ subject to A(x) ≺ λ B(x)` (and
    /// the model's other constraints), like LMI Lab's `gevp`, by bisection on `λ` over
    /// `[lo, hi]` until the bracket is shorter than `tol` (or its ends are adjacent floating-point
    /// numbers, when `tol` is below their spacing). `λ` is a 1×1 [`Param`] used in
    /// the constraints (e.g. `lmi!{ sm(a.t() * p) < lam * (2.0 * p) }`); the model must also
    /// contain `B(x) ≻ 0`. Each step is a feasibility solve that re-uses the lowered SDP.
    ///
    /// Errors if `λ = hi` is infeasible. If `λ = lo` is already feasible it is returned.
    ///
    /// ```
    /// use lmi_dsl::prelude::*;
    /// use faer::mat;
    /// // Decay rate: the largest α with AᵀP + PA ≺ −2αP, P ≻ 0; here α = 1.
    /// let a = mat![[-1.0, 1.0], [0.0, -2.0]];
    /// let mut m = Model::new();
    /// let p = m.sym("P", 2);
    /// let lam = m.param_scalar("lambda", 0.0);
    /// m.add("P > 0", lmi!{ p > 0 })?;
    /// m.add("decay", lmi!{ sm(a.t() * p) < lam * (2.0 * p) })?;
    /// let g = m.gevp(lam, -10.0, 10.0, 1e-6)?;
    /// assert!((g.lambda + 1.0).abs() < 1e-4); // λ = −α
    /// # Ok::<(), lmi_dsl::LmiError>(())
    /// ```
    pub fn gevp(
        &mut self,
        lambda: Param,
        lo: f64,
        hi: f64,
        tol: f64,
    ) -> Result<GevpSolution, LmiError> {
        if !(lo.is_finite() && hi.is_finite() && lo < hi && tol > 0.0) {
            return Err(LmiError::new(
                ErrorKind::Gevp,
                format!(
                    "gevp needs finite lo < hi and tol > 0 (got lo = {lo}, hi = {hi}, tol = {tol})"
                ),
            ));
        }
        if (lambda.rows, lambda.cols) != (1, 1) {
            return Err(LmiError::new(
                ErrorKind::Dimension,
                format!(
                    "λ must be a 1×1 parameter, it is {}",
                    sz(lambda.rows, lambda.cols)
                ),
            ));
        }
        let mut solves = 0;
        let mut try_at = |m: &mut Model, l: f64| -> Result<LmiSolution, LmiError> {
            m.set_param_scalar(lambda, l)?;
            solves += 1;
            m.solve_feasibility()
        };
        let at_hi = try_at(self, hi)?;
        if !at_hi.is_feasible() {
            return Err(LmiError::new(
                ErrorKind::Gevp,
                format!(
                    "the constraints are infeasible at the upper end λ = {hi} (status {}, margin {:?}); raise hi",
                    at_hi.status, at_hi.feasibility_margin
                ),
            ));
        }
        let at_lo = try_at(self, lo)?;
        if at_lo.is_feasible() {
            return Ok(GevpSolution {
                lambda: lo,
                lower: lo,
                solution: at_lo,
                solves,
            });
        }
        let (mut lo, mut hi, mut best) = (lo, hi, at_hi);
        while hi - lo > tol {
            let mid = 0.5 * (lo + hi);
            // A bracket of adjacent floating-point numbers cannot shrink further: a `tol`
            // below their spacing (1e-12 at λ ≈ −1e5, where it is 1.5e-11) once looped forever.
            if mid <= lo || mid >= hi {
                break;
            }
            let s = try_at(self, mid)?;
            if s.is_feasible() {
                hi = mid;
                best = s;
            } else {
                lo = mid;
            }
        }
        self.set_param_scalar(lambda, hi)?;
        Ok(GevpSolution {
            lambda: hi,
            lower: lo,
            solution: best,
            solves,
        })
    }
}
