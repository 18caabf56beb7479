//! Plant models (spec §1).
//!
//! * [`SecondOrder`]: `M z̈ + D ż + S z = B u + F w`, `z ∈ Rⁿ`, `u ∈ Rᵐ`, `w ∈ Rᵖ`;
//! * [`Descriptor`]: `E ẋ = A x + Bu u + Bw w`, obtained with `x = [z; ż]` as
//!   `E = [I 0; 0 M]`, `A = [0 I; −S −D]`, `Bu = [0; B]`, `Bw = [0; F]`;
//! * [`StateSpace`]: `ẋ = E⁻¹A x + E⁻¹Bu u + E⁻¹Bw w`;
//! * [`ParameterSpace`] / [`Polytope`]: the vertex set `(E_i, A_i, Bu_i, Bw_i), i = 1..N`, built
//!   from the extreme values of uncertain physical parameters, with the nominal ("hat") model
//!   `Ê, Â, B̂u` and a grid over the parameter box for analysis.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use faer::{Mat, MatRef};
use thiserror::Error;

use crate::error::{NonFiniteError, ShapeError};
use crate::la;

/// Errors of model construction and manipulation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// A matrix has the wrong shape.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// A matrix contains NaN or ±∞.
    #[error(transparent)]
    NonFinite(#[from] NonFiniteError),
    /// `E` is singular, so `E⁻¹` does not exist.
    #[error("E ({n}×{n}) is singular (σ_min/σ_max = {rcond:.3e}); no state-space form")]
    SingularE {
        /// Order of E.
        n: usize,
        /// Reciprocal condition number.
        rcond: f64,
    },
    /// State index out of range.
    #[error("state index {index} out of range for a descriptor with {n} states")]
    StateIndex {
        /// Requested index.
        index: usize,
        /// Number of states.
        n: usize,
    },
    /// Invalid parameter definition (bad interval, duplicate name, …).
    #[error("parameter `{name}`: {reason}")]
    Parameter {
        /// Parameter name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A parameter name was not found.
    #[error("unknown parameter `{name}`")]
    UnknownParameter {
        /// The name looked up.
        name: String,
    },
    /// Grid or vertex request is invalid.
    #[error("{0}")]
    Request(String),
    /// The vertex models do not all have the same dimensions.
    #[error("model at parameter point {index} has dimensions {found} but the first model has {expected}")]
    InconsistentVertices {
        /// Index of the offending point.
        index: usize,
        /// `n, m, p` of the first model.
        expected: String,
        /// `n, m, p` of the offending one.
        found: String,
    },
    /// The user-supplied model builder failed.
    #[error("model builder failed: {0}")]
    Builder(String),
}

/// Second-order model `M z̈ + D ż + S z = B u + F w` (n generalised coordinates, m inputs,
/// p disturbances).
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrder {
    m: Mat<f64>,
    d: Mat<f64>,
    s: Mat<f64>,
    b: Mat<f64>,
    f: Mat<f64>,
}

impl SecondOrder {
    /// Builds and validates the model: `M, D, S` n×n, `B` n×m, `F` n×p, all finite.
    ///
    /// # Errors
    /// [`ModelError::Shape`] naming the matrix and sizes, [`ModelError::NonFinite`].
    pub fn new(
        m: Mat<f64>,
        d: Mat<f64>,
        s: Mat<f64>,
        b: Mat<f64>,
        f: Mat<f64>,
    ) -> Result<Self, ModelError> {
        let n = la::expect_square("M", m.as_ref())?;
        la::expect_shape("D", d.as_ref(), n, n, "n×n like M")?;
        la::expect_shape("S", s.as_ref(), n, n, "n×n like M")?;
        if b.nrows() != n {
            return Err(ShapeError {
                matrix: "B".into(),
                expected: format!("{n}×m (n = {n} rows like M)"),
                rows: b.nrows(),
                cols: b.ncols(),
            }
            .into());
        }
        if f.nrows() != n {
            return Err(ShapeError {
                matrix: "F".into(),
                expected: format!("{n}×p (n = {n} rows like M)"),
                rows: f.nrows(),
                cols: f.ncols(),
            }
            .into());
        }
        for (name, x) in [("M", &m), ("D", &d), ("S", &s), ("B", &b), ("F", &f)] {
            la::expect_finite(name, x.as_ref())?;
        }
        Ok(Self { m, d, s, b, f })
    }

    /// Mass matrix `M` (n×n).
    pub fn m(&self) -> MatRef<'_, f64> {
        self.m.as_ref()
    }
    /// Damping matrix `D` (n×n).
    pub fn d(&self) -> MatRef<'_, f64> {
        self.d.as_ref()
    }
    /// Stiffness matrix `S` (n×n).
    pub fn s(&self) -> MatRef<'_, f64> {
        self.s.as_ref()
    }
    /// Input matrix `B` (n×m).
    pub fn b(&self) -> MatRef<'_, f64> {
        self.b.as_ref()
    }
    /// Disturbance matrix `F` (n×p).
    pub fn f(&self) -> MatRef<'_, f64> {
        self.f.as_ref()
    }
    /// Number of generalised coordinates n.
    pub fn n(&self) -> usize {
        self.m.nrows()
    }

    /// Descriptor form with `x = [z; ż]` (2n states):
    /// `E = [I 0; 0 M]`, `A = [0 I; −S −D]`, `Bu = [0; B]`, `Bw = [0; F]`.
    pub fn to_descriptor(&self) -> Descriptor {
        let n = self.n();
        let eye = Mat::<f64>::identity(n, n);
        let z = Mat::<f64>::zeros(n, n);
        let e = la::block2(eye.as_ref(), z.as_ref(), z.as_ref(), self.m.as_ref());
        let neg_s = -&self.s;
        let neg_d = -&self.d;
        let a = la::block2(z.as_ref(), eye.as_ref(), neg_s.as_ref(), neg_d.as_ref());
        let bu = la::vstack(
            Mat::<f64>::zeros(n, self.b.ncols()).as_ref(),
            self.b.as_ref(),
        );
        let bw = la::vstack(
            Mat::<f64>::zeros(n, self.f.ncols()).as_ref(),
            self.f.as_ref(),
        );
        Descriptor { e, a, bu, bw }
    }
}

