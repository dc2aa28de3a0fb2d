//! Live input: a camera device, a network stream, a named pipe or a video file read at its own
//! frame rate, decoded by an `ffmpeg` child process into 8-bit gray PGM frames on its standard
//! output. A reader thread takes every frame as it arrives and keeps at most a few: when the
//! consumer falls behind, the oldest waiting frame is dropped and counted, so that the frame
//! handed out next is always a recent one.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::Child;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use image::GrayImage;
use monocle_io::{IoError, Timestamp};

/// What a live source is, by its name: it decides how ffmpeg opens it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LiveKind {
    /// A V4L2 device (`/dev/video0`).
    Device,
    /// A network stream: `rtsp://`, `http(s)://`, `udp://`, `tcp://`, `srt://`, `rtmp://`.
    Stream,
    /// A named pipe (FIFO) something writes a video into.
    Pipe,
    /// A video file, read at its own frame rate as a camera would deliver it.
    File,
}

impl LiveKind {
    /// The kind of `source`, or why it is none.
    pub fn of(source: &str) -> Result<Self, IoError> {
        const SCHEMES: [&str; 7] = ["rtsp", "rtsps", "http", "https", "udp", "tcp", "srt"];
        if let Some((scheme, _)) = source.split_once("://") {
            return if SCHEMES.contains(&scheme.to_ascii_lowercase().as_str())
                || scheme.eq_ignore_ascii_case("rtmp")
            {
                Ok(LiveKind::Stream)
            } else {
                Err(IoError::layout(
                    source,
                    format!(
                        "`{scheme}://` is not a stream monocle reads live (rtsp, http(s), udp, tcp, srt, rtmp)"
                    ),
                ))
            };
        }
        if source.starts_with("/dev/video") {
            return Ok(LiveKind::Device);
        }
        let meta = std::fs::metadata(source).map_err(|e| IoError::file(source, e))?;
        if is_fifo(&meta) {
            Ok(LiveKind::Pipe)
        } else if meta.is_file() {
            Ok(LiveKind::File)
        } else {
            Err(IoError::layout(
                source,
                "not a camera device, a stream URL, a named pipe or a video file",
            ))
        }
    }

    /// ffmpeg's input options for a source of this kind.
    fn input_args(self) -> &'static [&'static str] {
        match self {
            LiveKind::Device => &["-f", "v4l2"],
            // No reading ahead to probe the streams (ffmpeg's default reads up to 5 MB first,
            // then hands those frames over at once): a live frame is wanted now. (`-fflags
            // nobuffer` would discard the frames read while probing.)
            LiveKind::Stream | LiveKind::Pipe => &[
                "-flags",
                "low_delay",
                "-probesize",
                "32",
                "-analyzeduration",
                "0",
            ],
            LiveKind::File => &["-re"],
        }
    }
}

#[cfg(unix)]
fn is_fifo(meta: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::FileTypeExt;
    meta.file_type().is_fifo()
}

#[cfg(not(unix))]
fn is_fifo(_meta: &std::fs::Metadata) -> bool {
    false
}

/// A frame of a live source.
#[derive(Debug, Clone)]
pub struct LiveFrame {
    /// The frame, gray.
    pub image: GrayImage,
    /// When it arrived: seconds since the Unix epoch, to the microsecond.
    pub timestamp: Timestamp,
    /// Its place in the stream (0 for the first frame ffmpeg gave), dropped frames included.
    pub sequence: u64,
}

/// What [`LiveStream::next`] found.
#[derive(Debug)]
pub enum LiveNext {
    /// The oldest frame still waiting.
    Frame(LiveFrame),
    /// The size of the oldest frame still waiting ([`LiveStream::peek_size`]).
    Size(u32, u32),
    /// No frame within the timeout; the source is still open.
    Waiting,
    /// The source ended (`Ok`) or failed; no frame will follow.
    Ended(Result<(), IoError>),
}

/// The frames between the reader thread and the consumer.
#[derive(Debug, Default)]
struct Shared {
    queue: VecDeque<LiveFrame>,
    received: u64,
    dropped: u64,
    ended: Option<Result<(), IoError>>,
}

/// A live source being read: ffmpeg and the thread that takes its frames.
#[derive(Debug)]
pub struct LiveStream {
    child: Child,
    shared: Arc<(Mutex<Shared>, Condvar)>,
    kind: LiveKind,
}

