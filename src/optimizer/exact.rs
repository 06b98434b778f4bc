//! `exact`: an active-set solve of the bounded quadratic to machine precision, the reference
//! of the tests and the "limit" in reports.
//!
//! A primal active-set method: Newton steps on the free variables (dense Cholesky of B
//! restricted to them, with iterative refinement; a ridge of 1e-14·max B_ii keeps singular
//! problems solvable), bounds joining and leaving the working set one at a time, then
//! coordinate sweeps to polish the last digits. The `active` solver runs the same method on
//! the band from a warm start.

use super::band::BandCholesky;
use super::{Problem, Solver, SolverOptions};

/// Type name for `--solver`.
pub const NAME: &str = "exact";

/// The active-set solver.
pub struct Exact;

/// Creates the solver (it always solves to the end).
pub fn create(_: &SolverOptions) -> Box<dyn Solver> {
    Box::new(Exact)
}

impl Solver for Exact {
    fn solve(
        &self,
        p: &Problem,
        ch: usize,
        c: &mut [f64],
        _warm: Option<&[f64]>,
        iterations: u32,
        at: &mut dyn FnMut(u32, &[f64]),
    ) {
        solve(p, ch, c);
        for t in 1..=iterations {
            at(t, c);
        }
    }
}

/// How the active-set method solves its Newton systems.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Linear {
    /// Dense Cholesky of the free block: the reference.
    Dense,
    /// Band Cholesky of the free block (it keeps B's bandwidth): O(n·b²).
    Band,
}

/// Solves channel `ch` of `p` in place from `c` to machine precision; returns the number of
/// active-set steps.
pub fn solve(p: &Problem, ch: usize, c: &mut [f64]) -> u32 {
    let steps = active_set(p, ch, c, Linear::Dense, u32::MAX, 0.0, &mut |_, _| {});
    polish(p, ch, c);
    steps
}

/// Release rounds of the band variant done in blocks, with projected Newton steps; then the
/// textbook rule. Blocks settle most display pixels at once, but on problems with many
/// bounds active they can keep trading the same variables.
const BLOCK_RELEASES: u32 = 8;
/// Steps of the band variant's block phase.
const BLOCK_STEPS: u32 = 16;

