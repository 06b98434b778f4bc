//! The `Integrator` trait: the radiance arriving along a camera ray.

use crate::core::error::Result;
use crate::core::geometry::{Ray, RayDifferential};
use crate::core::params::Params;
use crate::render::sampler::PixelSample;
use crate::scene::world::{Intersection, World, PACKET_LANES};
use glam::Vec3;

/// A light transport algorithm plugin.
pub trait Integrator: Send + Sync {
    /// Radiance arriving at the ray's origin from direction `-ray.dir`, given the ray's
    /// nearest surface `hit` (`world.intersect(ray)`; the render loop traces a pixel's camera
    /// rays together and hands each its hit). `diff` is the ray's differential, where the
    /// world's textures filter over footprints ([`World::uses_footprints`]): an integrator
    /// that follows specular bounces may carry it on, as pbrt-v3's Whitted does. Sample
    /// values are drawn from `samples` in a fixed order, so each is fixed by (pixel, index,
    /// dimension).
    fn li_hit(
        &self,
        ray: &Ray,
        diff: Option<&RayDifferential>,
        hit: Option<Intersection<'_>>,
        world: &World,
        samples: &mut PixelSample,
    ) -> Vec3;

    /// Radiance along each of a pixel's camera rays (at most [`crate::scene::world::PACKET_LANES`])
    /// into `out`, their nearest hits found here together ([`World::intersect_packet`]),
    /// given their differentials (`diffs[k]` for ray k; a short list leaves the rest
    /// without). The same as [`Integrator::li_hit`] on each, bit for bit; an integrator may
    /// override it to shade the hits, or trace the samples' next rays, together.
    fn li_packet(
        &self,
        rays: &[Ray],
        diffs: &[Option<RayDifferential>],
        world: &World,
        samples: &mut [PixelSample],
        out: &mut [Vec3],
    ) {
        let mut hits = [None; PACKET_LANES];
        let hits = &mut hits[..rays.len()];
        world.intersect_packet(rays, diffs, hits);
        for k in 0..rays.len() {
            let diff = diffs.get(k).and_then(Option::as_ref);
            out[k] = self.li_hit(&rays[k], diff, hits[k], world, &mut samples[k]);
        }
    }

    /// Radiance along `ray`, its first hit found here (without differentials).
    fn li(&self, ray: &Ray, world: &World, samples: &mut PixelSample) -> Vec3 {
        self.li_hit(ray, None, world.intersect(ray), world, samples)
    }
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
