//! The path integrator against closed forms (a white furnace), against Whitted where only
//! direct light exists, across thread counts, and read from a pbrt-v3 scene.

mod common;

use common::{parallax, repo, succeeds};
use glam::{UVec2, Vec3};
use parallax::core::geometry::Ray;
use parallax::render::sampler::PixelSample;
use parallax::scene::{from_str, LoadOptions, Scene};
use std::path::Path;

fn scene(json: &str) -> Scene {
    from_str(json, Path::new("."), LoadOptions::default()).unwrap()
}

/// The mean radiance along `ray(pixel)` over a 16×16 grid of pixels and `spp` samples each.
fn mean(s: &Scene, spp: u32, ray: impl Fn(UVec2) -> Ray) -> Vec3 {
    let mut sum = glam::DVec3::ZERO;
    for y in 0..16 {
        for x in 0..16 {
            let pixel = UVec2::new(x, y);
            for i in 0..spp {
                let (_, mut samples) = PixelSample::start(s.sampler.as_ref(), pixel, i);
                sum += s
                    .integrator
                    .li(&ray(pixel), &s.world, &mut samples)
                    .as_dvec3();
            }
        }
    }
    (sum / (256 * spp) as f64).as_vec3()
}

/// A direction per pixel, spread over the sphere.
fn direction(p: UVec2) -> Vec3 {
    let (u, v) = ((p.x as f32 + 0.37) / 16.0, (p.y as f32 + 0.61) / 16.0);
    let z = 1.0 - 2.0 * v;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * u;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A closed sphere of albedo `a` that emits `e` inward, around the camera.
fn furnace(a: f32, e: f32, integrator: &str) -> Scene {
    scene(&format!(
        r#"{{ "camera": {{"type": "perspective", "from": [0, 0, 0], "to": [0, 0, -1]}},
        "sampler": {{"type": "halton", "spp": 64}},
        "integrator": {integrator},
        "shapes": [{{"type": "sphere", "radius": 2, "material": {{"type": "matte", "kd": {a}}},
                     "emission": {{"radiance": {e}, "two_sided": true}}}}] }}"#
    ))
}

#[test]
fn a_white_furnace_gives_the_truncated_geometric_series() {
    let (a, e) = (0.6f32, 1.5f32);
    for depth in [0u32, 1, 2, 5] {
        // No roulette: the estimate's mean is E (1 + a + … + a^depth). Each estimate is that
        // value itself: on a sphere, sampling its area from a point of it gives the density
        // cos θ / π, the Lambertian BSDF's, so the two weighted halves of the direct light are
        // a·E/2 each. The check is on the formulas (densities, MIS weights), not on noise.
        let integrator = format!(r#"{{"type": "path", "max_depth": {depth}, "rr_threshold": 0}}"#);
        let s = furnace(a, e, &integrator);
        let got = mean(&s, 64, |p| {
            Ray::new(Vec3::new(0.1, -0.2, 0.3), direction(p))
        });
        let want = e * (1.0 - a.powi(depth as i32 + 1)) / (1.0 - a);
        let err = (got - Vec3::splat(want)).abs().max_element() / want;
        assert!(err < 1e-5, "max_depth {depth}: {got} against {want}");
    }
    // With roulette (pbrt's default threshold) and a deep limit: E / (1 − a) within noise.
    let s = furnace(a, e, r#"{"type": "path", "max_depth": 60}"#);
    let got = mean(&s, 64, |p| Ray::new(Vec3::ZERO, direction(p)));
    let want = e / (1.0 - a) * (1.0 - a.powi(61));
    let err = (got - Vec3::splat(want)).abs().max_element() / want;
    assert!(err < 0.02, "roulette: {got} against {want}");
}

#[test]
fn a_glass_ball_in_the_furnace_changes_nothing() {
    // Delta bounces: reflection or refraction by their Fresnel odds, each with weight 1 (the
    // 1/η² on the way in undone by η² on the way out), and the wall's emission counted after
    // them. With no roulette and a deep limit: E / (1 − a), within noise (the ball blocks
    // some light samples): 1.1e-4 off with these 65,536 paths, 3.7e-5 with four times as many.
    let (a, e) = (0.6f32, 1.5f32);
    let s = scene(&format!(
        r#"{{ "camera": {{"type": "perspective", "from": [0, 0, 1.5], "to": [0, 0, 0]}},
        "sampler": {{"type": "halton", "spp": 256}},
        "integrator": {{"type": "path", "max_depth": 200, "rr_threshold": 0}},
        "shapes": [{{"type": "sphere", "radius": 2, "material": {{"type": "matte", "kd": {a}}},
                     "emission": {{"radiance": {e}, "two_sided": true}}}},
                   {{"type": "sphere", "radius": 0.5, "material": {{"type": "glass", "eta": 1.5}}}}] }}"#
    ));
    let got = mean(&s, 256, |p| {
        let target = Vec3::new(p.x as f32 / 40.0 - 0.2, p.y as f32 / 40.0 - 0.2, 0.0);
        Ray::new(Vec3::new(0.0, 0.0, 1.5), target - Vec3::new(0.0, 0.0, 1.5))
    });
    let want = e / (1.0 - a);
    let err = (got - Vec3::splat(want)).abs().max_element() / want;
    assert!(err < 1e-3, "{got} against {want}");
}

