//! The display model against the paper's geometry and closed-form facts.

mod common;

use common::{assert_packets_are_single_rays, scattered_films};
use glam::{DVec3, UVec2, Vec2, Vec3};
use parallax::display::cameras::{viewer_camera, DisplayCamera};
use parallax::display::perceive::perceive;
use parallax::display::{Display, ProjectorDirections};
use parallax::render::camera::Camera;
use parallax::render::film::Film;
use parallax::render::sampler::CameraSample;
use parallax::render::RenderJob;
use parallax::scene::{from_str, LoadOptions, Scene};
use std::path::Path;

/// The paper's display (41 projectors at z = -400, 101 viewers at z = 400, 400×300 screen).
fn paper_display(extra: &str, sigma_rho: &str) -> String {
    format!(
        r#""display": {{
        "screen": {{"size": [400, 300], "resolution": [40, 30]}},
        "projectors": {{"count": 41, "first": [-1000, 0, -400], "last": [1000, 0, -400]}},
        "observers": {{"count": 101, "first": [-500, 0, 400], "last": [500, 0, 400]}},
        "diffuser": {{"sigma_rho": {sigma_rho}, "sigma_eta": null, "angle": "tan", "model": "conical"}} {extra} }}"#
    )
}

fn load(json: &str) -> Scene {
    from_str(json, Path::new("."), LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn display(json: &str) -> Display {
    load(json).display.expect("display block")
}

#[test]
fn cone_meets_viewer_line_at_mirror_point_on_every_row() {
    let d = display(&format!("{{ {} }}", paper_display("", "0.158")));
    for i in [0usize, 7, 20, 33, 40] {
        let cam = DisplayCamera::new(&d, i);
        let xp = d.projectors[i].x;
        for v in 0..30 {
            for u in [0u32, 11, 39] {
                let s = d.screen.pixel_center(u, v);
                let e = cam
                    .eye_for(s)
                    .expect("the paper's cone always meets the line");
                assert!(
                    (e.x - (2.0 * s.x - xp)).abs() < 1e-9,
                    "row {v}: {e} vs {}",
                    2.0 * s.x - xp
                );
                assert!(e.y.abs() < 1e-9 && (e.z - 400.0).abs() < 1e-9, "{e}");
            }
        }
    }
}

#[test]
fn display_camera_ray_passes_through_its_screen_point() {
    let d = display(&format!("{{ {} }}", paper_display("", "0.158")));
    let cam = DisplayCamera::new(&d, 12);
    for film in [
        Vec2::new(0.25, 0.75),
        Vec2::new(17.5, 3.2),
        Vec2::new(39.9, 29.9),
    ] {
        let ray = cam.generate_ray(&CameraSample::at(film)).unwrap();
        let s = d.screen.point(film.x as f64, film.y as f64).as_vec3();
        let t = (s - ray.origin).dot(ray.dir);
        assert!(t > 0.0);
        assert!((ray.at(t) - s).length() < 1e-3, "{} vs {s}", ray.at(t));
        assert!(
            (ray.origin.z - 400.0).abs() < 1e-3,
            "starts on the viewer line"
        );
    }
}

#[test]
fn straight_through_projector_has_the_largest_weight_and_weights_sum_to_one() {
    let d = display(&format!("{{ {} }}", paper_display("", "0.158")));
    let mut w = vec![0.0; 41];
    // s = (0, 0, 0), viewer at x = -100: the straight line continues to x = 100 at z = -400,
    // projector (100 + 1000) / 50 = 22.
    d.weights(DVec3::ZERO, DVec3::new(-100.0, 0.0, 400.0), &mut w);
    let best = (0..41).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap();
    assert_eq!(best, 22);
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // Neighbours differ by 0.125 in tangent: ratio exp(-40·0.125²) = 0.535 (README).
    assert!(
        (w[21] / w[22] - (-40.0f64 * 0.125 * 0.125).exp()).abs() < 2e-3,
        "{}",
        w[21] / w[22]
    );
}

#[test]
fn weights_from_shared_projector_directions_follow_the_model() {
    // The assembly takes the projectors' directions once per pixel for all viewers; its
    // weights against the model written out here: conical ρ = sign(dz)·dx/√(dy² + dz²),
    // "tan" (a(t) = t), no vertical term, w_i ∝ exp(−(ρ_i − ρ_e)²/σρ²), summing to 1.
    let d = display(&format!("{{ {} }}", paper_display("", "0.158")));
    let sigma = d.diffuser.sigma_rho; // 0.158 as the scene's f32
    assert_eq!(sigma, 0.158f32 as f64);
    let rho = |v: DVec3| v.z.signum() * v.x / (v.y * v.y + v.z * v.z).sqrt();
    let mut dirs = ProjectorDirections::default();
    let mut got = vec![0.0; 41];
    for (u, v) in [(0, 0), (17, 9), (39, 29)] {
        let s = d.screen.pixel_center(u, v);
        d.projector_directions(s, &mut dirs);
        assert!(dirs.row.is_some(), "a row of projectors is seen as one");
        for e in [d.viewers[0], d.viewers[50], d.viewers[100]] {
            d.weights_toward(&dirs, s, e, &mut got);
            let raw: Vec<f64> = d
                .projectors
                .iter()
                .map(|p| (-((rho(*p - s) - rho(e - s)) / sigma).powi(2)).exp())
                .collect();
            let sum: f64 = raw.iter().sum();
            for (i, (g, r)) in got.iter().zip(&raw).enumerate() {
                let want = r / sum;
                assert!(
                    (g - want).abs() <= 1e-12 + 1e-9 * want,
                    "pixel ({u}, {v}), viewer {e}, projector {i}: {g} vs {want}"
                );
            }
        }
    }
}

/// `weights_toward_each` (a few viewers side by side along a row of projectors) gives each
/// viewer's `weights_toward`, bit for bit: for any number of viewers, widths from narrow to
/// wide, and projectors off a row (the per-projector path).
#[test]
fn weights_of_viewers_side_by_side_are_each_viewers_own() {
    let tilted = paper_display("", "0.158").replace("[1000, 0, -400]", "[1000, 0, -300]");
    let mut scenes: Vec<String> = ["1e-3", "0.05", "0.158", "2", "1e3"]
        .iter()
        .map(|sigma| paper_display("", sigma))
        .collect();
    scenes.push(tilted);
    for scene in &scenes {
        let d = display(&format!("{{ {scene} }}"));
        let m = d.projector_count();
        let mut dirs = ProjectorDirections::default();
        for (u, v) in [(0, 0), (17, 9), (39, 29), (799, 599)] {
            let s = d.screen.pixel_center(u, v);
            d.projector_directions(s, &mut dirs);
            for n in [0, 1, 3, 4, 5, 9, 101] {
                let viewers: Vec<DVec3> = (0..n)
                    .map(|k| d.viewers[(k * 37) % d.viewers.len()] + DVec3::X * k as f64)
                    .collect();
                let mut each = vec![f64::NAN; n * m];
                d.weights_toward_each(&dirs, s, &viewers, &mut each);
                let mut one = vec![f64::NAN; m];
                for (k, &e) in viewers.iter().enumerate() {
                    d.weights_toward(&dirs, s, e, &mut one);
                    let got = &each[k * m..(k + 1) * m];
                    let bits = |w: &[f64]| w.iter().map(|w| w.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(got), bits(&one), "viewer {k} of {n} at ({u}, {v})");
                }
            }
        }
    }
}

/// The row path of `weights_toward` (products of ratios from the peak) against the
/// per-projector exps of `weights`, over every pixel and viewer of the paper's display at
/// 40×30, and for widths from very narrow to very wide: equal to rounding.
#[test]
fn row_weights_equal_the_per_projector_weights_to_rounding() {
    for sigma in ["1e-3", "0.05", "0.158", "2", "1e3"] {
        let d = display(&format!("{{ {} }}", paper_display("", sigma)));
        let (mut dirs, mut fast, mut slow) =
            (ProjectorDirections::default(), vec![0.0; 41], vec![0.0; 41]);
        // The relative error of a weight grows with its exponent's size, in both paths (the
        // exponent itself carries |e|·ε, and each projector's ρ its own rounding, which the
        // row path replaces by the ideal row): bounded separately where weights count (>= 1e-12
        // of the largest, what perceiving keeps) and below.
        let (mut worst, mut worst_tiny): (f64, f64) = (0.0, 0.0);
        for v in 0..30 {
            for u in 0..40 {
                let s = d.screen.pixel_center(u, v);
                d.projector_directions(s, &mut dirs);
                assert!(dirs.row.is_some());
                for &e in &d.viewers {
                    d.weights_toward(&dirs, s, e, &mut fast);
                    d.weights(s, e, &mut slow);
                    for (f, w) in fast.iter().zip(&slow) {
                        // Weights below 1e-280 may be 0 on the row path (they count nowhere).
                        if *w >= 1e-12 {
                            worst = worst.max((f - w).abs() / w);
                        } else if *w > 1e-280 {
                            worst_tiny = worst_tiny.max((f - w).abs() / w);
                        } else {
                            assert!(*f <= 1e-280, "{f} where {w}");
                        }
                    }
                }
            }
        }
        // Measured: at most 3.3e-13 and 1.8e-12 (σρ 0.05), 0 at σρ 1e-3.
        assert!(worst < 1e-12, "σρ {sigma}: relative difference {worst:e}");
        assert!(
            worst_tiny < 1e-10,
            "σρ {sigma}: relative difference {worst_tiny:e} of tiny weights"
        );
    }
    // A viewer far off the line: the per-projector exponents are differences of numbers of
    // 1e6, with 1e-10 of rounding; the row path's stay small. Close, finite, summing to 1.
    let d = display(&format!("{{ {} }}", paper_display("", "2")));
    let (mut dirs, mut fast, mut slow) =
        (ProjectorDirections::default(), vec![0.0; 41], vec![0.0; 41]);
    let (s, e) = (d.screen.pixel_center(3, 4), DVec3::new(2e4, 0.0, 10.0));
    d.projector_directions(s, &mut dirs);
    d.weights_toward(&dirs, s, e, &mut fast);
    d.weights(s, e, &mut slow);
    assert!((fast.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    for (f, w) in fast.iter().zip(&slow) {
        assert!(
            f.is_finite() && (f - w).abs() <= 1e-8 * w + 1e-300,
            "{f} {w}"
        );
    }
    // Projectors off one row (a tilted line): the per-projector path.
    let tilted = paper_display("", "0.158").replace("[1000, 0, -400]", "[1000, 0, -300]");
    let d = display(&format!("{{ {tilted} }}"));
    let mut dirs = ProjectorDirections::default();
    d.projector_directions(DVec3::new(10.0, 5.0, 0.0), &mut dirs);
    assert!(dirs.row.is_none());
}

#[test]
fn weights_stay_finite_for_extreme_widths_and_far_viewers() {
    for sigma in ["1e-4", "1e-2", "1", "1e3"] {
        let d = display(&format!("{{ {} }}", paper_display("", sigma)));
        let mut w = vec![0.0; 41];
        for e in [
            DVec3::new(3.0, 0.0, 400.0),
            DVec3::new(1e6, 0.0, 400.0),
            DVec3::new(-1e7, 50.0, 1.0),
        ] {
            for s in [DVec3::ZERO, d.screen.pixel_center(39, 0)] {
                d.weights(s, e, &mut w);
                assert!(
                    w.iter().all(|x| x.is_finite() && *x >= 0.0),
                    "σ {sigma}, e {e}: {w:?}"
                );
                assert!(
                    (w.iter().sum::<f64>() - 1.0).abs() < 1e-12,
                    "σ {sigma}, e {e}"
                );
            }
        }
    }
}

#[test]
fn tiny_sigma_and_viewer_on_the_cone_intersections_reproduce_ground_truth() {
    // Pixel centres are x = -195 + 10u; with the viewer at x = 10, projector x = 2·s.x - 10
    // = -400 + 20u: one projector per pixel column, 40 in all, so every pixel's
    // straight-through projector exists. A glossy plane at screen depth makes shading depend
    // on the view direction.
    let scene_json = |sigma: &str| {
        format!(
            r#"{{ "display": {{
            "screen": {{"size": [400, 300], "resolution": [40, 30]}},
            "projectors": {{"count": 40, "first": [-400, 0, -400], "last": [380, 0, -400]}},
            "observers": {{"count": 3, "first": [-90, 0, 400], "last": [110, 0, 400]}},
            "diffuser": {{"sigma_rho": {sigma}, "sigma_eta": null, "angle": "tan", "model": "conical"}} }},
          "sampler": {{"type": "halton", "spp": 1, "pixel_center": true}},
          "shapes": [{{"type": "quad", "size": [2000, 2000],
                      "material": {{"type": "plastic", "kd": [0.2, 0.3, 0.1], "ks": 0.6, "roughness": 0.05}}}}],
          "lights": [{{"type": "point", "position": [60, 40, 300], "intensity": 2e5}}] }}"#
        )
    };
    let viewer = DVec3::new(10.0, 0.0, 400.0);
    let run = |sigma: &str| {
        let scene = load(&scene_json(sigma));
        let d = scene.display.as_ref().unwrap();
        let sampler = scene.sampler_for(d.screen.resolution);
        let job = |camera: &dyn Camera| {
            RenderJob {
                world: &scene.world,
                camera,
                sampler: sampler.as_ref(),
                integrator: scene.integrator.as_ref(),
                resolution: d.screen.resolution,
                film: None,
            }
            .render(&indicatif::ProgressBar::hidden())
        };
        let projectors: Vec<Film> = (0..40).map(|i| job(&DisplayCamera::new(d, i))).collect();
        let gt = job(&viewer_camera(d, viewer, d.screen.resolution));
        let seen = perceive(d, &projectors, viewer).unwrap();
        let max_diff = gt
            .pixels
            .iter()
            .zip(&seen.pixels)
            .map(|(a, b)| (*a - *b).abs().max_element())
            .fold(0.0f32, f32::max);
        let peak = gt
            .pixels
            .iter()
            .map(|p| p.max_element())
            .fold(0.0f32, f32::max);
        (max_diff, peak)
    };
    let (diff, peak) = run("1e-4");
    assert!(peak > 0.1, "a lit scene");
    assert!(
        diff <= 1e-4 * peak,
        "max |perceived - gt| = {diff} (peak {peak})"
    );
    // With the paper's diffuser, neighbouring projectors blend in and the images differ.
    let (diff, _) = run("0.158");
    assert!(diff > 1e-3 * peak, "{diff}");
}

