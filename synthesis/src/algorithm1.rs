//! Algorithm 1 of the article (spec §6) and the closed loops of §2.
//!
//! 1. Build the vertex set `(E_i, A_i, Bu_i, Bw_i)`; 2. solve Theorem 1 → `K`;
//! 3. solve Theorem 2 with that `K` → `L`; 4. the controller is `(K, L, Ê, Â, B̂u, C)`:
//!
//! ```text
//! Ê x̂' = Â x̂ + B̂u u + Ê L (ŷ − y),   ŷ = C x̂,   u = K x̂
//! ```
//!
//! Its closed loop with a plant `(E, A, Bu, Bw)` at any parameter value is, with
//! `x̄ = [e; x]`, `e = x − x̂`, `Ē x̄' = (Ã + Ē L̃ C̃) x̄ + B̃w w`, i.e. the state matrix
//! `Ē⁻¹Ã + L̃ C̃` ([`Controller::closed_loop`]).
//!
//! The Theorem 1/2 LMIs are not affine in the parameters (`E P Eᵀ`, `A P Eᵀ`), so their holding
//! at the vertices does not prove stability inside the box (spec §8): check a grid too
//! ([`stability_on`]).

use std::time::Duration;

use faer::{c64, Mat, MatRef};

use crate::la;
use crate::model::{Descriptor, ParameterValues, Polytope};
use crate::theorem1::{DesignError, LmiOptions, Theorem1Solution};
use crate::theorem2::{augmented_a, augmented_e, Theorem2Solution};

/// The observer-based controller `(K, L, Ê, Â, B̂u, C)` of §2.
#[derive(Debug, Clone)]
pub struct Controller {
    /// State-feedback gain `K` (m×n), `u = K x̂`.
    pub k: Mat<f64>,
    /// Observer gain `L` (n×q), correction `Ê L (ŷ − y)`.
    pub l: Mat<f64>,
    /// The nominal model `(Ê, Â, B̂u, B̂w)` used inside the observer.
    pub nominal: Descriptor,
    /// Output matrix `C` (q×n).
    pub c: Mat<f64>,
}

/// The result of [`algorithm1`]: the controller and both stages' solutions.
#[derive(Debug, Clone)]
pub struct Algorithm1Result {
    /// The controller.
    pub controller: Controller,
    /// Stage 1 (Theorem 1).
    pub stage1: Theorem1Solution,
    /// Stage 2 (Theorem 2).
    pub stage2: Theorem2Solution,
}

impl Algorithm1Result {
    /// Total SDP solve time of both stages.
    pub fn solve_time(&self) -> Duration {
        self.stage1.solve_time + self.stage2.solve_time
    }
}

impl Controller {
    /// The state matrix `Ē⁻¹(Ã + Ē L̃ C̃) = Ē⁻¹Ã + L̃ C̃` (2n×2n) of the closed loop with
    /// `plant`, in the coordinates `x̄ = [e; x]`.
    ///
    /// # Errors
    /// [`DesignError::Shape`] when the plant's sizes differ from the controller's,
    /// [`DesignError::Singular`] when `Ē` is singular.
    pub fn closed_loop(&self, plant: &Descriptor) -> Result<Mat<f64>, DesignError> {
        let n = self.nominal.n();
        if plant.dims() != self.nominal.dims() {
            return Err(DesignError::Shape {
                matrix: "plant (n, m)".into(),
                expected: format!(
                    "{:?} like the controller's nominal model",
                    self.nominal.dims()
                ),
                rows: plant.n(),
                cols: plant.inputs(),
            });
        }
        let eb = augmented_e(plant, &self.nominal);
        let at = augmented_a(plant, &self.nominal, self.k.as_ref());
        let mut acl =
            la::solve_checked(eb.as_ref(), at.as_ref()).ok_or_else(|| DesignError::Singular {
                matrix: "Ē".into(),
                what: "the closed loop Ē⁻¹(Ã + Ē L̃ C̃)".into(),
            })?;
        let lc = &self.l * &self.c;
        for j in 0..n {
            for i in 0..n {
                acl[(i, j)] += lc[(i, j)];
            }
        }
        Ok(acl)
    }
}

