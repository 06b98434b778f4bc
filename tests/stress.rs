//! Numerical stress tests of the display model and the optimizer stage at the extremes:
//! diffuser widths from 1e-4 to 1e3, finite and infinite vertical spread, 301 projectors,
//! viewers whose raw weights all underflow, projectors no viewer sees (B_ii = 0), ground truth
//! outside the bounds, screens 1e6 and 1e-3 units wide, f32 films accumulated in f64. Each
//! asserts finite outputs inside the bounds, objectives that never increase, and agreement
//! with the exact solver.

use glam::{UVec2, Vec3};
use indicatif::ProgressBar;
use parallax::display::Display;
use parallax::optimizer::stage::{run, StageOptions, StageOutput};
use parallax::optimizer::{assemble, AssembleOptions, Scratch};
use parallax::render::film::Film;
use parallax::scene::{from_str, LoadOptions};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::path::Path;

/// A display shaped like the paper's, scaled by `scale`, with `projectors` projectors.
struct Setup {
    scale: f64,
    projectors: usize,
    sigma_rho: &'static str,
    sigma_eta: &'static str,
    /// Added to every viewer's x (before scaling).
    viewer_shift: f64,
}

impl Default for Setup {
    fn default() -> Self {
        Setup {
            scale: 1.0,
            projectors: 41,
            sigma_rho: "0.158",
            sigma_eta: "null",
            viewer_shift: 0.0,
        }
    }
}

const RES: [u32; 2] = [6, 4];

fn display(s: &Setup) -> Display {
    let k = s.scale;
    let json = format!(
        r#"{{ "display": {{
        "screen": {{"size": [{}, {}], "resolution": [{}, {}]}},
        "projectors": {{"count": {}, "first": [{}, 0, {}], "last": [{}, 0, {}]}},
        "observers": {{"count": 101, "first": [{}, 0, {}], "last": [{}, 0, {}]}},
        "diffuser": {{"sigma_rho": {}, "sigma_eta": {}, "angle": "tan", "model": "conical"}} }} }}"#,
        400.0 * k,
        300.0 * k,
        RES[0],
        RES[1],
        s.projectors,
        -1000.0 * k,
        -400.0 * k,
        1000.0 * k,
        -400.0 * k,
        (s.viewer_shift - 500.0) * k,
        400.0 * k,
        (s.viewer_shift + 500.0) * k,
        400.0 * k,
        s.sigma_rho,
        s.sigma_eta,
    );
    from_str(&json, Path::new("."), LoadOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .display
        .expect("a display")
}

/// Films of the display's resolution with values drawn from `range`.
fn films(count: usize, seed: u64, range: std::ops::Range<f32>) -> Vec<Film> {
    let mut rng = Pcg64::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let mut f = Film::new(UVec2::from(RES));
            for p in &mut f.pixels {
                *p = Vec3::new(
                    rng.random_range(range.clone()),
                    rng.random_range(range.clone()),
                    rng.random_range(range.clone()),
                );
            }
            f
        })
        .collect()
}

