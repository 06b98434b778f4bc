//! Output paths, checked before any work: a render that cannot be written should fail at
//! once, naming the path the user gave, not after it has rendered.

use crate::core::error::{Error, Result};
use std::path::Path;

/// The folder a file path lives in ("." for a bare name).
fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Checks that an output image can be written at `path`: .exr or .png, and [`check_file`].
pub fn check_image(path: &Path) -> Result<()> {
    if !path.is_dir() {
        crate::render::film::Format::from_path(path)?;
    }
    check_file(path)
}

/// Checks that an output file can be written at `path`: not a folder, in a folder that
/// exists and takes new files.
pub fn check_file(path: &Path) -> Result<()> {
    if path.is_dir() {
        return Err(Error::io(path, "is a folder; give a file name"));
    }
    let parent = parent_of(path);
    if !parent.is_dir() {
        return Err(Error::io(
            path,
            format!("folder {} does not exist", parent.display()),
        ));
    }
    check_writable(path, parent)
}

/// Checks that `path` can be an output folder: a folder already, or creatable (no file in
/// the way, the nearest existing ancestor a folder that takes new entries).
pub fn check_dir(path: &Path) -> Result<()> {
    if path.exists() {
        if !path.is_dir() {
            return Err(Error::io(path, "exists and is not a folder"));
        }
        return check_writable(path, path);
    }
    let mut ancestor = parent_of(path);
    while !ancestor.exists() {
        ancestor = parent_of(ancestor);
    }
    if !ancestor.is_dir() {
        return Err(Error::io(
            path,
            format!("cannot create it: {} is a file", ancestor.display()),
        ));
    }
    check_writable(path, ancestor)
}

/// Creates and removes a probe file in `folder`, naming `path` if that fails.
fn check_writable(path: &Path, folder: &Path) -> Result<()> {
    let probe = folder.join(format!(".parallax-probe-{}", std::process::id()));
    std::fs::File::create(&probe)
        .map_err(|e| Error::io(path, format!("cannot write in {}: {e}", folder.display())))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}
