//! Textures: agreement with pbrt-v3's own render of a scene that uses every texture parallax
//! reads, glTF base-colour textures, and the scene format's texture references and errors.

mod common;

use common::{agreement_with_pbrt_v3, assert_scene_refused};
use glam::{Vec2, Vec3};
use parallax::core::geometry::Ray;
use parallax::scene::{self, LoadOptions};
use std::path::Path;

/// tests/data/pbrt-textures/scene.pbrt against pbrt-v3's render of it (pbrt-v3.exr, made by
/// upstream pbrt-v3 13d871f; the command is in the scene file). Same sampler and spp, so the
/// two share their sample positions; the 16-spp renders differ from a converged one by about
/// 30% RMSE (the environment light's one sample per hit), from each other by 0.9% (2.6%
/// with every lookup a point sample: the checkerboards', images' and noise's footprints
/// count).
#[test]
fn every_texture_matches_pbrt_v3s_render() {
    let a = agreement_with_pbrt_v3("pbrt-textures");
    // Measured: means within 0.008%, blocks within 0.04%, relative RMSE 0.0090.
    a.check(0.005, 0.005, 0.015);
}

/// tests/data/pbrt-imagemaps: images whose sides are not powers of two, read through EWA
/// (a floor to the horizon), trilinear, clamped and anisotropy-limited lookups at 4 spp,
/// against pbrt-v3's render. Read bilinearly from the unresampled image, the same render is
/// 0.18 RMSE from pbrt-v3's.
#[test]
fn mip_mapped_image_lookups_match_pbrt_v3s_render() {
    let a = agreement_with_pbrt_v3("pbrt-imagemaps");
    // Measured: means within 0.02%, blocks within 0.05%, relative RMSE 0.0118.
    a.check(0.002, 0.003, 0.025);
}

/// tests/data/pbrt-footprints: a checkerboard floor receding to the horizon and noise at 4
/// spp, where pbrt-v3 filters each lookup over the camera ray's footprint (its ray
/// differentials). Point-sampled, the same render is 0.22 RMSE from pbrt-v3's.
#[test]
fn footprint_filtered_textures_match_pbrt_v3s_render() {
    let a = agreement_with_pbrt_v3("pbrt-footprints");
    // Measured: means within 0.012%, blocks within 0.09%, relative RMSE 0.0073.
    a.check(0.002, 0.003, 0.02);
}

/// tests/data/pbrt-specular-footprints: a fine checkerboard floor and an image-mapped wall
/// seen in mirrors (a sphere, a cylinder, a mesh with vertex normals) and through a glass
/// sphere at 4 spp. pbrt-v3's Whitted carries the ray differentials through each specular
/// bounce (SpecularReflect / SpecularTransmit); without them, the same render is 0.12 RMSE
/// from pbrt-v3's, its blocks up to 1.1% off.
#[test]
fn textures_seen_in_mirrors_and_through_glass_match_pbrt_v3s_render() {
    let a = agreement_with_pbrt_v3("pbrt-specular-footprints");
    // Measured: means within 0.023%, blocks within 0.15%, relative RMSE 0.0196.
    a.check(0.002, 0.005, 0.04);
}

/// tests/data/pbrt-bump: bump maps (noise, a closed-form checkerboard) on a floor, a mesh
/// with vertex normals, a sphere and a cylinder at 4 spp, against pbrt-v3's render. One of
/// the noise textures is defined under a `Scale`, which pbrt-v3 applies to 3D textures as
/// world-to-texture without inverting it. Without the bump maps the render is 0.22 RMSE from
/// pbrt-v3's.
#[test]
fn bump_maps_match_pbrt_v3s_render() {
    let a = agreement_with_pbrt_v3("pbrt-bump");
    // Measured: means within 0.001%, blocks within 0.03%, relative RMSE 0.0050.
    a.check(0.002, 0.003, 0.012);
}

