//! `report.json`: what a display run made and measured. Other tools read it; the names are
//! documented in docs/display.md and kept stable.

use super::{AngleMap, Diffuser, DiffuserModel, Display, Screen};
use crate::core::error::{Error, Result};
use glam::{DVec2, DVec3, UVec2, Vec3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The diffuser, as written.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DiffuserJson {
    /// σρ.
    #[serde(deserialize_with = "exact")]
    pub sigma_rho: f64,
    /// ση, null for infinite.
    #[serde(deserialize_with = "exact")]
    pub sigma_eta: Option<f64>,
    /// "atan" or "tan".
    pub angle: String,
    /// "conical" or "linear".
    pub model: String,
}

/// The display, in display space.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DisplayJson {
    /// Image resolution [w, h].
    pub resolution: [u32; 2],
    /// Screen size [W, H].
    #[serde(deserialize_with = "exact")]
    pub screen_size: [f64; 2],
    /// Projector positions.
    #[serde(deserialize_with = "exact")]
    pub projectors: Vec<[f64; 3]>,
    /// Viewer positions.
    #[serde(deserialize_with = "exact")]
    pub viewers: Vec<[f64; 3]>,
    /// Viewer weights μ_k (sum 1).
    #[serde(deserialize_with = "exact")]
    pub viewer_weights: Vec<f64>,
    /// The diffuser.
    pub diffuser: DiffuserJson,
    /// [c_min, c_max].
    #[serde(deserialize_with = "exact")]
    pub bounds: [f64; 2],
}

/// A field of numbers read with correct rounding. serde_json's default parser can be 1 ulp
/// off for 16-17 significant digits (1/101 comes back as 0.0099009900990099), and the display
/// read back from a report must be the one its films were made for, bit for bit (`optimize`
/// reproduces its run). The field is read as serde_json reads it, for its shape and errors,
/// then every number is replaced by std's correctly rounded parse of its text, in order.
fn exact<'de, D, T>(d: D) -> std::result::Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Serialize + serde::de::DeserializeOwned,
{
    use serde::de::Error as _;
    let raw: Box<serde_json::value::RawValue> = Deserialize::deserialize(d)?;
    let shaped: T = serde_json::from_str(raw.get()).map_err(D::Error::custom)?;
    let mut value = serde_json::to_value(&shaped).map_err(D::Error::custom)?;
    let texts = raw
        .get()
        .split(|c: char| "[],".contains(c) || c.is_whitespace());
    let mut numbers = texts.filter(|t| !t.is_empty() && *t != "null");
    replace_numbers(&mut value, &mut numbers).map_err(D::Error::custom)?;
    serde_json::from_value(value).map_err(D::Error::custom)
}

/// Replaces the numbers of `v`, in order, by the correctly rounded parses of `texts`.
fn replace_numbers<'a>(
    v: &mut serde_json::Value,
    texts: &mut impl Iterator<Item = &'a str>,
) -> std::result::Result<(), String> {
    use serde_json::Value;
    match v {
        Value::Number(n) => {
            let text = texts.next().ok_or("fewer numbers than values")?;
            let x: f64 = text.parse().map_err(|e| format!("{text}: {e}"))?;
            *n = serde_json::Number::from_f64(x).ok_or("a number that is not finite")?;
            Ok(())
        }
        Value::Array(items) => items.iter_mut().try_for_each(|i| replace_numbers(i, texts)),
        _ => Ok(()),
    }
}

/// Files written, relative to the report's folder (or absolute).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Files {
    /// Ground-truth views, in viewer order.
    pub gt: Vec<String>,
    /// Projector images per saved iteration ("0", "1", ...), in projector order.
    pub projectors: BTreeMap<String, Vec<String>>,
    /// Ground truth at the held-out viewers (halfway between training viewers), if rendered.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub holdout: Vec<String>,
}

/// Metrics at the held-out viewers for one iteration.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct HoldoutMetrics {
    /// The iteration these metrics are of (0 = the ray-traced projector images).
    pub iteration: u32,
    /// MSE per channel, averaged over the held-out viewers.
    pub mse: [f64; 3],
    /// PSNR per channel.
    #[serde(deserialize_with = "metric")]
    pub psnr: [f64; 3],
    /// SSIM per channel.
    #[serde(deserialize_with = "metric")]
    pub ssim: [f64; 3],
}

