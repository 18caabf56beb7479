//! `LmiSolution::ray`: a model whose optimum is approached only as a variable grows
//! without bound reports the ray on that variable, by name; one with an attained optimum
//! reports none.

use lmi_dsl::prelude::*;

/// `minimise a` subject to `[a 1; 1 b] ⪰ 0`: `a b ≥ 1`, so the infimum 0 is approached
/// only as `b → ∞` (closed form: `a = 1/b`); the ray is `(a, b) = (0, 1)`.
#[test]
fn an_unattained_infimum_names_the_growing_variable() {
    let mut m = Model::new();
    let a = m.scalar("a");
    let b = m.scalar("b");
    m.add("cone", lmi! { [ a, I ; *, b ] >= 0 }).unwrap();
    m.minimize(a).unwrap();
    let sol = m.solve().unwrap();
    assert_eq!(sol.status, sdp_core::Status::Optimal, "{sol}");
    let objective = sol.objective.unwrap();
    assert!(objective.abs() <= 1e-7, "{objective}");
    // a b ≥ 1 (in the cone), near 1: the iterates follow the boundary outward.
    let (av, bv) = (sol.scalar(a).unwrap(), sol.scalar(b).unwrap());
    assert!(
        bv >= 1e6 && av * bv >= 1.0 - 1e-9 && av * bv <= 1.1,
        "a = {av}, b = {bv}"
    );
    let ray = sol.ray.as_ref().expect("a ray");
    assert_eq!(ray[0].0, "b", "{ray:?}");
    assert!((ray[0].1[(0, 0)] - 1.0).abs() <= 1e-6, "{ray:?}");
    assert_eq!(ray[1].0, "a");
    assert!(ray[1].1[(0, 0)].abs() <= 1e-3, "{ray:?}");
    assert!(sol.to_string().contains("no interior"), "{sol}");
}

/// `minimise a + b` subject to the same LMI: the optimum `a = b = 1` is attained.
#[test]
fn an_attained_optimum_reports_no_ray() {
    let mut m = Model::new();
    let a = m.scalar("a");
    let b = m.scalar("b");
    m.add("cone", lmi! { [ a, I ; *, b ] >= 0 }).unwrap();
    m.minimize(a + b).unwrap();
    let sol = m.solve().unwrap();
    assert_eq!(sol.status, sdp_core::Status::Optimal, "{sol}");
    assert!((sol.objective.unwrap() - 2.0).abs() <= 1e-7, "{sol}");
    assert!(sol.ray.is_none(), "{:?}", sol.ray);
    assert!(!sol.to_string().contains("no interior"), "{sol}");
}
