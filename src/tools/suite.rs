//! `parallax bench [--quick] -o DIR`: the whole benchmark suite, written as PNG plots and
//! DIR/bench.md. Renderer error against time per sampler, time per image for both camera
//! kinds, solver excess ε against time, the uniform-pixel skip, scaling in projectors and
//! pixels (each scaling point in a child process, so that its peak memory is its own), and
//! the main job end to end (`reproduce` in a child, in DIR/pipeline_run, which is emptied
//! first so that no film comes from the cache).

use crate::core::error::{Error, Result};
use crate::display::pipeline::{self, RunOptions};
use crate::display::report::Report;
use crate::display::Display;
use crate::optimizer::stage::{self, StageOptions};
use crate::render::film::Film;
use crate::render::metrics::{mse, SsimVariant};
use crate::scene::{self, LoadOptions};
use crate::tools::optimizer_bench as obench;
use crate::tools::plot::{log_log, Axes, Series, PALETTE};
use glam::{UVec2, Vec3};
use indicatif::ProgressBar;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

mod skips;

/// Sizes of one suite run.
struct Sizes {
    sampler_res: UVec2,
    reference_spp: u32,
    display_res: UVec2,
    display_spp: u32,
    optimizer_pixels: usize,
    projector_res: UVec2,
    resolutions: Vec<UVec2>,
    /// Resolution of the main job's end-to-end run.
    pipeline_res: UVec2,
}

impl Sizes {
    fn new(quick: bool) -> Self {
        if quick {
            Sizes {
                sampler_res: UVec2::new(160, 120),
                reference_spp: 256,
                display_res: UVec2::new(200, 150),
                display_spp: 4,
                optimizer_pixels: 6000,
                projector_res: UVec2::new(80, 60),
                resolutions: vec![UVec2::new(160, 120), UVec2::new(320, 240)],
                pipeline_res: UVec2::new(100, 75),
            }
        } else {
            Sizes {
                sampler_res: UVec2::new(400, 300),
                reference_spp: 1024,
                display_res: UVec2::new(800, 600),
                display_spp: 8,
                optimizer_pixels: 20_000,
                projector_res: UVec2::new(320, 240),
                resolutions: vec![
                    UVec2::new(320, 240),
                    UVec2::new(640, 480),
                    UVec2::new(960, 540),
                    UVec2::new(1920, 1080),
                ],
                pipeline_res: UVec2::new(800, 600),
            }
        }
    }
}

/// Runs the suite into `out`; `exe` is the `parallax` binary that runs each scaling point
/// (`bench scale-point`) in a child process; `bar` shows the sections done.
pub fn run(quick: bool, out: &Path, exe: &Path, bar: &ProgressBar) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let sizes = Sizes::new(quick);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut md = String::new();
    let mode = if quick { "--quick" } else { "full" };
    let threads = rayon::current_num_threads();
    writeln!(
        md,
        "# Benchmarks\n\n`parallax bench {}-o {}` ({mode} sizes, {threads} threads). \
         Plots are log-log, one decade per grid line; the tick labels are powers of ten.\n",
        if quick { "--quick " } else { "" },
        out.display()
    )
    .ok();
    bar.set_length(7);
    samplers(&root.join("scenes/showcase.json"), &sizes, out, &mut md)?;
    bar.inc(1);
    integrators(&root.join("scenes/showcase.json"), &sizes, out, &mut md)?;
    bar.inc(1);
    let run_dir = out.join("display_run");
    let mut skip_rows = skips::renderer(&root, sizes.sampler_res)?;
    display_and_optimizer(
        &root.join("scenes/display_paper.json"),
        &sizes,
        &run_dir,
        out,
        (&mut md, &mut skip_rows),
    )?;
    bar.inc(2);
    skips::write(&skip_rows, &mut md);
    scaling(&sizes, exe, out, &mut md)?;
    bar.inc(2);
    let pipeline_dir = out.join("pipeline_run");
    if pipeline_dir.exists() {
        std::fs::remove_dir_all(&pipeline_dir).map_err(|e| Error::io(&pipeline_dir, e))?;
    }
    let threads = Some(threads);
    let measured = super::pipeline_bench::measure(exe, &pipeline_dir, sizes.pipeline_res, threads)?;
    md += &super::pipeline_bench::markdown(&measured, sizes.pipeline_res);
    bar.inc(1);
    let path = out.join("bench.md");
    crate::core::files::write_text(&path, &md)
}