/// Metrics of one iteration, per channel [r, g, b], averaged over the viewers. Fields other
/// tools may lack (older reports) read as zero.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct IterationMetrics {
    /// The iteration (0 = the ray-traced projector images).
    pub iteration: u32,
    /// Mean over pixels of the optimizer's objective L, summed over channels.
    pub objective: f64,
    /// Largest KKT residual over pixels and channels.
    pub kkt_residual: f64,
    /// (L − L*)/L* on the optimum's sample of pixels; null where L* = 0.
    pub epsilon: Option<f64>,
    /// Mean squared error of the perceived images against the ground truth.
    pub mse: [f64; 3],
    /// Mean over viewers of the per-view PSNR (peak 1).
    #[serde(deserialize_with = "metric")]
    pub psnr: [f64; 3],
    /// SSIM (the report's `ssim_variant`).
    #[serde(deserialize_with = "metric")]
    pub ssim: [f64; 3],
}

/// A metric per channel as report.json holds it: JSON has no NaN or infinity, so serde_json
/// writes them as null (an SSIM of images smaller than its window, the PSNR of a perfect
/// view); null reads back as NaN.
fn metric<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<[f64; 3], D::Error> {
    let v: [Option<f64>; 3] = Deserialize::deserialize(d)?;
    Ok(v.map(|x| x.unwrap_or(f64::NAN)))
}

/// How the solver was told to stop.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct StoppingJson {
    /// `--tolerance`: the KKT residual at which the solvers that stop early stop.
    pub kkt_tolerance: f64,
    /// `--gap`: the certified relative excess at which `active` stops (0: off).
    pub gap: f64,
}

/// The exact optimum of the same problem, on a sample of pixels.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct OptimumJson {
    /// Mean of L* over the sample, summed over channels.
    pub objective: f64,
    /// Mean of L* per channel: the viewer-weighted MSE the optimum reaches under the
    /// optimizer's (thresholded) weights.
    pub mse: [f64; 3],
    /// Pixels in the sample.
    pub pixels: usize,
    /// Every `stride`-th pixel (row-major) is sampled; 1 = all.
    pub stride: usize,
}

/// The whole report.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Report {
    /// How the initial projector images were made: "ray" (rendered, the paper's start) or
    /// "prefiltered" (computed from the ground truth); "ray" in reports written before it
    /// was recorded.
    #[serde(default = "ray_start")]
    pub initial: String,
    /// The scene file rendered.
    pub scene: String,
    /// Samples per pixel of every rendered image.
    pub spp: u32,
    /// The display.
    pub display: DisplayJson,
    /// Files written.
    pub files: Files,
    /// The solver (`--solver`, with `fast` resolved).
    #[serde(default)]
    pub solver: String,
    /// The solver's stopping rule (absent in reports written before it was recorded).
    #[serde(default)]
    pub stopping: StoppingJson,
    /// "wang" or "opencv".
    #[serde(default)]
    pub ssim_variant: String,
    /// Metrics per snapshot iteration.
    pub iterations: Vec<IterationMetrics>,
    /// The exact optimum on a sample of pixels.
    #[serde(default)]
    pub optimum: OptimumJson,
    /// `parallax reproduce` only: the paper's Table I and both MSE(last)/MSE(0) drops.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reproduction: Option<serde_json::Value>,
    /// Metrics at the held-out viewers per snapshot iteration (empty without `--holdout`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub holdout: Vec<HoldoutMetrics>,
    /// Samples of projector images whose display-camera cone missed the viewer line.
    pub projector_camera_misses: u64,
    /// Wall time per stage, seconds.
    pub timings_s: BTreeMap<String, f64>,
    /// Work skipped because the scene did not need it, counted per kind
    /// (`uniform_pixel_channels`: pixel channels given their closed-form optimum;
    /// `repeated_pixel_channels`: pixel channels that reused an identical earlier channel's
    /// solve; `cached_films`: films read back from the output folder instead of rendered).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub skips: BTreeMap<String, u64>,
}

fn ray_start() -> String {
    "ray".into()
}

