//! `parallax bench pipeline`: the main job end to end. `parallax reproduce` runs in a child
//! process into a fresh folder (so no film comes from the cache); its wall time, its peak
//! resident memory and the stage times its reports record are set beside the time the
//! authors' own code needs for the same work on this machine kind.

use crate::core::error::{Error, Result};
use crate::display::report::Report;
use glam::UVec2;
use std::path::Path;
use std::time::Instant;

/// Seconds the authors' code takes for the reproduction's work (ground truth 169 s,
/// projector images 71 s, 100 iterations 597 s, perceived images at 9 scored iterations
/// 9 × 155 s) on a 2-core machine of the kind this project is measured on.
pub const AUTHORS_SECONDS: f64 = 2230.0;

/// What one run measured.
pub struct Measured {
    /// Wall time of the whole child process.
    pub wall_s: f64,
    /// Peak resident memory of the child, KiB.
    pub peak_kb: u64,
    /// (stage, seconds) from the run's reports.
    pub stages: Vec<(String, f64)>,
}

/// Runs `exe reproduce` at `resolution` into `dir` (which must not exist yet).
pub fn measure(
    exe: &Path,
    dir: &Path,
    resolution: UVec2,
    threads: Option<usize>,
) -> Result<Measured> {
    if dir.exists() {
        return Err(Error::io(
            dir,
            "exists; the pipeline bench needs a fresh folder",
        ));
    }
    let mut cmd = std::process::Command::new(exe);
    cmd.arg("reproduce")
        .arg("-o")
        .arg(dir)
        .args([
            "--resolution",
            &format!("{}x{}", resolution.x, resolution.y),
        ])
        .arg("--quiet");
    if let Some(t) = threads {
        cmd.args(["--threads", &t.to_string()]);
    }
    let t = Instant::now();
    let out = cmd
        .output()
        .map_err(|e| Error::msg(format!("bench pipeline: {e}")))?;
    let wall_s = t.elapsed().as_secs_f64();
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(Error::msg(format!(
            "bench pipeline: reproduce failed: {err}"
        )));
    }
    let paper = Report::read(dir)?;
    let second = Report::read(&dir.join("second"))?;
    let at = |r: &Report, k: &str| r.timings_s.get(k).copied().unwrap_or(f64::NAN);
    // Both solvers share one optimize-and-score pass, whose time both reports give.
    let both = format!(
        "optimize and score (`{}` and `{}`, one pass)",
        paper.solver, second.solver
    );
    let stages = vec![
        ("projector images".into(), at(&paper, "render_projectors")),
        ("ground truth".into(), at(&paper, "render_gt")),
        (both, at(&paper, "optimize")),
    ];
    Ok(Measured {
        wall_s,
        peak_kb: children_peak_kb(),
        stages,
    })
}

/// The largest peak resident memory of any child this process has waited for, KiB.
fn children_peak_kb() -> u64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let ok = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) } == 0;
    if ok {
        usage.ru_maxrss.max(0) as u64
    } else {
        0
    }
}

/// The measurement as a Markdown section.
pub fn markdown(m: &Measured, resolution: UVec2) -> String {
    let mut md = format!(
        "\n## The main job: `parallax reproduce` at {}×{}\n\n| stage | s |\n|---|---|\n",
        resolution.x, resolution.y
    );
    for (stage, s) in &m.stages {
        md += &format!("| {stage} | {s:.1} |\n");
    }
    md += &format!(
        "| **whole process** | **{:.1}** |\n\nPeak resident memory {:.2} GB.",
        m.wall_s,
        m.peak_kb as f64 / 1024.0 / 1024.0,
    );
    md += &if resolution == UVec2::new(800, 600) {
        format!(
            " The authors' code needs about {AUTHORS_SECONDS:.0} s for the same work: {:.1}× \
             as long.\n",
            AUTHORS_SECONDS / m.wall_s
        )
    } else {
        format!(" (The authors' {AUTHORS_SECONDS:.0} s are for 800×600.)\n")
    };
    md
}
