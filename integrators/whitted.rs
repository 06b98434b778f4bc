//! `whitted`: pbrt-v3's WhittedIntegrator (src/integrators/whitted.cpp).
//!
//! At each hit: the surface's own emission, one sample of every light through the BSDF with a
//! shadow ray, and, while depth + 1 < max_depth, recursion into the specular reflection and
//! transmission lobes. A ray that escapes returns the environment's radiance.

use crate::core::error::Result;
use crate::core::geometry::{Frame, Ray};
use crate::render::integrator::{Integrator, IntegratorContext};
use crate::scene::material::SpecularSample;
use crate::core::params::Params;
use crate::render::sampler::PixelSample;
use crate::scene::world::{Intersection, World};
use glam::Vec3;

/// Type name in scene files.
pub const NAME: &str = "whitted";

/// The Whitted integrator.
pub struct Whitted {
    max_depth: u32,
    skips: IntegratorContext,
}

/// Creates the integrator: `max_depth` (default 5, as pbrt's maxdepth).
pub fn create(p: &Params, ctx: &IntegratorContext) -> Result<Box<dyn Integrator>> {
    Ok(Box::new(Whitted {
        max_depth: p.u32("max_depth", 5)?,
        skips: *ctx,
    }))
}

impl Integrator for Whitted {
    fn li(&self, ray: &Ray, world: &World, samples: &mut PixelSample) -> Vec3 {
        self.li_depth(ray, world, samples, 0)
    }
}

impl Whitted {
    fn li_depth(&self, ray: &Ray, world: &World, samples: &mut PixelSample, depth: u32) -> Vec3 {
        let Some(isect) = world.intersect(ray) else {
            return world.escaped(ray);
        };
        let wo = -ray.dir;
        let frame = Frame::from_normal(isect.ns);
        let wo_local = frame.to_local(wo);
        let mut l = isect
            .light
            .map_or(Vec3::ZERO, |light| light.emitted(isect.point.n, wo));
        for light in world.lights() {
            let u = samples.get_2d();
            let Some(ls) = light.sample_li(&isect.point, u) else {
                continue;
            };
            // A zero (or NaN) pdf sample carries nothing.
            let positive_pdf = ls.pdf > 0.0;
            if !positive_pdf {
                continue;
            }
            let reflect = ls.wi.dot(isect.point.n) * wo.dot(isect.point.n) > 0.0;
            let f = isect.material.f(wo_local, frame.to_local(ls.wi), reflect);
            // No shadow ray where the light cannot contribute (with the skip off, the ray is
            // traced and its zero contribution added, to measure what the skip saves).
            if self.skips.skip_shadow_rays && (f == Vec3::ZERO || ls.li == Vec3::ZERO) {
                continue;
            }
            if !world.occluded(&ls.shadow_ray) {
                l += f * ls.li * ls.wi.dot(isect.ns).abs() / ls.pdf;
            }
        }
        // Without specular materials no lobe can be sampled: skipping them (and their sample
        // dimensions, which nothing after them uses) leaves every pixel as it was.
        let no_lobes = self.skips.skip_specular && !world.has_specular();
        if depth + 1 < self.max_depth && !no_lobes {
            let reflected = isect.material.sample_specular_reflection(wo_local);
            l += self.specular(reflected, &isect, &frame, world, samples, depth);
            let transmitted = isect.material.sample_specular_transmission(wo_local);
            l += self.specular(transmitted, &isect, &frame, world, samples, depth);
        }
        l
    }

    /// pbrt's SpecularReflect / SpecularTransmit: f · Li · |cos| / pdf along the sampled lobe.
    /// Takes one 2D sample either way, as pbrt's BSDF::Sample_f does.
    fn specular(
        &self,
        sample: Option<SpecularSample>,
        isect: &Intersection,
        frame: &Frame,
        world: &World,
        samples: &mut PixelSample,
        depth: u32,
    ) -> Vec3 {
        let _ = samples.get_2d();
        let Some(s) = sample else {
            return Vec3::ZERO;
        };
        let wi = frame.to_world(s.wi);
        let cos = wi.dot(isect.ns).abs();
        if cos == 0.0 {
            return Vec3::ZERO;
        }
        let next = isect.point.spawn(wi);
        s.f * self.li_depth(&next, world, samples, depth + 1) * cos
    }
}
