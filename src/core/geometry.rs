//! Rays, surface points and the robust ray-origin offset that keeps spawned rays off their surface.

use glam::Vec3;

/// A ray with a unit direction; hits are searched for in (0, t_max). Laid out as seven
/// floats in field order, which the packet traversal's gather reads
/// ([`crate::scene::packet::PacketRays`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// Largest distance that counts as a hit.
    pub t_max: f32,
}

impl Ray {
    /// A ray of unlimited length; `dir` is normalized here.
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Ray {
            origin,
            dir: dir.normalize(),
            t_max: f32::INFINITY,
        }
    }

    /// The point at distance `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// The rays through the film points one pixel to the right and one pixel down of a camera
/// ray's (pbrt-v3's ray differentials), for the footprint a texture lookup filters over.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayDifferential {
    /// Origin and unit direction of the ray one pixel to the right.
    pub rx: (Vec3, Vec3),
    /// Origin and unit direction of the ray one pixel down.
    pub ry: (Vec3, Vec3),
}

impl RayDifferential {
    /// The differentials moved toward `ray` by `s` (pbrt-v3's ScaleDifferentials: a pixel's
    /// n samples each cover 1/√n of it).
    pub fn scaled(self, ray: &Ray, s: f32) -> Self {
        let toward = |(o, d): (Vec3, Vec3)| {
            (
                ray.origin + (o - ray.origin) * s,
                ray.dir + (d - ray.dir) * s,
            )
        };
        RayDifferential {
            rx: toward(self.rx),
            ry: toward(self.ry),
        }
    }
}

/// pbrt's SphericalPhi of a direction's (x, y): atan2(y, x) in [0, 2π).
pub fn spherical_phi(y: f32, x: f32) -> f32 {
    let p = y.atan2(x);
    if p < 0.0 {
        p + 2.0 * std::f32::consts::PI
    } else {
        p
    }
}

/// pbrt's γ(n): a bound on the relative error of n floating-point operations.
pub fn gamma(n: f32) -> f32 {
    let e = f32::EPSILON * 0.5;
    n * e / (1.0 - n * e)
}

/// A point on a surface with the bound on its floating-point error.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// The point, as computed (within `p_error` of the true surface point).
    pub p: Vec3,
    /// Conservative absolute error of `p`, per axis.
    pub p_error: Vec3,
    /// Unit geometric normal.
    pub n: Vec3,
}

impl SurfacePoint {
    /// Offsets `p` past its error box along `n`, on the side `w` points to (pbrt's
    /// OffsetRayOrigin), so that a ray leaving in `w` cannot re-hit the same surface.
    pub fn offset_origin(&self, w: Vec3) -> Vec3 {
        let d = self.n.abs().dot(self.p_error);
        let mut offset = self.n * d;
        if w.dot(self.n) < 0.0 {
            offset = -offset;
        }
        let po = self.p + offset;
        // Round away from p so the rounding of the addition cannot undo the offset.
        let away = |x: f32, o: f32| {
            if o > 0.0 {
                x.next_up()
            } else if o < 0.0 {
                x.next_down()
            } else {
                x
            }
        };
        Vec3::new(
            away(po.x, offset.x),
            away(po.y, offset.y),
            away(po.z, offset.z),
        )
    }

    /// A ray leaving the surface in direction `w`.
    pub fn spawn(&self, w: Vec3) -> Ray {
        Ray::new(self.offset_origin(w), w)
    }

    /// A shadow ray toward a point light or another surface point, stopping just short of it.
    pub fn spawn_to(&self, target: Vec3) -> Option<Ray> {
        let origin = self.offset_origin(target - self.p);
        let d = target - origin;
        let len = d.length();
        (len > 0.0 && len.is_finite()).then(|| Ray {
            origin,
            dir: d / len,
            t_max: len * (1.0 - SHADOW_EPSILON),
        })
    }

    /// A shadow ray toward another surface point, both ends offset.
    pub fn spawn_to_surface(&self, target: &SurfacePoint) -> Option<Ray> {
        let origin = self.offset_origin(target.p - self.p);
        let end = target.offset_origin(origin - target.p);
        let d = end - origin;
        let len = d.length();
        (len > 0.0 && len.is_finite()).then(|| Ray {
            origin,
            dir: d / len,
            t_max: len * (1.0 - SHADOW_EPSILON),
        })
    }
}

/// Fraction of a shadow ray's length left out at its far end (pbrt's ShadowEpsilon).
pub const SHADOW_EPSILON: f32 = 1e-4;

/// An orthonormal frame around a unit normal, for moving directions to and from the
/// shading space in which the BSDF lives (normal = +z).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// First tangent.
    pub s: Vec3,
    /// Second tangent.
    pub t: Vec3,
    /// The normal.
    pub n: Vec3,
}

impl Frame {
    /// A frame whose z axis is the unit vector `n`.
    pub fn from_normal(n: Vec3) -> Self {
        let (s, t) = n.any_orthonormal_pair();
        Frame { s, t, n }
    }

    /// World direction to local.
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    /// Local direction to world.
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}
