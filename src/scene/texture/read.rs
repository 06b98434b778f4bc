//! Textures from the scene format: the `TEXTURES` registry, each constructor with pbrt-v3's
//! parameter names and defaults, and the reading of a textured parameter.
//!
//! A textured parameter is a constant (a number, or `[r, g, b]`), `{"texture": "name"}` (a
//! texture of the scene's `textures` object), or a texture object inline.

use super::image::{self, ImageCache, ImageMap, Texels, Wrap};
use super::mapping::{Mapping2D, Mapping3D};
use super::mipmap::{ImageFilter, MipMap};
use super::{TexRef, Texture, Textures};
use crate::core::error::{Error, Result};
use crate::core::mesh::Rgb8Image;
use crate::core::params::{number, type_name, Params};
use crate::core::plugins::Registry;
use crate::core::transform;
use glam::{Mat4, Vec2, Vec3};
use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A texture constructor: the texture's JSON object, the reader for its own inputs, and the
/// inverse of its `transform` (world to texture space).
pub type TextureConstructor = fn(&Params, &mut TextureReader, Mat4) -> Result<Texture>;

/// The texture types accepted in `"type"`: pbrt-v3's names.
pub const TEXTURES: Registry<TextureConstructor> = Registry {
    kind: "texture",
    entries: &[
        ("constant", constant),
        ("scale", scale),
        ("mix", mix),
        ("checkerboard", checkerboard),
        ("imagemap", imagemap),
        ("uv", uv),
        ("bilerp", bilerp),
        ("dots", dots),
        ("fbm", fbm),
        ("wrinkled", wrinkled),
        ("windy", windy),
        ("marble", marble),
    ],
    aliases: &[],
};

/// Reads textured parameters and collects the textures they make.
pub struct TextureReader {
    base: PathBuf,
    names: HashMap<String, u32>,
    list: Vec<Texture>,
    images: ImageCache,
    /// glTF base-colour images decoded so far, by the address of their bytes.
    decoded: Vec<(usize, Arc<MipMap>)>,
    /// Those images, kept so that their addresses stay theirs.
    kept: Vec<Arc<Rgb8Image>>,
}

impl TextureReader {
    /// A reader with no textures; image files resolve against `base`.
    pub fn new(base: &Path) -> Self {
        TextureReader {
            base: base.to_path_buf(),
            names: HashMap::new(),
            list: Vec::new(),
            images: ImageCache::default(),
            decoded: Vec::new(),
            kept: Vec::new(),
        }
    }

    /// Reads the scene's `textures` object: name → texture. A texture may refer to any
    /// other by name; a cycle is an error.
    pub fn read_named(&mut self, v: Option<&Value>) -> Result<()> {
        let Some(v) = v else {
            return Ok(());
        };
        let map = v.as_object().ok_or_else(|| {
            let found = type_name(v);
            Error::at(
                "textures",
                format!("expected an object of named textures, found {found}"),
            )
        })?;
        // Every name gets its slot first, so that references need no order.
        for name in map.keys() {
            self.names.insert(name.clone(), self.list.len() as u32);
            self.list.push(Texture::Constant(Vec3::ZERO));
        }
        for (name, t) in map {
            let p = Params::new(t, format!("textures.{name}"))?;
            let tex = self.texture(&p)?;
            p.finish()?;
            self.list[self.names[name] as usize] = tex;
        }
        let table = Textures::new(self.list.clone());
        if let Some(i) = table.find_cycle() {
            let name = self.names.iter().find(|(_, &j)| j == i).map(|(n, _)| n);
            let name = name.expect("a named texture");
            return Err(Error::at(
                format!("textures.{name}"),
                "refers back to itself through its inputs",
            ));
        }
        Ok(())
    }

