//! Ken Perlin's gradient noise and the sums of its octaves that pbrt-v3's procedural textures
//! are made of (pbrt-v3 core/texture.cpp: Noise, FBm, Turbulence).
//!
//! As pbrt-v3, the sums stop at the octave whose wavelength the lookup's footprint (the
//! point's change across the sample's share of a pixel) would alias, fading the last one in;
//! a zero footprint takes every octave.

use glam::Vec3;

/// Perlin's permutation of 0..256 (the table of his reference implementation, which pbrt-v3
/// uses), indexed modulo 256.
const PERM: [u8; 256] = [
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30, 69,
    142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219,
    203, 117, 35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175,
    74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60, 211, 133, 230,
    220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1, 216, 80, 73, 209, 76,
    132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188, 159, 86, 164, 100, 109, 198, 173,
    186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212, 207, 206,
    59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170, 213, 119, 248, 152, 2, 44, 154, 163,
    70, 221, 153, 101, 155, 167, 43, 172, 9, 129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232,
    178, 185, 112, 104, 218, 246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162,
    241, 81, 51, 145, 235, 249, 14, 239, 107, 49, 192, 214, 31, 181, 199, 106, 157, 184, 84, 204,
    176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141,
    128, 195, 78, 66, 215, 61, 156, 180,
];

fn perm(i: i32) -> i32 {
    PERM[(i & 255) as usize] as i32
}

/// The gradient of lattice point (x, y, z) dotted with the offset (dx, dy, dz).
fn grad(x: i32, y: i32, z: i32, d: Vec3) -> f32 {
    let h = perm(perm(perm(x) + y) + z) & 15;
    let u = if h < 8 || h == 12 || h == 13 {
        d.x
    } else {
        d.y
    };
    let v = if h < 4 || h == 12 || h == 13 {
        d.y
    } else {
        d.z
    };
    let u = if h & 1 != 0 { -u } else { u };
    let v = if h & 2 != 0 { -v } else { v };
    u + v
}

/// 6t⁵ − 15t⁴ + 10t³: the interpolant with zero first and second derivatives at 0 and 1.
fn weight(t: f32) -> f32 {
    let t3 = t * t * t;
    let t4 = t3 * t;
    6.0 * t4 * t - 15.0 * t4 + 10.0 * t3
}

fn lerp(t: f32, a: f32, b: f32) -> f32 {
    (1.0 - t) * a + t * b
}

/// Gradient noise at `p`, in [-1, 1], zero at every lattice point.
pub fn noise(p: Vec3) -> f32 {
    let cell = p.floor();
    let d = p - cell;
    let [ix, iy, iz] = cell.to_array().map(|c| (c as i32) & 255);
    let g = |a: i32, b: i32, c: i32| {
        grad(
            ix + a,
            iy + b,
            iz + c,
            d - Vec3::new(a as f32, b as f32, c as f32),
        )
    };
    let (wx, wy, wz) = (weight(d.x), weight(d.y), weight(d.z));
    let x00 = lerp(wx, g(0, 0, 0), g(1, 0, 0));
    let x10 = lerp(wx, g(0, 1, 0), g(1, 1, 0));
    let x01 = lerp(wx, g(0, 0, 1), g(1, 0, 1));
    let x11 = lerp(wx, g(0, 1, 1), g(1, 1, 1));
    lerp(wz, lerp(wy, x00, x10), lerp(wy, x01, x11))
}

/// pbrt's two-argument Noise(x, y), which samples the plane z = 0.5.
pub fn noise2(x: f32, y: f32) -> f32 {
    noise(Vec3::new(x, y, 0.5))
}

