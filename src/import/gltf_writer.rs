//! A minimal binary glTF (.glb) writer: one node per mesh, positions, normals, u32 indices and
//! a base-colour factor. Used to make the project's own assets and by `import`-style tools.

use crate::core::error::{Error, Result};
use crate::core::files::write_atomically;
use crate::core::mesh::TriangleMesh;
use glam::Vec3;
use serde_json::{json, Value};
use std::path::Path;

fn pad4(bytes: &mut Vec<u8>, fill: u8) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(fill);
    }
}

/// Writes `meshes` as one .glb file (atomically).
pub fn write_glb(path: &Path, meshes: &[TriangleMesh]) -> Result<()> {
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut nodes, mut gl_meshes, mut materials) =
        (vec![], vec![], vec![], vec![], vec![]);
    let mut push_view = |bin: &mut Vec<u8>, data: &[u8], target: u32| {
        pad4(bin, 0);
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": data.len(), "target": target}));
        bin.extend_from_slice(data);
        views.len() - 1
    };
    for (i, m) in meshes.iter().enumerate() {
        if m.triangles
            .iter()
            .flatten()
            .any(|&k| k as usize >= m.positions.len())
        {
            return Err(Error::io(path, format!("mesh {i}: index out of range")));
        }
        let floats = |v: &[Vec3]| -> Vec<u8> {
            v.iter()
                .flat_map(|p| p.to_array())
                .flat_map(f32::to_le_bytes)
                .collect()
        };
        let lo = m.positions.iter().fold(Vec3::INFINITY, |a, &b| a.min(b));
        let hi = m
            .positions
            .iter()
            .fold(Vec3::NEG_INFINITY, |a, &b| a.max(b));
        let pv = push_view(&mut bin, &floats(&m.positions), 34962);
        accessors.push(
            json!({"bufferView": pv, "componentType": 5126, "count": m.positions.len(),
            "type": "VEC3", "min": lo.to_array(), "max": hi.to_array()}),
        );
        let mut attributes = json!({"POSITION": accessors.len() - 1});
        if let Some(n) = &m.normals {
            let nv = push_view(&mut bin, &floats(n), 34962);
            accessors.push(
                json!({"bufferView": nv, "componentType": 5126, "count": n.len(), "type": "VEC3"}),
            );
            attributes["NORMAL"] = json!(accessors.len() - 1);
        }
        let idx: Vec<u8> = m
            .triangles
            .iter()
            .flatten()
            .flat_map(|k| k.to_le_bytes())
            .collect();
        let iv = push_view(&mut bin, &idx, 34963);
        accessors.push(json!({"bufferView": iv, "componentType": 5125, "count": m.triangles.len() * 3, "type": "SCALAR"}));
        materials.push(json!({"pbrMetallicRoughness": {"baseColorFactor": [m.base_color.x, m.base_color.y, m.base_color.z, 1.0]}}));
        gl_meshes.push(json!({"primitives": [{"attributes": attributes, "indices": accessors.len() - 1, "material": i}]}));
        nodes.push(json!({"mesh": i, "matrix": m.transform.to_cols_array()}));
    }
    pad4(&mut bin, 0);
    let root: Value = json!({
        "asset": {"version": "2.0", "generator": "parallax"},
        "scene": 0,
        "scenes": [{"nodes": (0..meshes.len()).collect::<Vec<_>>()}],
        "nodes": nodes, "meshes": gl_meshes, "materials": materials,
        "accessors": accessors, "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    let mut js = serde_json::to_vec(&root).map_err(|e| Error::io(path, e))?;
    pad4(&mut js, b' ');
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    write_atomically(path, |tmp| {
        std::fs::write(tmp, &out).map_err(|e| Error::io(path, e))
    })
}
