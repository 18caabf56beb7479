//! Criterion benchmark of `sdp_core::solve` over the SDPLIB subset in `../shared/sdplib`.
//!
//! ```text
//! cargo bench -p benchmarks --bench reference_suite                        # every problem
//! SDPLIB_FILTER=control cargo bench -p benchmarks --bench reference_suite  # names containing "control"
//! cargo bench -p benchmarks --bench reference_suite -- sdplib_read          # reading the files only
//! ```
//!
//! The group `sdplib_read` times `sdp_core::sdpa::read_file` alone (the file's text, its
//! tokens and numbers, the entries' sort): a share of `lmi solve`'s process time on the
//! files with many entries and short solves (infp1, infd1: about a sixth).
//!
//! The data are read at run time; when the folder is missing the benchmark prints a
//! message and measures nothing. `infp1` and `infd1` are included (they time the
//! infeasibility detection). Each problem uses criterion's minimum of 10 samples and a
//! short measurement time, so a full run takes a few minutes.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The SDPLIB folder beside the project checkout.
fn sdplib_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/sdplib")
}

/// `.dat-s` files of `dir` whose stem contains `filter`, sorted by name.
fn problem_files(dir: &Path, filter: &str) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "dat-s"))
        .filter(|p| {
            p.file_stem()
                .and_then(|s| s.to_str())
                .is_some_and(|s| s.contains(filter))
        })
        .collect();
    files.sort();
    files
}

/// The file's name without its extension (the benchmark's parameter).
fn stem(path: &Path) -> String {
    path.file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("?")
        .to_owned()
}

fn bench_sdplib(c: &mut Criterion) {
    let dir = sdplib_dir();
    if !dir.is_dir() {
        eprintln!(
            "sdplib bench: {} not found, skipping (the SDPLIB files live in ../shared/sdplib)",
            dir.display()
        );
        return;
    }
    let filter = std::env::var("SDPLIB_FILTER").unwrap_or_default();
    let files = problem_files(&dir, &filter);
    if files.is_empty() {
        eprintln!(
            "sdplib bench: no problem in {} matches SDPLIB_FILTER={filter:?}",
            dir.display()
        );
        return;
    }
    let settings = sdp_core::Settings::default();
    let mut group = c.benchmark_group("sdplib");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for path in &files {
        let name = stem(path);
        let problem = match sdp_core::sdpa::read_file(path) {
            Ok(p) => p,
            Err(e) => {
                eprintln!(
                    "sdplib bench: cannot read {}: {e}, skipping",
                    path.display()
                );
                continue;
            }
        };
        group.bench_with_input(BenchmarkId::from_parameter(&name), &problem, |b, p| {
            b.iter(|| sdp_core::solve(p, &settings).expect("solve failed"))
        });
    }
    group.finish();
}

fn bench_read(c: &mut Criterion) {
    let dir = sdplib_dir();
    let filter = std::env::var("SDPLIB_FILTER").unwrap_or_default();
    let files = problem_files(&dir, &filter);
    if files.is_empty() {
        eprintln!("sdplib_read bench: no SDPLIB file in {}", dir.display());
        return;
    }
    let mut group = c.benchmark_group("sdplib_read");
    group.sample_size(20);
    group.measurement_time(Duration::from_millis(500));
    for path in &files {
        let name = stem(path);
        group.bench_with_input(BenchmarkId::from_parameter(&name), path, |b, p| {
            b.iter(|| sdp_core::sdpa::read_file(p).expect("read failed"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_sdplib, bench_read);
criterion_main!(benches);
