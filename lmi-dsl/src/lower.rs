//! Lowering a [`Model`] to an SDP in SDPA form, in small passes:
//!
//! 1. **usage** — which scalar unknowns have a nonzero coefficient anywhere; a variable
//!    with none is an [`UnusedVariable`](crate::ErrorKind::UnusedVariable) error;
//! 2. **equality elimination** — all matrix equalities together form `A x = b`, which is
//!    reduced (Gauss–Jordan with full pivoting) to `x_pivot = d − R x_free`; the pivot
//!    unknowns are substituted everywhere, so an equality costs no block at all and
//!    removes unknowns instead (SDPA form has no equality rows, and a pair of opposite
//!    inequalities would leave the SDP without an interior). Inconsistent equalities are an
//!    [`InconsistentEquality`](crate::ErrorKind::InconsistentEquality) error;
//! 3. **layout** — every LMI of order `n ≥ 2` becomes a `Block::Psd(n)`; all 1×1
//!    inequalities (and, in feasibility problems, the bounds `|zⱼ| ≤ R`) share one
//!    `Block::Diag` placed last;
//! 4. **emission** — each constraint `F(x) = F₀ + Σ xₖFₖ ⪰ 0` writes `−F₀` (plus `εW` when
//!    strict, `W = D⁻²` the equilibration described at
//!    [`DEFAULT_STRICT_MARGIN`](crate::DEFAULT_STRICT_MARGIN)) into the SDPA `F₀` and each coefficient into the `Fⱼ`
//!    of the SDP variable(s) its unknown maps to; only nonzeros of the upper triangle are
//!    written;
//! 5. **compaction** — SDP variables that no entry and no objective coefficient touches
//!    (e.g. a symmetric unknown that only ever appears multiplied by zero) are dropped and
//!    reported as 0.
//!
//! The per-constraint entry lists and the substitution are kept, so a change of a
//! [`Param`](crate::Param) only re-evaluates the constraints that use it and rebuilds the
//! `Problem` from the lists (no re-lowering); a change that alters the elimination or the
//! set of SDP variables falls back to a full lowering.

use crate::affine::Affine;
use crate::deadline::Deadline;
use crate::error::{ErrorKind, LmiError};
use crate::eval::Evaluated;
use crate::model::{Model, ObjectiveSense};
use sdp_core::{Block, Problem, ProblemBuilder};
use std::collections::BTreeSet;

/// Whether the objective is optimised or the margin of the strict constraints maximised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Mode {
    Optimize,
    Feasibility,
}

/// What a model scalar unknown becomes in the SDP.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum ScalarMap {
    /// SDP variable `j` (0-based).
    Var(usize),
    /// `constant + Σ w·z_j` (an unknown eliminated by an equality).
    Affine {
        constant: f64,
        terms: Vec<(usize, f64)>,
    },
    /// Occurs nowhere with a nonzero coefficient: reported as 0.
    Zero,
}

/// Where a constraint sits in the block structure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Placement {
    Psd { block: usize },
    Diag { block: usize, offset: usize },
    Equality,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RawEntry {
    pub matrix: usize,
    pub block: usize,
    pub row: usize,
    pub col: usize,
    pub value: f64,
}

/// A coefficient of an unknown that the lowering mapped to [`ScalarMap::Zero`] became
/// nonzero: the lowering has to be redone.
#[derive(Debug)]
pub(crate) struct Stale;

/// Why [`emit`] stopped.
#[derive(Debug)]
enum Halt {
    /// See [`Stale`].
    Stale,
    /// The deadline passed ([`ErrorKind::TimeLimit`]).
    Late(LmiError),
}

impl From<LmiError> for Halt {
    fn from(e: LmiError) -> Self {
        Halt::Late(e)
    }
}

