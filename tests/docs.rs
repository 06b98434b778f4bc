//! Every JSON example in docs/scene-format.md loads: the docs match the code.

use parallax::integrators::INTEGRATORS;
use parallax::render::camera::CAMERAS;
use parallax::samplers::SAMPLERS;
use parallax::scene::shapes::SHAPES;
use parallax::scene::{from_str, LoadOptions};
use serde_json::Value;
use std::path::Path;

const CAMERA: &str = r#""camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]}"#;

fn json_blocks(md: &str) -> Vec<String> {
    md.split("```json")
        .skip(1)
        .map(|b| b.split("```").next().unwrap().trim().to_string())
        .collect()
}

/// Wraps one documentation example into a whole scene.
fn as_scene(block: &str) -> String {
    if block.starts_with('"') {
        let key = block.trim_start_matches('"').split('"').next().unwrap();
        return match key {
            "transform" => format!(
                r#"{{ {CAMERA}, "shapes": [{{"type": "mesh", "positions": [0,0,0, 1,0,0, 0,1,0], {block}}}] }}"#
            ),
            _ => format!("{{ {CAMERA}, {block} }}"),
        };
    }
    let v: Value = serde_json::from_str(block).unwrap_or_else(|e| panic!("{e}: {block}"));
    if v.get("camera").is_some() {
        return block.to_string();
    }
    let ty = v["type"].as_str().expect("a plugin example has a type");
    let slot = if CAMERAS.contains(ty) {
        return format!("{{ {} }}", format_args!(r#""camera": {block}"#));
    } else if SAMPLERS.contains(ty) {
        format!(r#""sampler": {block}"#)
    } else if INTEGRATORS.contains(ty) {
        format!(r#""integrator": {block}"#)
    } else if SHAPES.contains(ty) {
        format!(
            r#""shapes": [{block}], "materials": {{"floor": {{"type": "matte"}}, "glass": {{"type": "glass"}}}}"#
        )
    } else {
        panic!("example of unknown kind: {block}");
    };
    format!("{{ {CAMERA}, {slot} }}")
}

#[test]
fn scene_format_examples_load() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let md = std::fs::read_to_string(root.join("docs/scene-format.md")).unwrap();
    let blocks = json_blocks(&md);
    assert!(blocks.len() >= 15, "found {} examples", blocks.len());
    for block in blocks {
        let scene = as_scene(&block);
        // Assets in the examples are the shipped ones, relative to scenes/.
        if let Err(e) = from_str(&scene, &root.join("scenes"), LoadOptions::default()) {
            panic!("docs example fails: {e}\n{block}");
        }
    }
}

#[test]
fn shipped_scenes_load() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json") {
            let s = parallax::scene::load(&path, LoadOptions::default())
                .unwrap_or_else(|e| panic!("{e}"));
            assert!(s.world.primitive_count() > 0, "{}", path.display());
            n += 1;
        }
    }
    assert!(n >= 1);
}
