//! The working memory of a solve, estimated from the problem before anything is allocated.
//!
//! A solve keeps about 30 dense `n×n` matrices per dense block of order `n` (the iterates,
//! their factors and inverses, the directions and the step-length buffers) and a few `m×m`
//! ones (the Schur complement, the copy its factorisation works in, the Gram matrix of the
//! independence test for `m ≤ 3000`); the double-double end game, when it can run (its
//! iteration estimated within [`Settings::extended_budget`]), keeps most of them again in
//! twice the width. A problem of a few kilobytes can so ask for terabytes (an SDPA file declaring
//! one dense block of order 100,000: 80 GB per matrix), which would end the process in an
//! allocation failure or with the system's out-of-memory killer. [`estimate`] counts it, and
//! [`crate::solve`] refuses a problem whose estimate exceeds [`Settings::memory_limit`]
//! (default: the machine's physical memory) with [`crate::SolveError::TooLarge`], naming the
//! largest block.
//!
//! Calibrated by the peak of the heap during `solve`, counted by a global allocator
//! (`tests/memory_estimate.rs`, 2026-12-20), which the estimate must bound on every shape
//! there: the double phase keeps 27–30 `n×n` matrices per dense block of order `n` (counted
//! here as 32), each as faer allocates it — columns padded to a multiple of eight entries, so
//! that a 2×2 block takes 128 bytes, not 32 — plus about 2 kB of per-block bookkeeping; so
//! for blocks of order 2–6 the padding and the bookkeeping, not the `n²` entries, are most of
//! the memory (2,000 blocks of order 2: 16.8 MB, 8.4 kB a block, against 5.2 MB estimated
//! from `32 n²` entries alone before). The end game keeps about 22 double-double matrices
//! per dense block (counted as 24) and four of order `m`. Peak resident memory
//! (`/usr/bin/time -f %M`, `lmi solve`, 2026-12-19): one dense block of order 800 or 1,600
//! with m = 1 took 152 and 546 MB; a diagonal block with m = 2,000 or 4,000 constraints 70
//! and 263 MB, 2.1–2.2 `m×m` matrices (counted here as 4).

use crate::problem::{Block, Problem};
use crate::settings::Settings;

/// Dense `n×n` matrices counted per dense block of order `n` in double precision.
const DENSE_BLOCK_MATRICES: u64 = 32;

/// Double-double `n×n` matrices counted per dense block when the end game can run.
const DD_BLOCK_MATRICES: u64 = 24;

/// Dense `m×m` matrices counted for the Schur complement and its companions.
const SCHUR_MATRICES: u64 = 4;

/// Double-double `m×m` matrices counted for the end game's Schur complement, its factor, the
/// regularised copy a failed factorisation makes, and the split high and low parts of the
/// blocked factorisation (`refine`'s `kernel::cholesky_blocked`, rows padded to groups of
/// four: one more matrix's worth, kept with the factor from one iteration to the next).
const DD_SCHUR_MATRICES: u64 = 4;

/// Vectors of the block's order counted per diagonal block (in each precision).
const DIAG_BLOCK_VECTORS: u64 = 40;

/// Bytes counted per matrix beyond its entries: the allocator's header and the slack of
/// faer's 64-byte alignment (double-double buffers: 96).
const ALLOCATION_BYTES: u64 = 64;

/// Bytes counted per block beyond its matrices, in each precision: the entries of the
/// per-block lists (a block's value in each of the ~27 block vectors, its constraint lists,
/// its factor and step-length workspaces), about 2 kB measured.
const BLOCK_BYTES: u64 = 2048;

/// Bytes counted for any solve: the vectors of length `m`, the settings, the measures.
const FIXED_BYTES: u64 = 64 << 10;

/// Bytes counted per stored nonzero of the data: the problem (32), the standard form's
/// lists (upper and both triangles, the flat copy of the Schur assembly: about 100) and the
/// F1 batch's `Â`, stored dense only where its products by column cost less than the
/// gathers, which in the usual assembly order (sparse constraints first) means at least about
/// 1/32 of it nonzero (≤ 256 bytes per nonzero).
const BYTES_PER_NONZERO: u64 = 400;

/// The estimated working memory of a solve, with its largest part.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MemoryEstimate {
    /// Bytes in all (saturating at `u64::MAX`).
    pub bytes: u64,
    /// Bytes of the Schur complement and its companions (`m×m`, double precision).
    pub schur_bytes: u64,
    /// Bytes of all dense blocks (double precision).
    pub dense_bytes: u64,
    /// The dense block with the most bytes (double precision), 0-based, and those bytes
    /// (`None` without dense blocks).
    pub largest_block: Option<(usize, u64)>,
    /// Whether the double-double end game can run (its iteration estimated within
    /// [`Settings::extended_budget`]), so that its share is included.
    pub extended: bool,
    /// The end game's share of [`Self::bytes`] (0 when it cannot run).
    pub extended_bytes: u64,
}

