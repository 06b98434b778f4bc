//! Image metrics per channel: MSE and PSNR (peak 1), computed in f64.

use crate::render::film::Film;
use glam::{DVec3, Vec3};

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

/// Rows of the SSIM window, and slots in [`RowMetrics`]'s ring of filtered rows.
const WINDOW: usize = 11;

/// MSE and SSIM per channel of several images against one reference, fed a row at a time from
/// the top. The separable 11×11 window is applied down the columns first, so only the last 11
/// rows of input (f32, as given) are held, then along the row; no whole image is held, and
/// every sum runs in image order, so the numbers do not depend on how rows arrive in batches.
pub struct RowMetrics {
    w: usize,
    h: usize,
    variant: SsimVariant,
    taps: [f64; 11],
    /// The reference's last rows, per ring slot.
    reference: Vec<Vec3>,
    /// Each image's last rows, per ring slot and image.
    images: Vec<Vec3>,
    count: usize,
    rows_in: usize,
    rows_out: usize,
    ssim_sum: Vec<[f64; 3]>,
    squared_error: Vec<DVec3>,
    /// The vertical pass of one output row, per column: the reference's [y, y²] and one
    /// image's [x, x², xy], per channel.
    down_reference: Vec<[[f64; 2]; 3]>,
    down: Vec<[[f64; 3]; 3]>,
}

impl RowMetrics {
    /// Metrics of `count` images of `resolution` (at least 11×11 for [`SsimVariant::Wang`]).
    pub fn new(resolution: glam::UVec2, count: usize, variant: SsimVariant) -> Self {
        let (w, h) = (resolution.x as usize, resolution.y as usize);
        RowMetrics {
            w,
            h,
            variant,
            taps: gaussian_taps(),
            reference: vec![Vec3::ZERO; WINDOW * w],
            images: vec![Vec3::ZERO; WINDOW * count * w],
            count,
            rows_in: 0,
            rows_out: 0,
            ssim_sum: vec![[0.0; 3]; count],
            squared_error: vec![DVec3::ZERO; count],
            down_reference: vec![[[0.0; 2]; 3]; w],
            down: vec![[[0.0; 3]; 3]; w],
        }
    }

