//! Texture coordinates of a surface point (pbrt-v3's TextureMapping2D and IdentityMapping3D).

use super::TexturePoint;
use crate::core::error::Result;
use crate::core::geometry::spherical_phi;
use crate::core::params::Params;
use glam::{Mat4, Vec2, Vec3};
use std::f32::consts::PI;

/// How a 2D texture finds (s, t) at a surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mapping2D {
    /// (s, t) = (su·u + du, sv·v + dv) from the surface's (u, v).
    Uv {
        /// `[uscale, vscale]`.
        scale: Vec2,
        /// `[udelta, vdelta]`.
        delta: Vec2,
    },
    /// θ/π and φ/2π of the direction from the texture space's origin.
    Spherical {
        /// World to texture space.
        to_texture: Mat4,
    },
    /// ((π + atan2(y, x))/2π, z) in texture space.
    Cylindrical {
        /// World to texture space.
        to_texture: Mat4,
    },
    /// (ds + p·v1, dt + p·v2) of the world point (pbrt-v3 ignores the texture's transform here).
    Planar {
        /// The s axis.
        v1: Vec3,
        /// The t axis.
        v2: Vec3,
        /// `[udelta, vdelta]`.
        delta: Vec2,
    },
}

impl Mapping2D {
    /// `mapping` (default `uv`) and its keys; `to_texture` is the inverse of the texture's
    /// `transform`.
    pub fn from_params(p: &Params, to_texture: Mat4) -> Result<Self> {
        let delta = Vec2::new(p.f32("udelta", 0.0)?, p.f32("vdelta", 0.0)?);
        Ok(match p.opt_string("mapping")?.unwrap_or("uv") {
            "uv" => Mapping2D::Uv {
                scale: Vec2::new(p.f32("uscale", 1.0)?, p.f32("vscale", 1.0)?),
                delta,
            },
            "spherical" => Mapping2D::Spherical { to_texture },
            "cylindrical" => Mapping2D::Cylindrical { to_texture },
            "planar" => Mapping2D::Planar {
                v1: p.vec3("v1", Vec3::X)?,
                v2: p.vec3("v2", Vec3::Y)?,
                delta,
            },
            other => {
                return Err(p.error(
                    "mapping",
                    format!(
                        "unknown mapping \"{other}\"; valid: uv, spherical, cylindrical, planar"
                    ),
                ))
            }
        })
    }

    /// (s, t) at `at`.
    pub fn map(&self, at: &TexturePoint) -> Vec2 {
        self.st(at.p, at.uv)
    }

    fn st(&self, p: Vec3, uv: Vec2) -> Vec2 {
        match *self {
            Mapping2D::Uv { scale, delta } => scale * uv + delta,
            Mapping2D::Spherical { to_texture } => {
                let d = to_texture.transform_point3(p).normalize_or_zero();
                let theta = d.z.clamp(-1.0, 1.0).acos();
                Vec2::new(theta / PI, spherical_phi(d.y, d.x) / (2.0 * PI))
            }
            Mapping2D::Cylindrical { to_texture } => {
                let q = to_texture.transform_point3(p);
                Vec2::new((PI + q.y.atan2(q.x)) / (2.0 * PI), q.z)
            }
            Mapping2D::Planar { v1, v2, delta } => delta + Vec2::new(p.dot(v1), p.dot(v2)),
        }
    }

    /// (s, t) at `at`, and its change along the film's x and y (pbrt-v3's dstdx, dstdy):
    /// exact for `uv` and `planar`, finite differences over a tenth (spherical) or a
    /// hundredth (cylindrical) of the footprint, as pbrt-v3 takes them.
    pub fn map_with_footprint(&self, at: &TexturePoint) -> (Vec2, [Vec2; 2]) {
        let st = self.map(at);
        let f = &at.footprint;
        let dst = match *self {
            Mapping2D::Uv { scale, .. } => [scale * f.duvdx, scale * f.duvdy],
            Mapping2D::Planar { v1, v2, .. } => {
                let along = |d: Vec3| Vec2::new(d.dot(v1), d.dot(v2));
                [along(f.dpdx), along(f.dpdy)]
            }
            Mapping2D::Spherical { .. } | Mapping2D::Cylindrical { .. } => {
                let delta = if matches!(self, Mapping2D::Spherical { .. }) {
                    0.1
                } else {
                    0.01
                };
                let diff = |d: Vec3| {
                    let mut ds = (self.st(at.p + delta * d, at.uv) - st) / delta;
                    // Across the seam of the second coordinate's wrap, the short way round.
                    if ds.y > 0.5 {
                        ds.y = 1.0 - ds.y;
                    } else if ds.y < -0.5 {
                        ds.y = -(ds.y + 1.0);
                    }
                    ds
                };
                [diff(f.dpdx), diff(f.dpdy)]
            }
        };
        (st, dst)
    }
}

/// A 3D texture's point: the world point in texture space (pbrt's IdentityMapping3D).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mapping3D {
    /// World to texture space.
    pub to_texture: Mat4,
}

impl Mapping3D {
    /// The texture-space point of `at`.
    pub fn map(&self, at: &TexturePoint) -> Vec3 {
        self.to_texture.transform_point3(at.p)
    }

    /// The texture-space point of `at` and its change along the film's x and y.
    pub fn map_with_footprint(&self, at: &TexturePoint) -> (Vec3, [Vec3; 2]) {
        let f = &at.footprint;
        let along = |d: Vec3| self.to_texture.transform_vector3(d);
        (self.map(at), [along(f.dpdx), along(f.dpdy)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(p: Vec3, uv: Vec2) -> TexturePoint {
        TexturePoint {
            p,
            uv,
            footprint: Default::default(),
        }
    }

    #[test]
    fn each_mapping_follows_its_formula() {
        let uv = Mapping2D::Uv {
            scale: Vec2::new(2.0, 3.0),
            delta: Vec2::new(0.5, -1.0),
        };
        assert_eq!(
            uv.map(&at(Vec3::ZERO, Vec2::new(0.25, 0.5))),
            Vec2::new(1.0, 0.5)
        );
        let sph = Mapping2D::Spherical {
            to_texture: Mat4::from_translation(Vec3::new(0.0, 0.0, -5.0)),
        };
        // The world point (0, 1, 5) is +y of the texture origin: θ = π/2, φ = π/2.
        let st = sph.map(&at(Vec3::new(0.0, 1.0, 5.0), Vec2::ZERO));
        assert!((st - Vec2::new(0.5, 0.25)).length() < 1e-6, "{st}");
        let cyl = Mapping2D::Cylindrical {
            to_texture: Mat4::IDENTITY,
        };
        let st = cyl.map(&at(Vec3::new(-1.0, -1e-9, 2.0), Vec2::ZERO));
        assert!((st - Vec2::new(0.0, 2.0)).length() < 1e-6, "{st}");
        let planar = Mapping2D::Planar {
            v1: Vec3::X,
            v2: Vec3::Z,
            delta: Vec2::new(1.0, 0.0),
        };
        let st = planar.map(&at(Vec3::new(2.0, 9.0, 3.0), Vec2::ZERO));
        assert_eq!(st, Vec2::new(3.0, 3.0));
    }
}
