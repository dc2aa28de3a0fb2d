//! Video files, decoded by an `ffmpeg` child process into 8-bit gray frames, streamed: one
//! frame in memory at a time. `ffprobe` (which ships with ffmpeg) gives the size and each
//! frame's presentation time, read from the container without decoding; the times are kept as
//! ffprobe prints them (seconds). Frames come as the encoder stored them (`-noautorotate`:
//! a phone's rotation flag is not applied), which is the orientation a calibration of the same
//! camera sees.
//!
//! A video is given as a file (`monocle run clip.mp4 --camera camera.toml`), or as a folder
//! holding one video plus `K.txt` / `camera.toml` / another calibration file, and optionally
//! `poses.txt` (ground truth, one KITTI pose per frame).

use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex};

use image::GrayImage;
use monocle_camera::Camera;
use monocle_geometry::WorldFromCamera;

use crate::camera_source::camera_in;
use crate::optional_files::optional_poses;
use crate::{Dataset, Frame, Layout};
use monocle_io::calibration::{Calibration, CALIBRATION_NAMES};
use monocle_io::{IoError, Timestamp};
use std::collections::VecDeque;

use monocle_io::atomic::write_atomic;
use monocle_io::trajectory::kitti_string;
use rayon::prelude::*;

use crate::write::write_camera_files;

/// File extensions taken for a video when a folder is searched for one (a file given directly
/// is tried whatever its name).
pub const VIDEO_EXTENSIONS: [&str; 14] = [
    "mp4", "mov", "mkv", "avi", "webm", "m4v", "mpg", "mpeg", "ts", "mts", "m2ts", "wmv", "flv",
    "3gp",
];

/// What to say when ffmpeg or ffprobe is not there.
const INSTALL_FFMPEG: &str = "monocle decodes video through ffmpeg, which is not installed (or not on PATH): install it, e.g. `apt-get install ffmpeg` (Debian, Ubuntu), `brew install ffmpeg` (macOS), `winget install ffmpeg` (Windows)";

/// The single video file directly in `dir`, if there is exactly one.
pub(super) fn video_in(dir: &Path) -> Option<PathBuf> {
    let mut videos = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && !p
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with('.'))
                && p.extension().is_some_and(|e| {
                    VIDEO_EXTENSIONS.contains(&e.to_string_lossy().to_ascii_lowercase().as_str())
                })
        });
    let first = videos.next()?;
    videos.next().is_none().then_some(first)
}

/// Runs ffmpeg or ffprobe on `video` (its stdin piped when `feed`), naming the video and
/// saying how to install ffmpeg when the tool is missing.
pub(crate) fn spawn(
    tool: &str,
    args: &[&std::ffi::OsStr],
    video: &Path,
    feed: bool,
) -> Result<Child, IoError> {
    Command::new(tool)
        .args(args)
        .stdin(if feed { Stdio::piped() } else { Stdio::null() })
        .stdout(if feed { Stdio::null() } else { Stdio::piped() })
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => IoError::layout(video, INSTALL_FFMPEG),
            _ => IoError::layout(video, format!("cannot run {tool}: {e}")),
        })
}

