//! pbrt-v3's quadrics (src/shapes): partial spheres, disks, cylinders, cones, paraboloids and
//! hyperboloids, each in its own object space under an affine transform.
//!
//! A ray is taken into object space and intersected there in f64, with pbrt's tests (the
//! z range, the sweep φ ≤ φmax, the second root where the first fails them); the hit point is
//! refined onto the surface as pbrt refines it. pbrt-v3 tracks the rounding of t with
//! interval arithmetic in f32 to reject hits at t ≈ 0; here the f64 roots of f32 inputs are
//! exact far below the origin offset that spawned rays get, so a ray leaving a surface cannot
//! find it again, and t > 0 is the test. (u, v), ∂p/∂u, ∂p/∂v and the normal
//! (∂p/∂u × ∂p/∂v, flipped where the transform mirrors) are pbrt's.

use crate::core::geometry::{gamma, Ray, SurfacePoint};
use glam::{DAffine3, DMat3, DVec3, Vec2, Vec3};
use obvhs::aabb::Aabb;
use std::f64::consts::PI;

/// The kinds, with their parameters as pbrt-v3 stores them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum QuadricKind {
    /// A sphere about the origin cut to zmin ≤ z ≤ zmax and 0 ≤ φ ≤ φmax.
    Sphere {
        /// Radius.
        radius: f64,
        /// Lower z cut (≥ −radius).
        z_min: f64,
        /// Upper z cut (≤ radius).
        z_max: f64,
    },
    /// An annulus in the plane z = height, inner_radius ≤ r ≤ radius.
    Disk {
        /// z of the plane.
        height: f64,
        /// Outer radius.
        radius: f64,
        /// Inner radius.
        inner_radius: f64,
    },
    /// x² + y² = radius², zmin ≤ z ≤ zmax.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Lower z.
        z_min: f64,
        /// Upper z.
        z_max: f64,
    },
    /// A cone with its base of `radius` at z = 0 and its apex at z = height.
    Cone {
        /// Height of the apex.
        height: f64,
        /// Base radius.
        radius: f64,
    },
    /// z = zmax·(x² + y²)/radius², zmin ≤ z ≤ zmax.
    Paraboloid {
        /// Radius at z = zmax.
        radius: f64,
        /// Lower z.
        z_min: f64,
        /// Upper z.
        z_max: f64,
    },
    /// The hyperboloid of one sheet swept by the segment p1–p2 about z.
    Hyperboloid {
        /// One end of the segment.
        p1: DVec3,
        /// The other end.
        p2: DVec3,
        /// The implicit form ah·(x² + y²) − ch·z² = 1.
        ah: f64,
        /// See `ah`.
        ch: f64,
    },
}

/// A quadric placed in the world.
#[derive(Clone, Debug, PartialEq)]
pub struct Quadric {
    /// The shape in object space.
    pub kind: QuadricKind,
    /// The sweep, radians (0, 2π].
    pub phi_max: f64,
    to_world: DAffine3,
    to_object: DAffine3,
    /// Normal transform (inverse transpose of the linear part).
    normal_m: DMat3,
    /// Whether normals are flipped (the transform mirrors).
    flip: bool,
}

/// A hit in object space.
struct ObjectHit {
    t: f64,
    p: DVec3,
    phi: f64,
}

/// A hit on a quadric, in world space.
#[derive(Clone, Copy, Debug)]
pub struct QuadricPoint {
    /// The point and its normal.
    pub point: SurfacePoint,
    /// pbrt's (u, v).
    pub uv: Vec2,
    /// ∂p/∂u and ∂p/∂v.
    pub dpduv: [Vec3; 2],
    /// ∂n/∂u and ∂n/∂v.
    pub dnduv: [Vec3; 2],
}

impl Quadric {
    /// `kind` swept to `phi_max_deg` degrees (clamped to [0, 360]) under `to_world`, which
    /// must be invertible.
    pub fn new(kind: QuadricKind, phi_max_deg: f64, to_world: DAffine3) -> Self {
        let normal_m = to_world.matrix3.inverse().transpose();
        Quadric {
            kind,
            phi_max: phi_max_deg.clamp(0.0, 360.0).to_radians(),
            to_world,
            to_object: to_world.inverse(),
            normal_m,
            flip: to_world.matrix3.determinant() < 0.0,
        }
    }

