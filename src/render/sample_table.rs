//! A sampler's most used values, computed once for every pixel sample of one image size and
//! read back: a display run renders 100+ films at one size, and every film's pixel sample
//! (pixel, i) draws the same values, so computing them per film repeats the work.
//!
//! Tabulated are the two 2D draws every render makes: the film point (dimensions 0-1) and the
//! first draw after the camera's dimensions (5-6; Whitted's and the path tracer's first light
//! sample). Any other draw, and any draw of a pixel or sample outside the table, is the inner
//! sampler's, so the values are the inner sampler's bit for bit.

use crate::render::sampler::{SampleCursor, Sampler, CAMERA_DIMENSIONS};
use glam::{UVec2, Vec2};
use rayon::prelude::*;

/// A cursor word meaning "the inner sampler's word is not computed yet". Were it a real
/// word, that word would only be computed again at each draw: the values stay the same.
const UNSTARTED: u64 = u64::MAX;

/// The inner sampler, with its two tabulated draws per pixel sample.
pub struct SampleTable {
    inner: Box<dyn Sampler>,
    resolution: UVec2,
    spp: u32,
    /// Per pixel sample, row-major pixels then sample index: [film, first after camera].
    values: Vec<[Vec2; 2]>,
}

/// Bytes a table for `resolution` at `spp` samples per pixel holds.
pub fn table_bytes(resolution: UVec2, spp: u32) -> u64 {
    let slots = resolution.x as u64 * resolution.y as u64 * spp as u64;
    slots * std::mem::size_of::<[Vec2; 2]>() as u64
}

/// The largest table [`for_films`] builds (1920×1080 at 8 spp): larger images or sample counts
/// draw every value per film.
pub const MAX_TABLE_BYTES: u64 = 1 << 28;

/// `sampler` (made for `resolution`) for `films` renders of that size: tabulated where that
/// pays, for more than one film and at most [`MAX_TABLE_BYTES`].
pub fn for_films(sampler: Box<dyn Sampler>, resolution: UVec2, films: usize) -> Box<dyn Sampler> {
    let bytes = table_bytes(resolution, sampler.samples_per_pixel());
    if films > 1 && bytes <= MAX_TABLE_BYTES {
        Box::new(SampleTable::new(sampler, resolution))
    } else {
        sampler
    }
}

impl SampleTable {
    /// Tabulates `inner` (made for `resolution`) over every pixel sample of that size.
    pub fn new(inner: Box<dyn Sampler>, resolution: UVec2) -> Self {
        let spp = inner.samples_per_pixel();
        // The film point as the render starts a sample (`start_film`), then the next two
        // dimensions from the cursor the render makes of its word.
        let draws = |pixel: UVec2, i: u32| {
            let (state, film) = inner.start_film(pixel, i);
            let mut c = SampleCursor::new(pixel, i, state);
            c.seek(CAMERA_DIMENSIONS);
            [film, inner.get_2d(&mut c)]
        };
        let values = (0..resolution.y)
            .into_par_iter()
            .flat_map_iter(|y| {
                (0..resolution.x).flat_map(move |x| (0..spp).map(move |i| (UVec2::new(x, y), i)))
            })
            .map(|(pixel, i)| draws(pixel, i))
            .collect();
        SampleTable {
            inner,
            resolution,
            spp,
            values,
        }
    }

    /// Where (pixel, index) is in the table, if it is.
    fn slot(&self, pixel: UVec2, index: u32) -> Option<usize> {
        let inside = pixel.x < self.resolution.x && pixel.y < self.resolution.y;
        (inside && index < self.spp).then(|| {
            let p = pixel.y as usize * self.resolution.x as usize + pixel.x as usize;
            p * self.spp as usize + index as usize
        })
    }

    /// The inner sampler's cursor for `c`'s pixel sample, at `c`'s dimension: its word is
    /// computed at the first draw outside the table and kept in `c` for the next ones.
    fn inner_cursor(&self, c: &mut SampleCursor) -> SampleCursor {
        if c.state() == UNSTARTED {
            let word = self.inner.start(c.pixel(), c.index()).state();
            c.set_state(word);
        }
        *c
    }
}

impl Sampler for SampleTable {
    fn samples_per_pixel(&self) -> u32 {
        self.spp
    }

    /// The inner sampler made for `resolution`, without a table.
    fn for_resolution(&self, resolution: UVec2) -> Box<dyn Sampler> {
        self.inner.for_resolution(resolution)
    }

    /// A cursor without the inner sampler's word yet: most pixel samples draw only from the
    /// table ([`SampleTable::inner_cursor`] computes it when one does not).
    fn start(&self, pixel: UVec2, index: u32) -> SampleCursor {
        SampleCursor::new(pixel, index, UNSTARTED)
    }

    fn get_1d(&self, c: &mut SampleCursor) -> f32 {
        let mut inner = self.inner_cursor(c);
        let v = self.inner.get_1d(&mut inner);
        c.seek(inner.dimension());
        v
    }

    fn get_2d(&self, c: &mut SampleCursor) -> Vec2 {
        let which = match c.dimension() {
            0 => Some(0),
            CAMERA_DIMENSIONS => Some(1),
            _ => None,
        };
        if let (Some(k), Some(slot)) = (which, self.slot(c.pixel(), c.index())) {
            c.take(2);
            return self.values[slot][k];
        }
        self.inner_2d(c)
    }