impl From<SecondOrder> for Descriptor {
    fn from(s: SecondOrder) -> Self {
        s.to_descriptor()
    }
}

/// Descriptor model `E ẋ = A x + Bu u + Bw w` (n states, m inputs, p disturbances).
#[derive(Debug, Clone, PartialEq)]
pub struct Descriptor {
    e: Mat<f64>,
    a: Mat<f64>,
    bu: Mat<f64>,
    bw: Mat<f64>,
}

/// State-space model `ẋ = A x + Bu u + Bw w` (the descriptor form multiplied by `E⁻¹`).
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// `E⁻¹A` (n×n).
    pub a: Mat<f64>,
    /// `E⁻¹Bu` (n×m).
    pub bu: Mat<f64>,
    /// `E⁻¹Bw` (n×p).
    pub bw: Mat<f64>,
}

impl Descriptor {
    /// Builds and validates `E ẋ = A x + Bu u + Bw w`: `E, A` n×n, `Bu` n×m, `Bw` n×p.
    /// `E` may be singular here (only [`Descriptor::to_state_space`] needs `E⁻¹`).
    ///
    /// # Errors
    /// [`ModelError::Shape`], [`ModelError::NonFinite`].
    pub fn new(e: Mat<f64>, a: Mat<f64>, bu: Mat<f64>, bw: Mat<f64>) -> Result<Self, ModelError> {
        let n = la::expect_square("E", e.as_ref())?;
        la::expect_shape("A", a.as_ref(), n, n, "n×n like E")?;
        for (name, x) in [("Bu", &bu), ("Bw", &bw)] {
            if x.nrows() != n {
                return Err(ShapeError {
                    matrix: name.into(),
                    expected: format!("{n}×k (n = {n} rows like E)"),
                    rows: x.nrows(),
                    cols: x.ncols(),
                }
                .into());
            }
        }
        for (name, x) in [("E", &e), ("A", &a), ("Bu", &bu), ("Bw", &bw)] {
            la::expect_finite(name, x.as_ref())?;
        }
        Ok(Self { e, a, bu, bw })
    }

