//! Random feasible SDPs whose optimum is known in closed form, built from complementary
//! slackness, and the solver's answers checked against that optimum and against optimality
//! conditions recomputed here (independently of the solver's own measures).
//!
//! Construction, per PSD block of order n with a random orthogonal `Q` (QR of a random
//! matrix) and a random rank split r ∈ 0..=n:
//! `X* = Q diag(λ₁..λᵣ, 0..0) Qᵀ`, `Y* = Q diag(0..0, ωᵣ₊₁..ωₙ) Qᵀ`, λ, ω > 0, so that
//! `X* Y* = 0` with strict complementarity (`rank X* + rank Y* = n`). Diagonal blocks split
//! their entries the same way. Then with random `Fᵢ` and `x*`,
//! `F₀ = Σ x*ᵢ Fᵢ − X*` and `cᵢ = ⟨Fᵢ, Y*⟩` make `x*` primal feasible, `Y*` dual feasible
//! and the gap `cᵀx* − ⟨F₀, Y*⟩ = ⟨X*, Y*⟩ = 0`: both are optimal.
//!
//! Well-posedness (Slater on both sides, needed by an interior-point method): one of the
//! `Fᵢ` (at a random position) is positive definite, so the primal has an interior; and
//! `m` is at most the number of linear conditions a combination `Σ dᵢFᵢ` must satisfy to
//! vanish outside `range(X*)`, so generically no nonzero PSD combination is supported on
//! `range(X*)` and the dual has an interior too (theorem of the alternative).

// NaN-safe comparisons `!(a <= b)` are used on purpose: a NaN must fail the assertion.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use faer::{Mat, Side};
use proptest::prelude::*;
use sdp_core::{
    solve, solve_from, Block, BlockMatrix, BlockValue, Problem, ProblemBuilder, Settings, Solution,
    Status,
};

mod common;
use common::Rng;

/// A random orthogonal matrix: the Q factor of a random Gaussian-like matrix.
fn random_orthogonal(n: usize, rng: &mut Rng) -> Mat<f64> {
    let a = Mat::from_fn(n, n, |_, _| rng.uniform(-1.0, 1.0));
    a.qr().compute_Q()
}

/// `Q diag(d) Qᵀ`.
fn congruence(q: &Mat<f64>, d: &[f64]) -> Mat<f64> {
    let n = d.len();
    Mat::from_fn(n, n, |i, j| {
        (0..n).map(|k| q[(i, k)] * d[k] * q[(j, k)]).sum()
    })
}

fn random_symmetric(n: usize, rng: &mut Rng) -> Mat<f64> {
    let mut a = Mat::zeros(n, n);
    for j in 0..n {
        for i in 0..=j {
            let v = rng.uniform(-1.0, 1.0);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
    a
}

/// Dense block-diagonal data (Diag blocks stored as dense diagonal matrices).
type Dense = Vec<Mat<f64>>;

/// A problem with its known optimal pair.
struct Known {
    blocks: Vec<Block>,
    /// `f[0] = F₀`, `f[i] = Fᵢ`.
    f: Vec<Dense>,
    c: Vec<f64>,
    x_star: Vec<f64>,
    x_slack: Dense,
    y_star: Dense,
}

fn inner(a: &Dense, b: &Dense) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            let n = p.nrows();
            let mut s = 0.0;
            for j in 0..n {
                for i in 0..n {
                    s += p[(i, j)] * q[(i, j)];
                }
            }
            s
        })
        .sum()
}

fn norm_fro(a: &Dense) -> f64 {
    inner(a, a).sqrt()
}

fn norm_max(a: &Dense) -> f64 {
    a.iter()
        .flat_map(|m| {
            let n = m.nrows();
            (0..n).flat_map(move |j| (0..n).map(move |i| m[(i, j)].abs()))
        })
        .fold(0.0, f64::max)
}

fn min_eig(a: &Dense) -> f64 {
    a.iter()
        .map(|m| {
            m.self_adjoint_eigenvalues(Side::Lower)
                .map(|ev| ev[0])
                .unwrap_or(f64::NAN)
        })
        .fold(
            f64::INFINITY,
            |acc, v| if v.is_nan() { v } else { acc.min(v) },
        )
}

