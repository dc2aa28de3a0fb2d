//! EuRoC and TUM RGB-D: the layouts whose ground truth is sampled at its own times and brought
//! to the frames'.

use std::path::Path;

use super::tests::gradient;
use super::*;
use monocle_camera::CameraModel;
use monocle_io::image_io::write_png;
use nalgebra::Vector3;

/// A 3-frame EuRoC folder of 32x24 frames, with `T_BS` a 90° turn about z and a shift, and the
/// body's ground truth at 200 Hz around the frames.
fn euroc_folder(root: &Path, sensor_extra: &str) {
    let cam = root.join("mav0/cam0");
    std::fs::create_dir_all(cam.join("data")).unwrap();
    let stamps = [
        1403636579763555584u64,
        1403636579813555456,
        1403636579863555584,
    ];
    let mut csv = String::from("#timestamp [ns],filename\n");
    for (i, s) in stamps.iter().enumerate() {
        write_png(
            &cam.join(format!("data/{s}.png")),
            &gradient(32, 24, i as u8),
        )
        .unwrap();
        csv += &format!("{s},{s}.png\n");
    }
    std::fs::write(cam.join("data.csv"), csv).unwrap();
    std::fs::write(
        cam.join("sensor.yaml"),
        format!("%YAML:1.0\nsensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n  data: [0.0, -1.0, 0.0, 0.1,\n         1.0, 0.0, 0.0, 0.2,\n         0.0, 0.0, 1.0, 0.3,\n         0.0, 0.0, 0.0, 1.0]\nrate_hz: 20\nresolution: [32, 24]\ncamera_model: pinhole\nintrinsics: [20.0, 21, 16.0, 12.0] #fu, fv, cu, cv\n{sensor_extra}"),
    )
    .unwrap();
    let gt = root.join("mav0/state_groundtruth_estimate0");
    std::fs::create_dir_all(&gt).unwrap();
    let mut rows = String::from("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n");
    for k in 0..30u64 {
        let t = 1403636579760000000 + k * 5_000_000;
        rows += &format!("{t},{},0,0,1,0,0,0\n", k as f64 * 0.01);
    }
    std::fs::write(gt.join("data.csv"), rows).unwrap();
}

#[test]
fn euroc_layout_is_read_from_its_root_mav0_or_cam0() {
    let dir = tempfile::tempdir().unwrap();
    euroc_folder(
        dir.path(),
        "distortion_model: radial-tangential\ndistortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n",
    );
    for p in [
        dir.path().to_path_buf(),
        dir.path().join("mav0"),
        dir.path().join("mav0/cam0"),
    ] {
        let ds = open_dataset(&p).unwrap();
        assert_eq!(ds.layout(), Layout::Euroc);
        assert_eq!(ds.len(), 3);
        assert_eq!(ds.timestamps()[1].as_str(), "1403636579813555456");
        // Zero coefficients are no distortion: the same camera as an image folder's.
        assert!(!ds.camera().is_distorted());
        assert_eq!(ds.camera().intrinsics().fy, 21.0);
        // Frame 0 at t0 + 3.555584 ms: the body at x = 0.01 × 3.555584 / 5, then T_BS.
        let gt = ds.ground_truth().unwrap();
        let x = 0.01 * (3_555_584.0 / 5_000_000.0);
        assert!(
            (gt[0].translation() - Vector3::new(x + 0.1, 0.2, 0.3)).norm() < 1e-9,
            "{:?}",
            gt[0]
        );
        assert!((gt[0].rotation() * Vector3::x() - Vector3::y()).norm() < 1e-12);
    }
}

