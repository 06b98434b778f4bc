//! `parallax render`: one image of a scene.

use super::common::{parse_resolution, with_threads, Common};
use super::skips::{RenderSkipOption, SkipArgs};
use clap::Args;
use glam::UVec2;
use parallax::scene::{self, LoadOptions};
use parallax::tools::progress;
use parallax::Result;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Render a scene (JSON, or pbrt-v3 .pbrt) to an EXR (linear) or PNG (sRGB) image.
#[derive(Args)]
pub struct RenderArgs {
    /// The scene file.
    pub scene: PathBuf,
    /// Output image, .exr or .png (default: the scene's film.output, else SCENE_STEM.exr).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Samples per pixel (>= 1), replacing the scene's sampler.spp.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: Option<u32>,
    /// Resolution WxH, replacing the scene's film.resolution.
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<UVec2>,
    /// A sampler replacing the scene's, with its sample count (halton, stratified,
    /// independent, 02sequence): renders a pbrt-v3 scene whose sampler parallax lacks.
    #[arg(long, value_parser = parse_sampler)]
    pub sampler: Option<&'static str>,
    #[command(flatten)]
    pub skips: RenderSkipOption,
    #[command(flatten)]
    pub common: Common,
}

impl RenderArgs {
    /// Runs the command.
    pub fn run(self) -> Result<()> {
        let Self {
            scene,
            output,
            spp,
            resolution,
            sampler,
            skips,
            common,
        } = self;
        let skips = SkipArgs::from(skips);
        let opts = LoadOptions {
            spp,
            resolution,
            display_resolution: None,
            sampler,
            skips: skips.render(),
        };
        run_render(&scene, output, opts, common)
    }
}

/// A sampler's registered name, from any name the registry knows.
pub(super) fn parse_sampler(name: &str) -> std::result::Result<&'static str, String> {
    let samplers = &parallax::samplers::SAMPLERS;
    (samplers.canonical(name)).ok_or_else(|| format!("valid: {}", samplers.names().join(", ")))
}

fn run_render(
    scene_path: &Path,
    output: Option<PathBuf>,
    opts: LoadOptions,
    common: Common,
) -> Result<()> {
    let start = Instant::now();
    // A path given on the command line is checked before the scene loads; one that comes
    // from the scene (or its name) as soon as it is known.
    if let Some(out) = &output {
        parallax::render::output::check_image(out)?;
    }
    let scene = scene::load(scene_path, opts)?;
    let out = match output {
        Some(out) => out,
        None => {
            let out = scene.output.clone().unwrap_or_else(|| {
                PathBuf::from(scene_path.file_stem().unwrap_or_default()).with_extension("exr")
            });
            parallax::render::output::check_image(&out)?;
            out
        }
    };
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let loaded = start.elapsed();
    let bar = progress::bar(scene.job().tiles(), "render", common.quiet);
    let film = with_threads(common.threads, || scene.job().render(&bar))?;
    bar.finish_and_clear();
    film.save(&out)?;
    if film.dropped_samples > 0 {
        eprintln!(
            "warning: {} non-finite samples replaced by black",
            film.dropped_samples
        );
    }
    if !common.quiet {
        eprintln!(
            "{}: {}×{}, {} spp, {} primitives; load {:.2}s, render {:.2}s",
            out.display(),
            scene.resolution.x,
            scene.resolution.y,
            scene.sampler.samples_per_pixel(),
            scene.world.primitive_count(),
            loaded.as_secs_f64(),
            (start.elapsed() - loaded).as_secs_f64()
        );
    }
    Ok(())
}
