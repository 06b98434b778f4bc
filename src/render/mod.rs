//! The render loop: tiles in parallel with rayon; each pixel's samples summed by one task in a
//! fixed order, so the bytes do not depend on the thread count.

pub mod camera;
pub mod exr_writer;
pub mod film;
pub mod filter;
pub mod integrator;
pub mod metrics;
pub mod output;
pub mod sample_table;
pub mod sampler;

use crate::core::geometry::{Ray, RayDifferential};
use crate::render::camera::Camera;
use crate::render::film::Film;
use crate::render::filter::{Filter, Reconstruction};
use crate::render::integrator::Integrator;
use crate::render::sampler::{CameraSample, PixelSample, Sampler};
use crate::scene::world::{World, PACKET_LANES};
use glam::{UVec2, Vec2, Vec3};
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
    /// How samples become pixels, where a pixel is not just its samples' mean (a filter wider
    /// than a pixel, a clamp, a scale); then `sampler` is made for the resolution plus the
    /// filter's margin on each side.
    pub film: Option<&'a Reconstruction>,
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
    /// How many tiles [`RenderJob::render`] advances its progress bar by: the image's, or
    /// with a filter wider than a pixel those of the image and its margin.
    pub fn tiles(&self) -> u64 {
        let margin = self.film.map_or(UVec2::ZERO, |f| f.filter.margin());
        tile_count(self.resolution + 2 * margin)
    }

    /// Mean radiance of the pixel's samples, with the counts of non-finite samples dropped
    /// and of samples the camera had no ray for.
    pub fn pixel(&self, pixel: UVec2) -> (Vec3, SampleCounts) {
        let spp = self.sampler.samples_per_pixel();
        let mut sum = [0f64; 3];
        let counts = self.samples(pixel, Vec2::ZERO, |_, ls| {
            // Summed in locals, so that the chain of additions stays in registers.
            let mut s = sum;
            for l in ls {
                s[0] += l.x as f64;
                s[1] += l.y as f64;
                s[2] += l.z as f64;
            }
            sum = s;
        });
        let n = spp as f64;
        let mean = Vec3::new(
            (sum[0] / n) as f32,
            (sum[1] / n) as f32,
            (sum[2] / n) as f32,
        );
        (mean, counts)
    }

    /// Traces sample pixel `pixel`'s samples, each at film position (its raster position less
    /// `shift`), and gives `add` their positions and radiances (black where non-finite or
    /// where the camera had no ray), in sample order, a run of samples at a time; returns
    /// those counts.
    fn samples(
        &self,
        pixel: UVec2,
        shift: Vec2,
        mut add: impl FnMut(&[Vec2], &[Vec3]),
    ) -> SampleCounts {
        let spp = self.sampler.samples_per_pixel();
        let mut counts = SampleCounts::default();
        // The pixel's samples in packets: camera rays made, traced together, then shaded
        // one by one in sample order.
        for start in (0..spp).step_by(PACKET_LANES) {
            let end = (start + PACKET_LANES as u32).min(spp);
            let count = (end - start) as usize;
            let mut starts = [(0, Vec2::ZERO); PACKET_LANES];
            self.sampler.start_films(pixel, start, &mut starts[..count]);
            let mut cameras = [CameraSample::at(Vec2::ZERO); PACKET_LANES];
            // Lanes past `count` repeat the last sample; they are never traced.
            let mut streams: [PixelSample; PACKET_LANES] = std::array::from_fn(|i| {
                let j = i.min(count - 1);
                let index = start + j as u32;
                let (camera_sample, samples) =
                    PixelSample::started(self.sampler, pixel, index, starts[j]);
                cameras[i] = camera_sample;
                cameras[i].film -= shift;
                samples
            });
            let mut rays = [Ray::new(Vec3::ZERO, Vec3::Z); PACKET_LANES];
            let mut made = [false; PACKET_LANES];
            self.camera
                .generate_rays(&cameras[..count], &mut rays[..count], &mut made[..count]);
            // Differentials only where textures filter over footprints: empty (and free)
            // otherwise.
            let mut diffs = Vec::new();
            if self.world.uses_footprints() {
                diffs.resize(PACKET_LANES, None);
            }
            let mut films = [Vec2::ZERO; PACKET_LANES];
            let mut n = 0;
            for (i, camera_sample) in cameras[..count].iter().enumerate() {
                if !made[i] {
                    counts.misses += 1;
                    add(&[camera_sample.film], &[Vec3::ZERO]);
                    continue;
                }
                if let Some(d) = diffs.get_mut(n) {
                    *d = self.differential(camera_sample, &rays[i], spp);
                }
                // The lanes that made a ray move to the front, in order (n ≤ i).
                if n != i {
                    streams.swap(n, i);
                    rays[n] = rays[i];
                }
                films[n] = camera_sample.film;
                n += 1;
            }
            let diffs = &diffs[..diffs.len().min(n)];
            let mut l = [Vec3::ZERO; PACKET_LANES];
            self.integrator.li_packet(
                &rays[..n],
                diffs,
                self.world,
                &mut streams[..n],
                &mut l[..n],
            );
            for l in &mut l[..n] {
                if !l.is_finite() {
                    counts.dropped += 1;
                    *l = Vec3::ZERO;
                }
            }
            add(&films[..n], &l[..n]);
        }
        counts
    }

    /// A camera ray's differentials, scaled to its share of the pixel (1/√spp, as pbrt-v3).
    fn differential(&self, sample: &CameraSample, ray: &Ray, spp: u32) -> Option<RayDifferential> {
        let d = self.camera.ray_differential(sample, ray)?;
        Some(d.scaled(ray, 1.0 / (spp as f32).sqrt()))
    }

    /// Renders the whole image, advancing `progress` by one per tile.
    pub fn render(&self, progress: &ProgressBar) -> Film {
        if let Some(film) = self.film {
            return self.render_filtered(film, progress);
        }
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

    /// [`RenderJob::render`] as pbrt-v3's film: samples are taken in pixels up to the
    /// filter's margin beyond the image too, each (clamped) is added to every pixel within the
    /// radius with the filter's weight, and a pixel is its weighted sum over its weights (at
    /// least 0), scaled. Tiles are summed into the film in tile order, so the bytes do not
    /// depend on the thread count.
    fn render_filtered(&self, film_options: &Reconstruction, progress: &ProgressBar) -> Film {
        let (filter, res) = (&film_options.filter, self.resolution);
        let margin = filter.margin();
        let samples = res + 2 * margin;
        // The sampler sees film pixel p as p + shift: a multiple of the Halton sampler's
        // 128-pixel tiling, so a pixel beyond the image draws what pbrt-v3's draws there.
        let shift = margin.map(|m| m.div_ceil(128) * 128);
        let start = shift - margin;
        let (tx, ty) = (samples.x.div_ceil(TILE), samples.y.div_ceil(TILE));
        let tile = |t: u32| {
            let origin = UVec2::new(t % tx, t / tx) * TILE;
            let end = (origin + TILE).min(samples);
            let mut sums = TileSums::new(origin, end, margin, filter, res);
            let mut counts = SampleCounts::default();
            for y in origin.y..end.y {
                for x in origin.x..end.x {
                    let q = start + UVec2::new(x, y);
                    let c = self.samples(q, shift.as_vec2(), |ps, ls| {
                        for (&p, &l) in ps.iter().zip(ls) {
                            sums.add(p, film_options.clamped(l));
                        }
                    });
                    counts.dropped += c.dropped;
                    counts.misses += c.misses;
                }
            }
            progress.inc(1);
            (sums.into_entries(), counts)
        };
        let n = (res.x * res.y) as usize;
        let (mut sum, mut weight) = (vec![glam::DVec3::ZERO; n], vec![0f64; n]);
        let mut film = Film::new(res);
        // A few rows of tiles at a time, summed in tile order: what is held besides the film
        // does not grow with the image's height.
        for rows in (0..ty).step_by(4) {
            let batch = rows * tx..(rows + 4).min(ty) * tx;
            let tiles: Vec<_> = batch.into_par_iter().map(tile).collect();
            for (entries, counts) in tiles {
                for (x, y, s, w) in entries {
                    let i = (y * res.x + x) as usize;
                    sum[i] += s;
                    weight[i] += w;
                }
                film.dropped_samples += counts.dropped;
                film.camera_misses += counts.misses;
            }
        }
        for ((p, s), w) in film.pixels.iter_mut().zip(&sum).zip(&weight) {
            if *w != 0.0 {
                *p = (*s / *w).max(glam::DVec3::ZERO).as_vec3() * film_options.scale;
            }
        }
        film
    }
}

