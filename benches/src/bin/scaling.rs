//! Scaling study: solve time against size for Theorem 1 (random family of
//! [`benchmarks::Theorem1Family`]) and for the SDPLIB control family.
//!
//! ```text
//! cargo run --release -p benchmarks --bin scaling -- [--out DIR] [--repeats K] [--limit S]
//!                                                    [--sdplib DIR] [--quick]
//! ```
//!
//! Sweeps (each point is the median of `K` repeats, default 3):
//! * `n`: Theorem 1 with n = 2, 3, 4, 6, 8, 12, 16, 24, 32, 40 states, N = 1 vertex;
//! * `n_N4`: the same n with N = 4 vertices;
//! * `N`: n = 4 (the MIP size), N = 1, 2, 4, …, 64 vertices;
//! * `N_n8`: n = 8, N = 1, 2, 4, 8, 16;
//! * `control`: SDPLIB control1..control5 (read from `--sdplib`, default `../shared/sdplib`).
//!
//! A sweep stops after the first point whose median wall time exceeds `--limit` seconds
//! (default 60); a repeat longer than the limit ends that point's repeats early. `--quick`
//! keeps the small sizes only (a smoke run of a few seconds).
//!
//! Writes into `DIR` (default `docs/figures` of the workspace): `scaling.csv` (one row per
//! point), `scaling.md` (the markdown tables printed on stdout) and `scaling.png` /
//! `scaling.svg` (log–log plot, one panel per sweep axis, least-squares lines dashed).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use benchmarks::{
    family_from_env, fit_power_law, measure_sdpa, measure_theorem1, sdplib_dir, Measurement,
    PowerFit, ScalingError, Theorem1Family, CONTROL_FAMILY,
};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One measured point of a sweep.
struct Point {
    sweep: &'static str,
    n: usize,
    inputs: usize,
    vertices: usize,
    m: Measurement,
}

/// The points of one sweep, with notes (points left out, why it stopped).
struct Sweep {
    id: &'static str,
    title: String,
    points: Vec<Point>,
    notes: Vec<String>,
}

struct Options {
    out: PathBuf,
    repeats: usize,
    limit: f64,
    sdplib: PathBuf,
    quick: bool,
    family: Theorem1Family,
}

const USAGE: &str =
    "usage: scaling [--out DIR] [--repeats K] [--limit SECONDS] [--sdplib DIR] [--quick]";

fn parse_args() -> Result<Options, String> {
    let mut o = Options {
        out: Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/figures"),
        repeats: 3,
        limit: 60.0,
        sdplib: sdplib_dir(),
        quick: false,
        family: family_from_env().map_err(|e| e.to_string())?,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |name: &str| {
            args.next()
                .ok_or_else(|| format!("{name} needs a value\n{USAGE}"))
        };
        match a.as_str() {
            "--out" => o.out = PathBuf::from(value("--out")?),
            "--sdplib" => o.sdplib = PathBuf::from(value("--sdplib")?),
            "--repeats" => {
                let v = value("--repeats")?;
                o.repeats = v
                    .parse()
                    .ok()
                    .filter(|&k| k >= 1)
                    .ok_or_else(|| format!("--repeats: expected an integer ≥ 1, got {v:?}"))?;
            }
            "--limit" => {
                let v = value("--limit")?;
                o.limit = v
                    .parse()
                    .ok()
                    .filter(|&s: &f64| s > 0.0)
                    .ok_or_else(|| format!("--limit: expected seconds > 0, got {v:?}"))?;
            }
            "--quick" => o.quick = true,
            "-h" | "--help" => return Err(USAGE.into()),
            other => return Err(format!("unknown argument {other:?}\n{USAGE}")),
        }
    }
    Ok(o)
}

