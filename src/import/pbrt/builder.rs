//! The directives of a pbrt-v3 scene, applied in order, into the equivalent JSON scene.

use super::reader::{Params, Reader, Tok, Token};
use super::textures::{Kind, NamedTextures};
use crate::core::error::{Error, Result};
use glam::{DMat4, DVec3};
use serde_json::{json, Map, Value};
use std::path::Path;

pub(super) fn rgb(v: [f64; 3]) -> Value {
    json!(v)
}

pub(super) fn matrix_json(m: &DMat4) -> Value {
    // Row-major, as the JSON `matrix` operation reads it.
    json!([{ "matrix": m.transpose().to_cols_array() }])
}

#[derive(Clone)]
pub(super) struct State {
    pub(super) ctm: DMat4,
    pub(super) material: Value,
    pub(super) area: Option<Value>,
}

pub(super) struct Builder {
    pub(super) state: State,
    /// Saved states, each with where its `AttributeBegin` or `TransformBegin` stands.
    pub(super) attributes: Vec<(State, String)>,
    pub(super) transforms: Vec<(DMat4, String)>,
    pub(super) named: Map<String, Value>,
    pub(super) top: Map<String, Value>,
    pub(super) shapes: Vec<Value>,
    pub(super) lights: Vec<Value>,
    pub(super) in_world: bool,
    /// The `Camera` directive.
    pub(super) camera: Option<PbrtCamera>,
    /// A sampler (parallax's JSON name) replacing the file's, as `--sampler` asks.
    pub(super) sampler_override: Option<String>,
    /// The `Texture` directives so far.
    pub(super) textures: NamedTextures,
    /// The object being defined (`ObjectBegin`), with its shapes and their transforms.
    pub(super) object: Option<(String, Vec<(DMat4, Value)>)>,
    /// Defined objects.
    pub(super) objects: std::collections::HashMap<String, Vec<(DMat4, Value)>>,
    /// The `PixelFilter` directive, as the JSON film's `filter`.
    pub(super) filter: Option<Value>,
    /// `loopsubdiv` shapes subdivided so far: a file that includes one mesh several times
    /// (the paper's scene: three killeroos) subdivides it once.
    pub(super) subdivided: Vec<(SubdivInput, Value)>,
}

/// What a `loopsubdiv` shape's result depends on: its points, indices and levels.
pub(super) struct SubdivInput {
    points: Vec<f64>,
    indices: Vec<usize>,
    levels: f64,
}

impl PartialEq for SubdivInput {
    /// The same bits: -0 and 0 are not the same input, and NaN is itself.
    fn eq(&self, o: &Self) -> bool {
        let same = |a: &f64, b: &f64| a.to_bits() == b.to_bits();
        self.indices == o.indices
            && same(&self.levels, &o.levels)
            && self.points.len() == o.points.len()
            && self.points.iter().zip(&o.points).all(|(a, b)| same(a, b))
    }
}

/// pbrt-v3's film resolution where `Film` does not give one.
const PBRT_RESOLUTION: [u64; 2] = [1280, 720];

/// What the `Camera` directive gave.
#[derive(Clone, Copy)]
pub(super) struct PbrtCamera {
    /// `perspective`, `orthographic` or `environment`.
    kind: &'static str,
    /// Field of view, degrees.
    fov: f64,
    /// Camera to world.
    to_world: DMat4,
    /// `lensradius` and `focaldistance`, camera space.
    lens: (f64, f64),
    /// `screenwindow` [x_min, x_max, y_min, y_max], screen space, where given.
    screen_window: Option<[f64; 4]>,
    /// `frameaspectratio`, where given (pbrt-v3's default is the film's).
    frame: Option<f64>,
}

impl PbrtCamera {
    /// pbrt-v3's screen window for a `w` × `h` film: [x_min, x_max, y_min, y_max], [-1, 1]
    /// on the shorter side of the frame unless `screenwindow` gives it.
    fn screen(&self, w: f64, h: f64) -> [f64; 4] {
        if let Some(sw) = self.screen_window {
            return sw;
        }
        let frame = self.frame.unwrap_or(w / h);
        match frame > 1.0 {
            true => [-frame, frame, -1.0, 1.0],
            false => [-1.0, 1.0, -1.0 / frame, 1.0 / frame],
        }
    }
}

impl Default for Builder {
    fn default() -> Self {
        Builder {
            state: State {
                ctm: DMat4::IDENTITY,
                material: json!({"type": "matte", "kd": 0.5}),
                area: None,
            },
            attributes: Vec::new(),
            transforms: Vec::new(),
            named: Map::new(),
            top: Map::new(),
            shapes: Vec::new(),
            lights: Vec::new(),
            in_world: false,
            camera: None,
            sampler_override: None,
            textures: NamedTextures::default(),
            object: None,
            objects: Default::default(),
            filter: None,
            subdivided: Vec::new(),
        }
    }
}

/// pbrt-v3's LookAt: the world-to-camera transform of a camera at `pos` looking at `look`.
pub(super) fn look_at(pos: DVec3, look: DVec3, up: DVec3) -> Option<DMat4> {
    let dir = (look - pos).normalize_or_zero();
    let right = up.normalize_or_zero().cross(dir).normalize_or_zero();
    if dir == DVec3::ZERO || right == DVec3::ZERO {
        return None;
    }
    let new_up = dir.cross(right);
    let cam_to_world = DMat4::from_cols(
        right.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        pos.extend(1.0),
    );
    Some(cam_to_world.inverse())
}

