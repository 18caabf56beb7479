//! One test per error class: each must be an `Err` (never a panic) whose message names the
//! constraint, the block (row, column) and the sizes involved.

use faer::{mat, Mat};
use lmi_dsl::prelude::*;

fn has(e: &LmiError, parts: &[&str]) {
    let s = e.to_string();
    for p in parts {
        assert!(s.contains(p), "message {s:?} lacks {p:?}");
    }
}

#[test]
fn mismatched_dimensions_in_a_block_row() {
    let mut m = Model::new();
    let p = m.sym("P", 3);
    let b = Mat::<f64>::zeros(2, 1); // should be 3×1
    let e = m.add("brl", lmi! { [ p, &b ; *, -I ] < 0 }).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Dimension);
    assert_eq!(e.constraint(), Some("brl"));
    assert_eq!(e.block(), Some((1, 2)));
    has(&e, &["constraint 'brl'", "block (1, 2)", "2×1", "3 high"]);
}

#[test]
fn mismatched_dimensions_in_a_product() {
    let mut m = Model::new();
    let p = m.sym("P", 3);
    let a = Mat::<f64>::zeros(2, 2);
    let e = m
        .add("lyap", lmi! { [ a.t() * p + p * &a, I ; *, -I ] < 0 })
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Dimension);
    has(
        &e,
        &[
            "constraint 'lyap'",
            "block (1, 1)",
            "2×2",
            "3×3",
            "multiply",
        ],
    );
}

#[test]
fn mismatched_sides() {
    let mut m = Model::new();
    let p = m.sym("P", 3);
    let e = m.add("sides", lmi! { p >= eye(2) }).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Dimension);
    has(&e, &["constraint 'sides'", "block (1, 1)", "3×3", "2×2"]);
}

#[test]
fn mirrored_blocks_that_disagree() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let x = m.full("X", 2, 1);
    let gamma = m.scalar("gamma");
    // (2,1) should be xᵀ, the user wrote 2·xᵀ.
    let e = m
        .add("mirror", lmi! { [ p, x ; 2.0 * x.t(), gamma ] >= 0 })
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::MirrorMismatch);
    assert_eq!(e.block(), Some((2, 1)));
    has(
        &e,
        &[
            "constraint 'mirror'",
            "block (2, 1)",
            "1×2",
            "(1, 2)",
            "2×1",
            "X(",
        ],
    );
    // The correct mirror is accepted, and so is `*`.
    m.add("ok", lmi! { [ p, x ; x.t(), gamma ] >= 0 }).unwrap();
    m.add("ok*", lmi! { [ p, x ; *, gamma ] >= 0 }).unwrap();
}

#[test]
fn non_symmetric_diagonal_block_is_detected_symbolically() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let a = mat![[1.0, 2.0], [0.0, 1.0]];
    // A·P is not symmetric in general: no silent symmetrisation.
    let e = m
        .add("asym", lmi! { [ &a * p, I ; *, I ] > 0 })
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotSymmetric);
    assert_eq!(e.block(), Some((1, 1)));
    has(
        &e,
        &[
            "constraint 'asym'",
            "block (1, 1)",
            "2×2",
            "not symmetric",
            "P(",
        ],
    );
    // Not a block matrix: the whole LMI is block (1, 1).
    let e = m.add("asym2", lmi! { p * &a < 0 }).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotSymmetric);
    has(&e, &["constraint 'asym2'", "block (1, 1)", "2×2"]);
    // A symmetric constant with rounding noise below the relative tolerance is fine.
    let s = mat![[1.0, 0.3], [0.3 + 1e-14, 1.0]];
    m.add("noise", lmi! { p + &s >= 0 }).unwrap();
    // A·P + P·Aᵀ is symmetric.
    m.add("sym", lmi! { sm(&a * p) < 0 }).unwrap();
}

