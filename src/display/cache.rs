//! The film cache of `parallax display`: each film it renders into the output folder carries
//! in its EXR header a key that hashes everything that determines its pixels, namely the
//! program (the running executable's bytes), the scene as loaded ([`Scene::fingerprint`])
//! and which film it is. A later run into the same folder reads a film back instead of
//! rendering it when the key matches, so changing only optimizer settings re-runs only the
//! optimizer.
//!
//! Films are written to a temporary file and renamed into place, so a file at a film's path
//! is always whole; one that does not read, or whose key differs, is rendered again.

use crate::core::fingerprint::Fingerprint;
use crate::scene::Scene;
use std::sync::OnceLock;

/// The running executable's fingerprint, `None` if it cannot be read (then nothing is
/// cached: a changed program could not be told from the one that wrote the films).
fn program() -> Option<Fingerprint> {
    static PROGRAM: OnceLock<Option<Fingerprint>> = OnceLock::new();
    *PROGRAM.get_or_init(|| {
        let exe = std::env::current_exe().ok()?;
        let bytes = std::fs::read(exe).ok()?;
        let mut f = Fingerprint::default();
        f.bulk(&bytes);
        Some(f)
    })
}

/// The cache key of the film at `path` (relative to the run folder) of `scene`'s display
/// run; `None` when the program cannot be fingerprinted.
pub fn film_key(scene: &Scene, path: &str) -> Option<String> {
    let mut f = program()?;
    f.bytes(scene.fingerprint().hex().as_bytes())
        .bytes(path.as_bytes());
    Some(f.hex())
}
