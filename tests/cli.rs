//! The `parallax` binary: determinism across thread counts and every bad-input path.

mod common;
use common::{parallax, refused, repo, succeeds};

use std::path::Path;

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn same_scene_same_bytes_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/showcase.json");
    let mut outputs = Vec::new();
    for (threads, ext) in [("1", "exr"), ("2", "exr"), ("1", "png"), ("2", "png")] {
        let out = dir.path().join(format!("t{threads}.{ext}"));
        let o = parallax(&[
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--resolution",
            "160x120",
            "--spp",
            "2",
            "--threads",
            threads,
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(o.stderr.is_empty(), "--quiet prints nothing");
        outputs.push(std::fs::read(&out).unwrap());
    }
    assert!(outputs[0].len() > 1000);
    assert_eq!(
        outputs[0], outputs[1],
        "EXR differs between 1 and 2 threads"
    );
    assert_eq!(
        outputs[2], outputs[3],
        "PNG differs between 1 and 2 threads"
    );
    let film = parallax::render::film::Film::read_exr(&dir.path().join("t1.exr")).unwrap();
    assert_eq!(film.resolution, glam::UVec2::new(160, 120));
    let mean: f32 =
        film.pixels.iter().map(|p| p.x + p.y + p.z).sum::<f32>() / film.pixels.len() as f32;
    assert!(mean > 0.05 && mean.is_finite(), "a lit image, mean {mean}");
}

const CAMERA: &str = r#""camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]}"#;

/// Writes `scene`, renders it, and checks: exit code 2, one line naming the file and `expect`,
/// no panic, no output image and no temporary file left behind.
fn assert_bad_scene(scene: &str, expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.glb"), b"glTF\x02\0\0\0garbage").unwrap();
    let path = dir.path().join("scene.json");
    std::fs::write(&path, scene).unwrap();
    let out = dir.path().join("out.exr");
    let before = files_in(dir.path());
    let o = parallax(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains("scene.json"), "names the file: {err}");
    for e in expect {
        assert!(err.contains(e), "expected {e:?} in: {err}");
    }
    assert_eq!(files_in(dir.path()), before, "nothing written");
}

#[test]
fn malformed_json_reports_line_and_column() {
    assert_bad_scene("{\n  \"camera\": {\n", &["line 3, column", "invalid JSON"]);
}

#[test]
fn nan_is_rejected() {
    let s = r#"{"camera": {"type": "perspective", "from": [NaN, 0, 5], "to": [0, 0, 0]}}"#;
    assert_bad_scene(s, &["line 1, column", "invalid JSON"]);
    let s = r#"{"camera": {"type": "perspective", "from": [1e300, 0, 5], "to": [0, 0, 0]}}"#;
    assert_bad_scene(s, &["camera.from[0]", "not a finite"]);
}

#[test]
fn unknown_key_names_path_and_lists_known() {
    let s = format!(r#"{{ {CAMERA}, "integrator": {{"type": "whitted", "max_dpeth": 3}} }}"#);
    assert_bad_scene(
        &s,
        &[
            "integrator.max_dpeth",
            "unknown key",
            "known: max_depth, type",
        ],
    );
    let s = format!(r#"{{ {CAMERA}, "shapes": [], "lihgts": [] }}"#);
    assert_bad_scene(&s, &["lihgts: unknown key", "known: camera,"]);
}

#[test]
fn unknown_type_lists_registered_names() {
    let s = format!(r#"{{ {CAMERA}, "sampler": {{"type": "sobol"}} }}"#);
    assert_bad_scene(
        &s,
        &[
            "sampler.type",
            "\"sobol\"",
            "halton, stratified, independent, 02sequence",
        ],
    );
    let s = format!(r#"{{ {CAMERA}, "integrator": {{"type": "bdpt"}} }}"#);
    assert_bad_scene(&s, &["integrator.type", "whitted, path, normals"]);
    let s = format!(r#"{{ {CAMERA}, "shapes": [{{"type": "cube"}}] }}"#);
    assert_bad_scene(
        &s,
        &[
            "shapes[0].type",
            "mesh, sphere, disk, cylinder, cone, paraboloid, hyperboloid, quad, gltf",
        ],
    );
    let s = format!(r#"{{ {CAMERA}, "materials": {{"m": {{"type": "disney"}}}} }}"#);
    assert_bad_scene(
        &s,
        &[
            "materials.m.type",
            "matte, plastic, metal, substrate, mirror, glass, translucent, uber, mix",
        ],
    );
}

#[test]
fn wrong_value_type_names_expected_type() {
    let s = format!(r#"{{ {CAMERA}, "shapes": [{{"type": "sphere", "radius": "big"}}] }}"#);
    assert_bad_scene(
        &s,
        &["shapes[0].radius", "expected a number, found a string"],
    );
    let s = format!(r#"{{ {CAMERA}, "lights": {{"type": "point"}} }}"#);
    assert_bad_scene(&s, &["lights: expected an array"]);
    // An array's element is named by its index, whether it is no number or too large.
    let s = format!(
        r#"{{ {CAMERA}, "shapes": [{{"type": "mesh", "positions": [0,0,0, 1,0,0, 0,"y",0]}}] }}"#
    );
    assert_bad_scene(
        &s,
        &[
            "shapes[0].positions[7]",
            "expected a number, found a string",
        ],
    );
    let s = format!(
        r#"{{ {CAMERA}, "shapes": [{{"type": "mesh", "positions": [0,0,0, 1,0,0, 0,1,1e39]}}] }}"#
    );
    assert_bad_scene(
        &s,
        &["shapes[0].positions[8]", "not a finite 32-bit number"],
    );
}

#[test]
fn missing_and_corrupt_gltf() {
    let s = format!(r#"{{ {CAMERA}, "shapes": [{{"type": "gltf", "file": "nope.glb"}}] }}"#);
    assert_bad_scene(&s, &["shapes[0].file", "nope.glb"]);
    let s = format!(r#"{{ {CAMERA}, "shapes": [{{"type": "gltf", "file": "bad.glb"}}] }}"#);
    assert_bad_scene(&s, &["shapes[0].file", "bad.glb", "glTF"]);
}

#[test]
fn zero_and_negative_sizes() {
    let s = format!(r#"{{ {CAMERA}, "shapes": [{{"type": "quad", "size": [-1, 2]}}] }}"#);
    assert_bad_scene(&s, &["shapes[0].size", "must be > 0"]);
    let s = format!(r#"{{ {CAMERA}, "shapes": [{{"type": "sphere", "radius": 0}}] }}"#);
    assert_bad_scene(&s, &["shapes[0].radius", "must be > 0"]);
    let s = format!(r#"{{ {CAMERA}, "film": {{"resolution": [0, 10]}} }}"#);
    assert_bad_scene(&s, &["film.resolution", "positive integers"]);
    let s = format!(
        r#"{{ {CAMERA}, "shapes": [{{"type": "mesh", "positions": [0,0,0, 1,0,0, 0,1,0], "transform": [{{"scale": [1, 0, 1]}}]}}] }}"#
    );
    assert_bad_scene(&s, &["shapes[0].transform[0].scale", "zero"]);
}

#[test]
fn film_too_large_for_memory() {
    let s = format!(r#"{{ {CAMERA}, "film": {{"resolution": [4000000, 4000000]}} }}"#);
    assert_bad_scene(&s, &["film.resolution", "needs", "GiB"]);
}

#[test]
fn mesh_index_out_of_range() {
    let s = format!(
        r#"{{ {CAMERA}, "shapes": [{{"type": "mesh", "positions": [0,0,0, 1,0,0, 0,1,0], "indices": [0, 1, 3]}}] }}"#
    );
    assert_bad_scene(&s, &["shapes[0]", "index 3 out of range"]);
}

#[test]
fn missing_scene_and_bad_output_paths() {
    let dir = tempfile::tempdir().unwrap();
    let o = parallax(&["render", dir.path().join("none.json").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("none.json"));

    let scene = dir.path().join("s.json");
    std::fs::write(
        &scene,
        format!("{{ {CAMERA}, \"film\": {{\"resolution\": [8, 8]}} }}"),
    )
    .unwrap();
    for out in ["out.jpg", "no/such/dir/out.exr"] {
        let out = dir.path().join(out);
        let o = parallax(&[
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains(out.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
    }
    assert_eq!(files_in(dir.path()), vec!["s.json"]);
    let o = parallax(&["render", scene.to_str().unwrap(), "--threads", "0"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bench_refuses_impossible_sizes_before_allocating_and_needs_an_output() {
    let o = parallax(&[
        "bench",
        "scale-point",
        "--projectors",
        "301",
        "--resolution",
        "100000x100000",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("301 projectors at 100000×100000 need about"),
        "{err}"
    );
    let o = parallax(&["bench", "--quick"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("-o DIR"));
}

#[test]
fn bench_scale_point_prints_seconds_and_peak_memory() {
    let o = parallax(&[
        "bench",
        "scale-point",
        "--projectors",
        "41",
        "--resolution",
        "16x12",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let f: Vec<f64> = text
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    assert_eq!(f.len(), 2, "{text}");
    assert!(f[0] > 0.0 && f[1] > 1000.0, "{text}");
}

/// Renders `scene` (a path) at a small size with `extra` arguments; returns the EXR bytes.
fn render_bytes(scene: &Path, out: &Path, extra: &[&str]) -> Vec<u8> {
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--resolution",
        "64x48",
        "--spp",
        "2",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = parallax(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(out).unwrap()
}

#[test]
fn render_skips_change_no_byte() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.exr");
    let diffuse = dir.path().join("diffuse.json");
    std::fs::write(
        &diffuse,
        format!(
            r#"{{ {CAMERA}, "shapes": [{{"type": "sphere", "radius": 1}}],
               "lights": [{{"type": "spot", "position": [0, 3, 3], "target": [0, 0, 0],
                           "intensity": 20, "cone_angle": 10}}] }}"#
        ),
    )
    .unwrap();
    let empty = dir.path().join("empty.json");
    std::fs::write(
        &empty,
        format!(
            r#"{{ {CAMERA}, "lights": [{{"type": "environment", "radiance": [0.2, 0.3, 0.4]}}] }}"#
        ),
    )
    .unwrap();
    // The showcase has specular materials, a spot light's cone and a one-sided area light;
    // the diffuse scene has no specular material; the empty scene has no primitive.
    let showcase = repo("scenes/showcase.json");
    for scene in [showcase.as_path(), &diffuse, &empty] {
        let on = render_bytes(scene, &out, &[]);
        for skip in ["shadow-rays", "specular", "empty-bvh", "packets"] {
            let off = render_bytes(scene, &out, &["--no-skip", skip]);
            assert!(
                on == off,
                "{}: --no-skip {skip} changed the image",
                scene.display()
            );
        }
    }
    let o = parallax(&[
        "render",
        showcase.to_str().unwrap(),
        "--no-skip",
        "weight-band",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("invalid value 'weight-band'")
            && err.contains("[possible values: shadow-rays, specular, empty-bvh, packets]"),
        "{err}"
    );
}

/// Renders the scene text `scene` (and `extra` arguments), expecting exit code 2 and no
/// output; the error text.
fn render_error(scene: &str, extra: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.json");
    std::fs::write(&path, scene).unwrap();
    let out = dir.path().join("o.png");
    let mut args = vec![
        "render",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let err = refused(&args);
    assert!(!out.exists(), "{err}");
    err
}

#[test]
fn messages_say_each_thing_once_and_blame_the_right_input() {
    let err = render_error(
        r#"{"camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 5]}}"#,
        &[],
    );
    assert!(
        err.contains("s.json: camera: `from`, `to` and `up` must not be collinear"),
        "{err}"
    );
    assert_eq!(err.matches("camera:").count(), 1, "{err}");
    let err = render_error("{\"camera\": {\"type\": \"perspective\",,}}", &[]);
    assert_eq!(err.matches("line 1").count(), 1, "the position once: {err}");
    assert!(
        err.contains("s.json: line 1, column 35: invalid JSON: key must be a string"),
        "{err}"
    );
    // --spp 0 is the command line's fault, not the scene file's.
    let scene = r#"{"camera": {"type": "perspective", "from": [0, 0, 5], "to": [0, 0, 0]},
                    "sampler": {"type": "halton", "spp": 4}}"#;
    let err = render_error(scene, &["--spp", "0"]);
    assert!(
        err.contains("--spp") && !err.contains("sampler.spp"),
        "{err}"
    );
}

#[test]
fn bench_render_reports_camera_and_shadow_ray_rates() {
    let args = [
        "bench",
        "render",
        "--resolution",
        "40x30",
        "--spp",
        "2",
        "--repeats",
        "1",
    ];
    let o = parallax(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("| 99004 | 40x30 | 2 |"), "{text}");
    // 40 × 30 × 2 camera rays, every one hits the floor or the wall, one shadow ray each.
    assert!(text.contains("2400 camera rays (nearest hit)"), "{text}");
    assert!(text.contains("2400 shadow rays from their hits"), "{text}");
}

#[test]
fn bad_pixel_filters_name_the_json_path() {
    let cases = [
        (
            r#""film": {"filter": {"type": "lanczos"}}"#,
            vec![
                "film.filter.type",
                "box, gaussian, mitchell, sinc, triangle",
            ],
        ),
        (
            r#""film": {"filter": {"type": "gaussian", "radius": -1}}"#,
            vec!["film.filter.radius"],
        ),
        (
            r#""film": {"filter": {"type": "mitchell", "radius": [2]}}"#,
            vec!["film.filter.radius", "expected [width, height]"],
        ),
        (
            r#""film": {"filter": {"type": "box", "alpha": 2}}"#,
            vec!["film.filter.alpha", "unknown key"],
        ),
    ];
    for (film, expect) in cases {
        assert_bad_scene(&format!("{{ {CAMERA}, {film} }}"), &expect);
    }
}

#[test]
fn bench_exr_compares_every_compression_on_the_films_given() {
    let dir = tempfile::tempdir().unwrap();
    let film = dir.path().join("f.exr");
    let path = repo("tests/data/pbrt-features/scenes/camera-perspective.pbrt");
    succeeds(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        film.to_str().unwrap(),
        "--quiet",
    ]);
    let o = succeeds(&["bench", "exr", film.to_str().unwrap(), "--rounds", "1"]);
    let text = String::from_utf8_lossy(&o.stdout);
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| compression"))
        .collect();
    assert_eq!(rows.len(), 6, "{text}");
    let kb = |name: &str| -> f64 {
        let row = rows.iter().find(|r| r.starts_with(name)).unwrap();
        row.split('|').nth(3).unwrap().trim().parse().unwrap()
    };
    // Uncompressed: 64 × 64 RGB floats and a header.
    let none = kb("| none");
    assert!((49.0..60.0).contains(&none), "{text}");
    // The films' own writer compresses, as exr's ZIP does.
    let films = kb("| ZIP, 16 lines, deflate level 1");
    assert!(films < 0.8 * none, "{text}");
    let err = refused(&[
        "bench",
        "exr",
        dir.path().join("missing.exr").to_str().unwrap(),
    ]);
    assert!(err.contains("missing.exr"), "{err}");
}

#[test]
fn bench_metrics_times_scoring_and_refuses_sizes_it_cannot_score() {
    let o = succeeds(&[
        "bench",
        "metrics",
        "--resolution",
        "24x16",
        "--images",
        "2",
        "--repeats",
        "1",
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.starts_with("2 images of 24x16 scored together: "),
        "{text}"
    );
    // Independent random images: SSIM near zero, and the time a positive number.
    let ssim: f64 = text
        .trim_end()
        .trim_end_matches(')')
        .rsplit(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(ssim.abs() < 0.2, "{text}");
    let ms: f64 = text
        .split(": ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(ms > 0.0, "{text}");
    for bad in [
        ["--resolution", "10x40"],
        ["--images", "0"],
        ["--repeats", "0"],
    ] {
        let err = refused(&["bench", "metrics", bad[0], bad[1]]);
        assert!(err.contains("bench metrics"), "{bad:?}: {err}");
    }
}

#[test]
fn bench_cameras_times_a_projectors_rays_and_refuses_scenes_without_a_display() {
    let scene = repo("scenes/display_paper.json");
    let scene = scene.to_str().unwrap();
    let o = succeeds(&["bench", "cameras", scene, "--spp", "1", "--repeats", "1"]);
    let text = String::from_utf8_lossy(&o.stdout);
    // 800×600 pixels at one sample; the middle one of 41 projectors.
    assert!(
        text.starts_with("480000 rays of projector 20 (of 41), one thread: "),
        "{text}"
    );
    assert!(text.trim_end().ends_with("the same rays)"), "{text}");
    let times: Vec<f64> = text
        .split(" ns per ray")
        .filter_map(|s| s.rsplit(' ').next()?.parse().ok())
        .collect();
    assert_eq!(times.len(), 2, "{text}");
    assert!(times.iter().all(|&t| t > 0.0), "{text}");
    let err = refused(&["bench", "cameras", scene, "--projector", "41"]);
    assert!(
        err.contains("--projector must be below the display's 41"),
        "{err}"
    );
    let plain = repo("scenes/showcase.json");
    let err = refused(&["bench", "cameras", plain.to_str().unwrap()]);
    assert!(
        err.contains("showcase.json") && err.contains("no `display` block"),
        "{err}"
    );
}
