//! A design sweep for the MIP robot: Algorithm 1 (Theorem 1 → `K`, Theorem 2 → `L`) on the
//! reduced polytope over a grid of input weights `R` and observer-weight scale factors, each
//! design simulated on the nonlinear robot at the nominal parameters.
//!
//! A grid point `(R, v, w)` uses `Q = I₃`, input weight `R`, the observer weights
//! `V = v · diag(0.01, 0.1)` ([`mip::measurement_noise`]) and `W_F = w · [Ê⁻¹B̂u; 0]`
//! ([`mip::noise_weight_factor`], so the noise weight `W_F W_Fᵀ` is scaled by `w²`). The
//! article's design is `R = 1, v = w = 1` ([`ARTICLE_POINT`]).
//!
//! Every point is simulated with the same [`SimConfig`] (same seed, so the same process and
//! measurement noise sequences: the noise is physical and does not depend on the design
//! weights). Theorem 1 depends on `R` only, so it is solved once per `R`; the Theorem 2
//! solves and simulations of all points run in parallel (rayon).
//!
//! `stable_grid` is the robust-stability verdict of the observer closed loop
//! ([`crate::algorithm1::Controller::closed_loop`]) at the vertices, on the 5-point tied grid
//! and on the 3-point independent box grid of the parameter space.
//!
//! The best point ([`best_point`]): among the points with `stable_grid` and
//! `E{u²}` no larger than at the article's design, the one with the smallest `E{θ²}`; i.e.
//! "better regulation of the body angle for no more control effort".

use std::io::Write;
use std::path::{Path, PathBuf};

use faer::Mat;
use plotters::prelude::*;
use rayon::prelude::*;
use thiserror::Error;

use crate::algorithm1::{stability_on, vertex_points, Controller};
use crate::mip;
use crate::model::{Descriptor, ParameterValues};
use crate::plots::{HEIGHT, WIDTH};
use crate::simulate::{
    simulate, DigitalController, Plant, SimConfig, SimError, REDUCED_STATES, SAMPLE_TIME,
    SIGMA2_PHI, SIGMA2_THETA,
};
use crate::theorem1::{theorem1, DesignError, LmiOptions, Theorem1Solution};
use crate::theorem2::theorem2;

/// The article's design point `(R, v_scale, w_scale)`.
pub const ARTICLE_POINT: (f64, f64, f64) = (1.0, 1.0, 1.0);

/// The CSV header written by [`write_csv`].
pub const CSV_HEADER: &str = "R,v_scale,w_scale,trΓ1,trΓ2,E_theta2,E_thetadot2,E_phidot2,E_u2,stable_grid,saturation_fraction";

/// Errors of the sweep.
#[derive(Debug, Error)]
pub enum SweepError {
    /// A design failed outside a grid point (the polytope, a Theorem 1 solve).
    #[error(transparent)]
    Design(#[from] DesignError),
    /// A simulation or model error outside a grid point.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A model error.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// Writing an output failed.
    #[error("writing {path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The grid is empty or a weight is not finite and positive.
    #[error("invalid sweep grid: {0}")]
    Grid(String),
}

/// The grid and simulation settings of a sweep.
#[derive(Debug, Clone)]
pub struct SweepConfig {
    /// Input weights `R`.
    pub r_values: Vec<f64>,
    /// Scale factors on `V`.
    pub v_scales: Vec<f64>,
    /// Scale factors on `W_F`.
    pub w_scales: Vec<f64>,
    /// The simulation of every point.
    pub sim: SimConfig,
    /// Options of the LMI solves.
    pub options: LmiOptions,
}

impl SweepConfig {
    /// `R ∈ {0.5, 1, 2, 5, 10}`, `v ∈ {0.1, 1, 10}`, `w ∈ {0.5, 1, 2}` (45 points), each
    /// simulated for `seconds` with [`SimConfig::mip_default`] and `seed`.
    pub fn default_grid(seconds: f64, seed: u64) -> Self {
        Self {
            r_values: vec![0.5, 1.0, 2.0, 5.0, 10.0],
            v_scales: vec![0.1, 1.0, 10.0],
            w_scales: vec![0.5, 1.0, 2.0],
            sim: SimConfig {
                duration: seconds,
                seed,
                ..SimConfig::mip_default()
            },
            options: LmiOptions::default(),
        }
    }

