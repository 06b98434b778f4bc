//! pbrt-v3's `imagemap`: texels from a PNG or EXR file, read through a MIP map.
//!
//! As pbrt-v3: the image is flipped so that t = 0 is its bottom row, 8-bit files are decoded
//! from sRGB when `gamma` is true (the default for PNG), texels are multiplied by `scale`, and
//! a float texture keeps each texel's luminance; lookups filter over the ray's footprint
//! through the [`MipMap`] (EWA, or trilinear where asked).

use super::mipmap::{ImageFilter, MipMap};
use crate::core::error::{Error, Result};
use crate::render::film::Film;
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What a lookup outside [0, 1]² reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wrap {
    /// The image tiles the plane.
    Repeat,
    /// Black outside.
    Black,
    /// The nearest edge texel.
    Clamp,
}

crate::names!(Wrap {
    Repeat => "repeat",
    Black => "black",
    Clamp => "clamp",
});

/// Texels, bottom row first, already decoded and scaled.
#[derive(PartialEq)]
pub struct Texels {
    /// Width and height.
    pub size: [usize; 2],
    /// Row-major, row 0 at t = 0 (the image's bottom).
    pub rgb: Vec<Vec3>,
}

/// An image texture: its MIP map and how lookups filter it.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageMap {
    /// The pyramid (shared by every texture that reads the same file the same way).
    pub mip: Arc<MipMap>,
    /// The filter over a lookup's footprint.
    pub filter: ImageFilter,
}

/// How a file's texels are turned into the texture's (the key of the image cache).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ImageKey {
    /// The file.
    pub path: PathBuf,
    /// sRGB-decode 8-bit values.
    pub gamma: bool,
    /// Keep luminance only (a float texture).
    pub luminance: bool,
    /// `scale`, as bits.
    pub scale_bits: u32,
}

/// Images read so far in one scene, so that textures sharing a file (and its wrap mode, which
/// the pyramid's building reads) share its MIP map.
#[derive(Default)]
pub struct ImageCache {
    loaded: HashMap<(ImageKey, Wrap), Arc<MipMap>>,
}

impl ImageCache {
    /// The MIP map for `key` under `wrap`, read and built on first use.
    pub fn get(&mut self, key: &ImageKey, wrap: Wrap) -> Result<Arc<MipMap>> {
        let entry = (key.clone(), wrap);
        if let Some(m) = self.loaded.get(&entry) {
            return Ok(m.clone());
        }
        let mip = Arc::new(MipMap::new(read(key)?, wrap));
        self.loaded.insert(entry, mip.clone());
        Ok(mip)
    }
}

/// pbrt-v3's RGB → Y weights (its RGBSpectrum::y()).
pub const LUMINANCE: Vec3 = Vec3::new(0.212671, 0.715160, 0.072169);

/// The sRGB decoding pbrt-v3 applies (its InverseGammaCorrect).
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Shown (and fingerprinted) as its size and a hash of its texels' bits, not every texel.
impl std::fmt::Debug for Texels {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for t in &self.rgb {
            for c in t.to_array() {
                h = (h ^ c.to_bits() as u64).wrapping_mul(0x0100_0000_01b3);
            }
        }
        write!(f, "Texels {{ size: {:?}, fnv1a: {h:016x} }}", self.size)
    }
}

fn read(key: &ImageKey) -> Result<Texels> {
    let (w, mut rgb) = read_rows(&key.path)?;
    flip_rows(&mut rgb, w);
    let scale = f32::from_bits(key.scale_bits);
    let decode = |c: f32| if key.gamma { srgb_to_linear(c) } else { c };
    for t in &mut rgb {
        *t = if key.luminance {
            Vec3::splat(scale * decode(t.dot(LUMINANCE)))
        } else {
            scale * Vec3::from_array(t.to_array().map(decode))
        };
    }
    let h = rgb.len() / w;
    Ok(Texels { size: [w, h], rgb })
}

/// A PNG (8-bit values / 255, as pbrt-v3 reads them) or EXR file's pixels, top row first,
/// with its width.
pub fn read_rows(path: &Path) -> Result<(usize, Vec<Vec3>)> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let (w, h, rgb) = match ext.as_deref() {
        Some("png") => {
            let img = image::open(path).map_err(|e| Error::io(path, e))?.to_rgb8();
            let (w, h) = img.dimensions();
            let px = img
                .pixels()
                .map(|p| Vec3::from_array(p.0.map(|c| c as f32 / 255.0)))
                .collect();
            (w as usize, h as usize, px)
        }
        Some("exr") => {
            let film = Film::read_exr(path)?;
            let r = film.resolution;
            (r.x as usize, r.y as usize, film.pixels)
        }
        _ => {
            return Err(Error::io(
                path,
                "images are read from .png and .exr files only",
            ))
        }
    };
    if w == 0 || h == 0 {
        return Err(Error::io(path, "the image is empty"));
    }
    Ok((w, rgb))
}

