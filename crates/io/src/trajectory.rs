//! Trajectory files.
//!
//! - TUM: `timestamp tx ty tz qx qy qz qw` per line, camera-to-world; `#` starts a comment.
//! - KITTI: the 12 numbers of the row-major 3x4 camera-to-world matrix `[R | t]` per line.
//!
//! Timestamps are written exactly as they were read ([`Timestamp`] keeps the text). Numbers
//! are written in Rust's shortest round-trip form, so reading a written file gives back the
//! same translations and matrices bit for bit (TUM rotations pass through a quaternion and
//! come back to within a few ulps).

use std::fmt::Write as _;
use std::path::Path;

use monocle_geometry::pose::rotation_from_matrix;
use monocle_geometry::WorldFromCamera;
use nalgebra::{Matrix3x4, Quaternion, Rotation3, UnitQuaternion, Vector3};

use crate::text::{parse_numbers, read_text};
use crate::{IoError, Timestamp};

/// Tolerance on `RᵀR − I` when reading rotations from files printed with few digits.
pub const ROTATION_TOLERANCE: f64 = 1e-3;

/// A camera pose with its timestamp (as the dataset wrote it, or the frame index when there
/// is none).
#[derive(Debug, Clone, PartialEq)]
pub struct StampedPose {
    /// Exactly as read; [`Timestamp::value`] gives seconds for TUM and EuRoC files.
    pub timestamp: Timestamp,
    /// Camera-to-world.
    pub pose: WorldFromCamera,
}

fn write_file(path: &Path, text: &str) -> Result<(), IoError> {
    crate::atomic::write_atomic(path, text.as_bytes())
}

/// The TUM text of a trajectory.
pub fn tum_string(poses: &[StampedPose]) -> String {
    let mut s = String::with_capacity(poses.len() * 120);
    for p in poses {
        let t = p.pose.translation();
        let q = UnitQuaternion::from_rotation_matrix(p.pose.rotation());
        // A canonical sign (qw ≥ 0) keeps files comparable.
        let q = if q.w < 0.0 {
            -q.into_inner()
        } else {
            q.into_inner()
        };
        let _ = writeln!(
            s,
            "{} {} {} {} {} {} {} {}",
            p.timestamp, t.x, t.y, t.z, q.i, q.j, q.k, q.w
        );
    }
    s
}

/// Writes a TUM trajectory; refuses one with a non-finite number, naming the pose.
pub fn write_tum(path: &Path, poses: &[StampedPose]) -> Result<(), IoError> {
    check_finite(path, poses.iter().map(|p| &p.pose))?;
    write_file(path, &tum_string(poses))
}

/// A trajectory file never holds NaN or infinity: the first non-finite pose is an error that
/// names the file and the pose, and nothing is written.
fn check_finite<'a>(
    path: &Path,
    poses: impl Iterator<Item = &'a WorldFromCamera>,
) -> Result<(), IoError> {
    for (i, p) in poses.enumerate() {
        let finite = p.translation().iter().all(|v| v.is_finite())
            && p.rotation().matrix().iter().all(|v| v.is_finite());
        if !finite {
            return Err(IoError::Mismatch(format!(
                "{}: pose {i} is not finite ({:?}); no trajectory with a non-finite number is written",
                path.display(),
                p.translation().as_slice()
            )));
        }
    }
    Ok(())
}

/// The first field of a line (fields end at whitespace or a comma) and the rest.
fn first_field(line: &str) -> (&str, &str) {
    let line = line.trim_start();
    line.split_once(|c: char| c.is_whitespace() || c == ',')
        .map(|(a, b)| (a.trim_end(), b))
        .unwrap_or((line, ""))
}

/// The timestamp in `field`, naming the line when it is not a finite decimal number.
fn parse_timestamp(path: &Path, line: usize, field: &str) -> Result<Timestamp, IoError> {
    Timestamp::parse(field).ok_or_else(|| {
        IoError::parse(
            path,
            line,
            format!("timestamp '{field}' is not a finite decimal number"),
        )
    })
}

/// A camera-to-world pose from a quaternion that must be unit (within `ROTATION_TOLERANCE`)
/// and a translation; `path` and `line` name the source in errors.
fn pose_from_quaternion(
    path: &Path,
    line: usize,
    q: Quaternion<f64>,
    t: Vector3<f64>,
) -> Result<WorldFromCamera, IoError> {
    let n = q.norm();
    if (n - 1.0).abs() > ROTATION_TOLERANCE {
        return Err(IoError::parse(
            path,
            line,
            format!("quaternion norm is {n}, not 1"),
        ));
    }
    Ok(WorldFromCamera::from_parts(
        UnitQuaternion::new_normalize(q).to_rotation_matrix(),
        t,
    ))
}

/// Reads a TUM trajectory.
pub fn read_tum(path: &Path) -> Result<Vec<StampedPose>, IoError> {
    parse_tum(path, &read_text(path)?)
}