/// The lowered model and everything needed to update it.
#[derive(Clone, Debug)]
pub(crate) struct Lowered {
    pub mode: Mode,
    pub blocks: Vec<Block>,
    pub nvars: usize,
    pub map: Vec<ScalarMap>,
    pub placements: Vec<Placement>,
    pub entries: Vec<Vec<RawEntry>>,
    pub extra: Vec<RawEntry>,
    pub c: Vec<f64>,
    /// objective value = obj_sign · cᵀz + obj_const
    pub obj_const: f64,
    pub obj_sign: f64,
    pub t_var: Option<usize>,
    pub problem: Problem,
}

fn nonzero(m: &crate::affine::Coef) -> bool {
    m.is_nonzero()
}

/// The weights `W = D⁻² = diag(w₁, …, w_n)` of the margin of a strict constraint
/// `F(x) = F₀ + Σₖ xₖFₖ ≻ 0`, which is lowered as `D F(x) D ⪰ εI`, i.e. `F(x) ⪰ εW`.
///
/// `D` is the diagonal (Jacobi) equilibration of the stacked matrices `F₀, F₁, …`:
/// `w_r = d_r⁻² = max(|F₀[r,r]|, maxₖ |Fₖ[r,r]|)`. For a positive semidefinite matrix
/// `|F_rc| ≤ √(F_rr F_cc)`, so the diagonal fixes the scale of every row and column, and the
/// weights are exactly covariant under a congruence `F → S F S` with `S` positive diagonal
/// (`w_r → s_r² w_r`): the lowered constraint `S F S ⪰ ε S W S` is the same set of `x`. They
/// are not rounded to powers of two — `D` never multiplies the data, only `εw_r` is written —
/// so the covariance holds to the last bit of `w_r` for any `S`. A row whose diagonal is zero
/// in every matrix (then `F ≻ 0` is infeasible anyway) gets `w_r = 1` (an absolute margin).
///
/// The coefficients are those of the model's scalar unknowns before equality elimination,
/// so `W` does not depend on which unknowns the elimination keeps.
pub(crate) fn strict_weights(value: &Affine) -> Vec<f64> {
    let n = value.nrows().min(value.ncols());
    let mut diag: Vec<f64> = (0..n).map(|r| value.constant[(r, r)].abs()).collect();
    for (_, m) in &value.terms {
        for t in m.tiles() {
            // The diagonal entries inside the tile.
            let lo = t.row0.max(t.col0);
            let hi = (t.row0 + t.m.nrows()).min(t.col0 + t.m.ncols()).min(n);
            for (r, d) in diag.iter_mut().enumerate().take(hi).skip(lo) {
                *d = d.max(t.m[(r - t.row0, r - t.col0)].abs());
            }
        }
    }
    diag.into_iter()
        .map(|w| if w > 0.0 && w.is_finite() { w } else { 1.0 })
        .collect()
}

/// Writes one constraint's entries (`capacity`: how many are expected, e.g. the previous
/// emission's count, to allocate once), checking the deadline about every
/// [`CHECK_ENTRIES`](crate::deadline::CHECK_ENTRIES) numbers read.
fn emit(
    ev: &Evaluated,
    strict: Option<f64>,
    t_var: Option<usize>,
    placement: Placement,
    map: &[ScalarMap],
    capacity: usize,
    dl: Deadline,
) -> Result<Vec<RawEntry>, Halt> {
    let (block, off, n) = match placement {
        Placement::Psd { block } => (block, 0, ev.value.nrows()),
        Placement::Diag { block, offset } => (block, offset, 1),
        Placement::Equality => return Ok(Vec::new()),
    };
    let v = &ev.value;
    let weights = match strict {
        Some(_) => strict_weights(v),
        None => Vec::new(),
    };
    let mut out = Vec::with_capacity(capacity);
    let mut push = |matrix: usize, i: usize, j: usize, value: f64| {
        if value != 0.0 {
            out.push(RawEntry {
                matrix,
                block,
                row: off + i,
                col: off + j,
                value,
            });
        }
    };
    for j in 0..n {
        for i in 0..=j {
            push(0, i, j, -v.constant[(i, j)]);
            if let (true, Some(&w)) = (i == j, weights.get(j)) {
                match (strict, t_var) {
                    (Some(_), Some(t)) => push(t + 1, j, j, -w),
                    (Some(eps), None) => push(0, j, j, eps * w),
                    _ => {}
                }
            }
        }
    }
    let every = dl.every(n * (n + 1) / 2);
    // The stored entries of the upper triangle, by columns as in the dense matrix.
    let mut upper: Vec<(usize, usize, f64)> = Vec::new();
    for (t, (s, m)) in v.terms.iter().enumerate() {
        dl.check_every(t, every, || "lowering it to SDP entries".to_string())?;
        upper.clear();
        upper.extend(
            m.entries_in((0, 0, n, n))
                .filter(|&(i, j, c)| i <= j && c != 0.0)
                .map(|(i, j, c)| (j, i, c)),
        );
        if m.tiles().len() > 1 {
            upper.sort_unstable_by_key(|&(j, i, _)| (j, i));
        }
        for &(j, i, c) in &upper {
            {
                match &map[*s] {
                    ScalarMap::Var(k) => push(k + 1, i, j, c),
                    ScalarMap::Affine { constant, terms } => {
                        push(0, i, j, -constant * c);
                        for &(k, w) in terms {
                            push(k + 1, i, j, w * c);
                        }
                    }
                    ScalarMap::Zero => return Err(Halt::Stale),
                }
            }
        }
    }
    Ok(out)
}

