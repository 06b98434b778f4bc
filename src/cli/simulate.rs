//! `parallax simulate`: what a viewer anywhere in front of the screen perceives.

use super::common::{parse_point, with_threads, Common};
use super::run_dir::saved_iteration;
use clap::Args;
use parallax::display::perceive::perceive;
use parallax::display::pipeline;
use parallax::display::report::Report;
use parallax::Result;
use std::path::{Path, PathBuf};

/// What a viewer anywhere in front of the screen perceives from a display run's images.
#[derive(Args)]
pub struct SimulateArgs {
    /// A folder written by `parallax display`.
    pub dir: PathBuf,
    /// Viewer position X,Y,Z in display space.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub viewer: [f64; 3],
    /// Which saved iteration of the projector images [default: the last saved].
    #[arg(long)]
    pub iteration: Option<u32>,
    /// Output image, .exr or .png.
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub common: Common,
}

impl SimulateArgs {
    /// Runs the command.
    pub fn run(self) -> Result<()> {
        let Self {
            dir,
            viewer,
            iteration,
            output,
            common,
        } = self;
        run_simulate(&dir, viewer, iteration, &output, common)
    }
}

fn run_simulate(
    dir: &Path,
    viewer: [f64; 3],
    iteration: Option<u32>,
    out: &Path,
    common: Common,
) -> Result<()> {
    parallax::render::output::check_image(out)?;
    let report = Report::read(dir)?;
    let d = report
        .display
        .to_display()
        .map_err(|e| e.in_file(&dir.join("report.json")))?;
    let (iteration, files) = saved_iteration(dir, &report, iteration)?;
    let files = &files;
    let films = report.load_films(dir, files)?;
    let e = glam::DVec3::from(viewer);
    let seen = with_threads(common.threads, || perceive(&d, &films, e))??;
    seen.save(out)?;
    if !common.quiet {
        eprintln!(
            "{}: viewer {e}, projector images of iteration {iteration} ({})",
            out.display(),
            dir.join(pipeline::projector_dir(iteration)).display()
        );
    }
    Ok(())
}
