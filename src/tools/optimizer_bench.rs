//! `parallax bench optimize`: objective excess ε = (L − L*)/L* against solver wall time, on
//! problems assembled once from a display run's films.

use crate::display::Display;
use crate::optimizer::{
    assemble, exact, plan_channel, solver, AssembleOptions, ChannelPlan, Problem, Scratch,
    SolverOptions,
};
use crate::render::film::Film;
use rayon::prelude::*;
use std::time::Instant;

/// One measurement: a solver run for a number of iterations on every sampled problem.
#[derive(Clone, Debug)]
pub struct Point {
    /// Solver name.
    pub solver: String,
    /// The solve skips the run used.
    pub skips: SolveSkips,
    /// Iterations asked for.
    pub iterations: u32,
    /// The solver's certified-gap stop ([`SolverOptions::gap`]; 0: off).
    pub gap: f64,
    /// Wall seconds for all sampled problems and channels.
    pub seconds: f64,
    /// (ΣL − ΣL*)/ΣL* over the sample.
    pub epsilon: f64,
    /// ΣL over the sample's pixels and channels.
    pub objective: f64,
}

/// The stage's solve skips, as a bench run uses them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SolveSkips {
    /// Uniform pixel channels take their closed form ([`crate::optimizer::uniform_optimum`]).
    pub uniform: bool,
    /// A channel repeating an earlier one's solve reuses it ([`super::repeated_channel`]).
    pub repeated: bool,
    /// No step computed after a fixed point ([`SolverOptions::skip_fixed_points`]).
    pub fixed_points: bool,
}

impl SolveSkips {
    /// Every skip.
    pub const ALL: SolveSkips = SolveSkips {
        uniform: true,
        repeated: true,
        fixed_points: true,
    };
    /// No skip: every channel solved and every step computed, as the authors did.
    pub const NONE: SolveSkips = SolveSkips {
        uniform: false,
        repeated: false,
        fixed_points: false,
    };
    /// Only the repeated-channel skip.
    pub const REPEATED: SolveSkips = SolveSkips {
        uniform: false,
        repeated: true,
        fixed_points: false,
    };
    /// The skips that leave every solver's iterates unchanged: repeated channels and fixed
    /// points.
    pub const EXACT: SolveSkips = SolveSkips {
        uniform: false,
        repeated: true,
        fixed_points: true,
    };

    /// How tables name the combination: the skips that are on, or "none".
    pub fn label(self) -> String {
        let on = [
            (self.uniform, "uniform"),
            (self.repeated, "repeated"),
            (self.fixed_points, "fixed points"),
        ];
        let names: Vec<&str> = on.iter().filter(|(o, _)| *o).map(|(_, n)| *n).collect();
        match names.is_empty() {
            true => "none".to_string(),
            false => names.join(", "),
        }
    }
}

/// The sampled problems with their starts and optimum.
pub struct Sample {
    problems: Vec<(Problem, [Vec<f64>; 3])>,
    /// Per problem and channel, the closed-form optimum where the ground truth is uniform.
    uniform: Vec<[Option<f64>; 3]>,
    l_star: f64,
    /// Seconds to assemble the sample.
    pub assembly_s: f64,
    /// Seconds of the exact solves.
    pub exact_s: f64,
}

impl Sample {
    /// Number of sampled pixels.
    pub fn len(&self) -> usize {
        self.problems.len()
    }

    /// Pixel channels of the sample whose ground truth is uniform.
    pub fn uniform_count(&self) -> usize {
        self.uniform
            .iter()
            .flatten()
            .filter(|u| u.is_some())
            .count()
    }

    /// Unknowns per problem (the display's projectors; every problem has as many).
    fn unknowns(&self) -> usize {
        self.problems.first().map_or(0, |(p, _)| p.n())
    }