#[test]
fn unknown_variable() {
    let mut other = Model::new();
    let q = other.sym("Q", 2);
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let e = m.add("foreign", lmi! { [ p, I ; *, q ] > 0 }).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::UnknownVariable);
    assert_eq!(e.block(), Some((2, 2)));
    has(
        &e,
        &[
            "constraint 'foreign'",
            "block (2, 2)",
            "2×2",
            "not declared",
        ],
    );
    let e = m.var("Q").unwrap_err();
    assert_eq!(e.kind(), ErrorKind::UnknownVariable);
    has(&e, &["'Q'"]);
}

#[test]
fn unused_variable() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let _x = m.full("X", 3, 2);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    let e = m.problem().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::UnusedVariable);
    has(&e, &["'X'", "3×2", "full", "no constraint or objective"]);
    // Multiplied by zero counts as unused too.
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let y = m.sym("Y", 2);
    m.add("c", lmi! { p + 0.0 * y > 0 }).unwrap();
    assert_eq!(m.problem().unwrap_err().kind(), ErrorKind::UnusedVariable);
}

#[test]
fn nan_and_inf_in_the_data() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let a = mat![[0.0, 1.0], [f64::NAN, -1.0]];
    let e = m
        .add("nan", lmi! { [ -I, I ; *, a.t() * p + p * &a ] < 0 })
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NonFinite);
    assert_eq!(e.block(), Some((2, 2)));
    has(
        &e,
        // (1, 2) of the constant Aᵀ
        &["constraint 'nan'", "block (2, 2)", "2×2", "NaN", "(1, 2)"],
    );
    let e = m
        .add("inf", lmi! { p > f64::INFINITY * eye(2) })
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NonFinite);
    has(&e, &["constraint 'inf'", "block (1, 1)", "inf"]);
    // A parameter set to NaN is refused when set.
    let w = m.param("W", Mat::identity(2, 2));
    m.add("weighted", lmi! { p > w }).unwrap();
    let e = m
        .set_param(w, mat![[1.0, f64::NAN], [0.0, 1.0]])
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NonFinite);
    has(&e, &["'W'", "NaN", "(1, 2)"]);
    let e = m.set_param(w, Mat::identity(3, 3)).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Dimension);
    has(&e, &["'W'", "2×2", "3×3"]);
    // A new value that breaks symmetry is reported with the constraint.
    let e = m.set_param(w, mat![[1.0, 1.0], [0.0, 1.0]]).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotSymmetric);
    has(&e, &["constraint 'weighted'", "block (1, 1)"]);
}

#[test]
fn products_of_variables_are_not_affine() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let k = m.full("K", 2, 2);
    let e = m
        .add("bilinear", lmi! { [ sm(p * k), I ; *, I ] < 0 })
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotAffine);
    has(
        &e,
        &[
            "constraint 'bilinear'",
            "block (1, 1)",
            "P",
            "K",
            "not affine",
        ],
    );
}

#[test]
fn sizes_that_cannot_be_inferred() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let e = m.add("row", lmi! { [ p, 0 ; 0, I ] > 0 }).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::CannotInferSize);
    has(&e, &["constraint 'row'", "block (2, 1)", "block row 2"]);
    let e = m.add("both", lmi! { I > 0 }).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::CannotInferSize);
    has(&e, &["constraint 'both'", "block (1, 1)"]);
}

#[test]
fn mirror_on_the_diagonal_and_double_mirror() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let e = m.add("diag*", lmi! { [ p, I ; *, * ] > 0 }).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::MirrorMismatch);
    has(&e, &["constraint 'diag*'", "block (2, 2)"]);
}

#[test]
fn inconsistent_equalities() {
    let mut m = Model::new();
    let x = m.scalar("x");
    let p = m.sym("P", 2);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    m.add("x = 1", lmi! { x == 1.0 }).unwrap();
    m.add("2x = 3", lmi! { 2.0 * x == 3.0 }).unwrap();
    let e = m.problem().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InconsistentEquality);
    has(&e, &["block (1, 1)", "1×1", "cannot all hold"]);
    assert!(
        e.constraint()
            .is_some_and(|c| c == "x = 1" || c == "2x = 3"),
        "{e}"
    );
}

