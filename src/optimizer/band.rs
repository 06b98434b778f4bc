//! A symmetric band matrix: entries (i, j) with |i − j| <= b, each row stored whole (2b + 1
//! slots, both triangles) so that a row times a vector is one contiguous dot product.
//! Products skip the rows outside the span of nonzero diagonals: for a positive semi-definite
//! matrix a zero diagonal entry means a zero row and column (a projector no viewer sees).

/// Symmetric band matrix of size n and half-bandwidth b.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    n: usize,
    b: usize,
    data: Vec<f64>,
    /// Rows `span.0..span.1` hold every nonzero diagonal entry.
    span: (usize, usize),
}

impl Band {
    /// A zero matrix.
    pub fn zeros(n: usize, b: usize) -> Self {
        let empty = Band {
            n: 0,
            b: 0,
            data: Vec::new(),
            span: (0, 0),
        };
        empty.into_zeros(n, b)
    }

    /// A zero matrix like [`Band::zeros`], in this one's memory.
    pub fn into_zeros(self, n: usize, b: usize) -> Self {
        let b = b.min(n.saturating_sub(1));
        let mut data = self.data;
        data.clear();
        data.resize(n * (2 * b + 1), 0.0);
        Band {
            n,
            b,
            data,
            span: (0, n),
        }
    }

    /// Narrows the products to the rows with a nonzero diagonal entry; call it once the
    /// matrix is built, and only on positive semi-definite matrices.
    pub fn trim(&mut self) {
        let nonzero = |i: &usize| self.diag(*i) != 0.0;
        let lo = (0..self.n).find(nonzero).unwrap_or(0);
        let hi = (0..self.n).rev().find(nonzero).map_or(lo, |i| i + 1);
        self.span = (lo, hi);
    }

    /// The rows the products visit: every other row and column is zero.
    pub fn span(&self) -> std::ops::Range<usize> {
        self.span.0..self.span.1
    }

    /// Size.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Half-bandwidth.
    pub fn bandwidth(&self) -> usize {
        self.b
    }

    #[inline]
    fn at(&self, i: usize, j: usize) -> usize {
        i * (2 * self.b + 1) + (j + self.b - i)
    }

