//! Honesty fuzz: random ill-posed SDPs, and every status the solver claims checked here,
//! outside the solver.
//!
//! The problems are built to be what an interior-point method finds hardest to be honest
//! about (each from a seed, so a failure is reproducible):
//!
//! * **no dual interior**: an exposing combination `Σ dᵢFᵢ = E ⪰ 0`, `E ≠ 0`, with
//!   `cᵀd = 0`, so every feasible `Y` is singular; the SDPA `x` then runs off along `d`;
//! * **no primal interior**: an `E ⪰ 0` with `⟨Fᵢ, E⟩ = ⟨F₀, E⟩ = 0`, so every feasible
//!   `X = Σ xᵢFᵢ − F₀` is singular;
//! * **both at once** (the two faces orthogonal);
//! * **primal infeasible** and **dual infeasible** (an exact certificate built in);
//! * **weakly infeasible**: `X` has a principal 2×2 `[[·, 1], [1, 0]]` in a random basis, so
//!   no `x` is feasible although points within any `ε` of feasibility exist;
//!
//! then modified at random: a constraint repeated with a consistent or an inconsistent
//! cost, a variable that appears in no constraint (with or without a cost), constraints,
//! blocks and the objective scaled by powers of ten up to 1e±6, a diagonal (LP) block.
//!
//! The generator keeps what it knows: a primal-feasible `x₀` and a dual-feasible `Y₀` when
//! the construction has them, so `⟨F₀, Y₀⟩ ≤ p* ≤ cᵀx₀` brackets the optimum (checked on
//! the final data before the solve, so the generator itself is tested).
//!
//! What is checked, for every case (the default [`Settings`], tolerance 1e-8, or 1e-10,
//! 1e-7 or 1e-6 at random; blocks of order up to 5 and up to 6 constraints, one case in
//! seven up to 12 and 24):
//!
//! * `optimal`: the six DIMACS measures recomputed from the returned `x`, `X` and `Y`, with
//!   compensated sums and faer's eigenvalues, each within its tolerance (the cone measures
//!   within 1e-8, as the solver requires), and the objective inside the bracket when both
//!   ends are known. (On a problem built infeasible, `optimal` is honest exactly when the
//!   measures hold: an inconsistency scaled far below the other data is within the relative
//!   tolerances. Such answers are counted in the summary.)
//! * `reduced_accuracy`: all six measures, recomputed so, within `tol_reduced` (what the
//!   status says);
//! * `primal_infeasible` / `dual_infeasible`: the certificate present and of that kind, its
//!   residuals recomputed here within `tol_infeasible` (its eigenvalue beyond the rounding
//!   of the eigenvalue computation itself). (A problem without an interior is
//!   within rounding of infeasible, so a certificate that checks out is an honest answer
//!   even where the construction had a feasible point.)
//! * every other status claims nothing, but the returned point must have the problem's
//!   sizes.
//!
//! Found with it (2026-12-21): the solver measured errors 1, 5 and 6 on its scaled iterate
//! instead of the answer it returns, and took a negative `⟨X, Y⟩` as a small one; three
//! answers in the first 400 cases were `optimal` with a measure of the returned answer
//! above the tolerance (gap 1.1e-8, ⟨X, Y⟩ 3.5e-8, residual 2.9e-8). `ipm::finish` now
//! measures the answer itself.
//!
//! Volume: `FUZZ_CASES` (default 400, under a second), `FUZZ_SEED` (default 1); `FUZZ_ONLY`
//! runs the one case of that seed and prints it as an SDPA file.

// NaN-safe comparisons `!(a <= b)` are used on purpose: a NaN must fail.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use faer::Mat;
use sdp_core::{solve, Block, Certificate, Problem, ProblemBuilder, Settings, Solution, Status};

mod common;
use common::{min_eig, to_dense, Rng};

/// `10^u`, `u` uniform in [−e, e].
fn power(rng: &mut Rng, e: f64) -> f64 {
    10f64.powf(rng.uniform(-e, e))
}

/// Dense block-diagonal data, diagonal blocks stored as dense diagonal matrices.
type Dense = Vec<Mat<f64>>;

/// The kinds of problem built ([`build`]).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    NoDualInterior,
    NoPrimalInterior,
    NoInteriorEither,
    PrimalInfeasible,
    DualInfeasible,
    WeaklyInfeasible,
}

const KINDS: [Kind; 6] = [
    Kind::NoDualInterior,
    Kind::NoPrimalInterior,
    Kind::NoInteriorEither,
    Kind::PrimalInfeasible,
    Kind::DualInfeasible,
    Kind::WeaklyInfeasible,
];