#[test]
fn broken_euroc_folders_are_named_errors() {
    let cases = [
        ("camera_model: omni\n", "camera_model `omni`"),
        (
            "distortion_model: fov\ndistortion_coefficients: [0.1, 0.2]\n",
            "`fov` with 2 coefficients",
        ),
        (
            "distortion_model: equidistant\ndistortion_coefficients: [-1.0, 0, 0, 0]\n",
            "folds back",
        ),
    ];
    for (extra, needle) in cases {
        let dir = tempfile::tempdir().unwrap();
        euroc_folder(dir.path(), extra);
        if extra.starts_with("camera_model") {
            // A second camera_model key: replace the first instead.
            let p = dir.path().join("mav0/cam0/sensor.yaml");
            let t = std::fs::read_to_string(&p)
                .unwrap()
                .replace("camera_model: pinhole\n", "");
            std::fs::write(&p, t).unwrap();
        }
        let e = open_dataset(dir.path()).err().unwrap().to_string();
        assert!(e.contains(needle), "{needle}: {e}");
    }
    let dir = tempfile::tempdir().unwrap();
    euroc_folder(dir.path(), "");
    let csv = dir.path().join("mav0/cam0/data.csv");
    let mut t = std::fs::read_to_string(&csv).unwrap();
    t += "1403636579913555456,missing.png\n";
    std::fs::write(&csv, t).unwrap();
    let e = open_dataset(dir.path()).err().unwrap().to_string();
    assert!(e.contains("data.csv:5") && e.contains("missing.png"), "{e}");
    std::fs::write(&csv, "#timestamp [ns],filename\nabc,x.png\n").unwrap();
    let e = open_dataset(dir.path()).err().unwrap().to_string();
    assert!(
        e.contains("data.csv:2") && e.contains("not a timestamp"),
        "{e}"
    );
}

/// Frames before the ground truth starts are left out with a warning; a gap inside it leaves
/// the frames and drops the ground truth, with a warning.
#[test]
fn euroc_frames_outside_the_ground_truth_are_left_out() {
    let dir = tempfile::tempdir().unwrap();
    euroc_folder(dir.path(), "");
    let gt = dir.path().join("mav0/state_groundtruth_estimate0/data.csv");
    let text = std::fs::read_to_string(&gt).unwrap();
    // Drop the samples before the second frame.
    let late: String = text
        .lines()
        .filter(|l| {
            l.starts_with('#')
                || l.split(',').next().unwrap().parse::<u64>().unwrap() >= 1403636579810000000
        })
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&gt, late).unwrap();
    let ds = open_dataset(dir.path()).unwrap();
    assert_eq!(ds.len(), 2);
    assert_eq!(ds.timestamps()[0].as_str(), "1403636579813555456");
    assert_eq!(ds.ground_truth().unwrap().len(), 2);
    assert!(
        ds.warnings().join(" ").contains("left out"),
        "{:?}",
        ds.warnings()
    );
    // A gap of 40 ms around the middle frame.
    let gappy: String = text
        .lines()
        .filter(|l| {
            l.starts_with('#') || {
                let t = l.split(',').next().unwrap().parse::<u64>().unwrap();
                !(1403636579790000000..1403636579840000000).contains(&t)
            }
        })
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&gt, gappy).unwrap();
    let ds = open_dataset(dir.path()).unwrap();
    assert_eq!(ds.len(), 3);
    assert!(ds.ground_truth().is_none());
    assert!(
        ds.warnings().join(" ").contains("no ground truth"),
        "{:?}",
        ds.warnings()
    );
}

/// A 3-frame TUM RGB-D folder named after the Freiburg 1 Kinect, with ground truth at 100 Hz.
fn tum_folder(root: &Path) {
    std::fs::create_dir_all(root.join("rgb")).unwrap();
    let stamps = [
        "1305031102.175304",
        "1305031102.211214",
        "1305031102.243211",
    ];
    let mut list = String::from("# color images\n# timestamp filename\n");
    for (i, s) in stamps.iter().enumerate() {
        write_png(
            &root.join(format!("rgb/{s}.png")),
            &gradient(640, 480, i as u8),
        )
        .unwrap();
        list += &format!("{s} rgb/{s}.png\n");
    }
    std::fs::write(root.join("rgb.txt"), list).unwrap();
    let mut gt = String::from("# timestamp tx ty tz qx qy qz qw\n");
    for k in 0..12 {
        let t = 1305031102.17 + k as f64 * 0.01;
        gt += &format!("{t:.4} {} 0 0 0 0 0 1\n", k as f64 * 0.1);
    }
    std::fs::write(root.join("groundtruth.txt"), gt).unwrap();
}

