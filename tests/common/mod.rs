//! Helpers shared by the integration tests that run the `parallax` binary. Each test crate
//! uses a subset, hence `allow(dead_code)`.
#![allow(dead_code)]

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the binary with `args`.
pub fn parallax(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_parallax"))
        .args(args)
        .output()
        .expect("run parallax")
}

/// A path in the repository.
pub fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Runs the binary with `args`, expecting success (the assertion shows its stderr).
pub fn succeeds(args: &[&str]) -> Output {
    let o = parallax(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Runs the binary with `args`, expecting a refusal: exit code 2, no panic. Its stderr.
pub fn refused(args: &[&str]) -> String {
    let o = parallax(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    err
}

/// Every image a run wrote (relative path → its bytes), the shards' folder aside.
pub fn images(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() && !p.ends_with("shards") {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "exr" || x == "png") {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// A run's report.json.
pub fn report(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

/// Asserts that two reports agree, every number within `rel` (relative), timings and the
/// film-cache count aside. Returns how many numbers were compared.
pub fn agree(a: &Value, b: &Value, rel: f64, path: &str) -> usize {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys = |m: &serde_json::Map<String, Value>| {
                let skip = |k: &String| k == "timings_s" || k == "cached_films";
                m.keys().filter(|k| !skip(k)).cloned().collect::<Vec<_>>()
            };
            assert_eq!(keys(x), keys(y), "{path}");
            keys(x)
                .iter()
                .map(|k| agree(&x[k], &y[k], rel, &format!("{path}/{k}")))
                .sum()
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}");
            let pairs = x.iter().zip(y).enumerate();
            pairs
                .map(|(i, (p, q))| agree(p, q, rel, &format!("{path}[{i}]")))
                .sum()
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= rel * x.abs().max(y.abs()),
                "{path}: {x} against {y}"
            );
            1
        }
        _ => {
            assert_eq!(a, b, "{path}");
            0
        }
    }
}

/// How a parallax render of a scene agrees with a reference image (pbrt-v3's render of it).
#[derive(Debug)]
pub struct Agreement {
    /// Mean of ours over mean of theirs, per channel.
    pub channels: glam::Vec3,
    /// The same (all channels) over each of 4 × 4 blocks, row by row.
    pub blocks: Vec<f32>,
    /// √(mean squared difference) over the reference's mean.
    pub rel_rmse: f32,
}

/// Renders tests/data/`name`/scene.pbrt as it says and compares it with pbrt-v3's render of
/// it, tests/data/`name`/pbrt-v3.exr.
pub fn agreement_with_pbrt_v3(name: &str) -> Agreement {
    let dir = repo("tests/data").join(name);
    agreement(&dir.join("scene.pbrt"), &dir.join("pbrt-v3.exr")).unwrap()
}

/// Renders `scene` as it says and compares it with `reference`, an image of the same size;
/// the loader's error where the scene does not load.
pub fn agreement(scene: &Path, reference: &Path) -> Result<Agreement, String> {
    use parallax::render::film::Film;
    let loaded = parallax::scene::load(scene, Default::default()).map_err(|e| e.to_string())?;
    let ours = loaded.job().render(&indicatif::ProgressBar::hidden());
    let theirs = Film::read_exr(reference).expect("read the reference");
    assert_eq!(ours.resolution, theirs.resolution);
    let res = ours.resolution;
    let mean = |f: &Film, x0: u32, y0: u32, w: u32, h: u32| {
        let mut s = glam::Vec3::ZERO;
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                s += f.get(x, y);
            }
        }
        s / (w * h) as f32
    };
    let (a, b) = (
        mean(&ours, 0, 0, res.x, res.y),
        mean(&theirs, 0, 0, res.x, res.y),
    );
    let (bw, bh) = (res.x / 4, res.y / 4);
    let blocks = (0..16)
        .map(|i| {
            let (x, y) = ((i % 4) * bw, (i / 4) * bh);
            let (a, b) = (mean(&ours, x, y, bw, bh), mean(&theirs, x, y, bw, bh));
            // A block black in both agrees.
            if a == glam::Vec3::ZERO && b == glam::Vec3::ZERO {
                1.0
            } else {
                a.element_sum() / b.element_sum()
            }
        })
        .collect();
    let sq: f32 = (ours.pixels.iter().zip(&theirs.pixels))
        .map(|(p, q)| (*p - *q).length_squared())
        .sum();
    Ok(Agreement {
        channels: a / b,
        blocks,
        rel_rmse: (sq / (3 * ours.pixels.len()) as f32).sqrt() / (b.element_sum() / 3.0),
    })
}

