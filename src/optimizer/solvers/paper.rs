//! `paper`: the projected, diagonally scaled gradient descent with exact line search of the
//! paper's section III (eqs. 10-14), step for step as the authors coded it
//! (docs/optimizer.md, the `paper` row, read from their public code), so that our
//! iteration counts mean what theirs mean. Their bounds [0, 1] become [c_min, c_max].

use crate::optimizer::{Problem, Solver, SolverOptions};

/// Type name for `--solver`.
pub const NAME: &str = "paper";

/// The authors' iteration.
pub struct Paper;

/// Creates the solver (it has no options; it never stops early).
pub fn create(_: &SolverOptions) -> Box<dyn Solver> {
    Box::new(Paper)
}

/// Below this a diagonal entry counts as zero (the authors' 1e-5).
pub const DIAG_EPS: f64 = 1e-5;
/// Below this the curvature along the direction counts as zero (the authors' 1e-6).
pub const CURVATURE_EPS: f64 = 1e-6;

impl Paper {
    /// One iteration; `g` holds the gradient Bc − β at `c` (up to a factor 2)
    /// on entry and is brought up to date for the new `c` on exit.
    ///
    /// The authors recompute g = Bc − β each iteration; we update it from Bd, which the line
    /// search needs anyway: c moves by Δ = −λd except where the projection clips, so
    /// BΔ = −λ·Bd + Σ_clipped e_i·B_i with e_i the clipped amount. The iterates are theirs up
    /// to rounding, at half the products.
    pub fn step(p: &Problem, c: &mut [f64], g: &mut [f64], d: &mut [f64], bd: &mut [f64]) {
        // The direction, scaled by the diagonal: d_i = g_i / B_ii, 0 where B_ii is ~0.
        for i in 0..c.len() {
            let bii = p.b.diag(i);
            d[i] = if bii <= DIAG_EPS { 0.0 } else { g[i] / bii };
            // No step out of an active bound.
            if (d[i] < 0.0 && c[i] >= p.hi) || (d[i] > 0.0 && c[i] <= p.lo) {
                d[i] = 0.0;
            }
        }
        // Exact line search along -d: λ = dᵀg / dᵀBd, 0 where dᵀBd is ~0.
        p.b.mul(d, bd);
        let dbd: f64 = d.iter().zip(bd.iter()).map(|(a, b)| a * b).sum();
        let dg: f64 = d.iter().zip(g.iter()).map(|(a, b)| a * b).sum();
        let lambda = if dbd <= CURVATURE_EPS { 0.0 } else { dg / dbd };
        // Step and projection onto the bounds, then the gradient at the new point.
        for (gi, bdi) in g.iter_mut().zip(bd.iter()) {
            *gi -= lambda * bdi;
        }
        for i in 0..c.len() {
            let free = c[i] - lambda * d[i];
            let new = free.clamp(p.lo, p.hi);
            c[i] = new;
            if new != free {
                p.b.add_column(i, new - free, g);
            }
        }
    }
}

impl Solver for Paper {
    fn solve(
        &self,
        p: &Problem,
        ch: usize,
        c: &mut [f64],
        _warm: Option<&[f64]>,
        iterations: u32,
        at: &mut dyn FnMut(u32, &[f64]),
    ) {
        let n = c.len();
        let (mut g, mut d, mut bd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        p.gradient(ch, c, &mut g);
        for t in 1..=iterations {
            Self::step(p, c, &mut g, &mut d, &mut bd);
            at(t, c);
        }
    }
}
