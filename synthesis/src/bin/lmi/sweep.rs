//! `lmi sweep [--out DIR] [--seconds S] [--seed N]`: Algorithm 1 and the nonlinear MIP
//! simulation over a grid of `R` and observer-weight scales (`synthesis::sweep`), in parallel
//! with a progress bar; writes `DIR/sweep.csv` and `DIR/sweep.png` and prints the best point
//! (smallest `E{θ²}` among the robustly stable points with `E{u²}` no larger than at the
//! article's design `R = 1, v = w = 1`) against that design, same seed and noise.

use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use synthesis::sweep::{run_sweep, write_outputs, SweepConfig, SweepRow};

/// Options of `lmi sweep`.
#[derive(Debug, Clone, Args)]
pub struct SweepArgs {
    /// Output directory for sweep.csv and sweep.png.
    #[arg(long, value_name = "DIR", default_value = "sweep-out")]
    pub out: PathBuf,
    /// Simulated time per grid point, s.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 30.0,
        allow_negative_numbers = true
    )]
    pub seconds: f64,
    /// Seed of the noise (the same for every point).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

fn describe(r: &SweepRow) -> String {
    format!(
        "R = {}, v = {}, w = {}: E{{θ²}} = {:.4e}, E{{θ̇²}} = {:.4e}, E{{φ̇²}} = {:.4e}, E{{u²}} = {:.4e}, trΓ1 = {:.4e}, trΓ2 = {:.4e}, stable = {}, sat = {:.2}%",
        r.r,
        r.v_scale,
        r.w_scale,
        r.e_theta2,
        r.e_thetadot2,
        r.e_phidot2,
        r.e_u2,
        r.tr_gamma1,
        r.tr_gamma2,
        r.stable_grid,
        100.0 * r.saturation_fraction
    )
}

/// Runs the sweep; returns the exit code (0 on success, 2 for invalid options, 3 on failure).
pub fn run(args: &SweepArgs) -> i32 {
    if !(args.seconds.is_finite() && args.seconds > 1.0) {
        eprintln!(
            "lmi sweep: --seconds {} is not a finite number above the 1 s burn-in",
            args.seconds
        );
        return 2;
    }
    let cfg = SweepConfig::default_grid(args.seconds, args.seed);
    let n = cfg.points().len();
    let bar = ProgressBar::new(n as u64);
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} points, {elapsed}") {
        bar.set_style(style);
    }
    let started = std::time::Instant::now();
    let result = match run_sweep(&cfg, &|| bar.inc(1)) {
        Ok(r) => r,
        Err(e) => {
            bar.abandon();
            eprintln!("lmi sweep: {e}");
            return 3;
        }
    };
    bar.finish_and_clear();
    println!(
        "Sweep: {n} points (R × v × w = {} × {} × {}), {} s simulated each, seed {}, {:.1} s on {} threads",
        cfg.r_values.len(),
        cfg.v_scales.len(),
        cfg.w_scales.len(),
        args.seconds,
        args.seed,
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    for r in result.rows.iter().filter(|r| r.error.is_some()) {
        println!(
            "  failed: R = {}, v = {}, w = {}: {}",
            r.r,
            r.v_scale,
            r.w_scale,
            r.error.as_deref().unwrap_or("")
        );
    }
    let stable = result.rows.iter().filter(|r| r.stable_grid).count();
    println!("  robustly stable (vertices + grids): {stable}/{n}");
    let files = match write_outputs(&args.out, &result) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("lmi sweep: {e}");
            return 3;
        }
    };
    println!(
        "  wrote {} and {}",
        files.csv.display(),
        files.png.display()
    );
    println!("Criterion: smallest E{{θ²}} among robustly stable points with E{{u²}} ≤ E{{u²}} of the article's design.");
    let reference = &result.reference;
    println!("  article design: {}", describe(reference));
    match result.best().and_then(|b| result.rows.get(b)) {
        Some(best) => {
            println!("  best point:     {}", describe(best));
            let gain = 100.0 * (1.0 - best.e_theta2 / reference.e_theta2);
            let du = 100.0 * (best.e_u2 / reference.e_u2 - 1.0);
            if best.e_theta2 < reference.e_theta2 {
                println!(
                    "  → the search improves the design: E{{θ²}} {gain:.1}% lower with E{{u²}} {du:+.1}%."
                );
            } else {
                println!(
                    "  → the search does not improve on the article's design under this criterion."
                );
            }
        }
        None => println!(
            "  best point: none qualifies (the article's design failed or is not robustly stable)"
        ),
    }
    0
}
