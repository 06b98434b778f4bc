//! `parallax display`: with one loaded scene and one BVH, render the initial projector images
//! (display cameras) and every viewer's ground truth (viewer cameras), simulate what each
//! viewer perceives, and write the images, previews and report.json.

use super::cameras::{viewer_camera, DisplayCamera};
use super::evaluate::ScoreSet;
use super::perceive::perceive;
use super::report::{DisplayJson, Files, HoldoutMetrics, IterationMetrics, OptimumJson, Report};
use super::Display;
use crate::core::error::{Error, Result};
use crate::optimizer::stage::{self, StageOptions};
use crate::render::camera::Camera;
use crate::render::film::Film;
use crate::render::metrics::SsimVariant;
use crate::render::sample_table;
use crate::render::sampler::Sampler;
use crate::render::tile_count;
use crate::scene::Scene;
use glam::UVec2;
use indicatif::ProgressBar;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;
use std::time::Instant;

/// Relative path of ground-truth view `k`.
pub fn gt_path(k: usize) -> String {
    format!("gt/view_{k:03}.exr")
}

/// Relative path of the folder of the projector images of `iteration`.
pub fn projector_dir(iteration: u32) -> String {
    format!("projectors/iter_{iteration:03}")
}

/// Relative path of projector `i`'s image at `iteration`.
pub fn projector_path(iteration: u32, i: usize) -> String {
    format!("{}/proj_{i:03}.exr", projector_dir(iteration))
}

/// Progress steps of a whole display run: render tiles, then optimizer rows
/// ([`stage_progress_len`]).
pub fn progress_len(d: &Display, holdout: bool, initial: Initial) -> u64 {
    let held = if holdout { d.viewers.len() - 1 } else { 0 };
    let (projectors, start_rows) = match initial {
        Initial::Ray => (d.projectors.len(), 0),
        Initial::Prefiltered => (0, d.screen.resolution.y as u64),
    };
    let views = d.viewers.len() + projectors + held;
    views as u64 * tile_count(d.screen.resolution) + start_rows + stage_progress_len(d)
}

/// Progress steps of the optimizer stage, which scores as it solves: one per row.
pub fn stage_progress_len(d: &Display) -> u64 {
    d.screen.resolution.y as u64
}

/// Errors, before any work, when what a whole display run holds at once would not fit in
/// half of this machine's memory: every view (ground truth, held-out), the projector images
/// of the start and of every snapshot the stage keeps, and the stage's streaming buffers.
pub fn check_memory(d: &Display, opts: &RunOptions) -> Result<()> {
    check_memory_for_rows(d, &[opts], d.screen.resolution.y)
}

/// [`check_memory`] for the runs `runs` sharing one pass (their kept snapshots and streaming
/// buffers add up; the views are the first's), holding `rows` rows of each image (all, or an
/// optimize shard's).
pub fn check_memory_for_rows(d: &Display, runs: &[&RunOptions], rows: u32) -> Result<()> {
    let first = runs.first().ok_or_else(|| Error::msg("no stage run"))?;
    let held = if first.holdout {
        d.viewers.len() - 1
    } else {
        0
    };
    let views = d.viewers.len() + held;
    let sizes: Vec<(usize, usize)> = (runs.iter())
        .map(|opts| {
            let snapshots = stage::snapshot_list(&opts.stage);
            (snapshots.len(), kept_snapshots(opts, &snapshots).len())
        })
        .collect();
    let kept: usize = sizes.iter().map(|&(_, kept)| kept).sum();
    let stream = stage::stream_bytes(d, &sizes, views);
    let films = (views + d.projectors.len() * (1 + kept)) as u64;
    let pixels = d.screen.resolution.x as u64 * rows as u64;
    let film_bytes = films
        .saturating_mul(pixels)
        .saturating_mul(std::mem::size_of::<glam::Vec3>() as u64);
    let need = film_bytes.saturating_add(stream);
    let limit = crate::render::film::machine_memory() / 2;
    if need <= limit {
        return Ok(());
    }
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    Err(Error::at(
        "display",
        format!(
            "this run holds {films} images of {}×{} ({views} views, {} projectors × {} kept \
             snapshots and the start) and {:.1} GiB of streaming buffers: {:.1} GiB, over the \
             limit of {:.1} GiB (half of this machine's memory); lower --resolution, or --save \
             fewer iterations",
            d.screen.resolution.x,
            rows,
            d.projectors.len(),
            kept,
            gib(stream),
            gib(need),
            gib(limit)
        ),
    ))
}