    /// `E` (n×n).
    pub fn e(&self) -> MatRef<'_, f64> {
        self.e.as_ref()
    }
    /// `A` (n×n).
    pub fn a(&self) -> MatRef<'_, f64> {
        self.a.as_ref()
    }
    /// `Bu` (n×m).
    pub fn bu(&self) -> MatRef<'_, f64> {
        self.bu.as_ref()
    }
    /// `Bw` (n×p).
    pub fn bw(&self) -> MatRef<'_, f64> {
        self.bw.as_ref()
    }
    /// Number of states n.
    pub fn n(&self) -> usize {
        self.e.nrows()
    }
    /// Number of inputs m.
    pub fn inputs(&self) -> usize {
        self.bu.ncols()
    }
    /// Number of disturbances p.
    pub fn disturbances(&self) -> usize {
        self.bw.ncols()
    }
    /// `(E, A, Bu, Bw)` by value.
    pub fn into_parts(self) -> (Mat<f64>, Mat<f64>, Mat<f64>, Mat<f64>) {
        (self.e, self.a, self.bu, self.bw)
    }

    /// Drops state `k` (0-based): row and column `k` of `E` and `A`, row `k` of `Bu` and `Bw`.
    /// The article drops the wheel angle φ of the MIP this way (spec §7).
    ///
    /// # Errors
    /// [`ModelError::StateIndex`] if `k ≥ n`.
    pub fn remove_state(&self, k: usize) -> Result<Descriptor, ModelError> {
        let n = self.n();
        if k >= n {
            return Err(ModelError::StateIndex { index: k, n });
        }
        let keep: Vec<usize> = (0..n).filter(|&i| i != k).collect();
        let sq = |m: &Mat<f64>| Mat::from_fn(n - 1, n - 1, |i, j| m[(keep[i], keep[j])]);
        let rows = |m: &Mat<f64>| Mat::from_fn(n - 1, m.ncols(), |i, j| m[(keep[i], j)]);
        Ok(Descriptor {
            e: sq(&self.e),
            a: sq(&self.a),
            bu: rows(&self.bu),
            bw: rows(&self.bw),
        })
    }

    /// `(E⁻¹A, E⁻¹Bu, E⁻¹Bw)`.
    ///
    /// # Errors
    /// [`ModelError::SingularE`] when `σ_min(E)/σ_max(E)` is below `16·n·ε`.
    pub fn to_state_space(&self) -> Result<StateSpace, ModelError> {
        let n = self.n();
        let rc = la::rcond(self.e.as_ref());
        let err = ModelError::SingularE { n, rcond: rc };
        if rc <= la::singular_threshold(n) {
            return Err(err);
        }
        let solve = |b: &Mat<f64>| la::solve_checked(self.e.as_ref(), b.as_ref());
        Ok(StateSpace {
            a: solve(&self.a).ok_or(err.clone())?,
            bu: solve(&self.bu).ok_or(err.clone())?,
            bw: solve(&self.bw).ok_or(err)?,
        })
    }

    /// `(n, m, p)`.
    pub fn dims(&self) -> (usize, usize, usize) {
        (self.n(), self.inputs(), self.disturbances())
    }

    /// Entry-wise mean of descriptors of equal dimensions (the article's nominal model).
    ///
    /// # Errors
    /// [`ModelError::Request`] for an empty list, [`ModelError::InconsistentVertices`].
    pub fn mean(models: &[Descriptor]) -> Result<Descriptor, ModelError> {
        let first = models
            .first()
            .ok_or_else(|| ModelError::Request("mean of an empty list of models".into()))?;
        check_consistent(models)?;
        let k = models.len() as f64;
        let avg = |f: &dyn Fn(&Descriptor) -> &Mat<f64>| {
            let mut acc = Mat::<f64>::zeros(f(first).nrows(), f(first).ncols());
            for d in models {
                acc += f(d);
            }
            acc * (1.0 / k)
        };
        Ok(Descriptor {
            e: avg(&|d| &d.e),
            a: avg(&|d| &d.a),
            bu: avg(&|d| &d.bu),
            bw: avg(&|d| &d.bw),
        })
    }
}

fn check_consistent(models: &[Descriptor]) -> Result<(), ModelError> {
    if let Some(first) = models.first() {
        let dims = first.dims();
        for (i, d) in models.iter().enumerate() {
            if d.dims() != dims {
                return Err(ModelError::InconsistentVertices {
                    index: i,
                    expected: format!("{:?}", dims),
                    found: format!("{:?}", d.dims()),
                });
            }
        }
    }
    Ok(())
}

/// One physical parameter: a nominal value and an interval `[lower, upper]` containing it
/// (`lower = upper` for a fixed, certain parameter).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    name: String,
    nominal: f64,
    lower: f64,
    upper: f64,
}