/// The state-feedback closed loop `E⁻¹(A + Bu K)` (n×n).
///
/// # Errors
/// [`DesignError::Shape`], [`DesignError::Singular`] (`E` singular).
pub fn state_feedback_closed_loop(
    plant: &Descriptor,
    k: MatRef<'_, f64>,
) -> Result<Mat<f64>, DesignError> {
    if k.nrows() != plant.inputs() || k.ncols() != plant.n() {
        return Err(DesignError::Shape {
            matrix: "K".into(),
            expected: format!("{}×{} (m×n)", plant.inputs(), plant.n()),
            rows: k.nrows(),
            cols: k.ncols(),
        });
    }
    let acl = plant.a() + plant.bu() * k;
    la::solve_checked(plant.e(), acl.as_ref()).ok_or_else(|| DesignError::Singular {
        matrix: "E".into(),
        what: "E⁻¹(A + Bu K)".into(),
    })
}

/// The spectral abscissa `max Re λ(M)`.
///
/// # Errors
/// [`DesignError::Eigenvalues`].
pub fn spectral_abscissa(m: MatRef<'_, f64>) -> Result<f64, DesignError> {
    let eigs: Vec<c64> =
        la::eigenvalues(m).ok_or_else(|| DesignError::Eigenvalues("the closed loop".into()))?;
    Ok(la::max_real_part(&eigs))
}

/// The worst closed-loop spectral abscissa over a set of plants.
#[derive(Debug, Clone)]
pub struct StabilityCheck {
    /// Number of plants checked.
    pub points: usize,
    /// `max Re λ` over all of them.
    pub max_real_part: f64,
    /// The parameter values where it is attained.
    pub worst: Option<ParameterValues>,
}

impl StabilityCheck {
    /// `true` when every closed loop checked is Hurwitz.
    pub fn stable(&self) -> bool {
        self.max_real_part < 0.0
    }
}

/// Evaluates `closed_loop` at every `(values, plant)` and returns the worst spectral abscissa.
///
/// # Errors
/// Errors of `closed_loop` or of the eigenvalue computation.
pub fn stability_on<F>(
    plants: &[(ParameterValues, Descriptor)],
    mut closed_loop: F,
) -> Result<StabilityCheck, DesignError>
where
    F: FnMut(&Descriptor) -> Result<Mat<f64>, DesignError>,
{
    let mut out = StabilityCheck {
        points: 0,
        max_real_part: f64::NEG_INFINITY,
        worst: None,
    };
    for (v, d) in plants {
        let a = spectral_abscissa(closed_loop(d)?.as_ref())?;
        out.points += 1;
        if a > out.max_real_part || out.worst.is_none() {
            out.max_real_part = a.max(out.max_real_part);
            out.worst = Some(v.clone());
        }
    }
    Ok(out)
}

/// The vertices of a polytope paired with their parameter values (for [`stability_on`]).
pub fn vertex_points(poly: &Polytope) -> Vec<(ParameterValues, Descriptor)> {
    poly.vertex_values()
        .iter()
        .cloned()
        .zip(poly.vertices().iter().cloned())
        .collect()
}

/// Algorithm 1: Theorem 1 on the vertex set with `(Q, R)` → `K`, then Theorem 2 with that `K`,
/// `C`, `W_F`, `V` → `L`; the controller uses the polytope's nominal model.
///
/// # Errors
/// Errors of either stage.
pub fn algorithm1(
    poly: &Polytope,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    w_f: MatRef<'_, f64>,
    v: MatRef<'_, f64>,
    options: &LmiOptions,
) -> Result<Algorithm1Result, DesignError> {
    let stage1 = crate::theorem1::theorem1(poly.vertices(), q, r, options)?;
    let stage2 = crate::theorem2::theorem2(
        poly.vertices(),
        poly.nominal(),
        stage1.k.as_ref(),
        c,
        w_f,
        v,
        options,
    )?;
    Ok(Algorithm1Result {
        controller: Controller {
            k: stage1.k.clone(),
            l: stage2.l.clone(),
            nominal: poly.nominal().clone(),
            c: c.to_owned(),
        },
        stage1,
        stage2,
    })
}