/// Ground truth sampled at the camera's rate (one pose per frame at 20 Hz, 3 ms after each
/// image) is the frames' reference, as evo associates it, not a reference with gaps; a missing
/// sample among them is still a gap.
#[test]
fn tum_ground_truth_at_the_frame_rate_is_found() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("rgbd_dataset_freiburg1_xyz");
    std::fs::create_dir_all(root.join("rgb")).unwrap();
    let (mut list, mut gt) = (
        String::new(),
        String::from("# timestamp tx ty tz qx qy qz qw\n"),
    );
    for i in 0..8 {
        let s = format!("{:.6}", 1305031102.1 + 0.05 * i as f64);
        write_png(
            &root.join(format!("rgb/{s}.png")),
            &gradient(640, 480, i as u8),
        )
        .unwrap();
        list += &format!("{s} rgb/{s}.png\n");
        let t = 1305031102.1 + 0.05 * i as f64 + 0.003;
        gt += &format!("{t:.6} {} 0 0 0 0 0 1\n", 0.1 * i as f64);
    }
    std::fs::write(root.join("rgb.txt"), list).unwrap();
    std::fs::write(root.join("groundtruth.txt"), &gt).unwrap();
    let ds = open_dataset(&root).unwrap();
    let poses = ds
        .ground_truth()
        .unwrap_or_else(|| panic!("{:?}", ds.warnings()));
    assert_eq!((ds.len(), poses.len()), (8, 8));
    // Frame 0 is 3 ms before the first sample (within a fifth of the spacing); frame 1 is
    // 47 ms after sample 0 and 3 ms before sample 1: x = 0.1 * 47 / 50.
    assert_eq!(poses[0].translation().x, 0.0);
    assert!(
        (poses[1].translation().x - 0.094).abs() < 1e-9,
        "{:?}",
        poses[1]
    );
    // Two samples missing in the middle: a gap of 0.15 s, three times the spacing.
    let gappy: String = gt
        .lines()
        .enumerate()
        .filter(|(i, _)| !(4..=5).contains(i))
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    std::fs::write(root.join("groundtruth.txt"), gappy).unwrap();
    let ds = open_dataset(&root).unwrap();
    assert!(ds.ground_truth().is_none());
    assert!(
        ds.warnings().join(" ").contains("gap"),
        "{:?}",
        ds.warnings()
    );
}

#[test]
fn tum_rgbd_layout_uses_the_freiburg_calibration_or_a_k_txt() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("rgbd_dataset_freiburg1_xyz");
    tum_folder(&root);
    let ds = open_dataset(&root).unwrap();
    assert_eq!(ds.layout(), Layout::TumRgbd);
    assert_eq!(ds.len(), 3);
    assert_eq!(ds.timestamps()[1].as_str(), "1305031102.211214");
    assert_eq!(ds.camera().intrinsics().fx, 517.3);
    assert!(ds.camera().is_distorted());
    // Frame 0 at .175304 lies between the samples at .17 and .18: x = 10 × 0.005304.
    let gt = ds.ground_truth().unwrap();
    assert!(
        (gt[0].translation().x - 0.05304).abs() < 1e-6,
        "{:?}",
        gt[0]
    );
    // A K.txt beside rgb.txt overrides the published calibration.
    std::fs::write(root.join("K.txt"), "500 0 320\n0 500 240\n0 0 1\n").unwrap();
    let ds = open_dataset(&root).unwrap();
    assert_eq!(ds.camera().intrinsics().fx, 500.0);
    assert!(!ds.camera().is_distorted());
    // Bad lines of rgb.txt name the line.
    std::fs::write(root.join("rgb.txt"), "# x\n1305031102.1x rgb/a.png\n").unwrap();
    let e = open_dataset(&root).err().unwrap().to_string();
    assert!(
        e.contains("rgb.txt:2") && e.contains("not a timestamp"),
        "{e}"
    );
    std::fs::write(root.join("rgb.txt"), "1305031102.175304 rgb/none.png\n").unwrap();
    let e = open_dataset(&root).err().unwrap().to_string();
    assert!(e.contains("rgb.txt:1") && e.contains("none.png"), "{e}");
    // No K.txt and a name that says no Kinect: an error saying what to add.
    let other = dir.path().join("my_sequence");
    tum_folder(&other);
    let e = open_dataset(&other).err().unwrap().to_string();
    assert!(e.contains("no intrinsics") && e.contains("K.txt"), "{e}");
}
