//! The pbrt-v3 reader: transform semantics, parameters, errors, and `render x.pbrt` against
//! `render` of its imported JSON.

mod common;
use common::{parallax, refused};
use glam::{DMat4, DVec3};
use serde_json::Value;
use std::path::Path;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const HEAD: &str = "LookAt 0 0 10  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" 40\nFilm \"image\" \"integer xresolution\" 32 \"integer yresolution\" 24\nWorldBegin\n";

fn shape_matrix(v: &Value, k: usize) -> DMat4 {
    let m: Vec<f64> = v["shapes"][k]["transform"][0]["matrix"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    DMat4::from_cols_array(&m.try_into().unwrap()).transpose()
}

#[test]
fn transforms_compose_post_multiplied_and_attributes_restore() {
    let dir = tempfile::tempdir().unwrap();
    let tri =
        "Shape \"trianglemesh\" \"point P\" [1 0 0  0 1 0  0 0 1] \"integer indices\" [0 1 2]\n";
    let text = format!(
        "{HEAD}AttributeBegin\nTranslate 1 0 0\nRotate 90 0 0 1\nScale 2 2 2\n{tri}AttributeEnd\n\
         {tri}TransformBegin\nScale 3 3 3\nTransformEnd\n{tri}WorldEnd\n"
    );
    let (v, warnings) =
        parallax::import::pbrt::to_json(&write(dir.path(), "t.pbrt", &text)).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    // Translate · Rotate · Scale applied to (1, 0, 0): scale (2,0,0), rotate (0,2,0), translate (1,2,0).
    let p = shape_matrix(&v, 0).transform_point3(DVec3::X);
    assert!((p - DVec3::new(1.0, 2.0, 0.0)).length() < 1e-12, "{p}");
    // After AttributeEnd and TransformEnd the transform is the identity again.
    assert_eq!(shape_matrix(&v, 1), DMat4::IDENTITY);
    assert_eq!(shape_matrix(&v, 2), DMat4::IDENTITY);
}

#[test]
fn parameters_materials_lights_and_camera() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{HEAD}LightSource \"point\" \"point from\" [1 2 3] \"color I\" [4 5 6] \"rgb scale\" [2 2 2]\n\
         LightSource \"distant\" \"point from\" [0 0 1] \"point to\" [0 0 0] \"rgb L\" [3 3 3] \"float scale\" 5\n\
         AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 2 3] \"bool twosided\" \"true\"\n\
         Material \"plastic\" \"rgb Kd\" [.1 .2 .3] \"float roughness\" .25 \"bool remaproughness\" \"false\"\n\
         Shape \"sphere\" \"float radius\" 2\nAttributeEnd\nShape \"sphere\"\nWorldEnd\n"
    );
    let (v, warnings) =
        parallax::import::pbrt::to_json(&write(dir.path(), "p.pbrt", &text)).unwrap();
    // pbrt-v3 reads a light's scale as a spectrum: "rgb scale" scales, "float scale" is ignored
    // (with a warning naming the line here).
    assert_eq!(
        v["lights"][1]["radiance"],
        serde_json::json!([3.0, 3.0, 3.0])
    );
    let float_scale = warnings
        .iter()
        .find(|w| w.contains("float scale"))
        .expect("a warning");
    assert!(
        float_scale.contains("p.pbrt:") && float_scale.contains("ignored"),
        "{float_scale}"
    );
    assert_eq!(
        v["lights"][0]["position"],
        serde_json::json!([1.0, 2.0, 3.0])
    );
    assert_eq!(
        v["lights"][0]["intensity"],
        serde_json::json!([8.0, 10.0, 12.0])
    );
    assert_eq!(
        v["lights"][1]["direction"],
        serde_json::json!([0.0, 0.0, 1.0])
    );
    let s0 = &v["shapes"][0];
    assert_eq!(s0["emission"]["two_sided"], true);
    assert_eq!(s0["material"]["remap_roughness"], false);
    assert_eq!(s0["material"]["kd"], serde_json::json!([0.1, 0.2, 0.3]));
    assert!(
        v["shapes"][1].get("emission").is_none(),
        "the area light ends with its attribute block"
    );
    assert_eq!(v["shapes"][1]["material"]["type"], "matte");
    // The camera sees through a window one unit ahead; fov spans the shorter (vertical) axis.
    let win = &v["camera"]["window"];
    let h = win["size"][1].as_f64().unwrap();
    assert!((h - 2.0 * 20f64.to_radians().tan()).abs() < 1e-12);
    assert!((win["size"][0].as_f64().unwrap() / h - 32.0 / 24.0).abs() < 1e-12);
    // pbrt's image right for this LookAt is camera +x = up × dir = +y × -z = -x.
    assert_eq!(win["right"], serde_json::json!([-1.0, 0.0, 0.0]));
}

#[test]
fn errors_name_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str); 9] = [
        ("WorldBegin\nFoo 1 2 3\n", "2: unsupported directive \"Foo\""),
        ("LookAt 0 0 10 0 0 0 0 1", "file ends where a number was expected"),
        ("Include \"missing.pbrt\"\n", "missing.pbrt"),
        ("Camera \"perspective\"\nWorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 7]\n", "3: Shape \"trianglemesh\": index 7 out of range"),
        ("Camera \"perspective\"\nWorldBegin\nShape \"plymesh\" \"string filename\" \"a.ply\"\n", "3: Shape \"plymesh\": "),
        ("Camera \"perspective\" \"string name\n", "unterminated string"),
        ("Camera \"perspective\"\nWorldBegin\nMaterial \"matte\" \"texture Kd\" \"wood\"\nWorldEnd\n", "3: Material \"matte\": \"texture Kd\": no spectrum texture named \"wood\""),
        ("Camera \"perspective\"\nWorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 -1 2]\n", "3: Shape \"trianglemesh\": \"integer indices\" entry 1 is -1, not a vertex index"),
        ("Camera \"perspective\"\nWorldBegin\nShape \"loopsubdiv\" \"point P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1.5 2]\n", "3: Shape \"loopsubdiv\": \"integer indices\" entry 1 is 1.5"),
    ];
    for (i, (text, expect)) in cases.iter().enumerate() {
        let path = write(dir.path(), &format!("e{i}.pbrt"), text);
        let o = parallax(&[
            "render",
            path.to_str().unwrap(),
            "-o",
            dir.path().join("o.png").to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&format!("e{i}.pbrt")) && err.contains(expect),
            "case {i}: expected {expect:?} in {err}"
        );
        assert!(!err.contains("panicked"));
    }
    assert!(!dir.path().join("o.png").exists());
}