/// The primal active-set method (Nocedal and Wright, section 16.5) from `c`, at most
/// `max_steps` steps, calling `at(step, c)` after each: the working set holds variables fixed
/// at a bound; the Newton step on the rest is cut at the first bound it meets (which joins the
/// working set); when the step vanishes, the variable whose multiplier has the wrong sign
/// leaves the working set, and when none has, the point is optimal. The band variant also
/// stops at a face optimum whose KKT residual is at most `tolerance`.
pub fn active_set(
    p: &Problem,
    ch: usize,
    c: &mut [f64],
    linear: Linear,
    max_steps: u32,
    tolerance: f64,
    at: &mut dyn FnMut(u32, &[f64]),
) -> u32 {
    let n = c.len();
    for x in c.iter_mut() {
        *x = x.clamp(p.lo, p.hi);
    }
    let max_diag = (0..n).map(|i| p.b.diag(i)).fold(0.0, f64::max);
    if max_diag <= 0.0 {
        return 0;
    }
    let ridge = 1e-14 * max_diag;
    let g_tol = 1e-13 * (1.0 + p.beta[ch].iter().fold(0.0f64, |a, b| a.max(b.abs())) + max_diag);
    // Unseen variables (B_ii = 0) do not enter the objective: they stay where they are.
    let seen: Vec<bool> = (0..n).map(|i| p.b.diag(i) > 0.0).collect();
    let mut fixed: Vec<bool> = (0..n).map(|i| seen[i] && (c[i] <= p.lo || c[i] >= p.hi)).collect();
    // Dense (the reference) recomputes the gradient at every step and releases one bound at
    // a time, the textbook rule. The band variant carries the gradient (g += B·s for each
    // change s, one product per step) and releases all wrong-signed bounds at once for its
    // first releases, then falls back.
    let block = linear == Linear::Band;
    let mut w = Work::new(c);
    let mut free = Vec::with_capacity(n);
    // The Newton step on the free variables, and the band factor, reused from step to step.
    let (mut delta, mut chol) = (Vec::with_capacity(n), BandCholesky::default());
    p.gradient(ch, c, &mut w.g);
    let (mut steps, mut releases) = (0, 0u32);
    // After a full, unclipped Newton step the point is the optimum of its face (up to
    // rounding): the next Newton step would vanish, so the band variant releases at once
    // without factoring again.
    let mut face_optimal = false;
    let mut single = false;
    while steps < max_steps.min(50 * n as u32 + 50) {
        if !block {
            p.gradient(ch, c, &mut w.g);
        }
        if std::mem::take(&mut face_optimal) {
            // Releases are decided on the carried gradient; optimality only on a fresh one.
            let in_block = block_releases(block, single, releases, steps);
            if release(p, c, &w.g, &mut fixed, g_tol, in_block) {
                releases += 1;
                continue;
            }
            p.gradient(ch, c, &mut w.g);
            if release(p, c, &w.g, &mut fixed, g_tol, in_block) {
                releases += 1;
                continue;
            }
            if kkt_residual(p, c, &w.g) <= tolerance {
                break;
            }
            // Not within tolerance: confirm stationarity with a Newton step as usual.
        }
        let g = &w.g;
        free.clear();
        free.extend((0..n).filter(|&i| seen[i] && !fixed[i]));
        // Gradient at rounding level on the free set: its minimum is reached (a Newton step
        // here would only amplify rounding through near-singular directions).
        let stationary = free.iter().all(|&i| g[i].abs() <= g_tol);
        delta.clear();
        if !stationary {
            delta.extend(free.iter().map(|&i| -g[i]));
            let band = linear == Linear::Band && chol.refactor(&p.b, &free, ridge);
            if band {
                // No refinement: the fast solver needs descent directions, not the last digits.
                chol.solve(&mut delta);
            } else {
                match solve_dense(p, &free, &delta, ridge) {
                    Some(d) => delta.copy_from_slice(&d),
                    None => break,
                }
            }
        }
        let scale = 1.0 + free.iter().map(|&i| c[i].abs()).fold(0.0, f64::max);
        if stationary || delta.iter().all(|d| d.abs() <= 1e-13 * scale) {
            if block {
                // The carried gradient has drifted by rounding: decide on a fresh one.
                p.gradient(ch, c, &mut w.g);
            }
            let in_block = block_releases(block, single, releases, steps);
            if !release(p, c, &w.g, &mut fixed, g_tol, in_block) {
                break;
            }
            releases += 1;
            continue;
        }
        if block && !single {
            // Released bounds the coupled Newton step would cross at once: fixed again, all
            // together (the textbook method fixes them one zero-length step at a time). The
            // releases that follow are one at a time, which cannot cycle.
            let mut outward = false;
            for (k, &i) in free.iter().enumerate() {
                if (c[i] <= p.lo && delta[k] < 0.0) || (c[i] >= p.hi && delta[k] > 0.0) {
                    fixed[i] = true;
                    outward = true;
                }
            }
            if outward {
                single = true;
                continue;
            }
        }
        if block && releases <= BLOCK_RELEASES && steps < BLOCK_STEPS {
            // Projected Newton (Bertsekas): the step clipped to the box, halved until it
            // lowers the objective; every clipped variable joins the working set.
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..4 {
                for (k, &i) in free.iter().enumerate() {
                    w.target[i] = (c[i] + alpha * delta[k]).clamp(p.lo, p.hi);
                }
                accepted = w.descends(p, c);
                if accepted {
                    break;
                }
                alpha *= 0.5;
            }
            if accepted {
                face_optimal = alpha == 1.0 && free.iter().all(|&i| !w.clipped(p, i));
                w.take_step(c);
                for &i in &free {
                    fixed[i] = c[i] <= p.lo || c[i] >= p.hi;
                }
                steps += 1;
                at(steps, c);
                continue;
            }
        }
        let (alpha, blocking) = ratio_test(p, c, &free, &delta);
        for (k, &i) in free.iter().enumerate() {
            w.target[i] = (c[i] + alpha * delta[k]).clamp(p.lo, p.hi);
        }
        if let Some((k, bound)) = blocking {
            w.target[free[k]] = bound;
            fixed[free[k]] = true;
        }
        if block {
            face_optimal = alpha == 1.0 && blocking.is_none();
            w.step_product(p, c);
        }
        w.take_step(c);
        steps += 1;
        at(steps, c);
    }
    steps
}

