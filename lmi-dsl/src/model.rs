//! The model: named variables and parameters, named constraints and an objective.

use crate::affine::Affine;
use crate::deadline::Deadline;
use crate::error::{sz, ErrorKind, LmiError};
use crate::eval::{EvalCache, Evaluated};
use crate::expr::{visit, Expr, IntoExpr, Node, Param, Var};
use crate::lower::Lowered;
use faer::Mat;
use sdp_core::Settings;
use std::collections::BTreeSet;
use std::sync::atomic::{AtomicU64, Ordering};

/// Named scalar unknowns with their sparse basis matrices `(row, col, value)`.
type Basis = Vec<(String, Vec<(usize, usize, f64)>)>;

static NEXT_MODEL: AtomicU64 = AtomicU64::new(1);

/// The default margin `ε` of strict inequalities, **relative to the constraint's own
/// scale**: `F(x) ≻ 0` is lowered as `D F(x) D ⪰ εI`, i.e. `F(x) ⪰ ε D⁻²`.
///
/// `D = diag(d₁, …, d_n)` is the diagonal equilibration of that constraint's data, the
/// constant `F₀` and the coefficient matrices `Fₖ` of the scalar unknowns in
/// `F(x) = F₀ + Σₖ xₖFₖ`:
///
/// ```text
/// d_r⁻² = max( |F₀[r,r]|, maxₖ |Fₖ[r,r]| )      (d_r = 1 when all of these are 0)
/// ```
///
/// For a positive semidefinite matrix `|F_rc| ≤ √(F_rr F_cc)`, so the diagonal sets the
/// scale of each row and column. An absolute margin `εI` is not invariant under the
/// congruences that make a problem well scaled: an LMI in SI units whose rows differ by many
/// orders of magnitude (the MIP robot's Theorem 1, where `E` holds 1 and 3.5e-7 and rows of
/// `sm{A P Eᵀ}` are near 1e-9 at the optimum) becomes infeasible, or its optimum moves, for
/// any useful `ε`. The relative margin is
///
/// * **exactly invariant under a congruence** `F → S F S`, `S` positive diagonal (including
///   a positive scalar multiple of the constraint): `d_r → d_r / s_r`, so `S F S ⪰ ε (D S⁻¹)⁻²`
///   is the same set of `x`. `D` is not rounded to powers of two: it never multiplies the
///   data (only `ε d_r⁻²` is written into the SDP), so the invariance holds for every `S`;
/// * **invariant under a common change of units of the unknowns and the constant** (e.g. a
///   constraint in kV instead of V), being a scalar congruence. A change of units of the
///   unknowns alone, keeping `F₀`, changes `D` only in rows where the coefficients dominate
///   `F₀`; for a homogeneous constraint (`F₀ = 0`, like `AᵀP + PA ≺ 0`) scaling the unknowns
///   by `c` is the same as scaling `F` by `c`, and no margin can be invariant under both
///   readings, so `D` follows the congruence (the margin scales with `F`).
///
/// Set it per model with [`Model::set_strict_margin`] or per constraint with
/// [`Constraint::margin`]; `ε = 0` lowers strict inequalities as non-strict ones. The
/// residual report gives both the absolute margin `λ_min(F)` and the scaled one
/// `λ_min(D F D)`, which is the one compared with `ε` ([`Residual`](crate::Residual)).
pub const DEFAULT_STRICT_MARGIN: f64 = 1e-6;

/// The default bound `R` of feasibility problems: every scalar unknown is kept in
/// `[−R, R]` while the margin of the strict constraints is maximised.
pub const DEFAULT_FEASIBILITY_BOUND: f64 = 1e4;

/// The structure of a matrix variable.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum VarKind {
    /// Symmetric `n×n`: `n(n+1)/2` scalar unknowns.
    Symmetric,
    /// Full `m×n`: `mn` scalar unknowns.
    Full,
    /// Diagonal `n×n`: `n` scalar unknowns.
    Diagonal,
    /// A scalar (1×1).
    Scalar,
    /// Block diagonal with symmetric diagonal blocks of the given sizes.
    BlockDiagonal(Vec<usize>),
    /// Entries affine in named scalars (LMI Lab's type 3).
    Structured,
}

impl VarKind {
    fn describe(&self) -> String {
        match self {
            VarKind::Symmetric => "symmetric".into(),
            VarKind::Full => "full".into(),
            VarKind::Diagonal => "diagonal".into(),
            VarKind::Scalar => "scalar".into(),
            VarKind::BlockDiagonal(b) => format!("block-diagonal {b:?}"),
            VarKind::Structured => "structured".into(),
        }
    }
}

/// A declared variable: `value = offset + Σₖ xₖ basis[k]`.
#[derive(Clone, Debug)]
pub(crate) struct VarInfo {
    pub name: String,
    pub kind: VarKind,
    pub rows: usize,
    pub cols: usize,
    /// Index of the first of this variable's scalar unknowns in the model.
    pub first: usize,
    pub basis: Vec<Vec<(usize, usize, f64)>>,
    pub scalar_names: Vec<String>,
    pub offset: Option<Mat<f64>>,
}

