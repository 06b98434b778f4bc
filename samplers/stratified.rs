//! `stratified`: jittered strata in every dimension, strata shuffled independently per
//! (pixel, dimension) so dimensions do not correlate.

use crate::core::error::Result;
use crate::core::params::Params;
use crate::render::sampler::{
    hash, permute, samples_per_pixel, unit_f32, SampleCursor, Sampler, SamplerContext,
};
use glam::{UVec2, Vec2};

/// Type name in scene files.
pub const NAME: &str = "stratified";

/// Jittered stratified samples: N strata in 1D, an nx × ny grid (nx·ny = N) in 2D.
#[derive(Clone)]
pub struct Stratified {
    spp: u32,
    nx: u32,
    jitter: bool,
    seed: u64,
}

/// Creates the sampler: `spp` (default 16) or `grid` [nx, ny] (pbrt's xsamples, ysamples:
/// spp = nx·ny, the 2D strata an nx × ny grid), `jitter` (default true), `seed` (default 0).
/// Without a grid, or where `--spp` replaces the count, the 2D grid is the most square one.
pub fn create(p: &Params, ctx: &SamplerContext) -> Result<Box<dyn Sampler>> {
    let grid = match p.opt_numbers("grid")? {
        None => None,
        Some(v) => match v[..] {
            [x, y] if x >= 1.0 && y >= 1.0 && x.fract() == 0.0 && y.fract() == 0.0 => {
                if p.get("spp").is_some() {
                    return Err(p.error("grid", "give `spp` or `grid`, not both"));
                }
                Some((x as u32, y as u32))
            }
            _ => return Err(p.error("grid", "expected [nx, ny], whole numbers >= 1")),
        },
    };
    let spp = match (grid, ctx.spp_override) {
        (Some((x, y)), None) => x * y,
        _ => samples_per_pixel(p, ctx, 16)?,
    };
    let nx = match (grid, ctx.spp_override) {
        (Some((x, _)), None) => x,
        // The most square grid with exactly spp cells.
        _ => (1..=spp).filter(|d| spp % d == 0 && d * d <= spp).max().unwrap_or(1),
    };
    Ok(Box::new(Stratified {
        spp,
        nx,
        jitter: p.bool("jitter", true)?,
        seed: p.u32("seed", 0)? as u64,
    }))
}

impl Stratified {
    fn words(&self, c: &SampleCursor, dim: u32) -> [u64; 4] {
        [self.seed, c.pixel().x as u64, c.pixel().y as u64, dim as u64]
    }

    fn stratum(&self, c: &SampleCursor, dim: u32) -> u32 {
        permute(c.index() % self.spp, self.spp, hash(&self.words(c, dim)) as u32)
    }

    fn jitter(&self, c: &SampleCursor, dim: u32, axis: u64) -> f32 {
        if !self.jitter {
            return 0.5;
        }
        let [a, b, d, e] = self.words(c, dim);
        unit_f32(hash(&[a, b, d, e, c.index() as u64, axis]))
    }
}

impl Sampler for Stratified {
    fn samples_per_pixel(&self) -> u32 {
        self.spp
    }

    fn for_resolution(&self, _: UVec2) -> Box<dyn Sampler> {
        Box::new(self.clone())
    }

    fn get_1d(&self, c: &mut SampleCursor) -> f32 {
        let dim = c.take(1);
        let s = self.stratum(c, dim);
        ((s as f32 + self.jitter(c, dim, 0)) / self.spp as f32).min(crate::render::sampler::ONE_MINUS_EPSILON)
    }

    fn get_2d(&self, c: &mut SampleCursor) -> Vec2 {
        let dim = c.take(2);
        let s = self.stratum(c, dim);
        let ny = self.spp / self.nx;
        let (sx, sy) = (s % self.nx, s / self.nx);
        Vec2::new(
            (sx as f32 + self.jitter(c, dim, 0)) / self.nx as f32,
            (sy as f32 + self.jitter(c, dim, 1)) / ny as f32,
        )
        .min(Vec2::splat(crate::render::sampler::ONE_MINUS_EPSILON))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_permutation() {
        for n in [1u32, 2, 7, 16, 100] {
            let mut seen: Vec<u32> = (0..n).map(|i| permute(i, n, 12345)).collect();
            seen.sort_unstable();
            assert_eq!(seen, (0..n).collect::<Vec<_>>());
        }
    }
}
