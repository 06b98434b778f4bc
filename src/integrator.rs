//! The `Integrator` trait: the radiance arriving along a camera ray.

use crate::error::Result;
use crate::geometry::Ray;
use crate::params::Params;
use crate::sampler::{SampleCursor, Sampler};
use crate::world::World;
use glam::Vec3;

/// A light transport algorithm plugin.
pub trait Integrator: Send + Sync {
    /// Radiance arriving at the ray's origin from direction `-ray.dir`. Sample values come
    /// from `sampler` through `cursor`, in a fixed order of dimensions.
    fn li(
        &self,
        ray: &Ray,
        world: &World,
        sampler: &dyn Sampler,
        cursor: &mut SampleCursor,
    ) -> Vec3;
}

/// An integrator constructor as registered in `integrators/mod.rs`.
pub type IntegratorConstructor = fn(&Params) -> Result<Box<dyn Integrator>>;
