//! Solves one SDPA file and prints the log and a summary:
//! `cargo run --release -p sdp-core --example solve_file -- FILE.dat-s`
//! (set `NOSCALE=1` to switch the automatic scaling off, `NOEXT=1` the double-double end
//! game, for comparison).
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: solve_file FILE.dat-s")?;
    let problem = sdp_core::sdpa::read_file(std::path::Path::new(&path))?;
    let settings = sdp_core::Settings::builder()
        .verbosity(sdp_core::Verbosity::Iterations)
        .scaling(std::env::var("NOSCALE").is_err())
        .extended_precision(std::env::var("NOEXT").is_err())
        .build()?;
    // `REPEAT=k` solves k times (for profiling small problems) and reports the last.
    let repeat: usize = std::env::var("REPEAT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let quiet = sdp_core::Settings {
        verbosity: sdp_core::Verbosity::Quiet,
        ..settings.clone()
    };
    let start = std::time::Instant::now();
    for _ in 1..repeat {
        sdp_core::solve(&problem, &quiet)?;
    }
    let sol = sdp_core::solve(&problem, &settings)?;
    if repeat > 1 {
        println!(
            "{repeat} solves: {:.3} ms each",
            start.elapsed().as_secs_f64() * 1e3 / repeat as f64
        );
    }
    println!(
        "{} {} obj {:.10e} dual {:.10e} iters {} fallbacks {} time {:.3}s dimacs {:.1e}",
        path,
        sol.status,
        sol.primal_objective,
        sol.dual_objective,
        sol.info.iterations,
        sol.info.schur_fallbacks,
        sol.info.solve_seconds,
        sol.info.dimacs.iter().map(|v| v.abs()).fold(0.0, f64::max)
    );
    Ok(())
}
