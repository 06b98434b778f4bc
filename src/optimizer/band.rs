//! A symmetric band matrix: entries (i, j) with |i − j| <= b, each row stored whole (2b + 1
//! slots, both triangles) so that a row times a vector is one contiguous dot product.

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
            data: vec![0.0; n * (2 * b + 1)],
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

    /// Diagonal entry i.
    #[inline]
    pub fn diag(&self, i: usize) -> f64 {
        self.data[self.at(i, i)]
    }

    /// Row i times x.
    #[inline]
    pub fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let lo = i.saturating_sub(self.b);
        let hi = (i + self.b + 1).min(self.n);
        let row = &self.data[self.at(i, lo)..self.at(i, lo) + (hi - lo)];
        row.iter().zip(&x[lo..hi]).map(|(a, b)| a * b).sum()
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
