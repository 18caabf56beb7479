//! The whole SDPLIB subset in `../shared/sdplib`, solved with default settings and checked
//! against the reference values of its README (parsed at test time). Infeasibility
//! certificates are verified from the raw data, independently of the solver.

// Checks are written `!(value <= limit)` on purpose: a NaN must fail them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod sdp_check;

use sdp_check::*;
use sdp_core::{sdpa, solve, Certificate, Settings, Status};
use std::collections::BTreeMap;
use std::time::Instant;

/// What the README table says a problem's answer is.
#[derive(Clone, Debug)]
enum Reference {
    /// An optimal objective, as printed (text kept for its number of digits).
    Optimal {
        value: f64,
        text: String,
    },
    PrimalInfeasible,
    DualInfeasible,
}

/// The README's markdown table: `| problem | m | n | optimal objective |`.
fn reference_table(readme: &str) -> BTreeMap<String, Reference> {
    let mut out = BTreeMap::new();
    for line in readme.lines() {
        let line = line.trim();
        if !line.starts_with('|') {
            continue;
        }
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        if cells.len() != 4 || cells[1].parse::<usize>().is_err() {
            continue; // header or separator row
        }
        let r = match cells[3] {
            "primal infeasible" => Reference::PrimalInfeasible,
            "dual infeasible" => Reference::DualInfeasible,
            t => Reference::Optimal {
                value: t
                    .parse()
                    .unwrap_or_else(|_| panic!("bad reference `{t}` in the README")),
                text: t.to_string(),
            },
        };
        out.insert(cells[0].to_string(), r);
    }
    out
}

/// Problems on which the solver does not reach `optimal` at the default tolerance 1e-8.
/// Everything else in SDPLIB does, the control, hinf and qap6 problems through the
/// extended-precision end game (`Settings::extended_precision`). These SDPLIB hinf
/// problems have optima without strict complementarity; the end game takes them to about
/// 1e-8 … 1e-7 (measured 2026-12-16 over the file and 30 renumberings of the variables:
/// worst DIMACS 0.59–0.92e-7 on hinf5, 1.04–1.39e-8 on hinf7) and stops there. hinf8 sits
/// on the line: its worst error, the gap (dominated by `yᵀR_p` with |y| ≈ 1e7), ends within
/// a few per cent of 1e-8 either side depending on the rounding (2026-12-16, the file and 40
/// renumberings: 41 of 41 `optimal` with the triple-double rerun in exact sums, 40 of 41
/// with its fixed formulas — the file itself at 1.03e-8; 100 of 101 with 100 renumberings —
/// and identical iterates up to the last few). So it is listed here, and must be `optimal` at 1e-7. For them the test demands the honest status
/// `reduced_accuracy` (never a wrong `optimal`), every DIMACS error below
/// [`SHORTFALL_DIMACS`], the objective by the README's rule, and — the criterion,
/// all six DIMACS errors ≤ 1e-7 with status `optimal` — a solve at tolerance 1e-7
/// ([`OPTIMAL_AT_1E7`]), here and for renumberings in [`sdplib_permuted_variables`]. If one
/// of them does reach `optimal` at 1e-8, every check applies and the test says so.
const SHORTFALL: &[&str] = &["hinf5", "hinf7", "hinf8"];

/// Largest DIMACS error accepted for a [`SHORTFALL`] problem at 1e-8: hinf5's worst error
/// spreads over 0.59–0.92e-7 with the order of summation (the file and 30 renumberings,
/// 2026-12-16; it was 1.0–2.0e-7 before the end game followed the infeasible central path),
/// so the bound leaves that spread room rather than pass by luck.
const SHORTFALL_DIMACS: f64 = 2e-7;

/// Problems of [`SHORTFALL`] that must be `optimal` when solved at tolerance 1e-7, as given
/// and with their variables renumbered ([`OPTIMAL_AT_1E7_PERMUTATIONS`]). hinf5 is on the list since the
/// end game keeps the fraction σ of the primal residual, takes one step length for both
/// sides and goes on in higher precision after a double-double stall (measured 2026-12-16: the
/// file and 200 renumberings, all 201 `optimal`; before, 30 of 201 and 1 of the file and
/// the six renumberings checked here).
const OPTIMAL_AT_1E7: &[&str] = &["hinf5", "hinf7", "hinf8"];