/// Whether the next release frees every wrong-signed bound at once: only in the band
/// variant's block phase, and not once released bounds had to be fixed again (`single`).
fn block_releases(block: bool, single: bool, releases: u32, steps: u32) -> bool {
    block && !single && releases < BLOCK_RELEASES && steps < BLOCK_STEPS
}

/// max_i |c_i − clamp(c_i − g_i)| for the gradient g at c.
fn kkt_residual(p: &Problem, c: &[f64], g: &[f64]) -> f64 {
    c.iter()
        .zip(g)
        .map(|(x, g)| (x - (x - g).clamp(p.lo, p.hi)).abs())
        .fold(0.0, f64::max)
}

/// Frees the bounds whose multipliers have the wrong sign (at the lower bound g_i must be at
/// least 0, at the upper at most 0): all of them in `block` mode, else the worst one.
/// Returns whether any was wrong (if none, the point is optimal).
fn release(p: &Problem, c: &[f64], g: &[f64], fixed: &mut [bool], g_tol: f64, block: bool) -> bool {
    let multiplier = |i: usize| if c[i] <= p.lo { g[i] } else { -g[i] };
    let wrong = |i: &usize| fixed[*i] && multiplier(*i) < -g_tol;
    if block {
        let wrong: Vec<usize> = (0..c.len()).filter(wrong).collect();
        wrong.iter().for_each(|&i| fixed[i] = false);
        !wrong.is_empty()
    } else {
        let worst = (0..c.len()).filter(wrong).min_by(|&a, &b| multiplier(a).total_cmp(&multiplier(b)));
        worst.map(|i| fixed[i] = false).is_some()
    }
}

/// Buffers of one active-set solve: the gradient g = Bc − β (carried by the band variant),
/// the next point, and the step s to it with B·s.
struct Work {
    g: Vec<f64>,
    target: Vec<f64>,
    step: Vec<f64>,
    b_step: Vec<f64>,
}

impl Work {
    fn new(c: &[f64]) -> Self {
        let n = c.len();
        Work {
            g: vec![0.0; n],
            target: c.to_vec(),
            step: vec![0.0; n],
            b_step: vec![0.0; n],
        }
    }

    /// Whether the last target clipped variable i to a bound.
    fn clipped(&self, p: &Problem, i: usize) -> bool {
        self.target[i] <= p.lo || self.target[i] >= p.hi
    }

    /// s = target − c and B·s.
    fn step_product(&mut self, p: &Problem, c: &[f64]) {
        for ((s, t), x) in self.step.iter_mut().zip(&self.target).zip(c) {
            *s = t - x;
        }
        p.b.mul(&self.step, &mut self.b_step);
    }

    /// Whether the target lowers the objective, from L(c + s) − L(c) = 2gᵀs + sᵀBs (one
    /// product, and no cancellation against γ); leaves s and B·s for [`Work::take_step`].
    fn descends(&mut self, p: &Problem, c: &[f64]) -> bool {
        self.step_product(p, c);
        let change: f64 = (self.step.iter().zip(&self.g).zip(&self.b_step))
            .map(|((s, g), bs)| s * (2.0 * g + bs))
            .sum();
        change < 0.0
    }

    /// c = target, g += B·s (from the last [`Work::step_product`]; the dense variant
    /// recomputes g, and its b_step stays zero), and the target follows c.
    fn take_step(&mut self, c: &mut [f64]) {
        c.copy_from_slice(&self.target);
        for (g, bs) in self.g.iter_mut().zip(&self.b_step) {
            *g += bs;
        }
        self.b_step.fill(0.0);
    }
}

