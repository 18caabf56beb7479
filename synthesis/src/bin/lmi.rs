//! The `lmi` command.
//!
//! * `lmi` with no subcommand runs the main job, `lmi mip` (the article's Tables 2–5 and
//!   Kalman gain for the MIP robot; `lmi mip --json` ends with one JSON object;
//!   `lmi mip --plots DIR` also writes the simulated Figures 2–4);
//! * `lmi solve FILE.dat-s [--json] [--tol T] [--max-iter N] [--time-limit S] [--threads N]
//!   [--quiet]` solves an SDPA sparse file.
//!
//! Exit codes: `Status::exit_code()` of the solve (0 for optimal), 2 for an unreadable or
//! invalid input file or invalid options, 3 when the solver itself fails.
//!
//! Each subcommand lives in its own module under `src/bin/lmi/`; `main` only dispatches.

#[path = "lmi/demo.rs"]
#[allow(dead_code)] // superseded as the default by `mip`; kept for its owner
mod demo;
#[path = "lmi/design.rs"]
mod design;
#[path = "lmi/heap.rs"]
mod heap;

/// See [`heap::Heap`].
#[global_allocator]
static HEAP: heap::Heap = heap::Heap;
#[path = "lmi/mip.rs"]
mod mip;
#[path = "lmi/report.rs"]
mod report;
#[path = "lmi/solve.rs"]
mod solve;
#[path = "lmi/sweep.rs"]
mod sweep;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Command line of `lmi`.
#[derive(Debug, Parser)]
#[command(
    name = "lmi",
    version,
    about = "Semidefinite programming and LMI-based controller synthesis",
    long_about = "Semidefinite programming and LMI-based controller synthesis.\n\n\
                  Without a subcommand, runs the main job (`lmi mip`)."
)]
struct Cli {
    /// What to do; omit it to run the main job.
    #[command(subcommand)]
    command: Option<Command>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
enum Command {
    /// Solve an SDP given as an SDPA sparse file (.dat-s).
    Solve(solve::SolveArgs),
    /// The MIP robot main job: Tables 2–5 and the Kalman gain of the article (the default).
    Mip(mip::MipArgs),
    /// Algorithm 1 for a second-order system described in a TOML design file.
    Design(design::DesignArgs),
    /// Sweep R and the observer weights (Algorithm 1 + simulation); CSV, PNG, best point.
    Sweep(sweep::SweepArgs),
}

/// A closed standard output (`lmi solve FILE | head -3`) ends the process quietly, as it
/// does a C program's: Rust ignores `SIGPIPE`, so the next `println!` would panic with
/// "failed printing to stdout: Broken pipe" and a backtrace. The default action is
/// restored instead; the shell then sees the usual status 141.
fn die_quietly_on_closed_output() {
    #[cfg(unix)]
    {
        extern "C" {
            fn signal(signum: i32, handler: usize) -> usize;
        }
        const SIGPIPE: i32 = 13;
        const SIG_DFL: usize = 0;
        // SAFETY: resets one signal's disposition to the default before any other thread
        // exists; no handler code is installed.
        unsafe {
            signal(SIGPIPE, SIG_DFL);
        }
    }
}

fn main() -> ExitCode {
    die_quietly_on_closed_output();
    heap::keep_freed_memory();
    let cli = Cli::parse();
    let code = match cli.command {
        None => mip::run(&mip::MipArgs::default()),
        Some(Command::Mip(args)) => mip::run(&args),
        Some(Command::Design(args)) => design::run(&args),
        Some(Command::Solve(args)) => solve::run(&args),
        Some(Command::Sweep(args)) => sweep::run(&args),
    };
    ExitCode::from(u8::try_from(code).unwrap_or(1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn command_line_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn parses_solve_options() {
        let cli = Cli::try_parse_from([
            "lmi",
            "solve",
            "a.dat-s",
            "--json",
            "--tol",
            "1e-7",
            "--max-iter",
            "50",
            "--time-limit",
            "10",
            "--threads",
            "2",
            "--quiet",
        ])
        .unwrap();
        let Some(Command::Solve(a)) = cli.command else {
            panic!("expected solve");
        };
        assert!(a.json && a.quiet);
        assert_eq!(a.tol, Some(1e-7));
        assert_eq!(a.max_iter, Some(50));
        assert_eq!(a.time_limit, Some(10.0));
        assert_eq!(a.threads, Some(2));
        assert!(Cli::try_parse_from(["lmi"]).unwrap().command.is_none());
    }
}
