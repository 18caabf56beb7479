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

/// The process's allocator: the system's (glibc's `malloc`), except that a request aligned
/// to 32 or 64 bytes is served by a plain `malloc` of `size + align` bytes, aligned inside it,
/// with the start of the `malloc`ed block stored in the 8 bytes before the returned pointer.
///
/// Why: faer allocates every matrix aligned to 64 bytes, and glibc serves that by
/// `posix_memalign`, which takes a block of `size + align` and splits its head and tail off
/// into the free lists — several times the work of a `malloc`. With many small blocks that
/// dominated the set-up: 200,000 dense blocks of order 2 (about six million matrices) spent
/// 42 % of their time in `_int_memalign` (perf, 2026-12-20). The memory per matrix is the same
/// (`size + align` in both). Larger alignments go to the system as before.
pub struct Heap;

/// The alignments [`Heap`] serves itself.
const OWN_ALIGN: std::ops::RangeInclusive<usize> = 32..=64;

// SAFETY: every block handed out is `layout.size()` bytes inside a live `System` block,
// aligned to `layout.align()`; `dealloc` and `realloc` find the `System` block from the
// stored pointer only for the alignments that `alloc` stored it for, which the layout
// passed back (the same as at allocation, by `GlobalAlloc`'s contract) tells apart.
unsafe impl std::alloc::GlobalAlloc for Heap {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        use std::alloc::{Layout, System};
        let align = layout.align();
        if !OWN_ALIGN.contains(&align) {
            // SAFETY: the caller's layout, passed on.
            return unsafe { System.alloc(layout) };
        }
        let Some(size) = layout.size().checked_add(align) else {
            return std::ptr::null_mut();
        };
        let Ok(outer) = Layout::from_size_align(size, 16) else {
            return std::ptr::null_mut();
        };
        // SAFETY: a non-zero size (at least `align`).
        let raw = unsafe { System.alloc(outer) };
        if raw.is_null() {
            return raw;
        }
        // `raw` is 16-aligned, so the aligned pointer is 16 to `align` bytes past it: room
        // for the stored pointer before it, and `layout.size()` bytes after it.
        let offset = align - (raw as usize & (align - 1));
        // SAFETY: `offset ≤ align`, inside the block.
        let aligned = unsafe { raw.add(offset) };
        // SAFETY: `offset ≥ 16`, so the 8 bytes before `aligned` are in the block, and
        // `aligned` is 8-aligned.
        unsafe { (aligned as *mut *mut u8).sub(1).write(raw) };
        aligned
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        use std::alloc::{Layout, System};
        let align = layout.align();
        if !OWN_ALIGN.contains(&align) {
            // SAFETY: allocated by `System` with this layout.
            return unsafe { System.dealloc(ptr, layout) };
        }
        // SAFETY: `alloc` stored the block's start before `ptr`.
        let raw = unsafe { (ptr as *mut *mut u8).sub(1).read() };
        // SAFETY: the layout `alloc` took the block with (its size did not overflow then).
        unsafe {
            System.dealloc(
                raw,
                Layout::from_size_align_unchecked(layout.size() + align, 16),
            )
        };
    }

    unsafe fn alloc_zeroed(&self, layout: std::alloc::Layout) -> *mut u8 {
        if !OWN_ALIGN.contains(&layout.align()) {
            // SAFETY: the caller's layout, passed on (`calloc`: fresh pages are not
            // written twice).
            return unsafe { std::alloc::System.alloc_zeroed(layout) };
        }
        // SAFETY: the caller's layout.
        let p = unsafe { self.alloc(layout) };
        if !p.is_null() {
            // SAFETY: `layout.size()` bytes from `p` are ours.
            unsafe { p.write_bytes(0, layout.size()) };
        }
        p
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, new_size: usize) -> *mut u8 {
        use std::alloc::{Layout, System};
        if !OWN_ALIGN.contains(&layout.align()) {
            // SAFETY: allocated by `System` with this layout.
            return unsafe { System.realloc(ptr, layout, new_size) };
        }
        let Ok(new_layout) = Layout::from_size_align(new_size, layout.align()) else {
            return std::ptr::null_mut();
        };
        // SAFETY: a valid layout of the same alignment.
        let new = unsafe { self.alloc(new_layout) };
        if !new.is_null() {
            // SAFETY: both blocks hold at least the smaller size; they are distinct.
            unsafe {
                std::ptr::copy_nonoverlapping(ptr, new, layout.size().min(new_size));
                self.dealloc(ptr, layout);
            }
        }
        new
    }
}

