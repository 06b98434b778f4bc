//! Parallax: a small physically based renderer for projection-based light field displays.
//!
//! Data flows one way: a JSON scene ([`scene`]) becomes a [`world::World`] (primitives in a
//! BVH, materials, lights) plus a camera, a sampler and an integrator; [`render`] turns them
//! into a [`film::Film`]. Integrators and samplers are plugins, one file each, in the
//! top-level `integrators/` and `samplers/` folders.

pub mod core;
pub mod display;
pub mod import;
pub mod optimizer;
pub mod render;
pub mod scene;
pub mod tools;

#[path = "../integrators/mod.rs"]
pub mod integrators;
#[path = "../samplers/mod.rs"]
pub mod samplers;

pub use crate::core::error::{Error, Result};
