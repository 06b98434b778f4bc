//! The `parallax` command line.

use clap::builder::TypedValueParser as _;
use clap::{Args, Parser, Subcommand, ValueEnum};
use glam::UVec2;
use parallax::display::perceive::perceive;
use parallax::display::report::Report;
use parallax::display::{compare, pipeline};
use parallax::film::Film;
use parallax::scene::{self, LoadOptions};
use parallax::{progress, render, Error, Result};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "parallax",
    version,
    about = "A physically based renderer for light field displays"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Options every subcommand takes.
#[derive(Args, Clone, Copy)]
struct Common {
    /// Worker threads (default: all cores). Output does not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    /// No progress bar or summary.
    #[arg(long, short, global = true)]
    quiet: bool,
}

/// Work-saving skips, each exact (it changes no output) and switchable so that it can be
/// measured.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Skip {
    /// No shadow ray toward a light sample that cannot contribute (renderer).
    ShadowRays,
    /// No specular lobes in a scene without specular materials (renderer).
    Specular,
    /// No BVH for a scene without primitives (renderer).
    EmptyBvh,
    /// B holds only the band of projectors with a kept weight (optimizer).
    WeightBand,
    /// A channel whose problem and starts repeat an earlier channel's at the same pixel reuses
    /// its iterates (optimizer).
    RepeatedChannels,
    /// Films whose inputs have not changed are read back instead of rendered (display).
    FilmCache,
}

/// The skips a command turns off.
#[derive(Clone, Default)]
struct SkipArgs {
    no_skip: Vec<Skip>,
}

/// `--no-skip` for a command that has the skips `allowed`: its help and its errors list only
/// those names.
fn skip_parser(allowed: &'static [Skip]) -> impl clap::builder::TypedValueParser<Value = Skip> {
    let names = allowed
        .iter()
        .map(|s| s.to_possible_value().expect("not hidden"));
    clap::builder::PossibleValuesParser::new(names)
        .map(|name| Skip::from_str(&name, false).expect("one of the listed names"))
}

/// A command's `--no-skip` option over the skips in `$allowed`.
macro_rules! skip_option {
    ($name:ident, $allowed:expr) => {
        #[derive(Args, Clone, Default)]
        struct $name {
            /// Skips to switch off, comma-separated, to measure what they save.
            #[arg(long = "no-skip", value_delimiter = ',', value_parser = skip_parser(&$allowed))]
            no_skip: Vec<Skip>,
        }

        impl From<$name> for SkipArgs {
            fn from(a: $name) -> SkipArgs {
                SkipArgs { no_skip: a.no_skip }
            }
        }
    };
}

skip_option!(RenderSkipOption, RENDER_SKIPS);
skip_option!(DisplaySkipOption, DISPLAY_SKIPS);
skip_option!(OptimizeSkipOption, OPTIMIZE_SKIPS);

impl SkipArgs {
    fn on(&self, skip: Skip) -> bool {
        !self.no_skip.contains(&skip)
    }

    fn render(&self) -> parallax::world::RenderSkips {
        parallax::world::RenderSkips {
            shadow_rays: self.on(Skip::ShadowRays),
            specular: self.on(Skip::Specular),
            empty_bvh: self.on(Skip::EmptyBvh),
        }
    }
}

/// The renderer's skips (`render`, `compare`).
const RENDER_SKIPS: [Skip; 3] = [Skip::ShadowRays, Skip::Specular, Skip::EmptyBvh];
/// The optimizer's skips (`optimize`).
const OPTIMIZE_SKIPS: [Skip; 2] = [Skip::WeightBand, Skip::RepeatedChannels];
/// Every skip (`display` renders, optimizes and caches films).
const DISPLAY_SKIPS: [Skip; 6] = [
    Skip::ShadowRays,
    Skip::Specular,
    Skip::EmptyBvh,
    Skip::WeightBand,
    Skip::RepeatedChannels,
    Skip::FilmCache,
];

