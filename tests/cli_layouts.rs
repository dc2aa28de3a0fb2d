//! The same frames in every layout give the same poses, byte for byte; each layout's ground
//! truth is found and evaluated.

mod common;

use std::path::{Path, PathBuf};

use common::{have_ffmpeg, monocle, text};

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
/// layout's timestamps kept as written), and the same ATE through the layout's ground truth
/// (when the layout has one). Returns the folder of the layout.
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
    if layout == "tum-mono" {
        // The layout has no per-frame ground truth.
        assert!(!b.join("eval.json").exists());
    } else {
        let (ea, eb) = (ate(&a), ate(&b));
        assert!((ea - eb).abs() < 1e-9, "folder {ea}, {layout} {eb}");
    }
    other
}

/// The same frames as TUM mono VO (camera.txt, times.txt with ids and exposures): the same
/// poses, byte for byte, and the stamps of times.txt.
#[test]
fn tum_mono_gives_the_image_folder_poses() {
    let dir = tempfile::tempdir().unwrap();
    let mono = assert_same_poses_as_an_image_folder(dir.path(), "tum-mono", "0");
    let info = monocle(&["info", mono.to_str().unwrap(), "--quick"]);
    let (stdout, _) = text(&info);
    for needle in ["TUM mono", "camera.txt (Pinhole", "ground truth: no"] {
        assert!(stdout.contains(needle), "{needle}: {stdout}");
    }
    // A camera.txt for other frames is refused, naming both sizes.
    let camera = std::fs::read_to_string(mono.join("camera.txt")).unwrap();
    std::fs::write(
        mono.join("camera.txt"),
        camera.replacen("640 480", "1280 1024", 1),
    )
    .unwrap();
    let (_, stderr) = text(&monocle(&["info", mono.to_str().unwrap(), "--quick"]));
    assert!(
        stderr.contains("1280x1024") && stderr.contains("640x480"),
        "{stderr}"
    );
}