fn run_theorem1_sweep(
    id: &'static str,
    title: String,
    sizes: &[(usize, usize)],
    o: &Options,
) -> Result<Sweep, ScalingError> {
    let mut sweep = Sweep {
        id,
        title,
        points: Vec::new(),
        notes: Vec::new(),
    };
    for &(n, vertices) in sizes {
        let inst = o.family.instance(n, vertices)?;
        let m = match measure_theorem1(&inst, o.repeats, Some(o.limit)) {
            Ok(m) => m,
            Err(e @ ScalingError::Design { .. }) => {
                eprintln!("{id:8} {e}");
                sweep.notes.push(format!("{e} (point left out)"));
                continue;
            }
            Err(e) => return Err(e),
        };
        eprintln!(
            "{id:8} {:16} vars {:5} order {:5} iters {:3} {:>16} sdp {:9.4} s wall {:9.4} s",
            m.name,
            m.size.vars,
            m.size.total_order,
            m.iterations,
            m.status.to_string(),
            m.sdp_seconds,
            m.wall_seconds
        );
        let slow = m.wall_seconds > o.limit;
        let name = m.name.clone();
        let wall = m.wall_seconds;
        sweep.points.push(Point {
            sweep: id,
            n,
            inputs: inst.inputs,
            vertices,
            m,
        });
        if slow {
            sweep.notes.push(format!(
                "stopped after {name}: median wall time {wall:.1} s > limit {:.0} s",
                o.limit
            ));
            break;
        }
    }
    Ok(sweep)
}

fn run_control_sweep(o: &Options) -> Result<Sweep, ScalingError> {
    let mut sweep = Sweep {
        id: "control",
        title: "SDPLIB control family".into(),
        points: Vec::new(),
        notes: Vec::new(),
    };
    let names: &[&str] = if o.quick {
        &CONTROL_FAMILY[..2]
    } else {
        &CONTROL_FAMILY
    };
    for name in names {
        let path = o.sdplib.join(format!("{name}.dat-s"));
        if !path.is_file() {
            sweep
                .notes
                .push(format!("{} not found; sweep skipped", path.display()));
            break;
        }
        let m = measure_sdpa(&path, o.repeats, Some(o.limit))?;
        eprintln!(
            "control  {:16} vars {:5} order {:5} iters {:3} {:>16} sdp {:9.4} s wall {:9.4} s",
            m.name,
            m.size.vars,
            m.size.total_order,
            m.iterations,
            m.status.to_string(),
            m.sdp_seconds,
            m.wall_seconds
        );
        let slow = m.wall_seconds > o.limit;
        let wall = m.wall_seconds;
        sweep.points.push(Point {
            sweep: "control",
            n: m.size.total_order,
            inputs: 0,
            vertices: 0,
            m,
        });
        if slow {
            sweep.notes.push(format!(
                "stopped after {name}: median wall time {wall:.1} s > limit {:.0} s",
                o.limit
            ));
            break;
        }
    }
    Ok(sweep)
}

/// The size a sweep varies, as the x of its fit: `n`, `N`, or the block order for `control`.
fn primary_size(p: &Point) -> f64 {
    match p.sweep {
        "N" | "N_n8" => p.vertices as f64,
        _ => p.n as f64,
    }
}

fn primary_name(sweep: &str) -> &'static str {
    match sweep {
        "N" | "N_n8" => "N",
        "control" => "block order",
        _ => "n",
    }
}

struct Fits {
    primary_sdp: Option<PowerFit>,
    primary_wall: Option<PowerFit>,
    vars_sdp: Option<PowerFit>,
    order_sdp: Option<PowerFit>,
    /// Solver time against the primary size over the larger half of the points (size ≥
    /// the sweep's median size), where the small-size overheads matter less.
    tail_sdp: Option<PowerFit>,
}