#[test]
fn viewer_camera_sees_the_screen_exactly() {
    let d = display(&format!("{{ {} }}", paper_display("", "0.158")));
    let res = UVec2::new(40, 30);
    let cam = viewer_camera(&d, DVec3::new(-250.0, 30.0, 400.0), res);
    for (film, x, y) in [
        (Vec2::ZERO, -200.0, 150.0),
        (Vec2::new(40.0, 30.0), 200.0, -150.0),
    ] {
        let r = cam.generate_ray(&CameraSample::at(film)).unwrap();
        let t = -r.origin.z / r.dir.z;
        assert!((r.at(t) - Vec3::new(x, y, 0.0)).length() < 1e-3);
    }
}

#[test]
fn linear_model_meets_the_line_where_dx_over_dz_matches() {
    let json = format!("{{ {} }}", paper_display("", "0.158")).replace("conical", "linear");
    let d = display(&json);
    let cam = DisplayCamera::new(&d, 5);
    let s = d.screen.pixel_center(3, 2);
    let e = cam.eye_for(s).unwrap();
    let p = d.projectors[5];
    let rho_p = (s.x - p.x) / (s.z - p.z);
    assert!(((e.x - s.x) / (e.z - s.z) - rho_p).abs() < 1e-12);
}

#[test]
fn cone_missing_the_line_leaves_black_counted_pixels() {
    // A vertical viewer line through x = 0: the cone of a projector far to the side has a
    // large |ρ| and never meets it.
    let json = String::from(
        r#"{ "display": {
        "screen": {"size": [400, 300], "resolution": [8, 6]},
        "projectors": {"count": 2, "first": [-1000, 0, -400], "last": [1000, 0, -400]},
        "observers": {"count": 2, "first": [0, -100, 400], "last": [0, 100, 400]},
        "diffuser": {"sigma_rho": 0.158} },
        "sampler": {"type": "halton", "spp": 2},
        "shapes": [{"type": "quad", "size": [5000, 5000], "emission": {"radiance": 1}, "transform": [{"translate": [0, 0, -10]}]}] }"#,
    );
    let scene = load(&json);
    let d = scene.display.as_ref().unwrap();
    let sampler = scene.sampler_for(d.screen.resolution);
    let film = RenderJob {
        world: &scene.world,
        camera: &DisplayCamera::new(d, 0),
        sampler: sampler.as_ref(),
        integrator: scene.integrator.as_ref(),
        resolution: d.screen.resolution,
        film: None,
    }
    .render(&indicatif::ProgressBar::hidden());
    assert_eq!(film.camera_misses, 8 * 6 * 2);
    assert!(film.pixels.iter().all(|p| *p == Vec3::ZERO));
}

