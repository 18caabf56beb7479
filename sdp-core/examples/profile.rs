//! Per-phase profile of one solve per problem class, with the flop rate of Schur assembly
//! plus Cholesky against faer's matrix product on this machine, measured in the same run:
//!
//! ```text
//! cargo run --release -p sdp-core --example profile -- [DIR] [PROBLEM ...]
//! ```
//!
//! `DIR` defaults to the shared SDPLIB folder (`../shared/sdplib` from the workspace root);
//! the default problems are one per class: control3, hinf1, truss2, theta1, qap5, mcp100.
//! Each problem is solved `REPEAT` times (default 3, env) and the fastest solve is reported.
//! The reference rate is the best of 5 products of two 1000×1000 matrices with
//! `Par::rayon(2)` (2n³ flops each). Prints a markdown table.
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/sdplib"));
    let mut names: Vec<String> = args.collect();
    if names.is_empty() {
        names = ["control3", "hinf1", "truss2", "theta1", "qap5", "mcp100"]
            .map(String::from)
            .to_vec();
    }
    let repeat: usize = std::env::var("REPEAT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    // Reference: faer dgemm flop rate on both cores.
    let n = 1000;
    let a = Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 13) as f64 - 6.0);
    let b = Mat::<f64>::from_fn(n, n, |i, j| ((i * 5 + j * 11) % 17) as f64 - 8.0);
    let mut c = Mat::<f64>::zeros(n, n);
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        matmul(
            c.as_mut(),
            Accum::Replace,
            a.as_ref(),
            b.as_ref(),
            1.0,
            Par::rayon(2),
        );
        best = best.min(t.elapsed().as_secs_f64());
    }
    let gemm_rate = 2.0 * (n as f64).powi(3) / best;
    println!(
        "faer matmul 1000×1000, Par::rayon(2): {:.2} Gflop/s (best of 5)\n",
        gemm_rate / 1e9
    );
    println!(
        "| problem | m | iterations | solve (ms) | Schur assembly | Schur Cholesky | step lengths | other (set-up) | Schur Gflop/s | ratio to matmul |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let settings = sdp_core::Settings::default();
    for name in &names {
        let path = if name.ends_with(".dat-s") {
            PathBuf::from(name)
        } else {
            dir.join(format!("{name}.dat-s"))
        };
        let problem = match sdp_core::sdpa::read_file(&path) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("{}: {e}", path.display());
                continue;
            }
        };
        let mut best: Option<sdp_core::Solution> = None;
        for _ in 0..repeat.max(1) {
            let sol = sdp_core::solve(&problem, &settings)?;
            if best
                .as_ref()
                .is_none_or(|b| sol.info.solve_seconds < b.info.solve_seconds)
            {
                best = Some(sol);
            }
        }
        let sol = best.expect("at least one solve");
        let p = &sol.info.phases;
        let t = sol.info.solve_seconds;
        let pct = |v: f64| 100.0 * v / t;
        let rate = p.schur_flops / (p.schur_assembly_seconds + p.schur_cholesky_seconds);
        println!(
            "| {name} | {} | {} | {:.2} | {:.1} % | {:.1} % | {:.1} % | {:.1} % ({:.1} %) | {:.2} | {:.3} |",
            problem.num_vars(),
            sol.info.iterations,
            1e3 * t,
            pct(p.schur_assembly_seconds),
            pct(p.schur_cholesky_seconds),
            pct(p.step_length_seconds),
            pct(p.other_seconds),
            pct(p.setup_seconds),
            rate / 1e9,
            rate / gemm_rate
        );
    }
    Ok(())
}