#[derive(Subcommand)]
enum Command {
    /// Render a scene (JSON, or pbrt-v3 .pbrt) to an EXR (linear) or PNG (sRGB) image.
    Render {
        /// The scene file.
        scene: PathBuf,
        /// Output image, .exr or .png (default: the scene's film.output, else SCENE_STEM.exr).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Samples per pixel (>= 1), replacing the scene's sampler.spp.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        spp: Option<u32>,
        /// Resolution WxH, replacing the scene's film.resolution.
        #[arg(long, value_parser = parse_resolution)]
        resolution: Option<UVec2>,
        #[command(flatten)]
        skips: RenderSkipOption,
        #[command(flatten)]
        common: Common,
    },
    /// Render a display scene's ground-truth views and initial projector images, simulate
    /// what every viewer perceives, and write DIR/report.json.
    Display {
        /// The scene file (with a `display` block).
        scene: PathBuf,
        /// Output folder.
        #[arg(short, long)]
        output: PathBuf,
        /// Image resolution WxH, replacing display.screen.resolution.
        #[arg(long, value_parser = parse_resolution)]
        resolution: Option<UVec2>,
        /// Samples per pixel (>= 1), replacing the scene's sampler.spp.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        spp: Option<u32>,
        #[command(flatten)]
        optimizer: OptimizerArgs,
        #[command(flatten)]
        skips: DisplaySkipOption,
        #[command(flatten)]
        common: Common,
    },
    /// Run the optimizer stage again on films a `display` run rendered, without re-rendering.
    Optimize {
        /// A folder written by `parallax display`.
        dir: PathBuf,
        /// Output folder (default: DIR itself).
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[command(flatten)]
        optimizer: OptimizerArgs,
        #[command(flatten)]
        skips: OptimizeSkipOption,
        #[command(flatten)]
        common: Common,
    },
    /// What a viewer anywhere in front of the screen perceives from a display run's images.
    Simulate {
        /// A folder written by `parallax display`.
        dir: PathBuf,
        /// Viewer position X,Y,Z in display space.
        #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
        viewer: [f64; 3],
        /// Which saved iteration of the projector images [default: the last saved].
        #[arg(long)]
        iteration: Option<u32>,
        /// Output image, .exr or .png.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// The pinhole view and the perceived display view from one position, side by side, with
    /// their difference and MSE/PSNR per channel.
    Compare {
        /// The scene file (with a `display` block).
        scene: PathBuf,
        /// Output folder.
        #[arg(short, long)]
        output: PathBuf,
        /// Viewer: X (the point of the viewer line with that x) or X,Y,Z, display space.
        #[arg(long, value_parser = parse_viewer, allow_hyphen_values = true)]
        viewer: Viewer,
        /// Image resolution WxH, replacing display.screen.resolution.
        #[arg(long, value_parser = parse_resolution)]
        resolution: Option<UVec2>,
        /// Samples per pixel (>= 1), replacing the scene's sampler.spp.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        spp: Option<u32>,
        /// A folder written by `parallax display` whose projector images the display shows
        /// [default: none; the ray-traced images are rendered here].
        #[arg(long)]
        run: Option<PathBuf>,
        /// Which saved iteration of --run's projector images [default: the last saved].
        #[arg(long, requires = "run")]
        iteration: Option<u32>,
        #[command(flatten)]
        skips: RenderSkipOption,
        #[command(flatten)]
        common: Common,
    },
    /// The paper's experiment on its own scene: Table I beside the paper's, for the `paper`
    /// solver and for a second solver on the same films.
    Reproduce {
        /// Folder with killeroo-rgb.pbrt (and its geometry/killeroo.pbrt) and table1.json
        /// [default: the shipped scenes/killeroo].
        reference: Option<PathBuf>,
        /// Output folder.
        #[arg(short, long)]
        output: PathBuf,
        /// Image resolution WxH (the paper: 800x600).
        #[arg(long, value_parser = parse_resolution, default_value = "800x600")]
        resolution: UVec2,
        /// The second solver, run on the same films after `paper`.
        #[arg(long, default_value = "fast")]
        solver: String,
        #[command(flatten)]
        common: Common,
    },
    /// Convert a pbrt-v3 scene to the equivalent JSON scene (meshes inline).
    Import {
        /// The .pbrt file.
        scene: PathBuf,
        /// The JSON scene to write.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Benchmarks: with no subcommand, the whole suite (plots and bench.md under -o DIR);
    /// each subcommand prints what it measured and how.
    #[command(args_conflicts_with_subcommands = true)]
    Bench {
        #[command(subcommand)]
        which: Option<BenchCommand>,
        /// Reduced sizes: the suite in a few minutes.
        #[arg(long)]
        quick: bool,
        /// Output folder of the suite.
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[command(flatten)]
        common: Common,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// One point of the suite's scaling benchmark (run by the suite in a child process):
    /// prints "seconds peak_kb".
    #[command(hide = true)]
    ScalePoint {
        /// Projectors.
        #[arg(long)]
        projectors: usize,
        /// Resolution WxH.
        #[arg(long, value_parser = parse_resolution)]
        resolution: UVec2,
    },
    /// Whitted render of a ~100k-triangle scene laid out like the paper's killeroo scene.
    Render {
        /// Resolution WxH.
        #[arg(long, value_parser = parse_resolution, default_value = "800x600")]
        resolution: UVec2,
        /// Samples per pixel (Halton).
        #[arg(long, default_value_t = 8)]
        spp: u32,
        /// Renders to time; the best is reported.
        #[arg(long, default_value_t = 3)]
        repeats: u32,
        /// Save the rendered image here (.exr or .png).
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[command(flatten)]
        common: Common,
    },
    /// ε = (L − L*)/L* against wall time for every solver, on a display run's films.
    Optimize {
        /// A folder written by `parallax display`.
        dir: PathBuf,
        /// Pixels sampled (whole rows, evenly strided).
        #[arg(long, default_value_t = 20000)]
        pixels: usize,
        /// Iteration counts measured.
        #[arg(long, value_delimiter = ',', default_value = "1,2,3,5,10,20,50,100")]
        iterations: Vec<u32>,
        #[command(flatten)]
        common: Common,
    },
}

fn parse_resolution(s: &str) -> std::result::Result<UVec2, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or("expected WxH, e.g. 800x600")?;
    let w: u32 = w.trim().parse().map_err(|_| format!("bad width \"{w}\""))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height \"{h}\""))?;
    if w == 0 || h == 0 {
        return Err("width and height must be > 0".into());
    }
    Ok(UVec2::new(w, h))
}

