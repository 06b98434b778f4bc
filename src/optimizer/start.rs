//! Initial projector images computed from the ground truth instead of rendered: the
//! `prefiltered` start of `parallax display --initial` (docs/display.md, "The prefiltered
//! start").
//!
//! The ray-traced start puts each projector pixel's light where its cone meets the viewer
//! line, but the diffuser spreads that light over every viewer its profile (eq. 3) reaches,
//! and neighbouring projectors overlap there. The prefiltered start undoes that cross-talk on
//! the problem's own terms. Per pixel and channel it minimizes the viewer-weighted error of
//! eq. 6 plus a pull toward the diffuser-weighted mean of the views,
//!
//!   Σ_k μ_k (Σ_i w_ik c_i − v_k)² + λ Σ_i (c_i − c̄_i)²,  c̄_i = Σ_k μ_k w_ik v_k / Σ_k μ_k w_ik,
//!
//! whose normal equations are (B + λI) c = β + λ c̄ (B and β as eq. 7 assembles them, and
//! c̄_i = β_i / Σ_j B_ij), and clips c to the bounds. λ = [`RIDGE`] · mean diag(B): without
//! the pull the solution of the nearly singular B swings between neighbouring projectors and
//! clipping ruins it; with a pull toward 0 instead of c̄ it darkens.

use super::band::BandLdlt;
use super::{assemble, AssembleOptions, Scratch};
use crate::display::Display;
use crate::render::film::Film;
use glam::Vec3;
use indicatif::ProgressBar;
use rayon::prelude::*;

/// λ relative to the mean diagonal of B at each pixel: chosen by measurement on the paper's
/// scene (docs/display.md, "The prefiltered start").
pub const RIDGE: f64 = 0.3;

/// The prefiltered start of every projector (projector order), from the ground truths
/// `gts` (viewer order), with B and β assembled as the stage assembles them. `bar` advances
/// by one per row.
pub fn prefiltered(
    d: &Display,
    gts: &[Film],
    assembly: AssembleOptions,
    bar: &ProgressBar,
) -> Vec<Film> {
    let res = d.screen.resolution;
    let (w, m) = (res.x as usize, d.projector_count());
    let rows: Vec<Vec<Vec3>> = (0..res.y)
        .into_par_iter()
        .map(|y| {
            let row = solve_row(d, gts, assembly, y);
            bar.inc(1);
            row
        })
        .collect();
    let mut films: Vec<Film> = (0..m).map(|_| Film::new(res)).collect();
    for (y, row) in rows.into_iter().enumerate() {
        for (i, film) in films.iter_mut().enumerate() {
            film.pixels[y * w..(y + 1) * w].copy_from_slice(&row[i * w..(i + 1) * w]);
        }
    }
    films
}

/// Row `y`'s start: [projector][x] values.
fn solve_row(d: &Display, gts: &[Film], assembly: AssembleOptions, y: u32) -> Vec<Vec3> {
    let (w, m) = (d.screen.resolution.x as usize, d.projector_count());
    let mut out = vec![Vec3::ZERO; m * w];
    let (mut scratch, mut ldlt) = (Scratch::default(), BandLdlt::default());
    let all: Vec<usize> = (0..m).collect();
    let (ones, mut c, mut row_sums) = (vec![1.0; m], vec![0.0; m], vec![0.0; m]);
    for x in 0..w {
        let p = assemble(d, gts, x as u32, y, assembly, &mut scratch);
        let lambda = RIDGE * (0..m).map(|i| p.b.diag(i)).sum::<f64>() / m as f64;
        // No viewer sees this pixel: black, as the ray start has it.
        if lambda <= 0.0 || !ldlt.refactor(&p.b, &all, lambda) {
            continue;
        }
        for (i, sum) in row_sums.iter_mut().enumerate() {
            *sum = p.b.row_dot(i, &ones);
        }
        for (ch, beta) in p.beta.iter().enumerate() {
            right_hand_side(beta, lambda, &row_sums, &mut c);
            ldlt.solve(&mut c);
            for (i, v) in c.iter().enumerate() {
                out[i * w + x][ch] = v.clamp(p.lo, p.hi) as f32;
            }
        }
    }
    out
}

/// β + λ c̄ for one channel's β, with c̄_i = β_i / Σ_j B_ij (0 for a projector no viewer
/// sees).
fn right_hand_side(beta: &[f64], lambda: f64, row_sums: &[f64], out: &mut [f64]) {
    for ((o, &beta), &sum) in out.iter_mut().zip(beta).zip(row_sums) {
        let mean = if sum > 0.0 { beta / sum } else { 0.0 };
        *o = beta + lambda * mean;
    }
}