/// The snapshots whose projector films a run keeps: those `--save` names, and the last.
fn kept_snapshots(opts: &RunOptions, snapshots: &[u32]) -> Vec<u32> {
    let last = opts.stage.iterations;
    let wanted = |s: &u32| *s == last || opts.save.contains(s);
    snapshots.iter().copied().filter(wanted).collect()
}

/// The scene's sampler for `films` films of `resolution`, tabulated where that skip is on.
pub(crate) fn film_sampler(scene: &Scene, resolution: UVec2, films: usize) -> Box<dyn Sampler> {
    let sampler = scene.sampler_for(resolution);
    if scene.skips().sample_table {
        sample_table::for_films(sampler, resolution, films)
    } else {
        sampler
    }
}

/// What every film of one display run is rendered with, and where it is written.
struct FilmJob<'a> {
    scene: &'a Scene,
    d: &'a Display,
    /// Made at the first film rendered (none is if the cache has them all).
    sampler: OnceLock<Box<dyn Sampler>>,
    /// Films this job may render.
    films: usize,
    out: &'a Path,
    /// Read back films whose cache key matches instead of rendering them.
    cache: bool,
}

impl FilmJob<'_> {
    fn sampler(&self) -> &dyn Sampler {
        let res = self.d.screen.resolution;
        let make = || film_sampler(self.scene, res, self.films);
        self.sampler.get_or_init(make).as_ref()
    }

    /// The film at `path` (relative to `out`) through `camera`: read back from the cache if
    /// it is there with its key (with the cache on), else rendered.
    fn film(&self, camera: &dyn Camera, path: &str, bar: &ProgressBar) -> Fetched {
        let res = self.d.screen.resolution;
        let key = super::cache::film_key(self.scene, path);
        if let (true, Some(key)) = (self.cache, &key) {
            let full = self.out.join(path);
            if let Some(f) = Film::read_keyed(&full, key).filter(|f| f.resolution == res) {
                bar.inc(tile_count(res));
                return Fetched::Cached(f);
            }
        }
        let f = self.scene.job_with(camera, self.sampler(), res).render(bar);
        Fetched::Rendered(f, key)
    }

    /// Films of one kind, their paths, and how many came from the cache. Each rendered film
    /// is saved (with its cache key) on a writer thread while the next one renders.
    fn films<'c>(
        &self,
        cameras: impl Iterator<Item = (String, Box<dyn Camera + 'c>)>,
        bar: &ProgressBar,
    ) -> Result<(Vec<Film>, Vec<String>, u64)> {
        let (mut films, mut paths, mut cached) = (Vec::new(), Vec::new(), 0);
        std::thread::scope(|scope| {
            let (to_writer, queue) = std::sync::mpsc::sync_channel::<SaveJob>(1);
            let writer = scope.spawn(move || queue.into_iter().try_for_each(SaveJob::save));
            for (path, camera) in cameras {
                let f = match self.film(camera.as_ref(), &path, bar) {
                    Fetched::Cached(f) => {
                        cached += 1;
                        f
                    }
                    Fetched::Rendered(f, key) => {
                        let job = SaveJob {
                            film: f.clone(),
                            path: self.out.join(&path),
                            key,
                        };
                        // A closed queue: the writer stopped on an error, returned below.
                        if to_writer.send(job).is_err() {
                            break;
                        }
                        f
                    }
                };
                films.push(f);
                paths.push(path);
            }
            drop(to_writer);
            writer.join().expect("the film writer does not panic")
        })?;
        Ok((films, paths, cached))
    }
}

/// A film of a display run, and where it came from.
enum Fetched {
    /// Read back from the film cache.
    Cached(Film),
    /// Rendered, with its cache key if it has one (to save it under).
    Rendered(Film, Option<String>),
}

/// A rendered film to save, with its cache key if it has one.
struct SaveJob {
    film: Film,
    path: std::path::PathBuf,
    key: Option<String>,
}

impl SaveJob {
    fn save(self) -> Result<()> {
        match &self.key {
            Some(key) => self.film.save_keyed(&self.path, key),
            None => self.film.save(&self.path),
        }
    }
}