/// The renumberings (seeds of [`permutation`]) each [`OPTIMAL_AT_1E7`] problem is also
/// solved with at tolerance 1e-7.
const OPTIMAL_AT_1E7_PERMUTATIONS: std::ops::RangeInclusive<u64> = 1..=6;

/// One unit of the last printed digit of `text` (`5.69e+01` → 0.1, `23.0` → 0.1, `8` → 1).
fn last_digit_unit(text: &str) -> f64 {
    let (mantissa, exponent) = match text.find(['e', 'E']) {
        Some(k) => (&text[..k], text[k + 1..].parse::<i32>().expect("exponent")),
        None => (text, 0),
    };
    let decimals = mantissa.find('.').map_or(0, |k| mantissa.len() - k - 1) as i32;
    10f64.powi(exponent - decimals)
}

/// Objective tolerance: relative 1e-6 or one unit of the last digit, whichever is looser.
fn objective_tolerance(value: f64, text: &str) -> f64 {
    (1e-6 * value.abs()).max(last_digit_unit(text))
}

#[test]
fn reference_parsing() {
    assert_eq!(last_digit_unit("5.69e+01"), 10f64.powi(-1));
    assert_eq!(last_digit_unit("1.778463e+01"), 10f64.powi(-5));
    assert_eq!(last_digit_unit("-4.360e+02"), 10f64.powi(-1));
    assert_eq!(last_digit_unit("12"), 1.0);
    assert!((objective_tolerance(2.300000e+01, "2.300000e+01") - 2.3e-5).abs() < 1e-15);
}

/// Checks a primal infeasibility certificate Y from the raw data.
fn check_primal_certificate(p: &sdp_core::Problem, y: &sdp_core::BlockMatrix) -> Vec<String> {
    let mut bad = Vec::new();
    let t = inner(p, 0, y);
    if !(t > 0.0) {
        bad.push(format!("⟨F0,Y⟩ = {t:e} is not positive"));
        return bad;
    }
    for i in 1..=p.num_vars() {
        let v = inner(p, i, y).abs() / t;
        let limit = 1e-6 * fro_norm(p, i);
        if !(v <= limit) {
            bad.push(format!("|⟨F{i},Y⟩|/⟨F0,Y⟩ = {v:e} > {limit:e}"));
        }
    }
    for (k, l) in min_eigs_of(y).into_iter().enumerate() {
        if !(l / t >= -1e-6) {
            bad.push(format!(
                "block {}: λmin(Y)/⟨F0,Y⟩ = {:e} < -1e-6",
                k + 1,
                l / t
            ));
        }
    }
    bad
}

/// Checks a dual infeasibility certificate x from the raw data.
fn check_dual_certificate(p: &sdp_core::Problem, x: &[f64]) -> Vec<String> {
    let mut bad = Vec::new();
    if x.len() != p.num_vars() {
        bad.push(format!("x has length {}, m = {}", x.len(), p.num_vars()));
        return bad;
    }
    let cx = dot_c(p, x);
    if !(cx < 0.0) {
        bad.push(format!("cᵀx = {cx:e} is not negative"));
    }
    let scale: f64 = x
        .iter()
        .enumerate()
        .map(|(i, xi)| xi.abs() * fro_norm(p, i + 1))
        .sum();
    for (k, l) in min_eigs(&assemble(p, x, 0.0)).into_iter().enumerate() {
        if !(l >= -1e-6 * scale) {
            bad.push(format!(
                "block {}: λmin(Σ xᵢFᵢ) = {l:e} < -1e-6·{scale:e}",
                k + 1
            ));
        }
    }
    bad
}

