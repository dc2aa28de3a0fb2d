//! The ROS 2 messages a VO run is seen through, CDR-encoded, with the `ros2msg` definitions
//! MCAP viewers (Foxglove, Lichtblick) and `ros2 bag` decode them by:
//! `geometry_msgs/PoseStamped`, `nav_msgs/Path`, `tf2_msgs/TFMessage` and
//! `sensor_msgs/PointCloud2` (x, y, z as float32).

use crate::messages::{Encoder, Stamp, Wire};

/// A rigid pose: position and unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseData {
    pub position: [f64; 3],
    pub orientation: [f64; 4],
}

fn pose(e: &mut Encoder, p: &PoseData) {
    p.position.iter().for_each(|v| e.f64(*v));
    p.orientation.iter().for_each(|v| e.f64(*v));
}

/// A `geometry_msgs/PoseStamped`.
pub fn encode_pose_stamped(stamp: Stamp, frame_id: &str, p: &PoseData) -> Vec<u8> {
    let mut e = Encoder::new(Wire::Cdr);
    e.header(0, stamp, frame_id);
    pose(&mut e, p);
    e.finish()
}

/// A `nav_msgs/Path` of stamped poses, all in `frame_id`.
pub fn encode_path(stamp: Stamp, frame_id: &str, poses: &[(Stamp, PoseData)]) -> Vec<u8> {
    let mut e = Encoder::new(Wire::Cdr);
    e.header(0, stamp, frame_id);
    e.u32(poses.len() as u32);
    for (s, p) in poses {
        e.header(0, *s, frame_id);
        pose(&mut e, p);
    }
    e.finish()
}

/// A `tf2_msgs/TFMessage` with one transform: `child` in `parent` (the pose of the child's
/// frame in the parent's).
pub fn encode_tf(stamp: Stamp, parent: &str, child: &str, p: &PoseData) -> Vec<u8> {
    let mut e = Encoder::new(Wire::Cdr);
    e.u32(1);
    e.header(0, stamp, parent);
    e.string(child);
    pose(&mut e, p);
    e.finish()
}

/// `sensor_msgs/PointField`'s code of a float32.
const FLOAT32: u8 = 7;

/// A `sensor_msgs/PointCloud2` of `points` (one row; fields x, y, z as little-endian float32).
pub fn encode_point_cloud2(stamp: Stamp, frame_id: &str, points: &[[f32; 3]]) -> Vec<u8> {
    let mut e = Encoder::new(Wire::Cdr);
    e.header(0, stamp, frame_id);
    e.u32(1);
    e.u32(points.len() as u32);
    e.u32(3);
    for (i, name) in ["x", "y", "z"].iter().enumerate() {
        e.string(name);
        e.u32(4 * i as u32);
        e.u8(FLOAT32);
        e.u32(1);
    }
    e.u8(0); // is_bigendian
    e.u32(12);
    e.u32(12 * points.len() as u32);
    let data: Vec<u8> = points
        .iter()
        .flat_map(|p| p.iter().flat_map(|v| v.to_le_bytes()))
        .collect();
    e.bytes(&data);
    e.u8(1); // is_dense
    e.finish()
}

const SEPARATOR: &str =
    "================================================================================\n";

const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const TIME: &str = "int32 sec\nuint32 nanosec\n";
const POSE: &str = "Point position\nQuaternion orientation\n";
const POINT: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";

/// A `ros2msg` definition: the message's own text, then each dependency's under a separator.
fn definition(main: &str, deps: &[(&str, &str)]) -> String {
    let mut s = main.to_string();
    for (name, text) in deps {
        s += SEPARATOR;
        s += &format!("MSG: {name}\n{text}");
    }
    s
}

/// `geometry_msgs/msg/PoseStamped`'s definition.
pub fn pose_stamped_definition() -> String {
    definition(
        "std_msgs/Header header\nPose pose\n",
        &[
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
            ("geometry_msgs/Pose", POSE),
            ("geometry_msgs/Point", POINT),
            ("geometry_msgs/Quaternion", QUATERNION),
        ],
    )
}

/// `nav_msgs/msg/Path`'s definition.
pub fn path_definition() -> String {
    definition(
        "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
        &[
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
            (
                "geometry_msgs/PoseStamped",
                "std_msgs/Header header\nPose pose\n",
            ),
            ("geometry_msgs/Pose", POSE),
            ("geometry_msgs/Point", POINT),
            ("geometry_msgs/Quaternion", QUATERNION),
        ],
    )
}

/// `tf2_msgs/msg/TFMessage`'s definition.
pub fn tf_definition() -> String {
    definition(
        "geometry_msgs/TransformStamped[] transforms\n",
        &[
            (
                "geometry_msgs/TransformStamped",
                "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
            ),
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
            (
                "geometry_msgs/Transform",
                "Vector3 translation\nQuaternion rotation\n",
            ),
            ("geometry_msgs/Vector3", POINT),
            ("geometry_msgs/Quaternion", QUATERNION),
        ],
    )
}

/// `sensor_msgs/msg/CompressedImage`'s definition.
pub fn compressed_image_definition() -> String {
    definition(
        "std_msgs/Header header\nstring format\nuint8[] data\n",
        &[
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
        ],
    )
}

/// `sensor_msgs/msg/PointCloud2`'s definition.
pub fn point_cloud2_definition() -> String {
    definition(
        "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n",
        &[
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
            (
                "sensor_msgs/PointField",
                "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n",
            ),
        ],
    )
}