/// Loads `path` with its sampler replaced by `sampler` at `spp`, at `res`.
fn load_with_sampler(path: &Path, sampler: &str, spp: u32, res: UVec2) -> Result<scene::Scene> {
    load_with(path, (sampler, spp), res, None)
}

/// Loads `path` with its sampler replaced by `sampler` at `spp`, at `res`, and its
/// integrator by `integrator` if given.
fn load_with(
    path: &Path,
    (sampler, spp): (&str, u32),
    res: UVec2,
    integrator: Option<&serde_json::Value>,
) -> Result<scene::Scene> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut value = scene::parse_json(&text).map_err(|e| e.in_file(path))?;
    value["sampler"] = serde_json::json!({ "type": sampler, "spp": spp });
    if let Some(i) = integrator {
        value["integrator"] = i.clone();
    }
    let base = path.parent().unwrap_or(Path::new("."));
    let opts = LoadOptions {
        resolution: Some(res),
        ..Default::default()
    };
    scene::from_owned(value, base, opts).map_err(|e| e.in_file(path))
}

fn timed_render(s: &scene::Scene) -> (Film, f64) {
    let t = Instant::now();
    let film = s.job().render(&ProgressBar::hidden());
    (film, t.elapsed().as_secs_f64())
}

fn mean_mse(a: &Film, b: &Film) -> f64 {
    let m = mse(a, b);
    (m.x + m.y + m.z) / 3.0
}

/// MSE against a high-spp reference, against wall time, for spp 1…64 and every sampler.
fn samplers(scene: &Path, z: &Sizes, out: &Path, md: &mut String) -> Result<()> {
    let res = z.sampler_res;
    let (reference, ref_s) = timed_render(&load_with_sampler(
        scene,
        "independent",
        z.reference_spp,
        res,
    )?);
    writeln!(
        md,
        "## Renderer: error against time\n\n`scenes/showcase.json` at {}×{}, Whitted; MSE \
         (mean of R, G, B) against an independent-sampler render at {} spp ({ref_s:.1} s). \
         Plot `samplers.png`: x = seconds, y = MSE.\n\n\
         | sampler (colour) | spp | seconds | camera rays/s | MSE |\n|---|---|---|---|---|",
        res.x, res.y, z.reference_spp
    )
    .ok();
    let mut series = Vec::new();
    for (k, name) in ["halton", "stratified", "independent"].iter().enumerate() {
        let mut points = Vec::new();
        for spp in [1u32, 2, 4, 8, 16, 32, 64] {
            let (film, secs) = timed_render(&load_with_sampler(scene, name, spp, res)?);
            let err = mean_mse(&film, &reference);
            let rays = (res.x * res.y * spp) as f64 / secs;
            writeln!(
                md,
                "| {name} ({}) | {spp} | {secs:.3} | {:.2} M | {err:.3e} |",
                PALETTE[k].1,
                rays / 1e6
            )
            .ok();
            points.push((secs, err));
        }
        series.push(Series {
            name: name.to_string(),
            points,
            color: PALETTE[k].0,
        });
    }
    let axes = Axes {
        title: "Renderer: MSE against time per sampler",
        x: "seconds",
        y: "MSE against the reference",
    };
    log_log(&axes, &series, &out.join("samplers.png"))?;
    md.push_str("\n![MSE against seconds per sampler](samplers.png)\n\n");
    Ok(())
}

