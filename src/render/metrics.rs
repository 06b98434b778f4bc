//! Image metrics per channel: MSE and PSNR (peak 1), computed in f64.

use crate::render::film::Film;
use glam::DVec3;

/// Mean squared error per channel between two films of the same size.
pub fn mse(a: &Film, b: &Film) -> DVec3 {
    assert_eq!(a.resolution, b.resolution, "films of different sizes");
    let sum: DVec3 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| {
            let d = x.as_dvec3() - y.as_dvec3();
            d * d
        })
        .sum();
    sum / a.pixels.len() as f64
}

/// Highest PSNR reported: identical images (MSE 0) get this instead of infinity, which JSON
/// cannot hold.
pub const PSNR_MAX: f64 = 200.0;

/// PSNR per channel for a peak of 1: 10·log10(1 / MSE), at most [`PSNR_MAX`].
pub fn psnr(mse: DVec3) -> DVec3 {
    let one = |m: f64| (-10.0 * m.log10()).min(PSNR_MAX);
    DVec3::new(one(mse.x), one(mse.y), one(mse.z))
}

/// Which SSIM.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SsimVariant {
    /// Wang et al. 2004: 11×11 Gaussian window (σ = 1.5), K1 = 0.01, K2 = 0.03, data range 1,
    /// population statistics, mean over the pixels whose window lies inside the image (the
    /// numbers of scikit-image's `structural_similarity(gaussian_weights=True, sigma=1.5,
    /// use_sample_covariance=False, data_range=1)`).
    Wang,
    /// The OpenCV tutorial's SSIM the authors used: the same window, the 0-255 constants
    /// C1 = 6.5025, C2 = 58.5225 applied to [0, 1] data, reflect-101 borders, mean over every
    /// pixel. For comparison with their numbers only.
    OpenCv,
}

/// The 11 normalized taps of a Gaussian of σ = 1.5.
fn gaussian_taps() -> [f64; 11] {
    let mut t = [0.0; 11];
    for (i, v) in t.iter_mut().enumerate() {
        let x = i as f64 - 5.0;
        *v = (-0.5 * x * x / (1.5 * 1.5)).exp();
    }
    let s: f64 = t.iter().sum();
    t.map(|v| v / s)
}

/// Reflect-101 index (…c b | a b c … | b a…).
fn reflect101(i: isize, n: usize) -> usize {
    let n = n as isize;
    if n == 1 {
        return 0;
    }
    let mut i = i;
    while i < 0 || i >= n {
        i = if i < 0 { -i } else { 2 * n - 2 - i };
    }
    i as usize
}

/// SSIM of one channel: the five local statistics (means, second moments) blurred in one
/// fused separable pass, then the SSIM map averaged over `rows` × `cols`.
fn ssim_channel(x: &[f64], y: &[f64], w: usize, h: usize, variant: SsimVariant) -> f64 {
    use rayon::prelude::*;
    let taps = gaussian_taps();
    let (c1, c2) = match variant {
        SsimVariant::Wang => (0.01f64.powi(2), 0.03f64.powi(2)),
        SsimVariant::OpenCv => (6.5025, 58.5225),
    };
    // Horizontal pass: [x, y, x², y², xy] blurred along rows, reflect-101 at the ends.
    let mut horiz = vec![[0.0f64; 5]; w * h];
    horiz.par_chunks_mut(w).enumerate().for_each(|(r, row)| {
        let (xs, ys) = (&x[r * w..(r + 1) * w], &y[r * w..(r + 1) * w]);
        for (c, out) in row.iter_mut().enumerate() {
            let mut acc = [0.0; 5];
            for (k, t) in taps.iter().enumerate() {
                let j = if c >= 5 && c + 5 < w {
                    c + k - 5
                } else {
                    reflect101(c as isize + k as isize - 5, w)
                };
                let (a, b) = (xs[j], ys[j]);
                acc[0] += t * a;
                acc[1] += t * b;
                acc[2] += t * a * a;
                acc[3] += t * b * b;
                acc[4] += t * a * b;
            }
            *out = acc;
        }
    });
    let (rows, cols) = match variant {
        SsimVariant::Wang => (5..h.saturating_sub(5), 5..w.saturating_sub(5)),
        SsimVariant::OpenCv => (0..h, 0..w),
    };
    let count = rows.len() * cols.len();
    // Vertical pass and the SSIM map, summed per row.
    let sum: f64 = rows
        .into_par_iter()
        .map(|r| {
            let mut acc = vec![[0.0f64; 5]; w];
            for (k, t) in taps.iter().enumerate() {
                let rr = reflect101(r as isize + k as isize - 5, h);
                for (a, v) in acc.iter_mut().zip(&horiz[rr * w..(rr + 1) * w]) {
                    for q in 0..5 {
                        a[q] += t * v[q];
                    }
                }
            }
            cols.clone()
                .map(|c| {
                    let [ux, uy, xx, yy, xy] = acc[c];
                    let (vx, vy, vxy) = (xx - ux * ux, yy - uy * uy, xy - ux * uy);
                    ((2.0 * ux * uy + c1) * (2.0 * vxy + c2))
                        / ((ux * ux + uy * uy + c1) * (vx + vy + c2))
                })
                .sum::<f64>()
        })
        .collect::<Vec<f64>>()
        .into_iter()
        .sum();
    sum / count as f64
}

/// SSIM per channel of `a` against `b` (same size; at least 11×11 for [`SsimVariant::Wang`]).
pub fn ssim(a: &Film, b: &Film, variant: SsimVariant) -> DVec3 {
    assert_eq!(a.resolution, b.resolution, "films of different sizes");
    let (w, h) = (a.resolution.x as usize, a.resolution.y as usize);
    let mut out = [0.0; 3];
    for (ch, o) in out.iter_mut().enumerate() {
        let x: Vec<f64> = a.pixels.iter().map(|p| p[ch] as f64).collect();
        let y: Vec<f64> = b.pixels.iter().map(|p| p[ch] as f64).collect();
        *o = ssim_channel(&x, &y, w, h, variant);
    }
    DVec3::from(out)
}
