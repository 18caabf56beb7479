//! Symbolic affine matrix expressions: variables, parameters and constants combined with
//! `+`, `-`, `*`, scalar multiples, transposes, [`sm`], [`tr`] and block matrices.
//!
//! An [`Expr`] is a cheap-to-clone tree. It is evaluated against a [`Model`](crate::Model)
//! only when a constraint or objective is added (and again when a [`Param`] changes), so
//! sizes of `I` and `0` can be inferred from their place in a block matrix and every error
//! can name its constraint and block.

use faer::{Mat, MatRef};
use std::ops::{Add, Mul, Neg, Sub};
use std::sync::Arc;

/// A matrix variable declared in a [`Model`](crate::Model) (a cheap `Copy` handle).
///
/// Use it directly in expressions: `a.t() * p + p * a`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Var {
    pub(crate) model: u64,
    pub(crate) index: usize,
    pub(crate) rows: usize,
    pub(crate) cols: usize,
}

impl Var {
    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.rows
    }
    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.cols
    }
    /// The transpose `Xᵀ`.
    pub fn t(self) -> Expr {
        self.into_expr().t()
    }
}

/// A named constant matrix declared in a [`Model`](crate::Model) whose value can be changed
/// with [`Model::set_param`](crate::Model::set_param) and the model re-solved without being
/// lowered again (a `Copy` handle).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Param {
    pub(crate) model: u64,
    pub(crate) index: usize,
    pub(crate) rows: usize,
    pub(crate) cols: usize,
}

impl Param {
    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.rows
    }
    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.cols
    }
    /// The transpose.
    pub fn t(self) -> Expr {
        self.into_expr().t()
    }
}

/// The identity matrix whose size is inferred from where it stands (its block row and
/// column in a block matrix, the other operand of a sum or product, the other side of an
/// LMI). Write `I`, `-I`, `gamma * I`; use [`eye`] for an explicit size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct I;

/// An affine matrix expression in the variables of a model (see the
/// [module documentation](self)). The second field is the tree's depth (a leaf is 1).
#[derive(Clone, Debug)]
pub struct Expr(pub(crate) Arc<Node>, pub(crate) u32);

/// The deepest an expression tree may be (levels of nested operations). Trees are
/// evaluated, described and dropped by recursion, and a deeper one overflowed the stack and
/// aborted the process: `e = e + 0.0` twelve thousand times on an 8 MB main thread. An
/// operation that would pass the limit gives an expression that holds only the error, and
/// every use of it ([`Model::add`](crate::Model::add), objectives) reports
/// [`ErrorKind::TooLarge`](crate::ErrorKind::TooLarge). A thousand levels take well under
/// 1 MB of stack (a 2 MB test thread evaluates them, `lmi-dsl/tests/errors.rs`); a sum of
/// more terms, built one term at a time, should be built as a balanced sum or split with an
/// auxiliary variable.
pub const MAX_EXPR_DEPTH: u32 = 1000;

/// The error of an expression that passed [`MAX_EXPR_DEPTH`].
pub(crate) fn too_deep_error() -> crate::LmiError {
    crate::LmiError::new(
        crate::ErrorKind::TooLarge,
        format!(
            "an expression is nested deeper than MAX_EXPR_DEPTH = {MAX_EXPR_DEPTH} levels of \
             operations (a sum of that many terms built one at a time?); build it as a \
             balanced sum or split it with an auxiliary variable"
        ),
    )
}

#[derive(Debug)]
pub(crate) enum Node {
    Var(Var),
    Param(Param),
    Const(Mat<f64>),
    Identity(Option<usize>),
    Zero(Option<(usize, usize)>),
    /// What an operation gives when the result would be deeper than [`MAX_EXPR_DEPTH`].
    TooDeep,
    Add(Expr, Expr),
    Sub(Expr, Expr),
    Neg(Expr),
    Scale(f64, Expr),
    Mul(Expr, Expr),
    Transpose(Expr),
    Trace(Expr),
    Block(Vec<Vec<Cell>>),
}

