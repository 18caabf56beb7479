//! Lyapunov stability: find P ≻ 0 with AᵀP + PA ≺ 0, then the least-trace P with
//! AᵀP + PA + Q ⪯ 0 (which is the solution of the Lyapunov equation AᵀP + PA + Q = 0).
use faer::mat;
use lmi_dsl::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = &mat![[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-6.0, -11.0, -6.0]];
    let q = &mat![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    // Feasibility: P ≻ 0, AᵀP + PA ≺ 0.
    let mut m = Model::new();
    let p = m.sym("P", 3);
    m.add("P > 0", lmi! { p > 0 })?;
    m.add("Lyapunov", lmi! { a.t() * p + p * a < 0 })?;
    let sol = m.solve()?;
    println!("{sol}");
    assert!(sol.is_feasible());

    // Least trace: minimise tr(P) s.t. AᵀP + PA + Q ⪯ 0.
    let mut m = Model::new();
    let p = m.sym("P", 3);
    m.add("P >= 0", lmi! { p >= 0 })?;
    m.add("Lyapunov", lmi! { a.t() * p + p * a + q <= 0 })?;
    m.minimize(tr(p))?;
    let sol = m.solve()?;
    println!("{sol}");
    let pv = sol.value(p)?;
    let res = a.transpose() * pv + pv * a + q;
    println!("P = {pv:?}\n‖AᵀP + PA + Q‖ = {:.2e}", res.norm_max());
    Ok(())
}