/// One tile's filtered sums over the film pixels its samples reach.
struct TileSums<'a> {
    filter: &'a Filter,
    /// The first film pixel covered, and the covered width and height.
    first: (i64, i64),
    size: (i64, i64),
    res: UVec2,
    sum: Vec<glam::DVec3>,
    weight: Vec<f64>,
}

impl<'a> TileSums<'a> {
    /// For sample pixels `origin..end` (sample space: film pixels plus `margin`).
    fn new(origin: UVec2, end: UVec2, margin: UVec2, filter: &'a Filter, res: UVec2) -> Self {
        // A sample of sample pixel q sits in film pixel q − margin and reaches ⌈r⌉ further.
        let reach = filter.radius.ceil().as_ivec2().as_i64vec2() + 1;
        let m = margin.as_i64vec2();
        let lo = origin.as_i64vec2() - m - reach;
        let hi = end.as_i64vec2() - m + reach;
        let size = (hi.x - lo.x, hi.y - lo.y);
        let cells = (size.0 * size.1) as usize;
        TileSums {
            filter,
            first: (lo.x, lo.y),
            size,
            res,
            sum: vec![glam::DVec3::ZERO; cells],
            weight: vec![0.0; cells],
        }
    }

    /// Adds a sample of radiance `l` at film position `p`.
    fn add(&mut self, p: Vec2, l: Vec3) {
        let (first, size, res) = (self.first, self.size, self.res);
        let (sum, weight) = (&mut self.sum, &mut self.weight);
        let l = l.as_dvec3();
        self.filter.splat(p, |x, y, w| {
            if x < 0 || y < 0 || x >= res.x as i64 || y >= res.y as i64 {
                return;
            }
            let i = ((y - first.1) * size.0 + (x - first.0)) as usize;
            sum[i] += l * w as f64;
            weight[i] += w as f64;
        });
    }