/// `(c, constant)` of `value` (1×1) over the SDP variables.
fn objective_vector(
    value: &Affine,
    map: &[ScalarMap],
    nvars: usize,
) -> Result<(Vec<f64>, f64), Stale> {
    let mut c = vec![0.0; nvars];
    let mut k0 = value.constant[(0, 0)];
    for (s, m) in &value.terms {
        let w = m.get(0, 0);
        if w == 0.0 {
            continue;
        }
        match &map[*s] {
            ScalarMap::Var(k) => c[*k] += w,
            ScalarMap::Affine { constant, terms } => {
                k0 += w * constant;
                for &(k, v) in terms {
                    c[k] += w * v;
                }
            }
            ScalarMap::Zero => return Err(Stale),
        }
    }
    Ok((c, k0))
}

impl Model {
    fn strict_of(&self, k: usize, mode: Mode) -> Option<f64> {
        let c = &self.constraints[k].constraint;
        c.sense.is_strict().then(|| match mode {
            Mode::Optimize => c.margin.unwrap_or(self.strict_margin),
            Mode::Feasibility => 0.0,
        })
    }

    /// Pass 1: the scalar unknowns with a nonzero coefficient; unused variables are errors.
    fn used_scalars(&self) -> Result<BTreeSet<usize>, LmiError> {
        let mut used = BTreeSet::new();
        let dl = self.deadline;
        let objective = self.objective.iter().map(|o| ("objective", &o.value));
        for (name, a) in self
            .constraints
            .iter()
            .map(|c| (c.name.as_str(), &c.evaluated.value))
            .chain(objective)
        {
            let every = dl.every(a.nrows() * a.ncols());
            for (t, (s, m)) in a.terms.iter().enumerate() {
                dl.check_every(t, every, || {
                    "lowering it (finding the unknowns it uses)".to_string()
                })
                .map_err(|e| e.in_constraint(name))?;
                if nonzero(m) {
                    used.insert(*s);
                }
            }
        }
        for v in &self.vars {
            if !(v.first..v.first + v.basis.len()).any(|s| used.contains(&s)) {
                return Err(LmiError::new(
                    ErrorKind::UnusedVariable,
                    format!(
                        "variable {} is declared but no constraint or objective uses it",
                        self.describe_var(v)
                    ),
                ));
            }
        }
        Ok(used)
    }

