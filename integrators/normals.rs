//! `normals`: shows the shading normal at the first hit as a colour (n · 0.5 + 0.5), black
//! where the ray escapes. A small second integrator, registered like any other.

use crate::core::error::Result;
use crate::core::geometry::{Ray, RayDifferential};
use crate::render::integrator::{Integrator, IntegratorContext};
use crate::core::params::Params;
use crate::render::sampler::PixelSample;
use crate::scene::world::{Intersection, World};
use glam::Vec3;

/// Type name in scene files.
pub const NAME: &str = "normals";

/// The normals integrator.
pub struct Normals;

/// Creates the integrator; it takes no parameters.
pub fn create(_p: &Params, _: &IntegratorContext) -> Result<Box<dyn Integrator>> {
    Ok(Box::new(Normals))
}

impl Integrator for Normals {
    fn li_hit(
        &self,
        _: &Ray,
        _: Option<&RayDifferential>,
        hit: Option<Intersection<'_>>,
        _: &World,
        _: &mut PixelSample,
    ) -> Vec3 {
        hit.map_or(Vec3::ZERO, |isect| isect.ns * 0.5 + 0.5)
    }
}