impl VarInfo {
    /// The variable as an affine expression: one coefficient per scalar unknown, a 1×1
    /// tile per entry its basis touches (one dense tile for a small variable) (the deadline is checked about every
    /// [`CHECK_ENTRIES`](crate::deadline::CHECK_ENTRIES) numbers written).
    pub fn affine(&self, dl: Deadline) -> Result<Affine, LmiError> {
        let every = dl.every(self.rows * self.cols);
        let mut terms = Vec::with_capacity(self.basis.len());
        for (k, b) in self.basis.iter().enumerate() {
            dl.check_every(k, every, || {
                format!("forming the coefficients of variable '{}'", self.name)
            })?;
            if self.rows * self.cols <= crate::affine::DENSE_BELOW {
                let mut m = Mat::zeros(self.rows, self.cols);
                for &(i, j, v) in b {
                    m[(i, j)] += v;
                }
                terms.push((self.first + k, crate::affine::Coef::dense(m)));
                continue;
            }
            let mut tiles: Vec<crate::affine::Tile> = Vec::with_capacity(b.len());
            for &(i, j, v) in b {
                match tiles.iter_mut().find(|t| (t.row0, t.col0) == (i, j)) {
                    Some(t) => t.m[(0, 0)] += v,
                    None => {
                        let mut m = Mat::zeros(1, 1);
                        m[(0, 0)] += v;
                        tiles.push(crate::affine::Tile {
                            row0: i,
                            col0: j,
                            m,
                        });
                    }
                }
            }
            terms.push((
                self.first + k,
                crate::affine::Coef::from_tiles(self.rows, self.cols, tiles),
            ));
        }
        Ok(Affine {
            constant: self
                .offset
                .clone()
                .unwrap_or_else(|| Mat::zeros(self.rows, self.cols)),
            terms,
        })
    }

    /// The value at the model scalars `x`.
    pub fn value(&self, x: &[f64]) -> Mat<f64> {
        let mut m = self
            .offset
            .clone()
            .unwrap_or_else(|| Mat::zeros(self.rows, self.cols));
        for (k, b) in self.basis.iter().enumerate() {
            for &(i, j, v) in b {
                m[(i, j)] += v * x[self.first + k];
            }
        }
        m
    }
}

#[derive(Clone, Debug)]
pub(crate) struct ParamInfo {
    pub name: String,
    pub value: Mat<f64>,
}

/// The relation of a constraint `lhs ∘ rhs`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Sense {
    /// `lhs ≻ rhs` (written `>`): lowered as `D (lhs − rhs) D ⪰ εI` (relative margin, see
    /// [`DEFAULT_STRICT_MARGIN`]).
    Gt,
    /// `lhs ⪰ rhs` (written `>=`).
    Ge,
    /// `lhs ≺ rhs` (written `<`): lowered as `D (rhs − lhs) D ⪰ εI`.
    Lt,
    /// `lhs ⪯ rhs` (written `<=`).
    Le,
    /// `lhs = rhs` (written `==`), entrywise.
    Eq,
}

impl Sense {
    /// `true` for `≻` and `≺`.
    pub fn is_strict(&self) -> bool {
        matches!(self, Sense::Gt | Sense::Lt)
    }

    /// The mathematical symbol.
    pub fn symbol(&self) -> &'static str {
        match self {
            Sense::Gt => "≻",
            Sense::Ge => "⪰",
            Sense::Lt => "≺",
            Sense::Le => "⪯",
            Sense::Eq => "=",
        }
    }
}

/// A constraint `lhs ∘ rhs`, usually written with the [`lmi!`](crate::lmi) macro and added
/// to a model with [`Model::add`].
#[derive(Clone, Debug)]
pub struct Constraint {
    pub(crate) lhs: Expr,
    pub(crate) sense: Sense,
    pub(crate) rhs: Expr,
    pub(crate) margin: Option<f64>,
}

impl Constraint {
    /// `lhs ∘ rhs`.
    pub fn new(lhs: impl IntoExpr, sense: Sense, rhs: impl IntoExpr) -> Self {
        Constraint {
            lhs: lhs.into_expr(),
            sense,
            rhs: rhs.into_expr(),
            margin: None,
        }
    }

    /// Sets the margin `ε` of a strict constraint, relative to the constraint's own scale
    /// (`F ≻ 0` becomes `D F D ⪰ εI`, i.e. `F ⪰ εD⁻²`, with the equilibration `D` of
    /// [`DEFAULT_STRICT_MARGIN`]), overriding the model's [`Model::set_strict_margin`].
    /// Ignored for non-strict constraints.
    pub fn margin(mut self, eps: f64) -> Self {
        self.margin = Some(eps);
        self
    }

    /// The relation.
    pub fn sense(&self) -> Sense {
        self.sense
    }
}

#[derive(Clone, Debug)]
pub(crate) struct ConstraintInfo {
    pub name: String,
    pub constraint: Constraint,
    pub evaluated: Evaluated,
    pub params: Vec<usize>,
    /// What a re-evaluation after a parameter change re-uses (constraints with parameters).
    pub cache: Option<EvalCache>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ObjectiveSense {
    Minimize,
    Maximize,
}

#[derive(Clone, Debug)]
pub(crate) struct ObjectiveInfo {
    pub sense: ObjectiveSense,
    pub expr: Expr,
    pub value: Affine,
    pub params: Vec<usize>,
}

/// An LMI model: variables, parameters, named constraints and an optional objective.
///
/// ```
/// use lmi_dsl::prelude::*;
/// use faer::mat;
/// let a = mat![[-1.0, 2.0], [0.0, -3.0]];
/// let mut m = Model::new();
/// let p = m.sym("P", 2);
/// m.add("P > 0", lmi!{ p > 0 })?;
/// m.add("Lyapunov", lmi!{ a.t() * p + p * &a < 0 })?;
/// let problem = m.problem()?; // the SDP in SDPA form, ready for export
/// assert_eq!(problem.blocks().len(), 3); // two 2×2 LMIs and the box of the feasibility problem
/// # Ok::<(), lmi_dsl::LmiError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Model {
    pub(crate) id: u64,
    pub(crate) vars: Vec<VarInfo>,
    pub(crate) nscalars: usize,
    pub(crate) scalar_owner: Vec<usize>,
    pub(crate) params: Vec<ParamInfo>,
    pub(crate) constraints: Vec<ConstraintInfo>,
    pub(crate) objective: Option<ObjectiveInfo>,
    pub(crate) strict_margin: f64,
    pub(crate) feasibility_bound: f64,
    pub(crate) settings: Settings,
    pub(crate) decl_errors: Vec<LmiError>,
    pub(crate) lowered: Option<Lowered>,
    pub(crate) dirty_constraints: BTreeSet<usize>,
    pub(crate) dirty_objective: bool,
    pub(crate) lower_count: usize,
    /// Whether re-solves start from the previous solve's iterate ([`Model::set_warm_start`]).
    pub(crate) warm_start: bool,
    /// The iterate kept by the last solve: its mode, the lowering it was solved on and the
    /// point.
    pub(crate) warm: Option<(crate::lower::Mode, usize, sdp_core::WarmStart)>,
    /// The solver's set-up for the lowered SDP, kept between solves: a re-solve after
    /// [`Model::set_param`] that leaves the SDP's sparsity pattern alone re-uses it (the
    /// cache checks the pattern itself, so a re-lowering needs no invalidation).
    pub(crate) setup: sdp_core::SetupCache,
    /// Bytes taken by the constraints' evaluated values (`unknowns + 1` padded matrices
    /// each), checked against [`Model::stored_budget`] as constraints are added.
    pub(crate) stored: u128,
    /// When the evaluation, lowering and solve must end ([`Model::set_deadline`]).
    pub(crate) deadline: Deadline,
}

