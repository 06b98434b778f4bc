//! Packet traversal against one ray at a time: the same nearest hit (distance, point and
//! shading normal, bit for bit) and the same occlusion for every ray, on the paper's killeroo
//! scene (~100k triangles), for coherent camera-like packets, incoherent rays of mixed
//! octants, rays with a finite t_max, axis-aligned rays and shadow rays leaving surfaces.

mod common;

use common::repo;
use glam::Vec3;
use parallax::core::geometry::Ray;
use parallax::core::lanes::V8;
use parallax::scene::world::{Intersection, World, PACKET_LANES};
use parallax::scene::{load, LoadOptions};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn world() -> World {
    load(
        &repo("scenes/killeroo/killeroo-rgb.pbrt"),
        LoadOptions::default(),
    )
    .expect("load killeroo")
    .world
}

fn same_hit(a: &Option<Intersection>, b: &Option<Intersection>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            a.t.to_bits() == b.t.to_bits()
                && a.point.p.to_array().map(f32::to_bits) == b.point.p.to_array().map(f32::to_bits)
                && a.ns.to_array().map(f32::to_bits) == b.ns.to_array().map(f32::to_bits)
                && std::ptr::eq(a.surface, b.surface)
                && a.uv.to_array().map(f32::to_bits) == b.uv.to_array().map(f32::to_bits)
        }
        _ => false,
    }
}

/// Checks every ray of `rays` (at most one packet) both ways; returns how many hit.
fn check(world: &World, rays: &[Ray], what: &str) -> usize {
    let mut hits = [None; PACKET_LANES];
    world.intersect_packet(
        rays,
        &[None; PACKET_LANES][..rays.len()],
        &mut hits[..rays.len()],
    );
    let mut blocked = [false; PACKET_LANES];
    world.occluded_packet(rays, &mut blocked[..rays.len()]);
    for (k, r) in rays.iter().enumerate() {
        let single = world.intersect(r);
        assert!(
            same_hit(&single, &hits[k]),
            "{what}: lane {k} of {}: {r:?}: packet {:?}, single {:?}",
            rays.len(),
            hits[k].map(|h| h.t),
            single.map(|h| h.t)
        );
        assert_eq!(world.occluded(r), blocked[k], "{what}: lane {k}: {r:?}");
    }
    hits[..rays.len()].iter().filter(|h| h.is_some()).count()
}

/// A coin toss decided by a float's last bit (for use where the generator is borrowed).
fn rng_half(x: f32) -> bool {
    x.to_bits() & 1 == 1
}

