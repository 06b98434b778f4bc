//! `parallax sweep`: display design sweeps. Every combination of the varied parameters is one
//! display run (`DIR/config_KKK/`, a complete run folder), scored at the start, after the
//! solver, at the exact optimum on a pixel sample, and at the held-out viewers.
//!
//! Only what a configuration changes is rendered. A film depends on the world, the screen,
//! the resolution and the samples, which a sweep does not vary, and on its camera: a ground
//! truth (or held-out view) on its viewer's position; a projector image on the projector's
//! position, the viewer line (its ends) and the diffuser model, which its display camera
//! reads (not σρ). A film a configuration needs that an earlier one rendered is written into
//! its folder with the key of its own run, where the film cache reads it back; a sweep run
//! again renders nothing.

use crate::core::error::{Error, Result};
use crate::display::pipeline::{self, FilmId, RunOptions};
use crate::display::report::Report;
use crate::display::{cache, Display};
use crate::render::film::Film;
use crate::scene::{self, LoadOptions};
use crate::tools::plot::{self, Axes, Series, PALETTE};
use indicatif::ProgressBar;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What a sweep can vary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parameter {
    /// The number of projectors over the same span (`display.projectors.count`).
    Projectors,
    /// The diffuser's horizontal width σρ.
    SigmaRho,
    /// The viewer line's distance in front of the screen (z of `display.observers`).
    ViewerDistance,
    /// The projector row's distance behind the screen (−z of `display.projectors`).
    ProjectorDistance,
}

crate::names!(Parameter {
    Projectors => "projectors",
    SigmaRho => "sigma_rho",
    ViewerDistance => "viewer_distance",
    ProjectorDistance => "projector_distance",
});

/// One `--vary NAME=V1,V2,...`.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    /// The parameter.
    pub parameter: Parameter,
    /// Its values, in order.
    pub values: Vec<f64>,
}

impl Vary {
    /// Parses `NAME=V1,V2,...`.
    pub fn parse(s: &str) -> std::result::Result<Vary, String> {
        let (name, values) = s.split_once('=').ok_or("expected NAME=V1,V2,...")?;
        let parameter = Parameter::parse(name.trim())?;
        let values = values
            .split(',')
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .map_err(|_| format!("bad value \"{v}\""))
            })
            .collect::<std::result::Result<Vec<f64>, String>>()?;
        for &v in &values {
            let ok = match parameter {
                Parameter::Projectors => v >= 1.0 && v.fract() == 0.0 && v <= 100_000.0,
                _ => v > 0.0 && v.is_finite(),
            };
            if !ok {
                return Err(format!(
                    "{name}: {v} is not {}",
                    match parameter {
                        Parameter::Projectors => "a whole number of projectors >= 1",
                        _ => "a number > 0",
                    }
                ));
            }
        }
        Ok(Vary { parameter, values })
    }
}

/// One configuration's results.
#[derive(Clone, Debug)]
pub struct Row {
    /// The value of each varied parameter, in `--vary` order.
    pub values: Vec<f64>,
    /// Its run folder, relative to the sweep's.
    pub folder: String,
    /// Mean over channels of the viewer-weighted MSE: at the start, after the solver, at
    /// the exact optimum (on the report's pixel sample), at the held-out viewers after the
    /// solver.
    pub mse: [f64; 4],
    /// Wall time of the configuration's run, seconds.
    pub seconds: f64,
    /// Films rendered and films reused, [ground truth, projectors, held-out].
    pub rendered: [usize; 3],
    /// Films another configuration (or an earlier sweep) had rendered.
    pub reused: [usize; 3],
}

/// What the sweep runs each configuration with.
pub struct SweepJob<'a> {
    /// The display scene (JSON).
    pub scene: &'a Path,
    /// The sweep's folder.
    pub out: &'a Path,
    /// The varied parameters.
    pub vary: &'a [Vary],
    /// Resolution and samples (the sweep's defaults or the user's).
    pub load: LoadOptions,
    /// The optimizer stage (held-out viewers on).
    pub run: &'a RunOptions,
}

/// Every configuration: the product of the varied values, the first parameter slowest.
pub fn configurations(vary: &[Vary]) -> Vec<Vec<f64>> {
    vary.iter().fold(vec![vec![]], |acc, v| {
        acc.iter()
            .flat_map(|c| {
                v.values.iter().map(move |&x| {
                    let mut c = c.clone();
                    c.push(x);
                    c
                })
            })
            .collect()
    })
}