/// Bytes of an `f64` matrix of order `n` as faer allocates it: each column padded to a
/// multiple of eight entries (64 bytes), plus [`ALLOCATION_BYTES`].
fn faer_matrix_bytes(n: u64) -> u64 {
    n.div_ceil(8)
        .saturating_mul(64)
        .saturating_mul(n)
        .saturating_add(ALLOCATION_BYTES)
}

/// Bytes of a double-double matrix of order `n` (plain column-major buffers).
fn dd_matrix_bytes(n: u64) -> u64 {
    n.saturating_mul(n)
        .saturating_mul(16)
        .saturating_add(ALLOCATION_BYTES + 32)
}

/// The working memory a solve of `problem` with `settings` is estimated to take (see the
/// [module documentation](self)). Scalar blocks (diagonal, or dense of order 1) count as
/// the one diagonal block the solver merges them into when there are several.
///
/// ```
/// use sdp_core::{memory, Block, ProblemBuilder, Settings};
/// let p = ProblemBuilder::new(vec![Block::Psd(100_000)], 1).build()?;
/// let e = memory::estimate(&p, &Settings::default());
/// assert!(e.bytes > 1u64 << 40); // over a terabyte: refused by `solve`
/// assert_eq!(e.largest_block.map(|b| b.0), Some(0));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn estimate(problem: &Problem, settings: &Settings) -> MemoryEstimate {
    let m = problem.num_vars() as u64;
    let sq = |n: u64| n.saturating_mul(n).saturating_mul(8);
    let schur_bytes = sq(m).saturating_mul(SCHUR_MATRICES);
    let mut total = schur_bytes.saturating_add(FIXED_BYTES);
    let mut extra = sq(m)
        .saturating_mul(2 * DD_SCHUR_MATRICES)
        .saturating_add(FIXED_BYTES);
    let mut dense_bytes = 0u64;
    let mut largest: Option<(usize, u64)> = None;
    let is_scalar = |b: &Block| matches!(b, Block::Diag(_) | Block::Psd(1));
    let merged = problem.blocks().iter().filter(|b| is_scalar(b)).count() >= 2;
    let mut scalar_order = 0u64;
    // The end game's cost estimate (`refine::iteration_cost`), from the problem alone:
    // m³/3 and 12 n³ per dense block.
    let mut dd_cost = (m as f64).powi(3) / 3.0;
    for (k, b) in problem.blocks().iter().enumerate() {
        if merged && is_scalar(b) {
            scalar_order = scalar_order.saturating_add(b.dim() as u64);
            continue;
        }
        let (bytes, dd_bytes) = match *b {
            Block::Psd(n) => {
                dd_cost += 12.0 * (n as f64).powi(3);
                let n = n as u64;
                let bytes = faer_matrix_bytes(n)
                    .saturating_mul(DENSE_BLOCK_MATRICES)
                    .saturating_add(BLOCK_BYTES);
                if largest.is_none_or(|(_, most)| bytes > most) {
                    largest = Some((k, bytes));
                }
                dense_bytes = dense_bytes.saturating_add(bytes);
                let dd_bytes = dd_matrix_bytes(n)
                    .saturating_mul(DD_BLOCK_MATRICES)
                    .saturating_add(BLOCK_BYTES);
                (bytes, dd_bytes)
            }
            Block::Diag(n) => diag_bytes(n as u64),
        };
        total = total.saturating_add(bytes);
        extra = extra.saturating_add(dd_bytes);
    }
    if scalar_order > 0 {
        let (bytes, dd_bytes) = diag_bytes(scalar_order);
        total = total.saturating_add(bytes);
        extra = extra.saturating_add(dd_bytes);
    }
    total = total.saturating_add((problem.nnz() as u64).saturating_mul(BYTES_PER_NONZERO));
    let extended = settings.extended_precision && dd_cost <= settings.extended_budget;
    let extended_bytes = if extended { extra } else { 0 };
    MemoryEstimate {
        bytes: total.saturating_add(extended_bytes),
        schur_bytes,
        dense_bytes,
        largest_block: largest,
        extended,
        extended_bytes,
    }
}

/// Bytes of a diagonal block of order `n`, in double precision and in the end game.
fn diag_bytes(n: u64) -> (u64, u64) {
    let vectors = n.saturating_mul(DIAG_BLOCK_VECTORS);
    (
        vectors.saturating_mul(8).saturating_add(BLOCK_BYTES),
        vectors.saturating_mul(16).saturating_add(BLOCK_BYTES),
    )
}

