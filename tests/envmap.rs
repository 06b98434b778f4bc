//! Environment maps against pbrt-v3's own render (tests/data/pbrt-envmap: an `infinite` light
//! with `mapname` under a rotation, lighting a matte floor and spheres and seen in a mirror).

mod common;

use common::{refused, repo};
use glam::Vec3;
use indicatif::ProgressBar;
use parallax::render::film::Film;
use parallax::scene::{self, LoadOptions};

fn mean(f: &Film, x0: u32, y0: u32, w: u32, h: u32) -> Vec3 {
    let mut s = Vec3::ZERO;
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            s += f.get(x, y);
        }
    }
    s / (w * h) as f32
}

/// The two renderers sample the map with different densities, so their noise is independent:
/// 64 spp each, relative RMSE 0.04 between them, the means within 0.03%.
#[test]
fn an_environment_map_lights_and_reflects_as_in_pbrt_v3() {
    let path = repo("tests/data/pbrt-envmap/scene.pbrt");
    let scene = scene::load(&path, LoadOptions::default()).expect("load");
    let ours = scene.job().render(&ProgressBar::hidden());
    let theirs = Film::read_exr(&repo("tests/data/pbrt-envmap/pbrt-v3.exr")).unwrap();
    let res = ours.resolution;
    assert_eq!(res, theirs.resolution);
    let (a, b) = (
        mean(&ours, 0, 0, res.x, res.y),
        mean(&theirs, 0, 0, res.x, res.y),
    );
    for c in 0..3 {
        assert!(
            (a[c] / b[c] - 1.0).abs() < 0.005,
            "channel {c}: {a} against {b}"
        );
    }
    // Blocks: the sky, the horizon, the spheres (one reflecting the map), the floor.
    let (bw, bh) = (res.x / 4, res.y / 4);
    for by in 0..4 {
        for bx in 0..4 {
            let r = mean(&ours, bx * bw, by * bh, bw, bh).element_sum()
                / mean(&theirs, bx * bw, by * bh, bw, bh).element_sum();
            assert!((r - 1.0).abs() < 0.015, "block ({bx}, {by}): {r}");
        }
    }
    let sq: f32 = (ours.pixels.iter().zip(&theirs.pixels))
        .map(|(p, q)| (*p - *q).length_squared())
        .sum();
    let rel_rmse = (sq / (3 * ours.pixels.len()) as f32).sqrt() / (b.element_sum() / 3.0);
    assert!(rel_rmse < 0.1, "relative RMSE {rel_rmse}");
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
        let path = dir.path().join(format!("e{i}.json"));
        let text = format!(
            r#"{{"camera": {{"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]}}, "lights": [{light}]}}"#
        );
        std::fs::write(&path, text).unwrap();
        let out = dir.path().join("o.exr");
        let err = refused(&[
            "render",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(
            err.contains(&format!("e{i}.json")) && err.contains(expect),
            "case {i}: {err}"
        );
        assert!(!out.exists());
    }
}
