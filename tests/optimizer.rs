//! The solvers against the exact solver and brute force, and the metrics against their
//! formulas evaluated directly.

use glam::{UVec2, Vec3};
use parallax::optimizer::band::Band;
use parallax::optimizer::{exact, solver, Problem, Solver, SolverOptions, SOLVERS};
use parallax::render::film::Film;
use parallax::render::metrics::{mse, ssim, SsimVariant};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// A display-like problem: `k` viewers, each seeing a window of up to `b + 1` neighbouring
/// projectors out of `n`, ground truth in [-0.2, 1.2] (so bounds bind). Few viewers make B
/// singular; `unseen` projectors get no weight at all (B_ii = 0).
fn random_problem(rng: &mut Pcg64, n: usize, b: usize, k: usize, unseen: &[usize]) -> Problem {
    let mut band = Band::zeros(n, b);
    let mut beta = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut gamma = [0.0; 3];
    let mu = 1.0 / k as f64;
    for _ in 0..k {
        let lo = rng.random_range(0..n);
        let hi = (lo + rng.random_range(0..=b)).min(n - 1);
        let mut w: Vec<f64> = (lo..=hi)
            .map(|i| {
                if unseen.contains(&i) {
                    0.0
                } else {
                    rng.random_range(0.01..1.0)
                }
            })
            .collect();
        let s: f64 = w.iter().sum();
        if s == 0.0 {
            continue;
        }
        w.iter_mut().for_each(|x| *x /= s);
        let v: [f64; 3] = std::array::from_fn(|_| rng.random_range(-0.2..1.2));
        for (a, wa) in w.iter().enumerate() {
            for (bb, wb) in w.iter().enumerate().skip(a) {
                band.add(lo + a, lo + bb, mu * wa * wb);
            }
            for c in 0..3 {
                beta[c][lo + a] += mu * wa * v[c];
            }
        }
        for c in 0..3 {
            gamma[c] += mu * v[c] * v[c];
        }
    }
    band.trim();
    Problem {
        b: band,
        beta,
        gamma,
        lo: 0.0,
        hi: 1.0,
    }
}

fn problems() -> Vec<Problem> {
    let mut rng = Pcg64::seed_from_u64(7);
    let mut ps = Vec::new();
    for trial in 0..30 {
        let n = 5 + trial % 37;
        let b = 1 + trial % 8;
        let k = if trial % 3 == 0 { n / 3 + 1 } else { 3 * n };
        let unseen: Vec<usize> = if trial % 4 == 0 {
            vec![0, n / 2]
        } else {
            vec![]
        };
        ps.push(random_problem(&mut rng, n, b, k, &unseen));
    }
    ps
}

/// Solver `name` with KKT tolerance `tolerance` and no gap stop.
fn solver_at(name: &str, tolerance: f64) -> Box<dyn Solver> {
    let opts = SolverOptions {
        tolerance,
        ..Default::default()
    };
    solver(name, &opts).unwrap()
}

fn start(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Pcg64::seed_from_u64(seed);
    (0..n).map(|_| rng.random_range(-0.5..1.5)).collect()
}

#[test]
fn exact_satisfies_kkt_and_beats_every_feasible_point() {
    for (t, p) in problems().iter().enumerate() {
        for ch in 0..3 {
            let mut c = start(p.n(), t as u64);
            exact::solve(p, ch, &mut c);
            assert!(c.iter().all(|x| (0.0..=1.0).contains(x)));
            assert!(
                p.kkt_residual(ch, &c) < 1e-10,
                "problem {t}: kkt {}",
                p.kkt_residual(ch, &c)
            );
            let best = p.objective(ch, &c);
            let mut rng = Pcg64::seed_from_u64(100 + t as u64);
            for _ in 0..50 {
                let y: Vec<f64> = (0..p.n()).map(|_| rng.random_range(0.0..1.0)).collect();
                assert!(p.objective(ch, &y) >= best - 1e-12);
            }
        }
    }
}

