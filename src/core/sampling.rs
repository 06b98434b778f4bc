//! Warps of uniform samples in [0, 1)² to directions, as pbrt-v3's core/sampling: the
//! concentric disk, the cosine-weighted hemisphere, and the power heuristic of multiple
//! importance sampling.

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};

/// Shirley and Chiu's concentric map of the square onto the unit disk (pbrt's
/// ConcentricSampleDisk).
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o == Vec2::ZERO {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, FRAC_PI_2 - FRAC_PI_4 * (o.x / o.y))
    };
    r * Vec2::new(theta.cos(), theta.sin())
}

/// A direction of the +z hemisphere with density cos θ / π (pbrt's CosineSampleHemisphere).
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    let z = (1.0 - d.x * d.x - d.y * d.y).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// The power heuristic (β = 2) for one sample of each of two strategies with densities `f`
/// and `g`: the weight of the first.
pub fn power_heuristic(f: f32, g: f32) -> f32 {
    let (f2, g2) = (f * f, g * g);
    if f2.is_infinite() {
        return 1.0;
    }
    f2 / (f2 + g2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_disk_is_covered_with_uniform_density() {
        // Every point lands in the disk, and the area fractions of rings match r².
        let n = 200;
        let mut inner = 0;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let d = concentric_disk(u);
                assert!(d.length() <= 1.0 + 1e-6);
                inner += (d.length() < 0.5) as u32;
            }
        }
        let fraction = inner as f32 / (n * n) as f32;
        assert!((fraction - 0.25).abs() < 0.01, "{fraction}");
    }

    #[test]
    fn cosine_samples_average_to_the_closed_form() {
        // E[cos θ] under density cos θ / π on the hemisphere is 2/3.
        let n = 256;
        let mut sum = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let w = cosine_hemisphere(u);
                assert!((w.length() - 1.0).abs() < 1e-5 && w.z >= 0.0);
                sum += w.z as f64;
            }
        }
        let mean = sum / (n * n) as f64;
        assert!((mean - 2.0 / 3.0).abs() < 1e-3, "{mean}");
    }

    #[test]
    fn power_heuristic_weights_sum_to_one() {
        for (f, g) in [(1.0, 1.0), (0.3, 2.0), (5.0, 0.0)] {
            let s = power_heuristic(f, g) + power_heuristic(g, f);
            assert!((s - 1.0).abs() < 1e-6);
        }
        assert_eq!(power_heuristic(f32::INFINITY, 1.0), 1.0);
    }
}