impl Default for Model {
    fn default() -> Self {
        Model::new()
    }
}

impl Model {
    /// An empty model with the default strict margin ([`DEFAULT_STRICT_MARGIN`]),
    /// feasibility bound ([`DEFAULT_FEASIBILITY_BOUND`]) and solver settings.
    pub fn new() -> Self {
        Model {
            id: NEXT_MODEL.fetch_add(1, Ordering::Relaxed),
            vars: Vec::new(),
            nscalars: 0,
            scalar_owner: Vec::new(),
            params: Vec::new(),
            constraints: Vec::new(),
            objective: None,
            strict_margin: DEFAULT_STRICT_MARGIN,
            feasibility_bound: DEFAULT_FEASIBILITY_BOUND,
            settings: Settings::default(),
            decl_errors: Vec::new(),
            lowered: None,
            dirty_constraints: BTreeSet::new(),
            dirty_objective: false,
            lower_count: 0,
            warm_start: false,
            warm: None,
            setup: sdp_core::SetupCache::new(),
            stored: 0,
            deadline: Deadline::NONE,
        }
    }

    fn check_name(&mut self, what: &str, name: &str) {
        let taken =
            self.vars.iter().any(|v| v.name == name) || self.params.iter().any(|p| p.name == name);
        if name.is_empty() {
            self.decl_errors.push(LmiError::new(
                ErrorKind::Declaration,
                format!("a {what} needs a non-empty name"),
            ));
        } else if taken {
            self.decl_errors.push(LmiError::new(
                ErrorKind::Declaration,
                format!("the name '{name}' is declared twice"),
            ));
        }
    }

    /// Records a [`ErrorKind::TooLarge`] declaration error (and returns `true`) when a
    /// `rows×cols` variable with `unknowns` scalar unknowns would exceed
    /// [`MAX_DENSE_ENTRIES`](crate::MAX_DENSE_ENTRIES) once evaluated; its basis is then not
    /// built at all.
    fn oversized(&mut self, name: &str, rows: usize, cols: usize, unknowns: u128) -> bool {
        let unknowns = usize::try_from(unknowns).unwrap_or(usize::MAX);
        match crate::error::check_dense(&format!("variable '{name}'"), rows, cols, unknowns) {
            Ok(()) => false,
            Err(e) => {
                self.decl_errors.push(e);
                true
            }
        }
    }

    fn declare(
        &mut self,
        name: &str,
        kind: VarKind,
        rows: usize,
        cols: usize,
        basis: Basis,
        offset: Option<Mat<f64>>,
    ) -> Var {
        self.check_name("variable", name);
        if rows == 0 || cols == 0 {
            self.decl_errors.push(LmiError::new(
                ErrorKind::Declaration,
                format!("variable '{name}' has size {}", sz(rows, cols)),
            ));
        }
        let index = self.vars.len();
        let first = self.nscalars;
        self.nscalars += basis.len();
        self.scalar_owner
            .extend(std::iter::repeat_n(index, basis.len()));
        let (scalar_names, basis) = basis.into_iter().unzip();
        self.vars.push(VarInfo {
            name: name.to_string(),
            kind,
            rows,
            cols,
            first,
            basis,
            scalar_names,
            offset,
        });
        self.lowered = None;
        Var {
            model: self.id,
            index,
            rows,
            cols,
        }
    }

    fn sym_basis(name: &str, n: usize, off: usize) -> Basis {
        let mut b = Vec::new();
        for j in 0..n {
            for i in 0..=j {
                let (r, c) = (off + i, off + j);
                let e = if i == j {
                    vec![(r, r, 1.0)]
                } else {
                    vec![(r, c, 1.0), (c, r, 1.0)]
                };
                b.push((format!("{name}({},{})", r + 1, c + 1), e));
            }
        }
        b
    }

    /// Declares a symmetric `n×n` variable (`n(n+1)/2` scalar unknowns).
    pub fn sym(&mut self, name: &str, n: usize) -> Var {
        let unknowns = n as u128 * (n as u128 + 1) / 2;
        if self.oversized(name, n, n, unknowns) {
            return self.declare(name, VarKind::Symmetric, n, n, Vec::new(), None);
        }
        let b = Self::sym_basis(name, n, 0);
        self.declare(name, VarKind::Symmetric, n, n, b, None)
    }

    /// Declares a full `rows×cols` variable.
    pub fn full(&mut self, name: &str, rows: usize, cols: usize) -> Var {
        if self.oversized(name, rows, cols, rows as u128 * cols as u128) {
            return self.declare(name, VarKind::Full, rows, cols, Vec::new(), None);
        }
        let mut b = Vec::new();
        for j in 0..cols {
            for i in 0..rows {
                b.push((format!("{name}({},{})", i + 1, j + 1), vec![(i, j, 1.0)]));
            }
        }
        self.declare(name, VarKind::Full, rows, cols, b, None)
    }