#[test]
fn unclosed_blocks_are_warnings_naming_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let text =
        format!("{HEAD}AttributeBegin\nTransformBegin\nAttributeBegin\nAttributeEnd\nWorldEnd\n");
    let (_, warnings) =
        parallax::import::pbrt::to_json(&write(dir.path(), "u.pbrt", &text)).unwrap();
    let at = |line: usize, what: &str| {
        warnings
            .iter()
            .any(|w| w.contains(&format!("u.pbrt:{line}: {what} is never closed")))
    };
    assert!(
        at(5, "AttributeBegin") && at(6, "TransformBegin"),
        "{warnings:?}"
    );
    assert_eq!(warnings.len(), 2, "{warnings:?}");
}

#[test]
fn render_of_pbrt_and_of_its_import_are_identical() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "inc.pbrt",
        "Material \"glass\" \"float index\" 1.4\nShape \"sphere\" \"float radius\" 1\n",
    );
    let text = format!(
        "{HEAD}LightSource \"spot\" \"point from\" [3 3 6] \"point to\" [0 0 0] \"rgb I\" [600 600 600]\n\
         LightSource \"infinite\" \"rgb L\" [.1 .1 .1]\n\
         AttributeBegin\nMaterial \"matte\"\nTranslate 0 0 -2\n\
         Shape \"trianglemesh\" \"point P\" [-5 -5 0 5 -5 0 5 5 0 -5 5 0] \"integer indices\" [0 1 2 0 2 3] \"float uv\" [0 0 1 0 1 1 0 1]\n\
         AttributeEnd\nAttributeBegin\nTranslate 1.5 0 0\nInclude \"inc.pbrt\"\nAttributeEnd\nWorldEnd\n"
    );
    let pbrt = write(dir.path(), "scene.pbrt", &text);
    let json = dir.path().join("scene.json");
    let o = parallax(&[
        "import",
        pbrt.to_str().unwrap(),
        "-o",
        json.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The mesh's "float uv" is read: its (u, v) are in the import.
    let imported = std::fs::read_to_string(&json).unwrap();
    assert!(imported.contains("\"uvs\""), "{imported}");
    let mut images = Vec::new();
    for src in [&pbrt, &json] {
        let out = dir.path().join(format!(
            "{}.exr",
            src.extension().unwrap().to_str().unwrap()
        ));
        let o = parallax(&[
            "render",
            src.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        images.push(std::fs::read(out).unwrap());
    }
    assert!(
        images[0] == images[1],
        "the two paths give different images"
    );
    let film = parallax::render::film::Film::read_exr(&dir.path().join("pbrt.exr")).unwrap();
    assert!(film.pixels.iter().any(|p| p.x > 0.2), "a lit image");
}

fn tetra() -> (Vec<DVec3>, Vec<[usize; 3]>) {
    let p = vec![
        DVec3::new(1.0, 1.0, 1.0),
        DVec3::new(1.0, -1.0, -1.0),
        DVec3::new(-1.0, 1.0, -1.0),
        DVec3::new(-1.0, -1.0, 1.0),
    ];
    (p, vec![[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])
}

#[test]
fn loop_tetrahedron_by_hand() {
    use parallax::import::loop_subdiv::subdivide;
    let (p, t) = tetra();
    let c = p.iter().sum::<DVec3>() / 4.0;
    // Level 0: every vertex (valence 3, γ = 1/(3 + 3/(8·3/16)) = 1/5) goes to
    // 2/5·p + 1/5·(sum of the other three) = 1/5·p + 4/5·c.
    let s = subdivide(&p, &t, 0).unwrap();
    for (q, v) in s.positions.iter().zip(&p) {
        assert!((*q - (*v * 0.2 + c * 0.8)).length() < 1e-12);
    }
    // Level 1: 4 + 6 vertices, 16 triangles. An even vertex first moves to
    // 7/16·p + 3/16·(others); its three edge neighbours are 3/8·(a + b) + 1/8·(c + d); then the
    // limit mask 2/5·self + 1/5·(ring) applies.
    let s = subdivide(&p, &t, 1).unwrap();
    assert_eq!((s.positions.len(), s.triangles.len()), (10, 16));
    let others: DVec3 = p[1] + p[2] + p[3];
    let even = p[0] * (7.0 / 16.0) + others * (3.0 / 16.0);
    let odd = |a: usize, b: usize| {
        let x: Vec<usize> = (0..4).filter(|&i| i != a && i != b).collect();
        (p[a] + p[b]) * (3.0 / 8.0) + (p[x[0]] + p[x[1]]) * (1.0 / 8.0)
    };
    let ring = odd(0, 1) + odd(0, 2) + odd(0, 3);
    let limit = even * 0.4 + ring * 0.2;
    assert!(
        s.positions.iter().any(|q| (*q - limit).length() < 1e-12),
        "{limit} not among {:?}",
        s.positions
    );
    // Limit normals are, by symmetry, radial at the original corners.
    let k = s
        .positions
        .iter()
        .position(|q| (*q - limit).length() < 1e-12)
        .unwrap();
    let radial = (s.positions[k] - c).normalize();
    assert!(
        (s.normals[k].normalize().dot(radial).abs() - 1.0).abs() < 1e-9,
        "{}",
        s.normals[k]
    );
}

/// The ring of vertex `v` in a closed mesh, in the order its triangles turn around it.
fn ring_of(v: usize, tris: &[[usize; 3]]) -> Vec<usize> {
    // Each triangle (v, a, b) in its own orientation: a follows v, b precedes it.
    let next: std::collections::HashMap<usize, usize> = tris
        .iter()
        .filter_map(|t| {
            let k = t.iter().position(|&x| x == v)?;
            Some((t[(k + 1) % 3], t[(k + 2) % 3]))
        })
        .collect();
    let first = *next.keys().min().unwrap();
    let mut ring = vec![first];
    while let Some(&n) = next.get(ring.last().unwrap()) {
        if n == first {
            break;
        }
        ring.push(n);
    }
    assert_eq!(ring.len(), next.len(), "a closed fan around {v}");
    ring
}

#[test]
fn loop_normals_follow_pbrt_v3_tangent_masks_on_limit_positions() {
    // An irregular octahedron (valences 4 after level 0, 4 and 6 after level 1), closed.
    let p = vec![
        DVec3::new(1.3, 0.1, 0.0),
        DVec3::new(-0.8, 0.2, 0.1),
        DVec3::new(0.1, 2.1, -0.2),
        DVec3::new(0.0, -0.7, 0.3),
        DVec3::new(0.2, 0.1, 1.6),
        DVec3::new(-0.1, 0.0, -0.5),
    ];
    let t = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    for levels in [0, 1, 2] {
        let s = parallax::import::loop_subdiv::subdivide(&p, &t, levels).unwrap();
        let mut lengths = Vec::new();
        for v in 0..s.positions.len() {
            // pbrt-v3: S = Σ cos(2πj/k)·ring_j, T = Σ sin(2πj/k)·ring_j over the ring's limit
            // positions, N = S × T unnormalized. A cyclic shift of the ring rotates S and T in
            // their plane and leaves N alone; the other turning direction flips it.
            let ring = ring_of(v, &s.triangles);
            let k = ring.len() as f64;
            let (mut sv, mut tv) = (DVec3::ZERO, DVec3::ZERO);
            for (j, &r) in ring.iter().enumerate() {
                let a = 2.0 * std::f64::consts::PI * j as f64 / k;
                sv += s.positions[r] * a.cos();
                tv += s.positions[r] * a.sin();
            }
            let n = sv.cross(tv);
            let got = s.normals[v];
            let err = (got - n).length().min((got + n).length());
            assert!(
                err <= 1e-9 * n.length(),
                "level {levels}, vertex {v}: {got} against {n}"
            );
            lengths.push(got.length());
        }
        // Unnormalized: not every length is 1.
        assert!(
            lengths.iter().any(|l| (l - 1.0).abs() > 0.05),
            "level {levels}: {lengths:?}"
        );
    }
}

#[test]
fn loop_rejects_non_manifold_meshes() {
    let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z, DVec3::NEG_Y];
    let t = vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]];
    let e = parallax::import::loop_subdiv::subdivide(&p, &t, 1)
        .err()
        .expect("an error");
    assert!(e.message.contains("non-manifold"), "{e}");
}

#[test]
fn killeroo_control_mesh_and_one_level() {
    let reference =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/killeroo/geometry/killeroo.pbrt");
    let dir = tempfile::tempdir().unwrap();
    let scene = write(
        dir.path(),
        "k.pbrt",
        &format!("{HEAD}Include \"{}\"\nWorldEnd\n", reference.display()),
    );
    let (v, _) = parallax::import::pbrt::to_json(&scene).unwrap();
    let mesh = &v["shapes"][0];
    let tris = mesh["indices"].as_array().unwrap().len() / 3;
    let verts = mesh["positions"].as_array().unwrap().len() / 3;
    assert_eq!(tris, 33264, "8316 control triangles, one level");
    let text = std::fs::read_to_string(&reference).unwrap();
    let list = |key: &str| -> Vec<f64> {
        let after = text.split(key).nth(1).unwrap().split('[').nth(1).unwrap();
        after
            .split(']')
            .next()
            .unwrap()
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect()
    };
    let p_count = list("\"point P\"").len();
    let idx: Vec<usize> = list("\"integer indices\"")
        .iter()
        .map(|&x| x as usize)
        .collect();
    assert_eq!(idx.len() / 3, 8316);
    // One level adds one vertex per edge of the control mesh.
    let mut edges = std::collections::HashSet::new();
    for t in idx.chunks_exact(3) {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    assert_eq!(verts, p_count / 3 + edges.len());
    assert_eq!(p_count / 3, 4290);
}

/// Runs `parallax reproduce -o out` quietly with `extra`; its reproduce.md.
fn reproduce(out: &Path, extra: &[&str]) -> String {
    let mut args = vec!["reproduce", "-o", out.to_str().unwrap(), "--quiet"];
    args.extend_from_slice(extra);
    common::succeeds(&args);
    std::fs::read_to_string(out.join("reproduce.md")).unwrap()
}

#[test]
fn reproduce_runs_the_paper_experiment_at_low_resolution() {
    // No folder: the scene shipped in scenes/killeroo/.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rep");
    let md = reproduce(&out, &["--resolution", "40x30"]);
    assert_eq!(md.matches("MSE(100)/MSE(0): ours").count(), 2, "{md}");
    assert!(md.contains("paper 0.634 0.645 0.674"), "{md}");
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(r["solver"], "paper");
    assert_eq!(r["display"]["projectors"].as_array().unwrap().len(), 41);
    let its = r["iterations"].as_array().unwrap();
    assert_eq!(its.len(), 9);
    // A lit scene, and the optimizer lowers the error.
    let (m0, m100) = (
        its[0]["mse"][1].as_f64().unwrap(),
        its[8]["mse"][1].as_f64().unwrap(),
    );
    assert!(m0 > 1e-4 && m100 < m0, "{m0} {m100}");
    let second: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("second/report.json")).unwrap())
            .unwrap();
    assert_eq!(second["solver"], "active");
    assert_eq!(r["initial"], "ray");
    assert!(!out.join("prefiltered").exists());
}

