//! The mobile inverted pendulum (MIP) robot of the article (spec §7), in SI units exactly as
//! printed in Table 1.
//!
//! `z = [θ; φ]` (body angle, wheel angle), `u` = motor voltage. With `g = 9.81`:
//!
//! ```text
//! a = r²(m_b + 2 m_w) + 2 I_w     b = m_b r ℓ     c = I_b + m_b ℓ²
//! d = m_b g ℓ                     e = 2 G_r t_m / V_max     f = 2 G_r² C_m
//! M = (a c − b²) I₂,  D = f [a+b, −(a+b); −(b+c), b+c],  S = [−a d, 0; b d, 0]
//! B = e [−(a+b); b+c],  F = 10⁻⁶ [1; 1]
//! ```
//!
//! Full descriptor state `x = [θ, φ, θ̇, φ̇]`; the reduced model drops φ (state index
//! [`PHI_INDEX`]) and is measured by `C = [0 1 0; 0 0 1]` (`y = [θ̇; φ̇]`).
//! Uncertainty: I_b, I_w, t_m, C_m are ±4 %; I_b & I_w move together and t_m & C_m move
//! together, giving N = 4 vertices.

use faer::Mat;

use crate::model::{
    Descriptor, ModelError, Parameter, ParameterSpace, ParameterValues, Polytope, SecondOrder,
};

/// Gravitational acceleration used by the article, m/s².
pub const GRAVITY: f64 = 9.81;
/// Index of the wheel angle φ in the full state `x = [θ, φ, θ̇, φ̇]`.
pub const PHI_INDEX: usize = 1;
/// Relative uncertainty of I_b, I_w, t_m, C_m (Table 1: ±4 %).
pub const RELATIVE_UNCERTAINTY: f64 = 0.04;

/// Physical parameters of the MIP (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MipParameters {
    /// Wheel radius r, m.
    pub r: f64,
    /// Distance wheel axis – body centre of mass ℓ, m.
    pub l: f64,
    /// Wheel mass m_w, kg.
    pub m_w: f64,
    /// Body mass m_b, kg.
    pub m_b: f64,
    /// Battery voltage V_max, V.
    pub v_max: f64,
    /// Gear ratio G_r.
    pub g_r: f64,
    /// Body inertia I_b, kg·m².
    pub i_b: f64,
    /// Wheel inertia I_w, kg·m².
    pub i_w: f64,
    /// Motor stall torque t_m, N·m.
    pub t_m: f64,
    /// Motor damping constant C_m, N·m·s.
    pub c_m: f64,
    /// Gravitational acceleration g, m/s².
    pub g: f64,
}

/// The scalar coefficients `a … f` of the model and `a c − b²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MipCoefficients {
    /// `a = r²(m_b + 2 m_w) + 2 I_w`.
    pub a: f64,
    /// `b = m_b r ℓ`.
    pub b: f64,
    /// `c = I_b + m_b ℓ²`.
    pub c: f64,
    /// `d = m_b g ℓ`.
    pub d: f64,
    /// `e = 2 G_r t_m / V_max`.
    pub e: f64,
    /// `f = 2 G_r² C_m`.
    pub f: f64,
    /// `a c − b²` (the determinant of the mass matrix `[c b; b a]`).
    pub det: f64,
}

impl Default for MipParameters {
    fn default() -> Self {
        Self::table1()
    }
}

impl MipParameters {
    /// Table 1 as printed: r = 34 mm, ℓ = 46 mm, m_w = 27 g, m_b = 263 g, V_max = 7.4 V,
    /// G_r = 35.57, I_b = 4.98e-4 kg·m², I_w = 6.13e-5 kg·m², t_m = 0.0027 N·m,
    /// C_m = 2.39e-6 N·m·s, g = 9.81.
    pub fn table1() -> Self {
        Self {
            r: 0.034,
            l: 0.046,
            m_w: 0.027,
            m_b: 0.263,
            v_max: 7.4,
            g_r: 35.57,
            i_b: 4.98e-4,
            i_w: 6.13e-5,
            t_m: 0.0027,
            c_m: 2.39e-6,
            g: GRAVITY,
        }
    }

    /// Reads the parameters from values named `r, l, m_w, m_b, V_max, G_r, I_b, I_w, t_m,
    /// C_m, g` (as produced by [`parameter_space`]).
    ///
    /// # Errors
    /// Unknown names, or a value that is not finite and positive.
    pub fn from_values(v: &ParameterValues) -> Result<Self, ModelError> {
        let p = Self {
            r: v.get("r")?,
            l: v.get("l")?,
            m_w: v.get("m_w")?,
            m_b: v.get("m_b")?,
            v_max: v.get("V_max")?,
            g_r: v.get("G_r")?,
            i_b: v.get("I_b")?,
            i_w: v.get("I_w")?,
            t_m: v.get("t_m")?,
            c_m: v.get("C_m")?,
            g: v.get("g")?,
        };
        p.validate()?;
        Ok(p)
    }

