//! pbrt-v3's spectra as RGB, as its RGBSpectrum::FromSampled makes them: a sampled spectrum
//! (a `spectrum` parameter's λ/value pairs, or an .spd file of them) or a blackbody
//! (`blackbody` [T scale …], normalized to a peak of 1) is integrated against the CIE
//! colour-matching functions at 1 nm and taken from XYZ to linear sRGB primaries.

use super::cie::CIE_XYZ;
use std::path::Path;

/// ∫ȳ over the table, as pbrt-v3 normalizes by it.
const CIE_Y_INTEGRAL: f64 = 106.856895;

/// pbrt-v3's XYZ → RGB matrix (rows).
const XYZ_TO_RGB: [[f64; 3]; 3] = [
    [3.240479, -1.537150, -0.498535],
    [-0.969256, 1.875991, 0.041556],
    [0.055648, -0.204043, 1.057311],
];

/// The RGB of a spectrum given at wavelengths `lambda` (nm, any order) by `values`, linearly
/// interpolated between samples and held constant beyond the ends (pbrt-v3's
/// InterpolateSpectrumSamples).
pub(super) fn from_sampled(lambda: &[f64], values: &[f64]) -> [f64; 3] {
    let mut pairs: Vec<(f64, f64)> = lambda.iter().copied().zip(values.iter().copied()).collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let at = |l: f64| {
        let (first, last) = (pairs[0], pairs[pairs.len() - 1]);
        if l <= first.0 {
            return first.1;
        }
        if l >= last.0 {
            return last.1;
        }
        let i = pairs.partition_point(|p| p.0 <= l) - 1;
        let ((l0, v0), (l1, v1)) = (pairs[i], pairs[i + 1]);
        let t = (l - l0) / (l1 - l0);
        (1.0 - t) * v0 + t * v1
    };
    to_rgb(|i| at(360.0 + i as f64))
}

/// ∫ s·(x̄, ȳ, z̄) over the 471 samples, scaled as pbrt-v3 scales it, then to RGB.
fn to_rgb(s: impl Fn(usize) -> f64) -> [f64; 3] {
    let mut xyz = [0.0; 3];
    for (i, cmf) in CIE_XYZ.iter().enumerate() {
        let v = s(i);
        for c in 0..3 {
            xyz[c] += v * cmf[c] as f64;
        }
    }
    let n = CIE_XYZ.len() as f64;
    let scale = (830.0 - 360.0) / (CIE_Y_INTEGRAL * n);
    XYZ_TO_RGB.map(|row| scale * (row[0] * xyz[0] + row[1] * xyz[1] + row[2] * xyz[2]))
}

/// Planck's law: the radiance of a blackbody at `t` kelvin and wavelength `nm`.
fn planck(nm: f64, t: f64) -> f64 {
    const C: f64 = 299792458.0;
    const H: f64 = 6.62606957e-34;
    const KB: f64 = 1.3806488e-23;
    let l = nm * 1e-9;
    (2.0 * H * C * C) / (l.powi(5) * ((H * C / (l * KB * t)).exp() - 1.0))
}

/// The RGB of a blackbody at `t` kelvin normalized to 1 at its peak (Wien's law), as
/// pbrt-v3's `blackbody` parameters are; black for t <= 0.
pub(super) fn blackbody(t: f64) -> [f64; 3] {
    if t <= 0.0 {
        return [0.0; 3];
    }
    let peak = planck(2.8977721e-3 / t * 1e9, t);
    to_rgb(|i| planck(360.0 + i as f64, t) / peak)
}

/// An .spd file's λ/value pairs (numbers separated by white space; `#` starts a comment).
pub(super) fn read_spd(path: &Path) -> Result<(Vec<f64>, Vec<f64>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut nums = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("");
        for w in line.split_whitespace() {
            let x: f64 = w
                .parse()
                .map_err(|_| format!("{}: \"{w}\" is not a number", path.display()))?;
            nums.push(x);
        }
    }
    if nums.len() < 2 || nums.len() % 2 != 0 {
        return Err(format!(
            "{}: expected wavelength/value pairs, found {} numbers",
            path.display(),
            nums.len()
        ));
    }
    Ok(nums.chunks_exact(2).map(|p| (p[0], p[1])).unzip())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_spectrum_is_grey_and_white_balanced_near_equal_energy() {
        // Equal energy (illuminant E) has X = Y = Z: its RGB is the matrix's row sums times
        // Y, and Y is pbrt-v3's 470/471 (its scale divides the 471 samples' sum by 471 × ∫ȳ
        // and multiplies by the 470 nm span).
        let y = 470.0 / 471.0;
        let [r, g, b] = from_sampled(&[300.0, 900.0], &[1.0, 1.0]);
        let want = [1.204794 * y, 0.948291 * y, 0.908916 * y];
        for (got, want) in [r, g, b].into_iter().zip(want) {
            assert!((got - want).abs() < 1e-3, "{r} {g} {b}");
        }
        let lum = 0.212671 * r + 0.715160 * g + 0.072169 * b;
        assert!((lum - y).abs() < 1e-4, "{lum}");
    }

    #[test]
    fn blackbodies_are_warm_when_cool_and_blue_when_hot() {
        let warm = blackbody(2700.0);
        let hot = blackbody(10000.0);
        assert!(warm[0] > warm[1] && warm[1] > warm[2], "{warm:?}");
        assert!(hot[2] > hot[0], "{hot:?}");
        assert_eq!(blackbody(0.0), [0.0; 3]);
        // Normalized to a peak of 1: the visible band of a 6500 K body is near its peak.
        let d65ish = blackbody(6500.0);
        assert!(d65ish.iter().all(|&c| c > 0.5 && c < 1.5), "{d65ish:?}");
    }
}
