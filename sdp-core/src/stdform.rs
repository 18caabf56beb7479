//! The solver's standard form, built once per problem: the scaled data with every
//! (constraint, block) pair classified for the Schur complement.
//!
//! Internally the SDPA pair is solved as
//!
//! ```text
//! (P)  min ⟨C,X⟩  s.t. 𝒜(X) = b, X ⪰ 0        (X is SDPA's Y)
//! (D)  max bᵀy    s.t. 𝒜*(y) + Z = C, Z ⪰ 0    (Z is SDPA's X, y = −x)
//! ```
//!
//! with `C = −F̃₀`, `Aᵢ = F̃ᵢ`, `b = c̃` (the equilibrated data of [`crate::scaling`]).

use crate::clock::{drop_later, Clock};
use crate::problem::{Block, Problem};
use crate::scaling::Scaling;
use faer::Mat;

#[cfg(test)]
use crate::ProblemBuilder;

/// The test helper shared with the integration tests.
#[cfg(test)]
#[path = "../tests/support/edit.rs"]
mod test_edit;

/// How the HKM Schur contributions `tr(Aᵢ X Aⱼ Z⁻¹)` of one column `j` in one block are
/// formed (Fujisawa, Kojima and Nakata 1997, formulas F1–F3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Formula {
    /// F1: `G = X Aⱼ Z⁻¹` formed densely (two products), then `⟨Aᵢ, G⟩`.
    Dense,
    /// F2: `T = Aⱼ Z⁻¹` on the nonzero rows of `Aⱼ`, then `(X T)` only where `Aᵢ ≠ 0`.
    RowSparse,
    /// F3: sums over pairs of nonzeros of `Aᵢ` and `Aⱼ`.
    Sparse,
    /// The whole block at once as `Âᵀ K Â`, `K = X ⊛ Z⁻¹` on the block's nonzero positions
    /// (see [`Svec::kron`]); every constraint of such a block has this formula.
    Kronecker,
}

/// One constraint matrix `Aᵢ` restricted to one block.
#[derive(Clone, Debug)]
pub(crate) struct ConstraintBlock {
    /// The constraint (variable) index `i`, 0-based.
    pub var: usize,
    /// Upper-triangle nonzeros `(row, col, value)`, `row ≤ col`.
    pub upper: Vec<(usize, usize, f64)>,
    /// Nonzeros of both triangles (the diagonal once), grouped by row.
    pub full: Vec<(usize, usize, f64)>,
    /// Distinct rows holding a nonzero, sorted.
    pub rows: Vec<usize>,
    /// Start of each row's run in `full` (length `rows.len() + 1`).
    pub row_start: Vec<usize>,
    /// The Schur formula chosen for this column and block.
    pub formula: Formula,
    /// A cover of the nonzeros smaller than half the nonzero rows, if there is one (see
    /// [`Cover`]); the dense formula `X Aⱼ W` then costs `2n²|R|` instead of `n²·rows`.
    pub cover: Option<Cover>,
}

impl ConstraintBlock {
    /// The inner dimension of the dense product `X Aⱼ W`: the nonzero rows, or twice the
    /// cover.
    pub fn dense_rank(&self) -> usize {
        self.cover
            .as_ref()
            .map_or(self.rows.len(), |c| 2 * c.rows.len())
    }
}

/// A set `R` of rows covering every nonzero `(a, b)` of `Aⱼ` (`a ∈ R` or `b ∈ R`). Then
/// `(I − P_R) Aⱼ (I − P_R) = 0`, so `Aⱼ = P_R Aⱼ + (I − P_R) Aⱼ P_R` and, exactly,
///
/// `X Aⱼ W = X[:, R] (Aⱼ W)[R, :] + (X B) W[R, :]`,  `B = ((I − P_R) Aⱼ)[:, R]`,
///
/// two products of inner dimension `|R|`. The Lyapunov constraints `A Eᵢⱼ + Eᵢⱼ Aᵀ` of the
/// control problems have nonzeros in every row but a cover `{i, j}` (SDPLIB control5: the
/// `n²·rows` term falls 8×). Found greedily (the row covering most uncovered nonzeros first).
#[derive(Clone, Debug)]
pub(crate) struct Cover {
    /// `R`, sorted.
    pub rows: Vec<usize>,
    /// Start in `part` of each row of `R` (length `|R| + 1`).
    pub row_start: Vec<usize>,
    /// The nonzeros `(r, c, v)` of both triangles with `r ∈ R`, grouped by row.
    pub part: Vec<(usize, usize, f64)>,
    /// The other nonzeros as `(a, k, v)`: `Aⱼ[a, R[k]] = v` with `a ∉ R` (the entries of `B`).
    pub rest: Vec<(usize, usize, f64)>,
}

impl Cover {
    /// The greedy cover of the nonzeros `full` (both triangles, grouped by the sorted
    /// `rows`), if it has fewer than half as many rows.
    fn of(full: &[(usize, usize, f64)], rows: &[usize], row_start: &[usize]) -> Option<Cover> {
        let nr = rows.len();
        if nr < 4 {
            return None;
        }
        let local = |r: usize| rows.binary_search(&r).expect("a nonzero row");
        // count[k]: uncovered nonzero pairs {rows[k], c} (the diagonal once).
        let mut count: Vec<usize> = (0..nr).map(|k| row_start[k + 1] - row_start[k]).collect();
        let mut chosen = vec![false; nr];
        let mut picked = Vec::new();
        loop {
            let (k, &most) = count
                .iter()
                .enumerate()
                .max_by_key(|&(k, c)| (*c, nr - k))?;
            if most == 0 {
                break;
            }
            if 2 * (picked.len() + 1) >= nr {
                return None;
            }
            chosen[k] = true;
            picked.push(k);
            count[k] = 0;
            for &(_, c, _) in &full[row_start[k]..row_start[k + 1]] {
                let kc = local(c);
                if kc != k && !chosen[kc] {
                    count[kc] -= 1;
                }
            }
        }
        picked.sort_unstable();
        let cover_rows: Vec<usize> = picked.iter().map(|&k| rows[k]).collect();
        let mut part = Vec::new();
        let mut start = Vec::with_capacity(picked.len() + 1);
        for &k in &picked {
            start.push(part.len());
            part.extend_from_slice(&full[row_start[k]..row_start[k + 1]]);
        }
        start.push(part.len());
        let rest = full
            .iter()
            .filter(|(a, _, _)| !chosen[local(*a)])
            .map(|&(a, c, v)| {
                let k = cover_rows.binary_search(&c).expect("covered by its column");
                (a, k, v)
            })
            .collect();
        Some(Cover {
            rows: cover_rows,
            row_start: start,
            part,
            rest,
        })
    }
}