/// The scene JSON of one configuration.
pub fn configure(base: &Value, vary: &[Vary], values: &[f64]) -> Result<Value> {
    let mut v = base.clone();
    let display = v
        .get_mut("display")
        .filter(|d| d.is_object())
        .ok_or_else(|| Error::msg("no \"display\" block: a sweep needs a display scene"))?;
    for (p, &x) in vary.iter().map(|v| v.parameter).zip(values) {
        let (key, what) = match p {
            Parameter::Projectors | Parameter::ProjectorDistance => ("projectors", p),
            Parameter::SigmaRho => ("diffuser", p),
            Parameter::ViewerDistance => ("observers", p),
        };
        let block = display
            .get_mut(key)
            .filter(|b| b.is_object())
            .ok_or_else(|| {
                Error::at(
                    format!("display.{key}"),
                    format!(
                        "--vary {}: needs an object here ({})",
                        what.name(),
                        row_form(key)
                    ),
                )
            })?;
        match p {
            Parameter::Projectors => block["count"] = json!(x as u64),
            Parameter::SigmaRho => block["sigma_rho"] = json!(x),
            Parameter::ViewerDistance => set_z(block, key, x)?,
            Parameter::ProjectorDistance => set_z(block, key, -x)?,
        }
    }
    Ok(v)
}

fn row_form(key: &str) -> &'static str {
    match key {
        "diffuser" => "{\"sigma_rho\": ...}",
        _ => "a row {\"count\", \"first\", \"last\"}",
    }
}

/// Sets z of a row's `first` and `last`.
fn set_z(block: &mut Value, key: &str, z: f64) -> Result<()> {
    for end in ["first", "last"] {
        if end == "last" && block.get("last").is_none() {
            continue;
        }
        let point = block
            .get_mut(end)
            .and_then(Value::as_array_mut)
            .filter(|a| a.len() == 3)
            .ok_or_else(|| {
                Error::at(
                    format!("display.{key}.{end}"),
                    "a distance sweep needs a point [x, y, z] here",
                )
            })?;
        point[2] = json!(z);
    }
    Ok(())
}

/// What a film depends on besides what a sweep keeps fixed.
fn depends_on(d: &Display, id: FilmId, held_out: &[glam::DVec3]) -> String {
    let line = (d.viewers[0], d.viewers[d.viewers.len() - 1]);
    match id {
        FilmId::GroundTruth(k) => format!("view {:?}", d.viewers[k]),
        FilmId::Holdout(k) => format!("view {:?}", held_out[k]),
        FilmId::Projector(i) => format!(
            "projector {:?} line {:?} model {:?}",
            d.projectors[i], line, d.diffuser.model
        ),
    }
}

fn kind(id: FilmId) -> usize {
    match id {
        FilmId::GroundTruth(_) => 0,
        FilmId::Projector(_) => 1,
        FilmId::Holdout(_) => 2,
    }
}

