//! `exact`: an active-set solve of the bounded quadratic to machine precision, the reference
//! of the tests and the "limit" in reports.
//!
//! A primal active-set method: Newton steps on the free variables (dense Cholesky of B
//! restricted to them, with iterative refinement; a ridge of 1e-14·max B_ii keeps singular
//! problems solvable), bounds joining and leaving the working set one at a time, then
//! coordinate sweeps to polish the last digits. The `active` solver runs a variant of it
//! tuned for display pixels, on the band.

use crate::optimizer::{Problem, Solver, SolverOptions};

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

/// Solves channel `ch` of `p` in place from `c` to machine precision; returns the number of
/// active-set steps.
pub fn solve(p: &Problem, ch: usize, c: &mut [f64]) -> u32 {
    let steps = active_set(p, ch, c);
    polish(p, ch, c);
    steps
}

/// The primal active-set method (Nocedal and Wright, section 16.5) from `c`: the working set
/// holds variables fixed at a bound; the Newton step on the rest is cut at the first bound it
/// meets (which joins the working set); when the step vanishes, the variable whose multiplier
/// has the most wrong sign leaves the working set, and when none has, the point is optimal.
fn active_set(p: &Problem, ch: usize, c: &mut [f64]) -> u32 {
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
    let mut g = vec![0.0; n];
    let mut steps = 0;
    while steps < 50 * n as u32 + 50 {
        p.gradient(ch, c, &mut g);
        let free: Vec<usize> = (0..n).filter(|&i| seen[i] && !fixed[i]).collect();
        // Gradient at rounding level on the free set: its minimum is reached (a Newton step
        // here would only amplify rounding through near-singular directions).
        let stationary = free.iter().all(|&i| g[i].abs() <= g_tol);
        let mut delta: Vec<f64> = Vec::new();
        if !stationary {
            let rhs: Vec<f64> = free.iter().map(|&i| -g[i]).collect();
            match solve_dense(p, &free, &rhs, ridge) {
                Some(d) => delta = d,
                None => break,
            }
        }
        let scale = 1.0 + free.iter().map(|&i| c[i].abs()).fold(0.0, f64::max);
        if delta.iter().all(|d| d.abs() <= 1e-13 * scale) {
            if !release(p, c, &g, &mut fixed, g_tol) {
                break;
            }
            continue;
        }
        let (alpha, blocking) = ratio_test(p, c, &free, &delta);
        for (&i, d) in free.iter().zip(&delta) {
            c[i] = (c[i] + alpha * d).clamp(p.lo, p.hi);
        }
        if let Some((k, bound)) = blocking {
            c[free[k]] = bound;
            fixed[free[k]] = true;
        }
        steps += 1;
    }
    steps
}

/// max_i |c_i − clamp(c_i − g_i)| for the gradient g at c.
pub(super) fn kkt_residual(p: &Problem, c: &[f64], g: &[f64]) -> f64 {
    c.iter().zip(g).map(|(&x, &g)| p.kkt_term(x, g)).fold(0.0, f64::max)
}

/// Frees the bound whose multiplier has the most wrong sign (at the lower bound g_i must be
/// at least 0, at the upper at most 0). Returns whether any was wrong (if none, the point is
/// optimal).
pub(super) fn release(p: &Problem, c: &[f64], g: &[f64], fixed: &mut [bool], g_tol: f64) -> bool {
    let multiplier = |i: usize| if c[i] <= p.lo { g[i] } else { -g[i] };
    let wrong = |i: &usize| fixed[*i] && multiplier(*i) < -g_tol;
    let worst = (0..c.len()).filter(wrong).min_by(|&a, &b| multiplier(a).total_cmp(&multiplier(b)));
    worst.map(|i| fixed[i] = false).is_some()
}

/// The largest α <= 1 keeping c + α·δ in the box, and the variable (index into `free`) and
/// bound that stop it.
pub(super) fn ratio_test(p: &Problem, c: &[f64], free: &[usize], delta: &[f64]) -> (f64, Option<(usize, f64)>) {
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

/// Solves (B_FF + ridge)·x = rhs by dense Cholesky with refinement; `None` if not positive
/// definite.
pub(super) fn solve_dense(p: &Problem, free: &[usize], rhs: &[f64], ridge: f64) -> Option<Vec<f64>> {
    let m = free.len();
    let mut l = restrict(p, free, ridge);
    cholesky(&mut l, m)?;
    Some(refined(p, free, rhs, |b| cholesky_solve(&l, m, b)))
}