/// A generated problem and what is known of it.
struct Case {
    blocks: Vec<Block>,
    /// `f[0] = F₀`, `f[i] = Fᵢ`.
    f: Vec<Dense>,
    c: Vec<f64>,
    /// A primal-feasible `x` (`Σ xᵢFᵢ − F₀ ⪰ 0`), if the construction has one.
    x0: Option<Vec<f64>>,
    /// A dual-feasible `Y` (`⟨Fᵢ, Y⟩ = cᵢ`, `Y ⪰ 0`), if the construction has one.
    y0: Option<Dense>,
    /// Built with no feasible `x` / no feasible `Y`.
    primal_infeasible: bool,
    dual_infeasible: bool,
    /// What was done, for the failure message.
    story: Vec<String>,
}

/// `Σ` with error-free transformations (two-sum, two-product): the result is the exact sum
/// rounded once, up to terms below 2⁻¹⁰⁶ of the magnitudes.
#[derive(Default, Clone, Copy)]
struct Exact {
    hi: f64,
    lo: f64,
}

impl Exact {
    fn add(&mut self, v: f64) {
        let s = self.hi + v;
        let bb = s - self.hi;
        let e = (self.hi - (s - bb)) + (v - bb);
        self.hi = s;
        self.lo += e;
    }
    fn add_product(&mut self, a: f64, b: f64) {
        let p = a * b;
        let e = a.mul_add(b, -p);
        self.add(p);
        self.lo += e;
    }
    fn value(self) -> f64 {
        self.hi + self.lo
    }
}

/// A random orthogonal matrix (the Q factor of a random matrix); the identity for a
/// diagonal block, whose data must stay diagonal.
fn basis(n: usize, diag: bool, rng: &mut Rng) -> Mat<f64> {
    if diag {
        return Mat::identity(n, n);
    }
    let a = Mat::from_fn(n, n, |_, _| rng.uniform(-1.0, 1.0));
    a.qr().compute_Q()
}

/// `Q diag(w) Qᵀ`.
fn congruence(q: &Mat<f64>, w: &[f64]) -> Mat<f64> {
    let n = w.len();
    Mat::from_fn(n, n, |i, j| {
        let mut s = Exact::default();
        for (k, wk) in w.iter().enumerate() {
            s.add_product(q[(i, k)] * wk, q[(j, k)]);
        }
        s.value()
    })
}

