//! The world: primitives in a BVH, their materials and the lights. Built once per scene and
//! shared, read-only, by every render of it.

use crate::core::error::{Error, Result};
use crate::core::fingerprint::Fingerprint;
use crate::core::geometry::{Frame, Ray, RayDifferential, SurfacePoint};
pub use crate::scene::accel::Hit;
use crate::scene::accel::{Accel, AccelOptions};
use crate::scene::bsdf::Bsdf;
use crate::scene::light::Light;
use crate::scene::material::{Material, SurfaceMaterial};
pub use crate::scene::packet::LANES as PACKET_LANES;
use crate::scene::quadric::{Quadric, QuadricPoint};
use crate::scene::shape::{Geometry, Primitive, Sphere, Triangle, NO_ATTRS, NO_LIGHT};
use crate::scene::texture::{Footprint, TexRef, TexturePoint, Textures};
use glam::{Mat3, Mat4, Vec2, Vec3};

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
    /// The surface's material, textures unevaluated ([`World::bsdf`] evaluates them at the
    /// point): a reference keeps the hit small, as hits are copied per ray.
    pub surface: &'a SurfaceMaterial,
    /// The surface's (u, v) parameterization at the point, where its material is textured
    /// (what the textures read); zero otherwise, as nothing else reads it.
    pub uv: Vec2,
    /// What a texture lookup here filters over: set where the ray had differentials and a
    /// texture reads it ([`World::uses_footprints`]), zero otherwise.
    pub footprint: Footprint,
    /// The area light of the surface, if it emits.
    pub light: Option<&'a Light>,
    /// The primitive hit (its index in the BVH's order), for [`World::shading_frame`].
    pub prim: u32,
}

/// Everything a ray can meet.
pub struct World {
    accel: Accel,
    materials: Vec<SurfaceMaterial>,
    textures: Textures,
    lights: Vec<Light>,
    vertex_attrs: Vec<VertexAttrs>,
    sphere_frames: Vec<Mat3>,
    has_specular: bool,
    uses_footprints: bool,
    /// Some material has a bump map.
    has_bump: bool,
    /// Some material may be anisotropic.
    has_anisotropic: bool,
    /// Every light is distant (none is an area light, a point light or the environment).
    only_distant_lights: bool,
    /// Per material, whether it is plain ([`crate::scene::hit_lanes`]): untextured, one
    /// isotropic lobe set, no mix.
    plain: Vec<bool>,
}

/// The bits of vectors' components, for [`World::fingerprint`].
fn float_words<const N: usize>(
    vs: &[impl Into<[f32; N]> + Copy],
) -> impl Iterator<Item = u64> + '_ {
    vs.iter()
        .flat_map(|&v| v.into())
        .map(|x| u64::from(x.to_bits()))
}

/// Per-vertex shading data of one triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VertexAttrs {
    /// Vertex normals (world space, not normalized), or all zero for none.
    pub normals: [Vec3; 3],
    /// Vertex (u, v): the mesh's, or pbrt's (0,0), (1,0), (1,1).
    pub uvs: [Vec2; 3],
}

/// A mesh's optional per-vertex data, one entry per position.
#[derive(Clone, Copy, Debug, Default)]
pub struct VertexShading<'a> {
    /// Shading normals.
    pub normals: Option<&'a [Vec3]>,
    /// Texture coordinates.
    pub uvs: Option<&'a [Vec2]>,
}

/// pbrt-v3's (u, v) of a triangle's vertices when its mesh has none.
pub const DEFAULT_UVS: [Vec2; 3] = [Vec2::ZERO, Vec2::X, Vec2::ONE];

/// Collects primitives, materials and lights, then builds the [`World`].
#[derive(Default)]
pub struct WorldBuilder {
    prims: Vec<Primitive>,
    materials: Vec<SurfaceMaterial>,
    textures: Textures,
    lights: Vec<Light>,
    vertex_attrs: Vec<VertexAttrs>,
    sphere_frames: Vec<Mat3>,
}