impl Builder {
    pub(super) fn run(mut self, r: &mut Reader) -> Result<Value> {
        while let Some(t) = r.next() {
            let Tok::Ident(name) = &t.tok else {
                return Err(r.err_at(&t, "expected a directive"));
            };
            self.directive(r, &t, name)?;
        }
        if self.in_world {
            return Err(r.err_at(&r.last(), "file ends before WorldEnd"));
        }
        let cam = self
            .camera
            .ok_or_else(|| Error::msg(format!("{}: no Camera directive", r.files[0].display())))?;
        let mut top = self.top;
        let film = top
            .entry("film")
            .or_insert_with(|| json!({"resolution": PBRT_RESOLUTION}));
        if let Some(filter) = self.filter.take() {
            film["filter"] = filter;
        }
        let res = film["resolution"].clone();
        top.insert(
            "camera".into(),
            camera_json(
                &cam,
                res[0].as_f64().unwrap_or(PBRT_RESOLUTION[0] as f64),
                res[1].as_f64().unwrap_or(PBRT_RESOLUTION[1] as f64),
            ),
        );
        if !self.textures.json.is_empty() {
            top.insert("textures".into(), Value::Object(self.textures.json));
        }
        top.insert("shapes".into(), Value::Array(self.shapes));
        top.insert("lights".into(), Value::Array(self.lights));
        Ok(Value::Object(top))
    }

    pub(super) fn mul(&mut self, m: DMat4) {
        self.state.ctm *= m;
    }

    pub(super) fn directive(&mut self, r: &mut Reader, t: &Token, name: &str) -> Result<()> {
        match name {
            "Translate" => {
                let v = r.nums(3)?;
                self.mul(DMat4::from_translation(DVec3::new(v[0], v[1], v[2])));
            }
            "Scale" => {
                let v = r.nums(3)?;
                self.mul(DMat4::from_scale(DVec3::new(v[0], v[1], v[2])));
            }
            "Rotate" => {
                let v = r.nums(4)?;
                let axis = DVec3::new(v[1], v[2], v[3]).normalize_or_zero();
                if axis == DVec3::ZERO {
                    return Err(r.err_at(t, "Rotate: zero axis"));
                }
                self.mul(DMat4::from_axis_angle(axis, v[0].to_radians()));
            }
            "LookAt" => {
                let v = r.nums(9)?;
                let m = look_at(
                    DVec3::new(v[0], v[1], v[2]),
                    DVec3::new(v[3], v[4], v[5]),
                    DVec3::new(v[6], v[7], v[8]),
                )
                .ok_or_else(|| r.err_at(t, "LookAt: eye, target and up are degenerate"))?;
                self.mul(m);
            }
            "Transform" | "ConcatTransform" => {
                let v = r.num_list(16)?;
                // pbrt reads the 16 numbers as the transpose of the matrix applied to column vectors.
                let m = DMat4::from_cols_array(&v.try_into().expect("16 numbers"));
                if name == "Transform" {
                    self.state.ctm = m;
                } else {
                    self.mul(m);
                }
            }
            "Identity" => self.state.ctm = DMat4::IDENTITY,
            "WorldBegin" => {
                self.in_world = true;
                self.state.ctm = DMat4::IDENTITY;
            }
            "WorldEnd" => {
                self.in_world = false;
                if let Some((name, _)) = &self.object {
                    return Err(r.err_at(
                        t,
                        &format!("ObjectBegin \"{name}\" is never closed by ObjectEnd"),
                    ));
                }
                // As pbrt-v3: unclosed blocks are dropped at WorldEnd, with a warning each.
                let open = self
                    .attributes
                    .drain(..)
                    .map(|(_, at)| (at, "AttributeBegin"));
                let open = open.chain(
                    self.transforms
                        .drain(..)
                        .map(|(_, at)| (at, "TransformBegin")),
                );
                for (at, what) in open.collect::<Vec<_>>() {
                    r.warnings.push(format!(
                        "{at}: {what} is never closed (ignored at WorldEnd)"
                    ));
                }
            }
            "AttributeBegin" => self.attributes.push((self.state.clone(), r.loc(t))),
            "AttributeEnd" => {
                self.state = self
                    .attributes
                    .pop()
                    .ok_or_else(|| r.err_at(t, "AttributeEnd without AttributeBegin"))?
                    .0;
            }
            "TransformBegin" => self.transforms.push((self.state.ctm, r.loc(t))),
            "TransformEnd" => {
                self.state.ctm = self
                    .transforms
                    .pop()
                    .ok_or_else(|| r.err_at(t, "TransformEnd without TransformBegin"))?
                    .0;
            }
            "Include" => {
                let file = r.string()?;
                let base = r.dir_of(t);
                let mut path = base.join(&file);
                // pbrt's own scenes keep meshes in geometry/; a copy that flattened the folders
                // has the file beside the scene. Use it, and say so.
                let beside = Path::new(&file).file_name().map(|n| base.join(n));
                if let Some(b) = beside.filter(|b| !path.exists() && b.exists()) {
                    r.warnings.push(format!(
                        "{}: Include \"{file}\" not found; using {}",
                        r.loc(t),
                        b.display()
                    ));
                    path = b;
                }
                let toks = r.tokenize_file(&path, Some(t))?;
                let at = r.pos;
                r.tokens.splice(at..at, toks);
            }
            "Camera" => self.camera(r, t)?,
            "Film" => self.film(r, t)?,
            "Sampler" => self.sampler(r, t)?,
            "Integrator" => self.integrator(r, t)?,
            "PixelFilter" => self.filter = Some(pixel_filter(r, t)?),
            "Material" => {
                let ty = r.string()?;
                let p = r.params(&format!("Material \"{ty}\""), t)?;
                self.state.material =
                    material(&ty, &p, &self.textures, &self.named, &mut r.warnings)?;
            }
            "MakeNamedMaterial" => {
                let name = r.string()?;
                let p = r.params(&format!("MakeNamedMaterial \"{name}\""), t)?;
                let ty = p
                    .string("type")
                    .ok_or_else(|| p.err("missing \"string type\"".into()))?;
                let m = material(&ty, &p, &self.textures, &self.named, &mut r.warnings)?;
                self.named.insert(name, m);
            }
            "NamedMaterial" => {
                let name = r.string()?;
                self.state.material = self.named.get(&name).cloned().ok_or_else(|| {
                    r.err_at(t, &format!("NamedMaterial \"{name}\" was never made"))
                })?;
            }
            "Texture" => self.textures.define(r, t, &self.state.ctm)?,
            "LightSource" => self.light(r, t)?,
            "AreaLightSource" => {
                let ty = r.string()?;
                let p = r.params(&format!("AreaLightSource \"{ty}\""), t)?;
                if ty != "diffuse" {
                    return Err(p.err("only \"diffuse\" area lights are supported".into()));
                }
                let l = p.spectrum("L", [1.0; 3])?;
                let scale = light_scale(&p, &mut r.warnings)?;
                let two = p.bool("twosided", false);
                p.unused(&mut r.warnings, "not used by parallax");
                let radiance: [f64; 3] = std::array::from_fn(|c| l[c] * scale[c]);
                self.state.area = Some(json!({"radiance": rgb(radiance), "two_sided": two}));
            }
            "Shape" => self.shape(r, t)?,
            "ObjectBegin" => {
                let name = r.string()?;
                if self.object.is_some() {
                    return Err(r.err_at(t, "ObjectBegin inside another ObjectBegin"));
                }
                // As pbrt-v3: an object definition is an attribute block.
                self.attributes.push((self.state.clone(), r.loc(t)));
                self.object = Some((name, Vec::new()));
            }
            "ObjectEnd" => {
                let (name, shapes) = (self.object.take())
                    .ok_or_else(|| r.err_at(t, "ObjectEnd without ObjectBegin"))?;
                self.objects.insert(name, shapes);
                self.state = (self.attributes.pop())
                    .ok_or_else(|| r.err_at(t, "ObjectEnd without its AttributeBegin"))?
                    .0;
            }
            "ObjectInstance" => {
                let name = r.string()?;
                if self.object.is_some() {
                    return Err(r.err_at(t, "ObjectInstance inside an ObjectBegin"));
                }
                let shapes = self.objects.get(&name).ok_or_else(|| {
                    r.err_at(
                        t,
                        &format!("ObjectInstance \"{name}\": no ObjectBegin \"{name}\" before it"),
                    )
                })?;
                // A copy of each shape, under the instance's transform then its own.
                for (ctm, shape) in shapes {
                    let mut copy = shape.clone();
                    copy["transform"] = matrix_json(&(self.state.ctm * *ctm));
                    self.shapes.push(copy);
                }
            }
            other => return Err(r.err_at(t, &format!("unsupported directive \"{other}\""))),
        }
        Ok(())
    }

