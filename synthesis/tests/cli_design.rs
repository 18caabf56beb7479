//! `lmi design` end to end on inputs that are not design files: a device is refused at its
//! first byte that is not text (files are read as sdp-core's SDPA reader reads, in pieces,
//! up to `MAX_DESIGN_BYTES`), bytes that are not UTF-8 are refused with their line, both
//! with exit code 2 and no panic.

use std::process::Command;

fn design(path: &std::path::Path) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .arg("design")
        .arg(path)
        .output()
        .expect("run lmi");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_device_is_refused_after_a_bounded_read() {
    let t = std::time::Instant::now();
    let (code, stderr) = design(std::path::Path::new("/dev/zero"));
    assert_eq!(code, Some(2), "{stderr}");
    // Refused at its first byte (a NUL), not after reading it.
    assert!(
        stderr.contains("line 1: byte 0") && stderr.contains("not text"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(t.elapsed().as_secs_f64() < 10.0, "{:?}", t.elapsed());
}

/// A text file longer than `MAX_DESIGN_BYTES` is refused, naming the limit.
#[test]
fn a_design_file_longer_than_the_limit_is_refused() {
    let p = std::env::temp_dir().join(format!("lmi-design-long-{}.toml", std::process::id()));
    let mut text = String::from("# padding\n");
    text.push_str(&"#".repeat(1 << 20));
    std::fs::write(&p, text).unwrap();
    let (code, stderr) = design(&p);
    let _ = std::fs::remove_file(&p);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("longer than 1048576 bytes"), "{stderr}");
}

#[test]
fn bytes_that_are_not_text_are_refused_with_their_line() {
    let p = std::env::temp_dir().join(format!("lmi-design-bad-{}.toml", std::process::id()));
    std::fs::write(&p, b"# a design\n[plant]\nname = \"x\xff\"\n").unwrap();
    let (code, stderr) = design(&p);
    let _ = std::fs::remove_file(&p);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("line 3: byte") && stderr.contains("not text"),
        "{stderr}"
    );
}

