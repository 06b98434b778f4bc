//! The optimizer stage over the film buffers: every pixel's problem assembled and solved in
//! parallel (rows), with snapshots of the projector values at the iterations asked for, the
//! objective and KKT residual at each, and the exact optimum on a sample of pixels.
//!
//! One streaming pass also scores every snapshot: each pixel's viewer weights, computed once
//! for the assembly, give what each viewer perceives there at every snapshot, and a band of
//! rows at a time goes to the [`Scorer`]s. Only the snapshots asked to be kept are held as
//! films.

use super::{
    assemble_from_rows, exact, plan_channel, solver, AssembleOptions, ChannelPlan, Problem,
    Scratch, Solver, SolverOptions,
};
use crate::core::error::{Error, Result};
use crate::display::evaluate::{PerceivedRow, ScoreSet, ScoreSums, Scorer, Scores};
use crate::display::perceive::{live_weights, weighted_sums};
use crate::display::Display;
use crate::render::film::Film;
use crate::render::metrics::SsimVariant;
use glam::Vec3;
use indicatif::ProgressBar;
use rayon::prelude::*;
use std::ops::Range;
use std::sync::Mutex;
use std::time::Instant;

/// What the stage is asked to do.
#[derive(Clone, Debug)]
pub struct StageOptions {
    /// Solver name (`paper`, `pgs`, `exact`, or `fast`).
    pub solver: String,
    /// Iterations to run.
    pub iterations: u32,
    /// Iterations to snapshot (0 is the ray-traced start); those above `iterations` are ignored.
    pub snapshots: Vec<u32>,
    /// How B is built: the weight threshold and the weight-band skip.
    pub assembly: AssembleOptions,
    /// KKT tolerance for solvers that stop early.
    pub tolerance: f64,
    /// The certified-gap stop ([`SolverOptions::gap`]; 0: off).
    pub gap: f64,
    /// At most this many pixels get the exact solve for the optimum (evenly strided).
    pub optimum_pixels: usize,
    /// Pixels whose ground truth is the same for every viewer take their closed-form optimum
    /// instead of a solve ([`super::uniform_optimum`]). `None`: on for every solver but
    /// `paper`, whose iterates are the authors'.
    pub skip_uniform: Option<bool>,
    /// A channel whose solve would repeat an earlier channel's bit for bit reuses its iterates
    /// ([`super::repeated_channel`]): exact for every solver.
    pub skip_repeated: bool,
    /// A solver whose step depends on its point alone stops computing at a fixed point
    /// ([`SolverOptions::skip_fixed_points`]): exact.
    pub skip_fixed_points: bool,
    /// The snapshots whose projector films the output holds; `None`: every one.
    pub keep: Option<Vec<u32>>,
}

impl Default for StageOptions {
    fn default() -> Self {
        StageOptions {
            solver: "fast".into(),
            iterations: 100,
            snapshots: vec![0, 1, 2, 3, 5, 10, 20, 50, 100],
            assembly: AssembleOptions::default(),
            tolerance: 1e-7,
            gap: 0.0,
            optimum_pixels: 20_000,
            skip_uniform: None,
            skip_repeated: true,
            skip_fixed_points: true,
            keep: None,
        }
    }
}

/// Objective and KKT residual at one snapshot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SnapshotStats {
    /// The iteration of this snapshot (0 = the ray-traced start).
    pub iteration: u32,
    /// Mean over pixels of L per channel (the viewer-weighted squared error).
    pub objective: [f64; 3],
    /// Largest KKT residual over pixels and channels.
    pub kkt_residual: f64,
    /// Mean of L per channel over the optimum's sample of pixels.
    pub sample_objective: [f64; 3],
}

/// The exact optimum on the sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Optimum {
    /// Mean of L* per channel over the sample.
    pub objective: [f64; 3],
    /// Pixels in the sample.
    pub pixels: usize,
    /// Every `stride`-th pixel (row-major) is in the sample.
    pub stride: usize,
}

/// The stage's results.
pub struct StageOutput {
    /// Snapshot iterations, ascending, starting at 0.
    pub snapshots: Vec<u32>,
    /// The kept snapshots ([`StageOptions::keep`]), ascending.
    pub kept: Vec<u32>,
    /// Projector films per kept snapshot.
    pub films: Vec<Vec<Film>>,
    /// Scores per score set, per snapshot.
    pub scores: Vec<Vec<Scores>>,
    /// Objective and residual per snapshot.
    pub stats: Vec<SnapshotStats>,
    /// The optimum on the sample.
    pub optimum: Optimum,
    /// Seconds spent in the solver itself (summed over threads), excluding assembly.
    pub solver_seconds: f64,
    /// Seconds spent assembling B and β (summed over threads).
    pub assembly_seconds: f64,
    /// Pixel channels given their closed-form optimum instead of a solve.
    pub uniform_skipped: u64,
    /// Pixel channels that reused an earlier channel's identical solve.
    pub repeated_skipped: u64,
}

