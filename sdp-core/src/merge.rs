//! A rewrite pass: every scalar block (a dense block of order 1, or a diagonal block) becomes
//! part of one diagonal block.
//!
//! A dense block of order 1, `[x] ⪰ 0`, is the same cone as a diagonal block of order 1,
//! and a direct sum of diagonal blocks is one diagonal block, so the problem with the scalar
//! blocks `B_{k₁}, …, B_{k_s}` replaced by the single diagonal block
//! `diag(B_{k₁}, …, B_{k_s})` at the place of the first has the same feasible set, the same
//! `x` and the same objectives; its `X` and `Y` are the user's with those blocks
//! concatenated. The solver pays per block (buffers, factorisations, step lengths for each
//! one), and one diagonal block of order s costs O(s) per pass where s blocks of order 1
//! cost s times the fixed cost of a dense block: an SDPA file with 20,000 blocks of order 1
//! took 0.97 s and 179 MB, its merged form 0.024 s and 12 MB (2026-12-19, AMD EPYC 2-core
//! KVM; 200,000 blocks: 56 s and ~1.8 GB before).
//!
//! The pass runs inside [`crate::solve`] and its siblings when a problem has at least two
//! scalar blocks, and its effect is undone on everything returned ([`Solution`] with its
//! certificate and warm start), so callers see their own block structure. A problem with
//! at most one scalar block is solved as given.

use crate::problem::{Block, Entry, Problem};
use crate::solution::{BlockMatrix, BlockValue, Certificate, Solution, WarmStart};
use faer::Mat;

/// Where each of the user's blocks went in the merged problem.
#[derive(Clone, Debug)]
pub(crate) struct ScalarMerge {
    /// The user's block structure.
    user: Vec<Block>,
    /// Per user block: its index in the merged problem and, for a scalar block, its offset
    /// inside the merged diagonal block (`None` for a dense block of order ≥ 2).
    place: Vec<(usize, Option<usize>)>,
    /// The merged problem.
    merged: Problem,
}

/// Whether a block is scalar: diagonal, or dense of order 1.
fn is_scalar(b: &Block) -> bool {
    matches!(b, Block::Diag(_) | Block::Psd(1))
}

impl ScalarMerge {
    /// The merge of `problem`'s scalar blocks, or `None` when it has fewer than two.
    pub fn of(problem: &Problem) -> Option<ScalarMerge> {
        let blocks = problem.blocks();
        if blocks.iter().filter(|b| is_scalar(b)).count() < 2 {
            return None;
        }
        let first = blocks.iter().position(is_scalar)?;
        let mut merged_blocks = Vec::new();
        let mut place = Vec::with_capacity(blocks.len());
        let mut diag_len = 0;
        for (k, b) in blocks.iter().enumerate() {
            if is_scalar(b) {
                if k == first {
                    merged_blocks.push(Block::Diag(0)); // its order is set below
                }
                // The merged block's index is the number of blocks before the first scalar
                // one: `first`.
                place.push((first, Some(diag_len)));
                diag_len += b.dim();
            } else {
                place.push((merged_blocks.len(), None));
                merged_blocks.push(*b);
            }
        }
        merged_blocks[first] = Block::Diag(diag_len);
        let matrices = (0..=problem.num_vars())
            .map(|i| {
                let mut list: Vec<Entry> = problem
                    .entries(i)
                    .iter()
                    .map(|e| match place[e.block] {
                        (block, Some(offset)) => Entry {
                            block,
                            row: offset + e.row,
                            col: offset + e.col,
                            value: e.value,
                        },
                        (block, None) => Entry { block, ..*e },
                    })
                    .collect();
                // Distinct user positions map to distinct merged ones, so the order is
                // total.
                list.sort_unstable_by_key(|e| (e.block, e.row, e.col));
                list
            })
            .collect();
        let merged = Problem::from_parts(merged_blocks, problem.c().to_vec(), matrices);
        Some(ScalarMerge {
            user: blocks.to_vec(),
            place,
            merged,
        })
    }

    /// The merged problem.
    pub fn problem(&self) -> &Problem {
        &self.merged
    }

    /// A block matrix of the user's structure in the merged one.
    fn forward(&self, m: &BlockMatrix) -> BlockMatrix {
        let mut out = BlockMatrix::zeros(self.merged.blocks());
        for (value, &(block, offset)) in m.blocks.iter().zip(&self.place) {
            match (offset, &mut out.blocks[block]) {
                (Some(offset), BlockValue::Diag(d)) => match value {
                    BlockValue::Diag(v) => d[offset..offset + v.len()].copy_from_slice(v),
                    BlockValue::Dense(g) => d[offset] = g[(0, 0)],
                },
                (None, slot) => *slot = value.clone(),
                (Some(_), BlockValue::Dense(_)) => unreachable!("the merged block is diagonal"),
            }
        }
        out
    }

