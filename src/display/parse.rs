//! The scene file's `display` block (docs/scene-format.md, "display").

use super::{AngleMap, Diffuser, DiffuserModel, Display, Screen};
use crate::core::error::{Error, Result};
use crate::core::params::{type_name, vec3, Params};
use crate::render::film::check_fits;
use glam::{DVec2, DVec3, UVec2, Vec3};
use serde_json::Value;

/// Reads the `display` block at `p`. `resolution` (from the command line) replaces
/// `screen.resolution`.
pub fn display(p: &Params, resolution: Option<UVec2>) -> Result<Display> {
    let screen = screen(&sub(p, "screen")?, resolution)?;
    let projectors = match p.get("projectors") {
        Some(v) => points(v, &p.key_path("projectors"))?,
        None => return Err(Error::at(p.path(), "missing key \"projectors\"")),
    };
    let (viewers, weights) = observers(&sub(p, "observers")?)?;
    let diffuser = match p.get("diffuser") {
        Some(v) => diffuser(&Params::new(v, p.key_path("diffuser"))?)?,
        None => return Err(Error::at(p.path(), "missing key \"diffuser\"")),
    };
    let bounds = match p.opt_numbers("bounds")? {
        None => [0.0, 1.0],
        Some(b) if b.len() == 2 && b[0] < b[1] => [b[0] as f64, b[1] as f64],
        Some(b) => {
            return Err(p.error(
                "bounds",
                format!("expected [min, max] with min < max, found {b:?}"),
            ))
        }
    };
    let display = Display {
        screen,
        projectors,
        viewers,
        viewer_weights: weights,
        diffuser,
        bounds,
    };
    p.finish()?;
    validate(&display, p.path())?;
    Ok(display)
}

fn sub<'a>(p: &Params<'a>, key: &'static str) -> Result<Params<'a>> {
    let v = p
        .get(key)
        .ok_or_else(|| Error::at(p.path(), format!("missing key \"{key}\"")))?;
    Params::new(v, p.key_path(key))
}

fn screen(p: &Params, resolution: Option<UVec2>) -> Result<Screen> {
    let [w, h] = p.size("size", None)?;
    let res = UVec2::from(p.resolution("resolution", [800, 600])?);
    let res = resolution.unwrap_or(res);
    check_fits(res, &p.key_path("resolution"))?;
    let center = p.vec3("center", Vec3::ZERO)?;
    let right = p.vec3("right", Vec3::X)?.normalize_or_zero();
    let up = p.vec3("up", Vec3::Y)?;
    // Keep `right`, make `up` orthogonal to it.
    let up = (up - right * up.dot(right)).normalize_or_zero();
    if right == Vec3::ZERO || up == Vec3::ZERO {
        return Err(p.error("up", "`right` and `up` must be non-zero and not parallel"));
    }
    let normal = match p.opt_vec3("normal")? {
        None => right.cross(up),
        Some(n) => {
            let n = n.normalize_or_zero();
            if n.dot(right).abs() > 1e-4 || n.dot(up).abs() > 1e-4 || n == Vec3::ZERO {
                return Err(p.error(
                    "normal",
                    "must be non-zero and orthogonal to `right` and `up`",
                ));
            }
            n
        }
    };
    p.finish()?;
    Ok(Screen {
        size: DVec2::new(w as f64, h as f64),
        resolution: res,
        center,
        right,
        up,
        normal,
    })
}

