//! Loop subdivision as pbrt-v3 does it (src/shapes/loopsubdiv.cpp): `levels` rounds of 1-to-4
//! triangle splits with Loop's even (β) and odd (3/8, 1/8) masks and the boundary rules, then
//! every vertex pushed to its limit position, with limit-surface normals from the tangent masks.
//! Topology is index-based: each face knows its three vertices and the faces across its edges.

use crate::core::error::{Error, Result};
use crate::core::mesh::TriangleMesh;
use glam::DVec3;
use std::collections::HashMap;
use std::f64::consts::PI;

const NONE: usize = usize::MAX;

fn next(i: usize) -> usize {
    (i + 1) % 3
}

fn prev(i: usize) -> usize {
    (i + 2) % 3
}

#[derive(Clone, Copy)]
struct Vert {
    p: DVec3,
    start_face: usize,
    child: usize,
    regular: bool,
    boundary: bool,
}

#[derive(Clone, Copy)]
struct Face {
    v: [usize; 3],
    f: [usize; 3],
    children: [usize; 4],
}

struct Mesh {
    verts: Vec<Vert>,
    faces: Vec<Face>,
}

impl Face {
    fn vnum(&self, vert: usize) -> usize {
        self.v
            .iter()
            .position(|&v| v == vert)
            .expect("vertex of this face")
    }
    fn next_face(&self, vert: usize) -> usize {
        self.f[self.vnum(vert)]
    }
    fn prev_face(&self, vert: usize) -> usize {
        self.f[prev(self.vnum(vert))]
    }
    fn next_vert(&self, vert: usize) -> usize {
        self.v[next(self.vnum(vert))]
    }
    fn prev_vert(&self, vert: usize) -> usize {
        self.v[prev(self.vnum(vert))]
    }
    fn other_vert(&self, v0: usize, v1: usize) -> usize {
        *self
            .v
            .iter()
            .find(|&&v| v != v0 && v != v1)
            .expect("a third vertex")
    }
}

/// Loop's β for an interior vertex of valence n.
fn beta(n: usize) -> f64 {
    if n == 3 {
        3.0 / 16.0
    } else {
        3.0 / (8.0 * n as f64)
    }
}

/// The weight that takes a vertex to its limit position.
fn loop_gamma(n: usize) -> f64 {
    1.0 / (n as f64 + 3.0 / (8.0 * beta(n)))
}

impl Mesh {
    fn build(p: &[DVec3], tris: &[[usize; 3]]) -> Result<Mesh> {
        let mut verts: Vec<Vert> = p
            .iter()
            .map(|&p| Vert {
                p,
                start_face: NONE,
                child: NONE,
                regular: false,
                boundary: false,
            })
            .collect();
        let mut faces: Vec<Face> = tris
            .iter()
            .map(|&v| Face {
                v,
                f: [NONE; 3],
                children: [NONE; 4],
            })
            .collect();
        for (i, f) in faces.iter().enumerate() {
            for &v in &f.v {
                verts[v].start_face = i;
            }
        }
        // Neighbours across edges; a third face on an edge is a non-manifold mesh.
        let mut edges: HashMap<(usize, usize), (usize, usize, bool)> = HashMap::new();
        for i in 0..faces.len() {
            for e in 0..3 {
                let (a, b) = (faces[i].v[e], faces[i].v[next(e)]);
                let key = (a.min(b), a.max(b));
                match edges.get_mut(&key) {
                    None => {
                        edges.insert(key, (i, e, false));
                    }
                    Some((f0, e0, done)) => {
                        if *done {
                            return Err(Error::msg(format!(
                                "non-manifold control mesh: edge {a}-{b} has more than two faces"
                            )));
                        }
                        faces[*f0].f[*e0] = i;
                        faces[i].f[e] = *f0;
                        *done = true;
                    }
                }
            }
        }
        let mut mesh = Mesh { verts, faces };
        for v in 0..mesh.verts.len() {
            let start = mesh.verts[v].start_face;
            if start == NONE {
                continue;
            }
            let mut f = start;
            loop {
                f = mesh.faces[f].next_face(v);
                if f == NONE || f == start {
                    break;
                }
            }
            mesh.verts[v].boundary = f == NONE;
            let n = mesh.valence(v);
            mesh.verts[v].regular = if mesh.verts[v].boundary {
                n == 4
            } else {
                n == 6
            };
        }
        Ok(mesh)
    }

    fn valence(&self, v: usize) -> usize {
        let start = self.verts[v].start_face;
        let mut nf = 1;
        let mut f = start;
        if !self.verts[v].boundary {
            loop {
                f = self.faces[f].next_face(v);
                if f == start || f == NONE {
                    return nf;
                }
                nf += 1;
            }
        }
        loop {
            f = self.faces[f].next_face(v);
            if f == NONE {
                break;
            }
            nf += 1;
        }
        f = start;
        loop {
            f = self.faces[f].prev_face(v);
            if f == NONE {
                break;
            }
            nf += 1;
        }
        nf + 1
    }

