//! Reading and writing SDPA sparse files (`.dat-s`).
//!
//! The format (SDPA, CSDP and SDPLIB all use it) describes the pair of the
//! [`problem`](crate::problem) module:
//!
//! ```text
//! "optional comment lines, starting with a double quote or a star
//! 2                 m, the number of variables
//! 2                 nblocks
//! 2 -3              block sizes; a negative size is a diagonal (LP) block
//! 1.0 -2.5          c (m numbers, may span several lines)
//! 0 1 1 2 -1.0      entry lines: matno blkno i j value (1-based; matno 0 is F0)
//! 1 1 1 1 1.0
//! 2 2 3 3 1e-3
//! ```
//!
//! What the reader accepts, and how it decides the unclear cases:
//!
//! * The characters `{ } ( ) ,` count as white space anywhere, as in SDPA.
//! * A `"`, `*` or `=` starts a comment running to the end of its line, at the start of a
//!   line (the usual title lines) or after data (SDPA's own examples write `2 = mDIM`).
//!   These characters never occur in a number, so this is unambiguous.
//! * The header (m, nblocks, block sizes, c) is a stream of numbers that may be spread over
//!   lines in any way, but the c vector must end at the end of a line: the entry lines follow
//!   on lines of their own. A c vector with a missing or extra number is therefore reported at
//!   the line where the entries start, instead of silently shifting every entry.
//! * Every entry line has exactly the five fields `matno blkno i j value`; more or fewer is an
//!   error naming the line (trailing *comments* after a comment character are fine). SDPLIB
//!   has no trailing text, and a stray sixth number usually means two lines were merged.
//! * Integers may be written `3`, `+3` or as an integral float (`3.0`, `3e0`); numbers follow
//!   Rust's float syntax (`1.0e+00`, `-1E-6`, `.5`) plus Fortran's `1.0D+00`. NaN and infinite
//!   values (including overflowing literals such as `1e999`) are rejected.
//! * Entries with `i > j` are taken as `(j, i)` (the matrices are symmetric), duplicates are
//!   summed and zeros dropped, as [`ProblemBuilder`] does.
//! * No input makes the reader allocate more than a small multiple of the input's length:
//!   the variables are allocated only after all `m` objective coefficients have been read,
//!   and m, nblocks and the total block order are capped at [`MAX_DECLARED`].
//!
//! The writer prints every number in Rust's shortest round-trip exponent form, so
//! `read_str(&write_string(&p)) == Ok(p)` exactly.
//!
//! ```
//! use sdp_core::sdpa;
//! let p = sdpa::read_str("1\n1\n2\n1.0\n1 1 1 1 1\n1 1 2 2 1\n0 1 1 2 -1\n").unwrap();
//! assert_eq!(p.num_vars(), 1);
//! assert_eq!(sdpa::read_str(&sdpa::write_string(&p)).unwrap(), p);
//! let e = sdpa::read_str("1\n1\n2\n1.0\n1 1 1 1\n").unwrap_err();
//! assert_eq!(e.to_string(), "line 5: expected 5 fields `matno blkno i j value`, found 4");
//! ```

use crate::problem::{Block, Problem, ProblemBuilder};
use std::fmt::Write as _;
use std::path::Path;

pub use crate::error::SdpaError;

/// The largest m, nblocks or total block order (sum of |block sizes|) the reader accepts.
pub const MAX_DECLARED: u64 = 10_000_000;

/// Parses an SDPA sparse file held in a string. See the [module documentation](self) for the
/// exact format accepted. Never panics.
pub fn read_str(text: &str) -> Result<Problem, SdpaError> {
    Reader::new(text).read()
}

/// Reads and parses an SDPA sparse file, holding at most half the memory available
/// ([`crate::memory::available_memory`]) of text ([`read_file_within`] with that limit;
/// 8 GiB where it is not known).
pub fn read_file(path: &Path) -> Result<Problem, SdpaError> {
    let limit = crate::memory::available_memory().map_or(8 << 30, |b| b / 2);
    read_file_within(path, limit)
}

/// Reads and parses an SDPA sparse file of at most `max_bytes` bytes.
///
/// The file is read in pieces of up to [`READ_PIECE`] bytes, and reading stops at the first
/// byte that cannot be in a text file ([`SdpaError::NotText`]: a NUL byte or invalid
/// UTF-8, naming the line) or past `max_bytes` ([`SdpaError::TooLong`]). So a binary file
/// or a device (`/dev/zero`, `/dev/urandom`) is refused after one piece instead of being
/// read until memory runs out, and an endless stream (a pipe) stops at the limit.
///
/// ```
/// let path = std::env::temp_dir().join(format!("read-within-{}.dat-s", std::process::id()));
/// std::fs::write(&path, "1\n1\n1\n1.0\n1 1 1 1 1.0\n").unwrap();
/// let p = sdp_core::sdpa::read_file_within(&path, 1 << 20).unwrap();
/// assert_eq!(p.num_vars(), 1);
/// let e = sdp_core::sdpa::read_file_within(&path, 8).unwrap_err();
/// assert!(e.to_string().contains("longer than 8 bytes"), "{e}");
/// std::fs::remove_file(&path).unwrap();
/// ```
pub fn read_file_within(path: &Path, max_bytes: u64) -> Result<Problem, SdpaError> {
    read_file_until(path, max_bytes, None)
}

