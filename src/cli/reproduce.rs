//! `parallax reproduce`: the paper's experiment on its scene, Table I beside the paper's.

use super::common::{parse_resolution, release_freed_memory_to_the_system, with_threads, Common};
use super::run_dir::relocate;
use clap::Args;
use glam::UVec2;
use parallax::display::pipeline;
use parallax::display::report::Report;
use parallax::scene::{self, LoadOptions};
use parallax::tools::progress;
use parallax::Result;
use std::path::{Path, PathBuf};

/// The paper's experiment on its own scene: Table I beside the paper's, for the `paper`
/// solver and for a second solver on the same films.
#[derive(Args)]
pub struct ReproduceArgs {
    /// Folder with killeroo-rgb.pbrt (and its geometry/killeroo.pbrt) and table1.json
    /// [default: the shipped scenes/killeroo].
    pub reference: Option<PathBuf>,
    /// Output folder.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Image resolution WxH (the paper: 800x600).
    #[arg(long, value_parser = parse_resolution, default_value = "800x600")]
    pub resolution: UVec2,
    /// The second solver, run on the same films after `paper`.
    #[arg(long, default_value = "fast")]
    pub solver: String,
    /// How the initial projector images are made: ray (rendered, the paper's) or
    /// prefiltered (computed from the ground truth; docs/display.md).
    #[arg(long, default_value = "ray", value_parser = super::display::parse_initial)]
    pub initial: pipeline::Initial,
    /// Also run the paper's solver from the prefiltered start on the same ground truth (into
    /// OUT/prefiltered) and add its table: one more pass, about 50 s at 800x600.
    #[arg(long)]
    pub compare_starts: bool,
    #[command(flatten)]
    pub common: Common,
}

impl ReproduceArgs {
    /// Runs the command.
    pub fn run(self) -> Result<()> {
        release_freed_memory_to_the_system();
        let Self {
            reference,
            output,
            resolution,
            solver,
            initial,
            compare_starts,
            common,
        } = self;
        if compare_starts && initial != pipeline::Initial::Ray {
            return Err(parallax::Error::msg(
                "--compare-starts: compares the prefiltered start with --initial ray, the default",
            ));
        }
        let reference = reference.unwrap_or_else(parallax::tools::reproduce::shipped_scene);
        let run = Run {
            solver: &solver,
            initial,
            compare_starts,
        };
        run_reproduce(&reference, &output, resolution, run, common)
    }
}

fn run_reproduce(
    reference: &Path,
    out: &Path,
    resolution: UVec2,
    run: Run,
    common: Common,
) -> Result<()> {
    let Run { solver, .. } = run;
    use parallax::tools::reproduce;
    parallax::optimizer::solver(solver, &parallax::optimizer::SolverOptions::default())?;
    parallax::render::output::check_dir(out)?;
    let table = reproduce::read_table(&reference.join("table1.json"))?;
    let (value, warnings) = reproduce::scene(reference, resolution.to_array())?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let pbrt = reference.join("killeroo-rgb.pbrt");
    let scene = scene::from_owned(value, reference, LoadOptions::default())
        .map_err(|e| e.in_file(&pbrt))?;
    let d = scene
        .display
        .as_ref()
        .expect("the reproduction has a display");
    let mut len = pipeline::progress_len(d, false, run.initial);
    if run.compare_starts {
        // The prefiltered start's rows, then its pass's.
        len += 2 * pipeline::stage_progress_len(d);
    }
    let bar = progress::bar(len, "reproduce", common.quiet);
    let second_dir = out.join("second");
    let (mut paper, mut second, third) = with_threads(common.threads, || {
        run_both(&scene, d, &pbrt, (out, &second_dir), run, &bar)
    })??;
    bar.finish_and_clear();
    second.reproduction = Some(reproduce::reproduction_json(&second, &table));
    second.write(&second_dir)?;
    paper.reproduction = Some(reproduce::reproduction_json(&paper, &table));
    paper.write(out)?;
    let mut md =
        String::from("# Reproduction of Table I (Doronin, Bregović, Gotchev, EUSIPCO 2020)\n");
    md += &reproduce::comparison(&paper, &table, "The authors' optimizer");
    let label = format!("The `{solver}` solver on the same films");
    md += &reproduce::comparison(&second, &table, &label);
    if let Some(mut third) = third {
        third.reproduction = Some(reproduce::reproduction_json(&third, &table));
        third.write(&out.join(PREFILTERED_DIR))?;
        let label = "The authors' optimizer from the prefiltered start";
        md += &reproduce::comparison(&third, &table, label);
    }
    let path = out.join("reproduce.md");
    parallax::core::files::write_text(&path, &md)?;
    println!("{md}");
    Ok(())
}

