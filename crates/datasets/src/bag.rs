//! A ROS bag's image topic as a dataset: `sensor_msgs/Image` or `CompressedImage` frames,
//! timestamped by their header stamps (exactly, as `sec.nnnnnnnnn`), with the camera of the
//! `sensor_msgs/CameraInfo` on the same namespace unless the user's calibration (`--camera`) or
//! a `K.txt` / calibration file beside the bag says otherwise.
//!
//! The bag is streamed: opening it reads it once (topics, counts, stamps, the first frame and
//! camera info), and frames are then decoded by reading on through the bag, so that memory
//! holds one message (or one chunk) whatever the bag's size. Asking for an earlier frame starts
//! the stream over.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use image::GrayImage;
use monocle_camera::{Camera, CameraModel};
use monocle_geometry::WorldFromCamera;

use crate::camera_source::{camera_in, from_calibration};
use crate::optional_files::optional_poses;
use crate::{Dataset, Frame, Layout};
use monocle_io::calibration::named::{intrinsics_from_matrix, named_distortion};
use monocle_io::calibration::{find_calibration, read_calibration, Calibration};
use monocle_io::{IoError, Timestamp};
use monocle_rosbag::messages::{
    decode_camera_info, decode_compressed_image, decode_image, header_stamp,
};
use monocle_rosbag::{
    namespace, BagKind, CameraInfo, CameraMessage, MessageStream, RawMessage, TopicSummary,
};

use monocle_camera::Distortion;
use monocle_io::atomic::write_atomic;
use monocle_io::calibration::{camera_toml_string, k_txt_string};
use monocle_io::trajectory::kitti_string;
use monocle_rosbag::{BagFormat, BagImages, CameraBagWriter, Stamp};
use rayon::prelude::*;

use crate::write::nanos_from;

/// The frames of one image topic of a bag.
pub struct BagSequence {
    bag: BagKind,
    topic: Arc<str>,
    kind: CameraMessage,
    camera: Camera,
    camera_source: String,
    timestamps: Vec<Timestamp>,
    ground_truth: Option<Vec<WorldFromCamera>>,
    topics: Vec<TopicSummary>,
    stream: Mutex<Option<(MessageStream, usize)>>,
}

impl std::fmt::Debug for BagSequence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagSequence")
            .field("bag", &self.bag)
            .field("topic", &self.topic)
            .field("frames", &self.timestamps.len())
            .finish()
    }
}

/// What one pass over the bag learns of each topic.
#[derive(Default)]
struct TopicScan {
    msg_type: Arc<str>,
    count: usize,
    stamps: Vec<Timestamp>,
    first_frame: Option<GrayImage>,
    camera_info: Option<CameraInfo>,
}

/// The frame of an image message (its stamp is read with [`header_stamp`]).
fn decode_frame(m: &RawMessage, kind: CameraMessage) -> Result<GrayImage, String> {
    let d = match kind {
        CameraMessage::CompressedImage => decode_compressed_image(&m.data, m.wire)?,
        _ => decode_image(&m.data, m.wire)?,
    };
    Ok(d.image)
}

