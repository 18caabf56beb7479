//! The interior-point method: infeasible-start primal-dual path following with the HKM
//! direction and Mehrotra's predictor-corrector, on the standard form of
//! [`crate::stdform`].

use crate::clock::{drop_later, Clock};
use crate::error::SolveError;
use crate::problem::{Block, Problem};
use crate::refine;
use crate::scaling::Scaling;
use crate::schur;
use crate::settings::{Settings, Verbosity};
use crate::solution::{
    BlockMatrix, BlockValue, Certificate, Info, PhaseTimes, Solution, Status, WarmStart,
};
use crate::stdform::{Prepared, StdForm};
use crate::work::{
    axpy_in_place, axpy_into, copy_blocks, max_step, op_a_into, op_at_into, scale_sub_into,
    sub_into, sym_in_place, triple_blocks, triple_pattern_blocks, x_dz_w_blocks, zeros_like,
    Factor, OrderScratch, PatternOf, SchurFactor, SolveBufs, StepUse, Workspace,
};
use crate::SetupCache;
use faer::{Mat, Side};
use std::time::Instant;

type Blocks = Vec<BlockValue>;

fn add_sparse(target: &mut BlockValue, upper: &[(usize, usize, f64)], alpha: f64) {
    match target {
        BlockValue::Dense(g) => {
            for &(a, b, v) in upper {
                g[(a, b)] += alpha * v;
                if a != b {
                    g[(b, a)] += alpha * v;
                }
            }
        }
        BlockValue::Diag(d) => {
            for &(a, _, v) in upper {
                d[a] += alpha * v;
            }
        }
    }
}

fn zeros(sf: &StdForm) -> Blocks {
    BlockMatrix::zeros(&sf.blocks.iter().map(|b| b.block).collect::<Vec<_>>()).blocks
}

/// `sᵢ I` in every block `i`, or `None` as soon as `clock` has passed (read once per
/// block).
fn identity_until(sf: &StdForm, scale: &[f64], clock: &mut Clock) -> Option<Blocks> {
    let mut out = Vec::with_capacity(sf.blocks.len());
    for (b, &s) in sf.blocks.iter().zip(scale) {
        if clock.passed() {
            return None;
        }
        out.push(match b.block {
            Block::Psd(n) => {
                BlockValue::Dense(Mat::from_fn(n, n, |i, j| if i == j { s } else { 0.0 }))
            }
            Block::Diag(n) => BlockValue::Diag(vec![s; n]),
        });
    }
    Some(out)
}

/// `C` (the standard form's `c` lists) as blocks, or `None` as soon as `clock` has passed
/// (read once per block).
fn c_blocks_until(sf: &StdForm, clock: &mut Clock) -> Option<Blocks> {
    let mut out = Vec::with_capacity(sf.blocks.len());
    for bd in &sf.blocks {
        if clock.passed() {
            return None;
        }
        let mut b = match bd.block {
            Block::Psd(n) => BlockValue::Dense(Mat::zeros(n, n)),
            Block::Diag(n) => BlockValue::Diag(vec![0.0; n]),
        };
        add_sparse(&mut b, &bd.c, 1.0);
        out.push(b);
    }
    Some(out)
}

fn inner(a: &[BlockValue], b: &[BlockValue]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(u, v)| match (u, v) {
            (BlockValue::Dense(p), BlockValue::Dense(q)) => {
                let mut s = 0.0;
                for j in 0..p.ncols() {
                    for (x, y) in p.col_as_slice(j).iter().zip(q.col_as_slice(j)) {
                        s += x * y;
                    }
                }
                s
            }
            (BlockValue::Diag(p), BlockValue::Diag(q)) => p.iter().zip(q).map(|(x, y)| x * y).sum(),
            _ => unreachable!("same structure"),
        })
        .sum()
}

/// `⟨X + α ΔX, Z + β ΔZ⟩` without forming either sum: each entry of the two points rounded
/// as [`axpy_into`] rounds it, the products summed in [`inner`]'s order, so the same bits.
fn inner_of_steps(
    x: &[BlockValue],
    alpha: f64,
    dx: &[BlockValue],
    z: &[BlockValue],
    beta: f64,
    dz: &[BlockValue],
) -> f64 {
    x.iter()
        .zip(dx)
        .zip(z.iter().zip(dz))
        .map(|((x, dx), (z, dz))| match (x, dx, z, dz) {
            (
                BlockValue::Dense(p),
                BlockValue::Dense(dp),
                BlockValue::Dense(q),
                BlockValue::Dense(dq),
            ) => {
                let mut s = 0.0;
                for j in 0..p.ncols() {
                    let cols = (
                        p.col_as_slice(j),
                        dp.col_as_slice(j),
                        q.col_as_slice(j),
                        dq.col_as_slice(j),
                    );
                    for (((a, da), b), db) in cols.0.iter().zip(cols.1).zip(cols.2).zip(cols.3) {
                        let (mut u, mut v) = (*a, *b);
                        u += alpha * da;
                        v += beta * db;
                        s += u * v;
                    }
                }
                s
            }
            (
                BlockValue::Diag(p),
                BlockValue::Diag(dp),
                BlockValue::Diag(q),
                BlockValue::Diag(dq),
            ) => p
                .iter()
                .zip(dp)
                .zip(q.iter().zip(dq))
                .map(|((a, da), (b, db))| {
                    let (mut u, mut v) = (*a, *b);
                    u += alpha * da;
                    v += beta * db;
                    u * v
                })
                .sum(),
            _ => unreachable!("same structure"),
        })
        .sum()
}

/// Euclidean norm of a vector.
fn norm2(v: &[f64]) -> f64 {
    dot(v, v).sqrt()
}

/// Dot product of two vectors.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

fn norm(a: &[BlockValue]) -> f64 {
    inner(a, a).sqrt()
}

/// `a + alpha·b`.
fn axpy(a: &[BlockValue], alpha: f64, b: &[BlockValue]) -> Blocks {
    a.iter()
        .zip(b)
        .map(|(u, v)| match (u, v) {
            (BlockValue::Dense(p), BlockValue::Dense(q)) => {
                BlockValue::Dense(Mat::from_fn(p.nrows(), p.ncols(), |i, j| {
                    p[(i, j)] + alpha * q[(i, j)]
                }))
            }
            (BlockValue::Diag(p), BlockValue::Diag(q)) => {
                BlockValue::Diag(p.iter().zip(q).map(|(x, y)| x + alpha * y).collect())
            }
            _ => unreachable!("same structure"),
        })
        .collect()
}

fn scale_blocks(a: &[BlockValue], s: f64) -> Blocks {
    axpy(&zeros_like(a), s, a)
}

/// Residuals and measures of one iterate, scaled and in the user's units.
struct Measures {
    pobj: f64,
    dobj: f64,
    rp: Vec<f64>,
    rd: Blocks,
    mu: f64,
    gap_s: f64,
    /// DIMACS 1, 3, 5, 6 in user units (2 and 4 are zero for interior iterates).
    dimacs: [f64; 6],
    user_pobj: f64,
    user_dobj: f64,
    /// Scratch: `𝒜(X)` and `𝒜*(y)`.
    ax: Vec<f64>,
    aty: Blocks,
}

impl Measures {
    /// Zero measures with buffers shaped for `ctx`'s problem.
    fn new(ctx: &Context<'_>) -> Self {
        Measures {
            pobj: 0.0,
            dobj: 0.0,
            rp: vec![0.0; ctx.sf.m],
            rd: zeros(ctx.sf),
            mu: 0.0,
            gap_s: 0.0,
            dimacs: [0.0; 6],
            user_pobj: 0.0,
            user_dobj: 0.0,
            ax: vec![0.0; ctx.sf.m],
            aty: zeros(ctx.sf),
        }
    }
}

struct Context<'a> {
    problem: &'a Problem,
    /// The standard form, built for this solve or kept by a [`SetupCache`].
    sf: &'a StdForm,
    /// The standard form restricted to linearly independent constraints (the Newton
    /// systems are solved on it; everything is measured on `sf`), `None` when they all are
    /// (then it is `sf` itself, see [`Context::red`]: a copy cost 2 % of a Theorem 1
    /// re-solve, with its drop).
    red: Option<StdForm>,
    /// `keep[k]` is the constraint of `sf` that is constraint `k` of `red`.
    keep: Vec<usize>,
    sc: Scaling,
    c_blocks: Blocks,
    norm_b: f64,
    user_c_inf: f64,
    user_f0_max: f64,
    n: f64,
    /// The settings' gap, primal- and dual-infeasibility and reduced-accuracy tolerances
    /// (for `finish`'s final checks).
    tol_gap: f64,
    tol_primal: f64,
    tol_dual: f64,
    tol_reduced: f64,
}

impl Context<'_> {
    /// The standard form the Newton systems are solved on.
    fn red(&self) -> &StdForm {
        self.red.as_ref().unwrap_or(self.sf)
    }

    fn measures(&self, x: &[BlockValue], y: &[f64], z: &[BlockValue]) -> Measures {
        let mut out = Measures::new(self);
        self.measures_into(x, y, z, &mut out);
        out
    }

    /// `‖R_p‖` in the user's units (the numerator of DIMACS error 1), for `rp` over the
    /// constraints `index` (all of them, or the independent ones, `keep`).
    fn user_residual(&self, rp: &[f64], index: impl Iterator<Item = usize>) -> f64 {
        rp.iter()
            .zip(index)
            .map(|(r, i)| (self.sc.gamma / self.sc.s[i] * r).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// [`Context::measures`] into `out`'s buffers (the iterations allocate nothing).
    fn measures_into(&self, x: &[BlockValue], y: &[f64], z: &[BlockValue], out: &mut Measures) {
        let sf = self.sf;
        op_a_into(sf, x, &mut out.ax);
        for ((r, b), a) in out.rp.iter_mut().zip(&sf.b).zip(&out.ax) {
            *r = b - a;
        }
        op_at_into(sf, y, &mut out.aty);
        // R_d = C − Z − 𝒜*(y), in one pass (1·C is C itself).
        scale_sub_into(&mut out.rd, 1.0, &self.c_blocks, z, Some(&out.aty));
        let (rp, rd) = (&out.rp, &out.rd);
        let pobj = inner(&self.c_blocks, x);
        let dobj: f64 = sf.b.iter().zip(y).map(|(b, y)| b * y).sum();
        let xz = inner(x, z);
        let mu = xz / self.n;
        let gap_s = (pobj - dobj).abs().max(xz) / (1.0 + pobj.abs() + dobj.abs());
        // User units.
        let gb = self.sc.gamma * self.sc.beta;
        let user_pobj = -gb * dobj; // cᵀx
        let user_dobj = -gb * pobj; // ⟨F₀,Y⟩
        let r_user = self.user_residual(rp, 0..sf.m);
        let mut rd_user2 = 0.0;
        for ((b, d), bd) in rd.iter().zip(&self.sc.d).zip(&sf.blocks) {
            let _ = bd;
            match b {
                BlockValue::Dense(g) => {
                    for j in 0..g.ncols() {
                        for i in 0..g.nrows() {
                            rd_user2 += (self.sc.beta * g[(i, j)] / (d[i] * d[j])).powi(2);
                        }
                    }
                }
                BlockValue::Diag(v) => {
                    for (i, r) in v.iter().enumerate() {
                        rd_user2 += (self.sc.beta * r / (d[i] * d[i])).powi(2);
                    }
                }
            }
        }
        let denom = 1.0 + user_pobj.abs() + user_dobj.abs();
        let dimacs = [
            r_user / (1.0 + self.user_c_inf),
            0.0,
            rd_user2.sqrt() / (1.0 + self.user_f0_max),
            0.0,
            (user_pobj - user_dobj) / denom,
            gb * xz / denom,
        ];
        out.pobj = pobj;
        out.dobj = dobj;
        out.mu = mu;
        out.gap_s = gap_s;
        out.dimacs = dimacs;
        out.user_pobj = user_pobj;
        out.user_dobj = user_dobj;
    }
}

/// The set-up of [`run`] that a [`SetupCache`] keeps: the standard form and the plan of the
/// Gram matrix of its constraints.
#[derive(Clone, Debug)]
pub(crate) struct Setup {
    form: Prepared,
    /// `None` when `m` is beyond [`GRAM_MAX_M`] (no independence test).
    gram: Option<GramPlan>,
}

/// The standard form of `problem` under `sc` and its Gram plan, from `cache`: the kept ones
/// refilled with this problem's values when its structure is the same
/// ([`Prepared::fits`]), else built anew (and kept); `None` when `clock` passed while they
/// were built (the cache then keeps nothing).
fn prepared<'c>(
    cache: &'c mut SetupCache,
    problem: &Problem,
    sc: &Scaling,
    clock: &mut Clock,
) -> Option<(&'c StdForm, Option<&'c GramPlan>)> {
    match &mut cache.kept {
        Some(setup) if setup.form.fits(problem) => {
            setup.form.refill(problem, sc);
            cache.reuses += 1;
        }
        _ => {
            cache.kept = None;
            let form = Prepared::new_until(problem, sc, clock)?;
            let gram = if form.sf.m <= GRAM_MAX_M {
                match GramPlan::of_until(&form.sf, clock) {
                    Some(plan) => Some(plan),
                    None => {
                        drop_later(form, problem.blocks().len());
                        return None;
                    }
                }
            } else {
                None
            };
            cache.kept = Some(Setup { form, gram });
            cache.builds += 1;
        }
    }
    let setup = cache.kept.as_ref()?;
    Some((&setup.form.sf, setup.gram.as_ref()))
}

