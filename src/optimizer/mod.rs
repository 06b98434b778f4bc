//! The post-render stage of the paper (section III): per screen pixel, the projector values
//! that minimize the viewers' expected squared error, under bounds.
//!
//! For pixel s with viewer weights μ_k and each viewer's projector weights w_k (entries below
//! a threshold dropped, the rest renormalized to sum 1, as the authors did):
//!
//! B = Σ_k μ_k w_k w_kᵀ (shared by the channels), β = Σ_k μ_k w_k v_gt,k, γ = Σ_k μ_k v_gt,k²,
//!
//! and the objective per channel is L(c) = cᵀBc − 2βᵀc + γ = Σ_k μ_k (w_kᵀc − v_gt,k)², the
//! viewer-weighted squared error of the perceived value, minimized over c_min <= c <= c_max.
//! B is banded (a viewer sees a few neighbouring projectors) and is stored as a band, built
//! pixel by pixel and never kept for more than one pixel per thread. All arithmetic is f64.

pub mod band;
pub mod solvers;
pub mod stage;
pub mod start;

pub use solvers::{active, exact, paper, pgs, SOLVERS};

use crate::display::Display;
use crate::render::film::Film;
use band::Band;

/// The solver the alias `fast` stands for (the registry's alias, as a name).
pub const FAST: &str = active::NAME;

/// One pixel's problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// B, banded.
    pub b: Band,
    /// β per channel.
    pub beta: [Vec<f64>; 3],
    /// γ per channel (the constant that makes L the squared error).
    pub gamma: [f64; 3],
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// Options every solver gets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverOptions {
    /// Stop when the KKT residual falls to this (solvers that stop early).
    pub tolerance: f64,
    /// Stop a pixel channel once its objective L is certified within this fraction of its
    /// optimum: L − (a lower bound on L*) <= gap·L (`active` only; 0: off). Over any set of
    /// pixel channels the excess (ΣL − ΣL*)/ΣL is then at most `gap` as well.
    pub gap: f64,
    /// A solver whose step depends on its point alone (`paper`) stops computing once a step
    /// changes nothing, and reports that point for the remaining iterations. Exact; off only
    /// to measure what it saves, or to time the authors' iteration as they ran it.
    pub skip_fixed_points: bool,
}

impl Default for SolverOptions {
    /// KKT tolerance 1e-7 (the stage's default), no gap stop, fixed points skipped.
    fn default() -> Self {
        SolverOptions {
            tolerance: 1e-7,
            gap: 0.0,
            skip_fixed_points: true,
        }
    }
}

/// A bound-constrained quadratic solver plugin.
pub trait Solver: Send + Sync {
    /// Improves `c` (feasible or not) for channel `ch` of `p`, calling `at(t, c)` after each
    /// iteration t = 1..=iterations (with the final c repeated once it has converged). `warm`
    /// is a neighbouring pixel's solution, which solvers may start from instead of `c`.
    fn solve(
        &self,
        p: &Problem,
        ch: usize,
        c: &mut [f64],
        warm: Option<&[f64]>,
        iterations: u32,
        at: &mut dyn FnMut(u32, &[f64]),
    );
}

/// A solver constructor as registered above.
pub type SolverConstructor = fn(&SolverOptions) -> Box<dyn Solver>;

/// The registered name behind `name` (`fast` becomes [`FAST`]); unknown names are kept.
pub fn resolve_name(name: &str) -> &str {
    SOLVERS.canonical(name).unwrap_or(name)
}

/// Looks up a solver by name or alias; the error lists the valid names.
pub fn solver(name: &str, opts: &SolverOptions) -> crate::Result<Box<dyn Solver>> {
    let (_, ctor) = SOLVERS.get(name, "--solver")?;
    Ok(ctor(opts))
}

impl Problem {
    /// Number of unknowns (projectors).
    pub fn n(&self) -> usize {
        self.b.n()
    }

