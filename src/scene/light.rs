//! Lights with pbrt-v3's semantics: point, spot, distant, diffuse area and an environment
//! (pbrt's `infinite`: a constant L, or an image map, src/scene/envmap.rs).

use crate::core::error::Result;
use crate::core::geometry::{Ray, SurfacePoint};
use crate::core::params::Params;
use crate::core::plugins::Registry;
use crate::core::transform;
use crate::scene::envmap::EnvMap;
use crate::scene::shape::Geometry;
use crate::scene::texture::image::{read_rows, Texels, Wrap};
use crate::scene::texture::mipmap::MipMap;
use glam::{Mat3, Vec2, Vec3};
use std::f32::consts::PI;
use std::path::Path;
use std::sync::Arc;

/// A light source.
#[derive(Clone, Debug)]
pub enum Light {
    /// Isotropic point light of intensity `intensity`.
    Point {
        /// Position.
        position: Vec3,
        /// Radiant intensity.
        intensity: Vec3,
    },
    /// pbrt `goniometric`: a point light whose intensity is scaled per direction by an
    /// equal-angle image (pbrt-v3's GonioPhotometricLight).
    Goniometric {
        /// Position.
        position: Vec3,
        /// World directions to the light's own (the inverse of its transform's linear part).
        to_light: Mat3,
        /// Radiant intensity before the image's scale.
        intensity: Vec3,
        /// The image, read at (φ/2π, θ/π) of the light-space direction with y and z
        /// swapped (pbrt's convention: its +y is the image's pole), top row at θ = 0.
        image: Arc<MipMap>,
    },
    /// pbrt `projection`: a point light that projects an image through a perspective frustum
    /// along its +z (pbrt-v3's ProjectionLight); no light outside the frustum.
    Projection {
        /// Position.
        position: Vec3,
        /// World directions to the light's own (the inverse of its transform's linear part).
        to_light: Mat3,
        /// Radiant intensity before the image's scale.
        intensity: Vec3,
        /// tan(fov / 2).
        tan_half_fov: f32,
        /// The frustum's half extents on the plane z = 1, over tan(fov / 2): (aspect, 1) for a
        /// wide image, (1, 1 / aspect) for a tall one.
        bounds: Vec2,
        /// The image, its top row at the frustum's −y edge as pbrt reads it; none: 1.
        image: Option<Arc<MipMap>>,
    },
    /// pbrt spot light: full intensity inside `cos_falloff_start`, smooth (δ⁴) falloff to zero
    /// at `cos_total_width`.
    Spot {
        /// Position.
        position: Vec3,
        /// Unit axis of the cone.
        axis: Vec3,
        /// Radiant intensity on the axis.
        intensity: Vec3,
        /// cos(cone_angle).
        cos_total_width: f32,
        /// cos(cone_angle - cone_delta_angle).
        cos_falloff_start: f32,
    },
    /// Light arriving from one direction.
    Distant {
        /// Unit direction toward the light.
        to_light: Vec3,
        /// Radiance.
        radiance: Vec3,
    },
    /// Constant radiance from every direction that escapes the scene.
    Environment {
        /// Radiance.
        radiance: Vec3,
    },
    /// Radiance from an image around the scene, by direction.
    EnvironmentMap(Arc<EnvMap>),
    /// A diffuse emitter on one primitive (pbrt makes one area light per triangle, as here).
    Area {
        /// The emitting geometry (a copy, for sampling).
        geometry: Geometry,
        /// Emitted radiance.
        radiance: Vec3,
        /// Whether both sides emit.
        two_sided: bool,
    },
}

/// A light constructor: the light's JSON object and the folder its files are relative to.
pub type LightConstructor = fn(&Params, &Path) -> Result<Light>;

/// The light types accepted in `lights[i].type`.
pub const LIGHTS: Registry<LightConstructor> = Registry {
    kind: "light",
    entries: &[
        ("point", point),
        ("spot", spot),
        ("goniometric", goniometric),
        ("projection", projection),
        ("distant", distant),
        ("environment", environment),
    ],
    aliases: &[],
};