/// The machine's physical memory in bytes (`totalram` of `sysinfo(2)`, the figure
/// `/proc/meminfo` shows as `MemTotal`, asked once per process); `None` where it cannot be
/// read (then no default limit applies).
pub fn physical_memory() -> Option<u64> {
    // Asked once: a re-solve loop (1,000 Theorem 1 solves of about half a millisecond each)
    // should not pay a system call per solve.
    static TOTAL: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    *TOTAL.get_or_init(|| total_ram().or_else(read_mem_total))
}

/// `totalram · mem_unit` of `sysinfo(2)`. One system call instead of reading and parsing
/// `/proc/meminfo` (1.5 kB of text the kernel formats from several counters): that read was
/// 3 % of the process time of `lmi solve` on truss4 (about 45 µs of 1.4 ms, perf, AMD EPYC
/// 2-core KVM, 2026-12-20).
fn total_ram() -> Option<u64> {
    #[cfg(all(target_os = "linux", target_pointer_width = "64"))]
    {
        /// `struct sysinfo` of `<sys/sysinfo.h>` on 64-bit Linux (112 bytes).
        #[repr(C)]
        struct SysInfo {
            uptime: i64,
            loads: [u64; 3],
            totalram: u64,
            freeram: u64,
            sharedram: u64,
            bufferram: u64,
            totalswap: u64,
            freeswap: u64,
            procs: u16,
            pad: u16,
            totalhigh: u64,
            freehigh: u64,
            mem_unit: u32,
            reserved: [u8; 4],
        }
        extern "C" {
            fn sysinfo(info: *mut SysInfo) -> i32;
        }
        // SAFETY: all-zero bytes are a valid `SysInfo` (integers only).
        let mut info: SysInfo = unsafe { std::mem::zeroed() };
        // SAFETY: `sysinfo` writes one `struct sysinfo` into the pointer given, which points
        // at one of the same layout.
        let ok = unsafe { sysinfo(&mut info) } == 0;
        let unit = u64::from(info.mem_unit.max(1));
        (ok && info.totalram > 0)
            .then(|| info.totalram.checked_mul(unit))
            .flatten()
    }
    #[cfg(not(all(target_os = "linux", target_pointer_width = "64")))]
    {
        None
    }
}

/// The memory this process may use, in bytes: the physical memory, or the address-space
/// limit (`ulimit -v`, `RLIMIT_AS`) when that is smaller; `None` when neither is known. The
/// default limit of a solve ([`crate::Settings::memory_limit`] unset), of the SDPA reader
/// and of lmi-dsl's models. Read once per process.
pub fn available_memory() -> Option<u64> {
    static AVAILABLE: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    *AVAILABLE.get_or_init(|| match (physical_memory(), address_space_limit()) {
        (Some(p), Some(a)) => Some(p.min(a)),
        (p, a) => p.or(a),
    })
}

/// The soft `RLIMIT_AS` in bytes, `None` when unlimited or unknown.
fn address_space_limit() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        #[repr(C)]
        struct Rlimit {
            cur: u64,
            max: u64,
        }
        extern "C" {
            fn getrlimit(resource: i32, rlim: *mut Rlimit) -> i32;
        }
        const RLIMIT_AS: i32 = 9;
        let mut r = Rlimit { cur: 0, max: 0 };
        // SAFETY: `getrlimit` writes one `struct rlimit` (two 64-bit fields on Linux) into
        // the pointer given, which points at one.
        let ok = unsafe { getrlimit(RLIMIT_AS, &mut r) } == 0;
        // RLIM_INFINITY is all ones.
        (ok && r.cur != u64::MAX).then_some(r.cur)
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}

/// `MemTotal` of `/proc/meminfo`, in bytes.
fn read_mem_total() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

/// Bytes as a short human figure (`1.5 GB`, decimal units).
pub(crate) fn human(bytes: u64) -> String {
    let b = bytes as f64;
    match b {
        b if b >= 1e12 => format!("{:.1} TB", b / 1e12),
        b if b >= 1e9 => format!("{:.1} GB", b / 1e9),
        b if b >= 1e6 => format!("{:.1} MB", b / 1e6),
        b if b >= 1e3 => format!("{:.1} kB", b / 1e3),
        b => format!("{b} B"),
    }
}

