//! Helpers shared by the SDP integration tests: locating the shared test data and checking
//! solutions and certificates from the raw problem data, independently of the solver's own
//! helpers (only faer's symmetric eigenvalues are used).

#![allow(dead_code)]

use faer::{Mat, Side};
use sdp_core::{Block, BlockMatrix, BlockValue, Problem};
use std::path::{Path, PathBuf};

/// `../shared/<name>` beside the checkout; panics (fails the test) when it is missing.
pub fn shared_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared")
        .join(name);
    assert!(
        dir.is_dir(),
        "test data folder {} is missing (it must sit beside the checkout)",
        dir.display()
    );
    dir
}

/// `cᵀx`.
pub fn dot_c(problem: &Problem, x: &[f64]) -> f64 {
    problem.c().iter().zip(x).map(|(c, x)| c * x).sum()
}

/// `⟨F_matrix, Y⟩` from the raw entries, using the symmetric part of each block of `y`.
pub fn inner(problem: &Problem, matrix: usize, y: &BlockMatrix) -> f64 {
    problem
        .entries(matrix)
        .iter()
        .map(|e| match &y.blocks[e.block] {
            BlockValue::Dense(m) => {
                if e.row == e.col {
                    e.value * m[(e.row, e.row)]
                } else {
                    e.value * (m[(e.row, e.col)] + m[(e.col, e.row)])
                }
            }
            BlockValue::Diag(d) => {
                if e.row == e.col {
                    e.value * d[e.row]
                } else {
                    0.0
                }
            }
        })
        .sum()
}

/// Frobenius norm of `F_matrix` (both triangles counted).
pub fn fro_norm(problem: &Problem, matrix: usize) -> f64 {
    fro_norm_block(problem, matrix, None)
}

/// Frobenius norm of `F_matrix` restricted to one block (all blocks for `None`).
pub fn fro_norm_block(problem: &Problem, matrix: usize, block: Option<usize>) -> f64 {
    problem
        .entries(matrix)
        .iter()
        .filter(|e| block.is_none_or(|b| b == e.block))
        .map(|e| {
            let w = if e.row == e.col { 1.0 } else { 2.0 };
            w * e.value * e.value
        })
        .sum::<f64>()
        .sqrt()
}

/// One block of a matrix assembled from the data: dense, or the diagonal of an LP block.
pub enum Assembled {
    /// A dense symmetric block.
    Dense(Mat<f64>),
    /// A diagonal block.
    Diag(Vec<f64>),
}

/// `Σᵢ xᵢ Fᵢ + f0_coefficient · F₀`, block by block, from the raw entries.
pub fn assemble(problem: &Problem, x: &[f64], f0_coefficient: f64) -> Vec<Assembled> {
    let mut out: Vec<Assembled> = problem
        .blocks()
        .iter()
        .map(|b| match *b {
            Block::Psd(n) => Assembled::Dense(Mat::zeros(n, n)),
            Block::Diag(n) => Assembled::Diag(vec![0.0; n]),
        })
        .collect();
    let coefficients = std::iter::once(f0_coefficient).chain(x.iter().copied());
    for (matrix, a) in coefficients.enumerate() {
        if a == 0.0 {
            continue;
        }
        for e in problem.entries(matrix) {
            let v = a * e.value;
            match &mut out[e.block] {
                Assembled::Dense(m) => {
                    m[(e.row, e.col)] += v;
                    if e.row != e.col {
                        m[(e.col, e.row)] += v;
                    }
                }
                Assembled::Diag(d) => d[e.row] += v,
            }
        }
    }
    out
}

/// Smallest eigenvalue of a dense symmetric matrix with faer (after symmetrising).
pub fn min_eig_dense(m: &Mat<f64>) -> f64 {
    let n = m.nrows();
    if n == 0 {
        return f64::INFINITY;
    }
    let sym = Mat::from_fn(n, n, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    match sym.self_adjoint_eigenvalues(Side::Lower) {
        Ok(ev) => ev.into_iter().fold(f64::INFINITY, f64::min),
        Err(_) => f64::NAN,
    }
}

/// Smallest eigenvalue of each assembled block.
pub fn min_eigs(blocks: &[Assembled]) -> Vec<f64> {
    blocks
        .iter()
        .map(|b| match b {
            Assembled::Dense(m) => min_eig_dense(m),
            Assembled::Diag(d) => d.iter().copied().fold(f64::INFINITY, f64::min),
        })
        .collect()
}

/// Smallest eigenvalue of each block of a solver-returned block matrix.
pub fn min_eigs_of(y: &BlockMatrix) -> Vec<f64> {
    y.blocks
        .iter()
        .map(|b| match b {
            BlockValue::Dense(m) => min_eig_dense(m),
            BlockValue::Diag(d) => d.iter().copied().fold(f64::INFINITY, f64::min),
        })
        .collect()
}