fn stage(d: &Display, gts: &[Film], initial: &[Film], solver: &str) -> StageOutput {
    let opts = StageOptions {
        solver: solver.into(),
        // Enough active-set steps for 301 variables with many bounds active.
        iterations: 400,
        snapshots: vec![0, 1, 2, 5, 10, 20, 50, 100, 400],
        optimum_pixels: usize::MAX,
        tolerance: 1e-12,
        ..Default::default()
    };
    run(d, gts, initial, &opts, &ProgressBar::hidden()).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs every solver on the setup's display, ground truth partly outside the bounds, and
/// checks the stage's promises. Returns the exact solver's objective.
fn check(s: &Setup, what: &str) -> f64 {
    let d = display(s);
    let gts = films(d.viewers.len(), 1, -0.3..1.3);
    let initial = films(d.projector_count(), 2, -0.5..1.5);
    let [lo, hi] = d.bounds;
    let exact = stage(&d, &gts, &initial, "exact");
    let l_star: f64 = exact.optimum.objective.iter().sum();
    assert!(l_star.is_finite() && l_star >= 0.0, "{what}: L* = {l_star}");
    for solver in ["paper", "fast", "pgs", "exact"] {
        let out = stage(&d, &gts, &initial, solver);
        for (k, set) in out.films.iter().enumerate().skip(1) {
            for v in set
                .iter()
                .flat_map(|f| &f.pixels)
                .flat_map(|p| p.to_array())
            {
                assert!(
                    v.is_finite() && (lo as f32..=hi as f32).contains(&v),
                    "{what}, {solver}, snapshot {k}: value {v}"
                );
            }
        }
        let objectives: Vec<f64> = out.stats.iter().map(|s| s.objective.iter().sum()).collect();
        for w in objectives.windows(2).skip(1) {
            assert!(
                w[1] <= w[0] * (1.0 + 1e-12) + 1e-300,
                "{what}, {solver}: objective rose {objectives:?}"
            );
        }
        let last = *objectives.last().expect("snapshots");
        let sample: f64 = out.optimum.objective.iter().sum();
        assert!(
            (sample - l_star).abs() <= 1e-9 * l_star.max(1e-300),
            "{what}, {solver}: the stage's own optimum {sample} vs exact {l_star}"
        );
        assert!(
            last >= l_star * (1.0 - 1e-9),
            "{what}, {solver}: {last} below the optimum {l_star}"
        );
        if solver != "paper" && solver != "pgs" {
            assert!(
                last <= l_star * (1.0 + 1e-9) + 1e-15,
                "{what}, {solver}: {last} vs optimum {l_star}"
            );
        }
    }
    l_star
}

#[test]
fn diffuser_widths_from_1e_4_to_1e3() {
    for sigma_rho in ["1e-4", "1e-2", "0.158", "1", "1e3"] {
        check(
            &Setup {
                sigma_rho,
                ..Default::default()
            },
            &format!("σρ {sigma_rho}"),
        );
    }
}

#[test]
fn finite_vertical_spread() {
    for sigma_eta in ["1e-3", "0.5", "1e3"] {
        check(
            &Setup {
                sigma_eta,
                ..Default::default()
            },
            &format!("ση {sigma_eta}"),
        );
    }
}

#[test]
fn three_hundred_and_one_projectors() {
    check(
        &Setup {
            projectors: 301,
            ..Default::default()
        },
        "301 projectors",
    );
}

#[test]
fn viewers_far_outside_the_cover_where_every_raw_weight_underflows() {
    let s = Setup {
        viewer_shift: 1e7,
        sigma_rho: "1e-2",
        ..Default::default()
    };
    let d = display(&s);
    // exp(-Δρ²/σρ²) underflows for every projector of every viewer.
    let to_viewer = d
        .diffuser
        .rho_eta(d.viewers[0] - d.screen.pixel_center(0, 0));
    let to_near = d
        .diffuser
        .rho_eta(d.projectors[40] - d.screen.pixel_center(0, 0));
    assert_eq!(d.diffuser.log_weight(to_near, to_viewer).exp(), 0.0);
    check(&s, "underflowing viewers");
}

#[test]
fn screens_1e6_and_1e_3_wide_give_the_same_problem() {
    // The geometry enters only through directions, so scaling it changes nothing but rounding.
    // Powers of two keep the (f32) scene numbers exact: screens 819,200 and 7.6e-4 wide.
    let base = check(&Setup::default(), "scale 1");
    for scale in [2f64.powi(11), 2f64.powi(-19)] {
        let l = check(
            &Setup {
                scale,
                ..Default::default()
            },
            &format!("scale {scale}"),
        );
        assert!(
            (l - base).abs() <= 1e-9 * base,
            "scale {scale}: L* {l} vs {base}"
        );
    }
}

#[test]
fn unseen_projectors_have_zero_rows_and_stay_put() {
    // The paper's geometry: the outermost projectors reach no viewer (B_ii = 0).
    let d = display(&Setup::default());
    let gts = films(d.viewers.len(), 3, 0.0..1.0);
    let p = assemble(
        &d,
        &gts,
        0,
        0,
        AssembleOptions::default(),
        &mut Scratch::default(),
    );
    let zero: Vec<usize> = (0..p.n()).filter(|&i| p.b.diag(i) == 0.0).collect();
    assert!(zero.len() >= 2, "no unseen projector to test: {zero:?}");
    for &i in &zero {
        assert!((0..p.n()).all(|j| p.b.get(i, j) == 0.0 && p.b.get(j, i) == 0.0));
        assert!(p.beta.iter().all(|b| b[i] == 0.0));
    }
    check(&Setup::default(), "unseen projectors");
}

#[test]
fn f32_films_accumulate_in_f64() {
    // 101 viewers of values 1 + k·2⁻²³ (one f32 ulp apart): the objective at c = 1 is
    // Σ μ_k (1 − v_k)² ≈ 5e-11, far below f32's resolution of cᵀBc − 2βᵀc + γ ≈ 1 − 2 + 1.
    // In f64 that expanded form cancels to within a few f64 ulps of γ.
    let d = display(&Setup::default());
    let ulp = f32::EPSILON;
    let gts: Vec<Film> = (0..d.viewers.len())
        .map(|k| {
            let mut f = Film::new(UVec2::from(RES));
            f.pixels.fill(Vec3::splat(1.0 + k as f32 * ulp));
            f
        })
        .collect();
    let every_weight = AssembleOptions {
        threshold: 0.0,
        ..Default::default()
    };
    let p = assemble(&d, &gts, 2, 1, every_weight, &mut Scratch::default());
    let c = vec![1.0; p.n()];
    let expect: f64 = (0..d.viewers.len())
        .map(|k| d.viewer_weights[k] * (k as f64 * ulp as f64).powi(2))
        .sum();
    let l = p.objective(0, &c);
    assert!(expect > 1e3 * f32::EPSILON as f64 * f32::EPSILON as f64);
    assert!(
        (l - expect).abs() <= 1e-14 * p.gamma[0],
        "objective {l} vs {expect} from the definition (γ {})",
        p.gamma[0]
    );
}

#[test]
fn uniform_ground_truth_takes_the_closed_form_and_matches_the_solve() {
    let d = display(&Setup::default());
    let gts: Vec<Film> = (0..d.viewers.len())
        .map(|_| {
            let mut f = Film::new(UVec2::from(RES));
            f.pixels.fill(Vec3::new(0.25, 0.5, 0.75));
            f
        })
        .collect();
    let initial = films(d.projector_count(), 4, 0.0..1.0);
    let mut opts = StageOptions {
        iterations: 20,
        optimum_pixels: usize::MAX,
        ..Default::default()
    };
    let skipped = run(&d, &gts, &initial, &opts, &ProgressBar::hidden()).unwrap();
    assert_eq!(skipped.uniform_skipped, 3 * (RES[0] * RES[1]) as u64);
    opts.skip_uniform = Some(false);
    let solved = run(&d, &gts, &initial, &opts, &ProgressBar::hidden()).unwrap();
    assert_eq!(solved.uniform_skipped, 0);
    let l_skip: f64 = skipped.stats.last().unwrap().objective.iter().sum();
    let l_solve: f64 = solved.stats.last().unwrap().objective.iter().sum();
    // L = 0 up to the cancellation of cᵀBc − 2βᵀc + γ, a few ulps of γ ≈ 0.875 per pixel.
    assert!(l_skip <= 1e-14, "closed form leaves {l_skip}");
    assert!(l_solve <= 1e-12, "the solve leaves {l_solve}");
    assert!(skipped.films.last().unwrap()[7]
        .pixels
        .iter()
        .all(|p| *p == Vec3::new(0.25, 0.5, 0.75)));
}

#[test]
fn weight_band_skip_changes_no_entry_and_no_result() {
    let d = display(&Setup::default());
    let gts = films(d.viewers.len(), 5, 0.0..1.0);
    let full = AssembleOptions {
        weight_band: false,
        ..Default::default()
    };
    for (x, y) in [(0, 0), (2, 1), (RES[0] - 1, RES[1] - 1)] {
        let band = assemble(
            &d,
            &gts,
            x,
            y,
            AssembleOptions::default(),
            &mut Scratch::default(),
        );
        let dense = assemble(&d, &gts, x, y, full, &mut Scratch::default());
        let m = d.projector_count();
        assert_eq!(dense.b.bandwidth(), m - 1);
        assert!(band.b.bandwidth() < m / 2, "the band is narrow here");
        for i in 0..m {
            for j in 0..m {
                assert_eq!(
                    band.b.get(i, j),
                    dense.b.get(i, j),
                    "B[{i}][{j}] at ({x}, {y})"
                );
            }
        }
        assert_eq!((band.beta, band.gamma), (dense.beta, dense.gamma));
    }
    let initial = films(d.projector_count(), 6, 0.0..1.0);
    let mut opts = StageOptions {
        iterations: 20,
        snapshots: vec![0, 1, 20],
        ..Default::default()
    };
    for solver in ["paper", "fast", "pgs"] {
        opts.solver = solver.into();
        opts.assembly.weight_band = true;
        let on = run(&d, &gts, &initial, &opts, &ProgressBar::hidden()).unwrap();
        opts.assembly.weight_band = false;
        let off = run(&d, &gts, &initial, &opts, &ProgressBar::hidden()).unwrap();
        assert_eq!(on.films, off.films, "{solver}: projector images differ");
        assert_eq!(on.stats, off.stats, "{solver}: objectives differ");
    }
}

#[test]
fn repeated_channels_reuse_the_solve_and_change_no_result() {
    let d = display(&Setup::default());
    // Blue repeats green at every pixel of every film, ground truth and start alike.
    let blue_is_green = |mut films: Vec<Film>| {
        for p in films.iter_mut().flat_map(|f| &mut f.pixels) {
            p.z = p.y;
        }
        films
    };
    let gts = blue_is_green(films(d.viewers.len(), 7, 0.0..1.0));
    let mut initial = blue_is_green(films(d.projector_count(), 8, 0.0..1.0));
    let pixels = (RES[0] * RES[1]) as u64;
    let mut opts = StageOptions {
        iterations: 20,
        snapshots: vec![0, 1, 3, 20],
        optimum_pixels: usize::MAX,
        ..Default::default()
    };
    // Films bit for bit: 0.0 and −0.0 are equal as numbers but not as bytes.
    let bits = |films: &[Vec<Film>]| -> Vec<u32> {
        let values = films.iter().flatten().flat_map(|f| &f.pixels);
        values
            .flat_map(|p| p.to_array())
            .map(f32::to_bits)
            .collect()
    };
    for perturbed in [false, true] {
        if perturbed {
            // One start differs at pixel (2, 1): that solve and the warm starts after it in
            // its row are no longer repeats. At pixel (4, 3) the starts differ only in the
            // sign of zero, which projectors no viewer sees keep.
            initial[20].pixels[RES[0] as usize + 2].z += 0.125;
            for f in &mut initial {
                let p = &mut f.pixels[3 * RES[0] as usize + 4];
                (p.y, p.z) = (0.0, -0.0);
            }
        }
        for solver in ["paper", "fast", "pgs", "exact"] {
            opts.solver = solver.into();
            opts.skip_repeated = true;
            let on = run(&d, &gts, &initial, &opts, &ProgressBar::hidden()).unwrap();
            opts.skip_repeated = false;
            let off = run(&d, &gts, &initial, &opts, &ProgressBar::hidden()).unwrap();
            assert!(
                bits(&on.films) == bits(&off.films),
                "{solver}: projector images differ"
            );
            assert_eq!(on.stats, off.stats, "{solver}: objectives differ");
            assert_eq!(on.optimum, off.optimum, "{solver}: optima differ");
            assert_eq!(off.repeated_skipped, 0);
            if perturbed {
                assert!(
                    (RES[0] as u64..pixels).contains(&on.repeated_skipped),
                    "{solver}: {} repeats",
                    on.repeated_skipped
                );
            } else {
                assert_eq!(on.repeated_skipped, pixels, "{solver}");
            }
        }
    }
}
