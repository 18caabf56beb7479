//! H∞ norm by the bounded-real lemma: ‖C(sI − A)⁻¹B + D‖∞ is the least γ with
//! P ≻ 0 and [ AᵀP + PA, PB, Cᵀ ; *, −γI, Dᵀ ; *, *, −γI ] ≺ 0.
use faer::mat;
use lmi_dsl::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A lightly damped mode: G(s) = 1 / (s² + 0.2 s + 1), ‖G‖∞ = 1/(0.2·√0.99) ≈ 5.0252.
    let a = &mat![[0.0, 1.0], [-1.0, -0.2]];
    let b = &mat![[0.0], [1.0]];
    let c = &mat![[1.0, 0.0]];
    let d = &mat![[0.0]];

    let mut m = Model::new();
    let p = m.sym("P", 2);
    let gamma = m.scalar("gamma");
    m.add("P > 0", lmi! { p > 0 })?;
    m.add(
        "bounded real",
        lmi! { [ a.t() * p + p * a, p * b, c.t() ; *, -gamma * I, d.t() ; *, *, -gamma * I ] < 0 },
    )?;
    m.minimize(gamma)?;

    let sol = m.solve()?;
    println!("{sol}");
    let expected = 1.0 / (0.2 * 0.99f64.sqrt());
    println!("γ = {:.6}, ‖G‖∞ = {expected:.6}", sol.scalar(gamma)?);
    Ok(())
}
