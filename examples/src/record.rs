//! `monocle run --record FILE.mcap`: the run as ROS 2 messages in one MCAP file, for
//! Foxglove, Lichtblick or `ros2 bag play`. Per frame a `sensor_msgs/CompressedImage` (the
//! frame with keypoints in green and candidates in red, JPEG) as the run goes; at the end,
//! from the final (bundle-adjusted) trajectory, a `geometry_msgs/PoseStamped` and a
//! `tf2_msgs/TFMessage` (world → camera) per frame, one `nav_msgs/Path` and one
//! `sensor_msgs/PointCloud2` of the map. Poses are camera-to-world, as in `trajectory.tum`.

use std::path::{Path, PathBuf};

use image::{GrayImage, Rgb, RgbImage};
use monocle_datasets::Dataset;
use monocle_pipeline::{FrameResult, VisualOdometry, WorldFromCamera};
use monocle_rosbag::pose_messages::{self as msg, PoseData};
use monocle_rosbag::ros2::Ros2Writer;
use monocle_rosbag::Stamp;
use nalgebra::{Point3, UnitQuaternion};

use crate::output::{check_single_file, SingleFile};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// The recording's topics and frame ids.
pub const IMAGE_TOPIC: &str = "/monocle/image/compressed";
pub const POSE_TOPIC: &str = "/monocle/pose";
pub const PATH_TOPIC: &str = "/monocle/path";
pub const MAP_TOPIC: &str = "/monocle/map";
pub const TF_TOPIC: &str = "/tf";
const WORLD: &str = "world";
const CAMERA: &str = "camera";

/// The writer's index of each topic.
struct Topics {
    image: usize,
    pose: usize,
    tf: usize,
    path: usize,
    map: usize,
}

/// A recording being written.
pub struct Recorder {
    path: PathBuf,
    writer: Ros2Writer,
    topics: Topics,
    /// Each dataset frame's stamp.
    stamps: Vec<Stamp>,
    /// The first frame of the run.
    start: usize,
    images: usize,
}

/// A dataset time (seconds) as a ROS stamp (times before the epoch are clamped to it).
fn stamp(seconds: f64) -> Stamp {
    Stamp::from_nanos((seconds * 1e9).round().max(0.0) as u64)
}

fn pose_data(p: &WorldFromCamera) -> PoseData {
    let t = p.translation();
    let q = UnitQuaternion::from_rotation_matrix(p.rotation());
    PoseData {
        position: [t.x, t.y, t.z],
        orientation: [q.i, q.j, q.k, q.w],
    }
}

impl Recorder {
    /// Checks `path` (never an input, never a file monocle did not write unless `force`) and
    /// starts the recording of `ds`'s frames from `start`.
    pub fn create(
        path: &Path,
        force: bool,
        ds: &dyn Dataset,
        inputs: &[&Path],
        start: usize,
    ) -> Res<Self> {
        check_single_file(path, "--record", SingleFile::Recording, inputs, force)?;
        let mut writer = Ros2Writer::create_file(path)?;
        let topics = Topics {
            image: writer.add_topic(
                IMAGE_TOPIC,
                "sensor_msgs/msg/CompressedImage",
                &msg::compressed_image_definition(),
            )?,
            pose: writer.add_topic(
                POSE_TOPIC,
                "geometry_msgs/msg/PoseStamped",
                &msg::pose_stamped_definition(),
            )?,
            tf: writer.add_topic(TF_TOPIC, "tf2_msgs/msg/TFMessage", &msg::tf_definition())?,
            path: writer.add_topic(PATH_TOPIC, "nav_msgs/msg/Path", &msg::path_definition())?,
            map: writer.add_topic(
                MAP_TOPIC,
                "sensor_msgs/msg/PointCloud2",
                &msg::point_cloud2_definition(),
            )?,
        };
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            topics,
            stamps: ds.timestamps().iter().map(|t| stamp(t.value())).collect(),
            start,
            images: 0,
        })
    }

    /// The stamp of the run's frame `run_index` (a dataset has one timestamp per frame, the
    /// frame index when it has none).
    fn stamp_of(&self, run_index: usize) -> Stamp {
        self.stamps[self.start + run_index]
    }

    /// The frame just processed, with its tracks drawn.
    pub fn frame(&mut self, r: &FrameResult, vo: &VisualOdometry, image: &GrayImage) -> Res<()> {
        let mut rgb = RgbImage::from_fn(image.width(), image.height(), |x, y| {
            let v = image.get_pixel(x, y)[0];
            Rgb([v, v, v])
        });
        for t in vo.tracks() {
            let colour = if t.landmark.is_some() {
                Rgb([40, 220, 60])
            } else {
                Rgb([230, 40, 40])
            };
            let (cx, cy) = (t.pixel.x.round() as i64, t.pixel.y.round() as i64);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (x, y) = (cx + dx, cy + dy);
                    if x >= 0 && y >= 0 && (x as u32) < rgb.width() && (y as u32) < rgb.height() {
                        rgb.put_pixel(x as u32, y as u32, colour);
                    }
                }
            }
        }
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 80).encode_image(&rgb)?;
        let s = self.stamp_of(r.index);
        let payload = monocle_rosbag::messages::encode_compressed(
            monocle_rosbag::Wire::Cdr,
            0,
            s,
            CAMERA,
            "jpeg",
            &jpeg,
        );
        self.writer
            .write_message(self.topics.image, s.nanos(), &payload)?;
        self.images += 1;
        Ok(())
    }

    /// Writes the final trajectory `poses` (one per frame of the run) and the map, and puts
    /// the file in place; returns what it wrote.
    pub fn finish(mut self, poses: &[WorldFromCamera], landmarks: &[Point3<f64>]) -> Res<String> {
        let mut path = Vec::with_capacity(poses.len());
        for (i, p) in poses.iter().enumerate() {
            let s = self.stamp_of(i);
            let data = pose_data(p);
            let pose = msg::encode_pose_stamped(s, WORLD, &data);
            self.writer
                .write_message(self.topics.pose, s.nanos(), &pose)?;
            let tf = msg::encode_tf(s, WORLD, CAMERA, &data);
            self.writer.write_message(self.topics.tf, s.nanos(), &tf)?;
            path.push((s, data));
        }
        let last = path.last().map_or(Stamp::from_nanos(0), |(s, _)| *s);
        let path_msg = msg::encode_path(last, WORLD, &path);
        self.writer
            .write_message(self.topics.path, last.nanos(), &path_msg)?;
        let points: Vec<[f32; 3]> = landmarks
            .iter()
            .map(|l| [l.x as f32, l.y as f32, l.z as f32])
            .collect();
        let map = msg::encode_point_cloud2(last, WORLD, &points);
        self.writer
            .write_message(self.topics.map, last.nanos(), &map)?;
        self.writer.finish()?;
        Ok(format!(
            "{} images, {} poses and transforms, a path and a map of {} points -> {}",
            self.images,
            poses.len(),
            points.len(),
            self.path.display()
        ))
    }
}
