//! `parallax import`: a pbrt-v3 scene to the equivalent JSON scene.

use super::common::Common;
use clap::Args;
use parallax::scene::{self, LoadOptions};
use parallax::{Error, Result};
use std::path::{Path, PathBuf};

/// Convert a pbrt-v3 scene to the equivalent JSON scene (meshes inline).
#[derive(Args)]
pub struct ImportArgs {
    /// The .pbrt file.
    pub scene: PathBuf,
    /// The JSON scene to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// A sampler replacing the file's, with its sample count, as `render --sampler`.
    #[arg(long, value_parser = super::render::parse_sampler)]
    pub sampler: Option<&'static str>,
    #[command(flatten)]
    pub common: Common,
}

impl ImportArgs {
    /// Runs the command.
    pub fn run(self) -> Result<()> {
        let Self {
            scene,
            output,
            sampler,
            common,
        } = self;
        run_import(&scene, &output, sampler, common)
    }
}

fn run_import(
    scene: &Path,
    out: &Path,
    sampler: Option<&'static str>,
    common: Common,
) -> Result<()> {
    parallax::render::output::check_file(out)?;
    let (value, warnings) = parallax::import::pbrt::to_json_with_sampler(scene, sampler)?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    // Check that the result loads before writing it (asset paths stay relative to the .pbrt).
    let base = scene.parent().unwrap_or(Path::new("."));
    scene::from_value(&value, base, LoadOptions::default()).map_err(|e| e.in_file(scene))?;
    let text = serde_json::to_string_pretty(&value).map_err(|e| Error::io(out, e))?;
    parallax::core::files::write_text(out, &(text + "\n"))?;
    if !common.quiet {
        eprintln!("{}", out.display());
    }
    Ok(())
}
