//! Fuzzing the DSL: random models — variables of every kind and size (0, small, huge),
//! random affine expressions, block matrices with mismatched sizes and mirrored blocks that
//! disagree, NaN/Inf/enormous constants, redundant and contradictory equalities, unused
//! variables, objectives of the right and the wrong shape, parameters changed after a
//! solve — run through [`Model::add`], [`Model::problem`] and, when small, [`Model::solve`].
//!
//! Every call must return `Ok` or a typed `Err` with a message (never panic; a panic is
//! caught and reported with the case), no case may allocate more than [`PEAK_LIMIT`] bytes
//! (counted by a global allocator wrapper in this test binary), and an `Optimal` answer is
//! checked *independently*: each accepted constraint is evaluated here from the case's own
//! description at the returned variable values, and its eigenvalues (faer) must be ≥ −tol,
//! its equalities must hold, the objective must be the reported one, and the variables must
//! have their declared structure. Infeasibility statuses must carry a valid certificate.
//!
//! Cases: `FUZZ_CASES` (default 20 000, a few seconds in release); seed: `FUZZ_SEED` (default fixed,
//! so CI is reproducible). A big run: `FUZZ_CASES=200000 FUZZ_SEED=7 cargo test --release
//! -p lmi-dsl --test fuzz_lowering -- --nocapture`.

// NaN-safe comparisons `!(a <= b)` on purpose (a NaN must fail); grids read best indexed.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use faer::{Mat, Side};
use lmi_dsl::prelude::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use sdp_core::Status;
use std::alloc::{GlobalAlloc, Layout, System};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

// ---------------------------------------------------------------------------------------
// Allocation accounting.

/// A case may not have more than this many bytes live at once (beyond what was live when
/// it started). The largest legitimate case here (a few 4×4 LMIs) needs well under 10 MB.
const PEAK_LIMIT: usize = 256 << 20;
/// A single request above this fails (the process then aborts with "memory allocation of
/// N bytes failed", which names the crash) instead of exhausting the machine.
const SINGLE_LIMIT: usize = 1 << 31;

struct Counting;
static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grow(n: usize) {
    let now = CURRENT.fetch_add(n, Ordering::Relaxed) + n;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

// SAFETY: every call is forwarded to `System` with the same layout; the counters only
// observe sizes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if l.size() > SINGLE_LIMIT {
            refuse(l.size());
            return std::ptr::null_mut();
        }
        let p = System.alloc(l);
        if !p.is_null() {
            grow(l.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        if l.size() > SINGLE_LIMIT {
            refuse(l.size());
            return std::ptr::null_mut();
        }
        let p = System.alloc_zeroed(l);
        if !p.is_null() {
            grow(l.size());
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l);
        CURRENT.fetch_sub(l.size(), Ordering::Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        if new > SINGLE_LIMIT {
            refuse(new);
            return std::ptr::null_mut();
        }
        let q = System.realloc(p, l, new);
        if !q.is_null() {
            CURRENT.fetch_sub(l.size(), Ordering::Relaxed);
            grow(new);
        }
        q
    }
}

/// Says where a refused request came from before the process aborts.
fn refuse(size: usize) {
    eprintln!(
        "fuzz_lowering: refusing an allocation of {size} bytes at\n{}",
        std::backtrace::Backtrace::force_capture()
    );
}

#[global_allocator]
static ALLOC: Counting = Counting;

// ---------------------------------------------------------------------------------------
// The case description: a byte-code script read by a deterministic generator, so that
// proptest shrinks a failure to a short script.

/// Reads choices from the script; an exhausted script reads 0 (the most benign choice).
struct Gen<'a> {
    script: &'a [u32],
    pos: usize,
    floats: &'a [f64],
    fpos: usize,
    corrupted: bool,
}

impl Gen<'_> {
    fn next(&mut self, n: usize) -> usize {
        let v = self.script.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        if n == 0 {
            0
        } else {
            v as usize % n
        }
    }
    /// `true` with probability about `per_mille / 1000`.
    fn chance(&mut self, per_mille: usize) -> bool {
        self.next(1000) < per_mille
    }
    /// A block size: mostly 1–3, sometimes 0 or huge.
    fn size(&mut self) -> usize {
        match self.next(80) {
            0 => 0,
            1 => [
                1 << 16,
                1 << 20,
                46_341,
                3_037_000_500,
                1 << 32,
                usize::MAX / 2 + 1,
                usize::MAX,
            ][self.next(7)],
            _ => 1 + self.next(3),
        }
    }
    fn small(&mut self) -> usize {
        1 + self.next(3)
    }
    fn value(&mut self) -> f64 {
        if self.chance(2) {
            self.corrupted = true;
            return [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][self.next(3)];
        }
        match self.next(8) {
            0 => 0.0,
            1 => 1.0,
            2 => -1.0,
            3 => (self.next(9) as f64 - 4.0) / 2.0,
            4 if self.chance(100) => [1e300, -1e300, 1e-300, 1e150, f64::MAX][self.next(5)],
            _ => {
                let k = self.fpos;
                self.fpos += 1;
                self.floats.get(k).copied().unwrap_or(0.5)
            }
        }
    }
    fn mat(&mut self, r: usize, c: usize) -> Mat<f64> {
        let mut m = Mat::zeros(r, c);
        for j in 0..c {
            for i in 0..r {
                m[(i, j)] = self.value();
            }
        }
        m
    }
    fn sym_mat(&mut self, n: usize) -> Mat<f64> {
        let mut m = self.mat(n, n);
        for j in 0..n {
            for i in 0..j {
                m[(j, i)] = m[(i, j)];
            }
        }
        m
    }
}

