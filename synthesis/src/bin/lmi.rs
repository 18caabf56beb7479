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

#![cfg_attr(not(test), no_main)]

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

/// The process's entry point, called by the C runtime in place of the standard library's
/// `lang_start` (`#![no_main]`).
///
/// Why: `lang_start` first installs the main thread's stack-overflow guard, which finds the
/// stack by reading `/proc/self/maps` (`pthread_getattr_np`) and maps an alternate signal
/// stack: 6 % of the process time of `lmi solve` on truss4 (about 85 µs of 1.4 ms, perf,
/// AMD EPYC 2-core KVM, 2026-12-20), on every run, for a message on a stack overflow. What
/// else it does is done here: standard input, output and error are opened on `/dev/null`
/// when closed (so that no file the command opens takes their numbers), a panic ends the
/// process with exit code 101 after its message, and standard output is flushed at the end.
/// (`std::env::args` does not depend on `lang_start` with glibc: the arguments are captured
/// from the C runtime's initialisers.) A stack overflow is now a plain `SIGSEGV`; the
/// command's recursions are bounded (expression depth and length limits in lmi-dsl and the
/// design reader).
#[cfg(not(test))]
#[no_mangle]
extern "C" fn main(_argc: i32, _argv: *const *const u8) -> i32 {
    open_closed_standard_streams();
    let code = std::panic::catch_unwind(run).unwrap_or(101);
    let _ = std::io::Write::flush(&mut std::io::stdout());
    i32::from(code)
}

/// Opens `/dev/null` on each of file descriptors 0, 1 and 2 that is closed, as the standard
/// library's start-up does (one `poll`, no file opened when all three are open).
#[cfg(not(test))]
fn open_closed_standard_streams() {
    #[cfg(unix)]
    {
        #[repr(C)]
        struct PollFd {
            fd: i32,
            events: i16,
            revents: i16,
        }
        extern "C" {
            fn poll(fds: *mut PollFd, n: u64, timeout: i32) -> i32;
            fn open(path: *const u8, flags: i32, ...) -> i32;
        }
        const POLLNVAL: i16 = 0x20;
        const O_RDWR: i32 = 2;
        let mut fds = [0, 1, 2].map(|fd| PollFd {
            fd,
            events: 0,
            revents: 0,
        });
        // SAFETY: `poll` reads and writes the three `struct pollfd` of the array it is
        // given (with its length), with a zero timeout.
        if unsafe { poll(fds.as_mut_ptr(), 3, 0) } < 0 {
            return;
        }
        for f in fds {
            if f.revents & POLLNVAL != 0 {
                // SAFETY: a NUL-terminated path; the lowest free descriptor, which is `f.fd`
                // since the ones below it are open or were opened here in order.
                unsafe {
                    open(c"/dev/null".as_ptr().cast(), O_RDWR);
                }
            }
        }
    }
}

/// The command line parsed, as `Cli::parse` does, with a shorter way for `lmi solve`.
///
/// Why: `Cli::parse` builds the parser of all four subcommands (about 40 arguments) before
/// it reads the first word, 8 % of the process time of `lmi solve` on truss4 (about 0.1 ms,
/// perf, AMD EPYC 2-core KVM, 2026-12-20), and the parser of `solve` alone still took 5.6 %
/// (2026-12-21). When the first word is `solve`, a plain line is read without clap
/// ([`solve::SolveArgs::parse_plain`]). Anything that reader does not accept (`--help`,
/// `--version`, an error) goes to `Cli::parse`, so that help and messages are those of the
/// whole command; the test `the_short_way_parses_as_the_whole_command` compares the two.
fn parse(args: Vec<std::ffi::OsString>) -> Cli {
    if args.get(1).is_some_and(|a| a == "solve") {
        if let Some(a) = solve::SolveArgs::parse_plain(&args[2..]) {
            return Cli {
                command: Some(Command::Solve(a)),
            };
        }
    }
    match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    }
}

/// Parses the command line and runs the subcommand; the exit code. (Called by `main`
/// only, which the test build does not have.)
#[cfg_attr(test, allow(dead_code))]
fn run() -> u8 {
    die_quietly_on_closed_output();
    heap::keep_freed_memory();
    let cli = parse(std::env::args_os().collect());
    let code = match cli.command {
        None => mip::run(&mip::MipArgs::default()),
        Some(Command::Mip(args)) => mip::run(&args),
        Some(Command::Design(args)) => design::run(&args),
        Some(Command::Solve(args)) => solve::run(&args),
        Some(Command::Sweep(args)) => sweep::run(&args),
    };
    u8::try_from(code).unwrap_or(1)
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
    fn the_short_way_parses_as_the_whole_command() {
        let lines: [&[&str]; 11] = [
            &["lmi", "solve", "a.dat-s"],
            &[
                "lmi", "solve", "a.dat-s", "--json", "--quiet", "--tol", "1e-7",
            ],
            &[
                "lmi",
                "solve",
                "--threads",
                "2",
                "b.dat-s",
                "--memory-limit",
                "inf",
            ],
            &[
                "lmi",
                "solve",
                "a.dat-s",
                "--max-iter=50",
                "--time-limit",
                "0.5",
            ],
            &["lmi", "solve", "--", "--json"],
            &["lmi", "solve", "a.dat-s", "--tol=1e-6", "--threads=0"],
            &["lmi", "solve", "--quiet", "x y.dat-s", "--json"],
            &["lmi", "solve", "-"],
            &[
                "lmi",
                "solve",
                "f",
                "--time-limit=1e300",
                "--memory-limit=0.5",
            ],
            &["lmi", "solve", "f", "--tol", "NaN", "--max-iter", "007"],
            &[
                "lmi",
                "solve",
                "/dev/stdin",
                "--threads",
                "18446744073709551615",
            ],
        ];
        for line in lines {
            let args: Vec<std::ffi::OsString> = line.iter().map(Into::into).collect();
            let plain = solve::SolveArgs::parse_plain(&args[2..]);
            assert!(plain.is_some(), "the plain reader refuses {line:?}");
            let whole = Cli::try_parse_from(&args).map(|c| format!("{c:?}"));
            let short = format!("{:?}", parse(args));
            assert_eq!(short, whole.expect("accepted by both"), "{line:?}");
        }
        // What the plain reader leaves to clap (which accepts some, with its own answer,
        // and refuses the others with its own message).
        let refused: [&[&str]; 12] = [
            &["--help"],
            &["-h"],
            &["a", "b"],
            &[],
            &["a", "--json", "--json"],
            &["a", "--tol", "1", "--tol", "2"],
            &["a", "--tol"],
            &["a", "--tol", "-1"],
            &["a", "--unknown"],
            &["a", "--json=true"],
            &["a", "--threads", "two"],
            &["a", "--tol="],
        ];
        for words in refused {
            let args: Vec<std::ffi::OsString> = words.iter().map(Into::into).collect();
            assert!(
                solve::SolveArgs::parse_plain(&args).is_none(),
                "{words:?} read without clap"
            );
        }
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
