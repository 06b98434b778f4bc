//! Film buffers: linear RGB f32, saved as EXR (linear) or PNG (sRGB, 8-bit), always through a
//! temporary file renamed into place so that no half-written image is ever left behind.

use crate::core::error::{Error as ParallaxError, Result};
use glam::{UVec2, Vec3};
use std::path::Path;

/// EXR header attribute of a keyed film: its cache key and sample counters.
pub const KEY_ATTRIBUTE: &str = "parallaxFilm";

/// A rendered image: linear RGB, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width and height in pixels.
    pub resolution: UVec2,
    /// Pixel values.
    pub pixels: Vec<Vec3>,
    /// Samples whose radiance was NaN or infinite, replaced by black (as pbrt does).
    pub dropped_samples: u64,
    /// Samples for which the camera had no ray (black; a display camera's cone missing the
    /// viewer line).
    pub camera_misses: u64,
}

/// Bytes a film of `resolution` needs while it renders (the film plus per-tile buffers).
pub fn film_bytes(resolution: UVec2) -> Option<u64> {
    (resolution.x as u64)
        .checked_mul(resolution.y as u64)?
        .checked_mul(2 * std::mem::size_of::<Vec3>() as u64)
}

/// Total memory of this machine (from /proc/meminfo; 8 GiB if unknown).
pub fn machine_memory() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kb * 1024)
        })
        .unwrap_or(8 << 30)
}

/// Errors when a film of `resolution` would not fit in this machine's memory.
pub fn check_fits(resolution: UVec2, path: &str) -> Result<()> {
    let mem = machine_memory();
    match film_bytes(resolution) {
        Some(b) if b <= mem / 2 => Ok(()),
        b => Err(ParallaxError::at(
            path,
            format!(
                "{}×{} needs {} of memory; this machine has {}",
                resolution.x,
                resolution.y,
                b.map_or("more than 2^64 bytes".into(), gib),
                gib(mem)
            ),
        )),
    }
}

fn gib(b: u64) -> String {
    format!("{:.1} GiB", b as f64 / (1u64 << 30) as f64)
}

/// Linear to sRGB-encoded, 8 bits.
pub fn srgb8(linear: f32) -> u8 {
    let v = linear.clamp(0.0, 1.0);
    let s = if v <= 0.0031308 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// The image formats films are saved in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// OpenEXR, linear f32.
    Exr,
    /// PNG, sRGB 8-bit.
    Png,
}

impl Format {
    /// The format a file name asks for, by extension.
    pub fn from_path(path: &Path) -> Result<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("exr") => Ok(Format::Exr),
            Some("png") => Ok(Format::Png),
            _ => Err(ParallaxError::io(
                path,
                "unsupported image format; use .exr or .png",
            )),
        }
    }
}

use crate::core::files::write_atomically;

/// The sample counters in `meta`'s header if it carries `key` ([`Film::save_keyed`]).
fn keyed_counters(meta: &exr::meta::MetaData, key: &str) -> Option<(u64, u64)> {
    use exr::meta::attribute::{AttributeValue, Text};
    let tags = &meta.headers.first()?.own_attributes.other;
    let tag = match tags.get(&Text::new_or_none(KEY_ATTRIBUTE)?)? {
        AttributeValue::Text(t) => t.to_string(),
        _ => return None,
    };
    let mut fields = tag.split(';');
    let mut field = |name: &str| fields.next()?.strip_prefix(name)?.strip_prefix('=');
    if field("key")? != key {
        return None;
    }
    let dropped = field("dropped")?.parse().ok()?;
    let misses = field("misses")?.parse().ok()?;
    Some((dropped, misses))
}

impl Film {
    /// A black film.
    pub fn new(resolution: UVec2) -> Self {
        Film {
            resolution,
            pixels: vec![Vec3::ZERO; (resolution.x * resolution.y) as usize],
            dropped_samples: 0,
            camera_misses: 0,
        }
    }

    /// Rows `rows` of this film alone, as a film of their height (its counters kept).
    pub fn into_rows(mut self, rows: std::ops::Range<u32>) -> Film {
        let w = self.resolution.x as usize;
        let (start, end) = (rows.start as usize * w, rows.end as usize * w);
        self.pixels.truncate(end);
        self.pixels.drain(..start);
        self.pixels.shrink_to_fit();
        self.resolution.y = rows.end - rows.start;
        self
    }

    /// Films placed left to right on one black canvas as tall as the tallest.
    pub fn side_by_side(films: &[&Film]) -> Film {
        let w: u32 = films.iter().map(|f| f.resolution.x).sum();
        let h = films.iter().map(|f| f.resolution.y).max().unwrap_or(0);
        let mut out = Film::new(UVec2::new(w.max(1), h.max(1)));
        let mut x0 = 0;
        for f in films {
            for y in 0..f.resolution.y {
                for x in 0..f.resolution.x {
                    out.pixels[(y * out.resolution.x + x0 + x) as usize] = f.get(x, y);
                }
            }
            x0 += f.resolution.x;
        }
        out
    }