/// MSE against time for spp 1…64 of each integrator, Whitted and path, each against its own
/// high-spp render (they converge to different images: Whitted has no indirect light), one
/// plot each.
fn integrators(scene: &Path, z: &Sizes, out: &Path, md: &mut String) -> Result<()> {
    let res = z.sampler_res;
    writeln!(
        md,
        "## Integrators: error against time\n\n`scenes/showcase.json` at {}×{}, Halton; each \
         integrator's MSE (mean of R, G, B) against its own render at {} spp. Plots \
         `integrator_whitted.png` and `integrator_path.png`: x = seconds, y = MSE.\n\n\
         | integrator | spp | seconds | MSE |\n|---|---|---|---|",
        res.x, res.y, z.reference_spp
    )
    .ok();
    let kinds = [
        (
            "whitted",
            serde_json::json!({"type": "whitted", "max_depth": 5}),
        ),
        ("path", serde_json::json!({"type": "path", "max_depth": 5})),
    ];
    for (k, (name, integrator)) in kinds.iter().enumerate() {
        let load = |spp| load_with(scene, ("halton", spp), res, Some(integrator));
        let (reference, ref_s) = timed_render(&load(z.reference_spp)?);
        let mut points = Vec::new();
        for spp in [1u32, 2, 4, 8, 16, 32, 64] {
            let (film, secs) = timed_render(&load(spp)?);
            let err = mean_mse(&film, &reference);
            writeln!(md, "| {name} | {spp} | {secs:.3} | {err:.3e} |").ok();
            points.push((secs, err));
        }
        writeln!(
            md,
            "| {name} (reference) | {} | {ref_s:.1} | |",
            z.reference_spp
        )
        .ok();
        let series = [Series {
            name: name.to_string(),
            points,
            color: PALETTE[k].0,
        }];
        let title = format!("{name}: MSE against time, 1-64 spp");
        let axes = Axes {
            title: &title,
            x: "seconds",
            y: "MSE against its own reference",
        };
        let file = format!("integrator_{name}.png");
        log_log(&axes, &series, &out.join(&file))?;
        writeln!(md, "\n![{name}: MSE against seconds]({file})\n").ok();
    }
    Ok(())
}

/// Renders the paper-like display scene, reports time per image of each camera kind, then
/// measures every solver's ε against time and the uniform-pixel skip on its films.
fn display_and_optimizer(
    scene_path: &Path,
    z: &Sizes,
    run_dir: &Path,
    out: &Path,
    (md, rows): (&mut String, &mut Vec<skips::Row>),
) -> Result<()> {
    let opts = LoadOptions {
        spp: Some(z.display_spp),
        display_resolution: Some(z.display_res),
        ..Default::default()
    };
    let scene = scene::load(scene_path, opts)?;
    let d = scene
        .display
        .as_ref()
        .ok_or_else(|| Error::msg(format!("{}: no display block", scene_path.display())))?;
    let run = RunOptions {
        initial: Default::default(),
        stage: StageOptions {
            iterations: 1,
            snapshots: vec![0, 1],
            ..Default::default()
        },
        save: Vec::new(),
        ssim: SsimVariant::Wang,
        holdout: false,
        // Timed renders: never read back.
        film_cache: false,
    };
    let report = pipeline::run(&scene, d, scene_path, run_dir, &run, &ProgressBar::hidden())?;
    rows.push(film_cache(&scene, scene_path, run_dir, run, &report)?);
    let t = &report.timings_s;
    let per = |key: &str, n: usize| t.get(key).copied().unwrap_or(f64::NAN) / n as f64;
    writeln!(
        md,
        "## Time per image\n\n`scenes/display_paper.json` at {}×{}, Halton {} spp, Whitted.\n\n\
         | camera | images | seconds per image |\n|---|---|---|\n\
         | viewer (ground truth, off-axis pinhole) | {} | {:.3} |\n\
         | display (projector image) | {} | {:.3} |\n",
        z.display_res.x,
        z.display_res.y,
        z.display_spp,
        d.viewers.len(),
        per("render_gt", d.viewers.len()),
        d.projector_count(),
        per("render_projectors", d.projector_count()),
    )
    .ok();
    let gts = report.load_films(run_dir, &report.files.gt)?;
    let initial = report.load_films(run_dir, &report.files.projectors["0"])?;
    starts(d, &gts, &initial, out, md)?;
    optimizer(d, &gts, &initial, z.optimizer_pixels, out, md, rows)
}

