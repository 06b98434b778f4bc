//! JSON scene files: parsing, plugin look-up and the building of the world.
//!
//! The format is documented in docs/scene-format.md. Every object is read through
//! [`Params`], so unknown keys, unknown types and wrong value types are errors naming the file
//! and the JSON path.

pub mod accel;
pub mod bsdf;
pub mod envmap;
pub mod hit_lanes;
pub mod light;
pub mod lobe_lanes;
pub mod material;
pub mod packet;
pub mod procedural;
pub mod quadric;
pub mod shape;
pub mod shapes;
pub mod texture;
pub mod world;

use crate::core::error::{Error, Result};
use crate::core::fingerprint::Fingerprint;
use crate::core::params::{type_name, Params};
use crate::core::transform;
use crate::display::{self, Display};
use crate::integrators::INTEGRATORS;
use crate::render::camera::{Camera, CAMERAS};
use crate::render::film::check_fits;
use crate::render::filter::{Filter, Reconstruction, FILTERS};
use crate::render::integrator::{Integrator, IntegratorContext};
use crate::render::sampler::{Sampler, SamplerContext};
use crate::samplers::SAMPLERS;
use crate::scene::accel::AccelOptions;
use crate::scene::bsdf::MAX_PARTS;
use crate::scene::light::Light;
use crate::scene::material::{SurfaceMaterial, MATERIALS};
use crate::scene::shapes::{ShapeContext, SHAPES};
use crate::scene::texture::read::TextureReader;
use crate::scene::world::{Emission, World, WorldBuilder};
use glam::{UVec2, Vec3};
use serde_json::{Map, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Command-line overrides applied while loading.
#[derive(Clone, Copy, Debug, Default)]
pub struct LoadOptions {
    /// Samples per pixel, replacing the sampler's `spp`.
    pub spp: Option<u32>,
    /// Film resolution, replacing `film.resolution`.
    pub resolution: Option<UVec2>,
    /// Display image resolution, replacing `display.screen.resolution`.
    pub display_resolution: Option<UVec2>,
    /// A sampler type replacing the scene's sampler (its sample count kept; `spp` still
    /// overrides it).
    pub sampler: Option<&'static str>,
    /// The renderer's skips (all on by default).
    pub skips: RenderSkips,
}

/// Work the renderer skips because it cannot change the image, as the command line switches
/// them: each skip is exact (the same bytes with it on or off), switched off only to measure
/// what it saves, and handed to the code that does the work (the integrator, the BVH).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderSkips {
    /// No shadow ray toward a light sample that carries no radiance, has zero pdf, or meets
    /// a zero BSDF.
    pub shadow_rays: bool,
    /// No specular lobes sampled (nor their sample dimensions drawn) in a scene without
    /// specular materials.
    pub specular: bool,
    /// No BVH built or traversed for a scene without primitives: every ray misses at once.
    pub empty_bvh: bool,
    /// A pixel's camera rays traced together in packets (where the CPU has AVX2).
    pub packets: bool,
    /// The sampler's film and first light draws tabulated once for every film of a display
    /// run ([`crate::render::sample_table`]).
    pub sample_table: bool,
}

impl Default for RenderSkips {
    /// Every skip on.
    fn default() -> Self {
        RenderSkips {
            shadow_rays: true,
            specular: true,
            empty_bvh: true,
            packets: true,
            sample_table: true,
        }
    }
}

impl RenderSkips {
    /// The integrator's share.
    pub fn integrator(self) -> IntegratorContext {
        IntegratorContext {
            skip_shadow_rays: self.shadow_rays,
            skip_specular: self.specular,
        }
    }

    /// The accelerator's share.
    pub fn accel(self) -> AccelOptions {
        AccelOptions {
            skip_empty: self.empty_bvh,
            packets: self.packets,
        }
    }
}

