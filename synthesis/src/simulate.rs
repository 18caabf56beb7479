//! Time-domain simulation of the MIP robot (spec §7) under the article's controllers: the
//! nonlinear Lagrangian equations of motion, the linear descriptor model, a digital controller
//! (state feedback or the observer of §2) running at 100 Hz with zero-order hold, motor-voltage
//! saturation, process and measurement noise from a seeded generator.
//!
//! # Nonlinear model
//! With `θ` the body angle from the vertical and `φ` the wheel angle (both measured from the
//! vertical, so the motor turns the wheel *relative to the body* by `φ − θ`), the kinetic and
//! potential energies are
//!
//! ```text
//! T = ½ c θ̇² + b cos θ θ̇ φ̇ + ½ a φ̇²,   V = d cos θ
//! ```
//!
//! (`a, b, c, d` of [`crate::mip::MipCoefficients`]). The motor torque on the wheel (and its
//! reaction on the body) is `τ = e u − f (φ̇ − θ̇)`, `u` the motor voltage in volts
//! (`e = 2 G_r t_m / V_max` is the stall torque per volt of both gear motors, `f = 2 G_r² C_m`
//! their viscous damping). Lagrange's equations give
//!
//! ```text
//! [ c        b cos θ ] [θ̈]   [ d sin θ − τ        ]
//! [ b cos θ  a       ] [φ̈] = [ b sin θ θ̇² + τ     ]  + M(θ) M(0)⁻¹ F w
//! ```
//!
//! whose linearisation at rest, multiplied by the adjugate of `M(0) = [c b; b a]`, is exactly
//! spec §7's `(ac − b²) z̈ + D ż + S z = B u + F w`. The process noise enters at acceleration
//! level as `z̈ += F w / (ac − b²)`, i.e. through `E⁻¹Bw` of the descriptor model (tested: the
//! finite-difference Jacobian of [`MipDynamics::derivative`] at 0 equals `E⁻¹A`, `E⁻¹Bu`,
//! `E⁻¹Bw`). The state is `x = [θ, φ, θ̇, φ̇]`, like [`crate::mip::MipParameters::descriptor_full`].
//!
//! # Units and saturation
//! `u` is the motor voltage in volts (the model's `e` already contains `1/V_max`), saturated at
//! `±V_max = ±7.4 V` ([`SimConfig::saturation`]).
//!
//! # Discrete-time controller
//! Every `h = 0.01 s` the controller samples `y_k = C_p x(t_k) + v_k`, computes `u_k` and holds
//! it until `t_{k+1}`. State feedback: `u_k = K y_k` (`y` = the states the gain uses). The
//! observer `Ê x̂' = Â x̂ + B̂u u + Ê L (C x̂ − y)` is discretised exactly for inputs held over a
//! sample (ZOH): with `F = Ê⁻¹Â + L C`, `G = [Ê⁻¹B̂u, −L]`, `exp([F G; 0 0] h) = [Φ Γ; 0 I]`,
//! `x̂_{k+1} = Φ x̂_k + Γ [u_k; y_k]`, `u_k = sat(K x̂_k)` (the observer is fed the saturated
//! voltage actually applied).
//!
//! # Noise
//! Process noise: white, intensity `W` (`E{w(t)w(τ)ᵀ} = W δ(t − τ)`), through `Bw`. The linear
//! plant is advanced exactly per sample, `x_{k+1} = Φ x_k + Γ u_k + ω_k`,
//! `ω_k ~ N(0, Q_d)`, `Q_d = ∫₀ʰ e^{As} Bw W Bwᵀ e^{Aᵀs} ds` (Van Loan). The nonlinear plant is
//! integrated by RK4 on `substeps` sub-intervals with the noise held constant on each, drawn
//! `N(0, W/δ)` (the piecewise-constant approximation of white noise of intensity `W`).
//! Measurement noise: independent `N(0, σ²)` per sample and channel; the article's estimates
//! ([`SIGMA2_THETA`], [`SIGMA2_PHI`]) are attached to the two measured channels.
//!
//! Random numbers: xoshiro256** seeded through SplitMix64, normals by Box–Muller ([`Rng`]):
//! the same seed gives bit-identical series.
//!
//! # Matrix exponential
//! [`expm`]: scaling and squaring with the degree-13 Padé approximant (Higham 2005).

use faer::{Mat, MatRef, Side};
use thiserror::Error;

use crate::algorithm1::{algorithm1, Controller};
use crate::error::{NonFiniteError, ShapeError};
use crate::la;
use crate::lqr::{lqe, lqr, LqrError};
use crate::mip::{self, MipCoefficients, MipParameters};
use crate::model::{Descriptor, ModelError};
use crate::theorem1::{theorem1, DesignError, LmiOptions};

/// Measurement-noise variance of the first measured channel estimated on the robot, σθ².
pub const SIGMA2_THETA: f64 = 2.8606e-5;
/// Measurement-noise variance of the second measured channel estimated on the robot, σφ².
pub const SIGMA2_PHI: f64 = 5.6940e-5;
/// Control sample time of the article (100 Hz), s.
pub const SAMPLE_TIME: f64 = 0.01;