#[test]
fn an_unsupported_sampler_is_refused_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("Sampler \"sobol\" \"integer pixelsamples\" 16\n{HEAD}WorldEnd\n");
    common::assert_scene_refused(dir.path(), "s.pbrt", &text, "s.pbrt:1: Sampler \"sobol\"");
}

/// `--sampler` renders a scene whose sampler parallax lacks with one of its own, at the
/// file's sample count, saying so; the refusal without it names the flag.
#[test]
fn sampler_flag_replaces_a_sampler_parallax_lacks() {
    use parallax::render::film::Film;
    let dir = tempfile::tempdir().unwrap();
    let data = common::repo("tests/data/pbrt-features/scenes");
    let (sobol, halton) = (
        data.join("sampler-sobol.pbrt"),
        data.join("camera-perspective.pbrt"),
    );
    let out = |name: &str| dir.path().join(name);
    // `render SCENE -o OUT [--sampler NAME]`, expected to succeed.
    let render = |scene: &Path, image: &str, sampler: Option<&str>| {
        let (scene, image) = (scene.to_str().unwrap(), out(image));
        let mut args = vec!["render", scene, "-o", image.to_str().unwrap()];
        args.extend(sampler.map(|s| ["--sampler", s]).into_iter().flatten());
        common::succeeds(&args)
    };
    let a = out("a.exr");
    let err = refused(&["render", sobol.to_str().unwrap(), "-o", a.to_str().unwrap()]);
    assert!(err.contains("--sampler NAME"), "{err}");
    let o = render(&sobol, "a.exr", Some("halton"));
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        said.contains("sampler-sobol.pbrt:5: Sampler \"sobol\": replaced by parallax's \"halton\" with 16 samples"),
        "{said}"
    );
    // The same picture as the scene that asks for halton at 16 spp.
    render(&halton, "b.exr", None);
    let (a, b) = (
        Film::read_exr(&out("a.exr")).unwrap(),
        Film::read_exr(&out("b.exr")).unwrap(),
    );
    assert_eq!(a.pixels, b.pixels);
    // A stratified file's count is its grid's; a JSON scene's grid count is kept too.
    let strat = data.join("sampler-stratified-unjittered.pbrt");
    let o = render(&strat, "c.exr", Some("02sequence"));
    assert!(String::from_utf8_lossy(&o.stderr).contains("with 16 samples"));
    let json = out("s.json");
    std::fs::write(&json, r#"{"camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0], "up": [0, 1, 0]},
        "sampler": {"type": "stratified", "grid": [3, 2], "jitter": false}, "film": {"resolution": [8, 8]}}"#).unwrap();
    let o = render(&json, "d.exr", Some("halton"));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("6 spp"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // `import` takes it too: the JSON it writes has the replacement.
    let imported = out("sobol.json");
    common::succeeds(&[
        "import",
        sobol.to_str().unwrap(),
        "-o",
        imported.to_str().unwrap(),
        "--sampler",
        "halton",
    ]);
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&imported).unwrap()).unwrap();
    assert_eq!(
        v["sampler"],
        serde_json::json!({"type": "halton", "spp": 16})
    );
    let o = parallax(&["render", json.to_str().unwrap(), "--sampler", "sobol"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("valid: halton"));
}

