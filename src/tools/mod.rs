//! The tools around the renderer, used by the `parallax` command: benchmarks and the
//! benchmark suite, the paper's reproduction, plots, progress bars, the browser viewer. Not part of the renderer:
//! nothing in core, scene, render, import, display or optimizer depends on them.

pub mod bench;
pub mod camera_bench;
pub mod exr_bench;
pub mod metrics_bench;
pub mod optimizer_bench;
pub mod pipeline_bench;
pub mod plot;
pub mod progress;
pub mod reproduce;
pub mod suite;
pub mod sweep;
pub mod viewer;
