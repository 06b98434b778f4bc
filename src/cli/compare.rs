//! `parallax compare`: a pinhole camera and the display, seen from one position.

use super::common::{parse_point, parse_resolution, with_threads, Common};
use super::run_dir::{display_load_options, load_display_scene, saved_iteration};
use super::skips::{RenderSkipOption, SkipArgs};
use clap::Args;
use glam::UVec2;
use parallax::display::compare;
use parallax::display::report::Report;
use parallax::scene::LoadOptions;
use parallax::tools::progress;
use parallax::{render, Error, Result};
use std::path::{Path, PathBuf};

/// The pinhole view and the perceived display view from one position, side by side, with
/// their difference and MSE/PSNR per channel.
#[derive(Args)]
pub struct CompareArgs {
    /// The scene file (with a `display` block).
    pub scene: PathBuf,
    /// Output folder.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Viewer: X (the point of the viewer line with that x) or X,Y,Z, display space.
    #[arg(long, value_parser = parse_viewer, allow_hyphen_values = true)]
    pub viewer: Viewer,
    /// Image resolution WxH, replacing display.screen.resolution.
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<UVec2>,
    /// Samples per pixel (>= 1), replacing the scene's sampler.spp.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: Option<u32>,
    /// A folder written by `parallax display` whose projector images the display shows
    /// [default: none; the ray-traced images are rendered here].
    #[arg(long)]
    pub run: Option<PathBuf>,
    /// Which saved iteration of --run's projector images [default: the last saved].
    #[arg(long, requires = "run")]
    pub iteration: Option<u32>,
    #[command(flatten)]
    pub skips: RenderSkipOption,
    #[command(flatten)]
    pub common: Common,
}

impl CompareArgs {
    /// Runs the command.
    pub fn run(self) -> Result<()> {
        let Self {
            scene,
            output,
            viewer,
            resolution,
            spp,
            run,
            iteration,
            skips,
            common,
        } = self;
        let opts = display_load_options(spp, resolution, &SkipArgs::from(skips));
        let from_run = run.as_deref().map(|dir| (dir, iteration));
        run_compare(&scene, &output, viewer, from_run, opts, common)
    }
}

fn run_compare(
    scene_path: &Path,
    out: &Path,
    viewer: Viewer,
    from_run: Option<(&Path, Option<u32>)>,
    opts: LoadOptions,
    common: Common,
) -> Result<()> {
    parallax::render::output::check_dir(out)?;
    let scene = load_display_scene(scene_path, opts)?;
    let d = scene.display.as_ref().expect("checked");
    let images = match from_run {
        None => compare::ProjectorImages::Render,
        Some((dir, iteration)) => {
            let report = Report::read(dir)?;
            let (it, files) = saved_iteration(dir, &report, iteration)?;
            let films = report.load_films(dir, &files)?;
            if films.len() != d.projector_count() || films[0].resolution != d.screen.resolution {
                return Err(Error::io(
                    &dir.join("report.json"),
                    format!(
                        "--run: its display ({} projectors, {}×{}) is not this scene's ({} projectors, {}×{})",
                        films.len(),
                        films[0].resolution.x,
                        films[0].resolution.y,
                        d.projector_count(),
                        d.screen.resolution.x,
                        d.screen.resolution.y
                    ),
                ));
            }
            let label = format!("iteration {it} of {}", dir.display());
            compare::ProjectorImages::Given(films, label)
        }
    };
    let e = match viewer {
        Viewer::At(p) => glam::DVec3::from(p),
        Viewer::OnLine(x) => d.viewer_on_line(x).ok_or_else(|| {
            Error::msg("--viewer X: the viewer line does not vary in x; give X,Y,Z")
        })?,
    };
    let bar = progress::bar(
        (d.projectors.len() as u64 + 1) * render::tile_count(d.screen.resolution),
        "compare",
        common.quiet,
    );
    let result = with_threads(common.threads, || {
        compare::run(&scene, d, e, images, out, &bar)
    })??;
    bar.finish_and_clear();
    let names = ["R", "G", "B"];
    for (c, name) in names.iter().enumerate() {
        println!(
            "{name}: MSE {:.6e}  PSNR {:.2} dB",
            result.mse[c], result.psnr[c]
        );
    }
    if !common.quiet {
        eprintln!(
            "{} (projector images: {})",
            out.join("compare.png").display(),
            result.projectors
        );
    }
    Ok(())
}

/// A viewer given on the command line.
#[derive(Clone, Copy, Debug)]
pub enum Viewer {
    /// The point of the viewer line with this x.
    OnLine(f64),
    /// A point in display space.
    At([f64; 3]),
}

fn parse_viewer(s: &str) -> std::result::Result<Viewer, String> {
    if s.contains(',') {
        return parse_point(s).map(Viewer::At);
    }
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(Viewer::OnLine(x)),
        _ => Err("expected X or X,Y,Z".into()),
    }
}