    /// g = Bc − β (half the objective's gradient).
    pub fn gradient(&self, ch: usize, c: &[f64], g: &mut [f64]) {
        self.product(c, g);
        for (gi, bi) in g.iter_mut().zip(&self.beta[ch]) {
            *gi -= bi;
        }
    }

    /// out = Bc ([`Band::mul`]) in a function built for AVX2 where the processor has it:
    /// the same IEEE operations in the same order (no fused multiply-add), so the same bits.
    /// For callers outside the solvers' own AVX2 builds.
    fn product(&self, c: &[f64], out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if crate::core::cpu::has_avx2() {
            // SAFETY: the processor has AVX2.
            return unsafe { self.product_avx2(c, out) };
        }
        self.b.mul(c, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn product_avx2(&self, c: &[f64], out: &mut [f64]) {
        self.b.mul(c, out)
    }

    /// L(a) − L(b) = (a − b)ᵀ(B(a + b) − 2β), over the rows where a and b differ only: where
    /// two points share most coordinates it costs a few rows of B, not two quadratic forms.
    pub fn objective_difference(&self, ch: usize, a: &[f64], b: &[f64]) -> f64 {
        let mut diff = 0.0;
        for (i, (&x, &y)) in a.iter().zip(b).enumerate() {
            if x == y {
                continue;
            }
            let (lo, row) = self.b.row(i);
            let b_sum: f64 = row
                .iter()
                .zip(&a[lo..])
                .zip(&b[lo..])
                .map(|((m, x), y)| m * (x + y))
                .sum();
            diff += (x - y) * (b_sum - 2.0 * self.beta[ch][i]);
        }
        diff
    }

    /// L(c) = cᵀBc − 2βᵀc + γ.
    pub fn objective(&self, ch: usize, c: &[f64]) -> f64 {
        let lin: f64 = c.iter().zip(&self.beta[ch]).map(|(x, b)| x * b).sum();
        self.b.quad(c) - 2.0 * lin + self.gamma[ch]
    }

    /// L(c) and the KKT residual from one product with B: L = cᵀg − βᵀc + γ with g = Bc − β;
    /// `bc` is scratch of B's size, left holding Bc.
    pub fn objective_and_kkt(&self, ch: usize, c: &[f64], bc: &mut [f64]) -> (f64, f64) {
        // Bc's rows are the row dot products, zero outside B's span.
        self.product(c, bc);
        let (mut l, mut kkt) = (self.gamma[ch], 0.0f64);
        for ((&x, &b), &bc) in c.iter().zip(&self.beta[ch]).zip(bc.iter()) {
            let g = bc - b;
            l += x * g - b * x;
            kkt = kkt.max(self.kkt_term(x, g));
        }
        (l, kkt)
    }

    /// The KKT residual max_i |c_i − clamp(c_i − g_i)|: zero exactly at the optimum.
    pub fn kkt_residual(&self, ch: usize, c: &[f64]) -> f64 {
        // Row by row, without a gradient buffer: it runs after every solver sweep.
        c.iter()
            .enumerate()
            .map(|(i, x)| {
                let g = self.b.row_dot(i, c) - self.beta[ch][i];
                self.kkt_term(*x, g)
            })
            .fold(0.0, f64::max)
    }

    /// One variable's share of the KKT residual: |x − clamp(x − g)| at gradient g.
    #[inline]
    pub fn kkt_term(&self, x: f64, g: f64) -> f64 {
        (x - (x - g).clamp(self.lo, self.hi)).abs()
    }
}

/// The closed-form optimum of channel `ch` at pixel `idx` when every viewer's ground truth
/// there is the same value v inside the bounds: every projector at v. Each viewer's weights
/// sum to 1, so each perceives exactly v and L = 0. `None` otherwise.
pub fn uniform_optimum(gts: &[Film], idx: usize, ch: usize, lo: f64, hi: f64) -> Option<f64> {
    let v = gts.first()?.pixels[idx][ch];
    let same = gts.iter().all(|f| f.pixels[idx][ch] == v);
    let v = v as f64;
    (same && (lo..=hi).contains(&v)).then_some(v)
}

/// The earlier channel whose solve channel `ch` of `p` would repeat bit for bit: the same β
/// and γ (B is shared), the same start and the same warm start, compared bit for bit (0.0 and
/// −0.0 differ in the films). Solvers are deterministic, so that channel's iterates are this
/// one's. `None` when there is none.
pub fn repeated_channel(
    p: &Problem,
    ch: usize,
    starts: &[Vec<f64>],
    warms: &[Option<&[f64]>],
) -> Option<usize> {
    let same = |a: &[f64], b: &[f64]| {
        a.iter()
            .map(|x| x.to_bits())
            .eq(b.iter().map(|x| x.to_bits()))
    };
    (0..ch).find(|&k| {
        same(&p.beta[k], &p.beta[ch])
            && p.gamma[k].to_bits() == p.gamma[ch].to_bits()
            && same(&starts[k], &starts[ch])
            && match (warms[k], warms[ch]) {
                (Some(a), Some(b)) => same(a, b),
                (a, b) => a.is_none() && b.is_none(),
            }
    })
}

/// What the stage does with one pixel channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ChannelPlan {
    /// Every projector at this value: the closed form of a uniform channel.
    Uniform(f64),
    /// This earlier channel's solve, repeated bit for bit ([`repeated_channel`]).
    Repeat(usize),
    /// A solve.
    Solve,
}

/// The plan for channel `ch` of `p`, in the stage's order: the closed form `uniform` when
/// given (a uniform channel counts as uniform, repeated or not), else, with `skip_repeated`,
/// the earlier channel it repeats, else a solve.
pub fn plan_channel(
    uniform: Option<f64>,
    skip_repeated: bool,
    p: &Problem,
    ch: usize,
    starts: &[Vec<f64>],
    warms: &[Option<&[f64]>],
) -> ChannelPlan {
    match uniform {
        Some(v) => ChannelPlan::Uniform(v),
        None => skip_repeated
            .then(|| repeated_channel(p, ch, starts, warms))
            .flatten()
            .map_or(ChannelPlan::Solve, ChannelPlan::Repeat),
    }
}

/// Reusable buffers of [`assemble`].
#[derive(Default)]
pub struct Scratch {
    /// The normalized weights of every projector for every viewer (viewer-major), as
    /// [`Display::weights`] gives them: left for the perceived images after assembly.
    pub weights: Vec<f64>,
    /// (ρ, η) of every projector from the pixel: the same for every viewer.
    pub to_projectors: crate::display::ProjectorDirections,
    /// Per viewer with a kept weight: (viewer, first projector, viewer weight, range of
    /// `vals` holding its normalized weights from that projector on).
    rows: Vec<(usize, usize, f64, std::ops::Range<usize>)>,
    vals: Vec<f64>,
    /// A problem done with ([`Scratch::recycle`]), whose memory the next assembly reuses.
    spare: Option<Problem>,
}

impl Scratch {
    /// Gives back a problem [`assemble`] made, once it is solved: the next pixel's is built
    /// in its memory instead of four fresh allocations.
    pub fn recycle(&mut self, p: Problem) {
        self.spare = Some(p);
    }
}

/// How [`assemble`] builds B.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AssembleOptions {
    /// Projector weights below this are dropped from each viewer's row (the authors' 1e-5).
    pub threshold: f64,
    /// The weight-band skip: B holds only the band of projectors with a kept weight for some
    /// viewer, and unseen projectors are trimmed off. Off, B is the full M×M matrix over
    /// every projector (the same entries, plus zeros): exact either way, it costs only time.
    pub weight_band: bool,
}