/// A loaded scene: the world with its BVH, and the plugins that render it.
pub struct Scene {
    /// The world.
    pub world: World,
    /// The scene's own camera (`camera`, or the display's central viewer).
    pub camera: Box<dyn Camera>,
    /// The sampler (made for the resolution plus the filter's margin on each side).
    pub sampler: Box<dyn Sampler>,
    /// How samples become pixels in renders through the scene's camera (display films are
    /// always their samples' means: a projector pixel is what its samples say).
    pub film: Reconstruction,
    /// The integrator.
    pub integrator: Box<dyn Integrator>,
    /// Film resolution.
    pub resolution: UVec2,
    /// `film.output`, if given.
    pub output: Option<PathBuf>,
    /// Things skipped while loading, one line each.
    pub warnings: Vec<String>,
    /// The light field display, if the scene describes one.
    pub display: Option<Display>,
    /// The JSON and the overrides it was loaded with, for [`Scene::fingerprint`].
    source: (Value, LoadOptions),
    fingerprint: OnceLock<Fingerprint>,
}

impl Scene {
    /// The skips it was loaded with.
    pub fn skips(&self) -> RenderSkips {
        self.source.1.skips
    }

    /// A hash of everything that determines the scene's images: its JSON (with the command
    /// line's overrides) and the world it built (mesh files' contents included). Computed on
    /// first use (only the film cache needs it).
    pub fn fingerprint(&self) -> Fingerprint {
        *self.fingerprint.get_or_init(|| {
            let (root, opts) = &self.source;
            // The skips are left out: each leaves every pixel as it was.
            let mut f = Fingerprint::default();
            f.bytes(root.to_string().as_bytes()).debug(&(
                opts.spp,
                opts.resolution,
                opts.display_resolution,
            ));
            self.world.fingerprint(&mut f);
            f
        })
    }

    /// The scene's sampler made for images of `resolution` (the Halton sampler's pixel
    /// tiling depends on it).
    pub fn sampler_for(&self, resolution: UVec2) -> Box<dyn Sampler> {
        self.sampler.for_resolution(resolution)
    }

    /// The render job of this scene's own camera.
    pub fn job(&self) -> crate::render::RenderJob<'_> {
        let job = self.job_with(self.camera.as_ref(), self.sampler.as_ref(), self.resolution);
        crate::render::RenderJob {
            film: (!self.film.is_plain()).then_some(&self.film),
            ..job
        }
    }

    /// A render job of this scene's world and integrator through another camera (a display's
    /// viewer or projector camera) with a sampler made for `resolution`.
    pub fn job_with<'a>(
        &'a self,
        camera: &'a dyn Camera,
        sampler: &'a dyn Sampler,
        resolution: UVec2,
    ) -> crate::render::RenderJob<'a> {
        crate::render::RenderJob {
            world: &self.world,
            camera,
            sampler,
            integrator: self.integrator.as_ref(),
            resolution,
            film: None,
        }
    }
}

