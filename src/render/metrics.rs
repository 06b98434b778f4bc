//! Image metrics per channel: MSE and PSNR (peak 1), computed in f64.

use crate::core::cpu::has_avx2_fma;
use crate::core::lanes::split_channels;
use crate::render::film::Film;
use glam::{DVec3, UVec2, Vec3};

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

/// Rows of the SSIM window, and slots in [`RowMetrics`]'s ring of input rows.
const WINDOW: usize = 11;

/// The window along a row: `out[c] = Σ_k taps[k]·src[c + k − 5]` for the columns `cols`
/// (reflect-101 at the borders), each summed tap by tap in order by fused multiply-adds. The
/// interior runs in blocks of columns whose sums stay in registers across the taps, which
/// vectorizes.
#[inline(always)]
fn along(taps: &[f64; 11], src: &[f64], out: &mut [f64], cols: std::ops::Range<usize>) {
    let w = src.len();
    let interior = cols.start.max(5)..cols.end.min(w.saturating_sub(5));
    let (left, right) = if interior.is_empty() {
        (cols.clone(), 0..0)
    } else {
        (cols.start..interior.start, interior.end..cols.end)
    };
    for c in left.chain(right) {
        out[c] = (0..11)
            .map(|k| (k, reflect101(c as isize + k as isize - 5, w)))
            .fold(0.0, |a, (k, j)| taps[k].mul_add(src[j], a));
    }
    // Wide blocks: each column's sum is a chain of 11 dependent additions, and only many
    // columns side by side keep the adder busy.
    // SAFETY: interior columns have their five neighbours each side within `src`.
    let (blocks, rest) = blocks_of(ALONG_BLOCK, interior);
    for c in blocks {
        unsafe { along_block::<ALONG_BLOCK>(taps, src, out, c) };
    }
    let (blocks, rest) = blocks_of(BLOCK, rest);
    for c in blocks {
        unsafe { along_block::<BLOCK>(taps, src, out, c) };
    }
    for c in rest {
        unsafe { along_block::<1>(taps, src, out, c) };
    }
}

/// Plane `plane`'s rows of `w` values in ring `slots` of `ring` (`planes` planes a slot): an
/// output row's window rows of that plane.
fn window_rows<'a, T>(
    ring: &'a [T],
    (w, planes): (usize, usize),
    slots: &[usize; 11],
    plane: usize,
) -> [&'a [T]; 11] {
    slots.map(|slot| &ring[(slot * planes + plane) * w..][..w])
}

/// Columns a block of the window passes down the columns holds in registers: two AVX2
/// vectors of f64 per sum.
const BLOCK: usize = 8;

/// Columns a block of the pass along a row holds in registers: eight AVX2 vectors of f64.
const ALONG_BLOCK: usize = 32;

/// The first columns of the whole blocks of `cols`, and the columns left after them.
fn blocks(cols: std::ops::Range<usize>) -> (impl Iterator<Item = usize>, std::ops::Range<usize>) {
    blocks_of(BLOCK, cols)
}

/// The first columns of the whole blocks of `size` columns in `cols`, and the columns left
/// after them.
fn blocks_of(
    size: usize,
    cols: std::ops::Range<usize>,
) -> (impl Iterator<Item = usize>, std::ops::Range<usize>) {
    let whole = cols.len() / size * size;
    let rest = cols.start + whole..cols.end;
    ((cols.start..cols.start + whole).step_by(size), rest)
}

/// [`along`] for the `N` interior columns from `c0`: from zero, tap by tap in order.
///
/// # Safety
/// `src` holds columns `c0 - 5..c0 + N + 5`.
#[inline(always)]
unsafe fn along_block<const N: usize>(taps: &[f64; 11], src: &[f64], out: &mut [f64], c0: usize) {
    debug_assert!(c0 >= 5 && c0 + N + 5 <= src.len());
    let mut sum = [0.0f64; N];
    for (k, &t) in taps.iter().enumerate() {
        // Unchecked, as the window down the columns.
        let src = src.as_ptr().add(c0 + k - 5);
        for (j, s) in sum.iter_mut().enumerate() {
            *s = t.mul_add(*src.add(j), *s);
        }
    }
    out[c0..c0 + N].copy_from_slice(&sum);
}

