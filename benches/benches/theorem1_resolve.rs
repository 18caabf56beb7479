//! Criterion benchmark of many small re-solves: 1,000 Theorem 1 solves of the MIP robot
//! (full 4-state descriptor model, 4 vertices, `Q = I`) for 1,000 input weights `R`
//! log-uniform in `[0.1, 10]`, on 1 and on 2 threads, each solve from the cold start or
//! warm-started from the previous one ([`lmi_dsl::Model::set_warm_start`]). Each thread owns
//! one [`Theorem1`] model, lowered once before the timing; an iteration of the benchmark is
//! `set_r` + `solve` for its share of the weights, in order (the SDP solver runs
//! sequentially, `threads(1)`), the first of them from the cold start. `cargo run --release
//! -p synthesis --example theorem1_resolve` runs the same 1,000 once.
//!
//! ```text
//! cargo bench -p benchmarks --bench theorem1_resolve
//! ```

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use faer::Mat;
use std::time::Duration;
use synthesis::mip;
use synthesis::theorem1::{LmiOptions, Theorem1};

const SOLVES: usize = 1000;

fn models(threads: usize) -> Vec<Theorem1> {
    let poly = mip::polytope_full().expect("built-in MIP data");
    let n = poly.nominal().n();
    let options = LmiOptions {
        settings: Some(
            sdp_core::Settings::builder()
                .threads(1)
                .build()
                .expect("valid settings"),
        ),
        ..LmiOptions::default()
    };
    (0..threads)
        .map(|_| {
            Theorem1::new(
                poly.vertices(),
                Mat::<f64>::identity(n, n).as_ref(),
                Mat::<f64>::identity(1, 1).as_ref(),
                &options,
            )
            .expect("Theorem 1 model")
        })
        .collect()
}

fn bench_resolve(c: &mut Criterion) {
    let rs: Vec<f64> = (0..SOLVES)
        .map(|k| 10f64.powf(-1.0 + 2.0 * k as f64 / (SOLVES - 1) as f64))
        .collect();
    let mut group = c.benchmark_group("theorem1_resolve_1000");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5));
    for (threads, warm) in [(1usize, false), (2, false), (1, true), (2, true)] {
        let mut ms = models(threads);
        let chunk = SOLVES.div_ceil(threads);
        let mode = if warm { "warm" } else { "cold" };
        group.bench_with_input(
            BenchmarkId::from_parameter(format!("{mode}_{threads}_threads")),
            &threads,
            |b, _| {
                b.iter(|| {
                    std::thread::scope(|s| {
                        for (t1, part) in ms.iter_mut().zip(rs.chunks(chunk)) {
                            // Off and on again: the chain starts cold in every iteration.
                            t1.model_mut().set_warm_start(false);
                            t1.model_mut().set_warm_start(warm);
                            s.spawn(move || {
                                for &r in part {
                                    t1.set_r(faer::mat![[r]].as_ref()).expect("set_r");
                                    t1.solve().expect("Theorem 1 solve");
                                }
                            });
                        }
                    })
                })
            },
        );
    }
    group.finish();
}

criterion_group!(benches, bench_resolve);
criterion_main!(benches);