/// Loads a scene file: JSON, or pbrt-v3 when it ends in `.pbrt`.
pub fn load(path: &Path, opts: LoadOptions) -> Result<Scene> {
    let base = path.parent().unwrap_or(Path::new("."));
    if path.extension().is_some_and(|e| e == "pbrt") {
        let (value, warnings) = crate::import::pbrt::to_json_with_sampler(path, opts.sampler)?;
        let mut scene = from_owned(value, base, opts).map_err(|e| e.in_file(path))?;
        scene.warnings.splice(0..0, warnings);
        return Ok(scene);
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    from_str(&text, base, opts).map_err(|e| e.in_file(path))
}

/// Parses JSON text into a value; syntax errors carry line and column.
pub fn parse_json(text: &str) -> Result<Value> {
    serde_json::from_str(text).map_err(|e| {
        let m = crate::core::error::json_message(&e);
        // "line L, column C: invalid JSON: what"
        Error::msg(m.replacen(": ", ": invalid JSON: ", 1))
    })
}

/// Loads a scene from JSON text; relative asset paths resolve against `base`.
pub fn from_str(text: &str, base: &Path, opts: LoadOptions) -> Result<Scene> {
    from_owned(parse_json(text)?, base, opts)
}

/// Loads a scene from a parsed JSON value (what `from_str` and the pbrt-v3 reader produce).
pub fn from_value(root: &Value, base: &Path, opts: LoadOptions) -> Result<Scene> {
    let mut scene = build(root, base, opts)?;
    scene.source.0 = root.clone();
    Ok(scene)
}

/// [`from_value`] of a value the scene may keep: no copy of it (a mesh-heavy scene's JSON is
/// most of a render's set-up).
pub fn from_owned(root: Value, base: &Path, opts: LoadOptions) -> Result<Scene> {
    let mut scene = build(&root, base, opts)?;
    scene.source.0 = root;
    Ok(scene)
}

/// The scene `root` describes, its source JSON left for the caller to fill in.
fn build(root: &Value, base: &Path, opts: LoadOptions) -> Result<Scene> {
    let top = Params::new(root, "")?;
    let empty = Value::Object(Map::new());

    let display = match top.get("display") {
        Some(v) => Some(display::parse::display(
            &Params::new(v, "display")?,
            opts.display_resolution,
        )?),
        None => None,
    };

    let film = Params::new(top.get("film").unwrap_or(&empty), "film")?;
    let default_res = display
        .as_ref()
        .map_or([640, 480], |d| d.screen.resolution.to_array());
    let resolution = UVec2::from(film.resolution("resolution", default_res)?);
    let resolution = opts.resolution.unwrap_or(resolution);
    check_fits(resolution, "film.resolution")?;
    let output = film.opt_string("output")?.map(PathBuf::from);
    let reconstruction = read_reconstruction(&film)?;
    film.finish()?;

    let camera: Box<dyn Camera> = match (top.get("camera"), &display) {
        (Some(cam), _) => {
            let cam = Params::new(cam, "camera")?;
            let (_, create) = cam.plugin(&CAMERAS)?;
            let camera = create(&cam, resolution)?;
            cam.finish()?;
            camera
        }
        // A display scene without a camera is seen by its central viewer.
        (None, Some(d)) => Box::new(display::cameras::viewer_camera(
            d,
            d.viewers[d.viewers.len() / 2],
            resolution,
        )),
        (None, None) => return Err(Error::msg("missing key \"camera\"")),
    };

    let default_sampler = serde_json::json!({"type": "halton"});
    let replaced = opts.sampler.map(|name| replaced_sampler(&top, name));
    let sampler = match &replaced {
        Some(v) => Params::new(v, "sampler")?,
        None => plugin_object(&top, "sampler", &default_sampler)?,
    };
    // A filter wider than a pixel takes samples beyond the image too (pbrt-v3's sample bounds).
    let ctx = SamplerContext {
        resolution: resolution + 2 * reconstruction.filter.margin(),
        spp_override: opts.spp,
    };
    let (_, sampler_ctor) = sampler.plugin(&SAMPLERS)?;
    let sampler_plugin = sampler_ctor(&sampler, &ctx)?;
    sampler.finish()?;

    let default_integrator = serde_json::json!({"type": "whitted"});
    let integ = plugin_object(&top, "integrator", &default_integrator)?;
    let (_, ctor) = integ.plugin(&INTEGRATORS)?;
    let integrator = ctor(&integ, &opts.skips.integrator())?;
    integ.finish()?;

    let mut builder = WorldBuilder::new();
    let mut textures = TextureReader::new(base);
    textures.read_named(top.get("textures"))?;
    let materials = read_materials(top.get("materials"), &mut textures, &mut builder)?;
    let mut warnings = Vec::new();
    if display.is_some() && !reconstruction.is_plain() {
        warnings.push(
            "film: its filter, scale and sample clamp apply to renders through the scene's \
             camera; the display's films are their samples' means (a projector pixel is what \
             its samples say)"
                .into(),
        );
    }
    let shapes = array(top.get("shapes"), "shapes")?;
    for (i, shape) in shapes.iter().enumerate() {
        let p = Params::new(shape, format!("shapes[{i}]"))?;
        let mut ctx = Context {
            base,
            materials: &materials,
            textures: &mut textures,
            builder: &mut builder,
            warnings: &mut warnings,
        };
        read_shape(&p, &mut ctx)?;
        p.finish()?;
    }
    builder.set_textures(textures.finish());
    for (i, light) in array(top.get("lights"), "lights")?.iter().enumerate() {
        let p = Params::new(light, format!("lights[{i}]"))?;
        builder.add_light(Light::from_params(&p, base)?);
        p.finish()?;
    }
    top.finish()?;
    Ok(Scene {
        world: builder.build_with(opts.skips.accel()),
        source: (Value::Null, opts),
        fingerprint: OnceLock::new(),
        camera,
        sampler: sampler_plugin,
        integrator,
        resolution,
        film: reconstruction,
        output,
        warnings,
        display,
    })
}

/// A plugin object at `key`, or `default` when absent.
/// The sampler `name` with the scene's sample count (its sampler's `spp`, or the cells of
/// its `grid`, else 16), in place of the scene's sampler and its other parameters.
fn replaced_sampler(top: &Params, name: &str) -> Value {
    let old = top.get("sampler");
    let grid = old.and_then(|s| s.get("grid")).and_then(Value::as_array);
    let cells = grid.map(|g| g.iter().filter_map(Value::as_f64).product::<f64>() as u64);
    let spp = match (old.and_then(|s| s.get("spp")), cells) {
        (Some(v), _) => v.clone(),
        (None, Some(n)) => serde_json::json!(n),
        (None, None) => serde_json::json!(16),
    };
    serde_json::json!({"type": name, "spp": spp})
}

fn plugin_object<'a>(
    top: &Params<'a>,
    key: &'static str,
    default: &'a Value,
) -> Result<Params<'a>> {
    Params::new(top.get(key).unwrap_or(default), key)
}

