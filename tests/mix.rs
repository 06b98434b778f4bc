//! The `mix` material in JSON scenes: what a hit's BSDF is, and the errors. Its agreement with
//! pbrt-v3's renders is in tests/pbrt.rs.

mod common;

use common::assert_scene_refused;
use glam::Vec3;
use parallax::core::geometry::Ray;
use parallax::scene::bsdf::{Bsdf, Mix};
use parallax::scene::material::Material;
use parallax::scene::{self, LoadOptions};

/// Writes `text` as s.json in `dir` and loads it.
fn load(dir: &std::path::Path, text: &str) -> scene::Scene {
    std::fs::write(dir.join("s.json"), text).unwrap();
    scene::load(&dir.join("s.json"), LoadOptions::default()).unwrap()
}

/// What the ray from (0, 0, 5) down −z meets: the scene's sphere.
fn centre_hit(s: &scene::Scene) -> parallax::scene::world::Intersection<'_> {
    (s.world
        .intersect(&Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z)))
    .expect("the sphere")
}

#[test]
fn a_mix_names_or_inlines_its_materials_and_weighs_the_first_by_amount() {
    let dir = tempfile::tempdir().unwrap();
    // The mix is listed before the material it names; its second half is inline.
    let text = r#"{"camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
      "materials": {
        "half": {"type": "mix", "materials": ["red", {"type": "mirror", "kr": 0.5}], "amount": [0.2, 0.4, 0.6]},
        "red": {"type": "matte", "kd": [0.9, 0.1, 0.1]}
      },
      "shapes": [{"type": "sphere", "material": "half"}]}"#;
    let s = load(dir.path(), text);
    let hit = centre_hit(&s);
    let amount = Vec3::new(0.2, 0.4, 0.6);
    let expected = Bsdf::Mix(Box::new(Mix {
        parts: vec![
            (
                Material::Matte {
                    kd: Vec3::new(0.9, 0.1, 0.1),
                },
                amount,
            ),
            (
                Material::Mirror {
                    kr: Vec3::splat(0.5),
                },
                Vec3::ONE - amount,
            ),
        ],
        eta: None,
    }));
    assert_eq!(s.world.bsdf(&hit), expected);
    // The mirror half makes the world specular: Whitted recurses into it.
    assert!(s.world.has_specular());
}

#[test]
fn bad_mixes_are_refused_naming_file_and_json_path() {
    let dir = tempfile::tempdir().unwrap();
    let head = r#""camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
      "shapes": [{"type": "sphere", "material": "m"}]"#;
    let cases = [
        (
            r#""materials": {"m": {"type": "mix", "materials": ["a"]}, "a": {"type": "matte"}}"#,
            "materials.m.materials: expected two materials (names or objects), found 1 entries",
        ),
        (
            r#""materials": {"m": {"type": "mix", "materials": ["a", "b"]}, "a": {"type": "matte"}}"#,
            "materials.m.materials[1]: no material named \"b\"",
        ),
        (
            r#""materials": {"m": {"type": "mix", "materials": ["n", "a"]}, "n": {"type": "mix", "materials": ["m", "a"]}, "a": {"type": "matte"}}"#,
            "materials.m: names the mix \"n\", which names it back",
        ),
        (
            r#""materials": {"m": {"type": "mix", "materials": ["n", "a"]}, "n": {"type": "mix", "materials": ["x", "a"]}, "a": {"type": "matte"}}"#,
            "materials.n.materials[0]: no material named \"x\"",
        ),
        (
            r#""materials": {"m": {"type": "mix", "materials": ["u", {"type": "mix", "materials": ["u", "a"]}]}, "u": {"type": "uber", "kr": 0.5, "kt": 0.5, "opacity": 0.5}, "a": {"type": "matte"}}"#,
            "materials.m.materials: this mix holds up to 11 materials or lobes",
        ),
        (
            r#""materials": {"m": {"type": "mix", "materials": ["a", 3]}, "a": {"type": "matte"}}"#,
            "materials.m.materials[1]: expected a material name or object, found a number",
        ),
        (
            r#""materials": {"m": {"type": "mix", "materials": ["a", "a"], "amont": 0.3}, "a": {"type": "matte"}}"#,
            "materials.m.amont: unknown key",
        ),
        (
            r#""materials": {"m": {"type": "mix"}}"#,
            "materials.m: a mix needs \"materials\": [first, second]",
        ),
    ];
    for (i, (body, expect)) in cases.iter().enumerate() {
        let text = format!("{{{head}, {body}}}");
        assert_scene_refused(dir.path(), &format!("bad{i}.json"), &text, expect);
    }
}

#[test]
fn a_pbrt_mix_of_an_unknown_material_is_refused_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let head =
        "Camera \"perspective\"\nWorldBegin\nMakeNamedMaterial \"a\" \"string type\" \"matte\"\n";
    let cases = [(
        "Material \"mix\" \"string namedmaterial1\" \"a\" \"string namedmaterial2\" \"b\"\n",
        "bad0.pbrt:4: Material \"mix\": namedmaterial2 \"b\": no such named material",
    )];
    for (i, (body, expect)) in cases.iter().enumerate() {
        let text = format!("{head}{body}Shape \"sphere\"\nWorldEnd\n");
        assert_scene_refused(dir.path(), &format!("bad{i}.pbrt"), &text, expect);
    }
}

/// A mix of mixes, named and inline: every lobe scaled by the product of its mixes' weights,
/// and the index of refraction the first's, as pbrt-v3's nested MixMaterial makes them.
#[test]
fn a_mix_of_mixes_scales_each_lobe_by_its_weights() {
    let dir = tempfile::tempdir().unwrap();
    let text = r#"{"camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
      "materials": {
        "outer": {"type": "mix", "materials": ["inner", {"type": "mix", "materials": ["red", "chrome"], "amount": 0.25}], "amount": 0.6},
        "inner": {"type": "mix", "materials": ["glass", "red"], "amount": 0.5},
        "red": {"type": "matte", "kd": [0.9, 0.1, 0.1]},
        "chrome": {"type": "mirror", "kr": 0.8},
        "glass": {"type": "glass", "eta": 1.4}
      },
      "shapes": [{"type": "sphere", "material": "outer"}]}"#;
    let s = load(dir.path(), text);
    let hit = centre_hit(&s);
    let red = Material::Matte {
        kd: Vec3::new(0.9, 0.1, 0.1),
    };
    let glass = Material::Glass {
        kr: Vec3::ONE,
        kt: Vec3::ONE,
        eta: 1.4,
    };
    let chrome = Material::Mirror {
        kr: Vec3::splat(0.8),
    };
    let Bsdf::Mix(mix) = s.world.bsdf(&hit) else {
        panic!("a mix")
    };
    let weights: Vec<(Material, f32)> = (mix.parts.iter()).map(|&(m, w)| (m, w.x)).collect();
    let want = [
        (glass, 0.6 * 0.5),
        (red, 0.6 * 0.5),
        (red, 0.4 * 0.25),
        (chrome, 0.4 * 0.75),
    ];
    assert_eq!(weights.len(), want.len());
    for ((m, w), (wm, ww)) in weights.iter().zip(want) {
        assert_eq!(*m, wm);
        assert!((w - ww).abs() < 1e-6, "{m:?}: {w} against {ww}");
    }
    assert_eq!(mix.eta, Some(1.4));
    assert!(s.world.has_specular());
}
