//! The primitives the BVH holds (triangles and spheres): intersection, surface points and
//! area sampling for area lights.

use crate::geometry::{gamma, Ray, SurfacePoint};
use glam::{Vec2, Vec3};
use obvhs::aabb::Aabb;

/// Marks a triangle without per-vertex normals.
pub const NO_NORMALS: u32 = u32::MAX;

/// A triangle in world space, stored as a vertex and two edges for fast intersection.
#[derive(Clone, Copy, Debug)]
pub struct Triangle {
    /// First vertex.
    pub p0: Vec3,
    /// p1 - p0.
    pub e1: Vec3,
    /// p2 - p0.
    pub e2: Vec3,
    /// Index into the world's per-vertex normal table, or [`NO_NORMALS`].
    pub normals: u32,
}

/// A sphere in world space.
#[derive(Clone, Copy, Debug)]
pub struct Sphere {
    /// Centre.
    pub center: Vec3,
    /// Radius (> 0).
    pub radius: f32,
}

/// The geometry of one primitive.
#[derive(Clone, Copy, Debug)]
pub enum Geometry {
    /// A triangle.
    Triangle(Triangle),
    /// A sphere.
    Sphere(Sphere),
}

/// A primitive: its geometry, its material and its area light.
#[derive(Clone, Copy, Debug)]
pub struct Primitive {
    /// The geometry.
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
    pub fn new(p: [Vec3; 3], normals: u32) -> Self {
        Triangle {
            p0: p[0],
            e1: p[1] - p[0],
            e2: p[2] - p[0],
            normals,
        }
    }

    /// The three vertices.
    pub fn vertices(&self) -> [Vec3; 3] {
        [self.p0, self.p0 + self.e1, self.p0 + self.e2]
    }

    /// Area of the triangle.
    pub fn area(&self) -> f32 {
        0.5 * self.e1.cross(self.e2).length()
    }

    /// Möller–Trumbore; barycentrics computed here, unscaled.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray) -> Option<HitRecord> {
        let pvec = ray.dir.cross(self.e2);
        let det = self.e1.dot(pvec);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv = 1.0 / det;
        let tvec = ray.origin - self.p0;
        let u = tvec.dot(pvec) * inv;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let qvec = tvec.cross(self.e1);
        let v = ray.dir.dot(qvec) * inv;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        let t = self.e2.dot(qvec) * inv;
        (t > 0.0 && t < ray.t_max).then_some(HitRecord {
            t,
            uv: Vec2::new(u, v),
        })
    }

    /// The point at barycentrics `uv`, with pbrt's error bound for barycentric interpolation.
    pub fn point_at(&self, uv: Vec2) -> (Vec3, Vec3) {
        let [p0, p1, p2] = self.vertices();
        let b0 = 1.0 - uv.x - uv.y;
        let p = p0 * b0 + p1 * uv.x + p2 * uv.y;
        let err = (p0 * b0).abs() + (p1 * uv.x).abs() + (p2 * uv.y).abs();
        // gamma(7) for the interpolation, and a little more for the rounding of the stored edges.
        (p, err * gamma(9.0))
    }

    /// Unit geometric normal, counter-clockwise front (right-hand rule on p0, p1, p2).
    pub fn normal(&self) -> Vec3 {
        self.e1.cross(self.e2).normalize_or_zero()
    }
}

impl Sphere {
    /// Nearest hit in (0, t_max), from either side of the surface.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray) -> Option<HitRecord> {
        let oc = ray.origin - self.center;
        let b = oc.dot(ray.dir);
        let c = oc.length_squared() - self.radius * self.radius;
        // Discriminant in the form that keeps its precision far from the sphere.
        let h = oc - ray.dir * b;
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
    pub fn intersect(&self, ray: &Ray) -> Option<HitRecord> {
        match self {
            Geometry::Triangle(t) => t.intersect(ray),
            Geometry::Sphere(s) => s.intersect(ray),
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
        }
    }

    /// Surface area.
    pub fn area(&self) -> f32 {
        match self {
            Geometry::Triangle(t) => t.area(),
            Geometry::Sphere(s) => s.area(),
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
        }
    }
}

impl obvhs::Boundable for Primitive {
    fn aabb(&self) -> Aabb {
        self.geometry.aabb()
    }
}