/// Runs the method on `problem`, with the set-up kept by `cache` if there is one.
///
/// Errors with [`SolveError::TimeLimit`] when the time limit passes before the starting
/// point could be returned as the answer (see [`crate::clock`]).
pub(crate) fn run(
    problem: &Problem,
    settings: &Settings,
    start_from: Option<&WarmStart>,
    cache: Option<&mut SetupCache>,
) -> Result<Solution, SolveError> {
    let start = Instant::now();
    // A limit beyond what an `Instant` can hold (1e300 s, +∞) is no deadline.
    let mut clock = Clock::new(settings.time_limit.and_then(|t| {
        std::time::Duration::try_from_secs_f64(t)
            .ok()
            .and_then(|d| start.checked_add(d))
    }));
    let out_of_time = |stage: &'static str| SolveError::TimeLimit {
        stage,
        seconds: start.elapsed().as_secs_f64(),
    };
    // The set-up stopped by the limit in `stage`: what it built so far is freed on another
    // thread (`clock::drop_later`), and the solve ends with no answer.
    macro_rules! stop_set_up {
        ($stage:expr, $($built:expr),+) => {{
            let e = out_of_time($stage);
            drop_later(($($built,)+), problem.blocks().len());
            return Err(e);
        }};
    }
    let sc = if settings.scaling {
        Scaling::equilibrate_until(problem, &mut clock).ok_or_else(|| out_of_time(STAGE_SCALING))?
    } else {
        Scaling::identity(problem)
    };
    // Owned here (rather than a plain `let`) so that `stop_set_up!` can hand it over.
    let mut built: Option<StdForm> = None;
    let (sf, gram_plan) = match cache {
        Some(cache) => match prepared(cache, problem, &sc, &mut clock) {
            Some(kept) => kept,
            None => stop_set_up!(STAGE_STANDARD_FORM, sc),
        },
        None => match StdForm::new_until(problem, &sc, &mut clock) {
            Some(form) => (&*built.insert(form), None),
            None => stop_set_up!(STAGE_STANDARD_FORM, sc),
        },
    };
    // Linearly dependent constraints make the Schur complement singular; solve the Newton
    // systems on an independent subset (the others are still measured).
    let Some(keep) = independent_constraints_until(sf, gram_plan, &mut clock) else {
        stop_set_up!(STAGE_INDEPENDENCE, sc, built);
    };
    let red = (keep.len() < sf.m).then(|| sf.restrict(&keep));
    let Some(c_blocks) = c_blocks_until(sf, &mut clock) else {
        stop_set_up!(STAGE_STARTING_POINT, sc, built);
    };
    let norm_b = sf.b.iter().map(|v| v * v).sum::<f64>().sqrt();
    let ctx = Context {
        problem,
        user_c_inf: problem.c().iter().fold(0.0f64, |a, v| a.max(v.abs())),
        user_f0_max: problem
            .entries(0)
            .iter()
            .fold(0.0f64, |a, e| a.max(e.value.abs())),
        n: sf.cone_dim() as f64,
        red,
        keep,
        sf,
        sc,
        c_blocks,
        norm_b,
        tol_gap: settings.tol_gap,
        tol_primal: settings.tol_primal,
        tol_dual: settings.tol_dual,
        tol_reduced: settings.tol_reduced,
    };
    let sf = ctx.sf;
    let red = ctx.red();
    let keep = &ctx.keep;
    let m = sf.m;
    // Threads pay only when an iteration is big enough to amortise waking them. Measured on
    // the 2-core KVM machine (process wall time, 2026-12-15): sequential was faster on every
    // SDPLIB problem here, up to theta2 (work 5e6: 0.128 s against 0.184 s) and arch0
    // (4.5e6: 0.30 against 0.37 s); the threads paid from Theorem 1 with n = 32 and N = 4 on
    // (1.9e7: 5.3 against 6.8 s). Since then the Schur assembly and the block kernels have
    // changed; see [`PAR_MIN_SCHUR_FLOPS`] for the second test.
    let schur_work: f64 = red
        .blocks
        .iter()
        .map(|bd| {
            let n = bd.block.dim() as f64;
            bd.cons.len() as f64 * if bd.block.is_diag() { n } else { n * n }
        })
        .sum();
    let assembly_flops = red.assembly_flops();
    let chol_flops = (red.m as f64).powi(3) / 3.0;
    let block_flops: f64 = red
        .blocks
        .iter()
        .filter(|bd| !bd.block.is_diag())
        .map(|bd| (bd.block.dim() as f64).powi(3))
        .sum();
    let schur_flops = assembly_flops + chol_flops;
    let iteration_flops = schur_flops + BLOCK_FLOPS_PER_ITERATION * block_flops;
    // (The sizes first: asking rayon for its thread count starts its global pool.)
    let parallel = settings.threads != 1
        && (schur_work > 1e7 || schur_flops >= PAR_MIN_SCHUR_FLOPS)
        && rayon::current_num_threads() > 1;

    // Starting point (after SDPT3's infeaspt): X = ξ I, Z = η I per block, with
    // ξ = max(10, √n, maxₖ √n (1 + |bₖ|) / (1 + ‖Aₖ‖)) and η = max(10, √n, maxₖ ‖Aₖ‖, ‖C‖)
    // over all m constraints, ‖Aₖ‖ being the norm of constraint k's part in the block (zero
    // when it has none). In time linear in the nonzeros: the constraints absent from a block
    // contribute √n (1 + |bₖ|), and the largest such |bₖ| is the first absent one in the
    // order of decreasing |bₖ| (a table of m norms per block took m × blocks memory: 1 GB for
    // m = 4,000 and 20,000 blocks of order 2).
    let by_size = {
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&i, &j| sf.b[j].abs().total_cmp(&sf.b[i].abs()).then(i.cmp(&j)));
        order
    };
    let mut present = vec![false; m];
    let mut xi = Vec::with_capacity(sf.blocks.len());
    let mut eta = Vec::with_capacity(sf.blocks.len());
    for (blk, bd) in sf.blocks.iter().enumerate() {
        if clock.passed() {
            stop_set_up!(STAGE_STARTING_POINT, ctx.sc, ctx.c_blocks, ctx.red, built);
        }
        let n = bd.block.dim() as f64;
        let sn = n.sqrt();
        let mut xb = 10.0f64.max(sn);
        let mut zb = 10.0f64.max(sn);
        for cb in &bd.cons {
            let an = cb.full.iter().map(|t| t.2 * t.2).sum::<f64>().sqrt();
            xb = xb.max(sn * (1.0 + sf.b[cb.var].abs()) / (1.0 + an));
            zb = zb.max(an);
            present[cb.var] = true;
        }
        if let Some(&k) = by_size.iter().find(|&&k| !present[k]) {
            xb = xb.max(sn * (1.0 + sf.b[k].abs()));
        }
        for cb in &bd.cons {
            present[cb.var] = false;
        }
        let cn = match &ctx.c_blocks[blk] {
            BlockValue::Dense(g) => g.norm_l2(),
            BlockValue::Diag(d) => d.iter().map(|v| v * v).sum::<f64>().sqrt(),
        };
        zb = zb.max(cn);
        xi.push(xb);
        eta.push(zb);
    }
    let t_start_point = Instant::now();
    let Some(mut x) = identity_until(sf, &xi, &mut clock) else {
        stop_set_up!(STAGE_STARTING_POINT, ctx.sc, ctx.c_blocks, ctx.red, built);
    };
    let Some(mut z) = identity_until(sf, &eta, &mut clock) else {
        stop_set_up!(
            STAGE_STARTING_POINT,
            ctx.sc,
            ctx.c_blocks,
            ctx.red,
            built,
            x
        );
    };
    // What allocating and writing two block vectors took (see SETUP_BLOCK_VECTORS).
    let start_point_seconds = t_start_point.elapsed().as_secs_f64();
    let mut y = vec![0.0; m];
    // A warm start replaces it when it maps to an interior point of this problem's scaling.
    let mut warm_started = false;
    if let Some((wx, wy, wz)) = start_from.and_then(|w| from_user(&ctx.sc, w)) {
        x = wx;
        y = wy;
        z = wz;
        warm_started = true;
    }
    let mut warm_record: Option<WarmStart> = None;

    let verbose = settings.verbosity == Verbosity::Iterations;
    if verbose {
        let mut classes = [0usize; 4];
        for bd in red.blocks.iter().filter(|b| !b.block.is_diag()) {
            for cb in &bd.cons {
                classes[cb.formula as usize] += 1;
            }
        }
        eprintln!(
            "sdp-core: m = {m} ({} independent), blocks = {}, n = {}, nnz = {}; Schur formulas F1/F2/F3/whole block: {}/{}/{}/{}",
            keep.len(),
            sf.blocks.len(),
            ctx.n,
            problem.nnz(),
            classes[0],
            classes[1],
            classes[2],
            classes[3]
        );
        eprintln!(
            "{:>4} {:>14} {:>14} {:>9} {:>9} {:>9} {:>6} {:>6} {:>9}",
            "iter", "primal obj", "dual obj", "rel gap", "p infeas", "d infeas", "αp", "αd", "μ"
        );
    }

    let mut status;
    let mut iterations = 0;
    let mut extended_iterations = 0;
    let mut fallbacks = 0usize;
    let mut certificate = None;
    let mut last_steps = (0.0, 0.0);
    let mut best: Option<(f64, Blocks, Vec<f64>, Blocks)> = None;
    // The last iterate within the infeasibility tolerances with a gap below
    // `FEASIBLE_START_GAP`: the end game's start when there is one (see below).
    let mut feasible: Option<(Blocks, Vec<f64>, Blocks)> = None;
    let mut stall = 0usize;
    let (mut x_factored, mut z_factored) = (false, false);
    let mut since_best = 0usize;
    let mut mu_at_best = f64::INFINITY;
    // μ half-way through a run of iterates without progress (see NO_PROGRESS_ITERATIONS).
    let mut mu_half_way = f64::INFINITY;
    let mut best_worst: Option<f64> = None;
    // The user's `x` at the first iterate whose worst measure fell below each power of ten
    // (at most one per iteration), for the recession test (`crate::recession`).
    let mut snapshots: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut next_snapshot = 1.0f64;
    // The previous iterate's primal infeasibility (see LOST_FEASIBILITY_FACTOR).
    let mut previous_primal = f64::INFINITY;
    let mut dependent_cert = if keep.len() < m {
        dependent_certificate(problem, keep, settings)
    } else {
        None
    };
    // Whether the double-double end game can take over from a stalled double phase, and
    // the multiply-adds of one of its iterations.
    let dd_cost = refine::iteration_cost(red);
    let end_game_available = settings.extended_precision && dd_cost <= settings.extended_budget;
    let keep_best_below = settings.tol_reduced.max(1e-3);
    // See NEAR_TOLERANCE.
    // The loosest of the three optimality tolerances.
    let tol_max = settings
        .tol_gap
        .max(settings.tol_primal)
        .max(settings.tol_dual);
    let near_tolerances = NEAR_TOLERANCE * tol_max;
    let mut phases = PhaseTimes::default();
    // What returning an answer will take (see FINISH_STARTING_POINTS).
    let finish_seconds = FINISH_STARTING_POINTS * start_point_seconds;
    // The time limit in the set-up: stop with the starting point when the limit has passed,
    // or when the iterations' buffers (SETUP_BLOCK_VECTORS block vectors, each about as
    // costly as one of the starting point's two) and the answer would end more than 5 %
    // past it.
    if let Some(t) = settings.time_limit {
        let now = start.elapsed().as_secs_f64();
        let buffers = 0.5 * SETUP_BLOCK_VECTORS * start_point_seconds;
        if now >= t || now + buffers + finish_seconds > 1.05 * t {
            // No answer when returning the starting point would itself end more than 10 %
            // past the limit (with many blocks the answer costs about four times what the
            // starting point took, FINISH_STARTING_POINTS).
            if now + finish_seconds > 1.1 * t {
                stop_set_up!(
                    STAGE_STARTING_POINT,
                    ctx.sc,
                    ctx.c_blocks,
                    ctx.red,
                    built,
                    x,
                    z
                );
            }
            phases.setup_seconds = now;
            let meas = ctx.measures(&x, &y, &z);
            let mut sol = finish(
                &ctx,
                Status::TimeLimit,
                x,
                y,
                z,
                meas,
                0,
                0,
                None,
                start,
                phases,
            );
            sol.info.warm_started = warm_started;
            return Ok(sol);
        }
    }
    let mut meas = Measures::new(&ctx);
    // Buffers of the iterations, allocated once.
    let t_buffers = Instant::now();
    let mut ws = Workspace::new(&x, red.m, parallel);
    let mut fx = Factor::new(&x);
    let mut fz = Factor::new(&z);
    let mut w = zeros_like(&z);
    let mut schur = SchurFactor::new(red.m, parallel);
    let mut bufs = DirBuffers::new(&x, red.m);
    let mut xrdw = zeros_like(&x);
    let mut corr = zeros_like(&x);
    // The predictor's direction and the taken one share these two buffers: the corrector
    // needs the predictor's only through `corr`, formed before the corrector's solve writes
    // over it (two block vectors fewer: 100 MB of 1.6 GB with 200,000 blocks of order 2).
    let mut dx = zeros_like(&x);
    let mut dz = zeros_like(&x);
    let mut rp_red = vec![0.0; red.m];
    let mut rp_after = vec![0.0; m];
    // The time limit's estimate of the first iteration (see the check in the loop): what
    // allocating the buffers took (the iteration touches each of them at least once), or
    // its Schur complement and block factorisations at FIRST_ITERATION_SECONDS_PER_FLOP,
    // whichever is larger. (The buffers alone said 0.05 s where the first iteration of a
    // problem with m = 1,500 and a block of order 300 took 1.2 s, and a 0.1 s limit ended
    // after 1.28 s.)
    let mut last_iteration = (FIRST_ITERATION_BUFFERS * t_buffers.elapsed().as_secs_f64())
        .max(FIRST_ITERATION_SECONDS_PER_FLOP * iteration_flops);
    if std::env::var_os("SDP_CORE_DEBUG").is_some() {
        eprintln!(
            "sdp-core: first iteration estimated at {last_iteration:.3e} s ({iteration_flops:.3e} flops, {schur_flops:.3e} of them the Schur complement's); {}",
            if parallel { "on rayon's threads" } else { "on one thread" }
        );
    }
    phases.setup_seconds = start.elapsed().as_secs_f64();
    let mut previous_tick = phases.setup_seconds;
    loop {
        ctx.measures_into(&x, &y, &z, &mut meas);
        if verbose {
            eprintln!(
                "{:>4} {:>14.7e} {:>14.7e} {:>9.2e} {:>9.2e} {:>9.2e} {:>6.3} {:>6.3} {:>9.2e}",
                iterations,
                meas.user_pobj,
                meas.user_dobj,
                meas.dimacs[4].abs().max(meas.dimacs[5]),
                meas.dimacs[0],
                meas.dimacs[2],
                last_steps.0,
                last_steps.1,
                meas.mu
            );
        }
        let worst = worst_measure(&meas);
        if worst < next_snapshot {
            snapshots.push((worst, user_x(&ctx.sc, &y)));
            while next_snapshot > worst && next_snapshot > f64::MIN_POSITIVE {
                next_snapshot /= 10.0;
            }
        }
        // The iterate kept for the next solve: after a warm start, the centred point of the
        // first step (see `centring` below); else the first with a small gap.
        if settings.keep_warm_start
            && warm_record.is_none()
            && iterations > 0
            && (warm_started || meas.dimacs[4].abs().max(meas.dimacs[5]) <= WARM_START_GAP)
            && meas.dimacs[0].max(meas.dimacs[2]) <= WARM_START_INFEASIBILITY
        {
            warm_record = Some(to_user(&ctx.sc, &x, &y, &z));
        }
        // The tolerances are the user's: DIMACS measures of the unscaled problem, the cone
        // measures as `finish` computes them (after the unscaling's rounding) included.
        if is_optimal(&meas, settings) && cone_measures(&ctx, &x, &y, &z) <= CONE_TOLERANCE {
            status = Status::Optimal;
            break;
        }
        // The best iterate is only ever used when its worst measure is within 1e-3 (or
        // `tol_reduced` if larger): as the fallback, and as the double-double end game's
        // starting point; so it is copied (into buffers kept for the solve) only then.
        if best_worst.is_none_or(|b| worst < 0.9 * b) {
            best_worst = Some(worst);
            if worst <= keep_best_below {
                match &mut best {
                    Some((bw, bx, by, bz)) => {
                        *bw = worst;
                        copy_blocks(bx, &x);
                        by.copy_from_slice(&y);
                        copy_blocks(bz, &z);
                    }
                    None => best = Some((worst, x.clone(), y.clone(), z.clone())),
                }
            }
            since_best = 0;
            mu_at_best = meas.mu;
        } else {
            since_best += 1;
            if since_best == NO_PROGRESS_ITERATIONS / 2 {
                mu_half_way = meas.mu;
            }
        }
        if end_game_available
            && meas.dimacs[0] <= settings.tol_primal.min(FEASIBLE_START_INFEASIBILITY)
            && meas.dimacs[2] <= settings.tol_dual.min(FEASIBLE_START_INFEASIBILITY)
            && meas.dimacs[4].abs().max(meas.dimacs[5]) <= FEASIBLE_START_GAP
            // and centred enough that complementarity, not infeasibility, makes the gap
            // (qap6 is within tolerance at iteration 15 with ⟨X, Z⟩ a millionth of it).
            && meas.dimacs[4].abs() <= 100.0 * meas.dimacs[5]
        {
            match &mut feasible {
                Some((fx_, fy, fz_)) => {
                    copy_blocks(fx_, &x);
                    fy.copy_from_slice(&y);
                    copy_blocks(fz_, &z);
                }
                None => feasible = Some((x.clone(), y.clone(), z.clone())),
            }
        }
        // Stalled in the end game: the best point is within `tol_reduced` and there has been
        // no 10 % progress on the worst measure for five iterations.
        // With the end game available, the same holds within 1e-3, where the end game starts
        // (qap6: stuck at a relative gap of 2e-5 from iteration 13, for 47 iterations).
        let stalled_below = if end_game_available {
            keep_best_below
        } else {
            settings.tol_reduced
        };
        // Or, with the end game available, an iterate 100 times worse than the best one
        // when that was within 1e-6: double precision has lost the Newton direction's
        // accuracy (Theorem 1: one step with α_p = 0.06 took the primal infeasibility from
        // 5e-10 to 1e-6; the next four gained nothing).
        // Or, with the end game available, the first iterate that does not improve on a best
        // one within NEAR_TOLERANCE of the tolerances: there the double phase has reached
        // the accuracy of its directions.
        // Or, with the end game available, STALL_MU_ITERATIONS iterates without progress
        // while μ fell STALL_MU_FALL times below the best one's: the gap is then not
        // ⟨X, Z⟩ but yᵀR_p, which double precision does not lower.
        if (since_best >= 5 && best_worst.is_some_and(|b| b <= stalled_below))
            || (end_game_available
                && since_best >= STALL_MU_ITERATIONS
                && best_worst.is_some_and(|b| b <= stalled_below)
                && meas.mu * STALL_MU_FALL <= mu_at_best)
            || (end_game_available
                && best_worst.is_some_and(|b| b <= BLOWUP_BELOW && worst > BLOWUP_FACTOR * b))
            || (end_game_available
                && since_best >= 1
                && best_worst.is_some_and(|b| b <= near_tolerances))
            // Or, at any level, NO_PROGRESS_ITERATIONS iterates without progress on the
            // worst measure while μ, over the second half of them, fell less than
            // STALL_MU_FALL times: the method is stuck, and more iterations only repeat it.
            || (since_best >= NO_PROGRESS_ITERATIONS && meas.mu * STALL_MU_FALL > mu_half_way)
            // Or, with the end game available and a feasible start kept, an iterate that
            // lost primal feasibility (see LOST_FEASIBILITY_FACTOR).
            || (end_game_available
                && feasible.is_some()
                && meas.dimacs[0] > FEASIBLE_START_INFEASIBILITY
                && meas.dimacs[0] > LOST_FEASIBILITY_FACTOR * previous_primal)
        {
            status = Status::NumericalError;
            break;
        }
        previous_primal = meas.dimacs[0];
        // Infeasibility: first an inconsistent dependent constraint (exact, from the data),
        // then the iterates (SDPA primal infeasible ⇔ internal dual infeasible, and vice versa).
        if let Some(cert) = dependent_cert.take() {
            status = Status::DualInfeasible;
            certificate = Some(cert);
            break;
        }
        if let Some(cert) = detect_infeasibility(&ctx, &x, &y, &z, &meas, settings) {
            status = match cert {
                Certificate::PrimalInfeasible { .. } => Status::PrimalInfeasible,
                Certificate::DualInfeasible { .. } => Status::DualInfeasible,
            };
            certificate = Some(cert);
            break;
        }
        if iterations >= settings.max_iterations {
            status = Status::MaxIterations;
            break;
        }
        if let Some(t) = settings.time_limit {
            // Stop at the limit, or before it when one more iteration (as long as the last
            // one) would end more than 5 % past it.
            let now = start.elapsed().as_secs_f64();
            if iterations > 0 {
                last_iteration = now - previous_tick;
            }
            previous_tick = now;
            if now >= t || now + last_iteration + finish_seconds > 1.05 * t {
                status = Status::TimeLimit;
                break;
            }
        }
        // Factor X and Z (unless the step's check left their factors in `fx`, `fz`).
        if !(x_factored || fx.factor(&x, None, &mut ws, parallel)) {
            status = Status::NumericalError;
            break;
        }
        if z_factored {
            fz.invert(&z, &mut w, &mut ws, parallel);
        } else if !fz.factor(&z, Some(&mut w), &mut ws, parallel) {
            status = Status::NumericalError;
            break;
        }
        let t_assembly = Instant::now();
        schur::assemble(red, &x, &w, parallel, &mut schur.m, &mut schur.scratch);
        phases.schur_flops += assembly_flops;
        let t_chol = Instant::now();
        phases.schur_assembly_seconds += (t_chol - t_assembly).as_secs_f64();
        for (r, &i) in rp_red.iter_mut().zip(keep.iter()) {
            *r = meas.rp[i];
        }
        if !crate::linalg::lower_is_finite(schur.m.as_ref()) {
            status = Status::NumericalError;
            break;
        }
        let factored = schur.factor(&mut fallbacks);
        phases.schur_cholesky_seconds += t_chol.elapsed().as_secs_f64();
        phases.schur_flops += chol_flops;
        if !factored {
            status = Status::NumericalError;
            break;
        }
        // X Rd Z⁻¹
        triple_pattern_blocks(
            &mut xrdw,
            red,
            &x,
            &meas.rd,
            &w,
            PatternOf::WithC,
            &mut bufs.tmp2,
            parallel,
        );
        let dir = Direction {
            red,
            x: &x,
            w: &w,
            rd: &meas.rd,
            xrdw: &xrdw,
            rp_red: &rp_red,
            norm_b: ctx.norm_b,
            refine_floor: REFINEMENT_FLOOR,
            passes: if meas.dimacs[4].abs().max(meas.dimacs[5]) < LATE_GAP {
                LATE_REFINEMENT_PASSES
            } else {
                REFINEMENT_PASSES
            },
            schur: &schur,
            parallel,
        };
        // A warm start's first step is a pure centring (σ = 1) Newton step: it moves to this
        // problem's central path at the start's μ, which removes the infeasibility the change
        // of data left; that point is kept as the next solve's start, so a chain of warm
        // starts stays at the first one's μ instead of creeping to the boundary (measured at
        // 6d56fcd on 1,000 Theorem 1 re-solves: 7.5 iterations on average, 7.9 without the
        // centring step, 25.8 cold).
        let centring = warm_started && iterations == 0;
        // If that step is cut short by the cone (the start lies too close to the boundary for
        // this change of data), it is taken again for a target 10× higher, up to three times,
        // whose direction points further into the cone; the point it reaches is kept in turn. Without
        // that, a chain whose data moves more and more from one solve to the next crept to
        // the boundary: the kept iterate came from later and later in each solve (the first
        // with small infeasibilities), μ fell from 4e-5 to 1e-9 over a few dozen solves and
        // each solve then crawled (steps of 0.001–0.1, 9–26 iterations; 1,000 Theorem 1
        // re-solves: 1,555 of their 6,400 iterations were in the 143 solves of nine and
        // more). Measured 2026-12-17 on 1,000 Theorem 1 re-solves, one thread, on six grids
        // of R (997, 1,000, 1,001, 500, 333 and 2,000 points): 6.5, 6.4, 6.8, 8.0, 9.3, 5.6
        // iterations per solve before, 4.2, 4.2, 4.2, 4.8, 5.7, 3.9 with one retry and the
        // record gap of 1e-3 ([`WARM_START_GAP`]); a 4× raise: 4.2–6.8; aiming at μ/2 first
        // (so that a chain approaches the boundary as far as its data allow): 4.0 on the fine
        // grids but 5.6–8.2 on the coarse ones. With the whole-block Schur assembly, on seven
        // grids (1,000, 997, 1,001, 2,000, 500, 333, 250) and the 150-step chain over R in
        // [3.5, 10] of `theorem1_warm_chain_does_not_creep_to_the_boundary` (mean, longest):
        // one retry 4.3, 4.2, 4.3, 4.0, 5.2, 6.1, 8.3 and 5.5, 23 (from R ≈ 8.4 the data
        // change left a relative primal infeasibility of 0.7 that one raise did not absorb);
        // two 4.4, 4.3, 4.3, 4.2, 5.1, 5.6, 6.6 and 4.5, 8; three 4.3, 4.3, 4.3, 4.0, 4.9, 5.7,
        // 6.5 and 4.9, 12; four 4.4, 4.4, 4.4, 4.0, 4.9, 5.7, 6.9 and 4.7, 11.
        let mut centred_steps = None;
        let (dy, gamma) = if centring {
            let gamma = step_fraction(1.0);
            let mut target = meas.mu;
            let mut raised = 0;
            loop {
                let dy = dir.solve(target, None, &mut bufs, &mut dx, &mut dz);
                let t_step = Instant::now();
                let steps = (
                    max_step(&x, &fx, &dx, 1.0 / gamma, &mut ws, StepUse::Taken),
                    max_step(&z, &fz, &dz, 1.0 / gamma, &mut ws, StepUse::Taken),
                );
                phases.step_length_seconds += t_step.elapsed().as_secs_f64();
                if raised == CENTRING_RAISES || gamma * steps.0.min(steps.1) >= 1.0 {
                    centred_steps = Some(steps);
                    break (dy, gamma);
                }
                raised += 1;
                target *= CENTRING_RAISE;
            }
        } else {
            // Predictor, in `dx` and `dz` until the corrector's solve overwrites them (the
            // solve only writes its outputs before reading them).
            let _dya = dir.solve(0.0, None, &mut bufs, &mut dx, &mut dz);
            let t_step = Instant::now();
            let ap = max_step(&x, &fx, &dx, 1.0, &mut ws, StepUse::Predictor);
            let ad = max_step(&z, &fz, &dz, 1.0, &mut ws, StepUse::Predictor);
            phases.step_length_seconds += t_step.elapsed().as_secs_f64();
            let mu_aff = inner_of_steps(&x, ap, &dx, &z, ad, &dz) / ctx.n;
            let expon = 1.0f64.max(3.0 * ap.min(ad).powi(2));
            let sigma = (mu_aff / meas.mu).max(0.0).powf(expon).min(1.0);
            // Corrector.
            triple_pattern_blocks(
                &mut corr,
                red,
                &dx,
                &dz,
                &w,
                PatternOf::WithC,
                &mut bufs.tmp2,
                parallel,
            );
            let dy = dir.solve(sigma * meas.mu, Some(&corr), &mut bufs, &mut dx, &mut dz);
            (dy, step_fraction(ap.min(ad)))
        };
        // Near the tolerances, a direction whose refinement left a primal residual above the
        // tolerance would break primal feasibility (Theorem 1 re-solves: 1.9e-5 after a step
        // from a gap of 1.1e-8, a wasted iteration before the end game took over): hand over
        // to the end game now.
        if end_game_available
            && best_worst.is_some_and(|b| b <= near_tolerances)
            && ctx.user_residual(&bufs.residual, keep.iter().copied()) / (1.0 + ctx.user_c_inf)
                > settings.tol_primal
        {
            status = Status::NumericalError;
            break;
        }
        // The step is min(γ α_max, 1), so α_max matters only up to 1/γ.
        let t_step = Instant::now();
        let (apm, adm) = centred_steps.unwrap_or_else(|| {
            (
                max_step(&x, &fx, &dx, 1.0 / gamma, &mut ws, StepUse::Taken),
                max_step(&z, &fz, &dz, 1.0 / gamma, &mut ws, StepUse::Taken),
            )
        });
        phases.step_length_seconds += t_step.elapsed().as_secs_f64();
        let ap = (gamma * apm).min(1.0);
        let ad = (gamma * adm).min(1.0);
        if !(ap.is_finite() && ad.is_finite()) {
            status = Status::NumericalError;
            break;
        }
        // The step lengths are exact in exact arithmetic; near the optimum, with X or Z
        // ill-conditioned, the computed `λmin` can let `γ α_max` overshoot by a rounding
        // error (seen: an `optimal` Theorem 1 iterate with λmin(X) = −1.7e-5 in the user's
        // units). So the new point must pass a Cholesky factorisation, else the step shrinks.
        let ap = step_inside(&x, &dx, ap, &mut fx, &mut ws, &mut bufs.tmp, parallel);
        let ad = step_inside(&z, &dz, ad, &mut fz, &mut ws, &mut bufs.tmp, parallel);
        axpy_in_place(&mut x, ap, &dx);
        axpy_in_place(&mut z, ad, &dz);
        // `fx`, `fz` now hold the factors of the new X and Z (the same sums as the trial
        // points), unless a step shrank to 0.
        x_factored = ap > 0.0;
        z_factored = ad > 0.0;
        // Restore primal feasibility that the step left: project X onto 𝒜(X) = b in the
        // metric of X itself, δX = X 𝒜*(N⁻¹ R_p) X with Nᵢⱼ = ⟨Aᵢ, X Aⱼ X⟩. The correction
        // then lives where X is large and leaves its near-null space alone. It goes at most
        // half-way to the boundary of the cone. A step removes the fraction α_p of the
        // residual (control2: 7.7e-8 before a step of 0.955, 3.5e-9 after; then lost to
        // the next steps, five iterations before the end game took over), so this pays
        // near the optimum; only where the residual matters to the tolerance (the refined
        // directions keep it near 1e-13 on Theorem 1 re-solves, where the projection cost
        // 11 % of the time).
        if meas.gap_s < 1e-4 {
            op_a_into(sf, &x, &mut rp_after);
            for (r, b) in rp_after.iter_mut().zip(&sf.b) {
                *r = b - *r;
            }
            let infeasibility = ctx.user_residual(&rp_after, 0..m) / (1.0 + ctx.user_c_inf);
            if infeasibility > PROJECT_ABOVE * settings.tol_primal {
                x_factored = false;
                project_primal(
                    red, &mut x, parallel, &mut schur, &mut fx, &mut ws, &mut bufs, &mut dx,
                );
            }
        }
        for (&i, d) in keep.iter().zip(&dy) {
            y[i] += ad * d;
        }
        last_steps = (ap, ad);
        iterations += 1;
        if ap.max(ad) < 1e-8 {
            stall += 1;
            if stall >= 3 {
                status = Status::NumericalError;
                break;
            }
        } else {
            stall = 0;
        }
    }
    // The iterations' buffers are not needed any more: freed now, their memory serves the
    // end game's and the answer's allocations (`lmi` keeps freed memory in the process, so
    // these need no new pages; each new page costs a fault of about 4 µs).
    drop((
        ws, fx, fz, w, schur, bufs, xrdw, corr, dx, dz, rp_red, rp_after,
    ));
    // Fall back on the best iterate when the method stopped without an answer: within
    // `tol_reduced` it is a reduced-accuracy answer; above it, it is still returned when it
    // is better than the last iterate (the status stays what stopped the method).
    if matches!(
        status,
        Status::NumericalError | Status::MaxIterations | Status::TimeLimit
    ) {
        if let Some((worst, bx, by, bz)) = best.take() {
            if worst <= settings.tol_reduced {
                x = bx;
                y = by;
                z = bz;
                meas = ctx.measures(&x, &y, &z);
                if status == Status::NumericalError {
                    status = Status::ReducedAccuracy;
                }
            } else if worst < worst_measure(&meas) {
                x = bx;
                y = by;
                z = bz;
                meas = ctx.measures(&x, &y, &z);
            } else {
                best = Some((worst, bx, by, bz));
            }
        }
    }
    // Double precision stalled above the tolerances: continue in double-double.
    let wants_end_game = end_game_available
        && matches!(status, Status::NumericalError | Status::ReducedAccuracy)
        && iterations < settings.max_iterations;
    // Not when its first iteration (estimated) would end more than 5 % past the limit: the
    // time limit then is what stopped the solve, and the status says so.
    let fits_in_time = settings.time_limit.is_none_or(|t| {
        start.elapsed().as_secs_f64() + DD_SECONDS_PER_MADD * dd_cost + finish_seconds <= 1.05 * t
    });
    if wants_end_game && !fits_in_time {
        status = Status::TimeLimit;
    }
    if wants_end_game && std::env::var_os("SDP_CORE_DEBUG").is_some() {
        eprintln!(
            "sdp-core: double-double end game: estimated {dd_cost:.3e} multiply-adds per iteration"
        );
    }
    if wants_end_game && fits_in_time {
        let mut reached = None;
        let mut previous_tick = start.elapsed().as_secs_f64();
        // An iteration is abandoned (inside its Schur complement) 5 % past the time limit.
        let hard = settings.time_limit.map(|t| 1.05 * t);
        let eg = refine::EndGame {
            sf,
            red,
            keep,
            c: &ctx.c_blocks,
            n: ctx.n,
            // A limit beyond what an `Instant` can hold (1e300 s, +∞) is no deadline.
            deadline: hard.and_then(|h| {
                std::time::Duration::try_from_secs_f64(h)
                    .ok()
                    .and_then(|d| start.checked_add(d))
            }),
            parallel: settings.threads != 1,
        };
        // Start from the last feasible iterate with a small gap, else from the best one (the
        // last ones may be the stalled, badly centred ones). Where double precision loses
        // primal feasibility near the end (control5: 7.7e-13 at iteration 14, 1.2e-7 two
        // iterations later, with the smaller gap), the best iterate is off-centre and the
        // end game's first steps are short (α ≈ 0.1); from the feasible one its
        // predictor-corrector steps are long from the start.
        let (sx, sy, sz) = match (&feasible, &best) {
            (Some((fx_, fy, fz_)), _) => (fx_, fy, fz_),
            (None, Some((_, bx, by, bz))) => (bx, by, bz),
            (None, None) => (&x, &y, &z),
        };
        // `max_iterations` counts both phases.
        let budget = EXTENDED_ITERATIONS
            .min(end_game_budget(dd_cost, phases.schur_flops, settings))
            .min(settings.max_iterations - iterations);
        let (mut eg_best, mut eg_since) = (f64::INFINITY, 0usize);
        let rerun_below = refine::RERUN_WITHIN * tol_max;
        let (nx, ny, nz, k) =
            refine::run(&eg, sx, sy, sz, budget, rerun_below, |x, y, z, restart| {
                if restart {
                    // A higher-precision phase starts: its stall count starts afresh.
                    (eg_best, eg_since) = (f64::INFINITY, 0);
                }
                let me = ctx.measures(x, y, z);
                if verbose {
                    eprintln!(
                    "{:>3}x {:>14.7e} {:>14.7e} {:>9.2e} {:>9.2e} {:>9.2e} {:>6} {:>6} {:>9.2e}",
                    "",
                    me.user_pobj,
                    me.user_dobj,
                    me.dimacs[4].abs().max(me.dimacs[5]),
                    me.dimacs[0],
                    me.dimacs[2],
                    "",
                    "",
                    me.mu
                );
                }
                // Accepted only if its rounding to `f64` keeps both matrices semidefinite, which
                // `finish` checks in the user's units (see `cone_measures`).
                if is_optimal(&me, settings) && cone_measures(&ctx, x, y, z) <= CONE_TOLERANCE {
                    reached = Some(Status::Optimal);
                    return refine::Verdict::Accept;
                }
                let now = start.elapsed().as_secs_f64();
                let last_iteration = now - previous_tick;
                previous_tick = now;
                if settings
                    .time_limit
                    .is_some_and(|t| now >= t || now + last_iteration + finish_seconds > 1.05 * t)
                {
                    reached = Some(Status::TimeLimit);
                    return refine::Verdict::Stop;
                }
                // Stop once END_GAME_STALL iterations in a row gained less than 10 % on the
                // best worst measure (hinf5: no gain after its 22nd iteration, which then ran
                // on to the iteration or time limit, so the iteration count depended on the
                // machine's speed; the answer, the best iterate, does not change). On a small
                // problem a double-double phase that stalls is run again in triple-double
                // (`refine::run`), with the count reset above.
                let w = worst_measure(&me);
                if w < 0.9 * eg_best {
                    eg_best = w;
                    eg_since = 0;
                } else {
                    eg_since += 1;
                    if eg_since >= END_GAME_STALL {
                        return refine::Verdict::Stall;
                    }
                }
                refine::Verdict::Continue(w)
            });
        // Keep whichever is better: the end game's answer or the point it replaces.
        let me = ctx.measures(&nx, &ny, &nz);
        if reached == Some(Status::Optimal) || worst_measure(&me) < worst_measure(&meas) {
            x = nx;
            y = ny;
            z = nz;
            meas = me;
        }
        iterations += k;
        extended_iterations = k;
        status = match reached {
            Some(s) => s,
            // An iteration abandoned at the time limit (inside its Schur complement).
            None if settings
                .time_limit
                .is_some_and(|t| start.elapsed().as_secs_f64() >= t) =>
            {
                Status::TimeLimit
            }
            None if worst_measure(&meas) <= settings.tol_reduced => Status::ReducedAccuracy,
            None => status,
        };
    }
    let final_worst = worst_measure(&meas);
    let mut sol = finish(
        &ctx,
        status,
        x,
        y,
        z,
        meas,
        iterations,
        fallbacks,
        certificate,
        start,
        phases,
    );
    sol.info.warm_started = warm_started;
    sol.info.extended_iterations = extended_iterations;
    sol.info.parallel = parallel;
    // The test costs an eigenvalue per dense block: not when that would pass the time limit.
    let test_fits = settings.time_limit.is_none_or(|t| {
        start.elapsed().as_secs_f64() + crate::recession::seconds_bound(problem) <= t
    });
    if matches!(sol.status, Status::Optimal | Status::ReducedAccuracy) && test_fits {
        sol.info.recession = crate::recession::detect(problem, &sol.x, final_worst, &snapshots);
        // The test's time (an eigenvalue per block) is part of the solve's.
        let seconds = start.elapsed().as_secs_f64();
        sol.info.phases.other_seconds += (seconds - sol.info.solve_seconds).max(0.0);
        sol.info.solve_seconds = seconds;
    }
    sol.warm_start = warm_record;
    if verbose {
        let p = &sol.info.phases;
        let t = sol.info.solve_seconds.max(1e-300);
        eprintln!(
            "sdp-core: {} after {} iterations in {:.3} ms: Schur assembly {:.1} %, Schur Cholesky {:.1} %, step lengths {:.1} %, other {:.1} % (set-up {:.1} %); {:.2e} Schur flop/s",
            sol.status,
            sol.info.iterations,
            1e3 * t,
            100.0 * p.schur_assembly_seconds / t,
            100.0 * p.schur_cholesky_seconds / t,
            100.0 * p.step_length_seconds / t,
            100.0 * p.other_seconds / t,
            100.0 * p.setup_seconds / t,
            p.schur_flops / (p.schur_assembly_seconds + p.schur_cholesky_seconds).max(1e-300)
        );
    }
    Ok(sol)
}

