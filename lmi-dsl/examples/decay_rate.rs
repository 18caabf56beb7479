//! Decay rate by a generalised eigenvalue problem: the largest α with P ≻ 0 and
//! AᵀP + PA ≺ −2αP. With λ = −α this is gevp: minimise λ s.t. AᵀP + PA ≺ λ(2P), 2P ≻ 0.
//! For a single system the answer is −max Re eig(A).
use faer::mat;
use lmi_dsl::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = &mat![[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-6.0, -11.0, -6.0]]; // eigenvalues −1, −2, −3

    let mut m = Model::new();
    let p = m.sym("P", 3);
    let lambda = m.param_scalar("lambda", 0.0);
    m.add("P > 0", lmi! { p > 0 })?;
    m.add("decay", lmi! { a.t() * p + p * a < lambda * (2.0 * p) })?;

    let g = m.gevp(lambda, -10.0, 10.0, 1e-6)?;
    println!("{}", g.solution);
    println!(
        "decay rate α = {:.6} (expected 1) after {} solves",
        -g.lambda, g.solves
    );
    Ok(())
}
