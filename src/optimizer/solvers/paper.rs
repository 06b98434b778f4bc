//! `paper`: the projected, diagonally scaled gradient descent with exact line search of the
//! paper's section III (eqs. 10-14), step for step as the authors coded it
//! (docs/optimizer.md, the `paper` row, read from their public code), so that our
//! iteration counts mean what theirs mean. Their bounds [0, 1] become [c_min, c_max].

use crate::optimizer::{Problem, Solver, SolverOptions};

/// Type name for `--solver`.
pub const NAME: &str = "paper";

/// The authors' iteration.
pub struct Paper {
    /// No step computed after one that changed nothing ([`SolverOptions::skip_fixed_points`]).
    skip_fixed_points: bool,
}

/// Creates the solver. It reports every iteration asked for; of its options it reads only
/// the fixed-point skip.
pub fn create(opts: &SolverOptions) -> Box<dyn Solver> {
    Box::new(Paper {
        skip_fixed_points: opts.skip_fixed_points,
    })
}

/// Below this a diagonal entry counts as zero (the authors' 1e-5).
pub const DIAG_EPS: f64 = 1e-5;
/// Below this the curvature along the direction counts as zero (the authors' 1e-6).
pub const CURVATURE_EPS: f64 = 1e-6;

impl Paper {
    /// One iteration; `g` holds the gradient Bc − β at `c` (up to a factor 2)
    /// on entry and is brought up to date for the new `c` on exit; `diag` is B's diagonal.
    ///
    /// The authors recompute g = Bc − β each iteration; we update it from Bd, which the line
    /// search needs anyway: c moves by Δ = −λd except where the projection clips, so
    /// BΔ = −λ·Bd + Σ_clipped e_i·B_i with e_i the clipped amount. The iterates are theirs up
    /// to rounding, at half the products.
    #[inline(always)]
    pub fn step(p: &Problem, diag: &[f64], c: &mut [f64], g: &mut [f64], d: &mut [f64], bd: &mut [f64]) {
        // The direction, scaled by the diagonal: d_i = g_i / B_ii, 0 where B_ii is ~0.
        let entries = d.iter_mut().zip(g.iter()).zip(c.iter()).zip(diag);
        for (((di, &gi), &ci), &bii) in entries {
            let v = if bii <= DIAG_EPS { 0.0 } else { gi / bii };
            // No step out of an active bound.
            let blocked = (v < 0.0 && ci >= p.hi) || (v > 0.0 && ci <= p.lo);
            *di = if blocked { 0.0 } else { v };
        }
        // Exact line search along -d: λ = dᵀg / dᵀBd, 0 where dᵀBd is ~0.
        p.b.mul(d, bd);
        // Both dot products in one loop, each summed in order from -0.0 as `Iterator::sum`
        // sums: two chains of additions side by side rather than one after the other.
        let (mut dbd, mut dg) = (-0.0f64, -0.0f64);
        for ((&di, &bdi), &gi) in d.iter().zip(bd.iter()).zip(g.iter()) {
            dbd += di * bdi;
            dg += di * gi;
        }
        let lambda = if dbd <= CURVATURE_EPS { 0.0 } else { dg / dbd };
        // Step and projection onto the bounds, then the gradient at the new point.
        for (gi, bdi) in g.iter_mut().zip(bd.iter()) {
            *gi -= lambda * bdi;
        }
        for (i, (ci, &di)) in c.iter_mut().zip(d.iter()).enumerate() {
            let free = *ci - lambda * di;
            let new = free.clamp(p.lo, p.hi);
            *ci = new;
            if new != free {
                p.b.add_column(i, new - free, g);
            }
        }
    }
}

