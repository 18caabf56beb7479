//! Error building blocks shared by every module of the crate.
//!
//! Each module has its own error enum (`ModelError`, `RiccatiError`, …); the two structs here are
//! the input-validation failures they all have in common, so that every message names the matrix
//! and the sizes involved.

use thiserror::Error;

/// A matrix argument has the wrong shape.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{matrix} must be {expected}, but it is {rows}×{cols}")]
pub struct ShapeError {
    /// Name of the offending matrix in the paper's notation (e.g. `"Bu"`, `"R"`).
    pub matrix: String,
    /// Human-readable expected shape, e.g. `"4×4 (n×n, n = 4 from A)"`.
    pub expected: String,
    /// Actual number of rows.
    pub rows: usize,
    /// Actual number of columns.
    pub cols: usize,
}

/// A matrix argument contains NaN or ±∞.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{matrix} ({rows}×{cols}) contains the non-finite entry {value} at ({row}, {col})")]
pub struct NonFiniteError {
    /// Name of the offending matrix.
    pub matrix: String,
    /// Row of the first non-finite entry (0-based).
    pub row: usize,
    /// Column of the first non-finite entry (0-based).
    pub col: usize,
    /// The entry itself.
    pub value: f64,
    /// Number of rows of the matrix.
    pub rows: usize,
    /// Number of columns of the matrix.
    pub cols: usize,
}
