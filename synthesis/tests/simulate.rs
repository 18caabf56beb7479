//! Tests of the simulation module: the nonlinear MIP against its linearisation, the sampled
//! closed-loop covariance against the discrete Lyapunov equation, the matrix exponential, and
//! reproducibility.

use faer::Mat;
use synthesis::lyapunov::solve_lyapunov_transposed;
use synthesis::mip::MipParameters;
use synthesis::report::ARTICLE_TABLE2;
use synthesis::simulate::{
    discrete_lyapunov, expm, noise_covariance, sampled_state_feedback, simulate, zoh,
    DigitalController, MipDynamics, Plant, Rng, SimConfig, SAMPLE_TIME,
};

fn max_abs(m: &Mat<f64>) -> f64 {
    let mut x = 0.0f64;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            x = x.max(m[(i, j)].abs());
        }
    }
    x
}

fn max_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    max_abs(&(a - b))
}

/// Table 2's R = 1 gain (positive entries with `u = K x`, spec §8).
fn table2_k() -> Mat<f64> {
    Mat::from_fn(1, 4, |_, j| ARTICLE_TABLE2[0][j])
}

// ----------------------------------------------------------------------------- (c) expm

#[test]
fn expm_of_rotation_generator() {
    for &wt in &[0.3, 2.0, 40.0, 250.0] {
        let a = faer::mat![[0.0, -wt], [wt, 0.0]];
        let e = expm(a.as_ref()).unwrap();
        let want = faer::mat![[wt.cos(), -wt.sin()], [wt.sin(), wt.cos()]];
        assert!(max_diff(&e, &want) < 1e-12 * wt.max(1.0), "ωt = {wt}");
    }
}

#[test]
fn expm_of_nilpotent_and_diagonal() {
    let n = faer::mat![
        [0.0, 1.0, 2.0, -3.0],
        [0.0, 0.0, 4.0, 5.0],
        [0.0, 0.0, 0.0, 6.0],
        [0.0, 0.0, 0.0, 0.0]
    ];
    let id = Mat::<f64>::identity(4, 4);
    let n2 = &n * &n;
    let n3 = &n2 * &n;
    let want = &id + &n + &n2 * 0.5 + &n3 * (1.0 / 6.0);
    let e = expm(n.as_ref()).unwrap();
    assert!(max_diff(&e, &want) < 1e-12 * max_abs(&want));

    let d = faer::mat![[-50.0, 0.0], [0.0, 3.0]];
    let e = expm(d.as_ref()).unwrap();
    assert!((e[(0, 0)] - (-50f64).exp()).abs() < 1e-30);
    assert!((e[(1, 1)] - 3f64.exp()).abs() < 1e-13 * 3f64.exp());
    assert_eq!(e[(0, 1)], 0.0);
    let z = expm(Mat::<f64>::zeros(3, 3).as_ref()).unwrap();
    assert!(max_diff(&z, &Mat::identity(3, 3)) < 1e-15, "{z:?}");
}

#[test]
fn expm_inverse_and_errors() {
    let a = faer::mat![[-1.0, 2.0, 0.5], [0.3, -4.0, 1.0], [2.0, 0.1, 0.7]] * 3.0;
    let e = expm(a.as_ref()).unwrap();
    let ei = expm((-&a).as_ref()).unwrap();
    let err = max_diff(&(&e * &ei), &Mat::identity(3, 3));
    assert!(
        err < 1e-13 * max_abs(&e) * max_abs(&ei),
        "e^A e^-A − I: {err:.3e}"
    );
    assert!(expm(Mat::<f64>::zeros(2, 3).as_ref()).is_err());
    assert!(expm(faer::mat![[f64::NAN]].as_ref()).is_err());
}