    pub(super) fn camera(&mut self, r: &mut Reader, t: &Token) -> Result<()> {
        let ty = r.string()?;
        let p = r.params(&format!("Camera \"{ty}\""), t)?;
        let Some(kind) = ["perspective", "orthographic", "environment"]
            .into_iter()
            .find(|k| *k == ty)
        else {
            return Err(p.err(
                "only \"perspective\", \"orthographic\" and \"environment\" cameras are supported"
                    .into(),
            ));
        };
        if kind != "perspective" && p.float("lensradius", 0.0)? != 0.0 {
            return Err(p.err(format!(
                "depth of field on the {kind} camera is not supported"
            )));
        }
        let lens = (p.float("lensradius", 0.0)?, p.float("focaldistance", 1e6)?);
        if !(lens.0 >= 0.0 && lens.1 > 0.0) {
            return Err(p.err("\"lensradius\" must be >= 0 and \"focaldistance\" > 0".into()));
        }
        let to_world = self.state.ctm.inverse();
        let (sx, sy) = (to_world.x_axis.length(), to_world.y_axis.length());
        let sz = to_world.z_axis.length();
        if kind == "environment"
            && ((sx - sy).abs() > 1e-6 * sx.max(sy) || (sx - sz).abs() > 1e-6 * sx.max(sz))
        {
            return Err(p.err(
                "an environment camera under a transform that scales unevenly is not supported"
                    .into(),
            ));
        }
        if ty == "orthographic" && (sx - sy).abs() > 1e-6 * sx.max(sy) {
            return Err(p.err(
                "an orthographic camera under a transform that scales x and y differently is not supported"
                    .into(),
            ));
        }
        if lens.0 > 0.0 && (sx - sy).abs() > 1e-6 * sx.max(sy) {
            return Err(p.err(
                "depth of field under a camera transform that scales x and y differently is not supported"
                    .into(),
            ));
        }
        let screen_window = match p.nums("screenwindow")? {
            Some(w) if w.len() == 4 && w[0] < w[1] && w[2] < w[3] => Some([w[0], w[1], w[2], w[3]]),
            Some(_) => {
                return Err(p.err(
                    "\"screenwindow\" must be [x_min x_max y_min y_max], each min below its max"
                        .into(),
                ))
            }
            None => None,
        };
        let frame = match p.find("frameaspectratio") {
            Some(_) => match p.float("frameaspectratio", 1.0)? {
                f if f > 0.0 && f.is_finite() => Some(f),
                f => return Err(p.err(format!("\"frameaspectratio\" must be > 0, found {f}"))),
            },
            None => None,
        };
        // Only the perspective camera reads `fov` (pbrt-v3 reports it unused on the others);
        // `halffov`, where positive, is half of it (pbrt-v3's hack for Structure Synth).
        let fov = match (kind, p.float("halffov", -1.0)?) {
            ("perspective", half) if half > 0.0 => 2.0 * half,
            ("perspective", _) => p.float("fov", 90.0)?,
            _ => 90.0,
        };
        p.unused(&mut r.warnings, "not used by parallax");
        self.camera = Some(PbrtCamera {
            kind,
            fov,
            to_world,
            lens,
            screen_window,
            frame,
        });
        Ok(())
    }

