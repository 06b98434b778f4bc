//! Cameras: the `Camera` trait and the pinhole (perspective) camera, with an optional
//! off-axis window so a camera at a point can look through a given rectangle.

use crate::core::error::{Error, Result};
use crate::core::geometry::{Ray, RayDifferential};
use crate::core::lanes::{self, F8, V8};
use crate::core::params::Params;
use crate::core::plugins::Registry;
use crate::core::sampling::concentric_disk;
use crate::render::sampler::CameraSample;
use glam::{UVec2, Vec2, Vec3};

/// [`Camera::generate_rays`] the plain way: [`Camera::generate_ray`] for each sample.
pub fn rays_one_at_a_time<C: Camera + ?Sized>(
    camera: &C,
    samples: &[CameraSample],
    rays: &mut [Ray],
    made: &mut [bool],
) {
    for ((sample, ray), made) in samples.iter().zip(rays).zip(made) {
        *made = store_ray(camera.generate_ray(sample), ray);
    }
}

/// Writes `ray` (if there is one) into `slot`; whether there was one. For
/// [`Camera::generate_rays`] built on [`Camera::generate_ray`].
#[inline(always)]
pub fn store_ray(ray: Option<Ray>, slot: &mut Ray) -> bool {
    ray.map(|r| *slot = r).is_some()
}

/// Turns a film position into a primary ray.
pub trait Camera: Send + Sync {
    /// The ray through the sample's film point (raster coordinates of the camera's own
    /// resolution), or `None` where the camera sees nothing (the pixel stays black and is
    /// counted).
    fn generate_ray(&self, sample: &CameraSample) -> Option<Ray>;

    /// [`Camera::generate_ray`] for each of `samples`: its ray into `rays` and `true` into
    /// `made` (both as long), or `false` where it has none (that lane of `rays` is left as it
    /// was). A camera whose rays are cheaper made together overrides it, with the same rays.
    ///
    /// Rays go straight into the caller's packet rather than through `Option`s: copying
    /// those into the packet loaded the camera's fresh stores at other offsets and widths,
    /// which stalls until they retire.
    fn generate_rays(&self, samples: &[CameraSample], rays: &mut [Ray], made: &mut [bool]) {
        rays_one_at_a_time(self, samples, rays, made);
    }

    /// The differentials of `ray`, [`Camera::generate_ray`]'s ray for `sample`, unscaled;
    /// `None` where the camera has none (the hit's texture footprint is then zero). By
    /// default pbrt-v3's Camera::GenerateRayDifferential: finite differences of rays a
    /// twentieth of a pixel away, forward, or backward where forward sees nothing.
    fn ray_differential(&self, sample: &CameraSample, ray: &Ray) -> Option<RayDifferential> {
        let toward = |axis: Vec2| {
            [0.05f32, -0.05].into_iter().find_map(|eps| {
                let mut near = *sample;
                near.film += axis * eps;
                let r = self.generate_ray(&near)?;
                let o = ray.origin + (r.origin - ray.origin) / eps;
                Some((o, ray.dir + (r.dir - ray.dir) / eps))
            })
        };
        Some(RayDifferential {
            rx: toward(Vec2::X)?,
            ry: toward(Vec2::Y)?,
        })
    }
}

/// The rays of the film points one pixel to the right and one down, with the same lens
/// point: pbrt-v3's own differentials for its perspective (thin lens included) and
/// orthographic cameras, whose rays vary linearly across the film.
fn one_pixel_over(camera: &impl Camera, sample: &CameraSample) -> Option<RayDifferential> {
    let toward = |axis: Vec2| {
        let mut near = *sample;
        near.film += axis;
        camera.generate_ray(&near).map(|r| (r.origin, r.dir))
    };
    Some(RayDifferential {
        rx: toward(Vec2::X)?,
        ry: toward(Vec2::Y)?,
    })
}

/// A camera constructor: the camera's JSON object and the film resolution.
pub type CameraConstructor = fn(&Params, UVec2) -> Result<Box<dyn Camera>>;