/// One block of the standard form.
#[derive(Clone, Debug)]
pub(crate) struct BlockData {
    pub block: Block,
    /// Upper-triangle nonzeros of `C = −F̃₀` in this block.
    pub c: Vec<(usize, usize, f64)>,
    /// The constraints touching this block: diagonal blocks sorted by variable, dense blocks
    /// in assembly order (`order_for_assembly`).
    pub cons: Vec<ConstraintBlock>,
    /// Diagonal blocks: for each diagonal index, the `(var, value)` touching it, by var.
    pub diag_at: Vec<Vec<(usize, f64)>>,
    /// Dense blocks with F1 columns: the batched form of F1 (see [`Svec`]).
    pub svec: Option<Svec>,
    /// Dense blocks: the nonzeros `full` of every constraint, one after the other in `cons`
    /// order, where the sparse (F3) columns of the Schur assembly read them in one
    /// contiguous pass (`schur::psd_column`); rebuilt by [`classify`].
    pub flat: Vec<(usize, usize, f64)>,
    /// The start of `cons[k]`'s run in `flat` (length `cons.len() + 1`).
    pub flat_start: Vec<usize>,
    /// `cons[k].var`.
    pub flat_var: Vec<usize>,
    /// Dense blocks whose constraints together touch few positions: the rows of each column
    /// of that aggregate pattern, where `𝒜*(y)` can be nonzero (see [`Pattern`]); rebuilt
    /// by [`classify`].
    pub pattern: Option<Pattern>,
    /// The same with `C`'s positions and the diagonal added: where `R_d = C − Z − 𝒜*(y)` and
    /// the directions' `ΔZ` can be nonzero once `Z` starts diagonal (checked at each use,
    /// `work::triple_pattern_blocks`); kept under the same density bound. `X R_d W` and the
    /// corrector's `ΔXa ΔZa W` then take one dense product: `lmi solve` instructions
    /// (2026-12-21) arch0 1,298 M → 1,249 M, mcp100 124 M → 117 M (C is the constraints'
    /// pattern or a sparse Laplacian there; theta's all-ones C makes it dense).
    pub pattern_c: Option<Pattern>,
}

/// The positions of a dense block that some constraint touches, by columns (both
/// triangles): column `k`'s rows are `rows[start[k]..start[k + 1]]`, increasing. Kept only
/// where they are at most a [`SPARSE_PATTERN_DENSITY`] of the block, so that a product
/// `X 𝒜*(y)` taken by these columns (`work::times_pattern_into`) costs a fraction of a dense
/// one. The Newton directions' `X ΔZ W` then take one dense product instead of two
/// (`work::x_dz_w_blocks`, with `X R_d W` from the iteration): `lmi solve` instructions
/// (2026-12-21, callgrind) arch0 1,406 M → 1,298 M, mcp100 135 M → 124 M, theta1 and
/// theta2 −2 %; those four answers change in their last digits (the same statuses and
/// iterations, DIMACS errors within 1e-12 of each other's), the other 24 are identical.
#[derive(Clone, Debug)]
pub(crate) struct Pattern {
    pub start: Vec<usize>,
    pub rows: Vec<usize>,
}

/// See [`Pattern`].
const SPARSE_PATTERN_DENSITY: f64 = 0.25;

impl Pattern {
    /// The aggregate pattern of a dense block's constraints (with `C` and the diagonal:
    /// `with_c`), if sparse enough.
    fn of(bd: &BlockData, with_c: bool) -> Option<Pattern> {
        let n = bd.block.dim();
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); n];
        for cb in &bd.cons {
            for &(a, b, _) in &cb.full {
                cols[b].push(a);
            }
        }
        if with_c {
            for &(a, b, _) in &bd.c {
                cols[b].push(a);
                cols[a].push(b);
            }
            for (k, col) in cols.iter_mut().enumerate() {
                col.push(k);
            }
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut rows = Vec::new();
        start.push(0);
        for col in &mut cols {
            col.sort_unstable();
            col.dedup();
            rows.extend_from_slice(col);
            start.push(rows.len());
            if rows.len() as f64 > SPARSE_PATTERN_DENSITY * (n * n) as f64 {
                return None;
            }
        }
        Some(Pattern { start, rows })
    }
}

/// F1 batched: with `s_j` the vector of `G_j = X Aⱼ Z⁻¹` at the block's nonzero positions
/// (`G_aa` on the diagonal, `G_ab + G_ba` off it), the contributions of all F1 columns are
/// one matrix product `Âᵀ [s_j …]`, `Â` the (positions × constraints) coefficients.
#[derive(Clone, Debug)]
pub(crate) struct Svec {
    /// Upper-triangle positions `(a, b)`, `a ≤ b`, touched by some constraint.
    pub positions: Vec<(usize, usize)>,
    /// `Â`: row = position, column = index into `cons`; empty when `ahat_sparse` holds it.
    pub ahat: Mat<f64>,
    /// `Â` by columns when that is cheaper ([`SparseColumns`]), else `None`.
    pub ahat_sparse: Option<SparseColumns>,
    /// Indices into `cons` of the F1 constraints.
    pub f1: Vec<usize>,
    /// Whether the block is assembled as a whole, `Mᵢⱼ = Âᵢᵀ K Âⱼ` with
    /// `K_pq = tr(S_p X S_q Z⁻¹)` for the positions `p, q` (`S_p = E_ab + E_ba`, or `E_aa`):
    /// `K` costs four products per pair of positions, then `K Âⱼ` one column of `K` per
    /// nonzero of `Aⱼ`, instead of the pairs of nonzeros of every pair of constraints (F3) or
    /// a dense `X Aⱼ Z⁻¹` per constraint (F1). For small blocks with many constraints
    /// (Theorem 1's, order 9). `ahat` is then empty (`entries` holds `Â`).
    pub kron: bool,
    /// With `kron`: per constraint (index into `cons`), its `(position, coefficient)` pairs,
    /// the coefficient halved on the diagonal (see `schur::add_kron`).
    pub entries: Vec<Vec<(usize, f64)>>,
}

