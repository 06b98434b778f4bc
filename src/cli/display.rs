//! `parallax display`: the whole display pipeline on a scene with a `display` block.

use super::common::{parse_resolution, release_freed_memory_to_the_system, with_threads, Common};
use super::optimizer_args::OptimizerArgs;
use super::run_dir::{display_load_options, load_display_scene, print_summary};
use super::skips::{DisplaySkipOption, SkipArgs};
use clap::Args;
use glam::UVec2;
use parallax::display::pipeline;
use parallax::scene::LoadOptions;
use parallax::tools::progress;
use parallax::Result;
use std::path::{Path, PathBuf};

/// Render a display scene's ground-truth views and initial projector images, simulate
/// what every viewer perceives, and write DIR/report.json.
#[derive(Args)]
pub struct DisplayArgs {
    /// The scene file (with a `display` block).
    pub scene: PathBuf,
    /// Output folder.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Image resolution WxH, replacing display.screen.resolution.
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<UVec2>,
    /// Samples per pixel (>= 1), replacing the scene's sampler.spp.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: Option<u32>,
    #[command(flatten)]
    pub optimizer: OptimizerArgs,
    #[command(flatten)]
    pub skips: DisplaySkipOption,
    #[command(flatten)]
    pub common: Common,
}

impl DisplayArgs {
    /// Runs the command.
    pub fn run(self) -> Result<()> {
        release_freed_memory_to_the_system();
        let Self {
            scene,
            output,
            resolution,
            spp,
            optimizer,
            skips,
            common,
        } = self;
        let skips = SkipArgs::from(skips);
        let opts = display_load_options(spp, resolution, &skips);
        run_display(&scene, &output, opts, &optimizer, &skips, common)
    }
}

fn run_display(
    scene_path: &Path,
    out: &Path,
    opts: LoadOptions,
    optimizer: &OptimizerArgs,
    skips: &SkipArgs,
    common: Common,
) -> Result<()> {
    let run = optimizer.to_options(skips)?;
    parallax::render::output::check_dir(out)?;
    let scene = load_display_scene(scene_path, opts)?;
    let d = scene.display.as_ref().expect("checked");
    let bar = progress::bar(
        pipeline::progress_len(d, run.holdout),
        "display",
        common.quiet,
    );
    let report = with_threads(common.threads, || {
        pipeline::run(&scene, d, scene_path, out, &run, &bar)
    })??;
    bar.finish_and_clear();
    print_summary(&report, out, common);
    Ok(())
}
