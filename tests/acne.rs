//! Shadow acne: a lit, unoccluded floor has no black pixel, whatever its transform and scale.
//! Rays leave surfaces from points offset by their floating-point error bounds, and the
//! triangle test refuses hits within its own bound on t (pbrt-v3's scheme), so no epsilon
//! depends on the scene's size.

use glam::{DVec3, UVec2, Vec3};
use parallax::core::geometry::Ray;
use parallax::render::sampler::PixelSample;
use parallax::scene::{from_str, LoadOptions, Scene};
use std::path::Path;

const KD: f32 = 0.5;
const TO_LIGHT: [f32; 3] = [0.3, 1.0, 1.0];

/// A 3000×3000 quad turned to face +y, then `extra` transform operations, at scale `s`.
fn floor_scene(s: f64, extra: &str) -> Scene {
    let json = format!(
        r#"{{ "camera": {{"type": "perspective", "from": [0, {cy}, {cz}], "to": [0, 0, 0]}},
        "shapes": [{{"type": "quad", "size": [{size}, {size}], "material": {{"type": "matte", "kd": {KD}}},
                    "transform": [{{"rotate": {{"axis": [1, 0, 0], "angle": -90}}}}{extra}]}}],
        "lights": [{{"type": "distant", "direction": [{lx}, {ly}, {lz}], "radiance": 1}}] }}"#,
        cy = 110.0 * s,
        cz = 400.0 * s,
        size = 3000.0 * s,
        lx = TO_LIGHT[0],
        ly = TO_LIGHT[1],
        lz = TO_LIGHT[2],
    );
    from_str(&json, Path::new("."), LoadOptions::default()).unwrap()
}

/// Traces a 200×150 grid of rays from `eye` toward floor points `centre` ± 1000·s (inside the
/// floor however it is turned about the vertical) and
/// returns how many came back black, and the largest relative error against Lambert's law.
fn black_floor_points(scene: &Scene, eye: DVec3, centre: DVec3, s: f64) -> (usize, f32) {
    let expected = KD / std::f32::consts::PI * Vec3::from(TO_LIGHT).normalize().y;
    let (mut black, mut worst) = (0, 0f32);
    for j in 0..150 {
        for i in 0..200 {
            let x = (i as f64 / 199.0 - 0.5) * 2000.0 * s;
            let z = (j as f64 / 149.0 - 0.5) * 2000.0 * s;
            let target = centre + DVec3::new(x, 0.0, z);
            let ray = Ray::new(eye.as_vec3(), (target - eye).as_vec3());
            let pixel = UVec2::new(i, j);
            let (_, mut samples) = PixelSample::start(scene.sampler.as_ref(), pixel, 0);
            let l = scene.integrator.li(&ray, &scene.world, &mut samples);
            if l.max_element() <= 0.0 {
                black += 1;
            }
            worst = worst.max((l.x - expected).abs() / expected);
        }
    }
    (black, worst)
}

fn check(s: f64, extra: &str, centre: DVec3) {
    let scene = floor_scene(s, extra);
    let eye = DVec3::new(0.0, 110.0 * s, 400.0 * s);
    let (black, worst) = black_floor_points(&scene, eye, centre, s);
    assert_eq!(
        black, 0,
        "scale {s:e}, transform +[{extra}]: black floor points"
    );
    assert!(
        worst < 1e-3,
        "scale {s:e}, +[{extra}]: relative error {worst}"
    );
}

const SCALES: [f64; 5] = [1e-3, 1e-1, 1.0, 1e2, 1e4];

#[test]
fn rotated_floor_has_no_acne_at_any_scale() {
    for s in SCALES {
        check(s, "", DVec3::ZERO);
    }
}

#[test]
fn rotated_and_turned_floor_has_no_acne() {
    // A second rotation about the vertical keeps the floor level; its sines round too.
    for s in SCALES {
        check(
            s,
            r#", {"rotate": {"axis": [0, 1, 0], "angle": 37}}"#,
            DVec3::ZERO,
        );
    }
}

#[test]
fn scaled_floor_has_no_acne() {
    // The size scaled by the transform instead of the quad's `size`.
    for s in SCALES {
        let json = format!(
            r#"{{ "camera": {{"type": "perspective", "from": [0, 1, 2], "to": [0, 0, 0]}},
            "shapes": [{{"type": "quad", "size": [3000, 3000], "material": {{"type": "matte", "kd": {KD}}},
                        "transform": [{{"rotate": {{"axis": [1, 0, 0], "angle": -90}}}},
                                      {{"scale": [{s}, {s}, {s}]}}]}}],
            "lights": [{{"type": "distant", "direction": [0.3, 1, 1], "radiance": 1}}] }}"#
        );
        let scene = from_str(&json, Path::new("."), LoadOptions::default()).unwrap();
        let eye = DVec3::new(0.0, 110.0 * s, 400.0 * s);
        let (black, worst) = black_floor_points(&scene, eye, DVec3::ZERO, s);
        assert_eq!(black, 0, "scale {s:e}: black floor points");
        assert!(worst < 1e-3, "scale {s:e}: relative error {worst}");
    }
}

#[test]
fn translated_floor_has_no_acne() {
    for s in SCALES {
        let t = DVec3::new(17.3, -98.0, 2.9) * s;
        let extra = format!(r#", {{"translate": [{}, {}, {}]}}"#, t.x, t.y, t.z);
        check(s, &extra, t);
    }
}
