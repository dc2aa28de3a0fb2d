//! A rendered sequence written as a ROS bag: `sensor_msgs/Image` (mono8) or
//! `sensor_msgs/CompressedImage` (PNG, JPEG) frames on `/camera/image_raw` (`…/compressed`),
//! stamped from a EuRoC-sized epoch in exact nanoseconds, and `sensor_msgs/CameraInfo` on
//! `/camera/camera_info` for the models ROS names (`plumb_bob`, `equidistant`, none). Other
//! models get a `K.txt` + `camera.toml` beside the bag instead. `poses.txt` (KITTI) beside it
//! holds the ground truth.
//!
//! - ROS 1: `dir/sequence.bag`;
//! - ROS 2: `dir` is the bag folder (`metadata.yaml`, `<dir name>_0.mcap`).

use std::path::Path;

use image::GrayImage;
use monocle_camera::{CameraModel, Distortion};
use monocle_io::atomic::write_atomic;
use monocle_io::bag::messages::{
    encode_camera_info, encode_compressed, encode_mono8, CameraInfo, Stamp, Wire,
};
use monocle_io::bag::ros1::Ros1Writer;
use monocle_io::bag::ros2::Ros2Writer;
use monocle_io::calibration::{camera_toml_string, k_txt_string};
use monocle_io::trajectory::kitti_string;
use monocle_io::{Dataset, IoError};
use rayon::prelude::*;

use crate::euroc::EUROC_FIRST_STAMP_NS;
use crate::{SimError, SimSequence};

/// Which ROS a bag is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BagFormat {
    /// A ROS 1 `.bag` file.
    Ros1,
    /// A ROS 2 bag folder in MCAP storage.
    Ros2,
}

/// How a bag carries its frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BagImages {
    /// `sensor_msgs/Image`, `mono8`.
    Mono8,
    /// `sensor_msgs/CompressedImage`, PNG (lossless).
    Png,
    /// `sensor_msgs/CompressedImage`, JPEG (quality 95).
    Jpeg,
}

/// Frames rendered in parallel before they are written, in order.
const BATCH: usize = 16;

const FRAME_ID: &str = "camera";

// Message definitions as the bags carry them (ROS 1 needs them with their md5 sums; ROS 2's
// `ros2msg` schemas are the same text without `seq`).
const HEADER_ROS1: &str = "================================================================================\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n";
const HEADER_ROS2: &str = "================================================================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
const IMAGE_DEF: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n";
const COMPRESSED_DEF: &str = "std_msgs/Header header\nstring format\nuint8[] data\n";
const INFO_DEF_ROS1: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] D\nfloat64[9] K\nfloat64[9] R\nfloat64[12] P\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n================================================================================\nMSG: sensor_msgs/RegionOfInterest\nuint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n";
const INFO_DEF_ROS2: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nRegionOfInterest roi\n================================================================================\nMSG: sensor_msgs/RegionOfInterest\nuint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n";
const IMAGE_MD5: &str = "060021388200f6f0f447d0fcd9c64743";
const COMPRESSED_MD5: &str = "8f7a12909da2c9d3332d540a0977563f";
const INFO_MD5: &str = "c9a58c1b0b154e0e6da7578cb991d214";

/// The two kinds of writer behind one interface.
enum Writer {
    Ros1(Ros1Writer, u32, u32),
    Ros2(Box<Ros2Writer>, usize, usize),
}

impl Writer {
    fn write(&mut self, info: bool, nanos: u64, payload: &[u8]) -> Result<(), IoError> {
        match self {
            Writer::Ros1(w, image, camera) => {
                w.write_message(if info { *camera } else { *image }, nanos, payload)
            }
            Writer::Ros2(w, image, camera) => {
                w.write_message(if info { *camera } else { *image }, nanos, payload)
            }
        }
    }
    fn finish(self) -> Result<(), IoError> {
        match self {
            Writer::Ros1(w, ..) => w.finish(),
            Writer::Ros2(w, ..) => w.finish(),
        }
    }
}

