//! The arguments of `monocle run`.

use std::ops::Range;
use std::path::PathBuf;

use clap::Args;

use crate::config_file::Preset;

/// Arguments of `monocle run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The dataset: a folder in any layout monocle reads (images/ + K.txt, KITTI, Malaga,
    /// EuRoC, TUM RGB-D, TUM mono VO, a folder holding one video), a video file, or a ROS bag
    /// (a ROS 1 .bag file, a ROS 2 bag folder with metadata.yaml and .mcap, an .mcap file).
    #[arg(required_unless_present = "live", conflicts_with = "live")]
    pub dataset: Option<PathBuf>,
    /// Read frames live, as they arrive, instead of a dataset: a V4L2 device (/dev/video0), an
    /// RTSP, HTTP, UDP, TCP or SRT stream, a named pipe, or a video file at its own frame
    /// rate, through ffmpeg. Needs --camera. Frames the pipeline cannot keep up with are
    /// dropped and counted; the end of the stream or SIGINT ends the run, which then writes
    /// its outputs as any run does.
    #[arg(long, value_name = "SOURCE", conflicts_with_all = ["bench", "frames", "odometry", "record", "topic"])]
    pub live: Option<String>,
    /// With --live: each frame's pose the moment it is computed, as a TUM line (`timestamp tx
    /// ty tz qx qy qz qw`, the arrival time in Unix seconds), flushed per frame, into this
    /// file or named pipe, or `-` for standard output (the report then goes to standard
    /// error).
    #[arg(long, value_name = "FILE|-", requires = "live")]
    pub poses_to: Option<String>,
    /// The image topic of a bag with several (sensor_msgs/Image or CompressedImage);
    /// `monocle info BAG` lists them.
    #[arg(long)]
    pub topic: Option<String>,
    /// A calibration file that replaces the dataset's camera: K.txt, camera.toml, OpenCV
    /// YAML / XML, a Kalibr camchain.yaml or a ROS camera_info YAML. A video file needs one
    /// (or a calibration beside it).
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// A mask image of the frames' size: white pixels are used, black ones (the robot in
    /// view, a watermark) never yield corners or tracks. Default: DATASET/mask.png if any.
    #[arg(long)]
    pub mask: Option<PathBuf>,
    /// Pipeline configuration (TOML; every key optional, see configs/default.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A configuration the binary carries instead of a file: `default`, or `fast` (fewer,
    /// cheaper tracks and keyframes: a fifth to two fifths of the default's frame time at
    /// some accuracy).
    #[arg(long, value_enum, conflicts_with = "config")]
    pub preset: Option<Preset>,
    /// Output folder for trajectory.tum, trajectory.kitti, map.ply and stats.json.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
    /// Frames to process, `A..B` (end exclusive; either side may be omitted).
    #[arg(long, value_parser = parse_range)]
    pub frames: Option<Range<usize>>,
    /// Seed of the random choices (overrides the config's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Benchmark: decode every frame first (so the times cover the pipeline alone), and also
    /// time a baseline on the same frames in the same run (building each frame's image
    /// pyramid, the least any KLT-based VO does per frame); prints both and their ratio. When
    /// Python imports OpenCV (`MONOCLE_PYTHON`, else `python3`), OpenCV's bare front end is
    /// timed on the same frames twice before and twice after the run, and the ratio to the
    /// fastest is printed too.
    #[arg(long)]
    pub bench: bool,
    /// Write the VAMR screencast view of every N-th frame into this folder (and run.mp4 when
    /// ffmpeg is on PATH).
    #[arg(long)]
    pub viz: Option<PathBuf>,
    /// Wheel odometry to fuse for a metric trajectory (CSV `timestamp,x,y,yaw` or
    /// `timestamp,speed`); DATASET/odometry.csv is used when it exists.
    #[arg(long)]
    pub odometry: Option<PathBuf>,
    /// Record the run as ROS 2 messages in one MCAP file (images with the tracks, poses, /tf,
    /// the path and the map) for Foxglove, Lichtblick or `ros2 bag play`.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Record the run for Rerun into FILE.rrd (`rerun FILE.rrd` opens it): the camera and
    /// its image, the tracks, the map, the trajectory and the ground truth, the stage times
    /// and the events, on a `frame` timeline. Needs a monocle built with the `rerun` feature
    /// (`cargo install --path examples --features rerun`).
    #[arg(long, value_name = "FILE.rrd", conflicts_with_all = ["rerun_spawn", "rerun_connect"])]
    pub rerun: Option<PathBuf>,
    /// As --rerun, streamed to a Rerun viewer started for it (`rerun` on PATH).
    #[arg(long, conflicts_with = "rerun_connect")]
    pub rerun_spawn: bool,
    /// As --rerun, streamed to a running Rerun viewer at URL (default: the local viewer's).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "")]
    pub rerun_connect: Option<String>,
    /// With --viz: draw every N-th frame (at least 1).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub viz_every: u64,
    /// Start from the map saved in FILE by `--save-map`, of the same camera: the run
    /// relocalises into it, and its poses come out in the map's frame, without alignment.
    /// The file is not changed.
    #[arg(long, value_name = "FILE", conflicts_with = "live")]
    pub map: Option<PathBuf>,
    /// Save the run's map into FILE at the end: its keyframes (final poses), their
    /// descriptors and landmarks, the camera and the configuration, versioned and checked
    /// (docs/map.md). Never over an input; over a file monocle did not write only with
    /// --force.
    #[arg(long, value_name = "FILE", conflicts_with = "live")]
    pub save_map: Option<PathBuf>,
    /// With --map and --save-map: save the map started from, extended by this run's
    /// keyframes relocalised into it (in its frame), instead of this run's keyframes alone.
    /// --map's file is not changed.
    #[arg(long, requires_all = ["map", "save_map"])]
    pub extend_map: bool,
    /// Replace files in --out (and --viz) that monocle did not write, or that were edited
    /// since it wrote them (never an input).
    #[arg(long)]
    pub force: bool,
}

/// `A..B`, `A..` or `..B`.
pub fn parse_range(s: &str) -> Result<Range<usize>, String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("expected A..B, got `{s}`"))?;
    let num = |t: &str, default: usize| -> Result<usize, String> {
        if t.is_empty() {
            Ok(default)
        } else {
            t.parse()
                .map_err(|_| format!("`{t}` is not a frame number"))
        }
    };
    let (a, b) = (num(a, 0)?, num(b, usize::MAX)?);
    if a >= b {
        return Err(format!("empty frame range `{s}`"));
    }
    Ok(a..b)
}