    /// Pass 2: eliminates the equalities; returns the map (provisional SDP indices) and the
    /// number of provisional SDP variables.
    fn eliminate(&self, used: &BTreeSet<usize>) -> Result<(Vec<ScalarMap>, usize), LmiError> {
        // Rows of A x = b from every entry of every equality.
        let mut cols: BTreeSet<usize> = BTreeSet::new();
        let eqs: Vec<usize> = (0..self.constraints.len())
            .filter(|&k| self.constraints[k].constraint.sense == crate::Sense::Eq)
            .collect();
        for &k in &eqs {
            for (s, m) in &self.constraints[k].evaluated.value.terms {
                if nonzero(m) {
                    cols.insert(*s);
                }
            }
        }
        let cols: Vec<usize> = cols.into_iter().collect();
        let mut a: Vec<Vec<f64>> = Vec::new();
        let mut b: Vec<f64> = Vec::new();
        let mut origin: Vec<(usize, usize, usize)> = Vec::new();
        let dl = self.deadline;
        let stage = || "eliminating the equalities".to_string();
        for &k in &eqs {
            dl.check(stage)?;
            let v = &self.constraints[k].evaluated.value;
            for j in 0..v.ncols() {
                for i in 0..v.nrows() {
                    let mut row = vec![0.0; cols.len()];
                    for (s, m) in &v.terms {
                        if let Ok(p) = cols.binary_search(s) {
                            row[p] += m.get(i, j);
                        }
                    }
                    let rhs = -v.constant[(i, j)];
                    if row.iter().all(|&x| x == 0.0) {
                        if rhs != 0.0 {
                            return Err(self.inconsistent(k, i, j, rhs));
                        }
                        continue;
                    }
                    a.push(row);
                    b.push(rhs);
                    origin.push((k, i, j));
                }
            }
        }
        let (a0, b0, origin0) = (a.clone(), b.clone(), origin.clone());
        // Each row is scaled to max |coefficient| = 1 first, and each right-hand side keeps
        // the magnitude of what was combined into it (`bscale`): the tolerances are then per
        // row. (With tolerances relative to the largest coefficient of all equalities, a row
        // with coefficients near 1e150 made every other row's coefficients "zero" and an
        // inconsistent pair of equalities was accepted — found by tests/fuzz_lowering.rs.)
        for (row, rhs) in a.iter_mut().zip(b.iter_mut()) {
            let s = row.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            row.iter_mut().for_each(|x| *x /= s);
            *rhs /= s;
        }
        let mut bscale: Vec<f64> = b.iter().map(|v| v.abs()).collect();
        let amax = 1.0;
        let tol = 1e-12 * amax * (cols.len().max(a.len()) as f64);
        let mut pivot_col_of_row: Vec<usize> = Vec::new();
        let mut is_pivot = vec![false; cols.len()];
        let nrows = a.len();
        for r in 0..nrows.min(cols.len()) {
            dl.check(stage)?;
            let mut best = (0.0, 0, 0);
            for (p, row) in a.iter().enumerate().skip(r) {
                for (q, &x) in row.iter().enumerate() {
                    if !is_pivot[q] && x.abs() > best.0 {
                        best = (x.abs(), p, q);
                    }
                }
            }
            if best.0 <= tol {
                break;
            }
            let (_, p, q) = best;
            a.swap(r, p);
            b.swap(r, p);
            bscale.swap(r, p);
            origin.swap(r, p);
            let d = a[r][q];
            for x in a[r].iter_mut() {
                *x /= d;
            }
            b[r] /= d;
            bscale[r] /= d.abs();
            for i in 0..nrows {
                if i != r && a[i][q] != 0.0 {
                    let f = a[i][q];
                    let pivot_row = a[r].clone();
                    for (x, v) in a[i].iter_mut().zip(&pivot_row) {
                        // Only what cancels to rounding noise is zeroed, relative to the two
                        // terms: a genuine small coefficient (2e-150 beside 1 after the row
                        // scaling) is kept. Zeroing everything below an absolute `tol`
                        // dropped such terms and a 6×6 system with a 1e150 entry was
                        // "solved" with its equality violated by 11 (found by the fuzz).
                        let (old, d) = (*x, f * v);
                        *x = old - d;
                        if x.abs() <= 8.0 * f64::EPSILON * (old.abs() + d.abs()) {
                            *x = 0.0;
                        }
                    }
                    a[i][q] = 0.0;
                    b[i] -= f * b[r];
                    bscale[i] = bscale[i].max((f * bscale[r]).abs());
                }
            }
            is_pivot[q] = true;
            pivot_col_of_row.push(q);
        }
        let rank = pivot_col_of_row.len();
        for r in rank..nrows {
            if b[r].abs() > 1e-9 * bscale[r] {
                let (k, i, j) = origin[r];
                return Err(self.inconsistent(k, i, j, b[r]));
            }
        }
        // Provisional SDP variables: used, non-pivot unknowns in order.
        let mut map = vec![ScalarMap::Zero; self.nscalars];
        let mut prov = vec![usize::MAX; self.nscalars];
        let mut n = 0;
        let pivot_scalars: BTreeSet<usize> = pivot_col_of_row.iter().map(|&q| cols[q]).collect();
        for &s in used {
            if !pivot_scalars.contains(&s) {
                map[s] = ScalarMap::Var(n);
                prov[s] = n;
                n += 1;
            }
        }
        for (r, &q) in pivot_col_of_row.iter().enumerate() {
            let terms = (0..cols.len())
                .filter(|&f| !is_pivot[f] && a[r][f] != 0.0)
                .map(|f| (prov[cols[f]], -a[r][f]))
                .collect();
            map[cols[q]] = ScalarMap::Affine {
                constant: b[r],
                terms,
            };
        }
        // Check the substitution against the equalities as given: every row must hold
        // identically in the free unknowns. Badly scaled systems (an unknown of size 1e-150
        // next to ones of size 1) can lose the small information to rounding; that is then
        // an error rather than a model that solves as `optimal` with an equality violated
        // (found by tests/fuzz_lowering.rs).
        let value_of = |q: usize| -> (f64, Vec<(usize, f64)>) {
            match &map[cols[q]] {
                ScalarMap::Affine { constant, terms } => (*constant, terms.clone()),
                ScalarMap::Var(k) => (0.0, vec![(*k, 1.0)]),
                ScalarMap::Zero => (0.0, Vec::new()),
            }
        };
        let values: Vec<(f64, Vec<(usize, f64)>)> = (0..cols.len()).map(value_of).collect();
        for (i, row) in a0.iter().enumerate() {
            let mut constant = -b0[i];
            let mut scale = b0[i].abs();
            let mut coef = vec![(0.0f64, 0.0f64); n];
            for (q, &x) in row.iter().enumerate() {
                if x == 0.0 {
                    continue;
                }
                constant += x * values[q].0;
                scale += (x * values[q].0).abs();
                for &(k, w) in &values[q].1 {
                    coef[k].0 += x * w;
                    coef[k].1 += (x * w).abs();
                }
            }
            let bad =
                constant.abs() > 1e-8 * scale || coef.iter().any(|&(c, s)| c.abs() > 1e-8 * s);
            if bad {
                let (k, ii, jj) = origin0[i];
                let c = &self.constraints[k];
                let (bi, bj) = block_of(c.evaluated.partition.as_deref(), ii, jj);
                return Err(LmiError::new(
                    ErrorKind::InconsistentEquality,
                    format!(
                        "the equalities are too badly scaled to eliminate accurately: entry ({}, {}) of this {}×{} equality is off by {constant:.3e} after substitution (relative {:.1e}); rescale the unknowns",
                        ii + 1,
                        jj + 1,
                        c.evaluated.value.nrows(),
                        c.evaluated.value.ncols(),
                        constant.abs() / scale.max(f64::MIN_POSITIVE)
                    ),
                )
                .at_block(bi, bj)
                .in_constraint(&c.name));
            }
        }
        Ok((map, n))
    }