/// Serialises the tests of this file, which all allocate from the one process heap.
#[cfg(test)]
static TEST_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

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
    /// default serves a block of 16 MiB by `mmap`, 4,096 faults each time. 16 MiB, not less:
    /// the other tests of this binary free a few MiB of touched heap, which the policy keeps
    /// (that is its point), so a smaller first request could be served from pages already
    /// mapped; at least half of these 16 MiB are new. The heap tests take
    /// [`super::TEST_LOCK`], so that no other allocation of theirs lands in the freed block
    /// between the two touches.
    #[test]
    fn freed_memory_is_reused_without_faults() {
        let _serial = super::TEST_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        keep_freed_memory();
        let first = touch(16 << 20);
        let again = touch(16 << 20);
        assert!(
            first >= 2048,
            "the first touch faults every new page: {first}"
        );
        assert!(
            again < 20,
            "taken again, the pages are still mapped: {again} faults"
        );
    }
}

#[cfg(test)]
mod allocator_tests {
    use super::Heap;
    use std::alloc::{GlobalAlloc, Layout};

    /// Every alignment from 1 to 4,096 and sizes around them: the pointer is aligned, the
    /// bytes are ours (written and read back while the neighbours live), `alloc_zeroed`
    /// zeroes, `realloc` keeps the common prefix, and everything is freed.
    #[test]
    fn blocks_are_aligned_writable_and_kept_through_realloc() {
        let _serial = super::TEST_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let mut live: Vec<(*mut u8, Layout, u8)> = Vec::new();
        let mut tag = 0u8;
        for align in (0..=12).map(|k| 1usize << k) {
            for size in [1, 7, 8, 31, 32, 33, 64, 100, 128, 1000, 4096, 70_000] {
                let layout = Layout::from_size_align(size, align).unwrap();
                tag = tag.wrapping_add(1);
                // SAFETY: non-zero sizes; each block is freed below with its layout.
                unsafe {
                    let z = Heap.alloc_zeroed(layout);
                    assert!(!z.is_null() && (z as usize).is_multiple_of(align));
                    assert!(std::slice::from_raw_parts(z, size).iter().all(|&b| b == 0));
                    Heap.dealloc(z, layout);
                    let p = Heap.alloc(layout);
                    assert!(
                        !p.is_null() && (p as usize).is_multiple_of(align),
                        "{size} {align}"
                    );
                    p.write_bytes(tag, size);
                    live.push((p, layout, tag));
                }
            }
        }
        for (p, layout, tag) in &mut live {
            // SAFETY: live blocks of these layouts; the new size is non-zero.
            unsafe {
                assert!(std::slice::from_raw_parts(*p, layout.size())
                    .iter()
                    .all(|b| b == tag));
                let new_size = layout.size() * 3 + 5;
                let q = Heap.realloc(*p, *layout, new_size);
                assert!(!q.is_null() && (q as usize).is_multiple_of(layout.align()));
                assert!(std::slice::from_raw_parts(q, layout.size())
                    .iter()
                    .all(|b| b == tag));
                *p = q;
                *layout = Layout::from_size_align(new_size, layout.align()).unwrap();
            }
        }
        for (p, layout, _) in live {
            // SAFETY: each block once, with its current layout.
            unsafe { Heap.dealloc(p, layout) };
        }
    }

    /// faer's matrices (64-byte aligned) through the process's allocator: a product and a
    /// Cholesky factor give what they give on any allocator.
    #[test]
    fn faer_runs_on_it() {
        let _serial = super::TEST_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let a = faer::Mat::<f64>::from_fn(37, 37, |i, j| {
            if i == j {
                40.0
            } else {
                1.0 / (1 + i + j) as f64
            }
        });
        let l = a.llt(faer::Side::Lower).expect("positive definite");
        let back = l.L() * l.L().transpose();
        assert!((&back - &a).norm_max() < 1e-12);
        assert_eq!((a.as_ptr() as usize) % 64, 0);
    }
}