    /// Declares a diagonal `n×n` variable.
    pub fn diag(&mut self, name: &str, n: usize) -> Var {
        if self.oversized(name, n, n, n as u128) {
            return self.declare(name, VarKind::Diagonal, n, n, Vec::new(), None);
        }
        let b = (0..n)
            .map(|i| (format!("{name}({},{})", i + 1, i + 1), vec![(i, i, 1.0)]))
            .collect();
        self.declare(name, VarKind::Diagonal, n, n, b, None)
    }

    /// Declares a scalar (1×1) variable.
    pub fn scalar(&mut self, name: &str) -> Var {
        let b = vec![(name.to_string(), vec![(0, 0, 1.0)])];
        self.declare(name, VarKind::Scalar, 1, 1, b, None)
    }

    /// Declares a block-diagonal variable `diag(P₁, …, P_k)` with symmetric blocks of the
    /// given sizes.
    pub fn block_diag(&mut self, name: &str, sizes: &[usize]) -> Var {
        // Sizes near usize::MAX must not wrap: the order saturates and is then too large.
        let n = sizes.iter().fold(0usize, |a, &s| a.saturating_add(s));
        let unknowns: u128 = sizes.iter().map(|&s| s as u128 * (s as u128 + 1) / 2).sum();
        let kind = VarKind::BlockDiagonal(sizes.to_vec());
        if self.oversized(name, n, n, unknowns) {
            return self.declare(name, kind, n, n, Vec::new(), None);
        }
        let mut b = Vec::new();
        let mut off = 0;
        for &s in sizes {
            b.extend(Self::sym_basis(name, s, off));
            off += s;
        }
        if sizes.contains(&0) {
            self.decl_errors.push(LmiError::new(
                ErrorKind::Declaration,
                format!("variable '{name}' has an empty diagonal block in {sizes:?}"),
            ));
        }
        self.declare(name, kind, n, n, b, None)
    }

    /// Declares a structured variable whose entries are affine in named scalars, like
    /// LMI Lab's type 3. Each entry is a sum of terms `c`, `name`, `c*name` or `-name`,
    /// e.g. `"0"`, `"a"`, `"-2*b + 1"`. The distinct names are this variable's scalar
    /// unknowns (reported as `X.a`).
    ///
    /// ```
    /// use lmi_dsl::prelude::*;
    /// let mut m = Model::new();
    /// // X = [a  b; b  a] (a symmetric Toeplitz matrix: two unknowns)
    /// let x = m.structured("X", &[["a", "b"], ["b", "a"]]);
    /// m.add("X > 0", lmi!{ x > 0 })?;
    /// assert_eq!(m.problem()?.num_vars(), 3); // a, b and the feasibility margin
    /// # Ok::<(), lmi_dsl::LmiError>(())
    /// ```
    pub fn structured<R: AsRef<[S]>, S: AsRef<str>>(&mut self, name: &str, rows: &[R]) -> Var {
        let nr = rows.len();
        let nc = rows.first().map_or(0, |r| r.as_ref().len());
        let mut names: Vec<String> = Vec::new();
        // Each name's index in `names` (a linear search made 100,000 names take 7.5 s).
        let mut index: std::collections::HashMap<String, usize> = Default::default();
        let mut basis: Vec<Vec<(usize, usize, f64)>> = Vec::new();
        let mut offset = Mat::<f64>::zeros(nr, nc);
        let mut has_offset = false;
        for (i, row) in rows.iter().enumerate() {
            let row = row.as_ref();
            if row.len() != nc {
                self.decl_errors.push(LmiError::new(
                    ErrorKind::Declaration,
                    format!(
                        "structured variable '{name}': row {} has {} entries, row 1 has {nc}",
                        i + 1,
                        row.len()
                    ),
                ));
                continue;
            }
            for (j, entry) in row.iter().enumerate() {
                match parse_affine_entry(entry.as_ref()) {
                    Ok(terms) => {
                        for (coef, sym) in terms {
                            match sym {
                                None => {
                                    offset[(i, j)] += coef;
                                    has_offset = true;
                                }
                                Some(s) => {
                                    let k = *index.entry(s.clone()).or_insert_with(|| {
                                        names.push(s);
                                        basis.push(Vec::new());
                                        names.len() - 1
                                    });
                                    basis[k].push((i, j, coef));
                                }
                            }
                        }
                    }
                    Err(msg) => self.decl_errors.push(LmiError::new(
                        ErrorKind::Declaration,
                        format!(
                            "structured variable '{name}', entry ({}, {}): cannot read '{}': {msg}",
                            i + 1,
                            j + 1,
                            entry.as_ref()
                        ),
                    )),
                }
            }
        }
        if self.oversized(name, nr, nc, names.len() as u128) {
            return self.declare(name, VarKind::Structured, nr, nc, Vec::new(), None);
        }
        let b = names
            .into_iter()
            .map(|s| format!("{name}.{s}"))
            .zip(basis)
            .collect();
        self.declare(
            name,
            VarKind::Structured,
            nr,
            nc,
            b,
            has_offset.then_some(offset),
        )
    }

    /// Declares a named constant matrix whose value can be changed later with
    /// [`Model::set_param`] (a weight in a sweep, the `λ` of a generalised eigenvalue
    /// problem). Non-finite values are reported when the model is used.
    pub fn param(&mut self, name: &str, value: Mat<f64>) -> Param {
        self.check_name("parameter", name);
        if let Some(e) = non_finite(&value) {
            self.decl_errors.push(LmiError::new(
                ErrorKind::NonFinite,
                format!("parameter '{name}' has {e}"),
            ));
        }
        let p = Param {
            model: self.id,
            index: self.params.len(),
            rows: value.nrows(),
            cols: value.ncols(),
        };
        self.params.push(ParamInfo {
            name: name.to_string(),
            value,
        });
        p
    }

    /// A 1×1 [`Model::param`].
    pub fn param_scalar(&mut self, name: &str, value: f64) -> Param {
        self.param(name, Mat::from_fn(1, 1, |_, _| value))
    }

