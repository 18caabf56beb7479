//! The problem data in SDPA form.
//!
//! Primal: minimise `cᵀx` subject to `X = Σᵢ xᵢ Fᵢ − F₀ ⪰ 0`.
//! Dual: maximise `⟨F₀, Y⟩` subject to `⟨Fᵢ, Y⟩ = cᵢ` (i = 1..m), `Y ⪰ 0`.
//!
//! `X`, `Y` and every `Fᵢ` are block diagonal with the same structure: dense symmetric
//! blocks ([`Block::Psd`]) and diagonal blocks ([`Block::Diag`], SDPA's negative block size,
//! the nonnegative orthant of an LP). Each `Fᵢ` is stored sparsely as a list of upper-triangle
//! [`Entry`]s.

use crate::clock::Clock;
use crate::error::ProblemError;
use serde::{Deserialize, Serialize};

/// One diagonal block of the block structure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Block {
    /// A dense symmetric `n×n` block constrained to the positive semidefinite cone.
    Psd(usize),
    /// A diagonal `n×n` block: `n` scalars constrained to be nonnegative (an LP block).
    Diag(usize),
}

impl Block {
    /// The order `n` of the block.
    pub fn dim(&self) -> usize {
        match *self {
            Block::Psd(n) | Block::Diag(n) => n,
        }
    }

    /// The block size as SDPA writes it: positive for [`Block::Psd`], negative for [`Block::Diag`].
    pub fn sdpa_size(&self) -> i64 {
        match *self {
            Block::Psd(n) => n as i64,
            Block::Diag(n) => -(n as i64),
        }
    }

    /// `true` for a diagonal (LP) block.
    pub fn is_diag(&self) -> bool {
        matches!(self, Block::Diag(_))
    }
}

/// One nonzero entry of a constraint matrix `Fᵢ`, in 0-based block coordinates with
/// `row ≤ col` (the upper triangle; the lower one follows by symmetry).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Index of the block in [`Problem::blocks`].
    pub block: usize,
    /// Row inside the block, `row ≤ col`.
    pub row: usize,
    /// Column inside the block.
    pub col: usize,
    /// The value; never zero, NaN or infinite in a built [`Problem`].
    pub value: f64,
}

/// A validated SDP in SDPA form (see the [module documentation](self)).
///
/// Built with [`ProblemBuilder`]; every entry list is sorted by `(block, row, col)`, has no
/// duplicates, no zeros and no non-finite values.
///
/// ```
/// use sdp_core::{Block, ProblemBuilder};
/// // minimise x subject to [x 1; 1 x] ⪰ 0  (optimum x = 1)
/// let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 1);
/// b.set_objective(0, 1.0).unwrap();
/// b.add_entry(1, 0, 0, 0, 1.0).unwrap(); // F1 = I
/// b.add_entry(1, 0, 1, 1, 1.0).unwrap();
/// b.add_entry(0, 0, 0, 1, -1.0).unwrap(); // F0 = [0 -1; -1 0]
/// let p = b.build().unwrap();
/// assert_eq!(p.num_vars(), 1);
/// assert_eq!(p.entries(1).len(), 2);
/// ```
///
/// Deserialised problems are validated as the builder validates them (a serialised problem
/// read back is the same problem; one edited by hand gets the builder's errors):
///
/// ```
/// use sdp_core::Problem;
/// let bad = r#"{"blocks":[{"Psd":2}],"c":[1.0],"matrices":[[],[{"block":5,"row":0,"col":0,"value":1.0}]]}"#;
/// let e = serde_json::from_str::<Problem>(bad).unwrap_err();
/// assert!(e.to_string().contains("block 6 does not exist"), "{e}");
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ProblemParts")]
pub struct Problem {
    blocks: Vec<Block>,
    c: Vec<f64>,
    /// `matrices[0]` is `F₀`, `matrices[i]` is `Fᵢ`.
    matrices: Vec<Vec<Entry>>,
}

/// A [`Problem`] as serialised, before validation.
#[derive(Deserialize)]
struct ProblemParts {
    blocks: Vec<Block>,
    c: Vec<f64>,
    matrices: Vec<Vec<Entry>>,
}

impl TryFrom<ProblemParts> for Problem {
    type Error = ProblemError;

