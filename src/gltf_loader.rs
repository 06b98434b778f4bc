//! glTF 2.0 meshes (`.gltf` with its buffers, or `.glb`): every triangle primitive of the
//! default scene with its node transforms composed, and its base-colour factor.

use crate::error::{Error, Result};
use glam::{Mat4, Vec3};
use std::path::Path;

/// One triangle primitive of a glTF file, in the file's world space.
#[derive(Clone, Debug)]
pub struct GltfPrimitive {
    /// Vertex positions (object space of the primitive's node).
    pub positions: Vec<Vec3>,
    /// Vertex normals, if the file has them.
    pub normals: Option<Vec<Vec3>>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// The node's composed transform (parents first).
    pub transform: Mat4,
    /// RGB of the material's base-colour factor (white when the primitive has no material).
    pub base_color: Vec3,
}

/// What loading found: primitives and warnings (skipped primitives).
#[derive(Clone, Debug, Default)]
pub struct GltfMeshes {
    /// Triangle primitives.
    pub primitives: Vec<GltfPrimitive>,
    /// One line per skipped item.
    pub warnings: Vec<String>,
}

/// Loads every triangle primitive reachable from the default scene (or the first scene).
pub fn load(path: &Path) -> Result<GltfMeshes> {
    let gltf = gltf::Gltf::open(path).map_err(|e| Error::io(path, format!("glTF: {e}")))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone())
        .map_err(|e| Error::io(path, format!("glTF buffers: {e}")))?;
    let scene = gltf
        .document
        .default_scene()
        .or_else(|| gltf.document.scenes().next())
        .ok_or_else(|| Error::io(path, "glTF has no scene"))?;
    let mut out = GltfMeshes::default();
    for node in scene.nodes() {
        visit(&node, Mat4::IDENTITY, &buffers, &mut out, 0).map_err(|e| e.in_file(path))?;
    }
    Ok(out)
}

fn visit(
    node: &gltf::Node,
    parent: Mat4,
    buffers: &[gltf::buffer::Data],
    out: &mut GltfMeshes,
    depth: u32,
) -> Result<()> {
    if depth > 256 {
        return Err(Error::msg("glTF node hierarchy deeper than 256 (a cycle?)"));
    }
    let transform = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
    if let Some(mesh) = node.mesh() {
        for prim in mesh.primitives() {
            let label = format!(
                "mesh {} primitive {}",
                mesh.name().map_or(mesh.index().to_string(), str::to_string),
                prim.index()
            );
            if prim.mode() != gltf::mesh::Mode::Triangles {
                out.warnings.push(format!(
                    "{label}: mode {:?} is not triangles; skipped",
                    prim.mode()
                ));
                continue;
            }
            out.primitives
                .push(read_primitive(&prim, transform, buffers, &label)?);
        }
    }
    for child in node.children() {
        visit(&child, transform, buffers, out, depth + 1)?;
    }
    Ok(())
}

fn read_primitive(
    prim: &gltf::Primitive,
    transform: Mat4,
    buffers: &[gltf::buffer::Data],
    label: &str,
) -> Result<GltfPrimitive> {
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or_else(|| Error::msg(format!("{label}: no POSITION attribute")))?
        .map(Vec3::from)
        .collect();
    if positions.iter().any(|p| !p.is_finite()) {
        return Err(Error::msg(format!("{label}: non-finite vertex position")));
    }
    let normals = reader
        .read_normals()
        .map(|n| n.map(Vec3::from).collect::<Vec<_>>());
    let flat: Vec<u32> = match reader.read_indices() {
        Some(idx) => idx.into_u32().collect(),
        None => (0..positions.len() as u32).collect(),
    };
    if !flat.len().is_multiple_of(3) {
        return Err(Error::msg(format!(
            "{label}: index count {} is not a multiple of 3",
            flat.len()
        )));
    }
    let triangles = flat.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    let [r, g, b, _] = prim.material().pbr_metallic_roughness().base_color_factor();
    Ok(GltfPrimitive {
        positions,
        normals,
        triangles,
        transform,
        base_color: Vec3::new(r, g, b),
    })
}