/// A declared variable of the case.
#[derive(Clone, Debug)]
enum VarSpec {
    Sym(usize),
    Full(usize, usize),
    Diag(usize),
    Scalar,
    BlockDiag(Vec<usize>),
    /// Entries as strings; `true` when the pattern is symmetric by construction.
    Structured(Vec<Vec<String>>, bool),
}

impl VarSpec {
    fn shape(&self) -> (usize, usize) {
        match self {
            VarSpec::Sym(n) | VarSpec::Diag(n) => (*n, *n),
            VarSpec::Full(r, c) => (*r, *c),
            VarSpec::Scalar => (1, 1),
            VarSpec::BlockDiag(s) => {
                let n = s.iter().fold(0usize, |a, b| a.saturating_add(*b));
                (n, n)
            }
            VarSpec::Structured(rows, _) => (rows.len(), rows.first().map_or(0, Vec::len)),
        }
    }
    fn symmetric(&self) -> bool {
        match self {
            VarSpec::Full(r, c) => *r == 1 && *c == 1,
            VarSpec::Structured(_, s) => *s,
            _ => true,
        }
    }
}

/// An expression of the case, with the sizes the generator meant for `I` and `0`.
#[derive(Clone, Debug)]
enum E {
    Var(usize),
    /// A variable of another model (must be rejected).
    Foreign,
    Param(usize),
    Const(Mat<f64>),
    /// `eye(n)` when explicit, `I` (size inferred) otherwise.
    Eye(usize, bool),
    /// `zeros(r, c)` when explicit, `0` (size inferred) otherwise.
    Zero(usize, usize, bool),
    Add(Box<E>, Box<E>),
    Sub(Box<E>, Box<E>),
    Neg(Box<E>),
    Scale(f64, Box<E>),
    Mul(Box<E>, Box<E>),
    T(Box<E>),
    Sm(Box<E>),
    Tr(Box<E>),
    Block(Vec<Vec<C>>),
}

#[derive(Clone, Debug)]
enum C {
    E(E),
    Mirror,
    Zero(usize, usize),
}

#[derive(Clone, Debug)]
struct ConSpec {
    name: String,
    lhs: E,
    sense: Sense,
    rhs: E,
    margin: Option<f64>,
}

#[derive(Clone, Debug)]
struct Case {
    vars: Vec<(String, VarSpec)>,
    params: Vec<(String, Mat<f64>)>,
    cons: Vec<ConSpec>,
    objective: Option<(bool, E)>,
    strict_margin: Option<f64>,
    bound: Option<f64>,
    /// After the first solve: set parameter k to this value and solve again.
    reparam: Option<(usize, Mat<f64>)>,
}

fn b(e: E) -> Box<E> {
    Box::new(e)
}

struct Shapes<'a> {
    vars: &'a [(String, VarSpec)],
    params: &'a [(String, Mat<f64>)],
}

fn gen_any(g: &mut Gen, s: &Shapes, r: usize, c: usize, depth: usize) -> E {
    if g.chance(12) {
        // A deliberately ill-typed operand.
        g.corrupted = true;
        let (r2, c2) = match g.next(3) {
            0 => (r + 1, c),
            1 => (r, c + 1),
            _ => (c, r),
        };
        if g.chance(100) {
            return E::Foreign;
        }
        return gen_leaf(g, s, r2, c2);
    }
    if depth == 0 || r > 4 || c > 4 {
        return gen_leaf(g, s, r, c);
    }
    let d = depth - 1;
    match g.next(14) {
        0..=2 => gen_leaf(g, s, r, c),
        3 => {
            let k = g.small();
            E::Mul(b(E::Const(g.mat(r, k))), b(gen_any(g, s, k, c, d)))
        }
        4 => {
            let k = g.small();
            E::Mul(b(gen_any(g, s, r, k, d)), b(E::Const(g.mat(k, c))))
        }
        5 => E::Mul(b(gen_scalar(g, s, d)), b(gen_any(g, s, r, c, d))),
        6 => E::Add(b(gen_any(g, s, r, c, d)), b(gen_any(g, s, r, c, d))),
        7 => E::Sub(b(gen_any(g, s, r, c, d)), b(gen_any(g, s, r, c, d))),
        8 => E::Neg(b(gen_any(g, s, r, c, d))),
        9 => E::Scale(g.value(), b(gen_any(g, s, r, c, d))),
        10 => E::T(b(gen_any(g, s, c, r, d))),
        11 if r == c => gen_sym(g, s, r, d),
        12 if r == c => E::Mul(b(gen_scalar(g, s, d)), b(E::Eye(r, g.chance(500)))),
        _ => gen_leaf(g, s, r, c),
    }
}

fn gen_leaf(g: &mut Gen, s: &Shapes, r: usize, c: usize) -> E {
    let fit: Vec<usize> = (0..s.vars.len())
        .filter(|&k| s.vars[k].1.shape() == (r, c))
        .collect();
    let fit_t: Vec<usize> = (0..s.vars.len())
        .filter(|&k| s.vars[k].1.shape() == (c, r))
        .collect();
    let pfit: Vec<usize> = (0..s.params.len())
        .filter(|&k| (s.params[k].1.nrows(), s.params[k].1.ncols()) == (r, c))
        .collect();
    match g.next(6) {
        0 | 1 if !fit.is_empty() => E::Var(fit[g.next(fit.len())]),
        2 if !fit_t.is_empty() => E::T(b(E::Var(fit_t[g.next(fit_t.len())]))),
        3 if !pfit.is_empty() => E::Param(pfit[g.next(pfit.len())]),
        4 => E::Zero(r, c, g.chance(500) || r > 3 || c > 3),
        5 if r == c && r <= 3 => E::Eye(r, g.chance(300)),
        _ if r <= 4 && c <= 4 => E::Const(g.mat(r, c)),
        _ => E::Zero(r, c, true),
    }
}