/// The camera types accepted in `camera.type`.
pub const CAMERAS: Registry<CameraConstructor> = Registry {
    kind: "camera",
    entries: &[
        ("perspective", perspective),
        ("orthographic", orthographic),
        ("environment", environment),
    ],
    aliases: &[],
};

fn perspective(p: &Params, resolution: UVec2) -> Result<Box<dyn Camera>> {
    Ok(Box::new(Pinhole::from_params(p, resolution)?))
}

fn orthographic(p: &Params, resolution: UVec2) -> Result<Box<dyn Camera>> {
    Ok(Box::new(Orthographic::from_params(p, resolution)?))
}

fn environment(p: &Params, resolution: UVec2) -> Result<Box<dyn Camera>> {
    Ok(Box::new(Environment::from_params(p, resolution)?))
}

/// A camera's frame from `from`, `to`, `up` and `right` (image right; default (to − from) ×
/// up, as the perspective camera's; pbrt's left-handed camera space gives its own): the
/// position, and the unit view direction, up and right.
fn view_frame(p: &Params) -> Result<(Vec3, Vec3, Vec3, Vec3)> {
    let from = p.req_vec3("from")?;
    let to = p.req_vec3("to")?;
    let up = p.vec3("up", Vec3::Y)?;
    let dir = (to - from).normalize_or_zero();
    let true_up = (up - dir * up.dot(dir)).normalize_or_zero();
    let right = match p.opt_vec3("right")? {
        Some(r) => r.normalize_or_zero(),
        None => dir.cross(true_up),
    };
    if dir == Vec3::ZERO
        || true_up == Vec3::ZERO
        || right.dot(dir).abs() > 1e-4
        || right == Vec3::ZERO
    {
        return Err(p.error(
            "up",
            "`from`, `to`, `up` (and `right`) must make a frame: up and right across the view",
        ));
    }
    Ok((from, dir, true_up, right))
}

/// pbrt-v3's EnvironmentCamera: every direction around `from`, equal-angle: raster x is the
/// azimuth φ = 2π·x/W from `right` toward the view direction, raster y the polar angle
/// θ = π·y/H from `up`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Environment {
    from: Vec3,
    /// The frame's right, up and view direction (pbrt's camera x, y, z).
    axes: [Vec3; 3],
    raster: Vec2,
}

impl Environment {
    /// Creates a camera from its JSON object: `from`, `to`, `up` and `right`, as the
    /// orthographic camera reads them.
    pub fn from_params(p: &Params, resolution: UVec2) -> Result<Self> {
        let (from, dir, up, right) = view_frame(p)?;
        Ok(Environment {
            from,
            axes: [right, up, dir],
            raster: resolution.as_vec2(),
        })
    }
}

impl Camera for Environment {
    fn generate_ray(&self, sample: &CameraSample) -> Option<Ray> {
        let theta = std::f32::consts::PI * sample.film.y / self.raster.y;
        let phi = 2.0 * std::f32::consts::PI * sample.film.x / self.raster.x;
        let (st, ct) = theta.sin_cos();
        let [x, y, z] = self.axes;
        let dir = x * (st * phi.cos()) + y * ct + z * (st * phi.sin());
        Some(Ray::new(self.from, dir))
    }
}

/// pbrt-v3's orthographic camera: parallel rays along the view direction, leaving a
/// rectangle through `from` whose shorter side is `screen` world units (pbrt's screen window
/// [-1, 1]: 2 by default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orthographic {
    /// Top-left corner of the rectangle the rays leave.
    corner: Vec3,
    /// Its full width, left to right, and height, top to bottom.
    right: Vec3,
    down: Vec3,
    /// The unit view direction.
    dir: Vec3,
    raster: Vec2,
}