/// The stages of the set-up a time limit can stop ([`SolveError::TimeLimit`]).
const STAGE_SCALING: &str = "equilibrating the data";
/// See [`STAGE_SCALING`].
const STAGE_STANDARD_FORM: &str = "building the standard form";
/// See [`STAGE_SCALING`].
const STAGE_INDEPENDENCE: &str = "testing the constraints' independence";
/// See [`STAGE_SCALING`].
const STAGE_STARTING_POINT: &str = "forming the starting point";

/// The block vectors (one matrix or diagonal per block, like `X`) that the iterations'
/// buffers take, counted in allocation time: the set-up stops at the time limit when
/// allocating them, estimated as this many times half of what the starting point's `X` and
/// `Z` took, would end more than 5 % past it. Measured 2026-12-20 (2-core AMD EPYC): the
/// buffers took 8.1, 8.2 and 8.5 times the starting point's pair on 2,000, 20,000 and
/// 200,000 dense blocks of order 2 (390 ms against 48 ms for the largest), 7.6 on mcp100;
/// counted here as 10 times, so the estimate errs on the early side.
const SETUP_BLOCK_VECTORS: f64 = 20.0;

/// The time limit's estimate of the first iteration, in multiples of what allocating the
/// iterations' buffers took (or from its flops, whichever is larger). Measured 2026-12-21
/// (2-core AMD EPYC KVM) on 20,000, 40,000 and 200,000 dense blocks of order 2: the first
/// iteration took 2.0, 2.3 and 2.3 times the buffers (0.097 s against 0.049 s, 0.198
/// against 0.087, 0.903 against 0.396), the next ones 1.6–2.5 times. Counted as 1 before,
/// 200,000 blocks with a 1.5 s limit ran the first iteration into 1.50 s of a 1.25 s share.
const FIRST_ITERATION_BUFFERS: f64 = 2.5;