/// Films of `res` with values from a fixed generator, `seed` apart.
fn noise_films(count: usize, res: UVec2, seed: u32) -> Vec<Film> {
    let mut state = seed.wrapping_mul(0x9E37_79B9).wrapping_add(1);
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        (state >> 8) as f32 / (1u32 << 24) as f32
    };
    (0..count)
        .map(|_| {
            let mut f = Film::new(res);
            for p in &mut f.pixels {
                *p = Vec3::new(next(), next(), next());
            }
            f
        })
        .collect()
}

#[test]
fn the_stage_scores_what_whole_perceived_images_score() {
    use parallax::display::evaluate::ScoreSet;
    use parallax::optimizer::stage::{run_scored, StageOptions};
    use parallax::render::metrics::{mse_and_ssim, psnr, SsimVariant};
    // 40×30 pixels: two and a half row batches, and SSIM windows across their seams.
    let d = display(&format!("{{ {} }}", paper_display("", "0.158")));
    let res = d.screen.resolution;
    let gts = noise_films(d.viewers.len(), res, 1);
    let initial = noise_films(d.projector_count(), res, 2);
    let off_line = [DVec3::new(-30.0, 5.0, 350.0), DVec3::new(42.0, -3.0, 470.0)];
    let off_gts = noise_films(off_line.len(), res, 3);
    let sets = [
        ScoreSet {
            viewers: &d.viewers,
            weights: &d.viewer_weights,
            gts: &gts,
            training: true,
        },
        ScoreSet {
            viewers: &off_line,
            weights: &[0.25, 0.75],
            gts: &off_gts,
            training: false,
        },
    ];
    let opts = |solver: &str| StageOptions {
        solver: solver.into(),
        iterations: 3,
        snapshots: vec![0, 1, 3],
        ..Default::default()
    };
    let runs = [opts("paper"), opts("fast")];
    let hidden = indicatif::ProgressBar::hidden();
    for variant in [SsimVariant::Wang, SsimVariant::OpenCv] {
        let shared = run_scored(&d, &gts, &initial, &runs, &sets, variant, &hidden).unwrap();
        for (run, out) in runs.iter().zip(&shared) {
            assert_eq!(out.kept, vec![0, 1, 3], "keep: None keeps every snapshot");
            // Sharing the pass with another solver changes nothing.
            let one = std::slice::from_ref(run);
            let alone = &run_scored(&d, &gts, &initial, one, &sets, variant, &hidden).unwrap()[0];
            assert_eq!((&out.films, &out.stats), (&alone.films, &alone.stats));
            assert_eq!(out.scores, alone.scores);
            for (set, scores) in sets.iter().zip(&out.scores) {
                for (films, got) in out.films.iter().zip(scores) {
                    let (mut m, mut p, mut s) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
                    for ((&e, &mu), gt) in set.viewers.iter().zip(set.weights).zip(set.gts) {
                        let seen = perceive(&d, films, e).unwrap();
                        let (mse, ssim) = mse_and_ssim(&seen, gt, variant);
                        m += mse * mu;
                        p += psnr(mse) * mu;
                        s += ssim * mu;
                    }
                    assert_eq!((got.mse, got.psnr), (m, p), "{variant:?}");
                    assert_eq!(got.ssim, s, "{variant:?}");
                }
            }
        }
    }
}

