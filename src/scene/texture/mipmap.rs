//! pbrt-v3's MIPMap: an image texture's pyramid of ever coarser copies, and the two filters
//! that read it over a lookup's footprint: EWA (the default) and trilinear.
//!
//! As pbrt-v3 builds it: an image whose sides are not powers of two is first resampled up to
//! the next ones with a Lanczos filter (4 taps, negative results clamped to 0); each level then
//! averages 2 × 2 texels of the one below, down to one texel. A zero footprint reads the finest
//! level bilinearly.

use super::image::{Texels, Wrap};
use glam::{Vec2, Vec3};

/// How an image texture filters over a lookup's footprint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ImageFilter {
    /// Elliptically weighted averaging of the level matching the footprint's minor axis,
    /// the ellipse's eccentricity at most `max_anisotropy` (pbrt's default, 8).
    Ewa {
        /// The longest the major axis may be, in minor axes.
        max_anisotropy: f32,
    },
    /// Bilinear lookups in the two levels around the footprint's width, blended (pbrt's
    /// `trilinear`).
    Trilinear,
}

/// The pyramid, finest level first.
#[derive(PartialEq)]
pub struct MipMap {
    levels: Vec<Texels>,
    wrap: Wrap,
}

/// Shown (and fingerprinted) as its finest level and wrap mode.
impl std::fmt::Debug for MipMap {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "MipMap {{ {:?}, {:?} }}", self.levels[0], self.wrap)
    }
}

/// pbrt-v3's EWA weights: e^(−2r²) − e^(−2) at r² = i/127.
const WEIGHTS: usize = 128;

fn ewa_weight(r2: f32) -> f32 {
    let i = ((r2 * WEIGHTS as f32) as usize).min(WEIGHTS - 1);
    let r2 = i as f32 / (WEIGHTS - 1) as f32;
    (-2.0 * r2).exp() - (-2.0f32).exp()
}

impl MipMap {
    /// The pyramid of `image`, read outside [0, 1]² as `wrap` says.
    pub fn new(image: Texels, wrap: Wrap) -> Self {
        let image = resample_to_powers_of_two(image, wrap);
        let n = 1 + image.size[0].max(image.size[1]).ilog2() as usize;
        let mut map = MipMap {
            levels: vec![image],
            wrap,
        };
        for i in 1..n {
            let [w, h] = map.levels[i - 1].size.map(|s| (s / 2).max(1));
            let mut rgb = Vec::with_capacity(w * h);
            for t in 0..h as i64 {
                for s in 0..w as i64 {
                    let q = |ds, dt| map.texel(i - 1, 2 * s + ds, 2 * t + dt);
                    rgb.push(0.25 * (q(0, 0) + q(1, 0) + q(0, 1) + q(1, 1)));
                }
            }
            map.levels.push(Texels { size: [w, h], rgb });
        }
        map
    }

    /// The finest level's width and height.
    pub fn size(&self) -> [usize; 2] {
        self.levels[0].size
    }

    /// Texel (s, t) of `level` under the wrap mode.
    fn texel(&self, level: usize, s: i64, t: i64) -> Vec3 {
        let l = &self.levels[level];
        match wrapped(self.wrap, [s, t], l.size) {
            Some([s, t]) => l.rgb[t * l.size[0] + s],
            None => Vec3::ZERO,
        }
    }

    /// The value at `st` filtered over the footprint `dst` (∂(s, t)/∂x and ∂(s, t)/∂y).
    pub fn lookup(&self, st: Vec2, dst: [Vec2; 2], filter: ImageFilter) -> Vec3 {
        match filter {
            ImageFilter::Trilinear => {
                let width = dst[0].abs().max_element().max(dst[1].abs().max_element());
                self.trilinear(st, width)
            }
            ImageFilter::Ewa { max_anisotropy } => self.ewa_lookup(st, dst, max_anisotropy),
        }
    }

