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
