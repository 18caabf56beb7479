//! Algorithm 1 for a two-mass spring `M z̈ + D ż + S z = B u + F w`, `z = [z₁; z₂]`: spring k
//! ±10 %, damper c, force on mass 1, noise on both masses, both positions measured (the
//! velocities alone leave the rigid-body position unobservable). The LMIs are not affine in k,
//! so robust stability is checked on a grid of k as well.
use faer::{mat, prelude::Reborrow, Mat};
use synthesis::algorithm1::{algorithm1, stability_on};
use synthesis::model::{Parameter, ParameterSpace, Polytope, SecondOrder};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (m1, m2, c) = (1.0, 0.5, 0.2);
    let mut space = ParameterSpace::new();
    space.push(Parameter::relative("k", 100.0, 0.10)?)?;
    let poly = Polytope::from_parameters(space, move |v| {
        let coupling = |x: f64| mat![[x, -x], [-x, x]]; // D = c·coupling, S = k·coupling
        let m = mat![[m1, 0.0], [0.0, m2]];
        let (b, f) = (mat![[1.0], [0.0]], Mat::identity(2, 2));
        Ok(SecondOrder::new(m, coupling(c), coupling(v.get("k")?), b, f)?.to_descriptor())
    })?;
    let cy = mat![[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]; // C: y = [z₁; z₂]
    let g = poly.nominal().to_state_space()?.bw; // W_F = [Ê⁻¹B̂w; 0]
    let w_f = Mat::from_fn(8, 2, |i, j| if i < 4 { g[(i, j)] } else { 0.0 });
    let (q, r) = (Mat::identity(4, 4), mat![[0.1]]); // Q, R of Theorem 1; V of Theorem 2:
    let v = mat![[1e-4, 0.0], [0.0, 1e-4]];
    let opts = Default::default();
    let res = algorithm1(&poly, q.rb(), r.rb(), cy.rb(), w_f.rb(), v.rb(), &opts)?;
    let ctrl = &res.controller;
    let check = stability_on(&poly.grid(21)?, |d| ctrl.closed_loop(d))?;
    println!("K = {:?}\nL = {:?}", ctrl.k, ctrl.l);
    let (g1, g2) = (res.stage1.trace_gamma, res.stage2.trace_gamma);
    let t = res.solve_time();
    println!("tr Γ: Theorem 1 {g1:.6e}, Theorem 2 {g2:.6e}; SDPs {t:?}");
    let verdict = ["NOT stable", "stable"][check.stable() as usize];
    let (pts, worst) = (check.points, check.max_real_part);
    println!("observer loop at {pts} points of k ∈ [90, 110]: {verdict}, max Re λ = {worst:.4e}");
    Ok(())
}
