use std::path::Path;
use std::sync::Arc;

use image::GrayImage;

use super::*;
use crate::image_io::write_png;
use monocle_camera::CameraModel;
use nalgebra::Vector3;

fn gradient(w: u32, h: u32, seed: u8) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| image::Luma([(x * 7 + y * 3) as u8 ^ seed]))
}

/// A 4-frame image folder of 32x24 frames with K, poses and times.
fn image_folder(root: &Path, k: &str) {
    std::fs::create_dir_all(root.join("images")).unwrap();
    for i in 0..4 {
        write_png(
            &root.join(format!("images/{i:06}.png")),
            &gradient(32, 24, i as u8),
        )
        .unwrap();
    }
    std::fs::write(root.join("K.txt"), k).unwrap();
    let pose = "1 0 0 0 0 1 0 0 0 0 1 0\n";
    std::fs::write(root.join("poses.txt"), pose.repeat(4)).unwrap();
    std::fs::write(root.join("times.txt"), "0.0\n0.1\n0.2\n0.3\n").unwrap();
}

#[test]
fn image_folder_is_detected_and_read() {
    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), "20 0 16\n0 21 12\n0 0 1\n");
    let ds = open_dataset(dir.path()).unwrap();
    assert_eq!(ds.layout(), Layout::ImageFolder);
    assert_eq!(ds.len(), 4);
    assert_eq!((ds.camera().width(), ds.camera().height()), (32, 24));
    assert_eq!(ds.timestamps()[2].as_str(), "0.2");
    assert!(ds.has_timestamps());
    assert_eq!(ds.ground_truth().unwrap().len(), 4);
    let f = ds.frame(3).unwrap();
    assert_eq!(f.image, gradient(32, 24, 3));
    assert!(matches!(ds.frame(4), Err(IoError::FrameIndex { .. })));
}

#[test]
fn comma_separated_k_is_the_vamr_layout() {
    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), "20,0,16\n0,21,12\n0,0,1\n");
    assert_eq!(
        open_dataset(dir.path()).unwrap().layout(),
        Layout::VamrParking
    );
}

#[test]
fn prefetch_yields_every_frame_in_order() {
    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), "20 0 16\n0 21 12\n0 0 1\n");
    let ds: Arc<dyn Dataset> = Arc::from(open_dataset(dir.path()).unwrap());
    let idx: Vec<usize> = prefetch(ds.clone(), 1..10, 2)
        .map(|f| f.unwrap().index)
        .collect();
    assert_eq!(idx, vec![1, 2, 3]);
    let seq: Vec<usize> = frames(ds.as_ref(), 0..2)
        .map(|f| f.unwrap().index)
        .collect();
    assert_eq!(seq, vec![0, 1]);
    // Dropping a prefetcher early does not hang.
    let mut p = prefetch(ds, 0..4, 1);
    assert!(p.next().is_some());
    drop(p);
}

fn error_of(root: &Path) -> String {
    match open_dataset(root) {
        Ok(ds) => (0..ds.len())
            .find_map(|i| ds.frame(i).err())
            .map(|e| e.to_string())
            .unwrap_or_else(|| panic!("no error for {}", root.display())),
        Err(e) => e.to_string(),
    }
}

#[test]
fn corrupt_inputs_are_named_errors() {
    let k = "20 0 16\n0 21 12\n0 0 1\n";

    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), k);
    std::fs::remove_file(dir.path().join("K.txt")).unwrap();
    let e = error_of(dir.path());
    assert!(e.contains("K.txt") && e.contains("missing"), "{e}");

    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), k);
    std::fs::write(
        dir.path().join("poses.txt"),
        "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n",
    )
    .unwrap();
    let e = error_of(dir.path());
    assert!(e.contains("poses.txt:2") && e.contains("found 11"), "{e}");

    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), k);
    let png = dir.path().join("images/000002.png");
    let bytes = std::fs::read(&png).unwrap();
    std::fs::write(&png, &bytes[..bytes.len() / 2]).unwrap();
    let e = error_of(dir.path());
    assert!(e.contains("000002.png"), "{e}");

    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), k);
    std::fs::write(dir.path().join("images/000001.png"), b"not an image").unwrap();
    let e = error_of(dir.path());
    assert!(
        e.contains("000001.png") && e.contains("not a readable image"),
        "{e}"
    );

    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), k);
    write_png(&dir.path().join("images/000003.png"), &gradient(30, 24, 0)).unwrap();
    let e = error_of(dir.path());
    assert!(e.contains("000003.png") && e.contains("30x24"), "{e}");

    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), k);
    std::fs::write(dir.path().join("times.txt"), "0\n1\n").unwrap();
    let e = error_of(dir.path());
    assert!(
        e.contains("times.txt") && e.contains("2 timestamps for 4 frames"),
        "{e}"
    );

    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("images")).unwrap();
    std::fs::write(dir.path().join("K.txt"), k).unwrap();
    let e = error_of(dir.path());
    assert!(e.contains("no images"), "{e}");

    let e = error_of(&dir.path().join("nope"));
    assert!(e.contains("no such"), "{e}");
}

