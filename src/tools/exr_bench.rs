//! `parallax bench exr`: what each EXR compression costs films like a display run's: the time
//! to write a film (compression included) and its size on disk, the measurement behind the
//! films' encoding (ZIP over 16 scan lines, deflated at level 1 by our own writer).

use crate::core::error::{Error, Result};
use crate::render::film::Film;
use exr::prelude::Compression;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The lossless encodings compared, by the names the table shows: the films' own writer
/// (`None`), then the `exr` crate's with each compression.
pub const COMPRESSIONS: [(&str, Option<Compression>); 6] = [
    ("ZIP, 16 lines, deflate level 1 (the films')", None),
    ("ZIP, 16 lines, level 4 (exr)", Some(Compression::ZIP16)),
    ("ZIP, 1 line, level 4 (exr)", Some(Compression::ZIP1)),
    ("RLE (exr)", Some(Compression::RLE)),
    ("PIZ (exr)", Some(Compression::PIZ)),
    ("none (exr)", Some(Compression::Uncompressed)),
];

/// One compression's cost.
pub struct Row {
    /// Its name in [`COMPRESSIONS`].
    pub name: &'static str,
    /// Milliseconds to write one film, the best of the rounds (the mean over the films).
    pub ms_per_film: f64,
    /// Mean file size, kB.
    pub kb_per_film: f64,
}

/// Writes each of `films` with each compression, `rounds` times over, into a scratch folder
/// that is removed afterwards.
pub fn measure(films: &[PathBuf], rounds: u32) -> Result<Vec<Row>> {
    if films.is_empty() {
        return Err(Error::msg("bench exr: give at least one EXR film"));
    }
    let loaded: Vec<Film> = films
        .iter()
        .map(|p| Film::read_exr(p))
        .collect::<Result<_>>()?;
    let scratch = std::env::temp_dir().join(format!("parallax-bench-exr-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).map_err(|e| Error::io(&scratch, e))?;
    let rows = COMPRESSIONS
        .iter()
        .map(|&(name, c)| {
            measure_one(&loaded, c, rounds.max(1), &scratch).map(|(ms, kb)| Row {
                name,
                ms_per_film: ms,
                kb_per_film: kb,
            })
        })
        .collect();
    std::fs::remove_dir_all(&scratch).map_err(|e| Error::io(&scratch, e))?;
    rows
}

/// (ms per film, the best round; kB per film) for one encoding.
fn measure_one(
    films: &[Film],
    c: Option<Compression>,
    rounds: u32,
    dir: &Path,
) -> Result<(f64, f64)> {
    let (mut best, mut bytes) = (f64::INFINITY, 0);
    for _ in 0..rounds {
        let start = Instant::now();
        bytes = 0;
        for (i, film) in films.iter().enumerate() {
            let path = dir.join(format!("film_{i}.exr"));
            match c {
                None => film.write_exr(&path, &[])?,
                Some(c) => film.write_exr_compressed(&path, &[], c)?,
            }
            bytes += std::fs::metadata(&path)
                .map_err(|e| Error::io(&path, e))?
                .len();
        }
        best = best.min(start.elapsed().as_secs_f64());
    }
    let n = films.len() as f64;
    Ok((best * 1e3 / n, bytes as f64 / 1e3 / n))
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[Row], films: usize) -> String {
    let mut s = format!("## EXR compression, {films} films\n\n| compression | ms per film | kB per film |\n|---|---|---|\n");
    for r in rows {
        s += &format!(
            "| {} | {:.1} | {:.0} |\n",
            r.name, r.ms_per_film, r.kb_per_film
        );
    }
    s
}
