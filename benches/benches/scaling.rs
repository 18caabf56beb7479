//! Criterion benchmarks of the scaling study (the full sweeps with fitted exponents are the
//! `scaling` binary: `cargo run --release -p benchmarks --bin scaling`).
//!
//! ```text
//! cargo bench -p benchmarks --bench scaling                      # all groups, a few minutes
//! cargo bench -p benchmarks --bench scaling -- thm1_states       # one group
//! ```
//!
//! Groups:
//! * `thm1_states`: Theorem 1 (`Theorem1::new` + `solve`, random family of
//!   [`benchmarks::Theorem1Family`]) with n = 2, 4, 8, 16 states, N = 1 vertex;
//! * `thm1_vertices`: n = 4 (the MIP size), N = 1, 4, 16, 64 vertices;
//! * `control`: `sdp_core::solve` on SDPLIB control1–control3 (read from `../shared/sdplib`;
//!   a missing file is reported and skipped).
//!
//! 10 samples each, short warm-up and measurement times.

use criterion::{criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion};
use std::time::Duration;

use benchmarks::{sdplib_dir, theorem1_instance, Theorem1Instance};
use criterion::measurement::WallTime;
use synthesis::theorem1::{LmiOptions, Theorem1};

fn configure(group: &mut BenchmarkGroup<'_, WallTime>) {
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
}

fn bench_instance(group: &mut BenchmarkGroup<'_, WallTime>, id: usize, inst: &Theorem1Instance) {
    let opts = LmiOptions::default();
    group.bench_with_input(BenchmarkId::from_parameter(id), inst, |b, inst| {
        b.iter(|| {
            Theorem1::new(&inst.vertices, inst.q.as_ref(), inst.r.as_ref(), &opts)
                .and_then(|mut t| t.solve())
                .expect("Theorem 1 instance did not solve")
        })
    });
}

fn bench_states(c: &mut Criterion) {
    let mut group = c.benchmark_group("thm1_states");
    configure(&mut group);
    for n in [2, 4, 8, 16] {
        let inst = theorem1_instance(n, 1).expect("generator");
        bench_instance(&mut group, n, &inst);
    }
    group.finish();
}

fn bench_vertices(c: &mut Criterion) {
    let mut group = c.benchmark_group("thm1_vertices");
    configure(&mut group);
    for vertices in [1, 4, 16, 64] {
        let inst = theorem1_instance(4, vertices).expect("generator");
        bench_instance(&mut group, vertices, &inst);
    }
    group.finish();
}

fn bench_control(c: &mut Criterion) {
    let dir = sdplib_dir();
    let settings = sdp_core::Settings::default();
    let mut group = c.benchmark_group("control");
    configure(&mut group);
    for name in ["control1", "control2", "control3"] {
        let path = dir.join(format!("{name}.dat-s"));
        let problem = match sdp_core::sdpa::read_file(&path) {
            Ok(p) => p,
            Err(e) => {
                eprintln!(
                    "scaling bench: cannot read {}: {e}, skipping",
                    path.display()
                );
                continue;
            }
        };
        group.bench_with_input(BenchmarkId::from_parameter(name), &problem, |b, p| {
            b.iter(|| sdp_core::solve(p, &settings).expect("solve failed"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_states, bench_vertices, bench_control);
criterion_main!(benches);
