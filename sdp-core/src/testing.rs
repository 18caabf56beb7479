//! Helpers of the unit tests.

use crate::Problem;
use std::path::Path;

/// The SDPA file `name.dat-s` of the folder `dir` of `../shared` beside the checkout
/// (`sdplib`, `paper-lmis`); a missing or malformed file fails the test that asked for it.
pub(crate) fn shared_problem(dir: &str, name: &str) -> Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared")
        .join(dir)
        .join(format!("{name}.dat-s"));
    crate::sdpa::read_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Marsaglia's xorshift64 from a fixed seed: the reproducible pseudo-random stream of the unit
/// tests, as raw 64-bit states.
pub(crate) fn xorshift() -> impl FnMut() -> u64 {
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    }
}

/// [`xorshift`] as uniform doubles in `[−½, ½)` (the top 53 bits).
pub(crate) fn uniform() -> impl FnMut() -> f64 {
    let mut next = xorshift();
    move || (next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}
