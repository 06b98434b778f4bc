//! Metrics of projector images: what every viewer perceives against its ground truth, per
//! channel, averaged over the viewers with their weights μ_k.

use super::perceive::perceive_many;
use super::Display;
use crate::core::error::Result;
use crate::render::film::Film;
use crate::render::metrics::{mse, psnr, SsimReference, SsimVariant};
use glam::DVec3;
use indicatif::ProgressBar;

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

/// Scores of each set in `sets` (projector images per set) for viewers `viewers` with
/// weights `weights` (summing to 1) and ground truths `gts` (one per viewer); `bar` advances
/// by one per viewer.
pub fn evaluate(
    d: &Display,
    sets: &[&[Film]],
    viewers: &[DVec3],
    weights: &[f64],
    gts: &[Film],
    variant: SsimVariant,
    bar: &ProgressBar,
) -> Result<Vec<Scores>> {
    let mut scores = vec![
        Scores {
            mse: DVec3::ZERO,
            psnr: DVec3::ZERO,
            ssim: DVec3::ZERO,
        };
        sets.len()
    ];
    for ((e, mu), gt) in viewers.iter().zip(weights).zip(gts) {
        let seen = perceive_many(d, sets, *e)?;
        let reference = SsimReference::new(gt, variant);
        for (s, film) in scores.iter_mut().zip(&seen) {
            let m = mse(film, gt);
            s.mse += m * *mu;
            s.psnr += psnr(m) * *mu;
            s.ssim += reference.ssim(film) * *mu;
        }
        bar.inc(1);
    }
    Ok(scores)
}
