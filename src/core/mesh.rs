//! The one triangle mesh type: what the glTF, PLY and Loop-subdivision readers return, the
//! .glb writer and the pbrt importer take, the procedural meshes are made as, and the scene's
//! shapes add to the world.

use glam::{DVec3, Mat4, Vec2, Vec3};
use serde_json::{json, Value};
use std::sync::Arc;

/// Triangles over shared vertices, under a transform, with one base colour.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions, in the mesh's own space.
    pub positions: Vec<Vec3>,
    /// Vertex normals (one per position), if the mesh has them.
    pub normals: Option<Vec<Vec3>>,
    /// Texture coordinates (one per position), if the mesh has them.
    pub uvs: Option<Vec<Vec2>>,
    /// Vertex indices, three per triangle, counter-clockwise from the front.
    pub triangles: Vec<[u32; 3]>,
    /// The mesh's own space to its file's world (a glTF node's composed transform).
    pub transform: Mat4,
    /// Base-colour factor, linear RGB (white when the file gives none).
    pub base_color: Vec3,
    /// Base-colour texture (sRGB-encoded, read at the mesh's `uvs`), if the file gives one.
    pub base_color_texture: Option<Arc<Rgb8Image>>,
}

/// An 8-bit RGB image as a file holds it: top row first, three bytes per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Rgb8Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major RGB bytes.
    pub pixels: Vec<u8>,
}

impl TriangleMesh {
    /// A mesh from f64 data (as the importers compute it), rounded to f32 as the scene loader
    /// would round it; identity transform, white. Indices must fit u32 (callers check).
    pub fn from_f64(
        positions: &[DVec3],
        normals: Option<&[DVec3]>,
        triangles: &[[usize; 3]],
    ) -> Self {
        let to_f32 = |v: &[DVec3]| v.iter().map(|p| p.as_vec3()).collect::<Vec<Vec3>>();
        TriangleMesh {
            positions: to_f32(positions),
            normals: normals.map(to_f32),
            uvs: None,
            triangles: triangles.iter().map(|t| t.map(|i| i as u32)).collect(),
            transform: Mat4::IDENTITY,
            base_color: Vec3::ONE,
            base_color_texture: None,
        }
    }

    /// The scene format's inline `"mesh"` shape of these vertices (the transform and colour
    /// are the caller's to add).
    pub fn to_shape_json(&self) -> Value {
        let flat = |v: &[Vec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>();
        let mut shape = json!({
            "type": "mesh",
            "positions": flat(&self.positions),
            "indices": self.triangles.iter().flatten().copied().collect::<Vec<u32>>(),
        });
        if let Some(n) = &self.normals {
            shape["normals"] = json!(flat(n));
        }
        if let Some(uv) = &self.uvs {
            let flat: Vec<f32> = uv.iter().flat_map(|t| t.to_array()).collect();
            shape["uvs"] = json!(flat);
        }
        shape
    }
}
