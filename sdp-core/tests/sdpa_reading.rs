//! `sdpa::read_file_within`: what is not text is refused at the first bad byte, naming its
//! line (devices such as `/dev/zero` after one piece, not when memory runs out), a file
//! longer than the limit is refused, and text split anywhere between the reader's pieces
//! (a multi-byte character across a piece boundary included) reads as the whole would.

use sdp_core::sdpa::{read_file_within, read_str, SdpaError, READ_PIECE};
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
