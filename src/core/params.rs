//! Typed, path-aware access to a plugin's JSON object.
//!
//! Like pbrt's ParamSet and Mitsuba's Properties: a plugin reads the keys it knows, and
//! [`Params::finish`] turns every key it did not read into an error that names the JSON path
//! and lists the keys that are valid there.

use crate::core::error::{Error, Result};
use glam::Vec3;
use serde_json::{Map, Value};
use std::cell::RefCell;

/// One JSON object being read by a plugin, with the path that leads to it.
pub struct Params<'a> {
    map: &'a Map<String, Value>,
    path: String,
    known: RefCell<Vec<&'static str>>,
}

/// The JSON type name of a value, for error messages.
pub fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// Joins a parent JSON path and a key (`scene` + `camera` = `camera`).
pub fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// Reads a JSON number as a finite f32.
pub fn number(v: &Value, path: &str) -> Result<f32> {
    number_at(v, || path.to_string())
}

/// [`number`] with its path made only for an error: meshes have millions of numbers.
fn number_at(v: &Value, path: impl FnOnce() -> String) -> Result<f32> {
    let Some(x) = v.as_f64() else {
        let msg = format!("expected a number, found {}", type_name(v));
        return Err(Error::at(path(), msg));
    };
    let y = x as f32;
    if !y.is_finite() {
        return Err(Error::at(
            path(),
            format!("{x} is not a finite 32-bit number"),
        ));
    }
    Ok(y)
}

/// Reads a JSON array of numbers.
pub fn numbers(v: &Value, path: &str) -> Result<Vec<f32>> {
    let arr = v.as_array().ok_or_else(|| {
        Error::at(
            path,
            format!("expected an array of numbers, found {}", type_name(v)),
        )
    })?;
    arr.iter()
        .enumerate()
        .map(|(i, x)| number_at(x, || format!("{path}[{i}]")))
        .collect()
}

/// Reads a JSON array of exactly three numbers.
pub fn vec3(v: &Value, path: &str) -> Result<Vec3> {
    let xs = numbers(v, path)?;
    match xs[..] {
        [x, y, z] => Ok(Vec3::new(x, y, z)),
        _ => Err(Error::at(
            path,
            format!("expected 3 numbers [x, y, z], found {}", xs.len()),
        )),
    }
}

impl<'a> Params<'a> {
    /// Wraps `value`, which must be an object, found at `path`.
    pub fn new(value: &'a Value, path: impl Into<String>) -> Result<Self> {
        let path = path.into();
        let map = value.as_object().ok_or_else(|| {
            Error::at(
                &path,
                format!("expected an object, found {}", type_name(value)),
            )
        })?;
        Ok(Params {
            map,
            path,
            known: RefCell::new(Vec::new()),
        })
    }

    /// The JSON path of this object.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The JSON path of `key` inside this object.
    pub fn key_path(&self, key: &str) -> String {
        join(&self.path, key)
    }

    /// An error located at `key` inside this object.
    pub fn error(&self, key: &str, message: impl Into<String>) -> Error {
        Error::at(self.key_path(key), message)
    }

    /// The raw value of `key`, marking the key as known.
    pub fn get(&self, key: &'static str) -> Option<&'a Value> {
        self.known.borrow_mut().push(key);
        self.map.get(key)
    }

    /// This object's `type` looked up in `registry`: the registered name and constructor.
    pub fn plugin<C: Copy>(
        &self,
        registry: &crate::core::plugins::Registry<C>,
    ) -> Result<(&'static str, C)> {
        registry.get(self.type_name()?, &self.key_path("type"))
    }

    /// The `"type"` string of this object.
    pub fn type_name(&self) -> Result<&'a str> {
        match self.get("type") {
            Some(Value::String(s)) => Ok(s),
            Some(v) => {
                Err(self.error("type", format!("expected a string, found {}", type_name(v))))
            }
            None => Err(Error::at(&self.path, "missing key \"type\"")),
        }
    }

    /// An optional number.
    pub fn opt_f32(&self, key: &'static str) -> Result<Option<f32>> {
        self.get(key)
            .map(|v| number(v, &self.key_path(key)))
            .transpose()
    }

    /// A number with a default.
    pub fn f32(&self, key: &'static str, default: f32) -> Result<f32> {
        Ok(self.opt_f32(key)?.unwrap_or(default))
    }

    /// A number that must be > 0.
    pub fn positive_f32(&self, key: &'static str, default: f32) -> Result<f32> {
        let x = self.f32(key, default)?;
        if x <= 0.0 {
            return Err(self.error(key, format!("must be > 0, found {x}")));
        }
        Ok(x)
    }

    /// A required number.
    pub fn req_f32(&self, key: &'static str) -> Result<f32> {
        self.opt_f32(key)?
            .ok_or_else(|| Error::at(&self.path, format!("missing key \"{key}\"")))
    }