/// One cell of a block matrix (see [`block`] and the [`lmi!`](crate::lmi) macro).
#[derive(Clone, Debug)]
pub enum Cell {
    /// An explicit block.
    Expr(Expr),
    /// `*`: the transpose of the mirrored block `(j, i)`.
    Mirror,
    /// `0`: a zero block whose size is inferred from its block row and column.
    Zero,
}

impl<T: IntoExpr> From<T> for Cell {
    fn from(e: T) -> Self {
        Cell::Expr(e.into_expr())
    }
}

impl Expr {
    fn node(n: Node) -> Expr {
        let below = match &n {
            Node::Var(_)
            | Node::Param(_)
            | Node::Const(_)
            | Node::Identity(_)
            | Node::Zero(_)
            | Node::TooDeep => 0,
            Node::Add(a, b) | Node::Sub(a, b) | Node::Mul(a, b) => a.1.max(b.1),
            Node::Neg(a) | Node::Scale(_, a) | Node::Transpose(a) | Node::Trace(a) => a.1,
            Node::Block(rows) => rows
                .iter()
                .flatten()
                .map(|c| match c {
                    Cell::Expr(e) => e.1,
                    _ => 0,
                })
                .max()
                .unwrap_or(0),
        };
        if below >= MAX_EXPR_DEPTH {
            // `n` (at most MAX_EXPR_DEPTH deep) is dropped here; the error stands in for it.
            return Expr(Arc::new(Node::TooDeep), 1);
        }
        Expr(Arc::new(n), below + 1)
    }

    /// The transpose.
    pub fn t(self) -> Expr {
        Expr::node(Node::Transpose(self))
    }

    /// A zero matrix whose size is inferred from where it stands.
    pub fn zero() -> Expr {
        Expr::node(Node::Zero(None))
    }

    /// The size `(rows, cols)` if it can be told without context (`None` when it depends on
    /// an inferred `I` or `0`).
    pub fn shape(&self) -> Option<(usize, usize)> {
        match &*self.0 {
            Node::Var(v) => Some((v.rows, v.cols)),
            Node::Param(p) => Some((p.rows, p.cols)),
            Node::Const(m) => Some((m.nrows(), m.ncols())),
            Node::Identity(n) => n.map(|n| (n, n)),
            Node::Zero(s) => *s,
            Node::TooDeep => None,
            Node::Add(a, b) | Node::Sub(a, b) => a.shape().or_else(|| b.shape()),
            Node::Neg(a) | Node::Scale(_, a) => a.shape(),
            Node::Transpose(a) => a.shape().map(|(r, c)| (c, r)),
            Node::Trace(_) => Some((1, 1)),
            Node::Mul(a, b) => match (a.shape(), b.shape()) {
                (Some(x), Some(y)) if x.1 == y.0 => Some((x.0, y.1)),
                (Some((1, 1)), Some(y)) => Some(y),
                (Some(x), Some((1, 1))) => Some(x),
                _ => None,
            },
            Node::Block(rows) => {
                let (h, w) = crate::eval::block_sizes(rows);
                let h: Option<Vec<usize>> = h.into_iter().collect();
                let w: Option<Vec<usize>> = w.into_iter().collect();
                // Saturating: absurd sizes must not wrap around to small ones.
                let total = |v: Vec<usize>| v.iter().fold(0usize, |a, &b| a.saturating_add(b));
                Some((total(h?), total(w?)))
            }
        }
    }
}

/// Anything that can stand in an expression: [`Var`], [`Param`], [`Expr`], [`I`], `f64`
/// (a 1×1 constant, which multiplies as a scalar) and faer matrices (`Mat<f64>`, `&Mat<f64>`,
/// `MatRef<f64>`, copied into the expression).
pub trait IntoExpr {
    /// Converts into an expression.
    fn into_expr(self) -> Expr;
}

