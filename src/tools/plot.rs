//! Pictures with words on them, drawn with plotters' bitmap backend: log-log plots for the
//! benchmark suite (title, axis titles, legend) and image strips with a caption under each
//! image (the display's previews). Text is DejaVu Sans, shipped in assets/fonts/ (its
//! licence beside it), so a plot looks the same on every machine.

use crate::core::error::{Error, Result};
use crate::render::film::{srgb8, Film};
use plotters::prelude::*;
use std::path::Path;

/// One series: its name in the legend, its points (x, y > 0; others are left out) and colour.
pub struct Series {
    /// Name in the legend.
    pub name: String,
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Line and marker colour, sRGB.
    pub color: [u8; 3],
}

/// What a plot says about itself.
pub struct Axes<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// Title of the x axis.
    pub x: &'a str,
    /// Title of the y axis.
    pub y: &'a str,
}

/// Colours of the series, in order, with the names the markdown uses for them.
pub const PALETTE: [([u8; 3], &str); 6] = [
    ([214, 39, 40], "red"),
    ([31, 119, 180], "blue"),
    ([44, 160, 44], "green"),
    ([255, 127, 14], "orange"),
    ([148, 103, 189], "purple"),
    ([23, 190, 207], "cyan"),
];

/// Plot size in pixels.
pub const SIZE: (u32, u32) = (720, 480);

const FONT: &str = "sans-serif";

/// Registers the shipped font with plotters, once per process.
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        // The font is ours and known to parse (tested); a failure leaves text undrawn.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, bytes);
    });
}

fn plottable(&(x, y): &(f64, f64)) -> bool {
    x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite()
}

/// The decades [10^lo, 10^hi] around values.
fn decades(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (min, max) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (lo, hi) = (min.log10().floor(), max.log10().ceil());
    let hi = if hi > lo { hi } else { lo + 1.0 };
    (10f64.powf(lo), 10f64.powf(hi))
}

/// A tick label: "1e-3" style for powers of ten, "2e-3" for the ticks between.
fn tick(v: &f64) -> String {
    let s = format!("{v:e}");
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{e}", m.trim_end_matches(".0")),
        None => s,
    }
}

fn draw_error(path: &Path) -> impl Fn(String) -> Error + '_ {
    move |e| Error::io(path, format!("drawing: {e}"))
}

