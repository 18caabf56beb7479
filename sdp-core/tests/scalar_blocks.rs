//! Problems with many scalar blocks (dense blocks of order 1 and diagonal blocks), which the
//! solver merges into one diagonal block (`merge.rs`) and hands back in the caller's block
//! structure: a closed-form optimum checked here outside the solver, the same answer bit
//! for bit as the problem written with one diagonal block by hand, infeasible and unbounded
//! cases with their certificates, a warm start and the set-up cache.

use sdp_core::{
    solve, solve_from, Block, BlockValue, Certificate, Problem, ProblemBuilder, Settings,
    SetupCache, Status,
};

mod common;
use common::*;

/// Number of user blocks of [`family`].
const K: usize = 1200;

/// The block of [`family`] holding the largest entry of `F₀`.
const PEAK: usize = 600;

/// The user's block `k` of [`family`]: `Psd(1)`, `Diag(2)` or `Psd(2)` in turn.
fn block_of(k: usize) -> Block {
    match k % 3 {
        0 => Block::Psd(1),
        1 => Block::Diag(2),
        _ => Block::Psd(2),
    }
}

/// `F₀` of [`family`] as `(block, row, col, value)`: scalars in [0, 3), dense blocks
/// `[a b; b a]` with `a + |b| < 3`, and `5 + r` in block [`PEAK`] (a `Psd(1)`).
fn f0_entries(r: f64) -> Vec<(usize, usize, usize, f64)> {
    let mut out = Vec::new();
    for k in 0..K {
        let v = ((k * 37) % 100) as f64 / 50.0; // in [0, 2)
        match block_of(k) {
            Block::Psd(1) => out.push((k, 0, 0, if k == PEAK { 5.0 + r } else { v })),
            Block::Diag(_) => {
                out.push((k, 0, 0, v));
                out.push((k, 1, 1, 2.9 - v));
            }
            _ => {
                out.push((k, 0, 0, 0.5 * v));
                out.push((k, 0, 1, -0.9));
                out.push((k, 1, 1, 0.5 * v));
            }
        }
    }
    out
}

/// `min x  s.t.  x·I − F₀ ⪰ 0` over [`K`] blocks of orders 1 and 2: the optimum is
/// `x = λmax(F₀) = 5 + r`, attained only in block [`PEAK`], so the dual optimum is `Y` with
/// a single 1 there.
fn family(r: f64) -> Problem {
    let blocks: Vec<Block> = (0..K).map(block_of).collect();
    let mut b = ProblemBuilder::new(blocks.clone(), 1);
    b.set_objective(0, 1.0).unwrap();
    for (k, blk) in blocks.iter().enumerate() {
        for i in 0..blk.dim() {
            b.add_entry(1, k, i, i, 1.0).unwrap();
        }
    }
    for (k, i, j, v) in f0_entries(r) {
        b.add_entry(0, k, i, j, v).unwrap();
    }
    b.build().unwrap()
}

/// [`family`] written by hand with its scalar blocks as one diagonal block in place of the
/// first (block 0), the dense blocks after it in their order, and where each user block went.
fn family_by_hand(r: f64) -> (Problem, Vec<(usize, usize)>) {
    let mut blocks = vec![Block::Diag(0)];
    let mut place = Vec::new();
    let mut diag = 0;
    for k in 0..K {
        match block_of(k) {
            Block::Psd(2) => {
                place.push((blocks.len(), 0));
                blocks.push(Block::Psd(2));
            }
            b => {
                place.push((0, diag));
                diag += b.dim();
            }
        }
    }
    blocks[0] = Block::Diag(diag);
    let mut b = ProblemBuilder::new(blocks, 1);
    b.set_objective(0, 1.0).unwrap();
    for (k, &(blk, off)) in place.iter().enumerate() {
        for i in 0..block_of(k).dim() {
            b.add_entry(1, blk, off + i, off + i, 1.0).unwrap();
        }
    }
    for (k, i, j, v) in f0_entries(r) {
        let (blk, off) = place[k];
        b.add_entry(0, blk, off + i, off + j, v).unwrap();
    }
    (b.build().unwrap(), place)
}

