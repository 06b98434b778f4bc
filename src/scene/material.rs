//! Materials with pbrt-v3's semantics: matte (Lambertian or Oren-Nayar), plastic, metal,
//! substrate, mirror, glass (smooth or rough), translucent and uber (the last three, like a
//! `mix` of two materials, are several lobes in one [`crate::scene::bsdf::Bsdf`]).
//!
//! Every function works in the local shading frame (normal = +z), as pbrt's BxDFs do.

use crate::core::error::Result;
use crate::core::params::Params;
use crate::core::plugins::Registry;
use crate::scene::bsdf::Bsdf;
use crate::scene::texture::read::TextureReader;
use crate::scene::texture::{TexRef, TexturePoint, Textures};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// A material's BSDF parameters at one surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// pbrt `matte` (sigma = 0): Lambertian reflection.
    Matte {
        /// Diffuse reflectance.
        kd: Vec3,
    },
    /// pbrt `matte` with sigma > 0: Oren-Nayar reflection (pbrt-v3's OrenNayar).
    OrenNayar {
        /// Diffuse reflectance.
        kd: Vec3,
        /// A = 1 − σ²/(2(σ² + 0.33)).
        a: f32,
        /// B = 0.45 σ²/(σ² + 0.09).
        b: f32,
    },
    /// pbrt `plastic`: Lambertian plus Trowbridge-Reitz microfacet reflection with the
    /// dielectric Fresnel term pbrt-v3 uses (eta 1.5 to 1).
    Plastic {
        /// Diffuse reflectance.
        kd: Vec3,
        /// Glossy reflectance.
        ks: Vec3,
        /// Trowbridge-Reitz alpha (after pbrt's roughness remapping when asked for).
        alpha: f32,
    },
    /// pbrt `metal`: Trowbridge-Reitz microfacet reflection with a conductor's Fresnel term.
    Metal {
        /// Index of refraction, per channel.
        eta: Vec3,
        /// Absorption coefficient, per channel.
        k: Vec3,
        /// Trowbridge-Reitz alpha along the shading frame's two tangents (∂p/∂u's first; after
        /// pbrt's roughness remapping when asked for).
        alpha: Vec2,
    },
    /// pbrt `substrate`: pbrt-v3's FresnelBlend (Ashikhmin and Shirley's glossy coat over a
    /// diffuse base, Schlick's Fresnel term between them), Trowbridge-Reitz.
    Substrate {
        /// Diffuse reflectance of the base.
        kd: Vec3,
        /// Specular reflectance of the coat at normal incidence.
        ks: Vec3,
        /// Trowbridge-Reitz alpha along the shading frame's two tangents (∂p/∂u's first; after
        /// pbrt's roughness remapping when asked for).
        alpha: Vec2,
    },
    /// The glossy lobe of pbrt `uber`: Trowbridge-Reitz microfacet reflection with the
    /// dielectric Fresnel term from outside (pbrt-v3's FresnelDielectric(1, eta)).
    Coat {
        /// Glossy reflectance.
        ks: Vec3,
        /// Trowbridge-Reitz alpha along the shading frame's two tangents (∂p/∂u's first; after
        /// pbrt's roughness remapping when asked for).
        alpha: Vec2,
        /// Index of refraction of the coat.
        eta: f32,
    },
    /// pbrt `uber`: a pass-through lobe where `opacity` < 1, then Lambertian `kd`, a glossy
    /// coat `ks`, specular reflection `kr` and specular transmission `kt`, each scaled by
    /// the opacity; [`crate::scene::bsdf::Bsdf::of`] makes its lobes.
    Uber {
        /// Diffuse reflectance.
        kd: Vec3,
        /// Glossy reflectance.
        ks: Vec3,
        /// Specular reflectance.
        kr: Vec3,
        /// Specular transmittance.
        kt: Vec3,
        /// Trowbridge-Reitz alpha of the glossy lobe, along the two tangents.
        alpha: Vec2,
        /// Index of refraction.
        eta: f32,
        /// Opacity per channel (1: opaque).
        opacity: Vec3,
    },
    /// pbrt `mirror`: perfect specular reflection, no Fresnel.
    Mirror {
        /// Reflectance.
        kr: Vec3,
    },
    /// pbrt `glass` with zero roughness: specular reflection and transmission, dielectric Fresnel.
    Glass {
        /// Reflectance scale.
        kr: Vec3,
        /// Transmittance scale.
        kt: Vec3,
        /// Index of refraction inside.
        eta: f32,
    },
    /// pbrt `glass` with roughness: pbrt-v3's MicrofacetReflection (a [`Material::Coat`]
    /// lobe) and MicrofacetTransmission, Trowbridge-Reitz.
    RoughGlass {
        /// Reflectance scale.
        kr: Vec3,
        /// Transmittance scale.
        kt: Vec3,
        /// Trowbridge-Reitz alpha along the shading frame's two tangents (∂p/∂u's first; after
        /// pbrt's roughness remapping when asked for).
        alpha: Vec2,
        /// Index of refraction inside.
        eta: f32,
    },
    /// pbrt `translucent`: Lambertian reflection and transmission of `kd`, and a glossy
    /// reflection and transmission of `ks` (index 1.5), each scaled by `reflect` or
    /// `transmit`.
    Translucent {
        /// Diffuse reflectance and transmittance.
        kd: Vec3,
        /// Glossy reflectance and transmittance.
        ks: Vec3,
        /// Scale of both reflection lobes.
        reflect: Vec3,
        /// Scale of both transmission lobes.
        transmit: Vec3,
        /// Trowbridge-Reitz alpha (after pbrt's roughness remapping when asked for).
        alpha: f32,
    },
    /// A lobe of `translucent`: pbrt-v3's LambertianTransmission.
    DiffuseTransmission {
        /// Transmittance.
        kt: Vec3,
    },
    /// A lobe of rough glass and `translucent`: pbrt-v3's MicrofacetTransmission from
    /// outside index 1 into `eta`, for radiance.
    RoughTransmission {
        /// Transmittance.
        kt: Vec3,
        /// Trowbridge-Reitz alpha along the two tangents.
        alpha: Vec2,
        /// Index of refraction inside.
        eta: f32,
    },
}

/// pbrt-v3's fixed index of refraction of `translucent`.
pub const TRANSLUCENT_ETA: f32 = 1.5;

/// A material parameter that a texture can vary over a surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// Diffuse reflectance.
    Kd,
    /// Glossy reflectance.
    Ks,
    /// Specular reflectance.
    Kr,
    /// Specular transmittance.
    Kt,
    /// Plastic's roughness, remapped to alpha as pbrt does when `remap` is set.
    Roughness {
        /// pbrt's `remaproughness`.
        remap: bool,
    },
    /// The roughness along ∂p/∂u (pbrt's `uroughness`).
    URoughness {
        /// pbrt's `remaproughness`.
        remap: bool,
    },
    /// The roughness along the other tangent (pbrt's `vroughness`).
    VRoughness {
        /// pbrt's `remaproughness`.
        remap: bool,
    },
    /// Matte's Oren-Nayar sigma, degrees (0: Lambertian).
    Sigma,
    /// Uber's opacity.
    Opacity,
    /// Translucent's reflection scale.
    Reflect,
    /// Translucent's transmission scale.
    Transmit,
}

/// A material as the scene gives it: constant parameters, and the textures that replace some
/// of them at each surface point.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceMaterial {
    /// The material with its constant parameters (placeholders where a texture drives one).
    pub base: Material,
    /// The textured parameters, applied in order.
    pub textures: Vec<(Slot, TexRef)>,
    /// For pbrt-v3's `mix`, its two materials and the weights (then `base` and `textures`
    /// are the first's, unused).
    pub mix: Option<Box<SurfaceMix>>,
    /// A bump map: the float texture whose value displaces the surface along its shading
    /// normal (pbrt-v3's `bumpmap`), tilting the normal by the displacement's slope.
    pub bump: Option<TexRef>,
}

/// The two halves of a `mix` ([`SurfaceMaterial::mix`]); either may be a mix itself.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceMix {
    /// The first material, scaled by `amount`.
    pub first: SurfaceMaterial,
    /// The second material, scaled by 1 − `amount`.
    pub second: SurfaceMaterial,
    /// The first material's weight per channel, clamped to [0, 1] where evaluated.
    pub amount: TexRef,
}

impl From<Material> for SurfaceMaterial {
    fn from(base: Material) -> Self {
        SurfaceMaterial {
            base,
            textures: Vec::new(),
            mix: None,
            bump: None,
        }
    }
}

impl SurfaceMaterial {
    /// Creates a material from its JSON object, looking its `type` up in [`MATERIALS`];
    /// textured parameters are read through `tex`.
    pub fn from_params(p: &Params, tex: &mut TextureReader) -> Result<Self> {
        let (_, create) = p.plugin(&MATERIALS)?;
        let mut bound = Bound {
            tex,
            textures: Vec::new(),
        };
        let base = create(p, &mut bound)?;
        let bump = match p.get("bump") {
            Some(_) => Some(bound.tex.float(p, "bump", 0.0)?),
            None => None,
        };
        Ok(SurfaceMaterial {
            base,
            textures: bound.textures,
            mix: None,
            bump,
        })
    }