/// Up to five evenly spaced entries of `items`.
/// Up to five evenly spaced indices of `n` things, first and last included.
fn pick(n: usize) -> Vec<usize> {
    let k = n.min(5);
    (0..k)
        .map(|j| if k > 1 { j * (n - 1) / (k - 1) } else { 0 })
        .collect()
}

/// How a run makes its initial projector images (iteration 0).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Initial {
    /// Rendered: one ray per projector sample, toward where its cone meets the viewer line
    /// (the paper's start).
    #[default]
    Ray,
    /// Computed from the ground truth, undoing the diffuser's cross-talk
    /// ([`crate::optimizer::start`]); no projector image is rendered.
    Prefiltered,
}

crate::names!(Initial {
    Ray => "ray",
    Prefiltered => "prefiltered",
});

/// How the optimizer stage runs and what it writes.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// How the initial projector images are made.
    pub initial: Initial,
    /// The stage's solver, iterations, snapshots and tolerances.
    pub stage: StageOptions,
    /// Iterations whose projector images are written, besides 0 and the last.
    pub save: Vec<u32>,
    /// The SSIM reported.
    pub ssim: SsimVariant,
    /// Also render and score the held-out viewers (halfway between training viewers).
    pub holdout: bool,
    /// Read back films already in the output folder whose inputs are unchanged instead of
    /// rendering them ([`super::cache`]).
    pub film_cache: bool,
}

/// What the report says about the inputs of the optimizer stage.
pub struct Inputs {
    /// How the initial projector images were made.
    pub initial: Initial,
    /// The scene file.
    pub scene: String,
    /// Samples per pixel of the renders.
    pub spp: u32,
    /// Ground-truth files (as the report lists them).
    pub gt_files: Vec<String>,
    /// Iteration-0 projector files (as the report lists them).
    pub initial_files: Vec<String>,
    /// Timings so far.
    pub timings: BTreeMap<String, f64>,
    /// Held-out ground truth (one per held-out viewer) and its files, if any.
    pub holdout: Option<(Vec<Film>, Vec<String>)>,
}

/// Relative path of held-out view `k`.
pub fn holdout_path(k: usize) -> String {
    format!("holdout/view_{k:03}.exr")
}

/// The rendered films of a display run, in memory, with what the report says of them.
pub struct Rendered {
    /// Ground truth, one per viewer.
    pub gts: Vec<Film>,
    /// The initial projector images, one per projector.
    pub projectors: Vec<Film>,
    /// Their files and timings, for the report.
    pub inputs: Inputs,
    /// Films read back from the film cache instead of rendered.
    pub cached: u64,
}

/// Runs the whole display stage into `out` and returns the report it wrote.
pub fn run(
    scene: &Scene,
    d: &Display,
    scene_path: &Path,
    out: &Path,
    opts: &RunOptions,
    bar: &ProgressBar,
) -> Result<Report> {
    let t_start = Instant::now();
    let r = render(scene, d, scene_path, out, opts, bar)?;
    let mut report = optimize_and_report(d, &r.gts, &r.projectors, r.inputs, out, opts, bar)?;
    report.skips.insert("cached_films".into(), r.cached);
    report
        .timings_s
        .insert("total".into(), t_start.elapsed().as_secs_f64());
    report.write(out)?;
    Ok(report)
}

/// Which film of a display run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilmId {
    /// Projector `i`'s initial image (iteration 0).
    Projector(usize),
    /// Viewer `k`'s ground truth.
    GroundTruth(usize),
    /// Held-out viewer `k`'s ground truth.
    Holdout(usize),
}

impl FilmId {
    /// Its path, relative to the run folder.
    pub fn path(self) -> String {
        match self {
            FilmId::Projector(i) => projector_path(0, i),
            FilmId::GroundTruth(k) => gt_path(k),
            FilmId::Holdout(k) => holdout_path(k),
        }
    }