#[test]
fn zoh_noise_and_discrete_lyapunov_scalar_closed_forms() {
    let (a, b, g, w, h) = (-2.0f64, 1.5, 0.7, 3.0, 0.1);
    let (phi, gam) = zoh(faer::mat![[a]].as_ref(), faer::mat![[b]].as_ref(), h).unwrap();
    assert!((phi[(0, 0)] - (a * h).exp()).abs() < 1e-15);
    assert!((gam[(0, 0)] - b * ((a * h).exp() - 1.0) / a).abs() < 1e-15);
    let q = noise_covariance(
        faer::mat![[a]].as_ref(),
        faer::mat![[g]].as_ref(),
        faer::mat![[w]].as_ref(),
        h,
    )
    .unwrap();
    let want = g * g * w * ((2.0 * a * h).exp() - 1.0) / (2.0 * a);
    assert!((q[(0, 0)] - want).abs() < 1e-14 * want);
    let x = discrete_lyapunov(faer::mat![[0.9]].as_ref(), faer::mat![[2.0]].as_ref()).unwrap();
    assert!((x[(0, 0)] - 2.0 / (1.0 - 0.81)).abs() < 1e-12);
    assert!(zoh(faer::mat![[a]].as_ref(), faer::mat![[b]].as_ref(), 0.0).is_err());
}

// -------------------------------------------------------------- nonlinear model vs linear

#[test]
fn jacobian_of_nonlinear_model_is_the_descriptor_model() {
    let p = MipParameters::table1();
    let dynamics = MipDynamics::new(&p).unwrap();
    let ss = p.descriptor_full().unwrap().to_state_space().unwrap();
    let eps = 1e-6;
    let f = |x: [f64; 4], u: f64, w: f64| dynamics.derivative(&x, u, w);
    let mut ja = Mat::<f64>::zeros(4, 4);
    for j in 0..4 {
        let mut xp = [0.0; 4];
        let mut xm = [0.0; 4];
        xp[j] = eps;
        xm[j] = -eps;
        let (fp, fm) = (f(xp, 0.0, 0.0), f(xm, 0.0, 0.0));
        for i in 0..4 {
            ja[(i, j)] = (fp[i] - fm[i]) / (2.0 * eps);
        }
    }
    let (fp, fm) = (f([0.0; 4], eps, 0.0), f([0.0; 4], -eps, 0.0));
    let jb = Mat::from_fn(4, 1, |i, _| (fp[i] - fm[i]) / (2.0 * eps));
    let (fp, fm) = (f([0.0; 4], 0.0, eps), f([0.0; 4], 0.0, -eps));
    let jw = Mat::from_fn(4, 1, |i, _| (fp[i] - fm[i]) / (2.0 * eps));
    for (name, j, want) in [("A", &ja, &ss.a), ("Bu", &jb, &ss.bu), ("Bw", &jw, &ss.bw)] {
        let rel = max_diff(j, want) / max_abs(want);
        assert!(
            rel < 1e-6,
            "E⁻¹{name}: relative error {rel:.2e}\n{j:?}\n{want:?}"
        );
        for r in 0..want.nrows() {
            for c in 0..want.ncols() {
                let (x, y) = (j[(r, c)], want[(r, c)]);
                assert!(
                    (x - y).abs() <= 1e-6 * y.abs() + 1e-9 * max_abs(want),
                    "{name}[{r},{c}]: {x} vs {y}"
                );
            }
        }
    }
    // At rest with u = 0 the upright equilibrium holds exactly.
    assert_eq!(f([0.0; 4], 0.0, 0.0), [0.0; 4]);
}

#[test]
fn nonlinear_agrees_with_linear_for_small_angles() {
    let p = MipParameters::table1();
    let k = table2_k();
    let ctrl =
        DigitalController::state_feedback(k.as_ref(), &[0, 1, 2, 3], 4, &[0.0; 4], SAMPLE_TIME)
            .unwrap();
    let cfg = SimConfig::deterministic(2.0, vec![0.01, 0.0, 0.0, 0.0]);
    let nl = simulate(&Plant::nonlinear(&p).unwrap(), &ctrl, &cfg).unwrap();
    let li = simulate(&Plant::linear_mip(&p).unwrap(), &ctrl, &cfg).unwrap();
    assert_eq!(nl.t.len(), 200);
    for i in 0..4 {
        let peak = li.x[i].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = nl.x[i]
            .iter()
            .zip(&li.x[i])
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(peak > 0.0);
        assert!(
            err <= 0.01 * peak,
            "state {i}: max error {err:.3e}, peak {peak:.3e}"
        );
    }
    let peak_u = li.u[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let err_u = nl.u[0]
        .iter()
        .zip(&li.u[0])
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        err_u <= 0.01 * peak_u,
        "u: {err_u:.3e} vs peak {peak_u:.3e}"
    );
    // The controller actually brings θ back.
    assert!(nl.theta().last().unwrap().abs() < 0.2 * 0.01);
}

