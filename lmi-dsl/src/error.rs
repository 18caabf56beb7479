//! The error type: every error names the constraint, the `(row, column)` block of a block
//! matrix (1-based, as the paper counts) and the sizes involved.

use std::fmt;

/// What went wrong, for matching in code; the message says where and with which sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// Operand sizes do not fit (product, sum, block row or column, sides of an LMI, a
    /// non-square LMI, a non-1×1 objective, a parameter of the wrong size).
    Dimension,
    /// A block matrix gives both `(i, j)` and `(j, i)` explicitly and they are not
    /// transposes of each other (or an off-diagonal part of an LMI is not symmetric).
    MirrorMismatch,
    /// A diagonal block (or a whole LMI) is not symmetric: its expression minus its
    /// transpose is not identically zero in the coefficients.
    NotSymmetric,
    /// A variable or parameter handle that was not declared in this model (or a name that
    /// does not exist).
    UnknownVariable,
    /// A declared variable that no constraint or objective uses.
    UnusedVariable,
    /// NaN or infinity in the data, or a magnitude beyond [`MAX_MAGNITUDE`].
    NonFinite,
    /// A product of two expressions that both depend on variables.
    NotAffine,
    /// The size of an `I` or `0` block could not be inferred from its row and column.
    CannotInferSize,
    /// Equality constraints that cannot all hold.
    InconsistentEquality,
    /// A bad declaration: duplicate or empty name, zero size, a structured entry that does
    /// not parse, a bad setting.
    Declaration,
    /// The generalised eigenvalue bisection could not bracket the optimum.
    Gevp,
    /// The SDP solver failed (not a status: those are in the solution).
    Solver,
    /// A variable, `eye(n)`, `zeros(r, c)` or an intermediate expression would need more
    /// than [`MAX_DENSE_ENTRIES`] stored numbers (sizes near `usize::MAX` included).
    TooLarge,
    /// The model's deadline ([`Model::set_deadline`](crate::Model::set_deadline)) passed
    /// before the work was done: while a constraint or the objective was evaluated and
    /// checked, while the model was lowered, before the SDP solve could start, or in the
    /// solver's own set-up before it had a starting point ([`sdp_core::SolveError::TimeLimit`]).
    /// The message names the stage (e.g. "constraint 'cost\[3\]': the time limit passed while
    /// lowering it to SDP entries"). A solve that reaches the deadline with an iterate is not
    /// an error but the status `time_limit` of its [`LmiSolution`](crate::LmiSolution).
    TimeLimit,
}

/// The largest magnitude a datum (or a coefficient after evaluation) may have. The SDP
/// solver forms squares and products of the data (norms, `X·Z`), which overflow `f64`
/// beyond about 1e154; with data near 1e300 its relative tolerances (relative to the largest
/// datum) also no longer say anything about the other constraints. Larger entries are a
/// [`ErrorKind::NonFinite`] error naming the entry.
pub const MAX_MAGNITUDE: f64 = 1e150;

/// The most numbers one evaluated expression may store: an expression is kept as a dense
/// `r×c` constant and one dense `r×c` coefficient per scalar unknown it depends on, so it
/// stores `(unknowns + 1)·r·c` numbers. 2²⁷ numbers are 1 GiB; a symmetric `n×n` variable
/// stays under the limit up to `n = 125`. Larger declarations and expressions are a
/// [`ErrorKind::TooLarge`] error instead of an allocation failure or an overflow.
pub const MAX_DENSE_ENTRIES: usize = 1 << 27;