    /// Changes the value of a parameter (same size, finite). The constraints that use it
    /// are re-evaluated now (so a new value that breaks symmetry is reported here) and the
    /// next solve updates the lowered SDP in place of lowering again.
    ///
    /// A [deadline](Model::set_deadline) that has passed is an
    /// [`ErrorKind::TimeLimit`] error before anything changes; once the re-evaluation has
    /// begun it is not interrupted (an error restores the model by evaluating again).
    pub fn set_param(&mut self, p: Param, value: Mat<f64>) -> Result<(), LmiError> {
        let info = self
            .params
            .get(p.index)
            .filter(|_| p.model == self.id)
            .ok_or_else(|| {
                LmiError::new(
                    ErrorKind::UnknownVariable,
                    "the parameter is not declared in this model",
                )
            })?;
        let name = info.name.clone();
        if (value.nrows(), value.ncols()) != (info.value.nrows(), info.value.ncols()) {
            return Err(LmiError::new(
                ErrorKind::Dimension,
                format!(
                    "parameter '{name}' is {} but the new value is {}",
                    sz(info.value.nrows(), info.value.ncols()),
                    sz(value.nrows(), value.ncols())
                ),
            ));
        }
        if let Some(e) = non_finite(&value) {
            return Err(LmiError::new(
                ErrorKind::NonFinite,
                format!("the new value of parameter '{name}' has {e}"),
            ));
        }
        // The deadline stops nothing once the re-evaluation has begun: an error restores
        // the constraints re-evaluated so far by evaluating them again, which must succeed.
        self.deadline.check(|| {
            format!("changing parameter '{name}' (before re-evaluating its constraints)")
        })?;
        let deadline = std::mem::take(&mut self.deadline);
        let old = std::mem::replace(&mut self.params[p.index].value, value);
        let mut done = Vec::new();
        let res = self.reevaluate(p.index, &mut done);
        self.deadline = deadline;
        match res {
            Ok(obj) => {
                self.dirty_constraints.extend(done);
                if let Some(v) = obj {
                    self.objective.as_mut().expect("has objective").value = v;
                    self.dirty_objective = true;
                }
                Ok(())
            }
            Err(e) => {
                // The constraints re-evaluated so far go back to their old value (a full
                // evaluation with the old parameter gives exactly what they held).
                self.params[p.index].value = old;
                for k in done {
                    let (ev, cache) = self
                        .eval_constraint(&self.constraints[k].constraint)
                        .expect("the old value evaluated before");
                    self.constraints[k].evaluated = ev;
                    self.constraints[k].cache = cache;
                }
                Err(e)
            }
        }
    }

    /// [`Model::set_param`] for a 1×1 parameter.
    pub fn set_param_scalar(&mut self, p: Param, value: f64) -> Result<(), LmiError> {
        self.set_param(p, Mat::from_fn(1, 1, |_, _| value))
    }

    /// The current value of a parameter.
    pub fn param_value(&self, p: Param) -> Result<&Mat<f64>, LmiError> {
        self.params
            .get(p.index)
            .filter(|_| p.model == self.id)
            .map(|i| &i.value)
            .ok_or_else(|| {
                LmiError::new(
                    ErrorKind::UnknownVariable,
                    "the parameter is not declared in this model",
                )
            })
    }

    /// Re-evaluates, in place, every constraint that uses parameter `param` (pushing its
    /// index to `done`; a block-matrix side only in the cells that use it, see
    /// [`Model::patch_constraint`]), and returns the re-evaluated objective if it uses it.
    fn reevaluate(
        &mut self,
        param: usize,
        done: &mut Vec<usize>,
    ) -> Result<Option<Affine>, LmiError> {
        for k in 0..self.constraints.len() {
            if !self.constraints[k].params.contains(&param) {
                continue;
            }
            // From here on the constraint may change: an error restores it.
            done.push(k);
            let mut cache = self.constraints[k].cache.take();
            let patched = match cache.as_mut() {
                Some(cache) => {
                    let mut ev = std::mem::replace(
                        &mut self.constraints[k].evaluated,
                        Evaluated {
                            value: Affine::zeros(0, 0),
                            partition: None,
                        },
                    );
                    let c = &self.constraints[k].constraint;
                    let ok = self.patch_constraint(c, &mut ev, cache, param);
                    self.constraints[k].evaluated = ev;
                    ok
                }
                None => false,
            };
            if patched {
                self.constraints[k].cache = cache;
            } else {
                let c = &self.constraints[k];
                let (ev, cache) = self
                    .eval_constraint(&c.constraint)
                    .map_err(|e| e.in_constraint(&c.name))?;
                self.constraints[k].evaluated = ev;
                self.constraints[k].cache = cache;
            }
        }
        let obj = match &self.objective {
            Some(o) if o.params.contains(&param) => Some(self.eval_objective(&o.expr)?),
            _ => None,
        };
        Ok(obj)
    }