    /// pbrt-v3's `mix` of `first` and `second` (either may be a mix), `first` weighted by
    /// `amount`.
    pub fn mix(first: SurfaceMaterial, second: SurfaceMaterial, amount: TexRef) -> Self {
        SurfaceMaterial {
            base: first.base,
            textures: Vec::new(),
            mix: Some(Box::new(SurfaceMix {
                first,
                second,
                amount,
            })),
            bump: None,
        }
    }

    /// Whether some point of it may be anisotropic (unequal alphas, or u and v roughness
    /// textures), so that its shading frames may need ∂p/∂u.
    pub fn may_be_anisotropic(&self) -> bool {
        match self.mix.as_deref() {
            Some(m) => m.first.may_be_anisotropic() || m.second.may_be_anisotropic(),
            None => {
                self.base.is_anisotropic()
                    || self.textures.iter().any(|(slot, _)| {
                        matches!(slot, Slot::URoughness { .. } | Slot::VRoughness { .. })
                    })
            }
        }
    }

    /// The bump map that shapes the shading normal: a mix's first material's, as pbrt-v3's
    /// MixMaterial shades with the first's geometry (the second's bump map bends nothing).
    pub fn bump_map(&self) -> Option<TexRef> {
        match self.mix.as_deref() {
            Some(m) => m.first.bump_map(),
            None => self.bump,
        }
    }

    /// Whether any part of the material has a delta lobe.
    pub fn is_specular(&self) -> bool {
        match self.mix.as_deref() {
            Some(m) => m.first.is_specular() || m.second.is_specular(),
            None => self.base.is_specular(),
        }
    }

    /// Whether evaluating it at a point reads textures (and so the point's (u, v)).
    pub fn is_textured(&self) -> bool {
        match self.mix.as_deref() {
            Some(m) => {
                m.first.is_textured()
                    || m.second.is_textured()
                    || matches!(m.amount, TexRef::Texture(_))
            }
            None => !self.textures.is_empty() || self.bump.is_some(),
        }
    }

    /// The most parts its [`Bsdf`] can have at a point: an untextured material's own count;
    /// a textured one may gain lobes where a texture makes them non-black (uber 5,
    /// translucent 4, glass 2 where its roughness makes it rough glass).
    pub fn max_parts(&self) -> usize {
        match self.mix.as_deref() {
            Some(m) => m.first.max_parts() + m.second.max_parts(),
            None if self.textures.is_empty() => Bsdf::of(&self.base).parts().count(),
            None => match self.base {
                Material::Uber { .. } => 5,
                Material::Translucent { .. } => 4,
                Material::Glass { .. } | Material::RoughGlass { .. } => 2,
                _ => 1,
            },
        }
    }

    /// The material at a surface point: its textures evaluated there.
    pub fn at(&self, textures: &Textures, at: &TexturePoint) -> Material {
        let mut m = self.base;
        for &(slot, r) in &self.textures {
            let v = match slot {
                Slot::Roughness { .. } | Slot::Sigma => Vec3::splat(textures.eval_float(r, at)),
                _ => textures.eval(r, at),
            };
            m.set(slot, v);
        }
        m
    }
}

/// What a constructor reads its parameters through: a constant comes back as itself, a
/// texture as the default (a placeholder) with the texture recorded for its slot.
pub struct Bound<'a> {
    tex: &'a mut TextureReader,
    textures: Vec<(Slot, TexRef)>,
}

impl Bound<'_> {
    /// A spectrum parameter (`[r, g, b]`, a number, or a texture).
    pub fn rgb(
        &mut self,
        p: &Params,
        key: &'static str,
        slot: Slot,
        default: Vec3,
    ) -> Result<Vec3> {
        let r = self.tex.spectrum(p, key, default)?;
        Ok(self.keep(slot, r, default))
    }

    /// A float parameter (a number, or a texture).
    pub fn float(
        &mut self,
        p: &Params,
        key: &'static str,
        slot: Slot,
        default: f32,
    ) -> Result<f32> {
        let r = self.tex.float(p, key, default)?;
        Ok(self.keep(slot, r, Vec3::splat(default)).x)
    }

    fn keep(&mut self, slot: Slot, r: TexRef, default: Vec3) -> Vec3 {
        match r {
            TexRef::Value(v) => v,
            TexRef::Texture(_) => {
                self.textures.push((slot, r));
                default
            }
        }
    }
}

/// A material constructor: the material's JSON object, read through [`Bound`].
pub type MaterialConstructor = fn(&Params, &mut Bound) -> Result<Material>;

/// The material types accepted in `"type"`, pbrt-v3's names and defaults.
pub const MATERIALS: Registry<MaterialConstructor> = Registry {
    kind: "material",
    entries: &[
        ("matte", matte),
        ("plastic", plastic),
        ("metal", metal),
        ("substrate", substrate),
        ("mirror", mirror),
        ("glass", glass),
        ("translucent", translucent),
        ("uber", uber),
    ],
    aliases: &[],
};

/// `kd` and `sigma` (degrees, default 0: Lambertian; else Oren-Nayar, as pbrt-v3 chooses).
fn matte(p: &Params, b: &mut Bound) -> Result<Material> {
    let kd = b.rgb(p, "kd", Slot::Kd, Vec3::splat(0.5))?;
    let sigma = b.float(p, "sigma", Slot::Sigma, 0.0)?;
    if !(sigma >= 0.0 && sigma.is_finite()) {
        return Err(p.error("sigma", format!("must be >= 0 degrees, found {sigma}")));
    }
    let mut m = Material::Matte { kd };
    m.set(Slot::Sigma, Vec3::splat(sigma));
    Ok(m)
}

/// Oren-Nayar's A and B of sigma in degrees.
fn oren_nayar_ab(sigma: f32) -> (f32, f32) {
    let s2 = sigma.to_radians() * sigma.to_radians();
    (1.0 - s2 / (2.0 * (s2 + 0.33)), 0.45 * s2 / (s2 + 0.09))
}

/// pbrt-v3's OrenNayar::f without R/π: A + B·max(0, cos(φi − φo))·sin α·tan β.
fn oren_nayar(wo: Vec3, wi: Vec3, a: f32, b: f32) -> f32 {
    let sin_theta = |w: Vec3| (1.0 - w.z * w.z).max(0.0).sqrt();
    let (sin_i, sin_o) = (sin_theta(wi), sin_theta(wo));
    let mut max_cos = 0.0;
    if sin_i > 1e-4 && sin_o > 1e-4 {
        let phi = |w: Vec3, s: f32| {
            let c = if s == 0.0 {
                1.0
            } else {
                (w.x / s).clamp(-1.0, 1.0)
            };
            let n = if s == 0.0 {
                0.0
            } else {
                (w.y / s).clamp(-1.0, 1.0)
            };
            (c, n)
        };
        let ((cos_i, sin_pi), (cos_o, sin_po)) = (phi(wi, sin_i), phi(wo, sin_o));
        max_cos = (cos_i * cos_o + sin_pi * sin_po).max(0.0);
    }
    let (sin_alpha, tan_beta) = if wi.z.abs() > wo.z.abs() {
        (sin_o, sin_i / wi.z.abs())
    } else {
        (sin_i, sin_o / wo.z.abs())
    };
    a + b * max_cos * sin_alpha * tan_beta
}

fn plastic(p: &Params, b: &mut Bound) -> Result<Material> {
    let mut m = Material::Plastic {
        kd: b.rgb(p, "kd", Slot::Kd, Vec3::splat(0.25))?,
        ks: b.rgb(p, "ks", Slot::Ks, Vec3::splat(0.25))?,
        alpha: 0.0,
    };
    roughness(p, b, 0.1, &mut m)?;
    Ok(m)
}

/// Reads `roughness` (a number or a texture; `default`) and `remap_roughness` (true) into
/// `m`'s alpha.
fn roughness(p: &Params, b: &mut Bound, default: f32, m: &mut Material) -> Result<()> {
    let remap = p.bool("remap_roughness", true)?;
    let roughness = b.float(p, "roughness", Slot::Roughness { remap }, default)?;
    if roughness < 0.0 {
        return Err(p.error("roughness", format!("must be >= 0, found {roughness}")));
    }
    m.set(Slot::Roughness { remap }, Vec3::splat(roughness));
    Ok(())
}

/// pbrt-v3's copper (its CopperN and CopperK spectra, as its RGBSpectrum::FromSampled turns
/// them into RGB): the metal's default `eta` and `k`.
const COPPER_ETA: Vec3 = Vec3::new(0.199990, 0.922086, 1.099876);
const COPPER_K: Vec3 = Vec3::new(3.904638, 2.447633, 2.137651);

/// `eta`, `k` (pbrt-v3's copper), `roughness` (0.01) or equal `uroughness` and `vroughness`,
/// `remap_roughness` (true).
fn metal(p: &Params, b: &mut Bound) -> Result<Material> {
    let mut m = Material::Metal {
        eta: p.vec3("eta", COPPER_ETA)?,
        k: p.vec3("k", COPPER_K)?,
        alpha: Vec2::ZERO,
    };
    uv_roughness(p, b, 0.01, &mut m)?;
    Ok(m)
}

