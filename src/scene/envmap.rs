//! An environment map: pbrt-v3's `infinite` light with a `mapname`, radiance from an
//! equal-angle (latitude-longitude) image around the scene, importance-sampled.
//!
//! pbrt-v3's conventions: in the light's own space +z is up; a direction with polar angle θ
//! from +z and azimuth φ = atan2(y, x) in [0, 2π) reads the image at (s, t) = (φ/2π, θ/π),
//! bilinearly, t = 0 being the image's top row (unlike image textures, the image is not
//! flipped), repeating at the edges. The light's transform turns its space into the world's.
//! Texels are multiplied by the light's radiance. Directions are sampled from a
//! piecewise-constant density over (s, t) that follows the map's luminance times sin θ, so
//! the density per solid angle is p(s, t) / (2π² sin θ).
//!
//! As pbrt-v3, the map is a [`MipMap`]'s finest level: an image whose sides are not powers
//! of two is resampled up to them first. pbrt-v3's sampling density (from a filtered copy of
//! the map) differs from this one, which changes only the noise.

use crate::core::distribution::Distribution2D;
use crate::core::geometry::spherical_phi;
use crate::scene::texture::image::{Texels, Wrap, LUMINANCE};
use crate::scene::texture::mipmap::MipMap;
use glam::{Mat3, Vec2, Vec3};
use std::f32::consts::PI;
use std::sync::Arc;

/// The map, its orientation and its sampling distribution.
#[derive(Clone, PartialEq)]
pub struct EnvMap {
    image: Arc<MipMap>,
    /// World directions to the light's space (a rotation).
    to_light: Mat3,
    /// The light's space to world.
    to_world: Mat3,
    distribution: Distribution2D,
}

/// Shown (and fingerprinted) as its texels' hash and its orientation: the distribution
/// follows from them.
impl std::fmt::Debug for EnvMap {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.debug_struct("EnvMap")
            .field("map", &self.image)
            .field("to_world", &self.to_world)
            .finish()
    }
}

impl EnvMap {
    /// A map of `texels` (top row first, already scaled) under the rotation `to_world`.
    pub fn new(texels: Texels, to_world: Mat3) -> Self {
        let image = Arc::new(MipMap::new(texels, Wrap::Repeat));
        let distribution = sampling_distribution(&image);
        EnvMap {
            image,
            to_light: to_world.inverse(),
            to_world,
            distribution,
        }
    }

    /// (s, t) of the world direction `w`, and sin θ.
    fn st(&self, w: Vec3) -> (Vec2, f32) {
        let d = (self.to_light * w).normalize_or_zero();
        // atan2 rather than acos: θ keeps its precision near the poles.
        let r = (d.x * d.x + d.y * d.y).sqrt();
        let theta = r.atan2(d.z);
        let phi = spherical_phi(d.y, d.x);
        (Vec2::new(phi / (2.0 * PI), theta / PI), r)
    }

    /// Radiance arriving along world direction `-w`, from the map in direction `w`.
    pub fn radiance(&self, w: Vec3) -> Vec3 {
        self.image.bilinear(0, self.st(w).0)
    }

    /// A direction toward the map from `u`, its radiance and its density per solid angle;
    /// `None` at the poles (sin θ = 0) or where the density is zero.
    pub fn sample(&self, u: Vec2) -> Option<(Vec3, Vec3, f32)> {
        let (st, map_pdf) = self.distribution.sample(u);
        let (theta, phi) = (st.y * PI, st.x * 2.0 * PI);
        let sin_theta = theta.sin();
        if map_pdf == 0.0 || sin_theta <= 0.0 {
            return None;
        }
        let local = Vec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), theta.cos());
        let pdf = map_pdf / (2.0 * PI * PI * sin_theta);
        Some((self.to_world * local, self.image.bilinear(0, st), pdf))
    }

    /// The density [`EnvMap::sample`] gives world direction `w`.
    pub fn pdf(&self, w: Vec3) -> f32 {
        let (st, sin_theta) = self.st(w);
        if sin_theta <= 0.0 {
            return 0.0;
        }
        self.distribution.pdf(st) / (2.0 * PI * PI * sin_theta)
    }
}