impl Default for AssembleOptions {
    fn default() -> Self {
        AssembleOptions {
            threshold: 1e-5,
            weight_band: true,
        }
    }
}

/// Builds pixel (x, y)'s problem from the display geometry and the ground-truth films.
pub fn assemble(
    d: &Display,
    gts: &[Film],
    x: u32,
    y: u32,
    opts: AssembleOptions,
    s: &mut Scratch,
) -> Problem {
    assemble_from_rows(d, (gts, 0), x, y, opts, s)
}

/// [`assemble`] with ground-truth films that hold the image's rows from `first_row` on (a
/// band of the image, as a shard reads them).
pub fn assemble_from_rows(
    d: &Display,
    films: (&[Film], u32),
    x: u32,
    y: u32,
    opts: AssembleOptions,
    s: &mut Scratch,
) -> Problem {
    #[cfg(target_arch = "x86_64")]
    if crate::core::cpu::has_avx2() {
        // SAFETY: the processor has AVX2.
        return unsafe { assemble_avx2(d, films, x, y, opts, s) };
    }
    assemble_body(d, films, x, y, opts, s)
}

/// [`assemble_from_rows`] built for AVX2: the weights' divisions four at a time. The same
/// IEEE operations as the baseline build (no fused multiply-add), so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn assemble_avx2(
    d: &Display,
    films: (&[Film], u32),
    x: u32,
    y: u32,
    opts: AssembleOptions,
    s: &mut Scratch,
) -> Problem {
    assemble_body(d, films, x, y, opts, s)
}

