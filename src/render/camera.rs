//! Cameras: the `Camera` trait and the pinhole (perspective) camera, with an optional
//! off-axis window so a camera at a point can look through a given rectangle.

use crate::core::error::{Error, Result};
use crate::core::geometry::Ray;
use crate::core::params::Params;
use crate::core::plugins::Registry;
use crate::render::sampler::CameraSample;
use glam::{UVec2, Vec2, Vec3};

/// Turns a film position into a primary ray.
pub trait Camera: Send + Sync {
    /// The ray through the sample's film point (raster coordinates of the camera's own
    /// resolution), or `None` where the camera sees nothing (the pixel stays black and is
    /// counted).
    fn generate_ray(&self, sample: &CameraSample) -> Option<Ray>;
}

/// A camera constructor: the camera's JSON object and the film resolution.
pub type CameraConstructor = fn(&Params, UVec2) -> Result<Box<dyn Camera>>;

/// The camera types accepted in `camera.type`.
pub const CAMERAS: Registry<CameraConstructor> = Registry {
    kind: "camera",
    entries: &[("perspective", perspective)],
    aliases: &[],
};

fn perspective(p: &Params, resolution: UVec2) -> Result<Box<dyn Camera>> {
    Ok(Box::new(Pinhole::from_params(p, resolution)?))
}

/// A pinhole at `origin` looking through a planar window: raster (0, 0) is the window's
/// top-left corner `corner`, raster `raster` = (W, H) is `corner + right + down`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    /// Eye position.
    pub origin: Vec3,
    /// Top-left corner of the window.
    pub corner: Vec3,
    /// Full width of the window, left to right.
    pub right: Vec3,
    /// Full height of the window, top to bottom.
    pub down: Vec3,
    /// The film resolution the window spans, in pixels.
    pub raster: Vec2,
}

impl Pinhole {
    /// A symmetric perspective camera (right-handed: image right = dir × up) whose field of
    /// view `fov_deg` spans the shorter image axis, as pbrt's `perspective` does.
    pub fn look_at(
        from: Vec3,
        to: Vec3,
        up: Vec3,
        fov_deg: f32,
        resolution: UVec2,
    ) -> Result<Self> {
        let dir = (to - from).normalize_or_zero();
        let right = dir.cross(up).normalize_or_zero();
        if dir == Vec3::ZERO || right == Vec3::ZERO {
            return Err(Error::msg("`from`, `to` and `up` must not be collinear"));
        }
        let true_up = right.cross(dir);
        let half = (fov_deg.to_radians() * 0.5).tan();
        let aspect = resolution.x as f32 / resolution.y as f32;
        let (hw, hh) = if aspect >= 1.0 {
            (half * aspect, half)
        } else {
            (half, half / aspect)
        };
        Ok(Pinhole {
            origin: from,
            corner: from + dir - right * hw + true_up * hh,
            right: right * 2.0 * hw,
            down: -true_up * 2.0 * hh,
            raster: resolution.as_vec2(),
        })
    }

    /// An off-axis pinhole at `origin` whose image of `resolution` pixels is the rectangle
    /// centred at `center` spanning `size` along the unit directions `right` and `up`.
    pub fn through_window(
        origin: Vec3,
        center: Vec3,
        right: Vec3,
        up: Vec3,
        size: Vec2,
        resolution: UVec2,
    ) -> Self {
        Pinhole {
            origin,
            corner: center - right * (0.5 * size.x) + up * (0.5 * size.y),
            right: right * size.x,
            down: -up * size.y,
            raster: resolution.as_vec2(),
        }
    }

    /// Creates a camera from its JSON object (`type` is read by the registry).
    pub fn from_params(p: &Params, resolution: UVec2) -> Result<Self> {
        let from = p.req_vec3("from")?;
        if let Some(w) = p.get("window") {
            let wp = Params::new(w, p.key_path("window"))?;
            let center = wp.req_vec3("center")?;
            let right = wp.vec3("right", Vec3::X)?.normalize_or_zero();
            let up = wp.vec3("up", Vec3::Y)?.normalize_or_zero();
            let [w, h] = wp.size("size", None)?;
            if right == Vec3::ZERO || up == Vec3::ZERO || right.cross(up) == Vec3::ZERO {
                return Err(wp.error("up", "`right` and `up` must be non-zero and not parallel"));
            }
            wp.finish()?;
            let normal = right.cross(up);
            if (center - from).dot(normal).abs() < 1e-9 * (1.0 + from.length()) {
                return Err(p.error("from", "the eye lies in the window's plane"));
            }
            return Ok(Self::through_window(
                from,
                center,
                right,
                up,
                Vec2::new(w, h),
                resolution,
            ));
        }
        let to = p.req_vec3("to")?;
        let up = p.vec3("up", Vec3::Y)?;
        let fov = p.f32("fov", 40.0)?;
        if !(fov > 0.0 && fov < 180.0) {
            return Err(p.error("fov", format!("must be in (0, 180) degrees, found {fov}")));
        }
        Self::look_at(from, to, up, fov, resolution).map_err(|e| Error::at(p.path(), e.message))
    }
}

impl Camera for Pinhole {
    fn generate_ray(&self, sample: &CameraSample) -> Option<Ray> {
        let fx = sample.film.x / self.raster.x;
        let fy = sample.film.y / self.raster.y;
        let target = self.corner + self.right * fx + self.down * fy;
        let dir = target - self.origin;
        (dir != Vec3::ZERO).then(|| Ray::new(self.origin, dir))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_pixel_looks_forward_and_fov_spans_short_axis() {
        let res = UVec2::new(200, 100);
        let cam = Pinhole::look_at(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 90.0, res).unwrap();
        let ray = |x, y| {
            cam.generate_ray(&CameraSample {
                film: Vec2::new(x, y),
            })
        };
        let c = ray(100.0, 50.0).unwrap();
        assert!((c.dir - Vec3::NEG_Z).length() < 1e-6);
        // Top edge of the short (vertical) axis is 45° up.
        let top = ray(100.0, 0.0).unwrap();
        assert!((top.dir.y - top.dir.z.abs()).abs() < 1e-6);
        // Right edge: image right is +x for a camera looking down -z with +y up.
        let right = ray(200.0, 50.0).unwrap();
        assert!(right.dir.x > 0.0);
    }

    #[test]
    fn window_corners_map_to_raster_corners() {
        let cam = Pinhole::through_window(
            Vec3::new(3.0, 0.0, 10.0),
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec2::new(4.0, 2.0),
            UVec2::new(8, 4),
        );
        let r = cam
            .generate_ray(&CameraSample { film: Vec2::ZERO })
            .unwrap();
        let t = -r.origin.z / r.dir.z;
        assert!((r.at(t) - Vec3::new(-2.0, 1.0, 0.0)).length() < 1e-5);
    }
}
