//! Textures with pbrt-v3's semantics (its src/textures): values that vary over a surface and
//! feed a material's parameters (Kd, Ks, Kr, Kt, roughness, sigma) or other textures.
//!
//! A parameter that may be textured is a [`TexRef`]: a constant, or an index into the world's
//! [`Textures`]. Every texture evaluates to RGB; a float parameter reads the mean of the three
//! channels (equal for every float texture). A lookup's [`Footprint`] comes from the camera
//! ray's differentials: image maps (through their [`mipmap::MipMap`]), the closed-form
//! checkerboard and the noise textures filter over it as pbrt-v3's do; rays that did not
//! leave the camera have a zero footprint (a point sample).
//!
//! `read` holds the plugins' constructors (the `TEXTURES` registry), `mapping` the 2D and 3D
//! texture coordinates, `image` the image files, `mipmap` their pyramids and filters,
//! `noise` Perlin noise and its octave sums.

pub mod image;
pub mod mapping;
pub mod mipmap;
pub mod noise;
pub mod read;

use glam::{Vec2, Vec3};
use image::ImageMap;
use mapping::{Mapping2D, Mapping3D};

/// Where a texture is looked up: the world point and the surface's (u, v), with the
/// footprint of the lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexturePoint {
    /// World-space point.
    pub p: Vec3,
    /// Surface parameterization: a mesh's vertex UVs interpolated, pbrt's (0,0), (1,0),
    /// (1,1) per triangle without them; a sphere's (φ/2π, 1 − θ/π) in its own frame.
    pub uv: Vec2,
    /// How the point and (u, v) change across the sample's share of a pixel.
    pub footprint: Footprint,
}

/// The change of a surface point and of its (u, v) from a camera ray to its differentials
/// (pbrt-v3's dpdx, dpdy, dudx, ...): what a texture lookup filters over. Zero where the ray
/// has no differentials (a point sample, as pbrt-v3 for rays that did not leave the camera).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Footprint {
    /// ∂p/∂x and ∂p/∂y (x, y: the film's axes).
    pub dpdx: Vec3,
    /// See `dpdx`.
    pub dpdy: Vec3,
    /// (∂u/∂x, ∂v/∂x).
    pub duvdx: Vec2,
    /// (∂u/∂y, ∂v/∂y).
    pub duvdy: Vec2,
}

/// A parameter's value: a constant, or a texture of the world's table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TexRef {
    /// The same everywhere.
    Value(Vec3),
    /// Index into [`Textures`].
    Texture(u32),
}

