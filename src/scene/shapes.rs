//! The shape plugins of the scene format: each turns one `shapes[i]` object into primitives
//! in the [`WorldBuilder`]. The keys every shape shares (`transform`, `material`, `emission`)
//! are read before the look-up and arrive in the [`ShapeContext`].

use crate::core::error::{Error, Result};
use crate::core::mesh::TriangleMesh;
use crate::core::params::Params;
use crate::core::plugins::Registry;
use crate::import::gltf_loader;
use crate::scene::material::{Material, Slot, SurfaceMaterial};
use crate::scene::quadric::{Quadric, QuadricKind};
use crate::scene::texture::read::TextureReader;
use crate::scene::world::{Emission, VertexShading, WorldBuilder};
use glam::{DAffine3, Mat3, Mat4, Vec2, Vec3};
use std::path::Path;

/// What a shape constructor adds its primitives with.
pub struct ShapeContext<'a> {
    /// The folder relative file names resolve against (the scene file's).
    pub base: &'a Path,
    /// The shape's `transform`, object to world.
    pub transform: Mat4,
    /// The shape's `material`, if it names or holds one.
    pub material: Option<u32>,
    /// The shape's `emission`, which makes it an area light.
    pub emission: Option<Emission>,
    /// The scene's textures (a glTF file's base-colour textures join them).
    pub textures: &'a mut TextureReader,
    /// The world under construction.
    pub builder: &'a mut WorldBuilder,
    /// Warnings for the user (skipped triangles, unsupported file features).
    pub warnings: &'a mut Vec<String>,
}

impl ShapeContext<'_> {
    /// The shape's material, or pbrt's default (matte, Kd = 0.5) when it has none.
    pub fn material_or_default(&mut self) -> u32 {
        let builder = &mut self.builder;
        self.material.unwrap_or_else(|| {
            builder.add_material(Material::Matte {
                kd: Vec3::splat(0.5),
            })
        })
    }

    /// Adds `mesh` (its own transform after the shape's) with `material`; warns, naming the
    /// shape, about triangles of zero area after the transform.
    pub fn add_mesh(&mut self, p: &Params, mesh: &TriangleMesh, material: u32) -> Result<usize> {
        self.builder
            .add_mesh(
                &mesh.positions,
                &mesh.triangles,
                VertexShading {
                    normals: mesh.normals.as_deref(),
                    uvs: mesh.uvs.as_deref(),
                },
                self.transform * mesh.transform,
                material,
                self.emission,
            )
            .map_err(|e| Error::at(p.path(), e.message))
    }
}

/// A shape constructor: the shape's JSON object and what it adds to.
pub type ShapeConstructor = fn(&Params, &mut ShapeContext) -> Result<()>;

/// The shape types accepted in `shapes[i].type`.
pub const SHAPES: Registry<ShapeConstructor> = Registry {
    kind: "shape",
    entries: &[
        ("mesh", mesh),
        ("sphere", sphere),
        ("disk", disk),
        ("cylinder", cylinder),
        ("cone", cone),
        ("paraboloid", paraboloid),
        ("hyperboloid", hyperboloid),
        ("quad", quad),
        ("gltf", gltf),
    ],
    aliases: &[],
};

fn mesh(p: &Params, ctx: &mut ShapeContext) -> Result<()> {
    let mesh = inline_mesh(p)?;
    let material = ctx.material_or_default();
    let skipped = ctx.add_mesh(p, &mesh, material)?;
    warn_skipped(ctx.warnings, p, skipped, "");
    Ok(())
}

