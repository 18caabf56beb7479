//! The main job: the article's Tables 2–5 and the Kalman gain (26) for the MIP robot (spec §7),
//! each number beside the published value with its deviation, plus `tr Γ`, solve times and a
//! robust-stability verdict (closed-loop spectral abscissa at the vertices and on grids of the
//! parameter box — which is evidence, not a proof, since the LMIs are not affine in the
//! parameters, spec §8).
//!
//! All computations use Table 1 in SI units as printed (spec §8: the article's gains match
//! parameters about 17 % off Table 1, so deviations of a few to ~15 % are expected).

use std::fmt::Write as _;
use std::time::{Duration, Instant};

use faer::Mat;
use serde_json::{json, Value};

use crate::algorithm1::{
    stability_on, state_feedback_closed_loop, vertex_points, Controller, StabilityCheck,
};
use crate::analysis::state_feedback_cost;
use crate::mip;
use crate::model::{Descriptor, ParameterValues, Polytope};
use crate::riccati::{care, CareProblem};
use crate::theorem1::{DesignError, LmiOptions, Theorem1};
use crate::theorem2::theorem2;

/// The input weights `R` of Tables 2–5.
pub const R_VALUES: [f64; 3] = [1.0, 2.0, 5.0];

/// Table 2 of the article (Theorem 1, 4 states, Q = I₄), magnitudes, for R = 1, 2, 5.
pub const ARTICLE_TABLE2: [[f64; 4]; 3] = [
    [27.7052, 0.7149, 2.7944, 1.1473],
    [23.6326, 0.5724, 2.3279, 0.9844],
    [19.0008, 0.4020, 1.7968, 0.7967],
];
/// Table 3 (Theorem 1, reduced 3-state model, Q = I₃).
pub const ARTICLE_TABLE3: [[f64; 3]; 3] = [
    [25.7311, 2.5889, 0.9951],
    [21.8617, 2.1416, 0.8547],
    [17.6030, 1.6484, 0.6984],
];
/// Table 4 (Theorem 2 observer gains L, 3×2, row-major).
pub const ARTICLE_TABLE4: [[[f64; 2]; 3]; 3] = [
    [[1.6595, 0.12703], [684.05, 10.488], [1048.8, 24.994]],
    [[1.6162, 0.12056], [681.73, 10.484], [1048.4, 24.469]],
    [[1.5717, 0.11392], [679.54, 10.485], [1048.5, 23.907]],
];
/// Table 5 (nominal LQR, Q = I₃).
pub const ARTICLE_TABLE5: [[f64; 3]; 3] = [
    [34.3765, 3.6098, 1.2607],
    [26.0655, 2.6461, 0.9784],
    [19.1122, 1.8388, 0.7383],
];
/// The Kalman gain (26) of the article.
pub const ARTICLE_LQE: [[f64; 2]; 3] =
    [[1.5228, 0.2696], [611.6569, 95.6262], [956.2624, 162.3013]];

/// Robust-stability evidence for one design.
#[derive(Debug, Clone)]
pub struct Robustness {
    /// At the N vertices.
    pub vertices: StabilityCheck,
    /// On the grid with 5 points per tied parameter group (`5²` points, vertices included).
    pub grid: StabilityCheck,
    /// On the box with every uncertain parameter varied independently (3 points each, `3⁴`).
    pub box_grid: StabilityCheck,
}

impl Robustness {
    /// Stable at every point checked.
    pub fn stable(&self) -> bool {
        self.vertices.stable() && self.grid.stable() && self.box_grid.stable()
    }
}