/// The columns of a sparse matrix, one after the other: column `k` is
/// `items[start[k]..start[k + 1]]`, `(row, value)` pairs. `Â` is stored so when its
/// products by column, `Σ_{i ≤ j} nnz(Aᵢ)` gathers per F1 column `j`, cost less than the dense
/// product's `positions × (j + 1)` multiply-adds at matmul speed: a block with one dense
/// constraint and many sparse ones (SDPLIB gpp100: 5,050 positions × 101 constraints, 4 MB
/// dense with 1 % nonzeros; of order 600, 870 MB). The control problems' `Â`s stay dense.
#[derive(Clone, Debug)]
pub(crate) struct SparseColumns {
    pub start: Vec<usize>,
    pub items: Vec<(usize, f64)>,
}

/// The equilibrated problem in the solver's standard form.
#[derive(Clone, Debug)]
pub(crate) struct StdForm {
    pub blocks: Vec<BlockData>,
    pub b: Vec<f64>,
    pub m: usize,
    /// For every variable, the `(block, index into blocks[block].cons)` pairs.
    pub var_blocks: Vec<Vec<(usize, usize)>>,
}

impl StdForm {
    /// Builds the standard form of `problem` under `scaling`.
    pub fn new(problem: &Problem, sc: &Scaling) -> Self {
        match Self::new_until(problem, sc, &mut Clock::none()) {
            Some(sf) => sf,
            None => unreachable!("a clock without a deadline never passes"),
        }
    }

    /// [`StdForm::new`], or `None` as soon as `clock` has passed (read once per block part
    /// of a constraint and per block).
    pub fn new_until(problem: &Problem, sc: &Scaling, clock: &mut Clock) -> Option<Self> {
        let m = problem.num_vars();
        let mut blocks: Vec<BlockData> = Vec::with_capacity(problem.blocks().len());
        for &block in problem.blocks() {
            if clock.passed() {
                drop_later(blocks, problem.blocks().len());
                return None;
            }
            blocks.push(BlockData {
                block,
                c: Vec::new(),
                cons: Vec::new(),
                diag_at: if block.is_diag() {
                    vec![Vec::new(); block.dim()]
                } else {
                    Vec::new()
                },
                svec: None,
                flat: Vec::new(),
                flat_start: Vec::new(),
                flat_var: Vec::new(),
                pattern: None,
                pattern_c: None,
            });
        }
        for e in problem.entries(0) {
            let d = &sc.d[e.block];
            blocks[e.block]
                .c
                .push((e.row, e.col, -d[e.row] * d[e.col] * e.value / sc.beta));
        }
        // Every list below is allocated at its final length: with 20,000 blocks of order 2,
        // the slack of lists grown by pushes (a block's constraint list takes room for four
        // at least, 832 bytes) was 6 % of the solve's resident memory.
        let mut cons_per_block = vec![0usize; blocks.len()];
        for i in 0..m {
            let entries = problem.entries(i + 1);
            for (k, e) in entries.iter().enumerate() {
                if k == 0 || entries[k - 1].block != e.block {
                    cons_per_block[e.block] += 1;
                }
            }
        }
        for (bd, &count) in blocks.iter_mut().zip(&cons_per_block) {
            if clock.passed() {
                drop_later(blocks, problem.blocks().len());
                return None;
            }
            bd.cons.reserve_exact(count);
        }
        for i in 0..m {
            let si = sc.s[i];
            let entries = problem.entries(i + 1);
            let mut k = 0;
            while k < entries.len() {
                if clock.passed() {
                    drop_later(blocks, problem.blocks().len());
                    return None;
                }
                let blk = entries[k].block;
                let d = &sc.d[blk];
                let run = entries[k..].iter().take_while(|e| e.block == blk).count();
                let mut upper = Vec::with_capacity(run);
                for e in &entries[k..k + run] {
                    upper.push((e.row, e.col, si * d[e.row] * d[e.col] * e.value));
                }
                k += run;
                let full = both_triangles(&upper, blocks[blk].block.dim());
                let distinct_rows = full
                    .iter()
                    .enumerate()
                    .filter(|&(idx, t)| idx == 0 || full[idx - 1].0 != t.0)
                    .count();
                let mut rows = Vec::with_capacity(distinct_rows);
                let mut row_start = Vec::with_capacity(distinct_rows + 1);
                for (idx, &(r, _, _)) in full.iter().enumerate() {
                    if rows.last() != Some(&r) {
                        rows.push(r);
                        row_start.push(idx);
                    }
                }
                row_start.push(full.len());
                let bd = &mut blocks[blk];
                let cover = if bd.block.is_diag() {
                    None
                } else {
                    Cover::of(&full, &rows, &row_start)
                };
                if bd.block.is_diag() {
                    for &(r, _, v) in &upper {
                        bd.diag_at[r].push((i, v));
                    }
                }
                bd.cons.push(ConstraintBlock {
                    var: i,
                    upper,
                    full,
                    rows,
                    row_start,
                    formula: Formula::Sparse,
                    cover,
                });
            }
        }
        // Order the constraints of each block for the Schur assembly, then classify every
        // (constraint, block) once by the cheapest formula.
        for bd in &mut blocks {
            if clock.passed() {
                drop_later(blocks, problem.blocks().len());
                return None;
            }
            order_for_assembly(bd);
            classify(bd);
            set_patterns(bd);
        }
        if clock.passed_now() {
            drop_later(blocks, problem.blocks().len());
            return None;
        }
        let var_blocks = index_vars(&blocks, m);
        Some(StdForm {
            blocks,
            b: problem
                .c()
                .iter()
                .zip(&sc.s)
                .map(|(c, s)| c * s / sc.gamma)
                .collect(),
            m,
            var_blocks,
        })
    }