impl Solver for Paper {
    /// With AVX2 where the processor has it: the same IEEE operations in the same order (no
    /// fused multiply-add), so the same bits.
    fn solve(
        &self,
        p: &Problem,
        ch: usize,
        c: &mut [f64],
        _warm: Option<&[f64]>,
        iterations: u32,
        at: &mut dyn FnMut(u32, &[f64]),
    ) {
        #[cfg(target_arch = "x86_64")]
        if crate::core::cpu::has_avx2() {
            // SAFETY: the processor supports AVX2, checked just above.
            unsafe { iterate_avx2(p, ch, c, (iterations, self.skip_fixed_points), at) };
            return;
        }
        iterate(p, ch, c, (iterations, self.skip_fixed_points), at);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn iterate_avx2(
    p: &Problem,
    ch: usize,
    c: &mut [f64],
    run: (u32, bool),
    at: &mut dyn FnMut(u32, &[f64]),
) {
    iterate(p, ch, c, run, at);
}

/// `iterations` steps from `c`, calling `at` after each.
///
/// A step is a function of (c, g) alone, so once one leaves both the same bit for bit, every
/// later step would too: with `skip_fixed_points` the rest are not computed, only reported.
/// Most pixels get there within the 100 iterations (a uniform background, every direction
/// blocked by a bound).
#[inline(always)]
fn iterate(
    p: &Problem,
    ch: usize,
    c: &mut [f64],
    (iterations, skip_fixed_points): (u32, bool),
    at: &mut dyn FnMut(u32, &[f64]),
) {
    let n = c.len();
    let (mut g, mut d, mut bd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut c_before, mut g_before) = (vec![0.0; n], vec![0.0; n]);
    let diag: Vec<f64> = p.b.diagonal().collect();
    p.gradient(ch, c, &mut g);
    let mut fixed = false;
    for t in 1..=iterations {
        if !fixed {
            if skip_fixed_points {
                c_before.copy_from_slice(c);
                g_before.copy_from_slice(&g);
            }
            Paper::step(p, &diag, c, &mut g, &mut d, &mut bd);
            fixed = skip_fixed_points && same_bits(c, &c_before) && same_bits(&g, &g_before);
        }
        at(t, c);
    }
}

/// Whether `a` and `b` hold the same numbers bit for bit (0 and -0 differ).
#[inline(always)]
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimizer::band::Band;

    /// A problem like a pixel's: B = Σ_k w_k w_kᵀ over bumps of 7 neighbouring projectors,
    /// zero rows at both ends, targets that push some values past both bounds.
    fn problem(n: usize) -> Problem {
        let mut b = Band::zeros(n, 6);
        let mut beta = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        for k in 3..n - 9 {
            let w: Vec<f64> = (0..7).map(|j| (-((j as f64 - 3.0) / 1.7).powi(2)).exp()).collect();
            let v = [1.4 * ((k as f64) * 0.7).sin(), 0.5, -0.3 + 0.1 * k as f64];
            for a in 0..7 {
                for c in a..7 {
                    b.add(k + a, k + c, w[a] * w[c]);
                }
                for (ch, beta) in beta.iter_mut().enumerate() {
                    beta[k + a] += w[a] * v[ch];
                }
            }
        }
        b.trim();
        Problem {
            b,
            beta,
            gamma: [0.0; 3],
            lo: 0.0,
            hi: 1.0,
        }
    }

    /// Every iterate of [`iterate`], which stops computing at a fixed point, against every
    /// step taken: on a problem whose targets all lie below the lower bound (every projector
    /// ends at 0, so the steps reach a fixed point soon) and on the problem above (whose
    /// iterates move for longer).
    #[test]
    fn iterates_after_a_fixed_point_are_the_steps_not_taken() {
        let dark = {
            let mut p = problem(41);
            p.beta = std::array::from_fn(|ch| p.beta[ch].iter().map(|b| -b.abs()).collect());
            p
        };
        let bits = |c: &[f64]| -> Vec<u64> { c.iter().map(|v| v.to_bits()).collect() };
        for (p, dark) in [(dark, true), (problem(41), false)] {
            for ch in 0..3 {
                let start: Vec<f64> = (0..41).map(|i| 0.5 + 0.4 * (i as f64 * 0.7).sin()).collect();
                let mut taken = Vec::new();
                let (mut c, n) = (start.clone(), start.len());
                let (mut g, mut d, mut bd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                let diag: Vec<f64> = p.b.diagonal().collect();
                p.gradient(ch, &c, &mut g);
                for _ in 0..100 {
                    Paper::step(&p, &diag, &mut c, &mut g, &mut d, &mut bd);
                    taken.push(bits(&c));
                }
                for skip in [true, false] {
                    let mut reported = Vec::new();
                    let mut c = start.clone();
                    iterate(&p, ch, &mut c, (100, skip), &mut |t, c| {
                        assert_eq!(t as usize, reported.len() + 1);
                        reported.push(bits(c));
                    });
                    assert_eq!(reported, taken, "channel {ch}, skip {skip}");
                }
                if dark {
                    assert_eq!(taken[10], taken[99], "channel {ch} at its fixed point");
                    let seen = p.b.diagonal().map(|b| b > DIAG_EPS);
                    assert!(c.iter().zip(seen).all(|(&v, seen)| v == 0.0 || !seen));
                } else {
                    assert_ne!(taken[1], taken[10], "channel {ch}: the iterates move");
                }
            }
        }
    }

    #[test]
    fn avx2_and_baseline_iterates_agree_bit_for_bit() {
        if !crate::core::cpu::has_avx2() {
            return;
        }
        let p = problem(41);
        for ch in 0..3 {
            let start: Vec<f64> = (0..41).map(|i| (i as f64 * 0.31).cos() * 1.2).collect();
            let bits = |c: &[f64]| -> Vec<u64> { c.iter().map(|v| v.to_bits()).collect() };
            let (mut a, mut b) = (Vec::new(), Vec::new());
            let (mut ca, mut cb) = (start.clone(), start.clone());
            iterate(&p, ch, &mut ca, (100, true), &mut |_, c| a.push(bits(c)));
            // SAFETY: the processor supports AVX2, checked above.
            unsafe { iterate_avx2(&p, ch, &mut cb, (100, true), &mut |_, c| b.push(bits(c))) };
            assert_eq!(a, b, "channel {ch}");
            // The iterates move, and stay within the bounds.
            assert_ne!(a[0], a[99]);
            assert!(ca.iter().all(|v| (0.0..=1.0).contains(v)));
        }
    }
}