#[test]
fn bad_declarations() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let _q = m.sym("P", 2);
    let e = m.add("c", lmi! { p > 0 }).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Declaration);
    has(&e, &["'P'", "twice"]);
    let mut m = Model::new();
    let _x = m.structured("X", &[["a", "2*"]]);
    let e = m.problem().unwrap_err();
    has(&e, &["'X'", "(1, 2)", "2*"]);
    let mut m = Model::new();
    let p = m.sym("P", 2);
    m.add("c", lmi! { p > 0 }).unwrap();
    assert_eq!(
        m.add("c", lmi! { p < eye(2) }).unwrap_err().kind(),
        ErrorKind::Declaration
    );
    let e = m.minimize(p).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Dimension);
    has(&e, &["objective", "2×2", "tr()"]);
    let k = m.full("K", 2, 3);
    let e = m.add("rect", lmi! { k >= 0 }).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Dimension);
    has(&e, &["constraint 'rect'", "square", "2×3"]);
}

/// Regressions from the lowering fuzz (tests/fuzz_lowering.rs): huge declared sizes used to
/// build an n(n+1)/2 basis (allocation failure, abort) and `(n·n)·(k+1)` wrapped in u128
/// for n = usize::MAX; now each is a `TooLarge` error naming the variable and the sizes.
#[test]
fn huge_sizes_are_errors_not_allocations() {
    for n in [46_341, 1 << 32, usize::MAX] {
        let mut m = Model::new();
        let p = m.sym("P", n);
        let e = m.add("P > 0", lmi! { p > 0 }).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::TooLarge, "{e}");
        has(
            &e,
            &["variable 'P'", &format!("{n}×{n}"), "MAX_DENSE_ENTRIES"],
        );
    }
    let mut m = Model::new();
    let x = m.block_diag("X", &[usize::MAX, 2]);
    assert_eq!(x.nrows(), usize::MAX); // saturated, not wrapped to 1
    assert_eq!(m.problem().unwrap_err().kind(), ErrorKind::TooLarge);
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let e = m
        .add(
            "big I",
            lmi! { [ p, zeros(2, 1 << 40) ; *, eye(1 << 40) ] >= 0 },
        )
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::TooLarge, "{e}");
    has(&e, &["constraint 'big I'"]);
}

/// Regression from the fuzz: data near 1e308 passed the finiteness checks and the solver
/// reported `optimal` at a point violating another constraint by 1e139 (relative to data of
/// 1e308 that is within tolerance). Entries beyond ±MAX_MAGNITUDE are now rejected.
#[test]
fn enormous_data_is_rejected_naming_the_entry() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    let big = mat![[1.0, 0.0], [0.0, 1e300]];
    let e = m.add("big", lmi! { p >= &big }).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NonFinite);
    has(
        &e,
        &["constraint 'big'", "(2, 2)", "1e300", "MAX_MAGNITUDE"],
    );
    assert!((lmi_dsl::MAX_MAGNITUDE * lmi_dsl::MAX_MAGNITUDE).is_finite()); // squares do not overflow
    let fine = mat![[1.0, 0.0], [0.0, 1e100]];
    m.add("fine", lmi! { p >= &fine }).unwrap();
}

/// Regression from the fuzz: x·[1e150, 0.5] + [0.5, −1] = 0 asks x = −5e-151 and x = 2.
/// The elimination's tolerances were relative to the largest coefficient of all equalities
/// (1e150), so the second row counted as 0 = 1·(tiny) and the model solved as `optimal` with
/// the equality violated by 1. Rows are now scaled one by one.
#[test]
fn inconsistent_equalities_of_very_different_scales() {
    let mut m = Model::new();
    let x = m.scalar("x");
    let (r, k) = (mat![[1e150, 0.5]], mat![[0.5, -1.0]]);
    m.add("eq", lmi! { x * &r + &k == 0 }).unwrap();
    m.add("x >= -10", lmi! { x >= -10.0 }).unwrap();
    let e = m.problem().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InconsistentEquality, "{e}");
    has(&e, &["constraint 'eq'", "1×2"]);
    // Consistent rows of the same scales are fine: x = −5e-151 from both.
    let mut m = Model::new();
    let x = m.scalar("x");
    let (r, k) = (mat![[1e150, 2.0]], mat![[0.5, 1e-150]]);
    m.add("eq", lmi! { x * &r + &k == 0 }).unwrap();
    m.add("x >= -10", lmi! { x >= -10.0 }).unwrap();
    m.minimize(x).unwrap();
    // x is eliminated (consistently): nothing is left to solve for, not an inconsistency.
    assert_eq!(m.problem().unwrap_err().kind(), ErrorKind::UnusedVariable);
}