    fn trilinear(&self, st: Vec2, width: f32) -> Vec3 {
        let top = self.levels.len() - 1;
        let level = top as f32 + width.max(1e-8).log2();
        if level < 0.0 {
            self.bilinear(0, st)
        } else if level >= top as f32 {
            self.texel(top, 0, 0)
        } else {
            let i = level.floor();
            let d = level - i;
            let i = i as usize;
            (1.0 - d) * self.bilinear(i, st) + d * self.bilinear(i + 1, st)
        }
    }

    /// pbrt's MIPMap::triangle: bilinear between texel centres ((i + ½)/w, (j + ½)/h).
    pub fn bilinear(&self, level: usize, st: Vec2) -> Vec3 {
        let level = level.min(self.levels.len() - 1);
        let [w, h] = self.levels[level].size;
        let s = st.x * w as f32 - 0.5;
        let t = st.y * h as f32 - 0.5;
        let (s0, t0) = (s.floor(), t.floor());
        let (ds, dt) = (s - s0, t - t0);
        let (x, y) = (s0 as i64, t0 as i64);
        (1.0 - ds) * (1.0 - dt) * self.texel(level, x, y)
            + (1.0 - ds) * dt * self.texel(level, x, y + 1)
            + ds * (1.0 - dt) * self.texel(level, x + 1, y)
            + ds * dt * self.texel(level, x + 1, y + 1)
    }

    fn ewa_lookup(&self, st: Vec2, [mut major, mut minor]: [Vec2; 2], max_aniso: f32) -> Vec3 {
        if major.length_squared() < minor.length_squared() {
            std::mem::swap(&mut major, &mut minor);
        }
        let major_len = major.length();
        let mut minor_len = minor.length();
        if minor_len * max_aniso < major_len && minor_len > 0.0 {
            let scale = major_len / (minor_len * max_aniso);
            minor *= scale;
            minor_len *= scale;
        }
        if minor_len == 0.0 {
            return self.bilinear(0, st);
        }
        let lod = (self.levels.len() as f32 - 1.0 + minor_len.log2()).max(0.0);
        let i = lod.floor();
        let d = lod - i;
        let i = i as usize;
        (1.0 - d) * self.ewa(i, st, major, minor) + d * self.ewa(i + 1, st, major, minor)
    }

    /// pbrt's MIPMap::EWA: texels of `level` inside the ellipse of axes `d0`, `d1` (grown by
    /// one texel each way), weighted by a Gaussian of their radius in it.
    fn ewa(&self, level: usize, st: Vec2, d0: Vec2, d1: Vec2) -> Vec3 {
        if level >= self.levels.len() {
            return self.texel(self.levels.len() - 1, 0, 0);
        }
        let res = Vec2::from(self.levels[level].size.map(|n| n as f32));
        let st = st * res - 0.5;
        let (d0, d1) = (d0 * res, d1 * res);
        let a = d0.y * d0.y + d1.y * d1.y + 1.0;
        let b = -2.0 * (d0.x * d0.y + d1.x * d1.y);
        let c = d0.x * d0.x + d1.x * d1.x + 1.0;
        let inv_f = 1.0 / (a * c - b * b * 0.25);
        let (a, b, c) = (a * inv_f, b * inv_f, c * inv_f);
        let det = -b * b + 4.0 * a * c;
        let inv_det = 1.0 / det;
        let (u_sqrt, v_sqrt) = ((det * c).sqrt(), (a * det).sqrt());
        let s0 = (st.x - 2.0 * inv_det * u_sqrt).ceil() as i64;
        let s1 = (st.x + 2.0 * inv_det * u_sqrt).floor() as i64;
        let t0 = (st.y - 2.0 * inv_det * v_sqrt).ceil() as i64;
        let t1 = (st.y + 2.0 * inv_det * v_sqrt).floor() as i64;
        let (mut sum, mut weights) = (Vec3::ZERO, 0.0);
        for it in t0..=t1 {
            let tt = it as f32 - st.y;
            for is in s0..=s1 {
                let ss = is as f32 - st.x;
                let r2 = a * ss * ss + b * ss * tt + c * tt * tt;
                if r2 < 1.0 {
                    let w = ewa_weight(r2);
                    sum += self.texel(level, is, it) * w;
                    weights += w;
                }
            }
        }
        sum / weights
    }
}

