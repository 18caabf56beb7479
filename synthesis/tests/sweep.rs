//! `synthesis::sweep`: a small sweep writes the CSV and PNG; the best-point rule.

use synthesis::sweep::{best_point, run_sweep, write_outputs, SweepConfig, SweepRow, CSV_HEADER};

fn row(r: f64, e_theta2: f64, e_u2: f64, stable: bool) -> SweepRow {
    SweepRow {
        r,
        v_scale: 1.0,
        w_scale: 1.0,
        tr_gamma1: 1.0,
        tr_gamma2: 1.0,
        e_theta2,
        e_thetadot2: 0.0,
        e_phidot2: 0.0,
        e_u2,
        stable_grid: stable,
        saturation_fraction: 0.0,
        error: None,
    }
}

#[test]
fn best_point_rule() {
    let rows = vec![
        row(1.0, 4e-3, 1.0, true),      // the reference (budget 1.0)
        row(0.5, 1e-3, 1.5, true),      // better θ but more effort: excluded
        row(2.0, 3e-3, 0.9, true),      // better θ, less effort: the best
        row(5.0, 1e-4, 0.5, false),     // best θ but not robustly stable: excluded
        row(10.0, f64::NAN, 0.1, true), // failed: excluded
        row(0.7, 3e-3, 1.0, true),      // ties the best: the first one wins
    ];
    assert_eq!(best_point(&rows, 1.0), Some(2));
    assert_eq!(best_point(&rows, 0.95), Some(2));
    assert_eq!(best_point(&rows, 0.8), None);
    assert_eq!(best_point(&rows, f64::NAN), None);
    assert_eq!(best_point(&[], 1.0), None);
}

#[test]
fn small_sweep_writes_csv_and_png() {
    let mut cfg = SweepConfig::default_grid(2.0, 3);
    cfg.r_values = vec![1.0, 2.0];
    cfg.v_scales = vec![1.0];
    cfg.w_scales = vec![1.0];
    let count = std::sync::atomic::AtomicUsize::new(0);
    let result = run_sweep(&cfg, &|| {
        count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(count.into_inner(), 2);
    assert_eq!(result.rows.len(), 2);
    assert!(result.rows.iter().all(|r| r.error.is_none()));
    assert!(result.reference.is_point((1.0, 1.0, 1.0)));
    assert_eq!(result.reference, result.rows[0]);
    let dir = std::env::temp_dir().join(format!("lmi-sweep-test-{}", std::process::id()));
    let files = write_outputs(&dir, &result).unwrap();
    let csv = std::fs::read_to_string(&files.csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(lines[0], CSV_HEADER);
    assert_eq!(
        lines[0],
        "R,v_scale,w_scale,trΓ1,trΓ2,E_theta2,E_thetadot2,E_phidot2,E_u2,stable_grid,saturation_fraction"
    );
    for (line, r) in lines[1..].iter().zip([1.0, 2.0]) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), 11);
        assert_eq!(cells[0].parse::<f64>().unwrap(), r);
        for c in &cells[3..9] {
            let x: f64 = c.parse().unwrap();
            assert!(x.is_finite() && x >= 0.0, "{line}");
        }
        assert!(cells[9] == "true" || cells[9] == "false");
    }
    let png = std::fs::read(&files.png).unwrap();
    assert!(png.len() > 100);
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let _ = std::fs::remove_dir_all(&dir);
}