/// One row of a table: a gain beside the article's.
#[derive(Debug, Clone)]
pub struct Row {
    /// The input weight `R` (NaN for the Kalman gain).
    pub r: f64,
    /// The computed gain (`K` 1×n or `L` n×q).
    pub gain: Mat<f64>,
    /// The article's gain (magnitudes), same shape.
    pub article: Mat<f64>,
    /// `tr Γ` for the LMI designs.
    pub cost_bound: Option<f64>,
    /// SDP status for the LMI designs.
    pub status: Option<sdp_core::Status>,
    /// Solve time (SDP or Riccati).
    pub solve_time: Duration,
    /// Robust-stability evidence.
    pub robustness: Robustness,
    /// For Theorem 1 rows: the actual cost of Lemma 1 (`J = tr(Ωᵀ Ψ Ω)`, Ψ from the
    /// Lyapunov equation, `W = I`) at every vertex and grid point, to check against `tr Γ`.
    pub costs: Option<CostCheck>,
}

/// The largest actual cost `J` of a state-feedback design over the vertices and the grids.
#[derive(Debug, Clone, Copy)]
pub struct CostCheck {
    /// Largest `J` at the vertices.
    pub vertices: f64,
    /// Largest `J` on the tied grid and the box grid.
    pub grid: f64,
}

impl Row {
    /// `100 (|ours| − |article|)/|article|` entrywise (magnitudes: the sign of `u` is a
    /// convention, spec §7).
    pub fn deviation_percent(&self) -> Mat<f64> {
        Mat::from_fn(self.gain.nrows(), self.gain.ncols(), |i, j| {
            let a = self.article[(i, j)].abs();
            100.0 * (self.gain[(i, j)].abs() - a) / a
        })
    }

    /// The largest `|deviation|` in percent.
    pub fn max_abs_deviation_percent(&self) -> f64 {
        let d = self.deviation_percent();
        let mut m = 0.0f64;
        for j in 0..d.ncols() {
            for i in 0..d.nrows() {
                m = m.max(d[(i, j)].abs());
            }
        }
        m
    }
}

/// The whole main-job report.
#[derive(Debug, Clone)]
pub struct MipReport {
    /// Table 2: Theorem 1, 4-state model, Q = I₄.
    pub table2: Vec<Row>,
    /// Table 3: Theorem 1, reduced 3-state model, Q = I₃.
    pub table3: Vec<Row>,
    /// Table 4: Theorem 2 observer for each R with Table 3's K.
    pub table4: Vec<Row>,
    /// Table 5: nominal LQR, Q = I₃.
    pub table5: Vec<Row>,
    /// The nominal Kalman gain (26) (its robustness: LQG loop with Table 5's R = 1 gain).
    pub lqe: Row,
    /// Total wall time.
    pub total_time: Duration,
}

fn to_mat<const C: usize>(rows: &[[f64; C]]) -> Mat<f64> {
    Mat::from_fn(rows.len(), C, |i, j| rows[i][j])
}

struct Grids {
    vertices: Vec<(ParameterValues, Descriptor)>,
    grid: Vec<(ParameterValues, Descriptor)>,
    box_grid: Vec<(ParameterValues, Descriptor)>,
}

impl Grids {
    fn new(poly: &Polytope) -> Result<Self, DesignError> {
        Ok(Self {
            vertices: vertex_points(poly),
            grid: poly.grid(5)?,
            box_grid: poly.grid_independent(3)?,
        })
    }

    fn check<F>(&self, mut f: F) -> Result<Robustness, DesignError>
    where
        F: FnMut(&Descriptor) -> Result<Mat<f64>, DesignError>,
    {
        Ok(Robustness {
            vertices: stability_on(&self.vertices, &mut f)?,
            grid: stability_on(&self.grid, &mut f)?,
            box_grid: stability_on(&self.box_grid, &mut f)?,
        })
    }
}

