//! The heap policy of the `lmi` process: memory the solver frees is kept for its next
//! allocations instead of being handed back to the kernel.
//!
//! Why: glibc's `malloc` returns the top of the heap to the kernel once more than 128 KiB of
//! it is free (`M_TRIM_THRESHOLD`) and serves blocks from 128 KiB on (raised dynamically up to
//! 32 MiB) by `mmap`, unmapped on `free`; memory taken again after that is new to the process
//! and each 4 KiB page costs a page fault on first touch — about 4 µs on the 2-core KVM
//! machines of the README (measured 2026-12-19: 4.2 µs per page faulted and zeroed, 0.15 µs
//! to touch it again). An interior-point iteration frees and takes back the same buffers, so
//! on SDPLIB's theta2 the process took 2,504 page faults, of which 504 were such returns
//! (qap6 2,639 and 525); kept, theta2 ran in 0.965 and qap6 in 0.966 of the time (21
//! alternated runs each), with the same results (the allocator's policy changes no
//! arithmetic). A solve is short and the process exits after it, so nothing is lost by
//! keeping the memory; the peak is what it was.

/// Keeps freed memory in the process (no trimming of the heap's top, no `mmap` below the
/// 32 MiB ceiling glibc allows for the threshold). Nothing on other C libraries.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn mallopt(param: i32, value: i32) -> i32;
        }
        // glibc's <malloc.h>.
        const M_TRIM_THRESHOLD: i32 = -1;
        const M_MMAP_THRESHOLD: i32 = -3;
        // SAFETY: `mallopt` only sets allocator parameters; it is called before any other
        // thread exists. A rejected value (return 0) leaves glibc's default, which is safe.
        unsafe {
            mallopt(M_TRIM_THRESHOLD, i32::MAX);
            mallopt(M_MMAP_THRESHOLD, 32 << 20);
        }
    }
}

#[cfg(all(test, target_os = "linux", target_env = "gnu"))]
mod tests {
    use super::keep_freed_memory;

    /// Minor page faults of the calling thread so far (`/proc/thread-self/stat`, field 10).
    fn minor_faults() -> u64 {
        let stat = std::fs::read_to_string("/proc/thread-self/stat").expect("procfs");
        // The fields after the command name, which is in parentheses.
        let rest = stat.rsplit(')').next().expect("stat format");
        rest.split_whitespace()
            .nth(7)
            .and_then(|v| v.parse().ok())
            .expect("minflt")
    }

    /// Takes `bytes`, writes one byte per page, frees it; the faults that took.
    fn touch(bytes: usize) -> u64 {
        let before = minor_faults();
        let mut v = vec![0u8; bytes];
        for i in (0..bytes).step_by(4096) {
            v[i] = 1;
        }
        std::hint::black_box(&v);
        drop(v);
        minor_faults() - before
    }

    /// With the policy, a block freed and taken again is not faulted in again: glibc's
    /// default serves a 1 MiB block by `mmap` twice here (the first `free` raises its
    /// threshold to exactly 1 MiB, which the next request of 1 MiB plus its header still
    /// reaches), about 256 faults each time.
    #[test]
    fn freed_memory_is_reused_without_faults() {
        keep_freed_memory();
        let first = touch(1 << 20);
        let again = touch(1 << 20);
        assert!(first >= 200, "the first touch faults every page: {first}");
        assert!(
            again < 20,
            "taken again, the pages are still mapped: {again} faults"
        );
    }
}