impl Parameter {
    /// A certain parameter.
    ///
    /// # Errors
    /// [`ModelError::Parameter`] for a non-finite value or empty name.
    pub fn fixed(name: &str, value: f64) -> Result<Self, ModelError> {
        Self::interval(name, value, value, value)
    }

    /// A parameter with nominal value and interval `lower ≤ nominal ≤ upper`.
    ///
    /// # Errors
    /// [`ModelError::Parameter`] for non-finite values, `lower > upper`, or a nominal outside.
    pub fn interval(name: &str, nominal: f64, lower: f64, upper: f64) -> Result<Self, ModelError> {
        let bad = |reason: String| ModelError::Parameter {
            name: name.to_string(),
            reason,
        };
        if name.is_empty() {
            return Err(bad("empty name".into()));
        }
        if !(nominal.is_finite() && lower.is_finite() && upper.is_finite()) {
            return Err(bad(format!(
                "non-finite value (nominal {nominal}, interval [{lower}, {upper}])"
            )));
        }
        if lower > upper || nominal < lower || nominal > upper {
            return Err(bad(format!(
                "need lower ≤ nominal ≤ upper, got {lower} ≤ {nominal} ≤ {upper}"
            )));
        }
        Ok(Self {
            name: name.to_string(),
            nominal,
            lower,
            upper,
        })
    }

    /// `nominal·(1 ± rel)`, e.g. `rel = 0.04` for the ±4 % of Table 1.
    ///
    /// # Errors
    /// [`ModelError::Parameter`] for `rel < 0` or non-finite values.
    pub fn relative(name: &str, nominal: f64, rel: f64) -> Result<Self, ModelError> {
        if !(rel.is_finite() && rel >= 0.0) {
            return Err(ModelError::Parameter {
                name: name.to_string(),
                reason: format!("relative uncertainty must be finite and ≥ 0, got {rel}"),
            });
        }
        let (a, b) = (nominal * (1.0 - rel), nominal * (1.0 + rel));
        Self::interval(name, nominal, a.min(b), a.max(b))
    }

    /// Name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Nominal value.
    pub fn nominal(&self) -> f64 {
        self.nominal
    }
    /// Lower bound.
    pub fn lower(&self) -> f64 {
        self.lower
    }
    /// Upper bound.
    pub fn upper(&self) -> f64 {
        self.upper
    }
    /// True when `lower < upper`.
    pub fn is_uncertain(&self) -> bool {
        self.lower < self.upper
    }
}

/// Values of all parameters of a [`ParameterSpace`] at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterValues {
    names: Arc<[String]>,
    values: Vec<f64>,
}

impl ParameterValues {
    /// Value of the named parameter.
    ///
    /// # Errors
    /// [`ModelError::UnknownParameter`].
    pub fn get(&self, name: &str) -> Result<f64, ModelError> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.values[i])
            .ok_or_else(|| ModelError::UnknownParameter {
                name: name.to_string(),
            })
    }
    /// Values in declaration order.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
    /// Names in declaration order.
    pub fn names(&self) -> &[String] {
        &self.names
    }
    /// `(name, value)` pairs.
    pub fn iter(&self) -> impl Iterator<Item = (&str, f64)> {
        self.names
            .iter()
            .map(String::as_str)
            .zip(self.values.iter().copied())
    }
}

impl fmt::Display for ParameterValues {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = self.iter().map(|(n, v)| format!("{n}={v:.6e}")).collect();
        write!(f, "{{{}}}", parts.join(", "))
    }
}

/// A box of uncertain parameters, partitioned into groups that move together.
///
/// Every uncertain parameter belongs to exactly one group; parameters not named in any call to
/// [`ParameterSpace::group`] form singleton groups. At a vertex each group is at its minimum
/// (all members at `lower`) or its maximum (all at `upper`), so there are `2^g` vertices for
/// `g` groups (Table 1: I_b & I_w, t_m & C_m → 4 vertices).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParameterSpace {
    params: Vec<Parameter>,
    groups: Vec<Vec<usize>>,
}

impl ParameterSpace {
    /// Empty space.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a parameter.
    ///
    /// # Errors
    /// [`ModelError::Parameter`] for a duplicate name.
    pub fn push(&mut self, p: Parameter) -> Result<&mut Self, ModelError> {
        if self.params.iter().any(|q| q.name == p.name) {
            return Err(ModelError::Parameter {
                name: p.name,
                reason: "duplicate name".into(),
            });
        }
        self.params.push(p);
        Ok(self)
    }