    /// The grid points `(R, v, w)` in row order (R slowest, w fastest).
    pub fn points(&self) -> Vec<(f64, f64, f64)> {
        let mut out = Vec::new();
        for &r in &self.r_values {
            for &v in &self.v_scales {
                for &w in &self.w_scales {
                    out.push((r, v, w));
                }
            }
        }
        out
    }
}

/// One point of the sweep. A point whose design or simulation failed has NaN traces and
/// moments, `stable_grid = false` and the reason in `error`.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// Input weight `R`.
    pub r: f64,
    /// Scale factor on `V`.
    pub v_scale: f64,
    /// Scale factor on `W_F`.
    pub w_scale: f64,
    /// `tr Γ` of Theorem 1.
    pub tr_gamma1: f64,
    /// `tr Γ` of Theorem 2.
    pub tr_gamma2: f64,
    /// `E{θ²}` (rad²).
    pub e_theta2: f64,
    /// `E{θ̇²}`.
    pub e_thetadot2: f64,
    /// `E{φ̇²}`.
    pub e_phidot2: f64,
    /// `E{u²}` (V²).
    pub e_u2: f64,
    /// Robustly stable at the vertices and on both grids.
    pub stable_grid: bool,
    /// Fraction of samples with a saturated voltage.
    pub saturation_fraction: f64,
    /// Why the point failed, if it did.
    pub error: Option<String>,
}

impl SweepRow {
    fn failed(r: f64, v_scale: f64, w_scale: f64, error: String) -> Self {
        Self {
            r,
            v_scale,
            w_scale,
            tr_gamma1: f64::NAN,
            tr_gamma2: f64::NAN,
            e_theta2: f64::NAN,
            e_thetadot2: f64::NAN,
            e_phidot2: f64::NAN,
            e_u2: f64::NAN,
            stable_grid: false,
            saturation_fraction: f64::NAN,
            error: Some(error),
        }
    }

    /// Whether this is the point `(r, v, w)` (exact comparison of the grid values).
    pub fn is_point(&self, (r, v, w): (f64, f64, f64)) -> bool {
        self.r == r && self.v_scale == v && self.w_scale == w
    }

    /// The CSV line (no newline) in the column order of [`CSV_HEADER`].
    pub fn csv_line(&self) -> String {
        format!(
            "{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{},{}",
            self.r,
            self.v_scale,
            self.w_scale,
            self.tr_gamma1,
            self.tr_gamma2,
            self.e_theta2,
            self.e_thetadot2,
            self.e_phidot2,
            self.e_u2,
            self.stable_grid,
            self.saturation_fraction
        )
    }
}

/// The result of [`run_sweep`].
#[derive(Debug, Clone)]
pub struct SweepResult {
    /// The grid points, in [`SweepConfig::points`] order.
    pub rows: Vec<SweepRow>,
    /// The article's design point ([`ARTICLE_POINT`]); a copy of its grid row when it is on
    /// the grid, else computed separately with the same simulation.
    pub reference: SweepRow,
}

impl SweepResult {
    /// The index in `rows` of the best point by [`best_point`] against the reference.
    pub fn best(&self) -> Option<usize> {
        best_point(&self.rows, self.reference.e_u2)
    }
}

/// The best point: among the rows with `stable_grid` and finite `E{u²} ≤ u2_budget`, the
/// index of the smallest finite `E{θ²}` (ties: the first). `None` when no row qualifies
/// (e.g. a NaN budget).
pub fn best_point(rows: &[SweepRow], u2_budget: f64) -> Option<usize> {
    rows.iter()
        .enumerate()
        .filter(|(_, r)| r.stable_grid && r.e_u2.is_finite() && r.e_u2 <= u2_budget)
        .filter(|(_, r)| r.e_theta2.is_finite())
        .fold(None, |best: Option<(usize, f64)>, (i, r)| match best {
            Some((_, b)) if b <= r.e_theta2 => best,
            _ => Some((i, r.e_theta2)),
        })
        .map(|(i, _)| i)
}

struct Shared {
    poly: crate::model::Polytope,
    c: Mat<f64>,
    v: Mat<f64>,
    w_f: Mat<f64>,
    plant: Plant,
    plants: Vec<(ParameterValues, Descriptor)>,
}

