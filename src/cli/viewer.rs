//! `parallax viewer`: the browser page that simulates a display run.

use super::common::Common;
use clap::Args;
use parallax::tools::viewer::write_viewer;
use parallax::Result;
use std::path::PathBuf;

/// Write a self-contained HTML page that simulates a display run in the browser (WebGL2): a
/// viewer anywhere in front of the screen, any saved iteration, the ground truth beside it.
#[derive(Args)]
pub struct ViewerArgs {
    /// A folder written by `parallax display` (or `reproduce`).
    pub dir: PathBuf,
    /// The page to write [default: DIR/viewer.html]; its images go to a folder beside it
    /// (viewer_files/ for viewer.html).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub common: Common,
}

impl ViewerArgs {
    /// Runs the command.
    pub fn run(self) -> Result<()> {
        let bar = parallax::tools::progress::bar(0, "viewer images", self.common.quiet);
        let files = write_viewer(&self.dir, self.output.as_deref(), &bar)?;
        bar.finish_and_clear();
        if !self.common.quiet {
            eprintln!(
                "{}: open it in a browser with WebGL2 ({} image scripts in {})",
                files.page.display(),
                files.scripts,
                files.data.display()
            );
        }
        Ok(())
    }
}