    /// A non-negative integer with a default.
    pub fn u32(&self, key: &'static str, default: u32) -> Result<u32> {
        match self.get(key) {
            None => Ok(default),
            Some(v) => v
                .as_u64()
                .and_then(|x| u32::try_from(x).ok())
                .ok_or_else(|| {
                    self.error(key, format!("expected a non-negative integer, found {v}"))
                }),
        }
    }

    /// A boolean with a default.
    pub fn bool(&self, key: &'static str, default: bool) -> Result<bool> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Bool(b)) => Ok(*b),
            Some(v) => Err(self.error(key, format!("expected a boolean, found {}", type_name(v)))),
        }
    }

    /// An optional string.
    pub fn opt_string(&self, key: &'static str) -> Result<Option<&'a str>> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(v) => Err(self.error(key, format!("expected a string, found {}", type_name(v)))),
        }
    }

    /// A required string.
    pub fn req_string(&self, key: &'static str) -> Result<&'a str> {
        self.opt_string(key)?
            .ok_or_else(|| Error::at(&self.path, format!("missing key \"{key}\"")))
    }

    /// An optional `[x, y, z]`.
    pub fn opt_vec3(&self, key: &'static str) -> Result<Option<Vec3>> {
        self.get(key)
            .map(|v| vec3(v, &self.key_path(key)))
            .transpose()
    }

    /// An `[x, y, z]` with a default.
    pub fn vec3(&self, key: &'static str, default: Vec3) -> Result<Vec3> {
        Ok(self.opt_vec3(key)?.unwrap_or(default))
    }

    /// A required `[x, y, z]`.
    pub fn req_vec3(&self, key: &'static str) -> Result<Vec3> {
        self.opt_vec3(key)?
            .ok_or_else(|| Error::at(&self.path, format!("missing key \"{key}\"")))
    }

    /// A colour: `[r, g, b]` or one number for grey; every component must be >= 0.
    pub fn rgb(&self, key: &'static str, default: Vec3) -> Result<Vec3> {
        let path = self.key_path(key);
        let c = match self.get(key) {
            None => return Ok(default),
            Some(v @ Value::Number(_)) => Vec3::splat(number(v, &path)?),
            Some(v) => vec3(v, &path)?,
        };
        if c.min_element() < 0.0 {
            return Err(Error::at(
                path,
                format!("colour components must be >= 0, found {c}"),
            ));
        }
        Ok(c)
    }

    /// An optional array of numbers.
    pub fn opt_numbers(&self, key: &'static str) -> Result<Option<Vec<f32>>> {
        self.get(key)
            .map(|v| numbers(v, &self.key_path(key)))
            .transpose()
    }

    /// A `[width, height]` pair of positive numbers (a size in world units); `default` when
    /// the key is absent, an error naming the key when it is required and absent.
    pub fn size(&self, key: &'static str, default: Option<[f32; 2]>) -> Result<[f32; 2]> {
        let [w, h] = match (self.opt_numbers(key)?, default) {
            (Some(v), _) => match v[..] {
                [w, h] => [w, h],
                _ => return Err(self.error(key, "expected [width, height]")),
            },
            (None, Some(d)) => d,
            (None, None) => return Err(self.error(key, "missing; expected [width, height]")),
        };
        if w <= 0.0 || h <= 0.0 {
            return Err(self.error(key, format!("must be > 0, found [{w}, {h}]")));
        }
        Ok([w, h])
    }

    /// A `[width, height]` pair of positive integers.
    pub fn resolution(&self, key: &'static str, default: [u32; 2]) -> Result<[u32; 2]> {
        let Some(v) = self.get(key) else {
            return Ok(default);
        };
        let bad = || {
            self.error(
                key,
                format!("expected [width, height] of positive integers, found {v}"),
            )
        };
        let arr = v.as_array().ok_or_else(bad)?;
        let dims: Vec<u32> = arr
            .iter()
            .map(|x| {
                x.as_u64()
                    .and_then(|x| u32::try_from(x).ok())
                    .filter(|&x| x > 0)
            })
            .collect::<Option<_>>()
            .ok_or_else(bad)?;
        match dims[..] {
            [w, h] => Ok([w, h]),
            _ => Err(bad()),
        }
    }

    /// Errors on the first key that no reader asked for, listing the known keys.
    pub fn finish(&self) -> Result<()> {
        let mut known = self.known.borrow().clone();
        known.sort_unstable();
        known.dedup();
        let mut keys: Vec<&String> = self.map.keys().collect();
        keys.sort();
        match keys.into_iter().find(|k| !known.contains(&k.as_str())) {
            None => Ok(()),
            Some(k) => Err(Error::at(
                join(&self.path, k),
                format!("unknown key; known: {}", known.join(", ")),
            )),
        }
    }
}
