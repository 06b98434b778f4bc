//! The suite's skip section: each skip's time on and off and the largest change it makes to
//! the result (every skip is meant to be exact, so zero is the expected change).

use crate::core::error::{Error, Result};
use crate::render::film::Film;
use crate::scene::RenderSkips;
use crate::scene::{self, LoadOptions};
use glam::UVec2;
use indicatif::ProgressBar;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// One skip measured.
pub struct Row {
    /// The skip's `--no-skip` name.
    pub skip: &'static str,
    /// What it was measured on.
    pub case: String,
    /// Seconds with the skip on.
    pub on_s: f64,
    /// Seconds with the skip off.
    pub off_s: f64,
    /// Largest change of the result.
    pub change: f64,
}

/// Renders for the renderer rows: the best of this many.
const REPEATS: usize = 3;

fn render(value: &Value, base: &Path, res: UVec2, skips: RenderSkips) -> Result<(Film, f64)> {
    let opts = LoadOptions {
        resolution: Some(res),
        skips,
        ..Default::default()
    };
    let scene = scene::from_value(value, base, opts)?;
    let mut best = f64::INFINITY;
    let mut film = None;
    for _ in 0..REPEATS {
        let t = Instant::now();
        film = Some(scene.job().render(&ProgressBar::hidden()));
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok((film.expect("rendered"), best))
}

/// Largest |a − b| over pixels and channels.
fn max_change(a: &Film, b: &Film) -> f64 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element() as f64)
        .fold(0.0, f64::max)
}

/// The renderer's three skips, each on the scene that exercises it, at `res`.
pub fn renderer(root: &Path, res: UVec2) -> Result<Vec<Row>> {
    let read = |rel: &str| -> Result<Value> {
        let path = root.join(rel);
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        scene::parse_json(&text).map_err(|e| e.in_file(&path))
    };
    let empty = serde_json::json!({
        "camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
        "lights": [{"type": "environment", "radiance": [0.2, 0.3, 0.4]}]
    });
    let on = RenderSkips::default();
    let cases = [
        (
            "shadow-rays",
            "scenes/showcase.json (spot cone, one-sided area light)",
            read("scenes/showcase.json")?,
            RenderSkips {
                shadow_rays: false,
                ..on
            },
        ),
        (
            "specular",
            "scenes/display_paper.json, central viewer (no specular material)",
            read("scenes/display_paper.json")?,
            RenderSkips {
                specular: false,
                ..on
            },
        ),
        (
            "empty-bvh",
            "an empty scene lit by an environment",
            empty,
            RenderSkips {
                empty_bvh: false,
                ..on
            },
        ),
    ];
    let mut rows = Vec::new();
    for (skip, case, value, off) in cases {
        let base = root.join("scenes");
        let (a, on_s) = render(&value, &base, res, on)?;
        let (b, off_s) = render(&value, &base, res, off)?;
        rows.push(Row {
            skip,
            case: format!("{case}, {}×{}", res.x, res.y),
            on_s,
            off_s,
            change: max_change(&a, &b),
        });
    }
    Ok(rows)
}

/// The section's table.
pub fn write(rows: &[Row], md: &mut String) {
    md.push_str(
        "## Skips\n\nEach skip on and off (`--no-skip NAME`); renders are the best of 3. \
         Change: the largest difference it makes to the result (pixel values for renders and \
         films, ΣL relative for the optimizer).\n\n\
         | skip | measured on | on s | off s | saved | change |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        writeln!(
            md,
            "| {} | {} | {:.4} | {:.4} | {:.1}% | {:.1e} |",
            r.skip,
            r.case,
            r.on_s,
            r.off_s,
            100.0 * (1.0 - r.on_s / r.off_s),
            r.change
        )
        .ok();
    }
    md.push('\n');
}