    fn camera<'a>(self, d: &'a Display, held_out: &[glam::DVec3]) -> Box<dyn Camera + 'a> {
        let res = d.screen.resolution;
        match self {
            FilmId::Projector(i) => Box::new(DisplayCamera::new(d, i)),
            FilmId::GroundTruth(k) => Box::new(viewer_camera(d, d.viewers[k], res)),
            FilmId::Holdout(k) => Box::new(viewer_camera(d, held_out[k], res)),
        }
    }

    /// The timing this film's render counts toward.
    fn stage(self) -> &'static str {
        match self {
            FilmId::Projector(_) => "render_projectors",
            FilmId::GroundTruth(_) => "render_gt",
            FilmId::Holdout(_) => "render_holdout",
        }
    }
}

/// Every film of a display run, in the order it renders them: the initial projector images,
/// the ground truths, and the held-out views if asked for. Render shards take every N-th.
pub fn film_ids(d: &Display, holdout: bool) -> Vec<FilmId> {
    let held = if holdout { d.viewers.len() - 1 } else { 0 };
    let projectors = (0..d.projector_count()).map(FilmId::Projector);
    let gts = (0..d.viewers.len()).map(FilmId::GroundTruth);
    projectors
        .chain(gts)
        .chain((0..held).map(FilmId::Holdout))
        .collect()
}

/// Renders (or reads back from the film cache) the films `ids` into `out`, saving each
/// rendered one with its cache key. Returns the films, in `ids`' order, and how many came
/// from the cache; render times go into `timings`.
pub fn render_films(
    scene: &Scene,
    d: &Display,
    ids: &[FilmId],
    out: &Path,
    cache: bool,
    timings: &mut BTreeMap<String, f64>,
    bar: &ProgressBar,
) -> Result<(Vec<Film>, u64)> {
    for sub in ["gt", "projectors/iter_000", "holdout"] {
        if ids.iter().any(|id| id.path().starts_with(sub)) {
            let dir = out.join(sub);
            std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        }
    }
    let job = FilmJob {
        scene,
        d,
        sampler: OnceLock::new(),
        films: ids.len(),
        out,
        cache,
    };
    let (held_out, _) = d.holdout_viewers();
    let (mut films, mut cached) = (Vec::with_capacity(ids.len()), 0);
    // One writer per kind of film, so that each kind's time includes its last save.
    for chunk in ids.chunk_by(|a, b| a.stage() == b.stage()) {
        let t = Instant::now();
        let cameras = (chunk.iter()).map(|id| (id.path(), id.camera(d, &held_out)));
        let (f, _, hits) = job.films(cameras, bar)?;
        films.extend(f);
        cached += hits;
        let stage = chunk[0].stage().to_string();
        *timings.entry(stage).or_default() += t.elapsed().as_secs_f64();
    }
    Ok((films, cached))
}

/// Renders (or reads back from the film cache) the initial projector images and the ground
/// truths (and the held-out views if asked for) into `out`.
pub fn render(
    scene: &Scene,
    d: &Display,
    scene_path: &Path,
    out: &Path,
    opts: &RunOptions,
    bar: &ProgressBar,
) -> Result<Rendered> {
    check_memory(d, opts)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let mut timings = BTreeMap::new();
    let mut ids = film_ids(d, opts.holdout);
    if opts.initial == Initial::Prefiltered {
        ids.retain(|id| !matches!(id, FilmId::Projector(_)));
    }
    let (films, cached) = render_films(scene, d, &ids, out, opts.film_cache, &mut timings, bar)?;
    let spp = scene.sampler_for(d.screen.resolution).samples_per_pixel();
    let mut r = Rendered::from_films(scene_path, spp, &ids, films, timings, cached);
    if opts.initial == Initial::Prefiltered {
        let t = Instant::now();
        r.projectors = crate::optimizer::start::prefiltered(d, &r.gts, opts.stage.assembly, bar);
        r.inputs.initial_files = save_start(&r.projectors, out)?;
        r.inputs.initial = Initial::Prefiltered;
        let seconds = t.elapsed().as_secs_f64();
        r.inputs
            .timings
            .insert("prefilter_projectors".into(), seconds);
    }
    Ok(r)
}

/// Saves a computed start (iteration-0 projector images, projector order) into `out`, where
/// a rendered one goes; returns their paths relative to `out`.
pub fn save_start(films: &[Film], out: &Path) -> Result<Vec<String>> {
    let dir = out.join(projector_dir(0));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let paths: Vec<String> = (0..films.len()).map(|i| projector_path(0, i)).collect();
    (films.par_iter().zip(&paths)).try_for_each(|(film, p)| film.save(&out.join(p)))?;
    Ok(paths)
}

