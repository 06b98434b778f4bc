//! The display pipeline in shards, for a cluster with a shared output folder (Slurm's job
//! arrays: deploy/slurm). Three stages run apart:
//!
//! - `render` shard K of N renders the films whose index in [`film_ids`] is K mod N, through
//!   the film cache, so each is a whole file carrying its key;
//! - `optimize` shard K of N reads every film back (each must carry its key), runs the
//!   optimizer stage on row band K of N ([`stage::run_band`]) and writes the band's values
//!   and sums to `shards/optimize_K_of_N.bin`;
//! - `merge` reads every band, adds them up ([`stage::merge_bands`]) and writes what a
//!   single-machine run writes. It refuses a missing band, or one from another program,
//!   scene or options (the bands carry a key).
//!
//! Rows are solved independently and a band's values are copied, not recomputed, so the
//! snapshots are byte-identical to a single-machine run; the sums are added band by band,
//! so the metrics equal it to rounding (exactly for N = 1).

use super::evaluate::ScoreSums;
use super::pipeline::{self, film_ids, no_program, FilmId, RunOptions, StageRun};
use super::report::Report;
use super::Display;
use crate::core::error::{Error, Result};
use crate::optimizer::stage::{self, BandOutput, Counts, SnapshotStats};
use crate::render::metrics::MetricSums;
use crate::scene::Scene;
use glam::{DVec3, Vec3};
use indicatif::ProgressBar;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Shard `index` of `count` (0 ≤ index < count).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, from 0.
    pub index: u32,
    /// How many shards.
    pub count: u32,
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// Parses `K/N`.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("\"{s}\": expected K/N with 0 <= K < N, e.g. 0/4");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse());
        let count: u32 = count.map_err(|_| bad())?;
        if index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The whole run as one shard.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Whether this shard renders film `i` of [`film_ids`].
    pub fn takes(&self, i: usize) -> bool {
        i % self.count as usize == self.index as usize
    }

    /// This shard's band of `height` image rows: the K-th of N nearly equal bands.
    pub fn rows(&self, height: u32) -> Range<u32> {
        let at = |k: u32| (k as u64 * height as u64 / self.count as u64) as u32;
        at(self.index)..at(self.index + 1)
    }
}

/// The films shard `shard` renders, in [`film_ids`] order.
pub fn render_ids(d: &Display, holdout: bool, shard: Shard) -> Vec<FilmId> {
    let ids = film_ids(d, holdout).into_iter().enumerate();
    ids.filter(|(i, _)| shard.takes(*i))
        .map(|(_, id)| id)
        .collect()
}

/// The render stage of shard `shard`: its films into `out` (read back instead where the
/// cache has them, if `opts.film_cache`). Returns how many came from the cache.
pub fn render(
    scene: &Scene,
    d: &Display,
    out: &Path,
    opts: &RunOptions,
    shard: Shard,
    bar: &ProgressBar,
) -> Result<u64> {
    let ids = render_ids(d, opts.holdout, shard);
    let mut timings = BTreeMap::new();
    let (_, cached) =
        pipeline::render_films(scene, d, &ids, out, opts.film_cache, &mut timings, bar)?;
    Ok(cached)
}

/// The folder of the optimize stage's bands.
pub const SHARD_DIR: &str = "shards";

/// Where optimize shard `shard` writes its band.
pub fn band_path(out: &Path, shard: Shard) -> PathBuf {
    let name = format!("optimize_{}_of_{}.bin", shard.index, shard.count);
    out.join(SHARD_DIR).join(name)
}

/// The key a band carries: the program, the scene as loaded, the stage's options and the
/// shard count.
fn band_key(scene: &Scene, opts: &RunOptions, count: u32) -> Result<String> {
    let what = format!(
        "optimize band of {count}: {:?} {:?} holdout={} save={:?}",
        opts.stage, opts.ssim, opts.holdout, opts.save
    );
    super::cache::film_key(scene, &what).ok_or_else(no_program)
}

/// Solved rows of the optimize stage of shard `shard` (for its progress bar).
pub fn optimize_progress_len(d: &Display, shard: Shard) -> u64 {
    stage::solved_rows(d, &shard.rows(d.screen.resolution.y), true).len() as u64
}

