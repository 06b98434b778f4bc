//! `parallax sweep`: the configurations it runs, the films it renders only once, a
//! configuration's MSE against `display` at the same settings, a sweep run again rendering
//! nothing, and its refusals.

mod common;

use common::{parallax, refused, repo, succeeds};
use serde_json::Value;
use std::path::Path;

const SIZE: [&str; 6] = ["--resolution", "40x30", "--spp", "1", "--iterations", "5"];

fn sweep(out: &Path, vary: &[&str]) -> Value {
    let scene = repo("scenes/display_paper.json");
    let mut args = vec![
        "sweep",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ];
    for v in vary {
        args.extend(["--vary", v]);
    }
    args.extend(SIZE);
    succeeds(&args);
    let text = std::fs::read_to_string(out.join("sweep.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn films(c: &Value, what: &str) -> [u64; 3] {
    ["ground_truth", "projectors", "holdout"].map(|k| c[what][k].as_u64().unwrap())
}

#[test]
fn a_sweep_renders_each_film_once_and_scores_as_display_does() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sweep");
    // 0.15811388 is the scene's own σρ: (41, 0.15811388) is the scene as it is.
    let s = sweep(&out, &["projectors=21,41", "sigma_rho=0.15811388,0.3"]);
    let configs = s["configurations"].as_array().unwrap();
    assert_eq!(configs.len(), 4);
    let values: Vec<(f64, f64)> = configs
        .iter()
        .map(|c| {
            let v = &c["values"];
            (
                v["projectors"].as_f64().unwrap(),
                v["sigma_rho"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        values,
        [
            (21.0, 0.15811388),
            (21.0, 0.3),
            (41.0, 0.15811388),
            (41.0, 0.3)
        ]
    );
    // The 101 ground truths and 100 held-out views once; projector images once per new
    // position (41 over the span of 21 adds 20), never again for another σρ.
    let rendered: Vec<[u64; 3]> = configs.iter().map(|c| films(c, "films_rendered")).collect();
    assert_eq!(rendered, [[101, 21, 100], [0, 0, 0], [0, 20, 0], [0, 0, 0]]);
    let reused: Vec<[u64; 3]> = configs.iter().map(|c| films(c, "films_reused")).collect();
    assert_eq!(
        reused,
        [[0, 0, 0], [101, 21, 100], [101, 21, 100], [101, 41, 100]]
    );
    for c in configs {
        let mse = &c["mse"];
        let [start, solver, optimum] =
            ["start", "solver", "optimum"].map(|k| mse[k].as_f64().unwrap());
        assert!(optimum <= solver * (1.0 + 1e-9) && solver < start, "{mse}");
        assert!(mse["holdout"].as_f64().unwrap() > 0.0);
        let folder = out.join(c["folder"].as_str().unwrap());
        assert!(folder.join("report.json").exists());
    }
    for plot in ["mse_projectors.png", "mse_sigma_rho.png", "sweep.md"] {
        assert!(out.join(plot).exists(), "{plot}");
    }

    // The scene as it is, through `display` with the same settings: the same numbers.
    let run = tmp.path().join("display");
    let scene = repo("scenes/display_paper.json");
    let mut args = vec![
        "display",
        scene.to_str().unwrap(),
        "-o",
        run.to_str().unwrap(),
    ];
    args.extend(SIZE);
    args.extend(["--holdout", "-q"]);
    succeeds(&args);
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("report.json")).unwrap()).unwrap();
    let mean = |m: &Value| (0..3).map(|c| m[c].as_f64().unwrap()).sum::<f64>() / 3.0;
    let its = report["iterations"].as_array().unwrap();
    let expected = [
        mean(&its[0]["mse"]),
        mean(&its[its.len() - 1]["mse"]),
        mean(&report["optimum"]["mse"]),
        mean(&report["holdout"].as_array().unwrap().last().unwrap()["mse"]),
    ];
    let mse = &configs[2]["mse"];
    let got = ["start", "solver", "optimum", "holdout"].map(|k| mse[k].as_f64().unwrap());
    // Equal but for serde_json's default float parsing here (1 ulp at 17 digits).
    for (g, e) in got.iter().zip(expected) {
        assert!(
            (g - e).abs() <= 1e-12 * e,
            "{got:?} against display's {expected:?}"
        );
    }

    // Again into the same folder: every film read back, none rendered.
    let again = sweep(&out, &["projectors=21,41", "sigma_rho=0.15811388,0.3"]);
    for c in again["configurations"].as_array().unwrap() {
        assert_eq!(films(c, "films_rendered"), [0, 0, 0]);
    }
}

#[test]
fn a_sweep_refuses_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sweep");
    let scene = repo("scenes/display_paper.json");
    let (s, o) = (scene.to_str().unwrap(), out.to_str().unwrap());
    let err = refused(&["sweep", s, "-o", o, "--vary", "colour=1"]);
    assert!(
        err.contains("projectors, sigma_rho, viewer_distance, projector_distance"),
        "{err}"
    );
    let err = refused(&["sweep", s, "-o", o, "--vary", "projectors=0"]);
    assert!(err.contains("whole number"), "{err}");
    let err = refused(&[
        "sweep",
        s,
        "-o",
        o,
        "--vary",
        "sigma_rho=1",
        "--vary",
        "sigma_rho=2",
    ]);
    assert!(err.contains("given twice"), "{err}");
    let plain = repo("scenes/showcase.json");
    let err = refused(&[
        "sweep",
        plain.to_str().unwrap(),
        "-o",
        o,
        "--vary",
        "sigma_rho=1",
    ]);
    assert!(
        err.contains("showcase.json") && err.contains("display"),
        "{err}"
    );
    let o = parallax(&["sweep", s, "-o", o]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.join("sweep.json").exists());
}