    /// The same data with only the constraints `keep` (sorted, distinct), renumbered
    /// `0..keep.len()`; the Schur formula of each remaining pair is chosen afresh.
    pub fn restrict(&self, keep: &[usize]) -> StdForm {
        let mut new_index = vec![usize::MAX; self.m];
        for (k, &i) in keep.iter().enumerate() {
            new_index[i] = k;
        }
        let blocks: Vec<BlockData> = self
            .blocks
            .iter()
            .map(|bd| {
                let mut cons = Vec::new();
                for cb in &bd.cons {
                    let k = new_index[cb.var];
                    if k != usize::MAX {
                        let mut c = cb.clone();
                        c.var = k;
                        cons.push(c);
                    }
                }
                let diag_at = bd
                    .diag_at
                    .iter()
                    .map(|list| {
                        list.iter()
                            .filter(|(i, _)| new_index[*i] != usize::MAX)
                            .map(|&(i, v)| (new_index[i], v))
                            .collect()
                    })
                    .collect();
                let mut out = BlockData {
                    block: bd.block,
                    c: bd.c.clone(),
                    cons,
                    diag_at,
                    svec: None,
                    flat: Vec::new(),
                    flat_start: Vec::new(),
                    flat_var: Vec::new(),
                    pattern: None,
                    pattern_c: None,
                };
                order_for_assembly(&mut out);
                classify(&mut out);
                set_patterns(&mut out);
                out
            })
            .collect();
        let var_blocks = index_vars(&blocks, keep.len());
        StdForm {
            blocks,
            b: keep.iter().map(|&i| self.b[i]).collect(),
            m: keep.len(),
            var_blocks,
        }
    }

    /// Estimated floating-point operations of one Schur assembly (a multiply-add counts
    /// two), from the operation counts the formulas were chosen by (without the weight of
    /// faer's faster kernels): F1 `2n²r + n·nnz` (`r` the nonzero rows, or twice the [`Cover`]), F2 `n·nnz + 4r·Σ nnz`, F3
    /// `2 nnz·Σ nnz` per (constraint, block) pair, and `Σ nnz` products per diagonal entry.
    pub fn assembly_flops(&self) -> f64 {
        let mut total = 0.0;
        for bd in &self.blocks {
            let n = bd.block.dim() as f64;
            let mut prefix = 0.0f64;
            for cb in &bd.cons {
                prefix += cb.upper.len() as f64;
                let nnz = cb.full.len() as f64;
                let r = cb.rows.len() as f64;
                let rank = cb.dense_rank() as f64;
                let madds = if bd.block.is_diag() {
                    nnz * prefix / n.max(1.0) + nnz
                } else {
                    match cb.formula {
                        Formula::Dense => 2.0 * n * n * rank + n * nnz + prefix,
                        Formula::RowSparse => n * nnz + 2.0 * r * 2.0 * prefix,
                        Formula::Sparse => nnz * 2.0 * prefix,
                        // The block's total, counted once (below).
                        Formula::Kronecker => 0.0,
                    }
                };
                total += 2.0 * madds;
            }
            if let Some(sv) = bd.svec.as_ref().filter(|sv| sv.kron) {
                let npos = sv.positions.len() as f64;
                let (mut nnz, mut prefixes) = (0.0, 0.0);
                for cb in &bd.cons {
                    nnz += cb.upper.len() as f64;
                    prefixes += nnz;
                }
                total += 2.0 * (2.0 * npos * (npos + 1.0) + npos * nnz + prefixes);
            }
        }
        total
    }

    /// Total order `n` of the cone (sum of block orders).
    pub fn cone_dim(&self) -> usize {
        self.blocks.iter().map(|b| b.block.dim()).sum()
    }
}

/// Where the values of one [`ConstraintBlock`] come from (see [`Prepared`]).
#[derive(Clone, Debug)]
struct ConsSource {
    /// Index in `problem.entries(var + 1)` of the entry `upper[0]` was made from: `upper[k]`
    /// is made from the entry `start + k`.
    start: usize,
    /// `full[t]` holds the value of `upper[full[t]]`.
    full: Vec<usize>,
    /// With a cover: `part[t]` holds the value of `full[cover_part[t]]`.
    cover_part: Vec<usize>,
    /// With a cover: `rest[t]` holds the value of `full[cover_rest[t]]`.
    cover_rest: Vec<usize>,
}

impl ConsSource {
    /// The sources of `cb`, a constraint of block `blk` built by [`StdForm::new`] from
    /// `problem`.
    fn of(cb: &ConstraintBlock, blk: usize, problem: &Problem) -> Self {
        let entries = problem.entries(cb.var + 1);
        let start = entries.partition_point(|e| e.block < blk);
        // `upper` is the block's run of entries, sorted by (row, col).
        let full = cb
            .full
            .iter()
            .map(|&(r, c, _)| {
                let key = (r.min(c), r.max(c));
                cb.upper
                    .binary_search_by_key(&key, |&(a, b, _)| (a, b))
                    .expect("a mirror of an upper-triangle entry")
            })
            .collect();
        let (cover_part, cover_rest) = match &cb.cover {
            Some(cover) => {
                // As `Cover::of` builds them: the rows of R in order, each row's run of
                // `full`; then the nonzeros of `full` outside the rows of R, in order.
                let part = cover
                    .rows
                    .iter()
                    .flat_map(|r| {
                        let k = cb.rows.binary_search(r).expect("a nonzero row");
                        cb.row_start[k]..cb.row_start[k + 1]
                    })
                    .collect();
                let rest = (0..cb.full.len())
                    .filter(|&t| cover.rows.binary_search(&cb.full[t].0).is_err())
                    .collect();
                (part, rest)
            }
            None => (Vec::new(), Vec::new()),
        };
        ConsSource {
            start,
            full,
            cover_part,
            cover_rest,
        }
    }
}

