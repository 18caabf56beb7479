//! Where double precision loses `𝒜(X) = b` near the optimum, the double phase hands over to
//! the double-double end game at once (ipm.rs, `LOST_FEASIBILITY_FACTOR`): on SDPLIB's
//! control3 and control4 the primal infeasibility jumped from below 1e-9 to about 1e-7 at
//! iteration 16, and the end game started from iteration 15 (the last feasible iterate) in
//! any case; the two iterations the other stall rules took before handing over were wasted.
//! (Since the step lengths' eigenvalues are bisected to a relative 1e-5 instead of the last
//! bit, control4 reaches the tolerance in 16 double-precision iterations; control5 loses
//! feasibility at its 16th.)

mod common;

use common::sdplib;
use sdp_core::{solve, Settings, Status};

#[test]
fn double_phase_stops_at_the_first_iterate_that_lost_primal_feasibility() {
    // SDPLIB reference optimal values (../shared/sdplib/README.md, 7 digits).
    for (name, reference) in [("control3.dat-s", 13.63327), ("control5.dat-s", 16.8836)] {
        let sol = solve(&sdplib(name), &Settings::default()).unwrap();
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

/// The end game's second-order term weighs 1.5 (refine.rs, `CORRECTOR_WEIGHT`): on hinf1 and
/// hinf4 the double-double steps alternated between long and short, μ-raising ones, and took
/// 22 and 16 iterations with Mehrotra's weight 1; with 1.5, 18 and 12.
#[test]
fn end_game_with_the_heavier_second_order_term_takes_fewer_iterations() {
    for (name, reference, most) in [("hinf1.dat-s", 2.0326, 19), ("hinf4.dat-s", 274.764, 13)] {
        let sol = solve(&sdplib(name), &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Optimal, "{name}");
        // SDPLIB's reference values have 5 and 6 digits.
        assert!(
            (sol.primal_objective - reference).abs() <= 1e-4 * reference.abs(),
            "{name}: {} against {reference}",
            sol.primal_objective
        );
        assert!(
            sol.info.extended_iterations > 0 && sol.info.extended_iterations <= most,
            "{name}: {} double-double iterations",
            sol.info.extended_iterations
        );
    }
}

/// The end game stops after 4 iterations without a 10 % gain (ipm.rs, `END_GAME_STALL`; it
/// was 8). On SDPLIB's hinf7 neither the double-double phase nor its triple-double rerun
/// reaches 1e-8: the answer is `reduced_accuracy`, within 2e-8 in every DIMACS measure, and
/// it is the same whichever the count; with 8 it took 53 iterations in all, with 4 it took
/// 45 (48 since the step lengths' eigenvalues are bisected to a relative 1e-5: the double
/// phase's trajectory moved, and hinf7's iteration count varies by a few with any change of
/// rounding: 43 to 62 over the file and 40 renumberings before, 32 to 53 now).
#[test]
fn a_stalled_end_game_stops_after_four_iterations_without_gain() {
    let sol = solve(&sdplib("hinf7.dat-s"), &Settings::default()).unwrap();
    assert_eq!(sol.status, Status::ReducedAccuracy);
    // SDPLIB's reference value is 3.91e+02: within one unit of its last digit.
    let reference = 391.0;
    assert!(
        (sol.primal_objective - reference).abs() <= 1.0,
        "{} against {reference}",
        sol.primal_objective
    );
    let worst = sol.info.dimacs.iter().fold(0.0f64, |w, v| w.max(v.abs()));
    assert!(worst <= 2e-8, "{:?}", sol.info.dimacs);
    assert!(
        sol.info.iterations <= 48,
        "{} iterations",
        sol.info.iterations
    );
}

/// The triple-double rerun is made only when the double-double phase ended within
/// `refine::RERUN_WITHIN` = 4 times the tolerance. On hinf5 at 1e-8 it ends near 6–8e-8 and
/// the rerun never reached the tolerance from there (41 of 41 orderings `reduced_accuracy`
/// with or without it), so it is not made: 22 extended iterations instead of 35, the answer
/// still `reduced_accuracy` within 1.1e-7 and SDPLIB's 3.63e+02 by the README's rule. At
/// 1e-7 the answer stays `optimal` (on the file the double-double phase reaches it; of 41
/// orderings one needed the rerun, from 1.05 times the tolerance, and was still given it).
#[test]
fn the_rerun_is_made_only_near_the_tolerance() {
    let p = sdplib("hinf5.dat-s");
    let sol = solve(&p, &Settings::default()).unwrap();
    assert_eq!(sol.status, Status::ReducedAccuracy);
    let worst = sol.info.dimacs.iter().fold(0.0f64, |w, v| w.max(v.abs()));
    assert!(worst <= 1.1e-7, "{:?}", sol.info.dimacs);
    assert!((sol.primal_objective - 363.0).abs() <= 1.0);
    assert!(
        sol.info.extended_iterations <= 25,
        "{} extended iterations: the rerun ran",
        sol.info.extended_iterations
    );
    let loose = Settings::builder().tolerance(1e-7).build().unwrap();
    let sol = solve(&p, &loose).unwrap();
    assert_eq!(sol.status, Status::Optimal, "{:?}", sol.info.dimacs);
}
