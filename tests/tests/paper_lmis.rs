//! Theorem 1 of the paper for the 4-state MIP robot, raw and row-scaled SDPA files: both must
//! solve to optimality with the same objective and the same x, and the raw solution must be
//! feasible as checked from the raw data.

// Checks are written `!(value <= limit)` on purpose: a NaN must fail them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod sdp_check;

use sdp_check::*;
use sdp_core::{sdpa, solve, Problem, Settings, Solution, Status};

fn solve_file(name: &str) -> (Problem, Solution) {
    let path = shared_dir("paper-lmis").join(name);
    let p = sdpa::read_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let sol = solve(&p, &Settings::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
    (p, sol)
}

#[test]
fn theorem1_raw_and_scaled_agree() {
    let (raw, raw_sol) = solve_file("thm1_n4_R1.dat-s");
    let (scaled, scaled_sol) = solve_file("thm1_n4_R1_scaled.dat-s");
    let mut failures = Vec::new();
    for (name, sol) in [("raw", &raw_sol), ("scaled", &scaled_sol)] {
        if sol.status != Status::Optimal {
            failures.push(format!(
                "{name}: status {} (expected optimal), dimacs {:?}",
                sol.status, sol.info.dimacs
            ));
        }
    }

    let a = dot_c(&raw, &raw_sol.x);
    let b = dot_c(&scaled, &scaled_sol.x);
    let rel = (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
    if !(rel <= 1e-7) {
        failures.push(format!(
            "objectives differ: raw {a:.12e}, scaled {b:.12e} (relative {rel:e})"
        ));
    }

    let inf_norm = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let diff: Vec<f64> = raw_sol
        .x
        .iter()
        .zip(&scaled_sol.x)
        .map(|(u, v)| u - v)
        .collect();
    let scale = inf_norm(&raw_sol.x).max(inf_norm(&scaled_sol.x));
    if raw_sol.x.len() != scaled_sol.x.len() || !(inf_norm(&diff) <= 1e-4 * scale) {
        failures.push(format!(
            "x differ: ‖Δx‖∞ = {:e}, ‖x‖∞ = {scale:e}\nraw    {:?}\nscaled {:?}",
            inf_norm(&diff),
            raw_sol.x,
            scaled_sol.x
        ));
    }

    // X = Σ xᵢFᵢ − F₀ of the raw solution, from the raw data, block by block.
    let x = &raw_sol.x;
    let slack = assemble(&raw, x, -1.0);
    for (k, l) in min_eigs(&slack).into_iter().enumerate() {
        let block_scale = (fro_norm_block(&raw, 0, Some(k))
            + x.iter()
                .enumerate()
                .map(|(i, xi)| xi.abs() * fro_norm_block(&raw, i + 1, Some(k)))
                .sum::<f64>())
        .max(1.0);
        if !(l >= -1e-7 * block_scale) {
            failures.push(format!(
                "raw solution: block {}: λmin(X) = {l:e} < -1e-7·{block_scale:e}",
                k + 1
            ));
        }
    }
    println!(
        "raw: {} obj {a:.12e} iter {}; scaled: {} obj {b:.12e} iter {}",
        raw_sol.status, raw_sol.info.iterations, scaled_sol.status, scaled_sol.info.iterations
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