/// `Err(TooLarge)` when `(unknowns + 1)·rows·cols` exceeds [`MAX_DENSE_ENTRIES`]
/// (computed without overflow); `what` names the object in the message.
pub(crate) fn check_dense(
    what: &str,
    rows: usize,
    cols: usize,
    unknowns: usize,
) -> Result<(), LmiError> {
    // In u128 with checked products: rows·cols·(unknowns + 1) can exceed even 2¹²⁸.
    let n = (rows as u128)
        .checked_mul(cols as u128)
        .and_then(|rc| rc.checked_mul(unknowns as u128 + 1));
    // Each side on its own too: a `usize::MAX × 0` zero block stores no number, but faer
    // cannot lay out its columns (it panicked in a capacity overflow).
    if rows.max(cols) > MAX_DENSE_ENTRIES {
        return Err(LmiError::new(
            ErrorKind::TooLarge,
            format!(
                "{what} is {}: a side longer than the limit MAX_DENSE_ENTRIES = {MAX_DENSE_ENTRIES}",
                sz(rows, cols)
            ),
        ));
    }
    if n.is_none_or(|n| n > MAX_DENSE_ENTRIES as u128) {
        let n = n.map_or_else(|| "over 2^128".to_string(), |n| n.to_string());
        return Err(LmiError::new(
            ErrorKind::TooLarge,
            format!(
                "{what} is {} with {unknowns} scalar unknowns: {n} stored numbers, more than the limit MAX_DENSE_ENTRIES = {MAX_DENSE_ENTRIES}",
                sz(rows, cols)
            ),
        ));
    }
    Ok(())
}

/// An error in building, lowering or solving an LMI [`Model`](crate::Model).
///
/// Displayed as `constraint 'name', block (i, j): message`; the parts that do not apply
/// are left out.
#[derive(Clone, Debug, PartialEq)]
pub struct LmiError {
    kind: ErrorKind,
    constraint: Option<String>,
    block: Option<(usize, usize)>,
    message: String,
}

impl LmiError {
    pub(crate) fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        LmiError {
            kind,
            constraint: None,
            block: None,
            message: message.into(),
        }
    }

    /// Sets the (1-based) block position unless an inner block matrix already set one.
    pub(crate) fn at_block(mut self, row: usize, col: usize) -> Self {
        if self.block.is_none() {
            self.block = Some((row, col));
        }
        self
    }

    /// Names the constraint (and block (1, 1) when the expression is not a block matrix).
    pub(crate) fn in_constraint(mut self, name: &str) -> Self {
        if self.constraint.is_none() {
            self.constraint = Some(name.to_string());
        }
        self
    }

    /// The class of the error.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The name of the constraint (or `"objective"`) the error is in, if any.
    pub fn constraint(&self) -> Option<&str> {
        self.constraint.as_deref()
    }

    /// The 1-based `(row, column)` of the block the error is in, if any.
    pub fn block(&self) -> Option<(usize, usize)> {
        self.block
    }

    /// The message without the location prefix.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl fmt::Display for LmiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.constraint, self.block) {
            (Some(c), Some((i, j))) => write!(f, "constraint '{c}', block ({i}, {j}): ")?,
            (Some(c), None) => write!(f, "constraint '{c}': ")?,
            (None, Some((i, j))) => write!(f, "block ({i}, {j}): ")?,
            (None, None) => {}
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for LmiError {}

impl From<sdp_core::SolveError> for LmiError {
    fn from(e: sdp_core::SolveError) -> Self {
        match e {
            // The limit passed in the solver's set-up: no answer, as when it passes in the
            // lowering.
            sdp_core::SolveError::TimeLimit { .. } => {
                LmiError::new(ErrorKind::TimeLimit, format!("the SDP solver: {e}"))
            }
            _ => LmiError::new(ErrorKind::Solver, format!("the SDP solver failed: {e}")),
        }
    }
}

impl From<sdp_core::ProblemError> for LmiError {
    fn from(e: sdp_core::ProblemError) -> Self {
        LmiError::new(
            ErrorKind::Solver,
            format!("the lowered SDP was rejected by sdp-core (a bug in lmi-dsl): {e}"),
        )
    }
}

/// Formats a size as `r×c`.
pub(crate) fn sz(r: usize, c: usize) -> String {
    format!("{r}×{c}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The solver's set-up stopped by the limit is a time limit, not a solver failure, and
    /// its message names the stage.
    #[test]
    fn a_solver_time_limit_is_a_time_limit_error() {
        let e = LmiError::from(sdp_core::SolveError::TimeLimit {
            stage: "building the standard form",
            seconds: 0.25,
        });
        assert_eq!(e.kind(), ErrorKind::TimeLimit);
        assert!(
            e.to_string()
                .contains("the time limit passed while building the standard form"),
            "{e}"
        );
        let other = LmiError::from(sdp_core::SolveError::StructureChanged);
        assert_eq!(other.kind(), ErrorKind::Solver);
    }
}