    fn inconsistent(&self, k: usize, i: usize, j: usize, rhs: f64) -> LmiError {
        let c = &self.constraints[k];
        let (bi, bj) = block_of(c.evaluated.partition.as_deref(), i, j);
        LmiError::new(
            ErrorKind::InconsistentEquality,
            format!(
                "the equalities cannot all hold: entry ({}, {}) of this {}×{} equality reduces to 0 = {rhs:.3e} (after eliminating the other equalities)",
                i + 1,
                j + 1,
                c.evaluated.value.nrows(),
                c.evaluated.value.ncols()
            ),
        )
        .at_block(bi, bj)
        .in_constraint(&c.name)
    }

    /// Lowers the whole model (all passes), checking the deadline before each pass and
    /// inside the long ones.
    pub(crate) fn lower(&self, mode: Mode) -> Result<Lowered, LmiError> {
        if let Some(e) = self.decl_errors.first() {
            return Err(e.clone());
        }
        self.deadline
            .check(|| "lowering the model (before it started)".to_string())?;
        let used = self.used_scalars()?;
        let (mut map, nprov) = self.eliminate(&used)?;
        // Pass 3: layout.
        let mut blocks = Vec::new();
        let mut placements = Vec::new();
        let mut ndiag = 0;
        let npsd = self
            .constraints
            .iter()
            .filter(|c| c.constraint.sense != crate::Sense::Eq && c.evaluated.value.nrows() > 1)
            .count();
        for c in &self.constraints {
            let n = c.evaluated.value.nrows();
            placements.push(if c.constraint.sense == crate::Sense::Eq {
                Placement::Equality
            } else if n == 1 {
                ndiag += 1;
                Placement::Diag {
                    block: npsd,
                    offset: ndiag - 1,
                }
            } else {
                blocks.push(Block::Psd(n));
                Placement::Psd {
                    block: blocks.len() - 1,
                }
            });
        }
        let has_strict = self
            .constraints
            .iter()
            .any(|c| c.constraint.sense.is_strict());
        let t_prov = (mode == Mode::Feasibility && has_strict).then_some(nprov);
        let ntot = nprov + usize::from(t_prov.is_some());
        // Pass 4: emission (provisional indices).
        let mut entries = Vec::with_capacity(self.constraints.len());
        for (k, c) in self.constraints.iter().enumerate() {
            let e = match emit(
                &c.evaluated,
                self.strict_of(k, mode),
                t_prov,
                placements[k],
                &map,
                0,
                self.deadline,
            ) {
                Err(Halt::Late(e)) => return Err(e.in_constraint(&c.name)),
                e => e
                    .map_err(|_| Stale)
                    .expect("every unknown with a nonzero coefficient is mapped"),
            };
            entries.push(e);
        }
        let (mut c, obj_const, obj_sign) = match (&self.objective, mode) {
            (Some(o), Mode::Optimize) => {
                let (mut c, k0) = objective_vector(&o.value, &map, ntot).expect("mapped");
                let sign = if o.sense == ObjectiveSense::Maximize {
                    -1.0
                } else {
                    1.0
                };
                c.iter_mut().for_each(|x| *x *= sign);
                (c, k0, sign)
            }
            _ => {
                let mut c = vec![0.0; ntot];
                if let Some(t) = t_prov {
                    c[t] = -1.0;
                }
                (c, 0.0, -1.0)
            }
        };
        // Pass 5: compaction of SDP variables that nothing touches.
        let stage =
            || "lowering the model (finding the SDP variables no entry touches)".to_string();
        self.deadline.check(stage)?;
        let mut touched = vec![false; ntot];
        {
            let mut all: Vec<RawEntry> = entries
                .iter()
                .flatten()
                .copied()
                .filter(|e| e.matrix > 0)
                .collect();
            all.sort_by_key(|e| (e.matrix, e.block, e.row, e.col));
            self.deadline.check(stage)?;
            let mut i = 0;
            while i < all.len() {
                let mut j = i;
                let mut sum = 0.0;
                while j < all.len()
                    && (all[j].matrix, all[j].block, all[j].row, all[j].col)
                        == (all[i].matrix, all[i].block, all[i].row, all[i].col)
                {
                    sum += all[j].value;
                    j += 1;
                }
                if sum != 0.0 {
                    touched[all[i].matrix - 1] = true;
                }
                i = j;
            }
        }
        for (k, &ck) in c.iter().enumerate() {
            if ck != 0.0 {
                touched[k] = true;
            }
        }
        let mut newidx = vec![usize::MAX; ntot];
        let mut nvars = 0;
        for k in 0..ntot {
            if touched[k] || Some(k) == t_prov {
                newidx[k] = nvars;
                nvars += 1;
            }
        }
        if nvars < ntot {
            for list in &mut entries {
                list.retain(|e| e.matrix == 0 || newidx[e.matrix - 1] != usize::MAX);
                for e in list.iter_mut() {
                    if e.matrix > 0 {
                        e.matrix = newidx[e.matrix - 1] + 1;
                    }
                }
            }
            for m in map.iter_mut() {
                match m {
                    ScalarMap::Var(k) => {
                        *m = if newidx[*k] == usize::MAX {
                            ScalarMap::Zero
                        } else {
                            ScalarMap::Var(newidx[*k])
                        }
                    }
                    ScalarMap::Affine { terms, .. } => {
                        terms.retain(|t| newidx[t.0] != usize::MAX);
                        terms.iter_mut().for_each(|t| t.0 = newidx[t.0]);
                    }
                    ScalarMap::Zero => {}
                }
            }
            c = (0..ntot)
                .filter(|&k| newidx[k] != usize::MAX)
                .map(|k| c[k])
                .collect();
        }
        let t_var = t_prov.map(|t| newidx[t]);
        if nvars == 0 {
            return Err(LmiError::new(
                ErrorKind::UnusedVariable,
                "the model has no scalar unknown left after elimination (nothing to solve for)",
            ));
        }
        // Box of the feasibility problem: |z_j| ≤ R for every SDP variable but t.
        let mut extra = Vec::new();
        if mode == Mode::Feasibility {
            let r = self.feasibility_bound;
            let mut off = ndiag;
            for j in (0..nvars).filter(|&j| Some(j) != t_var) {
                for s in [1.0, -1.0] {
                    extra.push(RawEntry {
                        matrix: j + 1,
                        block: npsd,
                        row: off,
                        col: off,
                        value: s,
                    });
                    extra.push(RawEntry {
                        matrix: 0,
                        block: npsd,
                        row: off,
                        col: off,
                        value: -r,
                    });
                    off += 1;
                }
            }
            ndiag = off;
        }
        if ndiag > 0 {
            blocks.push(Block::Diag(ndiag));
        }
        if blocks.is_empty() {
            return Err(LmiError::new(
                ErrorKind::Dimension,
                "the model has no inequality constraint (an SDP needs at least one block)",
            ));
        }
        self.deadline
            .check(|| "building the SDP from the lowered entries".to_string())?;
        let mut low = Lowered {
            mode,
            blocks,
            nvars,
            map,
            placements,
            entries,
            extra,
            c,
            obj_const,
            obj_sign,
            t_var,
            problem: ProblemBuilder::new(vec![Block::Diag(1)], 0).build()?,
        };
        low.problem = low.build().map_err(overflow_error)?;
        Ok(low)
    }