/// Returning an answer (the iterate in the user's units, two block vectors, and the cone
/// errors, an eigenvalue computation per block) is estimated at this many times what the
/// starting point's `X` and `Z` took, for the time limit's checks. Measured 2026-12-20 on
/// 200,000 dense blocks of order 2: 170 ms against 48 ms (the measures 83 ms, the
/// user's units 57 ms, the cone errors 30 ms).
const FINISH_STARTING_POINTS: f64 = 4.0;

/// The primal projection after a step runs when the step left a primal infeasibility
/// (DIMACS error 1) above this fraction of the tolerance.
const PROJECT_ABOVE: f64 = 0.1;

/// Estimated seconds per double-double multiply-add of [`refine::iteration_cost`], to keep
/// the end game from starting an iteration that would overrun the time limit. Measured
/// 2026-12-15 with the FMA/AVX2 kernels: 1.8e-9 (control5, 3.2e7 per iteration, 58 ms),
/// 2.0e-9 (control4), 2.2e-9 (control3), 0.95e-9 (qap6); taken twice as large to be safe
/// (it was 2e-8, from kernels ten times slower, and made a 0.6 s limit stop control5 at
/// 0.27 s rather than start an end game that ends at 0.45 s).
const DD_SECONDS_PER_MADD: f64 = 4e-9;

/// A solve keeps ([`Settings::keep_warm_start`]) its first iterate with a relative gap
/// below this for the next solve to start from. It was 1e-2; 1e-3 measured worse before a
/// warm start's centring step could raise its target ([`CENTRING_RAISE`]: 7.1 against 7.3
/// iterations per Theorem 1 re-solve, as the chain crept), better since (4.2 against 5.2
/// on 1,000 re-solves, 5.7 against 6.8 on 333; 3e-3: 5.2, 3e-4: 4.2, 1e-4: 4.0 on 1,000
/// but 7.0 on 333).
const WARM_START_GAP: f64 = 1e-3;

/// A warm start's centring step that the cone cuts short is taken again for a target μ
/// this many times higher (see `centring` in [`run`]) ...
const CENTRING_RAISE: f64 = 10.0;

/// ... at most this many times.
const CENTRING_RAISES: usize = 3;

/// ... and primal and dual infeasibilities below this.
const WARM_START_INFEASIBILITY: f64 = 1e-3;

/// See the stall test in [`run`]: an iterate [`BLOWUP_FACTOR`] times worse than a best one
/// within this hands over to the end game at once. No SDPLIB problem here changes
/// (iterations and statuses identical); 1,000 Theorem 1 re-solves save 0.5 iterations
/// on average.
const BLOWUP_BELOW: f64 = 1e-6;

