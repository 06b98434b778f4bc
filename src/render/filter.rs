//! How samples become pixels, with pbrt-v3's semantics: its pixel filters (src/filters:
//! `box`, `gaussian`, `mitchell`, `sinc` (Lanczos-windowed) and `triangle`, each with a
//! radius per axis), and its film's clamp of bright samples and scale of every pixel.
//!
//! A sample at film position p counts in every pixel whose centre lies within the radius,
//! weighted by the filter at the offset, and a pixel is its weighted sum over its weights.
//! As pbrt-v3's film does, the weight is looked up in a 16 × 16 table of the filter over one
//! quadrant, at the table cell the offset falls in. The box of radius 0.5 (the default)
//! counts each sample in its own pixel alone: the film's plain per-pixel mean.

use crate::core::error::Result;
use crate::core::params::Params;
use crate::core::plugins::Registry;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Cells per axis of the filter table (pbrt-v3's filterTableWidth).
pub const TABLE_WIDTH: usize = 16;

/// A reconstruction filter: its radius and its table of weights.
#[derive(Clone, Debug, PartialEq)]
pub struct Filter {
    /// The filter's name, for messages.
    pub name: &'static str,
    /// Half-width per axis, in pixels.
    pub radius: Vec2,
    /// Weights at the centres of the 16 × 16 cells of [0, radius.x] × [0, radius.y], row by row.
    table: Vec<f32>,
}

impl Default for Filter {
    fn default() -> Self {
        Filter::tabulate("box", Vec2::splat(0.5), |_| 1.0)
    }
}

impl Filter {
    /// The filter `f` of radius `radius`, tabulated as pbrt-v3's film tabulates it.
    fn tabulate(name: &'static str, radius: Vec2, f: impl Fn(Vec2) -> f32) -> Self {
        let n = TABLE_WIDTH as f32;
        let table = (0..TABLE_WIDTH * TABLE_WIDTH)
            .map(|i| {
                let (x, y) = ((i % TABLE_WIDTH) as f32, (i / TABLE_WIDTH) as f32);
                f(Vec2::new(
                    (x + 0.5) / n * radius.x,
                    (y + 0.5) / n * radius.y,
                ))
            })
            .collect();
        Filter {
            name,
            radius,
            table,
        }
    }

    /// Whether it is the box of radius 0.5: each sample in its own pixel, equally weighted.
    pub fn is_pixel_box(&self) -> bool {
        self.name == "box" && self.radius == Vec2::splat(0.5)
    }

    /// Pixels beyond the image on each side whose samples reach into it (pbrt-v3's sample
    /// bounds): ⌈radius − 0.5⌉ per axis.
    pub fn margin(&self) -> glam::UVec2 {
        let m = (self.radius - 0.5).ceil().max(Vec2::ZERO);
        glam::UVec2::new(m.x as u32, m.y as u32)
    }

    /// The table cell index along one axis of a pixel at offset `d` from the sample (pbrt-v3's
    /// ⌊|d| / radius · 16⌋, at most 15).
    fn cell(d: f32, radius: f32) -> usize {
        let f = (d * (1.0 / radius) * TABLE_WIDTH as f32).abs();
        (f.floor() as usize).min(TABLE_WIDTH - 1)
    }

    /// Calls `add(x, y, weight)` for every pixel (x, y) within the radius of a sample at film
    /// position `p` (pixel (x, y) covers [x, x + 1) × [y, y + 1)), in pbrt-v3's bounds:
    /// ⌈p − 0.5 − r⌉ to ⌊p − 0.5 + r⌋ inclusive. Pixels may lie outside any image.
    pub fn splat(&self, p: Vec2, mut add: impl FnMut(i64, i64, f32)) {
        let d = p - 0.5;
        let (lo, hi) = ((d - self.radius).ceil(), (d + self.radius).floor());
        for y in lo.y as i64..=hi.y as i64 {
            let cy = Filter::cell(y as f32 - d.y, self.radius.y);
            for x in lo.x as i64..=hi.x as i64 {
                let cx = Filter::cell(x as f32 - d.x, self.radius.x);
                add(x, y, self.table[cy * TABLE_WIDTH + cx]);
            }
        }
    }
}

/// pbrt-v3's film beyond its size: the filter, a sample's largest luminance (brighter samples
/// are scaled down to it) and the scale of every pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Reconstruction {
    /// The pixel filter.
    pub filter: Filter,
    /// pbrt-v3's `maxsampleluminance` (infinite: no clamp).
    pub max_sample_luminance: f32,
    /// pbrt-v3's film `scale`.
    pub scale: f32,
}

