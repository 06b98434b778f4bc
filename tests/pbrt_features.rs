//! The pbrt-v3 feature set: one small scene per feature of pbrt-v3's format
//! (tests/data/pbrt-features, written by its make.py). Each scene either renders with the
//! brightness of pbrt-v3's own render of it, or is refused with a clear error that names the
//! file, the line and the feature.
mod common;

use common::{agreement, refused, repo};
use serde_json::Value;

/// A scene's mean, per channel, within this of pbrt-v3's.
const MEAN_TOL: f32 = 0.005;
/// Each of its 4 × 4 blocks within this.
const BLOCK_TOL: f32 = 0.05;

fn manifest() -> Vec<Value> {
    let text = std::fs::read_to_string(repo("tests/data/pbrt-features/features.json")).unwrap();
    serde_json::from_str::<Value>(&text)
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

fn scene(name: &str) -> std::path::PathBuf {
    repo("tests/data/pbrt-features/scenes").join(format!("{name}.pbrt"))
}

/// How a rendered scene agrees with pbrt-v3's render: one line, and whether it is within the
/// tolerances.
fn compared(name: &str) -> (String, bool) {
    let reference = repo("tests/data/pbrt-features/pbrt-v3").join(format!("{name}.exr"));
    let a = match agreement(&scene(name), &reference) {
        Ok(a) => a,
        Err(e) => return (format!("{name}: {e}"), false),
    };
    let means_ok = (0..3).all(|c| (a.channels[c] - 1.0).abs() < MEAN_TOL);
    let worst = a.blocks.iter().map(|r| (r - 1.0).abs()).fold(0.0, f32::max);
    let line = format!(
        "{name}: mean ratio {:.4} {:.4} {:.4}, worst block off by {worst:.4}, rel. RMSE {:.3}",
        a.channels.x, a.channels.y, a.channels.z, a.rel_rmse
    );
    (line, means_ok && worst < BLOCK_TOL)
}

#[test]
fn every_feature_scene_renders_as_pbrt_v3_or_is_refused_clearly() {
    let all = manifest();
    let (refusals, renders): (Vec<_>, Vec<_>) =
        all.iter().partition(|e| e.get("refused").is_some());
    // Most of what real scenes use renders; the set is not tilted toward what does.
    assert!(all.len() >= 80, "{} scenes", all.len());
    assert!(renders.len() >= 70, "{} render", renders.len());
    let lines: Vec<(String, bool)> = renders
        .iter()
        .map(|e| compared(e["name"].as_str().unwrap()))
        .collect();
    // The whole table, for `cargo test --release --test pbrt_features -- --nocapture`.
    lines.iter().for_each(|(line, _)| println!("{line}"));
    let off: Vec<&str> = lines
        .iter()
        .filter(|(_, ok)| !ok)
        .map(|(line, _)| line.as_str())
        .collect();
    assert!(off.is_empty(), "unlike pbrt-v3:\n{}", off.join("\n"));
    let dir = tempfile::tempdir().unwrap();
    for e in refusals {
        let name = e["name"].as_str().unwrap();
        let out = dir.path().join(format!("{name}.exr"));
        let path = scene(name);
        let err = refused(&[
            "render",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        let words = e["refused"].as_str().unwrap();
        // file:line, then the feature.
        let at = format!("{}.pbrt:", name);
        assert!(err.contains(&at) && err.contains(words), "{name}: {err}");
        assert!(!out.exists(), "{name}: an image was written");
    }
}

#[test]
fn the_manifest_lists_every_scene_and_every_render_has_its_reference() {
    let names: std::collections::BTreeSet<String> = manifest()
        .iter()
        .map(|e| e["name"].as_str().unwrap().to_owned())
        .collect();
    let on_disk: std::collections::BTreeSet<String> =
        std::fs::read_dir(repo("tests/data/pbrt-features/scenes"))
            .unwrap()
            .filter_map(|e| {
                let p = e.unwrap().path();
                let stem = p.file_stem()?.to_str()?.to_owned();
                (p.extension()? == "pbrt").then_some(stem)
            })
            .collect();
    assert_eq!(names, on_disk);
    for e in manifest().iter().filter(|e| e.get("refused").is_none()) {
        let name = e["name"].as_str().unwrap();
        let reference = repo("tests/data/pbrt-features/pbrt-v3").join(format!("{name}.exr"));
        assert!(reference.exists(), "{name}: no pbrt-v3 reference");
    }
}