/// pbrt-v3's uber defaults: `kd` 0.25, `ks` 0.25, `kr` 0, `kt` 0, `roughness` 0.1 (or equal
/// `uroughness` and `vroughness`, `remap_roughness` true), `eta` 1.5, `opacity` 1.
fn uber(p: &Params, b: &mut Bound) -> Result<Material> {
    let eta = p.positive_f32("eta", 1.5)?;
    let mut m = Material::Uber {
        kd: b.rgb(p, "kd", Slot::Kd, Vec3::splat(0.25))?,
        ks: b.rgb(p, "ks", Slot::Ks, Vec3::splat(0.25))?,
        kr: b.rgb(p, "kr", Slot::Kr, Vec3::ZERO)?,
        kt: b.rgb(p, "kt", Slot::Kt, Vec3::ZERO)?,
        alpha: Vec2::ZERO,
        eta,
        opacity: b.rgb(p, "opacity", Slot::Opacity, Vec3::ONE)?,
    };
    uv_roughness(p, b, 0.1, &mut m)?;
    Ok(m)
}

/// `kd` (0.5), `ks` (0.5), `roughness` (0.1) or equal `uroughness` and `vroughness`,
/// `remap_roughness` (true): pbrt-v3's defaults.
fn substrate(p: &Params, b: &mut Bound) -> Result<Material> {
    let mut m = Material::Substrate {
        kd: b.rgb(p, "kd", Slot::Kd, Vec3::splat(0.5))?,
        ks: b.rgb(p, "ks", Slot::Ks, Vec3::splat(0.5))?,
        alpha: Vec2::ZERO,
    };
    uv_roughness(p, b, 0.1, &mut m)?;
    Ok(m)
}

/// Reads `roughness` (a number or a texture; `default`), or `uroughness` and `vroughness`
/// (each a number or a texture; either missing takes `roughness`, as pbrt-v3's), with
/// `remap_roughness` (true), into `m`'s two alphas.
fn uv_roughness(p: &Params, b: &mut Bound, default: f32, m: &mut Material) -> Result<()> {
    if p.get("uroughness").is_none() && p.get("vroughness").is_none() {
        return roughness(p, b, default, m);
    }
    let remap = p.bool("remap_roughness", true)?;
    let fallback = p.f32("roughness", default)?;
    for (key, slot) in [
        ("uroughness", Slot::URoughness { remap }),
        ("vroughness", Slot::VRoughness { remap }),
    ] {
        let r = b.float(p, key, slot, fallback)?;
        if r < 0.0 {
            return Err(p.error(key, format!("must be >= 0, found {r}")));
        }
        m.set(slot, Vec3::splat(r));
    }
    Ok(())
}

fn mirror(p: &Params, b: &mut Bound) -> Result<Material> {
    Ok(Material::Mirror {
        kr: b.rgb(p, "kr", Slot::Kr, Vec3::splat(0.9))?,
    })
}

/// `kr` (1), `kt` (1), `eta` (1.5), and `roughness` (0: smooth) or `uroughness` and
/// `vroughness` (numbers where they differ), `remap_roughness` (true): pbrt-v3's defaults.
/// Smooth wherever the roughness is 0, as pbrt-v3 decides per point.
fn glass(p: &Params, b: &mut Bound) -> Result<Material> {
    let mut m = Material::Glass {
        kr: b.rgb(p, "kr", Slot::Kr, Vec3::ONE)?,
        kt: b.rgb(p, "kt", Slot::Kt, Vec3::ONE)?,
        eta: p.positive_f32("eta", 1.5)?,
    };
    if p.get("uroughness").is_none() && p.get("vroughness").is_none() {
        roughness(p, b, 0.0, &mut m)?;
        return Ok(m);
    }
    // pbrt-v3's glass: each of uroughness and vroughness 0 where missing.
    let (u, v) = (p.f32("uroughness", 0.0)?, p.f32("vroughness", 0.0)?);
    if u != v {
        return anisotropic_glass(p, m, [u, v]);
    }
    if u < 0.0 {
        return Err(p.error("uroughness", format!("must be >= 0, found {u}")));
    }
    let remap = p.bool("remap_roughness", true)?;
    m.set(Slot::Roughness { remap }, Vec3::splat(u));
    Ok(m)
}

/// pbrt-v3's rough glass with unequal `uroughness` and `vroughness` (numbers: smooth or
/// rough is decided once here, as neither is 0 at every point).
fn anisotropic_glass(p: &Params, m: Material, uv: [f32; 2]) -> Result<Material> {
    let Material::Glass { kr, kt, eta } = m else {
        unreachable!("made as glass")
    };
    let remap = p.bool("remap_roughness", true)?;
    for (key, r) in ["uroughness", "vroughness"].into_iter().zip(uv) {
        if r < 0.0 || r.is_nan() {
            return Err(p.error(key, format!("must be >= 0, found {r}")));
        }
    }
    let alpha = Vec2::new(alpha_of(uv[0], remap), alpha_of(uv[1], remap));
    Ok(Material::RoughGlass { kr, kt, alpha, eta })
}

/// `kd` (0.25), `ks` (0.25), `reflect` (0.5), `transmit` (0.5), `roughness` (0.1),
/// `remap_roughness` (true): pbrt-v3's defaults.
fn translucent(p: &Params, b: &mut Bound) -> Result<Material> {
    let mut m = Material::Translucent {
        kd: b.rgb(p, "kd", Slot::Kd, Vec3::splat(0.25))?,
        ks: b.rgb(p, "ks", Slot::Ks, Vec3::splat(0.25))?,
        reflect: b.rgb(p, "reflect", Slot::Reflect, Vec3::splat(0.5))?,
        transmit: b.rgb(p, "transmit", Slot::Transmit, Vec3::splat(0.5))?,
        alpha: 0.0,
    };
    roughness(p, b, 0.1, &mut m)?;
    Ok(m)
}

/// Trowbridge-Reitz alpha of a roughness, remapped or not; at least 0.001, as pbrt-v3's
/// TrowbridgeReitzDistribution keeps it.
fn alpha_of(roughness: f32, remap: bool) -> f32 {
    let alpha = if remap {
        roughness_to_alpha(roughness)
    } else {
        roughness
    };
    alpha.max(1e-3)
}

/// pbrt-v3's TrowbridgeReitzDistribution::RoughnessToAlpha.
pub fn roughness_to_alpha(roughness: f32) -> f32 {
    let x = roughness.max(1e-3).ln();
    1.62142 + 0.819955 * x + 0.1734 * x * x + 0.0171201 * x * x * x + 0.000640711 * x * x * x * x
}

/// pbrt-v3's FrDielectric: unpolarized Fresnel reflectance of a dielectric interface.
pub fn fresnel_dielectric(cos_theta_i: f32, eta_i: f32, eta_t: f32) -> f32 {
    let mut cos_i = cos_theta_i.clamp(-1.0, 1.0);
    let (mut eta_i, mut eta_t) = (eta_i, eta_t);
    if cos_i <= 0.0 {
        std::mem::swap(&mut eta_i, &mut eta_t);
        cos_i = cos_i.abs();
    }
    let sin_i = (1.0 - cos_i * cos_i).max(0.0).sqrt();
    let sin_t = eta_i / eta_t * sin_i;
    if sin_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t * sin_t).max(0.0).sqrt();
    let r_parl = (eta_t * cos_i - eta_i * cos_t) / (eta_t * cos_i + eta_i * cos_t);
    let r_perp = (eta_i * cos_i - eta_t * cos_t) / (eta_i * cos_i + eta_t * cos_t);
    0.5 * (r_parl * r_parl + r_perp * r_perp)
}

/// Trowbridge-Reitz (GGX) normal distribution D(wh), of alphas `a` along the local x and y.
fn tr_d(wh: Vec3, a: Vec2) -> f32 {
    let cos2 = wh.z * wh.z;
    let tan2 = (1.0 - cos2).max(0.0) / cos2;
    if !tan2.is_finite() {
        return 0.0;
    }
    let e = if a.x == a.y {
        1.0 + tan2 / (a.x * a.x)
    } else {
        let (cos2_phi, sin2_phi) = cos2_sin2_phi(wh);
        1.0 + (cos2_phi / (a.x * a.x) + sin2_phi / (a.y * a.y)) * tan2
    };
    1.0 / (PI * a.x * a.y * cos2 * cos2 * e * e)
}

/// cos²φ and sin²φ of a local direction (pbrt's Cos2Phi, Sin2Phi: 1 and 0 along z).
fn cos2_sin2_phi(w: Vec3) -> (f32, f32) {
    let sin_theta = (1.0 - w.z * w.z).max(0.0).sqrt();
    if sin_theta == 0.0 {
        return (1.0, 0.0);
    }
    let c = (w.x / sin_theta).clamp(-1.0, 1.0);
    let s = (w.y / sin_theta).clamp(-1.0, 1.0);
    (c * c, s * s)
}

