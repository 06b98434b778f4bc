//! Whitted radiance against closed-form answers, tracing single rays through the library.

use glam::{UVec2, Vec3};
use parallax::core::geometry::Ray;
use parallax::render::sampler::PixelSample;
use parallax::scene::{from_str, LoadOptions, Scene};
use std::path::Path;

fn scene(json: &str) -> Scene {
    from_str(json, Path::new("."), LoadOptions::default()).unwrap()
}

fn trace(s: &Scene, ray: Ray) -> Vec3 {
    let (_, mut samples) = PixelSample::start(s.sampler.as_ref(), UVec2::new(3, 4), 0);
    s.integrator.li(&ray, &s.world, &mut samples)
}

fn close(a: Vec3, b: Vec3, rel: f32) -> bool {
    (a - b).abs().max_element() <= rel * b.abs().max_element().max(1e-6)
}

const CAMERA: &str = r#""camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]}"#;

#[test]
fn lambertian_plane_under_point_light() {
    let s = scene(&format!(
        r#"{{ {CAMERA},
        "shapes": [{{"type": "quad", "size": [100, 100], "material": {{"type": "matte", "kd": [0.5, 0.25, 0.8]}}}}],
        "lights": [{{"type": "point", "position": [0.3, -0.2, 2], "intensity": [10, 20, 30]}}] }}"#
    ));
    for target in [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.5, 0.7, 0.0),
        Vec3::new(-4.0, 3.0, 0.0),
    ] {
        let origin = Vec3::new(0.4, 0.1, 5.0);
        let l = trace(&s, Ray::new(origin, target - origin));
        let to_light = Vec3::new(0.3, -0.2, 2.0) - target;
        let r2 = to_light.length_squared();
        let cos = to_light.z / r2.sqrt();
        let rho = Vec3::new(0.5, 0.25, 0.8);
        let expect = rho / std::f32::consts::PI * Vec3::new(10.0, 20.0, 30.0) * cos / r2;
        assert!(close(l, expect, 1e-4), "at {target}: {l} vs {expect}");
    }
}

#[test]
fn shadowed_point_is_black_and_its_neighbour_is_lit() {
    let s = scene(&format!(
        r#"{{ {CAMERA},
        "shapes": [{{"type": "quad", "size": [100, 100]}},
                   {{"type": "sphere", "center": [0, 0, 1], "radius": 0.25}}],
        "lights": [{{"type": "point", "position": [0, 0, 2], "intensity": 5}}] }}"#
    ));
    // Straight below the sphere: the light is blocked.
    let origin = Vec3::new(3.0, 0.0, 3.0);
    let dark = trace(&s, Ray::new(origin, Vec3::ZERO - origin));
    assert_eq!(dark, Vec3::ZERO);
    // Far enough to the side, the point is lit by exactly the point-light formula.
    let p = Vec3::new(1.5, 0.0, 0.0);
    let lit = trace(&s, Ray::new(origin, p - origin));
    let d = Vec3::new(0.0, 0.0, 2.0) - p;
    let expect = 0.5 / std::f32::consts::PI * 5.0 * (d.z / d.length()) / d.length_squared();
    assert!(close(lit, Vec3::splat(expect), 1e-4), "{lit} vs {expect}");
}

#[test]
fn no_self_shadowing_acne_at_grazing_light() {
    // A light almost in the plane of a quad far from the origin: every point must be lit.
    let s = scene(
        r#"{ "camera": {"type": "perspective", "from": [1000, 1000, 50], "to": [1000, 1000, 0]},
        "shapes": [{"type": "quad", "size": [400, 400], "transform": [{"translate": [1000, 1000, 0]}]}],
        "lights": [{"type": "distant", "direction": [1, 0.3, 0.02]}] }"#,
    );
    let mut dark = 0;
    for i in 0..400 {
        let t = Vec3::new(900.0 + i as f32 * 0.5, 950.0 + (i % 37) as f32 * 2.7, 0.0);
        let origin = Vec3::new(1000.0, 1000.0, 50.0);
        if trace(&s, Ray::new(origin, t - origin)) == Vec3::ZERO {
            dark += 1;
        }
    }
    assert_eq!(dark, 0, "{dark} of 400 points shadowed themselves");
}

#[test]
fn mirror_sees_an_emitter() {
    // Mirror in z = 0 facing +z; a one-sided emitter above it facing down.
    let s = scene(&format!(
        r#"{{ {CAMERA},
        "shapes": [{{"type": "quad", "size": [10, 10], "material": {{"type": "mirror", "kr": [0.9, 0.5, 0.7]}}}},
                   {{"type": "quad", "size": [20, 20], "emission": {{"radiance": [2, 3, 4]}}, "material": {{"type": "matte", "kd": 0}},
                     "transform": [{{"rotate": {{"axis": [1, 0, 0], "angle": 180}}}}, {{"translate": [0, 0, 3]}}]}}] }}"#
    ));
    let origin = Vec3::new(0.5, 0.0, 1.0);
    let l = trace(&s, Ray::new(origin, Vec3::ZERO - origin));
    let expect = Vec3::new(0.9, 0.5, 0.7) * Vec3::new(2.0, 3.0, 4.0);
    assert!(close(l, expect, 1e-5), "{l} vs {expect}");
    // Seen directly from below, the emitter's front side shows its radiance.
    let l = trace(&s, Ray::new(Vec3::new(0.0, 0.0, 1.0), Vec3::Z));
    assert!(close(l, Vec3::new(2.0, 3.0, 4.0), 1e-6));
    // Its back side emits nothing.
    let l = trace(&s, Ray::new(Vec3::new(0.0, 0.0, 10.0), -Vec3::Z));
    assert_eq!(l, Vec3::ZERO);
}