    /// Entry (i, j); zero outside the band.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i.abs_diff(j) > self.b {
            0.0
        } else {
            self.data[self.at(i, j)]
        }
    }

    /// Adds `v` to (i, j) and, off the diagonal, to (j, i); |i − j| must be within the band.
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        debug_assert!(i.abs_diff(j) <= self.b);
        let k = self.at(i, j);
        self.data[k] += v;
        if i != j {
            let k = self.at(j, i);
            self.data[k] += v;
        }
    }

    /// Adds `s·w[t]` to (i, i + t) for every t, in the upper triangle only (i + t within the
    /// band and the matrix): a builder's fast path, to be followed by [`Band::mirror_upper`].
    /// The same additions as [`Band::add`] on each entry, so the same bits.
    #[inline]
    pub fn add_upper_row(&mut self, i: usize, s: f64, w: &[f64]) {
        debug_assert!(w.len() <= self.b + 1 && i + w.len() <= self.n);
        let start = self.at(i, i);
        for (d, &wt) in self.data[start..start + w.len()].iter_mut().zip(w) {
            *d += s * wt;
        }
    }

    /// Sets the lower triangle to the upper one, after [`Band::add_upper_row`]: B is
    /// symmetric, and [`Band::add`] would have made both triangles alike bit for bit.
    pub fn mirror_upper(&mut self) {
        for i in 0..self.n {
            for j in i + 1..(i + self.b + 1).min(self.n) {
                let (lower, upper) = (self.at(j, i), self.at(i, j));
                self.data[lower] = self.data[upper];
            }
        }
    }

    /// The diagonal entries in order.
    #[inline]
    pub fn diagonal(&self) -> impl Iterator<Item = f64> + '_ {
        self.data[self.b..].iter().step_by(2 * self.b + 1).copied()
    }

    /// Diagonal entry i.
    #[inline]
    pub fn diag(&self, i: usize) -> f64 {
        self.data[self.at(i, i)]
    }

    /// Row i times x.
    #[inline(always)]
    pub fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let (lo, row) = self.row(i);
        dot(row, &x[lo..])
    }

    /// Row i's stored entries between the span's ends, and the column of the first.
    #[inline]
    pub fn row(&self, i: usize) -> (usize, &[f64]) {
        let lo = i.saturating_sub(self.b).max(self.span.0);
        let hi = (i + self.b + 1).min(self.span.1).max(lo);
        (lo, &self.data[self.at(i, lo)..self.at(i, lo) + (hi - lo)])
    }

    /// out += s·(column i of B).
    #[inline(always)]
    pub fn add_column(&self, i: usize, s: f64, out: &mut [f64]) {
        if !self.span().contains(&i) {
            return;
        }
        // B is symmetric: column i is row i.
        let lo = i.saturating_sub(self.b).max(self.span.0);
        let hi = (i + self.b + 1).min(self.span.1);
        let row = &self.data[self.at(i, lo)..self.at(i, lo) + (hi - lo)];
        for (o, r) in out[lo..hi].iter_mut().zip(row) {
            *o += s * r;
        }
    }

    /// out = B·x.
    #[inline(always)]
    pub fn mul(&self, x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        // The common half-bandwidths with the row width a constant, so that the interior
        // rows' dot products unroll; the arithmetic is [`dot`]'s.
        macro_rules! widths {
            ($($b:literal)*) => {
                match self.b {
                    $($b => self.mul_rows::<{ 2 * $b + 1 }>(x, out),)*
                    _ => self.mul_rows::<0>(x, out),
                }
            };
        }
        widths!(1 2 3 4 5 6 7 8 9 10 11 12);
    }

    /// [`Band::mul`] after `out` is cleared: the rows whose band lies inside the span through
    /// [`dot`] at the constant width `W` (2b + 1; 0: none is), the others as they are.
    #[inline(always)]
    fn mul_rows<const W: usize>(&self, x: &[f64], out: &mut [f64]) {
        let (b, (lo, hi)) = (self.b, self.span);
        let interior = if W == 0 {
            0..0
        } else {
            (lo + b).min(hi)..hi.saturating_sub(b).max(lo + b).min(hi)
        };
        for i in (lo..interior.start).chain(interior.end..hi) {
            out[i] = self.row_dot(i, x);
        }
        for i in interior {
            let row: &[f64; W] = self.data[i * W..(i + 1) * W]
                .try_into()
                .expect("W = 2b + 1");
            let x: &[f64; W] = x[i - b..i - b + W].try_into().expect("row inside x");
            out[i] = dot(row, x);
        }
    }

    /// xᵀ·B·x.
    pub fn quad(&self, x: &[f64]) -> f64 {
        self.span().map(|i| x[i] * self.row_dot(i, x)).sum()
    }
}

/// aᵀb over the shorter length in four partial sums, element t into sum t mod 4, so that a
/// short dot product is four short chains of additions instead of one long one. The sums
/// pair up as (0 + 2) + (1 + 3), and addition commutes: the same row stored wider, with
/// zeros before or after its entries, gives the same result bit for bit.
#[inline(always)]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (ca, cb) = (a[..n].chunks_exact(4), b[..n].chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    for (k, (x, y)) in ra.iter().zip(rb).enumerate() {
        acc[k] += x * y;
    }
    (acc[0] + acc[2]) + (acc[1] + acc[3])
}

/// The factorization L·D·Lᵀ (L unit lower triangular and banded, D diagonal) of B
/// restricted to a sorted index set, plus a ridge on the diagonal. Entries of the restricted
/// matrix more than b apart are more than b apart in B, hence zero, so L keeps B's
/// bandwidth: O(n·b²) to factor, O(n·b) to solve.
///
/// Stored by columns and factored right-looking (each column updates the ones after it, and
/// those updates are independent of each other). Without the square roots of a Cholesky
/// factor, the chain from one pivot to the next is one division and one product.
#[derive(Default)]
pub struct BandLdlt {
    m: usize,
    w: usize,
    /// l[j·w + (i − j)] = L_ij for j < i < j + w, and l[j·w] = D_j; w − 1
    /// zero columns of padding at the end let every column run the full width.
    l: Vec<f64>,
    /// 1 / D_j.
    inv_d: Vec<f64>,
    /// Column j before scaling: the updates need both it and L's column. Also the vector of
    /// a rank-one update.
    col: Vec<f64>,
    /// An inserted variable's row of L before scaling (its leading part).
    lead: Vec<f64>,
    /// The index set factored last, for [`BandLdlt::update`]; empty when there is none.
    idx: Vec<usize>,
}

