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
