//! ROS bags written by another implementation (rosbags, see `fixtures/bags/make_bags.py`):
//! every encoding and compression decodes to the frames that were put in, with the exact
//! stamps and the camera info's camera; broken bags are clear errors.

use std::path::{Path, PathBuf};

use monocle_camera::{CameraModel, Distortion};
use monocle_datasets::{open_dataset_with, Dataset, OpenOptions};
use monocle_rosbag::messages::{encode_mono8, Stamp, Wire};
use monocle_rosbag::ros1::Ros1Writer;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/bags")
        .join(name)
}

fn open(path: &Path, topic: Option<&str>) -> Result<Box<dyn Dataset>, String> {
    // (`.err().expect(..)` below: a dataset has no Debug for `unwrap_err`.)
    let options = OpenOptions {
        topic: topic.map(String::from),
        ..OpenOptions::default()
    };
    open_dataset_with(path, &options).map_err(|e| e.to_string())
}

/// The gray value make_bags.py put at (x, y) of frame i.
fn expected(i: usize, x: u32, y: u32) -> u8 {
    (10 * i as u32 + 3 * x + 7 * y) as u8
}

fn assert_frames(ds: &dyn Dataset) {
    assert_eq!(ds.len(), 3);
    let stamps: Vec<&str> = ds.timestamps().iter().map(|t| t.as_str()).collect();
    assert_eq!(
        stamps,
        [
            "1403636579.000000001",
            "1403636579.050000001",
            "1403636579.100000001"
        ]
    );
    // Read out of order too: an earlier frame starts the stream over.
    for i in [0, 1, 2, 0, 2] {
        let frame = ds.frame(i).unwrap();
        assert_eq!(frame.image.dimensions(), (8, 6));
        for (x, y, p) in frame.image.enumerate_pixels() {
            assert_eq!(p.0[0], expected(i, x, y), "frame {i} at ({x}, {y})");
        }
    }
}

#[test]
fn ros1_bz2_and_lz4_chunks_give_the_frames_stamps_and_fisheye_camera() {
    for bag in ["bz2.bag", "lz4.bag"] {
        let dir = tempfile::tempdir().unwrap();
        let k = dir.path().join("K.txt");
        std::fs::write(&k, "400 0 3.5\n0 400 2.5\n0 0 1\n").unwrap();
        for topic in ["/cam0/image_raw", "/cam1/image_raw"] {
            let options = OpenOptions {
                topic: Some(topic.into()),
                // /cam1 has no camera info of its own.
                camera: (topic == "/cam1/image_raw").then(|| k.clone()),
                ..OpenOptions::default()
            };
            let ds = open_dataset_with(&fixture(bag), &options).unwrap();
            assert_eq!(ds.layout(), monocle_datasets::Layout::Ros1Bag);
            assert_frames(ds.as_ref());
            if topic == "/cam0/image_raw" {
                let cam = ds.camera();
                let k = cam.intrinsics();
                assert_eq!((k.fx, k.fy, k.cx, k.cy), (400.0, 410.0, 3.5, 2.5));
                assert_eq!(
                    cam.distortion(),
                    Distortion::KannalaBrandt {
                        k1: 0.1,
                        k2: -0.02,
                        k3: 0.003,
                        k4: -0.0004
                    }
                );
                assert!(ds.camera_source().contains("/cam0/camera_info"));
            }
        }
    }
}