/// Reads back every film of the display run in `out` from the film cache, as the stages of
/// a sharded run do: each must be there, whole, with its key (rendered by this program from
/// this scene). Only image rows `rows` of each are read (none: the headers alone, with the
/// sample counters).
pub fn read_films(
    scene: &Scene,
    d: &Display,
    (scene_path, out): (&Path, &Path),
    holdout: bool,
    rows: Range<u32>,
) -> Result<Rendered> {
    let ids = film_ids(d, holdout);
    let res = d.screen.resolution;
    let films = ids
        .par_iter()
        .map(|&id| read_film(scene, d, out, id, rows.clone()))
        .collect::<Vec<Result<Film>>>();
    // The first missing film in the run's order is named, whichever thread found it.
    let films = films.into_iter().collect::<Result<Vec<Film>>>()?;
    let spp = scene.sampler_for(res).samples_per_pixel();
    let cached = films.len() as u64;
    Ok(Rendered::from_films(
        scene_path,
        spp,
        &ids,
        films,
        BTreeMap::new(),
        cached,
    ))
}

/// Rows `rows` of film `id` of the run in `out`, which must be there, whole, with its key.
pub(crate) fn read_film(
    scene: &Scene,
    d: &Display,
    out: &Path,
    id: FilmId,
    rows: Range<u32>,
) -> Result<Film> {
    let res = d.screen.resolution;
    let path = id.path();
    let key = super::cache::film_key(scene, &path).ok_or_else(no_program)?;
    let full = out.join(&path);
    let film = match rows == (0..res.y) {
        true => Film::read_keyed(&full, &key).filter(|f| f.resolution == res),
        // Only the file's blocks that hold the rows are read.
        false => Film::read_keyed_rows(&full, &key, rows).filter(|f| f.resolution.x == res.x),
    };
    film.ok_or_else(|| {
        Error::io(
            &full,
            "missing, or not rendered by this program from this scene: run the render stage \
             (every shard) first",
        )
    })
}

/// The error when the running program cannot be read to key its films.
pub(crate) fn no_program() -> Error {
    Error::msg("cannot read the running program's file to key the films it checks")
}

impl Rendered {
    /// The films of `ids` (as [`film_ids`] lists them), sorted into their kinds.
    fn from_films(
        scene_path: &Path,
        spp: u32,
        ids: &[FilmId],
        films: Vec<Film>,
        timings: BTreeMap<String, f64>,
        cached: u64,
    ) -> Self {
        let (mut gts, mut projectors, mut held) = (Vec::new(), Vec::new(), Vec::new());
        let (mut gt_files, mut initial_files, mut held_files) =
            (Vec::new(), Vec::new(), Vec::new());
        for (id, film) in ids.iter().zip(films) {
            let (films, files) = match id {
                FilmId::Projector(_) => (&mut projectors, &mut initial_files),
                FilmId::GroundTruth(_) => (&mut gts, &mut gt_files),
                FilmId::Holdout(_) => (&mut held, &mut held_files),
            };
            films.push(film);
            files.push(id.path());
        }
        let holdout = (!held.is_empty()).then_some((held, held_files));
        Rendered {
            gts,
            projectors,
            inputs: Inputs {
                initial: Initial::Ray,
                scene: scene_path.display().to_string(),
                spp,
                gt_files,
                initial_files,
                timings,
                holdout,
            },
            cached,
        }
    }
}

/// One solver's run of the optimizer stage: what its report says of the inputs, where it
/// writes, and its options.
pub struct StageRun<'a> {
    /// The inputs, for its report.
    pub inputs: Inputs,
    /// Its output folder.
    pub out: &'a Path,
    /// Its options.
    pub opts: &'a RunOptions,
}

/// The optimizer stage and the metrics over already rendered films: writes the snapshot
/// images asked for, the previews and report.md into `out`, and returns the report for the
/// caller to complete (its total time) and write.
pub fn optimize_and_report(
    d: &Display,
    gts: &[Film],
    initial: &[Film],
    inputs: Inputs,
    out: &Path,
    opts: &RunOptions,
    bar: &ProgressBar,
) -> Result<Report> {
    let run = StageRun { inputs, out, opts };
    Ok(optimize_and_report_all(d, gts, initial, vec![run], bar)?.remove(0))
}