#[test]
fn certificate_checks_reject_bogus_certificates() {
    // minimise x subject to diag(x, -x) - diag(1, 1) ⪰ 0: infeasible (x ≥ 1 and x ≤ -1).
    let mut b = sdp_core::ProblemBuilder::new(vec![sdp_core::Block::Diag(2)], 1);
    b.set_objective(0, 1.0).unwrap();
    b.add_entry(1, 0, 0, 0, 1.0).unwrap();
    b.add_entry(1, 0, 1, 1, -1.0).unwrap();
    b.add_entry(0, 0, 0, 0, 1.0).unwrap();
    b.add_entry(0, 0, 1, 1, 1.0).unwrap();
    let p = b.build().unwrap();
    let y = |d: Vec<f64>| sdp_core::BlockMatrix {
        blocks: vec![sdp_core::BlockValue::Diag(d)],
    };
    assert!(check_primal_certificate(&p, &y(vec![1.0, 1.0])).is_empty());
    assert!(!check_primal_certificate(&p, &y(vec![0.0, 0.0])).is_empty());
    assert!(!check_primal_certificate(&p, &y(vec![1.0, 0.5])).is_empty());
    assert!(!check_primal_certificate(&p, &y(vec![2.0, -0.5])).is_empty());
    // x = -1 gives Σ xᵢFᵢ = diag(-1, 1), not ⪰ 0; x = 0 has cᵀx = 0.
    assert!(!check_dual_certificate(&p, &[-1.0]).is_empty());
    assert!(!check_dual_certificate(&p, &[0.0]).is_empty());
}

/// DIMACS errors 1, 2, 4 and 5 recomputed here from the raw data and the returned `x`, `Y`
/// (dual) and `X` (primal slack), with this file's own inner products and faer eigenvalues:
/// `‖⟨Fᵢ,Y⟩ − cᵢ‖₂ / (1 + ‖c‖∞)`, `max(0, −λmin(Y))`, `max(0, −λmin(X))` and
/// `(cᵀx − ⟨F₀,Y⟩) / (1 + |cᵀx| + |⟨F₀,Y⟩|)`, each at most 1e-7. The messages of the ones
/// that fail.
fn independent_dimacs(p: &sdp_core::Problem, sol: &sdp_core::Solution) -> Vec<String> {
    let mut out = Vec::new();
    let c_inf = p.c().iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let r: f64 = (1..=p.num_vars())
        .map(|i| (inner(p, i, &sol.dual) - p.c()[i - 1]).powi(2))
        .sum::<f64>()
        .sqrt();
    let cx = dot_c(p, &sol.x);
    let f0y = inner(p, 0, &sol.dual);
    let lowest =
        |y: &sdp_core::BlockMatrix| min_eigs_of(y).into_iter().fold(f64::INFINITY, f64::min);
    let errs = [
        ("1 (dual equations)", r / (1.0 + c_inf)),
        ("2 (Y ⪰ 0)", (-lowest(&sol.dual)).max(0.0) / (1.0 + c_inf)),
        ("4 (X ⪰ 0)", (-lowest(&sol.primal_slack)).max(0.0)),
        ("5 (gap)", (cx - f0y) / (1.0 + cx.abs() + f0y.abs())),
    ];
    for (what, e) in errs {
        if !(e.abs() <= 1e-7) {
            out.push(format!("DIMACS error {what} = {e:e} > 1e-7"));
        }
    }
    out
}

