//! The [`lmi!`](crate::lmi) macro.

/// Writes a constraint the way the paper does.
///
/// `lmi!{ LHS op RHS }` with `op` one of `>` (≻), `>=` (⪰), `<` (≺), `<=` (⪯), `==`.
/// Each side is an expression (anything [`IntoExpr`](crate::IntoExpr)), `0` (a zero of the
/// other side's size), or a block matrix `[ a, b ; *, c ]`: rows separated by `;`, blocks by
/// `,`, `*` for the transpose of the mirrored block and `0` for a zero block whose size is
/// inferred; use [`I`](crate::I) for an identity of inferred size.
///
/// ```
/// use lmi_dsl::prelude::*;
/// use faer::mat;
/// let (a, bw) = (mat![[0.0, 1.0], [-2.0, -3.0]], mat![[0.0], [1.0]]);
/// let mut m = Model::new();
/// let p = m.sym("P", 2);
/// let gamma = m.scalar("gamma");
/// m.add("P > 0", lmi!{ p > 0 })?;
/// m.add("bounded real", lmi!{ [ sm(p * &a), p * &bw, I ; *, -gamma, 0 ; *, *, -gamma * I ] < 0 })?;
/// m.minimize(gamma)?;
/// assert_eq!(m.problem()?.blocks()[1], sdp_core::Block::Psd(5));
/// # Ok::<(), lmi_dsl::LmiError>(())
/// ```
///
/// Inside a side, a top-level `<` or `>` would end it: write generic arguments
/// (`::<f64>`) and comparisons inside parentheses. A block written `,` inside `<...>`
/// must also be parenthesised. Long constraints may need a higher `#![recursion_limit]`.
#[macro_export]
macro_rules! lmi {
    // Split at the relation.
    (@split [$($l:tt)*] >= $($r:tt)+) => {
        $crate::Constraint::new($crate::lmi!(@side $($l)*), $crate::Sense::Ge, $crate::lmi!(@side $($r)+))
    };
    (@split [$($l:tt)*] <= $($r:tt)+) => {
        $crate::Constraint::new($crate::lmi!(@side $($l)*), $crate::Sense::Le, $crate::lmi!(@side $($r)+))
    };
    (@split [$($l:tt)*] == $($r:tt)+) => {
        $crate::Constraint::new($crate::lmi!(@side $($l)*), $crate::Sense::Eq, $crate::lmi!(@side $($r)+))
    };
    (@split [$($l:tt)*] > $($r:tt)+) => {
        $crate::Constraint::new($crate::lmi!(@side $($l)*), $crate::Sense::Gt, $crate::lmi!(@side $($r)+))
    };
    (@split [$($l:tt)*] < $($r:tt)+) => {
        $crate::Constraint::new($crate::lmi!(@side $($l)*), $crate::Sense::Lt, $crate::lmi!(@side $($r)+))
    };
    (@split [$($l:tt)*] $t:tt $($rest:tt)*) => {
        $crate::lmi!(@split [$($l)* $t] $($rest)*)
    };
    (@split [$($l:tt)*]) => {
        ::core::compile_error!("lmi!: expected one of >, >=, <, <=, == between the two sides")
    };
    // One side.
    (@side 0) => { $crate::Expr::zero() };
    (@side [ $($cells:tt)* ]) => { $crate::lmi!(@block [] [] [] $($cells)*) };
    (@side $($e:tt)+) => { $crate::IntoExpr::into_expr($($e)+) };
    // Block matrix: split cells at `,` and rows at `;`.
    (@block [$($rows:tt)*] [$($row:tt)*] [$($cell:tt)+] , $($rest:tt)*) => {
        $crate::lmi!(@block [$($rows)*] [$($row)* {$($cell)+}] [] $($rest)*)
    };
    (@block [$($rows:tt)*] [$($row:tt)*] [$($cell:tt)+] ; $($rest:tt)*) => {
        $crate::lmi!(@block [$($rows)* [$($row)* {$($cell)+}]] [] [] $($rest)*)
    };
    (@block [$($rows:tt)*] [$($row:tt)*] [$($cell:tt)+]) => {
        $crate::lmi!(@emit [$($rows)* [$($row)* {$($cell)+}]])
    };
    (@block [$($rows:tt)*] [$($row:tt)*] [$($cell:tt)*] $t:tt $($rest:tt)*) => {
        $crate::lmi!(@block [$($rows)*] [$($row)*] [$($cell)* $t] $($rest)*)
    };
    (@emit [$([$({$($c:tt)+})+])+]) => {
        $crate::block(::std::vec![$(::std::vec![$($crate::lmi!(@cell $($c)+)),+]),+])
    };
    (@cell *) => { $crate::Cell::Mirror };
    (@cell 0) => { $crate::Cell::Zero };
    (@cell $($e:tt)+) => { $crate::Cell::Expr($crate::IntoExpr::into_expr($($e)+)) };
    // Entry point.
    ($($t:tt)+) => { $crate::lmi!(@split [] $($t)+) };
}
