//! The films' EXR encoder: one part of f32 B, G, R scan lines in increasing order, compressed
//! 16 lines a block with OpenEXR's ZIP method, and text attributes for tags.
//!
//! The `exr` crate (which reads our films) writes this layout too, but deflates at level 4.
//! Writing rendered films with level 1 takes 2.7 times less time for files 6% larger
//! (`parallax bench exr`, docs/performance.md), and a run writes hundreds of films.

use glam::{UVec2, Vec3};

/// Scan lines per block of OpenEXR's ZIP compression (`ZIP_COMPRESSION`).
const LINES_PER_BLOCK: usize = 16;

/// The header's code of `ZIP_COMPRESSION`.
const ZIP_COMPRESSION: u8 = 3;

/// miniz's fastest level: its greedy matcher.
const DEFLATE_LEVEL: u8 = 1;

/// Channel names in the header's order (alphabetical, as OpenEXR requires) and the index of
/// each in a pixel.
const CHANNELS: [(&str, usize); 3] = [("B", 2), ("G", 1), ("R", 0)];

/// Longest attribute name a file without OpenEXR's long-names flag may hold.
const MAX_NAME: usize = 31;

/// The EXR file of `pixels` (row-major, `resolution`), with each `(name, value)` of `tags` as
/// a text attribute. An error names what cannot be written: an empty image, or a tag name
/// that is not 1-31 ASCII characters, or a value that is not ASCII.
pub fn encode(
    resolution: UVec2,
    pixels: &[Vec3],
    tags: &[(&str, &str)],
) -> Result<Vec<u8>, String> {
    let (w, h) = (resolution.x as usize, resolution.y as usize);
    // Sizes in the file are i32: the rows, and a block's bytes.
    let block_bytes = w.checked_mul(3 * 4 * LINES_PER_BLOCK);
    let fits = |v: usize| i32::try_from(v).is_ok();
    if w == 0 || h == 0 || !fits(h) || !block_bytes.is_some_and(fits) {
        return Err(format!("cannot write a {w}×{h} image as EXR"));
    }
    assert_eq!(pixels.len(), w * h, "pixels do not match the resolution");
    let mut out = header(resolution, tags)?;
    let blocks: Vec<Vec<u8>> = (0..h)
        .step_by(LINES_PER_BLOCK)
        .map(|y0| block(pixels, w, y0..(y0 + LINES_PER_BLOCK).min(h)))
        .collect();
    // The offset table: where each block starts in the file.
    let mut at = (out.len() + 8 * blocks.len()) as u64;
    for b in &blocks {
        out.extend_from_slice(&at.to_le_bytes());
        at += (8 + b.len()) as u64;
    }
    for (b, y0) in blocks.iter().zip((0..h).step_by(LINES_PER_BLOCK)) {
        out.extend_from_slice(&(y0 as i32).to_le_bytes());
        out.extend_from_slice(&(b.len() as i32).to_le_bytes());
        out.extend_from_slice(b);
    }
    Ok(out)
}

/// The magic number, the version word (2: single part, scan lines, short names) and the
/// attributes, ending in the empty name.
fn header(resolution: UVec2, tags: &[(&str, &str)]) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(512);
    out.extend_from_slice(&20000630u32.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    let mut channels = Vec::new();
    for (name, _) in CHANNELS {
        channels.extend_from_slice(name.as_bytes());
        channels.push(0);
        // FLOAT samples, not perceptually linear, 3 reserved bytes, sampled every pixel.
        channels.extend_from_slice(&2i32.to_le_bytes());
        channels.extend_from_slice(&[0; 4]);
        channels.extend_from_slice(&1i32.to_le_bytes());
        channels.extend_from_slice(&1i32.to_le_bytes());
    }
    channels.push(0);
    let window: Vec<u8> = [0, 0, resolution.x as i32 - 1, resolution.y as i32 - 1]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    attribute(&mut out, "channels", "chlist", &channels);
    attribute(&mut out, "compression", "compression", &[ZIP_COMPRESSION]);
    attribute(&mut out, "dataWindow", "box2i", &window);
    attribute(&mut out, "displayWindow", "box2i", &window);
    attribute(&mut out, "lineOrder", "lineOrder", &[0]);
    attribute(&mut out, "pixelAspectRatio", "float", &1f32.to_le_bytes());
    attribute(&mut out, "screenWindowCenter", "v2f", &[0; 8]);
    attribute(&mut out, "screenWindowWidth", "float", &1f32.to_le_bytes());
    for (name, value) in tags {
        let name_ok =
            (1..=MAX_NAME).contains(&name.len()) && name.bytes().all(|b| b.is_ascii_graphic());
        if !name_ok {
            return Err(format!("tag name {name:?} is not 1-31 ASCII characters"));
        }
        if !value.is_ascii() {
            return Err(format!("tag {name} is not ASCII"));
        }
        attribute(&mut out, name, "string", value.as_bytes());
    }
    out.push(0);
    Ok(out)
}

/// One attribute: its name, its type's name, its size and its bytes.
fn attribute(out: &mut Vec<u8>, name: &str, kind: &str, value: &[u8]) {
    for s in [name, kind] {
        out.extend_from_slice(s.as_bytes());
        out.push(0);
    }
    out.extend_from_slice(&(value.len() as i32).to_le_bytes());
    out.extend_from_slice(value);
}