/// Smith's Λ(w) for Trowbridge-Reitz, with the alpha `a` gives w's azimuth.
fn tr_lambda(w: Vec3, a: Vec2) -> f32 {
    let cos2 = w.z * w.z;
    let tan2 = (1.0 - cos2).max(0.0) / cos2;
    if !tan2.is_finite() {
        return 0.0;
    }
    let alpha2 = if a.x == a.y {
        a.x * a.x
    } else {
        let (cos2_phi, sin2_phi) = cos2_sin2_phi(w);
        cos2_phi * a.x * a.x + sin2_phi * a.y * a.y
    };
    0.5 * (-1.0 + (1.0 + alpha2 * tan2).sqrt())
}

/// A specular lobe's sampled direction and value f / |cos θi| already folded in (pbrt returns
/// f with the 1/|cos| inside; the integrator's |cos| cancels it).
#[derive(Clone, Copy, Debug)]
pub struct SpecularSample {
    /// Incident direction, local frame.
    pub wi: Vec3,
    /// BSDF value divided by pdf (pdf = 1 for a delta lobe), including 1/|cos θi|.
    pub f: Vec3,
}

impl Material {
    /// With `slot` set to `v` (a float slot reads `v.x`); a slot the material lacks is left.
    /// A textured sigma of 0 makes the matte Lambertian, as pbrt-v3 decides per point.
    pub fn set(&mut self, slot: Slot, v: Vec3) {
        match (slot, self) {
            (Slot::Kd, Material::Matte { kd })
            | (Slot::Kd, Material::OrenNayar { kd, .. })
            | (Slot::Kd, Material::Plastic { kd, .. })
            | (Slot::Kd, Material::Substrate { kd, .. })
            | (Slot::Kd, Material::Uber { kd, .. })
            | (Slot::Kd, Material::Translucent { kd, .. }) => *kd = v.max(Vec3::ZERO),
            (Slot::Ks, Material::Plastic { ks, .. })
            | (Slot::Ks, Material::Substrate { ks, .. })
            | (Slot::Ks, Material::Coat { ks, .. })
            | (Slot::Ks, Material::Uber { ks, .. })
            | (Slot::Ks, Material::Translucent { ks, .. }) => *ks = v.max(Vec3::ZERO),
            (Slot::Kr, Material::Mirror { kr })
            | (Slot::Kr, Material::Glass { kr, .. })
            | (Slot::Kr, Material::RoughGlass { kr, .. })
            | (Slot::Kr, Material::Uber { kr, .. }) => *kr = v.max(Vec3::ZERO),
            (Slot::Kt, Material::Glass { kt, .. })
            | (Slot::Kt, Material::RoughGlass { kt, .. })
            | (Slot::Kt, Material::Uber { kt, .. }) => *kt = v.max(Vec3::ZERO),
            (Slot::Reflect, Material::Translucent { reflect, .. }) => *reflect = v.max(Vec3::ZERO),
            (Slot::Transmit, Material::Translucent { transmit, .. }) => {
                *transmit = v.max(Vec3::ZERO)
            }
            (
                Slot::Roughness { remap },
                m @ (Material::Glass { .. } | Material::RoughGlass { .. }),
            ) => {
                let (kr, kt, eta) = match *m {
                    Material::Glass { kr, kt, eta } | Material::RoughGlass { kr, kt, eta, .. } => {
                        (kr, kt, eta)
                    }
                    _ => unreachable!("matched above"),
                };
                // pbrt-v3's glass is smooth exactly where its roughness is 0.
                let r = v.x.max(0.0);
                *m = if r == 0.0 {
                    Material::Glass { kr, kt, eta }
                } else {
                    let alpha = Vec2::splat(alpha_of(r, remap));
                    Material::RoughGlass { kr, kt, alpha, eta }
                };
            }
            (Slot::Opacity, Material::Uber { opacity, .. }) => {
                *opacity = v.clamp(Vec3::ZERO, Vec3::ONE)
            }
            (Slot::Roughness { remap }, Material::Plastic { alpha, .. })
            | (Slot::Roughness { remap }, Material::Translucent { alpha, .. }) => {
                *alpha = alpha_of(v.x.max(0.0), remap)
            }
            (Slot::Roughness { remap }, Material::Metal { alpha, .. })
            | (Slot::Roughness { remap }, Material::Substrate { alpha, .. })
            | (Slot::Roughness { remap }, Material::Coat { alpha, .. })
            | (Slot::Roughness { remap }, Material::Uber { alpha, .. }) => {
                *alpha = Vec2::splat(alpha_of(v.x.max(0.0), remap))
            }
            (Slot::URoughness { remap }, Material::Metal { alpha, .. })
            | (Slot::URoughness { remap }, Material::Substrate { alpha, .. })
            | (Slot::URoughness { remap }, Material::Uber { alpha, .. }) => {
                alpha.x = alpha_of(v.x.max(0.0), remap)
            }
            (Slot::VRoughness { remap }, Material::Metal { alpha, .. })
            | (Slot::VRoughness { remap }, Material::Substrate { alpha, .. })
            | (Slot::VRoughness { remap }, Material::Uber { alpha, .. }) => {
                alpha.y = alpha_of(v.x.max(0.0), remap)
            }
            (Slot::Sigma, m @ (Material::Matte { .. } | Material::OrenNayar { .. })) => {
                let kd = match *m {
                    Material::Matte { kd } | Material::OrenNayar { kd, .. } => kd,
                    _ => unreachable!("matched above"),
                };
                let sigma = v.x.max(0.0);
                *m = if sigma == 0.0 {
                    Material::Matte { kd }
                } else {
                    let (a, b) = oren_nayar_ab(sigma);
                    Material::OrenNayar { kd, a, b }
                };
            }
            _ => {}
        }
    }

    /// How many BxDFs pbrt-v3 gives the material (its non-black lobes; glass one
    /// FresnelSpecular, as pbrt-v3 builds it where several lobes are allowed).
    pub fn lobes(&self) -> u32 {
        match *self {
            Material::Matte { kd } | Material::OrenNayar { kd, .. } => (kd != Vec3::ZERO) as u32,
            Material::Plastic { kd, ks, .. } => {
                (kd != Vec3::ZERO) as u32 + (ks != Vec3::ZERO) as u32
            }
            Material::Metal { .. } => 1,
            Material::Substrate { kd, ks, .. } => (kd != Vec3::ZERO || ks != Vec3::ZERO) as u32,
            Material::Coat { ks, .. } => (ks != Vec3::ZERO) as u32,
            Material::Uber { .. } | Material::RoughGlass { .. } | Material::Translucent { .. } => {
                self.over_parts(Material::lobes)
            }
            Material::DiffuseTransmission { kt } | Material::RoughTransmission { kt, .. } => {
                (kt != Vec3::ZERO) as u32
            }
            Material::Mirror { kr } => (kr != Vec3::ZERO) as u32,
            Material::Glass { kr, kt, .. } => (kr != Vec3::ZERO || kt != Vec3::ZERO) as u32,
        }
    }

    /// How many specular reflection lobes pbrt-v3 gives the material where it builds glass
    /// as separate reflection and transmission (Whitted).
    pub fn specular_reflection_lobes(&self) -> u32 {
        match *self {
            Material::Mirror { kr } | Material::Glass { kr, .. } => (kr != Vec3::ZERO) as u32,
            Material::Uber { .. } => self.over_parts(Material::specular_reflection_lobes),
            _ => 0,
        }
    }

    /// How many specular transmission lobes (glass with a non-black `kt`).
    pub fn specular_transmission_lobes(&self) -> u32 {
        match *self {
            Material::Glass { kt, .. } => (kt != Vec3::ZERO) as u32,
            Material::Uber { .. } => self.over_parts(Material::specular_transmission_lobes),
            _ => 0,
        }
    }

    /// The sum of `count` over the lobes of a material made of several (uber, rough glass,
    /// translucent).
    fn over_parts(&self, count: fn(&Material) -> u32) -> u32 {
        Bsdf::of(self).parts().map(|(m, _)| count(&m)).sum()
    }

    /// Whether the material has a delta (specular) lobe the integrator must recurse into.
    /// Whether its microfacets are rougher along one tangent than the other, so that the
    /// shading frame's tangents must follow the surface's ∂p/∂u.
    pub fn is_anisotropic(&self) -> bool {
        match *self {
            Material::Metal { alpha, .. }
            | Material::Substrate { alpha, .. }
            | Material::Coat { alpha, .. }
            | Material::Uber { alpha, .. }
            | Material::RoughGlass { alpha, .. }
            | Material::RoughTransmission { alpha, .. } => alpha.x != alpha.y,
            _ => false,
        }
    }

    pub fn is_specular(&self) -> bool {
        match self {
            Material::Mirror { .. } | Material::Glass { .. } => true,
            Material::Uber { .. } => self.over_parts(|m| m.is_specular() as u32) > 0,
            _ => false,
        }
    }