/// The `paper` solver's MSE against iterations from the ray-traced start `ray` and from the
/// prefiltered start computed from `gts`, in one plot.
fn starts(d: &Display, gts: &[Film], ray: &[Film], out: &Path, md: &mut String) -> Result<()> {
    use crate::display::evaluate::ScoreSet;
    let hidden = ProgressBar::hidden();
    let opts = StageOptions {
        solver: "paper".into(),
        ..Default::default()
    };
    let t = Instant::now();
    let prefiltered = crate::optimizer::start::prefiltered(d, gts, opts.assembly, &hidden);
    let prefilter_s = t.elapsed().as_secs_f64();
    let set = ScoreSet {
        viewers: &d.viewers,
        weights: &d.viewer_weights,
        gts,
        training: true,
    };
    writeln!(
        md,
        "## Starts: MSE against iterations\n\n`scenes/display_paper.json` as above, the \
         `paper` solver from the ray-traced start and from the prefiltered one (computed in \
         {prefilter_s:.2} s). Plot `starts.png`: x = iteration + 1, y = MSE (mean of R, G, \
         B).\n\n| iteration | ray MSE | prefiltered MSE |\n|---|---|---|"
    )
    .ok();
    let mut series = Vec::new();
    let mut columns = Vec::new();
    for (k, (name, start)) in [("ray", ray), ("prefiltered", &prefiltered[..])]
        .iter()
        .enumerate()
    {
        let runs = std::slice::from_ref(&opts);
        let sets = std::slice::from_ref(&set);
        let stage = stage::run_scored(d, gts, start, runs, sets, SsimVariant::Wang, &hidden)?;
        let points: Vec<(f64, f64)> = (stage[0].snapshots.iter().zip(&stage[0].scores[0]))
            .map(|(&it, s)| (it as f64 + 1.0, s.mse.element_sum() / 3.0))
            .collect();
        columns.push(points.clone());
        series.push(Series {
            name: name.to_string(),
            points,
            color: PALETTE[k].0,
        });
    }
    for (r, p) in columns[0].iter().zip(&columns[1]) {
        writeln!(md, "| {} | {:.4e} | {:.4e} |", r.0 - 1.0, r.1, p.1).ok();
    }
    let axes = Axes {
        title: "The paper's solver from each start: MSE against iterations",
        x: "iteration + 1",
        y: "MSE (mean of R, G, B)",
    };
    log_log(&axes, &series, &out.join("starts.png"))?;
    md.push_str("\n![MSE against iterations from each start](starts.png)\n\n");
    Ok(())
}

/// The film cache measured: the same run again into the same folder with the cache on. Its
/// change is the largest difference of the iteration-0 MSE.
fn film_cache(
    scene: &scene::Scene,
    scene_path: &Path,
    run_dir: &Path,
    mut run: RunOptions,
    first: &Report,
) -> Result<skips::Row> {
    let d = scene.display.as_ref().expect("a display scene");
    run.film_cache = true;
    let again = pipeline::run(scene, d, scene_path, run_dir, &run, &ProgressBar::hidden())?;
    let render_s = |r: &Report| r.timings_s["render_gt"] + r.timings_s["render_projectors"];
    let change = (0..3)
        .map(|c| (first.iterations[0].mse[c] - again.iterations[0].mse[c]).abs())
        .fold(0.0, f64::max);
    Ok(skips::Row {
        skip: "film-cache",
        case: format!(
            "the display run above: its {} films rendered, then read back",
            d.viewers.len() + d.projector_count()
        ),
        on_s: render_s(&again),
        off_s: render_s(first),
        change,
    })
}

