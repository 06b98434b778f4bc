//! The primitives the BVH holds (triangles and spheres): intersection, surface points and
//! area sampling for area lights.

use crate::core::geometry::{gamma, Ray, SurfacePoint};
use crate::scene::quadric::Quadric;
use glam::{Vec2, Vec3};
use obvhs::aabb::Aabb;
use std::sync::Arc;

/// Marks a triangle without per-vertex normals or (u, v).
pub const NO_ATTRS: u32 = u32::MAX;

/// A triangle in world space. Vertices are stored as given so that triangles sharing an edge
/// share it bit for bit, which the watertight intersection test needs.
#[derive(Clone, Copy, Debug)]
pub struct Triangle {
    /// The vertices, counter-clockwise seen from the front.
    pub p: [Vec3; 3],
    /// Index into the world's per-vertex normals and (u, v), or [`NO_ATTRS`].
    pub attrs: u32,
}

/// A ray prepared for the watertight triangle test (pbrt-v3, after Woop, Benthin and Wald
/// 2013): the axis of largest direction component becomes z, and a shear maps the direction
/// to +z, so that hits reduce to 2D edge functions evaluated consistently across shared edges.
#[derive(Clone, Copy, Debug)]
pub struct ShearedRay {
    origin: Vec3,
    dir: Vec3,
    axes: [usize; 3],
    shear: Vec3,
    t_max: f32,
}

impl ShearedRay {
    /// Prepares `ray`.
    pub fn new(ray: &Ray) -> Self {
        let [kx, ky, kz] = Self::axes(ray.dir);
        // As an array: indexing a Vec3 by a run-time axis is a branch per component.
        let d = ray.dir.to_array();
        ShearedRay {
            origin: ray.origin,
            dir: ray.dir,
            axes: [kx, ky, kz],
            shear: Vec3::new(-d[kx] / d[kz], -d[ky] / d[kz], 1.0 / d[kz]),
            t_max: ray.t_max,
        }
    }

    /// The axis permutation for direction `dir`: the sheared frame's x, y and z, z the axis
    /// of the largest component.
    #[inline]
    fn axes(dir: Vec3) -> [usize; 3] {
        let a = dir.abs();
        let kz = if a.x > a.y && a.x > a.z {
            0
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        [kx, (kx + 1) % 3, kz]
    }

    /// With a new maximum distance.
    pub fn with_t_max(mut self, t_max: f32) -> Self {
        self.t_max = t_max;
        self
    }
}
/// A sphere in world space.
#[derive(Clone, Copy, Debug)]
pub struct Sphere {
    /// Centre, in world space.
    pub center: Vec3,
    /// Radius (> 0).
    pub radius: f32,
    /// Index into the world's sphere frames (world to the sphere's own axes).
    pub frame: u32,
}

/// The geometry of one primitive.
#[derive(Clone, Debug)]
pub enum Geometry {
    /// A triangle, watertight against its neighbours.
    Triangle(Triangle),
    /// A whole sphere, hit from either side.
    Sphere(Sphere),
    /// One of pbrt's quadrics (partial spheres, disks, cylinders, cones, paraboloids,
    /// hyperboloids), in its own object space.
    Quadric(Arc<Quadric>),
}

/// A primitive: its geometry, its material and its area light.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// What rays hit: a triangle or a sphere, in world space.
    pub geometry: Geometry,
    /// Index into the world's materials.
    pub material: u32,
    /// Index into the world's lights when the primitive emits, else [`NO_LIGHT`].
    pub light: u32,
}

/// Marks a primitive that does not emit.
pub const NO_LIGHT: u32 = u32::MAX;

/// Where a ray met a primitive, before the surface point is computed.
#[derive(Clone, Copy, Debug)]
pub struct HitRecord {
    /// Distance along the ray.
    pub t: f32,
    /// Barycentric coordinates of p1 and p2 (triangles only).
    pub uv: Vec2,
}

impl Triangle {
    /// A triangle through three points.
    pub fn new(p: [Vec3; 3], attrs: u32) -> Self {
        Triangle { p, attrs }
    }