impl WorldBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    /// The material at `index` (as [`WorldBuilder::add_material`] returned it).
    pub fn material(&self, index: u32) -> &SurfaceMaterial {
        &self.materials[index as usize]
    }

    /// Adds a material, returning its index.
    pub fn add_material(&mut self, m: impl Into<SurfaceMaterial>) -> u32 {
        self.materials.push(m.into());
        (self.materials.len() - 1) as u32
    }

    /// Sets the textures that materials' [`crate::scene::texture::TexRef`]s index.
    pub fn set_textures(&mut self, textures: Textures) {
        self.textures = textures;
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
                    geometry: geometry.clone(),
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
        shading: VertexShading,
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
        let VertexShading { normals, uvs } = shading;
        if normals.is_some_and(|n| n.len() != positions.len()) {
            return Err(Error::msg("normals and positions differ in count"));
        }
        if uvs.is_some_and(|n| n.len() != positions.len()) {
            return Err(Error::msg("uvs and positions differ in count"));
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
            let tri = Triangle::new([world_p[a], world_p[b], world_p[c]], NO_ATTRS);
            if tri.area() <= 0.0 || !tri.area().is_finite() {
                skipped += 1;
                continue;
            }
            let normals = match &world_n {
                Some(n) if [n[a], n[b], n[c]].iter().all(|v| *v != Vec3::ZERO) => {
                    Some([n[a], n[b], n[c]])
                }
                _ => None,
            };
            let uvs = uvs.map(|t| [t[a], t[b], t[c]]);
            let attrs = if normals.is_none() && uvs.is_none() {
                NO_ATTRS
            } else {
                self.vertex_attrs.push(VertexAttrs {
                    normals: normals.unwrap_or([Vec3::ZERO; 3]),
                    uvs: uvs.unwrap_or(DEFAULT_UVS),
                });
                (self.vertex_attrs.len() - 1) as u32
            };
            self.push(
                Geometry::Triangle(Triangle { attrs, ..tri }),
                material,
                emission,
            );
        }
        Ok(skipped)
    }

    /// Adds a sphere; `frame` turns world directions into the sphere's own (its (u, v) are
    /// pbrt's φ and θ about its own z axis).
    pub fn add_sphere(
        &mut self,
        center: Vec3,
        radius: f32,
        frame: Mat3,
        material: u32,
        emission: Option<Emission>,
    ) {
        self.sphere_frames.push(frame);
        let frame = (self.sphere_frames.len() - 1) as u32;
        self.push(
            Geometry::Sphere(Sphere {
                center,
                radius,
                frame,
            }),
            material,
            emission,
        );
    }

    /// Adds a quadric.
    pub fn add_quadric(&mut self, q: Quadric, material: u32, emission: Option<Emission>) {
        self.push(
            Geometry::Quadric(std::sync::Arc::new(q)),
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
        let has_specular = self.materials.iter().any(SurfaceMaterial::is_specular);
        // Bump maps step by the footprint's change of (u, v), as pbrt-v3's.
        let has_bump = self.materials.iter().any(|m| m.bump_map().is_some());
        let uses_footprints = self.textures.use_footprints() || has_bump;
        let has_anisotropic = self
            .materials
            .iter()
            .any(SurfaceMaterial::may_be_anisotropic);
        let plain = self.materials.iter().map(is_plain).collect();
        let only_distant_lights = (self.lights.iter()).all(|l| matches!(l, Light::Distant { .. }));
        World {
            plain,
            only_distant_lights,
            accel: Accel::build(self.prims, accel),
            materials: self.materials,
            textures: self.textures,
            lights: self.lights,
            vertex_attrs: self.vertex_attrs,
            sphere_frames: self.sphere_frames,
            has_specular,
            uses_footprints,
            has_bump,
            has_anisotropic,
        }
    }
}

/// Whether a material's BSDF at every point is its own constant material, one isotropic
/// lobe set: no texture, bump map or mix, not an uber, rough glass or translucent.
fn is_plain(m: &SurfaceMaterial) -> bool {
    let one = matches!(Bsdf::of(&m.base), Bsdf::One(_));
    !m.is_textured() && m.mix.is_none() && !m.may_be_anisotropic() && one
}

impl World {
    /// The accelerator.
    pub(crate) fn accel(&self) -> &Accel {
        &self.accel
    }

    /// Material `index`'s constant material, if it is plain ([`crate::scene::hit_lanes`]).
    pub(crate) fn plain_material(&self, index: usize) -> Option<&Material> {
        self.plain[index].then(|| &self.materials[index].base)
    }

    /// Whether every light is distant, found once when the world is built.
    pub fn only_distant_lights(&self) -> bool {
        self.only_distant_lights
    }

    /// All lights, area lights included.
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    /// Whether some texture filters over a lookup's footprint or a bump map steps by it, so
    /// that camera rays need their differentials (none is made otherwise: the work a scene
    /// without them skips).
    pub fn uses_footprints(&self) -> bool {
        self.uses_footprints
    }

    /// Whether some material has a specular (delta) lobe.
    pub fn has_specular(&self) -> bool {
        self.has_specular
    }

