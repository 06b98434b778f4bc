//! pbrt-v3's quadrics against pbrt-v3's own render (tests/data/pbrt-quadrics: each of the six
//! shapes, partial sweeps and z ranges, a textured (u, v), a disk and a cylinder as area lights).

mod common;

use common::{agreement_with_pbrt_v3, assert_scene_refused};

/// Measured: means within 0.03%, blocks within 0.6%, relative RMSE 0.07 (the area lights'
/// samples).
#[test]
fn quadrics_match_pbrt_v3s_render() {
    let a = agreement_with_pbrt_v3("pbrt-quadrics");
    a.check(0.005, 0.015, 0.12);
}

#[test]
fn quadrics_pbrt_v3_cannot_light_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            r#"{"type": "cone", "emission": {}}"#,
            "shapes[0].emission: only whole spheres",
        ),
        (
            r#"{"type": "disk", "innerradius": 0.5, "emission": {}}"#,
            "shapes[0].emission: only whole spheres",
        ),
        (
            r#"{"type": "cylinder", "emission": {}, "transform": [{"scale": [1, 2, 1]}]}"#,
            "shapes[0].transform: an emitting quadric",
        ),
        (
            r#"{"type": "cylinder", "zmin": 1, "zmax": 1}"#,
            "shapes[0].zmax: must differ",
        ),
        (
            r#"{"type": "hyperboloid", "p1": [0, 0, 0], "p2": [0, 0, 1]}"#,
            "shapes[0].p2: ",
        ),
        (
            r#"{"type": "disk", "phimax": 0}"#,
            "shapes[0].phimax: must be in (0, 360]",
        ),
    ];
    for (i, (shape, expect)) in cases.iter().enumerate() {
        let text = format!(
            r#"{{"camera": {{"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]}}, "shapes": [{shape}]}}"#
        );
        assert_scene_refused(dir.path(), &format!("q{i}.json"), &text, expect);
    }
}