/// See [`BLOWUP_BELOW`].
const BLOWUP_FACTOR: f64 = 100.0;

/// See the stall test in [`run`]: a best iterate within this factor of the tolerances and
/// one iterate that does not improve on it hand over to the end game. Measured 2026-12-16
/// (AMD EPYC): every SDPLIB problem unchanged (status, iterations, DIMACS errors,
/// objective); 1,000 warm-started Theorem 1 re-solves on one thread, paired over five
/// rounding-level perturbations of the step lengths (the chain's iteration count varies
/// by ±0.35 with them): 6.3–7.0 iterations instead of 6.8–7.5, 4–7 % less time in every
/// pair; cold 25.3 → 24.8. Near the tolerances a Theorem 1 step in double precision loses
/// primal feasibility (2.7e-8 after 9.5e-11) and the following ones are 0.01–0.02 long,
/// until the five-iteration rule handed over.
const NEAR_TOLERANCE: f64 = 3.0;

/// See the stall test in [`run`]: with the end game available, this many iterates in a
/// row without a 10 % gain on the best one's worst measure, the last with μ
/// [`STALL_MU_FALL`] times below the best one's, hand over to the end game (instead of
/// five). The relative gap then stalls while μ falls: the gap is made by `yᵀR_p`, the
/// primal residual at double precision's rounding level times a large `y`, and the
/// iterates that follow never replace the end game's start (the best or the last
/// feasible, centred iterate), so they were wasted. Measured 2026-12-16 on the SDPLIB
/// problems and the paper's files: the end game starts from the same iterate and takes
/// the same steps on every one, three double iterations fewer on hinf1–4, hinf6, hinf8,
/// qap6 and control3–5 (hinf1: iterations 18–22 at a relative gap of 1.07e-5 while μ
/// fell from 3.1e-7 to 2e-10), 30 in all; hinf5 and hinf7 unchanged. Without the μ test
/// hinf5 and hinf7 also hand over earlier (3 and 2 iterations); after one iterate
/// instead of two, hinf5's double phase stops at its iteration 18 (μ 26 times below
/// iteration 17's, the primal infeasibility at 5.7e-3) before its best iterate 19, so
/// its end game would start from iteration 17 or earlier.
const STALL_MU_ITERATIONS: usize = 2;

/// See [`STALL_MU_ITERATIONS`].
const STALL_MU_FALL: f64 = 10.0;

/// See the stall test in [`run`]: with the end game available and a feasible start kept
/// (an iterate within [`FEASIBLE_START_INFEASIBILITY`] and [`FEASIBLE_START_GAP`]), an
/// iterate whose primal infeasibility exceeds that level and this many times the previous
/// iterate's hands over at once: double precision has lost `𝒜(X) = b` (control5: 9.8e-11
/// at iteration 15, 1.7e-7 at 16), and the end game starts from the feasible iterate
/// before it anyway, so the iterates after it are wasted.
const LOST_FEASIBILITY_FACTOR: f64 = 10.0;

/// See the stall test in [`run`]: this many iterates in a row without a 10 % gain on the
/// best one's worst measure, while μ fell less than [`STALL_MU_FALL`] times over the second
/// half of them, stop the double phase at any level of the measures (the other stall tests
/// wait until the best iterate is within `tol_reduced`, or 1e-3 with the end game). The
/// scaling family's Theorem 1 instance with n = 40 and N = 4 (m = 1,221, beyond the end
/// game's budget) reached a worst measure of 1.1e-6 at its 19th iteration; from its 21st
/// the primal steps were 0–0.09 long with μ at 2.3e-10 and the relative gap at 6.4e-7, and
/// it ran on to the iteration limit (100 iterations, 181 s, `max_iterations`). Measured
/// 2026-12-17 (AMD EPYC) on the SDPLIB problems and the paper's files: with the end game
/// (the default) every status, iteration count and answer the same; without it
/// (`Settings::extended_precision(false)`) hinf1, hinf2, hinf3, hinf5, hinf6, hinf8 and
/// qap6 stop after 33, 73, 30, 36, 32, 29 and 28 iterations instead of 100 (with their best
/// iterates, as good as or better than the 100th: hinf1 4.5e-6 against 6.4e-6, qap6 1.4e-5
/// against 1.6e-5), the others unchanged. With 10 iterates, hinf7 without the end game
/// stopped at its 32nd (1.5e-6, `numerical_error`), one iterate before the one that made it
/// `reduced_accuracy` (3.4e-7 at its 38th).
const NO_PROGRESS_ITERATIONS: usize = 15;

/// The end game stops after this many iterations in a row without a 10 % gain on its best
/// worst DIMACS measure (in each of its phases, see `refine::run`). It was 15; with 8 the
/// answers are the same and hinf5, hinf7 and hinf8 take 14 iterations fewer at 1e-8
/// (measured 2026-12-16: every other SDPLIB iteration count unchanged; over the file and
/// 100 renumberings, hinf5 at 1e-7 101 of 101 `optimal` with both, 5,162 → 4,977
/// iterations; hinf8 at 1e-8 99 of 101 with both, 7,004 → 6,395). With 4 (2026-12-20, AMD
/// EPYC Zen 5, 2-core KVM; the file and 40 renumberings of its constraints each, mean
/// end-game iterations, `optimal` count, mean log₁₀ of the worst DIMACS measure of the
/// answer): hinf5 42.3 → 36.7, 0 → 0, −7.20 → −7.20; hinf7 30.8 → 23.1, 2 → 3, −7.91 →
/// −7.92; hinf8 30.1 → 28.6, 39 → 39, −8.06 → −8.06. Over the 28 files only hinf5 and hinf7
/// change (8 iterations fewer each, the same answer to the last digit printed), and hinf1–4,
/// hinf6, qap5, qap6, control2, control3, theta1 and truss2 keep their statuses and
/// iteration counts over 12 renumberings each; at 1e-7 hinf5, hinf7 and hinf8 stay 41 of 41
/// `optimal`. With 3, hinf8 takes more (29.9: it stops its double-double phase too early
/// and reruns in triple-double), so 4 it is.
const END_GAME_STALL: usize = 4;

/// The end game's iteration budget from estimated costs, not from the clock, so that a
/// solve repeats exactly on a loaded machine (with a wall-clock budget, hinf1–4 ended
/// `reduced_accuracy` or `numerical_error` when the reference suite ran beside another
/// job): all [`EXTENDED_ITERATIONS`] when they are estimated below
/// [`EXTENDED_FREE_SECONDS`], else `extended_time_factor` times the double phase's
/// estimated time ([`F64_SECONDS_PER_SCHUR_FLOP`] per Schur flop) in end-game iterations
/// ([`DD_SECONDS_PER_MADD`] per estimated multiply-add), at least
/// [`EXTENDED_MIN_ITERATIONS`].
fn end_game_budget(dd_cost: f64, double_schur_flops: f64, settings: &Settings) -> usize {
    let per_iteration = DD_SECONDS_PER_MADD * dd_cost;
    if EXTENDED_ITERATIONS as f64 * per_iteration <= EXTENDED_FREE_SECONDS {
        return EXTENDED_ITERATIONS;
    }
    let double_phase = F64_SECONDS_PER_SCHUR_FLOP * double_schur_flops;
    let by_cost = settings.extended_time_factor * double_phase / per_iteration;
    // `as` saturates (and maps NaN to 0).
    (by_cost as usize).max(EXTENDED_MIN_ITERATIONS)
}

/// See [`end_game_budget`]: the double phase's time per flop of its Schur complements
/// (assembly and Cholesky), estimated high. Measured 2026-12-15: the Schur complement is
/// 20–35 % of a solve at 7e9–1.6e10 flop/s on control5, qap6, theta2 and gpp100.
const F64_SECONDS_PER_SCHUR_FLOP: f64 = 5e-10;

/// The time limit's estimate of the first iteration's time per flop of its Schur
/// complement (assembly and Cholesky) and block factorisations. Measured 2026-12-21 (AMD
/// EPYC Zen 5, one thread, the machine shared with another job) on six random problems with
/// m = 400–1,500 and dense blocks of order 80–400: an iteration took 2.7e-11 to 7.7e-11 s
/// per flop so counted; SDPLIB's control5 and arch0 about 1.1e-10 (5.5e7 flops, 6 ms). The
/// rate errs on the slow side for large problems, where one iteration can pass a limit by
/// itself; after the first iteration the last one's measured time is the estimate.
const FIRST_ITERATION_SECONDS_PER_FLOP: f64 = 8e-11;

/// The block work of an iteration in flops per `n³` of each dense block (factorisations of
/// `X` and `Z`, `Z⁻¹`, the products of the directions and the step lengths).
const BLOCK_FLOPS_PER_ITERATION: f64 = 10.0;

/// The double phase also uses rayon's threads (with `Settings::threads` ≠ 1) when an
/// iteration's Schur complement is estimated at this many flops or more (its assembly,
/// `StdForm::assembly_flops`, and its Cholesky `m³/3`). Measured 2026-12-21 on the 2-core
/// Zen 3 KVM (process wall time of `lmi solve`, threads on against off, alternated runs; the
/// host's other tenants move a file's median by ±10 % between runs of a minute): where the
/// Schur complement dominates the iteration, the second core pays in every run: control5
/// (5.3e7 Schur flops, 40 % of its time in the assembly) 0.94, 0.93, 0.94, 0.90 in runs of 9,
/// 15, 41 and 41 rounds; Theorem 1 with n = 24 and N = 1 (5.8e7) 0.84, 0.86, 0.85. Where the
/// blocks' work is a large share it does not: theta2 (4.2e7 Schur flops and blocks of order
/// 100) 0.84–0.97 in the first runs, then 1.11, 1.02 and 1.03 (41 rounds); arch0 (1.4e7,
/// a block of order 161) 0.87–0.98, then 1.08, 1.02, 0.98; and below, the threads cost time:
/// gpp100 (6.4e6 Schur flops, 1e7 in its block) 1.05–1.28, mcp100 (3.5e5) 0.93–1.38,
/// control3 (5.4e6) 1.15–1.21, control4 (1.9e7) 0.96–1.23, Theorem 1 with n = 16 and N = 4
/// (2.3e7) 0.97–1.06 (README, "Both cores where they pay").
const PAR_MIN_SCHUR_FLOPS: f64 = 5e7;

/// See [`end_game_budget`].
const EXTENDED_FREE_SECONDS: f64 = 0.25;

/// See [`end_game_budget`] (qap6, the longest end game here, takes 26 iterations).
const EXTENDED_MIN_ITERATIONS: usize = 40;

/// Iterations the double-double end game may take (within `max_iterations` overall).
const EXTENDED_ITERATIONS: usize = 100;

/// Refinement steps (conjugate-gradient steps, see `Direction::solve`) per Newton
/// direction, at most, while the relative gap is at least [`LATE_GAP`]. Measured over the
/// SDPLIB problems here and the paper's files (best of 3, 2026-12-15, with the plain
/// refinement then in place): 2 passes (6 late) with the floor below take 0.86–0.9 of the
/// time of 6 passes throughout (gpp100 0.074 → 0.054–0.068 s, arch0 0.27 → 0.23–0.25 s,
/// theta2 0.11 → 0.09 s), every status still `optimal`. With conjugate gradients, 10 late
/// steps instead of 6 give the same iterates on every SDPLIB problem (2026-12-16).
const REFINEMENT_PASSES: usize = 2;

/// Below this relative gap the directions get [`LATE_REFINEMENT_PASSES`]: there the
/// accuracy of `𝒜(ΔX) = R_p` decides how far double precision gets before the end game
/// (hinf5, the hardest problem here, ends 3.0e-7 from the tolerances with 2 passes
/// throughout and 8e-8 with 6 late).
const LATE_GAP: f64 = 1e-5;

/// See [`LATE_GAP`].
const LATE_REFINEMENT_PASSES: usize = 6;

/// The refinement floor, relative to `1 + ‖b‖`: a residual of 1e-4 of the default
/// tolerance is not worth another pass. Fixed rather than tied to the tolerance, so that a
/// looser tolerance follows the same iterates and stops at the first that meets it.
const REFINEMENT_FLOOR: f64 = 1e-12;

/// The largest primal and dual infeasibility of an iterate kept as the end game's feasible
/// start (or the tolerances, if tighter): fixed, so that a looser tolerance starts the end
/// game from the same iterate.
const FEASIBLE_START_INFEASIBILITY: f64 = 1e-8;

/// The largest relative gap of an iterate kept as the end game's feasible start.
const FEASIBLE_START_GAP: f64 = 1e-4;

/// The largest DIMACS cone measure (errors 2 and 4: the dual's and the primal slack's
/// smallest eigenvalue below zero, relative) that an `optimal` answer may have.
const CONE_TOLERANCE: f64 = 1e-8;

/// DIMACS errors 2 and 4 of an iterate, the larger of the two, as [`finish`] computes them for
/// the answer: in the user's units, after rounding to `f64`. Neither phase accepts an iterate
/// as optimal unless this is below [`CONE_TOLERANCE`] (where `finish` would have reported
/// `reduced_accuracy` for it). Measured 2026-12-20 on Theorem 1 in SI units at R =
/// 0.154237, cold (`theorem1_resolve 1000 2 cold`): the dual `Y` there has blocks of norm
/// 1.1e14, and the end game's first optimal-looking iterate, rounded, had λmin(Y) = −8e-3
/// (error 2 = 9.0e-4), so the solve ended `reduced_accuracy`.
fn cone_measures(ctx: &Context<'_>, x: &[BlockValue], y: &[f64], z: &[BlockValue]) -> f64 {
    let WarmStart {
        primal_slack, dual, ..
    } = to_user(&ctx.sc, x, y, z);
    let (dual_error, slack_error) = cone_errors(ctx, &dual, &primal_slack);
    dual_error.max(slack_error)
}

/// DIMACS errors 2 and 4 of the user's dual `Y` and primal slack.
fn cone_errors(ctx: &Context<'_>, dual: &BlockMatrix, primal_slack: &BlockMatrix) -> (f64, f64) {
    (
        psd_violation(dual) / (1.0 + ctx.user_c_inf),
        psd_violation(primal_slack) / (1.0 + ctx.user_f0_max),
    )
}

/// The stopping test, on DIMACS measures in the user's units.
fn is_optimal(meas: &Measures, settings: &Settings) -> bool {
    meas.dimacs[4].abs() <= settings.tol_gap
        && meas.dimacs[5] <= settings.tol_gap
        && meas.dimacs[0] <= settings.tol_primal
        && meas.dimacs[2] <= settings.tol_dual
}

