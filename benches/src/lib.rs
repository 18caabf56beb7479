//! Support code of the benchmarks (the criterion benches live in `benches/benches/`) and of
//! the scaling study (`cargo run --release -p benchmarks --bin scaling`).
//!
//! * [`theorem1_instance`]: a reproducible random family of Theorem 1 problems (robust
//!   guaranteed-cost state feedback over a polytope of `N` descriptor models with `n` states
//!   and `m = max(1, n/4)` inputs, see [`Theorem1Family`]);
//! * [`measure_theorem1`] and [`measure_sdpa`]: medians of repeated solves with the solver's
//!   own time ([`sdp_core::Info::solve_seconds`]) and the wall time around the call;
//! * [`fit_power_law`]: least-squares exponent of `time ≈ c · sizeᵖ` on log–log data;
//! * [`sdplib_dir`] and [`CONTROL_FAMILY`]: the SDPLIB control problems beside the checkout.

#![warn(missing_docs)]

use std::path::{Path, PathBuf};
use std::time::Instant;

use faer::Mat;
use synthesis::model::{Descriptor, ModelError};
use synthesis::simulate::Rng;
use synthesis::theorem1::{DesignError, LmiOptions, Theorem1};
use thiserror::Error;

/// Errors of the instance generator and the measurements.
#[derive(Debug, Error)]
pub enum ScalingError {
    /// An invalid request (e.g. `n = 0`, no vertex, no repeat).
    #[error("invalid request: {0}")]
    Request(String),
    /// A generated model was rejected.
    #[error("generated model (n = {n}, N = {vertices}): {source}")]
    Model {
        /// States.
        n: usize,
        /// Vertices.
        vertices: usize,
        /// The model error.
        source: Box<ModelError>,
    },
    /// Theorem 1 could not be built or did not solve.
    #[error("Theorem 1 instance {name}: {source}")]
    Design {
        /// The instance name, e.g. `thm1_n8_N4`.
        name: String,
        /// The design error.
        source: Box<DesignError>,
    },
    /// An SDPA file could not be read.
    #[error("{path}: {source}")]
    Sdpa {
        /// The file.
        path: PathBuf,
        /// The reader's error (it names the line).
        source: sdp_core::sdpa::SdpaError,
    },
    /// The SDP solver returned an error.
    #[error("{name}: {source}")]
    Solve {
        /// The problem.
        name: String,
        /// The solver error.
        source: sdp_core::SolveError,
    },
}

/// Parameters of the random Theorem 1 family.
///
/// The nominal model is `E = I`, `A₀ = G/√n − s I` with `G` standard normal (spectrum roughly
/// in the unit disc centred at `−s`; with the default `s = 0.3` about a third of the modes are
/// unstable), `Bu` (n×m) standard normal, `Bw` one
/// standard normal column scaled to unit norm (`p = 1`). Vertex `i = 1..N` is
/// `A_i = A₀ + δ Δ_i` with `Δ_i = G_i/√n` (`‖Δ_i‖₂ ≈ 2`), the same `E`, `Bu`, `Bw`. Weights
/// `Q = I_n`, `R = I_m`. `A₀`, `Bu`, `Bw` depend only on `(seed, n)`; the `Δ_i` are drawn in
/// order from a second stream of `(seed, n)`, so the vertex set for `N` is a prefix of the
/// one for `2N`. With the defaults `δ = 0.05`, `s = 0.3` the polytope is quadratically
/// stabilisable: Theorem 1 solves for every size of the study (`optimal` up to n = 8, and
/// `reduced_accuracy` — all DIMACS measures below 1e-6 — for most larger n with the
/// current sdp-core; the `scaling` binary records the status of every point, the tests
/// check a few small instances against the CARE and the closed-loop eigenvalues). With
/// `s = 0` some instances (n = 6, N = 4) end in `numerical_error`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Theorem1Family {
    /// Seed of the family.
    pub seed: u64,
    /// Perturbation size `δ`.
    pub delta: f64,
    /// Shift `s` of the nominal spectrum: `A₀ = G/√n − s I`.
    pub shift: f64,
}

impl Default for Theorem1Family {
    fn default() -> Self {
        Self {
            seed: 20261213,
            delta: 0.05,
            shift: 0.3,
        }
    }
}

/// One generated Theorem 1 problem.
#[derive(Debug, Clone)]
pub struct Theorem1Instance {
    /// `thm1_n{n}_N{N}`.
    pub name: String,
    /// States `n`.
    pub n: usize,
    /// Inputs `m`.
    pub inputs: usize,
    /// The polytope vertices `(E, A_i, Bu, Bw)`.
    pub vertices: Vec<Descriptor>,
    /// `Q = I_n`.
    pub q: Mat<f64>,
    /// `R = I_m`.
    pub r: Mat<f64>,
}

