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

/// What every integrator is made with besides its own parameters: the command line's
/// switches for its skips (exact; off only to measure what they save).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IntegratorContext {
    /// No shadow ray toward a light sample that carries no radiance or meets a zero BSDF.
    pub skip_shadow_rays: bool,
    /// No specular lobes sampled (nor their sample dimensions drawn) in a scene without
    /// specular materials.
    pub skip_specular: bool,
}

impl Default for IntegratorContext {
    fn default() -> Self {
        IntegratorContext {
            skip_shadow_rays: true,
            skip_specular: true,
        }
    }
}

/// An integrator constructor as registered in `integrators/mod.rs`.
pub type IntegratorConstructor = fn(&Params, &IntegratorContext) -> Result<Box<dyn Integrator>>;