/// The window down the columns of the reference, for the `N` columns from `c0`: [y, y²]
/// summed tap by tap in order over its window `rows` (already f64), y² as (t·y)·y added in
/// one fused multiply-add.
#[inline(always)]
fn down_reference_block<const N: usize>(
    taps: &[f64; 11],
    rows: &[&[f64]; 11],
    [dy, dyy]: [&mut [f64]; 2],
    c0: usize,
) {
    let (mut a, mut b) = ([0.0f64; N], [0.0f64; N]);
    for (&t, row) in taps.iter().zip(rows) {
        let ys = &row[c0..c0 + N];
        for j in 0..N {
            let y = ys[j];
            let ty = t * y;
            a[j] += ty;
            b[j] = ty.mul_add(y, b[j]);
        }
    }
    dy[c0..c0 + N].copy_from_slice(&a);
    dyy[c0..c0 + N].copy_from_slice(&b);
}

/// The window down the columns of an image against the reference, for the `N` columns from
/// `c0`: [x, x², xy] summed tap by tap in order over the image's window rows `xs` and the
/// reference's `ys` (already f64); x² and xy as (t·x)·x and (t·x)·y, each added in one
/// fused multiply-add, so that an image equal to the reference has the reference's sums.
///
/// # Safety
/// Every row of `xs` and `ys` holds columns `c0..c0 + N`.
#[inline(always)]
unsafe fn down_image_block<const N: usize>(
    taps: &[f64; 11],
    (xs, ys): (&[&[f32]; 11], &[&[f64]; 11]),
    [dx, dxx, dxy]: [&mut [f64]; 3],
    c0: usize,
) {
    let (mut a, mut b, mut c) = ([0.0f64; N], [0.0f64; N], [0.0f64; N]);
    for k in 0..11 {
        let t = taps[k];
        // Unchecked: a check per row and block cost a third of this loop's instructions.
        let (xr, yr) = (xs[k].as_ptr().add(c0), ys[k].as_ptr().add(c0));
        for j in 0..N {
            let (x, y) = (*xr.add(j) as f64, *yr.add(j));
            let tx = t * x;
            a[j] += tx;
            b[j] = tx.mul_add(x, b[j]);
            c[j] = tx.mul_add(y, c[j]);
        }
    }
    dx[c0..c0 + N].copy_from_slice(&a);
    dxx[c0..c0 + N].copy_from_slice(&b);
    dxy[c0..c0 + N].copy_from_slice(&c);
}

/// The SSIM map (Wang et al. 2004, eq. 13) with constants (C1, C2) of columns whose window
/// statistics are [μx, μy, E x², E y², E xy], into `map`.
#[inline(always)]
fn ssim_map(stats: [&[f64]; 5], (c1, c2): (f64, f64), map: &mut [f64]) {
    let [ux, uy, xx, yy, xy] = stats;
    let columns = ux.iter().zip(uy).zip(xx).zip(yy).zip(xy);
    for (m, ((((&ux, &uy), &xx), &yy), &xy)) in map.iter_mut().zip(columns) {
        let (vx, vy, vxy) = (xx - ux * ux, yy - uy * uy, xy - ux * uy);
        *m =
            ((2.0 * ux * uy + c1) * (2.0 * vxy + c2)) / ((ux * ux + uy * uy + c1) * (vx + vy + c2));
    }
}

/// Columns of the SSIM map made before they are summed (a multiple of 4, for
/// [`RowMetrics::row_ssim`]'s partial sums).
const MAP_CHUNK: usize = 64;

