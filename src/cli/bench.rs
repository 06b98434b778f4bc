//! `parallax bench`: the benchmark suite, and its single benchmarks as subcommands.

use super::common::{parse_resolution, with_threads, Common};
use super::run_dir::{load_run, Run};
use clap::{Args, Subcommand};
use glam::UVec2;
use parallax::tools::progress;
use parallax::{render, Error, Result};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub which: Option<BenchCommand>,
    /// Reduced sizes: the suite in a few minutes.
    #[arg(long)]
    pub quick: bool,
    /// Output folder of the suite.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub common: Common,
}

#[derive(Subcommand)]
pub enum BenchCommand {
    /// One point of the suite's scaling benchmark (run by the suite in a child process):
    /// prints "seconds peak_kb".
    #[command(hide = true)]
    ScalePoint {
        /// Projectors.
        #[arg(long)]
        projectors: usize,
        /// Resolution WxH.
        #[arg(long, value_parser = parse_resolution)]
        resolution: UVec2,
    },
    /// Whitted render of a ~100k-triangle scene laid out like the paper's killeroo scene.
    Render {
        /// Resolution WxH.
        #[arg(long, value_parser = parse_resolution, default_value = "800x600")]
        resolution: UVec2,
        /// Samples per pixel (Halton).
        #[arg(long, default_value_t = 8)]
        spp: u32,
        /// Renders to time; the best is reported.
        #[arg(long, default_value_t = 3)]
        repeats: u32,
        /// Save the rendered image here (.exr or .png).
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[command(flatten)]
        common: Common,
    },
    /// The main job end to end: `parallax reproduce` in a child process into a fresh
    /// folder, its stage times, wall time and peak memory against the authors' 2,230 s.
    Pipeline {
        /// The folder to run in (must not exist).
        #[arg(short, long)]
        output: PathBuf,
        /// Resolution WxH (the paper: 800x600).
        #[arg(long, value_parser = parse_resolution, default_value = "800x600")]
        resolution: UVec2,
        #[command(flatten)]
        common: Common,
    },
    /// The time to write EXR films with the films' own writer and with each of exr's lossless
    /// compressions, and their sizes.
    Exr {
        /// EXR films to write (for example a display run's gt/view_*.exr).
        #[arg(required = true)]
        films: Vec<PathBuf>,
        /// Rounds over the films per compression; the best is reported.
        #[arg(long, default_value_t = 3)]
        rounds: u32,
    },
    /// MSE and SSIM of random images against a random reference, row by row as the
    /// optimizer stage scores a viewer's snapshots: milliseconds per image, one thread.
    Metrics {
        /// Resolution WxH (the paper: 800x600).
        #[arg(long, value_parser = parse_resolution, default_value = "800x600")]
        resolution: UVec2,
        /// Images scored together (a run's snapshots).
        #[arg(long, default_value_t = 9)]
        images: usize,
        /// Times to score them; the best is reported.
        #[arg(long, default_value_t = 5)]
        repeats: u32,
    },
    /// One projector film's display-camera rays for a display scene, one at a time and in
    /// the render's packets of 8: nanoseconds per ray, one thread.
    Cameras {
        /// A scene file with a display block (for example scenes/display_paper.json).
        scene: PathBuf,
        /// The projector whose camera makes the rays [default: the middle one].
        #[arg(long)]
        projector: Option<usize>,
        /// Samples per pixel.
        #[arg(long, default_value_t = 8)]
        spp: u32,
        /// Rounds each way; the best is reported.
        #[arg(long, default_value_t = 5)]
        repeats: u32,
    },
    /// ε = (L − L*)/L* against wall time for every solver, on a display run's films.
    Optimize {
        /// A folder written by `parallax display`.
        dir: PathBuf,
        /// Pixels sampled (whole rows, evenly strided).
        #[arg(long, default_value_t = 20000)]
        pixels: usize,
        /// Iteration counts measured.
        #[arg(long, value_delimiter = ',', default_value = "1,2,3,5,10,20,50,100")]
        iterations: Vec<u32>,
        #[command(flatten)]
        common: Common,
    },
}