    pub(super) fn film(&mut self, r: &mut Reader, t: &Token) -> Result<()> {
        let ty = r.string()?;
        let p = r.params(&format!("Film \"{ty}\""), t)?;
        if ty != "image" {
            return Err(p.err("only \"image\" films are supported".into()));
        }
        if p.find("cropwindow").is_some() || p.find("pixelbounds").is_some() {
            return Err(p.err("\"cropwindow\" / \"pixelbounds\" are not supported".into()));
        }
        let x = p.float("xresolution", PBRT_RESOLUTION[0] as f64)?;
        let y = p.float("yresolution", PBRT_RESOLUTION[1] as f64)?;
        // pbrt-v3 scales every pixel by `scale` and clamps bright samples to
        // `maxsampleluminance` (default none).
        let scale = p.float("scale", 1.0)?;
        let max = p.float("maxsampleluminance", f64::INFINITY)?;
        let mut film = json!({"resolution": [x as u64, y as u64]});
        if scale != 1.0 {
            film["scale"] = json!(scale);
        }
        if max != f64::INFINITY {
            film["max_sample_luminance"] = json!(max);
        }
        if let Some(f) = p.string("filename") {
            film["output"] = json!(f);
        }
        p.unused(&mut r.warnings, "not used by parallax");
        self.top.insert("film".into(), film);
        Ok(())
    }

    pub(super) fn sampler(&mut self, r: &mut Reader, t: &Token) -> Result<()> {
        let ty = r.string()?;
        let p = r.params(&format!("Sampler \"{ty}\""), t)?;
        if let Some(name) = &self.sampler_override {
            let s = replaced_sampler(&ty, &p, name, &mut r.warnings)?;
            self.top.insert("sampler".into(), s);
            return Ok(());
        }
        let s = match ty.as_str() {
            "halton" => json!({"type": "halton", "spp": p.float("pixelsamples", 16.0)? as u64}),
            "random" => {
                r.warnings.push(format!(
                    "{}: Sampler \"random\": parallax's independent sampler, uniform like pbrt-v3's but with other random numbers",
                    p.at
                ));
                json!({"type": "independent", "spp": p.float("pixelsamples", 4.0)? as u64})
            }
            "02sequence" | "lowdiscrepancy" => {
                let asked = p.float("pixelsamples", 16.0)?;
                if !(asked >= 1.0 && asked.fract() == 0.0 && asked <= (1u64 << 31) as f64) {
                    return Err(p.err(format!(
                        "\"pixelsamples\" must be a whole number >= 1, found {asked}"
                    )));
                }
                let spp = (asked as u64).next_power_of_two();
                if spp != asked as u64 {
                    r.warnings.push(format!(
                        "{}: Sampler \"{ty}\": {asked} pixel samples rounded up to {spp}, a power of two, as pbrt-v3 does",
                        p.at
                    ));
                }
                r.warnings.push(format!(
                    "{}: Sampler \"{ty}\": parallax's (0, 2)-sequence sampler, scrambled and shuffled like pbrt-v3's but with other random numbers",
                    p.at
                ));
                json!({"type": "02sequence", "spp": spp})
            }
            "stratified" => {
                let grid = [p.float("xsamples", 4.0)?, p.float("ysamples", 4.0)?];
                if !grid.iter().all(|&n| n >= 1.0 && n.fract() == 0.0) {
                    return Err(
                        p.err("\"xsamples\" and \"ysamples\" must be whole numbers >= 1".into())
                    );
                }
                json!({"type": "stratified", "grid": grid, "jitter": p.bool("jitter", true)})
            }
            other => {
                // A different sampler gives different noise: refused, not replaced.
                return Err(p.err(format!(
                    "sampler \"{other}\" is not supported (halton, random, stratified and 02sequence are; `--sampler NAME` renders the scene with one of parallax's)"
                )));
            }
        };
        p.unused(&mut r.warnings, "not used by parallax");
        self.top.insert("sampler".into(), s);
        Ok(())
    }

    pub(super) fn integrator(&mut self, r: &mut Reader, t: &Token) -> Result<()> {
        let ty = r.string()?;
        let p = r.params(&format!("Integrator \"{ty}\""), t)?;
        let depth = p.float("maxdepth", 5.0)?;
        if !(0.0..=u32::MAX as f64).contains(&depth) {
            return Err(p.err(format!("\"maxdepth\" must be >= 0, found {depth}")));
        }
        let integrator = match ty.as_str() {
            "whitted" => json!({"type": "whitted", "max_depth": depth as u64}),
            "path" => {
                let rr = p.float("rrthreshold", 1.0)?;
                json!({"type": "path", "max_depth": depth as u64, "rr_threshold": rr})
            }
            _ => {
                return Err(
                    p.err("only the \"whitted\" and \"path\" integrators are supported".into())
                )
            }
        };
        p.unused(&mut r.warnings, "not used by parallax");
        self.top.insert("integrator".into(), integrator);
        Ok(())
    }