fn gen_scalar(g: &mut Gen, s: &Shapes, depth: usize) -> E {
    match g.next(4) {
        0 => {
            let k = g.small();
            E::Tr(b(gen_any(g, s, k, k, depth.saturating_sub(1))))
        }
        1 => E::Const(g.mat(1, 1)),
        _ => gen_any(g, s, 1, 1, depth.saturating_sub(1)),
    }
}

fn gen_sym(g: &mut Gen, s: &Shapes, n: usize, depth: usize) -> E {
    if g.chance(10) {
        g.corrupted = true;
        return gen_any(g, s, n, n, depth);
    }
    let fit: Vec<usize> = (0..s.vars.len())
        .filter(|&k| s.vars[k].1.shape() == (n, n) && s.vars[k].1.symmetric())
        .collect();
    let pfit: Vec<usize> = (0..s.params.len())
        .filter(|&k| (s.params[k].1.nrows(), s.params[k].1.ncols()) == (n, n))
        .collect();
    let d = depth.saturating_sub(1);
    if n > 4 {
        // Huge orders: only size-carrying leaves (the DSL must reject them without
        // allocating them; the generator must not allocate them either).
        return match g.next(4) {
            0 if !fit.is_empty() => E::Var(fit[g.next(fit.len())]),
            1 => E::Zero(n, n, true),
            2 => E::Scale(g.value(), b(E::Eye(n, true))),
            _ => E::Eye(n, true),
        };
    }
    match g.next(12) {
        0 | 1 if !fit.is_empty() => E::Var(fit[g.next(fit.len())]),
        2 if depth > 0 => E::Sm(b(gen_any(g, s, n, n, d))),
        3 if depth > 0 => {
            let k = g.small();
            let a = g.mat(k, n);
            let at = E::T(b(E::Const(a.clone())));
            E::Mul(b(E::Mul(b(at), b(gen_sym(g, s, k, d)))), b(E::Const(a)))
        }
        4 if depth > 0 => E::Add(b(gen_sym(g, s, n, d)), b(gen_sym(g, s, n, d))),
        5 if depth > 0 => E::Sub(b(gen_sym(g, s, n, d)), b(gen_sym(g, s, n, d))),
        6 if depth > 0 => E::Scale(g.value(), b(gen_sym(g, s, n, d))),
        7 => E::Mul(b(gen_scalar(g, s, d)), b(E::Eye(n, g.chance(300)))),
        8 if depth > 0 && n >= 2 => gen_block(g, s, n, d),
        9 if !pfit.is_empty() => E::Param(pfit[g.next(pfit.len())]),
        10 if depth > 0 => E::Neg(b(gen_sym(g, s, n, d))),
        _ => E::Const(g.sym_mat(n)),
    }
}

/// A symmetric block matrix of order `n` over a random partition of `n`.
fn gen_block(g: &mut Gen, s: &Shapes, n: usize, depth: usize) -> E {
    let mut parts = Vec::new();
    let mut left = n;
    while left > 0 {
        let p = 1 + g.next(left);
        parts.push(p);
        left -= p;
    }
    let k = parts.len();
    let mut grid: Vec<Vec<Option<C>>> = vec![vec![None; k]; k];
    for i in 0..k {
        grid[i][i] = Some(C::E(gen_sym(g, s, parts[i], depth)));
        for j in i + 1..k {
            let up = if g.chance(250) {
                C::Zero(parts[i], parts[j])
            } else {
                C::E(gen_any(g, s, parts[i], parts[j], depth))
            };
            let low = match (&up, g.next(10)) {
                (_, 0..=4) => C::Mirror,
                (C::Zero(..), _) => C::Zero(parts[j], parts[i]),
                (C::E(u), 5..=8) => C::E(E::T(b(u.clone()))),
                (C::E(u), _) => {
                    // A mirror that disagrees with its block.
                    g.corrupted = true;
                    if g.chance(500) {
                        C::E(E::Scale(2.0, b(E::T(b(u.clone())))))
                    } else {
                        C::E(gen_any(g, s, parts[j], parts[i], depth))
                    }
                }
                (C::Mirror, _) => C::Mirror,
            };
            grid[i][j] = Some(up);
            grid[j][i] = Some(low);
        }
    }
    if g.chance(20) {
        // A ragged or doubly mirrored grid.
        g.corrupted = true;
        if g.chance(500) && k >= 2 {
            grid[0][1] = Some(C::Mirror);
            grid[1][0] = Some(C::Mirror);
        } else {
            grid[k - 1].pop();
        }
    }
    if g.chance(20) {
        g.corrupted = true;
        let i = g.next(k);
        if let Some(c) = grid[i].get_mut(i) {
            *c = Some(C::Mirror);
        }
    }
    E::Block(
        grid.into_iter()
            .map(|r| r.into_iter().map(|c| c.expect("filled")).collect())
            .collect(),
    )
}

