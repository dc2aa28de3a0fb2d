use std::io::Write;
use std::path::Path;

use image::GrayImage;
use monocle_camera::CameraModel;

use super::*;
use crate::dataset::open_dataset;
use crate::image_io::write_png;

fn frame(seed: u8) -> GrayImage {
    GrayImage::from_fn(40, 30, |x, y| image::Luma([(x * 5 + y * 11) as u8 ^ seed]))
}

/// A 3-frame TUM mono folder of 40x30 frames with `camera` as camera.txt.
fn tum_mono(root: &Path, camera: &str) {
    std::fs::create_dir_all(root.join("images")).unwrap();
    for i in 0..3u8 {
        write_png(&root.join(format!("images/{i:05}.png")), &frame(i)).unwrap();
    }
    std::fs::write(root.join("camera.txt"), camera).unwrap();
    std::fs::write(
        root.join("times.txt"),
        "00000 1341846313.592026 20.5\n00001 1341846313.654026 20.5\n00002 1341846313.716026 20.5\n",
    )
    .unwrap();
}

#[test]
fn the_dsos_relative_fov_line_becomes_pixel_intrinsics() {
    // The first line of TUM mono's sequence 01, relative units.
    let text = "0.349153000000000 0.436593000000000 0.493140000000000 0.499021000000000 0.933271000000000\n1280 1024\ncrop\n640 480\n";
    let c = parse_camera_txt(Path::new("camera.txt"), text).unwrap();
    assert!(c.relative);
    assert_eq!(c.model, "FOV");
    assert_eq!(c.size, (1280, 1024));
    assert_eq!(c.rectification.as_deref(), Some("crop, output 640 480"));
    let k = c.intrinsics;
    assert!((k.fx - 0.349153 * 1280.0).abs() < 1e-9);
    assert!((k.fy - 0.436593 * 1024.0).abs() < 1e-9);
    assert!((k.cx - (0.49314 * 1280.0 - 0.5)).abs() < 1e-9);
    assert!((k.cy - (0.499021 * 1024.0 - 0.5)).abs() < 1e-9);
    assert_eq!(c.distortion, Distortion::Fov { omega: 0.933271 });
    // Named models in absolute units; a zero ω is a pinhole.
    let p = Path::new("camera.txt");
    let named = parse_camera_txt(p, "FOV 400 400 320 240 0\n640 480\n").unwrap();
    assert_eq!(named.distortion, Distortion::None);
    assert!(!named.relative);
    let rt = parse_camera_txt(
        p,
        "RadTan 400 400 320 240 -0.28 0.07 0.0002 0.00002\n640 480\n",
    )
    .unwrap();
    assert!(matches!(rt.distortion, Distortion::RadialTangential { k3, .. } if k3 == 0.0));
    let kb = parse_camera_txt(
        p,
        "EquiDistant 190 190 254 256 0.003 0.0007 -0.002 0.0002\n512 512\n",
    )
    .unwrap();
    assert!(matches!(kb.distortion, Distortion::KannalaBrandt { .. }));
}

#[test]
fn bad_camera_txt_names_the_line() {
    let p = Path::new("camera.txt");
    for (text, line, needle) in [
        ("", 0, "empty"),
        ("Omni 1 2 3 4 5\n640 480\n", 1, "Omni"),
        ("FOV 400 400 320 240\n640 480\n", 1, "5 numbers"),
        ("400 400 320 240 0.9\n", 0, "line 2"),
        ("400 400 320 240 0.9\n640\n", 2, "width height"),
        ("400 400 320 240 0.9\n640 480\nsideways\n", 3, "crop"),
        (
            "400 400 320 240 0.9\n640 480\ncrop\n640\n",
            4,
            "output size",
        ),
        (
            "400 400 320 240 0.9\n640 480\ncrop\n640 480\nmore\n",
            5,
            "fifth",
        ),
        ("Pinhole 400 400 320 240 0.5\n640 480\n", 1, "0"),
        ("400 400 320 240 NaN\n640 480\n", 1, "NaN"),
        ("400 400 320 240 4.0\n640 480\n", 0, "omega"),
    ] {
        let e = parse_camera_txt(p, text)
            .map(|_| ())
            .and_then(|()| {
                // Valid lines whose model the camera then refuses.
                let c = parse_camera_txt(p, text)?;
                Camera::new(c.size.0, c.size.1, c.intrinsics, c.distortion)?;
                Ok(())
            })
            .expect_err(text)
            .to_string();
        if line > 0 {
            assert!(e.contains(&format!("camera.txt:{line}")), "{text:?}: {e}");
        }
        assert!(e.contains(needle), "{text:?}: `{needle}` not in {e}");
    }
}