/// MSE and SSIM per channel of several images against one reference, fed a row at a time from
/// the top. The separable 11×11 window is applied down the columns first, so only the last 11
/// rows of input (the images f32, as given; the reference as f64) are held, then along the
/// row; no whole image is held, and every sum runs in a fixed order (rows in image order), so
/// the numbers do not depend on how rows arrive in batches.
///
/// Rows are kept as planes (one per channel) so that the passes run along contiguous columns,
/// which the compiler vectorizes; each value is still summed tap by tap in order.
pub struct RowMetrics {
    w: usize,
    h: usize,
    /// The output rows scored (their SSIM rows and squared errors); the input runs from 5
    /// rows above them to 5 below, within the image ([`RowMetrics::input_rows`]).
    rows: std::ops::Range<usize>,
    variant: SsimVariant,
    taps: [f64; 11],
    count: usize,
    /// Whether the passes run in their AVX2 and FMA build (the processor has both).
    avx2: bool,
    /// The images' last rows of input, per ring slot: 3 planes per image.
    ring: Vec<f32>,
    /// The reference's last rows, per ring slot: its 3 planes as f64, converted once
    /// rather than for every image it is scored against.
    reference64: Vec<f64>,
    /// Per ring slot and image: whether that row of the image is the previous image's, bit
    /// for bit (a solver that has converged repeats its snapshots).
    repeats: Vec<bool>,
    rows_in: usize,
    rows_out: usize,
    ssim_sum: Vec<[f64; 3]>,
    squared_error: Vec<DVec3>,
    /// One output row's window statistics of the reference, [y, y²] per channel, along the
    /// row (`reference`) and down the columns (`down_reference`); of one image, [x, x², xy].
    reference: Vec<[Vec<f64>; 2]>,
    down_reference: Vec<[Vec<f64>; 2]>,
    image: [Vec<f64>; 3],
    down: [Vec<f64>; 3],
}

/// f32 planes per ring slot: each image's 3 channels.
fn planes(count: usize) -> usize {
    3 * count
}

impl RowMetrics {
    /// Metrics of `count` images of `resolution` (at least 11×11 for [`SsimVariant::Wang`]).
    pub fn new(resolution: glam::UVec2, count: usize, variant: SsimVariant) -> Self {
        Self::for_rows(resolution, count, variant, 0..resolution.y as usize)
    }

    /// The sums ([`RowMetrics::sums`]) over output rows `rows` only: a band of the image,
    /// fed its [`RowMetrics::input_rows`]. Bands that cover the image add up to its sums.
    pub fn for_rows(
        resolution: glam::UVec2,
        count: usize,
        variant: SsimVariant,
        rows: std::ops::Range<usize>,
    ) -> Self {
        let (w, h) = (resolution.x as usize, resolution.y as usize);
        assert!(
            rows.start <= rows.end && rows.end <= h,
            "rows outside the image"
        );
        let zeros = || vec![0.0f64; w];
        let first = rows.start.saturating_sub(5);
        RowMetrics {
            w,
            h,
            rows: rows.clone(),
            variant,
            taps: gaussian_taps(),
            count,
            avx2: has_avx2_fma(),
            ring: vec![0.0; WINDOW * planes(count) * w],
            reference64: vec![0.0; WINDOW * 3 * w],
            repeats: vec![false; WINDOW * count],
            rows_in: first,
            rows_out: rows.start,
            ssim_sum: vec![[0.0; 3]; count],
            squared_error: vec![DVec3::ZERO; count],
            reference: (0..3).map(|_| [zeros(), zeros()]).collect(),
            down_reference: (0..3).map(|_| [zeros(), zeros()]).collect(),
            image: [zeros(), zeros(), zeros()],
            down: [zeros(), zeros(), zeros()],
        }
    }

    /// The input rows the scored rows need: their SSIM window's, within the image.
    pub fn input_rows(&self) -> std::ops::Range<usize> {
        self.rows.start.saturating_sub(5)..(self.rows.end + 5).min(self.h)
    }

