//! `parallax bench cameras`: the time to make one projector film's camera rays, one at a
//! time and in the render's packets, for a display scene.

use crate::core::geometry::Ray;
use crate::display::cameras::DisplayCamera;
use crate::display::Display;
use crate::render::camera::Camera;
use crate::render::sampler::CameraSample;
use crate::{Error, Result};
use glam::{Vec2, Vec3};
use std::time::Instant;

/// Rays per packet, as the render makes them (one pixel's samples at 8 spp).
const PACKET: usize = 8;

/// What making the rays cost.
pub struct Timing {
    /// Rays made per round.
    pub rays: usize,
    /// Nanoseconds per ray one at a time (`Camera::generate_ray`), the best round.
    pub one_ns: f64,
    /// Nanoseconds per ray in packets (`Camera::generate_rays`), the best round.
    pub packet_ns: f64,
}

/// Makes the rays of projector `projector` for `spp` samples in every pixel of the screen
/// (spread across each pixel), `repeats` (at least 1) times each way on one thread; refuses
/// if the two ways do not make the same rays.
pub fn measure(d: &Display, projector: usize, spp: u32, repeats: u32) -> Result<Timing> {
    let res = d.screen.resolution;
    let films: Vec<CameraSample> = (0..res.y)
        .flat_map(|y| (0..res.x).map(move |x| (x, y)))
        .flat_map(|(x, y)| {
            (0..spp).map(move |i| {
                let f = (i as f32 + 0.5) / spp as f32;
                CameraSample::at(Vec2::new(x as f32 + f, y as f32 + 1.0 - f))
            })
        })
        .collect();
    let cam = DisplayCamera::new(d, projector);
    let mut one: Vec<Option<Ray>> = vec![None; films.len()];
    let mut packets = vec![Ray::new(Vec3::ZERO, Vec3::Z); films.len()];
    let mut made = vec![false; films.len()];
    let (mut one_s, mut packet_s) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        for (sample, ray) in films.iter().zip(&mut one) {
            *ray = cam.generate_ray(sample);
        }
        one_s = one_s.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let lanes = packets.chunks_mut(PACKET).zip(made.chunks_mut(PACKET));
        for (s, (r, m)) in films.chunks(PACKET).zip(lanes) {
            cam.generate_rays(s, r, m);
        }
        packet_s = packet_s.min(t.elapsed().as_secs_f64());
    }
    let bits =
        |r: &Option<Ray>| r.map(|r| [r.origin, r.dir].map(|v| v.to_array().map(f32::to_bits)));
    let packets = packets.iter().zip(&made).map(|(r, &m)| m.then_some(*r));
    if !one.iter().map(bits).eq(packets.map(|r| bits(&r))) {
        return Err(Error::msg(
            "bench cameras: packets made rays other than the single rays",
        ));
    }
    let n = films.len().max(1) as f64;
    Ok(Timing {
        rays: films.len(),
        one_ns: 1e9 * one_s / n,
        packet_ns: 1e9 * packet_s / n,
    })
}