fn optimizer(
    d: &Display,
    gts: &[Film],
    initial: &[Film],
    pixels: usize,
    out: &Path,
    md: &mut String,
    rows: &mut Vec<skips::Row>,
) -> Result<()> {
    let s = obench::sample(d, gts, initial, pixels, Default::default());
    writeln!(
        md,
        "## Optimizer: ε = (L − L*)/L* against time\n\n{} pixels (whole rows) of the run above, \
         solver time only (the best of 3 runs, in rounds over all points), from the \
         ray-traced start; L* from `exact`. {} of {} pixel channels have the same ground \
         truth for every viewer. Plot `optimizer.png`: x = seconds, y = ε.\n\n\
         | solver (colour) | skips | iterations | seconds | ε |\n|---|---|---|---|---|",
        s.len(),
        s.uniform_count(),
        3 * s.len()
    )
    .ok();
    let points = obench::measure_all(&s, &[1, 2, 3, 5, 10, 20, 50, 100])?;
    let mut series = Vec::new();
    for (k, &(name, skips, gap)) in obench::RUNS.iter().enumerate() {
        let name = crate::optimizer::resolve_name(name);
        let label = obench::run_label(name, gap);
        let mut line = Vec::new();
        for p in (points.iter()).filter(|p| p.solver == name && p.skips == skips && p.gap == gap) {
            writeln!(
                md,
                "| {label} ({}) | {} | {} | {:.4} | {} |",
                PALETTE[k].1,
                skips.label(),
                p.iterations,
                p.seconds,
                obench::epsilon_text(p.epsilon)
            )
            .ok();
            line.push((p.seconds, p.epsilon.max(1e-16)));
        }
        series.push(Series {
            name: format!("{label} ({})", skips.label()),
            points: line,
            color: PALETTE[k].0,
        });
    }
    // The reference itself: ε = 0 by definition, so it is a row, not a point of the plot.
    writeln!(
        md,
        "| exact (not plotted) | none | to the optimum | {:.4} | 0 |",
        s.exact_s
    )
    .ok();
    let axes = Axes {
        title: "Optimizer: excess over the optimum against time",
        x: "seconds",
        y: "ε = (L − L*) / L*",
    };
    log_log(&axes, &series, &out.join("optimizer.png"))?;
    md.push_str("\n![ε against seconds per solver](optimizer.png)\n\n");
    for (fast_skips, paper_skips) in obench::SPEED_UPS {
        if let Some((paper, fast)) = obench::speed_up(&points, fast_skips, paper_skips) {
            let text = obench::speed_up_text(paper, fast);
            let ratio = paper.seconds / fast.seconds;
            writeln!(md, "The {text}: **{ratio:.1}×**.\n").ok();
        }
    }
    let at_100 = |name: &str, skips| {
        points
            .iter()
            .find(|p| p.solver == name && p.skips == skips && p.gap == 0.0 && p.iterations == 100)
    };
    let fast_all = at_100(crate::optimizer::FAST, obench::SolveSkips::ALL);
    // The uniform skip alone: `fast` with both skips against `fast` with only the other.
    let fast_repeated = obench::measure(
        &s,
        obench::Run::new("fast", obench::SolveSkips::REPEATED, 100),
    )?;
    // A solve skip's row: the same solver and iterations with the skip on and off.
    let solve_row = |skip, name: &str, on: &obench::Point, off: &obench::Point| skips::Row {
        skip,
        case: format!("`{name}`, 100 iterations, on the {} pixels above", s.len()),
        on_s: on.seconds,
        off_s: off.seconds,
        change: (on.objective - off.objective).abs() / off.objective,
    };
    if let Some(on) = fast_all {
        rows.push(solve_row(
            "uniform (--skip-uniform)",
            "fast",
            on,
            &fast_repeated,
        ));
    }
    // `paper` with the repeated-channel skip alone: each exact skip against the other.
    let paper_repeated = obench::measure(
        &s,
        obench::Run::new("paper", obench::SolveSkips::REPEATED, 100),
    )?;
    let (paper_exact, paper_none) = (
        at_100("paper", obench::SolveSkips::EXACT),
        at_100("paper", obench::SolveSkips::NONE),
    );
    if let Some(off) = paper_none {
        rows.push(solve_row(
            "repeated-channels",
            "paper",
            &paper_repeated,
            off,
        ));
    }
    if let Some(on) = paper_exact {
        rows.push(solve_row("fixed-points", "paper", on, &paper_repeated));
    }
    // The weight band off: the same pixels assembled as full matrices, then `fast` as above.
    let full = crate::optimizer::AssembleOptions {
        weight_band: false,
        ..Default::default()
    };
    let off = obench::sample(d, gts, initial, pixels, full);
    let off_fast = obench::measure(&off, obench::Run::new("fast", obench::SolveSkips::ALL, 100))?;
    if let Some(on_fast) = fast_all {
        rows.push(skips::Row {
            skip: "weight-band",
            case: format!(
                "assembly and `fast` to tolerance on the {} pixels above",
                s.len()
            ),
            on_s: s.assembly_s + on_fast.seconds,
            off_s: off.assembly_s + off_fast.seconds,
            change: (on_fast.objective - off_fast.objective).abs() / off_fast.objective,
        });
    }
    Ok(())
}