/// The octaves a footprint `dp` (∂p/∂x, ∂p/∂y) leaves of `max`: pbrt-v3's
/// clamp(−1 − ½·log2 max(|∂p/∂x|², |∂p/∂y|²), 0, max), whole and fractional part.
fn octaves_for(dp: [Vec3; 2], max: u32) -> (u32, f32) {
    let len2 = dp[0].length_squared().max(dp[1].length_squared());
    let n = match -1.0 - 0.5 * len2.log2() {
        n if n.is_nan() => max as f32,
        n => n.clamp(0.0, max as f32),
    };
    let whole = n.floor();
    (whole as u32, n - whole)
}

/// pbrt's SmoothStep from 0 at `a` to 1 at `b`.
fn smooth_step(x: f32, a: f32, b: f32) -> f32 {
    if a == b {
        return if x < a { 0.0 } else { 1.0 };
    }
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Fractional Brownian motion: up to `octaves` octaves of noise, each at 1.99× the frequency
/// and `omega`× the amplitude of the one before, as many as the footprint `dp` resolves.
pub fn fbm(p: Vec3, dp: [Vec3; 2], omega: f32, octaves: u32) -> f32 {
    let (whole, partial) = octaves_for(dp, octaves);
    let (mut sum, mut lambda, mut o) = (0.0, 1.0, 1.0);
    for _ in 0..whole {
        sum += o * noise(lambda * p);
        lambda *= 1.99;
        o *= omega;
    }
    sum + o * smooth_step(partial, 0.3, 0.7) * noise(lambda * p)
}

/// Turbulence: as [`fbm`] with |noise|; each octave the footprint leaves out counts as
/// pbrt-v3's 0.2 (|noise|'s mean), and the fractional one blends toward it.
pub fn turbulence(p: Vec3, dp: [Vec3; 2], omega: f32, octaves: u32) -> f32 {
    let (whole, partial) = octaves_for(dp, octaves);
    let (mut sum, mut lambda, mut o) = (0.0, 1.0, 1.0);
    for _ in 0..whole {
        sum += o * noise(lambda * p).abs();
        lambda *= 1.99;
        o *= omega;
    }
    let t = smooth_step(partial, 0.3, 0.7);
    sum += o * ((1.0 - t) * 0.2 + t * noise(lambda * p).abs());
    for _ in whole..octaves {
        sum += o * 0.2;
        o *= omega;
    }
    sum
}

/// Whether (s, t) is inside one of pbrt-v3's dots: the cell around the nearest lattice point
/// holds a dot where noise there is positive, of radius 0.35, its centre shifted by noise.
pub fn in_dot(st: glam::Vec2) -> bool {
    let (sc, tc) = ((st.x + 0.5).floor(), (st.y + 0.5).floor());
    if noise2(sc + 0.5, tc + 0.5) <= 0.0 {
        return false;
    }
    let radius = 0.35;
    let shift = 0.5 - radius;
    let centre = glam::Vec2::new(
        sc + shift * noise2(sc + 1.5, tc + 2.8),
        tc + shift * noise2(sc + 4.5, tc + 9.8),
    );
    (st - centre).length_squared() < radius * radius
}

/// pbrt-v3's marble colours: a cubic Bézier through these, along 0.5 + 0.5·sin(m).
const MARBLE: [[f32; 3]; 9] = [
    [0.58, 0.58, 0.6],
    [0.58, 0.58, 0.6],
    [0.58, 0.58, 0.6],
    [0.5, 0.5, 0.5],
    [0.6, 0.59, 0.58],
    [0.58, 0.58, 0.6],
    [0.58, 0.58, 0.6],
    [0.2, 0.2, 0.33],
    [0.58, 0.58, 0.6],
];

/// The marble colour at m = y + variation·fbm. As pbrt-v3 does it, the segment index is
/// min(1, ⌊6t⌋), so only the first two segments are used (and t runs past 1 on the second).
pub fn marble(m: f32) -> Vec3 {
    let t = 0.5 + 0.5 * m.sin();
    let segments = (MARBLE.len() - 3) as f32;
    let first = ((t * segments).floor() as i32).clamp(0, 1) as usize;
    let t = t * segments - first as f32;
    let c = |i: usize| Vec3::from_array(MARBLE[first + i]);
    let l = |a: Vec3, b: Vec3| (1.0 - t) * a + t * b;
    let (s0, s1, s2) = (l(c(0), c(1)), l(c(1), c(2)), l(c(2), c(3)));
    let (s0, s1) = (l(s0, s1), l(s1, s2));
    1.5 * l(s0, s1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_vanishes_on_the_lattice_and_stays_in_range() {
        for p in [
            Vec3::ZERO,
            Vec3::new(3.0, -7.0, 12.0),
            Vec3::new(-255.0, 256.0, 1.0),
        ] {
            assert_eq!(noise(p), 0.0);
        }
        let mut max: f32 = 0.0;
        for i in 0..2000 {
            let t = i as f32 * 0.0137;
            let v = noise(Vec3::new(t * 3.1, t * 1.7 - 4.0, t * 0.9 + 0.5));
            assert!(v.abs() <= 1.0, "{v}");
            max = max.max(v.abs());
        }
        assert!(max > 0.3, "noise is not flat: {max}");
    }

    #[test]
    fn noise_repeats_every_256_cells() {
        let p = Vec3::new(0.3, 1.7, -2.2);
        let q = p + Vec3::new(256.0, -256.0, 512.0);
        assert!((noise(p) - noise(q)).abs() < 1e-4);
    }

    #[test]
    fn sums_of_octaves_follow_their_definitions() {
        let p = Vec3::new(0.37, 0.81, 0.23);
        let point = [Vec3::ZERO; 2];
        assert_eq!(fbm(p, point, 0.5, 1), noise(p));
        let two = noise(p) + 0.5 * noise(1.99 * p);
        assert!((fbm(p, point, 0.5, 2) - two).abs() < 1e-7);
        let turb = noise(p).abs() + 0.1;
        assert!((turbulence(p, point, 0.5, 1) - turb).abs() < 1e-7);
        // A footprint of 2^-3.5 leaves 2.5 octaves: two whole, the third at half weight
        // (smooth_step(0.5, 0.3, 0.7) = 0.5).
        let dp = [Vec3::new(2f32.powf(-3.5), 0.0, 0.0), Vec3::ZERO];
        let partial = two + 0.25 * 0.5 * noise(1.99 * 1.99 * p);
        assert!((fbm(p, dp, 0.5, 6) - partial).abs() < 1e-6);
        // Turbulence: the third octave halfway to 0.2, the fourth to sixth 0.2 each.
        let third = 0.25 * (0.5 * 0.2 + 0.5 * noise(1.99 * 1.99 * p).abs());
        let rest = 0.2 * (0.25 + 0.125 + 0.0625 + 0.03125);
        let expect = noise(p).abs() + 0.5 * noise(1.99 * p).abs() + third + rest;
        assert!((turbulence(p, dp, 0.5, 6) - expect).abs() < 1e-6);
        // A footprint wider than the first wavelength leaves none.
        assert_eq!(fbm(p, [Vec3::X; 2], 0.5, 6), 0.0);
    }

    #[test]
    fn marble_is_the_first_colour_at_its_trough() {
        // sin(m) = -1: t = 0, the spline's start, 1.5 × the first colour.
        let v = marble(-std::f32::consts::FRAC_PI_2);
        assert!(
            (v - 1.5 * Vec3::new(0.58, 0.58, 0.6)).length() < 1e-5,
            "{v}"
        );
    }

    #[test]
    fn dots_sit_inside_their_cells() {
        let mut inside = 0;
        for i in 0..400 {
            let st = glam::Vec2::new((i % 20) as f32 * 0.5 + 0.01, (i / 20) as f32 * 0.5 + 0.01);
            if in_dot(st) {
                inside += 1;
                let cell = (st + 0.5).floor();
                assert!((st - cell).length() < 0.5, "{st}");
            }
        }
        assert!(inside > 0 && inside < 400, "{inside}");
    }
}