/// Most entries [`BandLdlt::update`] takes out of a factor before it refactors instead: each
/// costs O(n·b), a refactor O(n·b²).
pub const MAX_REMOVALS: usize = 2;

impl BandLdlt {
    /// Factors B restricted to `idx` (ascending) plus `ridge`·I into this factor's buffers;
    /// false if that is not numerically positive definite.
    pub fn refactor(&mut self, b: &Band, idx: &[usize], ridge: f64) -> bool {
        let m = idx.len();
        let w = b.bandwidth() + 1;
        (self.m, self.w) = (m, w);
        self.idx.clear();
        self.gather(b, idx, ridge);
        self.inv_d.clear();
        let (l, inv_d, col) = (&mut self.l, &mut self.inv_d, &mut self.col);
        // The common widths with the width a constant, so that the short loops unroll; the
        // arithmetic is the same.
        macro_rules! widths {
            ($($n:literal)*) => {
                match w {
                    $($n => factor_columns::<$n>(l, inv_d, col, m, w),)*
                    _ => factor_columns::<0>(l, inv_d, col, m, w),
                }
            };
        }
        let ok = widths!(2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17);
        if ok {
            self.idx.extend_from_slice(idx);
        }
        ok
    }

    /// Forgets the last factorization, so that the next [`Self::update`] refactors. Call it
    /// whenever B or the ridge changes.
    pub fn forget(&mut self) {
        self.idx.clear();
    }

    /// [`Self::refactor`] for the same B and ridge as the last factorization (the caller's
    /// promise), updating that factor where `idx` is its index set with at most
    /// [`MAX_REMOVALS`] entries taken out or one added, and doing nothing where `idx` is the
    /// same set.
    pub fn update(&mut self, b: &Band, idx: &[usize], ridge: f64) -> bool {
        if self.w == b.bandwidth() + 1 && !self.idx.is_empty() {
            let updated = if let Some((removed, count)) = removals(&self.idx, idx) {
                // Highest first: a removal moves only the positions after it.
                removed[..count].iter().rev().all(|&k| self.remove(k))
            } else {
                insertion(&self.idx, idx).is_some_and(|k| self.insert(b, k, idx[k], ridge))
            };
            if updated {
                self.idx.clear();
                self.idx.extend_from_slice(idx);
                return true;
            }
        }
        self.refactor(b, idx, ridge)
    }

    /// Puts variable `v` of B in at position k of the factor (between positions k − 1 and k
    /// of the last index set): L's new row k from the leading block (a forward solve on at
    /// most b columns), its pivot, its column below, and the rank-one downdate that column
    /// makes to the trailing block. False where a pivot loses too much to cancellation to be
    /// trusted; the factor is then spoilt, and the caller refactors.
    fn insert(&mut self, b: &Band, k: usize, v: usize, ridge: f64) -> bool {
        let (m, w) = (self.m, self.w);
        // Leading positions coupled to v: p0..k (at most w − 1 of them).
        let p0 = (k.saturating_sub(w - 1)..k)
            .find(|&p| self.idx[p] + b.b >= v)
            .unwrap_or(k);
        // z = L₁₁⁻¹·a (a = B's row v on the leading positions; z is zero before p0), then
        // L's row k is D⁻¹·z and the pivot a_vv − zᵀD⁻¹z.
        let z = &mut self.lead;
        z.clear();
        let mut pivot = b.get(v, v) + ridge;
        for p in p0..k {
            let mut zp = b.get(v, self.idx[p]);
            for (q, zq) in (p0..p).zip(z.iter()) {
                zp -= self.l[q * w + (p - q)] * zq;
            }
            z.push(zp);
            pivot -= zp * zp * self.inv_d[p];
        }
        if pivot <= 1e-8 * (b.get(v, v) + ridge) || !pivot.is_finite() {
            return false;
        }
        // The column below the new pivot, on the old positions k..k + w − 1:
        // (a − L₃₁·z) / pivot.
        let below = &mut self.col;
        below.clear();
        below.resize(m + 1 + w, 0.0);
        for q in k..(k + w - 1).min(m) {
            let mut u = b.get(v, self.idx[q]);
            for (p, zp) in (p0..k).zip(z.iter()) {
                if q - p < w {
                    u -= self.l[p * w + (q - p)] * zp;
                }
            }
            below[q + 1] = u / pivot;
        }
        // Row k enters the columns that reach it: their entries from row k on move down one
        // (the one that leaves the band is zero, B coupling no variables further apart).
        for p in k.saturating_sub(w - 1)..k {
            let col = &mut self.l[p * w..(p + 1) * w];
            if col[w - 1] != 0.0 {
                return false;
            }
            col.copy_within(k - p..w - 1, k - p + 1);
            col[k - p] = p.checked_sub(p0).map_or(0.0, |t| z[t] * self.inv_d[p]);
        }
        // Column k itself, then the downdate of the columns after it.
        self.l.splice(k * w..k * w, std::iter::repeat_n(0.0, w));
        self.l.truncate((m + 1 + w) * w);
        self.l[k * w] = pivot;
        self.l[k * w + 1..(k + 1) * w].copy_from_slice(&below[k + 1..k + w]);
        self.inv_d.insert(k, 1.0 / pivot);
        self.m = m + 1;
        rank_one(&mut self.l, &mut self.inv_d, below, k + 1, m + 1, w, -pivot)
    }