const ENTRIES: [&str; 14] = [
    "0", "a", "b", "-a", "2*a + 1", "a - b", "1e-3*c", "", "2*", "a b", "1e999*a", "-", "+a", "0.5",
];

fn gen_case(g: &mut Gen) -> Case {
    let mut vars = Vec::new();
    for k in 0..g.next(5) {
        let name = match g.next(60) {
            0 => String::new(),
            1 if k > 0 => "V0".to_string(),
            _ => format!("V{k}"),
        };
        let spec = match g.next(7) {
            0 | 1 => VarSpec::Sym(g.size()),
            2 => VarSpec::Full(g.size(), g.size()),
            3 => VarSpec::Diag(g.size()),
            4 => VarSpec::Scalar,
            5 => {
                let sizes = (0..1 + g.next(3)).map(|_| g.size()).collect();
                VarSpec::BlockDiag(sizes)
            }
            _ => {
                let (r, c) = (g.small(), g.small());
                let sym = r == c && g.chance(600);
                let mut rows = vec![vec![String::new(); c]; r];
                for i in 0..r {
                    for j in 0..c {
                        rows[i][j] = if sym && j < i {
                            rows[j][i].clone()
                        } else if g.chance(900) {
                            ENTRIES[g.next(7)].to_string()
                        } else {
                            ENTRIES[g.next(ENTRIES.len())].to_string()
                        };
                    }
                }
                if g.chance(20) {
                    rows[0].push("a".into());
                }
                VarSpec::Structured(rows, sym)
            }
        };
        vars.push((name, spec));
    }
    let mut params = Vec::new();
    for k in 0..g.next(3) {
        let n = g.small();
        params.push((format!("p{k}"), g.sym_mat(n)));
    }
    let s = Shapes {
        vars: &vars,
        params: &params,
    };
    let mut cons: Vec<ConSpec> = Vec::new();
    for k in 0..g.next(6) {
        let name = match g.next(80) {
            0 => String::new(),
            1 if k > 0 => "c0".to_string(),
            _ => format!("c{k}"),
        };
        let sense = [Sense::Ge, Sense::Gt, Sense::Le, Sense::Lt, Sense::Eq][g.next(5)];
        let eqs: Vec<usize> = (0..cons.len())
            .filter(|&i| cons[i].sense == Sense::Eq)
            .collect();
        let (lhs, rhs) = if sense == Sense::Eq && !eqs.is_empty() && g.chance(400) {
            // A copy of an earlier equality: redundant (scaled) or contradictory (shifted).
            let e = &cons[eqs[g.next(eqs.len())]];
            let f = [2.0, -0.5, 1.0][g.next(3)];
            if g.chance(500) {
                (E::Scale(f, b(e.lhs.clone())), E::Scale(f, b(e.rhs.clone())))
            } else {
                let (r, c) = shape_of(&e.lhs, &vars, &params).unwrap_or((1, 1));
                (
                    e.lhs.clone(),
                    E::Add(b(e.rhs.clone()), b(E::Const(g.mat(r, c)))),
                )
            }
        } else if sense == Sense::Eq {
            let (r, c) = (g.small(), g.small());
            let rhs = if g.chance(500) {
                E::Zero(r, c, false)
            } else {
                gen_any(g, &s, r, c, 1)
            };
            (gen_any(g, &s, r, c, 2), rhs)
        } else {
            let n = if g.chance(30) {
                g.size()
            } else {
                1 + g.next(4)
            };
            let rhs = if g.chance(500) {
                E::Zero(n, n, false)
            } else {
                gen_sym(g, &s, n, 1)
            };
            (gen_sym(g, &s, n, 2), rhs)
        };
        let margin = match g.next(30) {
            0 => Some(0.0),
            1 => Some(1e-3),
            2 => Some(-1.0),
            3 => Some(f64::NAN),
            _ => None,
        };
        cons.push(ConSpec {
            name,
            lhs,
            sense,
            rhs,
            margin,
        });
    }
    // Most declared variables get used (an unused one is an error that ends the case).
    for k in 0..vars.len() {
        let used = cons
            .iter()
            .any(|c| mentions(&c.lhs, k) || mentions(&c.rhs, k));
        if used || g.chance(150) {
            continue;
        }
        let (r, c) = vars[k].1.shape();
        if r > 4 || c > 4 || r == 0 || c == 0 {
            continue;
        }
        let bound = 1.0 + g.next(10) as f64;
        let sym = vars[k].1.symmetric() && r == c;
        let order = if sym { r } else { r + c };
        let lhs = if sym {
            E::Add(
                b(E::Var(k)),
                b(E::Scale(bound, b(E::Eye(r, g.chance(500))))),
            )
        } else {
            // ‖V‖ ≤ bound as [bound·I, V; Vᵀ, bound·I] ⪰ 0.
            E::Block(vec![
                vec![C::E(E::Scale(bound, b(E::Eye(r, true)))), C::E(E::Var(k))],
                vec![C::Mirror, C::E(E::Scale(bound, b(E::Eye(c, true))))],
            ])
        };
        cons.push(ConSpec {
            name: format!("use{k}"),
            lhs,
            sense: if g.chance(500) { Sense::Ge } else { Sense::Gt },
            rhs: E::Zero(order, order, false),
            margin: None,
        });
    }
    let objective = match g.next(5) {
        0 | 1 => None,
        2 => Some((false, gen_scalar(g, &s, 2))),
        3 => Some((true, gen_scalar(g, &s, 2))),
        _ => {
            let (r, c) = (g.small(), g.small());
            Some((false, gen_any(g, &s, r, c, 1)))
        }
    };
    let strict_margin = match g.next(30) {
        0 => Some(0.0),
        1 => Some(-1.0),
        2 => Some(f64::INFINITY),
        _ => None,
    };
    let bound = match g.next(30) {
        0 => Some(1.0),
        1 => Some(0.0),
        2 => Some(f64::NAN),
        _ => None,
    };
    let reparam = if !params.is_empty() && g.chance(500) {
        let k = g.next(params.len());
        let n = params[k].1.nrows();
        let value = match g.next(6) {
            0 => g.mat(n, n),
            1 => g.mat(n + 1, n),
            _ => g.sym_mat(n),
        };
        Some((k, value))
    } else {
        None
    };
    Case {
        vars,
        params,
        cons,
        objective,
        strict_margin,
        bound,
        reparam,
    }
}