/// Theorem 1 for `R ∈ {1, 2, 5}` on `poly` with `Q = I`: one lowered model, re-solved per R.
fn theorem1_table(
    poly: &Polytope,
    grids: &Grids,
    article: Mat<f64>,
    options: &LmiOptions,
) -> Result<Vec<Row>, DesignError> {
    let n = poly.nominal().n();
    let q = Mat::<f64>::identity(n, n);
    let mut t1 = Theorem1::new(
        poly.vertices(),
        q.as_ref(),
        Mat::<f64>::identity(1, 1).as_ref(),
        options,
    )?;
    let mut rows = Vec::new();
    for (k, &r) in R_VALUES.iter().enumerate() {
        t1.set_r(faer::mat![[r]].as_ref())?;
        let s = t1.solve()?;
        let robustness = grids.check(|d| state_feedback_closed_loop(d, s.k.as_ref()))?;
        let rm = faer::mat![[r]];
        let worst = |points: &[(ParameterValues, Descriptor)]| -> Result<f64, DesignError> {
            let mut j = 0.0f64;
            for (_, d) in points {
                let c = state_feedback_cost(d, s.k.as_ref(), q.as_ref(), rm.as_ref(), None)?;
                j = j.max(c);
            }
            Ok(j)
        };
        let costs = CostCheck {
            vertices: worst(&grids.vertices)?,
            grid: worst(&grids.grid)?.max(worst(&grids.box_grid)?),
        };
        rows.push(Row {
            r,
            gain: s.k.clone(),
            article: article.as_ref().subrows(k, 1).to_owned(),
            cost_bound: Some(s.trace_gamma),
            status: Some(s.status),
            solve_time: s.solve_time,
            robustness,
            costs: Some(costs),
        });
    }
    Ok(rows)
}

/// Computes Tables 2–5 and the Kalman gain (26) for the MIP (Table 1 in SI units).
///
/// # Errors
/// Any design or model error.
pub fn mip_report(options: &LmiOptions) -> Result<MipReport, DesignError> {
    let t_all = Instant::now();
    let full = mip::polytope_full()?;
    let red = mip::polytope_reduced()?;
    let (gf, gr) = (Grids::new(&full)?, Grids::new(&red)?);

    let table2 = theorem1_table(&full, &gf, to_mat(&ARTICLE_TABLE2), options)?;
    let table3 = theorem1_table(&red, &gr, to_mat(&ARTICLE_TABLE3), options)?;

    // Table 4: Theorem 2 with Table 3's K, C = [0 1 0; 0 0 1], V = diag(0.01, 0.1),
    // W_F = [Ê⁻¹B̂u; 0₃ₓ₁].
    let nominal = red.nominal();
    let c = mip::output_matrix();
    let v = mip::measurement_noise();
    let w_f = mip::noise_weight_factor(nominal)?;
    let mut table4 = Vec::new();
    for (k, row3) in table3.iter().enumerate() {
        let s = theorem2(
            red.vertices(),
            nominal,
            row3.gain.as_ref(),
            c.as_ref(),
            w_f.as_ref(),
            v.as_ref(),
            options,
        )?;
        let ctrl = Controller {
            k: row3.gain.clone(),
            l: s.l.clone(),
            nominal: nominal.clone(),
            c: c.clone(),
        };
        let robustness = gr.check(|d| ctrl.closed_loop(d))?;
        let a = ARTICLE_TABLE4[k];
        table4.push(Row {
            r: row3.r,
            gain: s.l.clone(),
            article: to_mat(&a),
            cost_bound: Some(s.trace_gamma),
            status: Some(s.status),
            solve_time: s.solve_time,
            robustness,
            costs: None,
        });
    }

    // Table 5: nominal LQR (u = K x with K = −G, G = R⁻¹ B̄ᵀ X).
    let ss = nominal.to_state_space()?;
    let q3 = Mat::<f64>::identity(3, 3);
    let mut table5 = Vec::new();
    for (k, &r) in R_VALUES.iter().enumerate() {
        let t0 = Instant::now();
        let rm = faer::mat![[r]];
        let sol =
            CareProblem::new(ss.a.as_ref(), ss.bu.as_ref(), q3.as_ref(), rm.as_ref()).solve()?;
        let solve_time = t0.elapsed();
        let gain = -&sol.g;
        let robustness = gr.check(|d| state_feedback_closed_loop(d, gain.as_ref()))?;
        table5.push(Row {
            r,
            gain,
            article: to_mat(&ARTICLE_TABLE5).as_ref().subrows(k, 1).to_owned(),
            cost_bound: None,
            status: None,
            solve_time,
            robustness,
            costs: None,
        });
    }

    // (26): Kalman–Bucy gain of the nominal model, process noise through Ê⁻¹B̂u (unit
    // intensity), measurement noise V: A Σ + Σ Aᵀ − Σ Cᵀ V⁻¹ C Σ + G Gᵀ = 0, L_e = Σ Cᵀ V⁻¹.
    let t0 = Instant::now();
    let g = &ss.bu;
    let ggt = g * g.transpose();
    let ct = c.transpose().to_owned();
    let at = ss.a.transpose().to_owned();
    let kal = care(at.as_ref(), ct.as_ref(), ggt.as_ref(), v.as_ref())?;
    let l_e = kal.g.transpose().to_owned();
    let solve_time = t0.elapsed();
    // In the paper's convention Ê L (ŷ − y) the Kalman observer is L = −L_e.
    let lqg = Controller {
        k: table5[0].gain.clone(),
        l: -&l_e,
        nominal: nominal.clone(),
        c: c.clone(),
    };
    let robustness = gr.check(|d| lqg.closed_loop(d))?;
    let lqe = Row {
        r: f64::NAN,
        gain: l_e,
        article: to_mat(&ARTICLE_LQE),
        cost_bound: None,
        status: None,
        solve_time,
        robustness,
        costs: None,
    };
    Ok(MipReport {
        table2,
        table3,
        table4,
        table5,
        lqe,
        total_time: t_all.elapsed(),
    })
}