/// One texture. The variants are pbrt-v3's texture plugins.
#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    /// `constant`: `value`.
    Constant(Vec3),
    /// `scale`: tex1 · tex2.
    Scale(TexRef, TexRef),
    /// `mix`: (1 − amount)·tex1 + amount·tex2.
    Mix {
        /// At amount 0.
        tex1: TexRef,
        /// At amount 1.
        tex2: TexRef,
        /// The blend (float).
        amount: TexRef,
    },
    /// `checkerboard`, dimension 2: tex1 where ⌊s⌋ + ⌊t⌋ is even, else tex2.
    Checkerboard {
        /// (s, t).
        map: Mapping2D,
        /// Even squares.
        tex1: TexRef,
        /// Odd squares.
        tex2: TexRef,
        /// pbrt's `aamode` `closedform`: the squares box-filtered over the lookup's
        /// footprint (else a point sample).
        closed_form: bool,
    },
    /// `checkerboard`, dimension 3: tex1 where ⌊x⌋ + ⌊y⌋ + ⌊z⌋ is even, else tex2.
    Checkerboard3D {
        /// The texture-space point.
        map: Mapping3D,
        /// Even cells.
        tex1: TexRef,
        /// Odd cells.
        tex2: TexRef,
    },
    /// `imagemap`: the image at (s, t).
    Image {
        /// (s, t).
        map: Mapping2D,
        /// Texels and wrap mode.
        image: ImageMap,
    },
    /// `uv`: (s − ⌊s⌋, t − ⌊t⌋, 0).
    Uv {
        /// (s, t).
        map: Mapping2D,
    },
    /// `bilerp`: the bilinear blend of v00, v01, v10, v11 at (s, t).
    Bilerp {
        /// (s, t).
        map: Mapping2D,
        /// v00, v01, v10, v11.
        corners: [Vec3; 4],
    },
    /// `dots`: pbrt's randomly placed and shifted dots of radius 0.35 on the unit grid.
    Dots {
        /// (s, t).
        map: Mapping2D,
        /// Inside a dot.
        inside: TexRef,
        /// Elsewhere.
        outside: TexRef,
    },
    /// `fbm`: fractional Brownian motion.
    Fbm {
        /// The texture-space point.
        map: Mapping3D,
        /// Amplitude ratio between octaves (`roughness`).
        omega: f32,
        /// Octaves.
        octaves: u32,
    },
    /// `wrinkled`: turbulence.
    Wrinkled {
        /// The texture-space point.
        map: Mapping3D,
        /// Amplitude ratio between octaves (`roughness`).
        omega: f32,
        /// Octaves.
        octaves: u32,
    },
    /// `windy`: |fbm(0.1 p, 3 octaves)| · fbm(p, 6 octaves).
    Windy {
        /// The texture-space point.
        map: Mapping3D,
    },
    /// `marble`: pbrt's marble colour spline along y + variation · fbm.
    Marble {
        /// The texture-space point.
        map: Mapping3D,
        /// Amplitude ratio between octaves (`roughness`).
        omega: f32,
        /// Octaves.
        octaves: u32,
        /// Point scale.
        scale: f32,
        /// Weight of the fbm.
        variation: f32,
    },
}

/// The world's textures; [`TexRef::Texture`] indexes them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Textures {
    list: Vec<Texture>,
}

impl Textures {
    /// A table of `list`.
    pub fn new(list: Vec<Texture>) -> Self {
        Textures { list }
    }