/// Whether `e` mentions variable `k`.
fn mentions(e: &E, k: usize) -> bool {
    match e {
        E::Var(j) => *j == k,
        E::Foreign | E::Param(_) | E::Const(_) | E::Eye(..) | E::Zero(..) => false,
        E::Add(x, y) | E::Sub(x, y) | E::Mul(x, y) => mentions(x, k) || mentions(y, k),
        E::Neg(x) | E::Scale(_, x) | E::T(x) | E::Sm(x) | E::Tr(x) => mentions(x, k),
        E::Block(rows) => rows
            .iter()
            .flatten()
            .any(|c| matches!(c, C::E(x) if mentions(x, k))),
    }
}

fn shape_of(
    e: &E,
    vars: &[(String, VarSpec)],
    params: &[(String, Mat<f64>)],
) -> Option<(usize, usize)> {
    let vals: Vec<Mat<f64>> = vars
        .iter()
        .map(|(_, v)| {
            let (r, c) = v.shape();
            if r <= 8 && c <= 8 {
                Mat::zeros(r, c)
            } else {
                Mat::zeros(0, 0)
            }
        })
        .collect();
    let pv: Vec<Mat<f64>> = params.iter().map(|p| p.1.clone()).collect();
    ev(e, &vals, &pv, false).map(|m| (m.nrows(), m.ncols()))
}

// ---------------------------------------------------------------------------------------
// Building the DSL objects and evaluating independently.

fn build(e: &E, vars: &[Var], params: &[Param], foreign: Var) -> Expr {
    let bb = |x: &E| build(x, vars, params, foreign);
    match e {
        E::Var(k) => vars[*k].into_expr(),
        E::Foreign => foreign.into_expr(),
        E::Param(k) => params[*k].into_expr(),
        E::Const(m) => m.into_expr(),
        E::Eye(n, true) => eye(*n),
        E::Eye(_, false) => I.into_expr(),
        E::Zero(r, c, true) => zeros(*r, *c),
        E::Zero(_, _, false) => Expr::zero(),
        E::Add(a, c) => bb(a) + bb(c),
        E::Sub(a, c) => bb(a) - bb(c),
        E::Neg(a) => -bb(a),
        E::Scale(k, a) => *k * bb(a),
        E::Mul(a, c) => bb(a) * bb(c),
        E::T(a) => bb(a).t(),
        E::Sm(a) => sm(bb(a)),
        E::Tr(a) => tr(bb(a)),
        E::Block(rows) => block(
            rows.iter()
                .map(|r| {
                    r.iter()
                        .map(|c| match c {
                            C::E(x) => Cell::Expr(bb(x)),
                            C::Mirror => Cell::Mirror,
                            C::Zero(..) => Cell::Zero,
                        })
                        .collect()
                })
                .collect(),
        ),
    }
}

