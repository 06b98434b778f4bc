//! Whitted's packets shaded in lanes ([`parallax::scene::hit_lanes`]) against one sample at a
//! time: the same radiance, bit for bit, for every sample of camera-like and incoherent
//! packets, on plain triangles with and without vertex normals (some turned away from
//! their faces), under several distant lights (one black), with misses and, to take the
//! other path, a sphere in the packets.

use glam::{Mat3, Mat4, UVec2, Vec3};
use parallax::core::geometry::Ray;
use parallax::core::params::Params;
use parallax::integrators::INTEGRATORS;
use parallax::render::integrator::{Integrator, IntegratorContext};
use parallax::render::sampler::PixelSample;
use parallax::samplers::halton::Halton;
use parallax::scene::light::Light;
use parallax::scene::material::Material;
use parallax::scene::world::{VertexShading, World, WorldBuilder, PACKET_LANES};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// A wavy grid with vertex normals (every seventh flipped), a flat floor without, a plastic
/// and a matte material, and a sphere to one side, under `lights` (distant).
fn world(lights: &[(Vec3, Vec3)]) -> World {
    world_with(lights, None)
}

/// [`world`] with a point light at `point`, if given.
fn world_with(lights: &[(Vec3, Vec3)], point: Option<Vec3>) -> World {
    let mut b = WorldBuilder::new();
    let matte = b.add_material(Material::Matte {
        kd: Vec3::new(0.5, 0.4, 0.3),
    });
    let plastic = b.add_material(Material::Plastic {
        kd: Vec3::new(0.1, 0.8, 0.2),
        ks: Vec3::splat(0.5),
        alpha: 0.1,
    });
    let n = 12;
    let (mut p, mut normals, mut tris) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f32 / n as f32 - 0.5, j as f32 / n as f32 - 0.5);
            p.push(Vec3::new(x, y, 0.1 * (9.0 * x).sin() * (7.0 * y).cos()));
            let sign = if (i + j) % 7 == 0 { -1.0 } else { 1.0 };
            normals.push(sign * Vec3::new(-0.4 * x, 0.3 * y, 1.0));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            tris.push([a, a + 1, a + n + 2]);
            tris.push([a, a + n + 2, a + n + 1]);
        }
    }
    let shading = VertexShading {
        normals: Some(&normals),
        uvs: None,
    };
    b.add_mesh(&p, &tris, shading, Mat4::IDENTITY, plastic, None)
        .unwrap();
    let floor =
        [[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]].map(|[x, y]| Vec3::new(x, y, -0.3));
    let none = VertexShading {
        normals: None,
        uvs: None,
    };
    b.add_mesh(
        &floor,
        &[[0, 1, 2], [0, 2, 3]],
        none,
        Mat4::IDENTITY,
        matte,
        None,
    )
    .unwrap();
    b.add_sphere(Vec3::new(0.9, 0.9, 0.2), 0.25, Mat3::IDENTITY, matte, None);
    for &(to_light, radiance) in lights {
        b.add_light(Light::Distant {
            to_light: to_light.normalize(),
            radiance,
        });
    }
    if let Some(position) = point {
        b.add_light(Light::Point {
            position,
            intensity: Vec3::splat(2.0),
        });
    }
    b.build()
}

fn whitted() -> Box<dyn Integrator> {
    let v = serde_json::json!({});
    let p = Params::new(&v, "integrator").unwrap();
    let (_, create) = INTEGRATORS.get("whitted", "test").unwrap();
    create(&p, &IntegratorContext::default()).unwrap()
}

/// A packet of rays from near `eye` toward points around `at`, spread by `spread`.
fn packet(rng: &mut Pcg64, eye: Vec3, at: Vec3, spread: f32, count: usize) -> Vec<Ray> {
    (0..count)
        .map(|_| {
            let jitter = |r: &mut Pcg64| Vec3::new(r.random(), r.random(), r.random()) - 0.5;
            let target = at + spread * jitter(rng);
            Ray::new(eye + 0.01 * jitter(rng), target - eye)
        })
        .collect()
}

/// Every lane of `rays` through `li_packet` and alone; returns whether the packet went
/// through the lanes.
fn check(
    world: &World,
    whitted: &dyn Integrator,
    sampler: &Halton,
    rays: &[Ray],
    pixel: UVec2,
) -> bool {
    let start = |i| PixelSample::start(sampler, pixel, i as u32).1;
    let mut samples: Vec<PixelSample> = (0..rays.len()).map(start).collect();
    let mut out = [Vec3::NAN; PACKET_LANES];
    whitted.li_packet(rays, &[], world, &mut samples, &mut out[..rays.len()]);
    for (k, ray) in rays.iter().enumerate() {
        let alone = whitted.li(ray, world, &mut start(k));
        let bits = |v: Vec3| v.to_array().map(f32::to_bits);
        assert_eq!(
            bits(out[k]),
            bits(alone),
            "lane {k} of {}: {ray:?}",
            rays.len()
        );
    }
    let mut hits = [None; PACKET_LANES];
    world.trace_packet(rays, &mut hits[..rays.len()]);
    world
        .plain_hit_lanes(rays, &hits[..rays.len()], |_| ())
        .is_some()
}

#[test]
fn lanes_shade_as_one_sample_at_a_time_bit_for_bit() {
    let lights = [
        (Vec3::new(0.3, 1.0, 1.0), Vec3::splat(3.0)),
        (Vec3::new(-1.0, 0.2, 0.4), Vec3::new(0.5, 1.0, 2.0)),
        (Vec3::new(0.0, -1.0, 0.3), Vec3::ZERO),
    ];
    let world = world(&lights);
    let whitted = whitted();
    let sampler = Halton::new(8, UVec2::new(64, 64), false);
    let mut rng = Pcg64::seed_from_u64(17);
    let (mut in_lanes, mut other) = (0, 0);
    for round in 0..3000 {
        let eye = Vec3::new(
            rng.random_range(-1.5..1.5),
            rng.random_range(-1.5..1.5),
            2.0,
        );
        let at = Vec3::new(
            rng.random_range(-1.2..1.2),
            rng.random_range(-1.2..1.2),
            0.0,
        );
        // Camera-like (one pixel's spread), wider, and incoherent packets, of every length.
        let spread = [0.002, 0.05, 3.0][round % 3];
        let count = 1 + round % PACKET_LANES;
        let rays = packet(&mut rng, eye, at, spread, count);
        let pixel = UVec2::new(round as u32 % 64, round as u32 / 64 % 64);
        match check(&world, whitted.as_ref(), &sampler, &rays, pixel) {
            true => in_lanes += 1,
            false => other += 1,
        }
    }
    // Both paths ran, most packets through the lanes.
    assert!(
        in_lanes > 2000 && other > 50,
        "lanes {in_lanes}, other {other}"
    );
}

/// A world with a point light (whose sample the lanes do not make) shades its plain
/// triangles one sample at a time, to the same values.
#[test]
fn a_point_light_world_shades_as_one_sample_at_a_time() {
    let world = world_with(&[], Some(Vec3::new(0.2, -0.3, 1.5)));
    let whitted = whitted();
    let sampler = Halton::new(8, UVec2::new(16, 16), false);
    let mut rng = Pcg64::seed_from_u64(3);
    for round in 0..200 {
        let eye = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            2.0,
        );
        let rays = packet(&mut rng, eye, Vec3::ZERO, 0.5, PACKET_LANES);
        let pixel = UVec2::new(round % 16, round / 16 % 16);
        check(&world, whitted.as_ref(), &sampler, &rays, pixel);
    }
}
