//! `whitted`: pbrt-v3's WhittedIntegrator (src/integrators/whitted.cpp).
//!
//! At each hit: the surface's own emission, one sample of every light through the BSDF with a
//! shadow ray, and, while depth + 1 < max_depth, recursion into the specular reflection and
//! transmission lobes. A ray that escapes returns the environment's radiance.

use crate::core::error::Result;
use crate::core::geometry::{Frame, Ray, RayDifferential};
use crate::render::integrator::{Integrator, IntegratorContext};
use crate::scene::bsdf::Bsdf;
use crate::scene::light::Light;
use crate::scene::material::SpecularSample;
use crate::core::params::Params;
use crate::render::sampler::PixelSample;
use crate::core::lanes::V8;
use crate::scene::hit_lanes::HitLanes;
use crate::scene::lobe_lanes::f_lanes;
use crate::scene::material::Material;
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
        diff: Option<&RayDifferential>,
        hit: Option<Intersection<'_>>,
        world: &World,
        samples: &mut PixelSample,
    ) -> Vec3 {
        self.li_depth(&Traced { ray, diff, depth: 0 }, hit, world, samples)
    }

    /// Camera rays' hits are shaded together: where every hit is on a plain triangle
    /// ([`crate::scene::hit_lanes`]) and every light is distant, in lanes
    /// ([`Whitted::direct_in_lanes`]); otherwise light by light, every sample's light sample
    /// drawn and the shadow rays traced as one packet, then each sample's specular lobes.
    /// Each sample draws its dimensions and sums its terms in the order
    /// [`Whitted::li_depth`] does.
    fn li_packet(
        &self,
        rays: &[Ray],
        diffs: &[Option<RayDifferential>],
        world: &World,
        samples: &mut [PixelSample],
        out: &mut [Vec3],
    ) {
        let mut traced = [None; PACKET_LANES];
        let traced = &mut traced[..rays.len()];
        world.trace_packet(rays, traced);
        if world.only_distant_lights() && !self.follows_specular(0, world) {
            let shade = |lanes: &HitLanes| self.direct_in_lanes(rays, lanes, world, samples, out);
            if world.plain_hit_lanes(rays, traced, shade).is_some() {
                return;
            }
        }
        let mut hits = [None; PACKET_LANES];
        let hits = &mut hits[..rays.len()];
        world.intersections(rays, diffs, traced, hits);
        let hits = &*hits;
        let mut at: [Option<Shading>; PACKET_LANES] = std::array::from_fn(|_| None);
        for (k, (ray, hit)) in rays.iter().zip(hits).enumerate() {
            at[k] = hit.as_ref().map(|isect| Shading::new(isect, ray, world));
            out[k] = match (hit, &at[k]) {
                (Some(isect), Some(sh)) => emitted(isect, sh),
                _ => world.escaped(ray),
            };
        }
        // Light by light, the samples' shadow rays toward it as one packet.
        for light in world.lights() {
            let mut shadows = Shadows::default();
            for (k, hit) in hits.iter().enumerate() {
                let (Some(isect), Some(sh)) = (hit, &at[k]) else {
                    continue;
                };
                if let Some((c, shadow)) = self.light_term(light, isect, sh, &mut samples[k]) {
                    shadows.push(k, c, shadow);
                }
            }
            shadows.add_unoccluded(world, out);
        }
        if !self.follows_specular(0, world) {
            return;
        }
        for (k, hit) in hits.iter().enumerate() {
            if let (Some(isect), Some(sh)) = (hit, &at[k]) {
                let diff = diffs.get(k).and_then(Option::as_ref);
                let traced = Traced {
                    ray: &rays[k],
                    diff,
                    depth: 0,
                };
                self.specular_lobes(isect, sh, &traced, world, &mut samples[k], &mut out[k]);
            }
        }
    }
}

/// One light's terms of a packet's samples and the shadow rays that decide them, traced
/// together.
struct Shadows {
    n: usize,
    lanes: [usize; PACKET_LANES],
    terms: [Vec3; PACKET_LANES],
    rays: [Ray; PACKET_LANES],
}

