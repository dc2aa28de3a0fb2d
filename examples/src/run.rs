use std::ops::{ControlFlow, Range};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use monocle_datasets::{open_dataset_with, Dataset, OpenOptions};
use monocle_pipeline::PipelineConfig;
use monocle_run::{run_dataset_with, FrameSource, KeyframeTimes, MapUse, RunOutput, TimeStats};

use crate::config_file::{load_configs, ConfigSource};
use crate::fusion::OdometryInput;
use crate::opencv_bench::OpencvFrontend;
use crate::output::Keep;
pub use crate::run_args::{parse_range, RunArgs};
use crate::run_outputs::{rerun_log, write_outputs, Outputs, RerunLog};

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
        args.map.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    let record = args
        .record
        .as_deref()
        .map(|p| crate::record::Recorder::create(p, args.force, &*ds, &inputs, range.start))
        .transpose()?;
    let rerun = rerun_log(args, ds.camera(), &inputs, range.start)?;
    let map = map_use(args, &*ds, &inputs)?;
    let loaded = map.load.as_ref().map_or(0, |m| m.keyframes.len());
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
        rerun,
        odometry,
        map,
    };
    let (summary, output) = run_and_write(job)?;
    say(summary);
    if let Some(path) = &args.save_map {
        let saved = output
            .saved_map
            .as_ref()
            .ok_or("--save-map needs [loop_closure] enabled")?;
        monocle_io::atomic::write_atomic(path, &saved.to_bytes())?;
        let added = saved.keyframes.len().saturating_sub(loaded);
        let what = if args.extend_map {
            format!("{loaded} of --map, {added} of this run where it had none")
        } else {
            "of this run".to_string()
        };
        say(format!(
            "map: {} keyframes ({what}) -> {}",
            saved.keyframes.len(),
            path.display()
        ));
    }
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
        // On the pool, as the pipeline builds its pyramid (`VisualOdometry::process`).
        rayon::scope(|_| pyramid.rebuild(&image, config.tracking.levels as usize));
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
    /// The Rerun recording (`--rerun`, `--rerun-spawn`, `--rerun-connect`).
    pub rerun: Option<RerunLog>,
    /// Wheel odometry to fuse into a metric trajectory.
    pub odometry: Option<OdometryInput>,
    /// The saved map to start from, and whether to keep the run's.
    pub map: MapUse,
}

/// `--map` read and checked against the dataset's camera, and `--save-map` checked before
/// the run, so that a long run does not fail at its end.
fn map_use(
    args: &RunArgs,
    ds: &dyn Dataset,
    inputs: &[&Path],
) -> Result<MapUse, Box<dyn std::error::Error>> {
    if args.extend_map && (args.map.is_none() || args.save_map.is_none()) {
        return Err("--extend-map needs --map FILE (the map to extend) and --save-map FILE (where the extended map goes)".into());
    }
    if let Some(path) = &args.save_map {
        let kind = crate::output::SingleFile::Map;
        crate::output::check_single_file(path, "--save-map", kind, inputs, args.force)?;
    }
    let load = args
        .map
        .as_deref()
        .map(|path| {
            let named = |e: String| format!("--map {}: {e}", path.display());
            let bytes = std::fs::read(path).map_err(|e| named(e.to_string()))?;
            let map =
                monocle_pipeline::SavedMap::from_bytes(&bytes).map_err(|e| named(e.to_string()))?;
            map.check_camera(&ds.camera().identity()).map_err(named)?;
            Ok::<_, String>(map)
        })
        .transpose()?;
    Ok(MapUse {
        load,
        save: args.save_map.as_ref().map(|_| {
            if args.extend_map {
                monocle_pipeline::MapScope::Extended
            } else {
                monocle_pipeline::MapScope::Run
            }
        }),
    })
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
        mut rerun,
        odometry,
        map,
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
    let mut rerun_error = None;
    let output = run_dataset_with(ds.clone(), range, config, source, &map, |r, vo, image| {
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
        if let Some(rr) = rerun.as_mut() {
            if let Err(e) = rr.frame(r, vo, image) {
                rerun_error.get_or_insert(e.to_string());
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
    if let Some(e) = rerun_error {
        return Err(e.into());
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
        rerun,
        wall,
        live: None,
    })?;
    Ok((line, output))
}