/// Number of inputs of the family for `n` states: `max(1, n/4)`.
pub fn inputs_for(n: usize) -> usize {
    (n / 4).max(1)
}

fn normal_mat(rng: &mut Rng, rows: usize, cols: usize, scale: f64) -> Mat<f64> {
    let mut m = Mat::zeros(rows, cols);
    // Column-major fill order, fixed so the stream is reproducible.
    for j in 0..cols {
        for i in 0..rows {
            m[(i, j)] = scale * rng.normal();
        }
    }
    m
}

fn stream(seed: u64, n: usize, k: u64) -> Rng {
    Rng::new(
        seed ^ (n as u64)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(k.wrapping_mul(0xD1B5_4A32_D192_ED03)),
    )
}

impl Theorem1Family {
    /// The instance with `n` states, `m = max(1, n/4)` inputs and `vertices` vertices.
    ///
    /// # Errors
    /// [`ScalingError::Request`] for `n = 0` or `vertices = 0`; [`ScalingError::Model`] if
    /// a generated matrix is rejected (not expected: all are finite and of matching sizes).
    pub fn instance(&self, n: usize, vertices: usize) -> Result<Theorem1Instance, ScalingError> {
        if n == 0 || vertices == 0 {
            return Err(ScalingError::Request(format!(
                "Theorem 1 instance needs n ≥ 1 and N ≥ 1, got n = {n}, N = {vertices}"
            )));
        }
        let m = inputs_for(n);
        let sn = 1.0 / (n as f64).sqrt();
        let mut nominal = stream(self.seed, n, 1);
        let mut a0 = normal_mat(&mut nominal, n, n, sn);
        for i in 0..n {
            a0[(i, i)] -= self.shift;
        }
        let bu = normal_mat(&mut nominal, n, m, 1.0);
        let mut bw = normal_mat(&mut nominal, n, 1, 1.0);
        let norm = (0..n).map(|i| bw[(i, 0)].powi(2)).sum::<f64>().sqrt();
        for i in 0..n {
            bw[(i, 0)] /= norm.max(f64::MIN_POSITIVE);
        }
        let mut pert = stream(self.seed, n, 2);
        let model_err = |source| ScalingError::Model {
            n,
            vertices,
            source: Box::new(source),
        };
        let mut out = Vec::with_capacity(vertices);
        for _ in 0..vertices {
            let delta = normal_mat(&mut pert, n, n, sn);
            let a = &a0 + faer::Scale(self.delta) * &delta;
            out.push(
                Descriptor::new(Mat::identity(n, n), a, bu.clone(), bw.clone())
                    .map_err(model_err)?,
            );
        }
        Ok(Theorem1Instance {
            name: format!("thm1_n{n}_N{vertices}"),
            n,
            inputs: m,
            vertices: out,
            q: Mat::identity(n, n),
            r: Mat::identity(m, m),
        })
    }
}

/// [`Theorem1Family::instance`] of the default family.
///
/// # Errors
/// See [`Theorem1Family::instance`].
pub fn theorem1_instance(n: usize, vertices: usize) -> Result<Theorem1Instance, ScalingError> {
    Theorem1Family::default().instance(n, vertices)
}

/// The family of the `THM1_FAMILY` environment variable, `seed,delta,shift` (e.g.
/// `20261213,0.05,0`), or the default family when it is unset.
///
/// # Errors
/// [`ScalingError::Request`] when the variable is set but malformed.
pub fn family_from_env() -> Result<Theorem1Family, ScalingError> {
    let Ok(v) = std::env::var("THM1_FAMILY") else {
        return Ok(Theorem1Family::default());
    };
    let bad = || {
        ScalingError::Request(format!(
            "THM1_FAMILY={v:?}: expected seed,delta,shift (e.g. 20261213,0.05,0)"
        ))
    };
    let parts: Vec<&str> = v.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(bad());
    }
    Ok(Theorem1Family {
        seed: parts[0].parse().map_err(|_| bad())?,
        delta: parts[1].parse().map_err(|_| bad())?,
        shift: parts[2].parse().map_err(|_| bad())?,
    })
}

/// Size of an SDP in SDPA form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SdpSize {
    /// Number of scalar variables `m` (the order of the Schur complement).
    pub vars: usize,
    /// Sum of the block orders.
    pub total_order: usize,
    /// Largest block order.
    pub max_block: usize,
    /// Number of blocks.
    pub blocks: usize,
}

