//! `active` (also `fast`): a primal active-set method on the band (O(n·b²) per Newton step,
//! projected Newton steps, factor updates), started from the neighbouring pixel's solution
//! (from the given start where there is none). One iteration is one active-set step; it stops
//! at the optimum (or when the KKT residual is below tolerance).
//!
//! The method is `exact`'s (Nocedal and Wright, section 16.5), tuned for display pixels:
//! - the gradient is carried (g += B·s for each step s), not recomputed;
//! - until the first release, projected Newton steps (Bertsekas) that fix every variable
//!   they clip; releases one at a time, by the textbook rule (releasing every wrong-signed
//!   bound at once cost more directions than it saved: most such blocks had to be partly
//!   fixed again, docs/performance.md);
//! - after a full, unclipped Newton step the point is its face's optimum, so it releases at
//!   once, and stops there when the KKT residual is within tolerance;
//! - one product B·δ per Newton direction serves every step length tried along it;
//! - the factor is updated, not refactored, when the free set has only lost a variable or two
//!   or gained one (a release);
//! - its buffers live on the thread and serve every solve: a solve allocates nothing;
//! - with a gap (`--gap`), it stops once L − L* <= gap·L is certified: L* is at least the
//!   linear lower bound L(x) + min over the box of ∇L(x)ᵀ(y − x) at any point x (convexity),
//!   taken at every iterate and at every unclipped Newton point, the best one kept.

use crate::optimizer::band::BandLdlt;
use super::exact::{kkt_residual, ratio_test, release, solve_dense};
use crate::optimizer::{Problem, Solver, SolverOptions};
use std::cell::RefCell;

/// Most projected Newton steps before the textbook ratio steps take over (they also do
/// once a bound has been released).
const PROJECTED_STEPS: u32 = 16;

/// Type name for `--solver`.
pub const NAME: &str = "active";

/// The warm-started band active-set solver.
pub struct Active {
    tolerance: f64,
    gap: f64,
}

/// Creates the solver with the stage's KKT tolerance and gap.
pub fn create(opts: &SolverOptions) -> Box<dyn Solver> {
    Box::new(Active {
        tolerance: opts.tolerance,
        gap: opts.gap,
    })
}

thread_local! {
    static WORKSPACE: RefCell<Workspace> = RefCell::default();
}

impl Solver for Active {
    fn solve(
        &self,
        p: &Problem,
        ch: usize,
        c: &mut [f64],
        warm: Option<&[f64]>,
        iterations: u32,
        at: &mut dyn FnMut(u32, &[f64]),
    ) {
        for x in c.iter_mut() {
            *x = x.clamp(p.lo, p.hi);
        }
        // The neighbour's solution is usually at the same bounds as this pixel's optimum but
        // for a few projectors; across an edge it can be far worse than this pixel's own
        // start. Every step lowers the objective, so starting from the better of the two keeps
        // every iterate at or below the start.
        if let Some(w) = warm.filter(|w| p.objective_difference(ch, w, c) < 0.0) {
            c.copy_from_slice(w);
        }
        let last = WORKSPACE.with(|cell| match cell.try_borrow_mut() {
            Ok(mut w) => w.run(p, ch, c, iterations, self, at),
            // Only if `at` itself solves on this thread: then with buffers of its own.
            Err(_) => Workspace::default().run(p, ch, c, iterations, self, at),
        });
        for t in last + 1..=iterations {
            at(t, c);
        }
    }
}