fn fits(s: &Sweep) -> Fits {
    let x: Vec<f64> = s.points.iter().map(primary_size).collect();
    let vars: Vec<f64> = s.points.iter().map(|p| p.m.size.vars as f64).collect();
    let order: Vec<f64> = s
        .points
        .iter()
        .map(|p| p.m.size.total_order as f64)
        .collect();
    let sdp: Vec<f64> = s.points.iter().map(|p| p.m.sdp_seconds).collect();
    let wall: Vec<f64> = s.points.iter().map(|p| p.m.wall_seconds).collect();
    Fits {
        primary_sdp: fit_power_law(&x, &sdp),
        primary_wall: fit_power_law(&x, &wall),
        vars_sdp: fit_power_law(&vars, &sdp),
        order_sdp: fit_power_law(&order, &sdp),
        tail_sdp: {
            let mid = benchmarks::median(&x);
            let (tx, ty): (Vec<f64>, Vec<f64>) =
                x.iter().zip(&sdp).filter(|(x, _)| **x >= mid).unzip();
            fit_power_law(&tx, &ty)
        },
    }
}

fn fmt_fit(f: Option<PowerFit>) -> String {
    match f {
        Some(f) => format!("{:.2} (R² {:.3})", f.exponent, f.r_squared),
        None => "–".into(),
    }
}

fn csv(sweeps: &[Sweep]) -> String {
    let mut s = String::from(
        "sweep,name,n,inputs,vertices,vars,total_order,max_block,blocks,iterations,status,objective,repeats,sdp_seconds,wall_seconds,build_seconds\n",
    );
    for p in sweeps.iter().flat_map(|s| &s.points) {
        let m = &p.m;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{:.9e},{},{:.6},{:.6},{:.6}",
            p.sweep,
            m.name,
            p.n,
            p.inputs,
            p.vertices,
            m.size.vars,
            m.size.total_order,
            m.size.max_block,
            m.size.blocks,
            m.iterations,
            m.status,
            m.objective,
            m.repeats,
            m.sdp_seconds,
            m.wall_seconds,
            m.build_seconds
        );
    }
    s
}

fn markdown(sweeps: &[Sweep], header: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{header}\n");
    let _ = writeln!(
        s,
        "| sweep | problem | n | m_u | N | vars m | total order | max block | iters | status | solver (s) | wall (s) |"
    );
    let _ = writeln!(
        s,
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|"
    );
    for sw in sweeps {
        for p in &sw.points {
            let m = &p.m;
            let (n, mu, nv) = if p.sweep == "control" {
                ("–".into(), "–".into(), "–".into())
            } else {
                (
                    p.n.to_string(),
                    p.inputs.to_string(),
                    p.vertices.to_string(),
                )
            };
            let _ = writeln!(
                s,
                "| {} | {} | {n} | {mu} | {nv} | {} | {} | {} | {} | {} | {:.4} | {:.4} |",
                p.sweep,
                m.name,
                m.size.vars,
                m.size.total_order,
                m.size.max_block,
                m.iterations,
                m.status,
                m.sdp_seconds,
                m.wall_seconds
            );
        }
    }
    let _ = writeln!(
        s,
        "\nFitted exponents p of time ≈ c·sizeᵖ (least squares on log–log; all points of the sweep, \
         and in the last column only the points with size ≥ the sweep's median size):\n"
    );
    let _ = writeln!(
        s,
        "| sweep | size | p (solver time) | p (wall time) | p in vars m (solver) | p in total order (solver) | p, larger half (solver) |"
    );
    let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|");
    for sw in sweeps {
        let f = fits(sw);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            sw.id,
            primary_name(sw.id),
            fmt_fit(f.primary_sdp),
            fmt_fit(f.primary_wall),
            fmt_fit(f.vars_sdp),
            fmt_fit(f.order_sdp),
            fmt_fit(f.tail_sdp)
        );
    }
    for sw in sweeps {
        for why in &sw.notes {
            let _ = writeln!(s, "\n- sweep `{}` ({}): {why}", sw.id, sw.title);
        }
    }
    s
}

const COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// One panel: the sweeps in `group`, x = their primary size (or vars for control).
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    group: &[&Sweep],
    x_of: fn(&Point) -> f64,
    labelled: bool,
) -> Result<(), String> {
    let pts: Vec<&Point> = group.iter().flat_map(|s| &s.points).collect();
    let pos = |v: f64| v.is_finite() && v > 0.0;
    let xs: Vec<f64> = pts.iter().map(|p| x_of(p)).filter(|v| pos(*v)).collect();
    let ys: Vec<f64> = pts
        .iter()
        .flat_map(|p| [p.m.sdp_seconds, p.m.wall_seconds])
        .filter(|v| pos(*v))
        .collect();
    if xs.is_empty() || ys.is_empty() {
        return Ok(());
    }
    let (x0, x1) = xs
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let (y0, y1) = ys
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let (x0, x1) = (x0 / 1.3, x1 * 1.3);
    let (y0, y1) = (y0 / 2.0, y1 * 2.0);
    let mut builder = ChartBuilder::on(area);
    builder.margin(12);
    if labelled {
        builder
            .caption(title, ("sans-serif", 17))
            .x_label_area_size(40)
            .y_label_area_size(60);
    } else {
        builder.x_label_area_size(5).y_label_area_size(5);
    }
    let mut chart = builder
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(|e| e.to_string())?;
    let mut mesh = chart.configure_mesh();
    if labelled {
        mesh.x_desc(x_label)
            .y_desc("time [s]")
            .light_line_style(WHITE)
            .x_labels(12)
            .y_labels(10)
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_label_formatter(&|v| format!("{v}"));
    } else {
        mesh.x_labels(0).y_labels(0).light_line_style(WHITE);
    }
    mesh.draw().map_err(|e| e.to_string())?;
    for (i, sw) in group.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let data: Vec<(f64, f64, f64)> = sw
            .points
            .iter()
            .map(|p| (x_of(p), p.m.sdp_seconds, p.m.wall_seconds))
            .filter(|(x, s, _)| pos(*x) && pos(*s))
            .collect();
        let series = chart
            .draw_series(
                data.iter()
                    .map(|&(x, s, _)| Circle::new((x, s), 4, colour.filled())),
            )
            .map_err(|e| e.to_string())?;
        let fit = fit_power_law(
            &data.iter().map(|d| d.0).collect::<Vec<_>>(),
            &data.iter().map(|d| d.1).collect::<Vec<_>>(),
        );
        if labelled {
            let label = match fit {
                Some(f) => format!("{} (p = {:.2})", sw.title, f.exponent),
                None => sw.title.clone(),
            };
            series
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.filled()));
        }
        chart
            .draw_series(
                data.iter()
                    .filter(|d| pos(d.2))
                    .map(|&(x, _, w)| Circle::new((x, w), 4, colour.stroke_width(1))),
            )
            .map_err(|e| e.to_string())?;
        if let Some(f) = fit {
            let (a, b) = data
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), d| (a.min(d.0), b.max(d.0)));
            let k = 20;
            let line: Vec<(f64, f64)> = (0..=k)
                .map(|i| {
                    let x = a * (b / a).powf(i as f64 / k as f64);
                    (x, f.coefficient * x.powf(f.exponent))
                })
                .collect();
            chart
                .draw_series(DashedLineSeries::new(line, 6, 4, colour.stroke_width(1)))
                .map_err(|e| e.to_string())?;
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, sweeps: &[Sweep]) -> Result<(), String> {
    let labelled = synthesis::plots::font_available();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((1, 3));
    let pick =
        |ids: &[&str]| -> Vec<&Sweep> { sweeps.iter().filter(|s| ids.contains(&s.id)).collect() };
    panel(
        &areas[0],
        "Theorem 1: time vs states n",
        "n (states)",
        &pick(&["n", "n_N4"]),
        |p| p.n as f64,
        labelled,
    )?;
    panel(
        &areas[1],
        "Theorem 1: time vs vertices N",
        "N (vertices)",
        &pick(&["N", "N_n8"]),
        |p| p.vertices as f64,
        labelled,
    )?;
    panel(
        &areas[2],
        "SDPLIB control1-5: time vs m (hollow: wall)",
        "m (scalar variables)",
        &pick(&["control"]),
        |p| p.m.size.vars as f64,
        labelled,
    )?;
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

fn write_outputs(o: &Options, sweeps: &[Sweep], md: &str) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(&o.out)
        .map_err(|e| format!("cannot create {}: {e}", o.out.display()))?;
    let csv_path = o.out.join("scaling.csv");
    let md_path = o.out.join("scaling.md");
    let png = o.out.join("scaling.png");
    let svg = o.out.join("scaling.svg");
    std::fs::write(&csv_path, csv(sweeps))
        .map_err(|e| format!("cannot write {}: {e}", csv_path.display()))?;
    std::fs::write(&md_path, md).map_err(|e| format!("cannot write {}: {e}", md_path.display()))?;
    let size = (1500, 500);
    draw(BitMapBackend::new(&png, size).into_drawing_area(), sweeps)
        .map_err(|e| format!("drawing {}: {e}", png.display()))?;
    draw(SVGBackend::new(&svg, size).into_drawing_area(), sweeps)
        .map_err(|e| format!("drawing {}: {e}", svg.display()))?;
    Ok(vec![csv_path, md_path, png, svg])
}

