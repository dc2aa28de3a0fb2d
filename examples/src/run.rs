use std::ops::{ControlFlow, Range};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use clap::Args;
use monocle_camera::Distortion;
use monocle_eval::Alignment;

use crate::eval::evaluate;
use monocle_datasets::{open_dataset_with, Dataset, OpenOptions};
use monocle_io::{atomic, ply, trajectory};
use monocle_pipeline::WorldFromCamera;

use crate::config_file::{load_configs, ConfigSource, Preset};
use crate::fusion::OdometryInput;
use crate::opencv_bench::OpencvFrontend;
use crate::output::Keep;
use monocle_pipeline::PipelineConfig;
use monocle_run::{
    run_dataset_from, AccuracyStats, FrameSource, KeyframeTimes, RunOutput, RunStats, TimeStats,
};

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
    /// With --viz: draw every N-th frame (at least 1).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub viz_every: u64,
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

/// `monocle run`; `progress` shows a progress bar, and `say` takes each line of the report
/// (the binary prints them).
pub fn run(
    args: &RunArgs,
    progress: bool,
    say: &mut dyn FnMut(String),
) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(source) = &args.live {
        return crate::live::run(args, source, say);
    }
    let dataset = args
        .dataset
        .as_deref()
        .ok_or("monocle run needs a DATASET, or --live SOURCE")?;
    let (config, fusion_config) = load_configs(
        ConfigSource::of(args.config.as_deref(), args.preset),
        args.seed,
    )?;
    let options = OpenOptions {
        camera: args.camera.clone(),
        mask: args.mask.clone(),
        topic: args.topic.clone(),
    };
    let ds: Arc<dyn Dataset> = Arc::from(open_dataset_with(dataset, &options)?);
    let odometry_path = args.odometry.clone().or_else(|| {
        let beside = dataset.join("odometry.csv");
        beside.is_file().then_some(beside)
    });
    let odometry = odometry_path
        .map(|p| OdometryInput::read(&p, fusion_config))
        .transpose()?;
    for warning in ds.warnings() {
        tracing::warn!("{warning}");
    }
    let range = args.frames.clone().unwrap_or(0..usize::MAX);
    let source = if args.bench {
        FrameSource::Preload
    } else {
        FrameSource::Prefetch
    };
    let label = dataset.display().to_string();
    // The same-run reference of `--bench`: OpenCV's front end, timed on each side of the run.
    let mut opencv = args.bench.then(|| {
        let mut cv = OpencvFrontend::prepare(&*ds, range.clone())?;
        cv.time_side()?;
        Ok::<_, String>(cv)
    });
    let mut viz = args
        .viz
        .as_deref()
        .map(|d| crate::viz::Viz::new(d, args.viz_every as usize, args.force))
        .transpose()?;
    let inputs: Vec<&Path> = [
        Some(dataset),
        args.camera.as_deref(),
        args.mask.as_deref(),
        args.config.as_deref(),
        args.odometry.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    let record = args
        .record
        .as_deref()
        .map(|p| crate::record::Recorder::create(p, args.force, &*ds, &inputs, range.start))
        .transpose()?;
    let job = Job {
        ds: ds.clone(),
        range,
        config: &config,
        out: &args.out,
        force: args.force,
        source,
        label: &label,
        progress,
        viz: viz.as_mut(),
        record,
        odometry,
    };
    let (summary, output) = run_and_write(job)?;
    say(summary);
    if let Some(v) = viz {
        say(format!("viz: {}", v.finish()?));
    }
    if output.stopped {
        return Err(interrupted(&output, &args.out).into());
    }
    if args.bench {
        let (frame, split) = (output.stage(|t| t.total), output.keyframe_times());
        say(bench_line(&*ds, &output, &config, &frame, &split)?);
        let timed = opencv.as_mut().map(|cv| {
            let cv = cv.as_mut().map_err(|e| e.clone())?;
            cv.time_side()?;
            Ok::<_, String>(cv.line(
                &frame,
                output.wall_ms_per_frame(),
                (split.between_frames > 0).then_some(split.between.median_ms),
            ))
        });
        match timed {
            Some(Ok(line)) => say(line),
            Some(Err(why)) => say(format!("bench: OpenCV's front end not timed: {why}")),
            None => {}
        }
    }
    Ok(())
}

