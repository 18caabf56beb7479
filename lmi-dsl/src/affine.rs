//! The evaluated form of an expression: `M(x) = M₀ + Σₖ xₖ Mₖ` over the model's scalar
//! unknowns `xₖ`, with only the unknowns that occur stored (sorted by index).

use faer::Mat;

/// `constant + Σ terms[k].1 · x[terms[k].0]`.
#[derive(Clone, Debug)]
pub(crate) struct Affine {
    pub constant: Mat<f64>,
    pub terms: Vec<(usize, Mat<f64>)>,
}

impl Affine {
    pub fn constant(m: Mat<f64>) -> Self {
        Affine {
            constant: m,
            terms: Vec::new(),
        }
    }

    pub fn zeros(r: usize, c: usize) -> Self {
        Affine::constant(Mat::zeros(r, c))
    }

    pub fn nrows(&self) -> usize {
        self.constant.nrows()
    }

    pub fn ncols(&self) -> usize {
        self.constant.ncols()
    }

    pub fn is_constant(&self) -> bool {
        self.terms.is_empty()
    }

    /// Applies `f` to the constant and every coefficient.
    pub fn map(&self, f: impl Fn(&Mat<f64>) -> Mat<f64>) -> Affine {
        Affine {
            constant: f(&self.constant),
            terms: self.terms.iter().map(|(k, m)| (*k, f(m))).collect(),
        }
    }

    /// `self + s·other`; shapes must agree (checked by the caller).
    pub fn add_scaled(&self, other: &Affine, s: f64) -> Affine {
        let mut terms = Vec::with_capacity(self.terms.len() + other.terms.len());
        let (mut i, mut j) = (0, 0);
        while i < self.terms.len() || j < other.terms.len() {
            let ki = self.terms.get(i).map(|t| t.0).unwrap_or(usize::MAX);
            let kj = other.terms.get(j).map(|t| t.0).unwrap_or(usize::MAX);
            if ki < kj {
                terms.push(self.terms[i].clone());
                i += 1;
            } else if kj < ki {
                terms.push((kj, &other.terms[j].1 * faer::Scale(s)));
                j += 1;
            } else {
                terms.push((ki, &self.terms[i].1 + &other.terms[j].1 * faer::Scale(s)));
                i += 1;
                j += 1;
            }
        }
        Affine {
            constant: &self.constant + &other.constant * faer::Scale(s),
            terms,
        }
    }

    pub fn scale(&self, s: f64) -> Affine {
        self.map(|m| m * faer::Scale(s))
    }

    pub fn transpose(&self) -> Affine {
        self.map(|m| m.transpose().to_owned())
    }

    /// `A · self` for a constant `A`.
    pub fn lmul(a: &Mat<f64>, x: &Affine) -> Affine {
        x.map(|m| product(a, m))
    }

    /// `self · B` for a constant `B`.
    pub fn rmul(x: &Affine, b: &Mat<f64>) -> Affine {
        x.map(|m| product(m, b))
    }

    /// `s(x) · self` for a 1×1 `s` where at most one of the two depends on the unknowns.
    pub fn scalar_mul(s: &Affine, x: &Affine) -> Affine {
        if s.is_constant() {
            x.scale(s.constant[(0, 0)])
        } else {
            Affine {
                constant: &x.constant * faer::Scale(s.constant[(0, 0)]),
                terms: s
                    .terms
                    .iter()
                    .map(|(k, c)| (*k, &x.constant * faer::Scale(c[(0, 0)])))
                    .collect(),
            }
        }
    }

    pub fn trace(&self) -> Affine {
        let tr = |m: &Mat<f64>| {
            let t: f64 = (0..m.nrows()).map(|i| m[(i, i)]).sum();
            Mat::from_fn(1, 1, |_, _| t)
        };
        self.map(tr)
    }

    /// Assembles a grid of blocks (sizes already checked) into one matrix.
    pub fn assemble(grid: &[Vec<Affine>], heights: &[usize], widths: &[usize]) -> Affine {
        let (r, c): (usize, usize) = (heights.iter().sum(), widths.iter().sum());
        let mut keys: Vec<usize> = grid
            .iter()
            .flatten()
            .flat_map(|a| a.terms.iter().map(|t| t.0))
            .collect();
        keys.sort_unstable();
        keys.dedup();
        let mut out = Affine {
            constant: Mat::zeros(r, c),
            terms: keys.iter().map(|&k| (k, Mat::zeros(r, c))).collect(),
        };
        let mut r0 = 0;
        for (i, row) in grid.iter().enumerate() {
            let mut c0 = 0;
            for (j, cell) in row.iter().enumerate() {
                let (h, w) = (heights[i], widths[j]);
                out.constant
                    .as_mut()
                    .submatrix_mut(r0, c0, h, w)
                    .copy_from(&cell.constant);
                for (k, m) in &cell.terms {
                    let pos = keys.binary_search(k).expect("key collected above");
                    out.terms[pos]
                        .1
                        .as_mut()
                        .submatrix_mut(r0, c0, h, w)
                        .copy_from(m);
                }
                c0 += w;
            }
            r0 += heights[i];
        }
        out
    }

    /// The value at the model scalars `x`.
    pub fn value_at(&self, x: &[f64]) -> Mat<f64> {
        let mut v = self.constant.clone();
        for (k, m) in &self.terms {
            let s = x[*k];
            if s != 0.0 {
                // `v += m · s` entry by entry, without the temporary `m · s` (the same
                // roundings: one product and one sum per entry).
                for j in 0..v.ncols() {
                    for (vi, &mi) in v.col_mut(j).iter_mut().zip(m.col(j).iter()) {
                        *vi += mi * s;
                    }
                }
            }
        }
        v
    }

    /// The first entry that is NaN, infinite or beyond ±[`MAX_MAGNITUDE`](crate::MAX_MAGNITUDE):
    /// `(None | Some(scalar), row, col)`.
    pub fn first_non_finite(&self) -> Option<(Option<usize>, usize, usize)> {
        let find = |m: &Mat<f64>| {
            (0..m.ncols())
                .flat_map(|j| (0..m.nrows()).map(move |i| (i, j)))
                .find(|&(i, j)| {
                    let v = m[(i, j)];
                    !v.is_finite() || v.abs() > crate::error::MAX_MAGNITUDE
                })
        };
        if let Some((i, j)) = find(&self.constant) {
            return Some((None, i, j));
        }
        self.terms
            .iter()
            .find_map(|(k, m)| find(m).map(|(i, j)| (Some(*k), i, j)))
    }
}

/// Largest absolute entry of a sub-block.
pub(crate) fn max_abs(m: faer::MatRef<'_, f64>) -> f64 {
    let mut a: f64 = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            a = a.max(m[(i, j)].abs());
        }
    }
    a
}

/// `A B`, sequential below 10⁶ multiply-adds: faer's `*` runs on its global parallelism
/// (rayon), and waking the pool for the small products of a model costs more than the
/// products (measured: 30 % of a Theorem 1 re-solve of the MIP robot went to thread
/// switches).
fn product(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let work = a.nrows() * a.ncols() * b.ncols();
    let par = if work < 1_000_000 {
        faer::Par::Seq
    } else {
        faer::get_global_parallelism()
    };
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    faer::linalg::matmul::matmul(out.as_mut(), faer::Accum::Replace, a, b, 1.0, par);
    out
}