    /// The three vertices.
    pub fn vertices(&self) -> [Vec3; 3] {
        self.p
    }

    /// Area of the triangle.
    pub fn area(&self) -> f32 {
        0.5 * (self.p[1] - self.p[0])
            .cross(self.p[2] - self.p[0])
            .length()
    }

    /// pbrt-v3's watertight test: a ray through a shared edge hits one of its triangles.
    #[inline(always)]
    pub fn intersect(&self, ray: &ShearedRay) -> Option<HitRecord> {
        let [kx, ky, kz] = ray.axes;
        let s = ray.shear;
        let prep = |p: Vec3| {
            let q = (p - ray.origin).to_array();
            Vec3::new(q[kx] + s.x * q[kz], q[ky] + s.y * q[kz], q[kz])
        };
        let (p0, p1, p2) = (prep(self.p[0]), prep(self.p[1]), prep(self.p[2]));
        let mut e0 = p1.x * p2.y - p1.y * p2.x;
        let mut e1 = p2.x * p0.y - p2.y * p0.x;
        let mut e2 = p0.x * p1.y - p0.y * p1.x;
        if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
            // On an edge in f32: decide in f64, as pbrt does.
            let (a, b, c) = (p0.as_dvec3(), p1.as_dvec3(), p2.as_dvec3());
            e0 = (b.x * c.y - b.y * c.x) as f32;
            e1 = (c.x * a.y - c.y * a.x) as f32;
            e2 = (a.x * b.y - a.y * b.x) as f32;
        }
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let t_scaled = (e0 * p0.z + e1 * p1.z + e2 * p2.z) * s.z;
        let inside = if det < 0.0 {
            t_scaled < 0.0 && t_scaled > ray.t_max * det
        } else {
            t_scaled > 0.0 && t_scaled < ray.t_max * det
        };
        if !inside {
            return None;
        }
        let inv = 1.0 / det;
        let t = t_scaled * inv;
        if t <= Self::t_error_bound([p0, p1, p2], s.z, [e0, e1, e2], inv) {
            return None;
        }
        (t < ray.t_max).then_some(HitRecord {
            t,
            uv: Vec2::new(e1 * inv, e2 * inv),
        })
    }

    /// pbrt-v3's conservative bound on the rounding error of t (PBR 3.9.6): a hit no farther
    /// than this may lie behind the ray's origin, as a ray leaving the triangle itself does.
    /// `p` are the sheared vertices (z not yet scaled by `sz`), `e` the edge functions.
    #[inline(always)]
    fn t_error_bound(p: [Vec3; 3], sz: f32, e: [f32; 3], inv_det: f32) -> f32 {
        let max_abs = |f: fn(&Vec3) -> f32| f(&p[0]).abs().max(f(&p[1]).abs()).max(f(&p[2]).abs());
        let max_z = max_abs(|v| v.z) * sz.abs();
        let (max_x, max_y) = (max_abs(|v| v.x), max_abs(|v| v.y));
        let delta_z = gamma(3.0) * max_z;
        let delta_x = gamma(5.0) * (max_x + max_z);
        let delta_y = gamma(5.0) * (max_y + max_z);
        let delta_e = 2.0 * (gamma(2.0) * max_x * max_y + delta_y * max_x + delta_x * max_y);
        let max_e = e[0].abs().max(e[1].abs()).max(e[2].abs());
        3.0 * (gamma(3.0) * max_e * max_z + delta_e * max_z + delta_z * max_e) * inv_det.abs()
    }

    /// The point at barycentrics `uv`, with pbrt's error bound for barycentric interpolation.
    pub fn point_at(&self, uv: Vec2) -> (Vec3, Vec3) {
        let [p0, p1, p2] = self.p;
        let b0 = 1.0 - uv.x - uv.y;
        let p = p0 * b0 + p1 * uv.x + p2 * uv.y;
        let err = (p0 * b0).abs() + (p1 * uv.x).abs() + (p2 * uv.y).abs();
        (p, err * gamma(7.0))
    }

    /// Unit geometric normal, counter-clockwise front (right-hand rule on p0, p1, p2).
    pub fn normal(&self) -> Vec3 {
        (self.p[1] - self.p[0])
            .cross(self.p[2] - self.p[0])
            .normalize_or_zero()
    }
}