    /// Brings the cached lowering up to date for `mode`: re-lowers when the structure
    /// changed, otherwise re-emits only the constraints whose parameters changed. Stops
    /// with an [`ErrorKind::TimeLimit`] error when the model's deadline has passed before
    /// work that is needed, or passes during a full lowering.
    pub(crate) fn prepare(&mut self, mode: Mode) -> Result<(), LmiError> {
        let fresh = !matches!(&self.lowered, Some(l) if l.mode == mode);
        if fresh {
            self.lowered = Some(self.lower(mode)?);
            self.lower_count += 1;
        } else if !self.dirty_constraints.is_empty() || self.dirty_objective {
            self.deadline.check(|| {
                "updating the lowered SDP after a parameter change (before it started)".to_string()
            })?;
            match self.update() {
                Ok(()) => {}
                Err(Stale) => {
                    self.lowered = Some(self.lower(mode)?);
                    self.lower_count += 1;
                }
            }
        }
        self.dirty_constraints.clear();
        self.dirty_objective = false;
        Ok(())
    }

    /// The re-solve path: re-emit the changed constraints with the kept substitution.
    fn update(&mut self) -> Result<(), Stale> {
        let mut low = self.lowered.take().ok_or(Stale)?;
        let res = (|| {
            for &k in &self.dirty_constraints {
                if low.placements[k] == Placement::Equality {
                    return Err(Stale);
                }
                let ev = &self.constraints[k].evaluated;
                // (Without the deadline: `prepare` checks it before this re-emission, and
                // an error here can only mean re-lowering.)
                low.entries[k] = emit(
                    ev,
                    self.strict_of(k, low.mode),
                    low.t_var,
                    low.placements[k],
                    &low.map,
                    low.entries[k].len(),
                    Deadline::NONE,
                )
                .map_err(|_| Stale)?;
            }
            if self.dirty_objective && low.mode == Mode::Optimize {
                let o = self.objective.as_ref().ok_or(Stale)?;
                let (c, k0) = objective_vector(&o.value, &low.map, low.nvars)?;
                low.c = c.into_iter().map(|x| x * low.obj_sign).collect();
                low.obj_const = k0;
            }
            low.problem = low.build().map_err(|_| Stale)?;
            // Every SDP variable must still be touched.
            let ok =
                (0..low.nvars).all(|j| !low.problem.entries(j + 1).is_empty() || low.c[j] != 0.0);
            if ok {
                Ok(())
            } else {
                Err(Stale)
            }
        })();
        if res.is_ok() {
            self.lowered = Some(low);
        }
        res
    }
}

