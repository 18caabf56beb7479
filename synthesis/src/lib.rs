//! Observer-based robust output feedback for second-order systems (Gontijo, Araújo, Frezzato,
//! Souza, *Actuators* 13(6):216, 2024), with the classical baselines it is compared against.
//!
//! Modules:
//! * [`model`]: second-order models `M z̈ + D ż + S z = B u + F w`, their descriptor form
//!   `E ẋ = A x + Bu u + Bw w`, and polytopes of such models built from uncertain parameters;
//! * [`mip`]: the mobile inverted pendulum (MIP) robot of the article (Table 1);
//! * [`riccati`], [`lyapunov`]: CARE and Lyapunov/Sylvester solvers;
//! * [`lqr`]: LQR, Kalman–Bucy (LQE), LQG and pole placement baselines;
//! * [`analysis`]: closed-loop eigenvalues, robust-stability verdicts and costs.
//! * [`error`]: shared error building blocks.
//!
//! Sign conventions: the paper writes state feedback as `u = K x` and the observer correction as
//! `Ê L (ŷ − y)`; every public gain named `k` or `l` follows that convention. Riccati gains
//! named `g` follow the `u = −G x` convention of `care`/`lqr`.

#![warn(missing_docs)]

// The LMI-based designs (`theorem1`, `theorem2`, `algorithm1`) will be added here once the LMI
// DSL is available; they are intentionally not part of this crate yet.

pub mod algorithm1;
pub mod analysis;
pub mod design;
pub mod error;
pub mod hinf;
mod la;
pub mod lqr;
pub mod lyapunov;
pub mod mip;
pub mod model;
pub mod plots;
pub mod report;
pub mod riccati;
pub mod simulate;
pub mod sweep;
pub mod theorem1;
pub mod theorem2;
