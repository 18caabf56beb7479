//! A time limit's deadline, read every so many steps of a long loop of the set-up.
//!
//! The set-up before the first iterate (the standard form, the independence test, the
//! starting point) is linear in the data but long when the data are large: 200,000 blocks of
//! order 2 took 0.5–0.9 s to reach the starting point on the 2-core KVM machine
//! (2026-12-21), past a limit of 0.05–0.5 s. Its loops read a [`Clock`] and stop when the
//! deadline has passed; the solve then ends with [`crate::SolveError::TimeLimit`], which
//! names the stage.

use std::time::Instant;

/// How many steps of a loop over blocks (or a constraint's parts in them) pass between two
/// readings of the clock: a reading costs about 25 ns, a step 0.3–50 µs (the standard form's
/// steps allocate several lists each, and on the KVM machine a fresh page costs 2–4 µs).
pub(crate) const BLOCK_STEPS: u32 = 64;

/// How many steps of a loop over the entries of the data (a few ns each) pass between two
/// readings of the clock.
pub(crate) const ENTRY_STEPS: u32 = 1024;

/// A deadline (or none) and a count of the steps since the clock was last read.
#[derive(Debug)]
pub(crate) struct Clock {
    deadline: Option<Instant>,
    steps: u32,
}

impl Clock {
    /// A clock for `deadline`; `None` never passes.
    pub(crate) fn new(deadline: Option<Instant>) -> Self {
        Clock { deadline, steps: 0 }
    }

    /// A clock without a deadline.
    pub(crate) fn none() -> Self {
        Clock::new(None)
    }

    /// One step of a loop over blocks: whether the deadline has passed, read every
    /// [`BLOCK_STEPS`] steps (and on the first).
    #[inline]
    pub(crate) fn passed(&mut self) -> bool {
        self.passed_every(BLOCK_STEPS)
    }

    /// One step of a loop over entries: as [`Clock::passed`], read every [`ENTRY_STEPS`]
    /// steps.
    #[inline]
    pub(crate) fn passed_entry(&mut self) -> bool {
        self.passed_every(ENTRY_STEPS)
    }

    /// One step: whether the deadline has passed, read on every `steps`-th step.
    #[inline]
    fn passed_every(&mut self, steps: u32) -> bool {
        let Some(deadline) = self.deadline else {
            return false;
        };
        let read = self.steps.is_multiple_of(steps);
        self.steps = self.steps.wrapping_add(1);
        read && Instant::now() >= deadline
    }

    /// Whether the deadline has passed, read now.
    pub(crate) fn passed_now(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }
}

/// Drops `value`, the set-up of a problem with `blocks` blocks, on a thread of its own when
/// it has at least [`DROP_LATER_MIN_BLOCKS`], so that a set-up stopped by its time limit
/// returns at once: freeing what it had built is itself long with many blocks (the partial
/// standard form of 200,000 blocks of order 2 took 31 ms to drop, the whole set-up's
/// structures 60–70 ms, measured 2026-12-21). Smaller ones are dropped here (a thread costs
/// about 50 µs). If no thread can be started, `value` is dropped here too.
pub(crate) fn drop_later<T: Send + 'static>(value: T, blocks: usize) {
    if blocks < DROP_LATER_MIN_BLOCKS {
        return drop(value);
    }
    // `spawn` failing drops the closure, and `value` with it, on this thread.
    let _ = std::thread::Builder::new()
        .name("sdp-core drop".into())
        .spawn(move || drop(value));
}

/// Blocks from which [`drop_later`] frees on a thread of its own (about half a millisecond
/// of freeing).
pub(crate) const DROP_LATER_MIN_BLOCKS: usize = 2_000;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clock_passes_only_with_a_passed_deadline() {
        let mut none = Clock::none();
        assert!((0..1000).all(|_| !none.passed()) && !none.passed_now());
        let far = Instant::now() + std::time::Duration::from_secs(3600);
        let mut later = Clock::new(Some(far));
        assert!((0..1000).all(|_| !later.passed()) && !later.passed_now());
        let mut past = Clock::new(Some(Instant::now()));
        // Read on the first step, then every BLOCK_STEPS steps.
        assert!(past.passed());
        assert!((1..BLOCK_STEPS).all(|_| !past.passed()));
        assert!(past.passed() && past.passed_now());
        let mut entries = Clock::new(Some(Instant::now()));
        assert!(entries.passed_entry());
        assert!((1..ENTRY_STEPS).all(|_| !entries.passed_entry()));
        assert!(entries.passed_entry());
    }
}
