//! A symmetric matrix stored as its upper band: entries (i, j) with 0 <= j - i <= b.

/// Symmetric band matrix of size n and half-bandwidth b.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    n: usize,
    b: usize,
    data: Vec<f64>,
}

impl Band {
    /// A zero matrix.
    pub fn zeros(n: usize, b: usize) -> Self {
        let b = b.min(n.saturating_sub(1));
        Band {
            n,
            b,
            data: vec![0.0; n * (b + 1)],
        }
    }

    /// Size.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Half-bandwidth.
    pub fn bandwidth(&self) -> usize {
        self.b
    }

    /// Entry (i, j); zero outside the band.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        if j - i > self.b {
            0.0
        } else {
            self.data[i * (self.b + 1) + (j - i)]
        }
    }

    /// Adds `v` to (i, j) and (j, i); |i - j| must be within the band.
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        debug_assert!(j - i <= self.b);
        self.data[i * (self.b + 1) + (j - i)] += v;
    }

    /// Diagonal entry i.
    #[inline]
    pub fn diag(&self, i: usize) -> f64 {
        self.data[i * (self.b + 1)]
    }

    /// Row i times x.
    #[inline]
    pub fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let lo = i.saturating_sub(self.b);
        let hi = (i + self.b).min(self.n - 1);
        let mut s = 0.0;
        for (j, xj) in x.iter().enumerate().take(i).skip(lo) {
            s += self.data[j * (self.b + 1) + (i - j)] * xj;
        }
        let row = &self.data[i * (self.b + 1)..];
        for j in i..=hi {
            s += row[j - i] * x[j];
        }
        s
    }

    /// out = B·x.
    pub fn mul(&self, x: &[f64], out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.row_dot(i, x);
        }
    }

    /// xᵀ·B·x.
    pub fn quad(&self, x: &[f64]) -> f64 {
        (0..self.n).map(|i| x[i] * self.row_dot(i, x)).sum()
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index arithmetic mirrors the matrix notation
mod tests {
    use super::*;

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
