//! Criterion benchmarks of problem structures that used to cost far more than their size:
//! many scalar blocks (merged into one diagonal block since 2026-12-19: 20,000 dense blocks
//! of order 1 took 0.97 s and 179 MB before, the same problem written with one diagonal
//! block 0.024 s), and a graph-partitioning problem (gpp, one all-ones constraint beside
//! `diag(X) = 1`) whose F1 batch's `Â` is stored by columns since the same day (of order 300:
//! 3.9 s and 186 MB before, 1.1 s and 39 MB after, process runs of `lmi solve`).
//!
//! ```text
//! cargo bench -p benchmarks --bench structure
//! ```

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use sdp_core::{Block, Problem, ProblemBuilder, Settings, Status};
use std::time::Duration;

/// `min x  s.t.  x − v_k ≥ 0` for `k < count`, written as `count` dense blocks of order 1
/// (`as_diagonal = false`) or as one diagonal block: the optimum is `max v_k = 7`.
fn scalar_blocks(count: usize, as_diagonal: bool) -> Problem {
    let blocks = if as_diagonal {
        vec![Block::Diag(count)]
    } else {
        vec![Block::Psd(1); count]
    };
    let mut b = ProblemBuilder::new(blocks, 1);
    b.set_objective(0, 1.0).expect("valid");
    for k in 0..count {
        let (blk, at) = if as_diagonal { (0, k) } else { (k, 0) };
        b.add_entry(1, blk, at, at, 1.0).expect("valid");
        b.add_entry(0, blk, at, at, 1.0 + (k % 7) as f64)
            .expect("valid");
    }
    b.build().expect("valid")
}

/// A graph-partitioning SDP of order `n` in SDPLIB's gpp form: `max ⟨L, X⟩`-like objective
/// from a ring with chords, `diag(X) = 1`, `⟨J, X⟩ = 0`.
fn gpp(n: usize) -> Problem {
    let m = n + 1;
    let mut b = ProblemBuilder::new(vec![Block::Psd(n)], m);
    for i in 0..n {
        b.set_objective(i, 1.0).expect("valid");
        b.add_entry(i + 1, 0, i, i, 1.0).expect("valid");
        for step in [1, 7, 31] {
            b.add_entry(0, 0, i, (i + step) % n, -1.0).expect("valid");
        }
        for j in i..n {
            b.add_entry(m, 0, i, j, 1.0).expect("valid");
        }
    }
    b.build().expect("valid")
}

fn bench_structure(c: &mut Criterion) {
    let settings = Settings::default();
    let mut group = c.benchmark_group("structure");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    let cases = [
        ("scalar_blocks_20000_dense", scalar_blocks(20_000, false)),
        ("scalar_blocks_20000_diagonal", scalar_blocks(20_000, true)),
        ("gpp_100", gpp(100)),
        ("gpp_200", gpp(200)),
    ];
    for (id, problem) in &cases {
        let sol = sdp_core::solve(problem, &settings).expect("solve");
        assert_eq!(sol.status, Status::Optimal, "{id}");
        group.bench_with_input(BenchmarkId::from_parameter(id), problem, |b, p| {
            b.iter(|| sdp_core::solve(p, &settings).expect("solve"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_structure);
criterion_main!(benches);
