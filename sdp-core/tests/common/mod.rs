//! Helpers shared by the tests: an SDPLIB problem read from `../shared/sdplib` beside the
//! checkout, and, for the hand-built problem tests (statuses.rs, degenerate.rs), dense copies
//! of the data and of returned matrices, inner products and eigenvalues computed here with
//! faer, independently of the solver.

#![allow(dead_code)]

use faer::{Mat, Side};
use sdp_core::{BlockMatrix, BlockValue, Problem, Solution};

/// SplitMix64: a small deterministic generator, so a random case is reproducible from its
/// seed (known_optimum.rs, fuzz_honesty.rs).
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Uniform integer in lo..=hi.
    pub fn int(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next_u64() % (hi - lo + 1) as u64) as usize
    }
    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
}

/// The SDPLIB problem `name` (e.g. `"control3.dat-s"`) from `../shared/sdplib` beside the
/// checkout; panics with the path if it cannot be read (the tests must not skip).
pub fn sdplib(name: &str) -> Problem {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/sdplib")
        .join(name);
    sdp_core::sdpa::read_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Dense copy of the symmetric `F_matrix` (block by block).
pub fn dense(p: &Problem, matrix: usize) -> Vec<Mat<f64>> {
    let mut out: Vec<Mat<f64>> = p
        .blocks()
        .iter()
        .map(|b| Mat::zeros(b.dim(), b.dim()))
        .collect();
    for e in p.entries(matrix) {
        out[e.block][(e.row, e.col)] += e.value;
        if e.row != e.col {
            out[e.block][(e.col, e.row)] += e.value;
        }
    }
    out
}

/// Dense copy of a returned block matrix (diagonal blocks expanded).
pub fn to_dense(m: &BlockMatrix) -> Vec<Mat<f64>> {
    m.blocks
        .iter()
        .map(|b| match b {
            BlockValue::Dense(a) => a.clone(),
            BlockValue::Diag(d) => {
                Mat::from_fn(d.len(), d.len(), |i, j| if i == j { d[i] } else { 0.0 })
            }
        })
        .collect()
}

/// `⟨A, B⟩` summed over the blocks.
pub fn inner(a: &[Mat<f64>], b: &[Mat<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            let n = p.nrows();
            (0..n)
                .flat_map(|j| (0..n).map(move |i| p[(i, j)] * q[(i, j)]))
                .sum::<f64>()
        })
        .sum()
}

/// Smallest eigenvalue over all blocks, computed here with faer (NaN if it fails).
pub fn min_eig(a: &[Mat<f64>]) -> f64 {
    a.iter()
        .map(|m| {
            m.self_adjoint_eigenvalues(Side::Lower)
                .map(|ev| ev[0])
                .unwrap_or(f64::NAN)
        })
        .fold(
            f64::INFINITY,
            |acc, v| if v.is_nan() { v } else { acc.min(v) },
        )
}

/// `Σ xᵢFᵢ − t·F₀`, computed here.
pub fn combination(p: &Problem, x: &[f64], t: f64) -> Vec<Mat<f64>> {
    let mut out: Vec<Mat<f64>> = dense(p, 0)
        .into_iter()
        .map(|a| a * faer::Scale(-t))
        .collect();
    for (i, xi) in x.iter().enumerate() {
        for (a, f) in out.iter_mut().zip(dense(p, i + 1)) {
            *a += f * faer::Scale(*xi);
        }
    }
    out
}

/// `aᵀb`.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(u, v)| u * v).sum()
}

/// A one-line account of a solution for assertion messages.
pub fn describe(sol: &Solution) -> String {
    format!(
        "status {:?}, iterations {}, x = {:?}, pobj {:e}, dobj {:e}, dimacs {:?}",
        sol.status,
        sol.info.iterations,
        sol.x,
        sol.primal_objective,
        sol.dual_objective,
        sol.info.dimacs
    )
}
