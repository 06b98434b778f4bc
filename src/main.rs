//! The `parallax` command line: parses the command and hands it to its file in `cli/`.

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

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

#[derive(Subcommand)]
enum Command {
    /// Render a scene (JSON, or pbrt-v3 .pbrt) to an EXR (linear) or PNG (sRGB) image.
    Render(cli::render::RenderArgs),
    /// Render a display scene's ground-truth views and initial projector images, simulate
    /// what every viewer perceives, and write DIR/report.json.
    Display(cli::display::DisplayArgs),
    /// Run the optimizer stage again on films a `display` run rendered, without re-rendering.
    Optimize(cli::optimize::OptimizeArgs),
    /// What a viewer anywhere in front of the screen perceives from a display run's images.
    Simulate(cli::simulate::SimulateArgs),
    /// Display design sweep: one display run per combination of the varied parameters.
    Sweep(cli::sweep::SweepArgs),
    /// Write a self-contained HTML page that simulates a display run in the browser.
    Viewer(cli::viewer::ViewerArgs),
    /// The pinhole view and the perceived display view from one position, side by side, with
    /// their difference and MSE/PSNR per channel.
    Compare(cli::compare::CompareArgs),
    /// The paper's experiment on its own scene: Table I beside the paper's, for the `paper`
    /// solver and for a second solver on the same films.
    Reproduce(cli::reproduce::ReproduceArgs),
    /// Convert a pbrt-v3 scene to the equivalent JSON scene (meshes inline).
    Import(cli::import::ImportArgs),
    /// Benchmarks: with no subcommand, the whole suite (plots and bench.md under -o DIR);
    /// each subcommand prints what it measured and how.
    #[command(args_conflicts_with_subcommands = true)]
    Bench(cli::bench::BenchArgs),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Render(a) => a.run(),
        Command::Display(a) => a.run(),
        Command::Optimize(a) => a.run(),
        Command::Simulate(a) => a.run(),
        Command::Sweep(a) => a.run(),
        Command::Viewer(a) => a.run(),
        Command::Compare(a) => a.run(),
        Command::Reproduce(a) => a.run(),
        Command::Import(a) => a.run(),
        Command::Bench(a) => a.run(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