/// Intensity or radiance: the colour times `scale`, as pbrt-v3 multiplies them.
fn scaled(p: &Params, key: &'static str) -> Result<Vec3> {
    Ok(p.rgb(key, Vec3::ONE)? * p.f32("scale", 1.0)?)
}

fn point(p: &Params, _: &Path) -> Result<Light> {
    Ok(Light::Point {
        position: p.vec3("position", Vec3::ZERO)?,
        intensity: scaled(p, "intensity")?,
    })
}

fn spot(p: &Params, _: &Path) -> Result<Light> {
    let position = p.vec3("position", Vec3::ZERO)?;
    let target = p.vec3("target", position + Vec3::NEG_Z)?;
    let axis = (target - position).normalize_or_zero();
    if axis == Vec3::ZERO {
        return Err(p.error("target", "must differ from position"));
    }
    let cone = p.positive_f32("cone_angle", 30.0)?;
    let delta = p.f32("cone_delta_angle", 5.0)?;
    if !(0.0..=cone).contains(&delta) {
        return Err(p.error(
            "cone_delta_angle",
            format!("must be in [0, cone_angle], found {delta}"),
        ));
    }
    Ok(Light::Spot {
        position,
        axis,
        intensity: scaled(p, "intensity")?,
        cos_total_width: cone.to_radians().cos(),
        cos_falloff_start: (cone - delta).to_radians().cos(),
    })
}

/// `intensity` (1), `scale` (1), `file` (the equal-angle image, EXR or PNG read as 8-bit
/// values / 255) and `transform` (light to world: its origin is the light's position).
fn goniometric(p: &Params, base: &Path) -> Result<Light> {
    let m = transform::parse(p.get("transform"), &p.key_path("transform"))?;
    let to_light = Mat3::from_mat4(m).inverse();
    if !to_light.is_finite() {
        return Err(p.error("transform", "must be invertible"));
    }
    let texels = read_map(p, base, p.req_string("file")?, Vec3::ONE)?;
    Ok(Light::Goniometric {
        position: m.transform_point3(Vec3::ZERO),
        to_light,
        intensity: scaled(p, "intensity")?,
        image: Arc::new(MipMap::new(texels, Wrap::Repeat)),
    })
}

/// `intensity` (1), `scale` (1), `fov` (45 degrees: the frustum's smaller opening), `file`
/// (optional; EXR or PNG read as [`goniometric`] reads it) and `transform` (light to world: the
/// light sits at its origin and projects along its +z).
fn projection(p: &Params, base: &Path) -> Result<Light> {
    let m = transform::parse(p.get("transform"), &p.key_path("transform"))?;
    let to_light = Mat3::from_mat4(m).inverse();
    if !to_light.is_finite() {
        return Err(p.error("transform", "must be invertible"));
    }
    let fov = p.positive_f32("fov", 45.0)?;
    if fov >= 180.0 {
        return Err(p.error("fov", format!("must be below 180 degrees, found {fov}")));
    }
    let texels = match p.opt_string("file")? {
        Some(file) => Some(read_map(p, base, file, Vec3::ONE)?),
        None => None,
    };
    // The file's own aspect, as pbrt-v3's (its MIP map may be resampled to other sides).
    let aspect = texels.as_ref().map_or(1.0, |t| {
        let [w, h] = t.size;
        w as f32 / h as f32
    });
    let image = texels.map(|t| Arc::new(MipMap::new(t, Wrap::Repeat)));
    Ok(Light::Projection {
        position: m.transform_point3(Vec3::ZERO),
        to_light,
        intensity: scaled(p, "intensity")?,
        tan_half_fov: (fov.to_radians() / 2.0).tan(),
        bounds: if aspect > 1.0 {
            Vec2::new(aspect, 1.0)
        } else {
            Vec2::new(1.0, 1.0 / aspect)
        },
        image,
    })
}

