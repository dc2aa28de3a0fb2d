//! The same frames in every layout give the same poses, byte for byte; each layout's ground
//! truth is found and evaluated.

mod common;

use std::path::Path;

use common::{monocle, text};

fn run(dataset: &Path, out: &Path) -> (String, String) {
    let o = monocle(&[
        "run",
        dataset.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stderr}");
    (
        stdout,
        std::fs::read_to_string(out.join("trajectory.kitti")).unwrap(),
    )
}

fn ate(out: &Path) -> f64 {
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eval.json")).unwrap()).unwrap();
    e["ate"]["rmse"].as_f64().unwrap()
}

/// A rendered sequence as an image folder and as EuRoC (with a non-identity T_BS): the same
/// poses byte for byte, nanosecond timestamps kept, and the same ATE through T_BS.
#[test]
fn euroc_gives_the_image_folder_poses() {
    let dir = tempfile::tempdir().unwrap();
    let (folder, euroc) = (dir.path().join("folder"), dir.path().join("euroc"));
    for (layout, path) in [("folder", &folder), ("euroc", &euroc)] {
        let o = monocle(&[
            "render",
            "--frames",
            "40",
            "--layout",
            layout,
            path.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o).1);
    }
    let info = monocle(&["info", euroc.to_str().unwrap(), "--quick"]);
    let (stdout, _) = text(&info);
    assert!(
        stdout.contains("EuRoC") && stdout.contains("ground truth"),
        "{stdout}"
    );
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let (_, poses_folder) = run(&folder, &a);
    let (_, poses_euroc) = run(&euroc, &b);
    assert_eq!(poses_folder, poses_euroc);
    let first = std::fs::read_to_string(b.join("trajectory.tum")).unwrap();
    assert!(
        first.starts_with("1403636579763555584 "),
        "{}",
        &first[..40]
    );
    let (ea, eb) = (ate(&a), ate(&b));
    assert!((ea - eb).abs() < 1e-9, "folder {ea}, EuRoC {eb}");
}

/// The same frames as TUM RGB-D (K.txt beside rgb.txt): the same poses, byte for byte, the
/// ground truth associated by time, and the same ATE.
#[test]
fn tum_rgbd_gives_the_image_folder_poses() {
    let dir = tempfile::tempdir().unwrap();
    let (folder, tum) = (dir.path().join("folder"), dir.path().join("tum"));
    for (layout, path) in [("folder", &folder), ("tum-rgbd", &tum)] {
        let o = monocle(&[
            "render",
            "--frames",
            "40",
            "--layout",
            layout,
            path.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o).1);
    }
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let (_, poses_folder) = run(&folder, &a);
    let (_, poses_tum) = run(&tum, &b);
    assert_eq!(poses_folder, poses_tum);
    let first = std::fs::read_to_string(b.join("trajectory.tum")).unwrap();
    assert!(first.starts_with("1305031102.000000 "), "{}", &first[..40]);
    let (ea, eb) = (ate(&a), ate(&b));
    assert!((ea - eb).abs() < 1e-9, "folder {ea}, TUM {eb}");
    // Without K.txt and without a freiburg name: a clear error.
    std::fs::remove_file(tum.join("K.txt")).unwrap();
    let o = monocle(&[
        "run",
        tum.to_str().unwrap(),
        "--out",
        dir.path().join("c").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).1.contains("no intrinsics"), "{}", text(&o).1);
}
