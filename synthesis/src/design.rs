//! Design files: a user's second-order system `M z̈ + D ż + S z = B u + F w` described in TOML,
//! designed with Algorithm 1 (Theorem 1 → `K`, Theorem 2 → `L`) and checked for robust
//! stability at the vertices and on grids of the parameter box.
//!
//! ```toml
//! M = [[1.0, 0.0], [0.0, "m_b * l^2"]]          # numbers or expressions of the parameters
//! D = [[0.1, 0.0], [0.0, 0.1]]
//! S = [["k", 0.0], [0.0, 1.0]]
//! B = [[0.0], [1.0]]
//! F = [[1e-6], [1e-6]]
//! Q = [[1.0, 0.0, 0.0, 0.0], ...]               # n_x×n_x, n_x = 2n (minus drop_state)
//! R = [[1.0]]
//! C = [[0.0, 0.0, 1.0, 0.0], ...]               # q×n_x
//! V = [[0.01, ...]]                             # q×q
//! W_F = "nominal_input"                         # or a 2n_x×k matrix, or W = 2n_x×2n_x (PSD)
//! drop_state = 1                                # optional: remove this descriptor state
//!
//! [parameters.k]
//! nominal = 100.0
//! interval = [90.0, 110.0]                      # or `relative = 0.1`; neither: fixed
//!
//! [[ties]]
//! members = ["I_b", "I_w"]                      # these move together
//! ```
//!
//! Expressions use `+ - * / ^`, parentheses, numbers, parameter names and `sqrt(…)`.
//! `W_F = "nominal_input"` means `[Ê⁻¹B̂u; 0]` (process noise entering through the nominal
//! input matrix, on the observer-error part of `x̄ = [e; x]`), as in the article's Table 4.
//!
//! The nominal model is the mean of the vertex models (as in the article). The LMIs are not
//! affine in the parameters, so the vertex checks are not a proof of robust stability: grids
//! are checked too.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use faer::Mat;
use serde::Deserialize;
use serde_json::{json, Value};
use toml::Spanned;

use crate::algorithm1::{
    algorithm1, stability_on, state_feedback_closed_loop, vertex_points, Algorithm1Result,
    StabilityCheck,
};
use crate::model::{
    Descriptor, ModelError, Parameter, ParameterSpace, ParameterValues, Polytope, SecondOrder,
};
use crate::theorem1::{weight_factor, DesignError, LmiOptions};

/// An error in a design file or its design, naming the field and the line where known.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignFileError {
    /// The field (`"M"`, `"parameters.k"`, …), if the error belongs to one.
    pub field: Option<String>,
    /// 1-based line in the file, if known.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for DesignFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.field, self.line) {
            (Some(field), Some(line)) => write!(f, "field `{field}` (line {line}): ")?,
            (Some(field), None) => write!(f, "field `{field}`: ")?,
            (None, Some(line)) => write!(f, "line {line}: ")?,
            (None, None) => {}
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for DesignFileError {}

fn err(field: &str, line: Option<usize>, message: impl Into<String>) -> DesignFileError {
    DesignFileError {
        field: Some(field.to_string()),
        line,
        message: message.into(),
    }
}

// ---------------------------------------------------------------------------------------------
// Expressions.

#[derive(Debug, Clone)]
enum Expr {
    Num(f64),
    Var(String),
    Neg(Box<Expr>),
    Bin(char, Box<Expr>, Box<Expr>),
    Sqrt(Box<Expr>),
}

impl Expr {
    fn eval(&self, v: &ParameterValues) -> Result<f64, ModelError> {
        Ok(match self {
            Expr::Num(x) => *x,
            Expr::Var(n) => v.get(n)?,
            Expr::Neg(a) => -a.eval(v)?,
            Expr::Sqrt(a) => a.eval(v)?.sqrt(),
            Expr::Bin(op, a, b) => {
                let (x, y) = (a.eval(v)?, b.eval(v)?);
                match op {
                    '+' => x + y,
                    '-' => x - y,
                    '*' => x * y,
                    '/' => x / y,
                    _ => x.powf(y),
                }
            }
        })
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64),
    Ident(String),
    Op(char),
}

/// `s` itself up to 80 characters, else its first 77 and `...`: an error message quotes
/// the expression, which may be a long one.
fn shortened(s: &str) -> String {
    if s.chars().count() <= 80 {
        s.to_string()
    } else {
        format!("{}...", s.chars().take(77).collect::<String>())
    }
}

