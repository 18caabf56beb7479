//! Model construction, descriptor form, polytopes and closed-loop analysis.

use faer::{mat, Mat};
use synthesis::analysis::{self, AnalysisError, ObserverController};
use synthesis::model::{Descriptor, ModelError, Parameter, ParameterSpace, Polytope, SecondOrder};

fn mass_spring() -> SecondOrder {
    SecondOrder::new(
        mat![[2.0, 0.0], [0.0, 1.0]],
        mat![[0.3, -0.1], [-0.1, 0.2]],
        mat![[5.0, -2.0], [-2.0, 3.0]],
        mat![[1.0], [0.0]],
        mat![[0.0], [1.0]],
    )
    .unwrap()
}

#[test]
fn descriptor_form_layout() {
    let d = mass_spring().to_descriptor();
    assert_eq!(d.dims(), (4, 1, 1));
    // E = [I 0; 0 M]
    assert_eq!(d.e()[(0, 0)], 1.0);
    assert_eq!(d.e()[(2, 2)], 2.0);
    assert_eq!(d.e()[(0, 2)], 0.0);
    // A = [0 I; −S −D]
    assert_eq!(d.a()[(0, 2)], 1.0);
    assert_eq!(d.a()[(2, 0)], -5.0);
    assert_eq!(d.a()[(2, 3)], 0.1);
    assert_eq!(d.a()[(3, 1)], -3.0);
    // Bu = [0; B], Bw = [0; F]
    assert_eq!(d.bu()[(2, 0)], 1.0);
    assert_eq!(d.bu()[(0, 0)], 0.0);
    assert_eq!(d.bw()[(3, 0)], 1.0);
    let ss = d.to_state_space().unwrap();
    assert!((ss.a[(2, 0)] + 2.5).abs() < 1e-15);
    assert!((ss.bu[(2, 0)] - 0.5).abs() < 1e-15);
}

#[test]
fn remove_state_drops_row_and_column() {
    let d = mass_spring().to_descriptor();
    let r = d.remove_state(1).unwrap();
    assert_eq!(r.dims(), (3, 1, 1));
    // Old rows/cols 0, 2, 3.
    assert_eq!(r.a()[(1, 0)], -5.0);
    assert_eq!(r.a()[(0, 1)], 1.0);
    assert_eq!(r.e()[(1, 1)], 2.0);
    assert_eq!(r.bw()[(2, 0)], 1.0);
    assert!(matches!(
        d.remove_state(4),
        Err(ModelError::StateIndex { index: 4, n: 4 })
    ));
}

#[test]
fn validation_errors_name_the_matrix() {
    let err = SecondOrder::new(
        Mat::identity(2, 2),
        Mat::identity(3, 3),
        Mat::identity(2, 2),
        Mat::zeros(2, 1),
        Mat::zeros(2, 1),
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("D") && msg.contains("3×3"), "{msg}");
    let err = SecondOrder::new(
        Mat::identity(2, 2),
        Mat::identity(2, 2),
        Mat::identity(2, 2),
        Mat::zeros(3, 1),
        Mat::zeros(2, 1),
    )
    .unwrap_err();
    assert!(err.to_string().contains("B"), "{err}");
    let err = SecondOrder::new(
        mat![[1.0, f64::NAN], [0.0, 1.0]],
        Mat::identity(2, 2),
        Mat::identity(2, 2),
        Mat::zeros(2, 1),
        Mat::zeros(2, 1),
    )
    .unwrap_err();
    assert!(matches!(err, ModelError::NonFinite(_)));
    let err = Descriptor::new(
        Mat::identity(2, 2),
        Mat::identity(2, 2),
        Mat::zeros(2, 1),
        Mat::zeros(1, 1),
    )
    .unwrap_err();
    assert!(err.to_string().contains("Bw"), "{err}");
    // Singular E.
    let d = Descriptor::new(
        mat![[1.0, 0.0], [0.0, 0.0]],
        Mat::identity(2, 2),
        Mat::zeros(2, 1),
        Mat::zeros(2, 1),
    )
    .unwrap();
    assert!(matches!(
        d.to_state_space(),
        Err(ModelError::SingularE { n: 2, .. })
    ));
}

fn spring_polytope() -> Polytope {
    let mut space = ParameterSpace::new();
    space
        .push(Parameter::relative("m", 2.0, 0.1).unwrap())
        .unwrap()
        .push(Parameter::interval("k", 5.0, 4.0, 7.0).unwrap())
        .unwrap()
        .push(Parameter::relative("c", 0.3, 0.5).unwrap())
        .unwrap()
        .push(Parameter::fixed("b", 1.0).unwrap())
        .unwrap();
    space.group(&["m", "c"]).unwrap();
    Polytope::from_parameters(space, |v| {
        let (m, k, c, b) = (v.get("m")?, v.get("k")?, v.get("c")?, v.get("b")?);
        Ok(
            SecondOrder::new(mat![[m]], mat![[c]], mat![[k]], mat![[b]], mat![[1.0]])?
                .to_descriptor(),
        )
    })
    .unwrap()
}