/// Texel coordinates `st` in an image of `size` under `wrap`; `None` outside a black one.
fn wrapped(wrap: Wrap, [s, t]: [i64; 2], [w, h]: [usize; 2]) -> Option<[usize; 2]> {
    Some([wrapped_axis(wrap, s, w)?, wrapped_axis(wrap, t, h)?])
}

/// One axis of [`wrapped`]: index `k` of a line of `n` texels.
fn wrapped_axis(wrap: Wrap, k: i64, n: usize) -> Option<usize> {
    let n = n as i64;
    match wrap {
        Wrap::Repeat => Some(k.rem_euclid(n) as usize),
        Wrap::Clamp => Some(k.clamp(0, n - 1) as usize),
        Wrap::Black => (0..n).contains(&k).then_some(k as usize),
    }
}

/// pbrt-v3's Lanczos(x, τ = 2): sinc(x)·sinc(x/τ)-shaped, zero beyond |x| = 1.
fn lanczos(x: f32) -> f32 {
    let x = x.abs();
    if x < 1e-5 {
        return 1.0;
    }
    if x > 1.0 {
        return 0.0;
    }
    let x = x * std::f32::consts::PI;
    let tau = 2.0;
    ((x * tau).sin() / (x * tau)) * (x.sin() / x)
}

/// The four-tap weights that take `old` texels to `new` ≥ `old` along one axis: each new
/// texel's first old texel and the normalized weights of it and the next three.
fn resample_weights(old: usize, new: usize) -> Vec<(i64, [f32; 4])> {
    let width = 2.0;
    (0..new)
        .map(|i| {
            let centre = (i as f32 + 0.5) * old as f32 / new as f32;
            let first = ((centre - width) + 0.5).floor();
            let mut w = [0.0; 4];
            for (j, w) in w.iter_mut().enumerate() {
                *w = lanczos((first + j as f32 + 0.5 - centre) / width);
            }
            let inv = 1.0 / (w[0] + w[1] + w[2] + w[3]);
            (first as i64, w.map(|x| x * inv))
        })
        .collect()
}