fn worst_measure(m: &Measures) -> f64 {
    [m.dimacs[0], m.dimacs[2], m.dimacs[4].abs(), m.dimacs[5]]
        .into_iter()
        .fold(0.0, f64::max)
}

/// Checks the iterate for an infeasibility certificate (after SDPT3's tests), verified in
/// the user's units before it is returned.
fn detect_infeasibility(
    ctx: &Context<'_>,
    x: &[BlockValue],
    y: &[f64],
    _z: &[BlockValue],
    meas: &Measures,
    settings: &Settings,
) -> Option<Certificate> {
    let sf = ctx.sf;
    let sc = &ctx.sc;
    // Internal dual infeasible (SDPA primal infeasible): ⟨C,X⟩ < 0 with 𝒜(X)/|⟨C,X⟩| → 0.
    if meas.pobj < 0.0 {
        let ax_norm =
            sf.b.iter()
                .zip(&meas.rp)
                .map(|(b, r)| (b - r).powi(2))
                .sum::<f64>()
                .sqrt();
        if ax_norm / (-meas.pobj) < settings.tol_infeasible * 1e2 {
            // Y = D X D, normalised to ⟨F₀,Y⟩ = 1.
            let yb: Blocks = x
                .iter()
                .zip(&sc.d)
                .map(|(b, d)| match b {
                    BlockValue::Dense(g) => {
                        BlockValue::Dense(Mat::from_fn(g.nrows(), g.ncols(), |i, j| {
                            d[i] * g[(i, j)] * d[j]
                        }))
                    }
                    BlockValue::Diag(v) => {
                        BlockValue::Diag(v.iter().zip(d).map(|(a, di)| a * di * di).collect())
                    }
                })
                .collect();
            let mut ym = BlockMatrix { blocks: yb };
            let t = ym.inner_with(ctx.problem, 0);
            if t > 0.0 {
                ym = BlockMatrix {
                    blocks: scale_blocks(&ym.blocks, 1.0 / t),
                };
                let cert = Certificate::PrimalInfeasible { y: ym };
                if cert.violation(ctx.problem) <= settings.tol_infeasible {
                    return Some(cert);
                }
            }
        }
    }
    // Internal primal infeasible (SDPA dual infeasible): bᵀy > 0 with ‖𝒜*y + Z‖/bᵀy → 0.
    if meas.dobj > 0.0 {
        let cmr = axpy(&ctx.c_blocks, -1.0, &meas.rd);
        if norm(&cmr) / meas.dobj < settings.tol_infeasible * 1e2 {
            let xs: Vec<f64> = y.iter().zip(&sc.s).map(|(yi, si)| -yi * si).collect();
            let t: f64 = -xs
                .iter()
                .zip(ctx.problem.c())
                .map(|(a, b)| a * b)
                .sum::<f64>();
            if t > 0.0 {
                let cert = Certificate::DualInfeasible {
                    x: xs.iter().map(|v| v / t).collect(),
                };
                if cert.violation(ctx.problem) <= settings.tol_infeasible {
                    return Some(cert);
                }
            }
        }
    }
    None
}

#[allow(clippy::too_many_arguments)]
fn finish(
    ctx: &Context<'_>,
    mut status: Status,
    x: Blocks,
    y: Vec<f64>,
    z: Blocks,
    meas: Measures,
    iterations: usize,
    fallbacks: usize,
    certificate: Option<Certificate>,
    start: Instant,
    mut phases: PhaseTimes,
) -> Solution {
    let sc = &ctx.sc;
    let xs = user_x(sc, &y);
    let dual = congruence(sc, &x, &|a, b| sc.gamma * a * b);
    // The iterate's slack is not returned (see below): freed before the exact one is built.
    drop(z);
    // The primal slack returned is the one the `x` returned makes, `Σ xᵢFᵢ − F₀` summed in
    // twice the working precision and rounded (see `exact_slack`), not the iterate's: with
    // `x` at 7e24 the two differed by 1.6e-6 of `1 + ‖F₀‖max` while the iterations' residual
    // said 1.3e-18, and the answer was called `optimal` with an `X` that is not positive
    // semidefinite. So the third measure is the rounding alone and the fourth judges the
    // `X` of the `x` returned.
    let (primal_slack, rounding) = crate::solution::exact_slack(ctx.problem, &xs);
    let mut dimacs = meas.dimacs;
    dimacs[2] = rounding / (1.0 + ctx.user_f0_max);
    (dimacs[1], dimacs[3]) = cone_errors(ctx, &dual, &primal_slack);
    // `cᵀx` of the `x` returned, summed in twice the working precision: along a ray that
    // leaves `X` and the objective unchanged `x` can be huge (5.6e6 with cᵢ ≈ 2.6e6), and the
    // plain sum lost 4.9e-4 of it to cancellation, reported as an `optimal` 0 (a probe with
    // problems of known answer, 2026-12-20). The gap is measured with it.
    let primal_objective = crate::solution::compensated_dot(ctx.problem.c(), &xs);
    // Errors 1, 5 and 6 of the matrices returned, on the user's data: the iterate's own
    // measures are of the scaled problem mapped back, and the mapping (`Y = γ D X D`, the
    // slack recomputed above) rounds. Where the entries' products are far larger than what
    // they sum to, that rounding is far larger than the tolerance: found by the honesty fuzz
    // (sdp-core/tests/fuzz_honesty.rs, 2026-12-21), e.g. a problem without a primal interior
    // with blocks scaled by up to 1e6, `optimal` with a gap of 3.3e-10 measured on the
    // iterate and 1.1e-8 on the answer, and one with ⟨X, Y⟩ of −4.8e-8 on the iterate (a
    // negative measure passed the test) and 3.5e-8 on the answer.
    let (residual, dual_objective, xy) =
        crate::solution::answer_products(ctx.problem, &dual, &primal_slack);
    dimacs[0] = residual / (1.0 + ctx.user_c_inf);
    // (A non-finite objective fails the tests below; the value reported falls back to the
    // iterate's.)
    let denom = 1.0 + primal_objective.abs() + dual_objective.abs();
    dimacs[4] = (primal_objective - dual_objective) / denom;
    dimacs[5] = xy / denom;
    // The stopping test again, on the measures of the answer returned. Error 3 is the
    // rounding of the slack returned: where `x` is so large that it exceeds the tolerance
    // (`‖S‖ ε` beyond `tol_dual (1 + ‖F₀‖max)`), `Σ xᵢFᵢ − F₀ = S` does not hold to the
    // tolerance in `f64`, whatever the iterations' residual said (seen 2026-12-21: `x` at
    // 7.4e24, the exact slack positive semidefinite, the rounding 2.2e-5 of `1 + ‖F₀‖max`,
    // and the answer was `optimal`). Errors 1, 5 and 6 are those just computed, error 6 by
    // its magnitude (a negative `⟨X, Y⟩` is no better than a positive one); errors 2 and 4
    // (the cones) within CONE_TOLERANCE for `optimal`, within `tol_reduced` for
    // `reduced_accuracy`. The status follows what the answer passes:
    // * `optimal` stays only if every measure holds;
    // * `optimal`, `reduced_accuracy` and `numerical_error` are `reduced_accuracy` if every
    //   measure is within `tol_reduced` (a breakdown whose best answer holds to it says so:
    //   in the honesty fuzz, problems with no interior on either side, 2026-12-21), and
    //   otherwise `numerical_error` (a NaN fails every test);
    // * the other statuses (limits, infeasibility) say why the solve stopped and stay.
    let measures = [dimacs[0], dimacs[2], dimacs[4].abs(), dimacs[5].abs()];
    let holds = |tols: [f64; 4], cone: f64| {
        measures.iter().zip(tols).all(|(v, t)| *v <= t) && dimacs[1] <= cone && dimacs[3] <= cone
    };
    let optimal_holds = holds(
        [ctx.tol_primal, ctx.tol_dual, ctx.tol_gap, ctx.tol_gap],
        CONE_TOLERANCE,
    );
    let reduced_holds = holds([ctx.tol_reduced; 4], ctx.tol_reduced.max(CONE_TOLERANCE));
    status = match status {
        Status::Optimal if optimal_holds => Status::Optimal,
        Status::Optimal | Status::ReducedAccuracy | Status::NumericalError if reduced_holds => {
            Status::ReducedAccuracy
        }
        Status::Optimal | Status::ReducedAccuracy => Status::NumericalError,
        other => other,
    };
    let solve_seconds = start.elapsed().as_secs_f64();
    phases.other_seconds = (solve_seconds
        - phases.schur_assembly_seconds
        - phases.schur_cholesky_seconds
        - phases.step_length_seconds)
        .max(0.0);
    let info = Info {
        iterations,
        solve_seconds,
        dimacs,
        rel_gap: dimacs[4].abs().max(dimacs[5].abs()),
        rel_primal_infeasibility: dimacs[0],
        rel_dual_infeasibility: dimacs[2],
        mu: meas.mu * ctx.sc.gamma * ctx.sc.beta,
        schur_fallbacks: fallbacks,
        phases,
        warm_started: false,
        extended_iterations: 0,
        parallel: false,
        recession: None,
    };
    Solution {
        status,
        x: xs,
        primal_slack,
        dual,
        primal_objective: if primal_objective.is_finite() {
            primal_objective
        } else {
            meas.user_pobj
        },
        dual_objective: if dual_objective.is_finite() {
            dual_objective
        } else {
            meas.user_dobj
        },
        info,
        certificate,
        warm_start: None,
    }
}

/// The iterate `(X, y, Z)` of the standard form in the user's units:
/// `x = β s ∘ x̃` (`x̃ = −y`), primal slack `β D⁻¹ Z D⁻¹`, dual `Y = γ D X D`.
fn to_user(sc: &Scaling, x: &[BlockValue], y: &[f64], z: &[BlockValue]) -> WarmStart {
    let xs = user_x(sc, y);
    let primal_slack = congruence(sc, z, &|a, b| sc.beta / (a * b));
    let dual = congruence(sc, x, &|a, b| sc.gamma * a * b);
    WarmStart {
        x: xs,
        primal_slack,
        dual,
    }
}

/// The user's `x = β s ∘ x̃` (`x̃ = −y`) of the standard form's `y`.
fn user_x(sc: &Scaling, y: &[f64]) -> Vec<f64> {
    y.iter()
        .zip(&sc.s)
        .map(|(yi, si)| -sc.beta * si * yi)
        .collect()
}

/// The inverse of [`to_user`] for a warm start, if it is an interior point after the
/// mapping (every block passes a Cholesky factorisation); `None` otherwise.
fn from_user(sc: &Scaling, w: &WarmStart) -> Option<(Blocks, Vec<f64>, Blocks)> {
    let y: Vec<f64> =
        w.x.iter()
            .zip(&sc.s)
            .map(|(xi, si)| -xi / (sc.beta * si))
            .collect();
    // Symmetrised (the caller's blocks may carry rounding asymmetries; `solve_from` rejects
    // larger ones).
    let mut z = congruence(sc, &w.primal_slack.blocks, &|a, b| a * b / sc.beta).blocks;
    let mut x = congruence(sc, &w.dual.blocks, &|a, b| 1.0 / (sc.gamma * a * b)).blocks;
    sym_in_place(&mut z);
    sym_in_place(&mut x);
    let interior = |blocks: &[BlockValue]| {
        blocks.iter().all(|b| match b {
            BlockValue::Dense(g) => crate::linalg::is_positive_definite(g.as_ref()),
            BlockValue::Diag(d) => d.iter().all(|v| *v > 0.0),
        })
    };
    let finite = y.iter().all(|v| v.is_finite());
    (finite && interior(&x) && interior(&z)).then_some((x, y, z))
}

/// `(D M D)ᵢⱼ = Mᵢⱼ f(dᵢ, dⱼ)` for every block, with the scaling's diagonal `D`.
fn congruence(sc: &Scaling, blocks: &[BlockValue], f: &dyn Fn(f64, f64) -> f64) -> BlockMatrix {
    BlockMatrix {
        blocks: blocks
            .iter()
            .zip(&sc.d)
            .map(|(b, d)| match b {
                BlockValue::Dense(g) => {
                    BlockValue::Dense(Mat::from_fn(g.nrows(), g.ncols(), |i, j| {
                        g[(i, j)] * f(d[i], d[j])
                    }))
                }
                BlockValue::Diag(v) => {
                    BlockValue::Diag(v.iter().zip(d).map(|(a, di)| a * f(*di, *di)).collect())
                }
            })
            .collect(),
    }
}

/// `max(0, −λmin)` over the blocks, taken as 0 for a block of order 3 or more whose
/// Cholesky factorisation succeeds (which, unlike an eigenvalue computation, is exact under
/// the power-of-two diagonal scalings used here, so badly scaled blocks are judged fairly);
/// blocks of order 2 get their closed-form `λmin`, accurate to its own last places
/// ([`crate::linalg::min_eigenvalue`]), which is as fair to a badly scaled block.
fn psd_violation(a: &BlockMatrix) -> f64 {
    a.blocks
        .iter()
        .map(|b| match b {
            // Order 1 and 2 in closed form (no factorisation, no allocation); a NaN
            // eigenvalue is an infinite violation, not none (`f64::max` drops NaN).
            BlockValue::Dense(g) => {
                if g.nrows() > 2 && crate::linalg::is_positive_definite(g.as_ref()) {
                    0.0
                } else {
                    let lmin = crate::linalg::min_eigenvalue(g.as_ref());
                    if lmin.is_nan() {
                        f64::INFINITY
                    } else {
                        (-lmin).max(0.0)
                    }
                }
            }
            BlockValue::Diag(d) => d.iter().fold(0.0f64, |acc, v| acc.max(-v)),
        })
        .fold(0.0, f64::max)
}

/// Fraction of the way to the boundary that a step goes (SDPT3's `0.9 + 0.09 α`, with α
/// the predictor's step).
fn step_fraction(alpha_pred: f64) -> f64 {
    0.9 + 0.09 * alpha_pred
}

/// The largest of `α, 0.8 α, 0.8² α, …` (six tries, else 0) with `A + α ΔA` positive
/// definite by Cholesky (`f`'s factor is overwritten; `tmp` holds the trial point).
fn step_inside(
    a: &[BlockValue],
    da: &[BlockValue],
    mut alpha: f64,
    f: &mut Factor,
    ws: &mut Workspace,
    tmp: &mut Blocks,
    parallel: bool,
) -> f64 {
    for _ in 0..6 {
        axpy_into(tmp, a, alpha, da);
        if f.factor(tmp, None, ws, parallel) {
            return alpha;
        }
        alpha *= 0.8;
    }
    0.0
}