fn arr(v: DVec3) -> [f64; 3] {
    v.to_array()
}

impl DisplayJson {
    /// The display-space description of `d`.
    pub fn from_display(d: &Display) -> Self {
        DisplayJson {
            resolution: d.screen.resolution.to_array(),
            screen_size: d.screen.size.to_array(),
            projectors: d.projectors.iter().copied().map(arr).collect(),
            viewers: d.viewers.iter().copied().map(arr).collect(),
            viewer_weights: d.viewer_weights.clone(),
            diffuser: DiffuserJson {
                sigma_rho: d.diffuser.sigma_rho,
                sigma_eta: d.diffuser.sigma_eta,
                angle: d.diffuser.angle.name().into(),
                model: d.diffuser.model.name().into(),
            },
            bounds: d.bounds,
        }
    }

    /// The display model (in display space; the screen's world placement is the identity).
    pub fn to_display(&self) -> Result<Display> {
        let angle = AngleMap::parse(&self.diffuser.angle)
            .map_err(|m| Error::at("display.diffuser.angle", m))?;
        let model = DiffuserModel::parse(&self.diffuser.model)
            .map_err(|m| Error::at("display.diffuser.model", m))?;
        let d = Display {
            screen: Screen {
                size: DVec2::from(self.screen_size),
                resolution: UVec2::from(self.resolution),
                center: Vec3::ZERO,
                right: Vec3::X,
                up: Vec3::Y,
                normal: Vec3::Z,
            },
            projectors: self.projectors.iter().map(|p| DVec3::from(*p)).collect(),
            viewers: self.viewers.iter().map(|p| DVec3::from(*p)).collect(),
            viewer_weights: self.viewer_weights.clone(),
            diffuser: Diffuser {
                sigma_rho: self.diffuser.sigma_rho,
                sigma_eta: self.diffuser.sigma_eta,
                angle,
                model,
            },
            bounds: self.bounds,
        };
        if d.viewer_weights.len() != d.viewers.len() {
            return Err(Error::at(
                "display.viewer_weights",
                "one weight per viewer expected",
            ));
        }
        super::parse::validate(&d, "display")?;
        Ok(d)
    }
}

impl Report {
    /// Reads `DIR/report.json`.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join("report.json");
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        serde_json::from_str(&text)
            .map_err(|e| Error::io(&path, crate::core::error::json_message(&e)))
    }

    /// Writes `DIR/report.json` atomically, then removes the films an earlier run left in
    /// DIR that this report does not list (see [`Report::remove_unlisted`]).
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join("report.json");
        let text = serde_json::to_string_pretty(self).map_err(|e| Error::io(&path, e))?;
        crate::core::files::write_text(&path, &(text + "\n"))?;
        self.remove_unlisted(dir)
    }

    /// Removes from `dir` the films of earlier runs that this report does not list, so that a
    /// folder never holds images its report.json does not describe: `gt/view_NNN.exr`,
    /// `holdout/view_NNN.exr` and `projectors/iter_NNN/proj_NNN.exr`, and `iter_NNN` folders
    /// left empty. Files of any other name are the user's and stay.
    pub fn remove_unlisted(&self, dir: &Path) -> Result<()> {
        let f = &self.files;
        let listed: std::collections::HashSet<&str> =
            f.gt.iter()
                .chain(&f.holdout)
                .chain(f.projectors.values().flatten())
                .map(String::as_str)
                .collect();
        // `prefix` + three or more digits + `suffix`: the names the pipeline gives.
        let numbered = |name: &str, prefix: &str, suffix: &str| {
            name.strip_prefix(prefix)
                .and_then(|r| r.strip_suffix(suffix))
                .is_some_and(|n| n.len() >= 3 && n.bytes().all(|b| b.is_ascii_digit()))
        };
        let mut folders = vec![
            ("gt".to_string(), "view_"),
            ("holdout".to_string(), "view_"),
        ];
        for it in list_dir(&dir.join("projectors"))? {
            if numbered(&it, "iter_", "") {
                folders.push((format!("projectors/{it}"), "proj_"));
            }
        }
        for (folder, prefix) in folders {
            let names = list_dir(&dir.join(&folder))?;
            for name in names.iter().filter(|n| numbered(n, prefix, ".exr")) {
                let rel = format!("{folder}/{name}");
                if !listed.contains(rel.as_str()) {
                    let p = dir.join(&rel);
                    std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
                }
            }
            if folder.starts_with("projectors/") {
                // Only if empty: a folder holding anything else is left alone.
                let _ = std::fs::remove_dir(dir.join(&folder));
            }
        }
        Ok(())
    }

    /// Reads the films `files` lists, paths relative to `dir` (or absolute), each checked to
    /// be one of this display's images (its size, finite values): errors name the file.
    pub fn load_films(
        &self,
        dir: &Path,
        files: &[String],
    ) -> Result<Vec<crate::render::film::Film>> {
        let resolution = UVec2::from(self.display.resolution);
        files
            .iter()
            .map(|f| {
                let path = dir.join(f);
                let film = crate::render::film::Film::read_exr(&path)?;
                film.check_display_image(resolution)
                    .map_err(|m| Error::io(&path, m))?;
                Ok(film)
            })
            .collect()
    }
}

