//! A bag holding one camera: its frames on `/camera/image_raw` (`sensor_msgs/Image`, mono8) or
//! `/camera/image_raw/compressed` (`sensor_msgs/CompressedImage`, PNG or JPEG) and its
//! calibration on `/camera/camera_info`, in either ROS.
//!
//! - ROS 1: `dir/sequence.bag`;
//! - ROS 2: `dir` is the bag folder (`metadata.yaml`, `<dir name>_0.mcap`).

use std::path::Path;

use image::GrayImage;
use monocle_io::IoError;

use crate::messages::{
    encode_camera_info, encode_compressed, encode_mono8, CameraInfo, Stamp, Wire,
};
use crate::ros1::Ros1Writer;
use crate::ros2::Ros2Writer;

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

/// The two kinds of writer behind one interface, with their image and camera-info channels.
enum Writer {
    Ros1(Ros1Writer, u32, u32),
    Ros2(Box<Ros2Writer>, usize, usize),
}

/// A bag being written: frames and the camera info on their topics.
pub struct CameraBagWriter {
    writer: Writer,
    wire: Wire,
    images: BagImages,
}

/// Encodes frames as the image messages of one bag (see [`CameraBagWriter::frame_encoder`]).
#[derive(Debug, Clone, Copy)]
pub struct FrameEncoder {
    wire: Wire,
    images: BagImages,
}

impl FrameEncoder {
    /// Frame `seq`, stamped `stamp`, as its image message.
    pub fn encode(&self, seq: u32, stamp: Stamp, frame: &GrayImage) -> Result<Vec<u8>, IoError> {
        image_message(self.wire, seq, stamp, frame, self.images)
    }
}

impl std::fmt::Debug for CameraBagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CameraBagWriter")
            .field("wire", &self.wire)
            .field("images", &self.images)
            .finish_non_exhaustive()
    }
}

impl CameraBagWriter {
    /// Creates the bag in `dir` (see the module's documentation).
    pub fn create(dir: &Path, format: BagFormat, images: BagImages) -> Result<Self, IoError> {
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
        let (writer, wire) = match format {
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
        Ok(CameraBagWriter {
            writer,
            wire,
            images,
        })
    }

    /// What encodes this bag's frames: a `Copy` value, so frames can be encoded in parallel
    /// and then written in order.
    pub fn frame_encoder(&self) -> FrameEncoder {
        FrameEncoder {
            wire: self.wire,
            images: self.images,
        }
    }

    /// Writes the camera info, recorded at `info.stamp`.
    pub fn write_camera_info(&mut self, info: &CameraInfo) -> Result<(), IoError> {
        let payload = encode_camera_info(self.wire, 0, info, FRAME_ID);
        self.write(true, info.stamp.nanos(), &payload)
    }

    /// Writes a frame encoded by [`FrameEncoder::encode`], recorded at `nanos`.
    pub fn write_frame(&mut self, nanos: u64, payload: &[u8]) -> Result<(), IoError> {
        self.write(false, nanos, payload)
    }

    fn write(&mut self, info: bool, nanos: u64, payload: &[u8]) -> Result<(), IoError> {
        match &mut self.writer {
            Writer::Ros1(w, image, camera) => {
                w.write_message(if info { *camera } else { *image }, nanos, payload)
            }
            Writer::Ros2(w, image, camera) => {
                w.write_message(if info { *camera } else { *image }, nanos, payload)
            }
        }
    }

    /// Writes the bag's index and closes it.
    pub fn finish(self) -> Result<(), IoError> {
        match self.writer {
            Writer::Ros1(w, ..) => w.finish(),
            Writer::Ros2(w, ..) => w.finish(),
        }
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