/// A standard form kept for re-solves of problems with the same structure: what
/// [`StdForm::new`] derives from the positions of the nonzeros alone (the nonzero rows, the
/// mirrored lists and their order, the covers, the assembly order, the index of the
/// variables) is kept, and a new problem's values are written into it ([`Prepared::refill`])
/// when [`Prepared::fits`] says its structure is the same.
///
/// A refilled form is identical, to the last bit, to the one [`StdForm::new`] builds from the
/// same problem and scaling: every value is the same expression of the same entry, the
/// per-block lists (`c`, `diag_at`) are rebuilt in the same order, and each dense block is
/// classified afresh by `classify` (its formulas and the batched F1 data are computed as
/// `new` computes them, whatever they depend on). The re-classification is two thirds of a
/// refill (9.3 of 14.1 M instructions over 200 Theorem 1 re-solves, callgrind, 2026-12-17,
/// AMD EPYC 2-core KVM) and is kept so that the refill stays exact if the choice of formula
/// ever depends on the values.
#[derive(Clone, Debug)]
pub(crate) struct Prepared {
    /// The standard form of the last problem it was built or refilled for.
    pub sf: StdForm,
    /// For every block, the sources of its constraints, in the order of `sf.blocks[_].cons`.
    sources: Vec<Vec<ConsSource>>,
}

impl Prepared {
    /// [`Prepared::new_until`] without a deadline (for the tests).
    #[cfg(test)]
    pub fn new(problem: &Problem, sc: &Scaling) -> Self {
        match Self::new_until(problem, sc, &mut Clock::none()) {
            Some(p) => p,
            None => unreachable!("a clock without a deadline never passes"),
        }
    }

    /// Builds the standard form of `problem` under `sc` and records where its values come
    /// from, or `None` as soon as `clock` has passed (see [`StdForm::new_until`]).
    pub fn new_until(problem: &Problem, sc: &Scaling, clock: &mut Clock) -> Option<Self> {
        let sf = StdForm::new_until(problem, sc, clock)?;
        let sources = sf
            .blocks
            .iter()
            .enumerate()
            .map(|(blk, bd)| {
                bd.cons
                    .iter()
                    .map(|cb| ConsSource::of(cb, blk, problem))
                    .collect()
            })
            .collect();
        Some(Prepared { sf, sources })
    }

    /// Whether `problem` has the structure the form was built for: the same blocks, the same
    /// number of variables and the nonzeros of every `Fᵢ` (`i ≥ 1`) at the same positions
    /// (`F₀` and `c` may differ in anything; `Problem` stores no zeros, so a value that
    /// becomes zero or nonzero changes the positions). O(nonzeros).
    pub fn fits(&self, problem: &Problem) -> bool {
        let sf = &self.sf;
        if problem.num_vars() != sf.m
            || problem.blocks().len() != sf.blocks.len()
            || problem
                .blocks()
                .iter()
                .zip(&sf.blocks)
                .any(|(b, bd)| *b != bd.block)
        {
            return false;
        }
        // The recorded runs partition each variable's old entry list: with the same length,
        // the new list matches position by position when every run does.
        let counts_match = sf.var_blocks.iter().enumerate().all(|(i, list)| {
            let kept: usize = list
                .iter()
                .map(|&(blk, idx)| sf.blocks[blk].cons[idx].upper.len())
                .sum();
            kept == problem.entries(i + 1).len()
        });
        counts_match
            && sf
                .blocks
                .iter()
                .zip(&self.sources)
                .enumerate()
                .all(|(blk, (bd, srcs))| {
                    bd.cons.iter().zip(srcs).all(|(cb, src)| {
                        let run = &problem.entries(cb.var + 1)[src.start..][..cb.upper.len()];
                        run.iter()
                            .zip(&cb.upper)
                            .all(|(e, &(r, c, _))| (e.block, e.row, e.col) == (blk, r, c))
                    })
                })
    }

    /// Writes the values of `problem` (which [`Prepared::fits`]) under `sc` into the kept
    /// form: afterwards it is what `StdForm::new(problem, sc)` returns.
    pub fn refill(&mut self, problem: &Problem, sc: &Scaling) {
        let sf = &mut self.sf;
        for bd in &mut sf.blocks {
            bd.c.clear();
        }
        for e in problem.entries(0) {
            let d = &sc.d[e.block];
            sf.blocks[e.block]
                .c
                .push((e.row, e.col, -d[e.row] * d[e.col] * e.value / sc.beta));
        }
        for (blk, (bd, srcs)) in sf.blocks.iter_mut().zip(&self.sources).enumerate() {
            let d = &sc.d[blk];
            for (cb, src) in bd.cons.iter_mut().zip(srcs) {
                let si = sc.s[cb.var];
                let entries = &problem.entries(cb.var + 1)[src.start..];
                for (u, e) in cb.upper.iter_mut().zip(entries) {
                    u.2 = si * d[e.row] * d[e.col] * e.value;
                }
                for (f, &k) in cb.full.iter_mut().zip(&src.full) {
                    f.2 = cb.upper[k].2;
                }
                if let Some(cover) = &mut cb.cover {
                    for (p, &t) in cover.part.iter_mut().zip(&src.cover_part) {
                        p.2 = cb.full[t].2;
                    }
                    for (r, &t) in cover.rest.iter_mut().zip(&src.cover_rest) {
                        r.2 = cb.full[t].2;
                    }
                }
                cb.formula = Formula::Sparse;
            }
            if bd.block.is_diag() {
                // Diagonal blocks keep their constraints in variable order, as `new` pushed
                // them.
                bd.diag_at.iter_mut().for_each(Vec::clear);
                for cb in &bd.cons {
                    for &(r, _, v) in &cb.upper {
                        bd.diag_at[r].push((cb.var, v));
                    }
                }
            }
            bd.svec = None;
            classify(bd);
            // The constraints' positions are the kept ones (`fits`), so their pattern is
            // too; `C`'s may differ.
            if !bd.block.is_diag() {
                bd.pattern_c = Pattern::of(bd, true);
            }
        }
        for ((b, c), s) in sf.b.iter_mut().zip(problem.c()).zip(&sc.s) {
            *b = c * s / sc.gamma;
        }
    }
}

