//! A map as bytes: what a run remembers (its keyframes' poses, and at each its descriptors
//! and the landmarks they see; the camera and the configuration that built it), in a versioned and checked layout that any
//! later run can read back or refuse with a clear reason.
//!
//! The layout is our own, little-endian and written out field by field (`docs/map.md` gives
//! it), rather than a serde format's: a derived encoding changes whenever a struct does,
//! silently, and a map file must stay readable by the version that wrote it.
//!
//! ```text
//! magic "MONOCLEM" | version u32 | payload length u64 | payload | SHA-256 of the payload
//! ```

use monocle_features::Descriptor;
use monocle_geometry::{Pose, WorldFromCamera};
use nalgebra::{Matrix3x4, Point3};
use sha2::{Digest, Sha256};

/// The first eight bytes of every map file.
pub const MAGIC: [u8; 8] = *b"MONOCLEM";
/// The layout this version writes and reads.
pub const VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 8;
const CHECKSUM: usize = 32;
/// How far from orthonormal a saved rotation may be (it was one when written).
const ROTATION_TOLERANCE: f64 = 1e-6;

/// One keyframe of a saved map.
#[derive(Debug, Clone, PartialEq)]
pub struct SavedKeyframe {
    /// Its frame in the run that built the map.
    pub frame: usize,
    /// Its pose in the map's world (the run's final, corrected pose).
    pub world_from_camera: WorldFromCamera,
    /// Its descriptors …
    pub descriptors: Vec<Descriptor>,
    /// … and per descriptor the landmark seen, in the keyframe's camera frame.
    pub points: Vec<Option<Point3<f64>>>,
}

/// A saved map.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SavedMap {
    /// The camera the map was built with: its identity (`Camera::identity`: size, model and
    /// every parameter, exactly); a run refuses a map of another camera by comparing these.
    pub camera: String,
    /// The configuration that built it (TOML).
    pub config: String,
    /// Its keyframes, in the order they were taken.
    pub keyframes: Vec<SavedKeyframe>,
}

/// Why bytes are not a map this version reads.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapFormatError {
    /// Not a monocle map at all.
    #[error("not a monocle map (it does not begin with \"MONOCLEM\")")]
    NotAMap,
    /// A map of another layout version.
    #[error("a monocle map of format version {found}; this monocle reads version {VERSION}")]
    Version {
        /// The file's version.
        found: u32,
    },
    /// Shorter than it says it is.
    #[error("truncated: {got} bytes where the header promises {expected}")]
    Truncated {
        /// Bytes the header and payload length call for.
        expected: u64,
        /// Bytes there are.
        got: u64,
    },
    /// The payload is not the one the checksum was taken of.
    #[error("corrupt: the payload's SHA-256 does not match the one stored")]
    Checksum,
    /// Checked, yet not decodable (written by a faulty writer).
    #[error("malformed payload at byte {offset}: {what}")]
    Malformed {
        /// Offset into the payload.
        offset: usize,
        /// What was wrong.
        what: &'static str,
    },
}