#[test]
fn a_display_read_back_from_its_report_is_the_same_display() {
    use parallax::display::report::DisplayJson;
    // What `parallax optimize` and `simulate` rebuild from report.json must be the display
    // the films were rendered for, in display space, bit for bit (1/101, the viewer weight,
    // is one of the numbers a parser that is not correctly rounded gets wrong).
    let d = display(&format!("{{ {} }}", paper_display("", "0.158")));
    let text = serde_json::to_string(&DisplayJson::from_display(&d)).unwrap();
    let back: DisplayJson = serde_json::from_str(&text).unwrap();
    let e = back.to_display().unwrap();
    let bits = |v: &[DVec3]| -> Vec<[u64; 3]> {
        v.iter().map(|p| p.to_array().map(f64::to_bits)).collect()
    };
    assert_eq!(bits(&e.projectors), bits(&d.projectors));
    assert_eq!(bits(&e.viewers), bits(&d.viewers));
    let weight_bits = |v: &[f64]| v.iter().map(|w| w.to_bits()).collect::<Vec<u64>>();
    assert_eq!(
        weight_bits(&e.viewer_weights),
        weight_bits(&d.viewer_weights)
    );
    assert_eq!((e.diffuser, e.bounds), (d.diffuser, d.bounds));
    assert_eq!(
        (e.screen.size, e.screen.resolution),
        (d.screen.size, d.screen.resolution)
    );
}