/// Opens the bag `bag`, on image topic `topic` (needed when it has several); `given` (the user's
/// `--camera`) replaces the bag's camera.
pub fn open_bag(
    bag: BagKind,
    topic: Option<&str>,
    given: Option<&Calibration>,
) -> Result<BagSequence, IoError> {
    let path = bag.path().to_path_buf();
    let mut scans: BTreeMap<Arc<str>, TopicScan> = BTreeMap::new();
    for m in bag.messages()? {
        let m = m?;
        let kind = CameraMessage::of(&m.msg_type);
        let scan = scans.entry(m.topic.clone()).or_default();
        scan.msg_type = m.msg_type.clone();
        scan.count += 1;
        let bad = |e: String| {
            let logged = monocle_rosbag::Stamp::from_nanos(m.log_time).to_text();
            IoError::layout(
                &path,
                format!("the {} logged at {logged} on {}: {e}", m.msg_type, m.topic),
            )
        };
        match kind {
            Some(image @ (CameraMessage::Image | CameraMessage::CompressedImage)) => {
                if topic.is_some_and(|t| t != &*m.topic) {
                    continue;
                }
                if scan.first_frame.is_none() {
                    scan.first_frame = Some(decode_frame(&m, image).map_err(bad)?);
                }
                let stamp = header_stamp(&m.data, m.wire).map_err(bad)?;
                scan.stamps.push(
                    Timestamp::parse(&stamp.to_text()).expect("sec.nnnnnnnnn is a timestamp"),
                );
            }
            Some(CameraMessage::CameraInfo) if scan.camera_info.is_none() => {
                scan.camera_info = Some(decode_camera_info(&m.data, m.wire).map_err(bad)?);
            }
            _ => {}
        }
    }
    let topics: Vec<TopicSummary> = scans
        .iter()
        .map(|(t, s)| TopicSummary {
            topic: t.to_string(),
            msg_type: s.msg_type.to_string(),
            count: s.count,
        })
        .collect();
    let listing = || {
        topics
            .iter()
            .map(|t| format!("{} ({}, {})", t.topic, t.msg_type, t.count))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let is_image = |s: &TopicScan| {
        matches!(
            CameraMessage::of(&s.msg_type),
            Some(CameraMessage::Image | CameraMessage::CompressedImage)
        )
    };
    let image_topics: Vec<&Arc<str>> = scans
        .iter()
        .filter(|(_, s)| is_image(s))
        .map(|(t, _)| t)
        .collect();
    let chosen: Arc<str> = match topic {
        Some(t) => match scans.get_key_value(t) {
            Some((k, s)) if is_image(s) => k.clone(),
            Some((_, s)) => {
                return Err(IoError::layout(
                    &path,
                    format!("topic {t} carries {}, not sensor_msgs/Image or CompressedImage", s.msg_type),
                ))
            }
            None => {
                return Err(IoError::layout(
                    &path,
                    format!("the bag has no topic {t}; its topics: {}", listing()),
                ))
            }
        },
        None => match image_topics.as_slice() {
            [one] => (*one).clone(),
            [] => {
                return Err(IoError::layout(
                    &path,
                    format!(
                        "the bag has no image topic (sensor_msgs/Image or CompressedImage); its topics: {}",
                        if topics.is_empty() { "none".to_string() } else { listing() }
                    ),
                ))
            }
            many => {
                return Err(IoError::layout(
                    &path,
                    format!(
                        "the bag has {} image topics: pick one with --topic ({})",
                        many.len(),
                        many.iter().map(|t| t.to_string()).collect::<Vec<_>>().join(", ")
                    ),
                ))
            }
        },
    };
    let scan = scans.remove(&chosen).expect("the chosen topic was scanned");
    let kind = CameraMessage::of(&scan.msg_type).expect("an image topic");
    let first = scan.first_frame.expect("an image topic has a first frame");
    let (w, h) = first.dimensions();
    let info = scans
        .iter()
        .find(|(t, s)| namespace(t) == namespace(&chosen) && s.camera_info.is_some())
        .and_then(|(t, s)| Some((t.clone(), s.camera_info.clone()?)));
    let beside = match &bag {
        BagKind::Ros1(p) => p.parent().map(Path::to_path_buf).unwrap_or_default(),
        BagKind::Ros2(_) => path.clone(),
    };
    let (camera, camera_source) = bag_camera(&path, &beside, w, h, given, info.as_ref())?;
    let ground_truth = match optional_poses(beside.join("poses.txt"))? {
        Some((p, poses)) if poses.len() != scan.stamps.len() => {
            return Err(IoError::layout(
                p,
                format!(
                    "{} poses for {} frames on {chosen}",
                    poses.len(),
                    scan.stamps.len()
                ),
            ))
        }
        other => other.map(|(_, p)| p),
    };
    Ok(BagSequence {
        bag,
        topic: chosen,
        kind,
        camera,
        camera_source,
        timestamps: scan.stamps,
        ground_truth,
        topics,
        stream: Mutex::new(None),
    })
}

/// The camera of the bag's frames: the user's, then one beside the bag, then the camera info.
fn bag_camera(
    path: &Path,
    beside: &Path,
    w: u32,
    h: u32,
    given: Option<&Calibration>,
    info: Option<&(Arc<str>, CameraInfo)>,
) -> Result<(Camera, String), IoError> {
    let from_info = |(topic, info): &(Arc<str>, CameraInfo)| -> Result<(Camera, String), IoError> {
        let at = |m: String| IoError::layout(path, format!("camera info on {topic}: {m}"));
        if (info.width, info.height) != (0, 0) && (info.width, info.height) != (w, h) {
            return Err(at(format!(
                "is for {}x{} images, but the frames are {w}x{h}",
                info.width, info.height
            )));
        }
        let intrinsics = intrinsics_from_matrix(path, &info.k).map_err(|e| at(e.to_string()))?;
        let distortion = named_distortion(&info.distortion_model, &info.d).map_err(at)?;
        let camera = Camera::new(w, h, intrinsics, distortion).map_err(|e| at(e.to_string()))?;
        Ok((camera, format!("sensor_msgs/CameraInfo on {topic}")))
    };
    if let Some(c) = given {
        let s = from_calibration(c, w, h)?;
        return Ok((s.camera, s.source));
    }
    if beside.join("K.txt").is_file() {
        let s = camera_in(beside, w, h, None)?.expect("K.txt is there");
        return Ok((s.camera, s.source));
    }
    if let Some(file) = find_calibration(beside) {
        let c = read_calibration(&file)?;
        // A camera.toml may hold the distortion only: the camera info gives the intrinsics.
        let fallback = match info {
            Some(i) => Some(from_info(i)?.0.intrinsics()),
            None => None,
        };
        let camera = c.camera(w, h, fallback)?;
        return Ok((camera, format!("{} ({})", c.path.display(), c.format)));
    }
    match info {
        Some(i) => from_info(i),
        None => Err(IoError::layout(
            path,
            "the bag has no sensor_msgs/CameraInfo on the image topic's namespace: pass --camera FILE, or put a camera.toml (or K.txt) beside the bag",
        )),
    }
}

impl BagSequence {
    /// The image topic read.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

impl Dataset for BagSequence {
    fn layout(&self) -> Layout {
        match self.bag {
            BagKind::Ros1(_) => Layout::Ros1Bag,
            BagKind::Ros2(_) => Layout::Ros2Bag,
        }
    }
    fn len(&self) -> usize {
        self.timestamps.len()
    }
    fn camera(&self) -> &Camera {
        &self.camera
    }
    fn timestamps(&self) -> &[Timestamp] {
        &self.timestamps
    }
    fn has_timestamps(&self) -> bool {
        true
    }
    fn camera_source(&self) -> String {
        self.camera_source.clone()
    }
    fn ground_truth(&self) -> Option<&[WorldFromCamera]> {
        self.ground_truth.as_deref()
    }
    fn bag_topics(&self) -> &[TopicSummary] {
        &self.topics
    }

    /// Decodes frame `index`, reading on through the bag (or starting over for an earlier one).
    fn frame(&self, index: usize) -> Result<Frame, IoError> {
        if index >= self.len() {
            return Err(IoError::FrameIndex {
                index,
                len: self.len(),
            });
        }
        let path = self.bag.path();
        let mut guard = self
            .stream
            .lock()
            .map_err(|_| IoError::layout(path, "the bag reader failed earlier"))?;
        if guard.as_ref().is_none_or(|(_, next)| *next > index) {
            *guard = None;
            *guard = Some((self.bag.messages()?, 0));
        }
        let (stream, next) = guard.as_mut().expect("started above");
        loop {
            let Some(m) = stream.next() else {
                *guard = None;
                return Err(IoError::layout(
                    path,
                    format!(
                        "the bag ended before frame {index} of {}: it changed since it was opened",
                        self.topic
                    ),
                ));
            };
            let m = match m {
                Ok(m) => m,
                Err(e) => {
                    *guard = None;
                    return Err(e);
                }
            };
            if m.topic != self.topic {
                continue;
            }
            let at = *next;
            *next += 1;
            if at < index {
                continue;
            }
            let image = decode_frame(&m, self.kind).map_err(|e| {
                IoError::layout(path, format!("frame {index} on {}: {e}", self.topic))
            })?;
            let (w, h) = (self.camera.width(), self.camera.height());
            if image.dimensions() != (w, h) {
                return Err(IoError::FrameSize {
                    path: PathBuf::from(self.frame_name(index)),
                    width: w,
                    height: h,
                    found_width: image.width(),
                    found_height: image.height(),
                });
            }
            return Ok(Frame {
                index,
                timestamp: self.timestamps[index].clone(),
                image,
            });
        }
    }

    fn frame_name(&self, index: usize) -> String {
        format!("{} {} #{index}", self.bag.path().display(), self.topic)
    }
}

/// The first frame's stamp [`write_bag`] writes (ns): a EuRoC-sized epoch.
const BAG_FIRST_STAMP_NS: u64 = crate::euroc::EUROC_FIRST_STAMP_NS;

/// Frames encoded in parallel before they are written, in order.
const BATCH: usize = 16;

/// The camera info ROS can state for `camera`, if its model has a ROS name (`plumb_bob`,
/// `equidistant`, none).
fn ros_camera_info(camera: &Camera, stamp: Stamp) -> Option<CameraInfo> {
    let (model, d) = match camera.distortion() {
        Distortion::None => ("plumb_bob", vec![0.0; 5]),
        Distortion::RadialTangential { k1, k2, p1, p2, k3 } => {
            ("plumb_bob", vec![k1, k2, p1, p2, k3])
        }
        Distortion::KannalaBrandt { k1, k2, k3, k4 } => ("equidistant", vec![k1, k2, k3, k4]),
        _ => return None,
    };
    let k = camera.intrinsics();
    Some(CameraInfo {
        stamp,
        width: camera.width(),
        height: camera.height(),
        distortion_model: model.into(),
        d,
        k: [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
    })
}

/// Writes `dataset` as a ROS bag into `dir` (ROS 1: `dir/sequence.bag`; ROS 2: `dir` is the
/// bag folder), its frames stamped from a EuRoC-sized epoch in exact nanoseconds. The camera
/// goes on `/camera/camera_info` when ROS names its model; otherwise a `K.txt` and
/// `camera.toml` beside the bag hold it. `poses.txt` (KITTI) beside it holds the ground truth,
/// when the dataset has one.
pub fn write_bag(
    dataset: &dyn Dataset,
    dir: &Path,
    format: BagFormat,
    images: BagImages,
) -> Result<(), IoError> {
    std::fs::create_dir_all(dir).map_err(|e| IoError::file(dir, e))?;
    if let Some(poses) = dataset.ground_truth() {
        write_atomic(&dir.join("poses.txt"), kitti_string(poses).as_bytes())?;
    }
    let stamps = nanos_from(dataset, BAG_FIRST_STAMP_NS);
    let camera = dataset.camera();
    let info = ros_camera_info(
        camera,
        Stamp::from_nanos(stamps.first().copied().unwrap_or(0)),
    );
    if info.is_none() {
        write_atomic(
            &dir.join("K.txt"),
            k_txt_string(&camera.intrinsics()).as_bytes(),
        )?;
        let toml = camera_toml_string(&camera.distortion());
        write_atomic(&dir.join("camera.toml"), toml.as_bytes())?;
    }
    let mut writer = CameraBagWriter::create(dir, format, images)?;
    for start in (0..dataset.len()).step_by(BATCH) {
        let end = (start + BATCH).min(dataset.len());
        let encoder = writer.frame_encoder();
        let payloads: Vec<Result<Vec<u8>, IoError>> = (start..end)
            .into_par_iter()
            .map(|i| {
                let frame = dataset.frame(i)?;
                encoder.encode(i as u32, Stamp::from_nanos(stamps[i]), &frame.image)
            })
            .collect();
        for (i, payload) in (start..end).zip(payloads) {
            if let (Some(info), 0) = (&info, i) {
                writer.write_camera_info(info)?;
            }
            writer.write_frame(stamps[i], &payload?)?;
        }
    }
    writer.finish()
}

#[cfg(test)]
mod round_trip_tests {
    use monocle_camera::Distortion;

    use crate::round_trip::{assert_round_trip, radial_tangential, Keeps};
    use crate::Layout;
    use monocle_rosbag::{BagFormat, BagImages};

    #[test]
    fn bags_read_back_what_was_written() {
        // ROS names plumb bob and equidistant (camera_info in the bag); the FOV model goes
        // beside the bag as K.txt + camera.toml.
        for (format, layout, inner) in [
            (BagFormat::Ros1, Layout::Ros1Bag, "bag1"),
            (BagFormat::Ros2, Layout::Ros2Bag, "bag2"),
        ] {
            for images in [BagImages::Mono8, BagImages::Png] {
                for distortion in [radial_tangential(), Distortion::Fov { omega: 0.8 }] {
                    let keeps = Keeps {
                        layout,
                        ground_truth: true,
                    };
                    assert_round_trip(distortion, inner, keeps, |d, dir| {
                        super::write_bag(d, dir, format, images)
                    });
                }
            }
        }
    }
}