impl Orthographic {
    /// Creates a camera from its JSON object: `from`, `to`, `up`, `screen` or
    /// `screen_window`, and `right` (image right; default (to − from) × up, as the perspective
    /// camera's; pbrt's left-handed camera space gives its own).
    pub fn from_params(p: &Params, resolution: UVec2) -> Result<Self> {
        let (from, dir, true_up, right) = view_frame(p)?;
        let [x0, x1, y0, y1] = Self::screen_window(p, resolution)?;
        Ok(Orthographic {
            corner: from + right * x0 + true_up * y1,
            right: right * (x1 - x0),
            down: -true_up * (y1 - y0),
            dir,
            raster: resolution.as_vec2(),
        })
    }

    /// The rectangle the rays leave, [x_min, x_max, y_min, y_max] along image right and up
    /// from `from`: `screen_window` as given, or centred with its shorter side `screen`.
    fn screen_window(p: &Params, resolution: UVec2) -> Result<[f32; 4]> {
        if let Some(w) = p.opt_numbers("screen_window")? {
            if p.get("screen").is_some() {
                return Err(p.error(
                    "screen_window",
                    "give `screen` or `screen_window`, not both",
                ));
            }
            let ok = w.len() == 4 && w.iter().all(|v| v.is_finite()) && w[0] < w[1] && w[2] < w[3];
            return match ok {
                true => Ok([w[0], w[1], w[2], w[3]]),
                false => Err(p.error(
                    "screen_window",
                    "must be [x_min, x_max, y_min, y_max] with x_min < x_max and y_min < y_max",
                )),
            };
        }
        let screen = p.f32("screen", 2.0)?;
        if !(screen > 0.0 && screen.is_finite()) {
            return Err(p.error("screen", format!("must be > 0, found {screen}")));
        }
        let aspect = resolution.x as f32 / resolution.y as f32;
        let (w, h) = match aspect >= 1.0 {
            true => (screen * aspect, screen),
            false => (screen, screen / aspect),
        };
        Ok([-0.5 * w, 0.5 * w, -0.5 * h, 0.5 * h])
    }
}

impl Camera for Orthographic {
    fn generate_ray(&self, sample: &CameraSample) -> Option<Ray> {
        let (fx, fy) = (sample.film.x / self.raster.x, sample.film.y / self.raster.y);
        Some(Ray::new(
            self.corner + self.right * fx + self.down * fy,
            self.dir,
        ))
    }

    fn ray_differential(&self, sample: &CameraSample, _: &Ray) -> Option<RayDifferential> {
        one_pixel_over(self, sample)
    }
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
    /// A thin lens in place of the pinhole, for depth of field.
    pub lens: Option<ThinLens>,
}

/// pbrt-v3's thin lens: rays leave a disk of `radius` around the eye, in the plane parallel
/// to the window, and each passes through the point where its pinhole ray meets the plane of
/// focus, `focal_distance` in front of the eye along the window's normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThinLens {
    /// Lens radius, world units (> 0).
    pub radius: f32,
    /// Distance of the plane of focus from the eye along the view axis, world units (> 0).
    pub focal_distance: f32,
    /// The lens's x and y (the window's unit right and up) and the view axis (the window's
    /// unit normal, toward it).
    frame: [Vec3; 3],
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
            lens: None,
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
            lens: None,
        }
    }

    /// This camera with a thin lens of `radius` focused at `focal_distance` (world units).
    pub fn with_lens(mut self, radius: f32, focal_distance: f32) -> Self {
        let n = self.right.cross(self.down).normalize_or_zero();
        let axis = if (self.corner - self.origin).dot(n) < 0.0 {
            -n
        } else {
            n
        };
        let frame = [
            self.right.normalize_or_zero(),
            -self.down.normalize_or_zero(),
            axis,
        ];
        self.lens = Some(ThinLens {
            radius,
            focal_distance,
            frame,
        });
        self
    }

    /// Reads `lens_radius` (default 0: a pinhole) and `focal_distance` (default 1e6, as
    /// pbrt's).
    fn with_lens_from(mut self, p: &Params) -> Result<Self> {
        let radius = p.f32("lens_radius", 0.0)?;
        let focal_distance = p.f32("focal_distance", 1e6)?;
        if !(radius >= 0.0 && radius.is_finite()) {
            return Err(p.error("lens_radius", format!("must be >= 0, found {radius}")));
        }
        if !(focal_distance > 0.0 && focal_distance.is_finite()) {
            return Err(p.error(
                "focal_distance",
                format!("must be > 0, found {focal_distance}"),
            ));
        }
        if radius > 0.0 {
            self = self.with_lens(radius, focal_distance);
        }
        Ok(self)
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
            return Self::through_window(from, center, right, up, Vec2::new(w, h), resolution)
                .with_lens_from(p);
        }
        let to = p.req_vec3("to")?;
        let up = p.vec3("up", Vec3::Y)?;
        let fov = p.f32("fov", 40.0)?;
        if !(fov > 0.0 && fov < 180.0) {
            return Err(p.error("fov", format!("must be in (0, 180) degrees, found {fov}")));
        }
        Self::look_at(from, to, up, fov, resolution)
            .map_err(|e| Error::at(p.path(), e.message))?
            .with_lens_from(p)
    }
}