fn array<'a>(v: Option<&'a Value>, path: &str) -> Result<&'a [Value]> {
    match v {
        None => Ok(&[]),
        Some(Value::Array(a)) => Ok(a),
        Some(v) => Err(Error::at(
            path,
            format!("expected an array, found {}", type_name(v)),
        )),
    }
}

/// Named materials: name → index in the world.
fn read_materials(
    v: Option<&Value>,
    textures: &mut TextureReader,
    builder: &mut WorldBuilder,
) -> Result<HashMap<String, u32>> {
    let mut names = HashMap::new();
    let Some(v) = v else {
        return Ok(names);
    };
    let map = v.as_object().ok_or_else(|| {
        Error::at(
            "materials",
            format!(
                "expected an object of named materials, found {}",
                type_name(v)
            ),
        )
    })?;
    // Plain materials first, then each mix once every material it names is read.
    let mut pending: Vec<(&String, &Value)> = map.iter().filter(|(_, m)| is_mix(m)).collect();
    let plain = map.iter().filter(|(_, m)| !is_mix(m));
    let mut read = |name: &String, m: &Value, names: &mut HashMap<String, u32>| -> Result<()> {
        let p = Params::new(m, format!("materials.{name}"))?;
        let named = |n: &str| names.get(n).map(|&i| builder.material(i).clone());
        let material = read_material(&p, textures, &named)?;
        p.finish()?;
        names.insert(name.clone(), builder.add_material(material));
        Ok(())
    };
    for (name, m) in plain {
        read(name, m, &mut names)?;
    }
    while let Some((name, m)) = next_mix(&mut pending, &names, map)? {
        read(name, m, &mut names)?;
    }
    Ok(names)
}

/// The film's `filter` (default the box of radius 0.5), `max_sample_luminance` (default
/// none) and `scale` (1), as pbrt-v3's film.
fn read_reconstruction(film: &Params) -> Result<Reconstruction> {
    let filter = match film.get("filter") {
        None => Filter::default(),
        Some(v) => {
            let p = Params::new(v, "film.filter")?;
            let (_, create) = p.plugin(&FILTERS)?;
            let filter = create(&p)?;
            p.finish()?;
            filter
        }
    };
    let max = film.positive_f32("max_sample_luminance", f32::INFINITY)?;
    let scale = film.positive_f32("scale", 1.0)?;
    if !scale.is_finite() {
        return Err(film.error("scale", format!("must be finite, found {scale}")));
    }
    Ok(Reconstruction {
        filter,
        max_sample_luminance: max,
        scale,
    })
}

/// Whether a material's JSON object is a `mix`.
fn is_mix(m: &Value) -> bool {
    m.get("type").and_then(Value::as_str) == Some(MIX)
}