/// What a run stopped by a signal says: where it stopped and what it wrote.
pub fn interrupted(output: &RunOutput, out: &Path) -> crate::interrupt::Interrupted {
    crate::interrupt::Interrupted(format!(
        "interrupted at frame {}: the outputs in {} cover frames {}..{} (stats.json says \"interrupted\": true)",
        output.range.end,
        out.display(),
        output.range.start,
        output.range.end
    ))
}

/// The pipeline's median frame time against a baseline timed on the same frames now.
/// `vo` and `split` are the run's whole-frame times and their keyframe split.
fn bench_line(
    ds: &dyn Dataset,
    output: &RunOutput,
    config: &PipelineConfig,
    vo: &TimeStats,
    split: &KeyframeTimes,
) -> Result<String, Box<dyn std::error::Error>> {
    let mut pyramid = monocle_tracking::Pyramid::default();
    let mut times = Vec::with_capacity(output.range.len());
    for i in output.range.clone() {
        let image = ds.frame(i)?.image;
        let start = Instant::now();
        pyramid.rebuild(&image, config.tracking.levels as usize);
        times.push(start.elapsed());
    }
    let baseline = TimeStats::of(times.into_iter());
    let mean = output.wall_ms_per_frame();
    Ok(format!(
        "bench: pipeline {:.2} ms/frame median, {:.2} p90, {:.2} p99, {:.2} max, {:.2} mean (the run's wall time over its frames); p90/median {:.2}, mean/median {:.2}; median {:.1}x the baseline of one {}-level pyramid per frame ({:.3} ms median), both timed in this run on preloaded frames\nbench: {} keyframes of {} frames, {:.2} ms median each ({:.2} max); the tracked frames between them {:.2} ms median ({:.2} p90)",
        vo.median_ms,
        vo.p90_ms,
        vo.p99_ms,
        vo.max_ms,
        mean,
        vo.p90_ms / vo.median_ms.max(1e-9),
        mean / vo.median_ms.max(1e-9),
        vo.median_ms / baseline.median_ms.max(1e-9),
        config.tracking.levels,
        baseline.median_ms,
        split.keyframes,
        output.frames.len(),
        split.keyframe.median_ms,
        split.keyframe.max_ms,
        split.between.median_ms,
        split.between.p90_ms,
    ))
}

/// Frames localised against a map below which a run reports no trajectory error.
const MIN_FRAMES_FOR_ATE: usize = 3;

/// One run of the pipeline and where its outputs go.
pub(crate) struct Job<'a> {
    pub ds: Arc<dyn Dataset>,
    pub range: Range<usize>,
    pub config: &'a PipelineConfig,
    /// The output folder.
    pub out: &'a Path,
    /// Replace files in it that monocle did not write.
    pub force: bool,
    pub source: FrameSource,
    /// How the report names the dataset.
    pub label: &'a str,
    /// Show a progress bar.
    pub progress: bool,
    pub viz: Option<&'a mut crate::viz::Viz>,
    /// The MCAP recording (`--record`), finished with the final trajectory.
    pub record: Option<crate::record::Recorder>,
    /// Wheel odometry to fuse into a metric trajectory.
    pub odometry: Option<OdometryInput>,
}