impl Camera for Pinhole {
    fn generate_ray(&self, sample: &CameraSample) -> Option<Ray> {
        let fx = sample.film.x / self.raster.x;
        let fy = sample.film.y / self.raster.y;
        let target = self.corner + self.right * fx + self.down * fy;
        let dir = target - self.origin;
        if dir == Vec3::ZERO {
            return None;
        }
        let Some(lens) = self.lens else {
            return Some(Ray::new(self.origin, dir));
        };
        // pbrt-v3's PerspectiveCamera: the pinhole ray's point on the plane of focus, seen
        // from a point of the lens disk (the window's right and up as the lens's x and y).
        let [x, y, axis] = lens.frame;
        let focus = self.origin + dir * (lens.focal_distance / dir.dot(axis));
        let on_lens = concentric_disk(sample.lens()) * lens.radius;
        let origin = self.origin + x * on_lens.x + y * on_lens.y;
        let to_focus = focus - origin;
        (to_focus != Vec3::ZERO).then(|| Ray::new(origin, to_focus))
    }

    /// Without a lens, a packet's rays made in lanes: the same operations per lane as
    /// [`Pinhole::generate_ray`].
    fn generate_rays(&self, samples: &[CameraSample], rays: &mut [Ray], made: &mut [bool]) {
        if self.lens.is_some() || samples.len() > lanes::N {
            return rays_one_at_a_time(self, samples, rays, made);
        }
        #[cfg(target_arch = "x86_64")]
        if crate::core::cpu::has_avx2() {
            // SAFETY: the processor has AVX2.
            return unsafe { self.rays_in_lanes_avx2(samples, rays, made) };
        }
        self.rays_in_lanes(samples, rays, made)
    }

    fn ray_differential(&self, sample: &CameraSample, _: &Ray) -> Option<RayDifferential> {
        one_pixel_over(self, sample)
    }
}

