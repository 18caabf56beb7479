//! Many small problems: `N` Theorem 1 solves of the MIP robot (full 4-state descriptor model,
//! 4 vertices, `Q = I`) for `N` input weights `R` spread log-uniformly over `[0.1, 10]`,
//! on `T` threads. Each thread lowers one [`Theorem1`] model once and re-solves it with
//! [`Theorem1::set_r`] (the solver itself runs sequentially, `threads(1)`). Each re-solve
//! starts from the previous one's kept iterate ([`lmi_dsl::Model::set_warm_start`]) unless
//! the third argument is `cold`.
//!
//! ```text
//! cargo run --release -p synthesis --example theorem1_resolve -- [N] [T] [warm|cold]
//! ```
//! (defaults `N = 1000`, `T = 2`, `warm`). Prints the wall time of all solves (model building
//! included), the mean per solve, the statuses and the range of `tr Γ`.
use faer::Mat;
use synthesis::mip;
use synthesis::theorem1::{LmiOptions, Theorem1};

/// What one solve reports.
struct Outcome {
    trace_gamma: f64,
    status: sdp_core::Status,
    iterations: usize,
    /// Of `iterations`, those in the double-double end game.
    extended: usize,
    /// Whether the answer came from the warm start (not a cold re-solve).
    warm: bool,
}

/// One thread's outcomes and its wall time in seconds.
type Chain = (Vec<Outcome>, f64);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(1000);
    let threads: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(2);
    let warm = args.next().as_deref() != Some("cold");
    let poly = mip::polytope_full()?;
    let q = Mat::<f64>::identity(poly.nominal().n(), poly.nominal().n());
    let rs: Vec<f64> = (0..n)
        .map(|k| 10f64.powf(-1.0 + 2.0 * k as f64 / (n.max(2) - 1) as f64))
        .collect();
    let options = LmiOptions {
        settings: Some(sdp_core::Settings::builder().threads(1).build()?),
        ..LmiOptions::default()
    };
    let start = std::time::Instant::now();
    let chunk = n.div_ceil(threads.max(1)).max(1);
    let results: Vec<Result<Chain, String>> = std::thread::scope(|s| {
        let handles: Vec<_> = rs
            .chunks(chunk)
            .map(|part| {
                let (poly, q, options) = (&poly, &q, &options);
                s.spawn(move || -> Result<Chain, String> {
                    let started = std::time::Instant::now();
                    let mut t1 = Theorem1::new(
                        poly.vertices(),
                        q.as_ref(),
                        Mat::<f64>::identity(1, 1).as_ref(),
                        options,
                    )
                    .map_err(|e| e.to_string())?;
                    t1.model_mut().set_warm_start(warm);
                    let mut out = Vec::with_capacity(part.len());
                    for &r in part {
                        t1.set_r(faer::mat![[r]].as_ref())
                            .map_err(|e| e.to_string())?;
                        let sol = t1.solve().map_err(|e| format!("R = {r}: {e}"))?;
                        out.push(Outcome {
                            trace_gamma: sol.trace_gamma,
                            status: sol.status,
                            iterations: sol.lmi.sdp.info.iterations,
                            extended: sol.lmi.sdp.info.extended_iterations,
                            warm: sol.lmi.sdp.info.warm_started,
                        });
                        if sol.status != sdp_core::Status::Optimal {
                            let worst = sol.lmi.sdp.info.dimacs.iter().fold(0.0f64, |a, d| a.max(d.abs()));
                            eprintln!(
                                "R = {r:.6}: {} after {} iterations, worst DIMACS error {worst:.1e} {:?}",
                                sol.status, sol.lmi.sdp.info.iterations, sol.lmi.sdp.info.dimacs
                            );
                        }
                    }
                    if t1.model_mut().lowerings() != 1 {
                        return Err(format!("lowered {} times", t1.model_mut().lowerings()));
                    }
                    Ok((out, started.elapsed().as_secs_f64()))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("worker panicked"))
            .collect()
    });
    let wall = start.elapsed().as_secs_f64();
    let mut all = Vec::new();
    let mut per_thread = Vec::new();
    for r in results {
        let (out, seconds) = r?;
        per_thread.push(format!("{} solves in {seconds:.3} s", out.len()));
        all.extend(out);
    }
    let optimal = all
        .iter()
        .filter(|s| s.status == sdp_core::Status::Optimal)
        .count();
    let iters: usize = all.iter().map(|s| s.iterations).sum();
    let (lo, hi) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
            (a.min(s.trace_gamma), b.max(s.trace_gamma))
        });
    println!(
        "{n} Theorem 1 solves ({}) on {threads} threads: {wall:.3} s wall, {:.3} ms per solve \
         ({:.3} ms per solve per thread); {optimal} optimal, {} other; {:.1} iterations on \
         average; tr Γ from {lo:.6} (R = 0.1) to {hi:.6} (R = 10)",
        if warm { "warm-started" } else { "cold" },
        1e3 * wall / n as f64,
        1e3 * wall * threads as f64 / n as f64,
        all.len() - optimal,
        iters as f64 / all.len() as f64,
    );
    let end_game = all.iter().filter(|s| s.extended > 0).count();
    let cold = all.iter().filter(|s| !s.warm).count();
    let extended: usize = all.iter().map(|s| s.extended).sum();
    println!(
        "per thread: {}; {end_game} solves used the double-double end game ({extended} \
         iterations); {cold} answers from a cold start",
        per_thread.join(", ")
    );
    Ok(())
}
