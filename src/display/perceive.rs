//! What a viewer perceives (paper, eqs. 4-5): v(s) = Σ_i w_i(e, s)·c_i(s), with the weights
//! normalized over projectors at every pixel.

use super::Display;
use crate::error::{Error, Result};
use crate::film::Film;
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// The image the viewer at display-space `e` (anywhere in front of the screen, on the viewer
/// line or off it) perceives from `projectors` (one film per projector, screen-aligned).
pub fn perceive(d: &Display, projectors: &[Film], e: DVec3) -> Result<Film> {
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
    if e.z <= 0.0 {
        return Err(Error::msg(format!(
            "viewer at z = {} is not in front of the screen",
            e.z
        )));
    }
    let mut film = Film::new(res);
    film.pixels
        .par_chunks_mut(res.x as usize)
        .enumerate()
        .for_each(|(y, row)| {
            let mut w = vec![0.0; d.projector_count()];
            for (x, out) in row.iter_mut().enumerate() {
                d.weights(d.screen.pixel_center(x as u32, y as u32), e, &mut w);
                let idx = y * res.x as usize + x;
                let v: DVec3 = w
                    .iter()
                    .zip(projectors)
                    .map(|(wi, f)| f.pixels[idx].as_dvec3() * *wi)
                    .sum();
                *out = Vec3::new(v.x as f32, v.y as f32, v.z as f32);
            }
        });
    Ok(film)
}
