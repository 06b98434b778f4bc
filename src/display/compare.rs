//! `parallax compare`: a pinhole camera and the display, seen from the same position.

use super::cameras::{viewer_camera, DisplayCamera};
use super::perceive::perceive;
use super::Display;
use crate::core::error::{Error, Result};
use crate::render::film::Film;
use crate::render::metrics::{mse, psnr};
use crate::scene::Scene;
use glam::DVec3;
use indicatif::ProgressBar;
use serde_json::json;
use std::path::Path;

/// Per-channel errors of the perceived view against the pinhole view.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// MSE per channel.
    pub mse: [f64; 3],
    /// PSNR per channel (peak 1).
    pub psnr: [f64; 3],
    /// Which projector images the display showed.
    pub projectors: String,
}

/// The projector images the display shows.
pub enum ProjectorImages {
    /// Rendered here: the ray-traced start (iteration 0).
    Render,
    /// Given, e.g. one saved iteration of a display run, with a label saying which.
    Given(Vec<Film>, String),
}

/// Renders the pinhole view at `e` (and the projector images unless given), simulates the
/// perceived view at `e`, and writes pinhole.exr, perceived.exr, difference.exr,
/// compare.png (the three side by side) and compare.json into `out`.
pub fn run(
    scene: &Scene,
    d: &Display,
    e: DVec3,
    images: ProjectorImages,
    out: &Path,
    bar: &ProgressBar,
) -> Result<Comparison> {
    if e.z <= 0.0 {
        return Err(Error::msg(format!(
            "--viewer: z = {} is not in front of the screen",
            e.z
        )));
    }
    std::fs::create_dir_all(out).map_err(|err| Error::io(out, err))?;
    let films = match images {
        ProjectorImages::Render => 1 + d.projector_count(),
        ProjectorImages::Given(..) => 1,
    };
    let sampler = super::pipeline::film_sampler(scene, d.screen.resolution, films);
    let job = |camera: &dyn crate::render::camera::Camera| {
        scene
            .job_with(camera, sampler.as_ref(), d.screen.resolution)
            .render(bar)
    };
    let pinhole = job(&viewer_camera(d, e, d.screen.resolution));
    let (projectors, label) = match images {
        ProjectorImages::Render => (
            (0..d.projector_count())
                .map(|i| job(&DisplayCamera::new(d, i)))
                .collect(),
            "ray-traced here (iteration 0)".to_string(),
        ),
        ProjectorImages::Given(films, label) => (films, label),
    };
    let seen = perceive(d, &projectors, e)?;
    let mut diff = Film::new(d.screen.resolution);
    for ((o, a), b) in diff
        .pixels
        .iter_mut()
        .zip(&pinhole.pixels)
        .zip(&seen.pixels)
    {
        *o = (*a - *b).abs();
    }
    let m = mse(&seen, &pinhole);
    let result = Comparison {
        mse: m.to_array(),
        psnr: psnr(m).to_array(),
        projectors: label,
    };
    pinhole.save(&out.join("pinhole.exr"))?;
    seen.save(&out.join("perceived.exr"))?;
    diff.save(&out.join("difference.exr"))?;
    Film::side_by_side(&[&pinhole, &seen, &diff]).save(&out.join("compare.png"))?;
    let report = json!({
        "viewer": e.to_array(),
        "mse": result.mse,
        "psnr": result.psnr,
        "projectors": result.projectors,
        "files": {"pinhole": "pinhole.exr", "perceived": "perceived.exr", "difference": "difference.exr", "side_by_side": "compare.png"},
    });
    let path = out.join("compare.json");
    let text = serde_json::to_string_pretty(&report).expect("a JSON value") + "\n";
    crate::core::files::write_text(&path, &text)?;
    Ok(result)
}
