//! `parallax display`: with one loaded scene and one BVH, render the initial projector images
//! (display cameras) and every viewer's ground truth (viewer cameras), simulate what each
//! viewer perceives, and write the images, previews and report.json.

use super::cameras::{viewer_camera, DisplayCamera};
use super::perceive::perceive;
use super::report::{DisplayJson, Files, IterationMetrics, Report};
use super::Display;
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::film::Film;
use crate::metrics::{mse, psnr};
use crate::render::{tile_count, RenderJob};
use crate::sampler::Sampler;
use crate::scene::Scene;
use glam::DVec3;
use indicatif::ProgressBar;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// Relative path of ground-truth view `k`.
pub fn gt_path(k: usize) -> String {
    format!("gt/view_{k:03}.exr")
}

/// Relative path of projector `i`'s image at `iteration`.
pub fn projector_path(iteration: u32, i: usize) -> String {
    format!("projectors/iter_{iteration:03}/proj_{i:03}.exr")
}

/// Progress steps (tiles) of a whole display run.
pub fn progress_len(d: &Display) -> u64 {
    (d.viewers.len() + d.projectors.len()) as u64 * tile_count(d.screen.resolution)
}

fn render(
    scene: &Scene,
    d: &Display,
    camera: &dyn Camera,
    sampler: &dyn Sampler,
    bar: &ProgressBar,
) -> Film {
    RenderJob {
        world: &scene.world,
        camera,
        sampler,
        integrator: scene.integrator.as_ref(),
        resolution: d.screen.resolution,
    }
    .render(bar)
}

fn create_dirs(out: &Path) -> Result<()> {
    for sub in ["gt", "projectors/iter_000"] {
        let dir = out.join(sub);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    }
    Ok(())
}

/// Up to five evenly spaced entries of `films`.
fn pick<T>(items: &[T]) -> Vec<&T> {
    let n = items.len();
    let k = n.min(5);
    (0..k)
        .map(|j| &items[if k > 1 { j * (n - 1) / (k - 1) } else { 0 }])
        .collect()
}

/// Runs the whole stage into `out` and returns the report it wrote.
pub fn run(
    scene: &Scene,
    d: &Display,
    scene_path: &Path,
    out: &Path,
    bar: &ProgressBar,
) -> Result<Report> {
    let t_start = Instant::now();
    create_dirs(out)?;
    let sampler = scene.sampler_for(d.screen.resolution)?;
    let mut timings = BTreeMap::new();

    let t = Instant::now();
    let projectors: Vec<Film> = (0..d.projector_count())
        .map(|i| render(scene, d, &DisplayCamera::new(d, i), sampler.as_ref(), bar))
        .collect();
    timings.insert("render_projectors".to_string(), t.elapsed().as_secs_f64());
    let mut files = Files::default();
    let mut paths = Vec::new();
    for (i, film) in projectors.iter().enumerate() {
        paths.push(projector_path(0, i));
        film.save(&out.join(&paths[i]))?;
    }
    files.projectors.insert("0".into(), paths);

    let (mut t_gt, mut t_metrics) = (0.0, 0.0);
    let (mut mse_sum, mut psnr_sum) = (DVec3::ZERO, DVec3::ZERO);
    let mut previews = Vec::new();
    let shown: Vec<usize> = pick(&(0..d.viewers.len()).collect::<Vec<_>>())
        .into_iter()
        .copied()
        .collect();
    for (k, &e) in d.viewers.iter().enumerate() {
        let t = Instant::now();
        let gt = render(scene, d, &viewer_camera(d, e), sampler.as_ref(), bar);
        t_gt += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let seen = perceive(d, &projectors, e)?;
        let m = mse(&seen, &gt);
        mse_sum += m * d.viewer_weights[k];
        psnr_sum += psnr(m) * d.viewer_weights[k];
        t_metrics += t.elapsed().as_secs_f64();
        files.gt.push(gt_path(k));
        gt.save(&out.join(gt_path(k)))?;
        if shown.contains(&k) {
            previews.push((gt, seen));
        }
    }
    timings.insert("render_gt".into(), t_gt);
    timings.insert("metrics".into(), t_metrics);

    let (gts, seens): (Vec<Film>, Vec<Film>) = previews.into_iter().unzip();
    Film::side_by_side(&gts.iter().collect::<Vec<_>>()).save(&out.join("preview_gt.png"))?;
    Film::side_by_side(&seens.iter().collect::<Vec<_>>())
        .save(&out.join("preview_perceived.png"))?;
    Film::side_by_side(&pick(&projectors)).save(&out.join("preview_projectors.png"))?;

    timings.insert("total".into(), t_start.elapsed().as_secs_f64());
    let report = Report {
        scene: scene_path.display().to_string(),
        spp: sampler.samples_per_pixel(),
        display: DisplayJson::from_display(d),
        files,
        iterations: vec![IterationMetrics {
            iteration: 0,
            mse: mse_sum.to_array(),
            psnr: psnr_sum.to_array(),
        }],
        projector_camera_misses: projectors.iter().map(|f| f.camera_misses).sum(),
        timings_s: timings,
    };
    report.write(out)?;
    Ok(report)
}