    /// A glTF base-colour texture times its factor: the image sRGB-decoded, read at
    /// (u, 1 − v) (glTF's v runs down the image, pbrt's t up), repeating.
    pub fn base_color(&mut self, factor: Vec3, img: Arc<Rgb8Image>) -> TexRef {
        // Primitives sharing an image share its decoded texels.
        let key = Arc::as_ptr(&img) as usize;
        let mip = match self.decoded.iter().find(|(k, _)| *k == key) {
            Some((_, t)) => t.clone(),
            None => {
                let rgb = (img.pixels.chunks_exact(3))
                    .map(|p| {
                        Vec3::from_array(
                            [p[0], p[1], p[2]].map(|c| image::srgb_to_linear(c as f32 / 255.0)),
                        )
                    })
                    .collect();
                let size = [img.width as usize, img.height as usize];
                let texels = Texels::from_top_rows(size, rgb);
                let t = Arc::new(MipMap::new(texels, Wrap::Repeat));
                // The image stays alive with its entry, so its address is not reused.
                self.decoded.push((key, t.clone()));
                self.kept.push(img);
                t
            }
        };
        let map = Mapping2D::Uv {
            scale: Vec2::new(1.0, -1.0),
            delta: Vec2::new(0.0, 1.0),
        };
        let image = ImageMap {
            mip,
            filter: ImageFilter::Ewa {
                max_anisotropy: 8.0,
            },
        };
        self.list.push(Texture::Image { map, image });
        let tex = TexRef::Texture(self.list.len() as u32 - 1);
        self.list.push(Texture::Scale(TexRef::Value(factor), tex));
        TexRef::Texture(self.list.len() as u32 - 1)
    }

    /// The textures read, for the world.
    pub fn finish(self) -> Textures {
        Textures::new(self.list)
    }

    /// A spectrum parameter: `[r, g, b]` or one number (each >= 0), or a texture.
    pub fn spectrum(&mut self, p: &Params, key: &'static str, default: Vec3) -> Result<TexRef> {
        match p.get(key) {
            Some(v @ Value::Object(_)) => self.reference(v, &p.key_path(key)),
            _ => Ok(TexRef::Value(p.rgb(key, default)?)),
        }
    }

    /// A float parameter: a number, or a texture (whose channels' mean is read).
    pub fn float(&mut self, p: &Params, key: &'static str, default: f32) -> Result<TexRef> {
        match p.get(key) {
            None => Ok(TexRef::Value(Vec3::splat(default))),
            Some(v @ Value::Object(_)) => self.reference(v, &p.key_path(key)),
            Some(v) => Ok(TexRef::Value(Vec3::splat(number(v, &p.key_path(key))?))),
        }
    }

    /// `{"texture": "name"}` or an inline texture object at `path`.
    fn reference(&mut self, v: &Value, path: &str) -> Result<TexRef> {
        let p = Params::new(v, path)?;
        if let Some(name) = p.get("texture") {
            let Value::String(name) = name else {
                return Err(p.error("texture", "expected the name of a texture"));
            };
            p.finish()?;
            return self
                .names
                .get(name)
                .map(|&i| TexRef::Texture(i))
                .ok_or_else(|| {
                    let mut known: Vec<&str> = self.names.keys().map(String::as_str).collect();
                    known.sort_unstable();
                    let known = if known.is_empty() {
                        "none".into()
                    } else {
                        known.join(", ")
                    };
                    p.error(
                        "texture",
                        format!("no texture named \"{name}\"; defined: {known}"),
                    )
                });
        }
        let tex = self.texture(&p)?;
        p.finish()?;
        self.list.push(tex);
        Ok(TexRef::Texture(self.list.len() as u32 - 1))
    }

    /// One texture object: its `type`, `transform` and the type's keys.
    fn texture(&mut self, p: &Params) -> Result<Texture> {
        let (_, create) = p.plugin(&TEXTURES)?;
        let to_world = transform::parse(p.get("transform"), &p.key_path("transform"))?;
        let to_texture = to_world.inverse();
        if !to_texture.is_finite() {
            return Err(p.error("transform", "must be invertible"));
        }
        create(p, self, to_texture)
    }
}

fn constant(p: &Params, _: &mut TextureReader, _: Mat4) -> Result<Texture> {
    Ok(Texture::Constant(p.rgb("value", Vec3::ONE)?))
}

fn scale(p: &Params, r: &mut TextureReader, _: Mat4) -> Result<Texture> {
    Ok(Texture::Scale(
        r.spectrum(p, "tex1", Vec3::ONE)?,
        r.spectrum(p, "tex2", Vec3::ONE)?,
    ))
}

fn mix(p: &Params, r: &mut TextureReader, _: Mat4) -> Result<Texture> {
    Ok(Texture::Mix {
        tex1: r.spectrum(p, "tex1", Vec3::ZERO)?,
        tex2: r.spectrum(p, "tex2", Vec3::ONE)?,
        amount: r.float(p, "amount", 0.5)?,
    })
}

