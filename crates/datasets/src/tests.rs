use std::path::Path;
use std::sync::Arc;

use image::GrayImage;

use super::*;
use monocle_camera::CameraModel;
use monocle_io::image_io::write_png;

pub(super) fn gradient(w: u32, h: u32, seed: u8) -> GrayImage {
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