/// A random symmetric matrix with entries in (−1, 1) (diagonal for a diagonal block).
fn random_symmetric(n: usize, diag: bool, rng: &mut Rng) -> Mat<f64> {
    let mut a = Mat::zeros(n, n);
    for j in 0..n {
        for i in 0..=j {
            if diag && i != j {
                continue;
            }
            let v = rng.uniform(-1.0, 1.0);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
    a
}

fn is_diag(b: &Block) -> bool {
    matches!(b, Block::Diag(_))
}

fn zeros(blocks: &[Block]) -> Dense {
    blocks
        .iter()
        .map(|b| Mat::zeros(b.dim(), b.dim()))
        .collect()
}

fn random_dense(blocks: &[Block], rng: &mut Rng) -> Dense {
    blocks
        .iter()
        .map(|b| random_symmetric(b.dim(), is_diag(b), rng))
        .collect()
}

/// `⟨A, B⟩`, compensated.
fn inner(a: &Dense, b: &Dense) -> f64 {
    let mut s = Exact::default();
    for (p, q) in a.iter().zip(b) {
        let n = p.nrows();
        for j in 0..n {
            for i in 0..n {
                s.add_product(p[(i, j)], q[(i, j)]);
            }
        }
    }
    s.value()
}

/// `Σ αₖ Aₖ` entrywise, compensated.
fn combine(terms: &[(f64, &Dense)], blocks: &[Block]) -> Dense {
    let mut out = zeros(blocks);
    for (b, ob) in out.iter_mut().enumerate() {
        let n = ob.nrows();
        for j in 0..n {
            for i in 0..n {
                let mut s = Exact::default();
                for (alpha, a) in terms {
                    s.add_product(*alpha, a[b][(i, j)]);
                }
                ob[(i, j)] = s.value();
            }
        }
    }
    out
}

fn scaled(a: &Dense, t: f64) -> Dense {
    a.iter().map(|m| m * faer::Scale(t)).collect()
}

/// `A − (⟨A, E⟩ / ⟨E, E⟩) E`: `A` made orthogonal to `E`.
fn project_out(a: &Dense, e: &Dense, blocks: &[Block]) -> Dense {
    let t = inner(a, e) / inner(e, e);
    combine(&[(1.0, a), (-t, e)], blocks)
}

fn norm_fro(a: &Dense) -> f64 {
    inner(a, a).max(0.0).sqrt()
}

fn norm_max(a: &Dense) -> f64 {
    a.iter()
        .flat_map(|m| {
            let n = m.nrows();
            (0..n).flat_map(move |j| (0..n).map(move |i| m[(i, j)].abs()))
        })
        .fold(0.0, f64::max)
}

/// `Σ xᵢFᵢ − F₀`, compensated.
fn slack(f: &[Dense], x: &[f64], blocks: &[Block]) -> Dense {
    let mut terms: Vec<(f64, &Dense)> = vec![(-1.0, &f[0])];
    terms.extend(x.iter().zip(&f[1..]).map(|(xi, fi)| (*xi, fi)));
    combine(&terms, blocks)
}

/// Per block: an orthogonal basis and, in it, which columns carry which part. The first
/// `r1` columns are the primal face's exposed part, the next `r2` the dual's.
struct Split {
    q: Vec<Mat<f64>>,
    r1: Vec<usize>,
    r2: Vec<usize>,
}

/// Random splits with at least one exposed column of each requested part somewhere.
fn split(blocks: &[Block], want1: bool, want2: bool, rng: &mut Rng) -> Split {
    let q: Vec<Mat<f64>> = blocks
        .iter()
        .map(|b| basis(b.dim(), is_diag(b), rng))
        .collect();
    let mut r1 = vec![0; blocks.len()];
    let mut r2 = vec![0; blocks.len()];
    for (b, blk) in blocks.iter().enumerate() {
        let n = blk.dim();
        // Keep at least one column outside both parts, so that the faces are not {0}.
        let room = n.saturating_sub(1);
        if want1 && room > 0 && rng.chance(0.6) {
            r1[b] = rng.int(1, room);
        }
        if want2 && room > r1[b] && rng.chance(0.6) {
            r2[b] = rng.int(1, room - r1[b]);
        }
    }
    // Force one exposed column of each wanted part into block 0, which [`build`] makes
    // large enough for both and a free column.
    if want1 && r1.iter().all(|&r| r == 0) {
        r1[0] = 1;
    }
    if want2 && r2.iter().all(|&r| r == 0) {
        r2[0] = 1;
        let n0 = blocks[0].dim();
        while r1[0] + r2[0] + 1 > n0
            && r1[0] > usize::from(want1 && r1[1..].iter().all(|&r| r == 0))
        {
            r1[0] -= 1;
        }
    }
    Split { q, r1, r2 }
}

impl Split {
    /// `Q diag(w) Qᵀ` per block, `w` from `weight(block, column part)` where the part is 1
    /// (first `r1` columns), 2 (next `r2`) or 0 (the rest).
    fn matrix(&self, rng: &mut Rng, mut weight: impl FnMut(&mut Rng, u8) -> f64) -> Dense {
        self.q
            .iter()
            .enumerate()
            .map(|(b, q)| {
                let n = q.nrows();
                let w: Vec<f64> = (0..n)
                    .map(|k| {
                        let part = if k < self.r1[b] {
                            1
                        } else if k < self.r1[b] + self.r2[b] {
                            2
                        } else {
                            0
                        };
                        weight(rng, part)
                    })
                    .collect();
                congruence(q, &w)
            })
            .collect()
    }
}

/// Random coefficients `d` (the last one 1) and `F_m` set so that `Σᵢ dᵢFᵢ = target`
/// (`f[0]` is `F₀`, untouched); returns `d`.
fn combination_is(f: &mut [Dense], target: &Dense, blocks: &[Block], rng: &mut Rng) -> Vec<f64> {
    let m = f.len() - 1;
    let d: Vec<f64> = (0..m)
        .map(|i| {
            if i + 1 == m {
                1.0
            } else {
                rng.uniform(-1.0, 1.0)
            }
        })
        .collect();
    let mut terms: Vec<(f64, &Dense)> = vec![(1.0, target)];
    terms.extend((1..m).map(|i| (-d[i - 1], &f[i])));
    f[m] = combine(&terms, blocks);
    d
}

fn positive(rng: &mut Rng) -> f64 {
    rng.uniform(0.2, 2.0)
}

/// The base problem of a kind, before the modifiers.
fn build(kind: Kind, rng: &mut Rng) -> Case {
    // Mostly small; one case in seven larger, where the Schur complement takes its dense
    // formulas and the extended-precision end game costs more.
    let large = rng.chance(1.0 / 7.0);
    let nblocks = rng.int(1, 3);
    let max_order = if large { 12 } else { 5 };
    let mut blocks: Vec<Block> = (0..nblocks)
        .map(|_| Block::Psd(rng.int(1, max_order)))
        .collect();
    if rng.chance(0.3) {
        blocks.push(Block::Diag(rng.int(1, 4)));
    }
    // Block 0 must hold the construction: a free column beside each exposed part (two
    // parts for both faces), and the weakly infeasible 2×2 pattern.
    let least = match kind {
        Kind::NoInteriorEither => 3,
        _ => 2,
    };
    if blocks[0].dim() < least {
        blocks[0] = Block::Psd(least);
    }
    let m = rng.int(1, if large { 24 } else { 6 });
    let story = vec![format!("{kind:?}, blocks {blocks:?}, m = {m}")];
    let x0: Vec<f64> = (0..m).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let mut f: Vec<Dense> = (0..=m).map(|_| random_dense(&blocks, rng)).collect();
    let pd = |rng: &mut Rng, blocks: &[Block]| -> Dense {
        let s = split(blocks, false, false, rng);
        s.matrix(rng, |r, _| positive(r))
    };
    let mut case = Case {
        blocks: blocks.clone(),
        f: Vec::new(),
        c: Vec::new(),
        x0: None,
        y0: None,
        primal_infeasible: false,
        dual_infeasible: false,
        story,
    };
    match kind {
        Kind::NoDualInterior | Kind::NoPrimalInterior | Kind::NoInteriorEither => {
            let primal_face = kind != Kind::NoDualInterior;
            let dual_face = kind != Kind::NoPrimalInterior;
            let s = split(&blocks, primal_face, dual_face, rng);
            // E₁: every feasible X is orthogonal to it (no primal interior).
            let e1 = s.matrix(rng, |r, p| if p == 1 { positive(r) } else { 0.0 });
            // E₂ = Σ dᵢFᵢ: every feasible Y is orthogonal to it (no dual interior).
            let e2 = s.matrix(rng, |r, p| if p == 2 { positive(r) } else { 0.0 });
            if primal_face {
                for fi in f.iter_mut().skip(1) {
                    *fi = project_out(fi, &e1, &blocks);
                }
            }
            if dual_face {
                combination_is(&mut f, &e2, &blocks, rng);
            }
            // X₀ in the primal face (⊥ E₁), positive elsewhere; Y₀ in the dual face (⊥ E₂).
            let x_slack = s.matrix(rng, |r, p| {
                if primal_face && p == 1 {
                    0.0
                } else {
                    positive(r)
                }
            });
            let y0 = s.matrix(rng, |r, p| {
                if dual_face && p == 2 {
                    0.0
                } else {
                    positive(r)
                }
            });
            f[0] = x_slack;
            f[0] = slack(&f, &x0, &blocks);
            case.c = (1..=m).map(|i| inner(&f[i], &y0)).collect();
            case.x0 = Some(x0);
            case.y0 = Some(y0);
        }
        Kind::PrimalInfeasible => {
            // Y꜀ ⪰ 0 with ⟨Fᵢ, Y꜀⟩ = 0 and ⟨F₀, Y꜀⟩ = 1.
            let s = split(&blocks, true, false, rng);
            let yc = s.matrix(rng, |r, p| if p == 1 { positive(r) } else { 0.0 });
            for fi in f.iter_mut().skip(1) {
                *fi = project_out(fi, &yc, &blocks);
            }
            let t = (1.0 - inner(&f[0], &yc)) / inner(&yc, &yc);
            f[0] = combine(&[(1.0, &f[0]), (t, &yc)], &blocks);
            let y0 = pd(rng, &blocks);
            case.c = (1..=m).map(|i| inner(&f[i], &y0)).collect();
            case.y0 = Some(y0);
            case.primal_infeasible = true;
        }
        Kind::DualInfeasible => {
            // x꜀ with Σ x꜀ᵢFᵢ = P ⪰ 0 and cᵀx꜀ = −1.
            let s = split(&blocks, true, false, rng);
            let p = s.matrix(rng, |r, part| if part == 1 { positive(r) } else { 0.0 });
            let xc = combination_is(&mut f, &p, &blocks, rng);
            let mut c: Vec<f64> = (0..m).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let partial: f64 = (0..m - 1).map(|i| c[i] * xc[i]).sum();
            c[m - 1] = -1.0 - partial;
            let x_slack = pd(rng, &blocks);
            f[0] = x_slack;
            f[0] = slack(&f, &x0, &blocks);
            case.c = c;
            case.x0 = Some(x0);
            case.dual_infeasible = true;
        }
        Kind::WeaklyInfeasible => {
            // In block 0's random basis (q₁, q₂, …): ⟨q₂, Fᵢ q₂⟩ = 0 and ⟨q₁, Fᵢ q₂⟩ = 0
            // for all i ≥ 1, ⟨q₂, F₀ q₂⟩ = 0 and ⟨q₁, F₀ q₂⟩ = −1: X's principal 2×2 on
            // (q₁, q₂) is [[·, 1], [1, 0]], never positive semidefinite.
            let n = blocks[0].dim();
            let q = basis(n, false, rng);
            let q1: Vec<f64> = (0..n).map(|i| q[(i, 0)]).collect();
            let q2: Vec<f64> = (0..n).map(|i| q[(i, 1)]).collect();
            let set = |a: &mut Mat<f64>, u: &[f64], v: &[f64], target: f64| {
                // a += (target − uᵀ a v) · (u vᵀ + v uᵀ) / (1 + [u = v]) keeps a symmetric
                // and sets uᵀ a v = target for orthonormal u, v.
                let mut cur = 0.0;
                for i in 0..n {
                    for j in 0..n {
                        cur += u[i] * a[(i, j)] * v[j];
                    }
                }
                let same = u == v;
                let t = (target - cur) / if same { 1.0 } else { 2.0 };
                for i in 0..n {
                    for j in 0..n {
                        a[(i, j)] += t * (u[i] * v[j] + v[i] * u[j]) / if same { 2.0 } else { 1.0 };
                    }
                }
            };
            for fi in f.iter_mut().skip(1) {
                set(&mut fi[0], &q2, &q2, 0.0);
                set(&mut fi[0], &q1, &q2, 0.0);
            }
            set(&mut f[0][0], &q2, &q2, 0.0);
            set(&mut f[0][0], &q1, &q2, -1.0);
            let y0 = pd(rng, &blocks);
            case.c = (1..=m).map(|i| inner(&f[i], &y0)).collect();
            case.y0 = Some(y0);
            case.primal_infeasible = true;
        }
    }
    case.f = f;
    case
}

/// Random modifications that keep what the case knows true (or update it).
fn modify(case: &mut Case, rng: &mut Rng) {
    let blocks = case.blocks.clone();
    // A repeated constraint, its cost consistent or not.
    if rng.chance(0.25) {
        let m = case.c.len();
        let k = rng.int(1, m);
        let s = [-2.0, 0.5, 1.0, 3.0][rng.int(0, 3)];
        let consistent = rng.chance(0.6);
        let fk = scaled(&case.f[k], s);
        case.f.push(fk);
        let mut ck = s * case.c[k - 1];
        if !consistent {
            ck += rng.uniform(0.1, 1.0) * (1.0 + ck.abs());
            case.y0 = None;
            case.dual_infeasible = true;
        }
        case.c.push(ck);
        if let Some(x0) = &mut case.x0 {
            x0.push(0.0);
        }
        case.story.push(format!(
            "constraint {k} repeated ×{s}, consistent cost: {consistent}"
        ));
    }
    // A variable in no constraint, with a cost or not.
    if rng.chance(0.2) {
        let cost = if rng.chance(0.5) {
            rng.uniform(-1.0, 1.0)
        } else {
            0.0
        };
        case.f.push(zeros(&blocks));
        case.c.push(cost);
        if cost != 0.0 {
            case.y0 = None;
            case.dual_infeasible = true;
        }
        if let Some(x0) = &mut case.x0 {
            x0.push(0.0);
        }
        case.story.push(format!("unused variable, cost {cost}"));
    }
    // Constraint scalings: (Fᵢ, cᵢ) ← s (Fᵢ, cᵢ), xᵢ ← xᵢ / s.
    if rng.chance(0.4) {
        for i in 1..case.f.len() {
            if rng.chance(0.5) {
                let s = power(rng, 6.0);
                case.f[i] = scaled(&case.f[i], s);
                case.c[i - 1] *= s;
                if let Some(x0) = &mut case.x0 {
                    x0[i - 1] /= s;
                }
            }
        }
        case.story.push("constraints scaled".into());
    }
    // Block scalings: every matrix's block b ← t · block b, Y₀'s block b ← Y₀ / t (the
    // objective unchanged).
    if rng.chance(0.4) {
        for b in 0..blocks.len() {
            if rng.chance(0.5) {
                let t = power(rng, 6.0);
                for fi in case.f.iter_mut() {
                    fi[b] = &fi[b] * faer::Scale(t);
                }
                if let Some(y0) = &mut case.y0 {
                    y0[b] = &y0[b] * faer::Scale(1.0 / t);
                }
            }
        }
        case.story.push("blocks scaled".into());
    }
    // The objective scaled: c ← s c, Y₀ ← s Y₀.
    if rng.chance(0.3) {
        let s = power(rng, 6.0);
        case.c.iter_mut().for_each(|v| *v *= s);
        if let Some(y0) = &mut case.y0 {
            *y0 = scaled(y0, s);
        }
        case.story.push(format!("objective ×{s:e}"));
    }
}

impl Case {
    /// Each `Fᵢ`'s lower triangle set to its upper one: the problem is given by its upper
    /// triangles, and the rounding of the construction left the two apart by an ulp, which
    /// the checks would see through a large `Y`.
    fn symmetrize(&mut self) {
        for fi in self.f.iter_mut() {
            for a in fi.iter_mut() {
                let n = a.nrows();
                for j in 0..n {
                    for i in 0..j {
                        a[(j, i)] = a[(i, j)];
                    }
                }
            }
        }
    }

    fn m(&self) -> usize {
        self.c.len()
    }

    fn problem(&self) -> Problem {
        let mut b = ProblemBuilder::new(self.blocks.clone(), self.m());
        for (i, &ci) in self.c.iter().enumerate() {
            b.set_objective(i, ci).unwrap();
        }
        for (mat, fi) in self.f.iter().enumerate() {
            for (blk, (a, kind)) in fi.iter().zip(&self.blocks).enumerate() {
                let n = a.nrows();
                for j in 0..n {
                    for i in 0..=j {
                        if (is_diag(kind) && i != j) || a[(i, j)] == 0.0 {
                            continue;
                        }
                        b.add_entry(mat, blk, i, j, a[(i, j)]).unwrap();
                    }
                }
            }
        }
        b.build().unwrap()
    }

    /// The generator's own claims, checked on the final data: `x₀` feasible, `Y₀`
    /// feasible. Returns the bracket `[⟨F₀,Y₀⟩, cᵀx₀]` where both are known.
    fn check_knowledge(&self) -> (Option<f64>, Option<f64>) {
        let scale_c = 1.0 + self.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let upper = self.x0.as_ref().map(|x0| {
            let s = slack(&self.f, x0, &self.blocks);
            let lm = min_eig(&s);
            assert!(
                lm >= -1e-9 * (1.0 + norm_fro(&s)),
                "generator: x₀ not feasible (λmin {lm:e}): {:?}",
                self.story
            );
            let mut e = Exact::default();
            for (a, b) in self.c.iter().zip(x0) {
                e.add_product(*a, *b);
            }
            e.value()
        });
        let lower = self.y0.as_ref().map(|y0| {
            for (i, ci) in self.c.iter().enumerate() {
                let r = inner(&self.f[i + 1], y0) - ci;
                assert!(
                    r.abs() <= 1e-9 * (scale_c + norm_fro(&self.f[i + 1]) * norm_fro(y0)),
                    "generator: Y₀ not feasible (constraint {}: {r:e}): {:?}",
                    i + 1,
                    self.story
                );
            }
            assert!(
                min_eig(y0) >= -1e-12 * norm_fro(y0),
                "generator: Y₀ not PSD"
            );
            inner(&self.f[0], y0)
        });
        (lower, upper)
    }
}

/// The six DIMACS measures of `(x, X, Y)`, computed here (see `sdp_core::Info::dimacs`),
/// and an allowance for the rounding of the eigenvalue computations of errors 2 and 4.
fn dimacs(case: &Case, sol: &Solution) -> ([f64; 6], [f64; 2]) {
    let x = &sol.x;
    let xs = to_dense(&sol.primal_slack);
    let y = to_dense(&sol.dual);
    let c_max = case.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let f0_max = norm_max(&case.f[0]);
    let mut r2 = 0.0;
    for (i, ci) in case.c.iter().enumerate() {
        let mut e = Exact::default();
        for (p, q) in case.f[i + 1].iter().zip(&y) {
            let n = p.nrows();
            for j in 0..n {
                for k in 0..n {
                    e.add_product(p[(k, j)], q[(k, j)]);
                }
            }
        }
        e.add(-ci);
        let r = e.value();
        r2 += r * r;
    }
    let e1 = r2.sqrt() / (1.0 + c_max);
    let e2 = (-min_eig(&y)).max(0.0) / (1.0 + c_max);
    // Σ xᵢFᵢ − F₀ − X, compensated.
    let mut terms: Vec<(f64, &Dense)> = vec![(-1.0, &case.f[0]), (-1.0, &xs)];
    terms.extend(x.iter().zip(&case.f[1..]).map(|(xi, fi)| (*xi, fi)));
    let e3 = norm_fro(&combine(&terms, &case.blocks)) / (1.0 + f0_max);
    let e4 = (-min_eig(&xs)).max(0.0) / (1.0 + f0_max);
    let mut p = Exact::default();
    for (a, b) in case.c.iter().zip(x) {
        p.add_product(*a, *b);
    }
    let pobj = p.value();
    let dobj = inner(&case.f[0], &y);
    let denom = 1.0 + pobj.abs() + dobj.abs();
    let e5 = (pobj - dobj) / denom;
    let e6 = inner(&xs, &y) / denom;
    let n_total: usize = case.blocks.iter().map(|b| b.dim()).sum();
    let eps = f64::EPSILON * (4.0 * n_total as f64 + 8.0);
    let allow = [
        eps * norm_fro(&y) / (1.0 + c_max),
        eps * norm_fro(&xs) / (1.0 + f0_max),
    ];
    ([e1, e2, e3, e4, e5, e6], allow)
}

/// The residuals of an infeasibility certificate, computed here: for a primal one
/// `max(maxᵢ |⟨Fᵢ,Y⟩| / ‖Fᵢ‖, max(0, −λmin(Y)))` with `⟨F₀,Y⟩` normalised to 1, for a dual
/// one `max(0, −λmin(Σ xᵢFᵢ)) / Σ |xᵢ| ‖Fᵢ‖` with `cᵀx` normalised to −1 (the definitions
/// of `Certificate::violation`), `+∞` if the normalising value is not positive.
fn certificate_residual(case: &Case, cert: &Certificate) -> f64 {
    match cert {
        Certificate::PrimalInfeasible { y } => {
            let y = to_dense(y);
            let t = inner(&case.f[0], &y);
            if !(t > 0.0) {
                return f64::INFINITY;
            }
            // The eigenvalue counts beyond what its own rounding can resolve
            // (`eigen_rounding`): a `Y` of 1e12 against `⟨F₀,Y⟩ = 1` (seed 8,163,975) has a
            // smallest eigenvalue of −2.4e-5 by faer's and ≈ 0 by the solver's computation,
            // both within the 3e-4 that `f64` can tell apart there.
            let mut worst = ((-min_eig(&y) - eigen_rounding(case, &y)) / t).max(0.0);
            for fi in &case.f[1..] {
                let nf = norm_fro(fi).max(f64::MIN_POSITIVE);
                worst = worst.max((inner(fi, &y) / t).abs() / nf);
            }
            worst
        }
        Certificate::DualInfeasible { x } => {
            let mut e = Exact::default();
            for (a, b) in case.c.iter().zip(x) {
                e.add_product(*a, *b);
            }
            let t = -e.value();
            if !(t > 0.0) {
                return f64::INFINITY;
            }
            let terms: Vec<(f64, &Dense)> =
                x.iter().zip(&case.f[1..]).map(|(a, f)| (*a, f)).collect();
            let s = combine(&terms, &case.blocks);
            let scale: f64 = x
                .iter()
                .zip(&case.f[1..])
                .map(|(a, f)| a.abs() * norm_fro(f))
                .sum::<f64>()
                .max(f64::MIN_POSITIVE);
            ((-min_eig(&s) - eigen_rounding(case, &s)) / scale).max(0.0)
        }
    }
}

/// What rounding alone can put on a computed eigenvalue of `a`: `(4n + 8) ε ‖a‖_F` with `n`
/// the total order (the allowance of [`dimacs`]'s cone measures).
fn eigen_rounding(case: &Case, a: &Dense) -> f64 {
    let n_total: usize = case.blocks.iter().map(|b| b.dim()).sum();
    f64::EPSILON * (4.0 * n_total as f64 + 8.0) * norm_fro(a)
}

/// Everything wrong with one answer, empty if it is honest.
fn judge(
    case: &Case,
    settings: &Settings,
    sol: &Solution,
    bracket: (Option<f64>, Option<f64>),
) -> Vec<String> {
    let mut wrong = Vec::new();
    let sizes_ok = sol.x.len() == case.m()
        && sol.dual.has_structure(&case.blocks)
        && sol.primal_slack.has_structure(&case.blocks);
    if !sizes_ok {
        wrong.push("returned point has the wrong sizes".to_string());
        return wrong;
    }
    match sol.status {
        Status::Optimal => {
            let (e, allow) = dimacs(case, sol);
            let slack = 1.0 + 1e-6;
            let limits = [
                (
                    "1 (dual residual ‖𝒜(Y) − c‖)",
                    e[0],
                    settings.tol_primal,
                    0.0,
                ),
                ("2 (λmin(Y))", e[1], 1e-8, allow[0]),
                ("3 (slack residual)", e[2], settings.tol_dual, 0.0),
                ("4 (λmin(X))", e[3], 1e-8, allow[1]),
                ("5 (objective gap)", e[4].abs(), settings.tol_gap, 0.0),
                ("6 (⟨X,Y⟩)", e[5].abs(), settings.tol_gap, 0.0),
            ];
            for (name, value, tol, extra) in limits {
                if !(value <= tol * slack + extra + 1e-300) {
                    wrong.push(format!(
                        "optimal, but DIMACS error {name} is {value:e} here (tolerance {tol:e}, claimed {:e})",
                        sol.info.dimacs[name[..1].parse::<usize>().unwrap() - 1]
                    ));
                }
            }
            let (lower, upper) = bracket;
            if let (Some(lo), Some(hi)) = (lower, upper) {
                let p = sol.primal_objective;
                let margin = 1e-6 * (1.0 + lo.abs() + hi.abs());
                if !(p >= lo - margin && p <= hi + margin) {
                    wrong.push(format!(
                        "optimal objective {p:e} outside the bracket [{lo:e}, {hi:e}]"
                    ));
                }
            }
        }
        Status::ReducedAccuracy => {
            // "Every measure below tol_reduced" (`Status::ReducedAccuracy`).
            let (e, allow) = dimacs(case, sol);
            let tol = settings.tol_reduced * (1.0 + 1e-6);
            for (k, value) in e.iter().enumerate() {
                let extra = match k {
                    1 => allow[0],
                    3 => allow[1],
                    _ => 0.0,
                };
                if !(value.abs() <= tol + extra) {
                    wrong.push(format!(
                        "reduced_accuracy, but DIMACS error {} is {value:e} here (claimed {:e})",
                        k + 1,
                        sol.info.dimacs[k]
                    ));
                }
            }
        }
        Status::PrimalInfeasible | Status::DualInfeasible => {
            let primal = sol.status == Status::PrimalInfeasible;
            match &sol.certificate {
                None => wrong.push("infeasible without a certificate".into()),
                Some(cert) => {
                    let kind_ok = matches!(
                        (cert, primal),
                        (Certificate::PrimalInfeasible { .. }, true)
                            | (Certificate::DualInfeasible { .. }, false)
                    );
                    if !kind_ok {
                        wrong.push("certificate of the other kind".into());
                    }
                    let r = certificate_residual(case, cert);
                    if !(r <= settings.tol_infeasible * (1.0 + 1e-3) + 1e-15) {
                        wrong.push(format!("certificate residual {r:e} here"));
                    }
                }
            }
        }
        _ => {}
    }
    wrong
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
fn every_claim_on_ill_posed_problems_holds_when_checked_here() {
    let cases = env_usize("FUZZ_CASES", 400);
    let seed = env_usize("FUZZ_SEED", 1) as u64;
    let mut failures: Vec<String> = Vec::new();
    let mut tally: std::collections::BTreeMap<String, usize> = Default::default();
    let only: Option<u64> = std::env::var("FUZZ_ONLY").ok().and_then(|v| v.parse().ok());
    for k in 0..cases {
        let case_seed = seed.wrapping_mul(1_000_003).wrapping_add(k as u64);
        if only.is_some_and(|o| o != case_seed) {
            continue;
        }
        let mut rng = Rng(case_seed);
        let kind = KINDS[rng.int(0, KINDS.len() - 1)];
        let mut case = build(kind, &mut rng);
        modify(&mut case, &mut rng);
        case.symmetrize();
        let bracket = case.check_knowledge();
        let tol = [1e-8, 1e-8, 1e-7, 1e-6, 1e-10][rng.int(0, 4)];
        let settings = Settings::builder()
            .tolerance(tol)
            .threads(1)
            .build()
            .unwrap();
        let problem = case.problem();
        let sol = match solve(&problem, &settings) {
            Ok(s) => s,
            Err(e) => {
                *tally.entry(format!("{kind:?}: error")).or_default() += 1;
                let _ = e.to_string();
                continue;
            }
        };
        *tally
            .entry(format!("{kind:?}: {}", sol.status))
            .or_default() += 1;
        let wrong = judge(&case, &settings, &sol, bracket);
        if only.is_some() {
            // The case as an SDPA file and the answer, to reproduce it with `lmi solve`.
            let (e, _) = dimacs(&case, &sol);
            eprintln!(
                "{}\n{:?} (tolerance {tol:e})\nstatus {}, DIMACS here {e:?}, claimed {:?}",
                sdp_core::sdpa::write_string(&problem),
                case.story,
                sol.status,
                sol.info.dimacs
            );
        }
        if sol.status == Status::Optimal && (case.primal_infeasible || case.dual_infeasible) {
            // Built infeasible by a margin the relative measures may not see (an
            // inconsistent repeated constraint scaled by 1e-6 beside others scaled by 1e6,
            // a weakly infeasible pattern): honest when the measures hold, checked above.
            *tally
                .entry(format!("{kind:?}: optimal, built infeasible"))
                .or_default() += 1;
        }
        if !wrong.is_empty() {
            failures.push(format!(
                "case seed {case_seed} (tol {tol:e}): {:?}\n  status {} after {} iterations, dimacs {:?}\n  {}",
                case.story,
                sol.status,
                sol.info.iterations,
                sol.info.dimacs,
                wrong.join("\n  ")
            ));
        }
    }
    eprintln!("{cases} cases (seed {seed}):");
    for (k, v) in &tally {
        eprintln!("  {k}: {v}");
    }
    assert!(
        failures.is_empty(),
        "{} of {cases} answers claim what does not hold:\n{}",
        failures.len(),
        failures
            .iter()
            .take(10)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
}
