//! `parallax viewer`: a self-contained HTML page that simulates a display run in the browser.
//!
//! The page (viewer.html, its script and shader inline) computes eqs. 3-5 per pixel in a
//! WebGL2 fragment shader from the run's projector images, for a viewer anywhere in front of
//! the screen. The images go beside it, one script file per saved iteration and one per
//! ground-truth view (`<page>_files/`): half floats (IEEE binary16, RGB, rows top to bottom),
//! zlib-compressed and base64-encoded inside a call `parallaxData(name, text)`, so that the
//! page opened from disk (file://, where browsers refuse `fetch`) can load them by `<script>`.
//! The run's report.json is copied into the page as it is; the page checks it and shows what
//! is wrong with it instead of a blank canvas.

use crate::core::error::{Error, Result};
use crate::display::report::Report;
use crate::render::film::Film;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The page template; `/*REPORT*/`, `/*MANIFEST*/` are replaced.
const TEMPLATE: &str = include_str!("viewer.html");

/// What [`write_viewer`] wrote.
pub struct ViewerFiles {
    /// The page.
    pub page: PathBuf,
    /// The folder of its image scripts.
    pub data: PathBuf,
    /// Number of image scripts.
    pub scripts: usize,
}

/// Writes the viewer page of the display run in `dir` to `page` (default `dir/viewer.html`)
/// and its image scripts beside it, advancing `progress` once per image script.
pub fn write_viewer(
    dir: &Path,
    page: Option<&Path>,
    progress: &indicatif::ProgressBar,
) -> Result<ViewerFiles> {
    let report_path = dir.join("report.json");
    let report_text =
        std::fs::read_to_string(&report_path).map_err(|e| Error::io(&report_path, e))?;
    let report = Report::read(dir)?;
    report
        .display
        .to_display()
        .map_err(|e| e.in_file(&report_path))?;
    let page = page.map_or_else(|| dir.join("viewer.html"), Path::to_path_buf);
    crate::render::output::check_file(&page)?;
    let data = data_folder(&page);
    std::fs::create_dir_all(&data).map_err(|e| Error::io(&data, e))?;
    let data_name = data
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();

    let mut iterations: Vec<u32> = report
        .files
        .projectors
        .keys()
        .filter_map(|k| k.parse().ok())
        .collect();
    iterations.sort_unstable();
    progress.set_length((iterations.len() + report.files.gt.len()) as u64);
    let mut scripts = 0;
    for &it in &iterations {
        let films = report.load_films(dir, &report.files.projectors[&it.to_string()])?;
        let name = format!("projectors_{it:03}");
        write_script(&data, &name, &films)?;
        scripts += 1;
        progress.inc(1);
    }
    for (k, file) in report.files.gt.iter().enumerate() {
        let film = report.load_films(dir, std::slice::from_ref(file))?;
        write_script(&data, &format!("gt_{k:03}"), &film)?;
        scripts += 1;
        progress.inc(1);
    }
    let manifest = serde_json::json!({
        "data": data_name,
        "iterations": iterations,
        "ground_truth": report.files.gt.len(),
    });
    let html = TEMPLATE
        .replace("/*REPORT*/", &script_safe(&report_text))
        .replace("/*MANIFEST*/", &manifest.to_string());
    crate::core::files::write_text(&page, &html)?;
    Ok(ViewerFiles {
        page,
        data,
        scripts,
    })
}

/// `viewer.html` → `viewer_files` beside it.
pub fn data_folder(page: &Path) -> PathBuf {
    let stem = page
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "viewer".into());
    page.with_file_name(format!("{stem}_files"))
}

/// Text that cannot end the `<script>` element it is placed in.
fn script_safe(text: &str) -> String {
    text.replace("</", "<\\/")
}

/// Writes `data/name.js`: the films' pixels as half floats, film after film.
fn write_script(data: &Path, name: &str, films: &[Film]) -> Result<()> {
    let mut bytes = Vec::with_capacity(films.iter().map(|f| f.pixels.len() * 6).sum());
    for film in films {
        for p in &film.pixels {
            for c in p.to_array() {
                bytes.extend_from_slice(&f16_bits(c).to_le_bytes());
            }
        }
    }
    let packed = miniz_oxide::deflate::compress_to_vec_zlib(&bytes, 6);
    let mut js = String::with_capacity(packed.len() * 4 / 3 + 64);
    let _ = write!(js, "parallaxData(\"{name}\", \"");
    base64(&packed, &mut js);
    js.push_str("\");\n");
    crate::core::files::write_text(&data.join(format!("{name}.js")), &js)
}

/// IEEE binary16 bits of `x`, rounded to nearest, ties to even (infinity above 65504).
pub fn f16_bits(x: f32) -> u16 {
    let b = x.to_bits();
    let sign = ((b >> 16) & 0x8000) as u16;
    let exp = ((b >> 23) & 0xff) as i32;
    let man = b & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    // Keep `shift` low bits of the significand (with its leading 1 where normal) and round.
    let (m, shift, base) = if e <= 0 {
        if e < -10 {
            return sign;
        }
        (man | 0x80_0000, (14 - e) as u32, 0)
    } else {
        (man, 13, (e as u32) << 10)
    };
    let kept = m >> shift;
    let rest = m & ((1 << shift) - 1);
    let half = 1 << (shift - 1);
    let round_up = rest > half || (rest == half && kept & 1 == 1);
    // A carry out of the significand steps the exponent, as it should (up to infinity).
    sign | (base + kept + round_up as u32) as u16
}

fn base64(bytes: &[u8], out: &mut String) {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ABC[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_round_to_nearest_even() {
        let cases: [(f32, u16); 14] = [
            (0.0, 0x0000),
            (-0.0, 0x8000),
            (1.0, 0x3c00),
            (0.5, 0x3800),
            (-2.0, 0xc000),
            (65504.0, 0x7bff),
            (65520.0, 0x7c00),
            (1e6, 0x7c00),
            (0.1, 0x2e66),
            (1.0 / 3.0, 0x3555),
            (6.1035156e-5, 0x0400),
            (5.9604645e-8, 0x0001),
            (2.0e-8, 0x0000),
            (f32::INFINITY, 0x7c00),
        ];
        for (x, bits) in cases {
            assert_eq!(f16_bits(x), bits, "{x}");
        }
        assert_eq!(f16_bits(f32::NAN) & 0x7c00, 0x7c00);
        assert_ne!(f16_bits(f32::NAN) & 0x3ff, 0);
        // 1 + 2^-11 is halfway between 1 and 1 + 2^-10: ties to even (1).
        assert_eq!(f16_bits(1.0 + 2f32.powi(-11)), 0x3c00);
        assert_eq!(f16_bits(1.0 + 3.0 * 2f32.powi(-11)), 0x3c02);
        // Every half float comes back as itself.
        for h in 0u16..0x7c00 {
            assert_eq!(f16_bits(half_to_f32(h)), h);
        }
    }

    fn half_to_f32(h: u16) -> f32 {
        let e = (h >> 10) & 0x1f;
        let m = (h & 0x3ff) as f32;
        match e {
            0 => m * 2f32.powi(-24),
            _ => (1.0 + m / 1024.0) * 2f32.powi(e as i32 - 15),
        }
    }

    #[test]
    fn base64_matches_the_standard_alphabet() {
        for (input, expected) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foobar", "Zm9vYmFy"),
        ] {
            let mut s = String::new();
            base64(input.as_bytes(), &mut s);
            assert_eq!(s, expected);
        }
    }
}