    /// Non-delta BSDF value f(wo, wi), local frame. `reflect` says whether wo and wi lie on
    /// the same side of the geometric surface (pbrt's BSDF::f test).
    #[inline]
    pub fn f(&self, wo: Vec3, wi: Vec3, reflect: bool) -> Vec3 {
        // The commonest lobe (floors and walls) inline at the caller; the rest behind a call.
        match *self {
            Material::Matte { kd } if reflect => kd / PI,
            _ => self.f_lobes(wo, wi, reflect),
        }
    }

    /// [`Material::f`] for every case but a matte reflection, which it answers itself.
    fn f_lobes(&self, wo: Vec3, wi: Vec3, reflect: bool) -> Vec3 {
        match *self {
            Material::Uber { .. } | Material::RoughGlass { .. } | Material::Translucent { .. } => {
                Bsdf::of(self).f(wo, wi, reflect)
            }
            // Transmission lobes count only across the surface, reflection lobes only on wo's side.
            Material::DiffuseTransmission { kt } if !reflect => kt / PI,
            Material::RoughTransmission { kt, alpha, eta } if !reflect => {
                kt * microfacet_transmission(wo, wi, alpha, eta)
            }
            Material::DiffuseTransmission { .. } | Material::RoughTransmission { .. } => Vec3::ZERO,
            _ if !reflect => Vec3::ZERO,
            Material::OrenNayar { kd, a, b } => kd / PI * oren_nayar(wo, wi, a, b),
            Material::Plastic { kd, ks, alpha } => {
                let alpha = Vec2::splat(alpha);
                let mut f = kd / PI;
                if ks != Vec3::ZERO {
                    f += ks * microfacet_reflection(wo, wi, alpha, 1.5, 1.0);
                }
                f
            }
            Material::Metal { eta, k, alpha } => conductor_reflection(wo, wi, alpha, eta, k),
            Material::Substrate { kd, ks, alpha } => fresnel_blend(wo, wi, kd, ks, alpha),
            Material::Coat { ks, alpha, eta } => {
                ks * microfacet_reflection(wo, wi, alpha, 1.0, eta)
            }
            _ => Vec3::ZERO,
        }
    }

    /// The specular reflection lobe (pbrt's SpecularReflection::Sample_f); none for an uber,
    /// whose lobes its [`Bsdf`] picks among.
    pub fn sample_specular_reflection(&self, wo: Vec3) -> Option<SpecularSample> {
        let wi = Vec3::new(-wo.x, -wo.y, wo.z);
        let cos = wi.z.abs();
        let f = match *self {
            Material::Mirror { kr } => kr,
            Material::Glass { kr, eta, .. } => kr * fresnel_dielectric(wi.z, 1.0, eta),
            _ => return None,
        };
        (cos > 0.0 && f != Vec3::ZERO).then(|| SpecularSample { wi, f: f / cos })
    }

    /// The specular transmission lobe (pbrt's SpecularTransmission::Sample_f, radiance mode);
    /// none for an uber, as for reflection.
    pub fn sample_specular_transmission(&self, wo: Vec3) -> Option<SpecularSample> {
        let Material::Glass { kt, eta, .. } = *self else {
            return None;
        };
        let (wi, eta_i, eta_t) = refract_through(wo, eta)?;
        let cos = wi.z.abs();
        let f = kt * (1.0 - fresnel_dielectric(wi.z, 1.0, eta)) * (eta_i * eta_i) / (eta_t * eta_t);
        (cos > 0.0 && f != Vec3::ZERO).then(|| SpecularSample { wi, f: f / cos })
    }

    /// pbrt-v3's BSDF::Sample_f over every lobe, in the local frame: one lobe chosen with
    /// `u.x` among the material's (non-black) lobes, a direction drawn from it, and the BSDF
    /// value and density there. `f` evaluates the non-delta BSDF at the sampled direction as
    /// pbrt's BSDF::f does (its reflection test uses the geometric normal, which only the
    /// caller knows); pbrt-v3 takes a non-delta sample's value from it even for one lobe,
    /// so a direction that the geometric normal puts on the wrong side carries nothing. Glass is one Fresnel-weighted delta lobe (pbrt's FresnelSpecular, which
    /// its path integrator uses). `None` where the sample carries nothing.
    pub fn sample_f(&self, wo: Vec3, u: Vec2, f: impl Fn(Vec3) -> Vec3) -> Option<BsdfSample> {
        match *self {
            Material::Matte { kd } | Material::OrenNayar { kd, .. } => {
                let wi = lambertian_direction(wo, u);
                glossy_sample(kd != Vec3::ZERO, wi, lambertian_pdf(wo, wi), &f)
            }
            Material::Plastic { kd, ks, alpha } => {
                let alpha = Vec2::splat(alpha);
                let lobes = (kd != Vec3::ZERO) as u32 + (ks != Vec3::ZERO) as u32;
                if lobes == 0 {
                    return None;
                }
                let pick = ((u.x * lobes as f32) as u32).min(lobes - 1);
                let remapped = Vec2::new(
                    (u.x * lobes as f32 - pick as f32).min(ONE_MINUS_EPSILON),
                    u.y,
                );
                let diffuse = kd != Vec3::ZERO && pick == 0;
                let wi = match diffuse {
                    true => lambertian_direction(wo, remapped),
                    false => microfacet_direction(wo, remapped, alpha)?,
                };
                glossy_sample(true, wi, self.pdf(wo, wi), &f)
            }
            Material::Uber { .. } | Material::RoughGlass { .. } | Material::Translucent { .. } => {
                Bsdf::of(self).sample_f(wo, u, true, f)
            }
            Material::DiffuseTransmission { kt } => {
                let mut wi = crate::core::sampling::cosine_hemisphere(u);
                if wo.z > 0.0 {
                    wi.z = -wi.z;
                }
                glossy_sample(kt != Vec3::ZERO, wi, self.pdf(wo, wi), &f)
            }
            Material::RoughTransmission { alpha, eta, .. } => {
                let wi = microfacet_refraction(wo, u, alpha, eta)?;
                glossy_sample(true, wi, self.pdf(wo, wi), &f)
            }
            Material::Metal { alpha, .. } | Material::Coat { alpha, .. } => {
                let wi = microfacet_direction(wo, u, alpha)?;
                glossy_sample(true, wi, microfacet_pdf(wo, wi, alpha), &f)
            }
            Material::Substrate { kd, ks, alpha } => {
                if kd == Vec3::ZERO && ks == Vec3::ZERO {
                    return None;
                }
                // pbrt-v3's FresnelBlend::Sample_f: the diffuse base or the coat, half each.
                let wi = if u.x < 0.5 {
                    let u = Vec2::new((2.0 * u.x).min(ONE_MINUS_EPSILON), u.y);
                    lambertian_direction(wo, u)
                } else {
                    let u = Vec2::new((2.0 * (u.x - 0.5)).min(ONE_MINUS_EPSILON), u.y);
                    microfacet_direction(wo, u, alpha)?
                };
                glossy_sample(true, wi, self.pdf(wo, wi), &f)
            }
            Material::Mirror { .. } => {
                let s = self.sample_specular_reflection(wo)?;
                Some(BsdfSample::delta(s.wi, s.f, 1.0))
            }
            Material::Glass { kr, kt, eta } => fresnel_specular(wo, u.x, (kr, kt, eta)),
        }
    }

