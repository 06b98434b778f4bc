//! `pgs`: projected Gauss-Seidel on the band (plain, not over-relaxed). Each sweep
//! minimizes the objective exactly along one coordinate at a time and clamps, so the
//! objective never increases; for positive semi-definite B it converges to the bounded
//! optimum. It stops when the KKT residual falls below the tolerance.

use crate::optimizer::band::dot;
use crate::optimizer::{Problem, Solver, SolverOptions};

/// Type name for `--solver`.
pub const NAME: &str = "pgs";

/// Projected SOR.
pub struct Pgs {
    tolerance: f64,
}

/// Creates the solver with the stage's tolerance. Plain Gauss-Seidel, not over-relaxed:
/// over-relaxed steps can overshoot and be cut by the bounds, losing monotonicity.
pub fn create(opts: &SolverOptions) -> Box<dyn Solver> {
    Box::new(Pgs {
        tolerance: opts.tolerance,
    })
}

/// One projected Gauss-Seidel sweep over all coordinates; returns the largest change.
pub fn sweep(p: &Problem, ch: usize, c: &mut [f64]) -> f64 {
    let mut change: f64 = 0.0;
    for i in p.b.span() {
        let bii = p.b.diag(i);
        if bii <= 0.0 {
            // No viewer sees projector i here: it does not affect the objective.
            continue;
        }
        let (lo, row) = p.b.row(i);
        let x = &c[lo..lo + row.len()];
        // c[i − 1] changed just before: its term enters last, so the rest of the sum need
        // not wait for it.
        let bx = if i > lo {
            let k = i - 1 - lo;
            dot(&row[..k], x) + dot(&row[k + 1..], &x[k + 1..]) + row[k] * x[k]
        } else {
            dot(row, x)
        };
        let g = bx - p.beta[ch][i];
        let new = (c[i] - g / bii).clamp(p.lo, p.hi);
        change = change.max((new - c[i]).abs());
        c[i] = new;
    }
    change
}

impl Solver for Pgs {
    fn solve(
        &self,
        p: &Problem,
        ch: usize,
        c: &mut [f64],
        _warm: Option<&[f64]>,
        iterations: u32,
        at: &mut dyn FnMut(u32, &[f64]),
    ) {
        for x in c.iter_mut() {
            *x = x.clamp(p.lo, p.hi);
        }
        let mut done = false;
        for t in 1..=iterations {
            if !done {
                sweep(p, ch, c);
                done = p.kkt_residual(ch, c) <= self.tolerance;
            }
            at(t, c);
        }
    }
}