/// max(a, b) for numbers (no NaN here: films with NaN are rejected on reading): one
/// instruction, where `f64::max` also handles NaN.
#[inline]
fn larger(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

/// max over y in [lo, hi] of g·(x − y): one projector's term of [`linear_gap`].
#[inline]
fn linear_term(p: &Problem, x: f64, g: f64) -> f64 {
    larger(g * (x - p.lo), g * (x - p.hi))
}

/// max over the box of ∇L(c)ᵀ(c − y) = 2 Σ_i g_i (c_i − lo or hi): L(c) − L* is at most
/// this, by convexity (the Frank-Wolfe gap).
fn linear_gap(p: &Problem, c: &[f64], g: &[f64]) -> f64 {
    2.0 * (c.iter().zip(g))
        .map(|(&x, &g)| linear_term(p, x, g))
        .sum::<f64>()
}

/// One solve's state, in buffers kept from solve to solve.
#[derive(Default)]
struct Workspace {
    /// g = Bc − β (half the gradient), carried from step to step.
    g: Vec<f64>,
    /// Whether variable i is in the working set (fixed at its bound).
    fixed: Vec<bool>,
    /// Whether some viewer sees projector i (B_ii > 0); the others stay where they are.
    seen: Vec<bool>,
    /// The variables not fixed, ascending.
    free: Vec<usize>,
    /// The Newton step on `free`.
    delta: Vec<f64>,
    /// The Newton step over all variables (zero off `free`) and B times it.
    direction: Vec<f64>,
    b_direction: Vec<f64>,
    /// The next point, the step s to it and B·s.
    target: Vec<f64>,
    step: Vec<f64>,
    b_step: Vec<f64>,
    factor: BandLdlt,
    /// B's span: every other variable is unseen.
    span: std::ops::Range<usize>,
}

/// What a pass of the loop found.
enum Newton {
    /// A step was taken.
    Stepped,
    /// The working set changed; no step.
    Changed,
    /// Optimal, or the Newton system could not be solved.
    Done,
}

/// Per-solve constants and counters of the loop.
struct State {
    ridge: f64,
    g_tol: f64,
    tolerance: f64,
    steps: u32,
    /// A bound has been released: the projected Newton steps are over.
    released: bool,
    /// After a full, unclipped Newton step: the point is optimal on its face.
    face_optimal: bool,
    /// L at the current point, carried with the steps (with the gap stop on).
    objective: f64,
    /// The best lower bound on L* found so far (with the gap stop on).
    lower: f64,
    /// Stop once L − lower <= gap · L.
    gap: f64,
}

impl State {
    /// Whether the gap stop is on and the bounds certify L − L* <= gap · L.
    fn certified(&self) -> bool {
        self.gap > 0.0 && self.objective - self.lower <= self.gap * self.objective
    }

    /// Whether the next step is a projected Newton step.
    fn projected(&self) -> bool {
        !self.released && self.steps < PROJECTED_STEPS
    }
}

impl Workspace {
    /// The active-set steps from `c`, at most `max_steps`, calling `at(step, c)` after each;
    /// returns the number of steps.
    fn run(
        &mut self,
        p: &Problem,
        ch: usize,
        c: &mut [f64],
        max_steps: u32,
        stop: &Active,
        at: &mut dyn FnMut(u32, &[f64]),
    ) -> u32 {
        let Some(mut s) = self.reset(p, ch, c, stop) else {
            return 0;
        };
        if s.certified() {
            return 0;
        }
        let limit = max_steps.min(50 * c.len() as u32 + 50);
        while s.steps < limit {
            let outcome = if std::mem::take(&mut s.face_optimal) {
                self.at_face_optimum(p, ch, c, &mut s)
            } else {
                self.newton(p, ch, c, &mut s)
            };
            match outcome {
                Newton::Stepped if s.certified() => {
                    at(s.steps, c);
                    break;
                }
                Newton::Stepped => at(s.steps, c),
                Newton::Changed => {}
                Newton::Done => break,
            }
        }
        s.steps
    }

    /// Sizes the buffers for `c` (inside the box: the caller clamped it), fixes the bounds it
    /// sits on and takes the gradient; `None` if there is nothing to solve: B is zero, or `c`
    /// is within tolerance already.
    fn reset(&mut self, p: &Problem, ch: usize, c: &[f64], stop: &Active) -> Option<State> {
        let n = c.len();
        let r = p.b.span();
        // Buffers sized once: the loops read them only on the span, where each solve writes
        // them before it reads them (`target` excepted: it starts as c).
        self.seen.resize(n, false);
        self.fixed.resize(n, false);
        for v in [
            &mut self.g,
            &mut self.step,
            &mut self.b_step,
            &mut self.direction,
            &mut self.b_direction,
        ] {
            v.resize(n, 0.0);
        }
        let mut max_diag = 0.0;
        for i in r.clone() {
            let d = p.b.diag(i);
            max_diag = larger(max_diag, d);
            self.seen[i] = d > 0.0;
            self.fixed[i] = self.seen[i] && (c[i] <= p.lo || c[i] >= p.hi);
        }
        if max_diag <= 0.0 {
            return None;
        }
        p.gradient(ch, c, &mut self.g);
        // The KKT residual, and L and its linear lower bound (for the gap stop), in one pass.
        let (mut kkt, mut l, mut gap) = (0.0, p.gamma[ch], 0.0);
        for i in r.clone() {
            let (x, g) = (c[i], self.g[i]);
            kkt = larger(kkt, p.kkt_term(x, g));
            l += x * (g - p.beta[ch][i]);
            gap += linear_term(p, x, g);
        }
        if kkt <= stop.tolerance {
            return None;
        }
        self.span = r;
        self.target.clear();
        self.target.extend_from_slice(c);
        // A new B: the last solve's factor is no base for updates.
        self.factor.forget();
        let (objective, lower) = if stop.gap > 0.0 {
            (l, l - 2.0 * gap)
        } else {
            (0.0, f64::NEG_INFINITY)
        };
        let beta_max = p.beta[ch].iter().fold(0.0, |a, b| larger(a, b.abs()));
        Some(State {
            ridge: 1e-14 * max_diag,
            g_tol: 1e-13 * (1.0 + beta_max + max_diag),
            tolerance: stop.tolerance,
            steps: 0,
            released: false,
            face_optimal: false,
            objective,
            lower,
            gap: stop.gap,
        })
    }

    /// At a face's optimum: releases decided on the carried gradient, optimality only on a
    /// fresh one; stops within tolerance, else confirms stationarity with a Newton step.
    fn at_face_optimum(&mut self, p: &Problem, ch: usize, c: &mut [f64], s: &mut State) -> Newton {
        if self.release(p, c, s) {
            return Newton::Changed;
        }
        p.gradient(ch, c, &mut self.g);
        if self.release(p, c, s) {
            return Newton::Changed;
        }
        let r = self.span.clone();
        if kkt_residual(p, &c[r.clone()], &self.g[r]) <= s.tolerance {
            return Newton::Done;
        }
        self.newton(p, ch, c, s)
    }

    /// Frees the bound with the most wrong-signed multiplier, if any; whether one was.
    fn release(&mut self, p: &Problem, c: &[f64], s: &mut State) -> bool {
        let r = self.span.clone();
        let fixed = &mut self.fixed[r.clone()];
        let freed = release(p, &c[r.clone()], &self.g[r], fixed, s.g_tol);
        s.released |= freed;
        freed
    }

    /// One pass: the Newton step on the free variables, then a release if it vanishes, or
    /// the step itself.
    fn newton(&mut self, p: &Problem, ch: usize, c: &mut [f64], s: &mut State) -> Newton {
        self.free.clear();
        self.free
            .extend(self.span.clone().filter(|&i| self.seen[i] && !self.fixed[i]));
        // Gradient at rounding level on the free set: its minimum is reached (a Newton step
        // here would only amplify rounding through near-singular directions).
        let stationary = self.free.iter().all(|&i| self.g[i].abs() <= s.g_tol);
        if !stationary && !self.newton_direction(p, s.ridge) {
            return Newton::Done;
        }
        let scale = 1.0 + self.free.iter().map(|&i| c[i].abs()).fold(0.0, larger);
        if stationary || self.delta.iter().all(|d| d.abs() <= 1e-13 * scale) {
            // The carried gradient has drifted by rounding: decide on a fresh one.
            p.gradient(ch, c, &mut self.g);
            return if self.release(p, c, s) {
                Newton::Changed
            } else {
                Newton::Done
            };
        }
        self.direction_product(p);
        self.newton_bound(p, c, s);
        if s.projected() && self.projected_step(p, c, s) {
            return Newton::Stepped;
        }
        self.ratio_step(p, c, s);
        Newton::Stepped
    }

    /// δ = −(B_FF + ridge)⁻¹ g_F into `delta` (band LDLᵀ, dense if that fails); false if
    /// neither can solve it.
    fn newton_direction(&mut self, p: &Problem, ridge: f64) -> bool {
        self.delta.clear();
        self.delta.extend(self.free.iter().map(|&i| -self.g[i]));
        // Most passes fix one or two more bounds than the last, or release one: the factor is
        // updated.
        if self.factor.update(&p.b, &self.free, ridge) {
            // No refinement: the steps need descent directions, not the last digits.
            self.factor.solve(&mut self.delta);
            return true;
        }
        match solve_dense(p, &self.free, &self.delta, ridge) {
            Some(d) => {
                self.delta.copy_from_slice(&d);
                true
            }
            None => false,
        }
    }

    /// Projected Newton (Bertsekas): the step clipped to the box, halved until it lowers
    /// the objective; every clipped variable joins the working set. False if no halving
    /// descends.
    fn projected_step(&mut self, p: &Problem, c: &mut [f64], s: &mut State) -> bool {
        let mut alpha = 1.0;
        for _ in 0..4 {
            for (&i, &d) in self.free.iter().zip(&self.delta) {
                self.target[i] = (c[i] + alpha * d).clamp(p.lo, p.hi);
            }
            if let Some(change) = self.descends(p, c, alpha) {
                let clipped = |i: &usize| self.target[*i] <= p.lo || self.target[*i] >= p.hi;
                s.face_optimal = alpha == 1.0 && !self.free.iter().any(clipped);
                self.take_step(c);
                self.bound_after_step(p, c, s, change);
                for &i in &self.free {
                    self.fixed[i] = c[i] <= p.lo || c[i] >= p.hi;
                }
                s.steps += 1;
                return true;
            }
            alpha *= 0.5;
        }
        false
    }

    /// The Newton step cut at the first bound it meets, which joins the working set.
    fn ratio_step(&mut self, p: &Problem, c: &mut [f64], s: &mut State) {
        let (alpha, blocking) = ratio_test(p, c, &self.free, &self.delta);
        for (&i, &d) in self.free.iter().zip(&self.delta) {
            self.target[i] = (c[i] + alpha * d).clamp(p.lo, p.hi);
        }
        if let Some((k, bound)) = blocking {
            self.target[self.free[k]] = bound;
            self.fixed[self.free[k]] = true;
        }
        s.face_optimal = alpha == 1.0 && blocking.is_none();
        self.step_product(p, c, alpha);
        let change = self.change();
        self.take_step(c);
        self.bound_after_step(p, c, s, change);
        s.steps += 1;
    }

    /// δ over all variables and B·δ: one product per direction, however many step lengths
    /// are tried.
    fn direction_product(&mut self, p: &Problem) {
        self.direction[self.span.clone()].fill(0.0);
        for (&i, &d) in self.free.iter().zip(&self.delta) {
            self.direction[i] = d;
        }
        p.b.mul(&self.direction, &mut self.b_direction);
    }

    /// s = target − c, and B·s = α·B·δ plus B's columns times what the box took off the
    /// entries it clipped (the target of the step of length `alpha` along δ).
    fn step_product(&mut self, p: &Problem, c: &[f64], alpha: f64) {
        let r = self.span.clone();
        let (step, target) = (&mut self.step[r.clone()], &self.target[r.clone()]);
        for ((s, t), x) in step.iter_mut().zip(target).zip(&c[r.clone()]) {
            *s = t - x;
        }
        for (bs, bd) in self.b_step[r.clone()].iter_mut().zip(&self.b_direction[r]) {
            *bs = alpha * bd;
        }
        for (&i, &d) in self.free.iter().zip(&self.delta) {
            let unclipped = c[i] + alpha * d;
            if self.target[i] != unclipped {
                p.b.add_column(i, self.target[i] - unclipped, &mut self.b_step);
            }
        }
    }

    /// Whether the target lowers the objective, from L(c + s) − L(c) = 2gᵀs + sᵀBs (no
    /// cancellation against γ); leaves s and B·s for [`Self::take_step`].
    fn descends(&mut self, p: &Problem, c: &[f64], alpha: f64) -> Option<f64> {
        self.step_product(p, c, alpha);
        let change = self.change();
        (change < 0.0).then_some(change)
    }

    /// L(c + s) − L(c) = 2gᵀs + sᵀBs for the last [`Self::step_product`].
    fn change(&self) -> f64 {
        let r = self.span.clone();
        (self.step[r.clone()].iter().zip(&self.g[r.clone()]).zip(&self.b_step[r]))
            .map(|((s, g), bs)| s * (2.0 * g + bs))
            .sum()
    }

    /// Raises the lower bound with the one at the unclipped Newton point z = c + δ:
    /// L* >= L(z) + min over the box of ∇L(z)ᵀ(y − z), by convexity (z need not be feasible).
    /// Only with the gap stop on.
    fn newton_bound(&mut self, p: &Problem, c: &[f64], s: &mut State) {
        if s.gap <= 0.0 {
            return;
        }
        let mut lz = s.objective;
        let mut lin = 0.0;
        for i in self.span.clone() {
            let (d, bd) = (self.direction[i], self.b_direction[i]);
            lz += d * (2.0 * self.g[i] + bd);
            let (z, gz) = (c[i] + d, self.g[i] + bd);
            lin -= linear_term(p, z, gz);
        }
        s.lower = s.lower.max(lz + 2.0 * lin);
    }

    /// After a step (with the gap stop on): L carried and the linear bound at the new point.
    fn bound_after_step(&mut self, p: &Problem, c: &[f64], s: &mut State, change: f64) {
        if s.gap <= 0.0 {
            return;
        }
        s.objective += change;
        let r = self.span.clone();
        s.lower = s.lower.max(s.objective - linear_gap(p, &c[r.clone()], &self.g[r]));
    }

    /// c = target and g += B·s, from the last [`Self::step_product`].
    fn take_step(&mut self, c: &mut [f64]) {
        let r = self.span.clone();
        c[r.clone()].copy_from_slice(&self.target[r.clone()]);
        for (g, bs) in self.g[r.clone()].iter_mut().zip(&self.b_step[r]) {
            *g += bs;
        }
    }
}