    /// Whether this film can be one of a display's images: `resolution` pixels, every value
    /// finite. The message says what is wrong and where.
    pub fn check_display_image(&self, resolution: UVec2) -> std::result::Result<(), String> {
        if self.resolution != resolution {
            return Err(format!(
                "{}×{} image, the display is {}×{}",
                self.resolution.x, self.resolution.y, resolution.x, resolution.y
            ));
        }
        if let Some(p) = self.pixels.iter().position(|v| !v.is_finite()) {
            let w = self.resolution.x as usize;
            return Err(format!(
                "non-finite value {} at pixel ({}, {})",
                self.pixels[p],
                p % w,
                p / w
            ));
        }
        Ok(())
    }

    /// The pixel at (x, y).
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.resolution.x + x) as usize]
    }

    /// Saves in the format the extension names.
    pub fn save(&self, path: &Path) -> Result<()> {
        let format = Format::from_path(path)?;
        write_atomically(path, |tmp| match format {
            Format::Exr => self.write_exr(tmp, &[]).map_err(|e| e.in_file(path)),
            Format::Png => self.write_png(tmp).map_err(|e| e.in_file(path)),
        })
    }

    /// Saves as EXR with `key` and the sample counters in its header (one text attribute,
    /// [`KEY_ATTRIBUTE`]: exr keeps custom attributes in a hash map, so several would be
    /// written in an order that changes from run to run), for [`Film::read_keyed`]. `key`
    /// must be ASCII without `;`.
    pub fn save_keyed(&self, path: &Path, key: &str) -> Result<()> {
        if Format::from_path(path)? != Format::Exr {
            return Err(ParallaxError::io(path, "keyed films are EXR"));
        }
        let tag = format!(
            "key={key};dropped={};misses={}",
            self.dropped_samples, self.camera_misses
        );
        let tags = [(KEY_ATTRIBUTE, tag)];
        write_atomically(path, |tmp| {
            self.write_exr(tmp, &tags).map_err(|e| e.in_file(path))
        })
    }

    /// The EXR film at `path` if its header carries `key` (as written by
    /// [`Film::save_keyed`]) and it reads whole; `None` for any other file or none.
    pub fn read_keyed(path: &Path, key: &str) -> Option<Self> {
        let meta = exr::meta::MetaData::read_from_file(path, false).ok()?;
        let (dropped, misses) = keyed_counters(&meta, key)?;
        let mut film = Film::read_exr(path).ok()?;
        film.dropped_samples = dropped;
        film.camera_misses = misses;
        Some(film)
    }

    /// Rows `rows` of the film [`Film::read_keyed`] reads, as a film of their height: only
    /// the file's blocks that hold them are read and decompressed. `None` as `read_keyed`,
    /// and for rows outside the image or channels other than f32 R, G, B.
    pub fn read_keyed_rows(path: &Path, key: &str, rows: std::ops::Range<u32>) -> Option<Self> {
        use exr::block::reader::ChunksReader;
        let file = std::io::BufReader::new(std::fs::File::open(path).ok()?);
        let reader = exr::block::read(file, false).ok()?;
        let (dropped, misses) = keyed_counters(reader.meta_data(), key)?;
        let header = reader.headers().first()?;
        let (w, h) = (header.layer_size.width(), header.layer_size.height());
        let (y0, y1) = (rows.start as usize, rows.end as usize);
        if y0 > y1 || y1 > h {
            return None;
        }
        let f32_rgb = |c: &exr::meta::attribute::ChannelDescription| {
            let slot = ["R", "G", "B"].iter().position(|n| c.name.eq(n));
            slot.filter(|_| c.sample_type == exr::meta::attribute::SampleType::F32)
        };
        let slots: Vec<usize> = header
            .channels
            .list
            .iter()
            .map(f32_rgb)
            .collect::<Option<_>>()?;
        if slots.len() != 3 {
            return None;
        }
        let mut pixels = vec![Vec3::ZERO; w * (y1 - y0)];
        let blocks = reader
            .filter_chunks(false, |_, _, b| {
                let top = b.pixel_position.y();
                top < y1 && top + b.pixel_size.height() > y0
            })
            .ok()?;
        let mut samples = vec![0.0f32; w];
        blocks
            .decompress_sequential(false, |meta, block| {
                for line in block.lines(&meta.headers[0].channels) {
                    let (x, y) = (line.location.position.x(), line.location.position.y());
                    if !(y0..y1).contains(&y) {
                        continue;
                    }
                    let n = line.location.sample_count;
                    let slot = slots[line.location.channel];
                    line.read_samples_into_slice(&mut samples[..n])?;
                    let row = &mut pixels[(y - y0) * w + x..][..n];
                    for (p, v) in row.iter_mut().zip(&samples[..n]) {
                        p[slot] = *v;
                    }
                }
                Ok(())
            })
            .ok()?;
        Some(Film {
            resolution: UVec2::new(w as u32, (y1 - y0) as u32),
            pixels,
            dropped_samples: dropped,
            camera_misses: misses,
        })
    }

    /// The film as an EXR file the way films are saved: ZIP over 16 lines, deflated at level 1
    /// ([`crate::render::exr_writer`]).
    pub fn write_exr(&self, path: &Path, tags: &[(&str, String)]) -> Result<()> {
        let tags: Vec<(&str, &str)> = tags.iter().map(|(n, v)| (*n, v.as_str())).collect();
        let bytes = super::exr_writer::encode(self.resolution, &self.pixels, &tags)
            .map_err(|e| ParallaxError::io(path, e))?;
        std::fs::write(path, bytes).map_err(|e| ParallaxError::io(path, e))
    }

    /// The film as an EXR file written by the `exr` crate with `compression`, in scan lines
    /// written in order: what `parallax bench exr` compares with [`Film::write_exr`].
    pub fn write_exr_compressed(
        &self,
        path: &Path,
        tags: &[(&str, String)],
        compression: exr::prelude::Compression,
    ) -> Result<()> {
        use exr::prelude::*;
        let w = self.resolution.x as usize;
        let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
            let p = self.pixels[pos.y() * w + pos.x()];
            (p.x, p.y, p.z)
        });
        // Scan lines in increasing order, compressed on this thread: exr's parallel writer
        // emits blocks in completion order, which would make the bytes depend on timing.
        let encoding = Encoding {
            compression,
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        };
        let mut image =
            Image::from_encoded_channels((w, self.resolution.y as usize), encoding, channels);
        for (name, value) in tags {
            let text = |s: &str| {
                Text::new_or_none(s).ok_or_else(|| ParallaxError::io(path, "tag is not ASCII"))
            };
            image
                .layer_data
                .attributes
                .other
                .insert(text(name)?, AttributeValue::Text(text(value)?));
        }
        image
            .write()
            .non_parallel()
            .to_file(path)
            .map_err(|e| ParallaxError::io(path, e))
    }

    fn write_png(&self, path: &Path) -> Result<()> {
        let bytes: Vec<u8> = self
            .pixels
            .iter()
            .flat_map(|p| [srgb8(p.x), srgb8(p.y), srgb8(p.z)])
            .collect();
        image::save_buffer_with_format(
            path,
            &bytes,
            self.resolution.x,
            self.resolution.y,
            image::ExtendedColorType::Rgb8,
            image::ImageFormat::Png,
        )
        .map_err(|e| ParallaxError::io(path, e))
    }

    /// Reads a linear RGB EXR file.
    pub fn read_exr(path: &Path) -> Result<Self> {
        use exr::prelude::*;
        let image = read_first_rgba_layer_from_file(
            path,
            |res, _| (res.width(), vec![Vec3::ZERO; res.width() * res.height()]),
            |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                px[pos.y() * *w + pos.x()] = Vec3::new(r, g, b);
            },
        )
        .map_err(|e| ParallaxError::io(path, e))?;
        let size = image.layer_data.size;
        Ok(Film {
            resolution: UVec2::new(size.width() as u32, size.height() as u32),
            pixels: image.layer_data.channel_data.pixels.1,
            dropped_samples: 0,
            camera_misses: 0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_band_of_rows_reads_as_the_whole_film_cut() {
        let res = UVec2::new(37, 70);
        let mut film = Film::new(res);
        for (i, p) in film.pixels.iter_mut().enumerate() {
            let v = i as f32;
            *p = Vec3::new(v.sin(), v * 1e-3, -v.cos() * 7.5);
        }
        film.camera_misses = 5;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.exr");
        film.save_keyed(&path, "k1").unwrap();
        let whole = Film::read_keyed(&path, "k1").unwrap();
        assert_eq!(whole.pixels, film.pixels);
        for rows in [0..70, 0..1, 5..21, 15..17, 31..70, 69..70, 40..40] {
            let band = Film::read_keyed_rows(&path, "k1", rows.clone()).unwrap();
            let cut = whole.clone().into_rows(rows.clone());
            let bits = |f: &Film| {
                let v: Vec<[u32; 3]> = f
                    .pixels
                    .iter()
                    .map(|p| p.to_array().map(f32::to_bits))
                    .collect();
                v
            };
            assert_eq!(band.resolution, cut.resolution, "{rows:?}");
            assert_eq!(bits(&band), bits(&cut), "{rows:?}");
            assert_eq!(band.camera_misses, 5);
        }
        assert!(Film::read_keyed_rows(&path, "k2", 0..3).is_none());
        assert!(Film::read_keyed_rows(&path, "k1", 60..71).is_none());
    }
}