/// Writes `DIR/report.md`: the paper's Table I layout (MSE×10³ and SSIM×10² per channel per
/// iteration) with the excess over the optimum ε = (L − L*)/L*.
pub fn write_markdown(r: &Report, dir: &Path) -> Result<()> {
    use std::fmt::Write;
    let mut md = String::new();
    let _ = writeln!(md, "# Optimization report\n");
    let _ = writeln!(
        md,
        "Scene `{}`, {} projectors, {} viewers, {}×{}, solver `{}`{}, SSIM `{}`.\n",
        r.scene,
        r.display.projectors.len(),
        r.display.viewers.len(),
        r.display.resolution[0],
        r.display.resolution[1],
        r.solver,
        if r.stopping.gap > 0.0 {
            format!(" (stopped at a certified gap of {:e})", r.stopping.gap)
        } else {
            String::new()
        },
        r.ssim_variant
    );
    let header = "| iteration | MSE×10³ R | G | B | SSIM×10² R | G | B |";
    let _ = writeln!(
        md,
        "{header} ε = (L − L*)/L* |\n|---|---|---|---|---|---|---|---|"
    );
    for it in &r.iterations {
        let eps = it.epsilon.map_or("–".to_string(), |e| format!("{e:.3e}"));
        let _ = writeln!(md, "{} {eps} |", table_row(it.iteration, &it.mse, &it.ssim));
    }
    let _ = writeln!(
        md,
        "\nOptimum (exact solve on {} pixels, one in every {}): L* = {:.6e}, weighted MSE×10³ {:.3} {:.3} {:.3}.",
        r.optimum.pixels,
        r.optimum.stride,
        r.optimum.objective,
        r.optimum.mse[0] * 1e3,
        r.optimum.mse[1] * 1e3,
        r.optimum.mse[2] * 1e3
    );
    if !r.holdout.is_empty() {
        let _ = writeln!(
            md,
            "\nHeld-out viewers (halfway between training viewers):\n"
        );
        let _ = writeln!(md, "{header}\n|---|---|---|---|---|---|---|");
        for h in &r.holdout {
            let _ = writeln!(md, "{}", table_row(h.iteration, &h.mse, &h.ssim));
        }
    }
    let path = dir.join("report.md");
    crate::core::files::write_text(&path, &md)
}

/// One Table I row: the iteration, MSE×10³ and SSIM×10² per channel.
fn table_row(iteration: u32, mse: &[f64; 3], ssim: &[f64; 3]) -> String {
    format!(
        "| {iteration} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
        mse[0] * 1e3,
        mse[1] * 1e3,
        mse[2] * 1e3,
        ssim[0] * 1e2,
        ssim[1] * 1e2,
        ssim[2] * 1e2
    )
}

/// The names in folder `dir`, none if it does not exist.
fn list_dir(dir: &Path) -> Result<Vec<String>> {
    match std::fs::read_dir(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(Error::io(dir, e)),
        Ok(entries) => entries
            .map(|e| {
                e.map(|e| e.file_name().to_string_lossy().into_owned())
                    .map_err(|err| Error::io(dir, err))
            })
            .collect(),
    }
}
