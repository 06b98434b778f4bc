//! `parallax bench optimize`: objective excess ε = (L − L*)/L* against solver wall time, on
//! problems assembled once from a display run's films.

use super::{assemble, exact, solver, AssembleOptions, Problem, Scratch, SolverOptions};
use crate::display::Display;
use crate::film::Film;
use rayon::prelude::*;
use std::time::Instant;

/// One measurement: a solver run for a number of iterations on every sampled problem.
#[derive(Clone, Debug)]
pub struct Point {
    /// Solver name.
    pub solver: String,
    /// Whether uniform pixels took their closed form.
    pub skip_uniform: bool,
    /// Iterations asked for.
    pub iterations: u32,
    /// Wall seconds for all sampled problems and channels.
    pub seconds: f64,
    /// (ΣL − ΣL*)/ΣL* over the sample.
    pub epsilon: f64,
    /// ΣL over the sample's pixels and channels.
    pub objective: f64,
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
            std::array::from_fn(|ch| super::uniform_optimum(gts, idx, ch, p.lo, p.hi))
        })
        .collect();
    let t = Instant::now();
    let l_star = problems
        .par_iter()
        .map(|(p, start)| {
            (0..3)
                .map(|ch| {
                    let mut c = start[ch].clone();
                    exact::solve(p, ch, &mut c);
                    p.objective(ch, &c)
                })
                .sum::<f64>()
        })
        .sum();
    Sample {
        problems,
        uniform,
        l_star,
        assembly_s,
        exact_s: t.elapsed().as_secs_f64(),
    }
}

/// Runs `name` for `iterations` on every problem of the sample (from the ray-traced start,
/// warm starts along the sample's order as in the stage) and measures it; `skip_uniform` as
/// in the stage.
pub fn measure(
    s: &Sample,
    name: &str,
    iterations: u32,
    tolerance: f64,
    skip_uniform: bool,
) -> crate::Result<Point> {
    let solver = solver(name, &SolverOptions { tolerance })?;
    let t = Instant::now();
    // Chunks of consecutive pixels, each chunk warm-starting along itself.
    let solutions: Vec<[Vec<f64>; 3]> = s
        .problems
        .par_chunks(80)
        .zip(s.uniform.par_chunks(80))
        .flat_map_iter(|(chunk, uniform)| {
            let mut warm: [Option<Vec<f64>>; 3] = [None, None, None];
            let mut out = Vec::with_capacity(chunk.len());
            for ((p, start), u) in chunk.iter().zip(uniform) {
                let solved: [Vec<f64>; 3] = std::array::from_fn(|ch| {
                    let mut c = start[ch].clone();
                    match u[ch].filter(|_| skip_uniform) {
                        Some(v) => c.fill(v),
                        None => {
                            let w = warm[ch].as_deref();
                            solver.solve(p, ch, &mut c, w, iterations, &mut |_, _| {})
                        }
                    }
                    c
                });
                warm = solved.clone().map(Some);
                out.push(solved);
            }
            out
        })
        .collect();
    let seconds = t.elapsed().as_secs_f64();
    // The objectives are the measurement, not the solve: outside the timed part.
    let l: f64 = (s.problems.par_iter().zip(&solutions))
        .map(|((p, _), c)| (0..3).map(|ch| p.objective(ch, &c[ch])).sum::<f64>())
        .sum();
    Ok(Point {
        solver: super::resolve_name(name).to_string(),
        skip_uniform,
        iterations,
        seconds,
        epsilon: (l - s.l_star) / s.l_star,
        objective: l,
    })
}

/// The benchmark's solver runs: `paper` as the authors ran it (no skip), `fast` with and
/// without the uniform skip, `pgs`.
pub const RUNS: [(&str, bool); 4] = [
    ("paper", false),
    ("fast", true),
    ("fast", false),
    ("pgs", true),
];

/// Measures every run of [`RUNS`] at every iteration count, in that order.
pub fn measure_all(s: &Sample, iterations: &[u32]) -> crate::Result<Vec<Point>> {
    let mut points = Vec::new();
    for (name, skip) in RUNS {
        for &it in iterations {
            points.push(measure(s, name, it, 1e-9, skip)?);
        }
    }
    Ok(points)
}

/// 100 `paper` iterations and the quickest `fast` point at ε ≤ 1e-3 with the uniform skip
/// as given, if both were measured.
pub fn speed_up(points: &[Point], skip_uniform: bool) -> Option<(&Point, &Point)> {
    let paper = points
        .iter()
        .find(|p| p.solver == "paper" && p.iterations == 100)?;
    let fast = points
        .iter()
        .filter(|p| p.solver == super::FAST && p.skip_uniform == skip_uniform && p.epsilon <= 1e-3)
        .min_by(|a, b| a.seconds.total_cmp(&b.seconds))?;
    Some((paper, fast))
}
