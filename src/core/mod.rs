//! What every other room uses and that uses nothing of them: errors, rays and surface
//! points, transforms, typed JSON parameters, the plugin registry, content fingerprints, the
//! processor's features.

pub mod cpu;
pub mod distribution;
pub mod error;
pub mod files;
pub mod fingerprint;
pub mod geometry;
pub mod lanes;
pub mod mesh;
pub mod names;
pub mod params;
pub mod plugins;
pub mod sampling;
pub mod transform;