/// A quad with vertex UVs, made as a .gltf beside a .bin and a 2×2 PNG.
fn write_textured_gltf(dir: &Path, with_texture: bool) {
    // Positions (−1,−1,0) (1,−1,0) (1,1,0) (−1,1,0); glTF UVs with v down the image.
    let pos: [f32; 12] = [-1., -1., 0., 1., -1., 0., 1., 1., 0., -1., 1., 0.];
    let uv: [f32; 8] = [0., 1., 1., 1., 1., 0., 0., 0.];
    let idx: [u16; 6] = [0, 1, 2, 0, 2, 3];
    let mut bin = Vec::new();
    bin.extend(pos.iter().flat_map(|x| x.to_le_bytes()));
    bin.extend(uv.iter().flat_map(|x| x.to_le_bytes()));
    bin.extend(idx.iter().flat_map(|x| x.to_le_bytes()));
    std::fs::write(dir.join("quad.bin"), &bin).unwrap();
    // Top row: red, green; bottom row: blue, 128 grey.
    let px = [255u8, 0, 0, 0, 255, 0, 0, 0, 255, 128, 128, 128];
    image::save_buffer(dir.join("tex.png"), &px, 2, 2, image::ColorType::Rgb8).unwrap();
    let texture = if with_texture {
        r#", "baseColorTexture": {"index": 0}"#
    } else {
        ""
    };
    let gltf = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
  "nodes": [{{"mesh": 0}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "indices": 2, "material": 0}}]}}],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [1, 0.5, 1, 1]{texture}}}}}],
  "textures": [{{"source": 0}}], "images": [{{"uri": "tex.png"}}],
  "buffers": [{{"uri": "quad.bin", "byteLength": {}}}],
  "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
                  {{"buffer": 0, "byteOffset": 48, "byteLength": 32}},
                  {{"buffer": 0, "byteOffset": 80, "byteLength": 12}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0], "max": [1, 1, 0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"}},
    {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}]}}"#,
        bin.len()
    );
    std::fs::write(dir.join("quad.gltf"), gltf).unwrap();
    let scene = r#"{"camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
      "shapes": [{"type": "gltf", "file": "quad.gltf"}]}"#;
    std::fs::write(dir.join("scene.json"), scene).unwrap();
}

/// The diffuse reflectance a ray from +z meets at (x, y) on the quad.
fn kd_at(world: &parallax::scene::world::World, x: f32, y: f32) -> Vec3 {
    let hit = world
        .intersect(&Ray::new(Vec3::new(x, y, 5.0), -Vec3::Z))
        .expect("the quad");
    let parts: Vec<_> = world.bsdf(&hit).parts().collect();
    match parts[..] {
        [(parallax::scene::material::Material::Matte { kd }, scale)] if scale == Vec3::ONE => kd,
        _ => panic!("{parts:?}"),
    }
}

#[test]
fn a_gltf_base_colour_texture_is_read_at_its_uvs_times_its_factor() {
    let dir = tempfile::tempdir().unwrap();
    write_textured_gltf(dir.path(), true);
    let scene = scene::load(&dir.path().join("scene.json"), LoadOptions::default()).unwrap();
    let decode = |c: f32| parallax::scene::texture::image::srgb_to_linear(c);
    let factor = Vec3::new(1.0, 0.5, 1.0);
    // Texel centres: the image's top row is v = 0, at the quad's top (y > 0).
    let cases = [
        (Vec2::new(-0.5, 0.5), Vec3::X),
        (Vec2::new(0.5, 0.5), Vec3::Y),
        (Vec2::new(-0.5, -0.5), Vec3::Z),
        (Vec2::new(0.5, -0.5), Vec3::splat(decode(128.0 / 255.0))),
    ];
    for (at, texel) in cases {
        let kd = kd_at(&scene.world, at.x, at.y);
        assert!((kd - texel * factor).length() < 1e-5, "{at}: {kd}");
    }
    // Halfway between the two top texels: their mean.
    let kd = kd_at(&scene.world, 0.0, 0.5);
    assert!(
        (kd - (Vec3::X + Vec3::Y) * 0.5 * factor).length() < 1e-5,
        "{kd}"
    );
    // Without the texture, the factor alone, everywhere.
    write_textured_gltf(dir.path(), false);
    let scene = scene::load(&dir.path().join("scene.json"), LoadOptions::default()).unwrap();
    assert_eq!(kd_at(&scene.world, -0.5, 0.5), factor);
}