impl Pinhole {
    /// [`Pinhole::rays_in_lanes`] built for AVX2: the same IEEE operations (no fused
    /// multiply-add), eight lanes in one register.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn rays_in_lanes_avx2(
        &self,
        samples: &[CameraSample],
        rays: &mut [Ray],
        made: &mut [bool],
    ) {
        self.rays_in_lanes(samples, rays, made)
    }

    /// Up to [`lanes::N`] rays without a lens, in lanes.
    #[inline(always)]
    fn rays_in_lanes(&self, samples: &[CameraSample], rays: &mut [Ray], made: &mut [bool]) {
        let (mut x, mut y) = (F8::default(), F8::default());
        for (k, s) in samples.iter().enumerate() {
            (x.0[k], y.0[k]) = (s.film.x, s.film.y);
        }
        let (fx, fy) = (x / F8::splat(self.raster.x), y / F8::splat(self.raster.y));
        let target = V8::splat(self.corner)
            + V8::splat(self.right).scale(fx)
            + V8::splat(self.down).scale(fy);
        let dir = target - V8::splat(self.origin);
        let unit = dir.normalize();
        for (k, (ray, made)) in rays.iter_mut().zip(made).enumerate() {
            *made = dir.lane(k) != Vec3::ZERO;
            if *made {
                *ray = Ray {
                    origin: self.origin,
                    dir: unit.lane(k),
                    t_max: f32::INFINITY,
                };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_environment_camera_maps_raster_to_equal_angles() {
        let v = serde_json::json!({"from": [1, 2, 3], "to": [1, 2, 2], "up": [0, 1, 0]});
        let p = Params::new(&v, "camera").unwrap();
        let cam = Environment::from_params(&p, UVec2::new(200, 100)).unwrap();
        let dir = |x: f32, y: f32| {
            let ray = cam
                .generate_ray(&CameraSample::at(Vec2::new(x, y)))
                .unwrap();
            assert_eq!(ray.origin, Vec3::new(1.0, 2.0, 3.0));
            ray.dir
        };
        // Right is (to − from) × up = +x; a quarter turn later the view direction, −z.
        for (x, y, expect) in [
            (0.0, 50.0, Vec3::X),
            (50.0, 50.0, Vec3::NEG_Z),
            (100.0, 50.0, Vec3::NEG_X),
            (150.0, 50.0, Vec3::Z),
            (37.0, 0.0, Vec3::Y),
            (37.0, 100.0, Vec3::NEG_Y),
        ] {
            assert!(
                (dir(x, y) - expect).length() < 1e-5,
                "({x}, {y}): {}",
                dir(x, y)
            );
        }
    }

    #[test]
    fn centre_pixel_looks_forward_and_fov_spans_short_axis() {
        let res = UVec2::new(200, 100);
        let cam = Pinhole::look_at(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 90.0, res).unwrap();
        let ray = |x, y| cam.generate_ray(&CameraSample::at(Vec2::new(x, y)));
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
    fn a_thin_lens_focuses_on_its_plane_and_blurs_by_the_circle_of_confusion() {
        let res = UVec2::new(64, 48);
        let pinhole = Pinhole::look_at(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 40.0, res).unwrap();
        let (r, f) = (0.3, 5.0);
        let cam = pinhole.with_lens(r, f);
        let film = Vec2::new(40.3, 11.7);
        let through = pinhole.generate_ray(&CameraSample::at(film)).unwrap();
        let hit = |ray: &Ray, z: f32| ray.at((z - ray.origin.z) / ray.dir.z);
        // The lens centre is the pinhole.
        let centre = cam.generate_ray(&CameraSample::at(film)).unwrap();
        assert!((centre.origin - Vec3::ZERO).length() < 1e-6);
        assert!((centre.dir - through.dir).length() < 1e-6);
        for k in 0..16 {
            // Lens samples on the rim: concentric_disk maps the square's border to the circle.
            let a = k as f32 / 16.0;
            let u = match k % 4 {
                0 => Vec2::new(a, 0.0),
                1 => Vec2::new(1.0, a),
                2 => Vec2::new(a, 1.0),
                _ => Vec2::new(0.0, a),
            };
            let on_lens = concentric_disk(u) * r;
            let lens = cam.lens.unwrap();
            let focus = through.at(lens.focal_distance / -through.dir.z);
            let origin = Vec3::new(on_lens.x, on_lens.y, 0.0);
            let ray = Ray::new(origin, focus - origin);
            // Every lens point sees the same point of the plane of focus ...
            assert!((hit(&ray, -f) - hit(&through, -f)).length() < 1e-4);
            // ... and a point at depth z is blurred over a circle of radius r·|1 − z/f|.
            for z in [2.0f32, 9.0] {
                let spread = (hit(&ray, -z) - hit(&through, -z)).length();
                let coc = r * (1.0 - z / f).abs() * (on_lens.length() / r);
                assert!((spread - coc).abs() < 1e-4, "z {z}: {spread} vs {coc}");
            }
        }
        // Through generate_ray, with the sampler's lens dimensions.
        let sampler = crate::samplers::halton::Halton::new(16, res, false);
        for i in 0..16 {
            let (mut sample, _) =
                crate::render::sampler::PixelSample::start(&sampler, UVec2::new(40, 11), i);
            sample.film = film;
            let ray = cam.generate_ray(&sample).unwrap();
            assert!(ray.origin.z.abs() < 1e-6 && ray.origin.length() <= r * 1.0001);
            assert!((hit(&ray, -f) - hit(&through, -f)).length() < 1e-4);
            let u = sample.lens();
            let expect = concentric_disk(u) * r;
            assert!((ray.origin.truncate() - expect).length() < 1e-6);
        }
    }

    #[test]
    fn orthographic_rays_are_parallel_and_span_the_screen() {
        let v =
            serde_json::json!({"from": [0, 0, 10], "to": [0, 0, 0], "up": [0, 1, 0], "screen": 4});
        let p = Params::new(&v, "camera").unwrap();
        let cam = Orthographic::from_params(&p, UVec2::new(200, 100)).unwrap();
        let ray = |x, y| {
            cam.generate_ray(&CameraSample::at(Vec2::new(x, y)))
                .unwrap()
        };
        for (x, y) in [(0.0, 0.0), (100.0, 50.0), (200.0, 100.0)] {
            assert!((ray(x, y).dir - Vec3::NEG_Z).length() < 1e-6);
        }
        // The shorter (vertical) side spans 4, the longer 8; image right is +x, up is +y.
        assert!((ray(100.0, 50.0).origin - Vec3::new(0.0, 0.0, 10.0)).length() < 1e-5);
        assert!((ray(0.0, 0.0).origin - Vec3::new(-4.0, 2.0, 10.0)).length() < 1e-5);
        assert!((ray(200.0, 100.0).origin - Vec3::new(4.0, -2.0, 10.0)).length() < 1e-5);
    }

    #[test]
    fn an_orthographic_screen_window_places_the_raster_corners() {
        let v = serde_json::json!({"from": [0, 0, 10], "to": [0, 0, 0], "up": [0, 1, 0],
                                   "screen_window": [-1, 3, -0.5, 1.5]});
        let p = Params::new(&v, "camera").unwrap();
        let cam = Orthographic::from_params(&p, UVec2::new(200, 100)).unwrap();
        let origin = |x, y| {
            let s = CameraSample::at(Vec2::new(x, y));
            cam.generate_ray(&s).unwrap().origin
        };
        // Raster (0, 0) is (x_min, y_max), raster (W, H) is (x_max, y_min).
        assert!((origin(0.0, 0.0) - Vec3::new(-1.0, 1.5, 10.0)).length() < 1e-5);
        assert!((origin(200.0, 100.0) - Vec3::new(3.0, -0.5, 10.0)).length() < 1e-5);
        for (bad, screen) in [
            (serde_json::json!([1, -1, 0, 1]), None),
            (serde_json::json!([0, 1, 0]), None),
            (serde_json::json!([0, 1, 0, 1]), Some(2.0)),
        ] {
            let mut v = serde_json::json!({"from": [0, 0, 10], "to": [0, 0, 0], "up": [0, 1, 0],
                                           "screen_window": bad});
            if let Some(screen) = screen {
                v["screen"] = serde_json::json!(screen);
            }
            let p = Params::new(&v, "camera").unwrap();
            let err = Orthographic::from_params(&p, UVec2::new(200, 100)).unwrap_err();
            assert!(err.to_string().contains("camera.screen_window"), "{err}");
        }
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
        let r = cam.generate_ray(&CameraSample::at(Vec2::ZERO)).unwrap();
        let t = -r.origin.z / r.dir.z;
        assert!((r.at(t) - Vec3::new(-2.0, 1.0, 0.0)).length() < 1e-5);
    }
}
