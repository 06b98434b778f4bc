//! `parallax display`: the whole display pipeline on a scene with a `display` block.

use super::common::{parse_resolution, release_freed_memory_to_the_system, with_threads, Common};
use super::optimizer_args::OptimizerArgs;
use super::run_dir::{display_load_options, load_display_scene, print_summary};
use super::skips::{DisplaySkipOption, SkipArgs};
use clap::Args;
use glam::UVec2;
use parallax::display::pipeline;
use parallax::display::shard::{self, Shard};
use parallax::render::tile_count;
use parallax::scene::LoadOptions;
use parallax::tools::progress;
use parallax::{Error, Result};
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
    /// How the initial projector images (iteration 0) are made: ray (rendered, the paper's
    /// start) or prefiltered (computed from the ground truth, undoing the diffuser's
    /// cross-talk; docs/display.md).
    #[arg(long, default_value = "ray", value_parser = parse_initial)]
    pub initial: pipeline::Initial,
    /// Run one stage of a sharded run (deploy/slurm): render, optimize or merge. Without it,
    /// every stage runs here. All stages of a run take the same options.
    #[arg(long, value_enum)]
    pub stage: Option<Stage>,
    /// Which shard K of N the render or optimize stage runs (0 <= K < N): films i with
    /// i mod N = K, or row band K of N. Default 0/1.
    #[arg(long)]
    pub shard: Option<Shard>,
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
            initial,
            stage,
            shard,
            optimizer,
            skips,
            common,
        } = self;
        let skips = SkipArgs::from(skips);
        let opts = display_load_options(spp, resolution, &skips);
        if stage.is_some() && initial != pipeline::Initial::Ray {
            return Err(Error::msg(
                "--initial prefiltered: sharded runs (--stage) render the ray start only",
            ));
        }
        match (stage, shard) {
            (None, None) => {
                let mut run = optimizer.to_options(&skips)?;
                run.initial = initial;
                run_display(&scene, &output, opts, &run, common)
            }
            (None, Some(_)) => Err(Error::msg("--shard: needs --stage render or optimize")),
            (Some(Stage::Merge), Some(_)) => Err(Error::msg(
                "--shard: the merge stage takes every shard; run it once, without --shard",
            )),
            (Some(stage), shard) => {
                let run = optimizer.to_options(&skips)?;
                let job = ShardJob {
                    scene: &scene,
                    out: &output,
                    run: &run,
                    shard: shard.unwrap_or(Shard::WHOLE),
                };
                job.run(stage, opts, common)
            }
        }
    }
}

/// A stage of a sharded run.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    /// Render shard K's films.
    Render,
    /// Optimize and score shard K's band of rows.
    Optimize,
    /// Combine every band into the report, snapshots and previews.
    Merge,
}

/// One stage of a sharded run into `out`.
struct ShardJob<'a> {
    scene: &'a Path,
    out: &'a Path,
    run: &'a pipeline::RunOptions,
    shard: Shard,
}

impl ShardJob<'_> {
    fn run(&self, stage: Stage, opts: LoadOptions, common: Common) -> Result<()> {
        let (out, run, shard) = (self.out, self.run, self.shard);
        parallax::render::output::check_dir(out)?;
        let scene = load_display_scene(self.scene, opts)?;
        let d = scene.display.as_ref().expect("checked");
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
        let len = match stage {
            Stage::Render => {
                let ids = shard::render_ids(d, run.holdout, shard);
                ids.len() as u64 * tile_count(d.screen.resolution)
            }
            Stage::Optimize => shard::optimize_progress_len(d, shard),
            Stage::Merge => 0,
        };
        let bar = progress::bar(len, "display", common.quiet);
        let done = with_threads(common.threads, || match stage {
            Stage::Render => {
                let cached = shard::render(&scene, d, out, run, shard, &bar)?;
                Ok(format!(
                    "render shard {shard}: done ({cached} films from the cache)"
                ))
            }
            Stage::Optimize => {
                shard::optimize(&scene, d, self.scene, out, run, shard, &bar)?;
                let band = shard::band_path(out, shard);
                Ok(format!("optimize shard {shard}: {}", band.display()))
            }
            Stage::Merge => {
                let report = shard::merge(&scene, d, self.scene, out, run)?;
                bar.finish_and_clear();
                print_summary(&report, out, common);
                Ok(String::new())
            }
        })?;
        bar.finish_and_clear();
        let message: String = done?;
        if !common.quiet && !message.is_empty() {
            eprintln!("{message}");
        }
        Ok(())
    }
}

/// Parses `--initial`.
pub fn parse_initial(s: &str) -> std::result::Result<pipeline::Initial, String> {
    pipeline::Initial::parse(s)
}

fn run_display(
    scene_path: &Path,
    out: &Path,
    opts: LoadOptions,
    run: &pipeline::RunOptions,
    common: Common,
) -> Result<()> {
    parallax::render::output::check_dir(out)?;
    let scene = load_display_scene(scene_path, opts)?;
    let d = scene.display.as_ref().expect("checked");
    let bar = progress::bar(
        pipeline::progress_len(d, run.holdout, run.initial),
        "display",
        common.quiet,
    );
    let report = with_threads(common.threads, || {
        pipeline::run(&scene, d, scene_path, out, run, &bar)
    })??;
    bar.finish_and_clear();
    print_summary(&report, out, common);
    Ok(())
}
