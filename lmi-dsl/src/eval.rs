//! Evaluation of an [`Expr`] tree against a [`Model`]: size inference for `I`, `0` and `*`,
//! and every check that needs the numbers (sizes, affinity, symmetry, finiteness).

#![allow(clippy::needless_range_loop)] // block grids read best with (i, j) indices

use crate::affine::{
    max_abs, overlaps, patch_sum_coef, read_rect, replace_in_rect, Affine, Coef, Rect,
};
use crate::deadline::Deadline;
use crate::error::{check_dense, sz, ErrorKind, LmiError};
use crate::expr::{Cell, Expr, Node};
use crate::model::{params_of, Constraint, Model, Sense};
use faer::Mat;

/// Relative tolerance of the symbolic symmetry checks: `M − Mᵀ` (in the constant and in
/// every coefficient) must be at most `SYMMETRY_RTOL · max|M|`.
pub const SYMMETRY_RTOL: f64 = 1e-10;

type Hint = (Option<usize>, Option<usize>);

/// A block size and the (0-based) cell it was read from.
type Sized = Option<(usize, (usize, usize))>;

/// One evaluated side of a constraint: value, partition and block layout.
type Side = (Affine, Option<Vec<usize>>, Option<BlockLayout>);

/// An evaluated block matrix.
pub(crate) struct EvaluatedBlock {
    /// The assembled matrix.
    pub affine: Affine,
    /// Block heights.
    pub heights: Vec<usize>,
    /// Block widths.
    pub widths: Vec<usize>,
    /// The scalar unknowns of each cell (sorted), after mirroring.
    pub cell_keys: Vec<Vec<Vec<usize>>>,
}

/// Where the cells of a block-matrix side of a constraint sit, and what each depends on.
/// All of it is structural: a parameter change keeps it.
#[derive(Clone, Debug)]
pub(crate) struct BlockLayout {
    heights: Vec<usize>,
    widths: Vec<usize>,
    row_offsets: Vec<usize>,
    col_offsets: Vec<usize>,
    /// The scalar unknowns of each cell (sorted; the coefficient matrices of the cell are
    /// those of the assembled side restricted to the cell, for these keys).
    cell_keys: Vec<Vec<Vec<usize>>>,
    /// The parameters each explicit cell uses (empty for `0` and `*` cells).
    params: Vec<Vec<Vec<usize>>>,
}

/// What re-evaluating a constraint after a parameter change can re-use: both evaluated
/// sides and, for a block-matrix side, its layout. Kept only for constraints that use a
/// parameter. [`Model::patch_constraint`] re-evaluates only the cells that use the changed
/// parameter and patches the constraint's value in place; the result is bit-identical to
/// a full evaluation (tested in `tests/resolve.rs`).
#[derive(Clone, Debug)]
pub(crate) struct EvalCache {
    /// The evaluated left and right sides.
    sides: [Affine; 2],
    /// The layout of each side that is a block matrix.
    layouts: [Option<BlockLayout>; 2],
    /// The parameters each side uses.
    params: [Vec<usize>; 2],
    /// The scale of the symmetry check of the value ([`symmetry_scale`]).
    scale: f64,
}

/// Start offsets of consecutive blocks of the given sizes.
fn offsets(sizes: &[usize]) -> Vec<usize> {
    sizes
        .iter()
        .scan(0, |s, &b| {
            let o = *s;
            *s += b;
            Some(o)
        })
        .collect()
}

/// The largest absolute entry over the constant and every coefficient: the scale of the
/// symmetry check.
fn symmetry_scale(value: &Affine, dl: Deadline) -> Result<f64, LmiError> {
    let every = dl.every(value.nrows() * value.ncols());
    let mut scale = max_abs(value.constant.as_ref());
    for (n, (_, m)) in value.terms.iter().enumerate() {
        dl.check_every(n, every, || "checking the symmetry".to_string())?;
        scale = scale.max(m.max_abs());
    }
    Ok(scale)
}

/// Writes `cell` (or its transpose) into the rectangle at `(r0, c0)` of `side`, whose
/// terms include every key of `cell` — exactly what [`Affine::assemble`] writes there;
/// `false` when the tiles of a coefficient there do not have the rectangles they had.
fn write_cell(side: &mut Affine, r0: usize, c0: usize, cell: &Affine, transpose: bool) -> bool {
    let (h, w) = if transpose {
        (cell.ncols(), cell.nrows())
    } else {
        (cell.nrows(), cell.ncols())
    };
    let src = &cell.constant;
    let mut d = side.constant.as_mut();
    if transpose {
        for j in 0..src.nrows() {
            for i in 0..src.ncols() {
                d[(r0 + i, c0 + j)] = src[(j, i)];
            }
        }
    } else {
        for j in 0..src.ncols() {
            for i in 0..src.nrows() {
                d[(r0 + i, c0 + j)] = src[(i, j)];
            }
        }
    }
    for (k, m) in &cell.terms {
        match side.terms.binary_search_by_key(k, |t| t.0) {
            Ok(pos) => {
                if !replace_in_rect(&mut side.terms[pos].1, (r0, c0, h, w), m, transpose) {
                    return false;
                }
            }
            Err(_) => return false,
        }
    }
    true
}

/// The cell of `side` in `rect` with the given keys (a copy).
fn read_cell(side: &Affine, (r0, c0, h, w): Rect, keys: &[usize]) -> Option<Affine> {
    let sub = |m: &Mat<f64>| Mat::from_fn(h, w, |i, j| m[(r0 + i, c0 + j)]);
    let mut terms = Vec::with_capacity(keys.len());
    for k in keys {
        terms.push((*k, read_rect(side.coef(*k)?, (r0, c0, h, w))?));
    }
    Some(Affine {
        constant: sub(&side.constant),
        terms,
    })
}

/// Recomputes `value = a + s·b` (as [`Affine::add_scaled`] does, entry by entry) in `rect`
/// (for a coefficient: in each of its tiles that meets `rect`); `value`'s keys are the
/// union of `a`'s and `b`'s.
fn patch_sum(value: &mut Affine, a: &Affine, b: &Affine, s: f64, rect: Rect) -> bool {
    let (r0, c0, h, w) = rect;
    for j in c0..c0 + w {
        for i in r0..r0 + h {
            value.constant[(i, j)] = a.constant[(i, j)] + b.constant[(i, j)] * s;
        }
    }
    let (mut i, mut j) = (0, 0);
    for (k, m) in value.terms.iter_mut() {
        let x = match a.terms.get(i) {
            Some(t) if t.0 == *k => {
                i += 1;
                Some(&t.1)
            }
            _ => None,
        };
        let y = match b.terms.get(j) {
            Some(t) if t.0 == *k => {
                j += 1;
                Some(&t.1)
            }
            _ => None,
        };
        if x.is_none() && y.is_none() {
            return false;
        }
        if y.is_none() {
            // `value`'s coefficient is a copy of `a`'s.
            match x {
                Some(x) => {
                    if x.tiles()
                        .iter()
                        .any(|t| overlaps((t.row0, t.col0, t.m.nrows(), t.m.ncols()), rect))
                        && !patch_sum_coef(m, Some(x), None, s, rect)
                    {
                        *m = x.clone();
                    }
                }
                None => return false,
            }
        } else if !patch_sum_coef(m, x, y, s, rect) {
            return false;
        }
    }
    i == a.terms.len() && j == b.terms.len()
}

