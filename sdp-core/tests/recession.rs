//! `Info::recession`: evidence that the iterates ran off along a ray of `x` (no strictly
//! feasible `Y`). Each reported ray is checked here on the data, independently of the
//! solver: `S(d) = Σ dᵢ Fᵢ` by faer's dense self-adjoint eigenvalues, `cᵀd`, the growth of
//! `‖x‖` between a loose and a tight solve, and that `x + t d` stays in the cone with the
//! same objective. Problems with an interior must report none.

mod common;

use common::{dense, sdplib};
use faer::{Mat, Side};
use sdp_core::{solve, Block, Problem, ProblemBuilder, Settings, Status};

/// `Σ dᵢ Fᵢ` block by block (dense copies of the data, diagonal blocks expanded).
fn combination(p: &Problem, d: &[f64]) -> Vec<Mat<f64>> {
    let mut s: Vec<Mat<f64>> = p
        .blocks()
        .iter()
        .map(|b| Mat::zeros(b.dim(), b.dim()))
        .collect();
    for (i, di) in d.iter().enumerate() {
        for (sb, fb) in s.iter_mut().zip(dense(p, i + 1)) {
            *sb += Mat::from_fn(fb.nrows(), fb.ncols(), |r, c| di * fb[(r, c)]);
        }
    }
    s
}

fn eigenvalues(a: &Mat<f64>) -> Vec<f64> {
    if a.nrows() == 0 {
        return vec![];
    }
    a.self_adjoint_eigenvalues(Side::Lower).unwrap()
}