/// The stored bytes of the scan lines `lines`: each line's channels one after another,
/// little-endian, through OpenEXR's ZIP predictor and deflate; the raw bytes instead where
/// that is not smaller, as OpenEXR readers expect.
fn block(pixels: &[Vec3], w: usize, lines: std::ops::Range<usize>) -> Vec<u8> {
    let mut raw = vec![0u8; lines.len() * 3 * w * 4];
    let mut lines_out = raw.chunks_exact_mut(3 * w * 4);
    for y in lines {
        let row = &pixels[y * w..(y + 1) * w];
        let line = lines_out.next().expect("one line of bytes per scan line");
        for ((_, ch), out) in CHANNELS.iter().zip(line.chunks_exact_mut(w * 4)) {
            for (bytes, p) in out.chunks_exact_mut(4).zip(row) {
                bytes.copy_from_slice(&p[*ch].to_le_bytes());
            }
        }
    }
    let packed = miniz_oxide::deflate::compress_to_vec_zlib(&predicted(&raw), DEFLATE_LEVEL);
    if packed.len() < raw.len() {
        packed
    } else {
        raw
    }
}

/// OpenEXR's ZIP predictor: the even bytes, then the odd ones, each byte then replaced by its
/// difference from the one before, plus 128 (mod 256).
fn predicted(raw: &[u8]) -> Vec<u8> {
    let half = raw.len().div_ceil(2);
    let mut split = vec![0u8; raw.len()];
    let (even, odd) = split.split_at_mut(half);
    let pairs = raw.chunks_exact(2);
    if let [last] = pairs.remainder() {
        even[half - 1] = *last;
    }
    for ((e, o), pair) in even.iter_mut().zip(odd.iter_mut()).zip(pairs) {
        (*e, *o) = (pair[0], pair[1]);
    }
    let mut out = Vec::with_capacity(split.len());
    out.extend(split.first());
    out.extend(
        split
            .windows(2)
            .map(|p| p[1].wrapping_sub(p[0]).wrapping_add(128)),
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_predictor_is_openexrs_split_then_differences() {
        // Split: 10 11 13 | 200 201; then each byte less the one before, plus 128.
        let raw = [10u8, 200, 11, 201, 13];
        assert_eq!(predicted(&raw), vec![10, 129, 130, 59, 129]);
        assert_eq!(predicted(&[7]), vec![7]);
        assert!(predicted(&[]).is_empty());
    }

    /// Films that deflate and films that do not (random bits: their blocks are stored raw)
    /// read back bit for bit through the `exr` crate, tags included.
    #[test]
    fn films_read_back_bit_for_bit_through_the_exr_crate() {
        use crate::render::film::Film;
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut bits = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            f32::from_bits((state >> 32) as u32 & 0xbfff_ffff)
        };
        let dir = tempfile::tempdir().unwrap();
        for (i, (w, h, noisy)) in [
            (37, 70, false),
            (5, 33, true),
            (1, 1, false),
            (16, 17, true),
        ]
        .into_iter()
        .enumerate()
        {
            let res = UVec2::new(w, h);
            let pixels: Vec<Vec3> = (0..w * h)
                .map(|k| match noisy {
                    true => Vec3::new(bits(), bits(), bits()),
                    false => Vec3::new(k as f32 * 0.25, (k % 7) as f32, -1.5),
                })
                .collect();
            let bytes = encode(
                res,
                &pixels,
                &[("parallaxFilm", "key=k;dropped=3;misses=4")],
            )
            .unwrap();
            let path = dir.path().join(format!("f{i}.exr"));
            std::fs::write(&path, &bytes).unwrap();
            let back = Film::read_keyed(&path, "k").unwrap();
            let as_bits = |p: &[Vec3]| -> Vec<[u32; 3]> {
                p.iter().map(|v| v.to_array().map(f32::to_bits)).collect()
            };
            assert_eq!(back.resolution, res);
            assert_eq!(as_bits(&back.pixels), as_bits(&pixels), "film {i}");
            assert_eq!((back.dropped_samples, back.camera_misses), (3, 4));
            // Noise, and one pixel, are stored raw; the rest deflates.
            let blocks = h.div_ceil(16) as usize;
            let header = header(res, &[("parallaxFilm", "key=k;dropped=3;misses=4")]).unwrap();
            let stored = bytes.len() - header.len() - 16 * blocks;
            let raw = (w * h * 12) as usize;
            assert_eq!(
                stored == raw,
                noisy || w * h == 1,
                "film {i}: {stored} of {raw}"
            );
        }
    }

    #[test]
    fn bad_tags_and_empty_images_are_errors() {
        let px = [Vec3::ONE];
        let one = UVec2::ONE;
        assert!(encode(UVec2::ZERO, &[], &[]).is_err());
        // A block of 16 such lines would not fit the file's 32-bit sizes.
        assert!(encode(UVec2::new(20_000_000, 1), &[], &[]).is_err());
        assert!(encode(one, &px, &[("", "x")]).is_err());
        assert!(encode(one, &px, &[("a name with spaces", "x")]).is_err());
        assert!(encode(one, &px, &[(&"n".repeat(32), "x")]).is_err());
        assert!(encode(one, &px, &[("n", "é")]).is_err());
        assert!(encode(one, &px, &[(&"n".repeat(31), "x")]).is_ok());
    }
}