/// Whether an entry in `rect` of the constant or a coefficient is NaN, infinite or beyond
/// ±[`MAX_MAGNITUDE`](crate::MAX_MAGNITUDE) (the test of [`Affine::first_non_finite`]).
fn non_finite_in(value: &Affine, (r0, c0, h, w): Rect) -> bool {
    let bad = |v: f64| !v.is_finite() || v.abs() > crate::error::MAX_MAGNITUDE;
    (c0..c0 + w).any(|j| (r0..r0 + h).any(|i| bad(value.constant[(i, j)])))
        || value
            .terms
            .iter()
            .any(|t| t.1.entries_in((r0, c0, h, w)).any(|e| bad(e.2)))
}

/// Context-free inference of the block heights and widths of a block matrix.
pub(crate) fn block_sizes(rows: &[Vec<Cell>]) -> (Vec<Option<usize>>, Vec<Option<usize>>) {
    let (h, w) = block_sizes_src(rows);
    (
        h.into_iter().map(|s| s.map(|s| s.0)).collect(),
        w.into_iter().map(|s| s.map(|s| s.0)).collect(),
    )
}

fn cell_shape(rows: &[Vec<Cell>], i: usize, j: usize) -> Option<(usize, usize)> {
    match &rows[i][j] {
        Cell::Expr(e) => e.shape(),
        Cell::Mirror => match rows.get(j).and_then(|r| r.get(i)) {
            Some(Cell::Expr(e)) if i != j => e.shape().map(|(r, c)| (c, r)),
            _ => None,
        },
        Cell::Zero => None,
    }
}

/// Whether a cell is an identity of inferred size (`I`, `-I`, `k*I`, `gamma * I`), so its
/// block row and column have the same size.
fn square_inferred(e: &Expr) -> bool {
    match &*e.0 {
        Node::Identity(None) => true,
        Node::Neg(a) | Node::Scale(_, a) => square_inferred(a),
        Node::Mul(a, b) => {
            (a.shape() == Some((1, 1)) && square_inferred(b))
                || (b.shape() == Some((1, 1)) && square_inferred(a))
        }
        Node::Add(a, b) | Node::Sub(a, b) => {
            e.shape().is_none() && (square_inferred(a) || square_inferred(b))
        }
        _ => false,
    }
}