/// Options of the optimizer stage.
#[derive(Args, Clone)]
struct OptimizerArgs {
    /// Iterations of the solver (>= 1).
    #[arg(long, default_value_t = 100)]
    iterations: u32,
    /// Solver: paper (the authors' iteration), pgs, exact, or fast (= the recommended one).
    #[arg(long, default_value = "fast")]
    solver: String,
    /// Iterations at which metrics are reported.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3,5,10,20,50,100")]
    snapshots: Vec<u32>,
    /// Iterations whose projector images are written, besides 0 and the last.
    #[arg(long, value_delimiter = ',')]
    save: Vec<u32>,
    /// SSIM variant: wang (Wang et al. 2004, as scikit-image) or opencv (the authors').
    #[arg(long, default_value = "wang")]
    ssim: String,
    /// Projector weights below this are dropped from each viewer's row.
    #[arg(long, default_value_t = 1e-5)]
    threshold: f64,
    /// KKT tolerance at which early-stopping solvers stop.
    #[arg(long, default_value_t = 1e-7)]
    tolerance: f64,
    /// Stop each pixel channel once its objective is certified within this fraction of its
    /// optimum (fast only; 0: off, run to --tolerance).
    #[arg(long, default_value_t = 0.0)]
    gap: f64,
    /// Also score viewers halfway between the training viewers (display renders their ground
    /// truth; optimize reuses it when the run has it).
    #[arg(long)]
    holdout: bool,
    /// Pixels whose ground truth is the same for every viewer take their closed-form optimum
    /// without a solve: on or off (default: on for every solver but paper).
    #[arg(long, value_parser = parse_on_off)]
    skip_uniform: Option<bool>,
}

fn parse_on_off(s: &str) -> std::result::Result<bool, String> {
    match s {
        "on" => Ok(true),
        "off" => Ok(false),
        o => Err(format!("\"{o}\": expected on or off")),
    }
}