    /// A block matrix of the merged structure in the user's one.
    fn back(&self, m: &BlockMatrix) -> BlockMatrix {
        let blocks = self
            .user
            .iter()
            .zip(&self.place)
            .map(|(b, &(block, offset))| match (offset, &m.blocks[block]) {
                (Some(offset), BlockValue::Diag(d)) => match *b {
                    Block::Diag(n) => BlockValue::Diag(d[offset..offset + n].to_vec()),
                    Block::Psd(_) => BlockValue::Dense(Mat::from_fn(1, 1, |_, _| d[offset])),
                },
                (None, value) => value.clone(),
                (Some(_), BlockValue::Dense(_)) => unreachable!("the merged block is diagonal"),
            })
            .collect();
        BlockMatrix { blocks }
    }

    /// A warm start of the user's problem for the merged one (already checked against the
    /// user's structure).
    pub fn start(&self, start: &WarmStart) -> WarmStart {
        WarmStart {
            x: start.x.clone(),
            primal_slack: self.forward(&start.primal_slack),
            dual: self.forward(&start.dual),
        }
    }

    /// The merged problem's solution in the user's block structure.
    pub fn restore(&self, mut sol: Solution) -> Solution {
        sol.primal_slack = self.back(&sol.primal_slack);
        sol.dual = self.back(&sol.dual);
        if let Some(Certificate::PrimalInfeasible { y }) = &mut sol.certificate {
            *y = self.back(y);
        }
        if let Some(w) = &mut sol.warm_start {
            w.primal_slack = self.back(&w.primal_slack);
            w.dual = self.back(&w.dual);
        }
        sol
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ProblemBuilder;

    /// Blocks Psd(1), Psd(2), Diag(2), Psd(1): the scalar ones go to one Diag(4) first.
    fn mixed() -> Problem {
        let mut b = ProblemBuilder::new(
            vec![Block::Psd(1), Block::Psd(2), Block::Diag(2), Block::Psd(1)],
            2,
        );
        b.set_objective(0, 1.0).unwrap();
        b.set_objective(1, 2.0).unwrap();
        b.add_entry(1, 3, 0, 0, 3.0).unwrap();
        b.add_entry(1, 0, 0, 0, 1.0).unwrap();
        b.add_entry(1, 1, 0, 1, 0.5).unwrap();
        b.add_entry(2, 2, 1, 1, -1.0).unwrap();
        b.add_entry(0, 2, 0, 0, 4.0).unwrap();
        b.build().unwrap()
    }

    #[test]
    fn scalar_blocks_become_one_diagonal_block_in_place_of_the_first() {
        let m = ScalarMerge::of(&mixed()).expect("three scalar blocks");
        let p = m.problem();
        assert_eq!(p.blocks(), &[Block::Diag(4), Block::Psd(2)]);
        let at = |i: usize| -> Vec<(usize, usize, usize, f64)> {
            p.entries(i)
                .iter()
                .map(|e| (e.block, e.row, e.col, e.value))
                .collect()
        };
        assert_eq!(at(0), vec![(0, 1, 1, 4.0)]);
        assert_eq!(at(1), vec![(0, 0, 0, 1.0), (0, 3, 3, 3.0), (1, 0, 1, 0.5)]);
        assert_eq!(at(2), vec![(0, 2, 2, -1.0)]);
        assert_eq!(p.c(), &[1.0, 2.0]);
    }

    #[test]
    fn one_scalar_block_is_left_alone() {
        let p = ProblemBuilder::new(vec![Block::Psd(2), Block::Psd(1)], 1)
            .build()
            .unwrap();
        assert!(ScalarMerge::of(&p).is_none());
        let p = ProblemBuilder::new(vec![Block::Diag(3), Block::Psd(3)], 1)
            .build()
            .unwrap();
        assert!(ScalarMerge::of(&p).is_none());
    }

    #[test]
    fn block_matrices_go_there_and_back() {
        let m = ScalarMerge::of(&mixed()).unwrap();
        let user = BlockMatrix {
            blocks: vec![
                BlockValue::Dense(Mat::from_fn(1, 1, |_, _| 1.5)),
                BlockValue::Dense(Mat::from_fn(2, 2, |i, j| (i + j) as f64)),
                BlockValue::Diag(vec![2.5, 3.5]),
                BlockValue::Dense(Mat::from_fn(1, 1, |_, _| 4.5)),
            ],
        };
        let merged = m.forward(&user);
        assert_eq!(merged.blocks[0], BlockValue::Diag(vec![1.5, 2.5, 3.5, 4.5]));
        assert_eq!(merged.blocks[1], user.blocks[1]);
        assert_eq!(m.back(&merged), user);
    }
}
