//! `parallax bench render`: run time of an 800×600, 8 spp Whitted render of a scene of about
//! 100k triangles laid out like the paper's killeroo scene (three figures, a floor, a wall, one
//! distant light), with meshes the project makes itself; and the rays per second of its BVH
//! queries alone, camera and shadow rays apart.

use crate::core::geometry::{Ray, SurfacePoint};
use crate::core::params::Params;
use crate::integrators::whitted;
use crate::render::camera::Pinhole;
use crate::render::sampler::PixelSample;
use crate::render::RenderJob;
use crate::samplers::halton::Halton;
use crate::scene::light::Light;
use crate::scene::material::{roughness_to_alpha, Material};
use crate::scene::procedural::torus_knot;
use crate::scene::world::{VertexShading, World, WorldBuilder};
use glam::{Mat4, UVec2, Vec2, Vec3};
use indicatif::ProgressBar;
use rayon::prelude::*;
use std::time::Instant;

/// Timings of one benchmark run.
#[derive(Clone, Debug)]
pub struct RenderBench {
    /// Triangles in the BVH.
    pub triangles: usize,
    /// Seconds to make the meshes and build the BVH.
    pub build_s: f64,
    /// Seconds to render (best of the repeats).
    pub render_s: f64,
    /// Camera rays per second of the best render.
    pub camera_rays_per_s: f64,
    /// The BVH queries alone, by kind.
    pub rates: RayRates,
    /// The rendered image.
    pub film: crate::render::film::Film,
}

/// Rays per second of the BVH queries alone, by kind: every camera ray of the render (nearest
/// hit, with its hit record), then one shadow ray from each hit toward each light (any hit).
#[derive(Clone, Copy, Debug)]
pub struct RayRates {
    /// Camera rays traced.
    pub camera_rays: usize,
    /// Camera rays per second.
    pub camera_per_s: f64,
    /// Shadow rays traced.
    pub shadow_rays: usize,
    /// Shadow rays per second.
    pub shadow_per_s: f64,
}

/// [`RayRates`] of `job`'s camera rays and the shadow rays from their hits.
pub fn ray_rates(job: &RenderJob) -> RayRates {
    let (res, spp) = (job.resolution, job.sampler.samples_per_pixel() as usize);
    let samples = res.x as usize * res.y as usize * spp;
    let rays: Vec<Ray> = (0..samples)
        .into_par_iter()
        .filter_map(|i| {
            let p = (i / spp) as u32;
            let pixel = UVec2::new(p % res.x, p / res.x);
            let (sample, _) = PixelSample::start(job.sampler, pixel, (i % spp) as u32);
            job.camera.generate_ray(&sample)
        })
        .collect();
    let t = Instant::now();
    let hits: Vec<SurfacePoint> = (rays.par_iter())
        .filter_map(|r| job.world.intersect(r).map(|h| h.point))
        .collect();
    let camera_s = t.elapsed().as_secs_f64();
    let lights = job.world.lights();
    let shadow: Vec<Ray> = (hits.par_iter())
        .flat_map_iter(|p| {
            lights
                .iter()
                .filter_map(|l| l.sample_li(p, Vec2::splat(0.5)))
        })
        .map(|s| s.shadow_ray)
        .collect();
    let t = Instant::now();
    let blocked = shadow.par_iter().filter(|r| job.world.occluded(r)).count();
    let shadow_s = t.elapsed().as_secs_f64();
    std::hint::black_box(blocked);
    RayRates {
        camera_rays: rays.len(),
        camera_per_s: rays.len() as f64 / camera_s,
        shadow_rays: shadow.len(),
        shadow_per_s: shadow.len() as f64 / shadow_s,
    }
}

/// The benchmark world: three 33k-triangle knots (red, green, blue plastic), a matte floor and
/// back wall, one distant light; pbrt-like world coordinates with z up.
pub fn killeroo_like_world() -> World {
    let mut b = WorldBuilder::new();
    let matte = b.add_material(Material::Matte {
        kd: Vec3::splat(0.5),
    });
    let quad = [
        Vec3::new(-1000.0, -1000.0, 0.0),
        Vec3::new(1000.0, -1000.0, 0.0),
        Vec3::new(1000.0, 1000.0, 0.0),
        Vec3::new(-1000.0, 1000.0, 0.0),
    ];
    let tris = [[0, 1, 2], [0, 2, 3]];
    let floor = Mat4::from_translation(Vec3::new(0.0, 0.0, -98.0));
    let wall = Mat4::from_translation(Vec3::new(-200.0, 0.0, 0.0))
        * Mat4::from_rotation_y(90f32.to_radians());
    for m in [floor, wall] {
        b.add_mesh(&quad, &tris, VertexShading::default(), m, matte, None)
            .expect("valid quad");
    }
    let knot = torus_knot(2.0, 3.0, 0.45, 660, 25);
    let figures = [
        (
            Vec3::new(0.9, 0.1, 0.1),
            0.025,
            Vec3::new(-100.0, 120.0, 0.0),
        ),
        (Vec3::new(0.1, 0.9, 0.1), 0.25, Vec3::new(0.0, 0.0, 0.0)),
        (
            Vec3::new(0.1, 0.1, 0.9),
            0.25,
            Vec3::new(100.0, -120.0, 0.0),
        ),
    ];
    for (color, roughness, at) in figures {
        let m = b.add_material(Material::Plastic {
            kd: color,
            ks: color,
            alpha: roughness_to_alpha(roughness),
        });
        let t = Mat4::from_translation(at)
            * Mat4::from_rotation_z(-60f32.to_radians())
            * Mat4::from_scale(Vec3::splat(25.0));
        b.add_mesh(
            &knot.positions,
            &knot.triangles,
            VertexShading {
                normals: knot.normals.as_deref(),
                uvs: None,
            },
            t,
            m,
            None,
        )
        .expect("valid knot");
    }
    b.add_light(Light::Distant {
        to_light: Vec3::new(400.0, 0.0, 200.0).normalize(),
        radiance: Vec3::splat(3.0),
    });
    b.build()
}

/// Builds the world once and renders it `repeats` times at `resolution` and `spp`.
pub fn run(resolution: UVec2, spp: u32, repeats: u32, progress: &ProgressBar) -> RenderBench {
    let t0 = Instant::now();
    let world = killeroo_like_world();
    let build_s = t0.elapsed().as_secs_f64();
    let camera = Pinhole::look_at(
        Vec3::new(400.0, 0.0, 0.0),
        Vec3::ZERO,
        Vec3::Z,
        39.0,
        resolution,
    )
    .expect("valid camera");
    let sampler = Halton::new(spp, resolution, false);
    let params = serde_json::json!({ "type": "whitted" });
    let params = Params::new(&params, "integrator").expect("object");
    let integrator = whitted::create(&params, &Default::default()).expect("default whitted");
    let job = RenderJob {
        world: &world,
        camera: &camera,
        sampler: &sampler,
        integrator: integrator.as_ref(),
        resolution,
        film: None,
    };
    let mut best = f64::INFINITY;
    let mut film = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        film = Some(job.render(progress));
        best = best.min(t.elapsed().as_secs_f64());
    }
    let rays = resolution.x as f64 * resolution.y as f64 * spp as f64;
    let rates = ray_rates(&job);
    RenderBench {
        rates,
        triangles: world.primitive_count(),
        build_s,
        render_s: best,
        camera_rays_per_s: rays / best,
        film: film.expect("at least one render"),
    }
}
