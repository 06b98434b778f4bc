//! `path`: pbrt-v3's PathIntegrator (src/integrators/path.cpp).
//!
//! A path from the camera, extended by sampling the BSDF at every vertex. Each vertex with a
//! non-delta lobe adds the direct light of one light chosen uniformly (pbrt's
//! UniformSampleOneLight with its `uniform` strategy), estimated by sampling the light and by
//! sampling the BSDF, combined with the power heuristic; delta lights get the light sample
//! alone. Emission met by the path counts only at the camera vertex and after a delta bounce
//! (elsewhere the direct light estimate has it). After three bounces, a path whose throughput
//! is below `rr_threshold` ends with probability max(0.05, 1 − throughput) (Russian roulette).
//!
//! Sample dimensions per vertex, in pbrt-v3's order: the light choice (1D), the light sample
//! (2D) and the BSDF sample of the direct light (2D), where the vertex has a non-delta lobe;
//! then the BSDF sample that extends the path (2D); then the roulette (1D), from the fourth
//! bounce on.

use crate::core::error::Result;
use crate::core::geometry::{Frame, Ray, RayDifferential};
use crate::core::params::Params;
use crate::core::sampling::power_heuristic;
use crate::render::integrator::{Integrator, IntegratorContext};
use crate::render::sampler::PixelSample;
use crate::scene::bsdf::Bsdf;
use crate::scene::light::Light;
use crate::scene::world::{Intersection, World};
use glam::{Vec2, Vec3};

/// Type name in scene files.
pub const NAME: &str = "path";

/// The path tracer.
pub struct Path {
    max_depth: u32,
    rr_threshold: f32,
    skips: IntegratorContext,
}

/// Creates the integrator: `max_depth` (default 5, pbrt's maxdepth) and `rr_threshold`
/// (default 1, pbrt's rrthreshold).
pub fn create(p: &Params, ctx: &IntegratorContext) -> Result<Box<dyn Integrator>> {
    let rr_threshold = p.f32("rr_threshold", 1.0)?;
    if rr_threshold.is_nan() || rr_threshold < 0.0 {
        return Err(p.error("rr_threshold", format!("must be >= 0, found {rr_threshold}")));
    }
    Ok(Box::new(Path {
        max_depth: p.u32("max_depth", 5)?,
        rr_threshold,
        skips: *ctx,
    }))
}

/// A path vertex: the surface met, its shading frame, and the direction back along the path.
struct Vertex<'a> {
    isect: &'a Intersection<'a>,
    bsdf: Bsdf<'a>,
    frame: Frame,
    wo: Vec3,
}

impl Vertex<'_> {
    /// The BSDF at wi (world), with pbrt's reflection test on the geometric normal.
    fn f(&self, wi: Vec3) -> Vec3 {
        let n = self.isect.point.n;
        let reflect = wi.dot(n) * self.wo.dot(n) > 0.0;
        let (wo, wi) = (self.frame.to_local(self.wo), self.frame.to_local(wi));
        self.bsdf.f(wo, wi, reflect)
    }

    fn pdf(&self, wi: Vec3) -> f32 {
        let (wo, wi) = (self.frame.to_local(self.wo), self.frame.to_local(wi));
        self.bsdf.pdf(wo, wi)
    }

    /// pbrt's BSDF::Sample_f, over every lobe or (for direct light) the non-delta ones only.
    fn sample(&self, u: Vec2, with_delta: bool) -> Option<(Vec3, Vec3, f32, bool)> {
        if !with_delta && !self.bsdf.has_glossy_lobe() {
            return None;
        }
        let wo = self.frame.to_local(self.wo);
        let s = self.bsdf.sample_f(wo, u, with_delta, |wi| self.f(self.frame.to_world(wi)))?;
        let wi = self.frame.to_world(s.wi);
        Some((wi, s.f, s.pdf, s.specular))
    }
}