/// The value of `e` at the variable values `vals` (with `abs`, of the same tree with every
/// datum and value replaced by its magnitude and every difference by a sum: a bound on the
/// magnitudes that meet in each entry, for the rounding tolerance). `None` when the sizes
/// do not fit (the generator corrupted them).
fn ev(e: &E, vals: &[Mat<f64>], params: &[Mat<f64>], abs: bool) -> Option<Mat<f64>> {
    let a = |m: &Mat<f64>| {
        if abs {
            Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)].abs())
        } else {
            m.clone()
        }
    };
    let go = |x: &E| ev(x, vals, params, abs);
    let same = |x: &Mat<f64>, y: &Mat<f64>| (x.nrows(), x.ncols()) == (y.nrows(), y.ncols());
    Some(match e {
        E::Var(k) => a(vals.get(*k)?),
        E::Foreign => return None,
        E::Param(k) => a(&params[*k]),
        E::Const(m) => a(m),
        E::Eye(n, _) => Mat::identity(*n, *n),
        E::Zero(r, c, _) => Mat::zeros(*r, *c),
        E::Add(x, y) => {
            let (x, y) = (go(x)?, go(y)?);
            if !same(&x, &y) {
                return None;
            }
            x + y
        }
        E::Sub(x, y) => {
            let (x, y) = (go(x)?, go(y)?);
            if !same(&x, &y) {
                return None;
            }
            if abs {
                x + y
            } else {
                x - y
            }
        }
        E::Neg(x) => {
            let x = go(x)?;
            if abs {
                x
            } else {
                -x
            }
        }
        E::Scale(k, x) => go(x)? * faer::Scale(if abs { k.abs() } else { *k }),
        E::Mul(x, y) => {
            let (x, y) = (go(x)?, go(y)?);
            if x.ncols() == y.nrows() {
                &x * &y
            } else if (x.nrows(), x.ncols()) == (1, 1) {
                &y * faer::Scale(x[(0, 0)])
            } else if (y.nrows(), y.ncols()) == (1, 1) {
                &x * faer::Scale(y[(0, 0)])
            } else {
                return None;
            }
        }
        E::T(x) => go(x)?.transpose().to_owned(),
        E::Sm(x) => {
            let x = go(x)?;
            if x.nrows() != x.ncols() {
                return None;
            }
            &x + x.transpose()
        }
        E::Tr(x) => {
            let x = go(x)?;
            if x.nrows() != x.ncols() {
                return None;
            }
            let t: f64 = (0..x.nrows()).map(|i| x[(i, i)]).sum();
            Mat::from_fn(1, 1, |_, _| t)
        }
        E::Block(rows) => {
            let k = rows.len();
            if rows.iter().any(|r| r.len() != k) {
                return None;
            }
            let mut cells: Vec<Vec<Option<Mat<f64>>>> = vec![vec![None; k]; k];
            for i in 0..k {
                for j in 0..k {
                    cells[i][j] = match &rows[i][j] {
                        C::E(x) => Some(go(x)?),
                        C::Zero(r, c) => Some(Mat::zeros(*r, *c)),
                        C::Mirror => None,
                    };
                }
            }
            for i in 0..k {
                for j in 0..k {
                    if matches!(rows[i][j], C::Mirror) {
                        if i == j || matches!(rows[j][i], C::Mirror) {
                            return None;
                        }
                        cells[i][j] = Some(cells[j][i].as_ref()?.transpose().to_owned());
                    }
                }
            }
            let h: Vec<usize> = (0..k)
                .map(|i| cells[i][0].as_ref().unwrap().nrows())
                .collect();
            let w: Vec<usize> = (0..k)
                .map(|j| cells[0][j].as_ref().unwrap().ncols())
                .collect();
            let (nr, nc) = (h.iter().sum(), w.iter().sum());
            let mut out = Mat::zeros(nr, nc);
            let mut r0 = 0;
            for i in 0..k {
                let mut c0 = 0;
                for j in 0..k {
                    let m = cells[i][j].as_ref().unwrap();
                    if (m.nrows(), m.ncols()) != (h[i], w[j]) {
                        return None;
                    }
                    out.as_mut().submatrix_mut(r0, c0, h[i], w[j]).copy_from(m);
                    c0 += w[j];
                }
                r0 += h[i];
            }
            out
        }
    })
}

fn max_abs(m: &Mat<f64>) -> f64 {
    let mut a: f64 = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            a = a.max(m[(i, j)].abs());
        }
    }
    a
}

fn min_eig(m: &Mat<f64>) -> f64 {
    let s = Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    s.self_adjoint_eigenvalues(Side::Lower)
        .map(|v| v.first().copied().unwrap_or(f64::INFINITY))
        .unwrap_or(f64::NAN)
}

#[derive(Default, Debug)]
struct Stats {
    cases: usize,
    added_ok: usize,
    added_err: usize,
    lowered_ok: usize,
    lowered_err: usize,
    solved: usize,
    optimal_verified: usize,
    unverifiable: usize,
    infeasible_certified: usize,
    other_status: usize,
    reparam_solves: usize,
    max_case_seconds: f64,
    max_peak_bytes: usize,
    error_kinds: std::collections::BTreeMap<String, usize>,
}

fn kind_of(e: &LmiError, st: &mut Stats) -> Result<(), String> {
    let s = e.to_string();
    if s.is_empty() || e.message().is_empty() {
        return Err(format!("an error without a message: {e:?}"));
    }
    if s.contains("a bug in lmi-dsl") {
        return Err(format!("lmi-dsl lowered an SDP that sdp-core rejects: {e}"));
    }
    *st.error_kinds.entry(format!("{:?}", e.kind())).or_default() += 1;
    Ok(())
}

