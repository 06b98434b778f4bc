//! `active` (also `fast`): three projected Gauss-Seidel sweeps to find most active bounds,
//! then the active-set method of `exact` on the band (O(n·b²) per Newton step, block releases,
//! projected Newton steps). It starts from the neighbouring pixel's solution when that is the
//! better point. One iteration is one active-set step; it stops at the optimum (or when the
//! KKT residual is below tolerance).

use super::exact::{active_set, Linear};
use super::pgs::sweep;
use super::{Problem, Solver, SolverOptions};

/// Coordinate sweeps before the active-set steps.
const SWEEPS: usize = 3;

/// Type name for `--solver`.
pub const NAME: &str = "active";

/// The warm-started band active-set solver.
pub struct Active {
    tolerance: f64,
}

/// Creates the solver with the stage's tolerance.
pub fn create(opts: &SolverOptions) -> Box<dyn Solver> {
    Box::new(Active {
        tolerance: opts.tolerance,
    })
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
        // The warm start only if it is the better point (it comes from another pixel).
        for x in c.iter_mut() {
            *x = x.clamp(p.lo, p.hi);
        }
        let (l, mut kkt) = p.objective_and_kkt(ch, c);
        if let Some(w) = warm {
            let (lw, kw) = p.objective_and_kkt(ch, w);
            if lw < l {
                c.copy_from_slice(w);
                kkt = kw;
            }
        }
        let mut last = 0;
        if kkt > self.tolerance {
            // A few coordinate sweeps find most of the active bounds cheaply; the active-set
            // steps then only correct the rest.
            for _ in 0..SWEEPS {
                sweep(p, ch, c);
            }
            last = active_set(
                p,
                ch,
                c,
                Linear::Band,
                iterations,
                self.tolerance,
                &mut |t, x| at(t, x),
            );
        }
        for t in last + 1..=iterations {
            at(t, c);
        }
    }
}
