//! The world: primitives in a BVH, their materials and the lights. Built once per scene and
//! shared, read-only, by every render of it.

use crate::core::error::{Error, Result};
use crate::core::fingerprint::Fingerprint;
use crate::core::geometry::{Ray, SurfacePoint};
use crate::scene::accel::{Accel, AccelOptions, Hit};
use crate::scene::light::Light;
use crate::scene::material::Material;
pub use crate::scene::packet::LANES as PACKET_LANES;
use crate::scene::shape::{Geometry, Primitive, Sphere, Triangle, NO_LIGHT, NO_NORMALS};
use glam::{Mat3, Mat4, Vec3};

/// Emission of a diffuse area light attached to a shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emission {
    /// Emitted radiance.
    pub radiance: Vec3,
    /// Whether the back side emits too.
    pub two_sided: bool,
}

/// A surface hit, ready for shading.
#[derive(Clone, Copy, Debug)]
pub struct Intersection<'a> {
    /// The point, its error bound and the geometric normal (on the shading normal's side).
    pub point: SurfacePoint,
    /// Unit shading normal.
    pub ns: Vec3,
    /// Distance along the ray.
    pub t: f32,
    /// The surface's material.
    pub material: &'a Material,
    /// The area light of the surface, if it emits.
    pub light: Option<&'a Light>,
}

/// Everything a ray can meet.
pub struct World {
    accel: Accel,
    materials: Vec<Material>,
    lights: Vec<Light>,
    vertex_normals: Vec<[Vec3; 3]>,
    has_specular: bool,
}

/// Collects primitives, materials and lights, then builds the [`World`].
#[derive(Default)]
pub struct WorldBuilder {
    prims: Vec<Primitive>,
    materials: Vec<Material>,
    lights: Vec<Light>,
    vertex_normals: Vec<[Vec3; 3]>,
}

impl WorldBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a material, returning its index.
    pub fn add_material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        (self.materials.len() - 1) as u32
    }

    /// Adds a light that is not attached to a shape.
    pub fn add_light(&mut self, l: Light) {
        self.lights.push(l);
    }

    /// Number of primitives added so far.
    pub fn primitive_count(&self) -> usize {
        self.prims.len()
    }

    fn push(&mut self, geometry: Geometry, material: u32, emission: Option<Emission>) {
        let light = match emission {
            Some(e) => {
                self.lights.push(Light::Area {
                    geometry,
                    radiance: e.radiance,
                    two_sided: e.two_sided,
                });
                (self.lights.len() - 1) as u32
            }
            None => NO_LIGHT,
        };
        self.prims.push(Primitive {
            geometry,
            material,
            light,
        });
    }

    /// Adds a triangle mesh in object space under `transform`. Counter-clockwise faces are
    /// front faces; a mirroring transform keeps them so. Triangles of zero (or non-finite)
    /// area in world space are skipped; returns how many, for the caller to report.
    pub fn add_mesh(
        &mut self,
        positions: &[Vec3],
        indices: &[[u32; 3]],
        normals: Option<&[Vec3]>,
        transform: Mat4,
        material: u32,
        emission: Option<Emission>,
    ) -> Result<usize> {
        if let Some(bad) = indices
            .iter()
            .flatten()
            .find(|&&i| i as usize >= positions.len())
        {
            return Err(Error::msg(format!(
                "vertex index {bad} out of range ({} vertices)",
                positions.len()
            )));
        }
        if normals.is_some_and(|n| n.len() != positions.len()) {
            return Err(Error::msg("normals and positions differ in count"));
        }
        let world_p: Vec<Vec3> = positions
            .iter()
            .map(|&p| transform.transform_point3(p))
            .collect();
        // Not normalized, as pbrt-v3: only the normal interpolated across a triangle is, so a
        // vertex normal's length weights the interpolation.
        // A singular transform (a zero scale in a glTF node) has no normal transform: its
        // triangles keep their geometric normals.
        let normal_m = Mat3::from_mat4(transform).inverse().transpose();
        let world_n: Option<Vec<Vec3>> = normals
            .filter(|_| normal_m.is_finite())
            .map(|ns| ns.iter().map(|&n| normal_m * n).collect());
        let mirror = transform.determinant() < 0.0;
        let mut skipped = 0;
        for &[a, b, c] in indices {
            let [a, b, c] = if mirror { [a, c, b] } else { [a, b, c] };
            let (a, b, c) = (a as usize, b as usize, c as usize);
            let tri = Triangle::new([world_p[a], world_p[b], world_p[c]], NO_NORMALS);
            if tri.area() <= 0.0 || !tri.area().is_finite() {
                skipped += 1;
                continue;
            }
            let normals = match &world_n {
                Some(n) if [n[a], n[b], n[c]].iter().all(|v| *v != Vec3::ZERO) => {
                    self.vertex_normals.push([n[a], n[b], n[c]]);
                    (self.vertex_normals.len() - 1) as u32
                }
                _ => NO_NORMALS,
            };
            self.push(
                Geometry::Triangle(Triangle { normals, ..tri }),
                material,
                emission,
            );
        }
        Ok(skipped)
    }

    /// Adds a sphere.
    pub fn add_sphere(
        &mut self,
        center: Vec3,
        radius: f32,
        material: u32,
        emission: Option<Emission>,
    ) {
        self.push(
            Geometry::Sphere(Sphere { center, radius }),
            material,
            emission,
        );
    }

    /// Builds the BVH and freezes the world, with the accelerator's skip on.
    pub fn build(self) -> World {
        self.build_with(AccelOptions::default())
    }

    /// Builds the BVH with `accel`'s options and freezes the world.
    pub fn build_with(self, accel: AccelOptions) -> World {
        let has_specular = self.materials.iter().any(Material::is_specular);
        World {
            accel: Accel::build(self.prims, accel),
            materials: self.materials,
            lights: self.lights,
            vertex_normals: self.vertex_normals,
            has_specular,
        }
    }
}