/// pbrt-v3's `PixelFilter`s become the film's filter with pbrt-v3's defaults; an unknown one
/// is refused naming file and line.
#[test]
fn pixel_filters_are_read_with_pbrt_v3s_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let plain = format!("{HEAD}Shape \"sphere\"\nWorldEnd\n");
    let filter_of = |directive: &str| {
        let text = format!("{directive}\n{plain}");
        let (v, warnings) =
            parallax::import::pbrt::to_json(&write(dir.path(), "f.pbrt", &text)).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        v["film"]["filter"].clone()
    };
    assert_eq!(
        filter_of("PixelFilter \"box\""),
        serde_json::json!({"type": "box", "radius": [0.5, 0.5]})
    );
    assert_eq!(
        filter_of("PixelFilter \"gaussian\" \"float ywidth\" 1.5"),
        serde_json::json!({"type": "gaussian", "radius": [2.0, 1.5], "alpha": 2.0})
    );
    assert_eq!(
        filter_of("PixelFilter \"mitchell\" \"float B\" 0.5"),
        serde_json::json!({"type": "mitchell", "radius": [2.0, 2.0], "b": 0.5, "c": 1.0 / 3.0})
    );
    assert_eq!(
        filter_of("PixelFilter \"sinc\""),
        serde_json::json!({"type": "sinc", "radius": [4.0, 4.0], "tau": 3.0})
    );
    let text = format!("PixelFilter \"blackman\"\n{plain}");
    let expect = "f.pbrt:1: PixelFilter \"blackman\": unsupported filter \"blackman\"";
    common::assert_scene_refused(dir.path(), "f.pbrt", &text, expect);
}

/// pbrt-v3's Mitchell filter (radius 2, a negative lobe) over a checkerboard, against
/// pbrt-v3's own render (measured: means within 0.005%, blocks within 0.02%, relative RMSE
/// 0.0002: the same samples in the same pixels, beyond the image's edge too, and the same
/// weight table). The same scene through the box filter differs from it by RMSE 0.107.
#[test]
fn a_mitchell_filtered_render_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-filter-mitchell");
    a.check(0.002, 0.005, 0.005);
}

/// pbrt's `02sequence` (and its alias `lowdiscrepancy`): the (0, 2)-sequence sampler, its
/// pixel samples rounded up to a power of two as pbrt-v3 rounds them, with warnings saying so.
#[test]
fn a_02sequence_sampler_is_read_and_its_count_rounded_up() {
    let dir = tempfile::tempdir().unwrap();
    for ty in ["02sequence", "lowdiscrepancy"] {
        let text = format!("Sampler \"{ty}\" \"integer pixelsamples\" 6\n{HEAD}WorldEnd\n");
        let (v, warnings) =
            parallax::import::pbrt::to_json(&write(dir.path(), "z.pbrt", &text)).unwrap();
        assert_eq!(
            v["sampler"],
            serde_json::json!({"type": "02sequence", "spp": 8})
        );
        assert!(
            warnings
                .iter()
                .any(|w| w.contains("z.pbrt:1") && w.contains("rounded up to 8")),
            "{warnings:?}"
        );
        assert!(
            warnings.iter().any(|w| w.contains("other random numbers")),
            "{warnings:?}"
        );
    }
}

