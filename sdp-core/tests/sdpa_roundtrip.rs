//! Property tests of the SDPA reader and writer: exact round trips of random problems, and
//! fuzzing (random bytes, token soup, mutations of valid files) showing the reader never
//! panics and that whatever it accepts round-trips.

use proptest::prelude::*;
use sdp_core::sdpa::{read_str, write_string};
use sdp_core::{Block, Problem, ProblemBuilder};

/// `n` cases, times `FUZZ_SCALE` (default 1) for a big run:
/// `FUZZ_SCALE=50 cargo test --release -p sdp-core --test sdpa_roundtrip`.
fn cases(n: u32) -> u32 {
    let scale: u32 = std::env::var("FUZZ_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    n.saturating_mul(scale.max(1))
}

/// Finite nonzero-or-zero floats of every magnitude, plus "nice" decimals.
fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO,
        (-1000i32..1000).prop_map(|k| f64::from(k) / 8.0),
        (-1.0e3f64..1.0e3),
    ]
}

fn block() -> impl Strategy<Value = Block> {
    prop_oneof![
        (1usize..7).prop_map(Block::Psd),
        (1usize..7).prop_map(Block::Diag)
    ]
}

/// A random problem: 1–4 blocks, 0–5 variables, up to 30 random entries.
fn problem() -> impl Strategy<Value = Problem> {
    (prop::collection::vec(block(), 1..5), 0usize..6).prop_flat_map(|(blocks, m)| {
        let nb = blocks.len();
        let entry = (0..=m, 0..nb, 0usize..7, 0usize..7, value());
        (
            Just(blocks),
            prop::collection::vec(value(), m),
            prop::collection::vec(entry, 0..30),
        )
            // Duplicate entries are summed, and two huge ones can overflow: `build` rejects
            // those (NonFiniteEntry), so they are not problems to round-trip.
            .prop_filter_map("entries summing to ±inf", |(blocks, c, entries)| {
                let m = c.len();
                let mut b = ProblemBuilder::new(blocks.clone(), m);
                for (k, v) in c.into_iter().enumerate() {
                    b.set_objective(k, v).unwrap();
                }
                for (mat, blk, i, j, v) in entries {
                    let n = blocks[blk].dim();
                    let (i, j) = (i % n, j % n);
                    let j = if blocks[blk].is_diag() { i } else { j };
                    b.add_entry(mat, blk, i, j, v).unwrap();
                }
                b.build().ok()
            })
    })
}

/// A valid file with punctuation, comments, a split c vector and lower-triangle entries.
const BASE: &str = "\"mutation base\n* second comment\n3 = mDIM\n3\n{3, -2, 2}\n{1.0e+00, -2.5,\n +3}\n0 1 1 1 1.0\n0 1 2 1 -1E-6\n1 1 1 1 1\n1 1 2 2 1\n1 2 1 1 2.5\n2 3 1 2 (0.5)\n3 1 3 3 7\n3 2 2 2 -1\n2 1 3 1 1e-300\n";

fn soup_token() -> impl Strategy<Value = String> {
    prop_oneof![
        (-5i64..40).prop_map(|k| k.to_string()),
        any::<i64>().prop_map(|k| k.to_string()),
        value().prop_map(|v| format!("{v:e}")),
        value().prop_map(|v| format!("{v}")),
        prop::sample::select(vec![
            "{",
            "}",
            "(",
            ")",
            ",",
            "\n",
            "\n",
            "\n",
            " ",
            "\t",
            "\r\n",
            "\"",
            "*",
            "=",
            "+",
            "-",
            ".",
            "e",
            "1e",
            "1e999",
            "-1e999",
            "nan",
            "inf",
            "-inf",
            "NaN",
            "abc",
            "1D-3",
            "0x1",
            "9999999999",
            "10000000",
            "99999999999999999999999",
            "-9223372036854775808",
            "1.5",
            "2.0",
            "0",
            "-0",
            "+3",
            "é",
            "\u{0}",
        ])
        .prop_map(String::from),
    ]
}

