//! # lmi-dsl
//!
//! Linear matrix inequalities written the way the paper writes them, lowered to an SDP in
//! SDPA form for [`sdp_core`].
//!
//! * **Variables** are declared in a [`Model`] with a name: [`Model::sym`] (symmetric),
//!   [`Model::full`], [`Model::diag`], [`Model::scalar`], [`Model::block_diag`] and
//!   [`Model::structured`] (entries affine in named scalars, LMI Lab's type 3).
//! * **Expressions** ([`Expr`]) are affine in the variables, with constant faer matrices
//!   (`Mat<f64>`, `&Mat<f64>`, `MatRef<f64>`) or named [`Param`]s on either side:
//!   `a * p * e.t()`, `+`, `-`, scalar multiples, `.t()`, [`sm`]`(X) = X + Xᵀ`, [`tr`],
//!   block matrices with `*` (the transpose of the mirrored block), [`I`] and `0` blocks
//!   whose sizes are inferred from their block row and column.
//! * **Constraints** are written with [`lmi!`]: `>`/`<` strict (lowered with a margin
//!   `ε` relative to the constraint's own scale, `F ≻ 0` as `D F D ⪰ εI` with a diagonal
//!   equilibration `D`: [`DEFAULT_STRICT_MARGIN`], see [`Model::set_strict_margin`]), `>=`/`<=`
//!   non-strict, `==` matrix equalities (eliminated by substitution, see [`lower`]).
//!   [`Model::add_for_each`] writes a polytopic constraint once for every vertex.
//! * **Checks**: mismatched sizes, mirrored blocks that are not transposes, diagonal blocks
//!   that are not symmetric (checked symbolically, never symmetrised), unknown or unused
//!   variables, products that are not affine, NaN or infinite data — each an [`LmiError`]
//!   that names the constraint, the block `(row, column)` and the sizes.
//! * **Objectives**: [`Model::minimize`], [`Model::maximize`]; without one,
//!   [`Model::solve`] maximises the margin of the strict constraints (like `feasp`);
//!   [`Model::gevp`] minimises `λ` subject to `A(x) ≺ λB(x)` by bisection (like `gevp`).
//! * **Results** ([`LmiSolution`]): status, objective, each variable as a `faer::Mat`, and
//!   for each named constraint its margin (minimum eigenvalue of `F`, and of `D F D` for
//!   inequalities), printed as a residual report.
//! * **Re-solves**: after [`Model::set_param`] only the constraints using the parameter
//!   are re-evaluated — in a block matrix, only the cells using it, patched into the kept
//!   value (bit for bit what a full evaluation gives) — and the SDP is rebuilt from the
//!   kept entry lists.
//! * **Deadlines**: with [`Model::set_deadline`] the evaluation, the lowering and the SDP
//!   solve stop when it passes (an [`ErrorKind::TimeLimit`] error naming the stage, or the
//!   solve's status `time_limit`), checked about every 65,000 numbers processed.
//! * **Export**: [`Model::problem`] returns the [`sdp_core::Problem`].
//!
//! ```
//! use lmi_dsl::prelude::*;
//! use faer::mat;
//! // Lyapunov: minimise tr(P) subject to AᵀP + PA + I ⪯ 0 (and P ⪰ 0).
//! let a = mat![[-1.0, 0.5], [0.0, -2.0]];
//! let mut m = Model::new();
//! let p = m.sym("P", 2);
//! m.add("P >= 0", lmi!{ p >= 0 })?;
//! m.add("Lyapunov", lmi!{ a.t() * p + p * &a + I <= 0 })?;
//! m.minimize(tr(p))?;
//! assert_eq!(m.problem()?.num_vars(), 3); // P has 3 scalar unknowns
//! let sol = m.solve()?;
//! println!("{sol}"); // the residual report: one line per constraint
//! let p = sol.value(p)?; // a faer::Mat
//! let residual = a.transpose() * p + p * &a + faer::Mat::<f64>::identity(2, 2);
//! assert!(residual.norm_max() < 1e-6); // the least-trace P solves the Lyapunov equation
//! # Ok::<(), lmi_dsl::LmiError>(())
//! ```

#![deny(missing_docs)]

mod affine;
mod deadline;
pub mod error;
mod eval;
pub mod expr;
pub mod lower;
mod macros;
pub mod model;
pub mod solve;

pub use error::{ErrorKind, LmiError, MAX_DENSE_ENTRIES, MAX_MAGNITUDE};
pub use eval::SYMMETRY_RTOL;
pub use expr::{
    block, eye, sm, tr, zeros, Cell, Expr, IntoExpr, Param, Transpose, Var, I, MAX_EXPR_DEPTH,
};
pub use model::{
    Constraint, Model, Sense, VarKind, DEFAULT_FEASIBILITY_BOUND, DEFAULT_STRICT_MARGIN,
};
pub use solve::{GevpSolution, LmiSolution, Residual};

/// Everything needed to write models: `use lmi_dsl::prelude::*;`.
pub mod prelude {
    pub use crate::lmi;
    pub use crate::{
        block, eye, sm, tr, zeros, Cell, Constraint, ErrorKind, Expr, IntoExpr, LmiError,
        LmiSolution, Model, Param, Sense, Transpose, Var, I,
    };
}