/// [`read_file_within`], stopped with [`SdpaError::TimeLimit`] once `deadline` has passed
/// (`None`: no deadline). The clock is read after each piece of [`READ_PIECE`] bytes and
/// every [`DEADLINE_LINES`] entry lines or header numbers, so a stop comes within about a millisecond of the
/// deadline (a 17 MB file takes about 0.12 s to read and parse). `lmi solve --time-limit`
/// reads with its limit's deadline: the limit bounds the whole command.
///
/// ```
/// let path = std::env::temp_dir().join(format!("read-until-{}.dat-s", std::process::id()));
/// std::fs::write(&path, "1\n1\n1\n1.0\n1 1 1 1 1.0\n").unwrap();
/// let soon = std::time::Instant::now() + std::time::Duration::from_secs(3600);
/// assert!(sdp_core::sdpa::read_file_until(&path, 1 << 20, Some(soon)).is_ok());
/// let passed = std::time::Instant::now();
/// let e = sdp_core::sdpa::read_file_until(&path, 1 << 20, Some(passed)).unwrap_err();
/// assert!(matches!(e, sdp_core::sdpa::SdpaError::TimeLimit { .. }), "{e}");
/// std::fs::remove_file(&path).unwrap();
/// ```
pub fn read_file_until(
    path: &Path,
    max_bytes: u64,
    deadline: Option<std::time::Instant>,
) -> Result<Problem, SdpaError> {
    let text = read_text(path, max_bytes, deadline)?;
    let mut reader = Reader::new(&text);
    reader.deadline = deadline;
    reader.read()
}

/// Entry lines (or header numbers) read between two looks at the clock in
/// [`read_file_until`] (a few milliseconds of parsing).
pub const DEADLINE_LINES: usize = 1 << 16;

/// The text of a file of at most `max_bytes` bytes, read as [`read_file_within`] reads an
/// SDPA file: in pieces, refused at the first byte that is not text
/// ([`SdpaError::NotText`]) or past the limit ([`SdpaError::TooLong`]). For other text
/// inputs too (`lmi design` reads its TOML files with it).
pub fn read_text_within(path: &Path, max_bytes: u64) -> Result<String, SdpaError> {
    read_text(path, max_bytes, None)
}