/// The nonzeros of both triangles of a symmetric matrix of order `n` given by its upper
/// triangle `upper` (sorted by `(row, col)`, distinct), sorted by `(row, col)`. Where the
/// matrix is dense enough (`n ≤ 4 |upper|`) by counting rows instead of sorting: within a row
/// the mirrored entries (columns below the row, in the order of their rows) come before the
/// row's own (in column order), which is the sorted order, so the result is the same
/// (infp1: the sorts took 2.1 M of the set-up's instructions).
fn both_triangles(upper: &[(usize, usize, f64)], n: usize) -> Vec<(usize, usize, f64)> {
    // `upper` comes from a validated `Problem`: every `r ≤ c < n`.
    debug_assert!(upper.iter().all(|&(r, c, _)| r <= c && c < n));
    if n <= 4 * upper.len() {
        let mut start = vec![0usize; n + 1];
        for &(r, c, _) in upper {
            start[r + 1] += 1;
            if r != c {
                start[c + 1] += 1;
            }
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        let mut full = vec![(0, 0, 0.0); start[n]];
        for &(r, c, v) in upper.iter().filter(|e| e.0 != e.1) {
            full[start[c]] = (c, r, v);
            start[c] += 1;
        }
        for &(r, c, v) in upper {
            full[start[r]] = (r, c, v);
            start[r] += 1;
        }
        return full;
    }
    let mut full: Vec<(usize, usize, f64)> = upper
        .iter()
        .flat_map(|&(r, c, v)| {
            let mirror = (r != c).then_some((c, r, v));
            std::iter::once((r, c, v)).chain(mirror)
        })
        .collect();
    full.sort_by_key(|&(r, c, _)| (r, c));
    full
}

/// Sorts a dense block's constraints by their number of nonzeros (then by variable). The
/// Schur assembly computes each pair `(i, j)` once, in the column of the later of the two
/// in this order (`schur::assemble`), so a dense constraint's column (`G = X Aⱼ W` formed
/// once) meets every sparse one at the cost of the sparse one's nonzeros, instead of each
/// sparse column paying for the dense one's (gpp100: one all-ones constraint, 100 `Eᵢᵢ`).
fn order_for_assembly(bd: &mut BlockData) {
    if !bd.block.is_diag() {
        bd.cons.sort_by_key(|cb| (cb.full.len(), cb.var));
    }
}

/// For every variable, the `(block, index into cons)` pairs, blocks ascending.
fn index_vars(blocks: &[BlockData], m: usize) -> Vec<Vec<(usize, usize)>> {
    let mut var_blocks = vec![Vec::new(); m];
    for (blk, bd) in blocks.iter().enumerate() {
        for (idx, cb) in bd.cons.iter().enumerate() {
            var_blocks[cb.var].push((blk, idx));
        }
    }
    var_blocks
}

/// How much faster a multiply-add in faer's matrix product is than one in the sparse
/// formulas' gathers (used to weigh F1 against F2 and F3).
const DENSE_SPEEDUP: f64 = 8.0;

/// The same for the batched product `Âᵀ [s_j …]` of F1: one large matrix product runs
/// faer's kernels at full speed (and `Â`'s structural zeros cost nothing extra to skip).
const BATCHED_SPEEDUP: f64 = 32.0;

/// The fixed cost of an F1 column in scalar multiply-adds: the call into faer's matrix product
/// and the gather of `s_j`, whatever the block's size (about 1–2 µs). It sends the tiny blocks
/// of Theorem 1 (order 4–9) to F3: 0.96 of the time over SDPLIB and the paper's files
/// (Theorem 1 raw 4.4 → 3.8 ms, truss3 2.1 → 1.4 ms; best of 3, 2026-12-15).
const F1_CALL_OVERHEAD: f64 = 2000.0;

/// Dense blocks up to this order may be assembled whole ([`Svec::kron`]; `K` has
/// `(n(n+1)/2)²` entries at most).
const KRON_MAX_ORDER: usize = 24;

/// Instructions per unit of the cost model, to weigh a whole block ([`Svec::kron`]) against
/// the formulas per column (whose units are not alike: F1's are already divided by the
/// speed of matrix products). Measured 2026-12-17 (callgrind, instructions of the assembly
/// over the model's units): F2/F3 about 14 (Theorem 1's blocks), F1 about 5 (control2's
/// order-20 block), the whole block 5.5–9 (Theorem 1 9.2, control1 6.2, control2 5.5).
const GATHER_INSTRUCTIONS: f64 = 14.0;

/// See [`GATHER_INSTRUCTIONS`].
const F1_INSTRUCTIONS: f64 = 5.0;

/// See [`GATHER_INSTRUCTIONS`].
const KRON_INSTRUCTIONS: f64 = 7.5;

/// The sparse patterns of a dense block ([`BlockData::pattern`], [`BlockData::pattern_c`]),
/// from its constraints' positions and `C`'s: when the standard form is built, not on a
/// [`Prepared::refill`] (whose constraints keep their positions).
fn set_patterns(bd: &mut BlockData) {
    if !bd.block.is_diag() {
        bd.pattern = Pattern::of(bd, false);
        bd.pattern_c = Pattern::of(bd, true);
    }
}

/// Chooses the Schur formula of every (constraint, block) pair of a dense block by its
/// operation count (Fujisawa, Kojima and Nakata 1997), or the whole block's
/// ([`Svec::kron`]) when that is cheaper than the sum of the best columns'.
fn classify(bd: &mut BlockData) {
    if bd.block.is_diag() {
        return;
    }
    bd.flat.clear();
    bd.flat_start.clear();
    bd.flat_var.clear();
    for cb in &bd.cons {
        bd.flat_start.push(bd.flat.len());
        bd.flat.extend_from_slice(&cb.full);
        bd.flat_var.push(cb.var);
    }
    bd.flat_start.push(bd.flat.len());
    let n = bd.block.dim() as f64;
    // F1 columns are batched (`add_f1_batched`): each costs one column of the product
    // `Âᵀ s_j`, (distinct positions) × (constraints) multiply-adds at matmul speed, not
    // the `Σ_{i ≤ j} nnz(Aᵢ)` of an unbatched inner product. One dense constraint makes
    // every position distinct (gpp100: 5,050 × 101 per column, against the 10⁴ of F3).
    let npos = {
        let mut seen = PairSet::default();
        for cb in &bd.cons {
            seen.extend(cb.upper.iter().map(|&(a, b, _)| (a, b)));
        }
        seen.len() as f64
    };
    let batched = npos * bd.cons.len() as f64 / BATCHED_SPEEDUP;
    let mut prefix = 0.0f64; // Σ_{i ≤ j} nnz(upper_i)
    let mut columns = 0.0f64; // the chosen formulas' total, in instructions
    let mut prefixes = 0.0f64; // Σ_j prefix_j
    for cb in &mut bd.cons {
        prefix += cb.upper.len() as f64;
        let nnz = cb.full.len() as f64;
        let r = cb.rows.len() as f64;
        // The dense products run through faer's matmul kernels, several times faster per
        // multiply-add than the scalar gathers of F2 and F3 (measured on control5: a factor
        // of about eight), hence the weight.
        let rank = cb.dense_rank() as f64;
        let dense = n * nnz + 2.0 * n * n * rank / DENSE_SPEEDUP + batched + F1_CALL_OVERHEAD;
        // F2: `Tᵀ` (n·nnz), then per upper nonzero of an earlier `Aᵢ` one product
        // `X[a, R]·T[:, b]` of length r, two for an off-diagonal one (`gab` and `gba`): at
        // most 2r·prefix terms, weighed 1.25 against F3's for their shorter inner loops. It
        // was counted as 4r·prefix, which sent Theorem 1's order-9 blocks to F3 where F2
        // is cheaper. Instructions (callgrind, 2026-12-17) with the weight 2 (before), 1.5,
        // 1.25 and 1: Theorem 1 raw 35.3, 34.0, 33.1, 32.7 M, scaled 28.7, 27.3, 26.9,
        // 26.9 M; qap5 64.0, 64.0, 63.0, 63.0 M; control2 76.8, 76.8, 76.3, 77.9 M;
        // control1 11.2, 11.4, 11.8, 11.8 M; arch0 and control3–5 within ±0.3 %; 200 warm
        // Theorem 1 re-solves 4.89 G → 4.61 G (−5.7 %) at the weight 1.25. Every
        // SDPLIB status and iteration count stays the same but qap6's (38 → 39 on the
        // file, whose 22 double-double iterations are a lucky draw: over 12 renumberings
        // of its constraints 25.7 on average before, 25.8 after, all `optimal`).
        let row_sparse = n * nnz + 1.25 * 2.0 * r * prefix;
        let sparse = nnz * 2.0 * prefix;
        prefixes += prefix;
        cb.formula = if sparse <= dense.min(row_sparse) {
            columns += GATHER_INSTRUCTIONS * sparse;
            Formula::Sparse
        } else if row_sparse <= dense {
            columns += GATHER_INSTRUCTIONS * row_sparse;
            Formula::RowSparse
        } else {
            columns += F1_INSTRUCTIONS * dense;
            Formula::Dense
        };
    }
    // The whole block (`Svec::kron`): `K` on the distinct positions, four products per pair
    // (`2 npos (npos + 1)`), then `K Âⱼ` (`npos` per nonzero) and its inner products with
    // the earlier constraints (`prefix`), in short contiguous loops.
    let kron = if n as usize <= KRON_MAX_ORDER {
        KRON_INSTRUCTIONS * (2.0 * npos * (npos + 1.0) + npos * prefix + prefixes)
    } else {
        f64::INFINITY
    };
    let whole = kron < columns;
    if whole {
        bd.cons
            .iter_mut()
            .for_each(|cb| cb.formula = Formula::Kronecker);
    }
    let f1: Vec<usize> = (0..bd.cons.len())
        .filter(|&k| bd.cons[k].formula == Formula::Dense)
        .collect();
    if f1.is_empty() && !whole {
        bd.svec = None;
        return;
    }
    let mut index = PairMap::default();
    let mut positions = Vec::new();
    for cb in &bd.cons {
        for &(a, b, _) in &cb.upper {
            index.entry((a, b)).or_insert_with(|| {
                positions.push((a, b));
                positions.len() - 1
            });
        }
    }
    // Â by columns when the gathers of all F1 columns cost less than the dense products
    // (the same units as the classification above).
    let sparse_ahat = !whole && {
        let mut prefix = Vec::with_capacity(bd.cons.len());
        let mut sum = 0.0f64;
        for cb in &bd.cons {
            sum += cb.upper.len() as f64;
            prefix.push(sum);
        }
        let gathers: f64 = f1.iter().map(|&j| prefix[j]).sum();
        let products: f64 = f1
            .iter()
            .map(|&j| positions.len() as f64 * (j + 1) as f64 / BATCHED_SPEEDUP)
            .sum();
        gathers < products
    };
    let ahat_sparse = sparse_ahat.then(|| {
        let mut start = Vec::with_capacity(bd.cons.len() + 1);
        let mut items = Vec::new();
        for cb in &bd.cons {
            start.push(items.len());
            items.extend(cb.upper.iter().map(|&(a, b, v)| (index[&(a, b)], v)));
        }
        start.push(items.len());
        SparseColumns { start, items }
    });
    let ahat = if whole || sparse_ahat {
        Mat::<f64>::zeros(0, 0)
    } else {
        let mut ahat = Mat::<f64>::zeros(positions.len(), bd.cons.len());
        for (k, cb) in bd.cons.iter().enumerate() {
            for &(a, b, v) in &cb.upper {
                ahat[(index[&(a, b)], k)] += v;
            }
        }
        ahat
    };
    let entries = if whole {
        bd.cons
            .iter()
            .map(|cb| {
                cb.upper
                    .iter()
                    .map(|&(a, b, v)| (index[&(a, b)], if a == b { 0.5 * v } else { v }))
                    .collect()
            })
            .collect()
    } else {
        Vec::new()
    };
    bd.svec = Some(Svec {
        positions,
        ahat,
        ahat_sparse,
        f1,
        kron: whole,
        entries,
    });
}

/// A map keyed by a matrix position `(row, column)`, with [`PairHasher`].
pub(crate) type PairMap<V> =
    std::collections::HashMap<(usize, usize), V, std::hash::BuildHasherDefault<PairHasher>>;

/// A set of matrix positions, with [`PairHasher`].
pub(crate) type PairSet =
    std::collections::HashSet<(usize, usize), std::hash::BuildHasherDefault<PairHasher>>;

/// A multiplicative hash for small integer keys (the rotate-xor-multiply of rustc's
/// `FxHasher`). The standard library's SipHash, built to resist adversarial keys, made the
/// position maps of the set-up (the F1 classification and the Gram matrix of the
/// constraints) a fifth of infp1's solve (m = 10, 5,115 nonzeros); nothing here depends on
/// the map's iteration order (positions are numbered in order of first appearance), so the
/// hasher changes no result, and the keys are positions of a block of the problem, not
/// chosen to collide.
#[derive(Default, Clone, Copy)]
pub(crate) struct PairHasher(u64);

impl std::hash::Hasher for PairHasher {
    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }

    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }

    #[inline]
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    #[inline]
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Problem;

    fn sdplib(name: &str) -> Problem {
        crate::testing::shared_problem("sdplib", name)
    }

    /// `p` with the objective scaled by 1.25, every entry passed through `f` (`None` drops
    /// it) and `extra` entries added.
    fn edit(
        p: &Problem,
        f: impl Fn(usize, usize, usize, usize, f64) -> Option<f64>,
        extra: &[(usize, usize, usize, usize, f64)],
    ) -> Problem {
        super::test_edit::edit(p, 1.25, f, extra)
    }

    /// New values, the same nonzero pattern: each entry scaled by a factor in [0.5, 1.5)
    /// (which moves the equilibration too).
    fn same_pattern(p: &Problem) -> Problem {
        edit(
            p,
            |matrix, block, row, col, v| {
                let t = (matrix * 31 + block * 7 + row * 3 + col) as f64;
                Some(v * (1.0 + 0.5 * t.sin()))
            },
            &[],
        )
    }

    /// The form's `Debug` text: `f64` prints the shortest string that reads back as the same
    /// bits, so equal texts are equal forms to the last bit.
    fn text(sf: &StdForm) -> String {
        format!("{sf:?}")
    }

    #[test]
    fn both_triangles_is_the_sorted_union() {
        // Dense (by counting) and sparse (by sorting) upper triangles, pseudo-random.
        let mut next = crate::testing::xorshift();
        for (n, keep) in [
            (1, 1),
            (5, 2),
            (9, 1),
            (12, 3),
            (40, 30),
            (64, 64),
            (64, 400),
            (100, 2000),
        ] {
            for _ in 0..20 {
                let mut upper = Vec::new();
                for r in 0..n {
                    for c in r..n {
                        if next().is_multiple_of(keep) {
                            upper.push((r, c, (next() % 1000) as f64 - 500.0));
                        }
                    }
                }
                // The reference: the dense symmetric matrix read row by row.
                let mut dense = vec![vec![None; n]; n];
                for &(r, c, v) in &upper {
                    dense[r][c] = Some(v);
                    dense[c][r] = Some(v);
                }
                let reference: Vec<(usize, usize, f64)> = (0..n)
                    .flat_map(|r| (0..n).map(move |c| (r, c)))
                    .filter_map(|(r, c)| dense[r][c].map(|v| (r, c, v)))
                    .collect();
                assert_eq!(
                    both_triangles(&upper, n),
                    reference,
                    "n = {n}, 1/{keep} kept"
                );
            }
        }
    }

    #[test]
    fn refilled_form_is_the_fresh_one_bit_for_bit() {
        let (mut covers, mut batched, mut diag) = (0, 0, 0);
        for name in [
            "control1", "gpp100", "arch0", "truss1", "hinf1", "theta1", "qap5",
        ] {
            let p = sdplib(name);
            let q = same_pattern(&p);
            let mut prepared = Prepared::new(&p, &Scaling::equilibrate(&p));
            assert!(prepared.fits(&q), "{name}");
            let sc = Scaling::equilibrate(&q);
            prepared.refill(&q, &sc);
            let fresh = StdForm::new(&q, &sc);
            assert_eq!(text(&prepared.sf), text(&fresh), "{name}");
            // Back to the first problem's values, without equilibration.
            let sc = Scaling::identity(&p);
            prepared.refill(&p, &sc);
            assert_eq!(text(&prepared.sf), text(&StdForm::new(&p, &sc)), "{name}");
            for bd in &fresh.blocks {
                covers += bd.cons.iter().filter(|c| c.cover.is_some()).count();
                batched += usize::from(bd.svec.is_some());
                diag += usize::from(bd.block.is_diag());
            }
        }
        // The files exercise every part of the refill.
        assert!(
            covers > 0 && batched > 0 && diag > 0,
            "{covers} {batched} {diag}"
        );
    }

    #[test]
    fn a_changed_pattern_does_not_fit() {
        let p = sdplib("control1");
        let prepared = Prepared::new(&p, &Scaling::equilibrate(&p));
        assert!(prepared.fits(&p));
        // F₀ and c may change in anything.
        let f0 = edit(
            &p,
            |m, _, _, _, v| (m > 0).then_some(v),
            &[(0, 0, 0, 1, 3.0)],
        );
        assert!(prepared.fits(&f0));
        // An entry of F₁ gone (a value that became zero).
        let first = p.entries(1)[0];
        let gone = edit(
            &p,
            |m, b, r, c, v| {
                (m != 1 || (b, r, c) != (first.block, first.row, first.col)).then_some(v)
            },
            &[],
        );
        assert!(!prepared.fits(&gone));
        // A new nonzero in F₂ where it had none.
        let block = p.entries(2)[0].block;
        let n = p.blocks()[block].dim();
        let (r, c) = (0..n)
            .flat_map(|c| (0..=c).map(move |r| (r, c)))
            .find(|&(r, c)| {
                !p.entries(2)
                    .iter()
                    .any(|e| (e.block, e.row, e.col) == (block, r, c))
            })
            .expect("a zero of F₂");
        let new = edit(&p, |_, _, _, _, v| Some(v), &[(2, block, r, c, 1.0)]);
        assert!(!prepared.fits(&new));
        // Other sizes.
        assert!(!prepared.fits(&sdplib("control2")));
    }
}