    /// The hyperboloid through `p1` and `p2` (pbrt-v3's construction of ah, ch); `None` where
    /// the segment sweeps no hyperboloid (both ends at z = 0, or on the axis).
    pub fn hyperboloid(p1: DVec3, p2: DVec3) -> Option<QuadricKind> {
        let (mut a, mut b) = (p1, p2);
        if b.z == 0.0 {
            std::mem::swap(&mut a, &mut b);
        }
        let mut pp = a;
        for _ in 0..64 {
            pp += 2.0 * (b - a);
            let xy1 = pp.x * pp.x + pp.y * pp.y;
            let xy2 = b.x * b.x + b.y * b.y;
            let ah = (1.0 / xy1 - (pp.z * pp.z) / (xy1 * b.z * b.z))
                / (1.0 - (xy2 * pp.z * pp.z) / (xy1 * b.z * b.z));
            let ch = (ah * xy2 - 1.0) / (b.z * b.z);
            if ah.is_finite() && ch.is_finite() {
                return Some(QuadricKind::Hyperboloid { p1, p2, ah, ch });
            }
        }
        None
    }

    /// Nearest hit in (0, t_max) of the world ray (origin, dir): its t.
    pub fn intersect(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<f32> {
        let hit = self.object_hit(origin, dir, t_max)?;
        let t = hit.t as f32;
        (t > 0.0 && t < t_max).then_some(t)
    }

    fn object_hit(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<ObjectHit> {
        let o = self.to_object.transform_point3(origin.as_dvec3());
        let d = self.to_object.transform_vector3(dir.as_dvec3());
        let t_max = t_max as f64;
        if let QuadricKind::Disk {
            height,
            radius,
            inner_radius,
        } = self.kind
        {
            if d.z == 0.0 {
                return None;
            }
            let t = (height - o.z) / d.z;
            if t <= 0.0 || t >= t_max {
                return None;
            }
            let mut p = o + t * d;
            let r2 = p.x * p.x + p.y * p.y;
            if r2 > radius * radius || r2 < inner_radius * inner_radius {
                return None;
            }
            p.z = height;
            let phi = phi_of(p.x, p.y);
            return (phi <= self.phi_max).then_some(ObjectHit { t, p, phi });
        }
        let (a, b, c) = self.quadratic(o, d);
        let (t0, t1) = solve(a, b, c)?;
        if t0 >= t_max || t1 <= 0.0 {
            return None;
        }
        [t0, t1]
            .into_iter()
            .filter(|&t| t > 0.0 && t < t_max)
            .find_map(|t| self.accept(t, o + t * d))
    }

    /// a t² + b t + c = 0 for the ray o + t d.
    fn quadratic(&self, o: DVec3, d: DVec3) -> (f64, f64, f64) {
        match self.kind {
            QuadricKind::Sphere { radius, .. } => (
                d.length_squared(),
                2.0 * d.dot(o),
                o.length_squared() - radius * radius,
            ),
            QuadricKind::Cylinder { radius, .. } => (
                d.x * d.x + d.y * d.y,
                2.0 * (d.x * o.x + d.y * o.y),
                o.x * o.x + o.y * o.y - radius * radius,
            ),
            QuadricKind::Cone { height, radius } => {
                let k = (radius / height) * (radius / height);
                let oz = o.z - height;
                (
                    d.x * d.x + d.y * d.y - k * d.z * d.z,
                    2.0 * (d.x * o.x + d.y * o.y - k * d.z * oz),
                    o.x * o.x + o.y * o.y - k * oz * oz,
                )
            }
            QuadricKind::Paraboloid { radius, z_max, .. } => {
                let k = z_max / (radius * radius);
                (
                    k * (d.x * d.x + d.y * d.y),
                    2.0 * k * (d.x * o.x + d.y * o.y) - d.z,
                    k * (o.x * o.x + o.y * o.y) - o.z,
                )
            }
            QuadricKind::Hyperboloid { ah, ch, .. } => (
                ah * (d.x * d.x + d.y * d.y) - ch * d.z * d.z,
                2.0 * (ah * (d.x * o.x + d.y * o.y) - ch * d.z * o.z),
                ah * (o.x * o.x + o.y * o.y) - ch * o.z * o.z - 1.0,
            ),
            QuadricKind::Disk { .. } => unreachable!("the disk is a plane"),
        }
    }

    /// The hit at t if it passes the shape's z range and sweep (pbrt's tests), refined.
    fn accept(&self, t: f64, mut p: DVec3) -> Option<ObjectHit> {
        let inside = match self.kind {
            QuadricKind::Sphere {
                radius,
                z_min,
                z_max,
            } => {
                p *= radius / p.length();
                if p.x == 0.0 && p.y == 0.0 {
                    p.x = 1e-5 * radius;
                }
                !((z_min > -radius && p.z < z_min) || (z_max < radius && p.z > z_max))
            }
            QuadricKind::Cylinder {
                radius,
                z_min,
                z_max,
            } => {
                let r = (p.x * p.x + p.y * p.y).sqrt();
                p.x *= radius / r;
                p.y *= radius / r;
                p.z >= z_min && p.z <= z_max
            }
            QuadricKind::Cone { height, .. } => p.z >= 0.0 && p.z <= height,
            QuadricKind::Paraboloid { z_min, z_max, .. } => p.z >= z_min && p.z <= z_max,
            QuadricKind::Hyperboloid { p1, p2, .. } => {
                p.z >= p1.z.min(p2.z) && p.z <= p1.z.max(p2.z)
            }
            QuadricKind::Disk { .. } => unreachable!("the disk is a plane"),
        };
        let phi = match self.kind {
            QuadricKind::Hyperboloid { p1, p2, .. } => {
                // The sweep angle from the segment's own point at this height.
                let v = (p.z - p1.z) / (p2.z - p1.z);
                let pr = (1.0 - v) * p1 + v * p2;
                phi_of(p.x * pr.x + p.y * pr.y, pr.x * p.y - p.x * pr.y)
            }
            _ => phi_of(p.x, p.y),
        };
        (inside && phi <= self.phi_max).then_some(ObjectHit { t, p, phi })
    }

    /// The surface point where the world `ray` first meets this quadric (which it must, as
    /// [`Quadric::intersect`] found), its normal, pbrt's (u, v), ∂p/∂u and ∂p/∂v, and
    /// where `curvature` asks (a bump map's), ∂n/∂u and ∂n/∂v (zero otherwise).
    pub fn surface_at(&self, ray: &Ray, curvature: bool) -> QuadricPoint {
        let h = self
            .object_hit(ray.origin, ray.dir, ray.t_max)
            .expect("the ray hit this quadric");
        let (point, uv, [dpdu, dpdv]) = self.surface_point(&h);
        let world = |d: DVec3| (self.to_world.matrix3 * d).as_vec3();
        let normal = |d: DVec3| (self.normal_m * d).as_vec3();
        let dnduv = match curvature {
            true => self.normal_derivatives(&h, dpdu, dpdv).map(normal),
            false => [Vec3::ZERO; 2],
        };
        QuadricPoint {
            point,
            uv,
            dpduv: [world(dpdu), world(dpdv)],
            dnduv,
        }
    }

    /// ∂p/∂u in world space at the world point `p` of the surface (it depends on the point
    /// alone: (−φmax·y, φmax·x, 0) in object space).
    pub fn dpdu_at(&self, p: Vec3) -> Vec3 {
        let q = self.to_object.transform_point3(p.as_dvec3());
        let d = DVec3::new(-self.phi_max * q.y, self.phi_max * q.x, 0.0);
        (self.to_world.matrix3 * d).as_vec3()
    }

    /// ∂n/∂u and ∂n/∂v in object space from the Weingarten equations, with pbrt-v3's second
    /// derivatives of each shape's parameterization.
    fn normal_derivatives(&self, h: &ObjectHit, dpdu: DVec3, dpdv: DVec3) -> [DVec3; 2] {
        let (p, pm) = (h.p, self.phi_max);
        let d2u = -pm * pm * DVec3::new(p.x, p.y, 0.0);
        let (d2uv, d2v) = match self.kind {
            QuadricKind::Sphere {
                radius,
                z_min,
                z_max,
            } => {
                let th = |z: f64| (z / radius).clamp(-1.0, 1.0).acos();
                let dth = th(z_max) - th(z_min);
                let (s, c) = h.phi.sin_cos();
                (dth * p.z * pm * DVec3::new(-s, c, 0.0), -dth * dth * p)
            }
            QuadricKind::Disk { .. } => return [DVec3::ZERO; 2],
            QuadricKind::Cylinder { .. } => (DVec3::ZERO, DVec3::ZERO),
            QuadricKind::Cone { height, .. } => {
                let v = p.z / height;
                (pm / (1.0 - v) * DVec3::new(p.y, -p.x, 0.0), DVec3::ZERO)
            }
            QuadricKind::Paraboloid { z_min, z_max, .. } => {
                let dz = z_max - z_min;
                let uv = dz * pm * DVec3::new(-p.y / (2.0 * p.z), p.x / (2.0 * p.z), 0.0);
                let vv = -dz * dz * DVec3::new(p.x, p.y, 0.0) / (4.0 * p.z * p.z);
                (uv, vv)
            }
            QuadricKind::Hyperboloid { .. } => (pm * DVec3::new(-dpdv.y, dpdv.x, 0.0), DVec3::ZERO),
        };
        let n = dpdu.cross(dpdv).normalize_or_zero();
        let (e1, f1, g1) = (dpdu.dot(dpdu), dpdu.dot(dpdv), dpdv.dot(dpdv));
        let (e2, f2, g2) = (n.dot(d2u), n.dot(d2uv), n.dot(d2v));
        let inv = 1.0 / (e1 * g1 - f1 * f1);
        if !inv.is_finite() {
            return [DVec3::ZERO; 2];
        }
        [
            (f2 * f1 - e2 * g1) * inv * dpdu + (e2 * f1 - f2 * e1) * inv * dpdv,
            (g2 * f1 - f2 * g1) * inv * dpdu + (f2 * f1 - g2 * e1) * inv * dpdv,
        ]
    }

    /// The world surface point of an object-space hit, with its normal, (u, v) and the
    /// object-space ∂p/∂u and ∂p/∂v.
    fn surface_point(&self, h: &ObjectHit) -> (SurfacePoint, Vec2, [DVec3; 2]) {
        let (uv, dpdu, dpdv) = self.parameterization(h);
        let mut n = (self.normal_m * dpdu.cross(dpdv)).normalize_or_zero();
        if self.flip {
            n = -n;
        }
        let pw = self.to_world.transform_point3(h.p);
        // f64 throughout: the error is the rounding to f32, with a margin for the f64 work.
        let scale = (self.to_world.matrix3.abs() * h.p.abs()) + self.to_world.translation.abs();
        let p = pw.as_vec3();
        let p_error = p.abs() * gamma(1.0) + (scale * 1e-10).as_vec3();
        let n = n.as_vec3();
        (SurfacePoint { p, p_error, n }, uv, [dpdu, dpdv])
    }

    /// pbrt's (u, v), ∂p/∂u and ∂p/∂v at a hit.
    fn parameterization(&self, h: &ObjectHit) -> (Vec2, DVec3, DVec3) {
        let p = h.p;
        let dpdu = DVec3::new(-self.phi_max * p.y, self.phi_max * p.x, 0.0);
        let u = h.phi / self.phi_max;
        let (v, dpdv) = match self.kind {
            QuadricKind::Sphere {
                radius,
                z_min,
                z_max,
            } => {
                let (th_min, th_max) = (
                    (z_min / radius).clamp(-1.0, 1.0).acos(),
                    (z_max / radius).clamp(-1.0, 1.0).acos(),
                );
                let theta = (p.z / radius).clamp(-1.0, 1.0).acos();
                let zr = (p.x * p.x + p.y * p.y).sqrt();
                let (cos_phi, sin_phi) = (p.x / zr, p.y / zr);
                let dpdv = (th_max - th_min)
                    * DVec3::new(p.z * cos_phi, p.z * sin_phi, -radius * theta.sin());
                ((theta - th_min) / (th_max - th_min), dpdv)
            }
            QuadricKind::Disk {
                radius,
                inner_radius,
                ..
            } => {
                let r = (p.x * p.x + p.y * p.y).sqrt();
                let dpdv = DVec3::new(p.x, p.y, 0.0) * (inner_radius - radius) / r;
                ((radius - r) / (radius - inner_radius), dpdv)
            }
            QuadricKind::Cylinder { z_min, z_max, .. } => (
                (p.z - z_min) / (z_max - z_min),
                DVec3::new(0.0, 0.0, z_max - z_min),
            ),
            QuadricKind::Cone { height, .. } => {
                let v = p.z / height;
                (v, DVec3::new(-p.x / (1.0 - v), -p.y / (1.0 - v), height))
            }
            QuadricKind::Paraboloid { z_min, z_max, .. } => (
                (p.z - z_min) / (z_max - z_min),
                (z_max - z_min) * DVec3::new(p.x / (2.0 * p.z), p.y / (2.0 * p.z), 1.0),
            ),
            QuadricKind::Hyperboloid { p1, p2, .. } => {
                let (s, c) = h.phi.sin_cos();
                let d = p2 - p1;
                let dpdv = DVec3::new(d.x * c - d.y * s, d.x * s + d.y * c, d.z);
                ((p.z - p1.z) / (p2.z - p1.z), dpdv)
            }
        };
        (Vec2::new(u as f32, v as f32), dpdu, dpdv)
    }

    /// Surface area in world units: pbrt's object-space formulas times the square of the
    /// transform's scale (meaningful where the transform is a similarity, as for area lights).
    /// `None` for the hyperboloid, which pbrt-v3 cannot light.
    pub fn area(&self) -> Option<f64> {
        let phi = self.phi_max;
        let s2 = self.to_world.matrix3.determinant().abs().powf(2.0 / 3.0);
        Some(
            s2 * match self.kind {
                QuadricKind::Sphere {
                    radius,
                    z_min,
                    z_max,
                } => phi * radius * (z_max - z_min),
                QuadricKind::Disk {
                    radius,
                    inner_radius,
                    ..
                } => phi * 0.5 * (radius * radius - inner_radius * inner_radius),
                QuadricKind::Cylinder {
                    radius,
                    z_min,
                    z_max,
                } => phi * radius * (z_max - z_min),
                QuadricKind::Cone { height, radius } => {
                    radius * (height * height + radius * radius).sqrt() * phi / 2.0
                }
                QuadricKind::Paraboloid {
                    radius,
                    z_min,
                    z_max,
                } => {
                    // z = a r²: ∫ 2π r √(1 + (dr/dz)²) dz = π/(6a²)·[(1 + 4az)^{3/2}] over z.
                    let a = z_max / (radius * radius);
                    let f = |z: f64| (1.0 + 4.0 * a * z).powf(1.5);
                    phi / (12.0 * a * a) * (f(z_max) - f(z_min))
                }
                QuadricKind::Hyperboloid { .. } => return None,
            },
        )
    }

    /// Whether the transform is a similarity (rotation, mirror, translation, uniform scale),
    /// to f32 precision (transforms are composed in f32).
    pub fn is_similarity(&self) -> bool {
        let m = self.to_world.matrix3;
        let s2 = m.determinant().abs().powf(2.0 / 3.0);
        (m.transpose() * m).abs_diff_eq(DMat3::IDENTITY * s2, 1e-5 * s2)
    }

    /// A point uniformly distributed over the surface, for the shapes pbrt-v3 samples exactly
    /// (whole disks, cylinders): `None` for the others.
    pub fn sample_area(&self, u: Vec2) -> Option<SurfacePoint> {
        let (u0, u1) = (u.x as f64, u.y as f64);
        let p = match self.kind {
            QuadricKind::Cylinder {
                radius,
                z_min,
                z_max,
            } => {
                let phi = u1 * self.phi_max;
                DVec3::new(
                    radius * phi.cos(),
                    radius * phi.sin(),
                    z_min + u0 * (z_max - z_min),
                )
            }
            QuadricKind::Disk {
                height,
                radius,
                inner_radius,
            } if inner_radius == 0.0 && self.phi_max >= 2.0 * PI => {
                let d = crate::core::sampling::concentric_disk(u).as_dvec2() * radius;
                DVec3::new(d.x, d.y, height)
            }
            _ => return None,
        };
        let h = ObjectHit {
            t: 0.0,
            p,
            phi: phi_of(p.x, p.y),
        };
        Some(self.surface_point(&h).0)
    }

    /// World-space bounds (the object bounds' corners transformed).
    pub fn aabb(&self) -> Aabb {
        let (lo, hi) = self.object_bounds();
        let mut min = DVec3::splat(f64::INFINITY);
        let mut max = DVec3::splat(f64::NEG_INFINITY);
        for i in 0..8 {
            let c = DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            let w = self.to_world.transform_point3(c);
            min = min.min(w);
            max = max.max(w);
        }
        // Rounded outward to f32.
        let down = |v: DVec3| v.as_vec3().to_array().map(|x| x.next_down());
        let up = |v: DVec3| v.as_vec3().to_array().map(|x| x.next_up());
        Aabb::new(Vec3::from(down(min)).into(), Vec3::from(up(max)).into())
    }

    fn object_bounds(&self) -> (DVec3, DVec3) {
        match self.kind {
            QuadricKind::Sphere {
                radius,
                z_min,
                z_max,
            } => (
                DVec3::new(-radius, -radius, z_min),
                DVec3::new(radius, radius, z_max),
            ),
            QuadricKind::Disk { height, radius, .. } => (
                DVec3::new(-radius, -radius, height),
                DVec3::new(radius, radius, height),
            ),
            QuadricKind::Cylinder {
                radius,
                z_min,
                z_max,
            }
            | QuadricKind::Paraboloid {
                radius,
                z_min,
                z_max,
            } => (
                DVec3::new(-radius, -radius, z_min),
                DVec3::new(radius, radius, z_max),
            ),
            QuadricKind::Cone { height, radius } => (
                DVec3::new(-radius, -radius, 0.0),
                DVec3::new(radius, radius, height),
            ),
            QuadricKind::Hyperboloid { p1, p2, .. } => {
                let r = (p1.x * p1.x + p1.y * p1.y)
                    .sqrt()
                    .max((p2.x * p2.x + p2.y * p2.y).sqrt());
                (
                    DVec3::new(-r, -r, p1.z.min(p2.z)),
                    DVec3::new(r, r, p1.z.max(p2.z)),
                )
            }
        }
    }
}

#[cfg(test)]
impl Quadric {
    /// The object-space hit at pbrt's (u, v) (the inverse of its parameterization).
    fn point_at(&self, u: f64, v: f64) -> ObjectHit {
        let phi = u * self.phi_max;
        let (s, c) = phi.sin_cos();
        let p = match self.kind {
            QuadricKind::Sphere {
                radius,
                z_min,
                z_max,
            } => {
                let (a, b) = ((z_min / radius).acos(), (z_max / radius).acos());
                let theta = a + v * (b - a);
                radius * DVec3::new(theta.sin() * c, theta.sin() * s, theta.cos())
            }
            QuadricKind::Disk {
                height,
                radius,
                inner_radius,
            } => {
                let r = radius - v * (radius - inner_radius);
                DVec3::new(r * c, r * s, height)
            }
            QuadricKind::Cylinder {
                radius,
                z_min,
                z_max,
            } => DVec3::new(radius * c, radius * s, z_min + v * (z_max - z_min)),
            QuadricKind::Cone { height, radius } => {
                let r = radius * (1.0 - v);
                DVec3::new(r * c, r * s, v * height)
            }
            QuadricKind::Paraboloid {
                radius,
                z_min,
                z_max,
            } => {
                let z = z_min + v * (z_max - z_min);
                let r = radius * (z / z_max).sqrt();
                DVec3::new(r * c, r * s, z)
            }
            QuadricKind::Hyperboloid { .. } => unimplemented!("not needed by the tests"),
        };
        ObjectHit { t: 0.0, p, phi }
    }
}

/// atan2(y, x) in [0, 2π).
fn phi_of(x: f64, y: f64) -> f64 {
    let p = y.atan2(x);
    if p < 0.0 {
        p + 2.0 * PI
    } else {
        p
    }
}

/// The real roots of a t² + b t + c = 0, ascending, computed without cancellation.
fn solve(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    if a == 0.0 {
        if b == 0.0 {
            return None;
        }
        let t = -c / b;
        return Some((t, t));
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    let q = if b < 0.0 {
        -0.5 * (b - root)
    } else {
        -0.5 * (b + root)
    };
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(q: &Quadric, o: [f32; 3], d: [f32; 3]) -> Option<f32> {
        q.intersect(Vec3::from(o), Vec3::from(d).normalize(), f32::INFINITY)
    }

    fn placed(kind: QuadricKind, phi_max: f64) -> Quadric {
        Quadric::new(kind, phi_max, DAffine3::IDENTITY)
    }

    #[test]
    fn hits_are_where_the_closed_forms_put_them() {
        let cyl = placed(
            QuadricKind::Cylinder {
                radius: 2.0,
                z_min: -1.0,
                z_max: 1.0,
            },
            360.0,
        );
        assert!((at(&cyl, [5.0, 0.0, 0.5], [-1.0, 0.0, 0.0]).unwrap() - 3.0).abs() < 1e-6);
        assert_eq!(at(&cyl, [5.0, 0.0, 1.5], [-1.0, 0.0, 0.0]), None);
        // From inside, the far wall.
        assert!((at(&cyl, [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]).unwrap() - 2.0).abs() < 1e-6);
        // A 90° sweep: the ray's near side (φ = π) is missing, the far side (φ = 0) is hit.
        let quarter = placed(
            QuadricKind::Cylinder {
                radius: 2.0,
                z_min: -1.0,
                z_max: 1.0,
            },
            90.0,
        );
        assert!((at(&quarter, [-5.0, 0.01, 0.0], [1.0, 0.0, 0.0]).unwrap() - 7.0).abs() < 1e-3);
        let disk = placed(
            QuadricKind::Disk {
                height: 1.0,
                radius: 2.0,
                inner_radius: 0.5,
            },
            360.0,
        );
        assert!((at(&disk, [1.0, 0.0, 4.0], [0.0, 0.0, -1.0]).unwrap() - 3.0).abs() < 1e-6);
        assert_eq!(at(&disk, [0.2, 0.0, 4.0], [0.0, 0.0, -1.0]), None);
        // Cone of base radius 1 at z = 0, apex at z = 2: at z = 1 its radius is 0.5.
        let cone = placed(
            QuadricKind::Cone {
                height: 2.0,
                radius: 1.0,
            },
            360.0,
        );
        assert!((at(&cone, [3.0, 0.0, 1.0], [-1.0, 0.0, 0.0]).unwrap() - 2.5).abs() < 1e-6);
        // Paraboloid z = 2 (x² + y²) (radius 1 at z_max 2): at z = 0.5 its radius is 0.5.
        let par = placed(
            QuadricKind::Paraboloid {
                radius: 1.0,
                z_min: 0.0,
                z_max: 2.0,
            },
            360.0,
        );
        assert!((at(&par, [3.0, 0.0, 0.5], [-1.0, 0.0, 0.0]).unwrap() - 2.5).abs() < 1e-6);
        // A sphere cut at z = 0.5: a ray down the axis enters through the cut, meets the
        // bottom inside.
        let cap = placed(
            QuadricKind::Sphere {
                radius: 1.0,
                z_min: -1.0,
                z_max: 0.5,
            },
            360.0,
        );
        assert!((at(&cap, [0.0, 0.0, 3.0], [0.0, 0.0, -1.0]).unwrap() - 4.0).abs() < 1e-5);
    }

    #[test]
    fn hyperboloid_hits_lie_on_its_implicit_surface() {
        // The segment (1, s, s) is closest to the z axis at z = 0, where pbrt's implicit form
        // has its waist: the swept surface holds both ends (pbrt fits p2 and a point of the
        // line beyond it, so for other segments only those).
        let kind =
            Quadric::hyperboloid(DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.0, 1.0, 1.0)).unwrap();
        let QuadricKind::Hyperboloid { ah, ch, .. } = kind else {
            unreachable!()
        };
        assert!(
            (ah - 1.0).abs() < 1e-9 && (ch - 1.0).abs() < 1e-9,
            "{ah} {ch}"
        );
        for p in [DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.0, 1.0, 1.0)] {
            assert!((ah * (p.x * p.x + p.y * p.y) - ch * p.z * p.z - 1.0).abs() < 1e-9);
        }
        let q = placed(kind, 360.0);
        let o = Vec3::new(4.0, 0.3, 0.6);
        let t = q.intersect(o, -Vec3::X, f32::INFINITY).expect("a hit") as f64;
        let p = o.as_dvec3() - DVec3::X * t;
        assert!(
            (ah * (p.x * p.x + p.y * p.y) - ch * p.z * p.z - 1.0).abs() < 1e-5,
            "{p}"
        );
    }

    /// Areas against a sum of small patches: |∂p/∂u × ∂p/∂v| over (u, v).
    #[test]
    fn areas_match_the_surface_integral() {
        let shapes = [
            QuadricKind::Sphere {
                radius: 1.5,
                z_min: -0.5,
                z_max: 1.0,
            },
            QuadricKind::Disk {
                height: 0.0,
                radius: 2.0,
                inner_radius: 0.5,
            },
            QuadricKind::Cylinder {
                radius: 0.7,
                z_min: 0.0,
                z_max: 2.0,
            },
            QuadricKind::Cone {
                height: 2.0,
                radius: 0.8,
            },
            QuadricKind::Paraboloid {
                radius: 1.0,
                z_min: 0.2,
                z_max: 2.0,
            },
        ];
        for kind in shapes {
            let q = Quadric::new(kind, 250.0, DAffine3::from_scale(DVec3::splat(1.5)));
            let o = Quadric::new(kind, 250.0, DAffine3::IDENTITY);
            let n = 400;
            let mut sum = 0.0;
            for j in 0..n {
                for i in 0..n {
                    let (u, v) = ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
                    let h = o.point_at(u, v);
                    let (_, dpdu, dpdv) = o.parameterization(&h);
                    sum += dpdu.cross(dpdv).length() / (n * n) as f64;
                }
            }
            let want = sum * 1.5 * 1.5;
            let got = q.area().unwrap();
            assert!(
                (got / want - 1.0).abs() < 1e-3,
                "{kind:?}: {got} against {want}"
            );
        }
    }

    #[test]
    fn area_samples_lie_on_the_surface_with_its_normal() {
        let m = DAffine3::from_translation(DVec3::new(1.0, 2.0, 3.0))
            * DAffine3::from_rotation_x(0.7)
            * DAffine3::from_scale(DVec3::splat(2.0));
        let cyl = Quadric::new(
            QuadricKind::Cylinder {
                radius: 0.5,
                z_min: -1.0,
                z_max: 1.0,
            },
            360.0,
            m,
        );
        let disk = Quadric::new(
            QuadricKind::Disk {
                height: 0.5,
                radius: 1.0,
                inner_radius: 0.0,
            },
            360.0,
            m,
        );
        for u in [
            Vec2::new(0.1, 0.2),
            Vec2::new(0.7, 0.9),
            Vec2::new(0.5, 0.5),
        ] {
            let s = cyl.sample_area(u).unwrap();
            let local = cyl.to_object.transform_point3(s.p.as_dvec3());
            assert!(((local.x * local.x + local.y * local.y).sqrt() - 0.5).abs() < 1e-5);
            let radial = DVec3::new(local.x, local.y, 0.0).normalize();
            let n_obj = (cyl.to_object.matrix3 * s.n.as_dvec3()).normalize();
            assert!(n_obj.dot(radial) > 0.9999, "{n_obj} {radial}");
            let d = disk.sample_area(u).unwrap();
            let local = disk.to_object.transform_point3(d.p.as_dvec3());
            assert!((local.z - 0.5).abs() < 1e-5 && local.truncate().length() <= 1.0 + 1e-6);
        }
        assert!(Quadric::new(
            QuadricKind::Cone {
                height: 1.0,
                radius: 1.0
            },
            360.0,
            m
        )
        .sample_area(Vec2::ZERO)
        .is_none());
    }
}
