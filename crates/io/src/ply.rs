//! PLY point clouds: written binary little endian; read binary little endian or ASCII.

use std::io::Write;
use std::path::Path;

use nalgebra::Point3;

use crate::IoError;

/// Encodes points (as float32 x, y, z) with optional per-point RGB into a binary PLY.
/// Errors when `colors` does not have one entry per point, or when a coordinate is not a
/// finite float32 (a map file never holds NaN or infinity).
pub fn ply_bytes(points: &[Point3<f64>], colors: Option<&[[u8; 3]]>) -> Result<Vec<u8>, IoError> {
    if let Some(i) = points
        .iter()
        .position(|p| !p.iter().all(|v| (*v as f32).is_finite()))
    {
        return Err(IoError::Mismatch(format!(
            "PLY: point {i} is not finite in float32 ({:?})",
            points[i].coords.as_slice()
        )));
    }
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

/// Reads a PLY point cloud (see [`parse_ply`]).
pub fn read_ply(path: &Path) -> Result<PointCloud, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::file(path, e))?;
    parse_ply(path, &bytes)
}

/// The vertices of a PLY file, with their colours when it has `red`, `green` and `blue`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud {
    /// Vertex positions.
    pub points: Vec<Point3<f64>>,
    /// Per-vertex RGB, when the file has it.
    pub colors: Option<Vec<[u8; 3]>>,
}

/// A scalar property type of the PLY header, by its size in bytes.
fn scalar_size(ty: &str) -> Option<usize> {
    Some(match ty {
        "char" | "uchar" | "int8" | "uint8" => 1,
        "short" | "ushort" | "int16" | "uint16" => 2,
        "int" | "uint" | "int32" | "uint32" | "float" | "float32" => 4,
        "double" | "float64" => 8,
        _ => return None,
    })
}

/// One little-endian scalar of type `ty` as f64.
fn scalar_le(ty: &str, b: &[u8]) -> f64 {
    let a = |n: usize| -> [u8; 8] {
        let mut x = [0u8; 8];
        x[..n].copy_from_slice(&b[..n]);
        x
    };
    match ty {
        "char" | "int8" => f64::from(b[0] as i8),
        "uchar" | "uint8" => f64::from(b[0]),
        "short" | "int16" => f64::from(i16::from_le_bytes([b[0], b[1]])),
        "ushort" | "uint16" => f64::from(u16::from_le_bytes([b[0], b[1]])),
        "int" | "int32" => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        "uint" | "uint32" => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        "float" | "float32" => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        _ => f64::from_le_bytes(a(8)),
    }
}