#[test]
fn reproduce_compares_the_two_starts_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rep");
    let md = reproduce(&out, &["--resolution", "100x75", "--compare-starts"]);
    assert_eq!(md.matches("MSE(100)/MSE(0): ours").count(), 3, "{md}");
    assert!(md.contains("from the prefiltered start") && md.contains("Start: `prefiltered`"));
    let read = |p: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(p)).unwrap()).unwrap()
    };
    let (ray, pre) = (read("report.json"), read("prefiltered/report.json"));
    assert_eq!(pre["initial"], "prefiltered");
    assert_eq!(pre["solver"], "paper");
    // Its start lies in its own folder, its ground truth is the run's.
    let first = pre["files"]["projectors"]["0"][0].as_str().unwrap();
    assert!(out.join("prefiltered").join(first).exists());
    let gt = pre["files"]["gt"][0].as_str().unwrap();
    assert!(out.join("prefiltered").join(gt).exists(), "{gt}");
    // The prefiltered start is below the ray start after one paper iteration.
    let mse = |r: &Value, k: usize| -> Vec<f64> {
        (0..3)
            .map(|c| r["iterations"][k]["mse"][c].as_f64().unwrap())
            .collect()
    };
    let (p0, r1) = (mse(&pre, 0), mse(&ray, 1));
    assert!((0..3).all(|c| p0[c] < r1[c]), "{p0:?} against {r1:?}");
    let o = parallax(&[
        "reproduce",
        "-o",
        out.to_str().unwrap(),
        "--compare-starts",
        "--initial",
        "prefiltered",
        "--resolution",
        "40x30",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn plymesh_ascii_and_binary_give_the_same_mesh() {
    let dir = tempfile::tempdir().unwrap();
    // A unit square as one quad (fanned into two triangles), with normals.
    let ascii = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                 property float nx\nproperty float ny\nproperty float nz\nelement face 1\nproperty list uchar int vertex_indices\n\
                 end_header\n0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n0 1 0 0 0 1\n4 0 1 2 3\n";
    std::fs::write(dir.path().join("a.ply"), ascii).unwrap();
    let mut bin = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                    property float nx\nproperty float ny\nproperty float nz\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        .to_vec();
    for v in [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
        for x in v.iter().chain(&[0., 0., 1.]) {
            bin.extend(x.to_le_bytes());
        }
    }
    bin.push(4);
    for i in [0i32, 1, 2, 3] {
        bin.extend(i.to_le_bytes());
    }
    std::fs::write(dir.path().join("b.ply"), bin).unwrap();
    let a = parallax::import::ply::read(&dir.path().join("a.ply")).unwrap();
    let b = parallax::import::ply::read(&dir.path().join("b.ply")).unwrap();
    assert_eq!(a.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(
        (a.positions.clone(), a.triangles.clone()),
        (b.positions.clone(), b.triangles.clone())
    );
    assert_eq!(a.normals, b.normals);
    assert_eq!(a.positions[2], glam::Vec3::new(1.0, 1.0, 0.0));
    assert_eq!(a.uvs, None);
    // (u, v) under pbrt-v3's names: here texture_s, texture_t.
    let uv = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
              property float texture_s\nproperty float texture_t\nelement face 1\nproperty list uchar int vertex_indices\n\
              end_header\n0 0 0 0.25 0.5\n1 0 0 1 0.5\n1 1 0 1 1\n3 0 1 2\n";
    std::fs::write(dir.path().join("uv.ply"), uv).unwrap();
    let m = parallax::import::ply::read(&dir.path().join("uv.ply")).unwrap();
    let want = [[0.25, 0.5], [1.0, 0.5], [1.0, 1.0]].map(glam::Vec2::from);
    assert_eq!(m.uvs.as_deref(), Some(&want[..]));
    // Through a scene.
    let text = format!("{HEAD}Shape \"plymesh\" \"string filename\" \"b.ply\"\nWorldEnd\n");
    let (v, _) = parallax::import::pbrt::to_json(&write(dir.path(), "s.pbrt", &text)).unwrap();
    assert_eq!(v["shapes"][0]["indices"].as_array().unwrap().len(), 6);
    // A truncated body is an error naming the file.
    let full = std::fs::read(dir.path().join("b.ply")).unwrap();
    let body = full.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    std::fs::write(dir.path().join("c.ply"), &full[..body + 20]).unwrap();
    let e = parallax::import::ply::read(&dir.path().join("c.ply")).expect_err("error");
    assert!(
        e.to_string().contains("c.ply") && e.to_string().contains("truncated"),
        "{e}"
    );
}

#[test]
fn bench_pipeline_reports_every_stage_and_wants_a_fresh_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench");
    let args = [
        "bench",
        "pipeline",
        "-o",
        out.to_str().unwrap(),
        "--resolution",
        "40x30",
    ];
    let o = parallax(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = String::from_utf8_lossy(&o.stdout);
    for row in [
        "| projector images |",
        "| ground truth |",
        "| optimize and score (`paper` and `active`, one pass) |",
        "| **whole process** |",
        "Peak resident memory",
    ] {
        assert!(md.contains(row), "{row} in {md}");
    }
    assert!(out.join("second/report.json").exists());
    // Its films would come from the cache: refused.
    let err = refused(&args);
    assert!(err.contains("fresh folder"), "{err}");
}

#[test]
fn depth_of_field_becomes_a_thin_lens_in_world_units() {
    let dir = tempfile::tempdir().unwrap();
    let scene = |camera: &str| {
        format!(
            "Scale 2 2 2\nLookAt 0 0 10  0 0 0  0 1 0\n{camera}\n\
             Film \"image\" \"integer xresolution\" 48 \"integer yresolution\" 32\n\
             Sampler \"halton\" \"integer pixelsamples\" 16\nWorldBegin\n\
             LightSource \"distant\" \"point from\" [0 0 10] \"point to\" [0 0 0]\n\
             Shape \"trianglemesh\" \"point P\" [-1 -1 0  1 -1 0  1 1 0  -1 1 0] \"integer indices\" [0 1 2 0 2 3]\n\
             Translate 0 0 6\nShape \"sphere\" \"float radius\" 0.5\nWorldEnd\n"
        )
    };
    let lens = "Camera \"perspective\" \"float fov\" 40 \"float lensradius\" 0.25 \"float focaldistance\" 3";
    let path = write(dir.path(), "dof.pbrt", &scene(lens));
    let (v, _) = parallax::import::pbrt::to_json(&path).unwrap();
    // `Scale 2 2 2` before LookAt scales world to camera by 2: camera units are half a world
    // unit, so the lens is 0.125 and the plane of focus 1.5 world units away.
    let cam = &v["camera"];
    assert!(
        (cam["lens_radius"].as_f64().unwrap() - 0.125).abs() < 1e-9,
        "{cam}"
    );
    assert!(
        (cam["focal_distance"].as_f64().unwrap() - 1.5).abs() < 1e-9,
        "{cam}"
    );
    // The render blurs what the pinhole shows sharply: the images differ, the mean stays.
    let out = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    common::succeeds(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        &out("dof.exr"),
        "-q",
    ]);
    let pin = write(
        dir.path(),
        "pin.pbrt",
        &scene("Camera \"perspective\" \"float fov\" 40"),
    );
    common::succeeds(&["render", pin.to_str().unwrap(), "-o", &out("pin.exr"), "-q"]);
    let read = |n: &str| parallax::render::film::Film::read_exr(Path::new(&out(n))).unwrap();
    let (a, b) = (read("dof.exr"), read("pin.exr"));
    let diff: f32 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| (*x - *y).abs().element_sum())
        .sum();
    assert!(diff > 1.0, "{diff}");
    let err = refused(&[
        "render",
        write(
            dir.path(),
            "aniso.pbrt",
            &scene(lens).replace("Scale 2 2 2", "Scale 1 2 1"),
        )
        .to_str()
        .unwrap(),
    ]);
    assert!(
        err.contains("aniso.pbrt:3") && err.contains("depth of field"),
        "{err}"
    );
}

#[test]
fn pbrt_samplers_keep_their_counts_and_say_what_they_become() {
    let dir = tempfile::tempdir().unwrap();
    let with = |sampler: &str| {
        HEAD.replace("WorldBegin", &format!("{sampler}\nWorldBegin")) + "WorldEnd\n"
    };
    let strat = write(
        dir.path(),
        "s.pbrt",
        &with("Sampler \"stratified\" \"integer xsamples\" 2 \"integer ysamples\" 3"),
    );
    let (v, warnings) = parallax::import::pbrt::to_json(&strat).unwrap();
    assert_eq!(
        v["sampler"]["grid"],
        serde_json::json!([2.0, 3.0]),
        "{}",
        v["sampler"]
    );
    assert!(warnings.is_empty(), "{warnings:?}");
    let random = write(
        dir.path(),
        "r.pbrt",
        &with("Sampler \"random\" \"integer pixelsamples\" 4"),
    );
    let (v, warnings) = parallax::import::pbrt::to_json(&random).unwrap();
    assert_eq!(v["sampler"]["type"], "independent");
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("r.pbrt:4") && w.contains("other random numbers")),
        "{warnings:?}"
    );
}