impl IntoExpr for Expr {
    fn into_expr(self) -> Expr {
        self
    }
}
impl IntoExpr for &Expr {
    fn into_expr(self) -> Expr {
        self.clone()
    }
}
impl IntoExpr for Var {
    fn into_expr(self) -> Expr {
        Expr::node(Node::Var(self))
    }
}
impl IntoExpr for &Var {
    fn into_expr(self) -> Expr {
        (*self).into_expr()
    }
}
impl IntoExpr for Param {
    fn into_expr(self) -> Expr {
        Expr::node(Node::Param(self))
    }
}
impl IntoExpr for &Param {
    fn into_expr(self) -> Expr {
        (*self).into_expr()
    }
}
impl IntoExpr for I {
    fn into_expr(self) -> Expr {
        Expr::node(Node::Identity(None))
    }
}
impl IntoExpr for f64 {
    fn into_expr(self) -> Expr {
        Expr::node(Node::Const(Mat::from_fn(1, 1, |_, _| self)))
    }
}
impl IntoExpr for Mat<f64> {
    fn into_expr(self) -> Expr {
        Expr::node(Node::Const(self))
    }
}
impl IntoExpr for &Mat<f64> {
    fn into_expr(self) -> Expr {
        Expr::node(Node::Const(self.clone()))
    }
}
impl IntoExpr for MatRef<'_, f64> {
    fn into_expr(self) -> Expr {
        Expr::node(Node::Const(self.to_owned()))
    }
}