/// [`read_text_within`], stopped with [`SdpaError::TimeLimit`] once `deadline` has passed
/// (looked at after each piece).
fn read_text(
    path: &Path,
    max_bytes: u64,
    deadline: Option<std::time::Instant>,
) -> Result<String, SdpaError> {
    use std::io::Read;
    if deadline.is_some_and(|t| std::time::Instant::now() >= t) {
        return Err(SdpaError::TimeLimit {
            stage: "reading the file, before its first byte".into(),
        });
    }
    let io = |e: std::io::Error| SdpaError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    // A regular file's length sizes the buffer (at most one piece beyond the limit's reach):
    // without it `read_to_end` starts with 32-byte probes and grows by doubling, 14 reads
    // and as many copies for infp1's 181 kB. A device or a pipe reports 0 and grows as
    // before.
    let hint = file
        .metadata()
        .map_or(0, |m| m.len())
        .min(max_bytes.saturating_add(1))
        .min(usize::MAX as u64) as usize;
    let mut bytes: Vec<u8> = Vec::new();
    // One byte more, so that the read that finds the end needs no growth.
    let _ = bytes.try_reserve_exact(hint.saturating_add(1));
    // Bytes checked so far (valid UTF-8 without NUL).
    let mut checked = 0usize;
    loop {
        let room = max_bytes.saturating_sub(bytes.len() as u64);
        // One byte beyond the limit tells a file of exactly `max_bytes` from a longer one.
        let want = (READ_PIECE as u64).min(room.saturating_add(1)) as usize;
        // Appended without zero-filling: a 2 kB file takes a 2 kB buffer.
        let got = (&mut file)
            .take(want as u64)
            .read_to_end(&mut bytes)
            .map_err(io)?;
        if bytes.len() as u64 > max_bytes {
            return Err(SdpaError::TooLong {
                path: path.to_path_buf(),
                limit: max_bytes,
            });
        }
        let at_end = got == 0;
        // Check the new bytes (a UTF-8 sequence cut by the piece's end waits for the next).
        let fresh = &bytes[checked..];
        let (valid, bad) = match std::str::from_utf8(fresh) {
            Ok(_) => (fresh.len(), None),
            Err(e) => match e.error_len() {
                Some(_) => (e.valid_up_to(), Some("invalid UTF-8")),
                None if at_end => (e.valid_up_to(), Some("invalid UTF-8")),
                None => (e.valid_up_to(), None),
            },
        };
        // (`contains` is `memchr`; the position only when there is one.)
        let nul = if fresh[..valid].contains(&0) {
            fresh[..valid].iter().position(|&b| b == 0)
        } else {
            None
        };
        let (valid, bad) = match nul {
            Some(k) => (k, Some("a NUL byte")),
            None => (valid, bad),
        };
        checked += valid;
        if let Some(what) = bad {
            // (The lines are counted on this path only: a pass over the text.)
            let line = 1 + bytes[..checked].iter().filter(|&&b| b == b'\n').count();
            return Err(SdpaError::NotText {
                line,
                offset: checked as u64,
                what: what.to_string(),
            });
        }
        if at_end {
            break;
        }
        if deadline.is_some_and(|t| std::time::Instant::now() >= t) {
            // (The bytes, not the lines: counting 100 MB of lines took 30 ms.)
            return Err(SdpaError::TimeLimit {
                stage: format!("reading the file, after {} bytes", bytes.len()),
            });
        }
    }
    // Every byte was checked to be UTF-8 above.
    String::from_utf8(bytes).map_err(|e| SdpaError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// The size of the pieces [`read_file_within`] reads.
pub const READ_PIECE: usize = 1 << 20;

/// Writes `p` in SDPA sparse format, every number at full precision so that reading the
/// result gives back `p` exactly.
pub fn write_string(p: &Problem) -> String {
    let mut s = String::with_capacity(64 + 40 * p.nnz() + 24 * p.num_vars());
    // Writing to a String cannot fail; the results are ignored.
    let _ = writeln!(
        s,
        "\"SDPA sparse format written by sdp-core: m = {}, nblocks = {}",
        p.num_vars(),
        p.blocks().len()
    );
    let _ = writeln!(s, "{}", p.num_vars());
    let _ = writeln!(s, "{}", p.blocks().len());
    let sizes: Vec<String> = p
        .blocks()
        .iter()
        .map(|b| b.sdpa_size().to_string())
        .collect();
    let _ = writeln!(s, "{}", sizes.join(" "));
    let c: Vec<String> = p.c().iter().map(|v| format!("{v:e}")).collect();
    let _ = writeln!(s, "{}", c.join(" "));
    for matrix in 0..=p.num_vars() {
        for e in p.entries(matrix) {
            let _ = writeln!(
                s,
                "{} {} {} {} {:e}",
                matrix,
                e.block + 1,
                e.row + 1,
                e.col + 1,
                e.value
            );
        }
    }
    s
}

/// Writes `p` to `path` in SDPA sparse format (see [`write_string`]).
pub fn write_file(p: &Problem, path: &Path) -> Result<(), SdpaError> {
    std::fs::write(path, write_string(p)).map_err(|e| SdpaError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

fn is_separator(c: char) -> bool {
    c.is_whitespace() || matches!(c, '{' | '}' | '(' | ')' | ',')
}

/// Whether `c` starts a comment (the rest of the line).
fn is_comment(c: char) -> bool {
    matches!(c, '"' | '*' | '=')
}

/// [`next_token`]'s classes of bytes: part of a token, an ASCII separator ([`is_separator`]:
/// `char::is_whitespace` holds for six ASCII characters, space, tab, line feed, vertical
/// tab, form feed and carriage return, besides `{ } ( ) ,`), a comment character (`"`, `*`,
/// `=`: the rest of the line is a comment) and a byte of a non-ASCII character.
const TOKEN: u8 = 0;
const SEPARATOR: u8 = 1;
const COMMENT: u8 = 2;
const NON_ASCII: u8 = 3;

/// The class of each byte (see [`TOKEN`]).
const CLASS: [u8; 256] = {
    let mut t = [TOKEN; 256];
    let mut b = 0x80;
    while b < 256 {
        t[b] = NON_ASCII;
        b += 1;
    }
    let separators = [
        b' ', b'\t', b'\n', 0x0B, 0x0C, b'\r', b'{', b'}', b'(', b')', b',',
    ];
    let mut k = 0;
    while k < separators.len() {
        t[separators[k] as usize] = SEPARATOR;
        k += 1;
    }
    t[b'"' as usize] = COMMENT;
    t[b'*' as usize] = COMMENT;
    t[b'=' as usize] = COMMENT;
    t
};

/// The next token of `rest` before a comment, advancing `rest` (to the empty string at a
/// comment): by a table of byte classes while the text is ASCII (a separator or comment
/// character found there is a character boundary), else by characters
/// ([`next_token_chars`], which also knows the non-ASCII white space). Measured 2026-12-18
/// (callgrind, SDPLIB's infp1, 181 kB): the reading took 15.8 M instructions with the
/// comment stripped by `str::find` first and the bytes classified by `matches!`, 31 % of
/// the `lmi solve` process.
fn next_token<'a>(rest: &mut &'a str) -> Option<&'a str> {
    let b = rest.as_bytes();
    let mut i = 0;
    while i < b.len() && CLASS[b[i] as usize] == SEPARATOR {
        i += 1;
    }
    if i == b.len() || CLASS[b[i] as usize] == COMMENT {
        *rest = "";
        return None;
    }
    let start = i;
    while i < b.len() && CLASS[b[i] as usize] == TOKEN {
        i += 1;
    }
    if i < b.len() && CLASS[b[i] as usize] == NON_ASCII {
        return next_token_chars(rest);
    }
    let (token, tail) = (&rest[start..i], &rest[i..]);
    *rest = tail;
    Some(token)
}

/// [`next_token`] by characters: a token ends at a separator or a comment character, and a
/// comment character where a token would start ends the line. (Only the token is scanned,
/// not the rest of the line, so a long line of tokens next to non-ASCII separators is read
/// in linear time.)
fn next_token_chars<'a>(rest: &mut &'a str) -> Option<&'a str> {
    let s = rest.trim_start_matches(is_separator);
    if s.is_empty() || s.starts_with(is_comment) {
        *rest = "";
        return None;
    }
    let end = s
        .find(|c| is_separator(c) || is_comment(c))
        .unwrap_or(s.len());
    let (token, tail) = s.split_at(end);
    *rest = tail;
    Some(token)
}