impl World {
    /// All lights, area lights included.
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    /// Whether some material has a specular (delta) lobe.
    pub fn has_specular(&self) -> bool {
        self.has_specular
    }

    /// Adds everything a ray can meet to `f`: primitives (in BVH order), materials, lights
    /// and vertex normals.
    pub fn fingerprint(&self, f: &mut Fingerprint) {
        f.debug(&self.accel.primitives())
            .debug(&self.materials)
            .debug(&self.lights)
            .debug(&self.vertex_normals);
    }

    /// Number of primitives in the BVH.
    pub fn primitive_count(&self) -> usize {
        self.accel.primitives().len()
    }

    /// Whether anything blocks `ray` within (0, t_max).
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.accel.occluded(ray)
    }

    /// Radiance of every environment light along a ray that escaped.
    pub fn escaped(&self, _ray: &Ray) -> Vec3 {
        self.lights.iter().map(Light::le).sum()
    }

    /// The nearest surface along `ray`.
    pub fn intersect(&self, ray: &Ray) -> Option<Intersection<'_>> {
        let hit = self.accel.intersect(ray)?;
        Some(self.intersection(ray, hit))
    }

    /// The nearest surface along each ray (at most [`PACKET_LANES`]), traced together: the
    /// same as [`World::intersect`] on each, bit for bit.
    pub fn intersect_packet<'a>(&'a self, rays: &[Ray], out: &mut [Option<Intersection<'a>>]) {
        let mut hits = [None; PACKET_LANES];
        self.accel.intersect_packet(rays, &mut hits[..rays.len()]);
        for ((o, h), r) in out.iter_mut().zip(hits).zip(rays) {
            *o = h.map(|h| self.intersection(r, h));
        }
    }

    /// Whether each ray (at most [`PACKET_LANES`]) is blocked, traced together: the same as
    /// [`World::occluded`] on each.
    pub fn occluded_packet(&self, rays: &[Ray], out: &mut [bool]) {
        self.accel.occluded_packet(rays, out)
    }

    fn intersection(&self, ray: &Ray, hit: Hit) -> Intersection<'_> {
        let prim = &self.accel.primitives()[hit.prim as usize];
        let (point, ns) = match &prim.geometry {
            Geometry::Triangle(tri) => {
                let (p, p_error) = tri.point_at(hit.record.uv);
                let mut n = tri.normal();
                let ns = if tri.normals == NO_NORMALS {
                    n
                } else {
                    let [n0, n1, n2] = self.vertex_normals[tri.normals as usize];
                    let (u, v) = (hit.record.uv.x, hit.record.uv.y);
                    let ns = (n0 * (1.0 - u - v) + n1 * u + n2 * v).normalize_or_zero();
                    if ns == Vec3::ZERO {
                        n
                    } else {
                        // pbrt: the geometric normal follows the shading normal's side.
                        if n.dot(ns) < 0.0 {
                            n = -n;
                        }
                        ns
                    }
                };
                (SurfacePoint { p, p_error, n }, ns)
            }
            Geometry::Sphere(s) => {
                let sp = s.surface_point(ray.at(hit.record.t));
                (sp, sp.n)
            }
        };
        Intersection {
            point,
            ns,
            t: hit.record.t,
            material: &self.materials[prim.material as usize],
            light: (prim.light != NO_LIGHT).then(|| &self.lights[prim.light as usize]),
        }
    }
}