/// The image resampled up to powers of two on both sides (as it is if they are), s first, then
/// t, negative values clamped to 0 after both.
fn resample_to_powers_of_two(image: Texels, wrap: Wrap) -> Texels {
    let [w, h] = image.size;
    let [pw, ph] = [w.next_power_of_two(), h.next_power_of_two()];
    if [pw, ph] == [w, h] {
        return image;
    }
    let along = |k: i64, n: usize| wrapped_axis(wrap, k, n);
    let sw = resample_weights(w, pw);
    let mut wide = vec![Vec3::ZERO; pw * h];
    for t in 0..h {
        for (s, (first, wt)) in sw.iter().enumerate() {
            for (j, x) in wt.iter().enumerate() {
                if let Some(o) = along(first + j as i64, w) {
                    wide[t * pw + s] += *x * image.rgb[t * w + o];
                }
            }
        }
    }
    let tw = resample_weights(h, ph);
    let mut rgb = vec![Vec3::ZERO; pw * ph];
    for s in 0..pw {
        for (t, (first, wt)) in tw.iter().enumerate() {
            let mut v = Vec3::ZERO;
            for (j, x) in wt.iter().enumerate() {
                if let Some(o) = along(first + j as i64, h) {
                    v += *x * wide[o * pw + s];
                }
            }
            rgb[t * pw + s] = v.max(Vec3::ZERO);
        }
    }
    Texels {
        size: [pw, ph],
        rgb,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texels(size: [usize; 2], f: impl Fn(usize, usize) -> Vec3) -> Texels {
        let rgb = (0..size[1])
            .flat_map(|t| (0..size[0]).map(move |s| (s, t)))
            .map(|(s, t)| f(s, t))
            .collect();
        Texels { size, rgb }
    }

    #[test]
    fn each_level_averages_four_texels_of_the_one_below() {
        let m = MipMap::new(
            texels([4, 2], |s, t| Vec3::splat((s + 4 * t) as f32)),
            Wrap::Clamp,
        );
        assert_eq!(m.levels.len(), 3);
        assert_eq!(m.levels[1].size, [2, 1]);
        // (0 + 1 + 4 + 5) / 4 and (2 + 3 + 6 + 7) / 4.
        assert_eq!(m.levels[1].rgb, vec![Vec3::splat(2.5), Vec3::splat(4.5)]);
        assert_eq!(m.levels[2].size, [1, 1]);
        // The coarsest level, under clamp, repeats the 1-texel-high row: the mean of 2.5, 4.5.
        assert_eq!(m.levels[2].rgb, vec![Vec3::splat(3.5)]);
    }

    #[test]
    fn resampling_keeps_a_constant_image_constant_and_sizes_powers_of_two() {
        let m = MipMap::new(
            texels([5, 3], |_, _| Vec3::new(0.2, 0.5, 0.9)),
            Wrap::Repeat,
        );
        assert_eq!(m.levels[0].size, [8, 4]);
        for l in &m.levels {
            for v in &l.rgb {
                assert!(
                    (*v - Vec3::new(0.2, 0.5, 0.9)).abs().max_element() < 1e-6,
                    "{v}"
                );
            }
        }
        // A ramp stays a ramp (up to the filter's ringing near the wrap).
        let r = MipMap::new(texels([3, 1], |s, _| Vec3::splat(s as f32)), Wrap::Clamp);
        let row: Vec<f32> = r.levels[0].rgb.iter().map(|v| v.x).collect();
        assert!(row.windows(2).all(|p| p[1] >= p[0] - 1e-6), "{row:?}");
    }

    #[test]
    fn footprints_choose_the_level_and_zero_is_the_finest_bilinear() {
        let m = MipMap::new(
            texels([8, 8], |s, t| Vec3::splat(((s + t) % 2) as f32)),
            Wrap::Repeat,
        );
        let st = Vec2::new(0.3, 0.6);
        let zero = [Vec2::ZERO; 2];
        let ewa = ImageFilter::Ewa {
            max_anisotropy: 8.0,
        };
        assert_eq!(m.lookup(st, zero, ewa), m.bilinear(0, st));
        assert_eq!(
            m.lookup(st, zero, ImageFilter::Trilinear),
            m.bilinear(0, st)
        );
        // A footprint as wide as the image reads the one-texel level: the mean, 1/2.
        let wide = [Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        for f in [ewa, ImageFilter::Trilinear] {
            let v = m.lookup(st, wide, f);
            assert!(
                (v - Vec3::splat(0.5)).abs().max_element() < 1e-6,
                "{f:?}: {v}"
            );
        }
        // EWA over a checkerboard at a texel-sized footprint blurs toward the mean.
        let v = m.lookup(
            st,
            [Vec2::new(1.0 / 8.0, 0.0), Vec2::new(0.0, 1.0 / 8.0)],
            ewa,
        );
        assert!((v.x - 0.5).abs() < 0.2, "{v}");
    }

    #[test]
    fn ewa_weights_are_pbrts_gaussian() {
        assert!((ewa_weight(0.0) - (1.0 - (-2.0f32).exp())).abs() < 1e-7);
        assert!(ewa_weight(0.999) < 0.01 && ewa_weight(0.5) > ewa_weight(0.6));
    }
}