#[test]
fn matte_sigma_is_oren_nayar() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{HEAD}LightSource \"distant\" \"point from\" [0 0 10] \"point to\" [0 0 0]\n\
         Material \"matte\" \"float sigma\" 20\nShape \"sphere\" \"float radius\" 2\nWorldEnd\n"
    );
    let path = write(dir.path(), "on.pbrt", &text);
    let (v, _) = parallax::import::pbrt::to_json(&path).unwrap();
    let material = v["shapes"][0]["material"].clone();
    assert_eq!(material["sigma"], serde_json::json!(20.0), "{material}");
    // Lit and seen head-on at the centre, Oren-Nayar reflects A < 1 times the Lambertian.
    let out = dir.path().join("on.exr");
    common::succeeds(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    let lambert = write(
        dir.path(),
        "l.pbrt",
        &text.replace("\"float sigma\" 20", ""),
    );
    let out_l = dir.path().join("l.exr");
    common::succeeds(&[
        "render",
        lambert.to_str().unwrap(),
        "-o",
        out_l.to_str().unwrap(),
        "-q",
    ]);
    let (a, b) = (
        parallax::render::film::Film::read_exr(&out).unwrap(),
        parallax::render::film::Film::read_exr(&out_l).unwrap(),
    );
    assert!(
        a.get(16, 12).x < b.get(16, 12).x,
        "{} {}",
        a.get(16, 12),
        b.get(16, 12)
    );
}

#[test]
fn orthographic_camera_as_pbrt_v3s() {
    let dir = tempfile::tempdir().unwrap();
    // pbrt's LookAt puts camera +x at up × dir = -x here: a sphere at x = -0.6 is on the right.
    let text = "LookAt 0 0 10  0 0 0  0 1 0\nCamera \"orthographic\"\n\
        Film \"image\" \"integer xresolution\" 40 \"integer yresolution\" 40\n\
        Sampler \"halton\" \"integer pixelsamples\" 1\nWorldBegin\n\
        LightSource \"distant\" \"point from\" [0 0 10] \"point to\" [0 0 0]\n\
        Translate -0.6 0 0\nShape \"sphere\" \"float radius\" 0.3\nWorldEnd\n";
    let path = write(dir.path(), "o.pbrt", text);
    let (v, _) = parallax::import::pbrt::to_json(&path).unwrap();
    assert_eq!(v["camera"]["type"], "orthographic");
    assert!((v["camera"]["screen"].as_f64().unwrap() - 2.0).abs() < 1e-12);
    let out = dir.path().join("o.exr");
    common::succeeds(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    let film = parallax::render::film::Film::read_exr(&out).unwrap();
    let lit: Vec<(u32, u32)> = (0..40)
        .flat_map(|y| (0..40).map(move |x| (x, y)))
        .filter(|&(x, y)| film.get(x, y).x > 0.0)
        .collect();
    // The screen [-1, 1] over 40 pixels: the disk of radius 0.3 covers π·6² ≈ 113 pixels,
    // centred 12 pixels right of the middle.
    assert!((lit.len() as f64 - 113.1).abs() < 8.0, "{}", lit.len());
    let cx = lit.iter().map(|p| p.0 as f64 + 0.5).sum::<f64>() / lit.len() as f64;
    assert!((cx - 32.0).abs() < 0.5, "{cx}");
}

/// `blackbody` and `spectrum` parameters (inline pairs and an .spd file) as pbrt-v3 turns
/// them into RGB: against pbrt-v3's own render (measured: means within 0.01%, relative RMSE
/// 0.0025, the half floats of pbrt's EXR).
#[test]
fn blackbody_and_sampled_spectra_match_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-spectra");
    a.check(0.002, 0.005, 0.01);
}

