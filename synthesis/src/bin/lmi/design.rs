//! `lmi design FILE.toml [--json]`: Algorithm 1 for a user's second-order system described in a
//! TOML design file (`synthesis::design`; example: `examples/mip.toml`). Prints `K`, `L`, the
//! cost bounds `tr Γ` of Theorems 1 and 2 and the robust-stability verdict; with `--json` the
//! last line of stdout is one JSON object.
//!
//! Exit codes: 0 on success, 2 for an unreadable or invalid file, 3 when the design fails.

use std::path::PathBuf;

use clap::Args;
use synthesis::design::DesignFile;
use synthesis::theorem1::LmiOptions;

/// Options of `lmi design`.
#[derive(Debug, Clone, Args)]
pub struct DesignArgs {
    /// The design file (TOML).
    pub file: PathBuf,
    /// Print the result as one JSON object on the last line of stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs the design; returns the exit code.
pub fn run(args: &DesignArgs) -> i32 {
    let shown = args.file.display();
    let src = match std::fs::read_to_string(&args.file) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("lmi design: cannot read {shown}: {e}");
            return 2;
        }
    };
    let file = match DesignFile::parse(&src) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("lmi design: {shown}: {e}");
            return 2;
        }
    };
    match file.design(&LmiOptions::default()) {
        Ok(res) => {
            println!("design {shown}");
            print!("{}", res.to_text());
            if args.json {
                println!("{}", res.to_json());
            }
            0
        }
        Err(e) => {
            eprintln!("lmi design: {shown}: {e}");
            3
        }
    }
}