    /// Adds everything a ray can meet to `f`: primitives (in BVH order), materials, lights
    /// textures, and vertex normals and (u, v).
    pub fn fingerprint(&self, f: &mut Fingerprint) {
        // Triangles and vertex attributes by their bits: the bulk of a scene.
        for prim in self.accel.primitives() {
            match &prim.geometry {
                Geometry::Triangle(tri) => {
                    let ints = [tri.attrs, prim.material, prim.light];
                    f.words(float_words(&tri.p).chain(ints.map(u64::from)));
                }
                _ => {
                    f.debug(prim);
                }
            }
        }
        for a in &self.vertex_attrs {
            f.words(float_words(&a.normals).chain(float_words(&a.uvs)));
        }
        f.debug(&self.materials)
            .debug(&self.lights)
            .debug(&self.textures)
            .debug(&self.sphere_frames);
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
    pub fn escaped(&self, ray: &Ray) -> Vec3 {
        self.lights.iter().map(|l| l.le(ray.dir)).sum()
    }

    /// The nearest surface along `ray`.
    pub fn intersect(&self, ray: &Ray) -> Option<Intersection<'_>> {
        self.intersect_differential(ray, None)
    }

    /// The nearest surface along `ray`, with its footprint where `diff` is given and the
    /// world's textures read footprints.
    pub fn intersect_differential(
        &self,
        ray: &Ray,
        diff: Option<&RayDifferential>,
    ) -> Option<Intersection<'_>> {
        let hit = self.accel.intersect(ray)?;
        Some(self.intersection(ray, hit, diff))
    }

    /// How the shading normal at a hit changes across the film (pbrt-v3's ∂n/∂x and ∂n/∂y:
    /// the shading ∂n/∂u, ∂n/∂v times the footprint's changes of u and v), for the
    /// differentials of a specularly bounced ray; `ray` is the one that made the hit.
    pub fn normal_changes(&self, isect: &Intersection, ray: &Ray) -> [Vec3; 2] {
        let geometry = &self.accel.primitives()[isect.prim as usize].geometry;
        let (dpduv, quadric) = match geometry {
            Geometry::Triangle(tri) => (self.triangle_dpduv(tri), None),
            Geometry::Sphere(s) => {
                let frame = self.sphere_frames[s.frame as usize];
                (sphere_dpduv(s.radius, frame, isect.point.n), None)
            }
            Geometry::Quadric(q) => {
                let qp = q.surface_at(ray, true);
                (qp.dpduv, Some(qp))
            }
        };
        let g = self.shading_geometry(geometry, dpduv, isect.ns, quadric);
        let f = &isect.footprint;
        [
            g.dndu * f.duvdx.x + g.dndv * f.duvdx.y,
            g.dndu * f.duvdy.x + g.dndv * f.duvdy.y,
        ]
    }

    /// pbrt-v3's shading geometry of a hit on `geometry` with ∂p/∂u, ∂p/∂v `dpduv` and
    /// shading normal `ns`: a triangle's from its vertex normals, a sphere's ∂n = ∂p/r, a
    /// quadric's from its point `quadric` (made with its curvature).
    fn shading_geometry(
        &self,
        geometry: &Geometry,
        dpduv: [Vec3; 2],
        ns: Vec3,
        quadric: Option<QuadricPoint>,
    ) -> ShadingGeometry {
        let [dpdu, dpdv] = dpduv;
        match geometry {
            Geometry::Triangle(tri) => self.triangle_shading(tri, dpduv, ns),
            Geometry::Sphere(s) => {
                let r = s.radius;
                ShadingGeometry::new(dpdu, dpdv, ns, [dpdu / r, dpdv / r])
            }
            Geometry::Quadric(_) => {
                let q = quadric.expect("a quadric hit's point");
                ShadingGeometry::new(q.dpduv[0], q.dpduv[1], ns, q.dnduv)
            }
        }
    }

    /// The nearest surface along each ray (at most [`PACKET_LANES`]), traced together: the
    /// same as [`World::intersect`] on each, bit for bit; with the rays' differentials
    /// (`diffs[k]` for ray k, read only where textures use footprints; a ray without one
    /// has a zero footprint), the hits' footprints.
    pub fn intersect_packet<'a>(
        &'a self,
        rays: &[Ray],
        diffs: &[Option<RayDifferential>],
        out: &mut [Option<Intersection<'a>>],
    ) {
        let mut hits = [None; PACKET_LANES];
        self.trace_packet(rays, &mut hits[..rays.len()]);
        self.intersections(rays, diffs, &hits[..rays.len()], out);
    }

    /// The nearest primitive hit of each ray (at most [`PACKET_LANES`]), traced together:
    /// what [`World::intersections`] makes the surfaces of.
    pub fn trace_packet(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.accel.intersect_packet(rays, hits);
    }

    /// The surfaces of `rays`' primitive hits ([`World::trace_packet`]), with footprints
    /// as [`World::intersect_packet`] makes them.
    pub fn intersections<'a>(
        &'a self,
        rays: &[Ray],
        diffs: &[Option<RayDifferential>],
        hits: &[Option<Hit>],
        out: &mut [Option<Intersection<'a>>],
    ) {
        let lanes = out.iter_mut().zip(hits.iter().copied()).zip(rays);
        if !self.uses_footprints {
            for ((o, h), r) in lanes {
                *o = h.map(|h| self.intersection(r, h, None));
            }
            return;
        }
        for (k, ((o, h), r)) in lanes.enumerate() {
            let d = diffs.get(k).and_then(Option::as_ref);
            *o = h.map(|h| self.intersection(r, h, d));
        }
    }

    /// Whether each ray (at most [`PACKET_LANES`]) is blocked, traced together: the same as
    /// [`World::occluded`] on each.
    pub fn occluded_packet(&self, rays: &[Ray], out: &mut [bool]) {
        self.accel.occluded_packet(rays, out)
    }

    /// Which rays from lane k of `origins` along `dir` (unlimited), for the lanes set in
    /// `live`, are blocked (bit k): the same as [`World::occluded`] on each.
    pub fn occluded_lanes(&self, origins: &crate::core::lanes::V8, dir: Vec3, live: u8) -> u8 {
        self.accel.occluded_lanes(origins, dir, live)
    }

    fn intersection(
        &self,
        ray: &Ray,
        hit: Hit,
        diff: Option<&RayDifferential>,
    ) -> Intersection<'_> {
        let prim = &self.accel.primitives()[hit.prim as usize];
        let surface = &self.materials[prim.material as usize];
        let bump = surface.bump_map().filter(|_| self.has_bump);
        let mut quadric = None;
        let (point, ns) = match &prim.geometry {
            Geometry::Triangle(tri) => self.triangle_point(tri, hit.record.uv),
            Geometry::Sphere(s) => {
                let sp = s.surface_point(ray.at(hit.record.t));
                (sp, sp.n)
            }
            Geometry::Quadric(q) => {
                let qp = q.surface_at(ray, bump.is_some());
                quadric = Some(qp);
                (qp.point, qp.point.n)
            }
        };
        // (u, v) only where a texture reads them: an untextured hit skips their work.
        let uv = if !surface.is_textured() {
            Vec2::ZERO
        } else {
            match &prim.geometry {
                Geometry::Triangle(tri) => self.triangle_uv(tri, hit.record.uv),
                Geometry::Sphere(s) => sphere_uv(self.sphere_frames[s.frame as usize] * point.n),
                Geometry::Quadric(_) => quadric.expect("set above").uv,
            }
        };
        // ∂p/∂u and ∂p/∂v once, where a footprint or a bump map reads them.
        let diff = diff.filter(|_| self.uses_footprints);
        let dp = (diff.is_some() || bump.is_some()).then(|| match &prim.geometry {
            Geometry::Triangle(tri) => self.triangle_dpduv(tri),
            Geometry::Sphere(s) => {
                sphere_dpduv(s.radius, self.sphere_frames[s.frame as usize], point.n)
            }
            Geometry::Quadric(_) => quadric.expect("set above").dpduv,
        });
        let dpduv = || dp.expect("set where read");
        let footprint = match diff {
            None => Footprint::default(),
            Some(d) => footprint(&point, dpduv(), d),
        };
        // The bumped normal first, so that the hit is built in place.
        let ns = match bump {
            None => ns,
            Some(bump) => {
                let geometry = self.shading_geometry(&prim.geometry, dpduv(), ns, quadric);
                let at = TexturePoint {
                    p: point.p,
                    uv,
                    footprint,
                };
                self.bumped_normal(bump, &geometry, &at, point.n)
            }
        };
        Intersection {
            point,
            ns,
            t: hit.record.t,
            surface,
            uv,
            footprint,
            light: (prim.light != NO_LIGHT).then(|| &self.lights[prim.light as usize]),
            prim: hit.prim,
        }
    }

    /// A triangle's shading geometry (pbrt-v3's Triangle): with vertex normals, unit
    /// tangents around the interpolated normal and ∂n/∂u, ∂n/∂v from the normals' changes;
    /// without, the triangle's own ∂p/∂u, ∂p/∂v and a constant normal.
    fn triangle_shading(
        &self,
        tri: &Triangle,
        [dpdu, dpdv]: [Vec3; 2],
        ns: Vec3,
    ) -> ShadingGeometry {
        let attrs = (tri.attrs != NO_ATTRS).then(|| &self.vertex_attrs[tri.attrs as usize]);
        let Some(a) = attrs.filter(|a| a.normals[0] != Vec3::ZERO) else {
            return ShadingGeometry::new(dpdu, dpdv, ns, [Vec3::ZERO; 2]);
        };
        let ss = dpdu.normalize_or_zero();
        let ts = ss.cross(ns);
        let (ss, ts) = if ts.length_squared() > 0.0 {
            let ts = ts.normalize();
            (ts.cross(ns), ts)
        } else {
            coordinate_system(ns)
        };
        let (duv02, duv12) = (a.uvs[0] - a.uvs[2], a.uvs[1] - a.uvs[2]);
        let (dn1, dn2) = (a.normals[0] - a.normals[2], a.normals[1] - a.normals[2]);
        let det = duv02.x * duv12.y - duv02.y * duv12.x;
        let dndu_v = if det.abs() < 1e-8 {
            let dn = (a.normals[2] - a.normals[0]).cross(a.normals[1] - a.normals[0]);
            if dn.length_squared() == 0.0 {
                [Vec3::ZERO; 2]
            } else {
                let (u, v) = coordinate_system(dn);
                [u, v]
            }
        } else {
            let inv = 1.0 / det;
            [
                (duv12.y * dn1 - duv02.y * dn2) * inv,
                (-duv12.x * dn1 + duv02.x * dn2) * inv,
            ]
        };
        ShadingGeometry::new(ss, ts, ns, dndu_v)
    }

    /// pbrt-v3's Material::Bump: the displacement d read at the point and a step du (dv)
    /// along ∂p/∂u (∂p/∂v), the step half the footprint's change of u (v) or 0.0005 without
    /// one; the surface moved by d along the normal has tangents ∂p/∂u + (∂d/∂u)·n +
    /// d·∂n/∂u (and so for v), and its normal, on the side of the geometric normal `n`, is
    /// theirs.
    fn bumped_normal(&self, bump: TexRef, g: &ShadingGeometry, at: &TexturePoint, n: Vec3) -> Vec3 {
        let f = &at.footprint;
        let step = |a: f32, b: f32| match 0.5 * (a.abs() + b.abs()) {
            0.0 => 0.0005,
            d => d,
        };
        let (du, dv) = (step(f.duvdx.x, f.duvdy.x), step(f.duvdx.y, f.duvdy.y));
        let value = |p: Vec3, uv: Vec2| {
            let point = TexturePoint { p, uv, ..*at };
            self.textures.eval_float(bump, &point)
        };
        let (p, uv) = (at.p, at.uv);
        let d = value(p, uv);
        let d_u = value(p + du * g.dpdu, uv + Vec2::new(du, 0.0));
        let d_v = value(p + dv * g.dpdv, uv + Vec2::new(0.0, dv));
        let dpdu = g.dpdu + (d_u - d) / du * g.n + d * g.dndu;
        let dpdv = g.dpdv + (d_v - d) / dv * g.n + d * g.dndv;
        let bumped = dpdu.cross(dpdv).normalize_or_zero();
        match bumped {
            Vec3::ZERO => g.n,
            b if b.dot(n) < 0.0 => -b,
            b => b,
        }
    }

    /// A triangle's ∂p/∂u and ∂p/∂v from its vertices' (u, v) (pbrt-v3's Triangle: any
    /// frame around the normal where the (u, v) are degenerate).
    fn triangle_dpduv(&self, tri: &Triangle) -> [Vec3; 2] {
        let uv = if tri.attrs != NO_ATTRS {
            self.vertex_attrs[tri.attrs as usize].uvs
        } else {
            DEFAULT_UVS
        };
        let (duv02, duv12) = (uv[0] - uv[2], uv[1] - uv[2]);
        let (dp02, dp12) = (tri.p[0] - tri.p[2], tri.p[1] - tri.p[2]);
        let det = duv02.x * duv12.y - duv02.y * duv12.x;
        if det.abs() >= 1e-8 {
            let inv = 1.0 / det;
            let dpdu = (duv12.y * dp02 - duv02.y * dp12) * inv;
            let dpdv = (-duv12.x * dp02 + duv02.x * dp12) * inv;
            if dpdu.cross(dpdv).length_squared() != 0.0 {
                return [dpdu, dpdv];
            }
        }
        let (s, t) = coordinate_system(tri.normal());
        [s, t]
    }

    /// The frame the BSDF at a hit lives in: around the shading normal, and for an
    /// anisotropic BSDF with its first tangent along the surface's ∂p/∂u (pbrt-v3's BSDF
    /// frame; made perpendicular to the normal where a bump map tilted it).
    #[inline]
    pub fn shading_frame(&self, isect: &Intersection, bsdf: &Bsdf) -> Frame {
        if !self.has_anisotropic || !bsdf.is_anisotropic() {
            return Frame::from_normal(isect.ns);
        }
        self.tangent_frame(isect)
    }

    /// The frame around the shading normal with its first tangent along ∂p/∂u.
    fn tangent_frame(&self, isect: &Intersection) -> Frame {
        let ns = isect.ns;
        let prim = &self.accel.primitives()[isect.prim as usize];
        let dpdu = match &prim.geometry {
            Geometry::Triangle(tri) => self.triangle_dpduv(tri)[0],
            Geometry::Sphere(s) => {
                let frame = self.sphere_frames[s.frame as usize];
                sphere_dpduv(s.radius, frame, (isect.point.p - s.center) / s.radius)[0]
            }
            Geometry::Quadric(q) => q.dpdu_at(isect.point.p),
        };
        let t = ns.cross(dpdu).normalize_or_zero();
        if t == Vec3::ZERO {
            return Frame::from_normal(ns);
        }
        Frame {
            s: t.cross(ns),
            t,
            n: ns,
        }
    }

    /// The BSDF at a hit: its material with its textures evaluated at the point, or for a
    /// `mix` both halves so.
    #[inline]
    pub fn bsdf<'a>(&self, isect: &Intersection<'a>) -> Bsdf<'a> {
        let surface = isect.surface;
        if !surface.is_textured() && surface.mix.is_none() {
            return Bsdf::of(&surface.base);
        }
        let at = TexturePoint {
            p: isect.point.p,
            uv: isect.uv,
            footprint: isect.footprint,
        };
        self.bsdf_at(surface, &at)
    }

    /// The BSDF of `surface` evaluated at `at`, mixes within mixes included.
    fn bsdf_at(&self, surface: &SurfaceMaterial, at: &TexturePoint) -> Bsdf<'static> {
        match surface.mix.as_deref() {
            None => Bsdf::of_owned(surface.at(&self.textures, at)),
            Some(mix) => Bsdf::mix(
                &self.bsdf_at(&mix.first, at),
                &self.bsdf_at(&mix.second, at),
                self.textures.eval(mix.amount, at),
            ),
        }
    }

    /// The surface point and shading normal at barycentrics `b` (of p1 and p2).
    fn triangle_point(&self, tri: &Triangle, b: Vec2) -> (SurfacePoint, Vec3) {
        let (p, p_error) = tri.point_at(b);
        let mut n = tri.normal();
        let Some(normals) = self.vertex_normals(tri) else {
            return (SurfacePoint { p, p_error, n }, n);
        };
        let ns = barycentric(normals, b).normalize_or_zero();
        if ns == Vec3::ZERO {
            return (SurfacePoint { p, p_error, n }, n);
        }
        // pbrt: the geometric normal follows the shading normal's side.
        if n.dot(ns) < 0.0 {
            n = -n;
        }
        (SurfacePoint { p, p_error, n }, ns)
    }

    /// A triangle's vertex normals, where its mesh has them.
    #[inline]
    pub(crate) fn vertex_normals(&self, tri: &Triangle) -> Option<[Vec3; 3]> {
        (tri.attrs != NO_ATTRS)
            .then(|| self.vertex_attrs[tri.attrs as usize].normals)
            .filter(|n| n[0] != Vec3::ZERO)
    }

    /// The (u, v) at barycentrics `b`: the mesh's, or pbrt's defaults.
    fn triangle_uv(&self, tri: &Triangle, b: Vec2) -> Vec2 {
        let uvs = (tri.attrs != NO_ATTRS).then(|| self.vertex_attrs[tri.attrs as usize].uvs);
        barycentric(uvs.unwrap_or(DEFAULT_UVS).map(|t| t.extend(0.0)), b).truncate()
    }
}