impl Default for Shadows {
    fn default() -> Self {
        Shadows {
            n: 0,
            lanes: [0; PACKET_LANES],
            terms: [Vec3::ZERO; PACKET_LANES],
            // Placeholders, overwritten before they are traced (no normalization needed).
            rays: [Ray {
                origin: Vec3::ZERO,
                dir: Vec3::Z,
                t_max: f32::INFINITY,
            }; PACKET_LANES],
        }
    }
}

impl Shadows {
    /// Sample `lane`'s term `c`, counted unless `ray` is blocked.
    fn push(&mut self, lane: usize, c: Vec3, ray: Ray) {
        let n = self.n;
        (self.lanes[n], self.terms[n], self.rays[n]) = (lane, c, ray);
        self.n += 1;
    }

    /// Traces the shadow rays as one packet and adds each unblocked term to its sample.
    fn add_unoccluded(&self, world: &World, out: &mut [Vec3]) {
        let n = self.n;
        let mut blocked = [false; PACKET_LANES];
        world.occluded_packet(&self.rays[..n], &mut blocked[..n]);
        for i in 0..n {
            if !blocked[i] {
                out[self.lanes[i]] += self.terms[i];
            }
        }
    }
}

/// A ray being followed: its differential where footprints are made, and how many specular
/// bounces led to it.
struct Traced<'r> {
    ray: &'r Ray,
    diff: Option<&'r RayDifferential>,
    depth: u32,
}

/// What shading a hit needs: the outgoing direction, in world and local frame, and the BSDF.
struct Shading<'a> {
    wo: Vec3,
    frame: Frame,
    wo_local: Vec3,
    bsdf: Bsdf<'a>,
}

impl<'a> Shading<'a> {
    fn new(isect: &'a Intersection, ray: &Ray, world: &World) -> Self {
        let wo = -ray.dir;
        let bsdf = world.bsdf(isect);
        let frame = world.shading_frame(isect, &bsdf);
        let wo_local = frame.to_local(wo);
        Shading {
            wo,
            frame,
            wo_local,
            bsdf,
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
    /// [`Whitted::li_packet`] where every hit is on a plain triangle, every light is
    /// distant and no specular lobe is followed: each lane's terms as
    /// [`Whitted::light_term`] makes them, bit for bit, the lanes' geometry made together.
    fn direct_in_lanes(
        &self,
        rays: &[Ray],
        lanes: &HitLanes,
        world: &World,
        samples: &mut [PixelSample],
        out: &mut [Vec3],
    ) {
        #[cfg(target_arch = "x86_64")]
        if crate::core::cpu::has_avx2() {
            // SAFETY: the processor has AVX2.
            return unsafe { self.direct_in_lanes_avx2(rays, lanes, world, samples, out) };
        }
        self.direct_in_lanes_in(rays, lanes, world, samples, out)
    }

    /// [`Whitted::direct_in_lanes`] in AVX2 registers: the same operations.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn direct_in_lanes_avx2(
        &self,
        rays: &[Ray],
        lanes: &HitLanes,
        world: &World,
        samples: &mut [PixelSample],
        out: &mut [Vec3],
    ) {
        self.direct_in_lanes_in(rays, lanes, world, samples, out)
    }

    #[inline(always)]
    fn direct_in_lanes_in(
        &self,
        rays: &[Ray],
        lanes: &HitLanes,
        world: &World,
        samples: &mut [PixelSample],
        out: &mut [Vec3],
    ) {
        // A plain surface emits nothing; a ray that hit none takes the environment's light.
        out.fill(Vec3::ZERO);
        for (k, ray) in rays.iter().enumerate() {
            if lanes.material[k].is_none() {
                out[k] = world.escaped(ray);
            }
        }
        let wo_local = lanes.to_local(lanes.wo);
        let wo_n = lanes.wo.dot(lanes.n);
        for light in world.lights() {
            let &Light::Distant { to_light, radiance } = light else {
                unreachable!("only distant lights come here");
            };
            let wi = V8::splat(to_light);
            let wi_local = lanes.to_local(wi);
            let reflect = (wi.dot(lanes.n) * wo_n).0.map(|c| c > 0.0);
            let cos = wi.dot(lanes.ns).abs();
            // The shadow ray's direction as `Ray::new` normalizes it.
            let dir = to_light.normalize();
            let origins = lanes.offset_origins(to_light);
            // Where every hit has one material, its BSDF in lanes if it has that form.
            let fs = match one_material(&lanes.material[..rays.len()]) {
                Some(m) => f_lanes(m, wo_local, wi_local, reflect),
                None => None,
            };
            // Each lane's term, counted unless its shadow ray (from `origins` along `dir`)
            // is blocked.
            let (mut live, mut terms) = (0u8, [Vec3::ZERO; PACKET_LANES]);
            for (k, material) in lanes.material.iter().enumerate().take(rays.len()) {
                let Some(material) = material else {
                    continue;
                };
                // A distant light's sample does not read its 2D value.
                samples[k].skip(2);
                // `Light::sample_li`: a black light's sample carries nothing.
                if radiance == Vec3::ZERO {
                    continue;
                }
                let f = match &fs {
                    Some(fs) => fs[k],
                    None => material.f(wo_local.lane(k), wi_local.lane(k), reflect[k]),
                };
                if self.skips.skip_shadow_rays && f == Vec3::ZERO {
                    continue;
                }
                let pdf = 1.0;
                terms[k] = f * radiance * cos.0[k] / pdf;
                live |= 1 << k;
            }
            let blocked = world.occluded_lanes(&origins, dir, live);
            for (k, term) in terms.iter().enumerate() {
                if live & !blocked & (1 << k) != 0 {
                    out[k] += *term;
                }
            }
        }
    }

    fn li_depth(
        &self,
        traced: &Traced,
        hit: Option<Intersection<'_>>,
        world: &World,
        samples: &mut PixelSample,
    ) -> Vec3 {
        let Some(isect) = hit else {
            return world.escaped(traced.ray);
        };
        let sh = Shading::new(&isect, traced.ray, world);
        let mut l = emitted(&isect, &sh);
        self.direct(&isect, &sh, world, samples, |c, shadow| {
            if !world.occluded(shadow) {
                l += c;
            }
        });
        self.specular_lobes(&isect, &sh, traced, world, samples, &mut l);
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
            if let Some((c, shadow)) = self.light_term(light, isect, sh, samples) {
                unshadowed(c, &shadow);
            }
        }
    }