impl SweepJob<'_> {
    /// Runs every configuration in order, then writes sweep.json, sweep.md and the plots.
    pub fn run(&self, bar: &ProgressBar) -> Result<Vec<Row>> {
        let text = std::fs::read_to_string(self.scene).map_err(|e| Error::io(self.scene, e))?;
        let base = scene::parse_json(&text).map_err(|e| e.in_file(self.scene))?;
        let base_dir = self.scene.parent().unwrap_or(Path::new("."));
        let configs = configurations(self.vary);
        // Each rendered film: what it depends on → (file, key).
        let mut rendered: HashMap<String, (PathBuf, String)> = HashMap::new();
        let mut rows = Vec::with_capacity(configs.len());
        for (n, values) in configs.iter().enumerate() {
            let value = configure(&base, self.vary, values).map_err(|e| e.in_file(self.scene))?;
            let scene = scene::from_value(&value, base_dir, self.load)
                .map_err(|e| e.in_file(self.scene))?;
            let d = scene
                .display
                .as_ref()
                .expect("configure checked the display block");
            let folder = format!("config_{n:03}");
            let dir = self.out.join(&folder);
            std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
            bar.set_message(format!("{folder} of {}", configs.len()));
            bar.inc_length(pipeline::progress_len(
                d,
                self.run.holdout,
                self.run.initial,
            ));
            let (ids, deps) = self.films(d);
            let reused = reuse(&scene, &ids, &deps, &dir, &rendered)?;
            let report = pipeline::run(&scene, d, self.scene, &dir, self.run, bar)?;
            for (id, dep) in ids.iter().zip(deps) {
                let key = cache::film_key(&scene, &id.path()).unwrap_or_default();
                rendered.entry(dep).or_insert((dir.join(id.path()), key));
            }
            let mut made = [0usize; 3];
            for &id in &ids {
                made[kind(id)] += 1;
            }
            rows.push(row(values, folder, &report, made, reused));
        }
        self.write(&rows)?;
        Ok(rows)
    }

    fn films(&self, d: &Display) -> (Vec<FilmId>, Vec<String>) {
        let ids = pipeline::film_ids(d, self.run.holdout);
        let (held_out, _) = d.holdout_viewers();
        let deps = ids.iter().map(|&id| depends_on(d, id, &held_out)).collect();
        (ids, deps)
    }

    fn write(&self, rows: &[Row]) -> Result<()> {
        let names: Vec<&str> = self.vary.iter().map(|v| v.parameter.name()).collect();
        let json = json!({
            "scene": self.scene.display().to_string(),
            "resolution": self.load.display_resolution.map(|r| r.to_array()),
            "spp": self.load.spp,
            "solver": self.run.stage.solver,
            "iterations": self.run.stage.iterations,
            "vary": self.vary.iter().map(|v| json!({"name": v.parameter.name(), "values": v.values})).collect::<Vec<_>>(),
            "configurations": rows.iter().map(|r| json!({
                "values": names.iter().zip(&r.values).map(|(n, v)| (n.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
                "folder": r.folder,
                "mse": {"start": r.mse[0], "solver": r.mse[1], "optimum": r.mse[2], "holdout": r.mse[3]},
                "seconds": r.seconds,
                "films_rendered": {"ground_truth": r.rendered[0], "projectors": r.rendered[1], "holdout": r.rendered[2]},
                "films_reused": {"ground_truth": r.reused[0], "projectors": r.reused[1], "holdout": r.reused[2]},
            })).collect::<Vec<_>>(),
        });
        let path = self.out.join("sweep.json");
        let text = serde_json::to_string_pretty(&json).map_err(|e| Error::io(&path, e))?;
        crate::core::files::write_text(&path, &(text + "\n"))?;
        crate::core::files::write_text(&self.out.join("sweep.md"), &self.markdown(rows))?;
        for (p, v) in self.vary.iter().enumerate() {
            self.plot(rows, p, v)?;
        }
        Ok(())
    }

    fn markdown(&self, rows: &[Row]) -> String {
        use std::fmt::Write;
        let names: Vec<&str> = self.vary.iter().map(|v| v.parameter.name()).collect();
        let mut md = format!(
            "# Display sweep\n\n`{}`, solver `{}` ({} iterations). MSE: viewer-weighted, \
             mean over channels; optimum: the exact optimum on the report's pixel sample; \
             held-out: viewers halfway between training viewers, after the solver.\n\n",
            self.scene.display(),
            self.run.stage.solver,
            self.run.stage.iterations
        );
        let _ = writeln!(
            md,
            "| {} | MSE start | MSE {} | MSE optimum | MSE held-out | s | films rendered (gt, projectors, held-out) | folder |",
            names.join(" | "),
            self.run.stage.solver
        );
        let _ = writeln!(md, "|{}", "---|".repeat(names.len() + 7));
        for r in rows {
            let values: Vec<String> = r.values.iter().map(|v| format!("{v}")).collect();
            let _ = writeln!(
                md,
                "| {} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.1} | {}, {}, {} | {} |",
                values.join(" | "),
                r.mse[0],
                r.mse[1],
                r.mse[2],
                r.mse[3],
                r.seconds,
                r.rendered[0],
                r.rendered[1],
                r.rendered[2],
                r.folder
            );
        }
        md
    }

    /// MSE against parameter `p`, the other parameters at their first values.
    fn plot(&self, rows: &[Row], p: usize, v: &Vary) -> Result<()> {
        let firsts: Vec<f64> = self.vary.iter().map(|v| v.values[0]).collect();
        let along: Vec<&Row> = rows
            .iter()
            .filter(|r| (0..firsts.len()).all(|q| q == p || r.values[q] == firsts[q]))
            .collect();
        let labels = [
            "start",
            self.run.stage.solver.as_str(),
            "optimum",
            "held-out",
        ];
        let series: Vec<Series> = labels
            .iter()
            .enumerate()
            .map(|(m, name)| Series {
                name: name.to_string(),
                points: along.iter().map(|r| (r.values[p], r.mse[m])).collect(),
                color: PALETTE[m].0,
            })
            .collect();
        let others: Vec<String> = self
            .vary
            .iter()
            .enumerate()
            .filter(|&(q, _)| q != p)
            .map(|(q, o)| format!("{} = {}", o.parameter.name(), firsts[q]))
            .collect();
        let title = match others.is_empty() {
            true => format!("MSE against {}", v.parameter.name()),
            false => format!("MSE against {} ({})", v.parameter.name(), others.join(", ")),
        };
        let axes = Axes {
            title: &title,
            x: v.parameter.name(),
            y: "MSE (viewer-weighted, mean of R, G, B)",
        };
        let path = self.out.join(format!("mse_{}.png", v.parameter.name()));
        plot::log_log(&axes, &series, &path)
    }
}

/// Writes into `dir` the films of `ids` an earlier configuration rendered (unless a film
/// with this run's key is there already), keyed for this run; counts, per kind, the films
/// this run will read back instead of rendering.
fn reuse(
    scene: &scene::Scene,
    ids: &[FilmId],
    deps: &[String],
    dir: &Path,
    rendered: &HashMap<String, (PathBuf, String)>,
) -> Result<[usize; 3]> {
    let mut reused = [0usize; 3];
    for (&id, dep) in ids.iter().zip(deps) {
        let Some(key) = cache::film_key(scene, &id.path()) else {
            continue;
        };
        let target = dir.join(id.path());
        let present = Film::read_keyed_rows(&target, &key, 0..0).is_some();
        let copied = !present
            && match rendered.get(dep) {
                Some((file, old_key)) => match Film::read_keyed(file, old_key) {
                    Some(film) => {
                        let parent = target.parent().unwrap_or(dir);
                        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
                        film.save_keyed(&target, &key)?;
                        true
                    }
                    None => false,
                },
                None => false,
            };
        if present || copied {
            reused[kind(id)] += 1;
        }
    }
    Ok(reused)
}

fn row(
    values: &[f64],
    folder: String,
    report: &Report,
    total: [usize; 3],
    reused: [usize; 3],
) -> Row {
    let mean = |m: &[f64; 3]| (m[0] + m[1] + m[2]) / 3.0;
    let first = report.iterations.first().map_or(f64::NAN, |i| mean(&i.mse));
    let last = report.iterations.last().map_or(f64::NAN, |i| mean(&i.mse));
    let optimum = mean(&report.optimum.mse);
    let holdout = report.holdout.last().map_or(f64::NAN, |h| mean(&h.mse));
    Row {
        values: values.to_vec(),
        folder,
        mse: [first, last, optimum, holdout],
        seconds: report.timings_s.get("total").copied().unwrap_or_default(),
        rendered: [0, 1, 2].map(|k| total[k] - reused[k]),
        reused,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configurations_are_the_product_first_parameter_slowest() {
        let vary = [
            Vary::parse("projectors=21,41").unwrap(),
            Vary::parse("sigma_rho=0.1,0.2,0.3").unwrap(),
        ];
        let c = configurations(&vary);
        assert_eq!(c.len(), 6);
        assert_eq!(c[0], vec![21.0, 0.1]);
        assert_eq!(c[2], vec![21.0, 0.3]);
        assert_eq!(c[3], vec![41.0, 0.1]);
    }

    #[test]
    fn bad_vary_options_are_refused() {
        assert!(Vary::parse("projectors=0")
            .unwrap_err()
            .contains("whole number"));
        assert!(Vary::parse("projectors=2.5").is_err());
        assert!(Vary::parse("sigma_rho=-1").unwrap_err().contains("> 0"));
        assert!(Vary::parse("colour=1").unwrap_err().contains("projectors"));
        assert!(Vary::parse("sigma_rho").is_err());
        assert!(Vary::parse("sigma_rho=0.1,x")
            .unwrap_err()
            .contains("\"x\""));
    }

    #[test]
    fn a_configuration_changes_only_what_it_varies() {
        let base = json!({"display": {
            "projectors": {"count": 41, "first": [-1000, 0, -400], "last": [1000, 0, -400]},
            "observers": {"count": 101, "first": [-500, 0, 400], "last": [500, 0, 400]},
            "diffuser": {"sigma_rho": 0.15}}, "shapes": []});
        let vary = [
            Vary::parse("projectors=21").unwrap(),
            Vary::parse("viewer_distance=300").unwrap(),
            Vary::parse("projector_distance=500").unwrap(),
            Vary::parse("sigma_rho=0.2").unwrap(),
        ];
        let v = configure(&base, &vary, &[21.0, 300.0, 500.0, 0.2]).unwrap();
        let d = &v["display"];
        assert_eq!(d["projectors"]["count"], json!(21));
        assert_eq!(d["projectors"]["first"], json!([-1000, 0, -500.0]));
        assert_eq!(d["projectors"]["last"], json!([1000, 0, -500.0]));
        assert_eq!(d["observers"]["first"], json!([-500, 0, 300.0]));
        assert_eq!(d["observers"]["count"], json!(101));
        assert_eq!(d["diffuser"]["sigma_rho"], json!(0.2));
        assert_eq!(v["shapes"], json!([]));
        let listed = json!({"display": {"projectors": [[0, 0, -400]], "diffuser": {}}});
        let err = configure(&listed, &vary[..1], &[21.0])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("display.projectors") && err.contains("row"),
            "{err}"
        );
    }
}
