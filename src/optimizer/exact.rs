//! `exact`: an active-set solve of the bounded quadratic to machine precision, the reference
//! of the tests and the "limit" in reports.
//!
//! A primal active-set method: Newton steps on the free variables (Cholesky of B restricted to
//! them, with iterative refinement; a ridge of 1e-14·max B_ii keeps singular problems
//! solvable), bounds joining and leaving the working set one at a time, then coordinate sweeps
//! to polish the last digits.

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
    fn solve(&self, p: &Problem, ch: usize, c: &mut [f64], iterations: u32, at: &mut dyn FnMut(u32, &[f64])) {
        solve(p, ch, c);
        for t in 1..=iterations {
            at(t, c);
        }
    }
}

/// Solves channel `ch` of `p` in place from `c`; returns the number of active-set steps.
///
/// The primal active-set method (Nocedal and Wright, section 16.5): the working set holds
/// variables fixed at a bound; the Newton step on the rest is cut at the first bound it meets
/// (which joins the working set); when the step vanishes, the variable whose multiplier has the
/// wrong sign leaves the working set, and when none has, the point is optimal.
pub fn solve(p: &Problem, ch: usize, c: &mut [f64]) -> u32 {
    let n = c.len();
    for x in c.iter_mut() {
        *x = x.clamp(p.lo, p.hi);
    }
    let max_diag = (0..n).map(|i| p.b.diag(i)).fold(0.0, f64::max);
    if max_diag <= 0.0 {
        return 0;
    }
    let ridge = 1e-14 * max_diag;
    // Unseen variables (B_ii = 0) do not enter the objective: they stay where they are.
    let seen: Vec<bool> = (0..n).map(|i| p.b.diag(i) > 0.0).collect();
    let mut fixed: Vec<bool> = (0..n).map(|i| seen[i] && (c[i] <= p.lo || c[i] >= p.hi)).collect();
    let mut g = vec![0.0; n];
    let mut steps = 0;
    while steps < 50 * n as u32 + 50 {
        steps += 1;
        p.gradient(ch, c, &mut g);
        let free: Vec<usize> = (0..n).filter(|&i| seen[i] && !fixed[i]).collect();
        // Gradient at rounding level on the free set: its minimum is reached (a Newton step
        // here would only amplify rounding through near-singular directions).
        let g_tol = 1e-13 * (1.0 + p.beta[ch].iter().fold(0.0f64, |a, b| a.max(b.abs())) + max_diag);
        let stationary = free.iter().all(|&i| g[i].abs() <= g_tol);
        let delta = if free.is_empty() || stationary {
            Vec::new()
        } else {
            let rhs: Vec<f64> = free.iter().map(|&i| -g[i]).collect();
            match solve_refined(&restrict(p, &free, ridge), &rhs, &free, p) {
                Some(d) => d,
                None => break,
            }
        };
        let scale = 1.0 + free.iter().map(|&i| c[i].abs()).fold(0.0, f64::max);
        if stationary || delta.iter().all(|d| d.abs() <= 1e-13 * scale) {
            // Multipliers: at the lower bound g_i must be >= 0, at the upper bound <= 0.
            let worst = (0..n)
                .filter(|&i| fixed[i])
                .map(|i| (i, if c[i] <= p.lo { g[i] } else { -g[i] }))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match worst {
                Some((i, m)) if m < -g_tol => {
                    fixed[i] = false;
                    continue;
                }
                _ => break,
            }
        }
        let (alpha, blocking) = ratio_test(p, c, &free, &delta);
        for (k, &i) in free.iter().enumerate() {
            c[i] = (c[i] + alpha * delta[k]).clamp(p.lo, p.hi);
        }
        if let Some((k, bound)) = blocking {
            c[free[k]] = bound;
            fixed[free[k]] = true;
        }
    }
    polish(p, ch, c);
    steps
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
        for i in 0..c.len() {
            let bii = p.b.diag(i);
            if bii > 0.0 {
                let g = p.b.row_dot(i, c) - p.beta[ch][i];
                c[i] = (c[i] - g / bii).clamp(p.lo, p.hi);
            }
        }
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

/// In-place Cholesky factor (lower), `None` if not positive definite.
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

/// Solves (B_FF + ridge) x = rhs, then refines twice against B_FF itself.
fn solve_refined(dense: &[f64], rhs: &[f64], free: &[usize], p: &Problem) -> Option<Vec<f64>> {
    let m = free.len();
    let mut l = dense.to_vec();
    cholesky(&mut l, m)?;
    let mut x = cholesky_solve(&l, m, rhs);
    for _ in 0..2 {
        let r: Vec<f64> = (0..m)
            .map(|a| rhs[a] - (0..m).map(|b| p.b.get(free[a], free[b]) * x[b]).sum::<f64>())
            .collect();
        let dx = cholesky_solve(&l, m, &r);
        for (xi, di) in x.iter_mut().zip(dx) {
            *xi += di;
        }
    }
    Some(x)
}