    /// The positions around v, in order (for a boundary vertex, from one boundary neighbour to
    /// the other).
    fn one_ring(&self, v: usize) -> Vec<DVec3> {
        let start = self.verts[v].start_face;
        let mut ring = Vec::new();
        let mut face = start;
        if !self.verts[v].boundary {
            loop {
                ring.push(self.verts[self.faces[face].next_vert(v)].p);
                face = self.faces[face].next_face(v);
                if face == start || face == NONE {
                    return ring;
                }
            }
        }
        loop {
            let f2 = self.faces[face].next_face(v);
            if f2 == NONE {
                break;
            }
            face = f2;
        }
        ring.push(self.verts[self.faces[face].next_vert(v)].p);
        loop {
            ring.push(self.verts[self.faces[face].prev_vert(v)].p);
            face = self.faces[face].prev_face(v);
            if face == NONE {
                return ring;
            }
        }
    }

    fn weight_one_ring(&self, v: usize, beta: f64) -> DVec3 {
        let ring = self.one_ring(v);
        let n = ring.len() as f64;
        self.verts[v].p * (1.0 - n * beta) + ring.iter().sum::<DVec3>() * beta
    }

    fn weight_boundary(&self, v: usize, beta: f64) -> DVec3 {
        let ring = self.one_ring(v);
        self.verts[v].p * (1.0 - 2.0 * beta) + (ring[0] + ring[ring.len() - 1]) * beta
    }

    fn refine(&self) -> Mesh {
        let mut verts: Vec<Vert> = Vec::with_capacity(self.verts.len() * 4);
        let mut old = self.verts.clone();
        let mut faces: Vec<Face> = Vec::with_capacity(self.faces.len() * 4);
        let mut old_faces = self.faces.clone();
        // Even vertices: the old ones, moved.
        for (i, v) in self.verts.iter().enumerate() {
            if v.start_face == NONE {
                continue;
            }
            let p = if !v.boundary {
                self.weight_one_ring(
                    i,
                    if v.regular {
                        1.0 / 16.0
                    } else {
                        beta(self.valence(i))
                    },
                )
            } else {
                self.weight_boundary(i, 1.0 / 8.0)
            };
            old[i].child = verts.len();
            verts.push(Vert {
                p,
                start_face: NONE,
                child: NONE,
                regular: v.regular,
                boundary: v.boundary,
            });
        }
        for f in old_faces.iter_mut() {
            for c in 0..4 {
                f.children[c] = faces.len();
                faces.push(Face {
                    v: [NONE; 3],
                    f: [NONE; 3],
                    children: [NONE; 4],
                });
            }
        }
        // Odd vertices: one per edge.
        let mut edge_verts: HashMap<(usize, usize), usize> = HashMap::new();
        for face in old_faces.iter() {
            for k in 0..3 {
                let (a, b) = (face.v[k], face.v[next(k)]);
                let key = (a.min(b), a.max(b));
                if edge_verts.contains_key(&key) {
                    continue;
                }
                let boundary = face.f[k] == NONE;
                let p = if boundary {
                    (self.verts[a].p + self.verts[b].p) * 0.5
                } else {
                    let o0 = self.verts[face.other_vert(a, b)].p;
                    let o1 = self.verts[old_faces[face.f[k]].other_vert(a, b)].p;
                    (self.verts[a].p + self.verts[b].p) * (3.0 / 8.0) + (o0 + o1) * (1.0 / 8.0)
                };
                edge_verts.insert(key, verts.len());
                verts.push(Vert {
                    p,
                    start_face: face.children[3],
                    child: NONE,
                    regular: true,
                    boundary,
                });
            }
        }
        // Even vertices' faces.
        for (i, v) in old.iter().enumerate() {
            if v.start_face != NONE {
                let f = &old_faces[v.start_face];
                verts[v.child].start_face = f.children[f.vnum(i)];
            }
        }
        // Faces' neighbours and vertices.
        for f in &old_faces {
            for j in 0..3 {
                faces[f.children[3]].f[j] = f.children[next(j)];
                faces[f.children[j]].f[next(j)] = f.children[3];
                let f2 = f.f[j];
                faces[f.children[j]].f[j] = if f2 == NONE {
                    NONE
                } else {
                    old_faces[f2].children[old_faces[f2].vnum(f.v[j])]
                };
                let f2 = f.f[prev(j)];
                faces[f.children[j]].f[prev(j)] = if f2 == NONE {
                    NONE
                } else {
                    old_faces[f2].children[old_faces[f2].vnum(f.v[j])]
                };
            }
            for j in 0..3 {
                faces[f.children[j]].v[j] = old[f.v[j]].child;
                let (a, b) = (f.v[j], f.v[next(j)]);
                let ev = edge_verts[&(a.min(b), a.max(b))];
                faces[f.children[j]].v[next(j)] = ev;
                faces[f.children[next(j)]].v[j] = ev;
                faces[f.children[3]].v[j] = ev;
            }
        }
        Mesh { verts, faces }
    }