impl SavedMap {
    /// The map as bytes: header, payload, checksum.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut payload = Vec::new();
        put_str(&mut payload, &self.camera);
        put_str(&mut payload, &self.config);
        put_u64(&mut payload, self.keyframes.len() as u64);
        for k in &self.keyframes {
            put_u64(&mut payload, k.frame as u64);
            let m = k.world_from_camera.to_matrix3x4();
            for r in 0..3 {
                for c in 0..4 {
                    put_f64(&mut payload, m[(r, c)]);
                }
            }
            put_u64(&mut payload, k.descriptors.len() as u64);
            for (d, p) in k.descriptors.iter().zip(&k.points) {
                for w in d.0 {
                    put_u64(&mut payload, w);
                }
                payload.push(p.is_some() as u8);
                for v in p.map_or([0.0; 3], |p| [p.x, p.y, p.z]) {
                    put_f64(&mut payload, v);
                }
            }
        }
        let mut bytes = Vec::with_capacity(HEADER + payload.len() + CHECKSUM);
        bytes.extend_from_slice(&MAGIC);
        bytes.extend_from_slice(&VERSION.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&payload);
        bytes.extend_from_slice(&Sha256::digest(&payload));
        bytes
    }

    /// Whether the map was built with the camera whose identity (`Camera::identity`, exact
    /// size, model and parameters) is `camera`; the refusal says both.
    pub fn check_camera(&self, camera: &str) -> Result<(), String> {
        if self.camera == camera {
            return Ok(());
        }
        Err(format!(
            "built with the camera `{}`, not `{camera}`",
            self.camera
        ))
    }

    /// Reads a map from `bytes`, checking magic, version, length and checksum first; any
    /// bytes give a map or an error, never a panic.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, MapFormatError> {
        if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
            return Err(MapFormatError::NotAMap);
        }
        let truncated = |expected: u64| MapFormatError::Truncated {
            expected,
            got: bytes.len() as u64,
        };
        if bytes.len() < HEADER {
            return Err(truncated(HEADER as u64));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != VERSION {
            return Err(MapFormatError::Version { found: version });
        }
        let length = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        let expected = length.saturating_add((HEADER + CHECKSUM) as u64);
        if (bytes.len() as u64) < expected {
            return Err(truncated(expected));
        }
        let payload = &bytes[HEADER..HEADER + length as usize];
        let stored = &bytes[HEADER + length as usize..expected as usize];
        if Sha256::digest(payload).as_slice() != stored {
            return Err(MapFormatError::Checksum);
        }
        decode(&mut Reader {
            bytes: payload,
            at: 0,
        })
    }
}

fn decode(r: &mut Reader) -> Result<SavedMap, MapFormatError> {
    let camera = r.string()?;
    let config = r.string()?;
    // Each count is checked against the bytes left before anything is allocated for it.
    let n = r.count(8 + 96 + 8)?;
    let mut keyframes = Vec::with_capacity(n);
    for _ in 0..n {
        let frame = r.u64()? as usize;
        let mut m = Matrix3x4::zeros();
        for i in 0..12 {
            m[(i / 4, i % 4)] = r.finite()?;
        }
        let world_from_camera =
            Pose::from_matrix3x4(&m, ROTATION_TOLERANCE).map_err(|_| r.error("not a pose"))?;
        let world_from_camera = world_from_camera.renormalised();
        let count = r.count(32 + 1 + 24)?;
        let mut descriptors = Vec::with_capacity(count);
        let mut points = Vec::with_capacity(count);
        for _ in 0..count {
            descriptors.push(Descriptor([r.u64()?, r.u64()?, r.u64()?, r.u64()?]));
            let has_point = match r.take(1)?[0] {
                0 => false,
                1 => true,
                _ => return Err(r.error("a point flag other than 0 or 1")),
            };
            let p = Point3::new(r.finite()?, r.finite()?, r.finite()?);
            points.push(has_point.then_some(p));
        }
        keyframes.push(SavedKeyframe {
            frame,
            world_from_camera,
            descriptors,
            points,
        });
    }
    if r.at != r.bytes.len() {
        return Err(r.error("bytes after the keyframes"));
    }
    Ok(SavedMap {
        camera,
        config,
        keyframes,
    })
}

fn put_u64(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_f64(out: &mut Vec<u8>, v: f64) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    put_u64(out, s.len() as u64);
    out.extend_from_slice(s.as_bytes());
}

