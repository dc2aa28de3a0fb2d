//! ROS bags: ROS 1 `.bag` files ([`ros1`]) and ROS 2 MCAP bags ([`ros2`]), read as streams of
//! raw messages, with the camera messages decoded by [`messages`]. The dataset over a bag's
//! image topic is `monocle_datasets::open_bag`.

pub mod camera_bag;
pub mod messages;
pub mod pose_messages;
pub mod ros1;
pub mod ros2;

use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use camera_bag::{BagFormat, BagImages, CameraBagWriter};
pub use messages::{CameraInfo, Stamp, Wire};

use monocle_io::IoError;

/// One message as a bag stores it.
#[derive(Debug, Clone)]
pub struct RawMessage {
    /// The topic it was published on.
    pub topic: Arc<str>,
    /// Its type as the bag names it (`sensor_msgs/Image`, `sensor_msgs/msg/Image`).
    pub msg_type: Arc<str>,
    /// When it was recorded, in nanoseconds since the epoch.
    pub log_time: u64,
    /// The serialized message.
    pub data: Vec<u8>,
    /// Its wire format.
    pub wire: Wire,
}

/// A stream of a bag's messages, in file order.
pub type MessageStream = Box<dyn Iterator<Item = Result<RawMessage, IoError>> + Send>;

/// The kinds of bag monocle reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BagKind {
    /// A ROS 1 `.bag` file.
    Ros1(PathBuf),
    /// The `.mcap` files of a ROS 2 bag (a folder, or one file).
    Ros2(Vec<PathBuf>),
}

/// The bag at `path`, if it is one: a file starting with ROS 1's or MCAP's magic (or named
/// `.bag` / `.mcap`, so that a broken one gets a bag's error), or a folder without `images/`
/// that has a ROS 2 `metadata.yaml`, `.mcap` files, or exactly one `.bag` file.
pub fn bag_kind(path: &Path) -> Result<Option<BagKind>, IoError> {
    if path.is_file() {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        let mut head = [0u8; 13];
        let n = std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
            .map_err(|e| IoError::file(path, e))?;
        let head = &head[..n];
        if head.starts_with(b"#ROSBAG") || ext.as_deref() == Some("bag") {
            return Ok(Some(BagKind::Ros1(path.to_path_buf())));
        }
        if head.starts_with(mcap::MAGIC) || ext.as_deref() == Some("mcap") {
            return Ok(Some(BagKind::Ros2(vec![path.to_path_buf()])));
        }
        return Ok(None);
    }
    if !path.is_dir() || path.join("images").is_dir() {
        return Ok(None);
    }
    let files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| IoError::file(path, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    let with = |ext: &'static str| {
        files
            .iter()
            .filter(move |p| p.extension().is_some_and(|x| x == ext))
    };
    if path.join("metadata.yaml").is_file() || with("mcap").next().is_some() {
        return Ok(Some(BagKind::Ros2(ros2::bag_files(path)?)));
    }
    let mut bags = with("bag");
    match (bags.next(), bags.next()) {
        (Some(one), None) => Ok(Some(BagKind::Ros1(one.clone()))),
        _ => Ok(None),
    }
}

impl BagKind {
    /// Streams the bag's messages from the start.
    pub fn messages(&self) -> Result<MessageStream, IoError> {
        Ok(match self {
            BagKind::Ros1(p) => Box::new(ros1::Ros1Messages::open(p)?),
            BagKind::Ros2(files) => Box::new(ros2::McapMessages::open(files.clone())?),
        })
    }

    /// The path to name in messages.
    pub fn path(&self) -> &Path {
        match self {
            BagKind::Ros1(p) => p,
            BagKind::Ros2(files) => files[0].parent().unwrap_or(&files[0]),
        }
    }
}

/// The camera messages monocle knows, by their type with the ROS 2 `msg/` part left out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CameraMessage {
    /// `sensor_msgs/Image`.
    Image,
    /// `sensor_msgs/CompressedImage`.
    CompressedImage,
    /// `sensor_msgs/CameraInfo`.
    CameraInfo,
}

impl CameraMessage {
    /// The kind of `msg_type` (`sensor_msgs/Image` or `sensor_msgs/msg/Image`), if a camera's.
    pub fn of(msg_type: &str) -> Option<CameraMessage> {
        match msg_type.replace("/msg/", "/").as_str() {
            "sensor_msgs/Image" => Some(CameraMessage::Image),
            "sensor_msgs/CompressedImage" => Some(CameraMessage::CompressedImage),
            "sensor_msgs/CameraInfo" => Some(CameraMessage::CameraInfo),
            _ => None,
        }
    }
}

/// One topic of a bag, for `monocle info` (`Dataset::bag_topics`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSummary {
    /// The topic.
    pub topic: String,
    /// Its message type.
    pub msg_type: String,
    /// How many messages it has.
    pub count: usize,
}

/// The namespace of a camera topic: everything before its last `/` (`/cam0/image_raw` →
/// `/cam0`), after an image_transport suffix (`/cam0/image_raw/compressed` → `/cam0`).
pub fn namespace(topic: &str) -> &str {
    let base = topic.strip_suffix("/compressed").unwrap_or(topic);
    base.rsplit_once('/').map_or("", |(ns, _)| ns)
}