    /// Adds the next input row: the reference's pixels and each image's (`image(i)`, `w`
    /// pixels).
    pub fn push_row<'a>(&mut self, reference: &[Vec3], image: impl Fn(usize) -> &'a [Vec3]) {
        let input = self.input_rows();
        assert!(self.rows_in < input.end, "more rows than the band needs");
        let (w, slot) = (self.w, self.rows_in % WINDOW);
        let base = slot * planes(self.count) * w;
        let mut store = |plane: usize, px: &[Vec3]| {
            let slot = &mut self.ring[base + plane * w..base + (plane + 3) * w];
            let (x, rest) = slot.split_at_mut(w);
            let (y, z) = rest.split_at_mut(w);
            split_channels(&px[..w], [x, y, z]);
        };
        for ch in 0..3 {
            let start = (slot * 3 + ch) * w;
            let dst = &mut self.reference64[start..start + w];
            for (d, p) in dst.iter_mut().zip(reference) {
                *d = p[ch] as f64;
            }
        }
        for i in 0..self.count {
            store(3 * i, image(i));
        }
        let bits = |v: &Vec3| v.to_array().map(f32::to_bits);
        for i in 0..self.count {
            let same = i > 0 && image(i).iter().map(bits).eq(image(i - 1).iter().map(bits));
            self.repeats[slot * self.count + i] = same;
        }
        if self.rows.contains(&self.rows_in) {
            // Four images pixel by pixel: each image's sum keeps its order, and the four
            // chains of additions run side by side instead of one after another.
            for (i0, sums) in (0..self.count)
                .step_by(4)
                .zip(self.squared_error.chunks_mut(4))
            {
                let rows: [&[Vec3]; 4] = std::array::from_fn(|j| match i0 + j < self.count {
                    true => &image(i0 + j)[..w],
                    false => &reference[..w],
                });
                let mut acc: [DVec3; 4] =
                    std::array::from_fn(|j| sums.get(j).copied().unwrap_or_default());
                for (x, b) in reference[..w].iter().enumerate() {
                    let b = b.as_dvec3();
                    for (sum, row) in acc.iter_mut().zip(&rows) {
                        let d = row[x].as_dvec3() - b;
                        *sum += d * d;
                    }
                }
                for (sum, a) in sums.iter_mut().zip(acc) {
                    *sum = a;
                }
            }
        }
        self.rows_in += 1;
        // Output row o needs input rows o-5..=o+5 (reflected at the borders).
        let ready = if self.rows_in == input.end {
            self.rows.end
        } else {
            self.rows_in.saturating_sub(5).min(self.rows.end)
        };
        while self.rows_out < ready {
            self.emit(self.rows_out);
            self.rows_out += 1;
        }
    }

    /// SSIM map of output row `row`, added to the sums if the variant counts that row: with
    /// AVX2 and FMA where the processor has them. Both paths do the same IEEE operations in
    /// the same order, the window's products summed by fused multiply-adds (`f64::mul_add`,
    /// one rounding each; in software where the processor has no FMA), so the same bits.
    fn emit(&mut self, row: usize) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where the processor has AVX2 and FMA (`has_avx2_fma`).
            unsafe { self.emit_avx2(row) };
            return;
        }
        self.emit_scalar(row);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn emit_avx2(&mut self, row: usize) {
        self.emit_scalar(row);
    }

    #[inline(always)]
    fn emit_scalar(&mut self, row: usize) {
        let h = self.h;
        let counted = match self.variant {
            SsimVariant::Wang => row >= 5 && row + 5 < h,
            SsimVariant::OpenCv => true,
        };
        if !counted {
            return;
        }
        let slots: [usize; 11] =
            std::array::from_fn(|k| reflect101(row as isize + k as isize - 5, h) % WINDOW);
        let (taps, cols) = (self.taps, self.columns());
        for ch in 0..3 {
            let rows = window_rows(&self.reference64, (self.w, 3), &slots, ch);
            let [dy, dyy] = &mut self.down_reference[ch];
            let (blocks, rest) = blocks(0..self.w);
            for c in blocks {
                down_reference_block::<BLOCK>(&taps, &rows, [dy, dyy], c);
            }
            for c in rest {
                down_reference_block::<1>(&taps, &rows, [dy, dyy], c);
            }
            for q in 0..2 {
                along(
                    &taps,
                    &self.down_reference[ch][q],
                    &mut self.reference[ch][q],
                    cols.clone(),
                );
            }
        }
        // An image whose 11 window rows are the previous image's has its row sums too.
        let mut sums = [0.0; 3];
        for i in 0..self.count {
            let repeated = slots
                .iter()
                .all(|&slot| self.repeats[slot * self.count + i]);
            if !repeated {
                for (ch, sum) in sums.iter_mut().enumerate() {
                    self.image_statistics(&slots, i, ch);
                    *sum = self.row_ssim(ch);
                }
            }
            for (total, sum) in self.ssim_sum[i].iter_mut().zip(sums) {
                *total += sum;
            }
        }
    }

    /// Image `i`'s window statistics [x, x², xy] of channel `ch` for the output row whose
    /// window rows sit in ring `slots`: down the columns, then along the row.
    #[inline(always)]
    fn image_statistics(&mut self, slots: &[usize; 11], i: usize, ch: usize) {
        let (taps, size) = (self.taps, (self.w, planes(self.count)));
        let xs = window_rows(&self.ring, size, slots, 3 * i + ch);
        let ys = window_rows(&self.reference64, (self.w, 3), slots, ch);
        let [dx, dxx, dxy] = &mut self.down;
        assert!(xs.iter().all(|r| r.len() == self.w) && ys.iter().all(|r| r.len() == self.w));
        let (blocks, rest) = blocks(0..self.w);
        // SAFETY: every row holds the `w` columns, and the blocks lie within them.
        for c in blocks {
            unsafe { down_image_block::<BLOCK>(&taps, (&xs, &ys), [dx, dxx, dxy], c) };
        }
        for c in rest {
            unsafe { down_image_block::<1>(&taps, (&xs, &ys), [dx, dxx, dxy], c) };
        }
        let cols = self.columns();
        for q in 0..3 {
            along(&taps, &self.down[q], &mut self.image[q], cols.clone());
        }
    }

    /// The SSIM map of channel `ch` along the counted columns, from the statistics of the
    /// reference and the current image, summed in four interleaved partial sums.
    #[inline(always)]
    fn row_ssim(&self, ch: usize) -> f64 {
        let constants = self.constants();
        let cols = self.columns();
        let [ux, xx, xy] = &self.image;
        let [uy, yy] = &self.reference[ch];
        let stats = [
            &ux[cols.clone()],
            &uy[cols.clone()],
            &xx[cols.clone()],
            &yy[cols.clone()],
            &xy[cols.clone()],
        ];
        // The map a chunk of columns at a time (which vectorizes), summed into four partial
        // sums, column 4j + k into sum k in column order, then (s0 + s1) + (s2 + s3): one
        // vector of additions instead of a chain of one addition per column. From -0.0, as
        // `Iterator::sum`: adding it changes nothing.
        let mut sums = [-0.0f64; 4];
        let mut map = [0.0; MAP_CHUNK];
        for start in (0..cols.len()).step_by(MAP_CHUNK) {
            let end = (start + MAP_CHUNK).min(cols.len());
            let map = &mut map[..end - start];
            ssim_map(stats.map(|v| &v[start..end]), constants, map);
            // MAP_CHUNK is a multiple of 4, so a chunk's column k mod 4 is the row's.
            let mut quads = map.chunks_exact(4);
            for quad in &mut quads {
                for (sum, &v) in sums.iter_mut().zip(quad) {
                    *sum += v;
                }
            }
            for (sum, &v) in sums.iter_mut().zip(quads.remainder()) {
                *sum += v;
            }
        }
        (sums[0] + sums[1]) + (sums[2] + sums[3])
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

    /// The sums of each image over the scored rows, once every input row has been pushed.
    pub fn sums(self) -> Vec<MetricSums> {
        assert_eq!(self.rows_in, self.input_rows().end, "rows missing");
        (self.squared_error.iter().zip(&self.ssim_sum))
            .map(|(&squared_error, &ssim)| MetricSums {
                squared_error,
                ssim: DVec3::from(ssim),
            })
            .collect()
    }

    /// MSE and SSIM per channel of each image, once every row has been pushed.
    pub fn finish(self) -> Vec<(DVec3, DVec3)> {
        let (resolution, variant) = (UVec2::new(self.w as u32, self.h as u32), self.variant);
        let sums = self.sums();
        sums.iter()
            .map(|s| s.mse_and_ssim(resolution, variant))
            .collect()
    }
}

