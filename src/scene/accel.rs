//! The BVH over every primitive of a world (obvhs' compressed wide BVH), built once and shared
//! by every render of that world.

use crate::core::geometry::Ray;
use crate::core::lanes::V8;
use crate::scene::packet::{self, PrimitiveTest, Query, LANES};
use crate::scene::shape::{Geometry, HitRecord, Primitive, ShearedRay};
use glam::Vec3;
use obvhs::cwbvh::{builder::build_cwbvh, CwBvh};
use obvhs::BvhBuildParams;
use std::time::Duration;

/// A closest-hit result: which primitive, and where on it.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Index into [`Accel::primitives`].
    pub prim: u32,
    /// Distance and barycentrics.
    pub record: HitRecord,
}

/// The accelerator's switches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AccelOptions {
    /// No BVH built or traversed for a scene without primitives: every ray misses at once.
    /// Exact; off only to measure what it saves.
    pub skip_empty: bool,
    /// Rays traced together in packets where the CPU has AVX2 (the same hits, bit for bit, as
    /// one at a time); off to measure what packets save.
    pub packets: bool,
}

impl Default for AccelOptions {
    fn default() -> Self {
        AccelOptions {
            skip_empty: true,
            packets: true,
        }
    }
}

/// Primitives reordered to the BVH's leaf order, and the BVH over them. An empty world has no
/// BVH, and every query on it misses at once.
pub struct Accel {
    bvh: Option<CwBvh>,
    prims: Vec<Primitive>,
    packets: bool,
}

/// One packet's primitive tests: each lane's ray, prepared for the triangle test where a
/// test needs it, and its nearest hit so far.
struct LaneTests<'a> {
    prims: &'a [Primitive],
    rays: &'a packet::PacketRays,
    /// Each lane's ray prepared for the scalar tests, made at its first.
    sheared: [Option<ShearedRay>; LANES],
    /// The lanes as one structure of arrays, where they share an axis permutation.
    lanes: Option<packet::ShearedLanes>,
    best: [Option<Hit>; LANES],
}

impl<'a> LaneTests<'a> {
    /// The tests of `rays`' lanes.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn new(prims: &'a [Primitive], rays: &'a packet::PacketRays) -> Self {
        LaneTests {
            prims,
            rays,
            sheared: [None; LANES],
            lanes: packet::ShearedLanes::new(rays),
            best: [None; LANES],
        }
    }

    fn scalar(&mut self, lane: usize, id: usize, tmax: f32) -> Option<f32> {
        let rays = self.rays;
        let sheared = self.sheared[lane].get_or_insert_with(|| ShearedRay::new(&rays.ray(lane)));
        let record = self.prims[id]
            .geometry
            .intersect(&sheared.with_t_max(tmax))?;
        self.best[lane] = Some(Hit {
            prim: id as u32,
            record,
        });
        Some(record.t)
    }
}

impl PrimitiveTest for LaneTests<'_> {
    #[inline(always)]
    fn test(&mut self, lanes: u8, id: usize, tmax: &[f32; LANES]) -> (u8, [f32; LANES]) {
        let mut t = [f32::INFINITY; LANES];
        let mut hit = 0u8;
        let mut scalar = lanes;
        if let (Some(soa), Geometry::Triangle(tri)) = (&self.lanes, &self.prims[id].geometry) {
            // SAFETY: lanes are built only where the CPU has AVX2.
            let r = unsafe { packet::triangle(&tri.p, soa, tmax) };
            (scalar, hit, t) = (lanes & r.scalar, lanes & r.hit, r.t);
            packet::each_lane(hit, |lane| {
                self.best[lane] = Some(Hit {
                    prim: id as u32,
                    record: HitRecord {
                        t: r.t[lane],
                        uv: glam::Vec2::new(r.u[lane], r.v[lane]),
                    },
                });
            });
        }
        packet::each_lane(scalar, |lane| {
            if let Some(d) = self.scalar(lane, id, tmax[lane]) {
                (t[lane], hit) = (d, hit | 1 << lane);
            }
        });
        (hit, t)
    }
}

