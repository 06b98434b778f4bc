//! glTF 2.0 meshes (`.gltf` with its buffers, or `.glb`): every triangle primitive of the
//! default scene with its node transforms composed, and its base-colour factor.

use crate::core::error::{Error, Result};
use crate::core::mesh::{Rgb8Image, TriangleMesh};
use glam::{Mat4, Vec2, Vec3};
use std::path::Path;
use std::sync::Arc;

/// What loading found: primitives and warnings (skipped primitives).
#[derive(Clone, Debug, Default)]
pub struct GltfMeshes {
    /// Triangle primitives.
    pub primitives: Vec<TriangleMesh>,
    /// One line per skipped item.
    pub warnings: Vec<String>,
}

/// Loads every triangle primitive reachable from the default scene (or the first scene).
pub fn load(path: &Path) -> Result<GltfMeshes> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    check_glb_length(&bytes).map_err(|m| Error::io(path, m))?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| Error::io(path, format!("glTF: {e}")))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone())
        .map_err(|e| Error::io(path, format!("glTF buffers: {e}")))?;
    let scene = gltf
        .document
        .default_scene()
        .or_else(|| gltf.document.scenes().next())
        .ok_or_else(|| Error::io(path, "glTF has no scene"))?;
    let mut out = GltfMeshes::default();
    let mut files = Files {
        document: &gltf.document,
        base,
        buffers: &buffers,
        images: vec![None; gltf.document.images().len()],
    };
    for node in scene.nodes() {
        visit(&node, Mat4::IDENTITY, &mut files, &mut out, 0).map_err(|e| e.in_file(path))?;
    }
    Ok(out)
}

/// A binary glTF's header states the file's length: a shorter file was cut off (the reader
/// itself would only say that it failed to fill a buffer).
/// A glTF file's buffers, and its images decoded on first use (only base-colour textures
/// are read).
struct Files<'a> {
    document: &'a gltf::Document,
    base: &'a Path,
    buffers: &'a [gltf::buffer::Data],
    images: Vec<Option<Arc<Rgb8Image>>>,
}

impl Files<'_> {
    /// Image `index` as 8-bit RGB (alpha dropped, grey spread to three channels).
    fn image(&mut self, index: usize) -> Result<Arc<Rgb8Image>> {
        if let Some(img) = &self.images[index] {
            return Ok(img.clone());
        }
        let source = self
            .document
            .images()
            .nth(index)
            .expect("index from the document");
        let data = gltf::image::Data::from_source(source.source(), Some(self.base), self.buffers)
            .map_err(|e| Error::msg(format!("images[{index}]: {e}")))?;
        let img =
            Arc::new(to_rgb8(&data).map_err(|m| Error::msg(format!("images[{index}]: {m}")))?);
        self.images[index] = Some(img.clone());
        Ok(img)
    }
}

fn to_rgb8(data: &gltf::image::Data) -> std::result::Result<Rgb8Image, String> {
    use gltf::image::Format;
    let channels = match data.format {
        Format::R8 => 1,
        Format::R8G8 => 2,
        Format::R8G8B8 => 3,
        Format::R8G8B8A8 => 4,
        other => return Err(format!("{other:?} pixels; 8-bit images only")),
    };
    let pixels = data
        .pixels
        .chunks_exact(channels)
        .flat_map(|p| match channels {
            1 | 2 => [p[0]; 3],
            _ => [p[0], p[1], p[2]],
        })
        .collect();
    Ok(Rgb8Image {
        width: data.width,
        height: data.height,
        pixels,
    })
}

fn check_glb_length(bytes: &[u8]) -> std::result::Result<(), String> {
    if !bytes.starts_with(b"glTF") {
        return Ok(());
    }
    let Some(declared) = bytes.get(8..12) else {
        return Err(format!(
            "truncated .glb (binary glTF): {} bytes, less than its 12-byte header",
            bytes.len()
        ));
    };
    let declared = u32::from_le_bytes(declared.try_into().expect("4 bytes")) as usize;
    if declared > bytes.len() {
        return Err(format!(
            "truncated .glb (binary glTF): its header says {declared} bytes, the file has {}",
            bytes.len()
        ));
    }
    Ok(())
}

/// The node's local matrix, refused if an entry is not finite (a value beyond f32's range).
fn local_matrix(node: &gltf::Node) -> Result<Mat4> {
    let m = Mat4::from_cols_array_2d(&node.transform().matrix());
    if m.is_finite() {
        return Ok(m);
    }
    let name = node.name().map_or(String::new(), |n| format!(" (\"{n}\")"));
    Err(Error::msg(format!(
        "nodes[{}]{name}: its matrix or translation, rotation, scale has an entry that is not \
         finite or is beyond 32-bit float range",
        node.index()
    )))
}

