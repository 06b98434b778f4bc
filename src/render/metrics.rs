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

crate::names!(SsimVariant {
    Wang => "wang",
    OpenCv => "opencv",
});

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

/// The 11×11 Gaussian blur of a `w`×`h` plane, separable, reflect-101 at the borders (rows
/// in parallel).
fn blur(src: &[f64], w: usize, h: usize, taps: &[f64; 11]) -> Vec<f64> {
    use rayon::prelude::*;
    let mut across = vec![0.0; w * h];
    across
        .par_chunks_mut(w)
        .zip(src.par_chunks(w))
        .for_each(|(out, row)| {
            for (c, o) in out.iter_mut().enumerate() {
                *o = if c >= 5 && c + 5 < w {
                    row[c - 5..c + 6].iter().zip(taps).map(|(a, t)| t * a).sum()
                } else {
                    (0..11)
                        .map(|k| taps[k] * row[reflect101(c as isize + k as isize - 5, w)])
                        .sum()
                };
            }
        });
    let mut out = vec![0.0; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(r, o)| {
        for (k, t) in taps.iter().enumerate() {
            let rr = reflect101(r as isize + k as isize - 5, h);
            for (o, v) in o.iter_mut().zip(&across[rr * w..(rr + 1) * w]) {
                *o += t * v;
            }
        }
    });
    out
}

/// One channel of a reference image, with the blurred statistics SSIM needs of it alone.
struct ReferenceChannel {
    y: Vec<f64>,
    /// Local mean and local second moment.
    mean: Vec<f64>,
    square: Vec<f64>,
}

/// A reference image prepared for SSIM against any number of images: its own local
/// statistics (two of the five blurs) are computed once, not once per comparison.
pub struct SsimReference {
    w: usize,
    h: usize,
    variant: SsimVariant,
    channels: [ReferenceChannel; 3],
}

impl SsimReference {
    /// Prepares `b` as the reference of [`SsimReference::ssim`].
    pub fn new(b: &Film, variant: SsimVariant) -> Self {
        let (w, h) = (b.resolution.x as usize, b.resolution.y as usize);
        let taps = gaussian_taps();
        let channels = std::array::from_fn(|ch| {
            let y: Vec<f64> = b.pixels.iter().map(|p| p[ch] as f64).collect();
            let y2: Vec<f64> = y.iter().map(|v| v * v).collect();
            ReferenceChannel {
                mean: blur(&y, w, h, &taps),
                square: blur(&y2, w, h, &taps),
                y,
            }
        });
        SsimReference {
            w,
            h,
            variant,
            channels,
        }
    }

    /// SSIM per channel of `a` (the reference's size; at least 11×11 for
    /// [`SsimVariant::Wang`]) against the reference.
    pub fn ssim(&self, a: &Film) -> DVec3 {
        assert_eq!(
            (a.resolution.x as usize, a.resolution.y as usize),
            (self.w, self.h),
            "films of different sizes"
        );
        DVec3::from(std::array::from_fn::<f64, 3, _>(|ch| self.channel(a, ch)))
    }

    /// The SSIM map of one channel, averaged over the pixels the variant counts: the three
    /// statistics that involve `a` (mean, second moment, cross moment) blurred in one fused
    /// separable pass, the reference's two taken as prepared.
    fn channel(&self, a: &Film, ch: usize) -> f64 {
        // Horizontal pass: [x, x², xy] along rows, into a plane kept on this thread from
        // call to call (a fresh one per call cost its page faults every time).
        thread_local! {
            static ACROSS: std::cell::RefCell<Vec<[f64; 3]>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        ACROSS.with(|cell| match cell.try_borrow_mut() {
            Ok(mut across) => self.map_sum(a, ch, &mut across),
            Err(_) => self.map_sum(a, ch, &mut Vec::new()),
        })
    }

    /// [`SsimReference::channel`] with `across` as the horizontal pass's plane.
    fn map_sum(&self, a: &Film, ch: usize, across: &mut Vec<[f64; 3]>) -> f64 {
        use rayon::prelude::*;
        let (w, h) = (self.w, self.h);
        let r = &self.channels[ch];
        let taps = gaussian_taps();
        let (c1, c2) = match self.variant {
            SsimVariant::Wang => (0.01f64.powi(2), 0.03f64.powi(2)),
            SsimVariant::OpenCv => (6.5025, 58.5225),
        };
        across.resize(w * h, [0.0; 3]);
        let across = &mut across[..];
        across.par_chunks_mut(w).enumerate().for_each(|(row, out)| {
            let px = &a.pixels[row * w..(row + 1) * w];
            let ys = &r.y[row * w..(row + 1) * w];
            for (c, o) in out.iter_mut().enumerate() {
                let mut acc = [0.0; 3];
                for (k, t) in taps.iter().enumerate() {
                    let j = if c >= 5 && c + 5 < w {
                        c + k - 5
                    } else {
                        reflect101(c as isize + k as isize - 5, w)
                    };
                    let (x, y) = (px[j][ch] as f64, ys[j]);
                    let tx = t * x;
                    acc[0] += tx;
                    acc[1] += tx * x;
                    acc[2] += tx * y;
                }
                *o = acc;
            }
        });
        let (rows, cols) = match self.variant {
            SsimVariant::Wang => (5..h.saturating_sub(5), 5..w.saturating_sub(5)),
            SsimVariant::OpenCv => (0..h, 0..w),
        };
        let count = rows.len() * cols.len();
        // Vertical pass and the SSIM map, summed per row.
        let sum: f64 = rows
            .into_par_iter()
            .map(|row| {
                let mut acc = vec![[0.0f64; 3]; w];
                for (k, t) in taps.iter().enumerate() {
                    let rr = reflect101(row as isize + k as isize - 5, h);
                    for (a, v) in acc.iter_mut().zip(&across[rr * w..(rr + 1) * w]) {
                        a[0] += t * v[0];
                        a[1] += t * v[1];
                        a[2] += t * v[2];
                    }
                }
                cols.clone()
                    .map(|c| {
                        let [ux, xx, xy] = acc[c];
                        let i = row * w + c;
                        let (uy, yy) = (r.mean[i], r.square[i]);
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
}

/// SSIM per channel of `a` against `b` (same size; at least 11×11 for [`SsimVariant::Wang`]).
/// Against one reference many times, [`SsimReference`] blurs the reference once.
pub fn ssim(a: &Film, b: &Film, variant: SsimVariant) -> DVec3 {
    assert_eq!(a.resolution, b.resolution, "films of different sizes");
    SsimReference::new(b, variant).ssim(a)
}