/// What a bump map bends at a hit (pbrt-v3's shading dpdu, dpdv, n, dndu, dndv).
struct ShadingGeometry {
    dpdu: Vec3,
    dpdv: Vec3,
    n: Vec3,
    dndu: Vec3,
    dndv: Vec3,
}

impl ShadingGeometry {
    fn new(dpdu: Vec3, dpdv: Vec3, n: Vec3, [dndu, dndv]: [Vec3; 2]) -> Self {
        ShadingGeometry {
            dpdu,
            dpdv,
            n,
            dndu,
            dndv,
        }
    }
}

/// pbrt-v3's CoordinateSystem: two vectors perpendicular to `v` (and to each other), the
/// first of unit length, the second |v| long.
fn coordinate_system(v: Vec3) -> (Vec3, Vec3) {
    let a = if v.x.abs() > v.y.abs() {
        Vec3::new(-v.z, 0.0, v.x) / (v.x * v.x + v.z * v.z).sqrt()
    } else {
        Vec3::new(0.0, v.z, -v.y) / (v.y * v.y + v.z * v.z).sqrt()
    };
    (a, v.cross(a))
}

/// A whole sphere's ∂p/∂u and ∂p/∂v at unit normal `n` (pbrt-v3's Sphere with φ_max = 2π,
/// θ from π to 0); `frame` turns world directions into the sphere's own.
fn sphere_dpduv(radius: f32, frame: Mat3, n: Vec3) -> [Vec3; 2] {
    use std::f32::consts::{PI, TAU};
    let mut q = frame * n * radius;
    if q.x == 0.0 && q.y == 0.0 {
        q.x = 1e-5 * radius;
    }
    let zr = (q.x * q.x + q.y * q.y).sqrt();
    let (cos_phi, sin_phi) = (q.x / zr, q.y / zr);
    let sin_theta = (1.0 - (q.z / radius).clamp(-1.0, 1.0).powi(2)).sqrt();
    let dpdu = Vec3::new(-TAU * q.y, TAU * q.x, 0.0);
    let dpdv = -PI * Vec3::new(q.z * cos_phi, q.z * sin_phi, -radius * sin_theta);
    let to_world = frame.inverse();
    [to_world * dpdu, to_world * dpdv]
}