impl SdpSize {
    /// The size of `problem`.
    pub fn of(problem: &sdp_core::Problem) -> Self {
        let dims = problem.blocks().iter().map(|b| b.dim());
        Self {
            vars: problem.num_vars(),
            total_order: problem.total_dim(),
            max_block: dims.clone().max().unwrap_or(0),
            blocks: dims.count(),
        }
    }
}

/// Result of [`measure_theorem1`] or [`measure_sdpa`]: medians over the repeats.
#[derive(Debug, Clone)]
pub struct Measurement {
    /// Problem name.
    pub name: String,
    /// Size of the SDP that was solved.
    pub size: SdpSize,
    /// Number of repeats made.
    pub repeats: usize,
    /// Median of [`sdp_core::Info::solve_seconds`] (the interior-point solve only).
    pub sdp_seconds: f64,
    /// Median wall time around the solve call (`Theorem1::solve`, which includes lowering
    /// the LMIs to SDPA form on a fresh model, or `sdp_core::solve`).
    pub wall_seconds: f64,
    /// Median wall time of `Theorem1::new` (building the LMI model); 0 for SDPA files.
    pub build_seconds: f64,
    /// Interior-point iterations (of the last repeat; the solver is deterministic).
    pub iterations: usize,
    /// Status of the last repeat.
    pub status: sdp_core::Status,
    /// Objective: `tr Γ` for Theorem 1, `cᵀx` for SDPA files.
    pub objective: f64,
}

fn over_budget(wall: &[f64], budget: Option<f64>) -> bool {
    matches!((wall.last(), budget), (Some(&w), Some(b)) if w > b)
}

/// Median of a non-empty slice (mean of the two middle values for an even length).
pub fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k == 0 {
        return f64::NAN;
    }
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

