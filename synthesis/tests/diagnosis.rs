//! Why a design fails, when its LMIs can say: Theorem 1 or Theorem 2 of a plant whose LMIs
//! have no strictly feasible point is reported as such (`theorem1::no_interior_diagnosis`),
//! not only as the solver's `numerical_error`.

use synthesis::design::design_from_str;
use synthesis::theorem1::{LmiOptions, NO_INTERIOR_MARGIN};

/// An unstable 3-dof plant `M z̈ + D ż + S z = u + F w` (`S` negative definite, `M` uncertain
/// through two parameters), its output the second half of the state. Theorem 1 solves; the
/// Theorem 2 SDP (m = 70) has no interior: its largest relative margin is about 1e-9 (ours,
/// and SDPA 7.3.16 on the same LMIs with a margin on every block: 2.0e-8), and on the design
/// itself our solver ends `numerical_error`, CSDP 6.2.0 "Partial Success" (8.6e-3 to 1.3e-2),
/// SDPA `pdOPT` at 9.65e-3 with its primal residual stuck at 5.5e-10 (measured 2026-12-21).
const VELOCITIES: &str = r#"M = [["k0*k1", 0.0, 0.0], [0.0, "k0*k1", 0.0], [0.0, 0.0, "k0*k1"]]
D = [[0.1, -0.004, 0.0], [-0.004, 0.1125, 0.004], [0.0, 0.004, 0.125]]
S = [[-1.0, 0.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, -3.0]]
B = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
F = [[-0.001, 0.0003999999999999999, -0.0004, 0.001], [-0.0004, 0.001, 0.00019999999999999996, -0.0006], [0.00019999999999999996, -0.0006, 0.0008, 0.0]]
Q = [[1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]
R = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
C = [[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]
V = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]]
W_F = "nominal_input"
[parameters.k0]
nominal = 1.0
relative = 0.3
[parameters.k1]
nominal = 1.0
relative = 0.3"#;

/// The largest margin quoted in the message of `e`.
fn quoted_margin(e: &str) -> f64 {
    let at = e.find("hold with is ").expect("a margin in the message") + "hold with is ".len();
    e[at..].split_whitespace().next().unwrap().parse().unwrap()
}

#[test]
fn lmis_without_a_strictly_feasible_point_are_named() {
    let Err(e) = design_from_str(VELOCITIES, &LmiOptions::default()) else {
        panic!("Theorem 2 has no design for this plant");
    };
    let e = e.to_string();
    assert!(e.contains("Theorem 2"), "{e}");
    assert!(e.contains("no strictly feasible point"), "{e}");
    let t = quoted_margin(&e);
    assert!(t.abs() <= NO_INTERIOR_MARGIN, "{e}");
    // The same plant measured in the first half of its state is designed, stable at every
    // vertex and grid point: the diagnosis is about the data, not the method.
    let positions = VELOCITIES.replace(
        "C = [[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]",
        "C = [[1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]",
    );
    assert_ne!(positions, VELOCITIES);
    let res = design_from_str(&positions, &LmiOptions::default()).expect("designed");
    assert!(
        res.to_text().contains("stable at every point checked"),
        "{}",
        res.to_text()
    );
}

/// Theorem 1 of the same plant with its third degree of freedom neither actuated nor coupled
/// to the others (`B` without its third row, `D` diagonal): an unstable mode no gain can
/// reach, so the guaranteed-cost LMIs hold only with a singular `P`. The message says so; the
/// plant with the coupling back is designed.
#[test]
fn an_unreachable_unstable_mode_is_named_by_theorem_1() {
    let coupled_d = "D = [[0.1, -0.004, 0.0], [-0.004, 0.1125, 0.004], [0.0, 0.004, 0.125]]";
    let b = "B = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]";
    assert!(VELOCITIES.contains(coupled_d) && VELOCITIES.contains(b));
    let unreachable = VELOCITIES
        .replace(
            coupled_d,
            "D = [[0.1, 0.0, 0.0], [0.0, 0.1125, 0.0], [0.0, 0.0, 0.125]]",
        )
        .replace(b, "B = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]");
    let Err(e) = design_from_str(&unreachable, &LmiOptions::default()) else {
        panic!("no gain reaches the third mode");
    };
    let e = e.to_string();
    assert!(e.contains("Theorem 1"), "{e}");
    assert!(e.contains("no strictly feasible point"), "{e}");
    assert!(quoted_margin(&e).abs() <= NO_INTERIOR_MARGIN, "{e}");
    // With only `B`'s third row removed, the damping still couples the third mode to the
    // actuated ones: Theorem 1 solves (Theorem 2, measuring velocities, then fails as above).
    let coupled = VELOCITIES.replace(b, "B = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]");
    let Err(e) = design_from_str(&coupled, &LmiOptions::default()) else {
        panic!("Theorem 2 still has no design");
    };
    assert!(e.to_string().contains("Theorem 2"), "{e}");
}
