//! pbrt-v3's `Texture` directive and textured parameters, into the JSON scene's `textures`
//! object and `{"texture": NAME}` references.
//!
//! pbrt-v3 keeps float and spectrum textures in two namespaces, and a later `Texture` of the
//! same name replaces the earlier one for what follows. JSON names are therefore the pbrt
//! name for spectrum textures and `float:NAME` for float ones, with `#2`, `#3`… added where a
//! name is defined again.

use super::builder::matrix_json;
use super::reader::{Params, Reader, Token, Values};
use crate::core::error::Result;
use glam::DMat4;
use serde_json::{json, Map, Value};
use std::collections::HashMap;

/// Which of pbrt's two namespaces, and which kind of value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Kind {
    Float,
    Spectrum,
}

/// The textures defined so far.
#[derive(Default)]
pub(super) struct NamedTextures {
    current: HashMap<(Kind, String), String>,
    pub(super) json: Map<String, Value>,
}

/// The keys a 2D texture's mapping reads (as pbrt-v3, only those of its `mapping`).
fn mapping_keys(p: &Params) -> &'static [&'static str] {
    match p.string("mapping").as_deref() {
        None | Some("uv") => &["mapping", "uscale", "vscale", "udelta", "vdelta"],
        Some("planar") => &["mapping", "v1", "v2", "udelta", "vdelta"],
        _ => &["mapping"],
    }
}

impl NamedTextures {
    /// `Texture "name" "float"|"spectrum"|"color" "class" params…` under `ctm`.
    pub(super) fn define(&mut self, r: &mut Reader, t: &Token, ctm: &DMat4) -> Result<()> {
        let name = r.string()?;
        let ty = r.string()?;
        let class = r.string()?;
        let p = r.params(&format!("Texture \"{name}\" \"{ty}\" \"{class}\""), t)?;
        let kind = match ty.as_str() {
            "float" => Kind::Float,
            "spectrum" | "color" => Kind::Spectrum,
            other => {
                return Err(p.err(format!(
                    "texture type \"{other}\" (expected \"float\" or \"spectrum\")"
                )))
            }
        };
        let mut tex = self.class(&class, kind, &p)?;
        if *ctm != DMat4::IDENTITY {
            // pbrt-v3 inverts the current transform for the 2D mappings but hands it to the
            // 3D ones (IdentityMapping3D) as world-to-texture as it is: a "Scale 0.3" before
            // a noise texture makes its features 1/0.3 times larger there. JSON's
            // `transform` is texture-to-world, so a 3D texture's is the inverse.
            let is_3d = matches!(class.as_str(), "fbm" | "wrinkled" | "windy" | "marble")
                || (class == "checkerboard" && tex.get("dimension") == Some(&json!(3)));
            let m = if is_3d { ctm.inverse() } else { *ctm };
            if !m.is_finite() {
                return Err(p.err("a 3D texture's transform must be invertible".into()));
            }
            tex["transform"] = matrix_json(&m);
        }
        p.unused(&mut r.warnings, "not used by parallax");
        let base = match kind {
            Kind::Float => format!("float:{name}"),
            Kind::Spectrum => name.clone(),
        };
        let mut json_name = base.clone();
        let mut n = 1;
        while self.json.contains_key(&json_name) {
            n += 1;
            json_name = format!("{base}#{n}");
        }
        self.json.insert(json_name.clone(), tex);
        self.current.insert((kind, name), json_name);
        Ok(())
    }