impl LiveStream {
    /// Starts reading `source`; at most `queue` frames wait for the consumer (at least 1).
    /// Every frame must have the first one's size.
    pub fn open(source: &str, queue: usize) -> Result<Self, IoError> {
        let kind = LiveKind::of(source)?;
        let mut args: Vec<&std::ffi::OsStr> = ["-nostdin", "-v", "error", "-noautorotate"]
            .iter()
            .map(std::ffi::OsStr::new)
            .collect();
        args.extend(kind.input_args().iter().map(std::ffi::OsStr::new));
        args.push(std::ffi::OsStr::new("-i"));
        args.push(std::ffi::OsStr::new(source));
        args.extend(
            [
                "-map",
                "0:v:0",
                "-f",
                "image2pipe",
                "-c:v",
                "pgm",
                "-pix_fmt",
                "gray",
                "-",
            ]
            .iter()
            .map(std::ffi::OsStr::new),
        );
        let mut child = crate::video::spawn("ffmpeg", &args, Path::new(source), false)?;
        let stdout = child
            .stdout
            .take()
            .ok_or_else(|| IoError::layout(source, "ffmpeg gave no output stream"))?;
        let stderr = child.stderr.take();
        let shared = Arc::new((Mutex::new(Shared::default()), Condvar::new()));
        let reader = Reader {
            source: source.to_string(),
            size: None,
            capacity: queue.max(1),
            shared: shared.clone(),
        };
        std::thread::spawn(move || reader.run(stdout, stderr));
        Ok(Self {
            child,
            shared,
            kind,
        })
    }

    /// What the source is.
    pub fn kind(&self) -> LiveKind {
        self.kind
    }

    /// The oldest waiting frame, waiting up to `timeout` for one.
    pub fn next(&self, timeout: Duration) -> LiveNext {
        self.wait(timeout, |queue| queue.pop_front().map(LiveNext::Frame))
    }

    /// The size of the oldest waiting frame, which stays waiting (the first frame's size is
    /// the camera's), waiting up to `timeout` for one.
    pub fn peek_size(&self, timeout: Duration) -> LiveNext {
        self.wait(timeout, |queue| {
            queue
                .front()
                .map(|f| LiveNext::Size(f.image.width(), f.image.height()))
        })
    }

    /// Waits up to `timeout` for a frame, then `take`s it; the end when there is none.
    fn wait(
        &self,
        timeout: Duration,
        take: impl FnOnce(&mut VecDeque<LiveFrame>) -> Option<LiveNext>,
    ) -> LiveNext {
        let failed = || LiveNext::Ended(Err(IoError::layout("live", "the frame reader failed")));
        let (lock, ready) = &*self.shared;
        let Ok(mut shared) = lock.lock() else {
            return failed();
        };
        if shared.queue.is_empty() && shared.ended.is_none() {
            shared = match ready.wait_timeout(shared, timeout) {
                Ok((s, _)) => s,
                Err(_) => return failed(),
            };
        }
        if let Some(next) = take(&mut shared.queue) {
            return next;
        }
        match shared.ended.take() {
            Some(end) => {
                // Said once; later calls see a clean end.
                shared.ended = Some(Ok(()));
                LiveNext::Ended(end)
            }
            None => LiveNext::Waiting,
        }
    }

    /// Frames ffmpeg gave so far.
    pub fn received(&self) -> u64 {
        self.shared.0.lock().map_or(0, |s| s.received)
    }

    /// Frames dropped so far because the consumer had not taken the ones before them.
    pub fn dropped(&self) -> u64 {
        self.shared.0.lock().map_or(0, |s| s.dropped)
    }

    /// Stops ffmpeg (the frames still waiting are dropped and counted).
    pub fn stop(mut self) -> u64 {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let (lock, _) = &*self.shared;
        lock.lock().map_or(0, |mut s| {
            let left = s.queue.len() as u64;
            s.queue.clear();
            s.dropped += left;
            s.dropped
        })
    }
}

