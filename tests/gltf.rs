//! glTF loading: a file written by hand here (node hierarchy, every index type, a line
//! primitive to skip), the .glb writer's round trip, and the shipped asset.

use glam::{Mat4, Vec3};
use parallax::core::geometry::Ray;
use parallax::core::mesh::TriangleMesh;
use parallax::import::gltf_loader::load;
use parallax::import::gltf_writer::write_glb;
use parallax::scene::{from_str, LoadOptions};
use std::path::Path;

fn b64(data: &[u8]) -> String {
    const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A triangle mesh with five primitives (u8, u16, u32 and no indices, plus lines) under a
/// two-level node hierarchy: parent translates by (10, 0, 0), child rotates 90° about z and
/// scales by 2.
fn write_hand_made_gltf(dir: &Path) -> std::path::PathBuf {
    let mut buf: Vec<u8> = Vec::new();
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        buf.extend(v.to_le_bytes());
    }
    buf.extend([0u8, 1, 2, 0]); // u8 indices at 36 (+1 pad)
    buf.extend([0u16, 1, 2, 0].iter().flat_map(|i| i.to_le_bytes())); // u16 at 40
    buf.extend([0u32, 1, 2].iter().flat_map(|i| i.to_le_bytes())); // u32 at 48
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": [
    {{"translation": [10, 0, 0], "children": [1]}},
    {{"rotation": [0, 0, {s}, {s}], "scale": [2, 2, 2], "mesh": 0}}
  ],
  "meshes": [{{"primitives": [
    {{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}},
    {{"attributes": {{"POSITION": 0}}, "indices": 2, "material": 0}},
    {{"attributes": {{"POSITION": 0}}, "indices": 3, "material": 0}},
    {{"attributes": {{"POSITION": 0}}, "material": 0}},
    {{"attributes": {{"POSITION": 0}}, "mode": 1}}
  ]}}],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [0.2, 0.4, 0.6, 1.0]}}}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 1, "componentType": 5121, "count": 3, "type": "SCALAR"}},
    {{"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}},
    {{"bufferView": 3, "componentType": 5125, "count": 3, "type": "SCALAR"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 36, "byteLength": 3}},
    {{"buffer": 0, "byteOffset": 40, "byteLength": 6}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 12}}
  ],
  "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}]
}}"#,
        buf.len(),
        b64(&buf)
    );
    let path = dir.join("hand.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn hierarchy_transforms_compose_and_every_index_type_reads() {
    let dir = tempfile::tempdir().unwrap();
    let meshes = load(&write_hand_made_gltf(dir.path())).unwrap();
    assert_eq!(meshes.primitives.len(), 4, "four triangle primitives");
    assert_eq!(meshes.warnings.len(), 1, "{:?}", meshes.warnings);
    assert!(
        meshes.warnings[0].contains("Lines"),
        "{:?}",
        meshes.warnings
    );
    for prim in &meshes.primitives {
        assert_eq!(prim.triangles, vec![[0, 1, 2]]);
        assert_eq!(prim.base_color, Vec3::new(0.2, 0.4, 0.6));
        // (1,0,0): scale 2 -> (2,0,0), rotate 90° about z -> (0,2,0), translate -> (10,2,0).
        let p = prim.transform.transform_point3(prim.positions[1]);
        assert!((p - Vec3::new(10.0, 2.0, 0.0)).length() < 1e-5, "{p}");
        let p = prim.transform.transform_point3(prim.positions[2]);
        assert!((p - Vec3::new(8.0, 0.0, 0.0)).length() < 1e-5, "{p}");
    }
}

#[test]
fn scene_places_gltf_under_its_own_transform_with_base_colour_material() {
    let dir = tempfile::tempdir().unwrap();
    write_hand_made_gltf(dir.path());
    let scene = from_str(
        r#"{"camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
            "shapes": [{"type": "gltf", "file": "hand.gltf", "transform": [{"translate": [0, 0, 1]}]}]}"#,
        dir.path(),
        LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(scene.world.primitive_count(), 4);
    assert_eq!(scene.warnings.len(), 1);
    let hit = scene
        .world
        .intersect(&Ray::new(Vec3::new(9.5, 0.5, 5.0), -Vec3::Z))
        .expect("the triangle spans (8..10, 0..2) at z = 1");
    assert!((hit.t - 4.0).abs() < 1e-5);
    assert_eq!(hit.surface.base.base_color(), Vec3::new(0.2, 0.4, 0.6));
    assert!(scene
        .world
        .intersect(&Ray::new(Vec3::new(0.5, 0.5, 5.0), -Vec3::Z))
        .is_none());
}