/// A frame that is there but cannot be read is an error naming it: never a frame decoded with
/// grey where its data was, never a frame left out (which renumbers the frames after it).
#[test]
fn frames_that_cannot_be_read_are_never_dropped_or_filled_in() {
    let k = "20 0 16\n0 21 12\n0 0 1\n";
    // A truncated JPEG: the decoder would fill the rest in without a word.
    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), k);
    let mut jpeg = Vec::new();
    gradient(32, 24, 7)
        .write_to(
            &mut std::io::Cursor::new(&mut jpeg),
            image::ImageFormat::Jpeg,
        )
        .unwrap();
    for i in 0..4 {
        std::fs::remove_file(dir.path().join(format!("images/{i:06}.png"))).unwrap();
        std::fs::write(dir.path().join(format!("images/{i:06}.jpg")), &jpeg).unwrap();
    }
    let ds = open_dataset(dir.path()).unwrap();
    assert!(
        (0..ds.len()).all(|i| ds.frame(i).is_ok()),
        "whole JPEGs decode"
    );
    std::fs::write(
        dir.path().join("images/000002.jpg"),
        &jpeg[..jpeg.len() - 40],
    )
    .unwrap();
    let e = error_of(dir.path());
    assert!(e.contains("000002.jpg") && e.contains("cut short"), "{e}");

    // A broken link among the frames.
    #[cfg(unix)]
    {
        let dir = tempfile::tempdir().unwrap();
        image_folder(dir.path(), k);
        let frame = dir.path().join("images/000001.png");
        std::fs::remove_file(&frame).unwrap();
        std::os::unix::fs::symlink(dir.path().join("gone.png"), &frame).unwrap();
        let e = error_of(dir.path());
        assert!(
            e.contains("000001.png") && e.contains("does not exist"),
            "{e}"
        );
    }

    // An images/ folder that can be listed but not looked into (r without x): its frames
    // are not "no images". Root reads it anyway, so it is checked only where it bites.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        let dir = tempfile::tempdir().unwrap();
        image_folder(dir.path(), k);
        let images = dir.path().join("images");
        std::fs::set_permissions(&images, std::fs::Permissions::from_mode(0o444)).unwrap();
        let privileged = std::fs::metadata(images.join("000000.png")).is_ok();
        let e = (!privileged).then(|| error_of(dir.path()));
        std::fs::set_permissions(&images, std::fs::Permissions::from_mode(0o755)).unwrap();
        if let Some(e) = e {
            assert!(!e.contains("no images") && e.contains("000000.png"), "{e}");
        }
    }
}

#[test]
fn kitti_layout_reads_calib_times_and_official_poses() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("sequences/06");
    std::fs::create_dir_all(seq.join("image_0")).unwrap();
    std::fs::create_dir_all(dir.path().join("poses")).unwrap();
    for i in 0..3 {
        write_png(
            &seq.join(format!("image_0/{i:06}.png")),
            &gradient(1241, 376, 0),
        )
        .unwrap();
    }
    std::fs::write(
        seq.join("calib.txt"),
        "P0: 7.070912e+02 0 6.018873e+02 0 0 7.070912e+02 1.831104e+02 0 0 0 1 0\nP1: 7.070912e+02 0 6.018873e+02 -3.798145e+02 0 7.070912e+02 1.831104e+02 0 0 0 1 0\n",
    )
    .unwrap();
    std::fs::write(seq.join("times.txt"), "0.0\n1.0e-01\n2.0e-01\n").unwrap();
    std::fs::write(
        dir.path().join("poses/06.txt"),
        "1 0 0 0 0 1 0 0 0 0 1 0\n".repeat(3),
    )
    .unwrap();
    let ds = open_dataset(&seq).unwrap();
    assert_eq!(ds.layout(), Layout::Kitti);
    assert_eq!(ds.camera().intrinsics().fx, 707.0912);
    assert_eq!(ds.ground_truth().unwrap().len(), 3);
    let e = open_dataset(dir.path()).err().unwrap().to_string();
    assert!(e.contains("KITTI root"), "{e}");
}

