//! Object transforms from JSON: a list of operations applied to points in list order
//! (the first entry is applied first, as in Mitsuba's `<transform>`).

use crate::core::error::{Error, Result};
use crate::core::params::{join, number, numbers, type_name, vec3, Params};
use glam::{Mat4, Vec3};
use serde_json::Value;

/// Operation names accepted in a transform list.
pub const TRANSFORM_OPS: &[&str] = &["translate", "rotate", "scale", "matrix", "look_at"];

/// Parses a transform list at `path`; `None` is the identity.
pub fn parse(value: Option<&Value>, path: &str) -> Result<Mat4> {
    let Some(value) = value else {
        return Ok(Mat4::IDENTITY);
    };
    let ops = value.as_array().ok_or_else(|| {
        Error::at(
            path,
            format!(
                "expected an array of operations, found {}",
                type_name(value)
            ),
        )
    })?;
    let mut m = Mat4::IDENTITY;
    for (i, op) in ops.iter().enumerate() {
        let op_path = format!("{path}[{i}]");
        m = parse_op(op, &op_path)? * m;
    }
    if !m.is_finite() || m.determinant() == 0.0 {
        return Err(Error::at(path, "the transform is singular (a zero scale?)"));
    }
    Ok(m)
}

fn parse_op(op: &Value, path: &str) -> Result<Mat4> {
    let obj = op.as_object().filter(|o| o.len() == 1).ok_or_else(|| {
        Error::at(
            path,
            format!(
                "expected an object with one key, one of: {}",
                TRANSFORM_OPS.join(", ")
            ),
        )
    })?;
    let (name, arg) = obj.iter().next().expect("one key");
    let arg_path = join(path, name);
    match name.as_str() {
        "translate" => Ok(Mat4::from_translation(vec3(arg, &arg_path)?)),
        "scale" => {
            let s = match arg {
                Value::Number(_) => Vec3::splat(number(arg, &arg_path)?),
                _ => vec3(arg, &arg_path)?,
            };
            if s.x * s.y * s.z == 0.0 {
                return Err(Error::at(arg_path, "scale must not be zero"));
            }
            Ok(Mat4::from_scale(s))
        }
        "rotate" => {
            let p = Params::new(arg, &arg_path)?;
            let axis = p.req_vec3("axis")?.normalize_or_zero();
            if axis == Vec3::ZERO {
                return Err(p.error("axis", "must not be zero"));
            }
            let angle = p.req_f32("angle")?;
            p.finish()?;
            Ok(Mat4::from_axis_angle(axis, angle.to_radians()))
        }
        "matrix" => {
            let xs = numbers(arg, &arg_path)?;
            let arr: [f32; 16] = xs
                .try_into()
                .map_err(|_| Error::at(&arg_path, "expected 16 numbers, row-major"))?;
            Ok(Mat4::from_cols_array(&arr).transpose())
        }
        "look_at" => {
            let p = Params::new(arg, &arg_path)?;
            let from = p.req_vec3("from")?;
            let to = p.req_vec3("to")?;
            let up = p.vec3("up", Vec3::Y)?;
            p.finish()?;
            look_at(from, to, up)
                .ok_or_else(|| Error::at(arg_path, "`from`, `to` and `up` must not be collinear"))
        }
        other => Err(Error::at(
            path,
            format!(
                "unknown operation \"{other}\"; valid: {}",
                TRANSFORM_OPS.join(", ")
            ),
        )),
    }
}

/// A frame at `from` whose +z points at `to` and whose +y leans toward `up`.
pub fn look_at(from: Vec3, to: Vec3, up: Vec3) -> Option<Mat4> {
    let z = (to - from).normalize_or_zero();
    let x = up.cross(z).normalize_or_zero();
    if z == Vec3::ZERO || x == Vec3::ZERO {
        return None;
    }
    let y = z.cross(x);
    Some(Mat4::from_cols(
        x.extend(0.0),
        y.extend(0.0),
        z.extend(0.0),
        from.extend(1.0),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn operations_apply_in_list_order() {
        let v = json!([{"scale": 2}, {"translate": [1, 0, 0]}]);
        let m = parse(Some(&v), "t").unwrap();
        // Scale first, then translate: (1,0,0) -> (2,0,0) -> (3,0,0).
        assert!((m.transform_point3(Vec3::X) - Vec3::new(3.0, 0.0, 0.0)).length() < 1e-6);
        let v = json!([{"rotate": {"axis": [0, 0, 1], "angle": 90}}]);
        let m = parse(Some(&v), "t").unwrap();
        assert!((m.transform_point3(Vec3::X) - Vec3::Y).length() < 1e-6);
    }

    #[test]
    fn matrix_is_row_major_and_errors_name_the_path() {
        let v = json!([{"matrix": [1,0,0,5, 0,1,0,0, 0,0,1,0, 0,0,0,1]}]);
        let m = parse(Some(&v), "t").unwrap();
        assert_eq!(m.transform_point3(Vec3::ZERO), Vec3::new(5.0, 0.0, 0.0));
        let e = parse(Some(&json!([{"scael": 2}])), "shapes[0].transform").unwrap_err();
        assert_eq!(e.path.as_deref(), Some("shapes[0].transform[0]"));
        let e = parse(Some(&json!([{"scale": 0}])), "t").unwrap_err();
        assert!(e.message.contains("zero"), "{e}");
    }
}