/// pbrt-v3's ProjectionLight::Projection: the image where `w` (world, from the light) meets
/// the frustum's plane, zero behind the light's near plane (z = 10⁻³ in light space, `w`
/// not normalized there, as pbrt has it) or outside the frustum.
fn projection_scale(
    to_light: Mat3,
    tan_half_fov: f32,
    bounds: Vec2,
    image: Option<&MipMap>,
    w: Vec3,
) -> Vec3 {
    let wl = to_light * w;
    if wl.z < 1e-3 {
        return Vec3::ZERO;
    }
    let inv_tan = 1.0 / tan_half_fov;
    let p = Vec2::new(inv_tan * wl.x / wl.z, inv_tan * wl.y / wl.z);
    if p.x.abs() > bounds.x || p.y.abs() > bounds.y {
        return Vec3::ZERO;
    }
    image.map_or(Vec3::ONE, |image| {
        image.bilinear(0, (p + bounds) / (2.0 * bounds))
    })
}

/// A light's equal-angle image `file`, top row first as the file holds it, times `factor`;
/// a read error is located at the light's `file` key.
fn read_map(p: &Params, base: &Path, file: &str, factor: Vec3) -> Result<Texels> {
    let (w, rgb) = read_rows(&base.join(file)).map_err(|e| p.error("file", e.to_string()))?;
    let rgb: Vec<Vec3> = rgb.into_iter().map(|t| t * factor).collect();
    let h = rgb.len() / w;
    Ok(Texels { size: [w, h], rgb })
}

/// pbrt-v3's GonioPhotometricLight::Scale: the image at the light-space direction of `w`.
fn goniometric_scale(to_light: Mat3, image: &MipMap, w: Vec3) -> Vec3 {
    let d = (to_light * w).normalize_or_zero();
    let (x, y, z) = (d.x, d.z, d.y);
    let theta = z.clamp(-1.0, 1.0).acos();
    let phi = crate::core::geometry::spherical_phi(y, x);
    image.bilinear(0, Vec2::new(phi / (2.0 * PI), theta / PI))
}

fn distant(p: &Params, _: &Path) -> Result<Light> {
    let to_light = p.vec3("direction", Vec3::Z)?.normalize_or_zero();
    if to_light == Vec3::ZERO {
        return Err(p.error("direction", "must not be zero"));
    }
    Ok(Light::Distant {
        to_light,
        radiance: scaled(p, "radiance")?,
    })
}

/// Constant `radiance`, or with `file` an equal-angle map times it (pbrt-v3's `infinite`
/// with `mapname`), oriented by `transform` (the light's +z is the map's up).
fn environment(p: &Params, base: &Path) -> Result<Light> {
    let radiance = scaled(p, "radiance")?;
    let Some(file) = p.opt_string("file")? else {
        if p.get("transform").is_some() {
            return Err(p.error("transform", "only an environment map (`file`) has one"));
        }
        return Ok(Light::Environment { radiance });
    };
    let m = transform::parse(p.get("transform"), &p.key_path("transform"))?;
    let to_world = Mat3::from_mat4(m);
    let ortho = (to_world.transpose() * to_world - Mat3::IDENTITY).abs_diff_eq(Mat3::ZERO, 1e-4);
    if !ortho {
        return Err(p.error("transform", "must be a rotation (no scale or shear)"));
    }
    let texels = read_map(p, base, file, radiance)?;
    Ok(Light::EnvironmentMap(Arc::new(EnvMap::new(
        texels, to_world,
    ))))
}

/// What one light sample delivers to a point.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Incident radiance (or intensity / r² for delta lights).
    pub li: Vec3,
    /// Unit direction from the point toward the light.
    pub wi: Vec3,
    /// Probability density of the sample (1 for delta lights), solid angle measure.
    pub pdf: f32,
    /// The ray along which the light must be unoccluded.
    pub shadow_ray: Ray,
}

impl Light {
    /// Creates a light from its JSON object (area lights come from shapes' `emission`),
    /// looking its `type` up in [`LIGHTS`].
    pub fn from_params(p: &Params, base: &Path) -> Result<Self> {
        let (_, create) = p.plugin(&LIGHTS)?;
        create(p, base)
    }