    /// pbrt-v3's BSDF::Pdf over the non-delta lobes: the mean of their densities at wi.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match *self {
            Material::Matte { kd } | Material::OrenNayar { kd, .. } if kd != Vec3::ZERO => {
                lambertian_pdf(wo, wi)
            }
            Material::Plastic { kd, ks, alpha } => {
                let alpha = Vec2::splat(alpha);
                let mut sum = 0.0;
                let mut lobes = 0;
                if kd != Vec3::ZERO {
                    sum += lambertian_pdf(wo, wi);
                    lobes += 1;
                }
                if ks != Vec3::ZERO {
                    sum += microfacet_pdf(wo, wi, alpha);
                    lobes += 1;
                }
                if lobes == 0 {
                    0.0
                } else {
                    sum / lobes as f32
                }
            }
            Material::Metal { alpha, .. } => microfacet_pdf(wo, wi, alpha),
            Material::Coat { ks, alpha, .. } if ks != Vec3::ZERO => microfacet_pdf(wo, wi, alpha),
            Material::Uber { .. } | Material::RoughGlass { .. } | Material::Translucent { .. } => {
                Bsdf::of(self).pdf(wo, wi)
            }
            Material::DiffuseTransmission { kt } if kt != Vec3::ZERO && wo.z * wi.z <= 0.0 => {
                wi.z.abs() / PI
            }
            Material::RoughTransmission { kt, alpha, eta } if kt != Vec3::ZERO => {
                microfacet_transmission_pdf(wo, wi, alpha, eta)
            }
            Material::Substrate { kd, ks, alpha } if kd != Vec3::ZERO || ks != Vec3::ZERO => {
                0.5 * (lambertian_pdf(wo, wi) + microfacet_pdf(wo, wi, alpha))
            }
            _ => 0.0,
        }
    }

    /// Whether the material has a non-delta lobe (pbrt's NumComponents(~BSDF_SPECULAR) > 0):
    /// only then can light sampling reach it.
    pub fn has_glossy_lobe(&self) -> bool {
        match *self {
            Material::Matte { kd } | Material::OrenNayar { kd, .. } => kd != Vec3::ZERO,
            Material::Plastic { kd, ks, .. } => kd != Vec3::ZERO || ks != Vec3::ZERO,
            Material::Metal { .. } => true,
            Material::Substrate { kd, ks, .. } => kd != Vec3::ZERO || ks != Vec3::ZERO,
            Material::Coat { ks, .. } => ks != Vec3::ZERO,
            Material::DiffuseTransmission { kt } | Material::RoughTransmission { kt, .. } => {
                kt != Vec3::ZERO
            }
            Material::Uber { .. } | Material::RoughGlass { .. } | Material::Translucent { .. } => {
                Bsdf::of(self).has_glossy_lobe()
            }
            Material::Mirror { .. } | Material::Glass { .. } => false,
        }
    }

    /// The index of refraction of a refracting material (glass).
    pub fn refraction_index(&self) -> Option<f32> {
        match *self {
            Material::Glass { eta, .. } | Material::RoughGlass { eta, .. } => Some(eta),
            Material::Translucent { .. } => Some(TRANSLUCENT_ETA),
            Material::Uber { .. } => Bsdf::of(self).refraction_index(),
            _ => None,
        }
    }

    /// Albedo-like colour for simple visualizations.
    pub fn base_color(&self) -> Vec3 {
        match *self {
            Material::Matte { kd } | Material::OrenNayar { kd, .. } => kd,
            Material::Plastic { kd, ks, .. }
            | Material::Substrate { kd, ks, .. }
            | Material::Uber { kd, ks, .. } => kd + ks,
            Material::Coat { ks, .. } => ks,
            Material::Metal { eta, k, .. } => fresnel_conductor(1.0, eta, k),
            Material::Mirror { kr } => kr,
            Material::Glass { kt, .. }
            | Material::RoughGlass { kt, .. }
            | Material::DiffuseTransmission { kt }
            | Material::RoughTransmission { kt, .. } => kt,
            Material::Translucent { kd, ks, .. } => kd + ks,
        }
    }
}

/// The largest f32 below 1 (pbrt's OneMinusEpsilon).
pub const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// A direction drawn from a BSDF, with the BSDF's value and density there.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// Incident direction, local frame.
    pub wi: Vec3,
    /// BSDF value (for a delta lobe: its weight over |cos θi|, as pbrt returns it).
    pub f: Vec3,
    /// Density (for a delta lobe: the probability of choosing it).
    pub pdf: f32,
    /// Whether it came from a delta lobe.
    pub specular: bool,
}

impl BsdfSample {
    /// A sample of a non-delta lobe.
    pub fn glossy(wi: Vec3, f: Vec3, pdf: f32) -> Self {
        BsdfSample {
            wi,
            f,
            pdf,
            specular: false,
        }
    }

    /// A sample of a delta lobe.
    pub fn delta(wi: Vec3, f: Vec3, pdf: f32) -> Self {
        BsdfSample {
            wi,
            f,
            pdf,
            specular: true,
        }
    }
}

/// A non-delta lobe's sample at `wi` with density `pdf`: its value is the whole BSDF's `f`
/// there (pbrt-v3's BSDF::Sample_f); `None` where the lobe is black or the sample carries
/// nothing.
fn glossy_sample(lobe: bool, wi: Vec3, pdf: f32, f: impl Fn(Vec3) -> Vec3) -> Option<BsdfSample> {
    // A NaN density fails the comparison too.
    let positive = pdf > 0.0;
    if !lobe || !positive {
        return None;
    }
    let value = f(wi);
    (value != Vec3::ZERO).then(|| BsdfSample::glossy(wi, value, pdf))
}

/// pbrt's LambertianReflection::Sample_f direction: cosine-weighted, on wo's side.
fn lambertian_direction(wo: Vec3, u: Vec2) -> Vec3 {
    let mut wi = crate::core::sampling::cosine_hemisphere(u);
    if wo.z < 0.0 {
        wi.z = -wi.z;
    }
    wi
}

fn lambertian_pdf(wo: Vec3, wi: Vec3) -> f32 {
    match wo.z * wi.z > 0.0 {
        true => wi.z.abs() / PI,
        false => 0.0,
    }
}

/// pbrt's MicrofacetReflection::Sample_f direction with a Trowbridge-Reitz half vector drawn
/// from D(ωh) cos θh (pbrt-v3's sampleVisibleArea = false: the same expectation as its
/// default visible-normal sampling, with more variance at grazing angles).
fn microfacet_direction(wo: Vec3, u: Vec2, alpha: Vec2) -> Option<Vec3> {
    let wh = half_vector(wo, u, alpha)?;
    let wi = -wo + 2.0 * wo.dot(wh) * wh;
    (wo.z * wi.z > 0.0).then_some(wi)
}

/// A Trowbridge-Reitz half vector drawn from D(ωh) cos θh on wo's side (pbrt-v3's Sample_wh
/// without visible-area sampling); `None` where wo is tangent or faces away from it.
fn half_vector(wo: Vec3, u: Vec2, alpha: Vec2) -> Option<Vec3> {
    if wo.z == 0.0 {
        return None;
    }
    let (phi, alpha2) = if alpha.x == alpha.y {
        (2.0 * PI * u.y, alpha.x * alpha.x)
    } else {
        // pbrt-v3's anisotropic φ, and the alpha of that azimuth.
        let (ax, ay) = (alpha.x, alpha.y);
        let mut phi = (ay / ax * (2.0 * PI * u.y + 0.5 * PI).tan()).atan();
        if u.y > 0.5 {
            phi += PI;
        }
        let (s, c) = phi.sin_cos();
        (phi, 1.0 / (c * c / (ax * ax) + s * s / (ay * ay)))
    };
    let tan2 = alpha2 * u.x / (1.0 - u.x);
    let cos = 1.0 / (1.0 + tan2).sqrt();
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let mut wh = Vec3::new(sin * phi.cos(), sin * phi.sin(), cos);
    if wo.z * wh.z <= 0.0 {
        wh = -wh;
    }
    (wo.dot(wh) >= 0.0).then_some(wh)
}

/// pbrt-v3's MicrofacetTransmission::Sample_f direction: wo refracted through a sampled
/// half vector (from index 1 outside into `eta`).
fn microfacet_refraction(wo: Vec3, u: Vec2, alpha: Vec2, eta: f32) -> Option<Vec3> {
    let wh = half_vector(wo, u, alpha)?;
    let relative = if wo.z > 0.0 { 1.0 / eta } else { eta };
    refract(wo, wh, relative)
}

/// The half vector of a refraction from wo into wi (pbrt-v3's ωo + η ωi with η the index on
/// wi's side over wo's) and η; `None` where it is degenerate.
fn refraction_half_vector(wo: Vec3, wi: Vec3, eta: f32) -> Option<(Vec3, f32)> {
    if wo.z * wi.z > 0.0 || wo.z == 0.0 || wi.z == 0.0 {
        return None;
    }
    let e = if wo.z > 0.0 { eta } else { 1.0 / eta };
    let wh = (wo + wi * e).try_normalize()?;
    Some((wh, e))
}

/// pbrt-v3's MicrofacetTransmission::f (radiance transport) without its transmittance.
fn microfacet_transmission(wo: Vec3, wi: Vec3, alpha: Vec2, eta: f32) -> f32 {
    let Some((wh, e)) = refraction_half_vector(wo, wi, eta) else {
        return 0.0;
    };
    let wh = if wh.z < 0.0 { -wh } else { wh };
    let (o, i) = (wo.dot(wh), wi.dot(wh));
    if o * i > 0.0 {
        return 0.0;
    }
    let fresnel = fresnel_dielectric(o, 1.0, eta);
    let denom = o + e * i;
    let factor = 1.0 / e;
    let g = 1.0 / (1.0 + tr_lambda(wo, alpha) + tr_lambda(wi, alpha));
    let value = tr_d(wh, alpha) * g * e * e * i.abs() * o.abs() * factor * factor
        / (wi.z * wo.z * denom * denom);
    (1.0 - fresnel) * value.abs()
}

/// pbrt-v3's MicrofacetTransmission::Pdf: the half vector's density times dωh/dωi.
fn microfacet_transmission_pdf(wo: Vec3, wi: Vec3, alpha: Vec2, eta: f32) -> f32 {
    let Some((wh, e)) = refraction_half_vector(wo, wi, eta) else {
        return 0.0;
    };
    let (o, i) = (wo.dot(wh), wi.dot(wh));
    if o * i > 0.0 {
        return 0.0;
    }
    let denom = o + e * i;
    tr_d(wh, alpha) * wh.z.abs() * (e * e * i / (denom * denom)).abs()
}

fn microfacet_pdf(wo: Vec3, wi: Vec3, alpha: Vec2) -> f32 {
    if wo.z * wi.z <= 0.0 {
        return 0.0;
    }
    let wh = (wo + wi).normalize_or_zero();
    let d = wo.dot(wh);
    if wh == Vec3::ZERO || d <= 0.0 {
        return 0.0;
    }
    tr_d(wh, alpha) * wh.z.abs() / (4.0 * d)
}

