//! The lowered SDP, checked without solving: variable counts, blocks, sparsity,
//! equality elimination, strict margins and the re-solve path.

use faer::{mat, Mat};
use lmi_dsl::prelude::*;
use sdp_core::Block;

#[test]
fn every_scalar_unknown_is_one_sdp_variable_and_every_lmi_one_block() {
    let mut m = Model::new();
    let p = m.sym("P", 3); // 6
    let k = m.full("K", 2, 3); // 6
    let d = m.diag("D", 2); // 2
    let g = m.scalar("g"); // 1
    let q = m.block_diag("Q", &[1, 2]); // 1 + 3
    m.add("P", lmi! { p >= 0 }).unwrap();
    m.add("Q", lmi! { q >= 0 }).unwrap();
    m.add("D", lmi! { [ d, k ; *, p ] >= 0 }).unwrap();
    m.add("g", lmi! { g >= 1.0 }).unwrap();
    m.minimize(tr(p) + g).unwrap();
    let sdp = m.problem().unwrap();
    assert_eq!(sdp.num_vars(), 6 + 6 + 2 + 1 + 4);
    assert_eq!(
        sdp.blocks(),
        &[Block::Psd(3), Block::Psd(3), Block::Psd(5), Block::Diag(1)]
    );
    // Only nonzeros: P's unknown (1,1) appears once in block 1 and once in block 3.
    assert_eq!(sdp.entries(1).len(), 2);
    // Q = diag(Q1, Q2) has no coupling entry between its blocks.
    // Q's unknowns are the SDP variables 16..=19 (after P, K, D and g).
    for j in 16..=19 {
        for e in sdp.entries(j) {
            assert_eq!(e.block, 1);
            assert!(
                !(e.row == 0 && e.col > 0),
                "Q1 and Q2 are not coupled: {e:?}"
            );
        }
    }
    // The objective is tr(P) + g.
    let ones = sdp.c().iter().filter(|&&c| c == 1.0).count();
    assert_eq!(ones, 4);
}

#[test]
fn strict_constraints_carry_the_margin_and_it_is_settable() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add("P < 10", lmi! { p < 10.0 * eye(2) }.margin(1e-3))
        .unwrap();
    m.minimize(tr(p)).unwrap();
    let f0 = |sdp: &sdp_core::Problem, block: usize, i: usize| {
        sdp.entries(0)
            .iter()
            .find(|e| e.block == block && e.row == i && e.col == i)
            .map_or(0.0, |e| e.value)
    };
    let sdp = m.problem().unwrap();
    assert_eq!(f0(&sdp, 0, 0), lmi_dsl::DEFAULT_STRICT_MARGIN);
    // The margin is relative: row 2 of 10I − P has the diagonal coefficients 10 (constant)
    // and −1 (P(2,2)), so D⁻² = 10 there and the margin written is 1e-3·10.
    assert_eq!(f0(&sdp, 1, 1), -10.0 + 1e-3 * 10.0);
    m.set_strict_margin(1e-4).unwrap();
    assert_eq!(f0(&m.problem().unwrap(), 0, 1), 1e-4);
}

#[test]
fn one_by_one_inequalities_share_a_diag_block() {
    let mut m = Model::new();
    let x = m.scalar("x");
    let y = m.scalar("y");
    let p = m.sym("P", 2);
    m.add("x >= 0", lmi! { x >= 0 }).unwrap();
    m.add("y <= x", lmi! { y <= x }).unwrap();
    m.add("P", lmi! { p >= x * I }).unwrap();
    m.minimize(tr(p) - y).unwrap();
    let sdp = m.problem().unwrap();
    assert_eq!(sdp.blocks(), &[Block::Psd(2), Block::Diag(2)]);
}

#[test]
fn equalities_are_eliminated_not_doubled() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let x = m.scalar("x");
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    // Fixes P(1,1) = 1 and P(1,2) = x: two of the four unknowns disappear.
    m.add(
        "normalise",
        lmi! { p * mat![[1.0], [0.0]] == mat![[1.0], [0.0]] + x * mat![[0.0], [1.0]] },
    )
    .unwrap();
    m.minimize(tr(p)).unwrap();
    let sdp = m.problem().unwrap();
    assert_eq!(sdp.num_vars(), 2);
    assert_eq!(sdp.blocks(), &[Block::Psd(2)]);
}