/// The most points a stability grid of a design takes while it has more than 2 points per
/// coordinate: with 8 uncertain groups the tied grid of 5 points each had 390,625 points
/// and ran past 30 s (the check's verdict is evidence, not a proof, either way).
pub const MAX_GRID_POINTS: usize = 4096;

/// `preferred` points per coordinate, or fewer (not below 2) until `points^dims` is within
/// [`MAX_GRID_POINTS`].
fn grid_points_per_coordinate(preferred: usize, dims: usize) -> usize {
    let mut p = preferred.max(2);
    while p > 2
        && p.checked_pow(dims.try_into().unwrap_or(u32::MAX))
            .is_none_or(|n| n > MAX_GRID_POINTS)
    {
        p -= 1;
    }
    p
}

/// The most tokens (numbers, names, operators, parentheses) an expression may have; the
/// article's longest is about 40.
pub const MAX_EXPRESSION_TOKENS: usize = 500;

/// Parses `src` against the known parameter names. The error carries the 1-based character
/// position.
fn parse_expr(src: &str, names: &[String]) -> Result<Expr, (usize, String)> {
    let chars: Vec<char> = src.chars().collect();
    let mut toks: Vec<(usize, Tok)> = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || c == '.' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    i = j;
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let s: String = chars[start..i].iter().collect();
            let x: f64 = s
                .parse()
                .map_err(|_| (start + 1, format!("invalid number `{s}`")))?;
            toks.push((start + 1, Tok::Num(x)));
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            toks.push((start + 1, Tok::Ident(chars[start..i].iter().collect())));
        } else if "+-*/^()".contains(c) || c == '−' {
            toks.push((i + 1, Tok::Op(if c == '−' { '-' } else { c })));
            i += 1;
        } else {
            return Err((i + 1, format!("unexpected character `{c}`")));
        }
    }
    // Every token adds at most one level to the parser's recursion, to the tree and so to
    // `eval` and the tree's drop: a bound on the tokens bounds the stack they take (a
    // hundred thousand nested parentheses overflowed the stack and aborted the process).
    if let Some((at, _)) = toks.get(MAX_EXPRESSION_TOKENS) {
        return Err((
            *at,
            format!(
                "the expression has more than {MAX_EXPRESSION_TOKENS} numbers, names and \
                 operators; split it with a parameter"
            ),
        ));
    }
    let mut p = Parser {
        toks,
        pos: 0,
        end: chars.len() + 1,
        names,
    };
    let e = p.sum()?;
    if let Some((at, t)) = p.toks.get(p.pos) {
        return Err((*at, format!("unexpected {}", describe(t))));
    }
    Ok(e)
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Num(x) => format!("number {x}"),
        Tok::Ident(s) => format!("name `{s}`"),
        Tok::Op(c) => format!("`{c}`"),
    }
}

struct Parser<'a> {
    toks: Vec<(usize, Tok)>,
    pos: usize,
    end: usize,
    names: &'a [String],
}

