//! The three ROS messages a camera bag carries, decoded from (and encoded to) both wire formats:
//! ROS 1 serialization (little-endian, packed) and ROS 2's CDR (little- or big-endian, every
//! primitive aligned to its size from the start of the payload after the 4-byte
//! encapsulation header; see the OMG "DDS-XTypes" specification, section 7.4.3).
//!
//! - `sensor_msgs/Image`: `mono8`, `8UC1`, `mono16`, `16UC1`, `rgb8`, `bgr8`, `rgba8`, `bgra8`;
//!   colour is converted to gray as the image folders convert it (`image`'s luma weights).
//! - `sensor_msgs/CompressedImage`: JPEG or PNG.
//! - `sensor_msgs/CameraInfo`: size, `K`, `D` and the distortion model.

use image::{DynamicImage, GrayImage, ImageBuffer, Rgb, Rgba};

/// Which wire format a payload is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wire {
    /// ROS 1: little-endian, no padding.
    Ros1,
    /// ROS 2 CDR; the encapsulation header says which byte order.
    Cdr,
    /// Another encoding (an MCAP channel of JSON or protobuf): never decoded.
    Other,
}

/// A message stamp: seconds and nanoseconds of `std_msgs/Header.stamp`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Stamp {
    /// Whole seconds.
    pub sec: i64,
    /// Nanoseconds, 0..1e9.
    pub nsec: u32,
}

impl Stamp {
    /// `sec.nnnnnnnnn`: the stamp exactly, as seconds with nine decimals.
    pub fn to_text(self) -> String {
        format!("{}.{:09}", self.sec, self.nsec)
    }

    /// Nanoseconds since the epoch (the MCAP log time).
    pub fn nanos(self) -> u64 {
        (self.sec.max(0) as u64) * 1_000_000_000 + u64::from(self.nsec)
    }

    /// The stamp of `nanos` nanoseconds.
    pub fn from_nanos(nanos: u64) -> Stamp {
        Stamp {
            sec: (nanos / 1_000_000_000) as i64,
            nsec: (nanos % 1_000_000_000) as u32,
        }
    }
}

/// A camera calibration as `sensor_msgs/CameraInfo` holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfo {
    /// The header stamp.
    pub stamp: Stamp,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// `plumb_bob`, `equidistant`, `rational_polynomial`, ….
    pub distortion_model: String,
    /// The distortion coefficients.
    pub d: Vec<f64>,
    /// The row-major camera matrix.
    pub k: [f64; 9],
}

/// Why a payload could not be decoded.
pub type DecodeError = String;

/// A cursor over a payload.
struct Cursor<'a> {
    data: &'a [u8],
    /// Where the aligned part starts (after CDR's encapsulation header).
    origin: usize,
    at: usize,
    big_endian: bool,
    aligned: bool,
}

impl<'a> Cursor<'a> {
    fn new(data: &'a [u8], wire: Wire) -> Result<Self, DecodeError> {
        match wire {
            Wire::Other => Err("the channel's message encoding is neither `cdr` nor `ros1`".into()),
            Wire::Ros1 => Ok(Cursor {
                data,
                origin: 0,
                at: 0,
                big_endian: false,
                aligned: false,
            }),
            Wire::Cdr => {
                let head = data
                    .get(..4)
                    .ok_or("shorter than CDR's 4-byte encapsulation header")?;
                let big_endian = match head[1] {
                    0 => true,
                    1 => false,
                    k => {
                        return Err(format!(
                            "CDR encapsulation kind {k} is not CDR_BE or CDR_LE"
                        ))
                    }
                };
                Ok(Cursor {
                    data,
                    origin: 4,
                    at: 4,
                    big_endian,
                    aligned: true,
                })
            }
        }
    }

    fn take(&mut self, n: usize, size: usize) -> Result<&'a [u8], DecodeError> {
        if self.aligned && size > 1 {
            let rel = self.at - self.origin;
            self.at += (size - rel % size) % size;
        }
        let end = self.at.checked_add(n).filter(|&e| e <= self.data.len());
        let end = end.ok_or_else(|| {
            format!(
                "truncated: needs {n} bytes at offset {}, the message has {}",
                self.at,
                self.data.len()
            )
        })?;
        let bytes = &self.data[self.at..end];
        self.at = end;
        Ok(bytes)
    }

    fn fixed<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let mut b: [u8; N] = self.take(N, N)?.try_into().expect("N bytes");
        if self.big_endian {
            b.reverse();
        }
        Ok(b)
    }

    fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.take(1, 1)?[0])
    }
    fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.fixed()?))
    }
    fn i32(&mut self) -> Result<i32, DecodeError> {
        Ok(i32::from_le_bytes(self.fixed()?))
    }
    fn f64(&mut self) -> Result<f64, DecodeError> {
        Ok(f64::from_le_bytes(self.fixed()?))
    }
    /// A length-prefixed byte sequence (`uint8[]`).
    fn bytes(&mut self) -> Result<&'a [u8], DecodeError> {
        let n = self.u32()? as usize;
        self.take(n, 1)
    }
    /// A string: ROS 1 without terminator, CDR with its NUL counted in the length.
    fn string(&mut self) -> Result<String, DecodeError> {
        let mut b = self.bytes()?;
        if self.aligned {
            b = b.strip_suffix(&[0]).unwrap_or(b);
        }
        String::from_utf8(b.to_vec()).map_err(|_| "a string field is not UTF-8".to_string())
    }
    /// `std_msgs/Header`: ROS 1 has a `seq` before the stamp; the stamp's seconds are unsigned
    /// in ROS 1 and signed in ROS 2.
    fn header(&mut self) -> Result<Stamp, DecodeError> {
        let sec = if self.aligned {
            i64::from(self.i32()?)
        } else {
            let _seq = self.u32()?;
            i64::from(self.u32()?)
        };
        let nsec = self.u32()?;
        if nsec >= 1_000_000_000 {
            return Err(format!(
                "header stamp has {nsec} nanoseconds (over a second)"
            ));
        }
        let _frame_id = self.string()?;
        Ok(Stamp { sec, nsec })
    }
}