#[test]
fn sdplib_all_problems() {
    let dir = shared_dir("sdplib");
    let readme = std::fs::read_to_string(dir.join("README.md")).expect("sdplib/README.md");
    let table = reference_table(&readme);
    assert!(table.len() >= 20, "README table not parsed: {table:?}");

    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("list sdplib")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.to_string_lossy().ends_with(".dat-s"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no .dat-s files in {}", dir.display());

    let mut failures: Vec<String> = Vec::new();
    let mut rows: Vec<String> = Vec::new();
    let mut seen = Vec::new();
    for path in &files {
        let name = path
            .file_name()
            .unwrap()
            .to_string_lossy()
            .trim_end_matches(".dat-s")
            .to_string();
        seen.push(name.clone());
        let Some(reference) = table.get(&name).cloned() else {
            failures.push(format!("{name}: no reference in the README table"));
            continue;
        };
        let problem = match sdpa::read_file(path) {
            Ok(p) => p,
            Err(e) => {
                failures.push(format!("{name}: {e}"));
                continue;
            }
        };
        let start = Instant::now();
        let result = solve(&problem, &Settings::default());
        let seconds = start.elapsed().as_secs_f64();
        let sol = match result {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("{name}: solver error: {e}"));
                rows.push(format!("{name:<10} {:<18} (solver error)", "-"));
                continue;
            }
        };
        let objective = dot_c(&problem, &sol.x);
        let max_dimacs = sol.info.dimacs.iter().fold(0.0f64, |a, d| a.max(d.abs()));
        let (ref_text, rel_err) = match &reference {
            Reference::Optimal { value, text } => (
                text.clone(),
                format!(
                    "{:.2e}",
                    (objective - value).abs() / value.abs().max(1e-300)
                ),
            ),
            Reference::PrimalInfeasible => ("primal infeasible".into(), "-".into()),
            Reference::DualInfeasible => ("dual infeasible".into(), "-".into()),
        };
        rows.push(format!(
            "{name:<10} {:<18} {objective:>16.9e} {ref_text:>18} {rel_err:>9} {max_dimacs:>9.1e} {:>5} {seconds:>8.2}",
            sol.status.name(),
            sol.info.iterations,
        ));
        match reference {
            Reference::Optimal { value, text } => {
                let shortfall = SHORTFALL.contains(&name.as_str());
                if shortfall && sol.status != Status::Optimal {
                    if sol.status != Status::ReducedAccuracy {
                        failures.push(format!(
                            "{name}: status {} (expected optimal or reduced_accuracy)",
                            sol.status
                        ));
                    }
                    if !(max_dimacs <= SHORTFALL_DIMACS) {
                        failures.push(format!(
                            "{name}: worst DIMACS error {max_dimacs:e} > {SHORTFALL_DIMACS:e}"
                        ));
                    }
                    let tol = objective_tolerance(value, &text);
                    if !((objective - value).abs() <= tol) {
                        failures.push(format!(
                            "{name}: objective {objective:.10e} vs reference {text} (|diff| {:e} > {tol:e})",
                            (objective - value).abs()
                        ));
                    }
                    if OPTIMAL_AT_1E7.contains(&name.as_str()) {
                        let loose = Settings::builder().tolerance(1e-7).build().unwrap();
                        match solve(&problem, &loose) {
                            Ok(s) if s.status == Status::Optimal => {
                                for (k, d) in s.info.dimacs.iter().enumerate() {
                                    if !(d.abs() <= 1e-7) {
                                        failures.push(format!(
                                            "{name} at 1e-7: DIMACS error {} = {d:e} > 1e-7",
                                            k + 1
                                        ));
                                    }
                                }
                                let at_1e7 = dot_c(&problem, &s.x);
                                if !((at_1e7 - value).abs() <= tol) {
                                    failures.push(format!(
                                        "{name} at 1e-7: objective {at_1e7:.10e} vs reference {text}"
                                    ));
                                }
                                failures.extend(independent_dimacs(&problem, &s).into_iter().map(
                                    |m| {
                                        format!("{name} at 1e-7: recomputed from the raw data: {m}")
                                    },
                                ));
                            }
                            Ok(s) => failures.push(format!(
                                "{name} at 1e-7: status {} (expected optimal)",
                                s.status
                            )),
                            Err(e) => failures.push(format!("{name} at 1e-7: {e}")),
                        }
                    }
                    continue;
                }
                if shortfall {
                    println!(
                        "{name}: listed as a shortfall but now optimal: remove it from SHORTFALL"
                    );
                }
                if sol.status != Status::Optimal {
                    failures.push(format!("{name}: status {} (expected optimal)", sol.status));
                }
                let tol = objective_tolerance(value, &text);
                if !((objective - value).abs() <= tol) {
                    failures.push(format!(
                        "{name}: objective {objective:.10e} vs reference {text} (|diff| {:e} > {tol:e})",
                        (objective - value).abs()
                    ));
                }
                for (k, d) in sol.info.dimacs.iter().enumerate() {
                    if !(d.abs() <= 1e-7) {
                        failures.push(format!("{name}: DIMACS error {} = {d:e} > 1e-7", k + 1));
                    }
                }
                failures.extend(
                    independent_dimacs(&problem, &sol)
                        .into_iter()
                        .map(|m| format!("{name}: recomputed from the raw data: {m}")),
                );
            }
            Reference::PrimalInfeasible => {
                if sol.status != Status::PrimalInfeasible {
                    failures.push(format!(
                        "{name}: status {} (expected primal_infeasible)",
                        sol.status
                    ));
                }
                match &sol.certificate {
                    Some(Certificate::PrimalInfeasible { y }) => failures.extend(
                        check_primal_certificate(&problem, y)
                            .into_iter()
                            .map(|m| format!("{name}: certificate: {m}")),
                    ),
                    other => failures.push(format!(
                        "{name}: expected a primal infeasibility certificate, got {other:?}"
                    )),
                }
            }
            Reference::DualInfeasible => {
                if sol.status != Status::DualInfeasible {
                    failures.push(format!(
                        "{name}: status {} (expected dual_infeasible)",
                        sol.status
                    ));
                }
                match &sol.certificate {
                    Some(Certificate::DualInfeasible { x }) => failures.extend(
                        check_dual_certificate(&problem, x)
                            .into_iter()
                            .map(|m| format!("{name}: certificate: {m}")),
                    ),
                    other => failures.push(format!(
                        "{name}: expected a dual infeasibility certificate, got {other:?}"
                    )),
                }
            }
        }
    }
    for name in table.keys() {
        if !seen.contains(name) {
            failures.push(format!("{name}: in the README table but no {name}.dat-s"));
        }
    }

    println!(
        "{:<10} {:<18} {:>16} {:>18} {:>9} {:>9} {:>5} {:>8}",
        "problem", "status", "objective", "reference", "rel err", "dimacs", "iter", "seconds"
    );
    for r in &rows {
        println!("{r}");
    }
    assert!(
        failures.is_empty(),
        "{} SDPLIB failure(s):\n{}\n\n{:<10} {:<18} {:>16} {:>18} {:>9} {:>9} {:>5} {:>8}\n{}",
        failures.len(),
        failures.join("\n"),
        "problem",
        "status",
        "objective",
        "reference",
        "rel err",
        "dimacs",
        "iter",
        "seconds",
        rows.join("\n")
    );
}