    /// Takes position k out of the factor. Columns before k keep their values (their rows
    /// after k move up by one); the rest gains D_k·z·zᵀ with z = L's column k below the
    /// diagonal, a rank-one update (Gill, Golub, Murray and Saunders 1974, method C1), which
    /// keeps every pivot positive; false only if the factor held a NaN (it is then spoilt).
    fn remove(&mut self, k: usize) -> bool {
        let (m, w) = (self.m, self.w);
        let l = &mut self.l;
        let alpha = l[k * w];
        let z = &mut self.col;
        z.clear();
        z.resize(m + w, 0.0);
        z[k..k + w - 1].copy_from_slice(&l[k * w + 1..(k + 1) * w]);
        for j in k.saturating_sub(w - 1)..k {
            let col = &mut l[j * w..(j + 1) * w];
            col.copy_within(k - j + 1.., k - j);
            col[w - 1] = 0.0;
        }
        l.drain(k * w..(k + 1) * w);
        l.extend(std::iter::repeat_n(0.0, w));
        self.inv_d.remove(k);
        self.m = m - 1;
        rank_one(l, &mut self.inv_d, z, k, m - 1, w, alpha)
    }

    /// The restricted matrix plus the ridge into `l`, column j from row idx[j] of B (B is
    /// symmetric).
    fn gather(&mut self, b: &Band, idx: &[usize], ridge: f64) {
        let (m, w) = (idx.len(), self.w);
        let l = &mut self.l;
        l.clear();
        l.resize((m + w) * w, 0.0);
        for (j, (&bj, col)) in idx.iter().zip(l.chunks_exact_mut(w)).enumerate() {
            let row = &b.data[bj * (2 * b.b + 1) + b.b..(bj + 1) * (2 * b.b + 1)];
            // Ascending: past the band once, past it for good.
            for (slot, &bi) in col.iter_mut().zip(&idx[j..]) {
                match row.get(bi - bj) {
                    Some(v) => *slot = *v,
                    None => break,
                }
            }
            col[0] += ridge;
        }
    }

    /// Overwrites `y` (indexed like `idx`) with (L·D·Lᵀ)⁻¹·y.
    pub fn solve(&self, y: &mut [f64]) {
        let (m, w, l) = (self.m, self.w, &self.l);
        // L·z = y by columns: z_j is final, its share taken off the rows below.
        for j in 0..m {
            let z = y[j];
            let end = (j + w).min(m);
            for (yi, lij) in y[j + 1..end].iter_mut().zip(&l[j * w + 1..]) {
                *yi -= lij * z;
            }
        }
        for (yj, r) in y.iter_mut().zip(&self.inv_d) {
            *yj *= r;
        }
        // Lᵀ·x = D⁻¹·z by rows of Lᵀ (columns of L); x_{j+1}, found just before, enters last.
        for j in (0..m).rev() {
            let end = (j + w).min(m);
            if end > j + 1 {
                let col = &l[j * w + 1..j * w + (end - j)];
                let far = dot(&col[1..], &y[j + 2..end]);
                y[j] -= far + col[0] * y[j + 1];
            }
        }
    }
}

