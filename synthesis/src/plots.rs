//! Plots like the article's Figures 2–4: body angle θ, wheel angle φ and motor voltage V
//! against time for `R = 1, 2, 5`, each with the Algorithm 1 controller (Theorem 1 + Theorem 2
//! on the reduced model) on the nonlinear MIP at the nominal parameters, with process and
//! measurement noise, 10 s at 100 Hz ([`crate::simulate`]).
//!
//! Every figure is written as PNG (800×500, `plotters`' bitmap backend) and SVG.
//!
//! Text (titles, axis labels, legend) needs a TrueType font: the first of `$LMI_PLOT_FONT` and
//! a few usual system paths (DejaVu Sans, Liberation Sans, FreeSans) that exists is used. When
//! none is found the figures are still drawn, with axes, grid and curves but no text, and
//! [`FigureSet::labelled`] is `false`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;
use thiserror::Error;

use crate::mip;
use crate::report::R_VALUES;
use crate::simulate::{
    simulate, DigitalController, Plant, SimConfig, SimError, SimResult, REDUCED_STATES,
    SAMPLE_TIME, SIGMA2_PHI, SIGMA2_THETA,
};
use crate::theorem1::LmiOptions;

/// Errors of the plotting functions.
#[derive(Debug, Error)]
pub enum PlotError {
    /// Designing or simulating failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A design failed.
    #[error(transparent)]
    Design(#[from] crate::theorem1::DesignError),
    /// A model error.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// The output directory could not be created.
    #[error("cannot create {path}: {source}")]
    Io {
        /// The directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Drawing failed.
    #[error("drawing {path}: {message}")]
    Draw {
        /// The file being drawn.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// Nothing to plot.
    #[error("no simulation runs to plot")]
    Empty,
}

/// One simulated run for the figures.
#[derive(Debug, Clone)]
pub struct FigureRun {
    /// The input weight `R` of the design.
    pub r: f64,
    /// The simulation.
    pub result: SimResult,
}

/// The files written by [`figures`].
#[derive(Debug, Clone)]
pub struct FigureSet {
    /// PNG and SVG paths, in the order θ, φ, V (PNG then SVG for each).
    pub files: Vec<PathBuf>,
    /// Whether a font was found (titles, labels and legend drawn).
    pub labelled: bool,
}

/// Figure width in pixels.
pub const WIDTH: u32 = 800;
/// Figure height in pixels.
pub const HEIGHT: u32 = 500;

const FONT_CANDIDATES: [&str; 6] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
    "/Library/Fonts/Arial.ttf",
];

/// Registers a system TrueType font as `sans-serif` once per process (shared by every plot of
/// the crate, e.g. [`crate::sweep`], and by other crates' plots such as the `scaling` binary
/// of the benchmarks crate); `true` when one was found (see the module documentation for the
/// search order).
pub fn font_available() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        let env = std::env::var("LMI_PLOT_FONT").ok();
        let candidates = env.iter().map(String::as_str).chain(FONT_CANDIDATES);
        for path in candidates {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// Simulates the Algorithm 1 controller for every `R` in `r_values` on the nonlinear MIP at
/// the nominal parameters with `cfg` (e.g. [`SimConfig::mip_default`]: 10 s, noise,
/// saturation at 7.4 V).
///
/// # Errors
/// Design or simulation errors.
pub fn article_runs(
    r_values: &[f64],
    options: &LmiOptions,
    cfg: &SimConfig,
) -> Result<Vec<FigureRun>, PlotError> {
    let red = mip::polytope_reduced()?;
    let nominal = red.nominal();
    let c = mip::output_matrix();
    let v = mip::measurement_noise();
    let w_f = mip::noise_weight_factor(nominal)?;
    let q = faer::Mat::<f64>::identity(3, 3);
    let plant = Plant::nonlinear(&mip::MipParameters::table1())?;
    let mut runs = Vec::new();
    for &r in r_values {
        let a1 = crate::algorithm1::algorithm1(
            &red,
            q.as_ref(),
            faer::mat![[r]].as_ref(),
            c.as_ref(),
            w_f.as_ref(),
            v.as_ref(),
            options,
        )?;
        let ctrl = DigitalController::from_algorithm1(
            &a1.controller,
            &REDUCED_STATES,
            4,
            &[SIGMA2_THETA, SIGMA2_PHI],
            SAMPLE_TIME,
        )?;
        runs.push(FigureRun {
            r,
            result: simulate(&plant, &ctrl, cfg)?,
        });
    }
    Ok(runs)
}

struct Series<'a> {
    file_stem: &'a str,
    title: &'a str,
    y_label: &'a str,
    pick: fn(&SimResult) -> &[f64],
}

const SERIES: [Series<'static>; 3] = [
    Series {
        file_stem: "fig2_theta",
        title: "Body angle θ (Algorithm 1, nonlinear MIP, noise)",
        y_label: "θ [rad]",
        pick: SimResult::theta,
    },
    Series {
        file_stem: "fig3_phi",
        title: "Wheel angle φ (Algorithm 1, nonlinear MIP, noise)",
        y_label: "φ [rad]",
        pick: SimResult::phi,
    },
    Series {
        file_stem: "fig4_voltage",
        title: "Motor voltage V (Algorithm 1, nonlinear MIP, noise)",
        y_label: "V [V]",
        pick: SimResult::voltage,
    },
];

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn draw_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    s: &Series<'_>,
    runs: &[FigureRun],
    labelled: bool,
    path: &Path,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let t_max = runs
        .iter()
        .filter_map(|r| r.result.t.last().copied())
        .fold(0.0f64, f64::max)
        .max(SAMPLE_TIME);
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for r in runs {
        for &v in (s.pick)(&r.result) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(draw_err(path, "non-finite data"));
    }
    let pad = 0.05 * (hi - lo).max(1e-12);
    let (lo, hi) = (lo - pad, hi + pad);
    let mut builder = ChartBuilder::on(&root);
    builder.margin(15);
    if labelled {
        builder
            .caption(s.title, ("sans-serif", 20))
            .x_label_area_size(40)
            .y_label_area_size(70);
    } else {
        builder.x_label_area_size(5).y_label_area_size(5);
    }
    let mut chart = builder
        .build_cartesian_2d(0.0..t_max, lo..hi)
        .map_err(|e| draw_err(path, e))?;
    let mut mesh = chart.configure_mesh();
    if labelled {
        mesh.x_desc("t [s]").y_desc(s.y_label);
    } else {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.draw().map_err(|e| draw_err(path, e))?;
    for (i, r) in runs.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let data = r
            .result
            .t
            .iter()
            .copied()
            .zip((s.pick)(&r.result).iter().copied());
        let series = chart
            .draw_series(LineSeries::new(data, colour.stroke_width(1)))
            .map_err(|e| draw_err(path, e))?;
        if labelled {
            series
                .label(format!("R = {}", r.r))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| draw_err(path, e))?;
    }
    root.present().map_err(|e| draw_err(path, e))?;
    Ok(())
}

/// Writes the θ, φ and V figures of `runs` into `dir` (created if needed) as
/// `fig2_theta.{png,svg}`, `fig3_phi.{png,svg}`, `fig4_voltage.{png,svg}`.
///
/// # Errors
/// [`PlotError::Empty`], I/O and drawing errors.
pub fn figures(dir: &Path, runs: &[FigureRun]) -> Result<FigureSet, PlotError> {
    if runs.is_empty() {
        return Err(PlotError::Empty);
    }
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let labelled = font_available();
    let mut files = Vec::new();
    for s in &SERIES {
        let png = dir.join(format!("{}.png", s.file_stem));
        draw(
            BitMapBackend::new(&png, (WIDTH, HEIGHT)).into_drawing_area(),
            s,
            runs,
            labelled,
            &png,
        )?;
        files.push(png);
        let svg = dir.join(format!("{}.svg", s.file_stem));
        draw(
            SVGBackend::new(&svg, (WIDTH, HEIGHT)).into_drawing_area(),
            s,
            runs,
            labelled,
            &svg,
        )?;
        files.push(svg);
    }
    Ok(FigureSet { files, labelled })
}

/// The article's Figures 2–4: [`article_runs`] for `R = 1, 2, 5` with
/// [`SimConfig::mip_default`] (seed `seed`), then [`figures`] into `dir`.
///
/// # Errors
/// As [`article_runs`] and [`figures`].
pub fn article_figures(
    dir: &Path,
    options: &LmiOptions,
    seed: u64,
) -> Result<(FigureSet, Vec<FigureRun>), PlotError> {
    let cfg = SimConfig {
        seed,
        ..SimConfig::mip_default()
    };
    let runs = article_runs(&R_VALUES, options, &cfg)?;
    Ok((figures(dir, &runs)?, runs))
}