    /// Adds a named constraint (written with [`lmi!`](crate::lmi)). It is evaluated and
    /// checked now: sizes, symmetry, mirrored blocks, affinity, finiteness, declared
    /// variables; every error names this constraint and the block. The evaluation stops
    /// with an [`ErrorKind::TimeLimit`] error when the model's
    /// [deadline](Model::set_deadline) passes (the constraint is then not added).
    pub fn add(&mut self, name: impl Into<String>, c: Constraint) -> Result<(), LmiError> {
        let name = name.into();
        if let Some(e) = self.decl_errors.first() {
            return Err(e.clone());
        }
        if name.is_empty() {
            return Err(LmiError::new(
                ErrorKind::Declaration,
                "a constraint needs a non-empty name",
            ));
        }
        if self.constraints.iter().any(|k| k.name == name) {
            return Err(LmiError::new(
                ErrorKind::Declaration,
                "a constraint of this name already exists",
            )
            .in_constraint(&name));
        }
        if let Some(eps) = c.margin {
            if !(eps.is_finite() && eps >= 0.0) {
                return Err(LmiError::new(
                    ErrorKind::NonFinite,
                    format!("the strict margin {eps} must be finite and nonnegative"),
                )
                .in_constraint(&name));
            }
        }
        for side in [&c.lhs, &c.rhs] {
            too_deep(side).map_err(|e| e.in_constraint(&name))?;
        }
        self.deadline
            .check(|| "evaluating it (before it started)".to_string())
            .map_err(|e| e.in_constraint(&name))?;
        let (evaluated, cache) = self
            .eval_constraint(&c)
            .map_err(|e| e.in_constraint(&name))?;
        // The model's constraints together, against a quarter of the memory available
        // (the lowering and the solve need the rest): 4,096 vertex LMIs of a design, each
        // within MAX_DENSE_ENTRIES, exhausted the memory and panicked in an allocation.
        let v = &evaluated.value;
        // faer pads each column to a multiple of 8 numbers; 64 bytes of allocation each.
        let per_matrix =
            (v.constant.nrows().div_ceil(8) * 8) as u128 * v.constant.ncols() as u128 * 8 + 64;
        let bytes = per_matrix
            + v.terms
                .iter()
                .flat_map(|t| t.1.tiles())
                .map(|t| (t.m.nrows().div_ceil(8) * 8) as u128 * t.m.ncols() as u128 * 8 + 64)
                .sum::<u128>();
        let budget = Model::stored_budget();
        if self.stored + bytes > budget {
            return Err(LmiError::new(
                ErrorKind::TooLarge,
                format!(
                    "with this one the model's constraints would take {:.2} GB, more than a \
                     quarter of the memory available ({:.2} GB)",
                    (self.stored + bytes) as f64 * 1e-9,
                    budget as f64 * 4e-9
                ),
            )
            .in_constraint(&name));
        }
        self.stored += bytes;
        let params = params_of(&[&c.lhs, &c.rhs]);
        self.constraints.push(ConstraintInfo {
            name,
            constraint: c,
            evaluated,
            params,
            cache,
        });
        self.lowered = None;
        Ok(())
    }

    /// The most bytes the constraints of a model may take together: a quarter of the
    /// memory available to the process ([`sdp_core::memory::available_memory`]); no limit
    /// where that is unknown.
    pub(crate) fn stored_budget() -> u128 {
        sdp_core::memory::available_memory().map_or(u128::MAX / 2, |b| b as u128 / 4)
    }

    /// Adds one constraint per item (a polytope's vertices, a grid of operating points),
    /// named `name[1]`, `name[2]`, ….
    ///
    /// ```
    /// use lmi_dsl::prelude::*;
    /// use faer::mat;
    /// let vertices = [mat![[-1.0, 1.0], [0.0, -2.0]], mat![[-1.0, 0.0], [1.0, -3.0]]];
    /// let mut m = Model::new();
    /// let p = m.sym("P", 2);
    /// m.add("P > 0", lmi!{ p > 0 })?;
    /// m.add_for_each("stability", &vertices, |a| lmi!{ sm(a.t() * p) < 0 })?;
    /// assert_eq!(m.constraint_names(), ["P > 0", "stability[1]", "stability[2]"]);
    /// # Ok::<(), lmi_dsl::LmiError>(())
    /// ```
    pub fn add_for_each<T>(
        &mut self,
        name: &str,
        items: impl IntoIterator<Item = T>,
        mut f: impl FnMut(T) -> Constraint,
    ) -> Result<(), LmiError> {
        for (k, item) in items.into_iter().enumerate() {
            self.add(format!("{name}[{}]", k + 1), f(item))?;
        }
        Ok(())
    }

    pub(crate) fn eval_objective(&self, e: &Expr) -> Result<Affine, LmiError> {
        let v = self
            .eval(e, (Some(1), Some(1)))
            .map_err(|e| e.in_constraint("objective"))?;
        if (v.nrows(), v.ncols()) != (1, 1) {
            return Err(LmiError::new(
                ErrorKind::Dimension,
                format!(
                    "the objective must be 1×1 (a scalar), `{}` is {}; use tr() for a matrix",
                    self.describe(e),
                    sz(v.nrows(), v.ncols())
                ),
            )
            .in_constraint("objective"));
        }
        if v.first_non_finite(self.deadline)?.is_some() {
            return Err(LmiError::new(
                ErrorKind::NonFinite,
                "the objective has a coefficient that is NaN, infinite or beyond ±MAX_MAGNITUDE = 1e150",
            )
            .in_constraint("objective"));
        }
        Ok(v)
    }

    fn set_objective(&mut self, sense: ObjectiveSense, e: impl IntoExpr) -> Result<(), LmiError> {
        if let Some(e) = self.decl_errors.first() {
            return Err(e.clone());
        }
        let expr = e.into_expr();
        too_deep(&expr)?;
        let value = self.eval_objective(&expr)?;
        let params = params_of(&[&expr]);
        self.objective = Some(ObjectiveInfo {
            sense,
            expr,
            value,
            params,
        });
        self.lowered = None;
        Ok(())
    }

    /// Minimises a scalar affine expression (`tr(P)`, `gamma`, …).
    pub fn minimize(&mut self, e: impl IntoExpr) -> Result<(), LmiError> {
        self.set_objective(ObjectiveSense::Minimize, e)
    }

    /// Maximises a scalar affine expression.
    pub fn maximize(&mut self, e: impl IntoExpr) -> Result<(), LmiError> {
        self.set_objective(ObjectiveSense::Maximize, e)
    }

    /// Removes the objective: [`Model::solve`] then solves the feasibility problem.
    pub fn clear_objective(&mut self) {
        self.objective = None;
        self.lowered = None;
    }

    /// Sets the default margin `ε ≥ 0` of strict constraints, relative to each
    /// constraint's own scale: `F ≻ 0` is lowered as `D F D ⪰ εI`, i.e. `F ⪰ εD⁻²`, with
    /// `D` the diagonal equilibration of that constraint's coefficients (default and details:
    /// [`DEFAULT_STRICT_MARGIN`]). In a feasibility problem and in [`Model::gevp`] the
    /// relative margin `t` of the strict constraints (`D F D ⪰ tI`) is maximised instead and
    /// a point is called feasible when it reaches `ε`.
    pub fn set_strict_margin(&mut self, eps: f64) -> Result<(), LmiError> {
        if !(eps.is_finite() && eps >= 0.0) {
            return Err(LmiError::new(
                ErrorKind::Declaration,
                format!("the strict margin {eps} must be finite and nonnegative"),
            ));
        }
        self.strict_margin = eps;
        self.lowered = None;
        Ok(())
    }

