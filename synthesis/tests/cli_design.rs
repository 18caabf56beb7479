//! `lmi design` end to end on inputs that are not design files: a device is refused after
//! at most `MAX_DESIGN_BYTES` (1 MiB) read, bytes that are not UTF-8 are refused with their
//! line, both with exit code 2 and no panic.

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
    assert!(stderr.contains("longer than 1048576 bytes"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(t.elapsed().as_secs_f64() < 10.0, "{:?}", t.elapsed());
}

#[test]
fn bytes_that_are_not_text_are_refused_with_their_line() {
    let p = std::env::temp_dir().join(format!("lmi-design-bad-{}.toml", std::process::id()));
    std::fs::write(&p, b"# a design\n[plant]\nname = \"x\xff\"\n").unwrap();
    let (code, stderr) = design(&p);
    let _ = std::fs::remove_file(&p);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("line 3: not text"), "{stderr}");
}