    /// A light's `scale` as pbrt-v3 reads it: a spectrum (`rgb`, `color`); pbrt-v3 does not
    /// find a `float scale` and ignores it, and so does this, with a warning.
    pub(super) fn light(&mut self, r: &mut Reader, t: &Token) -> Result<()> {
        let ty = r.string()?;
        let p = r.params(&format!("LightSource \"{ty}\""), t)?;
        let m = self.state.ctm;
        let scale = light_scale(&p, &mut r.warnings)?;
        let scaled = |v: [f64; 3]| -> [f64; 3] { std::array::from_fn(|c| v[c] * scale[c]) };
        let point = |v: [f64; 3]| m.transform_point3(DVec3::from(v)).to_array();
        let light = match ty.as_str() {
            "point" => json!({"type": "point", "position": point(p.triple("from", [0.0; 3])?),
                              "intensity": rgb(scaled(p.spectrum("I", [1.0; 3])?))}),
            "spot" => json!({"type": "spot", "position": point(p.triple("from", [0.0; 3])?),
                             "target": point(p.triple("to", [0.0, 0.0, 1.0])?),
                             "intensity": rgb(scaled(p.spectrum("I", [1.0; 3])?)),
                             "cone_angle": p.float("coneangle", 30.0)?, "cone_delta_angle": p.float("conedeltaangle", 5.0)?}),
            "goniometric" => {
                let intensity = rgb(scaled(p.spectrum("I", [1.0; 3])?));
                match p.string("mapname") {
                    // pbrt-v3 without a map: a point light at the transform's origin.
                    None => {
                        json!({"type": "point", "position": point([0.0; 3]), "intensity": intensity})
                    }
                    Some(map) => json!({"type": "goniometric", "file": map, "intensity": intensity,
                                        "transform": matrix_json(&m)}),
                }
            }
            "projection" => {
                let mut l = json!({"type": "projection", "intensity": rgb(scaled(p.spectrum("I", [1.0; 3])?)),
                                   "fov": p.float("fov", 45.0)?, "transform": matrix_json(&m)});
                if let Some(map) = p.string("mapname") {
                    l["file"] = json!(map);
                }
                l
            }
            "distant" => {
                let from = DVec3::from(p.triple("from", [0.0; 3])?);
                let to = DVec3::from(p.triple("to", [0.0, 0.0, 1.0])?);
                let dir = m.transform_vector3(from - to);
                json!({"type": "distant", "direction": dir.to_array(), "radiance": rgb(scaled(p.spectrum("L", [1.0; 3])?))})
            }
            "infinite" => {
                let mut env = json!({"type": "environment", "radiance": rgb(scaled(p.spectrum("L", [1.0; 3])?))});
                if let Some(map) = p.string("mapname") {
                    let r = glam::DMat3::from_mat4(m);
                    if !(r.transpose() * r).abs_diff_eq(glam::DMat3::IDENTITY, 1e-6) {
                        return Err(p.err(
                            "an environment map under a transform that scales or shears is not supported".into(),
                        ));
                    }
                    env["file"] = json!(map);
                    if m != DMat4::IDENTITY {
                        env["transform"] = matrix_json(&m);
                    }
                }
                env
            }
            other => return Err(p.err(format!("unsupported light \"{other}\""))),
        };
        p.unused(&mut r.warnings, "not used by parallax");
        self.lights.push(light);
        Ok(())
    }

    pub(super) fn shape(&mut self, r: &mut Reader, t: &Token) -> Result<()> {
        let ty = r.string()?;
        let p = r.params(&format!("Shape \"{ty}\""), t)?;
        let mut shape = match ty.as_str() {
            "trianglemesh" => {
                let pts = p
                    .nums("P")?
                    .ok_or_else(|| p.err("missing \"point P\"".into()))?;
                if pts.len() % 3 != 0 || pts.is_empty() {
                    return Err(p.err("\"P\" must hold x y z triples".into()));
                }
                let n = pts.len() / 3;
                let indices: Vec<usize> = match p.indices("indices")? {
                    Some(v) => v,
                    None if n == 3 => vec![0, 1, 2],
                    None => return Err(p.err("missing \"integer indices\"".into())),
                };
                if let Some(bad) = indices.iter().find(|&&i| i >= n) {
                    return Err(p.err(format!("index {bad} out of range ({n} vertices)")));
                }
                if !indices.len().is_multiple_of(3) {
                    return Err(p.err("\"indices\" must come in threes".into()));
                }
                let mut s = json!({"type": "mesh", "positions": pts, "indices": indices});
                if let Some(nrm) = p.nums("N")? {
                    s["normals"] = json!(nrm);
                }
                if let Some(uv) = mesh_uvs(&p, n, &mut r.warnings)? {
                    s["uvs"] = json!(uv);
                }
                s
            }
            "sphere" | "disk" | "cylinder" | "cone" | "paraboloid" | "hyperboloid" => {
                quadric_shape(&ty, &p)?
            }
            "loopsubdiv" => self.loop_subdiv_shape(&p)?,
            "heightfield" => heightfield_shape(&p)?,
            "plymesh" => {
                let file = p
                    .string("filename")
                    .ok_or_else(|| p.err("missing \"string filename\"".into()))?;
                let base = r.dir_of(t);
                crate::import::ply::read(&base.join(&file))
                    .map_err(|e| p.err(e.to_string()))?
                    .to_shape_json()
            }
            other => return Err(p.err(format!("unsupported shape \"{other}\""))),
        };
        p.unused(&mut r.warnings, "not used by parallax");
        shape["material"] = self.state.material.clone();
        if let Some((name, shapes)) = &mut self.object {
            if self.state.area.is_some() {
                r.warnings.push(format!(
                    "{}: Shape \"{ty}\" in ObjectBegin \"{name}\": its area light is ignored (pbrt-v3 does not support area lights in instances either)",
                    r.loc(t)
                ));
            }
            shapes.push((self.state.ctm, shape));
            return Ok(());
        }
        shape["transform"] = matrix_json(&self.state.ctm);
        if let Some(e) = &self.state.area {
            shape["emission"] = e.clone();
        }
        self.shapes.push(shape);
        Ok(())
    }
}