/// Columns `from..m` of the factor (L by columns in `l`, width `w`, D's inverse in `inv_d`)
/// gain alpha·z·zᵀ (z indexed by position, zero before `from`; overwritten): Gill, Golub,
/// Murray and Saunders' method C1. False if a pivot does not stay positive or keeps less
/// than 1e-8 of itself (a downdate, alpha < 0, cancelling; an update cannot).
fn rank_one(
    l: &mut [f64],
    inv_d: &mut [f64],
    z: &mut [f64],
    from: usize,
    m: usize,
    w: usize,
    mut alpha: f64,
) -> bool {
    for j in from..m {
        let p = z[j];
        if p == 0.0 {
            continue;
        }
        let d = l[j * w];
        let d_new = d + alpha * p * p;
        if d_new <= 1e-8 * d || d_new.is_nan() {
            return false;
        }
        // One division per column, not three: it is on the chain to the next column.
        let inv = 1.0 / d_new;
        let beta = p * alpha * inv;
        alpha *= d * inv;
        l[j * w] = d_new;
        inv_d[j] = inv;
        let col = &mut l[j * w + 1..(j + 1) * w];
        for (zi, lij) in z[j + 1..].iter_mut().zip(col.iter_mut()) {
            *zi -= p * *lij;
            *lij += beta * *zi;
        }
    }
    true
}

/// The right-looking LDLᵀ of the gathered columns in `l` (width `W`, or `w` when `W` is 0),
/// D's inverse into `inv_d`; false at a pivot that is not positive.
fn factor_columns<const W: usize>(
    l: &mut [f64],
    inv_d: &mut Vec<f64>,
    col: &mut Vec<f64>,
    m: usize,
    w: usize,
) -> bool {
    let w = if W == 0 { w } else { W };
    for j in 0..m {
        let (column, rest) = l[j * w..].split_at_mut(w);
        let d = column[0];
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let r = 1.0 / d;
        inv_d.push(r);
        col.clear();
        col.extend_from_slice(column);
        column[1..].iter_mut().for_each(|v| *v *= r);
        // A_ik −= L_ij·A_kj for the later columns k = j + t and rows i = k..j + w (none
        // past the last column, and none for a zero A_kj: gaps in `idx` leave many).
        for t in 1..w.min(m - j) {
            let akj = col[t];
            if akj == 0.0 {
                continue;
            }
            let target = &mut rest[(t - 1) * w..(t - 1) * w + (w - t)];
            for (a, lij) in target.iter_mut().zip(&column[t..]) {
                *a -= lij * akj;
            }
        }
    }
    true
}

/// The position in `new` (ascending) of its one entry that `old` (ascending) lacks, if `new`
/// is `old` with one entry added and nothing taken out.
fn insertion(old: &[usize], new: &[usize]) -> Option<usize> {
    if new.len() != old.len() + 1 {
        return None;
    }
    let k = (old.iter().zip(new))
        .position(|(a, b)| a != b)
        .unwrap_or(old.len());
    (old[k..] == new[k + 1..]).then_some(k)
}