/// Checks `count` films of `height` rows, the display's width.
fn check_films(films: &[Film], what: &str, count: usize, d: &Display, height: u32) -> Result<()> {
    if films.len() != count {
        return Err(Error::msg(format!(
            "{what}: {} images for {count}",
            films.len()
        )));
    }
    let size = glam::UVec2::new(d.screen.resolution.x, height);
    for (i, f) in films.iter().enumerate() {
        f.check_display_image(size)
            .map_err(|m| Error::at(format!("{what}[{i}]"), m))?;
    }
    Ok(())
}

/// The image rows the input films hold: all for whole images, else exactly the rows
/// `solved` (a shard's band and the rows its SSIM windows reach).
fn film_rows(d: &Display, gts: &[Film], solved: &Range<u32>) -> Range<u32> {
    let h = d.screen.resolution.y;
    match gts.first().is_none_or(|f| f.resolution.y == h) {
        true => 0..h,
        false => solved.clone(),
    }
}

/// Rows solved in parallel before their results are scattered into the films and scorers.
const ROW_BATCH: usize = 16;

/// Bytes the stage holds besides its input and kept films, for runs sharing one pass with
/// (snapshots, kept snapshots) each in `runs`, scored for `viewers` viewers: a batch of rows'
/// projector values at the kept snapshots and perceived values at all, and each scored
/// viewer's ring of input rows ([`crate::render::metrics::RowMetrics`]), one for every run's
/// images (snapshot 0 shared).
pub fn stream_bytes(d: &Display, runs: &[(usize, usize)], viewers: usize) -> u64 {
    let w = d.screen.resolution.x as u64;
    let (v, m) = (viewers as u64, d.projector_count() as u64);
    let pixel = std::mem::size_of::<Vec3>() as u64;
    let per_row: u64 = (runs.iter())
        .map(|&(s, kept)| kept as u64 * m + s as u64 * v)
        .sum();
    let batch = ROW_BATCH as u64 * per_row * w * pixel;
    let snapshots: u64 = runs.iter().map(|&(s, _)| s as u64).sum();
    let images = snapshots.saturating_sub(runs.len().saturating_sub(1) as u64);
    let rings = v * 11 * 3 * (1 + images) * w * std::mem::size_of::<f32>() as u64;
    batch.saturating_add(rings)
}

/// Sums over pixels that the stage reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Counts {
    /// Σ L* per channel over the optimum's sample.
    pub optimum: [f64; 3],
    /// Pixels in the optimum's sample.
    pub sampled: usize,
    /// Seconds in the solver (summed over threads).
    pub solver_s: f64,
    /// Seconds assembling (summed over threads).
    pub assembly_s: f64,
    /// Pixel channels given their closed form.
    pub uniform: u64,
    /// Pixel channels that reused an earlier channel's solve.
    pub repeated: u64,
}

impl Counts {
    /// Adds `o` to these.
    pub fn add(&mut self, o: &Counts) {
        for (a, b) in self.optimum.iter_mut().zip(o.optimum) {
            *a += b;
        }
        self.sampled += o.sampled;
        self.solver_s += o.solver_s;
        self.assembly_s += o.assembly_s;
        self.uniform += o.uniform;
        self.repeated += o.repeated;
    }
}

/// One row's results, before they are scattered into films and scorers.
struct Row {
    /// [kept snapshot][projector][x] values: only the kept snapshots' go into films.
    values: Vec<Vec<Vec<Vec3>>>,
    /// The kept snapshots' indices, ascending.
    kept: Vec<usize>,
    /// The current pixel's values, [snapshot][projector]: written channel by channel as the
    /// solver reports them, then moved into `values` whole ([`Row::store_pixel`]).
    pixel: Vec<Vec3>,
    /// What each score set's viewers perceive, per snapshot.
    perceived: Vec<PerceivedRow>,
    objective: Vec<[f64; 3]>,
    kkt: Vec<f64>,
    sample_objective: Vec<[f64; 3]>,
    counts: Counts,
}

impl Row {
    /// An empty row of `w` pixels, `ns` snapshots of which those at `kept` keep their
    /// values, and `m` projectors, perceived by `viewers` per score set.
    fn new(
        ns: usize,
        kept: &[usize],
        m: usize,
        w: usize,
        viewers: impl Iterator<Item = usize>,
    ) -> Self {
        let kept = kept.to_vec();
        Row {
            values: vec![vec![vec![Vec3::ZERO; w]; m]; kept.len()],
            kept,
            pixel: vec![Vec3::ZERO; ns * m],
            perceived: viewers.map(|n| PerceivedRow::new(ns, n, w)).collect(),
            objective: vec![[0.0; 3]; ns],
            kkt: vec![0.0; ns],
            sample_objective: vec![[0.0; 3]; ns],
            counts: Counts::default(),
        }
    }

    /// Readies this row for another image row in the memory it has: a row is megabytes, and
    /// fresh ones cost a page fault per 4 KiB. The sums start again; the values and the
    /// perceived rows are written anew for every pixel and snapshot.
    fn reset_sums(&mut self) {
        self.objective.fill([0.0; 3]);
        self.kkt.fill(0.0);
        self.sample_objective.fill([0.0; 3]);
        self.counts = Counts::default();
    }