/// Errors of the simulation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A matrix has the wrong shape.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// A matrix contains NaN or ±∞.
    #[error(transparent)]
    NonFinite(#[from] NonFiniteError),
    /// A model operation failed.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A matrix that must be inverted is singular.
    #[error("{0} is singular")]
    Singular(String),
    /// An option is invalid.
    #[error("invalid option `{name}`: {reason}")]
    Option {
        /// The option.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// An eigenvalue decomposition failed.
    #[error("eigen-decomposition of {0} failed")]
    Eigen(String),
    /// A controller design failed.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// A Riccati (LQR/LQE) design failed.
    #[error(transparent)]
    Lqr(#[from] LqrError),
    /// The simulated state became non-finite (the loop diverged).
    #[error("the simulation diverged at t = {t:.3} s")]
    Diverged {
        /// Time of the first non-finite state.
        t: f64,
    },
}

fn option(name: &'static str, reason: impl Into<String>) -> SimError {
    SimError::Option {
        name,
        reason: reason.into(),
    }
}

// ---------------------------------------------------------------------------------------------
// Matrix exponential and discretisation
// ---------------------------------------------------------------------------------------------

fn norm1(a: MatRef<'_, f64>) -> f64 {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Matrix exponential `e^A` by scaling and squaring with the [13/13] Padé approximant
/// (Higham, SIAM J. Matrix Anal. Appl. 26(4), 2005): `A` is scaled by `2⁻ˢ` so that
/// `‖2⁻ˢA‖₁ ≤ θ₁₃ = 5.37`, the approximant `(V − U)⁻¹(V + U)` is formed and squared `s` times.
///
/// # Errors
/// Non-square or non-finite `A`; [`SimError::Singular`] if `V − U` is singular (not for finite
/// input in practice).
pub fn expm(a: MatRef<'_, f64>) -> Result<Mat<f64>, SimError> {
    let n = la::expect_square("A", a)?;
    la::expect_finite("A", a)?;
    if n == 0 {
        return Ok(Mat::zeros(0, 0));
    }
    const B: [f64; 14] = [
        64_764_752_532_480_000.0,
        32_382_376_266_240_000.0,
        7_771_770_303_897_600.0,
        1_187_353_796_428_800.0,
        129_060_195_264_000.0,
        10_559_470_521_600.0,
        670_442_572_800.0,
        33_522_128_640.0,
        1_323_241_920.0,
        40_840_800.0,
        960_960.0,
        16_380.0,
        182.0,
        1.0,
    ];
    const THETA13: f64 = 5.371_920_351_148_152;
    let nrm = norm1(a);
    let s = if nrm > THETA13 {
        (nrm / THETA13).log2().ceil().max(0.0) as i32
    } else {
        0
    };
    let scale = 2f64.powi(-s);
    let a = Mat::from_fn(n, n, |i, j| a[(i, j)] * scale);
    let id = Mat::<f64>::identity(n, n);
    let a2 = &a * &a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let u_inner = &a6 * (&a6 * B[13] + &a4 * B[11] + &a2 * B[9])
        + &a6 * B[7]
        + &a4 * B[5]
        + &a2 * B[3]
        + &id * B[1];
    let u = &a * u_inner;
    let v = &a6 * (&a6 * B[12] + &a4 * B[10] + &a2 * B[8])
        + &a6 * B[6]
        + &a4 * B[4]
        + &a2 * B[2]
        + &id * B[0];
    let p = &v + &u;
    let q = &v - &u;
    let mut x = la::solve_checked(q.as_ref(), p.as_ref())
        .ok_or_else(|| SimError::Singular("the Padé denominator V − U".into()))?;
    for _ in 0..s {
        x = &x * &x;
    }
    if !la::all_finite(x.as_ref()) {
        return Err(SimError::Singular("exp(A) overflowed".into()));
    }
    Ok(x)
}

/// Zero-order-hold discretisation of `ẋ = A x + B u` with sample time `h`:
/// `(Φ, Γ) = (e^{Ah}, ∫₀ʰ e^{As} ds B)` from `exp([A B; 0 0] h)`.
///
/// # Errors
/// Shapes, non-finite input, `h ≤ 0`.
pub fn zoh(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    h: f64,
) -> Result<(Mat<f64>, Mat<f64>), SimError> {
    let n = la::expect_square("A", a)?;
    let m = b.ncols();
    la::expect_shape("B", b, n, m, "n×m with n from A")?;
    if !(h.is_finite() && h > 0.0) {
        return Err(option("h", format!("must be finite and positive, got {h}")));
    }
    let mut big = Mat::zeros(n + m, n + m);
    for j in 0..n {
        for i in 0..n {
            big[(i, j)] = a[(i, j)] * h;
        }
    }
    for j in 0..m {
        for i in 0..n {
            big[(i, n + j)] = b[(i, j)] * h;
        }
    }
    let e = expm(big.as_ref())?;
    Ok((
        e.as_ref().submatrix(0, 0, n, n).to_owned(),
        e.as_ref().submatrix(0, n, n, m).to_owned(),
    ))
}

/// Covariance `Q_d = ∫₀ʰ e^{As} G W Gᵀ e^{Aᵀs} ds` of the noise accumulated over one sample by
/// `ẋ = A x + G w`, `w` white of intensity `W` (Van Loan 1978: with
/// `exp([−A, GWGᵀ; 0, Aᵀ] h) = [·, M₁₂; 0, M₂₂]`, `Q_d = M₂₂ᵀ M₁₂`), symmetrised.
///
/// # Errors
/// Shapes, non-finite input, `h ≤ 0`.
pub fn noise_covariance(
    a: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    h: f64,
) -> Result<Mat<f64>, SimError> {
    let n = la::expect_square("A", a)?;
    let p = g.ncols();
    la::expect_shape("G", g, n, p, "n×p with n from A")?;
    la::expect_shape("W", w, p, p, "p×p with p = columns of G")?;
    if !(h.is_finite() && h > 0.0) {
        return Err(option("h", format!("must be finite and positive, got {h}")));
    }
    let gwg = g * w * g.transpose();
    let mut big = Mat::zeros(2 * n, 2 * n);
    for j in 0..n {
        for i in 0..n {
            big[(i, j)] = -a[(i, j)] * h;
            big[(i, n + j)] = gwg[(i, j)] * h;
            big[(n + i, n + j)] = a[(j, i)] * h;
        }
    }
    let e = expm(big.as_ref())?;
    let m12 = e.as_ref().submatrix(0, n, n, n);
    let m22 = e.as_ref().submatrix(n, n, n, n);
    let q = m22.transpose() * m12;
    Ok(la::sym(q.as_ref()))
}

/// Solves the discrete Lyapunov equation `X = A X Aᵀ + Q` (the stationary covariance of
/// `x_{k+1} = A x_k + ω_k`, `E{ω ωᵀ} = Q`) by the Kronecker form
/// `(I − A ⊗ A) vec X = vec Q` (for n ≤ 40).
///
/// # Errors
/// Shapes, non-finite input, n > 40, [`SimError::Singular`] when `A` has eigenvalues with
/// `λᵢλⱼ = 1`.
pub fn discrete_lyapunov(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<Mat<f64>, SimError> {
    let n = la::expect_square("A", a)?;
    la::expect_shape("Q", q, n, n, "n×n with n from A")?;
    la::expect_finite("A", a)?;
    la::expect_finite("Q", q)?;
    if n > 40 {
        return Err(option(
            "A",
            format!("order {n} exceeds the Kronecker limit 40"),
        ));
    }
    let nn = n * n;
    // vec X stacks columns: X_{ij} at i + n j; (A X Aᵀ)_{ij} = Σ_{kl} A_{ik} X_{kl} A_{jl}.
    let kron = Mat::from_fn(nn, nn, |r, c| {
        let (i, j) = (r % n, r / n);
        let (k, l) = (c % n, c / n);
        let id = if r == c { 1.0 } else { 0.0 };
        id - a[(i, k)] * a[(j, l)]
    });
    let vq = Mat::from_fn(nn, 1, |r, _| q[(r % n, r / n)]);
    let x = la::solve_checked(kron.as_ref(), vq.as_ref())
        .ok_or_else(|| SimError::Singular("I − A ⊗ A (λᵢλⱼ = 1)".into()))?;
    let x = Mat::from_fn(n, n, |i, j| x[(i + n * j, 0)]);
    Ok(la::sym(x.as_ref()))
}

/// A factor `S` with `S Sᵀ = X` of a symmetric positive semidefinite `X` (eigen-decomposition,
/// negative rounding-level eigenvalues set to zero).
///
/// # Errors
/// [`SimError::Eigen`].
pub fn psd_factor(x: MatRef<'_, f64>) -> Result<Mat<f64>, SimError> {
    let n = la::expect_square("X", x)?;
    if n == 0 {
        return Ok(Mat::zeros(0, 0));
    }
    let s = la::sym(x);
    let evd = s
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| SimError::Eigen("a covariance".into()))?;
    let u = evd.U();
    let d = evd.S();
    Ok(Mat::from_fn(n, n, |i, j| {
        u[(i, j)] * d.column_vector()[j].max(0.0).sqrt()
    }))
}

// ---------------------------------------------------------------------------------------------
// Random numbers
// ---------------------------------------------------------------------------------------------

/// Seeded pseudo-random generator: xoshiro256** (Blackman & Vigna) with its state filled by
/// SplitMix64 from the seed; standard normals by the Box–Muller transform.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
    spare: Option<f64>,
}

impl Rng {
    /// A generator whose whole stream is determined by `seed`.
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Self {
            s: [next(), next(), next(), next()],
            spare: None,
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform on the open interval (0, 1) (53 random bits).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal deviate.
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let t = std::f64::consts::TAU * u2;
        self.spare = Some(r * t.sin());
        r * t.cos()
    }
}

// ---------------------------------------------------------------------------------------------
// Plants
// ---------------------------------------------------------------------------------------------

/// The nonlinear equations of motion of the MIP (see the module documentation), state
/// `x = [θ, φ, θ̇, φ̇]`, input `u` in volts, disturbance `w` (1 channel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MipDynamics {
    /// The coefficients `a … f`.
    pub coefficients: MipCoefficients,
    /// Acceleration per unit disturbance, `F / (ac − b²)` (= rows 3, 4 of `E⁻¹Bw`).
    pub noise_gain: [f64; 2],
}

impl MipDynamics {
    /// The dynamics at the physical parameters `p`.
    ///
    /// # Errors
    /// [`ModelError::Parameter`] for invalid parameters.
    pub fn new(p: &MipParameters) -> Result<Self, SimError> {
        let so = p.second_order()?;
        let coefficients = p.coefficients();
        let det = coefficients.det;
        Ok(Self {
            coefficients,
            noise_gain: [so.f()[(0, 0)] / det, so.f()[(1, 0)] / det],
        })
    }

    /// `ẋ = f(x, u, w)`.
    pub fn derivative(&self, x: &[f64; 4], u: f64, w: f64) -> [f64; 4] {
        let MipCoefficients {
            a, b, c, d, e, f, ..
        } = self.coefficients;
        let [th, _ph, thd, phd] = *x;
        let (s, co) = th.sin_cos();
        let tau = e * u - f * (phd - thd);
        let r1 = d * s - tau;
        let r2 = b * s * thd * thd + tau;
        let bc = b * co;
        let det = a * c - bc * bc;
        let thdd = (a * r1 - bc * r2) / det + self.noise_gain[0] * w;
        let phdd = (c * r2 - bc * r1) / det + self.noise_gain[1] * w;
        [thd, phd, thdd, phdd]
    }

    /// One classical Runge–Kutta step of length `dt` with `u` and `w` held constant.
    pub fn rk4_step(&self, x: &[f64; 4], u: f64, w: f64, dt: f64) -> [f64; 4] {
        let add = |x: &[f64; 4], k: &[f64; 4], s: f64| {
            [
                x[0] + s * k[0],
                x[1] + s * k[1],
                x[2] + s * k[2],
                x[3] + s * k[3],
            ]
        };
        let k1 = self.derivative(x, u, w);
        let k2 = self.derivative(&add(x, &k1, 0.5 * dt), u, w);
        let k3 = self.derivative(&add(x, &k2, 0.5 * dt), u, w);
        let k4 = self.derivative(&add(x, &k3, dt), u, w);
        let mut out = *x;
        for i in 0..4 {
            out[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out
    }
}

/// The plant being simulated.
#[derive(Debug, Clone)]
pub enum Plant {
    /// The nonlinear MIP, `x = [θ, φ, θ̇, φ̇]`, one input, one disturbance.
    Nonlinear(MipDynamics),
    /// A linear descriptor model `E ẋ = A x + Bu u + Bw w` (E nonsingular), advanced exactly.
    Linear(Descriptor),
}

impl Plant {
    /// The nonlinear MIP at the parameters `p`.
    ///
    /// # Errors
    /// Invalid parameters.
    pub fn nonlinear(p: &MipParameters) -> Result<Self, SimError> {
        Ok(Self::Nonlinear(MipDynamics::new(p)?))
    }

    /// The linearised (4-state) MIP at the parameters `p`.
    ///
    /// # Errors
    /// Invalid parameters.
    pub fn linear_mip(p: &MipParameters) -> Result<Self, SimError> {
        Ok(Self::Linear(p.descriptor_full()?))
    }

    /// `(n, m, p)`: states, inputs, disturbances.
    pub fn dims(&self) -> (usize, usize, usize) {
        match self {
            Self::Nonlinear(_) => (4, 1, 1),
            Self::Linear(d) => d.dims(),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Digital controllers
// ---------------------------------------------------------------------------------------------

#[derive(Debug, Clone)]
enum Law {
    Static {
        k: Mat<f64>,
    },
    Observer {
        phi: Mat<f64>,
        gamma_u: Mat<f64>,
        gamma_y: Mat<f64>,
        k: Mat<f64>,
    },
}

/// A controller sampled every `h`: it measures `y = C_p x + v` on the plant state and holds
/// its output until the next sample.
#[derive(Debug, Clone)]
pub struct DigitalController {
    measure: Mat<f64>,
    noise_variance: Vec<f64>,
    law: Law,
    h: f64,
}

/// The selection matrix that picks plant states `idx` (rows) out of `n`.
fn selection(idx: &[usize], n: usize) -> Result<Mat<f64>, SimError> {
    if let Some(&bad) = idx.iter().find(|&&i| i >= n) {
        return Err(option(
            "states",
            format!("state index {bad} out of range for a plant with {n} states"),
        ));
    }
    Ok(Mat::from_fn(idx.len(), n, |r, c| {
        if idx[r] == c {
            1.0
        } else {
            0.0
        }
    }))
}

fn check_variances(v: &[f64], q: usize) -> Result<(), SimError> {
    if v.len() != q {
        return Err(option(
            "noise_variance",
            format!("{} variances for {q} measured channels", v.len()),
        ));
    }
    if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
        return Err(option("noise_variance", format!("{x} is not a variance")));
    }
    Ok(())
}

impl DigitalController {
    /// State feedback `u = K y`, `y` = plant states `states` (e.g. `[0, 2, 3]` for a gain of
    /// the reduced MIP model `[θ, θ̇, φ̇]`) plus measurement noise of variance
    /// `noise_variance[i]` on channel i.
    ///
    /// # Errors
    /// Shapes, out-of-range indices, invalid variances, `h ≤ 0`.
    pub fn state_feedback(
        k: MatRef<'_, f64>,
        states: &[usize],
        plant_states: usize,
        noise_variance: &[f64],
        h: f64,
    ) -> Result<Self, SimError> {
        la::expect_shape(
            "K",
            k,
            k.nrows(),
            states.len(),
            "m × (number of fed-back states)",
        )?;
        la::expect_finite("K", k)?;
        check_variances(noise_variance, states.len())?;
        check_h(h)?;
        Ok(Self {
            measure: selection(states, plant_states)?,
            noise_variance: noise_variance.to_vec(),
            law: Law::Static { k: k.to_owned() },
            h,
        })
    }

    /// The observer-based controller `Ê x̂' = Â x̂ + B̂u u + Ê L (C x̂ − y)`, `u = K x̂`,
    /// discretised with ZOH (module documentation). `states[i]` is the plant state that the
    /// model's state i stands for (`[0, 2, 3]` for the reduced MIP); the plant is measured by
    /// `C` composed with that selection.
    ///
    /// # Errors
    /// Shapes, singular `Ê`, invalid indices or variances, `h ≤ 0`.
    #[allow(clippy::too_many_arguments)]
    pub fn observer(
        nominal: &Descriptor,
        k: MatRef<'_, f64>,
        l: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        states: &[usize],
        plant_states: usize,
        noise_variance: &[f64],
        h: f64,
    ) -> Result<Self, SimError> {
        let (n, m, _) = nominal.dims();
        let q = c.nrows();
        la::expect_shape("C", c, q, n, "q×n with n = nominal states")?;
        la::expect_shape("K", k, m, n, "m×n")?;
        la::expect_shape("L", l, n, q, "n×q")?;
        for (name, x) in [("K", k), ("L", l), ("C", c)] {
            la::expect_finite(name, x)?;
        }
        if states.len() != n {
            return Err(option(
                "states",
                format!(
                    "{} plant indices for a {n}-state observer model",
                    states.len()
                ),
            ));
        }
        check_variances(noise_variance, q)?;
        check_h(h)?;
        let ss = nominal.to_state_space()?;
        let f = &ss.a + l * c;
        let g_in = la::block2(
            ss.bu.as_ref(),
            (-l).as_ref(),
            Mat::<f64>::zeros(0, m).as_ref(),
            Mat::<f64>::zeros(0, q).as_ref(),
        );
        let (phi, gamma) = zoh(f.as_ref(), g_in.as_ref(), h)?;
        let sel = selection(states, plant_states)?;
        Ok(Self {
            measure: c * sel,
            noise_variance: noise_variance.to_vec(),
            law: Law::Observer {
                gamma_u: gamma.as_ref().submatrix(0, 0, n, m).to_owned(),
                gamma_y: gamma.as_ref().submatrix(0, m, n, q).to_owned(),
                phi,
                k: k.to_owned(),
            },
            h,
        })
    }

    /// [`DigitalController::observer`] for an Algorithm 1 controller.
    ///
    /// # Errors
    /// As [`DigitalController::observer`].
    pub fn from_algorithm1(
        ctrl: &Controller,
        states: &[usize],
        plant_states: usize,
        noise_variance: &[f64],
        h: f64,
    ) -> Result<Self, SimError> {
        Self::observer(
            &ctrl.nominal,
            ctrl.k.as_ref(),
            ctrl.l.as_ref(),
            ctrl.c.as_ref(),
            states,
            plant_states,
            noise_variance,
            h,
        )
    }

    /// Sample time `h`.
    pub fn sample_time(&self) -> f64 {
        self.h
    }

    /// Number of controller inputs to the plant.
    pub fn inputs(&self) -> usize {
        match &self.law {
            Law::Static { k } | Law::Observer { k, .. } => k.nrows(),
        }
    }

    /// Order of the controller state (0 for state feedback).
    pub fn order(&self) -> usize {
        match &self.law {
            Law::Static { .. } => 0,
            Law::Observer { phi, .. } => phi.nrows(),
        }
    }
}

fn check_h(h: f64) -> Result<(), SimError> {
    if h.is_finite() && h > 0.0 {
        Ok(())
    } else {
        Err(option("h", format!("must be finite and positive, got {h}")))
    }
}

// ---------------------------------------------------------------------------------------------
// Simulation
// ---------------------------------------------------------------------------------------------

/// Options of [`simulate`].
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// Simulated time, s.
    pub duration: f64,
    /// Samples before this time are excluded from the moments, s.
    pub burn_in: f64,
    /// RK4 sub-steps per control sample for the nonlinear plant (ignored for linear plants).
    pub substeps: usize,
    /// Symmetric saturation of every input (`Some(V_max)`), or none.
    pub saturation: Option<f64>,
    /// Process-noise intensity `W` (p×p), or `None` for no process noise.
    pub process_noise: Option<Mat<f64>>,
    /// Whether the controller's measurement noise is applied.
    pub measurement_noise: bool,
    /// Initial plant state.
    pub x0: Vec<f64>,
    /// Seed of the random generator.
    pub seed: u64,
}

impl SimConfig {
    /// The article's experiment for the MIP: 10 s, burn-in 1 s, 10 RK4 sub-steps, saturation at
    /// `V_max = 7.4 V`, process noise of intensity `W = 1` through `Bw`, measurement noise on,
    /// `x0 = 0`, seed 1.
    pub fn mip_default() -> Self {
        Self {
            duration: 10.0,
            burn_in: 1.0,
            substeps: 10,
            saturation: Some(MipParameters::table1().v_max),
            process_noise: Some(faer::mat![[1.0]]),
            measurement_noise: true,
            x0: vec![0.0; 4],
            seed: 1,
        }
    }

    /// Noise-free, unsaturated run from `x0`.
    pub fn deterministic(duration: f64, x0: Vec<f64>) -> Self {
        Self {
            duration,
            burn_in: 0.0,
            substeps: 10,
            saturation: None,
            process_noise: None,
            measurement_noise: false,
            x0,
            seed: 0,
        }
    }
}

/// Sample second moments `E{x_i²}`, `E{u_j²}` over the samples after the burn-in.
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    /// `E{x_i²}` per plant state.
    pub states: Vec<f64>,
    /// `E{u_j²}` per input.
    pub inputs: Vec<f64>,
    /// Number of samples averaged.
    pub samples: usize,
}

impl Moments {
    /// The article's order for the MIP (`x = [θ, φ, θ̇, φ̇]`):
    /// `[E{θ²}, E{θ̇²}, E{φ²}, E{φ̇²}, E{u²}]`, or `None` for other plants.
    pub fn mip_order(&self) -> Option<[f64; 5]> {
        (self.states.len() == 4 && !self.inputs.is_empty()).then(|| {
            [
                self.states[0],
                self.states[2],
                self.states[1],
                self.states[3],
                self.inputs[0],
            ]
        })
    }
}

/// A simulated run, sampled at the control instants `t_k = k h`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// Times `t_k`, s.
    pub t: Vec<f64>,
    /// `x[i][k]`: plant state i at `t_k` (for the MIP: θ, φ, θ̇, φ̇).
    pub x: Vec<Vec<f64>>,
    /// `u[j][k]`: applied (saturated) input j on `[t_k, t_{k+1})`.
    pub u: Vec<Vec<f64>>,
    /// Second moments after the burn-in.
    pub moments: Moments,
    /// Fraction of samples at which some input saturated.
    pub saturated_fraction: f64,
}

impl SimResult {
    /// Body angle θ (MIP state 0).
    pub fn theta(&self) -> &[f64] {
        &self.x[0]
    }
    /// Wheel angle φ (MIP state 1).
    pub fn phi(&self) -> &[f64] {
        &self.x[1]
    }
    /// θ̇ (MIP state 2).
    pub fn theta_dot(&self) -> &[f64] {
        &self.x[2]
    }
    /// φ̇ (MIP state 3).
    pub fn phi_dot(&self) -> &[f64] {
        &self.x[3]
    }
    /// Motor voltage (input 0).
    pub fn voltage(&self) -> &[f64] {
        &self.u[0]
    }
}

fn mat_vec(m: &Mat<f64>, x: &[f64], out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        let mut s = 0.0;
        for (j, xj) in x.iter().enumerate() {
            s += m[(i, j)] * xj;
        }
        *o = s;
    }
}

fn mat_vec_add(m: &Mat<f64>, x: &[f64], out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        let mut s = 0.0;
        for (j, xj) in x.iter().enumerate() {
            s += m[(i, j)] * xj;
        }
        *o += s;
    }
}

