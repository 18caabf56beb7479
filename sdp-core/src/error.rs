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
    /// `m` so large that the problem's vectors of length `m` cannot be allocated.
    #[error("m = {m} variables: the problem's vectors of that length cannot be allocated")]
    TooManyVariables {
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
    #[error("setting `{name}` = {value:?} must lie in (0, 1)")]
    Tolerance {
        /// Setting name.
        name: &'static str,
        /// Value given.
        value: f64,
    },
    /// A non-positive or NaN limit.
    #[error("setting `{name}` = {value:?} must be positive")]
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
    /// The settings are invalid ([`crate::Settings::validate`]); nothing was solved.
    #[error("invalid settings: {0}")]
    Settings(#[from] SettingsError),
    /// The solve would need more working memory than allowed ([`crate::memory`]); nothing
    /// was allocated.
    #[error("the problem is too large to solve here: {what}")]
    TooLarge {
        /// Estimated bytes.
        needed: u64,
        /// The limit, in bytes ([`crate::Settings::memory_limit`] or the physical memory).
        limit: u64,
        /// The estimate's largest parts (the Schur complement, the largest block) and the
        /// limit's source.
        what: String,
    },
    /// A number of the data beyond the solver's range ([`crate::MAX_MAGNITUDE`]): the
    /// products of two such numbers overflow (SDPLIB's truss1 with every `Fᵢ` scaled by
    /// 1e200 ran to the iteration limit, a 2×2 problem with entries of 1e308 was declared
    /// dual infeasible). Nothing was solved.
    #[error("{place} = {value:e} is beyond the solver's range (|value| ≤ {limit:e}, so that products of two numbers of the data stay finite); rescale the problem's units")]
    OutOfRange {
        /// Where: `c5`, or `F3 block 2 entry (1, 4)` (1-based, as in an SDPA file).
        place: String,
        /// The number.
        value: f64,
        /// [`crate::MAX_MAGNITUDE`].
        limit: f64,
    },
    /// The problem and the solver were set up for different structures.
    #[error("the new problem data has a different structure (blocks or sparsity) from the one the solver was set up for")]
    StructureChanged,
    /// A warm start ([`crate::solve_from`]) that does not fit the problem.
    #[error("warm start: {what}")]
    WarmStart {
        /// What does not fit, with the block and the sizes.
        what: String,
    },
    /// The time limit ([`crate::Settings::time_limit`]) passed in the set-up, before there
    /// was a starting point to return within 10 % of it: there is no answer. (Once the
    /// starting point exists, a limit ends the solve with [`crate::Status::TimeLimit`] and
    /// the last iterate instead.)
    #[error("the time limit passed while {stage}, after {seconds:.3} s; no answer")]
    TimeLimit {
        /// What the set-up was doing: "equilibrating the data", "building the standard
        /// form", "testing the constraints' independence" or "forming the starting point".
        stage: &'static str,
        /// Seconds since the solve began.
        seconds: f64,
    },
}

/// An error reading or writing an SDPA sparse file (`.dat-s`); see [`crate::sdpa`].
///
/// Every parse error names the 1-based line of the file and what was expected there.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum SdpaError {
    /// The file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The operating system's message.
        message: String,
    },
    /// A byte that cannot be in an SDPA text file (a NUL byte, or not UTF-8): a binary file
    /// or a device such as `/dev/zero`. Reading stops there.
    #[error(
        "line {line}: byte {offset} of the file is not text ({what}); the file must be plain text"
    )]
    NotText {
        /// 1-based line of the byte.
        line: usize,
        /// 0-based offset of the byte in the file.
        offset: u64,
        /// What the byte is (`a NUL byte`, `invalid UTF-8`).
        what: String,
    },
    /// The file is longer than the reader's limit (see [`crate::sdpa::read_file_within`]).
    #[error("{path}: longer than {limit} bytes, the most this reader holds in memory")]
    TooLong {
        /// The file.
        path: std::path::PathBuf,
        /// The limit in bytes.
        limit: u64,
    },
    /// The deadline of [`crate::sdpa::read_file_until`] passed before the file was read.
    #[error("the time limit passed while {stage}")]
    TimeLimit {
        /// What was being done and how far it had come: reading the file (the bytes read),
        /// parsing its entries (the line reached) or sorting them once all were read.
        stage: String,
    },
    /// The file ended before the data were complete.
    #[error("line {line}: unexpected end of file: expected {expected}")]
    Truncated {
        /// The last line of the file.
        line: usize,
        /// What was still missing.
        expected: String,
    },
    /// Something other than what the format requires at this place.
    #[error("line {line}: expected {expected}, found {found}")]
    Expected {
        /// 1-based line.
        line: usize,
        /// What the format requires here.
        expected: String,
        /// What the file has.
        found: String,
    },
    /// A token that should be a number is not one.
    #[error("line {line}: {what} `{token}` is not a number")]
    NotANumber {
        /// 1-based line.
        line: usize,
        /// Which field (`value`, `c1`, ...).
        what: String,
        /// The offending text.
        token: String,
    },
    /// A token that should be an integer is not one (or is out of range).
    #[error("line {line}: {what} `{token}` is not an integer")]
    NotAnInteger {
        /// 1-based line.
        line: usize,
        /// Which field (`m`, `matno`, ...).
        what: String,
        /// The offending text.
        token: String,
    },
    /// A NaN or infinite number (also numbers overflowing `f64`).
    #[error("line {line}: {what} `{token}` is NaN or infinite")]
    NonFinite {
        /// 1-based line.
        line: usize,
        /// Which field.
        what: String,
        /// The offending text.
        token: String,
    },
    /// A block size of zero.
    #[error("line {line}: block size 0 (block {block}); sizes must be nonzero")]
    ZeroBlockSize {
        /// 1-based line.
        line: usize,
        /// 1-based block.
        block: usize,
    },
    /// A declared size beyond what the reader accepts (guards against unbounded allocation).
    #[error("line {line}: {what} = {value} is too large (the limit is {limit})")]
    TooLarge {
        /// 1-based line.
        line: usize,
        /// Which quantity (`m`, `nblocks`, `total block size`).
        what: String,
        /// The value declared.
        value: u128,
        /// The limit.
        limit: u128,
    },
    /// A negative count or index where the format needs a nonnegative or positive one.
    #[error("line {line}: {what} = {value} is out of range ({expected})")]
    OutOfRange {
        /// 1-based line.
        line: usize,
        /// Which field.
        what: String,
        /// The value given.
        value: i64,
        /// The admissible range, in words.
        expected: String,
    },
    /// A block number beyond the block structure.
    #[error("line {line}: block {block} does not exist (nblocks = {nblocks})")]
    BlockIndex {
        /// 1-based line.
        line: usize,
        /// The 1-based block given.
        block: i64,
        /// Number of blocks.
        nblocks: usize,
    },
    /// An entry outside its block.
    #[error("line {line}: entry ({row}, {col}) outside block {block} of size {size}×{size}")]
    EntryOutside {
        /// 1-based line.
        line: usize,
        /// 1-based block.
        block: usize,
        /// Row as given.
        row: i64,
        /// Column as given.
        col: i64,
        /// Block order.
        size: usize,
    },
    /// The data are well formed but describe an invalid problem.
    #[error("line {line}: {source}")]
    Problem {
        /// 1-based line.
        line: usize,
        /// What the problem builder reported.
        source: ProblemError,
    },
}
