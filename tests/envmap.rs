//! Environment maps against pbrt-v3's own render (tests/data/pbrt-envmap: an `infinite` light
//! with `mapname` under a rotation, lighting a matte floor and spheres and seen in a mirror).

mod common;

use common::{agreement_with_pbrt_v3, assert_scene_refused, repo};

/// The two renderers sample the map with different densities, so their noise is independent:
/// 64 spp each, relative RMSE 0.04 between them, the means within 0.03%.
#[test]
fn an_environment_map_lights_and_reflects_as_in_pbrt_v3() {
    let a = agreement_with_pbrt_v3("pbrt-envmap");
    a.check(0.005, 0.015, 0.1);
}

#[test]
fn a_bad_environment_map_is_refused_naming_the_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            r#"{"type": "environment", "file": "none.exr"}"#,
            "lights[0].file: ",
        ),
        (
            r#"{"type": "environment", "file": "sky.exr", "transform": [{"scale": 2}]}"#,
            "lights[0].transform: must be a rotation",
        ),
        (
            r#"{"type": "environment", "transform": [{"scale": 2}]}"#,
            "lights[0].transform: only an environment map",
        ),
    ];
    std::fs::copy(
        repo("tests/data/pbrt-envmap/sky.exr"),
        dir.path().join("sky.exr"),
    )
    .unwrap();
    for (i, (light, expect)) in cases.iter().enumerate() {
        let text = format!(
            r#"{{"camera": {{"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]}}, "lights": [{light}]}}"#
        );
        assert_scene_refused(dir.path(), &format!("e{i}.json"), &text, expect);
    }
}
