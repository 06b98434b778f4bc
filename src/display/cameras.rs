//! The display's cameras: a viewer's off-axis pinhole (ground truth) and the display camera of
//! one projector (paper, section II-B).

use super::eye_lanes::{self, LANES};
use super::Display;
use crate::core::geometry::Ray;
use crate::core::lanes::{self, F8, V8};
use crate::render::camera::{rays_one_at_a_time, store_ray, Camera, Pinhole};
use crate::render::sampler::CameraSample;
use glam::{DVec3, UVec2};

/// The ground-truth camera of the viewer at display-space `e`: a pinhole at `e` whose image is
/// exactly the screen, as a film of `resolution` pixels (the screen's, unless overridden).
pub fn viewer_camera(d: &Display, e: DVec3, resolution: UVec2) -> Pinhole {
    let s = &d.screen;
    let size = s.size.as_vec2();
    Pinhole::through_window(s.to_world(e), s.center, s.right, s.up, size, resolution)
}

/// The display camera of one projector: for a screen sample s, the ray p → s has a horizontal
/// coordinate ρ; the diffuser sends it along the cone of directions with that ρ, which meets
/// the viewer line at e; the scene is traced along e → s, so objects in front of the screen
/// are hit before s. Where the cone misses the line there is no ray (the pixel stays black).
pub struct DisplayCamera<'a> {
    display: &'a Display,
    projector: DVec3,
}

impl<'a> DisplayCamera<'a> {
    /// The camera of projector `index`.
    pub fn new(display: &'a Display, index: usize) -> Self {
        DisplayCamera {
            display,
            projector: display.projectors[index],
        }
    }

    /// The viewer-line point e that sees screen point `s` lit by this projector.
    pub fn eye_for(&self, s: DVec3) -> Option<DVec3> {
        let (rho, _) = self.display.diffuser.rho_eta(s - self.projector);
        self.display.cone_hit(s, rho)
    }
}

impl DisplayCamera<'_> {
    /// The scene ray e → s, none where e and s meet in the world.
    fn ray_between(&self, s: DVec3, e: DVec3) -> Option<Ray> {
        let screen = &self.display.screen;
        let origin = screen.to_world(e);
        let dir = screen.to_world(s) - origin;
        (dir.length_squared() > 0.0).then(|| Ray::new(origin, dir))
    }
}

impl Camera for DisplayCamera<'_> {
    fn generate_ray(&self, sample: &CameraSample) -> Option<Ray> {
        let screen = &self.display.screen;
        let s = screen.point(sample.film.x as f64, sample.film.y as f64);
        self.ray_between(s, self.eye_for(s)?)
    }

    /// Eight samples at a time in lanes where the CPU has AVX2 ([`eye_lanes::eye_lanes`],
    /// then the rays e → s): the same rays, bit for bit.
    fn generate_rays(&self, samples: &[CameraSample], rays: &mut [Ray], made: &mut [bool]) {
        if !crate::core::cpu::has_avx2() {
            return rays_one_at_a_time(self, samples, rays, made);
        }
        #[cfg(target_arch = "x86_64")]
        for ((samples, rays), made) in (samples.chunks(lanes::N))
            .zip(rays.chunks_mut(lanes::N))
            .zip(made.chunks_mut(lanes::N))
        {
            // SAFETY: AVX2 was checked above.
            unsafe { self.rays_in_lanes_avx2(samples, rays, made) };
        }
    }
}

impl DisplayCamera<'_> {
    /// Up to [`lanes::N`] rays: their eyes in two calls of [`eye_lanes::eye_lanes`], then
    /// [`DisplayCamera::ray_between`]'s f32 arithmetic in lanes (the same IEEE operations in
    /// its order). Lanes the eyes leave undecided go the scalar way.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn rays_in_lanes_avx2(
        &self,
        samples: &[CameraSample],
        rays: &mut [Ray],
        made: &mut [bool],
    ) {
        // A short chunk repeats its last sample in the spare lanes.
        let film = |i: usize| samples[i.min(samples.len() - 1)].film;
        let (d, p) = (self.display, self.projector);
        let halves = [0, LANES].map(|at| {
            let films = std::array::from_fn(|i| film(at + i));
            eye_lanes::eye_lanes(d, p, &films)
        });
        // Both halves' f64 lanes as eight f32 lanes (`as f32`, as ray_between converts).
        let f8 = |a: &[f64; LANES], b: &[f64; LANES]| {
            let mut v = [0.0; lanes::N];
            for i in 0..LANES {
                (v[i], v[i + LANES]) = (a[i] as f32, b[i] as f32);
            }
            F8(v)
        };
        let [lo, hi] = &halves;
        let (sx, sy) = (f8(&lo.s[0], &hi.s[0]), f8(&lo.s[1], &hi.s[1]));
        let e = V8 {
            x: f8(&lo.e[0], &hi.e[0]),
            y: f8(&lo.e[1], &hi.e[1]),
            z: f8(&lo.e[2], &hi.e[2]),
        };
        // s lies on the screen (z = 0).
        let origin = d.screen.to_world_lanes(e.x, e.y, e.z);
        let dir = d.screen.to_world_lanes(sx, sy, F8::splat(0.0)) - origin;
        let long = dir.dot(dir).gt(F8::splat(0.0));
        let unit = dir.normalize();
        for (k, ((sample, ray), made)) in samples.iter().zip(rays).zip(made).enumerate() {
            let (bits, bit) = (&halves[k / LANES], 1 << (k % LANES));
            *made = match (bits.decided & bit != 0, bits.found & bit != 0) {
                (false, _) => store_ray(self.generate_ray(sample), ray),
                (true, false) => false,
                (true, true) => long.0[k] != 0,
            };
            // Written here, not through an Option: that form took a fifth longer in
            // `parallax bench cameras`.
            if *made && bits.decided & bit != 0 {
                *ray = Ray {
                    origin: origin.lane(k),
                    dir: unit.lane(k),
                    t_max: f32::INFINITY,
                };
            }
        }
    }
}
