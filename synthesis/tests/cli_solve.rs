//! `lmi solve` end to end: JSON output on an SDPLIB problem, and the exit code and message
//! for a malformed file.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The two tests that measure wall time run alone in this binary: the test harness runs
/// tests on parallel threads, and on a loaded 2-core machine the others' `lmi` processes
/// (an endless stream read to its memory limit, an enormous block refused) beside them
/// pushed a 0.3 s limit's run past `1.1 × limit + 50 ms` (2026-12-21: at least 0.40 s in
/// three attempts during a fresh clone's `.ci/run`, 0.35–0.38 s alone).
static TIMING: std::sync::RwLock<()> = std::sync::RwLock::new(());

/// The turn of a test that does not measure time (shared with the others like it).
fn shared() -> std::sync::RwLockReadGuard<'static, ()> {
    TIMING.read().unwrap_or_else(|e| e.into_inner())
}

/// The turn of a test that measures time (alone).
fn alone() -> std::sync::RwLockWriteGuard<'static, ()> {
    TIMING.write().unwrap_or_else(|e| e.into_inner())
}

fn sdplib(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/sdplib");
    assert!(
        dir.is_dir(),
        "test data folder {} is missing",
        dir.display()
    );
    dir.join(name)
}

#[test]
fn solve_control1_json() {
    let _turn = shared();
    let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .args(["solve", "--json"])
        .arg(sdplib("control1.dat-s"))
        .output()
        .expect("run lmi");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let last = stdout
        .lines()
        .last()
        .unwrap_or_else(|| panic!("no output; stderr:\n{stderr}"));
    let v: serde_json::Value = serde_json::from_str(last)
        .unwrap_or_else(|e| panic!("last line is not JSON ({e}): {last}\nstderr:\n{stderr}"));
    assert_eq!(v["status"], "optimal", "{v}");
    let obj = v["objective"].as_f64().expect("objective");
    let reference = 17.78463;
    assert!(
        (obj - reference).abs() <= 1e-6 * reference,
        "objective {obj} vs {reference}"
    );
    for key in ["primal_objective", "dual_objective", "solve_seconds"] {
        assert!(v[key].is_number(), "{key} missing: {v}");
    }
    assert!(v["iterations"].is_u64(), "{v}");
    assert_eq!(v["dimacs"].as_array().map(Vec::len), Some(6), "{v}");
    assert_eq!(v["x"].as_array().map(Vec::len), Some(21), "{v}");
    assert!(v.get("certificate_violation").is_none(), "{v}");
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
    // the iteration log goes to stderr, the summary to stdout
    assert!(stdout.contains("optimal"), "{stdout}");
}

/// hinf1's dual has no strictly feasible point: the JSON carries the ray of `x` that
/// `Info::recession` reports, and the summary says so.
#[test]
fn solve_hinf1_reports_its_ray() {
    let _turn = shared();
    let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .args(["solve", "--json", "--quiet"])
        .arg(sdplib("hinf1.dat-s"))
        .output()
        .expect("run lmi");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().expect("output"))
        .expect("JSON on the last line");
    let r = &v["recession"];
    let d: Vec<f64> = r["direction"]
        .as_array()
        .expect("direction")
        .iter()
        .map(|a| a.as_f64().expect("number"))
        .collect();
    assert_eq!(d.len(), 13, "{r}");
    assert!(
        (d.iter().map(|a| a * a).sum::<f64>() - 1.0).abs() < 1e-12,
        "{r}"
    );
    // c = (−1, 0, …, 0): cᵀd = −d₁, 0 along the ray.
    assert!(d[0].abs() <= 1e-7, "{r}");
    assert!(r["growth"].as_f64().expect("growth") >= 10.0, "{r}");
    assert!(stdout.contains("no interior"), "{stdout}");
    // control1 has an interior: no such key.
    let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .args(["solve", "--json", "--quiet"])
        .arg(sdplib("control1.dat-s"))
        .output()
        .expect("run lmi");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!stdout.contains("recession"), "{stdout}");
}