fn dvec(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

/// A row `{"count", "first", "last"}`, a list of rows, or `{"positions": [[x,y,z], ...]}`.
fn points(v: &Value, path: &str) -> Result<Vec<DVec3>> {
    if let Value::Array(rows) = v {
        let mut all = Vec::new();
        for (i, r) in rows.iter().enumerate() {
            all.extend(points(r, &format!("{path}[{i}]"))?);
        }
        return Ok(all);
    }
    let p = Params::new(v, path)?;
    let pts = row_or_list(&p)?;
    p.finish()?;
    Ok(pts)
}

fn row_or_list(p: &Params) -> Result<Vec<DVec3>> {
    if let Some(list) = p.get("positions") {
        let arr = list.as_array().ok_or_else(|| {
            p.error(
                "positions",
                format!("expected an array of [x, y, z], found {}", type_name(list)),
            )
        })?;
        return arr
            .iter()
            .enumerate()
            .map(|(i, x)| vec3(x, &format!("{}[{i}]", p.key_path("positions"))).map(dvec))
            .collect();
    }
    let count = p.u32("count", 0)?;
    let first = dvec(p.req_vec3("first")?);
    let last = dvec(p.vec3("last", first.as_vec3())?);
    if count == 1 && first != last {
        return Err(p.error("count", "one point cannot span from `first` to `last`"));
    }
    Ok((0..count)
        .map(|i| {
            let t = if count > 1 {
                i as f64 / (count - 1) as f64
            } else {
                0.0
            };
            first + (last - first) * t
        })
        .collect())
}

fn observers(p: &Params) -> Result<(Vec<DVec3>, Vec<f64>)> {
    let viewers = row_or_list(p)?;
    let n = viewers.len();
    let weights = match p.opt_numbers("weights")? {
        None => vec![1.0; n],
        Some(w) if w.len() != n => {
            return Err(p.error("weights", format!("{} weights for {n} viewers", w.len())))
        }
        Some(w) if w.iter().any(|&x| x < 0.0) || w.iter().all(|&x| x == 0.0) => {
            return Err(p.error("weights", "must be >= 0 and not all zero"))
        }
        Some(w) => w.into_iter().map(f64::from).collect(),
    };
    p.finish()?;
    let sum: f64 = weights.iter().sum();
    Ok((viewers, weights.into_iter().map(|w| w / sum).collect()))
}

fn diffuser(p: &Params) -> Result<Diffuser> {
    // Values are checked with the rest of the display in `validate`.
    let sigma_rho = p.req_f32("sigma_rho")? as f64;
    let sigma_eta = match p.get("sigma_eta") {
        None | Some(Value::Null) => None,
        Some(v) => Some(crate::core::params::number(v, &p.key_path("sigma_eta"))? as f64),
    };
    let angle = AngleMap::parse(p.opt_string("angle")?.unwrap_or("tan"))
        .map_err(|m| p.error("angle", m))?;
    let model = DiffuserModel::parse(p.opt_string("model")?.unwrap_or("conical"))
        .map_err(|m| p.error("model", m))?;
    p.finish()?;
    Ok(Diffuser {
        sigma_rho,
        sigma_eta,
        angle,
        model,
    })
}

/// Checks the values and the geometry the model needs, for a scene's `display` block and for
/// a report.json's alike; errors name `path`'s keys.
pub fn validate(d: &Display, path: &str) -> Result<()> {
    let at = |key: &str, msg: String| Error::at(crate::core::params::join(path, key), msg);
    let sigma_rho = d.diffuser.sigma_rho;
    if !(sigma_rho > 0.0 && sigma_rho.is_finite()) {
        return Err(at(
            "diffuser.sigma_rho",
            format!("must be > 0, found {sigma_rho}"),
        ));
    }
    if let Some(s) = d
        .diffuser
        .sigma_eta
        .filter(|s| !(*s > 0.0 && s.is_finite()))
    {
        return Err(at(
            "diffuser.sigma_eta",
            format!("must be > 0 or null, found {s}"),
        ));
    }
    let size = d.screen.size;
    if !(size.min_element() > 0.0 && size.is_finite()) {
        return Err(at("screen.size", format!("must be > 0, found {size}")));
    }
    if d.screen.resolution.min_element() == 0 {
        return Err(at(
            "screen.resolution",
            format!("must be >= 1, found {}", d.screen.resolution),
        ));
    }
    if let Some((i, p)) = d
        .projectors
        .iter()
        .enumerate()
        .find(|(_, p)| !p.is_finite())
    {
        return Err(at(
            "projectors",
            format!("projector {i} at {p} is not finite"),
        ));
    }
    if let Some((k, e)) = d.viewers.iter().enumerate().find(|(_, e)| !e.is_finite()) {
        return Err(at("observers", format!("viewer {k} at {e} is not finite")));
    }
    let w = &d.viewer_weights;
    if w.iter().any(|x| !(*x >= 0.0 && x.is_finite())) || w.iter().all(|&x| x == 0.0) {
        return Err(at(
            "observers.weights",
            "must be finite, >= 0 and not all zero".into(),
        ));
    }
    if d.bounds[0] >= d.bounds[1] || d.bounds.iter().any(|b| !b.is_finite()) {
        return Err(at(
            "bounds",
            format!("expected [min, max] with min < max, found {:?}", d.bounds),
        ));
    }
    if d.projectors.is_empty() {
        return Err(at("projectors", "no projectors".into()));
    }
    if let Some((i, p)) = d.projectors.iter().enumerate().find(|(_, p)| p.z >= 0.0) {
        return Err(at(
            "projectors",
            format!(
                "projector {i} at z = {} is not behind the screen (z must be < 0)",
                p.z
            ),
        ));
    }
    if d.viewers.len() < 2 {
        return Err(at(
            "observers",
            "at least two viewers are needed to define the viewer line".into(),
        ));
    }
    if let Some((k, e)) = d.viewers.iter().enumerate().find(|(_, e)| e.z <= 0.0) {
        return Err(at(
            "observers",
            format!(
                "viewer {k} at z = {} is not in front of the screen (z must be > 0)",
                e.z
            ),
        ));
    }
    let scale = d.viewers.iter().map(|e| e.length()).fold(0.0, f64::max);
    if let Some((j, k)) = coincident(&d.viewers, scale) {
        return Err(at(
            "observers",
            format!("viewers {j} and {k} coincide at {}", d.viewers[k]),
        ));
    }
    // Two projectors at one place would make B's rows equal: the problem then has no
    // unique optimum, and the images of the two cannot be told apart by any viewer.
    let scale = d.projectors.iter().map(|p| p.length()).fold(0.0, f64::max);
    if let Some((j, k)) = coincident(&d.projectors, scale) {
        return Err(at(
            "projectors",
            format!("projectors {j} and {k} coincide at {}", d.projectors[k]),
        ));
    }
    let a = d.viewers[0];
    let dir = (d.viewers[d.viewers.len() - 1] - a).normalize();
    if dir.x.hypot(dir.y) <= 1e-9 {
        return Err(at(
            "observers",
            "the viewer line is parallel to the screen normal".into(),
        ));
    }
    if let Some(k) = d
        .viewers
        .iter()
        .position(|e| (*e - a).cross(dir).length() > 1e-6 * scale)
    {
        return Err(at(
            "observers",
            format!("viewer {k} is off the line through the first and last viewers"),
        ));
    }
    Ok(())
}

/// The first pair (j < k) of points closer than 1e-12·`scale`.
fn coincident(points: &[DVec3], scale: f64) -> Option<(usize, usize)> {
    points.iter().enumerate().find_map(|(k, e)| {
        points[..k]
            .iter()
            .position(|f| (*f - *e).length() <= 1e-12 * scale)
            .map(|j| (j, k))
    })
}
