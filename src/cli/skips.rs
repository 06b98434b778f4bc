//! `--no-skip`: the work-saving skips a command can switch off, each listed only by the
//! commands that have it.

use clap::builder::TypedValueParser as _;
use clap::{Args, ValueEnum};

/// Work-saving skips, each exact (it changes no output) and switchable so that it can be
/// measured.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Skip {
    /// No shadow ray toward a light sample that cannot contribute (renderer).
    ShadowRays,
    /// No specular lobes in a scene without specular materials (renderer).
    Specular,
    /// No BVH for a scene without primitives (renderer).
    EmptyBvh,
    /// A pixel's camera rays traverse the BVH together, each node fetched once for the
    /// packet (renderer, on CPUs with AVX2).
    Packets,
    /// The sampler's film and first light draws are computed once for all of a display run's
    /// films, not once per film (display).
    SampleTable,
    /// B holds only the band of projectors with a kept weight (optimizer).
    WeightBand,
    /// A channel whose problem and starts repeat an earlier channel's at the same pixel reuses
    /// its iterates (optimizer).
    RepeatedChannels,
    /// `paper` stops computing once a step changes nothing, and reports that point for the
    /// remaining iterations (optimizer).
    FixedPoints,
    /// Films whose inputs have not changed are read back instead of rendered (display).
    FilmCache,
}

/// The skips a command turns off.
#[derive(Clone, Default)]
pub struct SkipArgs {
    pub no_skip: Vec<Skip>,
}

/// `--no-skip` for a command that has the skips `allowed`: its help and its errors list only
/// those names.
pub fn skip_parser(allowed: &'static [Skip]) -> impl clap::builder::TypedValueParser<Value = Skip> {
    let names = allowed
        .iter()
        .map(|s| s.to_possible_value().expect("not hidden"));
    clap::builder::PossibleValuesParser::new(names)
        .map(|name| Skip::from_str(&name, false).expect("one of the listed names"))
}

/// A command's `--no-skip` option over the skips in `$allowed`.
macro_rules! skip_option {
    ($name:ident, $allowed:expr) => {
        #[derive(Args, Clone, Default)]
        pub struct $name {
            /// Skips to switch off, comma-separated, to measure what they save.
            #[arg(long = "no-skip", value_delimiter = ',', value_parser = skip_parser(&$allowed))]
            pub no_skip: Vec<Skip>,
        }

        impl From<$name> for SkipArgs {
            fn from(a: $name) -> SkipArgs {
                SkipArgs { no_skip: a.no_skip }
            }
        }
    };
}

skip_option!(RenderSkipOption, RENDER_SKIPS);

skip_option!(DisplaySkipOption, DISPLAY_SKIPS);

skip_option!(OptimizeSkipOption, OPTIMIZE_SKIPS);

impl SkipArgs {
    pub fn on(&self, skip: Skip) -> bool {
        !self.no_skip.contains(&skip)
    }

    pub fn render(&self) -> parallax::scene::RenderSkips {
        parallax::scene::RenderSkips {
            shadow_rays: self.on(Skip::ShadowRays),
            specular: self.on(Skip::Specular),
            empty_bvh: self.on(Skip::EmptyBvh),
            packets: self.on(Skip::Packets),
            sample_table: self.on(Skip::SampleTable),
        }
    }
}

/// The renderer's skips (`render`, `compare`).
pub const RENDER_SKIPS: [Skip; 4] = [
    Skip::ShadowRays,
    Skip::Specular,
    Skip::EmptyBvh,
    Skip::Packets,
];

/// The optimizer's skips (`optimize`).
pub const OPTIMIZE_SKIPS: [Skip; 3] = [Skip::WeightBand, Skip::RepeatedChannels, Skip::FixedPoints];

/// Every skip (`display` renders, optimizes and caches films).
pub const DISPLAY_SKIPS: [Skip; 9] = [
    Skip::ShadowRays,
    Skip::Specular,
    Skip::EmptyBvh,
    Skip::Packets,
    Skip::SampleTable,
    Skip::WeightBand,
    Skip::RepeatedChannels,
    Skip::FixedPoints,
    Skip::FilmCache,
];