/// Standard output closed by its reader (`lmi solve … | head -0`): the process ends
/// without a panic message on standard error. The reading end is closed before `lmi`
/// writes anything (it solves first), so its first write meets the closed pipe.
#[test]
fn a_closed_standard_output_ends_quietly() {
    let _turn = shared();
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .args(["solve", "--json", "--quiet"])
        .arg(sdplib("control1.dat-s"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run lmi");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!stderr.contains("Broken pipe"), "{stderr}");
}

/// An endless stream on standard input (`yes "1 1 1 1 1.0" | lmi solve /dev/stdin`) is read
/// only up to the memory limit, then refused with exit code 2.
#[test]
fn an_endless_stream_stops_at_the_memory_limit() {
    let _turn = shared();
    use std::io::Write;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .args(["solve", "/dev/stdin", "--quiet", "--memory-limit", "0.001"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run lmi");
    let mut stdin = child.stdin.take().expect("stdin");
    let writer = std::thread::spawn(move || {
        let line = b"1 1 1 1 1.0\n".repeat(1000);
        let mut written = 0usize;
        // Until lmi closes the pipe (or 1 GB, far past the limit, if it never did).
        while written < 1 << 30 && stdin.write_all(&line).is_ok() {
            written += line.len();
        }
        written
    });
    let out = child.wait_with_output().expect("wait");
    let written = writer.join().expect("writer");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr:\n{stderr}");
    assert!(stderr.contains("longer than 1000000 bytes"), "{stderr}");
    assert!(written < 1 << 30, "lmi read {written} bytes");
}

/// `--time-limit` bounds the whole command, the file's reading included: a 65 MB file that
/// takes about 0.2 s to read and parse stops with the exit code of `time_limit` and a
/// message saying where, within 1.1 × the limit and 50 ms. Before 2026-12-21 reading was not
/// interrupted: this file ended after 0.41 s with a 0.04 s limit (refused then by the memory
/// check, its million variables asking for a Schur complement of 8 TB), and a 122 MB file
/// with m = 1 after 1.55 s with a 0.02 s limit.
#[test]
fn a_time_limit_stops_the_reading_of_a_long_file() {
    let _turn = alone();
    use std::fmt::Write as _;
    let k = 1_000_000;
    let mut t = format!("{k}\n1\n-{k}\n");
    for i in 0..k {
        let _ = write!(t, "{} ", 1 + i % 3);
    }
    t.push('\n');
    for i in 1..=k {
        let _ = writeln!(
            t,
            "{i} 1 {i} {i} 1.0\n0 1 {i} {i} {}",
            (i % 97) as f64 / 97.0
        );
    }
    let path = std::env::temp_dir().join(format!("lmi-cli-long-{}.dat-s", std::process::id()));
    std::fs::write(&path, t).unwrap();
    for limit in [0.01, 0.04] {
        stops_in_time_without_an_answer(&path, limit);
    }
    let _ = std::fs::remove_file(&path);
}

/// Runs `lmi solve --quiet --time-limit limit path` until it ends within 1.1 × the limit and
/// 50 ms, three attempts at most (a machine loaded by the other tests can delay a process by
/// tens of milliseconds, while an overshoot of the program shows in every attempt), each
/// with the exit code of `time_limit` and either no summary and a message saying where the
/// limit passed and "no answer", or the summary of a `time_limit` answer.
fn stops_in_time_without_an_answer(path: &std::path::Path, limit: f64) {
    let mut best = f64::INFINITY;
    for _attempt in 0..3 {
        let t0 = std::time::Instant::now();
        let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
            .args(["solve", "--quiet", "--time-limit", &limit.to_string()])
            .arg(path)
            .output()
            .expect("run lmi");
        let elapsed = t0.elapsed().as_secs_f64();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(14), "stderr:\n{stderr}");
        // No answer, the message saying where the limit passed; or, on a machine fast
        // enough to reach the starting point in time, the answer with status `time_limit`.
        let no_answer = stderr.contains("the time limit passed while")
            && stderr.contains("no answer")
            && !stdout.contains("status");
        assert!(
            no_answer || stdout.contains("status            time_limit"),
            "stdout:\n{stdout}\nstderr:\n{stderr}"
        );
        eprintln!("limit {limit} s: {elapsed:.3} s: {stderr}");
        best = best.min(elapsed);
        if best <= 1.1 * limit + 0.05 {
            break;
        }
    }
    assert!(
        best <= 1.1 * limit + 0.05,
        "limit {limit} s: ended after at least {best} s in three attempts"
    );
}

/// A limit that passes in the solver's set-up (after the file is read, before a starting
/// point exists) ends `lmi solve` with the exit code of `time_limit`, a message naming the
/// stage and "no answer", within 1.1 × the limit and 50 ms. The file: 200,000 dense blocks of
/// order 2 (16.7 MB), read in 0.15–0.3 s and set up in 0.5–1.0 s on the 2-core KVM machine.
/// Before 2026-12-21 the set-up was not interrupted: limits of 0.2–0.5 s ended after
/// 0.7–1.4 s. Then, on CI's slower host, a 0.3 s limit still ended after 0.39–0.43 s: the
/// sort of the entries after the last line was not read by the clock (60 ms here), and the
/// solver, given no time at all, first allocated its scales (7 ms) and rounded them (14 ms);
/// all three now stop at the deadline (the limit passing in them ends after 0.32–0.36 s here,
/// of which 15–40 ms are the kernel freeing the process's 80–180 MB at exit).
#[test]
fn a_time_limit_stops_the_set_up_of_many_blocks() {
    let _turn = alone();
    use std::fmt::Write as _;
    let k = 200_000;
    let mut t = format!("1\n{k}\n");
    for _ in 0..k {
        t.push_str("2 ");
    }
    t.push_str("\n1.0\n");
    for b in 1..=k {
        let _ = writeln!(t, "1 {b} 1 1 1.0\n1 {b} 2 2 1.0\n1 {b} 1 2 0.25");
        if b % 97 != 1 {
            let _ = writeln!(t, "0 {b} 1 1 {}", ((b - 1) % 97) as f64 / 97.0);
        }
    }
    let path = std::env::temp_dir().join(format!("lmi-cli-blocks-{}.dat-s", std::process::id()));
    std::fs::write(&path, t).unwrap();
    for limit in [0.3, 0.45] {
        stops_in_time_without_an_answer(&path, limit);
    }
    let _ = std::fs::remove_file(&path);
}

#[test]
fn malformed_file_exits_2_naming_the_line() {
    let _turn = shared();
    let path = std::env::temp_dir().join(format!("lmi-cli-bad-{}.dat-s", std::process::id()));
    std::fs::write(&path, "\"bad\n1\n1\n2\n1.0\n1 1 1 1 1\n1 1 2\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .args(["solve", "--json"])
        .arg(&path)
        .output()
        .expect("run lmi");
    let _ = std::fs::remove_file(&path);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr:\n{stderr}");
    assert!(
        stderr.contains("line 7: expected 5 fields"),
        "stderr: {stderr}"
    );
}

#[test]
fn missing_file_exits_2() {
    let _turn = shared();
    let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .args(["solve", "/nonexistent/none.dat-s"])
        .output()
        .expect("run lmi");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/none.dat-s"));
}

/// A valid file declaring a dense block of order 100,000 is refused with the estimate and
/// exit code 3, not an allocation failure; `--memory-limit` sets the limit.
#[test]
fn enormous_block_is_refused_with_exit_3() {
    let _turn = shared();
    let path = std::env::temp_dir().join(format!("lmi-cli-big-{}.dat-s", std::process::id()));
    std::fs::write(&path, "1\n1\n100000\n1.0\n1 1 1 1 1.0\n0 1 1 1 1.0\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .args(["solve", "--quiet", "--memory-limit", "16"])
        .arg(&path)
        .output()
        .expect("run lmi");
    let _ = std::fs::remove_file(&path);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "stderr:\n{stderr}");
    assert!(
        stderr.contains("too large") && stderr.contains("100000×100000"),
        "{stderr}"
    );
    assert!(
        stderr.contains("16.0 GB (the setting memory_limit)"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// `--memory-limit inf` is no limit (as `--time-limit inf` is no deadline); NaN and 0 are
/// refused with exit code 2.
#[test]
fn memory_limit_inf_is_no_limit() {
    let _turn = shared();
    let run = |limit: &str| {
        Command::new(env!("CARGO_BIN_EXE_lmi"))
            .args(["solve", "--quiet", "--memory-limit", limit])
            .arg(sdplib("control1.dat-s"))
            .output()
            .expect("run lmi")
    };
    let out = run("inf");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("optimal"));
    for bad in ["nan", "0"] {
        let out = run(bad);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {stderr}");
        assert!(stderr.contains("memory_limit"), "{bad}: {stderr}");
    }
}

/// `lmi solve`'s help and option errors are the whole command's (the binary parses
/// `lmi solve …` with the parser of `solve` alone and hands anything it does not accept to
/// the whole command's), and closed standard streams are reopened on `/dev/null` as the
/// standard library's start-up does (the binary has its own entry point).
#[test]
fn help_errors_and_closed_streams() {
    let _turn = shared();
    let lmi = env!("CARGO_BIN_EXE_lmi");
    let help = Command::new(lmi)
        .args(["solve", "--help"])
        .output()
        .expect("run lmi");
    assert_eq!(help.status.code(), Some(0));
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(text.contains("Usage: lmi solve [OPTIONS] <FILE>"), "{text}");
    assert!(text.contains("--memory-limit <GB>"), "{text}");
    let bad = Command::new(lmi)
        .args(["solve", "a.dat-s", "--tol"])
        .output()
        .expect("run lmi");
    assert_eq!(bad.status.code(), Some(2));
    let text = String::from_utf8_lossy(&bad.stderr);
    assert!(
        text.contains("a value is required for '--tol <T>'") && text.contains("'--help'"),
        "{text}"
    );
    let version = Command::new(lmi)
        .arg("--version")
        .output()
        .expect("run lmi");
    assert_eq!(
        String::from_utf8_lossy(&version.stdout).trim(),
        format!("lmi {}", env!("CARGO_PKG_VERSION"))
    );
    // Standard output closed (`>&-`): the report goes nowhere, the exit code is the
    // solve's, and the file opened for reading does not take descriptor 1.
    let closed = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "\"{lmi}\" solve \"{}\" --json --quiet >&-",
            sdplib("truss1.dat-s").display()
        ))
        .output()
        .expect("run sh");
    assert_eq!(closed.status.code(), Some(0), "{closed:?}");
    assert!(
        closed.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&closed.stderr)
    );
}

/// `lmi sweep --seconds` refuses what is not a finite number above the burn-in, saying so
/// (NaN and +∞ were told only that they must exceed the burn-in), with exit code 2 and
/// nothing simulated.
#[test]
fn sweep_refuses_seconds_that_are_not_finite() {
    let _turn = shared();
    for s in ["nan", "inf", "0.5"] {
        let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
            .args(["sweep", "--out"])
            .arg(std::env::temp_dir().join(format!("lmi-sweep-{}", std::process::id())))
            .args(["--seconds", s])
            .output()
            .expect("run lmi");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--seconds {s}: {stderr}");
        assert!(
            stderr.contains("is not a finite number above the 1 s burn-in"),
            "--seconds {s}: {stderr}"
        );
        assert!(out.stdout.is_empty(), "--seconds {s}");
    }
}

/// Negative numbers reach the options' own checks (clap took `-1` for a flag: "unexpected
/// argument '-1' found"), which name the setting and the value.
#[test]
fn negative_limits_are_refused_by_name() {
    let _turn = shared();
    let f = sdplib("truss1.dat-s");
    for (opt, value, says) in [
        (
            "--time-limit",
            "-1",
            "setting `time_limit` = -1.0 must be positive",
        ),
        (
            "--tol",
            "-0.5",
            "setting `tol_gap` = -0.5 must lie in (0, 1)",
        ),
        (
            "--tol",
            "1e300",
            "setting `tol_gap` = 1e300 must lie in (0, 1)",
        ),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
            .arg("solve")
            .arg(&f)
            .args(["--quiet", opt, value])
            .output()
            .expect("run lmi");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{opt} {value}: {stderr}");
        assert!(stderr.contains(says), "{opt} {value}: {stderr}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .args([
            "design",
            concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/mip.toml"),
        ])
        .args(["--time-limit", "-2"])
        .output()
        .expect("run lmi");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("`time_limit` = -2.0 must be positive"),
        "{stderr}"
    );
}
