//! The working-memory estimate (`sdp_core::memory::estimate`) against the heap a solve
//! really takes: a counting global allocator records the peak of the bytes live during
//! `solve` (requested sizes plus a per-allocation overhead, see [`OVERHEAD`]), and the
//! estimate must bound it on every shape here — many small dense blocks (where the per-block
//! buffers, not the `n²` entries, are the memory), one large block, a long diagonal block,
//! the paper's Theorem 1 and SDPLIB files with and without the double-double end game — and
//! stay within a small factor of it, so that the refusal of [`sdp_core::SolveError::TooLarge`]
//! is neither blind to a problem that would exhaust the machine nor refuses what fits.
//!
//! One test function runs the cases one after the other: the allocator's counters are the
//! process's, and tests in one binary run on parallel threads.

use sdp_core::{memory, solve, Block, Problem, ProblemBuilder, Settings};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

mod common;

/// Bytes counted per allocation beyond its size: glibc's chunk header and rounding (16 B),
/// and for an over-aligned request (faer's matrices ask for 64-byte alignment) the
/// alignment's slack.
const OVERHEAD: usize = 16;

/// Counts the bytes live on the heap and their peak.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn charged(layout: Layout) -> usize {
    let align_slack = if layout.align() > 16 {
        layout.align() - 16
    } else {
        0
    };
    layout.size().div_ceil(16) * 16 + OVERHEAD + align_slack
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(charged(layout), Ordering::Relaxed) + charged(layout);
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(charged(layout), Ordering::Relaxed);
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(charged(layout), Ordering::Relaxed) + charged(layout);
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            let new = Layout::from_size_align(new_size, layout.align()).unwrap();
            let now = LIVE.fetch_add(charged(new), Ordering::Relaxed) + charged(new);
            PEAK.fetch_max(now, Ordering::Relaxed);
            LIVE.fetch_sub(charged(layout), Ordering::Relaxed);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The peak of the heap bytes a solve of `p` added to what was live before it.
fn peak_of_solve(p: &Problem, s: &Settings) -> (usize, String) {
    let before = LIVE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let sol = solve(p, s).expect("solves");
    let what = format!(
        "{:?} {}+{}",
        sol.status, sol.info.iterations, sol.info.extended_iterations
    );
    drop(sol);
    (PEAK.load(Ordering::Relaxed) - before, what)
}

/// `k` dense blocks of order `n` with `m` constraints: constraint `i` puts 1 on the diagonal
/// of every block `≡ i (mod m)`, `F₀ = −I`, `c = (k/m)·n` — so `X = I/…` is interior.
fn many_blocks(k: usize, n: usize, m: usize) -> Problem {
    let mut b = ProblemBuilder::new(vec![Block::Psd(n); k], m);
    for i in 0..m {
        b.set_objective(i, 1.0 + i as f64).unwrap();
    }
    for blk in 0..k {
        let i = blk % m;
        for r in 0..n {
            b.add_entry(i + 1, blk, r, r, 1.0).unwrap();
            if r + 1 < n {
                b.add_entry(i + 1, blk, r, r + 1, 0.25).unwrap();
            }
        }
        b.add_entry(0, blk, 0, 0, 1.0).unwrap();
    }
    b.build().unwrap()
}

/// A diagonal block of order `n` with `m` constraints: constraint `i` is the sum of the
/// diagonal entries `≡ i (mod m)`, `F₀ = −I`.
fn long_diagonal(n: usize, m: usize) -> Problem {
    let mut b = ProblemBuilder::new(vec![Block::Diag(n)], m);
    for i in 0..m {
        b.set_objective(i, 1.0 + (i % 7) as f64).unwrap();
    }
    for r in 0..n {
        b.add_entry(r % m + 1, 0, r, r, 1.0).unwrap();
        b.add_entry(0, 0, r, r, -1.0).unwrap();
    }
    b.build().unwrap()
}

/// Over the shapes below and three settings — the default, without the end game, and a
/// tolerance (1e-15) that no double-precision solve reaches, so that the end game runs
/// wherever it can — the estimate is at least the peak of the heap, and at most four
/// times the largest peak of the settings it covers (the end game's share included only
/// where it can run).
#[test]
fn the_estimate_bounds_the_heap_of_a_solve() {
    let default = Settings::default();
    let plain = Settings::builder()
        .extended_precision(false)
        .build()
        .unwrap();
    let forced = Settings::builder().tolerance(1e-15).build().unwrap();
    // faer's gemm keeps a thread-local packing buffer (64 MiB of address space, touched
    // only as far as used) from its first large product on: made here, before the
    // measurements, since it is the thread's and not the problem's.
    let _ = peak_of_solve(&many_blocks(1, 300, 1), &default);
    let mut cases: Vec<(String, Problem)> = vec![
        ("2000 blocks of order 2".into(), many_blocks(2000, 2, 1)),
        ("1000 blocks of order 3".into(), many_blocks(1000, 3, 4)),
        ("400 blocks of order 6".into(), many_blocks(400, 6, 10)),
        ("100 blocks of order 12".into(), many_blocks(100, 12, 20)),
        // Many constraints and many blocks, each constraint in a few blocks: the starting
        // point once kept a norm per constraint and block (m × blocks: 80 MB here, 1 GB
        // for m = 4,000 and 20,000 blocks) beyond the estimate.
        (
            "5000 blocks of order 2, m = 2000".into(),
            many_blocks(5000, 2, 2000),
        ),
        ("one block of order 300".into(), many_blocks(1, 300, 1)),
        (
            "a diagonal block of order 20000, m = 300".into(),
            long_diagonal(20_000, 300),
        ),
    ];
    for f in [
        "truss1.dat-s",
        "truss2.dat-s",
        "hinf5.dat-s",
        "control3.dat-s",
        "theta1.dat-s",
        "qap6.dat-s",
        "arch0.dat-s",
        "mcp100.dat-s",
    ] {
        cases.push((f.into(), common::sdplib(f)));
    }
    let thm1 = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/paper-lmis/thm1_n4_R1_scaled.dat-s");
    let thm1 = sdp_core::sdpa::read_file(&thm1).unwrap_or_else(|e| panic!("{e}"));
    cases.push(("Theorem 1 (scaled file)".into(), thm1));
    let mut failures = Vec::new();
    for (name, p) in &cases {
        let with_end_game = memory::estimate(p, &default);
        let without = memory::estimate(p, &plain);
        assert_eq!(with_end_game, memory::estimate(p, &forced));
        let (peak_default, s1) = peak_of_solve(p, &default);
        let (peak_plain, s2) = peak_of_solve(p, &plain);
        let (peak_forced, s3) = peak_of_solve(p, &forced);
        let line = format!(
            "{name}: estimate {} / {} B (with / without the end game); peaks {peak_default} \
             ({s1}), {peak_plain} ({s2}), {peak_forced} ({s3}) B",
            with_end_game.bytes, without.bytes
        );
        eprintln!("{line}");
        let with = with_end_game.bytes as f64;
        let plain_bytes = without.bytes as f64;
        let ok = peak_default as f64 <= with
            && peak_forced as f64 <= with
            && peak_plain as f64 <= plain_bytes
            && plain_bytes <= 4.0 * peak_plain as f64
            && with <= 4.0 * peak_default.max(peak_forced) as f64;
        if !ok {
            failures.push(line);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