/// The whitespace/punctuation-delimited pieces of `BASE`, keeping the separators.
fn base_pieces() -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for ch in BASE.chars() {
        if ch.is_whitespace() || "{}(),".contains(ch) {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            out.push(ch.to_string());
        } else {
            cur.push(ch);
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

#[derive(Clone, Debug)]
enum Mutation {
    Delete(usize),
    Duplicate(usize),
    Replace(usize, String),
    Insert(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Delete),
        any::<usize>().prop_map(Mutation::Duplicate),
        (any::<usize>(), soup_token()).prop_map(|(k, t)| Mutation::Replace(k, t)),
        (any::<usize>(), soup_token()).prop_map(|(k, t)| Mutation::Insert(k, t)),
    ]
}

fn apply(mut pieces: Vec<String>, mutations: &[Mutation]) -> String {
    for m in mutations {
        let n = pieces.len();
        match m {
            Mutation::Delete(k) if n > 0 => {
                pieces.remove(k % n);
            }
            Mutation::Duplicate(k) if n > 0 => {
                let t = pieces[k % n].clone();
                pieces.insert(k % n, t);
            }
            Mutation::Replace(k, t) if n > 0 => pieces[k % n] = t.clone(),
            Mutation::Insert(k, t) => pieces.insert(k % (n + 1), t.clone()),
            _ => {}
        }
    }
    pieces.concat()
}

/// The reader must not panic; anything it accepts must round-trip exactly.
fn check_total(text: &str) -> Result<(), TestCaseError> {
    if let Ok(p) = read_str(text) {
        let again = read_str(&write_string(&p));
        prop_assert_eq!(
            again.as_ref(),
            Ok(&p),
            "accepted input did not round-trip: {:?}",
            text
        );
    }
    Ok(())
}

#[test]
fn base_file_is_valid() {
    let p = read_str(BASE).unwrap();
    assert_eq!(p.num_vars(), 3);
    assert_eq!(p.blocks(), &[Block::Psd(3), Block::Diag(2), Block::Psd(2)]);
    assert_eq!(p.c(), &[1.0, -2.5, 3.0]);
    assert_eq!(apply(base_pieces(), &[]), BASE);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(2000)))]

    #[test]
    fn write_then_read_is_identity(p in problem()) {
        let text = write_string(&p);
        prop_assert_eq!(read_str(&text), Ok(p));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(8000), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        check_total(&String::from_utf8_lossy(&bytes))?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(8000), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn token_soup_never_panics(tokens in prop::collection::vec(soup_token(), 0..80),
                               seps in prop::collection::vec(prop::sample::select(vec![" ", "\n", ",", ""]), 80)) {
        let mut text = String::new();
        for (t, s) in tokens.iter().zip(&seps) {
            text.push_str(t);
            text.push_str(s);
        }
        check_total(&text)?;
    }

    #[test]
    fn header_shaped_soup_never_panics(m in -2i64..12, nb in -1i64..5,
                                       tokens in prop::collection::vec(soup_token(), 0..60)) {
        let text = format!("{m}\n{nb}\n{}", tokens.join(" "));
        check_total(&text)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(10000), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_valid_files_never_panic(mutations in prop::collection::vec(mutation(), 1..6)) {
        check_total(&apply(base_pieces(), &mutations))?;
    }

    #[test]
    fn mutated_random_problems_never_panic(p in problem(), mutations in prop::collection::vec(mutation(), 1..4)) {
        let text = write_string(&p);
        let pieces: Vec<String> = text.split_inclusive([' ', '\n']).map(String::from).collect();
        check_total(&apply(pieces, &mutations))?;
    }
}

#[test]
fn error_messages_name_the_line() {
    let cases: &[(&str, &str)] = &[
        ("1\n1\n2\n1.0\n1 1 1 1\n", "line 5: "),
        (
            "\"c\n\"c\n1\n1\n2\n1.0\n1 1 1 1 1\n\n1 1 2 2 x\n",
            "line 9: value `x`",
        ),
        (
            "1\n1\n2\n1.0\n1 1 3 1 1\n",
            "line 5: entry (3, 1) outside block 1 of size 2×2",
        ),
        ("1\n1\n0\n", "line 3: block size 0"),
        ("1\n1\n2\n\n\nnan\n", "line 6: c1 `nan` is NaN or infinite"),
        ("2\n1\n2\n1\n", "line 4: unexpected end of file"),
        (
            "1\n1\n-2\n1\n1 1 1 2 1\n",
            "line 5: F1, block 1: entry (1, 2) is off the diagonal",
        ),
    ];
    for (text, want) in cases {
        let e = read_str(text).unwrap_err().to_string();
        assert!(
            e.starts_with(want),
            "{text:?}: got {e:?}, want prefix {want:?}"
        );
    }
}