impl Drop for LiveStream {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The reader thread's side.
struct Reader {
    source: String,
    /// The first frame's size, which every frame must have.
    size: Option<(u32, u32)>,
    capacity: usize,
    shared: Arc<(Mutex<Shared>, Condvar)>,
}

impl Reader {
    fn run(mut self, stdout: std::process::ChildStdout, stderr: Option<std::process::ChildStderr>) {
        // ffmpeg's complaints, read on a thread of their own so that they never block it.
        let said = Arc::new(Mutex::new(String::new()));
        if let Some(mut err) = stderr {
            let sink = said.clone();
            std::thread::spawn(move || {
                let mut text = String::new();
                let _ = err.read_to_string(&mut text);
                if let Ok(mut s) = sink.lock() {
                    s.push_str(text.trim());
                }
            });
        }
        let mut input = BufReader::with_capacity(1 << 20, stdout);
        let mut sequence = 0u64;
        let end = loop {
            match read_pgm(&mut input) {
                Ok(None) => break Ok(()),
                Ok(Some(image)) => {
                    let first = *self.size.get_or_insert(image.dimensions());
                    if image.dimensions() != first {
                        break Err(IoError::layout(
                            &self.source,
                            format!(
                                "frame {sequence} is {}x{}, the frames before it {}x{}",
                                image.width(),
                                image.height(),
                                first.0,
                                first.1
                            ),
                        ));
                    }
                    let frame = LiveFrame {
                        image,
                        timestamp: now(),
                        sequence,
                    };
                    sequence += 1;
                    let (lock, ready) = &*self.shared;
                    let Ok(mut shared) = lock.lock() else {
                        return;
                    };
                    shared.received += 1;
                    if shared.queue.len() >= self.capacity {
                        shared.queue.pop_front();
                        shared.dropped += 1;
                    }
                    shared.queue.push_back(frame);
                    ready.notify_one();
                }
                Err(why) => break Err(IoError::layout(&self.source, why)),
            }
        };
        // A stream that ends before its first frame says what ffmpeg said (give its stderr a
        // moment to arrive).
        if end.is_ok() && sequence == 0 {
            std::thread::sleep(Duration::from_millis(50));
        }
        let said = said.lock().map(|s| s.clone()).unwrap_or_default();
        let end = match end {
            Ok(()) if !said.is_empty() && sequence == 0 => Err(IoError::layout(
                &self.source,
                format!("ffmpeg cannot read it live: {said}"),
            )),
            other => other,
        };
        let (lock, ready) = &*self.shared;
        if let Ok(mut shared) = lock.lock() {
            shared.ended = Some(end);
            ready.notify_all();
        }
    }
}

/// Now, as a timestamp in seconds since the Unix epoch, to the microsecond.
fn now() -> Timestamp {
    let t = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    let text = format!("{}.{:06}", t.as_secs(), t.subsec_micros());
    Timestamp::parse(&text).unwrap_or_else(|| Timestamp::from_index(0))
}

/// What a live run saw, as a dataset for the outputs that describe one: the camera, the mask
/// and each processed frame's arrival time. It keeps no frames.
#[derive(Debug, Clone)]
pub struct LiveRecording {
    camera: monocle_camera::Camera,
    mask: Option<GrayImage>,
    timestamps: Vec<Timestamp>,
    source: String,
}

impl LiveRecording {
    /// The recording of a live run of `source` through `camera`.
    pub fn new(
        source: &str,
        camera: monocle_camera::Camera,
        mask: Option<GrayImage>,
        timestamps: Vec<Timestamp>,
    ) -> Self {
        Self {
            camera,
            mask,
            timestamps,
            source: source.to_string(),
        }
    }
}

impl crate::Dataset for LiveRecording {
    fn layout(&self) -> crate::Layout {
        crate::Layout::Live
    }
    fn len(&self) -> usize {
        self.timestamps.len()
    }
    fn camera(&self) -> &monocle_camera::Camera {
        &self.camera
    }
    fn timestamps(&self) -> &[Timestamp] {
        &self.timestamps
    }
    fn has_timestamps(&self) -> bool {
        true
    }
    fn ground_truth(&self) -> Option<&[monocle_geometry::WorldFromCamera]> {
        None
    }
    fn mask(&self) -> Option<&GrayImage> {
        self.mask.as_ref()
    }
    fn frame(&self, index: usize) -> Result<crate::Frame, IoError> {
        Err(IoError::layout(
            &self.source,
            format!("frame {index}: a live run keeps no frames"),
        ))
    }
    fn frame_name(&self, index: usize) -> String {
        format!("{} frame {index}", self.source)
    }
}

/// Largest side of a frame taken from a stream: bigger headers are corrupt data.
const MAX_SIDE: u32 = 1 << 15;

/// The next binary PGM (P5, 8-bit) of `input`; `None` at a clean end of the stream.
pub(crate) fn read_pgm(input: &mut impl BufRead) -> Result<Option<GrayImage>, String> {
    if input.fill_buf().map_err(|e| e.to_string())?.is_empty() {
        return Ok(None);
    }
    let mut fields = [0u32; 3];
    let mut magic = [0u8; 2];
    input
        .read_exact(&mut magic)
        .map_err(|e| format!("a frame's header: {e}"))?;
    if &magic != b"P5" {
        return Err(format!(
            "a frame does not start as a binary PGM (P5), but with {magic:?}"
        ));
    }
    for field in &mut fields {
        *field = header_number(input)?;
    }
    let [w, h, max] = fields;
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(format!("a frame of {w}x{h} pixels"));
    }
    if max != 255 {
        return Err(format!("a frame of maximum value {max}, not 8-bit (255)"));
    }
    let mut data = vec![0u8; w as usize * h as usize];
    input
        .read_exact(&mut data)
        .map_err(|e| format!("a {w}x{h} frame cut short: {e}"))?;
    GrayImage::from_raw(w, h, data)
        .map(Some)
        .ok_or_else(|| format!("a frame of {w}x{h} pixels"))
}

