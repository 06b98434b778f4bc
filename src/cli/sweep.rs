//! `parallax sweep`: display design sweeps.

use super::common::{parse_resolution, with_threads, Common};
use super::optimizer_args::OptimizerArgs;
use super::run_dir::display_load_options;
use super::skips::{DisplaySkipOption, SkipArgs};
use clap::Args;
use glam::UVec2;
use parallax::tools::progress;
use parallax::tools::sweep::{configurations, SweepJob, Vary};
use parallax::{Error, Result};
use std::path::PathBuf;

/// Display design sweep: one display run per combination of the varied parameters, each
/// scored at the start, after the solver, at the exact optimum and at held-out viewers;
/// DIR/sweep.json, DIR/sweep.md and a plot of MSE against each varied parameter.
#[derive(Args)]
pub struct SweepArgs {
    /// The display scene (JSON, with a `display` block).
    pub scene: PathBuf,
    /// Output folder (one run folder per configuration inside it).
    #[arg(short, long)]
    pub output: PathBuf,
    /// NAME=V1,V2,...: projectors (count over the same span), sigma_rho, viewer_distance,
    /// projector_distance. Several give their product.
    #[arg(long, required = true, value_parser = Vary::parse)]
    pub vary: Vec<Vary>,
    /// Image resolution WxH (small by default, so that a sweep takes minutes).
    #[arg(long, value_parser = parse_resolution, default_value = "200x150")]
    pub resolution: UVec2,
    /// Samples per pixel (>= 1).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..), default_value_t = 2)]
    pub spp: u32,
    #[command(flatten)]
    pub optimizer: OptimizerArgs,
    #[command(flatten)]
    pub skips: DisplaySkipOption,
    #[command(flatten)]
    pub common: Common,
}

impl SweepArgs {
    /// Runs the command.
    pub fn run(self) -> Result<()> {
        let skips = SkipArgs::from(self.skips);
        let mut names: Vec<&str> = self.vary.iter().map(|v| v.parameter.name()).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::msg(format!("--vary {}: given twice", w[0])));
        }
        let mut run = self.optimizer.to_options(&skips)?;
        run.holdout = true;
        parallax::render::output::check_dir(&self.output)?;
        std::fs::create_dir_all(&self.output).map_err(|e| Error::io(&self.output, e))?;
        let load = display_load_options(Some(self.spp), Some(self.resolution), &skips);
        let job = SweepJob {
            scene: &self.scene,
            out: &self.output,
            vary: &self.vary,
            load,
            run: &run,
        };
        let count = configurations(&self.vary).len();
        let bar = progress::bar(0, "sweep", self.common.quiet);
        let rows = with_threads(self.common.threads, || job.run(&bar))??;
        bar.finish_and_clear();
        if !self.common.quiet {
            let md = std::fs::read_to_string(self.output.join("sweep.md")).unwrap_or_default();
            println!("{md}");
            eprintln!(
                "{count} configurations ({} rendered films, {} reused): {}",
                rows.iter()
                    .map(|r| r.rendered.iter().sum::<usize>())
                    .sum::<usize>(),
                rows.iter()
                    .map(|r| r.reused.iter().sum::<usize>())
                    .sum::<usize>(),
                self.output.join("sweep.json").display()
            );
        }
        Ok(())
    }
}