/// A non-finite entry of the lowered SDP is an overflow in the lowering (a substitution
/// constant times a coefficient, or a sum of such products, beyond f64): a `NonFinite` error
/// about the data, not a bug report (found by tests/fuzz_lowering.rs).
fn overflow_error(e: sdp_core::ProblemError) -> LmiError {
    match e {
        sdp_core::ProblemError::NonFiniteEntry { .. }
        | sdp_core::ProblemError::NonFiniteObjective { .. } => LmiError::new(
            ErrorKind::NonFinite,
            format!(
                "the lowered SDP overflows ({e}): after substituting the equalities, the data span more orders of magnitude than f64 holds; rescale the unknowns or the data"
            ),
        ),
        e => e.into(),
    }
}

impl Lowered {
    fn build(&self) -> Result<Problem, sdp_core::ProblemError> {
        let mut b = ProblemBuilder::new(self.blocks.clone(), self.nvars);
        for (j, &cj) in self.c.iter().enumerate() {
            if cj != 0.0 {
                b.set_objective(j, cj)?;
            }
        }
        for e in self.entries.iter().flatten().chain(&self.extra) {
            b.add_entry(e.matrix, e.block, e.row, e.col, e.value)?;
        }
        b.build()
    }

    /// The model scalars from the SDP variables.
    pub fn scalars(&self, z: &[f64]) -> Vec<f64> {
        self.map
            .iter()
            .map(|m| match m {
                ScalarMap::Var(k) => z[*k],
                ScalarMap::Affine { constant, terms } => {
                    constant + terms.iter().map(|&(k, w)| w * z[k]).sum::<f64>()
                }
                ScalarMap::Zero => 0.0,
            })
            .collect()
    }
}

/// The 1-based block `(row, col)` of entry `(i, j)` under a partition.
pub(crate) fn block_of(partition: Option<&[usize]>, i: usize, j: usize) -> (usize, usize) {
    let Some(p) = partition else { return (1, 1) };
    let find = |x: usize| {
        let mut acc = 0;
        for (k, &s) in p.iter().enumerate() {
            acc += s;
            if x < acc {
                return k + 1;
            }
        }
        p.len()
    };
    (find(i), find(j))
}