/// One or two steps of the projection of `X` onto `𝒜(X) = b` in the metric of `X`
/// (see the call site). Uses the Schur buffers (the Newton system is solved by then), the
/// factor buffer of `X` and `trial` as scratch.
#[allow(clippy::too_many_arguments)]
fn project_primal(
    sf: &StdForm,
    x: &mut Blocks,
    parallel: bool,
    schur: &mut SchurFactor,
    fx: &mut Factor,
    ws: &mut Workspace,
    bufs: &mut DirBuffers,
    trial: &mut Blocks,
) {
    schur::assemble(sf, x, x, parallel, &mut schur.m, &mut schur.scratch);
    let mut fallbacks = 0;
    if !schur.factor(&mut fallbacks) || !fx.factor(x, None, ws, parallel) {
        return;
    }
    // `fx` holds the factor of `x` throughout (an accepted trial passed its own).
    for _ in 0..2 {
        op_a_into(sf, x, &mut bufs.ah);
        let rp: Vec<f64> = sf.b.iter().zip(&bufs.ah).map(|(b, a)| b - a).collect();
        let u = schur.solve(&rp, &mut bufs.sb);
        op_at_into(sf, &u, &mut bufs.aty);
        triple_blocks(&mut bufs.base, x, &bufs.aty, x, &mut bufs.tmp2, parallel);
        sym_in_place(&mut bufs.base);
        let t = (0.5 * max_step(x, fx, &bufs.base, 2.0, ws, StepUse::Taken)).min(1.0);
        if !(t > 0.0) {
            return;
        }
        axpy_into(trial, x, t, &bufs.base);
        let before: f64 = rp.iter().map(|v| v * v).sum();
        op_a_into(sf, trial, &mut bufs.ah);
        let after: f64 =
            sf.b.iter()
                .zip(&bufs.ah)
                .map(|(b, a)| (b - a).powi(2))
                .sum();
        if !(after < before) || !fx.factor(trial, None, ws, parallel) {
            return;
        }
        std::mem::swap(x, trial);
        if t < 1.0 {
            return;
        }
    }
}

/// Scratch of the Newton direction (and of the primal projection).
struct DirBuffers {
    base: Blocks,
    tmp: Blocks,
    /// The products' scratch ([`triple_blocks`]), one matrix per block order.
    tmp2: OrderScratch,
    aty: Blocks,
    ah: Vec<f64>,
    sb: SolveBufs,
    /// `R_p − 𝒜(ΔX)` of the last direction, after its refinement.
    residual: Vec<f64>,
    /// The refinement's trial residual.
    trial: Vec<f64>,
}

impl DirBuffers {
    fn new(like: &[BlockValue], m: usize) -> Self {
        DirBuffers {
            base: zeros_like(like),
            tmp: zeros_like(like),
            tmp2: OrderScratch::new(like),
            aty: zeros_like(like),
            ah: vec![0.0; m],
            sb: SolveBufs::new(m),
            residual: vec![0.0; m],
            trial: vec![0.0; m],
        }
    }
}

/// The data of one iteration's Newton systems (predictor and corrector share them).
struct Direction<'a> {
    red: &'a StdForm,
    x: &'a [BlockValue],
    w: &'a [BlockValue],
    rd: &'a [BlockValue],
    xrdw: &'a [BlockValue],
    rp_red: &'a [f64],
    norm_b: f64,
    /// The refinement stops once `‖𝒜(ΔX) − R_p‖ ≤ refine_floor (1 + ‖b‖)`.
    refine_floor: f64,
    /// Refinement passes at most.
    passes: usize,
    schur: &'a SchurFactor,
    parallel: bool,
}

impl Direction<'_> {
    /// The HKM direction for target `σμ` and second-order term `corr = ΔXa ΔZa W`: writes
    /// `ΔX` (symmetrised) and `ΔZ`, returns `Δy`.
    fn solve(
        &self,
        sigma_mu: f64,
        corr: Option<&[BlockValue]>,
        b: &mut DirBuffers,
        dx: &mut [BlockValue],
        dz: &mut [BlockValue],
    ) -> Vec<f64> {
        let red = self.red;
        // H = σμ W − X Rd W − ΔXa ΔZa W
        scale_sub_into(&mut b.base, sigma_mu, self.w, self.xrdw, corr);
        op_a_into(red, &b.base, &mut b.ah);
        let rhs: Vec<f64> = red.b.iter().zip(&b.ah).map(|(b, a)| b - a).collect();
        let mut dy = self.schur.solve(&rhs, &mut b.sb);
        // ΔX = sym(σμ W − X − corr − X ΔZ W), with ΔZ = Rd − 𝒜*(Δy).
        scale_sub_into(&mut b.base, sigma_mu, self.w, self.x, corr);
        let rp_norm = norm2(self.rp_red);
        op_at_into(red, &dy, &mut b.aty);
        sub_into(dz, self.rd, &b.aty);
        x_dz_w_blocks(
            &mut b.tmp,
            red,
            self.x,
            dz,
            &b.aty,
            self.xrdw,
            self.w,
            &mut b.tmp2,
            self.parallel,
        );
        sub_into(dx, &b.base, &b.tmp);
        // Refinement through the operators themselves: the residual r = R_p − 𝒜(ΔX) is
        // what becomes primal infeasibility. It is removed by preconditioned conjugate
        // gradients on M δ = r, with M applied through the operators (v ↦ 𝒜(X 𝒜*(v) W):
        // symmetric positive definite) and the Schur factor as preconditioner, at most
        // `passes` steps, none once ‖r‖ is below `refine_floor` (relative to 1 + ‖b‖), where
        // it no longer matters to the tolerances. Each step adds its correction to Δy and its
        // images to ΔZ (−𝒜*(δ)) and ΔX (+X 𝒜*(δ) W) instead of recomputing `X ΔZ W`: that
        // product's rounding, ε ‖X‖ ‖ΔZ‖ ‖W‖, is the floor of a recomputed ΔX (Theorem 1
        // near its optimum: ‖r‖ stayed at 6e-6 through six passes of the refinement that
        // recomputed it, and a step then lost primal feasibility), while a correction's own
        // rounding shrinks with it. Near the optimum the Schur factor is inaccurate (the
        // plain iteration δ = M̃⁻¹ r converged by 0.45 per pass on Theorem 1 and diverged
        // tenfold per pass on gpp100); conjugate gradients converge faster, and a step that
        // does not lower ‖r‖ is undone and ends the refinement.
        op_a_into(red, dx, &mut b.ah);
        for ((r, p), a) in b.residual.iter_mut().zip(self.rp_red).zip(&b.ah) {
            *r = p - a;
        }
        let mut rn = norm2(&b.residual);
        let converged = |rn: f64| {
            !(rn > 1e-15 * (1.0 + self.norm_b + rp_norm)
                && rn > self.refine_floor * (1.0 + self.norm_b))
        };
        if !converged(rn) {
            let mut z = self.schur.solve(&b.residual, &mut b.sb);
            let mut p = z.clone();
            let mut rz = dot(&b.residual, &z);
            for _ in 0..self.passes {
                // q = M p; the images of p kept for the update.
                op_at_into(red, &p, &mut b.aty);
                triple_pattern_blocks(
                    &mut b.tmp,
                    red,
                    self.x,
                    &b.aty,
                    self.w,
                    PatternOf::Constraints,
                    &mut b.tmp2,
                    self.parallel,
                );
                op_a_into(red, &b.tmp, &mut b.ah);
                let alpha = rz / dot(&p, &b.ah);
                if !(alpha.is_finite() && alpha > 0.0) {
                    break;
                }
                dy.iter_mut().zip(&p).for_each(|(a, p)| *a += alpha * p);
                axpy_in_place(dz, -alpha, &b.aty);
                axpy_in_place(dx, alpha, &b.tmp);
                // The true residual, not the recurrence's.
                op_a_into(red, dx, &mut b.ah);
                for ((r, p), a) in b.trial.iter_mut().zip(self.rp_red).zip(&b.ah) {
                    *r = p - a;
                }
                let rn_new = norm2(&b.trial);
                if !(rn_new < rn) {
                    dy.iter_mut().zip(&p).for_each(|(a, p)| *a -= alpha * p);
                    axpy_in_place(dz, alpha, &b.aty);
                    axpy_in_place(dx, -alpha, &b.tmp);
                    break;
                }
                std::mem::swap(&mut b.residual, &mut b.trial);
                rn = rn_new;
                if converged(rn) {
                    break;
                }
                z = self.schur.solve(&b.residual, &mut b.sb);
                let rz_new = dot(&b.residual, &z);
                let beta = rz_new / rz;
                rz = rz_new;
                p.iter_mut().zip(&z).for_each(|(p, z)| *p = z + beta * *p);
            }
        }
        sym_in_place(dx);
        dy
    }
}

/// A dual infeasibility certificate from the constraints left out as dependent: if
/// `F_k = Σ_j λ_j F_j` over the kept `j` (checked in the user's units, by the Gram matrix of
/// the unscaled data) but `c_k ≠ Σ_j λ_j c_j`, no `Y` satisfies `⟨Fᵢ,Y⟩ = cᵢ`, and
/// `x = (e_k − Σ_j λ_j e_j) / −(c_k − Σ_j λ_j c_j)` has `Σ xᵢFᵢ = 0 ⪰ 0` and `cᵀx = −1`.
/// This covers a variable that appears in no constraint (`F_k = 0`) but has a cost.
fn dependent_certificate(
    problem: &Problem,
    keep: &[usize],
    settings: &Settings,
) -> Option<Certificate> {
    let m = problem.num_vars();
    let user = StdForm::new(problem, &Scaling::identity(problem));
    let g = gram(&user);
    let r = keep.len();
    let gk = Mat::<f64>::from_fn(r, r, |a, b| g[(keep[a], keep[b])]);
    let llt = if r > 0 {
        Some(gk.llt(Side::Lower).ok()?)
    } else {
        None
    };
    // How well the kept constraints determine the coefficients λ: a lower estimate of their
    // condition number from the Cholesky factor of their Gram matrix (its diagonal's spread,
    // the square root of the Gram matrix's). λ, and with it `c_k − Σ λⱼ cⱼ`, is known only
    // to about ε times this; an inconsistency below that cannot be told from rounding.
    let kappa = llt.as_ref().map_or(1.0, |l| {
        let d = l.L().diagonal();
        let (lo, hi) = (0..r).fold((f64::INFINITY, 0.0f64), |(lo, hi), i| {
            let v = d[i].abs();
            (lo.min(v), hi.max(v))
        });
        if lo > 0.0 {
            hi / lo
        } else {
            f64::INFINITY
        }
    });
    let consistency_tolerance = 1e-8f64.max(1e3 * f64::EPSILON * kappa);
    let c = problem.c();
    for k in (0..m).filter(|k| keep.binary_search(k).is_err()) {
        let mut lambda: Vec<f64> = match &llt {
            Some(l) => {
                use faer::linalg::solvers::Solve;
                let rhs = Mat::<f64>::from_fn(r, 1, |a, _| g[(keep[a], k)]);
                let sol = l.solve(&rhs);
                (0..r).map(|a| sol[(a, 0)]).collect()
            }
            None => Vec::new(),
        };
        // Refined against the data itself: the Gram matrix squares the conditioning, and on
        // badly scaled constraint sets its λ missed by enough (1e-6 relative) to call a
        // consistent dependent constraint inconsistent, and a dual-feasible problem dual
        // infeasible (found by a probe with random problems of known answer, 2026-12-20).
        // Each pass solves the normal equations for the residual `F_k − Σ λⱼ Fⱼ` formed from
        // the entries (semi-normal equations with refinement).
        if let Some(l) = &llt {
            use faer::linalg::solvers::Solve;
            for _ in 0..DEPENDENT_REFINEMENTS {
                let mut x = vec![0.0; m];
                x[k] = 1.0;
                for (lj, &j) in lambda.iter().zip(keep) {
                    x[j] = -lj;
                }
                let residual = crate::solution::combination(problem, &x, 0.0);
                let rhs =
                    Mat::<f64>::from_fn(r, 1, |a, _| residual.inner_with(problem, keep[a] + 1));
                let step = l.solve(&rhs);
                for (a, lj) in lambda.iter_mut().enumerate() {
                    *lj += step[(a, 0)];
                }
            }
        }
        let gkk = g[(k, k)];
        let fit: f64 = lambda.iter().zip(keep).map(|(l, &j)| l * g[(j, k)]).sum();
        if !(gkk - fit <= 1e-10 * gkk) {
            continue; // not (numerically) dependent after all
        }
        let delta = c[k] - lambda.iter().zip(keep).map(|(l, &j)| l * c[j]).sum::<f64>();
        // The scale of `c` the combination reads: |c_k| and ‖λ‖₁ times the largest kept
        // |cⱼ|, not Σ |λⱼ cⱼ|. A coefficient that is rounding noise (1e-60 on a constraint
        // that is not in the combination) otherwise set the scale alone when the others'
        // cⱼ were 0, and made `F₂ = F₁` with c₁ = c₂ = 0 "inconsistent" (a probe: 243 of
        // 6,659 dual-feasible problems declared dual infeasible at iteration 0).
        let c_kept = keep.iter().map(|&j| c[j].abs()).fold(0.0f64, f64::max);
        let size = c[k].abs() + lambda.iter().map(|l| l.abs()).sum::<f64>() * c_kept;
        if !(delta.abs() > consistency_tolerance * size.max(f64::MIN_POSITIVE)) {
            continue; // consistent (or not decidable): the constraint is merely redundant
        }
        let mut x = vec![0.0; m];
        x[k] = 1.0;
        for (l, &j) in lambda.iter().zip(keep) {
            x[j] -= l;
        }
        // And the dependence must hold in the data to rounding: `F_k − Σ λⱼ Fⱼ` against the
        // terms summed (the pivoted Cholesky's threshold lets a constraint independent at
        // 1e-6 through).
        let residual = crate::solution::combination(problem, &x, 0.0).norm_fro();
        let terms: f64 = x
            .iter()
            .enumerate()
            .filter(|(_, v)| **v != 0.0)
            .map(|(i, v)| v.abs() * crate::solution::entry_norm(problem, i + 1))
            .sum();
        if !(residual <= DEPENDENCE_EXACT * terms) {
            continue;
        }
        for v in &mut x {
            *v /= -delta;
        }
        let cert = Certificate::DualInfeasible { x };
        if cert.violation(problem) <= settings.tol_infeasible {
            return Some(cert);
        }
    }
    None
}