impl OptimizerArgs {
    fn to_options(&self, skips: &SkipArgs) -> Result<pipeline::RunOptions> {
        if self.iterations == 0 {
            return Err(Error::msg("--iterations must be >= 1"));
        }
        parallax::optimizer::solver(
            &self.solver,
            &parallax::optimizer::SolverOptions {
                tolerance: self.tolerance,
                gap: self.gap,
            },
        )?;
        let ssim = match self.ssim.as_str() {
            "wang" => parallax::metrics::SsimVariant::Wang,
            "opencv" => parallax::metrics::SsimVariant::OpenCv,
            o => {
                return Err(Error::msg(format!(
                    "--ssim: unknown \"{o}\"; valid: wang, opencv"
                )))
            }
        };
        if !(0.0..1.0).contains(&self.threshold) {
            return Err(Error::msg("--threshold must be in [0, 1)"));
        }
        if self.tolerance.is_nan() || self.tolerance <= 0.0 {
            return Err(Error::msg("--tolerance must be > 0"));
        }
        if !(0.0..1.0).contains(&self.gap) {
            return Err(Error::msg("--gap must be in [0, 1)"));
        }
        let name = parallax::optimizer::resolve_name(&self.solver);
        if self.gap > 0.0 && name != parallax::optimizer::FAST {
            return Err(Error::msg(format!(
                "--gap: solver \"{name}\" has no gap stop (only {} = fast has)",
                parallax::optimizer::FAST
            )));
        }
        Ok(pipeline::RunOptions {
            stage: parallax::optimizer::stage::StageOptions {
                solver: self.solver.clone(),
                iterations: self.iterations,
                snapshots: self.snapshots.clone(),
                assembly: parallax::optimizer::AssembleOptions {
                    threshold: self.threshold,
                    weight_band: skips.on(Skip::WeightBand),
                },
                tolerance: self.tolerance,
                gap: self.gap,
                skip_uniform: self.skip_uniform,
                skip_repeated: skips.on(Skip::RepeatedChannels),
                ..Default::default()
            },
            save: self.save.clone(),
            ssim,
            holdout: self.holdout,
            film_cache: skips.on(Skip::FilmCache),
        })
    }
}

/// A viewer given on the command line.
#[derive(Clone, Copy, Debug)]
enum Viewer {
    /// The point of the viewer line with this x.
    OnLine(f64),
    /// A point in display space.
    At([f64; 3]),
}

fn parse_point(s: &str) -> std::result::Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| format!("bad number \"{x}\""))
        })
        .collect::<std::result::Result<_, _>>()?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([x, y, z]),
        _ => Err("expected X,Y,Z (three finite numbers)".into()),
    }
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

fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(Error::msg("--threads must be > 0"));
        }
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| Error::msg(format!("cannot start threads: {e}")))?;
    Ok(pool.install(f))
}