/// Generates the problem for a block structure (PSD orders, optional diagonal order).
fn generate(psd: &[usize], diag: Option<usize>, rng: &mut Rng) -> Known {
    let mut blocks: Vec<Block> = psd.iter().map(|&n| Block::Psd(n)).collect();
    if let Some(n) = diag {
        blocks.push(Block::Diag(n));
    }
    // Rank splits: at least one block must have a nonzero Y* (otherwise c = 0).
    let mut ranks: Vec<usize> = blocks.iter().map(|b| rng.int(0, b.dim())).collect();
    if ranks.iter().zip(&blocks).all(|(r, b)| *r == b.dim()) {
        let k = rng.int(0, blocks.len() - 1);
        ranks[k] = rng.int(0, blocks[k].dim() - 1);
    }
    let mut x_slack = Vec::new();
    let mut y_star = Vec::new();
    for (b, &r) in blocks.iter().zip(&ranks) {
        let n = b.dim();
        let lam: Vec<f64> = (0..n)
            .map(|k| if k < r { rng.uniform(0.2, 5.0) } else { 0.0 })
            .collect();
        let om: Vec<f64> = (0..n)
            .map(|k| if k < r { 0.0 } else { rng.uniform(0.2, 5.0) })
            .collect();
        match b {
            Block::Psd(_) => {
                let q = random_orthogonal(n, rng);
                x_slack.push(congruence(&q, &lam));
                y_star.push(congruence(&q, &om));
            }
            Block::Diag(_) => {
                // A random permutation of the split (so the zeros are not always last).
                let mut perm: Vec<usize> = (0..n).collect();
                for i in (1..n).rev() {
                    perm.swap(i, rng.int(0, i));
                }
                x_slack.push(Mat::from_fn(
                    n,
                    n,
                    |i, j| {
                        if i == j {
                            lam[perm[i]]
                        } else {
                            0.0
                        }
                    },
                ));
                y_star.push(Mat::from_fn(
                    n,
                    n,
                    |i, j| {
                        if i == j {
                            om[perm[i]]
                        } else {
                            0.0
                        }
                    },
                ));
            }
        }
    }
    // Number of linear conditions for Σ dᵢFᵢ to vanish outside range(X*).
    let conds: usize = blocks
        .iter()
        .zip(&ranks)
        .map(|(b, &r)| {
            let k = b.dim() - r;
            match b {
                Block::Psd(_) => k * (k + 1) / 2 + k * r,
                Block::Diag(_) => k,
            }
        })
        .sum();
    let m = rng.int(1, conds.clamp(1, 10));
    let pd_index = rng.int(1, m);
    let mut f: Vec<Dense> = vec![Vec::new(); m + 1];
    for (i, fi) in f.iter_mut().enumerate().skip(1) {
        for b in &blocks {
            let n = b.dim();
            let mat = if i == pd_index {
                let q = random_orthogonal(n, rng);
                let d: Vec<f64> = (0..n).map(|_| rng.uniform(0.5, 2.0)).collect();
                match b {
                    Block::Psd(_) => congruence(&q, &d),
                    Block::Diag(_) => Mat::from_fn(n, n, |i, j| if i == j { d[i] } else { 0.0 }),
                }
            } else {
                match b {
                    Block::Psd(_) => random_symmetric(n, rng),
                    Block::Diag(_) => {
                        Mat::from_fn(
                            n,
                            n,
                            |i, j| {
                                if i == j {
                                    rng.uniform(-1.0, 1.0)
                                } else {
                                    0.0
                                }
                            },
                        )
                    }
                }
            };
            fi.push(mat);
        }
    }
    let x_star: Vec<f64> = (0..m).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let mut f0: Dense = x_slack.iter().map(|x| -x).collect();
    for (i, xi) in x_star.iter().enumerate() {
        for (a, b) in f0.iter_mut().zip(&f[i + 1]) {
            *a += b * faer::Scale(*xi);
        }
    }
    f[0] = f0;
    let c: Vec<f64> = (1..=m).map(|i| inner(&f[i], &y_star)).collect();
    Known {
        blocks,
        f,
        c,
        x_star,
        x_slack,
        y_star,
    }
}

impl Known {
    fn objective(&self) -> f64 {
        self.c.iter().zip(&self.x_star).map(|(a, b)| a * b).sum()
    }