fn evaluate(
    shared: &Shared,
    cfg: &SweepConfig,
    t1: &Result<Theorem1Solution, String>,
    (r, vs, ws): (f64, f64, f64),
) -> SweepRow {
    let t1 = match t1 {
        Ok(t) => t,
        Err(e) => return SweepRow::failed(r, vs, ws, format!("Theorem 1: {e}")),
    };
    let inner = || -> Result<SweepRow, SimError> {
        let v = &shared.v * faer::Scale(vs);
        let w_f = &shared.w_f * faer::Scale(ws);
        let t2 = theorem2(
            shared.poly.vertices(),
            shared.poly.nominal(),
            t1.k.as_ref(),
            shared.c.as_ref(),
            w_f.as_ref(),
            v.as_ref(),
            &cfg.options,
        )?;
        let ctrl = Controller {
            k: t1.k.clone(),
            l: t2.l.clone(),
            nominal: shared.poly.nominal().clone(),
            c: shared.c.clone(),
        };
        let stable = stability_on(&shared.plants, |d| ctrl.closed_loop(d))?.stable();
        let digital = DigitalController::from_algorithm1(
            &ctrl,
            &REDUCED_STATES,
            4,
            &[SIGMA2_THETA, SIGMA2_PHI],
            SAMPLE_TIME,
        )?;
        let run = simulate(&shared.plant, &digital, &cfg.sim)?;
        let m = run.moments.mip_order().ok_or(SimError::Option {
            name: "plant",
            reason: "not the 4-state MIP".into(),
        })?;
        Ok(SweepRow {
            r,
            v_scale: vs,
            w_scale: ws,
            tr_gamma1: t1.trace_gamma,
            tr_gamma2: t2.trace_gamma,
            e_theta2: m[0],
            e_thetadot2: m[1],
            e_phidot2: m[3],
            e_u2: m[4],
            stable_grid: stable,
            saturation_fraction: run.saturated_fraction,
            error: None,
        })
    };
    inner().unwrap_or_else(|e| SweepRow::failed(r, vs, ws, e.to_string()))
}

fn check_grid(cfg: &SweepConfig) -> Result<(), SweepError> {
    for (name, vals) in [
        ("R", &cfg.r_values),
        ("v_scale", &cfg.v_scales),
        ("w_scale", &cfg.w_scales),
    ] {
        if vals.is_empty() {
            return Err(SweepError::Grid(format!("no {name} values")));
        }
        if let Some(x) = vals.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return Err(SweepError::Grid(format!(
                "{name} = {x} is not finite and positive"
            )));
        }
    }
    Ok(())
}

