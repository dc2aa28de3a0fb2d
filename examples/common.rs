//! Shared by the dataset examples: open a dataset (the given path, or `$MONOCLE_DATA/<name>`),
//! run the visual odometry frame by frame with the streaming API, and compare the trajectory
//! with the ground truth when there is one.

use std::path::PathBuf;
use std::sync::Arc;

use monocle_datasets::{open_dataset, prefetch, Dataset};
use monocle_eval::{absolute_trajectory_error, Alignment};
use monocle_pipeline::{FrameStatus, PipelineConfig, VisualOdometry};

pub fn run_example(default_name: &str) -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| monocle_sim::data::data_root().join(default_name));
    let ds: Arc<dyn Dataset> = Arc::from(open_dataset(&path)?);
    println!(
        "{}: {} frames, {}",
        ds.layout(),
        ds.len(),
        ds.camera().describe()
    );
    let mut vo = VisualOdometry::new(ds.camera().clone(), PipelineConfig::default())?;
    for frame in prefetch(ds.clone(), 0..ds.len(), 4) {
        let frame = frame?;
        let r = vo.process(&frame.image)?;
        if r.index % 50 == 0 || r.status != FrameStatus::Tracked {
            let c = r.pose.translation();
            println!(
                "frame {:5} {:13} centre ({:8.3} {:8.3} {:8.3})  inliers {:4}  keypoints {:4}  candidates {:4}  {:6.2} ms",
                r.index,
                r.status.name(),
                c.x,
                c.y,
                c.z,
                r.inliers,
                r.keypoints,
                r.candidates,
                r.times.total.as_secs_f64() * 1e3
            );
        }
    }
    println!(
        "{} poses, {} landmarks, {} re-initialisations",
        vo.trajectory().len(),
        vo.landmarks().count(),
        vo.reinitialisations()
    );
    if let Some(gt) = ds.ground_truth() {
        let ate = absolute_trajectory_error(vo.trajectory(), gt, Alignment::Sim3)?;
        println!(
            "ATE (Sim(3)-aligned RMSE) {:.4}, rotation RMSE {:.4} rad",
            ate.translation.rmse, ate.rotation.rmse
        );
    }
    Ok(())
}