/// Parses a PLY file whose first element is `vertex` with scalar properties including `x`,
/// `y`, `z` (and optionally `red`, `green`, `blue`), in `ascii 1.0` or
/// `binary_little_endian 1.0`; later elements (faces) are ignored. The vertex count is
/// checked against what the file holds before anything is allocated for it.
pub fn parse_ply(path: &Path, bytes: &[u8]) -> Result<PointCloud, IoError> {
    let bad = |line: usize, m: String| IoError::parse(path, line, m);
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .ok_or_else(|| bad(1, "no 'end_header' line".into()))?;
    let header =
        std::str::from_utf8(&bytes[..end]).map_err(|_| bad(1, "the header is not text".into()))?;
    let body = &bytes[end + 11..];
    let mut lines = header.lines().enumerate();
    if lines.next().map(|(_, l)| l.trim()) != Some("ply") {
        return Err(bad(1, "not a PLY file (no 'ply' first line)".into()));
    }
    let mut binary = None;
    let mut count: Option<usize> = None;
    let mut props: Vec<(String, String)> = Vec::new();
    let mut in_vertex = false;
    for (i, line) in lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", "ascii", "1.0"] => binary = Some(false),
            ["format", "binary_little_endian", "1.0"] => binary = Some(true),
            ["format", other, ..] => {
                return Err(bad(i + 1, format!("unsupported PLY format '{other}'")))
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, n] => {
                if count.is_some() {
                    in_vertex = false;
                    continue;
                }
                if *name != "vertex" {
                    return Err(bad(
                        i + 1,
                        format!("the first element is '{name}', not 'vertex'"),
                    ));
                }
                count = Some(
                    n.parse()
                        .map_err(|_| bad(i + 1, format!("'{n}' is not a vertex count")))?,
                );
                in_vertex = true;
            }
            ["property", "list", ..] if in_vertex => {
                return Err(bad(
                    i + 1,
                    "list properties of vertices are not supported".into(),
                ))
            }
            ["property", ty, name] if in_vertex => {
                if scalar_size(ty).is_none() {
                    return Err(bad(i + 1, format!("unknown property type '{ty}'")));
                }
                props.push((ty.to_string(), name.to_string()));
            }
            ["property", ..] if !in_vertex => {}
            _ => return Err(bad(i + 1, format!("malformed header line '{line}'"))),
        }
    }
    let binary = binary.ok_or_else(|| bad(1, "no 'format' line".into()))?;
    let count = count.ok_or_else(|| bad(1, "no 'element vertex' line".into()))?;
    let index = |n: &str| props.iter().position(|(_, p)| p == n);
    let (Some(x), Some(y), Some(z)) = (index("x"), index("y"), index("z")) else {
        return Err(bad(1, "the vertices have no x, y and z".into()));
    };
    let rgb = match (index("red"), index("green"), index("blue")) {
        (Some(r), Some(g), Some(b)) => Some([r, g, b]),
        _ => None,
    };
    let mut values = vec![0.0; props.len()];
    let mut cloud = PointCloud::default();
    let push = |v: &[f64], cloud: &mut PointCloud| {
        cloud.points.push(Point3::new(v[x], v[y], v[z]));
        if let Some([r, g, b]) = rgb {
            let c = |k: usize| v[k].clamp(0.0, 255.0) as u8;
            cloud
                .colors
                .get_or_insert_with(Vec::new)
                .push([c(r), c(g), c(b)]);
        }
    };
    if binary {
        let sizes: Vec<usize> = props.iter().filter_map(|(t, _)| scalar_size(t)).collect();
        let record: usize = sizes.iter().sum();
        if record == 0 || count > body.len() / record {
            return Err(bad(1, format!("{count} vertices of {record} bytes do not fit in the {} bytes after the header", body.len())));
        }
        cloud.points.reserve(count);
        for chunk in body.chunks_exact(record).take(count) {
            let mut at = 0;
            for (k, (ty, _)) in props.iter().enumerate() {
                values[k] = scalar_le(ty, &chunk[at..]);
                at += sizes[k];
            }
            push(&values, &mut cloud);
        }
    } else {
        let text =
            std::str::from_utf8(body).map_err(|_| bad(1, "the ASCII body is not text".into()))?;
        let header_lines = header.lines().count() + 1;
        let mut rows = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        for _ in 0..count {
            let Some((i, row)) = rows.next() else {
                return Err(bad(
                    1,
                    format!("the header announces {count} vertices, the file holds fewer"),
                ));
            };
            let line = header_lines + i + 1;
            let mut words = row.split_whitespace();
            for v in values.iter_mut() {
                let w = words
                    .next()
                    .ok_or_else(|| bad(line, format!("a vertex needs {} values", props.len())))?;
                *v = w
                    .parse()
                    .map_err(|_| bad(line, format!("'{w}' is not a number")))?;
            }
            push(&values, &mut cloud);
        }
    }
    if cloud
        .points
        .iter()
        .any(|p| !p.coords.iter().all(|v| v.is_finite()))
    {
        return Err(bad(1, "a vertex is not finite".into()));
    }
    Ok(cloud)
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

    #[test]
    fn written_clouds_read_back_and_ascii_reads_too() {
        let pts = vec![Point3::new(1.0, 2.0, 3.0), Point3::new(-1.5, 0.25, 8.0)];
        let colors = vec![[1, 2, 3], [4, 5, 6]];
        let p = Path::new("map.ply");
        let back = parse_ply(p, &ply_bytes(&pts, Some(&colors)).unwrap()).unwrap();
        assert_eq!(
            back,
            PointCloud {
                points: pts.clone(),
                colors: Some(colors)
            }
        );
        assert_eq!(
            parse_ply(p, &ply_bytes(&pts, None).unwrap())
                .unwrap()
                .points,
            pts
        );
        let ascii = "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n1 2 3\n-1.5 0.25 8\n";
        assert_eq!(parse_ply(p, ascii.as_bytes()).unwrap().points, pts);
        let huge = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
        let e = parse_ply(p, huge.as_bytes()).unwrap_err().to_string();
        assert!(e.contains("do not fit"), "{e}");
    }
}