/// One image's sums over a band of rows: its squared errors and its SSIM map. Bands that
/// cover the image add up ([`MetricSums::add`]) to the sums whose means are its MSE and SSIM.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MetricSums {
    /// Σ (image − reference)² per channel.
    pub squared_error: DVec3,
    /// Σ SSIM per channel over the pixels the variant counts.
    pub ssim: DVec3,
}

impl MetricSums {
    /// Adds another band's sums.
    pub fn add(&mut self, o: &MetricSums) {
        self.squared_error += o.squared_error;
        self.ssim += o.ssim;
    }

    /// MSE and SSIM per channel of a whole image of `resolution` with these sums.
    pub fn mse_and_ssim(&self, resolution: UVec2, variant: SsimVariant) -> (DVec3, DVec3) {
        let (w, h) = (resolution.x as usize, resolution.y as usize);
        let (rows, cols) = match variant {
            SsimVariant::Wang => (h.saturating_sub(10), w.saturating_sub(10)),
            SsimVariant::OpenCv => (h, w),
        };
        let pixels = (w * h) as f64;
        (
            self.squared_error / pixels,
            self.ssim / (rows * cols) as f64,
        )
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `images` images of `n` pixels with values in [0, 1) from a xorshift generator.
    fn random_images(seed: u32, images: usize, n: usize) -> Vec<Vec<Vec3>> {
        let mut state = seed;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            (state >> 8) as f32 / (1u32 << 24) as f32
        };
        let mut px = || Vec3::new(next(), next(), next());
        (0..images)
            .map(|_| (0..n).map(|_| px()).collect())
            .collect()
    }