    /// One sample of `light` (one 2D sample drawn): its contribution if unshadowed, and the
    /// shadow ray that decides; none where the sample carries nothing.
    fn light_term(
        &self,
        light: &Light,
        isect: &Intersection,
        sh: &Shading,
        samples: &mut PixelSample,
    ) -> Option<(Vec3, Ray)> {
        let u = samples.get_2d();
        let ls = light.sample_li(&isect.point, u)?;
        // A zero (or NaN) pdf sample carries nothing.
        let positive_pdf = ls.pdf > 0.0;
        if !positive_pdf {
            return None;
        }
        let reflect = ls.wi.dot(isect.point.n) * sh.wo.dot(isect.point.n) > 0.0;
        let f = sh.bsdf.f(sh.wo_local, sh.frame.to_local(ls.wi), reflect);
        // No shadow ray where the light cannot contribute (with the skip off, the ray is
        // traced and its zero contribution added, to measure what the skip saves).
        if self.skips.skip_shadow_rays && (f == Vec3::ZERO || ls.li == Vec3::ZERO) {
            return None;
        }
        let c = f * ls.li * ls.wi.dot(isect.ns).abs() / ls.pdf;
        Some((c, ls.shadow_ray))
    }

    /// Whether a hit at `depth` samples its specular lobes: while depth + 1 < max_depth, and
    /// in a world with specular materials. Without them no lobe can be sampled: skipping them
    /// (and their sample dimensions, which nothing after them uses) leaves every pixel as it
    /// was.
    fn follows_specular(&self, depth: u32, world: &World) -> bool {
        let no_lobes = self.skips.skip_specular && !world.has_specular();
        depth + 1 < self.max_depth && !no_lobes
    }

