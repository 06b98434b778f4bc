//! What a viewer perceives (paper, eqs. 4-5): v(s) = Σ_i w_i(e, s)·c_i(s), with the weights
//! normalized over projectors at every pixel.

use super::Display;
use crate::core::error::{Error, Result};
use crate::render::film::Film;
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// Weights below this fraction of a pixel's largest weight are left out of the sum.
pub const SKIP: f64 = 1e-12;

/// The weights that count in a viewer's sum at one pixel, `(projector, weight)`: those at
/// least [`SKIP`] of the largest. The largest is >= 1/M, so the rest change the sum by less
/// than M·SKIP relative, far below f32 resolution.
pub fn live_weights(weights: &[f64], live: &mut Vec<(usize, f64)>) {
    let max = weights.iter().fold(0.0f64, |a, &b| a.max(b));
    live.clear();
    let kept = weights.iter().copied().enumerate();
    live.extend(kept.filter(|&(_, wi)| wi >= SKIP * max));
}

/// v = Σ_i w_i·c_i over the live weights (eq. 4), with c_i = `value(i)`, summed in f64.
#[inline]
pub fn weighted_sum(live: &[(usize, f64)], value: impl Fn(usize) -> DVec3) -> Vec3 {
    let v: DVec3 = live.iter().map(|&(i, wi)| value(i) * wi).sum();
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

/// The image the viewer at display-space `e` (anywhere in front of the screen, on the viewer
/// line or off it) perceives from `projectors` (one film per projector, screen-aligned).
pub fn perceive(d: &Display, projectors: &[Film], e: DVec3) -> Result<Film> {
    check(d, projectors)?;
    if e.z <= 0.0 {
        return Err(Error::msg(format!(
            "viewer at z = {} is not in front of the screen",
            e.z
        )));
    }
    let res = d.screen.resolution;
    let w = res.x as usize;
    let mut film = Film::new(res);
    film.pixels
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(y, row)| {
            let mut wts = vec![0.0; d.projector_count()];
            let mut live: Vec<(usize, f64)> = Vec::with_capacity(wts.len());
            for (x, out) in row.iter_mut().enumerate() {
                d.weights(d.screen.pixel_center(x as u32, y as u32), e, &mut wts);
                live_weights(&wts, &mut live);
                let idx = y * w + x;
                *out = weighted_sum(&live, |i| projectors[i].pixels[idx].as_dvec3());
            }
        });
    Ok(film)
}

fn check(d: &Display, projectors: &[Film]) -> Result<()> {
    let res = d.screen.resolution;
    if projectors.len() != d.projector_count() {
        return Err(Error::msg(format!(
            "{} projector images for {} projectors",
            projectors.len(),
            d.projector_count()
        )));
    }
    if let Some(i) = projectors.iter().position(|f| f.resolution != res) {
        return Err(Error::msg(format!(
            "projector image {i} is {}×{}, the screen is {}×{}",
            projectors[i].resolution.x, projectors[i].resolution.y, res.x, res.y
        )));
    }
    Ok(())
}