/// A matte floor lit by `light` (an area light's quad, black itself, or a point light):
/// nothing but the floor reflects, so only direct light reaches the camera.
fn direct_only(integrator: &str, light: &str) -> Scene {
    scene(&format!(
        r#"{{ "camera": {{"type": "perspective", "from": [0, 3, 6], "to": [0, 0, 0]}},
        "sampler": {{"type": "halton", "spp": 64}},
        "integrator": {integrator},
        "shapes": [{{"type": "quad", "size": [20, 20], "material": {{"type": "matte", "kd": [0.7, 0.5, 0.3]}},
                     "transform": [{{"rotate": {{"axis": [1, 0, 0], "angle": -90}}}}]}}{light}] }}"#
    ))
}

#[test]
fn path_equals_whitted_where_only_direct_light_exists() {
    let area = r#", {"type": "quad", "size": [2, 2], "material": {"type": "matte", "kd": 0},
        "emission": {"radiance": [4, 5, 6]},
        "transform": [{"rotate": {"axis": [1, 0, 0], "angle": 90}}, {"translate": [0.5, 2, 0]}]}"#;
    let point =
        r#"], "lights": [{"type": "point", "position": [1, 2, 0.5], "intensity": [3, 2, 1]}"#;
    let floor = |p: UVec2| {
        let target = Vec3::new(p.x as f32 * 0.25 - 2.0, 0.0, p.y as f32 * 0.25 - 2.0);
        let origin = Vec3::new(0.0, 3.0, 6.0);
        Ray::new(origin, target - origin)
    };
    for (light, tolerance) in [(area, 0.02), (point, 1e-5)] {
        let path = direct_only(r#"{"type": "path"}"#, light);
        let whitted = direct_only(r#"{"type": "whitted"}"#, light);
        let (a, b) = (mean(&path, 16, floor), mean(&whitted, 16, floor));
        assert!(b.min_element() > 0.0, "the floor is lit: {b}");
        let err = (a - b).abs().max_element() / b.max_element();
        assert!(err < tolerance, "{light}: path {a}, whitted {b}");
    }
}

#[test]
fn path_renders_are_independent_of_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let json = std::fs::read_to_string(repo("scenes/showcase.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["integrator"] = serde_json::json!({"type": "path", "max_depth": 6});
    // The scene's assets, found from the temporary folder.
    for shape in v["shapes"].as_array_mut().unwrap() {
        if let Some(file) = shape.get("file").and_then(|f| f.as_str()) {
            shape["file"] = repo("scenes").join(file).to_str().unwrap().into();
        }
    }
    let scene = dir.path().join("path.json");
    std::fs::write(&scene, v.to_string()).unwrap();
    let render = |threads: &str| {
        let out = dir.path().join(format!("t{threads}.exr"));
        succeeds(&[
            "render",
            scene.to_str().unwrap(),
            "--resolution",
            "64x48",
            "--spp",
            "4",
            "--threads",
            threads,
            "--quiet",
            "-o",
            out.to_str().unwrap(),
        ]);
        std::fs::read(out).unwrap()
    };
    let (one, two) = (render("1"), render("2"));
    assert!(
        one == two,
        "the path tracer's output depends on the thread count"
    );
}

#[test]
fn a_pbrt_scene_with_the_path_integrator_renders_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let pbrt = dir.path().join("path.pbrt");
    std::fs::write(
        &pbrt,
        r#"LookAt 0 3 6  0 0 0  0 1 0
Camera "perspective" "float fov" [40]
Film "image" "integer xresolution" [32] "integer yresolution" [24]
Sampler "halton" "integer pixelsamples" [4]
Integrator "path" "integer maxdepth" [3] "float rrthreshold" [0.5]
WorldBegin
LightSource "point" "point from" [0 3 0] "rgb I" [5 5 5]
Material "matte" "rgb Kd" [0.5 0.5 0.5]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3]
    "point P" [-5 0 -5  5 0 -5  5 0 5  -5 0 5]
WorldEnd
"#,
    )
    .unwrap();
    let json = dir.path().join("path.json");
    succeeds(&[
        "import",
        pbrt.to_str().unwrap(),
        "-o",
        json.to_str().unwrap(),
    ]);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let want = serde_json::json!({"type": "path", "max_depth": 3, "rr_threshold": 0.5});
    assert_eq!(v["integrator"], want);
    let out = dir.path().join("path.exr");
    succeeds(&[
        "render",
        pbrt.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    // Another integrator name is refused, naming it.
    std::fs::write(&pbrt, "Integrator \"bdpt\"\nWorldBegin\nWorldEnd\n").unwrap();
    let o = parallax(&[
        "render",
        pbrt.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("bdpt") && err.contains("\"path\""), "{err}");
}
