//! LQR as an LMI: with X = P⁻¹ and Y = KX, minimise tr(Z) subject to
//! [ sm(AX + BY), XQ½, YᵀR½ ; *, −I, 0 ; *, *, −I ] ≺ 0 and [ Z, I ; I, X ] ⪰ 0.
//! The optimum is tr(P) of the Riccati solution and K = YX⁻¹ is the LQR gain.
use faer::linalg::solvers::DenseSolveCore;
use faer::mat;
use lmi_dsl::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Double integrator, Q = I, R = 1: K = −[1, √3], P = [√3 1; 1 √3], tr(P) = 2√3.
    let a = &mat![[0.0, 1.0], [0.0, 0.0]];
    let b = &mat![[0.0], [1.0]];
    let (q_half, r_half) = (&mat![[1.0, 0.0], [0.0, 1.0]], &mat![[1.0]]);

    let mut m = Model::new();
    let x = m.sym("X", 2);
    let y = m.full("Y", 1, 2);
    let z = m.sym("Z", 2);
    m.add(
        "Riccati",
        lmi! { [ sm(a * x + b * y), x * q_half, y.t() * r_half ; *, -I, 0 ; *, *, -I ] < 0 },
    )?;
    m.add("Z >= X^-1", lmi! { [ z, I ; I, x ] >= 0 })?;
    m.minimize(tr(z))?;

    let sol = m.solve()?;
    println!("{sol}");
    let k = sol.value(y)? * sol.value(x)?.partial_piv_lu().inverse();
    println!("K = {k:?}  (Riccati: [-1, -1.7320508])");
    println!(
        "tr P = {:.6}  (Riccati: {:.6})",
        sol.objective.unwrap(),
        2.0 * 3f64.sqrt()
    );
    Ok(())
}