/// Seconds and peak memory of one scaling point, from a child process.
fn scale_point(exe: &Path, projectors: usize, res: UVec2) -> Result<(f64, u64)> {
    let out = std::process::Command::new(exe)
        .args([
            "bench",
            "scale-point",
            "--projectors",
            &projectors.to_string(),
        ])
        .args(["--resolution", &format!("{}x{}", res.x, res.y)])
        .output()
        .map_err(|e| Error::msg(format!("bench scale-point: {e}")))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let fields: Vec<&str> = text.split_whitespace().collect();
    match (out.status.success(), fields.as_slice()) {
        (true, [s, kb]) => Ok((s.parse().unwrap_or(f64::NAN), kb.parse().unwrap_or(0))),
        _ => Err(Error::msg(format!(
            "bench scale-point {projectors} {}x{}: {}",
            res.x,
            res.y,
            String::from_utf8_lossy(&out.stderr).trim()
        ))),
    }
}

fn scaling(z: &Sizes, exe: &Path, out: &Path, md: &mut String) -> Result<()> {
    writeln!(
        md,
        "## Scaling\n\nThe optimizer stage (assembly, `fast` for 5 iterations, snapshots 0 and 5, \
         exact optimum on ≤ 20,000 pixels) on synthetic ground truth for 101 viewers, each point \
         a child process (`parallax bench scale-point`); projectors keep the paper's pitch (50 \
         units) and the diffuser its width, so each viewer sees as many projectors at every \
         count. Peak memory is the child's peak resident set.\n\n\
         | projectors | resolution | seconds | µs per pixel·projector | peak MB |\n|---|---|---|---|---|"
    )
    .ok();
    let mut by_proj = Vec::new();
    for m in [41usize, 81, 161, 301] {
        let (s, kb) = scale_point(exe, m, z.projector_res)?;
        let px = (z.projector_res.x * z.projector_res.y) as f64;
        writeln!(
            md,
            "| {m} | {}×{} | {s:.2} | {:.3} | {} |",
            z.projector_res.x,
            z.projector_res.y,
            s * 1e6 / (px * m as f64),
            kb / 1024
        )
        .ok();
        by_proj.push((m as f64, s));
    }
    let mut by_res = Vec::new();
    for &r in &z.resolutions {
        let (s, kb) = scale_point(exe, 41, r)?;
        let px = (r.x * r.y) as f64;
        writeln!(
            md,
            "| 41 | {}×{} | {s:.2} | {:.3} | {} |",
            r.x,
            r.y,
            s * 1e6 / (px * 41.0),
            kb / 1024
        )
        .ok();
        by_res.push((px, s));
    }
    let seconds = |name: &str, points| Series {
        name: name.to_string(),
        points,
        color: PALETTE[0].0,
    };
    log_log(
        &Axes {
            title: "Display pipeline: time against projectors",
            x: "projectors",
            y: "seconds",
        },
        &[seconds("101 viewers", by_proj)],
        &out.join("scaling_projectors.png"),
    )?;
    log_log(
        &Axes {
            title: "Display pipeline: time against resolution",
            x: "pixels",
            y: "seconds",
        },
        &[seconds("41 projectors, 101 viewers", by_res)],
        &out.join("scaling_resolution.png"),
    )?;
    md.push_str(
        "\nConstant µs per pixel·projector means linear cost. `scaling_projectors.png`: x = \
         projectors, y = seconds; `scaling_resolution.png`: x = pixels, y = seconds.\n\n\
         ![seconds against projectors](scaling_projectors.png) ![seconds against pixels](scaling_resolution.png)\n",
    );
    Ok(())
}