    fn problem(&self) -> Problem {
        let m = self.c.len();
        let mut b = ProblemBuilder::new(self.blocks.clone(), m);
        for (i, &ci) in self.c.iter().enumerate() {
            b.set_objective(i, ci).unwrap();
        }
        for (mat, fi) in self.f.iter().enumerate() {
            for (blk, (a, kind)) in fi.iter().zip(&self.blocks).enumerate() {
                let n = a.nrows();
                for j in 0..n {
                    for i in 0..=j {
                        if kind.is_diag() && i != j {
                            continue;
                        }
                        b.add_entry(mat, blk, i, j, a[(i, j)]).unwrap();
                    }
                }
            }
        }
        b.build().unwrap()
    }

    /// The congruence `D F D` per block (D diagonal) and the variable scaling
    /// `Fᵢ ← sᵢ Fᵢ`, `cᵢ ← sᵢ cᵢ`, `x*ᵢ ← x*ᵢ / sᵢ`, `Y* ← D⁻¹ Y* D⁻¹`, `X* ← D X* D`:
    /// the optimal objective is unchanged.
    fn rescaled(&self, d: &[Vec<f64>], s: &[f64]) -> Known {
        let cong = |a: &Dense, inv: bool| -> Dense {
            a.iter()
                .zip(d)
                .map(|(m, dd)| {
                    let n = m.nrows();
                    Mat::from_fn(n, n, |i, j| {
                        if inv {
                            m[(i, j)] / (dd[i] * dd[j])
                        } else {
                            m[(i, j)] * dd[i] * dd[j]
                        }
                    })
                })
                .collect()
        };
        let mut f: Vec<Dense> = self.f.iter().map(|fi| cong(fi, false)).collect();
        for (i, si) in s.iter().enumerate() {
            for m in &mut f[i + 1] {
                *m *= faer::Scale(*si);
            }
        }
        Known {
            blocks: self.blocks.clone(),
            f,
            c: self.c.iter().zip(s).map(|(c, s)| c * s).collect(),
            x_star: self.x_star.iter().zip(s).map(|(x, s)| x / s).collect(),
            x_slack: cong(&self.x_slack, false),
            y_star: cong(&self.y_star, true),
        }
    }
}

fn to_dense(m: &BlockMatrix) -> Dense {
    m.blocks
        .iter()
        .map(|b| match b {
            BlockValue::Dense(a) => a.clone(),
            BlockValue::Diag(d) => {
                let n = d.len();
                Mat::from_fn(n, n, |i, j| if i == j { d[i] } else { 0.0 })
            }
        })
        .collect()
}

/// Solves `k` with default settings and checks the answer; returns a description of the
/// first failed check.
fn check(k: &Known, what: &str) -> Result<(), String> {
    let sol = solve(&k.problem(), &Settings::default())
        .map_err(|e| format!("{what}: solve error {e}"))?;
    check_solution(k, &sol, what)
}