/// `R` as an integer when it is one (`1`, not `1.0`).
fn r_json(r: f64) -> Value {
    if r.fract() == 0.0 && r.abs() < 1e15 {
        json!(r as i64)
    } else {
        json!(r)
    }
}

fn mat_rows(m: &Mat<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn gain_row(m: &Mat<f64>) -> Vec<f64> {
    (0..m.ncols()).map(|j| m[(0, j)]).collect()
}

fn write_rows(out: &mut String, title: &str, rows: &[Row], robust_label: &str) {
    let _ = writeln!(out, "\n{title}");
    for row in rows {
        write_row(out, row, robust_label);
    }
}

fn write_row(out: &mut String, row: &Row, robust_label: &str) {
    let dev = row.deviation_percent();
    if row.r.is_finite() {
        let _ = write!(out, "  R = {}", row.r);
    } else {
        let _ = write!(out, "  L_e");
    }
    if let Some(c) = row.cost_bound {
        let _ = write!(out, "   tr Γ = {c:.6e}");
    }
    if let Some(s) = row.status {
        let _ = write!(out, "   status {s}");
    }
    let _ = writeln!(out, "   time {:.1} ms", row.solve_time.as_secs_f64() * 1e3);
    let _ = writeln!(
        out,
        "    {:>14} {:>14} {:>9}",
        "computed", "article", "dev %"
    );
    for i in 0..row.gain.nrows() {
        for j in 0..row.gain.ncols() {
            let label = if row.gain.nrows() == 1 {
                format!("[{}]", j + 1)
            } else {
                format!("[{},{}]", i + 1, j + 1)
            };
            let _ = writeln!(
                out,
                "    {:>14.6} {:>14.6} {:>+9.2}   {label}",
                row.gain[(i, j)],
                row.article[(i, j)],
                dev[(i, j)]
            );
        }
    }
    let rb = &row.robustness;
    let _ = writeln!(
        out,
        "    {robust_label}: max Re λ = {:+.4e} at the {} vertices, {:+.4e} on the {}-point tied grid, {:+.4e} on the {}-point box grid → {}",
        rb.vertices.max_real_part,
        rb.vertices.points,
        rb.grid.max_real_part,
        rb.grid.points,
        rb.box_grid.max_real_part,
        rb.box_grid.points,
        if rb.stable() { "stable at every point checked" } else { "UNSTABLE somewhere" }
    );
    if let (Some(c), Some(bound)) = (row.costs, row.cost_bound) {
        let _ = writeln!(
            out,
            "    cost J = tr(Ωᵀ Ψ Ω) (Lyapunov): max {:.6e} at the vertices ({}), max {:.6e} on the grids ({})",
            c.vertices,
            if c.vertices <= bound * (1.0 + 1e-6) { "≤ tr Γ" } else { "EXCEEDS tr Γ" },
            c.grid,
            if c.grid <= bound * (1.0 + 1e-6) {
                "≤ tr Γ"
            } else {
                "above tr Γ: the bound is proved only at the vertices"
            }
        );
    }
}

impl MipReport {
    /// The human-readable report.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "MIP robot (Gontijo et al. 2024, §7), Table 1 in SI units as printed; N = 4 vertices \
             (I_b & I_w tied, t_m & C_m tied, ±4 %). Magnitudes compared (the sign of u is a convention); \
             dev % = 100(|computed| − |article|)/|article|."
        );
        let sf = "state feedback E⁻¹(A + Bu K)";
        write_rows(
            &mut out,
            "Table 2 — Theorem 1, 4-state model, Q = I₄: K",
            &self.table2,
            sf,
        );
        write_rows(
            &mut out,
            "Table 3 — Theorem 1, reduced 3-state model, Q = I₃: K",
            &self.table3,
            sf,
        );
        write_rows(
            &mut out,
            "Table 4 — Theorem 2 (§5 as written), K of Table 3, V = diag(0.01, 0.1), W_F = [Ê⁻¹B̂u; 0₃ₓ₁]: L",
            &self.table4,
            "observer-based loop Ē⁻¹(Ã + Ē L̃ C̃)",
        );
        write_rows(
            &mut out,
            "Table 5 — nominal LQR, Q = I₃: K = −R⁻¹B̄ᵀX",
            &self.table5,
            sf,
        );
        let _ = writeln!(
            out,
            "\n(26) — nominal Kalman gain, process noise through Ê⁻¹B̂u, V = diag(0.01, 0.1)"
        );
        write_row(
            &mut out,
            &self.lqe,
            "LQG loop with Table 5's R = 1 gain and L = −L_e",
        );
        let all = self
            .table2
            .iter()
            .chain(&self.table3)
            .chain(&self.table4)
            .chain(&self.table5)
            .chain(std::iter::once(&self.lqe))
            .all(|r| r.robustness.stable());
        let _ = writeln!(
            out,
            "\nRobust stability: {}. The Theorem 1/2 LMIs are not affine in the uncertain parameters \
             (E P Eᵀ, A P Eᵀ), so their holding at the vertices is not a proof for interior points (spec §8); \
             the grids above are numerical evidence only.",
            if all { "every design is stable at the vertices and on both grids" } else { "some design is UNSTABLE at a checked point" }
        );
        let _ = writeln!(
            out,
            "Total time {:.1} ms.",
            self.total_time.as_secs_f64() * 1e3
        );
        out
    }

    /// The JSON object of `lmi mip --json`:
    /// `{"table2": [{"R", "K", "cost_bound"}…], "table3": …, "table4": [{"R", "L", "cost_bound"}…],
    /// "table5": [{"R", "K"}…], "lqe": {"L"}}`.
    pub fn to_json(&self) -> Value {
        let t1 = |rows: &[Row]| -> Value {
            rows.iter()
                .map(|r| json!({"R": r_json(r.r), "K": gain_row(&r.gain), "cost_bound": r.cost_bound}))
                .collect()
        };
        json!({
            "table2": t1(&self.table2),
            "table3": t1(&self.table3),
            "table4": self.table4.iter().map(|r| json!({"R": r_json(r.r), "L": mat_rows(&r.gain), "cost_bound": r.cost_bound})).collect::<Value>(),
            "table5": self.table5.iter().map(|r| json!({"R": r_json(r.r), "K": gain_row(&r.gain)})).collect::<Value>(),
            "lqe": {"L": mat_rows(&self.lqe.gain)},
        })
    }
}