#[test]
fn tum_mono_folder_is_detected_with_its_ids_and_stamps() {
    let dir = tempfile::tempdir().unwrap();
    tum_mono(dir.path(), "20 20 19.5 14.5 0\n40 30\n");
    let ds = open_dataset(dir.path()).unwrap();
    assert_eq!(ds.layout(), Layout::TumMono);
    assert_eq!(ds.len(), 3);
    assert_eq!(ds.timestamps()[1].as_str(), "1341846313.654026");
    assert!(ds.ground_truth().is_none());
    assert_eq!(ds.frame(2).unwrap().image, frame(2));
    assert_eq!(ds.camera().intrinsics().cx, 19.5);
    // The photometric calibration is ignored, with a note.
    std::fs::write(dir.path().join("pcalib.txt"), "0 1 2\n").unwrap();
    let w = open_dataset(dir.path()).unwrap().warnings();
    assert!(
        w.iter()
            .any(|w| w.contains("pcalib.txt") && w.contains("not used")),
        "{w:?}"
    );
    // A frame whose image is missing, and unordered times, are errors naming times.txt.
    std::fs::write(dir.path().join("times.txt"), "00000 1.0 20\n00007 2.0 20\n").unwrap();
    let e = open_dataset(dir.path()).err().unwrap().to_string();
    assert!(e.contains("times.txt") && e.contains("00007"), "{e}");
    std::fs::write(dir.path().join("times.txt"), "00000 2.0 20\n00001 1.0 20\n").unwrap();
    let e = open_dataset(dir.path()).err().unwrap().to_string();
    assert!(e.contains("times.txt:2") && e.contains("increase"), "{e}");
    std::fs::write(dir.path().join("times.txt"), "00000 x 20\n").unwrap();
    let e = open_dataset(dir.path()).err().unwrap().to_string();
    assert!(e.contains("times.txt:1") && e.contains("'x'"), "{e}");
}

#[test]
fn images_zip_gives_the_frames_of_images() {
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain");
    tum_mono(&plain, "20 20 19.5 14.5 0.9\n40 30\n");
    let zipped = dir.path().join("zipped");
    std::fs::create_dir_all(&zipped).unwrap();
    for f in ["camera.txt", "times.txt"] {
        std::fs::copy(plain.join(f), zipped.join(f)).unwrap();
    }
    let file = std::fs::File::create(zipped.join("images.zip")).unwrap();
    let mut zip = zip::ZipWriter::new(file);
    let options =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    // In the archive's own order, reversed: the frames still follow times.txt.
    for i in (0..3).rev() {
        zip.start_file(format!("images/{i:05}.png"), options)
            .unwrap();
        zip.write_all(&std::fs::read(plain.join(format!("images/{i:05}.png"))).unwrap())
            .unwrap();
    }
    zip.finish().unwrap();
    let (a, b) = (
        open_dataset(&plain).unwrap(),
        open_dataset(&zipped).unwrap(),
    );
    assert_eq!(b.layout(), Layout::TumMono);
    assert_eq!(a.len(), b.len());
    for i in 0..3 {
        assert_eq!(a.frame(i).unwrap().image, b.frame(i).unwrap().image);
    }
    assert!(
        b.frame_name(1).contains("images.zip"),
        "{}",
        b.frame_name(1)
    );
    // Not a zip: a clear error.
    std::fs::write(zipped.join("images.zip"), b"PK but no").unwrap();
    let e = open_dataset(&zipped).err().unwrap().to_string();
    assert!(e.contains("images.zip") && e.contains("zip"), "{e}");
}