/// pbrt-v3's SurfaceInteraction::ComputeDifferentials: where the differential rays meet the
/// tangent plane at `point`, and the (u, v) changes that reach those points along
/// `dpduv` (least squares over the two axes the normal is least along).
fn footprint(point: &SurfacePoint, [dpdu, dpdv]: [Vec3; 2], d: &RayDifferential) -> Footprint {
    let (p, n) = (point.p, point.n);
    let plane = n.dot(p);
    let meet = |(o, dir): (Vec3, Vec3)| {
        let t = -(n.dot(o) - plane) / n.dot(dir);
        t.is_finite().then(|| o + t * dir)
    };
    let (Some(px), Some(py)) = (meet(d.rx), meet(d.ry)) else {
        return Footprint::default();
    };
    let (dpdx, dpdy) = (px - p, py - p);
    let a = n.abs();
    let dim = if a.x > a.y && a.x > a.z {
        [1, 2]
    } else if a.y > a.z {
        [0, 2]
    } else {
        [0, 1]
    };
    let m = [[dpdu[dim[0]], dpdv[dim[0]]], [dpdu[dim[1]], dpdv[dim[1]]]];
    let solve = |b: Vec3| solve_2x2(m, [b[dim[0]], b[dim[1]]]).unwrap_or(Vec2::ZERO);
    Footprint {
        dpdx,
        dpdy,
        duvdx: solve(dpdx),
        duvdy: solve(dpdy),
    }
}