impl BenchArgs {
    /// Runs the suite, or the benchmark named.
    pub fn run(self) -> Result<()> {
        match self.which {
            None => run_suite(self.quick, self.output, self.common),
            Some(BenchCommand::ScalePoint {
                projectors,
                resolution,
            }) => parallax::tools::suite::scale_point_here(projectors, resolution),
            Some(BenchCommand::Render {
                resolution,
                spp,
                repeats,
                output,
                common,
            }) => run_bench_render(resolution, spp, repeats, output, common),
            Some(BenchCommand::Pipeline {
                output,
                resolution,
                common,
            }) => {
                let exe = std::env::current_exe().map_err(|e| Error::msg(format!("bench: {e}")))?;
                use parallax::tools::pipeline_bench;
                let m = pipeline_bench::measure(&exe, &output, resolution, common.threads)?;
                println!("{}", pipeline_bench::markdown(&m, resolution));
                Ok(())
            }
            Some(BenchCommand::Exr { films, rounds }) => {
                use parallax::tools::exr_bench;
                let rows = exr_bench::measure(&films, rounds)?;
                println!("{}", exr_bench::markdown(&rows, films.len()));
                Ok(())
            }
            Some(BenchCommand::Metrics {
                resolution,
                images,
                repeats,
            }) => run_bench_metrics(resolution, images, repeats),
            Some(BenchCommand::Cameras {
                scene,
                projector,
                spp,
                repeats,
            }) => run_bench_cameras(&scene, projector, spp, repeats),
            Some(BenchCommand::Optimize {
                dir,
                pixels,
                iterations,
                common,
            }) => run_bench_optimize(&dir, pixels, &iterations, common),
        }
    }
}

fn run_suite(quick: bool, output: Option<PathBuf>, common: Common) -> Result<()> {
    let out = output.ok_or_else(|| Error::msg("bench: -o DIR is required for the suite"))?;
    let exe = std::env::current_exe().map_err(|e| Error::msg(format!("bench: {e}")))?;
    let bar = progress::bar(5, "bench", common.quiet);
    with_threads(common.threads, || {
        parallax::tools::suite::run(quick, &out, &exe, &bar)
    })??;
    bar.finish_and_clear();
    if !common.quiet {
        eprintln!("{}", out.join("bench.md").display());
    }
    Ok(())
}

fn run_bench_render(
    resolution: UVec2,
    spp: u32,
    repeats: u32,
    output: Option<PathBuf>,
    common: Common,
) -> Result<()> {
    if let Some(out) = &output {
        parallax::render::output::check_image(out)?;
    }
    if spp == 0 {
        return Err(Error::msg("--spp must be > 0"));
    }
    parallax::render::film::check_fits(resolution, "--resolution")?;
    let bar = progress::bar(
        render::tile_count(resolution) * repeats as u64,
        "bench",
        common.quiet,
    );
    let threads = common.threads.unwrap_or_else(rayon::current_num_threads);
    let r = with_threads(common.threads, || {
        parallax::tools::bench::run(resolution, spp, repeats, &bar)
    })?;
    bar.finish_and_clear();
    println!("| triangles | resolution | spp | threads | build s | render s | camera rays/s |");
    println!("|---|---|---|---|---|---|---|");
    println!(
        "| {} | {}x{} | {spp} | {threads} | {:.3} | {:.3} | {:.2} M |",
        r.triangles,
        resolution.x,
        resolution.y,
        r.build_s,
        r.render_s,
        r.camera_rays_per_s / 1e6
    );
    let q = r.rates;
    println!(
        "\nBVH queries alone: {} camera rays (nearest hit) at {:.2} M/s, {} shadow rays from \
         their hits (any hit) at {:.2} M/s.",
        q.camera_rays,
        q.camera_per_s / 1e6,
        q.shadow_rays,
        q.shadow_per_s / 1e6
    );
    if let Some(out) = output {
        r.film.save(&out)?;
    }
    Ok(())
}

