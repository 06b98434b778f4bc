//! What a viewer perceives (paper, eqs. 4-5): v(s) = Σ_i w_i(e, s)·c_i(s), with the weights
//! normalized over projectors at every pixel.

use super::{Display, ProjectorDirections};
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
    let max = largest(weights);
    live.clear();
    let kept = weights.iter().copied().enumerate();
    live.extend(kept.filter(|&(_, wi)| wi >= SKIP * max));
}

/// The largest of `weights` and 0 (NaNs passed over), as `fold(0.0, f64::max)` finds it. A
/// maximum is one of its inputs whatever the order, so eight running maxima side by side,
/// which do not wait on one another, find the same value (or a zero of the other sign, where
/// every weight is zero: `x >= SKIP * max` treats both alike).
fn largest(weights: &[f64]) -> f64 {
    let mut top = [0.0f64; 8];
    let mut chunks = weights.chunks_exact(8);
    for chunk in &mut chunks {
        for (t, &w) in top.iter_mut().zip(chunk) {
            *t = t.max(w);
        }
    }
    let rest = chunks.remainder().iter();
    rest.chain(&top).fold(0.0f64, |a, &b| a.max(b))
}

/// v = Σ_i w_i·c_i over the live weights (eq. 4), with c_i = `value(i)`, summed in f64.
#[inline]
pub fn weighted_sum(live: &[(usize, f64)], value: impl Fn(usize) -> DVec3) -> Vec3 {
    let v: DVec3 = live.iter().map(|&(i, wi)| value(i) * wi).sum();
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

/// Values one block of [`weighted_sums`] keeps in registers: eight AVX2 vectors of f64.
const SUMS_BLOCK: usize = 32;

/// [`weighted_sum`] for `width` values per projector side by side (`columns[i·width + l]` is
/// projector i's value l): `out[l] = Σ w_i·columns[i·width + l]` over the live weights in their
/// order, from 0. Each value's products and sum are [`weighted_sum`]'s, so the same bits; side
/// by side, one weight serves every value and the sums are independent chains.
pub fn weighted_sums(live: &[(usize, f64)], columns: &[f64], width: usize, out: &mut [f64]) {
    // Out-of-range columns or outputs panic at their slices.
    #[cfg(target_arch = "x86_64")]
    if crate::core::cpu::has_avx2() {
        // SAFETY: the processor has AVX2.
        return unsafe { weighted_sums_avx2(live, columns, width, out) };
    }
    weighted_sums_in(live, columns, width, out)
}

/// [`weighted_sums`] built for AVX2: the same IEEE operations (no fused multiply-add).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn weighted_sums_avx2(
    live: &[(usize, f64)],
    columns: &[f64],
    width: usize,
    out: &mut [f64],
) {
    weighted_sums_in(live, columns, width, out)
}

#[inline(always)]
fn weighted_sums_in(live: &[(usize, f64)], columns: &[f64], width: usize, out: &mut [f64]) {
    let mut start = 0;
    while start < width {
        let n = (width - start).min(SUMS_BLOCK);
        let out = &mut out[start..start + n];
        // Widths in whole vectors of four keep the sums in registers.
        match n {
            32 => block_sums::<32>(live, columns, (width, start), out),
            28 => block_sums::<28>(live, columns, (width, start), out),
            24 => block_sums::<24>(live, columns, (width, start), out),
            20 => block_sums::<20>(live, columns, (width, start), out),
            16 => block_sums::<16>(live, columns, (width, start), out),
            12 => block_sums::<12>(live, columns, (width, start), out),
            8 => block_sums::<8>(live, columns, (width, start), out),
            4 => block_sums::<4>(live, columns, (width, start), out),
            _ => {
                for (l, o) in out.iter_mut().enumerate() {
                    let column = |i: usize| columns[i * width + start + l];
                    *o = live
                        .iter()
                        .map(|&(i, wi)| column(i) * wi)
                        .fold(0.0, |a, b| a + b);
                }
            }
        }
        start += n;
    }
}

