//! Piecewise-constant distributions in one and two dimensions, sampled by inverting their
//! CDFs (the scheme of pbrt-v3's Distribution1D and Distribution2D): what importance-samples
//! an environment map.

use glam::Vec2;

/// A piecewise-constant density on [0, 1) with `n` equal pieces proportional to `func`.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution1D {
    func: Vec<f32>,
    /// cdf[i] = ∫₀^{i/n}, cdf[n] = 1.
    cdf: Vec<f32>,
    /// ∫₀¹ func.
    integral: f32,
}

impl Distribution1D {
    /// The distribution of `func` (values >= 0; all zero gives the uniform one).
    pub fn new(func: &[f32]) -> Self {
        let n = func.len();
        let mut cdf = vec![0.0f32; n + 1];
        for i in 0..n {
            cdf[i + 1] = cdf[i] + func[i].max(0.0) / n as f32;
        }
        let integral = cdf[n];
        for (i, c) in cdf.iter_mut().enumerate().skip(1) {
            *c = if integral > 0.0 {
                *c / integral
            } else {
                i as f32 / n as f32
            };
        }
        Distribution1D {
            func: func.iter().map(|f| f.max(0.0)).collect(),
            cdf,
            integral,
        }
    }

    /// ∫₀¹ of the function.
    pub fn integral(&self) -> f32 {
        self.integral
    }

    /// The x in [0, 1) whose CDF is `u`, its density, and its piece.
    pub fn sample(&self, u: f32) -> (f32, f32, usize) {
        let n = self.func.len();
        // The last piece whose CDF start is <= u.
        let i = self.cdf[..n].partition_point(|&c| c <= u).saturating_sub(1);
        let width = self.cdf[i + 1] - self.cdf[i];
        let du = if width > 0.0 {
            (u - self.cdf[i]) / width
        } else {
            0.0
        };
        let x = ((i as f32 + du) / n as f32).min(1.0 - f32::EPSILON / 2.0);
        (x, self.pdf_at(i), i)
    }

    /// The density of piece `i`.
    fn pdf_at(&self, i: usize) -> f32 {
        if self.integral > 0.0 {
            self.func[i] / self.integral
        } else {
            1.0
        }
    }

    /// The density at x in [0, 1).
    pub fn pdf(&self, x: f32) -> f32 {
        let n = self.func.len();
        self.pdf_at(((x * n as f32) as usize).min(n - 1))
    }
}

/// A piecewise-constant density on [0, 1)² over a grid: a marginal distribution of rows (v)
/// and one conditional distribution per row (u).
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution of `func`, `width` values per row, rows from v = 0.
    pub fn new(func: &[f32], width: usize) -> Self {
        let rows: Vec<Distribution1D> = func.chunks_exact(width).map(Distribution1D::new).collect();
        let marginal = Distribution1D::new(&rows.iter().map(|r| r.integral()).collect::<Vec<_>>());
        Distribution2D { rows, marginal }
    }

    /// A point (u, v) from `u` in [0, 1)², and its density.
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (v, pdf_v, row) = self.marginal.sample(u.y);
        let (x, pdf_u, _) = self.rows[row].sample(u.x);
        (Vec2::new(x, v), pdf_u * pdf_v)
    }

    /// The density at (u, v).
    pub fn pdf(&self, p: Vec2) -> f32 {
        let n = self.rows.len();
        let row = ((p.y * n as f32) as usize).min(n - 1);
        self.marginal.pdf(p.y) * self.rows[row].pdf(p.x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_invert_the_cdf_and_densities_match() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]);
        assert!((d.integral() - 4.0 / 3.0).abs() < 1e-6);
        // The first quarter of u maps onto the first piece, the rest onto the third.
        let (x, pdf, i) = d.sample(0.125);
        assert!((x - 1.0 / 6.0).abs() < 1e-6 && i == 0 && (pdf - 0.75).abs() < 1e-6);
        let (x, pdf, i) = d.sample(0.625);
        assert!((x - 2.5 / 3.0).abs() < 1e-6 && i == 2 && (pdf - 2.25).abs() < 1e-6);
        assert_eq!(d.pdf(0.5), 0.0);
        let flat = Distribution1D::new(&[0.0, 0.0]);
        assert_eq!(flat.sample(0.7).0, 0.7);
    }

    #[test]
    fn a_2d_density_integrates_to_one_and_sampling_reports_it() {
        let f = [1.0, 2.0, 0.0, 4.0, 0.5, 0.5];
        let d = Distribution2D::new(&f, 3);
        let mut sum = 0.0;
        for j in 0..2 {
            for i in 0..3 {
                sum += d.pdf(Vec2::new((i as f32 + 0.5) / 3.0, (j as f32 + 0.5) / 2.0)) / 6.0;
            }
        }
        assert!((sum - 1.0).abs() < 1e-6, "{sum}");
        for u in [
            Vec2::new(0.1, 0.2),
            Vec2::new(0.9, 0.7),
            Vec2::new(0.5, 0.99),
        ] {
            let (p, pdf) = d.sample(u);
            assert!(
                (pdf - d.pdf(p)).abs() < 1e-5 * pdf,
                "{u}: {pdf} {}",
                d.pdf(p)
            );
            assert!(pdf > 0.0);
        }
    }
}
