//! The display pipeline in shards (`--stage render|optimize|merge --shard K/N`) against the
//! single-machine run, and the merge's refusals.

mod common;

use common::{agree, images, parallax, refused, repo, report};
use std::path::Path;

/// The run every test shards: the shipped display scene, small, with held-out viewers (a
/// second score set) and a saved middle snapshot; an option in `extra` replaces its default.
fn args(out: &Path, extra: &[&str]) -> Vec<String> {
    let scene = repo("scenes/display_paper.json");
    let mut a: Vec<String> = [
        "display",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    let defaults = [
        ("--resolution", "40x26"),
        ("--spp", "1"),
        ("--iterations", "3"),
        ("--save", "1"),
    ];
    for (flag, value) in defaults {
        if !extra.contains(&flag) {
            a.extend([flag.to_string(), value.to_string()]);
        }
    }
    a.extend(["--holdout", "--quiet"].map(String::from));
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn run(out: &Path, extra: &[&str]) {
    let a = args(out, extra);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = parallax(&a);
    assert!(
        o.status.success(),
        "{a:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn refuse(out: &Path, extra: &[&str]) -> String {
    let a = args(out, extra);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    refused(&a)
}

/// Runs the three stages with `n` shards into `out`, optimize shards in reverse order.
fn sharded(out: &Path, n: u32) {
    for k in 0..n {
        run(out, &["--stage", "render", "--shard", &format!("{k}/{n}")]);
    }
    for k in (0..n).rev() {
        run(
            out,
            &["--stage", "optimize", "--shard", &format!("{k}/{n}")],
        );
    }
    run(out, &["--stage", "merge"]);
}

#[test]
fn sharded_runs_equal_the_single_machine_run() {
    let dir = tempfile::tempdir().unwrap();
    let single = dir.path().join("single");
    run(&single, &[]);
    let (want_images, want) = (images(&single), report(&single));
    // 42 projectors at two snapshots and the start, 101 + 100 views, 3 previews.
    assert_eq!(want_images.len(), 41 * 3 + 101 + 100 + 3);
    for n in [1, 2, 3] {
        let out = dir.path().join(format!("n{n}"));
        sharded(&out, n);
        let got = images(&out);
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            want_images.keys().collect::<Vec<_>>()
        );
        for (path, bytes) in &want_images {
            assert!(got[path] == *bytes, "N = {n}: {path} differs");
        }
        // One band is the whole image, summed in the same order: the same numbers.
        let rel = if n == 1 { 0.0 } else { 1e-12 };
        let compared = agree(&want, &report(&out), rel, "report");
        assert!(compared > 100, "{compared} numbers compared");
    }
}

#[test]
fn stages_refuse_missing_stale_or_mixed_shards() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let err = refuse(&out, &["--stage", "optimize", "--shard", "0/2"]);
    assert!(err.contains("projectors/iter_000/proj_000.exr"), "{err}");
    assert!(err.contains("render stage"), "{err}");
    let err = refuse(&out, &["--stage", "merge"]);
    assert!(err.contains("no optimize shards"), "{err}");
    sharded(&out, 2);

    // Films rendered with other settings are not this run's.
    let err = refuse(
        &out,
        &["--stage", "optimize", "--shard", "0/2", "--spp", "2"],
    );
    assert!(
        err.contains("not rendered by this program from this scene"),
        "{err}"
    );

    // A band from other optimizer options.
    run(
        &out,
        &["--stage", "optimize", "--shard", "1/2", "--iterations", "2"],
    );
    let err = refuse(&out, &["--stage", "merge"]);
    assert!(err.contains("optimize_1_of_2.bin"), "{err}");
    assert!(
        err.contains("another program version, scene or optimizer options"),
        "{err}"
    );

    // A missing band.
    std::fs::remove_file(out.join("shards/optimize_1_of_2.bin")).unwrap();
    let err = refuse(&out, &["--stage", "merge"]);
    assert!(
        err.contains("shard 1/2 of the optimize stage is missing"),
        "{err}"
    );

    // Bands of two splits.
    run(&out, &["--stage", "optimize", "--shard", "1/2"]);
    run(&out, &["--stage", "optimize", "--shard", "0/3"]);
    let err = refuse(&out, &["--stage", "merge"]);
    assert!(err.contains("split 2, 3 ways"), "{err}");
    std::fs::remove_file(out.join("shards/optimize_0_of_3.bin")).unwrap();
    run(&out, &["--stage", "merge"]);

    // A truncated band.
    let band = out.join("shards/optimize_0_of_2.bin");
    let bytes = std::fs::read(&band).unwrap();
    std::fs::write(&band, &bytes[..bytes.len() / 2]).unwrap();
    let err = refuse(&out, &["--stage", "merge"]);
    assert!(err.contains("truncated"), "{err}");

    for (extra, want) in [
        (&["--shard", "0/2"][..], "needs --stage"),
        (&["--stage", "merge", "--shard", "0/2"], "without --shard"),
        (&["--stage", "render", "--shard", "2/2"], "0 <= K < N"),
    ] {
        let a = args(&out, extra);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = parallax(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(want),
            "{extra:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}