    /// Adds channel `ch`'s objective and KKT residual at snapshot `k`.
    fn add(&mut self, k: usize, ch: usize, (l, kkt): (f64, f64), sampled: bool) {
        self.objective[k][ch] += l;
        if sampled {
            self.sample_objective[k][ch] += l;
        }
        self.kkt[k] = self.kkt[k].max(kkt);
    }

    /// Channel `ch` of the current pixel takes channel `from`'s values at every snapshot,
    /// with their statistics `stats`.
    fn repeat(&mut self, ch: usize, from: usize, stats: &[(f64, f64)], sampled: bool) {
        for v in &mut self.pixel {
            v[ch] = v[from];
        }
        for (k, st) in stats.iter().enumerate() {
            self.add(k, ch, *st, sampled);
        }
        self.counts.repeated += 1;
    }

    /// The current pixel's values at the kept snapshots into column `x` of `values`.
    fn store_pixel(&mut self, x: usize) {
        let Some(m) = self.values.first().map(Vec::len).filter(|&m| m > 0) else {
            return;
        };
        for (per_proj, &k) in self.values.iter_mut().zip(&self.kept) {
            for (row, &v) in per_proj.iter_mut().zip(&self.pixel[k * m..(k + 1) * m]) {
                row[x] = v;
            }
        }
    }
}

/// One solver's share of the pass: its options, its solver, and what follows from them.
struct RunPlan<'a> {
    opts: &'a StageOptions,
    solver: Box<dyn Solver>,
    snapshots: Vec<u32>,
    /// The indices of the snapshots whose films are kept, ascending.
    kept: Vec<usize>,
    /// Every `stride`-th pixel gets the exact solve.
    stride: usize,
    skip_uniform: bool,
}

impl<'a> RunPlan<'a> {
    fn new(opts: &'a StageOptions, pixels: usize) -> Result<Self> {
        let solver = solver(
            &opts.solver,
            &SolverOptions {
                tolerance: opts.tolerance,
                gap: opts.gap,
                skip_fixed_points: opts.skip_fixed_points,
            },
        )?;
        let snapshots = snapshot_list(opts);
        let keep = opts.keep.as_ref();
        let kept = (0..snapshots.len())
            .filter(|&i| keep.is_none_or(|k| k.contains(&snapshots[i])))
            .collect();
        Ok(RunPlan {
            opts,
            solver,
            snapshots,
            kept,
            stride: pixels.div_ceil(opts.optimum_pixels.max(1)).max(1),
            skip_uniform: opts
                .skip_uniform
                .unwrap_or(super::resolve_name(&opts.solver) != super::paper::NAME),
        })
    }
}

/// What every row's solve reads.
struct RowJob<'a> {
    d: &'a Display,
    gts: &'a [Film],
    initial: &'a [Film],
    /// The first image row the films hold.
    first_row: u32,
    /// How B is built, the same for every run.
    assembly: super::AssembleOptions,
    /// The solvers sharing the pass.
    runs: Vec<RunPlan<'a>>,
    /// The viewers whose perceived images are scored.
    sets: &'a [ScoreSet<'a>],
}

/// One channel's solve.
#[derive(Clone, Default)]
struct Solved {
    /// The final point.
    point: Vec<f64>,
    /// (L, KKT residual) per snapshot.
    stats: Vec<(f64, f64)>,
    /// L* on the optimum's sample (0 if not sampled).
    optimum: f64,
}

/// Where in the image a pixel's solve is.
#[derive(Clone, Copy)]
struct PixelAt {
    /// Row-major index in the films (which may start below the image's first row).
    local: usize,
    /// Whether the pixel is in the optimum's sample.
    sampled: bool,
}

