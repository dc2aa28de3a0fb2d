//! The bag message decoders and the bag readers take any bytes without panicking or
//! allocating beyond what their input holds: arbitrary payloads, valid messages cut short or
//! with bytes changed, and whole bag files of arbitrary or damaged bytes.

use monocle_rosbag::messages::{
    decode_camera_info, decode_compressed_image, decode_image, encode_camera_info,
    encode_compressed, encode_mono8, header_stamp, CameraInfo, Stamp, Wire,
};
use monocle_rosbag::ros1::{Ros1Messages, Ros1Writer};
use monocle_rosbag::ros2::McapMessages;
use proptest::prelude::*;

const WIRES: [Wire; 3] = [Wire::Ros1, Wire::Cdr, Wire::Other];

fn decode_all(data: &[u8]) {
    for wire in WIRES {
        let _ = header_stamp(data, wire);
        if let Ok(image) = decode_image(data, wire) {
            // A decoded image holds no more pixels than the payload had bytes.
            assert!(
                image.image.len() <= data.len(),
                "{} from {}",
                image.image.len(),
                data.len()
            );
        }
        let _ = decode_compressed_image(data, wire);
        if let Ok(info) = decode_camera_info(data, wire) {
            assert!(info.d.len() * 8 <= data.len());
        }
    }
}

/// Valid messages of each kind in each wire format.
fn valid_messages() -> Vec<Vec<u8>> {
    let image = image::GrayImage::from_fn(6, 4, |x, y| image::Luma([(x * 40 + y) as u8]));
    let mut png = Vec::new();
    image
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let info = CameraInfo {
        stamp: Stamp { sec: 12, nsec: 5 },
        width: 6,
        height: 4,
        distortion_model: "plumb_bob".into(),
        d: vec![0.1, -0.01, 0.0, 0.0, 0.0],
        k: [300.0, 0.0, 3.0, 0.0, 300.0, 2.0, 0.0, 0.0, 1.0],
    };
    let stamp = Stamp { sec: 12, nsec: 5 };
    [Wire::Ros1, Wire::Cdr]
        .into_iter()
        .flat_map(|w| {
            [
                encode_mono8(w, 3, stamp, "cam0", &image),
                encode_compressed(w, 3, stamp, "cam0", "png", &png),
                encode_camera_info(w, 3, &info, "cam0"),
            ]
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_payloads(bytes in prop::collection::vec(any::<u8>(), 0..2048)) {
        decode_all(&bytes);
    }

    /// A valid message cut at any length, with any bytes changed, and with any 4 bytes set
    /// to a huge length.
    #[test]
    fn damaged_messages(
        which in 0usize..6,
        cut in 0usize..4096,
        flips in prop::collection::vec((0usize..4096, any::<u8>()), 0..8),
        huge_at in 0usize..4096,
    ) {
        let message = valid_messages().swap_remove(which);
        decode_all(&message[..cut.min(message.len())]);
        let mut changed = message.clone();
        for (at, v) in flips {
            let n = changed.len();
            changed[at % n] = v;
        }
        decode_all(&changed);
        let mut huge = message;
        let at = huge_at % huge.len().saturating_sub(4).max(1);
        huge[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        decode_all(&huge);
    }

    /// A ROS 1 bag file of arbitrary bytes after its magic line, and a real one damaged.
    #[test]
    fn damaged_ros1_bags(
        tail in prop::collection::vec(any::<u8>(), 0..1024),
        cut in 0usize..8192,
        flips in prop::collection::vec((0usize..8192, any::<u8>()), 0..6),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.bag");
        let mut bytes = b"#ROSBAG V2.0\n".to_vec();
        bytes.extend_from_slice(&tail);
        std::fs::write(&path, &bytes).unwrap();
        if let Ok(messages) = Ros1Messages::open(&path) {
            for m in messages.take(64) {
                let _ = m;
            }
        }
        let good = dir.path().join("good.bag");
        let mut w = Ros1Writer::create(&good).unwrap();
        let image = image::GrayImage::from_pixel(8, 6, image::Luma([9]));
        let conn = w.add_connection("/cam0/image_raw", "sensor_msgs/Image", "060021388200f6f0f447d0fcd9c64743", "");
        for i in 0..3u32 {
            let stamp = Stamp { sec: i as i64, nsec: 0 };
            w.write_message(conn, stamp.nanos(), &encode_mono8(Wire::Ros1, i, stamp, "cam0", &image)).unwrap();
        }
        w.finish().unwrap();
        let mut bag = std::fs::read(&good).unwrap();
        bag.truncate(cut.max(13).min(bag.len()));
        for (at, v) in flips {
            let n = bag.len();
            if n > 13 {
                bag[13 + at % (n - 13)] = v;
            }
        }
        std::fs::write(&path, &bag).unwrap();
        if let Ok(messages) = Ros1Messages::open(&path) {
            for m in messages.take(64) {
                let _ = m;
            }
        }
    }

    /// An MCAP file of arbitrary bytes between its magics.
    #[test]
    fn arbitrary_mcap_files(body in prop::collection::vec(any::<u8>(), 0..2048)) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        let magic = b"\x89MCAP0\r\n";
        let mut bytes = magic.to_vec();
        bytes.extend_from_slice(&body);
        bytes.extend_from_slice(magic);
        std::fs::write(&path, &bytes).unwrap();
        if let Ok(messages) = McapMessages::open(vec![path]) {
            for m in messages.take(64) {
                let _ = m;
            }
        }
    }
}
