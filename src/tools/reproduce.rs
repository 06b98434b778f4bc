//! `parallax reproduce`: the paper's experiment on its own scene (shipped in scenes/killeroo/).
//! The world comes from killeroo-rgb.pbrt, the display from the paper and the authors' code
//! (41 projectors, 101 viewers, 800×600, σρ = 1/√40, conical, "tan", Halton 8 spp, Whitted,
//! docs/pbrt.md); the pipeline runs with
//! the `paper` solver for 100 iterations, then the fast solver on the same films, and the
//! report sets our Table I beside the paper's (table1.json).

use crate::core::error::{Error, Result};
use serde_json::{json, Value};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// The paper's scene as shipped with the project (scenes/killeroo/ of the source tree), or
/// `scenes/killeroo` under the current folder where the binary was built elsewhere.
pub fn shipped_scene() -> PathBuf {
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/killeroo");
    if built.is_dir() {
        built
    } else {
        PathBuf::from("scenes/killeroo")
    }
}

/// The display of the paper in its scene's world: display x = −world y, display y = world z,
/// display z = world x (the camera's LookAt 400 0 0 → 0 0 0, up z).
pub fn paper_display(resolution: [u32; 2]) -> Value {
    json!({
        "screen": {"size": [400, 300], "resolution": resolution,
                   "center": [0, 0, 0], "right": [0, -1, 0], "up": [0, 0, 1], "normal": [1, 0, 0]},
        "projectors": {"count": 41, "first": [-1000, 0, -400], "last": [1000, 0, -400]},
        "observers": {"count": 101, "first": [-500, 0, 400], "last": [500, 0, 400]},
        "diffuser": {"sigma_rho": 1.0 / 40f64.sqrt(), "sigma_eta": null, "angle": "tan", "model": "conical"},
        "bounds": [0, 1]
    })
}

/// The display scene: the pbrt file's world, its sampler and integrator, the paper's display.
pub fn scene(reference: &Path, resolution: [u32; 2]) -> Result<(Value, Vec<String>)> {
    let (mut v, warnings) = crate::import::pbrt::to_json(&reference.join("killeroo-rgb.pbrt"))?;
    let obj = v.as_object_mut().expect("the reader makes an object");
    obj.remove("camera");
    obj.remove("film");
    obj.insert("display".into(), paper_display(resolution));
    Ok((v, warnings))
}

/// The paper's Table I (table1.json).
pub struct Table {
    /// MSE×10³ per snapshot iteration, [r, g, b].
    pub mse: Vec<(u32, [f64; 3])>,
    /// SSIM×10² per snapshot iteration.
    pub ssim: Vec<(u32, [f64; 3])>,
}

/// Reads table1.json.
pub fn read_table(path: &Path) -> Result<Table> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| Error::io(path, crate::core::error::json_message(&e)))?;
    let rows = |key: &str| -> Result<Vec<(u32, [f64; 3])>> {
        let obj = v[key]
            .as_object()
            .ok_or_else(|| Error::io(path, format!("{key}: expected an object")))?;
        let mut out: Vec<(u32, [f64; 3])> = obj
            .iter()
            .map(|(k, x)| {
                let it: u32 = k
                    .parse()
                    .map_err(|_| Error::io(path, format!("{key}.{k}: not an iteration")))?;
                let a: Vec<f64> = x
                    .as_array()
                    .map(|a| a.iter().filter_map(Value::as_f64).collect())
                    .unwrap_or_default();
                let [r, g, b] = a[..] else {
                    return Err(Error::io(path, format!("{key}.{k}: expected [r, g, b]")));
                };
                Ok((it, [r, g, b]))
            })
            .collect::<Result<_>>()?;
        out.sort_by_key(|r| r.0);
        Ok(out)
    };
    Ok(Table {
        mse: rows("mse_x1e3")?,
        ssim: rows("ssim_x1e2")?,
    })
}