    /// Whether the sample is empty.
    pub fn is_empty(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Assembles the problems of whole rows, evenly strided, about `pixels` pixels in all (so
/// that warm starts come from true neighbours, as in the stage), and their optimum.
pub fn sample(
    d: &Display,
    gts: &[Film],
    initial: &[Film],
    pixels: usize,
    assembly: AssembleOptions,
) -> Sample {
    let res = d.screen.resolution;
    let (w, h) = (res.x as usize, res.y as usize);
    let rows = pixels.div_ceil(w).clamp(1, h);
    let indices: Vec<usize> = (0..rows)
        .flat_map(|r| {
            let y = r * h / rows;
            y * w..(y + 1) * w
        })
        .collect();
    let t = Instant::now();
    let problems: Vec<(Problem, [Vec<f64>; 3])> = indices
        .par_iter()
        .map_init(Scratch::default, |s, &idx| {
            let (x, y) = ((idx % res.x as usize) as u32, (idx / res.x as usize) as u32);
            let p = assemble(d, gts, x, y, assembly, s);
            let start = std::array::from_fn(|ch| {
                initial.iter().map(|f| f.pixels[idx][ch] as f64).collect()
            });
            (p, start)
        })
        .collect();
    let assembly_s = t.elapsed().as_secs_f64();
    let uniform = indices
        .iter()
        .zip(&problems)
        .map(|(&idx, (p, _))| {
            std::array::from_fn(|ch| crate::optimizer::uniform_optimum(gts, idx, ch, p.lo, p.hi))
        })
        .collect();
    let t = Instant::now();
    let l_star = ordered_sum(problems.par_iter().map(|(p, start)| {
        (0..3)
            .map(|ch| {
                let mut c = start[ch].clone();
                exact::solve(p, ch, &mut c);
                p.objective(ch, &c)
            })
            .sum::<f64>()
    }));
    Sample {
        problems,
        uniform,
        l_star,
        assembly_s,
        exact_s: t.elapsed().as_secs_f64(),
    }
}

/// The sum of per-pixel values computed in parallel, added in pixel order: rayon's own sum
/// groups the terms as the work was split, which depends on the threads and the run.
fn ordered_sum(values: impl IndexedParallelIterator<Item = f64>) -> f64 {
    values.collect::<Vec<f64>>().iter().sum()
}

/// Timed runs per point; the point keeps the quickest (the runs are identical, so the others
/// measure only what else the machine was doing).
pub const REPEATS: usize = 3;

/// One configuration a bench run measures.
#[derive(Clone, Copy, Debug)]
pub struct Run<'a> {
    /// Solver name (`fast` allowed).
    pub solver: &'a str,
    /// The stage's solve skips to use.
    pub skips: SolveSkips,
    /// Iterations.
    pub iterations: u32,
    /// The solver's options (its fixed-point skip is taken from `skips`).
    pub opts: SolverOptions,
}

impl<'a> Run<'a> {
    /// `solver` with the bench's [`TOLERANCE`] and no gap stop.
    pub fn new(solver: &'a str, skips: SolveSkips, iterations: u32) -> Self {
        Run {
            solver,
            skips,
            iterations,
            opts: SolverOptions {
                tolerance: TOLERANCE,
                ..Default::default()
            },
        }
    }
}

/// Runs `run` on every problem of the sample (from the ray-traced start, warm starts along
/// the sample's order as in the stage) and measures it: the best of [`REPEATS`] runs.
pub fn measure(s: &Sample, run: Run) -> crate::Result<Point> {
    let mut points = measure_many(s, &[run])?;
    Ok(points.remove(0))
}

/// [`measure`] for every run of `runs`, timed in [`REPEATS`] rounds over all of them: a slow
/// spell of a shared machine then falls on every point alike, not on the few measured during
/// it, and ratios between points stay fair.
pub fn measure_many(s: &Sample, runs: &[Run]) -> crate::Result<Vec<Point>> {
    let solvers = (runs.iter())
        .map(|r| {
            // The fixed-point skip is the solver's: taken from the run's skips, its one source.
            let opts = SolverOptions {
                skip_fixed_points: r.skips.fixed_points,
                ..r.opts
            };
            solver(r.solver, &opts)
        })
        .collect::<crate::Result<Vec<_>>>()?;
    let mut seconds = vec![f64::INFINITY; runs.len()];
    let mut objective = vec![0.0; runs.len()];
    // One buffer for every run's solutions: a run allocates nothing per pixel.
    let mut solutions = Vec::new();
    for round in 0..REPEATS {
        for (k, (run, solver)) in runs.iter().zip(&solvers).enumerate() {
            let t = Instant::now();
            solve_all(
                s,
                solver.as_ref(),
                run.iterations,
                run.skips,
                &mut solutions,
            );
            seconds[k] = seconds[k].min(t.elapsed().as_secs_f64());
            if round + 1 < REPEATS {
                continue;
            }
            // The objectives are the measurement, not the solve: outside the timed part, and
            // once (every round gives the same solutions).
            objective[k] = ordered_sum(
                (s.problems
                    .par_iter()
                    .zip(solutions.par_chunks(3 * s.unknowns())))
                .map(|((p, _), c)| {
                    (0..3)
                        .map(|ch| p.objective(ch, &c[ch * p.n()..(ch + 1) * p.n()]))
                        .sum::<f64>()
                }),
            );
        }
    }
    let point = |k: usize| {
        let run = runs[k];
        Point {
            solver: crate::optimizer::resolve_name(run.solver).to_string(),
            skips: run.skips,
            iterations: run.iterations,
            gap: run.opts.gap,
            seconds: seconds[k],
            epsilon: (objective[k] - s.l_star) / s.l_star,
            objective: objective[k],
        }
    };
    Ok((0..runs.len()).map(point).collect())
}

/// Pixels per task of [`solve_all`].
const CHUNK: usize = 80;

/// Every problem of the sample solved into `out` (pixel after pixel, channel after channel),
/// in chunks of consecutive pixels, each chunk warm-starting along itself.
fn solve_all(
    s: &Sample,
    solver: &dyn crate::optimizer::Solver,
    iterations: u32,
    skips: SolveSkips,
    out: &mut Vec<f64>,
) {
    let m = s.unknowns();
    out.resize(s.len() * 3 * m, 0.0);
    out.par_chunks_mut(CHUNK * 3 * m)
        .zip(s.problems.par_chunks(CHUNK))
        .zip(s.uniform.par_chunks(CHUNK))
        // One task per chunk: their costs differ by 10× (uniform rows against busy ones), and
        // rayon's adaptive splitting left the two threads unevenly loaded.
        .with_max_len(1)
        .for_each(|((out, chunk), uniform)| {
            for (j, ((p, starts), u)) in chunk.iter().zip(uniform).enumerate() {
                let (done, rest) = out.split_at_mut(j * 3 * m);
                // The previous pixel's solutions, as in the stage.
                let prev = (j > 0).then(|| &done[(j - 1) * 3 * m..]);
                let warms: [Option<&[f64]>; 3] =
                    std::array::from_fn(|ch| prev.map(|v| &v[ch * m..(ch + 1) * m]));
                let solved = &mut rest[..3 * m];
                for ch in 0..3 {
                    let uniform = u[ch].filter(|_| skips.uniform);
                    let range = ch * m..(ch + 1) * m;
                    match plan_channel(uniform, skips.repeated, p, ch, starts, &warms) {
                        ChannelPlan::Uniform(v) => solved[range].fill(v),
                        ChannelPlan::Repeat(from) => {
                            solved.copy_within(from * m..(from + 1) * m, ch * m)
                        }
                        ChannelPlan::Solve => {
                            let c = &mut solved[range];
                            c.copy_from_slice(&starts[ch]);
                            solver.solve(p, ch, c, warms[ch], iterations, &mut |_, _| {});
                        }
                    }
                }
            }
        });
}

/// The KKT tolerance of every bench run: the solvers that stop early run to the optimum
/// unless their gap stop ends them first.
pub const TOLERANCE: f64 = 1e-9;

/// The benchmark's solver runs (name, skips, gap): `paper` as the authors ran it (no skip)
/// and with the exact skips (repeated channels, fixed points), `fast` with both skips and with none, `fast`
/// with both and the gap stop at 1e-3 (each pixel channel certified within 0.1% of its
/// optimum), `pgs` with both.
pub const RUNS: [(&str, SolveSkips, f64); 6] = [
    ("paper", SolveSkips::NONE, 0.0),
    ("paper", SolveSkips::EXACT, 0.0),
    ("fast", SolveSkips::ALL, 0.0),
    ("fast", SolveSkips::NONE, 0.0),
    ("fast", SolveSkips::ALL, 1e-3),
    ("pgs", SolveSkips::ALL, 0.0),
];

/// How tables name a solver run: the name, with its gap stop if any.
pub fn run_label(solver: &str, gap: f64) -> String {
    if gap > 0.0 {
        format!("{solver}, gap {gap:e}")
    } else {
        solver.to_string()
    }
}

/// Measures every run of [`RUNS`] at every iteration count ([`measure_many`]); the points in
/// that order.
pub fn measure_all(s: &Sample, iterations: &[u32]) -> crate::Result<Vec<Point>> {
    let runs: Vec<Run> = (RUNS.iter())
        .flat_map(|&(solver, skips, gap)| {
            iterations.iter().map(move |&iterations| {
                let mut run = Run::new(solver, skips, iterations);
                run.opts.gap = gap;
                run
            })
        })
        .collect();
    measure_many(s, &runs)
}

/// 100 `paper` iterations with `paper_skips` and the quickest `fast` point (any gap stop) at
/// ε ≤ 1e-3 with `fast_skips`, if both were measured.
pub fn speed_up(
    points: &[Point],
    fast_skips: SolveSkips,
    paper_skips: SolveSkips,
) -> Option<(&Point, &Point)> {
    let paper = points
        .iter()
        .find(|p| p.solver == "paper" && p.skips == paper_skips && p.iterations == 100)?;
    let fast = points
        .iter()
        .filter(|p| {
            p.solver == crate::optimizer::FAST && p.skips == fast_skips && p.epsilon <= 1e-3
        })
        .min_by(|a, b| a.seconds.total_cmp(&b.seconds))?;
    Some((paper, fast))
}

/// How reports state a [`speed_up`] (`fast` over `paper`), up to its ratio: "speed-up of
/// `fast` (skips: …) to ε ≤ 1e-3 (…) over 100 `paper` iterations (…)".
pub fn speed_up_text(paper: &Point, fast: &Point) -> String {
    format!(
        "speed-up of `{}` (skips: {}) to ε ≤ 1e-3 ({} iterations, {:.4} s, ε {}) over 100 \
         `paper` iterations (skips: {}; {:.4} s, ε {})",
        run_label("fast", fast.gap),
        fast.skips.label(),
        fast.iterations,
        fast.seconds,
        epsilon_text(fast.epsilon),
        paper.skips.label(),
        paper.seconds,
        epsilon_text(paper.epsilon)
    )
}

/// ε as printed: at the optimum, L − L* is rounding (of either sign, about 1e-14 of L*), so
/// values below 1e-12 in size are printed as such rather than as a negative excess.
pub fn epsilon_text(epsilon: f64) -> String {
    if epsilon.abs() < 1e-12 {
        "< 1e-12 (rounding)".to_string()
    } else {
        format!("{epsilon:.3e}")
    }
}

/// The speed-ups every report states: `fast` with every skip and with none over `paper` as
/// the authors ran it, and `fast` with every skip over `paper` with the exact skips.
pub const SPEED_UPS: [(SolveSkips, SolveSkips); 3] = [
    (SolveSkips::ALL, SolveSkips::NONE),
    (SolveSkips::NONE, SolveSkips::NONE),
    (SolveSkips::ALL, SolveSkips::EXACT),
];

#[cfg(test)]
mod tests {
    #[test]
    fn rounding_is_printed_as_rounding() {
        assert_eq!(super::epsilon_text(-2.4e-14), "< 1e-12 (rounding)");
        assert_eq!(super::epsilon_text(3.0e-14), "< 1e-12 (rounding)");
        assert_eq!(super::epsilon_text(1.25e-3), "1.250e-3");
    }
}