/// pbrt's FresnelSpecular::Sample_f (radiance transport): reflection with the Fresnel
/// probability, else refraction.
fn fresnel_specular(wo: Vec3, u: f32, (kr, kt, eta): (Vec3, Vec3, f32)) -> Option<BsdfSample> {
    let fresnel = fresnel_dielectric(wo.z, 1.0, eta);
    if u < fresnel {
        let wi = Vec3::new(-wo.x, -wo.y, wo.z);
        let f = kr * fresnel / wi.z.abs();
        return (f != Vec3::ZERO).then(|| BsdfSample::delta(wi, f, fresnel));
    }
    let (wi, eta_i, eta_t) = refract_through(wo, eta)?;
    let f = kt * (1.0 - fresnel) * (eta_i * eta_i) / (eta_t * eta_t) / wi.z.abs();
    (f != Vec3::ZERO && wi.z != 0.0).then(|| BsdfSample::delta(wi, f, 1.0 - fresnel))
}

/// pbrt-v3's FresnelBlend::f: the base's diffuse term, dimmed where the coat reflects, plus
/// the coat's microfacet term with Schlick's Fresnel.
fn fresnel_blend(wo: Vec3, wi: Vec3, kd: Vec3, ks: Vec3, alpha: Vec2) -> Vec3 {
    let pow5 = |v: f32| (v * v) * (v * v) * v;
    let (cos_i, cos_o) = (wi.z.abs(), wo.z.abs());
    let diffuse = (28.0 / (23.0 * PI))
        * kd
        * (Vec3::ONE - ks)
        * (1.0 - pow5(1.0 - 0.5 * cos_i))
        * (1.0 - pow5(1.0 - 0.5 * cos_o));
    let wh = wi + wo;
    if wh == Vec3::ZERO {
        return Vec3::ZERO;
    }
    let wh = wh.normalize();
    let schlick = ks + pow5(1.0 - wi.dot(wh)) * (Vec3::ONE - ks);
    let specular = tr_d(wh, alpha) / (4.0 * wi.dot(wh).abs() * cos_i.max(cos_o)) * schlick;
    diffuse + specular
}

/// Torrance-Sparrow reflection of pbrt's MicrofacetReflection, without the Ks scale, with
/// pbrt-v3 plastic's Fresnel (FresnelDielectric(1.5, 1)).
/// pbrt-v3's MicrofacetReflection::f with a dielectric Fresnel term FrDielectric(·, eta_i,
/// eta_t), without its reflectance (plastic passes pbrt's 1.5, 1; uber's coat 1, eta).
fn microfacet_reflection(wo: Vec3, wi: Vec3, alpha: Vec2, eta_i: f32, eta_t: f32) -> f32 {
    let cos_o = wo.z.abs();
    let cos_i = wi.z.abs();
    if cos_o == 0.0 || cos_i == 0.0 {
        return 0.0;
    }
    let wh = wi + wo;
    if wh == Vec3::ZERO {
        return 0.0;
    }
    let wh = wh.normalize();
    let wh_forward = if wh.z < 0.0 { -wh } else { wh };
    let fresnel = fresnel_dielectric(wi.dot(wh_forward), eta_i, eta_t);
    let g = 1.0 / (1.0 + tr_lambda(wo, alpha) + tr_lambda(wi, alpha));
    tr_d(wh, alpha) * g * fresnel / (4.0 * cos_i * cos_o)
}

/// pbrt-v3's FrConductor from outside (η_i = 1): the unpolarized reflectance of a conductor
/// of index `eta` and absorption `k`, per channel.
pub fn fresnel_conductor(cos_theta_i: f32, eta: Vec3, k: Vec3) -> Vec3 {
    let c = cos_theta_i.clamp(-1.0, 1.0);
    let (c2, s2) = (c * c, 1.0 - c * c);
    let (eta2, k2) = (eta * eta, k * k);
    let t0 = eta2 - k2 - Vec3::splat(s2);
    let a2b2 = (t0 * t0 + 4.0 * eta2 * k2).max(Vec3::ZERO).powf(0.5);
    let t1 = a2b2 + Vec3::splat(c2);
    let a = (0.5 * (a2b2 + t0)).max(Vec3::ZERO).powf(0.5);
    let t2 = 2.0 * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = c2 * a2b2 + Vec3::splat(s2 * s2);
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    0.5 * (rp + rs)
}

/// pbrt-v3's MicrofacetReflection with a conductor's Fresnel term.
fn conductor_reflection(wo: Vec3, wi: Vec3, alpha: Vec2, eta: Vec3, k: Vec3) -> Vec3 {
    let (cos_o, cos_i) = (wo.z.abs(), wi.z.abs());
    let wh = wi + wo;
    if cos_o == 0.0 || cos_i == 0.0 || wh == Vec3::ZERO {
        return Vec3::ZERO;
    }
    let wh = wh.normalize();
    let wh_forward = if wh.z < 0.0 { -wh } else { wh };
    let fresnel = fresnel_conductor(wi.dot(wh_forward).abs(), eta, k);
    let g = 1.0 / (1.0 + tr_lambda(wo, alpha) + tr_lambda(wi, alpha));
    fresnel * (tr_d(wh, alpha) * g / (4.0 * cos_i * cos_o))
}

/// `wo` (local frame) refracted through a surface of index `eta` inside, from whichever side
/// it arrives: the direction and the indices (η_i, η_t) on its side and the other; `None` on
/// total internal reflection.
fn refract_through(wo: Vec3, eta: f32) -> Option<(Vec3, f32, f32)> {
    let entering = wo.z > 0.0;
    let (eta_i, eta_t) = if entering { (1.0, eta) } else { (eta, 1.0) };
    let n = if entering { Vec3::Z } else { -Vec3::Z };
    Some((refract(wo, n, eta_i / eta_t)?, eta_i, eta_t))
}

/// Refracts `wi` about `n` (same side as wi) with relative index `eta` = eta_i / eta_t;
/// `None` on total internal reflection.
fn refract(wi: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = n.dot(wi);
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = eta * eta * sin2_i;
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(-wi * eta + n * (eta * cos_i - cos_t))
}

#[cfg(test)]
mod tests {
    use crate::core::params::Params;

    fn read_matte(v: &serde_json::Value) -> Result<SurfaceMaterial> {
        let mut tex = TextureReader::new(std::path::Path::new("."));
        let mut v = v.clone();
        v["type"] = "matte".into();
        let p = Params::new(&v, "m").unwrap();
        let m = SurfaceMaterial::from_params(&p, &mut tex)?;
        p.finish().unwrap();
        Ok(m)
    }

    fn material(v: serde_json::Value) -> Material {
        read_matte(&v).unwrap().base
    }

    #[test]
    fn oren_nayar_follows_pbrt_v3s_formula() {
        assert_eq!(
            material(serde_json::json!({"kd": 0.5, "sigma": 0})),
            Material::Matte {
                kd: Vec3::splat(0.5)
            }
        );
        let m = material(serde_json::json!({"kd": 0.5, "sigma": 20}));
        let s2 = 20f32.to_radians().powi(2);
        let (a, b) = (1.0 - s2 / (2.0 * (s2 + 0.33)), 0.45 * s2 / (s2 + 0.09));
        let kd = 0.5 / PI;
        let dir = |theta: f32, phi: f32| {
            let (t, p) = (theta.to_radians(), phi.to_radians());
            Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
        };
        let f = |wo, wi| m.f(wo, wi, true).x;
        // At the normal: no retro-reflection term.
        assert!((f(Vec3::Z, Vec3::Z) - kd * a).abs() < 1e-6);
        // θo = 60°, θi = 30°, same azimuth: α = 60°, β = 30°, cos Δφ = 1.
        let expect = kd * (a + b * 60f32.to_radians().sin() * 30f32.to_radians().tan());
        assert!((f(dir(60.0, 0.0), dir(30.0, 0.0)) - expect).abs() < 1e-6);
        // Reciprocal; opposite azimuths add nothing; transmission is zero.
        for (wo, wi) in [
            (dir(70.0, 10.0), dir(20.0, 40.0)),
            (dir(5.0, 0.0), dir(85.0, 200.0)),
        ] {
            assert!((f(wo, wi) - f(wi, wo)).abs() < 1e-6);
        }
        assert!((f(dir(60.0, 0.0), dir(30.0, 180.0)) - kd * a).abs() < 1e-6);
        assert_eq!(m.f(Vec3::Z, -Vec3::Z, false), Vec3::ZERO);
        // Sampling: cosine-weighted, the value is f.
        let s = m
            .sample_f(dir(40.0, 0.0), Vec2::new(0.3, 0.7), |wi| {
                m.f(dir(40.0, 0.0), wi, true)
            })
            .unwrap();
        assert!((s.f - m.f(dir(40.0, 0.0), s.wi, true)).length() < 1e-6);
        assert!((s.pdf - s.wi.z / PI).abs() < 1e-6);
        let bad = serde_json::json!({"sigma": -1});
        assert!(read_matte(&bad)
            .unwrap_err()
            .to_string()
            .contains("m.sigma"));
    }