    /// The default strict margin.
    pub fn strict_margin(&self) -> f64 {
        self.strict_margin
    }

    /// Sets the bound `R > 0` on every scalar unknown (after equality elimination) used by
    /// feasibility problems (default [`DEFAULT_FEASIBILITY_BOUND`]), which keeps the margin
    /// maximisation bounded when the constraints are homogeneous (like `P ≻ 0`,
    /// `AᵀP + PA ≺ 0`).
    pub fn set_feasibility_bound(&mut self, r: f64) -> Result<(), LmiError> {
        if !(r.is_finite() && r > 0.0) {
            return Err(LmiError::new(
                ErrorKind::Declaration,
                format!("the feasibility bound {r} must be finite and positive"),
            ));
        }
        self.feasibility_bound = r;
        self.lowered = None;
        Ok(())
    }

    /// Sets the settings of the SDP solver.
    pub fn set_settings(&mut self, settings: Settings) {
        self.settings = settings;
    }

    /// Sets when the model's work must end (`None`, the default: never). From then on
    /// [`Model::add`], the objective ([`Model::minimize`], [`Model::maximize`]), the
    /// lowering ([`Model::problem`], [`Model::solve`]) and each SDP solve honour it:
    ///
    /// * the evaluation and checks of a constraint and the passes of the lowering look at
    ///   the clock between constraints and inside their long loops (about every 65,000
    ///   numbers processed: the checks cost nothing measurable), and stop with an
    ///   [`ErrorKind::TimeLimit`] error naming the stage, e.g. "constraint 'cost\[3\]': the
    ///   time limit passed while assembling a block matrix";
    /// * each SDP solve gets the time left as its `time_limit` (or the
    ///   [settings'](Model::set_settings) own limit when that is shorter), so a solve that
    ///   reaches the deadline ends with the status `time_limit`, as sdp-core reports it.
    ///   With no time left when the solve would start, [`Model::solve`] is a `TimeLimit`
    ///   error.
    ///
    /// A deadline far beyond the end of the work gives the answer of none to the last bit
    /// (the checks only read the clock). [`Model::set_param`] checks it before it starts,
    /// not during.
    ///
    /// ```
    /// use lmi_dsl::prelude::*;
    /// use std::time::{Duration, Instant};
    /// let mut m = Model::new();
    /// let p = m.sym("P", 2);
    /// m.set_deadline(Some(Instant::now()));
    /// std::thread::sleep(Duration::from_millis(1));
    /// let err = m.add("P > 0", lmi!{ p > 0 }).unwrap_err();
    /// assert_eq!(err.kind(), ErrorKind::TimeLimit);
    /// m.set_deadline(Some(Instant::now() + Duration::from_secs(3600)));
    /// m.add("P > 0", lmi!{ p > 0 })?;
    /// assert!(m.solve()?.is_feasible());
    /// # Ok::<(), lmi_dsl::LmiError>(())
    /// ```
    pub fn set_deadline(&mut self, deadline: Option<std::time::Instant>) {
        self.deadline = Deadline(deadline);
    }

    /// The deadline of [`Model::set_deadline`].
    pub fn deadline(&self) -> Option<std::time::Instant> {
        self.deadline.0
    }

    /// Warm starts for parameter sweeps (default off): each solve keeps an interior iterate
    /// (see [`sdp_core::WarmStart`]), and the next solve of the same lowering (after
    /// [`Model::set_param`]) starts from it with [`sdp_core::solve_from`], which falls back
    /// on a cold start when the warm run does not end `optimal` or infeasible. Results meet
    /// the same tolerances either way; they depend on the order of the solves.
    ///
    /// ```
    /// use lmi_dsl::prelude::*;
    /// use faer::mat;
    /// // A weight sweep: minimise tr(P) s.t. AᵀP + PA + wI ⪯ 0; P (so tr P) is linear in w.
    /// let a = mat![[-1.0, 1.0], [0.0, -2.0]];
    /// let mut m = Model::new();
    /// let p = m.sym("P", 2);
    /// let w = m.param_scalar("w", 1.0);
    /// m.add("P >= 0", lmi!{ p >= 0 })?;
    /// m.add("Lyapunov", lmi!{ sm(a.t() * p) + w * I <= 0 })?;
    /// m.minimize(tr(p))?;
    /// m.set_warm_start(true);
    /// let t1 = m.solve()?.objective.unwrap();
    /// for k in 1..=5 {
    ///     let wk = 1.0 + 0.05 * k as f64;
    ///     m.set_param_scalar(w, wk)?;
    ///     let sol = m.solve()?;
    ///     assert!(sol.sdp.info.warm_started);
    ///     assert!((sol.objective.unwrap() - wk * t1).abs() < 1e-6 * wk * t1);
    /// }
    /// assert_eq!(m.lowerings(), 1);
    /// # Ok::<(), lmi_dsl::LmiError>(())
    /// ```
    pub fn set_warm_start(&mut self, on: bool) {
        self.warm_start = on;
        if !on {
            self.warm = None;
        }
    }

    /// The settings of the SDP solver.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Looks a variable up by name.
    pub fn var(&self, name: &str) -> Result<Var, LmiError> {
        self.vars
            .iter()
            .enumerate()
            .find(|(_, v)| v.name == name)
            .map(|(index, v)| Var {
                model: self.id,
                index,
                rows: v.rows,
                cols: v.cols,
            })
            .ok_or_else(|| {
                LmiError::new(
                    ErrorKind::UnknownVariable,
                    format!("no variable is named '{name}'"),
                )
            })
    }

