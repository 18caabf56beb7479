//! `lmi solve FILE.dat-s`: solve an SDPA sparse file and report.

use crate::report;
use clap::Args;
use sdp_core::{sdpa, Settings, Verbosity};
use std::path::PathBuf;

/// Options of `lmi solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The problem, in SDPA sparse format (.dat-s).
    pub file: PathBuf,
    /// Print one JSON object with the results as the last line of standard output.
    #[arg(long)]
    pub json: bool,
    /// Optimality tolerance (relative gap, primal and dual infeasibility), default 1e-8.
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub tol: Option<f64>,
    /// Iteration limit (default 100).
    #[arg(long, value_name = "N")]
    pub max_iter: Option<usize>,
    /// Wall-clock limit in seconds for the command, reading the file included (default:
    /// none); the answer is then the last iterate, with status time_limit (a file not yet
    /// read by then gives no answer, with the same exit code).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub time_limit: Option<f64>,
    /// Worker threads; 0 means all cores (the default).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Most working memory the solve may be estimated to take, in GB (default: the
    /// machine's physical memory); a larger problem is refused before anything is allocated.
    /// The file's text is read up to this size (default: half the physical memory); `inf`
    /// sets no limit.
    #[arg(long, value_name = "GB", allow_negative_numbers = true)]
    pub memory_limit: Option<f64>,
    /// Do not print the iteration log.
    #[arg(long)]
    pub quiet: bool,
}

impl SolveArgs {
    /// `lmi solve`'s options read without clap, for the plain lines that are most of its
    /// uses (`args`: what follows `solve`): one file, the two flags, and the options with
    /// their values as the next word or after `=`, each at most once; a value is what
    /// `str::parse` reads (as clap's parsers do). `None` for anything else — `--help`, an
    /// unknown or repeated option, a missing value, a value beginning with `-`, words that
    /// are not UTF-8 — which then goes to clap, for its own answer or message.
    ///
    /// Why: clap took 5.6 % of a `lmi solve truss4.dat-s --json --quiet` process (about
    /// 90 µs of 1.6 ms with the parser of `solve` alone, perf, 2026-12-21): building the
    /// parser, much of it first-touch page faults of its code. The test
    /// `the_short_way_parses_as_the_whole_command` compares the two on many lines.
    pub fn parse_plain(args: &[std::ffi::OsString]) -> Option<SolveArgs> {
        let mut out = SolveArgs {
            file: PathBuf::new(),
            json: false,
            tol: None,
            max_iter: None,
            time_limit: None,
            threads: None,
            memory_limit: None,
            quiet: false,
        };
        let mut file = None;
        let mut words = args.iter().map(|a| a.to_str());
        let mut positional_only = false;
        // Sets `slot` once from `text`.
        fn set<T: std::str::FromStr>(slot: &mut Option<T>, text: Option<&str>) -> Option<()> {
            let text = text?;
            if slot.is_some() || text.starts_with('-') || text.is_empty() {
                return None;
            }
            *slot = Some(text.parse().ok()?);
            Some(())
        }
        while let Some(word) = words.next() {
            let word = word?;
            if positional_only || !word.starts_with('-') || word == "-" {
                if file.is_some() || word.is_empty() {
                    return None;
                }
                file = Some(PathBuf::from(word));
                continue;
            }
            if word == "--" {
                positional_only = true;
                continue;
            }
            let (name, inline) = match word.split_once('=') {
                Some((n, v)) => (n, Some(v)),
                None => (word, None),
            };
            let flag = |b: &mut bool| -> Option<()> {
                if *b || inline.is_some() {
                    return None;
                }
                *b = true;
                Some(())
            };
            match name {
                "--json" => flag(&mut out.json)?,
                "--quiet" => flag(&mut out.quiet)?,
                _ => {
                    let value = match inline {
                        Some(v) => Some(v),
                        None => words.next()?,
                    };
                    match name {
                        "--tol" => set(&mut out.tol, value)?,
                        "--max-iter" => set(&mut out.max_iter, value)?,
                        "--time-limit" => set(&mut out.time_limit, value)?,
                        "--threads" => set(&mut out.threads, value)?,
                        "--memory-limit" => set(&mut out.memory_limit, value)?,
                        _ => return None,
                    }
                }
            }
        }
        out.file = file?;
        Some(out)
    }
}

/// Builds the solver settings from the options.
pub fn settings(args: &SolveArgs) -> Result<Settings, sdp_core::SettingsError> {
    let mut b = Settings::builder().verbosity(if args.quiet {
        Verbosity::Quiet
    } else {
        Verbosity::Iterations
    });
    if let Some(t) = args.tol {
        b = b.tolerance(t);
    }
    if let Some(n) = args.max_iter {
        b = b.max_iterations(n);
    }
    if let Some(s) = args.time_limit {
        b = b.time_limit(s);
    }
    if let Some(n) = args.threads {
        b = b.threads(n);
    }
    if let Some(gb) = args.memory_limit {
        // (`as u64` saturates beyond 1.8e10 GB, so `inf` is no limit, as for the time.)
        if gb.is_nan() || gb <= 0.0 {
            return Err(sdp_core::SettingsError::NotPositive {
                name: "memory_limit",
                value: gb,
            });
        }
        b = b.memory_limit((gb * 1e9) as u64);
    }
    b.build()
}

/// Runs `lmi solve`; returns the process exit code.
pub fn run(args: &SolveArgs) -> i32 {
    let start = std::time::Instant::now();
    let settings = match settings(args) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("lmi solve: {e}");
            return 2;
        }
    };
    // The file's text counts against the memory limit too (a pipe that never ends, such
    // as `yes | lmi solve /dev/stdin`, stops there); by default half the physical memory.
    let text_limit = args
        .memory_limit
        .map(|gb| (gb * 1e9) as u64)
        .or_else(|| sdp_core::memory::available_memory().map(|b| b / 2))
        .unwrap_or(8 << 30);
    // The limit bounds the whole command, reading included: a file that takes longer to
    // read than the limit stops there (exit code of `time_limit`).
    let deadline = args
        .time_limit
        .and_then(|t| std::time::Duration::try_from_secs_f64(t).ok())
        .and_then(|d| start.checked_add(d));
    let problem = match sdpa::read_file_until(&args.file, text_limit, deadline) {
        Ok(p) => p,
        Err(e @ sdpa::SdpaError::TimeLimit { .. }) => {
            eprintln!(
                "lmi solve: {}: {e} (--time-limit {} s); no answer",
                args.file.display(),
                args.time_limit.unwrap_or(0.0)
            );
            return sdp_core::Status::TimeLimit.exit_code();
        }
        // An I/O error names the path itself.
        Err(e @ (sdpa::SdpaError::Io { .. } | sdpa::SdpaError::TooLong { .. })) => {
            eprintln!("lmi solve: {e}");
            return 2;
        }
        Err(e) => {
            eprintln!("lmi solve: {}: {e}", args.file.display());
            return 2;
        }
    };
    // `--time-limit` bounds the whole command: what reading the file took comes off the
    // solver's limit (a 3 MB file takes about 40 ms to read and parse). The solver stops
    // with its starting point when what is left is shorter than the set-up.
    let settings = match settings.time_limit {
        Some(t) => sdp_core::Settings {
            time_limit: Some((t - start.elapsed().as_secs_f64()).max(f64::MIN_POSITIVE)),
            ..settings
        },
        None => settings,
    };
    let name = args.file.display().to_string();
    report::solve_and_report(&name, &problem, &settings, args.json)
}