impl Parser<'_> {
    fn peek_op(&self) -> Option<char> {
        match self.toks.get(self.pos) {
            Some((_, Tok::Op(c))) => Some(*c),
            _ => None,
        }
    }

    fn sum(&mut self) -> Result<Expr, (usize, String)> {
        let mut a = self.product()?;
        while let Some(op @ ('+' | '-')) = self.peek_op() {
            self.pos += 1;
            a = Expr::Bin(op, Box::new(a), Box::new(self.product()?));
        }
        Ok(a)
    }

    fn product(&mut self) -> Result<Expr, (usize, String)> {
        let mut a = self.unary()?;
        while let Some(op @ ('*' | '/')) = self.peek_op() {
            self.pos += 1;
            a = Expr::Bin(op, Box::new(a), Box::new(self.unary()?));
        }
        Ok(a)
    }

    fn unary(&mut self) -> Result<Expr, (usize, String)> {
        match self.peek_op() {
            Some('-') => {
                self.pos += 1;
                Ok(Expr::Neg(Box::new(self.unary()?)))
            }
            Some('+') => {
                self.pos += 1;
                self.unary()
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<Expr, (usize, String)> {
        let a = self.atom()?;
        if self.peek_op() == Some('^') {
            self.pos += 1;
            let b = self.unary()?;
            return Ok(Expr::Bin('^', Box::new(a), Box::new(b)));
        }
        Ok(a)
    }

    fn expect_close(&mut self) -> Result<(), (usize, String)> {
        match self.toks.get(self.pos) {
            Some((_, Tok::Op(')'))) => {
                self.pos += 1;
                Ok(())
            }
            Some((at, t)) => Err((*at, format!("expected `)`, found {}", describe(t)))),
            None => Err((self.end, "expected `)`, found the end".into())),
        }
    }

    fn atom(&mut self) -> Result<Expr, (usize, String)> {
        let Some((at, t)) = self.toks.get(self.pos).cloned() else {
            return Err((
                self.end,
                "expected a number, name or `(`, found the end".into(),
            ));
        };
        self.pos += 1;
        match t {
            Tok::Num(x) => Ok(Expr::Num(x)),
            Tok::Op('(') => {
                let e = self.sum()?;
                self.expect_close()?;
                Ok(e)
            }
            Tok::Ident(name) if name == "sqrt" => {
                if self.peek_op() != Some('(') {
                    return Err((at, "`sqrt` must be followed by `(`".into()));
                }
                self.pos += 1;
                let e = self.sum()?;
                self.expect_close()?;
                Ok(Expr::Sqrt(Box::new(e)))
            }
            Tok::Ident(name) => {
                if self.names.contains(&name) {
                    Ok(Expr::Var(name))
                } else {
                    Err((at, format!("unknown parameter `{name}`")))
                }
            }
            t => Err((
                at,
                format!("expected a number, name or `(`, found {}", describe(&t)),
            )),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The file.

#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum Entry {
    Num(f64),
    Expr(String),
}

type RawMatrix = Spanned<Vec<Vec<Spanned<Entry>>>>;

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawWf {
    Keyword(String),
    Matrix(Vec<Vec<Spanned<Entry>>>),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParameter {
    nominal: f64,
    interval: Option<[f64; 2]>,
    relative: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTie {
    members: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    #[serde(rename = "M")]
    m: RawMatrix,
    #[serde(rename = "D")]
    d: RawMatrix,
    #[serde(rename = "S")]
    s: RawMatrix,
    #[serde(rename = "B")]
    b: RawMatrix,
    #[serde(rename = "F")]
    f: RawMatrix,
    #[serde(rename = "Q")]
    q: RawMatrix,
    #[serde(rename = "R")]
    r: RawMatrix,
    #[serde(rename = "C")]
    c: RawMatrix,
    #[serde(rename = "V")]
    v: RawMatrix,
    #[serde(rename = "W", default)]
    w: Option<RawMatrix>,
    #[serde(rename = "W_F", alias = "w_f", default)]
    w_f: Option<Spanned<RawWf>>,
    #[serde(default)]
    drop_state: Option<Spanned<usize>>,
    #[serde(default)]
    parameters: BTreeMap<String, Spanned<RawParameter>>,
    #[serde(default)]
    ties: Vec<Spanned<RawTie>>,
}

struct Ctx {
    /// The byte offset of every newline of the source, in order.
    newlines: Vec<usize>,
}

impl Ctx {
    fn new(src: &str) -> Ctx {
        Ctx {
            newlines: src
                .bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(k, _)| k)
                .collect(),
        }
    }

    /// The 1-based line of a byte offset, by binary search (counting the newlines before
    /// it for every matrix entry made a 300,000-entry row take 25 s).
    fn line(&self, offset: usize) -> usize {
        self.newlines.partition_point(|&k| k < offset) + 1
    }
}

/// A matrix of compiled expressions.
#[derive(Debug, Clone)]
struct ExprMatrix {
    field: String,
    rows: usize,
    cols: usize,
    entries: Vec<Expr>, // row-major
}

impl ExprMatrix {
    fn eval(&self, v: &ParameterValues) -> Result<Mat<f64>, ModelError> {
        let mut out = Mat::zeros(self.rows, self.cols);
        for i in 0..self.rows {
            for j in 0..self.cols {
                out[(i, j)] = self.entries[i * self.cols + j].eval(v)?;
            }
        }
        Ok(out)
    }
}

fn compile(
    ctx: &Ctx,
    field: &str,
    rows: &[Vec<Spanned<Entry>>],
    line: usize,
    names: &[String],
) -> Result<ExprMatrix, DesignFileError> {
    let cols = rows.first().map_or(0, Vec::len);
    if rows.is_empty() || cols == 0 {
        return Err(err(field, Some(line), "the matrix is empty"));
    }
    let mut entries = Vec::with_capacity(rows.len() * cols);
    for (i, row) in rows.iter().enumerate() {
        if row.len() != cols {
            return Err(err(
                field,
                Some(line),
                format!(
                    "row {i} has {} entries but row 0 has {cols} (rows must have equal length)",
                    row.len()
                ),
            ));
        }
        for (j, e) in row.iter().enumerate() {
            let eline = ctx.line(e.span().start);
            let x = match e.get_ref() {
                Entry::Num(x) => Expr::Num(*x),
                Entry::Expr(s) => parse_expr(s, names).map_err(|(pos, msg)| {
                    err(
                        &format!("{field}[{i}][{j}]"),
                        Some(eline),
                        format!("expression `{}`, position {pos}: {msg}", shortened(s)),
                    )
                })?,
            };
            entries.push(x);
        }
    }
    Ok(ExprMatrix {
        field: field.to_string(),
        rows: rows.len(),
        cols,
        entries,
    })
}

/// The noise weight factor of Theorem 2 as given in the file.
#[derive(Debug, Clone)]
enum NoiseWeight {
    NominalInput,
    Factor(Mat<f64>),
    Weight(Mat<f64>),
}

/// A parsed and validated design file.
#[derive(Debug, Clone)]
pub struct DesignFile {
    polytope: Polytope,
    q: Mat<f64>,
    r: Mat<f64>,
    c: Mat<f64>,
    v: Mat<f64>,
    noise: NoiseWeight,
    lines: BTreeMap<String, usize>,
}

/// The outcome of [`DesignFile::design`].
#[derive(Debug, Clone)]
pub struct DesignResult {
    /// Algorithm 1's controller and both stages.
    pub result: Algorithm1Result,
    /// `W_F` used by Theorem 2.
    pub w_f: Mat<f64>,
    /// State feedback `E⁻¹(A + Bu K)` at the vertices.
    pub state_feedback_vertices: StabilityCheck,
    /// State feedback on the tied grid (5 points per group) and the independent box grid (3 per
    /// parameter), worst of both; fewer points per coordinate (down to 2) where a grid would
    /// pass [`MAX_GRID_POINTS`].
    pub state_feedback_grid: StabilityCheck,
    /// Observer-based closed loop at the vertices.
    pub observer_vertices: StabilityCheck,
    /// Observer-based closed loop on both grids, worst of both.
    pub observer_grid: StabilityCheck,
}

impl DesignResult {
    /// Stable at every vertex and grid point checked (evidence, not a proof).
    pub fn stable(&self) -> bool {
        self.state_feedback_vertices.stable()
            && self.state_feedback_grid.stable()
            && self.observer_vertices.stable()
            && self.observer_grid.stable()
    }

    /// Human-readable report.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let c = &self.result.controller;
        s.push_str(&format!("K ({}×{}), u = K x̂:\n", c.k.nrows(), c.k.ncols()));
        s.push_str(&fmt_mat(&c.k));
        s.push_str(&format!("L ({}×{}):\n", c.l.nrows(), c.l.ncols()));
        s.push_str(&fmt_mat(&c.l));
        s.push_str(&format!(
            "cost bound tr Γ: Theorem 1 {:.6e}, Theorem 2 {:.6e}\n",
            self.result.stage1.trace_gamma, self.result.stage2.trace_gamma
        ));
        let line = |name: &str, ch: &StabilityCheck| {
            format!(
                "  {name:<28} {:>5} points, max Re λ = {:+.4e} {}\n",
                ch.points,
                ch.max_real_part,
                if ch.stable() { "stable" } else { "NOT stable" }
            )
        };
        s.push_str("robust stability (closed-loop spectral abscissa):\n");
        s.push_str(&line(
            "state feedback, vertices",
            &self.state_feedback_vertices,
        ));
        s.push_str(&line("state feedback, grids", &self.state_feedback_grid));
        s.push_str(&line("observer loop, vertices", &self.observer_vertices));
        s.push_str(&line("observer loop, grids", &self.observer_grid));
        s.push_str(&format!(
            "verdict: {} (the LMIs are not affine in the parameters, so the vertices are not a \
             proof; the grids are evidence)\n",
            if self.stable() {
                "stable at every point checked"
            } else {
                "NOT robustly stable"
            }
        ));
        s
    }

    /// The report as one JSON object.
    pub fn to_json(&self) -> Value {
        let c = &self.result.controller;
        let chk = |ch: &StabilityCheck| json!({"points": ch.points, "max_real_part": ch.max_real_part, "stable": ch.stable()});
        json!({
            "k": mat_json(&c.k),
            "l": mat_json(&c.l),
            "trace_gamma_theorem1": self.result.stage1.trace_gamma,
            "trace_gamma_theorem2": self.result.stage2.trace_gamma,
            "state_feedback": {"vertices": chk(&self.state_feedback_vertices),
                               "grid": chk(&self.state_feedback_grid)},
            "observer": {"vertices": chk(&self.observer_vertices),
                         "grid": chk(&self.observer_grid)},
            "stable": self.stable(),
            "caveat": "vertices are not a proof: the LMIs are not affine in the parameters",
        })
    }
}

fn fmt_mat(m: &Mat<f64>) -> String {
    let mut s = String::new();
    for i in 0..m.nrows() {
        s.push_str("  [");
        for j in 0..m.ncols() {
            s.push_str(&format!(" {:>+14.6e}", m[(i, j)]));
        }
        s.push_str(" ]\n");
    }
    s
}

fn mat_json(m: &Mat<f64>) -> Value {
    Value::from(
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<f64>>())
            .collect::<Vec<_>>(),
    )
}

fn worst(a: StabilityCheck, b: StabilityCheck) -> StabilityCheck {
    let points = a.points + b.points;
    let mut w = if b.max_real_part > a.max_real_part {
        b
    } else {
        a
    };
    w.points = points;
    w
}

impl DesignFile {
    /// Parses and validates a design file (`src` is the TOML text).
    ///
    /// # Errors
    /// Malformed TOML (with the line), unknown or missing fields, bad expressions (field,
    /// line and position), wrong dimensions (field and sizes), invalid parameters or ties.
    pub fn parse(src: &str) -> Result<Self, DesignFileError> {
        let ctx = Ctx::new(src);
        let raw: RawFile = toml::from_str(src).map_err(|e| DesignFileError {
            field: None,
            line: e.span().map(|s| ctx.line(s.start)),
            message: e.message().trim().to_string(),
        })?;
        let mut lines = BTreeMap::new();

        // Parameters and ties.
        let mut space = ParameterSpace::new();
        for (name, p) in &raw.parameters {
            let field = format!("parameters.{name}");
            let line = ctx.line(p.span().start);
            lines.insert(field.clone(), line);
            let rp = p.get_ref();
            let par = match (rp.interval, rp.relative) {
                (Some(_), Some(_)) => {
                    return Err(err(
                        &field,
                        Some(line),
                        "give either `interval` or `relative`, not both",
                    ))
                }
                (Some([lo, hi]), None) => Parameter::interval(name, rp.nominal, lo, hi),
                (None, Some(rel)) => Parameter::relative(name, rp.nominal, rel),
                (None, None) => Parameter::fixed(name, rp.nominal),
            }
            .map_err(|e| err(&field, Some(line), e.to_string()))?;
            space
                .push(par)
                .map_err(|e| err(&field, Some(line), e.to_string()))?;
        }
        for (k, t) in raw.ties.iter().enumerate() {
            let line = ctx.line(t.span().start);
            let names: Vec<&str> = t.get_ref().members.iter().map(String::as_str).collect();
            space
                .group(&names)
                .map_err(|e| err(&format!("ties[{k}]"), Some(line), e.to_string()))?;
        }
        let names: Vec<String> = space
            .parameters()
            .iter()
            .map(|p| p.name().to_string())
            .collect();

        // Model matrices.
        let comp = |field: &str, m: &RawMatrix| {
            let line = ctx.line(m.span().start);
            compile(&ctx, field, m.get_ref(), line, &names).map(|x| (x, line))
        };
        let (m, lm) = comp("M", &raw.m)?;
        let (d, ld) = comp("D", &raw.d)?;
        let (s, ls) = comp("S", &raw.s)?;
        let (b, lb) = comp("B", &raw.b)?;
        let (f, lf) = comp("F", &raw.f)?;
        let n = m.rows;
        let dim = |x: &ExprMatrix, line: usize, rows: usize, cols: Option<usize>, why: &str| {
            if x.rows != rows || cols.is_some_and(|c| c != x.cols) {
                let exp = match cols {
                    Some(c) => format!("{rows}×{c}"),
                    None => format!("{rows}×k"),
                };
                Err(err(
                    &x.field,
                    Some(line),
                    format!("{}×{}, expected {exp} ({why})", x.rows, x.cols),
                ))
            } else {
                Ok(())
            }
        };
        let from_m = format!("n = {n} from M");
        dim(&m, lm, n, Some(n), "M must be square")?;
        dim(&d, ld, n, Some(n), &from_m)?;
        dim(&s, ls, n, Some(n), &from_m)?;
        dim(&b, lb, n, None, &from_m)?;
        dim(&f, lf, n, None, &from_m)?;
        let inputs = b.cols;
        let mut nx = 2 * n;
        let drop = match &raw.drop_state {
            Some(ds) => {
                let line = ctx.line(ds.span().start);
                lines.insert("drop_state".into(), line);
                let k = *ds.get_ref();
                if k >= nx {
                    return Err(err(
                        "drop_state",
                        Some(line),
                        format!("state index {k} out of range for {nx} descriptor states"),
                    ));
                }
                nx -= 1;
                Some(k)
            }
            None => None,
        };

        let model = Arc::new((m, d, s, b, f, drop));
        let build = move |v: &ParameterValues| -> Result<Descriptor, ModelError> {
            let (m, d, s, b, f, drop) = &*model;
            let so = SecondOrder::new(m.eval(v)?, d.eval(v)?, s.eval(v)?, b.eval(v)?, f.eval(v)?)?;
            let desc = so.to_descriptor();
            match drop {
                Some(k) => desc.remove_state(*k),
                None => Ok(desc),
            }
        };
        let polytope = Polytope::from_parameters(space.clone(), build)
            .map_err(|e| err("M, D, S, B, F", Some(lm), e.to_string()))?;
        let nominal_values = space.nominal();

        // Weights (expressions allowed, evaluated at the nominal parameter values).
        let numeric = |field: &str, rows: &[Vec<Spanned<Entry>>], line: usize| {
            let x = compile(&ctx, field, rows, line, &names)?;
            x.eval(&nominal_values)
                .map_err(|e| err(field, Some(line), e.to_string()))
                .map(|mat| (mat, line))
        };
        let weight = |field: &str, m: &RawMatrix, rows: usize, cols: usize, why: &str| {
            let line = ctx.line(m.span().start);
            let (x, line) = numeric(field, m.get_ref(), line)?;
            if x.nrows() != rows || x.ncols() != cols {
                return Err(err(
                    field,
                    Some(line),
                    format!(
                        "{}×{}, expected {rows}×{cols} ({why})",
                        x.nrows(),
                        x.ncols()
                    ),
                ));
            }
            Ok((x, line))
        };
        let states = format!("n_x = {nx} descriptor states");
        let (q, lq) = weight("Q", &raw.q, nx, nx, &states)?;
        let (r, lr) = weight("R", &raw.r, inputs, inputs, "m inputs = columns of B")?;
        let cl = ctx.line(raw.c.span().start);
        let (c, lc) = numeric("C", raw.c.get_ref(), cl)?;
        if c.ncols() != nx {
            return Err(err(
                "C",
                Some(lc),
                format!("{}×{}, expected q×{nx} ({states})", c.nrows(), c.ncols()),
            ));
        }
        let nq = c.nrows();
        let (v, lv) = weight("V", &raw.v, nq, nq, "q outputs = rows of C")?;
        let noise = match (&raw.w, &raw.w_f) {
            (Some(_), Some(wf)) => {
                return Err(err(
                    "W_F",
                    Some(ctx.line(wf.span().start)),
                    "give either `W` or `W_F`, not both",
                ))
            }
            (None, None) => return Err(err("W_F", None, "missing: give `W` or `W_F`")),
            (Some(w), None) => {
                let (x, lw) = weight("W", w, 2 * nx, 2 * nx, "2 n_x, x̄ = [e; x]")?;
                lines.insert("W".into(), lw);
                NoiseWeight::Weight(x)
            }
            (None, Some(wf)) => {
                let line = ctx.line(wf.span().start);
                lines.insert("W_F".into(), line);
                match wf.get_ref() {
                    RawWf::Keyword(k) if k == "nominal_input" => NoiseWeight::NominalInput,
                    RawWf::Keyword(k) => {
                        return Err(err(
                            "W_F",
                            Some(line),
                            format!(
                                "unknown keyword `{k}` (expected \"nominal_input\" or a matrix)"
                            ),
                        ))
                    }
                    RawWf::Matrix(rows) => {
                        let (x, _) = numeric("W_F", rows, line)?;
                        if x.nrows() != 2 * nx {
                            return Err(err(
                                "W_F",
                                Some(line),
                                format!(
                                    "{}×{}, expected {}×k (2 n_x, x̄ = [e; x])",
                                    x.nrows(),
                                    x.ncols(),
                                    2 * nx
                                ),
                            ));
                        }
                        NoiseWeight::Factor(x)
                    }
                }
            }
        };
        for (k, l) in [
            ("M", lm),
            ("D", ld),
            ("S", ls),
            ("B", lb),
            ("F", lf),
            ("Q", lq),
            ("R", lr),
            ("C", lc),
            ("V", lv),
        ] {
            lines.insert(k.into(), l);
        }
        Ok(Self {
            polytope,
            q,
            r,
            c,
            v,
            noise,
            lines,
        })
    }

    /// The polytope of descriptor models (after `drop_state`).
    pub fn polytope(&self) -> &Polytope {
        &self.polytope
    }

    fn field_err(&self, field: &str, message: String) -> DesignFileError {
        err(field, self.lines.get(field).copied(), message)
    }

    /// Runs Algorithm 1 and the robust-stability checks.
    ///
    /// # Errors
    /// An infeasible or failed design (naming the field of the offending weight where it is
    /// one, and the line).
    pub fn design(&self, options: &LmiOptions) -> Result<DesignResult, DesignFileError> {
        let nominal = self.polytope.nominal();
        let w_f = match &self.noise {
            NoiseWeight::NominalInput => crate::mip::noise_weight_factor(nominal)
                .map_err(|e| self.field_err("W_F", e.to_string()))?,
            NoiseWeight::Factor(x) => x.clone(),
            NoiseWeight::Weight(w) => {
                weight_factor("W", w.as_ref()).map_err(|e| self.field_err("W", e.to_string()))?
            }
        };
        let result = algorithm1(
            &self.polytope,
            self.q.as_ref(),
            self.r.as_ref(),
            self.c.as_ref(),
            w_f.as_ref(),
            self.v.as_ref(),
            options,
        )
        .map_err(|e| self.design_err(e))?;
        let check = |e: DesignError| self.design_err(e);
        let verts = vertex_points(&self.polytope);
        let space = self.polytope.space();
        let grid = self
            .polytope
            .grid(grid_points_per_coordinate(
                5,
                space.effective_groups().len(),
            ))
            .map_err(|e| check(e.into()))?;
        let boxg = self
            .polytope
            .grid_independent(grid_points_per_coordinate(3, space.uncertain_count()))
            .map_err(|e| check(e.into()))?;
        let k = result.controller.k.clone();
        let sf = |d: &Descriptor| state_feedback_closed_loop(d, k.as_ref());
        let ctrl = result.controller.clone();
        let ob = |d: &Descriptor| ctrl.closed_loop(d);
        let sfv = stability_on(&verts, sf).map_err(check)?;
        let sfg = worst(
            stability_on(&grid, sf).map_err(check)?,
            stability_on(&boxg, sf).map_err(check)?,
        );
        let obv = stability_on(&verts, ob).map_err(check)?;
        let obg = worst(
            stability_on(&grid, ob).map_err(check)?,
            stability_on(&boxg, ob).map_err(check)?,
        );
        Ok(DesignResult {
            result,
            w_f,
            state_feedback_vertices: sfv,
            state_feedback_grid: sfg,
            observer_vertices: obv,
            observer_grid: obg,
        })
    }

    fn design_err(&self, e: DesignError) -> DesignFileError {
        let field = match &e {
            DesignError::Weight { matrix, .. } | DesignError::Shape { matrix, .. } => {
                match matrix.as_str() {
                    "W_F" | "W" => "W_F",
                    m if self.lines.contains_key(m) => m,
                    _ => "M",
                }
            }
            DesignError::NotSolved { problem, .. } if problem.contains('2') => "C",
            _ => "M",
        };
        let field = if field == "W_F" && self.lines.contains_key("W") {
            "W"
        } else {
            field
        };
        let what = match &e {
            DesignError::NotSolved { status, .. } if status.contains("time_limit") => {
                format!("{e}: raise --time-limit or simplify the design")
            }
            DesignError::NotSolved { .. } => {
                format!("the design is infeasible or failed: {e} (check M, D, S, B, F, Q, R, C, V)")
            }
            _ => format!("design failed: {e}"),
        };
        self.field_err(field, what)
    }
}

/// Parses `src` and runs the design with `options`.
///
/// # Errors
/// See [`DesignFile::parse`] and [`DesignFile::design`].
pub fn design_from_str(src: &str, options: &LmiOptions) -> Result<DesignResult, DesignFileError> {
    DesignFile::parse(src)?.design(options)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expressions() {
        let names = vec!["a".to_string(), "b_2".to_string()];
        let e = parse_expr("2 * a^2 + sqrt(b_2) / (1 - -1) − 1e-1", &names).unwrap();
        let mut s = ParameterSpace::new();
        s.push(Parameter::fixed("a", 3.0).unwrap()).unwrap();
        s.push(Parameter::fixed("b_2", 16.0).unwrap()).unwrap();
        let v = s.nominal();
        assert!((e.eval(&v).unwrap() - (18.0 + 2.0 - 0.1)).abs() < 1e-12);
        assert!((parse_expr("2^3^2", &names).unwrap().eval(&v).unwrap() - 512.0).abs() < 1e-9);
        assert!((parse_expr("-a^2", &names).unwrap().eval(&v).unwrap() + 9.0).abs() < 1e-12);
        let (pos, msg) = parse_expr("a + zz", &names).unwrap_err();
        assert_eq!(pos, 5);
        assert!(msg.contains("zz"));
        assert!(parse_expr("(a + 1", &names).is_err());
        assert!(parse_expr("a +", &names).is_err());
        assert!(parse_expr("a $ 1", &names).is_err());
    }

    /// The grids shrink to at most MAX_GRID_POINTS points while they have more than 2 per
    /// coordinate (8 groups gave 5⁸ = 390,625 points and ran past 30 s).
    #[test]
    fn grids_keep_within_the_point_limit() {
        for (preferred, dims, expected) in [
            (5, 0, 5),
            (5, 2, 5),
            (5, 5, 5),
            (5, 6, 4),
            (5, 7, 3),
            (5, 8, 2),
            (3, 7, 3),
            (3, 8, 2),
            (3, 30, 2),
            (5, usize::MAX, 2),
        ] {
            let p = grid_points_per_coordinate(preferred, dims);
            assert_eq!(p, expected, "{preferred} per coordinate, {dims} dims");
            if p > 2 {
                assert!(p.pow(dims as u32) <= MAX_GRID_POINTS);
            }
        }
    }

    /// More than MAX_GROUPS groups is an error (13 groups took 17 s, 18 ran past a minute).
    #[test]
    fn vertices_beyond_the_group_limit_are_an_error() {
        let space = |groups: usize| {
            let mut s = ParameterSpace::new();
            for k in 0..groups {
                s.push(Parameter::relative(&format!("k{k}"), 1.0, 0.3).unwrap())
                    .unwrap();
            }
            s
        };
        assert_eq!(
            space(crate::model::MAX_GROUPS).vertices().unwrap().len(),
            4096
        );
        let e = space(crate::model::MAX_GROUPS + 1).vertices().unwrap_err();
        assert!(e.to_string().contains("at most 12 groups"), "{e}");
    }

    /// Lines by binary search over the newlines: the same as counting them before the
    /// offset (which made a 300,000-entry row take 25 s).
    #[test]
    fn lines_of_offsets() {
        let src = "a\nbc\n\nd";
        let ctx = Ctx::new(src);
        for offset in 0..=src.len() + 2 {
            let counted = src.as_bytes()[..offset.min(src.len())]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1;
            assert_eq!(ctx.line(offset), counted, "offset {offset}");
        }
    }

    /// A hundred thousand nested parentheses (or minus signs) overflowed the stack and
    /// aborted the process; beyond MAX_EXPRESSION_TOKENS tokens the expression is an error
    /// at the first token too many, and up to it every form parses and evaluates.
    #[test]
    fn expressions_deeper_than_the_limit_are_errors() {
        let names = vec!["a".to_string()];
        let deep = format!("{}1{}", "(".repeat(100_000), ")".repeat(100_000));
        let (pos, msg) = parse_expr(&deep, &names).unwrap_err();
        assert_eq!(pos, MAX_EXPRESSION_TOKENS + 1);
        assert!(msg.contains("more than 500"), "{msg}");
        assert!(parse_expr(&"-".repeat(100_000), &names).is_err());
        let mut s = ParameterSpace::new();
        s.push(Parameter::fixed("a", 2.0).unwrap()).unwrap();
        let v = s.nominal();
        // 249 levels of parentheses around `a` (499 tokens), and 250 terms a + a + … (499).
        let nested = format!("{}a{}", "(".repeat(249), ")".repeat(249));
        assert_eq!(parse_expr(&nested, &names).unwrap().eval(&v).unwrap(), 2.0);
        let chain = vec!["a"; 250].join(" + ");
        assert_eq!(parse_expr(&chain, &names).unwrap().eval(&v).unwrap(), 500.0);
        let too_long = vec!["a"; 251].join(" + ");
        assert!(parse_expr(&too_long, &names).is_err());
    }
}
