//! A TUM RGB-D (or TUM mono VO) sequence evaluated as the TUM benchmark does: by timestamp.
//! The estimate and `groundtruth.txt` (sampled at its own rate) are matched with evo's rule,
//! nearest in time within 10 ms, then Sim(3)-aligned.
//!
//! `cargo run --release --example tum -- PATH` (the folder holding `rgb.txt`, or a TUM mono VO
//! sequence with `times.txt` and `camera.txt`).

use std::sync::Arc;

use monocle_datasets::{open_dataset, Dataset};
use monocle_eval::{absolute_trajectory_error, associate, Alignment};
use monocle_io::trajectory::read_tum;
use monocle_pipeline::PipelineConfig;
use monocle_run::run_dataset;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: tum PATH")?;
    let root = std::path::PathBuf::from(path);
    let ds: Arc<dyn Dataset> = Arc::from(open_dataset(&root)?);
    println!(
        "{}: {} frames, camera {}",
        ds.layout(),
        ds.len(),
        ds.camera_source()
    );
    let run = run_dataset(
        ds.clone(),
        0..ds.len(),
        &PipelineConfig::default(),
        |_, _, _| {},
    )?;
    println!(
        "{} frames tracked of {}",
        run.frames_tracked(),
        run.frames.len()
    );
    let gt_path = root.join("groundtruth.txt");
    if !gt_path.is_file() {
        println!("no groundtruth.txt: nothing to evaluate");
        return Ok(());
    }
    let gt = read_tum(&gt_path)?;
    let t_est: Vec<f64> = run.trajectory.iter().map(|p| p.timestamp.value()).collect();
    let t_gt: Vec<f64> = gt.iter().map(|p| p.timestamp.value()).collect();
    let pairs = associate(&t_est, &t_gt, 0.01);
    let est: Vec<_> = pairs.iter().map(|&(i, _)| run.trajectory[i].pose).collect();
    let reference: Vec<_> = pairs.iter().map(|&(_, j)| gt[j].pose).collect();
    let ate = absolute_trajectory_error(&est, &reference, Alignment::Sim3)?;
    println!(
        "{} of {} poses matched by time; ATE (Sim(3)-aligned RMSE) {:.4} m",
        pairs.len(),
        est.len().max(run.trajectory.len()),
        ate.translation.rmse
    );
    Ok(())
}