macro_rules! impl_from_for_expr {
    ($([$($gen:tt)*] $t:ty),*) => {$(
        impl<$($gen)*> From<$t> for Expr {
            fn from(t: $t) -> Expr {
                t.into_expr()
            }
        }
    )*};
}
impl_from_for_expr!([] Var, [] Param, [] I, [] f64, [] Mat<f64>, ['a] &'a Mat<f64>, ['a] MatRef<'a, f64>);

/// `.t()` on faer matrices, giving a constant [`Expr`] (faer's own `transpose()` stays
/// numeric).
pub trait Transpose {
    /// The transpose as an expression.
    fn t(&self) -> Expr;
}
impl Transpose for Mat<f64> {
    fn t(&self) -> Expr {
        Expr::node(Node::Const(self.transpose().to_owned()))
    }
}
impl Transpose for MatRef<'_, f64> {
    fn t(&self) -> Expr {
        Expr::node(Node::Const(self.transpose().to_owned()))
    }
}

/// `X + Xᵀ` (the paper's `He`/`Sym`/`sm`).
pub fn sm(x: impl IntoExpr) -> Expr {
    let x = x.into_expr();
    Expr::node(Node::Add(x.clone(), x.t()))
}

/// The trace, a 1×1 expression.
pub fn tr(x: impl IntoExpr) -> Expr {
    Expr::node(Node::Trace(x.into_expr()))
}

/// The `n×n` identity.
pub fn eye(n: usize) -> Expr {
    Expr::node(Node::Identity(Some(n)))
}

/// The `rows×cols` zero matrix.
pub fn zeros(rows: usize, cols: usize) -> Expr {
    Expr::node(Node::Zero(Some((rows, cols))))
}

/// A block matrix from rows of [`Cell`]s (what the [`lmi!`](crate::lmi) macro writes for
/// `[a, b; *, c]`).
///
/// ```
/// use lmi_dsl::prelude::*;
/// let mut m = Model::new();
/// let p = m.sym("P", 2);
/// // [ P, 0 ; *, I₃ ]: the 0 is 2×3, its mirror 3×2.
/// let x = block(vec![vec![Cell::from(p), Cell::Zero], vec![Cell::Mirror, Cell::from(eye(3))]]);
/// assert_eq!(x.shape(), Some((5, 5)));
/// ```
pub fn block(rows: Vec<Vec<Cell>>) -> Expr {
    Expr::node(Node::Block(rows))
}

macro_rules! impl_ops_generic_rhs {
    ($($lhs:ty),*) => {$(
        impl<R: IntoExpr> Add<R> for $lhs {
            type Output = Expr;
            fn add(self, rhs: R) -> Expr {
                Expr::node(Node::Add(self.into_expr(), rhs.into_expr()))
            }
        }
        impl<R: IntoExpr> Sub<R> for $lhs {
            type Output = Expr;
            fn sub(self, rhs: R) -> Expr {
                Expr::node(Node::Sub(self.into_expr(), rhs.into_expr()))
            }
        }
        impl<R: IntoExpr> Mul<R> for $lhs {
            type Output = Expr;
            fn mul(self, rhs: R) -> Expr {
                Expr::node(Node::Mul(self.into_expr(), rhs.into_expr()))
            }
        }
        impl Neg for $lhs {
            type Output = Expr;
            fn neg(self) -> Expr {
                Expr::node(Node::Neg(self.into_expr()))
            }
        }
    )*};
}
impl_ops_generic_rhs!(Expr, &Expr, Var, Param, I);

macro_rules! impl_ops_foreign_lhs {
    ($([$($gen:tt)*] $lhs:ty),*) => {$(
        impl_ops_foreign_lhs!(@one [$($gen)*] $lhs, Expr);
        impl_ops_foreign_lhs!(@one [$($gen)*] $lhs, &Expr);
        impl_ops_foreign_lhs!(@one [$($gen)*] $lhs, Var);
        impl_ops_foreign_lhs!(@one [$($gen)*] $lhs, Param);
        impl_ops_foreign_lhs!(@one [$($gen)*] $lhs, I);
    )*};
    (@one [$($gen:tt)*] $lhs:ty, $rhs:ty) => {
        impl<$($gen)*> Add<$rhs> for $lhs {
            type Output = Expr;
            fn add(self, rhs: $rhs) -> Expr {
                Expr::node(Node::Add(self.into_expr(), rhs.into_expr()))
            }
        }
        impl<$($gen)*> Sub<$rhs> for $lhs {
            type Output = Expr;
            fn sub(self, rhs: $rhs) -> Expr {
                Expr::node(Node::Sub(self.into_expr(), rhs.into_expr()))
            }
        }
        impl<$($gen)*> Mul<$rhs> for $lhs {
            type Output = Expr;
            fn mul(self, rhs: $rhs) -> Expr {
                Expr::node(Node::Mul(self.into_expr(), rhs.into_expr()))
            }
        }
    };
}
impl_ops_foreign_lhs!([] Mat<f64>, ['a] &'a Mat<f64>, ['a] MatRef<'a, f64>);

macro_rules! impl_scalar_lhs {
    ($($rhs:ty),*) => {$(
        impl Mul<$rhs> for f64 {
            type Output = Expr;
            fn mul(self, rhs: $rhs) -> Expr {
                Expr::node(Node::Scale(self, rhs.into_expr()))
            }
        }
    )*};
}
impl_scalar_lhs!(Expr, &Expr, Var, Param, I);

/// Calls `f` on every node of the tree (pre-order).
pub(crate) fn visit(e: &Expr, f: &mut impl FnMut(&Node)) {
    f(&e.0);
    match &*e.0 {
        Node::Var(_)
        | Node::Param(_)
        | Node::Const(_)
        | Node::Identity(_)
        | Node::Zero(_)
        | Node::TooDeep => {}
        Node::Add(a, b) | Node::Sub(a, b) | Node::Mul(a, b) => {
            visit(a, f);
            visit(b, f);
        }
        Node::Neg(a) | Node::Scale(_, a) | Node::Transpose(a) | Node::Trace(a) => visit(a, f),
        Node::Block(rows) => {
            for c in rows.iter().flatten() {
                if let Cell::Expr(e) = c {
                    visit(e, f);
                }
            }
        }
    }
}