impl Texels {
    /// Texels from an image's rows, top row first (as files store them).
    pub fn from_top_rows(size: [usize; 2], mut rgb: Vec<Vec3>) -> Self {
        flip_rows(&mut rgb, size[0]);
        Texels { size, rgb }
    }
}

fn flip_rows(px: &mut [Vec3], w: usize) {
    let h = px.len() / w;
    for y in 0..h / 2 {
        let (top, bottom) = px.split_at_mut((h - 1 - y) * w);
        top[y * w..(y + 1) * w].swap_with_slice(&mut bottom[..w]);
    }
}

impl ImageMap {
    /// The value at `st` filtered over the footprint `dst` (∂(s, t)/∂x and ∂(s, t)/∂y).
    pub fn lookup(&self, st: Vec2, dst: [Vec2; 2]) -> Vec3 {
        self.mip.lookup(st, dst, self.filter)
    }
}

/// The cache key for a texture reading `file` (relative to `base`).
pub fn key(base: &Path, file: &str, gamma: bool, luminance: bool, scale: f32) -> ImageKey {
    ImageKey {
        path: base.join(file),
        gamma,
        luminance,
        scale_bits: scale.to_bits(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(wrap: Wrap) -> ImageMap {
        // 2×2, bottom row first: (0,0) red, (1,0) green, (0,1) blue, (1,1) white.
        let rgb = vec![Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE];
        ImageMap {
            mip: Arc::new(MipMap::new(Texels { size: [2, 2], rgb }, wrap)),
            filter: ImageFilter::Ewa {
                max_anisotropy: 8.0,
            },
        }
    }

    /// A point lookup (a zero footprint).
    fn at(m: &ImageMap, s: f32, t: f32) -> Vec3 {
        m.lookup(Vec2::new(s, t), [Vec2::ZERO; 2])
    }

    #[test]
    fn texel_centres_read_their_texel_and_between_them_is_bilinear() {
        let m = map(Wrap::Clamp);
        assert_eq!(at(&m, 0.25, 0.25), Vec3::X);
        assert_eq!(at(&m, 0.75, 0.25), Vec3::Y);
        assert_eq!(at(&m, 0.25, 0.75), Vec3::Z);
        assert_eq!(at(&m, 0.75, 0.75), Vec3::ONE);
        let mid = at(&m, 0.5, 0.5);
        assert!((mid - (Vec3::X + Vec3::Y + Vec3::Z + Vec3::ONE) / 4.0).length() < 1e-6);
    }

    #[test]
    fn wrap_modes_read_outside_the_unit_square_as_pbrt_does() {
        assert_eq!(at(&map(Wrap::Repeat), 1.25, -0.75), Vec3::X);
        assert_eq!(at(&map(Wrap::Clamp), -3.0, 0.25), Vec3::X);
        assert_eq!(at(&map(Wrap::Black), -3.0, 0.25), Vec3::ZERO);
    }

    #[test]
    fn a_png_is_flipped_decoded_and_scaled() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.png");
        // Top row (128, 0, 0) (255, 255, 255); bottom row (0, 0, 0) (0, 255, 0).
        let px = [128u8, 0, 0, 255, 255, 255, 0, 0, 0, 0, 255, 0];
        image::save_buffer(&path, &px, 2, 2, image::ColorType::Rgb8).unwrap();
        let t = read(&key(dir.path(), "t.png", true, false, 2.0)).unwrap();
        assert_eq!(t.rgb[1], Vec3::new(0.0, 2.0, 0.0));
        let red = 2.0 * srgb_to_linear(128.0 / 255.0);
        assert!((t.rgb[2].x - red).abs() < 1e-6 && (red - 0.4318).abs() < 1e-3);
        let y = read(&key(dir.path(), "t.png", false, true, 1.0)).unwrap();
        assert!((y.rgb[1].x - 0.715160).abs() < 1e-6 && y.rgb[1].x == y.rgb[1].z);
        assert!(read(&key(dir.path(), "missing.png", true, false, 1.0)).is_err());
    }
}
