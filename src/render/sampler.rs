//! The `Sampler` trait: sample values addressed by (pixel, sample index, dimension), so that
//! every random number of a render is fixed by the scene, whatever the thread count.

use crate::core::error::Result;
use crate::core::params::Params;
use glam::{UVec2, Vec2};

/// Where a sampler is in one pixel sample: the pixel, the sample index, the next dimension,
/// and one word the sampler may precompute in [`Sampler::start`] (Halton: the global index).
/// Only samplers read or advance it; integrators draw through [`PixelSample`].
#[derive(Clone, Copy, Debug)]
pub struct SampleCursor {
    pixel: UVec2,
    index: u32,
    dimension: u32,
    state: u64,
}

impl SampleCursor {
    /// Sample `index` of `pixel` at dimension 0, with the sampler's own word `state`.
    pub fn new(pixel: UVec2, index: u32, state: u64) -> Self {
        SampleCursor {
            pixel,
            index,
            dimension: 0,
            state,
        }
    }

    /// The pixel.
    pub fn pixel(&self) -> UVec2 {
        self.pixel
    }

    /// The sample index within the pixel.
    pub fn index(&self) -> u32 {
        self.index
    }

    /// The word the sampler stored in [`Sampler::start`].
    pub fn state(&self) -> u64 {
        self.state
    }

    /// Replaces the sampler's word (a sampler that computes it lazily).
    pub fn set_state(&mut self, state: u64) {
        self.state = state;
    }

    /// The next dimension to be drawn.
    pub fn dimension(&self) -> u32 {
        self.dimension
    }

    /// Moves to `dimension` (samplers that tabulate or skip draws).
    pub fn seek(&mut self, dimension: u32) {
        self.dimension = dimension;
    }

    /// Takes the next `n` dimensions and returns the first of them.
    pub fn take(&mut self, n: u32) -> u32 {
        let d = self.dimension;
        self.dimension += n;
        d
    }
}

/// What the camera receives of one pixel sample (pbrt's CameraSample): the film point, drawn;
/// the lens point, drawn only if the camera asks for it ([`CameraSample::lens`]); pbrt's time
/// dimension is reserved, so that later dimensions stay pbrt's.
#[derive(Clone, Copy)]
pub struct CameraSample<'a> {
    /// Raster position: pixel (x, y) covers [x, x+1) × [y, y+1), y down.
    pub film: Vec2,
    lens: Option<(&'a dyn Sampler, SampleCursor)>,
}

impl CameraSample<'_> {
    /// A sample at raster position `film` whose lens point is the lens centre.
    pub fn at(film: Vec2) -> Self {
        CameraSample { film, lens: None }
    }

    /// The lens point in [0, 1)², pbrt's dimensions 3 and 4 of the pixel sample ((0.5, 0.5)
    /// for a sample made with [`CameraSample::at`]).
    pub fn lens(&self) -> Vec2 {
        match self.lens {
            // The cursor stands at the lens's first dimension ([`PixelSample::start`]).
            Some((sampler, mut cursor)) => sampler.get_2d(&mut cursor),
            None => Vec2::splat(0.5),
        }
    }
}

/// The first of the lens's two dimensions, after film (2) and time (1).
const LENS_DIMENSION: u32 = 3;

/// The dimensions a camera sample takes, as in pbrt: film (2), time (1), lens (2).
pub const CAMERA_DIMENSIONS: u32 = 5;

/// One pixel sample's stream of values, what integrators draw from (pbrt-v4's sampler after
/// StartPixelSample and GetCameraSample).
#[derive(Clone)]
pub struct PixelSample<'a> {
    sampler: &'a dyn Sampler,
    cursor: SampleCursor,
}

impl<'a> PixelSample<'a> {
    /// Starts sample `index` of `pixel`: its camera sample, and the stream positioned after it.
    pub fn start(sampler: &'a dyn Sampler, pixel: UVec2, index: u32) -> (CameraSample<'a>, Self) {
        Self::started(sampler, pixel, index, sampler.start_film(pixel, index))
    }

    /// [`PixelSample::start`] of a sample already started: `(state, offset)` is what
    /// [`Sampler::start_film`] (or [`Sampler::start_films`]) returned for it.
    pub fn started(
        sampler: &'a dyn Sampler,
        pixel: UVec2,
        index: u32,
        (state, offset): (u64, Vec2),
    ) -> (CameraSample<'a>, Self) {
        // The cursors are made from the sampler's word rather than returned whole: a copy of
        // a cursor the sampler has just written in pieces stalls until those stores retire.
        let film = pixel.as_vec2() + offset;
        let at = |dimension| SampleCursor {
            pixel,
            index,
            dimension,
            state,
        };
        let lens = Some((sampler, at(LENS_DIMENSION)));
        let cursor = at(CAMERA_DIMENSIONS);
        (CameraSample { film, lens }, PixelSample { sampler, cursor })
    }

