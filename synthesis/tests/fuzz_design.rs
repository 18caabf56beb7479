//! Fuzzing of the design-file front end (`lmi design FILE.toml`): mutated design files never
//! panic, in parsing and validation (`DesignFile::parse`) nor, for those that parse, in the
//! design itself (Theorems 1 and 2, the simulations' checks), run with a deadline.
//!
//! Inputs: `examples/mip.toml` and a one-degree-of-freedom design, mutated by a seeded
//! generator (reproducible): a number or an expression replaced by an extreme or malformed
//! one (NaN, ±inf, 1e308, 1e-320, huge integers, `1/0`, `sqrt(-1)`, `exp(1000)`, `r^1e9`,
//! unbalanced parentheses, strings where numbers go and back), a matrix row shortened or
//! duplicated, a line deleted or duplicated, a byte range deleted, the text truncated, random
//! printable characters inserted. Cases: `FUZZ_CASES` (default 3,000), of which the first
//! `FUZZ_DESIGNS` (default 60) that parse are also designed with a 0.3 s deadline; seed:
//! `FUZZ_SEED`. A case that panics is printed whole.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};
use synthesis::design::DesignFile;
use synthesis::theorem1::LmiOptions;

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// A one-degree-of-freedom design: `m q̈ + d q̇ + s q = u`, position and velocity measured.
const ONE_DOF: &str = r#"
M = [["k"]]
D = [[0.2]]
S = [[-1.0]]
B = [[1.0]]
F = [[0.001]]
Q = [[1.0, 0.0], [0.0, 1.0]]
R = [[1.0]]
C = [[1.0, 0.0], [0.0, 1.0]]
V = [[0.01, 0.0], [0.0, 0.01]]
W_F = "nominal_input"
[parameters.k]
nominal = 1.0
relative = 0.2
"#;

/// Replacements for a number or an expression.
const EXTREMES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "0",
    "-0.0",
    "99999999999999999999",
    "-9223372036854775808",
    "\"1/0\"",
    "\"0^-1\"",
    "\"sqrt(-1)\"",
    "\"exp(1000)\"",
    "\"r^1e9\"",
    "\"((\"",
    "\"k*\"",
    "\"\"",
    "\"nan\"",
    "\"1e400\"",
    "[]",
    "[[]]",
    "true",
    "\"x\"",
    "[[1.0, 2.0], [3.0]]",
];

/// A seeded xorshift generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Byte offsets of the number and string tokens of `src` (after `=`, `[`, `,` or a space).
fn tokens(src: &str) -> Vec<(usize, usize)> {
    let b = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == b'"' {
            let j = src[i + 1..].find('"').map_or(b.len(), |k| i + 2 + k);
            out.push((i, j));
            i = j;
        } else if c.is_ascii_digit() || c == b'-' {
            let j = i + src[i..]
                .find(|ch: char| !(ch.is_ascii_alphanumeric() || "+-.".contains(ch)))
                .unwrap_or(b.len() - i);
            out.push((i, j));
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    out
}

/// One mutation of `src`. Every cut is moved to a character boundary.
fn mutate(src: &str, rng: &mut Rng) -> String {
    let floor = |s: &str, mut k: usize| {
        k = k.min(s.len());
        while !s.is_char_boundary(k) {
            k -= 1;
        }
        k
    };
    let mut s = src.to_string();
    for _ in 0..1 + rng.below(3) {
        match rng.below(8) {
            0..=2 => {
                let t = tokens(&s);
                if let Some(&(a, b)) = t.get(rng.below(t.len())) {
                    let r = EXTREMES[rng.below(EXTREMES.len())];
                    s.replace_range(a..b, r);
                }
            }
            3 => {
                let lines: Vec<&str> = s.lines().collect();
                let k = rng.below(lines.len());
                let mut v: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                if v.is_empty() {
                    continue;
                }
                if rng.below(2) == 0 {
                    v.remove(k.min(v.len() - 1));
                } else if let Some(l) = v.get(k).cloned() {
                    v.insert(k, l);
                }
                s = v.join("\n");
            }
            4 => {
                // A matrix row shortened: drop one ", value" after a '['.
                let from = floor(&s, rng.below(s.len()));
                if let Some(p) = s[from..].find(", ").map(|k| from + k) {
                    let e = s[p + 2..].find([',', ']']).map_or(s.len(), |k| p + 2 + k);
                    s.replace_range(p..e, "");
                }
            }
            5 => {
                let a = floor(&s, rng.below(s.len()));
                let b = floor(&s, a + rng.below(40));
                s.replace_range(a..b, "");
            }
            6 => {
                let a = floor(&s, rng.below(s.len() + 1));
                s.truncate(a);
            }
            _ => {
                let a = floor(&s, rng.below(s.len() + 1));
                let junk: String = (0..1 + rng.below(6))
                    .map(|_| (b' ' + rng.below(95) as u8) as char)
                    .collect();
                s.insert_str(a, &junk);
            }
        }
    }
    s
}

#[test]
fn mutated_design_files_never_panic() {
    let cases = env_usize("FUZZ_CASES", 3_000);
    let designs = env_usize("FUZZ_DESIGNS", 60);
    let mut rng = Rng(env_usize("FUZZ_SEED", 0x5eed_de51) as u64 | 1);
    let mip = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/mip.toml"))
        .expect("examples/mip.toml");
    let bases = [mip.as_str(), ONE_DOF];
    // The unmutated bases parse (else the fuzz would test only the TOML reader).
    for b in bases {
        assert!(DesignFile::parse(b).is_ok());
    }
    let (mut parsed, mut designed, mut refused) = (0usize, 0usize, 0usize);
    for case in 0..cases {
        let src = mutate(bases[case % bases.len()], &mut rng);
        let outcome = catch_unwind(AssertUnwindSafe(|| DesignFile::parse(&src)));
        let file = match outcome {
            Err(_) => panic!("case {case}: DesignFile::parse panicked on:\n{src}"),
            Ok(Err(e)) => {
                // Errors name a place: a field or a line.
                let msg = e.to_string();
                assert!(!msg.is_empty(), "case {case}: empty message");
                refused += 1;
                continue;
            }
            Ok(Ok(f)) => f,
        };
        parsed += 1;
        if designed < designs {
            designed += 1;
            let options = LmiOptions {
                deadline: Some(Instant::now() + Duration::from_millis(300)),
                ..LmiOptions::default()
            };
            if catch_unwind(AssertUnwindSafe(|| file.design(&options))).is_err() {
                panic!("case {case}: the design panicked on:\n{src}");
            }
        }
    }
    eprintln!(
        "{cases} mutated design files: {refused} refused with an error, {parsed} parsed, {designed} of them designed"
    );
    assert!(
        refused > 0 && parsed > 0,
        "the mutations test both outcomes"
    );
}
