//! The display's cameras: a viewer's off-axis pinhole (ground truth) and the display camera of
//! one projector (paper, section II-B).

use super::eye_lanes::{self, Eye, LANES};
use super::Display;
use crate::core::geometry::Ray;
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

    /// Four samples at a time through [`eye_lanes::eyes`] where the CPU has AVX2: the same
    /// rays, bit for bit.
    fn generate_rays(&self, samples: &[CameraSample], rays: &mut [Ray], made: &mut [bool]) {
        if !crate::core::cpu::has_avx2() {
            return rays_one_at_a_time(self, samples, rays, made);
        }
        #[cfg(target_arch = "x86_64")]
        for ((samples, rays), made) in (samples.chunks(LANES))
            .zip(rays.chunks_mut(LANES))
            .zip(made.chunks_mut(LANES))
        {
            // A short chunk repeats its last sample in the spare lanes.
            let films = std::array::from_fn(|i| samples[i.min(samples.len() - 1)].film);
            // SAFETY: AVX2 was checked above.
            let eyes = unsafe { eye_lanes::eyes(self.display, self.projector, &films) };
            for (((sample, ray), made), eye) in samples.iter().zip(rays).zip(made).zip(eyes) {
                let r = match eye {
                    Eye::Decided(s, e) => e.and_then(|e| self.ray_between(s, e)),
                    Eye::Undecided => self.generate_ray(sample),
                };
                *made = store_ray(r, ray);
            }
        }
    }
}
