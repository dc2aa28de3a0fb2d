//! The same frames in every layout give the same poses, byte for byte; each layout's ground
//! truth is found and evaluated.

mod common;

use std::path::{Path, PathBuf};

use common::{monocle, text};

/// Runs on `dataset` into `out`; the trajectory in KITTI form.
fn run(dataset: &Path, out: &Path) -> String {
    let o = monocle(&[
        "run",
        dataset.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    std::fs::read_to_string(out.join("trajectory.kitti")).unwrap()
}

fn ate(out: &Path) -> f64 {
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eval.json")).unwrap()).unwrap();
    e["ate"]["rmse"].as_f64().unwrap()
}

/// Renders the same 40 frames as an image folder and as `layout` into `dir`, runs both, and
/// checks: the same poses byte for byte, `trajectory.tum` starting with `first_stamp` (the
/// layout's timestamps kept as written), and the same ATE through the layout's ground truth.
/// Returns the folder of the layout.
fn assert_same_poses_as_an_image_folder(dir: &Path, layout: &str, first_stamp: &str) -> PathBuf {
    let (folder, other) = (dir.join("folder"), dir.join(layout));
    for (name, path) in [("folder", &folder), (layout, &other)] {
        let o = monocle(&[
            "render",
            "--frames",
            "40",
            "--layout",
            name,
            path.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o).1);
    }
    let (a, b) = (dir.join("a"), dir.join("b"));
    assert_eq!(run(&folder, &a), run(&other, &b));
    let first = std::fs::read_to_string(b.join("trajectory.tum")).unwrap();
    assert!(
        first.starts_with(&format!("{first_stamp} ")),
        "{}",
        &first[..40]
    );
    let (ea, eb) = (ate(&a), ate(&b));
    assert!((ea - eb).abs() < 1e-9, "folder {ea}, {layout} {eb}");
    other
}

/// A rendered sequence as an image folder and as EuRoC (with a non-identity T_BS): the same
/// poses byte for byte, nanosecond timestamps kept, and the same ATE through T_BS.
#[test]
fn euroc_gives_the_image_folder_poses() {
    let dir = tempfile::tempdir().unwrap();
    let euroc = assert_same_poses_as_an_image_folder(dir.path(), "euroc", "1403636579763555584");
    let info = monocle(&["info", euroc.to_str().unwrap(), "--quick"]);
    let (stdout, _) = text(&info);
    assert!(
        stdout.contains("EuRoC") && stdout.contains("ground truth"),
        "{stdout}"
    );
}

/// The same frames as TUM RGB-D (K.txt beside rgb.txt): the same poses, byte for byte, the
/// ground truth associated by time, and the same ATE.
#[test]
fn tum_rgbd_gives_the_image_folder_poses() {
    let dir = tempfile::tempdir().unwrap();
    let tum = assert_same_poses_as_an_image_folder(dir.path(), "tum-rgbd", "1305031102.000000");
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