/// The optimize stage of shard `shard`: reads every film of the run in `out`, optimizes and
/// scores its band of rows, and writes the band to [`band_path`].
pub fn optimize(
    scene: &Scene,
    d: &Display,
    scene_path: &Path,
    out: &Path,
    opts: &RunOptions,
    shard: Shard,
    bar: &ProgressBar,
) -> Result<()> {
    let t = Instant::now();
    let key = band_key(scene, opts, shard.count)?;
    let rows = shard.rows(d.screen.resolution.y);
    // Each film's rows that this band's solves and SSIM windows read, and no more.
    let needed = stage::solved_rows(d, &rows, true);
    pipeline::check_memory_for_rows(d, &[opts], needed.len() as u32)?;
    let mut films = pipeline::read_films(scene, d, (scene_path, out), opts.holdout, needed)?;
    let (held, _) = films.inputs.holdout.take().unwrap_or_default();
    let mids = d.holdout_viewers();
    let sets = pipeline::score_sets(d, &films.gts, &held, &mids);
    let runs = [pipeline::stage_options(opts)];
    let mut bands = stage::run_band(
        d,
        &films.gts,
        &films.projectors,
        &runs,
        &sets,
        opts.ssim,
        rows,
        bar,
    )?;
    let band = bands.remove(0);
    let seconds = t.elapsed().as_secs_f64();
    let path = band_path(out, shard);
    let dir = out.join(SHARD_DIR);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let bytes = encode(&key, shard, seconds, &band);
    crate::core::files::write_atomically(&path, |tmp| {
        std::fs::write(tmp, &bytes).map_err(|e| Error::io(&path, e))
    })
}

/// The merge stage: every band in `out`'s [`SHARD_DIR`] (one shard count, all present, all
/// with this run's key) into the report, snapshots and previews a single-machine run writes.
pub fn merge(
    scene: &Scene,
    d: &Display,
    scene_path: &Path,
    out: &Path,
    opts: &RunOptions,
) -> Result<Report> {
    let t = Instant::now();
    let count = shard_count(out)?;
    let key = band_key(scene, opts, count)?;
    let mut bands = Vec::new();
    let mut shard_seconds = 0.0;
    for index in 0..count {
        let shard = Shard { index, count };
        let path = band_path(out, shard);
        let bytes = std::fs::read(&path).map_err(|e| {
            Error::io(
                &path,
                format!("shard {shard} of the optimize stage is missing: {e}"),
            )
        })?;
        let (seconds, band) = decode(&bytes, &key, shard).map_err(|m| Error::io(&path, m))?;
        shard_seconds += seconds;
        bands.push(band);
    }
    // The films' headers (their keys and counters) and lists; of the pixels, only the
    // previews' ground truths.
    let mut films = pipeline::read_films(scene, d, (scene_path, out), opts.holdout, 0..0)?;
    let (_, held_files) = films.inputs.holdout.take().unwrap_or_default();
    let mids = d.holdout_viewers();
    let mut weights: Vec<&[f64]> = vec![&d.viewer_weights];
    if opts.holdout {
        weights.push(&mids.1);
    }
    let output = stage::merge_bands(d, bands, &weights, opts.ssim)?;
    let all = 0..d.screen.resolution.y;
    let preview_gts = (pipeline::preview_viewers(d).into_iter())
        .map(|k| pipeline::read_film(scene, d, out, FilmId::GroundTruth(k), all.clone()))
        .collect::<Result<Vec<_>>>()?;
    let report_films = pipeline::ReportFilms {
        preview_gts: preview_gts.iter().collect(),
        camera_misses: films.projectors.iter().map(|f| f.camera_misses).sum(),
    };
    let run = StageRun {
        inputs: films.inputs,
        out,
        opts,
    };
    let mut report =
        pipeline::report_run(d, &report_films, run, output, shard_seconds, held_files)?;
    let merge_s = t.elapsed().as_secs_f64();
    report.timings_s.insert("merge".into(), merge_s);
    // The renders ran elsewhere: the total is the optimize shards' and the merge's.
    report
        .timings_s
        .insert("total".into(), shard_seconds + merge_s);
    report.write(out)?;
    Ok(report)
}

