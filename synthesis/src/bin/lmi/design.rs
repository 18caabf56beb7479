//! `lmi design FILE.toml [--json] [--time-limit S]`: Algorithm 1 for a user's second-order system described in a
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
    /// Wall-clock limit in seconds for each SDP solve of Theorems 1 and 2 (default: none);
    /// a solve that reaches it ends the design with exit code 3.
    #[arg(long, value_name = "S")]
    pub time_limit: Option<f64>,
}

/// The most a design file may hold: they are a few hundred bytes, and a device such as
/// `/dev/zero` given by mistake must not be read until memory runs out.
pub const MAX_DESIGN_BYTES: u64 = 1 << 20;

/// The text of a design file of at most [`MAX_DESIGN_BYTES`] bytes.
fn read_design_text(path: &std::path::Path) -> Result<String, String> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut bytes = Vec::new();
    file.take(MAX_DESIGN_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > MAX_DESIGN_BYTES {
        return Err(format!(
            "longer than {MAX_DESIGN_BYTES} bytes; a design file is a short TOML text"
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        let line = 1 + e.as_bytes()[..e.utf8_error().valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        format!("line {line}: not text (invalid UTF-8); a design file is TOML")
    })
}

/// Runs the design; returns the exit code.
pub fn run(args: &DesignArgs) -> i32 {
    let shown = args.file.display();
    let src = match read_design_text(&args.file) {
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
    let mut options = LmiOptions::default();
    if let Some(t) = args.time_limit {
        match sdp_core::Settings::builder().time_limit(t).build() {
            Ok(settings) => options.settings = Some(settings),
            Err(e) => {
                eprintln!("lmi design: {e}");
                return 2;
            }
        }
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