#[test]
fn malaga_layout_uses_left_images_and_file_timestamps() {
    let dir = tempfile::tempdir().unwrap();
    let imgs = dir
        .path()
        .join("malaga-urban-dataset-extract-07_rectified_800x600_Images");
    std::fs::create_dir_all(&imgs).unwrap();
    for (i, t) in ["1261229981.580023", "1261229981.630046"]
        .iter()
        .enumerate()
    {
        for side in ["left", "right"] {
            let rgb = image::RgbImage::from_pixel(800, 600, image::Rgb([10 * i as u8, 100, 200]));
            rgb.save(imgs.join(format!("img_CAMERA1_{t}_{side}.jpg")))
                .unwrap();
        }
    }
    let ds = open_dataset(dir.path()).unwrap();
    assert_eq!(ds.layout(), Layout::Malaga);
    assert_eq!(ds.len(), 2);
    assert_eq!(ds.timestamps()[1].as_str(), "1261229981.630046");
    assert!(ds.ground_truth().is_none());
    assert_eq!(ds.frame(0).unwrap().image.dimensions(), (800, 600));
    assert_eq!(open_dataset(&imgs).unwrap().len(), 2);
}

#[test]
fn frames_are_in_natural_order_and_hidden_files_are_not_frames() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir_all(root.join("images")).unwrap();
    // Unpadded names: 10.png must come after 9.png, not third.
    for i in 0..12u8 {
        write_png(&root.join(format!("images/{i}.png")), &gradient(32, 24, i)).unwrap();
    }
    std::fs::write(root.join("images/._3.png"), b"resource fork").unwrap();
    std::fs::write(root.join("K.txt"), "20 0 16\n0 21 12\n0 0 1\n").unwrap();
    let ds = open_dataset(root).unwrap();
    assert_eq!(ds.len(), 12);
    for i in 0..12u8 {
        assert_eq!(
            ds.frame(i as usize).unwrap().image,
            gradient(32, 24, i),
            "frame {i}"
        );
    }
}

#[test]
fn natural_order_compares_numbers_as_numbers() {
    use std::cmp::Ordering::*;
    assert_eq!(natural_cmp("img_2.png", "img_10.png"), Less);
    assert_eq!(natural_cmp("10.png", "9.png"), Greater);
    assert_eq!(natural_cmp("000010.png", "000009.png"), Greater);
    assert_eq!(natural_cmp("a1b2", "a1b10"), Less);
    assert_eq!(natural_cmp("7.png", "007.png"), Less);
    assert_eq!(natural_cmp("007a", "7b"), Less);
    assert_eq!(natural_cmp("x.png", "x.png"), Equal);
    assert_eq!(natural_cmp("x", "x1"), Less);
}

#[test]
fn a_byte_order_mark_is_ignored_and_timestamps_must_increase() {
    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), "\u{feff}20 0 16\n0 21 12\n0 0 1\n");
    let ds = open_dataset(dir.path()).unwrap();
    assert_eq!(ds.camera().intrinsics().fx, 20.0);
    std::fs::write(dir.path().join("times.txt"), "0.0\n0.2\n0.1\n0.3\n").unwrap();
    let e = open_dataset(dir.path()).err().unwrap().to_string();
    assert!(
        e.contains("times.txt:3") && e.contains("must increase"),
        "{e}"
    );
}