enum Stepper {
    Nonlinear {
        dyn_: MipDynamics,
        substeps: usize,
        noise_sd: f64,
    },
    Linear {
        phi: Mat<f64>,
        gamma: Mat<f64>,
        noise_factor: Option<Mat<f64>>,
    },
}

/// Simulates `plant` under `ctrl` (see the module documentation for the timing, the noise
/// model and the saturation).
///
/// # Errors
/// Inconsistent sizes, invalid options, a non-positive-definite `W`, divergence.
pub fn simulate(
    plant: &Plant,
    ctrl: &DigitalController,
    cfg: &SimConfig,
) -> Result<SimResult, SimError> {
    let (n, m, p) = plant.dims();
    let h = ctrl.h;
    if cfg.x0.len() != n {
        return Err(option(
            "x0",
            format!("length {} for a {n}-state plant", cfg.x0.len()),
        ));
    }
    if ctrl.measure.ncols() != n {
        return Err(option(
            "controller",
            format!(
                "measures a {}-state plant, the plant has {n}",
                ctrl.measure.ncols()
            ),
        ));
    }
    if ctrl.inputs() != m {
        return Err(option(
            "controller",
            format!("drives {} inputs, the plant has {m}", ctrl.inputs()),
        ));
    }
    if !(cfg.duration.is_finite() && cfg.duration > 0.0) {
        return Err(option(
            "duration",
            format!("{} is not positive", cfg.duration),
        ));
    }
    if !(cfg.burn_in.is_finite() && cfg.burn_in >= 0.0 && cfg.burn_in < cfg.duration) {
        return Err(option("burn_in", "must lie in [0, duration)"));
    }
    if let Some(s) = cfg.saturation {
        if s.is_nan() || s <= 0.0 {
            return Err(option("saturation", format!("{s} is not positive")));
        }
    }
    if let Some(w) = &cfg.process_noise {
        la::expect_shape("W", w.as_ref(), p, p, "p×p (disturbances)")?;
        la::expect_finite("W", w.as_ref())?;
        if la::min_sym_eigenvalue(w.as_ref()) < 0.0 {
            return Err(option("process_noise", "W is not positive semidefinite"));
        }
    }
    let stepper = match plant {
        Plant::Nonlinear(d) => {
            if cfg.substeps == 0 {
                return Err(option("substeps", "must be at least 1"));
            }
            let delta = h / cfg.substeps as f64;
            let noise_sd = cfg
                .process_noise
                .as_ref()
                .map_or(0.0, |w| (w[(0, 0)] / delta).sqrt());
            Stepper::Nonlinear {
                dyn_: *d,
                substeps: cfg.substeps,
                noise_sd,
            }
        }
        Plant::Linear(d) => {
            let ss = d.to_state_space()?;
            let (phi, gamma) = zoh(ss.a.as_ref(), ss.bu.as_ref(), h)?;
            let noise_factor = match &cfg.process_noise {
                Some(w) => Some(psd_factor(
                    noise_covariance(ss.a.as_ref(), ss.bw.as_ref(), w.as_ref(), h)?.as_ref(),
                )?),
                None => None,
            };
            Stepper::Linear {
                phi,
                gamma,
                noise_factor,
            }
        }
    };
    // The trajectory is kept (`t`, `x`, `u`: 1 + n + m numbers a sample): a duration whose
    // samples would take more than a quarter of the machine's memory is refused before
    // anything is allocated (`lmi sweep --seconds 1e9` asked for 800 GB and aborted, 1e300
    // panicked in a capacity overflow).
    let samples = (cfg.duration / h).round();
    let bytes = samples * 8.0 * (1 + n + m) as f64;
    let limit = sdp_core::memory::available_memory().map_or(4e9, |b| b as f64 / 4.0);
    if bytes.is_nan() || bytes > limit {
        return Err(option(
            "duration",
            format!(
                "{} s at h = {h} s is {samples:.3e} samples, whose trajectory ({:.3e} bytes) \
                 would take more than a quarter of this machine's memory ({limit:.3e} bytes)",
                cfg.duration, bytes
            ),
        ));
    }
    let steps = samples as usize;
    let first = (cfg.burn_in / h).round() as usize;
    let q = ctrl.measure.nrows();
    let sd: Vec<f64> = ctrl.noise_variance.iter().map(|v| v.sqrt()).collect();
    let mut rng = Rng::new(cfg.seed);
    let mut x = cfg.x0.clone();
    let mut xhat = vec![0.0; ctrl.order()];
    let mut y = vec![0.0; q];
    let mut u = vec![0.0; m];
    let mut t = Vec::with_capacity(steps);
    let mut xs = vec![Vec::with_capacity(steps); n];
    let mut us = vec![Vec::with_capacity(steps); m];
    let mut saturated = 0usize;
    let mut xi = vec![0.0; n];
    let mut tmp = vec![0.0; n];
    for step in 0..steps {
        let tk = step as f64 * h;
        if x.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Diverged { t: tk });
        }
        // Measure.
        mat_vec(&ctrl.measure, &x, &mut y);
        if cfg.measurement_noise {
            for (yi, s) in y.iter_mut().zip(&sd) {
                *yi += s * rng.normal();
            }
        }
        // Control law.
        match &ctrl.law {
            Law::Static { k } => mat_vec(k, &y, &mut u),
            Law::Observer { k, .. } => mat_vec(k, &xhat, &mut u),
        }
        let mut sat = false;
        if let Some(s) = cfg.saturation {
            for ui in &mut u {
                if ui.abs() > s {
                    *ui = ui.clamp(-s, s);
                    sat = true;
                }
            }
        }
        saturated += usize::from(sat);
        if let Law::Observer {
            phi,
            gamma_u,
            gamma_y,
            ..
        } = &ctrl.law
        {
            let mut next = vec![0.0; xhat.len()];
            mat_vec(phi, &xhat, &mut next);
            mat_vec_add(gamma_u, &u, &mut next);
            mat_vec_add(gamma_y, &y, &mut next);
            xhat = next;
        }
        t.push(tk);
        for i in 0..n {
            xs[i].push(x[i]);
        }
        for j in 0..m {
            us[j].push(u[j]);
        }
        // Advance the plant over [t_k, t_{k+1}).
        match &stepper {
            Stepper::Nonlinear {
                dyn_,
                substeps,
                noise_sd,
            } => {
                let mut s4 = [x[0], x[1], x[2], x[3]];
                let dt = h / *substeps as f64;
                for _ in 0..*substeps {
                    let w = if *noise_sd > 0.0 {
                        noise_sd * rng.normal()
                    } else {
                        0.0
                    };
                    s4 = dyn_.rk4_step(&s4, u[0], w, dt);
                }
                x.copy_from_slice(&s4);
            }
            Stepper::Linear {
                phi,
                gamma,
                noise_factor,
            } => {
                mat_vec(phi, &x, &mut tmp);
                mat_vec_add(gamma, &u, &mut tmp);
                if let Some(f) = noise_factor {
                    for v in xi.iter_mut() {
                        *v = rng.normal();
                    }
                    mat_vec_add(f, &xi, &mut tmp);
                }
                x.copy_from_slice(&tmp);
            }
        }
    }
    let count = steps.saturating_sub(first).max(1);
    let mean_sq =
        |v: &Vec<f64>| v[first.min(v.len())..].iter().map(|a| a * a).sum::<f64>() / count as f64;
    let moments = Moments {
        states: xs.iter().map(mean_sq).collect(),
        inputs: us.iter().map(mean_sq).collect(),
        samples: steps.saturating_sub(first),
    };
    Ok(SimResult {
        t,
        x: xs,
        u: us,
        moments,
        saturated_fraction: saturated as f64 / steps.max(1) as f64,
    })
}