    /// Adds the next row: the reference's pixels and each image's (`image(i)`, `w` pixels).
    pub fn push_row<'a>(&mut self, reference: &[Vec3], image: impl Fn(usize) -> &'a [Vec3]) {
        assert!(self.rows_in < self.h, "more rows than the image has");
        let (w, slot) = (self.w, self.rows_in % WINDOW);
        self.reference[slot * w..(slot + 1) * w].copy_from_slice(reference);
        for i in 0..self.count {
            let px = image(i);
            for (a, b) in px.iter().zip(reference) {
                let d = a.as_dvec3() - b.as_dvec3();
                self.squared_error[i] += d * d;
            }
            let start = (slot * self.count + i) * w;
            self.images[start..start + w].copy_from_slice(px);
        }
        self.rows_in += 1;
        // Output row o needs input rows o-5..=o+5 (reflected at the borders).
        let ready = if self.rows_in == self.h {
            self.h
        } else {
            self.rows_in.saturating_sub(5)
        };
        while self.rows_out < ready {
            self.emit(self.rows_out);
            self.rows_out += 1;
        }
    }

    /// SSIM map of output row `row`, added to the sums if the variant counts that row.
    fn emit(&mut self, row: usize) {
        let (w, h) = (self.w, self.h);
        let counted = match self.variant {
            SsimVariant::Wang => row >= 5 && row + 5 < h,
            SsimVariant::OpenCv => true,
        };
        if !counted {
            return;
        }
        let slots: [usize; 11] =
            std::array::from_fn(|k| reflect101(row as isize + k as isize - 5, h) % WINDOW);
        let taps = self.taps;
        // Down the columns: the reference's statistics once, then each image's.
        for (c, o) in self.down_reference.iter_mut().enumerate() {
            *o = [[0.0; 2]; 3];
            for (&t, &slot) in taps.iter().zip(&slots) {
                let p = self.reference[slot * w + c];
                for (ch, q) in o.iter_mut().enumerate() {
                    let y = p[ch] as f64;
                    q[0] += t * y;
                    q[1] += t * (y * y);
                }
            }
        }
        for i in 0..self.count {
            for (c, o) in self.down.iter_mut().enumerate() {
                *o = [[0.0; 3]; 3];
                for (&t, &slot) in taps.iter().zip(&slots) {
                    let (p, r) = (
                        self.images[(slot * self.count + i) * w + c],
                        self.reference[slot * w + c],
                    );
                    for (ch, q) in o.iter_mut().enumerate() {
                        let (x, y) = (p[ch] as f64, r[ch] as f64);
                        let tx = t * x;
                        q[0] += tx;
                        q[1] += tx * x;
                        q[2] += tx * y;
                    }
                }
            }
            let sums = self.row_ssim();
            for (s, v) in self.ssim_sum[i].iter_mut().zip(sums) {
                *s += v;
            }
        }
    }

    /// Along the row: the window's statistics from the vertical pass, and the SSIM map summed
    /// over the columns the variant counts, per channel.
    fn row_ssim(&self) -> [f64; 3] {
        let (c1, c2) = self.constants();
        let w = self.w;
        let mut sums = [0.0; 3];
        for c in self.columns() {
            let mut stats = [[0.0f64; 5]; 3];
            for (k, &t) in self.taps.iter().enumerate() {
                let j = if c >= 5 && c + 5 < w {
                    c + k - 5
                } else {
                    reflect101(c as isize + k as isize - 5, w)
                };
                let (r, a) = (&self.down_reference[j], &self.down[j]);
                for ch in 0..3 {
                    let s = &mut stats[ch];
                    s[0] += t * a[ch][0];
                    s[1] += t * a[ch][1];
                    s[2] += t * a[ch][2];
                    s[3] += t * r[ch][0];
                    s[4] += t * r[ch][1];
                }
            }
            for (sum, [ux, xx, xy, uy, yy]) in sums.iter_mut().zip(stats) {
                let (vx, vy, vxy) = (xx - ux * ux, yy - uy * uy, xy - ux * uy);
                *sum += ((2.0 * ux * uy + c1) * (2.0 * vxy + c2))
                    / ((ux * ux + uy * uy + c1) * (vx + vy + c2));
            }
        }
        sums
    }

    fn constants(&self) -> (f64, f64) {
        match self.variant {
            SsimVariant::Wang => (0.01f64.powi(2), 0.03f64.powi(2)),
            SsimVariant::OpenCv => (6.5025, 58.5225),
        }
    }

    /// The columns the variant averages over.
    fn columns(&self) -> std::ops::Range<usize> {
        match self.variant {
            SsimVariant::Wang => 5..self.w.saturating_sub(5),
            SsimVariant::OpenCv => 0..self.w,
        }
    }

    /// MSE and SSIM per channel of each image, once every row has been pushed.
    pub fn finish(self) -> Vec<(DVec3, DVec3)> {
        assert_eq!(self.rows_in, self.h, "rows missing");
        let rows = match self.variant {
            SsimVariant::Wang => self.h.saturating_sub(10),
            SsimVariant::OpenCv => self.h,
        };
        let counted = (rows * self.columns().len()) as f64;
        let pixels = (self.w * self.h) as f64;
        self.squared_error
            .iter()
            .zip(&self.ssim_sum)
            .map(|(se, s)| (*se / pixels, DVec3::from(*s) / counted))
            .collect()
    }
}

/// MSE and SSIM per channel of `a` against `b` (same size; at least 11×11 for
/// [`SsimVariant::Wang`]).
pub fn mse_and_ssim(a: &Film, b: &Film, variant: SsimVariant) -> (DVec3, DVec3) {
    assert_eq!(a.resolution, b.resolution, "films of different sizes");
    let w = a.resolution.x as usize;
    let mut m = RowMetrics::new(a.resolution, 1, variant);
    for (ra, rb) in a.pixels.chunks(w).zip(b.pixels.chunks(w)) {
        m.push_row(rb, |_| ra);
    }
    m.finish()[0]
}

/// SSIM per channel of `a` against `b` (same size; at least 11×11 for [`SsimVariant::Wang`]).
pub fn ssim(a: &Film, b: &Film, variant: SsimVariant) -> DVec3 {
    mse_and_ssim(a, b, variant).1
}
