//! `parallax viewer` in a real browser: Debian's Chromium, headless, on its software WebGL2
//! (SwiftShader). Screenshots of the page's perceived image against `parallax simulate` at a
//! training viewer, between two viewers and off the viewer line, at the first and the last
//! saved iteration; the page's MSE of a training view against the exact one; and a page whose
//! report is bad or missing, or whose images are gone, showing an error instead of a canvas.
//! Skipped, saying so, where Chromium is not installed; `.ci/run` installs it.

mod common;

use common::{parallax, repo, succeeds};
use std::path::{Path, PathBuf};
use std::process::Command;

fn chromium() -> Option<PathBuf> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists())
}

/// Loads `page?query` in headless Chromium (window `w`×`h`, virtual time so that the page's
/// scripts finish first); its DOM after the page settled, and a screenshot at `shot`.
fn load(browser: &Path, page: &Path, query: &str, shot: &Path, (w, h): (u32, u32)) -> String {
    let url = format!("file://{}?{query}", page.display());
    let o = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--force-device-scale-factor=1",
            "--hide-scrollbars",
            "--virtual-time-budget=60000",
        ])
        .arg(format!("--window-size={w},{h}"))
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .expect("run chromium");
    assert!(
        o.status.success(),
        "{url}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn title(dom: &str) -> &str {
    let start = dom.find("<title>").map_or(0, |i| i + 7);
    let end = dom[start..].find("</title>").map_or(start, |i| start + i);
    &dom[start..end]
}

fn rgb8(path: &Path) -> image::RgbImage {
    image::open(path).expect("read PNG").to_rgb8()
}

/// PSNR (dB) of the top-left `w`×`h` of `shot` against `reference`.
fn psnr(shot: &image::RgbImage, reference: &image::RgbImage) -> f64 {
    let (w, h) = reference.dimensions();
    let mut se = 0.0;
    for y in 0..h {
        for x in 0..w {
            let (a, b) = (shot.get_pixel(x, y), reference.get_pixel(x, y));
            for c in 0..3 {
                let d = a[c] as f64 - b[c] as f64;
                se += d * d;
            }
        }
    }
    let mse = se / (3 * w * h) as f64;
    10.0 * (255.0f64 * 255.0 / mse.max(1e-12)).log10()
}

/// The mean over channels of the page's "MSE r / g / b (R / G / B), mean m".
fn page_mse(dom: &str) -> f64 {
    let at = dom.find(", mean ").expect("the page shows the view's MSE") + 7;
    let text: String = dom[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || ".e-+".contains(*c))
        .collect();
    text.parse().expect("a number")
}

#[test]
fn the_page_shows_what_simulate_computes() {
    let Some(browser) = chromium() else {
        eprintln!("skipped: no chromium (apt install chromium; .ci/run does)");
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let scene = repo("scenes/display_paper.json");
    let (w, h) = (100u32, 75u32);
    succeeds(&[
        "display",
        scene.to_str().unwrap(),
        "-o",
        run.to_str().unwrap(),
        "--resolution",
        &format!("{w}x{h}"),
        "--spp",
        "2",
        "--iterations",
        "5",
        "-q",
    ]);
    succeeds(&["viewer", run.to_str().unwrap(), "-q"]);
    let page = run.join("viewer.html");
    assert!(page.exists() && run.join("viewer_files/projectors_005.js").exists());

    // Viewers run from x = -500 to 500 at z = 400, every 10 units: 50 is (0, 0, 400).
    let cases = [
        ("0,0,400", "training viewer 50: MSE"),
        ("5,0,400", "between training viewers"),
        ("30,20,300", "Off the viewer line"),
    ];
    for iteration in [0, 5] {
        for (viewer, note) in cases {
            let shot = tmp.path().join(format!("shot_{iteration}_{viewer}.png"));
            let dom = load(
                &browser,
                &page,
                &format!("viewer={viewer}&iteration={iteration}"),
                &shot,
                (400, 300),
            );
            assert_eq!(title(&dom), "ready", "{viewer} at {iteration}: {dom}");
            assert!(dom.contains(note), "{viewer}: {dom}");
            let reference = tmp.path().join(format!("sim_{iteration}_{viewer}.png"));
            succeeds(&[
                "simulate",
                run.to_str().unwrap(),
                "--viewer",
                viewer,
                "--iteration",
                &iteration.to_string(),
                "-o",
                reference.to_str().unwrap(),
                "-q",
            ]);
            let db = psnr(&rgb8(&shot), &rgb8(&reference));
            assert!(db >= 40.0, "{viewer} at iteration {iteration}: {db:.1} dB");
            if viewer == "0,0,400" {
                // The page's MSE (from half-float images, in f32) against the exact one.
                let exact = exact_mse(&run, iteration, 50);
                let shown = page_mse(&dom);
                assert!(
                    (shown - exact).abs() <= 2e-3 * exact,
                    "page {shown}, exact {exact}"
                );
            }
        }
    }

    // A page that cannot show the run says why, in place of the canvas.
    let html = std::fs::read_to_string(&page).unwrap();
    let start = html
        .find(r#"<script type="application/json" id="report">"#)
        .unwrap()
        + 44;
    let end = start + html[start..].find("</script>").unwrap();
    let broken = [
        (
            "bad",
            format!("{}{{\"display\": 3{}", &html[..start], &html[end..]),
        ),
        (
            "truncated",
            format!("{}{{\"display\": {}", &html[..start], &html[end..]),
        ),
        ("missing", format!("{}{}", &html[..start], &html[end..])),
    ];
    let expected = [
        "report.json has no \"display\"",
        "report.json is not valid JSON",
        "the page holds no report.json",
    ];
    for ((name, text), message) in broken.iter().zip(expected) {
        let bad = run.join(format!("{name}.html"));
        std::fs::write(&bad, text).unwrap();
        let dom = load(&browser, &bad, "", &tmp.path().join("bad.png"), (400, 300));
        assert_eq!(title(&dom), "error", "{name}");
        assert!(dom.contains(message), "{name}: {dom}");
    }
    std::fs::remove_file(run.join("viewer_files/projectors_000.js")).unwrap();
    let dom = load(
        &browser,
        &page,
        "iteration=0",
        &tmp.path().join("gone.png"),
        (400, 300),
    );
    assert_eq!(title(&dom), "error");
    assert!(
        dom.contains("cannot load viewer_files/projectors_000.js"),
        "{dom}"
    );
}

/// The MSE (mean over channels) of what `simulate` computes for training viewer `k` at
/// `iteration` against its ground truth.
fn exact_mse(run: &Path, iteration: u32, k: usize) -> f64 {
    use parallax::display::perceive::perceive;
    use parallax::display::report::Report;
    let report = Report::read(run).unwrap();
    let d = report.display.to_display().unwrap();
    let files = &report.files.projectors[&iteration.to_string()];
    let films = report.load_films(run, files).unwrap();
    let gt = report
        .load_films(run, std::slice::from_ref(&report.files.gt[k]))
        .unwrap();
    let seen = perceive(&d, &films, d.viewers[k]).unwrap();
    let se: f64 = seen
        .pixels
        .iter()
        .zip(&gt[0].pixels)
        .map(|(a, b)| (*a - *b).as_dvec3().length_squared())
        .sum();
    se / (3 * seen.pixels.len()) as f64
}

#[test]
fn the_viewer_command_refuses_a_folder_without_a_run() {
    let tmp = tempfile::tempdir().unwrap();
    let o = parallax(&["viewer", tmp.path().to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("report.json") && !err.contains("panicked"),
        "{err}"
    );
    assert!(!tmp.path().join("viewer.html").exists());
}