/// [`optimize_and_report`] for several solvers in one pass over the films: each pixel's
/// problem is assembled once for all of them (their `assembly` and `ssim` must agree; the
/// held-out views are the first run's). Each report's `optimize` time is the whole pass's.
pub fn optimize_and_report_all(
    d: &Display,
    gts: &[Film],
    initial: &[Film],
    mut runs: Vec<StageRun>,
    bar: &ProgressBar,
) -> Result<Vec<Report>> {
    let t_start = Instant::now();
    let first = runs.first().ok_or_else(|| Error::msg("no stage run"))?;
    let ssim = first.opts.ssim;
    if runs.iter().any(|r| r.opts.ssim != ssim) {
        return Err(Error::msg("runs sharing a pass must score with one SSIM"));
    }
    let (holdout_films, holdout_files) = runs[0].inputs.holdout.take().unwrap_or_default();
    let mids = d.holdout_viewers();
    let sets = score_sets(d, gts, &holdout_films, &mids);
    let stage_opts: Vec<StageOptions> = runs.iter().map(|r| stage_options(r.opts)).collect();
    let stages = stage::run_scored(d, gts, initial, &stage_opts, &sets, ssim, bar)?;
    let pass_s = t_start.elapsed().as_secs_f64();
    let films = ReportFilms {
        preview_gts: preview_viewers(d).into_iter().map(|k| &gts[k]).collect(),
        camera_misses: initial.iter().map(|f| f.camera_misses).sum(),
    };
    let reports = runs.into_iter().zip(stages).map(|(run, stage)| {
        let holdout_files = holdout_files.clone();
        report_run(d, &films, run, stage, pass_s, holdout_files)
    });
    reports.collect()
}

/// The viewers a run scores: the display's own, with their ground truths `gts`, and the
/// held-out viewers `mids` ([`Display::holdout_viewers`]) if their views `held` are given.
pub(crate) fn score_sets<'a>(
    d: &'a Display,
    gts: &'a [Film],
    held: &'a [Film],
    mids: &'a (Vec<glam::DVec3>, Vec<f64>),
) -> Vec<ScoreSet<'a>> {
    let mut sets = vec![ScoreSet {
        viewers: &d.viewers,
        weights: &d.viewer_weights,
        gts,
        training: true,
    }];
    if !held.is_empty() {
        sets.push(ScoreSet {
            viewers: &mids.0,
            weights: &mids.1,
            gts: held,
            training: false,
        });
    }
    sets
}

/// The stage's options for a run: its own, keeping the snapshots it writes.
pub(crate) fn stage_options(opts: &RunOptions) -> StageOptions {
    StageOptions {
        keep: Some(kept_snapshots(opts, &stage::snapshot_list(&opts.stage))),
        ..opts.stage.clone()
    }
}

