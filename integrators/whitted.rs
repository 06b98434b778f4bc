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
use crate::scene::world::{Intersection, World, PACKET_LANES};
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
    fn li_hit(
        &self,
        ray: &Ray,
        hit: Option<Intersection<'_>>,
        world: &World,
        samples: &mut PixelSample,
    ) -> Vec3 {
        self.li_depth(ray, hit, world, samples, 0)
    }

    /// Camera rays' shadow rays are traced together: every sample's light samples are drawn
    /// first, their shadow rays traced in packets, then each sample's specular lobes. Each
    /// sample draws its dimensions and sums its terms in the order [`Whitted::li_depth`] does.
    fn li_packet(
        &self,
        rays: &[Ray],
        hits: &[Option<Intersection<'_>>],
        world: &World,
        samples: &mut [PixelSample],
        out: &mut [Vec3],
    ) {
        // Each unshadowed contribution: its sample, its value, its shadow ray.
        let mut pending: Vec<(usize, Vec3)> = Vec::with_capacity(rays.len());
        let mut shadow_rays: Vec<Ray> = Vec::with_capacity(rays.len());
        let mut at: Vec<Option<Shading>> = Vec::with_capacity(rays.len());
        for (k, (ray, hit)) in rays.iter().zip(hits).enumerate() {
            at.push(hit.as_ref().map(|isect| Shading::new(isect, ray)));
            out[k] = match (hit, &at[k]) {
                (Some(isect), Some(sh)) => {
                    self.direct(isect, sh, world, &mut samples[k], |c, shadow| {
                        pending.push((k, c));
                        shadow_rays.push(*shadow);
                    });
                    emitted(isect, sh)
                }
                _ => world.escaped(ray),
            };
        }
        for (rays, pending) in shadow_rays
            .chunks(PACKET_LANES)
            .zip(pending.chunks(PACKET_LANES))
        {
            let mut blocked = [false; PACKET_LANES];
            world.occluded_packet(rays, &mut blocked[..rays.len()]);
            for (&(k, c), b) in pending.iter().zip(blocked) {
                if !b {
                    out[k] += c;
                }
            }
        }
        for (k, hit) in hits.iter().enumerate() {
            if let (Some(isect), Some(sh)) = (hit, &at[k]) {
                self.specular_lobes(isect, sh, world, &mut samples[k], 0, &mut out[k]);
            }
        }
    }
}

/// What shading a hit needs of the ray: the outgoing direction, in world and local frame.
struct Shading {
    wo: Vec3,
    frame: Frame,
    wo_local: Vec3,
}

impl Shading {
    fn new(isect: &Intersection, ray: &Ray) -> Self {
        let wo = -ray.dir;
        let frame = Frame::from_normal(isect.ns);
        let wo_local = frame.to_local(wo);
        Shading {
            wo,
            frame,
            wo_local,
        }
    }
}

/// The surface's own emission toward the ray.
fn emitted(isect: &Intersection, sh: &Shading) -> Vec3 {
    isect
        .light
        .map_or(Vec3::ZERO, |light| light.emitted(isect.point.n, sh.wo))
}

impl Whitted {
    fn li_depth(
        &self,
        ray: &Ray,
        hit: Option<Intersection<'_>>,
        world: &World,
        samples: &mut PixelSample,
        depth: u32,
    ) -> Vec3 {
        let Some(isect) = hit else {
            return world.escaped(ray);
        };
        let sh = Shading::new(&isect, ray);
        let mut l = emitted(&isect, &sh);
        self.direct(&isect, &sh, world, samples, |c, shadow| {
            if !world.occluded(shadow) {
                l += c;
            }
        });
        self.specular_lobes(&isect, &sh, world, samples, depth, &mut l);
        l
    }

    /// One sample of every light, in order: `unshadowed` receives each contribution that
    /// counts if its shadow ray is not blocked, with that ray.
    fn direct(
        &self,
        isect: &Intersection,
        sh: &Shading,
        world: &World,
        samples: &mut PixelSample,
        mut unshadowed: impl FnMut(Vec3, &Ray),
    ) {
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
            let reflect = ls.wi.dot(isect.point.n) * sh.wo.dot(isect.point.n) > 0.0;
            let f = isect
                .material
                .f(sh.wo_local, sh.frame.to_local(ls.wi), reflect);
            // No shadow ray where the light cannot contribute (with the skip off, the ray is
            // traced and its zero contribution added, to measure what the skip saves).
            if self.skips.skip_shadow_rays && (f == Vec3::ZERO || ls.li == Vec3::ZERO) {
                continue;
            }
            unshadowed(f * ls.li * ls.wi.dot(isect.ns).abs() / ls.pdf, &ls.shadow_ray);
        }
    }

    /// Adds the specular reflection and transmission, recursing while depth + 1 < max_depth.
    fn specular_lobes(
        &self,
        isect: &Intersection,
        sh: &Shading,
        world: &World,
        samples: &mut PixelSample,
        depth: u32,
        l: &mut Vec3,
    ) {
        // Without specular materials no lobe can be sampled: skipping them (and their sample
        // dimensions, which nothing after them uses) leaves every pixel as it was.
        let no_lobes = self.skips.skip_specular && !world.has_specular();
        if depth + 1 < self.max_depth && !no_lobes {
            let reflected = isect.material.sample_specular_reflection(sh.wo_local);
            *l += self.specular(reflected, isect, &sh.frame, world, samples, depth);
            let transmitted = isect.material.sample_specular_transmission(sh.wo_local);
            *l += self.specular(transmitted, isect, &sh.frame, world, samples, depth);
        }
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
        s.f * self.li_depth(&next, world.intersect(&next), world, samples, depth + 1) * cos
    }
}