/// Checks an `Ok` solve of the case independently.
fn verify(
    case: &Case,
    accepted: &[usize],
    params: &[Mat<f64>],
    vars: &[Var],
    sol: &LmiSolution,
    problem: &sdp_core::Problem,
    st: &mut Stats,
) -> Result<(), String> {
    // Without an (accepted) objective the model solved its feasibility problem.
    let feasibility = sol.objective.is_none();
    let what = || format!("status {}, report:\n{sol}", sol.status);
    match sol.status {
        Status::Optimal => {}
        Status::PrimalInfeasible | Status::DualInfeasible => {
            let cert =
                sol.sdp.certificate.as_ref().ok_or_else(|| {
                    format!("infeasible status without a certificate: {}", what())
                })?;
            let v = cert.violation(problem);
            if !(v <= 1e-6) {
                return Err(format!("certificate violation {v:e}: {}", what()));
            }
            st.infeasible_certified += 1;
            return Ok(());
        }
        _ => {
            st.other_status += 1;
            return Ok(());
        }
    }
    let mut vals = Vec::new();
    for (k, v) in vars.iter().enumerate() {
        let m = sol.value(*v).map_err(|e| e.to_string())?.clone();
        if (m.nrows(), m.ncols()) != case.vars[k].1.shape() {
            return Err(format!("variable {k} has the wrong size: {}", what()));
        }
        if m.as_ref().norm_max().is_nan() {
            return Err(format!("variable {k} is NaN: {}", what()));
        }
        let n = m.nrows();
        let structural = match &case.vars[k].1 {
            VarSpec::Sym(_) | VarSpec::BlockDiag(_) => {
                (0..n).all(|j| (0..n).all(|i| m[(i, j)] == m[(j, i)]))
            }
            VarSpec::Diag(_) => (0..n).all(|j| (0..n).all(|i| i == j || m[(i, j)] == 0.0)),
            _ => true,
        };
        if !structural {
            return Err(format!(
                "variable {k} lost its structure {:?}: {}",
                case.vars[k].1,
                what()
            ));
        }
        if let VarSpec::BlockDiag(sizes) = &case.vars[k].1 {
            let mut owner = Vec::new();
            for (b, &s) in sizes.iter().enumerate() {
                owner.extend(std::iter::repeat_n(b, s));
            }
            for j in 0..n {
                for i in 0..n {
                    if owner[i] != owner[j] && m[(i, j)] != 0.0 {
                        return Err(format!(
                            "block-diagonal variable {k} has ({i}, {j}) ≠ 0: {}",
                            what()
                        ));
                    }
                }
            }
        }
        vals.push(m);
    }
    let global = 1.0
        + problem
            .entries(0)
            .iter()
            .fold(0.0f64, |a, e| a.max(e.value.abs()));
    let t_ok = sol.feasibility_margin.is_none_or(|t| t >= 0.0);
    let mut verified_any = false;
    for &k in accepted {
        let c = &case.cons[k];
        let (Some(l), Some(r), Some(la), Some(ra)) = (
            ev(&c.lhs, &vals, params, false),
            ev(&c.rhs, &vals, params, false),
            ev(&c.lhs, &vals, params, true),
            ev(&c.rhs, &vals, params, true),
        ) else {
            st.unverifiable += 1;
            continue;
        };
        // `0` on a side is a zero of the other side's size.
        let r = if (r.nrows(), r.ncols()) != (l.nrows(), l.ncols()) && max_abs(&r) == 0.0 {
            Mat::zeros(l.nrows(), l.ncols())
        } else {
            r
        };
        if (r.nrows(), r.ncols()) != (l.nrows(), l.ncols()) {
            st.unverifiable += 1;
            continue;
        }
        // The solver's promise is relative to the whole SDP (DIMACS: λmin(X) ≥
        // −tol·(1 + ‖F₀‖max)); the first term allows for rounding in this constraint.
        let scale = 1.0 + max_abs(&la).max(max_abs(&ra));
        let tol = 1e-6 * scale + 1e-7 * global;
        let f = match c.sense {
            Sense::Ge | Sense::Gt | Sense::Eq => &l - &r,
            Sense::Le | Sense::Lt => &r - &l,
        };
        if c.sense == Sense::Eq {
            let d = max_abs(&f);
            if !(d <= tol) {
                return Err(format!(
                    "constraint '{}' (equality) is violated by {d:e} (tol {tol:e}) at an optimal point: {}",
                    c.name,
                    what()
                ));
            }
        } else {
            if c.sense.is_strict() && feasibility && !t_ok {
                continue;
            }
            let asym = (0..f.nrows())
                .flat_map(|j| (0..f.nrows()).map(move |i| (i, j)))
                .fold(0.0f64, |a, (i, j)| a.max((f[(i, j)] - f[(j, i)]).abs()));
            if !(asym <= tol) {
                return Err(format!(
                    "constraint '{}' is not symmetric at the solution (asymmetry {asym:e}) yet was accepted: {}",
                    c.name,
                    what()
                ));
            }
            let l = min_eig(&f);
            if !(l >= -tol) {
                return Err(format!(
                    "constraint '{}' has λmin = {l:e} < −{tol:e} at an optimal point: {}",
                    c.name,
                    what()
                ));
            }
        }
        verified_any = true;
    }
    if let (Some((_, e)), false) = (&case.objective, feasibility) {
        if let (Some(v), Some(va)) = (ev(e, &vals, params, false), ev(e, &vals, params, true)) {
            if (v.nrows(), v.ncols()) == (1, 1) {
                let got = sol.objective.ok_or("no objective value reported")?;
                let tol = 1e-6 * (1.0 + va[(0, 0)]);
                if !((got - v[(0, 0)]).abs() <= tol) {
                    return Err(format!(
                        "reported objective {got:e} but the objective at the returned point is {:e}: {}",
                        v[(0, 0)],
                        what()
                    ));
                }
            }
        }
    }
    if verified_any {
        st.optimal_verified += 1;
    }
    Ok(())
}

