use std::path::{Path, PathBuf};

use monocle_camera::Distortion;

use super::*;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/calibration")
        .join(name)
}

/// EuRoC's cam0, as every plumb-bob fixture writes it.
fn assert_euroc_cam0(c: &Calibration) {
    let k = c.intrinsics.unwrap();
    assert_eq!(
        (k.fx, k.fy, k.cx, k.cy),
        (458.654, 457.296, 367.215, 248.375)
    );
    match c.distortion {
        Distortion::RadialTangential { k1, k2, p1, p2, k3 } => {
            assert!((k1 + 0.28340811).abs() < 1e-12, "{k1}");
            assert!((k2 - 0.07395907).abs() < 1e-12, "{k2}");
            assert!((p1 - 0.00019359).abs() < 1e-12, "{p1}");
            assert!((p2 - 1.76187114e-05).abs() < 1e-12, "{p2}");
            assert_eq!(k3, 0.0);
        }
        d => panic!("{d:?}"),
    }
    assert_eq!(c.resolution, Some((752, 480)));
    c.camera(752, 480, None).unwrap();
}

#[test]
fn every_plumb_bob_fixture_reads_the_same_camera() {
    for (name, format) in [
        (
            "opencv_calibrate_camera.yaml",
            CalibrationFormat::OpencvYaml,
        ),
        ("opencv_calibrate_camera.xml", CalibrationFormat::OpencvXml),
        ("ros_camera_info.yaml", CalibrationFormat::RosCameraInfo),
        (
            "kalibr_camchain.yaml",
            CalibrationFormat::Kalibr("cam0".into()),
        ),
        ("camera.toml", CalibrationFormat::CameraToml),
    ] {
        let c = read_calibration(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(c.format, format, "{name}");
        assert_euroc_cam0(&c);
    }
}

#[test]
fn fisheye_fixtures_read_kannala_brandt() {
    for (name, format) in [
        ("opencv_fisheye.yaml", CalibrationFormat::OpencvYaml),
        ("ros_equidistant.yaml", CalibrationFormat::RosCameraInfo),
        (
            "kalibr_equidistant.yaml",
            CalibrationFormat::Kalibr("cam0".into()),
        ),
    ] {
        let c = read_calibration(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(c.format, format, "{name}");
        assert!(
            matches!(c.distortion, Distortion::KannalaBrandt { .. }),
            "{name}: {:?}",
            c.distortion
        );
        let (w, h) = c.resolution.unwrap();
        c.camera(w, h, None)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

/// Parses `text` as a file called `name`, expecting an error that mentions every one of
/// `needles` and the file's name.
fn assert_error(name: &str, text: &str, needles: &[&str]) {
    let e = parse_calibration(Path::new(name), text)
        .err()
        .unwrap_or_else(|| panic!("{name} parsed:\n{text}"))
        .to_string();
    assert!(e.contains(name), "{e}");
    for n in needles {
        assert!(e.contains(n), "{name}: `{n}` not in: {e}");
    }
}

#[test]
fn bad_calibrations_give_clear_errors() {
    let opencv = std::fs::read_to_string(fixture("opencv_calibrate_camera.yaml")).unwrap();
    // An unknown model, a model with the wrong number of coefficients, a rational term.
    let omni = opencv.replace("flags: 0", "distortion_model: omni");
    assert_error("a.yaml", &omni, &["omni", "not supported"]);
    let skew = opencv.replace(
        "4.5865400000000000e+02, 0.,",
        "4.5865400000000000e+02, 0.5,",
    );
    assert_error("a.yaml", &skew, &["no skew"]);
    let rows = opencv.replace("rows: 5", "rows: 4");
    assert_error(
        "a.yaml",
        &rows,
        &["distortion_coefficients", "4x1", "5 numbers"],
    );
    let ros = std::fs::read_to_string(fixture("ros_camera_info.yaml")).unwrap();
    let rational = ros
        .replace("plumb_bob", "rational_polynomial")
        .replace("cols: 5", "cols: 8")
        .replace("1.76187114e-05, 0]", "1.76187114e-05, 0, 0.1, 0, 0]");
    assert_error("a.yaml", &rational, &["coefficient 6 of 8", "rational"]);
    let equi5 = ros.replace("plumb_bob", "equidistant");
    assert_error("a.yaml", &equi5, &["equidistant", "5 coefficients"]);
    // Kalibr: an unsupported camera model and a missing resolution.
    let kalibr = std::fs::read_to_string(fixture("kalibr_camchain.yaml")).unwrap();
    let omni = kalibr.replacen("camera_model: pinhole", "camera_model: omni", 1);
    assert_error("camchain.yaml", &omni, &["cam0", "omni"]);
    let no_res = kalibr.replacen("  resolution: [752, 480]\n", "", 1);
    assert_error("camchain.yaml", &no_res, &["resolution"]);
    // Not the formats at all.
    assert_error("a.yaml", "foo: [1, 2\n", &["not YAML"]);
    assert_error("a.yaml", "foo: 1\n", &["not a calibration"]);
    assert_error("a.yaml", "", &["empty"]);
    assert_error("a.xml", "<opencv_storage><camera_matrix>", &["not XML"]);
    assert_error("a.xml", "<calib/>", &["<calib>", "opencv_storage"]);
    assert_error(
        "a.xml",
        "<opencv_storage></opencv_storage>",
        &["camera_matrix"],
    );
    let xml = std::fs::read_to_string(fixture("opencv_calibrate_camera.xml")).unwrap();
    let nan = xml.replace("0. 3.6721500000000000e+02", "0. nan");
    assert_error("a.xml", &nan, &["camera_matrix", "nan"]);
    assert_error("a.json", "{}", &["not a calibration file"]);
    assert_error(
        "camera.toml",
        "[intrinsics]\nfx = 1.0\n",
        &["missing field"],
    );
    assert_error(
        "camera.toml",
        "[intrinsics]\nfx = 1.0\nfy = 1.0\ncx = 1.0\ncy = 1.0\nwidth = 640\n",
        &["width and height"],
    );
}

#[test]
fn a_calibration_must_fit_the_frames() {
    let c = read_calibration(&fixture("ros_camera_info.yaml")).unwrap();
    let e = c.camera(640, 480, None).unwrap_err().to_string();
    assert!(e.contains("752x480") && e.contains("640x480"), "{e}");
    // A camera.toml holding only a distortion takes the intrinsics from elsewhere.
    let d = parse_calibration(
        Path::new("camera.toml"),
        "[distortion]\nmodel = \"kannala-brandt\"\nk1 = 0.1\nk2 = 0.0\nk3 = 0.0\nk4 = 0.0\n",
    )
    .unwrap();
    let e = d.camera(640, 480, None).unwrap_err().to_string();
    assert!(e.contains("no intrinsics"), "{e}");
    let k = monocle_camera::Intrinsics::new(300.0, 300.0, 320.0, 240.0).unwrap();
    use monocle_camera::CameraModel;
    assert_eq!(d.camera(640, 480, Some(k)).unwrap().intrinsics(), k);
}

#[test]
fn kalibr_fov_maps_to_the_fov_model() {
    let text = "cam0:\n  camera_model: pinhole\n  distortion_model: fov\n  distortion_coeffs: [0.93]\n  intrinsics: [300.0, 300.0, 320.0, 240.0]\n  resolution: [640, 480]\n";
    let c = parse_calibration(Path::new("camchain.yaml"), text).unwrap();
    assert_eq!(c.distortion, Distortion::Fov { omega: 0.93 });
}
