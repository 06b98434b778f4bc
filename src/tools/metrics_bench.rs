//! `parallax bench metrics`: the time to score images with MSE and SSIM against one reference,
//! a row at a time, as the optimizer stage scores each viewer's snapshots.

use crate::render::metrics::{RowMetrics, SsimVariant};
use crate::samplers::halton::Pcg32;
use glam::{UVec2, Vec3};
use std::time::Instant;

/// What scoring cost.
pub struct Timing {
    /// Milliseconds per image scored (all three channels), the best of the repeats.
    pub ms_per_image: f64,
    /// The first image's SSIM (red), so that the work cannot be skipped.
    pub ssim: f64,
}

/// Scores `images` images of uniform random values against a random reference of
/// `resolution`, `repeats` (at least 1) times; one thread, as each viewer's scorer runs on
/// one.
pub fn measure(resolution: UVec2, images: usize, repeats: u32) -> Timing {
    let (w, h) = (resolution.x as usize, resolution.y as usize);
    let mut rng = Pcg32::pbrt_default();
    let mut value = move || rng.next_u32() as f32 / 2f32.powi(32);
    let mut image = || -> Vec<Vec3> {
        (0..w * h)
            .map(|_| Vec3::new(value(), value(), value()))
            .collect()
    };
    let reference = image();
    let scored: Vec<Vec<Vec3>> = (0..images).map(|_| image()).collect();
    let (mut best, mut ssim) = (f64::INFINITY, 0.0);
    for _ in 0..repeats {
        let start = Instant::now();
        let mut m = RowMetrics::new(resolution, images, SsimVariant::Wang);
        for y in 0..h {
            let row = y * w..(y + 1) * w;
            m.push_row(&reference[row.clone()], |i| &scored[i][row.clone()]);
        }
        ssim = m.finish()[0].1.x;
        best = best.min(start.elapsed().as_secs_f64());
    }
    Timing {
        ms_per_image: 1e3 * best / images as f64,
        ssim,
    }
}