    /// Moves every vertex to its limit position (all at once: each limit reads the refined
    /// positions of its neighbours).
    fn push_to_limit(&mut self) {
        let limits: Vec<DVec3> = (0..self.verts.len())
            .map(|i| match &self.verts[i] {
                v if v.start_face == NONE => v.p,
                v if v.boundary => self.weight_boundary(i, 1.0 / 5.0),
                _ => self.weight_one_ring(i, loop_gamma(self.valence(i))),
            })
            .collect();
        for (v, p) in self.verts.iter_mut().zip(limits) {
            v.p = p;
        }
    }

    /// Limit-surface normals from the tangent masks, as pbrt-v3 computes them: after every
    /// vertex has moved to its limit (the masks read the limit positions of the ring), and
    /// unnormalized (Cross(S, T)): only the normal interpolated across a triangle is normalized,
    /// so the lengths weight the interpolation.
    fn limit_normals(&self) -> Vec<DVec3> {
        let mut n = Vec::with_capacity(self.verts.len());
        for (i, v) in self.verts.iter().enumerate() {
            if v.start_face == NONE {
                n.push(DVec3::ZERO);
                continue;
            }
            let ring = self.one_ring(i);
            let k = ring.len();
            let (s, t) = if !v.boundary {
                let mut s = DVec3::ZERO;
                let mut t = DVec3::ZERO;
                for (j, r) in ring.iter().enumerate() {
                    let a = 2.0 * PI * j as f64 / k as f64;
                    s += *r * a.cos();
                    t += *r * a.sin();
                }
                (s, t)
            } else {
                let s = ring[k - 1] - ring[0];
                let t = match k {
                    2 => ring[0] + ring[1] - v.p * 2.0,
                    3 => ring[1] - v.p,
                    4 => -ring[0] + ring[1] * 2.0 + ring[2] * 2.0 - ring[3] - v.p * 2.0,
                    _ => {
                        let theta = PI / (k - 1) as f64;
                        let mut t = (ring[0] + ring[k - 1]) * theta.sin();
                        for (j, r) in ring.iter().enumerate().take(k - 1).skip(1) {
                            t += *r * ((2.0 * theta.cos() - 2.0) * (j as f64 * theta).sin());
                        }
                        -t
                    }
                };
                (s, t)
            };
            n.push(s.cross(t));
        }
        n
    }
}

/// A subdivided mesh: positions, vertex normals and triangles, in f64 as computed (tests
/// hold the limit points to closed forms at 1e-12). [`Subdivided::to_mesh`] gives the
/// [`TriangleMesh`] the rest of the code uses.
pub struct Subdivided {
    /// Limit positions.
    pub positions: Vec<DVec3>,
    /// Limit normals, unnormalized as pbrt-v3's (their lengths weight the interpolation).
    pub normals: Vec<DVec3>,
    /// Vertex indices of the refined mesh, three per triangle.
    pub triangles: Vec<[usize; 3]>,
}

impl Subdivided {
    /// The mesh rounded to f32 as the scene stores it.
    pub fn to_mesh(&self) -> Result<TriangleMesh> {
        if u32::try_from(self.positions.len()).is_err() {
            return Err(Error::msg("more than 2^32 vertices after subdivision"));
        }
        let normals = Some(&self.normals[..]);
        Ok(TriangleMesh::from_f64(
            &self.positions,
            normals,
            &self.triangles,
        ))
    }
}

/// Subdivides the control mesh `levels` times and pushes it to the limit surface.
pub fn subdivide(positions: &[DVec3], triangles: &[[usize; 3]], levels: u32) -> Result<Subdivided> {
    if let Some(bad) = triangles.iter().flatten().find(|&&i| i >= positions.len()) {
        return Err(Error::msg(format!(
            "vertex index {bad} out of range ({} vertices)",
            positions.len()
        )));
    }
    let mut mesh = Mesh::build(positions, triangles)?;
    for _ in 0..levels {
        mesh = mesh.refine();
    }
    mesh.push_to_limit();
    Ok(Subdivided {
        normals: mesh.limit_normals(),
        positions: mesh.verts.iter().map(|v| v.p).collect(),
        triangles: mesh.faces.iter().map(|f| f.v).collect(),
    })
}