/// Checks that `acc` lies inside its buffer view and the view inside its buffer (the reader
/// otherwise reports a short accessor as a missing one, or reads fewer elements).
fn check_accessor(acc: &gltf::Accessor, buffers: &[gltf::buffer::Data], what: &str) -> Result<()> {
    let Some(view) = acc.view() else {
        return Ok(());
    };
    let buffer = view.buffer().index();
    let have = buffers.get(buffer).map_or(0, |d| d.len());
    let end = view.offset().saturating_add(view.length());
    if end > have {
        return Err(Error::msg(format!(
            "bufferViews[{}]: offset {} + length {} = {end} is beyond buffers[{buffer}] ({have} bytes)",
            view.index(),
            view.offset(),
            view.length()
        )));
    }
    let elem = acc.size();
    let stride = view.stride().unwrap_or(elem);
    if let Some(last) = acc.count().checked_sub(1) {
        let need = acc
            .offset()
            .saturating_add(stride.saturating_mul(last))
            .saturating_add(elem);
        if need > view.length() {
            return Err(Error::msg(format!(
                "accessors[{}] ({what}): {} elements need {need} bytes of bufferViews[{}], which has {}",
                acc.index(),
                acc.count(),
                view.index(),
                view.length()
            )));
        }
    }
    Ok(())
}

/// The attribute `semantic` of `prim`, checked in bounds and of float VEC3 type.
fn float3_attribute<'a>(
    prim: &gltf::Primitive<'a>,
    semantic: gltf::Semantic,
    buffers: &[gltf::buffer::Data],
    label: &str,
) -> Result<Option<gltf::Accessor<'a>>> {
    let Some(acc) = prim.get(&semantic) else {
        return Ok(None);
    };
    let what = format!("{label} {semantic:?}");
    let (ty, dims) = (acc.data_type(), acc.dimensions());
    if ty != gltf::accessor::DataType::F32 || dims != gltf::accessor::Dimensions::Vec3 {
        return Err(Error::msg(format!(
            "accessors[{}] ({what}): {ty:?} {dims:?}, expected float VEC3",
            acc.index()
        )));
    }
    check_accessor(&acc, buffers, &what)?;
    Ok(Some(acc))
}

fn visit(
    node: &gltf::Node,
    parent: Mat4,
    files: &mut Files,
    out: &mut GltfMeshes,
    depth: u32,
) -> Result<()> {
    if depth > 256 {
        return Err(Error::msg("glTF node hierarchy deeper than 256 (a cycle?)"));
    }
    let transform = parent * local_matrix(node)?;
    if !transform.is_finite() {
        return Err(Error::msg(format!(
            "nodes[{}]: the transform composed with its parents' overflows 32-bit floats",
            node.index()
        )));
    }
    if let Some(mesh) = node.mesh() {
        for prim in mesh.primitives() {
            let name = mesh.name().map_or(String::new(), |n| format!(" (\"{n}\")"));
            let label = format!(
                "meshes[{}]{name}.primitives[{}]",
                mesh.index(),
                prim.index()
            );
            if prim.mode() != gltf::mesh::Mode::Triangles {
                out.warnings.push(format!(
                    "{label}: mode {:?} is not triangles; skipped",
                    prim.mode()
                ));
                continue;
            }
            let mesh = read_primitive(&prim, transform, files, &label, &mut out.warnings)?;
            out.primitives.push(mesh);
        }
    }
    for child in node.children() {
        visit(&child, transform, files, out, depth + 1)?;
    }
    Ok(())
}

fn read_primitive(
    prim: &gltf::Primitive,
    transform: Mat4,
    files: &mut Files,
    label: &str,
    warnings: &mut Vec<String>,
) -> Result<TriangleMesh> {
    let buffers = files.buffers;
    if float3_attribute(prim, gltf::Semantic::Positions, buffers, label)?.is_none() {
        return Err(Error::msg(format!("{label}: no POSITION attribute")));
    }
    float3_attribute(prim, gltf::Semantic::Normals, buffers, label)?;
    if let Some(acc) = prim.indices() {
        check_accessor(&acc, buffers, &format!("{label} indices"))?;
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or_else(|| Error::msg(format!("{label}: no POSITION attribute")))?
        .map(Vec3::from)
        .collect();
    if positions.iter().any(|p| !p.is_finite()) {
        return Err(Error::msg(format!("{label}: non-finite vertex position")));
    }
    let normals = reader
        .read_normals()
        .map(|n| n.map(Vec3::from).collect::<Vec<_>>());
    let flat: Vec<u32> = match reader.read_indices() {
        Some(idx) => idx.into_u32().collect(),
        None => (0..positions.len() as u32).collect(),
    };
    if !flat.len().is_multiple_of(3) {
        return Err(Error::msg(format!(
            "{label}: index count {} is not a multiple of 3",
            flat.len()
        )));
    }
    let triangles = flat.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    let pbr = prim.material().pbr_metallic_roughness();
    let [r, g, b, _] = pbr.base_color_factor();
    let uvs = reader
        .read_tex_coords(0)
        .map(|t| t.into_f32().map(Vec2::from).collect::<Vec<_>>());
    let base_color_texture = match pbr.base_color_texture() {
        None => None,
        Some(_) if uvs.is_none() => {
            warnings.push(format!(
                "{label}: baseColorTexture without TEXCOORD_0; the colour factor alone is used"
            ));
            None
        }
        Some(info) if info.tex_coord() != 0 => {
            warnings.push(format!(
                "{label}: baseColorTexture reads TEXCOORD_{}; only TEXCOORD_0 is read, the colour factor alone is used",
                info.tex_coord()
            ));
            None
        }
        Some(info) => Some(files.image(info.texture().source().index())?),
    };
    Ok(TriangleMesh {
        positions,
        normals,
        uvs,
        triangles,
        transform,
        base_color: Vec3::new(r, g, b),
        base_color_texture,
    })
}