#[test]
fn named_and_inline_textures_drive_material_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let scene = r#"{"camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
      "textures": {
        "half": {"type": "scale", "tex1": {"texture": "checks"}, "tex2": 0.5},
        "checks": {"type": "checkerboard", "uscale": 2, "vscale": 2, "tex1": [1, 0, 0], "tex2": [0, 0, 1]}
      },
      "materials": {"m": {"type": "matte", "kd": {"texture": "half"}}},
      "shapes": [
        {"type": "mesh", "positions": [-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0],
         "uvs": [0, 0, 1, 0, 1, 1, 0, 1], "indices": [0, 1, 2, 0, 2, 3], "material": "m"},
        {"type": "mesh", "positions": [-1, -1, -1, 1, -1, -1, 1, 1, -1],
         "material": {"type": "matte", "kd": {"type": "constant", "value": 0.25}}}
      ]}"#;
    std::fs::write(dir.path().join("s.json"), scene).unwrap();
    let s = scene::load(&dir.path().join("s.json"), LoadOptions::default()).unwrap();
    assert_eq!(kd_at(&s.world, -0.5, -0.5), Vec3::new(0.5, 0.0, 0.0));
    assert_eq!(kd_at(&s.world, 0.5, -0.5), Vec3::new(0.0, 0.0, 0.5));
    assert_eq!(kd_at(&s.world, 0.5, 0.5), Vec3::new(0.5, 0.0, 0.0));
}

#[test]
fn bad_textures_are_refused_naming_file_and_json_path() {
    let dir = tempfile::tempdir().unwrap();
    let head = r#""camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
      "shapes": [{"type": "sphere", "material": "m"}]"#;
    let cases = [
        (
            r#""materials": {"m": {"type": "matte", "kd": {"texture": "wood"}}}"#,
            "materials.m.kd.texture: no texture named \"wood\"; defined: none",
        ),
        (
            r#""textures": {"a": {"type": "scale", "tex1": {"texture": "b"}}, "b": {"type": "mix", "amount": {"texture": "a"}}},
               "materials": {"m": {"type": "matte"}}"#,
            "refers back to itself",
        ),
        (
            r#""materials": {"m": {"type": "matte", "kd": {"type": "imagemap", "filename": "none.png"}}}"#,
            "materials.m.kd.filename: ",
        ),
        (
            r#""materials": {"m": {"type": "matte", "kd": {"type": "checkerboard", "mapping": "cubic"}}}"#,
            "materials.m.kd.mapping: unknown mapping \"cubic\"",
        ),
        (
            r#""materials": {"m": {"type": "matte", "kd": {"type": "wood"}}}"#,
            "materials.m.kd.type: unknown texture \"wood\"",
        ),
        (
            r#""materials": {"m": {"type": "matte", "kd": {"type": "constant", "valu": 1}}}"#,
            "materials.m.kd.valu: unknown key",
        ),
        (
            r#""materials": {"m": {"type": "matte", "bump": "deep"}}"#,
            "materials.m.bump",
        ),
        (
            r#""materials": {"m": {"type": "mix", "materials": [{"type": "matte"}, {"type": "mirror"}], "bump": 0.1}}"#,
            "materials.m.bump: unknown key",
        ),
    ];
    for (i, (body, expect)) in cases.iter().enumerate() {
        let text = format!("{{{head}, {body}}}");
        assert_scene_refused(dir.path(), &format!("bad{i}.json"), &text, expect);
    }
}
