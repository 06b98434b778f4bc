//! Parallax: a small physically based renderer for projection-based light field displays.
//!
//! Data flows one way: a JSON scene ([`scene`]) becomes a [`world::World`] (primitives in a
//! BVH, materials, lights) plus a camera, a sampler and an integrator; [`render`] turns them
//! into a [`film::Film`]. Integrators and samplers are plugins, one file each, in the
//! top-level `integrators/` and `samplers/` folders.

pub mod accel;
pub mod bench;
pub mod camera;
pub mod display;
pub mod error;
pub mod film;
pub mod fingerprint;
pub mod geometry;
pub mod gltf_loader;
pub mod gltf_writer;
pub mod integrator;
pub mod light;
pub mod loop_subdiv;
pub mod material;
pub mod metrics;
pub mod optimizer;
pub mod output;
pub mod params;
pub mod pbrt;
pub mod plot;
pub mod plugins;
pub mod ply;
pub mod procedural;
pub mod progress;
pub mod render;
pub mod reproduce;
pub mod sampler;
pub mod scene;
pub mod shape;
pub mod suite;
pub mod transform;
pub mod world;

#[path = "../integrators/mod.rs"]
pub mod integrators;
#[path = "../samplers/mod.rs"]
pub mod samplers;

pub use error::{Error, Result};