/// A lazy tokenizer over the lines of the input (no allocation proportional to the input).
struct Reader<'a> {
    text: &'a str,
    /// Where the next line starts in `text` (`text.len() + 1` once the last line, the
    /// piece after the last line feed, has been read: as `str::split('\n')`).
    next: usize,
    /// 1-based number of the current line (0 before the first).
    line: usize,
    /// The unread rest of the current line (its comment, if any, included: [`next_token`]
    /// stops there).
    rest: &'a str,
    /// When to stop with [`SdpaError::TimeLimit`] (see [`read_file_until`]).
    deadline: Option<std::time::Instant>,
}

impl<'a> Reader<'a> {
    fn new(text: &'a str) -> Self {
        Reader {
            text,
            next: 0,
            line: 0,
            rest: "",
            deadline: None,
        }
    }

    /// The next token of the stream with its line, crossing line breaks.
    fn token(&mut self) -> Option<(usize, &'a str)> {
        loop {
            if let Some(t) = next_token(&mut self.rest) {
                return Some((self.line, t));
            }
            let l = self.raw_line()?;
            self.line += 1;
            self.rest = l;
        }
    }

    /// The next line's text (the pieces of `str::split('\n')`), found by a byte loop: for
    /// the short lines of SDPA files it costs a third of `split`'s searcher (infp1: 1.1 M of
    /// the reading's 9.2 M instructions before).
    #[inline]
    fn raw_line(&mut self) -> Option<&'a str> {
        let start = self.next;
        if start > self.text.len() {
            return None;
        }
        let len = self.text.as_bytes()[start..]
            .iter()
            .position(|&b| b == b'\n')
            .unwrap_or(self.text.len() - start);
        self.next = start + len + 1;
        // A line feed is a character boundary.
        Some(&self.text[start..start + len])
    }

    /// Moves to the next line and returns its number and text (comment included).
    fn next_line(&mut self) -> Option<(usize, &'a str)> {
        let l = self.raw_line()?;
        self.line += 1;
        self.rest = "";
        Some((self.line, l))
    }

    /// [`SdpaError::TimeLimit`] when the deadline has passed; the clock is read at the
    /// `k`-th item of each part (`what`) only every [`DEADLINE_LINES`] items.
    fn clock(&self, k: usize, line: usize, what: &str) -> Result<(), SdpaError> {
        if k % DEADLINE_LINES == DEADLINE_LINES - 1
            && self
                .deadline
                .is_some_and(|t| std::time::Instant::now() >= t)
        {
            return Err(SdpaError::TimeLimit {
                stage: format!("parsing {what}, at line {line}"),
            });
        }
        Ok(())
    }

    fn eof_line(&self) -> usize {
        self.text.lines().count().max(1)
    }

    fn truncated(&self, expected: impl Into<String>) -> SdpaError {
        SdpaError::Truncated {
            line: self.eof_line(),
            expected: expected.into(),
        }
    }

    fn header_int(&mut self, what: &str) -> Result<(usize, i64), SdpaError> {
        let Some((line, tok)) = self.token() else {
            return Err(self.truncated(what.to_string()));
        };
        Ok((line, parse_int(tok, line, what)?))
    }

    fn read(mut self) -> Result<Problem, SdpaError> {
        let (line, m) = self.header_int("m (the number of variables)")?;
        let m = check_count(m, line, "m", 0)?;

        let (line, nblocks) = self.header_int("nblocks (the number of blocks)")?;
        let nblocks = check_count(nblocks, line, "nblocks", 1)?;

        let mut blocks = Vec::new();
        let mut total: u64 = 0;
        for k in 0..nblocks {
            let Some((line, tok)) = self.token() else {
                return Err(self.truncated(format!("{nblocks} block sizes, found {k}")));
            };
            self.clock(k, line, "the block sizes")?;
            let size = parse_int(tok, line, "block size")?;
            if size == 0 {
                return Err(SdpaError::ZeroBlockSize { line, block: k + 1 });
            }
            let n = size.unsigned_abs();
            total = total.saturating_add(n);
            if total > MAX_DECLARED {
                return Err(SdpaError::TooLarge {
                    line,
                    what: "total block size".into(),
                    value: total.into(),
                    limit: MAX_DECLARED.into(),
                });
            }
            // n ≤ MAX_DECLARED fits in usize on every supported target.
            let n = n as usize;
            blocks.push(if size > 0 {
                Block::Psd(n)
            } else {
                Block::Diag(n)
            });
        }

        let mut c = Vec::new();
        let mut c_end_line = self.line;
        for k in 0..m {
            let Some((line, tok)) = self.token() else {
                return Err(self.truncated(format!("the c vector of m = {m} numbers, found {k}")));
            };
            self.clock(k, line, "the c vector")?;
            c.push(parse_f64(tok, line, &format!("c{}", k + 1))?);
            c_end_line = line;
        }
        if let Some(extra) = next_token(&mut self.rest) {
            return Err(SdpaError::Expected {
                line: c_end_line,
                expected: format!(
                    "the c vector (m = {m} numbers) to end at the end of a line \
                     (a missing or extra c entry?)"
                ),
                found: format!("`{extra}` after it"),
            });
        }

        let mut builder = ProblemBuilder::new(blocks.clone(), m);
        for (k, &v) in c.iter().enumerate() {
            builder
                .set_objective(k, v)
                .map_err(|source| SdpaError::Problem {
                    line: c_end_line,
                    source,
                })?;
        }
        drop(c);

        let mut k = 0usize;
        while let Some((line, mut rest)) = self.next_line() {
            self.clock(k, line, "the entries")?;
            k += 1;
            if let Some((ints, value)) = plain_entry(rest) {
                let value = parse_f64(value, line, "value")?;
                Self::entry_values(&mut builder, &blocks, line, ints, value)?;
                continue;
            }
            let mut fields = [""; 5];
            let mut count = 0usize;
            while let Some(t) = next_token(&mut rest) {
                if count < 5 {
                    fields[count] = t;
                }
                count += 1;
            }
            if count == 0 {
                continue;
            }
            if count != 5 {
                return Err(SdpaError::Expected {
                    line,
                    expected: "5 fields `matno blkno i j value`".into(),
                    found: count.to_string(),
                });
            }
            Self::entry(&mut builder, &blocks, line, fields)?;
        }
        // (The line count only on the error path: it is a pass over the whole text.)
        let built = builder
            .build_until(&mut crate::clock::Clock::new(self.deadline))
            .map_err(|source| SdpaError::Problem {
                line: self.eof_line(),
                source,
            })?;
        built.ok_or_else(|| SdpaError::TimeLimit {
            stage: "sorting the entries, after the last line".into(),
        })
    }

    fn entry(
        builder: &mut ProblemBuilder,
        blocks: &[Block],
        line: usize,
        fields: [&str; 5],
    ) -> Result<(), SdpaError> {
        let matno = parse_int(fields[0], line, "matno")?;
        let blkno = parse_int(fields[1], line, "blkno")?;
        let i = parse_int(fields[2], line, "i")?;
        let j = parse_int(fields[3], line, "j")?;
        let value = parse_f64(fields[4], line, "value")?;
        Self::entry_values(builder, blocks, line, [matno, blkno, i, j], value)
    }

    /// [`Reader::entry`] once its fields are read: `[matno, blkno, i, j]` and the value.
    fn entry_values(
        builder: &mut ProblemBuilder,
        blocks: &[Block],
        line: usize,
        [matno, blkno, i, j]: [i64; 4],
        value: f64,
    ) -> Result<(), SdpaError> {
        let m = builder.num_vars();
        if matno < 0 || matno as u64 > m as u64 {
            return Err(SdpaError::OutOfRange {
                line,
                what: "matno".into(),
                value: matno,
                expected: format!("0..={m}: F0 and F1..F{m}"),
            });
        }
        let nblocks = blocks.len();
        if blkno < 1 || blkno as u64 > nblocks as u64 {
            return Err(SdpaError::BlockIndex {
                line,
                block: blkno,
                nblocks,
            });
        }
        let block = (blkno - 1) as usize;
        let size = blocks[block].dim();
        if i < 1 || j < 1 || i as u64 > size as u64 || j as u64 > size as u64 {
            return Err(SdpaError::EntryOutside {
                line,
                block: block + 1,
                row: i,
                col: j,
                size,
            });
        }
        builder
            .add_entry(
                matno as usize,
                block,
                (i - 1) as usize,
                (j - 1) as usize,
                value,
            )
            .map_err(|source| SdpaError::Problem { line, source })
    }
}

