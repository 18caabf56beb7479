//! The evaluated form of an expression: `M(x) = M₀ + Σₖ xₖ Mₖ` over the model's scalar
//! unknowns `xₖ`, with only the unknowns that occur stored (sorted by index).

use faer::Mat;

use crate::deadline::Deadline;
use crate::error::LmiError;

/// One dense sub-block of a [`Coef`]: the entries `(row0 + i, col0 + j) = m[(i, j)]`.
#[derive(Clone, Debug)]
pub(crate) struct Tile {
    /// First row of the block in the whole matrix.
    pub row0: usize,
    /// First column of the block in the whole matrix.
    pub col0: usize,
    /// The entries of the block.
    pub m: Mat<f64>,
}

impl Tile {
    fn rect(&self) -> Rect {
        (self.row0, self.col0, self.m.nrows(), self.m.ncols())
    }
}

/// A rectangle `(row, col, height, width)` of a matrix.
pub(crate) type Rect = (usize, usize, usize, usize);

/// Whether two rectangles share an entry.
pub(crate) fn overlaps(a: Rect, b: Rect) -> bool {
    a.0 < b.0 + b.2 && b.0 < a.0 + a.2 && a.1 < b.1 + b.3 && b.1 < a.1 + a.3
}

/// Whether `inner` lies inside `outer`.
fn inside(inner: Rect, outer: Rect) -> bool {
    inner.0 >= outer.0
        && inner.1 >= outer.1
        && inner.0 + inner.2 <= outer.0 + outer.2
        && inner.1 + inner.3 <= outer.1 + outer.3
}

/// The smallest rectangle holding both.
fn bounding(a: Rect, b: Rect) -> Rect {
    let (r0, c0) = (a.0.min(b.0), a.1.min(b.1));
    let (r1, c1) = ((a.0 + a.2).max(b.0 + b.2), (a.1 + a.3).max(b.1 + b.3));
    (r0, c0, r1 - r0, c1 - c0)
}

/// Merges overlapping rectangles into their bounding rectangles until none overlap
/// (sorted by column, then row).
fn disjoint(mut rects: Vec<Rect>) -> Vec<Rect> {
    let mut merged = true;
    while merged {
        merged = false;
        let mut out: Vec<Rect> = Vec::with_capacity(rects.len());
        for r in rects {
            let mut r = r;
            let mut n = 0;
            while n < out.len() {
                if overlaps(out[n], r) {
                    r = bounding(out.swap_remove(n), r);
                    merged = true;
                } else {
                    n += 1;
                }
            }
            out.push(r);
        }
        rects = out;
    }
    rects.sort_unstable_by_key(|r| (r.1, r.0));
    rects
}

/// The coefficient of one scalar unknown: an `nrows × ncols` matrix that is zero outside
/// disjoint dense [`Tile`]s (sorted by first column, then first row). Memory and work scale
/// with the tiles, not with the whole matrix.
#[derive(Clone, Debug)]
pub(crate) struct Coef {
    nrows: usize,
    ncols: usize,
    tiles: Vec<Tile>,
}

impl Coef {
    /// A coefficient from disjoint tiles inside `nrows × ncols` (sorted here).
    pub fn from_tiles(nrows: usize, ncols: usize, mut tiles: Vec<Tile>) -> Coef {
        tiles.sort_unstable_by_key(|t| (t.col0, t.row0));
        debug_assert!(tiles.iter().all(|t| inside(t.rect(), (0, 0, nrows, ncols))));
        Coef {
            nrows,
            ncols,
            tiles,
        }
    }

    /// A coefficient stored as one tile covering the whole matrix.
    pub fn dense(m: Mat<f64>) -> Coef {
        let (nrows, ncols) = (m.nrows(), m.ncols());
        let tiles = if nrows == 0 || ncols == 0 {
            Vec::new()
        } else {
            vec![Tile {
                row0: 0,
                col0: 0,
                m,
            }]
        };
        Coef {
            nrows,
            ncols,
            tiles,
        }
    }

    /// Number of rows of the whole matrix.
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns of the whole matrix.
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// The tiles (disjoint; everything outside them is zero).
    pub fn tiles(&self) -> &[Tile] {
        &self.tiles
    }