/// The standard output of `ffprobe ARGS VIDEO`, or its complaint as an error.
fn probe(video: &Path, args: &[&str]) -> Result<String, IoError> {
    let mut all: Vec<&std::ffi::OsStr> = vec!["-v".as_ref(), "error".as_ref()];
    all.extend(args.iter().map(|a| std::ffi::OsStr::new(*a)));
    all.push(video.as_os_str());
    let out = spawn("ffprobe", &all, video, false)?
        .wait_with_output()
        .map_err(|e| IoError::file(video, e))?;
    if !out.status.success() {
        let why = String::from_utf8_lossy(&out.stderr).trim().to_string();
        return Err(IoError::layout(
            video,
            format!("ffmpeg cannot read this file as a video: {why}"),
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The size of the first video stream.
fn probe_size(video: &Path) -> Result<(u32, u32), IoError> {
    let out = probe(
        video,
        &[
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=width,height",
            "-of",
            "csv=p=0",
        ],
    )?;
    let line = out.lines().next().unwrap_or("").trim();
    let size = line.split_once(',').and_then(|(w, h)| {
        let (w, h) = (w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?);
        (w > 0 && h > 0).then_some((w, h))
    });
    size.ok_or_else(|| {
        IoError::layout(
            video,
            format!(
                "ffmpeg finds no video stream with a size in this file (ffprobe said `{line}`)"
            ),
        )
    })
}

/// The presentation time of every frame of the first video stream, in order: the packets'
/// times (read without decoding), or the decoded frames' when the container gives none.
fn probe_times(video: &Path) -> Result<Vec<Timestamp>, IoError> {
    let parse = |out: &str| -> Option<Vec<Timestamp>> {
        let mut t: Vec<Timestamp> = out
            .lines()
            .map(|l| l.trim().trim_end_matches(','))
            .filter(|l| !l.is_empty())
            .map(Timestamp::parse)
            .collect::<Option<_>>()?;
        // Packets come in decoding order (B-frames first decoded, later shown).
        t.sort();
        Some(t)
    };
    let packets = probe(
        video,
        &[
            "-select_streams",
            "v:0",
            "-show_entries",
            "packet=pts_time",
            "-of",
            "csv=p=0",
        ],
    )?;
    let times = match parse(&packets) {
        Some(t) => t,
        None => {
            let frames = probe(
                video,
                &[
                    "-select_streams",
                    "v:0",
                    "-show_entries",
                    "frame=best_effort_timestamp_time",
                    "-of",
                    "csv=p=0",
                ],
            )?;
            parse(&frames).ok_or_else(|| {
                IoError::layout(video, "the video's frames have no presentation times")
            })?
        }
    };
    if times.is_empty() {
        return Err(IoError::layout(video, "the video has no frames"));
    }
    if let Some(w) = times.windows(2).find(|w| w[0] == w[1]) {
        return Err(IoError::layout(
            video,
            format!("two frames share the presentation time {}", w[0]),
        ));
    }
    Ok(times)
}

/// A running decoder: ffmpeg writing raw gray frames to its standard output.
struct Decoder {
    child: Child,
    stdout: BufReader<ChildStdout>,
    /// What ffmpeg said on its standard error (read on a thread, so that it never blocks).
    stderr: Arc<Mutex<String>>,
    /// The index of the next frame it will give.
    next: usize,
}

impl Decoder {
    fn start(video: &Path) -> Result<Self, IoError> {
        let args: Vec<&std::ffi::OsStr> = ["-nostdin", "-v", "error", "-noautorotate", "-i"]
            .iter()
            .map(std::ffi::OsStr::new)
            .chain([video.as_os_str()])
            .chain(
                [
                    "-map",
                    "0:v:0",
                    "-fps_mode",
                    "passthrough",
                    "-f",
                    "rawvideo",
                    "-pix_fmt",
                    "gray",
                    "-",
                ]
                .iter()
                .map(std::ffi::OsStr::new),
            )
            .collect();
        let mut child = spawn("ffmpeg", &args, video, false)?;
        let stdout = child
            .stdout
            .take()
            .map(BufReader::new)
            .ok_or_else(|| IoError::layout(video, "ffmpeg gave no output stream"))?;
        let stderr = Arc::new(Mutex::new(String::new()));
        if let Some(mut err) = child.stderr.take() {
            let sink = stderr.clone();
            std::thread::spawn(move || {
                let mut text = String::new();
                let _ = err.read_to_string(&mut text);
                if let Ok(mut s) = sink.lock() {
                    s.push_str(text.trim());
                }
            });
        }
        Ok(Self {
            child,
            stdout,
            stderr,
            next: 0,
        })
    }

    /// Reads the next frame into `buf`; `false` at the end of the stream.
    fn read_into(&mut self, buf: &mut [u8]) -> std::io::Result<bool> {
        let mut filled = 0;
        while filled < buf.len() {
            match self.stdout.read(&mut buf[filled..])? {
                0 if filled == 0 => return Ok(false),
                0 => {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::UnexpectedEof,
                        "the stream ended inside a frame",
                    ))
                }
                n => filled += n,
            }
        }
        self.next += 1;
        Ok(true)
    }
}

impl Drop for Decoder {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A video file read as a sequence of gray frames.
pub struct VideoSequence {
    path: PathBuf,
    camera: Camera,
    camera_source: String,
    timestamps: Vec<Timestamp>,
    ground_truth: Option<Vec<WorldFromCamera>>,
    decoder: Mutex<Option<Decoder>>,
}

impl std::fmt::Debug for VideoSequence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VideoSequence")
            .field("path", &self.path)
            .field("frames", &self.timestamps.len())
            .finish()
    }
}

/// Opens a video: `video` is the file, `folder` the folder it was found in (for its
/// calibration and `poses.txt`); `given` (the user's `--camera`) overrides the calibration.
pub fn open_video(
    video: &Path,
    folder: Option<&Path>,
    given: Option<&Calibration>,
) -> Result<VideoSequence, IoError> {
    let (w, h) = probe_size(video)?;
    let beside = folder
        .map(Path::to_path_buf)
        .or_else(|| video.parent().map(Path::to_path_buf))
        .unwrap_or_default();
    let sourced = camera_in(&beside, w, h, given)?.ok_or_else(|| {
        IoError::layout(
            video,
            format!(
                "a video needs its camera: pass --camera FILE ({} or K.txt), or put one of them beside the video",
                CALIBRATION_NAMES.join(", ")
            ),
        )
    })?;
    let timestamps = probe_times(video)?;
    let ground_truth = match folder {
        Some(dir) => match optional_poses(dir.join("poses.txt"))? {
            Some((path, poses)) if poses.len() != timestamps.len() => {
                return Err(IoError::layout(
                    path,
                    format!("{} poses for {} frames", poses.len(), timestamps.len()),
                ))
            }
            other => other.map(|(_, p)| p),
        },
        None => None,
    };
    Ok(VideoSequence {
        path: video.to_path_buf(),
        camera: sourced.camera,
        camera_source: sourced.source,
        timestamps,
        ground_truth,
        decoder: Mutex::new(None),
    })
}

impl Dataset for VideoSequence {
    fn layout(&self) -> Layout {
        Layout::Video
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
    fn ground_truth(&self) -> Option<&[WorldFromCamera]> {
        self.ground_truth.as_deref()
    }
    fn camera_source(&self) -> String {
        self.camera_source.clone()
    }

    /// Decodes frame `index`: the next one of the running decoder, reached by reading on (a
    /// later one) or by starting over (an earlier one).
    fn frame(&self, index: usize) -> Result<Frame, IoError> {
        if index >= self.len() {
            return Err(IoError::FrameIndex {
                index,
                len: self.len(),
            });
        }
        let mut guard = self
            .decoder
            .lock()
            .map_err(|_| IoError::layout(&self.path, "the decoder failed earlier"))?;
        if guard.as_ref().is_none_or(|d| d.next > index) {
            *guard = None;
            *guard = Some(Decoder::start(&self.path)?);
        }
        let decoder = guard.as_mut().expect("started above");
        let (w, h) = (self.camera.width(), self.camera.height());
        let mut buf = vec![0u8; w as usize * h as usize];
        while decoder.next <= index {
            let at = decoder.next;
            let more = decoder
                .read_into(&mut buf)
                .map_err(|e| IoError::file(&self.path, e));
            let ended = !matches!(more, Ok(true));
            if ended {
                let _ = decoder.child.wait();
                let said = decoder.stderr.lock().map(|s| s.clone()).unwrap_or_default();
                *guard = None;
                more?;
                return Err(IoError::layout(
                    &self.path,
                    format!(
                        "ffmpeg gave {at} frames where ffprobe counted {}{}",
                        self.len(),
                        if said.is_empty() {
                            String::new()
                        } else {
                            format!(": {said}")
                        }
                    ),
                ));
            }
        }
        let image = GrayImage::from_raw(w, h, buf)
            .ok_or_else(|| IoError::layout(&self.path, "a frame of the wrong size"))?;
        Ok(Frame {
            index,
            timestamp: self.timestamps[index].clone(),
            image,
        })
    }

    fn frame_name(&self, index: usize) -> String {
        format!("{} (frame {index})", self.path.display())
    }
}

/// Encodes gray frames into a lossless video (FFV1 in Matroska) at `fps` through ffmpeg,
/// streamed; `next` gives the frames in order (`None` ends), each `width` x `height`. Written
/// atomically: under a temporary name, renamed when ffmpeg has finished.
pub fn write_ffv1_video(
    path: &Path,
    width: u32,
    height: u32,
    fps: f64,
    mut next: impl FnMut() -> Option<Result<GrayImage, IoError>>,
) -> Result<(), IoError> {
    use std::io::Write;
    if !(fps.is_finite() && fps > 0.0) {
        return Err(IoError::layout(
            path,
            format!("frame rate {fps} is not positive"),
        ));
    }
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let tmp = path.with_file_name(format!(".tmp.{name}"));
    let size = format!("{width}x{height}");
    let rate = format!("{fps}");
    let head = [
        "-nostdin", "-y", "-v", "error", "-f", "rawvideo", "-pix_fmt", "gray", "-s", &size, "-r",
        &rate, "-i", "-", "-c:v", "ffv1", "-pix_fmt", "gray", "-f", "matroska",
    ];
    let args: Vec<&std::ffi::OsStr> = head
        .iter()
        .map(std::ffi::OsStr::new)
        .chain([tmp.as_os_str()])
        .collect();
    let mut child = spawn("ffmpeg", &args, path, true)?;
    let mut stdin = child.stdin.take().expect("piped above");
    let mut failure = None;
    while let Some(frame) = next() {
        let written = frame.and_then(|f| {
            if f.dimensions() != (width, height) {
                return Err(IoError::Mismatch(format!(
                    "a {}x{} frame for a {width}x{height} video",
                    f.width(),
                    f.height()
                )));
            }
            stdin
                .write_all(f.as_raw())
                .map_err(|e| IoError::file(path, e))
        });
        if let Err(e) = written {
            failure = Some(e);
            break;
        }
    }
    drop(stdin);
    let out = child
        .wait_with_output()
        .map_err(|e| IoError::file(path, e))?;
    if let Some(e) = failure {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if !out.status.success() {
        let _ = std::fs::remove_file(&tmp);
        return Err(IoError::layout(
            path,
            format!(
                "ffmpeg failed to encode: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        ));
    }
    std::fs::rename(&tmp, path).map_err(|e| IoError::file(path, e))
}

/// Frames read in parallel before they are handed to the encoder, in order.
const BATCH: usize = 16;

/// Writes `dataset` as a video folder into `dir` (needs ffmpeg): `clip.mkv` (lossless FFV1 at
/// `fps`), `K.txt`, `poses.txt` (KITTI) when it has ground truth and, for a distorted camera,
/// `camera.toml`.
pub fn write_video(dataset: &dyn Dataset, dir: &Path, fps: f64) -> Result<(), IoError> {
    std::fs::create_dir_all(dir).map_err(|e| IoError::file(dir, e))?;
    let camera = dataset.camera();
    write_camera_files(dir, camera)?;
    if let Some(poses) = dataset.ground_truth() {
        write_atomic(&dir.join("poses.txt"), kitti_string(poses).as_bytes())?;
    }
    let mut batch: VecDeque<Result<GrayImage, IoError>> = VecDeque::new();
    let mut next_index = 0;
    let mut failed = None;
    let clip = dir.join("clip.mkv");
    write_ffv1_video(&clip, camera.width(), camera.height(), fps, || {
        if batch.is_empty() && next_index < dataset.len() {
            let end = (next_index + BATCH).min(dataset.len());
            let frames: Vec<_> = (next_index..end)
                .into_par_iter()
                .map(|i| dataset.frame(i).map(|f| f.image))
                .collect();
            next_index = end;
            batch.extend(frames);
        }
        match batch.pop_front()? {
            Ok(image) => Some(Ok(image)),
            Err(e) => {
                failed = Some(e);
                None
            }
        }
    })?;
    match failed {
        Some(e) => {
            // The encoder finished a clip cut short: do not leave it looking whole.
            let _ = std::fs::remove_file(&clip);
            Err(e)
        }
        None => Ok(()),
    }
}

#[cfg(test)]
mod round_trip_tests {
    use crate::round_trip::{assert_round_trip, radial_tangential, Keeps};
    use crate::Layout;

    #[test]
    fn a_video_folder_reads_back_what_was_written() {
        // Needs ffmpeg, as reading a video does (CI installs it).
        let keeps = Keeps {
            layout: Layout::Video,
            ground_truth: true,
        };
        assert_round_trip(radial_tangential(), "clip", keeps, |d, dir| {
            super::write_video(d, dir, 20.0)
        });
    }
}