    /// Its sums over the film pixels it covers inside the image, in row order.
    fn into_entries(self) -> Vec<(u32, u32, glam::DVec3, f64)> {
        let (first, size, res) = (self.first, self.size, self.res.as_i64vec2());
        (self.sum.into_iter().zip(self.weight).enumerate())
            .map(|(i, (s, w))| {
                (
                    first.0 + i as i64 % size.0,
                    first.1 + i as i64 / size.0,
                    s,
                    w,
                )
            })
            .filter(|&(x, y, ..)| (0..res.x).contains(&x) && (0..res.y).contains(&y))
            .map(|(x, y, s, w)| (x as u32, y as u32, s, w))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::geometry::Ray;
    use crate::render::camera::Pinhole;
    use crate::samplers::halton::Halton;
    use crate::scene::world::{Intersection, WorldBuilder};

    /// Returns NaN for odd sample indices, infinity for index 2, else 1.
    struct Poisoned;
    impl Integrator for Poisoned {
        fn li_hit(
            &self,
            _: &Ray,
            _: Option<&RayDifferential>,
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

    /// The same radiance everywhere.
    struct Constant(Vec3);
    impl Integrator for Constant {
        fn li_hit(
            &self,
            _: &Ray,
            _: Option<&RayDifferential>,
            _: Option<Intersection<'_>>,
            _: &World,
            _: &mut PixelSample,
        ) -> Vec3 {
            self.0
        }
    }

    /// A filtered pixel is a weighted sum over its weights: a constant image stays that
    /// constant, at the edges too and through Mitchell's negative lobe, on any thread count.
    #[test]
    fn a_filtered_constant_image_is_that_constant() {
        let world = WorldBuilder::new().build();
        let res = UVec2::new(21, 13);
        let camera = Pinhole::through_window(Vec3::Z, Vec3::ZERO, Vec3::X, Vec3::Y, Vec2::ONE, res);
        for json in [
            r#"{"type": "mitchell"}"#,
            r#"{"type": "gaussian", "radius": [1, 3]}"#,
        ] {
            let v: serde_json::Value = serde_json::from_str(json).unwrap();
            let p = crate::core::params::Params::new(&v, "filter").unwrap();
            let (_, create) = p.plugin(&crate::render::filter::FILTERS).unwrap();
            let film = crate::render::filter::Reconstruction {
                filter: create(&p).unwrap(),
                ..Default::default()
            };
            let sampler = Halton::new(8, res + 2 * film.filter.margin(), false);
            let job = RenderJob {
                world: &world,
                camera: &camera,
                sampler: &sampler,
                integrator: &Constant(Vec3::ONE),
                resolution: res,
                film: Some(&film),
            };
            let film = job.render(&ProgressBar::hidden());
            for p in &film.pixels {
                assert!((*p - Vec3::ONE).abs().max_element() < 1e-6, "{json}: {p}");
            }
            let one = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap();
            let again = one.install(|| job.render(&ProgressBar::hidden()));
            assert_eq!(again.pixels, film.pixels);
        }
    }

    /// Radiance 10 everywhere, clamped to luminance 1 (scaled to [1, 1, 1]) and the film
    /// scaled by 2: every pixel [2, 2, 2].
    #[test]
    fn the_sample_clamp_and_the_film_scale_apply_as_pbrt_v3s() {
        let world = WorldBuilder::new().build();
        let res = UVec2::new(9, 7);
        let camera = Pinhole::through_window(Vec3::Z, Vec3::ZERO, Vec3::X, Vec3::Y, Vec2::ONE, res);
        let sampler = Halton::new(4, res, false);
        let film = crate::render::filter::Reconstruction {
            max_sample_luminance: 1.0,
            scale: 2.0,
            ..Default::default()
        };
        let job = RenderJob {
            world: &world,
            camera: &camera,
            sampler: &sampler,
            integrator: &Constant(Vec3::splat(10.0)),
            resolution: res,
            film: Some(&film),
        };
        for p in job.render(&ProgressBar::hidden()).pixels {
            assert!((p - Vec3::splat(2.0)).abs().max_element() < 1e-5, "{p}");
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
            film: None,
        };
        let film = job.render(&ProgressBar::hidden());
        // Of 8 samples, 0, 4, 6 are finite ones: each pixel is 3/8.
        assert_eq!(film.dropped_samples, 5 * 200);
        assert!(film.pixels.iter().all(|p| *p == Vec3::splat(3.0 / 8.0)));
    }
}