impl Accel {
    /// Builds the BVH (none for no primitives, with that skip on). Deterministic: obvhs'
    /// builder runs without its parallel feature.
    pub fn build(prims: Vec<Primitive>, opts: AccelOptions) -> Self {
        let packets = opts.packets && packet::available();
        if prims.is_empty() && opts.skip_empty {
            return Accel {
                bvh: None,
                prims,
                packets,
            };
        }
        let bvh = build_cwbvh(
            &prims,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let ordered = bvh
            .primitive_indices
            .iter()
            .map(|&i| prims[i as usize].clone())
            .collect();
        Accel {
            bvh: Some(bvh),
            prims: ordered,
            packets,
        }
    }

    /// The primitives, in the order [`Hit::prim`] indexes.
    pub fn primitives(&self) -> &[Primitive] {
        &self.prims
    }

    fn obvhs_ray(ray: &Ray) -> obvhs::ray::Ray {
        // `+ 0.0` turns -0.0 into +0.0: obvhs takes the traversal octant from the sign test
        // `d < 0` but inverts -0.0 to -1/ε, and with the two disagreeing it misses hits.
        let dir = ray.dir + Vec3::ZERO;
        obvhs::ray::Ray::new(ray.origin.into(), dir.into(), 0.0, ray.t_max)
    }

    /// The nearest hit along `ray` within (0, t_max).
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let mut best: Option<Hit> = None;
        let mut hit = obvhs::ray::RayHit::none();
        let sheared = ShearedRay::new(ray);
        bvh.ray_traverse(Self::obvhs_ray(ray), &mut hit, |traversal_ray, id| {
            let r = sheared.with_t_max(traversal_ray.tmax);
            match self.prims[id].geometry.intersect(&r) {
                Some(record) => {
                    best = Some(Hit {
                        prim: id as u32,
                        record,
                    });
                    record.t
                }
                None => f32::INFINITY,
            }
        });
        best
    }

    /// The nearest hit of each ray (at most [`LANES`]), as [`Accel::intersect`] finds it.
    pub fn intersect_packet(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert!(rays.len() <= LANES && hits.len() == rays.len());
        let traced = self.trace_packet(rays, Query::Nearest, |lane, tests, i, _| {
            hits[lane] = tests.best[i];
        });
        if !traced {
            for (h, r) in hits.iter_mut().zip(rays) {
                *h = self.intersect(r);
            }
        }
    }

    /// Whether each ray (at most [`LANES`]) is occluded, as [`Accel::occluded`] decides.
    pub fn occluded_packet(&self, rays: &[Ray], occluded: &mut [bool]) {
        assert!(rays.len() <= LANES && occluded.len() == rays.len());
        let traced = self.trace_packet(rays, Query::Any, |lane, _, _, hit| occluded[lane] = hit);
        if !traced {
            for (o, r) in occluded.iter_mut().zip(rays) {
                *o = self.occluded(r);
            }
        }
    }

    /// Traces `rays` for `query` in packets, one per octant, and hands `take` each ray's
    /// lane in `rays`, its packet's tests, its index there and whether it hit. `false` (and
    /// nothing traced) without a BVH or with packets off: the caller traces one at a time.
    fn trace_packet(
        &self,
        rays: &[Ray],
        query: Query,
        take: impl FnMut(usize, &LaneTests, usize, bool),
    ) -> bool {
        let Some(bvh) = self.bvh.as_ref().filter(|_| self.packets) else {
            return false;
        };
        if !rays.is_empty() {
            // SAFETY: `packets` is on only where the CPU has AVX2.
            unsafe { self.trace_packet_avx2(bvh, rays, query, take) };
        }
        true
    }

    /// [`Accel::trace_packet`]'s work, built for AVX2 so that the packet's gather and its
    /// tests' setup inline.
    #[target_feature(enable = "avx2")]
    unsafe fn trace_packet_avx2(
        &self,
        bvh: &CwBvh,
        rays: &[Ray],
        query: Query,
        mut take: impl FnMut(usize, &LaneTests, usize, bool),
    ) {
        let mut trace = |group: &Group, lanes: &packet::PacketRays| {
            let mut tests = LaneTests::new(&self.prims, lanes);
            let hit = packet::traverse(bvh, lanes, query, &mut tests);
            for (i, &lane) in group.lanes[..group.n].iter().enumerate() {
                take(lane, &tests, i, hit & (1 << i) != 0);
            }
        };
        // Most packets (a pixel's camera rays, shadow rays toward one light) are one octant:
        // gathered once.
        let whole = Group::whole(rays);
        match packet::PacketRays::new(&whole.rays, whole.n) {
            Some(lanes) => trace(&whole, &lanes),
            None => for_octants(rays, |group| {
                let lanes = packet::PacketRays::new(&group.rays, group.n);
                trace(group, &lanes.expect("a group is one octant"));
            }),
        }
    }

