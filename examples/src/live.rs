//! `monocle run --live SOURCE`: frames from a camera, a stream, a pipe or a video file at its
//! own rate, processed as they arrive; each pose printed the moment it is computed
//! (`--poses-to`), and the outputs written as any run writes them when the source ends or on
//! SIGINT (which is how a live run is usually ended, so it exits with success).

use std::io::Write;
use std::ops::ControlFlow;
use std::path::Path;
use std::time::Instant;

use monocle_datasets::{LiveNext, LiveRecording, LiveStream};
use monocle_io::trajectory::{tum_string, StampedPose};
use monocle_io::{calibration::read_calibration, IoError, Timestamp};
use monocle_run::run_live;

use crate::config_file::{load_configs, ConfigSource};
use crate::output::Keep;
use crate::run_args::RunArgs;
use crate::run_outputs::{rerun_log, write_outputs, Outputs};

/// Frames that may wait for the pipeline: a new one beyond them drops the oldest.
const QUEUE: usize = 3;

/// What a live run says when the camera's calibration is missing.
const NEEDS_CAMERA: &str = "a live source needs its camera's calibration: --camera FILE (K.txt, camera.toml, OpenCV YAML / XML, a Kalibr camchain.yaml or a ROS camera_info YAML)";

/// Runs `monocle run --live SOURCE`; `say` takes each line of the report.
pub fn run(
    args: &RunArgs,
    source: &str,
    say: &mut dyn FnMut(String),
) -> Result<(), Box<dyn std::error::Error>> {
    let calibration = args.camera.as_deref().ok_or(NEEDS_CAMERA)?;
    let calibration = read_calibration(calibration)?;
    let (config, _) = load_configs(
        ConfigSource::of(args.config.as_deref(), args.preset),
        args.seed,
    )?;
    let mut poses_to = args
        .poses_to
        .as_deref()
        .map(|p| PoseSink::open(p, args.force))
        .transpose()?;
    // Poses on standard output: the report goes to standard error.
    let on_stdout = poses_to.as_ref().is_some_and(PoseSink::is_stdout);
    let mut say = |line: String| {
        if on_stdout {
            eprintln!("{line}");
        } else {
            say(line);
        }
    };
    let folder = crate::output::OutputDir::claim(
        &args.out,
        "--out",
        "monocle run",
        Keep::Subfolders,
        args.force,
    )?;
    let stream = LiveStream::open(source, QUEUE)?;
    // The first frame gives the size the calibration is taken at.
    let (w, h) = loop {
        match stream.peek_size(std::time::Duration::from_millis(100)) {
            LiveNext::Size(w, h) => break (w, h),
            LiveNext::Waiting | LiveNext::Frame(_) if crate::interrupt::requested() => {
                return Err(crate::interrupt::Interrupted(format!(
                    "interrupted before {source} gave a frame: nothing written"
                ))
                .into())
            }
            LiveNext::Waiting | LiveNext::Frame(_) => {}
            LiveNext::Ended(Ok(())) => {
                return Err(
                    IoError::layout(source, "the source ended before its first frame").into(),
                )
            }
            LiveNext::Ended(Err(e)) => return Err(e.into()),
        }
    };
    let camera = calibration.camera(w, h, None)?;
    let mask = args
        .mask
        .as_deref()
        .map(|p| monocle_datasets::read_mask(p, w, h))
        .transpose()?;
    let inputs: Vec<&Path> = [
        args.camera.as_deref(),
        args.mask.as_deref(),
        args.config.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    let mut rerun = rerun_log(args, &camera, &inputs, 0)?;
    let mut viz = args
        .viz
        .as_deref()
        .map(|d| crate::viz::Viz::new(d, args.viz_every as usize, args.force))
        .transpose()?;
    let start = Instant::now();
    let mut sink_error = None;
    let mut viz_error = None;
    let mut rerun_error = None;
    let live = run_live(
        stream,
        &camera,
        mask.as_ref(),
        &config,
        |r, vo, image, stamp| {
            if let Some(sink) = poses_to.as_mut() {
                if let Err(e) = sink.pose(stamp, r) {
                    sink_error.get_or_insert(e);
                }
            }
            if let Some(v) = viz.as_mut() {
                if let Err(e) = v.frame(r, vo, image) {
                    viz_error.get_or_insert(e.to_string());
                }
            }
            if let Some(rr) = rerun.as_mut() {
                if let Err(e) = rr.frame(r, vo, image) {
                    rerun_error.get_or_insert(e.to_string());
                }
            }
            if crate::interrupt::requested() || sink_error.is_some() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
        || {
            if crate::interrupt::requested() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
    )?;
    let output = &live.run;
    let timestamps = output
        .trajectory
        .iter()
        .map(|s| s.timestamp.clone())
        .collect();
    let recording = LiveRecording::new(source, camera, mask, timestamps);
    let ended = if sink_error.is_some() {
        "--poses-to failed"
    } else if output.stopped {
        "stopped by a signal"
    } else {
        "the source ended"
    };
    let json = serde_json::json!({
        "source": source,
        "received": live.received,
        "processed": output.frames.len(),
        "dropped": live.dropped,
        "ended": ended,
        "stream_index": live.stream_index,
    });
    let mut line = write_outputs(Outputs {
        ds: &recording,
        output,
        config: &config,
        label: source,
        folder,
        shown: &args.out,
        odometry: None,
        record: None,
        rerun,
        wall: start.elapsed().as_secs_f64(),
        live: Some(json),
    })?;
    line += &format!(
        "\nlive: {} frames received, {} processed, {} dropped ({ended})",
        live.received,
        output.frames.len(),
        live.dropped
    );
    say(line);
    // The outputs cover the frames so far even when the poses' reader went away.
    if let Some(e) = sink_error {
        return Err(format!("--poses-to: {e} (the outputs cover the frames before it)").into());
    }
    if let Some(e) = viz_error {
        return Err(format!("--viz: {e}").into());
    }
    if let Some(e) = rerun_error {
        return Err(e.into());
    }
    if let Some(v) = viz {
        say(format!("viz: {}", v.finish()?));
    }
    Ok(())
}

/// Where `--poses-to` writes: standard output, or a file or named pipe.
enum PoseSink {
    Stdout(std::io::Stdout),
    File(std::fs::File, String),
}

impl PoseSink {
    /// `-` is standard output; a path is created (a named pipe is written into), and an
    /// existing regular file is replaced only with `force` (it may be an input).
    fn open(path: &str, force: bool) -> Result<Self, Box<dyn std::error::Error>> {
        if path == "-" {
            return Ok(PoseSink::Stdout(std::io::stdout()));
        }
        let p = Path::new(path);
        if p.is_file() && !force {
            return Err(format!(
                "--poses-to {path}: the file exists; monocle does not overwrite it without --force"
            )
            .into());
        }
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(p.is_file())
            .open(p)
            .map_err(|e| IoError::file(p, e))?;
        Ok(PoseSink::File(file, path.to_string()))
    }

    fn is_stdout(&self) -> bool {
        matches!(self, PoseSink::Stdout(_))
    }

    /// One TUM line, flushed.
    fn pose(&mut self, stamp: &Timestamp, r: &monocle_pipeline::FrameResult) -> Result<(), String> {
        let line = tum_string(&[StampedPose {
            timestamp: stamp.clone(),
            pose: r.pose,
        }]);
        let result = match self {
            PoseSink::Stdout(out) => {
                let mut out = out.lock();
                out.write_all(line.as_bytes()).and_then(|()| out.flush())
            }
            PoseSink::File(f, _) => f.write_all(line.as_bytes()).and_then(|()| f.flush()),
        };
        result.map_err(|e| match self {
            PoseSink::Stdout(_) => format!("standard output: {e}"),
            PoseSink::File(_, path) => format!("{path}: {e}"),
        })
    }
}
