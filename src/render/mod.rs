//! The render loop: tiles in parallel with rayon; each pixel's samples summed by one task in a
//! fixed order, so the bytes do not depend on the thread count.

pub mod camera;
pub mod film;
pub mod integrator;
pub mod metrics;
pub mod output;
pub mod sample_table;
pub mod sampler;

use crate::core::geometry::Ray;
use crate::render::camera::Camera;
use crate::render::film::Film;
use crate::render::integrator::Integrator;
use crate::render::sampler::{PixelSample, Sampler};
use crate::scene::world::{World, PACKET_LANES};
use glam::{UVec2, Vec3};
use indicatif::ProgressBar;
use rayon::prelude::*;

/// Edge of the square tiles work is split into.
pub const TILE: u32 = 16;

/// Everything one image needs: what to see, from where, and how.
#[derive(Clone, Copy)]
pub struct RenderJob<'a> {
    /// The world, with its BVH.
    pub world: &'a World,
    /// Makes the ray of each film sample.
    pub camera: &'a dyn Camera,
    /// The sampler.
    pub sampler: &'a dyn Sampler,
    /// The integrator.
    pub integrator: &'a dyn Integrator,
    /// Film resolution.
    pub resolution: UVec2,
}

/// Per-pixel tallies of samples that carried no radiance.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SampleCounts {
    /// Non-finite radiance, replaced by black.
    pub dropped: u64,
    /// No camera ray.
    pub misses: u64,
}

/// Number of tiles of an image, for sizing progress bars.
pub fn tile_count(resolution: UVec2) -> u64 {
    (resolution.x.div_ceil(TILE) as u64) * (resolution.y.div_ceil(TILE) as u64)
}

impl RenderJob<'_> {
    /// Mean radiance of the pixel's samples, with the counts of non-finite samples dropped
    /// and of samples the camera had no ray for.
    pub fn pixel(&self, pixel: UVec2) -> (Vec3, SampleCounts) {
        let spp = self.sampler.samples_per_pixel();
        let mut sum = [0f64; 3];
        let mut counts = SampleCounts::default();
        // The pixel's samples in packets: camera rays made, traced together, then shaded
        // one by one in sample order.
        for start in (0..spp).step_by(PACKET_LANES) {
            let end = (start + PACKET_LANES as u32).min(spp);
            let mut started = (start..end).map(|i| PixelSample::start(self.sampler, pixel, i));
            let (camera0, samples0) = started.next().expect("start < end");
            let mut streams: [PixelSample; PACKET_LANES] =
                std::array::from_fn(|_| samples0.clone());
            let mut rays = [Ray::new(Vec3::ZERO, Vec3::Z); PACKET_LANES];
            let mut n = 0;
            for (camera_sample, samples) in std::iter::once((camera0, samples0)).chain(started) {
                match self.camera.generate_ray(&camera_sample) {
                    Some(ray) => {
                        (rays[n], streams[n]) = (ray, samples);
                        n += 1;
                    }
                    None => counts.misses += 1,
                }
            }
            let mut hits = [None; PACKET_LANES];
            self.world.intersect_packet(&rays[..n], &mut hits[..n]);
            let mut l = [Vec3::ZERO; PACKET_LANES];
            self.integrator.li_packet(
                &rays[..n],
                &hits[..n],
                self.world,
                &mut streams[..n],
                &mut l[..n],
            );
            for l in &l[..n] {
                if l.is_finite() {
                    sum[0] += l.x as f64;
                    sum[1] += l.y as f64;
                    sum[2] += l.z as f64;
                } else {
                    counts.dropped += 1;
                }
            }
        }
        let n = spp as f64;
        let mean = Vec3::new(
            (sum[0] / n) as f32,
            (sum[1] / n) as f32,
            (sum[2] / n) as f32,
        );
        (mean, counts)
    }

    /// Renders the whole image, advancing `progress` by one per tile.
    pub fn render(&self, progress: &ProgressBar) -> Film {
        let res = self.resolution;
        let (tx, ty) = (res.x.div_ceil(TILE), res.y.div_ceil(TILE));
        let tiles: Vec<(UVec2, Vec<Vec3>, SampleCounts)> = (0..tx * ty)
            .into_par_iter()
            .map(|t| {
                let origin = UVec2::new(t % tx, t / tx) * TILE;
                let end = (origin + TILE).min(res);
                let mut px = Vec::with_capacity((TILE * TILE) as usize);
                let mut counts = SampleCounts::default();
                for y in origin.y..end.y {
                    for x in origin.x..end.x {
                        let (v, c) = self.pixel(UVec2::new(x, y));
                        px.push(v);
                        counts.dropped += c.dropped;
                        counts.misses += c.misses;
                    }
                }
                progress.inc(1);
                (origin, px, counts)
            })
            .collect();
        let mut film = Film::new(res);
        for (origin, px, counts) in tiles {
            let w = (origin.x + TILE).min(res.x) - origin.x;
            for (i, v) in px.into_iter().enumerate() {
                let (x, y) = (origin.x + i as u32 % w, origin.y + i as u32 / w);
                film.pixels[(y * res.x + x) as usize] = v;
            }
            film.dropped_samples += counts.dropped;
            film.camera_misses += counts.misses;
        }
        film
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::geometry::Ray;
    use crate::render::camera::Pinhole;
    use crate::samplers::halton::Halton;
    use crate::scene::world::{Intersection, WorldBuilder};
    use glam::Vec2;

    /// Returns NaN for odd sample indices, infinity for index 2, else 1.
    struct Poisoned;
    impl Integrator for Poisoned {
        fn li_hit(
            &self,
            _: &Ray,
            _: Option<Intersection<'_>>,
            _: &World,
            samples: &mut PixelSample,
        ) -> Vec3 {
            match samples.index() {
                2 => Vec3::splat(f32::INFINITY),
                i if i % 2 == 1 => Vec3::splat(f32::NAN),
                _ => Vec3::ONE,
            }
        }
    }

    #[test]
    fn non_finite_samples_are_dropped_and_counted() {
        let world = WorldBuilder::new().build();
        let res = UVec2::new(20, 10);
        let camera = Pinhole::through_window(Vec3::Z, Vec3::ZERO, Vec3::X, Vec3::Y, Vec2::ONE, res);
        let sampler = Halton::new(8, res, false);
        let job = RenderJob {
            world: &world,
            camera: &camera,
            sampler: &sampler,
            integrator: &Poisoned,
            resolution: res,
        };
        let film = job.render(&ProgressBar::hidden());
        // Of 8 samples, 0, 4, 6 are finite ones: each pixel is 3/8.
        assert_eq!(film.dropped_samples, 5 * 200);
        assert!(film.pixels.iter().all(|p| *p == Vec3::splat(3.0 / 8.0)));
    }
}
