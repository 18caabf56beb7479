//! A test helper shared by the integration tests and the unit tests of `stdform.rs` (included
//! there with `#[path]`): a copy of a problem with its entries edited. The including module
//! has `Problem` and `ProblemBuilder` in scope.

use super::{Problem, ProblemBuilder};

/// `p` with the objective scaled by `c_scale`, every entry `(matrix, block, row, col, value)`
/// passed through `f` (`None` drops it) and `extra` entries added.
pub fn edit(
    p: &Problem,
    c_scale: f64,
    f: impl Fn(usize, usize, usize, usize, f64) -> Option<f64>,
    extra: &[(usize, usize, usize, usize, f64)],
) -> Problem {
    let mut b = ProblemBuilder::new(p.blocks().to_vec(), p.num_vars());
    for (i, &c) in p.c().iter().enumerate() {
        b.set_objective(i, c_scale * c).unwrap();
    }
    for matrix in 0..=p.num_vars() {
        for e in p.entries(matrix) {
            if let Some(v) = f(matrix, e.block, e.row, e.col, e.value) {
                b.add_entry(matrix, e.block, e.row, e.col, v).unwrap();
            }
        }
    }
    for &(matrix, block, row, col, v) in extra {
        b.add_entry(matrix, block, row, col, v).unwrap();
    }
    b.build().unwrap()
}
