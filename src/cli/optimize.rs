//! `parallax optimize`: the optimizer stage again on a display run's films.

use super::common::{release_freed_memory_to_the_system, with_threads, Common};
use super::optimizer_args::OptimizerArgs;
use super::run_dir::{load_run, print_summary, relocate, Run};
use super::skips::{OptimizeSkipOption, SkipArgs};
use clap::Args;
use parallax::display::pipeline;
use parallax::tools::progress;
use parallax::{Error, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Run the optimizer stage again on films a `display` run rendered, without re-rendering.
#[derive(Args)]
pub struct OptimizeArgs {
    /// A folder written by `parallax display`.
    pub dir: PathBuf,
    /// Output folder (default: DIR itself).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub optimizer: OptimizerArgs,
    #[command(flatten)]
    pub skips: OptimizeSkipOption,
    #[command(flatten)]
    pub common: Common,
}

impl OptimizeArgs {
    /// Runs the command.
    pub fn run(self) -> Result<()> {
        release_freed_memory_to_the_system();
        let Self {
            dir,
            output,
            optimizer,
            skips,
            common,
        } = self;
        run_optimize(&dir, output, &optimizer, &skips.into(), common)
    }
}

fn run_optimize(
    dir: &Path,
    out: Option<PathBuf>,
    optimizer: &OptimizerArgs,
    skips: &SkipArgs,
    common: Common,
) -> Result<()> {
    let run = optimizer.to_options(skips)?;
    if let Some(out) = &out {
        parallax::render::output::check_dir(out)?;
    }
    let t = Instant::now();
    let Run {
        display: d,
        gts,
        initial,
        report: old,
    } = load_run(dir, Some(&run))?;
    let holdout = if run.holdout {
        if old.files.holdout.is_empty() {
            return Err(Error::io(
                &dir.join("report.json"),
                "--holdout: this run has no held-out views (render them with `display --holdout`)",
            ));
        }
        Some(old.load_films(dir, &old.files.holdout)?)
    } else {
        None
    };
    let out = out.unwrap_or_else(|| dir.to_path_buf());
    let relocated = |files: &[String]| {
        files
            .iter()
            .map(|f| relocate(dir, &out, f))
            .collect::<Vec<_>>()
    };
    let mut timings = std::collections::BTreeMap::new();
    timings.insert("load".to_string(), t.elapsed().as_secs_f64());
    let start = pipeline::Initial::parse(&old.initial)
        .map_err(|m| Error::at(format!("{}: initial", dir.join("report.json").display()), m))?;
    let inputs = pipeline::Inputs {
        initial: start,
        scene: old.scene.clone(),
        spp: old.spp,
        gt_files: relocated(&old.files.gt),
        initial_files: relocated(&old.files.projectors["0"]),
        timings,
        holdout: holdout.map(|films| (films, relocated(&old.files.holdout))),
    };
    let bar = progress::bar(pipeline::stage_progress_len(&d), "optimize", common.quiet);
    let mut report = with_threads(common.threads, || {
        pipeline::optimize_and_report(&d, &gts, &initial, inputs, &out, &run, &bar)
    })??;
    bar.finish_and_clear();
    // Held-out views this run did not score are still the run's: listed, so kept.
    if report.files.holdout.is_empty() {
        report.files.holdout = relocated(&old.files.holdout);
    }
    report
        .timings_s
        .insert("total".into(), t.elapsed().as_secs_f64());
    report.write(&out)?;
    print_summary(&report, &out, common);
    Ok(())
}