    /// Radiance carried by a ray in direction `dir` that escapes the scene.
    pub fn le(&self, dir: Vec3) -> Vec3 {
        match self {
            Light::Environment { radiance } => *radiance,
            Light::EnvironmentMap(map) => map.radiance(dir),
            _ => Vec3::ZERO,
        }
    }

    /// One sample of the light as seen from `at`, from `u` in [0,1)²; `None` when the sample
    /// carries nothing.
    pub fn sample_li(&self, at: &SurfacePoint, u: Vec2) -> Option<LightSample> {
        let (li, wi, pdf, shadow_ray) = match self {
            Light::Point {
                position,
                intensity,
            } => from_point(at, *position, |_| *intensity)?,
            Light::Goniometric {
                position,
                to_light,
                intensity,
                image,
            } => from_point(at, *position, |w| {
                *intensity * goniometric_scale(*to_light, image, w)
            })?,
            Light::Projection {
                position,
                to_light,
                intensity,
                tan_half_fov,
                bounds,
                image,
            } => from_point(at, *position, |w| {
                *intensity
                    * projection_scale(*to_light, *tan_half_fov, *bounds, image.as_deref(), w)
            })?,
            Light::Spot {
                position,
                axis,
                intensity,
                cos_total_width,
                cos_falloff_start,
            } => from_point(at, *position, |w| {
                *intensity * spot_falloff(w.dot(*axis), *cos_total_width, *cos_falloff_start)
            })?,
            Light::Distant { to_light, radiance } => {
                (*radiance, *to_light, 1.0, at.spawn(*to_light))
            }
            Light::Environment { radiance } => {
                // pbrt's InfiniteAreaLight with a constant map: uniform in (u, v) = (φ, θ)
                // coordinates, hence a 1/sin θ density in solid angle.
                let theta = u.y * PI;
                let phi = u.x * 2.0 * PI;
                let sin_theta = theta.sin();
                if sin_theta <= 0.0 {
                    return None;
                }
                let wi = Vec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), theta.cos());
                let pdf = environment_pdf(sin_theta);
                (*radiance, wi, pdf, at.spawn(wi))
            }
            Light::EnvironmentMap(map) => {
                let (wi, li, pdf) = map.sample(u)?;
                (li, wi, pdf, at.spawn(wi))
            }
            Light::Area {
                geometry,
                radiance,
                two_sided,
            } => {
                let on_light = geometry.sample_area(u);
                let to = on_light.p - at.p;
                let d2 = to.length_squared();
                if d2 == 0.0 {
                    return None;
                }
                let wi = to / d2.sqrt();
                let cos_light = on_light.n.dot(-wi);
                if cos_light == 0.0 {
                    return None;
                }
                let pdf = d2 / (cos_light.abs() * geometry.area());
                let emits = *two_sided || cos_light > 0.0;
                let li = if emits { *radiance } else { Vec3::ZERO };
                (li, wi, pdf, at.spawn_to_surface(&on_light)?)
            }
        };
        (li != Vec3::ZERO && pdf > 0.0 && pdf.is_finite()).then_some(LightSample {
            li,
            wi,
            pdf,
            shadow_ray,
        })
    }

    /// Whether only light sampling can reach it (point, spot and distant lights: pbrt's
    /// IsDeltaLight); BSDF sampling of its direction is skipped.
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Light::Point { .. }
                | Light::Spot { .. }
                | Light::Goniometric { .. }
                | Light::Projection { .. }
                | Light::Distant { .. }
        )
    }

    /// pbrt's Light::Pdf_Li: the density [`Light::sample_li`] gives direction `wi` from point
    /// `from`. For an area light, `on_light` is where that ray meets it (position and
    /// geometric normal); `None` where it does not. Delta lights: 0.
    pub fn pdf_li(&self, from: Vec3, wi: Vec3, on_light: Option<(Vec3, Vec3)>) -> f32 {
        match self {
            Light::Environment { .. } => {
                let sin_theta = (1.0 - wi.z * wi.z).max(0.0).sqrt();
                match sin_theta > 0.0 {
                    true => environment_pdf(sin_theta),
                    false => 0.0,
                }
            }
            Light::EnvironmentMap(map) => map.pdf(wi),
            Light::Area { geometry, .. } => {
                let Some((p, n)) = on_light else {
                    return 0.0;
                };
                let cos = n.dot(-wi).abs();
                let pdf = from.distance_squared(p) / (cos * geometry.area());
                if pdf.is_finite() {
                    pdf
                } else {
                    0.0
                }
            }
            _ => 0.0,
        }
    }

    /// Radiance an area light emits from a surface with normal `n` in direction `w`.
    pub fn emitted(&self, n: Vec3, w: Vec3) -> Vec3 {
        match self {
            Light::Area {
                radiance,
                two_sided,
                ..
            } if *two_sided || n.dot(w) > 0.0 => *radiance,
            _ => Vec3::ZERO,
        }
    }
}