/// [`weighted_sums_in`] for the `N` values from `start` of each projector's `width`.
#[inline(always)]
fn block_sums<const N: usize>(
    live: &[(usize, f64)],
    columns: &[f64],
    (width, start): (usize, usize),
    out: &mut [f64],
) {
    let mut sum = [0.0f64; N];
    for &(i, wi) in live {
        let c = &columns[i * width + start..][..N];
        for (s, &v) in sum.iter_mut().zip(c) {
            *s += v * wi;
        }
    }
    out.copy_from_slice(&sum);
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
            let mut dirs = ProjectorDirections::default();
            for (x, out) in row.iter_mut().enumerate() {
                // The weights the optimizer stage perceives with (along a row of projectors,
                // two exps a side rather than one per projector).
                let s = d.screen.pixel_center(x as u32, y as u32);
                d.projector_directions(s, &mut dirs);
                d.weights_toward(&dirs, s, e, &mut wts);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::samplers::halton::Pcg32;

    #[test]
    fn the_live_weights_are_those_within_skip_of_the_running_maximum() {
        let mut rng = Pcg32::pbrt_default();
        for n in [0, 1, 7, 8, 9, 16, 41, 101] {
            for round in 0..20 {
                let mut w: Vec<f64> = (0..n).map(|_| rng.next_u32() as f64 * 1e-9).collect();
                if round % 4 == 1 {
                    w.iter_mut().step_by(3).for_each(|v| *v = f64::NAN);
                }
                if round % 4 == 2 {
                    w.iter_mut().for_each(|v| *v = -*v);
                }
                let running = w.iter().fold(0.0f64, |a, &b| a.max(b));
                assert_eq!(largest(&w), running, "{n} weights: {w:?}");
                // The live weights are those the definition keeps, in order.
                let kept = w.iter().copied().enumerate();
                let expected: Vec<_> = kept.filter(|&(_, v)| v >= SKIP * running).collect();
                let mut live = vec![(7, 1.0); 3];
                live_weights(&w, &mut live);
                let bits = |l: &[(usize, f64)]| -> Vec<_> {
                    l.iter().map(|&(i, v)| (i, v.to_bits())).collect()
                };
                assert_eq!(bits(&live), bits(&expected), "{n} weights: {w:?}");
            }
        }
    }

    #[test]
    fn sums_side_by_side_are_weighted_sums_bit_for_bit() {
        let mut rng = Pcg32::pbrt_default();
        let mut uniform = || rng.next_u32() as f64 / u32::MAX as f64;
        for width in [0, 3, 4, 12, 27, 28, 32, 33, 45, 64, 70] {
            for projectors in [0, 1, 5, 41] {
                let columns: Vec<f64> = (0..projectors * width)
                    .map(|i| {
                        if i % 11 == 0 {
                            -0.0
                        } else {
                            uniform() * 2.0 - 0.5
                        }
                    })
                    .collect();
                let weights: Vec<f64> = (0..projectors).map(|_| uniform()).collect();
                let mut live = Vec::new();
                live_weights(&weights, &mut live);
                let mut out = vec![f64::NAN; width];
                weighted_sums(&live, &columns, width, &mut out);
                // Three columns at a time as weighted_sum sums them, before its cast to f32.
                for l in (0..width).step_by(3) {
                    let at = |i: usize, k: usize| match l + k < width {
                        true => columns[i * width + l + k],
                        false => 0.0,
                    };
                    let value = |i| DVec3::new(at(i, 0), at(i, 1), at(i, 2));
                    let v: DVec3 = live.iter().map(|&(i, wi)| value(i) * wi).sum();
                    assert_eq!(weighted_sum(&live, value), v.as_vec3());
                    for k in 0..3.min(width - l) {
                        let what =
                            format!("width {width}, {projectors} projectors, value {}", l + k);
                        assert_eq!(out[l + k].to_bits(), v[k].to_bits(), "{what}");
                    }
                }
            }
        }
    }
}