fn run_render(
    scene_path: &Path,
    output: Option<PathBuf>,
    opts: LoadOptions,
    common: Common,
) -> Result<()> {
    let start = Instant::now();
    if let Some(out) = &output {
        parallax::output::check_image(out)?;
    }
    let scene = scene::load(scene_path, opts)?;
    let out = output.or_else(|| scene.output.clone()).unwrap_or_else(|| {
        PathBuf::from(scene_path.file_stem().unwrap_or_default()).with_extension("exr")
    });
    parallax::output::check_image(&out)?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let loaded = start.elapsed();
    let bar = progress::bar(render::tile_count(scene.resolution), "render", common.quiet);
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

fn run_bench_render(
    resolution: UVec2,
    spp: u32,
    repeats: u32,
    output: Option<PathBuf>,
    common: Common,
) -> Result<()> {
    if let Some(out) = &output {
        parallax::output::check_image(out)?;
    }
    if spp == 0 {
        return Err(Error::msg("--spp must be > 0"));
    }
    parallax::film::check_fits(resolution, "--resolution")?;
    let bar = progress::bar(
        render::tile_count(resolution) * repeats as u64,
        "bench",
        common.quiet,
    );
    let threads = common.threads.unwrap_or_else(rayon::current_num_threads);
    let r = with_threads(common.threads, || {
        parallax::bench::run(resolution, spp, repeats, &bar)
    })?;
    bar.finish_and_clear();
    println!("| triangles | resolution | spp | threads | build s | render s | camera rays/s |");
    println!("|---|---|---|---|---|---|---|");
    println!(
        "| {} | {}x{} | {spp} | {threads} | {:.3} | {:.3} | {:.2} M |",
        r.triangles,
        resolution.x,
        resolution.y,
        r.build_s,
        r.render_s,
        r.camera_rays_per_s / 1e6
    );
    if let Some(out) = output {
        r.film.save(&out)?;
    }
    Ok(())
}

fn load_display_scene(path: &Path, opts: LoadOptions) -> Result<scene::Scene> {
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

fn run_display(
    scene_path: &Path,
    out: &Path,
    opts: LoadOptions,
    optimizer: &OptimizerArgs,
    skips: &SkipArgs,
    common: Common,
) -> Result<()> {
    let run = optimizer.to_options(skips)?;
    parallax::output::check_dir(out)?;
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

fn print_summary(report: &Report, out: &Path, common: Common) {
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
        report.timings_s["total"],
        path.display()
    );
    let previews = ["gt", "perceived", "projectors"].map(|p| format!("preview_{p}.png"));
    eprintln!("previews: {} ({})", out.display(), previews.join(", "));
}

/// A report path as the new report in `out` should list it.
fn relocate(dir: &Path, out: &Path, file: &str) -> String {
    let full = dir.join(file);
    if dir == out {
        return file.to_string();
    }
    std::fs::canonicalize(&full)
        .unwrap_or(full)
        .display()
        .to_string()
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
        parallax::output::check_dir(out)?;
    }
    let t = Instant::now();
    let (d, gts, initial, old) = load_run(dir, Some(&run))?;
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
    let inputs = pipeline::Inputs {
        scene: old.scene.clone(),
        spp: old.spp,
        gt_files: relocated(&old.files.gt),
        initial_files: relocated(&old.files.projectors["0"]),
        timings,
        holdout: holdout.map(|films| (films, relocated(&old.files.holdout))),
    };
    let bar = progress::bar(
        pipeline::stage_progress_len(&d, run.holdout),
        "optimize",
        common.quiet,
    );
    let mut report = with_threads(common.threads, || {
        pipeline::optimize_and_report(&d, &gts, &initial, inputs, &out, &run, &bar)
    })??;
    bar.finish_and_clear();
    report
        .timings_s
        .insert("total".into(), t.elapsed().as_secs_f64());
    report.write(&out)?;
    print_summary(&report, &out, common);
    Ok(())
}

/// The projector image files of `iteration` of the run in `dir` (the last saved one if
/// `None`), and that iteration.
fn saved_iteration(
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

fn run_simulate(
    dir: &Path,
    viewer: [f64; 3],
    iteration: Option<u32>,
    out: &Path,
    common: Common,
) -> Result<()> {
    parallax::output::check_image(out)?;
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
            dir.join(format!("projectors/iter_{iteration:03}"))
                .display()
        );
    }
    Ok(())
}

