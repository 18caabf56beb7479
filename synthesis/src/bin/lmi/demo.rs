//! What `lmi` does without a subcommand: for now, a demonstration solving a small embedded
//! SDP (to be replaced by the MIP robot design).

use crate::report;
use sdp_core::{sdpa, Settings};

/// Example 1 of the SDPA manual: three variables, one 2×2 block; the optimum is
/// cᵀx = −41.9 at x = (−1.1, −2.7375, −0.55).
pub const EXAMPLE: &str = "\"SDPA manual, example 1: optimal objective -41.9
3 = m
1 = nblocks
2 = block sizes
48 -8 20
0 1 1 1 -11
0 1 2 2 23
1 1 1 1 10
1 1 1 2 4
2 1 2 2 -8
3 1 1 2 -8
3 1 2 2 -2
";

/// Solves [`EXAMPLE`] and prints the summary; returns the exit code.
pub fn run() -> i32 {
    println!("lmi: no subcommand given; solving a small demonstration SDP (SDPA example 1).");
    println!("Run `lmi --help` for the subcommands, e.g. `lmi solve FILE.dat-s`.\n");
    let problem = match sdpa::read_str(EXAMPLE) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("lmi: embedded example: {e}");
            return 2;
        }
    };
    let code = report::solve_and_report("sdpa-example-1", &problem, &Settings::default(), false);
    println!("(expected: optimal, objective -41.9 at x = (-1.1, -2.7375, -0.55))");
    code
}

#[cfg(test)]
mod tests {
    #[test]
    fn example_parses() {
        let p = sdp_core::sdpa::read_str(super::EXAMPLE).unwrap();
        assert_eq!(p.num_vars(), 3);
        assert_eq!(p.c(), &[48.0, -8.0, 20.0]);
    }
}