    /// Number of textures.
    pub fn len(&self) -> usize {
        self.list.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Whether some texture filters over the lookup's footprint (a closed-form checkerboard,
    /// an image, noise), so that hits need one.
    pub fn use_footprints(&self) -> bool {
        self.list.iter().any(|t| match t {
            Texture::Checkerboard { closed_form, .. } => *closed_form,
            Texture::Image { .. }
            | Texture::Fbm { .. }
            | Texture::Wrinkled { .. }
            | Texture::Windy { .. }
            | Texture::Marble { .. } => true,
            _ => false,
        })
    }

    /// The value of `r` at `at`.
    pub fn eval(&self, r: TexRef, at: &TexturePoint) -> Vec3 {
        match r {
            TexRef::Value(v) => v,
            TexRef::Texture(i) => self.eval_texture(&self.list[i as usize], at),
        }
    }

    /// A float parameter's value: the mean of the channels.
    pub fn eval_float(&self, r: TexRef, at: &TexturePoint) -> f32 {
        let v = self.eval(r, at);
        (v.x + v.y + v.z) / 3.0
    }

    fn eval_texture(&self, t: &Texture, at: &TexturePoint) -> Vec3 {
        let pick = |even: bool, a: TexRef, b: TexRef| self.eval(if even { a } else { b }, at);
        match t {
            Texture::Constant(v) => *v,
            Texture::Scale(a, b) => self.eval(*a, at) * self.eval(*b, at),
            Texture::Mix { tex1, tex2, amount } => {
                let amt = self.eval_float(*amount, at);
                (1.0 - amt) * self.eval(*tex1, at) + amt * self.eval(*tex2, at)
            }
            Texture::Checkerboard {
                map,
                tex1,
                tex2,
                closed_form,
            } => {
                let (st, dst) = map.map_with_footprint(at);
                let area = checker_odd_share(st, dst).filter(|_| *closed_form);
                match area {
                    Some(a) => (1.0 - a) * self.eval(*tex1, at) + a * self.eval(*tex2, at),
                    None => pick(is_even(st.x.floor() + st.y.floor()), *tex1, *tex2),
                }
            }
            Texture::Checkerboard3D { map, tex1, tex2 } => {
                let q = map.map(at).floor();
                pick(is_even(q.x + q.y + q.z), *tex1, *tex2)
            }
            Texture::Image { map, image } => {
                let (st, dst) = map.map_with_footprint(at);
                image.lookup(st, dst)
            }
            Texture::Uv { map } => {
                let st = map.map(at);
                (st - st.floor()).extend(0.0)
            }
            Texture::Bilerp { map, corners } => {
                let st = map.map(at);
                let [v00, v01, v10, v11] = *corners;
                let (s, t) = (st.x, st.y);
                (1.0 - s) * (1.0 - t) * v00
                    + (1.0 - s) * t * v01
                    + s * (1.0 - t) * v10
                    + s * t * v11
            }
            Texture::Dots {
                map,
                inside,
                outside,
            } => pick(noise::in_dot(map.map(at)), *inside, *outside),
            Texture::Fbm {
                map,
                omega,
                octaves,
            } => {
                let (p, dp) = map.map_with_footprint(at);
                Vec3::splat(noise::fbm(p, dp, *omega, *octaves))
            }
            Texture::Wrinkled {
                map,
                omega,
                octaves,
            } => {
                let (p, dp) = map.map_with_footprint(at);
                Vec3::splat(noise::turbulence(p, dp, *omega, *octaves))
            }
            Texture::Windy { map } => {
                let (p, dp) = map.map_with_footprint(at);
                let wind = noise::fbm(0.1 * p, dp.map(|d| 0.1 * d), 0.5, 3).abs();
                Vec3::splat(wind * noise::fbm(p, dp, 0.5, 6))
            }
            Texture::Marble {
                map,
                omega,
                octaves,
                scale,
                variation,
            } => {
                let (p, dp) = map.map_with_footprint(at);
                let (p, dp) = (p * *scale, dp.map(|d| d * *scale));
                noise::marble(p.y + variation * noise::fbm(p, dp, *omega, *octaves))
            }
        }
    }

    /// The first texture that reaches itself through its inputs, if any (a cycle, which
    /// named references can make).
    pub fn find_cycle(&self) -> Option<u32> {
        // 0 = unvisited, 1 = on the path, 2 = done.
        let mut state = vec![0u8; self.list.len()];
        (0..self.list.len() as u32).find(|&i| self.reaches_cycle(i, &mut state))
    }

    fn reaches_cycle(&self, i: u32, state: &mut [u8]) -> bool {
        match state[i as usize] {
            1 => return true,
            2 => return false,
            _ => {}
        }
        state[i as usize] = 1;
        let cyclic = inputs(&self.list[i as usize])
            .iter()
            .any(|r| matches!(r, TexRef::Texture(j) if self.reaches_cycle(*j, state)));
        state[i as usize] = 2;
        cyclic
    }
}

/// The share of a box around (s, t), of half-widths the largest |∂s| and |∂t| of `dst`, that
/// lies in odd squares (pbrt-v3's closed-form checkerboard: the box filter's integral over
/// each axis, combined as two independent square waves); `None` where the box lies in one
/// square, which pbrt-v3 point-samples.
fn checker_odd_share(st: Vec2, dst: [Vec2; 2]) -> Option<f32> {
    let ds = dst[0].x.abs().max(dst[1].x.abs());
    let dt = dst[0].y.abs().max(dst[1].y.abs());
    let (s0, s1, t0, t1) = (st.x - ds, st.x + ds, st.y - dt, st.y + dt);
    if s0.floor() == s1.floor() && t0.floor() == t1.floor() {
        return None;
    }
    // ∫ of the square wave that is 1 on odd cells, from 0 to x.
    let bump_int = |x: f32| {
        let h = (x / 2.0).floor();
        h + 2.0 * (x / 2.0 - h - 0.5).max(0.0)
    };
    // One axis's share of odd cells; a zero width (whose box pbrt-v3 divides by zero) is
    // that axis's point value.
    let share = |a0: f32, a1: f32, d: f32, a: f32| {
        if d > 0.0 {
            (bump_int(a1) - bump_int(a0)) / (2.0 * d)
        } else {
            f32::from(u8::from(!is_even(a.floor())))
        }
    };
    let (sint, tint) = (share(s0, s1, ds, st.x), share(t0, t1, dt, st.y));
    let area = sint + tint - 2.0 * sint * tint;
    // A box wider than two squares: pbrt-v3 takes the average.
    Some(if ds > 1.0 || dt > 1.0 { 0.5 } else { area })
}

/// Whether a sum of floors is even (pbrt's `(int)` sum `% 2 == 0`; negatives included).
fn is_even(sum: f32) -> bool {
    (sum as i64).rem_euclid(2) == 0
}

/// The textures a texture reads.
fn inputs(t: &Texture) -> Vec<TexRef> {
    match t {
        Texture::Scale(a, b) => vec![*a, *b],
        Texture::Mix { tex1, tex2, amount } => vec![*tex1, *tex2, *amount],
        Texture::Checkerboard { tex1, tex2, .. } | Texture::Checkerboard3D { tex1, tex2, .. } => {
            vec![*tex1, *tex2]
        }
        Texture::Dots {
            inside, outside, ..
        } => vec![*inside, *outside],
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_uv(u: f32, v: f32) -> TexturePoint {
        TexturePoint {
            p: Vec3::ZERO,
            uv: Vec2::new(u, v),
            footprint: Footprint::default(),
        }
    }

    const UV: Mapping2D = Mapping2D::Uv {
        scale: Vec2::new(4.0, 4.0),
        delta: Vec2::ZERO,
    };

    #[test]
    fn combinations_follow_pbrt() {
        let t = Textures::new(vec![
            Texture::Constant(Vec3::new(0.2, 0.4, 0.6)),
            Texture::Scale(TexRef::Texture(0), TexRef::Value(Vec3::splat(2.0))),
            Texture::Mix {
                tex1: TexRef::Texture(0),
                tex2: TexRef::Value(Vec3::ONE),
                amount: TexRef::Value(Vec3::splat(0.25)),
            },
        ]);
        let p = at_uv(0.0, 0.0);
        assert_eq!(t.eval(TexRef::Texture(1), &p), Vec3::new(0.4, 0.8, 1.2));
        let mix = t.eval(TexRef::Texture(2), &p);
        assert!((mix - Vec3::new(0.4, 0.55, 0.7)).length() < 1e-6, "{mix}");
        assert!((t.eval_float(TexRef::Texture(0), &p) - 0.4).abs() < 1e-6);
    }

    #[test]
    fn checkerboards_alternate_across_cells_negative_ones_too() {
        let t = Textures::new(vec![Texture::Checkerboard {
            map: UV,
            tex1: TexRef::Value(Vec3::ONE),
            tex2: TexRef::Value(Vec3::ZERO),
            closed_form: true,
        }]);
        let v = |u, w| t.eval(TexRef::Texture(0), &at_uv(u, w)).x;
        assert_eq!(v(0.1, 0.1), 1.0); // (0, 0)
        assert_eq!(v(0.3, 0.1), 0.0); // (1, 0)
        assert_eq!(v(0.3, 0.3), 1.0); // (1, 1)
        assert_eq!(v(-0.1, 0.1), 0.0); // (-1, 0)
        assert_eq!(v(-0.1, -0.1), 1.0); // (-1, -1)
        let c3 = Textures::new(vec![Texture::Checkerboard3D {
            map: Mapping3D {
                to_texture: glam::Mat4::IDENTITY,
            },
            tex1: TexRef::Value(Vec3::ONE),
            tex2: TexRef::Value(Vec3::ZERO),
        }]);
        let p = |x, y, z| TexturePoint {
            p: Vec3::new(x, y, z),
            uv: Vec2::ZERO,
            footprint: Footprint::default(),
        };
        assert_eq!(c3.eval(TexRef::Texture(0), &p(0.5, 0.5, 0.5)).x, 1.0);
        assert_eq!(c3.eval(TexRef::Texture(0), &p(1.5, 0.5, -0.5)).x, 1.0);
        assert_eq!(c3.eval(TexRef::Texture(0), &p(1.5, 0.5, 0.5)).x, 0.0);
    }

    #[test]
    fn the_closed_form_checkerboard_is_the_box_filtered_share_of_odd_squares() {
        let share = |s: f32, ds: f32, t: f32, dt: f32| {
            checker_odd_share(Vec2::new(s, t), [Vec2::new(ds, 0.0), Vec2::new(0.0, dt)])
        };
        // Inside one square: a point sample.
        assert_eq!(share(0.5, 0.2, 0.5, 0.2), None);
        // [0.9, 1.3] in s: 3/4 of it in column 1 (odd); in row 0 that is odd squares, in
        // row 1 even ones.
        let a = share(1.1, 0.2, 0.5, 0.1).unwrap();
        assert!((a - 0.75).abs() < 1e-6, "{a}");
        let b = share(1.1, 0.2, 1.5, 0.1).unwrap();
        assert!((b - 0.25).abs() < 1e-6, "{b}");
        // A box wider than two squares: pbrt-v3's average.
        assert_eq!(share(0.3, 1.5, 0.3, 0.1), Some(0.5));
        // A zero width along s with t crossing rows: s's column at its point value.
        let c = share(1.5, 0.0, 1.0, 0.25).unwrap();
        assert!((c - 0.5).abs() < 1e-6, "{c}");
        let t = Textures::new(vec![Texture::Checkerboard {
            map: Mapping2D::Uv {
                scale: Vec2::ONE,
                delta: Vec2::ZERO,
            },
            tex1: TexRef::Value(Vec3::ONE),
            tex2: TexRef::Value(Vec3::ZERO),
            closed_form: true,
        }]);
        let mut p = at_uv(1.1, 0.5);
        p.footprint.duvdx = Vec2::new(0.2, 0.0);
        p.footprint.duvdy = Vec2::new(0.0, 0.1);
        let v = t.eval(TexRef::Texture(0), &p).x;
        assert!((v - 0.25).abs() < 1e-6, "{v}");
    }

    #[test]
    fn uv_and_bilerp_follow_their_formulas() {
        let t = Textures::new(vec![
            Texture::Uv { map: UV },
            Texture::Bilerp {
                map: Mapping2D::Uv {
                    scale: Vec2::ONE,
                    delta: Vec2::ZERO,
                },
                corners: [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            },
        ]);
        let uv = t.eval(TexRef::Texture(0), &at_uv(0.3, 0.55));
        assert!((uv - Vec3::new(0.2, 0.2, 0.0)).length() < 1e-5, "{uv}");
        let b = t.eval(TexRef::Texture(1), &at_uv(0.25, 0.5));
        // (1-s)t·v01 + s(1-t)·v10 + st·v11 with s = 0.25, t = 0.5.
        assert!((b - Vec3::new(0.375, 0.125, 0.125)).length() < 1e-6, "{b}");
    }

    #[test]
    fn a_cycle_through_named_references_is_found() {
        let t = Textures::new(vec![
            Texture::Constant(Vec3::ONE),
            Texture::Scale(TexRef::Texture(0), TexRef::Texture(2)),
            Texture::Mix {
                tex1: TexRef::Texture(1),
                tex2: TexRef::Texture(0),
                amount: TexRef::Value(Vec3::ZERO),
            },
        ]);
        assert_eq!(t.find_cycle(), Some(1));
        let ok = Textures::new(vec![
            Texture::Constant(Vec3::ONE),
            Texture::Scale(TexRef::Texture(0), TexRef::Texture(0)),
        ]);
        assert_eq!(ok.find_cycle(), None);
    }
}
