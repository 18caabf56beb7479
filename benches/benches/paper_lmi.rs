//! Criterion benchmark of `sdp_core::solve` on the Theorem 1 LMI of the paper (4-state MIP
//! robot, R = 1), raw and scaled, from `../shared/paper-lmis`.
//!
//! ```text
//! cargo bench -p benchmarks --bench paper_lmi
//! ```
//!
//! The files are read at run time; a missing file is reported and skipped.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::path::Path;
use std::time::Duration;

const FILES: [(&str, &str); 2] = [
    ("thm1_raw", "thm1_n4_R1.dat-s"),
    ("thm1_scaled", "thm1_n4_R1_scaled.dat-s"),
];

fn bench_paper(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/paper-lmis");
    let settings = sdp_core::Settings::default();
    let mut group = c.benchmark_group("paper_lmi");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for (id, file) in FILES {
        let path = dir.join(file);
        let problem = match sdp_core::sdpa::read_file(&path) {
            Ok(p) => p,
            Err(e) => {
                eprintln!(
                    "paper_lmi bench: cannot read {}: {e}, skipping",
                    path.display()
                );
                continue;
            }
        };
        // The raw file is badly scaled and may end in a non-optimal status; that is
        // still a timing of interest, so only an `Err` aborts.
        group.bench_with_input(BenchmarkId::from_parameter(id), &problem, |b, p| {
            b.iter(|| sdp_core::solve(p, &settings).expect("solve failed"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_paper);
criterion_main!(benches);