/// Each returned block has the shape of the user's block.
fn assert_user_structure(p: &Problem, blocks: &[BlockValue], what: &str) {
    assert_eq!(blocks.len(), p.blocks().len(), "{what}");
    for (k, (v, b)) in blocks.iter().zip(p.blocks()).enumerate() {
        let ok = match (v, b) {
            (BlockValue::Dense(g), Block::Psd(n)) => g.nrows() == *n && g.ncols() == *n,
            (BlockValue::Diag(d), Block::Diag(n)) => d.len() == *n,
            _ => false,
        };
        assert!(ok, "{what}: block {k} is {v:?}, the problem's {b:?}");
    }
}

#[test]
fn many_scalar_blocks_reach_the_closed_form_in_the_users_structure() {
    let p = family(0.0);
    let sol = solve(&p, &Settings::default()).unwrap();
    let what = describe(&sol);
    assert_eq!(sol.status, Status::Optimal, "{what}");
    assert!((sol.x[0] - 5.0).abs() <= 1e-7 * 5.0, "{what}");
    assert_user_structure(&p, &sol.primal_slack.blocks, "X");
    assert_user_structure(&p, &sol.dual.blocks, "Y");
    // Checked here, on dense copies of the user's data: X = x I − F₀ ⪰ 0, ⟨F₁,Y⟩ = 1, the
    // dual objective, and Y's mass in block PEAK.
    let y = to_dense(&sol.dual);
    assert!(min_eig(&combination(&p, &sol.x, 1.0)) >= -1e-8, "{what}");
    assert!(min_eig(&y) >= -1e-8, "{what}");
    assert!((inner(&dense(&p, 1), &y) - 1.0).abs() <= 1e-8, "{what}");
    assert!((inner(&dense(&p, 0), &y) - 5.0).abs() <= 5e-8, "{what}");
    assert!(
        (y[PEAK][(0, 0)] - 1.0).abs() <= 1e-6,
        "Y at the peak {:e}",
        y[PEAK][(0, 0)]
    );
    // The returned X is Σ xᵢFᵢ − F₀ block by block, here at the peak and next to it.
    let x = to_dense(&sol.primal_slack);
    for k in [PEAK - 1, PEAK, PEAK + 1] {
        let want = combination(&p, &sol.x, 1.0);
        assert!((&x[k] - &want[k]).norm_max() <= 1e-9, "X block {k}");
    }
}

#[test]
fn merged_solve_is_the_hand_merged_problems_bit_for_bit() {
    let p = family(0.25);
    let (q, place) = family_by_hand(0.25);
    let s = Settings::default();
    let a = solve(&p, &s).unwrap();
    let b = solve(&q, &s).unwrap();
    assert_eq!(a.status, b.status);
    assert_eq!(a.x[0].to_bits(), b.x[0].to_bits());
    assert_eq!(a.info.iterations, b.info.iterations);
    assert_eq!(a.info.dimacs, b.info.dimacs);
    for (k, &(blk, off)) in place.iter().enumerate() {
        for (mine, theirs) in [(&a.dual, &b.dual), (&a.primal_slack, &b.primal_slack)] {
            let n = block_of(k).dim();
            for i in 0..n {
                for j in 0..n {
                    let t = match &theirs.blocks[blk] {
                        BlockValue::Diag(d) if i == j => d[off + i],
                        BlockValue::Diag(_) => 0.0,
                        BlockValue::Dense(g) => g[(i, j)],
                    };
                    assert_eq!(mine.blocks[k].get(i, j).to_bits(), t.to_bits(), "block {k}");
                }
            }
        }
    }
}

/// `(matrix, block, row, col, value)` entries over `blocks` with `c = (1)`.
fn small(blocks: Vec<Block>, entries: &[(usize, usize, usize, usize, f64)]) -> Problem {
    let mut b = ProblemBuilder::new(blocks, 1);
    b.set_objective(0, 1.0).unwrap();
    for &(m, k, i, j, v) in entries {
        b.add_entry(m, k, i, j, v).unwrap();
    }
    b.build().unwrap()
}