    /// Declares that the named (uncertain) parameters move together.
    ///
    /// # Errors
    /// Unknown name, a certain (fixed) parameter, or a parameter already in another group.
    pub fn group(&mut self, names: &[&str]) -> Result<&mut Self, ModelError> {
        let mut idx = Vec::new();
        for name in names {
            let i = self
                .params
                .iter()
                .position(|p| p.name == *name)
                .ok_or_else(|| ModelError::UnknownParameter {
                    name: name.to_string(),
                })?;
            if !self.params[i].is_uncertain() {
                return Err(ModelError::Parameter {
                    name: name.to_string(),
                    reason: "a fixed parameter cannot be grouped".into(),
                });
            }
            if self.groups.iter().any(|g| g.contains(&i)) || idx.contains(&i) {
                return Err(ModelError::Parameter {
                    name: name.to_string(),
                    reason: "already in a group".into(),
                });
            }
            idx.push(i);
        }
        if !idx.is_empty() {
            self.groups.push(idx);
        }
        Ok(self)
    }

    /// The parameters in declaration order.
    pub fn parameters(&self) -> &[Parameter] {
        &self.params
    }

    /// The groups (explicit ones first, then singleton groups of the remaining uncertain
    /// parameters), as lists of parameter names.
    pub fn groups(&self) -> Vec<Vec<String>> {
        self.effective_groups()
            .iter()
            .map(|g| g.iter().map(|&i| self.params[i].name.clone()).collect())
            .collect()
    }

    pub(crate) fn effective_groups(&self) -> Vec<Vec<usize>> {
        let mut g = self.groups.clone();
        for (i, p) in self.params.iter().enumerate() {
            if p.is_uncertain() && !g.iter().any(|gr| gr.contains(&i)) {
                g.push(vec![i]);
            }
        }
        g
    }

    fn names(&self) -> Arc<[String]> {
        self.params.iter().map(|p| p.name.clone()).collect()
    }

    /// The nominal point.
    pub fn nominal(&self) -> ParameterValues {
        ParameterValues {
            names: self.names(),
            values: self.params.iter().map(|p| p.nominal).collect(),
        }
    }

    /// Point with every group `k` at coordinate `t[k] ∈ [0, 1]` (0 = lower, 1 = upper).
    ///
    /// # Errors
    /// [`ModelError::Request`] if `t` has the wrong length or leaves `[0, 1]`.
    pub fn at_group_coordinates(&self, t: &[f64]) -> Result<ParameterValues, ModelError> {
        let groups = self.effective_groups();
        if t.len() != groups.len() {
            return Err(ModelError::Request(format!(
                "expected {} group coordinates, got {}",
                groups.len(),
                t.len()
            )));
        }
        let mut values: Vec<f64> = self.params.iter().map(|p| p.nominal).collect();
        for (g, &tk) in groups.iter().zip(t) {
            if !(0.0..=1.0).contains(&tk) {
                return Err(ModelError::Request(format!(
                    "group coordinate {tk} outside [0, 1]"
                )));
            }
            for &i in g {
                let p = &self.params[i];
                values[i] = p.lower + tk * (p.upper - p.lower);
            }
        }
        Ok(ParameterValues {
            names: self.names(),
            values,
        })
    }

    /// The `2^g` vertices (group k at min when bit k of the vertex index is 0, at max when 1).
    ///
    /// # Errors
    /// [`ModelError::Request`] for more than [`MAX_GROUPS`] groups.
    pub fn vertices(&self) -> Result<Vec<ParameterValues>, ModelError> {
        let g = self.effective_groups().len();
        if g > MAX_GROUPS {
            return Err(ModelError::Request(format!(
                "{g} groups give 2^{g} vertices; at most {MAX_GROUPS} groups (4,096 vertex \
                 LMIs) are supported: tie parameters that move together ([[ties]])"
            )));
        }
        (0..1usize << g)
            .map(|v| {
                let t: Vec<f64> = (0..g).map(|k| ((v >> k) & 1) as f64).collect();
                self.at_group_coordinates(&t)
            })
            .collect()
    }