/// A design whose vertex LMIs together exceed the memory: 12 uncertain parameters (4,096
/// vertices) of an 8-degree-of-freedom plant. Under a 2 GB address-space limit it panicked
/// in an allocation inside lmi-dsl (at 7.9 GB under an 8 GB limit); the model now refuses
/// the constraint that would pass a quarter of the memory available, with exit code 3.
#[test]
fn a_design_too_large_for_the_memory_is_refused() {
    let n = 8;
    let k: Vec<String> = (0..12).map(|i| format!("k{i}")).collect();
    let product = k.join("*");
    let diag = |f: &dyn Fn(usize) -> String, size: usize| {
        let rows: Vec<String> = (0..size)
            .map(|i| {
                let row: Vec<String> = (0..size)
                    .map(|j| if i == j { f(i) } else { "0".to_string() })
                    .collect();
                format!("[{}]", row.join(","))
            })
            .collect();
        format!("[{}]", rows.join(","))
    };
    let col = |v: &str, size: usize| format!("[{}]", vec![format!("[{v}]"); size].join(","));
    let mut c_rows = Vec::new();
    for i in 0..n {
        let row: Vec<&str> = (0..2 * n)
            .map(|j| if j == n + i { "1" } else { "0" })
            .collect();
        c_rows.push(format!("[{}]", row.join(",")));
    }
    let mut toml = format!(
        "M = {}\nD = {}\nS = {}\nB = {}\nF = {}\nQ = {}\nR = [[1]]\nC = [{}]\nV = {}\nW_F = \"nominal_input\"\n",
        diag(&|_| format!("\"{product}\""), n),
        diag(&|i| format!("{}", 0.1 + 0.0125 * i as f64), n),
        diag(&|i| format!("{}", -(i as f64) - 1.0), n),
        col("1", n),
        col("1e-6", n),
        diag(&|_| "1".to_string(), 2 * n),
        c_rows.join(","),
        diag(&|_| "0.01".to_string(), n),
    );
    for name in &k {
        toml.push_str(&format!(
            "[parameters.{name}]\nnominal = 1.0\nrelative = 0.3\n"
        ));
    }
    let p = std::env::temp_dir().join(format!("lmi-design-big-{}.toml", std::process::id()));
    std::fs::write(&p, toml).unwrap();
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 2000000; exec '{}' design '{}'",
            env!("CARGO_BIN_EXE_lmi"),
            p.display()
        ))
        .output()
        .expect("run lmi under sh");
    let _ = std::fs::remove_file(&p);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("quarter of the memory available"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// `--time-limit S` bounds the design: the article's design within 60 s,
/// a limit of 1e-9 s ends it with exit code 3 and a message that names the limit, and 0 is
/// refused as an invalid option.
#[test]
fn the_time_limit_bounds_each_solve() {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/mip.toml");
    let run = |limit: &str| {
        Command::new(env!("CARGO_BIN_EXE_lmi"))
            .arg("design")
            .arg(&file)
            .args(["--time-limit", limit])
            .output()
            .expect("run lmi")
    };
    let ok = run("60");
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let late = run("1e-9");
    let stderr = String::from_utf8_lossy(&late.stderr);
    assert_eq!(late.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("time_limit") && stderr.contains("--time-limit"),
        "{stderr}"
    );
    let bad = run("0");
    assert_eq!(bad.status.code(), Some(2));
}

/// A 12-degree-of-freedom plant (24 states, 12 inputs, 4 vertices), the shape of a design a
/// helper's probe of the time limits used (2026-12-21): about 7 s without a limit.
fn twelve_dof_design() -> String {
    twelve_dof_design_with(4)
}

/// [`twelve_dof_design`] with `f_cols` disturbance inputs (columns of `F`): Theorem 1's
/// `Γ` is `f_cols × f_cols`, and with 100 its cost-bound LMIs have 5,350 unknowns each
/// (0.7–0.9 s each to evaluate when every coefficient was a dense 124×124 matrix).
fn twelve_dof_design_with(f_cols: usize) -> String {
    let n = 12;
    let mat = |rows: usize, cols: usize, f: &dyn Fn(usize, usize) -> String| {
        let rows: Vec<String> = (0..rows)
            .map(|i| {
                let r: Vec<String> = (0..cols).map(|j| f(i, j)).collect();
                format!("[{}]", r.join(", "))
            })
            .collect();
        format!("[{}]", rows.join(", "))
    };
    let num = |v: f64| format!("{v:?}");
    let eye = |k: usize| mat(k, k, &|i, j| num(if i == j { 1.0 } else { 0.0 }));
    let mut t = String::new();
    t += &format!(
        "M = {}\n",
        mat(n, n, &|i, j| if i == j {
            "\"k0*k1\"".into()
        } else {
            num(0.0)
        })
    );
    t += &format!(
        "D = {}\n",
        mat(n, n, &|i, j| num(if i == j {
            0.1 + 0.0125 * i as f64
        } else if i.abs_diff(j) == 1 {
            0.004 * (((i + j) % 5) as f64 - 2.0)
        } else {
            0.0
        }))
    );
    t += &format!(
        "S = {}\n",
        mat(n, n, &|i, j| num(if i == j {
            -(i as f64 + 1.0)
        } else {
            0.0
        }))
    );
    t += &format!("B = {}\n", eye(n));
    t += &format!(
        "F = {}\n",
        mat(n, f_cols, &|i, j| num(
            1e-3 * (((3 * i + 7 * j) % 11) as f64 / 5.0 - 1.0)
        ))
    );
    t += &format!("Q = {}\nR = {}\n", eye(2 * n), eye(n));
    t += &format!(
        "C = {}\n",
        mat(n, 2 * n, &|i, j| num(if j == n + i { 1.0 } else { 0.0 }))
    );
    t += &format!(
        "V = {}\n",
        mat(n, n, &|i, j| num(if i == j { 0.01 } else { 0.0 }))
    );
    t += "W_F = \"nominal_input\"\n";
    for p in ["k0", "k1"] {
        t += &format!("[parameters.{p}]\nnominal = 1.0\nrelative = 0.3\n");
    }
    t
}

/// `--time-limit S` bounds the whole design, not each SDP solve: Theorem 2 gets what
/// Theorem 1 left. Before 2026-12-21 each solve had the whole limit, and on this design a
/// 1 s limit ended after 2.38 s (2 s: 3.35 s; the probe's figures). The lowering of the LMIs
/// stops at the deadline too (see `the_time_limit_stops_the_lowering`).
#[test]
fn the_time_limit_bounds_the_whole_design() {
    let p = std::env::temp_dir().join(format!("lmi-design-12dof-{}.toml", std::process::id()));
    std::fs::write(&p, twelve_dof_design()).unwrap();
    let run = |limit: Option<&str>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_lmi"));
        c.arg("design").arg(&p);
        if let Some(l) = limit {
            c.args(["--time-limit", l]);
        }
        let t0 = std::time::Instant::now();
        let out = c.output().expect("run lmi");
        (out, t0.elapsed().as_secs_f64())
    };
    let (_, free) = run(None);
    let limit = 1.0;
    let (out, elapsed) = run(Some("1"));
    let _ = std::fs::remove_file(&p);
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("unlimited {free:.2} s; limit {limit} s: {elapsed:.2} s, {stderr}");
    assert!(
        free > 2.0 * limit,
        "the design must outlast the limit: {free} s"
    );
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("time_limit"), "{stderr}");
    // (0.3 s for the process on a shared 2-core machine; 1.02–1.04 s measured. With the
    // per-solve limit of before it ended after 2.19 s, with the lowering not interrupted
    // after 1.08–1.17 s.)
    assert!(
        elapsed <= 1.1 * limit + 0.3,
        "{elapsed} s for a {limit} s limit"
    );
}

/// A design whose lowering alone outlasts the limit: with 100 disturbance inputs the
/// lowering of Theorem 1's LMIs (5,350 unknowns in each cost-bound LMI of order 124) takes
/// 0.1–0.15 s with the coefficients stored as tiles (3.2 s when they were dense 124×124
/// matrices; the whole design runs for minutes). The lowering stops at a 10 ms deadline,
/// and the design ends as one whose solve reached it: exit code 3, status `time_limit`,
/// and the message names the constraint and the stage. Before the lowering looked at the
/// deadline, a 0.5 s limit ended after 3.6–4.1 s (measured 2026-12-21), when all of
/// Theorem 1's LMIs were lowered.
#[test]
fn the_time_limit_stops_the_lowering() {
    let p = std::env::temp_dir().join(format!("lmi-design-f100-{}.toml", std::process::id()));
    std::fs::write(&p, twelve_dof_design_with(100)).unwrap();
    let limit = 0.01;
    let t0 = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_lmi"))
        .arg("design")
        .arg(&p)
        .args(["--time-limit", &limit.to_string()])
        .output()
        .expect("run lmi");
    let elapsed = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_file(&p);
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("limit {limit} s: {elapsed:.3} s, {stderr}");
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("Theorem 1 ended with status time_limit before its SDP solve")
            && stderr.contains("constraint '")
            && stderr.contains("the time limit passed while")
            && stderr.contains("raise --time-limit"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    // 1.1 × the limit + 50 ms, and 0.2 s for the exit and other tests on the 2-core
    // machine.
    assert!(
        elapsed <= 1.1 * limit + 0.25,
        "{elapsed} s for a {limit} s limit"
    );
}