    /// Through [`ProblemBuilder`]: every index and value checked, duplicates summed.
    fn try_from(parts: ProblemParts) -> Result<Self, ProblemError> {
        let m = parts.c.len();
        if parts.matrices.len() > m + 1 {
            return Err(ProblemError::MatrixIndex {
                matrix: parts.matrices.len() - 1,
                m,
            });
        }
        let mut b = ProblemBuilder::new(parts.blocks, m);
        for (i, &v) in parts.c.iter().enumerate() {
            b.set_objective(i, v)?;
        }
        for (i, list) in parts.matrices.iter().enumerate() {
            for e in list {
                b.add_entry(i, e.block, e.row, e.col, e.value)?;
            }
        }
        b.build()
    }
}

impl Problem {
    /// A problem from parts already in a built problem's form (every entry inside its
    /// block, on the diagonal of a diagonal block, nonzero, finite, the lists sorted by
    /// `(block, row, col)` without duplicates): the rewrite passes' output.
    pub(crate) fn from_parts(blocks: Vec<Block>, c: Vec<f64>, matrices: Vec<Vec<Entry>>) -> Self {
        debug_assert!(matrices.iter().all(|list| {
            list.windows(2)
                .all(|w| (w[0].block, w[0].row, w[0].col) < (w[1].block, w[1].row, w[1].col))
                && list.iter().all(|e| {
                    e.row <= e.col
                        && e.col < blocks[e.block].dim()
                        && (!blocks[e.block].is_diag() || e.row == e.col)
                })
        }));
        Problem {
            blocks,
            c,
            matrices,
        }
    }

    /// Number of variables `m` (the length of `x` and `c`).
    pub fn num_vars(&self) -> usize {
        self.c.len()
    }

    /// The block structure.
    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    /// The objective vector `c`.
    pub fn c(&self) -> &[f64] {
        &self.c
    }

    /// The entries of `F_matrix` (`matrix = 0` is `F₀`, `1..=m` are `F₁..F_m`), sorted by
    /// `(block, row, col)`.
    ///
    /// # Panics
    /// If `matrix > m`.
    pub fn entries(&self, matrix: usize) -> &[Entry] {
        &self.matrices[matrix]
    }

    /// Total order of the block-diagonal matrices (sum of block dimensions).
    pub fn total_dim(&self) -> usize {
        self.blocks.iter().map(Block::dim).sum()
    }

    /// Number of stored nonzeros over `F₀..F_m`.
    pub fn nnz(&self) -> usize {
        self.matrices.iter().map(Vec::len).sum()
    }

    /// Returns a copy with a new objective vector `c` (same structure), for re-solving with
    /// new data.
    pub fn with_objective(&self, c: Vec<f64>) -> Result<Problem, ProblemError> {
        if c.len() != self.c.len() {
            return Err(ProblemError::ObjectiveLength {
                expected: self.c.len(),
                found: c.len(),
            });
        }
        if let Some(i) = c.iter().position(|v| !v.is_finite()) {
            return Err(ProblemError::NonFiniteObjective { var: i + 1 });
        }
        let mut p = self.clone();
        p.c = c;
        Ok(p)
    }

    /// `true` when `other` has the same blocks and the same sparsity pattern in every `Fᵢ`
    /// (values may differ). A solver set up for one can be re-used for the other.
    pub fn same_structure(&self, other: &Problem) -> bool {
        self.blocks == other.blocks
            && self.c.len() == other.c.len()
            && self.matrices.iter().zip(&other.matrices).all(|(a, b)| {
                a.len() == b.len()
                    && a.iter()
                        .zip(b)
                        .all(|(x, y)| (x.block, x.row, x.col) == (y.block, y.row, y.col))
            })
    }
}

/// Builds a [`Problem`] entry by entry, validating every index and value.
///
/// Entries given twice for the same position are summed (as SDPA readers do); `(row, col)`
/// may be given in either order; zeros are dropped.
#[derive(Clone, Debug)]
pub struct ProblemBuilder {
    blocks: Vec<Block>,
    m: usize,
    /// `(var, value)` in the order set (a later value replaces an earlier one).
    c: Vec<(usize, f64)>,
    /// `(matrix, entry)` in the order added; grouped by matrix in [`ProblemBuilder::build`].
    entries: Vec<(usize, Entry)>,
}

impl ProblemBuilder {
    /// A builder for `m` variables over the given block structure, with `c = 0` and all
    /// `Fᵢ = 0`. Nothing of size `m` is allocated before [`ProblemBuilder::build`], which
    /// refuses an `m` whose vectors cannot be allocated ([`ProblemError::TooManyVariables`]),
    /// so that a huge `m` is an error, not an abort.
    pub fn new(blocks: Vec<Block>, m: usize) -> Self {
        ProblemBuilder {
            blocks,
            m,
            c: Vec::new(),
            entries: Vec::new(),
        }
    }

