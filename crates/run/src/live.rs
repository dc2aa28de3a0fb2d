//! Driving the pipeline over a live source: frames as they arrive, until the source ends or
//! the caller stops, with the dropped frames counted.

use std::ops::ControlFlow;
use std::time::Duration;

use image::GrayImage;
use monocle_camera::Camera;
use monocle_datasets::{LiveNext, LiveStream};
use monocle_io::trajectory::StampedPose;
use monocle_io::Timestamp;
use monocle_pipeline::{FrameResult, PipelineConfig, VisualOdometry};

use crate::run::{RunError, RunOutput};

/// How long one wait for a frame lasts before the caller is asked whether to stop.
const POLL: Duration = Duration::from_millis(100);

/// The outcome of a live run: the run, and the stream's counts.
#[derive(Debug, Clone)]
pub struct LiveOutput {
    /// The frames processed, as any run reports them (timestamps: arrival times).
    pub run: RunOutput,
    /// Frames the source gave.
    pub received: u64,
    /// Frames dropped because the pipeline had not taken the ones before them.
    pub dropped: u64,
    /// Each processed frame's place in the stream (0 for the source's first frame): the
    /// gaps are the dropped frames.
    pub stream_index: Vec<u64>,
}

/// Runs a fresh pipeline over the frames of `stream` as they arrive, calling `on_frame` after
/// each with its result, the pipeline, the image and its arrival time. Ends when the stream
/// does, or when `on_frame` or `keep_waiting` (asked while no frame has come) breaks: then
/// `stopped` is set.
pub fn run_live(
    stream: LiveStream,
    camera: &Camera,
    mask: Option<&GrayImage>,
    config: &PipelineConfig,
    mut on_frame: impl FnMut(&FrameResult, &VisualOdometry, &GrayImage, &Timestamp) -> ControlFlow<()>,
    mut keep_waiting: impl FnMut() -> ControlFlow<()>,
) -> Result<LiveOutput, RunError> {
    let mut vo = VisualOdometry::with_mask(camera.clone(), config.clone(), mask)?;
    let mut frames = Vec::new();
    let mut stamps = Vec::new();
    let mut stream_index = Vec::new();
    let mut stopped = false;
    let mut started = None;
    loop {
        match stream.next(POLL) {
            LiveNext::Frame(frame) => {
                started.get_or_insert_with(std::time::Instant::now);
                let result = vo.process(&frame.image)?;
                let flow = on_frame(&result, &vo, &frame.image, &frame.timestamp);
                frames.push(result);
                stamps.push(frame.timestamp);
                stream_index.push(frame.sequence);
                if flow.is_break() {
                    stopped = true;
                    break;
                }
            }
            LiveNext::Waiting | LiveNext::Size(..) => {
                if keep_waiting().is_break() {
                    stopped = true;
                    break;
                }
            }
            LiveNext::Ended(end) => {
                end?;
                break;
            }
        }
    }
    let received = stream.received();
    let dropped = stream.stop();
    vo.finish();
    let wall = started.map_or(Duration::ZERO, |s| s.elapsed());
    let (corrected, final_loop_closure) = crate::run::final_trajectory(&mut vo);
    let trajectory = corrected
        .iter()
        .zip(stamps)
        .map(|(pose, timestamp)| StampedPose {
            timestamp,
            pose: *pose,
        })
        .collect();
    Ok(LiveOutput {
        run: RunOutput {
            range: 0..frames.len(),
            stopped,
            frames,
            trajectory,
            landmarks: vo.landmarks().map(|p| p.position).collect(),
            reinitialisations: vo.reinitialisations(),
            maps: vo.maps(),
            saved_map: None,
            self_calibrated: (vo.camera() != camera).then(|| vo.camera().clone()),
            final_loop_closure,
            loop_closure_cost: vo.loop_closure_cost(),
            wall,
        },
        received,
        dropped,
        stream_index,
    })
}
