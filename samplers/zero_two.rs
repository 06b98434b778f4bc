//! `02sequence`: pbrt-v3's (0, 2)-sequence sampler. Each pixel's samples of a dimension (or
//! pair of dimensions) are the first N points of the van der Corput sequence (in 2D: with
//! Sobol's second dimension, together a (0, 2)-sequence), randomly digit-scrambled and
//! shuffled per (pixel, dimension) so that dimensions do not correlate. N must be a power of
//! two; the points then form a (0, m, 2)-net: every 2^-a × 2^-b box with 2^(a+b) = N holds
//! exactly one.
//!
//! As pbrt-v3's ZeroTwoSequenceSampler, with other random numbers (scrambles and shuffles are
//! hashed from pixel, dimension and `seed`, not drawn from pbrt's RNG), and every dimension
//! taken from the sequence (pbrt-v3 switches to uniform random numbers after its first 4).

use crate::core::error::Result;
use crate::core::params::Params;
use crate::render::sampler::{
    hash, permute, samples_per_pixel, SampleCursor, Sampler, SamplerContext, ONE_MINUS_EPSILON,
};
use glam::{UVec2, Vec2};

/// Type name in scene files.
pub const NAME: &str = "02sequence";

/// Scrambled, shuffled (0, 2)-sequence samples.
#[derive(Clone)]
pub struct ZeroTwo {
    spp: u32,
    seed: u64,
}

/// Creates the sampler: `spp` (default 16, a power of two), `seed` (default 0).
pub fn create(p: &Params, ctx: &SamplerContext) -> Result<Box<dyn Sampler>> {
    let spp = samples_per_pixel(p, ctx, 16)?;
    if !spp.is_power_of_two() {
        return Err(p.error(
            "spp",
            format!("the (0, 2)-sequence takes a power of two samples per pixel, found {spp}"),
        ));
    }
    Ok(Box::new(ZeroTwo {
        spp,
        seed: p.u32("seed", 0)? as u64,
    }))
}

/// Sobol's second dimension: the bits of i times its generator matrix (column j is
/// v_j = v_{j-1} ^ (v_{j-1} >> 1), v_0 = 2^31).
fn sobol_second(mut i: u32) -> u32 {
    let (mut v, mut out) = (1u32 << 31, 0u32);
    while i != 0 {
        if i & 1 != 0 {
            out ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    out
}

/// A 32-bit fixed-point fraction as a float below 1.
fn unit(bits: u32) -> f32 {
    (bits as f32 * (1.0 / 4294967296.0)).min(ONE_MINUS_EPSILON)
}

impl ZeroTwo {
    /// The sample's point index in the dimension's shuffled order, and the dimension's two
    /// scrambles.
    fn point(&self, c: &SampleCursor, dim: u32) -> (u32, u32, u32) {
        let (x, y) = (c.pixel().x as u64, c.pixel().y as u64);
        let h = hash(&[self.seed, x, y, dim as u64]);
        let i = permute(c.index() % self.spp, self.spp, h as u32);
        (i, (h >> 32) as u32, hash(&[h, 1]) as u32)
    }
}

impl Sampler for ZeroTwo {
    fn samples_per_pixel(&self) -> u32 {
        self.spp
    }

    fn for_resolution(&self, _: UVec2) -> Box<dyn Sampler> {
        Box::new(self.clone())
    }

    fn get_1d(&self, c: &mut SampleCursor) -> f32 {
        let dim = c.take(1);
        let (i, s, _) = self.point(c, dim);
        unit(i.reverse_bits() ^ s)
    }

    fn get_2d(&self, c: &mut SampleCursor) -> Vec2 {
        let dim = c.take(2);
        let (i, s0, s1) = self.point(c, dim);
        Vec2::new(unit(i.reverse_bits() ^ s0), unit(sobol_second(i) ^ s1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_pixels_points_form_a_0_m_2_net() {
        let s = ZeroTwo { spp: 16, seed: 3 };
        for pixel in [UVec2::new(0, 0), UVec2::new(17, 5), UVec2::new(1000, 999)] {
            for dim in [0u32, 2, 7] {
                let pts: Vec<Vec2> = (0..16)
                    .map(|i| {
                        let mut c = SampleCursor::new(pixel, i, 0);
                        c.take(dim);
                        s.get_2d(&mut c)
                    })
                    .collect();
                // Every elementary box of area 1/16 holds exactly one point.
                for a in 0..=4 {
                    let (nx, ny) = (1u32 << a, 1u32 << (4 - a));
                    let mut seen = vec![0; 16];
                    for p in &pts {
                        let (bx, by) = ((p.x * nx as f32) as u32, (p.y * ny as f32) as u32);
                        seen[(bx * ny + by) as usize] += 1;
                    }
                    assert!(seen.iter().all(|&n| n == 1), "{pixel} dim {dim}, {nx}x{ny}: {seen:?}");
                }
                // 1D: one value per stratum of 1/16.
                let mut strata = vec![0; 16];
                for i in 0..16 {
                    let mut c = SampleCursor::new(pixel, i, 0);
                    c.take(dim);
                    strata[(s.get_1d(&mut c) * 16.0) as usize] += 1;
                }
                assert!(strata.iter().all(|&n| n == 1), "{strata:?}");
            }
        }
    }

    #[test]
    fn pixels_and_dimensions_get_their_own_scrambles() {
        let s = ZeroTwo { spp: 8, seed: 0 };
        let first = |pixel: UVec2, dim: u32| {
            let mut c = SampleCursor::new(pixel, 0, 0);
            c.take(dim);
            s.get_2d(&mut c)
        };
        let a = first(UVec2::new(1, 1), 0);
        assert_ne!(a, first(UVec2::new(2, 1), 0));
        assert_ne!(a, first(UVec2::new(1, 1), 2));
        assert_eq!(a, first(UVec2::new(1, 1), 0));
    }
}