    /// Number of variables `m`.
    pub fn num_vars(&self) -> usize {
        self.m
    }

    /// Sets `c_var` (0-based `var`, so `var = 0` is `c₁`).
    pub fn set_objective(&mut self, var: usize, value: f64) -> Result<(), ProblemError> {
        if var >= self.m {
            return Err(ProblemError::VariableIndex {
                var: var + 1,
                m: self.m,
            });
        }
        if !value.is_finite() {
            return Err(ProblemError::NonFiniteObjective { var: var + 1 });
        }
        self.c.push((var, value));
        Ok(())
    }

    /// Adds `value` at `(row, col)` and `(col, row)` of block `block` of `F_matrix`
    /// (`matrix = 0` is `F₀`); all indices 0-based.
    pub fn add_entry(
        &mut self,
        matrix: usize,
        block: usize,
        row: usize,
        col: usize,
        value: f64,
    ) -> Result<(), ProblemError> {
        let m = self.m;
        if matrix > m {
            return Err(ProblemError::MatrixIndex { matrix, m });
        }
        let Some(&b) = self.blocks.get(block) else {
            return Err(ProblemError::BlockIndex {
                matrix,
                block: block + 1,
                nblocks: self.blocks.len(),
            });
        };
        let n = b.dim();
        if row >= n || col >= n {
            return Err(ProblemError::EntryIndex {
                matrix,
                block: block + 1,
                row: row + 1,
                col: col + 1,
                size: n,
            });
        }
        if b.is_diag() && row != col {
            return Err(ProblemError::OffDiagonal {
                matrix,
                block: block + 1,
                row: row + 1,
                col: col + 1,
            });
        }
        if !value.is_finite() {
            return Err(ProblemError::NonFiniteEntry {
                matrix,
                block: block + 1,
                row: row + 1,
                col: col + 1,
            });
        }
        let (row, col) = if row <= col { (row, col) } else { (col, row) };
        self.entries.push((
            matrix,
            Entry {
                block,
                row,
                col,
                value,
            },
        ));
        Ok(())
    }

    /// Validates the block structure, merges duplicates and returns the [`Problem`].
    pub fn build(self) -> Result<Problem, ProblemError> {
        match self.build_until(&mut Clock::none())? {
            Some(problem) => Ok(problem),
            None => unreachable!("a clock without a deadline never passes"),
        }
    }

    /// [`ProblemBuilder::build`], stopped (`Ok(None)`) once `clock` has passed: the reader
    /// of SDPA files builds under the deadline of `lmi solve --time-limit`. Sorting the
    /// entries is the long part with many of them (600,000 entries in 200,000 blocks took
    /// 60 ms, 2026-12-21, unread by the clock before).
    pub(crate) fn build_until(self, clock: &mut Clock) -> Result<Option<Problem>, ProblemError> {
        if self.blocks.is_empty() {
            return Err(ProblemError::NoBlocks);
        }
        if let Some(k) = self.blocks.iter().position(|b| b.dim() == 0) {
            return Err(ProblemError::EmptyBlock { block: k + 1 });
        }
        let m = self.m;
        let too_many = || ProblemError::TooManyVariables { m };
        let mut c: Vec<f64> = Vec::new();
        c.try_reserve_exact(m).map_err(|_| too_many())?;
        c.resize(m, 0.0);
        for &(var, value) in &self.c {
            c[var] = value;
        }
        // The entries grouped by matrix, in the order added (a counting sort).
        let lists = m.checked_add(1).ok_or_else(too_many)?;
        let mut count: Vec<usize> = Vec::new();
        count.try_reserve_exact(lists).map_err(|_| too_many())?;
        count.resize(lists, 0);
        for (matrix, _) in &self.entries {
            count[*matrix] += 1;
        }
        let mut matrices: Vec<Vec<Entry>> = Vec::new();
        matrices.try_reserve_exact(lists).map_err(|_| too_many())?;
        matrices.extend(count.iter().map(|&k| Vec::with_capacity(k)));
        for (matrix, e) in self.entries {
            matrices[matrix].push(e);
        }
        let nblocks = self.blocks.len();
        for list in &mut matrices {
            if clock.passed() || canonicalize(list, nblocks, clock).is_none() {
                return Ok(None);
            }
        }
        for (matrix, list) in matrices.iter().enumerate() {
            if let Some(e) = list.iter().find(|e| !e.value.is_finite()) {
                return Err(ProblemError::NonFiniteEntry {
                    matrix,
                    block: e.block + 1,
                    row: e.row + 1,
                    col: e.col + 1,
                });
            }
        }
        Ok(Some(Problem {
            blocks: self.blocks,
            c,
            matrices,
        }))
    }
}