fn block_sizes_src(rows: &[Vec<Cell>]) -> (Vec<Sized>, Vec<Sized>) {
    let nr = rows.len();
    let nc = rows.iter().map(Vec::len).max().unwrap_or(0);
    let mut h: Vec<Sized> = vec![None; nr];
    let mut w: Vec<Sized> = vec![None; nc];
    for i in 0..nr {
        for j in 0..rows[i].len() {
            if let Some((r, c)) = cell_shape(rows, i, j) {
                if h[i].is_none() {
                    h[i] = Some((r, (i, j)));
                }
                if w[j].is_none() {
                    w[j] = Some((c, (i, j)));
                }
            }
        }
    }
    let square = |i: usize, j: usize| match &rows[i][j] {
        Cell::Expr(e) => square_inferred(e),
        Cell::Mirror => {
            matches!(rows.get(j).and_then(|r| r.get(i)), Some(Cell::Expr(e)) if square_inferred(e))
        }
        Cell::Zero => false,
    };
    loop {
        let mut changed = false;
        for i in 0..nr {
            for j in 0..rows[i].len() {
                if square(i, j) {
                    if h[i].is_none() && w[j].is_some() {
                        h[i] = w[j];
                        changed = true;
                    } else if w[j].is_none() && h[i].is_some() {
                        w[j] = h[i];
                        changed = true;
                    }
                }
            }
        }
        if nr == nc {
            for i in 0..nr {
                if h[i].is_none() && w[i].is_some() {
                    h[i] = w[i];
                    changed = true;
                } else if w[i].is_none() && h[i].is_some() {
                    w[i] = h[i];
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    (h, w)
}

/// `max |a − b|` over the constant and every coefficient, relative to the larger entry
/// of `a` and `b`; returns the worst place `(relative difference, scalar)` if above the
/// tolerance.
fn compare(
    a: &Affine,
    b: &Affine,
    scale: f64,
    dl: Deadline,
) -> Result<Option<(f64, Option<usize>)>, LmiError> {
    let mut worst: Option<(f64, Option<usize>)> = None;
    let (r, c) = (a.nrows(), a.ncols());
    let every = dl.every(r * c);
    let mut n = 0usize;
    let mut check = |(d, mx, my): (f64, f64, f64), k: Option<usize>| {
        let s = scale.max(mx).max(my);
        if d > SYMMETRY_RTOL * s && worst.is_none_or(|w| d / s > w.0) {
            worst = Some((d / s, k));
        }
    };
    check(
        max_difference(r, c, |i, j| (a.constant[(i, j)], b.constant[(i, j)])),
        None,
    );
    let (mut i, mut j) = (0, 0);
    while i < a.terms.len() || j < b.terms.len() {
        dl.check_every(n, every, || "comparing mirrored blocks".to_string())?;
        n += 1;
        let ki = a.terms.get(i).map(|t| t.0).unwrap_or(usize::MAX);
        let kj = b.terms.get(j).map(|t| t.0).unwrap_or(usize::MAX);
        if ki < kj {
            check(coef_difference(Some(&a.terms[i].1), None), Some(ki));
            i += 1;
        } else if kj < ki {
            check(coef_difference(None, Some(&b.terms[j].1)), Some(kj));
            j += 1;
        } else {
            check(
                coef_difference(Some(&a.terms[i].1), Some(&b.terms[j].1)),
                Some(ki),
            );
            i += 1;
            j += 1;
        }
    }
    Ok(worst)
}

/// `(max |x − y|, max |x|, max |y|)` over the `r×c` pairs `(x, y) = f(i, j)`, without
/// forming `x − y` (the same maxima as `max_abs` of each).
fn max_difference(r: usize, c: usize, f: impl Fn(usize, usize) -> (f64, f64)) -> (f64, f64, f64) {
    let (mut d, mut mx, mut my) = (0.0f64, 0.0f64, 0.0f64);
    for j in 0..c {
        for i in 0..r {
            let (x, y) = f(i, j);
            d = d.max((x - y).abs());
            mx = mx.max(x.abs());
            my = my.max(y.abs());
        }
    }
    (d, mx, my)
}

/// [`max_difference`] of two coefficients (a missing one is zero), over their tiles.
fn coef_difference(x: Option<&Coef>, y: Option<&Coef>) -> (f64, f64, f64) {
    let at = |m: Option<&Coef>, i: usize, j: usize| m.map_or(0.0, |m| m.get(i, j));
    let (mut d, mut mx, mut my) = (0.0f64, 0.0f64, 0.0f64);
    for (i, j, v) in x.into_iter().flat_map(Coef::entries) {
        d = d.max((v - at(y, i, j)).abs());
        mx = mx.max(v.abs());
    }
    for (i, j, v) in y.into_iter().flat_map(Coef::entries) {
        d = d.max((at(x, i, j) - v).abs());
        my = my.max(v.abs());
    }
    (d, mx, my)
}

/// [`compare`] of the `h×w` block of `a` at `(r0, c0)` with the transpose of the block at
/// `(c0, r0)`, read in place.
fn compare_mirrored(
    a: &Affine,
    (r0, c0, h, w): (usize, usize, usize, usize),
    scale: f64,
    dl: Deadline,
) -> Result<Option<(f64, Option<usize>)>, LmiError> {
    let mut worst: Option<(f64, Option<usize>)> = None;
    let mut check = |(d, mx, my): (f64, f64, f64), k: Option<usize>| {
        let s = scale.max(mx).max(my);
        if d > SYMMETRY_RTOL * s && worst.is_none_or(|w| d / s > w.0) {
            worst = Some((d / s, k));
        }
    };
    let m = &a.constant;
    check(
        max_difference(h, w, |i, j| (m[(r0 + i, c0 + j)], m[(c0 + j, r0 + i)])),
        None,
    );
    let every = dl.every(h * w);
    let (q, qt) = ((r0, c0, h, w), (c0, r0, w, h));
    for (n, (k, m)) in a.terms.iter().enumerate() {
        dl.check_every(n, every, || "checking the symmetry".to_string())?;
        // Over the stored entries in the block (x) and in its mirror (y).
        let (mut d, mut mx, mut my) = (0.0f64, 0.0f64, 0.0f64);
        for (i, j, v) in m.entries_in(q) {
            d = d.max((v - m.get(j, i)).abs());
            mx = mx.max(v.abs());
        }
        for (i, j, v) in m.entries_in(qt) {
            d = d.max((m.get(j, i) - v).abs());
            my = my.max(v.abs());
        }
        check((d, mx, my), Some(*k));
    }
    Ok(worst)
}

/// The evaluated, normalised form of a constraint: `value ⪰ 0` (or `≻`, or `= 0`).
#[derive(Clone, Debug)]
pub(crate) struct Evaluated {
    pub value: Affine,
    /// Block heights (= widths) of the block matrix, when a side is one.
    pub partition: Option<Vec<usize>>,
}

impl Model {
    fn place_name(&self, k: Option<usize>) -> String {
        match k {
            None => "the constant part".to_string(),
            Some(k) => format!("the coefficient of {}", self.scalar_name(k)),
        }
    }

    /// A short human-readable rendering of an expression for messages.
    pub(crate) fn describe(&self, e: &Expr) -> String {
        let mut s = String::new();
        self.describe_into(e, &mut s, 0);
        if s.chars().count() > 80 {
            s = s.chars().take(77).collect::<String>() + "...";
        }
        s
    }

    fn describe_into(&self, e: &Expr, s: &mut String, prec: u8) {
        let paren = |s: &mut String, p: u8, open: bool| {
            if prec > p {
                s.push(if open { '(' } else { ')' });
            }
        };
        match &*e.0 {
            Node::Var(v) => s.push_str(
                self.vars
                    .get(v.index)
                    .filter(|_| v.model == self.id)
                    .map(|i| i.name.as_str())
                    .unwrap_or("<unknown variable>"),
            ),
            Node::Param(p) => s.push_str(
                self.params
                    .get(p.index)
                    .filter(|_| p.model == self.id)
                    .map(|i| i.name.as_str())
                    .unwrap_or("<unknown parameter>"),
            ),
            Node::Const(m) if m.nrows() == 1 && m.ncols() == 1 => {
                s.push_str(&format!("{}", m[(0, 0)]))
            }
            Node::Const(m) => s.push_str(&format!("[{} constant]", sz(m.nrows(), m.ncols()))),
            Node::Identity(_) => s.push('I'),
            Node::Zero(_) => s.push('0'),
            Node::Add(a, b) | Node::Sub(a, b) => {
                paren(s, 0, true);
                self.describe_into(a, s, 0);
                s.push_str(if matches!(&*e.0, Node::Add(..)) {
                    " + "
                } else {
                    " - "
                });
                self.describe_into(b, s, 1);
                paren(s, 0, false);
            }
            Node::Neg(a) => {
                s.push('-');
                self.describe_into(a, s, 2);
            }
            Node::Scale(k, a) => {
                s.push_str(&format!("{k}*"));
                self.describe_into(a, s, 2);
            }
            Node::Mul(a, b) => {
                paren(s, 1, true);
                self.describe_into(a, s, 1);
                s.push('*');
                self.describe_into(b, s, 2);
                paren(s, 1, false);
            }
            Node::Transpose(a) => {
                self.describe_into(a, s, 3);
                s.push('ᵀ');
            }
            Node::Trace(a) => {
                s.push_str("tr(");
                self.describe_into(a, s, 0);
                s.push(')');
            }
            Node::Block(rows) => s.push_str(&format!(
                "[{}×{} block matrix]",
                rows.len(),
                rows.first().map_or(0, Vec::len)
            )),
            Node::TooDeep => s.push_str("<expression too deep>"),
        }
    }

    /// Evaluates `e` with a size hint from the context.
    pub(crate) fn eval(&self, e: &Expr, hint: Hint) -> Result<Affine, LmiError> {
        use ErrorKind::*;
        let dl = self.deadline;
        let out = match &*e.0 {
            Node::Var(v) => {
                let info = self.vars.get(v.index).filter(|_| v.model == self.id);
                let Some(info) = info else {
                    return Err(LmiError::new(
                        UnknownVariable,
                        format!(
                            "uses a {} variable that is not declared in this model (it belongs to another Model)",
                            sz(v.rows, v.cols)
                        ),
                    ));
                };
                info.affine(dl)?
            }
            Node::Param(p) => {
                let info = self.params.get(p.index).filter(|_| p.model == self.id);
                let Some(info) = info else {
                    return Err(LmiError::new(
                        UnknownVariable,
                        format!(
                            "uses a {} parameter that is not declared in this model (it belongs to another Model)",
                            sz(p.rows, p.cols)
                        ),
                    ));
                };
                Affine::constant(info.value.clone())
            }
            Node::Const(m) => {
                let a = Affine::constant(m.clone());
                if let Some((_, i, j)) = a.first_non_finite(dl)? {
                    return Err(LmiError::new(
                        NonFinite,
                        format!(
                            "a {} constant matrix has {:e} at entry ({}, {}) (NaN, infinite or beyond ±MAX_MAGNITUDE = 1e150)",
                            sz(m.nrows(), m.ncols()),
                            m[(i, j)],
                            i + 1,
                            j + 1
                        ),
                    ));
                }
                a
            }
            Node::Identity(n) => {
                let n = match (*n, hint) {
                    (Some(n), _) => n,
                    (None, (Some(r), Some(c))) if r != c => {
                        return Err(LmiError::new(
                            Dimension,
                            format!(
                                "I would have to be {} here, but an identity is square",
                                sz(r, c)
                            ),
                        ))
                    }
                    (None, (Some(n), _)) | (None, (None, Some(n))) => n,
                    (None, (None, None)) => {
                        return Err(LmiError::new(
                            CannotInferSize,
                            "cannot infer the size of I here; write eye(n)",
                        ))
                    }
                };
                check_dense("the identity", n, n, 0)?;
                Affine::constant(Mat::identity(n, n))
            }
            Node::Zero(s) => match (*s, hint) {
                (Some((r, c)), _) | (None, (Some(r), Some(c))) => {
                    check_dense("the zero matrix", r, c, 0)?;
                    Affine::zeros(r, c)
                }
                _ => {
                    return Err(LmiError::new(
                        CannotInferSize,
                        "cannot infer the size of 0 here; write zeros(rows, cols)",
                    ))
                }
            },
            Node::Add(a, b) | Node::Sub(a, b) => {
                let h = e.shape().map(|(r, c)| (Some(r), Some(c))).unwrap_or(hint);
                let x = self.eval(a, h)?;
                let y = self.eval(b, h)?;
                let sub = matches!(&*e.0, Node::Sub(..));
                if (x.nrows(), x.ncols()) != (y.nrows(), y.ncols()) {
                    return Err(LmiError::new(
                        Dimension,
                        format!(
                            "cannot {} {} and {} in `{}`",
                            if sub { "subtract" } else { "add" },
                            sz(x.nrows(), x.ncols()),
                            sz(y.nrows(), y.ncols()),
                            self.describe(e)
                        ),
                    ));
                }
                check_dense(
                    "the sum",
                    x.nrows(),
                    x.ncols(),
                    x.terms.len() + y.terms.len(),
                )?;
                x.add_scaled(&y, if sub { -1.0 } else { 1.0 }, dl)?
            }
            Node::Neg(a) => self.eval(a, hint)?.scale(-1.0, dl)?,
            Node::Scale(k, a) => {
                if !k.is_finite() {
                    return Err(LmiError::new(
                        NonFinite,
                        format!(
                            "the scalar factor {k} in `{}` is not finite",
                            self.describe(e)
                        ),
                    ));
                }
                self.eval(a, hint)?.scale(*k, dl)?
            }
            Node::Transpose(a) => self.eval(a, (hint.1, hint.0))?.transpose(dl)?,
            Node::Trace(a) => {
                let x = self.eval(a, (None, None))?;
                if x.nrows() != x.ncols() {
                    return Err(LmiError::new(
                        Dimension,
                        format!(
                            "tr() needs a square matrix, `{}` is {}",
                            self.describe(a),
                            sz(x.nrows(), x.ncols())
                        ),
                    ));
                }
                x.trace(dl)?
            }
            Node::Mul(a, b) => self.eval_mul(e, a, b, hint)?,
            Node::Block(rows) => self.eval_block(rows, false)?.affine,
            Node::TooDeep => return Err(crate::expr::too_deep_error()),
        };
        Ok(out)
    }

    fn eval_mul(&self, e: &Expr, a: &Expr, b: &Expr, hint: Hint) -> Result<Affine, LmiError> {
        let (sa, sb) = (a.shape(), b.shape());
        let (ha, hb): (Hint, Hint) = match (sa, sb) {
            (Some(x), Some(y)) => ((Some(x.0), Some(x.1)), (Some(y.0), Some(y.1))),
            (Some((1, 1)), None) => ((Some(1), Some(1)), hint),
            (None, Some((1, 1))) => (hint, (Some(1), Some(1))),
            (Some(x), None) => ((Some(x.0), Some(x.1)), (Some(x.1), hint.1)),
            (None, Some(y)) => ((hint.0, Some(y.0)), (Some(y.0), Some(y.1))),
            (None, None) => ((hint.0, None), (None, hint.1)),
        };
        let x = self.eval(a, ha)?;
        let y = self.eval(b, hb)?;
        if !x.is_constant() && !y.is_constant() {
            let name = |v: &Affine| self.var_of_scalar(v.terms[0].0).name.clone();
            return Err(LmiError::new(
                ErrorKind::NotAffine,
                format!(
                    "`{}` multiplies two expressions that both depend on variables ({} and {}); the product is not affine",
                    self.describe(e),
                    name(&x),
                    name(&y)
                ),
            ));
        }
        let unknowns = x.terms.len() + y.terms.len();
        let dl = self.deadline;
        if x.ncols() == y.nrows() {
            check_dense("the product", x.nrows(), y.ncols(), unknowns)?;
            if x.is_constant() {
                Affine::lmul(&x.constant, &y, dl)
            } else {
                Affine::rmul(&x, &y.constant, dl)
            }
        } else if x.nrows() == 1 && x.ncols() == 1 {
            check_dense("the product", y.nrows(), y.ncols(), unknowns)?;
            Affine::scalar_mul(&x, &y, dl)
        } else if y.nrows() == 1 && y.ncols() == 1 {
            check_dense("the product", x.nrows(), x.ncols(), unknowns)?;
            Affine::scalar_mul(&y, &x, dl)
        } else {
            Err(LmiError::new(
                ErrorKind::Dimension,
                format!(
                    "cannot multiply {} by {} in `{}`",
                    sz(x.nrows(), x.ncols()),
                    sz(y.nrows(), y.ncols()),
                    self.describe(e)
                ),
            ))
        }
    }

    /// Evaluates a block matrix; with `symmetric` the explicit mirrored pairs must be
    /// transposes of each other. Returns the matrix, the block heights and widths and the
    /// unknowns of each cell.
    pub(crate) fn eval_block(
        &self,
        rows: &[Vec<Cell>],
        symmetric: bool,
    ) -> Result<EvaluatedBlock, LmiError> {
        use ErrorKind::*;
        let nr = rows.len();
        if nr == 0 || rows[0].is_empty() {
            return Err(LmiError::new(Dimension, "an empty block matrix"));
        }
        let nc = rows[0].len();
        for (i, r) in rows.iter().enumerate() {
            if r.len() != nc {
                return Err(LmiError::new(
                    Dimension,
                    format!(
                        "block row {} has {} blocks but block row 1 has {}",
                        i + 1,
                        r.len(),
                        nc
                    ),
                )
                .at_block(i + 1, r.len().min(nc).max(1)));
            }
        }
        let (h, w) = block_sizes_src(rows);
        // Every explicit block must agree with its block row and column.
        for i in 0..nr {
            for j in 0..nc {
                if let Some((r, c)) = cell_shape(rows, i, j) {
                    let (hi, (si, sj)) = h[i].expect("set from this cell or earlier");
                    if r != hi {
                        return Err(LmiError::new(
                            Dimension,
                            format!(
                                "the block is {} but block row {} is {} high (block ({}, {}) has {} rows)",
                                sz(r, c), i + 1, hi, si + 1, sj + 1, hi
                            ),
                        )
                        .at_block(i + 1, j + 1));
                    }
                    let (wj, (si, sj)) = w[j].expect("set from this cell or earlier");
                    if c != wj {
                        return Err(LmiError::new(
                            Dimension,
                            format!(
                                "the block is {} but block column {} is {} wide (block ({}, {}) has {} columns)",
                                sz(r, c), j + 1, wj, si + 1, sj + 1, wj
                            ),
                        )
                        .at_block(i + 1, j + 1));
                    }
                }
            }
        }
        if h.iter().chain(&w).any(Option::is_none) {
            // A block whose own size is unknown because it is wrong inside: report that.
            for i in 0..nr {
                for j in 0..nc {
                    if let Cell::Expr(e) = &rows[i][j] {
                        if e.shape().is_none() {
                            match self.eval(e, (h[i].map(|s| s.0), w[j].map(|s| s.0))) {
                                Err(err) if err.kind() != CannotInferSize => {
                                    return Err(err.at_block(i + 1, j + 1))
                                }
                                _ => {}
                            }
                        }
                    }
                }
            }
        }
        if let Some(i) = h.iter().position(Option::is_none) {
            return Err(LmiError::new(
                CannotInferSize,
                format!(
                    "cannot infer the height of block row {}: no block in it has a known size",
                    i + 1
                ),
            )
            .at_block(i + 1, 1));
        }
        if let Some(j) = w.iter().position(Option::is_none) {
            return Err(LmiError::new(
                CannotInferSize,
                format!(
                    "cannot infer the width of block column {}: no block in it has a known size",
                    j + 1
                ),
            )
            .at_block(1, j + 1));
        }
        let h: Vec<usize> = h.into_iter().map(|s| s.unwrap().0).collect();
        let w: Vec<usize> = w.into_iter().map(|s| s.unwrap().0).collect();
        // The assembled matrix, before any block is evaluated (sizes near usize::MAX
        // saturate instead of wrapping).
        let total = |v: &[usize]| v.iter().fold(0usize, |a, &b| a.saturating_add(b));
        check_dense("the block matrix", total(&h), total(&w), 0)?;
        let dl = self.deadline;
        let mut grid: Vec<Vec<Option<Affine>>> = vec![vec![None; nc]; nr];
        for i in 0..nr {
            for j in 0..nc {
                let at = |e: LmiError| e.at_block(i + 1, j + 1);
                dl.check(|| "evaluating a block matrix".to_string())
                    .map_err(at)?;
                match &rows[i][j] {
                    Cell::Expr(e) => {
                        let v = self.eval(e, (Some(h[i]), Some(w[j]))).map_err(at)?;
                        if (v.nrows(), v.ncols()) != (h[i], w[j]) {
                            return Err(at(LmiError::new(
                                Dimension,
                                format!(
                                    "the block is {} but its block row and column make it {}",
                                    sz(v.nrows(), v.ncols()),
                                    sz(h[i], w[j])
                                ),
                            )));
                        }
                        grid[i][j] = Some(v);
                    }
                    Cell::Zero => grid[i][j] = Some(Affine::zeros(h[i], w[j])),
                    Cell::Mirror => {}
                }
            }
        }
        for i in 0..nr {
            for j in 0..nc {
                if !matches!(rows[i][j], Cell::Mirror) {
                    continue;
                }
                let at = |e: LmiError| e.at_block(i + 1, j + 1);
                if i == j {
                    return Err(at(LmiError::new(
                        MirrorMismatch,
                        "a diagonal block cannot be `*` (it has no mirror)",
                    )));
                }
                if nr != nc {
                    return Err(at(LmiError::new(
                        Dimension,
                        format!("`*` needs a square block layout, this one is {nr}×{nc} blocks"),
                    )));
                }
                match &rows[j][i] {
                    Cell::Mirror => {
                        return Err(at(LmiError::new(
                            MirrorMismatch,
                            format!(
                                "both ({}, {}) and ({}, {}) are `*`; one of them must be written",
                                i + 1,
                                j + 1,
                                j + 1,
                                i + 1
                            ),
                        )))
                    }
                    _ => {
                        let t = grid[j][i]
                            .as_ref()
                            .expect("evaluated above")
                            .transpose(dl)
                            .map_err(at)?;
                        if (t.nrows(), t.ncols()) != (h[i], w[j]) {
                            return Err(at(LmiError::new(
                                Dimension,
                                format!(
                                    "`*` stands for the transpose of block ({}, {}), which is {}, but its place is {}",
                                    j + 1, i + 1, sz(t.ncols(), t.nrows()), sz(h[i], w[j])
                                ),
                            )));
                        }
                        grid[i][j] = Some(t);
                    }
                }
            }
        }
        if symmetric && nr == nc {
            for i in 0..nr {
                for j in 0..i {
                    if let (Cell::Expr(_), Cell::Expr(_)) = (&rows[i][j], &rows[j][i]) {
                        let lower = grid[i][j].as_ref().unwrap();
                        let upper_t = grid[j][i].as_ref().unwrap().transpose(dl)?;
                        if (lower.nrows(), lower.ncols()) != (upper_t.nrows(), upper_t.ncols()) {
                            return Err(LmiError::new(
                                MirrorMismatch,
                                format!(
                                    "the block is {} but its mirror ({}, {}) is {}; they cannot be transposes",
                                    sz(lower.nrows(), lower.ncols()), j + 1, i + 1,
                                    sz(upper_t.ncols(), upper_t.nrows())
                                ),
                            )
                            .at_block(i + 1, j + 1));
                        }
                        if let Some((d, k)) = compare(lower, &upper_t, 0.0, dl)
                            .map_err(|e| e.at_block(i + 1, j + 1))?
                        {
                            return Err(LmiError::new(
                                MirrorMismatch,
                                format!(
                                    "the {} block is not the transpose of its mirror ({}, {}) ({}): relative difference {:.3e} in {}",
                                    sz(lower.nrows(), lower.ncols()), j + 1, i + 1,
                                    sz(upper_t.ncols(), upper_t.nrows()), d, self.place_name(k)
                                ),
                            )
                            .at_block(i + 1, j + 1));
                        }
                    }
                }
            }
        }
        let grid: Vec<Vec<Affine>> = grid
            .into_iter()
            .map(|r| {
                r.into_iter()
                    .map(|c| c.expect("all cells filled"))
                    .collect()
            })
            .collect();
        let mut keys: Vec<usize> = grid
            .iter()
            .flatten()
            .flat_map(|a| a.terms.iter().map(|t| t.0))
            .collect();
        keys.sort_unstable();
        keys.dedup();
        check_dense("the block matrix", total(&h), total(&w), keys.len())?;
        let cell_keys = grid
            .iter()
            .map(|r| {
                r.iter()
                    .map(|a| a.terms.iter().map(|t| t.0).collect())
                    .collect()
            })
            .collect();
        Ok(EvaluatedBlock {
            affine: Affine::assemble(grid, &h, &w, dl)?,
            heights: h,
            widths: w,
            cell_keys,
        })
    }

    /// Evaluates one side of a constraint (a block matrix is checked for mirrors): its
    /// value, its partition (block heights, when they equal the widths) and, for a block
    /// matrix, its layout.
    fn eval_side(&self, e: &Expr, hint: Hint) -> Result<Side, LmiError> {
        match &*e.0 {
            Node::Block(rows) => {
                let b = self.eval_block(rows, true)?;
                let partition = (b.heights == b.widths).then(|| b.heights.clone());
                let layout = BlockLayout {
                    params: rows
                        .iter()
                        .map(|r| {
                            r.iter()
                                .map(|c| match c {
                                    Cell::Expr(e) => params_of(&[e]),
                                    _ => Vec::new(),
                                })
                                .collect()
                        })
                        .collect(),
                    row_offsets: offsets(&b.heights),
                    col_offsets: offsets(&b.widths),
                    heights: b.heights,
                    widths: b.widths,
                    cell_keys: b.cell_keys,
                };
                Ok((b.affine, partition, Some(layout)))
            }
            _ => Ok((
                self.eval(e, hint).map_err(|e| e.at_block(1, 1))?,
                None,
                None,
            )),
        }
    }

    /// Evaluates a constraint to its normalised form `F(x) ⪰ 0` / `F(x) = 0`, with every
    /// check; also returns what a re-evaluation after a parameter change can re-use
    /// ([`EvalCache`]) when the constraint uses a parameter.
    pub(crate) fn eval_constraint(
        &self,
        c: &Constraint,
    ) -> Result<(Evaluated, Option<EvalCache>), LmiError> {
        use ErrorKind::*;
        let hint = |s: Option<(usize, usize)>| s.map_or((None, None), |(r, c)| (Some(r), Some(c)));
        let lhs_first = c.lhs.shape().is_some() || matches!(&*c.lhs.0, Node::Block(_));
        let ((l, pl, ll), (r, pr, lr)) = if lhs_first {
            let l = self.eval_side(&c.lhs, hint(c.rhs.shape()))?;
            let r = self.eval_side(&c.rhs, (Some(l.0.nrows()), Some(l.0.ncols())))?;
            (l, r)
        } else {
            let r = self.eval_side(&c.rhs, (None, None))?;
            let l = self.eval_side(&c.lhs, (Some(r.0.nrows()), Some(r.0.ncols())))?;
            (l, r)
        };
        let params = [params_of(&[&c.lhs]), params_of(&[&c.rhs])];
        if (l.nrows(), l.ncols()) != (r.nrows(), r.ncols()) {
            return Err(LmiError::new(
                Dimension,
                format!(
                    "the left side is {} but the right side is {}",
                    sz(l.nrows(), l.ncols()),
                    sz(r.nrows(), r.ncols())
                ),
            )
            .at_block(1, 1));
        }
        if l.nrows() == 0 || l.ncols() == 0 {
            // An empty LMI used to be laid out as a `Psd(0)` block, shifting the shared
            // diagonal block's index (found by tests/fuzz_lowering.rs).
            return Err(LmiError::new(
                Dimension,
                format!(
                    "the constraint is empty ({}); every side has no entry",
                    sz(l.nrows(), l.ncols())
                ),
            )
            .at_block(1, 1));
        }
        let dl = self.deadline;
        // The sides are kept for a re-evaluation only when a parameter is used; otherwise
        // the value is formed in the matrices of one of them.
        let keep = !params[0].is_empty() || !params[1].is_empty();
        let (value, sides) = match (c.sense, keep) {
            (Sense::Ge | Sense::Gt | Sense::Eq, true) => {
                (l.add_scaled(&r, -1.0, dl)?, Some([l, r]))
            }
            (Sense::Le | Sense::Lt, true) => (r.add_scaled(&l, -1.0, dl)?, Some([l, r])),
            (Sense::Ge | Sense::Gt | Sense::Eq, false) => (l.add_scaled_into(&r, -1.0, dl)?, None),
            (Sense::Le | Sense::Lt, false) => (r.add_scaled_into(&l, -1.0, dl)?, None),
        };
        if let Some((k, i, j)) = value.first_non_finite(dl)? {
            return Err(LmiError::new(
                NonFinite,
                format!(
                    "{} is {:e} at entry ({}, {}) of the {} matrix: NaN, infinite or beyond ±MAX_MAGNITUDE = {:e} (overflow in the data?)",
                    self.place_name(k),
                    match k {
                        None => value.constant[(i, j)],
                        Some(k) => value.coef(k).map_or(f64::NAN, |c| c.get(i, j)),
                    },
                    i + 1,
                    j + 1,
                    sz(value.nrows(), value.ncols()),
                    crate::error::MAX_MAGNITUDE
                ),
            )
            .at_block(1, 1));
        }
        let partition = pl
            .or(pr)
            .filter(|p| p.iter().sum::<usize>() == value.nrows());
        if c.sense != Sense::Eq {
            if value.nrows() != value.ncols() {
                return Err(LmiError::new(
                    Dimension,
                    format!(
                        "a matrix inequality must be square; this one is {}",
                        sz(value.nrows(), value.ncols())
                    ),
                )
                .at_block(1, 1));
            }
            self.check_symmetric(&value, partition.as_deref())?;
        }
        let cache = match sides {
            Some(sides) => Some(EvalCache {
                scale: symmetry_scale(&value, dl)?,
                sides,
                layouts: [ll, lr],
                params,
            }),
            None => None,
        };
        Ok((Evaluated { value, partition }, cache))
    }

    /// `value − valueᵀ` must vanish in every coefficient, block by block (checking the
    /// model's deadline per pair of blocks and inside each).
    fn check_symmetric(&self, value: &Affine, partition: Option<&[usize]>) -> Result<(), LmiError> {
        let n = value.nrows();
        let whole = [n];
        let part = partition.unwrap_or(&whole);
        let dl = self.deadline;
        let scale = symmetry_scale(value, dl)?;
        let offs = offsets(part);
        for (bi, (&oi, &hi)) in offs.iter().zip(part).enumerate() {
            for (bj, (&oj, &hj)) in offs.iter().zip(part).enumerate().take(bi + 1) {
                if let Some((d, k)) = compare_mirrored(value, (oi, oj, hi, hj), scale, dl)? {
                    let err = if bi == bj {
                        LmiError::new(
                            ErrorKind::NotSymmetric,
                            format!(
                                "the {} diagonal block is not symmetric: relative asymmetry {:.3e} in {} (lmi-dsl does not symmetrise; write sm(X) for X + Xᵀ)",
                                sz(hi, hi), d, self.place_name(k)
                            ),
                        )
                    } else {
                        LmiError::new(
                            ErrorKind::MirrorMismatch,
                            format!(
                                "the {} block is not the transpose of block ({}, {}) ({}): relative difference {:.3e} in {}",
                                sz(hi, hj), bj + 1, bi + 1, sz(hj, hi), d, self.place_name(k)
                            ),
                        )
                    };
                    return Err(err.at_block(bi + 1, bj + 1));
                }
            }
        }
        Ok(())
    }
}

impl Model {
    /// Re-evaluates a constraint after parameter `param` changed, re-using `cache`: only the
    /// cells of a block-matrix side that use `param` are evaluated again, written into the
    /// kept side, and `ev.value` is recomputed in their rectangles (and those of their
    /// mirrors), with the checks of [`Model::eval_constraint`] on what changed. Returns
    /// `false` when that does not apply (both sides, or a side that is not a block matrix,
    /// use `param`) or a check fails; `ev` and `cache` may then be partly updated and the
    /// caller evaluates the constraint in full (which reports the error, if any).
    pub(crate) fn patch_constraint(
        &self,
        c: &Constraint,
        ev: &mut Evaluated,
        cache: &mut EvalCache,
        param: usize,
    ) -> bool {
        let uses = [
            cache.params[0].contains(&param),
            cache.params[1].contains(&param),
        ];
        let side = match uses {
            [true, false] => 0,
            [false, true] => 1,
            _ => return false,
        };
        let (Some(layout), Node::Block(rows)) = (
            cache.layouts[side].as_ref(),
            &*if side == 0 { &c.lhs } else { &c.rhs }.0,
        ) else {
            return false;
        };
        let rect = |i: usize, j: usize| {
            (
                layout.row_offsets[i],
                layout.col_offsets[j],
                layout.heights[i],
                layout.widths[j],
            )
        };
        // The cells that use the parameter, evaluated again as `eval_block` does.
        let mut changed: Vec<(usize, usize, Affine)> = Vec::new();
        for (i, row) in rows.iter().enumerate() {
            for (j, cell) in row.iter().enumerate() {
                let Cell::Expr(e) = cell else { continue };
                if !layout.params[i][j].contains(&param) {
                    continue;
                }
                let Ok(v) = self.eval(e, (Some(layout.heights[i]), Some(layout.widths[j]))) else {
                    return false;
                };
                let same_keys = v.terms.len() == layout.cell_keys[i][j].len()
                    && v.terms
                        .iter()
                        .zip(&layout.cell_keys[i][j])
                        .all(|(t, k)| t.0 == *k);
                if (v.nrows(), v.ncols()) != (layout.heights[i], layout.widths[j]) || !same_keys {
                    return false;
                }
                changed.push((i, j, v));
            }
        }
        // Explicit mirrored pairs must still be transposes (`eval_block`'s check).
        let sides = &mut cache.sides;
        for (i, j, v) in &changed {
            let (i, j) = (*i, *j);
            if i == j || !matches!(rows[j][i], Cell::Expr(_)) {
                continue;
            }
            let other = match changed.iter().find(|t| (t.0, t.1) == (j, i)) {
                Some(t) => t.2.clone(),
                None => match read_cell(&sides[side], rect(j, i), &layout.cell_keys[j][i]) {
                    Some(a) => a,
                    None => return false,
                },
            };
            let (lower, upper) = if i > j { (v, &other) } else { (&other, v) };
            let Ok(upper_t) = upper.transpose(Deadline::NONE) else {
                return false;
            };
            if !matches!(compare(lower, &upper_t, 0.0, Deadline::NONE), Ok(None)) {
                return false;
            }
        }
        // Write the cells (and their `*` mirrors) into the kept side.
        let mut rects: Vec<Rect> = Vec::new();
        for (i, j, v) in &changed {
            let (i, j) = (*i, *j);
            let (r0, c0, _, _) = rect(i, j);
            if !write_cell(&mut sides[side], r0, c0, v, false) {
                return false;
            }
            rects.push(rect(i, j));
            if i != j && matches!(rows[j][i], Cell::Mirror) {
                let (r0, c0, _, _) = rect(j, i);
                if !write_cell(&mut sides[side], r0, c0, v, true) {
                    return false;
                }
                rects.push(rect(j, i));
            }
        }
        // The value in those rectangles, as `eval_constraint` forms it.
        let [l, r] = &*sides;
        let (a, b) = match c.sense {
            Sense::Ge | Sense::Gt | Sense::Eq => (l, r),
            Sense::Le | Sense::Lt => (r, l),
        };
        for &q in &rects {
            if !patch_sum(&mut ev.value, a, b, -1.0, q) || non_finite_in(&ev.value, q) {
                return false;
            }
        }
        if c.sense != Sense::Eq {
            // Block pairs that do not touch a changed rectangle passed with the old scale, so
            // they pass with any larger one; otherwise everything is checked again.
            let Ok(scale) = symmetry_scale(&ev.value, Deadline::NONE) else {
                return false;
            };
            let n = ev.value.nrows();
            let whole = [n];
            let part = ev.partition.as_deref().unwrap_or(&whole);
            let offs = offsets(part);
            for (bi, (&oi, &hi)) in offs.iter().zip(part).enumerate() {
                for (&oj, &hj) in offs.iter().zip(part).take(bi + 1) {
                    let (q, qt) = ((oi, oj, hi, hj), (oj, oi, hj, hi));
                    let touched = scale < cache.scale
                        || rects.iter().any(|&x| overlaps(x, q) || overlaps(x, qt));
                    if touched
                        && !matches!(
                            compare_mirrored(&ev.value, q, scale, Deadline::NONE),
                            Ok(None)
                        )
                    {
                        return false;
                    }
                }
            }
            cache.scale = scale;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    //! The cached re-evaluation after a parameter change ([`Model::patch_constraint`]) must
    //! give bit for bit what a full evaluation gives.
    use crate::prelude::*;
    use faer::{mat, Mat};

    fn bits(m: &Mat<f64>) -> Vec<u64> {
        (0..m.ncols())
            .flat_map(|j| (0..m.nrows()).map(move |i| m[(i, j)].to_bits()))
            .collect()
    }

    /// Every constraint's kept value is the one a fresh evaluation gives, to the bit.
    fn assert_fresh(m: &Model) {
        for c in &m.constraints {
            let (fresh, _) = m.eval_constraint(&c.constraint).expect("evaluates");
            let (a, b) = (&c.evaluated.value, &fresh.value);
            assert_eq!(bits(&a.constant), bits(&b.constant), "{}: constant", c.name);
            assert_eq!(a.terms.len(), b.terms.len(), "{}", c.name);
            for (x, y) in a.terms.iter().zip(&b.terms) {
                assert_eq!(x.0, y.0, "{}", c.name);
                let rects = |c: &crate::affine::Coef| {
                    c.tiles()
                        .iter()
                        .map(|t| (t.row0, t.col0, t.m.nrows(), t.m.ncols(), bits(&t.m)))
                        .collect::<Vec<_>>()
                };
                assert_eq!(rects(&x.1), rects(&y.1), "{}: term {}", c.name, x.0);
            }
            assert_eq!(c.evaluated.partition, fresh.partition, "{}", c.name);
        }
    }

    #[test]
    fn patched_cells_match_a_full_evaluation() {
        let a = mat![[0.0, 1.0], [-2.0, -3.0]];
        let e = mat![[1.0, 0.0], [0.0, 3.5e-7]];
        let bu = mat![[0.0], [1.0]];
        let q_f = mat![[1.0, 0.0], [0.5, 2.0]];
        let mut m = Model::new();
        let p = m.sym("P", 2);
        let y = m.full("Y", 1, 2);
        let r_f = m.param("R_F", mat![[1.0]]);
        let w = m.param("W", Mat::identity(2, 2));
        let s = m.param_scalar("s", 1.0);
        m.add("P > 0", lmi! { p > 0 }).unwrap();
        // Theorem 1's shape: the parameter in an off-diagonal cell mirrored by `*`.
        m.add(
            "cost",
            lmi! {
                [ sm(&a * p * e.t() + &bu * y * e.t()), &e * p * &q_f, &e * y.t() * r_f ;
                  *,                                     -I,            0 ;
                  *,                                     *,             -I ] < 0
            },
        )
        .unwrap();
        // Explicit mirrored cells that both use the parameter.
        m.add("pair", lmi! { [ p, w ; w.t(), p + I ] >= 0 })
            .unwrap();
        // A diagonal cell, and the parameter on both sides (the full evaluation).
        m.add("diag", lmi! { [ p + w, 0 ; 0, eye(1) ] >= s * I })
            .unwrap();
        // Block heights that differ from the widths (no partition: one symmetry check).
        let u = m.param("U", mat![[1.0, 0.0]]);
        let (e1, e2) = (mat![[1.0, 0.0]], mat![[0.0, 1.0]]);
        m.add("rows", lmi! { [ u + &e1 * p ; &e2 * p ] >= 0 })
            .unwrap();
        m.minimize(tr(p)).unwrap();
        assert_fresh(&m);
        for &r in &[2.0, 0.0, -1e-3, 1e6, 1e-9, 0.5] {
            m.set_param(r_f, mat![[r]]).unwrap();
            assert_fresh(&m);
        }
        for &x in &[0.01, 10.0, 0.1, 1.0] {
            m.set_param(u, mat![[x, 0.0]]).unwrap();
            assert_fresh(&m);
            let wk = mat![[x, 0.3 * x], [0.3 * x, 0.0]];
            m.set_param(w, wk).unwrap();
            assert_fresh(&m);
            m.set_param_scalar(s, x).unwrap();
            assert_fresh(&m);
        }
        // A value that breaks symmetry is an error and leaves the model as it was.
        let before: Vec<Vec<u64>> = m
            .constraints
            .iter()
            .map(|c| bits(&c.evaluated.value.constant))
            .collect();
        let err = m.set_param(w, mat![[1.0, 2.0], [0.0, 1.0]]).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::NotSymmetric, "{err}");
        assert!(err.to_string().contains("diag"), "{err}");
        assert_fresh(&m);
        assert_eq!(m.param_value(w).unwrap()[(0, 0)], 1.0);
        let after: Vec<Vec<u64>> = m
            .constraints
            .iter()
            .map(|c| bits(&c.evaluated.value.constant))
            .collect();
        assert_eq!(before, after);
        let err = m.set_param(u, mat![[1.0, 1.0]]).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::NotSymmetric, "{err}");
        assert_fresh(&m);
        assert!(m
            .constraints
            .iter()
            .all(|c| c.params.is_empty() || c.cache.is_some()));
    }

    /// [`patched_cells_match_a_full_evaluation`] with variables large enough to be stored
    /// as tiles (a 20×20 `P`): the patched tiles are the fresh ones, bit for bit.
    #[test]
    fn patched_tiled_cells_match_a_full_evaluation() {
        let n = 20;
        let a = Mat::from_fn(n, n, |i, j| {
            if i == j {
                -1.0 - 0.1 * i as f64
            } else if j == i + 1 {
                0.7
            } else {
                0.0
            }
        });
        let e = Mat::from_fn(
            n,
            n,
            |i, j| if i == j { 1.0 + 0.01 * i as f64 } else { 0.0 },
        );
        let bu = Mat::from_fn(n, 3, |i, j| ((i + 2 * j) % 5) as f64 * 0.3 - 0.6);
        let q_f = Mat::from_fn(n, n, |i, j| {
            if i >= j {
                0.1 * (1 + i - j) as f64
            } else {
                0.0
            }
        });
        let mut m = Model::new();
        let p = m.sym("P", n);
        let y = m.full("Y", 3, n);
        let r_f = m.param("R_F", Mat::identity(3, 3));
        let w = m.param("W", Mat::identity(n, n));
        m.add("P > 0", lmi! { p > 0 }).unwrap();
        m.add(
            "cost",
            lmi! {
                [ sm(&a * p * e.t() + &bu * y * e.t()), &e * p * &q_f, &e * y.t() * r_f ;
                  *,                                     -I,            0 ;
                  *,                                     *,             -I ] < 0
            },
        )
        .unwrap();
        m.add("pair", lmi! { [ p, w ; w.t(), p + I ] >= 0 })
            .unwrap();
        m.minimize(tr(p)).unwrap();
        assert_fresh(&m);
        for &r in &[2.0, 0.0, -1e-3, 1e6, 0.5] {
            m.set_param(r_f, Mat::from_fn(3, 3, |i, j| if i == j { r } else { 0.0 }))
                .unwrap();
            assert_fresh(&m);
            let wk = Mat::from_fn(n, n, |i, j| r * (1.0 + (i.min(j) as f64) * 0.01));
            m.set_param(w, wk).unwrap();
            assert_fresh(&m);
        }
        assert!(m
            .constraints
            .iter()
            .any(|c| c
                .evaluated
                .value
                .terms
                .iter()
                .any(|t| t.1.tiles().len() > 1)));
        assert!(m
            .constraints
            .iter()
            .all(|c| c.params.is_empty() || c.cache.is_some()));
    }
}