impl Default for Reconstruction {
    fn default() -> Self {
        Reconstruction {
            filter: Filter::default(),
            max_sample_luminance: f32::INFINITY,
            scale: 1.0,
        }
    }
}

impl Reconstruction {
    /// Whether each pixel is just its samples' mean (the default).
    pub fn is_plain(&self) -> bool {
        self.filter.is_pixel_box()
            && self.max_sample_luminance == f32::INFINITY
            && self.scale == 1.0
    }

    /// A sample's radiance after the clamp: scaled down to the largest luminance where
    /// brighter (pbrt-v3's FilmTile::AddSample, with its RGB luminance weights).
    pub fn clamped(&self, l: Vec3) -> Vec3 {
        let y = l.dot(Vec3::new(0.212671, 0.715160, 0.072169));
        match y > self.max_sample_luminance {
            true => l * (self.max_sample_luminance / y),
            false => l,
        }
    }
}

/// A filter constructor as registered below.
pub type FilterConstructor = fn(&Params) -> Result<Filter>;

/// The filter types accepted in `film.filter.type`, pbrt-v3's names and defaults.
pub const FILTERS: Registry<FilterConstructor> = Registry {
    kind: "filter",
    entries: &[
        ("box", box_filter),
        ("gaussian", gaussian),
        ("mitchell", mitchell),
        ("sinc", sinc),
        ("triangle", triangle),
    ],
    aliases: &[],
};

/// `radius`: one number for both axes or [x, y], positive (pbrt's xwidth and ywidth).
fn radius(p: &Params, default: f32) -> Result<Vec2> {
    let r = match p.get("radius") {
        Some(serde_json::Value::Array(_)) => Vec2::from(p.size("radius", None)?),
        _ => Vec2::splat(p.positive_f32("radius", default)?),
    };
    match r.is_finite() {
        true => Ok(r),
        false => Err(p.error("radius", format!("must be finite, found {r}"))),
    }
}

fn box_filter(p: &Params) -> Result<Filter> {
    Ok(Filter::tabulate("box", radius(p, 0.5)?, |_| 1.0))
}

/// pbrt-v3's GaussianFilter: e^(−α d²) less its value at the radius, per axis.
fn gaussian(p: &Params) -> Result<Filter> {
    let r = radius(p, 2.0)?;
    let alpha = p.f32("alpha", 2.0)?;
    let g = |d: f32, r: f32| ((-alpha * d * d).exp() - (-alpha * r * r).exp()).max(0.0);
    Ok(Filter::tabulate("gaussian", r, |v| {
        g(v.x, r.x) * g(v.y, r.y)
    }))
}

/// pbrt-v3's MitchellFilter (Mitchell and Netravali's cubic, `b` and `c` default 1/3).
fn mitchell(p: &Params) -> Result<Filter> {
    let r = radius(p, 2.0)?;
    let (b, c) = (p.f32("b", 1.0 / 3.0)?, p.f32("c", 1.0 / 3.0)?);
    let m = move |x: f32| {
        let x = (2.0 * x).abs();
        let v = if x > 1.0 {
            (-b - 6.0 * c) * x * x * x
                + (6.0 * b + 30.0 * c) * x * x
                + (-12.0 * b - 48.0 * c) * x
                + (8.0 * b + 24.0 * c)
        } else {
            (12.0 - 9.0 * b - 6.0 * c) * x * x * x
                + (-18.0 + 12.0 * b + 6.0 * c) * x * x
                + (6.0 - 2.0 * b)
        };
        v * (1.0 / 6.0)
    };
    Ok(Filter::tabulate("mitchell", r, |v| {
        m(v.x / r.x) * m(v.y / r.y)
    }))
}