impl RowJob<'_> {
    /// Every pixel of row `y`, left to right, for every run, each warm-started from the one
    /// before: the problem is assembled once per pixel for all runs.
    /// `reused`: an earlier row's results, whose memory this row takes over.
    fn solve_row(&self, y: u32, reused: Option<Vec<Row>>) -> Vec<Row> {
        let (w, m) = (
            self.d.screen.resolution.x as usize,
            self.d.projector_count(),
        );
        let viewers = || self.sets.iter().map(|s| s.viewers.len());
        let mut rows: Vec<Row> = match reused {
            Some(mut rows) => {
                rows.iter_mut().for_each(Row::reset_sums);
                rows
            }
            None => (self.runs.iter())
                .map(|r| Row::new(r.snapshots.len(), &r.kept, m, w, viewers()))
                .collect(),
        };
        let mut scratch = Scratch::default();
        let mut perceive = PerceiveScratch::default();
        let mut warms: Vec<[Option<Vec<f64>>; 3]> = vec![[None, None, None]; self.runs.len()];
        // The pixel's start per channel, refilled pixel by pixel in the same memory.
        let mut starts: [Vec<f64>; 3] = Default::default();
        for x in 0..w {
            let t = Instant::now();
            let films = (self.gts, self.first_row);
            let p = assemble_from_rows(self.d, films, x as u32, y, self.assembly, &mut scratch);
            // The assembly is shared; its time is counted once, with the first run.
            rows[0].counts.assembly_s += t.elapsed().as_secs_f64();
            let idx = y as usize * w + x;
            let local = (y - self.first_row) as usize * w + x;
            for (ch, start) in starts.iter_mut().enumerate() {
                start.clear();
                start.extend(self.initial.iter().map(|f| f.pixels[local][ch] as f64));
            }
            self.live_weights_at(&scratch, &mut perceive, x, y);
            for ((plan, row), warm) in self.runs.iter().zip(&mut rows).zip(&mut warms) {
                let sampled = idx.is_multiple_of(plan.stride);
                row.counts.sampled += sampled as usize;
                let at = PixelAt { local, sampled };
                let solved = self.solve_pixel(plan, row, &p, at, &starts, warm);
                row.store_pixel(x);
                self.perceive(row, &mut perceive, x);
                *warm = solved.map(|s| Some(s.point));
            }
            scratch.recycle(p);
        }
        for row in &mut rows {
            row.perceived.iter_mut().for_each(PerceivedRow::flush);
        }
        rows
    }

    /// The three channels of one pixel for one run: closed form, repeat or solve each.
    fn solve_pixel(
        &self,
        plan: &RunPlan,
        row: &mut Row,
        p: &Problem,
        at: PixelAt,
        starts: &[Vec<f64>; 3],
        warms: &[Option<Vec<f64>>; 3],
    ) -> [Solved; 3] {
        let mut solved: [Solved; 3] = Default::default();
        let warm_refs = warms.each_ref().map(|w| w.as_deref());
        for ch in 0..3 {
            let uniform = plan
                .skip_uniform
                .then(|| super::uniform_optimum(self.gts, at.local, ch, p.lo, p.hi))
                .flatten();
            let plan_ch = plan_channel(uniform, plan.opts.skip_repeated, p, ch, starts, &warm_refs);
            solved[ch] = match plan_ch {
                ChannelPlan::Repeat(from) => {
                    let t = Instant::now();
                    row.repeat(ch, from, &solved[from].stats, at.sampled);
                    row.counts.solver_s += t.elapsed().as_secs_f64();
                    solved[from].clone()
                }
                _ => {
                    let closed = match plan_ch {
                        ChannelPlan::Uniform(v) => Some(v),
                        _ => None,
                    };
                    let start = (&starts[ch][..], warm_refs[ch]);
                    plan.solve_channel(row, p, at, ch, start, closed)
                }
            };
            row.counts.optimum[ch] += solved[ch].optimum;
        }
        solved
    }

    /// What every scored viewer perceives at pixel (x, y) at every snapshot (eq. 4): the
    /// training viewers with the weights the assembly left in `scratch`, others with their own.
    /// The live weights ([`live_weights`]) of every scored viewer at pixel (x, y), viewer
    /// after viewer through the sets, into `ps.lives`, once for all runs: the training
    /// viewers' from the weights the assembly left in `scratch`, others' computed here.
    fn live_weights_at(&self, scratch: &Scratch, ps: &mut PerceiveScratch, x: usize, y: u32) {
        let m = self.d.projector_count();
        let viewers = self.sets.iter().map(|set| set.viewers.len()).sum();
        ps.lives.resize_with(viewers, Vec::new);
        let mut lives = ps.lives.iter_mut();
        for set in self.sets {
            for (k, &e) in set.viewers.iter().enumerate() {
                let w = if set.training {
                    &scratch.weights[k * m..(k + 1) * m]
                } else {
                    let point = self.d.screen.pixel_center(x as u32, y);
                    ps.weights.resize(m, 0.0);
                    self.d
                        .weights_toward(&scratch.to_projectors, point, e, &mut ps.weights);
                    &ps.weights[..]
                };
                live_weights(w, lives.next().expect("one list per viewer"));
            }
        }
    }

    /// What every scored viewer perceives at pixel `x` at every snapshot of one run (eq. 4),
    /// with the live weights [`RowJob::live_weights_at`] left in `ps`.
    fn perceive(&self, row: &mut Row, ps: &mut PerceiveScratch, x: usize) {
        let m = self.d.projector_count();
        let snapshots = row.pixel.len() / m.max(1);
        ps.distinct_snapshots(&row.pixel, m);
        let mut lives = ps.lives.iter();
        for (set, out) in self.sets.iter().zip(&mut row.perceived) {
            let pixel = out.pixel(x);
            for k in 0..set.viewers.len() {
                let live = lives.next().expect("one list per viewer");
                weighted_sums(live, &ps.columns, ps.width, &mut ps.sums);
                let at = &mut pixel[k * snapshots..(k + 1) * snapshots];
                // A snapshot that repeats the one before perceives the same.
                for (out, &j) in at.iter_mut().zip(&ps.distinct_of) {
                    let v = &ps.sums[3 * j..3 * j + 3];
                    *out = Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
                }
            }
        }
    }
}