/// Checks `sol` against the known optimum of `k` and against optimality conditions
/// recomputed here; returns a description of the first failed check.
fn check_solution(k: &Known, sol: &Solution, what: &str) -> Result<(), String> {
    let m = k.c.len();
    let opt = k.objective();
    // The construction itself: cᵀx* = ⟨F₀, Y*⟩ and X* = Σ x*ᵢFᵢ − F₀, X*Y* = 0.
    let dobj_star = inner(&k.f[0], &k.y_star);
    let data_scale = 1.0 + opt.abs() + norm_fro(&k.x_slack) * norm_fro(&k.y_star);
    if !((opt - dobj_star).abs() <= 1e-12 * data_scale) {
        return Err(format!(
            "{what}: construction: cᵀx* = {opt:e} but ⟨F₀,Y*⟩ = {dobj_star:e}"
        ));
    }
    let ctx = format!(
        "{what}: m = {m}, blocks {:?}, status {:?}, iterations {}, pobj {:e}, dobj {:e}, \
         known optimum {opt:e}, dimacs {:?}",
        k.blocks,
        sol.status,
        sol.info.iterations,
        sol.primal_objective,
        sol.dual_objective,
        sol.info.dimacs
    );
    if std::env::var_os("KNOWN_OPTIMUM_DEBUG").is_some() {
        eprintln!("{ctx}");
    }
    if sol.status != Status::Optimal {
        return Err(format!("not optimal: {ctx}"));
    }
    let tol_obj = 1e-7 * (1.0 + opt.abs());
    if !((sol.primal_objective - opt).abs() <= tol_obj) {
        return Err(format!(
            "primal objective off by {:e} (> {tol_obj:e}): {ctx}",
            sol.primal_objective - opt
        ));
    }
    if !((sol.dual_objective - opt).abs() <= tol_obj) {
        return Err(format!(
            "dual objective off by {:e} (> {tol_obj:e}): {ctx}",
            sol.dual_objective - opt
        ));
    }
    // Recompute everything from sol.x and sol.dual.
    let pobj: f64 = k.c.iter().zip(&sol.x).map(|(a, b)| a * b).sum();
    if !((pobj - sol.primal_objective).abs() <= 1e-12 * (1.0 + pobj.abs())) {
        return Err(format!(
            "reported cᵀx differs from recomputed {pobj:e}: {ctx}"
        ));
    }
    let mut x: Dense = k.f[0].iter().map(|a| -a).collect();
    for (i, xi) in sol.x.iter().enumerate() {
        for (a, b) in x.iter_mut().zip(&k.f[i + 1]) {
            *a += b * faer::Scale(*xi);
        }
    }
    let scale_x = 1.0 + norm_max(&k.f[0]);
    let lx = min_eig(&x);
    if !(lx >= -1e-7 * scale_x) {
        return Err(format!(
            "λmin(Σxᵢ Fᵢ − F₀) = {lx:e} < −1e-7·{scale_x:e}: {ctx}"
        ));
    }
    let y = to_dense(&sol.dual);
    let scale_y = 1.0 + k.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for i in 1..=m {
        let r = inner(&k.f[i], &y) - k.c[i - 1];
        if !(r.abs() <= 1e-7 * scale_y) {
            return Err(format!(
                "⟨F{i},Y⟩ − c{i} = {r:e} (> 1e-7·{scale_y:e}): {ctx}"
            ));
        }
    }
    let ly = min_eig(&y);
    if !(ly >= -1e-7 * scale_y) {
        return Err(format!("λmin(Y) = {ly:e} < −1e-7·{scale_y:e}: {ctx}"));
    }
    let dobj = inner(&k.f[0], &y);
    if !((dobj - sol.dual_objective).abs() <= 1e-9 * (1.0 + dobj.abs())) {
        return Err(format!(
            "reported ⟨F₀,Y⟩ differs from recomputed {dobj:e}: {ctx}"
        ));
    }
    let xy = inner(&x, &y);
    let scale_gap = 1.0 + pobj.abs() + dobj.abs();
    if !(xy.abs() <= 1e-7 * scale_gap) {
        return Err(format!("⟨X,Y⟩ = {xy:e} (> 1e-7·{scale_gap:e}): {ctx}"));
    }
    Ok(())
}

fn structure() -> impl Strategy<Value = (Vec<usize>, Option<usize>, u64)> {
    (
        prop::collection::vec(2usize..=8, 1..=3),
        prop::option::of(1usize..=5),
        any::<u64>(),
    )
        .prop_map(|(psd, diag, seed)| {
            // 1–3 blocks in all: the diagonal block takes the place of a third PSD block.
            let psd = if diag.is_some() && psd.len() == 3 {
                psd[..2].to_vec()
            } else {
                psd
            };
            (psd, diag, seed)
        })
}

proptest! {
    // A fixed seed keeps CI reproducible; the cases are still random draws.
    #![proptest_config(ProptestConfig {
        cases: 1024,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x05ee_d1a7),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_sdp_with_known_optimum((psd, diag, seed) in structure()) {
        let mut rng = Rng(seed);
        let k = generate(&psd, diag, &mut rng);
        if let Err(msg) = check(&k, &format!("seed {seed}")) {
            prop_assert!(false, "{}", msg);
        }
    }
}

/// Random `10^k`, k ∈ [−6, 6] integer.
fn power(rng: &mut Rng) -> f64 {
    10f64.powi(rng.int(0, 12) as i32 - 6)
}