/// Regression from the fuzz: K = M·Vᵀ with M = [1e150 0 2; 0 −0.075 1; −0.675 0 −1.139]
/// determines the 2×3 V uniquely, but the elimination zeroed the coefficient 2 (2e-150 after
/// scaling its row) and solved with the equality violated by 11. The returned V must satisfy
/// it now.
#[test]
fn equality_with_widely_scaled_coefficients_is_solved_exactly() {
    let mm = mat![[1e150, 0.0, 2.0], [0.0, -0.075, 1.0], [-0.675, 0.0, -1.139]];
    let k = mat![[1.0, -2.0], [0.5, 1.0], [-1.0, 3.0]];
    let mut m = Model::new();
    let v = m.full("V", 2, 3);
    let s = m.scalar("s");
    m.add("eq", lmi! { &k == &mm * v.t() }).unwrap();
    m.add("s >= 1", lmi! { s >= 1.0 }).unwrap();
    m.minimize(s + tr(&mm * v.t() * mat![[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
        .unwrap();
    let sol = m.solve().unwrap();
    assert_eq!(sol.status, sdp_core::Status::Optimal, "{sol}");
    let vv = sol.value(v).unwrap();
    let r = &k - &mm * vv.transpose();
    let mut worst: f64 = 0.0;
    for j in 0..2 {
        for i in 0..3 {
            worst = worst.max(r[(i, j)].abs());
        }
    }
    // Entries of M·Vᵀ add terms up to |1e150 · V₁ⱼ| ≈ |K| = 3, so rounding is ~1e-15.
    assert!(worst <= 1e-9, "residual {worst:e}: {sol}");
}

/// Regression from the fuzz: −Vᵀ·M = r with M = [0.5 1e150 2; −1 −1 0.5; 0 0 −1] has the
/// unique solution V₁ ≈ 1.5e-150, V₂ ≈ 0.5, but the elimination lost V₁ to rounding (V₁ = 0)
/// and the model solved as `optimal` with the equality off by 1.5. The substitution is now
/// checked against the equalities as given, and such a loss is an error.
#[test]
fn badly_scaled_equalities_are_an_error_not_a_wrong_optimum() {
    let mm = mat![[0.5, 1e150, 2.0], [-1.0, -1.0, 0.5], [0.0, 0.0, -1.0]];
    let r = mat![[0.5, -1.0, -1.0]];
    let mut m = Model::new();
    let v = m.full("V", 3, 1);
    let s = m.scalar("s");
    m.add("eq", lmi! { -(v.t()) * &mm == &r }).unwrap();
    m.add("s", lmi! { s + 5.0 > 0 }).unwrap();
    let e = m.problem().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InconsistentEquality, "{e}");
    has(&e, &["constraint 'eq'", "badly scaled", "1×3"]);
}

/// Regression from the fuzz: `sm(0×0 constant) >= 0` was accepted and laid out as a
/// `Psd(0)` block, which shifted the index of the shared diagonal block: the lowered SDP had
/// an entry outside its block and sdp-core rejected it ("a bug in lmi-dsl").
#[test]
fn empty_constraint_is_an_error() {
    let mut m = Model::new();
    let x = m.scalar("x");
    let e = m
        .add("empty", lmi! { sm(Mat::<f64>::zeros(0, 0)) >= 0 })
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Dimension, "{e}");
    has(&e, &["constraint 'empty'", "0×0"]);
    m.add("x > 0", lmi! { x > 0 }).unwrap();
    m.problem().unwrap();
}

/// `e = e + 0.0` twelve thousand times overflowed the stack in `Model::add` (an abort, not
/// a panic). Beyond `MAX_EXPR_DEPTH` the expression holds an error that `add` reports; up
/// to it, a 2 MB thread (the size of a spawned thread's default stack) lowers and solves it.
#[test]
fn expressions_deeper_than_the_limit_are_errors_not_stack_overflows() {
    let run = std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(|| {
            let mut m = Model::new();
            let x = m.scalar("x");
            // Depth 1 (x) + one level per term.
            let mut ok: Expr = x.into_expr();
            for _ in 1..lmi_dsl::MAX_EXPR_DEPTH {
                ok = ok + 1.0;
            }
            m.add("deep", lmi! { ok >= 0 }).unwrap();
            m.add("x <= 1", lmi! { x <= 1.0 }).unwrap();
            m.minimize(x).unwrap();
            let sol = m.solve().unwrap();
            // x + 999 ≥ 0 and x ≤ 1: the minimum is −999.
            let xv = sol.scalar(x).unwrap();
            assert!((xv + 999.0).abs() <= 1e-6, "{xv}");
            let mut deep: Expr = x.into_expr();
            for _ in 0..12_000 {
                deep = deep + 0.0;
            }
            let e = m.add("too deep", lmi! { deep.clone() >= 0 }).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::TooLarge);
            has(&e, &["constraint 'too deep'", "MAX_EXPR_DEPTH = 1000"]);
            let e = m.minimize(deep).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::TooLarge);
        })
        .unwrap();
    run.join().expect("no stack overflow, no panic");
}