/// Runs the sweep: Theorem 1 once per `R`, then Theorem 2, the stability check and the
/// simulation of every point, in parallel on rayon's global pool. `progress` is called once
/// per finished point (from worker threads). Failed points are kept as rows with
/// [`SweepRow::error`] set.
///
/// # Errors
/// [`SweepError::Grid`] for an empty or invalid grid; model errors building the polytope,
/// the grids or the plant.
pub fn run_sweep(
    cfg: &SweepConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<SweepResult, SweepError> {
    check_grid(cfg)?;
    let poly = mip::polytope_reduced()?;
    let mut plants = vertex_points(&poly);
    plants.extend(poly.grid(5)?);
    plants.extend(poly.grid_independent(3)?);
    let w_f = mip::noise_weight_factor(poly.nominal())?;
    let shared = Shared {
        c: mip::output_matrix(),
        v: mip::measurement_noise(),
        w_f,
        plant: Plant::nonlinear(&mip::MipParameters::table1())?,
        plants,
        poly,
    };
    let mut r_all = cfg.r_values.clone();
    if !r_all.contains(&ARTICLE_POINT.0) {
        r_all.push(ARTICLE_POINT.0);
    }
    let q = Mat::<f64>::identity(3, 3);
    let t1s: Vec<Result<Theorem1Solution, String>> = r_all
        .par_iter()
        .map(|&r| {
            theorem1(
                shared.poly.vertices(),
                q.as_ref(),
                faer::mat![[r]].as_ref(),
                &cfg.options,
            )
            .map_err(|e| e.to_string())
        })
        .collect();
    let t1_for = |r: f64| {
        let i = r_all.iter().position(|&x| x == r).unwrap_or(0);
        &t1s[i]
    };
    let rows: Vec<SweepRow> = cfg
        .points()
        .into_par_iter()
        .map(|p| {
            let row = evaluate(&shared, cfg, t1_for(p.0), p);
            progress();
            row
        })
        .collect();
    let reference = match rows.iter().find(|r| r.is_point(ARTICLE_POINT)) {
        Some(r) => r.clone(),
        None => evaluate(&shared, cfg, t1_for(ARTICLE_POINT.0), ARTICLE_POINT),
    };
    Ok(SweepResult { rows, reference })
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes [`CSV_HEADER`] and one line per row to `path`.
///
/// # Errors
/// [`SweepError::Io`].
pub fn write_csv(path: &Path, rows: &[SweepRow]) -> Result<(), SweepError> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).map_err(|e| io_err(path, e))?);
    writeln!(f, "{CSV_HEADER}").map_err(|e| io_err(path, e))?;
    for r in rows {
        writeln!(f, "{}", r.csv_line()).map_err(|e| io_err(path, e))?;
    }
    f.flush().map_err(|e| io_err(path, e))
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Draws the trade-off `E{θ²}` against `E{u²}` as a PNG at `path`: one colour
/// per `R` (legend when a font is available, see [`crate::plots`]), filled circles for
/// robustly stable points, hollow ones otherwise; the article's design and `best` are ringed
/// (black, green). Points with non-finite or non-positive moments are skipped.
///
/// # Errors
/// [`SweepError::Io`] when no point is plottable or drawing fails.
pub fn write_plot(
    path: &Path,
    result: &SweepResult,
    best: Option<usize>,
) -> Result<(), SweepError> {
    let ok = |r: &SweepRow| {
        r.e_u2.is_finite() && r.e_u2 > 0.0 && r.e_theta2.is_finite() && r.e_theta2 > 0.0
    };
    let pts: Vec<&SweepRow> = result.rows.iter().filter(|r| ok(r)).collect();
    if pts.is_empty() {
        return Err(io_err(path, "no plottable point"));
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for r in &pts {
        x0 = x0.min(r.e_u2);
        x1 = x1.max(r.e_u2);
        y0 = y0.min(r.e_theta2);
        y1 = y1.max(r.e_theta2);
    }
    let (px, py) = (0.08 * (x1 - x0).max(1e-12), 0.08 * (y1 - y0).max(1e-15));
    let (x0, x1, y0, y1) = ((x0 - px).max(0.0), x1 + px, (y0 - py).max(0.0), y1 + py);
    let labelled = crate::plots::font_available();
    let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| io_err(path, e))?;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(15);
    if labelled {
        builder
            .caption(
                "Sweep trade-off: E{θ²} vs E{u²} (Algorithm 1, nonlinear MIP)",
                ("sans-serif", 18),
            )
            .x_label_area_size(40)
            .y_label_area_size(80);
    } else {
        builder.x_label_area_size(5).y_label_area_size(5);
    }
    let mut chart = builder
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| io_err(path, e))?;
    let mut mesh = chart.configure_mesh();
    if labelled {
        mesh.x_desc("E{u²} [V²]").y_desc("E{θ²} [rad²]");
    } else {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.draw().map_err(|e| io_err(path, e))?;
    let mut rs: Vec<f64> = Vec::new();
    for r in &pts {
        if !rs.contains(&r.r) {
            rs.push(r.r);
        }
    }
    for (i, &rv) in rs.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let series = chart
            .draw_series(pts.iter().filter(|p| p.r == rv).map(|p| {
                let style = if p.stable_grid {
                    colour.filled()
                } else {
                    colour.stroke_width(1)
                };
                Circle::new((p.e_u2, p.e_theta2), 4, style)
            }))
            .map_err(|e| io_err(path, e))?;
        if labelled {
            series
                .label(format!("R = {rv}"))
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.filled()));
        }
    }
    let mut rings = vec![(&result.reference, BLACK)];
    if let Some(b) = best.and_then(|b| result.rows.get(b)) {
        rings.push((b, RGBColor(0, 150, 0)));
    }
    for (p, colour) in rings {
        if ok(p) {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (p.e_u2, p.e_theta2),
                    8,
                    colour.stroke_width(2),
                )))
                .map_err(|e| io_err(path, e))?;
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| io_err(path, e))?;
    }
    root.present().map_err(|e| io_err(path, e))?;
    Ok(())
}

/// The files written by [`write_outputs`].
#[derive(Debug, Clone)]
pub struct SweepFiles {
    /// `sweep.csv`.
    pub csv: PathBuf,
    /// `sweep.png`.
    pub png: PathBuf,
}

/// Creates `dir` and writes `sweep.csv` ([`write_csv`]) and `sweep.png` ([`write_plot`]).
///
/// # Errors
/// [`SweepError::Io`].
pub fn write_outputs(dir: &Path, result: &SweepResult) -> Result<SweepFiles, SweepError> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let csv = dir.join("sweep.csv");
    write_csv(&csv, &result.rows)?;
    let png = dir.join("sweep.png");
    write_plot(&png, result, result.best())?;
    Ok(SweepFiles { csv, png })
}
