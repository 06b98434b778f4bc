//! Procedural meshes the project makes itself (its assets and its benchmark scenes).

use crate::core::mesh::TriangleMesh;
use glam::{Mat4, Vec3};
use std::f32::consts::TAU;

/// A tube of radius `r` around the (p, q) torus knot, `n` rings of `m` vertices.
pub fn torus_knot(p: f32, q: f32, r: f32, n: u32, m: u32) -> TriangleMesh {
    let curve = |t: f32| {
        let rr = 2.0 + (q * t).cos();
        Vec3::new(rr * (p * t).cos(), rr * (p * t).sin(), -(q * t).sin())
    };
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for i in 0..n {
        let t = i as f32 / n as f32 * TAU;
        let c = curve(t);
        let tangent = (curve(t + 1e-3) - curve(t - 1e-3)).normalize();
        let side = tangent.cross(c).normalize();
        let up = side.cross(tangent);
        for j in 0..m {
            let a = j as f32 / m as f32 * TAU;
            let nrm = side * a.cos() + up * a.sin();
            positions.push(c + nrm * r);
            normals.push(nrm);
        }
    }
    let mut triangles = Vec::new();
    for i in 0..n {
        for j in 0..m {
            let (i1, j1) = ((i + 1) % n, (j + 1) % m);
            let v = |a: u32, b: u32| a * m + b;
            triangles.push([v(i, j), v(i1, j), v(i1, j1)]);
            triangles.push([v(i, j), v(i1, j1), v(i, j1)]);
        }
    }
    // Make faces counter-clockwise seen from outside (the normals' side).
    let [a, b, c] = triangles[0];
    let (pa, pb, pc) = (
        positions[a as usize],
        positions[b as usize],
        positions[c as usize],
    );
    if (pb - pa).cross(pc - pa).dot(normals[a as usize]) < 0.0 {
        triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    TriangleMesh {
        positions,
        normals: Some(normals),
        uvs: None,
        triangles,
        base_color: Vec3::new(0.8, 0.55, 0.15),
        base_color_texture: None,
        transform: Mat4::IDENTITY,
    }
}