/// ObjectBegin/ObjectEnd/ObjectInstance: each instance renders as the copied shapes under
/// the instance's transform times the shape's own, bit for bit.
#[test]
fn an_instanced_object_renders_as_its_copies() {
    let dir = tempfile::tempdir().unwrap();
    let head = "LookAt 0 2 8 0 0 0 0 1 0\nCamera \"perspective\" \"float fov\" [40]\n\
                Film \"image\" \"integer xresolution\" [48] \"integer yresolution\" [32]\n\
                Sampler \"halton\" \"integer pixelsamples\" [2]\nWorldBegin\n\
                LightSource \"distant\" \"point from\" [1 4 2] \"point to\" [0 0 0]\n";
    let tri =
        "Shape \"trianglemesh\" \"point P\" [-1 0 0 1 0 0 0 1.5 0] \"integer indices\" [0 1 2]\n\
               Shape \"sphere\" \"float radius\" [0.3]\n";
    let instanced = format!(
        "{head}ObjectBegin \"thing\"\nRotate 30 0 1 0\nMaterial \"plastic\"\n{tri}ObjectEnd\n\
         AttributeBegin\nTranslate -1.5 0 0\nObjectInstance \"thing\"\nAttributeEnd\n\
         AttributeBegin\nTranslate 1.5 0 0\nScale 0.5 0.5 0.5\nObjectInstance \"thing\"\nAttributeEnd\nWorldEnd\n"
    );
    let copied = format!(
        "{head}AttributeBegin\nTranslate -1.5 0 0\nRotate 30 0 1 0\nMaterial \"plastic\"\n{tri}AttributeEnd\n\
         AttributeBegin\nTranslate 1.5 0 0\nScale 0.5 0.5 0.5\nRotate 30 0 1 0\nMaterial \"plastic\"\n{tri}AttributeEnd\nWorldEnd\n"
    );
    let mut images = Vec::new();
    for (name, text) in [("inst.pbrt", &instanced), ("copy.pbrt", &copied)] {
        let path = write(dir.path(), name, text);
        let out = dir.path().join(format!("{name}.exr"));
        let o = parallax(&[
            "render",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        images.push(std::fs::read(out).unwrap());
    }
    assert!(
        images[0] == images[1],
        "the instanced scene differs from its copies"
    );
    let (v, _) = parallax::import::pbrt::to_json(&dir.path().join("inst.pbrt")).unwrap();
    assert_eq!(v["shapes"].as_array().unwrap().len(), 4);
    for (text, expect) in [
        (
            format!("{head}ObjectInstance \"nothing\"\nWorldEnd\n"),
            "no ObjectBegin \"nothing\"",
        ),
        (
            format!("{head}ObjectBegin \"a\"\n{tri}WorldEnd\n"),
            "ObjectBegin \"a\" is never closed",
        ),
        (
            format!("{head}ObjectEnd\nWorldEnd\n"),
            "ObjectEnd without ObjectBegin",
        ),
    ] {
        let path = write(dir.path(), "bad.pbrt", &text);
        let err = refused(&[
            "render",
            path.to_str().unwrap(),
            "-o",
            dir.path().join("b.exr").to_str().unwrap(),
        ]);
        assert!(err.contains("bad.pbrt") && err.contains(expect), "{err}");
    }
}

/// pbrt-v3's `metal` (default copper, a given eta/k, remapped and raw roughness) against
/// pbrt-v3's own render (measured: means within 0.01%, relative RMSE 0.0025).
#[test]
fn metal_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-metal");
    a.check(0.002, 0.005, 0.01);
}

/// Anisotropic roughness on metal, substrate, uber and glass (spheres, a cylinder, a floor
/// with (u, v), a mesh with vertex normals), the shading frames along ∂p/∂u, against pbrt-v3's
/// render (measured: means within 0.001%, blocks within 0.02%, relative RMSE 0.0036; the
/// uber's missing vroughness taken from its uroughness, as pbrt-v3's uber does).
#[test]
fn anisotropic_roughness_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-anisotropic");
    a.check(0.002, 0.003, 0.01);
}

/// pbrt-v3's substrate (FresnelBlend) with its defaults, coloured, smooth without remapping
/// and textured, against pbrt-v3's own render (measured: means within 0.01%, every block
/// within 0.06%, relative RMSE 0.0026).
#[test]
fn substrate_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-substrate");
    a.check(0.002, 0.005, 0.01);
}

/// pbrt-v3's mix material: plastic with matte, a mirror with matte (an rgb amount), glass
/// with matte and two mattes by a texture, under Whitted, against pbrt-v3's own render
/// (measured: means within 0.01%, blocks within 0.04%, relative RMSE 0.0022).
#[test]
fn mix_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-mix");
    a.check(0.002, 0.005, 0.01);
}

/// pbrt-v3's projection light, with an image and without one, under rotations, against
/// pbrt-v3's own render (measured: means within 0.04%, blocks within 0.08%, relative RMSE
/// 0.022). The frusta have hard edges: a camera sample whose light ray falls on the other
/// side of one by rounding (the light's inverse is computed differently) moves its pixel
/// by 1/8, which is most of the RMSE (0.4% of the pixels differ by more than 1%).
#[test]
fn a_projection_light_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-projection");
    a.check(0.002, 0.005, 0.03);
}

/// pbrt-v3's environment camera under a LookAt (pbrt's left-handed camera space), against
/// pbrt-v3's own render (measured: means within 0.002%, blocks within 0.08%, relative RMSE
/// 0.007).
#[test]
fn an_environment_camera_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-envcamera");
    a.check(0.002, 0.005, 0.01);
}

/// pbrt-v3's goniometric light (an image scaling a point light's intensity by direction,
/// under a rotation) against pbrt-v3's own render (measured: means within 0.02%, relative
/// RMSE 0.006).
#[test]
fn a_goniometric_light_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-goniometric");
    a.check(0.002, 0.005, 0.02);
}

/// pbrt-v3's uber material: its defaults, a coat with specular reflection, opacity, specular
/// transmission and an uber mixed with a matte, under Whitted, against pbrt-v3's render
/// (measured: means within 0.012%, blocks within 0.05%, relative RMSE 0.0025).
#[test]
fn uber_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-uber");
    a.check(0.002, 0.005, 0.01);
}

/// The same mixes under the path integrator (256 spp), against pbrt-v3's own render
/// (measured: means within 0.003%, blocks within 0.12%, relative RMSE 0.011). Direct
/// lighting samples and weighs only the non-delta lobes, as pbrt-v3's EstimateDirect asks:
/// with the delta lobes counted there, the glass and mirror mixes came out 3-13% bright.
#[test]
fn mix_under_the_path_integrator_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-mix-path");
    a.check(0.002, 0.005, 0.03);
}

/// The same ubers under the path integrator (256 spp), against pbrt-v3's own render
/// (measured: means within 0.016%, blocks within 0.2%, relative RMSE 0.017).
#[test]
fn uber_under_the_path_integrator_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-uber-path");
    a.check(0.002, 0.005, 0.03);
}

/// pbrt-v3's rough glass (remapped and raw roughness, and a checkerboard of smooth and rough
/// cells) and translucent material (a sphere at its defaults, a coloured one, and a panel
/// the light shines through), under Whitted, against pbrt-v3's own render (measured: means
/// within 0.001%, blocks within 0.03%, relative RMSE 0.0015). The checkerboard's `aamode` is
/// "none": pbrt-v3's closed-form filtering would blend smooth and rough cells at their
/// edges, which a point-sampled texture does not (that made a 3% block difference).
#[test]
fn rough_glass_and_translucent_match_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-rough-dielectrics");
    a.check(0.002, 0.005, 0.01);
}