    fn named(&self) -> [(&'static str, f64); 11] {
        [
            ("r", self.r),
            ("l", self.l),
            ("m_w", self.m_w),
            ("m_b", self.m_b),
            ("V_max", self.v_max),
            ("G_r", self.g_r),
            ("I_b", self.i_b),
            ("I_w", self.i_w),
            ("t_m", self.t_m),
            ("C_m", self.c_m),
            ("g", self.g),
        ]
    }

    /// Checks every parameter is finite and positive.
    ///
    /// # Errors
    /// [`ModelError::Parameter`] naming the first offending parameter.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (name, v) in self.named() {
            if !(v.is_finite() && v > 0.0) {
                return Err(ModelError::Parameter {
                    name: name.into(),
                    reason: format!("must be finite and positive, got {v}"),
                });
            }
        }
        Ok(())
    }

    /// The coefficients `a … f` and `a c − b²`.
    pub fn coefficients(&self) -> MipCoefficients {
        let a = self.r * self.r * (self.m_b + 2.0 * self.m_w) + 2.0 * self.i_w;
        let b = self.m_b * self.r * self.l;
        let c = self.i_b + self.m_b * self.l * self.l;
        let d = self.m_b * self.g * self.l;
        let e = 2.0 * self.g_r * self.t_m / self.v_max;
        let f = 2.0 * self.g_r * self.g_r * self.c_m;
        MipCoefficients {
            a,
            b,
            c,
            d,
            e,
            f,
            det: a * c - b * b,
        }
    }

    /// The second-order model `M z̈ + D ż + S z = B u + F w` with `z = [θ; φ]`.
    ///
    /// # Errors
    /// [`ModelError::Parameter`] for non-positive / non-finite parameters.
    pub fn second_order(&self) -> Result<SecondOrder, ModelError> {
        self.validate()?;
        let MipCoefficients {
            a,
            b,
            c,
            d,
            e,
            f,
            det,
            ..
        } = self.coefficients();
        let m = faer::mat![[det, 0.0], [0.0, det]];
        let dm = faer::mat![[f * (a + b), -f * (a + b)], [-f * (b + c), f * (b + c)]];
        let s = faer::mat![[-a * d, 0.0], [b * d, 0.0]];
        let bm = faer::mat![[-e * (a + b)], [e * (b + c)]];
        let fm = faer::mat![[1e-6], [1e-6]];
        SecondOrder::new(m, dm, s, bm, fm)
    }

    /// Full descriptor model, `x = [θ, φ, θ̇, φ̇]` (4 states).
    ///
    /// # Errors
    /// As [`MipParameters::second_order`].
    pub fn descriptor_full(&self) -> Result<Descriptor, ModelError> {
        Ok(self.second_order()?.to_descriptor())
    }

    /// Reduced descriptor model, `x = [θ, θ̇, φ̇]` (φ's row and column dropped).
    ///
    /// # Errors
    /// As [`MipParameters::second_order`].
    pub fn descriptor_reduced(&self) -> Result<Descriptor, ModelError> {
        self.descriptor_full()?.remove_state(PHI_INDEX)
    }
}

/// The parameter space of Table 1: r, ℓ, m_w, m_b, V_max, G_r, g fixed; I_b, I_w, t_m, C_m
/// ±4 %; groups {I_b, I_w} and {t_m, C_m} (group 0 is the vertex index's bit 0).
///
/// # Errors
/// Never for the built-in data (kept fallible for uniformity).
pub fn parameter_space() -> Result<ParameterSpace, ModelError> {
    parameter_space_for(&MipParameters::table1(), RELATIVE_UNCERTAINTY)
}

/// As [`parameter_space`] with other nominal values and relative uncertainty `rel`.
///
/// # Errors
/// [`ModelError::Parameter`] for invalid values.
pub fn parameter_space_for(p: &MipParameters, rel: f64) -> Result<ParameterSpace, ModelError> {
    p.validate()?;
    let mut s = ParameterSpace::new();
    for (name, v) in p.named() {
        let par = match name {
            "I_b" | "I_w" | "t_m" | "C_m" => Parameter::relative(name, v, rel)?,
            _ => Parameter::fixed(name, v)?,
        };
        s.push(par)?;
    }
    if rel > 0.0 {
        s.group(&["I_b", "I_w"])?;
        s.group(&["t_m", "C_m"])?;
    }
    Ok(s)
}