    /// Entry `(i, j)` (zero outside the tiles).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        for t in &self.tiles {
            if t.col0 > j {
                break;
            }
            if i >= t.row0 && i < t.row0 + t.m.nrows() && j < t.col0 + t.m.ncols() {
                return t.m[(i - t.row0, j - t.col0)];
            }
        }
        0.0
    }

    /// The stored entries `(row, col, value)`, tile by tile, each by columns.
    pub fn entries(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        self.tiles.iter().flat_map(|t| {
            (0..t.m.ncols()).flat_map(move |j| {
                (0..t.m.nrows()).map(move |i| (t.row0 + i, t.col0 + j, t.m[(i, j)]))
            })
        })
    }

    /// The stored entries inside `rect`.
    pub fn entries_in(&self, rect: Rect) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        self.tiles
            .iter()
            .filter(move |t| overlaps(t.rect(), rect))
            .flat_map(move |t| {
                let (r0, r1) = (
                    t.row0.max(rect.0),
                    (t.row0 + t.m.nrows()).min(rect.0 + rect.2),
                );
                let (c0, c1) = (
                    t.col0.max(rect.1),
                    (t.col0 + t.m.ncols()).min(rect.1 + rect.3),
                );
                (c0..c1)
                    .flat_map(move |j| (r0..r1).map(move |i| (i, j, t.m[(i - t.row0, j - t.col0)])))
            })
    }

    /// The matrix when it is stored as one tile covering it.
    pub fn as_full(&self) -> Option<&Mat<f64>> {
        match &self.tiles[..] {
            [t] if (t.m.nrows(), t.m.ncols()) == (self.nrows, self.ncols) => Some(&t.m),
            _ => None,
        }
    }

    /// The whole matrix, zeros included.
    pub fn to_dense(&self) -> Mat<f64> {
        let mut m = Mat::zeros(self.nrows, self.ncols);
        for t in &self.tiles {
            m.as_mut()
                .submatrix_mut(t.row0, t.col0, t.m.nrows(), t.m.ncols())
                .copy_from(&t.m);
        }
        m
    }

    /// Whether some entry is nonzero.
    pub fn is_nonzero(&self) -> bool {
        self.tiles.iter().any(|t| max_abs(t.m.as_ref()) > 0.0)
    }

    /// Largest absolute entry.
    pub fn max_abs(&self) -> f64 {
        self.tiles
            .iter()
            .fold(0.0f64, |a, t| a.max(max_abs(t.m.as_ref())))
    }

    /// The first entry (by columns) that is NaN, infinite or beyond
    /// ±[`MAX_MAGNITUDE`](crate::MAX_MAGNITUDE).
    pub fn first_non_finite(&self) -> Option<(usize, usize)> {
        self.tiles
            .iter()
            .filter_map(|t| first_non_finite_entry(&t.m).map(|(i, j)| (t.row0 + i, t.col0 + j)))
            .min_by_key(|&(i, j)| (j, i))
    }

    fn map_tiles(&self, f: impl Fn(&Mat<f64>) -> Mat<f64>) -> Coef {
        Coef {
            nrows: self.nrows,
            ncols: self.ncols,
            tiles: self
                .tiles
                .iter()
                .map(|t| Tile {
                    row0: t.row0,
                    col0: t.col0,
                    m: f(&t.m),
                })
                .collect(),
        }
    }

    /// `s ·` the coefficient.
    pub fn scale(&self, s: f64) -> Coef {
        self.map_tiles(|m| m * faer::Scale(s))
    }

    /// The transpose.
    pub fn transpose(&self) -> Coef {
        let tiles = self
            .tiles
            .iter()
            .map(|t| Tile {
                row0: t.col0,
                col0: t.row0,
                m: t.m.transpose().to_owned(),
            })
            .collect();
        Coef::from_tiles(self.ncols, self.nrows, tiles)
    }

    /// The trace (1×1), summed over the diagonal in order as the dense matrix is.
    pub fn trace(&self) -> Coef {
        let t: f64 = (0..self.nrows.min(self.ncols))
            .map(|i| self.get(i, i))
            .sum();
        Coef::dense(Mat::from_fn(1, 1, |_, _| t))
    }

    /// The same coefficient moved to `(r0, c0)` of an `nrows × ncols` matrix.
    fn shifted(self, r0: usize, c0: usize) -> impl Iterator<Item = Tile> {
        self.tiles.into_iter().map(move |t| Tile {
            row0: t.row0 + r0,
            col0: t.col0 + c0,
            m: t.m,
        })
    }

    /// `a + s·b` entry by entry (`a + b·s`, one rounded product and one rounded sum, as
    /// the dense matrices were added) where a tile of `b` lies; the tiles of the result
    /// are the rectangles of both, overlapping ones merged.
    pub fn add_scaled(a: Option<&Coef>, b: Option<&Coef>, s: f64) -> Coef {
        let (nrows, ncols) = a.or(b).map_or((0, 0), |c| (c.nrows(), c.ncols()));
        let empty: &[Tile] = &[];
        let ta = a.map_or(empty, |c| &c.tiles);
        let tb = b.map_or(empty, |c| &c.tiles);
        let rects = disjoint(ta.iter().chain(tb).map(Tile::rect).collect());
        let tiles = rects
            .into_iter()
            .map(|r| {
                let ins: Vec<&Tile> = ta.iter().filter(|t| inside(t.rect(), r)).collect();
                if tb.iter().all(|t| !inside(t.rect(), r)) && ins.len() == 1 && ins[0].rect() == r {
                    return ins[0].clone();
                }
                let mut m = Mat::zeros(r.2, r.3);
                fill_tile(&mut m, r, ta, tb, s);
                Tile {
                    row0: r.0,
                    col0: r.1,
                    m,
                }
            })
            .collect();
        Coef {
            nrows,
            ncols,
            tiles,
        }
    }
}