    /// The film points of a run of samples from one slice of the table.
    fn start_films(&self, pixel: UVec2, first: u32, out: &mut [(u64, Vec2)]) {
        let last = first + out.len().saturating_sub(1) as u32;
        let (Some(slot), Some(_)) = (self.slot(pixel, first), self.slot(pixel, last)) else {
            for (i, o) in (first..).zip(out.iter_mut()) {
                *o = self.start_film(pixel, i);
            }
            return;
        };
        for (o, v) in out.iter_mut().zip(&self.values[slot..]) {
            *o = (UNSTARTED, v[0]);
        }
    }

    /// The film point from the table, the inner sampler's word not computed yet.
    fn start_film(&self, pixel: UVec2, index: u32) -> (u64, Vec2) {
        match self.slot(pixel, index) {
            Some(slot) => (UNSTARTED, self.values[slot][0]),
            None => {
                let mut c = self.start(pixel, index);
                let film = self.inner_2d(&mut c);
                (c.state(), film)
            }
        }
    }
}

impl SampleTable {
    /// A 2D draw the table does not hold, from the inner sampler. Kept out of the table's
    /// path, so that path saves no registers for these calls.
    #[cold]
    #[inline(never)]
    fn inner_2d(&self, c: &mut SampleCursor) -> Vec2 {
        let mut inner = self.inner_cursor(c);
        let v = self.inner.get_2d(&mut inner);
        c.seek(inner.dimension());
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::params::Params;
    use crate::render::sampler::{PixelSample, SamplerContext};
    use crate::samplers::halton::Halton;
    use crate::samplers::SAMPLERS;

    /// Every draw a render could make, through the table and through the sampler alone.
    fn draws(s: &dyn Sampler, pixel: UVec2, i: u32) -> Vec<u32> {
        let (camera, mut stream) = PixelSample::start(s, pixel, i);
        let mut v = vec![camera.film, camera.lens(), stream.get_2d(), stream.get_2d()];
        v.push(Vec2::new(stream.get_1d(), stream.get_1d()));
        v.iter()
            .flat_map(|p| [p.x.to_bits(), p.y.to_bits()])
            .collect()
    }

    /// Every registered sampler at 8 spp for images of `res` (stratified's 2D draws are not
    /// two 1D draws, so a table must keep them as 2D draws).
    fn samplers(res: UVec2) -> Vec<(&'static str, Box<dyn Sampler>)> {
        let ctx = SamplerContext {
            resolution: res,
            spp_override: Some(8),
        };
        let v = serde_json::json!({});
        let p = Params::new(&v, "sampler").unwrap();
        let make = |name| {
            (
                name,
                SAMPLERS.get(name, "test").unwrap().1(&p, &ctx).unwrap(),
            )
        };
        SAMPLERS.names().into_iter().map(make).collect()
    }

    #[test]
    fn tabulated_draws_are_the_samplers_bit_for_bit() {
        let res = UVec2::new(37, 21);
        for ((name, plain), (_, inner)) in samplers(res).into_iter().zip(samplers(res)) {
            let table = SampleTable::new(inner, res);
            // Inside the table, and a pixel and a sample index outside it.
            for (x, y, i) in [(0, 0, 0), (36, 20, 7), (5, 9, 3), (40, 3, 1), (2, 2, 9)] {
                let p = UVec2::new(x, y);
                let (a, b) = (draws(&table, p, i), draws(plain.as_ref(), p, i));
                assert_eq!(a, b, "{name}: pixel {p} sample {i}");
            }
        }
    }

    #[test]
    fn a_run_of_starts_is_each_start() {
        let res = UVec2::new(9, 5);
        for ((name, plain), (_, inner)) in samplers(res).into_iter().zip(samplers(res)) {
            let table = SampleTable::new(inner, res);
            // Runs inside the table, running past its samples, and at a pixel outside it.
            for (x, y, first, n) in [(0, 0, 0, 8), (8, 4, 5, 5), (4, 2, 2, 4), (9, 1, 0, 3)] {
                let p = UVec2::new(x, y);
                for s in [&table as &dyn Sampler, plain.as_ref()] {
                    let mut run = vec![(0, Vec2::ZERO); n];
                    s.start_films(p, first, &mut run);
                    for (i, &(word, film)) in (first..).zip(&run) {
                        let (w, f) = s.start_film(p, i);
                        let same = w == word
                            && f.to_array().map(f32::to_bits) == film.to_array().map(f32::to_bits);
                        assert!(same, "{name}: pixel {p} sample {i}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_1d_draw_at_a_tabulated_dimension_is_the_inner_samplers_1d_draw() {
        let res = UVec2::new(8, 8);
        let halton = Halton::new(4, res, false);
        let table = SampleTable::new(Box::new(Halton::new(4, res, false)), res);
        let (mut a, mut b) = (table.start(UVec2::ONE, 2), halton.start(UVec2::ONE, 2));
        assert_eq!(
            table.get_1d(&mut a).to_bits(),
            halton.get_1d(&mut b).to_bits()
        );
        assert_eq!(table.get_2d(&mut a), halton.get_2d(&mut b));
        assert_eq!(a.dimension(), b.dimension());
    }
}