fn run(o: &Options) -> Result<(), String> {
    let start = Instant::now();
    let n_sizes: &[usize] = if o.quick {
        &[2, 3, 4, 6, 8]
    } else {
        &[2, 3, 4, 6, 8, 12, 16, 24, 32, 40]
    };
    let n_vertices: &[usize] = if o.quick {
        &[1, 2, 4, 8]
    } else {
        &[1, 2, 4, 8, 16, 32, 64]
    };
    let n8_vertices: &[usize] = if o.quick { &[1, 2] } else { &[1, 2, 4, 8, 16] };
    let e = |e: ScalingError| e.to_string();
    let sweeps = vec![
        run_theorem1_sweep(
            "n",
            "Theorem 1, N = 1".into(),
            &n_sizes.iter().map(|&n| (n, 1)).collect::<Vec<_>>(),
            o,
        )
        .map_err(e)?,
        run_theorem1_sweep(
            "n_N4",
            "Theorem 1, N = 4".into(),
            &n_sizes.iter().map(|&n| (n, 4)).collect::<Vec<_>>(),
            o,
        )
        .map_err(e)?,
        run_theorem1_sweep(
            "N",
            "Theorem 1, n = 4".into(),
            &n_vertices.iter().map(|&v| (4, v)).collect::<Vec<_>>(),
            o,
        )
        .map_err(e)?,
        run_theorem1_sweep(
            "N_n8",
            "Theorem 1, n = 8".into(),
            &n8_vertices.iter().map(|&v| (8, v)).collect::<Vec<_>>(),
            o,
        )
        .map_err(e)?,
        run_control_sweep(o).map_err(e)?,
    ];
    let total = start.elapsed().as_secs_f64();
    let header = format!(
        "Median of {} repeats per point; solver = sdp-core's Info.solve_seconds, wall = time around \
         Theorem1::solve on a fresh model (includes lowering the LMIs) or sdp_core::solve. \
         Theorem 1 family: m_u = max(1, n/4) inputs, p = 1 disturbance, Q = I, R = I, \
         δ = {}, shift {}, seed {}. Whole run: {total:.0} s.",
        o.repeats, o.family.delta, o.family.shift, o.family.seed
    );
    let md = markdown(&sweeps, &header);
    println!("{md}");
    let files = write_outputs(o, &sweeps, &md)?;
    for f in files {
        eprintln!("wrote {}", f.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let o = match parse_args() {
        Ok(o) => o,
        Err(msg) => {
            eprintln!("{msg}");
            return ExitCode::from(2);
        }
    };
    match run(&o) {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("scaling: {msg}");
            ExitCode::FAILURE
        }
    }
}