impl Agreement {
    /// Asserts the means per channel within `mean_tol`, every block within `block_tol`, and
    /// the relative RMSE below `rmse_max`.
    pub fn check(&self, mean_tol: f32, block_tol: f32, rmse_max: f32) {
        for c in 0..3 {
            let r = self.channels[c];
            assert!((r - 1.0).abs() < mean_tol, "channel {c}: mean ratio {r}");
        }
        for (i, r) in self.blocks.iter().enumerate() {
            assert!(
                (r - 1.0).abs() < block_tol,
                "block ({}, {}): {r}",
                i % 4,
                i / 4
            );
        }
        assert!(self.rel_rmse < rmse_max, "relative RMSE {}", self.rel_rmse);
    }
}

/// Writes `text` as `dir/name`, renders it and expects a refusal that names the file and says
/// `expect`, with no image written.
pub fn assert_scene_refused(dir: &Path, name: &str, text: &str, expect: &str) {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let out = dir.join("refused.exr");
    let err = refused(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(
        err.contains(name) && err.contains(expect),
        "{name}: expected {expect:?} in {err}"
    );
    assert!(!out.exists(), "{name}: an image was written");
}

/// `n` film points scattered over a `res` film and 10 pixels beyond each edge.
pub fn scattered_films(n: usize, res: glam::Vec2) -> Vec<glam::Vec2> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n)
        .map(|_| {
            glam::Vec2::new(
                next() * (res.x + 20.0) - 10.0,
                next() * (res.y + 20.0) - 10.0,
            )
        })
        .collect()
}

/// Asserts that `cam`'s rays for `films` made in packets of every length 1-8 (a pixel's
/// last packet can be short) are its rays made one at a time, bit for bit; returns those.
pub fn assert_packets_are_single_rays(
    cam: &dyn parallax::render::camera::Camera,
    films: &[glam::Vec2],
    what: &str,
) -> Vec<Option<parallax::core::geometry::Ray>> {
    use parallax::render::sampler::CameraSample;
    let bits = |r: &Option<parallax::core::geometry::Ray>| {
        r.map(|r| {
            let (o, d) = (r.origin, r.dir);
            [o.x, o.y, o.z, d.x, d.y, d.z, r.t_max].map(f32::to_bits)
        })
    };
    let one: Vec<_> = (films.iter())
        .map(|&f| cam.generate_ray(&CameraSample::at(f)))
        .collect();
    for len in 1..=8 {
        let mut made = vec![None; films.len()];
        for (f, m) in films.chunks(len).zip(made.chunks_mut(len)) {
            let samples: Vec<_> = f.iter().map(|&f| CameraSample::at(f)).collect();
            let mut rays =
                vec![parallax::core::geometry::Ray::new(glam::Vec3::ZERO, glam::Vec3::Z); len];
            let mut lanes = vec![false; len];
            let n = samples.len();
            cam.generate_rays(&samples, &mut rays[..n], &mut lanes[..n]);
            for ((m, r), made) in m.iter_mut().zip(rays).zip(lanes) {
                *m = made.then_some(r);
            }
        }
        for (k, (a, b)) in one.iter().zip(&made).enumerate() {
            assert_eq!(bits(a), bits(b), "{what}, packets of {len}, sample {k}");
        }
    }
    one
}
