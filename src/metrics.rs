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

/// PSNR per channel for a peak of 1: 10·log10(1 / MSE) (infinite for identical images).
pub fn psnr(mse: DVec3) -> DVec3 {
    DVec3::new(
        -10.0 * mse.x.log10(),
        -10.0 * mse.y.log10(),
        -10.0 * mse.z.log10(),
    )
}