/// Runs the pipeline, writes the output files into `job.out`; returns the summary line and
/// the run.
pub(crate) fn run_and_write(job: Job) -> Result<(String, RunOutput), Box<dyn std::error::Error>> {
    let Job {
        ds,
        range,
        config,
        out,
        force,
        source,
        label,
        progress,
        mut viz,
        mut record,
        odometry,
    } = job;
    // Every output is written beside the folder and put in place whole at the end: a run that
    // fails, or dies, leaves the previous results as they were.
    let folder =
        crate::output::OutputDir::claim(out, "--out", "monocle run", Keep::Subfolders, force)?;
    let shown = out;
    let start = Instant::now();
    let frames = range.end.min(ds.len()).saturating_sub(range.start);
    let bar = if progress {
        indicatif::ProgressBar::new(frames as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} frames  {per_sec}  eta {eta}  {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut viz_error = None;
    let mut record_error = None;
    let output = run_dataset_from(ds.clone(), range, config, source, |r, vo, image| {
        bar.inc(1);
        if let Some(v) = viz.as_deref_mut() {
            if let Err(e) = v.frame(r, vo, image) {
                viz_error.get_or_insert(e.to_string());
            }
        }
        if let Some(rec) = record.as_mut() {
            if let Err(e) = rec.frame(r, vo, image) {
                record_error.get_or_insert(e.to_string());
            }
        }
        if r.index % 10 == 0 {
            bar.set_message(format!("{} keypoints", r.keypoints));
        }
        if crate::interrupt::requested() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    bar.finish_and_clear();
    let output = output?;
    if let Some(e) = viz_error {
        return Err(format!("--viz: {e}").into());
    }
    if let Some(e) = record_error {
        return Err(format!("--record: {e}").into());
    }
    let wall = start.elapsed().as_secs_f64();
    let line = write_outputs(Outputs {
        ds: &*ds,
        output: &output,
        config,
        label,
        folder,
        shown,
        odometry: odometry.as_ref(),
        record,
        wall,
        live: None,
    })?;
    Ok((line, output))
}

/// What [`write_outputs`] writes from, and where.
pub(crate) struct Outputs<'a> {
    pub ds: &'a dyn Dataset,
    pub output: &'a RunOutput,
    pub config: &'a PipelineConfig,
    /// How the report names the dataset.
    pub label: &'a str,
    /// The claimed output folder, put in place at the end.
    pub folder: crate::output::OutputDir,
    /// How messages name it (`--out` as given).
    pub shown: &'a Path,
    pub odometry: Option<&'a OdometryInput>,
    pub record: Option<crate::record::Recorder>,
    /// The run's wall time, seconds.
    pub wall: f64,
    /// A live run's counts, for stats.json's `live` and the summary.
    pub live: Option<serde_json::Value>,
}

/// Writes a run's files into its output folder and puts them in place; returns the summary
/// line.
pub(crate) fn write_outputs(o: Outputs) -> Result<String, Box<dyn std::error::Error>> {
    let Outputs {
        ds,
        output,
        config,
        label,
        folder,
        shown,
        odometry,
        record,
        wall,
        live,
    } = o;
    let out = folder.path();
    let fusion = odometry
        .as_ref()
        .map(|o| crate::fusion::fuse_run(ds, output, o))
        .transpose()?;
    // With odometry, the outputs are the fused metric poses; the VO's go beside them.
    let poses = fusion
        .as_ref()
        .map_or_else(|| output.poses(), |f| f.fused.poses.clone());
    let stamped = |poses: &[WorldFromCamera]| -> Vec<trajectory::StampedPose> {
        output
            .trajectory
            .iter()
            .zip(poses)
            .map(|(s, p)| trajectory::StampedPose {
                timestamp: s.timestamp.clone(),
                pose: *p,
            })
            .collect()
    };
    trajectory::write_tum(&out.join("trajectory.tum"), &stamped(&poses))?;
    trajectory::write_kitti(&out.join("trajectory.kitti"), &poses)?;
    if let Some(f) = &fusion {
        trajectory::write_tum(&out.join("trajectory_vision.tum"), &output.trajectory)?;
        if let Some(dr) = &f.dead_reckoning {
            let covered: Vec<_> = output
                .trajectory
                .iter()
                .zip(dr)
                .filter_map(|(s, p)| {
                    p.map(|pose| trajectory::StampedPose {
                        timestamp: s.timestamp.clone(),
                        pose,
                    })
                })
                .collect();
            trajectory::write_tum(&out.join("trajectory_odometry.tum"), &covered)?;
        }
        f.plot_scale(&out.join("scale.png"))?;
    }
    ply::write_ply(&out.join("map.ply"), &output.landmarks, None)?;
    let mut csv = String::from(
        "index,status,tracked,inliers,keypoints,candidates,new_landmarks,ms,keyframe,pyramid_ms,tracking_ms,localisation_ms,mapping_ms,ba_ms\n",
    );
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    for f in &output.frames {
        let t = &f.times;
        csv += &format!(
            "{},{},{},{},{},{},{},{:.3},{},{:.3},{:.3},{:.3},{:.3},{:.3}\n",
            output.range.start + f.index,
            f.status.name(),
            f.tracked,
            f.inliers,
            f.keypoints,
            f.candidates,
            f.new_landmarks,
            ms(t.total),
            u8::from(f.keyframe),
            ms(t.pyramid),
            ms(t.tracking),
            ms(t.localisation),
            ms(t.mapping),
            ms(t.ba),
        );
    }
    atomic::write_atomic(&out.join("frames.csv"), csv.as_bytes())?;
    // An ATE needs an estimate: fewer than three frames localised against a map (a sequence
    // that never initialised) have none worth aligning.
    let evaluable = output.frames_tracked() >= MIN_FRAMES_FOR_ATE;
    if output.frames_tracked() == 0 {
        tracing::warn!(
            "no map was ever initialised: all {} frames stayed bootstrapping, so the trajectory is a placeholder; the frames may lack texture (blank, saturated or noise) or the camera did not move enough",
            output.frames.len()
        );
    }
    if ds.ground_truth().is_some() && !evaluable {
        tracing::warn!(
            tracked = output.frames_tracked(),
            "fewer than {MIN_FRAMES_FOR_ATE} frames were localised: no trajectory error"
        );
    }
    // The outputs are worth keeping when the ground truth cannot be aligned to (one that
    // never moves): say why there is no error figure instead of failing the run.
    let evaluation = ds.ground_truth().filter(|_| evaluable).and_then(|gt| {
        match evaluate(&poses, &gt[output.range.clone()], Alignment::Sim3) {
            Ok(e) => Some(e),
            Err(e) => {
                tracing::warn!("no trajectory error: {e}");
                None
            }
        }
    });
    let ate = evaluation.as_ref().map(|e| &e.ate);
    let accuracy = ate.map(|a| AccuracyStats {
        rmse: a.translation.rmse,
        rotation_rmse_rad: a.rotation.rmse,
    });
    let stats = RunStats::of(output, accuracy);
    let gt = ds.ground_truth().map(|g| &g[output.range.clone()]);
    let mut stats_json = serde_json::to_value(&stats)?;
    let fusion_json = fusion.as_ref().map(|f| f.json(output, gt));
    if let Some(j) = &fusion_json {
        stats_json["fusion"] = j.clone();
    }
    if let Some(j) = &live {
        stats_json["live"] = j.clone();
    }
    atomic::write_atomic(
        &out.join("stats.json"),
        (serde_json::to_string_pretty(&stats_json)? + "\n").as_bytes(),
    )?;
    crate::report::write_all(&crate::report::Run {
        out,
        dataset_path: label,
        ds,
        output,
        config,
        stats: &stats,
        evaluation: evaluation.as_ref(),
        poses: &poses,
        fusion: fusion.as_ref(),
    })?;
    let total = output.stage(|t| t.total);
    let mut line = format!(
        "{} frames ({} tracked, {} re-initialisations), {} landmarks, {:.2} ms/frame median ({:.2} p90), {:.1} s",
        output.frames.len(),
        output.frames_tracked(),
        output.reinitialisations,
        output.landmarks.len(),
        total.median_ms,
        total.p90_ms,
        wall
    );
    if let Some(a) = ate {
        line += &format!(", ATE {:.4} m (Sim(3)-aligned RMSE)", a.translation.rmse);
        // Said when the ground truth's own noise is a fair part of the error.
        let noise = a.reference_noise.map(|n| n.sigma);
        if let Some(n) = noise.filter(|n| *n > 0.5 * a.translation.rmse) {
            line += &format!(" (the ground truth's own noise alone scores about {n:.4} m)");
        }
    }
    if let Some(j) = &fusion_json {
        line += &format!(", {}", crate::fusion::FusionRun::summary(j));
    }
    if let Some(Distortion::RadialTangential { k1, .. }) =
        output.self_calibrated.as_ref().map(|c| c.distortion())
    {
        line += &format!(", lens self-calibrated to k1 {k1:.4}");
    }
    folder.commit()?;
    line += &format!(" -> {}", shown.display());
    if let Some(rec) = record {
        line += &format!("\nrecord: {}", rec.finish(&poses, &output.landmarks)?);
    }
    Ok(line)
}
