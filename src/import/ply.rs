//! PLY meshes for pbrt's `plymesh`: ASCII and binary (little and big endian); vertex `x y z`
//! (and `nx ny nz` when present) and a face list of vertex indices, polygons fanned into
//! triangles. Other elements and properties are skipped.

use crate::core::error::{Error, Result};
use crate::core::mesh::TriangleMesh;
use glam::DVec3;
use std::path::Path;

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    Little,
    Big,
}

#[derive(Clone)]
enum Prop {
    Scalar(String, String),
    List(String, String, String),
}

struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

fn size_of(ty: &str) -> Option<usize> {
    Some(match ty {
        "char" | "uchar" | "int8" | "uint8" => 1,
        "short" | "ushort" | "int16" | "uint16" => 2,
        "int" | "uint" | "float" | "int32" | "uint32" | "float32" => 4,
        "double" | "float64" => 8,
        _ => return None,
    })
}

/// Reads values one at a time from the body.
struct Body<'a> {
    format: Format,
    bytes: &'a [u8],
    pos: usize,
    words: std::str::SplitAsciiWhitespace<'a>,
}

impl Body<'_> {
    fn value(&mut self, ty: &str) -> Option<f64> {
        if self.format == Format::Ascii {
            return self.words.next()?.parse().ok();
        }
        let n = size_of(ty)?;
        let raw = self.bytes.get(self.pos..self.pos + n)?;
        self.pos += n;
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(raw);
        if self.format == Format::Big {
            b[..n].reverse();
        }
        Some(match ty {
            "char" | "int8" => b[0] as i8 as f64,
            "uchar" | "uint8" => b[0] as f64,
            "short" | "int16" => i16::from_le_bytes([b[0], b[1]]) as f64,
            "ushort" | "uint16" => u16::from_le_bytes([b[0], b[1]]) as f64,
            "int" | "int32" => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            "uint" | "uint32" => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            "float" | "float32" => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            _ => f64::from_le_bytes(b),
        })
    }
}

/// Reads a PLY file.
pub fn read(path: &Path) -> Result<TriangleMesh> {
    let data = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let bad = |m: &str| Error::io(path, format!("PLY: {m}"));
    let end = data
        .windows(10)
        .position(|w| w == b"end_header")
        .ok_or_else(|| bad("no end_header"))?;
    let header = std::str::from_utf8(&data[..end]).map_err(|_| bad("header is not text"))?;
    let body_start = data[end..]
        .iter()
        .position(|&b| b == b'\n')
        .map(|i| end + i + 1)
        .ok_or_else(|| bad("truncated header"))?;
    let mut lines = header.lines();
    if lines.next().map(str::trim) != Some("ply") {
        return Err(bad("not a PLY file"));
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    for line in lines {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["format", f, _] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Little,
                    "binary_big_endian" => Format::Big,
                    _ => return Err(bad(&format!("unknown format {f}"))),
                })
            }
            ["element", name, count] => elements.push(Element {
                name: name.to_string(),
                count: count.parse().map_err(|_| bad("bad element count"))?,
                props: Vec::new(),
            }),
            ["property", "list", ct, it, name] => elements
                .last_mut()
                .ok_or_else(|| bad("property before element"))?
                .props
                .push(Prop::List(ct.to_string(), it.to_string(), name.to_string())),
            ["property", ty, name] => elements
                .last_mut()
                .ok_or_else(|| bad("property before element"))?
                .props
                .push(Prop::Scalar(ty.to_string(), name.to_string())),
            _ => {}
        }
    }
    let format = format.ok_or_else(|| bad("no format line"))?;
    let text = if format == Format::Ascii {
        std::str::from_utf8(&data[body_start..]).map_err(|_| bad("body is not text"))?
    } else {
        ""
    };
    let mut body = Body {
        format,
        bytes: &data[body_start..],
        pos: 0,
        words: text.split_ascii_whitespace(),
    };
    let (mut positions, mut normals, mut triangles) = (Vec::new(), Vec::new(), Vec::new());
    let (mut has_normals, mut has_uvs, mut uvs) = (false, false, Vec::new());
    for el in &elements {
        for _ in 0..el.count {
            let mut v = [0.0f64; 8];
            for prop in &el.props {
                match prop {
                    Prop::Scalar(ty, name) => {
                        let x = body
                            .value(ty)
                            .ok_or_else(|| bad(&format!("truncated {} data", el.name)))?;
                        if let Some(k) = VERTEX_PROPS.iter().position(|n| n == name) {
                            let k = if k < 6 { k } else { 6 + (k - 6) % 2 };
                            v[k] = x;
                            has_normals |= (3..6).contains(&k);
                            has_uvs |= k >= 6;
                        }
                    }
                    Prop::List(ct, it, name) => {
                        let n = body.value(ct).ok_or_else(|| bad("truncated face data"))? as usize;
                        let idx: Vec<usize> = (0..n)
                            .map(|_| body.value(it).map(|x| x as usize))
                            .collect::<Option<_>>()
                            .ok_or_else(|| bad("truncated face data"))?;
                        if el.name == "face" && (name == "vertex_indices" || name == "vertex_index")
                        {
                            for k in 1..n.saturating_sub(1) {
                                triangles.push([idx[0], idx[k], idx[k + 1]]);
                            }
                        }
                    }
                }
            }
            if el.name == "vertex" {
                positions.push(DVec3::new(v[0], v[1], v[2]));
                normals.push(DVec3::new(v[3], v[4], v[5]));
                uvs.push(glam::Vec2::new(v[6] as f32, v[7] as f32));
            }
        }
    }
    if let Some(i) = triangles.iter().flatten().find(|&&i| i >= positions.len()) {
        return Err(bad(&format!(
            "vertex index {i} out of range ({} vertices)",
            positions.len()
        )));
    }
    if u32::try_from(positions.len()).is_err() {
        return Err(bad("more than 2^32 vertices"));
    }
    let mut mesh =
        TriangleMesh::from_f64(&positions, has_normals.then_some(&normals[..]), &triangles);
    mesh.uvs = has_uvs.then_some(uvs);
    Ok(mesh)
}

/// The vertex properties read: position, normal, then (u, v) under any of the names pbrt-v3's
/// PLY reader takes, in pairs from index 6 (u, v; s, t; texture_u, texture_v; …).
const VERTEX_PROPS: [&str; 14] = [
    "x",
    "y",
    "z",
    "nx",
    "ny",
    "nz",
    "u",
    "v",
    "s",
    "t",
    "texture_u",
    "texture_v",
    "texture_s",
    "texture_t",
];
