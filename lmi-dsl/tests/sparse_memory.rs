//! The coefficients of an evaluated LMI are stored by their nonzero tiles: evaluating and
//! lowering a block LMI of order 100 with 3,450 scalar unknowns (a 20×20 `P`, an 80×80
//! `Γ`) peaks at a few megabytes of heap, where one dense 100×100 coefficient per unknown
//! (the representation before the tiles) held 3,450 × 80 kB = 276 MB for the LMI alone
//! (measured peak of the heap: 584 MB dense, 21 MB tiled; the bound is 46 MB). The lowered problem is the one the
//! dense representation gave, to the bit (its SDPA text, hashed, recorded from the dense
//! code).
//!
//! A counting global allocator, so this is its own test binary with one test.

use faer::Mat;
use lmi_dsl::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = CURRENT.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        CURRENT.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// FNV-1a, 64 bits.
fn fnv(s: &str) -> u64 {
    s.bytes().fold(0xcbf29ce484222325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

#[test]
fn a_block_lmi_with_thousands_of_unknowns_is_lowered_in_little_memory() {
    let (n, f) = (20, 80);
    let a = Mat::from_fn(n, n, |i, j| {
        if i == j {
            -1.0 - 0.1 * i as f64
        } else if j == i + 1 {
            0.5
        } else {
            0.0
        }
    });
    let fm = Mat::from_fn(n, f, |i, j| {
        1e-2 * (((3 * i + 7 * j) % 11) as f64 / 5.0 - 1.0)
    });
    let base = CURRENT.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let mut m = Model::new();
    let p = m.sym("P", n);
    let g = m.sym("Gamma", f);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add("cost", lmi! { [ &a * p + p * a.t(), p * &fm ; *, -g ] < 0 })
        .unwrap();
    m.minimize(tr(g) + tr(p)).unwrap();
    assert_eq!(m.num_scalars(), n * (n + 1) / 2 + f * (f + 1) / 2);
    let sdp = m.problem().unwrap();
    let text = sdp_core::sdpa::write_string(&sdp);
    let peak = PEAK.load(Ordering::Relaxed) - base;
    let hash = fnv(&text);
    eprintln!(
        "peak {:.1} MB above the start; SDPA text {} bytes, hash {hash:#018x}",
        peak as f64 * 1e-6,
        text.len()
    );
    // The dense coefficients of the block LMI alone: 3,450 × 100 × 100 × 8 bytes.
    let dense = m.num_scalars() * (n + f) * (n + f) * 8;
    assert!(
        peak < dense / 6,
        "peak {peak} bytes, the dense coefficients alone {dense}"
    );
    assert_eq!(hash, EXPECTED_HASH, "the lowered problem changed");
}

/// [`fnv`] of the SDPA text that the dense representation lowered the model to.
const EXPECTED_HASH: u64 = 0x8fea_0002_2adc_8251;
