//! Readers and writers of other programs' files: pbrt-v3 scenes (to the JSON scene format),
//! PLY meshes, pbrt-v3's Loop subdivision, glTF 2.0 meshes and the .glb writer. They produce
//! scene data (JSON values, meshes); they do not render.

pub mod gltf_loader;
pub mod gltf_writer;
pub mod loop_subdiv;
pub mod pbrt;
pub mod ply;
