//! A EuRoC / ASL sequence: the camera from `sensor.yaml` (radial-tangential), timestamps kept
//! exactly as the dataset's nanoseconds, and the ground truth of the body brought to the
//! camera through `T_BS` and to each frame's time. Prints the trajectory's first TUM lines
//! (timestamps verbatim) and its error.
//!
//! `cargo run --release --example euroc -- PATH` (the sequence root, `mav0/` or `mav0/cam0/`).

use std::sync::Arc;

use monocle_datasets::{open_dataset, Dataset};
use monocle_eval::{absolute_trajectory_error, Alignment};
use monocle_io::trajectory::{tum_string, StampedPose};
use monocle_pipeline::PipelineConfig;
use monocle_run::run_dataset;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: euroc PATH")?;
    let ds: Arc<dyn Dataset> = Arc::from(open_dataset(path.as_ref())?);
    println!(
        "{}: {} frames, {}",
        ds.layout(),
        ds.len(),
        ds.camera().describe()
    );
    for warning in ds.warnings() {
        println!("note: {warning}");
    }
    let run = run_dataset(
        ds.clone(),
        0..ds.len(),
        &PipelineConfig::default(),
        |_, _, _| {},
    )?;
    let stamped: Vec<StampedPose> = run.trajectory.clone();
    print!("{}", tum_string(&stamped[..stamped.len().min(3)]));
    println!(
        "... {} poses, {} landmarks",
        stamped.len(),
        run.landmarks.len()
    );
    if let Some(gt) = ds.ground_truth() {
        let ate = absolute_trajectory_error(&run.poses(), gt, Alignment::Sim3)?;
        println!("ATE (Sim(3)-aligned RMSE) {:.4}", ate.translation.rmse);
    }
    Ok(())
}