// ------------------------------------------------ (a) covariance vs Lyapunov (Monte Carlo)

#[test]
fn sampled_linear_closed_loop_covariance_matches_discrete_lyapunov() {
    let p = MipParameters::table1();
    let plant = p.descriptor_full().unwrap();
    let k = table2_k();
    let w = faer::mat![[1.0]];
    let (acl, qd) = sampled_state_feedback(&plant, k.as_ref(), w.as_ref(), SAMPLE_TIME).unwrap();
    let pred = discrete_lyapunov(acl.as_ref(), qd.as_ref()).unwrap();
    let pred_u = (&k * &pred * k.transpose())[(0, 0)];

    // The continuous-time prediction (Lyapunov equation of E⁻¹(A + Bu K)) differs from the
    // 100 Hz sampled loop by the sampling effect only: same order of magnitude.
    let ss = plant.to_state_space().unwrap();
    let ac = &ss.a + &ss.bu * &k;
    let cont =
        solve_lyapunov_transposed(ac.as_ref(), (&ss.bw * ss.bw.transpose()).as_ref()).unwrap();
    for i in 0..4 {
        let ratio = pred[(i, i)] / cont[(i, i)];
        assert!(
            ratio > 0.5 && ratio < 2.0,
            "state {i}: sampled/continuous = {ratio}"
        );
    }

    let ctrl =
        DigitalController::state_feedback(k.as_ref(), &[0, 1, 2, 3], 4, &[0.0; 4], SAMPLE_TIME)
            .unwrap();
    let batches = 40usize;
    let batch_time = 50.0;
    let burn = 20.0;
    let cfg = SimConfig {
        duration: burn + batches as f64 * batch_time,
        burn_in: burn,
        substeps: 1,
        saturation: None,
        process_noise: Some(w.clone()),
        measurement_noise: false,
        x0: vec![0.0; 4],
        seed: 20240613,
    };
    let run = simulate(&Plant::Linear(plant.clone()), &ctrl, &cfg).unwrap();
    let first = (burn / SAMPLE_TIME).round() as usize;
    let per = (batch_time / SAMPLE_TIME).round() as usize;
    let mut series: Vec<(String, Vec<f64>, f64)> = (0..4)
        .map(|i| {
            (
                format!("x{i}²"),
                run.x[i].iter().map(|v| v * v).collect(),
                pred[(i, i)],
            )
        })
        .collect();
    series.push((
        "θ·θ̇".into(),
        run.x[0].iter().zip(&run.x[2]).map(|(a, b)| a * b).collect(),
        pred[(0, 2)],
    ));
    series.push((
        "u²".into(),
        run.u[0].iter().map(|v| v * v).collect(),
        pred_u,
    ));
    for (name, s, want) in series {
        let means: Vec<f64> = (0..batches)
            .map(|b| {
                s[first + b * per..first + (b + 1) * per]
                    .iter()
                    .sum::<f64>()
                    / per as f64
            })
            .collect();
        let mean = means.iter().sum::<f64>() / batches as f64;
        let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (batches - 1) as f64;
        let se = (var / batches as f64).sqrt();
        eprintln!("{name}: simulated {mean:.5e} ± {se:.2e}, Lyapunov {want:.5e}");
        assert!(
            (mean - want).abs() < 4.0 * se,
            "{name}: {mean:.5e} vs {want:.5e} (SE {se:.2e})"
        );
        assert!(
            se < 0.1 * want.abs(),
            "{name}: Monte-Carlo error too large to be a test"
        );
    }
}

// ------------------------------------------------------------------- (d) reproducibility

