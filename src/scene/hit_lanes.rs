//! A packet's hits as lanes (structure of arrays), where every hit is on a plain triangle:
//! a triangle whose material is one untextured, isotropic lobe set without emission. There a
//! hit needs only its point, normals and shading frame, made here for all lanes at once with
//! the same IEEE operations as [`World::intersect`] and [`Frame::from_normal`] per hit.
//!
//! [`Frame::from_normal`]: crate::core::geometry::Frame::from_normal

use crate::core::geometry::{gamma, Ray, SurfacePoint};
use crate::core::lanes::{F8, M8, N, V8};
use crate::scene::accel::Hit;
use crate::scene::material::Material;
use crate::scene::shape::{Geometry, NO_LIGHT};
use crate::scene::world::World;
use glam::Vec3;

/// The hits of a packet's rays, each on a plain triangle or a miss.
pub struct HitLanes<'a> {
    /// Each hit's material (none where the ray missed).
    pub material: [Option<&'a Material>; N],
    /// The points, as `Intersection::point.p`.
    pub p: V8,
    /// Their error bounds.
    pub p_error: V8,
    /// Geometric normals, on the shading normal's side.
    pub n: V8,
    /// The shading frame: tangents `s`, `t` and the shading normal `ns`.
    pub s: V8,
    /// Second tangent.
    pub t: V8,
    /// Unit shading normal.
    pub ns: V8,
    /// Directions toward the rays' origins (−dir).
    pub wo: V8,
}

impl HitLanes<'_> {
    /// Lane `k`'s surface point.
    pub fn point(&self, k: usize) -> SurfacePoint {
        SurfacePoint {
            p: self.p.lane(k),
            p_error: self.p_error.lane(k),
            n: self.n.lane(k),
        }
    }

    /// Each lane's [`SurfacePoint::offset_origin`] toward `w`: the point moved past its
    /// error box along the normal, on `w`'s side, then one float further from the point.
    #[inline(always)]
    pub fn offset_origins(&self, w: Vec3) -> V8 {
        let d = self.n.abs().dot(self.p_error);
        let offset = self.n.scale(d);
        let zero = F8::splat(0.0);
        let behind = V8::splat(w).dot(self.n).lt(zero);
        let offset = V8::select(behind, -offset, offset);
        let po = self.p + offset;
        V8 {
            x: away(po.x, offset.x),
            y: away(po.y, offset.y),
            z: away(po.z, offset.z),
        }
    }

    /// Directions `w` (world) in each lane's shading frame (`Frame::to_local`).
    #[inline(always)]
    pub fn to_local(&self, w: V8) -> V8 {
        V8 {
            x: w.dot(self.s),
            y: w.dot(self.t),
            z: w.dot(self.ns),
        }
    }
}

/// `x` moved one float the way `o` points: up where `o` is positive, down where it is
/// negative, kept where it is zero. A function rather than a closure, so that it is inlined
/// into the AVX2 callers (the closure was compiled apart, for SSE).
#[inline(always)]
fn away(x: F8, o: F8) -> F8 {
    let zero = F8::splat(0.0);
    F8::select(
        o.gt(zero),
        x.next_up(),
        F8::select(o.lt(zero), x.next_down(), x),
    )
}

impl World {
    /// `rays`' hits (at most [`N`], from [`World::trace_packet`]) as lanes handed to `shade`,
    /// if every hit is on a plain triangle; `None` (and `shade` not called) otherwise. The
    /// lanes are lent rather than returned: they are most of a kilobyte.
    pub fn plain_hit_lanes<R>(
        &self,
        rays: &[Ray],
        hits: &[Option<Hit>],
        shade: impl FnOnce(&HitLanes<'_>) -> R,
    ) -> Option<R> {
        let mut g = Gathered::default();
        let mut material = [None; N];
        for (k, (hit, ray)) in hits.iter().zip(rays).enumerate() {
            let wo = -ray.dir;
            (g.wo[0].0[k], g.wo[1].0[k], g.wo[2].0[k]) = (wo.x, wo.y, wo.z);
            let Some(hit) = hit else {
                continue;
            };
            let prim = &self.accel().primitives()[hit.prim as usize];
            let Geometry::Triangle(tri) = &prim.geometry else {
                return None;
            };
            if prim.light != NO_LIGHT {
                return None;
            }
            material[k] = Some(self.plain_material(prim.material as usize)?);
            (g.u.0[k], g.v.0[k]) = (hit.record.uv.x, hit.record.uv.y);
            g.set_corners(k, &tri.p);
            if let Some(normals) = self.vertex_normals(tri) {
                g.shaded.set(k, true);
                g.set_normals(k, &normals);
            }
        }
        Some(g.lanes(material, shade))
    }
}

/// A packet's triangle data, lane by lane, before the arithmetic.
#[derive(Default)]
struct Gathered {
    shaded: M8,
    u: F8,
    v: F8,
    /// [vertex][axis].
    corner: [[F8; 3]; 3],
    normal: [[F8; 3]; 3],
    wo: [F8; 3],
}

impl Gathered {
    fn set_corners(&mut self, k: usize, p: &[Vec3; 3]) {
        for (c, p) in self.corner.iter_mut().zip(p) {
            (c[0].0[k], c[1].0[k], c[2].0[k]) = (p.x, p.y, p.z);
        }
    }