#[inline(always)]
fn assemble_body(
    d: &Display,
    (gts, first_row): (&[Film], u32),
    x: u32,
    y: u32,
    opts: AssembleOptions,
    s: &mut Scratch,
) -> Problem {
    let m = d.projector_count();
    let point = d.screen.pixel_center(x, y);
    s.weights.resize(d.viewers.len() * m, 0.0);
    s.rows.clear();
    s.vals.clear();
    let mut band = if opts.weight_band {
        0
    } else {
        m.saturating_sub(1)
    };
    d.projector_directions(point, &mut s.to_projectors);
    d.weights_toward_each(&s.to_projectors, point, &d.viewers, &mut s.weights);
    for (k, w) in s.weights.chunks(m).enumerate() {
        let keep = |w: f64| w >= opts.threshold;
        let Some(first) = w.iter().position(|&w| keep(w)) else {
            continue;
        };
        let last = w.iter().rposition(|&w| keep(w)).expect("first exists");
        let (lo, hi) = if opts.weight_band {
            (first, last)
        } else {
            (0, m - 1)
        };
        let start = s.vals.len();
        let kept = w[lo..=hi].iter().map(|&w| if keep(w) { w } else { 0.0 });
        s.vals.extend(kept);
        let vals = &mut s.vals[start..];
        let sum: f64 = vals.iter().sum();
        vals.iter_mut().for_each(|w| *w /= sum);
        band = band.max(hi - lo);
        s.rows
            .push((k, lo, d.viewer_weights[k], start..s.vals.len()));
    }
    let (mut b, mut beta) = match s.spare.take() {
        Some(p) => (p.b.into_zeros(m, band), p.beta),
        None => (Band::zeros(m, band), Default::default()),
    };
    for beta in &mut beta {
        beta.clear();
        beta.resize(m, 0.0);
    }
    let mut gamma = [0.0; 3];
    let idx = ((y - first_row) * d.screen.resolution.x + x) as usize;
    for (k, lo, mu, range) in &s.rows {
        let w = &s.vals[range.clone()];
        let v = gts[*k].pixels[idx].as_dvec3().to_array();
        for (a, wa) in w.iter().enumerate() {
            if *wa == 0.0 && opts.weight_band {
                continue;
            }
            b.add_upper_row(lo + a, mu * wa, &w[a..]);
            for c in 0..3 {
                beta[c][lo + a] += mu * wa * v[c];
            }
        }
        for c in 0..3 {
            gamma[c] += mu * v[c] * v[c];
        }
    }
    b.mirror_upper();
    if opts.weight_band {
        b.trim();
    }
    Problem {
        b,
        beta,
        gamma,
        lo: d.bounds[0],
        hi: d.bounds[1],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The paper's display at 40×30 with random ground truths, and the generator that made
    /// them (seeded with `seed`), to go on drawing from.
    fn paper_display_with_noise(seed: u64) -> (Display, Vec<Film>, rand_pcg::Pcg32) {
        let root = serde_json::json!({
            "display": crate::tools::reproduce::paper_display([40, 30])
        });
        let scene = crate::scene::from_value(&root, std::path::Path::new("."), Default::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let d = scene.display.expect("a display");
        let mut rng = rand_pcg::Pcg32::seed_from_u64(seed);
        let gts: Vec<Film> = (0..d.viewers.len())
            .map(|_| {
                let mut f = Film::new(d.screen.resolution);
                for p in &mut f.pixels {
                    *p = glam::Vec3::new(rng.random(), rng.random(), rng.random());
                }
                f
            })
            .collect();
        (d, gts, rng)
    }

    /// The product with B in both builds, and the objective, KKT residual and gradient made
    /// from it, against B's rows one dot product at a time, bit for bit: on pixels' problems
    /// (trimmed spans, zero rows) at points on and between the bounds.
    #[test]
    fn objective_kkt_and_gradient_agree_with_row_products_in_both_builds() {
        let (d, gts, mut rng) = paper_display_with_noise(5);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut s = Scratch::default();
        for (x, y) in [(0, 0), (13, 7), (39, 29), (20, 15)] {
            let p = assemble(&d, &gts, x, y, AssembleOptions::default(), &mut s);
            let n = p.n();
            for ch in 0..3 {
                let c: Vec<f64> = (0..n)
                    .map(|i| match i % 5 {
                        0 => 0.0,
                        1 => 1.0,
                        _ => rng.random(),
                    })
                    .collect();
                // The reference: row by row.
                let rows: Vec<f64> = (0..n).map(|i| p.b.row_dot(i, &c)).collect();
                let g_rows: Vec<f64> = rows.iter().zip(&p.beta[ch]).map(|(r, b)| r - b).collect();
                let (mut l, mut kkt) = (p.gamma[ch], 0.0f64);
                for ((&x, &b), &g) in c.iter().zip(&p.beta[ch]).zip(&g_rows) {
                    l += x * g - b * x;
                    kkt = kkt.max(p.kkt_term(x, g));
                }
                let mut bc = vec![0.0; n];
                p.b.mul(&c, &mut bc);
                assert_eq!(bits(&bc), bits(&rows), "pixel ({x}, {y})");
                #[cfg(target_arch = "x86_64")]
                if crate::core::cpu::has_avx2() {
                    // SAFETY: the processor has AVX2 (checked just above).
                    unsafe { p.product_avx2(&c, &mut bc) };
                    assert_eq!(bits(&bc), bits(&rows), "pixel ({x}, {y}), AVX2");
                }
                let mut g = vec![0.0; n];
                p.gradient(ch, &c, &mut g);
                assert_eq!(bits(&g), bits(&g_rows));
                let (l_got, kkt_got) = p.objective_and_kkt(ch, &c, &mut bc);
                assert_eq!(
                    (l_got.to_bits(), kkt_got.to_bits()),
                    (l.to_bits(), kkt.to_bits())
                );
                assert!(l > 0.0 && kkt > 0.0, "a point away from the optimum");
            }
        }
    }

    #[test]
    fn avx2_and_baseline_assembly_agree_bit_for_bit() {
        if !crate::core::cpu::has_avx2() {
            return;
        }
        let (d, gts, _) = paper_display_with_noise(3);
        for weight_band in [true, false] {
            let opts = AssembleOptions {
                weight_band,
                ..Default::default()
            };
            let (mut a, mut b) = (Scratch::default(), Scratch::default());
            for (x, y) in [(0, 0), (13, 7), (39, 29), (20, 15)] {
                let base = assemble_body(&d, (&gts, 0), x, y, opts, &mut a);
                // SAFETY: the processor has AVX2 (checked above).
                let wide = unsafe { assemble_avx2(&d, (&gts, 0), x, y, opts, &mut b) };
                // Debug prints every f64 so that it reads back exactly: equal text, equal bits.
                assert_eq!(format!("{base:?}"), format!("{wide:?}"), "pixel ({x}, {y})");
                let bits = |w: &[f64]| w.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a.weights), bits(&b.weights));
            }
        }
    }
}