/// The largest α <= 1 keeping c + α·δ in the box, and the variable (index into `free`) and
/// bound that stop it.
fn ratio_test(p: &Problem, c: &[f64], free: &[usize], delta: &[f64]) -> (f64, Option<(usize, f64)>) {
    let mut alpha = 1.0;
    let mut blocking = None;
    for (k, &i) in free.iter().enumerate() {
        let d = delta[k];
        let room = if d < 0.0 {
            (p.lo - c[i]) / d
        } else if d > 0.0 {
            (p.hi - c[i]) / d
        } else {
            f64::INFINITY
        };
        if room < alpha {
            alpha = room.max(0.0);
            blocking = Some((k, if d < 0.0 { p.lo } else { p.hi }));
        }
    }
    (alpha, blocking)
}

/// Coordinate sweeps from the active-set point until the KKT residual reaches rounding level:
/// they fix what the ridge and rounding left, and cannot increase the objective.
fn polish(p: &Problem, ch: usize, c: &mut [f64]) {
    let scale = 1.0 + p.beta[ch].iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for _ in 0..1000 {
        if p.kkt_residual(ch, c) <= 1e-13 * scale {
            return;
        }
        super::pgs::sweep(p, ch, c);
    }
}

/// B restricted to `idx`, dense row-major, plus the ridge on the diagonal.
fn restrict(p: &Problem, idx: &[usize], ridge: f64) -> Vec<f64> {
    let m = idx.len();
    let mut a = vec![0.0; m * m];
    for (r, &i) in idx.iter().enumerate() {
        for (s, &j) in idx.iter().enumerate() {
            a[r * m + s] = p.b.get(i, j);
        }
        a[r * m + r] += ridge;
    }
    a
}

/// In-place dense Cholesky factor (lower), `None` if not positive definite.
fn cholesky(a: &mut [f64], m: usize) -> Option<()> {
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        if d <= 0.0 || !d.is_finite() {
            return None;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for k in 0..j {
                s -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = s / d;
        }
    }
    Some(())
}

fn cholesky_solve(l: &[f64], m: usize, b: &[f64]) -> Vec<f64> {
    let mut y = b.to_vec();
    for i in 0..m {
        for k in 0..i {
            y[i] -= l[i * m + k] * y[k];
        }
        y[i] /= l[i * m + i];
    }
    for i in (0..m).rev() {
        for k in i + 1..m {
            y[i] -= l[k * m + i] * y[k];
        }
        y[i] /= l[i * m + i];
    }
    y
}

/// B_FF·x for the free set `free`.
fn free_mul(p: &Problem, free: &[usize], x: &[f64]) -> Vec<f64> {
    let bw = p.b.bandwidth();
    (0..free.len())
        .map(|a| {
            let lo = a.saturating_sub(bw);
            let hi = (a + bw + 1).min(free.len());
            (lo..hi).map(|b| p.b.get(free[a], free[b]) * x[b]).sum()
        })
        .collect()
}

/// Solves (B_FF + ridge) x = rhs with `solve`, then refines twice against B_FF itself.
fn refined(p: &Problem, free: &[usize], rhs: &[f64], solve: impl Fn(&[f64]) -> Vec<f64>) -> Vec<f64> {
    let mut x = solve(rhs);
    for _ in 0..2 {
        let bx = free_mul(p, free, &x);
        let r: Vec<f64> = rhs.iter().zip(bx).map(|(a, b)| a - b).collect();
        for (xi, di) in x.iter_mut().zip(solve(&r)) {
            *xi += di;
        }
    }
    x
}

fn solve_dense(p: &Problem, free: &[usize], rhs: &[f64], ridge: f64) -> Option<Vec<f64>> {
    let m = free.len();
    let mut l = restrict(p, free, ridge);
    cholesky(&mut l, m)?;
    Some(refined(p, free, rhs, |b| cholesky_solve(&l, m, b)))
}