/// The positions in `old` (ascending) of the entries that `new` (ascending) lacks, if `new`
/// is `old` with at most [`MAX_REMOVALS`] taken out and nothing added.
fn removals(old: &[usize], new: &[usize]) -> Option<([usize; MAX_REMOVALS], usize)> {
    let count = old.len().checked_sub(new.len())?;
    if count > MAX_REMOVALS || old.is_empty() {
        return None;
    }
    let mut removed = [0; MAX_REMOVALS];
    let (mut found, mut next) = (0, new.iter().peekable());
    for (k, i) in old.iter().enumerate() {
        if next.peek() == Some(&i) {
            next.next();
        } else {
            *removed.get_mut(found)? = k;
            found += 1;
        }
    }
    (found == count && next.peek().is_none()).then_some((removed, count))
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index arithmetic mirrors the matrix notation
mod tests {
    use super::*;

    /// A diagonally dominant band of half-bandwidth `bw`.
    fn dominant(n: usize, bw: usize) -> Band {
        let mut b = Band::zeros(n, bw);
        for i in 0..n {
            b.add(i, i, 4.0 + i as f64);
            for j in i + 1..(i + bw + 1).min(n) {
                b.add(i, j, 1.0 / (1 + i + j) as f64);
            }
        }
        b
    }

    #[test]
    fn upper_rows_mirrored_are_the_symmetric_adds_bit_for_bit() {
        let (n, bw) = (17, 5);
        let (mut by_entry, mut by_row) = (Band::zeros(n, bw), Band::zeros(n, bw));
        // Sums of outer products, as the assembly makes them: one bump per "viewer".
        for k in 0..40 {
            let lo = (k * 7) % (n - bw);
            let w: Vec<f64> = (0..=bw)
                .map(|t| (0.37 * (k + t) as f64).sin().abs())
                .collect();
            let mu = 0.1 + 0.01 * k as f64;
            for a in 0..w.len() {
                for b in a..w.len() {
                    by_entry.add(lo + a, lo + b, mu * w[a] * w[b]);
                }
                by_row.add_upper_row(lo + a, mu * w[a], &w[a..]);
            }
        }
        by_row.mirror_upper();
        let bits = |m: &Band| m.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&by_row), bits(&by_entry));
        assert_ne!(by_entry.get(3, 5), 0.0);
    }

    #[test]
    fn band_ldlt_solves_the_restricted_system() {
        // Widths up to 17 take the unrolled path, wider ones the general one.
        for bw in [1, 3, 8, 16, 20] {
            let n = 30;
            let b = dominant(n, bw);
            let idx: Vec<usize> = (0..n).filter(|i| i % 5 != 1 && i % 7 != 3).collect();
            let mut f = BandLdlt::default();
            assert!(f.refactor(&b, &idx, 0.0), "positive definite");
            let rhs: Vec<f64> = (0..idx.len()).map(|k| 1.0 - 0.3 * k as f64).collect();
            let mut x = rhs.clone();
            f.solve(&mut x);
            for (r, &i) in idx.iter().enumerate() {
                let bx: f64 = idx.iter().zip(&x).map(|(&j, xj)| b.get(i, j) * xj).sum();
                assert!(
                    (bx - rhs[r]).abs() < 1e-13,
                    "bw {bw} row {r}: {bx} vs {}",
                    rhs[r]
                );
            }
        }
    }

    #[test]
    fn unrolled_factor_is_the_general_one_bit_for_bit() {
        let b = dominant(30, 8);
        let idx: Vec<usize> = (0..30).filter(|i| i % 4 != 2).collect();
        let factor = |general: bool| {
            let mut f = BandLdlt {
                w: 9,
                ..Default::default()
            };
            f.gather(&b, &idx, 1e-3);
            let (l, inv_d, col) = (&mut f.l, &mut f.inv_d, &mut f.col);
            let ok = if general {
                factor_columns::<0>(l, inv_d, col, idx.len(), 9)
            } else {
                factor_columns::<9>(l, inv_d, col, idx.len(), 9)
            };
            assert!(ok);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            (bits(&f.l), bits(&f.inv_d))
        };
        assert_eq!(factor(true), factor(false));
    }

    /// A blur-like band (badly conditioned, as on a display) plus a diagonal.
    fn blur(n: usize, bw: usize) -> Band {
        let mut b = Band::zeros(n, bw);
        for i in 0..n {
            b.add(i, i, 0.05 + 0.01 * (i % 3) as f64);
            for j in i..(i + bw + 1).min(n) {
                b.add(i, j, (-((j - i) as f64).powi(2) / 8.0).exp());
            }
        }
        b
    }

    /// `f` (factoring B on `idx`) solves as a fresh factorization does, to 1e-10.
    fn assert_solves_like_a_refactor(f: &BandLdlt, b: &Band, idx: &[usize], case: &str) {
        let mut fresh = BandLdlt::default();
        assert!(fresh.refactor(b, idx, 1e-14));
        let rhs: Vec<f64> = (0..idx.len()).map(|k| (k as f64 * 0.7).sin()).collect();
        let (mut x, mut y) = (rhs.clone(), rhs);
        f.solve(&mut x);
        fresh.solve(&mut y);
        let scale = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for (a, e) in x.iter().zip(&y) {
            assert!((a - e).abs() <= 1e-10 * scale, "{case}: {a} vs {e}");
        }
    }

    #[test]
    fn updates_match_a_refactor() {
        let (n, bw) = (30, 6);
        let b = blur(n, bw);
        let full: Vec<usize> = (0..n).filter(|i| i % 7 != 3).collect();
        let cases: [&[usize]; 5] = [&[], &[0], &[12], &[full.len() - 1], &[4, 5]];
        for gone in cases {
            let mut f = BandLdlt::default();
            assert!(f.refactor(&b, &full, 1e-14));
            let idx: Vec<usize> = (full.iter().enumerate())
                .filter(|(k, _)| !gone.contains(k))
                .map(|(_, &i)| i)
                .collect();
            assert!(f.update(&b, &idx, 1e-14));
            assert_solves_like_a_refactor(&f, &b, &idx, &format!("removed {gone:?}"));
        }
    }

    #[test]
    fn insertions_match_a_refactor() {
        let b = blur(30, 6);
        let full: Vec<usize> = (0..30).filter(|i| i % 7 != 3).collect();
        // The first, inside, next to a gap, the last.
        for k in [0, 1, 9, 14, full.len() - 1] {
            let mut old = full.clone();
            old.remove(k);
            let mut f = BandLdlt::default();
            assert!(f.refactor(&b, &old, 1e-14));
            assert!(
                f.insert(&b, k, full[k], 1e-14),
                "position {k}: downdate refused"
            );
            f.idx = full.clone();
            assert_solves_like_a_refactor(&f, &b, &full, &format!("inserted at {k}"));
            // And update takes that path.
            let mut g = BandLdlt::default();
            assert!(g.refactor(&b, &old, 1e-14));
            assert!(g.update(&b, &full, 1e-14));
            assert_solves_like_a_refactor(&g, &b, &full, &format!("updated at {k}"));
        }
    }

    #[test]
    fn insertion_finds_the_one_new_entry() {
        assert_eq!(insertion(&[1, 3, 5], &[1, 2, 3, 5]), Some(1));
        assert_eq!(insertion(&[1, 3, 5], &[0, 1, 3, 5]), Some(0));
        assert_eq!(insertion(&[1, 3, 5], &[1, 3, 5, 9]), Some(3));
        assert_eq!(insertion(&[], &[4]), Some(0));
        assert_eq!(insertion(&[1, 3, 5], &[1, 2, 4, 5]), None, "3 is gone");
        assert_eq!(insertion(&[1, 3, 5], &[1, 2, 3, 4, 5]), None, "two added");
    }

    #[test]
    fn removals_only_for_subsets() {
        assert_eq!(removals(&[1, 2, 3, 5], &[1, 3, 5]), Some(([1, 0], 1)));
        assert_eq!(removals(&[1, 2, 3, 5], &[2, 3]), Some(([0, 3], 2)));
        assert_eq!(removals(&[1, 2, 3], &[1, 2, 3]), Some(([0, 0], 0)));
        assert_eq!(removals(&[1, 2, 3], &[1, 4]), None, "4 is new");
        assert_eq!(removals(&[1, 2, 3, 4], &[4]), None, "three removed");
        assert_eq!(removals(&[], &[]), None, "nothing factored");
    }

    /// The constant-width rows give [`dot`]'s bits of each row, at every half-bandwidth (the
    /// constant ones and beyond) and span (zero rows at either end, or none).
    #[test]
    fn products_are_each_rows_dot_product_bit_for_bit() {
        let value = |i: usize, j: usize| ((i * 31 + j * 17) % 23) as f64 / 7.0 - 1.3;
        for b in 0..15 {
            for (n, zeros) in [(41, (0, 0)), (41, (5, 3)), (9, (1, 0)), (3, (0, 1))] {
                let mut m = Band::zeros(n, b);
                for i in zeros.0..n - zeros.1 {
                    for j in i..(i + b + 1).min(n - zeros.1) {
                        m.add(i, j, value(i, j) + if i == j { 9.0 } else { 0.0 });
                    }
                }
                m.trim();
                let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
                let mut y = vec![f64::NAN; n];
                m.mul(&x, &mut y);
                for (i, yi) in y.iter().enumerate() {
                    let expect = if m.span().contains(&i) {
                        m.row_dot(i, &x)
                    } else {
                        0.0
                    };
                    assert_eq!(yi.to_bits(), expect.to_bits(), "b {b} n {n} row {i}");
                }
            }
        }
    }

    #[test]
    fn band_matches_dense() {
        let n = 7;
        let mut b = Band::zeros(n, 2);
        let mut dense = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in i..(i + 3).min(n) {
                let v = (i * 10 + j) as f64 * 0.1;
                b.add(i, j, v);
                dense[i][j] += v;
                if i != j {
                    dense[j][i] += v;
                }
            }
        }
        let x: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let mut y = vec![0.0; n];
        b.mul(&x, &mut y);
        for i in 0..n {
            let expect: f64 = (0..n).map(|j| dense[i][j] * x[j]).sum();
            assert!((y[i] - expect).abs() < 1e-12);
            for j in 0..n {
                assert_eq!(b.get(i, j), dense[i][j]);
            }
        }
    }
}