/// Nanosecond stamps one apart, which an f64 cannot tell apart, are kept exactly and in order.
#[test]
fn nanosecond_timestamps_are_kept_exactly() {
    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), "20 0 16\n0 21 12\n0 0 1\n");
    let stamps =
        "1403636579763555584\n1403636579763555585\n1.403636579763555586e18\n1403636579813555456\n";
    std::fs::write(dir.path().join("times.txt"), stamps).unwrap();
    let ds = open_dataset(dir.path()).unwrap();
    let texts: Vec<&str> = ds.timestamps().iter().map(|t| t.as_str()).collect();
    assert_eq!(texts, stamps.lines().collect::<Vec<_>>());
    assert_eq!(
        ds.frame(1).unwrap().timestamp.as_str(),
        "1403636579763555585"
    );
    std::fs::write(
        dir.path().join("times.txt"),
        "1403636579763555584\n1403636579763555585\n1403636579763555585\n1403636579813555456\n",
    )
    .unwrap();
    let e = open_dataset(dir.path()).err().unwrap().to_string();
    assert!(
        e.contains("times.txt:3") && e.contains("1403636579763555585 follows 1403636579763555585"),
        "{e}"
    );
}

/// Unpadded frame numbers are taken in numeric order with a warning; `.pgm` frames are read
/// beside `.png` ones (with a warning that formats mix); other files are left out with a
/// warning; macOS resource forks are not frames.
#[test]
fn frame_listing_warns_about_widths_formats_and_left_out_files() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir_all(root.join("images")).unwrap();
    std::fs::write(root.join("K.txt"), "20 0 16\n0 21 12\n0 0 1\n").unwrap();
    for i in 0..11 {
        write_png(
            &root.join(format!("images/{i}.png")),
            &gradient(32, 24, i as u8),
        )
        .unwrap();
    }
    std::fs::write(root.join("images/._3.png"), "not an image").unwrap();
    let ds = open_dataset(root).unwrap();
    assert_eq!(ds.len(), 11);
    assert_eq!(ds.frame(10).unwrap().image, gradient(32, 24, 10));
    let w = ds.warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("2 widths") && w[0].contains("0.png … 10.png"),
        "{w:?}"
    );

    let pgm = root.join("images/11.pgm");
    image::DynamicImage::ImageLuma8(gradient(32, 24, 11))
        .save(&pgm)
        .unwrap();
    std::fs::write(root.join("images/notes.txt"), "x").unwrap();
    let ds = open_dataset(root).unwrap();
    assert_eq!(ds.len(), 12);
    assert_eq!(ds.frame(11).unwrap().image, gradient(32, 24, 11));
    let w = ds.warnings().join("\n");
    assert!(w.contains("mix formats (pgm, png)"), "{w}");
    assert!(
        w.contains("1 files are not images") && w.contains("notes.txt"),
        "{w}"
    );

    // Zero-padded names of one format: no warning.
    let clean = tempfile::tempdir().unwrap();
    image_folder(clean.path(), "20 0 16\n0 21 12\n0 0 1\n");
    assert!(open_dataset(clean.path()).unwrap().warnings().is_empty());
}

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

#[test]
fn a_mask_beside_the_frames_is_read_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    image_folder(dir.path(), "20 0 16\n0 21 12\n0 0 1\n");
    assert!(open_dataset(dir.path()).unwrap().mask().is_none());
    let half = GrayImage::from_fn(32, 24, |x, _| image::Luma([if x < 16 { 0 } else { 255 }]));
    write_png(&dir.path().join("mask.png"), &half).unwrap();
    let ds = open_dataset(dir.path()).unwrap();
    assert_eq!(ds.mask(), Some(&half));
    assert_eq!(ds.frame(1).unwrap().image, gradient(32, 24, 1));
    // --mask replaces it.
    let other = dir.path().join("other.png");
    write_png(&other, &GrayImage::from_pixel(32, 24, image::Luma([255]))).unwrap();
    let options = OpenOptions {
        mask: Some(other),
        ..OpenOptions::default()
    };
    let ds = open_dataset_with(dir.path(), &options).unwrap();
    assert!(ds.mask().unwrap().iter().all(|p| *p == 255));
    // Of another size, or black everywhere: errors naming the file.
    write_png(&dir.path().join("mask.png"), &GrayImage::new(10, 10)).unwrap();
    let e = open_dataset(dir.path()).err().unwrap().to_string();
    assert!(
        e.contains("mask.png") && e.contains("10x10") && e.contains("32x24"),
        "{e}"
    );
    write_png(&dir.path().join("mask.png"), &GrayImage::new(32, 24)).unwrap();
    let e = open_dataset(dir.path()).err().unwrap().to_string();
    assert!(
        e.contains("mask.png") && e.contains("black everywhere"),
        "{e}"
    );
}