impl RunPlan<'_> {
    /// Channel `ch` of pixel `at`: its closed form if given, else the solver from `start`
    /// (the pixel's own start, and a neighbour's solution as warm start), recorded at every
    /// snapshot; with the exact optimum if sampled.
    fn solve_channel(
        &self,
        row: &mut Row,
        p: &Problem,
        at: PixelAt,
        ch: usize,
        (start, warm): (&[f64], Option<&[f64]>),
        closed: Option<f64>,
    ) -> Solved {
        let sampled = at.sampled;
        let mut c = start.to_vec();
        debug_assert_eq!(c.len() * self.snapshots.len(), row.pixel.len());
        let mut stats = Vec::with_capacity(self.snapshots.len());
        // Converged solvers repeat their last point: its statistics are reused (the point
        // kept in one buffer, rewritten in place).
        let (mut last, mut last_point): (Option<(f64, f64)>, Vec<f64>) = (None, Vec::new());
        let mut bc = vec![0.0; c.len()];
        let mut record = |k: usize, c: &[f64]| {
            let m = c.len();
            for (p, v) in row.pixel[k * m..(k + 1) * m].iter_mut().zip(c) {
                p[ch] = *v as f32;
            }
            let st = match last {
                Some(st) if last_point.as_slice() == c => st,
                _ => {
                    let st = p.objective_and_kkt(ch, c, &mut bc);
                    last_point.clear();
                    last_point.extend_from_slice(c);
                    last = Some(st);
                    st
                }
            };
            row.add(k, ch, st, sampled);
            stats.push(st);
        };
        record(0, &c);
        let t = Instant::now();
        let mut next = 1;
        let mut snapshot_at = |it, c: &[f64]| {
            if next < self.snapshots.len() && self.snapshots[next] == it {
                record(next, c);
                next += 1;
            }
        };
        let iterations = self.opts.iterations;
        if let Some(v) = closed {
            c.fill(v);
            (1..=iterations).for_each(|it| snapshot_at(it, &c));
        } else {
            let solver = self.solver.as_ref();
            solver.solve(p, ch, &mut c, warm, iterations, &mut snapshot_at);
        }
        // A solver that stopped reporting early holds its final point: the rows are reused,
        // so every snapshot is written.
        while next < self.snapshots.len() {
            record(next, &c);
            next += 1;
        }
        row.counts.solver_s += t.elapsed().as_secs_f64();
        row.counts.uniform += closed.is_some() as u64;
        let star = if !sampled {
            0.0
        } else if closed.is_some() {
            p.objective(ch, &c)
        } else {
            // Warm start from where the solver ended: the optimum value is unique.
            let mut star = c.clone();
            exact::solve(p, ch, &mut star);
            p.objective(ch, &star)
        };
        Solved {
            point: c,
            stats,
            optimum: star,
        }
    }
}

/// Reusable buffers of [`RowJob::perceive`].
#[derive(Default)]
struct PerceiveScratch {
    weights: Vec<f64>,
    /// Per scored viewer (through the sets): its live weights at the current pixel.
    lives: Vec<Vec<(usize, f64)>>,
    /// The pixel's values of its distinct snapshots, [projector][distinct snapshot][channel]
    /// in f64, each projector's padded with zeros to `width`.
    columns: Vec<f64>,
    /// Values per projector in `columns`: three per distinct snapshot, in whole vectors of four.
    width: usize,
    /// Per snapshot, which distinct snapshot it is (a snapshot whose values repeat the one
    /// before, bit for bit, is that one's).
    distinct_of: Vec<usize>,
    /// One viewer's sums over `columns`.
    sums: Vec<f64>,
}

impl PerceiveScratch {
    /// Finds the distinct snapshots of `pixel` ([snapshot][projector] over `m` projectors) and
    /// lays their values out as `columns`.
    fn distinct_snapshots(&mut self, pixel: &[Vec3], m: usize) {
        let bits = |v: &Vec3| v.to_array().map(f32::to_bits);
        let snapshots = pixel.len() / m.max(1);
        self.distinct_of.clear();
        let mut distinct = 0;
        for s in 0..snapshots {
            let this = &pixel[s * m..(s + 1) * m];
            let repeat = s > 0
                && this
                    .iter()
                    .map(bits)
                    .eq(pixel[(s - 1) * m..s * m].iter().map(bits));
            if !repeat {
                distinct += 1;
            }
            self.distinct_of.push(distinct - 1);
        }
        let width = (3 * distinct).div_ceil(4) * 4;
        self.width = width;
        self.columns.clear();
        self.columns.resize(m * width, 0.0);
        self.sums.resize(width, 0.0);
        for (s, &j) in self.distinct_of.iter().enumerate() {
            if s > 0 && self.distinct_of[s - 1] == j {
                continue;
            }
            for (i, v) in pixel[s * m..(s + 1) * m].iter().enumerate() {
                let at = i * width + 3 * j;
                self.columns[at..at + 3].copy_from_slice(&v.as_dvec3().to_array());
            }
        }
    }
}