/// `(λmin, λmax)` over the blocks of `X = Σ xᵢ Fᵢ − F₀`.
fn slack_extremes(p: &Problem, x: &[f64]) -> (f64, f64) {
    let mut s = combination(p, x);
    for (sb, f0) in s.iter_mut().zip(dense(p, 0)) {
        *sb -= f0;
    }
    let e: Vec<f64> = s.iter().flat_map(eigenvalues).collect();
    (
        e.iter().copied().fold(f64::INFINITY, f64::min),
        e.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    )
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// Solves `p` and checks its reported ray on the data: `S(d) ⪰ 0`, `cᵀd = 0`, `‖x‖`
/// growing from tolerance 1e-5 to the default 1e-8, `x + t d` in the cone with the same
/// objective.
fn check_ray(name: &str, p: &Problem) {
    let sol = solve(p, &Settings::default()).unwrap();
    assert!(
        matches!(sol.status, Status::Optimal | Status::ReducedAccuracy),
        "{name}: {}",
        sol.status
    );
    let r = sol
        .info
        .recession
        .as_ref()
        .unwrap_or_else(|| panic!("{name}: no recession reported"));
    let d = &r.direction;
    assert!((norm(d) - 1.0).abs() < 1e-12, "{name}: ‖d‖ = {}", norm(d));
    // S(d) ⪰ 0 up to the reported level, recomputed with a different eigensolver.
    let s = combination(p, d);
    let frobenius = s.iter().map(|m| m.squared_norm_l2()).sum::<f64>().sqrt();
    let lmin = s.iter().flat_map(eigenvalues).fold(f64::INFINITY, f64::min);
    assert!(frobenius > 0.0, "{name}: S(d) = 0");
    assert!(
        lmin >= -1e-3 * frobenius,
        "{name}: λmin(S(d)) = {lmin:e}, ‖S(d)‖_F = {frobenius:e}"
    );
    assert!(
        (lmin / frobenius - r.min_eigenvalue).abs() <= 1e-9,
        "{name}: reported {:e}, recomputed {:e}",
        r.min_eigenvalue,
        lmin / frobenius
    );
    // cᵀd = 0 to 1e-7 of ‖c‖.
    let c = p.c();
    let slope: f64 = c.iter().zip(d).map(|(a, b)| a * b).sum::<f64>() / norm(c);
    assert!(slope.abs() <= 1e-7, "{name}: cᵀd/‖c‖ = {slope:e}");
    // ‖x‖ grows as the tolerance tightens (two independent solves).
    let loose = solve(p, &Settings::builder().tolerance(1e-5).build().unwrap()).unwrap();
    assert!(
        norm(&sol.x) >= 1.5 * norm(&loose.x),
        "{name}: ‖x‖ {:e} at 1e-8, {:e} at 1e-5",
        norm(&sol.x),
        norm(&loose.x)
    );
    assert!((r.norm_x - norm(&sol.x)).abs() <= 1e-12 * r.norm_x);
    // Along the ray, X stays in the cone and cᵀx does not move: x + t d with t = ‖x‖.
    let t = norm(&sol.x);
    let moved: Vec<f64> = sol.x.iter().zip(d).map(|(a, b)| a + t * b).collect();
    let (before_min, before_max) = slack_extremes(p, &sol.x);
    let (after_min, _) = slack_extremes(p, &moved);
    assert!(
        after_min >= before_min.min(0.0) - 1e-3 * t * frobenius.max(before_max / t),
        "{name}: λmin(X) {before_min:e} → {after_min:e} along t d, t = {t:e}"
    );
    let objective = |x: &[f64]| c.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
    let (o0, o1) = (objective(&sol.x), objective(&moved));
    assert!(
        (o1 - o0).abs() <= 1e-3 * (1.0 + o0.abs()),
        "{name}: cᵀx {o0} → {o1} along the ray"
    );
}

#[test]
fn sdplib_problems_without_an_interior_report_their_ray() {
    // H∞ synthesis (the Lyapunov variable blows up at the optimal γ), the QAP relaxation
    // (the lifted assignment matrix lies on a face), graph partitioning (`Y e = 0`).
    for name in [
        "hinf1.dat-s",
        "hinf5.dat-s",
        "hinf8.dat-s",
        "qap6.dat-s",
        "gpp100.dat-s",
    ] {
        check_ray(name, &sdplib(name));
    }
}

#[test]
fn problems_with_an_interior_report_none() {
    for name in [
        "control1.dat-s",
        "control3.dat-s",
        "theta1.dat-s",
        "truss1.dat-s",
        "arch0.dat-s",
        "mcp100.dat-s",
        "qap5.dat-s",
    ] {
        let sol = solve(&sdplib(name), &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Optimal, "{name}");
        assert!(
            sol.info.recession.is_none(),
            "{name}: {:?}",
            sol.info.recession
        );
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/paper-lmis/thm1_n4_R1_scaled.dat-s");
    let thm1 = sdp_core::sdpa::read_file(&path).unwrap();
    let sol = solve(&thm1, &Settings::default()).unwrap();
    assert_eq!(sol.status, Status::Optimal);
    assert!(sol.info.recession.is_none(), "{:?}", sol.info.recession);
}

/// `min x₁` subject to `[x₁ 1; 1 x₂] ⪰ 0`: the infimum 0 is not attained (`x₁ x₂ ≥ 1`),
/// only approached as `x₂ → ∞` along `d = (0, 1)`; the dual `Y = [1 0; 0 0]` is the only
/// feasible one (`Y₁₁ = 1`, `Y₂₂ = 0`), singular.
#[test]
fn an_unattained_infimum_reports_the_ray_of_the_closed_form() {
    let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 2);
    b.set_objective(0, 1.0).unwrap();
    b.add_entry(1, 0, 0, 0, 1.0).unwrap();
    b.add_entry(2, 0, 1, 1, 1.0).unwrap();
    b.add_entry(0, 0, 0, 1, -1.0).unwrap();
    let p = b.build().unwrap();
    let sol = solve(&p, &Settings::default()).unwrap();
    assert_eq!(sol.status, Status::Optimal);
    assert!(
        sol.primal_objective.abs() <= 1e-7,
        "{}",
        sol.primal_objective
    );
    let r = sol.info.recession.expect("a ray");
    assert!(
        r.direction[0].abs() <= 1e-3 && (r.direction[1] - 1.0).abs() <= 1e-6,
        "{:?}",
        r.direction
    );
    assert!(r.growth >= 10.0, "{}", r.growth);
    check_ray("x₁x₂ ≥ 1", &p);
}

/// `min x₁` subject to `[x₁ 1; 1 1] ⪰ 0`: the optimum `x₁ = 1` is attained, and the dual
/// (`Y₁₁ = 1`) has positive definite points such as `Y = I`: no ray.
#[test]
fn an_attained_optimum_reports_none() {
    let mut b = ProblemBuilder::new(vec![Block::Psd(2)], 1);
    b.set_objective(0, 1.0).unwrap();
    b.add_entry(1, 0, 0, 0, 1.0).unwrap();
    b.add_entry(0, 0, 0, 1, -1.0).unwrap();
    b.add_entry(0, 0, 1, 1, -1.0).unwrap();
    let p = b.build().unwrap();
    let sol = solve(&p, &Settings::default()).unwrap();
    assert_eq!(sol.status, Status::Optimal);
    assert!((sol.x[0] - 1.0).abs() <= 1e-7, "{:?}", sol.x);
    assert!(sol.info.recession.is_none(), "{:?}", sol.info.recession);
}