    /// Which of the rays from lane k of `origins` along `dir` (unlimited), for the lanes set
    /// in `live`, are blocked: bit k set where [`Accel::occluded`] says so. Traced as one
    /// packet where packets run, gathered from the lanes as they are.
    pub fn occluded_lanes(&self, origins: &V8, dir: Vec3, live: u8) -> u8 {
        #[cfg(target_arch = "x86_64")]
        if let Some(bvh) = self.bvh.as_ref().filter(|_| self.packets && live != 0) {
            // SAFETY: `packets` is on only where the CPU has AVX2.
            if let Some(blocked) = unsafe { self.occluded_lanes_avx2(bvh, origins, dir, live) } {
                return blocked;
            }
        }
        let mut blocked = 0;
        packet::each_lane(live, |k| {
            let ray = Ray {
                origin: origins.lane(k),
                dir,
                t_max: f32::INFINITY,
            };
            blocked |= (self.occluded(&ray) as u8) << k;
        });
        blocked
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn occluded_lanes_avx2(
        &self,
        bvh: &CwBvh,
        origins: &V8,
        dir: Vec3,
        live: u8,
    ) -> Option<u8> {
        let lanes = packet::PacketRays::toward(origins, dir, live)?;
        let mut tests = LaneTests::new(&self.prims, &lanes);
        Some(packet::traverse(bvh, &lanes, Query::Any, &mut tests))
    }

    /// Whether anything lies along `ray` within (0, t_max): stops at the first hit.
    pub fn occluded(&self, ray: &Ray) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let sheared = ShearedRay::new(ray);
        !bvh.ray_traverse_miss(Self::obvhs_ray(ray), |_, id| {
            self.prims[id]
                .geometry
                .intersect(&sheared)
                .map_or(f32::INFINITY, |h| h.t)
        })
    }
}

/// Rays of one packet: where they are in the packet's slice, and the rays themselves, lanes
/// past `n` repeating the last so that every lane is a real ray.
struct Group<'a> {
    n: usize,
    lanes: [usize; LANES],
    rays: [&'a Ray; LANES],
}

impl<'a> Group<'a> {
    /// Every ray of `rays` (at least one), in order.
    fn whole(rays: &'a [Ray]) -> Self {
        let last = rays.len() - 1;
        Group {
            n: rays.len(),
            lanes: std::array::from_fn(|i| i),
            rays: std::array::from_fn(|i| &rays[i.min(last)]),
        }
    }
}

/// Calls `f` once per octant present in `rays`, with the lanes of that octant, in order.
fn for_octants<'a>(rays: &'a [Ray], mut f: impl FnMut(&Group<'a>)) {
    let mut octants = [0u32; LANES];
    for (o, r) in octants.iter_mut().zip(rays) {
        *o = packet::octant_inv((r.dir + Vec3::ZERO).into());
    }
    let mut done = 0u32;
    for first in 0..rays.len() {
        if done & (1 << first) != 0 {
            continue;
        }
        let (mut n, mut lanes) = (0, [first; LANES]);
        for i in first..rays.len() {
            if done & (1 << i) == 0 && octants[i] == octants[first] {
                done |= 1 << i;
                (lanes[n], n) = (i, n + 1);
            }
        }
        let last = lanes[n - 1];
        let rays = std::array::from_fn(|i| &rays[if i < n { lanes[i] } else { last }]);
        f(&Group { n, lanes, rays });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::shape::{Geometry, Triangle, NO_ATTRS, NO_LIGHT};

    #[test]
    fn axis_aligned_rays_with_negative_zero_components_hit() {
        let tri = |p: [Vec3; 3]| Primitive {
            geometry: Geometry::Triangle(Triangle::new(p, NO_ATTRS)),
            material: 0,
            light: NO_LIGHT,
        };
        let a = Accel::build(
            vec![
                tri([
                    Vec3::new(-1.0, -1.0, 0.0),
                    Vec3::new(1.0, -1.0, 0.0),
                    Vec3::new(1.0, 1.0, 0.0),
                ]),
                tri([
                    Vec3::new(-1.0, -1.0, 0.0),
                    Vec3::new(1.0, 1.0, 0.0),
                    Vec3::new(-1.0, 1.0, 0.0),
                ]),
            ],
            AccelOptions::default(),
        );
        for dir in [-Vec3::Z, Vec3::NEG_Z, Vec3::new(-0.0, 0.0, -1.0)] {
            let ray = Ray::new(Vec3::new(0.1, 0.2, 5.0), dir);
            let hit = a.intersect(&ray).expect("hit");
            assert!((hit.record.t - 5.0).abs() < 1e-6);
            assert!(a.occluded(&ray));
        }
        // An empty world misses, with the skip (no BVH) and without (an empty BVH traversed).
        for skip in [true, false] {
            let empty = Accel::build(
                vec![],
                AccelOptions {
                    skip_empty: skip,
                    ..AccelOptions::default()
                },
            );
            assert_eq!(empty.bvh.is_none(), skip);
            let ray = Ray::new(Vec3::ZERO, Vec3::X);
            assert!(empty.intersect(&ray).is_none() && !empty.occluded(&ray));
        }
    }
}
