//! Quadratic stability of a polytope of systems: one P ≻ 0 with AᵢᵀP + PAᵢ ≺ 0 at every
//! vertex Aᵢ proves ẋ = A(θ)x stable for every A(θ) in the convex hull.
use faer::mat;
use lmi_dsl::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A mass-spring-damper whose stiffness k ∈ [1, 2] and damping c ∈ [1, 2] are uncertain.
    let vertex = |k: f64, c: f64| mat![[0.0, 1.0], [-k, -c]];
    let vertices = [
        vertex(1.0, 1.0),
        vertex(1.0, 2.0),
        vertex(2.0, 1.0),
        vertex(2.0, 2.0),
    ];

    let mut m = Model::new();
    let p = m.sym("P", 2);
    m.add("P > 0", lmi! { p > 0 })?;
    m.add_for_each("vertex", &vertices, |a| lmi! { a.t() * p + p * a < 0 })?;

    let sol = m.solve()?;
    println!("{sol}");
    println!("quadratically stable: {}", sol.is_feasible());
    println!("P = {:?}", sol.value(p)?);
    Ok(())
}