/// Bytes the scaling point needs: films of the viewers, two snapshot sets of projectors.
pub fn scale_point_bytes(projectors: usize, res: UVec2) -> u128 {
    let px = res.x as u128 * res.y as u128;
    (101 + 3 * projectors as u128) * px * std::mem::size_of::<Vec3>() as u128
}

/// One scaling point, in this process: prints "seconds peak_kb".
pub fn scale_point_here(projectors: usize, res: UVec2) -> Result<()> {
    let need = scale_point_bytes(projectors, res);
    if let Some(avail) = available_bytes() {
        if need > avail as u128 {
            return Err(Error::msg(format!(
                "{projectors} projectors at {}×{} need about {} MB of films; {} MB are available",
                res.x,
                res.y,
                need >> 20,
                avail >> 20
            )));
        }
    }
    let half = 25.0 * (projectors - 1) as f64;
    let json = format!(
        r#"{{ "display": {{
        "screen": {{"size": [400, 300], "resolution": [{}, {}]}},
        "projectors": {{"count": {projectors}, "first": [{}, 0, -400], "last": [{half}, 0, -400]}},
        "observers": {{"count": 101, "first": [-500, 0, 400], "last": [500, 0, 400]}},
        "diffuser": {{"sigma_rho": 0.15811388, "sigma_eta": null, "angle": "tan", "model": "conical"}} }} }}"#,
        res.x, res.y, -half
    );
    let d = scene::from_str(&json, Path::new("."), LoadOptions::default())?
        .display
        .expect("a display block");
    // Ground truth with edges and parallax: stripes that shift with the viewer.
    let gts: Vec<Film> = (0..d.viewers.len())
        .map(|k| synthetic(res, k as f32 * 0.7))
        .collect();
    let initial: Vec<Film> = (0..d.projector_count())
        .map(|k| synthetic(res, k as f32))
        .collect();
    let opts = StageOptions {
        iterations: 5,
        snapshots: vec![0, 5],
        ..Default::default()
    };
    let t = Instant::now();
    let out = stage::run(&d, &gts, &initial, &opts, &ProgressBar::hidden())?;
    let secs = t.elapsed().as_secs_f64();
    drop(out);
    println!("{secs} {}", peak_kb().unwrap_or(0));
    Ok(())
}

fn synthetic(res: UVec2, shift: f32) -> Film {
    let mut f = Film::new(res);
    for y in 0..res.y {
        for x in 0..res.x {
            let u = (x as f32 + shift) / res.x as f32;
            let v = y as f32 / res.y as f32;
            let stripe = if (u * 12.0).fract() < 0.5 { 0.8 } else { 0.2 };
            f.pixels[(y * res.x + x) as usize] = Vec3::new(stripe, v, 0.5);
        }
    }
    f
}

fn status_kb(file: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(file).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// This process's peak resident set, KB (Linux).
fn peak_kb() -> Option<u64> {
    status_kb("/proc/self/status", "VmHWM:")
}

/// Memory available to a new allocation, bytes (Linux).
fn available_bytes() -> Option<u64> {
    status_kb("/proc/meminfo", "MemAvailable:").map(|kb| kb * 1024)
}