/// Takes the first of the `pending` mixes whose named materials are all read (`names`);
/// where none is, one that names a material `map` lacks (reading it says which), else an
/// error: the rest name each other in a cycle.
fn next_mix<'m>(
    pending: &mut Vec<(&'m String, &'m Value)>,
    names: &HashMap<String, u32>,
    map: &serde_json::Map<String, Value>,
) -> Result<Option<(&'m String, &'m Value)>> {
    let Some(&(first, first_value)) = pending.first() else {
        return Ok(None);
    };
    let ready = |m: &Value| named_by(m).iter().all(|r| names.contains_key(r));
    let unknown = |m: &Value| {
        (named_by(m).iter()).any(|r| !names.contains_key(r) && !map.get(r).is_some_and(is_mix))
    };
    let i = match pending.iter().position(|(_, m)| ready(m)) {
        Some(i) => i,
        None => match pending.iter().position(|(_, m)| unknown(m)) {
            Some(i) => i,
            None => {
                let missing = named_by(first_value)
                    .into_iter()
                    .find(|r| !names.contains_key(r));
                let r = missing.unwrap_or_default();
                let message = format!(
                    "names the mix \"{r}\", which names it back (directly or through other mixes)"
                );
                return Err(Error::at(format!("materials.{first}"), message));
            }
        },
    };
    Ok(Some(pending.remove(i)))
}

/// The names a mix's JSON object refers to, in its inline mixes too.
fn named_by(m: &Value) -> Vec<String> {
    let mut out = Vec::new();
    for v in m
        .get("materials")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
    {
        match v {
            Value::String(name) => out.push(name.clone()),
            Value::Object(_) => out.extend(named_by(v)),
            _ => {}
        }
    }
    out
}

/// The material type that mixes two others (pbrt-v3's MixMaterial).
const MIX: &str = "mix";

/// A material object: one of the registered materials, or a `mix` of two materials, each a
/// name `named` knows or an object, `amount` (default 0.5, a spectrum or a texture) the
/// weight of the first. `mix` is not in the registry (it names other materials), so an
/// unknown type lists it beside the registered ones.
fn read_material(
    p: &Params,
    textures: &mut TextureReader,
    named: &dyn Fn(&str) -> Option<SurfaceMaterial>,
) -> Result<SurfaceMaterial> {
    let ty = p.type_name()?;
    if ty != MIX {
        if !MATERIALS.contains(ty) {
            let valid = MATERIALS.names().join(", ");
            let message = format!("unknown material \"{ty}\"; valid: {valid}, {MIX}");
            return Err(Error::at(p.key_path("type"), message));
        }
        return SurfaceMaterial::from_params(p, textures);
    }
    read_mix(p, textures, named)
}

/// A `mix`: its two `materials` and its `amount`.
fn read_mix(
    p: &Params,
    textures: &mut TextureReader,
    named: &dyn Fn(&str) -> Option<SurfaceMaterial>,
) -> Result<SurfaceMaterial> {
    let key = p.key_path("materials");
    let list = match p.get("materials") {
        Some(Value::Array(list)) if list.len() == 2 => list,
        Some(v) => {
            let found = match v {
                Value::Array(list) => format!("{} entries", list.len()),
                v => type_name(v).to_string(),
            };
            let message = format!("expected two materials (names or objects), found {found}");
            return Err(Error::at(&key, message));
        }
        None => {
            let message = "a mix needs \"materials\": [first, second]";
            return Err(Error::at(p.path(), message));
        }
    };
    let first = mix_half(&list[0], format!("{key}[0]"), textures, named)?;
    let second = mix_half(&list[1], format!("{key}[1]"), textures, named)?;
    let amount = textures.spectrum(p, "amount", Vec3::splat(0.5))?;
    let mix = SurfaceMaterial::mix(first, second, amount);
    if mix.max_parts() > MAX_PARTS {
        let message = format!(
            "this mix holds up to {} materials or lobes (an uber's count as up to 5, \
             translucent's 4), more than the {MAX_PARTS} one BSDF holds",
            mix.max_parts()
        );
        return Err(Error::at(&key, message));
    }
    Ok(mix)
}