/// Lists of at least this many entries (and of the number of blocks), over more than one
/// block, are sorted by block with a counting sort and then block by block (see
/// [`canonicalize`]).
const BUCKET_MIN_ENTRIES: usize = 256;

/// Sorts `list` (entries of `blocks` blocks) by `(block, row, col)`, keeping the order added
/// among equal positions, sums duplicates in that order and drops exact zeros; `None` once
/// `clock` has passed (the list is then left in some order).
///
/// A list already in order is only merged. A long one over several blocks is sorted by block
/// with a stable counting sort (linear, read by the clock) and then each block's run by
/// `(row, col)`: the same order as one stable sort by `(block, row, col)`, so the same sums to
/// the bit, and with many small blocks (SDPA files list each block's entries together, not
/// always in order within it) a fraction of a comparison sort's work.
fn canonicalize(list: &mut Vec<Entry>, blocks: usize, clock: &mut Clock) -> Option<()> {
    let key = |e: &Entry| (e.block, e.row, e.col);
    if !list.is_sorted_by_key(key) {
        // (Only where the list has at least as many entries as there are blocks, so that the
        // counts cost no more than the list: a constraint with a few entries in a problem of
        // many blocks is sorted as it stands.)
        if blocks > 1 && list.len() >= BUCKET_MIN_ENTRIES.max(blocks) {
            // `start[k]`: where block `k`'s run begins in the sorted list.
            let mut start = vec![0usize; blocks + 1];
            for e in list.iter() {
                start[e.block + 1] += 1;
            }
            for k in 0..blocks {
                start[k + 1] += start[k];
            }
            let mut sorted = list.clone();
            let mut next = start.clone();
            for e in list.iter() {
                if clock.passed_entry() {
                    return None;
                }
                sorted[next[e.block]] = *e;
                next[e.block] += 1;
            }
            for k in 0..blocks {
                if clock.passed() {
                    return None;
                }
                sort_by_position(&mut sorted[start[k]..start[k + 1]]);
            }
            *list = sorted;
        } else if list.iter().all(|e| e.block == list[0].block) {
            sort_by_position(list);
        } else {
            list.sort_by_key(key);
        }
    }
    // Duplicates (now adjacent) summed into the first of them, in order (`dedup_by` hands
    // each entry with the last one kept).
    list.dedup_by(|e, kept| {
        let same = key(e) == key(kept);
        if same {
            kept.value += e.value;
        }
        same
    });
    list.retain(|e| e.value != 0.0);
    Some(())
}

/// Entries of one block sorted by `(row, col)`, stably (a stable sort by that key).
///
/// SDPA files often list a block's upper triangle by columns, `(1,1), (1,2), (2,2), (1,3),
/// …`; such a run (sorted by `(col, row)`) takes a stable counting sort by row, linear,
/// which gives the same order: within a row the entries come in the order of their columns,
/// and equal positions in the order added. SDPLIB's infp1 (11 lists of 465 entries so
/// ordered): the comparison sort took 1.39 M of its reading's 9.2 M instructions.
fn sort_by_position(run: &mut [Entry]) {
    if run.is_sorted_by_key(|e| (e.row, e.col)) {
        return;
    }
    if run.len() >= ROW_COUNTING_MIN && run.is_sorted_by_key(|e| (e.col, e.row)) {
        let rows = run.iter().map(|e| e.row).max().map_or(0, |r| r + 1);
        // (Rows bounded by the run's length, so that the counts cost no more than it.)
        if rows <= run.len() {
            let mut start = vec![0usize; rows + 1];
            for e in run.iter() {
                start[e.row + 1] += 1;
            }
            for r in 0..rows {
                start[r + 1] += start[r];
            }
            let copy = run.to_vec();
            for e in copy {
                run[start[e.row]] = e;
                start[e.row] += 1;
            }
            return;
        }
    }
    run.sort_by_key(|e| (e.row, e.col));
}