/// The density directions are sampled from: over a grid of twice the image's resolution,
/// each cell's largest luminance (at one of its corners: a cell lies inside one bilinear
/// patch) times sin θ at its centre. Radiance over density is then bounded within each cell,
/// where texel values alone would leave the bilinear spread of a bright texel into its dim
/// neighbours with a small density (bright single samples).
fn sampling_distribution(image: &MipMap) -> Distribution2D {
    let [w, h] = image.size().map(|n| 2 * n);
    let lum = |i: usize, j: usize| {
        let st = Vec2::new(i as f32 / w as f32, j as f32 / h as f32);
        image.bilinear(0, st).dot(LUMINANCE).max(0.0)
    };
    let mut func = Vec::with_capacity(w * h);
    for j in 0..h {
        let sin_theta = (PI * (j as f32 + 0.5) / h as f32).sin();
        for i in 0..w {
            let corners = [lum(i, j), lum(i + 1, j), lum(i, j + 1), lum(i + 1, j + 1)];
            func.push(corners.into_iter().fold(0.0, f32::max) * sin_theta);
        }
    }
    Distribution2D::new(&func, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 8 × 4 texels: a bright spot, a dark band, the rest grey.
    fn map(to_world: Mat3) -> EnvMap {
        let (w, h) = (8, 4);
        let mut rgb = vec![Vec3::splat(0.5); w * h];
        rgb[w + 5] = Vec3::new(20.0, 10.0, 5.0);
        for x in 0..w {
            rgb[3 * w + x] = Vec3::ZERO;
        }
        EnvMap::new(Texels { size: [w, h], rgb }, to_world)
    }

    fn direction(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    }

    #[test]
    fn a_direction_reads_its_texel_as_pbrt_orients_the_map() {
        let m = map(Mat3::IDENTITY);
        // Texel (5, 1)'s centre: φ = 2π · 5.5/8, θ = π · 1.5/4.
        let w = direction(PI * 1.5 / 4.0, 2.0 * PI * 5.5 / 8.0);
        assert!((m.radiance(w) - Vec3::new(20.0, 10.0, 5.0)).length() < 1e-3);
        assert_eq!(m.radiance(direction(PI * 3.5 / 4.0, 1.0)), Vec3::ZERO);
        // Rotated so that the light's +z is the world's +y.
        let r = Mat3::from_rotation_x(-PI / 2.0);
        let up = map(r);
        assert!((up.radiance(r * w) - Vec3::new(20.0, 10.0, 5.0)).length() < 1e-3);
    }

    /// Chi-square test of the sampled directions' histogram against the density integrated
    /// over each bin.
    #[test]
    fn sampled_directions_follow_the_density() {
        let m = map(Mat3::from_rotation_y(0.3));
        let (nu, nv) = (16, 8);
        let n = 200_000;
        let mut counts = vec![0f64; nu * nv];
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 40) as f32 / (1u64 << 24) as f32
        };
        let bin = |w: Vec3| {
            let (st, _) = m.st(w);
            let (i, j) = ((st.x * nu as f32) as usize, (st.y * nv as f32) as usize);
            i.min(nu - 1) + nu * j.min(nv - 1)
        };
        for _ in 0..n {
            let u = Vec2::new(next(), next());
            if let Some((w, _, pdf)) = m.sample(u) {
                assert!((pdf - m.pdf(w)).abs() <= 1e-3 * pdf, "{pdf} {}", m.pdf(w));
                counts[bin(w)] += 1.0;
            }
        }
        // Expected counts: the density in the light's (θ, φ) over each bin, numerically.
        let sub = 16;
        let mut chi2 = 0.0;
        let mut dof = 0;
        let mut total = 0.0;
        for j in 0..nv {
            for i in 0..nu {
                let mut p = 0.0;
                for b in 0..sub {
                    for a in 0..sub {
                        let s = (i as f32 + (a as f32 + 0.5) / sub as f32) / nu as f32;
                        let t = (j as f32 + (b as f32 + 0.5) / sub as f32) / nv as f32;
                        let (theta, phi) = (t * PI, s * 2.0 * PI);
                        let w = m.to_world * direction(theta, phi);
                        let area = (2.0 * PI / (nu * sub) as f32) * (PI / (nv * sub) as f32);
                        p += (m.pdf(w) * theta.sin() * area) as f64;
                    }
                }
                total += p;
                let expected = p * n as f64;
                let seen = counts[i + nu * j];
                if expected < 5.0 {
                    assert!(
                        seen <= 20.0,
                        "bin ({i}, {j}): {seen} where {expected:.2} expected"
                    );
                    continue;
                }
                chi2 += (seen - expected).powi(2) / expected;
                dof += 1;
            }
        }
        assert!((total - 1.0).abs() < 1e-3, "density integrates to {total}");
        // The 99.9% quantile of χ² is below dof + 4.5·√(2·dof) for these dof.
        let limit = dof as f64 + 4.5 * (2.0 * dof as f64).sqrt();
        assert!(
            chi2 < limit,
            "χ² = {chi2:.1} with {dof} degrees of freedom (limit {limit:.1})"
        );
    }
}