/// A PGM header's number: whitespace (and `#` comments) before it, one whitespace byte after.
fn header_number(input: &mut impl BufRead) -> Result<u32, String> {
    let mut byte = [0u8; 1];
    let mut next = |input: &mut dyn Read| -> Result<u8, String> {
        input
            .read_exact(&mut byte)
            .map_err(|e| format!("a frame's header: {e}"))?;
        Ok(byte[0])
    };
    let mut b = next(input)?;
    loop {
        if b == b'#' {
            while b != b'\n' {
                b = next(input)?;
            }
        } else if !b.is_ascii_whitespace() {
            break;
        }
        b = next(input)?;
    }
    let mut value: u32 = 0;
    let mut digits = 0;
    while b.is_ascii_digit() {
        value = value
            .checked_mul(10)
            .and_then(|v| v.checked_add(u32::from(b - b'0')))
            .ok_or("a frame's header holds a number too large")?;
        digits += 1;
        if digits > 9 {
            return Err("a frame's header holds a number too large".into());
        }
        b = next(input)?;
    }
    if digits == 0 || !b.is_ascii_whitespace() {
        return Err(format!(
            "a frame's header holds {:?} where a number belongs",
            b as char
        ));
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn frames_follow_one_another_in_a_pgm_stream() {
        let mut bytes = b"P5\n3 2\n255\n".to_vec();
        bytes.extend([1, 2, 3, 4, 5, 6]);
        bytes.extend(b"P5 # a comment\n# another\n 2 1 255 ");
        bytes.extend([7, 8]);
        let mut input = std::io::Cursor::new(bytes);
        let a = read_pgm(&mut input).unwrap().unwrap();
        assert_eq!(
            (a.dimensions(), a.as_raw().as_slice()),
            ((3, 2), &[1, 2, 3, 4, 5, 6][..])
        );
        let b = read_pgm(&mut input).unwrap().unwrap();
        assert_eq!(
            (b.dimensions(), b.as_raw().as_slice()),
            ((2, 1), &[7, 8][..])
        );
        assert!(read_pgm(&mut input).unwrap().is_none());
    }

    #[test]
    fn a_cut_or_foreign_frame_is_an_error_that_says_what() {
        for (bytes, says) in [
            (&b"P6\n1 1\n255\n\0\0\0"[..], "P5"),
            (&b"P5\n2 2\n255\n\0"[..], "cut short"),
            (&b"P5\n2 2\n65535\n"[..], "8-bit"),
            (&b"P5\n0 2\n255\n"[..], "0x2"),
            (&b"P5\nx 2\n255\n"[..], "where a number"),
            (&b"P5\n99999999999 2\n255\n"[..], "too large"),
        ] {
            let e = read_pgm(&mut std::io::Cursor::new(bytes)).unwrap_err();
            assert!(e.contains(says), "{e}");
        }
    }

    #[test]
    fn a_source_is_a_device_a_stream_a_pipe_or_a_file() {
        assert_eq!(LiveKind::of("/dev/video0").unwrap(), LiveKind::Device);
        assert_eq!(
            LiveKind::of("udp://127.0.0.1:5000").unwrap(),
            LiveKind::Stream
        );
        assert_eq!(LiveKind::of("RTSP://cam/stream").unwrap(), LiveKind::Stream);
        let e = LiveKind::of("ftp://host/x").unwrap_err().to_string();
        assert!(e.contains("ftp://"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("clip.mp4");
        std::fs::write(&file, b"x").unwrap();
        assert_eq!(
            LiveKind::of(file.to_str().unwrap()).unwrap(),
            LiveKind::File
        );
        let e = LiveKind::of(dir.path().to_str().unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains("named pipe"), "{e}");
        assert!(LiveKind::of(dir.path().join("none").to_str().unwrap()).is_err());
    }

    proptest! {
        /// Any bytes: frames, a clean end or an error, never a panic.
        #[test]
        fn any_bytes_read_without_a_panic(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
            let mut input = std::io::Cursor::new(bytes);
            for _ in 0..4 {
                match read_pgm(&mut input) {
                    Ok(Some(_)) => {}
                    Ok(None) | Err(_) => break,
                }
            }
        }
    }
}