    #[test]
    fn bands_of_rows_add_up_to_the_whole_image() {
        let (w, h) = (29usize, 31usize);
        let mut both = random_images(0x9E37_79B9, 2, w * h);
        let (image, reference) = (both.pop().unwrap(), both.pop().unwrap());
        let res = UVec2::new(w as u32, h as u32);
        for variant in [SsimVariant::Wang, SsimVariant::OpenCv] {
            let band = |rows: std::ops::Range<usize>| {
                let mut m = RowMetrics::for_rows(res, 1, variant, rows);
                for y in m.input_rows() {
                    m.push_row(&reference[y * w..(y + 1) * w], |_| {
                        &image[y * w..(y + 1) * w]
                    });
                }
                m.sums()[0]
            };
            let whole = band(0..h);
            for cuts in [vec![0, 3, 17, h], vec![0, 1, 2, 30, h], vec![0, h / 2, h]] {
                let mut sum = MetricSums::default();
                for pair in cuts.windows(2) {
                    sum.add(&band(pair[0]..pair[1]));
                }
                let (a, b) = (
                    sum.mse_and_ssim(res, variant),
                    whole.mse_and_ssim(res, variant),
                );
                for (x, y) in [(a.0, b.0), (a.1, b.1)] {
                    assert!(
                        (x - y).abs().max_element() <= 1e-13 * y.abs().max_element(),
                        "{x} {y} {cuts:?}"
                    );
                }
            }
            let reference_film = Film {
                resolution: res,
                pixels: reference.clone(),
                dropped_samples: 0,
                camera_misses: 0,
            };
            let image_film = Film {
                pixels: image.clone(),
                ..reference_film.clone()
            };
            let direct = mse_and_ssim(&image_film, &reference_film, variant);
            assert_eq!(whole.mse_and_ssim(res, variant), direct);
        }
    }

