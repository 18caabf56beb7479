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

/// `--time-limit S` bounds each SDP solve of the design: the article's design within 60 s,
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