/// Writes `a + b·s` over the rectangle `r` (the tiles of `a` and `b` inside it) into `m`.
fn fill_tile(m: &mut Mat<f64>, r: Rect, ta: &[Tile], tb: &[Tile], s: f64) {
    m.fill(0.0);
    for t in ta.iter().filter(|t| inside(t.rect(), r)) {
        m.as_mut()
            .submatrix_mut(t.row0 - r.0, t.col0 - r.1, t.m.nrows(), t.m.ncols())
            .copy_from(&t.m);
    }
    for t in tb.iter().filter(|t| inside(t.rect(), r)) {
        for j in 0..t.m.ncols() {
            for i in 0..t.m.nrows() {
                m[(t.row0 - r.0 + i, t.col0 - r.1 + j)] += t.m[(i, j)] * s;
            }
        }
    }
}

/// Recomputes, in place, every tile of `value` (= `a + s·b` by [`Coef::add_scaled`]) that
/// meets `rect`; `false` when a tile of `a` or `b` is not inside a tile of `value` (the
/// structure changed).
pub(crate) fn patch_sum_coef(
    value: &mut Coef,
    a: Option<&Coef>,
    b: Option<&Coef>,
    s: f64,
    rect: Rect,
) -> bool {
    let empty: &[Tile] = &[];
    let ta = a.map_or(empty, |c| &c.tiles);
    let tb = b.map_or(empty, |c| &c.tiles);
    let n_in: usize = value
        .tiles
        .iter()
        .map(|v| {
            let r = v.rect();
            ta.iter().chain(tb).filter(|t| inside(t.rect(), r)).count()
        })
        .sum();
    if n_in != ta.len() + tb.len() {
        return false;
    }
    for v in value.tiles.iter_mut() {
        let r = v.rect();
        if overlaps(r, rect) {
            fill_tile(&mut v.m, r, ta, tb, s);
        }
    }
    true
}

