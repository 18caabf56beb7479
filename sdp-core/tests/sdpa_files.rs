//! Every SDPLIB and paper-LMI file in `../shared` parses, with the sizes SDPLIB's table gives,
//! and round-trips through the writer. Fails (does not skip) when the folders are missing.

use sdp_core::sdpa::{read_file, read_str, write_string};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn shared(dir: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared")
        .join(dir);
    assert!(
        p.is_dir(),
        "test data folder {} is missing (it must sit beside the checkout)",
        p.display()
    );
    p
}

fn dat_s_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".dat-s"))
        .collect();
    files.sort();
    files
}

/// `problem → (m, n)` from the markdown table of the SDPLIB README.
fn sdplib_table(readme: &Path) -> BTreeMap<String, (usize, usize)> {
    let text = std::fs::read_to_string(readme).unwrap();
    let mut out = BTreeMap::new();
    for line in text.lines() {
        let cells: Vec<&str> = line
            .trim()
            .trim_matches('|')
            .split('|')
            .map(str::trim)
            .collect();
        if cells.len() < 4 {
            continue;
        }
        if let (Ok(m), Ok(n)) = (cells[1].parse(), cells[2].parse()) {
            out.insert(cells[0].to_string(), (m, n));
        }
    }
    out
}

fn stem(p: &Path) -> String {
    p.file_name()
        .unwrap()
        .to_string_lossy()
        .trim_end_matches(".dat-s")
        .to_string()
}

#[test]
fn every_sdplib_file_parses_with_the_documented_sizes() {
    let dir = shared("sdplib");
    let table = sdplib_table(&dir.join("README.md"));
    assert!(table.len() >= 20, "README table not found: {table:?}");
    let files = dat_s_files(&dir);
    assert!(!files.is_empty(), "no .dat-s files in {}", dir.display());
    let mut failures = Vec::new();
    for f in &files {
        let name = stem(f);
        let p = match read_file(f) {
            Ok(p) => p,
            Err(e) => {
                failures.push(format!("{name}: {e}"));
                continue;
            }
        };
        match table.get(&name) {
            None => failures.push(format!("{name}: not in the README table")),
            Some(&(m, n)) => {
                if (p.num_vars(), p.total_dim()) != (m, n) {
                    failures.push(format!(
                        "{name}: m = {}, n = {}; the table says m = {m}, n = {n}",
                        p.num_vars(),
                        p.total_dim()
                    ));
                }
            }
        }
        if read_str(&write_string(&p)).as_ref() != Ok(&p) {
            failures.push(format!("{name}: write/read round trip differs"));
        }
    }
    for name in table.keys() {
        if !files.iter().any(|f| &stem(f) == name) {
            failures.push(format!("{name}: in the table but no file"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn paper_lmi_files_parse() {
    let dir = shared("paper-lmis");
    let files = dat_s_files(&dir);
    assert!(
        files.len() >= 2,
        "expected the two Theorem 1 files in {}",
        dir.display()
    );
    let mut structures = Vec::new();
    for f in &files {
        let p = read_file(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert_eq!(p.num_vars(), 15, "{}", f.display());
        assert_eq!(p.blocks().len(), 9, "{}", f.display());
        assert_eq!(read_str(&write_string(&p)).unwrap(), p);
        structures.push(p.blocks().to_vec());
    }
    assert!(structures.windows(2).all(|w| w[0] == w[1]));
}