    #[test]
    fn blocked_window_passes_sum_each_column_tap_by_tap() {
        let taps = gaussian_taps();
        for w in [3usize, 11, 12, 29, 40] {
            let src: Vec<f64> = random_images(w as u32, 1, w)[0]
                .iter()
                .map(|p| p.x as f64)
                .collect();
            let mut out = vec![f64::NAN; w];
            along(&taps, &src, &mut out, 0..w);
            for (c, &v) in out.iter().enumerate() {
                let plain = (0..11)
                    .map(|k| (taps[k], src[reflect101(c as isize + k as isize - 5, w)]))
                    .fold(0.0, |a, (t, x)| t.mul_add(x, a));
                assert_eq!(v.to_bits(), plain.to_bits(), "width {w}, column {c}");
            }
            // Down the columns: 11 rows of one plane, each column summed tap by tap.
            let rows: Vec<Vec<f32>> = random_images(7 + w as u32, 11, w)
                .iter()
                .map(|img| img.iter().map(|p| p.y).collect())
                .collect();
            let rows64: Vec<Vec<f64>> = rows
                .iter()
                .map(|r| r.iter().map(|&y| y as f64).collect())
                .collect();
            let window: [&[f64]; 11] = std::array::from_fn(|k| &rows64[k][..]);
            let (mut dy, mut dyy) = (vec![f64::NAN; w], vec![f64::NAN; w]);
            let (blocks, rest) = blocks(0..w);
            for c in blocks {
                down_reference_block::<BLOCK>(&taps, &window, [&mut dy, &mut dyy], c);
            }
            for c in rest {
                down_reference_block::<1>(&taps, &window, [&mut dy, &mut dyy], c);
            }
            for c in 0..w {
                let (mut a, mut b) = (0.0f64, 0.0f64);
                for k in 0..11 {
                    let y = rows[k][c] as f64;
                    let ty = taps[k] * y;
                    a += ty;
                    b = ty.mul_add(y, b);
                }
                assert_eq!(
                    [dy[c].to_bits(), dyy[c].to_bits()],
                    [a.to_bits(), b.to_bits()]
                );
            }
        }
    }

    #[test]
    fn avx2_and_scalar_scoring_agree_bit_for_bit() {
        if !has_avx2_fma() {
            return; // nothing to compare on this processor
        }
        let (w, h) = (37usize, 23usize);
        let mut images = random_images(0x2545_F491, 4, w * h);
        let reference = images.remove(0);
        for variant in [SsimVariant::Wang, SsimVariant::OpenCv] {
            let run = |avx2: bool| {
                let mut m = RowMetrics::new(glam::UVec2::new(w as u32, h as u32), 3, variant);
                m.avx2 = avx2;
                for y in 0..h {
                    m.push_row(&reference[y * w..(y + 1) * w], |i| {
                        &images[i][y * w..(y + 1) * w]
                    });
                }
                m.finish()
            };
            let bits = |r: Vec<(DVec3, DVec3)>| {
                r.iter()
                    .flat_map(|(a, b)| a.to_array().into_iter().chain(b.to_array()))
                    .map(f64::to_bits)
                    .collect::<Vec<u64>>()
            };
            assert_eq!(bits(run(true)), bits(run(false)), "{variant:?}");
        }
    }
}