/// The closed loop of a linear plant under sampled state feedback `u_k = K x_k` without noise
/// on the measurement and without saturation: `(Φ + Γ K, Q_d)` with `Q_d` the per-sample
/// process-noise covariance of intensity `W`. Its stationary covariance is
/// [`discrete_lyapunov`]`(Φ + Γ K, Q_d)`.
///
/// # Errors
/// Shapes, singular `E`.
pub fn sampled_state_feedback(
    plant: &Descriptor,
    k: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    h: f64,
) -> Result<(Mat<f64>, Mat<f64>), SimError> {
    let (n, m, _) = plant.dims();
    la::expect_shape("K", k, m, n, "m×n")?;
    let ss = plant.to_state_space()?;
    let (phi, gamma) = zoh(ss.a.as_ref(), ss.bu.as_ref(), h)?;
    let qd = noise_covariance(ss.a.as_ref(), ss.bw.as_ref(), w, h)?;
    Ok((phi + gamma * k, qd))
}

// ---------------------------------------------------------------------------------------------
// The article's experiment
// ---------------------------------------------------------------------------------------------

/// A digital controller with a name for reports and plots.
#[derive(Debug, Clone)]
pub struct NamedController {
    /// Short name, e.g. `"Algorithm 1"`.
    pub name: String,
    /// The controller.
    pub controller: DigitalController,
}