fn run_compare(
    scene_path: &Path,
    out: &Path,
    viewer: Viewer,
    from_run: Option<(&Path, Option<u32>)>,
    opts: LoadOptions,
    common: Common,
) -> Result<()> {
    parallax::output::check_dir(out)?;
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

/// The display, ground truth, start and report of a run in `dir`; for a re-run with `run`,
/// its memory is checked before the films are read.
fn load_run(
    dir: &Path,
    run: Option<&pipeline::RunOptions>,
) -> Result<(parallax::display::Display, Vec<Film>, Vec<Film>, Report)> {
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
    Ok((d, gts, initial, report))
}

fn run_suite(quick: bool, output: Option<PathBuf>, common: Common) -> Result<()> {
    let out = output.ok_or_else(|| Error::msg("bench: -o DIR is required for the suite"))?;
    let exe = std::env::current_exe().map_err(|e| Error::msg(format!("bench: {e}")))?;
    let bar = progress::bar(5, "bench", common.quiet);
    with_threads(common.threads, || {
        parallax::suite::run(quick, &out, &exe, &bar)
    })??;
    bar.finish_and_clear();
    if !common.quiet {
        eprintln!("{}", out.join("bench.md").display());
    }
    Ok(())
}

fn run_bench_optimize(dir: &Path, pixels: usize, iterations: &[u32], common: Common) -> Result<()> {
    use parallax::optimizer::bench;
    let (d, gts, initial, _) = load_run(dir, None)?;
    let threads = common.threads.unwrap_or_else(rayon::current_num_threads);
    with_threads(common.threads, || -> Result<()> {
        let s = bench::sample(&d, &gts, &initial, pixels, Default::default());
        println!(
            "{} sampled pixels of {}×{}, {} projectors, {} viewers, {threads} threads; assembly {:.3}s, exact solve {:.3}s",
            s.len(), d.screen.resolution.x, d.screen.resolution.y, d.projectors.len(), d.viewers.len(), s.assembly_s, s.exact_s
        );
        println!(
            "{} of {} pixel channels have the same ground truth for every viewer.",
            s.uniform_count(),
            3 * s.len()
        );
        println!("\n| solver | skips | iterations | seconds | ε |\n|---|---|---|---|---|");
        let points = bench::measure_all(&s, iterations)?;
        for p in &points {
            println!(
                "| {} | {} | {} | {:.4} | {} |",
                bench::run_label(&p.solver, p.gap),
                p.skips.label(),
                p.iterations,
                p.seconds,
                bench::epsilon_text(p.epsilon)
            );
        }
        for (fast_skips, paper_skips) in bench::SPEED_UPS {
            match bench::speed_up(&points, fast_skips, paper_skips) {
                Some((paper, fast)) => println!(
                    "\n{}: {:.1}×",
                    bench::speed_up_text(paper, fast),
                    paper.seconds / fast.seconds
                ),
                None => println!(
                    "\n(no speed-up of `fast` (skips: {}) over `paper` (skips: {}): 100 paper \
                     iterations not measured or `fast` never reached ε ≤ 1e-3)",
                    fast_skips.label(),
                    paper_skips.label()
                ),
            }
        }
        Ok(())
    })?
}

fn run_reproduce(
    reference: &Path,
    out: &Path,
    resolution: UVec2,
    solver: &str,
    common: Common,
) -> Result<()> {
    use parallax::reproduce;
    parallax::optimizer::solver(solver, &parallax::optimizer::SolverOptions::default())?;
    parallax::output::check_dir(out)?;
    let table = reproduce::read_table(&reference.join("table1.json"))?;
    let (value, warnings) = reproduce::scene(reference, resolution.to_array())?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let pbrt = reference.join("killeroo-rgb.pbrt");
    let scene = scene::from_value(&value, reference, LoadOptions::default())
        .map_err(|e| e.in_file(&pbrt))?;
    let d = scene
        .display
        .as_ref()
        .expect("the reproduction has a display");
    let options = |name: &str| pipeline::RunOptions {
        stage: parallax::optimizer::stage::StageOptions {
            solver: name.to_string(),
            ..Default::default()
        },
        save: Vec::new(),
        ssim: parallax::metrics::SsimVariant::Wang,
        holdout: false,
        film_cache: true,
    };
    let bar = progress::bar(pipeline::progress_len(d, false), "reproduce", common.quiet);
    let paper = with_threads(common.threads, || {
        pipeline::run(&scene, d, &pbrt, out, &options("paper"), &bar)
    })??;
    bar.finish_and_clear();
    let (d2, gts, initial, _) = load_run(out, Some(&options(solver)))?;
    let second_dir = out.join("second");
    let inputs = pipeline::Inputs {
        scene: paper.scene.clone(),
        spp: paper.spp,
        gt_files: paper
            .files
            .gt
            .iter()
            .map(|f| relocate(out, &second_dir, f))
            .collect(),
        initial_files: paper.files.projectors["0"]
            .iter()
            .map(|f| relocate(out, &second_dir, f))
            .collect(),
        timings: Default::default(),
        holdout: None,
    };
    let bar = progress::bar(
        pipeline::stage_progress_len(&d2, false),
        "optimize",
        common.quiet,
    );
    let second = with_threads(common.threads, || {
        pipeline::optimize_and_report(
            &d2,
            &gts,
            &initial,
            inputs,
            &second_dir,
            &options(solver),
            &bar,
        )
    })??;
    bar.finish_and_clear();
    let mut second = second;
    second.reproduction = Some(reproduce::reproduction_json(&second, &table));
    second.write(&second_dir)?;
    let mut paper = paper;
    paper.reproduction = Some(reproduce::reproduction_json(&paper, &table));
    paper.write(out)?;
    let mut md =
        String::from("# Reproduction of Table I (Doronin, Bregović, Gotchev, EUSIPCO 2020)\n");
    md += &reproduce::comparison(&paper, &table, "The authors' optimizer");
    md += &reproduce::comparison(&second, &table, "The fast solver on the same films");
    let path = out.join("reproduce.md");
    parallax::film::write_atomically(&path, |tmp| {
        std::fs::write(tmp, &md).map_err(|e| Error::io(&path, e))
    })?;
    println!("{md}");
    Ok(())
}

fn run_import(scene: &Path, out: &Path, common: Common) -> Result<()> {
    parallax::output::check_file(out)?;
    let (value, warnings) = parallax::pbrt::to_json(scene)?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    // Check that the result loads before writing it (asset paths stay relative to the .pbrt).
    let base = scene.parent().unwrap_or(Path::new("."));
    scene::from_value(&value, base, LoadOptions::default()).map_err(|e| e.in_file(scene))?;
    let text = serde_json::to_string_pretty(&value).map_err(|e| Error::io(out, e))?;
    parallax::film::write_atomically(out, |tmp| {
        std::fs::write(tmp, text + "\n").map_err(|e| Error::io(out, e))
    })?;
    if !common.quiet {
        eprintln!("{}", out.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render {
            scene,
            output,
            spp,
            resolution,
            skips,
            common,
        } => {
            let skips = SkipArgs::from(skips);
            let opts = LoadOptions {
                spp,
                resolution,
                display_resolution: None,
                skips: skips.render(),
            };
            run_render(&scene, output, opts, common)
        }
        Command::Display {
            scene,
            output,
            resolution,
            spp,
            optimizer,
            skips,
            common,
        } => {
            let skips = SkipArgs::from(skips);
            let opts = LoadOptions {
                spp,
                resolution: None,
                display_resolution: resolution,
                skips: skips.render(),
            };
            run_display(&scene, &output, opts, &optimizer, &skips, common)
        }
        Command::Import {
            scene,
            output,
            common,
        } => run_import(&scene, &output, common),
        Command::Reproduce {
            reference,
            output,
            resolution,
            solver,
            common,
        } => {
            let reference = reference.unwrap_or_else(parallax::reproduce::shipped_scene);
            run_reproduce(&reference, &output, resolution, &solver, common)
        }
        Command::Optimize {
            dir,
            output,
            optimizer,
            skips,
            common,
        } => run_optimize(&dir, output, &optimizer, &skips.into(), common),
        Command::Simulate {
            dir,
            viewer,
            iteration,
            output,
            common,
        } => run_simulate(&dir, viewer, iteration, &output, common),
        Command::Compare {
            scene,
            output,
            viewer,
            resolution,
            spp,
            run,
            iteration,
            skips,
            common,
        } => {
            let opts = LoadOptions {
                spp,
                resolution: None,
                display_resolution: resolution,
                skips: SkipArgs::from(skips).render(),
            };
            let from_run = run.as_deref().map(|dir| (dir, iteration));
            run_compare(&scene, &output, viewer, from_run, opts, common)
        }
        Command::Bench {
            which: None,
            quick,
            output,
            common,
        } => run_suite(quick, output, common),
        Command::Bench {
            which:
                Some(BenchCommand::ScalePoint {
                    projectors,
                    resolution,
                }),
            ..
        } => parallax::suite::scale_point_here(projectors, resolution),
        Command::Bench {
            which:
                Some(BenchCommand::Render {
                    resolution,
                    spp,
                    repeats,
                    output,
                    common,
                }),
            ..
        } => run_bench_render(resolution, spp, repeats, output, common),
        Command::Bench {
            which:
                Some(BenchCommand::Optimize {
                    dir,
                    pixels,
                    iterations,
                    common,
                }),
            ..
        } => run_bench_optimize(&dir, pixels, &iterations, common),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