/// The common entry line, read in one pass: four unsigned decimal integers of at most
/// [`PLAIN_DIGITS`] digits and a fifth token, separated by ASCII separators, nothing else
/// (no comment, no sign, no non-ASCII byte); `None` for any other line, which the general
/// tokenizer ([`next_token`]) then reads. What it returns is what the general path would
/// find: `str::parse::<i64>` of those digits and the fifth token itself (parsed by the same
/// [`parse_f64`]).
///
/// With it, the byte loop of [`Reader::raw_line`] and the counting sort of columnwise lists
/// (`problem::sort_by_position`), reading the 26 SDPLIB files took 9.9 ms instead of 16.0
/// (criterion `reference_suite -- sdplib_read`, 2026-12-21, AMD EPYC Zen 3, 2-core KVM):
/// infp1 (181 kB, 5,115 entry lines) 0.64 instead of 1.11 ms, control5 3.5 instead of 5.8;
/// `lmi solve` on infp1 0.89 and on infd1 0.93 of its process time. Its largest cost is
/// now `str::parse::<f64>` of the values (about 370 instructions for SDPLIB's 19 digits).
#[inline]
fn plain_entry(line: &str) -> Option<([i64; 4], &str)> {
    let b = line.as_bytes();
    let mut at = 0usize;
    let mut ints = [0i64; 4];
    for v in &mut ints {
        while at < b.len() && CLASS[b[at] as usize] == SEPARATOR {
            at += 1;
        }
        let start = at;
        let mut n = 0i64;
        while at < b.len() && b[at].is_ascii_digit() {
            n = 10 * n + i64::from(b[at] - b'0');
            at += 1;
        }
        // A digit run ends at a separator (not at the line's end: a fifth token follows).
        if at == start || at - start > PLAIN_DIGITS || at == b.len() {
            return None;
        }
        if CLASS[b[at] as usize] != SEPARATOR {
            return None;
        }
        *v = n;
    }
    while at < b.len() && CLASS[b[at] as usize] == SEPARATOR {
        at += 1;
    }
    let start = at;
    while at < b.len() && CLASS[b[at] as usize] == TOKEN {
        at += 1;
    }
    let value = &line[start..at];
    while at < b.len() && CLASS[b[at] as usize] == SEPARATOR {
        at += 1;
    }
    (!value.is_empty() && at == b.len()).then_some((ints, value))
}