    /// Adds the specular reflection and transmission to `l`, recursing while depth + 1 <
    /// max_depth.
    fn specular_lobes(
        &self,
        isect: &Intersection,
        sh: &Shading,
        traced: &Traced,
        world: &World,
        samples: &mut PixelSample,
        l: &mut Vec3,
    ) {
        if !self.follows_specular(traced.depth, world) {
            return;
        }
        // One 2D sample per lobe kind either way, as pbrt's BSDF::Sample_f takes it.
        let u = samples.get_2d();
        let reflected = sh.bsdf.sample_specular_reflection(sh.wo_local, u);
        let lobe = reflected.map(|s| (s, Bounce::Reflect));
        *l += self.specular(lobe, isect, sh, traced, world, samples);
        let u = samples.get_2d();
        let transmitted = sh.bsdf.sample_specular_transmission(sh.wo_local, u);
        let eta = sh.bsdf.refraction_index().unwrap_or(1.0);
        let lobe = transmitted.map(|s| (s, Bounce::Transmit { eta }));
        *l += self.specular(lobe, isect, sh, traced, world, samples);
    }

    /// pbrt's SpecularReflect / SpecularTransmit: f · Li · |cos| / pdf along the sampled lobe,
    /// the bounced ray carrying differentials where the traced one does.
    fn specular(
        &self,
        lobe: Option<(SpecularSample, Bounce)>,
        isect: &Intersection,
        sh: &Shading,
        traced: &Traced,
        world: &World,
        samples: &mut PixelSample,
    ) -> Vec3 {
        let Some((s, bounce)) = lobe else {
            return Vec3::ZERO;
        };
        let wi = sh.frame.to_world(s.wi);
        let cos = wi.dot(isect.ns).abs();
        if cos == 0.0 {
            return Vec3::ZERO;
        }
        let next = isect.point.spawn(wi);
        let diff = traced.diff.map(|d| {
            let dn = world.normal_changes(isect, traced.ray);
            bounce.differential(d, isect, dn, sh.wo, wi)
        });
        let hit = world.intersect_differential(&next, diff.as_ref());
        let traced = Traced {
            ray: &next,
            diff: diff.as_ref(),
            depth: traced.depth + 1,
        };
        s.f * self.li_depth(&traced, hit, world, samples) * cos
    }
}

/// Which way a specular lobe sends the ray.
#[derive(Clone, Copy)]
enum Bounce {
    Reflect,
    /// Through a surface whose BSDF has index of refraction `eta` (pbrt-v3's `BSDF::eta`).
    Transmit { eta: f32 },
}

impl Bounce {
    /// pbrt-v3's differentials of the bounced ray: origins moved by the hit's footprint, and
    /// directions by how wo and the shading normal (`dn`: ∂n/∂x, ∂n/∂y) change across the
    /// film.
    fn differential(
        self,
        d: &RayDifferential,
        isect: &Intersection,
        [dndx, dndy]: [Vec3; 2],
        wo: Vec3,
        wi: Vec3,
    ) -> RayDifferential {
        let (p, f) = (isect.point.p, &isect.footprint);
        let mut ns = isect.ns;
        let mut dn = [dndx, dndy];
        let direction = |rx_dir: Vec3, dndx: Vec3, ns: Vec3, eta: Option<f32>| {
            let dwodx = -rx_dir - wo;
            let d_dn = dwodx.dot(ns) + wo.dot(dndx);
            match eta {
                None => wi - dwodx + 2.0 * (wo.dot(ns) * dndx + d_dn * ns),
                Some(eta) => {
                    let (won, win) = (wo.dot(ns), wi.dot(ns).abs());
                    let mu = eta * won - win;
                    let dmudx = (eta - (eta * eta * won) / win) * d_dn;
                    wi - eta * dwodx + (mu * dndx + dmudx * ns)
                }
            }
        };
        let eta = match self {
            Bounce::Reflect => None,
            Bounce::Transmit { eta } => {
                // The relative index from wo's side to wi's: entering unless wo is behind.
                let entering = wo.dot(ns) >= 0.0;
                if !entering {
                    ns = -ns;
                    dn = [-dn[0], -dn[1]];
                }
                Some(if entering { 1.0 / eta } else { eta })
            }
        };
        RayDifferential {
            rx: (p + f.dpdx, direction(d.rx.1, dn[0], ns, eta)),
            ry: (p + f.dpdy, direction(d.ry.1, dn[1], ns, eta)),
        }
    }
}

/// The one material of every hit (misses aside), if they share one.
fn one_material<'a>(materials: &[Option<&'a Material>]) -> Option<&'a Material> {
    let mut hits = materials.iter().flatten();
    let first = *hits.next()?;
    hits.all(|m| std::ptr::eq(*m, first)).then_some(first)
}