/// The 4-vertex polytope of full (4-state) descriptor models; nominal = mean of the vertices.
///
/// # Errors
/// Never for the built-in data.
pub fn polytope_full() -> Result<Polytope, ModelError> {
    Polytope::from_parameters(parameter_space()?, |v| {
        MipParameters::from_values(v)?.descriptor_full()
    })
}

/// The 4-vertex polytope of reduced (3-state, φ dropped) descriptor models; nominal = mean of
/// the vertices.
///
/// # Errors
/// Never for the built-in data.
pub fn polytope_reduced() -> Result<Polytope, ModelError> {
    Polytope::from_parameters(parameter_space()?, |v| {
        MipParameters::from_values(v)?.descriptor_reduced()
    })
}

/// Output matrix of the reduced model, `C = [0 1 0; 0 0 1]` (`y = [θ̇; φ̇]`).
pub fn output_matrix() -> Mat<f64> {
    faer::mat![[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
}

/// Measurement-noise weight `V = diag(0.01, 0.1)` (Table 4).
pub fn measurement_noise() -> Mat<f64> {
    faer::mat![[0.01, 0.0], [0.0, 0.1]]
}

/// Process-noise input of the nominal model, `Ê⁻¹B̂u` (n×m).
///
/// # Errors
/// [`ModelError::SingularE`].
pub fn nominal_noise_input(nominal: &Descriptor) -> Result<Mat<f64>, ModelError> {
    Ok(nominal.to_state_space()?.bu)
}

/// Theorem 2's noise weight factor `W_F = [Ê⁻¹B̂u; 0_{n×m}]` (2n×m; 6×1 for the reduced MIP):
/// noise on the observer-error part of `x̄ = [e; x]` only.
///
/// # Errors
/// [`ModelError::SingularE`].
pub fn noise_weight_factor(nominal: &Descriptor) -> Result<Mat<f64>, ModelError> {
    let g = nominal_noise_input(nominal)?;
    let (n, m) = (g.nrows(), g.ncols());
    let mut wf = Mat::zeros(2 * n, m);
    wf.as_mut().submatrix_mut(0, 0, n, m).copy_from(&g);
    Ok(wf)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rounds to `digits` significant digits.
    fn sig(x: f64, digits: i32) -> f64 {
        let p = digits - 1 - x.abs().log10().floor() as i32;
        let s = 10f64.powi(p);
        (x * s).round() / s
    }

    #[test]
    fn nominal_coefficients_match_spec() {
        let c = MipParameters::table1().coefficients();
        assert_eq!(sig(c.a, 5), 4.8905e-4);
        assert_eq!(sig(c.b, 5), 4.1133e-4);
        assert_eq!(sig(c.c, 6), 1.05451e-3);
        assert_eq!(sig(c.d, 6), 0.118681);
        assert_eq!(sig(c.e, 6), 0.0259565);
        assert_eq!(sig(c.f, 6), 6.04778e-3);
        assert_eq!(sig(c.det, 6), 3.46515e-7);
    }

    #[test]
    fn shapes_and_vertices() {
        let full = polytope_full().unwrap();
        assert_eq!(full.vertices().len(), 4);
        assert_eq!(full.nominal().dims(), (4, 1, 1));
        let red = polytope_reduced().unwrap();
        assert_eq!(red.nominal().dims(), (3, 1, 1));
        // Bw = [0; 0; 1e-6; 1e-6].
        let bw = full.nominal().bw();
        assert_eq!(bw[(2, 0)], 1e-6);
        assert_eq!(bw[(0, 0)], 0.0);
        // Vertex 0: both groups at min.
        let v0 = &full.vertex_values()[0];
        assert!((v0.get("I_b").unwrap() - 4.98e-4 * 0.96).abs() < 1e-18);
        assert!((v0.get("C_m").unwrap() - 2.39e-6 * 0.96).abs() < 1e-20);
        let v3 = &full.vertex_values()[3];
        assert!((v3.get("I_w").unwrap() - 6.13e-5 * 1.04).abs() < 1e-18);
        assert!((v3.get("t_m").unwrap() - 0.0027 * 1.04).abs() < 1e-18);
        let wf = noise_weight_factor(red.nominal()).unwrap();
        assert_eq!((wf.nrows(), wf.ncols()), (6, 1));
        assert_eq!(wf[(4, 0)], 0.0);
    }

    #[test]
    fn invalid_parameters_rejected() {
        let mut p = MipParameters::table1();
        p.i_b = f64::NAN;
        assert!(p.second_order().is_err());
        p.i_b = -1.0;
        let e = p.descriptor_full().unwrap_err();
        assert!(e.to_string().contains("I_b"));
    }
}