/// pbrt's quadrics: the JSON shape of the same name with the parameters given (the JSON
/// shapes take pbrt's names and defaults).
fn quadric_shape(ty: &str, p: &Params) -> Result<Value> {
    let keys: &[&str] = match ty {
        "sphere" => &["radius", "zmin", "zmax", "phimax"],
        "disk" => &["height", "radius", "innerradius", "phimax"],
        "cylinder" | "paraboloid" => &["radius", "zmin", "zmax", "phimax"],
        "cone" => &["height", "radius", "phimax"],
        _ => &["phimax"],
    };
    let mut shape = json!({ "type": ty });
    for &key in keys {
        if p.find(key).is_some() {
            shape[key] = json!(p.float(key, 0.0)?);
        }
    }
    if ty == "hyperboloid" {
        shape["p1"] = json!(p.triple("p1", [0.0, 0.0, 0.0])?);
        shape["p2"] = json!(p.triple("p2", [1.0, 1.0, 1.0])?);
    }
    Ok(shape)
}

impl Builder {
    /// pbrt's `loopsubdiv`: the control mesh subdivided `nlevels` times (default 3) and pushed
    /// to the limit surface, as an inline mesh with limit normals; the same input twice is
    /// subdivided once.
    fn loop_subdiv_shape(&mut self, p: &Params) -> Result<Value> {
        let input = SubdivInput {
            points: p
                .nums("P")?
                .ok_or_else(|| p.err("missing \"point P\"".into()))?,
            indices: p
                .indices("indices")?
                .ok_or_else(|| p.err("missing \"integer indices\"".into()))?,
            levels: p.float("nlevels", 3.0)?,
        };
        if let Some((_, done)) = self.subdivided.iter().find(|(i, _)| *i == input) {
            return Ok(done.clone());
        }
        let shape = loop_subdiv(&input, p)?;
        self.subdivided.push((input, shape.clone()));
        Ok(shape)
    }
}