/// Runs of at least this many entries, listed by columns, take [`sort_by_position`]'s
/// counting sort.
const ROW_COUNTING_MIN: usize = 32;

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference order of [`canonicalize`]: one stable sort by `(block, row, col)`, then
    /// duplicates summed in the order added and zeros dropped (what it did before the
    /// counting sort by block, 2026-12-21).
    fn canonical_by_one_sort(list: &[Entry]) -> Vec<Entry> {
        let mut sorted = list.to_vec();
        sorted.sort_by_key(|e| (e.block, e.row, e.col));
        let mut out: Vec<Entry> = Vec::new();
        for e in sorted {
            match out.last_mut() {
                Some(l) if (l.block, l.row, l.col) == (e.block, e.row, e.col) => l.value += e.value,
                _ => out.push(e),
            }
        }
        out.retain(|e| e.value != 0.0);
        out
    }

    proptest::proptest! {
        /// The counting sort by block and the sort of each block's run give the reference's
        /// entries to the bit (values summed in the same order), on lists long enough for
        /// it, shorter ones (one sort) and ones already in order, with many duplicates and
        /// cancelling values.
        #[test]
        fn canonical_order_is_that_of_one_stable_sort(
            raw in proptest::collection::vec(
                (0usize..40, 0usize..12, 0usize..12, -3i32..4, 0u32..1000),
                0..2000,
            ),
            blocks in 1usize..=40,
            order in 0u8..3,
        ) {
            let mut list: Vec<Entry> = raw
                .iter()
                .map(|&(block, i, j, v, w)| Entry {
                    block: block % blocks,
                    row: i.min(j),
                    col: i.max(j),
                    // Small integers (exact sums, cancellations) and fractions (sums whose
                    // order shows in the last bits).
                    value: if w % 2 == 0 { f64::from(v) } else { f64::from(w) / 7.0 - 70.0 },
                })
                .collect();
            // In no order, in the canonical one, or by columns within each block (as SDPA
            // files often list a block's upper triangle: `sort_by_position`'s counting sort).
            match order {
                1 => list.sort_by_key(|e| (e.block, e.row, e.col)),
                2 => list.sort_by_key(|e| (e.block, e.col, e.row)),
                _ => {}
            }
            let reference = canonical_by_one_sort(&list);
            canonicalize(&mut list, blocks, &mut Clock::none()).unwrap();
            proptest::prop_assert_eq!(list.len(), reference.len());
            for (a, b) in list.iter().zip(&reference) {
                proptest::prop_assert_eq!((a.block, a.row, a.col), (b.block, b.row, b.col));
                proptest::prop_assert_eq!(a.value.to_bits(), b.value.to_bits());
            }
        }
    }

    /// A clock already passed stops the build (`Ok(None)`), after the checks that come first
    /// (an empty block is still an error); without a deadline it is [`ProblemBuilder::build`].
    #[test]
    fn the_build_stops_on_a_passed_clock() {
        let builder = || {
            let mut b = ProblemBuilder::new(vec![Block::Psd(2); 300], 1);
            for k in (0..300).rev() {
                b.add_entry(1, k, 1, 1, 1.0).unwrap();
                b.add_entry(1, k, 0, 0, 2.0).unwrap();
            }
            b
        };
        let passed = Some(std::time::Instant::now());
        assert!(builder()
            .build_until(&mut Clock::new(passed))
            .unwrap()
            .is_none());
        let later = std::time::Instant::now() + std::time::Duration::from_secs(3600);
        let built = builder()
            .build_until(&mut Clock::new(Some(later)))
            .unwrap()
            .unwrap();
        assert_eq!(built, builder().build().unwrap());
        assert_eq!(built.entries(1).len(), 600);
        assert_eq!((built.entries(1)[0].block, built.entries(1)[0].row), (0, 0));
        let empty = ProblemBuilder::new(vec![Block::Psd(0)], 1);
        assert!(matches!(
            empty.build_until(&mut Clock::new(passed)),
            Err(ProblemError::EmptyBlock { block: 1 })
        ));
    }

    #[test]
    fn duplicates_are_summed_and_zeros_dropped() {
        let mut b = ProblemBuilder::new(vec![Block::Psd(3)], 1);
        b.add_entry(1, 0, 2, 1, 1.5).unwrap();
        b.add_entry(1, 0, 1, 2, 0.5).unwrap();
        b.add_entry(1, 0, 0, 0, 1.0).unwrap();
        b.add_entry(1, 0, 0, 0, -1.0).unwrap();
        let p = b.build().unwrap();
        assert_eq!(
            p.entries(1),
            &[Entry {
                block: 0,
                row: 1,
                col: 2,
                value: 2.0
            }]
        );
    }

    #[test]
    fn deserialised_problems_are_validated() {
        let mut b = ProblemBuilder::new(vec![Block::Psd(2), Block::Diag(3)], 2);
        b.set_objective(1, -2.5).unwrap();
        b.add_entry(1, 0, 1, 0, 1.5).unwrap();
        b.add_entry(2, 1, 2, 2, 4.0).unwrap();
        b.add_entry(0, 0, 0, 0, 1.0).unwrap();
        let p = b.build().unwrap();
        let text = serde_json::to_string(&p).unwrap();
        assert_eq!(serde_json::from_str::<Problem>(&text).unwrap(), p);
        let err = |t: &str| serde_json::from_str::<Problem>(t).unwrap_err().to_string();
        let e = err(
            r#"{"blocks":[{"Psd":2}],"c":[1.0],"matrices":[[],[{"block":0,"row":0,"col":2,"value":1.0}]]}"#,
        );
        assert!(e.contains("outside the 2×2 block"), "{e}");
        let e = err(
            r#"{"blocks":[{"Diag":2}],"c":[1.0],"matrices":[[],[{"block":0,"row":0,"col":1,"value":1.0}]]}"#,
        );
        assert!(e.contains("off the diagonal"), "{e}");
        let e = err(r#"{"blocks":[],"c":[],"matrices":[[]]}"#);
        assert!(e.contains("no blocks"), "{e}");
        let e = err(r#"{"blocks":[{"Psd":1}],"c":[1.0],"matrices":[[],[],[]]}"#);
        assert!(e.contains("F2 does not exist"), "{e}");
        let e = err(r#"{"blocks":[{"Psd":0}],"c":[],"matrices":[[]]}"#);
        assert!(e.contains("size 0"), "{e}");
    }

    /// `new` allocated `m` numbers and `m + 1` lists at once: `m = usize::MAX` panicked in
    /// a capacity overflow and `m = 2⁴⁰` aborted on an 8 TB allocation. Now nothing of size
    /// `m` is allocated before `build`, which refuses what it cannot allocate.
    #[test]
    fn an_enormous_m_is_an_error_not_an_abort() {
        for m in [usize::MAX, 1usize << 40, 1usize << 60] {
            let mut b = ProblemBuilder::new(vec![Block::Psd(1)], m);
            assert_eq!(b.num_vars(), m);
            b.set_objective(m - 1, 1.0).unwrap();
            b.add_entry(m, 0, 0, 0, 1.0).unwrap();
            match b.build() {
                Err(ProblemError::TooManyVariables { m: k }) => assert_eq!(k, m),
                other => panic!("m = {m}: {other:?}"),
            }
        }
        // Set twice: the later value stands; entries keep their matrices.
        let mut b = ProblemBuilder::new(vec![Block::Diag(2)], 2);
        b.set_objective(1, 3.0).unwrap();
        b.set_objective(1, 4.0).unwrap();
        b.add_entry(2, 0, 1, 1, 5.0).unwrap();
        b.add_entry(0, 0, 0, 0, 6.0).unwrap();
        let p = b.build().unwrap();
        assert_eq!(p.c(), &[0.0, 4.0]);
        assert_eq!(p.entries(0).len(), 1);
        assert!(p.entries(1).is_empty());
        assert_eq!(p.entries(2)[0].value, 5.0);
    }

    #[test]
    fn bad_indices_are_errors_naming_the_place() {
        let mut b = ProblemBuilder::new(vec![Block::Psd(2), Block::Diag(3)], 2);
        let e = b.add_entry(2, 0, 2, 0, 1.0).unwrap_err();
        assert!(e.to_string().contains("block 1"), "{e}");
        assert!(e.to_string().contains("2×2"), "{e}");
        assert!(b.add_entry(3, 0, 0, 0, 1.0).is_err());
        assert!(b.add_entry(1, 2, 0, 0, 1.0).is_err());
        let e = b.add_entry(1, 1, 0, 1, 1.0).unwrap_err();
        assert!(matches!(e, ProblemError::OffDiagonal { .. }));
        assert!(b.add_entry(1, 1, 0, 0, f64::NAN).is_err());
        assert!(b.set_objective(0, f64::INFINITY).is_err());
        assert!(ProblemBuilder::new(vec![], 1).build().is_err());
        assert!(ProblemBuilder::new(vec![Block::Psd(0)], 1).build().is_err());
    }
}
