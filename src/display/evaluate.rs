//! Metrics of projector images: what every viewer perceives against its ground truth, MSE,
//! PSNR (per view) and SSIM per channel, averaged over the viewers with their weights μ_k.
//!
//! The optimizer stage feeds the [`Scorer`] the perceived rows of every snapshot as it solves
//! them, a band of rows at a time: no perceived image is ever held whole, and the sums run in
//! image order, so the scores are those of whole images.

use crate::render::film::Film;
use crate::render::metrics::{psnr, MetricSums, RowMetrics, SsimVariant};
use glam::{DVec3, UVec2, Vec3};
use rayon::prelude::*;

/// MSE, PSNR (per view, then averaged) and SSIM of one set of projector images.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scores {
    /// Mean squared error per channel.
    pub mse: DVec3,
    /// PSNR per channel (peak 1).
    pub psnr: DVec3,
    /// SSIM per channel.
    pub ssim: DVec3,
}

/// The viewers one set of scores averages over.
#[derive(Clone, Copy)]
pub struct ScoreSet<'a> {
    /// Viewer positions, display space.
    pub viewers: &'a [DVec3],
    /// Their weights μ_k, summing to 1.
    pub weights: &'a [f64],
    /// Their ground truths, one per viewer.
    pub gts: &'a [Film],
    /// Whether these are the display's own viewers, whose weights the stage's assembly has
    /// already computed at every pixel.
    pub training: bool,
}

/// What every viewer of a set perceives along one row at every snapshot.
///
/// Pixels are written a block of [`PerceivedRow::BLOCK`] at a time ([`PerceivedRow::pixel`]):
/// one pixel's values for every viewer and snapshot are scattered over the whole row, so
/// written straight into it each pixel touched a thousand cache lines; staged, a pixel's
/// values are contiguous, and each block moves into the row in runs of whole cache lines.
#[derive(Clone, Debug)]
pub struct PerceivedRow {
    /// [snapshot][viewer][x].
    values: Vec<Vec3>,
    snapshots: usize,
    viewers: usize,
    w: usize,
    /// The block being written: [pixel in block][viewer][snapshot].
    stage: Vec<Vec3>,
    /// The first pixel of the staged block.
    staged: Option<usize>,
}

impl PerceivedRow {
    /// Pixels staged together.
    pub const BLOCK: usize = 16;

    /// A black row of `w` pixels for `snapshots` × `viewers` images.
    pub fn new(snapshots: usize, viewers: usize, w: usize) -> Self {
        PerceivedRow {
            values: vec![Vec3::ZERO; snapshots * viewers * w],
            snapshots,
            viewers,
            w,
            stage: vec![Vec3::ZERO; Self::BLOCK * snapshots * viewers],
            staged: None,
        }
    }

    /// Snapshot `s`'s row as viewer `k` perceives it ([`PerceivedRow::flush`] first).
    pub fn get(&self, s: usize, k: usize) -> &[Vec3] {
        debug_assert!(self.staged.is_none(), "a staged block was not flushed");
        let start = (s * self.viewers + k) * self.w;
        &self.values[start..start + self.w]
    }

    /// Pixel `x`'s values, [viewer][snapshot] (index `k * snapshots + s`), to be set in
    /// full; pixels go left to right.
    pub fn pixel(&mut self, x: usize) -> &mut [Vec3] {
        let x0 = x - x % Self::BLOCK;
        if self.staged != Some(x0) {
            self.flush();
            self.staged = Some(x0);
        }
        let n = self.snapshots * self.viewers;
        &mut self.stage[(x - x0) * n..(x - x0 + 1) * n]
    }

    /// Moves the staged block (every pixel of it within the row) into the row.
    pub fn flush(&mut self) {
        let Some(x0) = self.staged.take() else {
            return;
        };
        let len = Self::BLOCK.min(self.w - x0);
        let (ns, n) = (self.snapshots, self.snapshots * self.viewers);
        for k in 0..self.viewers {
            for s in 0..ns {
                let start = (s * self.viewers + k) * self.w + x0;
                let out = &mut self.values[start..start + len];
                // Pixel after pixel of the block: one value every `n`, the last within the
                // stage (checked once rather than for every value).
                let staged = &self.stage[k * ns + s..];
                assert!((len - 1) * n < staged.len());
                let (src, dst) = (staged.as_ptr(), out.as_mut_ptr());
                for j in 0..len - 1 {
                    // A value and the float after it in one 16-byte move: that float lands
                    // in the next value, which the next step writes in full.
                    // SAFETY: j ≤ len − 2 and n ≥ 1, so j·n + 1 ≤ (len − 1)·n, within `staged`
                    // (the assert), and j + 1 < len: both 16 bytes lie within their slices.
                    // Vec3 is three f32, at any alignment.
                    unsafe {
                        let v = src.add(j * n).cast::<[f32; 4]>().read_unaligned();
                        dst.add(j).cast::<[f32; 4]>().write_unaligned(v);
                    }
                }
                out[len - 1] = staged[(len - 1) * n];
            }
        }
    }
}