#[test]
fn infeasible_scalar_blocks_come_with_a_certificate_in_the_users_structure() {
    // x − 1 ≥ 0 (Psd(1)), [x 0; 0 x + 3] ⪰ 0, −x ≥ 0 (Psd(1)), x + 2 ≥ 0 (Diag(1)).
    let p = small(
        vec![Block::Psd(1), Block::Psd(2), Block::Psd(1), Block::Diag(1)],
        &[
            (1, 0, 0, 0, 1.0),
            (0, 0, 0, 0, 1.0),
            (1, 1, 0, 0, 1.0),
            (1, 1, 1, 1, 1.0),
            (0, 1, 1, 1, -3.0),
            (1, 2, 0, 0, -1.0),
            (1, 3, 0, 0, 1.0),
            (0, 3, 0, 0, -2.0),
        ],
    );
    let sol = solve(&p, &Settings::default()).unwrap();
    let what = describe(&sol);
    assert_eq!(sol.status, Status::PrimalInfeasible, "{what}");
    let Some(cert @ Certificate::PrimalInfeasible { y }) = &sol.certificate else {
        panic!("no certificate: {what}");
    };
    assert_user_structure(&p, &y.blocks, "certificate Y");
    // Checked here: Y ⪰ 0, ⟨F₁,Y⟩ = 0, ⟨F₀,Y⟩ > 0 (its only such Y has Y₀ = Y₂).
    let yd = to_dense(y);
    let t = inner(&dense(&p, 0), &yd);
    assert!(t > 0.0, "⟨F₀,Y⟩ = {t:e}");
    assert!(min_eig(&yd) >= -1e-8 * t, "{what}");
    let r = inner(&dense(&p, 1), &yd);
    assert!(
        r.abs() <= 1e-8 * t,
        "⟨F₁,Y⟩ = {r:e}, ⟨F₀,Y⟩ = {t:e}, {y:?}: {what}"
    );
    assert!(cert.violation(&p) <= 1e-8, "{what}");
}

#[test]
fn unbounded_scalar_blocks_come_with_a_ray() {
    // min −x  s.t.  x ≥ 0 (Psd(1)), x + 1 ≥ 0 (Diag(1)), [x + 1 0; 0 1] ⪰ 0: unbounded.
    let mut p = small(
        vec![Block::Psd(1), Block::Diag(1), Block::Psd(2)],
        &[
            (1, 0, 0, 0, 1.0),
            (1, 1, 0, 0, 1.0),
            (0, 1, 0, 0, -1.0),
            (1, 2, 0, 0, 1.0),
            (0, 2, 0, 0, -1.0),
            (0, 2, 1, 1, -1.0),
        ],
    );
    p = p.with_objective(vec![-1.0]).unwrap();
    let sol = solve(&p, &Settings::default()).unwrap();
    let what = describe(&sol);
    assert_eq!(sol.status, Status::DualInfeasible, "{what}");
    let Some(cert @ Certificate::DualInfeasible { x }) = &sol.certificate else {
        panic!("no certificate: {what}");
    };
    assert!(dot(p.c(), x) < 0.0, "{what}");
    assert!(
        min_eig(&combination(&p, x, 0.0)) >= -1e-8 * x[0].abs(),
        "{what}"
    );
    assert!(cert.violation(&p) <= 1e-8, "{what}");
}

#[test]
fn warm_starts_and_the_setup_cache_keep_the_users_structure() {
    let s = Settings::builder().keep_warm_start(true).build().unwrap();
    let p = family(0.0);
    let first = solve(&p, &s).unwrap();
    let start = first.warm_start.expect("a warm start is kept");
    assert_user_structure(&p, &start.primal_slack.blocks, "warm X");
    assert_user_structure(&p, &start.dual.blocks, "warm Y");
    let q = family(0.01);
    let next = solve_from(&q, &s, &start).unwrap();
    let what = describe(&next);
    assert_eq!(next.status, Status::Optimal, "{what}");
    assert!(next.info.warm_started, "{what}");
    assert!((next.x[0] - 5.01).abs() <= 1e-7 * 5.01, "{what}");
    // Re-solves through the cache: the same answers as fresh solves, the set-up built once.
    let mut cache = SetupCache::new();
    for r in [0.0, 0.5, 1.0] {
        let a = cache.solve(&family(r), &s).unwrap();
        let b = solve(&family(r), &s).unwrap();
        assert_eq!(a.x[0].to_bits(), b.x[0].to_bits(), "r = {r}");
        assert!((a.x[0] - (5.0 + r)).abs() <= 1e-7 * (5.0 + r), "r = {r}");
    }
    assert_eq!((cache.builds(), cache.reuses()), (1, 2));
}
