//! Log-log line plots as PNG, for the benchmark suite: axes with decade ticks labelled by a
//! built-in 3×5 digit font, one coloured polyline with square markers per series. Titles and
//! legends live in the markdown beside the plot, which names each series' colour.

use crate::error::{Error, Result};
use image::{Rgb, RgbImage};
use std::path::Path;

/// One series: its points (x, y > 0; others are left out) and colour.
pub struct Series {
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Line colour.
    pub color: [u8; 3],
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

const W: u32 = 640;
const H: u32 = 420;
const MARGIN: u32 = 48;

/// Draws `series` on log-log axes and writes the PNG to `path` (atomically).
pub fn log_log(series: &[Series], path: &Path) -> Result<()> {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(plottable)
        .collect();
    if pts.is_empty() {
        return Err(Error::msg(format!("{}: nothing to plot", path.display())));
    }
    let range = |f: fn(&(f64, f64)) -> f64| {
        let (min, max) = pts
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        let (lo, hi) = (min.log10().floor(), max.log10().ceil());
        (lo, if hi > lo { hi } else { lo + 1.0 })
    };
    let (xr, yr) = (range(|p| p.0), range(|p| p.1));
    let (x0, x1, y0, y1) = (MARGIN as f64, (W - 16) as f64, (H - MARGIN) as f64, 16.0);
    let to_px = |x: f64, y: f64| {
        let u = (x.log10() - xr.0) / (xr.1 - xr.0);
        let v = (y.log10() - yr.0) / (yr.1 - yr.0);
        (x0 + u * (x1 - x0), y0 + v * (y1 - y0))
    };
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let grey = Rgb([200, 200, 200]);
    let black = Rgb([0, 0, 0]);
    for e in xr.0 as i32..=xr.1 as i32 {
        let (px, _) = to_px(10f64.powi(e), 10f64.powi(yr.0 as i32));
        line(&mut img, (px, y0), (px, y1), grey);
        label(&mut img, e, px as i32 - 6, y0 as i32 + 6, black);
    }
    for e in yr.0 as i32..=yr.1 as i32 {
        let (_, py) = to_px(10f64.powi(xr.0 as i32), 10f64.powi(e));
        line(&mut img, (x0, py), (x1, py), grey);
        label(&mut img, e, 4, py as i32 - 3, black);
    }
    line(&mut img, (x0, y0), (x1, y0), black);
    line(&mut img, (x0, y0), (x0, y1), black);
    for s in series {
        let c = Rgb(s.color);
        let p: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(plottable)
            .map(|(x, y)| to_px(x, y))
            .collect();
        for w in p.windows(2) {
            line(&mut img, w[0], w[1], c);
        }
        for &(px, py) in &p {
            for dy in -2..=2 {
                for dx in -2..=2 {
                    put(&mut img, px as i32 + dx, py as i32 + dy, c);
                }
            }
        }
    }
    crate::film::write_atomically(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| Error::io(path, e))
    })
}

/// Points a log-log plot can show.
fn plottable(&(x, y): &(f64, f64)) -> bool {
    x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite()
}

fn put(img: &mut RgbImage, x: i32, y: i32, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: Rgb<u8>) {
    let steps = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as i32;
    for k in 0..=steps {
        let t = k as f64 / steps as f64;
        let x = a.0 + (b.0 - a.0) * t;
        let y = a.1 + (b.1 - a.1) * t;
        put(img, x.round() as i32, y.round() as i32, c);
    }
}

/// "1e<e>" in the 3×5 font, scaled 2×.
fn label(img: &mut RgbImage, e: i32, x: i32, y: i32, c: Rgb<u8>) {
    let text = format!("1e{e}");
    for (k, ch) in text.chars().enumerate() {
        let glyph = glyph(ch);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..3 {
                if bits & (0b100 >> col) != 0 {
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        put(
                            img,
                            x + k as i32 * 8 + col * 2 + dx,
                            y + row as i32 * 2 + dy,
                            c,
                        );
                    }
                }
            }
        }
    }
}

/// Rows of a 3×5 glyph, top first, high bit left.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b010, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        'e' => [0b000, 0b111, 0b111, 0b100, 0b111],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        _ => [0; 5],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_series_in_their_colours_inside_the_axes() {
        let dir = std::env::temp_dir().join(format!("parallax-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.png");
        let red = PALETTE[0].0;
        let s = Series {
            points: vec![(1.0, 1.0), (10.0, 0.1), (100.0, 0.01), (0.0, 5.0)],
            color: red,
        };
        log_log(&[s], &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (W, H));
        let reds = img.pixels().filter(|p| p.0 == red).count();
        assert!(reds > 100, "{reds} red pixels");
        // A straight line on log-log axes: the middle point sits halfway along it.
        let (mx, my) = (
            W as f64 / 2.0 + (MARGIN as f64 - 16.0) / 2.0,
            (H as f64) / 2.0,
        );
        let near = img
            .enumerate_pixels()
            .filter(|(x, y, p)| {
                p.0 == red && (*x as f64 - mx).abs() < 4.0 && (*y as f64 - my).abs() < 20.0
            })
            .count();
        assert!(near > 0, "no red near the centre");
        assert!(log_log(&[], &path).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