#[test]
fn ros2_mcap_gives_mono16_and_png_frames_with_the_plumb_bob_camera() {
    let bag = fixture("ros2_mcap");
    let ds = open(&bag, Some("/cam0/image_raw")).unwrap();
    assert_eq!(ds.layout(), monocle_datasets::Layout::Ros2Bag);
    assert_frames(ds.as_ref());
    match ds.camera().distortion() {
        Distortion::RadialTangential { k1, p2, .. } => assert_eq!((k1, p2), (-0.1, -0.002)),
        other => panic!("{other:?}"),
    }
    // The compressed topic has no camera info on its namespace: a clear error, and with a
    // calibration given it opens.
    let compressed = "/cam1/image_raw/compressed";
    let e = open(&bag, Some(compressed)).err().expect("an error");
    assert!(e.contains("CameraInfo") && e.contains("--camera"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let k = dir.path().join("K.txt");
    std::fs::write(&k, "400 0 3.5\n0 400 2.5\n0 0 1\n").unwrap();
    let options = OpenOptions {
        topic: Some(compressed.into()),
        camera: Some(k),
        ..OpenOptions::default()
    };
    let ds = open_dataset_with(&bag, &options).unwrap();
    assert_frames(ds.as_ref());
    // The .mcap file given on its own reads the same.
    let ds = open(&bag.join("ros2_mcap.mcap"), Some("/cam0/image_raw")).unwrap();
    assert_frames(ds.as_ref());
}

#[test]
fn topic_choice_is_explained() {
    let bag = fixture("lz4.bag");
    let e = open(&bag, None).err().expect("an error");
    assert!(
        e.contains("2 image topics") && e.contains("--topic") && e.contains("/cam1/image_raw"),
        "{e}"
    );
    let e = open(&bag, Some("/nope")).err().expect("an error");
    assert!(
        e.contains("no topic /nope") && e.contains("/chatter"),
        "{e}"
    );
    let e = open(&bag, Some("/chatter")).err().expect("an error");
    assert!(e.contains("std_msgs/String"), "{e}");
    let e = open(&fixture("../calibration"), Some("/cam0/image_raw"))
        .err()
        .expect("an error");
    assert!(e.contains("not a bag"), "{e}");
}

/// Writes a ROS 1 bag with one topic of `msg_type` carrying `payloads`.
fn write_ros1(path: &Path, msg_type: &str, payloads: &[Vec<u8>]) {
    let mut w = Ros1Writer::create(path).unwrap();
    let c = w.add_connection("/cam/image_raw", msg_type, "*", "");
    for (i, p) in payloads.iter().enumerate() {
        w.write_message(c, 1_000_000_000 + i as u64, p).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn a_bag_without_images_or_with_an_unknown_encoding_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let chat = dir.path().join("chat.bag");
    write_ros1(&chat, "std_msgs/String", &[vec![2, 0, 0, 0, b'h', b'i']]);
    let e = open(&chat, None).err().expect("an error");
    assert!(
        e.contains("no image topic") && e.contains("std_msgs/String"),
        "{e}"
    );

    // A yuv422 frame: mono8 with its encoding renamed (same length, so the layout holds).
    let image = image::GrayImage::from_pixel(4, 2, image::Luma([9]));
    let stamp = Stamp { sec: 1, nsec: 0 };
    let mono = encode_mono8(Wire::Ros1, 0, stamp, "cam", &image);
    let at = mono.windows(5).position(|w| w == b"mono8").unwrap();
    let mut yuv = mono.clone();
    yuv[at - 4] = 6;
    yuv.splice(at..at + 5, b"yuv422".iter().copied());
    let bag = dir.path().join("yuv.bag");
    write_ros1(&bag, "sensor_msgs/Image", &[yuv]);
    let e = open(&bag, None).err().expect("an error");
    assert!(e.contains("yuv422") && e.contains("not supported"), "{e}");
}

#[test]
fn truncated_and_foreign_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let k = dir.path().join("K.txt");
    std::fs::write(&k, "400 0 3.5\n0 400 2.5\n0 0 1\n").unwrap();
    let whole = std::fs::read(fixture("bz2.bag")).unwrap();
    let mcap = std::fs::read(fixture("ros2_mcap/ros2_mcap.mcap")).unwrap();
    for (name, bytes) in [("cut.bag", &whole), ("cut.mcap", &mcap)] {
        // Every cut through the message data: open or read fails with a message, never panics.
        for len in (0..bytes.len() - 1).step_by(97) {
            let path = dir.path().join(name);
            std::fs::write(&path, &bytes[..len]).unwrap();
            let options = OpenOptions {
                topic: Some("/cam0/image_raw".into()),
                camera: Some(k.clone()),
                ..OpenOptions::default()
            };
            let read = open_dataset_with(&path, &options).and_then(|ds| {
                (0..ds.len()).try_for_each(|i| ds.frame(i).map(|_| ()))?;
                Ok(ds.len())
            });
            if let Err(e) = read {
                assert!(!e.to_string().is_empty());
            }
        }
    }
    let cut = dir.path().join("cut.bag");
    std::fs::write(&cut, &whole[..whole.len() / 2]).unwrap();
    let e = open(&cut, Some("/cam0/image_raw")).err().expect("an error");
    assert!(e.contains("truncated") || e.contains("decompress"), "{e}");
    let noise = dir.path().join("noise.bag");
    std::fs::write(&noise, b"hello, not a bag at all").unwrap();
    let e = open(&noise, None).err().expect("an error");
    assert!(e.contains("not a ROS 1 bag"), "{e}");
    let noise = dir.path().join("noise.mcap");
    std::fs::write(&noise, b"hello, not an mcap either").unwrap();
    let e = open(&noise, None).err().expect("an error");
    assert!(e.contains("not an MCAP file"), "{e}");
}

#[test]
fn a_ros2_bag_in_sqlite_storage_says_how_to_convert_it() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture("ros2_mcap/metadata.yaml")).unwrap();
    std::fs::write(
        dir.path().join("metadata.yaml"),
        text.replace("storage_identifier: mcap", "storage_identifier: sqlite3"),
    )
    .unwrap();
    let e = open(dir.path(), None).err().expect("an error");
    assert!(
        e.contains("sqlite3") && e.contains("ros2 bag convert"),
        "{e}"
    );
}
