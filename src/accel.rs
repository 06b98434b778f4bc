//! The BVH over every primitive of a world (obvhs' compressed wide BVH), built once and shared
//! by every render of that world.

use crate::geometry::Ray;
use crate::shape::{HitRecord, Primitive};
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

/// Primitives reordered to the BVH's leaf order, and the BVH over them. An empty world has no
/// BVH, and every query on it misses at once.
pub struct Accel {
    bvh: Option<CwBvh>,
    prims: Vec<Primitive>,
}

impl Accel {
    /// Builds the BVH. Deterministic: obvhs' builder runs without its parallel feature.
    pub fn build(prims: Vec<Primitive>) -> Self {
        if prims.is_empty() {
            return Accel { bvh: None, prims };
        }
        let bvh = build_cwbvh(
            &prims,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let ordered = bvh
            .primitive_indices
            .iter()
            .map(|&i| prims[i as usize])
            .collect();
        Accel {
            bvh: Some(bvh),
            prims: ordered,
        }
    }

    /// The primitives, in the order [`Hit::prim`] indexes.
    pub fn primitives(&self) -> &[Primitive] {
        &self.prims
    }

    fn obvhs_ray(ray: &Ray) -> obvhs::ray::Ray {
        obvhs::ray::Ray::new(ray.origin.into(), ray.dir.into(), 0.0, ray.t_max)
    }

    /// The nearest hit along `ray` within (0, t_max).
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let mut best: Option<Hit> = None;
        let mut hit = obvhs::ray::RayHit::none();
        let mut r = *ray;
        bvh.ray_traverse(Self::obvhs_ray(ray), &mut hit, |traversal_ray, id| {
            r.t_max = traversal_ray.tmax;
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

    /// Whether anything lies along `ray` within (0, t_max): stops at the first hit.
    pub fn occluded(&self, ray: &Ray) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        !bvh.ray_traverse_miss(Self::obvhs_ray(ray), |_, id| {
            self.prims[id]
                .geometry
                .intersect(ray)
                .map_or(f32::INFINITY, |h| h.t)
        })
    }
}