impl SimSequence {
    /// The camera info ROS can state for this camera, if its model has a ROS name.
    fn ros_camera_info(&self) -> Option<CameraInfo> {
        let cam = self.camera();
        let (model, d) = match cam.distortion() {
            Distortion::None => ("plumb_bob", vec![0.0; 5]),
            Distortion::RadialTangential { k1, k2, p1, p2, k3 } => {
                ("plumb_bob", vec![k1, k2, p1, p2, k3])
            }
            Distortion::KannalaBrandt { k1, k2, k3, k4 } => ("equidistant", vec![k1, k2, k3, k4]),
            _ => return None,
        };
        let k = cam.intrinsics();
        Some(CameraInfo {
            stamp: Stamp::from_nanos(EUROC_FIRST_STAMP_NS),
            width: cam.width(),
            height: cam.height(),
            distortion_model: model.into(),
            d,
            k: [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
        })
    }

    /// Writes the sequence as a ROS bag into `dir` (see the module's documentation).
    pub fn write_bag(
        &self,
        dir: &Path,
        format: BagFormat,
        images: BagImages,
    ) -> Result<(), SimError> {
        std::fs::create_dir_all(dir).map_err(|e| IoError::file(dir, e))?;
        write_atomic(
            &dir.join("poses.txt"),
            kitti_string(self.poses()).as_bytes(),
        )?;
        let info = self.ros_camera_info();
        if info.is_none() {
            let k_txt = k_txt_string(&self.camera().intrinsics());
            write_atomic(&dir.join("K.txt"), k_txt.as_bytes())?;
            let toml = camera_toml_string(&self.camera().distortion());
            write_atomic(&dir.join("camera.toml"), toml.as_bytes())?;
        }
        let (topic, ros1_type, ros2_type, def, md5) = match images {
            BagImages::Mono8 => (
                "/camera/image_raw",
                "sensor_msgs/Image",
                "sensor_msgs/msg/Image",
                IMAGE_DEF,
                IMAGE_MD5,
            ),
            _ => (
                "/camera/image_raw/compressed",
                "sensor_msgs/CompressedImage",
                "sensor_msgs/msg/CompressedImage",
                COMPRESSED_DEF,
                COMPRESSED_MD5,
            ),
        };
        let (mut writer, wire) = match format {
            BagFormat::Ros1 => {
                let mut w = Ros1Writer::create(&dir.join("sequence.bag"))?;
                let image = w.add_connection(topic, ros1_type, md5, &format!("{def}{HEADER_ROS1}"));
                let camera = w.add_connection(
                    "/camera/camera_info",
                    "sensor_msgs/CameraInfo",
                    INFO_MD5,
                    &format!("{INFO_DEF_ROS1}{HEADER_ROS1}"),
                );
                (Writer::Ros1(w, image, camera), Wire::Ros1)
            }
            BagFormat::Ros2 => {
                let mut w = Ros2Writer::create(dir)?;
                let image = w.add_topic(topic, ros2_type, &format!("{def}{HEADER_ROS2}"))?;
                let camera = w.add_topic(
                    "/camera/camera_info",
                    "sensor_msgs/msg/CameraInfo",
                    &format!("{INFO_DEF_ROS2}{HEADER_ROS2}"),
                )?;
                (Writer::Ros2(Box::new(w), image, camera), Wire::Cdr)
            }
        };
        let stamps: Vec<u64> = self
            .timestamps()
            .iter()
            .map(|t| EUROC_FIRST_STAMP_NS + (t.value() * 1e9).round() as u64)
            .collect();
        for start in (0..self.len()).step_by(BATCH) {
            let end = (start + BATCH).min(self.len());
            let payloads: Vec<Result<Vec<u8>, SimError>> = (start..end)
                .into_par_iter()
                .map(|i| {
                    let frame = self.render(i)?;
                    let stamp = Stamp::from_nanos(stamps[i]);
                    Ok(image_message(wire, i as u32, stamp, &frame, images)?)
                })
                .collect();
            for (i, payload) in (start..end).zip(payloads) {
                if let (Some(info), true) = (&info, i == 0) {
                    let info = CameraInfo {
                        stamp: Stamp::from_nanos(stamps[0]),
                        ..info.clone()
                    };
                    writer.write(
                        true,
                        stamps[0],
                        &encode_camera_info(wire, 0, &info, FRAME_ID),
                    )?;
                }
                writer.write(false, stamps[i], &payload?)?;
            }
        }
        writer.finish()?;
        Ok(())
    }
}

/// One frame's image message.
fn image_message(
    wire: Wire,
    seq: u32,
    stamp: Stamp,
    frame: &GrayImage,
    images: BagImages,
) -> Result<Vec<u8>, IoError> {
    let encode = |format: image::ImageFormat| -> Result<Vec<u8>, IoError> {
        let mut bytes = std::io::Cursor::new(Vec::new());
        match format {
            image::ImageFormat::Jpeg => {
                let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 95);
                frame
                    .write_with_encoder(enc)
                    .map_err(|e| IoError::Mismatch(format!("JPEG encoding failed: {e}")))?;
            }
            _ => frame
                .write_to(&mut bytes, format)
                .map_err(|e| IoError::Mismatch(format!("PNG encoding failed: {e}")))?,
        }
        Ok(bytes.into_inner())
    };
    Ok(match images {
        BagImages::Mono8 => encode_mono8(wire, seq, stamp, FRAME_ID, frame),
        BagImages::Png => encode_compressed(
            wire,
            seq,
            stamp,
            FRAME_ID,
            "png",
            &encode(image::ImageFormat::Png)?,
        ),
        BagImages::Jpeg => encode_compressed(
            wire,
            seq,
            stamp,
            FRAME_ID,
            "jpeg",
            &encode(image::ImageFormat::Jpeg)?,
        ),
    })
}