/// The most digits [`plain_entry`] reads as an integer (far below `i64`'s 18).
const PLAIN_DIGITS: usize = 15;

/// `value` as a count ≥ `min`, capped at [`MAX_DECLARED`].
fn check_count(value: i64, line: usize, what: &str, min: i64) -> Result<usize, SdpaError> {
    if value < min {
        return Err(SdpaError::OutOfRange {
            line,
            what: what.into(),
            value,
            expected: if min == 0 {
                "must be nonnegative".into()
            } else {
                format!("must be at least {min}")
            },
        });
    }
    if value as u64 > MAX_DECLARED {
        return Err(SdpaError::TooLarge {
            line,
            what: what.into(),
            value: value as u128,
            limit: MAX_DECLARED.into(),
        });
    }
    Ok(value as usize)
}

fn parse_float_syntax(tok: &str) -> Option<f64> {
    if let Ok(v) = tok.parse::<f64>() {
        return Some(v);
    }
    if tok.contains(['d', 'D']) {
        return tok.replace(['d', 'D'], "e").parse::<f64>().ok();
    }
    None
}

fn parse_f64(tok: &str, line: usize, what: &str) -> Result<f64, SdpaError> {
    match parse_float_syntax(tok) {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(SdpaError::NonFinite {
            line,
            what: what.into(),
            token: tok.into(),
        }),
        None => Err(SdpaError::NotANumber {
            line,
            what: what.into(),
            token: tok.into(),
        }),
    }
}

