//! Typed errors. Every message names the place: the matrix `Fᵢ`, the block and the
//! (row, column) with the sizes involved (1-based, as SDPA files count), or the file line.

use thiserror::Error;

/// An invalid problem given to [`crate::ProblemBuilder`].
#[derive(Clone, Debug, PartialEq, Error)]
pub enum ProblemError {
    /// The block structure is empty.
    #[error("the problem has no blocks")]
    NoBlocks,
    /// A block of order 0.
    #[error("block {block} has size 0")]
    EmptyBlock {
        /// 1-based block number.
        block: usize,
    },
    /// A matrix index beyond `m`.
    #[error("matrix F{matrix} does not exist: the problem has m = {m} variables (F0..F{m})")]
    MatrixIndex {
        /// The matrix index given.
        matrix: usize,
        /// Number of variables.
        m: usize,
    },
    /// A variable index beyond `m`.
    #[error("variable x{var} does not exist: the problem has m = {m} variables")]
    VariableIndex {
        /// 1-based variable.
        var: usize,
        /// Number of variables.
        m: usize,
    },
    /// A block index beyond the structure.
    #[error("F{matrix}: block {block} does not exist (the problem has {nblocks} blocks)")]
    BlockIndex {
        /// Matrix index.
        matrix: usize,
        /// 1-based block.
        block: usize,
        /// Number of blocks.
        nblocks: usize,
    },
    /// An entry outside its block.
    #[error("F{matrix}, block {block}: entry ({row}, {col}) is outside the {size}×{size} block")]
    EntryIndex {
        /// Matrix index.
        matrix: usize,
        /// 1-based block.
        block: usize,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// Block order.
        size: usize,
    },
    /// An off-diagonal entry in a diagonal (LP) block.
    #[error("F{matrix}, block {block}: entry ({row}, {col}) is off the diagonal of a diagonal (LP) block")]
    OffDiagonal {
        /// Matrix index.
        matrix: usize,
        /// 1-based block.
        block: usize,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
    },
    /// A NaN or infinite entry.
    #[error("F{matrix}, block {block}: entry ({row}, {col}) is NaN or infinite")]
    NonFiniteEntry {
        /// Matrix index.
        matrix: usize,
        /// 1-based block.
        block: usize,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
    },
    /// A NaN or infinite objective coefficient.
    #[error("objective coefficient c{var} is NaN or infinite")]
    NonFiniteObjective {
        /// 1-based variable.
        var: usize,
    },
    /// An objective vector of the wrong length.
    #[error("objective has {found} coefficients, the problem has m = {expected} variables")]
    ObjectiveLength {
        /// m.
        expected: usize,
        /// Length given.
        found: usize,
    },
}

/// An invalid setting given to [`crate::SettingsBuilder`].
#[derive(Clone, Debug, PartialEq, Error)]
pub enum SettingsError {
    /// A tolerance outside (0, 1).
    #[error("setting `{name}` = {value} must lie in (0, 1)")]
    Tolerance {
        /// Setting name.
        name: &'static str,
        /// Value given.
        value: f64,
    },
    /// A non-positive or NaN limit.
    #[error("setting `{name}` = {value} must be positive")]
    NotPositive {
        /// Setting name.
        name: &'static str,
        /// Value given.
        value: f64,
    },
}

/// An error from the solver itself (not a solve status: those are in [`crate::Status`]).
#[derive(Clone, Debug, PartialEq, Error)]
pub enum SolveError {
    /// The problem and the solver were set up for different structures.
    #[error("the new problem data has a different structure (blocks or sparsity) from the one the solver was set up for")]
    StructureChanged,
}