/// Draws `series` on log-log axes and writes the PNG to `path` (atomically).
pub fn log_log(axes: &Axes, series: &[Series], path: &Path) -> Result<()> {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(plottable)
        .collect();
    if pts.is_empty() {
        return Err(Error::msg(format!("{}: nothing to plot", path.display())));
    }
    register_font();
    let (x0, x1) = decades(pts.iter().map(|p| p.0));
    let (y0, y1) = decades(pts.iter().map(|p| p.1));
    let mut rgb = vec![255u8; (SIZE.0 * SIZE.1 * 3) as usize];
    let err = draw_error(path);
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        let mut chart = ChartBuilder::on(&root)
            .caption(axes.title, (FONT, 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(72)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(axes.x)
            .y_desc(axes.y)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 15))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        for s in series {
            let color = RGBColor(s.color[0], s.color[1], s.color[2]);
            let points: Vec<(f64, f64)> = s.points.iter().copied().filter(plottable).collect();
            chart
                .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
                .map_err(|e| err(e.to_string()))?
                .label(s.name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(|e| err(e.to_string()))?;
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_png(path, &rgb, SIZE)
}

/// Height of the caption row under each image of [`captioned_strip`]: two lines.
pub const CAPTION_HEIGHT: u32 = 34;

/// A font size at which every line of `caption` fits in `width` pixels (at most 14 px; a
/// DejaVu Sans character is about 0.6 of the size wide).
fn caption_size(caption: &str, width: u32) -> f64 {
    let chars = caption
        .lines()
        .map(|l| l.chars().count())
        .max()
        .unwrap_or(1)
        .max(1);
    (width.saturating_sub(6) as f64 / (0.6 * chars as f64)).clamp(6.0, 14.0)
}

/// The films side by side (sRGB-encoded), each with its caption (up to two lines, split at
/// `\n`) in a row under it, written to `path` as PNG (atomically).
pub fn captioned_strip(images: &[(&Film, String)], path: &Path) -> Result<()> {
    register_font();
    let w: u32 = images
        .iter()
        .map(|(f, _)| f.resolution.x)
        .sum::<u32>()
        .max(1);
    let h = images
        .iter()
        .map(|(f, _)| f.resolution.y)
        .max()
        .unwrap_or(0)
        + CAPTION_HEIGHT;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    let mut x0 = 0;
    for (film, _) in images {
        for y in 0..film.resolution.y {
            for x in 0..film.resolution.x {
                let p = film.get(x, y);
                let at = ((y * w + x0 + x) * 3) as usize;
                rgb[at..at + 3].copy_from_slice(&[srgb8(p.x), srgb8(p.y), srgb8(p.z)]);
            }
        }
        x0 += film.resolution.x;
    }
    let err = draw_error(path);
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        let mut x0 = 0i32;
        for (film, caption) in images {
            let size = caption_size(caption, film.resolution.x);
            let style = TextStyle::from((FONT, size)).color(&BLACK);
            for (k, line) in caption.lines().take(2).enumerate() {
                let y = h - CAPTION_HEIGHT + 2 + k as u32 * (CAPTION_HEIGHT / 2);
                root.draw(&Text::new(line, (x0 + 3, y as i32), style.clone()))
                    .map_err(|e| err(e.to_string()))?;
            }
            x0 += film.resolution.x as i32;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_png(path, &rgb, (w, h))
}

fn write_png(path: &Path, rgb: &[u8], (w, h): (u32, u32)) -> Result<()> {
    crate::core::files::write_atomically(path, |tmp| {
        image::save_buffer_with_format(
            tmp,
            rgb,
            w,
            h,
            image::ExtendedColorType::Rgb8,
            image::ImageFormat::Png,
        )
        .map_err(|e| Error::io(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A path in the system's temporary folder, unique to this process and `name`.
    fn temp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("parallax-plot-{}-{name}", std::process::id()))
    }

    #[test]
    fn plots_series_in_their_colours_with_text() {
        let path = temp("p.png");
        let red = PALETTE[0].0;
        let s = Series {
            name: "a series".into(),
            points: vec![(1.0, 1.0), (10.0, 0.1), (100.0, 0.01), (0.0, 5.0)],
            color: red,
        };
        let axes = Axes {
            title: "A title",
            x: "seconds",
            y: "error",
        };
        log_log(&axes, &[s], &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), SIZE);
        let reds = img.pixels().filter(|p| p.0 == red).count();
        assert!(reds > 100, "{reds} red pixels");
        // Text is drawn: anti-aliased grey pixels (neither white nor a series colour) in the
        // title band at the top and the x-axis title band at the bottom.
        let grey_in = |rows: std::ops::Range<u32>| {
            rows.flat_map(|y| (0..SIZE.0).map(move |x| (x, y)))
                .filter(|&(x, y)| {
                    let p = img.get_pixel(x, y).0;
                    p[0] == p[1] && p[1] == p[2] && p[0] < 200
                })
                .count()
        };
        assert!(grey_in(0..30) > 50, "a title");
        assert!(grey_in(SIZE.1 - 24..SIZE.1) > 30, "an x-axis title");
        assert!(log_log(&axes, &[], &path).is_err());
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn tick_labels_keep_the_exponent() {
        assert_eq!(tick(&1.0), "1e0");
        assert_eq!(tick(&0.001), "1e-3");
        assert_eq!(tick(&2000.0), "2e3");
    }

    #[test]
    fn captions_go_under_their_images() {
        let path = temp("c.png");
        let mut a = Film::new(glam::UVec2::new(120, 40));
        a.pixels.fill(glam::Vec3::ONE);
        let b = Film::new(glam::UVec2::new(100, 30));
        captioned_strip(&[(&a, "viewer 0".into()), (&b, "viewer 1".into())], &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (220, 40 + CAPTION_HEIGHT));
        // The images are where they were put, the captions below them are dark text on white.
        assert_eq!(img.get_pixel(10, 10).0, [255, 255, 255]);
        assert_eq!(img.get_pixel(130, 10).0, [0, 0, 0]);
        let dark = |x0: u32, x1: u32| {
            (x0..x1)
                .flat_map(|x| (40..40 + CAPTION_HEIGHT).map(move |y| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x, y).0[0] < 128)
                .count()
        };
        assert!(dark(0, 120) > 20 && dark(120, 220) > 20);
        std::fs::remove_file(&path).unwrap();
    }
}
