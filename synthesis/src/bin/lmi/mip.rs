//! `lmi mip [--json]`: the main job — the article's Tables 2–5 and the Kalman gain (26) for
//! the MIP robot, each number beside the published one with its deviation, `tr Γ`, solve
//! times and the robust-stability verdict. `lmi` without a subcommand runs it too.
//!
//! With `--json` the last line of stdout is one JSON object
//! `{"table2": [...], "table3": [...], "table4": [...], "table5": [...], "lqe": {...}}`.
//!
//! With `--plots DIR` it also simulates the Algorithm 1 controllers (R = 1, 2, 5) on the
//! nonlinear robot and writes the article's Figures 2–4 (θ, φ, V) into DIR as PNG and SVG
//! (`synthesis::plots`), printing the files and the runs' second moments.

use std::path::PathBuf;

use clap::Args;
use synthesis::report::mip_report;
use synthesis::theorem1::LmiOptions;

/// Options of `lmi mip`.
#[derive(Debug, Clone, Default, Args)]
pub struct MipArgs {
    /// Print the tables as one JSON object on the last line of stdout.
    #[arg(long)]
    pub json: bool,
    /// Also simulate the Algorithm 1 controllers and write Figures 2–4 (PNG and SVG) here.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
}

/// Runs the MIP main job; returns the exit code (0 on success, 3 when a design fails).
pub fn run(args: &MipArgs) -> i32 {
    match mip_report(&LmiOptions::default()) {
        Ok(rep) => {
            print!("{}", rep.to_text());
            if let Some(dir) = &args.plots {
                if let Err(e) = write_plots(dir) {
                    eprintln!("lmi mip --plots: {e}");
                    return 3;
                }
            }
            if args.json {
                println!("{}", rep.to_json());
            }
            0
        }
        Err(e) => {
            eprintln!("lmi mip: {e}");
            3
        }
    }
}

/// Writes Figures 2–4 into `dir` and prints the files and each run's `E{·}`.
fn write_plots(dir: &std::path::Path) -> Result<(), synthesis::plots::PlotError> {
    let (set, runs) = synthesis::plots::article_figures(dir, &LmiOptions::default(), 1)?;
    println!("\nFigures 2–4 (Algorithm 1, nonlinear MIP, noise, 10 s at 100 Hz):");
    for f in &set.files {
        println!("  {}", f.display());
    }
    if !set.labelled {
        println!("  (no TrueType font found: drawn without text; set LMI_PLOT_FONT)");
    }
    for run in &runs {
        if let Some(m) = run.result.moments.mip_order() {
            println!(
                "  R = {}: E{{θ²}} = {:.4e}, E{{θ̇²}} = {:.4e}, E{{φ²}} = {:.4e}, E{{φ̇²}} = {:.4e}; E{{u²}} = {:.4e}",
                run.r, m[0], m[1], m[2], m[3], m[4]
            );
        }
    }
    Ok(())
}