impl Sphere {
    /// Nearest hit in (0, t_max), from either side of the surface.
    #[inline(always)]
    pub fn intersect(&self, ray: &ShearedRay) -> Option<HitRecord> {
        let dir = ray.dir;
        let oc = ray.origin - self.center;
        let b = oc.dot(dir);
        let c = oc.length_squared() - self.radius * self.radius;
        // Discriminant in the form that keeps its precision far from the sphere.
        let h = oc - dir * b;
        let disc = self.radius * self.radius - h.length_squared();
        if disc < 0.0 {
            return None;
        }
        let q = if b > 0.0 {
            -b - disc.sqrt()
        } else {
            -b + disc.sqrt()
        };
        let (mut t0, mut t1) = (c / q, q);
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        let t = if t0 > 0.0 { t0 } else { t1 };
        (t > 0.0 && t < ray.t_max && t.is_finite()).then_some(HitRecord { t, uv: Vec2::ZERO })
    }

    /// Projects a point near the surface onto it and bounds the remaining error.
    pub fn surface_point(&self, near: Vec3) -> SurfacePoint {
        let rel = near - self.center;
        let n = rel.normalize();
        let rel = n * self.radius;
        SurfacePoint {
            p: self.center + rel,
            p_error: (rel.abs() + self.center.abs()) * gamma(6.0),
            n,
        }
    }

    /// Surface area.
    pub fn area(&self) -> f32 {
        4.0 * std::f32::consts::PI * self.radius * self.radius
    }
}

impl Geometry {
    /// Nearest hit in (0, t_max).
    #[inline(always)]
    pub fn intersect(&self, ray: &ShearedRay) -> Option<HitRecord> {
        match self {
            Geometry::Triangle(t) => t.intersect(ray),
            Geometry::Sphere(s) => s.intersect(ray),
            Geometry::Quadric(q) => q
                .intersect(ray.origin, ray.dir, ray.t_max)
                .map(|t| HitRecord { t, uv: Vec2::ZERO }),
        }
    }

    /// Bounding box, for the BVH builder.
    pub fn aabb(&self) -> Aabb {
        match self {
            Geometry::Triangle(t) => {
                let [a, b, c] = t.vertices();
                Aabb::new(a.min(b).min(c).into(), a.max(b).max(c).into())
            }
            Geometry::Sphere(s) => Aabb::new(
                (s.center - Vec3::splat(s.radius)).into(),
                (s.center + Vec3::splat(s.radius)).into(),
            ),
            Geometry::Quadric(q) => q.aabb(),
        }
    }

    /// Surface area.
    pub fn area(&self) -> f32 {
        match self {
            Geometry::Triangle(t) => t.area(),
            Geometry::Sphere(s) => s.area(),
            Geometry::Quadric(q) => q.area().unwrap_or(0.0) as f32,
        }
    }

    /// A point uniformly distributed over the surface, from `u` in [0,1)².
    pub fn sample_area(&self, u: Vec2) -> SurfacePoint {
        match self {
            Geometry::Triangle(t) => {
                // pbrt's UniformSampleTriangle.
                let su0 = u.x.sqrt();
                let uv = Vec2::new(u.y * su0, su0 * (1.0 - u.y));
                let (p, p_error) = t.point_at(uv);
                SurfacePoint {
                    p,
                    p_error,
                    n: t.normal(),
                }
            }
            Geometry::Sphere(s) => {
                let z = 1.0 - 2.0 * u.x;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let phi = 2.0 * std::f32::consts::PI * u.y;
                let dir = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                s.surface_point(s.center + dir * s.radius)
            }
            // Emitting quadrics are only made where they can be sampled (the shape checks).
            Geometry::Quadric(q) => q.sample_area(u).expect("a quadric that can be sampled"),
        }
    }
}

impl obvhs::Boundable for Primitive {
    fn aabb(&self) -> Aabb {
        self.geometry.aabb()
    }
}
