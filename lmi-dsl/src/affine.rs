//! The evaluated form of an expression: `M(x) = M₀ + Σₖ xₖ Mₖ` over the model's scalar
//! unknowns `xₖ`, with only the unknowns that occur stored (sorted by index).

use faer::Mat;

use crate::deadline::Deadline;
use crate::error::LmiError;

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

    /// Applies `f` to the constant and every coefficient, checking the deadline about
    /// every [`CHECK_ENTRIES`](crate::deadline::CHECK_ENTRIES) numbers (`work`: the numbers
    /// one application touches; `stage` names the operation in a
    /// [`TimeLimit`](crate::ErrorKind::TimeLimit) error).
    fn map(
        &self,
        f: impl Fn(&Mat<f64>) -> Mat<f64>,
        work: usize,
        dl: Deadline,
        stage: &str,
    ) -> Result<Affine, LmiError> {
        let every = dl.every(work);
        let mut terms = Vec::with_capacity(self.terms.len());
        for (n, (k, m)) in self.terms.iter().enumerate() {
            dl.check_every(n, every, || stage.to_string())?;
            terms.push((*k, f(m)));
        }
        Ok(Affine {
            constant: f(&self.constant),
            terms,
        })
    }

    /// `self + s·other`; shapes must agree (checked by the caller).
    pub fn add_scaled(&self, other: &Affine, s: f64, dl: Deadline) -> Result<Affine, LmiError> {
        let mut terms = Vec::with_capacity(self.terms.len() + other.terms.len());
        let every = dl.every(self.nrows() * self.ncols());
        let (mut i, mut j) = (0, 0);
        while i < self.terms.len() || j < other.terms.len() {
            dl.check_every(terms.len(), every, || "adding expressions".to_string())?;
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
        Ok(Affine {
            constant: &self.constant + &other.constant * faer::Scale(s),
            terms,
        })
    }

    /// `self + s·other` in place of `self`'s matrices (the same numbers as
    /// [`Affine::add_scaled`], bit for bit, without a copy of `self`: for a large
    /// constraint the copy was a fifth of its evaluation and doubled its memory).
    pub fn add_scaled_into(self, other: &Affine, s: f64, dl: Deadline) -> Result<Affine, LmiError> {
        let Affine {
            mut constant,
            terms: mine,
        } = self;
        let mut terms = Vec::with_capacity(mine.len() + other.terms.len());
        let every = dl.every(constant.nrows() * constant.ncols());
        let mut mine = mine.into_iter().peekable();
        let mut j = 0;
        loop {
            dl.check_every(terms.len(), every, || "adding expressions".to_string())?;
            let ki = mine.peek().map_or(usize::MAX, |t| t.0);
            let kj = other.terms.get(j).map_or(usize::MAX, |t| t.0);
            match (mine.peek().is_some(), j < other.terms.len()) {
                (false, false) => break,
                _ if ki < kj => terms.extend(mine.next()),
                _ if kj < ki => {
                    terms.push((kj, &other.terms[j].1 * faer::Scale(s)));
                    j += 1;
                }
                _ => {
                    if let Some((k, mut m)) = mine.next() {
                        add_scaled_in_place(&mut m, &other.terms[j].1, s);
                        terms.push((k, m));
                    }
                    j += 1;
                }
            }
        }
        add_scaled_in_place(&mut constant, &other.constant, s);
        Ok(Affine { constant, terms })
    }

    pub fn scale(&self, s: f64, dl: Deadline) -> Result<Affine, LmiError> {
        let work = self.nrows() * self.ncols();
        self.map(|m| m * faer::Scale(s), work, dl, "scaling an expression")
    }

    pub fn transpose(&self, dl: Deadline) -> Result<Affine, LmiError> {
        let work = self.nrows() * self.ncols();
        self.map(
            |m| m.transpose().to_owned(),
            work,
            dl,
            "transposing an expression",
        )
    }

    /// `A · self` for a constant `A`.
    pub fn lmul(a: &Mat<f64>, x: &Affine, dl: Deadline) -> Result<Affine, LmiError> {
        let work = a.nrows() * a.ncols() * x.ncols();
        x.map(
            |m| product(a, m),
            work,
            dl,
            "multiplying by a constant matrix",
        )
    }

    /// `self · B` for a constant `B`.
    pub fn rmul(x: &Affine, b: &Mat<f64>, dl: Deadline) -> Result<Affine, LmiError> {
        let work = x.nrows() * b.nrows() * b.ncols();
        x.map(
            |m| product(m, b),
            work,
            dl,
            "multiplying by a constant matrix",
        )
    }

    /// `s(x) · self` for a 1×1 `s` where at most one of the two depends on the unknowns.
    pub fn scalar_mul(s: &Affine, x: &Affine, dl: Deadline) -> Result<Affine, LmiError> {
        if s.is_constant() {
            x.scale(s.constant[(0, 0)], dl)
        } else {
            let every = dl.every(x.nrows() * x.ncols());
            let mut terms = Vec::with_capacity(s.terms.len());
            for (n, (k, c)) in s.terms.iter().enumerate() {
                dl.check_every(n, every, || {
                    "multiplying by a scalar expression".to_string()
                })?;
                terms.push((*k, &x.constant * faer::Scale(c[(0, 0)])));
            }
            Ok(Affine {
                constant: &x.constant * faer::Scale(s.constant[(0, 0)]),
                terms,
            })
        }
    }

    pub fn trace(&self, dl: Deadline) -> Result<Affine, LmiError> {
        let tr = |m: &Mat<f64>| {
            let t: f64 = (0..m.nrows()).map(|i| m[(i, i)]).sum();
            Mat::from_fn(1, 1, |_, _| t)
        };
        self.map(tr, self.nrows(), dl, "taking a trace")
    }

    /// Assembles a grid of blocks (sizes already checked) into one matrix, checking the
    /// deadline per cell and about every [`CHECK_ENTRIES`](crate::deadline::CHECK_ENTRIES)
    /// numbers written. The cells are consumed: each coefficient matrix is freed once it is
    /// copied, and a coefficient of the result is allocated when a cell first writes it, so
    /// the memory of the cells is reused for the result instead of adding to it (Theorem 1
    /// with a 100×100 `Γ` in a 124×124 block: the process held 1.08 GB after the first such
    /// block when the cells were kept to the end, 0.67 GB now).
    pub fn assemble(
        grid: Vec<Vec<Affine>>,
        heights: &[usize],
        widths: &[usize],
        dl: Deadline,
    ) -> Result<Affine, LmiError> {
        let stage = || "assembling a block matrix".to_string();
        let (r, c): (usize, usize) = (heights.iter().sum(), widths.iter().sum());
        let mut keys: Vec<usize> = grid
            .iter()
            .flatten()
            .flat_map(|a| a.terms.iter().map(|t| t.0))
            .collect();
        keys.sort_unstable();
        keys.dedup();
        let mut constant = Mat::zeros(r, c);
        let mut terms: Vec<Option<Mat<f64>>> = vec![None; keys.len()];
        // (Allocating and zeroing the r×c matrices is most of the work: page faults on
        // fresh memory. Each write is counted as the whole matrix.)
        let every = dl.every(r * c);
        let mut written = 0;
        let mut r0 = 0;
        for (i, row) in grid.into_iter().enumerate() {
            let mut c0 = 0;
            for (j, cell) in row.into_iter().enumerate() {
                let (h, w) = (heights[i], widths[j]);
                dl.check(stage)?;
                constant
                    .as_mut()
                    .submatrix_mut(r0, c0, h, w)
                    .copy_from(&cell.constant);
                for (k, m) in cell.terms {
                    written += 1;
                    dl.check_every(written, every, stage)?;
                    let pos = keys.binary_search(&k).expect("key collected above");
                    terms[pos]
                        .get_or_insert_with(|| Mat::zeros(r, c))
                        .as_mut()
                        .submatrix_mut(r0, c0, h, w)
                        .copy_from(&m);
                }
                c0 += w;
            }
            r0 += heights[i];
        }
        let terms = keys
            .into_iter()
            .zip(terms)
            .map(|(k, m)| (k, m.expect("every key is written by its cell")))
            .collect();
        Ok(Affine { constant, terms })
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
    /// `(None | Some(scalar), row, col)`, checking the deadline about every
    /// [`CHECK_ENTRIES`](crate::deadline::CHECK_ENTRIES) numbers read.
    pub fn first_non_finite(
        &self,
        dl: Deadline,
    ) -> Result<Option<(Option<usize>, usize, usize)>, LmiError> {
        if let Some((i, j)) = first_non_finite_entry(&self.constant) {
            return Ok(Some((None, i, j)));
        }
        let every = dl.every(self.nrows() * self.ncols());
        for (n, (k, m)) in self.terms.iter().enumerate() {
            dl.check_every(n, every, || {
                "checking the entries for NaN and infinity".to_string()
            })?;
            if let Some((i, j)) = first_non_finite_entry(m) {
                return Ok(Some((Some(*k), i, j)));
            }
        }
        Ok(None)
    }
}

/// The first entry (by columns) of `m` that is NaN, infinite or beyond
/// ±[`MAX_MAGNITUDE`](crate::MAX_MAGNITUDE).
pub(crate) fn first_non_finite_entry(m: &Mat<f64>) -> Option<(usize, usize)> {
    (0..m.ncols())
        .flat_map(|j| (0..m.nrows()).map(move |i| (i, j)))
        .find(|&(i, j)| {
            let v = m[(i, j)];
            !v.is_finite() || v.abs() > crate::error::MAX_MAGNITUDE
        })
}

/// `a += b · s` entry by entry: one rounded product and one rounded sum per entry, the
/// numbers of `&a + &b * Scale(s)`.
fn add_scaled_in_place(a: &mut Mat<f64>, b: &Mat<f64>, s: f64) {
    for j in 0..a.ncols() {
        for (x, &y) in a.col_mut(j).iter_mut().zip(b.col(j).iter()) {
            *x += y * s;
        }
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