/// `Err` when `problem`'s estimate exceeds the limit of `settings` (or the physical memory).
pub(crate) fn check(problem: &Problem, settings: &Settings) -> Result<(), crate::SolveError> {
    let (limit, source) = match settings.memory_limit {
        Some(l) => (l, "the setting memory_limit"),
        None => match available_memory() {
            Some(l) if Some(l) == physical_memory() => (l, "the machine's physical memory"),
            Some(l) => (l, "the address-space limit (ulimit -v)"),
            None => return Ok(()),
        },
    };
    let e = estimate(problem, settings);
    if e.bytes <= limit {
        return Ok(());
    }
    // The parts worth naming: a tenth of the f64 total or more.
    let base = e.bytes - e.extended_bytes;
    let mut parts = Vec::new();
    if e.schur_bytes >= base / 10 {
        parts.push(format!(
            "the Schur complement of m = {} constraints {}",
            problem.num_vars(),
            human(e.schur_bytes)
        ));
    }
    if let Some((k, bytes)) = e.largest_block {
        let n = problem.blocks()[k].dim();
        if bytes >= base / 10 {
            parts.push(format!("block {} (dense, {n}×{n}) {}", k + 1, human(bytes)));
        } else if e.dense_bytes >= base / 10 {
            parts.push(format!(
                "the dense blocks {} (the largest block {}, {n}×{n})",
                human(e.dense_bytes),
                k + 1
            ));
        }
    }
    if e.extended && e.extended_bytes >= base / 10 {
        parts.push(format!(
            "the double-double end game's copies {}",
            human(e.extended_bytes)
        ));
    }
    if parts.is_empty() {
        parts.push(format!("{} stored nonzeros", problem.nnz()));
    }
    Err(crate::SolveError::TooLarge {
        needed: e.bytes,
        limit,
        what: format!(
            "about {} of working memory ({}), more than {} ({source})",
            human(e.bytes),
            parts.join("; "),
            human(limit)
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ProblemBuilder;

    #[test]
    fn the_estimate_counts_blocks_and_the_schur_complement() {
        let p = ProblemBuilder::new(vec![Block::Psd(1000), Block::Diag(10)], 2000)
            .build()
            .unwrap();
        let s = Settings::builder()
            .extended_precision(false)
            .build()
            .unwrap();
        let e = estimate(&p, &s);
        assert_eq!(e.schur_bytes, 4 * 8 * 2000 * 2000);
        // 1000 is a multiple of 8: no padding; 64 bytes per matrix, 2 kB per block.
        let block = 32 * (8 * 1000 * 1000 + 64) + 2048;
        assert_eq!(e.largest_block, Some((0, block)));
        assert_eq!(e.dense_bytes, block);
        let diag = 10 * 8 * 40 + 2048;
        assert_eq!(e.bytes, (64 << 10) + e.schur_bytes + block + diag);
        assert!(!e.extended && e.extended_bytes == 0);
        // With the end game possible (cost 2000³/3 + 12·1000³ ≈ 1.5e10 > 1e10: not).
        assert!(!estimate(&p, &Settings::default()).extended);
        // A block of order 2 is padded to 8 rows: 128 bytes a matrix, not 32.
        let small = ProblemBuilder::new(vec![Block::Psd(2), Block::Psd(10)], 3)
            .build()
            .unwrap();
        let e = estimate(&small, &Settings::default());
        assert!(e.extended);
        let f64_part =
            (64 << 10) + 4 * 8 * 9 + (32 * (128 + 64) + 2048) + (32 * (16 * 8 * 10 + 64) + 2048);
        let dd_part =
            (64 << 10) + 4 * 16 * 9 + (24 * (16 * 4 + 96) + 2048) + (24 * (16 * 100 + 96) + 2048);
        assert_eq!(e.extended_bytes, dd_part);
        assert_eq!(e.bytes, f64_part + dd_part);
        // Scalar blocks count as the one diagonal block they are merged into.
        let scalars = ProblemBuilder::new(vec![Block::Psd(1); 1000], 1)
            .build()
            .unwrap();
        let e = estimate(&scalars, &s);
        assert_eq!(e.bytes, (64 << 10) + 4 * 8 + 1000 * 8 * 40 + 2048);
        assert_eq!(e.largest_block, None);
    }

    #[test]
    fn sizes_beyond_u64_saturate() {
        let p = ProblemBuilder::new(vec![Block::Psd(usize::MAX / 2)], 1)
            .build()
            .unwrap();
        assert_eq!(estimate(&p, &Settings::default()).bytes, u64::MAX);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn the_system_call_agrees_with_proc_meminfo() {
        // Both report the kernel's `totalram_pages`, in bytes and in kB (pages of 4 kB at
        // least, so the kB figure is exact).
        let from_call = total_ram().expect("sysinfo");
        assert_eq!(Some(from_call), read_mem_total());
        assert_eq!(physical_memory(), Some(from_call));
    }

    #[test]
    fn figures_are_human() {
        assert_eq!(human(999), "999 B");
        assert_eq!(human(2_500_000), "2.5 MB");
        assert_eq!(human(80_000_000_000), "80.0 GB");
    }
}