/// Our rows (from a report) beside the paper's, with the ratio MSE(last)/MSE(0) per channel.
pub fn comparison(r: &crate::display::report::Report, paper: &Table, label: &str) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## {label}: solver `{}`, {}×{}\n",
        r.solver, r.display.resolution[0], r.display.resolution[1]
    );
    let _ = writeln!(md, "| iteration | ours MSE×10³ R G B | paper MSE×10³ R G B | ours SSIM×10² R G B | paper SSIM×10² R G B |");
    let _ = writeln!(md, "|---|---|---|---|---|");
    let fmt = |v: [f64; 3]| format!("{:.2} {:.2} {:.2}", v[0], v[1], v[2]);
    for it in &r.iterations {
        let pm = paper
            .mse
            .iter()
            .find(|p| p.0 == it.iteration)
            .map_or("–".into(), |p| fmt(p.1));
        let ps = paper
            .ssim
            .iter()
            .find(|p| p.0 == it.iteration)
            .map_or("–".into(), |p| fmt(p.1));
        let _ = writeln!(
            md,
            "| {} | {} | {pm} | {} | {ps} |",
            it.iteration,
            fmt(it.mse.map(|x| x * 1e3)),
            fmt(it.ssim.map(|x| x * 1e2))
        );
    }
    let last = r.iterations.last().expect("iterations");
    let ours = drop_ratio(r);
    let theirs = match (
        paper.mse.first(),
        paper.mse.iter().find(|p| p.0 == last.iteration),
    ) {
        (Some(a), Some(b)) => format!(
            "{:.3} {:.3} {:.3}",
            b.1[0] / a.1[0],
            b.1[1] / a.1[1],
            b.1[2] / a.1[2]
        ),
        _ => "–".into(),
    };
    let _ = writeln!(
        md,
        "\nMSE({})/MSE(0): ours {:.3} {:.3} {:.3}, paper {theirs}. Start: `{}`; {}.",
        last.iteration,
        ours[0],
        ours[1],
        ours[2],
        r.initial,
        epsilon_reached(r, 1e-3)
    );
    md
}

/// When the report's ε (excess over the optimum on its sample) first falls to `eps`, among
/// its snapshots.
fn epsilon_reached(r: &crate::display::report::Report, eps: f64) -> String {
    let first = (r.iterations.iter()).find(|i| i.epsilon.is_some_and(|e| e <= eps));
    match first {
        Some(i) => format!("ε ≤ {eps:e} from snapshot iteration {}", i.iteration),
        None => {
            let last = r.iterations.last().and_then(|i| i.epsilon);
            let at = last.map_or("–".into(), |e| format!("{e:.2e}"));
            format!("ε > {eps:e} at every snapshot ({at} at the last)")
        }
    }
}

/// MSE(last)/MSE(0) per channel of a report.
pub fn drop_ratio(r: &crate::display::report::Report) -> [f64; 3] {
    let (first, last) = (&r.iterations[0], r.iterations.last().expect("iterations"));
    std::array::from_fn(|c| last.mse[c] / first.mse[c])
}

/// The `reproduction` entry of a report: the paper's table and both drops.
pub fn reproduction_json(r: &crate::display::report::Report, paper: &Table) -> Value {
    let rows = |t: &[(u32, [f64; 3])]| {
        t.iter()
            .map(|(i, v)| (i.to_string(), json!(v)))
            .collect::<serde_json::Map<_, _>>()
    };
    let last = r.iterations.last().map_or(0, |i| i.iteration);
    let theirs = match (paper.mse.first(), paper.mse.iter().find(|p| p.0 == last)) {
        (Some(a), Some(b)) => json!([b.1[0] / a.1[0], b.1[1] / a.1[1], b.1[2] / a.1[2]]),
        _ => Value::Null,
    };
    json!({"paper_mse_x1e3": rows(&paper.mse), "paper_ssim_x1e2": rows(&paper.ssim),
           "mse_drop": drop_ratio(r), "paper_mse_drop": theirs})
}