/// The same frames as a lossless video (FFV1, gray) with K.txt and poses.txt: the same poses
/// byte for byte and the same ATE; the clip given directly with `--camera` gives them too. A
/// file ffmpeg cannot read, and a missing ffmpeg, are clear errors.
#[test]
fn video_gives_the_image_folder_poses() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let video = assert_same_poses_as_an_image_folder(dir.path(), "video", "0.000000");
    let clip = video.join("clip.mkv");
    let k = video.join("K.txt");
    let direct = dir.path().join("direct");
    let o = monocle(&[
        "run",
        clip.to_str().unwrap(),
        "--camera",
        k.to_str().unwrap(),
        "--quiet",
        "--out",
        direct.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_eq!(
        std::fs::read_to_string(direct.join("trajectory.kitti")).unwrap(),
        std::fs::read_to_string(dir.path().join("b/trajectory.kitti")).unwrap()
    );
    let (stdout, _) = text(&monocle(&["info", video.to_str().unwrap(), "--quick"]));
    for needle in [
        "video file",
        "frames:       40",
        "calibration:  K.txt",
        "ground truth: yes",
    ] {
        assert!(stdout.contains(needle), "{needle}: {stdout}");
    }
    let bad = dir.path().join("bad.mp4");
    std::fs::write(&bad, b"not a video").unwrap();
    let o = monocle(&[
        "info",
        bad.to_str().unwrap(),
        "--camera",
        k.to_str().unwrap(),
    ]);
    let (_, stderr) = text(&o);
    assert!(!o.status.success());
    assert!(
        stderr.contains("bad.mp4") && stderr.contains("cannot read"),
        "{stderr}"
    );
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_monocle"))
        .args([
            "info",
            clip.to_str().unwrap(),
            "--camera",
            k.to_str().unwrap(),
        ])
        .env("PATH", dir.path())
        .output()
        .unwrap();
    let (_, stderr) = text(&o);
    assert!(stderr.contains("apt-get install ffmpeg"), "{stderr}");
    // Without a calibration, the error says how to give one.
    let lonely = dir.path().join("lonely/clip.mkv");
    std::fs::create_dir_all(lonely.parent().unwrap()).unwrap();
    std::fs::copy(&clip, &lonely).unwrap();
    let (_, stderr) = text(&monocle(&["info", lonely.to_str().unwrap()]));
    assert!(stderr.contains("--camera"), "{stderr}");
}

/// Another tool's calibration replaces the dataset's camera (`--camera`), and is read in
/// place of K.txt beside images/; one for other frames is refused.
#[test]
fn calibration_files_of_other_tools_give_the_camera() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("folder");
    let o = monocle(&[
        "render",
        "--frames",
        "3",
        "--width",
        "752",
        "--height",
        "480",
        folder.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let fixtures =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates/io/tests/fixtures/calibration");
    for (file, format) in [
        ("kalibr_camchain.yaml", "Kalibr camchain (cam0)"),
        ("opencv_calibrate_camera.xml", "OpenCV XML"),
        ("ros_camera_info.yaml", "ROS camera_info YAML"),
    ] {
        let path = fixtures.join(file);
        let (stdout, stderr) = text(&monocle(&[
            "info",
            folder.to_str().unwrap(),
            "--quick",
            "--camera",
            path.to_str().unwrap(),
        ]));
        assert!(stdout.contains(format), "{file}: {stdout}{stderr}");
        assert!(
            stdout.contains("radial-tangential") && stdout.contains("fx 458.654"),
            "{stdout}"
        );
    }
    // Beside images/, in place of K.txt.
    std::fs::remove_file(folder.join("K.txt")).unwrap();
    std::fs::copy(
        fixtures.join("opencv_calibrate_camera.yaml"),
        folder.join("calibration.yaml"),
    )
    .unwrap();
    let (stdout, stderr) = text(&monocle(&["info", folder.to_str().unwrap(), "--quick"]));
    assert!(
        stdout.contains("calibration.yaml (OpenCV YAML)"),
        "{stdout}{stderr}"
    );
    // For another size: refused, naming both.
    let fisheye = fixtures.join("opencv_fisheye.yaml");
    let (_, stderr) = text(&monocle(&[
        "info",
        folder.to_str().unwrap(),
        "--camera",
        fisheye.to_str().unwrap(),
    ]));
    assert!(
        stderr.contains("848x800") && stderr.contains("752x480"),
        "{stderr}"
    );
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

/// A mask beside the frames is read (info says so) and used; `--mask` replaces it; one of
/// another size is refused before the first frame.
#[test]
fn a_mask_is_read_beside_the_frames_or_given() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("folder");
    let o = monocle(&["render", "--frames", "20", folder.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o).1);
    let mask = image::GrayImage::from_fn(640, 480, |x, _| {
        image::Luma([if x < 160 { 0 } else { 255 }])
    });
    monocle_io::image_io::write_png(&folder.join("mask.png"), &mask).unwrap();
    let (stdout, stderr) = text(&monocle(&["info", folder.to_str().unwrap(), "--quick"]));
    assert!(
        stdout.contains("mask:         yes (75.0 % of the image used)"),
        "{stdout}{stderr}"
    );
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let masked = run(&folder, &a);
    std::fs::remove_file(folder.join("mask.png")).unwrap();
    assert_ne!(masked, run(&folder, &b), "the mask changes what is tracked");
    let small = dir.path().join("small.png");
    monocle_io::image_io::write_png(&small, &image::GrayImage::new(64, 64)).unwrap();
    let o = monocle(&[
        "run",
        folder.to_str().unwrap(),
        "--mask",
        small.to_str().unwrap(),
        "--out",
        dir.path().join("c").to_str().unwrap(),
    ]);
    let (_, stderr) = text(&o);
    assert!(!o.status.success());
    assert!(
        stderr.contains("small.png") && stderr.contains("64x64") && stderr.contains("640x480"),
        "{stderr}"
    );
}

/// The same frames as a ROS 1 bag and as a ROS 2 (MCAP) bag, sensor_msgs/Image mono8 with a
/// zero-distortion CameraInfo: the same poses byte for byte, the same ATE, the header stamps
/// kept to the nanosecond; `info` lists the topics with their types and counts.
#[test]
fn ros_bags_give_the_image_folder_poses() {
    let dir = tempfile::tempdir().unwrap();
    for (layout, kind, image_type) in [
        ("ros1", "ROS 1 bag", "sensor_msgs/Image"),
        ("ros2", "ROS 2 bag", "sensor_msgs/msg/Image"),
    ] {
        let sub = dir.path().join(layout);
        let bag = assert_same_poses_as_an_image_folder(&sub, layout, "1403636579.763555584");
        let (stdout, _) = text(&monocle(&["info", bag.to_str().unwrap(), "--quick"]));
        for needle in [
            kind,
            "frames:       40",
            "/camera/image_raw",
            image_type,
            "calibration:  sensor_msgs/CameraInfo on /camera/camera_info",
            "ground truth: yes",
        ] {
            assert!(stdout.contains(needle), "{needle}: {stdout}");
        }
        let (_, stderr) = text(&monocle(&[
            "info",
            bag.to_str().unwrap(),
            "--topic",
            "/camera/camera_info",
        ]));
        assert!(stderr.contains("not sensor_msgs/Image"), "{stderr}");
    }
    // --topic on something that is not a bag.
    let folder = dir.path().join("ros1/folder");
    let (_, stderr) = text(&monocle(&[
        "info",
        folder.to_str().unwrap(),
        "--topic",
        "/x",
    ]));
    assert!(stderr.contains("not a bag"), "{stderr}");
}