/// A sample of a light at `position` as seen from `at`: the intensity toward `at`
/// (`intensity` of the unit direction from the light) over the squared distance, the unit
/// direction toward the light, density 1, and the shadow ray.
fn from_point(
    at: &SurfacePoint,
    position: Vec3,
    intensity: impl FnOnce(Vec3) -> Vec3,
) -> Option<(Vec3, Vec3, f32, Ray)> {
    let d2 = position.distance_squared(at.p);
    let ray = at.spawn_to(position)?;
    Some((intensity(-ray.dir) / d2, ray.dir, 1.0, ray))
}

/// The environment light's sampling density per solid angle at polar angle θ: uniform in
/// (θ, φ) over [0, π] × [0, 2π), so 1 / (2π² sin θ).
fn environment_pdf(sin_theta: f32) -> f32 {
    1.0 / (2.0 * PI * PI * sin_theta)
}

/// pbrt-v3's SpotLight::Falloff.
fn spot_falloff(cos: f32, cos_total_width: f32, cos_falloff_start: f32) -> f32 {
    if cos < cos_total_width {
        return 0.0;
    }
    if cos >= cos_falloff_start {
        return 1.0;
    }
    let delta = (cos - cos_total_width) / (cos_falloff_start - cos_total_width);
    (delta * delta) * (delta * delta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_projection_lights_only_inside_its_frustum() {
        let light = |v: serde_json::Value| {
            let p = Params::new(&v, "lights[0]").unwrap();
            let l = Light::from_params(&p, Path::new("."));
            l.map(|l| (l, p.finish()))
        };
        let v = serde_json::json!({"type": "projection", "fov": 90, "intensity": 2,
            "transform": [{"rotate": {"axis": [1, 0, 0], "angle": 180}}]});
        let (l, finished) = light(v).unwrap();
        finished.unwrap();
        let Light::Projection {
            to_light,
            tan_half_fov,
            bounds,
            ..
        } = l
        else {
            panic!("not a projection light");
        };
        let scale = |w: Vec3| projection_scale(to_light, tan_half_fov, bounds, None, w);
        // The light's +z is the world's −z here; a 90° frustum reaches 45° off its axis.
        assert_eq!(scale(Vec3::NEG_Z), Vec3::ONE);
        assert_eq!(scale(Vec3::new(0.9, 0.0, -1.0)), Vec3::ONE);
        assert_eq!(scale(Vec3::new(1.1, 0.0, -1.0)), Vec3::ZERO);
        assert_eq!(scale(Vec3::Z), Vec3::ZERO, "behind the light");
        let bad = serde_json::json!({"type": "projection", "fov": 180});
        let err = light(bad).map(|_| ()).unwrap_err().to_string();
        assert!(
            err.contains("lights[0].fov") && err.contains("below 180"),
            "{err}"
        );
    }

    #[test]
    fn spot_falloff_edges() {
        let (w, s) = (30f32.to_radians().cos(), 25f32.to_radians().cos());
        assert_eq!(spot_falloff(1.0, w, s), 1.0);
        assert_eq!(spot_falloff(40f32.to_radians().cos(), w, s), 0.0);
        let mid = 27.5f32.to_radians().cos();
        let d = (mid - w) / (s - w);
        assert!((spot_falloff(mid, w, s) - d.powi(4)).abs() < 1e-6);
    }
}
