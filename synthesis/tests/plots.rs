//! The article's Figures 2–4 are produced as valid, non-empty PNG and SVG files.

use std::path::PathBuf;

use synthesis::plots::article_figures;
use synthesis::theorem1::LmiOptions;

fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    std::env::temp_dir().join(format!("lmi-plots-{tag}-{}-{nanos}", std::process::id()))
}

#[test]
fn figures_are_written_as_png_and_svg() {
    let dir = temp_dir("fig");
    let (set, runs) = article_figures(&dir, &LmiOptions::default(), 1).unwrap();
    assert_eq!(runs.len(), 3);
    assert_eq!(set.files.len(), 6);
    for run in &runs {
        // 10 s at 100 Hz, and the robot stays up (|θ| stays below 1 rad; with W = 1 its standard deviation is about 0.14 rad).
        assert_eq!(run.result.t.len(), 1000);
        assert!(
            run.result.theta().iter().all(|v| v.abs() < 1.0),
            "R = {}",
            run.r
        );
    }
    for f in &set.files {
        let bytes = std::fs::read(f).unwrap();
        assert!(bytes.len() > 1000, "{} is too small", f.display());
        match f.extension().and_then(|e| e.to_str()) {
            Some("png") => assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", f.display()),
            Some("svg") => {
                let text = String::from_utf8(bytes).unwrap();
                let head = text.trim_start();
                assert!(
                    head.starts_with("<svg") || head.starts_with("<?xml"),
                    "{}",
                    f.display()
                );
                assert!(text.contains("<polyline") || text.contains("<path"));
            }
            other => panic!("unexpected file type {other:?}"),
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
