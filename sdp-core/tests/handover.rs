//! Where double precision loses `𝒜(X) = b` near the optimum, the double phase hands over to
//! the double-double end game at once (ipm.rs, `LOST_FEASIBILITY_FACTOR`): on SDPLIB's
//! control3 and control4 the primal infeasibility jumps from below 1e-9 to about 1e-7 at
//! iteration 16, and the end game starts from iteration 15 (the last feasible iterate) in
//! any case; the two iterations the other stall rules took before handing over were wasted.

use sdp_core::sdpa::read_file;
use sdp_core::{solve, Problem, Settings, Status};
use std::path::Path;

fn shared(name: &str) -> Problem {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/sdplib")
        .join(name);
    read_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn double_phase_stops_at_the_first_iterate_that_lost_primal_feasibility() {
    // SDPLIB reference optimal values (../shared/sdplib/README.md, 7 digits).
    for (name, reference) in [("control3.dat-s", 13.63327), ("control4.dat-s", 19.79423)] {
        let sol = solve(&shared(name), &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Optimal, "{name}");
        assert!(
            (sol.primal_objective - reference).abs() <= 1e-6 * reference.abs(),
            "{name}: {} against {reference}",
            sol.primal_objective
        );
        assert!(sol.info.extended_iterations > 0, "{name}: no end game");
        // Iterations 1..=16 in double precision (the 16th is the one that lost
        // feasibility); before the rule, 18.
        let double = sol.info.iterations - sol.info.extended_iterations;
        assert!(double <= 16, "{name}: {double} double-precision iterations");
        assert!(sol.info.dimacs[0] <= 1e-8, "{name}: {:?}", sol.info.dimacs);
    }
}