/// How exactly `F_k = Σ λⱼ Fⱼ` must hold in [`dependent_certificate`] for an inconsistent
/// `c_k` to make a certificate: the Frobenius norm of the difference against
/// `‖F_k‖ + Σ |λⱼ| ‖Fⱼ‖` (a few hundred roundings).
const DEPENDENCE_EXACT: f64 = 1e-13;

/// Refinement passes of a dependent constraint's coefficients in [`dependent_certificate`].
const DEPENDENT_REFINEMENTS: usize = 3;

/// The largest `m` for which [`independent_constraints_until`] forms the Gram matrix.
const GRAM_MAX_M: usize = 3000;

/// The constraints kept for the Newton systems: an independent subset found by a pivoted
/// Cholesky factorisation of the Gram matrix `Gᵢⱼ = ⟨Aᵢ,Aⱼ⟩` (a pivot below `1e-12` of the
/// largest counts as dependent), in their original order. All of them when `m` is large
/// (the Gram matrix would cost more than the solve) or nothing is dependent. `plan`: the
/// Gram plan of `sf`'s structure, if one is kept ([`SetupCache`]).
#[cfg(test)]
fn independent_constraints(sf: &StdForm, plan: Option<&GramPlan>) -> Vec<usize> {
    match independent_constraints_until(sf, plan, &mut Clock::none()) {
        Some(keep) => keep,
        None => unreachable!("a clock without a deadline never passes"),
    }
}

/// [`independent_constraints_until`], or `None` as soon as `clock` has passed (while the Gram
/// plan is made, once per block).
fn independent_constraints_until(
    sf: &StdForm,
    plan: Option<&GramPlan>,
    clock: &mut Clock,
) -> Option<Vec<usize>> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt_pivoting::factor as piv;
    let m = sf.m;
    let all: Vec<usize> = (0..m).collect();
    if m == 0 || m > GRAM_MAX_M {
        return Some(all);
    }
    let built;
    let plan = match plan {
        Some(plan) => plan,
        None => {
            built = GramPlan::of_until(sf, clock)?;
            &built
        }
    };
    if plan.independent_by_structure(sf) {
        return Some(all);
    }
    let mut g = plan.gram(sf);
    let dmax = (0..m).map(|i| g[(i, i)]).fold(0.0f64, f64::max);
    if !(dmax > 0.0) {
        return Some(all);
    }
    let mut perm = vec![0usize; m];
    let mut perm_inv = vec![0usize; m];
    let mut buf = MemBuffer::new(piv::cholesky_in_place_scratch::<usize, f64>(
        m,
        faer::Par::Seq,
        Default::default(),
    ));
    let Ok((info, _)) = piv::cholesky_in_place(
        g.as_mut(),
        &mut perm,
        &mut perm_inv,
        faer::Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    ) else {
        return Some(all);
    };
    let rank = (0..info.rank)
        .take_while(|&k| g[(k, k)] * g[(k, k)] > 1e-12 * dmax)
        .count();
    if rank == m {
        return Some(all);
    }
    let mut keep: Vec<usize> = perm[..rank].to_vec();
    keep.sort_unstable();
    Some(keep)
}

/// The Gram matrix `Gᵢⱼ = ⟨Aᵢ, Aⱼ⟩` of `sf`'s constraints (see [`GramPlan`]).
fn gram(sf: &StdForm) -> Mat<f64> {
    GramPlan::of(sf).gram(sf)
}

/// How [`gram`] forms the Gram matrix of a standard form, block by block, from the positions
/// of the nonzeros alone: from the list of constraints at each matrix position when those
/// lists are short (sparse data), else as `ÂᵀÂ` with `Â` the dense (positions × constraints)
/// coefficient matrix; off-diagonal positions count twice (weight `√2`). Kept by a
/// [`SetupCache`] with the standard form, it saves the position map (a hash of every
/// nonzero) and the lists of every re-solve.
#[derive(Clone, Debug)]
pub(crate) struct GramPlan {
    blocks: Vec<GramBlock>,
    /// The entries that are alone at their position in their block, as `(var, block, k, t)`:
    /// the entry `upper[t]` of the block's `cons[k]`, of variable `var` (see
    /// [`GramPlan::independent_by_structure`]).
    alone: Vec<(usize, usize, usize, usize)>,
}

/// One block of a [`GramPlan`].
#[derive(Clone, Debug)]
enum GramBlock {
    /// The constraints at each position `p` (numbered in order of first appearance) are
    /// `items[starts[p]..starts[p + 1]]`: `(var, k, t, w)`, the entry `upper[t]` of
    /// `cons[k]`, of variable `var`, with weight `w`.
    Lists {
        starts: Vec<usize>,
        items: Vec<(usize, usize, usize, f64)>,
    },
    /// `Â` has `npos` rows; the entry `upper[t]` of `cons[k]` is in row `row[k][t]`.
    Dense { npos: usize, row: Vec<Vec<usize>> },
}

/// The weight of position `(a, b)` in the Gram matrix: off-diagonal ones count twice.
fn gram_weight(a: usize, b: usize) -> f64 {
    if a == b {
        1.0
    } else {
        std::f64::consts::SQRT_2
    }
}

impl GramPlan {
    /// The plan of `sf`'s structure.
    fn of(sf: &StdForm) -> Self {
        match Self::of_until(sf, &mut Clock::none()) {
            Some(plan) => plan,
            None => unreachable!("a clock without a deadline never passes"),
        }
    }

    /// [`GramPlan::of`], or `None` as soon as `clock` has passed (read once per block).
    fn of_until(sf: &StdForm, clock: &mut Clock) -> Option<Self> {
        let mut alone = Vec::new();
        let mut blocks = Vec::with_capacity(sf.blocks.len());
        for (blk, bd) in sf.blocks.iter().enumerate() {
            if clock.passed() {
                return None;
            }
            blocks.push({
                let mut pos = crate::stdform::PairMap::<usize>::default();
                let mut at: Vec<Vec<(usize, usize, usize, f64)>> = Vec::new();
                for (k, cb) in bd.cons.iter().enumerate() {
                    for (t, &(a, b, _)) in cb.upper.iter().enumerate() {
                        let next = pos.len();
                        let p = *pos.entry((a, b)).or_insert(next);
                        if p == at.len() {
                            at.push(Vec::new());
                        }
                        at[p].push((cb.var, k, t, gram_weight(a, b)));
                    }
                }
                alone.extend(
                    at.iter()
                        .filter(|l| l.len() == 1)
                        .map(|l| (l[0].0, blk, l[0].1, l[0].2)),
                );
                let sparse_cost: f64 = at.iter().map(|l| (l.len() * l.len()) as f64).sum();
                let dense_cost = (at.len() * bd.cons.len() * bd.cons.len()) as f64;
                if sparse_cost <= 0.2 * dense_cost {
                    let mut starts = Vec::with_capacity(at.len() + 1);
                    starts.push(0);
                    let mut items = Vec::new();
                    for list in at {
                        items.extend(list);
                        starts.push(items.len());
                    }
                    GramBlock::Lists { starts, items }
                } else {
                    let row = bd
                        .cons
                        .iter()
                        .map(|cb| cb.upper.iter().map(|&(a, b, _)| pos[&(a, b)]).collect())
                        .collect();
                    GramBlock::Dense {
                        npos: at.len(),
                        row,
                    }
                }
            });
        }
        Some(GramPlan { blocks, alone })
    }

    /// Whether every constraint of `sf` (whose structure the plan was made for) is
    /// independent of the others by its sparsity alone: it has an entry at a position where
    /// no other constraint has one, large enough that the pivoted Cholesky factorisation of
    /// the Gram matrix in [`independent_constraints_until`] would keep it. `Aᵢ`'s distance to the
    /// span of the others is then at least that entry (weighted as in the Gram matrix), so
    /// every pivot passes the rank test `L²ₖₖ > 1e-12 max ‖Aᵢ‖²`; the entry is asked to pass
    /// it 100 times over (1e-10), so that rounding cannot decide. The Gram matrix (theta2:
    /// 498 × 498, 3 ms of a 41 ms solve) is then not formed. Values are read now, not when
    /// the plan was made: a re-solve may have new data.
    fn independent_by_structure(&self, sf: &StdForm) -> bool {
        let m = sf.m;
        let mut norm2 = vec![0.0f64; m];
        for bd in &sf.blocks {
            for cb in &bd.cons {
                norm2[cb.var] += cb
                    .upper
                    .iter()
                    .map(|&(a, b, v)| (gram_weight(a, b) * v).powi(2))
                    .sum::<f64>();
            }
        }
        let dmax = norm2.iter().copied().fold(0.0f64, f64::max);
        if !(dmax > 0.0 && dmax.is_finite()) {
            return false;
        }
        let mut owned = vec![false; m];
        for &(var, blk, k, t) in &self.alone {
            let (a, b, v) = sf.blocks[blk].cons[k].upper[t];
            if (gram_weight(a, b) * v).powi(2) > 1e-10 * dmax {
                owned[var] = true;
            }
        }
        owned.iter().all(|&o| o)
    }

    /// The Gram matrix of `sf`, whose structure the plan was made for.
    fn gram(&self, sf: &StdForm) -> Mat<f64> {
        let m = sf.m;
        let mut g = Mat::<f64>::zeros(m, m);
        let mut values: Vec<(usize, f64)> = Vec::new();
        for (bd, plan) in sf.blocks.iter().zip(&self.blocks) {
            match plan {
                GramBlock::Lists { starts, items } => {
                    values.clear();
                    values.extend(
                        items
                            .iter()
                            .map(|&(var, k, t, w)| (var, w * bd.cons[k].upper[t].2)),
                    );
                    for p in 0..starts.len() - 1 {
                        let list = &values[starts[p]..starts[p + 1]];
                        for &(i, u) in list {
                            for &(j, v) in list {
                                g[(i, j)] += u * v;
                            }
                        }
                    }
                }
                GramBlock::Dense { npos, row } => {
                    let vars: Vec<usize> = bd.cons.iter().map(|c| c.var).collect();
                    let mut ahat = Mat::<f64>::zeros(*npos, vars.len());
                    for (k, (cb, rows)) in bd.cons.iter().zip(row).enumerate() {
                        for (&(a, b, v), &p) in cb.upper.iter().zip(rows) {
                            ahat[(p, k)] += gram_weight(a, b) * v;
                        }
                    }
                    // Sequential: faer's `*` asks for the global parallelism, which starts
                    // rayon's thread pool (about 0.3 ms of a small solve's process; see
                    // `run`'s thread choice).
                    let mut gb = Mat::<f64>::zeros(vars.len(), vars.len());
                    faer::linalg::matmul::matmul(
                        gb.as_mut(),
                        faer::Accum::Replace,
                        ahat.transpose(),
                        ahat.as_ref(),
                        1.0,
                        faer::Par::Seq,
                    );
                    for (p, &i) in vars.iter().enumerate() {
                        for (q, &j) in vars.iter().enumerate() {
                            g[(i, j)] += gb[(p, q)];
                        }
                    }
                }
            }
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ProblemBuilder;

    /// The standard form of `blocks` with constraints given as `(var, block, row, col, value)`.
    fn form(
        blocks: Vec<Block>,
        m: usize,
        entries: &[(usize, usize, usize, usize, f64)],
    ) -> StdForm {
        let mut b = ProblemBuilder::new(blocks, m);
        for i in 0..m {
            b.set_objective(i, 1.0).unwrap();
        }
        for &(var, blk, r, c, v) in entries {
            b.add_entry(var + 1, blk, r, c, v).unwrap();
        }
        let p = b.build().unwrap();
        StdForm::new(&p, &Scaling::identity(&p))
    }

    /// A constraint with an entry where no other constraint has one is independent of them;
    /// when every constraint has one, the Gram matrix is not needed, and the answer is the
    /// one the pivoted Cholesky factorisation gives (all kept). Without such an entry for
    /// every constraint, or with one too small to pass the rank test by a wide margin, the
    /// Gram matrix decides, and a dependent constraint is still dropped.
    #[test]
    fn constraints_with_a_position_of_their_own_are_independent() {
        // The trace X₀₀ + X₁₁ + X₂₂ and X₀₁ (as in theta problems), then a third
        // constraint: X₁₂, which owns its position (and the trace its diagonal: all
        // independent by structure); or twice the trace, dependent, where neither it nor the
        // trace owns a position, so the Gram matrix decides and drops one of the two.
        let trace_and_x01 = [
            (0, 0, 0, 0, 1.0),
            (0, 0, 1, 1, 1.0),
            (0, 0, 2, 2, 1.0),
            (1, 0, 0, 1, 1.0),
        ];
        let x12 = [(2, 0, 1, 2, 1.0)];
        let twice_trace = [(2, 0, 0, 0, 2.0), (2, 0, 1, 1, 2.0), (2, 0, 2, 2, 2.0)];
        for (third, by_structure, kept) in [(&x12[..], true, 3), (&twice_trace[..], false, 2)] {
            let entries: Vec<_> = trace_and_x01.iter().chain(third).copied().collect();
            let sf = form(vec![Block::Psd(3)], 3, &entries);
            let plan = GramPlan::of(&sf);
            assert_eq!(plan.independent_by_structure(&sf), by_structure);
            assert_eq!(independent_constraints(&sf, Some(&plan)).len(), kept);
            // The Gram matrix agrees: positive definite exactly when all are independent.
            assert_eq!(plan.gram(&sf).llt(Side::Lower).is_ok(), kept == 3);
        }
        // Two constraints alike but for an entry of their own each, E₀₀ + s E₂₂ and
        // E₀₀ + s E₁₁: nearly dependent for a small s (the second's distance to the first is
        // about √2 s). At s = 1e-7 the own entries fail the margin ((1e-7)² < 1e-10), so the
        // Gram matrix decides, and its rank test (2e-14 < 1e-12) drops one; at s = 1e-4 the
        // margin holds and both ways keep both.
        for (tiny, kept, by_structure) in [(1e-7, 1, false), (1e-4, 2, true)] {
            let sf = form(
                vec![Block::Psd(3)],
                2,
                &[
                    (0, 0, 0, 0, 1.0),
                    (0, 0, 2, 2, tiny),
                    (1, 0, 0, 0, 1.0),
                    (1, 0, 1, 1, tiny),
                ],
            );
            let plan = GramPlan::of(&sf);
            assert_eq!(plan.independent_by_structure(&sf), by_structure, "{tiny}");
            assert_eq!(
                independent_constraints(&sf, Some(&plan)).len(),
                kept,
                "{tiny}"
            );
            assert_eq!(independent_constraints(&sf, None).len(), kept, "{tiny}");
        }
    }
}