    /// The pixel this sample belongs to.
    pub fn pixel(&self) -> UVec2 {
        self.cursor.pixel
    }

    /// The sample's index within its pixel.
    pub fn index(&self) -> u32 {
        self.cursor.index
    }

    /// The next value, in [0, 1).
    pub fn get_1d(&mut self) -> f32 {
        self.sampler.get_1d(&mut self.cursor)
    }

    /// The next two values.
    pub fn get_2d(&mut self) -> Vec2 {
        self.sampler.get_2d(&mut self.cursor)
    }

    /// Passes over the next `n` dimensions without computing their values (a draw whose
    /// value the caller would not read): every value is fixed by (pixel, index,
    /// dimension), so the draws after are the same.
    pub fn skip(&mut self, n: u32) {
        self.cursor.take(n);
    }
}

/// What a sampler needs to know about the render it serves.
#[derive(Clone, Copy, Debug)]
pub struct SamplerContext {
    /// Film resolution.
    pub resolution: UVec2,
    /// Samples per pixel from the command line, overriding the scene.
    pub spp_override: Option<u32>,
}

/// A sample generator plugin.
pub trait Sampler: Send + Sync {
    /// Samples taken in each pixel.
    fn samples_per_pixel(&self) -> u32;

    /// The same sampler made for a film of `resolution` (pbrt makes one per film).
    fn for_resolution(&self, resolution: UVec2) -> Box<dyn Sampler>;

    /// Starts sample `index` of `pixel`, at dimension 0.
    fn start(&self, pixel: UVec2, index: u32) -> SampleCursor {
        SampleCursor::new(pixel, index, 0)
    }

    /// The value of the cursor's next dimension, in [0, 1).
    fn get_1d(&self, cursor: &mut SampleCursor) -> f32;

    /// The values of the cursor's next two dimensions.
    fn get_2d(&self, cursor: &mut SampleCursor) -> Vec2 {
        let x = self.get_1d(cursor);
        let y = self.get_1d(cursor);
        Vec2::new(x, y)
    }

    /// Starts sample `index` of `pixel` and draws its film point (dimensions 0 and 1): the
    /// sampler's word of the cursor after the draw ([`SampleCursor::state`]), and the point.
    /// By default [`Sampler::start`] then [`Sampler::get_2d`]; a sampler may answer both in
    /// one call (every render makes it once per sample).
    fn start_film(&self, pixel: UVec2, index: u32) -> (u64, Vec2) {
        let mut cursor = self.start(pixel, index);
        let film = self.get_2d(&mut cursor);
        (cursor.state(), film)
    }

    /// [`Sampler::start_film`] for samples `first`, `first + 1`, … of `pixel`, one per entry
    /// of `out`. A sampler may answer them in one call (a render starts a packet's samples
    /// together).
    fn start_films(&self, pixel: UVec2, first: u32, out: &mut [(u64, Vec2)]) {
        for (i, o) in (first..).zip(out.iter_mut()) {
            *o = self.start_film(pixel, i);
        }
    }
}

/// A sampler constructor as registered in `samplers/mod.rs`.
pub type SamplerConstructor = fn(&Params, &SamplerContext) -> Result<Box<dyn Sampler>>;

/// Reads `spp` (default `default`) and applies the command-line override; must be > 0.
pub fn samples_per_pixel(p: &Params, ctx: &SamplerContext, default: u32) -> Result<u32> {
    let spp = p.u32("spp", default)?;
    let spp = ctx.spp_override.unwrap_or(spp);
    if spp == 0 {
        return Err(p.error("spp", "must be > 0"));
    }
    Ok(spp)
}

/// A 64-bit mixing hash (the splitmix64 finalizer) of several words.
pub fn hash(words: &[u64]) -> u64 {
    let mut h = 0x9E37_79B9_7F4A_7C15u64;
    for &w in words {
        h ^= w
            .wrapping_add(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(h << 6)
            .wrapping_add(h >> 2);
        h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        h ^= h >> 31;
    }
    h
}

/// Maps a hash to [0, 1) with 24 bits, so the result is exactly representable in f32.
pub fn unit_f32(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// The hashed uniform value of (pixel, index, dimension), for samplers with no structure.
pub fn hashed_value(c: &SampleCursor, dimension: u32, salt: u64) -> f32 {
    unit_f32(hash(&[
        salt,
        c.pixel.x as u64,
        c.pixel.y as u64,
        c.index as u64,
        dimension as u64,
    ]))
}

/// The largest f32 below 1 (pbrt's OneMinusEpsilon).
pub const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// Kensler's hashed permutation ("Correlated Multi-Jittered Sampling", 2013): element `i` of
/// a pseudo-random permutation of 0..n chosen by `seed`, without storing it.
pub fn permute(mut i: u32, n: u32, seed: u32) -> u32 {
    let p = seed;
    let mut w = n.wrapping_sub(1);
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dcb303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e501cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            break;
        }
    }
    (i.wrapping_add(p)) % n
}
