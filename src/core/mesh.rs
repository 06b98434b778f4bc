//! A triangle mesh as glTF holds one: the type the glTF reader returns, the .glb writer takes
//! and the procedural meshes are made as.

use glam::{Mat4, Vec3};

/// Triangles over shared vertices, under a transform, with one base colour.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions, in the mesh's own space.
    pub positions: Vec<Vec3>,
    /// Vertex normals (one per position), if the mesh has them.
    pub normals: Option<Vec<Vec3>>,
    /// Vertex indices, three per triangle, counter-clockwise from the front.
    pub triangles: Vec<[u32; 3]>,
    /// The mesh's own space to its file's world (a glTF node's composed transform).
    pub transform: Mat4,
    /// Base-colour factor, linear RGB (white when the file gives none).
    pub base_color: Vec3,
}
