//! A pbrt-v3 scene reader: turns a `.pbrt` file into the equivalent JSON scene, so that
//! `parallax render scene.pbrt` and `parallax import scene.pbrt -o scene.json` give the same image.
//!
//! pbrt-v3 semantics: the current transform is post-multiplied by each transform directive;
//! `AttributeBegin/End` save and restore transform, material and area light, `TransformBegin/End`
//! the transform; the camera's world transform is the inverse of the transform at `Camera`;
//! `WorldBegin` resets the transform. pbrt's camera is reproduced as an off-axis window, so its
//! image is not mirrored despite pbrt's left-handed camera space. What the reader does not
//! support is an error (file and line) when it would change the picture, a warning otherwise.
//!
//! `reader` turns files into tokens and parameter lists (`Include` splices a file's tokens
//! in place); `builder` walks the directives and builds the JSON scene.

mod builder;
mod cie;
mod reader;
mod spectra;
mod textures;

use crate::core::error::Result;
use reader::Reader;
use serde_json::Value;
use std::path::Path;

pub fn to_json(path: &Path) -> Result<(Value, Vec<String>)> {
    to_json_with_sampler(path, None)
}

/// [`to_json`], with the sampler `sampler` (a parallax sampler's JSON name, with the sample
/// count the file asks for) in place of the file's, where given.
pub fn to_json_with_sampler(path: &Path, sampler: Option<&str>) -> Result<(Value, Vec<String>)> {
    let mut r = Reader {
        files: Vec::new(),
        tokens: Vec::new(),
        pos: 0,
        warnings: Vec::new(),
    };
    r.tokens = r.tokenize_file(path, None)?;
    let builder = builder::Builder {
        sampler_override: sampler.map(str::to_owned),
        ..Default::default()
    };
    let scene = builder.run(&mut r)?;
    Ok((scene, r.warnings))
}
