//! The `parallax` command line.

use clap::{Args, Parser, Subcommand};
use glam::UVec2;
use parallax::scene::{self, LoadOptions};
use parallax::{progress, render, Error, Result};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "parallax",
    version,
    about = "A physically based renderer for light field displays"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Options every subcommand takes.
#[derive(Args, Clone, Copy)]
struct Common {
    /// Worker threads (default: all cores). Output does not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    /// No progress bar or summary.
    #[arg(long, short, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Render a JSON scene to an EXR (linear) or PNG (sRGB) image.
    Render {
        /// The scene file.
        scene: PathBuf,
        /// Output image, .exr or .png (default: the scene's film.output, else SCENE_STEM.exr).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Samples per pixel, replacing the scene's sampler.spp.
        #[arg(long)]
        spp: Option<u32>,
        /// Resolution WxH, replacing the scene's film.resolution.
        #[arg(long, value_parser = parse_resolution)]
        resolution: Option<UVec2>,
        #[command(flatten)]
        common: Common,
    },
    /// Benchmarks; each prints what it measured and how.
    Bench {
        #[command(subcommand)]
        which: BenchCommand,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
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
}

fn parse_resolution(s: &str) -> std::result::Result<UVec2, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or("expected WxH, e.g. 800x600")?;
    let w: u32 = w.trim().parse().map_err(|_| format!("bad width \"{w}\""))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height \"{h}\""))?;
    if w == 0 || h == 0 {
        return Err("width and height must be > 0".into());
    }
    Ok(UVec2::new(w, h))
}

fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(Error::msg("--threads must be > 0"));
        }
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| Error::msg(format!("cannot start threads: {e}")))?;
    Ok(pool.install(f))
}

fn run_render(
    scene_path: &Path,
    output: Option<PathBuf>,
    opts: LoadOptions,
    common: Common,
) -> Result<()> {
    let start = Instant::now();
    let scene = scene::load(scene_path, opts)?;
    let out = output.or_else(|| scene.output.clone()).unwrap_or_else(|| {
        PathBuf::from(scene_path.file_stem().unwrap_or_default()).with_extension("exr")
    });
    parallax::film::Format::from_path(&out)?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let loaded = start.elapsed();
    let bar = progress::bar(render::tile_count(scene.resolution), "render", common.quiet);
    let film = with_threads(common.threads, || scene.job().render(&bar))?;
    bar.finish_and_clear();
    film.save(&out)?;
    if film.dropped_samples > 0 {
        eprintln!(
            "warning: {} non-finite samples replaced by black",
            film.dropped_samples
        );
    }
    if !common.quiet {
        eprintln!(
            "{}: {}×{}, {} spp, {} primitives; load {:.2}s, render {:.2}s",
            out.display(),
            scene.resolution.x,
            scene.resolution.y,
            scene.sampler.samples_per_pixel(),
            scene.world.primitive_count(),
            loaded.as_secs_f64(),
            (start.elapsed() - loaded).as_secs_f64()
        );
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
        parallax::film::Format::from_path(out)?;
    }
    if spp == 0 {
        return Err(Error::msg("--spp must be > 0"));
    }
    parallax::film::check_fits(resolution, "--resolution")?;
    let bar = progress::bar(
        render::tile_count(resolution) * repeats as u64,
        "bench",
        common.quiet,
    );
    let threads = common.threads.unwrap_or_else(rayon::current_num_threads);
    let r = with_threads(common.threads, || {
        parallax::bench::run(resolution, spp, repeats, &bar)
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
    if let Some(out) = output {
        r.film.save(&out)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render {
            scene,
            output,
            spp,
            resolution,
            common,
        } => run_render(&scene, output, LoadOptions { spp, resolution }, common),
        Command::Bench {
            which:
                BenchCommand::Render {
                    resolution,
                    spp,
                    repeats,
                    output,
                    common,
                },
        } => run_bench_render(resolution, spp, repeats, output, common),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