fn run_case(case: &Case, st: &mut Stats) -> Result<(), String> {
    let mut other = Model::new();
    let foreign = other.sym("Q", 2);
    let mut m = Model::new();
    let mut s = sdp_core::Settings::builder().threads(1).build().unwrap();
    s.max_iterations = 60;
    m.set_settings(s);
    let mut vars = Vec::new();
    for (name, spec) in &case.vars {
        let v = match spec {
            VarSpec::Sym(n) => m.sym(name, *n),
            VarSpec::Full(r, c) => m.full(name, *r, *c),
            VarSpec::Diag(n) => m.diag(name, *n),
            VarSpec::Scalar => m.scalar(name),
            VarSpec::BlockDiag(sizes) => m.block_diag(name, sizes),
            VarSpec::Structured(rows, _) => m.structured(name, rows),
        };
        if (v.nrows(), v.ncols()) != spec.shape() {
            return Err(format!(
                "variable '{name}' has size {}×{}",
                v.nrows(),
                v.ncols()
            ));
        }
        vars.push(v);
    }
    let params: Vec<Param> = case
        .params
        .iter()
        .map(|(n, v)| m.param(n, v.clone()))
        .collect();
    let mut pvals: Vec<Mat<f64>> = case.params.iter().map(|p| p.1.clone()).collect();
    if let Some(eps) = case.strict_margin {
        if let Err(e) = m.set_strict_margin(eps) {
            kind_of(&e, st)?;
        }
    }
    if let Some(r) = case.bound {
        if let Err(e) = m.set_feasibility_bound(r) {
            kind_of(&e, st)?;
        }
    }
    let mut accepted = Vec::new();
    for (k, c) in case.cons.iter().enumerate() {
        let mut con = Constraint::new(
            build(&c.lhs, &vars, &params, foreign),
            c.sense,
            build(&c.rhs, &vars, &params, foreign),
        );
        if let Some(eps) = c.margin {
            con = con.margin(eps);
        }
        match m.add(c.name.clone(), con) {
            Ok(()) => {
                st.added_ok += 1;
                accepted.push(k);
            }
            Err(e) => {
                st.added_err += 1;
                kind_of(&e, st)?;
            }
        }
    }
    if let Some((max, e)) = &case.objective {
        let e = build(e, &vars, &params, foreign);
        let r = if *max { m.maximize(e) } else { m.minimize(e) };
        if let Err(e) = r {
            kind_of(&e, st)?;
        }
    }
    let problem = match m.problem() {
        Ok(p) => {
            st.lowered_ok += 1;
            p
        }
        Err(e) => {
            st.lowered_err += 1;
            return kind_of(&e, st);
        }
    };
    // The written SDPA file must read back to the same problem.
    let again = sdp_core::sdpa::read_str(&sdp_core::sdpa::write_string(&problem))
        .map_err(|e| format!("the lowered problem does not round-trip: {e}"))?;
    if again != problem {
        return Err("the lowered problem does not round-trip through SDPA".into());
    }
    if problem.total_dim() > 40 || problem.num_vars() > 80 {
        return Ok(());
    }
    match m.solve() {
        Ok(sol) => {
            st.solved += 1;
            verify(case, &accepted, &pvals, &vars, &sol, &problem, st)?;
        }
        Err(e) => {
            kind_of(&e, st)?;
            return Ok(());
        }
    }
    if let Some((k, value)) = &case.reparam {
        match m.set_param(params[*k], value.clone()) {
            Ok(()) => {
                pvals[*k] = value.clone();
                let problem = match m.problem() {
                    Ok(p) => p,
                    Err(e) => return kind_of(&e, st),
                };
                match m.solve() {
                    Ok(sol) => {
                        st.reparam_solves += 1;
                        verify(case, &accepted, &pvals, &vars, &sol, &problem, st)?;
                    }
                    Err(e) => kind_of(&e, st)?,
                }
            }
            Err(e) => kind_of(&e, st)?,
        }
    }
    Ok(())
}

fn env_usize(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

#[test]
fn random_models_never_panic_and_never_claim_a_wrong_optimum() {
    let cases = env_usize("FUZZ_CASES", 20_000) as u32;
    let seed = env_usize("FUZZ_SEED", 0x1d5_f022);
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 2000,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &seed_bytes),
    );
    let stats = std::cell::RefCell::new(Stats::default());
    let strategy = (
        prop::collection::vec(any::<u32>(), 0..400),
        prop::collection::vec(-3.0f64..3.0, 0..24),
    );
    let started = Instant::now();
    let result = runner.run(&strategy, |(script, floats)| {
        let mut g = Gen {
            script: &script,
            pos: 0,
            floats: &floats,
            fpos: 0,
            corrupted: false,
        };
        let case = gen_case(&mut g);
        let mut st = stats.borrow_mut();
        st.cases += 1;
        let base = CURRENT.load(Ordering::Relaxed);
        PEAK.store(base, Ordering::Relaxed);
        let t0 = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| run_case(&case, &mut st)));
        let dt = t0.elapsed().as_secs_f64();
        let peak = PEAK.load(Ordering::Relaxed).saturating_sub(base);
        st.max_case_seconds = st.max_case_seconds.max(dt);
        st.max_peak_bytes = st.max_peak_bytes.max(peak);
        match outcome {
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                Err(TestCaseError::fail(format!("PANIC {msg}\ncase: {case:#?}")))
            }
            Ok(Err(msg)) => Err(TestCaseError::fail(format!("{msg}\ncase: {case:#?}"))),
            Ok(Ok(())) if peak > PEAK_LIMIT => Err(TestCaseError::fail(format!(
                "the case allocated {peak} bytes at its peak\ncase: {case:#?}"
            ))),
            Ok(Ok(())) if dt > 60.0 => Err(TestCaseError::fail(format!(
                "the case took {dt:.1} s (a hang?)\ncase: {case:#?}"
            ))),
            Ok(Ok(())) => Ok(()),
        }
    });
    let st = stats.into_inner();
    eprintln!(
        "fuzz_lowering: {} executions in {:.1} s (seed {seed:#x}): {st:#?}",
        st.cases,
        started.elapsed().as_secs_f64()
    );
    if let Err(e) = result {
        panic!("{e}");
    }
    // The generator must reach every stage (guards against a generator that only makes
    // models rejected at the first call).
    if cases >= 1000 {
        assert!(st.lowered_ok > cases as usize / 20, "{st:#?}");
        assert!(st.optimal_verified > cases as usize / 50, "{st:#?}");
        assert!(st.infeasible_certified + st.other_status > 0, "{st:#?}");
    }
}