    use super::*;

    #[test]
    fn substrate_follows_fresnel_blend_and_samples_its_own_density() {
        let (kd, ks, alpha) = (Vec3::new(0.6, 0.3, 0.1), Vec3::splat(0.2), 0.3);
        let m = Material::Substrate {
            kd,
            ks,
            alpha: Vec2::splat(alpha),
        };
        // At normal incidence: 28/(23π)·kd·(1 − ks)·(1 − 0.5⁵)² + ks·D(z)/4, D(z) = 1/(πα²).
        let base = 28.0 / (23.0 * PI) * kd * (Vec3::ONE - ks) * (1.0 - 0.5f32.powi(5)).powi(2);
        let expect = base + ks / (4.0 * PI * alpha * alpha);
        assert!((m.f(Vec3::Z, Vec3::Z, true) - expect).length() < 1e-5);
        // ∫ f cos over the hemisphere, by quadrature and by importance sampling (each sample's
        // density the material's own pdf at its direction).
        let wo = Vec3::new(0.5, 0.1, 0.86).normalize();
        let n = 400;
        let mut quadrature = Vec3::ZERO;
        for i in 0..n {
            for j in 0..n {
                let (ct, phi) = (
                    (i as f32 + 0.5) / n as f32,
                    2.0 * PI * (j as f32 + 0.5) / n as f32,
                );
                let st = (1.0 - ct * ct).sqrt();
                let wi = Vec3::new(st * phi.cos(), st * phi.sin(), ct);
                quadrature += m.f(wo, wi, true) * ct * (2.0 * PI / (n * n) as f32);
            }
        }
        let mut sampled = Vec3::ZERO;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                if let Some(s) = m.sample_f(wo, u, |wi| m.f(wo, wi, true)) {
                    assert!((s.pdf - m.pdf(wo, s.wi)).abs() <= 1e-5 * s.pdf, "{u}");
                    sampled += s.f * s.wi.z.abs() / s.pdf / (n * n) as f32;
                }
            }
        }
        let rel = (sampled - quadrature).abs() / quadrature;
        assert!(rel.max_element() < 0.01, "{sampled} against {quadrature}");
        // uroughness and vroughness are the two alphas, remapped; glass refuses them unequal.
        let read = |v: serde_json::Value| {
            let p = Params::new(&v, "m").unwrap();
            let mut tex = TextureReader::new(std::path::Path::new("."));
            SurfaceMaterial::from_params(&p, &mut tex)
        };
        let m =
            read(serde_json::json!({"type": "substrate", "uroughness": 0.1, "vroughness": 0.2}));
        let Material::Substrate { alpha, .. } = m.unwrap().base else {
            panic!("a substrate")
        };
        let expect = Vec2::new(roughness_to_alpha(0.1), roughness_to_alpha(0.2));
        assert_eq!(alpha, expect);
        let g = read(serde_json::json!({"type": "glass", "uroughness": 0.1, "vroughness": 0.0}));
        let Material::RoughGlass { alpha, .. } = g.unwrap().base else {
            panic!("rough glass")
        };
        assert_eq!(
            alpha,
            Vec2::new(roughness_to_alpha(0.1), roughness_to_alpha(0.0))
        );
        let err = read(
            serde_json::json!({"type": "glass", "uroughness": {"type": "fbm"}, "vroughness": 0.2}),
        );
        let err = err.unwrap_err().to_string();
        assert!(err.contains("m.uroughness"), "{err}");
    }

    /// A non-delta sample's value is the caller's `f` (the whole BSDF with the geometric-normal
    /// reflection test), as pbrt-v3's BSDF::Sample_f recomputes it even for one lobe: where
    /// the geometric normal puts the sampled direction on the other side, it carries nothing.
    #[test]
    fn non_delta_samples_take_the_callers_value() {
        let wo = Vec3::new(0.3, 0.1, 0.9).normalize();
        let u = Vec2::new(0.3, 0.6);
        let metal = Material::Metal {
            eta: Vec3::new(0.2, 0.9, 1.1),
            k: Vec3::new(3.9, 2.4, 2.1),
            alpha: Vec2::splat(0.3),
        };
        let matte = Material::Matte {
            kd: Vec3::splat(0.5),
        };
        let transmission = Material::DiffuseTransmission {
            kt: Vec3::splat(0.5),
        };
        for m in [metal, matte, transmission] {
            assert!(m.sample_f(wo, u, |_| Vec3::ZERO).is_none(), "{m:?}");
            let s = (m.sample_f(wo, u, |wi| m.f(wo, wi, wi.z * wo.z > 0.0))).expect("a sample");
            assert_eq!(s.f, m.f(wo, s.wi, s.wi.z > 0.0), "{m:?}");
            assert!(s.f != Vec3::ZERO);
        }
    }

    #[test]
    fn fresnel_normal_incidence_matches_closed_form() {
        let f = fresnel_dielectric(1.0, 1.0, 1.5);
        assert!((f - 0.04).abs() < 1e-6, "{f}");
        // Leaving the dense side gives the same value at normal incidence.
        assert!((fresnel_dielectric(-1.0, 1.0, 1.5) - 0.04).abs() < 1e-6);
    }

    #[test]
    fn fresnel_total_internal_reflection() {
        // From inside glass at 60° (beyond the 41.8° critical angle).
        let cos = -(60f32.to_radians().cos());
        assert_eq!(fresnel_dielectric(cos, 1.0, 1.5), 1.0);
    }

    #[test]
    fn roughness_remap_matches_pbrt_v3s_numbers() {
        // TrowbridgeReitzDistribution::RoughnessToAlpha of pbrt-v3 (commit 13d871f), compiled
        // and run on its own, in f32; below 1e-3 it clamps.
        for (roughness, alpha) in [
            (0.0001, 0.047269225),
            (0.001, 0.047269225),
            (0.025, 0.21555659),
            (0.25, 0.7747183),
            (0.5, 1.1308277),
            (1.0, 1.62142),
        ] {
            let got = roughness_to_alpha(roughness);
            assert!(
                (got - alpha).abs() <= 2e-6 * alpha,
                "{roughness}: {got} vs {alpha}"
            );
        }
    }

    #[test]
    fn glass_transmission_preserves_normal_direction() {
        let g = Material::Glass {
            kr: Vec3::ONE,
            kt: Vec3::ONE,
            eta: 1.5,
        };
        let s = g.sample_specular_transmission(Vec3::Z).unwrap();
        assert!((s.wi - (-Vec3::Z)).length() < 1e-6);
        // (1 - F) / eta² at normal incidence, entering.
        assert!((s.f.x - 0.96 / 2.25).abs() < 1e-5, "{}", s.f);
    }

    #[test]
    fn ggx_distribution_is_normalized() {
        // ∫ D(wh) cos θh dω = 1, by midpoint quadrature over θ.
        let alpha = Vec2::splat(0.3);
        let n = 20000;
        let mut sum = 0.0f64;
        for i in 0..n {
            let theta = (i as f64 + 0.5) / n as f64 * std::f64::consts::FRAC_PI_2;
            let wh = Vec3::new(theta.sin() as f32, 0.0, theta.cos() as f32);
            sum += tr_d(wh, alpha) as f64 * theta.cos() * theta.sin();
        }
        sum *= 2.0 * std::f64::consts::PI * std::f64::consts::FRAC_PI_2 / n as f64;
        assert!((sum - 1.0).abs() < 2e-3, "{sum}");
    }

    #[test]
    fn anisotropic_ggx_is_normalized_and_stretched_along_its_rougher_axis() {
        // ∫ D(wh) cos θh dω = 1 over θ and φ, and the distribution reaches further from the
        // normal along x (alpha 0.4) than along y (alpha 0.1).
        let alpha = Vec2::new(0.4, 0.1);
        let (nt, np) = (4000, 400);
        let mut sum = 0.0f64;
        for i in 0..nt {
            let theta = (i as f64 + 0.5) / nt as f64 * std::f64::consts::FRAC_PI_2;
            for j in 0..np {
                let phi = (j as f64 + 0.5) / np as f64 * std::f64::consts::TAU;
                let (st, ct) = theta.sin_cos();
                let wh = Vec3::new((st * phi.cos()) as f32, (st * phi.sin()) as f32, ct as f32);
                sum += tr_d(wh, alpha) as f64 * ct * st;
            }
        }
        sum *= std::f64::consts::TAU / np as f64 * std::f64::consts::FRAC_PI_2 / nt as f64;
        assert!((sum - 1.0).abs() < 5e-3, "{sum}");
        let tilt = 0.2f32;
        let along = |x: f32, y: f32| tr_d(Vec3::new(x, y, 1.0).normalize(), alpha);
        assert!(along(tilt, 0.0) > 10.0 * along(0.0, tilt));
        // Isotropic alphas take the isotropic formula: equal in every azimuth.
        let iso = Vec2::splat(0.25);
        let a = tr_d(Vec3::new(0.3, 0.0, 1.0).normalize(), iso);
        let b = tr_d(Vec3::new(0.0, 0.3, 1.0).normalize(), iso);
        assert_eq!(a, b);
    }
}