    /// Uniform grid with `points_per_group ≥ 2` points per group coordinate (group members move
    /// together, so this grids the polytope the vertices span): `points_per_group^g` points,
    /// including the vertices.
    ///
    /// # Errors
    /// [`ModelError::Request`] for `points_per_group < 2` or more than 10⁶ points.
    pub fn grid(&self, points_per_group: usize) -> Result<Vec<ParameterValues>, ModelError> {
        let g = self.effective_groups().len();
        grid_points(g, points_per_group, |t| self.at_group_coordinates(t))
    }

    /// How many parameters are uncertain (the dimensions of [`ParameterSpace::grid_independent`]).
    pub(crate) fn uncertain_count(&self) -> usize {
        self.params.iter().filter(|p| p.is_uncertain()).count()
    }

    /// Uniform grid over the full box with every uncertain parameter varied independently
    /// (ignoring the groups): `points_per_parameter^u` points for `u` uncertain parameters.
    ///
    /// # Errors
    /// [`ModelError::Request`] for `points_per_parameter < 2` or more than 10⁶ points.
    pub fn grid_independent(
        &self,
        points_per_parameter: usize,
    ) -> Result<Vec<ParameterValues>, ModelError> {
        let unc: Vec<usize> = (0..self.params.len())
            .filter(|&i| self.params[i].is_uncertain())
            .collect();
        grid_points(unc.len(), points_per_parameter, |t| {
            let mut values: Vec<f64> = self.params.iter().map(|p| p.nominal).collect();
            for (&i, &tk) in unc.iter().zip(t) {
                let p = &self.params[i];
                values[i] = p.lower + tk * (p.upper - p.lower);
            }
            Ok(ParameterValues {
                names: self.names(),
                values,
            })
        })
    }
}

fn grid_points(
    dims: usize,
    per: usize,
    mut at: impl FnMut(&[f64]) -> Result<ParameterValues, ModelError>,
) -> Result<Vec<ParameterValues>, ModelError> {
    if per < 2 {
        return Err(ModelError::Request(format!(
            "a grid needs at least 2 points per coordinate, got {per}"
        )));
    }
    let total = (per as f64).powi(dims as i32);
    if total > 1e6 {
        return Err(ModelError::Request(format!(
            "grid of {per}^{dims} points is too large (limit 10⁶)"
        )));
    }
    let total = per.pow(dims as u32);
    let mut out = Vec::with_capacity(total);
    let mut t = vec![0.0; dims];
    for idx in 0..total {
        let mut r = idx;
        for tk in t.iter_mut() {
            *tk = (r % per) as f64 / (per - 1) as f64;
            r /= per;
        }
        out.push(at(&t)?);
    }
    Ok(out)
}

/// Model builder: parameter values → descriptor model.
pub type ModelBuilder = dyn Fn(&ParameterValues) -> Result<Descriptor, ModelError> + Send + Sync;

/// A polytope of descriptor models `(E_i, A_i, Bu_i, Bw_i), i = 1..N`, from a
/// [`ParameterSpace`] and a model builder, with the nominal model `(Ê, Â, B̂u, B̂w)`.
#[derive(Clone)]
pub struct Polytope {
    space: ParameterSpace,
    builder: Arc<ModelBuilder>,
    vertex_values: Vec<ParameterValues>,
    vertices: Vec<Descriptor>,
    nominal: Descriptor,
}

impl fmt::Debug for Polytope {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Polytope")
            .field("space", &self.space)
            .field("vertex_values", &self.vertex_values)
            .field("vertices", &self.vertices)
            .field("nominal", &self.nominal)
            .finish_non_exhaustive()
    }
}

impl Polytope {
    /// Evaluates `build` at the `2^g` vertices of `space`; the nominal model is the mean of the
    /// vertex matrices (as in the article).
    ///
    /// # Errors
    /// Errors of `build`, [`ModelError::InconsistentVertices`] when the vertex models differ in
    /// size.
    pub fn from_parameters<F>(space: ParameterSpace, build: F) -> Result<Self, ModelError>
    where
        F: Fn(&ParameterValues) -> Result<Descriptor, ModelError> + Send + Sync + 'static,
    {
        let vertex_values = space.vertices()?;
        let vertices = vertex_values
            .iter()
            .map(&build)
            .collect::<Result<Vec<_>, _>>()?;
        check_consistent(&vertices)?;
        let nominal = Descriptor::mean(&vertices)?;
        Ok(Self {
            space,
            builder: Arc::new(build),
            vertex_values,
            vertices,
            nominal,
        })
    }