    fn set_normals(&mut self, k: usize, n: &[Vec3; 3]) {
        for (c, n) in self.normal.iter_mut().zip(n) {
            (c[0].0[k], c[1].0[k], c[2].0[k]) = (n.x, n.y, n.z);
        }
    }

    /// The lanes' points, normals and frames: `Triangle::point_at`, `Triangle::normal`, the
    /// vertex normals' barycentric mean normalized (the geometric normal where there is
    /// none, or it is zero; else the geometric normal turned to its side), and the frame
    /// `Frame::from_normal` makes around it, handed to `shade`.
    fn lanes<'a, R>(
        &self,
        material: [Option<&'a Material>; N],
        shade: impl FnOnce(&HitLanes<'a>) -> R,
    ) -> R {
        #[cfg(target_arch = "x86_64")]
        if crate::core::cpu::has_avx2() {
            // SAFETY: the processor has AVX2.
            return unsafe { self.lanes_avx2(material, shade) };
        }
        shade(&self.lanes_in(material))
    }

    /// [`Gathered::lanes`] in AVX2 registers: the same operations, eight lanes at once.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn lanes_avx2<'a, R>(
        &self,
        material: [Option<&'a Material>; N],
        shade: impl FnOnce(&HitLanes<'a>) -> R,
    ) -> R {
        shade(&self.lanes_in(material))
    }

    #[inline(always)]
    fn lanes_in<'a>(&self, material: [Option<&'a Material>; N]) -> HitLanes<'a> {
        // Plain functions, not closures or array maps, so that all of it is inlined into
        // the AVX2 caller.
        let [p0, p1, p2] = vectors(&self.corner);
        let (u, v) = (self.u, self.v);
        let b = [F8::splat(1.0) - u - v, u, v];
        let p = barycentric(&[p0, p1, p2], &b);
        let err = p0.scale(b[0]).abs() + p1.scale(u).abs() + p2.scale(v).abs();
        let p_error = err.scale(F8::splat(gamma(7.0)));
        let n = (p1 - p0).cross(p2 - p0).normalize_or_zero();
        let interpolated = barycentric(&vectors(&self.normal), &b).normalize_or_zero();
        let zero = F8::default();
        let zero_length =
            interpolated.x.equals(zero) & interpolated.y.equals(zero) & interpolated.z.equals(zero);
        let usable = self.shaded & !zero_length;
        let behind = n.dot(interpolated).lt(zero);
        let turned = usable & behind;
        let ns = V8::select(usable, interpolated, n);
        let (s, t) = ns.any_orthonormal_pair();
        HitLanes {
            material,
            p,
            p_error,
            n: V8::select(turned, -n, n),
            s,
            t,
            ns,
            wo: vector(self.wo),
        }
    }
}

#[inline(always)]
fn vector([x, y, z]: [F8; 3]) -> V8 {
    V8 { x, y, z }
}

#[inline(always)]
fn vectors(v: &[[F8; 3]; 3]) -> [V8; 3] {
    [vector(v[0]), vector(v[1]), vector(v[2])]
}

/// The barycentric mean `a0 b0 + a1 b1 + a2 b2`, summed in that order.
#[inline(always)]
fn barycentric(a: &[V8; 3], b: &[F8; 3]) -> V8 {
    a[0].scale(b[0]) + a[1].scale(b[1]) + a[2].scale(b[2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn offset_origins_are_each_points_offset_origin_bit_for_bit() {
        let mut rng = rand_pcg::Pcg32::seed_from_u64(11);
        let mut v = |scale: f32| {
            Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ) * scale
        };
        for round in 0..200 {
            let mut p: [Vec3; N] = std::array::from_fn(|_| v(100.0));
            let mut p_error: [Vec3; N] = std::array::from_fn(|_| v(1e-4).abs());
            let mut n: [Vec3; N] = std::array::from_fn(|_| v(1.0).normalize());
            // Normals along an axis (offsets of zero), points at zero, no error.
            (n[0], n[1], n[2]) = (Vec3::X, -Vec3::Y, Vec3::new(0.0, -0.0, 1.0));
            (p[3], p_error[4]) = (Vec3::ZERO, Vec3::ZERO);
            let lanes = HitLanes {
                material: [None; N],
                p: V8::from_lanes(&p),
                p_error: V8::from_lanes(&p_error),
                n: V8::from_lanes(&n),
                s: V8::default(),
                t: V8::default(),
                ns: V8::default(),
                wo: V8::default(),
            };
            let w = if round % 5 == 0 {
                Vec3::Z
            } else {
                v(1.0).normalize()
            };
            let got = lanes.offset_origins(w);
            for k in 0..N {
                let want = lanes.point(k).offset_origin(w);
                let bits = |v: Vec3| v.to_array().map(f32::to_bits);
                assert_eq!(bits(got.lane(k)), bits(want), "lane {k}, w {w}");
            }
        }
    }
}
