//! Reading back what `parallax display` wrote (report.json and its films), for the commands
//! that work on a run folder, and the summary a run prints.

use super::common::Common;
use parallax::display::pipeline;
use parallax::display::report::Report;
use parallax::render::film::Film;
use parallax::scene::{self, LoadOptions};
use parallax::{Error, Result};
use std::path::Path;

/// How `display` and `compare` load their scene: `--spp` and `--resolution` (the display's
/// screen resolution), and the renderer's skips.
pub fn display_load_options(
    spp: Option<u32>,
    resolution: Option<glam::UVec2>,
    skips: &super::skips::SkipArgs,
) -> LoadOptions {
    LoadOptions {
        spp,
        resolution: None,
        display_resolution: resolution,
        sampler: None,
        skips: skips.render(),
    }
}

pub fn load_display_scene(path: &Path, opts: LoadOptions) -> Result<scene::Scene> {
    let scene = scene::load(path, opts)?;
    if scene.display.is_none() {
        return Err(Error::io(
            path,
            "no \"display\" block: this command needs a display scene",
        ));
    }
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    Ok(scene)
}

pub fn print_summary(report: &Report, out: &Path, common: Common) {
    if common.quiet {
        return;
    }
    let path = out.join("report.md");
    match std::fs::read_to_string(&path) {
        Ok(md) => println!("{md}"),
        Err(e) => eprintln!("warning: {}: {e}", path.display()),
    }
    if let Some(&n) = report.skips.get("cached_films").filter(|&&n| n > 0) {
        eprintln!(
            "{n} films read back from {} (unchanged inputs; --no-skip film-cache renders them)",
            out.display()
        );
    }
    eprintln!(
        "report: {} ({:.1}s); Table I: {}",
        out.join("report.json").display(),
        report.timings_s.get("total").copied().unwrap_or_default(),
        path.display()
    );
    let previews = ["gt", "perceived", "projectors"].map(|p| format!("preview_{p}.png"));
    eprintln!("previews: {} ({})", out.display(), previews.join(", "));
}

/// A report path as the new report in `out` should list it.
pub fn relocate(dir: &Path, out: &Path, file: &str) -> String {
    let full = dir.join(file);
    if dir == out {
        return file.to_string();
    }
    std::fs::canonicalize(&full)
        .unwrap_or(full)
        .display()
        .to_string()
}

/// The projector image files of `iteration` of the run in `dir` (the last saved one if
/// `None`), and that iteration.
pub fn saved_iteration(
    dir: &Path,
    report: &Report,
    iteration: Option<u32>,
) -> Result<(u32, Vec<String>)> {
    let saved = &report.files.projectors;
    let last = saved.keys().filter_map(|k| k.parse::<u32>().ok()).max();
    let it = iteration.or(last).unwrap_or(0);
    let files = saved.get(&it.to_string()).ok_or_else(|| {
        let mut its: Vec<u32> = saved.keys().filter_map(|k| k.parse().ok()).collect();
        its.sort_unstable();
        Error::io(
            &dir.join("report.json"),
            format!("iteration {it} was not saved; saved: {its:?}"),
        )
    })?;
    Ok((it, files.clone()))
}

/// The display, ground truth, start and report of a run in `dir`; for a re-run with `run`,
/// its memory is checked before the films are read.
pub fn load_run(dir: &Path, run: Option<&pipeline::RunOptions>) -> Result<Run> {
    let report_path = dir.join("report.json");
    let report = Report::read(dir)?;
    let d = report
        .display
        .to_display()
        .map_err(|e| e.in_file(&report_path))?;
    if let Some(run) = run {
        pipeline::check_memory(&d, run)?;
    }
    let initial_files = report
        .files
        .projectors
        .get("0")
        .ok_or_else(|| Error::io(&report_path, "files.projectors.0: missing"))?;
    let gts = report.load_films(dir, &report.files.gt)?;
    let initial = report.load_films(dir, initial_files)?;
    Ok(Run {
        display: d,
        gts,
        initial,
        report,
    })
}

/// What a display run left in its folder, read back.
pub struct Run {
    /// The display its report.json describes.
    pub display: parallax::display::Display,
    /// Ground truth per viewer.
    pub gts: Vec<Film>,
    /// The ray-traced projector images (iteration 0).
    pub initial: Vec<Film>,
    /// Its report.json.
    pub report: Report,
}
