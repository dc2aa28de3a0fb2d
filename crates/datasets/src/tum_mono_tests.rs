use std::io::Write;
use std::path::Path;

use image::GrayImage;
use monocle_camera::CameraModel;

use super::*;
use crate::open_dataset;
use monocle_io::image_io::write_png;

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