fn run_bench_metrics(resolution: UVec2, images: usize, repeats: u32) -> Result<()> {
    parallax::render::film::check_fits(resolution, "--resolution")?;
    if resolution.x < 11 || resolution.y < 11 || images == 0 || repeats == 0 {
        return Err(Error::msg(
            "bench metrics: --resolution must be at least 11x11, --images and --repeats at least 1",
        ));
    }
    let t = parallax::tools::metrics_bench::measure(resolution, images, repeats);
    println!(
        "{images} images of {}x{} scored together: {:.2} ms per image (best of {repeats}; SSIM of the first {:.4})",
        resolution.x, resolution.y, t.ms_per_image, t.ssim
    );
    Ok(())
}

fn run_bench_cameras(scene: &Path, projector: Option<usize>, spp: u32, repeats: u32) -> Result<()> {
    let loaded = parallax::scene::load(scene, parallax::scene::LoadOptions::default())?;
    let d = loaded.display.ok_or_else(|| {
        Error::msg(format!(
            "bench cameras: {}: the scene has no `display` block",
            scene.display()
        ))
    })?;
    let count = d.projector_count();
    let p = projector.unwrap_or(count / 2);
    if p >= count || spp == 0 || repeats == 0 {
        return Err(Error::msg(format!(
            "bench cameras: --projector must be below the display's {count}, --spp and --repeats at least 1"
        )));
    }
    let t = parallax::tools::camera_bench::measure(&d, p, spp, repeats)?;
    println!(
        "{} rays of projector {p} (of {count}), one thread: {:.1} ns per ray one at a time, \
         {:.1} ns per ray in packets of 8 (best of {repeats}; the same rays)",
        t.rays, t.one_ns, t.packet_ns
    );
    Ok(())
}

fn run_bench_optimize(dir: &Path, pixels: usize, iterations: &[u32], common: Common) -> Result<()> {
    use parallax::tools::optimizer_bench as bench;
    let Run {
        display: d,
        gts,
        initial,
        ..
    } = load_run(dir, None)?;
    let threads = common.threads.unwrap_or_else(rayon::current_num_threads);
    with_threads(common.threads, || -> Result<()> {
        let s = bench::sample(&d, &gts, &initial, pixels, Default::default());
        println!(
            "{} sampled pixels of {}×{}, {} projectors, {} viewers, {threads} threads; assembly {:.3}s, exact solve {:.3}s",
            s.len(), d.screen.resolution.x, d.screen.resolution.y, d.projectors.len(), d.viewers.len(), s.assembly_s, s.exact_s
        );
        println!(
            "{} of {} pixel channels have the same ground truth for every viewer.",
            s.uniform_count(),
            3 * s.len()
        );
        println!("\n| solver | skips | iterations | seconds | ε |\n|---|---|---|---|---|");
        let points = bench::measure_all(&s, iterations)?;
        for p in &points {
            println!(
                "| {} | {} | {} | {:.4} | {} |",
                bench::run_label(&p.solver, p.gap),
                p.skips.label(),
                p.iterations,
                p.seconds,
                bench::epsilon_text(p.epsilon)
            );
        }
        for (fast_skips, paper_skips) in bench::SPEED_UPS {
            match bench::speed_up(&points, fast_skips, paper_skips) {
                Some((paper, fast)) => println!(
                    "\n{}: {:.1}×",
                    bench::speed_up_text(paper, fast),
                    paper.seconds / fast.seconds
                ),
                None => println!(
                    "\n(no speed-up of `fast` (skips: {}) over `paper` (skips: {}): 100 paper \
                     iterations not measured or `fast` never reached ε ≤ 1e-3)",
                    fast_skips.label(),
                    paper_skips.label()
                ),
            }
        }
        Ok(())
    })?
}
