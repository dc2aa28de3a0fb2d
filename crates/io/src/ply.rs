//! PLY point clouds (binary little endian).

use std::io::Write;
use std::path::Path;

use nalgebra::Point3;

use crate::IoError;

/// Encodes points (as float32 x, y, z) with optional per-point RGB into a binary PLY.
/// Errors when `colors` does not have one entry per point.
pub fn ply_bytes(points: &[Point3<f64>], colors: Option<&[[u8; 3]]>) -> Result<Vec<u8>, IoError> {
    if let Some(c) = colors {
        if c.len() != points.len() {
            return Err(IoError::Mismatch(format!(
                "PLY: {} colours for {} points",
                c.len(),
                points.len()
            )));
        }
    }
    let mut out = Vec::with_capacity(200 + points.len() * 15);
    let _ = write!(
        out,
        "ply\nformat binary_little_endian 1.0\ncomment written by monocle\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        points.len()
    );
    if colors.is_some() {
        out.extend_from_slice(b"property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    out.extend_from_slice(b"end_header\n");
    for (i, p) in points.iter().enumerate() {
        for v in [p.x, p.y, p.z] {
            out.extend_from_slice(&(v as f32).to_le_bytes());
        }
        if let Some(c) = colors {
            out.extend_from_slice(&c[i]);
        }
    }
    Ok(out)
}

/// Writes a binary little-endian PLY file, atomically ([`crate::atomic`]).
pub fn write_ply(
    path: &Path,
    points: &[Point3<f64>],
    colors: Option<&[[u8; 3]]>,
) -> Result<(), IoError> {
    let bytes = ply_bytes(points, colors)?;
    crate::atomic::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_payload_are_well_formed() {
        let pts = [Point3::new(1.0, 2.0, 3.0), Point3::new(-1.5, 0.25, 8.0)];
        let bytes = ply_bytes(&pts, Some(&[[1, 2, 3], [4, 5, 6]])).unwrap();
        let end = bytes
            .windows(11)
            .position(|w| w == b"end_header\n")
            .unwrap()
            + 11;
        let header = std::str::from_utf8(&bytes[..end]).unwrap();
        assert!(header.contains("element vertex 2") && header.contains("property uchar red"));
        let body = &bytes[end..];
        assert_eq!(body.len(), 2 * 15);
        let y1 = f32::from_le_bytes(body[15 + 4..15 + 8].try_into().unwrap());
        assert_eq!(y1, 0.25);
        assert_eq!(&body[27..30], &[4, 5, 6]);
        assert!(ply_bytes(&pts, Some(&[[1, 2, 3]])).is_err());
        let colour_props = "property uchar red\nproperty uchar green\nproperty uchar blue\n";
        assert_eq!(
            ply_bytes(&pts[..0], None).unwrap().len(),
            end - colour_props.len()
        );
    }
}