/// The stage's sums over rows, as rows arrive.
struct Totals {
    stats: Vec<SnapshotStats>,
    counts: Counts,
}

impl Totals {
    /// The band's `dy`-th row's values into `values` ([kept snapshot][projector]) and its
    /// sums into these.
    fn absorb(&mut self, values: &mut [Vec<Vec<Vec3>>], dy: usize, row: &Row) {
        debug_assert_eq!(values.len(), row.values.len());
        for (set, per_proj) in values.iter_mut().zip(&row.values) {
            for (f, vals) in set.iter_mut().zip(per_proj) {
                let w = vals.len();
                f[dy * w..(dy + 1) * w].copy_from_slice(vals);
            }
        }
        for (k, s) in self.stats.iter_mut().enumerate() {
            for ch in 0..3 {
                s.objective[ch] += row.objective[k][ch];
                s.sample_objective[ch] += row.sample_objective[k][ch];
            }
            s.kkt_residual = s.kkt_residual.max(row.kkt[k]);
        }
        self.counts.add(&row.counts);
    }
}

/// Runs the stage without scoring. `gts` in viewer order, `initial` (iteration 0) in
/// projector order.
pub fn run(
    d: &Display,
    gts: &[Film],
    initial: &[Film],
    opts: &StageOptions,
    bar: &ProgressBar,
) -> Result<StageOutput> {
    let runs = std::slice::from_ref(opts);
    let mut out = run_scored(d, gts, initial, runs, &[], SsimVariant::Wang, bar)?;
    Ok(out.remove(0))
}

/// Runs the stage for each of `runs` (solvers sharing one pass: each pixel's problem is
/// assembled once for all of them, so they must assemble alike) and scores every snapshot of
/// each for each of `sets` with SSIM `variant`; `bar` advances by one per row.
pub fn run_scored(
    d: &Display,
    gts: &[Film],
    initial: &[Film],
    runs: &[StageOptions],
    sets: &[ScoreSet],
    variant: SsimVariant,
    bar: &ProgressBar,
) -> Result<Vec<StageOutput>> {
    let rows = 0..d.screen.resolution.y;
    let bands = run_band(d, gts, initial, runs, sets, variant, rows, bar)?;
    let weights: Vec<&[f64]> = sets.iter().map(|s| s.weights).collect();
    (bands.into_iter())
        .map(|band| merge_bands(d, vec![band], &weights, variant))
        .collect()
}

/// The rows a band's scores need solved: the band's, and for the SSIM window 5 more on each
/// side within the image if anything is scored.
pub fn solved_rows(d: &Display, rows: &Range<u32>, scored: bool) -> Range<u32> {
    let h = d.screen.resolution.y;
    match scored {
        true => rows.start.saturating_sub(5)..(rows.end + 5).min(h),
        false => rows.clone(),
    }
}

/// [`run_scored`] over the image rows `rows` alone: each run's projector values on those
/// rows and its sums over them, for [`merge_bands`]. The rows next to the band that its
/// SSIM windows reach are solved too ([`solved_rows`]); `bar` advances by one per solved row.
#[allow(clippy::too_many_arguments)]
pub fn run_band(
    d: &Display,
    gts: &[Film],
    initial: &[Film],
    runs: &[StageOptions],
    sets: &[ScoreSet],
    variant: SsimVariant,
    rows: Range<u32>,
    bar: &ProgressBar,
) -> Result<Vec<BandOutput>> {
    let solved = solved_rows(d, &rows, !sets.is_empty());
    let held = film_rows(d, gts, &solved);
    let (first_row, height) = (held.start, held.len() as u32);
    check_films(gts, "files.gt", d.viewers.len(), d, height)?;
    check_films(
        initial,
        "files.projectors.0",
        d.projector_count(),
        d,
        height,
    )?;
    for (i, set) in sets.iter().enumerate() {
        check_films(
            set.gts,
            &format!("score set {i}"),
            set.viewers.len(),
            d,
            height,
        )?;
    }
    let first = runs
        .first()
        .ok_or_else(|| Error::msg("the stage needs a run"))?;
    if runs.iter().any(|r| r.assembly != first.assembly) {
        return Err(Error::msg("runs sharing a pass must assemble B alike"));
    }
    let res = d.screen.resolution;
    if rows.start > rows.end || rows.end > res.y {
        return Err(Error::msg(format!(
            "rows {}..{} outside the image's {}",
            rows.start, rows.end, res.y
        )));
    }
    let pixels = res.x as usize * res.y as usize;
    let plans = runs
        .iter()
        .map(|opts| RunPlan::new(opts, pixels))
        .collect::<Result<Vec<_>>>()?;
    let mut states: Vec<RunState> = (plans.iter())
        .map(|plan| RunState::new(plan, d, &rows))
        .collect();
    let mut scoring = Scoring::new(&plans, d, sets, variant, (&rows, first_row));
    let job = RowJob {
        d,
        gts,
        initial,
        first_row,
        assembly: first.assembly,
        runs: plans,
        sets,
    };
    // Rows are solved in parallel a batch at a time and scattered into the films and scorers
    // at once, so that only one batch of row results exists besides the films; the next
    // batch reuses its memory.
    let spare: Mutex<Vec<Vec<Row>>> = Mutex::new(Vec::new());
    for batch in solved.clone().step_by(ROW_BATCH) {
        let end = (batch + ROW_BATCH as u32).min(solved.end);
        // One task per row: rows differ in cost (uniform against busy ones), and rayon's
        // adaptive splitting would otherwise leave a thread idle at the end of each batch.
        let solved_batch: Vec<Vec<Row>> = (batch..end)
            .into_par_iter()
            .with_max_len(1)
            .map(|y| {
                let reused = spare.lock().expect("no panic holds the lock").pop();
                let row = job.solve_row(y, reused);
                bar.inc(1);
                row
            })
            .collect();
        scoring.push(&solved_batch);
        for (y, runs) in (batch..end).zip(&solved_batch) {
            if rows.contains(&y) {
                for (state, row) in states.iter_mut().zip(runs) {
                    state.absorb((y - rows.start) as usize, row);
                }
            }
        }
        *spare.lock().expect("no panic holds the lock") = solved_batch;
    }
    let scores = scoring.finish();
    let outputs = states.into_iter().zip(&job.runs).zip(scores);
    Ok(outputs
        .map(|((s, plan), scores)| s.finish(plan, rows.clone(), scores))
        .collect())
}