    /// The name of a variable of this model.
    pub fn var_name(&self, v: Var) -> Option<&str> {
        self.vars
            .get(v.index)
            .filter(|_| v.model == self.id)
            .map(|i| i.name.as_str())
    }

    /// The names of the constraints, in the order they were added.
    pub fn constraint_names(&self) -> Vec<&str> {
        self.constraints.iter().map(|c| c.name.as_str()).collect()
    }

    /// How many times the model was lowered from its expressions (a diagnostic: a
    /// [`Model::set_param`] followed by a solve updates the lowered SDP instead, so a
    /// parameter sweep keeps this at 1).
    pub fn lowerings(&self) -> usize {
        self.lower_count
    }

    /// The solver set-up kept between solves (a diagnostic: its
    /// [`builds`](sdp_core::SetupCache::builds) and [`reuses`](sdp_core::SetupCache::reuses)
    /// count the solves that set the solver up from scratch and those that re-used the
    /// structure of the previous SDP).
    pub fn setup_cache(&self) -> &sdp_core::SetupCache {
        &self.setup
    }

    /// Number of scalar unknowns over all variables.
    pub fn num_scalars(&self) -> usize {
        self.nscalars
    }

    pub(crate) fn var_of_scalar(&self, k: usize) -> &VarInfo {
        &self.vars[self.scalar_owner[k]]
    }

    pub(crate) fn scalar_name(&self, k: usize) -> String {
        let v = self.var_of_scalar(k);
        v.scalar_names[k - v.first].clone()
    }

    pub(crate) fn describe_var(&self, v: &VarInfo) -> String {
        format!(
            "'{}' ({} {})",
            v.name,
            sz(v.rows, v.cols),
            v.kind.describe()
        )
    }
}

fn non_finite(m: &Mat<f64>) -> Option<String> {
    crate::affine::first_non_finite_entry(m).map(|(i, j)| {
        format!(
            "{:e} at entry ({}, {}) (NaN, infinite or beyond ±MAX_MAGNITUDE = 1e150)",
            m[(i, j)],
            i + 1,
            j + 1
        )
    })
}

pub(crate) fn params_of(es: &[&Expr]) -> Vec<usize> {
    let mut out = BTreeSet::new();
    for e in es {
        visit(e, &mut |n| {
            if let Node::Param(p) = n {
                out.insert(p.index);
            }
        });
    }
    out.into_iter().collect()
}

/// Splits at top-level signs, keeping exponents like `1e-3` together.
fn split_terms(s: &str) -> Vec<(f64, &str)> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut start = 0;
    let mut sign = 1.0;
    for p in 0..=b.len() {
        let boundary = p == b.len()
            || ((b[p] == b'+' || b[p] == b'-')
                && !(p >= 2
                    && (b[p - 1] == b'e' || b[p - 1] == b'E')
                    && s[start..p - 1]
                        .chars()
                        .all(|c| c.is_ascii_digit() || c == '.')
                    && p - 1 > start));
        if boundary {
            if p > start || p == b.len() || p > 0 {
                out.push((sign, &s[start..p]));
            }
            if p < b.len() {
                sign = if b[p] == b'-' { -1.0 } else { 1.0 };
                start = p + 1;
            }
        }
    }
    // A leading sign produces an empty first term: drop it.
    if out.first().is_some_and(|t| t.1.is_empty()) && s.starts_with(['+', '-']) {
        out.remove(0);
    }
    out
}

/// Parses `"-2*a + b - 0.5"` into `[(−2, a), (1, b), (−0.5, const)]`.
fn parse_affine_entry(s: &str) -> Result<Vec<(f64, Option<String>)>, String> {
    let s = s.trim();
    if s.is_empty() {
        return Err("empty entry".into());
    }
    let is_name = |t: &str| {
        t.chars()
            .next()
            .is_some_and(|c| c.is_alphabetic() || c == '_')
            && t.chars().all(|c| c.is_alphanumeric() || c == '_')
    };
    let mut out = Vec::new();
    for (sign, term) in split_terms(s) {
        let term = term.trim();
        if term.is_empty() {
            return Err("a sign without a term".into());
        }
        if let Some((c, n)) = term.split_once('*') {
            let (c, n) = (c.trim(), n.trim());
            let c: f64 = c.parse().map_err(|_| format!("'{c}' is not a number"))?;
            if !is_name(n) {
                return Err(format!("'{n}' is not a name"));
            }
            out.push((sign * c, Some(n.to_string())));
        } else if is_name(term) {
            out.push((sign, Some(term.to_string())));
        } else {
            let c: f64 = term
                .parse()
                .map_err(|_| format!("'{term}' is neither a number nor a name"))?;
            out.push((sign * c, None));
        }
    }
    if out.iter().any(|(c, _)| !c.is_finite()) {
        return Err("a coefficient is not finite".into());
    }
    Ok(out)
}

/// `Err(TooLarge)` when `e` holds an operation that passed [`MAX_EXPR_DEPTH`](crate::MAX_EXPR_DEPTH)
/// (reported before any size inference, which would otherwise fail first on it).
fn too_deep(e: &Expr) -> Result<(), LmiError> {
    let mut found = false;
    crate::expr::visit(e, &mut |n| found |= matches!(n, crate::expr::Node::TooDeep));
    if found {
        return Err(crate::expr::too_deep_error());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_affine_entry;

    #[test]
    fn parses_structured_entries() {
        assert_eq!(parse_affine_entry("0").unwrap(), vec![(0.0, None)]);
        assert_eq!(
            parse_affine_entry("-2*a + b - 1.5").unwrap(),
            vec![
                (-2.0, Some("a".into())),
                (1.0, Some("b".into())),
                (-1.5, None)
            ]
        );
        assert_eq!(
            parse_affine_entry("1e-3*x").unwrap(),
            vec![(1e-3, Some("x".into()))]
        );
        assert!(parse_affine_entry("2*").is_err());
        assert!(parse_affine_entry("a b").is_err());
        assert!(parse_affine_entry("").is_err());
    }
}