#[test]
fn glb_writer_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.glb");
    let mesh = TriangleMesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::ONE],
        normals: Some(vec![Vec3::Z; 4]),
        uvs: None,
        triangles: vec![[0, 1, 2], [1, 3, 2]],
        base_color: Vec3::new(0.9, 0.1, 0.3),
        base_color_texture: None,
        transform: Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0)),
    };
    write_glb(&path, std::slice::from_ref(&mesh)).unwrap();
    let back = load(&path).unwrap();
    assert_eq!(back.primitives.len(), 1);
    let p = &back.primitives[0];
    assert_eq!(p.positions, mesh.positions);
    assert_eq!(p.normals, mesh.normals);
    assert_eq!(p.triangles, mesh.triangles);
    assert_eq!(p.transform, mesh.transform);
    assert!((p.base_color - mesh.base_color).length() < 1e-6);
}

#[test]
fn shipped_asset_loads() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/knot.glb");
    let m = load(&path).unwrap();
    assert_eq!(m.primitives.len(), 1);
    assert_eq!(m.primitives[0].triangles.len(), 32000);
    assert!(m.primitives[0].normals.is_some());
}

/// Loads the hand-made file with `from` replaced by `to` in its JSON; the error's text.
fn load_changed(from: &str, to: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = write_hand_made_gltf(dir.path());
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains(from), "{from}");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    load(&path).expect_err("an error").to_string()
}

#[test]
fn bad_files_are_refused_naming_file_and_json_path() {
    let cases = [
        // A matrix entry beyond f32's range (JSON has no NaN).
        (
            r#"{"translation": [10, 0, 0], "children": [1]}"#,
            r#"{"matrix": [1e39,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "children": [1]}"#,
            "nodes[0]: its matrix",
        ),
        (
            r#""scale": [2, 2, 2]"#,
            r#""scale": [2, 4e38, 2]"#,
            "nodes[1]: its matrix",
        ),
        (
            r#"{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}"#,
            r#"{"bufferView": 0, "componentType": 5123, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}"#,
            "accessors[0] (meshes[0].primitives[0] Positions): U16 Vec3, expected float VEC3",
        ),
        (
            r#""count": 3, "type": "VEC3""#,
            r#""count": 30, "type": "VEC3""#,
            "accessors[0] (meshes[0].primitives[0] Positions): 30 elements need 360 bytes of bufferViews[0], which has 36",
        ),
        (
            r#"{"buffer": 0, "byteOffset": 48, "byteLength": 12}"#,
            r#"{"buffer": 0, "byteOffset": 480, "byteLength": 12}"#,
            "bufferViews[3]: offset 480 + length 12 = 492 is beyond buffers[0] (60 bytes)",
        ),
    ];
    for (from, to, expect) in cases {
        let e = load_changed(from, to);
        assert!(
            e.contains("hand.gltf") && e.contains(expect),
            "expected {expect:?} in {e}"
        );
    }
}

#[test]
fn truncated_glb_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.glb");
    let mesh = TriangleMesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        normals: None,
        uvs: None,
        triangles: vec![[0, 1, 2]],
        base_color: Vec3::ONE,
        base_color_texture: None,
        transform: Mat4::IDENTITY,
    };
    write_glb(&path, &[mesh]).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    for keep in [5, bytes.len() - 7] {
        std::fs::write(&path, &bytes[..keep]).unwrap();
        let e = load(&path).expect_err("an error").to_string();
        assert!(
            e.contains("t.glb") && e.contains("truncated .glb"),
            "{keep}: {e}"
        );
    }
}

#[test]
fn zero_scale_drops_triangles_with_a_warning_that_counts_them() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_hand_made_gltf(dir.path());
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(
        &path,
        text.replace(r#""scale": [2, 2, 2]"#, r#""scale": [0, 0, 0]"#),
    )
    .unwrap();
    let scene = from_str(
        r#"{"camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
            "shapes": [{"type": "gltf", "file": "hand.gltf"}]}"#,
        dir.path(),
        LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(scene.world.primitive_count(), 0);
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("shapes[0] (")
                && w.contains("hand.gltf): 4 triangle(s) of zero area")),
        "{:?}",
        scene.warnings
    );
}