/// Parses TUM text; `path` names the source in errors.
pub fn parse_tum(path: &Path, text: &str) -> Result<Vec<StampedPose>, IoError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (stamp, rest) = first_field(line);
        let timestamp = parse_timestamp(path, i + 1, stamp)?;
        let v = parse_numbers(path, i + 1, rest)?;
        if v.len() != 7 {
            let kitti = if v.len() + 1 == 12 {
                " (a KITTI line: the file mixes formats)"
            } else {
                ""
            };
            return Err(IoError::parse(
                path,
                i + 1,
                format!(
                    "a TUM line needs 8 numbers (timestamp tx ty tz qx qy qz qw), found {}{kitti}",
                    v.len() + 1
                ),
            ));
        }
        let q = Quaternion::new(v[6], v[3], v[4], v[5]);
        out.push(StampedPose {
            timestamp,
            pose: pose_from_quaternion(path, i + 1, q, Vector3::new(v[0], v[1], v[2]))?,
        });
    }
    Ok(out)
}

/// The KITTI text of a trajectory.
pub fn kitti_string(poses: &[WorldFromCamera]) -> String {
    let mut s = String::with_capacity(poses.len() * 200);
    for p in poses {
        let m = p.to_matrix3x4();
        for r in 0..3 {
            for c in 0..4 {
                if r + c > 0 {
                    s.push(' ');
                }
                let _ = write!(s, "{}", m[(r, c)]);
            }
        }
        s.push('\n');
    }
    s
}

/// Writes a KITTI trajectory.
pub fn write_kitti(path: &Path, poses: &[WorldFromCamera]) -> Result<(), IoError> {
    check_finite(path, poses.iter())?;
    write_file(path, &kitti_string(poses))
}

/// Reads a KITTI trajectory (e.g. a `poses.txt`).
pub fn read_kitti(path: &Path) -> Result<Vec<WorldFromCamera>, IoError> {
    parse_kitti(path, &read_text(path)?)
}

/// Parses KITTI text; `path` names the source in errors.
pub fn parse_kitti(path: &Path, text: &str) -> Result<Vec<WorldFromCamera>, IoError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() || line.trim_start().starts_with('#') {
            continue;
        }
        let v = parse_numbers(path, i + 1, line)?;
        if v.len() != 12 {
            return Err(IoError::parse(
                path,
                i + 1,
                format!(
                    "a KITTI pose line needs 12 numbers (3x4 row-major), found {}",
                    v.len()
                ),
            ));
        }
        let m = Matrix3x4::from_row_slice(&v);
        let r = m.fixed_view::<3, 3>(0, 0).into_owned();
        let rotation: Rotation3<f64> = rotation_from_matrix(&r, ROTATION_TOLERANCE)
            .map_err(|e| IoError::parse(path, i + 1, e.to_string()))?;
        out.push(WorldFromCamera::from_parts(
            rotation,
            Vector3::new(v[3], v[7], v[11]),
        ));
    }
    Ok(out)
}

/// Reads a EuRoC ground-truth CSV (`timestamp[ns], p_x, p_y, p_z, q_w, q_x, q_y, q_z, …`,
/// body-to-world); timestamps become seconds and extra columns are ignored.
pub fn read_euroc(path: &Path) -> Result<Vec<StampedPose>, IoError> {
    parse_euroc(path, &read_text(path)?)
}

/// Parses EuRoC CSV text; `path` names the source in errors.
pub fn parse_euroc(path: &Path, text: &str) -> Result<Vec<StampedPose>, IoError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (stamp, rest) = first_field(line);
        let ns = parse_timestamp(path, i + 1, stamp)?;
        let v = parse_numbers(path, i + 1, rest)?;
        if v.len() < 7 {
            return Err(IoError::parse(
                path,
                i + 1,
                format!(
                    "a EuRoC line needs at least 8 numbers (timestamp px py pz qw qx qy qz), found {}",
                    v.len() + 1
                ),
            ));
        }
        // Exact decimal seconds as text; the f64 is the one evo computes.
        let timestamp = ns.scaled(-9, ns.value() * 1e-9).ok_or_else(|| {
            IoError::parse(path, i + 1, format!("timestamp '{ns}' is out of range"))
        })?;
        let q = Quaternion::new(v[3], v[4], v[5], v[6]);
        out.push(StampedPose {
            timestamp,
            pose: pose_from_quaternion(path, i + 1, q, Vector3::new(v[0], v[1], v[2]))?,
        });
    }
    Ok(out)
}