/// A variable declared after a solve (or in a clone of the model) is an error for that
/// solution's `value`, not an index out of bounds.
#[test]
fn a_variable_declared_after_the_solve_is_unknown_to_it() {
    let mut m = Model::new();
    let p = m.sym("P", 2);
    m.add("P > 0", lmi! { p > 0 }).unwrap();
    let sol = m.solve().unwrap();
    let q = m.scalar("q");
    let e = sol.value(q).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::UnknownVariable);
    has(&e, &["declared after this solve"]);
    assert!(sol.scalar(q).is_err());
    let mut c = m.clone();
    let r = c.scalar("r");
    assert!(sol.value(r).is_err());
}

/// A zero block `usize::MAX × 0` stores no number, but faer cannot lay it out: a
/// `TooLarge` error instead of a capacity-overflow panic.
#[test]
fn a_zero_block_with_an_enormous_side_is_refused() {
    let mut m = Model::new();
    let x = m.scalar("x");
    let e = m
        .add("k", lmi! { zeros(usize::MAX, 0) * zeros(0, 1) * x >= 0 })
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::TooLarge);
    has(&e, &["MAX_DENSE_ENTRIES"]);
}

/// `structured` with many distinct names: each name is one unknown, repeated names share
/// theirs (names are looked up by hash; a linear search made 100,000 names take 7.5 s).
#[test]
fn structured_variables_with_many_names_share_repeated_ones() {
    let n = 2_000;
    let entry = (0..n)
        .map(|k| format!("x{}", k % (n / 2)))
        .collect::<Vec<_>>()
        .join("+");
    let t = std::time::Instant::now();
    let mut m = Model::new();
    let s = m.structured("S", &[[entry.as_str()]]);
    m.add("S >= 1", lmi! { s >= 1.0 }).unwrap();
    m.minimize(s).unwrap();
    eprintln!("{n} terms, {} distinct: {:?}", n / 2, t.elapsed());
    // S = 2 Σ x_k over n/2 unknowns: min S subject to S ≥ 1 is 1.
    let sol = m.solve().unwrap();
    assert!((sol.objective.unwrap() - 1.0).abs() <= 1e-6, "{sol}");
}