/// Plant states `[θ, θ̇, φ̇]` of the reduced model inside `x = [θ, φ, θ̇, φ̇]`.
pub const REDUCED_STATES: [usize; 3] = [0, 2, 3];

/// The article's controllers for the MIP with input weight `R = r`, all at sample time `h`:
///
/// * `Theorem 1 (4 states)`: `u = K x`, `Q = I₄` on the full polytope; θ and φ measured with
///   the noise variances σθ², σφ², the velocities exactly;
/// * `Theorem 1 (3 states)`: `u = K [θ, θ̇, φ̇]`, `Q = I₃` on the reduced polytope (θ noisy);
/// * `Algorithm 1`: that K with the Theorem 2 observer (`C = [0 1 0; 0 0 1]`,
///   `V = diag(0.01, 0.1)`, `W_F = [Ê⁻¹B̂u; 0]`), measuring `y = [θ̇; φ̇]` with variances
///   σθ², σφ²;
/// * `LQR (nominal)`: Table 5's nominal reduced-model LQR, state feedback like Theorem 1 (3);
/// * `LQG (nominal)`: that LQR gain with the nominal Kalman filter of (26) (process noise
///   through `Ê⁻¹B̂u`, `W = 1`, `V = diag(0.01, 0.1)`), measuring like Algorithm 1.
///
/// # Errors
/// Any design error.
pub fn mip_controllers(
    r: f64,
    options: &LmiOptions,
    h: f64,
) -> Result<Vec<NamedController>, SimError> {
    let full = mip::polytope_full()?;
    let red = mip::polytope_reduced()?;
    let rm = faer::mat![[r]];
    let i4 = Mat::<f64>::identity(4, 4);
    let i3 = Mat::<f64>::identity(3, 3);
    let c = mip::output_matrix();
    let v = mip::measurement_noise();
    let y_noise = [SIGMA2_THETA, SIGMA2_PHI];
    let red_noise = [SIGMA2_THETA, 0.0, 0.0];
    let mut out = Vec::new();
    let t4 = theorem1(full.vertices(), i4.as_ref(), rm.as_ref(), options)?;
    out.push(NamedController {
        name: "Theorem 1 (4 states)".into(),
        controller: DigitalController::state_feedback(
            t4.k.as_ref(),
            &[0, 1, 2, 3],
            4,
            &[SIGMA2_THETA, SIGMA2_PHI, 0.0, 0.0],
            h,
        )?,
    });
    let nominal = red.nominal();
    let w_f = mip::noise_weight_factor(nominal)?;
    let a1 = algorithm1(
        &red,
        i3.as_ref(),
        rm.as_ref(),
        c.as_ref(),
        w_f.as_ref(),
        v.as_ref(),
        options,
    )?;
    out.push(NamedController {
        name: "Theorem 1 (3 states)".into(),
        controller: DigitalController::state_feedback(
            a1.controller.k.as_ref(),
            &REDUCED_STATES,
            4,
            &red_noise,
            h,
        )?,
    });
    out.push(NamedController {
        name: "Algorithm 1".into(),
        controller: DigitalController::from_algorithm1(
            &a1.controller,
            &REDUCED_STATES,
            4,
            &y_noise,
            h,
        )?,
    });
    let ss = nominal.to_state_space()?;
    let reg = lqr(ss.a.as_ref(), ss.bu.as_ref(), i3.as_ref(), rm.as_ref())?;
    out.push(NamedController {
        name: "LQR (nominal)".into(),
        controller: DigitalController::state_feedback(
            reg.k.as_ref(),
            &REDUCED_STATES,
            4,
            &red_noise,
            h,
        )?,
    });
    let est = lqe(
        ss.a.as_ref(),
        ss.bu.as_ref(),
        c.as_ref(),
        faer::mat![[1.0]].as_ref(),
        v.as_ref(),
    )?;
    let nominal_ss = Descriptor::new(
        Mat::identity(3, 3),
        ss.a.clone(),
        ss.bu.clone(),
        ss.bw.clone(),
    )?;
    out.push(NamedController {
        name: "LQG (nominal)".into(),
        controller: DigitalController::observer(
            &nominal_ss,
            reg.k.as_ref(),
            est.l.as_ref(),
            c.as_ref(),
            &REDUCED_STATES,
            4,
            &y_noise,
            h,
        )?,
    });
    Ok(out)
}