/// Replaces the tiles of `side` inside `rect` by those of `cell` (transposed with
/// `transpose`) placed at the rectangle's corner; `false` when a tile of `side` crosses
/// the rectangle's border or the new tiles' rectangles differ from the old ones.
pub(crate) fn replace_in_rect(side: &mut Coef, rect: Rect, cell: &Coef, transpose: bool) -> bool {
    // The same rectangles (the common case): the entries are copied in place.
    let same = cell.tiles.len()
        == side
            .tiles
            .iter()
            .filter(|t| overlaps(t.rect(), rect))
            .count()
        && cell.tiles.iter().all(|t| {
            let r = if transpose {
                (rect.0 + t.col0, rect.1 + t.row0, t.m.ncols(), t.m.nrows())
            } else {
                (rect.0 + t.row0, rect.1 + t.col0, t.m.nrows(), t.m.ncols())
            };
            side.tiles.iter().any(|s| s.rect() == r)
        });
    if same {
        for t in &cell.tiles {
            let (r0, c0) = if transpose {
                (rect.0 + t.col0, rect.1 + t.row0)
            } else {
                (rect.0 + t.row0, rect.1 + t.col0)
            };
            if let Some(s) = side.tiles.iter_mut().find(|s| (s.row0, s.col0) == (r0, c0)) {
                if transpose {
                    s.m.copy_from(t.m.transpose());
                } else {
                    s.m.copy_from(&t.m);
                }
            }
        }
        return true;
    }
    let cell = if transpose {
        cell.transpose()
    } else {
        cell.clone()
    };
    if side
        .tiles
        .iter()
        .any(|t| overlaps(t.rect(), rect) && !inside(t.rect(), rect))
    {
        return false;
    }
    let old: Vec<Rect> = side
        .tiles
        .iter()
        .filter(|t| inside(t.rect(), rect))
        .map(Tile::rect)
        .collect();
    let new: Vec<Tile> = cell.shifted(rect.0, rect.1).collect();
    let mut new_rects: Vec<Rect> = new.iter().map(Tile::rect).collect();
    new_rects.sort_unstable_by_key(|r| (r.1, r.0));
    if old != new_rects {
        return false;
    }
    side.tiles.retain(|t| !inside(t.rect(), rect));
    side.tiles.extend(new);
    side.tiles.sort_unstable_by_key(|t| (t.col0, t.row0));
    true
}

/// The part of `side` inside `rect`, moved to the origin of an `h × w` matrix; `None` when
/// a tile crosses the rectangle's border.
pub(crate) fn read_rect(side: &Coef, rect: Rect) -> Option<Coef> {
    let mut tiles = Vec::new();
    for t in &side.tiles {
        if inside(t.rect(), rect) {
            tiles.push(Tile {
                row0: t.row0 - rect.0,
                col0: t.col0 - rect.1,
                m: t.m.clone(),
            });
        } else if overlaps(t.rect(), rect) {
            return None;
        }
    }
    Some(Coef::from_tiles(rect.2, rect.3, tiles))
}

/// Groups of tiles whose ranges along one dimension (`key`: first index and length)
/// overlap: `(first, end, tiles)` sorted by `first`.
fn groups(
    tiles: &[Tile],
    key: impl Fn(&Tile) -> (usize, usize),
) -> Vec<(usize, usize, Vec<&Tile>)> {
    let mut sorted: Vec<&Tile> = tiles.iter().collect();
    sorted.sort_by_key(|t| key(t).0);
    let mut out: Vec<(usize, usize, Vec<&Tile>)> = Vec::new();
    for t in sorted {
        let (a, n) = key(t);
        match out.last_mut() {
            Some(g) if a < g.1 => {
                g.1 = g.1.max(a + n);
                g.2.push(t);
            }
            _ => out.push((a, a + n, vec![t])),
        }
    }
    out
}

/// Coefficients of at most this many entries are stored as one dense tile (products,
/// variables): below it the tiles' bookkeeping costs more than the zeros (the re-solves
/// of the 4-state MIP robot were 2–7 % slower with every coefficient tiled).
pub(crate) const DENSE_BELOW: usize = 256;

/// `A · m` for a constant `A`. Each group of tiles sharing columns is multiplied as one
/// dense block over the inner indices `0..end` (starting at 0, so that faer splits the
/// inner dimension where it splits the dense product, and the added terms are exact
/// zeros); products with a dimension of 1 are formed densely (faer takes other paths
/// for them).
fn lmul_coef(a: &Mat<f64>, m: &Coef) -> Coef {
    let (mm, kk, nn) = (a.nrows(), m.nrows, m.ncols);
    if mm * nn <= DENSE_BELOW {
        return Coef::dense(match m.as_full() {
            Some(x) => product(a.as_ref(), x.as_ref()),
            None => product(a.as_ref(), m.to_dense().as_ref()),
        });
    }
    let gs = groups(&m.tiles, |t| (t.col0, t.m.ncols()));
    if mm <= 1 || kk <= 1 || nn <= 1 {
        let d = product(a.as_ref(), m.to_dense().as_ref());
        let tiles = gs
            .iter()
            .map(|&(c0, c1, _)| Tile {
                row0: 0,
                col0: c0,
                m: d.as_ref().submatrix(0, c0, mm, c1 - c0).to_owned(),
            })
            .collect();
        return Coef::from_tiles(mm, nn, tiles);
    }
    let tiles = gs
        .into_iter()
        .map(|(c0, c1, ts)| {
            let k1 = ts.iter().map(|t| t.row0 + t.m.nrows()).max().unwrap_or(0);
            let mut b = Mat::zeros(k1, c1 - c0);
            for t in ts {
                b.as_mut()
                    .submatrix_mut(t.row0, t.col0 - c0, t.m.nrows(), t.m.ncols())
                    .copy_from(&t.m);
            }
            Tile {
                row0: 0,
                col0: c0,
                m: tile_product(a.as_ref().subcols(0, k1), b.as_ref()),
            }
        })
        .collect();
    Coef::from_tiles(mm, nn, tiles)
}