/// The minimum over every choice of {at lower bound, at upper bound, free} per variable, each
/// free subproblem solved by Gaussian elimination: the textbook definition of the optimum.
fn brute_force(p: &Problem, ch: usize) -> f64 {
    let n = p.n();
    let mut best = f64::INFINITY;
    for code in 0..3usize.pow(n as u32) {
        let mut state = vec![0u8; n];
        let mut k = code;
        for s in state.iter_mut() {
            *s = (k % 3) as u8;
            k /= 3;
        }
        let mut c: Vec<f64> = state
            .iter()
            .map(|&s| if s == 1 { 1.0 } else { 0.0 })
            .collect();
        let free: Vec<usize> = (0..n).filter(|&i| state[i] == 2).collect();
        let m = free.len();
        let mut a = vec![vec![0.0; m + 1]; m];
        for (r, &i) in free.iter().enumerate() {
            for (s, &j) in free.iter().enumerate() {
                a[r][s] = p.b.get(i, j);
            }
            a[r][m] = p.beta[ch][i]
                - (0..n)
                    .filter(|j| state[*j] != 2)
                    .map(|j| p.b.get(i, j) * c[j])
                    .sum::<f64>();
        }
        let mut ok = true;
        for col in 0..m {
            let piv = (col..m)
                .max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))
                .unwrap();
            if a[piv][col].abs() < 1e-12 {
                ok = false;
                break;
            }
            a.swap(col, piv);
            for r in 0..m {
                if r != col {
                    let f = a[r][col] / a[col][col];
                    let pivot_row = a[col].clone();
                    for (x, p) in a[r].iter_mut().zip(pivot_row).skip(col) {
                        *x -= f * p;
                    }
                }
            }
        }
        if !ok {
            continue;
        }
        for (r, &i) in free.iter().enumerate() {
            c[i] = a[r][m] / a[r][r];
        }
        if c.iter().all(|x| (-1e-12..=1.0 + 1e-12).contains(x)) {
            best = best.min(p.objective(ch, &c));
        }
    }
    best
}