#[test]
fn same_seed_same_series() {
    let p = MipParameters::table1();
    let ctrl = DigitalController::state_feedback(
        table2_k().as_ref(),
        &[0, 1, 2, 3],
        4,
        &[2.8606e-5, 5.694e-5, 0.0, 0.0],
        SAMPLE_TIME,
    )
    .unwrap();
    let plant = Plant::nonlinear(&p).unwrap();
    let cfg = SimConfig {
        duration: 3.0,
        ..SimConfig::mip_default()
    };
    let a = simulate(&plant, &ctrl, &cfg).unwrap();
    let b = simulate(&plant, &ctrl, &cfg).unwrap();
    assert_eq!(a, b);
    let c = simulate(&plant, &ctrl, &SimConfig { seed: 2, ..cfg }).unwrap();
    assert_ne!(a.x, c.x);
    let mut r1 = Rng::new(7);
    let mut r2 = Rng::new(7);
    for _ in 0..100 {
        assert_eq!(r1.normal().to_bits(), r2.normal().to_bits());
    }
}

#[test]
fn normal_generator_moments() {
    let mut r = Rng::new(42);
    let n = 200_000;
    let xs: Vec<f64> = (0..n).map(|_| r.normal()).collect();
    let mean = xs.iter().sum::<f64>() / n as f64;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
    assert!(mean.abs() < 4.0 / (n as f64).sqrt());
    assert!((var - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt());
}

#[test]
fn invalid_options_are_errors() {
    let p = MipParameters::table1();
    let plant = Plant::nonlinear(&p).unwrap();
    let ctrl =
        DigitalController::state_feedback(table2_k().as_ref(), &[0, 1, 2, 3], 4, &[0.0; 4], 0.01)
            .unwrap();
    let mut cfg = SimConfig::mip_default();
    cfg.x0 = vec![0.0; 3];
    assert!(simulate(&plant, &ctrl, &cfg).is_err());
    assert!(DigitalController::state_feedback(
        table2_k().as_ref(),
        &[0, 1, 2, 9],
        4,
        &[0.0; 4],
        0.01
    )
    .is_err());
    assert!(
        DigitalController::state_feedback(table2_k().as_ref(), &[0, 1, 2], 4, &[0.0; 3], 0.01)
            .is_err()
    );
    // An unstable loop (positive feedback) diverges and is reported, not panicked on.
    let bad = DigitalController::state_feedback(
        (-table2_k() * 50.0).as_ref(),
        &[0, 1, 2, 3],
        4,
        &[0.0; 4],
        0.01,
    )
    .unwrap();
    let cfg = SimConfig::deterministic(200.0, vec![0.01, 0.0, 0.0, 0.0]);
    let r = simulate(&Plant::linear_mip(&p).unwrap(), &bad, &cfg);
    assert!(r.is_err() || r.unwrap().theta().iter().any(|v| v.abs() > 1.0));
}

/// A duration whose trajectory would not fit in a quarter of the machine's memory is an
/// error before anything is allocated (`lmi sweep --seconds 1e9` aborted on an 800 GB
/// allocation, 1e300 panicked in a capacity overflow); the limit is not reached by a
/// 30 s run.
#[test]
fn an_impossible_duration_is_refused_before_allocating() {
    let p = MipParameters::table1();
    let plant = Plant::nonlinear(&p).unwrap();
    let ctrl =
        DigitalController::state_feedback(table2_k().as_ref(), &[0, 1, 2, 3], 4, &[0.0; 4], 0.01)
            .unwrap();
    for duration in [1e9, 1e300] {
        let cfg = SimConfig {
            duration,
            ..SimConfig::mip_default()
        };
        let t = std::time::Instant::now();
        match simulate(&plant, &ctrl, &cfg) {
            Err(
                e @ synthesis::simulate::SimError::Option {
                    name: "duration", ..
                },
            ) => {
                assert!(
                    e.to_string().contains("quarter of this machine's memory"),
                    "{e}"
                );
            }
            other => panic!("{duration:e}: {:?}", other.map(|r| r.moments)),
        }
        assert!(t.elapsed().as_secs_f64() < 1.0);
    }
    let cfg = SimConfig {
        duration: 30.0,
        ..SimConfig::mip_default()
    };
    assert!(simulate(&plant, &ctrl, &cfg).is_ok());
}