/// pbrt-v3's LanczosSincFilter: sinc windowed by sinc(x / τ) (`tau` default 3).
fn sinc(p: &Params) -> Result<Filter> {
    let r = radius(p, 4.0)?;
    let tau = p.f32("tau", 3.0)?;
    let sinc = |x: f32| {
        let x = x.abs();
        if x < 1e-5 {
            1.0
        } else {
            (PI * x).sin() / (PI * x)
        }
    };
    let windowed = move |x: f32, r: f32| match x.abs() > r {
        true => 0.0,
        false => sinc(x) * sinc(x / tau),
    };
    Ok(Filter::tabulate("sinc", r, |v| {
        windowed(v.x, r.x) * windowed(v.y, r.y)
    }))
}

/// pbrt-v3's TriangleFilter: (r − |x|) per axis.
fn triangle(p: &Params) -> Result<Filter> {
    let r = radius(p, 2.0)?;
    Ok(Filter::tabulate("triangle", r, |v| {
        (r.x - v.x.abs()).max(0.0) * (r.y - v.y.abs()).max(0.0)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filter(v: serde_json::Value) -> Filter {
        let p = Params::new(&v, "film.filter").unwrap();
        let (_, create) = p.plugin(&FILTERS).unwrap();
        let f = create(&p).unwrap();
        p.finish().unwrap();
        f
    }

    /// The default box counts a sample in its own pixel alone (one inside the pixel) and a
    /// sample on a pixel corner in the four pixels that share it, as pbrt-v3's bounds do.
    #[test]
    fn the_default_box_keeps_a_sample_in_its_pixel() {
        let f = Filter::default();
        assert!(f.is_pixel_box());
        assert_eq!(f.margin(), glam::UVec2::ZERO);
        let mut hits = Vec::new();
        f.splat(Vec2::new(3.25, 7.9), |x, y, w| hits.push((x, y, w)));
        assert_eq!(hits, vec![(3, 7, 1.0)]);
        hits.clear();
        f.splat(Vec2::new(3.0, 7.0), |x, y, w| hits.push((x, y, w)));
        assert_eq!(hits.len(), 4);
    }

    /// pbrt-v3's closed forms at the table's cell centres, and the pixels a sample reaches.
    #[test]
    fn filters_tabulate_pbrt_v3s_formulas() {
        let g = filter(serde_json::json!({"type": "gaussian"}));
        let at = |f: &Filter, cx: usize, cy: usize| f.table[cy * TABLE_WIDTH + cx];
        let c = |i: usize, r: f32| (i as f32 + 0.5) / 16.0 * r;
        let gauss = |d: f32| (-2.0 * d * d).exp() - (-8.0f32).exp();
        assert!((at(&g, 3, 9) - gauss(c(3, 2.0)) * gauss(c(9, 2.0))).abs() < 1e-6);
        assert_eq!(g.margin(), glam::UVec2::new(2, 2));
        let t = filter(serde_json::json!({"type": "triangle", "radius": [1, 3]}));
        assert!((at(&t, 15, 0) - (1.0 - c(15, 1.0)) * (3.0 - c(0, 3.0))).abs() < 1e-6);
        let m = filter(serde_json::json!({"type": "mitchell"}));
        // Mitchell-Netravali with b = c = 1/3 below |2x| = 1: (7|2x|³ − 12|2x|² + 16/3) / 6.
        let inner = |x: f32| {
            let x = (2.0 * x).abs();
            (7.0 * x * x * x - 12.0 * x * x + 16.0 / 3.0) / 6.0
        };
        let x = c(2, 2.0) / 2.0;
        assert!((at(&m, 2, 2) - inner(x) * inner(x)).abs() < 1e-5);
        assert!(at(&m, 15, 0) < 0.0, "its negative lobe");
        let s = filter(serde_json::json!({"type": "sinc", "radius": 2, "tau": 2}));
        let x = c(10, 2.0);
        let sinc = |x: f32| (PI * x).sin() / (PI * x);
        assert!(
            (at(&s, 10, 0) - sinc(x) * sinc(x / 2.0) * sinc(c(0, 2.0)) * sinc(c(0, 2.0) / 2.0))
                .abs()
                < 1e-6
        );
        // A sample at (10.5, 10.5) reaches the 5 × 5 pixels 8..=12 of a radius-2 filter.
        let mut n = 0;
        g.splat(Vec2::new(10.5, 10.5), |x, y, _| {
            assert!((8..=12).contains(&x) && (8..=12).contains(&y));
            n += 1;
        });
        assert_eq!(n, 25);
    }
}