/// The reproduction's options for `solver` from `initial`.
fn options(solver: &str, initial: pipeline::Initial) -> pipeline::RunOptions {
    pipeline::RunOptions {
        initial,
        stage: parallax::optimizer::stage::StageOptions {
            solver: solver.to_string(),
            ..Default::default()
        },
        save: Vec::new(),
        ssim: parallax::render::metrics::SsimVariant::Wang,
        holdout: false,
        film_cache: true,
    }
}

/// What `reproduce` runs: the second solver, the start, and whether to compare starts.
#[derive(Clone, Copy)]
struct Run<'a> {
    solver: &'a str,
    initial: pipeline::Initial,
    compare_starts: bool,
}

/// Where `--compare-starts` writes the run from the prefiltered start.
const PREFILTERED_DIR: &str = "prefiltered";

/// Renders the films once, then runs `paper` (into `out`) and `solver` (into `second_dir`)
/// on them in one optimize-and-score pass: each pixel's problem is assembled once for both.
/// With `compare_starts`, then `paper` from the prefiltered start (its report not yet
/// written).
fn run_both(
    scene: &parallax::scene::Scene,
    d: &parallax::display::Display,
    pbrt: &Path,
    (out, second_dir): (&Path, &Path),
    run: Run,
    bar: &indicatif::ProgressBar,
) -> Result<(Report, Report, Option<Report>)> {
    let t = std::time::Instant::now();
    let Run {
        solver, initial, ..
    } = run;
    let (paper_opts, second_opts) = (options("paper", initial), options(solver, initial));
    // Both runs' kept snapshots and streaming buffers live through the shared pass.
    let both = [&paper_opts, &second_opts];
    pipeline::check_memory_for_rows(d, &both, d.screen.resolution.y)?;
    let films = pipeline::render(scene, d, pbrt, out, &paper_opts, bar)?;
    let relocated = |files: &[String]| -> Vec<String> {
        files.iter().map(|f| relocate(out, second_dir, f)).collect()
    };
    let second_inputs = pipeline::Inputs {
        initial: films.inputs.initial,
        scene: films.inputs.scene.clone(),
        spp: films.inputs.spp,
        gt_files: relocated(&films.inputs.gt_files),
        initial_files: relocated(&films.inputs.initial_files),
        timings: Default::default(),
        holdout: None,
    };
    // What the run from the prefiltered start says of its ground truth.
    let gt_inputs = (films.inputs.scene.clone(), films.inputs.spp);
    let gt_files = films.inputs.gt_files.clone();
    let runs = vec![
        pipeline::StageRun {
            inputs: films.inputs,
            out,
            opts: &paper_opts,
        },
        pipeline::StageRun {
            inputs: second_inputs,
            out: second_dir,
            opts: &second_opts,
        },
    ];
    let (gts, initial) = (&films.gts, &films.projectors);
    let mut reports = pipeline::optimize_and_report_all(d, gts, initial, runs, bar)?;
    let second = reports.pop().expect("two runs");
    let mut paper = reports.pop().expect("two runs");
    paper.skips.insert("cached_films".into(), films.cached);
    let total = t.elapsed().as_secs_f64();
    paper.timings_s.insert("total".into(), total);
    let third = match run.compare_starts {
        true => {
            let gt = (&films.gts[..], gt_inputs, &gt_files[..]);
            Some(from_prefiltered(d, gt, out, &paper_opts, bar)?)
        }
        false => None,
    };
    Ok((paper, second, third))
}

/// `paper` from the prefiltered start on the ground truth of `films`, into
/// OUT/[`PREFILTERED_DIR`]: its start saved there, the ground truth listed where it is.
fn from_prefiltered(
    d: &parallax::display::Display,
    (gts, (scene, spp), gt_files): (&[parallax::render::film::Film], (String, u32), &[String]),
    out: &Path,
    paper: &pipeline::RunOptions,
    bar: &indicatif::ProgressBar,
) -> Result<Report> {
    let t = std::time::Instant::now();
    let dir = out.join(PREFILTERED_DIR);
    let assembly = paper.stage.assembly;
    let start = parallax::optimizer::start::prefiltered(d, gts, assembly, bar);
    let paths = pipeline::save_start(&start, &dir)?;
    let mut timings = std::collections::BTreeMap::new();
    timings.insert("prefilter_projectors".into(), t.elapsed().as_secs_f64());
    let inputs = pipeline::Inputs {
        initial: pipeline::Initial::Prefiltered,
        scene,
        spp,
        gt_files: gt_files.iter().map(|f| relocate(out, &dir, f)).collect(),
        initial_files: paths,
        timings,
        holdout: None,
    };
    let opts = pipeline::RunOptions {
        initial: pipeline::Initial::Prefiltered,
        ..paper.clone()
    };
    let mut report = pipeline::optimize_and_report(d, gts, &start, inputs, &dir, &opts, bar)?;
    report
        .timings_s
        .insert("total".into(), t.elapsed().as_secs_f64());
    Ok(report)
}