fn glass_slab(max_depth: u32) -> Scene {
    // Two glass faces at z = ±0.5 with outward normals, an emitter behind facing the camera.
    scene(&format!(
        r#"{{ {CAMERA}, "integrator": {{"type": "whitted", "max_depth": {max_depth}}},
        "shapes": [
          {{"type": "quad", "size": [10, 10], "material": "glass", "transform": [{{"translate": [0, 0, 0.5]}}]}},
          {{"type": "quad", "size": [10, 10], "material": "glass",
            "transform": [{{"rotate": {{"axis": [1, 0, 0], "angle": 180}}}}, {{"translate": [0, 0, -0.5]}}]}},
          {{"type": "quad", "size": [50, 50], "emission": {{"radiance": 1}}, "transform": [{{"translate": [0, 0, -3]}}]}}],
        "materials": {{"glass": {{"type": "glass", "eta": 1.5}}}} }}"#
    ))
}

#[test]
fn glass_passes_light_through() {
    let f = ((1.5f32 - 1.0) / (1.5 + 1.0)).powi(2); // Fresnel at normal incidence
    let ray = Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z);
    // Depth 3: in, out, emitter.
    let l = trace(&glass_slab(3), ray);
    assert!(close(l, Vec3::splat((1.0 - f).powi(2)), 1e-5), "{l}");
    // Depth 5 adds the path reflected once at each face inside the slab.
    let l = trace(&glass_slab(5), ray);
    let expect = (1.0 - f).powi(2) * (1.0 + f * f);
    assert!(close(l, Vec3::splat(expect), 1e-5), "{l} vs {expect}");
    // Depth 2 cannot leave the slab.
    assert_eq!(trace(&glass_slab(2), ray), Vec3::ZERO);
}

#[test]
fn glass_sphere_passes_a_central_ray() {
    let s = scene(&format!(
        r#"{{ {CAMERA}, "integrator": {{"type": "whitted", "max_depth": 3}},
        "shapes": [{{"type": "sphere", "radius": 1, "material": {{"type": "glass"}}}},
                   {{"type": "quad", "size": [100, 100], "emission": {{"radiance": 1}}, "transform": [{{"translate": [0, 0, -5]}}]}}] }}"#
    ));
    let l = trace(&s, Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z));
    let f = 0.04f32;
    assert!(close(l, Vec3::splat((1.0 - f).powi(2)), 1e-4), "{l}");
}

#[test]
fn environment_lights_a_plane_and_is_seen_by_escaping_rays() {
    // Constant environment over a huge diffuse plane: irradiance π L, so L_out = ρ L in
    // expectation over the light's samples.
    let s = scene(&format!(
        r#"{{ {CAMERA}, "sampler": {{"type": "halton", "spp": 4096}},
        "shapes": [{{"type": "quad", "size": [1e5, 1e5], "material": {{"type": "matte", "kd": 0.5}}}}],
        "lights": [{{"type": "environment", "radiance": [1, 2, 3]}}] }}"#
    ));
    let ray = Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z);
    let n = 4096;
    let mut sum = Vec3::ZERO;
    for i in 0..n {
        let (_, mut samples) = PixelSample::start(s.sampler.as_ref(), UVec2::new(7, 9), i);
        sum += s.integrator.li(&ray, &s.world, &mut samples);
    }
    let mean = sum / n as f32;
    assert!(close(mean, Vec3::new(0.5, 1.0, 1.5), 0.02), "{mean}");
    let up = trace(&s, Ray::new(Vec3::Z, Vec3::Z));
    assert_eq!(up, Vec3::new(1.0, 2.0, 3.0));
}

#[test]
fn plastic_reflects_more_at_the_mirror_direction() {
    // A glossy plastic lit by a point light: the highlight lies at the mirror direction.
    let s = scene(&format!(
        r#"{{ {CAMERA},
        "shapes": [{{"type": "quad", "size": [100, 100],
                    "material": {{"type": "plastic", "kd": 0.1, "ks": 0.5, "roughness": 0.05}}}}],
        "lights": [{{"type": "point", "position": [-2, 0, 2], "intensity": 10}}] }}"#
    ));
    let eye = Vec3::new(2.0, 0.0, 2.0);
    let at = |x: f32| trace(&s, Ray::new(eye, Vec3::new(x, 0.0, 0.0) - eye)).x;
    let (mirror, off) = (at(0.0), at(1.0));
    assert!(mirror > 5.0 * off, "highlight {mirror} vs off-peak {off}");
}

#[test]
fn vertex_normal_lengths_weight_the_shading_normal() {
    // pbrt-v3: vertex normals are interpolated as given and only the result is normalized.
    // At barycentrics (1/3, 1/3, 1/3) of a triangle with normals 3·z, x and z the shading normal
    // is (3z + x + z)/|·| = (1, 0, 4)/√17, not the mean of unit normals.
    let s = scene(
        r#"{ "camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
        "integrator": {"type": "normals"},
        "shapes": [{"type": "mesh", "positions": [0,0,0, 3,0,0, 0,3,0], "indices": [0, 1, 2],
                    "normals": [0,0,3, 1,0,0, 0,0,1]}] }"#,
    );
    let origin = Vec3::new(1.0, 1.0, 5.0);
    let ns = trace(&s, Ray::new(origin, Vec3::NEG_Z)) * 2.0 - 1.0;
    let expect = Vec3::new(1.0, 0.0, 4.0).normalize();
    assert!(close(ns, expect, 1e-5), "{ns} vs {expect}");
}