/// The header stamp of any message that starts with a `std_msgs/Header` (all three do).
pub fn header_stamp(data: &[u8], wire: Wire) -> Result<Stamp, DecodeError> {
    Cursor::new(data, wire)?.header()
}

/// A decoded image message: its stamp and the frame in 8-bit gray.
#[derive(Debug)]
pub struct DecodedImage {
    /// The header stamp.
    pub stamp: Stamp,
    /// The frame.
    pub image: GrayImage,
}

/// Decodes a `sensor_msgs/Image`.
pub fn decode_image(data: &[u8], wire: Wire) -> Result<DecodedImage, DecodeError> {
    let mut c = Cursor::new(data, wire)?;
    let stamp = c.header()?;
    let height = c.u32()?;
    let width = c.u32()?;
    let encoding = c.string()?;
    let big_endian_pixels = c.u8()? != 0;
    let step = c.u32()? as usize;
    let pixels = c.bytes()?;
    if width == 0 || height == 0 {
        return Err(format!("image is {width}x{height}"));
    }
    let (w, h) = (width as usize, height as usize);
    let channels = match encoding.as_str() {
        "mono8" | "8UC1" => 1,
        "mono16" | "16UC1" => 2,
        "rgb8" | "bgr8" | "8UC3" => 3,
        "rgba8" | "bgra8" | "8UC4" => 4,
        other => {
            return Err(format!(
            "image encoding `{other}` is not supported (mono8, mono16, rgb8, bgr8, rgba8, bgra8)"
        ))
        }
    };
    let row = w * channels;
    if step < row || pixels.len() < step * (h - 1) + row {
        return Err(format!(
            "{width}x{height} {encoding} needs {row}-byte rows, but step is {step} and the data has {} bytes",
            pixels.len()
        ));
    }
    let rows = (0..h).flat_map(|y| &pixels[y * step..y * step + row]);
    let image = match encoding.as_str() {
        "mono8" | "8UC1" => GrayImage::from_raw(width, height, rows.copied().collect()),
        "mono16" | "16UC1" => {
            let packed: Vec<u8> = rows.copied().collect();
            let high = if big_endian_pixels { 0 } else { 1 };
            GrayImage::from_raw(
                width,
                height,
                packed.chunks_exact(2).map(|p| p[high]).collect(),
            )
        }
        "rgb8" | "bgr8" | "8UC3" => {
            let mut rgb: Vec<u8> = rows.copied().collect();
            if encoding == "bgr8" || encoding == "8UC3" {
                rgb.chunks_exact_mut(3).for_each(|p| p.swap(0, 2));
            }
            ImageBuffer::<Rgb<u8>, _>::from_raw(width, height, rgb)
                .map(|i| DynamicImage::ImageRgb8(i).to_luma8())
        }
        _ => {
            let mut rgba: Vec<u8> = rows.copied().collect();
            if encoding == "bgra8" || encoding == "8UC4" {
                rgba.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
            }
            ImageBuffer::<Rgba<u8>, _>::from_raw(width, height, rgba)
                .map(|i| DynamicImage::ImageRgba8(i).to_luma8())
        }
    };
    let image = image.ok_or("image buffer does not match its size")?;
    Ok(DecodedImage { stamp, image })
}

/// Decodes a `sensor_msgs/CompressedImage` (JPEG or PNG).
pub fn decode_compressed_image(data: &[u8], wire: Wire) -> Result<DecodedImage, DecodeError> {
    let mut c = Cursor::new(data, wire)?;
    let stamp = c.header()?;
    let format = c.string()?;
    let bytes = c.bytes()?;
    let kind = image::guess_format(bytes)
        .map_err(|_| format!("compressed image (format `{format}`) is neither JPEG nor PNG"))?;
    if !matches!(kind, image::ImageFormat::Jpeg | image::ImageFormat::Png) {
        return Err(format!(
            "compressed image is {kind:?}: only JPEG and PNG are supported"
        ));
    }
    let image = image::load_from_memory_with_format(bytes, kind)
        .map_err(|e| format!("compressed image does not decode: {e}"))?;
    Ok(DecodedImage {
        stamp,
        image: match image {
            DynamicImage::ImageLuma8(g) => g,
            other => other.to_luma8(),
        },
    })
}