/// The shard count of the bands in `out`: the one count every band file there names.
fn shard_count(out: &Path) -> Result<u32> {
    let dir = out.join(SHARD_DIR);
    let entries = std::fs::read_dir(&dir).map_err(|e| {
        Error::io(
            &dir,
            format!("no optimize shards to merge ({e}): run the optimize stage first"),
        )
    })?;
    let mut counts = std::collections::BTreeSet::new();
    for entry in entries {
        let name = entry.map_err(|e| Error::io(&dir, e))?.file_name();
        let name = name.to_string_lossy();
        let parsed = (name.strip_prefix("optimize_"))
            .and_then(|n| n.strip_suffix(".bin"))
            .and_then(|n| n.split_once("_of_"))
            .and_then(|(_, n)| n.parse::<u32>().ok());
        counts.extend(parsed);
    }
    match counts.len() {
        1 => Ok(*counts.first().expect("one")),
        0 => Err(Error::io(&dir, "no optimize shards to merge")),
        _ => Err(Error::io(
            &dir,
            format!(
                "bands of runs split {} ways: remove the stale ones",
                (counts.iter().map(u32::to_string))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}

/// First bytes of a band file, with its format's version.
const MAGIC: &[u8] = b"parallax optimize band v1\n";

/// A band file's bytes: [`MAGIC`], the key, the shard, its seconds, then the band, every
/// number little-endian and every float by its bits, so that it reads back exactly.
fn encode(key: &str, shard: Shard, seconds: f64, b: &BandOutput) -> Vec<u8> {
    let mut e = Encoder(MAGIC.to_vec());
    e.bytes(key.as_bytes());
    e.u64s(&[shard.index as u64, shard.count as u64]);
    e.f64s(&[seconds]);
    e.u64s(&[b.rows.start as u64, b.rows.end as u64, b.stride as u64]);
    e.list(&b.snapshots, |e, &s| e.u64s(&[s as u64]));
    e.list(&b.kept, |e, &s| e.u64s(&[s as u64]));
    let c = &b.counts;
    e.f64s(&c.optimum);
    e.u64s(&[c.sampled as u64, c.uniform, c.repeated]);
    e.f64s(&[c.solver_s, c.assembly_s]);
    e.list(&b.stats, |e, s| {
        e.u64s(&[s.iteration as u64]);
        e.f64s(&s.objective);
        e.f64s(&s.sample_objective);
        e.f64s(&[s.kkt_residual]);
    });
    e.list(&b.scores, |e, set| {
        e.list(&set.viewers, |e, snapshots| {
            e.list(snapshots, |e, m| {
                e.f64s(&m.squared_error.to_array());
                e.f64s(&m.ssim.to_array());
            })
        })
    });
    e.list(&b.values, |e, projectors| {
        e.list(projectors, |e, px| {
            e.u64s(&[px.len() as u64]);
            for p in px {
                for v in p.to_array() {
                    e.0.extend(v.to_bits().to_le_bytes());
                }
            }
        })
    });
    e.0
}

/// Reads a band file written by [`encode`] for `shard` with `key`; returns its seconds and
/// band.
fn decode(bytes: &[u8], key: &str, shard: Shard) -> std::result::Result<(f64, BandOutput), String> {
    let mut d = Decoder(bytes);
    if d.take(MAGIC.len())? != MAGIC {
        return Err("not a band file of this program's optimize stage".into());
    }
    if d.bytes()? != key.as_bytes() {
        return Err(format!(
            "shard {shard} came from another program version, scene or optimizer options: \
             run its optimize stage again"
        ));
    }
    let [index, count] = d.u64s()?;
    if (index, count) != (shard.index as u64, shard.count as u64) {
        return Err(format!("holds shard {index}/{count}, not {shard}"));
    }
    let [seconds] = d.f64s()?;
    let [start, end, stride] = d.u64s()?;
    let snapshots = d.list(|d| Ok(d.u64s::<1>()?[0] as u32))?;
    let kept = d.list(|d| Ok(d.u64s::<1>()?[0] as u32))?;
    let optimum = d.f64s()?;
    let [sampled, uniform, repeated] = d.u64s()?;
    let [solver_s, assembly_s] = d.f64s()?;
    let stats = d.list(|d| {
        Ok(SnapshotStats {
            iteration: d.u64s::<1>()?[0] as u32,
            objective: d.f64s()?,
            sample_objective: d.f64s()?,
            kkt_residual: d.f64s::<1>()?[0],
        })
    })?;
    let scores = d.list(|d| {
        let viewers = d.list(|d| {
            d.list(|d| {
                Ok(MetricSums {
                    squared_error: DVec3::from(d.f64s::<3>()?),
                    ssim: DVec3::from(d.f64s::<3>()?),
                })
            })
        })?;
        Ok(ScoreSums { viewers })
    })?;
    let values = d.list(|d| {
        d.list(|d| {
            let [n] = d.u64s()?;
            let raw = d.take(n as usize * 12)?;
            let f = |c: &[u8]| f32::from_bits(u32::from_le_bytes(c.try_into().expect("4")));
            Ok(raw
                .chunks_exact(12)
                .map(|p| Vec3::new(f(&p[0..4]), f(&p[4..8]), f(&p[8..12])))
                .collect())
        })
    })?;
    if !d.0.is_empty() {
        return Err("trailing bytes after the band".into());
    }
    let band = BandOutput {
        rows: start as u32..end as u32,
        snapshots,
        kept,
        values,
        scores,
        stats,
        counts: Counts {
            optimum,
            sampled: sampled as usize,
            solver_s,
            assembly_s,
            uniform,
            repeated,
        },
        stride: stride as usize,
    };
    Ok((seconds, band))
}

/// Writes a band file's fields.
struct Encoder(Vec<u8>);

impl Encoder {
    fn u64s(&mut self, v: &[u64]) {
        v.iter().for_each(|x| self.0.extend(x.to_le_bytes()));
    }

    fn f64s(&mut self, v: &[f64]) {
        v.iter()
            .for_each(|x| self.0.extend(x.to_bits().to_le_bytes()));
    }

    fn bytes(&mut self, b: &[u8]) {
        self.u64s(&[b.len() as u64]);
        self.0.extend(b);
    }

    fn list<T>(&mut self, items: &[T], mut item: impl FnMut(&mut Self, &T)) {
        self.u64s(&[items.len() as u64]);
        items.iter().for_each(|t| item(self, t));
    }
}

/// Reads a band file's fields, erring on a truncated file.
struct Decoder<'a>(&'a [u8]);

impl<'a> Decoder<'a> {
    fn take(&mut self, n: usize) -> std::result::Result<&'a [u8], String> {
        if self.0.len() < n {
            return Err("truncated band file: run its optimize stage again".into());
        }
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        Ok(head)
    }

    fn u64s<const N: usize>(&mut self) -> std::result::Result<[u64; N], String> {
        let mut out = [0; N];
        for v in &mut out {
            *v = u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes"));
        }
        Ok(out)
    }

    fn f64s<const N: usize>(&mut self) -> std::result::Result<[f64; N], String> {
        Ok(self.u64s::<N>()?.map(f64::from_bits))
    }

    fn bytes(&mut self) -> std::result::Result<&'a [u8], String> {
        let [n] = self.u64s()?;
        self.take(n as usize)
    }

    fn list<T>(
        &mut self,
        mut item: impl FnMut(&mut Self) -> std::result::Result<T, String>,
    ) -> std::result::Result<Vec<T>, String> {
        let [n] = self.u64s()?;
        // Every item takes at least 8 bytes: a corrupt length cannot allocate beyond the file.
        if n > self.0.len() as u64 / 8 + 1 {
            return Err("corrupt band file: run its optimize stage again".into());
        }
        (0..n).map(|_| item(self)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_split_rows_and_films_evenly() {
        let s: Shard = "2/3".parse().unwrap();
        assert_eq!(s, Shard { index: 2, count: 3 });
        for bad in ["3/3", "1", "a/2", "1/0", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let bands: Vec<Range<u32>> = (0..3)
            .map(|k| Shard { index: k, count: 3 }.rows(10))
            .collect();
        assert_eq!(bands, vec![0..3, 3..6, 6..10]);
        assert_eq!(Shard::WHOLE.rows(7), 0..7);
        let taken: Vec<usize> = (0..7).filter(|&i| s.takes(i)).collect();
        assert_eq!(taken, vec![2, 5]);
    }

    #[test]
    fn a_band_file_reads_back_exactly_and_refuses_another_key() {
        let band = BandOutput {
            rows: 3..5,
            snapshots: vec![0, 2],
            kept: vec![2],
            values: vec![vec![vec![Vec3::new(0.1, -0.0, f32::MIN_POSITIVE); 4]; 2]],
            scores: vec![ScoreSums {
                viewers: vec![vec![
                    MetricSums {
                        squared_error: DVec3::new(1.0 / 3.0, 2.0, 3.0),
                        ssim: DVec3::splat(0.1),
                    };
                    2
                ]],
            }],
            stats: vec![
                SnapshotStats {
                    iteration: 0,
                    objective: [0.1, 0.2, 0.3],
                    kkt_residual: 1e-300,
                    sample_objective: [1.0, 2.0, 3.0],
                };
                2
            ],
            counts: Counts {
                optimum: [1.0 / 7.0, 0.0, 5.0],
                sampled: 9,
                solver_s: 0.5,
                assembly_s: 0.25,
                uniform: 4,
                repeated: 11,
            },
            stride: 24,
        };
        let shard = Shard { index: 1, count: 2 };
        let bytes = encode("k", shard, 1.5, &band);
        assert_eq!(decode(&bytes, "k", shard), Ok((1.5, band)));
        assert!(decode(&bytes, "other", shard)
            .unwrap_err()
            .contains("another program"));
        assert!(decode(&bytes, "k", Shard::WHOLE)
            .unwrap_err()
            .contains("not 0/1"));
        let cut = decode(&bytes[..bytes.len() - 3], "k", shard).unwrap_err();
        assert!(cut.contains("truncated"), "{cut}");
    }
}