#[test]
fn display_camera_rays_made_in_lanes_are_its_rays_one_at_a_time() {
    let paper = paper_display("", "0.158");
    let placements = [
        paper.clone(),
        // Tilted viewer line, projectors off the screen's height, a linear diffuser, a
        // viewer line nearly along z: the lanes' degenerate and fallback cases.
        paper.replace(
            r#""first": [-500, 0, 400], "last": [500, 0, 400]"#,
            r#""first": [-500, 40, 300], "last": [700, -30, 520]"#,
        ),
        paper.replace(
            r#""first": [-1000, 0, -400]"#,
            r#""first": [-1000, 90, -150]"#,
        ),
        paper.replace(r#""model": "conical""#, r#""model": "linear""#),
        paper.replace(
            r#""count": 101, "first": [-500, 0, 400], "last": [500, 0, 400]"#,
            r#""count": 2, "first": [30, 0, 300], "last": [31, 0, 500]"#,
        ),
    ];
    for (p, json) in placements.iter().enumerate() {
        let d = display(&format!("{{ {json} }}"));
        let films = scattered_films(2000, d.screen.resolution.as_vec2());
        for i in [0, 13, 40] {
            let cam = DisplayCamera::new(&d, i);
            let what = format!("placement {p}, projector {i}");
            let one = assert_packets_are_single_rays(&cam, &films, &what);
            if p == 0 {
                assert!(
                    one.iter().all(Option::is_some),
                    "the paper's cones all meet the line"
                );
            }
        }
    }
}

#[test]
fn eye_lanes_decide_the_papers_samples_as_the_scalar_camera() {
    use parallax::display::eye_lanes::eye_lanes;
    if !parallax::core::cpu::has_avx2() {
        return;
    }
    let d = display(&format!("{{ {} }}", paper_display("", "0.158")));
    let films = scattered_films(4000, d.screen.resolution.as_vec2());
    let cam = DisplayCamera::new(&d, 7);
    let mut decided = 0;
    for f in films.chunks_exact(4) {
        // SAFETY: AVX2 checked above.
        let l = unsafe { eye_lanes(&d, d.projectors[7], &[f[0], f[1], f[2], f[3]]) };
        for (i, film) in f.iter().enumerate() {
            if l.decided & (1 << i) == 0 {
                continue;
            }
            decided += 1;
            let s = d.screen.point(film.x as f64, film.y as f64);
            let lane = DVec3::new(l.s[0][i], l.s[1][i], 0.0);
            assert_eq!(
                lane.to_array().map(f64::to_bits),
                s.to_array().map(f64::to_bits)
            );
            let found = l.found & (1 << i) != 0;
            let e = found.then(|| DVec3::new(l.e[0][i], l.e[1][i], l.e[2][i]));
            let bits = |e: Option<DVec3>| e.map(|e| e.to_array().map(f64::to_bits));
            assert_eq!(bits(e), bits(cam.eye_for(s)), "film {film}");
        }
    }
    assert_eq!(
        decided,
        films.len(),
        "every sample of the paper's display is decided in lanes"
    );
}