#[test]
fn exact_matches_brute_force_on_small_problems() {
    let mut rng = Pcg64::seed_from_u64(3);
    for t in 0..40 {
        let p = random_problem(&mut rng, 5, 2, 12, &[]);
        for ch in 0..3 {
            let mut c = start(5, t);
            exact::solve(&p, ch, &mut c);
            let (got, want) = (p.objective(ch, &c), brute_force(&p, ch));
            assert!(
                (got - want).abs() <= 1e-12 * (1.0 + want.abs()),
                "trial {t}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn every_solver_keeps_bounds_never_increases_the_objective_and_approaches_the_optimum() {
    for name in SOLVERS.names() {
        let s = solver_at(name, 1e-12);
        for (t, p) in problems().iter().enumerate() {
            for ch in 0..3 {
                let mut star = start(p.n(), 99);
                exact::solve(p, ch, &mut star);
                let l_star = p.objective(ch, &star);
                let mut c: Vec<f64> = start(p.n(), t as u64)
                    .iter()
                    .map(|x| x.clamp(0.0, 1.0))
                    .collect();
                let mut last = p.objective(ch, &c);
                let initial_gap = last - l_star;
                let mut increases = 0;
                s.solve(p, ch, &mut c, None, 3000, &mut |_, x| {
                    assert!(
                        x.iter().all(|v| (0.0..=1.0).contains(v)),
                        "{name}: out of bounds"
                    );
                    let l = p.objective(ch, x);
                    if l > last + 1e-13 * (1.0 + last.abs()) {
                        increases += 1;
                    }
                    last = l;
                });
                assert_eq!(increases, 0, "{name}, problem {t}: the objective increased");
                let gap = p.objective(ch, &c) - l_star;
                assert!(
                    gap >= -1e-12 * (1.0 + l_star),
                    "{name} below the exact optimum: {gap}"
                );
                if name == "paper" {
                    // A first-order method: after 3000 iterations it has closed all but a
                    // thousandth of the initial gap.
                    assert!(
                        gap <= 1e-3 * initial_gap,
                        "paper, problem {t} ch {ch}: gap {gap} of {initial_gap}"
                    );
                } else {
                    assert!(
                        gap <= 1e-9 * (1.0 + l_star),
                        "{name}, problem {t} ch {ch}: gap {gap}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_gap_stop_certifies_its_excess_and_stops_early() {
    for gap in [1e-1, 1e-2, 1e-3] {
        let opts = SolverOptions {
            tolerance: 1e-12,
            gap,
            ..Default::default()
        };
        let s = solver("fast", &opts).unwrap();
        let mut early = 0;
        for (t, p) in problems().iter().enumerate() {
            for ch in 0..3 {
                let mut star = start(p.n(), 99);
                exact::solve(p, ch, &mut star);
                let l_star = p.objective(ch, &star);
                let mut c = start(p.n(), t as u64);
                s.solve(p, ch, &mut c, None, 3000, &mut |_, _| {});
                let l = p.objective(ch, &c);
                assert!(
                    l - l_star <= gap * l + 1e-12 * (1.0 + l_star),
                    "gap {gap}, problem {t} ch {ch}: L {l} against L* {l_star}"
                );
                early += (l - l_star > 1e-9 * (1.0 + l_star)) as usize;
            }
        }
        if gap >= 1e-2 {
            assert!(early > 0, "gap {gap}: every solve ran to the optimum");
        }
    }
}

#[test]
fn one_paper_iteration_by_hand() {
    // B = [[2,1,0],[1,2,1],[0,1,2]], β = [1, 0, 3], c = [0.5, 0.5, 0.5]:
    // g = Bc − β = [0.5, 2, −1.5]; d = g / diag(B) = [0.25, 1, −0.75]; Bd = [1.5, 1.5, −0.5];
    // λ = dᵀg / dᵀBd = 3.25 / 2.25 = 13/9; c − λd = [5/36, −17/18, 19/12] → clamp → [5/36, 0, 1].
    let mut b = Band::zeros(3, 1);
    for (i, j, v) in [
        (0, 0, 2.0),
        (1, 1, 2.0),
        (2, 2, 2.0),
        (0, 1, 1.0),
        (1, 2, 1.0),
    ] {
        b.add(i, j, v);
    }
    let p = Problem {
        b,
        beta: [vec![1.0, 0.0, 3.0], vec![0.0; 3], vec![0.0; 3]],
        gamma: [0.0; 3],
        lo: 0.0,
        hi: 1.0,
    };
    let s = solver_at("paper", 0.0);
    let mut c = vec![0.5; 3];
    s.solve(&p, 0, &mut c, None, 1, &mut |_, _| {});
    let expect = [5.0 / 36.0, 0.0, 1.0];
    for i in 0..3 {
        assert!((c[i] - expect[i]).abs() < 1e-15, "{c:?}");
    }
}

/// The authors' iteration as they coded it, with the gradient recomputed every time.
fn paper_reference(p: &Problem, ch: usize, c: &mut [f64], iterations: u32) {
    let n = c.len();
    let (mut g, mut bd) = (vec![0.0; n], vec![0.0; n]);
    for _ in 0..iterations {
        p.gradient(ch, c, &mut g);
        let d: Vec<f64> = (0..n)
            .map(|i| {
                let bii = p.b.diag(i);
                let di = if bii <= 1e-5 { 0.0 } else { g[i] / bii };
                let blocked = (di < 0.0 && c[i] >= p.hi) || (di > 0.0 && c[i] <= p.lo);
                if blocked {
                    0.0
                } else {
                    di
                }
            })
            .collect();
        p.b.mul(&d, &mut bd);
        let dbd: f64 = d.iter().zip(&bd).map(|(a, b)| a * b).sum();
        let dg: f64 = d.iter().zip(&g).map(|(a, b)| a * b).sum();
        let lambda = if dbd <= 1e-6 { 0.0 } else { dg / dbd };
        for i in 0..n {
            c[i] = (c[i] - lambda * d[i]).clamp(p.lo, p.hi);
        }
    }
}

#[test]
fn paper_solver_follows_the_authors_iterates() {
    // Ours carries the gradient from step to step; theirs recomputes it. Same iterates up to
    // rounding, after 100 steps, on problems whose bounds bind.
    let s = solver_at("paper", 0.0);
    for (t, p) in problems().iter().enumerate() {
        for ch in 0..3 {
            let c0 = start(p.n(), t as u64 * 3 + ch as u64);
            let (mut ours, mut theirs) = (c0.clone(), c0);
            s.solve(p, ch, &mut ours, None, 100, &mut |_, _| {});
            paper_reference(p, ch, &mut theirs, 100);
            for (a, b) in ours.iter().zip(&theirs) {
                assert!((a - b).abs() < 1e-9, "problem {t} ch {ch}: {a} vs {b}");
            }
        }
    }
}

fn film(w: u32, h: u32, f: impl Fn(u32, u32) -> Vec3) -> Film {
    let mut film = Film::new(UVec2::new(w, h));
    for y in 0..h {
        for x in 0..w {
            film.pixels[(y * w + x) as usize] = f(x, y);
        }
    }
    film
}

/// SSIM straight from its definition: 2D Gaussian-weighted window statistics per pixel.
fn ssim_direct(a: &Film, b: &Film, ch: usize, opencv: bool) -> f64 {
    let (w, h) = (a.resolution.x as i64, a.resolution.y as i64);
    let g: Vec<f64> = (-5..=5)
        .map(|x: i64| (-(x * x) as f64 / (2.0 * 2.25)).exp())
        .collect();
    let gs: f64 = g.iter().sum();
    let (c1, c2) = if opencv {
        (6.5025, 58.5225)
    } else {
        (1e-4, 9e-4)
    };
    let refl = |i: i64, n: i64| {
        if i < 0 {
            -i
        } else if i >= n {
            2 * n - 2 - i
        } else {
            i
        }
    };
    let (mut sum, mut count) = (0.0, 0.0);
    let (lo, hix, hiy) = if opencv { (0, w, h) } else { (5, w - 5, h - 5) };
    for y in lo..hiy {
        for x in lo..hix {
            let (mut mx, mut my, mut mxx, mut myy, mut mxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for dy in -5..=5 {
                for dx in -5..=5 {
                    let wgt = g[(dx + 5) as usize] * g[(dy + 5) as usize] / (gs * gs);
                    let (xx, yy) = (refl(x + dx, w), refl(y + dy, h));
                    let va = a.get(xx as u32, yy as u32)[ch] as f64;
                    let vb = b.get(xx as u32, yy as u32)[ch] as f64;
                    mx += wgt * va;
                    my += wgt * vb;
                    mxx += wgt * va * va;
                    myy += wgt * vb * vb;
                    mxy += wgt * va * vb;
                }
            }
            let (vx, vy, vxy) = (mxx - mx * mx, myy - my * my, mxy - mx * my);
            sum += ((2.0 * mx * my + c1) * (2.0 * vxy + c2))
                / ((mx * mx + my * my + c1) * (vx + vy + c2));
            count += 1.0;
        }
    }
    sum / count
}

#[test]
fn row_fed_metrics_of_several_images_match_the_formulas() {
    use parallax::render::metrics::RowMetrics;
    // A Wang-sized image, and one shorter than the window for OpenCV's reflected borders.
    for (w, h, variant, opencv) in [
        (23, 17, SsimVariant::Wang, false),
        (13, 7, SsimVariant::OpenCv, true),
    ] {
        let reference = film(w, h, |x, y| {
            Vec3::new((x * y % 5) as f32 / 5.0, 0.3, (x as f32 * 0.2).sin().abs())
        });
        let mut images: Vec<Film> = (0..3)
            .map(|i| {
                film(w, h, |x, y| {
                    Vec3::new(
                        ((x + i * y) % 7) as f32 / 7.0,
                        (y as f32 * 0.1 * i as f32).fract(),
                        0.5,
                    )
                })
            })
            .collect();
        // A repeat of the one before (a converged solver's snapshot), and one that repeats
        // it in its top rows only.
        images.push(images[2].clone());
        let mut partly = images[2].clone();
        partly.pixels[w as usize * (h as usize - 2)] = Vec3::splat(0.9);
        images.push(partly);
        let mut m = RowMetrics::new(reference.resolution, images.len(), variant);
        let wu = w as usize;
        for y in 0..h as usize {
            m.push_row(&reference.pixels[y * wu..(y + 1) * wu], |i| {
                &images[i].pixels[y * wu..(y + 1) * wu]
            });
        }
        for (img, (mse_got, ssim_got)) in images.iter().zip(m.finish()) {
            for ch in 0..3 {
                let d = ssim_direct(img, &reference, ch, opencv);
                assert!(
                    (ssim_got[ch] - d).abs() < 1e-12,
                    "{variant:?} ch {ch}: {} vs {d}",
                    ssim_got[ch]
                );
            }
            assert_eq!(mse_got, mse(img, &reference));
        }
    }
}

#[test]
fn ssim_and_mse_match_their_formulas() {
    let a = film(23, 17, |x, y| {
        Vec3::new(
            (x as f32 * 0.37).sin().abs(),
            (y as f32 * 0.11).fract(),
            ((x * y) % 7) as f32 / 7.0,
        )
    });
    let b = film(23, 17, |x, y| {
        Vec3::new(
            ((x + y) as f32 * 0.29).cos().abs(),
            (x as f32 * 0.05).fract(),
            ((x + 2 * y) % 5) as f32 / 5.0,
        )
    });
    for (variant, opencv) in [(SsimVariant::Wang, false), (SsimVariant::OpenCv, true)] {
        let s = ssim(&a, &b, variant);
        for ch in 0..3 {
            let d = ssim_direct(&a, &b, ch, opencv);
            assert!(
                (s[ch] - d).abs() < 1e-12,
                "{variant:?} ch {ch}: {} vs {d}",
                s[ch]
            );
        }
        let same = ssim(&a, &a, variant);
        assert!((same - glam::DVec3::ONE).abs().max_element() < 1e-12);
    }
    let m = mse(&a, &b);
    for ch in 0..3 {
        let direct: f64 = a
            .pixels
            .iter()
            .zip(&b.pixels)
            .map(|(x, y)| (x[ch] as f64 - y[ch] as f64).powi(2))
            .sum::<f64>()
            / (23.0 * 17.0);
        assert!((m[ch] - direct).abs() < 1e-15);
    }
}

#[test]
fn warm_started_solvers_reach_the_same_optimum() {
    // The neighbour's solution as a warm start: a nearby problem's optimum.
    let ps = problems();
    for name in ["active", "pgs"] {
        let s = solver_at(name, 1e-12);
        for pair in ps.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            if a.n() != b.n() {
                continue;
            }
            let mut warm = start(a.n(), 5);
            exact::solve(a, 0, &mut warm);
            let mut star = start(b.n(), 6);
            exact::solve(b, 0, &mut star);
            let mut c = start(b.n(), 7);
            s.solve(b, 0, &mut c, Some(&warm), 3000, &mut |_, x| {
                assert!(x.iter().all(|v| (0.0..=1.0).contains(v)));
            });
            let gap = b.objective(0, &c) - b.objective(0, &star);
            assert!(
                gap.abs() <= 1e-9 * (1.0 + b.objective(0, &star)),
                "{name}: {gap}"
            );
        }
    }
}

#[test]
fn no_solver_ends_an_iteration_above_its_start_even_from_a_bad_warm_start() {
    // The warm start is a neighbour's solution; across an edge it is the wrong answer. Here
    // it is the far corner of the box from the optimum: every iterate must still be at or
    // below this pixel's own (clamped) start, and never rise.
    let ps = problems();
    for name in SOLVERS.names() {
        let s = solver_at(name, 1e-12);
        for (t, p) in ps.iter().enumerate() {
            for ch in 0..3 {
                let mut star = start(p.n(), 3);
                exact::solve(p, ch, &mut star);
                let bad: Vec<f64> = star
                    .iter()
                    .map(|&x| if x < 0.5 { 1.0 } else { 0.0 })
                    .collect();
                let near: Vec<f64> = star.iter().map(|x| (x + 0.01).clamp(0.0, 1.0)).collect();
                let own = p.objective(ch, &near);
                assert!(p.objective(ch, &bad) > own, "the warm start is worse");
                for iterations in [1, 2, 100] {
                    let mut c = near.clone();
                    let mut last = own;
                    s.solve(p, ch, &mut c, Some(&bad), iterations, &mut |it, x| {
                        let l = p.objective(ch, x);
                        assert!(
                            l <= last + 1e-13 * (1.0 + last.abs()),
                            "{name}, problem {t} ch {ch}, iteration {it} of {iterations}: \
                             {l} above {last} (start {own})"
                        );
                        last = l;
                    });
                }
            }
        }
    }
}

#[test]
fn objective_difference_is_the_difference_of_objectives() {
    let ps = problems();
    for (t, p) in ps.iter().enumerate() {
        let a: Vec<f64> = start(p.n(), t as u64)
            .iter()
            .map(|x| x.clamp(0.0, 1.0))
            .collect();
        // b shares every other coordinate with a.
        let b: Vec<f64> = a
            .iter()
            .enumerate()
            .map(|(i, &x)| if i % 2 == 0 { x } else { 1.0 - x })
            .collect();
        for ch in 0..3 {
            let want = p.objective(ch, &a) - p.objective(ch, &b);
            let got = p.objective_difference(ch, &a, &b);
            assert!(
                (got - want).abs() <= 1e-12 * (1.0 + want.abs()),
                "{t} {ch}: {got} vs {want}"
            );
            assert_eq!(p.objective_difference(ch, &a, &a), 0.0);
        }
    }
}