/// `m · B` for a constant `B`, as [`lmul_coef`] by groups of tiles sharing rows (a group
/// of one row gets a second, zero row: faer forms a one-row product by dot products).
fn rmul_coef(m: &Coef, b: &Mat<f64>) -> Coef {
    let (mm, kk, nn) = (m.nrows, m.ncols, b.ncols());
    if mm * nn <= DENSE_BELOW {
        return Coef::dense(match m.as_full() {
            Some(x) => product(x.as_ref(), b.as_ref()),
            None => product(m.to_dense().as_ref(), b.as_ref()),
        });
    }
    let mut gs = groups(&m.tiles, |t| (t.row0, t.m.nrows()));
    if mm <= 1 || kk <= 1 || nn <= 1 {
        let d = product(m.to_dense().as_ref(), b.as_ref());
        let tiles = gs
            .iter()
            .map(|&(r0, r1, _)| Tile {
                row0: r0,
                col0: 0,
                m: d.as_ref().submatrix(r0, 0, r1 - r0, nn).to_owned(),
            })
            .collect();
        return Coef::from_tiles(mm, nn, tiles);
    }
    // Widen one-row groups by a zero row where it is free.
    for n in 0..gs.len() {
        if gs[n].1 - gs[n].0 == 1 {
            let below_free = gs.get(n + 1).is_none_or(|g| g.0 > gs[n].1) && gs[n].1 < mm;
            let above_free = gs[n].0 > 0 && (n == 0 || gs[n - 1].1 < gs[n].0);
            if below_free {
                gs[n].1 += 1;
            } else if above_free {
                gs[n].0 -= 1;
            }
        }
    }
    let tiles = gs
        .into_iter()
        .map(|(r0, r1, ts)| {
            let k1 = ts.iter().map(|t| t.col0 + t.m.ncols()).max().unwrap_or(0);
            let mut x = Mat::zeros(r1 - r0, k1);
            for t in ts {
                x.as_mut()
                    .submatrix_mut(t.row0 - r0, t.col0, t.m.nrows(), t.m.ncols())
                    .copy_from(&t.m);
            }
            let m = if r1 - r0 == 1 {
                // No free row next to it (cannot happen with mm >= 2 unless ...): dense.
                let full = product(m.to_dense().as_ref(), b.as_ref());
                full.as_ref().submatrix(r0, 0, 1, nn).to_owned()
            } else {
                tile_product(x.as_ref(), b.as_ref().subrows(0, k1))
            };
            Tile {
                row0: r0,
                col0: 0,
                m,
            }
        })
        .collect();
    Coef::from_tiles(mm, nn, tiles)
}

/// `constant + Σ terms[k].1 · x[terms[k].0]`: a dense constant and a sparse
/// coefficient ([`Coef`]) per scalar unknown that occurs.
#[derive(Clone, Debug)]
pub(crate) struct Affine {
    pub constant: Mat<f64>,
    pub terms: Vec<(usize, Coef)>,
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

    /// The coefficient of scalar `k`, if it occurs.
    pub fn coef(&self, k: usize) -> Option<&Coef> {
        self.terms
            .binary_search_by_key(&k, |t| t.0)
            .ok()
            .map(|p| &self.terms[p].1)
    }