/// `problem` with its variables renumbered by `perm` (`x_k` becomes `x_{perm[k]}`): the same
/// SDP, summed in another order.
fn permuted(problem: &sdp_core::Problem, perm: &[usize]) -> sdp_core::Problem {
    let m = problem.num_vars();
    let mut b = sdp_core::ProblemBuilder::new(problem.blocks().to_vec(), m);
    for (k, &c) in problem.c().iter().enumerate() {
        b.set_objective(perm[k], c).expect("valid index");
    }
    for e in problem.entries(0) {
        b.add_entry(0, e.block, e.row, e.col, e.value)
            .expect("valid entry");
    }
    for (k, &to) in perm.iter().enumerate() {
        for e in problem.entries(k + 1) {
            b.add_entry(to + 1, e.block, e.row, e.col, e.value)
                .expect("valid entry");
        }
    }
    b.build().expect("same data")
}

/// A reproducible permutation of `0..m` (Fisher–Yates on a 64-bit LCG).
fn permutation(m: usize, seed: u64) -> Vec<usize> {
    let mut p: Vec<usize> = (0..m).collect();
    let mut s = seed;
    for i in (1..m).rev() {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        p.swap(i, ((s >> 33) as usize) % (i + 1));
    }
    p
}

/// The answers do not hang on the order the data is summed in: every feasible problem with
/// its variables renumbered (two permutations) still ends `optimal` — or, for a
/// [`SHORTFALL`] problem, `optimal` or `reduced_accuracy` within [`SHORTFALL_DIMACS`] — with
/// the objective (mapped back) by the README's rule; and each [`OPTIMAL_AT_1E7`] problem,
/// renumbered six ways and solved at 1e-7, ends `optimal` with all six DIMACS errors ≤ 1e-7. Iteration counts do change (gpp100:
/// 13–32), which is why the speed figures are medians.
#[test]
fn sdplib_permuted_variables() {
    let dir = shared_dir("sdplib");
    let readme = std::fs::read_to_string(dir.join("README.md")).expect("sdplib/README.md");
    let table = reference_table(&readme);
    let mut failures = Vec::new();
    let mut checked = 0;
    for (name, reference) in &table {
        let Reference::Optimal { value, text } = reference else {
            continue;
        };
        let path = dir.join(format!("{name}.dat-s"));
        let problem = sdpa::read_file(&path).expect("readable");
        for seed in [1u64, 2] {
            let perm = permutation(problem.num_vars(), seed);
            let q = permuted(&problem, &perm);
            let sol = solve(&q, &Settings::default()).expect("solves");
            checked += 1;
            let x: Vec<f64> = perm.iter().map(|&j| sol.x[j]).collect();
            let objective = dot_c(&problem, &x);
            let worst = sol.info.dimacs.iter().fold(0.0f64, |a, d| a.max(d.abs()));
            let ok_status = sol.status == Status::Optimal
                || (SHORTFALL.contains(&name.as_str())
                    && sol.status == Status::ReducedAccuracy
                    && worst <= SHORTFALL_DIMACS);
            if !ok_status {
                failures.push(format!(
                    "{name}, permutation {seed}: status {} with worst DIMACS {worst:e}",
                    sol.status
                ));
            }
            let tol = objective_tolerance(*value, text);
            if !((objective - value).abs() <= tol) {
                failures.push(format!(
                    "{name}, permutation {seed}: objective {objective:.10e} vs {text}"
                ));
            }
        }
        // The criterion for the shortfall problems, under renumbering too.
        if OPTIMAL_AT_1E7.contains(&name.as_str()) {
            let loose = Settings::builder().tolerance(1e-7).build().unwrap();
            for seed in OPTIMAL_AT_1E7_PERMUTATIONS {
                let perm = permutation(problem.num_vars(), seed);
                let sol = solve(&permuted(&problem, &perm), &loose).expect("solves");
                checked += 1;
                if sol.status != Status::Optimal {
                    failures.push(format!(
                        "{name} at 1e-7, permutation {seed}: status {} (expected optimal)",
                        sol.status
                    ));
                }
                for (k, d) in sol.info.dimacs.iter().enumerate() {
                    if !(d.abs() <= 1e-7) {
                        failures.push(format!(
                            "{name} at 1e-7, permutation {seed}: DIMACS error {} = {d:e} > 1e-7",
                            k + 1
                        ));
                    }
                }
                let x: Vec<f64> = perm.iter().map(|&j| sol.x[j]).collect();
                let objective = dot_c(&problem, &x);
                let tol = objective_tolerance(*value, text);
                if !((objective - value).abs() <= tol) {
                    failures.push(format!(
                        "{name} at 1e-7, permutation {seed}: objective {objective:.10e} vs {text}"
                    ));
                }
            }
        }
    }
    assert!(checked >= 40, "only {checked} solves");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Double precision alone (`Settings::extended_precision(false)`, as for any problem
/// beyond the end game's budget) cannot reach 1e-8 on the hinf problems and qap6: there the
/// solve must see that it is stuck and stop with an honest status, well before the
/// iteration limit (it ran all 100 iterations, `max_iterations`, before the no-progress
/// test), and return its best iterate, whose reported relative gap and primal
/// infeasibility (DIMACS 5 and 1) are recomputed here from the data.
#[test]
fn double_precision_alone_stops_when_stuck() {
    let dir = shared_dir("sdplib");
    let settings = Settings::builder()
        .extended_precision(false)
        .build()
        .unwrap();
    for name in ["hinf1", "hinf3", "hinf5", "hinf8", "qap6"] {
        let p = sdpa::read_file(&dir.join(format!("{name}.dat-s"))).expect("reads");
        let sol = solve(&p, &settings).expect("solves");
        let what = format!(
            "{name}: {} after {} iterations, DIMACS {:?}",
            sol.status, sol.info.iterations, sol.info.dimacs
        );
        assert!(
            matches!(sol.status, Status::NumericalError | Status::ReducedAccuracy),
            "{what}"
        );
        assert!(sol.info.iterations <= 60, "{what}");
        let worst = sol.info.dimacs.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(worst > 1e-8 && worst <= 1e-4, "{what}");
        // The reported measures are those of the returned point.
        let c_inf = p.c().iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let r: f64 = (1..=p.num_vars())
            .map(|i| (inner(&p, i, &sol.dual) - p.c()[i - 1]).powi(2))
            .sum::<f64>()
            .sqrt();
        let (cx, f0y) = (dot_c(&p, &sol.x), inner(&p, 0, &sol.dual));
        let gap = (cx - f0y) / (1.0 + cx.abs() + f0y.abs());
        assert!(
            (gap - sol.info.dimacs[4]).abs() <= 1e-3 * gap.abs() + 1e-12,
            "{what}: gap {gap:e}"
        );
        let e1 = r / (1.0 + c_inf);
        assert!(
            (e1 - sol.info.dimacs[0]).abs() <= 1e-3 * e1 + 1e-12,
            "{what}: DIMACS 1 {e1:e}"
        );
    }
}