/// Streaming scores of every snapshot for one [`ScoreSet`]: one [`RowMetrics`] per viewer,
/// over a band of rows (the whole image, or a shard's).
pub struct Scorer<'a> {
    set: ScoreSet<'a>,
    metrics: Vec<RowMetrics>,
    next_row: usize,
    /// The first image row the set's ground-truth films hold.
    films_from: usize,
}

impl<'a> Scorer<'a> {
    /// Scores `images` image sets of `resolution` for `set` over output rows `rows`; it is
    /// fed [`Scorer::input_rows`].
    pub fn new(
        set: ScoreSet<'a>,
        resolution: UVec2,
        images: usize,
        variant: SsimVariant,
        rows: std::ops::Range<usize>,
    ) -> Self {
        let metrics: Vec<RowMetrics> = (set.viewers.iter())
            .map(|_| RowMetrics::for_rows(resolution, images, variant, rows.clone()))
            .collect();
        let first = rows.start.saturating_sub(5);
        Scorer {
            set,
            metrics,
            next_row: first,
            films_from: 0,
        }
    }

    /// The same scorer for ground-truth films that hold the image's rows from `row` on (a
    /// shard's band and the rows around it that [`Scorer::input_rows`] needs).
    pub fn with_films_from(self, row: usize) -> Self {
        Scorer {
            films_from: row,
            ..self
        }
    }

    /// The next `rows` input rows, top to bottom (viewers in parallel): `image(dy, i, k)` is
    /// row `dy` of image set `i` as viewer `k` perceives it.
    pub fn push<'r>(
        &mut self,
        rows: usize,
        image: impl Fn(usize, usize, usize) -> &'r [Vec3] + Sync,
    ) {
        let y0 = self.next_row - self.films_from;
        let gts = self.set.gts;
        self.metrics.par_iter_mut().enumerate().for_each(|(k, m)| {
            let w = gts[k].resolution.x as usize;
            for dy in 0..rows {
                let y = y0 + dy;
                m.push_row(&gts[k].pixels[y * w..(y + 1) * w], |i| image(dy, i, k));
            }
        });
        self.next_row += rows;
    }

    /// The sums per viewer over the band, once every input row has been pushed.
    pub fn finish(self) -> ScoreSums {
        ScoreSums {
            viewers: self.metrics.into_iter().map(RowMetrics::sums).collect(),
        }
    }
}

/// Each viewer's metric sums at every snapshot over a band of rows: [viewer][snapshot].
/// Bands that cover the image add up to its scores ([`ScoreSums::scores`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ScoreSums {
    /// [viewer][snapshot] sums.
    pub viewers: Vec<Vec<MetricSums>>,
}

impl ScoreSums {
    /// The sums of image sets `images`, in that order.
    pub fn pick(&self, images: &[usize]) -> ScoreSums {
        let viewers = (self.viewers.iter())
            .map(|sums| images.iter().map(|&i| sums[i]).collect())
            .collect();
        ScoreSums { viewers }
    }

    /// Adds another band's sums (same viewers and snapshots).
    pub fn add(&mut self, o: &ScoreSums) {
        for (a, b) in self.viewers.iter_mut().zip(&o.viewers) {
            for (x, y) in a.iter_mut().zip(b) {
                x.add(y);
            }
        }
    }

    /// The scores per snapshot of whole images of `resolution`, averaged over the viewers
    /// with their weights μ_k.
    pub fn scores(&self, weights: &[f64], resolution: UVec2, variant: SsimVariant) -> Vec<Scores> {
        let zero = Scores {
            mse: DVec3::ZERO,
            psnr: DVec3::ZERO,
            ssim: DVec3::ZERO,
        };
        let snapshots = self.viewers.first().map_or(0, Vec::len);
        let mut scores = vec![zero; snapshots];
        for (sums, mu) in self.viewers.iter().zip(weights) {
            for (s, sum) in scores.iter_mut().zip(sums) {
                let (mse, ssim) = sum.mse_and_ssim(resolution, variant);
                s.mse += mse * *mu;
                s.psnr += psnr(mse) * *mu;
                s.ssim += ssim * *mu;
            }
        }
        scores
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A value that names its snapshot, viewer and pixel.
    fn value(s: usize, k: usize, x: usize) -> Vec3 {
        Vec3::new(s as f32, k as f32, x as f32 + 0.5)
    }

    #[test]
    fn staged_pixels_land_where_get_reads_them() {
        let (snapshots, viewers) = (3, 5);
        // Widths below, at and across block boundaries.
        for w in [
            1,
            7,
            PerceivedRow::BLOCK,
            PerceivedRow::BLOCK + 1,
            3 * PerceivedRow::BLOCK + 5,
        ] {
            let mut row = PerceivedRow::new(snapshots, viewers, w);
            // Twice over the same memory, as the stage reuses rows.
            for round in 0..2 {
                for x in 0..w {
                    let px = row.pixel(x);
                    for k in 0..viewers {
                        for s in 0..snapshots {
                            px[k * snapshots + s] = value(s + round, k, x);
                        }
                    }
                }
                row.flush();
                for s in 0..snapshots {
                    for k in 0..viewers {
                        let want: Vec<Vec3> = (0..w).map(|x| value(s + round, k, x)).collect();
                        assert_eq!(row.get(s, k), &want[..], "w {w}, s {s}, k {k}");
                    }
                }
            }
        }
    }
}
