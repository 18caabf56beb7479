//! The deadline of a model's work ([`Model::set_deadline`](crate::Model::set_deadline)):
//! looked at between constraints and, inside the long loops of evaluation and lowering
//! (over the coefficient matrices of an expression, the blocks of a symmetry check, the
//! entries of the SDP), about every [`CHECK_ENTRIES`] numbers processed, so that a check
//! costs nothing measurable (one clock read per ~10⁵ numbers touched) and the work stops
//! within a few tenths of a millisecond of the deadline.

use std::time::Instant;

use crate::error::{ErrorKind, LmiError};

/// About how many numbers (matrix entries read or written) are processed between two
/// reads of the clock in a loop that checks the deadline. A read costs about 25 ns; 2¹⁶
/// numbers take 20–100 µs to copy or compare.
pub(crate) const CHECK_ENTRIES: usize = 1 << 16;

/// When the work must end (`None`: never). `Copy`, so it is passed by value into the loops.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Deadline(pub Option<Instant>);

impl Deadline {
    /// No deadline.
    pub const NONE: Deadline = Deadline(None);

    /// `Err(TimeLimit)` when the deadline has passed; `stage` says what was being done
    /// ("assembling a block matrix") and is formed only then.
    pub fn check(self, stage: impl FnOnce() -> String) -> Result<(), LmiError> {
        let Some(deadline) = self.0 else {
            return Ok(());
        };
        let now = Instant::now();
        if now < deadline {
            return Ok(());
        }
        Err(time_limit_error(&stage(), (now - deadline).as_secs_f64()))
    }

    /// How many items of `size` numbers each a loop processes between two checks
    /// ([`Deadline::check_every`]). Without a deadline, `usize::MAX`: only item 0 is
    /// checked (and that check returns at once).
    pub fn every(self, size: usize) -> usize {
        if self.0.is_none() {
            return usize::MAX;
        }
        (CHECK_ENTRIES / size.max(1)).max(1)
    }

    /// [`Deadline::check`] at item `k` of a loop when `k` is a multiple of `every` (from
    /// [`Deadline::every`]).
    #[inline]
    pub fn check_every(
        self,
        k: usize,
        every: usize,
        stage: impl FnOnce() -> String,
    ) -> Result<(), LmiError> {
        if k.is_multiple_of(every) {
            self.check(stage)
        } else {
            Ok(())
        }
    }

    /// The seconds left before the deadline (`None` without one; 0 once it has passed).
    pub fn seconds_left(self) -> Option<f64> {
        self.0.map(|d| {
            d.checked_duration_since(Instant::now())
                .map_or(0.0, |left| left.as_secs_f64())
        })
    }
}

/// The [`ErrorKind::TimeLimit`] error: the time limit passed while `stage`, `late` seconds
/// before the check that noticed it.
pub(crate) fn time_limit_error(stage: &str, late: f64) -> LmiError {
    LmiError::new(
        ErrorKind::TimeLimit,
        format!(
            "the time limit passed while {stage} (noticed {:.1} ms after the deadline)",
            late * 1e3
        ),
    )
}