/// The scores of every run of a pass: one scorer per score set for all runs, so that the
/// ground truth's window statistics are computed once, and each run's snapshot 0 (every
/// run starts from the same projector images) is one image set, scored once.
struct Scoring<'a> {
    scorers: Vec<Scorer<'a>>,
    /// Per image set the scorers hold: its run and that run's snapshot.
    images: Vec<(usize, usize)>,
    /// [run][snapshot]: its image set.
    index: Vec<Vec<usize>>,
}

impl<'a> Scoring<'a> {
    fn new(
        plans: &[RunPlan],
        d: &Display,
        sets: &[ScoreSet<'a>],
        variant: SsimVariant,
        (rows, first_row): (&Range<u32>, u32),
    ) -> Self {
        let (mut images, mut index) = (Vec::new(), Vec::new());
        for (r, plan) in plans.iter().enumerate() {
            let of_run = (0..plan.snapshots.len()).map(|s| {
                // Snapshot 0 is the start, recorded before any solver runs.
                if s == 0 && r > 0 {
                    return 0;
                }
                images.push((r, s));
                images.len() - 1
            });
            index.push(of_run.collect());
        }
        let (res, scored) = (d.screen.resolution, rows.start as usize..rows.end as usize);
        let scorers = (sets.iter())
            .map(|&set| {
                let scorer = Scorer::new(set, res, images.len(), variant, scored.clone());
                scorer.with_films_from(first_row as usize)
            })
            .collect();
        Scoring {
            scorers,
            images,
            index,
        }
    }

    /// A batch of solved rows, [row][run].
    fn push(&mut self, batch: &[Vec<Row>]) {
        let images = &self.images;
        for (i, scorer) in self.scorers.iter_mut().enumerate() {
            scorer.push(batch.len(), |dy, image, k| {
                let (r, s) = images[image];
                batch[dy][r].perceived[i].get(s, k)
            });
        }
    }

    /// Per run: its sums per score set.
    fn finish(self) -> Vec<Vec<ScoreSums>> {
        let sums: Vec<ScoreSums> = self.scorers.into_iter().map(Scorer::finish).collect();
        (self.index.iter())
            .map(|of_run| sums.iter().map(|s| s.pick(of_run)).collect())
            .collect()
    }
}

/// One run's results over a band of image rows, to be merged with the other bands'
/// ([`merge_bands`]) into its [`StageOutput`].
#[derive(Clone, Debug, PartialEq)]
pub struct BandOutput {
    /// The image rows.
    pub rows: Range<u32>,
    /// Snapshot iterations, ascending, starting at 0.
    pub snapshots: Vec<u32>,
    /// The kept snapshots, ascending.
    pub kept: Vec<u32>,
    /// [kept snapshot][projector] values on the band's rows, row-major.
    pub values: Vec<Vec<Vec<Vec3>>>,
    /// Per score set: its viewers' metric sums over the band.
    pub scores: Vec<ScoreSums>,
    /// Per snapshot: the band's sums of L (not yet means) and its largest KKT residual.
    pub stats: Vec<SnapshotStats>,
    /// The band's counts and optimum sums.
    pub counts: Counts,
    /// Every `stride`-th pixel of the image is in the optimum's sample.
    pub stride: usize,
}

/// One run's bands, covering the image's rows top to bottom in order, as its
/// [`StageOutput`]: sums added band after band, then divided into means; the scores of
/// set `i` averaged over its viewers with `weights[i]`.
pub fn merge_bands(
    d: &Display,
    bands: Vec<BandOutput>,
    weights: &[&[f64]],
    variant: SsimVariant,
) -> Result<StageOutput> {
    let res = d.screen.resolution;
    let mut next = 0;
    for b in &bands {
        if b.rows.start != next {
            return Err(Error::msg(format!(
                "bands do not cover the image: rows {next}..{} missing",
                b.rows.start.max(next)
            )));
        }
        next = b.rows.end;
    }
    if next != res.y {
        return Err(Error::msg(format!(
            "bands do not cover the image: rows {next}..{} missing",
            res.y
        )));
    }
    let mut bands = bands.into_iter();
    let mut whole = bands.next().ok_or_else(|| Error::msg("no band to merge"))?;
    for b in bands {
        let alike = b.snapshots == whole.snapshots
            && b.kept == whole.kept
            && b.stride == whole.stride
            && b.scores.len() == whole.scores.len();
        if !alike {
            return Err(Error::msg("bands from different stage options"));
        }
        for (a, v) in whole.values.iter_mut().zip(b.values) {
            for (a, v) in a.iter_mut().zip(v) {
                a.extend(v);
            }
        }
        for (a, s) in whole.scores.iter_mut().zip(&b.scores) {
            a.add(s);
        }
        for (a, s) in whole.stats.iter_mut().zip(&b.stats) {
            for ch in 0..3 {
                a.objective[ch] += s.objective[ch];
                a.sample_objective[ch] += s.sample_objective[ch];
            }
            a.kkt_residual = a.kkt_residual.max(s.kkt_residual);
        }
        whole.counts.add(&b.counts);
    }
    let pixels = res.x as usize * res.y as usize;
    let c = &whole.counts;
    let sampled = c.sampled;
    for s in &mut whole.stats {
        for ch in 0..3 {
            s.objective[ch] /= pixels as f64;
            s.sample_objective[ch] /= sampled as f64;
        }
    }
    let film = |pixels: Vec<Vec3>| Film {
        resolution: res,
        pixels,
        dropped_samples: 0,
        camera_misses: 0,
    };
    let films = (whole.values.into_iter())
        .map(|set| set.into_iter().map(film).collect())
        .collect();
    let scores = (whole.scores.iter().zip(weights))
        .map(|(s, w)| s.scores(w, res, variant))
        .collect();
    Ok(StageOutput {
        snapshots: whole.snapshots,
        kept: whole.kept,
        films,
        scores,
        optimum: Optimum {
            objective: c.optimum.map(|o| o / sampled as f64),
            pixels: sampled,
            stride: whole.stride,
        },
        solver_seconds: c.solver_s,
        assembly_seconds: c.assembly_s,
        uniform_skipped: c.uniform,
        repeated_skipped: c.repeated,
        stats: whole.stats,
    })
}

/// One run's results as rows arrive: its kept values and its sums (its scores are the
/// pass's [`Scoring`]).
struct RunState {
    /// [kept snapshot][projector] values on the band's rows.
    values: Vec<Vec<Vec<Vec3>>>,
    totals: Totals,
}

impl RunState {
    fn new(plan: &RunPlan, d: &Display, rows: &Range<u32>) -> Self {
        let (res, m) = (d.screen.resolution, d.projector_count());
        let band_pixels = res.x as usize * rows.len();
        let values = (0..plan.kept.len())
            .map(|_| (0..m).map(|_| vec![Vec3::ZERO; band_pixels]).collect())
            .collect();
        let stats = (plan.snapshots.iter())
            .map(|&iteration| SnapshotStats {
                iteration,
                objective: [0.0; 3],
                kkt_residual: 0.0,
                sample_objective: [0.0; 3],
            })
            .collect();
        RunState {
            values,
            totals: Totals {
                stats,
                counts: Counts::default(),
            },
        }
    }

    fn absorb(&mut self, dy: usize, row: &Row) {
        self.totals.absorb(&mut self.values, dy, row);
    }

    fn finish(self, plan: &RunPlan, rows: Range<u32>, scores: Vec<ScoreSums>) -> BandOutput {
        let kept = plan.kept.iter().map(|&k| plan.snapshots[k]).collect();
        BandOutput {
            rows,
            snapshots: plan.snapshots.clone(),
            kept,
            values: self.values,
            scores,
            stats: self.totals.stats,
            counts: self.totals.counts,
            stride: plan.stride,
        }
    }
}

/// The snapshots asked for up to `iterations`, with 0 and `iterations`, ascending: those the
/// stage keeps.
pub fn snapshot_list(opts: &StageOptions) -> Vec<u32> {
    let mut snapshots: Vec<u32> = opts
        .snapshots
        .iter()
        .copied()
        .filter(|&s| s <= opts.iterations)
        .collect();
    snapshots.push(0);
    snapshots.push(opts.iterations);
    snapshots.sort_unstable();
    snapshots.dedup();
    snapshots
}