fn parse_int(tok: &str, line: usize, what: &str) -> Result<i64, SdpaError> {
    if let Ok(v) = tok.parse::<i64>() {
        return Ok(v);
    }
    const LIMIT: f64 = 9.0e15; // below 2^53: every integer is exact
    match parse_float_syntax(tok) {
        Some(v) if v.is_finite() && v.fract() == 0.0 && v.abs() <= LIMIT => Ok(v as i64),
        _ => Err(SdpaError::NotAnInteger {
            line,
            what: what.into(),
            token: tok.into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ProblemError;
    use crate::problem::Entry;

    const SMALL: &str = "\"a comment\n* another\n2\n2\n2 -3\n1.0 -2.5\n0 1 1 2 -1.0\n1 1 1 1 1.0\n1 1 2 2 1\n2 2 3 3 1e-3\n";

    fn err(text: &str) -> String {
        read_str(text).unwrap_err().to_string()
    }

    #[test]
    fn reads_a_small_file() {
        let p = read_str(SMALL).unwrap();
        assert_eq!(p.num_vars(), 2);
        assert_eq!(p.blocks(), &[Block::Psd(2), Block::Diag(3)]);
        assert_eq!(p.c(), &[1.0, -2.5]);
        assert_eq!(
            p.entries(0),
            &[Entry {
                block: 0,
                row: 0,
                col: 1,
                value: -1.0
            }]
        );
        assert_eq!(p.entries(1).len(), 2);
        assert_eq!(
            p.entries(2),
            &[Entry {
                block: 1,
                row: 2,
                col: 2,
                value: 1e-3
            }]
        );
    }

    /// The byte tokenizer gives the tokens of the character one, ASCII or not: every
    /// separator kind, non-ASCII white space (no-break space, em space, next line) before,
    /// inside and after tokens, and non-ASCII letters inside a token.
    /// A long line whose tokens are separated by non-ASCII white space goes through the
    /// character path token by token; it is read whole and right. (The path once stripped
    /// the comment from the rest of the line for every token: 200,000 block sizes separated
    /// by no-break spaces took 27.5 s to read, 0.01 s since, measured 2026-12-19.)
    #[test]
    fn long_line_with_non_ascii_separators() {
        let n = 20_000;
        let sizes = vec!["1"; n].join("\u{a0}");
        let text = format!("1\n{n}\n{sizes}\u{2003}* a comment\n1\n0 1 1 1 1.0\n");
        let p = read_str(&text).expect("reads");
        assert_eq!(p.blocks().len(), n);
        assert!(p.blocks().iter().all(|b| b.dim() == 1));
    }

    #[test]
    fn byte_tokens_are_the_character_tokens() {
        let cases = [
            "0 1 1 2 -1.0",
            "  {1, 2}\t(3)\r\x0b\x0c4  ",
            "1\u{a0}2\u{2003}3\u{85}4",
            "\u{a0}  1 2",
            "1 2 \u{a0}",
            "1é2 x\u{2003}",
            "",
            " ,,{}() ",
            "2=mDIM",
            "2 = mDIM",
            "1 2 \"a comment 3",
            "* 1 2",
            "1é2 *3",
            "\u{a0}1\u{a0}=2",
            "1 2\u{2003}\"3",
            "1é2*3 4",
            "\u{a0}1\u{a0}2\u{a0}* 3",
        ];
        for text in cases {
            // The reference: the text before its first comment character, split at the
            // separators by characters.
            let before_comment = text.split(is_comment).next().unwrap_or("");
            let reference: Vec<&str> = before_comment
                .split(is_separator)
                .filter(|t| !t.is_empty())
                .collect();
            let (mut a, mut b) = (text, text);
            let mut bytes = Vec::new();
            while let Some(t) = next_token(&mut a) {
                bytes.push(t);
            }
            let mut chars = Vec::new();
            while let Some(t) = next_token_chars(&mut b) {
                chars.push(t);
            }
            assert_eq!(bytes, reference, "{text:?}");
            assert_eq!(chars, reference, "{text:?}");
        }
        let mut r = "1\u{a0}2 3";
        assert_eq!(next_token(&mut r), Some("1"));
        assert_eq!(next_token(&mut r), Some("2"));
        assert_eq!(next_token(&mut r), Some("3"));
        assert_eq!(next_token(&mut r), None);
    }

    proptest::proptest! {
        /// Where [`plain_entry`] reads a line, the general tokenizer finds the same five
        /// fields: four whose `parse_int` is its integers and the fifth itself. Lines drawn
        /// from digits, signs, number and exponent letters, every kind of separator, comment
        /// characters and a non-ASCII space, with plain entry lines among them.
        #[test]
        fn the_plain_entry_path_reads_what_the_tokenizer_reads(
            parts in proptest::collection::vec(
                proptest::sample::select(vec![
                    "0", "1", "7", "12", "0007", "123456789012345", "1234567890123456",
                    " ", "  ", "\t", "\r", ",", "{", ")", "+", "-", ".", "e", "E", "d",
                    "1.5", "-2.5e-3", "1D-3", "nan", "inf", "*", "\"", "=", "\u{a0}", "é", "x",
                ]),
                0..14,
            ),
            plain in proptest::bool::ANY,
        ) {
            let line = if plain {
                // A plain entry line, with the drawn parts as its value.
                format!("3 1 {} 2 {}", parts.len() + 1, parts.concat())
            } else {
                parts.concat()
            };
            if let Some((ints, value)) = plain_entry(&line) {
                let mut rest = line.as_str();
                let mut fields = Vec::new();
                while let Some(t) = next_token(&mut rest) {
                    fields.push(t);
                }
                proptest::prop_assert_eq!(fields.len(), 5, "{:?}", line);
                for k in 0..4 {
                    proptest::prop_assert_eq!(parse_int(fields[k], 1, "i").ok(), Some(ints[k]));
                }
                proptest::prop_assert_eq!(fields[4], value);
            }
        }
    }

    /// [`plain_entry`] on the lines it must read and on those it leaves to the tokenizer.
    #[test]
    fn plain_entry_lines() {
        assert_eq!(
            plain_entry("0 1 1 1 -5.736017335639224252e-02 "),
            Some(([0, 1, 1, 1], "-5.736017335639224252e-02"))
        );
        assert_eq!(
            plain_entry("\t12  3\t4 5 1D-3\r"),
            Some(([12, 3, 4, 5], "1D-3"))
        );
        assert_eq!(plain_entry("{1, 2, 3, 4, 5}"), Some(([1, 2, 3, 4], "5")));
        for line in [
            "",
            "0 1 1 1",
            "0 1 1 1 2 3",
            "+1 1 1 1 1",
            "1 1 2e0 2 1",
            "1.0 1 1 1 1",
            "0 1 1 1 1 \"a comment",
            "0 1 1 1 1*",
            "0 1 1 1\u{a0}1",
            "0 1 1 1 é",
            "1234567890123456 1 1 1 1",
        ] {
            assert_eq!(plain_entry(line), None, "{line:?}");
        }
    }

    #[test]
    fn punctuation_split_header_and_number_forms() {
        let text = "  2 = mDIM\n 2 =nBLOCK\n{2, -3}\n{1.0e+00,\n -25E-1}\n(0) 1 1 2 -1.0\n+1 1 1 1 +1\n1,1,2,2,1.\n2 2 3 3 1D-3 \"trailing comment\n";
        assert_eq!(read_str(text).unwrap(), read_str(SMALL).unwrap());
        // integral floats are accepted as integers
        let text = "2.0\n2\n2 -3\n1.0 -2.5\n0 1 1 2 -1.0\n1 1 1 1 1.0\n1 1 2e0 2 1\n2 2 3 3 1e-3\n";
        assert_eq!(read_str(text).unwrap(), read_str(SMALL).unwrap());
        // CRLF line ends
        assert_eq!(
            read_str(&SMALL.replace('\n', "\r\n")).unwrap(),
            read_str(SMALL).unwrap()
        );
    }

    #[test]
    fn lower_triangle_and_duplicates() {
        let a = read_str("1\n1\n3\n1\n1 1 3 1 2.0\n1 1 1 3 0.5\n1 1 2 2 1\n1 1 2 2 -1\n").unwrap();
        assert_eq!(
            a.entries(1),
            &[Entry {
                block: 0,
                row: 0,
                col: 2,
                value: 2.5
            }]
        );
    }

    #[test]
    fn round_trip_is_exact() {
        let mut b = ProblemBuilder::new(vec![Block::Psd(3), Block::Diag(2)], 2);
        b.set_objective(0, 0.1 + 0.2).unwrap();
        b.set_objective(1, -1e-300).unwrap();
        b.add_entry(0, 0, 0, 2, std::f64::consts::PI).unwrap();
        b.add_entry(1, 1, 1, 1, f64::MIN_POSITIVE / 8.0).unwrap();
        b.add_entry(2, 0, 1, 1, f64::MAX).unwrap();
        b.add_entry(2, 0, 2, 2, -1.0 / 3.0).unwrap();
        let p = b.build().unwrap();
        assert_eq!(read_str(&write_string(&p)).unwrap(), p);
    }

    #[test]
    fn file_round_trip() {
        let p = read_str(SMALL).unwrap();
        let path = std::env::temp_dir().join(format!("sdpa-test-{}.dat-s", std::process::id()));
        write_file(&p, &path).unwrap();
        assert_eq!(read_file(&path).unwrap(), p);
        let _ = std::fs::remove_file(&path);
        let e = read_file(Path::new("/nonexistent/dir/x.dat-s")).unwrap_err();
        assert!(matches!(e, SdpaError::Io { .. }));
        assert!(e.to_string().contains("/nonexistent/dir/x.dat-s"), "{e}");
    }

    #[test]
    fn errors_name_the_line() {
        assert_eq!(
            err("1\n1\n2\n1.0\n1 1 1\n"),
            "line 5: expected 5 fields `matno blkno i j value`, found 3"
        );
        assert_eq!(
            err("1\n1\n2\n1.0\n1 1 1 1 1 7\n"),
            "line 5: expected 5 fields `matno blkno i j value`, found 6"
        );
        assert_eq!(
            err("1\n2\n2 0\n1.0\n"),
            "line 3: block size 0 (block 2); sizes must be nonzero"
        );
        assert_eq!(
            err("1\n2\n2 3\n1.0\n1 1 1 1 1\n1 2 4 1 1\n"),
            "line 6: entry (4, 1) outside block 2 of size 3×3"
        );
        assert_eq!(
            err("1\n1\n2\n1.0\n1 1 1 1 abc\n"),
            "line 5: value `abc` is not a number"
        );
        assert_eq!(
            err("1\n1\n2\n1.0\n1 1 1 1 NaN\n"),
            "line 5: value `NaN` is NaN or infinite"
        );
        assert_eq!(
            err("1\n1\n2\n1.0\n1 1 1 1 1e999\n"),
            "line 5: value `1e999` is NaN or infinite"
        );
        assert_eq!(err("1\n1\n2\ninf\n"), "line 4: c1 `inf` is NaN or infinite");
        assert_eq!(
            err("1\n1\n2\n1.0\n1 x 1 1 1\n"),
            "line 5: blkno `x` is not an integer"
        );
        assert_eq!(
            err("1\n1\n2\n1.0\n1 3 1 1 1\n"),
            "line 5: block 3 does not exist (nblocks = 1)"
        );
        assert_eq!(
            err("1\n1\n2\n1.0\n1 0 1 1 1\n"),
            "line 5: block 0 does not exist (nblocks = 1)"
        );
        assert!(err("1\n1\n2\n1.0\n2 1 1 1 1\n").starts_with("line 5: matno = 2 is out of range"));
        assert!(err("1\n1\n2\n1.0\n-1 1 1 1 1\n").starts_with("line 5: matno = -1"));
        assert_eq!(
            err("1\n1\n-2\n1.0\n1 1 1 2 1\n"),
            format!(
                "line 5: {}",
                ProblemError::OffDiagonal {
                    matrix: 1,
                    block: 1,
                    row: 1,
                    col: 2
                }
            )
        );
    }

    #[test]
    fn truncated_and_missing_c_entries() {
        assert!(err("").starts_with("line 1: unexpected end of file: expected m"));
        assert!(err("\"only a comment\n").contains("expected m"));
        assert!(err("3\n").starts_with("line 1: unexpected end of file: expected nblocks"));
        assert_eq!(
            err("3\n2\n4\n"),
            "line 3: unexpected end of file: expected 2 block sizes, found 1"
        );
        assert_eq!(
            err("3\n1\n4\n1 2\n"),
            "line 4: unexpected end of file: expected the c vector of m = 3 numbers, found 2"
        );
        // a c vector one short: the first entry line is swallowed and reported
        let e = err("3\n1\n4\n1 2\n0 1 1 1 1\n");
        assert!(
            e.starts_with("line 5: expected the c vector (m = 3 numbers) to end"),
            "{e}"
        );
        // one too many, on the same line
        let e = err("2\n1\n4\n1 2 3\n0 1 1 1 1\n");
        assert!(
            e.starts_with("line 4: expected the c vector (m = 2 numbers)"),
            "{e}"
        );
        assert!(e.contains("found `3` after it"), "{e}");
    }

    #[test]
    fn absurd_sizes_are_rejected_without_allocating() {
        assert!(err("100000000000\n1\n1\n").contains("m = 100000000000 is too large"));
        assert!(err("99999999999999999999999\n1\n1\n")
            .contains("m (the number of variables) `99999999999999999999999` is not an integer"));
        // m within the cap but far beyond the file: truncated, not a huge allocation
        assert!(err("9000000\n1\n1\n1 2 3\n")
            .contains("expected the c vector of m = 9000000 numbers, found 3"));
        assert!(err("1\n9000000\n1\n").contains("expected 9000000 block sizes, found 1"));
        assert!(
            err("1\n2\n9000000 -9000000\n").contains("total block size = 18000000 is too large")
        );
        assert!(err("1\n1\n-9223372036854775808\n").contains("too large"));
        assert!(err("-1\n1\n1\n").contains("m = -1 is out of range"));
        assert!(err("1\n0\n1\n").contains("nblocks = 0 is out of range"));
    }

    #[test]
    fn zero_variables_and_empty_matrices() {
        let p = read_str("0\n1\n2\n0 1 1 1 1\n").unwrap();
        assert_eq!(p.num_vars(), 0);
        assert_eq!(read_str(&write_string(&p)).unwrap(), p);
        let p = read_str("2\n1\n2\n0 0\n").unwrap();
        assert_eq!(p.nnz(), 0);
        assert_eq!(read_str(&write_string(&p)).unwrap(), p);
    }
}