/// Builds and solves `instance` `repeats` times, each on a fresh [`Theorem1`] model (so
/// every repeat pays the lowering), and returns the medians. Default [`LmiOptions`]. With
/// `budget = Some(s)`, the repeats end early after one whose wall time exceeds `s` seconds
/// ([`Measurement::repeats`] tells how many were made).
///
/// # Errors
/// [`ScalingError::Request`] for `repeats = 0`, [`ScalingError::Design`] when the model
/// cannot be built or the solve does not end optimal / reduced accuracy.
pub fn measure_theorem1(
    instance: &Theorem1Instance,
    repeats: usize,
    budget: Option<f64>,
) -> Result<Measurement, ScalingError> {
    if repeats == 0 {
        return Err(ScalingError::Request("repeats must be ≥ 1".into()));
    }
    let opts = LmiOptions::default();
    let design = |source| ScalingError::Design {
        name: instance.name.clone(),
        source: Box::new(source),
    };
    let build = || {
        Theorem1::new(
            &instance.vertices,
            instance.q.as_ref(),
            instance.r.as_ref(),
            &opts,
        )
    };
    let size = {
        let mut t = build().map_err(design)?;
        let p = t
            .model_mut()
            .problem()
            .map_err(|e| design(DesignError::Lmi(e)))?;
        SdpSize::of(&p)
    };
    let (mut sdp, mut wall, mut builds) = (Vec::new(), Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..repeats {
        let t0 = Instant::now();
        let mut t = build().map_err(design)?;
        builds.push(t0.elapsed().as_secs_f64());
        let t1 = Instant::now();
        let sol = t.solve().map_err(design)?;
        wall.push(t1.elapsed().as_secs_f64());
        sdp.push(sol.lmi.sdp.info.solve_seconds);
        last = Some(sol);
        if over_budget(&wall, budget) {
            break;
        }
    }
    let sol = last.expect("repeats ≥ 1");
    Ok(Measurement {
        name: instance.name.clone(),
        size,
        repeats: wall.len(),
        sdp_seconds: median(&sdp),
        wall_seconds: median(&wall),
        build_seconds: median(&builds),
        iterations: sol.lmi.sdp.info.iterations,
        status: sol.status,
        objective: sol.trace_gamma,
    })
}

/// Reads the SDPA file `path` and solves it `repeats` times with default settings (with
/// `budget`, as in [`measure_theorem1`]).
///
/// # Errors
/// [`ScalingError::Request`] for `repeats = 0`, [`ScalingError::Sdpa`] when the file cannot
/// be read, [`ScalingError::Solve`] on a solver error (a non-optimal status is not an error;
/// it is reported in [`Measurement::status`]).
pub fn measure_sdpa(
    path: &Path,
    repeats: usize,
    budget: Option<f64>,
) -> Result<Measurement, ScalingError> {
    if repeats == 0 {
        return Err(ScalingError::Request("repeats must be ≥ 1".into()));
    }
    let problem = sdp_core::sdpa::read_file(path).map_err(|source| ScalingError::Sdpa {
        path: path.to_owned(),
        source,
    })?;
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("?")
        .to_owned();
    let settings = sdp_core::Settings::default();
    let (mut sdp, mut wall) = (Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..repeats {
        let t0 = Instant::now();
        let sol = sdp_core::solve(&problem, &settings).map_err(|source| ScalingError::Solve {
            name: name.clone(),
            source,
        })?;
        wall.push(t0.elapsed().as_secs_f64());
        sdp.push(sol.info.solve_seconds);
        last = Some(sol);
        if over_budget(&wall, budget) {
            break;
        }
    }
    let sol = last.expect("repeats ≥ 1");
    Ok(Measurement {
        name,
        size: SdpSize::of(&problem),
        repeats: wall.len(),
        sdp_seconds: median(&sdp),
        wall_seconds: median(&wall),
        build_seconds: 0.0,
        iterations: sol.info.iterations,
        status: sol.status,
        objective: sol.primal_objective,
    })
}

/// Least-squares fit of `log y = log c + p log x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerFit {
    /// The exponent `p`.
    pub exponent: f64,
    /// The coefficient `c`.
    pub coefficient: f64,
    /// Coefficient of determination of the log–log fit.
    pub r_squared: f64,
    /// Number of points used.
    pub points: usize,
}

/// Fits `y ≈ c · xᵖ` by least squares on `(log x, log y)`; points with a non-positive or
/// non-finite coordinate are skipped. `None` when fewer than two usable points remain or
/// all usable `x` are equal.
pub fn fit_power_law(xs: &[f64], ys: &[f64]) -> Option<PowerFit> {
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .zip(ys)
        .filter(|(x, y)| x.is_finite() && y.is_finite() && **x > 0.0 && **y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let k = pts.len();
    if k < 2 {
        return None;
    }
    let kf = k as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / kf;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / kf;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let p = sxy / sxx;
    let b = my - p * mx;
    let sse: f64 = pts.iter().map(|q| (q.1 - b - p * q.0).powi(2)).sum();
    let r_squared = if syy > 0.0 { 1.0 - sse / syy } else { 1.0 };
    Some(PowerFit {
        exponent: p,
        coefficient: b.exp(),
        r_squared,
        points: k,
    })
}

/// The SDPLIB control family (control1..control5).
pub const CONTROL_FAMILY: [&str; 5] = ["control1", "control2", "control3", "control4", "control5"];

/// The SDPLIB folder beside the project checkout (`../shared/sdplib` from the workspace
/// root), resolved at compile time from this crate's directory.
pub fn sdplib_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/sdplib")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_an_exact_power_law() {
        let xs = [2.0, 3.0, 5.0, 8.0, 13.0];
        let ys: Vec<f64> = xs.iter().map(|x: &f64| 0.25 * x.powf(2.7)).collect();
        let f = fit_power_law(&xs, &ys).unwrap();
        assert!((f.exponent - 2.7).abs() < 1e-12, "{f:?}");
        assert!((f.coefficient - 0.25).abs() < 1e-12, "{f:?}");
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        assert_eq!(f.points, 5);
    }

    #[test]
    fn fit_of_noisy_points_matches_hand_computation() {
        // log2 data: x = 1, 2, 4 (log x = 0, ln2, 2 ln2), y = 1, 8, 16 → slope by hand:
        // mean lx = ln2, dx = (-ln2, 0, ln2); ly = (0, 3ln2, 4ln2), mean 7ln2/3;
        // sxy = (-ln2)(-7ln2/3) + ln2 (5ln2/3) = 4 ln2², sxx = 2 ln2² → p = 2.
        let f = fit_power_law(&[1.0, 2.0, 4.0], &[1.0, 8.0, 16.0]).unwrap();
        assert!((f.exponent - 2.0).abs() < 1e-12, "{f:?}");
        assert!(f.r_squared < 1.0);
        // Unusable points are skipped; one usable point is no fit.
        assert!(fit_power_law(&[1.0, -1.0], &[1.0, 2.0]).is_none());
        assert!(fit_power_law(&[3.0, 3.0], &[1.0, 2.0]).is_none());
    }

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }

    #[test]
    fn generator_is_reproducible_and_nested() {
        let a = theorem1_instance(6, 4).unwrap();
        let b = theorem1_instance(6, 8).unwrap();
        assert_eq!(a.inputs, 1);
        assert_eq!(b.vertices.len(), 8);
        for i in 0..4 {
            assert_eq!(a.vertices[i], b.vertices[i]);
        }
        assert_ne!(b.vertices[4].a(), b.vertices[5].a());
        assert_eq!(inputs_for(40), 10);
        assert!(theorem1_instance(0, 1).is_err());
        assert!(theorem1_instance(3, 0).is_err());
    }
}