/// The same scene under the path integrator (256 spp), against pbrt-v3's own render
/// (measured: means within 0.02%, blocks within 0.9%, relative RMSE 0.082). The light's
/// paths through the glass are noisy: against pbrt-v3's render at 2048 spp, pbrt-v3's own
/// 256-spp render is within 0.39% per block (RMSE 0.052) and parallax's within 0.84% (RMSE
/// 0.067), means within 0.01%; parallax draws microfacet normals without pbrt-v3's
/// visible-area sampling (the same expectation, more variance), hence the wider block bound.
#[test]
fn rough_glass_and_translucent_under_the_path_integrator_match_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-rough-dielectrics-path");
    a.check(0.002, 0.015, 0.12);
}

/// pbrt-v3 finds a spectrum only among spectrum-typed values of three numbers: a `float Kd`,
/// an `rgb Kd` of one number or a `float I` is not found, so the default holds, with a
/// warning naming file, line and parameter.
#[test]
fn a_spectrum_given_as_a_float_or_one_number_is_ignored_as_pbrt_v3_ignores_it() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{HEAD}LightSource \"distant\" \"rgb L\" 3\nLightSource \"point\" \"float I\" 2\n\
         AttributeBegin\nMaterial \"matte\" \"float Kd\" 0.2\nShape \"sphere\"\nAttributeEnd\n\
         AttributeBegin\nMaterial \"plastic\" \"rgb Ks\" [0.3]\nShape \"sphere\"\nAttributeEnd\n\
         Material \"matte\" \"rgb Kd\" [0.1 0.2 0.3]\nShape \"sphere\"\nWorldEnd\n"
    );
    let (v, warnings) =
        parallax::import::pbrt::to_json(&write(dir.path(), "p.pbrt", &text)).unwrap();
    let material = |i: usize| &v["shapes"][i]["material"];
    assert_eq!(material(0)["kd"], serde_json::json!([0.5, 0.5, 0.5]));
    assert_eq!(material(1)["ks"], serde_json::json!([0.25, 0.25, 0.25]));
    assert_eq!(material(2)["kd"], serde_json::json!([0.1, 0.2, 0.3]));
    assert_eq!(
        v["lights"][0]["radiance"],
        serde_json::json!([1.0, 1.0, 1.0])
    );
    assert_eq!(
        v["lights"][1]["intensity"],
        serde_json::json!([1.0, 1.0, 1.0])
    );
    for param in ["float Kd", "rgb Ks", "rgb L", "float I"] {
        let w = (warnings.iter().find(|w| w.contains(param)))
            .unwrap_or_else(|| panic!("a warning for {param}: {warnings:?}"));
        assert!(w.contains("p.pbrt:") && w.contains("ignored"), "{w}");
    }
}

/// pbrt-v3's mix within mixes (named and by a texture; a mix of two mixes; an inner mix as
/// the second material), under Whitted, against pbrt-v3's own render (measured: means within
/// 0.006%, blocks within 0.02%, relative RMSE 0.0011).
#[test]
fn a_mix_of_mixes_matches_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-mix-of-mixes");
    a.check(0.002, 0.005, 0.01);
}

/// pbrt-v3's film defaults to 1280 × 720, and its `scale` and `maxsampleluminance` become
/// the JSON film's.
#[test]
fn the_film_defaults_to_pbrt_v3s_resolution_and_reads_scale_and_clamp() {
    let dir = tempfile::tempdir().unwrap();
    let world = "WorldBegin\nShape \"sphere\"\nWorldEnd\n";
    let film_of = |film: &str| {
        let text = format!("Camera \"perspective\"\n{film}{world}");
        let (v, _) = parallax::import::pbrt::to_json(&write(dir.path(), "f.pbrt", &text)).unwrap();
        v["film"].clone()
    };
    assert_eq!(film_of("")["resolution"], serde_json::json!([1280, 720]));
    let film = film_of(
        "Film \"image\" \"integer yresolution\" 100 \"float scale\" 2 \"float maxsampleluminance\" 5\n",
    );
    assert_eq!(film["resolution"], serde_json::json!([1280, 100]));
    assert_eq!(film["scale"], 2.0);
    assert_eq!(film["max_sample_luminance"], 5.0);
}

/// pbrt-v3's film scale and sample clamp, against pbrt-v3's own render (measured: means
/// within 0.0004%, blocks within 0.013%, relative RMSE 0.00017; the same scene without
/// them differs from this reference by RMSE 0.44).
#[test]
fn the_film_scale_and_sample_clamp_match_pbrt_v3() {
    let a = common::agreement_with_pbrt_v3("pbrt-film-scale-clamp");
    a.check(0.002, 0.005, 0.005);
}

#[test]
fn a_repeated_loopsubdiv_mesh_is_subdivided_once_with_the_same_result() {
    // The same control mesh twice (as the paper's scene includes one killeroo three times),
    // then at another level: the repeat is the first's mesh, the other level its own.
    let dir = tempfile::tempdir().unwrap();
    let shape = |levels: u32| {
        format!(
            "Shape \"loopsubdiv\" \"integer nlevels\" {levels} \"point P\" [0 0 0  1 0 0  0 1 0  0 0 1] \
             \"integer indices\" [0 2 1  0 1 3  0 3 2  1 2 3]\n"
        )
    };
    let text = format!(
        "{HEAD}{}Translate 1 0 0\n{}{}WorldEnd\n",
        shape(2),
        shape(2),
        shape(1)
    );
    let (v, warnings) =
        parallax::import::pbrt::to_json(&write(dir.path(), "s.pbrt", &text)).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let mesh = |k: usize| {
        let s = &v["shapes"][k];
        (
            s["positions"].clone(),
            s["indices"].clone(),
            s["normals"].clone(),
        )
    };
    assert_eq!(mesh(0), mesh(1));
    assert_ne!(mesh(0).0, mesh(2).0);
    // Level 2 of a tetrahedron: 4 · 4² triangles; level 1: 4 · 4.
    let triangles = |k: usize| mesh(k).1.as_array().unwrap().len() / 3;
    assert_eq!((triangles(0), triangles(2)), (64, 16));
    assert_ne!(
        shape_matrix(&v, 0),
        shape_matrix(&v, 1),
        "each keeps its own transform"
    );
}
