//! `parallax display`, `simulate` and `compare` end to end, with the perceived-image MSE
//! recomputed from the EXR files by code of this test alone (it shares nothing with the
//! simulator: its own EXR reading, weights and sums).

mod common;
use common::{parallax, refused, repo};

use serde_json::Value;
use std::path::{Path, PathBuf};

/// RGB pixels of an EXR file, row-major, as f64.
fn read_rgb(path: &Path) -> (usize, usize, Vec<[f64; 3]>) {
    use exr::prelude::*;
    let img = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0.0f64; 3]; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r as f64, g as f64, b as f64];
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let size = img.layer_data.size;
    (
        size.width(),
        size.height(),
        img.layer_data.channel_data.pixels.1,
    )
}

fn v3(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

/// ρ of a direction for the conical diffuser: sign(dz)·dx/√(dy²+dz²).
fn rho(d: [f64; 3]) -> f64 {
    d[2].signum() * d[0] / (d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// Perceived image of viewer `e`, straight from the paper's eqs. 3-5 with a(t) = t and no
/// vertical term, weights normalized per pixel (log-sum-exp).
fn perceived(
    report: &Value,
    projectors: &[Vec<[f64; 3]>],
    e: [f64; 3],
    w: usize,
    h: usize,
) -> Vec<[f64; 3]> {
    let d = &report["display"];
    let size = [
        d["screen_size"][0].as_f64().unwrap(),
        d["screen_size"][1].as_f64().unwrap(),
    ];
    let sigma = d["diffuser"]["sigma_rho"].as_f64().unwrap();
    let ps: Vec<[f64; 3]> = d["projectors"].as_array().unwrap().iter().map(v3).collect();
    let mut out = vec![[0.0; 3]; w * h];
    for y in 0..h {
        for x in 0..w {
            let s = [
                -size[0] / 2.0 + (x as f64 + 0.5) * size[0] / w as f64,
                size[1] / 2.0 - (y as f64 + 0.5) * size[1] / h as f64,
                0.0,
            ];
            let r_e = rho([e[0] - s[0], e[1] - s[1], e[2] - s[2]]);
            let logs: Vec<f64> = ps
                .iter()
                .map(|p| {
                    let t = (rho([p[0] - s[0], p[1] - s[1], p[2] - s[2]]) - r_e) / sigma;
                    -t * t
                })
                .collect();
            let m = logs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let ws: Vec<f64> = logs.iter().map(|l| (l - m).exp()).collect();
            let total: f64 = ws.iter().sum();
            for (i, wi) in ws.iter().enumerate() {
                for c in 0..3 {
                    out[y * w + x][c] += wi / total * projectors[i][y * w + x][c];
                }
            }
        }
    }
    out
}

/// A run of the paper-like display at 40×30, 1 spp, in a folder of its own.
struct PaperRun {
    /// The temporary folder, removed when the run is dropped.
    dir: tempfile::TempDir,
    /// The run's folder in it.
    out: PathBuf,
    report: Value,
    /// Ground-truth and iteration-0 projector files, as report.json lists them.
    gt: Vec<PathBuf>,
    pj: Vec<PathBuf>,
}

fn paper_run() -> PaperRun {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = parallax(&[
        "display",
        repo("scenes/display_paper.json").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--resolution",
        "40x30",
        "--spp",
        "1",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let listed = |key: &Value| -> Vec<PathBuf> {
        key.as_array()
            .unwrap()
            .iter()
            .map(|f| out.join(f.as_str().unwrap()))
            .collect()
    };
    let gt = listed(&report["files"]["gt"]);
    let pj = listed(&report["files"]["projectors"]["0"]);
    PaperRun {
        dir,
        out,
        report,
        gt,
        pj,
    }
}

#[test]
fn display_run_writes_the_display_and_every_file() {
    let PaperRun {
        out,
        report,
        gt,
        pj,
        dir: _dir, // kept until the test ends: dropping it removes the run
    } = paper_run();
    let d = &report["display"];
    assert_eq!(d["resolution"], serde_json::json!([40, 30]));
    assert_eq!(d["screen_size"], serde_json::json!([400.0, 300.0]));
    assert_eq!(d["projectors"].as_array().unwrap().len(), 41);
    assert_eq!(d["viewers"].as_array().unwrap().len(), 101);
    assert_eq!(d["viewer_weights"].as_array().unwrap().len(), 101);
    assert_eq!(d["diffuser"]["sigma_eta"], Value::Null);
    assert_eq!(d["diffuser"]["angle"], "tan");
    assert_eq!(d["diffuser"]["model"], "conical");
    assert_eq!(d["bounds"], serde_json::json!([0.0, 1.0]));
    assert_eq!((gt.len(), pj.len()), (101, 41));
    assert!(
        gt[7].ends_with("gt/view_007.exr") && pj[3].ends_with("projectors/iter_000/proj_003.exr")
    );
    for f in [
        "preview_gt.png",
        "preview_perceived.png",
        "preview_projectors.png",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
}

#[test]
fn display_runs_mse_is_reproducible_from_the_files() {
    let PaperRun {
        report,
        gt,
        pj,
        dir: _dir,
        ..
    } = paper_run();
    let d = &report["display"];
    let projectors: Vec<Vec<[f64; 3]>> = pj.iter().map(|p| read_rgb(p).2).collect();
    let weights: Vec<f64> = d["viewer_weights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_f64().unwrap())
        .collect();
    let mut mse = [0.0f64; 3];
    for (k, e) in d["viewers"].as_array().unwrap().iter().enumerate() {
        let (w, h, truth) = read_rgb(&gt[k]);
        assert_eq!((w, h), (40, 30));
        let seen = perceived(&report, &projectors, v3(e), w, h);
        for c in 0..3 {
            let err: f64 = truth
                .iter()
                .zip(&seen)
                .map(|(a, b)| (a[c] - b[c]).powi(2))
                .sum::<f64>()
                / (w * h) as f64;
            mse[c] += weights[k] * err;
        }
    }
    let reported = v3(&report["iterations"][0]["mse"]);
    assert_eq!(report["iterations"][0]["iteration"], 0);
    for c in 0..3 {
        assert!(mse[c] > 1e-5, "a non-trivial error: {mse:?}");
        assert!(
            (mse[c] - reported[c]).abs() < 1e-6,
            "channel {c}: recomputed {} vs reported {}",
            mse[c],
            reported[c]
        );
    }
}

#[test]
fn simulate_at_a_training_viewer_is_the_perceived_image() {
    let PaperRun {
        dir,
        out,
        report,
        pj,
        ..
    } = paper_run();
    let d = &report["display"];
    let projectors: Vec<Vec<[f64; 3]>> = pj.iter().map(|p| read_rgb(p).2).collect();
    let png = dir.path().join("v.exr");
    let e = v3(&d["viewers"][30]);
    let arg = format!("{},{},{}", e[0], e[1], e[2]);
    let o = parallax(&[
        "simulate",
        out.to_str().unwrap(),
        "--viewer",
        &arg,
        "--iteration",
        "0",
        "-o",
        png.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, _, sim) = read_rgb(&png);
    let mine = perceived(&report, &projectors, e, 40, 30);
    let worst = sim
        .iter()
        .zip(&mine)
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "{worst}");
}

#[test]
fn simulate_anywhere_in_front_and_only_saved_iterations() {
    let PaperRun { dir, out, .. } = paper_run();
    let png = dir.path().join("v.exr");
    // Between training viewers and off the line: still an image.
    for viewer in ["5,0,400", "-123.4,50,300"] {
        let o = parallax(&[
            "simulate",
            out.to_str().unwrap(),
            "--viewer",
            viewer,
            "-o",
            png.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(read_rgb(&png)
            .2
            .iter()
            .all(|p| p.iter().all(|c| c.is_finite())));
    }
    let o = parallax(&[
        "simulate",
        out.to_str().unwrap(),
        "--viewer",
        "0,0,400",
        "--iteration",
        "7",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("iteration 7 was not saved"));
}

#[test]
fn compare_writes_side_by_side_and_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let o = parallax(&[
        "compare",
        repo("scenes/display_paper.json").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--viewer",
        "-50",
        "--resolution",
        "40x30",
        "--spp",
        "1",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        stdout.lines().filter(|l| l.contains("MSE")).count(),
        3,
        "{stdout}"
    );
    let c: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    assert_eq!(c["viewer"], serde_json::json!([-50.0, 0.0, 400.0]));
    for ch in 0..3 {
        let m = c["mse"][ch].as_f64().unwrap();
        assert!(m > 0.0 && m < 0.1, "{m}");
    }
    let (w, h, _) = read_rgb(&out.join("difference.exr"));
    assert_eq!((w, h), (40, 30));
    assert!(out.join("compare.png").is_file());
}

const GOOD: &str = r#"{ "display": {
    "screen": {"size": [400, 300], "resolution": [8, 6]},
    "projectors": {"count": 3, "first": [-100, 0, -400], "last": [100, 0, -400]},
    "observers": {"count": 3, "first": [-50, 0, 400], "last": [50, 0, 400]},
    "diffuser": {"sigma_rho": 0.158, "sigma_eta": null} },
  "shapes": [{"type": "sphere", "radius": 50, "material": {"type": "plastic", "kd": [0.6, 0.3, 0.1]}},
             {"type": "quad", "size": [2000, 2000], "transform": [{"translate": [0, 0, -300]}]}],
  "lights": [{"type": "distant", "direction": [0.4, 0.5, 1], "radiance": 2}] }"#;

fn assert_bad_display(scene: &str, args: &[&str], expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.json");
    std::fs::write(&path, scene).unwrap();
    let out = dir.path().join("out");
    let mut all = vec![
        "display",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let o = parallax(&all);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for e in expect {
        assert!(err.contains(e), "expected {e:?} in: {err}");
    }
    assert!(!out.exists(), "nothing written");
}

#[test]
fn good_scene_runs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.json");
    std::fs::write(&path, GOOD).unwrap();
    let o = parallax(&[
        "display",
        path.to_str().unwrap(),
        "-o",
        dir.path().join("o").to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn bad_display_blocks() {
    assert_bad_display(
        &GOOD.replace("[100, 0, -400]", "[100, 0, 40]"),
        &[],
        &["display.projectors", "not behind the screen"],
    );
    assert_bad_display(
        &GOOD.replace(
            r#""count": 3, "first": [-100"#,
            r#""count": 0, "first": [-100"#,
        ),
        &[],
        &["display.projectors", "no projectors"],
    );
    assert_bad_display(
        &GOOD.replace(
            r#""count": 3, "first": [-50, 0, 400], "last": [50, 0, 400]"#,
            r#""positions": [[0, 0, 400], [10, 0, 400], [0, 0, 400]]"#,
        ),
        &[],
        &["display.observers", "coincide"],
    );
    assert_bad_display(
        &GOOD.replace(
            r#""count": 3, "first": [-100, 0, -400], "last": [100, 0, -400]"#,
            r#""positions": [[-100, 0, -400], [0, 0, -400], [-100, 0, -400]]"#,
        ),
        &[],
        &["display.projectors", "projectors 0 and 2 coincide"],
    );
    assert_bad_display(
        &GOOD.replace("0.158", "0"),
        &[],
        &["display.diffuser.sigma_rho", "must be > 0"],
    );
    assert_bad_display(
        &GOOD.replace("0.158", "-1"),
        &[],
        &["display.diffuser.sigma_rho", "must be > 0"],
    );
    assert_bad_display(
        &GOOD.replace(r#""sigma_eta": null"#, r#""sigma_eta": 0"#),
        &[],
        &["display.diffuser.sigma_eta"],
    );
    assert_bad_display(
        &GOOD.replace("[50, 0, 400]", "[-50, 0, 900]"),
        &[],
        &["display.observers", "parallel to the screen normal"],
    );
    assert_bad_display(
        GOOD,
        &["--resolution", "300000x300000"],
        &["display.screen.resolution", "GiB"],
    );
    assert_bad_display(
        &GOOD.replace(
            r#""sigma_eta": null"#,
            r#""sigma_eta": null, "modle": "linear""#,
        ),
        &[],
        &["display.diffuser.modle", "unknown key"],
    );
    assert_bad_display(
        &GOOD.replace(r#""display": {"#, r#""display": { "bounds": [1, 0],"#),
        &[],
        &["display.bounds", "min < max"],
    );
    assert_bad_display(
        r#"{"camera": {"type": "perspective", "from": [0,0,5], "to": [0,0,0]}}"#,
        &[],
        &["no \"display\" block"],
    );
}

/// Runs the binary with `args`, expecting success; the report.json it wrote into `out`.
fn run_for_report(args: &[&str], out: &Path) -> Value {
    let o = parallax(args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    common::report(out)
}

fn display_run(dir: &Path, extra: &[&str]) -> Value {
    let mut args: Vec<&str> = Vec::new();
    let scene = dir.join("scene.json");
    std::fs::write(&scene, GOOD.replace("[8, 6]", "[24, 18]")).unwrap();
    let out = dir.join("run");
    args.extend([
        "display",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    args.extend_from_slice(extra);
    run_for_report(&args, &out)
}

#[test]
fn display_optimizes_with_snapshots_and_reports_table_one() {
    let dir = tempfile::tempdir().unwrap();
    let r = display_run(
        dir.path(),
        &[
            "--solver",
            "paper",
            "--iterations",
            "3",
            "--snapshots",
            "0,1,3",
            "--save",
            "1",
        ],
    );
    assert_eq!(r["solver"], "paper");
    let its = r["iterations"].as_array().unwrap();
    assert_eq!(
        its.iter()
            .map(|i| i["iteration"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        vec![0, 1, 3]
    );
    let mut last = f64::INFINITY;
    for it in its {
        for key in ["objective", "kkt_residual", "epsilon"] {
            assert!(it[key].is_number(), "{key}: {}", it[key]);
            assert!(it[key].as_f64().unwrap().is_finite(), "{key}");
        }
        for key in ["mse", "psnr", "ssim"] {
            assert_eq!(it[key].as_array().unwrap().len(), 3, "{key}");
        }
        let l = it["objective"].as_f64().unwrap();
        if it["iteration"] != 0 {
            assert!(l <= last + 1e-15, "objective increased: {l} after {last}");
        }
        last = l;
        assert!(it["epsilon"].as_f64().unwrap() >= -1e-9);
    }
    let keys: Vec<&String> = r["files"]["projectors"]
        .as_object()
        .unwrap()
        .keys()
        .collect();
    assert_eq!(keys, vec!["0", "1", "3"]);
    assert!(r["optimum"]["objective"].as_f64().unwrap() > 0.0);
    for stage in ["render_gt", "render_projectors", "optimize", "total"] {
        assert!(r["timings_s"][stage].as_f64().is_some(), "{stage}");
    }
    let md = std::fs::read_to_string(dir.path().join("run/report.md")).unwrap();
    assert!(
        md.contains("| iteration | MSE×10³ R | G | B | SSIM×10² R | G | B |"),
        "{md}"
    );
    assert_eq!(
        md.lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| iteration"))
            .count(),
        3
    );
}

/// `parallax optimize RUN -o OUT ARGS --quiet`, which must succeed; OUT's report.json.
#[test]
fn no_solver_is_worse_than_the_start_at_one_or_two_iterations() {
    // The objective (a sum over pixels of per-pixel objectives) and the MSE per channel over
    // the snapshots never rise, for every solver, from the first iteration on.
    let dir = tempfile::tempdir().unwrap();
    for solver in ["fast", "paper", "pgs", "exact"] {
        for iterations in ["1", "2"] {
            let r = display_run(
                dir.path(),
                &[
                    "--solver",
                    solver,
                    "--iterations",
                    iterations,
                    "--snapshots",
                    "0,1,2",
                ],
            );
            let its = r["iterations"].as_array().unwrap();
            for pair in its.windows(2) {
                let (a, b) = (&pair[0], &pair[1]);
                let (la, lb) = (
                    a["objective"].as_f64().unwrap(),
                    b["objective"].as_f64().unwrap(),
                );
                assert!(
                    lb <= la * (1.0 + 1e-12),
                    "{solver} at {iterations}: objective {la} → {lb}"
                );
                for ch in 0..3 {
                    let (ma, mb) = (
                        a["mse"][ch].as_f64().unwrap(),
                        b["mse"][ch].as_f64().unwrap(),
                    );
                    assert!(
                        mb <= ma * (1.0 + 1e-6),
                        "{solver} at {iterations}: MSE {ma} → {mb}"
                    );
                }
            }
        }
    }
}

fn optimize_into(run: &Path, out: &Path, args: &[&str]) -> Value {
    let mut all = vec![
        "optimize",
        run.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ];
    all.extend_from_slice(args);
    run_for_report(&all, out)
}

#[test]
fn optimize_reruns_on_rendered_films_and_exact_reaches_the_optimum() {
    let dir = tempfile::tempdir().unwrap();
    display_run(dir.path(), &["--iterations", "1"]);
    let out = dir.path().join("again");
    let r = optimize_into(
        &dir.path().join("run"),
        &out,
        &["--solver", "exact", "--iterations", "1"],
    );
    let last = r["iterations"].as_array().unwrap().last().unwrap().clone();
    assert!(last["epsilon"].as_f64().unwrap().abs() < 1e-9, "{last}");
    // Files that stayed in the first run are listed with absolute paths.
    let gt0 = r["files"]["gt"][0].as_str().unwrap();
    assert!(
        Path::new(gt0).is_absolute() && Path::new(gt0).is_file(),
        "{gt0}"
    );
    let p1 = r["files"]["projectors"]["1"][0].as_str().unwrap();
    assert!(out.join(p1).is_file());
}

#[test]
fn optimize_with_a_gap_records_it_and_stays_within_it() {
    let dir = tempfile::tempdir().unwrap();
    display_run(dir.path(), &["--iterations", "1"]);
    let out = dir.path().join("gap");
    let r = optimize_into(
        &dir.path().join("run"),
        &out,
        &["--solver", "fast", "--gap", "0.01", "--snapshots", "0,100"],
    );
    assert_eq!(
        r["stopping"]["gap"].as_f64(),
        Some(0.01),
        "{}",
        r["stopping"]
    );
    assert_eq!(r["stopping"]["kkt_tolerance"].as_f64(), Some(1e-7));
    // ΣL − ΣL* <= gap·ΣL on any set of pixels, so ε <= gap / (1 − gap).
    let last = r["iterations"].as_array().unwrap().last().unwrap().clone();
    let eps = last["epsilon"].as_f64().unwrap();
    assert!((-1e-12..=0.01 / 0.99).contains(&eps), "{last}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("certified gap of 1e-2"), "{md}");
}

#[test]
fn simulate_refuses_bad_inputs_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    display_run(dir.path(), &["--iterations", "1"]);
    let run = dir.path().join("run");
    let out = dir.path().join("seen.exr");
    let simulate = |args: &[&str], expect: &str| {
        let mut all = vec![
            "simulate",
            run.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        all.extend_from_slice(args);
        let err = refused(&all);
        assert!(err.contains(expect), "expected {expect:?} in {err}");
        assert!(!out.exists());
    };
    simulate(&["--viewer", "nan,0,400"], "three finite numbers");
    simulate(&["--viewer", "0,1e999,400"], "three finite numbers");
    // A NaN in a projector image of the iteration asked for.
    let proj = run.join("projectors/iter_001/proj_001.exr");
    let saved = std::fs::read(&proj).unwrap();
    let mut film = parallax::render::film::Film::read_exr(&proj).unwrap();
    film.pixels[30] = glam::Vec3::new(0.5, f32::NAN, 0.5);
    film.save(&proj).unwrap();
    simulate(
        &["--viewer", "0,0,400", "--iteration", "1"],
        "proj_001.exr: non-finite value",
    );
    std::fs::write(&proj, saved).unwrap();
    // report.json values the scene parser would refuse.
    let report = run.join("report.json");
    let original = std::fs::read_to_string(&report).unwrap();
    let sigma = original
        .find("\"sigma_rho\": ")
        .expect("sigma_rho in report.json");
    let end = sigma + original[sigma..].find(',').unwrap();
    for (bad, expect) in [
        ("-0.2", "display.diffuser.sigma_rho: must be > 0"),
        ("0.0", "must be > 0"),
    ] {
        let text = format!(
            "{}\"sigma_rho\": {bad}{}",
            &original[..sigma],
            &original[end..]
        );
        std::fs::write(&report, text).unwrap();
        simulate(&["--viewer", "0,0,400"], expect);
    }
    std::fs::write(&report, &original).unwrap();
}

#[test]
fn optimize_bad_inputs_change_nothing() {
    let dir = tempfile::tempdir().unwrap();
    display_run(dir.path(), &["--iterations", "1"]);
    let run = dir.path().join("run");
    let report = run.join("report.json");
    let original = std::fs::read_to_string(&report).unwrap();
    let check = |args: &[&str], expect: &str| {
        let mut all = vec!["optimize", run.to_str().unwrap()];
        all.extend_from_slice(args);
        let o = parallax(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(expect), "expected {expect:?} in {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(
            std::fs::read_to_string(&report).unwrap(),
            original,
            "report untouched"
        );
    };
    check(&["--iterations", "0"], "--iterations must be >= 1");
    check(&["--gap", "1"], "--gap must be in [0, 1)");
    check(&["--gap=-0.1"], "--gap must be in [0, 1)");
    check(
        &["--solver", "paper", "--gap", "0.01"],
        "--gap: solver \"paper\" has no gap stop",
    );
    check(
        &["--solver", "newton"],
        "valid: paper, active, pgs, exact, fast",
    );
    std::fs::write(
        &report,
        original.replace(
            "\"bounds\": [\n      0.0,\n      1.0\n    ]",
            "\"bounds\": [\n      1.0,\n      0.0\n    ]",
        ),
    )
    .unwrap();
    let o = parallax(&["optimize", run.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("display.bounds"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::write(&report, &original).unwrap();

    let gt3 = run.join("gt/view_001.exr");
    let saved = std::fs::read(&gt3).unwrap();
    let mut small = parallax::render::film::Film::new(glam::UVec2::new(4, 4));
    small.save(&gt3).unwrap();
    check(&[], "view_001.exr: 4×4 image, the display is 24×18");
    small = parallax::render::film::Film::new(glam::UVec2::new(24, 18));
    small.pixels[5] = glam::Vec3::splat(f32::NAN);
    small.save(&gt3).unwrap();
    check(
        &[],
        "view_001.exr: non-finite value [NaN, NaN, NaN] at pixel (5, 0)",
    );
    std::fs::remove_file(&gt3).unwrap();
    check(&[], "view_001.exr");
    std::fs::write(&gt3, saved).unwrap();
}

#[test]
fn display_and_optimizer_output_is_independent_of_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.json");
    std::fs::write(&scene, GOOD.replace("[8, 6]", "[24, 18]")).unwrap();
    let mut reports = Vec::new();
    let mut images = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("t{threads}"));
        let o = parallax(&[
            "display",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--iterations",
            "5",
            "--snapshots",
            "0,2,5",
            "--threads",
            threads,
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                .unwrap();
        reports.push((r["iterations"].clone(), r["optimum"].clone()));
        images.push(std::fs::read(out.join("projectors/iter_005/proj_001.exr")).unwrap());
    }
    assert_eq!(reports[0], reports[1]);
    assert!(images[0] == images[1], "optimized projector images differ");
}

/// Every film of a display run (relative path → hash of its bytes).
fn film_bytes(run: &Path) -> std::collections::BTreeMap<String, String> {
    let mut out = std::collections::BTreeMap::new();
    for sub in ["gt", "projectors/iter_000"] {
        for e in std::fs::read_dir(run.join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "exr") {
                let rel = format!("{sub}/{}", p.file_name().unwrap().to_string_lossy());
                let mut f = parallax::core::fingerprint::Fingerprint::default();
                out.insert(rel, f.bytes(&std::fs::read(&p).unwrap()).hex());
            }
        }
    }
    out
}

#[test]
fn film_cache_reads_back_unchanged_films_and_never_a_stale_or_broken_one() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let first = display_run(dir.path(), &["--iterations", "1"]);
    assert_eq!(first["skips"]["cached_films"], 0);
    let films = film_bytes(&run);
    assert_eq!(films.len(), 6, "3 projectors and 3 viewers");
    // Only optimizer settings change: every film is read back, and nothing is rewritten.
    let second = display_run(dir.path(), &["--iterations", "2", "--solver", "paper"]);
    assert_eq!(second["skips"]["cached_films"], 6);
    assert_eq!(film_bytes(&run), films);
    assert_eq!(
        second["iterations"][0]["mse"],
        first["iterations"][0]["mse"]
    );
    // A truncated film is rendered again, to the same bytes; a leftover partial file is
    // never read.
    let gt0 = run.join("gt/view_000.exr");
    let whole = std::fs::read(&gt0).unwrap();
    std::fs::write(&gt0, &whole[..whole.len() / 2]).unwrap();
    std::fs::write(run.join("gt/.view_001.exr.partial-1"), b"not an image").unwrap();
    let third = display_run(dir.path(), &["--iterations", "1"]);
    assert_eq!(third["skips"]["cached_films"], 5);
    assert_eq!(film_bytes(&run), films);
    // With the skip off everything is rendered, to the same bytes, and so it is without the
    // sample table.
    let fourth = display_run(
        dir.path(),
        &["--iterations", "1", "--no-skip", "film-cache,sample-table"],
    );
    assert_eq!(fourth["skips"]["cached_films"], 0);
    assert_eq!(film_bytes(&run), films);
    // A different sample count is a different film.
    let fifth = display_run(dir.path(), &["--iterations", "1", "--spp", "3"]);
    assert_eq!(fifth["skips"]["cached_films"], 0);
    assert_ne!(film_bytes(&run), films);
}

#[test]
fn an_interrupted_display_run_leaves_only_whole_films_and_resumes_from_them() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.json");
    std::fs::write(&scene, GOOD).unwrap();
    let args = |out: &Path| -> Vec<String> {
        let args = [
            "display",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        let rest = [
            "--resolution",
            "320x240",
            "--spp",
            "16",
            "--iterations",
            "1",
            "--quiet",
        ];
        args.iter().chain(&rest).map(|s| s.to_string()).collect()
    };
    let run = dir.path().join("run");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_parallax"))
        .args(args(&run))
        .spawn()
        .unwrap();
    let first = run.join("projectors/iter_000/proj_000.exr");
    while !first.exists() {
        let status = child.try_wait().unwrap();
        assert!(
            status.is_none(),
            "the run ended ({status:?}) before its first film"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!run.join("report.json").exists(), "killed before the end");
    let left = film_bytes(&run);
    assert!(
        !left.is_empty() && left.len() < 6,
        "{} films left",
        left.len()
    );
    for rel in left.keys() {
        parallax::render::film::Film::read_exr(&run.join(rel)).expect("every film left is whole");
    }
    // The resumed run reads back exactly the films left, and ends as a clean run does.
    let o = parallax(&args(&run).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["skips"]["cached_films"], left.len() as u64);
    let clean = dir.path().join("clean");
    let o = parallax(&args(&clean).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success());
    assert_eq!(film_bytes(&run), film_bytes(&clean));
}

/// A report and the optimized images (every file under projectors/iter_NNN) by name.
type Optimized = (Value, std::collections::BTreeMap<PathBuf, Vec<u8>>);

/// A fresh one-iteration display run optimized with `args`, once with every skip and once
/// with `--no-skip skip`: the two reports and their optimized images.
fn optimized_with_and_without(args: &[&str], skip: &str) -> (Optimized, Optimized) {
    let dir = tempfile::tempdir().unwrap();
    display_run(dir.path(), &["--iterations", "1"]);
    let run = dir.path().join("run");
    let optimize = |name: &str, extra: &[&str]| -> Optimized {
        let out = dir.path().join(name);
        let all: Vec<&str> = args.iter().chain(extra).copied().collect();
        let r = optimize_into(&run, &out, &all);
        let mut films = std::collections::BTreeMap::new();
        for it in std::fs::read_dir(out.join("projectors")).unwrap() {
            for f in std::fs::read_dir(it.unwrap().path()).unwrap() {
                let p = f.unwrap().path();
                films.insert(
                    p.strip_prefix(&out).unwrap().to_owned(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
        (r, films)
    };
    (optimize("on", &[]), optimize("off", &["--no-skip", skip]))
}

#[test]
fn optimize_without_the_repeated_channel_skip_gives_the_same_bytes() {
    let args = ["--iterations", "3", "--save", "1,3"];
    let ((on, on_films), (off, off_films)) = optimized_with_and_without(&args, "repeated-channels");
    let repeats = on["skips"]["repeated_pixel_channels"].as_u64().unwrap();
    assert!(repeats > 0, "the grey scene repeats channels");
    assert_eq!(off["skips"]["repeated_pixel_channels"], 0);
    assert!(on_films.len() >= 4 && on_films == off_films);
    assert_eq!(on["iterations"], off["iterations"]);
    assert_eq!(on["optimum"], off["optimum"]);
}

#[test]
fn paper_without_the_fixed_point_skip_gives_the_same_bytes() {
    let args = [
        "--solver",
        "paper",
        "--iterations",
        "40",
        "--save",
        "2,10,40",
    ];
    let ((on, on_films), (off, off_films)) = optimized_with_and_without(&args, "fixed-points");
    assert!(on_films.len() >= 5 && on_films == off_films);
    assert_eq!(on["iterations"], off["iterations"]);
    assert_eq!(on["optimum"], off["optimum"]);
}

#[test]
fn bench_optimize_epsilon_is_independent_of_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.json");
    let scene_text = GOOD
        .replace("[8, 6]", "[48, 36]")
        .replace(
            "\"count\": 3, \"first\": [-100",
            "\"count\": 9, \"first\": [-100",
        )
        .replace(
            "\"count\": 3, \"first\": [-50",
            "\"count\": 15, \"first\": [-50",
        );
    std::fs::write(&scene, scene_text).unwrap();
    let run = dir.path().join("run");
    let o = parallax(&[
        "display",
        scene.to_str().unwrap(),
        "-o",
        run.to_str().unwrap(),
        "--iterations",
        "1",
        "--snapshots",
        "0,1",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Every measured point's solver, skips, iterations and ε: all but the seconds.
    let epsilons = |threads: &str| -> Vec<String> {
        let o = parallax(&[
            "bench",
            "optimize",
            run.to_str().unwrap(),
            "--iterations",
            "1,100",
            "--threads",
            threads,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let rows: Vec<String> = String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| l.starts_with("| paper") || l.starts_with("| active"))
            .map(|l| {
                let cells: Vec<&str> = l.split('|').map(str::trim).collect();
                format!("{} {} {} {}", cells[1], cells[2], cells[3], cells[5])
            })
            .collect();
        assert!(rows.len() >= 8, "the bench's table: {rows:?}");
        rows
    };
    assert_eq!(epsilons("1"), epsilons("2"));
}

#[test]
fn output_paths_are_checked_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.json");
    std::fs::write(&scene, GOOD).unwrap();
    let file = dir.path().join("a_file");
    std::fs::write(&file, "x").unwrap();
    let (s, f, d) = (
        scene.to_str().unwrap(),
        file.to_str().unwrap(),
        dir.path().to_str().unwrap(),
    );
    let missing = dir.path().join("missing_dir/x.png");
    let m = missing.to_str().unwrap();
    let under_file = file.join("out");
    let u = under_file.to_str().unwrap();
    let before = std::fs::read_dir(dir.path()).unwrap().count();
    let cases: [(&[&str], &str); 8] = [
        (&["render", s, "-o", m], "missing_dir/x.png: folder"),
        (&["render", s, "-o", d], "is a folder; give a file name"),
        (
            &["display", s, "-o", f],
            "a_file: exists and is not a folder",
        ),
        (&["display", s, "-o", u], "cannot create it"),
        (
            &["compare", s, "-o", f, "--viewer", "0"],
            "a_file: exists and is not a folder",
        ),
        (
            &["simulate", d, "--viewer", "0,0,400", "-o", m],
            "missing_dir/x.png: folder",
        ),
        (
            &["optimize", d, "-o", f],
            "a_file: exists and is not a folder",
        ),
        (&["import", s, "-o", d], "is a folder"),
    ];
    for (args, expect) in cases {
        let err = refused(args);
        assert!(
            err.contains(expect),
            "{args:?}: expected {expect:?} in {err}"
        );
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!err.contains(".partial"), "names the user's path: {err}");
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        before,
        "nothing written"
    );
}

#[test]
fn the_memory_check_covers_the_whole_run_and_names_its_limit() {
    // One 4000×3000 film fits; 3 views and 3 projectors × (100 saved snapshots and the start)
    // of it do not. Snapshots only scored are streamed, not held.
    let snapshots: Vec<String> = (0..=100).map(|i| i.to_string()).collect();
    let snapshots = snapshots.join(",");
    let saved: Vec<String> = (1..=100).map(|i| i.to_string()).collect();
    let saved = saved.join(",");
    assert_bad_display(
        GOOD,
        &[
            "--resolution",
            "4000x3000",
            "--iterations",
            "100",
            "--snapshots",
            &snapshots,
            "--save",
            &saved,
        ],
        &[
            "306 images of 4000×3000",
            "GiB (half of this machine's memory)",
        ],
    );
}

#[test]
fn runs_say_where_their_results_are_and_previews_are_captioned() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.json");
    std::fs::write(&scene, GOOD).unwrap();
    let run = dir.path().join("run");
    let o = parallax(&[
        "display",
        scene.to_str().unwrap(),
        "-o",
        run.to_str().unwrap(),
        "--iterations",
        "2",
        "--save",
        "1",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("Table I: ") && err.contains("report.md"),
        "{err}"
    );
    assert!(
        err.contains("preview_gt.png") && err.contains("preview_projectors.png"),
        "{err}"
    );
    let md = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(md.contains("one in every") && !md.contains("th)"), "{md}");
    // 8×6 images, three of them (3 viewers), with a caption row below.
    for name in [
        "preview_gt.png",
        "preview_perceived.png",
        "preview_projectors.png",
    ] {
        let size = image::image_dimensions(run.join(name)).unwrap();
        assert_eq!(
            size,
            (24, 6 + parallax::tools::plot::CAPTION_HEIGHT),
            "{name}"
        );
    }
    // simulate: the last saved iteration unless told.
    let seen = dir.path().join("seen.png");
    let simulate = |extra: &[&str]| {
        let mut args = vec!["simulate", run.to_str().unwrap(), "--viewer", "0,0,400"];
        args.extend_from_slice(extra);
        args.extend(["-o", seen.to_str().unwrap()]);
        let o = parallax(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    assert!(simulate(&[]).contains("iteration 2"), "the last");
    assert!(simulate(&["--iteration", "1"]).contains("iteration 1"));
    // compare: the ray-traced images, or a run's saved iteration, and it says which.
    let cmp = dir.path().join("cmp");
    let compare = |extra: &[&str]| {
        let mut args = vec![
            "compare",
            scene.to_str().unwrap(),
            "-o",
            cmp.to_str().unwrap(),
        ];
        args.extend(["--viewer", "0", "--quiet"]);
        args.extend_from_slice(extra);
        let o = parallax(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(cmp.join("compare.json")).unwrap())
                .unwrap();
        v["projectors"].as_str().unwrap().to_string()
    };
    assert!(compare(&[]).contains("iteration 0"));
    let r = run.to_str().unwrap();
    assert!(compare(&["--run", r]).starts_with("iteration 2 of"));
    assert!(compare(&["--run", r, "--iteration", "1"]).starts_with("iteration 1 of"));
}

#[test]
fn no_skip_lists_only_the_commands_own_skips() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.json");
    std::fs::write(&scene, GOOD).unwrap();
    let o = parallax(&[
        "render",
        scene.to_str().unwrap(),
        "--no-skip",
        "weight-band",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("[possible values: shadow-rays, specular, empty-bvh, packets]"),
        "{err}"
    );
    let help = parallax(&["optimize", "--help"]);
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(
        help.contains("weight-band") && !help.contains("shadow-rays"),
        "{help}"
    );
}

#[test]
fn a_rerun_removes_the_films_its_report_does_not_list() {
    let dir = tempfile::tempdir().unwrap();
    display_run(dir.path(), &["--iterations", "3", "--save", "1,2"]);
    let run = dir.path().join("run");
    let mine = run.join("projectors/notes.txt");
    std::fs::write(&mine, "the user's").unwrap();
    // Fewer viewers and fewer saved iterations this time.
    let scene = dir.path().join("scene.json");
    let fewer = GOOD.replace("[8, 6]", "[24, 18]").replace(
        r#""count": 3, "first": [-50"#,
        r#""count": 2, "first": [-50"#,
    );
    std::fs::write(&scene, fewer).unwrap();
    let o = parallax(&[
        "display",
        scene.to_str().unwrap(),
        "-o",
        run.to_str().unwrap(),
        "--iterations",
        "1",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("report.json")).unwrap()).unwrap();
    let mut listed: Vec<String> = r["files"]["gt"]
        .as_array()
        .unwrap()
        .iter()
        .chain(
            r["files"]["projectors"]
                .as_object()
                .unwrap()
                .values()
                .flat_map(|v| v.as_array().unwrap()),
        )
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    listed.sort();
    let mut on_disk = Vec::new();
    for sub in [
        "gt",
        "projectors/iter_000",
        "projectors/iter_001",
        "projectors/iter_002",
        "projectors/iter_003",
    ] {
        if let Ok(entries) = std::fs::read_dir(run.join(sub)) {
            for e in entries {
                on_disk.push(format!(
                    "{sub}/{}",
                    e.unwrap().file_name().to_string_lossy()
                ));
            }
        }
    }
    on_disk.sort();
    assert_eq!(on_disk, listed, "exactly the films report.json lists");
    assert!(!run.join("projectors/iter_002").exists() && !run.join("gt/view_002.exr").exists());
    assert!(mine.exists(), "other files stay");
}

#[test]
fn optimize_in_place_keeps_the_held_out_views_it_does_not_score() {
    let dir = tempfile::tempdir().unwrap();
    display_run(dir.path(), &["--iterations", "1", "--holdout"]);
    let run = dir.path().join("run");
    let held = run.join("holdout/view_000.exr");
    assert!(held.exists());
    let o = parallax(&[
        "optimize",
        run.to_str().unwrap(),
        "--iterations",
        "2",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(held.exists(), "still there");
    // ... and still usable: optimize --holdout reads them.
    let o = parallax(&["optimize", run.to_str().unwrap(), "--holdout", "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The shipped display scene at a small size, `extra` appended; its report.
fn paper_like(out: &Path, extra: &[&str]) -> Value {
    let scene = repo("scenes/display_paper.json");
    let mut args = vec![
        "display",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--resolution",
        "100x75",
        "--spp",
        "2",
        "--solver",
        "paper",
        "--iterations",
        "1",
        "--holdout",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    run_for_report(&args, out)
}

#[test]
fn the_prefiltered_start_beats_the_ray_start_and_is_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let ray = paper_like(&dir.path().join("ray"), &[]);
    let pre = paper_like(&dir.path().join("pre"), &["--initial", "prefiltered"]);
    assert_eq!(ray["initial"], "ray");
    assert_eq!(pre["initial"], "prefiltered");
    // No projector image was rendered for it; its start is on disk like the ray start.
    assert!(pre["timings_s"].get("render_projectors").is_none());
    let first = pre["files"]["projectors"]["0"][0].as_str().unwrap();
    assert!(dir.path().join("pre").join(first).exists());
    // At every channel, training and held-out viewers: below the ray start, and below the
    // ray start after one iteration of the paper's solver.
    for key in ["iterations", "holdout"] {
        let mse = |r: &Value, k: usize| v3(&r[key][k]["mse"]);
        let (p0, r0, r1) = (mse(&pre, 0), mse(&ray, 0), mse(&ray, 1));
        for ch in 0..3 {
            assert!(
                p0[ch] < r0[ch] && p0[ch] < r1[ch],
                "{key}: {p0:?} against {r0:?}, {r1:?}"
            );
        }
    }
    // Re-optimizing the run keeps saying how its start was made.
    let again = optimize_into(&dir.path().join("pre"), &dir.path().join("again"), &[]);
    assert_eq!(again["initial"], "prefiltered");
    // Sharded runs render the ray start only.
    let scene = repo("scenes/display_paper.json");
    let out = dir.path().join("sharded");
    let err = refused(&[
        "display",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--initial",
        "prefiltered",
        "--stage",
        "render",
    ]);
    assert!(err.contains("--initial prefiltered"), "{err}");
}
