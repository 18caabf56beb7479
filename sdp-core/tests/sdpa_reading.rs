//! `sdpa::read_file_within`: what is not text is refused at the first bad byte, naming its
//! line (devices such as `/dev/zero` after one piece, not when memory runs out), a file
//! longer than the limit is refused, and text split anywhere between the reader's pieces
//! (a multi-byte character across a piece boundary included) reads as the whole would; and
//! `read_file_until` stops at its deadline.

use sdp_core::sdpa::{read_file_until, read_file_within, read_str, SdpaError, READ_PIECE};
use std::path::PathBuf;
use std::time::Instant;

/// A temporary file holding `bytes`, removed on drop.
struct Temp(PathBuf);

impl Temp {
    fn new(tag: &str, bytes: &[u8]) -> Temp {
        let p =
            std::env::temp_dir().join(format!("sdpa-reading-{}-{tag}.dat-s", std::process::id()));
        std::fs::write(&p, bytes).unwrap();
        Temp(p)
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

const SMALL: &str = "\"a comment\n1\n1\n2\n1.0\n0 1 1 1 -1.0\n1 1 1 1 1.0\n1 1 2 2 1.0\n";

#[test]
fn devices_that_are_not_text_are_refused_at_once() {
    for (dev, what) in [("/dev/zero", "a NUL byte"), ("/dev/urandom", "")] {
        let t = Instant::now();
        let e = read_file_within(std::path::Path::new(dev), u64::MAX).unwrap_err();
        // One piece read, not the device until memory runs out.
        assert!(t.elapsed().as_secs_f64() < 5.0, "{dev}: {:?}", t.elapsed());
        match &e {
            SdpaError::NotText { line, what: w, .. } => {
                assert!(*line <= 2 || dev == "/dev/urandom", "{dev}: {e}");
                assert!(w.contains(what), "{dev}: {e}");
            }
            other => panic!("{dev}: {other}"),
        }
        assert!(e.to_string().contains("not text"), "{e}");
    }
}

#[test]
fn a_bad_byte_is_reported_at_its_line() {
    let mut bytes = SMALL.as_bytes().to_vec();
    // Line 7 is "1 1 1 1 1.0": put a NUL in it.
    let at = SMALL.match_indices('\n').nth(5).unwrap().0 + 3;
    bytes[at] = 0;
    let f = Temp::new("nul", &bytes);
    match read_file_within(&f.0, 1 << 20).unwrap_err() {
        SdpaError::NotText { line, offset, what } => {
            assert_eq!((line, offset, what.as_str()), (7, at as u64, "a NUL byte"));
        }
        other => panic!("{other}"),
    }
    let mut bytes = SMALL.as_bytes().to_vec();
    bytes[at] = 0xff;
    let f = Temp::new("ff", &bytes);
    match read_file_within(&f.0, 1 << 20).unwrap_err() {
        SdpaError::NotText { line, what, .. } => {
            assert_eq!((line, what.as_str()), (7, "invalid UTF-8"))
        }
        other => panic!("{other}"),
    }
    // A multi-byte sequence cut off by the end of the file.
    let mut bytes = SMALL.as_bytes().to_vec();
    bytes.push(0xc3);
    let f = Temp::new("cut", &bytes);
    match read_file_within(&f.0, 1 << 20).unwrap_err() {
        SdpaError::NotText { line, what, .. } => {
            assert_eq!((line, what.as_str()), (9, "invalid UTF-8"))
        }
        other => panic!("{other}"),
    }
}

#[test]
fn the_length_limit_is_exact() {
    let f = Temp::new("limit", SMALL.as_bytes());
    let n = SMALL.len() as u64;
    let p = read_file_within(&f.0, n).unwrap();
    assert_eq!(p, read_str(SMALL).unwrap());
    match read_file_within(&f.0, n - 1).unwrap_err() {
        SdpaError::TooLong { limit, .. } => assert_eq!(limit, n - 1),
        other => panic!("{other}"),
    }
}

#[test]
fn text_across_piece_boundaries_reads_as_a_whole() {
    // A comment line of padding puts a two-byte `é` (and then a three-byte `≥`) across the
    // boundary of the first piece, and the data run on into the next pieces.
    for shift in [1usize, 2, 3] {
        let mut text = String::from("\"");
        while text.len() < READ_PIECE - shift {
            text.push('x');
        }
        text.push_str("é≥ comment\n");
        text.push_str(&SMALL[SMALL.find('\n').unwrap() + 1..]);
        // Enough entries to span a second piece boundary.
        for _ in 0..(READ_PIECE / 12 + 10) {
            text.push_str("1 1 1 2 0.5\n");
        }
        let f = Temp::new(&format!("pieces{shift}"), text.as_bytes());
        let p = read_file_within(&f.0, u64::MAX).unwrap();
        assert_eq!(p, read_str(&text).unwrap(), "shift {shift}");
    }
}

/// An SDPA file of `k` variables on a diagonal block of order `k` (two entry lines each):
/// about 65 MB for a million, a fifth of a second to read and parse.
fn long_file(k: usize) -> String {
    use std::fmt::Write;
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
    t
}

/// `read_file_until` stops with `TimeLimit` once its deadline has passed, while reading the
/// text or while parsing the entries, within a few milliseconds (the clock is read after each
/// 1 MiB piece and every 65,536 entry lines); a passed deadline stops even a small file; a
/// deadline far away reads exactly what `read_file_within` reads.
#[test]
fn a_deadline_stops_reading_and_parsing() {
    let small = Temp::new("deadline-small", SMALL.as_bytes());
    let e = read_file_until(&small.0, 1 << 20, Some(Instant::now())).unwrap_err();
    assert!(matches!(e, SdpaError::TimeLimit { .. }), "{e}");
    assert!(e.to_string().contains("before its first byte"), "{e}");
    let text = long_file(1_000_000);
    let long = Temp::new("deadline-long", text.as_bytes());
    drop(text);
    let far = Instant::now() + std::time::Duration::from_secs(3600);
    assert_eq!(
        read_file_until(&long.0, 1 << 30, Some(far)).unwrap(),
        read_file_within(&long.0, 1 << 30).unwrap()
    );
    let mut stages = Vec::new();
    for ms in [1u64, 5, 20, 40, 60, 80, 120] {
        // 1.1 × the limit and 50 ms for a busy machine (a piece or 65,536 lines take about a
        // millisecond or four here); up to three attempts, since the other tests of this
        // binary run beside it, while an overshoot of the reader shows in every attempt.
        let bound = 1.1e-3 * ms as f64 + 0.05;
        let mut best = f64::INFINITY;
        for _attempt in 0..3 {
            let t0 = Instant::now();
            let r = read_file_until(
                &long.0,
                1 << 30,
                Some(t0 + std::time::Duration::from_millis(ms)),
            );
            let elapsed = t0.elapsed().as_secs_f64();
            match r {
                Err(SdpaError::TimeLimit { stage }) => {
                    eprintln!("{ms} ms: {stage}, after {:.1} ms", 1e3 * elapsed);
                    best = best.min(elapsed);
                    if elapsed <= bound {
                        stages.push(stage.split(',').next().unwrap_or_default().to_string());
                        break;
                    }
                }
                Ok(_) => {
                    eprintln!("{ms} ms: read in {:.1} ms", 1e3 * elapsed);
                    best = 0.0;
                    break;
                }
                Err(e) => panic!("{ms} ms: {e}"),
            }
        }
        assert!(
            best <= bound,
            "{ms} ms: stopped after at least {best} s in three attempts"
        );
    }
    // Short deadlines stop the reading itself, longer ones the parsing (unless the machine
    // is so fast that every one of them read the file whole).
    assert!(!stages.is_empty(), "no deadline stopped the reader");
    eprintln!("stages: {stages:?}");
}