    /// Replaces the nominal model by an explicit one.
    ///
    /// # Errors
    /// [`ModelError::InconsistentVertices`] if its dimensions differ from the vertices'.
    pub fn with_nominal(mut self, nominal: Descriptor) -> Result<Self, ModelError> {
        if nominal.dims() != self.nominal.dims() {
            return Err(ModelError::InconsistentVertices {
                index: usize::MAX,
                expected: format!("{:?}", self.nominal.dims()),
                found: format!("{:?} (explicit nominal)", nominal.dims()),
            });
        }
        self.nominal = nominal;
        Ok(self)
    }

    /// Replaces the nominal model by the model at the nominal parameter values (instead of the
    /// mean of the vertex matrices).
    ///
    /// # Errors
    /// Errors of the builder.
    pub fn with_nominal_at_parameters(self) -> Result<Self, ModelError> {
        let nom = (self.builder)(&self.space.nominal())?;
        self.with_nominal(nom)
    }

    /// The vertex models.
    pub fn vertices(&self) -> &[Descriptor] {
        &self.vertices
    }
    /// Parameter values of each vertex (same order as [`Polytope::vertices`]).
    pub fn vertex_values(&self) -> &[ParameterValues] {
        &self.vertex_values
    }
    /// The nominal ("hat") model `Ê, Â, B̂u, B̂w`.
    pub fn nominal(&self) -> &Descriptor {
        &self.nominal
    }
    /// The parameter space.
    pub fn space(&self) -> &ParameterSpace {
        &self.space
    }
    /// The model at arbitrary parameter values.
    ///
    /// # Errors
    /// Errors of the builder.
    pub fn model_at(&self, values: &ParameterValues) -> Result<Descriptor, ModelError> {
        (self.builder)(values)
    }

    /// Models on the group grid of [`ParameterSpace::grid`].
    ///
    /// # Errors
    /// Grid or builder errors.
    pub fn grid(
        &self,
        points_per_group: usize,
    ) -> Result<Vec<(ParameterValues, Descriptor)>, ModelError> {
        self.space
            .grid(points_per_group)?
            .into_iter()
            .map(|v| {
                let d = (self.builder)(&v)?;
                Ok((v, d))
            })
            .collect()
    }

    /// Models on the independent box grid of [`ParameterSpace::grid_independent`].
    ///
    /// # Errors
    /// Grid or builder errors.
    pub fn grid_independent(
        &self,
        points_per_parameter: usize,
    ) -> Result<Vec<(ParameterValues, Descriptor)>, ModelError> {
        self.space
            .grid_independent(points_per_parameter)?
            .into_iter()
            .map(|v| {
                let d = (self.builder)(&v)?;
                Ok((v, d))
            })
            .collect()
    }

    /// A polytope with every vertex (and the nominal) transformed by `f`, e.g.
    /// `|d| d.remove_state(1)`; the grid methods apply `f` too.
    ///
    /// # Errors
    /// Errors of `f`.
    pub fn map<F>(&self, f: F) -> Result<Polytope, ModelError>
    where
        F: Fn(&Descriptor) -> Result<Descriptor, ModelError> + Send + Sync + 'static,
    {
        let f = Arc::new(f);
        let vertices = self
            .vertices
            .iter()
            .map(|d| f(d))
            .collect::<Result<Vec<_>, _>>()?;
        check_consistent(&vertices)?;
        let nominal = f(&self.nominal)?;
        let inner = self.builder.clone();
        let f2 = f.clone();
        let builder: Arc<ModelBuilder> = Arc::new(move |v: &ParameterValues| f2(&inner(v)?));
        Ok(Polytope {
            space: self.space.clone(),
            builder,
            vertex_values: self.vertex_values.clone(),
            vertices,
            nominal,
        })
    }
}

/// Summary of parameter values keyed by name (for reports).
pub fn values_map(v: &ParameterValues) -> BTreeMap<String, f64> {
    v.iter().map(|(n, x)| (n.to_string(), x)).collect()
}

/// The most uncertain groups a parameter space may have for its vertices: `2^12 = 4,096`
/// vertex LMIs. With 13 groups (8,192 vertices) a design took 17 s and ended in
/// `numerical_error`, with 18 or 20 it ran past a minute (1.6–4 GB); the article's robot has 2.
pub const MAX_GROUPS: usize = 12;