    /// The JSON object of a texture of `class`.
    fn class(&self, class: &str, kind: Kind, p: &Params) -> Result<Value> {
        let mut tex = json!({"type": class});
        let mut put = |key: &str, v: Option<Value>| {
            if let Some(v) = v {
                tex[key] = v;
            }
        };
        let mapped = |put: &mut dyn FnMut(&str, Option<Value>)| -> Result<()> {
            for &key in mapping_keys(p) {
                put(key, plain(p, key)?);
            }
            Ok(())
        };
        match class {
            "constant" => put("value", Some(self.param(p, "value", kind, 1.0)?)),
            "scale" => {
                put("tex1", Some(self.param(p, "tex1", kind, 1.0)?));
                put("tex2", Some(self.param(p, "tex2", kind, 1.0)?));
            }
            "mix" => {
                put("tex1", Some(self.param(p, "tex1", kind, 0.0)?));
                put("tex2", Some(self.param(p, "tex2", kind, 1.0)?));
                put("amount", Some(self.param(p, "amount", Kind::Float, 0.5)?));
            }
            "checkerboard" => {
                put("tex1", Some(self.param(p, "tex1", kind, 1.0)?));
                put("tex2", Some(self.param(p, "tex2", kind, 0.0)?));
                for key in ["dimension", "aamode"] {
                    put(key, plain(p, key)?);
                }
                mapped(&mut put)?;
            }
            "imagemap" => {
                if p.string("filename").is_none() {
                    return Err(p.err("missing \"string filename\"".into()));
                }
                for key in [
                    "filename",
                    "gamma",
                    "scale",
                    "wrap",
                    "trilinear",
                    "maxanisotropy",
                ] {
                    put(key, plain(p, key)?);
                }
                if kind == Kind::Float {
                    put("luminance", Some(json!(true)));
                }
                mapped(&mut put)?;
            }
            "uv" => mapped(&mut put)?,
            "bilerp" => {
                for key in ["v00", "v01", "v10", "v11"] {
                    put(key, plain(p, key)?);
                }
                mapped(&mut put)?;
            }
            "dots" => {
                // pbrt-v3 hands "inside" to DotsTexture's outside-the-dots argument and
                // "outside" to its inside one (the constructor takes outside first): swapped
                // here, so the picture is pbrt-v3's.
                put("outside", Some(self.param(p, "inside", kind, 1.0)?));
                put("inside", Some(self.param(p, "outside", kind, 0.0)?));
                mapped(&mut put)?;
            }
            "fbm" | "wrinkled" | "marble" => {
                for key in ["octaves", "roughness", "scale", "variation"] {
                    if class == "marble" || matches!(key, "octaves" | "roughness") {
                        put(key, plain(p, key)?);
                    }
                }
            }
            "windy" => {}
            other => return Err(p.err(format!("unsupported texture \"{other}\""))),
        }
        Ok(tex)
    }

    /// A parameter that may be a texture of `kind`: `{"texture": json name}`, or its value
    /// (one number for a float, `[r, g, b]` for a spectrum).
    pub(super) fn param(&self, p: &Params, name: &str, kind: Kind, default: f64) -> Result<Value> {
        // A texture is looked up by name; any other spectrum as pbrt-v3 finds one (a
        // `float Kd`, or an `rgb Kd` of one number, is not found: the default, with a warning).
        let textured = p.items.iter().any(|q| q.name == name && q.ty == "texture");
        match textured.then(|| p.find(name)).flatten() {
            Some(param) => {
                let Values::Strs(v) = &param.values else {
                    unreachable!("texture values are strings")
                };
                let tex = v.first().cloned().unwrap_or_default();
                let key = (kind, tex.clone());
                let found = self.current.get(&key).ok_or_else(|| {
                    let what = match kind {
                        Kind::Float => "float",
                        Kind::Spectrum => "spectrum",
                    };
                    p.err(format!(
                        "\"texture {name}\": no {what} texture named \"{tex}\""
                    ))
                })?;
                Ok(json!({ "texture": found }))
            }
            None => Ok(match kind {
                Kind::Float => json!(p.float(name, default)?),
                Kind::Spectrum => json!(p.spectrum(name, [default; 3])?),
            }),
        }
    }
}

/// A parameter as its JSON value (a number, an array of numbers, a string or a bool), if
/// given.
fn plain(p: &Params, name: &str) -> Result<Option<Value>> {
    let Some(param) = p.find(name) else {
        return Ok(None);
    };
    Ok(Some(match &param.values {
        Values::Nums(v) if v.len() == 1 && param.ty == "integer" => {
            if v[0] < 0.0 || v[0].fract() != 0.0 {
                return Err(p.err(format!(
                    "\"integer {name}\": {} is not a whole number >= 0",
                    v[0]
                )));
            }
            json!(v[0] as u64)
        }
        Values::Nums(v) if v.len() == 1 && !matches!(param.ty.as_str(), "vector" | "point") => {
            json!(v[0])
        }
        Values::Nums(v) => json!(v),
        Values::Strs(v) if param.ty == "texture" => {
            return Err(p.err(format!(
                "\"texture {name}\": a texture is not supported here"
            )))
        }
        Values::Strs(v) => json!(v.first()),
        Values::Bools(v) => json!(v.first()),
    }))
}
