//! Solving and reporting, shared by the subcommands: the human summary and the JSON line.

use sdp_core::{Problem, Settings, Solution};
use serde_json::{json, Value};

/// Solves `problem`, prints the summary (and the JSON line when `json`) to standard output,
/// and returns the exit code (`Status::exit_code()`, or 3 if the solver fails). A time limit
/// that passes in the solver's set-up, before there is an iterate, gives no answer and the
/// exit code of `time_limit`, as one that passes while the file is read.
pub fn solve_and_report(name: &str, problem: &Problem, settings: &Settings, json: bool) -> i32 {
    match sdp_core::solve(problem, settings) {
        Ok(sol) => {
            print!("{}", summary(name, problem, &sol));
            if json {
                println!("{}", to_json(name, problem, &sol));
            }
            sol.status.exit_code()
        }
        Err(e @ sdp_core::SolveError::TimeLimit { .. }) => {
            eprintln!(
                "lmi: {name}: {e} (the solver's share of the time limit: {:.3} s)",
                settings.time_limit.unwrap_or(0.0)
            );
            sdp_core::Status::TimeLimit.exit_code()
        }
        Err(e) => {
            eprintln!("lmi: {name}: solver error: {e}");
            3
        }
    }
}

/// The human-readable summary of a solve.
pub fn summary(name: &str, problem: &Problem, sol: &Solution) -> String {
    let sizes: Vec<i64> = problem.blocks().iter().map(|b| b.sdpa_size()).collect();
    let blocks = block_list(&sizes);
    let dimacs: Vec<String> = sol.info.dimacs.iter().map(|d| format!("{d:.1e}")).collect();
    let mut s = format!(
        "problem           {name}: m = {}, blocks [{}], nnz = {}\n\
         status            {}\n\
         primal objective  {:.10e}\n\
         dual objective    {:.10e}\n\
         DIMACS errors     {}\n\
         iterations        {} ({} in double-double)\n\
         solve time        {:.3} s\n",
        problem.num_vars(),
        blocks,
        problem.nnz(),
        sol.status,
        sol.primal_objective,
        sol.dual_objective,
        dimacs.join(" "),
        sol.info.iterations,
        sol.info.extended_iterations,
        sol.info.solve_seconds,
    );
    if let Some(c) = &sol.certificate {
        s.push_str(&format!(
            "certificate       violation {:.1e}\n",
            c.violation(problem)
        ));
    }
    if let Some(r) = &sol.info.recession {
        s.push_str(&format!(
            "no interior       the optimum is approached only as x grows: ‖x‖ = {:.1e}, {:.3} times that of an iterate {:.0e} times less accurate, along d with λmin(Σ dᵢFᵢ) = {:.1e}·‖Σ dᵢFᵢ‖ and cᵀd = {:.1e}·‖c‖; so no Y ≻ 0 satisfies ⟨Fᵢ,Y⟩ = cᵢ (see sdp_core::recession)\n",
            r.norm_x, r.growth, r.gap_fall, r.min_eigenvalue, r.objective_slope
        ));
    }
    s
}

/// The JSON object of a solve (non-finite numbers become `null`).
pub fn to_json(name: &str, problem: &Problem, sol: &Solution) -> Value {
    let mut v = json!({
        "file": name,
        "status": sol.status.name(),
        "exit_code": sol.status.exit_code(),
        "objective": objective(problem, &sol.x),
        "primal_objective": sol.primal_objective,
        "dual_objective": sol.dual_objective,
        "iterations": sol.info.iterations,
        "extended_iterations": sol.info.extended_iterations,
        "solve_seconds": sol.info.solve_seconds,
        "dimacs": sol.info.dimacs.to_vec(),
        "rel_gap": sol.info.rel_gap,
        "m": problem.num_vars(),
        "x": sol.x,
    });
    if let Some(c) = &sol.certificate {
        v["certificate_violation"] = json!(c.violation(problem));
    }
    if let Some(r) = &sol.info.recession {
        v["recession"] = json!(r);
    }
    v
}

/// `cᵀx` computed from the data.
pub fn objective(problem: &Problem, x: &[f64]) -> f64 {
    problem.c().iter().zip(x).map(|(c, x)| c * x).sum()
}

/// The block sizes of an SDPA file as the summary prints them: in order, a run of three or
/// more equal sizes as `size×count`, and at most [`BLOCK_LIST_GROUPS`] groups, the rest
/// counted ("… 12 more blocks"). A file of 200,000 blocks of order 2 printed all of them, a
/// line of 400 kB.
fn block_list(sizes: &[i64]) -> String {
    let mut groups: Vec<String> = Vec::new();
    let mut k = 0;
    while k < sizes.len() {
        if groups.len() == BLOCK_LIST_GROUPS {
            groups.push(format!("… {} more blocks", sizes.len() - k));
            break;
        }
        let run = sizes[k..].iter().take_while(|&&s| s == sizes[k]).count();
        if run >= 3 {
            groups.push(format!("{}×{run}", sizes[k]));
            k += run;
        } else {
            groups.push(sizes[k].to_string());
            k += 1;
        }
    }
    groups.join(" ")
}

/// The most groups [`block_list`] prints.
const BLOCK_LIST_GROUPS: usize = 12;

#[cfg(test)]
mod tests {
    use super::block_list;

    #[test]
    fn block_lists_are_short_and_in_order() {
        assert_eq!(block_list(&[5, 5, 6]), "5 5 6");
        assert_eq!(block_list(&[2; 200_000]), "2×200000");
        assert_eq!(block_list(&[4, 4, 4, -3, 9, 9, 9, 9]), "4×3 -3 9×4");
        let many: Vec<i64> = (1..=20).collect();
        assert_eq!(
            block_list(&many),
            "1 2 3 4 5 6 7 8 9 10 11 12 … 8 more blocks"
        );
        assert_eq!(block_list(&[]), "");
    }
}
