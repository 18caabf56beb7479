//! `lmi design FILE.toml [--json] [--time-limit S]`: Algorithm 1 for a user's second-order system described in a
//! TOML design file (`synthesis::design`; example: `examples/mip.toml`). Prints `K`, `L`, the
//! cost bounds `tr Γ` of Theorems 1 and 2 and the robust-stability verdict; with `--json` the
//! last line of stdout is one JSON object.
//!
//! Exit codes: 0 on success, 2 for an unreadable or invalid file, 3 when the design fails.

use std::path::PathBuf;

use clap::Args;
use sdp_core::sdpa::SdpaError;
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
    /// Wall-clock limit in seconds for the design (default: none): the building and
    /// lowering of the LMIs stop at it, each SDP solve of Theorems 1 and 2 gets the time
    /// left, and a design that reaches it ends with exit code 3 (status time_limit).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub time_limit: Option<f64>,
}

/// The most a design file may hold: they are a few hundred bytes, and a device such as
/// `/dev/zero` given by mistake must not be read until memory runs out.
pub const MAX_DESIGN_BYTES: u64 = 1 << 20;

/// Runs the design; returns the exit code.
pub fn run(args: &DesignArgs) -> i32 {
    let start = std::time::Instant::now();
    let shown = args.file.display();
    let src = match sdp_core::sdpa::read_text_within(&args.file, MAX_DESIGN_BYTES) {
        Ok(s) => s,
        // These name the path themselves.
        Err(e @ (SdpaError::Io { .. } | SdpaError::TooLong { .. })) => {
            eprintln!("lmi design: {e}");
            return 2;
        }
        Err(e) => {
            eprintln!("lmi design: {shown}: {e}");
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
    let mut options = LmiOptions::default();
    if let Some(t) = args.time_limit {
        // (Validated as a solver limit: positive, not NaN; `inf` is no limit.)
        if let Err(e) = sdp_core::Settings::builder().time_limit(t).build() {
            eprintln!("lmi design: {e}");
            return 2;
        }
        // The whole design, reading included: Theorem 2 gets what Theorem 1 left. (Before
        // 2026-12-21 each solve had the whole limit, and a design with a 100-column `F`
        // ended 3.8–7.4 s after any limit.)
        options.deadline = std::time::Duration::try_from_secs_f64(t)
            .ok()
            .and_then(|d| start.checked_add(d));
    }
    match file.design(&options) {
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