impl Integrator for Path {
    fn li_hit(
        &self,
        ray: &Ray,
        _: Option<&RayDifferential>,
        first: Option<Intersection<'_>>,
        world: &World,
        samples: &mut PixelSample,
    ) -> Vec3 {
        let (mut l, mut beta) = (Vec3::ZERO, Vec3::ONE);
        let (mut ray, mut specular_bounce, mut eta_scale) = (*ray, false, 1.0f32);
        let mut first = Some(first);
        for bounces in 0.. {
            let hit = first.take().unwrap_or_else(|| world.intersect(&ray));
            if bounces == 0 || specular_bounce {
                l += beta
                    * match &hit {
                        Some(isect) => emitted(isect, -ray.dir),
                        None => world.escaped(&ray),
                    };
            }
            let Some(isect) = hit else { break };
            if bounces >= self.max_depth {
                break;
            }
            let bsdf = world.bsdf(&isect);
            let frame = world.shading_frame(&isect, &bsdf);
            let v = Vertex {
                bsdf,
                isect: &isect,
                frame,
                wo: -ray.dir,
            };
            if v.bsdf.has_glossy_lobe() {
                l += beta * self.one_light(&v, world, samples);
            }
            let u = samples.get_2d();
            let Some((wi, f, pdf, specular)) = v.sample(u, true) else {
                break;
            };
            beta *= f * wi.dot(v.isect.ns).abs() / pdf;
            // A path that carries nothing adds nothing further: ending it is exact.
            if beta == Vec3::ZERO {
                break;
            }
            specular_bounce = specular;
            if let (true, Some(eta)) = (specular, v.bsdf.refraction_index()) {
                let into = wi.dot(v.isect.point.n) * v.wo.dot(v.isect.point.n) < 0.0;
                if into {
                    eta_scale *= match v.wo.dot(v.isect.point.n) > 0.0 {
                        true => eta * eta,
                        false => 1.0 / (eta * eta),
                    };
                }
            }
            ray = v.isect.point.spawn(wi);
            let rr = (beta * eta_scale).max_element();
            if rr < self.rr_threshold && bounces > 3 {
                let q = (1.0 - rr).max(0.05);
                if samples.get_1d() < q {
                    break;
                }
                beta /= 1.0 - q;
            }
        }
        l
    }
}

/// Emission of the surface at `isect` toward `w`.
fn emitted(isect: &Intersection, w: Vec3) -> Vec3 {
    (isect.light).map_or(Vec3::ZERO, |light| light.emitted(isect.point.n, w))
}

impl Path {
    /// pbrt's UniformSampleOneLight: one light chosen uniformly, its direct light divided by
    /// the probability of the choice.
    fn one_light(&self, v: &Vertex, world: &World, samples: &mut PixelSample) -> Vec3 {
        let lights = world.lights();
        if lights.is_empty() {
            return Vec3::ZERO;
        }
        let n = lights.len();
        let pick = ((samples.get_1d() * n as f32) as usize).min(n - 1);
        let (u_light, u_scattering) = (samples.get_2d(), samples.get_2d());
        self.direct(v, &lights[pick], world, (u_light, u_scattering)) * n as f32
    }

    /// pbrt's EstimateDirect: a light sample, and for a light with area (not a delta light) a
    /// BSDF sample, each weighted by the power heuristic.
    fn direct(&self, v: &Vertex, light: &Light, world: &World, (ul, us): (Vec2, Vec2)) -> Vec3 {
        let mut ld = Vec3::ZERO;
        if let Some(ls) = light.sample_li(&v.isect.point, ul) {
            let f = v.f(ls.wi) * ls.wi.dot(v.isect.ns).abs();
            let skip = self.skips.skip_shadow_rays && f == Vec3::ZERO;
            if !skip && !world.occluded(&ls.shadow_ray) {
                let weight = match light.is_delta() {
                    true => 1.0,
                    false => power_heuristic(ls.pdf, v.pdf(ls.wi)),
                };
                ld += f * ls.li * weight / ls.pdf;
            }
        }
        if light.is_delta() {
            return ld;
        }
        let Some((wi, f, pdf, specular)) = v.sample(us, false) else {
            return ld;
        };
        let f = f * wi.dot(v.isect.ns).abs();
        if f == Vec3::ZERO || pdf.is_nan() || pdf <= 0.0 {
            return ld;
        }
        let ray = v.isect.point.spawn(wi);
        let hit = world.intersect(&ray);
        let reached = hit.as_ref().filter(|h| h.light.is_some_and(|l| std::ptr::eq(l, light)));
        let li = match (&hit, reached) {
            (None, _) => light.le(wi),
            (Some(_), Some(h)) => emitted(h, -wi),
            (Some(_), None) => return ld,
        };
        let weight = match specular {
            true => 1.0,
            false => {
                let on_light = reached.map(|h| (h.point.p, h.point.n));
                let light_pdf = light.pdf_li(v.isect.point.p, wi, on_light);
                if light_pdf == 0.0 {
                    return ld;
                }
                power_heuristic(pdf, light_pdf)
            }
        };
        ld + f * li * weight / pdf
    }
}