    /// Applies `f` to the constant and `g` to every coefficient, checking the deadline
    /// about every [`CHECK_ENTRIES`](crate::deadline::CHECK_ENTRIES) numbers (`work`: the
    /// numbers one application touches at most; `stage` names the operation in a
    /// [`TimeLimit`](crate::ErrorKind::TimeLimit) error).
    fn map(
        &self,
        f: impl Fn(&Mat<f64>) -> Mat<f64>,
        g: impl Fn(&Coef) -> Coef,
        work: usize,
        dl: Deadline,
        stage: &str,
    ) -> Result<Affine, LmiError> {
        let every = dl.every(work);
        let mut terms = Vec::with_capacity(self.terms.len());
        for (n, (k, m)) in self.terms.iter().enumerate() {
            dl.check_every(n, every, || stage.to_string())?;
            terms.push((*k, g(m)));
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
                terms.push((kj, Coef::add_scaled(None, Some(&other.terms[j].1), s)));
                j += 1;
            } else {
                let c = Coef::add_scaled(Some(&self.terms[i].1), Some(&other.terms[j].1), s);
                terms.push((ki, c));
                i += 1;
                j += 1;
            }
        }
        Ok(Affine {
            constant: &self.constant + &other.constant * faer::Scale(s),
            terms,
        })
    }

    /// `self + s·other` in place of `self`'s constant (the same numbers as
    /// [`Affine::add_scaled`], bit for bit, without a copy of `self`'s constant).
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
                    terms.push((kj, Coef::add_scaled(None, Some(&other.terms[j].1), s)));
                    j += 1;
                }
                _ => {
                    if let Some((k, m)) = mine.next() {
                        terms.push((k, Coef::add_scaled(Some(&m), Some(&other.terms[j].1), s)));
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
        self.map(
            |m| m * faer::Scale(s),
            |c| c.scale(s),
            work,
            dl,
            "scaling an expression",
        )
    }

    pub fn transpose(&self, dl: Deadline) -> Result<Affine, LmiError> {
        let work = self.nrows() * self.ncols();
        self.map(
            |m| m.transpose().to_owned(),
            Coef::transpose,
            work,
            dl,
            "transposing an expression",
        )
    }

    /// `A · self` for a constant `A`.
    pub fn lmul(a: &Mat<f64>, x: &Affine, dl: Deadline) -> Result<Affine, LmiError> {
        let work = a.nrows() * a.ncols() * x.ncols();
        x.map(
            |m| product(a.as_ref(), m.as_ref()),
            |c| lmul_coef(a, c),
            work,
            dl,
            "multiplying by a constant matrix",
        )
    }

    /// `self · B` for a constant `B`.
    pub fn rmul(x: &Affine, b: &Mat<f64>, dl: Deadline) -> Result<Affine, LmiError> {
        let work = x.nrows() * b.nrows() * b.ncols();
        x.map(
            |m| product(m.as_ref(), b.as_ref()),
            |c| rmul_coef(c, b),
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
                terms.push((*k, Coef::dense(&x.constant * faer::Scale(c.get(0, 0)))));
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
        self.map(tr, Coef::trace, self.nrows(), dl, "taking a trace")
    }

    /// Assembles a grid of blocks (sizes already checked) into one matrix, checking the
    /// deadline per cell and about every [`CHECK_ENTRIES`](crate::deadline::CHECK_ENTRIES)
    /// numbers moved. The cells are consumed: each coefficient's tiles are moved to the
    /// cell's offset, without zero padding (Theorem 1 with a 100×100 `Γ` in a 124×124
    /// block held 0.67 GB of dense coefficients per such block before the tiles).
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
        let mut terms: Vec<Vec<Tile>> = vec![Vec::new(); keys.len()];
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
                let every = dl.every(h * w);
                for (n, (k, m)) in cell.terms.into_iter().enumerate() {
                    dl.check_every(n, every, stage)?;
                    let pos = keys.binary_search(&k).expect("key collected above");
                    terms[pos].extend(m.shifted(r0, c0));
                }
                c0 += w;
            }
            r0 += heights[i];
        }
        let terms = keys
            .into_iter()
            .zip(terms)
            .map(|(k, t)| (k, Coef::from_tiles(r, c, t)))
            .collect();
        Ok(Affine { constant, terms })
    }

    /// The value at the model scalars `x`.
    pub fn value_at(&self, x: &[f64]) -> Mat<f64> {
        let mut v = self.constant.clone();
        for (k, m) in &self.terms {
            let s = x[*k];
            if s != 0.0 {
                // `v += m · s` entry by entry over the tiles (the same roundings: one
                // product and one sum per entry).
                for t in m.tiles() {
                    for j in 0..t.m.ncols() {
                        for i in 0..t.m.nrows() {
                            v[(t.row0 + i, t.col0 + j)] += t.m[(i, j)] * s;
                        }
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
            if let Some((i, j)) = m.first_non_finite() {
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
fn product(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> Mat<f64> {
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

/// [`product`] of a tile: sequential for one column (faer's parallel matrix-vector
/// product splits the inner dimension, which the dense product of more columns does not).
fn tile_product(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> Mat<f64> {
    if b.ncols() == 1 {
        let mut out = Mat::<f64>::zeros(a.nrows(), 1);
        faer::linalg::matmul::matmul(
            out.as_mut(),
            faer::Accum::Replace,
            a,
            b,
            1.0,
            faer::Par::Seq,
        );
        out
    } else {
        product(a, b)
    }
}

#[cfg(test)]
mod tests {
    //! The tiled products give the dense products' numbers (zeros up to their sign).
    use super::*;

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            self.0 >> 33
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
        fn value(&mut self) -> f64 {
            (self.next() as f64 / (1u64 << 31) as f64 - 0.5) * 3.7
        }
    }

    /// A random coefficient of disjoint tiles.
    fn random_coef(g: &mut Lcg, r: usize, c: usize) -> Coef {
        let mut rects: Vec<Rect> = Vec::new();
        for _ in 0..1 + g.below(4) {
            let (r0, c0) = (g.below(r), g.below(c));
            let (h, w) = (1 + g.below((r - r0).min(6)), 1 + g.below((c - c0).min(6)));
            rects.push((r0, c0, h, w));
        }
        let tiles = disjoint(rects)
            .into_iter()
            .map(|(r0, c0, h, w)| Tile {
                row0: r0,
                col0: c0,
                m: Mat::from_fn(h, w, |_, _| if g.below(5) == 0 { 0.0 } else { g.value() }),
            })
            .collect();
        Coef::from_tiles(r, c, tiles)
    }

    fn bits(m: &Mat<f64>) -> Vec<u64> {
        (0..m.ncols())
            .flat_map(|j| (0..m.nrows()).map(move |i| (m[(i, j)] + 0.0).to_bits()))
            .collect()
    }

    #[test]
    fn tiled_products_match_the_dense_products() {
        let mut g = Lcg(7);
        let dims = [1, 2, 3, 5, 8, 13, 24, 31, 64, 100, 124];
        for n in 0..600 {
            let pick = |g: &mut Lcg| dims[g.below(dims.len())];
            let (m, k, c) = if n == 0 {
                (3, 600, 4)
            } else {
                (pick(&mut g), pick(&mut g), pick(&mut g))
            };
            let x = random_coef(&mut g, k, c);
            let a = Mat::from_fn(m, k, |_, _| g.value());
            let want = product(a.as_ref(), x.to_dense().as_ref());
            let got = lmul_coef(&a, &x);
            assert_eq!(bits(&got.to_dense()), bits(&want), "A·X {m}×{k}×{c}");
            let y = random_coef(&mut g, m, k);
            let b = Mat::from_fn(k, c, |_, _| g.value());
            let want = product(y.to_dense().as_ref(), b.as_ref());
            let got = rmul_coef(&y, &b);
            assert_eq!(bits(&got.to_dense()), bits(&want), "X·B {m}×{k}×{c}");
        }
    }

    #[test]
    fn tiled_sums_match_the_dense_sums() {
        let mut g = Lcg(11);
        for _ in 0..500 {
            let (r, c) = (1 + g.below(20), 1 + g.below(20));
            let (x, y) = (random_coef(&mut g, r, c), random_coef(&mut g, r, c));
            let s = g.value();
            let want = &x.to_dense() + &y.to_dense() * faer::Scale(s);
            let got = Coef::add_scaled(Some(&x), Some(&y), s);
            assert_eq!(bits(&got.to_dense()), bits(&want));
            assert_eq!(
                bits(&x.transpose().to_dense()),
                bits(&x.to_dense().transpose().to_owned())
            );
            for (i, j, v) in got.entries() {
                assert_eq!(got.get(i, j).to_bits(), v.to_bits());
            }
        }
    }
}
