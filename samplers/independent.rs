//! `independent`: uniform values hashed from (pixel, sample index, dimension, seed).

use crate::core::error::Result;
use crate::core::params::Params;
use crate::render::sampler::{hashed_value, samples_per_pixel, SampleCursor, Sampler, SamplerContext};
use glam::UVec2;

/// Type name in scene files.
pub const NAME: &str = "independent";

/// Independent uniform samples.
#[derive(Clone)]
pub struct Independent {
    spp: u32,
    seed: u64,
}

/// Creates the sampler: `spp` (default 16), `seed` (default 0).
pub fn create(p: &Params, ctx: &SamplerContext) -> Result<Box<dyn Sampler>> {
    Ok(Box::new(Independent {
        spp: samples_per_pixel(p, ctx, 16)?,
        seed: p.u32("seed", 0)? as u64,
    }))
}

impl Sampler for Independent {
    fn samples_per_pixel(&self) -> u32 {
        self.spp
    }

    fn for_resolution(&self, _: UVec2) -> Box<dyn Sampler> {
        Box::new(self.clone())
    }

    fn get_1d(&self, c: &mut SampleCursor) -> f32 {
        let dim = c.take(1);
        hashed_value(c, dim, self.seed)
    }
}
