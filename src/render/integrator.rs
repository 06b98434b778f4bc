//! The `Integrator` trait: the radiance arriving along a camera ray.

use crate::core::error::Result;
use crate::core::geometry::Ray;
use crate::core::params::Params;
use crate::render::sampler::PixelSample;
use crate::scene::world::World;
use glam::Vec3;

/// A light transport algorithm plugin.
pub trait Integrator: Send + Sync {
    /// Radiance arriving at the ray's origin from direction `-ray.dir`. Sample values are
    /// drawn from `samples` in a fixed order, so each is fixed by (pixel, index, dimension).
    fn li(&self, ray: &Ray, world: &World, samples: &mut PixelSample) -> Vec3;
}

/// An integrator constructor as registered in `integrators/mod.rs`.
pub type IntegratorConstructor = fn(&Params) -> Result<Box<dyn Integrator>>;