fn unit(rng: &mut Pcg64) -> Vec3 {
    loop {
        let v = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

/// Where camera-like rays aim: a point among the scene's floor, wall and killeroos.
fn scene_target(rng: &mut Pcg64) -> Vec3 {
    Vec3::new(
        rng.random_range(-300.0..200.0),
        rng.random_range(-300.0..300.0),
        rng.random_range(-100.0..150.0),
    )
}

#[test]
fn packets_find_the_same_hits_as_single_rays() {
    if !parallax::scene::packet::available() {
        eprintln!("no AVX2 here: packets fall back to single rays; the comparison is trivial");
    }
    let world = world();
    let mut rng = Pcg64::seed_from_u64(17);
    let (mut rays_checked, mut hits) = (0, 0);
    // Camera-like packets: one origin near the camera, directions jittered by a pixel or so.
    for _ in 0..3000 {
        let origin = Vec3::new(400.0, 0.0, 0.0) + unit(&mut rng) * rng.random_range(0.0..50.0);
        let target = scene_target(&mut rng);
        let n = rng.random_range(1..=PACKET_LANES);
        let spread = [1e-4, 1e-3, 1e-2][rng.random_range(0..3)];
        let rays: Vec<Ray> = (0..n)
            .map(|_| {
                Ray::new(
                    origin,
                    (target - origin).normalize() + unit(&mut rng) * spread,
                )
            })
            .collect();
        hits += check(&world, &rays, "camera-like");
        rays_checked += n;
    }
    // Incoherent rays: random origins and directions, mixed octants, some of finite length.
    for _ in 0..1500 {
        let rays: Vec<Ray> = (0..PACKET_LANES)
            .map(|_| {
                let origin = Vec3::new(
                    rng.random_range(-400.0..400.0),
                    rng.random_range(-400.0..400.0),
                    rng.random_range(-97.0..300.0),
                );
                let mut r = Ray::new(origin, unit(&mut rng));
                if rng.random_bool(0.3) {
                    r.t_max = rng.random_range(1.0..300.0);
                }
                r
            })
            .collect();
        hits += check(&world, &rays, "incoherent");
        rays_checked += rays.len();
    }
    // Axis-aligned rays, with +0 and -0 components (the octant and the 1/0 slabs), or
    // components of either sign below f32::EPSILON (obvhs' clamped inverse).
    for _ in 0..300 {
        let axis = [Vec3::X, Vec3::Y, Vec3::Z][rng.random_range(0..3)];
        let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let zero = [0.0, -0.0, 1e-9, -1e-9][rng.random_range(0..4)];
        let dir = axis * sign + (Vec3::ONE - axis) * zero;
        let rays: Vec<Ray> = (0..PACKET_LANES)
            .map(|_| {
                let o = Vec3::new(
                    rng.random_range(-300.0..300.0),
                    rng.random_range(-300.0..300.0),
                    rng.random_range(-90.0..200.0),
                );
                Ray {
                    origin: o,
                    dir,
                    t_max: f32::INFINITY,
                }
            })
            .collect();
        hits += check(&world, &rays, "axis-aligned");
        rays_checked += rays.len();
    }
    // Ties: straight down onto the floor quad's diagonal (x = y + 200 at z = -98), where both
    // of its triangles are hit at the same distance and the order of the tests decides.
    for _ in 0..200 {
        let rays: Vec<Ray> = (0..PACKET_LANES)
            .map(|_| {
                let y = rng.random_range(-100i32..100) as f32;
                let o = Vec3::new(y + 200.0, y, rng.random_range(-50i32..50) as f32);
                Ray::new(o, -Vec3::Z)
            })
            .collect();
        hits += check(&world, &rays, "floor diagonal");
        rays_checked += rays.len();
    }
    // Shadow rays: from the hits of camera rays toward the distant light and toward a point,
    // leaving the surface as the integrators spawn them.
    let light_dir = Vec3::new(400.0, 0.0, 200.0).normalize();
    for _ in 0..1500 {
        let origin = Vec3::new(400.0, 0.0, 0.0);
        let target = scene_target(&mut rng);
        let base = (target - origin).normalize();
        let toward_point = rng.random_bool(0.5);
        let shadow: Vec<Ray> = (0..PACKET_LANES)
            .filter_map(|_| world.intersect(&Ray::new(origin, base + unit(&mut rng) * 2e-3)))
            .map(|h| match toward_point {
                // Half the time from the hit point itself, not offset: the triangle's own
                // error bound must reject the hit near t = 0.
                _ if rng_half(h.t) => Ray::new(h.point.p, light_dir),
                false => h.point.spawn(light_dir),
                true => h
                    .point
                    .spawn_to(Vec3::new(100.0, 50.0, 250.0))
                    .expect("a point off the surface"),
            })
            .collect();
        if !shadow.is_empty() {
            check(&world, &shadow, "shadow");
            rays_checked += shadow.len();
        }
    }
    check(&world, &[], "an empty packet");
    assert!(rays_checked > 35_000, "{rays_checked}");
    // Most camera-like rays meet the floor, wall or killeroos; many others miss.
    assert!(
        hits > rays_checked / 3 && hits < rays_checked,
        "{hits} of {rays_checked}"
    );
}

/// Shadow rays traced from lanes of origins ([`World::occluded_lanes`], as the Whitted
/// integrator's lane shading traces them) are blocked exactly where single rays are, for any
/// set of live lanes.
#[test]
fn shadow_rays_from_lanes_are_blocked_as_single_rays() {
    let world = world();
    let mut rng = Pcg64::seed_from_u64(23);
    let light_dir = Vec3::new(400.0, 0.0, 200.0).normalize();
    let (mut blocked, mut open) = (0, 0);
    for round in 0..2000 {
        let origin = Vec3::new(400.0, 0.0, 0.0);
        let target = scene_target(&mut rng);
        let base = (target - origin).normalize();
        // The hits of a pixel's camera rays, left toward the light; a miss starts anywhere.
        let points: [Vec3; PACKET_LANES] = std::array::from_fn(|_| {
            match world.intersect(&Ray::new(origin, base + unit(&mut rng) * 2e-3)) {
                Some(h) => h.point.spawn(light_dir).origin,
                None => unit(&mut rng) * 300.0,
            }
        });
        let dir = if round % 5 == 0 {
            unit(&mut rng)
        } else {
            light_dir
        };
        let live: u8 = if round % 3 == 0 {
            u8::MAX
        } else {
            rng.random()
        };
        let got = world.occluded_lanes(&V8::from_lanes(&points), dir, live);
        for (k, &p) in points.iter().enumerate() {
            let ray = Ray {
                origin: p,
                dir,
                t_max: f32::INFINITY,
            };
            let want = live & (1 << k) != 0 && world.occluded(&ray);
            assert_eq!(
                got & (1 << k) != 0,
                want,
                "round {round}, lane {k}, live {live:#b}"
            );
            if live & (1 << k) != 0 {
                (blocked, open) = if want {
                    (blocked + 1, open)
                } else {
                    (blocked, open + 1)
                };
            }
        }
    }
    assert!(
        blocked > 500 && open > 500,
        "{blocked} blocked, {open} open"
    );
}

/// A pinhole's packets of rays are its rays made one at a time, bit for bit, for off-axis
/// windows and film points in and beyond the film, the eye in the window's plane included
/// (where one film point is the eye and has no ray).
#[test]
fn pinhole_rays_made_in_lanes_are_its_rays_one_at_a_time() {
    use glam::{UVec2, Vec2};
    use parallax::render::camera::Pinhole;
    let res = UVec2::new(800, 600);
    let window =
        |eye, center, right, size| Pinhole::through_window(eye, center, right, Vec3::Y, size, res);
    let cameras = [
        window(
            Vec3::new(-500.0, 0.0, 400.0),
            Vec3::ZERO,
            Vec3::X,
            Vec2::new(400.0, 300.0),
        ),
        window(
            Vec3::new(3.0, -2.0, 0.5),
            Vec3::new(0.1, 0.2, -1.0),
            Vec3::new(0.6, 0.0, 0.8),
            Vec2::new(1.3, 0.7),
        ),
        window(Vec3::ZERO, Vec3::ZERO, Vec3::X, Vec2::ONE),
    ];
    let mut films = common::scattered_films(2000, res.as_vec2());
    films.extend([Vec2::new(400.0, 300.0), Vec2::ZERO, res.as_vec2()]);
    for (c, cam) in cameras.iter().enumerate() {
        let one = common::assert_packets_are_single_rays(cam, &films, &format!("camera {c}"));
        let none = one.iter().filter(|r| r.is_none()).count();
        assert_eq!(none, (c == 2) as usize, "camera {c}: rays missing");
    }
}
