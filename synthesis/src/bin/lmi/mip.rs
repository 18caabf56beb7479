//! `lmi mip [--json]`: the main job — the article's Tables 2–5 and the Kalman gain (26) for
//! the MIP robot, each number beside the published one with its deviation, `tr Γ`, solve
//! times and the robust-stability verdict. `lmi` without a subcommand runs it too.
//!
//! With `--json` the last line of stdout is one JSON object
//! `{"table2": [...], "table3": [...], "table4": [...], "table5": [...], "lqe": {...}}`.

use clap::Args;
use synthesis::report::mip_report;
use synthesis::theorem1::LmiOptions;

/// Options of `lmi mip`.
#[derive(Debug, Clone, Default, Args)]
pub struct MipArgs {
    /// Print the tables as one JSON object on the last line of stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs the MIP main job; returns the exit code (0 on success, 3 when a design fails).
pub fn run(args: &MipArgs) -> i32 {
    match mip_report(&LmiOptions::default()) {
        Ok(rep) => {
            print!("{}", rep.to_text());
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
