//! `monocle calibrate` on rendered checkerboard views: the camera it writes is the one the
//! views were rendered with, and it is read back by `--camera`; frames without a board are a
//! clear error.

mod common;

use common::{monocle, text};

fn intrinsics(k_txt: &str) -> Vec<f64> {
    let v: Vec<f64> = k_txt
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    vec![v[0], v[4], v[2], v[5]]
}

#[test]
fn calibrate_recovers_the_rendered_camera_and_writes_an_image_folders_files() {
    let dir = tempfile::tempdir().unwrap();
    let (views, out) = (dir.path().join("views"), dir.path().join("cal"));
    let o = monocle(&[
        "render",
        "--board",
        "9x6",
        "--square",
        "0.04",
        "--camera",
        "radial-tangential",
        "--frames",
        "14",
        "--noise",
        "2",
        views.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let o = monocle(&[
        "calibrate",
        views.to_str().unwrap(),
        "--board",
        "9x6",
        "--square",
        "0.04",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stdout.contains("RMS reprojection error") && stdout.contains("00013.png"),
        "{stdout}"
    );
    let truth = intrinsics(&std::fs::read_to_string(views.join("truth/K.txt")).unwrap());
    let got = intrinsics(&std::fs::read_to_string(out.join("K.txt")).unwrap());
    for (a, b) in got.iter().zip(&truth) {
        assert!((a - b).abs() < 1e-3 * truth[0], "{got:?} vs {truth:?}");
    }
    for f in ["camera.toml", "views.csv", "coverage.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // The camera.toml is a camera monocle reads.
    let (stdout, stderr) = text(&monocle(&[
        "info",
        views.to_str().unwrap(),
        "--camera",
        out.join("camera.toml").to_str().unwrap(),
        "--quick",
    ]));
    assert!(stdout.contains("radial-tangential"), "{stdout}{stderr}");
    // A board of another size is not in these views.
    let o = monocle(&[
        "calibrate",
        views.to_str().unwrap(),
        "--board",
        "7x5",
        "--square",
        "0.04",
        "--out",
        dir.path().join("none").to_str().unwrap(),
    ]);
    let (_, stderr) = text(&o);
    assert!(
        !o.status.success() && stderr.contains("views with the whole board"),
        "{stderr}"
    );
    let o = monocle(&[
        "calibrate",
        views.to_str().unwrap(),
        "--board",
        "9",
        "--square",
        "0.04",
        "--out",
        "x",
    ]);
    assert!(text(&o).1.contains("COLSxROWS"));
}