/// A cursor over the payload whose every read is bounds-checked.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn error(&self, what: &'static str) -> MapFormatError {
        MapFormatError::Malformed {
            offset: self.at,
            what,
        }
    }

    fn take(&mut self, n: usize) -> Result<&[u8], MapFormatError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or(self.error("ends early"))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u64(&mut self) -> Result<u64, MapFormatError> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }

    fn finite(&mut self) -> Result<f64, MapFormatError> {
        let v = f64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes"));
        v.is_finite()
            .then_some(v)
            .ok_or(self.error("a number that is not finite"))
    }

    /// A count of records of at least `record` bytes each, which must fit in what is left.
    fn count(&mut self, record: usize) -> Result<usize, MapFormatError> {
        let n = self.u64()?;
        let left = (self.bytes.len() - self.at) as u64;
        if n.saturating_mul(record as u64) > left {
            return Err(self.error("a count larger than the bytes left"));
        }
        Ok(n as usize)
    }

    fn string(&mut self) -> Result<String, MapFormatError> {
        let n = self.count(1)?;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| self.error("text that is not UTF-8"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Vector3};
    use proptest::prelude::*;

    fn map() -> SavedMap {
        let pose = |i: f64| {
            Pose::from_parts(
                Rotation3::from_euler_angles(0.1 * i, -0.2, 0.3),
                Vector3::new(i, 2.0, -3.5),
            )
        };
        SavedMap {
            camera: "640x480 pinhole fx 480 fy 480 cx 319.5 cy 239.5".into(),
            config: "seed = 0\n".into(),
            keyframes: (0..3)
                .map(|i| SavedKeyframe {
                    frame: 10 * i,
                    world_from_camera: pose(i as f64),
                    descriptors: vec![Descriptor([i as u64, u64::MAX, 7, 1 << 63]); 2],
                    points: vec![Some(Point3::new(0.5, -1.0, 8.25)), None],
                })
                .collect(),
        }
    }

    #[test]
    fn a_map_reads_back_as_written() {
        let m = map();
        let back = SavedMap::from_bytes(&m.to_bytes()).unwrap();
        assert_eq!(back.camera, m.camera);
        assert_eq!(back.config, m.config);
        for (a, b) in back.keyframes.iter().zip(&m.keyframes) {
            assert_eq!(
                (a.frame, &a.descriptors, &a.points),
                (b.frame, &b.descriptors, &b.points)
            );
            let d = a.world_from_camera.to_matrix3x4() - b.world_from_camera.to_matrix3x4();
            assert!(d.norm() < 1e-12);
        }
        assert_eq!(
            SavedMap::from_bytes(&SavedMap::default().to_bytes()).unwrap(),
            SavedMap::default()
        );
    }

    #[test]
    fn a_damaged_file_is_refused_with_its_reason() {
        let bytes = map().to_bytes();
        for cut in [0, 5, 8, 19, 20, bytes.len() / 2, bytes.len() - 1] {
            let e = SavedMap::from_bytes(&bytes[..cut]).unwrap_err();
            let want_truncated = cut >= MAGIC.len();
            assert_eq!(
                matches!(e, MapFormatError::Truncated { .. }),
                want_truncated,
                "{cut}: {e}"
            );
        }
        let mut flipped = bytes.clone();
        flipped[HEADER + 40] ^= 1;
        assert_eq!(
            SavedMap::from_bytes(&flipped),
            Err(MapFormatError::Checksum)
        );
        let mut version = bytes.clone();
        version[8] = 2;
        assert_eq!(
            SavedMap::from_bytes(&version),
            Err(MapFormatError::Version { found: 2 })
        );
        let png = b"\x89PNG\r\n\x1a\n0000000000000000";
        assert_eq!(SavedMap::from_bytes(png), Err(MapFormatError::NotAMap));
        assert!(SavedMap::from_bytes(&bytes[..bytes.len() - 1])
            .unwrap_err()
            .to_string()
            .contains("truncated"));
    }

    /// A payload that passes the checksum but lies about its counts is refused, not
    /// allocated for.
    #[test]
    fn a_checked_payload_with_an_impossible_count_is_malformed() {
        let mut payload = Vec::new();
        put_str(&mut payload, "camera");
        put_str(&mut payload, "");
        put_u64(&mut payload, u64::MAX);
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&VERSION.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&payload);
        bytes.extend_from_slice(&Sha256::digest(&payload));
        let e = SavedMap::from_bytes(&bytes).unwrap_err();
        assert!(matches!(e, MapFormatError::Malformed { .. }), "{e}");
    }

    proptest! {
        #[test]
        fn any_bytes_give_a_map_or_an_error(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = SavedMap::from_bytes(&bytes);
            let mut headed = MAGIC.to_vec();
            headed.extend_from_slice(&VERSION.to_le_bytes());
            headed.extend_from_slice(&bytes);
            let _ = SavedMap::from_bytes(&headed);
            // And the same bytes as a payload that passes the checksum: the decoder itself.
            let mut checked = MAGIC.to_vec();
            checked.extend_from_slice(&VERSION.to_le_bytes());
            checked.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
            checked.extend_from_slice(&bytes);
            checked.extend_from_slice(&Sha256::digest(&bytes));
            let _ = SavedMap::from_bytes(&checked);
        }
    }
}