#[test]
fn polytope_vertices_groups_and_grid() {
    let p = spring_polytope();
    // Groups: {m, c} and {k} → 4 vertices.
    assert_eq!(p.space().groups(), vec![vec!["m", "c"], vec!["k"]]);
    assert_eq!(p.vertices().len(), 4);
    for v in p.vertex_values() {
        let m = v.get("m").unwrap();
        let c = v.get("c").unwrap();
        // m and c move together.
        assert_eq!(m < 2.0, c < 0.3);
        assert_eq!(v.get("b").unwrap(), 1.0);
    }
    // Nominal = mean of vertex matrices: E22 = mean(m) = 2.0, A21 = −mean(k) = −5.5.
    assert!((p.nominal().e()[(1, 1)] - 2.0).abs() < 1e-15);
    assert!((p.nominal().a()[(1, 0)] + 5.5).abs() < 1e-15);
    // Explicit nominal at the nominal parameters: −k = −5.
    let p2 = p.clone().with_nominal_at_parameters().unwrap();
    assert!((p2.nominal().a()[(1, 0)] + 5.0).abs() < 1e-15);
    // Grid.
    let g = p.grid(3).unwrap();
    assert_eq!(g.len(), 9);
    let gi = p.grid_independent(3).unwrap();
    assert_eq!(gi.len(), 27);
    assert!(p.grid(1).is_err());
    // Mapped polytope (drop position state).
    let r = p.map(|d| d.remove_state(0)).unwrap();
    assert_eq!(r.nominal().dims(), (1, 1, 1));
    assert_eq!(r.grid(2).unwrap()[0].1.dims(), (1, 1, 1));
    // Mismatched explicit nominal.
    assert!(p.clone().with_nominal(r.nominal().clone()).is_err());
}

#[test]
fn parameter_errors() {
    assert!(Parameter::interval("x", 1.0, 2.0, 3.0).is_err());
    assert!(Parameter::interval("x", f64::NAN, 0.0, 1.0).is_err());
    assert!(Parameter::relative("x", 1.0, -0.1).is_err());
    let mut s = ParameterSpace::new();
    s.push(Parameter::fixed("a", 1.0).unwrap()).unwrap();
    assert!(s.push(Parameter::fixed("a", 2.0).unwrap()).is_err());
    assert!(s.group(&["a"]).is_err());
    assert!(s.group(&["zz"]).is_err());
    assert!(s.nominal().get("zz").is_err());
    // No uncertainty: one vertex.
    assert_eq!(s.vertices().unwrap().len(), 1);
}

#[test]
fn exact_model_closed_loop_separates() {
    let p = spring_polytope();
    let nominal = p.nominal().clone();
    let k = mat![[-1.0, -2.0]];
    let c = mat![[1.0, 0.0]];
    let l = mat![[-3.0], [-4.0]];
    let ctrl = ObserverController::new(k.as_ref(), l.as_ref(), &nominal, c.as_ref()).unwrap();
    let cl = analysis::closed_loop(&ctrl, &nominal).unwrap();
    let m = cl.state_matrix().unwrap();
    // Upper-right block is zero and the error block is Ê⁻¹Â + L C.
    assert!(m[(0, 2)].abs() < 1e-14 && m[(1, 3)].abs() < 1e-14);
    let ss = nominal.to_state_space().unwrap();
    let err_block = &ss.a + &l * &c;
    for i in 0..2 {
        for j in 0..2 {
            assert!((m[(i, j)] - err_block[(i, j)]).abs() < 1e-13);
        }
    }
    // Off-nominal vertex: loop still computable.
    for v in p.vertices() {
        let s = analysis::observer_loop_spectrum(&ctrl, v).unwrap();
        assert_eq!(s.eigenvalues.len(), 4);
    }
    // Dimension errors.
    let bad = mat![[1.0, 2.0, 3.0]];
    assert!(matches!(
        ObserverController::new(bad.as_ref(), l.as_ref(), &nominal, c.as_ref()),
        Err(AnalysisError::Shape(_))
    ));
    let other = mass_spring().to_descriptor();
    assert!(analysis::closed_loop(&ctrl, &other).is_err());
}

#[test]
fn lyapunov_cost_scalar_closed_form() {
    // ẋ = −a x + w, Θ = θ: Ψ = θ/(2a), J = θ/(2a).
    let j = analysis::lyapunov_cost(
        mat![[-2.0]].as_ref(),
        mat![[1.0]].as_ref(),
        mat![[3.0]].as_ref(),
        None,
    )
    .unwrap();
    assert!((j - 0.75).abs() < 1e-15);
    assert!(matches!(
        analysis::lyapunov_cost(
            mat![[1.0]].as_ref(),
            mat![[1.0]].as_ref(),
            mat![[1.0]].as_ref(),
            None
        ),
        Err(AnalysisError::Unstable { .. })
    ));
    // State-feedback cost of the LQR gain equals tr(Bwᵀ X Bw) (E = I).
    let a = mat![[0.0, 1.0], [0.0, 0.0]];
    let b = mat![[0.0], [1.0]];
    let d = Descriptor::new(Mat::identity(2, 2), a.clone(), b.clone(), b.clone()).unwrap();
    let q = Mat::<f64>::identity(2, 2);
    let r = mat![[1.0]];
    let lq = synthesis::lqr::lqr(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
    let j = analysis::state_feedback_cost(&d, lq.k.as_ref(), q.as_ref(), r.as_ref(), None).unwrap();
    assert!((j - 3f64.sqrt()).abs() < 1e-12, "{j}");
}