/// pbrt-v3's SolveLinearSystem2x2: x with m·x = b, `None` where m is near singular or the
/// solution is not finite.
fn solve_2x2(m: [[f32; 2]; 2], b: [f32; 2]) -> Option<Vec2> {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if det.abs() < 1e-10 {
        return None;
    }
    let x = (m[1][1] * b[0] - m[0][1] * b[1]) / det;
    let y = (m[0][0] * b[1] - m[1][0] * b[0]) / det;
    (x.is_finite() && y.is_finite()).then_some(Vec2::new(x, y))
}

/// b0·a0 + b1·a1 + b2·a2 with b0 = 1 − b1 − b2, `b` = (b1, b2).
fn barycentric([a0, a1, a2]: [Vec3; 3], b: Vec2) -> Vec3 {
    a0 * (1.0 - b.x - b.y) + a1 * b.x + a2 * b.y
}

/// pbrt-v3's (u, v) of a whole sphere at unit direction `d` in its own frame: (φ/2π, 1 − θ/π).
fn sphere_uv(d: Vec3) -> Vec2 {
    let phi = crate::core::geometry::spherical_phi(d.y, d.x);
    let theta = d.z.clamp(-1.0, 1.0).acos();
    Vec2::new(
        phi / (2.0 * std::f32::consts::PI),
        1.0 - theta / std::f32::consts::PI,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::camera::{Camera, Pinhole};
    use crate::render::sampler::CameraSample;
    use crate::scene::material::Material;
    use crate::scene::texture::Texture;
    use glam::UVec2;

    /// A world of one 20 × 20 quad in the plane z = 0, its (u, v) running 0..1 across it,
    /// of `material` over `textures`.
    fn quad_world(textures: Vec<Texture>, material: SurfaceMaterial) -> World {
        let mut b = WorldBuilder::new();
        b.set_textures(Textures::new(textures));
        let m = b.add_material(material);
        let p =
            [[-10., -10.], [10., -10.], [10., 10.], [-10., 10.]].map(|[x, y]| Vec3::new(x, y, 0.0));
        let uv = [[0., 0.], [1., 0.], [1., 1.], [0., 1.]].map(Vec2::from);
        let shading = VertexShading {
            normals: None,
            uvs: Some(&uv),
        };
        let faces = [[0, 1, 2], [0, 2, 3]];
        b.add_mesh(&p, &faces, shading, Mat4::IDENTITY, m, None)
            .unwrap();
        b.build()
    }

    /// The quad under a texture that asks for footprints, and a camera `d` above it looking
    /// straight down.
    fn plane_below(d: f32) -> (World, Pinhole) {
        let fbm = Texture::Fbm {
            map: crate::scene::texture::mapping::Mapping3D {
                to_texture: Mat4::IDENTITY,
            },
            omega: 0.5,
            octaves: 4,
        };
        let world = quad_world(vec![fbm], Material::Matte { kd: Vec3::ONE }.into());
        let res = UVec2::new(100, 100);
        let cam = Pinhole::look_at(Vec3::new(0.0, 0.0, d), Vec3::ZERO, Vec3::Y, 90.0, res);
        (world, cam.unwrap())
    }

    #[test]
    fn a_bump_map_tilts_the_normal_by_its_slope() {
        // d = a·u on the quad, whose u runs 0..1 over 20 units of x: the surface rises a per
        // 20 along x, so its normal is (−a, 0, 20), normalized.
        let a = 2.0;
        let uv = crate::scene::texture::mapping::Mapping2D::Uv {
            scale: Vec2::ONE,
            delta: Vec2::ZERO,
        };
        let corners = [Vec3::ZERO, Vec3::ZERO, Vec3::splat(a), Vec3::splat(a)];
        let mut m = SurfaceMaterial::from(Material::Matte { kd: Vec3::ONE });
        m.bump = Some(TexRef::Texture(0));
        let world = quad_world(vec![Texture::Bilerp { map: uv, corners }], m);
        let hit = world
            .intersect(&Ray::new(Vec3::new(1.0, 2.0, 5.0), Vec3::NEG_Z))
            .unwrap();
        let expect = Vec3::new(-a, 0.0, 20.0).normalize();
        assert!((hit.ns - expect).length() < 1e-4, "{} vs {expect}", hit.ns);
        assert_eq!(hit.point.n, Vec3::Z);
    }

    #[test]
    fn a_footprint_on_a_plane_is_the_pixel_seen_at_its_distance() {
        let (world, cam) = plane_below(5.0);
        let sample = CameraSample::at(Vec2::new(50.5, 50.5));
        let ray = cam.generate_ray(&sample).unwrap();
        let diff = cam
            .ray_differential(&sample, &ray)
            .unwrap()
            .scaled(&ray, 0.5);
        let mut hits = [None];
        world.intersect_packet(&[ray], &[Some(diff)], &mut hits);
        let f = hits[0].unwrap().footprint;
        // A 90° view 5 above the plane spans 10 world units over 100 pixels: 0.1 per pixel,
        // 0.05 at half scale; u and v span 20 units, so they move 0.0025.
        assert!((f.dpdx.length() - 0.05).abs() < 1e-4, "{:?}", f);
        assert!((f.dpdy.length() - 0.05).abs() < 1e-4, "{:?}", f);
        assert!(f.dpdx.dot(f.dpdy).abs() < 1e-6);
        assert!((f.duvdx.length() - 0.0025).abs() < 1e-5, "{:?}", f);
        assert!((f.duvdy.length() - 0.0025).abs() < 1e-5, "{:?}", f);
        // Image right is +x here: u grows to the right.
        assert!(f.duvdx.x > 0.0 && f.duvdx.y.abs() < 1e-6);
        // Without differentials there is no footprint.
        world.intersect_packet(&[ray], &[None], &mut hits);
        assert_eq!(hits[0].unwrap().footprint, Footprint::default());
    }
}
