//! Image metrics per channel: MSE and PSNR (peak 1), computed in f64.

use crate::film::Film;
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

/// Separable 11-tap Gaussian of a w×h map, reflect-101 borders. Interior pixels take the
/// slice path (no index mapping), which the compiler vectorizes.
fn blur(src: &[f64], w: usize, h: usize, taps: &[f64; 11]) -> Vec<f64> {
    use rayon::prelude::*;
    let mut tmp = vec![0.0; w * h];
    tmp.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let s = &src[y * w..(y + 1) * w];
        for (x, out) in row.iter_mut().enumerate() {
            *out = if x >= 5 && x + 5 < w {
                s[x - 5..x + 6].iter().zip(taps).map(|(v, t)| v * t).sum()
            } else {
                (0..11)
                    .map(|k| taps[k] * s[reflect101(x as isize + k as isize - 5, w)])
                    .sum()
            };
        }
    });
    let mut out = vec![0.0; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (k, t) in taps.iter().enumerate() {
            let yy = reflect101(y as isize + k as isize - 5, h);
            for (o, v) in row.iter_mut().zip(&tmp[yy * w..(yy + 1) * w]) {
                *o += t * v;
            }
        }
    });
    out
}

/// SSIM per channel of `a` against `b` (same size; at least 11×11 for [`SsimVariant::Wang`]).
pub fn ssim(a: &Film, b: &Film, variant: SsimVariant) -> DVec3 {
    assert_eq!(a.resolution, b.resolution, "films of different sizes");
    let (w, h) = (a.resolution.x as usize, a.resolution.y as usize);
    let taps = gaussian_taps();
    let (c1, c2) = match variant {
        SsimVariant::Wang => (0.01f64.powi(2), 0.03f64.powi(2)),
        SsimVariant::OpenCv => (6.5025, 58.5225),
    };
    let mut out = [0.0; 3];
    for (ch, o) in out.iter_mut().enumerate() {
        let x: Vec<f64> = a.pixels.iter().map(|p| p[ch] as f64).collect();
        let y: Vec<f64> = b.pixels.iter().map(|p| p[ch] as f64).collect();
        let prod = |f: &dyn Fn(usize) -> f64| (0..w * h).map(f).collect::<Vec<f64>>();
        let mx = blur(&x, w, h, &taps);
        let my = blur(&y, w, h, &taps);
        let mxx = blur(&prod(&|i| x[i] * x[i]), w, h, &taps);
        let myy = blur(&prod(&|i| y[i] * y[i]), w, h, &taps);
        let mxy = blur(&prod(&|i| x[i] * y[i]), w, h, &taps);
        let s = |i: usize| {
            let (ux, uy) = (mx[i], my[i]);
            let vx = mxx[i] - ux * ux;
            let vy = myy[i] - uy * uy;
            let vxy = mxy[i] - ux * uy;
            ((2.0 * ux * uy + c1) * (2.0 * vxy + c2)) / ((ux * ux + uy * uy + c1) * (vx + vy + c2))
        };
        *o = match variant {
            SsimVariant::Wang => {
                let (x0, x1, y0, y1) = (5, w.saturating_sub(5), 5, h.saturating_sub(5));
                let mut sum = 0.0;
                let mut n = 0usize;
                for yy in y0..y1 {
                    for xx in x0..x1 {
                        sum += s(yy * w + xx);
                        n += 1;
                    }
                }
                sum / n as f64
            }
            SsimVariant::OpenCv => (0..w * h).map(s).sum::<f64>() / (w * h) as f64,
        };
    }
    DVec3::from(out)
}
