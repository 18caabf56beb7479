//! `synthesis::design`: the MIP design file reproduces the built-in main job, and error
//! messages name the field, the line and the sizes.

use synthesis::design::{design_from_str, DesignFile};
use synthesis::report::mip_report;
use synthesis::theorem1::LmiOptions;

const MIP: &str = include_str!("../../examples/mip.toml");

/// The file's vertex models equal the built-in ones to 3e-16, but the main job reaches
/// Theorem 1 through a lowered model re-solved for each R (`Theorem1::new` + `set_r`) and the
/// file through a fresh model: two SDP solves at the default tolerance 1e-8 whose gains agree
/// to about 5e-6 (measured), hence 1e-5 here.
fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn mip_file_matches_main_job() {
    let opts = LmiOptions::default();
    let res = design_from_str(MIP, &opts).unwrap();
    let rep = mip_report(&opts).unwrap();
    let (t3, t4) = (&rep.table3[0], &rep.table4[0]);
    assert_eq!(t3.r, 1.0);
    let k = &res.result.controller.k;
    let l = &res.result.controller.l;
    assert_eq!((k.nrows(), k.ncols()), (1, 3));
    assert_eq!((l.nrows(), l.ncols()), (3, 2));
    for j in 0..3 {
        assert!(
            rel_close(k[(0, j)], t3.gain[(0, j)], 1e-5),
            "K[{j}] {} vs {}",
            k[(0, j)],
            t3.gain[(0, j)]
        );
        for i in 0..2 {
            assert!(
                rel_close(l[(j, i)], t4.gain[(j, i)], 1e-5),
                "L[{j},{i}] {} vs {}",
                l[(j, i)],
                t4.gain[(j, i)]
            );
        }
    }
    assert!(rel_close(
        res.result.stage1.trace_gamma,
        t3.cost_bound.unwrap(),
        1e-5
    ));
    assert!(rel_close(
        res.result.stage2.trace_gamma,
        t4.cost_bound.unwrap(),
        1e-5
    ));
    assert!(res.stable());
    let j = res.to_json();
    assert!(j["k"].is_array() && j["trace_gamma_theorem2"].is_number());
}

fn parse_err(src: &str) -> String {
    DesignFile::parse(src).unwrap_err().to_string()
}

#[test]
fn malformed_toml_names_the_line() {
    let src = MIP.replacen("drop_state = 1", "drop_state = = 1", 1);
    let line = src
        .lines()
        .position(|l| l.starts_with("drop_state"))
        .unwrap()
        + 1;
    let e = parse_err(&src);
    assert!(e.contains(&format!("line {line}")), "{e}");
}

#[test]
fn wrong_dimension_names_field_and_sizes() {
    let src = MIP.replacen(
        "F = [[1e-6], [1e-6]]\n",
        "F = [[1e-6], [1e-6]]\nD2 = 0\n",
        1,
    );
    // Unknown field.
    assert!(parse_err(&src).contains("D2"), "{}", parse_err(&src));
    let small = r#"
M = [[1.0, 0.0], [0.0, 1.0]]
D = [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]
S = [[1.0, 0.0], [0.0, 1.0]]
B = [[0.0], [1.0]]
F = [[0.0], [1.0]]
Q = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
R = [[1.0]]
C = [[1.0, 0.0, 0.0, 0.0]]
V = [[1.0]]
W_F = "nominal_input"
"#;
    let e = parse_err(small);
    assert!(e.contains("field `D`"), "{e}");
    assert!(e.contains("3×2, expected 2×2 (n = 2 from M)"), "{e}");
    assert!(e.contains("line 3"), "{e}");
    let e = parse_err(&small.replace("R = [[1.0]]", "R = [[1.0, 0.0]]").replace(
        "D = [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]",
        "D = [[1.0, 0.0], [0.0, 1.0]]",
    ));
    assert!(
        e.contains("field `R`") && e.contains("1×2, expected 1×1"),
        "{e}"
    );
}

#[test]
fn unknown_parameter_is_named() {
    let src = MIP.replacen("2*G_r*t_m/V_max", "2*G_r*t_mm/V_max", 1);
    let e = parse_err(&src);
    assert!(e.contains("unknown parameter `t_mm`"), "{e}");
    assert!(e.contains("B[0][0]") && e.contains("position"), "{e}");
    let bad_tie = MIP.replacen(
        "members = [\"t_m\", \"C_m\"]",
        "members = [\"t_m\", \"X\"]",
        1,
    );
    assert!(
        parse_err(&bad_tie).contains("ties[1]"),
        "{}",
        parse_err(&bad_tie)
    );
}

#[test]
fn infeasible_design_names_a_field_and_line() {
    // B = 0: the inverted pendulum cannot be stabilised, Theorem 1 has no solution.
    let start = MIP.find("B = [").unwrap();
    let end = start + MIP[start..].find("\n]\n").unwrap() + 2;
    let src = format!("{}B = [[0.0], [0.0]]{}", &MIP[..start], &MIP[end..]);
    let file = DesignFile::parse(&src).unwrap();
    let e = file.design(&LmiOptions::default()).unwrap_err().to_string();
    assert!(e.contains("infeasible or failed"), "{e}");
    assert!(e.contains("field `") && e.contains("line "), "{e}");
}