fn quad(p: &Params, ctx: &mut ShapeContext) -> Result<()> {
    let [w, h] = p.size("size", Some([1.0, 1.0]))?;
    let (x, y) = (0.5 * w, 0.5 * h);
    let mesh = TriangleMesh {
        positions: vec![
            Vec3::new(-x, -y, 0.0),
            Vec3::new(x, -y, 0.0),
            Vec3::new(x, y, 0.0),
            Vec3::new(-x, y, 0.0),
        ],
        normals: None,
        // (u, v) across the whole quad, (0, 0) at its lower left corner.
        uvs: Some(vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        transform: Mat4::IDENTITY,
        base_color: Vec3::ONE,
        base_color_texture: None,
    };
    let material = ctx.material_or_default();
    let skipped = ctx.add_mesh(p, &mesh, material)?;
    warn_skipped(ctx.warnings, p, skipped, "");
    Ok(())
}

fn sphere(p: &Params, ctx: &mut ShapeContext) -> Result<()> {
    let radius = p.positive_f32("radius", 1.0)?;
    let center = p.vec3("center", Vec3::ZERO)?;
    let (z_min, z_max) = (p.f32("zmin", -radius)?, p.f32("zmax", radius)?);
    let phi_max = p.f32("phimax", 360.0)?;
    if z_min > -radius || z_max < radius || phi_max < 360.0 {
        // A partial sphere: pbrt's quadric, about `center`.
        let (r, z0, z1) = (
            radius as f64,
            z_min.min(z_max) as f64,
            z_min.max(z_max) as f64,
        );
        let kind = QuadricKind::Sphere {
            radius: r,
            z_min: z0.clamp(-r, r),
            z_max: z1.clamp(-r, r),
        };
        let at = Mat4::from_translation(center);
        return add_quadric(p, ctx, kind, phi_max, at);
    }
    let (center, radius, frame) = similarity(ctx.transform, center, radius).ok_or_else(|| {
        p.error(
            "transform",
            "a sphere's transform must not shear or scale unevenly",
        )
    })?;
    let material = ctx.material_or_default();
    ctx.builder
        .add_sphere(center, radius, frame, material, ctx.emission);
    Ok(())
}

fn disk(p: &Params, ctx: &mut ShapeContext) -> Result<()> {
    let radius = p.positive_f32("radius", 1.0)? as f64;
    let inner_radius = p.f32("innerradius", 0.0)? as f64;
    if !(0.0..radius).contains(&inner_radius) {
        return Err(p.error(
            "innerradius",
            format!("must be in [0, radius), found {inner_radius}"),
        ));
    }
    let kind = QuadricKind::Disk {
        height: p.f32("height", 0.0)? as f64,
        radius,
        inner_radius,
    };
    add_quadric(p, ctx, kind, p.f32("phimax", 360.0)?, Mat4::IDENTITY)
}

/// `zmin` and `zmax` with their defaults, which must differ (pbrt takes them in either order).
fn z_range(p: &Params, default: (f32, f32)) -> Result<(f64, f64)> {
    let (a, b) = (
        p.f32("zmin", default.0)? as f64,
        p.f32("zmax", default.1)? as f64,
    );
    if a == b {
        return Err(p.error("zmax", format!("must differ from zmin, both are {a}")));
    }
    Ok((a.min(b), a.max(b)))
}

fn cylinder(p: &Params, ctx: &mut ShapeContext) -> Result<()> {
    let radius = p.positive_f32("radius", 1.0)? as f64;
    let (z_min, z_max) = z_range(p, (-1.0, 1.0))?;
    let kind = QuadricKind::Cylinder {
        radius,
        z_min,
        z_max,
    };
    add_quadric(p, ctx, kind, p.f32("phimax", 360.0)?, Mat4::IDENTITY)
}

fn cone(p: &Params, ctx: &mut ShapeContext) -> Result<()> {
    let kind = QuadricKind::Cone {
        height: p.positive_f32("height", 1.0)? as f64,
        radius: p.positive_f32("radius", 1.0)? as f64,
    };
    add_quadric(p, ctx, kind, p.f32("phimax", 360.0)?, Mat4::IDENTITY)
}

fn paraboloid(p: &Params, ctx: &mut ShapeContext) -> Result<()> {
    let radius = p.positive_f32("radius", 1.0)? as f64;
    let (z_min, z_max) = z_range(p, (0.0, 1.0))?;
    if z_min < 0.0 {
        return Err(p.error(
            "zmin",
            format!("must be >= 0 (the paraboloid is z >= 0), found {z_min}"),
        ));
    }
    let kind = QuadricKind::Paraboloid {
        radius,
        z_min,
        z_max,
    };
    add_quadric(p, ctx, kind, p.f32("phimax", 360.0)?, Mat4::IDENTITY)
}

fn hyperboloid(p: &Params, ctx: &mut ShapeContext) -> Result<()> {
    let p1 = p.vec3("p1", Vec3::ZERO)?.as_dvec3();
    let p2 = p.vec3("p2", Vec3::ONE)?.as_dvec3();
    let kind = Quadric::hyperboloid(p1, p2).ok_or_else(|| {
        p.error(
            "p2",
            "p1 and p2 must not lie on the z axis or both at z = 0",
        )
    })?;
    add_quadric(p, ctx, kind, p.f32("phimax", 360.0)?, Mat4::IDENTITY)
}

/// Adds a quadric under the shape's transform (after `local`), swept to `phi_max` degrees.
/// As an area light it must be one pbrt-v3 samples exactly, under a similarity transform.
fn add_quadric(
    p: &Params,
    ctx: &mut ShapeContext,
    kind: QuadricKind,
    phi_max: f32,
    local: Mat4,
) -> Result<()> {
    if !(phi_max > 0.0 && phi_max <= 360.0) {
        return Err(p.error(
            "phimax",
            format!("must be in (0, 360] degrees, found {phi_max}"),
        ));
    }
    let m = (ctx.transform * local).as_dmat4();
    let to_world = DAffine3::from_mat4(m);
    let det = to_world.matrix3.determinant();
    if det == 0.0 || !det.is_finite() || !m.is_finite() {
        return Err(p.error("transform", "must be invertible"));
    }
    let q = Quadric::new(kind, phi_max as f64, to_world);
    if ctx.emission.is_some() {
        if q.sample_area(Vec2::splat(0.5)).is_none() {
            return Err(p.error(
                "emission",
                "only whole spheres and disks and cylinders can be area lights (pbrt-v3 samples no other quadric exactly)",
            ));
        }
        if !q.is_similarity() {
            return Err(p.error(
                "transform",
                "an emitting quadric's transform must not shear or scale unevenly",
            ));
        }
    }
    let material = ctx.material_or_default();
    ctx.builder.add_quadric(q, material, ctx.emission);
    Ok(())
}

fn gltf(p: &Params, ctx: &mut ShapeContext) -> Result<()> {
    let file = p.req_string("file")?;
    let path = ctx.base.join(file);
    let meshes = gltf_loader::load(&path).map_err(|e| {
        let msg = match &e.file {
            Some(f) if e.path.is_none() => format!("{}: {}", f.display(), e.message),
            _ => e.to_string(),
        };
        p.error("file", msg)
    })?;
    let shown = path.display();
    let file_warnings = meshes.warnings.iter().map(|w| format!("{shown}: {w}"));
    ctx.warnings.extend(file_warnings);
    let mut skipped_total = 0;
    for prim in &meshes.primitives {
        // A glTF primitive without a scene material keeps its own base colour (and texture).
        let material = match ctx.material {
            Some(m) => m,
            None => {
                let kd = match &prim.base_color_texture {
                    Some(img) => ctx.textures.base_color(prim.base_color, img.clone()),
                    None => crate::scene::texture::TexRef::Value(prim.base_color),
                };
                let mut m = SurfaceMaterial::from(Material::Matte {
                    kd: prim.base_color,
                });
                if kd != crate::scene::texture::TexRef::Value(prim.base_color) {
                    m.textures.push((Slot::Kd, kd));
                }
                ctx.builder.add_material(m)
            }
        };
        skipped_total += ctx
            .add_mesh(p, prim, material)
            .map_err(|e| p.error("file", format!("{shown}: {}", e.message)))?;
    }
    warn_skipped(ctx.warnings, p, skipped_total, &format!(" ({shown})"));
    Ok(())
}

/// Warns, naming the shape, when `n` of its triangles were skipped (zero area in world space,
/// as under a glTF node's zero scale); `what` says which part of the shape.
fn warn_skipped(warnings: &mut Vec<String>, p: &Params, n: usize, what: &str) {
    if n > 0 {
        warnings.push(format!(
            "{}{what}: {n} triangle(s) of zero area after the transform skipped",
            p.path()
        ));
    }
}

/// Centre, radius and frame (world to the sphere's own axes) of a sphere under `m`, if `m`
/// maps spheres to spheres.
fn similarity(m: Mat4, center: Vec3, radius: f32) -> Option<(Vec3, f32, Mat3)> {
    let l = glam::Mat3::from_mat4(m);
    let s = [l.x_axis.length(), l.y_axis.length(), l.z_axis.length()];
    let ortho =
        l.x_axis.dot(l.y_axis).abs() + l.y_axis.dot(l.z_axis).abs() + l.x_axis.dot(l.z_axis).abs();
    let uniform = (s[0] - s[1]).abs().max((s[1] - s[2]).abs()) <= 1e-5 * s[0];
    let frame = (l * (1.0 / s[0])).inverse();
    (uniform && ortho <= 1e-5 * s[0] * s[0] && frame.is_finite())
        .then(|| (m.transform_point3(center), radius * s[0], frame))
}

/// The `positions`, `normals` and `indices` of an inline mesh.
fn inline_mesh(p: &Params) -> Result<TriangleMesh> {
    let flat = p
        .opt_numbers("positions")?
        .ok_or_else(|| Error::at(p.path(), "missing key \"positions\""))?;
    if flat.len() % 3 != 0 || flat.is_empty() {
        return Err(p.error("positions", "expected x, y, z triples"));
    }
    let positions: Vec<Vec3> = flat.chunks_exact(3).map(Vec3::from_slice).collect();
    let normals = match p.opt_numbers("normals")? {
        Some(n) if n.len() != flat.len() => {
            return Err(p.error("normals", "must have as many entries as positions"))
        }
        Some(n) => Some(n.chunks_exact(3).map(Vec3::from_slice).collect()),
        None => None,
    };
    let uvs = match p.opt_numbers("uvs")? {
        Some(t) if t.len() != flat.len() / 3 * 2 => {
            return Err(p.error("uvs", "must have two entries (u, v) per position"))
        }
        Some(t) => Some(t.chunks_exact(2).map(Vec2::from_slice).collect()),
        None => None,
    };
    let idx = match p.get("indices") {
        None => (0..positions.len() as u32).collect::<Vec<_>>(),
        Some(v) => v
            .as_array()
            .and_then(|a| {
                a.iter()
                    .map(|x| x.as_u64().and_then(|x| u32::try_from(x).ok()))
                    .collect()
            })
            .ok_or_else(|| p.error("indices", "expected an array of non-negative integers"))?,
    };
    if idx.len() % 3 != 0 {
        return Err(p.error("indices", "expected a multiple of 3 indices"));
    }
    Ok(TriangleMesh {
        positions,
        normals,
        uvs,
        triangles: idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        transform: Mat4::IDENTITY,
        base_color: Vec3::ONE,
        base_color_texture: None,
    })
}