fn checkerboard(p: &Params, r: &mut TextureReader, to_texture: Mat4) -> Result<Texture> {
    let tex1 = r.spectrum(p, "tex1", Vec3::ONE)?;
    let tex2 = r.spectrum(p, "tex2", Vec3::ZERO)?;
    let closed_form = match p.opt_string("aamode")? {
        None | Some("closedform") => true,
        Some("none") => false,
        Some(other) => {
            return Err(p.error(
                "aamode",
                format!("unknown \"{other}\"; valid: closedform, none"),
            ))
        }
    };
    match p.u32("dimension", 2)? {
        2 => Ok(Texture::Checkerboard {
            map: Mapping2D::from_params(p, to_texture)?,
            tex1,
            tex2,
            closed_form,
        }),
        3 => Ok(Texture::Checkerboard3D {
            map: Mapping3D { to_texture },
            tex1,
            tex2,
        }),
        d => Err(p.error("dimension", format!("must be 2 or 3, found {d}"))),
    }
}

fn imagemap(p: &Params, r: &mut TextureReader, to_texture: Mat4) -> Result<Texture> {
    let file = p.req_string("filename")?;
    let is_png = file.to_ascii_lowercase().ends_with(".png");
    let gamma = p.bool("gamma", is_png)?;
    let luminance = p.bool("luminance", false)?;
    let scale = p.f32("scale", 1.0)?;
    let wrap = match p.opt_string("wrap")? {
        None => Wrap::Repeat,
        Some(w) => Wrap::parse(w).map_err(|e| p.error("wrap", e))?,
    };
    let filter = match p.bool("trilinear", false)? {
        true => ImageFilter::Trilinear,
        false => {
            let max_anisotropy = p.f32("maxanisotropy", 8.0)?;
            if !(max_anisotropy >= 1.0 && max_anisotropy.is_finite()) {
                let e = format!("must be a number >= 1, found {max_anisotropy}");
                return Err(p.error("maxanisotropy", e));
            }
            ImageFilter::Ewa { max_anisotropy }
        }
    };
    let key = image::key(&r.base, file, gamma, luminance, scale);
    let mip = r
        .images
        .get(&key, wrap)
        .map_err(|e| p.error("filename", e.to_string()))?;
    Ok(Texture::Image {
        map: Mapping2D::from_params(p, to_texture)?,
        image: ImageMap { mip, filter },
    })
}

fn uv(p: &Params, _: &mut TextureReader, to_texture: Mat4) -> Result<Texture> {
    Ok(Texture::Uv {
        map: Mapping2D::from_params(p, to_texture)?,
    })
}

fn bilerp(p: &Params, _: &mut TextureReader, to_texture: Mat4) -> Result<Texture> {
    Ok(Texture::Bilerp {
        map: Mapping2D::from_params(p, to_texture)?,
        corners: [
            p.rgb("v00", Vec3::ZERO)?,
            p.rgb("v01", Vec3::ONE)?,
            p.rgb("v10", Vec3::ZERO)?,
            p.rgb("v11", Vec3::ONE)?,
        ],
    })
}

fn dots(p: &Params, r: &mut TextureReader, to_texture: Mat4) -> Result<Texture> {
    Ok(Texture::Dots {
        inside: r.spectrum(p, "inside", Vec3::ONE)?,
        outside: r.spectrum(p, "outside", Vec3::ZERO)?,
        map: Mapping2D::from_params(p, to_texture)?,
    })
}

/// `octaves` (default 8, at most 32) and `roughness` (default 0.5).
fn octaves(p: &Params) -> Result<(f32, u32)> {
    let n = p.u32("octaves", 8)?;
    if n > 32 {
        return Err(p.error("octaves", format!("must be at most 32, found {n}")));
    }
    Ok((p.f32("roughness", 0.5)?, n))
}

fn fbm(p: &Params, _: &mut TextureReader, to_texture: Mat4) -> Result<Texture> {
    let (omega, octaves) = octaves(p)?;
    Ok(Texture::Fbm {
        map: Mapping3D { to_texture },
        omega,
        octaves,
    })
}

fn wrinkled(p: &Params, _: &mut TextureReader, to_texture: Mat4) -> Result<Texture> {
    let (omega, octaves) = octaves(p)?;
    Ok(Texture::Wrinkled {
        map: Mapping3D { to_texture },
        omega,
        octaves,
    })
}

fn windy(_: &Params, _: &mut TextureReader, to_texture: Mat4) -> Result<Texture> {
    Ok(Texture::Windy {
        map: Mapping3D { to_texture },
    })
}

fn marble(p: &Params, _: &mut TextureReader, to_texture: Mat4) -> Result<Texture> {
    let (omega, octaves) = octaves(p)?;
    Ok(Texture::Marble {
        map: Mapping3D { to_texture },
        omega,
        octaves,
        scale: p.f32("scale", 1.0)?,
        variation: p.f32("variation", 0.2)?,
    })
}