/// One of a mix's materials at JSON path `path`: a name `named` knows, or an object.
fn mix_half(
    v: &Value,
    path: String,
    textures: &mut TextureReader,
    named: &dyn Fn(&str) -> Option<SurfaceMaterial>,
) -> Result<SurfaceMaterial> {
    let m = match v {
        Value::String(name) => named(name).ok_or_else(|| {
            Error::at(
                &path,
                format!("no material named \"{name}\" (defined before the mix)"),
            )
        })?,
        Value::Object(_) => {
            let q = Params::new(v, path.clone())?;
            let m = read_material(&q, textures, named)?;
            q.finish()?;
            m
        }
        v => {
            let found = type_name(v);
            let message = format!("expected a material name or object, found {found}");
            return Err(Error::at(&path, message));
        }
    };
    Ok(m)
}

/// What reading a shape needs from the scene read so far.
struct Context<'a> {
    base: &'a Path,
    materials: &'a HashMap<String, u32>,
    textures: &'a mut TextureReader,
    builder: &'a mut WorldBuilder,
    warnings: &'a mut Vec<String>,
}

/// A shape's `material`: a name, an inline object, or absent (`None`).
fn material_ref(p: &Params, ctx: &mut Context) -> Result<Option<u32>> {
    match p.get("material") {
        None => Ok(None),
        Some(Value::String(name)) => ctx.materials.get(name).copied().map(Some).ok_or_else(|| {
            let mut known: Vec<&str> = ctx.materials.keys().map(String::as_str).collect();
            known.sort_unstable();
            p.error(
                "material",
                format!(
                    "no material named \"{name}\"; defined: {}",
                    known.join(", ")
                ),
            )
        }),
        Some(v @ Value::Object(_)) => {
            let mp = Params::new(v, p.key_path("material"))?;
            let builder = &*ctx.builder;
            let named = |n: &str| ctx.materials.get(n).map(|&i| builder.material(i).clone());
            let m = read_material(&mp, ctx.textures, &named)?;
            mp.finish()?;
            Ok(Some(ctx.builder.add_material(m)))
        }
        Some(v) => Err(p.error(
            "material",
            format!("expected a material name or object, found {}", type_name(v)),
        )),
    }
}

fn emission(p: &Params) -> Result<Option<Emission>> {
    let Some(v) = p.get("emission") else {
        return Ok(None);
    };
    let ep = Params::new(v, p.key_path("emission"))?;
    let e = Emission {
        radiance: ep.rgb("radiance", Vec3::ONE)? * ep.f32("scale", 1.0)?,
        two_sided: ep.bool("two_sided", false)?,
    };
    ep.finish()?;
    Ok(Some(e))
}

/// One `shapes[i]`: the keys every shape shares, then its type's constructor.
fn read_shape(p: &Params, ctx: &mut Context) -> Result<()> {
    let (_, create) = p.plugin(&SHAPES)?;
    let transform = transform::parse(p.get("transform"), &p.key_path("transform"))?;
    let material = material_ref(p, ctx)?;
    let mut shape = ShapeContext {
        base: ctx.base,
        transform,
        material,
        emission: emission(p)?,
        textures: ctx.textures,
        builder: ctx.builder,
        warnings: ctx.warnings,
    };
    create(p, &mut shape)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scene_kept_or_copied_has_one_fingerprint() {
        let json = r#"{"camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
            "shapes": [{"type": "quad", "size": [4, 4], "material": {"type": "matte"}}],
            "lights": [{"type": "distant", "direction": [0, 0, 1], "radiance": [1, 1, 1]}]}"#;
        let load = |opts| {
            let copied = from_value(&parse_json(json).unwrap(), Path::new("."), opts).unwrap();
            let kept = from_str(json, Path::new("."), opts).unwrap();
            (copied.fingerprint(), kept.fingerprint())
        };
        let (copied, kept) = load(LoadOptions::default());
        assert_eq!(copied, kept);
        let other = LoadOptions {
            spp: Some(3),
            ..Default::default()
        };
        assert_ne!(load(other).1, kept, "the overrides are part of it");
    }
}
