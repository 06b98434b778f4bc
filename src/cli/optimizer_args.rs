//! The optimizer stage's options, shared by `display` and `optimize`.

use super::skips::{Skip, SkipArgs};
use clap::Args;
use parallax::display::pipeline;
use parallax::{Error, Result};

/// Options of the optimizer stage.
#[derive(Args, Clone)]
pub struct OptimizerArgs {
    /// Iterations of the solver (>= 1).
    #[arg(long, default_value_t = 100)]
    pub iterations: u32,
    /// Solver: paper (the authors' iteration), pgs, exact, or fast (= the recommended one).
    #[arg(long, default_value = "fast")]
    pub solver: String,
    /// Iterations at which metrics are reported.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3,5,10,20,50,100")]
    pub snapshots: Vec<u32>,
    /// Iterations whose projector images are written, besides 0 and the last.
    #[arg(long, value_delimiter = ',')]
    pub save: Vec<u32>,
    /// SSIM variant: wang (Wang et al. 2004, as scikit-image) or opencv (the authors').
    #[arg(long, default_value = "wang")]
    pub ssim: String,
    /// Projector weights below this are dropped from each viewer's row.
    #[arg(long, default_value_t = 1e-5)]
    pub threshold: f64,
    /// KKT tolerance at which early-stopping solvers stop.
    #[arg(long, default_value_t = 1e-7)]
    pub tolerance: f64,
    /// Stop each pixel channel once its objective is certified within this fraction of its
    /// optimum (fast only; 0: off, run to --tolerance).
    #[arg(long, default_value_t = 0.0)]
    pub gap: f64,
    /// Also score viewers halfway between the training viewers (display renders their ground
    /// truth; optimize reuses it when the run has it).
    #[arg(long)]
    pub holdout: bool,
    /// Pixels whose ground truth is the same for every viewer take their closed-form optimum
    /// without a solve: on or off (default: on for every solver but paper).
    #[arg(long, value_parser = parse_on_off)]
    pub skip_uniform: Option<bool>,
}

pub fn parse_on_off(s: &str) -> std::result::Result<bool, String> {
    match s {
        "on" => Ok(true),
        "off" => Ok(false),
        o => Err(format!("\"{o}\": expected on or off")),
    }
}

impl OptimizerArgs {
    pub fn to_options(&self, skips: &SkipArgs) -> Result<pipeline::RunOptions> {
        if self.iterations == 0 {
            return Err(Error::msg("--iterations must be >= 1"));
        }
        parallax::optimizer::solver(
            &self.solver,
            &parallax::optimizer::SolverOptions {
                tolerance: self.tolerance,
                gap: self.gap,
                skip_fixed_points: skips.on(Skip::FixedPoints),
            },
        )?;
        let ssim = parallax::render::metrics::SsimVariant::parse(&self.ssim)
            .map_err(|m| Error::msg(format!("--ssim: {m}")))?;
        if !(0.0..1.0).contains(&self.threshold) {
            return Err(Error::msg("--threshold must be in [0, 1)"));
        }
        if self.tolerance.is_nan() || self.tolerance <= 0.0 {
            return Err(Error::msg("--tolerance must be > 0"));
        }
        if !(0.0..1.0).contains(&self.gap) {
            return Err(Error::msg("--gap must be in [0, 1)"));
        }
        let name = parallax::optimizer::resolve_name(&self.solver);
        if self.gap > 0.0 && name != parallax::optimizer::FAST {
            return Err(Error::msg(format!(
                "--gap: solver \"{name}\" has no gap stop (only {} = fast has)",
                parallax::optimizer::FAST
            )));
        }
        Ok(pipeline::RunOptions {
            initial: pipeline::Initial::Ray,
            stage: parallax::optimizer::stage::StageOptions {
                solver: self.solver.clone(),
                iterations: self.iterations,
                snapshots: self.snapshots.clone(),
                assembly: parallax::optimizer::AssembleOptions {
                    threshold: self.threshold,
                    weight_band: skips.on(Skip::WeightBand),
                },
                tolerance: self.tolerance,
                gap: self.gap,
                skip_uniform: self.skip_uniform,
                skip_repeated: skips.on(Skip::RepeatedChannels),
                skip_fixed_points: skips.on(Skip::FixedPoints),
                ..Default::default()
            },
            save: self.save.clone(),
            ssim,
            holdout: self.holdout,
            film_cache: skips.on(Skip::FilmCache),
        })
    }
}