/// A trajectory file of any supported format: `.csv` is EuRoC; otherwise 12 numbers per line
/// is KITTI (stamped by line index) and 8 is TUM. The boolean says whether the file carries
/// its own timestamps.
pub fn read_trajectory(path: &Path) -> Result<(Vec<StampedPose>, bool), IoError> {
    let text = read_text(path)?;
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
    {
        return Ok((parse_euroc(path, &text)?, true));
    }
    let first = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .find(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    // The format is the first pose line's: its count of numbers (separated by white space
    // or commas) says which; any other count is named with what each format has.
    let fields = first.map_or(0, |(_, l)| {
        l.split(|c: char| c.is_whitespace() || c == ',')
            .filter(|f| !f.is_empty())
            .count()
    });
    match (first, fields) {
        (Some(_), 8) | (None, _) => {}
        (Some(_), 12) => {}
        (Some((line, _)), n) => {
            return Err(IoError::parse(
                path,
                line,
                format!(
                    "{n} numbers: not a trajectory format monocle reads (TUM: 8 per line, timestamp tx ty tz qx qy qz qw; KITTI: 12, the 3x4 pose matrix row by row; EuRoC: a .csv file)"
                ),
            ))
        }
    }
    if fields == 12 {
        let poses = parse_kitti(path, &text)?;
        let stamped = poses
            .into_iter()
            .enumerate()
            .map(|(i, pose)| StampedPose {
                timestamp: Timestamp::from_index(i),
                pose,
            })
            .collect();
        return Ok((stamped, false));
    }
    Ok((parse_tum(path, &text)?, true))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn pose(a: [f64; 6]) -> WorldFromCamera {
        WorldFromCamera::from_parts(
            Rotation3::new(Vector3::new(a[0], a[1], a[2])),
            Vector3::new(a[3], a[4], a[5]) * 100.0,
        )
    }

    proptest! {
        #[test]
        fn kitti_round_trips_exactly(a in prop::collection::vec(prop::array::uniform6(-3.0..3.0f64), 1..20)) {
            let poses: Vec<_> = a.iter().map(|x| pose(*x)).collect();
            let back = parse_kitti(Path::new("t.kitti"), &kitti_string(&poses)).unwrap();
            prop_assert_eq!(back, poses);
        }

        #[test]
        fn tum_round_trips(a in prop::collection::vec(prop::array::uniform6(-3.0..3.0f64), 1..20), t0 in 0.0..2e9f64) {
            let poses: Vec<_> = a.iter().enumerate().map(|(i, x)| StampedPose { timestamp: Timestamp::from_seconds(t0 + i as f64 * 0.1).unwrap(), pose: pose(*x) }).collect();
            let text = tum_string(&poses);
            let back = parse_tum(Path::new("t.tum"), &text).unwrap();
            prop_assert_eq!(back.len(), poses.len());
            for (b, p) in back.iter().zip(&poses) {
                prop_assert_eq!(b.timestamp.as_str(), p.timestamp.as_str());
                prop_assert_eq!(b.pose.translation(), p.pose.translation());
                // Through a quaternion and back: equal to a few ulps.
                prop_assert!((b.pose.rotation().matrix() - p.pose.rotation().matrix()).abs().max() < 4e-15);
            }
        }
    }

    #[test]
    fn a_trajectory_file_says_what_it_is_or_what_it_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let kitti = dir.path().join("poses.txt");
        // Comma-separated KITTI, after a comment.
        std::fs::write(
            &kitti,
            "# poses\n1,0,0,0,0,1,0,0,0,0,1,0\n1,0,0,1,0,1,0,0,0,0,1,0\n",
        )
        .unwrap();
        let (poses, stamped) = read_trajectory(&kitti).unwrap();
        assert!(!stamped && poses.len() == 2);
        std::fs::write(&kitti, "0 1 0 0 0 0 1 0 0 0 0 1 0\n").unwrap();
        let e = read_trajectory(&kitti).unwrap_err().to_string();
        assert!(
            e.contains("poses.txt:1: 13 numbers") && e.contains("KITTI: 12"),
            "{e}"
        );
        let tum = dir.path().join("t.tum");
        std::fs::write(&tum, "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 1 0 0 0 0 1\n").unwrap();
        let e = read_trajectory(&tum).unwrap_err().to_string();
        assert!(e.contains("t.tum:2") && e.contains("a KITTI line"), "{e}");
    }

    #[test]
    fn malformed_lines_are_named() {
        let e = parse_kitti(
            Path::new("poses.txt"),
            "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n",
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("poses.txt:2") && e.to_string().contains("found 11"),
            "{e}"
        );
        let e = parse_kitti(Path::new("p"), "2 0 0 0 0 1 0 0 0 0 1 0\n").unwrap_err();
        assert!(e.to_string().contains("rotation"), "{e}");
        let e = parse_tum(
            Path::new("a.tum"),
            "# c\n0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 x\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("a.tum:3"), "{e}");
        assert!(parse_tum(Path::new("a.tum"), "0 0 0 0 0 0 0 3\n").is_err());
    }

    #[test]
    fn euroc_csv_reads_nanoseconds_and_ignores_extra_columns() {
        let text = "#timestamp, p_x, p_y, p_z, q_w, q_x, q_y, q_z, v_x\n1403636579758555392,4.68,-1.78,0.78,0.534,-0.153,-0.827,-0.082,0.1\n";
        let p = parse_euroc(Path::new("data.csv"), text).unwrap();
        assert_eq!(p.len(), 1);
        assert!((p[0].timestamp.value() - 1_403_636_579.758_555_4).abs() < 1e-6);
        assert_eq!(p[0].timestamp.as_str(), "1403636579.758555392");
        assert_eq!(p[0].pose.translation().x, 4.68);
        assert!(parse_euroc(Path::new("data.csv"), "1,2,3\n").is_err());
    }
}