#[test]
fn structured_variables_have_their_named_scalars() {
    let mut m = Model::new();
    let x = m.structured(
        "X",
        &[["a", "b", "0"], ["b", "a", "b"], ["0", "b", "a + 1"]],
    );
    m.add("X > 0", lmi! { x > 0 }).unwrap();
    m.minimize(tr(x)).unwrap();
    let sdp = m.problem().unwrap();
    assert_eq!(sdp.num_vars(), 2);
    // F₀ carries the constant 1 at (3,3) (as −1) plus the margin.
    let e = sdp
        .entries(0)
        .iter()
        .find(|e| e.row == 2 && e.col == 2)
        .unwrap();
    assert!((e.value - (-1.0 + lmi_dsl::DEFAULT_STRICT_MARGIN)).abs() < 1e-15);
}

#[test]
fn feasibility_problem_has_a_margin_variable_and_a_box() {
    let a = mat![[-1.0, 2.0], [0.0, -3.0]];
    let mut m = Model::new();
    let p = m.sym("P", 2);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add("Lyapunov", lmi! { a.t() * p + p * &a < 0 }).unwrap();
    let sdp = m.problem().unwrap();
    assert_eq!(sdp.num_vars(), 3 + 1);
    assert_eq!(
        sdp.blocks(),
        &[Block::Psd(2), Block::Psd(2), Block::Diag(6)]
    );
    assert_eq!(sdp.c(), &[0.0, 0.0, 0.0, -1.0]);
}

#[test]
fn theorem_1_block_lowers_with_inferred_identities() {
    // [ sm(A P Eᵀ + Bu Y Eᵀ), E P Qf, E Yᵀ Rf ; *, −I, 0 ; *, *, −I ] ≺ 0
    let n = 3;
    let a = Mat::from_fn(
        n,
        n,
        |i, j| if i == j { -1.0 } else { 0.1 * (i + j) as f64 },
    );
    let e = Mat::<f64>::identity(n, n);
    let bu = Mat::from_fn(n, 1, |i, _| i as f64);
    let qf = Mat::from_fn(n, 2, |i, j| (i == j) as u8 as f64);
    let rf = mat![[1.0]];
    let mut m = Model::new();
    let p = m.sym("P", n);
    let y = m.full("Y", 1, n);
    let (a, e, bu, qf, rf) = (&a, &e, &bu, &qf, &rf);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add(
        "Theorem 1",
        lmi! { [ sm(a * p * e.t() + bu * y * e.t()), e * p * qf, e * y.t() * rf ; *, -I, 0 ; *, *, -I ] < 0 },
    )
    .unwrap();
    let sdp = m.problem().unwrap();
    assert_eq!(sdp.blocks()[1], Block::Psd(n + 2 + 1));
}

#[test]
fn parameter_changes_update_without_relowering() {
    let a = mat![[-1.0, 0.5], [0.0, -2.0]];
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let w = m.param("W", Mat::identity(2, 2));
    m.add("P >= 0", lmi! { p >= 0 }).unwrap();
    m.add("Lyapunov", lmi! { a.t() * p + p * &a + w <= 0 })
        .unwrap();
    m.minimize(tr(p)).unwrap();
    let first = m.problem().unwrap();
    assert_eq!(m.lowerings(), 1);
    m.set_param(w, mat![[2.0, 0.5], [0.5, 3.0]]).unwrap();
    let second = m.problem().unwrap();
    assert_eq!(m.lowerings(), 1, "the re-solve path must not re-lower");
    assert!(first.same_structure(&second) || first.nnz() < second.nnz());
    // The same as lowering a fresh model with the new value.
    let mut fresh = Model::new();
    let p2 = fresh.sym("P", 2);
    let w2 = mat![[2.0, 0.5], [0.5, 3.0]];
    fresh.add("P >= 0", lmi! { p2 >= 0 }).unwrap();
    fresh
        .add("Lyapunov", lmi! { a.t() * p2 + p2 * &a + &w2 <= 0 })
        .unwrap();
    fresh.minimize(tr(p2)).unwrap();
    assert_eq!(fresh.problem().unwrap(), second);
}