/// [`Builder::loop_subdiv_shape`]'s work, with `p` for its errors.
fn loop_subdiv(input: &SubdivInput, p: &Params) -> Result<Value> {
    let (pts, idx, levels) = (&input.points, &input.indices, input.levels);
    if !pts.len().is_multiple_of(3) || !idx.len().is_multiple_of(3) {
        return Err(p.err("\"P\" and \"indices\" must come in threes".into()));
    }
    if !(0.0..=8.0).contains(&levels) {
        return Err(p.err(format!("\"nlevels\" {levels} is outside 0..8")));
    }
    let control: Vec<DVec3> = pts
        .chunks_exact(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .collect();
    let tris: Vec<[usize; 3]> = idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let sub = crate::import::loop_subdiv::subdivide(&control, &tris, levels as u32)
        .map_err(|e| p.err(e.message))?;
    Ok(sub.to_mesh().map_err(|e| p.err(e.message))?.to_shape_json())
}

/// The sampler `name` (one of parallax's, by its JSON name) in place of the file's sampler
/// `ty`, with as many samples per pixel as pbrt-v3 would take for `ty`; warns that it did.
fn replaced_sampler(ty: &str, p: &Params, name: &str, warnings: &mut Vec<String>) -> Result<Value> {
    let spp = match ty {
        "stratified" => p.float("xsamples", 4.0)? * p.float("ysamples", 4.0)?,
        "random" => p.float("pixelsamples", 4.0)?,
        _ => p.float("pixelsamples", 16.0)?,
    };
    if !(spp >= 1.0 && spp.fract() == 0.0 && spp <= u32::MAX as f64) {
        return Err(p.err(format!(
            "{spp} samples per pixel: must be a whole number >= 1"
        )));
    }
    warnings.push(format!(
        "{}: Sampler \"{ty}\": replaced by parallax's \"{name}\" with {spp} samples per pixel (--sampler)",
        p.at
    ));
    Ok(json!({"type": name, "spp": spp as u64}))
}

/// pbrt-v3's heightfield: `nu` × `nv` heights `Pz` over the unit square of object space, row
/// by row, as a triangle mesh with (u, v) = (x, y) and two triangles per cell, as pbrt-v3
/// splits them.
fn heightfield_shape(p: &Params) -> Result<Value> {
    let (nu, nv) = (p.float("nu", -1.0)?, p.float("nv", -1.0)?);
    if !(nu >= 2.0 && nv >= 2.0 && nu.fract() == 0.0 && nv.fract() == 0.0) {
        return Err(p.err(format!(
            "\"nu\" and \"nv\" must be whole numbers >= 2, found {nu} and {nv}"
        )));
    }
    let (nu, nv) = (nu as usize, nv as usize);
    let z = p
        .nums("Pz")?
        .ok_or_else(|| p.err("missing \"float Pz\"".into()))?;
    if z.len() != nu * nv {
        return Err(p.err(format!("\"Pz\" holds {} heights for {nu} × {nv}", z.len())));
    }
    let (mut positions, mut uvs) = (Vec::new(), Vec::new());
    for y in 0..nv {
        for x in 0..nu {
            // pbrt-v3 divides in single precision.
            let (u, v) = (
                (x as f32 / (nu - 1) as f32) as f64,
                (y as f32 / (nv - 1) as f32) as f64,
            );
            positions.extend([u, v, z[x + y * nu]]);
            uvs.extend([u, v]);
        }
    }
    let vert = |x: usize, y: usize| x + y * nu;
    let mut indices = Vec::new();
    for y in 0..nv - 1 {
        for x in 0..nu - 1 {
            indices.extend([vert(x, y), vert(x + 1, y), vert(x + 1, y + 1)]);
            indices.extend([vert(x, y), vert(x + 1, y + 1), vert(x, y + 1)]);
        }
    }
    Ok(json!({"type": "mesh", "positions": positions, "indices": indices, "uvs": uvs}))
}

/// pbrt's perspective camera as an off-axis window: the screen window (by default [-1, 1] on
/// the shorter image axis) at distance 1, scaled by tan(fov / 2); raster right is camera +x
/// and raster up camera +y. A thin lens's radius and focal distance go from camera to world
/// units.
pub(super) fn camera_json(cam: &PbrtCamera, w: f64, h: f64) -> Value {
    let m = &cam.to_world;
    let screen = cam.screen(w, h);
    match cam.kind {
        "orthographic" => {
            return orthographic_json(
                m,
                screen,
                cam.screen_window.is_some() || cam.frame.is_some(),
            )
        }
        "environment" => return environment_json(m),
        _ => {}
    }
    let t = (cam.fov.to_radians() * 0.5).tan();
    let [x0, x1, y0, y1] = screen.map(|v| v * t);
    let origin = m.transform_point3(DVec3::ZERO);
    let center = m.transform_point3(DVec3::new(0.5 * (x0 + x1), 0.5 * (y0 + y1), 1.0));
    let right = m.transform_vector3(DVec3::X);
    let up = m.transform_vector3(DVec3::Y);
    let mut camera = json!({"type": "perspective", "from": origin.to_array(),
           "window": {"center": center.to_array(), "right": right.normalize().to_array(),
                      "up": up.normalize().to_array(),
                      "size": [(x1 - x0) * right.length(), (y1 - y0) * up.length()]}});
    let (radius, focal) = cam.lens;
    if radius > 0.0 {
        camera["lens_radius"] = json!(radius * right.length());
        camera["focal_distance"] = json!(focal * m.transform_vector3(DVec3::Z).length());
    }
    camera
}

/// A camera of type `ty` in the frame of camera-to-world `m`: `from`, `to`, `up`, and pbrt's
/// own `right` (its camera space is left-handed).
fn framed_camera_json(ty: &str, m: &DMat4) -> Value {
    let from = m.transform_point3(DVec3::ZERO);
    let dir = m.transform_vector3(DVec3::Z);
    let (right, up) = (m.transform_vector3(DVec3::X), m.transform_vector3(DVec3::Y));
    json!({"type": ty, "from": from.to_array(), "to": (from + dir).to_array(),
           "up": up.normalize().to_array(), "right": right.normalize().to_array()})
}

/// pbrt's environment camera.
fn environment_json(m: &DMat4) -> Value {
    framed_camera_json("environment", m)
}

/// pbrt's orthographic camera: its screen window in camera units, scaled by the camera
/// transform (x and y must scale alike); written as `screen` where it is the default window
/// ([-1, 1] on the shorter axis), else as `screen_window`.
fn orthographic_json(m: &DMat4, screen: [f64; 4], given: bool) -> Value {
    let mut camera = framed_camera_json("orthographic", m);
    let scale = m.transform_vector3(DVec3::X).length();
    match given {
        true => camera["screen_window"] = json!(screen.map(|v| v * scale)),
        false => camera["screen"] = json!(2.0 * scale),
    }
    camera
}

/// A triangle mesh's `uv` or `st` (pbrt-v3 takes either, as point2 or float), two per vertex;
/// as pbrt-v3, a count that does not match the vertices drops them, with a warning.
fn mesh_uvs(p: &Params, vertices: usize, warnings: &mut Vec<String>) -> Result<Option<Vec<f64>>> {
    let uv = match p.nums("uv")? {
        Some(uv) => uv,
        None => match p.nums("st")? {
            Some(st) => st,
            None => return Ok(None),
        },
    };
    if uv.len() != 2 * vertices {
        warnings.push(format!(
            "{}: {}: {} texture coordinates for {vertices} vertices; ignored, as pbrt-v3 does",
            p.at,
            p.what,
            uv.len() / 2
        ));
        return Ok(None);
    }
    Ok(Some(uv))
}

pub(super) fn material(
    ty: &str,
    p: &Params,
    tex: &NamedTextures,
    named: &Map<String, Value>,
    warnings: &mut Vec<String>,
) -> Result<Value> {
    let rgb = |name: &str, default: f64| tex.param(p, name, Kind::Spectrum, default);
    let float = |name: &str, default: f64| tex.param(p, name, Kind::Float, default);
    let m = match ty {
        "matte" => json!({"type": "matte", "kd": rgb("Kd", 0.5)?, "sigma": float("sigma", 0.0)?}),
        "plastic" => {
            json!({"type": "plastic", "kd": rgb("Kd", 0.25)?, "ks": rgb("Ks", 0.25)?,
                   "roughness": float("roughness", 0.1)?, "remap_roughness": p.bool("remaproughness", true)})
        }
        "mirror" => json!({"type": "mirror", "kr": rgb("Kr", 0.9)?}),
        "metal" => {
            let mut m = json!({"type": "metal", "remap_roughness": p.bool("remaproughness", true)});
            for (key, json_key) in [("eta", "eta"), ("k", "k")] {
                if let Some(v) = p.opt_spectrum(key)? {
                    m[json_key] = json!(v);
                }
            }
            match (
                p.find("uroughness").is_some(),
                p.find("vroughness").is_some(),
            ) {
                (false, false) => m["roughness"] = float("roughness", 0.01)?,
                // pbrt-v3: either missing is the roughness.
                _ => {
                    let r = float("roughness", 0.01)?;
                    m["uroughness"] = tex.param(p, "uroughness", Kind::Float, 0.0)?;
                    m["vroughness"] = tex.param(p, "vroughness", Kind::Float, 0.0)?;
                    for key in ["uroughness", "vroughness"] {
                        if p.find(key).is_none() {
                            m[key] = r.clone();
                        }
                    }
                }
            }
            m
        }
        "substrate" => {
            // pbrt-v3 reads only uroughness and vroughness here (0.1 each).
            let (u, v) = (float("uroughness", 0.1)?, float("vroughness", 0.1)?);
            json!({"type": "substrate", "kd": rgb("Kd", 0.5)?, "ks": rgb("Ks", 0.5)?,
                   "uroughness": u, "vroughness": v,
                   "remap_roughness": p.bool("remaproughness", true)})
        }
        "glass" => {
            // pbrt-v3 reads only uroughness and vroughness here (0 each: smooth).
            let (u, v) = (float("uroughness", 0.0)?, float("vroughness", 0.0)?);
            let eta = match p.nums("eta")? {
                Some(v) => v[0],
                None => p.float("index", 1.5)?,
            };
            let mut m = json!({"type": "glass", "kr": rgb("Kr", 1.0)?, "kt": rgb("Kt", 1.0)?,
                   "eta": eta, "remap_roughness": p.bool("remaproughness", true)});
            if u == v {
                m["roughness"] = u;
            } else {
                (m["uroughness"], m["vroughness"]) = (u, v);
            }
            m
        }
        "translucent" => {
            json!({"type": "translucent", "kd": rgb("Kd", 0.25)?, "ks": rgb("Ks", 0.25)?,
                   "reflect": rgb("reflect", 0.5)?, "transmit": rgb("transmit", 0.5)?,
                   "roughness": float("roughness", 0.1)?,
                   "remap_roughness": p.bool("remaproughness", true)})
        }
        "uber" => {
            let (u, v) = (
                p.find("uroughness").is_some(),
                p.find("vroughness").is_some(),
            );
            // pbrt-v3's uber: a missing uroughness is the roughness, a missing vroughness
            // the uroughness.
            let r = float("roughness", 0.1)?;
            let rough = match (u, v) {
                (false, false) => json!({ "roughness": r }),
                (u, v) => {
                    let ur = if u { float("uroughness", 0.0)? } else { r };
                    let vr = if v {
                        float("vroughness", 0.0)?
                    } else {
                        ur.clone()
                    };
                    json!({ "uroughness": ur, "vroughness": vr })
                }
            };
            let eta = match p.find("eta") {
                Some(_) => p.float("eta", 1.5)?,
                None => p.float("index", 1.5)?,
            };
            let mut m = json!({"type": "uber", "kd": rgb("Kd", 0.25)?, "ks": rgb("Ks", 0.25)?,
                   "kr": rgb("Kr", 0.0)?, "kt": rgb("Kt", 0.0)?,
                   "eta": eta, "opacity": rgb("opacity", 1.0)?,
                   "remap_roughness": p.bool("remaproughness", true)});
            for (k, v) in rough.as_object().expect("an object") {
                m[k] = v.clone();
            }
            m
        }
        "mix" => {
            // pbrt-v3's MixMaterial: namedmaterial1 weighted by amount, namedmaterial2 by
            // 1 − amount (either may be a mix); both inline here, as every shape's material is.
            let mut parts = Vec::with_capacity(2);
            for key in ["namedmaterial1", "namedmaterial2"] {
                let name = p.string(key).unwrap_or_default();
                let m = named
                    .get(&name)
                    .ok_or_else(|| p.err(format!("{key} \"{name}\": no such named material")))?;
                parts.push(m.clone());
            }
            json!({"type": "mix", "materials": parts, "amount": rgb("amount", 0.5)?})
        }
        other => return Err(p.err(format!("unsupported material \"{other}\""))),
    };
    // pbrt-v3's mix reads no bump map of its own (its first material's bends the normal).
    let mut m = m;
    if ty != "mix" && p.find("bumpmap").is_some() {
        m["bump"] = float("bumpmap", 0.0)?;
    }
    p.find("type");
    p.unused(warnings, "not used by parallax");
    Ok(m)
}

/// pbrt-v3's `PixelFilter` (box, gaussian, mitchell, sinc, triangle, with their parameters
/// and defaults) as the JSON film's `filter`.
fn pixel_filter(r: &mut Reader, t: &Token) -> Result<Value> {
    let ty = r.string()?;
    let p = r.params(&format!("PixelFilter \"{ty}\""), t)?;
    let default_radius = match ty.as_str() {
        "box" => 0.5,
        "gaussian" | "mitchell" | "triangle" => 2.0,
        "sinc" => 4.0,
        other => return Err(p.err(format!("unsupported filter \"{other}\""))),
    };
    let radius = [
        p.float("xwidth", default_radius)?,
        p.float("ywidth", default_radius)?,
    ];
    let mut filter = json!({"type": ty, "radius": radius});
    let extra: &[(&str, &str, f64)] = match ty.as_str() {
        "gaussian" => &[("alpha", "alpha", 2.0)],
        "mitchell" => &[("B", "b", 1.0 / 3.0), ("C", "c", 1.0 / 3.0)],
        "sinc" => &[("tau", "tau", 3.0)],
        _ => &[],
    };
    for &(key, json_key, default) in extra {
        filter[json_key] = json!(p.float(key, default)?);
    }
    p.unused(&mut r.warnings, "not used by parallax");
    Ok(filter)
}

/// The `scale` of a light as pbrt-v3 reads it (FindOneSpectrum): `rgb` or `color` values; a
/// `float scale`, which pbrt-v3 does not find, is ignored with a warning naming file:line.
fn light_scale(p: &Params, warnings: &mut Vec<String>) -> Result<[f64; 3]> {
    let Some(param) = p.find("scale") else {
        return Ok([1.0; 3]);
    };
    match param.ty.as_str() {
        "rgb" | "color" => p.triple("scale", [1.0; 3]),
        "float" => {
            warnings.push(format!(
                "{}: {}: \"float scale\" ignored: pbrt-v3 reads a light's scale as a spectrum \
                 (\"rgb scale\"), and ignores a float one",
                p.at, p.what
            ));
            Ok([1.0; 3])
        }
        other => Err(p.err(format!(
            "\"{other} scale\": only rgb and color scales are supported"
        ))),
    }
}