/// Writes one run's kept snapshots, previews and report.md, and returns its report.
pub(crate) fn report_run(
    d: &Display,
    films: &ReportFilms,
    run: StageRun,
    stage: stage::StageOutput,
    pass_s: f64,
    holdout_files: Vec<String>,
) -> Result<Report> {
    let t_start = Instant::now();
    let StageRun { inputs, out, opts } = run;
    let mut timings = inputs.timings;
    // One pass: "optimize" includes the scoring (and the other solvers sharing the pass).
    timings.insert("optimize".into(), pass_s);
    timings.insert("optimize_solver_thread_s".into(), stage.solver_seconds);
    timings.insert("optimize_assembly_thread_s".into(), stage.assembly_seconds);
    let scores = &stage.scores[0];
    let holdout = match stage.scores.get(1) {
        None => Vec::new(),
        Some(scores) => scores
            .iter()
            .zip(&stage.snapshots)
            .map(|(s, &iteration)| HoldoutMetrics {
                iteration,
                mse: s.mse.to_array(),
                psnr: s.psnr.to_array(),
                ssim: s.ssim.to_array(),
            })
            .collect(),
    };

    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let mut files = Files {
        gt: inputs.gt_files,
        projectors: BTreeMap::new(),
        holdout: holdout_files,
    };
    files.projectors.insert("0".into(), inputs.initial_files);
    for (k, &it) in stage.kept.iter().enumerate() {
        if it == 0 {
            continue;
        }
        let dir = out.join(projector_dir(it));
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let paths: Vec<String> = (0..d.projector_count())
            .map(|i| projector_path(it, i))
            .collect();
        // One film per thread: each file's bytes are its own, so the order does not matter.
        (stage.films[k].par_iter().zip(&paths))
            .try_for_each(|(film, p)| film.save(&out.join(p)))?;
        files.projectors.insert(it.to_string(), paths);
    }
    let last = opts.stage.iterations;
    write_previews(
        d,
        &films.preview_gts,
        stage.films.last().expect("a snapshot"),
        last,
        out,
    )?;

    let opt = stage.optimum;
    let l_star: f64 = opt.objective.iter().sum();
    let iterations = stage
        .stats
        .iter()
        .zip(scores)
        .map(|(s, sc)| IterationMetrics {
            iteration: s.iteration,
            objective: s.objective.iter().sum(),
            kkt_residual: s.kkt_residual,
            epsilon: (l_star > 0.0)
                .then(|| (s.sample_objective.iter().sum::<f64>() - l_star) / l_star),
            mse: sc.mse.to_array(),
            psnr: sc.psnr.to_array(),
            ssim: sc.ssim.to_array(),
        })
        .collect();
    timings.insert(
        "optimize_and_metrics_total".into(),
        pass_s + t_start.elapsed().as_secs_f64(),
    );
    let report = Report {
        initial: inputs.initial.name().into(),
        scene: inputs.scene,
        spp: inputs.spp,
        display: DisplayJson::from_display(d),
        files,
        solver: crate::optimizer::resolve_name(&opts.stage.solver).to_string(),
        stopping: super::report::StoppingJson {
            kkt_tolerance: opts.stage.tolerance,
            gap: opts.stage.gap,
        },
        ssim_variant: opts.ssim.name().into(),
        iterations,
        holdout,
        reproduction: None,
        optimum: OptimumJson {
            objective: l_star,
            mse: opt.objective,
            pixels: opt.pixels,
            stride: opt.stride,
        },
        projector_camera_misses: films.camera_misses,
        timings_s: timings,
        skips: BTreeMap::from([
            ("uniform_pixel_channels".into(), stage.uniform_skipped),
            ("repeated_pixel_channels".into(), stage.repeated_skipped),
        ]),
    };
    super::report::write_markdown(&report, out)?;
    Ok(report)
}

/// What a report needs of a run's input films: the ground truths its preview shows (of
/// [`preview_viewers`], in that order) and the start's camera misses.
pub(crate) struct ReportFilms<'a> {
    /// The previewed viewers' ground truths.
    pub preview_gts: Vec<&'a Film>,
    /// Samples of the initial projector images whose cone missed the viewer line.
    pub camera_misses: u64,
}

/// The viewers the previews show: up to five, evenly spaced.
pub(crate) fn preview_viewers(d: &Display) -> Vec<usize> {
    pick(d.viewers.len())
}

fn write_previews(
    d: &Display,
    gts: &[&Film],
    last: &[Film],
    iteration: u32,
    out: &Path,
) -> Result<()> {
    use crate::tools::plot::captioned_strip;
    let (viewers, projectors) = (preview_viewers(d), pick(d.projectors.len()));
    let seen = viewers
        .iter()
        .map(|&k| perceive(d, last, d.viewers[k]))
        .collect::<Result<Vec<_>>>()?;
    let viewer = |k: usize| format!("viewer {k} (x = {})", d.viewers[k].x);
    let gt: Vec<(&Film, String)> = (viewers.iter().zip(gts))
        .map(|(&k, &f)| (f, viewer(k)))
        .collect();
    captioned_strip(&gt, &out.join("preview_gt.png"))?;
    let perceived: Vec<(&Film, String)> = viewers
        .iter()
        .zip(&seen)
        .map(|(&k, f)| (f, format!("{}\niteration {iteration}", viewer(k))))
        .collect();
    captioned_strip(&perceived, &out.join("preview_perceived.png"))?;
    let proj: Vec<(&Film, String)> = projectors
        .iter()
        .map(|&i| (&last[i], format!("projector {i}\niteration {iteration}")))
        .collect();
    captioned_strip(&proj, &out.join("preview_projectors.png"))
}