/// Badly scaled data: a diagonal congruence `D Fᵢ D` of every block with `D` entries
/// `10^k`, k ∈ [−6, 6], and every `Fᵢ` multiplied by its own `10^{kᵢ}`. The optimal
/// objective is unchanged; the solver must still find it to 1e-7 relative.
#[test]
fn badly_scaled_known_optimum() {
    let mut failures = Vec::new();
    let structures: [(&[usize], Option<usize>); 6] = [
        (&[3], None),
        (&[4], Some(3)),
        (&[2, 5], None),
        (&[6], Some(2)),
        (&[3, 3], Some(4)),
        (&[8], None),
    ];
    for (case, (psd, diag)) in structures.iter().enumerate() {
        let mut rng = Rng(0xBAD5_CA1E + case as u64);
        let k = generate(psd, *diag, &mut rng);
        // The unscaled problem must pass first (otherwise the scaled one tells nothing).
        check(&k, &format!("case {case} unscaled")).unwrap();
        let d: Vec<Vec<f64>> = k
            .blocks
            .iter()
            .map(|b| (0..b.dim()).map(|_| power(&mut rng)).collect())
            .collect();
        let s: Vec<f64> = (0..k.c.len()).map(|_| power(&mut rng)).collect();
        let ks = k.rescaled(&d, &s);
        assert!(
            (ks.objective() - k.objective()).abs() <= 1e-12 * (1.0 + k.objective().abs()),
            "rescaling changed the known objective"
        );
        if let Err(msg) = check(&ks, &format!("case {case} scaled D = {d:?}, s = {s:?}")) {
            failures.push(msg);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

impl Known {
    /// A nearby problem of the same structure with its own known optimum: `x*` moved by up
    /// to `eps` in each entry, `X*` and `Y*` scaled by `1 ± eps` (so complementarity still
    /// holds), `F₀` and `c` rebuilt from them.
    fn perturbed(&self, eps: f64, rng: &mut Rng) -> Known {
        let x_star: Vec<f64> = self
            .x_star
            .iter()
            .map(|x| x + rng.uniform(-eps, eps))
            .collect();
        let sx = 1.0 + rng.uniform(-eps, eps);
        let sy = 1.0 + rng.uniform(-eps, eps);
        let x_slack: Dense = self.x_slack.iter().map(|a| a * faer::Scale(sx)).collect();
        let y_star: Dense = self.y_star.iter().map(|a| a * faer::Scale(sy)).collect();
        let mut f = self.f.clone();
        let mut f0: Dense = x_slack.iter().map(|x| -x).collect();
        for (i, xi) in x_star.iter().enumerate() {
            for (a, b) in f0.iter_mut().zip(&f[i + 1]) {
                *a += b * faer::Scale(*xi);
            }
        }
        f[0] = f0;
        let c = (1..f.len()).map(|i| inner(&f[i], &y_star)).collect();
        Known {
            blocks: self.blocks.clone(),
            f,
            c,
            x_star,
            x_slack,
            y_star,
        }
    }
}

/// Warm starts over random problems with known optima: solve one, then a nearby problem
/// (data moved by 1 %) from the first solve's kept iterate. Every warm-started answer must
/// pass the same checks as a cold one; the warm start must be taken (not fall back) in at
/// least 90 % of the cases and save iterations on average.
#[test]
fn warm_start_on_nearby_problems() {
    let settings = Settings::builder().keep_warm_start(true).build().unwrap();
    let (mut cases, mut warm_used, mut warm_iterations, mut cold_iterations) = (0, 0, 0, 0);
    let mut failures = Vec::new();
    for seed in 0..200u64 {
        let mut rng = Rng(0x3A53_7A27 + seed);
        let psd: Vec<usize> = (0..rng.int(1, 3)).map(|_| rng.int(2, 8)).collect();
        let diag = (rng.unit() < 0.5).then(|| rng.int(1, 5));
        let k = generate(&psd, diag, &mut rng);
        let first = solve(&k.problem(), &settings).unwrap();
        if first.status != Status::Optimal {
            continue; // the cold suite above holds this case to account
        }
        let start = first.warm_start.expect("an optimal solve keeps an iterate");
        let k2 = k.perturbed(1e-2, &mut rng);
        let what = format!("seed {seed}, perturbed");
        let warm = solve_from(&k2.problem(), &settings, &start).unwrap();
        let cold = solve(&k2.problem(), &Settings::default()).unwrap();
        cases += 1;
        if let Err(msg) = check_solution(&k2, &warm, &what) {
            failures.push(msg);
        }
        if warm.info.warm_started {
            warm_used += 1;
            warm_iterations += warm.info.iterations;
            cold_iterations += cold.info.iterations;
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(cases >= 190, "only {cases} first solves were optimal");
    assert!(
        warm_used * 10 >= cases * 9,
        "the warm start was taken in {warm_used} of {cases} cases"
    );
    assert!(
        warm_iterations * 10 < cold_iterations * 7,
        "warm starts took {warm_iterations} iterations, cold starts {cold_iterations}"
    );
    eprintln!(
        "warm starts: {warm_used} of {cases} taken, {warm_iterations} iterations against {cold_iterations} cold"
    );
}

/// A warm start of the wrong shape is an error naming what does not fit; one that is not
/// an interior point (or is far off) still gives the right answer, from a cold start.
#[test]
fn warm_start_errors_and_fallbacks() {
    let mut rng = Rng(0x0BAD_57A2);
    let k = generate(&[3, 4], Some(2), &mut rng);
    let p = k.problem();
    let settings = Settings::builder().keep_warm_start(true).build().unwrap();
    let first = solve(&p, &settings).unwrap();
    assert_eq!(first.status, Status::Optimal);
    let start = first.warm_start.clone().expect("kept");
    // Without the setting nothing is kept.
    assert!(solve(&p, &Settings::default())
        .unwrap()
        .warm_start
        .is_none());

    let mut short = start.clone();
    short.x.pop();
    let e = solve_from(&p, &settings, &short).unwrap_err().to_string();
    assert!(e.contains("entries") && e.contains("variables"), "{e}");

    let mut wrong_block = start.clone();
    wrong_block.dual.blocks[1] = BlockValue::Dense(Mat::identity(3, 3));
    let e = solve_from(&p, &settings, &wrong_block)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("Y block 2") && e.contains("4×4") && e.contains("3×3"),
        "{e}"
    );

    let mut nan = start.clone();
    if let BlockValue::Diag(d) = &mut nan.primal_slack.blocks[2] {
        d[0] = f64::NAN;
    }
    let e = solve_from(&p, &settings, &nan).unwrap_err().to_string();
    assert!(e.contains("X block 3") && e.contains("non-finite"), "{e}");

    // A dense block that is not symmetric is refused, naming the entry; a rounding-sized
    // asymmetry is averaged away and the warm start still taken.
    let mut skew = start.clone();
    if let BlockValue::Dense(g) = &mut skew.dual.blocks[0] {
        g[(2, 0)] += 1e-3 * (1.0 + g[(2, 0)].abs());
    }
    let e = solve_from(&p, &settings, &skew).unwrap_err().to_string();
    assert!(
        e.contains("Y block 1 (3×3)") && e.contains("entry (3, 1)") && e.contains("not symmetric"),
        "{e}"
    );
    let mut rounding = start.clone();
    if let BlockValue::Dense(g) = &mut rounding.primal_slack.blocks[1] {
        g[(3, 1)] *= 1.0 + 1e-13;
    }
    let sol = solve_from(&p, &settings, &rounding).unwrap();
    assert!(sol.info.warm_started);
    check_solution(&k, &sol, "warm start with a rounding-sized asymmetry").unwrap();

    // Not interior: X = −I everywhere. The solve starts cold and is still right.
    let mut outside = start.clone();
    for b in &mut outside.primal_slack.blocks {
        match b {
            BlockValue::Dense(g) => *g = -Mat::<f64>::identity(g.nrows(), g.ncols()),
            BlockValue::Diag(d) => d.iter_mut().for_each(|v| *v = -1.0),
        }
    }
    let sol = solve_from(&p, &settings, &outside).unwrap();
    assert!(!sol.info.warm_started);
    check_solution(&k, &sol, "non-interior warm start").unwrap();

    // Interior but far from anything useful (x huge): either the warm run or the cold
    // fall-back must give the right answer.
    let mut far = start;
    far.x.iter_mut().for_each(|v| *v = 1e6);
    let sol = solve_from(&p, &settings, &far).unwrap();
    check_solution(&k, &sol, "far warm start").unwrap();
}
