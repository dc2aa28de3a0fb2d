//! The 3D view of `report.html` in headless Chromium: the page loads without a script error,
//! the canvas draws the trajectory and the camera, and the frame slider (`#frame=N`) moves the
//! camera marker. Skipped without Chromium, except under CI (whose `.ci/run` installs it).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{monocle, text};

/// A Chromium binary on PATH.
fn chromium() -> Option<PathBuf> {
    let found = ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            std::env::var_os("PATH").and_then(|paths| {
                std::env::split_paths(&paths)
                    .map(|d| d.join(name))
                    .find(|p| p.is_file())
            })
        });
    if found.is_none() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have Chromium (.ci/run installs it)"
        );
        eprintln!("skipped: no chromium on PATH");
    }
    found
}

/// Runs headless Chromium on `url` with `args`; its stdout and stderr.
fn headless(browser: &Path, url: &str, args: &[&str]) -> (String, String) {
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            // Containers give /dev/shm a few megabytes; Chromium then uses /tmp.
            "--disable-dev-shm-usage",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1000,800",
        ])
        .args(args)
        .arg(url)
        .output()
        .expect("chromium runs");
    assert!(out.status.success(), "chromium failed: {}", text(&out).1);
    text(&out)
}

/// Pixels close to `rgb`, and their centroid.
fn pixels_near(png: &Path, rgb: [u8; 3]) -> (usize, [f64; 2]) {
    let image = image::open(png).expect("a screenshot").to_rgb8();
    let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
    for (x, y, p) in image.enumerate_pixels() {
        let close = (0..3).all(|k| (i32::from(p[k]) - i32::from(rgb[k])).abs() <= 30);
        if close {
            n += 1;
            sx += f64::from(x);
            sy += f64::from(y);
        }
    }
    (n, [sx / n.max(1) as f64, sy / n.max(1) as f64])
}

#[test]
fn the_reports_3d_view_draws_and_its_slider_moves_the_camera() {
    let Some(browser) = chromium() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let out = dir.path().join("run");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let rendered = monocle(&[
        "render",
        "--frames",
        "60",
        "--width",
        "320",
        "--height",
        "240",
        &s(&seq),
    ]);
    assert!(rendered.status.success(), "{}", text(&rendered).1);
    let run = monocle(&["run", &s(&seq), "--quiet", "--out", &s(&out)]);
    assert!(run.status.success(), "{}", text(&run).1);
    let report = out.join("report.html");
    let page = std::fs::read_to_string(&report).unwrap();
    assert!(page.contains("id=\"view3d\"") && !page.contains("http"));
    let url = |frame: usize| format!("file://{}#frame={frame}", report.display());

    let (dom, log) = headless(&browser, &url(0), &["--dump-dom"]);
    assert!(
        dom.contains("data-status=\"ok\""),
        "the view did not draw:\n{log}"
    );
    // Chromium logs the page's console messages and uncaught exceptions on stderr.
    assert!(
        !log.contains("Uncaught") && !log.contains(":ERROR:CONSOLE"),
        "script errors:\n{log}"
    );

    let shots: Vec<PathBuf> = [0, 59]
        .iter()
        .map(|&f| {
            let png = dir.path().join(format!("frame{f}.png"));
            headless(
                &browser,
                &url(f),
                &[&format!("--screenshot={}", png.display())],
            );
            png
        })
        .collect();
    let blue = [29, 95, 209];
    let red = [214, 40, 40];
    let (blue0, at0) = pixels_near(&shots[0], blue);
    let (blue1, at1) = pixels_near(&shots[1], blue);
    let (red1, _) = pixels_near(&shots[1], red);
    assert!(
        blue0 > 30 && blue1 > 30,
        "no camera marker: {blue0}, {blue1} pixels"
    );
    assert!(red1 > 100, "no trajectory: {red1} red pixels");
    let moved = (at0[0] - at1[0]).hypot(at0[1] - at1[1]);
    assert!(
        moved > 10.0,
        "the slider did not move the camera: {moved:.1} px"
    );
}