/// One line of [`moments_table`].
#[derive(Debug, Clone, PartialEq)]
pub struct MomentRow {
    /// Controller name.
    pub controller: String,
    /// Plant description (`"nominal"` or `"vertex i"`).
    pub plant: String,
    /// `[E{θ²}, E{θ̇²}, E{φ²}, E{φ̇²}, E{u²}]`.
    pub moments: [f64; 5],
    /// Fraction of samples with a saturated voltage.
    pub saturated_fraction: f64,
}

/// The article's experimental values (Table 4, R = 1): `[E{θ²}, E{θ̇²}, E{φ²}, E{φ̇²}, E{u²}]`.
pub const ARTICLE_EXPERIMENT_R1: [f64; 5] = [0.0045, 0.0016, 1.2520, 0.0535, 1.2038];

/// Simulates every controller of [`mip_controllers`]`(r)` on the nonlinear MIP at the nominal
/// parameters and, with `vertices`, at the 4 vertices of the parameter box, with `cfg`.
///
/// # Errors
/// Design and simulation errors.
pub fn moments_table(
    r: f64,
    options: &LmiOptions,
    cfg: &SimConfig,
    vertices: bool,
) -> Result<Vec<MomentRow>, SimError> {
    let ctrls = mip_controllers(r, options, SAMPLE_TIME)?;
    let mut plants = vec![("nominal".to_string(), MipParameters::table1())];
    if vertices {
        for (i, v) in mip::parameter_space()?.vertices()?.iter().enumerate() {
            plants.push((format!("vertex {i}"), MipParameters::from_values(v)?));
        }
    }
    let mut rows = Vec::new();
    for nc in &ctrls {
        for (name, p) in &plants {
            let run = simulate(&Plant::nonlinear(p)?, &nc.controller, cfg)?;
            let moments = run
                .moments
                .mip_order()
                .ok_or_else(|| option("plant", "not the 4-state MIP"))?;
            rows.push(MomentRow {
                controller: nc.name.clone(),
                plant: name.clone(),
                moments,
                saturated_fraction: run.saturated_fraction,
            });
        }
    }
    Ok(rows)
}

/// Formats [`moments_table`] rows beside the article's experiment.
pub fn moments_text(rows: &[MomentRow]) -> String {
    let mut s = format!(
        "{:<22} {:<9} {:>10} {:>10} {:>10} {:>10} {:>10} {:>6}\n",
        "controller", "plant", "E{θ²}", "E{θ̇²}", "E{φ²}", "E{φ̇²}", "E{u²}", "sat%"
    );
    let a = ARTICLE_EXPERIMENT_R1;
    s += &format!(
        "{:<22} {:<9} {:>10.4e} {:>10.4e} {:>10.4e} {:>10.4e} {:>10.4e} {:>6}\n",
        "article (exp., R = 1)", "robot", a[0], a[1], a[2], a[3], a[4], "-"
    );
    for r in rows {
        let m = r.moments;
        s += &format!(
            "{:<22} {:<9} {:>10.4e} {:>10.4e} {:>10.4e} {:>10.4e} {:>10.4e} {:>6.2}\n",
            r.controller,
            r.plant,
            m[0],
            m[1],
            m[2],
            m[3],
            m[4],
            100.0 * r.saturated_fraction
        );
    }
    s
}