/// Decodes a `sensor_msgs/CameraInfo`.
pub fn decode_camera_info(data: &[u8], wire: Wire) -> Result<CameraInfo, DecodeError> {
    let mut c = Cursor::new(data, wire)?;
    let stamp = c.header()?;
    let height = c.u32()?;
    let width = c.u32()?;
    let distortion_model = c.string()?;
    let n = c.u32()? as usize;
    if n > 64 {
        return Err(format!("{n} distortion coefficients"));
    }
    let d = (0..n).map(|_| c.f64()).collect::<Result<Vec<_>, _>>()?;
    let mut k = [0.0; 9];
    for v in &mut k {
        *v = c.f64()?;
    }
    Ok(CameraInfo {
        stamp,
        width,
        height,
        distortion_model,
        d,
        k,
    })
}

/// A payload under construction, in one wire format (little-endian CDR for ROS 2).
#[derive(Debug)]
pub struct Encoder {
    out: Vec<u8>,
    wire: Wire,
}

impl Encoder {
    /// An empty payload (CDR's encapsulation header written).
    pub fn new(wire: Wire) -> Encoder {
        let out = match wire {
            Wire::Ros1 | Wire::Other => Vec::new(),
            Wire::Cdr => vec![0, 1, 0, 0],
        };
        Encoder { out, wire }
    }
    fn align(&mut self, size: usize) {
        if self.wire == Wire::Cdr {
            while !(self.out.len() - 4).is_multiple_of(size) {
                self.out.push(0);
            }
        }
    }
    pub(crate) fn u8(&mut self, v: u8) {
        self.out.push(v);
    }
    pub(crate) fn u32(&mut self, v: u32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn f64(&mut self, v: f64) {
        self.align(8);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn bytes(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.out.extend_from_slice(b);
    }
    pub(crate) fn string(&mut self, s: &str) {
        match self.wire {
            Wire::Ros1 | Wire::Other => self.bytes(s.as_bytes()),
            Wire::Cdr => {
                self.u32(s.len() as u32 + 1);
                self.out.extend_from_slice(s.as_bytes());
                self.out.push(0);
            }
        }
    }
    pub(crate) fn header(&mut self, seq: u32, stamp: Stamp, frame_id: &str) {
        if self.wire == Wire::Ros1 {
            self.u32(seq);
        }
        self.u32(stamp.sec as u32);
        self.u32(stamp.nsec);
        self.string(frame_id);
    }
    /// The payload.
    pub fn finish(self) -> Vec<u8> {
        self.out
    }
}

/// A `sensor_msgs/Image` with `mono8` pixels.
pub fn encode_mono8(
    wire: Wire,
    seq: u32,
    stamp: Stamp,
    frame_id: &str,
    image: &GrayImage,
) -> Vec<u8> {
    let mut e = Encoder::new(wire);
    e.header(seq, stamp, frame_id);
    e.u32(image.height());
    e.u32(image.width());
    e.string("mono8");
    e.u8(0);
    e.u32(image.width());
    e.bytes(image.as_raw());
    e.finish()
}

/// A `sensor_msgs/CompressedImage` holding `encoded` (`format` is `png` or `jpeg`).
pub fn encode_compressed(
    wire: Wire,
    seq: u32,
    stamp: Stamp,
    frame_id: &str,
    format: &str,
    encoded: &[u8],
) -> Vec<u8> {
    let mut e = Encoder::new(wire);
    e.header(seq, stamp, frame_id);
    e.string(format);
    e.bytes(encoded);
    e.finish()
}

/// A `sensor_msgs/CameraInfo` (identity `R`, `P` = `[K | 0]`, no binning, no ROI).
pub fn encode_camera_info(wire: Wire, seq: u32, info: &CameraInfo, frame_id: &str) -> Vec<u8> {
    let mut e = Encoder::new(wire);
    e.header(seq, info.stamp, frame_id);
    e.u32(info.height);
    e.u32(info.width);
    e.string(&info.distortion_model);
    e.u32(info.d.len() as u32);
    info.d.iter().for_each(|v| e.f64(*v));
    info.k.iter().for_each(|v| e.f64(*v));
    let r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    r.iter().for_each(|v| e.f64(*v));
    let k = info.k;
    let p = [
        k[0], k[1], k[2], 0.0, k[3], k[4], k[5], 0.0, k[6], k[7], k[8], 0.0,
    ];
    p.iter().for_each(|v| e.f64(*v));
    e.u32(0);
    e.u32(0);
    for _ in 0..4 {
        e.u32(0);
    }
    e.u8(0);
    e.finish()
}
